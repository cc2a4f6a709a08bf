//! Frames in flight on the timeline semaphore.
//!
//! Each slot owns a command pool, one command buffer and a timestamp pool. `begin` waits until the
//! slot's previous submission has completed (so its command buffer and per-slot data may be
//! reused), destroys retired objects the GPU is done with, and starts recording.

use ash::vk;

use super::{Cmd, Context, PassTiming, Retired, SubmitSync, TimestampPool};
use crate::error::{Error, Result, VkResultExt};

struct Slot {
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    /// Timeline value of the slot's last submission (0: never submitted).
    value: u64,
    timestamps: Option<TimestampPool>,
}

/// A ring of `N` frames in flight.
pub struct FrameRing {
    ctx: Context,
    slots: Vec<Slot>,
    frame: u64,
}

/// The frame being recorded.
pub struct Frame<'r> {
    /// Command buffer in the recording state.
    pub cmd: Cmd<'r>,
    /// Slot index (0..frames in flight): index per-slot buffers with it.
    pub slot: usize,
    /// Frame number, from 0.
    pub number: u64,
    /// Timestamps for this frame (None without timestamp support).
    pub timestamps: Option<&'r mut TimestampPool>,
    /// Binary semaphores the submission also waits for and signals: empty unless the frame
    /// fills it (a swapchain image acquired while recording, [`crate::vk::Swapchain::acquire`]).
    pub sync: SubmitSync,
}

impl FrameRing {
    /// A ring with `frames_in_flight` slots (≥ 1), each timing up to `max_passes` passes.
    pub fn new(ctx: &Context, frames_in_flight: usize, max_passes: u32) -> Result<FrameRing> {
        if frames_in_flight == 0 {
            return Err(Error::Invalid("frames in flight must be at least 1".into()));
        }
        let s = &ctx.shared;
        let mut slots = Vec::new();
        for i in 0..frames_in_flight {
            let info = vk::CommandPoolCreateInfo::default()
                .queue_family_index(s.info.queue_family)
                .flags(vk::CommandPoolCreateFlags::TRANSIENT);
            // SAFETY: valid create info on a live device.
            let pool = unsafe { s.device.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;
            s.name(pool, &format!("frame slot {i} pool"));
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            // SAFETY: the pool was just created.
            let cmd = match unsafe { s.device.allocate_command_buffers(&alloc) } {
                Ok(v) => v[0],
                Err(e) => {
                    s.retire(Retired::CommandPool(pool));
                    return Err(Error::vk("vkAllocateCommandBuffers", e));
                }
            };
            s.name(cmd, &format!("frame slot {i}"));
            slots.push(Slot {
                pool,
                cmd,
                value: 0,
                timestamps: TimestampPool::new(ctx, max_passes)?,
            });
        }
        Ok(FrameRing {
            ctx: ctx.clone(),
            slots,
            frame: 0,
        })
    }

    /// Frames in flight.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Always false (a ring has at least one slot).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Records and submits one frame: waits for the next slot, starts recording, calls `f`, ends
    /// and submits. Returns `f`'s value, the timeline value the frame signals, and the pass
    /// timings of the slot's previous frame.
    pub fn record<T>(
        &mut self,
        f: impl FnOnce(&mut Frame<'_>) -> Result<T>,
    ) -> Result<(T, u64, Vec<PassTiming>)> {
        let n = self.slots.len();
        let idx = (self.frame % n as u64) as usize;
        let s = &self.ctx.shared;
        let slot = &mut self.slots[idx];
        s.wait_value(slot.value)?;
        s.collect()?;
        let timings = match (&mut slot.timestamps, slot.value) {
            (Some(t), v) if v > 0 => t.read()?,
            _ => Vec::new(),
        };
        // SAFETY: the slot's last submission has completed (waited above).
        unsafe {
            s.device
                .reset_command_pool(slot.pool, vk::CommandPoolResetFlags::empty())
        }
        .vk("vkResetCommandPool")?;
        let mut cmd = Cmd::begin(s, slot.cmd)?;
        if let Some(t) = &mut slot.timestamps {
            t.reset(&mut cmd);
        }
        let number = self.frame;
        self.frame += 1;
        let mut frame = Frame {
            cmd,
            slot: idx,
            number,
            timestamps: slot.timestamps.as_mut(),
            sync: SubmitSync::default(),
        };
        let out = f(&mut frame);
        let raw = frame.cmd.raw();
        let finished = frame.cmd.finish();
        let out = out?;
        finished?;
        let value = s.submit_with(raw, &frame.sync)?;
        slot.value = value;
        Ok((out, value, timings))
    }

    /// Waits for every slot and returns the timings of the most recent frame.
    pub fn finish(&mut self) -> Result<Vec<PassTiming>> {
        let s = &self.ctx.shared;
        let last = self.slots.iter().map(|s| s.value).max().unwrap_or(0);
        s.wait_value(last)?;
        s.collect()?;
        if self.frame == 0 {
            return Ok(Vec::new());
        }
        let idx = ((self.frame - 1) % self.slots.len() as u64) as usize;
        match &mut self.slots[idx].timestamps {
            Some(t) => t.read(),
            None => Ok(Vec::new()),
        }
    }

    /// Waits for the GPU to reach `value` (a timeline value returned by [`FrameRing::record`]).
    pub fn wait(&self, value: u64) -> Result<()> {
        self.ctx.shared.wait_value(value)
    }
}

impl Drop for FrameRing {
    fn drop(&mut self) {
        for slot in &self.slots {
            self.ctx
                .shared
                .retire_at(slot.value, Retired::CommandPool(slot.pool));
        }
    }
}
