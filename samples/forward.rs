//! The first lit sample: a procedural scene (ground, three boxes, a sphere) under one directional
//! light, Blinn-Phong shaded into HDR, then the display transform, rendered headless to a PNG.
//! With `--scene file.gltf` it renders that file instead (its camera and lights).
//!
//! `cargo run --release --bin forward -- --size 1280x720 --frames 100 --validation --timings`
#![forbid(unsafe_code)]

use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::procedural;
use texmap::vk::Context;
use texmap::Result;

struct Forward {
    lit: LitRenderer,
    /// The lit frame's optional steps (`--vignette`).
    frame: samples::FrameOptions,
    animate: bool,
}

impl Sample for Forward {
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    const NAME: &'static str = "forward";

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = args.scene_or(|| procedural::forward_demo(0.0))?;
        Ok(Self {
            lit: args.lit_renderer(ctx, scene, frames_in_flight, args.lit_options(false))?,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
            animate: args.scene.is_none(),
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        if self.animate {
            // The tall box turns with time; only transforms change, the geometry stays uploaded.
            let animated = procedural::forward_demo(info.time);
            for (o, a) in self.lit.scene.objects.iter_mut().zip(animated.objects) {
                o.transform = a.transform;
            }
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
    samples::main::<Forward>()
}
