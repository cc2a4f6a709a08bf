//! View-frustum culling on the GPU, under validation: the image with culling on equals the image
//! with it off, byte for byte, for a camera among boxes that straddle every edge of its view, a
//! spot light and a point light whose casters lie partly outside the camera's view (their
//! shadows land on screen), and each light's own views; and what is culled is what lies outside.
//! The same for automatic instancing: on and off give the same bytes, with fewer draw calls in
//! the camera's view and in the spot's, the layered and the six-pass cube's shadow passes. And
//! for the depth pre-pass: on and off give the same bytes, single- and multisampled, with
//! double-sided, alpha-tested and blended materials among the opaque ones.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use glam::{Mat4, Vec3};
use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::lit::{LitOptions, LitRenderer};
use texmap::passes::readback::Readback;
use texmap::passes::shadow::ShadowSettings;
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::scene::procedural::{cuboid, plane, SceneBuilder};
use texmap::scene::{Camera, Light, Material, Scene};
use texmap::view::{CubeMode, Culling};
use texmap::vk::{Context, FrameRing};

const EXTENT: vk::Extent2D = vk::Extent2D {
    width: 320,
    height: 180,
};

/// A floor, a ring of boxes all around the camera (most behind it or off to the sides, some
/// across each edge of the view), a tall box behind the camera between it and the light, and
/// `light`.
fn scene(light: Light) -> Scene {
    let mut b = SceneBuilder::new();
    let floor = b.mesh(plane(60.0, 4));
    let cube = b.mesh(cuboid(Vec3::ONE));
    let grey = b.material(Material::color("grey", Vec3::splat(0.7), 0.6));
    let red = b.material(Material::color("red", Vec3::new(0.8, 0.2, 0.1), 0.4));
    b.object("floor", floor, grey, Mat4::IDENTITY);
    for i in 0..48 {
        let a = i as f32 / 48.0 * std::f32::consts::TAU;
        let r = 4.0 + (i % 4) as f32 * 2.5;
        let p = Vec3::new(r * a.cos(), 0.5, r * a.sin());
        b.object(
            &format!("box {i}"),
            cube,
            red,
            Mat4::from_translation(p) * Mat4::from_rotation_y(a),
        );
    }
    // Out of the camera's view (behind it), in the light's: its shadow falls in view.
    b.object(
        "pillar",
        cube,
        grey,
        Mat4::from_translation(Vec3::new(0.0, 2.0, 3.0)) * Mat4::from_scale(Vec3::new(0.6, 4.0, 0.6)),
    );
    b.light(light);
    b.camera(Camera {
        eye: Vec3::new(0.0, 2.5, 2.0),
        target: Vec3::new(0.0, 0.5, -6.0),
        up: Vec3::Y,
        fov_y: 55f32.to_radians(),
        near: 0.1,
        far: 40.0,
    });
    b.ambient(Vec3::splat(0.1));
    b.build()
}

fn spot() -> Light {
    Light::spot_candela(
        Vec3::new(0.0, 7.0, 7.0),
        Vec3::new(0.0, -1.0, -1.4),
        Vec3::ONE,
        60.0,
        0.5,
        0.7,
    )
}

fn point() -> Light {
    Light::point_candela(Vec3::new(1.0, 5.0, 4.0), Vec3::ONE, 40.0)
}

/// Renders three frames; returns the last image, the lighting pass's (drawn, culled) objects and
/// the shadow pass's (drawn, culled) casters.
fn render(ctx: &Context, scene: Scene, options: LitOptions) -> (Vec<u8>, (usize, usize), (usize, usize)) {
    let (image, draws, casters, _) = render_counted(ctx, scene, options);
    (image, draws, casters)
}

/// (drawn, culled) objects, or (camera view, last shadow view) draw calls.
type Counts = (usize, usize);

/// [`render`] and the lighting pass's and the last shadow pass's draw calls.
fn render_counted(ctx: &Context, scene: Scene, options: LitOptions) -> (Vec<u8>, Counts, Counts, Counts) {
    let fif = 2;
    let mut lit = LitRenderer::with_options(ctx, scene, fif, options).unwrap();
    let readback = Readback::new(ctx, "readback", DISPLAY_FORMAT, EXTENT).unwrap();
    let mut ring = FrameRing::new(ctx, fif, 64).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(ctx);
    for n in 0..3 {
        ring.record(|frame| {
            lit.update(frame.slot, EXTENT)?;
            let mut g = RenderGraph::new(&mut state);
            let display = lit.frame(&mut g, frame.slot, EXTENT)?;
            if n == 2 {
                readback.add(&mut g, display);
            }
            g.compile()?.execute(frame, &mut resources)
        })
        .unwrap();
    }
    ring.finish().unwrap();
    (
        readback.rgba8().unwrap(),
        lit.last_draws(),
        lit.shadow_pass().last_caster_draws(),
        (lit.last_draw_calls(), lit.shadow_pass().last_draw_calls()),
    )
}

fn options(culling: Culling, cube: CubeMode) -> LitOptions {
    LitOptions {
        shadows: Some(ShadowSettings {
            size: 512,
            cube,
            update: texmap::view::ShadowUpdate::EveryFrame,
            ..Default::default()
        }),
        culling,
        ..Default::default()
    }
}

#[test]
fn culling_leaves_the_image_unchanged_and_drops_what_is_outside() {
    let Some(ctx) = context("culling_leaves_the_image_unchanged_and_drops_what_is_outside") else {
        return;
    };
    let objects = scene(spot()).objects.len();
    for (name, light, cube) in [
        ("spot", spot(), CubeMode::Layered),
        ("point, layered", point(), CubeMode::Layered),
        ("point, six passes", point(), CubeMode::SixPasses),
    ] {
        let (off, off_draws, off_casters) = render(&ctx, scene(light), options(Culling::Off, cube));
        let (on, on_draws, on_casters) = render(&ctx, scene(light), options(Culling::Frustum, cube));
        assert_eq!(off_draws, (objects, 0), "{name}: culling off draws everything");
        assert_eq!(
            off_casters,
            (objects, 0),
            "{name}: culling off leaves no caster out"
        );
        // Most of the ring is behind the camera or beside the view.
        let (drawn, culled) = on_draws;
        assert_eq!(drawn + culled, objects, "{name}");
        assert!(culled >= objects / 3, "{name}: only {culled} of {objects} culled");
        let diff = off.iter().zip(&on).filter(|(a, b)| a != b).count();
        assert_eq!(diff, 0, "{name}: {diff} bytes differ with culling on");
        eprintln!("{name}: camera view drew {drawn} of {objects}; last shadow view drew {on_casters:?} (drawn, culled)");
        if name == "spot" {
            assert!(on_casters.1 > 0, "the spot's view leaves casters out");
        }
    }
    // The pillar is out of the camera's view and in the spot's: its shadow is in the image.
    let (with, _, _) = render(&ctx, scene(spot()), options(Culling::Frustum, CubeMode::Layered));
    let mut no_pillar = scene(spot());
    no_pillar.objects.retain(|o| o.name != "pillar");
    let (without, _, _) = render(&ctx, no_pillar, options(Culling::Frustum, CubeMode::Layered));
    let changed = with
        .chunks(4)
        .zip(without.chunks(4))
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 200,
        "the off-screen pillar's shadow changed only {changed} pixels"
    );
    assert_clean(&ctx);
}

#[test]
fn instancing_leaves_the_image_unchanged_with_fewer_draws() {
    let Some(ctx) = context("instancing_leaves_the_image_unchanged_with_fewer_draws") else {
        return;
    };
    use texmap::view::Instancing;
    for (name, light, cube) in [
        ("spot", spot(), CubeMode::Layered),
        ("point, layered", point(), CubeMode::Layered),
        ("point, six passes", point(), CubeMode::SixPasses),
    ] {
        for culling in [Culling::Off, Culling::Frustum] {
            let with = |instancing| LitOptions {
                instancing,
                ..options(culling, cube)
            };
            let (one, draws_one, casters_one, calls_one) =
                render_counted(&ctx, scene(light), with(Instancing::Off));
            let (inst, draws_inst, casters_inst, calls_inst) =
                render_counted(&ctx, scene(light), with(Instancing::On));
            assert_eq!(
                draws_one, draws_inst,
                "{name}, {culling:?}: the same objects drawn"
            );
            assert_eq!(
                casters_one, casters_inst,
                "{name}, {culling:?}: the same casters drawn"
            );
            assert_eq!(
                calls_one,
                (draws_one.0, casters_one.0),
                "{name}, {culling:?}: one draw per object without instancing"
            );
            // The ring's 48 boxes share a mesh and a material: a few runs of visible ones, plus
            // the floor and the pillar (the same box mesh, another material).
            assert!(
                calls_inst.0 * 4 <= calls_one.0,
                "{name}, {culling:?}: {} instanced draws for {} objects",
                calls_inst.0,
                calls_one.0
            );
            // The last shadow view: without culling every caster reaches every layer, so one
            // draw per batch (floor, ring, pillar); with it, one per run of a batch's casters
            // that reach the same layers (a cube's neighbours around the light often differ).
            match culling {
                Culling::Off => assert_eq!(calls_inst.1, 3, "{name}: one shadow draw per batch"),
                Culling::Frustum => assert!(
                    calls_inst.1 < calls_one.1,
                    "{name}: {} instanced shadow draws for {} casters",
                    calls_inst.1,
                    calls_one.1
                ),
            }
            let diff = one.iter().zip(&inst).filter(|(a, b)| a != b).count();
            eprintln!(
                "{name}, {culling:?}: {} objects in {} instanced draws, the last shadow view's {} casters in {}; {diff} bytes differ",
                draws_inst.0, calls_inst.0, casters_inst.0, calls_inst.1
            );
            assert_eq!(
                diff, 0,
                "{name}, {culling:?}: {diff} bytes differ with instancing on"
            );
        }
    }
    assert_clean(&ctx);
}

#[test]
fn the_depth_prepass_leaves_the_image_unchanged() {
    let Some(ctx) = context("the_depth_prepass_leaves_the_image_unchanged") else {
        return;
    };
    use texmap::scene::AlphaMode;
    use texmap::view::{Antialiasing, DepthPrepass, Instancing};
    // The ring's boxes double-sided; an alpha-tested and a blended box in front of the ring,
    // overlapping boxes behind them (neither is in the pre-pass, both are tested against it).
    let mut base = scene(spot());
    base.materials[1].double_sided = true;
    let mut masked = Material::color("masked", Vec3::new(0.2, 0.7, 0.3), 0.5);
    masked.alpha_mode = AlphaMode::Mask;
    masked.base_color.w = 0.8;
    let mut blended = Material::color("blended", Vec3::new(0.2, 0.3, 0.9), 0.5);
    blended.alpha_mode = AlphaMode::Blend;
    blended.base_color.w = 0.5;
    let cube = base.objects[1].mesh;
    for (k, (name, m)) in [("masked", masked), ("blended", blended)].into_iter().enumerate() {
        base.materials.push(m);
        let material = base.materials.len() - 1;
        base.objects.push(texmap::scene::Object {
            name: name.into(),
            mesh: cube,
            material,
            transform: Mat4::from_translation(Vec3::new(-0.8 + 1.6 * k as f32, 1.0, -2.5))
                * Mat4::from_scale(Vec3::splat(1.5)),
            node: None,
        });
    }
    let opaque = base
        .objects
        .iter()
        .filter(|o| base.materials[o.material].alpha_mode == AlphaMode::Opaque)
        .count();
    for msaa in ctx
        .info()
        .msaa_sample_counts()
        .into_iter()
        .filter(|&n| n == 1 || n == 4)
    {
        for instancing in [Instancing::Off, Instancing::On] {
            let run = |depth_prepass| {
                let fif = 2;
                let options = LitOptions {
                    aa: Antialiasing {
                        msaa,
                        ..Default::default()
                    },
                    instancing,
                    depth_prepass,
                    ..options(Culling::Off, CubeMode::Layered)
                };
                let mut lit = LitRenderer::with_options(&ctx, base.clone(), fif, options).unwrap();
                let readback = Readback::new(&ctx, "readback", DISPLAY_FORMAT, EXTENT).unwrap();
                let mut ring = FrameRing::new(&ctx, fif, 64).unwrap();
                let mut state = GraphState::new();
                let mut resources = GraphResources::new(&ctx);
                for n in 0..2 {
                    ring.record(|frame| {
                        lit.update(frame.slot, EXTENT)?;
                        let mut g = RenderGraph::new(&mut state);
                        let display = lit.frame(&mut g, frame.slot, EXTENT)?;
                        if n == 1 {
                            readback.add(&mut g, display);
                        }
                        g.compile()?.execute(frame, &mut resources)
                    })
                    .unwrap();
                }
                ring.finish().unwrap();
                (
                    readback.rgba8().unwrap(),
                    lit.last_prepass_draw_calls(),
                    lit.last_draw_calls(),
                )
            };
            let (off, pre_off, calls_off) = run(DepthPrepass::Off);
            let (on, pre_on, calls_on) = run(DepthPrepass::On);
            let what = format!("{msaa}x, {instancing:?}");
            let diff = off.iter().zip(&on).filter(|(a, b)| a != b).count();
            assert_eq!(diff, 0, "{what}: {diff} bytes differ with the pre-pass");
            assert_eq!(pre_off, 0, "{what}: no pre-pass draws when off");
            assert_eq!(calls_off, calls_on, "{what}: the lighting's draws are the same");
            // Every opaque draw is in the pre-pass, the masked and the blended box are not.
            match instancing {
                Instancing::Off => assert_eq!(pre_on, opaque, "{what}: one pre-pass draw per opaque object"),
                Instancing::On => assert!(
                    pre_on >= 1 && pre_on <= calls_on - 2,
                    "{what}: {pre_on} pre-pass draws of {calls_on}"
                ),
            }
            // The boxes in front are drawn: the image is not the scene without them.
            let ring_only = {
                let mut s = base.clone();
                s.objects.truncate(s.objects.len() - 2);
                s
            };
            if msaa == 1 && instancing == Instancing::Off {
                let (plain, _, _) = render(&ctx, ring_only, options(Culling::Off, CubeMode::Layered));
                let changed = plain.iter().zip(&on).filter(|(a, b)| a != b).count();
                assert!(
                    changed > 1000,
                    "the masked and blended boxes change {changed} bytes"
                );
            }
        }
    }
    assert_clean(&ctx);
}
