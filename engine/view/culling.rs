//! View-frustum culling on the CPU: each object's world box against a view's planes, so that a
//! pass draws only what can reach its image. Conservative by construction: a box is dropped
//! only when it lies entirely outside one plane, so an object with any pixel in view is always
//! drawn (some objects near a frustum corner are drawn without a visible pixel).
//!
//! The planes come from the view-projection itself (Gribb and Hartmann, "Fast Extraction of
//! Viewing Frustum Planes from the World-View-Projection Matrix", 2001), in Vulkan's clip space
//! (−w ≤ x, y ≤ w, 0 ≤ z ≤ w), so a jittered, sheared or cube-face projection culls exactly as it
//! draws. Shadow views drop their near plane: their pipelines clamp depth, so a caster between
//! the light and the near plane still writes the map.

use glam::{Mat4, Vec3, Vec4};

use crate::scene::{GpuScene, Scene};

/// Whether the scene passes cull objects outside their views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Culling {
    /// Every object is drawn in every view.
    Off,
    /// Objects whose world box lies outside the view's frustum are not drawn: the camera's
    /// view, each shadow map's (spot, directional, cube face) and each cascade's.
    #[default]
    Frustum,
}

/// Whether the camera views and the shadow passes draw repeated objects as instanced draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Instancing {
    /// One draw per object.
    Off,
    /// Objects that share a mesh, a material and a handedness draw as one instanced draw per
    /// run of visible ones (`crate::passes::forward::InstanceLayout`); in a shadow pass, per run
    /// that reaches the same layers (faces, cascades).
    #[default]
    On,
}

/// Whether the camera view's opaque objects are drawn into the depth buffer alone first, so that
/// the lighting shades and writes each visible sample once (the later draws pass the
/// `LESS_OR_EQUAL` test only where they are the nearest surface). It costs a second vertex and
/// raster pass over the opaque geometry and saves the shading and the per-sample colour writes
/// of every fragment that a nearer one later hides: worth it with overdraw, most with
/// multisampling (every covered sample is written) and with double-sided materials (their back
/// faces are drawn). Alpha-tested and blended materials are not in the pre-pass. The image is
/// the same either way (where two opaque surfaces lie at exactly the same depth, the later draw
/// wins instead of the earlier). On lavapipe it saves nothing measurable (its depth test
/// already runs before the shading, and the raster work is what its frames spend; see
/// `docs/antialiasing.md`), so it is off unless asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DepthPrepass {
    /// No pre-pass.
    #[default]
    Off,
    /// A pre-pass in every camera view.
    On,
}

/// A view's clip planes, each as (n, d) with n · p + d ≥ 0 inside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frustum {
    planes: [Vec4; 6],
    count: usize,
}

impl Frustum {
    /// The six planes of a view-projection (Vulkan clip space: depth 0 to w).
    pub fn from_view_proj(m: Mat4) -> Frustum {
        let (r0, r1, r2, r3) = (m.row(0), m.row(1), m.row(2), m.row(3));
        // Left, right, bottom, top, far, then near (dropped by `without_near`).
        Frustum {
            planes: [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 - r2, r2],
            count: 6,
        }
    }

    /// The same view without its near plane: for depth-clamped shadow passes, where geometry
    /// between the light and the near plane is drawn at the near depth.
    pub fn without_near(mut self) -> Frustum {
        self.count = 5;
        self
    }

    /// Whether any part of the world-space box `lo`..`hi` may lie inside (false only when the
    /// box is entirely outside one plane). An empty box (lo > hi) is outside.
    pub fn overlaps_box(&self, lo: Vec3, hi: Vec3) -> bool {
        if lo.cmpgt(hi).any() {
            return false;
        }
        self.planes[..self.count].iter().all(|p| {
            let n = p.truncate();
            // The corner farthest along the plane's normal.
            let far = Vec3::select(n.cmpge(Vec3::ZERO), hi, lo);
            n.dot(far) + p.w >= 0.0
        })
    }
}

/// The world-space box around the local box `lo`..`hi` under `transform` (affine): the box of
/// its eight transformed corners, from the centre and the absolute 3 × 3 part.
pub fn world_box(transform: Mat4, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
    let c = transform.transform_point3((lo + hi) * 0.5);
    let e = (hi - lo) * 0.5;
    let r = transform.x_axis.truncate().abs() * e.x
        + transform.y_axis.truncate().abs() * e.y
        + transform.z_axis.truncate().abs() * e.z;
    (c - r, c + r)
}

/// Each object's world box for culling, in [`Scene::objects`] order; None where the object is
/// never culled (a skinned mesh, whose vertices move on the GPU).
pub fn object_boxes(scene: &Scene, gpu: &GpuScene) -> Vec<Option<(Vec3, Vec3)>> {
    let mut skinned = vec![false; scene.objects.len()];
    for s in &scene.animations.skinned {
        if let Some(f) = skinned.get_mut(s.object) {
            *f = true;
        }
    }
    scene
        .objects
        .iter()
        .zip(skinned)
        .map(|(o, skinned)| {
            if skinned {
                return None;
            }
            let (lo, hi) = gpu.mesh_bounds.get(o.mesh).copied()?;
            Some(if lo.cmpgt(hi).any() {
                (lo, hi)
            } else {
                world_box(o.transform, lo, hi)
            })
        })
        .collect()
}

/// Which objects `frustum` may see, by index: `boxes` from [`object_boxes`] (None: always).
pub fn visible(frustum: &Frustum, boxes: &[Option<(Vec3, Vec3)>]) -> Vec<bool> {
    boxes
        .iter()
        .map(|b| b.is_none_or(|(lo, hi)| frustum.overlaps_box(lo, hi)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Mat4 {
        let camera = crate::scene::Camera {
            eye: Vec3::new(0.0, 2.0, 8.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 60f32.to_radians(),
            near: 0.1,
            far: 50.0,
        };
        camera.projection(16.0 / 9.0) * camera.view()
    }

    #[test]
    fn world_box_holds_every_transformed_corner() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(1.0, 2.5, 0.5),
            glam::Quat::from_euler(glam::EulerRot::XYZ, 0.4, -1.1, 2.0),
            Vec3::new(3.0, -1.0, 2.0),
        );
        let (lo, hi) = (Vec3::new(-1.0, -0.5, -2.0), Vec3::new(0.5, 1.0, 0.25));
        let (wl, wh) = world_box(m, lo, hi);
        let mut tight = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for i in 0..8 {
            let p = Vec3::select(glam::BVec3::new(i & 1 != 0, i & 2 != 0, i & 4 != 0), hi, lo);
            let q = m.transform_point3(p);
            tight = (tight.0.min(q), tight.1.max(q));
        }
        // The corners' box exactly (the centre-extent form is that box).
        assert!((wl - tight.0).abs().max_element() < 1e-5, "{wl} {:?}", tight.0);
        assert!((wh - tight.1).abs().max_element() < 1e-5, "{wh} {:?}", tight.1);
    }

    /// A box with any point inside the clip volume is never culled; a box outside one plane is.
    #[test]
    fn a_box_with_a_visible_point_is_never_culled() {
        let vp = camera();
        let f = Frustum::from_view_proj(vp);
        let inside = |p: Vec3| {
            let c = vp * p.extend(1.0);
            c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w && c.z >= 0.0 && c.z <= c.w
        };
        // A deterministic spread of boxes over and around the frustum, straddling every plane.
        let mut s = 12345u32;
        let mut rnd = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (s >> 8) as f32 / (1 << 24) as f32
        };
        let (mut kept, mut culled) = (0, 0);
        for _ in 0..4000 {
            let c = Vec3::new(rnd() * 80.0 - 40.0, rnd() * 40.0 - 20.0, rnd() * 80.0 - 60.0);
            let e = Vec3::new(rnd(), rnd(), rnd()) * 3.0 + 0.01;
            let (lo, hi) = (c - e, c + e);
            let seen = (0..=6)
                .flat_map(|i| (0..=6).flat_map(move |j| (0..=6).map(move |k| (i, j, k))))
                .any(|(i, j, k)| inside(lo + (hi - lo) * Vec3::new(i as f32, j as f32, k as f32) / 6.0));
            let overlaps = f.overlaps_box(lo, hi);
            assert!(overlaps || !seen, "a visible box {lo} .. {hi} was culled");
            if overlaps {
                kept += 1;
            } else {
                culled += 1;
            }
        }
        // Most of the spread lies outside: the test culls something.
        assert!(culled > 2000 && kept > 200, "kept {kept}, culled {culled}");
        // Behind the camera, beyond the far plane, off each side: culled.
        for c in [
            Vec3::new(0.0, 2.0, 12.0),
            Vec3::new(0.0, -10.0, -60.0),
            Vec3::new(40.0, 0.0, 0.0),
            Vec3::new(-40.0, 0.0, 0.0),
            Vec3::new(0.0, 30.0, 0.0),
            Vec3::new(0.0, -30.0, 0.0),
        ] {
            assert!(!f.overlaps_box(c - 0.5, c + 0.5), "{c}");
        }
        // Without the near plane, a box between the eye and the near plane is kept.
        let near = Vec3::new(0.0, 2.0, 7.95);
        let b = (near - 0.01, near + 0.01);
        assert!(!f.overlaps_box(b.0, b.1));
        assert!(f.without_near().overlaps_box(b.0, b.1));
        // An empty box is never seen.
        assert!(!f.overlaps_box(Vec3::ONE, Vec3::ZERO));
    }
}
