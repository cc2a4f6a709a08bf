//! The surface maps against their truths (lavapipe, validation on): the metal-rough BRDF against
//! the specification's formula on the CPU, bump mapping against the analytic normals of a sine
//! height field, normal maps under rotated and mirrored UVs (with the classic mistakes as
//! negative controls), bump mapping against the normal map baked from the same height field,
//! light maps against live lighting, and alpha-tested cut-outs against their ramp and coverage.

mod common;

use ash::vk;
use common::{assert_clean, context};
use glam::{Mat4, Vec3, Vec4};
use texmap::passes::lit::{render_linear, LitOptions};
use texmap::reference::{camera_ray, clearcoat_cos, gltf_brdf_cos_ior, Bvh};
use texmap::scene::procedural::{self, plane, uv_sphere, SceneBuilder};
use texmap::scene::tangent::{self, TangentMethod};
use texmap::scene::{
    AlphaMode, BumpDiff, Camera, ImageData, Light, LightBake, Material, SamplerInfo, Scene, Wrap,
};
use texmap::view::ViewMode;

fn extent(w: u32, h: u32) -> vk::Extent2D {
    vk::Extent2D { width: w, height: h }
}

fn options(view: ViewMode) -> LitOptions {
    LitOptions {
        view,
        ..Default::default()
    }
}

/// A camera straight above the origin at height `h` (up = −Z, so +X is right and +Z is down in
/// the image).
fn top_camera(h: f32, fov_deg: f32) -> Camera {
    Camera {
        eye: Vec3::new(0.0, h, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: fov_deg.to_radians(),
        near: 0.05,
        far: h * 4.0,
    }
}

fn srgb_code(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    let c = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    c * 255.0
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize()
        .dot(b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

fn pixel(px: &[f32], w: u32, x: u32, y: u32) -> Vec4 {
    let i = ((y * w + x) * 4) as usize;
    Vec4::from_slice(&px[i..i + 4])
}

#[test]
fn metal_rough_spheres_match_the_spec_brdf() {
    let Some(ctx) = context("metal_rough_spheres_match_the_spec_brdf") else {
        return;
    };
    let worst = spheres_against_the_spec_brdf(
        &ctx,
        |_, row, col| procedural::metal_rough_sphere(row, col),
        false,
        |m, n, l, v| spec_brdf(m, m.ior, n, l, v),
    );
    eprintln!("metal-rough grid: worst error {worst:.2} codes (8-bit sRGB)");
    assert!(worst <= 2.0);
}

/// `KHR_materials_ior` alone and with `KHR_materials_specular`: dielectric spheres of IOR 1.0,
/// 1.2, 1.5, 1.8 and 2.5 (columns) at three roughnesses, then with a tinted specular colour and
/// a halved specular factor (rows), against the specification's BRDF with F₀ from the IOR.
#[test]
fn ior_spheres_match_the_spec_brdf() {
    let Some(ctx) = context("ior_spheres_match_the_spec_brdf") else {
        return;
    };
    let grid = |_: &mut SceneBuilder, row: u32, col: u32| Material {
        name: format!("ior {row} {col}"),
        base_color: Vec4::new(0.12, 0.1, 0.08, 1.0),
        ior: [1.0, 1.2, 1.5, 1.8, 2.5][col as usize],
        roughness: [0.2, 0.5, 0.8, 0.35, 0.35][row as usize],
        specular_color: if row >= 3 {
            Vec3::new(1.0, 0.6, 0.3)
        } else {
            Vec3::ONE
        },
        specular_factor: if row == 4 { 0.5 } else { 1.0 },
        ..Default::default()
    };
    let worst = spheres_against_the_spec_brdf(&ctx, grid, false, |m, n, l, v| spec_brdf(m, m.ior, n, l, v));
    eprintln!("IOR grid: worst error {worst:.2} codes (8-bit sRGB)");
    assert!(worst <= 2.0);
    // The negative control: the same render judged as if every IOR were 1.5 is far off.
    let ignored = spheres_against_the_spec_brdf(&ctx, grid, false, |m, n, l, v| spec_brdf(m, 1.5, n, l, v));
    eprintln!("IOR grid judged at IOR 1.5: worst error {ignored:.2} codes");
    assert!(ignored > 4.0, "the grid barely depends on the IOR: {ignored}");
}

/// The specification's BRDF · cos of `m` (its factors, no textures) at IOR `ior`.
fn spec_brdf(m: &Material, ior: f32, n: Vec3, l: Vec3, v: Vec3) -> Vec3 {
    gltf_brdf_cos_ior(
        m.base_color.truncate(),
        m.metallic,
        m.roughness,
        m.specular_color,
        m.specular_factor,
        ior,
        n,
        l,
        v,
    )
}

/// Renders a 5 x 5 grid of spheres with `material(builder, row, col)` under a directional light
/// (no ambient) and judges five pixels of each (around the centre, and with `highlights` five
/// more around the light's highlight and around two points toward the silhouette, n·v about 0.66) against
/// `truth(material, n, l, v)`, the BRDF · cos on the pixel's own ray; returns the worst error in
/// codes of 8-bit sRGB.
fn spheres_against_the_spec_brdf(
    ctx: &texmap::vk::Context,
    material: impl Fn(&mut SceneBuilder, u32, u32) -> Material,
    highlights: bool,
    truth: impl Fn(&Material, Vec3, Vec3, Vec3) -> Vec3,
) -> f32 {
    let light_dir = Vec3::new(-0.4, 0.6, 0.7).normalize();
    let light = Vec3::splat(2.0);
    let mut b = SceneBuilder::new();
    let ball = b.mesh(uv_sphere(0.4, 128, 64));
    let mut centres = Vec::new();
    for row in 0..5 {
        for col in 0..5 {
            let mat = material(&mut b, row, col);
            let m = b.material(mat);
            let p = Vec3::new(col as f32 - 2.0, row as f32 - 2.0, 0.0);
            b.object("sphere", ball, m, Mat4::from_translation(p));
            centres.push((row, col, p));
        }
    }
    let mut scene = b.build();
    scene.lights = vec![Light::Directional {
        direction: light_dir,
        color: light,
        casts_shadows: false,
    }];
    scene.ambient = Vec3::ZERO;
    scene.camera = Camera {
        eye: Vec3::new(0.0, 0.0, 14.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 30f32.to_radians(),
        near: 1.0,
        far: 40.0,
    };
    let (w, h) = (480, 480);
    let px = render_linear(ctx, scene.clone(), extent(w, h), 2, options(ViewMode::Lit)).unwrap();
    let bvh = Bvh::new(&scene);
    let vp = scene.camera.projection(1.0) * scene.camera.view();
    let to_pixel = |p: Vec3| {
        let ndc = vp.project_point3(p);
        (
            ((ndc.x * 0.5 + 0.5) * w as f32) as i32,
            ((ndc.y * 0.5 + 0.5) * h as f32) as i32,
        )
    };
    let mut worst = 0.0f32;
    for (k, &(row, col, c)) in centres.iter().enumerate() {
        // Pixels around the sphere's centre (and its highlight), each judged on its own ray.
        let mut spots = vec![to_pixel(c)];
        if highlights {
            let half = (light_dir + (scene.camera.eye - c).normalize()).normalize();
            spots.push(to_pixel(c + 0.4 * half));
            // Toward the silhouette on the lit and the dark side (n.v about 0.66).
            let w = (scene.camera.eye - c).normalize();
            let across = Vec3::Y.cross(w).normalize();
            for side in [-0.75f32, 0.75] {
                spots.push(to_pixel(
                    c + 0.4 * (across * side + w * (1.0 - side * side).sqrt()),
                ));
            }
        }
        for (cx, cy) in spots {
            for (dx, dy) in [(0i32, 0i32), (-3, 0), (3, 0), (0, -3), (0, 3)] {
                let (x, y) = ((cx + dx) as u32, (cy + dy) as u32);
                let (o, d) = camera_ray(&scene.camera, w, h, x, y);
                let hit = bvh.closest(o, d, 100.0).expect("the ray hits the sphere");
                assert_eq!(hit.object as usize, k);
                let m = &scene.materials[scene.objects[k].material];
                let truth = light * truth(m, hit.shading_normal, light_dir, -d);
                let got = pixel(&px, w, x, y).truncate();
                for ch in 0..3 {
                    let err = (srgb_code(got[ch]) - srgb_code(truth[ch])).abs();
                    if err > worst {
                        worst = err;
                        if err > 2.0 {
                            eprintln!(
                                "sphere m{row} r{col} ({x},{y}) ch{ch}: gpu {} truth {} ({err:.2} codes)",
                                got[ch], truth[ch]
                            );
                        }
                    }
                }
            }
        }
    }
    assert_clean(ctx);
    worst
}

/// `KHR_materials_clearcoat`: a grid of coated spheres, coat factor 0, 0.25, 0.5 and 1 (rows 0-3;
/// row 4 a coated metal, a coat factor and roughness from textures, and the coat over a rough
/// base) against the extension's layering of the specification's BRDF
/// (`reference::clearcoat_cos`), judged at the centres and the highlights. Negative control:
/// judged without the coat, the coated rows are far off.
#[test]
fn clearcoat_spheres_match_the_spec_layering() {
    let Some(ctx) = context("clearcoat_spheres_match_the_spec_layering") else {
        return;
    };
    // A texel of 128 / 255 in the coat's textures (R for the factor, G for the roughness).
    let texel = 128.0 / 255.0;
    let grid = |b: &mut SceneBuilder, row: u32, col: u32| {
        let mut m = Material {
            name: format!("coat {row} {col}"),
            base_color: Vec4::new(0.6, 0.1, 0.05, 1.0),
            roughness: 0.6,
            ..Default::default()
        };
        m.clearcoat.roughness = [0.15, 0.3, 0.5, 0.7, 1.0][col as usize];
        m.clearcoat.factor = [0.0, 0.25, 0.5, 1.0, 1.0][row as usize];
        if row == 4 {
            let constant = |b: &mut SceneBuilder| {
                let v = 128;
                b.texture(
                    procedural::checker_texture(4, 1, [v, v, v, 255], [v, v, v, 255]),
                    SamplerInfo::default(),
                )
            };
            match col {
                0 | 1 => {
                    m.metallic = 1.0;
                    m.roughness = 0.4;
                    m.base_color = Vec4::new(0.9, 0.7, 0.3, 1.0);
                }
                2 => m.clearcoat.texture = Some(constant(b)),
                // Transformed: its coordinates from the material block (no fragment_uv0).
                3 => {
                    let mut t = constant(b);
                    t.transform.scale = [2.0, 3.0];
                    t.transform.offset = [0.25, 0.5];
                    m.clearcoat.roughness_texture = Some(t);
                }
                _ => m.roughness = 1.0,
            }
        }
        m
    };
    let coated = |m: &Material, n: Vec3, l: Vec3, v: Vec3| {
        let c = &m.clearcoat;
        let factor = c.factor * if c.texture.is_some() { texel } else { 1.0 };
        let roughness = c.roughness * if c.roughness_texture.is_some() { texel } else { 1.0 };
        // The coat follows the geometric normal; on the sphere, the interpolated one.
        clearcoat_cos(spec_brdf(m, m.ior, n, l, v), factor, roughness, n, l, v)
    };
    let worst = spheres_against_the_spec_brdf(&ctx, grid, true, coated);
    eprintln!("clearcoat grid: worst error {worst:.2} codes (8-bit sRGB)");
    assert!(worst <= 2.0);
    let bare = spheres_against_the_spec_brdf(&ctx, grid, true, |m, n, l, v| spec_brdf(m, m.ior, n, l, v));
    eprintln!("clearcoat grid judged without the coat: worst error {bare:.2} codes");
    assert!(bare > 10.0, "the coat barely shows: {bare}");
}

/// `KHR_materials_sheen`: a grid of sheen colours (rows 0-3: none, grey, orange, white) and
/// roughnesses (columns), then a row with the colour and roughness from textures, a sheen over a
/// metal, and a sheen under a clear coat, against the extension's lobe and albedo scaling on the
/// CPU (`reference::sheen::sheen_cos`, its albedo by quadrature). Negative control: judged
/// without the sheen, the sheened rows are far off.
#[test]
fn sheen_spheres_match_the_spec_lobe_and_albedo_scaling() {
    use texmap::reference::sheen::sheen_cos;
    let Some(ctx) = context("sheen_spheres_match_the_spec_lobe_and_albedo_scaling") else {
        return;
    };
    // The textures' texel: 128 / 255, sRGB-decoded for the colour.
    let texel = 128.0 / 255.0;
    let texel_srgb = ((texel + 0.055) / 1.055f32).powf(2.4);
    let grid = |b: &mut SceneBuilder, row: u32, col: u32| {
        let mut m = Material {
            name: format!("sheen {row} {col}"),
            base_color: Vec4::new(0.1, 0.15, 0.5, 1.0),
            roughness: 0.7,
            ..Default::default()
        };
        m.sheen.roughness = [0.1, 0.3, 0.5, 0.7, 1.0][col as usize];
        m.sheen.color = [
            Vec3::ZERO,
            Vec3::splat(0.5),
            Vec3::new(1.0, 0.4, 0.1),
            Vec3::ONE,
            Vec3::new(0.9, 0.8, 0.7),
        ][row as usize];
        if row == 4 {
            let constant = |b: &mut SceneBuilder| {
                let v = 128;
                b.texture(
                    procedural::checker_texture(4, 1, [v, v, v, v], [v, v, v, v]),
                    SamplerInfo::default(),
                )
            };
            match col {
                0 => m.sheen.color_texture = Some(constant(b)),
                1 => m.sheen.roughness_texture = Some(constant(b)),
                2 => {
                    m.metallic = 1.0;
                    m.roughness = 0.4;
                }
                _ => {
                    m.clearcoat.factor = 1.0;
                    m.clearcoat.roughness = 0.3;
                }
            }
        }
        m
    };
    let sheened = |m: &Material, n: Vec3, l: Vec3, v: Vec3| {
        let sh = &m.sheen;
        let color = sh.color
            * if sh.color_texture.is_some() {
                texel_srgb
            } else {
                1.0
            };
        let rough = sh.roughness
            * if sh.roughness_texture.is_some() {
                texel
            } else {
                1.0
            };
        let under = sheen_cos(spec_brdf(m, m.ior, n, l, v), color, rough, n, l, v);
        match m.clearcoat.is_on() {
            true => clearcoat_cos(under, m.clearcoat.factor, m.clearcoat.roughness, n, l, v),
            false => under,
        }
    };
    let worst = spheres_against_the_spec_brdf(&ctx, grid, true, sheened);
    eprintln!("sheen grid: worst error {worst:.2} codes (8-bit sRGB)");
    assert!(worst <= 2.0);
    let bare = spheres_against_the_spec_brdf(&ctx, grid, true, |m, n, l, v| {
        let c = &m.clearcoat;
        let base = spec_brdf(m, m.ior, n, l, v);
        if c.is_on() {
            clearcoat_cos(base, c.factor, c.roughness, n, l, v)
        } else {
            base
        }
    });
    eprintln!("sheen grid judged without the sheen: worst error {bare:.2} codes");
    assert!(bare > 10.0, "the sheen barely shows: {bare}");
}

/// `KHR_materials_unlit`: an unlit sphere under a light, beside a lit one, shows its base colour
/// at every pixel in the lit view (no light, no shadow, no ambient); the flags survive an export
/// and import as the extensions.
#[test]
fn unlit_materials_show_their_base_colour_and_round_trip() {
    let Some(ctx) = context("unlit_materials_show_their_base_colour_and_round_trip") else {
        return;
    };
    let base = Vec4::new(0.7, 0.3, 0.2, 1.0);
    let mut b = SceneBuilder::new();
    let ball = b.mesh(uv_sphere(0.4, 64, 32));
    let unlit = b.material(Material {
        name: "unlit".into(),
        base_color: base,
        unlit: true,
        ..Default::default()
    });
    let lit = b.material(Material {
        name: "lit".into(),
        base_color: base,
        ior: 1.33,
        ..Default::default()
    });
    b.object(
        "unlit",
        ball,
        unlit,
        Mat4::from_translation(Vec3::new(-0.5, 0.0, 0.0)),
    );
    b.object("lit", ball, lit, Mat4::from_translation(Vec3::new(0.5, 0.0, 0.0)));
    b.lambertian_light(Light::sun(Vec3::new(0.3, 0.8, 0.5), Vec3::splat(2.0)))
        .ambient(Vec3::splat(0.2))
        .camera(Camera {
            eye: Vec3::new(0.0, 0.0, 4.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 0.6,
            near: 0.5,
            far: 10.0,
        });
    let scene = b.build();
    let (w, h) = (128, 64);
    let with_shadows = texmap::passes::lit::LitOptions {
        shadows: Some(texmap::passes::shadow::ShadowSettings::default()),
        ..options(ViewMode::Lit)
    };
    let px = render_linear(&ctx, scene.clone(), extent(w, h), 2, with_shadows).unwrap();
    // The spheres' centres project to x = w/2 ∓ ..., sampled over a small block each.
    let probe = |cx: u32| {
        let mut v = Vec::new();
        for y in h / 2 - 4..h / 2 + 4 {
            for x in cx - 4..cx + 4 {
                v.push(pixel(&px, w, x, y).truncate());
            }
        }
        v
    };
    let vp = scene.camera.projection(w as f32 / h as f32) * scene.camera.view();
    let at = |x: f32| ((vp.project_point3(Vec3::new(x, 0.0, 0.0)).x * 0.5 + 0.5) * w as f32) as u32;
    let unlit_px = probe(at(-0.5));
    let lit_px = probe(at(0.5));
    for p in &unlit_px {
        assert!(
            (*p - base.truncate()).abs().max_element() < 2e-3,
            "unlit pixel {p} vs base colour {base}"
        );
    }
    assert!(
        lit_px
            .iter()
            .any(|p| (*p - base.truncate()).abs().max_element() > 0.05),
        "the lit sphere should not show its bare base colour"
    );
    // Export and import: the unlit flag and the IOR come back.
    let dir = std::env::temp_dir().join(format!("texmap-unlit-{}", std::process::id()));
    let path = dir.join("unlit.gltf");
    texmap::scene::export::write_gltf(&scene, &path).unwrap();
    let back = texmap::scene::gltf::load(&path, Default::default()).unwrap();
    let find = |name: &str| back.materials.iter().find(|m| m.name == name).unwrap();
    assert!(find("unlit").unlit && !find("lit").unlit);
    assert_eq!(find("lit").ior, 1.33);
    assert_eq!(find("unlit").ior, 1.5);
    let _ = std::fs::remove_dir_all(&dir);
    assert_clean(&ctx);
}

#[test]
fn a_metallic_roughness_texture_switches_the_roughness_per_texel() {
    let Some(ctx) = context("a_metallic_roughness_texture_switches_the_roughness_per_texel") else {
        return;
    };
    let build = |rough: Option<u8>| {
        let mut b = SceneBuilder::new();
        let cells = 4;
        let tex = match rough {
            None => procedural::checker_texture(64, cells, [0, 255, 0, 255], [0, 40, 0, 255]),
            Some(g) => procedural::checker_texture(64, cells, [0, g, 0, 255], [0, g, 0, 255]),
        };
        let mr = b.texture(
            tex,
            SamplerInfo {
                mag_linear: false,
                min_linear: false,
                mip_linear: None,
                ..Default::default()
            },
        );
        let m = b.material(Material {
            base_color: Vec4::new(0.3, 0.3, 0.3, 1.0),
            roughness: 1.0,
            metallic: 0.0,
            metallic_roughness_texture: Some(mr),
            ..Default::default()
        });
        let p = b.mesh(plane(2.0, 1));
        b.object("plane", p, m, Mat4::IDENTITY);
        let mut s = b.build();
        // The mirror direction of the light passes near the image centre: a highlight that only
        // a smooth cell shows.
        s.lights = vec![Light::Directional {
            direction: Vec3::new(0.0, 1.0, 0.35).normalize(),
            color: Vec3::splat(3.0),
            casts_shadows: false,
        }];
        s.ambient = Vec3::ZERO;
        s.camera = Camera {
            eye: Vec3::new(0.0, 2.5, -0.9),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 40f32.to_radians(),
            near: 0.1,
            far: 10.0,
        };
        s
    };
    let (w, h) = (160, 160);
    let checker = render_linear(&ctx, build(None), extent(w, h), 2, options(ViewMode::Lit)).unwrap();
    let rough = render_linear(&ctx, build(Some(255)), extent(w, h), 2, options(ViewMode::Lit)).unwrap();
    let smooth = render_linear(&ctx, build(Some(40)), extent(w, h), 2, options(ViewMode::Lit)).unwrap();
    // Each pixel of the checker render equals one of the uniform renders; both occur, and the two
    // uniform renders differ clearly where the highlight is.
    let (mut as_rough, mut as_smooth, mut neither, mut differs) = (0, 0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let (c, r, s) = (
                pixel(&checker, w, x, y),
                pixel(&rough, w, x, y),
                pixel(&smooth, w, x, y),
            );
            let code = |v: Vec4| srgb_code(v.x);
            if (code(r) - code(s)).abs() < 4.0 {
                continue;
            }
            differs += 1;
            if (code(c) - code(r)).abs() <= 1.0 {
                as_rough += 1;
            } else if (code(c) - code(s)).abs() <= 1.0 {
                as_smooth += 1;
            } else {
                neither += 1;
            }
        }
    }
    eprintln!("checker: {differs} pixels where rough and smooth differ: {as_rough} rough, {as_smooth} smooth, {neither} neither (cell edges)");
    assert!(differs > 500, "the highlight is too small to judge: {differs}");
    assert!(as_rough > differs / 5 && as_smooth > differs / 5);
    assert!((neither as f32) < 0.1 * differs as f32, "{neither} of {differs}");
    assert_clean(&ctx);
}

/// The bump test's plane: 4 x 4 world units, one texture over it, seen from straight above.
fn bump_scene(height: ImageData, scale: f32, diff: BumpDiff) -> Scene {
    let mut s = procedural::bump_demo(Some(height), scale);
    s.objects.truncate(1);
    for m in &mut s.materials {
        m.bump_diff = diff;
    }
    s.camera = top_camera(4.0, 50.0);
    s
}

/// Mean and 99th-percentile angle (degrees) between the GPU's shaded normals and the analytic
/// normals n − S∇h of h = 0.5 + A sin(2πfu) sin(2πfv) on the 4 x 4 plane, over the pixels at
/// least `margin` (in u) inside its border.
fn bump_error(ctx: &texmap::vk::Context, height: ImageData, diff: BumpDiff) -> (f32, f32) {
    let (scale, a, f, size) = (0.08f32, 0.25f32, 4.0f32, 4.0f32);
    let scene = bump_scene(height, scale, diff);
    let (w, h) = (256, 256);
    let px = render_linear(ctx, scene.clone(), extent(w, h), 1, options(ViewMode::Normal)).unwrap();
    let mut errs = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let (o, d) = camera_ray(&scene.camera, w, h, x, y);
            let t = -o.y / d.y;
            let p = o + d * t;
            let (u, v) = ((p.x + size / 2.0) / size, (p.z + size / 2.0) / size);
            if !(0.03..=0.97).contains(&u) || !(0.03..=0.97).contains(&v) {
                continue;
            }
            let truth = texmap::reference::sine_bump_normal(u, v, a, f, size, scale);
            let got = pixel(&px, w, x, y).truncate();
            assert!(got.is_finite(), "non-finite normal at ({x},{y})");
            errs.push(angle_deg(got, truth));
        }
    }
    errs.sort_by(f32::total_cmp);
    let mean = errs.iter().sum::<f32>() / errs.len() as f32;
    (mean, errs[errs.len() * 99 / 100])
}

#[test]
fn bump_mapping_matches_the_analytic_normals() {
    let Some(ctx) = context("bump_mapping_matches_the_analytic_normals") else {
        return;
    };
    let mut report = String::new();
    let mut at = std::collections::HashMap::new();
    for (res, bits16) in [(256, true), (256, false), (64, true)] {
        for diff in [BumpDiff::Forward, BumpDiff::Central, BumpDiff::Screen] {
            let img = procedural::sine_height_texture(res, 4.0, 0.25, bits16);
            let (mean, p99) = bump_error(&ctx, img, diff);
            report += &format!(
                "{res}² {}-bit {diff:?}: mean {mean:.3}°, p99 {p99:.3}°\n",
                if bits16 { 16 } else { 8 }
            );
            at.insert((res, bits16, format!("{diff:?}")), mean);
        }
    }
    eprintln!("bump mapping against the analytic normals (slope up to 7.2°):\n{report}");
    let e = |res, bits, d: &str| at[&(res, bits, d.to_string())];
    // Central differences of a 16-bit 256² map: within a fraction of a degree.
    assert!(e(256, true, "Central") < 0.25, "{report}");
    // Forward differences are first order (the derivative is taken half a texel off).
    assert!(
        e(256, true, "Forward") > 1.5 * e(256, true, "Central"),
        "{report}"
    );
    // 8-bit heights quantise the slope: worse than 16-bit.
    assert!(e(256, false, "Central") > e(256, true, "Central"), "{report}");
    // A coarser map is worse.
    assert!(e(64, true, "Central") > e(256, true, "Central"), "{report}");
    // Every scheme stays within a degree or two of the truth on this smooth field.
    for ((res, bits, d), m) in &at {
        assert!(*m < 2.0, "{res} {bits} {d}: {m}\n{report}");
    }
    assert_clean(&ctx);
}

#[test]
fn degenerate_uvs_keep_the_normal_and_never_produce_nans() {
    let Some(ctx) = context("degenerate_uvs_keep_the_normal_and_never_produce_nans") else {
        return;
    };
    let mut scene = bump_scene(
        procedural::sine_height_texture(64, 4.0, 0.25, true),
        0.08,
        BumpDiff::Central,
    );
    for v in &mut scene.meshes[0].vertices {
        v.uv0 = [0.3, 0.3];
    }
    let (w, h) = (64, 64);
    let px = render_linear(&ctx, scene, extent(w, h), 1, options(ViewMode::Normal)).unwrap();
    let n = pixel(&px, w, 32, 32).truncate();
    assert!(px.iter().all(|c| c.is_finite()));
    assert!(
        angle_deg(n, Vec3::Y) < 0.1,
        "degenerate UVs bent the normal to {n}"
    );
    assert_clean(&ctx);
}

/// A plane whose UVs are transformed by `uv` (then MikkTSpace tangents), with a constant
/// tangent-space normal map of `ts` encoded in 8 bits (optionally through `encode`).
fn mapped_plane(ts: Vec3, uv: impl Fn([f32; 2]) -> [f32; 2], encode: impl Fn(f32) -> u8) -> (Scene, Vec3) {
    let mut mesh = plane(2.0, 1);
    for v in &mut mesh.vertices {
        v.uv0 = uv(v.uv0);
    }
    tangent::generate(&mut mesh, TangentMethod::MikkTSpace);
    // The analytic frame from one triangle: P_u and P_v; the bitangent points to decreasing v.
    let t = &mesh.indices[0..3];
    let p = |i: u32| Vec3::from(mesh.vertices[i as usize].position);
    let q = |i: u32| glam::Vec2::from(mesh.vertices[i as usize].uv0);
    let (d1, d2) = (p(t[1]) - p(t[0]), p(t[2]) - p(t[0]));
    let (e1, e2) = (q(t[1]) - q(t[0]), q(t[2]) - q(t[0]));
    let det = e1.x * e2.y - e2.x * e1.y;
    let pu = (d1 * e2.y - d2 * e1.y) / det;
    let pv = (d2 * e1.x - d1 * e2.x) / det;
    let truth = (pu.normalize() * ts.x - pv.normalize() * ts.y + Vec3::Y * ts.z).normalize();
    let n = ts.normalize();
    let c = |x: f32| encode(x * 0.5 + 0.5);
    let px: Vec<u8> = (0..16).flat_map(|_| [c(n.x), c(n.y), c(n.z), 255]).collect();
    let mut b = SceneBuilder::new();
    let tex = b.texture(ImageData::rgba8("tilted", 4, 4, px), SamplerInfo::default());
    let m = b.material(Material {
        normal_texture: Some(tex),
        ..Default::default()
    });
    let mesh = b.mesh(mesh);
    b.object("plane", mesh, m, Mat4::IDENTITY);
    let mut s = b.build();
    s.camera = top_camera(3.0, 40.0);
    (s, truth)
}

#[test]
fn normal_maps_follow_rotated_and_mirrored_uvs() {
    let Some(ctx) = context("normal_maps_follow_rotated_and_mirrored_uvs") else {
        return;
    };
    let ts = Vec3::new(0.45, 0.3, 1.0);
    let l = Vec3::new(-0.3, 0.8, 0.5).normalize();
    let unorm = |x: f32| (x * 255.0).round() as u8;
    let (w, h) = (32, 32);
    let measure = |scene: Scene, truth: Vec3| -> (f32, f32) {
        let px = render_linear(&ctx, scene, extent(w, h), 1, options(ViewMode::Normal)).unwrap();
        let n = pixel(&px, w, w / 2, h / 2).truncate();
        // N·L in 8-bit codes, and the angle.
        (
            (n.normalize().dot(l) - truth.dot(l)).abs() * 255.0,
            angle_deg(n, truth),
        )
    };
    type UvMap = fn([f32; 2]) -> [f32; 2];
    let cases: [(&str, UvMap); 4] = [
        ("identity", |[u, v]| [u, v]),
        ("rotated 90°", |[u, v]| [v, 1.0 - u]),
        ("rotated 270°", |[u, v]| [1.0 - v, u]),
        ("mirrored u", |[u, v]| [1.0 - u, v]),
    ];
    let mut report = String::new();
    for (name, f) in cases {
        let (scene, truth) = mapped_plane(ts, f, unorm);
        let (codes, deg) = measure(scene.clone(), truth);
        report += &format!("{name}: N·L off by {codes:.2} codes, {deg:.2}°\n");
        assert!(codes <= 1.0, "{name}: {codes} codes\n{report}");
        // Negative controls: the green channel flipped; the handedness ignored (w = +1).
        let (flipped, _) = mapped_plane(Vec3::new(ts.x, -ts.y, ts.z), f, unorm);
        let (c_flip, _) = measure(flipped, truth);
        let mut unhanded = scene;
        for v in &mut unhanded.meshes[0].vertices {
            v.tangent[3] = 1.0;
        }
        let (c_hand, _) = measure(unhanded, truth);
        report += &format!("  controls: flipped green {c_flip:.1} codes, handedness ignored {c_hand:.1}\n");
        assert!(c_flip > 10.0, "flipped green passes: {c_flip}\n{report}");
        if name == "mirrored u" {
            assert!(c_hand > 10.0, "ignored handedness passes: {c_hand}\n{report}");
        }
    }
    // A normal map sampled as sRGB: its codes decoded as colour, not as vectors.
    let srgb_decoded = |x: f32| {
        let c = (x * 255.0).round() / 255.0;
        let l = if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        };
        (l * 255.0).round() as u8
    };
    let (scene, truth) = mapped_plane(ts, |uv| uv, srgb_decoded);
    let (c_srgb, _) = measure(scene, truth);
    report += &format!("sRGB-sampled map: {c_srgb:.1} codes\n");
    eprintln!("{report}");
    assert!(c_srgb > 10.0, "sRGB sampling passes: {c_srgb}\n{report}");
    assert_clean(&ctx);
}

#[test]
fn bump_and_the_normal_map_baked_from_it_agree() {
    let Some(ctx) = context("bump_and_the_normal_map_baked_from_it_agree") else {
        return;
    };
    let height = procedural::sine_height_texture(256, 3.0, 0.25, true);
    let scale = 0.08;
    let demo = procedural::normal_mapping_demo(&height, scale);
    // Each patch alone at the origin, seen from straight above.
    let patch = |i: usize| {
        let mut s = demo.clone();
        s.objects = vec![s.objects[i].clone()];
        s.objects[0].transform = Mat4::IDENTITY;
        s.camera = top_camera(1.8, 45.0);
        s
    };
    let (w, h) = (192, 192);
    let bump = render_linear(&ctx, patch(0), extent(w, h), 1, options(ViewMode::Normal)).unwrap();
    let mapped = render_linear(&ctx, patch(1), extent(w, h), 1, options(ViewMode::Normal)).unwrap();
    let geometry = render_linear(&ctx, patch(2), extent(w, h), 1, options(ViewMode::Normal)).unwrap();
    let mut errs = Vec::new();
    let mut geo = Vec::new();
    let mut tilt = 0.0f32;
    for y in 24..h - 24 {
        for x in 24..w - 24 {
            let (a, b, g) = (
                pixel(&bump, w, x, y),
                pixel(&mapped, w, x, y),
                pixel(&geometry, w, x, y),
            );
            if a.w == 0.0 || b.w == 0.0 {
                continue;
            }
            errs.push(angle_deg(a.truncate(), b.truncate()));
            geo.push(angle_deg(a.truncate(), g.truncate()));
            tilt = tilt.max(angle_deg(a.truncate(), Vec3::Y));
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    errs.sort_by(f32::total_cmp);
    let p95 = errs[errs.len() * 95 / 100];
    eprintln!(
        "bump vs baked normal map: mean {:.3}°, p95 {p95:.3}° (max tilt {tilt:.1}°); bump vs displaced geometry: mean {:.3}°",
        mean(&errs),
        mean(&geo)
    );
    assert!(tilt > 5.0, "the field is too flat to judge");
    assert!(mean(&errs) < 1.0 && p95 < 1.5, "mean {} p95 {p95}", mean(&errs));
    assert!(mean(&geo) < 1.5, "geometry {}", mean(&geo));
    assert_clean(&ctx);
}

#[test]
fn baked_light_maps_match_live_lighting() {
    let Some(ctx) = context("baked_light_maps_match_live_lighting") else {
        return;
    };
    // The light-map scene without its box: the point light over the floor, nothing else.
    let mut scene = procedural::lightmap_demo();
    scene.objects.truncate(1);
    scene.lights.truncate(1);
    scene.ambient = Vec3::ZERO;
    for m in &mut scene.materials {
        m.checker = 0.0;
        m.specular_factor = 0.0;
    }
    scene.camera = top_camera(7.0, 50.0);
    let (w, h) = (200, 200);
    let mut live = scene.clone();
    live.light_bake = vec![LightBake::Live];
    let live_px = render_linear(&ctx, live, extent(w, h), 1, options(ViewMode::Lit)).unwrap();
    let settings = texmap::bake::BakeSettings {
        resolution: 256,
        ..Default::default()
    };
    let lights = texmap::bake::baked_lights(&scene);
    let maps = texmap::bake::bake_scene(&scene, &lights, &[], &settings, &|_| {}).unwrap();
    texmap::bake::apply_light_maps(&mut scene, &maps).unwrap();
    let baked_px = render_linear(&ctx, scene.clone(), extent(w, h), 1, options(ViewMode::Lit)).unwrap();
    // Negative control: a light-mapped floor that also evaluates the light live doubles it.
    let mut both = scene.clone();
    both.light_bake = vec![LightBake::Both];
    let both_px = render_linear(&ctx, both, extent(w, h), 1, options(ViewMode::Lit)).unwrap();
    let (mut worst, mut sum, mut n, mut doubled) = (0.0f32, 0.0f32, 0, 0.0f32);
    for y in 0..h {
        for x in 0..w {
            let (o, d) = camera_ray(&scene.camera, w, h, x, y);
            let p = o + d * (-o.y / d.y);
            if p.x.abs() > 2.8 || p.z.abs() > 2.8 {
                continue;
            }
            let (a, b, c) = (
                pixel(&live_px, w, x, y).x,
                pixel(&baked_px, w, x, y).x,
                pixel(&both_px, w, x, y).x,
            );
            let rel = (b - a).abs() / a.max(1e-4);
            worst = worst.max(rel);
            sum += rel;
            n += 1;
            doubled += c / a.max(1e-4);
        }
    }
    let mean = sum / n as f32;
    eprintln!(
        "light map vs live: mean {:.3}%, worst {:.3}% over {n} floor pixels; baked + live: {:.2}x",
        mean * 100.0,
        worst * 100.0,
        doubled / n as f32
    );
    assert!(worst <= 0.02, "baked and live differ by {worst}");
    assert!((doubled / n as f32 - 2.0).abs() < 0.05);
    assert_clean(&ctx);
}

/// A 1 x 1 plane seen from above filling `pixels` pixels, textured with `img` on MASK.
fn cut_out_scene(img: ImageData, mips: texmap::scene::AlphaMips, fov: f32, nearest: bool) -> Scene {
    let mut b = SceneBuilder::new();
    let tex = b.texture(
        img,
        SamplerInfo {
            wrap: [Wrap::Clamp; 2],
            mag_linear: !nearest,
            min_linear: !nearest,
            mip_linear: Some(!nearest),
        },
    );
    let m = b.material(Material {
        base_color: Vec4::ONE,
        base_color_texture: Some(tex),
        alpha_mode: AlphaMode::Mask,
        alpha_cutoff: 0.5,
        alpha_mips: mips,
        ..Default::default()
    });
    let p = b.mesh(plane(1.0, 1));
    b.object("card", p, m, Mat4::IDENTITY);
    let mut s = b.build();
    s.camera = top_camera(0.5 / (fov.to_radians() * 0.5).tan(), fov);
    s
}

#[test]
fn alpha_tested_edges_and_coverage_across_mips() {
    let Some(ctx) = context("alpha_tested_edges_and_coverage_across_mips") else {
        return;
    };
    // A ramp alpha = u over 64 texels seen at 4 pixels a texel: the cut edge lies at u = 0.5.
    let n = 64u32;
    let ramp: Vec<u8> = (0..n * n)
        .flat_map(|i| {
            let x = i % n;
            let a = ((x as f32 + 0.5) / n as f32 * 255.0).round() as u8;
            [255, 255, 255, a]
        })
        .collect();
    let (w, h) = (256, 256);
    let scene = cut_out_scene(
        ImageData::rgba8("ramp", n, n, ramp),
        texmap::scene::AlphaMips::Coverage,
        40.0,
        false,
    );
    let px = render_linear(&ctx, scene.clone(), extent(w, h), 1, options(ViewMode::Unlit)).unwrap();
    let y = h / 2;
    let first_kept = (0..w)
        .find(|&x| pixel(&px, w, x, y).x > 0.5)
        .expect("something is kept");
    let (o, d) = camera_ray(&scene.camera, w, h, first_kept, y);
    let u = (o + d * (-o.y / d.y)).x + 0.5;
    let texel_error = (u - 0.5).abs() * n as f32;
    eprintln!("ramp cut edge at u = {u:.4} ({texel_error:.2} texels from 0.5)");
    assert!(texel_error <= 1.0);

    // Coverage of a foliage cut-out drawn 16x minified (mip 4): kept pixels over the card. With
    // nearest texels and mips every pixel is one texel of level 4, so the image is that level's
    // alpha test; with the default trilinear sampler the pixels read the level bilinearly
    // wherever they fall, so the card is drawn at four sub-pixel offsets (0, ¼, ½, ¾ of a pixel)
    // and the kept fraction averaged.
    let leaves = procedural::leaf_texture(512, 24.0);
    let c0 = texmap::scene::mips::coverage(&leaves.rgba8, 0.5, 1.0);
    let (w, h) = (32, 32);
    let kept = |mips, nearest: bool| {
        let offsets = if nearest { 1 } else { 4 };
        let mut sum = 0.0;
        for k in 0..offsets {
            let mut s = cut_out_scene(leaves.clone(), mips, 40.0, nearest);
            // A pixel is 1/32 of the card.
            let d = k as f32 * 0.25 / w as f32;
            s.objects[0].transform = Mat4::from_translation(Vec3::new(d, 0.0, d)) * s.objects[0].transform;
            let px = render_linear(&ctx, s, extent(w, h), 1, options(ViewMode::Unlit)).unwrap();
            // Kept fragments show the leaves' green; discarded ones the black background. The
            // card's outermost pixel ring is left out (partly covered once the card moves).
            let inner: Vec<u32> = (1..h - 1)
                .flat_map(|y| (1..w - 1).map(move |x| y * w + x))
                .collect();
            let inside = inner.iter().filter(|&&i| px[i as usize * 4 + 1] > 0.02).count();
            sum += inside as f32 / inner.len() as f32;
        }
        sum / offsets as f32
    };
    use texmap::scene::AlphaMips::{Coverage, Plain};
    let (coverage, plain) = (kept(Coverage, true), kept(Plain, true));
    let (coverage_tri, plain_tri) = (kept(Coverage, false), kept(Plain, false));
    eprintln!(
        "cut-out at mip 4: level-0 coverage {c0:.3}; nearest texels: coverage mips {coverage:.3}, plain \
         {plain:.3}; trilinear: coverage mips {coverage_tri:.3}, plain {plain_tri:.3}"
    );
    assert!(
        (coverage - c0).abs() <= 0.05 * c0,
        "coverage mips {coverage} vs {c0}"
    );
    assert!(
        plain < 0.75 * c0,
        "plain mips should lose coverage: {plain} vs {c0}"
    );
    // Plain mips lose coverage and coverage mips keep it (Mesa 25's lavapipe keeps more with
    // plain mips than 22.3, which blends levels more).
    assert!(
        (coverage_tri - c0).abs() <= 0.05 * c0,
        "trilinear: coverage mips {coverage_tri} vs {c0}"
    );
    assert!(
        plain_tri < 0.75 * coverage_tri,
        "trilinear: plain {plain_tri} vs coverage {coverage_tri}"
    );
    assert_clean(&ctx);
}

#[test]
fn alpha_tested_shadows_match_the_ray_caster_with_the_alpha_test() {
    let Some(ctx) = context("alpha_tested_shadows_match_the_ray_caster_with_the_alpha_test") else {
        return;
    };
    use texmap::passes::lit::render_rgba8_with;
    use texmap::reference::shadow_reference;
    // A fence card of 8 opaque bars (alpha 1 / 0 stripes) standing on a floor, the sun behind
    // it: the floor shows the bars' shadows.
    let n = 64u32;
    let bars: Vec<u8> = (0..n * n)
        .flat_map(|i| [200, 200, 200, if (i % n) / 4 % 2 == 0 { 255 } else { 0 }])
        .collect();
    let mut b = SceneBuilder::new();
    let tex = b.texture(
        ImageData::rgba8("bars", n, n, bars),
        SamplerInfo {
            wrap: [Wrap::Clamp; 2],
            ..Default::default()
        },
    );
    let fence = b.material(Material {
        base_color_texture: Some(tex),
        alpha_mode: AlphaMode::Mask,
        double_sided: true,
        ..Default::default()
    });
    let floor = b.material(Material::color("floor", Vec3::splat(0.8), 0.8));
    let card = b.mesh(plane(2.0, 1));
    let ground = b.mesh(plane(8.0, 1));
    b.object("floor", ground, floor, Mat4::IDENTITY);
    b.object(
        "fence",
        card,
        fence,
        Mat4::from_translation(Vec3::new(0.0, 1.2, 0.0)) * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
    );
    let mut scene = b.build();
    scene.lights = vec![Light::sun(Vec3::new(0.0, 0.75, 0.6), Vec3::splat(3.0))];
    scene.camera = Camera {
        eye: Vec3::new(0.0, 7.0, -2.0),
        target: Vec3::new(0.0, 0.0, -1.6),
        up: Vec3::NEG_Z,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 30.0,
    };
    let (w, h) = (240, 240);
    let opts = LitOptions {
        shadows: Some(texmap::view::ShadowSettings {
            size: 2048,
            ..Default::default()
        }),
        view: ViewMode::Shadow,
        ..Default::default()
    };
    let img = render_rgba8_with(&ctx, scene.clone(), extent(w, h), 1, opts).unwrap();
    let vis: Vec<f32> = img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect();
    let bvh = Bvh::new(&scene);
    let truth = shadow_reference(&scene, &bvh, &scene.lights[0], w, h);
    let (bad, count) = truth.mismatch(&vis, 2);
    // Negative control: the ray caster without the alpha test (the card a solid slab).
    let mut solid = scene.clone();
    solid.materials[fence].alpha_mode = AlphaMode::Opaque;
    let solid_truth = shadow_reference(&solid, &Bvh::new(&solid), &solid.lights[0], w, h);
    let (bad_solid, _) = solid_truth.mismatch(&vis, 2);
    let shadowed = truth
        .visibility
        .iter()
        .zip(&truth.light_facing)
        .filter(|(v, f)| **f && **v < 0.5)
        .count();
    eprintln!(
        "alpha-tested shadows: {:.3}% of {count} pixels differ from the alpha-tested ray caster, \
         {:.1}% from a solid card; {shadowed} shadowed pixels",
        bad * 100.0,
        bad_solid * 100.0
    );
    assert!(shadowed > 1000, "the bars' shadows must be on screen: {shadowed}");
    assert!(bad < 0.01, "{bad}");
    assert!(
        bad_solid > 0.02 && bad_solid > 20.0 * bad,
        "the solid-card control passes: {bad_solid}"
    );
    assert_clean(&ctx);
}

#[test]
fn object_space_normal_maps_turn_with_the_object() {
    let Some(ctx) = context("object_space_normal_maps_turn_with_the_object") else {
        return;
    };
    // A constant object-space normal (0.3, 0.9, 0.3) on a plane turned 30° about Z and scaled
    // non-uniformly: the shaded normal is the inverse transpose of the model times it.
    let o = Vec3::new(0.3, 0.9, 0.3).normalize();
    let e = |c: f32| ((c * 0.5 + 0.5) * 255.0).round() as u8;
    let px: Vec<u8> = (0..16).flat_map(|_| [e(o.x), e(o.y), e(o.z), 255]).collect();
    let mut b = SceneBuilder::new();
    let tex = b.texture(
        ImageData::rgba8("object normals", 4, 4, px),
        SamplerInfo::default(),
    );
    let m = b.material(Material {
        normal_texture: Some(tex),
        normal_space: texmap::scene::NormalSpace::Object,
        ..Default::default()
    });
    let mesh = b.mesh(plane(2.0, 1));
    let model = Mat4::from_rotation_z(30f32.to_radians()) * Mat4::from_scale(Vec3::new(1.0, 2.0, 0.5));
    b.object("plane", mesh, m, model);
    let mut s = b.build();
    s.camera = Camera {
        eye: Vec3::new(-1.5, 3.0, 0.2),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 40f32.to_radians(),
        near: 0.1,
        far: 10.0,
    };
    let decoded = Vec3::new(e(o.x) as f32, e(o.y) as f32, e(o.z) as f32) / 255.0 * 2.0 - Vec3::ONE;
    let truth = (glam::Mat3::from_mat4(model).inverse().transpose() * decoded).normalize();
    let (w, h) = (32, 32);
    let got = pixel(
        &render_linear(&ctx, s.clone(), extent(w, h), 1, options(ViewMode::Normal)).unwrap(),
        w,
        w / 2,
        h / 2,
    )
    .truncate();
    // Control: the same map read as tangent space.
    s.materials[m].normal_space = texmap::scene::NormalSpace::Tangent;
    let tangent = pixel(
        &render_linear(&ctx, s, extent(w, h), 1, options(ViewMode::Normal)).unwrap(),
        w,
        w / 2,
        h / 2,
    )
    .truncate();
    eprintln!(
        "object-space normal map: {:.3}° from the transformed normal; read as tangent space: {:.1}°",
        angle_deg(got, truth),
        angle_deg(tangent, truth)
    );
    assert!(angle_deg(got, truth) < 0.2);
    assert!(angle_deg(tangent, truth) > 5.0);
    assert_clean(&ctx);
}

/// The draw's values (material factors, camera, ambient, exposure, the first lights) read from
/// the uniform blocks or passed as flat varyings from the vertex stage give the same image bit
/// for bit: in the lighting pass with every light kind and more lights than the varyings carry
/// (the rest read from the block), shadows, a textured and a checkered material, and in the
/// mirror pass (cube and sphere-map lookups).
#[test]
fn draw_values_in_varyings_match_the_uniform_blocks() {
    use texmap::passes::forward::DrawValues;
    use texmap::passes::reflect::{Lookup, ReflectionSettings};
    use texmap::passes::shadow::ShadowSettings;
    let Some(ctx) = context("draw_values_in_varyings_match_the_uniform_blocks") else {
        return;
    };
    let mut lit = procedural::reflection_demo(0.3, true);
    lit.lights.extend([
        Light::Point {
            position: Vec3::new(1.5, 2.0, 1.0),
            color: Vec3::new(4.0, 2.0, 1.0),
            range: Some(8.0),
            casts_shadows: true,
        },
        Light::Spot {
            position: Vec3::new(-2.0, 3.0, 2.0),
            direction: Vec3::new(0.5, -1.0, -0.4).normalize(),
            color: Vec3::new(1.0, 3.0, 6.0),
            range: None,
            inner_cone: 0.3,
            outer_cone: 0.6,
            casts_shadows: true,
        },
        Light::Point {
            position: Vec3::new(-1.0, 0.8, -2.0),
            color: Vec3::new(0.5, 3.0, 0.5),
            range: None,
            casts_shadows: false,
        },
        Light::Directional {
            direction: Vec3::new(0.3, 0.4, -0.9).normalize(),
            color: Vec3::splat(0.3),
            casts_shadows: false,
        },
    ]);
    let cases = [
        ("material demo", procedural::material_demo(), None),
        ("reflections, 5 lights, cube", lit.clone(), Some(Lookup::Cube)),
        ("reflections, 5 lights, sphere map", lit, Some(Lookup::SphereMap)),
    ];
    for (name, scene, lookup) in cases {
        let render = |draw_values| {
            let options = LitOptions {
                shadows: Some(ShadowSettings {
                    size: 256,
                    ..Default::default()
                }),
                reflections: lookup.map(|lookup| ReflectionSettings {
                    face_size: 64,
                    lookup,
                    ..Default::default()
                }),
                draw_values,
                ..Default::default()
            };
            render_linear(&ctx, scene.clone(), extent(160, 120), 2, options).unwrap()
        };
        let uniforms = render(DrawValues::Uniforms);
        let varyings = render(DrawValues::Varyings);
        assert!(uniforms.iter().all(|v| v.is_finite()), "{name}: NaN");
        let differ = uniforms
            .iter()
            .zip(&varyings)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(
            differ, 0,
            "{name}: {differ} channels differ between uniform blocks and varyings"
        );
        // Not a blank image on both sides: the scene is lit.
        let lit_px = uniforms.chunks(4).filter(|p| p[0] + p[1] + p[2] > 0.05).count();
        assert!(lit_px > 160 * 120 / 4, "{name}: only {lit_px} lit pixels");
    }
    assert_clean(&ctx);
}
