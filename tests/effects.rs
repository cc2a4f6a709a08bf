//! The accumulation effects against analytic ground truths (lavapipe, validation on):
//! anti-aliasing against exact pixel coverage, depth of field against the thin-lens circle of
//! confusion, soft shadows against the CPU area-light reference and the penumbra formula, motion
//! blur against the analytic time-box profile.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use glam::{Mat4, Vec3, Vec4};

use texmap::effects::renderer::render_accumulated;
use texmap::effects::{AccumSettings, AreaLight, ObjectMotion, Pattern};
use texmap::passes::forward::ViewMode;
use texmap::passes::lit::LitOptions;
use texmap::passes::shadow::ShadowSettings;
use texmap::reference::coverage::HalfPlaneEdge;
use texmap::reference::{area_light_visibility, camera_ray, Bvh};
use texmap::scene::procedural::{cuboid, plane, uv_sphere};
use texmap::scene::{Camera, Light, Material, Mesh, Scene};
use texmap::vk::Context;

fn unlit() -> LitOptions {
    LitOptions {
        shadows: None,
        view: ViewMode::Unlit,
        ..Default::default()
    }
}

/// White unlit objects under `camera`, no lights.
fn white_scene(objects: Vec<(Mesh, Mat4)>, camera: Camera) -> Scene {
    let mut s = Scene {
        camera,
        ..Default::default()
    };
    let m = s.add_material(Material {
        base_color: Vec4::ONE,
        ..Material::color("white", Vec3::ONE, 0.5)
    });
    for (i, (mesh, t)) in objects.into_iter().enumerate() {
        let k = s.add_mesh(mesh);
        s.add_object(&format!("object {i}"), k, m, t);
    }
    s
}

/// A camera at height `h` above (x, z) looking straight down: screen right is +x, screen down +z.
fn top_camera(x: f32, z: f32, h: f32, fov_deg: f32) -> Camera {
    Camera {
        eye: Vec3::new(x, h, z),
        target: Vec3::new(x, 0.0, z),
        up: Vec3::NEG_Z,
        fov_y: fov_deg.to_radians(),
        near: 0.05,
        far: 100.0,
    }
}

fn red(px: &[f32]) -> Vec<f32> {
    px.chunks_exact(4).map(|p| p[0]).collect()
}

fn assert_finite(px: &[f32]) {
    assert!(
        px.iter().all(|v| v.is_finite()),
        "NaN or infinity in the accumulated image"
    );
}

// ---------------------------------------------------------------------------------------------
// Anti-aliasing

/// RMSE against the exact coverage over the pixels within 1.5 px of a half-plane edge at
/// `angle` degrees.
fn edge_rmse(ctx: &Context, pattern: Pattern, n: u32) -> f64 {
    // Random points: the mean squared error over four seeds (one seed's slope is itself noisy).
    let seeds: &[u64] = if pattern == Pattern::Random {
        &[1, 2, 3, 4]
    } else {
        &[1]
    };
    let mse: f64 = seeds
        .iter()
        .map(|&s| edge_rmse_seed(ctx, pattern, n, s).powi(2))
        .sum::<f64>();
    (mse / seeds.len() as f64).sqrt()
}

fn edge_rmse_seed(ctx: &Context, pattern: Pattern, n: u32, seed: u64) -> f64 {
    let edge = HalfPlaneEdge::new(17.0, 64);
    let settings = AccumSettings {
        samples: n,
        pattern,
        seed,
        ..Default::default()
    };
    let ext = vk::Extent2D {
        width: edge.size(),
        height: edge.size(),
    };
    let px = render_accumulated(ctx, edge.scene.clone(), ext, unlit(), settings).unwrap();
    assert_finite(&px);
    let (rmse, count) = edge.rmse(&red(&px)).unwrap();
    assert!(count > 100, "edge band too small: {count}");
    rmse
}

/// Least-squares slope of log(rmse) against log(n).
fn slope(points: &[(u32, f64)]) -> f64 {
    let xs: Vec<f64> = points.iter().map(|p| (p.0 as f64).ln()).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.1.max(1e-9).ln()).collect();
    let (mx, my) = (
        xs.iter().sum::<f64>() / xs.len() as f64,
        ys.iter().sum::<f64>() / ys.len() as f64,
    );
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    num / den
}

#[test]
fn antialiasing_converges_to_pixel_coverage() {
    let Some(ctx) = context("effects_antialiasing") else {
        return;
    };
    let counts = [4u32, 16, 64, 256];
    let mut report = String::new();
    let mut slopes = Vec::new();
    for pattern in [Pattern::Grid, Pattern::Halton, Pattern::Random] {
        let pts: Vec<(u32, f64)> = counts.iter().map(|&n| (n, edge_rmse(&ctx, pattern, n))).collect();
        let s = slope(&pts);
        report.push_str(&format!("{pattern:?}: {pts:.4?} slope {s:.2}\n"));
        slopes.push((pattern, s, pts));
    }
    let jitter: Vec<(u32, f64)> = [4u32, 8, 15, 24, 66]
        .iter()
        .map(|&n| (n, edge_rmse(&ctx, Pattern::Jitter, n)))
        .collect();
    report.push_str(&format!(
        "Jitter tables: {jitter:.4?} slope {:.2}\n",
        slope(&jitter)
    ));
    eprintln!("edge RMSE against exact coverage:\n{report}");
    for (pattern, s, pts) in &slopes {
        match pattern {
            // Independent samples: the error of a mean, 1/√N.
            Pattern::Random => assert!((-0.7..=-0.3).contains(s), "random slope {s}\n{report}"),
            // Stratified and low-discrepancy: an edge crosses √N strata, each off by at most 1/N
            // with independent signs, so N^(-3/4) (1/N would need the strata aligned with it).
            _ => assert!(*s <= -0.65, "{pattern:?} slope {s}\n{report}"),
        }
        assert!(pts[3].1 < pts[0].1, "{pattern:?} must improve with N\n{report}");
    }
    let at256 = |p: Pattern| slopes.iter().find(|s| s.0 == p).unwrap().2[3].1;
    assert!(at256(Pattern::Halton) < 0.5 * at256(Pattern::Random), "{report}");
    assert!(at256(Pattern::Grid) < 0.5 * at256(Pattern::Random), "{report}");
    assert!(
        jitter[4].1 < jitter[0].1 * 0.5,
        "jitter tables must improve: {report}"
    );
    assert_clean(&ctx);
}

// ---------------------------------------------------------------------------------------------
// Depth of field

/// Intensity-weighted second moment E|x − centroid|² (pixels²) of a grayscale image.
fn second_moment(img: &[f32], w: u32) -> f64 {
    let (mut m, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
    for (i, &v) in img.iter().enumerate() {
        let (x, y) = ((i as u32 % w) as f64 + 0.5, (i as u32 / w) as f64 + 0.5);
        m += v as f64;
        sx += v as f64 * x;
        sy += v as f64 * y;
    }
    let (cx, cy) = (sx / m, sy / m);
    img.iter()
        .enumerate()
        .map(|(i, &v)| {
            let (x, y) = ((i as u32 % w) as f64 + 0.5, (i as u32 / w) as f64 + 0.5);
            v as f64 * ((x - cx).powi(2) + (y - cy).powi(2))
        })
        .sum::<f64>()
        / m
}

/// The blur radius of a small white sphere at distance `d` through a lens of radius `aperture`
/// focused at `focus`: sqrt(2 (M2 − M2_pinhole)) (a uniform disk of radius ρ has E r² = ρ²/2, and
/// second moments add under convolution).
fn blur_radius(ctx: &Context, d: f32, aperture: f32, focus: f32) -> f64 {
    const S: u32 = 128;
    let cam = Camera {
        eye: Vec3::ZERO,
        target: Vec3::NEG_Z,
        up: Vec3::Y,
        fov_y: 40f32.to_radians(),
        near: 0.05,
        far: 100.0,
    };
    let scene = white_scene(
        vec![(
            uv_sphere(0.02, 24, 12),
            Mat4::from_translation(Vec3::new(0.0, 0.0, -d)),
        )],
        cam,
    );
    let ext = vk::Extent2D { width: S, height: S };
    let render = |aperture: f32| {
        let settings = AccumSettings {
            samples: 256,
            aperture,
            focus: Some(focus),
            ..Default::default()
        };
        let px = render_accumulated(ctx, scene.clone(), ext, unlit(), settings).unwrap();
        assert_finite(&px);
        second_moment(&red(&px), S)
    };
    let (blurred, pinhole) = (render(aperture), render(0.0));
    (2.0 * (blurred - pinhole).max(0.0)).sqrt()
}

#[test]
fn depth_of_field_matches_the_thin_lens_circle_of_confusion() {
    let Some(ctx) = context("effects_depth_of_field") else {
        return;
    };
    let (aperture, focus) = (0.2f32, 4.0f32);
    // Thin lens: c = A f |d − d_f| / (d (d_f − f)) on the sensor. With the window fixed on the
    // plane of focus the image of a point at distance d moves by lens · P00 · (1/d_f − 1/d) in
    // NDC, so the circle's radius in pixels is R · P00 · |1/d_f − 1/d| · W/2 (the same formula
    // with A = 2R, f ≪ d_f, sensor units scaled to NDC by P00 / f).
    let p00 = 1.0 / (20f32.to_radians().tan());
    let mut report = String::new();
    for d in [2.0f32, 3.0, 6.0, 12.0] {
        let want = (aperture * p00 * (1.0 / focus - 1.0 / d).abs() * 64.0) as f64;
        let got = blur_radius(&ctx, d, aperture, focus);
        report.push_str(&format!("d = {d}: radius {got:.3} px, thin lens {want:.3} px\n"));
        assert!(
            (got - want).abs() <= 0.05 * want,
            "d = {d}: {got} vs {want}\n{report}"
        );
    }
    let in_focus = blur_radius(&ctx, focus, aperture, focus);
    report.push_str(&format!("d = focus: radius {in_focus:.3} px\n"));
    eprintln!("depth of field blur radius:\n{report}");
    assert!(
        in_focus < 0.3,
        "a point on the plane of focus stays sharp: {in_focus}"
    );
    assert_clean(&ctx);
}

// ---------------------------------------------------------------------------------------------
// Soft shadows

/// A floor, a thin plate at height 1 over x < 0 (its edge along z at x = 0), a downward spot
/// that the area light replaces, and a camera looking straight down at the penumbra.
fn penumbra_scene() -> Scene {
    let mut s = Scene {
        camera: top_camera(0.7, 0.0, 6.0, 25.0),
        ..Default::default()
    };
    let grey = s.add_material(Material::color("floor", Vec3::splat(0.8), 0.9));
    let floor = s.add_mesh(plane(20.0, 1));
    s.add_object("floor", floor, grey, Mat4::IDENTITY);
    let plate = s.add_mesh(cuboid(Vec3::new(4.0, 0.05, 8.0)));
    s.add_object(
        "plate",
        plate,
        grey,
        Mat4::from_translation(Vec3::new(-2.0, 1.0, 0.0)),
    );
    s.lights.push(Light::Spot {
        position: Vec3::new(-2.0, 4.0, 0.0),
        direction: Vec3::NEG_Y,
        color: Vec3::splat(20.0),
        range: None,
        inner_cone: 50f32.to_radians(),
        outer_cone: 60f32.to_radians(),
        casts_shadows: true,
    });
    s
}

#[test]
fn soft_shadows_match_the_area_light_reference_and_penumbra_width() {
    let Some(ctx) = context("effects_soft_shadows") else {
        return;
    };
    const S: u32 = 96;
    // A unit square light at height 4 centred over the plate (x = −2): the penumbra of the edge
    // at x = 0 lies on the floor around x = 2 · 1 / 3, w = w_light (d_r − d_b) / d_b = 1 · 1 / 3.
    let light = AreaLight::parse("-2.5,4,-0.5 -1.5,4,-0.5 -1.5,4,0.5 -2.5,4,0.5").unwrap();
    let scene = penumbra_scene();
    let options = LitOptions {
        shadows: Some(ShadowSettings {
            size: 1024,
            ..Default::default()
        }),
        view: ViewMode::Shadow,
        ..Default::default()
    };
    let ext = vk::Extent2D { width: S, height: S };
    let render = |samples: u32| {
        let settings = AccumSettings {
            samples,
            area_light: Some(light),
            antialias: false,
            ..Default::default()
        };
        let px = render_accumulated(&ctx, scene.clone(), ext, options, settings).unwrap();
        assert_finite(&px);
        red(&px)
    };
    let soft = render(256);
    let hard = render(1);
    let bvh = Bvh::new(&scene);
    let reference = area_light_visibility(&scene, &bvh, &light, S, S, 32);
    let mean_err = |img: &[f32]| {
        let (sum, n) = reference
            .iter()
            .zip(img)
            .filter_map(|(r, v)| r.map(|r| (r - v).abs() as f64))
            .fold((0.0, 0usize), |(s, n), e| (s + e, n + 1));
        sum / n as f64
    };
    let (e_soft, e_hard) = (mean_err(&soft), mean_err(&hard));
    // The penumbra along x: visibility averaged over the middle rows, against the floor's x.
    let profile = |img: &dyn Fn(u32, u32) -> f32| -> Vec<(f32, f32)> {
        (0..S)
            .map(|x| {
                let rows = S / 4..3 * S / 4;
                let v = rows.clone().map(|y| img(x, y)).sum::<f32>() / rows.len() as f32;
                let (o, d) = camera_ray(&scene.camera, S, S, x, S / 2);
                let p = o + d * (-o.y / d.y);
                (p.x, v)
            })
            .collect()
    };
    let width = common::ramp_width;
    let gpu = profile(&|x, y| soft[(y * S + x) as usize]);
    let cpu = profile(&|x, y| reference[(y * S + x) as usize].unwrap_or(0.0));
    let (w_gpu, w_cpu, w_formula) = (width(&gpu), width(&cpu), 1.0f32 / 3.0);
    eprintln!(
        "soft shadows: mean |error| vs area-light reference {e_soft:.4} (one point light: \
         {e_hard:.4}); penumbra width GPU {w_gpu:.3}, CPU reference {w_cpu:.3}, formula {w_formula:.3}"
    );
    assert!(e_soft <= 0.02, "soft shadow error {e_soft}");
    assert!(
        e_hard > 3.0 * e_soft,
        "the hard shadow must be measurably worse: {e_hard} vs {e_soft}"
    );
    assert!(
        (w_cpu - w_formula).abs() <= 0.05 * w_formula,
        "reference width {w_cpu}"
    );
    assert!((w_gpu - w_formula).abs() <= 0.1 * w_formula, "GPU width {w_gpu}");
    assert_clean(&ctx);
}

// ---------------------------------------------------------------------------------------------
// Motion blur

#[test]
fn motion_blur_matches_the_box_filtered_profile() {
    let Some(ctx) = context("effects_motion_blur") else {
        return;
    };
    const W: u32 = 96;
    const H: u32 = 48;
    let travel = 1.5f32;
    let cam = Camera {
        fov_y: 30f32.to_radians(),
        ..top_camera(0.75, 0.0, 5.0, 30.0)
    };
    let scene = white_scene(vec![(plane(1.0, 1), Mat4::IDENTITY)], cam);
    let ext = vk::Extent2D { width: W, height: H };
    let render = |pattern: Pattern, samples: u32| {
        let settings = AccumSettings {
            samples,
            pattern,
            antialias: false,
            motion_blur: true,
            motions: vec![ObjectMotion {
                object: 0,
                translation: Vec3::new(travel, 0.0, 0.0),
                rotation: Vec3::ZERO,
            }],
            ..Default::default()
        };
        let px = render_accumulated(&ctx, scene.clone(), ext, unlit(), settings).unwrap();
        assert_finite(&px);
        red(&px)
    };
    // The fraction of the shutter during which the pixel centre lies inside the moving square
    // [−½ + s·τ, ½ + s·τ], for pixel centres whose z is inside the square.
    let analytic = |x: f32, speed: f32| -> f32 {
        let (t0, t1) = ((x - 0.5) / speed, (x + 0.5) / speed);
        (t1.min(1.0) - t0.max(0.0)).max(0.0)
    };
    let compare = |img: &[f32], speed: f32| -> (f64, f64) {
        let (mut sum, mut max, mut n) = (0.0f64, 0.0f64, 0usize);
        for y in 0..H {
            for x in 0..W {
                let (o, d) = camera_ray(&scene.camera, W, H, x, y);
                let p = o + d * (-o.y / d.y);
                if p.z.abs() > 0.45 {
                    continue;
                }
                let e = (img[(y * W + x) as usize] - analytic(p.x, speed)).abs() as f64;
                sum += e * e;
                max = max.max(e);
                n += 1;
            }
        }
        ((sum / n as f64).sqrt(), max)
    };
    let n = 64;
    let strat = render(Pattern::Grid, n);
    let random = render(Pattern::Random, n);
    let (rmse, max) = compare(&strat, travel);
    let (rmse_random, _) = compare(&random, travel);
    let (rmse_wrong, _) = compare(&strat, travel * 0.8);
    eprintln!(
        "motion blur, {n} instants: stratified RMSE {rmse:.4} max {max:.4}; random RMSE \
         {rmse_random:.4}; against a 20% slower profile {rmse_wrong:.4}"
    );
    // N stratified instants count the covered time to within one stratum: |error| ≤ 1/N.
    assert!(max <= 1.0 / n as f64 + 2e-3, "max error {max}");
    assert!(rmse <= 0.5 / n as f64, "RMSE {rmse}");
    assert!(
        rmse_random > 2.0 * rmse,
        "random instants must be noisier: {rmse_random}"
    );
    assert!(
        rmse_wrong > 10.0 * rmse,
        "the wrong speed must not match: {rmse_wrong}"
    );
    assert_clean(&ctx);
}

/// The compute add (storage image) and the blend add accumulate the same image.
#[test]
fn compute_and_blend_adds_agree() {
    let Some(ctx) = context("effects_compute_vs_blend") else {
        return;
    };
    let cam = top_camera(0.0, 0.0, 4.0, 45.0);
    let scene = white_scene(
        vec![(
            uv_sphere(1.0, 32, 16),
            Mat4::from_translation(Vec3::new(0.2, 0.0, 0.1)),
        )],
        cam,
    );
    let ext = vk::Extent2D {
        width: 48,
        height: 32,
    };
    let run = |method| {
        let settings = AccumSettings {
            samples: 8,
            method,
            ..Default::default()
        };
        render_accumulated(&ctx, scene.clone(), ext, unlit(), settings).unwrap()
    };
    use texmap::passes::accumulate::AccumMethod;
    let (blend, compute) = (run(AccumMethod::Blend), run(AccumMethod::Compute));
    let max = blend
        .iter()
        .zip(&compute)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(max <= 1e-5, "blend and compute adds differ by {max}");
    assert!(
        blend.iter().any(|&v| v > 0.0 && v < 1.0),
        "the edge must be anti-aliased"
    );
    assert_clean(&ctx);
}
