//! GPU skinning: copies of the skinned tube against the CPU-skinned static scene.

use super::*;

/// GPU skinning: `copies` of the engine's skinned tube (625 vertices each, five joints) on the
/// shadowed floor of `procedural::skinned_demo`, posed once; the skinning pass runs every frame
/// (its GPU time is the row's `skinning` pass). Error: the fraction of pixels of the normal view
/// (96 × 96) that differ by more than 1e-3 from the CPU-skinned static scene's
/// (`reference::skinning::baked`).
pub(super) fn skinning_cases(quick: bool) -> Vec<Case> {
    let copies: Vec<usize> = if quick { vec![1] } else { vec![1, 4, 16, 64] };
    copies
        .into_iter()
        .map(|n| {
            let config = format!("tubes{n}-vertices{}", n * 625);
            Case {
                technique: "skinning",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let (mut scene, clips) =
                        procedural::skinned_demo(procedural::skinned_tube(0.25, 3.0, 5), n);
                    let playing: Vec<texmap::scene::animation::Playing> = clips
                        .iter()
                        .enumerate()
                        .map(|(k, r)| texmap::scene::animation::Playing {
                            clip: r.start,
                            time: 0.3 + k as f32 * 0.1,
                            weight: 1.0,
                            looping: true,
                        })
                        .collect();
                    scene.animate(&playing);
                    let small = vk::Extent2D {
                        width: 96,
                        height: 96,
                    };
                    let normal = LitOptions {
                        view: ViewMode::Normal,
                        ..Default::default()
                    };
                    let gpu = texmap::passes::lit::render_linear(ctx, scene.clone(), small, 2, normal)?;
                    let cpu = texmap::passes::lit::render_linear(
                        ctx,
                        texmap::reference::skinning::baked(&scene),
                        small,
                        2,
                        normal,
                    )?;
                    let px = gpu.len() / 4;
                    let differ = (0..px)
                        .filter(|&i| (0..3).any(|c| (gpu[i * 4 + c] - cpu[i * 4 + c]).abs() > 1e-3))
                        .count();
                    let options = LitOptions {
                        shadows: Some(ShadowSettings::default()),
                        ..Default::default()
                    };
                    let mut w = Lit(LitRenderer::with_options(ctx, scene, 2, options)?);
                    let t = time(ctx, &mut w, HD, sz.warmup.min(3), sz.frames.min(8))?;
                    Ok(row(
                        "skinning",
                        &config,
                        HD,
                        &t,
                        differ as f64 / px as f64,
                        "fraction of normal-view pixels off the CPU-skinned render by > 1e-3",
                    ))
                }),
            }
        })
        .collect()
}
