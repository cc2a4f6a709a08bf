//! Reflection-probe vocabulary: the mirrors of a scene, one probe per mirror, when probes are
//! re-captured, and how mirrors look their reflection up. The capture passes and the mirror
//! passes both speak it (`crate::passes::cube_capture`, `crate::passes::mirror`).

use glam::Vec3;

use super::CubeMode;
use crate::scene::cube::FACES;
use crate::scene::Scene;

/// How mirrors look their reflection up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lookup {
    /// The probe's cube along r (correct only at the probe's centre).
    #[default]
    Cube,
    /// The cube along the direction from the probe to where the ray leaves the probe's box
    /// (parallax-corrected).
    BoxProjected,
    /// A sphere map generated from the cube for the current view.
    SphereMap,
}

/// Knobs of the reflection passes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReflectionSettings {
    /// Cube face size in texels.
    ///
    /// Default: `256`.
    pub face_size: u32,
    /// Six passes or one layered pass.
    ///
    /// Default: `CubeMode::Layered`.
    pub mode: CubeMode,
    /// When captures run.
    ///
    /// Default: `UpdatePolicy::OnChange`.
    pub policy: UpdatePolicy,
    /// Generate the cube's mip chain (blurrier lookups with `lod` > 0).
    ///
    /// Default: `true`.
    pub mips: bool,
    /// Mip level of the lookup.
    ///
    /// Default: `0.0`.
    pub lod: f32,
    /// Lookup method.
    ///
    /// Default: `Lookup::Cube`.
    pub lookup: Lookup,
    /// Sphere-map size in texels (for [`Lookup::SphereMap`]).
    ///
    /// Default: `512`.
    pub sphere_size: u32,
    /// The face whose view each cube layer receives: the identity, except to check that a test
    /// catches a swapped or rotated face (fault injection). A test hook, not public API.
    #[doc(hidden)]
    ///
    /// Default: `[0, 1, 2, 3, 4, 5]`.
    pub face_order: [u8; 6],
}

/// Reflection probes' quality knob (`texmap::quality`): the capture's face size. The reference
/// is 512 texels.
pub const PROBE_QUALITY: crate::knobs::Technique = crate::knobs::Technique {
    name: "probes",
    knobs: &[crate::knobs::Knob {
        flag: "face-size",
        values: &["32", "64", "128", "256"],
        reference: "512",
        passes: &["probe"],
    }],
};

impl Default for ReflectionSettings {
    fn default() -> Self {
        Self {
            face_size: 256,
            mode: CubeMode::Layered,
            policy: UpdatePolicy::OnChange,
            mips: true,
            lod: 0.0,
            lookup: Lookup::Cube,
            sphere_size: 512,
            face_order: [0, 1, 2, 3, 4, 5],
        }
    }
}

/// When a probe's cube is re-rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpdatePolicy {
    /// All six faces every frame.
    EveryFrame,
    /// All six faces when anything the probe sees changed (objects' transforms, meshes and
    /// materials, lights, the ambient light, the probe's position, the lighting pipelines); no
    /// capture pass otherwise (the default: a static scene captures once).
    #[default]
    OnChange,
    /// `k` faces per frame in turn (1..=6; six passes regardless of the cube mode).
    RoundRobin(u32),
}

/// A reflection probe.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// The mirror object it serves (left out of its own capture); None for the environment
    /// probe of image-based lighting ([`EnvironmentProbe`]), which serves every lit material.
    pub object: Option<usize>,
    /// Capture point: the centre of the mirror's world bounds, or the environment probe's point.
    pub center: Vec3,
    /// Box of the box-projected lookup: the scene's bounds.
    pub bounds: (Vec3, Vec3),
}

/// World bounds of object `i`.
pub fn object_bounds(scene: &Scene, i: usize) -> (Vec3, Vec3) {
    let o = &scene.objects[i];
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for v in &scene.meshes[o.mesh].vertices {
        let p = o.transform.transform_point3(Vec3::from(v.position));
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}

/// The mirrors of `scene` (in object order).
pub fn mirrors(scene: &Scene) -> Vec<usize> {
    (0..scene.objects.len())
        .filter(|&i| scene.materials[scene.objects[i].material].is_mirror())
        .collect()
}

/// One probe per mirror, at the centre of its bounds.
pub fn probes(scene: &Scene) -> Vec<Probe> {
    let bounds = scene.bounds();
    mirrors(scene)
        .into_iter()
        .map(|object| {
            let (lo, hi) = object_bounds(scene, object);
            Probe {
                object: Some(object),
                center: (lo + hi) * 0.5,
                bounds,
            }
        })
        .collect()
}

/// The environment probe of image-based lighting (`--env probe`): a cube captured from one
/// point of the scene (the mirrors' capture passes, their face size, mips and update policy),
/// filtered into the environment's light for every lit material, and looked up along the
/// reflected ray (as if what it saw were infinitely far) or box-projected against the scene's
/// bounds (the far side of the box along the reflected ray, seen from the probe: exact for a
/// room whose walls are the bounds, wrong for an open scene, whose bounds are not its walls).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnvironmentProbe {
    /// Capture point (None: the centre of the scene's bounds, following the scene).
    pub at: Option<Vec3>,
    /// Box-projected lookups against the scene's bounds (default off, as in most engines: it is
    /// right only where the bounds are the walls).
    pub box_projected: bool,
}

impl EnvironmentProbe {
    /// The probe for `scene` now.
    pub fn probe(&self, scene: &Scene) -> Probe {
        let bounds = scene.bounds();
        Probe {
            object: None,
            center: self.at.unwrap_or((bounds.0 + bounds.1) * 0.5),
            bounds,
        }
    }
}

/// The direction through texel (x, y) of face `face` of an `n`² cube (texel centres).
pub fn texel_direction(face: usize, x: u32, y: u32, n: u32) -> Vec3 {
    let (axis, s, t) = FACES[face];
    let sc = (x as f32 + 0.5) / n as f32 * 2.0 - 1.0;
    let tc = (y as f32 + 0.5) / n as f32 * 2.0 - 1.0;
    (axis + s * sc + t * tc).normalize()
}
