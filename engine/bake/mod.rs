//! A CPU light-map baker: the direct irradiance of the scene's lights, with shadows, into an
//! object's second texture coordinate set (TEXCOORD_1, [`Vertex::uv1`](crate::scene::Vertex)).
//!
//! What is baked: for every texel, the mean over its stratified sample positions that fall
//! inside one of the object's uv1 triangles of the direct irradiance E (no bounce, no ambient,
//! no emission) of the chosen punctual lights and area lights, each shadowed by a ray through the
//! CPU ray caster's [`Bvh`]. For a point light of intensity I at distance d the irradiance is
//! E = I · cosθ / d² · window(d) · visibility, with the `KHR_lights_punctual` range window
//! ((1 − (d/r)⁴) clamped to [0, 1])² and, for a spot, the cone falloff t² with
//! t = clamp((cos α − cos outer) / (cos inner − cos outer)): the same terms as
//! `local_light_incident` in `shaders/include/scene.glsl`, so that a baked map and the live
//! lighting agree. A directional light gives E = illuminance · cosθ · visibility. cosθ uses the
//! interpolated vertex (shading) normal; shadow rays start on the geometric normal's side that
//! faces the light, [`BakeSettings::offset`] away from the surface.
//!
//! An area light ([`BakeAreaLight`]) of radiance L contributes ∫ L cosθ_r cosθ_l / d² dA over
//! the parallelogram, estimated with a stratified grid of points (cell centres) on it, each with
//! its own shadow ray. It emits on one side only, toward (c1 − c0) × (c3 − c0), unless
//! [`BakeAreaLight::two_sided`] is set.
//!
//! Conventions: square maps of `resolution` texels a side; rows top first; texel (x, y) covers
//! uv1 ∈ [x/W, (x+1)/W] × [y/H, (y+1)/H] and its centre is ((x + ½)/W, (y + ½)/H), the GPU's
//! convention, which [`LightMap::sample`] follows. Units: the lights' (W/m²-like for a light
//! given in candela or lux). Charts are grown outward by [`dilate`] so that bilinear lookups at
//! their borders never fetch empty texels.
//!
//! Files: [`write_png16`] stores a map as a 16-bit RGB PNG with code = round(E / scale · 65535),
//! scale = the largest component (1 for an all-zero map), kept in a tEXt chunk
//! `texmap:lightmap-scale`; [`read_png16`] reads it back. [`to_rgba16`] gives the same codes
//! for an RGBA16 UNORM upload.
//!
//! The work is spread over rows with rayon; every texel is computed by one thread in a fixed
//! order, so the result is bit-identical for any thread count.
#![forbid(unsafe_code)]

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use glam::{Mat3, Vec2, Vec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::reference::Bvh;
use crate::scene::area_light::AreaLight;
use crate::scene::{Light, Mesh, Scene};

/// The tEXt keyword that holds a PNG light map's scale.
pub const SCALE_KEYWORD: &str = "texmap:lightmap-scale";

/// The largest light-map side [`bake_object`] accepts.
pub const MAX_RESOLUTION: u32 = 8192;

/// Smallest uv1 triangle area (in uv units²) that counts as a chart triangle.
const MIN_UV_AREA: f64 = 1e-12;

/// Tolerance on uv1 lying inside [0, 1].
const UV_TOLERANCE: f32 = 1e-5;

/// How a light map is baked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeSettings {
    /// Texels per side of the square map (1 to [`MAX_RESOLUTION`]).
    ///
    /// Default: `128`.
    pub resolution: u32,
    /// Sample positions per texel: a regular √n × √n grid of cell centres (n rounded up to a
    /// square), deterministic. Must be at least 1.
    ///
    /// Default: `4`.
    pub samples: u32,
    /// Rings of texels each chart grows by (see [`dilate`]).
    ///
    /// Default: `4`.
    pub dilate: u32,
    /// Points per area light per sample position: a √n × √n grid of cell centres (n rounded up
    /// to a square). Must be at least 1.
    ///
    /// Default: `16`.
    pub area_samples: u32,
    /// Shadow-ray origin offset along the geometric normal, world units; 0 (or any value not
    /// greater than 0) picks 10⁻⁴ times the scene's bounding-box diagonal.
    ///
    /// Default: `0.0`.
    pub offset: f32,
}

impl Default for BakeSettings {
    fn default() -> Self {
        Self {
            resolution: 128,
            samples: 4,
            dilate: 4,
            area_samples: 16,
            offset: 0.0,
        }
    }
}

/// An area light with its emission, for the baker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeAreaLight {
    /// The parallelogram.
    pub light: AreaLight,
    /// Emitted radiance (linear RGB), constant over the surface and over directions.
    pub radiance: Vec3,
    /// Emits from both faces; otherwise only toward (c1 − c0) × (c3 − c0).
    pub two_sided: bool,
}

impl BakeAreaLight {
    /// A one-sided emitter of `radiance` facing (c1 − c0) × (c3 − c0).
    pub fn new(light: AreaLight, radiance: Vec3) -> Self {
        Self {
            light,
            radiance,
            two_sided: false,
        }
    }
}

/// A baked light map: direct irradiance per texel, rows top first.
#[derive(Debug, Clone, PartialEq)]
pub struct LightMap {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Irradiance (linear RGB) of texel (x, y) at index y · width + x.
    pub texels: Vec<[f32; 3]>,
    /// Fraction of each texel's sample positions that fell inside a chart triangle (0 for texels
    /// filled by dilation).
    pub coverage: Vec<f32>,
}

impl LightMap {
    /// An all-zero, uncovered map.
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            texels: vec![[0.0; 3]; n],
            coverage: vec![0.0; n],
        }
    }

    /// Texel (x, y); panics when out of range.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        assert!(
            x < self.width && y < self.height,
            "texel ({x}, {y}) outside the map"
        );
        self.texels[y as usize * self.width as usize + x as usize]
    }

    /// Bilinear lookup at `uv` with texel centres at ((i + ½)/W, (j + ½)/H), clamped to the edge
    /// (the GPU's linear filter with clamp-to-edge addressing). An empty map gives zero.
    pub fn sample(&self, uv: Vec2) -> [f32; 3] {
        if self.width == 0 || self.height == 0 {
            return [0.0; 3];
        }
        let axis = |t: f32, n: u32| {
            let f = (t * n as f32 - 0.5).clamp(0.0, (n - 1) as f32);
            let f = if f.is_nan() { 0.0 } else { f };
            let i0 = f.floor() as u32;
            (i0, (i0 + 1).min(n - 1), f - i0 as f32)
        };
        let (x0, x1, tx) = axis(uv.x, self.width);
        let (y0, y1, ty) = axis(uv.y, self.height);
        let (a, b, c, d) = (
            self.get(x0, y0),
            self.get(x1, y0),
            self.get(x0, y1),
            self.get(x1, y1),
        );
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * tx;
            let bottom = c[k] + (d[k] - c[k]) * tx;
            top + (bottom - top) * ty
        })
    }

    /// The largest component over all texels (0 for an empty or all-zero map).
    pub fn max_component(&self) -> f32 {
        self.texels.iter().flatten().fold(0.0f32, |m, &v| m.max(v))
    }
}

/// One uv1 triangle of the object, in world space.
struct ChartTri {
    uv: [[f64; 2]; 3],
    /// 1 / (twice the signed uv area).
    inv_area: f64,
    position: [Vec3; 3],
    normal: [Vec3; 3],
    /// Unit geometric normal (any orientation; the baker faces it toward each light).
    geometric: Vec3,
}

/// The chart triangles of `object`, or an error naming it.
fn chart_triangles(scene: &Scene, object: usize) -> Result<Vec<ChartTri>> {
    let o = scene.objects.get(object).ok_or_else(|| {
        Error::Invalid(format!(
            "light-map bake: object {object} out of range (the scene has {})",
            scene.objects.len()
        ))
    })?;
    let name = format!("object {object} `{}`", o.name);
    let mesh: &Mesh = scene.meshes.get(o.mesh).ok_or_else(|| {
        Error::Invalid(format!(
            "light-map bake: {name}: mesh index {} out of range",
            o.mesh
        ))
    })?;
    let nm = Mat3::from_mat4(o.transform).inverse().transpose();
    let mut tris = Vec::new();
    for t in mesh.indices.chunks_exact(3) {
        let mut v = [crate::scene::Vertex::default(); 3];
        for (k, &i) in t.iter().enumerate() {
            v[k] = *mesh.vertices.get(i as usize).ok_or_else(|| {
                Error::Invalid(format!(
                    "light-map bake: {name}: mesh `{}` index {i} out of range ({} vertices)",
                    mesh.name,
                    mesh.vertices.len()
                ))
            })?;
        }
        for vert in &v {
            let [u, w] = vert.uv1;
            let inside = |c: f32| (-UV_TOLERANCE..=1.0 + UV_TOLERANCE).contains(&c);
            if !inside(u) || !inside(w) {
                return Err(Error::Invalid(format!(
                    "light-map bake: {name}: mesh `{}` has TEXCOORD_1 ({u}, {w}) outside [0, 1]; \
                     light-map charts must lie inside the unit square",
                    mesh.name
                )));
            }
        }
        let uv = v.map(|x| [x.uv1[0] as f64, x.uv1[1] as f64]);
        let area2 =
            (uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1]) - (uv[2][0] - uv[0][0]) * (uv[1][1] - uv[0][1]);
        if area2.abs() <= 2.0 * MIN_UV_AREA {
            continue;
        }
        let position = v.map(|x| o.transform.transform_point3(Vec3::from(x.position)));
        let normal = v.map(|x| (nm * Vec3::from(x.normal)).normalize_or_zero());
        let face = (normal[0] + normal[1] + normal[2]).normalize_or(Vec3::Y);
        let geometric = (position[1] - position[0])
            .cross(position[2] - position[0])
            .normalize_or(face);
        tris.push(ChartTri {
            uv,
            inv_area: 1.0 / area2,
            position,
            normal,
            geometric,
        });
    }
    if tris.is_empty() {
        return Err(Error::Invalid(format!(
            "light-map bake: {name} (mesh `{}`) has no light-map chart (TEXCOORD_1): every uv1 \
             triangle is degenerate",
            mesh.name
        )));
    }
    Ok(tris)
}

/// Whether `object` has at least one non-degenerate uv1 triangle (errors other than a missing
/// chart still surface from [`bake_object`]).
fn has_chart(scene: &Scene, object: usize) -> bool {
    let Some(mesh) = scene.objects.get(object).and_then(|o| scene.meshes.get(o.mesh)) else {
        return true;
    };
    mesh.indices.chunks_exact(3).any(|t| {
        let uv = |k: usize| {
            mesh.vertices
                .get(t[k] as usize)
                .map_or([0.0f64; 2], |v| [v.uv1[0] as f64, v.uv1[1] as f64])
        };
        let (a, b, c) = (uv(0), uv(1), uv(2));
        let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        area2.abs() > 2.0 * MIN_UV_AREA
    })
}

/// `range_window` of `scene.glsl`: 1 for no range (or a non-positive one).
fn range_window(d: f32, range: Option<f32>) -> f32 {
    match range {
        Some(r) if r > 0.0 => {
            let x = d / r;
            let w = (1.0 - x * x * x * x).clamp(0.0, 1.0);
            w * w
        }
        _ => 1.0,
    }
}

/// The lights of one bake, with the scene-derived constants.
struct Lighting<'a> {
    bvh: &'a Bvh,
    lights: Vec<Light>,
    area: Vec<AreaPoints>,
    offset: f32,
}

/// An area light's stratified points, each carrying L · A / N.
struct AreaPoints {
    points: Vec<Vec3>,
    normal: Vec3,
    weight: Vec3,
    two_sided: bool,
}

impl Lighting<'_> {
    /// A shadow ray from `p` (geometric normal `ng`) toward `target` along unit `l`, `dist` away
    /// from `p`: whether the light reaches.
    fn visible(&self, p: Vec3, ng: Vec3, l: Vec3, dist: f32) -> bool {
        let side = if ng.dot(l) >= 0.0 { ng } else { -ng };
        let origin = p + side * self.offset;
        if dist == f32::MAX {
            return !self.bvh.occluded(origin, l, f32::MAX);
        }
        // Re-aim from the offset origin so the ray still ends at the light.
        let target = p + l * dist;
        let v = target - origin;
        let len = v.length();
        if len <= self.offset {
            return true;
        }
        !self.bvh.occluded(origin, v / len, len - self.offset)
    }

    /// Direct irradiance at `p` with shading normal `n` and geometric normal `ng`.
    fn irradiance(&self, p: Vec3, n: Vec3, ng: Vec3) -> Vec3 {
        let mut e = Vec3::ZERO;
        for light in &self.lights {
            // Per light: the unit direction toward it, the distance the shadow ray covers and
            // the falloff (inverse square, range window and spot cone, as the shader).
            let (l, dist, color, atten) = match *light {
                Light::Directional { direction, color, .. } => {
                    (direction.normalize_or(Vec3::Y), f32::MAX, color, 1.0)
                }
                Light::Point {
                    position,
                    color,
                    range,
                    ..
                } => {
                    let v = position - p;
                    let dist = v.length().max(1e-4);
                    (v / dist, dist, color, range_window(dist, range) / (dist * dist))
                }
                Light::Spot {
                    position,
                    direction,
                    color,
                    range,
                    inner_cone,
                    outer_cone,
                    ..
                } => {
                    let v = position - p;
                    let dist = v.length().max(1e-4);
                    let l = v / dist;
                    let cd = (-l).dot(direction.normalize_or(-Vec3::Y));
                    let (cos_outer, cos_inner) = (outer_cone.cos(), inner_cone.cos());
                    let t = ((cd - cos_outer) / (cos_inner - cos_outer).max(1e-4)).clamp(0.0, 1.0);
                    (l, dist, color, range_window(dist, range) / (dist * dist) * t * t)
                }
            };
            let cos = n.dot(l);
            if cos > 0.0 && atten > 0.0 && self.visible(p, ng, l, dist) {
                e += color * (cos * atten);
            }
        }
        for a in &self.area {
            let mut sum = 0.0f32;
            for &q in &a.points {
                let v = q - p;
                let d2 = v.length_squared();
                if d2 <= 1e-12 {
                    continue;
                }
                let dist = d2.sqrt();
                let l = v / dist;
                let cos_r = n.dot(l);
                let cos_l = -l.dot(a.normal);
                let cos_l = if a.two_sided { cos_l.abs() } else { cos_l };
                if cos_r > 0.0 && cos_l > 0.0 && self.visible(p, ng, l, dist) {
                    sum += cos_r * cos_l / d2;
                }
            }
            e += a.weight * sum;
        }
        e
    }
}

/// Points per side of a stratified grid of at least `n` points.
fn grid_side(n: u32) -> u32 {
    let mut m = (n as f64).sqrt().floor() as u32;
    while m * m < n {
        m += 1;
    }
    m.max(1)
}

fn check_settings(settings: &BakeSettings) -> Result<()> {
    if settings.resolution == 0 || settings.resolution > MAX_RESOLUTION {
        return Err(Error::Invalid(format!(
            "light-map bake: resolution {} must be between 1 and {MAX_RESOLUTION}",
            settings.resolution
        )));
    }
    if settings.samples == 0 {
        return Err(Error::Invalid(
            "light-map bake: samples must be at least 1 per texel".into(),
        ));
    }
    if settings.area_samples == 0 {
        return Err(Error::Invalid(
            "light-map bake: area_samples must be at least 1 per area light".into(),
        ));
    }
    if !settings.offset.is_finite() {
        return Err(Error::Invalid("light-map bake: offset must be finite".into()));
    }
    Ok(())
}

fn lighting<'a>(
    scene: &Scene,
    bvh: &'a Bvh,
    lights: &[usize],
    area: &[BakeAreaLight],
    settings: &BakeSettings,
) -> Result<Lighting<'a>> {
    let lights = lights
        .iter()
        .map(|&i| {
            scene.lights.get(i).copied().ok_or_else(|| {
                Error::Invalid(format!(
                    "light-map bake: light {i} out of range (the scene has {})",
                    scene.lights.len()
                ))
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let m = grid_side(settings.area_samples);
    let area = area
        .iter()
        .map(|a| {
            let [c0, c1, _, c3] = a.light.corners;
            let points = (0..m * m)
                .map(|k| {
                    a.light.point(Vec2::new(
                        ((k % m) as f32 + 0.5) / m as f32,
                        ((k / m) as f32 + 0.5) / m as f32,
                    ))
                })
                .collect::<Vec<_>>();
            AreaPoints {
                normal: (c1 - c0).cross(c3 - c0).normalize_or(Vec3::Y),
                weight: a.radiance * (a.light.area() / points.len() as f32),
                points,
                two_sided: a.two_sided,
            }
        })
        .collect();
    let offset = if settings.offset > 0.0 {
        settings.offset
    } else {
        let (lo, hi) = scene.bounds();
        (hi - lo).length().max(1e-3) * 1e-4
    };
    Ok(Lighting {
        bvh,
        lights,
        area,
        offset,
    })
}

/// Bakes `object`'s light map with [`bake_object_with_progress`], reporting nothing.
pub fn bake_object(
    scene: &Scene,
    bvh: &Bvh,
    object: usize,
    lights: &[usize],
    area_lights: &[BakeAreaLight],
    settings: &BakeSettings,
) -> Result<LightMap> {
    bake_object_with_progress(scene, bvh, object, lights, area_lights, settings, &|_| {})
}

/// Bakes the direct irradiance of `lights` (indices into [`Scene::lights`]) and `area_lights`
/// into `object`'s uv1 charts, shadowed through `bvh` (built over the same scene), then grows the
/// charts by `settings.dilate` texels. `progress` receives the fraction of rows done, in
/// increasing order, ending with 1.
///
/// Errors: the object or a light out of range; a mesh whose uv1 triangles are all degenerate
/// ("has no light-map chart"); uv1 outside [0, 1]; resolution 0 or above [`MAX_RESOLUTION`];
/// zero samples.
pub fn bake_object_with_progress(
    scene: &Scene,
    bvh: &Bvh,
    object: usize,
    lights: &[usize],
    area_lights: &[BakeAreaLight],
    settings: &BakeSettings,
    progress: &(dyn Fn(f32) + Sync),
) -> Result<LightMap> {
    check_settings(settings)?;
    let tris = chart_triangles(scene, object)?;
    let lighting = lighting(scene, bvh, lights, area_lights, settings)?;
    let res = settings.resolution;
    let size = res as usize;
    let m = grid_side(settings.samples) as usize;
    let per_texel = m * m;

    // Triangles per row, in index order (the first triangle containing a sample wins).
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); size];
    let span = |lo: f64, hi: f64| {
        let a = ((lo * res as f64).floor() as i64 - 1).clamp(0, size as i64 - 1) as usize;
        let b = ((hi * res as f64).floor() as i64 + 1).clamp(0, size as i64 - 1) as usize;
        (a, b)
    };
    let mut xspans = Vec::with_capacity(tris.len());
    for (ti, t) in tris.iter().enumerate() {
        let (u_lo, u_hi) = (
            t.uv[0][0].min(t.uv[1][0]).min(t.uv[2][0]),
            t.uv[0][0].max(t.uv[1][0]).max(t.uv[2][0]),
        );
        let (v_lo, v_hi) = (
            t.uv[0][1].min(t.uv[1][1]).min(t.uv[2][1]),
            t.uv[0][1].max(t.uv[1][1]).max(t.uv[2][1]),
        );
        let (y0, y1) = span(v_lo, v_hi);
        for row in &mut rows[y0..=y1] {
            row.push(ti as u32);
        }
        xspans.push(span(u_lo, u_hi));
    }

    let mut map = LightMap::new(res, res);
    let done = Mutex::new(0u32);
    map.texels
        .par_chunks_mut(size)
        .zip(map.coverage.par_chunks_mut(size))
        .enumerate()
        .for_each(|(y, (texels, coverage))| {
            // (triangle, b1, b2) for each sample position of the row.
            let mut hits: Vec<Option<(u32, f64, f64)>> = vec![None; size * per_texel];
            for &ti in &rows[y] {
                let t = &tris[ti as usize];
                let (x0, x1) = xspans[ti as usize];
                let a = t.uv[0];
                let (e1, e2) = (
                    [t.uv[1][0] - a[0], t.uv[1][1] - a[1]],
                    [t.uv[2][0] - a[0], t.uv[2][1] - a[1]],
                );
                for x in x0..=x1 {
                    for s in 0..per_texel {
                        let slot = &mut hits[x * per_texel + s];
                        if slot.is_some() {
                            continue;
                        }
                        let (i, j) = (s % m, s / m);
                        let u = (x as f64 + (i as f64 + 0.5) / m as f64) / res as f64;
                        let v = (y as f64 + (j as f64 + 0.5) / m as f64) / res as f64;
                        let (pu, pv) = (u - a[0], v - a[1]);
                        let b1 = (pu * e2[1] - e2[0] * pv) * t.inv_area;
                        let b2 = (e1[0] * pv - pu * e1[1]) * t.inv_area;
                        const EPS: f64 = -1e-9;
                        if b1 >= EPS && b2 >= EPS && 1.0 - b1 - b2 >= EPS {
                            *slot = Some((ti, b1, b2));
                        }
                    }
                }
            }
            for x in 0..size {
                let mut sum = [0.0f64; 3];
                let mut count = 0usize;
                for &(ti, b1, b2) in hits[x * per_texel..(x + 1) * per_texel].iter().flatten() {
                    let t = &tris[ti as usize];
                    let (b1, b2) = (b1 as f32, b2 as f32);
                    let b0 = 1.0 - b1 - b2;
                    let p = t.position[0] * b0 + t.position[1] * b1 + t.position[2] * b2;
                    let n =
                        (t.normal[0] * b0 + t.normal[1] * b1 + t.normal[2] * b2).normalize_or(t.geometric);
                    let e = lighting.irradiance(p, n, t.geometric);
                    for k in 0..3 {
                        sum[k] += e[k] as f64;
                    }
                    count += 1;
                }
                if count > 0 {
                    texels[x] = sum.map(|c| (c / count as f64) as f32);
                    coverage[x] = count as f32 / per_texel as f32;
                }
            }
            let mut done = done.lock().unwrap_or_else(|e| e.into_inner());
            *done += 1;
            progress(*done as f32 / res as f32);
        });
    dilate(&mut map, settings.dilate);
    Ok(map)
}

/// Grows every chart outward by `texels` rings: each empty texel (coverage 0, not yet filled)
/// next to a covered or already-filled texel takes the mean of those 8-neighbours, one ring at a
/// time, so a texel within `texels` (Chebyshev distance) of a chart ends up filled. Covered
/// texels, partially covered ones included, keep their values; coverage is left as baked.
pub fn dilate(map: &mut LightMap, texels: u32) {
    let (w, h) = (map.width as usize, map.height as usize);
    let mut filled: Vec<bool> = map.coverage.iter().map(|&c| c > 0.0).collect();
    for _ in 0..texels {
        let mut ring = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if filled[y * w + x] {
                    continue;
                }
                let mut sum = [0.0f64; 3];
                let mut n = 0u32;
                for yy in y.saturating_sub(1)..(y + 2).min(h) {
                    for xx in x.saturating_sub(1)..(x + 2).min(w) {
                        let j = yy * w + xx;
                        if filled[j] {
                            for (s, v) in sum.iter_mut().zip(map.texels[j]) {
                                *s += v as f64;
                            }
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    ring.push((y * w + x, sum.map(|s| (s / n as f64) as f32)));
                }
            }
        }
        if ring.is_empty() {
            break;
        }
        for (i, v) in ring {
            map.texels[i] = v;
            filled[i] = true;
        }
    }
}

/// Bakes every object of `scene` whose mesh has a light-map chart (a non-degenerate uv1
/// triangle), skipping the others, with one BVH for all. `progress` receives the overall
/// fraction done. Returns (object index, map) in object order.
pub fn bake_scene(
    scene: &Scene,
    lights: &[usize],
    area: &[BakeAreaLight],
    settings: &BakeSettings,
    progress: &(dyn Fn(f32) + Sync),
) -> Result<Vec<(usize, LightMap)>> {
    check_settings(settings)?;
    let bvh = Bvh::new(scene);
    let objects: Vec<usize> = (0..scene.objects.len())
        .filter(|&i| has_chart(scene, i))
        .collect();
    let total = objects.len().max(1) as f32;
    let mut out = Vec::with_capacity(objects.len());
    for (k, &object) in objects.iter().enumerate() {
        let part = |f: f32| progress((k as f32 + f) / total);
        let map = bake_object_with_progress(scene, &bvh, object, lights, area, settings, &part)?;
        out.push((object, map));
    }
    progress(1.0);
    Ok(out)
}

/// The map's encoding scale: its largest component, or 1 when that is not positive.
fn encoding_scale(map: &LightMap) -> f32 {
    let m = map.max_component();
    if m > 0.0 && m.is_finite() {
        m
    } else {
        1.0
    }
}

fn encode(v: f32, scale: f32) -> u16 {
    let c = (v / scale * 65535.0).round();
    if c.is_nan() {
        0
    } else {
        c.clamp(0.0, 65535.0) as u16
    }
}

/// RGBA16 UNORM codes (code = round(E / scale · 65535), alpha 65535), rows top first, and the
/// scale to multiply a fetched value by.
pub fn to_rgba16(map: &LightMap) -> (Vec<u16>, f32) {
    let scale = encoding_scale(map);
    let mut out = Vec::with_capacity(map.texels.len() * 4);
    for t in &map.texels {
        out.extend(t.map(|v| encode(v, scale)));
        out.push(u16::MAX);
    }
    (out, scale)
}

fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// Writes `map` as a 16-bit RGB PNG (see the module header) to `path`, through `path` + ".tmp"
/// and a rename; returns the scale.
pub fn write_png16(map: &LightMap, path: &Path) -> Result<f32> {
    if map.width == 0 || map.height == 0 || map.texels.len() != map.width as usize * map.height as usize {
        return Err(Error::Invalid(format!(
            "{}: light map {}x{} with {} texels cannot be written",
            path.display(),
            map.width,
            map.height,
            map.texels.len()
        )));
    }
    let scale = encoding_scale(map);
    let tmp = tmp_path(path);
    let result = (|| -> Result<()> {
        let io = |e: std::io::Error| Error::io(&tmp, e);
        let png_err = |e: png::EncodingError| Error::io(&tmp, std::io::Error::other(e));
        let mut out = BufWriter::new(File::create(&tmp).map_err(io)?);
        let mut enc = png::Encoder::new(&mut out, map.width, map.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Sixteen);
        enc.add_text_chunk(SCALE_KEYWORD.to_string(), format!("{scale:e}"))
            .map_err(png_err)?;
        let mut writer = enc.write_header().map_err(png_err)?;
        let mut data = Vec::with_capacity(map.texels.len() * 6);
        for t in &map.texels {
            for v in t {
                data.extend(encode(*v, scale).to_be_bytes());
            }
        }
        writer.write_image_data(&data).map_err(png_err)?;
        writer.finish().map_err(png_err)?;
        out.flush().map_err(io)?;
        let file = out.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })?;
    Ok(scale)
}

/// Reads a light map written by [`write_png16`]: a 16-bit RGB or RGBA PNG whose
/// `texmap:lightmap-scale` chunk gives the scale, or an 8-bit RGB/RGBA one (scale from the chunk,
/// else 1). Returns the decoded irradiance (coverage 1 everywhere) and the scale.
pub fn read_png16(path: &Path) -> Result<(LightMap, f32)> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let bad = |why: String| Error::Invalid(format!("{}: {why}", path.display()));
    let decode = |e: png::DecodingError| bad(format!("not a readable PNG: {e}"));
    let mut reader = png::Decoder::new(BufReader::new(file))
        .read_info()
        .map_err(decode)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| bad("image too large".into()))?;
    let mut buf = vec![0u8; size];
    let frame = reader.next_frame(&mut buf).map_err(decode)?;
    let info = reader.info();
    let scale_text = info
        .uncompressed_latin1_text
        .iter()
        .find(|c| c.keyword == SCALE_KEYWORD)
        .map(|c| c.text.clone());
    let channels = match frame.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => return Err(bad(format!("light maps are RGB or RGBA, this PNG is {other:?}"))),
    };
    let sixteen = match frame.bit_depth {
        png::BitDepth::Sixteen => true,
        png::BitDepth::Eight => false,
        other => {
            return Err(bad(format!(
                "light maps are 16-bit (or 8-bit), this PNG is {other:?}"
            )))
        }
    };
    let scale = match scale_text {
        Some(text) => {
            let s: f32 = text
                .trim()
                .parse()
                .map_err(|_| bad(format!("`{SCALE_KEYWORD}` is `{text}`, not a number")))?;
            if !(s.is_finite() && s > 0.0) {
                return Err(bad(format!("`{SCALE_KEYWORD}` {s} must be positive and finite")));
            }
            s
        }
        None if sixteen => {
            return Err(bad(format!(
                "16-bit light map without the `{SCALE_KEYWORD}` tEXt chunk"
            )))
        }
        None => 1.0,
    };
    let (w, h) = (frame.width, frame.height);
    let mut map = LightMap::new(w, h);
    let bytes = if sixteen { 2 } else { 1 };
    let (max, row) = (if sixteen { 65535.0 } else { 255.0 }, frame.line_size);
    for y in 0..h as usize {
        for x in 0..w as usize {
            let at = y * row + x * channels * bytes;
            let code = |k: usize| {
                let i = at + k * bytes;
                if sixteen {
                    u16::from_be_bytes([buf[i], buf[i + 1]]) as f32
                } else {
                    buf[i] as f32
                }
            };
            map.texels[y * w as usize + x] = [0, 1, 2].map(|k| code(k) / max * scale);
        }
    }
    map.coverage.fill(1.0);
    Ok((map, scale))
}

/// The lights of `scene` the baker includes: those marked [`crate::scene::LightBake::Baked`] or
/// `Both`, in scene order.
pub fn baked_lights(scene: &Scene) -> Vec<usize> {
    (0..scene.lights.len())
        .filter(|&i| scene.light_bake(i).is_baked())
        .collect()
}

/// Gives each object of `maps` its light map: the map becomes a 16-bit scene image (RGBA16
/// codes and their scale, [`to_rgba16`]) sampled on TEXCOORD_1 with clamp to edge, on a copy of
/// the object's material (materials may be shared, light maps are per object).
pub fn apply_light_maps(scene: &mut Scene, maps: &[(usize, LightMap)]) -> Result<()> {
    use crate::scene::{SamplerInfo, TextureRef, Wrap};
    scene.samplers.push(SamplerInfo {
        wrap: [Wrap::Clamp; 2],
        mip_linear: None,
        ..Default::default()
    });
    let sampler = scene.samplers.len() - 1;
    for (object, map) in maps {
        let o = scene
            .objects
            .get(*object)
            .ok_or_else(|| Error::Invalid(format!("light map for missing object {object}")))?;
        let (codes, scale) = to_rgba16(map);
        let name = format!("light map of `{}`", o.name);
        scene.images.push(crate::scene::ImageData::rgba16(
            &name, map.width, map.height, codes,
        ));
        let mut material = scene.materials[o.material].clone();
        material.name = format!("{} (light-mapped `{}`)", material.name, o.name);
        material.light_map = Some(TextureRef {
            image: scene.images.len() - 1,
            sampler,
            tex_coord: 1,
            transform: Default::default(),
        });
        material.light_map_scale = scale;
        scene.materials.push(material);
        scene.objects[*object].material = scene.materials.len() - 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::procedural;
    use glam::Mat4;

    fn plane_scene(size: f32) -> Scene {
        let mut s = Scene::default();
        let m = s.add_mesh(procedural::plane(size, 4));
        let mat = s.add_material(Default::default());
        s.add_object("floor", m, mat, Mat4::IDENTITY);
        s
    }

    /// World point of uv1 on the plane of `plane_scene`.
    fn plane_point(size: f32, uv: Vec2) -> Vec3 {
        Vec3::new(-size * 0.5 + uv.x * size, 0.0, -size * 0.5 + uv.y * size)
    }

    fn one_sample(resolution: u32) -> BakeSettings {
        BakeSettings {
            resolution,
            samples: 1,
            dilate: 0,
            ..Default::default()
        }
    }

    #[test]
    fn bake_grid_side_rounds_up() {
        assert_eq!([1, 2, 4, 5, 9, 10].map(grid_side), [1, 2, 2, 3, 3, 4]);
    }

    #[test]
    fn bake_spot_and_range_match_the_shader_terms() {
        let mut s = plane_scene(4.0);
        let (inner, outer, range) = (0.3f32, 0.6f32, 3.5f32);
        let pos = Vec3::new(0.2, 2.0, -0.1);
        s.lights.push(Light::Spot {
            position: pos,
            direction: -Vec3::Y,
            color: Vec3::new(10.0, 5.0, 1.0),
            range: Some(range),
            inner_cone: inner,
            outer_cone: outer,
            casts_shadows: true,
        });
        let bvh = Bvh::new(&s);
        let map = bake_object(&s, &bvh, 0, &[0], &[], &one_sample(32)).unwrap();
        let mut in_falloff = 0;
        for y in 0..32 {
            for x in 0..32 {
                let uv = Vec2::new((x as f32 + 0.5) / 32.0, (y as f32 + 0.5) / 32.0);
                let p = plane_point(4.0, uv);
                let v = pos - p;
                let d = v.length();
                let l = v / d;
                let cd = -l.dot(-Vec3::Y);
                let t = ((cd - outer.cos()) / (inner.cos() - outer.cos())).clamp(0.0, 1.0);
                in_falloff += usize::from(t > 0.0 && t < 1.0);
                let w = (1.0 - (d / range).powi(4)).clamp(0.0, 1.0).powi(2);
                let e = Vec3::new(10.0, 5.0, 1.0) * (l.y * w * t * t / (d * d));
                let got = Vec3::from(map.get(x, y));
                assert!(
                    (got - e).abs().max_element() <= 1e-4 * e.max_element().max(1e-3),
                    "texel ({x}, {y}): baked {got}, expected {e}"
                );
            }
        }
        assert!(
            in_falloff > 20,
            "the test must cross the cone's falloff ({in_falloff} texels)"
        );
    }

    #[test]
    fn bake_directional_light_is_cos_weighted() {
        let mut s = plane_scene(2.0);
        let dir = Vec3::new(1.0, 2.0, 0.5).normalize();
        s.lights.push(Light::sun(dir, Vec3::splat(3.0)));
        let bvh = Bvh::new(&s);
        let map = bake_object(&s, &bvh, 0, &[0], &[], &one_sample(8)).unwrap();
        for t in &map.texels {
            assert!((t[0] - 3.0 * dir.y).abs() < 1e-5, "{t:?} vs {}", 3.0 * dir.y);
        }
        assert!(map.coverage.iter().all(|&c| c == 1.0));
    }

    /// Irradiance under the centre of an a × b rectangle of radiance L parallel to the receiver
    /// at height h: four corner rectangles of the classic form factor (Howell's catalogue, C-11).
    fn rectangle_center_irradiance(l: f32, a: f64, b: f64, h: f64) -> f64 {
        let (x, y) = (a / 2.0 / h, b / 2.0 / h);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        let f = (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * std::f64::consts::PI);
        std::f64::consts::PI * l as f64 * 4.0 * f
    }

    #[test]
    fn bake_area_light_matches_the_form_factor_and_is_one_sided() {
        let s = plane_scene(4.0);
        let bvh = Bvh::new(&s);
        let h = 1.0f32;
        // Corners ordered so that (c1 − c0) × (c3 − c0) points down, toward the plane.
        let down = AreaLight::new([
            Vec3::new(-0.5, h, -0.5),
            Vec3::new(0.5, h, -0.5),
            Vec3::new(0.5, h, 0.5),
            Vec3::new(-0.5, h, 0.5),
        ])
        .unwrap();
        let centre = bake_object(
            &s,
            &bvh,
            0,
            &[],
            &[BakeAreaLight::new(down, Vec3::ONE)],
            &BakeSettings {
                area_samples: 400,
                ..one_sample(1)
            },
        )
        .unwrap();
        let expected = rectangle_center_irradiance(1.0, 1.0, 1.0, h as f64);
        let got = centre.get(0, 0)[0] as f64;
        assert!(
            (got - expected).abs() / expected < 5e-3,
            "area light: baked {got}, analytic {expected}"
        );
        let mut up = down;
        up.corners.swap(1, 3);
        let dark = bake_object(
            &s,
            &bvh,
            0,
            &[],
            &[BakeAreaLight::new(up, Vec3::ONE)],
            &one_sample(1),
        )
        .unwrap();
        assert_eq!(
            dark.get(0, 0),
            [0.0; 3],
            "a one-sided light facing away gives nothing"
        );
        let both = BakeAreaLight {
            two_sided: true,
            ..BakeAreaLight::new(up, Vec3::ONE)
        };
        let two = bake_object(
            &s,
            &bvh,
            0,
            &[],
            &[both],
            &BakeSettings {
                area_samples: 400,
                ..one_sample(1)
            },
        )
        .unwrap();
        assert!((two.get(0, 0)[0] as f64 - expected).abs() / expected < 5e-3);
    }

    #[test]
    fn bake_dilate_fills_rings_and_keeps_covered_texels() {
        let mut map = LightMap::new(7, 7);
        map.texels[3 * 7 + 3] = [2.0, 4.0, 6.0];
        map.coverage[3 * 7 + 3] = 0.25;
        let mut one = map.clone();
        dilate(&mut one, 1);
        for y in 0..7u32 {
            for x in 0..7u32 {
                let ring = (x as i32 - 3).abs().max((y as i32 - 3).abs());
                let want = if ring <= 1 { [2.0, 4.0, 6.0] } else { [0.0; 3] };
                assert_eq!(one.get(x, y), want, "({x}, {y})");
            }
        }
        assert_eq!(one.coverage, map.coverage, "dilation leaves coverage alone");
        dilate(&mut map, 10);
        assert!(map.texels.iter().all(|&t| t == [2.0, 4.0, 6.0]));
    }

    #[test]
    fn bake_sample_is_bilinear_with_centres_at_half_texels() {
        let mut map = LightMap::new(2, 1);
        map.texels = vec![[0.0; 3], [1.0; 3]];
        assert_eq!(map.sample(Vec2::new(0.25, 0.5))[0], 0.0);
        assert_eq!(map.sample(Vec2::new(0.5, 0.5))[0], 0.5);
        assert_eq!(map.sample(Vec2::new(0.625, 0.5))[0], 0.75);
        assert_eq!(map.sample(Vec2::new(1.5, -3.0))[0], 1.0, "clamped to the edge");
    }

    #[test]
    fn bake_progress_reaches_one_in_order() {
        let mut s = plane_scene(2.0);
        s.lights.push(Light::sun(Vec3::Y, Vec3::ONE));
        let bvh = Bvh::new(&s);
        let seen = Mutex::new(Vec::new());
        bake_object_with_progress(&s, &bvh, 0, &[0], &[], &one_sample(16), &|f| {
            seen.lock().unwrap().push(f)
        })
        .unwrap();
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen.len(), 16);
        assert!(seen.windows(2).all(|w| w[0] < w[1]), "{seen:?}");
        assert_eq!(*seen.last().unwrap(), 1.0);
    }

    #[test]
    fn bake_rejects_bad_input_with_clear_errors() {
        let mut s = plane_scene(2.0);
        s.lights.push(Light::sun(Vec3::Y, Vec3::ONE));
        let bvh = Bvh::new(&s);
        let err = |r: Result<LightMap>| r.unwrap_err().to_string();
        let e = err(bake_object(&s, &bvh, 3, &[0], &[], &one_sample(8)));
        assert!(e.contains("object 3 out of range"), "{e}");
        let e = err(bake_object(&s, &bvh, 0, &[7], &[], &one_sample(8)));
        assert!(e.contains("light 7 out of range"), "{e}");
        for (settings, what) in [
            (one_sample(0), "resolution 0"),
            (one_sample(8193), "resolution 8193"),
            (
                BakeSettings {
                    samples: 0,
                    ..one_sample(8)
                },
                "samples",
            ),
        ] {
            let e = err(bake_object(&s, &bvh, 0, &[0], &[], &settings));
            assert!(e.contains(what), "{e}");
        }
        let mut broken = s.clone();
        broken.meshes[0].vertices.clear();
        let e = err(bake_object(&broken, &bvh, 0, &[0], &[], &one_sample(8)));
        assert!(e.contains("index 0 out of range (0 vertices)"), "{e}");
        s.meshes[0].vertices[0].uv1 = [1.5, 0.0];
        let e = err(bake_object(&s, &bvh, 0, &[0], &[], &one_sample(8)));
        assert!(e.contains("outside [0, 1]") && e.contains("`floor`"), "{e}");
        for v in &mut s.meshes[0].vertices {
            v.uv1 = [0.0; 2];
        }
        let e = err(bake_object(&s, &bvh, 0, &[0], &[], &one_sample(8)));
        assert!(
            e.contains("`floor`") && e.contains("has no light-map chart (TEXCOORD_1)"),
            "{e}"
        );
    }

    #[test]
    fn bake_rgba16_codes() {
        let mut map = LightMap::new(2, 1);
        map.texels = vec![[0.0, 1.0, 2.0], [4.0, 0.5, 0.0]];
        let (codes, scale) = to_rgba16(&map);
        assert_eq!(scale, 4.0);
        assert_eq!(codes, vec![0, 16384, 32768, 65535, 65535, 8192, 0, 65535]);
        let (zero, s) = to_rgba16(&LightMap::new(1, 1));
        assert_eq!((zero, s), (vec![0, 0, 0, 65535], 1.0));
    }
}
