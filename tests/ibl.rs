//! Image-based lighting against its truths (lavapipe, validation on): the white furnace, the
//! prefiltered specular cube against the brute-force prefiltered texel, the spherical-harmonic
//! irradiance against the brute-force cosine convolution, the DFG table against Monte Carlo, and
//! whole spheres against a Monte Carlo integral of the glTF BRDF under the same environment.
//!
//! Each render is a unit sphere seen by a camera; the CPU casts the same pixel rays
//! ([`camera_ray`]) and takes the interpolated normal the GPU shades with, so every pixel has its
//! own truth. The environment terms' views (`ibl-specular`, `ibl-diffuse`) isolate one term: a
//! metal with F0 = 1 and energy compensation shows the prefiltered radiance itself
//! ((A + B) · 1 / (A + B)), a dielectric with specular 0 shows irradiance / π.

mod common;

use ash::vk;
use common::{assert_clean, context};
use glam::{DVec3, Mat4, Vec3, Vec4};
use texmap::passes::ibl::{convolution_source, mip_roughness, prefiltered_mips, IblSettings};
use texmap::passes::lit::{render_linear_lit_by, LitOptions};
use texmap::passes::reflect::{sky_color, Environment};
use texmap::reference::ibl::{self as truth, CubeEnv, SurfaceBrdf};
use texmap::reference::{camera_ray, Bvh};
use texmap::scene::procedural::{uv_sphere, SceneBuilder};
use texmap::scene::{Camera, Material, Scene};
use texmap::view::ViewMode;
use texmap::vk::{mip_count, Context};

const W: u32 = 96;
const H: u32 = 96;

fn sphere_scene(material: Material) -> Scene {
    let mut b = SceneBuilder::new();
    b.camera(Camera {
        eye: Vec3::new(0.0, 0.4, 3.2),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 10.0,
    });
    let m = b.material(material);
    let s = b.mesh(uv_sphere(1.0, 128, 64));
    b.object("sphere", s, m, Mat4::IDENTITY);
    b.build()
}

fn material(base: f32, metallic: f32, roughness: f32, specular: f32) -> Material {
    Material {
        name: "probe".into(),
        base_color: Vec4::new(base, base, base, 1.0),
        metallic,
        roughness,
        specular_factor: specular,
        ..Default::default()
    }
}

fn ibl(compensation: bool) -> Option<IblSettings> {
    Some(IblSettings {
        energy_compensation: compensation,
        ..Default::default()
    })
}

/// One pixel the sphere covers: its linear radiance (RGB), normal and direction toward the eye.
struct Pixel {
    rgb: DVec3,
    n: DVec3,
    v: DVec3,
}

/// Renders the sphere with `m` under `env` in `view` and returns the pixels it covers with
/// n·v ≥ `min_ndv`; fails on a NaN or infinity anywhere in the image.
fn render(
    ctx: &Context,
    m: Material,
    env: &Environment,
    view: ViewMode,
    ibl: Option<IblSettings>,
    min_ndv: f64,
) -> Vec<Pixel> {
    let scene = sphere_scene(m);
    let options = LitOptions {
        view,
        ibl,
        ..Default::default()
    };
    let img = render_linear_lit_by(
        ctx,
        scene.clone(),
        vk::Extent2D { width: W, height: H },
        2,
        options,
        Some(env.clone()),
    )
    .unwrap();
    assert!(
        img.iter().all(|v| v.is_finite()),
        "a NaN or infinity in the {view:?} image"
    );
    let out: Vec<Pixel> = pixels(&scene, &img, None)
        .into_iter()
        .map(|(_, p)| p)
        .filter(|p| p.n.dot(p.v) >= min_ndv)
        .collect();
    assert!(out.len() > 1000, "{} sphere pixels", out.len());
    out
}

/// The pixels of `img` (a W × H render of `scene`) whose camera ray hits geometry (object
/// `object` only, when given): the hit point, and the pixel's radiance, normal and direction
/// toward the eye.
fn pixels(scene: &Scene, img: &[f32], object: Option<u32>) -> Vec<(DVec3, Pixel)> {
    let bvh = Bvh::new(scene);
    let mut out = Vec::new();
    for y in 0..H {
        for x in 0..W {
            let (o, d) = camera_ray(&scene.camera, W, H, x, y);
            let Some(hit) = bvh
                .closest(o, d, f32::MAX)
                .filter(|h| object.is_none_or(|k| h.object == k))
            else {
                continue;
            };
            let i = ((y * W + x) * 4) as usize;
            out.push((
                (o + d * hit.t).as_dvec3(),
                Pixel {
                    rgb: DVec3::new(img[i] as f64, img[i + 1] as f64, img[i + 2] as f64),
                    n: hit.shading_normal.as_dvec3().normalize(),
                    v: -d.as_dvec3().normalize(),
                },
            ));
        }
    }
    out
}

/// `k` of the pixels, spread evenly over their range of n·v (grazing to facing).
fn spread(px: &[Pixel], k: usize) -> Vec<&Pixel> {
    let mut sorted: Vec<&Pixel> = px.iter().collect();
    sorted.sort_by(|a, b| a.n.dot(a.v).total_cmp(&b.n.dot(b.v)));
    (0..k)
        .map(|i| sorted[i * (sorted.len() - 1) / (k - 1).max(1)])
        .collect()
}

fn luminance(c: DVec3) -> f64 {
    c.dot(DVec3::new(0.2126, 0.7152, 0.0722))
}

/// The largest channel difference from 1 over the pixels (the white furnace's truth).
fn off_one(px: &[Pixel]) -> f64 {
    px.iter()
        .map(|p| (p.rgb - DVec3::ONE).abs().max_element())
        .fold(0.0, f64::max)
}

/// A uniform environment of radiance 1.
fn white(ctx: &Context) -> Environment {
    Environment::from_fn(ctx, "white", 16, |_| Vec3::ONE).unwrap()
}

#[test]
fn white_furnace() {
    let Some(ctx) = context("white_furnace") else {
        return;
    };
    let env = white(&ctx);
    // Every prefiltered texel is 1: the specular view of a metal with F0 = 1 and the
    // compensation shows the prefiltered radiance itself.
    for r in [0.0, 0.3, 0.7, 1.0] {
        let px = render(
            &ctx,
            material(1.0, 1.0, r, 1.0),
            &env,
            ViewMode::IblSpecular,
            ibl(true),
            0.0,
        );
        let worst = off_one(&px);
        assert!(
            worst <= 0.005,
            "roughness {r}: prefiltered furnace off by {worst}"
        );
    }
    // Irradiance is π everywhere: a dielectric with specular 0 shows irradiance / π = 1.
    let px = render(
        &ctx,
        material(1.0, 0.0, 0.5, 0.0),
        &env,
        ViewMode::IblDiffuse,
        ibl(true),
        0.0,
    );
    let worst = off_one(&px);
    assert!(worst <= 0.005, "irradiance furnace off by {worst}");
    // A rough metal with F0 = 1 keeps all the energy with the compensation, and loses what
    // single scattering loses without it: each pixel then matches the Monte Carlo albedo.
    let metal = material(1.0, 1.0, 1.0, 1.0);
    let px = render(&ctx, metal.clone(), &env, ViewMode::Lit, ibl(true), 0.0);
    let worst = off_one(&px);
    assert!(worst <= 0.02, "compensated furnace off by {worst}");
    let px = render(&ctx, metal, &env, ViewMode::Lit, ibl(false), 0.0);
    let mut worst: f64 = 0.0;
    for p in spread(&px, 24) {
        let [a, b, _] = truth::dfg(p.n.dot(p.v), 1.0, 512);
        worst = worst.max((p.rgb.x - (a + b)).abs());
    }
    let mean = px.iter().map(|p| p.rgb.x).sum::<f64>() / px.len() as f64;
    assert!(
        worst <= 0.01,
        "single-scattering furnace against Monte Carlo: off by {worst}"
    );
    assert!(
        mean < 0.9,
        "single scattering at roughness 1 keeps {mean} of the energy"
    );
    eprintln!("furnace: single-scattering GGX at roughness 1 keeps {mean:.3} on average over the sphere");
    assert_clean(&ctx);
}

/// `KHR_materials_clearcoat` under the white furnace: a white diffuse base (specular 0, so the
/// base reflects exactly 1) under a coat of roughness r shows (1 − w) + w · E(n·v, r), w the
/// coat's weight 0.04 + 0.96 (1 − n·v)⁵ and E the directional albedo of the coat's Fresnel-free
/// GGX lobe, by Monte Carlo on the CPU (`reference::ibl::dfg`: A + B). Negative control: the coat's
/// own reflection of the environment is visible (the image is not just the dimmed base).
#[test]
fn clearcoat_in_the_white_furnace() {
    let Some(ctx) = context("clearcoat_in_the_white_furnace") else {
        return;
    };
    let env = white(&ctx);
    for r in [0.2, 0.6, 1.0] {
        let mut m = material(1.0, 0.0, 0.5, 0.0);
        m.clearcoat.factor = 1.0;
        m.clearcoat.roughness = r as f32;
        let px = render(&ctx, m, &env, ViewMode::Lit, ibl(false), 0.0);
        let (mut worst, mut coat_seen) = (0.0f64, 0.0f64);
        for p in spread(&px, 24) {
            let ndv = p.n.dot(p.v).clamp(1e-4, 1.0);
            let w = 0.04 + 0.96 * (1.0 - ndv).powi(5);
            let [a, b, _] = truth::dfg(ndv, r, 512);
            let expected = (1.0 - w) + w * (a + b);
            worst = worst.max((p.rgb - DVec3::splat(expected)).abs().max_element());
            coat_seen = coat_seen.max((p.rgb.x - (1.0 - w)).abs());
        }
        eprintln!("clearcoat furnace, roughness {r}: worst {worst:.4}, coat reflection up to {coat_seen:.3}");
        assert!(worst <= 0.01, "roughness {r}: coated furnace off by {worst}");
        assert!(
            coat_seen > 0.05,
            "roughness {r}: the coat reflects nothing: {coat_seen}"
        );
    }
    assert_clean(&ctx);
}

/// `KHR_materials_sheen` under the white furnace: over a white diffuse base (reflecting 1) the
/// albedo scaling keeps the sum at 1 (the energy the lobe reflects is what the base loses); over
/// a black base (nothing but the sheen) each pixel is colour · E(n·v), E by quadrature on the
/// CPU (`reference::sheen::albedo`).
#[test]
fn sheen_in_the_white_furnace() {
    let Some(ctx) = context("sheen_in_the_white_furnace") else {
        return;
    };
    let env = white(&ctx);
    for r in [0.3, 1.0] {
        let mut m = material(1.0, 0.0, 0.5, 0.0);
        m.sheen.color = Vec3::ONE;
        m.sheen.roughness = r as f32;
        let px = render(&ctx, m.clone(), &env, ViewMode::Lit, ibl(false), 0.0);
        let kept = off_one(&px);
        m.base_color = Vec4::new(0.0, 0.0, 0.0, 1.0);
        m.sheen.color = Vec3::splat(0.8);
        let px = render(&ctx, m, &env, ViewMode::Lit, ibl(false), 0.0);
        // Judged where n.v >= 0.1: nearer grazing the table's 32 columns under-sample E, which
        // climbs steeply there (E(0) is 1.96 at roughness 0.3, E(1/31) 1.36).
        let off = |p: &Pixel| {
            let e = texmap::reference::sheen::albedo(p.n.dot(p.v), r, 256);
            (p.rgb - DVec3::splat(0.8 * e)).abs().max_element()
        };
        let judged: Vec<Pixel> = px
            .iter()
            .filter(|p| p.n.dot(p.v) >= 0.1)
            .map(|p| Pixel {
                rgb: p.rgb,
                n: p.n,
                v: p.v,
            })
            .collect();
        let worst = spread(&judged, 24).into_iter().map(off).fold(0.0, f64::max);
        let grazing = spread(&px, 24).into_iter().map(off).fold(0.0, f64::max);
        let mean = px.iter().map(|p| p.rgb.x).sum::<f64>() / px.len() as f64;
        eprintln!(
            "sheen furnace, roughness {r}: white base off 1 by {kept:.4}; black base off 0.8 E by {worst:.4} \
             at n.v >= 0.1, by {grazing:.4} with the grazing pixels (mean {mean:.3})"
        );
        assert!(
            kept <= 0.01,
            "roughness {r}: the sheened white furnace is off by {kept}"
        );
        assert!(
            worst <= 0.01,
            "roughness {r}: the sheen's albedo is off by {worst}"
        );
        assert!(mean > 0.02, "roughness {r}: the sheen reflects nothing ({mean})");
    }
    assert_clean(&ctx);
}

/// The DFG table's terms against Monte Carlo: under the white furnace a metal's specular view is
/// F0 A + B (compensation off) and a dielectric's diffuse view (1 − F0) − (1 − F0) C.
#[test]
fn dfg_table_matches_monte_carlo() {
    let Some(ctx) = context("dfg_table_matches_monte_carlo") else {
        return;
    };
    let env = white(&ctx);
    let mut worst: f64 = 0.0;
    for r in [0.25f64, 0.5, 1.0] {
        for f0 in [1.0f64, 0.0] {
            let px = render(
                &ctx,
                material(f0 as f32, 1.0, r as f32, 1.0),
                &env,
                ViewMode::IblSpecular,
                ibl(false),
                0.02,
            );
            for p in spread(&px, 24) {
                let [a, b, _] = truth::dfg(p.n.dot(p.v), r, 512);
                let e = (p.rgb.x - (f0 * a + b)).abs();
                if e > 0.005 {
                    eprintln!(
                        "r {r} f0 {f0} n.v {:.4}: got {:.4} want {:.4}",
                        p.n.dot(p.v),
                        p.rgb.x,
                        f0 * a + b
                    );
                }
                worst = worst.max(e);
            }
        }
    }
    let px = render(
        &ctx,
        material(1.0, 0.0, 0.5, 1.0),
        &env,
        ViewMode::IblDiffuse,
        ibl(false),
        0.02,
    );
    for p in spread(&px, 24) {
        let [_, _, c] = truth::dfg(p.n.dot(p.v), 0.5, 512);
        worst = worst.max((p.rgb.x - 0.96 * (1.0 - c)).abs());
    }
    eprintln!("DFG table against Monte Carlo: largest absolute error {worst:.5}");
    assert!(worst <= 0.005, "DFG table off by {worst}");
    assert_clean(&ctx);
}

/// An environment with a small very bright region: the sky plus a disc of 4° radius around
/// `sun` at 10⁴ times the sky's zenith radiance.
fn sun_sky(d: Vec3) -> Vec3 {
    let sun = Vec3::new(0.3, 0.8, 0.5).normalize();
    let base = sky_color(d);
    if d.normalize().dot(sun) > 4f32.to_radians().cos() {
        base + Vec3::splat(0.5e4)
    } else {
        base
    }
}

/// Relative RMSE of `got` against `want` (luminance): √(mean (g − w)²) / mean w.
fn relative_rmse(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let mse = pairs.iter().map(|(g, w)| (g - w).powi(2)).sum::<f64>() / n;
    let mean = pairs.iter().map(|(_, w)| w).sum::<f64>() / n;
    mse.sqrt() / mean
}

/// The prefiltered cube, read through the specular view at each mip's roughness, against the
/// brute-force prefiltered texel along each pixel's reflected direction. On the smooth sky every
/// mip of roughness ≥ 0.25 is within 2% (relative RMSE). Under a 4° sun 10⁴ times the sky, the
/// mips convolved exactly ([`convolution_source`]) are within 5%; the importance-sampled ones
/// hit or miss the sun with a few samples (the known failure of filtered importance sampling on
/// a small bright source): their error is bounded here, and reported.
#[test]
fn prefiltered_specular_matches_brute_force() {
    let Some(ctx) = context("prefiltered_specular_matches_brute_force") else {
        return;
    };
    let face = 64;
    let mips = prefiltered_mips(face);
    for (name, f) in [("sky", sky_color as fn(Vec3) -> Vec3), ("sun", sun_sky)] {
        let env = Environment::from_fn(&ctx, name, face, f).unwrap();
        let cpu = CubeEnv::from_fn(face, |d| f(d.as_vec3()).as_dvec3());
        for mip in 1..mips {
            let r = mip_roughness(mip, mips) as f64;
            if r < 0.25 {
                continue;
            }
            let px = render(
                &ctx,
                material(1.0, 1.0, r as f32, 1.0),
                &env,
                ViewMode::IblSpecular,
                ibl(true),
                0.1,
            );
            let pairs: Vec<(f64, f64)> = px
                .iter()
                .step_by(9)
                .map(|p| {
                    let refl = p.n * (2.0 * p.n.dot(p.v)) - p.v;
                    (luminance(p.rgb), luminance(truth::prefiltered(&cpu, refl, r)))
                })
                .collect();
            let e = relative_rmse(&pairs);
            let exact = convolution_source(mip, mips, face, face, mip_count(face, face)).is_some();
            let how = if exact { "convolved" } else { "importance-sampled" };
            eprintln!("prefiltered {name} at roughness {r:.2} ({how}): relative RMSE {e:.4}");
            let bar = match (name, exact) {
                ("sky", _) => 0.02,
                (_, true) => 0.05,
                (_, false) => 0.3,
            };
            assert!(
                e <= bar,
                "{name} at roughness {r} ({how}): relative RMSE {e} above {bar}"
            );
        }
    }
    assert_clean(&ctx);
}

/// The irradiance cube against the brute-force cosine convolution, on a smooth sky and under a
/// small bright sun; nine spherical-harmonic coefficients of the same environments (CPU) are
/// measured beside it, as the alternative the engine did not take.
#[test]
fn irradiance_matches_brute_force() {
    let Some(ctx) = context("irradiance_matches_brute_force") else {
        return;
    };
    let face = 64;
    for (name, f) in [("sky", sky_color as fn(Vec3) -> Vec3), ("sun", sun_sky)] {
        let env = Environment::from_fn(&ctx, name, face, f).unwrap();
        let cpu = CubeEnv::from_fn(face, |d| f(d.as_vec3()).as_dvec3());
        let sh = truth::sh9_project(&cpu);
        let px = render(
            &ctx,
            material(1.0, 0.0, 0.5, 0.0),
            &env,
            ViewMode::IblDiffuse,
            ibl(true),
            0.0,
        );
        let (mut cube, mut harmonics) = (Vec::new(), Vec::new());
        for p in px.iter().step_by(5) {
            let want = luminance(truth::irradiance(&cpu, p.n));
            cube.push((luminance(p.rgb) * std::f64::consts::PI - want).abs() / want);
            harmonics.push((luminance(truth::sh9_irradiance(&sh, p.n)) - want).abs() / want);
        }
        let stats = |e: &[f64]| {
            (
                e.iter().sum::<f64>() / e.len() as f64,
                e.iter().copied().fold(0.0, f64::max),
            )
        };
        let (mean, max) = stats(&cube);
        let (sh_mean, sh_max) = stats(&harmonics);
        eprintln!(
            "irradiance of {name}: cube mean relative error {mean:.4}, max {max:.4}; nine SH coefficients (CPU) mean {sh_mean:.4}, max {sh_max:.4}"
        );
        if name == "sky" {
            assert!(mean <= 0.01 && max <= 0.09, "{name}: mean {mean}, max {max}");
        } else {
            // Under the sun the irradiance has a kink at the sun's terminator, which the cube's
            // bilinear filtering rounds over one texel (5.6 degrees at 32 x 32 faces): the
            // largest relative error sits there, where the sky alone is dim.
            assert!(mean <= 0.01 && max <= 0.25, "{name}: mean {mean}, max {max}");
            assert!(
                sh_mean > 10.0 * mean,
                "nine coefficients ring under the sun: {sh_mean} vs {mean}"
            );
        }
    }
    assert_clean(&ctx);
}

/// Whole spheres of the metal × roughness grid under the sky against the Monte Carlo integral of
/// the glTF BRDF (mean relative error per sphere, by roughness and by view angle).
#[test]
fn spheres_match_monte_carlo() {
    let Some(ctx) = context("spheres_match_monte_carlo") else {
        return;
    };
    let env = Environment::from_fn(&ctx, "sky", 64, sky_color).unwrap();
    let sky = |d: DVec3| sky_color(d.as_vec3()).as_dvec3();
    for metallic in [0.0f64, 1.0] {
        for r in [0.1f64, 0.5, 1.0] {
            let m = material(0.8, metallic as f32, r as f32, 1.0);
            let px = render(&ctx, m, &env, ViewMode::Lit, ibl(true), 0.0);
            let brdf = SurfaceBrdf::metal_rough(DVec3::splat(0.8), metallic, r);
            // Bins of n·v: grazing (< 0.3), middle, facing (> 0.7).
            let mut bins = [(0.0, 0usize); 3];
            for p in px.iter().step_by(3) {
                let want = truth::shade_environment(&sky, &brdf, p.n, p.v, 24, true);
                let e = (luminance(p.rgb) - luminance(want)).abs() / luminance(want);
                let ndv = p.n.dot(p.v);
                let b = if ndv < 0.3 {
                    0
                } else if ndv < 0.7 {
                    1
                } else {
                    2
                };
                bins[b].0 += e;
                bins[b].1 += 1;
            }
            let mean = |k: usize| bins[k].0 / bins[k].1.max(1) as f64;
            eprintln!(
                "sphere metallic {metallic} roughness {r}: mean relative error {:.4} grazing, {:.4} middle, {:.4} facing",
                mean(0),
                mean(1),
                mean(2)
            );
            assert!(
                mean(2) <= 0.05 && mean(1) <= 0.08,
                "metallic {metallic} roughness {r}"
            );
        }
    }
    assert_clean(&ctx);
}

/// Which mips are convolved exactly at the default size: from a 256² source (a 1024 × 512 HDR
/// file), mip 1 (roughness 0.25) would need 2.4 · 10⁹ texel pairs and is importance-sampled; the
/// rougher mips fit the budget.
#[test]
fn rough_mips_are_convolved_exactly() {
    let (face, source) = (128, 256);
    let mips = prefiltered_mips(face);
    assert_eq!(mips, 5);
    let levels = mip_count(source, source);
    let exact: Vec<bool> = (1..mips)
        .map(|m| convolution_source(m, mips, face, source, levels).is_some())
        .collect();
    assert_eq!(exact, [false, true, true, true]);
    // The source mip a convolved mip reads resolves its lobe: texels at most an eighth of it.
    for m in 2..mips {
        let (_, size) = convolution_source(m, mips, face, source, levels).unwrap();
        let lobe = 2.0 * mip_roughness(m, mips).powi(2).atan();
        assert!(
            std::f32::consts::FRAC_PI_2 / size as f32 <= lobe / 8.0,
            "mip {m}: {size}"
        );
    }
}

/// Radiance beyond half floats (a real sun in an HDR file) is clamped with a warning instead of
/// becoming infinity (and NaN in the filters); a NaN or negative radiance is refused.
#[test]
fn out_of_range_radiance_is_clamped_or_refused() {
    let Some(ctx) = context("out_of_range_radiance_is_clamped_or_refused") else {
        return;
    };
    let sun = Vec3::new(0.3, 0.8, 0.5).normalize();
    let env = Environment::from_fn(&ctx, "blinding", 32, |d| {
        if d.normalize().dot(sun) > 0.995 {
            Vec3::splat(1e7)
        } else {
            sky_color(d)
        }
    })
    .unwrap();
    // `render` fails on any NaN or infinity in the image.
    let px = render(
        &ctx,
        material(0.8, 1.0, 0.5, 1.0),
        &env,
        ViewMode::Lit,
        ibl(true),
        0.0,
    );
    assert!(
        px.iter().any(|p| p.rgb.max_element() > 1.0),
        "the clamped sun still lights"
    );
    for bad in [f32::NAN, -1.0] {
        let e = Environment::from_fn(&ctx, "bad", 8, |_| Vec3::splat(bad));
        let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.contains("finite and non-negative"), "{bad}: {msg}");
    }
    assert_clean(&ctx);
}

/// With energy compensation the punctual lights' specular lobes take the same factor as the
/// environment's, 1 + F0 (1 / E(n·v) − 1): under a black environment and one sun, the
/// compensated image of a rough gold sphere over the uncompensated one is that factor per
/// pixel (green channel, F0 = 0.77), against E from the Monte Carlo DFG terms.
#[test]
fn punctual_lights_take_the_energy_compensation() {
    let Some(ctx) = context("punctual_lights_take_the_energy_compensation") else {
        return;
    };
    let black = Environment::from_fn(&ctx, "black", 8, |_| Vec3::ZERO).unwrap();
    let lit = |compensation: bool| {
        let mut scene = sphere_scene(Material {
            base_color: Vec4::new(1.0, 0.77, 0.34, 1.0),
            ..material(1.0, 1.0, 0.8, 1.0)
        });
        scene.lights = vec![texmap::scene::Light::sun(
            Vec3::new(0.2, 0.5, 1.0),
            Vec3::splat(3.0),
        )];
        let options = LitOptions {
            ibl: ibl(compensation),
            ..Default::default()
        };
        let img = render_linear_lit_by(
            &ctx,
            scene.clone(),
            vk::Extent2D { width: W, height: H },
            2,
            options,
            Some(black.clone()),
        )
        .unwrap();
        (scene, img)
    };
    let (scene, on) = lit(true);
    let (_, off) = lit(false);
    let bvh = Bvh::new(&scene);
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for y in (0..H).step_by(4) {
        for x in (0..W).step_by(4) {
            let (o, d) = camera_ray(&scene.camera, W, H, x, y);
            let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                continue;
            };
            let i = ((y * W + x) * 4 + 1) as usize;
            if off[i] < 0.05 {
                continue;
            }
            let ndv = hit
                .shading_normal
                .as_dvec3()
                .normalize()
                .dot(-d.as_dvec3().normalize());
            let [a, b, _] = truth::dfg(ndv, 0.8, 256);
            let want = 1.0 + 0.77 * (1.0 / (a + b) - 1.0);
            worst = worst.max((on[i] as f64 / off[i] as f64 - want).abs() / want);
            checked += 1;
        }
    }
    assert!(checked > 50, "{checked} lit pixels");
    eprintln!("punctual compensation: largest relative error of the factor {worst:.4} over {checked} pixels");
    assert!(worst <= 0.01, "compensation factor off by {worst}");
    assert_clean(&ctx);
}

/// A closed 10 m room centred at the origin whose walls emit `walls` (order −X, +X, −Y, +Y, −Z,
/// +Z) and reflect nothing, no light, no ambient, a sphere of `m` (radius `r` at `at`) and a
/// camera from `eye` toward the sphere.
fn emissive_room(walls: [Vec3; 6], m: Material, at: Vec3, r: f32, eye: Vec3) -> Scene {
    let mut b = SceneBuilder::new();
    b.ambient(Vec3::ZERO);
    b.camera(Camera {
        eye,
        target: at,
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.05,
        far: 30.0,
    });
    let mats = walls.map(|e| {
        b.material(Material {
            name: "wall".into(),
            base_color: Vec4::new(0.0, 0.0, 0.0, 1.0),
            emissive: e,
            specular_factor: 0.0,
            ..Default::default()
        })
    });
    texmap::scene::procedural::inward_box(&mut b, Vec3::ZERO, Vec3::splat(10.0), mats);
    let mat = b.material(m);
    let s = b.mesh(uv_sphere(r, 128, 64));
    b.object("sphere", s, mat, Mat4::from_translation(at));
    b.build()
}

/// Renders `scene` lit by its environment probe (at the centre of its bounds); returns, per pixel
/// of the sphere (the last object), its radiance, the hit point, normal and direction to the eye.
fn render_probe_lit(
    ctx: &Context,
    scene: &Scene,
    box_projected: bool,
    compensation: bool,
) -> Vec<(DVec3, Pixel)> {
    use texmap::passes::ibl::IblSource;
    use texmap::view::EnvironmentProbe;
    let options = LitOptions {
        ibl: Some(IblSettings {
            energy_compensation: compensation,
            source: IblSource::Probe(EnvironmentProbe {
                at: None,
                box_projected,
            }),
            ..Default::default()
        }),
        ..Default::default()
    };
    let img = render_linear_lit_by(
        ctx,
        scene.clone(),
        vk::Extent2D { width: W, height: H },
        2,
        options,
        None,
    )
    .unwrap();
    assert!(
        img.iter().all(|v| v.is_finite()),
        "a NaN or infinity in the probe-lit image"
    );
    let out = pixels(scene, &img, Some((scene.objects.len() - 1) as u32));
    assert!(out.len() > 1000, "{} sphere pixels", out.len());
    out
}

/// The white furnace through an environment probe: a room of walls emitting 1 captured from its
/// centre and filtered into the environment's light. A rough white metal (F0 = 1) then renders
/// 1 up to what the probe's capture adds: the sphere itself, black in its own capture (an
/// environment probe leaves nothing out), seen from the probe. A sphere of radius 0.3 at 2 m
/// (8.6 degrees) made grazing pixels, whose lobes reach that black disc, 6% dark at roughness
/// 0.5; at 1.9 degrees it stays within the furnace's bar. Without the compensation the same
/// sphere loses what single scattering loses (the test can fail).
#[test]
fn environment_probe_furnace() {
    let Some(ctx) = context("environment_probe_furnace") else {
        return;
    };
    // A small sphere (radius 0.1, 3 m from the probe: 1.9 degrees) blocks little of its own
    // light in the probe's view; the camera 0.4 m from it sees it 60 pixels wide.
    let at = Vec3::new(0.0, 0.0, -3.0);
    for r in [0.5, 1.0] {
        let scene = emissive_room(
            [Vec3::ONE; 6],
            material(1.0, 1.0, r, 1.0),
            at,
            0.1,
            Vec3::new(0.0, 0.05, -2.6),
        );
        let px: Vec<Pixel> = render_probe_lit(&ctx, &scene, false, true)
            .into_iter()
            .map(|(_, p)| p)
            .filter(|p| p.n.dot(p.v) >= 0.1)
            .collect();
        let worst = off_one(&px);
        let mean = px.iter().map(|p| luminance(p.rgb)).sum::<f64>() / px.len() as f64;
        eprintln!("probe furnace, roughness {r}: mean {mean:.4}, worst {worst:.4}");
        assert!(worst <= 0.02, "roughness {r}: probe furnace off by {worst}");
        if r == 1.0 {
            let px = render_probe_lit(&ctx, &scene, false, false);
            let mean = px.iter().map(|(_, p)| luminance(p.rgb)).sum::<f64>() / px.len() as f64;
            eprintln!("probe furnace without compensation: mean {mean:.4}");
            assert!(mean < 0.9, "without compensation the rough metal keeps {mean}");
        }
    }
    assert_clean(&ctx);
}

/// The exit point of the ray p + t d from inside the box [−h, h]³.
fn box_exit(p: DVec3, d: DVec3, h: f64) -> DVec3 {
    let t = (0..3)
        .map(|k| {
            if d[k].abs() < 1e-12 {
                f64::INFINITY
            } else {
                ((h * d[k].signum()) - p[k]) / d[k]
            }
        })
        .fold(f64::INFINITY, f64::min);
    p + d * t.max(0.0)
}

/// Parallax: a nearly mirror sphere (F0 = 1, roughness 0.02: about mip 0 of the prefiltered
/// cube, the capture itself) near the red +X wall of a blue room, 2.5 m from the probe. Each pixel's truth is the
/// wall where its reflected ray leaves the room, seen from the pixel (ray casting on the CPU).
/// The box-projected lookup finds it; the plain lookup, which sees from the probe, gets the
/// pixels whose ray meets the red wall from the sphere but not from the centre wrong. Pixels
/// within 0.3 m of a wall edge (texel blur decides them) and those whose box-projected lookup
/// the probe sees blocked by the sphere itself (an environment probe leaves nothing out) have
/// no clear truth and are left out.
#[test]
fn environment_probe_box_projection_corrects_parallax() {
    let Some(ctx) = context("environment_probe_box_projection") else {
        return;
    };
    let (red, blue) = (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0));
    let at = Vec3::new(2.5, 0.0, 0.0);
    let radius = 0.6;
    let scene = emissive_room(
        [blue, red, blue, blue, blue, blue],
        // Roughness 0 would make it a perfect mirror, drawn by the mirror pass from its own
        // probe at its centre; 0.02 reads mip 0.1 of the prefiltered cube.
        material(1.0, 1.0, 0.02, 1.0),
        at,
        radius,
        Vec3::new(0.0, 0.5, 2.5),
    );
    let h = 5.0;
    let on_red = |q: DVec3| q.x > h - 1e-6;
    let near_edge = |q: DVec3| (0..3).filter(|&k| q[k].abs() > h - 0.3).count() > 1;
    let blocked = |dir: DVec3| {
        // From the probe (the origin) along dir: does it meet the sphere?
        let c = at.as_dvec3();
        let t = c.dot(dir);
        t > 0.0 && (c - dir * t).length() < radius as f64 + 0.05
    };
    let mut wrong = [0usize; 2];
    let mut judged = [0usize; 2];
    for (k, box_projected) in [true, false].into_iter().enumerate() {
        for (p, px) in render_probe_lit(&ctx, &scene, box_projected, true) {
            let r = 2.0 * px.n.dot(px.v) * px.n - px.v;
            let q = box_exit(p, r, h);
            if near_edge(q) || blocked(q.normalize()) {
                continue;
            }
            judged[k] += 1;
            let gpu_red = px.rgb.x > px.rgb.z;
            if gpu_red != on_red(q) {
                wrong[k] += 1;
            }
        }
    }
    let frac = |k: usize| wrong[k] as f64 / judged[k].max(1) as f64;
    eprintln!(
        "parallax: box-projected {} of {} pixels wrong ({:.2}%), plain {} of {} ({:.2}%)",
        wrong[0],
        judged[0],
        100.0 * frac(0),
        wrong[1],
        judged[1],
        100.0 * frac(1)
    );
    assert!(judged[0] > 1000, "{} judged pixels", judged[0]);
    assert!(
        frac(0) <= 0.01,
        "box-projected: {:.2}% of the pixels see the wrong wall",
        100.0 * frac(0)
    );
    assert!(
        frac(1) >= 0.05,
        "the plain lookup should miss the parallax: {:.2}%",
        100.0 * frac(1)
    );
    assert_clean(&ctx);
}

/// The GPU conversion of an equirectangular image to a cube (`passes::equirect`) against the
/// CPU one (`Environment::from_equirect_linear`): the same bilinear lookups at the same texel
/// centres, so the sky drawn from either cube agrees to the half float's precision (the GPU
/// rounds the pixels to half floats before filtering, the CPU after) save where the GPU's
/// trigonometry moves a lookup across a sharp edge, seam and pole included;
/// and the clamp of radiance beyond half floats applies after the intensity.
#[test]
fn equirect_to_cube_on_the_gpu_matches_the_cpu() {
    use texmap::passes::equirect::environment_from_equirect;
    use texmap::passes::reflect::LinearImage;
    let Some(ctx) = context("equirect_to_cube_on_the_gpu") else {
        return;
    };
    let (w, h) = (64u32, 32u32);
    let mut rgb = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let checker = ((x / 4 + y / 4) % 2) as f32;
            rgb.extend([x as f32 / w as f32 * 3.0, y as f32 / h as f32, 0.2 + checker]);
        }
    }
    let image = LinearImage {
        name: "pattern".into(),
        width: w,
        height: h,
        rgb,
    };
    let gpu = environment_from_equirect(&ctx, &image, 32, 2.0).unwrap();
    let cpu = Environment::from_equirect_linear(&ctx, &image, 32, 2.0).unwrap();
    // A wide view toward +Z (the seam, where u wraps) and up (the pole); a small sphere far off
    // to one side is the scene's one object.
    let mut scene = sphere_scene(material(1.0, 0.0, 0.5, 1.0));
    scene.objects[0].transform = Mat4::from_translation(Vec3::new(0.0, -50.0, 0.0));
    scene.camera = Camera {
        eye: Vec3::ZERO,
        target: Vec3::new(0.0, 0.8, 1.0),
        up: Vec3::Y,
        fov_y: 100f32.to_radians(),
        near: 0.1,
        far: 100.0,
    };
    let sky = |env: &Environment| {
        let options = LitOptions {
            ibl: ibl(true),
            ..Default::default()
        };
        render_linear_lit_by(
            &ctx,
            scene.clone(),
            vk::Extent2D { width: W, height: H },
            1,
            options,
            Some(env.clone()),
        )
        .unwrap()
    };
    let (a, b) = (sky(&gpu), sky(&cpu));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(0.05))
        .fold(0.0f32, f32::max);
    let mean = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(0.05))
        .sum::<f32>()
        / a.len() as f32;
    eprintln!("equirect to cube: GPU against CPU, relative difference mean {mean:.5}, worst {worst:.5}");
    // Half floats round at 2^-11 relative; the worst pixels sit on the checker's edges, where
    // the GPU's atan and acos (Vulkan allows them 4096 ulp) move the lookup by a hair across a
    // jump of 1.
    assert!(mean <= 1e-3, "GPU and CPU cubes differ by {mean} on average");
    assert!(worst <= 0.02, "GPU and CPU cubes differ by {worst}");
    assert!(
        a.iter().step_by(4).any(|&r| r > 4.0),
        "the intensity was not applied"
    );
    // Radiance 40000 times 2 is beyond half floats: clamped to 65504, not to 40000 x 2 rounded.
    let bright = LinearImage {
        name: "bright".into(),
        width: 8,
        height: 4,
        rgb: vec![40000.0; 8 * 4 * 3],
    };
    let env = environment_from_equirect(&ctx, &bright, 8, 2.0).unwrap();
    let px = render(
        &ctx,
        material(1.0, 1.0, 0.0, 1.0),
        &env,
        ViewMode::IblSpecular,
        ibl(true),
        0.5,
    );
    for p in &px {
        assert!((p.rgb.x - 65504.0).abs() <= 64.0, "clamped radiance {}", p.rgb.x);
    }
    assert_clean(&ctx);
}
