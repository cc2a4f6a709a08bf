//! The first lit sample: a procedural scene (ground, three boxes, a sphere) under one directional
//! light, Blinn-Phong shaded into HDR, then the display transform, rendered headless to a PNG.
//!
//! `cargo run --release --bin forward -- --size 1280x720 --frames 100 --validation --timings`
#![forbid(unsafe_code)]

use engine::graph::{ImageHandle, RenderGraph};
use engine::passes::forward::{ForwardPass, FrameUniforms};
use engine::passes::tonemap::TonemapPass;
use engine::sample::{FrameInfo, Sample, SampleArgs};
use engine::scene::{procedural, GpuScene, Scene};
use engine::vk::{Buffer, BufferDesc, Context, MemoryLocation};
use engine::Result;

struct Forward {
    scene: Scene,
    gpu: GpuScene,
    forward: ForwardPass,
    tonemap: TonemapPass,
    /// One uniform buffer per frame in flight.
    uniforms: Vec<Buffer>,
}

impl Sample for Forward {
    const NAME: &'static str = "forward";

    fn new(ctx: &Context, _args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = procedural::forward_demo(0.0);
        let gpu = GpuScene::upload(ctx, &scene)?;
        let uniforms = (0..frames_in_flight)
            .map(|i| {
                ctx.create_buffer(&BufferDesc {
                    name: format!("frame uniforms {i}"),
                    size: std::mem::size_of::<FrameUniforms>() as u64,
                    usage: ash::vk::BufferUsageFlags::UNIFORM_BUFFER,
                    location: MemoryLocation::CpuToGpu,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            scene,
            gpu,
            forward: ForwardPass::new(ctx)?,
            tonemap: TonemapPass::new(ctx)?,
            uniforms,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        // The tall box turns with time; only transforms change, the geometry stays uploaded.
        let animated = procedural::forward_demo(info.time);
        for (o, a) in self.scene.objects.iter_mut().zip(animated.objects) {
            o.transform = a.transform;
        }
        let aspect = info.extent.width as f32 / info.extent.height as f32;
        let u = FrameUniforms::new(&self.scene, aspect);
        self.uniforms[info.slot].write(0, bytemuck::bytes_of(&u))
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<ImageHandle> {
        let hdr = self
            .forward
            .add(g, &self.scene, &self.gpu, &self.uniforms[info.slot], info.extent);
        Ok(self.tonemap.add(g, hdr, info.extent, 1.0))
    }
}

fn main() -> std::process::ExitCode {
    engine::sample::main::<Forward>()
}
