//! The floor (clear, depth and one constant full-screen triangle at each resolution, the baseline
//! of the ratios) and the peer-equivalent scenes.

use super::*;

/// The floor: clear colour and depth, one constant full-screen triangle.
struct Floor(texmap::vk::Pipeline);

impl Floor {
    fn new(ctx: &Context) -> Result<Self> {
        let mut d = texmap::vk::GraphicsPipelineDesc::new(
            "floor",
            &texmap::shaders::FULLSCREEN_VERT,
            Some(&texmap::shaders::FLOOR_FRAG),
        );
        d.color_formats = &[HDR_FORMAT];
        d.blend = &[texmap::vk::Blend::Off];
        d.depth_format = Some(texmap::passes::forward::DEPTH_FORMAT);
        d.depth_write = true;
        d.depth_compare = vk::CompareOp::LESS_OR_EQUAL;
        d.cull = vk::CullModeFlags::NONE;
        Ok(Self(ctx.create_graphics_pipeline(&d)?))
    }
}

impl Workload for Floor {
    fn update(&mut self, _: usize, _: vk::Extent2D, _: u64) -> Result<()> {
        Ok(())
    }
    fn declare<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, _: usize, e: vk::Extent2D, _: u64) -> Result<()> {
        let c = g.create_image("floor colour", GraphImageDesc::d2(HDR_FORMAT, e.width, e.height));
        let d = g.create_image(
            "floor depth",
            GraphImageDesc::d2(texmap::passes::forward::DEPTH_FORMAT, e.width, e.height),
        );
        let mut p = g.add_pass("floor", PassKind::Raster);
        let c = p.color(c, Load::Clear([0.0, 0.0, 0.0, 1.0]));
        p.depth(d, Load::Clear(1.0));
        let pipeline = &self.0;
        p.record(move |ctx| {
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.draw(3, 1, 0, 0);
            Ok(())
        });
        g.export(c, Access::FragmentSampled);
        Ok(())
    }
}

pub(super) fn floor_cases() -> Vec<Case> {
    [HD, XGA]
        .into_iter()
        .map(|e| Case {
            technique: "floor",
            config: format!("{}x{}", e.width, e.height),
            run: Box::new(move |ctx, sz| {
                let mut w = Floor::new(ctx)?;
                let t = time(ctx, &mut w, e, sz.warmup, sz.frames)?;
                Ok(row(
                    "floor",
                    &format!("{}x{}", e.width, e.height),
                    e,
                    &t,
                    f64::NAN,
                    "none",
                ))
            }),
        })
        .collect()
}

pub(super) fn peer_cases(peers: PathBuf) -> Vec<Case> {
    type Make = fn() -> Scene;
    let b_options = LitOptions {
        shadows: Some(ShadowSettings {
            size: 2048,
            format: DepthFormat::D16,
            filter: Filter::Pcf(3),
            ..Default::default()
        }),
        ..Default::default()
    };
    let list: Vec<(&'static str, Make, vk::Extent2D, LitOptions)> = vec![
        (
            "a-plane-4-cubes-2-spots",
            procedural::peer_plane_and_cubes,
            XGA,
            LitOptions {
                shadows: Some(ShadowSettings {
                    size: 512,
                    format: DepthFormat::D32,
                    filter: Filter::Hardware2x2,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ),
        ("b-54k-spot", procedural::peer_54k, HD, b_options),
        // Not a peer scene: (b)'s shading over every pixel once, without the spheres (a bound).
        ("b-screen", procedural::peer_54k_screen, HD, b_options),
        (
            "c-point-cube-1024",
            procedural::peer_point_light,
            HD,
            LitOptions {
                shadows: Some(ShadowSettings {
                    size: 1024,
                    format: DepthFormat::D32,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ),
        (
            "d-mirror-sphere-256",
            procedural::peer_mirror_sphere,
            XGA,
            LitOptions {
                reflections: Some(ReflectionSettings {
                    face_size: 256,
                    lookup: Lookup::Cube,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ),
    ];
    list.into_iter()
        .map(|(name, make, extent, options)| {
            let peers = peers.clone();
            Case {
                technique: "peers",
                config: name.to_string(),
                run: Box::new(move |ctx, sz| {
                    let scene = make();
                    texmap::scene::export::write_gltf(&scene, &peers.join(format!("{name}.gltf")))?;
                    let tris = scene.triangles();
                    let mut w = Lit(LitRenderer::with_options(ctx, scene, 2, options)?);
                    let t = time(ctx, &mut w, extent, sz.warmup, sz.frames)?;
                    let mut r = row("peers", name, extent, &t, f64::NAN, &format!("{tris} triangles"));
                    r.metric = format!("{tris} triangles");
                    Ok(r)
                }),
            }
        })
        .collect()
}
