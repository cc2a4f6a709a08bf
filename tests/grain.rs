//! The film grain against its CPU truth, under validation: a constant image comes out scaled
//! per pixel by exactly the factor `passes::grain::factor` computes (the same hash on the CPU);
//! the grain keeps the mean and has the variance strength² / 3 of the colour; strength 0 is the
//! identity; a transposed pattern (x and y swapped) fails the per-pixel check, so it can fail;
//! bad knobs are errors; an unread grain is culled.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use texmap::graph::{GraphImageDesc, GraphState, RenderGraph};
use texmap::passes::grain::{self, Inputs};
use texmap::view::HDR_FORMAT;
use texmap::vk::Context;

const EXTENT: vk::Extent2D = vk::Extent2D {
    width: 96,
    height: 64,
};
const GRAY: f32 = 0.5;

/// The grained constant image (RGBA, f32), or with `read = false` the plan's culled passes.
fn run(ctx: &Context, strength: f32, seed: u32, read: bool) -> (Vec<f32>, Vec<String>) {
    common::constant_through(ctx, EXTENT, GRAY, read, |g, hdr| {
        let inputs = Inputs {
            hdr,
            extent: EXTENT,
            strength,
            seed,
        };
        grain::add(g, ctx, inputs)
    })
}

/// Largest relative error of the red channel against GRAY × `law(x, y)`.
fn max_error(px: &[f32], law: impl Fn(u32, u32) -> f32) -> f32 {
    let mut worst = 0.0f32;
    for y in 0..EXTENT.height {
        for x in 0..EXTENT.width {
            let want = GRAY * law(x, y);
            let got = px[((y * EXTENT.width + x) * 4) as usize];
            worst = worst.max((got - want).abs() / want.max(1e-3));
        }
    }
    worst
}

#[test]
fn grain_matches_its_hash_and_keeps_the_mean() {
    let Some(ctx) = context("grain") else {
        return;
    };
    // Half-float storage: 2^-11 relative, plus rounding in the shader.
    let tolerance = 2e-3;
    for (strength, seed) in [(0.5, 0), (0.2, 12345), (1.0, grain::MAX_SEED)] {
        let (px, _) = run(&ctx, strength, seed, true);
        assert!(px.iter().all(|v| v.is_finite()));
        let err = max_error(&px, |x, y| grain::factor(x, y, seed, strength));
        assert!(
            err <= tolerance,
            "strength {strength}, seed {seed}: relative error {err}"
        );
        // The negative control: the pattern transposed misses by far more than the tolerance.
        let wrong = max_error(&px, |x, y| grain::factor(y, x, seed, strength));
        assert!(wrong > 10.0 * tolerance, "a transposed pattern passes ({wrong})");
        // The mean is kept and the variance is strength² / 3 (uniform on ±strength).
        let r: Vec<f64> = px
            .chunks_exact(4)
            .map(|p| p[0] as f64 / GRAY as f64 - 1.0)
            .collect();
        let n = r.len() as f64;
        let mean = r.iter().sum::<f64>() / n;
        let var = r.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let want_var = (strength as f64).powi(2) / 3.0;
        // Three standard errors of the mean of n uniform samples.
        assert!(
            mean.abs() <= 3.0 * (want_var / n).sqrt(),
            "strength {strength}: mean shift {mean}"
        );
        assert!(
            (var / want_var - 1.0).abs() < 0.1,
            "strength {strength}: variance {var}, want {want_var}"
        );
    }
    // Another seed, another pattern; the same seed, the same one.
    let (a, _) = run(&ctx, 0.5, 1, true);
    let (b, _) = run(&ctx, 0.5, 2, true);
    let (c, _) = run(&ctx, 0.5, 1, true);
    assert_ne!(a, b);
    assert_eq!(a, c);
    // Strength 0 is the identity.
    let (px, _) = run(&ctx, 0.0, 9, true);
    assert!(px.chunks_exact(4).all(|p| p[0] == GRAY));
    // Nothing reads the grain: it is culled.
    let (_, culled) = run(&ctx, 0.5, 0, false);
    assert_eq!(culled, ["grain"]);
    assert_clean(&ctx);
}

#[test]
fn grain_knobs_out_of_range_are_errors() {
    let Some(ctx) = context("grain_knobs") else {
        return;
    };
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let img = g.create_image("img", GraphImageDesc::d2(HDR_FORMAT, 8, 8));
    for (strength, seed, what) in [
        (1.5, 0, "strength"),
        (-0.1, 0, "strength"),
        (0.5, 1 << 24, "seed"),
    ] {
        let e = grain::add(
            &mut g,
            &ctx,
            Inputs {
                hdr: img,
                extent: vk::Extent2D { width: 8, height: 8 },
                strength,
                seed,
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(what), "{e}");
    }
}
