//! Shadow maps on the GPU (validation on) against the CPU ray caster in `texmap::reference`.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use glam::{Mat4, Vec3};
use texmap::graph::{GraphState, RenderGraph};
use texmap::passes::forward::ViewMode;
use texmap::passes::lit::{render_rgba8_with, LitOptions, LitRenderer};
use texmap::passes::shadow::{BiasMode, DepthFormat, Filter, ShadowSettings};
use texmap::reference::{shadow_reference, Bvh};
use texmap::scene::procedural::{self, ShadowLight};
use texmap::scene::{Camera, Light, Material, Scene};
use texmap::vk::Context;

fn settings(bias: BiasMode, filter: Filter) -> ShadowSettings {
    ShadowSettings {
        size: 2048,
        format: DepthFormat::D32,
        bias,
        filter,
        cube: Default::default(),
        update: Default::default(),
        cascades: None,
    }
}

/// The shadow view's visibility (0..1) per pixel.
fn visibility(ctx: &Context, scene: Scene, w: u32, h: u32, st: ShadowSettings) -> Vec<f32> {
    let img = render_rgba8_with(
        ctx,
        scene,
        vk::Extent2D { width: w, height: h },
        1,
        LitOptions {
            shadows: Some(st),
            view: ViewMode::Shadow,
            ..Default::default()
        },
    )
    .unwrap();
    img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect()
}

fn plan_text(ctx: &Context, scene: Scene, shadows: bool) -> String {
    let options = LitOptions {
        shadows: shadows.then(ShadowSettings::default),
        view: ViewMode::Lit,
        ..Default::default()
    };
    plan_text_with(ctx, scene, options)
}

/// The plan of a 64x64 frame of `scene` under `options`.
fn plan_text_with(ctx: &Context, scene: Scene, options: LitOptions) -> String {
    let lit = LitRenderer::with_options(ctx, scene, 1, options).unwrap();
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let out = lit
        .frame(
            &mut g,
            0,
            vk::Extent2D {
                width: 64,
                height: 64,
            },
        )
        .unwrap();
    g.export(out, texmap::vk::Access::TransferSrc);
    let text = g.compile().unwrap().plan().to_text();
    text
}

#[test]
fn no_shadow_casting_light_means_no_shadow_pass_and_no_map() {
    let Some(ctx) = context("no_shadow_pass") else {
        return;
    };
    let mut scene = procedural::shadow_demo(ShadowLight::Directional);
    if let Light::Directional { casts_shadows, .. } = &mut scene.lights[0] {
        *casts_shadows = false;
    }
    let plan = plan_text(&ctx, scene, true);
    assert!(
        !plan.contains("shadow"),
        "a shadow pass or map without a caster:\n{plan}"
    );
    // With a caster: one pass, one map.
    let plan = plan_text(&ctx, procedural::shadow_demo(ShadowLight::Directional), true);
    assert!(plan.contains("pass 0 \"shadow 0\" Raster 2048x2048"), "{plan}");
    assert!(
        plan.contains("\"shadow map 0\" image D32_SFLOAT 2048x2048"),
        "{plan}"
    );
    // Five casters: the lighting reads the first four (its shadow slots); the fifth's pass is
    // declared and culled, and its map gets no memory.
    let mut five = procedural::shadow_demo(ShadowLight::Directional);
    for k in 0..4 {
        let a = k as f32 * 1.3;
        five.lights
            .push(Light::sun(Vec3::new(a.cos(), 0.8, a.sin()), Vec3::splat(0.2)));
    }
    let plan = plan_text(&ctx, five, true);
    for k in 0..4 {
        assert!(
            plan.contains(&format!("\"shadow {k}\" Raster")),
            "caster {k} not shadowed:\n{plan}"
        );
    }
    assert!(plan.contains("culled \"shadow 4\""), "{plan}");
    assert!(
        plan.contains("\"shadow map 4\" image D32_SFLOAT 2048x2048 usage NONE unused"),
        "{plan}"
    );
    assert_clean(&ctx);
}

#[test]
fn acne_by_elevation_auto_bias_clean_and_no_bias_acne() {
    let Some(ctx) = context("acne_by_elevation") else {
        return;
    };
    let (w, h) = (160, 160);
    let mut table = Vec::new();
    for elevation in [90.0, 60.0, 45.0, 30.0, 15.0, 5.0] {
        let false_shadow = |bias: BiasMode, filter: Filter| {
            visibility(
                &ctx,
                procedural::sunlit_plane(elevation),
                w,
                h,
                settings(bias, filter),
            )
            .iter()
            .filter(|v| **v < 0.99)
            .count()
        };
        let auto = false_shadow(BiasMode::Auto, Filter::Hardware2x2);
        let d16 = visibility(
            &ctx,
            procedural::sunlit_plane(elevation),
            w,
            h,
            ShadowSettings {
                format: DepthFormat::D16,
                ..settings(BiasMode::Auto, Filter::Hardware2x2)
            },
        )
        .iter()
        .filter(|v| **v < 0.99)
        .count();
        assert_eq!(
            d16, 0,
            "auto bias, D16, elevation {elevation}: {d16} false-shadow pixels"
        );
        let auto_pcf = false_shadow(BiasMode::Auto, Filter::Pcf(5));
        let none = false_shadow(BiasMode::None, Filter::Nearest);
        table.push((elevation, auto, auto_pcf, none));
        assert_eq!(
            auto, 0,
            "auto bias, 2x2, elevation {elevation}: {auto} false-shadow pixels"
        );
        assert_eq!(
            auto_pcf, 0,
            "auto bias, PCF 5x5, elevation {elevation}: {auto_pcf} false-shadow pixels"
        );
    }
    eprintln!(
        "false-shadow pixels of {} (elevation: auto 2x2, auto pcf5, none nearest): {table:?}",
        w * h
    );
    // The negative control: without bias the plane shadows itself at most elevations.
    let acned = table.iter().filter(|t| t.3 > (w * h / 100) as usize).count();
    assert!(acned >= 4, "bias 0 should show acne: {table:?}");
    assert_clean(&ctx);
}

/// Mismatch of the GPU's shadow view against the reference, as a fraction of the light-facing
/// pixels outside a 2-pixel band around shadow and silhouette edges.
fn mismatch(ctx: &Context, scene: &Scene, st: ShadowSettings, w: u32, h: u32) -> (f64, usize) {
    let gpu = visibility(ctx, scene.clone(), w, h, st);
    let bvh = Bvh::new(scene);
    let light = scene.lights.iter().find(|l| l.casts_shadows()).unwrap();
    let r = shadow_reference(scene, &bvh, light, w, h);
    r.mismatch(&gpu, 2)
}

#[test]
fn directional_and_spot_match_the_ray_caster() {
    let Some(ctx) = context("shadow_reference") else {
        return;
    };
    let (w, h) = (320, 180);
    for kind in [ShadowLight::Directional, ShadowLight::Spot] {
        let scene = procedural::shadow_demo(kind);
        let (m, n) = mismatch(&ctx, &scene, settings(BiasMode::Auto, Filter::Hardware2x2), w, h);
        eprintln!("{kind:?}: mismatch {:.4}% of {n} light-facing pixels", m * 100.0);
        assert!(n > 10_000, "{kind:?}: too few pixels compared ({n})");
        assert!(m <= 0.002, "{kind:?}: mismatch {:.3}%", m * 100.0);
        // Negative control: no bias fails the same check.
        let (bad, _) = mismatch(&ctx, &scene, settings(BiasMode::None, Filter::Nearest), w, h);
        assert!(bad > 0.01, "{kind:?}: bias 0 passes the reference check ({bad})");
    }
    assert_clean(&ctx);
}

#[test]
fn pcf_3x3_gives_ten_levels_across_a_penumbra() {
    let Some(ctx) = context("pcf_levels") else { return };
    let scene = procedural::shadow_demo(ShadowLight::Directional);
    // A coarse map makes the penumbra several pixels wide.
    let st = ShadowSettings {
        size: 256,
        ..settings(BiasMode::Auto, Filter::Pcf(3))
    };
    let vis = visibility(&ctx, scene, 320, 180, st);
    let mut levels: Vec<u8> = vis.iter().map(|v| (v * 255.0).round() as u8).collect();
    levels.sort_unstable();
    levels.dedup();
    // Nine hard taps: k / 9 for k = 0..=9 (background is 0 as well), stored in 8 bits. Vulkan
    // lets a float-to-unorm conversion return either of the two nearest codes (Fixed-Point Data
    // Conversions; round to nearest is only recommended), and the value passes through half
    // precision first: 5/9 is 141.57 codes, which lavapipe 22.3 stores as 142 and 25.0 as 141.
    assert_eq!(levels.len(), 10, "PCF 3x3 levels: {levels:?}");
    for (k, &l) in levels.iter().enumerate() {
        let exact = k as f32 / 9.0 * 255.0;
        assert!(
            (l as f32 - exact).abs() < 1.0,
            "PCF 3x3 level {k}: code {l}, expected a neighbour of {exact:.2} ({levels:?})"
        );
    }
    assert_clean(&ctx);
}

/// A room (double-sided walls) around a point light, with a small cube in each of the 26
/// directions (faces, edges, corners of the cube map), seen from six directions near the light.
fn point_room(view_dir: Vec3) -> Scene {
    let mut s = Scene::default();
    let room = s.add_mesh(procedural::cuboid(Vec3::splat(8.0)));
    let small = s.add_mesh(procedural::cuboid(Vec3::splat(0.3)));
    let wall = s.add_material(Material {
        double_sided: true,
        ..Material::color("wall", Vec3::splat(0.8), 0.9)
    });
    let block = s.add_material(Material::color("block", Vec3::new(0.8, 0.3, 0.2), 0.5));
    s.add_object("room", room, wall, Mat4::IDENTITY);
    let light = Vec3::new(0.1, 0.2, -0.15);
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) == (0, 0, 0) {
                    continue;
                }
                let d = Vec3::new(x as f32, y as f32, z as f32).normalize();
                s.add_object("block", small, block, Mat4::from_translation(light + d * 1.2));
            }
        }
    }
    s.lights = vec![Light::Point {
        position: light,
        color: Vec3::splat(10.0),
        range: None,
        casts_shadows: true,
    }];
    let eye = light + Vec3::new(0.35, -0.25, 0.3);
    s.camera = Camera {
        eye,
        target: eye + view_dir,
        up: if view_dir.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y },
        fov_y: 95f32.to_radians(),
        near: 0.05,
        far: 20.0,
    };
    s
}

#[test]
fn point_light_cube_matches_the_ray_caster_and_six_passes_equal_layered() {
    let Some(ctx) = context("point_shadows") else {
        return;
    };
    let (w, h) = (160, 160);
    let mut worst = 0.0f64;
    for dir in [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z] {
        let scene = point_room(dir);
        let st = ShadowSettings {
            size: 1024,
            ..settings(BiasMode::Auto, Filter::Hardware2x2)
        };
        let (m, n) = mismatch(&ctx, &scene, st, w, h);
        worst = worst.max(m);
        assert!(n > 2_000, "{dir}: too few pixels compared ({n})");
        assert!(m <= 0.002, "view {dir}: mismatch {:.3}% of {n}", m * 100.0);
        let six = visibility(
            &ctx,
            scene.clone(),
            w,
            h,
            ShadowSettings {
                cube: texmap::passes::shadow::CubeMode::SixPasses,
                ..st
            },
        );
        let layered = visibility(&ctx, scene, w, h, st);
        assert!(
            six == layered,
            "six passes and the layered pass differ (view {dir})"
        );
    }
    eprintln!("point light: worst mismatch over six views {:.4}%", worst * 100.0);
    assert_clean(&ctx);
}

#[test]
fn moving_light_with_two_frames_in_flight_matches_each_frames_reference() {
    use texmap::graph::GraphResources;
    use texmap::passes::readback::Readback;
    use texmap::vk::FrameRing;
    let Some(ctx) = context("moving_light") else {
        return;
    };
    let (w, h) = (160, 90);
    let extent = vk::Extent2D { width: w, height: h };
    // Large steps (about 60° of azimuth and a changing elevation a frame), so that one frame's
    // shadows cannot pass for the next frame's.
    let sun = |k: usize| {
        let a = 0.5 + k as f32 * 1.1;
        let e = if k % 2 == 0 { 0.3 } else { 0.6 };
        Light::sun(Vec3::new(a.cos(), e, a.sin()), Vec3::ONE)
    };
    let options = LitOptions {
        shadows: Some(settings(BiasMode::Auto, Filter::Hardware2x2)),
        view: ViewMode::Shadow,
        ..Default::default()
    };
    let mut lit = LitRenderer::with_options(
        &ctx,
        procedural::shadow_demo(ShadowLight::Directional),
        2,
        options,
    )
    .unwrap();
    let mut ring = FrameRing::new(&ctx, 2, 8).unwrap();
    let readbacks = [
        Readback::new(&ctx, "rb 0", texmap::passes::tonemap::DISPLAY_FORMAT, extent).unwrap(),
        Readback::new(&ctx, "rb 1", texmap::passes::tonemap::DISPLAY_FORMAT, extent).unwrap(),
    ];
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let frames = 6;
    let mut results: Vec<Option<Vec<u8>>> = vec![None; frames];
    for k in 0..frames {
        ring.record(|frame| {
            // The slot's previous frame (k - 2) has completed; this frame's copy is not yet queued.
            if k >= 2 {
                results[k - 2] = Some(readbacks[frame.slot].rgba8()?);
            }
            lit.scene.lights = vec![sun(k)];
            lit.update(frame.slot, extent)?;
            let mut g = RenderGraph::new(&mut state);
            let display = lit.frame(&mut g, frame.slot, extent)?;
            readbacks[frame.slot].add(&mut g, display);
            g.compile()?.execute(frame, &mut resources)
        })
        .unwrap();
    }
    ring.finish().unwrap();
    results[frames - 2] = Some(readbacks[(frames - 2) % 2].rgba8().unwrap());
    results[frames - 1] = Some(readbacks[(frames - 1) % 2].rgba8().unwrap());
    let differ = |img: &[u8], light_frame: usize| {
        let mut scene = procedural::shadow_demo(ShadowLight::Directional);
        scene.lights = vec![sun(light_frame)];
        let bvh = Bvh::new(&scene);
        let r = shadow_reference(&scene, &bvh, &scene.lights[0], w, h);
        let vis: Vec<f32> = img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect();
        r.mismatch(&vis, 2).0
    };
    for (k, img) in results.iter().enumerate() {
        let img = img.as_ref().unwrap();
        let m = differ(img, k);
        assert!(
            m <= 0.002,
            "frame {k}: {:.3}% differ from its own reference",
            m * 100.0
        );
        // The check's control: the next frame's light gives a visibly different image.
        let other = differ(img, k + 1);
        eprintln!(
            "frame {k}: {:.3}% off its reference, {:.2}% off the next frame's",
            m * 100.0,
            other * 100.0
        );
        assert!(
            other > m + 0.005,
            "frame {k} matches frame {}'s light about as well ({other} vs {m})",
            k + 1
        );
    }
    drop(resources);
    assert_clean(&ctx);
}

#[test]
fn receivers_outside_the_spot_frustum_are_lit() {
    let Some(ctx) = context("outside_frustum") else {
        return;
    };
    let mut scene = procedural::shadow_demo(ShadowLight::Spot);
    if let Light::Spot {
        inner_cone,
        outer_cone,
        ..
    } = &mut scene.lights[0]
    {
        *inner_cone = 8f32.to_radians();
        *outer_cone = 10f32.to_radians();
    }
    let (w, h) = (160, 90);
    let vis = visibility(
        &ctx,
        scene.clone(),
        w,
        h,
        settings(BiasMode::Auto, Filter::Hardware2x2),
    );
    let Light::Spot {
        position, direction, ..
    } = scene.lights[0]
    else {
        unreachable!()
    };
    let bvh = Bvh::new(&scene);
    let mut outside = 0;
    for y in 0..h {
        for x in 0..w {
            let (o, d) = texmap::reference::camera_ray(&scene.camera, w, h, x, y);
            let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                continue;
            };
            let p = o + d * hit.t;
            // Well outside the square frustum around the 10° cone (its corners reach ~14°).
            let angle = (p - position)
                .normalize()
                .dot(direction.normalize())
                .acos()
                .to_degrees();
            if angle > 20.0 {
                outside += 1;
                let v = vis[(y * w + x) as usize];
                assert!(
                    v > 0.99,
                    "pixel ({x}, {y}) {angle:.1} deg off the axis is shadowed ({v})"
                );
            }
        }
    }
    assert!(
        outside > 1000,
        "too few receivers outside the frustum ({outside})"
    );
    assert_clean(&ctx);
}

/// Looking straight down at the shadow edge of a large block under a sun at 90°, magnified so
/// that one shadow texel spans several pixels.
fn edge_scene() -> Scene {
    let mut s = Scene::default();
    let floor = s.add_mesh(procedural::plane(8.0, 1));
    let block = s.add_mesh(procedural::cuboid(Vec3::new(4.0, 0.5, 8.0)));
    let m = s.add_material(Material::color("grey", Vec3::splat(0.8), 0.9));
    s.add_object("floor", floor, m, Mat4::IDENTITY);
    // Covers x in [-4, 0]: the shadow edge on the floor lies at x = 0.
    s.add_object(
        "block",
        block,
        m,
        Mat4::from_translation(Vec3::new(-2.0, 1.5, 0.0)),
    );
    s.lights = vec![Light::sun(Vec3::Y, Vec3::ONE)];
    s.camera = Camera {
        eye: Vec3::new(0.0, 1.0, 0.0),
        target: Vec3::new(0.0, 0.0, 0.0),
        up: Vec3::NEG_Z,
        fov_y: 2f32.to_radians(),
        near: 0.1,
        far: 5.0,
    };
    s
}

#[test]
fn hardware_comparison_gives_half_at_the_boundary_and_nearest_does_not() {
    let Some(ctx) = context("hardware_compare") else {
        return;
    };
    // 256 texels over the ~8 m map: 3 cm texels; the view is 3.5 cm wide.
    let st = |f| ShadowSettings {
        size: 256,
        ..settings(BiasMode::Auto, f)
    };
    let (w, h) = (64, 8);
    let hw = visibility(&ctx, edge_scene(), w, h, st(Filter::Hardware2x2));
    let near = visibility(&ctx, edge_scene(), w, h, st(Filter::Nearest));
    let row = |v: &[f32]| v[(h / 2 * w) as usize..((h / 2 + 1) * w) as usize].to_vec();
    let (hw, near) = (row(&hw), row(&near));
    eprintln!("hardware row: {hw:.2?}");
    assert!(
        hw.iter().any(|v| (v - 0.5).abs() < 0.08),
        "no value near 0.5 across the edge: {hw:?}"
    );
    assert!(
        hw.first().unwrap() < &0.01 && hw.last().unwrap() > &0.99,
        "the row must cross the edge"
    );
    assert!(
        hw.windows(2).all(|p| p[1] >= p[0] - 1e-3),
        "the ramp must be monotonic"
    );
    assert!(
        near.iter().all(|v| *v < 0.01 || *v > 0.99),
        "nearest gave intermediate values: {near:?}"
    );
    assert_clean(&ctx);
}

/// A unit box on a floor under a sun at 45° from +X (the shadow runs from the box's −X face
/// along −X), seen from straight above the contact.
fn contact_scene() -> Scene {
    let mut s = Scene::default();
    let floor = s.add_mesh(procedural::plane(6.0, 2));
    let cube = s.add_mesh(procedural::cuboid(Vec3::ONE));
    let m = s.add_material(Material::color("grey", Vec3::splat(0.8), 0.9));
    s.add_object("floor", floor, m, Mat4::IDENTITY);
    s.add_object("box", cube, m, Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0)));
    s.lights = vec![Light::sun(Vec3::new(1.0, 1.0, 0.0), Vec3::ONE)];
    s.camera = Camera {
        eye: Vec3::new(-1.0, 12.0, 0.001),
        target: Vec3::new(-1.0, 0.0, 0.0),
        up: Vec3::NEG_Z,
        fov_y: 20f32.to_radians(),
        near: 1.0,
        far: 30.0,
    };
    s
}

#[test]
fn peter_panning_contact_gap_is_at_most_one_texel() {
    let Some(ctx) = context("peter_panning") else {
        return;
    };
    let s = contact_scene();
    let (w, h) = (400, 400);
    let st = settings(BiasMode::Auto, Filter::Hardware2x2);
    let texel = texmap::passes::shadow::light_view(&s.lights[0], s.bounds(), st.size)
        .unwrap()
        .texel;
    let (gap, false_lit, umbra) = contact(&ctx, &s, st, w, h);
    eprintln!(
        "peter-panning: contact gap {gap:.4} m = {:.2} texels ({texel:.4} m); false-lit in the eroded umbra {false_lit} of {umbra}",
        gap / texel
    );
    assert!(
        gap <= texel,
        "contact gap {gap} m is more than one texel ({texel} m)"
    );
    assert!(
        umbra > 1000 && false_lit * 1000 <= umbra,
        "false-lit {false_lit} of {umbra}"
    );
    // The negative control: too much depth bias ("too much" of the slide) detaches the shadow.
    let too_much = settings(
        BiasMode::Hardware {
            constant: 0.0,
            slope: 3000.0,
            clamp: 0.0,
        },
        Filter::Hardware2x2,
    );
    let (gap, _, _) = contact(&ctx, &s, too_much, w, h);
    eprintln!(
        "peter-panning with slope bias 3000: gap {:.2} texels",
        gap / texel
    );
    assert!(gap > 2.0 * texel, "too much bias should show a gap ({gap} m)");
    assert_clean(&ctx);
}

/// The same contact with cascades: the floor seen from above lies in one cascade, whose texel
/// the automatic bias scales with; the gap stays within two of its texels.
#[test]
fn peter_panning_with_cascades_is_at_most_two_cascade_texels() {
    let Some(ctx) = context("peter_panning_cascades") else {
        return;
    };
    let s = contact_scene();
    let (w, h) = (400, 400);
    let cascades = texmap::view::CascadeSettings::default();
    let st = ShadowSettings {
        size: 512,
        cascades: Some(cascades),
        ..settings(BiasMode::Auto, Filter::Hardware2x2)
    };
    let set = texmap::view::cascade_views(
        Vec3::new(1.0, 1.0, 0.0),
        &s.camera,
        1.0,
        &cascades,
        st.size,
        s.bounds(),
    );
    let c = set
        .cascade_of(Vec3::new(-1.0, 0.0, 0.0))
        .expect("the contact is in a cascade");
    let texel = set.views[c].texel;
    let (gap, false_lit, umbra) = contact(&ctx, &s, st, w, h);
    eprintln!(
        "peter-panning with cascades: gap {gap:.4} m = {:.2} texels of cascade {c} ({texel:.4} m); false-lit {false_lit} of {umbra}",
        gap / texel
    );
    assert!(
        gap <= 2.0 * texel,
        "contact gap {gap} m is more than two texels ({texel} m)"
    );
    assert!(
        umbra > 1000 && false_lit * 1000 <= umbra,
        "false-lit {false_lit} of {umbra}"
    );
    assert_clean(&ctx);
}

/// (contact gap in metres, false-lit pixels in the eroded umbra, umbra pixels).
fn contact(ctx: &Context, s: &Scene, st: ShadowSettings, w: u32, h: u32) -> (f32, usize, usize) {
    let gpu = visibility(ctx, s.clone(), w, h, st);
    let bvh = Bvh::new(s);
    let r = shadow_reference(s, &bvh, &s.lights[0], w, h);
    // Pixel footprint on the floor: the view spans 2·12·tan(10°) metres.
    let pixel = 2.0 * 12.0 * (10f32.to_radians()).tan() / w as f32;
    let mut worst_gap = 0.0f32;
    let mut rows = 0;
    for y in h / 2 - 20..h / 2 + 20 {
        let row = (y * w) as usize;
        // The box's −X silhouette edge on this row: the first floor-to-box step from the left.
        let Some(edge) = (0..w as usize - 1).find(|&x| r.object[row + x] == 0 && r.object[row + x + 1] == 1)
        else {
            continue;
        };
        rows += 1;
        let lit = (0..=edge)
            .rev()
            .take_while(|&x| gpu[row + x] > 0.5 && r.visibility[row + x] < 0.5)
            .count();
        worst_gap = worst_gap.max(lit as f32 * pixel);
    }
    // False-lit inside the eroded umbra (2 pixels in from the reference's shadow edge).
    let band = r.edge_band(2);
    let umbra: Vec<usize> = (0..gpu.len())
        .filter(|&i| !r.background[i] && r.visibility[i] < 0.5 && !band[i])
        .collect();
    let false_lit = umbra.iter().filter(|&&i| gpu[i] > 0.5).count();
    assert!(rows >= 30, "the box edge was found on only {rows} rows");
    (worst_gap, false_lit, umbra.len())
}

#[test]
fn point_light_error_near_cube_seams_is_like_the_interior() {
    let Some(ctx) = context("cube_seams") else { return };
    let (w, h) = (160, 160);
    let (mut seam, mut seam_n, mut inner, mut inner_n) = (0.0f64, 0usize, 0.0f64, 0usize);
    for dir in [Vec3::X, Vec3::NEG_Y, Vec3::Z] {
        let scene = point_room(dir);
        let Light::Point { position, .. } = scene.lights[0] else {
            unreachable!()
        };
        let st = ShadowSettings {
            size: 512,
            ..settings(BiasMode::Auto, Filter::Hardware2x2)
        };
        let gpu = visibility(&ctx, scene.clone(), w, h, st);
        let bvh = Bvh::new(&scene);
        let r = shadow_reference(&scene, &bvh, &scene.lights[0], w, h);
        let band = r.edge_band(2);
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if r.background[i] || !r.light_facing[i] || band[i] {
                    continue;
                }
                let (o, d) = texmap::reference::camera_ray(&scene.camera, w, h, x, y);
                let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                    continue;
                };
                let a = (o + d * hit.t - position).abs();
                let mut c = [a.x, a.y, a.z];
                c.sort_by(f32::total_cmp);
                // Within 3% of a face boundary: the two largest components nearly equal.
                let near_seam = c[1] > c[2] * 0.97;
                let e = (gpu[i] - r.visibility[i]).abs() as f64;
                if near_seam {
                    seam += e;
                    seam_n += 1;
                } else {
                    inner += e;
                    inner_n += 1;
                }
            }
        }
    }
    let (seam, inner) = (seam / seam_n.max(1) as f64, inner / inner_n.max(1) as f64);
    // A floor of one 8-bit code keeps the ratio meaningful when both errors are tiny.
    let floor = 1.0 / 255.0;
    let ratio = (seam + floor) / (inner + floor);
    eprintln!("cube seams: mean error near seams {seam:.5} ({seam_n} px), interior {inner:.5} ({inner_n} px), ratio {ratio:.2}");
    assert!(
        seam_n > 500 && inner_n > 5000,
        "too few pixels ({seam_n}, {inner_n})"
    );
    assert!(ratio <= 1.5, "seam error ratio {ratio}");
    assert_clean(&ctx);
}

#[test]
fn alpha_tested_casters_cast_their_cutout() {
    let Some(ctx) = context("alpha_tested_casters") else {
        return;
    };
    let build = |mode: texmap::scene::AlphaMode| {
        let mut b = procedural::SceneBuilder::new();
        // Alpha 0 and 1 in 8 x 8 cells.
        let tex = b.texture(
            procedural::checker_texture(64, 8, [255, 255, 255, 255], [255, 255, 255, 0]),
            texmap::scene::SamplerInfo {
                mag_linear: false,
                min_linear: false,
                mip_linear: None,
                ..Default::default()
            },
        );
        let floor = b.mesh(procedural::plane(6.0, 1));
        let card = b.mesh(procedural::plane(2.0, 1));
        let grey = b.material(Material::color("floor", Vec3::splat(0.8), 0.9));
        let cut = b.material(Material {
            base_color_texture: Some(tex),
            alpha_mode: mode,
            double_sided: true,
            ..Material::color("card", Vec3::ONE, 0.9)
        });
        b.object("floor", floor, grey, Mat4::IDENTITY);
        b.object(
            "card",
            card,
            cut,
            Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)),
        );
        b.lambertian_light(Light::sun(Vec3::Y, Vec3::ONE));
        // Between the card and the floor, looking down: only the floor is in view.
        b.camera(Camera {
            eye: Vec3::new(0.0, 0.5, 0.0001),
            target: Vec3::ZERO,
            up: Vec3::NEG_Z,
            fov_y: 90f32.to_radians(),
            near: 0.05,
            far: 10.0,
        });
        b.build()
    };
    let (w, h) = (64, 64);
    let lit_fraction = |mode| {
        let v = visibility(&ctx, build(mode), w, h, settings(BiasMode::Auto, Filter::Nearest));
        v.iter().filter(|x| **x > 0.5).count() as f64 / v.len() as f64
    };
    let masked = lit_fraction(texmap::scene::AlphaMode::Mask);
    let opaque = lit_fraction(texmap::scene::AlphaMode::Opaque);
    eprintln!(
        "floor under the card: lit {:.1}% (masked), {:.1}% (opaque)",
        masked * 100.0,
        opaque * 100.0
    );
    // The camera sits between card and floor: it sees only floor, half of it under open cells.
    assert!(
        (0.3..0.7).contains(&masked),
        "masked card should cast its cutout ({masked})"
    );
    assert!(opaque < 0.02, "the opaque card is the control ({opaque})");
    assert_clean(&ctx);
}

#[test]
fn every_shadow_slot_shades_its_own_light() {
    let Some(ctx) = context("shadow_slots") else {
        return;
    };
    // A red sun (a 2D map, slot 0) and a blue point light (a cube, slot 1), no ambient: each
    // colour channel sees one light, so each channel's shadows must match that light's reference.
    let mut scene = procedural::shadow_demo(ShadowLight::Directional);
    scene.ambient = Vec3::ZERO;
    scene.lights = vec![
        Light::sun(Vec3::new(-0.45, 0.8, 0.4), Vec3::new(1.0, 0.0, 0.0)),
        Light::Point {
            position: Vec3::new(1.5, 3.0, 1.5),
            color: Vec3::new(0.0, 0.0, 14.0),
            range: None,
            casts_shadows: true,
        },
    ];
    let (w, h) = (320, 180);
    let img = render_rgba8_with(
        &ctx,
        scene.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        LitOptions {
            shadows: Some(settings(BiasMode::Auto, Filter::Hardware2x2)),
            view: ViewMode::Lit,
            ..Default::default()
        },
    )
    .unwrap();
    let bvh = Bvh::new(&scene);
    for (channel, light) in [(0usize, &scene.lights[0]), (2, &scene.lights[1])] {
        let r = shadow_reference(&scene, &bvh, light, w, h);
        // Lit where the channel received light at all (grazing pixels round to zero: 1%).
        let vis: Vec<f32> = img
            .chunks_exact(4)
            .map(|p| if p[channel] > 4 { 1.0 } else { 0.0 })
            .collect();
        let (m, n) = r.mismatch(&vis, 2);
        eprintln!(
            "channel {channel}: {:.3}% of {n} pixels differ from the light's reference",
            m * 100.0
        );
        assert!(n > 5000 && m <= 0.01, "channel {channel}: mismatch {m} of {n}");
        // The control: against the other light's reference the channel is clearly wrong.
        let other = if channel == 0 {
            &scene.lights[1]
        } else {
            &scene.lights[0]
        };
        let (wrong, _) = shadow_reference(&scene, &bvh, other, w, h).mismatch(&vis, 2);
        assert!(
            wrong > 0.01 && wrong > 5.0 * m,
            "channel {channel} also matches the other light ({wrong})"
        );
    }
    assert_clean(&ctx);
}

/// The child half of the multiview check below (run by it in a process of its own, where a driver
/// that crashes on the six-view mask takes down only the child): the point-light cube rendered
/// as one multiview pass must match the layered pass exactly, for every view of the room.
#[test]
#[ignore = "run by multiview_cube_is_exact_where_trusted_and_the_quirk_list_is_current, in a child process"]
fn multiview_cube_child() {
    let Some(ctx) = context("multiview_child") else {
        return;
    };
    assert!(
        ctx.info().multiview_cube_trusted(),
        "run with ENGINE_TRUST_MULTIVIEW=1"
    );
    let st = ShadowSettings {
        size: 256,
        ..settings(BiasMode::Auto, Filter::Hardware2x2)
    };
    let multiview = ShadowSettings {
        cube: texmap::passes::shadow::CubeMode::Multiview,
        ..st
    };
    // The frame really records the multiview pass (a six-view mask), not a fallback.
    let options = LitOptions {
        shadows: Some(multiview),
        view: ViewMode::Shadow,
        ..Default::default()
    };
    let plan = plan_text_with(&ctx, point_room(Vec3::X), options);
    assert!(
        plan.contains("view_mask 0b111111"),
        "no multiview pass in the plan:\n{plan}"
    );
    let mut differ = Vec::new();
    for dir in [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z] {
        let layered = visibility(&ctx, point_room(dir), 96, 96, st);
        let mv = visibility(&ctx, point_room(dir), 96, 96, multiview);
        let n = layered.iter().zip(&mv).filter(|(a, b)| a != b).count();
        if n > 0 {
            differ.push(format!("view {dir}: {n} of {} pixels", mv.len()));
        }
    }
    assert_clean(&ctx);
    assert!(
        differ.is_empty(),
        "multiview and layered cubes differ: {differ:?}"
    );
    println!("MULTIVIEW EXACT");
}

/// A driver the engine trusts with multiview cubes must render them exactly as the layered pass;
/// a driver on the quirk list ([`texmap::vk::DeviceInfo::multiview_cube_trusted`]) must still
/// get them wrong (mismatch or crash, in a child process with the list lifted). When a listed
/// driver gets them right, the list is out of date and this fails, naming the driver.
#[test]
fn multiview_cube_is_exact_where_trusted_and_the_quirk_list_is_current() {
    let Some(ctx) = context("multiview_quirks") else {
        return;
    };
    let info = ctx.info().clone();
    drop(ctx);
    if !info.features.multiview {
        eprintln!("SKIPPED multiview check: {} has no multiview feature", info.name);
        return;
    }
    let child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "multiview_cube_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("ENGINE_TRUST_MULTIVIEW", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&child.stdout);
    let exact = child.status.success() && stdout.contains("MULTIVIEW EXACT");
    let how = match child.status.code() {
        Some(c) => format!("exit {c}"),
        None => "killed by a signal (crash)".into(),
    };
    let listed = info.multiview_quirk().is_some();
    eprintln!(
        "multiview cube on {} ({}): {} ({how}); on the quirk list: {listed}",
        info.name,
        info.driver,
        if exact { "exact" } else { "wrong" }
    );
    if listed {
        assert!(
            !exact,
            "{} ({}) renders multiview cubes exactly now: take it off the list in DeviceInfo::multiview_cube_trusted",
            info.name, info.driver
        );
    } else {
        assert!(
            exact,
            "multiview cube wrong on trusted driver {} ({}), {how}:\n{}\n{}",
            info.name,
            info.driver,
            stdout,
            String::from_utf8_lossy(&child.stderr)
        );
    }
}

/// A floor, a thin plate at height 1 over x < 0 (its edge along z at x = 0) and a point light
/// at (−2, 4, 0) over it; the camera looks straight down at the edge's shadow on the floor.
fn point_penumbra_scene() -> Scene {
    let mut s = Scene {
        camera: Camera {
            eye: Vec3::new(0.7, 6.0, 0.0),
            target: Vec3::new(0.7, 0.0, 0.0),
            up: Vec3::NEG_Z,
            fov_y: 25f32.to_radians(),
            near: 0.05,
            far: 100.0,
        },
        ..Default::default()
    };
    let grey = s.add_material(Material::color("floor", Vec3::splat(0.8), 0.9));
    let floor = s.add_mesh(procedural::plane(20.0, 1));
    s.add_object("floor", floor, grey, Mat4::IDENTITY);
    let plate = s.add_mesh(procedural::cuboid(Vec3::new(4.0, 0.05, 8.0)));
    s.add_object(
        "plate",
        plate,
        grey,
        Mat4::from_translation(Vec3::new(-2.0, 1.0, 0.0)),
    );
    s.lights.push(Light::Point {
        position: Vec3::new(-2.0, 4.0, 0.0),
        color: Vec3::splat(20.0),
        range: None,
        casts_shadows: true,
    });
    s
}

/// Point-light cubes take the spots' filters. With PCSS and a light 1 wide, the plate edge's
/// penumbra on the floor is w = L (d_r − d_b) / d_b = 1 · (4 − 3) / 3 (Fernando 2005); the
/// measured 10–90% width is within 30% of it; PCF widens the hard comparison's edge by its
/// kernel, in texels of the cube face.
#[test]
fn point_light_pcf_and_pcss_widen_the_penumbra_as_theory_says() {
    let Some(ctx) = context("point_light_pcf_and_pcss") else {
        return;
    };
    const S: u32 = 128;
    let scene = point_penumbra_scene();
    let ext = vk::Extent2D { width: S, height: S };
    let shadow = |filter: Filter| -> Vec<f32> {
        let px = texmap::passes::lit::render_linear(
            &ctx,
            scene.clone(),
            ext,
            1,
            LitOptions {
                shadows: Some(ShadowSettings {
                    size: 512,
                    filter,
                    ..Default::default()
                }),
                view: ViewMode::Shadow,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(px.iter().all(|v| v.is_finite()));
        px.chunks_exact(4).map(|p| p[0]).collect()
    };
    // The profile along x (averaged over the middle rows) against the floor's x.
    let width = |img: &[f32]| -> f32 {
        let prof: Vec<(f32, f32)> = (0..S)
            .map(|x| {
                let rows = S / 4..3 * S / 4;
                let v = rows.clone().map(|y| img[(y * S + x) as usize]).sum::<f32>() / rows.len() as f32;
                let (o, d) = texmap::reference::camera_ray(&scene.camera, S, S, x, S / 2);
                ((o + d * (-o.y / d.y)).x, v)
            })
            .collect();
        common::ramp_width(&prof)
    };
    let hard = width(&shadow(Filter::Hardware2x2));
    let pcf3 = width(&shadow(Filter::Pcf(3)));
    let pcf9 = width(&shadow(Filter::Pcf(9)));
    let pcss = width(&shadow(Filter::Pcss { light_size: 1.0 }));
    let formula = 1.0f32 / 3.0;
    // One texel of the −Y face at the floor (4 below the light): 2 · 4 / 512.
    let texel = 8.0 / 512.0;
    eprintln!(
        "point-light penumbra widths: hw {hard:.4}, pcf3 {pcf3:.4}, pcf9 {pcf9:.4}, pcss {pcss:.4} \
         (formula {formula:.4}, texel {texel:.4})"
    );
    // A floor pixel is 2 · 6 · tan 12.5° / 128 = 0.021 wide: the hard edge and PCF 3 measure
    // about two pixels, the resolution of the profile.
    let pixel = 12.0 * 12.5f32.to_radians().tan() / S as f32;
    assert!(hard < 2.5 * pixel, "the hardware comparison's edge: {hard}");
    assert!(pcf3 < 3.0 * pixel, "PCF 3: {pcf3}");
    assert!(
        pcf9 > 3.0 * hard,
        "PCF widens with its kernel: {hard} {pcf3} {pcf9}"
    );
    assert!(
        (pcf9 - 9.0 * texel).abs() < 3.0 * texel,
        "PCF 9 spans about nine texels: {pcf9} against {}",
        9.0 * texel
    );
    assert!(
        (pcss - formula).abs() <= 0.3 * formula,
        "PCSS width {pcss} against {formula}"
    );
    assert_clean(&ctx);
}
