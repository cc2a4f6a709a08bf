//! Scenes on the GPU with validation: the public glTF test models in `../shared/assets/gltf/`
//! (skipped with a message when that folder is absent), the embedded demo, and upload limits.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use std::path::PathBuf;

use ash::vk;
use glam::{Vec3, Vec4};
use texmap::passes::lit::render_rgba8;
use texmap::scene::gltf::{load, ImportOptions};
use texmap::scene::{procedural, AlphaMode, Camera, GpuScene, ImageData, Light, Scene};
use texmap::vk::Context;

/// The model's path, or None (with a message) when the shared assets are not there.
fn asset(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets/gltf")
        .join(name)
        .join("glTF-Binary")
        .join(format!("{name}.glb"));
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "SKIPPED: {} not found (the shared glTF test assets are absent)",
            p.display()
        );
        None
    }
}

/// Looks straight down −Z at the scene's bounds, filling most of a square image.
fn front_camera(scene: &Scene) -> Camera {
    let (lo, hi) = scene.bounds();
    let center = (lo + hi) * 0.5;
    let half = ((hi - lo).x.max((hi - lo).y)) * 0.5;
    let fov = 30f32.to_radians();
    let dist = half / (fov * 0.5).tan() * 1.15 + (hi.z - center.z);
    Camera {
        eye: center + Vec3::Z * dist,
        target: center,
        up: Vec3::Y,
        fov_y: fov,
        near: dist * 0.1,
        far: dist * 4.0,
    }
}

const SIZE: u32 = 256;

fn px(img: &[u8], x: u32, y: u32) -> [f32; 3] {
    let i = ((y * SIZE + x) * 4) as usize;
    [img[i] as f32, img[i + 1] as f32, img[i + 2] as f32]
}

#[test]
fn alpha_blend_mode_test_loads_all_materials_and_renders_clean() {
    let Some(path) = asset("AlphaBlendModeTest") else {
        return;
    };
    let scene = load(&path, ImportOptions::default()).unwrap();
    let find = |n: &str| {
        scene
            .materials
            .iter()
            .find(|m| m.name == n)
            .unwrap_or_else(|| panic!("no {n}"))
    };
    assert_eq!(find("MatOpaque").alpha_mode, AlphaMode::Opaque);
    assert_eq!(find("MatBlend").alpha_mode, AlphaMode::Blend);
    for (name, cutoff) in [
        ("MatCutoff25", 0.25),
        ("MatCutoffDefault", 0.5),
        ("MatCutoff75", 0.75),
    ] {
        let m = find(name);
        assert_eq!(
            (m.alpha_mode, m.alpha_cutoff),
            (AlphaMode::Mask, cutoff),
            "{name}"
        );
    }
    assert!(find("MatBed").normal_texture.is_some());
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let Some(ctx) = context("alpha_blend_mode_test") else {
        return;
    };
    let img = render_rgba8(
        &ctx,
        scene,
        vk::Extent2D {
            width: SIZE,
            height: SIZE,
        },
        2,
    )
    .unwrap();
    assert_eq!(img.len(), (SIZE * SIZE * 4) as usize);
    assert_clean(&ctx);
}

/// Normalised cross-correlation, per textured square of TextureCoordinateTest, between the
/// rendered luminance and the texture's luminance at the UV a correct renderer samples there:
/// the UVs of the square's top-left, top-right and bottom-left corners (from the mesh), with
/// image row 0 at v = 0. Also returns each square's majority colour.
fn texture_coordinate_scores(ctx: &Context, mut scene: Scene, flip_image_rows: bool) -> Vec<(String, f64)> {
    scene.camera = front_camera(&scene);
    scene.lights = vec![Light::sun(Vec3::Z, Vec3::ONE)];
    let cam = scene.camera;
    let view_proj = cam.projection(1.0) * cam.view();
    let to_px = |p: Vec3| {
        let c = view_proj * p.extend(1.0);
        let n = c / c.w;
        glam::Vec2::new((n.x * 0.5 + 0.5) * SIZE as f32, (n.y * 0.5 + 0.5) * SIZE as f32)
    };
    let reference = scene.clone();
    if flip_image_rows {
        // The bug this catches: an upload that puts the image's last row at v = 0.
        for img in &mut scene.images {
            let row = img.width as usize * 4;
            let rows: Vec<Vec<u8>> = img.rgba8.chunks(row).rev().map(<[u8]>::to_vec).collect();
            img.rgba8 = rows.concat();
        }
    }
    let img = render_rgba8(
        ctx,
        scene,
        vk::Extent2D {
            width: SIZE,
            height: SIZE,
        },
        1,
    )
    .unwrap();
    let lum = |p: [f32; 3]| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    let mut out = Vec::new();
    for o in &reference.objects {
        let mat = &reference.materials[o.material];
        let Some(tex) = mat.base_color_texture else {
            continue;
        };
        let image = &reference.images[tex.image];
        let verts: Vec<(Vec3, glam::Vec2)> = reference.meshes[o.mesh]
            .vertices
            .iter()
            .map(|v| {
                (
                    o.transform.transform_point3(Vec3::from(v.position)),
                    glam::Vec2::from(v.uv0),
                )
            })
            .collect();
        let corner = |x: f32, y: f32| {
            verts
                .iter()
                .min_by(|a, b| {
                    let da = (a.0.x - x).powi(2) + (a.0.y - y).powi(2);
                    let db = (b.0.x - x).powi(2) + (b.0.y - y).powi(2);
                    da.total_cmp(&db)
                })
                .copied()
                .unwrap()
        };
        let (lo, hi) = verts
            .iter()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(l, h), v| {
                (l.min(v.0), h.max(v.0))
            });
        let (tl, tr, bl) = (corner(lo.x, hi.y), corner(hi.x, hi.y), corner(lo.x, lo.y));
        let (p_tl, p_tr, p_bl) = (to_px(tl.0), to_px(tr.0), to_px(bl.0));
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        // The inner part, where the label is: the corner markers are symmetric under a
        // vertical flip and would dilute the score.
        let steps = 60;
        for j in 12..steps - 12 {
            for i in 12..steps - 12 {
                let (a, b) = (i as f32 / steps as f32, j as f32 / steps as f32);
                let p = p_tl + (p_tr - p_tl) * a + (p_bl - p_tl) * b;
                let uv = tl.1 + (tr.1 - tl.1) * a + (bl.1 - tl.1) * b;
                let tx = ((uv.x.rem_euclid(1.0)) * image.width as f32) as usize % image.width as usize;
                let ty = ((uv.y.rem_euclid(1.0)) * image.height as f32) as usize % image.height as usize;
                let t = &image.rgba8[(ty * image.width as usize + tx) * 4..][..3];
                xs.push(lum([t[0] as f32, t[1] as f32, t[2] as f32]) as f64);
                ys.push(lum(px(&img, p.x as u32, p.y as u32)) as f64);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (mx, my) = (mean(&xs), mean(&ys));
        let cov: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        let vx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
        let vy: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
        out.push((o.name.clone(), cov / (vx * vy).sqrt().max(1e-9)));
    }
    out
}

#[test]
fn texture_coordinate_test_is_the_right_way_up() {
    let Some(path) = asset("TextureCoordinateTest") else {
        return;
    };
    let Some(ctx) = context("texture_coordinate_test") else {
        return;
    };
    let scene = load(&path, ImportOptions::default()).unwrap();
    let good = texture_coordinate_scores(&ctx, scene.clone(), false);
    let bad = texture_coordinate_scores(&ctx, scene, true);
    eprintln!("TextureCoordinateTest correlation: correct {good:?}, rows flipped {bad:?}");
    assert_eq!(good.len(), 4, "four textured squares");
    // The labels and corner markers must line up with the texture as the UVs say; with the
    // image upside down the markers still land in their corners (the texture is symmetric
    // there) but the labels read mirrored, and the correlation drops.
    // At 256 px the labels are minified (filtered) while the prediction samples the texture
    // at full resolution, so a correct render correlates at about 0.5-0.75, not 1; a flipped
    // one at about 0.05-0.2.
    for ((name, g), (_, b)) in good.iter().zip(&bad) {
        assert!(
            *g > 0.4,
            "{name}: rendered texture does not match its UVs (r = {g})"
        );
        assert!(*b < g * 0.5, "{name}: flipped rows not detected ({b} vs {g})");
    }
    assert_clean(&ctx);
}

/// Radius of the compared disk, world units: well inside the bumps' 0.15, away from silhouettes.
const RADIUS: f32 = 0.08;

/// Mean absolute difference (8-bit codes, RGB) between each normal-mapped flat square of
/// NormalTangentTest and its geometric hemisphere neighbour, over the inner disk of each pair.
fn normal_tangent_pair_error(ctx: &Context, mut scene: Scene) -> f64 {
    scene.camera = front_camera(&scene);
    // Light from the upper left and front: both tangent axes show in the shading.
    scene.lights = vec![Light::sun(
        Vec3::new(-0.5, 0.6, 0.62).normalize(),
        Vec3::splat(std::f32::consts::PI),
    )];
    scene.ambient = Vec3::splat(0.05);
    // Diffuse only: highlights move with the view vector, which differs between the two
    // squares of a pair by their 0.32 offset; N.L alone is what the normal map must reproduce.
    for m in &mut scene.materials {
        m.specular_factor = 0.0;
        m.metallic = 0.0;
    }
    let cam = scene.camera;
    let view_proj = cam.projection(1.0) * cam.view();
    let to_px = |p: Vec3| {
        let c = view_proj * p.extend(1.0);
        let n = c / c.w;
        ((n.x * 0.5 + 0.5) * SIZE as f32, (n.y * 0.5 + 0.5) * SIZE as f32)
    };
    let img = render_rgba8(
        ctx,
        scene,
        vk::Extent2D {
            width: SIZE,
            height: SIZE,
        },
        1,
    )
    .unwrap();
    // The model (one mesh): a 3 x 5 grid of pairs; bumps at x = -0.96, -0.16, 0.64 (+0.32 for the
    // flat square) and y = -0.8 .. 0.4 every 0.4, radius ~0.15 (measured from the file's geometry).
    let (mut sum, mut n) = (0.0f64, 0usize);
    for col in [-0.96f32, -0.16, 0.64] {
        for row in 0..5 {
            let y = -0.8 + 0.4 * row as f32;
            let (bx, by) = to_px(Vec3::new(col, y, 0.0));
            let (fx, fy) = to_px(Vec3::new(col + 0.32, y, 0.0));
            let (ex, _) = to_px(Vec3::new(col + RADIUS, y, 0.0));
            let r = (ex - bx).abs();
            for dy in -(r as i32)..=(r as i32) {
                for dx in -(r as i32)..=(r as i32) {
                    if (dx * dx + dy * dy) as f32 > r * r {
                        continue;
                    }
                    let a = px(&img, (bx as i32 + dx) as u32, (by as i32 + dy) as u32);
                    let b = px(&img, (fx as i32 + dx) as u32, (fy as i32 + dy) as u32);
                    sum += (0..3).map(|k| (a[k] - b[k]).abs() as f64).sum::<f64>() / 3.0;
                    n += 1;
                }
            }
        }
    }
    sum / n as f64
}

#[test]
fn normal_tangent_test_normal_maps_match_geometry() {
    let Some(path) = asset("NormalTangentTest") else {
        return;
    };
    let Some(ctx) = context("normal_tangent_test") else {
        return;
    };
    // The file has no TANGENT attribute: MikkTSpace (default) and the seed's method generate them.
    let scene = load(&path, ImportOptions::default()).unwrap();
    assert!(scene.materials[0].normal_texture.is_some());
    let good = normal_tangent_pair_error(&ctx, scene.clone());
    let seed = load(
        &path,
        ImportOptions {
            tangents: texmap::scene::tangent::TangentMethod::Seed,
            ..Default::default()
        },
    )
    .unwrap();
    let good_seed = normal_tangent_pair_error(&ctx, seed);
    // Negative controls: the bitangent flipped (ignored handedness / green channel inverted), and
    // the tangent rotated by 90 degrees (u and v swapped).
    let mut flipped = scene.clone();
    for m in &mut flipped.meshes {
        for v in &mut m.vertices {
            v.tangent[3] = -v.tangent[3];
        }
    }
    let bad_flip = normal_tangent_pair_error(&ctx, flipped);
    let mut swapped = scene;
    for m in &mut swapped.meshes {
        for v in &mut m.vertices {
            let t = Vec3::from_slice(&v.tangent[..3]);
            let b = Vec3::from(v.normal).cross(t) * v.tangent[3];
            v.tangent = Vec4::from((b, v.tangent[3])).to_array();
        }
    }
    let bad_swap = normal_tangent_pair_error(&ctx, swapped.clone());
    let mut unmapped = swapped;
    for m in &mut unmapped.materials {
        m.normal_texture = None;
    }
    let bad_none = normal_tangent_pair_error(&ctx, unmapped);
    eprintln!(
        "NormalTangentTest pair error (mean |diff|, 8-bit): mikktspace {good:.2}, seed {good_seed:.2}, \
         flipped bitangent {bad_flip:.2}, swapped tangent {bad_swap:.2}, no normal map {bad_none:.2}"
    );
    // Threshold. The pairs of this model are not identical by design: the geometric dome is 0.08
    // high over a 0.15 radius, and the map's normals are not exactly its normals, so a correct
    // renderer keeps a residual (about 10 codes here, diffuse only, inside r = 0.08). Every wrong
    // tangent convention tried (flipped bitangent, swapped axes, no normal map at all) gives more
    // than 40. 16 codes (6%) sits 1.6x above the correct residual and 2.5x below the controls.
    const THRESHOLD: f64 = 16.0;
    assert!(
        good <= THRESHOLD && good_seed <= THRESHOLD,
        "{good} / {good_seed} > {THRESHOLD}"
    );
    for (name, bad) in [
        ("flipped", bad_flip),
        ("swapped", bad_swap),
        ("unmapped", bad_none),
    ] {
        assert!(bad > 2.0 * THRESHOLD, "control `{name}` only {bad}");
    }
    assert_clean(&ctx);
}

#[test]
fn embedded_demos_render_clean() {
    let Some(ctx) = context("embedded_demos_render_clean") else {
        return;
    };
    for scene in [procedural::forward_demo(0.0), procedural::material_demo()] {
        let img = render_rgba8(
            &ctx,
            scene,
            vk::Extent2D {
                width: 64,
                height: 48,
            },
            3,
        )
        .unwrap();
        assert!(img.chunks_exact(4).any(|p| p[0] != img[0]), "flat image");
    }
    assert_clean(&ctx);
}

#[test]
fn texture_larger_than_the_device_allows_is_an_error() {
    let Some(ctx) = context("texture_too_large") else {
        return;
    };
    let max = ctx.info().limits.max_image_dimension2_d;
    let mut scene = procedural::forward_demo(0.0);
    scene.images.push(ImageData {
        name: "huge.png".into(),
        width: max + 1,
        height: 1,
        rgba8: vec![255; (max as usize + 1) * 4],
        rgba16: None,
    });
    scene.samplers.push(Default::default());
    scene.materials[0].base_color_texture = Some(texmap::scene::TextureRef {
        image: scene.images.len() - 1,
        sampler: 0,
        tex_coord: 0,
        transform: Default::default(),
    });
    let err = GpuScene::upload(&ctx, &scene).err().expect("upload must fail");
    let msg = err.to_string();
    assert!(
        msg.contains("huge.png") && msg.contains("exceeds the device limit"),
        "{msg}"
    );
    assert_clean(&ctx);
}

/// A mirroring transform (negative determinant) flips the winding: the mirrored scene must render
/// as the mirror image of the original, normal map included (its bitangent flips too), rather
/// than lose its front faces to back-face culling.
#[test]
fn mirrored_transforms_render_as_mirror_images() {
    let Some(ctx) = context("mirrored_transforms") else {
        return;
    };
    let build = |mirror: bool| {
        let mut s = procedural::material_demo();
        // A camera and light symmetric about x = 0; objects keep their asymmetric layout.
        s.camera.eye = Vec3::new(0.0, 2.6, 6.5);
        s.camera.target = Vec3::new(0.0, 0.9, 0.0);
        s.lights = vec![Light::sun(Vec3::new(0.0, 0.8, 0.6).normalize(), Vec3::ONE)];
        if mirror {
            let m = glam::Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
            for o in &mut s.objects {
                o.transform = m * o.transform;
            }
        }
        s
    };
    let e = vk::Extent2D {
        width: SIZE,
        height: SIZE,
    };
    let a = render_rgba8(&ctx, build(false), e, 1).unwrap();
    let b = render_rgba8(&ctx, build(true), e, 1).unwrap();
    let mirror_diff = |p: &[u8], q: &[u8]| {
        let mut diff = 0.0f64;
        for y in 0..SIZE {
            for x in 0..SIZE {
                let (pa, pb) = (px(p, SIZE - 1 - x, y), px(q, x, y));
                diff += (0..3).map(|k| (pa[k] - pb[k]).abs() as f64).sum::<f64>() / 3.0;
            }
        }
        diff / (SIZE * SIZE) as f64
    };
    let mean = mirror_diff(&a, &b);
    // The metric's control: the scene is not symmetric, so an image is far from its own mirror.
    let control = mirror_diff(&a, &a);
    eprintln!(
        "mirrored scene vs mirror image: mean |diff| {mean:.3} codes (image vs its own mirror: {control:.1})"
    );
    assert!(mean < 0.5, "mean difference {mean}");
    assert!(
        control > 10.0,
        "the scene is too symmetric for the check to mean anything ({control})"
    );
    assert_clean(&ctx);
}
