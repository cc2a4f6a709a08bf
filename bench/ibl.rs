//! Image-based lighting: GGX samples per texel × face size against the brute-force prefiltered
//! texel.

use super::*;

/// The relative RMSE (luminance) of the prefiltered cube's mip `mip` against the brute-force
/// prefiltered texel: a unit metal sphere with F0 = 1 at that mip's roughness in the specular
/// view (which then shows the prefiltered radiance itself), the CPU casting the same pixel rays.
fn ibl_error(
    ctx: &Context,
    env_face: u32,
    settings: texmap::passes::ibl::IblSettings,
    mip: u32,
) -> Result<f64> {
    use glam::DVec3;
    use texmap::passes::ibl::{mip_roughness, prefiltered_mips};
    use texmap::reference::ibl::{prefiltered, CubeEnv};
    let face = settings.face_size.min(env_face);
    let r = mip_roughness(mip, prefiltered_mips(face));
    let mut b = procedural::SceneBuilder::new();
    b.camera(Camera {
        eye: Vec3::new(0.0, 0.4, 3.2),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 10.0,
    });
    let m = b.material(Material {
        name: "probe".into(),
        base_color: Vec4::ONE,
        metallic: 1.0,
        roughness: r,
        ..Default::default()
    });
    let sphere = b.mesh(procedural::uv_sphere(1.0, 128, 64));
    b.object("sphere", sphere, m, Mat4::IDENTITY);
    let scene = b.build();
    let env = texmap::passes::reflect::Environment::from_fn(
        ctx,
        "sky",
        env_face,
        texmap::passes::reflect::sky_color,
    )?;
    let extent = vk::Extent2D {
        width: 96,
        height: 96,
    };
    let options = LitOptions {
        view: ViewMode::IblSpecular,
        ibl: Some(settings),
        ..Default::default()
    };
    let img = texmap::passes::lit::render_linear_lit_by(ctx, scene.clone(), extent, 2, options, Some(env))?;
    let cpu = CubeEnv::from_fn(env_face, |d| {
        texmap::passes::reflect::sky_color(d.as_vec3()).as_dvec3()
    });
    let bvh = Bvh::new(&scene);
    let lum = |c: DVec3| c.dot(DVec3::new(0.2126, 0.7152, 0.0722));
    let (mut se, mut sum, mut n) = (0.0, 0.0, 0usize);
    for y in (0..extent.height).step_by(3) {
        for x in (0..extent.width).step_by(3) {
            let (o, d) = texmap::reference::camera_ray(&scene.camera, extent.width, extent.height, x, y);
            let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                continue;
            };
            let nn = hit.shading_normal.as_dvec3().normalize();
            let v = -d.as_dvec3().normalize();
            if nn.dot(v) < 0.1 {
                continue;
            }
            let i = ((y * extent.width + x) * 4) as usize;
            let got = lum(DVec3::new(img[i] as f64, img[i + 1] as f64, img[i + 2] as f64));
            let want = lum(prefiltered(&cpu, nn * (2.0 * nn.dot(v)) - v, r as f64));
            se += (got - want).powi(2);
            sum += want;
            n += 1;
        }
    }
    Ok((se / n.max(1) as f64).sqrt() / (sum / n.max(1) as f64))
}

/// Image-based lighting: GGX samples per texel of the importance-sampled mip × face size, the
/// environment filtered every frame (the cost of a changing environment: prefilter + irradiance +
/// the lit frame); error: relative RMSE of mip 1 (the importance-sampled one) against the
/// brute-force prefiltered texel on the smooth sky.
pub(super) fn ibl_cases(quick: bool) -> Vec<Case> {
    use texmap::passes::ibl::{IblSettings, IblUpdate};
    let grid: Vec<(u32, u32)> = if quick {
        vec![(64, 64)]
    } else {
        [64, 128]
            .into_iter()
            .flat_map(|f| [16, 64, 256, 1024].into_iter().map(move |s| (f, s)))
            .collect()
    };
    grid.into_iter()
        .map(|(face, samples)| {
            let config = format!("face{face}-samples{samples}");
            Case {
                technique: "ibl",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let settings = IblSettings {
                        samples,
                        face_size: face,
                        update: IblUpdate::EveryFrame,
                        ..Default::default()
                    };
                    let e = ibl_error(ctx, face, settings, 1)?;
                    let env = texmap::passes::reflect::Environment::from_fn(
                        ctx,
                        "sky",
                        face,
                        texmap::passes::reflect::sky_color,
                    )?;
                    let options = LitOptions {
                        ibl: Some(settings),
                        ..Default::default()
                    };
                    let lit =
                        LitRenderer::with_environment(ctx, procedural::ibl_demo(), 2, options, Some(env))?;
                    let mut w = Lit(lit);
                    let t = time(ctx, &mut w, HD, sz.warmup.min(2), sz.frames.min(6))?;
                    Ok(row(
                        "ibl",
                        &config,
                        HD,
                        &t,
                        e,
                        "prefiltered relative RMSE (mip 1, smooth sky)",
                    ))
                }),
            }
        })
        .collect()
}
