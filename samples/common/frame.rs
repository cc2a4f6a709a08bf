//! The lit samples' frame, declared over the engine's graph functions in the order the
//! techniques run: shadow maps → probe captures → lighting → vignette → grain → display. Every pass is
//! declared only when the scene and the command line ask for it, and anything the display does
//! not read is culled by the graph.

use std::cell::Cell;

use ash::vk;
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::{FrameHooks, LitRenderer};
use texmap::passes::readback::Readback;
use texmap::passes::{grain, vignette};
use texmap::view::{linear_format, ViewMode};
use texmap::vk::Context;
use texmap::Result;

use crate::SampleArgs;

/// The command line's choices for the lit frame's optional steps (a new post effect is a field
/// here and a step in [`lit_frame`], not an edit of every sample).
#[derive(Default)]
pub struct FrameOptions {
    /// `--vignette`: strength of the cos⁴ vignette (0: none, no pass).
    pub vignette: f32,
    /// `--grain`: strength of the film grain (0: none, no pass).
    pub grain: f32,
    /// Frames the grain has been drawn in (its seed: a new pattern each frame).
    grain_frames: Cell<u32>,
    /// `--float-out`: a readback per frame slot of the linear image the view shows.
    float: Vec<Readback>,
    /// The slot of the last frame that read the linear image back.
    float_slot: Cell<usize>,
}

impl FrameOptions {
    /// The options `args` asks for (`frames_in_flight` readbacks when `--float-out` is given).
    pub fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let float = match &args.float_out {
            Some(_) => (0..frames_in_flight.max(1))
                .map(|i| {
                    Readback::new(
                        ctx,
                        &format!("float readback {i}"),
                        linear_format(args.view),
                        args.size,
                    )
                })
                .collect::<Result<_>>()?,
            None => Vec::new(),
        };
        Ok(Self {
            vignette: args.vignette,
            grain: args.grain,
            grain_frames: Cell::new(0),
            float,
            float_slot: Cell::new(0),
        })
    }

    /// The last frame's linear image (RGBA f32, rows top first) when `--float-out` was given.
    pub fn float_image(&self) -> Result<Option<Vec<f32>>> {
        match self.float.get(self.float_slot.get()) {
            Some(r) => Ok(Some(r.rgba_f32()?)),
            None => Ok(None),
        }
    }
}

/// The lit frame of `lit` at `extent` for frame slot `slot`, with the optional steps of `options`
/// at the standard frame's "after lighting" hook point.
pub fn lit_frame<'a>(
    lit: &'a LitRenderer,
    g: &mut RenderGraph<'_, 'a>,
    slot: usize,
    extent: vk::Extent2D,
    options: &'a FrameOptions,
) -> Result<ImageHandle> {
    lit.frame_with(g, slot, extent, &SampleHooks { lit, options, slot })
}

/// The samples' steps between lighting and tonemapping.
struct SampleHooks<'a> {
    lit: &'a LitRenderer,
    options: &'a FrameOptions,
    slot: usize,
}

impl<'a> FrameHooks<'a> for SampleHooks<'a> {
    fn uses_linear(&self) -> bool {
        let lit = self.lit.options().view == ViewMode::Lit;
        (lit && (self.options.vignette > 0.0 || self.options.grain > 0.0))
            || self.options.float.get(self.slot).is_some()
    }

    fn after_lighting(
        &self,
        g: &mut RenderGraph<'_, 'a>,
        mut hdr: ImageHandle,
        extent: vk::Extent2D,
    ) -> Result<ImageHandle> {
        let (lit, options) = (self.lit, self.options);
        // Vignetting darkens the lit image; the debug views are data.
        if options.vignette > 0.0 && lit.options().view == ViewMode::Lit {
            let inputs = vignette::Inputs {
                hdr,
                extent,
                camera: &lit.scene.camera,
                strength: options.vignette,
            };
            hdr = vignette::add(g, lit.context(), inputs)?;
        }
        if options.grain > 0.0 && lit.options().view == ViewMode::Lit {
            let seed = options.grain_frames.get() % (grain::MAX_SEED + 1);
            options.grain_frames.set(seed + 1);
            let inputs = grain::Inputs {
                hdr,
                extent,
                strength: options.grain,
                seed,
            };
            hdr = grain::add(g, lit.context(), inputs)?;
        }
        if let Some(r) = options.float.get(self.slot) {
            r.add(g, hdr);
            options.float_slot.set(self.slot);
        }
        Ok(hdr)
    }
}
