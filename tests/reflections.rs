//! Reflection mapping against the CPU mirror ray tracer (lavapipe, validation on): face
//! orientation in a room of six colours (a swapped face must fail), six passes against one
//! layered pass, the sphere map's angular error against the cube's by angle from the view axis,
//! the error growth as a wall approaches the probe (and box projection), the missing
//! self-reflection of a concave mirror, and which passes exist when.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use glam::{Mat4, Quat, Vec3, Vec4};

use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::forward::{ViewMode, HDR_FORMAT};
use texmap::passes::lit::{LitOptions, LitRenderer, Shaded};
use texmap::passes::readback::Readback;
use texmap::passes::reflect::{Environment, Lookup, ReflectionSettings, UpdatePolicy};
use texmap::passes::shadow::CubeMode;
use texmap::reference::{camera_ray, mirror_reference, Bvh};
use texmap::scene::procedural::{cuboid, mirror_material, plane, torus, uv_sphere};
use texmap::scene::{Camera, Material, Scene};
use texmap::vk::{Context, FrameRing};

const L: f32 = 4.0;
const WALLS: [(Vec3, Vec3); 6] = [
    (Vec3::X, Vec3::new(1.0, 0.1, 0.1)),
    (Vec3::NEG_X, Vec3::new(0.1, 1.0, 0.1)),
    (Vec3::Y, Vec3::new(0.1, 0.1, 1.0)),
    (Vec3::NEG_Y, Vec3::new(1.0, 1.0, 0.1)),
    (Vec3::Z, Vec3::new(0.1, 1.0, 1.0)),
    (Vec3::NEG_Z, Vec3::new(1.0, 0.1, 1.0)),
];

/// A closed room [−L, L]³ whose six walls (facing inward) have six distinct colours.
fn room() -> Scene {
    let mut s = Scene::default();
    let wall = s.add_mesh(plane(2.0 * L, 1));
    for (i, (side, color)) in WALLS.iter().enumerate() {
        let m = s.add_material(Material {
            base_color: color.extend(1.0),
            ..Material::color(&format!("wall {i}"), *color, 0.9)
        });
        // The plane faces +Y; turn it to face the room's inside (−side) and move it out to side.
        let t = Mat4::from_translation(*side * L) * Mat4::from_quat(Quat::from_rotation_arc(Vec3::Y, -*side));
        s.add_object(&format!("wall {i}"), wall, m, t);
    }
    s
}

fn add_mirror_sphere(s: &mut Scene, center: Vec3, radius: f32) -> usize {
    let mesh = s.add_mesh(uv_sphere(radius, 96, 48));
    let m = s.add_material(Material {
        base_color: Vec4::ONE,
        ..mirror_material("mirror", Vec3::ONE)
    });
    s.add_object("mirror sphere", mesh, m, Mat4::from_translation(center));
    s.objects.len() - 1
}

fn look(eye: Vec3, target: Vec3, fov: f32) -> Camera {
    Camera {
        eye,
        target,
        up: Vec3::Y,
        fov_y: fov.to_radians(),
        near: 0.05,
        far: 50.0,
    }
}

fn settings(mode: CubeMode, lookup: Lookup) -> ReflectionSettings {
    ReflectionSettings {
        mode,
        lookup,
        ..Default::default()
    }
}

/// Renders `frames` frames and returns the last frame's linear image and every frame's plan.
#[allow(clippy::too_many_arguments)]
fn render(
    ctx: &Context,
    scene: Scene,
    size: u32,
    view: ViewMode,
    reflections: ReflectionSettings,
    environment: Option<Environment>,
    frames: u32,
    mut between: impl FnMut(u32, &mut Scene),
) -> (Vec<f32>, Vec<String>) {
    let extent = vk::Extent2D {
        width: size,
        height: size,
    };
    let options = LitOptions {
        shadows: None,
        view,
        reflections: Some(reflections),
        ..Default::default()
    };
    let mut lit = LitRenderer::with_environment(ctx, scene, 2, options, environment).unwrap();
    let mut ring = FrameRing::new(ctx, 2, 16).unwrap();
    let readbacks = [
        Readback::new(ctx, "hdr 0", HDR_FORMAT, extent).unwrap(),
        Readback::new(ctx, "hdr 1", HDR_FORMAT, extent).unwrap(),
    ];
    let mut state = GraphState::new();
    let mut res = GraphResources::new(ctx);
    let mut plans = Vec::new();
    let mut last = 0;
    for f in 0..frames {
        between(f, &mut lit.scene);
        ring.record(|frame| {
            lit.update(frame.slot, extent)?;
            let mut g = RenderGraph::new(&mut state);
            let Shaded::Hdr(hdr) = lit.shaded(&mut g, frame.slot, extent)? else {
                unreachable!()
            };
            readbacks[frame.slot].add(&mut g, hdr);
            let compiled = g.compile()?;
            plans.push(compiled.plan().to_text());
            last = frame.slot;
            compiled.execute(frame, &mut res)
        })
        .unwrap();
    }
    ring.finish().unwrap();
    let px = readbacks[last].rgba_f32().unwrap();
    assert!(px.iter().all(|v| v.is_finite()), "NaN in the image");
    (px, plans)
}

fn rgb(px: &[f32], i: usize) -> Vec3 {
    Vec3::new(px[i * 4], px[i * 4 + 1], px[i * 4 + 2])
}

/// The wall whose colour is nearest.
fn wall_of(c: Vec3) -> usize {
    (0..6)
        .min_by(|&a, &b| (WALLS[a].1 - c).length().total_cmp(&(WALLS[b].1 - c).length()))
        .unwrap()
}

/// Distance from a point on a wall to that wall's nearest edge.
fn edge_distance(p: Vec3) -> f32 {
    let a = p.abs();
    // The wall is the largest coordinate; the other two are in-plane.
    let mut v = [a.x, a.y, a.z];
    v.sort_by(f32::total_cmp);
    L - v[1]
}

/// The wall a ray from `o` (inside the room) along `d` leaves through.
fn exit_wall(o: Vec3, d: Vec3) -> usize {
    let t = |c: f32, v: f32| {
        if v.abs() < 1e-9 {
            f32::MAX
        } else {
            ((L * v.signum()) - c) / v
        }
    };
    let ts = [t(o.x, d.x), t(o.y, d.y), t(o.z, d.z)];
    let axis = (0..3).min_by(|&a, &b| ts[a].total_cmp(&ts[b])).unwrap();
    axis * 2 + usize::from(d[axis] < 0.0)
}

/// (wrong fraction, sphere pixels): sphere pixels whose wall colour differs from the reference.
/// Counted only where orientation alone decides: the true hit lies at least `band` from a wall
/// edge, and the ray from the probe `center` along the same reflection direction leaves through
/// the same wall (where it does not, parallax decides, which no cube orientation can fix).
/// With `parallax_too`, the second condition is dropped (the near-wall chart).
fn wall_mismatch(
    scene: &Scene,
    px: &[f32],
    size: u32,
    mirror: usize,
    center: Vec3,
    band: f32,
    parallax_too: bool,
) -> (f64, usize) {
    let bvh = Bvh::new(scene);
    let reference = mirror_reference(scene, &bvh, size, size, 1, &|_| Vec3::ZERO);
    let (mut bad, mut n) = (0usize, 0usize);
    for (i, r) in reference.iter().enumerate() {
        // Mirror pixels whose reflected ray ends on a wall (not back on the tessellated mirror).
        if r.path[0] != Some(mirror as u32) || r.bounces != 1 || r.path[1] == Some(mirror as u32) {
            continue;
        }
        let Some(end) = r.end else { continue };
        if edge_distance(end) < band {
            continue;
        }
        if !parallax_too {
            let (o, d) = camera_ray(&scene.camera, size, size, i as u32 % size, i as u32 / size);
            let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                continue;
            };
            let p = o + d * hit.t;
            if exit_wall(center, (end - p).normalize()) != wall_of(r.color) {
                continue;
            }
        }
        n += 1;
        if wall_of(rgb(px, i)) != wall_of(r.color) {
            bad += 1;
        }
    }
    (bad as f64 / n.max(1) as f64, n)
}

#[test]
fn cube_faces_reflect_the_right_walls() {
    let Some(ctx) = context("reflections_face_orientation") else {
        return;
    };
    let size = 128;
    let radius = 1.0;
    let mut scene = room();
    let mirror = add_mirror_sphere(&mut scene, Vec3::ZERO, radius);
    scene.camera = look(Vec3::new(0.8, 1.0, 3.2), Vec3::ZERO, 45.0);
    let run = |order: [u8; 6], mode: CubeMode| {
        let mut st = settings(mode, Lookup::Cube);
        st.face_order = order;
        let (px, _) = render(&ctx, scene.clone(), size, ViewMode::Unlit, st, None, 1, |_, _| {});
        px
    };
    let good = run([0, 1, 2, 3, 4, 5], CubeMode::Layered);
    let c = Vec3::ZERO;
    let (wrong, n) = wall_mismatch(&scene, &good, size, mirror, c, radius, false);
    let swapped = run([1, 0, 2, 3, 4, 5], CubeMode::Layered);
    let (wrong_swapped, _) = wall_mismatch(&scene, &swapped, size, mirror, c, radius, false);
    let flipped = run([0, 1, 3, 2, 4, 5], CubeMode::SixPasses);
    let (wrong_flipped, _) = wall_mismatch(&scene, &flipped, size, mirror, c, radius, false);
    eprintln!(
        "face orientation: {:.3}% of {n} sphere pixels show the wrong wall; +X/−X swapped {:.1}%, \
         +Y/−Y swapped {:.1}%",
        wrong * 100.0,
        wrong_swapped * 100.0,
        wrong_flipped * 100.0
    );
    assert!(n > 2000, "too few sphere pixels: {n}");
    assert!(
        wrong <= 0.005,
        "wrong wall in {:.3}% of the sphere",
        wrong * 100.0
    );
    assert!(wrong_swapped > 0.05, "a swapped face must fail: {wrong_swapped}");
    assert!(wrong_flipped > 0.05, "a swapped face must fail: {wrong_flipped}");
    assert_clean(&ctx);
}

#[test]
fn six_passes_and_layered_capture_are_bit_identical() {
    let Some(ctx) = context("reflections_six_vs_layered") else {
        return;
    };
    let mut scene = room();
    add_mirror_sphere(&mut scene, Vec3::new(0.3, -0.2, 0.1), 1.0);
    let m = scene.add_mesh(cuboid(Vec3::splat(0.6)));
    let mat = scene.add_material(Material::color("box", Vec3::new(0.8, 0.4, 0.2), 0.5));
    scene.add_object("box", m, mat, Mat4::from_translation(Vec3::new(2.0, -0.5, 0.5)));
    scene.camera = look(Vec3::new(0.8, 1.0, 3.2), Vec3::ZERO, 45.0);
    scene
        .lights
        .push(texmap::scene::Light::sun(Vec3::new(0.3, 1.0, 0.5), Vec3::ONE));
    for view in [ViewMode::Unlit, ViewMode::Lit] {
        let (six, _) = render(
            &ctx,
            scene.clone(),
            96,
            view,
            settings(CubeMode::SixPasses, Lookup::Cube),
            None,
            1,
            |_, _| {},
        );
        let (layered, _) = render(
            &ctx,
            scene.clone(),
            96,
            view,
            settings(CubeMode::Layered, Lookup::Cube),
            None,
            1,
            |_, _| {},
        );
        let differ = six
            .iter()
            .zip(&layered)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(
            differ, 0,
            "{view:?}: {differ} channels differ between six passes and layered"
        );
    }
    assert_clean(&ctx);
}

/// Per sphere pixel of a lone mirror sphere reflecting a direction-coded environment (colour =
/// r / 2 + ½): the decoded lookup direction, the analytic reflection r and the direction to the
/// eye v. Pixels where the analytic and the tessellated sphere may disagree (n·v < 0.02) are left
/// out.
fn decoded_directions(ctx: &Context, lookup: Lookup) -> Vec<(Vec3, Vec3, Vec3)> {
    let size = 160;
    let radius = 1.0;
    let mut scene = Scene::default();
    add_mirror_sphere(&mut scene, Vec3::ZERO, radius);
    scene.camera = look(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 34.0);
    let env = Environment::from_fn(ctx, "directions", 256, |d| d * 0.5 + Vec3::splat(0.5)).unwrap();
    // Equal texel budgets: a 128² sphere map and six 52² faces (16,384 and 16,224 texels).
    let st = ReflectionSettings {
        lookup,
        face_size: 52,
        sphere_size: 128,
        mips: false,
        ..Default::default()
    };
    let (px, _) = render(
        ctx,
        scene.clone(),
        size,
        ViewMode::Lit,
        st,
        Some(env),
        1,
        |_, _| {},
    );
    let mut out = Vec::new();
    for y in 0..size {
        for x in 0..size {
            let (o, d) = camera_ray(&scene.camera, size, size, x, y);
            let b = o.dot(d);
            let disc = b * b - (o.length_squared() - radius * radius);
            if disc <= 0.0 {
                continue;
            }
            let p = o + d * (-b - disc.sqrt());
            let n = p.normalize();
            let v = -d;
            if n.dot(v) < 0.02 {
                continue;
            }
            let r = 2.0 * v.dot(n) * n - v;
            let got = (rgb(&px, (y * size + x) as usize) * 2.0 - Vec3::ONE).normalize_or(Vec3::X);
            out.push((got, r, v));
        }
    }
    out
}

/// Mean of `err` per 30° bin of the angle between r and the direction to the eye.
fn bin_by_view_angle(samples: impl Iterator<Item = (f64, Vec3, Vec3)>) -> [(f64, usize); 6] {
    let mut bins = [(0.0f64, 0usize); 6];
    for (err, r, v) in samples {
        let theta = r.dot(v).clamp(-1.0, 1.0).acos().to_degrees();
        let k = ((theta / 30.0) as usize).min(5);
        bins[k].0 += err;
        bins[k].1 += 1;
    }
    for b in &mut bins {
        b.0 /= b.1.max(1) as f64;
    }
    bins
}

fn angle_deg(a: Vec3, b: Vec3) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees() as f64
}

#[test]
fn sphere_map_degrades_toward_its_singularity_and_the_cube_does_not() {
    let Some(ctx) = context("reflections_sphere_vs_cube") else {
        return;
    };
    let cube = decoded_directions(&ctx, Lookup::Cube);
    let sphere = decoded_directions(&ctx, Lookup::SphereMap);
    assert_eq!(cube.len(), sphere.len());
    // The cube against the analytic reflection (the tessellated sphere's normals included).
    let cube_err = bin_by_view_angle(cube.iter().map(|&(g, r, v)| (angle_deg(g, r), r, v)));
    let sphere_err = bin_by_view_angle(sphere.iter().map(|&(g, r, v)| (angle_deg(g, r), r, v)));
    let fmt = |b: &[(f64, usize); 6]| {
        b.iter()
            .enumerate()
            .map(|(k, (e, n))| format!("{}-{}°: {e:.3}° ({n})", k * 30, k * 30 + 30))
            .collect::<Vec<_>>()
            .join(", ")
    };
    eprintln!(
        "mean angular error against the analytic reflection by angle(r, v), equal texel budgets:\n  cube        {}\n  sphere map  {}",
        fmt(&cube_err),
        fmt(&sphere_err)
    );
    for (k, (e, n)) in cube_err.iter().enumerate() {
        assert!(*n > 0, "empty bin {k}");
        assert!(*e < 1.0, "cube error {e}° in bin {k}");
    }
    assert!(
        sphere_err[0].0 < 0.5,
        "sphere map near the view axis: {}°",
        sphere_err[0].0
    );
    for k in 1..6 {
        assert!(
            sphere_err[k].0 >= sphere_err[k - 1].0 * 0.9,
            "the sphere map's error must grow with the angle: {sphere_err:?}"
        );
    }
    assert!(
        sphere_err[5].0 > 4.0 * sphere_err[0].0,
        "the sphere map must degrade toward r pointing away from the viewer: {sphere_err:?}"
    );
    // Beyond what both share (the tessellated sphere's normals): the excess grows too.
    assert!(
        sphere_err[5].0 - cube_err[5].0 > 3.0 * (sphere_err[0].0 - cube_err[0].0).max(0.01),
        "the sphere map's excess error must grow toward the singularity: {sphere_err:?} vs {cube_err:?}"
    );
    assert_clean(&ctx);
}

#[test]
fn cube_error_grows_as_an_object_approaches_the_probe() {
    let Some(ctx) = context("reflections_near_object") else {
        return;
    };
    let size = 128;
    let mut chart = Vec::new();
    for d in [6.0f32, 4.0, 2.5, 1.7] {
        let mut scene = Scene::default();
        let mirror = add_mirror_sphere(&mut scene, Vec3::ZERO, 1.0);
        let b = scene.add_mesh(cuboid(Vec3::splat(0.8)));
        let mat = scene.add_material(Material::color("box", Vec3::new(0.8, 0.2, 0.2), 0.5));
        let at = Vec3::new(0.9, 0.2, 0.4).normalize() * d;
        scene.add_object("box", b, mat, Mat4::from_translation(at));
        scene.camera = look(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, 30.0);
        let (px, _) = render(
            &ctx,
            scene.clone(),
            size,
            ViewMode::Unlit,
            settings(CubeMode::Layered, Lookup::Cube),
            None,
            1,
            |_, _| {},
        );
        let bvh = Bvh::new(&scene);
        let reference = mirror_reference(&scene, &bvh, size, size, 1, &|_| Vec3::ZERO);
        let (mut bad, mut n) = (0usize, 0usize);
        for (i, r) in reference.iter().enumerate() {
            if r.path[0] != Some(mirror as u32) || r.path[1] == Some(mirror as u32) {
                continue;
            }
            n += 1;
            bad += usize::from((rgb(&px, i) - r.color).abs().max_element() > 0.1);
        }
        chart.push((d, bad as f64 / n as f64));
    }
    eprintln!("near-object error (wrong sphere pixels) by distance from the probe: {chart:.4?}");
    for w in chart.windows(2) {
        assert!(
            w[1].1 > w[0].1,
            "the error must grow as the object approaches: {chart:?}"
        );
    }
    assert!(
        chart[0].1 < 0.01,
        "a distant object is a good approximation: {chart:?}"
    );
    assert_clean(&ctx);
}

#[test]
fn box_projection_corrects_the_parallax_of_a_room() {
    let Some(ctx) = context("reflections_box_projection") else {
        return;
    };
    let size = 112;
    let radius = 0.6;
    let mut chart = Vec::new();
    for x in [0.0f32, 1.5, 2.4, 3.0] {
        let center = Vec3::new(x, 0.0, 0.0);
        let mut scene = room();
        let mirror = add_mirror_sphere(&mut scene, center, radius);
        scene.camera = look(center + Vec3::new(-0.4, 0.5, 2.4), center, 40.0);
        let mut row = vec![L - x];
        for lookup in [Lookup::Cube, Lookup::BoxProjected] {
            let (px, _) = render(
                &ctx,
                scene.clone(),
                size,
                ViewMode::Unlit,
                settings(CubeMode::Layered, lookup),
                None,
                1,
                |_, _| {},
            );
            let (wrong, _) = wall_mismatch(&scene, &px, size, mirror, center, 0.0, true);
            row.push(wrong as f32);
        }
        chart.push(row);
    }
    eprintln!("room: wrong-wall fraction by distance from the probe to the +X wall (cube, box-projected):");
    for r in &chart {
        eprintln!("  {:.1}: {:.4} {:.4}", r[0], r[1], r[2]);
    }
    for r in &chart {
        assert!(
            r[1] > 0.01,
            "the plain cube shows parallax at the wall edges: {chart:?}"
        );
        assert!(
            r[2] <= 0.01 && r[2] < 0.25 * r[1],
            "box projection must remove it: {chart:?}"
        );
    }
    assert_clean(&ctx);
}

#[test]
fn a_concave_mirror_misses_its_self_reflection() {
    let Some(ctx) = context("reflections_concave") else {
        return;
    };
    let size = 128;
    let mut scene = room();
    let mesh = scene.add_mesh(torus(1.2, 0.5, 96, 48));
    let m = scene.add_material(Material {
        base_color: Vec4::ONE,
        ..mirror_material("mirror torus", Vec3::ONE)
    });
    scene.add_object("mirror torus", mesh, m, Mat4::from_rotation_x(0.9));
    let mirror = scene.objects.len() - 1;
    scene.camera = look(Vec3::new(0.5, 1.5, 3.5), Vec3::ZERO, 45.0);
    let (px, _) = render(
        &ctx,
        scene.clone(),
        size,
        ViewMode::Unlit,
        settings(CubeMode::Layered, Lookup::Cube),
        None,
        1,
        |_, _| {},
    );
    let bvh = Bvh::new(&scene);
    // Up to four bounces: the torus sees itself where its inner side faces its inner side.
    let reference = mirror_reference(&scene, &bvh, size, size, 4, &|_| Vec3::ZERO);
    let (mut selfs, mut self_bad, mut others, mut other_bad) = (0, 0, 0, 0);
    for (i, r) in reference.iter().enumerate() {
        if r.path[0] != Some(mirror as u32) {
            continue;
        }
        let bad = (rgb(&px, i) - r.color).abs().max_element() > 0.1;
        if r.path[1] == Some(mirror as u32) {
            selfs += 1;
            self_bad += usize::from(bad);
        } else {
            others += 1;
            other_bad += usize::from(bad);
        }
    }
    let (fs, fo) = (
        self_bad as f64 / selfs.max(1) as f64,
        other_bad as f64 / others.max(1) as f64,
    );
    eprintln!(
        "concave mirror: {selfs} self-reflecting pixels ({:.1}% of the torus), {:.1}% of them wrong; \
         elsewhere {:.1}% wrong",
        100.0 * selfs as f64 / (selfs + others) as f64,
        fs * 100.0,
        fo * 100.0
    );
    assert!(selfs > 100, "the torus must reflect itself somewhere: {selfs}");
    assert!(fs > 0.8, "the cube cannot show the self-reflection: {fs}");
    assert!(
        fs > 2.0 * fo,
        "the error concentrates where the mirror sees itself: {fs} vs {fo}"
    );
    assert_clean(&ctx);
}

fn count(plan: &str, pass: &str) -> usize {
    plan.lines()
        .filter(|l| l.starts_with("pass ") && l.contains(&format!("\"{pass}\"")))
        .count()
}

#[test]
fn capture_passes_exist_only_when_and_where_needed() {
    let Some(ctx) = context("reflections_plans") else {
        return;
    };
    let mut plain = room();
    plain.camera = look(Vec3::new(0.8, 1.0, 3.2), Vec3::ZERO, 45.0);
    let st = |policy, mode| ReflectionSettings {
        policy,
        mode,
        face_size: 32,
        ..Default::default()
    };
    // No mirror: no probe, no capture, no mirror pass.
    let (_, plans) = render(
        &ctx,
        plain.clone(),
        32,
        ViewMode::Lit,
        st(UpdatePolicy::EveryFrame, CubeMode::Layered),
        None,
        1,
        |_, _| {},
    );
    assert!(
        !plans[0].contains("probe") && !plans[0].contains("capture") && !plans[0].contains("mirrors"),
        "{}",
        plans[0]
    );
    let mut scene = plain.clone();
    add_mirror_sphere(&mut scene, Vec3::ZERO, 1.0);
    let b = scene.add_mesh(cuboid(Vec3::splat(0.5)));
    let mat = scene.add_material(Material::color("box", Vec3::new(0.9, 0.5, 0.1), 0.5));
    scene.add_object("box", b, mat, Mat4::from_translation(Vec3::new(2.0, 0.0, 0.0)));
    let moving = scene.objects.len() - 1;
    // On change: captured on the first frame, not on an unchanged one, again after a move.
    let (_, plans) = render(
        &ctx,
        scene.clone(),
        32,
        ViewMode::Lit,
        st(UpdatePolicy::OnChange, CubeMode::Layered),
        None,
        4,
        |f, s| {
            if f == 3 {
                s.objects[moving].transform = Mat4::from_translation(Vec3::new(2.0, 0.5, 0.0));
            }
        },
    );
    let captures: Vec<usize> = plans.iter().map(|p| count(p, "capture layered")).collect();
    assert_eq!(captures, vec![1, 0, 0, 1], "on-change captures per frame");
    assert!(
        plans[1].contains("\"mirrors\""),
        "the mirror still reads the kept cube"
    );
    // Round robin, two faces a frame: all six on the fresh first frame, then two.
    let (_, plans) = render(
        &ctx,
        scene.clone(),
        32,
        ViewMode::Lit,
        st(UpdatePolicy::RoundRobin(2), CubeMode::Layered),
        None,
        3,
        |_, _| {},
    );
    let faces: Vec<usize> = plans.iter().map(|p| count(p, "capture face")).collect();
    assert_eq!(faces, vec![6, 2, 2], "round-robin faces per frame");
    assert_clean(&ctx);
}

/// The GPU's cube addressing against the CPU face table: an environment whose texels encode
/// the CPU's (face, s, t) of their own direction is sampled by the sky pass along the 26
/// directions of a 3x3x3 grid (faces, edges, corners), each nudged into the face the CPU tie
/// rule picks (exact ties are the hardware's choice, not comparable); the decoded face must match
/// and (s, t) agree within a hundredth.
#[test]
fn gpu_cube_face_selection_matches_the_cpu_function() {
    let Some(ctx) = context("reflections_face_selection") else {
        return;
    };
    use texmap::scene::cube::face_st;
    let mut bad = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for x in -1i32..=1 {
        for y in -1i32..=1 {
            for z in -1i32..=1 {
                if (x, y, z) == (0, 0, 0) {
                    continue;
                }
                let d = Vec3::new(x as f32, y as f32, z as f32);
                // Ties go to x, then y: lengthen that component by 20% (well inside the face,
                // beyond bilinear reach of its edges at 16² texels).
                let a = d.abs();
                let nudge = if a.x >= a.y && a.x >= a.z {
                    Vec3::new(0.2 * d.x, 0.0, 0.0)
                } else if a.y >= a.z {
                    Vec3::new(0.0, 0.2 * d.y, 0.0)
                } else {
                    Vec3::new(0.0, 0.0, 0.2 * d.z)
                };
                let dir = (d + nudge).normalize();
                let (face, s, t) = face_st(dir);
                let env = Environment::from_fn(&ctx, "face code", 16, |v| {
                    let (f, s, t) = face_st(v);
                    Vec3::new(f as f32 / 5.0, s, t)
                })
                .unwrap();
                let mut scene = Scene::default();
                // A mirror out of sight turns the reflection passes (and the sky pass) on.
                add_mirror_sphere(&mut scene, -dir * 20.0, 0.1);
                let up = if dir.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
                scene.camera = Camera {
                    up,
                    ..look(Vec3::ZERO, dir, 10.0)
                };
                let st = ReflectionSettings {
                    face_size: 8,
                    ..Default::default()
                };
                let (px, _) = render(&ctx, scene, 1, ViewMode::Lit, st, Some(env), 1, |_, _| {});
                let got = rgb(&px, 0);
                let gface = (got.x * 5.0).round() as usize;
                seen.insert(gface);
                if gface != face || (got.y - s).abs() > 0.01 || (got.z - t).abs() > 0.01 {
                    bad.push(format!(
                        "{d} -> {dir}: CPU face {face} ({s:.3}, {t:.3}), GPU {got}"
                    ));
                }
            }
        }
    }
    assert!(bad.is_empty(), "GPU cube addressing differs:\n{}", bad.join("\n"));
    assert_eq!(seen.len(), 6, "every face must be sampled: {seen:?}");
    assert_clean(&ctx);
}
