//! Shadow mapping (Williams 1978) for directional and spot lights: a depth pass from the light,
//! then the comparison w ≤ w' + ε in the lighting pass, with every knob on the command line.
//!
//! ```text
//! shadow_mapping --light spot --shadow-size 1024 --filter pcf3 --bias auto
//! shadow_mapping --bias none --view shadow            # acne: the negative control
//! shadow_mapping --scene file.glb                     # KHR_lights_punctual lights and camera
//! ```
#![forbid(unsafe_code)]

use engine::graph::{ImageHandle, RenderGraph};
use engine::passes::lit::LitRenderer;
use engine::sample::{FrameInfo, Sample, SampleArgs};
use engine::scene::procedural;
use engine::vk::Context;
use engine::Result;

struct ShadowMapping {
    lit: LitRenderer,
}

impl Sample for ShadowMapping {
    const NAME: &'static str = "shadow_mapping";

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = args.scene_or(|| procedural::shadow_demo(args.light))?;
        Ok(Self {
            lit: LitRenderer::with_options(ctx, scene, frames_in_flight, args.lit_options(true))?,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        self.lit.update(info.slot, info.extent)
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<ImageHandle> {
        self.lit.frame(g, info.slot, info.extent)
    }
}

fn main() -> std::process::ExitCode {
    engine::sample::main::<ShadowMapping>()
}
