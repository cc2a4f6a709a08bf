//! Material features: the cost of each on a surface filling the 1280x720 frame (GPU ms, and the
//! ratio to the fill floor row of the same run), and its error against the specification's BRDF
//! on the CPU (`reference::gltf_brdf_cos_ior`, `reference::clearcoat_cos`,
//! `reference::sheen::sheen_cos`): the mean of 4,096 pixels' worst channel difference in 8-bit
//! sRGB codes.

use super::*;

/// A plane filling the frame, seen from above at an angle, under one directional light (no
/// ambient, no shadows), with material `m`.
fn surface(m: Material) -> Scene {
    let mut b = procedural::SceneBuilder::new();
    let mut m = m;
    let tex = |b: &mut procedural::SceneBuilder, v: u8| {
        b.texture(
            procedural::checker_texture(4, 1, [v, v, v, 255], [v, v, v, 255]),
            texmap::scene::SamplerInfo::default(),
        )
    };
    if m.clearcoat.texture.is_some() {
        m.clearcoat.texture = Some(tex(&mut b, 128));
        m.clearcoat.roughness_texture = Some(tex(&mut b, 128));
    }
    if m.base_color_texture.is_some() {
        m.base_color_texture = Some(tex(&mut b, 255));
    }
    let m = b.material(m);
    // Wide enough that every pixel of the frame sees it.
    let p = b.mesh(procedural::plane(400.0, 8));
    b.object("surface", p, m, Mat4::IDENTITY);
    let mut s = b.build();
    s.lights = vec![Light::Directional {
        direction: Vec3::new(0.2, 1.0, 0.5).normalize(),
        color: Vec3::splat(3.0),
        casts_shadows: false,
    }];
    s.ambient = Vec3::ZERO;
    s.camera = Camera {
        eye: Vec3::new(0.0, 3.0, 4.0),
        target: Vec3::new(0.0, 0.0, -1.0),
        up: Vec3::Y,
        fov_y: 50f32.to_radians(),
        near: 0.1,
        far: 1000.0,
    };
    s
}

fn srgb_code(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    255.0
        * if l <= 0.003_130_8 {
            12.92 * l
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        }
}

/// The mean over a 64 x 64 grid of pixels of the worst channel's difference (8-bit sRGB codes)
/// between the render of `scene` and the specification's BRDF (with the coat when `m` has one).
fn brdf_error(ctx: &Context, scene: &Scene) -> Result<f64> {
    let (w, h) = (256, 144);
    let options = LitOptions {
        shadows: None,
        ..Default::default()
    };
    let px = texmap::passes::lit::render_linear(
        ctx,
        scene.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        options,
    )?;
    let m = &scene.materials[scene.objects[0].material];
    let Light::Directional { direction, color, .. } = scene.lights[0] else {
        unreachable!("the surface's light is directional")
    };
    let l = direction.normalize();
    let texel = 128.0 / 255.0;
    let (mut sum, mut n) = (0.0f64, 0usize);
    for j in 0..64 {
        for i in 0..64 {
            let (x, y) = (i * w / 64, j * h / 64);
            let (_, d) = texmap::reference::camera_ray(&scene.camera, w, h, x, y);
            if d.y >= -1e-3 {
                continue;
            }
            let n_up = Vec3::Y;
            let base = texmap::reference::gltf_brdf_cos_ior(
                m.base_color.truncate(),
                m.metallic,
                m.roughness,
                m.specular_color,
                m.specular_factor,
                m.ior,
                n_up,
                l,
                -d,
            );
            let sh = &m.sheen;
            let base = if sh.is_on() {
                texmap::reference::sheen::sheen_cos(base, sh.color, sh.roughness, n_up, l, -d)
            } else {
                base
            };
            let c = &m.clearcoat;
            let f = if c.is_on() {
                let factor = c.factor * if c.texture.is_some() { texel } else { 1.0 };
                let rough = c.roughness * if c.roughness_texture.is_some() { texel } else { 1.0 };
                texmap::reference::clearcoat_cos(base, factor, rough, n_up, l, -d)
            } else {
                base
            };
            let truth = color * f;
            let k = ((y * w + x) * 4) as usize;
            let worst = (0..3)
                .map(|ch| (srgb_code(px[k + ch]) - srgb_code(truth[ch])).abs())
                .fold(0.0f32, f32::max);
            sum += worst as f64;
            n += 1;
        }
    }
    Ok(sum / n.max(1) as f64)
}

pub(super) fn material_cases(quick: bool) -> Vec<Case> {
    let base = Material {
        name: "paint".into(),
        base_color: Vec4::new(0.6, 0.1, 0.05, 1.0),
        roughness: 0.5,
        ..Default::default()
    };
    let mut coat = base.clone();
    coat.clearcoat.factor = 1.0;
    coat.clearcoat.roughness = 0.2;
    let mut coat_maps = coat.clone();
    // Replaced by constant textures when the scene is built (surface()).
    coat_maps.clearcoat.texture = Some(texmap::scene::TextureRef {
        image: 0,
        sampler: 0,
        tex_coord: 0,
        transform: Default::default(),
    });
    // The textured interface's own cost: the base with a white base-colour texture.
    let base_textured = Material {
        base_color_texture: coat_maps.clearcoat.texture,
        ..base.clone()
    };
    let mut sheen = base.clone();
    sheen.sheen.color = Vec3::new(1.0, 0.9, 0.8);
    sheen.sheen.roughness = 0.5;
    let mut configs = vec![("base", base), ("clearcoat", coat)];
    if !quick {
        configs.push(("sheen", sheen));
        configs.push(("base-textured", base_textured));
        configs.push(("clearcoat-maps", coat_maps));
    }
    configs
        .into_iter()
        .map(|(config, m)| Case {
            technique: "materials",
            config: config.to_string(),
            run: Box::new(move |ctx, sz| {
                let scene = surface(m.clone());
                let e = brdf_error(ctx, &scene)?;
                let options = LitOptions {
                    shadows: None,
                    ..Default::default()
                };
                let mut w = Lit(LitRenderer::with_options(ctx, scene, 2, options)?);
                let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                Ok(row(
                    "materials",
                    config,
                    HD,
                    &t,
                    e,
                    "mean worst-channel error (8-bit codes)",
                ))
            }),
        })
        .collect()
}
