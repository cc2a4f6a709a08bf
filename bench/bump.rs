//! Bump mapping: the shaded normals of the bump sample's plane against the analytic normals of its
//! height field.

use super::*;

/// Mean angle (degrees) between the shaded normals of the bump sample's plane, seen from above
/// at 256², and the analytic n − S∇h of its height field h = 0.5 + 0.25 sin(2π·4u) sin(2π·4v).
fn bump_error(ctx: &Context, scene: &Scene, scale: f32) -> Result<f64> {
    let (w, h) = (256, 256);
    let mut scene = scene.clone();
    scene.camera = Camera {
        eye: Vec3::new(0.0, 4.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: 50f32.to_radians(),
        near: 0.05,
        far: 16.0,
    };
    let options = LitOptions {
        view: ViewMode::Normal,
        ..Default::default()
    };
    let px = texmap::passes::lit::render_linear(
        ctx,
        scene.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        options,
    )?;
    let (a, f, size) = (0.25f32, 4.0f32, 4.0f32);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for y in 0..h {
        for x in 0..w {
            let (o, d) = texmap::reference::camera_ray(&scene.camera, w, h, x, y);
            let p = o + d * (-o.y / d.y);
            let (u, v) = ((p.x + size / 2.0) / size, (p.z + size / 2.0) / size);
            if !(0.03..=0.97).contains(&u) || !(0.03..=0.97).contains(&v) {
                continue;
            }
            let truth = texmap::reference::sine_bump_normal(u, v, a, f, size, scale);
            let i = ((y * w + x) * 4) as usize;
            let got = Vec3::new(px[i], px[i + 1], px[i + 2]).normalize();
            sum += got.dot(truth).clamp(-1.0, 1.0).acos().to_degrees() as f64;
            n += 1;
        }
    }
    Ok(sum / n.max(1) as f64)
}

pub(super) fn bump_cases(quick: bool) -> Vec<Case> {
    use texmap::scene::BumpDiff;
    let grid: Vec<(u32, bool)> = if quick {
        vec![(256, true)]
    } else {
        vec![(64, true), (256, false), (256, true), (1024, true)]
    };
    let mut out = Vec::new();
    for (res, bits16) in grid {
        for (dname, diff) in [
            ("none", None),
            ("forward", Some(BumpDiff::Forward)),
            ("central", Some(BumpDiff::Central)),
            ("screen", Some(BumpDiff::Screen)),
        ] {
            if dname == "none" && (res, bits16) != (256, true) {
                continue;
            }
            let config = format!("{dname}-{res}-{}bit", if bits16 { 16 } else { 8 });
            out.push(Case {
                technique: "bump",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let scale = 0.08;
                    let height = procedural::sine_height_texture(res, 4.0, 0.25, bits16);
                    let mut scene =
                        procedural::bump_demo(Some(height), if diff.is_some() { scale } else { 0.0 });
                    scene.objects.truncate(1);
                    for m in &mut scene.materials {
                        m.bump_diff = diff.unwrap_or_default();
                    }
                    let e = bump_error(ctx, &scene, scale)?;
                    let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    Ok(row("bump", &config, HD, &t, e, "mean normal error (degrees)"))
                }),
            });
        }
    }
    out
}
