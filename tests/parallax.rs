//! The parallax family against the exact intersection of each view ray with the height field
//! (`texmap::reference::parallax`), scored on the texture coordinates of `--view uv` in texels
//! of the height map (lavapipe, validation on).

mod common;

use ash::vk;
use common::{assert_clean, context};
use glam::Vec2;
use texmap::passes::lit::{render_linear, LitOptions};
use texmap::reference::parallax::height_field_uv;
use texmap::reference::Bvh;
use texmap::scene::procedural;
use texmap::scene::{ImageData, Parallax, ParallaxMode, Scene};
use texmap::view::ViewMode;
use texmap::vk::Context;

const SIZE: u32 = 192;
const DEPTH: f32 = 0.05;

fn uv_view(ctx: &Context, scene: &Scene) -> Vec<Option<Vec2>> {
    let opts = LitOptions {
        view: ViewMode::Uv,
        ..Default::default()
    };
    let px = render_linear(
        ctx,
        scene.clone(),
        vk::Extent2D {
            width: SIZE,
            height: SIZE,
        },
        1,
        opts,
    )
    .unwrap();
    px.chunks_exact(4)
        .map(|p| {
            assert!(p.iter().all(|c| c.is_finite()), "non-finite uv view");
            (p[2] > 0.5).then(|| Vec2::new(p[0], p[1]))
        })
        .collect()
}

/// Error statistics in texels over the pixels both keep: (mean, p95, max, pixels compared,
/// kept/discarded disagreements).
#[derive(Debug, Clone, Copy)]
struct Score {
    mean: f32,
    p95: f32,
    max: f32,
    n: usize,
    disagree: usize,
}

fn score(got: &[Option<Vec2>], truth: &[Option<Vec2>], texels: f32) -> Score {
    let mut errs = Vec::new();
    let mut disagree = 0;
    for (g, t) in got.iter().zip(truth) {
        match (g, t) {
            (Some(g), Some(t)) => errs.push((*g - *t).length() * texels),
            (None, None) => {}
            _ => disagree += 1,
        }
    }
    errs.sort_by(f32::total_cmp);
    let n = errs.len();
    Score {
        mean: errs.iter().sum::<f32>() / n.max(1) as f32,
        p95: errs.get(n * 95 / 100).copied().unwrap_or(0.0),
        max: errs.last().copied().unwrap_or(0.0),
        n,
        disagree,
    }
}

fn settings(mode: ParallaxMode, steps: u32, binary: u32) -> Parallax {
    Parallax {
        mode,
        steps,
        binary_steps: binary,
        ..Default::default()
    }
}

#[test]
fn parallax_modes_against_the_exact_intersection() {
    let Some(ctx) = context("parallax_modes_against_the_exact_intersection") else {
        return;
    };
    let height = procedural::relief_test_height(256);
    let texels = 256.0;
    use ParallaxMode::*;
    let configs: Vec<(&str, Parallax)> = vec![
        ("none", settings(None, 0, 0)),
        ("offset", settings(Offset, 0, 0)),
        ("limited", settings(Limited, 0, 0)),
        ("steep-32", settings(Steep, 32, 0)),
        ("pom-8", settings(Occlusion, 8, 0)),
        ("pom-16", settings(Occlusion, 16, 0)),
        ("pom-32", settings(Occlusion, 32, 0)),
        ("pom-64", settings(Occlusion, 64, 0)),
        ("relief-8+8", settings(Relief, 8, 8)),
        ("relief-32+0", settings(Relief, 32, 0)),
        ("relief-32+8", settings(Relief, 32, 8)),
        ("relief-64+8", settings(Relief, 64, 8)),
    ];
    let mut table = std::collections::BTreeMap::new();
    let mut report = String::from(
        "mode          angle  mean    p95     max  (texels; disagreeing kept/discarded pixels)\n",
    );
    for angle in [0.0f32, 30.0, 60.0, 75.0, 85.0] {
        let base = procedural::parallax_plane(height.clone(), DEPTH, Parallax::default(), angle);
        let truth = height_field_uv(&base, &Bvh::new(&base), 0, SIZE, SIZE, true).unwrap();
        for (name, p) in &configs {
            let mut scene = base.clone();
            scene.materials[0].parallax = Parallax { clip: true, ..*p };
            let s = score(&uv_view(&ctx, &scene), &truth, texels);
            report += &format!(
                "{name:<12} {angle:5.0}° {:6.3} {:7.3} {:7.2}  ({} of {})\n",
                s.mean, s.p95, s.max, s.disagree, s.n
            );
            table.insert((name.to_string(), angle as u32), s);
        }
    }
    eprintln!("{report}");
    let p95 = |name: &str, angle: u32| table[&(name.to_string(), angle)].p95;
    assert!(p95("pom-32", 60) <= 0.25, "POM 32 at 60°\n{report}");
    assert!(p95("relief-32+8", 75) <= 0.1, "relief 32+8 at 75°\n{report}");
    // More layers, less error (within noise: 10% or 0.02 texel).
    for angle in [30, 60, 75, 85] {
        let seq = ["pom-8", "pom-16", "pom-32", "pom-64"].map(|n| table[&(n.to_string(), angle)].mean);
        for w in seq.windows(2) {
            assert!(
                w[1] <= w[0] * 1.1 + 0.02,
                "POM error grew with steps at {angle}°: {seq:?}\n{report}"
            );
        }
    }
    // Offset parallax degrades toward grazing incidence, as the first-order shift does.
    let off: Vec<f32> = [0, 30, 60, 75]
        .iter()
        .map(|&a| table[&("offset".to_string(), a)].mean)
        .collect();
    for w in off.windows(2) {
        assert!(
            w[1] >= w[0],
            "offset parallax error should grow toward grazing: {off:?}\n{report}"
        );
    }
    // No displacement fails every bar from 30° on.
    for angle in [30, 60, 75, 85] {
        assert!(p95("none", angle) > 1.0, "none passes at {angle}°\n{report}");
    }
    assert_clean(&ctx);
}

#[test]
fn a_flipped_bitangent_shifts_the_wrong_way() {
    let Some(ctx) = context("a_flipped_bitangent_shifts_the_wrong_way") else {
        return;
    };
    let height = procedural::relief_test_height(256);
    // Viewed along the v axis (the camera in the YZ plane), the shift is along v: the bitangent.
    let mut scene = procedural::parallax_plane(height, DEPTH, settings(ParallaxMode::Relief, 32, 8), 60.0);
    let truth = height_field_uv(&scene, &Bvh::new(&scene), 0, SIZE, SIZE, true).unwrap();
    let good = score(&uv_view(&ctx, &scene), &truth, 256.0);
    for v in &mut scene.meshes[0].vertices {
        v.tangent[3] = -v.tangent[3];
    }
    let flipped = score(&uv_view(&ctx, &scene), &truth, 256.0);
    eprintln!(
        "relief 32+8 at 60°: p95 {:.3} texels; bitangent flipped: p95 {:.2}",
        good.p95, flipped.p95
    );
    assert!(good.p95 <= 0.25);
    assert!(flipped.p95 > 2.0, "a flipped bitangent passes: {flipped:?}");
    assert_clean(&ctx);
}

#[test]
fn relief_with_few_layers_steps_through_thin_walls() {
    let Some(ctx) = context("relief_with_few_layers_steps_through_thin_walls") else {
        return;
    };
    let height = procedural::relief_test_height(256);
    let base = procedural::parallax_plane(height.clone(), 0.08, Parallax::default(), 75.0);
    let truth = height_field_uv(&base, &Bvh::new(&base), 0, SIZE, SIZE, true).unwrap();
    // Pixels whose true hit is on a wall top (h = 1 within a texel of the hit).
    let on_wall: Vec<bool> = truth
        .iter()
        .map(|t| t.is_some_and(|uv| texmap::reference::parallax::bilinear_height(&height, uv) > 0.97))
        .collect();
    let missed = |steps: u32| {
        let mut s = base.clone();
        s.materials[0].parallax = Parallax {
            clip: true,
            ..settings(ParallaxMode::Relief, steps, 8)
        };
        let got = uv_view(&ctx, &s);
        got.iter()
            .zip(&truth)
            .zip(&on_wall)
            .filter(|((g, t), w)| {
                **w && match (g, t) {
                    (Some(g), Some(t)) => (*g - *t).length() * 256.0 > 2.0,
                    _ => true,
                }
            })
            .count()
    };
    let walls = on_wall.iter().filter(|w| **w).count();
    let (few, many) = (missed(8), missed(64));
    eprintln!("wall pixels: {walls}; missed (> 2 texels off) with 8 layers: {few}, with 64: {many}");
    assert!(walls > 200, "too few wall pixels to judge: {walls}");
    assert!(
        few > 4 * many.max(10),
        "8 layers should miss walls that 64 find: {few} vs {many}"
    );
    assert_clean(&ctx);
}

#[test]
fn parallax_stays_finite_at_the_edges_of_its_domain() {
    let Some(ctx) = context("parallax_stays_finite_at_the_edges_of_its_domain") else {
        return;
    };
    let flat = ImageData::rgba8("constant", 8, 8, vec![128; 8 * 8 * 4]);
    let tiny = ImageData::rgba8("1x1", 1, 1, vec![100, 100, 100, 255]);
    let field = procedural::relief_test_height(64);
    for mode in [
        ParallaxMode::Offset,
        ParallaxMode::Limited,
        ParallaxMode::Steep,
        ParallaxMode::Occlusion,
        ParallaxMode::Relief,
    ] {
        for (img, depth, angle) in [
            (field.clone(), DEPTH, 89.9),
            (field.clone(), 0.0, 60.0),
            (flat.clone(), DEPTH, 70.0),
            (tiny.clone(), DEPTH, 70.0),
        ] {
            let scene = procedural::parallax_plane(img, depth, settings(mode, 0, 6), angle);
            // uv_view asserts that every value is finite; the lit view too.
            let _ = uv_view(&ctx, &scene);
            let px = render_linear(
                &ctx,
                scene,
                vk::Extent2D {
                    width: 64,
                    height: 64,
                },
                1,
                LitOptions::default(),
            )
            .unwrap();
            assert!(
                px.iter().all(|c| c.is_finite()),
                "{mode:?} at {angle}°, depth {depth}: NaN"
            );
        }
    }
    assert_clean(&ctx);
}

#[test]
fn parallax_self_shadows_match_the_height_field_shadow() {
    let Some(ctx) = context("parallax_self_shadows_match_the_height_field_shadow") else {
        return;
    };
    use texmap::scene::{Light, ParallaxShadows};
    let height = procedural::relief_test_height(256);
    let light = glam::Vec3::new(-0.7, 0.5, 0.35).normalize();
    let mut scene = procedural::parallax_plane(
        height,
        DEPTH,
        Parallax {
            shadows: ParallaxShadows::Hard,
            ..settings(ParallaxMode::Relief, 64, 8)
        },
        45.0,
    );
    scene.lights = vec![Light::Directional {
        direction: light,
        color: glam::Vec3::ONE,
        casts_shadows: false,
    }];
    let truth = texmap::reference::parallax::height_field_shadow(
        &scene,
        &Bvh::new(&scene),
        0,
        SIZE,
        SIZE,
        light,
        true,
    )
    .unwrap();
    let shadow_view = |scene: &Scene| {
        let opts = LitOptions {
            view: ViewMode::Shadow,
            ..Default::default()
        };
        render_linear(
            &ctx,
            scene.clone(),
            vk::Extent2D {
                width: SIZE,
                height: SIZE,
            },
            1,
            opts,
        )
        .unwrap()
    };
    // Pixels away from shadow edges (the truth equal over the 3x3 neighbourhood).
    let stable = |i: usize| {
        let (x, y) = ((i as u32 % SIZE) as i64, (i as u32 / SIZE) as i64);
        let me = truth[i];
        (-1..=1).all(|dy| {
            (-1..=1).all(|dx| {
                let (nx, ny) = (x + dx, y + dy);
                nx >= 0
                    && ny >= 0
                    && nx < SIZE as i64
                    && ny < SIZE as i64
                    && truth[(ny * SIZE as i64 + nx) as usize] == me
            })
        })
    };
    let mismatch = |px: &[f32]| {
        let (mut bad, mut n) = (0usize, 0usize);
        for (i, t) in truth.iter().enumerate() {
            let Some(lit) = t else { continue };
            if !stable(i) {
                continue;
            }
            n += 1;
            bad += usize::from((px[i * 4] > 0.5) != *lit);
        }
        (bad as f32 / n.max(1) as f32, n)
    };
    let (bad, n) = mismatch(&shadow_view(&scene));
    let shadowed = truth.iter().filter(|t| **t == Some(false)).count();
    let mut off = scene.clone();
    off.materials[0].parallax.shadows = ParallaxShadows::Off;
    let (bad_off, _) = mismatch(&shadow_view(&off));
    let mut soft = scene.clone();
    soft.materials[0].parallax.shadows = ParallaxShadows::Soft;
    let soft_px = shadow_view(&soft);
    eprintln!(
        "parallax self-shadows (relief 64+8, hard): {:.2}% of {n} pixels differ from the exact field shadow \
         ({shadowed} shadowed); without self-shadowing {:.1}%",
        bad * 100.0,
        bad_off * 100.0
    );
    assert!(shadowed > 1000, "too little shadow to judge: {shadowed}");
    assert!(bad < 0.03, "{bad}");
    assert!(
        bad_off > 0.05 && bad < 0.1 * bad_off,
        "the control passes: {bad_off}"
    );
    assert!(soft_px.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)));
    assert_clean(&ctx);
}
