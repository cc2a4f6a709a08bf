//! The parallax family's ground truth: the exact first intersection of each camera ray with a
//! planar receiver's height field.
//!
//! Conventions (the engine's, `crate::scene::ParallaxMode`): the receiver is a planar, uniformly
//! mapped object; its height field h (the material's height texture, red channel, bilinear at
//! mip 0 with texel centres at (i + ½)/N and clamp to edge) lies at h = 1 on the polygon and at
//! h = 0 a depth S·L below it along the normal (facing the camera), S the material's
//! `height_scale` in texture-coordinate units and L the world length of one unit of u. The
//! texture coordinates of a point below the polygon are those of its projection onto the plane
//! (the plane's affine mapping, from the mesh). A ray enters at the polygon and is marched in
//! steps of at most 1/20 texel (and 1/400 of the depth) until it is at or below the field, then
//! refined by 40 bisections; where its coordinates leave [0, 1]² first, the fragment is
//! discarded (`None`).
#![forbid(unsafe_code)]

use glam::{Vec2, Vec3};

use super::{camera_ray, Bvh};
use crate::error::{Error, Result};
use crate::scene::{ImageData, Scene};

/// Bilinear height at `uv` (red channel at 8 or 16 bits, texel centres at (i + ½)/N, clamp to
/// edge), as the shaders sample the height field at mip 0.
pub fn bilinear_height(img: &ImageData, uv: Vec2) -> f32 {
    let (w, h) = (img.width.max(1) as i64, img.height.max(1) as i64);
    let x = uv.x * w as f32 - 0.5;
    let y = uv.y * h as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |i: i64, j: i64| img.channel(i.clamp(0, w - 1) as u32, j.clamp(0, h - 1) as u32, 0);
    let (i, j) = (x0 as i64, y0 as i64);
    let top = at(i, j) * (1.0 - fx) + at(i + 1, j) * fx;
    let bottom = at(i, j + 1) * (1.0 - fx) + at(i + 1, j + 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// A planar receiver's world-to-texture mapping.
#[derive(Debug, Clone, Copy)]
struct PlaneMap {
    origin: Vec3,
    uv0: Vec2,
    /// Dual vectors: uv = uv0 + (du·(x − origin), dv·(x − origin)).
    du: Vec3,
    dv: Vec3,
    /// Unit normal (as wound).
    normal: Vec3,
    /// The plane's derivatives along u and v.
    pu: Vec3,
    pv: Vec3,
    /// World length of one unit of u.
    l: f32,
}

fn plane_map(scene: &Scene, object: usize) -> Result<PlaneMap> {
    let o = scene
        .objects
        .get(object)
        .ok_or_else(|| Error::Invalid(format!("parallax reference: no object {object}")))?;
    let mesh = &scene.meshes[o.mesh];
    let m = &scene.materials[o.material];
    let tex = m
        .height_texture
        .ok_or_else(|| Error::Invalid(format!("parallax reference: `{}` has no height field", o.name)))?;
    let uv_of = |i: u32| {
        let v = &mesh.vertices[i as usize];
        let set = Vec2::from(if tex.tex_coord == 1 { v.uv1 } else { v.uv0 });
        let [r0, r1] = tex.transform.rows();
        Vec2::new(
            r0[0] * set.x + r0[1] * set.y + r0[2],
            r1[0] * set.x + r1[1] * set.y + r1[2],
        )
    };
    for t in mesh.indices.chunks_exact(3) {
        let p = |i: u32| {
            o.transform
                .transform_point3(Vec3::from(mesh.vertices[i as usize].position))
        };
        let (p0, p1, p2) = (p(t[0]), p(t[1]), p(t[2]));
        let (e1, e2) = (p1 - p0, p2 - p0);
        let (t1, t2) = (uv_of(t[1]) - uv_of(t[0]), uv_of(t[2]) - uv_of(t[0]));
        let det = t1.x * t2.y - t2.x * t1.y;
        let n = e1.cross(e2);
        if det.abs() < 1e-12 || n.length_squared() < 1e-20 {
            continue;
        }
        // P_u, P_v from the triangle, then the duals of (P_u, P_v) within the plane.
        let pu = (e1 * t2.y - e2 * t1.y) / det;
        let pv = (e2 * t1.x - e1 * t2.x) / det;
        let normal = n.normalize();
        let du = pv.cross(normal) / pu.dot(pv.cross(normal));
        let dv = normal.cross(pu) / pv.dot(normal.cross(pu));
        return Ok(PlaneMap {
            origin: p0,
            uv0: uv_of(t[0]),
            du,
            dv,
            normal,
            pu,
            pv,
            l: pu.length(),
        });
    }
    Err(Error::Invalid(format!(
        "parallax reference: `{}` has no triangle with a texture mapping",
        o.name
    )))
}

impl PlaneMap {
    fn uv(&self, x: Vec3) -> Vec2 {
        let r = x - self.origin;
        self.uv0 + Vec2::new(self.du.dot(r), self.dv.dot(r))
    }

    /// The point of the plane with coordinates `uv`.
    fn point_of(&self, uv: Vec2) -> Vec3 {
        self.origin + (uv.x - self.uv0.x) * self.pu + (uv.y - self.uv0.y) * self.pv
    }
}

/// What a per-pixel query sees of the receiver.
struct Receiver<'a> {
    map: PlaneMap,
    img: &'a ImageData,
    /// World depth of h = 0 below the polygon (S·L).
    depth: f32,
    /// One texel in texture coordinates.
    texel: f32,
}

/// Runs `f(receiver, polygon point, ray direction, normal facing the camera)` for every pixel
/// whose camera ray first hits object `object`; `None` elsewhere.
fn per_pixel<T>(
    scene: &Scene,
    bvh: &Bvh,
    object: usize,
    width: u32,
    height: u32,
    f: impl Fn(&Receiver, Vec3, Vec3, Vec3) -> Option<T>,
) -> Result<Vec<Option<T>>> {
    let map = plane_map(scene, object)?;
    let m = &scene.materials[scene.objects[object].material];
    let tex = m.height_texture.expect("checked by plane_map");
    let img = scene
        .images
        .get(tex.image)
        .ok_or_else(|| Error::Invalid("parallax reference: missing height image".into()))?;
    let r = Receiver {
        map,
        img,
        depth: m.height_scale.max(0.0) * map.l,
        texel: 1.0 / img.width.max(img.height).max(1) as f32,
    };
    let mut out = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let (o, d) = camera_ray(&scene.camera, width, height, x, y);
            let hit = bvh
                .closest(o, d, f32::MAX)
                .filter(|h| h.object as usize == object);
            out.push(hit.and_then(|h| {
                let n = if map.normal.dot(d) > 0.0 {
                    -map.normal
                } else {
                    map.normal
                };
                f(&r, o + d * h.t, d, n)
            }));
        }
    }
    Ok(out)
}

/// Per pixel of a `width` x `height` image of `scene`'s camera (rows top first): where the ray
/// through the pixel centre first meets object `object`'s height field, as texture coordinates;
/// `None` where the ray misses the object (another surface is in front, or nothing), or where
/// its coordinates leave [0, 1]² before it meets the field and `clip` is set.
pub fn height_field_uv(
    scene: &Scene,
    bvh: &Bvh,
    object: usize,
    width: u32,
    height: u32,
    clip: bool,
) -> Result<Vec<Option<Vec2>>> {
    per_pixel(scene, bvh, object, width, height, |r, p, d, n| {
        march(&r.map, r.img, p, d, n, r.depth, r.texel, clip)
    })
}

/// Per pixel as [`height_field_uv`]: whether the exact hit sees the unit direction `light`
/// (toward the light, world) over the height field: `Some(true)` lit, `Some(false)` shadowed by
/// the field, `None` where there is no hit. The shadow ray from the hit rises through the slab
/// between the field's floor and the polygon in steps of at most 1/20 texel; it is shadowed where
/// the field (clamped at the borders) lies above it, lit once it reaches the polygon.
pub fn height_field_shadow(
    scene: &Scene,
    bvh: &Bvh,
    object: usize,
    width: u32,
    height: u32,
    light: Vec3,
    clip: bool,
) -> Result<Vec<Option<bool>>> {
    let light = light.normalize_or(Vec3::Y);
    per_pixel(scene, bvh, object, width, height, |r, p, d, n| {
        let (map, img, depth) = (&r.map, r.img, r.depth);
        let uv = march(map, img, p, d, n, depth, r.texel, clip)?;
        let up = light.dot(n);
        if depth <= 0.0 || up <= 0.0 {
            return Some(up > 0.0);
        }
        // The hit in world space: on the field below the polygon point of `uv`.
        let h_hit = bilinear_height(img, uv);
        let start = map.point_of(uv) - n * (1.0 - h_hit) * depth;
        let uv_rate = (map.uv(start + light) - map.uv(start)).length().max(1e-12);
        let r_end = (1.0 - h_hit) * depth / up;
        let dr = (r.texel / 20.0 / uv_rate).min(r_end / 400.0).max(r_end * 1e-6);
        let mut t = dr;
        while t < r_end {
            let q = start + light * t;
            if bilinear_height(img, map.uv(q)) > h_hit + t * up / depth + 1e-4 {
                return Some(false);
            }
            t += dr;
        }
        Some(true)
    })
}

/// The march from the polygon point `p` along `d` (unit) into the field below `n`.
#[allow(clippy::too_many_arguments)]
fn march(
    map: &PlaneMap,
    img: &ImageData,
    p: Vec3,
    d: Vec3,
    n: Vec3,
    depth: f32,
    texel: f32,
    clip: bool,
) -> Option<Vec2> {
    let uv0 = map.uv(p);
    if depth <= 0.0 {
        return Some(uv0);
    }
    let down = -d.dot(n); // depth gained per unit of s (> 0: the ray goes in)
    if down <= 0.0 {
        return Some(uv0);
    }
    // The ray at parameter s: coordinates and ray height; ray height minus field height.
    let at = |s: f32| {
        let uv = map.uv(p + d * s);
        (uv, 1.0 - s * down / depth)
    };
    let gap = |s: f32| {
        let (uv, h) = at(s);
        h - bilinear_height(img, uv)
    };
    let s_end = depth / down; // h = 0
                              // Step: 1/20 texel in uv, 1/400 of the depth.
    let uv_rate = (map.uv(p + d) - uv0).length().max(1e-12);
    let ds = (texel / 20.0 / uv_rate).min(s_end / 400.0).max(s_end * 1e-6);
    let inside = |uv: Vec2| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y);
    if gap(0.0) <= 0.0 {
        return Some(uv0);
    }
    let (mut a, mut s) = (0.0f32, 0.0f32);
    loop {
        s = (s + ds).min(s_end);
        let (uv, _) = at(s);
        if clip && !inside(uv) {
            // Leaves the texture before meeting the field (checked at this resolution).
            if gap(s) > 0.0 {
                return None;
            }
        }
        if gap(s) <= 0.0 || s >= s_end {
            break;
        }
        a = s;
    }
    let (mut lo, mut hi) = (a, s);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if gap(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let uv = at(hi).0;
    if clip && !inside(uv) {
        return None;
    }
    Some(uv)
}
