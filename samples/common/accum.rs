//! The sample every accumulation effect shares: one command line (`--samples`, `--pattern`,
//! `--aa`, `--aperture`, `--focus`, `--shutter`, `--motion`, `--camera-motion`, `--area-light`,
//! `--accum-format`, `--float-out`, `--view lit|unlit|shadow`), each effect's binary choosing
//! its defaults and embedded scene. Every effect works in every binary.

use std::marker::PhantomData;

use glam::Vec3;

use crate::{FrameInfo, Sample, SampleArgs, Toggle};
use texmap::effects::renderer::AccumRenderer;
use texmap::effects::{first_mesh_node, AccumSettings, AreaLight, ObjectMotion};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::scene::{Light, Scene};
use texmap::vk::Context;
use texmap::Result;

/// An embedded scene and its motion (velocities: world units and radians per second).
pub struct Embedded {
    /// The scene.
    pub scene: Scene,
    /// Per object: (index, velocity, angular velocity as axis × rad/s in object space).
    pub velocities: Vec<(usize, Vec3, Vec3)>,
    /// Camera velocity.
    pub camera_velocity: Vec3,
}

impl Embedded {
    /// A still scene.
    pub fn still(scene: Scene) -> Self {
        Self {
            scene,
            velocities: Vec::new(),
            camera_velocity: Vec3::ZERO,
        }
    }
}

/// One accumulation effect's binary: its name, defaults and embedded scene.
pub trait Effect {
    /// Sample name (output file names).
    const NAME: &'static str;
    /// `--samples` default.
    const SAMPLES: u32;
    /// `--shutter` default in seconds (0: no motion blur unless asked for).
    const SHUTTER: f32 = 0.0;
    /// The embedded scene.
    fn embedded(args: &SampleArgs) -> Embedded;
    /// `--aperture` default as a fraction of the distance to the plane of focus (0: a pinhole).
    const APERTURE: f32 = 0.0;
    /// The area light used without `--area-light`.
    fn area_light(_scene: &Scene, _embedded: bool) -> Option<AreaLight> {
        None
    }
}

/// The default area light for a scene: a square of side `side` (a fraction of the scene's
/// radius) centred on the first light and facing the scene's centre; a directional light's
/// square sits two radii from the centre toward the light; without lights, above the scene.
pub fn area_light_around_first_light(scene: &Scene, side: f32) -> Option<AreaLight> {
    let (lo, hi) = scene.bounds();
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let pos = match scene.lights.first() {
        Some(Light::Point { position, .. }) | Some(Light::Spot { position, .. }) => *position,
        Some(Light::Directional { direction, .. }) => center + *direction * 2.0 * radius,
        None => center + Vec3::Y * 1.5 * radius,
    };
    let n = (center - pos).normalize_or(Vec3::NEG_Y);
    let u = n.any_orthonormal_vector() * (side * radius * 0.5);
    let v = n.cross(u);
    AreaLight::new([pos - u - v, pos + u - v, pos + u + v, pos - u + v]).ok()
}

/// The accumulation sample of effect `E`.
pub struct AccumSample<E> {
    renderer: AccumRenderer,
    /// The camera the runner moves (`--orbit`, the window); handed to the renderer each frame.
    camera: texmap::scene::Camera,
    /// This frame's sub-frame.
    sub: Option<texmap::effects::renderer::Subframe>,
    _effect: PhantomData<E>,
}

impl<E: Effect> Sample for AccumSample<E> {
    const NAME: &'static str = E::NAME;
    const ACCUMULATES: bool = true;

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let a = &args.accum;
        for (flag, v) in [("--vignette", args.vignette), ("--grain", args.grain)] {
            if v > 0.0 {
                return Err(texmap::Error::Invalid(format!(
                    "{flag} applies to the lit samples, not to the accumulation samples"
                )));
            }
        }
        let embedded = match &args.scene {
            Some(_) => Embedded::still(args.scene_or(Scene::default)?),
            None => E::embedded(args),
        };
        let scene = embedded.scene;
        let asked_motion = a.motion.is_some() || a.camera_motion.is_some();
        let shutter = a.shutter.unwrap_or(if asked_motion { 1.0 } else { E::SHUTTER });
        if !(shutter.is_finite() && shutter >= 0.0) {
            return Err(texmap::Error::Invalid(format!(
                "--shutter must be >= 0 seconds, not {shutter}"
            )));
        }
        let mut motions: Vec<ObjectMotion> = match a.motion {
            Some(d) => first_mesh_node(&scene)
                .into_iter()
                .map(|object| ObjectMotion {
                    object,
                    translation: d,
                    rotation: Vec3::ZERO,
                })
                .collect(),
            None => embedded
                .velocities
                .iter()
                .map(|&(object, v, w)| ObjectMotion {
                    object,
                    translation: v * shutter,
                    rotation: w * shutter,
                })
                .collect(),
        };
        motions.retain(|m| m.translation != Vec3::ZERO || m.rotation != Vec3::ZERO);
        let camera_motion = a.camera_motion.unwrap_or(embedded.camera_velocity * shutter);
        let area_light = match a.area_light {
            Some(l) => Some(l),
            None => E::area_light(&scene, args.scene.is_none()),
        };
        // The default aperture scales with the focus distance: autofocus once, here, if needed
        // (the renderer autofocuses itself only when given an aperture and no focus).
        let (aperture, focus) = match a.aperture {
            Some(r) => (r, a.focus),
            None if E::APERTURE > 0.0 => {
                let f = a.focus.unwrap_or_else(|| texmap::effects::autofocus(&scene));
                (E::APERTURE * f, Some(f))
            }
            None => (0.0, a.focus),
        };
        let settings = AccumSettings {
            samples: a.samples.unwrap_or(E::SAMPLES),
            pattern: a.pattern,
            seed: a.seed,
            antialias: a.aa == Toggle::On,
            aperture,
            focus,
            motion_blur: shutter > 0.0 && (!motions.is_empty() || camera_motion != Vec3::ZERO),
            motions,
            camera_motion,
            area_light,
            format: a.accum_format,
            method: a.accum_method,
        };
        let options = args.lit_options(true);
        let mut renderer = AccumRenderer::new(
            ctx,
            scene,
            frames_in_flight,
            options,
            settings,
            args.size,
            args.float_out.is_some(),
        )?;
        // Interactive windows accumulate progressively (restart on a camera move, hold when
        // converged); scripted runs (--frames, headless) return completed images only.
        renderer.set_progressive(args.windowed().unwrap_or(false) && args.frames.is_none());
        Ok(Self {
            camera: renderer.camera(),
            renderer,
            sub: None,
            _effect: PhantomData,
        })
    }

    fn frame_count(&self, args: &SampleArgs) -> u32 {
        args.frames.unwrap_or(1).saturating_mul(self.renderer.samples())
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        self.renderer.set_camera(self.camera);
        let sub = self.renderer.next_subframe();
        self.sub = Some(sub);
        self.renderer.update(info.slot, info.extent, sub)
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>> {
        let sub = self
            .sub
            .ok_or_else(|| texmap::Error::Invalid("accumulation frame declared before its update".into()))?;
        self.renderer.frame(g, info.slot, info.extent, sub)
    }

    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.camera)
    }

    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        self.renderer.float_image()
    }
}
