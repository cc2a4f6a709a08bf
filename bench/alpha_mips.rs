//! Opacity maps: plain and coverage-preserving alpha mips, the cut-out's kept fraction under
//! minification against its level-0 coverage.

use super::*;

/// Kept fraction of a foliage cut-out (MASK 0.5) drawn `minify` times smaller than its 512²
/// texture, against its level-0 coverage: |kept − level 0| / level 0.
fn alpha_coverage_error(ctx: &Context, mips: texmap::scene::AlphaMips, minify: u32) -> Result<f64> {
    use texmap::scene::{AlphaMode, SamplerInfo, Wrap};
    let leaves = procedural::leaf_texture(512, 24.0);
    let c0 = texmap::scene::mips::coverage(&leaves.rgba8, 0.5, 1.0) as f64;
    let mut b = procedural::SceneBuilder::new();
    let tex = b.texture(
        leaves,
        SamplerInfo {
            wrap: [Wrap::Clamp; 2],
            ..Default::default()
        },
    );
    let m = b.material(Material {
        base_color: Vec4::ONE,
        base_color_texture: Some(tex),
        alpha_mode: AlphaMode::Mask,
        alpha_mips: mips,
        ..Default::default()
    });
    let p = b.mesh(procedural::plane(1.0, 1));
    b.object("card", p, m, Mat4::IDENTITY);
    let mut scene = b.build();
    let fov = 40f32.to_radians();
    scene.camera = Camera {
        eye: Vec3::new(0.0, 0.5 / (fov * 0.5).tan(), 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: fov,
        near: 0.05,
        far: 10.0,
    };
    let size = (512 / minify).max(1);
    let options = LitOptions {
        view: ViewMode::Unlit,
        ..Default::default()
    };
    let px = texmap::passes::lit::render_linear(
        ctx,
        scene,
        vk::Extent2D {
            width: size,
            height: size,
        },
        1,
        options,
    )?;
    let kept = px.chunks_exact(4).filter(|p| p[1] > 0.02).count() as f64 / (size * size) as f64;
    Ok((kept - c0).abs() / c0)
}

pub(super) fn alpha_mips_cases(quick: bool) -> Vec<Case> {
    use texmap::scene::AlphaMips;
    let minify: &[u32] = if quick { &[16] } else { &[1, 2, 4, 8, 16, 32] };
    let mut out = Vec::new();
    for (name, mips) in [("plain", AlphaMips::Plain), ("coverage", AlphaMips::Coverage)] {
        for &k in minify {
            let config = format!("{name}-{k}x");
            out.push(Case {
                technique: "alpha-mips",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let e = alpha_coverage_error(ctx, mips, k)?;
                    let mut scene = procedural::opacity_demo();
                    for m in &mut scene.materials {
                        m.alpha_mips = mips;
                    }
                    let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    Ok(row("alpha-mips", &config, HD, &t, e, "relative coverage error"))
                }),
            });
        }
    }
    out
}
