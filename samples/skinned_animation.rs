//! Skinned animation: a skinned model placed three times on a floor under a shadow-casting
//! point light, each copy at its own clip time, skinned on the GPU once per frame
//! (`texmap::passes::skinning`) before the shadow map and the lighting draw it. Without
//! `--scene` the model is the engine's own skinned tube swaying on a chain of joints; with it,
//! any skinned or animated glTF file (its first clip, or `--animation`):
//!
//! `cargo run --release --bin skinned_animation -- --scene Fox.gltf --time 0.5`
//!
//! Time advances by `--dt` × `--speed` per frame from `--time`.
#![forbid(unsafe_code)]

use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::animation::Playing;
use texmap::scene::procedural;
use texmap::vk::Context;
use texmap::{Error, Result};

/// Copies of the model in the row.
const COPIES: usize = 3;

struct Skinned {
    lit: LitRenderer,
    frame: samples::FrameOptions,
    anim: samples::AnimArgs,
    /// Per copy: the clips that play (indices into the merged scene's clips) and the copy's
    /// time offset.
    copies: Vec<(Vec<usize>, f32)>,
}

impl Sample for Skinned {
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    const NAME: &'static str = "skinned_animation";

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let model = args.scene_or_lit(|| procedural::skinned_tube(0.25, 3.0, 5), false)?;
        if model.animations.clips.is_empty() {
            return Err(Error::Invalid(
                "skinned_animation: the scene has no animation to play (give a skinned or animated glTF file)".into(),
            ));
        }
        // The clips of the model that play (by the model's own indices), and its length.
        let own = args.anim.clips(&model)?;
        let length = own
            .iter()
            .map(|&c| model.animations.clips[c].duration())
            .fold(0.0, f32::max);
        let (scene, ranges) = procedural::skinned_demo(model, COPIES);
        let copies = ranges
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let clips = own.iter().map(|c| r.start + c).collect();
                (clips, length * k as f32 / COPIES as f32)
            })
            .collect();
        let options = args.lit_options(true);
        Ok(Self {
            lit: args.lit_renderer(ctx, scene, frames_in_flight, options)?,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
            anim: args.animation(),
            copies,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        let t = self.anim.time_at(info.number);
        let playing: Vec<Playing> = self
            .copies
            .iter()
            .flat_map(|(clips, offset)| {
                clips.iter().map(move |&clip| Playing {
                    clip,
                    time: t + offset,
                    weight: 1.0,
                    looping: true,
                })
            })
            .collect();
        self.lit.scene.animate(&playing);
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
    samples::main::<Skinned>()
}
