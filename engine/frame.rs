//! The frame driver: the one loop step every caller runs (the samples, the window, the bench,
//! the effects' and the tests' renders, a game).
//!
//! A frame is: wait for the next slot of the ring of frames in flight, let the caller declare
//! the frame's passes on a fresh [`RenderGraph`], compile it (pure: no Vulkan call), let the
//! caller look at the plan, execute it (record, commit the graph's state), submit. The driver
//! owns what lives across frames for that (the ring, the graph's history and cache, the pooled
//! transient resources) and hands back what the frame produced: the declaration's value, the
//! frame's number and slot, and the GPU pass timings of the slot's previous frame (the latest
//! the GPU has finished; [`FrameDriver::finish`] gives the last frame's).
//!
//! What stays the caller's is what differs between them: what to declare, what to read back
//! (a [`crate::passes::readback::Readback`] per slot, added in the declaration), whether to
//! present (the declaration sets [`Frame::sync`] to the acquired swapchain image's semaphores),
//! and what to do with the timings.
//!
//! ```ignore
//! let mut driver = FrameDriver::new(&ctx, 2)?;
//! for _ in 0..frames {
//!     let done = driver.frame(|frame, g| {
//!         lit.update(frame.slot, extent)?;
//!         let display = lit.frame(g, frame.slot, extent)?;
//!         readbacks[frame.slot].add(g, display);
//!         Ok(frame.slot)
//!     })?;
//!     last = done.value;
//! }
//! driver.finish()?;
//! ```

use crate::error::Result;
use crate::graph::{CompiledGraph, GraphResources, GraphState, RenderGraph};
pub use crate::vk::Frame;
use crate::vk::{Context, FrameRing, PassTiming};

/// Passes timed per frame by [`FrameDriver::new`] (more are recorded untimed).
pub const TIMED_PASSES: u32 = 64;

/// What one frame produced.
#[derive(Debug)]
pub struct Rendered<T> {
    /// The declaration's value.
    pub value: T,
    /// The frame's number (from 0) and its slot in the ring.
    pub number: u64,
    /// The slot (0 .. frames in flight): per-slot buffers and read-backs are indexed with it.
    pub slot: usize,
    /// The timeline value the frame's submission signals.
    pub timeline: u64,
    /// GPU pass timings of the previous frame that used this slot (empty for the ring's first
    /// round and on devices without timestamps).
    pub timings: Vec<PassTiming>,
}

/// Frames in flight and the render graph's per-frame step ([module docs](self)).
pub struct FrameDriver {
    ring: FrameRing,
    state: GraphState,
    resources: GraphResources,
}

impl FrameDriver {
    /// A driver of `frames_in_flight` (≥ 1) frames, timing up to [`TIMED_PASSES`] passes each.
    pub fn new(ctx: &Context, frames_in_flight: usize) -> Result<FrameDriver> {
        Self::with_timed_passes(ctx, frames_in_flight, TIMED_PASSES)
    }

    /// A driver timing up to `timed_passes` passes per frame.
    pub fn with_timed_passes(
        ctx: &Context,
        frames_in_flight: usize,
        timed_passes: u32,
    ) -> Result<FrameDriver> {
        Ok(FrameDriver {
            ring: FrameRing::new(ctx, frames_in_flight, timed_passes)?,
            state: GraphState::new(),
            resources: GraphResources::new(ctx),
        })
    }

    /// Frames in flight.
    pub fn frames_in_flight(&self) -> usize {
        self.ring.len()
    }

    /// One frame: `declare` adds the frame's passes to the graph (the [`Frame`] gives its
    /// number and slot); the graph is compiled and executed, and the frame submitted.
    pub fn frame<'a, T>(
        &mut self,
        declare: impl for<'g> FnOnce(&mut Frame<'_>, &mut RenderGraph<'g, 'a>) -> Result<T>,
    ) -> Result<Rendered<T>> {
        self.frame_inspect(declare, |_, _| Ok(()))
    }

    /// [`FrameDriver::frame`], with `inspect` called on the compiled graph (its plan) before it
    /// executes.
    pub fn frame_inspect<'a, T>(
        &mut self,
        declare: impl for<'g> FnOnce(&mut Frame<'_>, &mut RenderGraph<'g, 'a>) -> Result<T>,
        inspect: impl FnOnce(&CompiledGraph<'_, 'a>, &mut T) -> Result<()>,
    ) -> Result<Rendered<T>> {
        let Self {
            ring,
            state,
            resources,
        } = self;
        let mut slot = (0, 0);
        let (value, timeline, timings) = ring.record(|frame| {
            slot = (frame.number, frame.slot);
            let mut g = RenderGraph::new(state);
            let mut value = declare(frame, &mut g)?;
            let compiled = g.compile()?;
            inspect(&compiled, &mut value)?;
            compiled.execute(frame, resources)?;
            Ok(value)
        })?;
        Ok(Rendered {
            value,
            number: slot.0,
            slot: slot.1,
            timeline,
            timings,
        })
    }

    /// Waits for every frame in flight; returns the last frame's pass timings.
    pub fn finish(&mut self) -> Result<Vec<PassTiming>> {
        self.ring.finish()
    }

    /// Waits for the GPU to reach `timeline` (a [`Rendered::timeline`]).
    pub fn wait(&self, timeline: u64) -> Result<()> {
        self.ring.wait(timeline)
    }

    /// The graph's state across frames (history images, caches).
    pub fn state(&mut self) -> &mut GraphState {
        &mut self.state
    }

    /// The pooled transient resources.
    pub fn resources(&mut self) -> &mut GraphResources {
        &mut self.resources
    }
}
