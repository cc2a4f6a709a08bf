//! The vignette technique against its CPU truth (the cosine-fourth law), under validation: a
//! constant image comes out scaled by mix(1, cos⁴θ, strength) per pixel; strength 0 is the
//! identity; the cos² law (a wrong exponent) is outside the tolerance, so the check can fail;
//! an unread vignette is culled.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use texmap::passes::vignette::{self, Inputs};
use texmap::scene::Camera;
use texmap::vk::Context;

const EXTENT: vk::Extent2D = vk::Extent2D {
    width: 64,
    height: 48,
};
const GRAY: f32 = 0.5;

fn camera() -> Camera {
    Camera {
        eye: glam::Vec3::new(0.0, 0.0, 5.0),
        target: glam::Vec3::ZERO,
        up: glam::Vec3::Y,
        fov_y: 90f32.to_radians(),
        near: 0.1,
        far: 100.0,
    }
}

/// The vignetted constant image (RGBA, f32), or with `read = false` the plan's culled passes.
fn run(ctx: &Context, strength: f32, read: bool) -> (Vec<f32>, Vec<String>) {
    let cam = camera();
    common::constant_through(ctx, EXTENT, GRAY, read, |g, hdr| {
        let inputs = Inputs {
            hdr,
            extent: EXTENT,
            camera: &cam,
            strength,
        };
        vignette::add(g, ctx, inputs)
    })
}

/// Largest relative error of `px` against GRAY × `law(ndc)` over every pixel centre.
fn max_error(px: &[f32], law: impl Fn([f32; 2]) -> f32) -> f32 {
    let mut worst = 0.0f32;
    for y in 0..EXTENT.height {
        for x in 0..EXTENT.width {
            let ndc = [
                (x as f32 + 0.5) / EXTENT.width as f32 * 2.0 - 1.0,
                (y as f32 + 0.5) / EXTENT.height as f32 * 2.0 - 1.0,
            ];
            let want = GRAY * law(ndc);
            let got = px[((y * EXTENT.width + x) * 4) as usize];
            worst = worst.max((got - want).abs() / want);
        }
    }
    worst
}

#[test]
fn vignette_follows_the_cosine_fourth_law() {
    let Some(ctx) = context("vignette") else {
        return;
    };
    let cam = camera();
    let aspect = EXTENT.width as f32 / EXTENT.height as f32;
    // Half-float storage: 2^-11 relative, plus rounding in the shader.
    let tolerance = 2e-3;
    for strength in [1.0, 0.5] {
        let (px, _) = run(&ctx, strength, true);
        assert!(px.iter().all(|v| v.is_finite()));
        let err = max_error(&px, |ndc| vignette::factor(ndc, &cam, aspect, strength));
        assert!(err <= tolerance, "strength {strength}: relative error {err}");
        // The negative control: cos² instead of cos⁴ misses by far more than the tolerance.
        let wrong = max_error(&px, |ndc| {
            let f4 = vignette::factor(ndc, &cam, aspect, 1.0);
            1.0 + (f4.sqrt() - 1.0) * strength
        });
        assert!(
            wrong > 10.0 * tolerance,
            "strength {strength}: cos² passes ({wrong})"
        );
    }
    // Strength 0 is the identity.
    let (px, _) = run(&ctx, 0.0, true);
    assert!(px.chunks_exact(4).all(|p| p[0] == GRAY));
    // Nothing reads the vignette: it is culled.
    let (_, culled) = run(&ctx, 1.0, false);
    assert_eq!(culled, ["vignette"]);
    assert_clean(&ctx);
}
