//! GPU timestamps: a begin/end pair per pass, read back once the frame's submission completed.

use std::sync::Arc;

use ash::vk;

use super::{Cmd, Retired, Shared};
use crate::error::{Result, VkResultExt};

/// GPU time of one pass.
#[derive(Debug, Clone, PartialEq)]
pub struct PassTiming {
    /// Pass name.
    pub name: String,
    /// Milliseconds between the timestamps around the pass.
    pub ms: f64,
}

/// A query pool for one frame slot.
pub struct TimestampPool {
    shared: Arc<Shared>,
    pool: vk::QueryPool,
    capacity: u32,
    names: Vec<String>,
    pending: bool,
}

impl TimestampPool {
    /// A pool for up to `passes` pass timings; `None` when the queue has no timestamps.
    pub fn new(ctx: &super::Context, passes: u32) -> Result<Option<TimestampPool>> {
        let s = &ctx.shared;
        if s.info.timestamp_valid_bits == 0 || passes == 0 {
            return Ok(None);
        }
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(passes * 2);
        // SAFETY: valid create info on a live device.
        let pool = unsafe { s.device.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        s.name(pool, "pass timestamps");
        Ok(Some(TimestampPool {
            shared: s.clone(),
            pool,
            capacity: passes * 2,
            names: Vec::new(),
            pending: false,
        }))
    }

    /// Resets the pool at the start of a frame's recording (outside rendering).
    pub fn reset(&mut self, cmd: &mut Cmd) {
        self.names.clear();
        self.pending = false;
        cmd.reset_queries(self.pool, self.capacity);
    }

    /// Writes the start timestamp of pass `name`; false when the pool is full.
    pub fn begin(&mut self, cmd: &mut Cmd, name: &str) -> bool {
        let q = self.names.len() as u32 * 2;
        if q + 1 >= self.capacity {
            return false;
        }
        self.names.push(name.to_string());
        self.pending = true;
        cmd.write_timestamp(self.pool, q);
        true
    }

    /// Writes the end timestamp of the pass begun last.
    pub fn end(&mut self, cmd: &mut Cmd) {
        let q = self.names.len() as u32 * 2 - 1;
        cmd.write_timestamp(self.pool, q);
    }

    /// Reads the timings. Call only after the submission that wrote them has completed.
    pub fn read(&mut self) -> Result<Vec<PassTiming>> {
        if !self.pending || self.names.is_empty() {
            return Ok(Vec::new());
        }
        let n = self.names.len() * 2;
        let mut data = vec![0u64; n];
        // SAFETY: the queries were written by a completed submission; WAIT cannot block long.
        unsafe {
            self.shared.device.get_query_pool_results(
                self.pool,
                0,
                &mut data,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        let period = self.shared.info.limits.timestamp_period as f64;
        let bits = self.shared.info.timestamp_valid_bits;
        let mask = if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 };
        self.pending = false;
        Ok(self
            .names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let (a, b) = (data[2 * i] & mask, data[2 * i + 1] & mask);
                PassTiming {
                    name: name.clone(),
                    ms: b.wrapping_sub(a) as f64 * period * 1e-6,
                }
            })
            .collect())
    }
}

impl Drop for TimestampPool {
    fn drop(&mut self) {
        self.shared.retire(Retired::QueryPool(self.pool));
    }
}
