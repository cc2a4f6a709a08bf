//! Anti-aliasing of the real-time frame against its ground truths: edge coverage against the
//! exact covered area of each pixel (CPU polygon clipping), the resolve's place before the
//! display transform, a constant frame resolving bit for bit, alpha to coverage against an
//! accumulation of alpha testing, and specular anti-aliasing against per-sample shading. Every
//! render runs under validation and synchronization validation.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};
#[path = "common/flip.rs"]
mod flip;
use flip::mean_flip;

use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use texmap::effects::renderer::render_accumulated;
use texmap::effects::AccumSettings;
use texmap::passes::lit::{render_linear, LitOptions};
use texmap::reference::coverage::coverage;
use texmap::scene::procedural::{edge_field, SceneBuilder};
use texmap::scene::{AlphaMode, Camera, Material, Scene};
use texmap::view::{Antialiasing, Resolve, ViewMode};
use texmap::vk::Context;

const EDGES: vk::Extent2D = vk::Extent2D {
    width: 192,
    height: 192,
};

fn unlit(aa: Antialiasing) -> LitOptions {
    LitOptions {
        view: ViewMode::Unlit,
        aa,
        ..Default::default()
    }
}

fn msaa(n: u32) -> Antialiasing {
    Antialiasing {
        msaa: n,
        ..Default::default()
    }
}

/// Mean |rendered − exact| coverage over the edge pixels (exact coverage strictly between 0 and
/// 1) of the red channel of `linear` (RGBA).
fn edge_error(linear: &[f32], exact: &[f32]) -> f64 {
    let (sum, n) = exact
        .iter()
        .zip(linear.chunks_exact(4))
        .filter(|(c, _)| **c > 1e-3 && **c < 1.0 - 1e-3)
        .fold((0.0f64, 0usize), |(s, n), (c, px)| {
            (s + (px[0] as f64 - *c as f64).abs(), n + 1)
        });
    assert!(n > 1000, "only {n} edge pixels");
    sum / n as f64
}

fn edge_scene() -> Scene {
    edge_field(6, 11)
}

#[test]
fn edge_coverage_error_falls_with_the_sample_count_as_theory_says() {
    let Some(ctx) = context("edge_coverage") else {
        return;
    };
    let exact = coverage(&edge_scene(), (EDGES.width, EDGES.height));
    let counts = ctx.info().msaa_sample_counts();
    let mut errors = Vec::new();
    for n in [1u32, 2, 4, 8] {
        if !counts.contains(&n) {
            eprintln!(
                "MSAA {n}x: not supported by {} (it offers {counts:?}); skipped",
                ctx.info().name
            );
            continue;
        }
        let img = render_linear(&ctx, edge_scene(), EDGES, 1, unlit(msaa(n))).unwrap();
        let e = edge_error(&img, &exact);
        eprintln!("MSAA {n}x: mean |coverage error| over edge pixels {e:.4}");
        errors.push((n, e));
    }
    // The accumulation buffer, one pixel's box filter sampled by N jittered sub-frames: on a
    // grid of cell centres, and at the (centred) Halton points the accumulation samples use by
    // default.
    let mut accumulated = Vec::new();
    let mut halton = Vec::new();
    for (pattern, out) in [
        (texmap::effects::Pattern::Grid, &mut accumulated),
        (texmap::effects::Pattern::Halton, &mut halton),
    ] {
        for n in [16u32, 64] {
            let settings = AccumSettings {
                samples: n,
                pattern,
                ..Default::default()
            };
            let img = render_accumulated(&ctx, edge_scene(), EDGES, unlit(msaa(1)), settings).unwrap();
            let e = edge_error(&img, &exact);
            eprintln!("accumulation, {n} sub-frames on {pattern:?} points: mean |coverage error| {e:.4}");
            out.push((n, e));
        }
    }
    assert_clean(&ctx);
    let at = |n: u32| errors.iter().find(|e| e.0 == n).map(|e| e.1);
    // One sample at the pixel centre: the pixel is all or nothing.
    let one = at(1).unwrap();
    assert!(one >= 0.18, "1x: {one}");
    // The standard sample positions (the error of k of n samples at fixed points).
    if let Some(e) = at(4) {
        assert!((e - 0.070).abs() <= 0.010, "4x: {e}");
    }
    if let Some(e) = at(8) {
        assert!((e - 0.044).abs() <= 0.008, "8x: {e}");
    }
    // More samples, less error, whatever the method.
    let all: Vec<f64> = errors.iter().chain(&accumulated).map(|e| e.1).collect();
    assert!(all.windows(2).all(|w| w[1] < w[0]), "{errors:?} {accumulated:?}");
    assert!(
        (accumulated[0].1 - 0.023).abs() <= 0.005,
        "16 sub-frames: {}",
        accumulated[0].1
    );
    assert!(accumulated[1].1 <= 0.010, "64 sub-frames: {}", accumulated[1].1);
    // Halton's points pair less evenly than a grid's at these counts, still converging.
    assert!(halton[1].1 < halton[0].1 && halton[1].1 <= 0.015, "{halton:?}");
}

/// A screen-filling square of base colour `value` (unlit: the frame's every sample equal).
fn flat_scene(value: f32) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(Material {
        name: "flat".into(),
        base_color: Vec4::new(value, value * 0.5, value * 0.25, 1.0),
        double_sided: true,
        ..Default::default()
    });
    let quad = b.mesh(texmap::scene::procedural::plane(10.0, 1));
    b.object(
        "square",
        quad,
        m,
        Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
    );
    b.camera(Camera {
        eye: Vec3::new(0.0, 0.0, 2.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 0.8,
        near: 0.5,
        far: 10.0,
    });
    b.build()
}

#[test]
fn a_constant_frame_resolves_bit_exact_at_every_sample_count() {
    let Some(ctx) = context("constant_resolve") else {
        return;
    };
    let extent = vk::Extent2D {
        width: 64,
        height: 48,
    };
    let one = render_linear(&ctx, flat_scene(0.3137), extent, 1, unlit(msaa(1))).unwrap();
    assert!((one[0] - 0.3137).abs() < 1e-3, "{}", one[0]);
    for n in ctx.info().msaa_sample_counts().into_iter().filter(|&n| n > 1) {
        for resolve in [Resolve::Box, Resolve::Tonemapped] {
            let aa = Antialiasing { resolve, ..msaa(n) };
            let img = render_linear(&ctx, flat_scene(0.3137), extent, 1, unlit(aa)).unwrap();
            let differ = img
                .iter()
                .zip(&one)
                .filter(|(a, b)| a.to_bits() != b.to_bits())
                .count();
            assert_eq!(
                differ, 0,
                "{n}x {resolve:?}: {differ} values differ from the 1x frame"
            );
        }
    }
    assert_clean(&ctx);
}

/// The edge scene in a colour far above white (16): a pixel covered by k of n samples is 16 k / n
/// in linear HDR.
fn bright_edges() -> Scene {
    let mut s = edge_scene();
    for m in &mut s.materials {
        m.base_color = Vec4::new(16.0, 16.0, 16.0, 1.0);
    }
    s
}

#[test]
fn the_resolve_happens_in_linear_hdr_before_the_display_transform() {
    let Some(ctx) = context("resolve_before_tonemap") else {
        return;
    };
    let exact = coverage(&edge_scene(), (EDGES.width, EDGES.height));
    let half: Vec<usize> = (0..exact.len())
        .filter(|&i| exact[i] > 0.3 && exact[i] < 0.7)
        .collect();
    assert!(half.len() > 200, "{} half-covered pixels", half.len());
    // Box: the mean of the samples in linear HDR, then clamped by the display transform: a pixel
    // a quarter covered by a colour of 16 is 4, which displays white. A resolve moved after the
    // display transform would average clamped samples (at most 1) instead: never above 1.
    let options = |resolve| LitOptions {
        view: ViewMode::Unlit,
        aa: Antialiasing { resolve, ..msaa(4) },
        ..Default::default()
    };
    let linear = render_linear(&ctx, bright_edges(), EDGES, 1, options(Resolve::Box)).unwrap();
    let above = half.iter().filter(|&&i| linear[4 * i] > 1.5).count();
    assert!(
        above * 10 >= half.len() * 9,
        "box: {above} of {} half-covered pixels above 1.5 in linear HDR",
        half.len()
    );
    let display =
        texmap::passes::lit::render_rgba8_with(&ctx, bright_edges(), EDGES, 1, options(Resolve::Box))
            .unwrap();
    let white = half.iter().filter(|&&i| display[4 * i] == 255).count();
    assert!(
        white * 10 >= half.len() * 9,
        "box: {white} of {} white",
        half.len()
    );
    // Tonemap-aware: k samples of 16 and n − k of 0 give 16 k / 17 / (k / 17 + n − k), below 1
    // for k < n: the edge keeps a gradient on the display.
    let tm = render_linear(&ctx, bright_edges(), EDGES, 1, options(Resolve::Tonemapped)).unwrap();
    let n = 4.0f32;
    let expected: Vec<f32> = (0..=4)
        .map(|k| {
            let k = k as f32;
            if k == 0.0 {
                0.0
            } else {
                16.0 * k / 17.0 / (k / 17.0 + n - k)
            }
        })
        .collect();
    let matched = half
        .iter()
        .filter(|&&i| {
            expected
                .iter()
                .any(|e| (tm[4 * i] - e).abs() <= 2e-3 * e.max(1.0))
        })
        .count();
    assert_eq!(matched, half.len(), "tonemap-aware values off the k-of-4 formula");
    let graded = half.iter().filter(|&&i| tm[4 * i] < 1.0).count();
    assert!(
        graded * 2 >= half.len(),
        "tonemap-aware: only {graded} of {} below 1",
        half.len()
    );
    assert_clean(&ctx);
}

/// The opacity sample's card field, lit (the foliage of the alpha-test scenes).
fn cards() -> Scene {
    texmap::scene::procedural::opacity_demo()
}

#[test]
fn alpha_to_coverage_approaches_the_accumulated_alpha_test() {
    let Some(ctx) = context("alpha_to_coverage") else {
        return;
    };
    // The sample's field at half its default size: the near leaves a dozen pixels across.
    let extent = vk::Extent2D {
        width: 640,
        height: 360,
    };
    let lit = |aa| LitOptions {
        aa,
        ..Default::default()
    };
    let settings = AccumSettings {
        samples: 64,
        pattern: texmap::effects::Pattern::Grid,
        ..Default::default()
    };
    let reference = render_accumulated(&ctx, cards(), extent, lit(msaa(1)), settings).unwrap();
    let tested = render_linear(&ctx, cards(), extent, 1, lit(msaa(1))).unwrap();
    let four_test = render_linear(
        &ctx,
        cards(),
        extent,
        1,
        lit(Antialiasing {
            alpha_to_coverage: false,
            ..msaa(4)
        }),
    )
    .unwrap();
    let coverage = render_linear(&ctx, cards(), extent, 1, lit(msaa(4))).unwrap();
    let (e1, e4, ea) = (
        mean_flip(&reference, &tested, extent),
        mean_flip(&reference, &four_test, extent),
        mean_flip(&reference, &coverage, extent),
    );
    eprintln!("mean FLIP against 64 accumulated alpha-tested sub-frames: alpha test 1x {e1:.4}, 4x {e4:.4}, alpha to coverage 4x {ea:.4} ({:.2} of 1x)", ea / e1);
    assert_clean(&ctx);
    assert!(ea <= 0.6 * e1, "alpha to coverage {ea} vs alpha test {e1}");
    assert!(ea < e4, "alpha to coverage {ea} vs 4x alpha test {e4}");
}

/// A card of the leaf texture's alpha in white (so that the unlit view is its coverage) seen
/// head-on at `pixels` pixels wide, on black; with the fraction of level 0's texels passing the
/// cutoff in the central `window` of the texture (a fraction of its side).
fn coverage_card(pixels: f32, extent: vk::Extent2D, window: f32) -> (Scene, f32) {
    let mut leaves = texmap::scene::procedural::leaf_texture(512, 24.0);
    let bytes = leaves.rgba8.as_mut_slice();
    for px in bytes.chunks_exact_mut(4) {
        px[..3].copy_from_slice(&[255, 255, 255]);
    }
    let side = 512usize;
    let (lo, hi) = (
        ((0.5 - window / 2.0) * side as f32) as usize,
        ((0.5 + window / 2.0) * side as f32) as usize,
    );
    let (mut kept, mut all) = (0, 0);
    for y in lo..hi {
        for x in lo..hi {
            kept += usize::from(bytes[4 * (y * side + x) + 3] as f32 >= 0.5 * 255.0);
            all += 1;
        }
    }
    let mip0 = kept as f32 / all as f32;
    let mut b = SceneBuilder::new();
    let tex = b.texture(leaves, Default::default());
    let m = b.material(Material {
        name: "card".into(),
        base_color: Vec4::ONE,
        base_color_texture: Some(tex),
        alpha_mode: AlphaMode::Mask,
        alpha_cutoff: 0.5,
        double_sided: true,
        ..Default::default()
    });
    let quad = b.mesh(texmap::scene::procedural::plane(1.0, 1));
    b.object(
        "card",
        quad,
        m,
        Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
    );
    // The card (1 unit) spans `pixels` of the image's height.
    let fov = 0.5f32;
    let dist = 0.5 * extent.height as f32 / pixels / (fov * 0.5).tan();
    b.camera(Camera {
        eye: Vec3::new(0.0, 0.0, dist),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: fov,
        near: dist * 0.5,
        far: dist * 2.0,
    });
    (b.build(), mip0)
}

#[test]
fn alpha_to_coverage_keeps_the_density_of_mip_0_at_distance() {
    let Some(ctx) = context("coverage_at_distance") else {
        return;
    };
    let extent = vk::Extent2D {
        width: 96,
        height: 96,
    };
    // 512 texels over 32 pixels: 16x minification (mip 4); measured over the card's central
    // 24 x 24 pixels, against the same part of level 0.
    let pixels = 32.0;
    let (scene, mip0) = coverage_card(pixels, extent, 0.75);
    let covered = |img: &[f32]| {
        let (c, r) = (extent.width as i32 / 2, 12);
        let mut sum = 0.0;
        let mut n = 0;
        for y in c - r..c + r {
            for x in c - r..c + r {
                sum += img[4 * (y as usize * extent.width as usize + x as usize)];
                n += 1;
            }
        }
        sum / n as f32
    };
    // Averaged over where the texels fall in the pixels: the card moved by 0, ¼, ½ and ¾ of a
    // pixel along both axes (a texel-aligned card alone would sample the level's texels only).
    let mean_over_offsets = |aa: Antialiasing| {
        let mut sum = 0.0;
        for k in 0..4 {
            let mut s = scene.clone();
            let d = k as f32 * 0.25 / pixels;
            s.objects[0].transform = Mat4::from_translation(Vec3::new(d, d, 0.0)) * s.objects[0].transform;
            let img = render_linear(&ctx, s, extent, 1, unlit(aa)).unwrap();
            let c = covered(&img);
            eprintln!("  offset {:.2} px: {c:.3}", k as f32 * 0.25);
            sum += c;
        }
        sum / 4.0
    };
    let a2c = mean_over_offsets(msaa(4));
    let tested = mean_over_offsets(msaa(1));
    eprintln!("covered fraction at 16x minification: mip 0 {mip0:.3}, alpha to coverage 4x {a2c:.3}, alpha test 1x {tested:.3}");
    assert_clean(&ctx);
    assert!(
        (a2c - mip0).abs() <= 0.05 * mip0,
        "alpha to coverage {a2c} vs mip 0 {mip0}"
    );
}

/// A glossy metal plane of fine ripples in its geometry (64 cycles across, a few pixels each at
/// 160 x 96; vertex normals, no normal map) in the sun's mirror direction, seen at a glancing
/// angle: the highlight breaks into sub-pixel sparkles, the regime of geometric specular
/// aliasing.
fn ripples() -> Scene {
    let height = texmap::scene::procedural::sine_height_texture(512, 64.0, 0.5, true);
    let mut b = SceneBuilder::new();
    b.lambertian_light(texmap::scene::Light::sun(
        Vec3::new(0.0, 0.45, -0.9),
        Vec3::splat(3.0),
    ))
    .camera(Camera {
        eye: Vec3::new(0.0, 1.2, 3.0),
        target: Vec3::new(0.0, 0.0, -0.5),
        up: Vec3::Y,
        fov_y: 0.9,
        near: 0.1,
        far: 20.0,
    })
    .ambient(Vec3::splat(0.02));
    let size = 4.0;
    let m = b.material(Material {
        name: "glossy ripples".into(),
        base_color: Vec4::new(0.5, 0.5, 0.5, 1.0),
        roughness: 0.06,
        metallic: 1.0,
        ..Default::default()
    });
    let plane = b.mesh(texmap::scene::procedural::displaced_plane(
        size, &height, 0.005, 511,
    ));
    b.object("plane", plane, m, Mat4::IDENTITY);
    b.build()
}

/// Displayed luminance (clamped to 1, as the display shows it) per pixel of a linear image.
fn display_luminance(img: &[f32]) -> Vec<f32> {
    img.chunks_exact(4)
        .map(|p| {
            let l = (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]).max(0.0);
            l / (1.0 + l)
        })
        .collect()
}

const RIPPLES: vk::Extent2D = vk::Extent2D {
    width: 160,
    height: 96,
};

/// Frames of [`ripples`] with the camera sliding a tenth of a pixel per frame, as displayed
/// luminance: rendered with `aa`, or (None) the ground truth, 64 accumulated sub-frames of one
/// sample each (a box filter of the pixel).
fn ripple_frames(ctx: &Context, aa: Option<Antialiasing>, frames: u32) -> Vec<Vec<f32>> {
    let step = 0.1 * 2.0 * (0.45f32).tan() * 3.5 / RIPPLES.height as f32;
    (0..frames)
        .map(|f| {
            let mut scene = ripples();
            let shift = Vec3::X * (f as f32 * step);
            scene.camera.eye += shift;
            scene.camera.target += shift;
            let img = match aa {
                Some(aa) => render_linear(
                    ctx,
                    scene,
                    RIPPLES,
                    1,
                    LitOptions {
                        aa,
                        ..Default::default()
                    },
                ),
                None => render_accumulated(
                    ctx,
                    scene,
                    RIPPLES,
                    LitOptions::default(),
                    AccumSettings {
                        samples: 64,
                        pattern: texmap::effects::Pattern::Grid,
                        ..Default::default()
                    },
                ),
            }
            .unwrap();
            display_luminance(&img)
        })
        .collect()
}

/// The relative flicker of a sequence: the mean per-pixel frame-to-frame change of the
/// displayed luminance over its mean (a sparkle that comes and goes changes a lot for its mean).
fn relative_flicker(frames: &[Vec<f32>]) -> f32 {
    let n = frames[0].len() as f32;
    let mean = frames.iter().flatten().sum::<f32>() / (frames.len() as f32 * n);
    let change = (1..frames.len())
        .map(|k| {
            frames[k]
                .iter()
                .zip(&frames[k - 1])
                .map(|(a, b)| (a - b).abs())
                .sum::<f32>()
                / n
        })
        .sum::<f32>()
        / (frames.len() - 1) as f32;
    change / mean
}

#[test]
fn specular_anti_aliasing_brings_the_sparkle_flicker_to_the_supersampled_truths() {
    let Some(ctx) = context("specular_aa") else {
        return;
    };
    let frames = 4;
    let truth = relative_flicker(&ripple_frames(&ctx, None, frames));
    let flicker = |aa| relative_flicker(&ripple_frames(&ctx, Some(aa), frames));
    let plain = flicker(msaa(4));
    let filtered = flicker(Antialiasing {
        specular_aa: true,
        ..msaa(4)
    });
    let per_sample = ctx.info().features.sample_rate_shading.then(|| {
        flicker(Antialiasing {
            sample_shading: true,
            ..msaa(4)
        })
    });
    eprintln!(
        "glossy ripples, relative frame-to-frame flicker: 64 accumulated sub-frames {truth:.4}, 4x {plain:.4}, 4x + specular AA {filtered:.4}, 4x per-sample shading {per_sample:.4?}"
    );
    assert_clean(&ctx);
    // Sparkles flicker more than the box-filtered truth; widening the lobe by the normals'
    // variance across the pixel brings the flicker back toward it.
    assert!(
        plain > truth * 1.1,
        "4x {plain} vs truth {truth}: not in the sparkling regime"
    );
    assert!(
        (filtered - truth).abs() < 0.5 * (plain - truth).abs(),
        "specular AA {filtered}, 4x {plain}, truth {truth}"
    );
    // Per-sample shading is the expensive reference: never further from the truth than 4x.
    if let Some(s) = per_sample {
        assert!(
            (s - truth).abs() <= (plain - truth).abs() * 1.001,
            "per-sample {s}"
        );
    }
}
