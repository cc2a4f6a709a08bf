//! The surface-map samples (bump, normal, specular, opacity and light maps): a scene built by
//! the technique (embedded, or `--scene`), drawn with the lit frame. Each binary is a [`Demo`]
//! (its name, whether shadows are on by default and how its scene is made) run by
//! [`DemoSample`].

use std::io::Write as _;

use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::Scene;
use texmap::vk::Context;
use texmap::Result;

use crate::{FrameInfo, FrameOptions, Sample, SampleArgs};

/// What a surface-map sample shows.
pub trait Demo {
    /// The binary's name (default output `out/<name>.png`).
    const NAME: &'static str;
    /// Whether shadows are on without `--shadows`.
    const SHADOWS: bool = false;
    /// Whether image-based lighting is on without `--ibl`.
    const IBL: bool = false;
    /// The scene: the technique's embedded one, or `--scene` (through [`SampleArgs::scene_or`],
    /// which applies the surface-map options).
    fn scene(args: &SampleArgs) -> Result<Scene>;
}

/// A [`Demo`] as a [`Sample`].
pub struct DemoSample<D: Demo> {
    lit: LitRenderer,
    frame: FrameOptions,
    /// Animation playback (a `--scene` file's clips) and the clips that play.
    anim: crate::AnimArgs,
    clips: Vec<usize>,
    _demo: std::marker::PhantomData<D>,
}

impl<D: Demo> Sample for DemoSample<D> {
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    const NAME: &'static str = D::NAME;

    const IBL: bool = D::IBL;

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = D::scene(args)?;
        let clips = args.anim.clips(&scene)?;
        Ok(Self {
            anim: args.animation(),
            clips,
            lit: args.lit_renderer(
                ctx,
                scene,
                frames_in_flight,
                args.lit_options_ibl(D::SHADOWS, D::IBL),
            )?,
            frame: FrameOptions::new(ctx, args, frames_in_flight)?,
            _demo: std::marker::PhantomData,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        self.anim.pose(&mut self.lit.scene, &self.clips, info.number);
        self.lit.update(info.slot, info.extent)
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>> {
        crate::lit_frame(&self.lit, g, info.slot, info.extent, &self.frame).map(Some)
    }

    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        self.frame.float_image()
    }
}

/// A progress bar on stderr for a long CPU job (shown when stderr is a terminal or `forced`, and
/// only once the job has run for a second).
pub fn progress_bar(label: &'static str, forced: bool) -> impl Fn(f32) + Sync {
    use std::io::IsTerminal as _;
    let on = forced || std::io::stderr().is_terminal();
    let start = std::time::Instant::now();
    move |fraction: f32| {
        let elapsed = start.elapsed().as_secs_f64();
        if !on || elapsed < 1.0 {
            return;
        }
        let done = (fraction.clamp(0.0, 1.0) * 30.0) as usize;
        let eta = if fraction > 0.0 {
            elapsed / fraction as f64 * (1.0 - fraction as f64)
        } else {
            0.0
        };
        let _ = write!(
            std::io::stderr(),
            "\r{label} [{}{}] {:3.0}%, {elapsed:.1} s, ETA {eta:.1} s{}",
            "#".repeat(done),
            " ".repeat(30 - done),
            fraction * 100.0,
            if fraction >= 1.0 { "\n" } else { " " }
        );
    }
}
