//! Effects built on the accumulation buffer (Haeberli and Akeley 1990): anti-aliasing, motion
//! blur, depth of field and soft shadows, alone or together in one accumulation.
//!
//! Each accumulated image is the average of N sub-frames. Sub-frame i draws the scene with
//! - a sub-pixel jitter of the projection (anti-aliasing: a box filter of exactly one pixel),
//! - an eye position on a disk of radius `aperture` in the camera's right/up plane, the window
//!   fixed on the plane of focus (depth of field: a thin lens),
//! - an instant τ in the shutter interval (motion blur: object and camera motion),
//! - a point on an area light, which renders its own shadow map (soft shadows),
//!
//! and is added to the buffer with weight 1/N; the last one returns the buffer with scale 1.
//! The positions come from one N-point [`Pattern`] in [0, 1)², shuffled independently per
//! dimension (fixed seeds) so that jitter, lens and light positions are not correlated; the
//! shutter instants are the N strata (i + ½)/N in shuffled order (uniform in each stratum for
//! the random pattern).

#![forbid(unsafe_code)]

pub mod pattern;
pub mod renderer;

use glam::{Mat4, Quat, Vec2, Vec3};

use crate::error::{Error, Result};
use crate::passes::accumulate::AccumFormat;
pub use crate::scene::area_light::{parse_vec3, AreaLight};
use crate::scene::Scene;
pub use pattern::Pattern;

/// An object's motion over the shutter interval: from its transform at the opening to
/// `translation` further (world space) and `rotation` (axis × angle in radians, about the
/// object's own origin) turned at the closing, linearly in between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectMotion {
    /// Index into [`Scene::objects`].
    pub object: usize,
    /// World-space translation over the shutter.
    pub translation: Vec3,
    /// Rotation over the shutter, axis × angle (object space).
    pub rotation: Vec3,
}

impl ObjectMotion {
    /// The transform at shutter fraction `tau` ∈ [0, 1] of an object whose transform at the
    /// opening is `base`.
    pub fn at(&self, base: Mat4, tau: f32) -> Mat4 {
        let angle = self.rotation.length() * tau;
        let spin = if angle > 0.0 {
            Mat4::from_quat(Quat::from_axis_angle(self.rotation.normalize(), angle))
        } else {
            Mat4::IDENTITY
        };
        Mat4::from_translation(self.translation * tau) * base * spin
    }
}

/// The objects of a scene's first mesh node (the lowest glTF node index; object 0 for scenes
/// not from glTF): the ones `--motion` moves.
pub fn first_mesh_node(scene: &Scene) -> Vec<usize> {
    let first = scene.objects.iter().filter_map(|o| o.node).min();
    match first {
        Some(n) => (0..scene.objects.len())
            .filter(|&i| scene.objects[i].node == Some(n))
            .collect(),
        None if scene.objects.is_empty() => Vec::new(),
        None => vec![0],
    }
}

/// The default plane of focus: the depth (along the view direction) of the surface under the
/// image centre, found by a CPU ray cast (a camera's autofocus); without a hit, the depth of the
/// scene's bounds centre; failing both, the camera's target distance. (glTF cameras have no
/// target: theirs is one unit ahead, no use as a focus distance.)
pub fn autofocus(scene: &Scene) -> f32 {
    let cam = &scene.camera;
    let fwd = (cam.target - cam.eye).normalize_or(Vec3::NEG_Z);
    let bvh = crate::reference::Bvh::new(scene);
    let hit = bvh.closest(cam.eye, fwd, cam.far).map(|h| h.t);
    let (lo, hi) = scene.bounds();
    let center = ((lo + hi) * 0.5 - cam.eye).dot(fwd);
    [hit.unwrap_or(f32::NAN), center, cam.target_distance()]
        .into_iter()
        .find(|d| d.is_finite() && *d > cam.near)
        .unwrap_or(1.0)
}

/// Everything the accumulation effects need to know.
#[derive(Debug, Clone, PartialEq)]
pub struct AccumSettings {
    /// Sub-frames per accumulated image.
    ///
    /// Default: `16`.
    pub samples: u32,
    /// Where the sub-frames' positions come from.
    ///
    /// Default: `Pattern::Halton`.
    pub pattern: Pattern,
    /// Seed of the random pattern and of the per-dimension shuffles.
    ///
    /// Default: `1`.
    pub seed: u64,
    /// Jitter the projection within the pixel (anti-aliasing).
    ///
    /// Default: `true`.
    pub antialias: bool,
    /// Thin-lens radius in world units (0: a pinhole, no depth of field).
    ///
    /// Default: `0.0`.
    pub aperture: f32,
    /// Distance of the plane of focus (None: [`autofocus`]).
    ///
    /// Default: `None`.
    pub focus: Option<f32>,
    /// Motion blur on: objects and the camera move as `motions` and `camera_motion` say over
    /// the shutter interval.
    ///
    /// Default: `false`.
    pub motion_blur: bool,
    /// Object motions over the shutter.
    ///
    /// Default: `Vec::new()`.
    pub motions: Vec<ObjectMotion>,
    /// Translation of the eye and target over the shutter.
    ///
    /// Default: `Vec3::ZERO`.
    pub camera_motion: Vec3,
    /// The area light that replaces the scene's first light (soft shadows).
    ///
    /// Default: `None`.
    pub area_light: Option<AreaLight>,
    /// Precision of the buffer.
    ///
    /// Default: `AccumFormat::Rgba32F`.
    pub format: AccumFormat,
    /// How adds run (blend or compute).
    ///
    /// Default: `crate::passes::accumulate::AccumMethod::Blend`.
    pub method: crate::passes::accumulate::AccumMethod,
}

impl Default for AccumSettings {
    fn default() -> Self {
        Self {
            samples: 16,
            pattern: Pattern::Halton,
            seed: 1,
            antialias: true,
            aperture: 0.0,
            focus: None,
            motion_blur: false,
            motions: Vec::new(),
            camera_motion: Vec3::ZERO,
            area_light: None,
            format: AccumFormat::Rgba32F,
            method: crate::passes::accumulate::AccumMethod::Blend,
        }
    }
}

/// One sub-frame's sample of every dimension.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SubFrame {
    /// Projection jitter in pixels, each component in [−½, ½) (zero without anti-aliasing).
    pub pixel: Vec2,
    /// Eye offset on the lens in world units (right, up); zero for a pinhole.
    pub lens: Vec2,
    /// Shutter fraction in [0, 1) (zero without motion blur).
    pub time: f32,
    /// Area-light parameters in [0, 1)².
    pub light: Vec2,
    /// Weight in the buffer (1/N).
    pub weight: f32,
}

/// The N sub-frames of `settings`.
pub fn subframes(settings: &AccumSettings) -> Result<Vec<SubFrame>> {
    let n = settings.samples;
    if !(settings.aperture.is_finite() && settings.aperture >= 0.0) {
        return Err(Error::Invalid(format!(
            "--aperture must be a finite radius >= 0, not {}",
            settings.aperture
        )));
    }
    if let Some(f) = settings.focus {
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::Invalid(format!("--focus must be a distance > 0, not {f}")));
        }
    }
    let base = pattern::points(settings.pattern, n, settings.seed)?;
    let mut rng = pattern::Rng::new(settings.seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x5EED);
    let lens_order = rng.permutation(n as usize);
    let light_order = rng.permutation(n as usize);
    let time_order = rng.permutation(n as usize);
    let random = settings.pattern == Pattern::Random;
    let halton = settings.pattern == Pattern::Halton;
    // Halton: every dimension from its own prime bases (jitter 2, 3; lens 5, 7; light 11, 13;
    // shutter 17), jointly a 7-D Halton sequence, so the pairs are as uniform as each set.
    // Other patterns: the same point set in an independent shuffle per dimension.
    let h = |i: usize, base: u64| pattern::centred_radical_inverse(i as u64, base, n as u64) as f32;
    let lens_point = |i: usize| {
        if halton {
            Vec2::new(h(i, 5), h(i, 7))
        } else {
            base[lens_order[i]]
        }
    };
    let light_point = |i: usize| {
        if halton {
            Vec2::new(h(i, 11), h(i, 13))
        } else {
            base[light_order[i]]
        }
    };
    Ok((0..n as usize)
        .map(|i| SubFrame {
            pixel: if settings.antialias {
                base[i] - Vec2::splat(0.5)
            } else {
                Vec2::ZERO
            },
            lens: if settings.aperture > 0.0 {
                pattern::concentric_disk(lens_point(i)) * settings.aperture
            } else {
                Vec2::ZERO
            },
            time: if !settings.motion_blur {
                0.0
            } else if random {
                rng.next_f32()
            } else if halton {
                h(i, 17)
            } else {
                (time_order[i] as f32 + 0.5) / n as f32
            },
            light: if settings.area_light.is_some() {
                light_point(i)
            } else {
                Vec2::splat(0.5)
            },
            weight: 1.0 / n as f32,
        })
        .collect())
}

/// `scene` with its first light replaced by the area light's centre sample (so that pipelines
/// are specialised for the sampled light's kind), or added when it has none.
pub fn with_area_light(mut scene: Scene, area: &AreaLight) -> Scene {
    let target = {
        let (lo, hi) = scene.bounds();
        (lo + hi) * 0.5
    };
    let light = area.sample_light(Vec2::splat(0.5), scene.lights.first(), target);
    if scene.lights.is_empty() {
        scene.lights.push(light);
    } else {
        scene.lights[0] = light;
    }
    scene
}

/// The accumulation buffer's quality knob (`texmap::quality`): sub-frames per accumulated image.
/// The reference is 64 (a calibration renders every configuration some twenty times).
pub const QUALITY: crate::knobs::Technique = crate::knobs::Technique {
    name: "accumulation",
    knobs: &[crate::knobs::Knob {
        flag: "samples",
        values: &["4", "8", "16"],
        reference: "64",
        passes: &["accumulate"],
    }],
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_light_parsing_and_validation() {
        let a = AreaLight::parse("0,2,0 1,2,0 1,2,1 0,2,1").unwrap();
        assert!((a.area() - 1.0).abs() < 1e-6);
        assert_eq!(a.center(), Vec3::new(0.5, 2.0, 0.5));
        assert!(AreaLight::parse("0,2,0 1,2,0 1,2,1").is_err());
        assert!(
            AreaLight::parse("0,2,0 1,2,0 0,2,1 1,2,1").is_err(),
            "corners out of order"
        );
        assert!(AreaLight::parse("0,0,0 1,0,0 2,0,0 1,0,0").is_err(), "collinear");
        assert!(AreaLight::parse("0,2,0 1,2,x 1,2,1 0,2,1").is_err());
        assert!(AreaLight::parse("0,2,0 1,2,nan 1,2,1 0,2,1").is_err());
        // Valid at any scale: tiny and huge sides are not "collinear".
        assert!(AreaLight::parse("0,0,0 1e-7,0,0 1e-7,0,1e-7 0,0,1e-7").is_ok());
        assert!(AreaLight::parse("0,0,0 1e30,0,0 1e30,0,1e30 0,0,1e30").is_ok());
        assert!(
            AreaLight::parse("0,0,0 1,0,0 2,0,1e-9 1,0,1e-9").is_err(),
            "nearly collinear"
        );
    }

    #[test]
    fn subframes_cover_each_dimension_once() {
        let s = AccumSettings {
            samples: 64,
            pattern: Pattern::Grid,
            aperture: 0.5,
            motion_blur: true,
            area_light: Some(AreaLight::parse("0,2,0 1,2,0 1,2,1 0,2,1").unwrap()),
            ..Default::default()
        };
        let f = subframes(&s).unwrap();
        assert_eq!(f.len(), 64);
        // The shutter strata each hold one instant.
        let mut strata = [0; 64];
        for sf in &f {
            strata[(sf.time * 64.0) as usize] += 1;
            assert!(sf.lens.length() <= 0.5 + 1e-5);
            assert!(sf.pixel.abs().max_element() <= 0.5);
        }
        assert!(strata.iter().all(|&c| c == 1));
        // Shuffled: the lens offset is not a function of the jitter's position in the grid.
        let same = f
            .iter()
            .filter(|sf| {
                let d = pattern::concentric_disk(sf.pixel + Vec2::splat(0.5)) * 0.5;
                (d - sf.lens).length() < 1e-6
            })
            .count();
        assert!(same < 8, "{same} of 64 lens samples follow the jitter");
        assert!((f.iter().map(|s| s.weight).sum::<f32>() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn motion_interpolates_over_the_shutter() {
        let m = ObjectMotion {
            object: 0,
            translation: Vec3::new(2.0, 0.0, 0.0),
            rotation: Vec3::ZERO,
        };
        let base = Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0));
        let p = m.at(base, 0.25).transform_point3(Vec3::ZERO);
        assert!((p - Vec3::new(0.5, 1.0, 0.0)).length() < 1e-6);
    }
}
