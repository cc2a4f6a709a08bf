//! Cascaded shadow maps: their stability under a moving camera (the temporal flip rate, on the
//! CPU with `texmap::reference::cascades`), their correctness on the GPU against the CPU ray
//! caster (validation on), and the cascade view's data.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use texmap::passes::forward::ViewMode;
use texmap::passes::lit::{render_linear, render_rgba8_with, LitOptions};
use texmap::reference::cascades::{cascades_along, flip_rate, jitter_path, receivers, receivers_seen};
use texmap::reference::{shadow_reference, Bvh};
use texmap::scene::{procedural, Light, Scene};
use texmap::view::{cascade_views, CascadeSettings, ShadowSettings};

/// The cascaded level seen from its flight 3 s in.
fn level_at_3s() -> Scene {
    let mut level = procedural::cascade_level();
    level.camera = procedural::level_flight(3.0);
    level
}

/// Four 1024² cascades with `cascades`' other knobs, for `view`.
fn cascaded(cascades: CascadeSettings, view: ViewMode) -> LitOptions {
    LitOptions {
        shadows: Some(ShadowSettings {
            size: 1024,
            cascades: Some(cascades),
            ..Default::default()
        }),
        view,
        ..Default::default()
    }
}

fn sun(scene: &Scene) -> glam::Vec3 {
    match scene.lights[0] {
        Light::Directional { direction, .. } => direction,
        _ => panic!("the level is lit by a sun"),
    }
}

/// The flip rate on the level: 100k fixed receivers, the camera translated sideways by a seventh
/// of the first cascade's texel a frame for 64 frames, then turned by 5° a frame for 72. Stabilised cascades move their
/// maps by whole texels and keep their size, so no receiver that stays in one cascade changes
/// its result (exactly), and a fixed point's fractional texel position does not move; tight
/// boxes slide their texel grid and flip shadow edges. Receivers: the surfaces the start camera
/// sees (a 400 x 250 grid of pixels), topped up to 100k with points over the whole level.
#[test]
fn stabilised_cascades_do_not_flip_and_tight_ones_do() {
    let level = procedural::cascade_level();
    let bvh = Bvh::new(&level);
    let l = sun(&level);
    let start = procedural::level_flight(2.0);
    // What the camera sees (on the ground and the boxes), then points over the whole level.
    let mut pts = receivers_seen(&level, &bvh, &start, 400, 250, l);
    let seen = pts.len();
    pts.extend(receivers(&bvh, 100_000 - seen.min(100_000), l, 7));
    assert!(
        pts.len() >= 100_000 && seen > 50_000,
        "{} receivers, {seen} seen",
        pts.len()
    );
    let bounds = level.bounds();
    let (size, aspect) = (1024, 16.0 / 9.0);
    let rate = |stabilize: bool| {
        let st = CascadeSettings {
            stabilize,
            ..Default::default()
        };
        let first = cascades_along(l, &[start], aspect, &st, size, bounds);
        let step = first[0].views[0].texel / 7.0;
        let path = jitter_path(&start, step, 64, 5f32.to_radians(), 72);
        let frames = cascades_along(l, &path, aspect, &st, size, bounds);
        flip_rate(&bvh, &level, &frames, size, &pts)
    };
    let on = rate(true);
    let off = rate(false);
    println!("flip rate: stabilised {on:?}; tight {off:?}");
    assert!(on.compared > 1_000_000, "too few comparisons: {on:?}");
    assert_eq!(on.flips, 0, "stabilised cascades flipped: {on:?}");
    assert!(on.fraction_drift <= 1e-4, "the snapped origin drifted: {on:?}");
    // Tight boxes flip the receivers within a texel's slide of a shadow edge: a share set by the
    // scene's edge density (0.27% on this level, docs/shadows.md), far from 0.
    assert!(off.rate > 0.001, "tight cascades should shimmer: {off:?}");
}

/// The level at 1280x720 with four 1024² cascades: the shadow view against the ray caster's exact
/// hard shadows, misclassified pixels at most 1% outside a 2-pixel band around shadow and
/// silhouette edges; one 2048² map fitted to the whole level misclassifies more (its texels are
/// ten times larger near the camera).
#[test]
fn cascades_match_the_ray_caster_on_the_level() {
    let Some(ctx) = context("cascades_match_the_ray_caster_on_the_level") else {
        return;
    };
    let level = level_at_3s();
    let (w, h) = (1280, 720);
    let bvh = Bvh::new(&level);
    let truth = shadow_reference(&level, &bvh, &level.lights[0], w, h);
    let shadow_view = |st: ShadowSettings| -> Vec<f32> {
        let img = render_rgba8_with(
            &ctx,
            level.clone(),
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
    };
    let cascaded = shadow_view(ShadowSettings {
        size: 1024,
        cascades: Some(CascadeSettings::default()),
        ..Default::default()
    });
    let single = shadow_view(ShadowSettings {
        size: 2048,
        ..Default::default()
    });
    let (bad_c, n) = truth.mismatch(&cascaded, 2);
    let (bad_s, _) = truth.mismatch(&single, 2);
    println!(
        "misclassified outside a 2 px band over {n} pixels: 4 x 1024² cascades {:.3}%, one 2048² map {:.3}%",
        bad_c * 100.0,
        bad_s * 100.0
    );
    assert!(n > 200_000, "too few pixels compared: {n}");
    assert!(bad_c <= 0.01, "cascades misclassify {:.3}%", bad_c * 100.0);
    assert!(
        bad_s > bad_c,
        "one map ({bad_s}) should be worse than cascades ({bad_c})"
    );
    assert_clean(&ctx);
}

/// The cascade view's linear image: R the cascade index (the CPU's choice for the surface the
/// pixel sees) and −1 on the background; G the shadow-map texels per screen pixel, as the CPU
/// finds it by projecting a pixel's footprint on its surface's plane into the cascade's map.
#[test]
fn cascade_view_reports_index_and_texel_density() {
    let Some(ctx) = context("cascade_view_reports_index_and_texel_density") else {
        return;
    };
    let level = level_at_3s();
    let (w, h) = (1280u32, 720u32);
    let img = render_linear(
        &ctx,
        level.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        cascaded(CascadeSettings::default(), ViewMode::Cascades),
    )
    .unwrap();
    let bvh = Bvh::new(&level);
    let cam = level.camera;
    let cpu = cascade_views(
        sun(&level),
        &cam,
        w as f32 / h as f32,
        &CascadeSettings::default(),
        1024,
        level.bounds(),
    );
    let mut per_cascade: Vec<Vec<f32>> = vec![Vec::new(); 4];
    let mut ratios = Vec::new();
    let (mut surfaces, mut agree) = (0, 0);
    let (mut background, mut background_agrees) = (0, 0);
    for y in (0..h).step_by(7) {
        for x in (0..w).step_by(7) {
            let px = &img[((y * w + x) * 4) as usize..][..4];
            let (o, d) = texmap::reference::camera_ray(&cam, w, h, x, y);
            match bvh.closest_alpha(&level, o, d, f32::MAX) {
                None => {
                    // Rasterised coverage and the pixel centre's ray may disagree at the level's
                    // far edge.
                    background += 1;
                    background_agrees += usize::from((px[0], px[3]) == (-1.0, 0.0));
                }
                Some(hit) => {
                    // The GPU's cascade against the CPU's choice for the ray's hit (the two may
                    // see different surfaces at silhouettes).
                    let want = cpu.cascade_of(o + d * hit.t).map_or(-1.0, |c| c as f32);
                    surfaces += 1;
                    agree += usize::from(px[0] == want);
                    if px[0] >= 0.0 {
                        let i = px[0].round() as usize;
                        assert!(
                            i < 4 && (px[0] - i as f32).abs() < 1e-3,
                            "index {} at {x},{y}",
                            px[0]
                        );
                        per_cascade[i].push(px[1]);
                        // The pixel's footprint: its neighbours' rays met on the hit's plane,
                        // in texels of cascade i.
                        let p0 = o + d * hit.t;
                        let on_plane = |x: u32, y: u32| {
                            let (o, d) = texmap::reference::camera_ray(&cam, w, h, x, y);
                            o + d * ((p0 - o).dot(hit.normal) / d.dot(hit.normal))
                        };
                        let tex = |p: glam::Vec3| {
                            (cpu.views[i].view_proj.project_point3(p).truncate() * 0.5 + 0.5) * 1024.0
                        };
                        let (a, bx, by) = (tex(p0), tex(on_plane(x + 1, y)), tex(on_plane(x, y + 1)));
                        let t = (bx - a).perp_dot(by - a).abs().sqrt();
                        if px[0] == want && t.is_finite() && t > 0.0 {
                            ratios.push(px[1] / t);
                        }
                    }
                }
            }
        }
    }
    assert!(background > 1000, "{background} background samples");
    assert!(
        background_agrees as f64 >= 0.99 * background as f64,
        "background: R = -1, alpha 0 on {background_agrees} of {background}"
    );
    assert!(
        agree as f64 >= 0.99 * surfaces as f64,
        "the GPU's cascade is the CPU's on {agree} of {surfaces} samples"
    );
    assert!(
        per_cascade.iter().all(|c| !c.is_empty()),
        "every cascade is on screen"
    );
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let medians: Vec<f32> = per_cascade.iter_mut().map(median).collect();
    let under = per_cascade.iter().flatten().filter(|&&t| t < 1.0).count() as f64
        / per_cascade.iter().map(Vec::len).sum::<usize>() as f64;
    println!(
        "texels per screen pixel, median per cascade {medians:.2?}, undersampled (t < 1) {:.1}%",
        under * 100.0
    );
    assert!(per_cascade.iter().flatten().all(|t| t.is_finite() && *t >= 0.0));
    assert!(ratios.len() > 1000, "{} footprints compared", ratios.len());
    let r = median(&mut ratios);
    assert!(
        (0.9..=1.1).contains(&r),
        "the view's texel density is {r} x the CPU's (median)"
    );
    assert_clean(&ctx);
}

/// Depth-fitted cascades (SDSM): after a few frames the cascades divide the depth range the
/// camera saw (its depth buffer reduced on the GPU, read a frame in flight later) instead of the
/// near plane to the shadow distance, so the first cascade starts where the ground comes into
/// view: the median shadow-map texels per screen pixel over the shadowed screen at least doubles
/// against the practical split λ = 0.5 of the whole range. (The share of pixels under one texel
/// cannot halve here: 1024² maps on a 1280-pixel-wide image stay under S / W = 0.8 on surfaces
/// facing the camera, docs/shadows.md.)
#[test]
fn depth_fitted_cascades_put_more_texels_on_screen() {
    let Some(ctx) = context("depth_fitted_cascades_put_more_texels_on_screen") else {
        return;
    };
    let level = level_at_3s();
    let (w, h) = (1280u32, 720u32);
    let density = |cascades: CascadeSettings| -> (f32, f64) {
        let img = render_linear(
            &ctx,
            level.clone(),
            vk::Extent2D { width: w, height: h },
            4,
            cascaded(cascades, ViewMode::Cascades),
        )
        .unwrap();
        let mut t: Vec<f32> = img
            .chunks_exact(4)
            .filter(|p| p[3] > 0.5 && p[0] >= 0.0)
            .map(|p| p[1])
            .collect();
        assert!(t.len() > 100_000 && t.iter().all(|v| v.is_finite()));
        t.sort_by(f32::total_cmp);
        let under = t.iter().filter(|&&v| v < 1.0).count() as f64 / t.len() as f64;
        (t[t.len() / 2], under)
    };
    let practical = density(CascadeSettings {
        split: texmap::view::CascadeSplit::Practical(0.5),
        ..Default::default()
    });
    let sdsm = density(CascadeSettings {
        split: texmap::view::CascadeSplit::Log,
        fit: texmap::view::CascadeFit::Sdsm,
        ..Default::default()
    });
    println!(
        "texels per screen pixel, median / share under 1: practical 0.5 {:.3} / {:.1}%, SDSM log {:.3} / {:.1}%",
        practical.0,
        practical.1 * 100.0,
        sdsm.0,
        sdsm.1 * 100.0
    );
    assert!(
        sdsm.0 >= 2.0 * practical.0,
        "SDSM {sdsm:?} against practical {practical:?}"
    );
    assert!(
        sdsm.1 <= practical.1,
        "SDSM undersamples more: {sdsm:?} {practical:?}"
    );
    assert_clean(&ctx);
}

/// Seams: across a cascade boundary the two sides sample maps of different texel sizes, so a
/// penumbra changes width there (a straight shadow edge running away from the camera). With a blend band both sides of the boundary read the next
/// cascade (the blend weight is 0 at the cascade's end) and the change is spread over the band;
/// with a hard switch it is a step. Measured on the visibility of neighbouring pixels in
/// different cascades where the exact shadow agrees (one object, both lit or both in shadow):
/// the largest step shrinks and the mean step at least halves.
#[test]
fn blending_removes_the_step_at_cascade_boundaries() {
    let Some(ctx) = context("blending_removes_the_step_at_cascade_boundaries") else {
        return;
    };
    // A straight shadow edge running away from the camera across every cascade boundary: a long
    // wall beside the view axis, the sun low on its far side (no thin casters, whose aliasing in
    // the coarser cascades would drown the seam).
    let mut level = Scene::default();
    let grey = level.add_material(texmap::scene::Material::color(
        "ground",
        glam::Vec3::splat(0.8),
        0.9,
    ));
    let ground = level.add_mesh(procedural::plane(200.0, 4));
    level.add_object("ground", ground, grey, glam::Mat4::IDENTITY);
    let wall = level.add_mesh(procedural::cuboid(glam::Vec3::ONE));
    level.add_object(
        "wall",
        wall,
        grey,
        glam::Mat4::from_translation(glam::Vec3::new(-2.0, 1.5, -20.0))
            * glam::Mat4::from_scale(glam::Vec3::new(0.5, 3.0, 160.0)),
    );
    level.lights = vec![Light::sun(glam::Vec3::new(-1.0, 0.8, 0.0), glam::Vec3::ONE)];
    level.camera = texmap::scene::Camera {
        eye: glam::Vec3::new(1.0, 2.0, 55.0),
        target: glam::Vec3::new(1.0, 0.0, 0.0),
        up: glam::Vec3::Y,
        fov_y: 60f32.to_radians(),
        near: 0.1,
        far: 150.0,
    };
    let (w, h) = (960u32, 540u32);
    let ext = vk::Extent2D { width: w, height: h };
    let render = |view: ViewMode, blend: f32| -> Vec<f32> {
        render_linear(
            &ctx,
            level.clone(),
            ext,
            1,
            LitOptions {
                shadows: Some(ShadowSettings {
                    size: 512,
                    filter: texmap::view::Filter::Pcf(3),
                    cascades: Some(CascadeSettings {
                        blend,
                        ..Default::default()
                    }),
                    ..Default::default()
                }),
                view,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let index = render(ViewMode::Cascades, 0.0);
    let bvh = Bvh::new(&level);
    let truth = shadow_reference(&level, &bvh, &level.lights[0], w, h);
    // The steps at the boundary pairs, largest first.
    let steps = |blend: f32| -> Vec<f32> {
        let vis = render(ViewMode::Shadow, blend);
        // Each pixel with its right and lower neighbours.
        let pairs = (0..h - 1)
            .flat_map(|y| (0..w - 1).flat_map(move |x| [(x + 1, y), (x, y + 1)].map(|n| ((x, y), n))));
        let mut d: Vec<f32> = pairs
            .filter_map(|((x, y), (nx, ny))| {
                let (a, b) = ((y * w + x) as usize, (ny * w + nx) as usize);
                let (ca, cb) = (index[a * 4], index[b * 4]);
                let same = truth.object[a] == truth.object[b]
                    && truth.visibility[a] == truth.visibility[b]
                    && truth.light_facing[a]
                    && truth.light_facing[b];
                (ca >= 0.0 && cb >= 0.0 && ca != cb && same).then(|| (vis[a * 4] - vis[b * 4]).abs())
            })
            .collect();
        d.sort_by(|a, b| b.total_cmp(a));
        d
    };
    let hard = steps(0.0);
    let blended = steps(0.2);
    let q = |d: &[f32], p: f64| d[((d.len() - 1) as f64 * p) as usize];
    let mean = |d: &[f32]| d.iter().map(|&v| v as f64).sum::<f64>() / d.len() as f64;
    println!(
        "visibility step across cascade boundaries over {} pairs (largest, 99th, 95th percentile, mean): hard {:.3} {:.3} {:.3} {:.4}, blend 0.2 {:.3} {:.3} {:.3} {:.4}",
        hard.len(),
        hard[0],
        q(&hard, 0.01),
        q(&hard, 0.05),
        mean(&hard),
        blended[0],
        q(&blended, 0.01),
        q(&blended, 0.05),
        mean(&blended)
    );
    assert!(hard.len() > 200, "too few boundary pairs: {}", hard.len());
    assert!(
        blended[0] < hard[0],
        "blending kept the largest step: {} against {}",
        blended[0],
        hard[0]
    );
    assert!(
        mean(&blended) <= 0.5 * mean(&hard),
        "blending should at least halve the mean step: {} against {}",
        mean(&blended),
        mean(&hard)
    );
    assert_clean(&ctx);
}

/// Acne with cascades: the level under a sun from 10° to 80° of elevation, four 1024² cascades,
/// the automatic bias (scaled by each cascade's texel): light-facing pixels the ray caster finds
/// lit, away from shadow and silhouette edges (2 pixels), that the shadow view darkens, at most
/// 0.05% of them at every elevation.
#[test]
fn cascades_have_no_acne_from_10_to_80_degrees() {
    let Some(ctx) = context("cascades_have_no_acne_from_10_to_80_degrees") else {
        return;
    };
    let (w, h) = (640u32, 360u32);
    let mut table = Vec::new();
    for elevation in [10.0f32, 20.0, 35.0, 50.0, 65.0, 80.0] {
        let mut level = level_at_3s();
        let e = elevation.to_radians();
        level.lights[0] = Light::sun(
            glam::Vec3::new(-0.8 * e.cos(), e.sin(), 0.6 * e.cos()),
            glam::Vec3::ONE,
        );
        let img = render_rgba8_with(
            &ctx,
            level.clone(),
            vk::Extent2D { width: w, height: h },
            1,
            cascaded(CascadeSettings::default(), ViewMode::Shadow),
        )
        .unwrap();
        let vis: Vec<f32> = img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect();
        let bvh = Bvh::new(&level);
        let truth = shadow_reference(&level, &bvh, &level.lights[0], w, h);
        let band = truth.edge_band(2);
        let (mut lit, mut acne) = (0usize, 0usize);
        for (i, v) in vis.iter().enumerate() {
            if truth.background[i] || !truth.light_facing[i] || band[i] || truth.visibility[i] < 0.5 {
                continue;
            }
            lit += 1;
            acne += usize::from(*v < 0.5);
        }
        table.push((elevation, acne, lit));
        assert!(lit > 30_000, "elevation {elevation}: {lit} lit pixels");
        assert!(
            acne as f64 <= 0.0005 * lit as f64,
            "elevation {elevation}: {acne} of {lit} lit pixels darkened"
        );
    }
    println!("cascades, darkened lit pixels (elevation, darkened, lit): {table:?}");
    assert_clean(&ctx);
}

/// Each caster is drawn into exactly a range of cascades that holds every cascade one of its
/// vertices falls in (x and y inside the cascade's map; every map spans the level's depth along
/// the light), checked vertex by vertex against `passes::shadow::caster_cascades`; and the
/// ranges leave casters out of cascades they do not reach. CPU only.
#[test]
fn every_caster_is_drawn_into_every_cascade_it_reaches() {
    let level = level_at_3s();
    let settings = CascadeSettings::default();
    let set = cascade_views(
        sun(&level),
        &level.camera,
        16.0 / 9.0,
        &settings,
        1024,
        level.bounds(),
    );
    let n = set.views.len() as u32;
    let ranges = texmap::passes::shadow::caster_cascades(&level, &set);
    assert_eq!(ranges.len(), level.objects.len());
    let mut draws = 0u32;
    for (o, range) in level.objects.iter().zip(&ranges) {
        let reached: Vec<u32> = (0..n)
            .filter(|&c| {
                let vp = set.views[c as usize].view_proj;
                level.meshes[o.mesh].vertices.iter().any(|v| {
                    let q = vp.project_point3(o.transform.transform_point3(glam::Vec3::from(v.position)));
                    q.x.abs() <= 1.0 && q.y.abs() <= 1.0
                })
            })
            .collect();
        match range {
            Some((first, count)) => {
                draws += count;
                for c in &reached {
                    assert!(
                        (*first..first + count).contains(c),
                        "{}: reaches cascade {c}, drawn into {first}..{}",
                        o.name,
                        first + count
                    );
                }
            }
            None => assert!(
                reached.is_empty(),
                "{}: reaches {reached:?} but is drawn into none",
                o.name
            ),
        }
    }
    let all = n * level.objects.len() as u32;
    // At 3 s into the flight: 285 of 516 (the level's 129 objects × 4 cascades).
    assert!(
        draws < all,
        "{draws} cascade draws of {all}: the ranges leave out nothing"
    );
    eprintln!("{draws} cascade draws of {all}");
}
