//! Exact pixel coverage, the ground truth of anti-aliasing: each pixel's covered area (a box
//! filter of one pixel) by the scene's triangles, from the triangles projected to the image and
//! clipped to the pixel's square (Sutherland and Hodgman 1974), areas by the shoelace formula.
//! For scenes whose triangles do not overlap on screen and lie in front of the eye, such as
//! [`crate::scene::procedural::edge_field`].
#![forbid(unsafe_code)]

use glam::{Mat4, Vec2, Vec3, Vec4, Vec4Swizzles};

use crate::error::{Error, Result};
use crate::scene::{procedural, Camera, Material, Scene};

/// The scene's triangles in pixel coordinates (x right, y down, pixel (i, j) the square
/// [i, i + 1] x [j, j + 1]) through its camera at `extent`; triangles with a corner behind the
/// eye are left out.
pub fn screen_triangles(scene: &Scene, extent: (u32, u32)) -> Vec<[Vec2; 3]> {
    let (view_proj, _) = scene
        .camera
        .shifted_view_proj(extent, &crate::scene::CameraShift::default());
    let (w, h) = (extent.0 as f32, extent.1 as f32);
    let mut out = Vec::new();
    for o in &scene.objects {
        let Some(mesh) = scene.meshes.get(o.mesh) else {
            continue;
        };
        let m = view_proj * o.transform;
        let project = |i: u32| {
            let p = mesh.vertices[i as usize].position;
            let c = m * glam::Vec4::new(p[0], p[1], p[2], 1.0);
            (c.w > 0.0).then(|| {
                let ndc = c.xy() / c.w;
                Vec2::new((ndc.x * 0.5 + 0.5) * w, (ndc.y * 0.5 + 0.5) * h)
            })
        };
        for t in mesh.indices.chunks_exact(3) {
            if let (Some(a), Some(b), Some(c)) = (project(t[0]), project(t[1]), project(t[2])) {
                out.push([a, b, c]);
            }
        }
    }
    out
}

/// The area of `poly` inside the axis-aligned square [x, x + 1] x [y, y + 1].
pub fn area_in_pixel(poly: &[Vec2], x: f32, y: f32) -> f32 {
    let mut p: Vec<Vec2> = poly.to_vec();
    // Each half-plane as (axis, bound, keep-below).
    for (axis, bound, below) in [
        (0, x, false),
        (0, x + 1.0, true),
        (1, y, false),
        (1, y + 1.0, true),
    ] {
        if p.is_empty() {
            break;
        }
        let inside = |q: Vec2| if below { q[axis] <= bound } else { q[axis] >= bound };
        let mut next = Vec::with_capacity(p.len() + 2);
        for k in 0..p.len() {
            let (a, b) = (p[k], p[(k + 1) % p.len()]);
            if inside(a) {
                next.push(a);
            }
            if inside(a) != inside(b) {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                next.push(a + (b - a) * t);
            }
        }
        p = next;
    }
    if p.len() < 3 {
        return 0.0;
    }
    let twice: f32 = (0..p.len()).map(|k| p[k].perp_dot(p[(k + 1) % p.len()])).sum();
    (twice * 0.5).abs()
}

/// Each pixel's covered fraction by the scene's triangles at `extent` (rows top first), clamped
/// to 1 (triangles assumed not to overlap).
pub fn coverage(scene: &Scene, extent: (u32, u32)) -> Vec<f32> {
    let (w, h) = extent;
    let mut out = vec![0f32; (w * h) as usize];
    for t in screen_triangles(scene, extent) {
        let lo = t[0].min(t[1]).min(t[2]).floor().max(Vec2::ZERO);
        let hi = t[0].max(t[1]).max(t[2]).ceil().min(Vec2::new(w as f32, h as f32));
        for y in lo.y as u32..hi.y as u32 {
            for x in lo.x as u32..hi.x as u32 {
                out[(y * w + x) as usize] += area_in_pixel(&t, x as f32, y as f32);
            }
        }
    }
    for c in &mut out {
        *c = c.min(1.0);
    }
    out
}

/// The anti-aliasing edge test, shared by the tests and the bench: a white plane 40 units wide
/// whose straight edge runs through the origin, turned `angle_deg` about +Y, seen straight down
/// from 4 units above (45° vertical field of view) at `size`² pixels; and the error of a
/// rendered coverage image against the exact coverage of that edge
/// ([`crate::reference::half_plane_coverage`]).
#[derive(Debug, Clone)]
pub struct HalfPlaneEdge {
    /// The scene: no lights, one white material (render it unlit and read one channel).
    pub scene: Scene,
    size: u32,
    /// A point of the edge and the normal toward the covered side, in pixels.
    point: Vec2,
    normal: Vec2,
}

impl HalfPlaneEdge {
    /// The scene at `size`² pixels with its edge turned `angle_deg` about +Y.
    pub fn new(angle_deg: f32, size: u32) -> HalfPlaneEdge {
        let rot = Mat4::from_rotation_y(angle_deg.to_radians());
        let camera = Camera {
            eye: Vec3::new(0.0, 4.0, 0.0),
            target: Vec3::ZERO,
            up: Vec3::NEG_Z,
            fov_y: 45f32.to_radians(),
            near: 0.05,
            far: 100.0,
        };
        let mut scene = Scene {
            camera,
            ..Default::default()
        };
        let m = scene.add_material(Material {
            base_color: Vec4::ONE,
            ..Material::color("white", Vec3::ONE, 0.5)
        });
        let k = scene.add_mesh(procedural::plane(40.0, 1));
        scene.add_object(
            "half plane",
            k,
            m,
            rot * Mat4::from_translation(Vec3::new(20.0, 0.0, 0.0)),
        );
        let vp = camera.projection(1.0) * camera.view();
        let px = |p: Vec3| {
            let q = vp.project_point3(rot.transform_point3(p));
            Vec2::new((q.x + 1.0) * 0.5 * size as f32, (q.y + 1.0) * 0.5 * size as f32)
        };
        let a = px(Vec3::new(0.0, 0.0, -1.0));
        let b = px(Vec3::new(0.0, 0.0, 1.0));
        let inside = px(Vec3::X);
        let dir = (b - a).normalize();
        let mut normal = Vec2::new(-dir.y, dir.x);
        if normal.dot(inside - a) < 0.0 {
            normal = -normal;
        }
        HalfPlaneEdge {
            scene,
            size,
            point: a,
            normal,
        }
    }

    /// The image size (square).
    pub fn size(&self) -> u32 {
        self.size
    }

    /// The RMSE of `coverage` (one value per pixel, rows top first) against the exact coverage,
    /// over the pixels whose centre lies within 1.5 pixels of the edge, and how many those are.
    pub fn rmse(&self, coverage: &[f32]) -> Result<(f64, usize)> {
        let s = self.size;
        if coverage.len() != (s * s) as usize {
            return Err(Error::Invalid(format!(
                "half-plane edge: {} values for a {s}x{s} image",
                coverage.len()
            )));
        }
        let (mut sum, mut count) = (0.0f64, 0usize);
        for y in 0..s {
            for x in 0..s {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                if self.normal.dot(c - self.point).abs() > 1.5 {
                    continue;
                }
                let exact = super::half_plane_coverage(x as f32, y as f32, self.point, self.normal);
                sum += ((coverage[(y * s + x) as usize] - exact) as f64).powi(2);
                count += 1;
            }
        }
        Ok(((sum / count.max(1) as f64).sqrt(), count))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipped_areas_are_exact() {
        // A square covering the pixel, a triangle halving it along its diagonal, one outside.
        let square = [
            Vec2::new(-1.0, -1.0),
            Vec2::new(3.0, -1.0),
            Vec2::new(3.0, 3.0),
            Vec2::new(-1.0, 3.0),
        ];
        assert!((area_in_pixel(&square, 0.0, 0.0) - 1.0).abs() < 1e-6);
        let half = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)];
        assert!((area_in_pixel(&half, 0.0, 0.0) - 0.5).abs() < 1e-6);
        assert_eq!(area_in_pixel(&half, 5.0, 5.0), 0.0);
        // A vertical edge at x = 0.3 through the pixel leaves 0.7 of it, either winding.
        let right = [
            Vec2::new(0.3, -5.0),
            Vec2::new(9.0, -5.0),
            Vec2::new(9.0, 9.0),
            Vec2::new(0.3, 9.0),
        ];
        assert!((area_in_pixel(&right, 0.0, 0.0) - 0.7).abs() < 1e-5);
        let mut reversed = right;
        reversed.reverse();
        assert!((area_in_pixel(&reversed, 0.0, 0.0) - 0.7).abs() < 1e-5);
    }

    #[test]
    fn a_triangle_covers_its_area() {
        let t = [Vec2::new(1.2, 0.7), Vec2::new(9.6, 2.1), Vec2::new(4.3, 7.9)];
        let mut total = 0.0;
        for y in 0..10 {
            for x in 0..12 {
                total += area_in_pixel(&t, x as f32, y as f32);
            }
        }
        let exact = 0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0]).abs();
        assert!((total - exact).abs() < 1e-3, "{total} vs {exact}");
    }
}
