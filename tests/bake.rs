//! The CPU light-map baker against analytic irradiance, its own shadow rays, chart dilation,
//! determinism and the PNG16 file format (CPU only).
//!
//! Seam ratio (the dilation test): at points along each chart edge, |S(½ texel inside) −
//! S(½ texel outside)| of the bilinear lookup S, averaged over the edges, divided by the same
//! difference between 2½ and 3½ texels inside (the chart's own gradient next to its border).
//! Without dilation the outside half of the border pair fetches empty texels and the ratio is
//! large; with it the map continues smoothly across the border.
#![forbid(unsafe_code)]

use std::time::Instant;

use glam::{Mat4, Vec2, Vec3};
use texmap::bake::{self, BakeAreaLight, BakeSettings, LightMap};
use texmap::reference::Bvh;
use texmap::scene::area_light::AreaLight;
use texmap::scene::{procedural, Light, Material, Scene};

const PLANE: f32 = 4.0;
const OFFSET: f32 = 1e-3;

fn point(position: Vec3, intensity: f32) -> Light {
    Light::Point {
        position,
        color: Vec3::splat(intensity),
        range: None,
        casts_shadows: true,
    }
}

fn plane_scene() -> Scene {
    let mut s = Scene::default();
    let m = s.add_mesh(procedural::plane(PLANE, 8));
    let mat = s.add_material(Material::default());
    s.add_object("floor", m, mat, Mat4::IDENTITY);
    s
}

/// World position of uv1 on the plane (u along +X, v along +Z, centred at the origin).
fn plane_point(uv: Vec2) -> Vec3 {
    Vec3::new(-PLANE * 0.5 + uv.x * PLANE, 0.0, -PLANE * 0.5 + uv.y * PLANE)
}

fn centre(x: u32, y: u32, res: u32) -> Vec2 {
    Vec2::new((x as f32 + 0.5) / res as f32, (y as f32 + 0.5) / res as f32)
}

/// E = I cosθ / d² on the +Y plane.
fn analytic(light: Vec3, intensity: f32, p: Vec3) -> f32 {
    let v = light - p;
    intensity * (v.y / v.length()) / v.length_squared()
}

fn settings(resolution: u32) -> BakeSettings {
    BakeSettings {
        resolution,
        offset: OFFSET,
        ..Default::default()
    }
}

#[test]
fn point_light_over_plane_matches_inverse_square_and_converges() {
    let mut scene = plane_scene();
    let (pos, intensity) = (Vec3::new(0.3, 1.5, -0.2), 10.0);
    scene.lights.push(point(pos, intensity));
    let bvh = Bvh::new(&scene);
    let mut errors = Vec::new();
    let mut seconds = 0.0;
    for res in [16u32, 64, 256] {
        let start = Instant::now();
        let map = bake::bake_object(&scene, &bvh, 0, &[0], &[], &settings(res)).unwrap();
        if res == 256 {
            seconds = start.elapsed().as_secs_f64();
        }
        let mut worst = 0.0f32;
        for y in 2..res - 2 {
            for x in 2..res - 2 {
                let e = analytic(pos, intensity, plane_point(centre(x, y, res)));
                for c in map.get(x, y) {
                    worst = worst.max((c - e).abs() / e);
                }
            }
        }
        errors.push((res, worst));
    }
    println!("point light over a plane: max relative error {errors:?}; 256² bake {seconds:.3} s");
    let [(_, e16), (_, e64), (_, e256)] = errors[..] else {
        unreachable!()
    };
    assert!(e256 < 0.01, "256²: max relative error {e256} ≥ 1% ({errors:?})");
    assert!(
        e64 < e16 && e256 < e64,
        "the error must shrink with resolution: {errors:?}"
    );
}

#[test]
fn occluder_shadow_matches_own_shadow_rays() {
    let mut scene = plane_scene();
    let mesh = scene.add_mesh(procedural::cuboid(Vec3::new(1.0, 0.2, 0.8)));
    let first = scene.material_id(0).unwrap();
    scene.add_object(
        "box",
        mesh,
        first,
        Mat4::from_translation(Vec3::new(-0.3, 1.0, 0.2)),
    );
    let (pos, intensity) = (Vec3::new(0.4, 3.0, 0.3), 20.0);
    scene.lights.push(point(pos, intensity));
    let bvh = Bvh::new(&scene);
    let res = 128;
    let map = bake::bake_object(&scene, &bvh, 0, &[0], &[], &settings(res)).unwrap();
    let blocked: Vec<bool> = (0..res * res)
        .map(|i| {
            let p = plane_point(centre(i % res, i / res, res));
            let origin = p + Vec3::Y * OFFSET;
            let v = pos - origin;
            bvh.occluded(origin, v.normalize(), v.length() - OFFSET)
        })
        .collect();
    let at = |x: i64, y: i64| blocked[(y * res as i64 + x) as usize];
    let (mut shadowed, mut lit, mut edge) = (0, 0, 0);
    let (mut worst_dark, mut worst_lit) = (0.0f32, 0.0f32);
    for y in 0..res as i64 {
        for x in 0..res as i64 {
            let b = at(x, y);
            let near_edge = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    (0..res as i64).contains(&nx) && (0..res as i64).contains(&ny) && at(nx, ny) != b
                })
            });
            if near_edge {
                edge += 1;
                continue;
            }
            let e = analytic(pos, intensity, plane_point(centre(x as u32, y as u32, res)));
            let got = map.get(x as u32, y as u32);
            if b {
                shadowed += 1;
                worst_dark = worst_dark.max(got.iter().fold(0.0f32, |m, &c| m.max(c)) / e);
            } else {
                lit += 1;
                worst_lit = worst_lit.max(got.iter().fold(0.0f32, |m, &c| m.max((c - e).abs() / e)));
            }
        }
    }
    println!(
        "occluder: {shadowed} shadowed texels (max E / E_unshadowed {worst_dark}), {lit} lit (max \
         relative error {worst_lit}), {edge} within a texel of the shadow edge"
    );
    assert!(
        shadowed > 300 && lit > 5000,
        "shadowed {shadowed}, lit {lit}: the test must see both"
    );
    assert!(
        worst_dark < 1e-6,
        "a shadowed texel got {worst_dark} of the unshadowed irradiance"
    );
    assert!(worst_lit < 0.01, "a lit texel is off by {worst_lit} (relative)");
}

/// A unit box with one point light facing each face (off the axis, so the six faces differ).
fn box_scene() -> Scene {
    let mut s = Scene::default();
    let m = s.add_mesh(procedural::cuboid(Vec3::ONE));
    let mat = s.add_material(Material::default());
    s.add_object("box", m, mat, Mat4::IDENTITY);
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut p = Vec3::new(0.2 * sign, 0.15, -0.1);
            p[axis] = 2.0 * sign;
            s.lights.push(point(p, 5.0 + axis as f32));
        }
    }
    s
}

/// The six charts of `procedural::cuboid`'s 3 x 2 atlas: (u_lo, u_hi, v_lo, v_hi).
fn box_charts() -> Vec<[f32; 4]> {
    let pad = 0.02;
    (0..6)
        .map(|f| {
            let (c, r) = ((f % 3) as f32, (f / 3) as f32);
            [
                (c + pad) / 3.0,
                (c + 1.0 - pad) / 3.0,
                (r + pad) / 2.0,
                (r + 1.0 - pad) / 2.0,
            ]
        })
        .collect()
}

struct Borders {
    /// Seam ratio (module header).
    seam_ratio: f64,
    /// Largest |S(edge) − linear extrapolation from 1½ and 2½ texels inside| / extrapolation.
    worst_border: f64,
    /// Points compared per quantity.
    points: usize,
}

fn borders(map: &LightMap) -> Borders {
    let res = map.width as f32;
    let texel = 1.0 / res;
    let s = |uv: Vec2| map.sample(uv)[0] as f64;
    let (mut across, mut inside, mut worst, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for [u0, u1, v0, v1] in box_charts() {
        // (edge origin, tangent, inward unit step in uv, tangential range).
        let edges = [
            (Vec2::new(u0, 0.0), Vec2::Y, Vec2::X, v0, v1),
            (Vec2::new(u1, 0.0), Vec2::Y, -Vec2::X, v0, v1),
            (Vec2::new(0.0, v0), Vec2::X, Vec2::Y, u0, u1),
            (Vec2::new(0.0, v1), Vec2::X, -Vec2::Y, u0, u1),
        ];
        for (origin, tangent, inward, lo, hi) in edges {
            let mut k = (lo * res).ceil() as u32 + 3;
            while ((k as f32 + 0.5) * texel) < hi - 3.0 * texel {
                let e = origin + tangent * ((k as f32 + 0.5) * texel);
                let at = |d: f32| s(e + inward * (d * texel));
                across += (at(0.5) - at(-0.5)).abs();
                inside += (at(3.5) - at(2.5)).abs();
                let extrapolated = at(1.5) + 1.5 * (at(1.5) - at(2.5));
                worst = worst.max((at(0.0) - extrapolated).abs() / extrapolated);
                n += 1;
                k += 1;
            }
        }
    }
    Borders {
        seam_ratio: across / inside,
        worst_border: worst,
        points: n,
    }
}

#[test]
fn dilation_fills_the_gutters_and_hides_the_seams() {
    let scene = box_scene();
    let bvh = Bvh::new(&scene);
    let lights: Vec<usize> = (0..scene.lights.len()).collect();
    let res = 512u32;
    let dilated = bake::bake_object(&scene, &bvh, 0, &lights, &[], &settings(res)).unwrap();
    let raw = bake::bake_object(
        &scene,
        &bvh,
        0,
        &lights,
        &[],
        &BakeSettings {
            dilate: 0,
            ..settings(res)
        },
    )
    .unwrap();
    assert_eq!(
        raw.coverage, dilated.coverage,
        "coverage is measured before dilation"
    );

    // Every texel within `dilate` (Chebyshev) texels of a covered one is filled, the rest empty.
    let d = settings(res).dilate as i64;
    let covered = |x: i64, y: i64| dilated.coverage[(y * res as i64 + x) as usize] > 0.0;
    let (mut near, mut far) = (0, 0);
    for y in 0..res as i64 {
        for x in 0..res as i64 {
            let close = (y - d..=y + d).any(|yy| {
                (x - d..=x + d).any(|xx| {
                    (0..res as i64).contains(&xx) && (0..res as i64).contains(&yy) && covered(xx, yy)
                })
            });
            let v = dilated.get(x as u32, y as u32);
            if close {
                near += 1;
                assert!(
                    v.iter().all(|&c| c > 0.0),
                    "texel ({x}, {y}) near a chart is empty: {v:?}"
                );
                if !covered(x, y) {
                    assert_eq!(
                        raw.get(x as u32, y as u32),
                        [0.0; 3],
                        "an uncovered texel bakes 0"
                    );
                }
            } else {
                far += 1;
                assert_eq!(v, [0.0; 3], "texel ({x}, {y}) beyond the dilation is not empty");
            }
        }
    }

    let with = borders(&dilated);
    let without = borders(&raw);
    println!(
        "dilation: {near} texels within {d} of a chart filled, {far} empty; seam ratio {:.3} with, \
         {:.1} without; worst border-vs-extrapolation {:.4} with, {:.3} without ({} edge points)",
        with.seam_ratio, without.seam_ratio, with.worst_border, without.worst_border, with.points
    );
    assert!(far > 0, "the test must see texels beyond the dilation");
    assert!(with.points > 1000, "{} edge points", with.points);
    assert!(
        with.seam_ratio <= 1.5,
        "seam ratio with dilation {}",
        with.seam_ratio
    );
    assert!(
        without.seam_ratio > 2.0,
        "seam ratio without dilation {} (negative control)",
        without.seam_ratio
    );
    assert!(
        with.worst_border < 0.03,
        "a border lookup is {} off the interior extrapolation",
        with.worst_border
    );
    assert!(
        without.worst_border > 0.1,
        "negative control: {}",
        without.worst_border
    );
}

fn busy_scene() -> (Scene, Vec<BakeAreaLight>) {
    let mut scene = plane_scene();
    let mesh = scene.add_mesh(procedural::cuboid(Vec3::new(0.8, 0.5, 0.6)));
    let first = scene.material_id(0).unwrap();
    scene.add_object(
        "box",
        mesh,
        first,
        Mat4::from_translation(Vec3::new(0.2, 0.6, -0.3)),
    );
    scene.lights.push(point(Vec3::new(-0.7, 2.0, 0.4), 8.0));
    scene
        .lights
        .push(Light::sun(Vec3::new(0.3, 1.0, 0.2), Vec3::new(1.0, 0.9, 0.8)));
    let panel = AreaLight::new([
        Vec3::new(-0.5, 2.5, -0.5),
        Vec3::new(0.5, 2.5, -0.5),
        Vec3::new(0.5, 2.5, 0.5),
        Vec3::new(-0.5, 2.5, 0.5),
    ])
    .unwrap();
    (scene, vec![BakeAreaLight::new(panel, Vec3::new(2.0, 2.0, 3.0))])
}

fn bits(map: &LightMap) -> Vec<u32> {
    map.texels
        .iter()
        .flatten()
        .chain(&map.coverage)
        .map(|v| v.to_bits())
        .collect()
}

#[test]
fn bake_is_bit_identical_across_runs_and_thread_counts() {
    let (scene, area) = busy_scene();
    let bvh = Bvh::new(&scene);
    let s = settings(64);
    let run = || bake::bake_object(&scene, &bvh, 0, &[0, 1], &area, &s).unwrap();
    let a = bits(&run());
    assert_eq!(a, bits(&run()), "two bakes differ");
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(|| bits(&run()));
    let two = pool(2).install(|| bits(&run()));
    assert_eq!(one, a, "one thread differs from the default pool");
    assert_eq!(two, a, "two threads differ from the default pool");
    let box_map = bake::bake_object(&scene, &bvh, 1, &[0, 1], &area, &s).unwrap();
    assert!(box_map.max_component() > 0.0);
}

fn temp(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bake-{}-{name}", std::process::id()))
}

#[test]
fn png16_round_trip_within_one_code() {
    let (scene, area) = busy_scene();
    let bvh = Bvh::new(&scene);
    let map = bake::bake_object(&scene, &bvh, 0, &[0, 1], &area, &settings(64)).unwrap();
    let path = temp("roundtrip.png");
    let scale = bake::write_png16(&map, &path).unwrap();
    assert_eq!(scale, map.max_component());
    let mut tmp = path.clone().into_os_string();
    tmp.push(".tmp");
    assert!(
        !std::path::Path::new(&tmp).exists(),
        "the temporary file was left behind"
    );
    let (back, read_scale) = bake::read_png16(&path).unwrap();
    assert_eq!((back.width, back.height, read_scale), (64, 64, scale));
    let worst = map
        .texels
        .iter()
        .flatten()
        .zip(back.texels.iter().flatten())
        .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
    println!(
        "PNG16: scale {scale}, max round-trip error {worst} (bound {})",
        scale / 65535.0
    );
    assert!(
        worst <= scale / 65535.0,
        "round-trip error {worst} > scale / 65535 = {}",
        scale / 65535.0
    );
    let (codes, upload_scale) = bake::to_rgba16(&map);
    assert_eq!((codes.len(), upload_scale), (64 * 64 * 4, scale));

    // A 16-bit PNG without the scale chunk is refused, naming the file; an 8-bit one reads as 0..1.
    let write = |name: &str, depth: png::BitDepth, data: &[u8]| {
        let p = temp(name);
        let file = std::fs::File::create(&p).unwrap();
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), 1, 1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(depth);
        enc.write_header().unwrap().write_image_data(data).unwrap();
        p
    };
    let bare = write("bare16.png", png::BitDepth::Sixteen, &[0, 0, 0, 0, 255, 255]);
    let e = bake::read_png16(&bare).unwrap_err().to_string();
    assert!(
        e.contains("bare16.png") && e.contains("texmap:lightmap-scale"),
        "{e}"
    );
    let eight = write("eight.png", png::BitDepth::Eight, &[0, 51, 255]);
    let (m8, s8) = bake::read_png16(&eight).unwrap();
    assert_eq!((m8.get(0, 0), s8), ([0.0, 0.2, 1.0], 1.0));
    let e = bake::read_png16(&temp("missing.png")).unwrap_err().to_string();
    assert!(e.contains("missing.png"), "{e}");
    for p in [path, bare, eight] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let mut scene = plane_scene();
    scene.lights.push(point(Vec3::Y, 1.0));
    let mut flat = procedural::cuboid(Vec3::ONE);
    flat.name = "flat".into();
    for v in &mut flat.vertices {
        v.uv1 = [0.0; 2];
    }
    let mesh = scene.add_mesh(flat);
    let first = scene.material_id(0).unwrap();
    scene.add_object(
        "no-charts",
        mesh,
        first,
        Mat4::from_translation(Vec3::new(0.0, 2.0, 0.0)),
    );
    let bvh = Bvh::new(&scene);
    let e = bake::bake_object(&scene, &bvh, 1, &[0], &[], &settings(32))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`no-charts`") && e.contains("has no light-map chart (TEXCOORD_1)"),
        "{e}"
    );
    let e = bake::bake_object(&scene, &bvh, 0, &[0], &[], &settings(0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("resolution 0"), "{e}");
    let e = bake::bake_scene(&scene, &[0], &[], &settings(0), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("resolution 0"), "{e}");

    // The per-scene helper skips the chartless object and bakes the floor.
    let maps = bake::bake_scene(&scene, &[0], &[], &settings(32), &|_| {}).unwrap();
    assert_eq!(maps.iter().map(|(o, _)| *o).collect::<Vec<_>>(), vec![0]);
    let single = bake::bake_object(&scene, &bvh, 0, &[0], &[], &settings(32)).unwrap();
    assert_eq!(bits(&maps[0].1), bits(&single));
}
