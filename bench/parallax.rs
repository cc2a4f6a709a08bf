//! Parallax, parallax-occlusion and relief mapping against the exact height-field coordinates of
//! the parallax plane.

use super::*;

/// Per pixel, the exact height-field coordinates (None: no hit).
type UvTruth = std::sync::Arc<Vec<Option<glam::Vec2>>>;

/// The exact height-field coordinates of the parallax plane seen from `angle` at 192², cached
/// per angle (the CPU march is the slow part of a row).
fn parallax_truth(angle: u32) -> Result<UvTruth> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<u32, UvTruth>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(t) = cache
        .lock()
        .map_err(|_| Error::Invalid("truth cache".into()))?
        .get(&angle)
    {
        return Ok(t.clone());
    }
    let scene = procedural::parallax_plane(
        procedural::relief_test_height(256),
        0.05,
        Default::default(),
        angle as f32,
    );
    let truth = Arc::new(texmap::reference::parallax::height_field_uv(
        &scene,
        &Bvh::new(&scene),
        0,
        192,
        192,
        true,
    )?);
    cache
        .lock()
        .map_err(|_| Error::Invalid("truth cache".into()))?
        .insert(angle, truth.clone());
    Ok(truth)
}

pub(super) fn parallax_cases(quick: bool) -> Vec<Case> {
    use texmap::scene::{Parallax, ParallaxMode};
    let p = |mode, steps, binary_steps| Parallax {
        mode,
        steps,
        binary_steps,
        clip: true,
        ..Default::default()
    };
    let mut configs: Vec<(String, Parallax)> = vec![
        ("none".into(), p(ParallaxMode::None, 0, 0)),
        ("offset".into(), p(ParallaxMode::Offset, 0, 0)),
        ("limited".into(), p(ParallaxMode::Limited, 0, 0)),
    ];
    for n in [8, 16, 32, 64] {
        configs.push((format!("steep-{n}"), p(ParallaxMode::Steep, n, 0)));
        configs.push((format!("pom-{n}"), p(ParallaxMode::Occlusion, n, 0)));
        configs.push((format!("relief-{n}+6"), p(ParallaxMode::Relief, n, 6)));
    }
    configs.push(("pom-auto8-32".into(), p(ParallaxMode::Occlusion, 0, 0)));
    let angles: &[u32] = if quick { &[60] } else { &[30, 60, 75] };
    if quick {
        configs.retain(|(n, _)| ["offset", "pom-32", "relief-32+6"].contains(&n.as_str()));
    }
    let mut out = Vec::new();
    for &angle in angles {
        for (name, par) in &configs {
            let config = format!("{name}-{angle}deg");
            let par = *par;
            out.push(Case {
                technique: "parallax",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let scene = procedural::parallax_plane(
                        procedural::relief_test_height(256),
                        0.05,
                        par,
                        angle as f32,
                    );
                    let truth = parallax_truth(angle)?;
                    let options = LitOptions {
                        view: ViewMode::Uv,
                        ..Default::default()
                    };
                    let px = texmap::passes::lit::render_linear(
                        ctx,
                        scene.clone(),
                        vk::Extent2D {
                            width: 192,
                            height: 192,
                        },
                        1,
                        options,
                    )?;
                    let mut errs: Vec<f32> = px
                        .chunks_exact(4)
                        .zip(truth.iter())
                        .filter_map(|(q, t)| match (q[2] > 0.5, t) {
                            (true, Some(t)) => Some((glam::Vec2::new(q[0], q[1]) - *t).length() * 256.0),
                            _ => None,
                        })
                        .collect();
                    errs.sort_by(f32::total_cmp);
                    let p95 = errs.get(errs.len() * 95 / 100).copied().unwrap_or(f32::NAN) as f64;
                    let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    Ok(row(
                        "parallax",
                        &config,
                        HD,
                        &t,
                        p95,
                        "p95 uv error (texels of 256^2)",
                    ))
                }),
            });
        }
    }
    out
}
