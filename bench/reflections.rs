//! Reflection mapping: cube face size × update policy and capture mode, wrong mirror pixels against
//! the CPU mirror tracer with the scene moving.

use super::*;

/// Wrong mirror pixels (unlit, vs the CPU mirror tracer) of a sphere reflecting a box that moved
/// every frame, after `frames` frames (stale faces show under round-robin).
fn reflection_error(ctx: &Context, st: ReflectionSettings) -> Result<f64> {
    let size = 96;
    let extent = vk::Extent2D {
        width: size,
        height: size,
    };
    let mut scene = Scene::default();
    let sm = scene.add_mesh(procedural::uv_sphere(1.0, 64, 32));
    let mm = scene.add_material(Material {
        base_color: Vec4::ONE,
        ..procedural::mirror_material("mirror", Vec3::ONE)
    });
    scene.add_object("mirror", sm, mm, Mat4::IDENTITY);
    let bm = scene.add_mesh(procedural::cuboid(Vec3::splat(0.8)));
    let bmat = scene.add_material(Material::color("box", Vec3::new(0.8, 0.2, 0.2), 0.5));
    scene.add_object("box", bm, bmat, Mat4::IDENTITY);
    scene.camera = Camera {
        eye: Vec3::new(0.0, 0.0, 5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 30f32.to_radians(),
        near: 0.05,
        far: 50.0,
    };
    let pose = |f: u32| Mat4::from_translation(Vec3::new(0.9, 0.2 + 0.15 * f as f32, 0.4).normalize() * 2.5);
    let options = LitOptions {
        shadows: None,
        view: ViewMode::Unlit,
        reflections: Some(st),
        ..Default::default()
    };
    let mut lit = LitRenderer::with_options(ctx, scene.clone(), 2, options)?;
    let mut driver = FrameDriver::new(ctx, 2)?;
    let rb = [
        Readback::new(ctx, "r0", HDR_FORMAT, extent)?,
        Readback::new(ctx, "r1", HDR_FORMAT, extent)?,
    ];
    let frames = 6;
    let mut last = 0;
    for f in 0..frames {
        lit.scene.objects[1].transform = pose(f);
        last = driver
            .frame(|frame, g| {
                lit.update(frame.slot, extent)?;
                let Shaded::Hdr(h) = lit.shaded(g, frame.slot, extent)? else {
                    return Err(Error::Invalid("unexpected display".into()));
                };
                rb[frame.slot].add(g, h);
                Ok(frame.slot)
            })?
            .value;
    }
    driver.finish()?;
    let px = rb[last].rgba_f32()?;
    scene.objects[1].transform = pose(frames - 1);
    let bvh = Bvh::new(&scene);
    let reference = mirror_reference(&scene, &bvh, size, size, 1, &|_| Vec3::ZERO);
    let (mut bad, mut n) = (0usize, 0usize);
    for (i, r) in reference.iter().enumerate() {
        if r.path[0] != Some(0) || r.path[1] == Some(0) {
            continue;
        }
        n += 1;
        let c = Vec3::new(px[i * 4], px[i * 4 + 1], px[i * 4 + 2]);
        bad += usize::from((c - r.color).abs().max_element() > 0.1);
    }
    Ok(bad as f64 / n.max(1) as f64)
}

pub(super) fn reflection_cases(quick: bool) -> Vec<Case> {
    let faces: &[u32] = if quick { &[64, 256] } else { &[64, 128, 256, 512] };
    let policies: Vec<(&str, UpdatePolicy, CubeMode)> = if quick {
        vec![
            ("every-layered", UpdatePolicy::EveryFrame, CubeMode::Layered),
            ("rr2", UpdatePolicy::RoundRobin(2), CubeMode::SixPasses),
        ]
    } else {
        vec![
            ("every-layered", UpdatePolicy::EveryFrame, CubeMode::Layered),
            ("every-six", UpdatePolicy::EveryFrame, CubeMode::SixPasses),
            ("rr1", UpdatePolicy::RoundRobin(1), CubeMode::SixPasses),
            ("rr2", UpdatePolicy::RoundRobin(2), CubeMode::SixPasses),
            ("rr3", UpdatePolicy::RoundRobin(3), CubeMode::SixPasses),
        ]
    };
    let mut out = Vec::new();
    for &face_size in faces {
        for &(pname, policy, mode) in &policies {
            let config = format!("{face_size}-{pname}");
            out.push(Case {
                technique: "reflections",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let st = ReflectionSettings {
                        face_size,
                        policy,
                        mode,
                        ..Default::default()
                    };
                    let options = LitOptions {
                        shadows: Some(ShadowSettings::default()),
                        reflections: Some(st),
                        ..Default::default()
                    };
                    let mut w = Animated(Lit(LitRenderer::with_options(
                        ctx,
                        procedural::reflection_demo(0.0, true),
                        2,
                        options,
                    )?));
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    let e = reflection_error(ctx, st)?;
                    Ok(row("reflections", &config, HD, &t, e, "wrong mirror pixels"))
                }),
            });
        }
    }
    out
}

/// The embedded reflection scene with its boxes circling (so every policy has work to do).
struct Animated(Lit);

impl Workload for Animated {
    fn update(&mut self, slot: usize, extent: vk::Extent2D, n: u64) -> Result<()> {
        let posed = procedural::reflection_demo(n as f32 / 60.0, true);
        for (o, p) in self.0 .0.scene.objects.iter_mut().zip(posed.objects) {
            o.transform = p.transform;
        }
        self.0.update(slot, extent, n)
    }
    fn declare<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        n: u64,
    ) -> Result<()> {
        self.0.declare(g, slot, extent, n)
    }
}
