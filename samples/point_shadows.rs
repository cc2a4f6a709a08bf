//! Omnidirectional shadows from a point light: a cube of six 90° shadow maps, rendered in one
//! layered pass (`gl_Layer` from the vertex shader) or as six passes (`--cube six`), sampled with
//! the direction from the light. Every shadow knob of `shadow_mapping` applies.
//!
//! ```text
//! point_shadows --shadow-size 1024 --cube six --view shadow
//! point_shadows --scene file.glb     # the file's first shadow-casting light and camera
//! ```
#![forbid(unsafe_code)]

use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::procedural::{self, ShadowLight};
use texmap::vk::Context;
use texmap::Result;

struct PointShadows {
    lit: LitRenderer,
    /// The lit frame's optional steps (`--vignette`).
    frame: samples::FrameOptions,
}

impl Sample for PointShadows {
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    const NAME: &'static str = "point_shadows";

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = args.scene_or(|| procedural::shadow_demo(ShadowLight::Point))?;
        Ok(Self {
            lit: args.lit_renderer(ctx, scene, frames_in_flight, args.lit_options(true))?,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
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
    samples::main::<PointShadows>()
}
