//! Shadow mapping: map size × filter × bias on the spot-light scene against the ray caster's exact
//! visibility (mean visibility error), and each bias mode across sun elevations.

use super::*;

fn shadow_error(ctx: &Context, scene: &Scene, st: ShadowSettings) -> Result<f64> {
    let (w, h) = (640, 360);
    let options = LitOptions {
        shadows: Some(st),
        view: ViewMode::Shadow,
        ..Default::default()
    };
    let img = render_rgba8_with(
        ctx,
        scene.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        options,
    )?;
    let bvh = Bvh::new(scene);
    let light = scene
        .lights
        .iter()
        .find(|l| l.casts_shadows())
        .ok_or_else(|| Error::Invalid("no shadow caster".into()))?;
    let r = shadow_reference(scene, &bvh, light, w, h);
    let vis: Vec<f32> = img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect();
    Ok(r.mean_error(&vis))
}

pub(super) fn shadow_cases(quick: bool) -> Vec<Case> {
    let sizes: &[u32] = if quick {
        &[512, 2048]
    } else {
        &[512, 1024, 2048, 4096]
    };
    let filters: Vec<(&str, Filter)> = if quick {
        vec![("hw", Filter::Hardware2x2), ("pcf3", Filter::Pcf(3))]
    } else {
        vec![
            ("nearest", Filter::Nearest),
            ("hw", Filter::Hardware2x2),
            ("pcf3", Filter::Pcf(3)),
            ("pcf5", Filter::Pcf(5)),
            (
                "poisson16",
                Filter::Poisson {
                    taps: 16,
                    radius: 2.5,
                },
            ),
            ("pcss", Filter::Pcss { light_size: 0.02 }),
        ]
    };
    let biases: Vec<(&str, BiasMode)> = if quick {
        vec![("auto", BiasMode::Auto)]
    } else {
        vec![
            ("auto", BiasMode::Auto),
            ("normal1", BiasMode::NormalOffset { texels: 1.0 }),
            (
                "hw",
                BiasMode::Hardware {
                    constant: 2.0,
                    slope: 2.0,
                    clamp: 0.0,
                },
            ),
        ]
    };
    let mut out = Vec::new();
    for &size in sizes {
        for &(fname, filter) in &filters {
            for &(bname, bias) in &biases {
                let st = ShadowSettings {
                    size,
                    filter,
                    bias,
                    // The technique's cost is charted: its pass runs every frame.
                    update: texmap::passes::shadow::ShadowUpdate::EveryFrame,
                    ..Default::default()
                };
                out.push(Case {
                    technique: "shadows",
                    config: format!("{size}-{fname}-{bname}"),
                    run: Box::new(move |ctx, sz| {
                        let scene = procedural::shadow_demo(ShadowLight::Directional);
                        let options = LitOptions {
                            shadows: Some(st),
                            ..Default::default()
                        };
                        let mut w = Lit(LitRenderer::with_options(ctx, scene.clone(), 2, options)?);
                        let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                        let e = shadow_error(ctx, &scene, st)?;
                        Ok(row(
                            "shadows",
                            &format!("{size}-{fname}-{bname}"),
                            HD,
                            &t,
                            e,
                            "mean visibility error",
                        ))
                    }),
                });
            }
        }
    }
    out
}

pub(super) fn bias_stability_cases(quick: bool) -> Vec<Case> {
    let elevations: &[f32] = if quick {
        &[60.0, 15.0]
    } else {
        &[90.0, 60.0, 45.0, 30.0, 15.0, 10.0, 5.0]
    };
    let biases = [
        ("none", BiasMode::None),
        (
            "hw",
            BiasMode::Hardware {
                constant: 2.0,
                slope: 2.0,
                clamp: 0.0,
            },
        ),
        ("normal1", BiasMode::NormalOffset { texels: 1.0 }),
        ("auto", BiasMode::Auto),
    ];
    let mut out = Vec::new();
    for &e in elevations {
        for (bname, bias) in biases {
            out.push(Case {
                technique: "bias-stability",
                config: format!("{bname}-{e}"),
                run: Box::new(move |ctx, _| {
                    // The shadow scene (boxes, a sphere, the ground) under a sun at elevation `e`.
                    let mut scene = procedural::shadow_demo(ShadowLight::Directional);
                    let er = e.to_radians();
                    scene.lights = vec![Light::sun(
                        Vec3::new(-er.cos() * 0.6, er.sin(), er.cos() * 0.8),
                        Vec3::ONE,
                    )];
                    // A 5x5 PCF kernel: a fixed bias must cover the kernel's reach at every slope.
                    let st = ShadowSettings {
                        size: 2048,
                        bias,
                        filter: Filter::Pcf(5),
                        ..Default::default()
                    };
                    let (w, h) = (320, 180);
                    let options = LitOptions {
                        shadows: Some(st),
                        view: ViewMode::Shadow,
                        ..Default::default()
                    };
                    let img = render_rgba8_with(
                        ctx,
                        scene.clone(),
                        vk::Extent2D { width: w, height: h },
                        1,
                        options,
                    )?;
                    // False shadowing: the mean darkening (1 − visibility) of pixels lit in truth,
                    // outside a 2-pixel edge band (partial acne under the kernel counts partly).
                    let bvh = Bvh::new(&scene);
                    let r = shadow_reference(&scene, &bvh, &scene.lights[0], w, h);
                    let band = r.edge_band(2);
                    let (mut dark, mut n) = (0.0f64, 0usize);
                    for i in 0..(w * h) as usize {
                        if r.background[i] || !r.light_facing[i] || band[i] || r.visibility[i] < 0.5 {
                            continue;
                        }
                        n += 1;
                        dark += 1.0 - img[i * 4] as f64 / 255.0;
                    }
                    let false_rate = dark / n.max(1) as f64;
                    let t = Timing {
                        gpu: (f64::NAN, f64::NAN),
                        wall: (f64::NAN, f64::NAN),
                        cpu_ms: f64::NAN,
                        passes: Vec::new(),
                    };
                    Ok(row(
                        "bias-stability",
                        &format!("{bname}-{e}"),
                        vk::Extent2D { width: w, height: h },
                        &t,
                        false_rate,
                        "mean false shadowing",
                    ))
                }),
            });
        }
    }
    out
}
