//! Scenes that change while frames are in flight, and several views in one frame, under
//! validation:
//! - a light added mid-run lights and shadows from the next frame, and the frame equals (to the
//!   byte) that of a renderer that had the light from the start;
//! - a mesh removed mid-run is gone from the next frame (equal to a scene that never had it), and
//!   the GPU memory of the previous upload is freed once the frames in flight that read it
//!   complete (not before: validation would report it; not never: the allocation list);
//! - edits are synchronised incrementally: a frame uploads exactly the mesh, the image and the
//!   material table an edit made new (nothing in a frame without an edit), a mesh replaced in its
//!   slot or a material edited in place is seen, and the frame equals a fresh upload of the
//!   edited scene;
//! - a thousand add-remove cycles leave the GPU memory where the first cycle left it;
//! - two views of one frame share its shadow maps (each map rendered once, in the plan) and each
//!   equals its single-view render.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use glam::{Mat4, Vec3};
use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::lit::{LitOptions, LitRenderer, View};
use texmap::passes::readback::Readback;
use texmap::passes::shadow::ShadowSettings;
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::scene::{procedural, Camera, Light, Scene};
use texmap::vk::{Context, FrameRing};

const EXTENT: vk::Extent2D = vk::Extent2D {
    width: 160,
    height: 90,
};
const FIF: usize = 2;

fn options() -> LitOptions {
    LitOptions {
        shadows: Some(ShadowSettings {
            size: 512,
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// A spot light over the scene that casts a shadow of its own.
fn spot() -> Light {
    procedural::lambertian_units(Light::Spot {
        position: Vec3::new(2.0, 4.0, 2.0),
        direction: Vec3::new(-2.0, -4.0, -2.0).normalize(),
        color: Vec3::new(4.0, 3.0, 2.0),
        range: None,
        inner_cone: 0.3,
        outer_cone: 0.5,
        casts_shadows: true,
    })
}

/// Renders `frames` frames of `lit`, calling `edit(n, lit)` before frame n's update, and returns
/// the last frame's display image with the plan of every frame.
fn run(
    ctx: &Context,
    lit: &mut LitRenderer,
    frames: u32,
    edit: impl FnMut(u32, &mut LitRenderer),
) -> (Vec<u8>, Vec<String>) {
    let (image, plans, _) = run_counted(ctx, lit, frames, edit);
    (image, plans)
}

/// [`run`], also returning after each frame the graph's persistent images and the physical
/// images and buffers its resources hold.
fn run_counted(
    ctx: &Context,
    lit: &mut LitRenderer,
    frames: u32,
    mut edit: impl FnMut(u32, &mut LitRenderer),
) -> (Vec<u8>, Vec<String>, Vec<(usize, usize)>) {
    let readbacks: Vec<Readback> = (0..FIF)
        .map(|i| Readback::new(ctx, &format!("readback {i}"), DISPLAY_FORMAT, EXTENT).unwrap())
        .collect();
    let mut ring = FrameRing::new(ctx, FIF, 64).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(ctx);
    let mut last = 0;
    let mut plans = Vec::new();
    let mut counts = Vec::new();
    for n in 0..frames {
        edit(n, lit);
        ring.record(|frame| {
            lit.update(frame.slot, EXTENT)?;
            let mut g = RenderGraph::new(&mut state);
            let display = lit.frame(&mut g, frame.slot, EXTENT)?;
            readbacks[frame.slot].add(&mut g, display);
            last = frame.slot;
            let compiled = g.compile()?;
            plans.push(compiled.plan().to_text());
            compiled.execute(frame, &mut resources)
        })
        .unwrap();
        counts.push((state.persistent_images(), resources.len()));
    }
    ring.finish().unwrap();
    (readbacks[last].rgba8().unwrap(), plans, counts)
}

/// Kept passes whose name starts with `prefix`.
fn count(plan: &str, prefix: &str) -> usize {
    plan.lines()
        .filter(|l| l.starts_with("pass ") && l.contains(&format!("\"{prefix}")))
        .count()
}

#[test]
fn a_light_added_mid_run_lights_and_shadows_the_next_frame() {
    let Some(ctx) = context("a_light_added_mid_run_lights_and_shadows_the_next_frame") else {
        return;
    };
    let base = procedural::forward_demo(0.0);
    let mut with = base.clone();
    with.lights.push(spot());

    let mut from_start = LitRenderer::with_options(&ctx, with, FIF, options()).unwrap();
    let (want, want_plans) = run(&ctx, &mut from_start, 4, |_, _| {});
    let mut added = LitRenderer::with_options(&ctx, base.clone(), FIF, options()).unwrap();
    let (got, plans) = run(&ctx, &mut added, 4, |n, lit| {
        if n == 2 {
            lit.scene.lights.push(spot());
        }
    });
    let mut without = LitRenderer::with_options(&ctx, base.clone(), FIF, options()).unwrap();
    let (before, _) = run(&ctx, &mut without, 4, |_, _| {});

    assert_ne!(before, want, "the spot light changes the image");
    assert_eq!(
        got, want,
        "a light added at frame 2 renders as if it had been there"
    );
    // Shadow maps are cached while nothing they depend on changes: frame 0 renders the first
    // light's, frame 1 none, frame 2 (the spot added) the spot's alone, frame 3 none, like the
    // renderer that had both lights from the start in its frame 3.
    let shadow_passes = |p: &str| count(p, "shadow ");
    let spot_pass = format!("\"shadow {}\" Raster", base.lights.len());
    assert_eq!(shadow_passes(&plans[0]), 1, "{}", plans[0]);
    assert_eq!(shadow_passes(&plans[1]), 0, "{}", plans[1]);
    assert_eq!(shadow_passes(&plans[2]), 1, "{}", plans[2]);
    assert!(plans[2].contains(&spot_pass), "{}", plans[2]);
    assert_eq!(shadow_passes(&plans[3]), 0, "{}", plans[3]);
    assert_eq!(shadow_passes(&want_plans[0]), 2, "{}", want_plans[0]);
    assert_eq!(shadow_passes(&want_plans[3]), 0, "{}", want_plans[3]);
    drop((from_start, added, without));
    assert_clean(&ctx);
}

/// Pipelines made ahead for a light set: the frame that reaches it creates no pipeline (it took
/// them from the cache), and renders as the renderer that had the light from the start.
#[test]
fn a_warmed_light_set_is_reached_without_creating_a_pipeline() {
    let Some(ctx) = context("a_warmed_light_set_is_reached_without_creating_a_pipeline") else {
        return;
    };
    let base = procedural::forward_demo(0.0);
    let mut with = base.clone();
    with.lights.push(spot());
    let mut lit = LitRenderer::with_options(&ctx, base, FIF, options()).unwrap();
    let mut made = Vec::new();
    let (got, _) = run(&ctx, &mut lit, 4, |n, lit| {
        if n == 1 {
            // Off the render thread, as a game would at load time.
            let job = lit.pipeline_warmup(&with.lights, &lit.scene.materials);
            std::thread::spawn(job).join().unwrap().unwrap();
            made.push(ctx.cached_pipelines());
        }
        if n == 2 {
            lit.scene.lights.push(spot());
        }
        if n == 3 {
            made.push(ctx.cached_pipelines());
        }
    });
    assert_eq!(
        made[0], made[1],
        "the frame that added the light made no pipeline"
    );
    let mut from_start = LitRenderer::with_options(&ctx, with, FIF, options()).unwrap();
    let (want, _) = run(&ctx, &mut from_start, 4, |_, _| {});
    assert_eq!(got, want);
    drop((lit, from_start));
    assert_clean(&ctx);
}

/// A shadow-casting light removed mid-run: its cached shadow map outlives it by
/// `PERSISTENT_KEEP_FRAMES` frames, then the graph frees it (nothing keeps a map for a light
/// that is gone), and the frame equals that of the scene without the light.
#[test]
fn a_light_removed_mid_run_frees_its_shadow_map() {
    use texmap::graph::PERSISTENT_KEEP_FRAMES;
    let Some(ctx) = context("a_light_removed_mid_run_frees_its_shadow_map") else {
        return;
    };
    let base = procedural::forward_demo(0.0);
    let mut with = base.clone();
    with.lights.push(spot());
    let mut without = LitRenderer::with_options(&ctx, base.clone(), FIF, options()).unwrap();
    let (want, _) = run(&ctx, &mut without, 3, |_, _| {});
    let mut lit = LitRenderer::with_options(&ctx, with, FIF, options()).unwrap();
    let frames = PERSISTENT_KEEP_FRAMES as u32 + 6;
    let (got, _, counts) = run_counted(&ctx, &mut lit, frames, |n, lit| {
        if n == 2 {
            lit.scene.lights.pop();
        }
    });
    assert_eq!(got, want, "the removed light is gone");
    let (maps_before, held_before) = counts[1];
    let (maps_after, held_after) = *counts.last().unwrap();
    assert_eq!(
        maps_after + 1,
        maps_before,
        "the spot's map is let go: {counts:?}"
    );
    assert_eq!(held_after + 1, held_before, "and its image freed: {counts:?}");
    // Kept through the PERSISTENT_KEEP_FRAMES frames (2..) that do not declare it, freed in the
    // next one.
    let k = 1 + PERSISTENT_KEEP_FRAMES as usize;
    assert_eq!(counts[k].0, maps_before, "{counts:?}");
    assert_eq!(counts[k + 1].0, maps_after, "{counts:?}");
    drop((without, lit));
    assert_clean(&ctx);
}

#[test]
fn a_mesh_removed_mid_run_is_gone_and_its_memory_freed() {
    let Some(ctx) = context("a_mesh_removed_mid_run_is_gone_and_its_memory_freed") else {
        return;
    };
    let base = procedural::forward_demo(0.0);
    let mut with = base.clone();
    let torus = with.meshes.len();
    with.meshes.push(procedural::torus(0.6, 0.2, 48, 16));
    let material = with.objects[1].material;
    with.objects.push(texmap::scene::Object {
        name: "torus".into(),
        mesh: torus,
        material,
        transform: Mat4::from_translation(Vec3::new(-1.5, 0.8, 1.8)),
        ..with.objects[1].clone()
    });

    let mut never = LitRenderer::with_options(&ctx, base, FIF, options()).unwrap();
    let (want, _) = run(&ctx, &mut never, 4, |_, _| {});
    drop(never);
    ctx.wait_idle().unwrap();

    let mut lit = LitRenderer::with_options(&ctx, with, FIF, options()).unwrap();
    let vertex_buffers = |ctx: &Context| {
        ctx.live_allocations()
            .iter()
            .filter(|a| a.contains("scene vertices"))
            .count()
    };
    let mut during = 0;
    let (shown, _) = run(&ctx, &mut lit, 4, |n, lit| {
        if n == 2 {
            lit.scene.objects.pop();
            lit.scene.meshes.pop();
        }
        if n == 3 {
            // Frame 2 freed the mesh's range of the shared buffers (reused once the frames that
            // read it complete); the buffers themselves stay, one of each.
            during = vertex_buffers(&ctx);
        }
    });
    ctx.wait_idle().unwrap();
    assert_eq!(shown, want, "the removed mesh is gone from the next frame");
    assert_eq!(during, 1, "one vertex buffer: nothing is re-uploaded or leaked");
    assert_eq!(vertex_buffers(&ctx), 1);
    drop(lit);
    assert_clean(&ctx);
}

/// What [`add_textured_sphere`] adds: a sphere mesh of this many vertices and indices, and a
/// 64x64 RGBA8 texture.
const SPHERE: (u32, u32) = (24, 12);

/// What [`add_textured_sphere`] added, by id.
struct Sphere {
    mesh: texmap::scene::MeshId,
    image: texmap::scene::ImageId,
    sampler: texmap::scene::SamplerId,
    material: texmap::scene::MaterialId,
    object: texmap::scene::ObjectId,
}

/// Adds a sphere at `x` with a new mesh, a new image, a new sampler and a new material
/// (textured), at the end of each list.
fn add_textured_sphere_at(s: &mut Scene, x: f32) -> Sphere {
    use texmap::scene::{Material, SamplerInfo};
    let mesh = s.add_mesh(procedural::uv_sphere(0.4, SPHERE.0, SPHERE.1));
    let image = s.add_image(procedural::checker_texture(
        64,
        4,
        [230, 200, 40, 255],
        [40, 60, 200, 255],
    ));
    let sampler = s.add_sampler(SamplerInfo::default());
    let material = s.add_material(Material {
        base_color_texture: s.texture(image, sampler),
        ..Material::color("edit", Vec3::ONE, 0.4)
    });
    let object = s.add_object(
        "edit sphere",
        mesh,
        material,
        Mat4::from_translation(Vec3::new(x, 1.6, 0.5)),
    );
    Sphere {
        mesh,
        image,
        sampler,
        material,
        object,
    }
}

fn add_textured_sphere(s: &mut Scene) -> Sphere {
    add_textured_sphere_at(s, 0.5)
}

#[test]
fn edits_upload_only_what_they_made_new_and_equal_a_fresh_upload() {
    let Some(ctx) = context("edits_upload_only_what_they_made_new_and_equal_a_fresh_upload") else {
        return;
    };
    let base = procedural::forward_demo(0.0);
    let mut lit = LitRenderer::with_options(&ctx, base.clone(), FIF, options()).unwrap();
    let mut uploads = Vec::new();
    let vertex_size = std::mem::size_of::<texmap::scene::Vertex>() as u64;
    let replaced = base.objects[0].mesh;
    let (got, _) = run(&ctx, &mut lit, 7, |n, lit| {
        // Each frame's update synchronised the previous frame's edit.
        if n > 0 {
            uploads.push(lit.last_upload());
        }
        match n {
            1 => drop(add_textured_sphere(&mut lit.scene)),
            // A mesh replaced in its slot (same index, new data).
            2 => lit.scene.meshes[replaced] = procedural::torus(0.5, 0.2, 24, 12),
            // A material edited in place.
            3 => lit.scene.materials[0].base_color = glam::Vec4::new(0.9, 0.2, 0.1, 1.0),
            // Two meshes trade places (the objects keep their indices: they draw the other one).
            4 => lit.scene.meshes.swap(0, 1),
            _ => {}
        }
    });
    uploads.push(lit.last_upload());
    let sphere = procedural::uv_sphere(0.4, SPHERE.0, SPHERE.1);
    let sphere_bytes = sphere.vertices.len() as u64 * vertex_size + sphere.indices.len() as u64 * 4;
    let torus = procedural::torus(0.5, 0.2, 24, 12);
    let torus_bytes = torus.vertices.len() as u64 * vertex_size + torus.indices.len() as u64 * 4;
    // uploads[k]: what frame k + 1 synchronised (the edit made before it).
    assert_eq!(
        uploads[0],
        Default::default(),
        "no edit, no upload: {:?}",
        uploads[0]
    );
    let add = uploads[1];
    assert_eq!((add.meshes, add.mesh_bytes), (1, sphere_bytes), "{add:?}");
    assert_eq!((add.textures, add.texture_bytes), (1, 64 * 64 * 4), "{add:?}");
    assert!(add.material_bytes > 0, "a material was added: {add:?}");
    let swap = uploads[2];
    assert_eq!(
        (swap.meshes, swap.mesh_bytes, swap.meshes_freed),
        (1, torus_bytes, 1),
        "{swap:?}"
    );
    assert_eq!((swap.textures, swap.material_bytes), (0, 0), "{swap:?}");
    let tint = uploads[3];
    assert_eq!((tint.meshes, tint.textures), (0, 0), "{tint:?}");
    assert!(tint.material_bytes > 0, "the edited material is seen: {tint:?}");
    assert_eq!(
        uploads[4],
        Default::default(),
        "a reorder uploads nothing: {:?}",
        uploads[4]
    );
    assert_eq!(uploads[5], Default::default(), "{:?}", uploads[5]);

    // The same scene uploaded at once.
    let edited = lit.scene.clone();
    let mut fresh = LitRenderer::with_options(&ctx, edited, FIF, options()).unwrap();
    let (want, _) = run(&ctx, &mut fresh, 2, |_, _| {});
    let mut unedited = LitRenderer::with_options(&ctx, base, FIF, options()).unwrap();
    let (before, _) = run(&ctx, &mut unedited, 2, |_, _| {});
    assert_ne!(before, want, "the edits change the image");
    assert_eq!(
        got, want,
        "the incrementally edited scene renders as a fresh upload of it"
    );
    drop((lit, fresh, unedited));
    assert_clean(&ctx);
}

/// With an upload budget, textures a scene gains are uploaded a few per frame (drawn with their
/// slots' defaults meanwhile), and once all are resident the frame equals a fresh upload.
#[test]
fn an_upload_budget_spreads_new_textures_over_frames_and_converges_to_a_fresh_upload() {
    let Some(ctx) =
        context("an_upload_budget_spreads_new_textures_over_frames_and_converges_to_a_fresh_upload")
    else {
        return;
    };
    let mut lit = LitRenderer::with_options(&ctx, procedural::forward_demo(0.0), FIF, options()).unwrap();
    // Room for one of the spheres' 64x64 RGBA8 textures (16 KiB) per frame.
    lit.upload_budget = Some(20 * 1024);
    let mut uploads = Vec::new();
    let (got, _) = run(&ctx, &mut lit, 7, |n, lit| {
        if n > 0 {
            uploads.push(lit.last_upload());
        }
        if n == 1 {
            for i in 0..4 {
                add_textured_sphere_at(&mut lit.scene, -1.5 + i as f32);
            }
        }
    });
    uploads.push(lit.last_upload());
    // uploads[k]: what frame k + 1 synchronised.
    let per_frame: Vec<(usize, usize, usize)> = uploads
        .iter()
        .map(|u| (u.meshes, u.textures, u.textures_pending))
        .collect();
    assert_eq!(
        per_frame[..6],
        [(0, 0, 0), (4, 1, 3), (0, 1, 2), (0, 1, 1), (0, 1, 0), (0, 0, 0)],
        "(meshes, textures, pending) per frame: {uploads:?}"
    );
    let mut fresh = LitRenderer::with_options(&ctx, lit.scene.clone(), FIF, options()).unwrap();
    let (want, _) = run(&ctx, &mut fresh, 2, |_, _| {});
    assert_eq!(got, want, "converged to the fresh upload's image");
    drop((lit, fresh));
    assert_clean(&ctx);
}

/// Elements removed by id, not the last of their lists: the ids of those after them still name
/// them, the references are renumbered, the image equals a scene that never had the removed
/// ones, and a removal that would leave a reference dangling is refused with the users named.
#[test]
fn removal_by_id_in_any_order_renumbers_references_and_equals_a_scene_without_them() {
    let Some(ctx) =
        context("removal_by_id_in_any_order_renumbers_references_and_equals_a_scene_without_them")
    else {
        return;
    };
    let base = procedural::forward_demo(0.0);
    let mut only_b = base.clone();
    add_textured_sphere_at(&mut only_b, -0.8);
    let mut never = LitRenderer::with_options(&ctx, only_b, FIF, options()).unwrap();
    let (want, _) = run(&ctx, &mut never, 2, |_, _| {});

    let mut both = base;
    let a = add_textured_sphere_at(&mut both, 0.8);
    let b = add_textured_sphere_at(&mut both, -0.8);
    let b_mesh = both.mesh_index(b.mesh).unwrap();
    // A mesh, a material, an image and a sampler still in use are not removed.
    for err in [
        both.remove_mesh(a.mesh).err(),
        both.remove_material(a.material).err(),
        both.remove_image(a.image).err(),
        both.remove_sampler(a.sampler).err(),
    ] {
        let text = err.expect("refused while in use").to_string();
        assert!(text.contains("still used by") && text.contains("edit"), "{text}");
    }
    let mut lit = LitRenderer::with_options(&ctx, both, FIF, options()).unwrap();
    let (got, _) = run(&ctx, &mut lit, 4, |n, lit| {
        if n == 2 {
            let s = &mut lit.scene;
            s.remove_object(a.object).unwrap();
            s.remove_material(a.material).unwrap();
            s.remove_image(a.image).unwrap();
            s.remove_sampler(a.sampler).unwrap();
            s.remove_mesh(a.mesh).unwrap();
        }
    });
    let twice = lit
        .scene
        .remove_object(a.object)
        .expect_err("a removed id cannot be removed again");
    assert!(twice.to_string().contains("not in the scene"), "{twice}");
    let s = &lit.scene;
    assert_eq!(s.mesh_index(a.mesh), None, "a removed id names nothing");
    assert_eq!(s.mesh_index(b.mesh), Some(b_mesh - 1), "b's mesh moved down one");
    let o = s.object(b.object).expect("b's object is still there");
    assert_eq!(o.mesh, b_mesh - 1, "and its object follows it");
    assert_eq!(Some(o.material), s.material_index(b.material));
    let tex = s.material(b.material).unwrap().base_color_texture.unwrap();
    assert_eq!(
        (Some(tex.image), Some(tex.sampler)),
        (s.image_index(b.image), s.sampler_index(b.sampler))
    );
    assert_eq!(
        got, want,
        "the scene without the first sphere renders as one that never had it"
    );
    drop((never, lit));
    assert_clean(&ctx);
}

#[test]
fn a_thousand_add_remove_cycles_leave_gpu_memory_where_the_first_left_it() {
    let Some(ctx) = context("a_thousand_add_remove_cycles_leave_gpu_memory_where_the_first_left_it") else {
        return;
    };
    let base = procedural::forward_demo(0.0);
    let mut gpu = texmap::scene::GpuScene::upload(&ctx, &base).unwrap();
    // (The edits truncate the lists: a clone of the scene would be new data throughout.)
    let mut scene = base;
    let lens = |s: &Scene| {
        [
            s.meshes.len(),
            s.images.len(),
            s.samplers.len(),
            s.materials.len(),
            s.objects.len(),
        ]
    };
    let before = lens(&scene);
    let mut after_first = None;
    for cycle in 0..1000 {
        add_textured_sphere(&mut scene);
        let up = gpu.sync(&ctx, &scene).unwrap();
        assert_eq!((up.meshes, up.textures), (1, 1), "cycle {cycle}: {up:?}");
        scene.meshes.truncate(before[0]);
        scene.images.truncate(before[1]);
        scene.samplers.truncate(before[2]);
        scene.materials.truncate(before[3]);
        scene.objects.truncate(before[4]);
        let down = gpu.sync(&ctx, &scene).unwrap();
        assert_eq!(
            (down.meshes_freed, down.textures_freed),
            (1, 1),
            "cycle {cycle}: {down:?}"
        );
        // As a frame loop does, the host waits for the GPU before it runs further ahead (without
        // it the freed ranges are not yet reusable when the next sphere comes, and the buffers
        // grow, by half each time, until frees complete: measured 2.2x in 1000 cycles).
        ctx.wait_idle().unwrap();
        if cycle == 0 {
            after_first = Some(ctx.memory_in_use());
        }
    }
    ctx.wait_idle().unwrap();
    let (first, last) = (after_first.unwrap(), ctx.memory_in_use());
    assert_eq!(
        last.2, first.2,
        "live allocations after 1000 cycles against after the first"
    );
    // Bytes within 1% (the allocator's alignment padding depends on where an allocation lands).
    for (what, a, b) in [
        ("allocated bytes", last.0, first.0),
        ("memory blocks", last.1, first.1),
    ] {
        assert!(
            (a as f64 - b as f64).abs() <= b as f64 * 0.01,
            "{what}: {a} after 1000 cycles, {b} after the first"
        );
    }
    drop(gpu);
    assert_clean(&ctx);
}

#[test]
fn two_views_share_the_shadow_maps_and_equal_their_single_view_renders() {
    let Some(ctx) = context("two_views_share_the_shadow_maps_and_equal_their_single_view_renders") else {
        return;
    };
    let scene: Scene = procedural::shadow_demo(procedural::ShadowLight::Spot);
    let second = View {
        camera: Camera {
            eye: Vec3::new(-6.0, 5.0, 4.0),
            ..scene.camera
        },
        extent: vk::Extent2D {
            width: 120,
            height: 120,
        },
    };
    // Single-view renders of each camera.
    let single = |camera: Camera, extent: vk::Extent2D| {
        let mut s = scene.clone();
        s.camera = camera;
        texmap::passes::lit::render_rgba8_with(&ctx, s, extent, 3, options()).unwrap()
    };
    let want_main = single(scene.camera, EXTENT);
    let want_second = single(second.camera, second.extent);
    assert_ne!(
        single(second.camera, EXTENT),
        want_main,
        "the second camera sees something else"
    );

    let mut lit = LitRenderer::with_options(&ctx, scene.clone(), FIF, options()).unwrap();
    let main_rb: Vec<Readback> = (0..FIF)
        .map(|i| Readback::new(&ctx, &format!("main {i}"), DISPLAY_FORMAT, EXTENT).unwrap())
        .collect();
    let second_rb: Vec<Readback> = (0..FIF)
        .map(|i| Readback::new(&ctx, &format!("second {i}"), DISPLAY_FORMAT, second.extent).unwrap())
        .collect();
    let mut ring = FrameRing::new(&ctx, FIF, 64).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let (mut last, mut plans) = (0, Vec::new());
    for _ in 0..3 {
        ring.record(|frame| {
            lit.update(frame.slot, EXTENT)?;
            lit.update_views(frame.slot, &[second])?;
            let mut g = RenderGraph::new(&mut state);
            let maps = lit.shadow_maps(&mut g, frame.slot)?;
            let cubes = lit.captures(&mut g, frame.slot, &maps);
            let a = lit.lighting(&mut g, frame.slot, EXTENT, &maps, &cubes);
            let b = lit.lighting_view(&mut g, frame.slot, 0, &maps, &cubes).unwrap();
            let a = lit.display(&mut g, a, EXTENT);
            let b = lit.display(&mut g, b, second.extent);
            main_rb[frame.slot].add(&mut g, a);
            second_rb[frame.slot].add(&mut g, b);
            last = frame.slot;
            let compiled = g.compile()?;
            plans.push(compiled.plan().to_text());
            compiled.execute(frame, &mut resources)
        })
        .unwrap();
    }
    ring.finish().unwrap();
    // One shadow pass for both views in the first frame; the map is cached afterwards.
    assert_eq!(
        count(&plans[0], "shadow "),
        1,
        "one shadow pass for both views:\n{}",
        plans[0]
    );
    assert_eq!(count(&plans[2], "shadow "), 0, "the map is cached:\n{}", plans[2]);
    assert_eq!(main_rb[last].rgba8().unwrap(), want_main, "main view");
    assert_eq!(second_rb[last].rgba8().unwrap(), want_second, "second view");
    drop(lit);
    assert_clean(&ctx);
}

/// The accumulation renderer's sub-frame contract and camera: without progressive display a
/// camera set mid-image takes effect at the next image; with it the image restarts at once, a
/// completed image is held (shown again without rendering), and the held frame shows exactly
/// the completed image.
#[test]
fn accumulation_camera_is_set_per_image_and_progressive_display_holds_the_converged_image() {
    use texmap::effects::renderer::AccumRenderer;
    use texmap::effects::AccumSettings;
    let Some(ctx) =
        context("accumulation_camera_is_set_per_image_and_progressive_display_holds_the_converged_image")
    else {
        return;
    };
    const N: u32 = 4;
    let settings = AccumSettings {
        samples: N,
        ..Default::default()
    };
    let scene = procedural::forward_demo(0.0);
    let moved = Camera {
        eye: scene.camera.eye + Vec3::new(1.0, 0.5, 0.0),
        ..scene.camera
    };
    let mut r = AccumRenderer::new(
        &ctx,
        scene.clone(),
        FIF,
        options(),
        settings.clone(),
        EXTENT,
        false,
    )
    .unwrap();
    let subs: Vec<(u64, u32)> = (0..2)
        .map(|_| r.next_subframe())
        .map(|s| (s.image(), s.index()))
        .collect();
    assert_eq!(subs, [(0, 0), (0, 1)]);
    r.set_camera(moved);
    assert_eq!(
        r.camera(),
        scene.camera,
        "mid-image: the camera waits for the next image"
    );
    let rest: Vec<(u64, u32)> = (0..3)
        .map(|_| r.next_subframe())
        .map(|s| (s.image(), s.index()))
        .collect();
    assert_eq!(rest, [(0, 2), (0, 3), (1, 0)]);
    assert_eq!(r.camera(), moved, "image 1 starts with the new camera");

    // Progressive: running averages, then holds, and a camera move restarts at once.
    let mut p = AccumRenderer::new(&ctx, scene, FIF, options(), settings, EXTENT, false).unwrap();
    p.set_progressive(true);
    let readbacks: Vec<Readback> = (0..FIF)
        .map(|i| Readback::new(&ctx, &format!("accum readback {i}"), DISPLAY_FORMAT, EXTENT).unwrap())
        .collect();
    let mut ring = FrameRing::new(&ctx, FIF, 64).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let mut images = Vec::new();
    let mut kinds = Vec::new();
    for n in 0..(N + 3) {
        if n == N + 2 {
            p.set_camera(moved);
        }
        let sub = p.next_subframe();
        kinds.push((sub.image(), sub.index(), sub.holds()));
        let mut shown = None;
        ring.record(|frame| {
            p.update(frame.slot, EXTENT, sub)?;
            let mut g = RenderGraph::new(&mut state);
            let d = p
                .frame(&mut g, frame.slot, EXTENT, sub)?
                .expect("progressive: every frame shows");
            readbacks[frame.slot].add(&mut g, d);
            shown = Some(frame.slot);
            g.compile()?.execute(frame, &mut resources)
        })
        .unwrap();
        ring.finish().unwrap();
        images.push(readbacks[shown.unwrap()].rgba8().unwrap());
    }
    assert_eq!(
        kinds,
        [
            (0, 0, false),
            (0, 1, false),
            (0, 2, false),
            (0, 3, false),
            (0, 3, true),
            (0, 3, true),
            (1, 0, false)
        ]
    );
    let last = N as usize - 1;
    assert_eq!(
        images[last + 1],
        images[last],
        "the held frame is the completed image"
    );
    assert_eq!(images[last + 2], images[last]);
    assert_ne!(images[last + 3], images[last], "a camera move restarts the image");
    drop((r, p));
    assert_clean(&ctx);
}

/// A mirror added mid-run gets its probe from the next frame (the frame equals a renderer that
/// had it from the start); removed again, the reflection passes go and the frame equals the
/// scene without it.
#[test]
fn a_mirror_added_mid_run_gets_its_probe() {
    use texmap::passes::reflect::{mirrors, ReflectionSettings};
    let Some(ctx) = context("a_mirror_added_mid_run_gets_its_probe") else {
        return;
    };
    let options = LitOptions {
        reflections: Some(ReflectionSettings {
            face_size: 32,
            ..Default::default()
        }),
        ..options()
    };
    let full = procedural::reflection_demo(0.0, false);
    let m = mirrors(&full);
    assert_eq!(m.len(), 1);
    let mut base = full.clone();
    let mirror = base.objects.remove(m[0]);
    let mut with = base.clone();
    with.objects.push(mirror.clone());

    let mut from_start = LitRenderer::with_options(&ctx, with, FIF, options).unwrap();
    let (want, _) = run(&ctx, &mut from_start, 4, |_, _| {});
    let mut without = LitRenderer::with_options(&ctx, base.clone(), FIF, options).unwrap();
    let (plain, _) = run(&ctx, &mut without, 4, |_, _| {});
    assert_ne!(want, plain, "the mirror shows");

    let mut lit = LitRenderer::with_options(&ctx, base, FIF, options).unwrap();
    assert!(lit.reflections().is_none(), "no mirror, no reflection passes");
    let (added, plans) = run(&ctx, &mut lit, 4, |n, lit| {
        if n == 2 {
            lit.scene.objects.push(mirror.clone());
        }
    });
    assert_eq!(added, want, "the added mirror reflects as if it had been there");
    // Captured in the frame the mirror appears, then cached (the default policy: nothing moves).
    assert_eq!(count(&plans[1], "capture"), 0);
    assert!(count(&plans[2], "capture") > 0, "{}", plans[2]);
    assert_eq!(count(&plans[3], "capture"), 0, "{}", plans[3]);
    let (removed, _) = run(&ctx, &mut lit, 3, |n, lit| {
        if n == 0 {
            lit.scene.objects.pop();
        }
    });
    assert!(lit.reflections().is_none(), "the last mirror gone, its passes go");
    assert_eq!(removed, plain);
    drop((from_start, without, lit));
    assert_clean(&ctx);
}

/// A second view placed into the first (`passes::compose`): a minimap at its own size in the
/// top-right corner holds exactly the second view's pixels, a half-size inset in the top-left
/// keeps its mean colour, and every other pixel is the first view's.
#[test]
fn a_second_view_is_placed_into_the_first() {
    use texmap::passes::compose::{place, Rect};
    let Some(ctx) = context("a_second_view_is_placed_into_the_first") else {
        return;
    };
    let scene: Scene = procedural::shadow_demo(procedural::ShadowLight::Spot);
    let inset = View {
        camera: Camera {
            eye: Vec3::new(-6.0, 5.0, 4.0),
            ..scene.camera
        },
        extent: vk::Extent2D {
            width: 64,
            height: 48,
        },
    };
    let single = |camera: Camera, extent: vk::Extent2D| {
        let mut s = scene.clone();
        s.camera = camera;
        texmap::passes::lit::render_rgba8_with(&ctx, s, extent, 3, options()).unwrap()
    };
    let want_main = single(scene.camera, EXTENT);
    let want_inset = single(inset.camera, inset.extent);
    let corner = Rect::top_right(EXTENT, inset.extent, 4);
    let small = Rect {
        x: 0,
        y: 0,
        width: 32,
        height: 24,
    };
    let mut lit = LitRenderer::with_options(&ctx, scene.clone(), FIF, options()).unwrap();
    let rb: Vec<Readback> = (0..FIF)
        .map(|i| Readback::new(&ctx, &format!("composed {i}"), DISPLAY_FORMAT, EXTENT).unwrap())
        .collect();
    let mut ring = FrameRing::new(&ctx, FIF, 64).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let mut last = 0;
    for _ in 0..3 {
        ring.record(|frame| {
            lit.update(frame.slot, EXTENT)?;
            lit.update_views(frame.slot, &[inset])?;
            let mut g = RenderGraph::new(&mut state);
            let maps = lit.shadow_maps(&mut g, frame.slot)?;
            let cubes = lit.captures(&mut g, frame.slot, &maps);
            let a = lit.lighting(&mut g, frame.slot, EXTENT, &maps, &cubes);
            let b = lit.lighting_view(&mut g, frame.slot, 0, &maps, &cubes).unwrap();
            let a = lit.display(&mut g, a, EXTENT);
            let b = lit.display(&mut g, b, inset.extent);
            let c = place(&mut g, b, inset.extent, a, EXTENT, corner)?;
            let d = place(&mut g, b, inset.extent, c, EXTENT, small)?;
            // Errors name the problem.
            let outside = Rect { x: 150, ..corner };
            assert!(place(&mut g, b, inset.extent, d, EXTENT, outside)
                .unwrap_err()
                .to_string()
                .contains("outside the 160x90 target"));
            assert!(place(&mut g, d, EXTENT, d, EXTENT, small).is_err());
            rb[frame.slot].add(&mut g, d);
            last = frame.slot;
            g.compile()?.execute(frame, &mut resources)
        })
        .unwrap();
    }
    ring.finish().unwrap();
    let got = rb[last].rgba8().unwrap();
    let inside = |r: Rect, x: u32, y: u32| x >= r.x && x < r.x + r.width && y >= r.y && y < r.y + r.height;
    let px = |img: &[u8], w: u32, x: u32, y: u32| {
        let i = 4 * (y * w + x) as usize;
        [img[i], img[i + 1], img[i + 2]]
    };
    let (mut outside_diff, mut corner_diff) = (0, 0);
    for y in 0..EXTENT.height {
        for x in 0..EXTENT.width {
            let g = px(&got, EXTENT.width, x, y);
            if inside(corner, x, y) {
                let w = px(&want_inset, inset.extent.width, x - corner.x, y - corner.y);
                corner_diff += (g != w) as u32;
            } else if !inside(small, x, y) {
                outside_diff += (g != px(&want_main, EXTENT.width, x, y)) as u32;
            }
        }
    }
    assert_eq!(
        corner_diff, 0,
        "the minimap at its own size is the second view's pixels"
    );
    assert_eq!(outside_diff, 0, "the rest is the first view's pixels");
    // The half-size inset: its mean linear colour is the second view's (a linear blit of an
    // sRGB image filters in linear light).
    let decode = |c: u8| {
        let c = c as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let mean = |img: &[u8], w: u32, r: Rect| {
        let mut m = [0.0f64; 3];
        for y in r.y..r.y + r.height {
            for x in r.x..r.x + r.width {
                let p = px(img, w, x, y);
                for k in 0..3 {
                    m[k] += decode(p[k]) / (r.width * r.height) as f64;
                }
            }
        }
        m
    };
    let all = Rect {
        x: 0,
        y: 0,
        width: inset.extent.width,
        height: inset.extent.height,
    };
    let (m_small, m_inset) = (
        mean(&got, EXTENT.width, small),
        mean(&want_inset, inset.extent.width, all),
    );
    for k in 0..3 {
        assert!(
            (m_small[k] - m_inset[k]).abs() <= 0.02 * m_inset[k].max(0.05),
            "channel {k}: inset mean {:.4}, the view's {:.4}",
            m_small[k],
            m_inset[k]
        );
    }
    drop(lit);
    assert_clean(&ctx);
}
