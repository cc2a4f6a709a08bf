//! View-frustum culling: N copies of one box (one mesh, one material, N objects) on a floor
//! under a sun whose shadow map is cached, at 320x180, seen three ways: from above (all in
//! view), from the middle of the field with a 36° horizontal field of view (about a tenth in
//! view), and looking up at the sky (none in view); culling off and on (one draw per object),
//! and culling with automatic instancing. The error column is the number of bytes of the image
//! that differ from culling and instancing off (0 expected). For each N, the
//! "tenth alone" row times a scene holding only the objects the tenth view may see: the bar
//! is that culling makes the tenth view cost no more than 1.3× that.

use super::*;
use texmap::view::culling::{visible, world_box};
use texmap::view::{Culling, Frustum, Instancing};

const SMALL: vk::Extent2D = vk::Extent2D {
    width: 320,
    height: 180,
};
/// Distance between neighbouring boxes.
const SPACING: f32 = 3.0;

/// The field of `n` boxes around the origin, the floor under it and a sun.
fn field(n: usize) -> Scene {
    let mut b = procedural::SceneBuilder::new();
    let side = (n as f32).sqrt().ceil() as usize;
    let extent = side as f32 * SPACING;
    let floor = b.mesh(procedural::plane(extent + 4.0, 4));
    let cube = b.mesh(procedural::cuboid(Vec3::ONE));
    let grey = b.material(Material::color("floor", Vec3::splat(0.6), 0.8));
    let red = b.material(Material::color("box", Vec3::new(0.7, 0.25, 0.1), 0.5));
    b.object("floor", floor, grey, Mat4::IDENTITY);
    for i in 0..n {
        let (x, z) = ((i % side) as f32, (i / side) as f32);
        let p = Vec3::new(
            (x + 0.5) * SPACING - extent * 0.5,
            0.5,
            (z + 0.5) * SPACING - extent * 0.5,
        );
        b.object("box", cube, red, Mat4::from_translation(p));
    }
    b.light(Light::directional_lux(
        Vec3::new(-0.4, 0.8, 0.45),
        Vec3::ONE,
        std::f32::consts::PI,
    ));
    b.ambient(Vec3::splat(0.1));
    let mut s = b.build();
    s.camera = view(n, "all");
    s
}

/// The three cameras.
fn view(n: usize, which: &str) -> Camera {
    let extent = (n as f32).sqrt().ceil() * SPACING;
    let aspect = SMALL.width as f32 / SMALL.height as f32;
    // 36° across: a tenth of the horizon.
    let narrow = 2.0 * ((18f32.to_radians()).tan() / aspect).atan();
    match which {
        "all" => Camera {
            eye: Vec3::new(0.0, extent * 1.1, extent * 0.6),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 50f32.to_radians(),
            near: 0.5,
            far: extent * 3.0,
        },
        "tenth" => Camera {
            eye: Vec3::new(0.1, 1.5, 0.2),
            target: Vec3::new(10.0, 1.2, 3.0),
            up: Vec3::Y,
            fov_y: narrow,
            near: 0.3,
            far: extent * 1.5,
        },
        _ => Camera {
            eye: Vec3::new(0.1, 1.5, 0.2),
            target: Vec3::new(0.3, 30.0, 0.6),
            up: Vec3::Z,
            fov_y: narrow,
            near: 0.3,
            far: extent * 1.5,
        },
    }
}

/// `scene` without the boxes `camera` cannot see (the floor stays).
fn only_visible(scene: &Scene, camera: Camera) -> Scene {
    let aspect = SMALL.width as f32 / SMALL.height as f32;
    let f = Frustum::from_view_proj(camera.projection(aspect) * camera.view());
    let boxes: Vec<Option<(Vec3, Vec3)>> = scene
        .objects
        .iter()
        .map(|o| Some(world_box(o.transform, Vec3::splat(-0.5), Vec3::splat(0.5))))
        .collect();
    let seen = visible(&f, &boxes);
    let mut s = scene.clone();
    let mut i = 0;
    s.objects.retain(|o| {
        i += 1;
        o.name == "floor" || seen[i - 1]
    });
    s
}

fn options(culling: Culling, instancing: Instancing) -> LitOptions {
    LitOptions {
        shadows: Some(ShadowSettings {
            size: 1024,
            ..Default::default()
        }),
        culling,
        instancing,
        ..Default::default()
    }
}

pub(super) fn cases(quick: bool) -> Vec<Case> {
    let counts: &[usize] = if quick { &[1000] } else { &[100, 1000, 10_000] };
    let mut v = Vec::new();
    for &n in counts {
        for which in ["all", "tenth", "away"] {
            for (cname, culling, instancing) in [
                ("off", Culling::Off, Instancing::Off),
                ("frustum", Culling::Frustum, Instancing::Off),
                ("frustum-instanced", Culling::Frustum, Instancing::On),
            ] {
                v.push(Case {
                    technique: "culling",
                    config: format!("{n}-{which}-{cname}"),
                    run: Box::new(move |ctx, sz| {
                        let mut scene = field(n);
                        scene.camera = view(n, which);
                        let t = {
                            let mut w = Lit(LitRenderer::with_options(
                                ctx,
                                scene.clone(),
                                2,
                                options(culling, instancing),
                            )?);
                            time(ctx, &mut w, SMALL, sz.warmup.min(3), sz.frames.min(10))?
                        };
                        let o = options(culling, instancing);
                        let on = render_rgba8_with(ctx, scene.clone(), SMALL, 2, o)?;
                        let base = options(Culling::Off, Instancing::Off);
                        let off = render_rgba8_with(ctx, scene, SMALL, 2, base)?;
                        let differ = on.iter().zip(&off).filter(|(a, b)| a != b).count();
                        Ok(row(
                            "culling",
                            &format!("{n}-{which}-{cname}"),
                            SMALL,
                            &t,
                            differ as f64,
                            "bytes differing from culling and instancing off",
                        ))
                    }),
                });
            }
        }
        v.push(Case {
            technique: "culling",
            config: format!("{n}-tenth-alone"),
            run: Box::new(move |ctx, sz| {
                let camera = view(n, "tenth");
                let mut scene = only_visible(&field(n), camera);
                scene.camera = camera;
                let kept = scene.objects.len() - 1;
                let mut w = Lit(LitRenderer::with_options(
                    ctx,
                    scene,
                    2,
                    options(Culling::Off, Instancing::Off),
                )?);
                let t = time(ctx, &mut w, SMALL, sz.warmup.min(3), sz.frames.min(10))?;
                Ok(row(
                    "culling",
                    &format!("{n}-tenth-alone"),
                    SMALL,
                    &t,
                    kept as f64,
                    "boxes in the scene (the tenth view's)",
                ))
            }),
        });
    }
    if !quick {
        for (config, instancing) in [
            ("memory-per-object", Instancing::Off),
            ("memory-per-object-instanced", Instancing::On),
        ] {
            v.push(Case {
                technique: "culling",
                config: config.into(),
                run: Box::new(move |ctx, _| {
                    // Resident memory with the field at 2,000 and then 10,000 objects, each after
                    // five frames in view with culling off (every object drawn, its commands
                    // recorded): the slope is what one more object costs the process (the
                    // engine's scene and its per-draw state, the driver's recorded commands).
                    let mut rss = Vec::new();
                    for n in [2_000usize, 10_000] {
                        let mut scene = field(n);
                        scene.camera = view(n, "all");
                        let mut w = Lit(LitRenderer::with_options(
                            ctx,
                            scene,
                            2,
                            options(Culling::Off, instancing),
                        )?);
                        let t = time(ctx, &mut w, SMALL, 1, 4)?;
                        ctx.wait_idle()?;
                        rss.push((resident_kb(), t));
                    }
                    let per_object = (rss[1].0 - rss[0].0) / 8_000.0;
                    Ok(row(
                        "culling",
                        config,
                        SMALL,
                        &rss[1].1,
                        per_object,
                        "KiB resident per object (2,000 to 10,000 objects, all drawn)",
                    ))
                }),
            });
        }
    }
    v
}

/// This process's resident memory in KiB (`/proc/self/statm`), NaN where it cannot be read.
fn resident_kb() -> f64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<f64>().ok())
        .map_or(f64::NAN, |pages| pages * 4.0)
}
