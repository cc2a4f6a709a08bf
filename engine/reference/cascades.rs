//! Cascaded shadow maps judged on the CPU: the hard shadow test of each receiver point evaluated
//! exactly as the lighting pass does it (nearest texel, the automatic normal offset), with each
//! texel's stored depth found by a ray from the texel centre along the light through the scene
//! (what the rasteriser stores for that texel), so that frames with different cascade matrices
//! can be compared without a GPU.
//!
//! The temporal flip rate F: fixed world-space receivers, a camera moving frame to frame; F is
//! the share of receivers whose shadow result changes between consecutive frames among those
//! that stay in one cascade. Stabilised cascades keep every texel centre in place, so F = 0.
#![forbid(unsafe_code)]

use glam::{Mat4, Vec2, Vec3};

use super::Bvh;
use crate::scene::{Camera, Scene};
use crate::view::{cascade_views, CascadeSet, CascadeSettings, LightView};

/// A receiver: a world point and its surface's unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Receiver {
    /// World position.
    pub p: Vec3,
    /// Unit normal of its surface.
    pub n: Vec3,
}

/// `count` points spread over the scene's triangles by area (a fixed seed), each with its
/// triangle's normal turned toward the light, keeping those that face `toward_light` (the back
/// faces are dark whatever the map says).
pub fn receivers(bvh: &Bvh, count: usize, toward_light: Vec3, seed: u32) -> Vec<Receiver> {
    let l = toward_light.normalize_or(Vec3::Y);
    let areas: Vec<f32> = (0..bvh.triangles())
        .map(|i| {
            let ([a, b, c], _) = bvh.triangle(i);
            (b - a).cross(c - a).length() * 0.5
        })
        .collect();
    let total: f32 = areas.iter().sum();
    let mut cdf = Vec::with_capacity(areas.len());
    let mut acc = 0.0f64;
    for a in &areas {
        acc += *a as f64;
        cdf.push((acc / total.max(1e-20) as f64) as f32);
    }
    let mut next = crate::scene::procedural::xorshift32(seed);
    let mut out = Vec::with_capacity(count);
    let mut tries = 0;
    while out.len() < count && tries < count * 8 && !cdf.is_empty() {
        tries += 1;
        let u = next();
        let i = cdf.partition_point(|&c| c < u).min(cdf.len() - 1);
        let ([a, b, c], _) = bvh.triangle(i);
        let (mut r1, mut r2) = (next(), next());
        if r1 + r2 > 1.0 {
            (r1, r2) = (1.0 - r1, 1.0 - r2);
        }
        let n = (b - a).cross(c - a).normalize_or_zero();
        let n = if n.dot(l) < 0.0 { -n } else { n };
        // Grazing receivers are left out: their lit/shadowed call is the bias's, not the map's.
        if n.dot(l) < 0.1 {
            continue;
        }
        out.push(Receiver {
            p: a + (b - a) * r1 + (c - a) * r2,
            n,
        });
    }
    out
}

/// The surfaces `camera` sees through a `width` x `height` grid of pixel centres, as receivers
/// (normals turned toward the camera, those facing `toward_light` kept): the points a viewer
/// watches for shimmer, denser near the camera like the pixels themselves.
pub fn receivers_seen(
    scene: &Scene,
    bvh: &Bvh,
    camera: &Camera,
    width: u32,
    height: u32,
    toward_light: Vec3,
) -> Vec<Receiver> {
    let l = toward_light.normalize_or(Vec3::Y);
    let mut out = Vec::new();
    for y in 0..height {
        for x in 0..width {
            let (o, d) = super::camera_ray(camera, width, height, x, y);
            let Some(hit) = bvh.closest_alpha(scene, o, d, f32::MAX) else {
                continue;
            };
            let n = if hit.normal.dot(d) > 0.0 {
                -hit.normal
            } else {
                hit.normal
            };
            if n.dot(l) >= 0.1 {
                out.push(Receiver { p: o + d * hit.t, n });
            }
        }
    }
    out
}

/// One cascade's map as a texel grid in the light's rotated frame, read off its matrix: texel
/// sizes, the map centre in texels and the axes' signs (the lookups find each texel's centre
/// from these, so two frames whose maps share a grid find the same centres, bit for bit).
struct Grid<'a> {
    view: &'a LightView,
    texel: Vec2,
    origin: Vec2,
    sign: Vec2,
}

impl<'a> Grid<'a> {
    fn of(view: &'a LightView, size: u32) -> Self {
        let (vp, r) = (view.view_proj, view.view);
        let row = |m: &Mat4, i: usize| Vec3::new(m.x_axis[i], m.y_axis[i], m.z_axis[i]);
        let (r0, r1) = (row(&vp, 0), row(&vp, 1));
        let s = size as f32;
        let sign = Vec2::new(r0.dot(row(&r, 0)).signum(), r1.dot(row(&r, 1)).signum());
        Self {
            view,
            texel: Vec2::new(2.0 / (s * r0.length()), 2.0 / (s * r1.length())),
            origin: Vec2::new(-vp.w_axis.x * sign.x * s * 0.5, -vp.w_axis.y * sign.y * s * 0.5),
            sign,
        }
    }
}

/// The hard shadow test of receiver `r` in `set` with maps of `size` texels (the lighting pass's
/// nearest tap with the automatic normal offset for a radius of half a texel): the receiver's
/// cascade and whether it is shadowed; None past the last cascade or outside its cascade's map.
fn test(
    bvh: &Bvh,
    scene: &Scene,
    set: &CascadeSet,
    grids: &[Grid<'_>],
    size: u32,
    r: &Receiver,
) -> Option<(usize, bool)> {
    let c = set.cascade_of(r.p)?;
    let g = &grids[c];
    let view = g.view;
    let l = view.light;
    let cos = r.n.dot(l).clamp(-1.0, 1.0);
    let offset = std::f32::consts::SQRT_2 * view.texel * 1.5 * (1.0 - cos * cos).max(0.0).sqrt();
    let q = r.p + r.n * offset;
    // Which texel the lighting pass reads: the frame's matrix applied to the point, in f64 so
    // that the result is that of the matrix, not of one f32 rounding (which moves a point lying
    // within an ulp of a texel edge to the next texel, on any GPU, for a few in 10⁵ points).
    let m = view.view_proj;
    let row = |i: usize| {
        m.x_axis[i] as f64 * q.x as f64
            + m.y_axis[i] as f64 * q.y as f64
            + m.z_axis[i] as f64 * q.z as f64
            + m.w_axis[i] as f64
    };
    let (ndc, z) = (glam::DVec2::new(row(0), row(1)), row(2));
    let half = size as f64 * 0.5;
    let tc = ndc * half + half;
    // A point of the cascade's depth range outside its map (beside the view frustum: the map
    // covers the frustum's slice) is in no cascade: no view shades it.
    if tc.min_element() < 0.0 || tc.max_element() > size as f64 || !(0.0..=1.0).contains(&z) {
        return None;
    }
    let s = size as f32;
    let t = tc.floor().min(glam::DVec2::splat(size as f64 - 1.0)).as_vec2();
    // Its centre in the light's frame (whole texels from the map's centre), on the near plane,
    // and what the rasteriser stores there: the first surface along the light.
    let centre = (g.origin + g.sign * (t + 0.5 - s * 0.5)) * g.texel;
    let rot_t = view.view.transpose();
    let a = rot_t.transform_point3(centre.extend(-view.near));
    let depth = view.far - view.near;
    let stored = bvh.closest_alpha(scene, a, -l, depth).map_or(depth, |h| h.t);
    let receiver = -view.view.transform_point3(q).z - view.near;
    // The lighting pass's automatic bias subtracts eight depth quanta (D32).
    Some((c, receiver - 8.0 / (1u32 << 23) as f32 * depth > stored))
}

/// The shadow result of every receiver in each frame's cascades: per frame, per receiver, the
/// cascade and whether it is shadowed (None past the last cascade, or outside the map of the
/// cascade its depth falls in). Spread over the machine's cores.
pub fn shadow_tests(
    bvh: &Bvh,
    scene: &Scene,
    frames: &[CascadeSet],
    size: u32,
    receivers: &[Receiver],
) -> Vec<Vec<Option<(usize, bool)>>> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 16);
    frames
        .iter()
        .map(|set| {
            let grids: Vec<Grid<'_>> = set.views.iter().map(|v| Grid::of(v, size)).collect();
            let chunk = receivers.len().div_ceil(threads).max(1);
            std::thread::scope(|s| {
                let handles: Vec<_> = receivers
                    .chunks(chunk)
                    .map(|part| {
                        let grids = &grids;
                        s.spawn(move || {
                            part.iter()
                                .map(|r| test(bvh, scene, set, grids, size, r))
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .flat_map(|h| h.join().expect("a shadow-test thread panicked"))
                    .collect()
            })
        })
        .collect()
}

/// The temporal flip rate of a camera path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlipRate {
    /// Receiver pairs (frame to next frame) that stayed in one cascade.
    pub compared: usize,
    /// Of those, the ones whose result changed.
    pub flips: usize,
    /// flips / compared.
    pub rate: f64,
    /// The largest change, between consecutive frames and within one cascade, of the fractional
    /// texel position of a fixed world point (the first receiver): 0 when the map moves by whole
    /// texels.
    pub fraction_drift: f32,
}

/// The flip rate of `receivers` over `frames` (consecutive cascade sets of one light).
pub fn flip_rate(
    bvh: &Bvh,
    scene: &Scene,
    frames: &[CascadeSet],
    size: u32,
    receivers: &[Receiver],
) -> FlipRate {
    let tests = shadow_tests(bvh, scene, frames, size, receivers);
    let (mut compared, mut flips) = (0usize, 0usize);
    for w in tests.windows(2) {
        for (a, b) in w[0].iter().zip(&w[1]) {
            if let (Some((ca, sa)), Some((cb, sb))) = (a, b) {
                if ca == cb {
                    compared += 1;
                    flips += usize::from(sa != sb);
                }
            }
        }
    }
    let mut drift = 0.0f32;
    if let Some(r) = receivers.first() {
        let frac = |set: &CascadeSet| {
            set.cascade_of(r.p).map(|c| {
                let ndc = set.views[c].view_proj.project_point3(r.p);
                (c, ((ndc.truncate() * 0.5 + 0.5) * size as f32).fract())
            })
        };
        for w in frames.windows(2) {
            if let (Some((ca, fa)), Some((cb, fb))) = (frac(&w[0]), frac(&w[1])) {
                if ca == cb {
                    // Distance on the circle of fractions (0.999 and 0.001 are 0.002 apart).
                    let d = (fa - fb).abs();
                    let d = d.min(glam::Vec2::ONE - d);
                    drift = drift.max(d.max_element());
                }
            }
        }
    }
    FlipRate {
        compared,
        flips,
        rate: flips as f64 / compared.max(1) as f64,
        fraction_drift: drift,
    }
}

/// The camera path of the flip-rate measurement: `start` translated sideways (along its right
/// axis) by `step` world units a frame for `translations` frames, then turned about +Y by
/// `yaw_step` radians a frame for `yaws` frames.
pub fn jitter_path(
    start: &Camera,
    step: f32,
    translations: usize,
    yaw_step: f32,
    yaws: usize,
) -> Vec<Camera> {
    let fwd = (start.target - start.eye).normalize_or(-Vec3::Z);
    let right = fwd.cross(start.up).normalize_or(Vec3::X);
    let mut out = Vec::with_capacity(translations + yaws + 1);
    for i in 0..=translations {
        let d = right * (step * i as f32);
        out.push(Camera {
            eye: start.eye + d,
            target: start.target + d,
            ..*start
        });
    }
    let last = *out.last().expect("at least the start");
    for i in 1..=yaws {
        let rot = glam::Quat::from_rotation_y(yaw_step * i as f32);
        out.push(Camera {
            target: last.eye + rot * (last.target - last.eye),
            ..last
        });
    }
    out
}

/// The cascades of a directional light toward `toward_light` for each camera of `path`.
pub fn cascades_along(
    toward_light: Vec3,
    path: &[Camera],
    aspect: f32,
    settings: &CascadeSettings,
    size: u32,
    bounds: (Vec3, Vec3),
) -> Vec<CascadeSet> {
    path.iter()
        .map(|c| cascade_views(toward_light, c, aspect, settings, size, bounds))
        .collect()
}
