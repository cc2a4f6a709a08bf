//! Light maps: bake resolution and samples against the analytic irradiance of a point light, and
//! the bake's time.

use super::*;

/// A point light over the light-map scene's 6 x 6 floor: the largest relative error of the map
/// as the renderer reads it (bilinear between texel centres) against E = I cosθ / d², over a
/// grid three times finer than the texels that avoids their centres, two texels inside the edge;
/// and the bake's wall time in ms.
fn lightmap_error(res: u32, samples: u32) -> Result<(f64, f64)> {
    let mut scene = procedural::lightmap_demo();
    scene.objects.truncate(1);
    scene.lights.truncate(1);
    let settings = texmap::bake::BakeSettings {
        resolution: res,
        samples,
        ..Default::default()
    };
    let bvh = Bvh::new(&scene);
    let start = Instant::now();
    let map = texmap::bake::bake_object(&scene, &bvh, 0, &[0], &[], &settings)?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let Light::Point { position, color, .. } = scene.lights[0] else {
        return Err(Error::Invalid(
            "the light-map scene's light is a point light".into(),
        ));
    };
    let mut worst = 0.0f64;
    let n = res * 3;
    for j in 6..n - 6 {
        for i in 6..n - 6 {
            // UV1 = UV0 over the 6 x 6 plane: u along +X, v along +Z.
            let (u, v) = ((i as f32 + 0.37) / n as f32, (j as f32 + 0.61) / n as f32);
            let p = Vec3::new(-3.0 + 6.0 * u, 0.0, -3.0 + 6.0 * v);
            let d = position - p;
            let e = color.x * d.normalize().y / d.length_squared();
            let got = map.sample(glam::Vec2::new(u, v))[0];
            worst = worst.max(((got - e) / e).abs() as f64);
        }
    }
    Ok((worst, ms))
}

pub(super) fn lightmap_cases(quick: bool) -> Vec<Case> {
    let grid: &[(u32, u32)] = if quick {
        &[(64, 1), (256, 4)]
    } else {
        &[
            (16, 1),
            (32, 1),
            (64, 1),
            (64, 4),
            (128, 4),
            (256, 1),
            (256, 4),
            (512, 4),
            (512, 16),
        ]
    };
    let mut out: Vec<Case> = grid
        .iter()
        .map(|&(res, samples)| {
            let config = format!("{res}-s{samples}");
            Case {
                technique: "lightmap",
                config: config.clone(),
                run: Box::new(move |_, _| {
                    let (e, ms) = lightmap_error(res, samples)?;
                    let t = Timing {
                        gpu: (f64::NAN, f64::NAN),
                        wall: (ms, ms),
                        cpu_ms: ms,
                        passes: Vec::new(),
                    };
                    Ok(row(
                        "lightmap",
                        &config,
                        vk::Extent2D {
                            width: res,
                            height: res,
                        },
                        &t,
                        e,
                        "max relative error of the bilinear map vs I cos/d^2",
                    ))
                }),
            }
        })
        .collect();
    // The frame: the floor lit live by the point light, or by its light map.
    for baked in [false, true] {
        let config = if baked { "frame-baked" } else { "frame-live" };
        out.push(Case {
            technique: "lightmap-frame",
            config: config.into(),
            run: Box::new(move |ctx, sz| {
                let mut scene = procedural::lightmap_demo();
                if baked {
                    let settings = texmap::bake::BakeSettings::default();
                    let lights = texmap::bake::baked_lights(&scene);
                    let mut maps = texmap::bake::bake_scene(&scene, &lights, &[], &settings, &|_| {})?;
                    maps.retain(|(o, _)| *o == 0);
                    texmap::bake::apply_light_maps(&mut scene, &maps)?;
                } else {
                    scene.light_bake.clear();
                }
                let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                Ok(row("lightmap-frame", config, HD, &t, f64::NAN, "none"))
            }),
        });
    }
    out
}
