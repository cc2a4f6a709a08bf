//! Renders any glTF 2.0 file (.gltf or .glb) headless with the file's first camera and its
//! lights, or a camera framing the scene and a default light when the file has none, lit by the
//! environment too (image-based lighting: the procedural sky, or `--env file.hdr`; a file
//! given `--env` and no light of its own gets no default light).
//!
//! `cargo run --release --bin gltf_viewer -- --scene model.glb --out model.png`
//!
//! A file's animations play (`--animation NAME|INDEX|all|none`, `--time T`, `--speed K`,
//! `--dt S`): node translation, rotation and scale; skins and morph-weight tracks are named in a
//! warning and not played.
//!
//! Without `--scene` it shows the embedded texture-mapping demo (textured, normal-mapped
//! procedural shapes), so the showcase can run it with no files.
#![forbid(unsafe_code)]

use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::procedural;
use texmap::vk::Context;
use texmap::Result;

struct Viewer {
    lit: LitRenderer,
    /// The lit frame's optional steps (`--vignette`).
    frame: samples::FrameOptions,
    /// Animation playback and the clips that play.
    anim: samples::AnimArgs,
    clips: Vec<usize>,
}

impl Sample for Viewer {
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    const NAME: &'static str = "gltf_viewer";

    const IBL: bool = true;

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let options = args.lit_options_ibl(false, true);
        // A model given an environment to be lit by is lit by it alone: no default sun.
        let default_light = !(options.ibl.is_some() && args.env.env.is_some());
        let scene = args.scene_or_lit(procedural::material_demo, default_light)?;
        let clips = args.anim.clips(&scene)?;
        Ok(Self {
            anim: args.animation(),
            clips,
            lit: args.lit_renderer(ctx, scene, frames_in_flight, options)?,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        self.anim.pose(&mut self.lit.scene, &self.clips, info.number);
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
    samples::main::<Viewer>()
}
