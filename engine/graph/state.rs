//! What the graph remembers between frames: the transient cache, persistent (history) images and
//! the synchronization state of every physical resource. Pure data.

use std::collections::HashMap;

use ash::vk;

use super::{Fresh, GraphImageDesc};
use crate::vk::SyncState;

/// Frames a transient slot may stay unused before the cache lets it go.
const SLOT_KEEP_FRAMES: u64 = 3;
/// Frames an imported resource's recorded state is kept without being imported again.
const IMPORT_KEEP_FRAMES: u64 = 16;
/// Frames a persistent (history or cached) image is kept without being declared: a probe's cube
/// or a light's shadow map outlives its mirror or light by this long, then its memory is freed.
/// One declared again later is [`Fresh::Yes`] (re-rendered), which costs time, never correctness.
pub const PERSISTENT_KEEP_FRAMES: u64 = 16;

/// Key of the transient cache: the full description, usage included.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum TransientKey {
    Image(GraphImageDesc, vk::ImageUsageFlags),
    Buffer(u64, vk::BufferUsageFlags),
}

#[derive(Debug, Clone)]
pub(crate) struct Slot {
    pub id: u64,
    pub sync: SyncState,
    pub last_used: u64,
}

#[derive(Debug, Clone)]
pub(crate) struct PersistentEntry {
    pub id: u64,
    pub desc: GraphImageDesc,
    pub usage: vk::ImageUsageFlags,
    pub last_written: Option<u64>,
    /// The last frame whose graph declared it.
    pub last_declared: u64,
    pub sync: SyncState,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct ImportEntry {
    pub sync: SyncState,
    pub last_seen: u64,
}

/// Graph memory across frames. Keep one per frame loop and pass it to every [`super::RenderGraph`].
#[derive(Debug, Default, Clone)]
pub struct GraphState {
    frame: u64,
    next_id: u64,
    pub(crate) slots: HashMap<TransientKey, Vec<Slot>>,
    pub(crate) persistent: HashMap<String, PersistentEntry>,
    pub(crate) imports: HashMap<u64, ImportEntry>,
    /// Physical ids dropped since the last compile (the executor frees their memory).
    pub(crate) evicted: Vec<u64>,
    /// Raster passes are not merged into the rendering before them.
    pub(crate) no_merge: bool,
    /// Watched views already reported as culled (one warning each).
    pub(crate) warned_views: std::collections::HashSet<String>,
}

impl GraphState {
    /// An empty state. Pass merging is on unless `ENGINE_NO_PASS_MERGE=1`.
    pub fn new() -> Self {
        Self {
            no_merge: std::env::var("ENGINE_NO_PASS_MERGE").as_deref() == Ok("1"),
            ..Self::default()
        }
    }

    /// Whether a raster pass that loads the attachments of the one before it is recorded inside
    /// that pass's rendering ([`super::PlannedPass::merged`]); on by default.
    pub fn set_pass_merging(&mut self, on: bool) {
        self.no_merge = !on;
    }

    /// Number of frames executed.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Physical transient slots currently cached.
    pub fn cached_slots(&self) -> usize {
        self.slots.values().map(Vec::len).sum()
    }

    /// Persistent (history and cached) images currently held.
    pub fn persistent_images(&self) -> usize {
        self.persistent.len()
    }

    /// Drops a persistent image (its memory is freed by the next execute).
    pub fn forget(&mut self, key: &str) {
        if let Some(e) = self.persistent.remove(key) {
            self.evicted.push(e.id);
        }
    }

    pub(crate) fn begin_frame(&mut self) {
        self.frame += 1;
    }

    pub(crate) fn new_id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    /// Whether `key` holds no usable history for a graph of frame `frame`: it is new, its
    /// description changed, or it was not written in the frame before (unless `retain`).
    pub(crate) fn persistent_fresh(
        &self,
        key: &str,
        desc: &GraphImageDesc,
        usage: vk::ImageUsageFlags,
        retain: bool,
        frame: u64,
    ) -> Fresh {
        match self.persistent.get(key) {
            Some(e)
                if e.desc == *desc
                    && e.usage == usage
                    && (e.last_written == Some(frame - 1) || (retain && e.last_written.is_some())) =>
            {
                Fresh::No
            }
            _ => Fresh::Yes,
        }
    }

    /// Gets (or replaces, when the description changed) the entry for `key`.
    pub(crate) fn persistent_entry(
        &mut self,
        key: &str,
        desc: GraphImageDesc,
        usage: vk::ImageUsageFlags,
    ) -> &mut PersistentEntry {
        let stale = self
            .persistent
            .get(key)
            .is_some_and(|e| e.desc != desc || e.usage != usage);
        if stale {
            if let Some(e) = self.persistent.remove(key) {
                self.evicted.push(e.id);
            }
        }
        if !self.persistent.contains_key(key) {
            let id = self.new_id();
            self.persistent.insert(
                key.to_string(),
                PersistentEntry {
                    id,
                    desc,
                    usage,
                    last_written: None,
                    last_declared: self.frame,
                    sync: SyncState::UNDEFINED,
                },
            );
        }
        self.persistent.get_mut(key).expect("inserted above")
    }

    /// After a plan compiled from `self` into `next` failed to record: keeps `self`, but takes
    /// `next`'s id counter (ids are never handed out twice), evicts the physical resources the
    /// plan created that `self` does not know (the next execute frees them), and forgets the
    /// ones the plan evicted (already freed).
    pub(crate) fn abandon(&mut self, next: &GraphState, plan: &super::Plan) {
        self.next_id = self.next_id.max(next.next_id);
        let known = |id: u64| {
            self.slots.values().flatten().any(|s| s.id == id) || self.persistent.values().any(|e| e.id == id)
        };
        let created: Vec<u64> = plan
            .resources
            .iter()
            .filter_map(|r| match r.origin {
                super::ResourceOrigin::Transient { slot, .. }
                | super::ResourceOrigin::Persistent { slot, .. } => Some(slot),
                super::ResourceOrigin::Imported => None,
            })
            .filter(|&id| !known(id))
            .collect();
        self.evicted.extend(created);
        // The plan's evictions were carried out when its resources were realized: forget them
        // here too, so no slot or history entry outlives its image.
        for id in &plan.evicted {
            for slots in self.slots.values_mut() {
                slots.retain(|s| s.id != *id);
            }
            self.persistent.retain(|_, e| e.id != *id);
        }
        self.slots.retain(|_, v| !v.is_empty());
    }

    /// Lets go of transient slots, import records and persistent images unused for a while.
    pub(crate) fn evict_unused(&mut self) {
        let frame = self.frame;
        let mut evicted = Vec::new();
        for slots in self.slots.values_mut() {
            slots.retain(|s| {
                let keep = s.last_used + SLOT_KEEP_FRAMES >= frame;
                if !keep {
                    evicted.push(s.id);
                }
                keep
            });
        }
        self.slots.retain(|_, v| !v.is_empty());
        self.persistent.retain(|_, e| {
            let keep = e.last_declared + PERSISTENT_KEEP_FRAMES >= frame;
            if !keep {
                evicted.push(e.id);
            }
            keep
        });
        self.evicted.extend(evicted);
        self.imports
            .retain(|_, e| e.last_seen + IMPORT_KEEP_FRAMES >= frame);
    }
}
