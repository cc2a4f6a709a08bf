//! Cascaded shadow maps on a 200 m level: the sun's shadow split into cascades along the
//! camera's view depth, each an orthographic map fitted to its slice (bounding sphere, snapped to
//! whole texels so a moving camera does not make the shadows shimmer), drawn as the layers of
//! one depth image by one layered pass, blended across cascade boundaries. The camera flies low
//! down the level (`procedural::level_flight`); every shadow knob of `shadow_mapping` applies.
//!
//! ```text
//! cascaded_shadows --cascades 4 --cascade-split practical:0.75 --shadow-distance 150
//! cascaded_shadows --cascade-stabilize off --frames 120      # the shimmer stabilisation removes
//! cascaded_shadows --view cascades                           # a colour per cascade
//! cascaded_shadows --cascades 0 --shadow-size 2048           # one map fitted to the level
//! cascaded_shadows --time 6.5                                # the flight 6.5 s in
//! cascaded_shadows --scene level.glb                         # a file's sun and camera
//! ```
#![forbid(unsafe_code)]

use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::procedural;
use texmap::vk::Context;
use texmap::Result;

/// Cascades when `--cascades` is not given.
const DEFAULT_CASCADES: u32 = 4;

struct CascadedShadows {
    lit: LitRenderer,
    /// The lit frame's optional steps (`--vignette`).
    frame: samples::FrameOptions,
    /// Whether the camera flies the level's path (the embedded level, headless, no `--orbit`).
    fly: bool,
    /// The flight's time at frame 0 (`--time`).
    start: f32,
}

impl Sample for CascadedShadows {
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    const NAME: &'static str = "cascaded_shadows";

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = args.scene_or(procedural::cascade_level)?;
        let mut options = args.lit_options(true);
        options.shadows = args.shadow_settings_cascaded(true, DEFAULT_CASCADES);
        Ok(Self {
            lit: args.lit_renderer(ctx, scene, frames_in_flight, options)?,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
            fly: args.scene.is_none() && args.orbit.is_none() && !args.window,
            start: args.anim.time,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        if self.fly {
            self.lit.scene.camera = procedural::level_flight(self.start + info.time);
        }
        self.lit.update(info.slot, info.extent)
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>> {
        samples::lit_frame(&self.lit, g, info.slot, info.extent, &self.frame).map(Some)
    }

    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        self.frame.float_image()
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<CascadedShadows>()
}
