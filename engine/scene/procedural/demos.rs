//! The embedded scenes: the samples', tests' and bench's (re-exported by `scene::procedural`).

use std::f32::consts::TAU;

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};

use super::*;
use crate::scene::{Camera, ImageData, Light, Material, SamplerInfo, Scene, TextureRef, UvTransform, Wrap};

/// The embedded scene of the first lit sample: a checkered ground plane, three boxes and a
/// sphere under one directional light. `time` (seconds) turns the tall box.
pub fn forward_demo(time: f32) -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.45, 0.8, 0.4), Vec3::splat(1.0)))
        .camera(Camera {
            eye: Vec3::new(5.5, 4.0, 7.0),
            target: Vec3::new(0.0, 0.6, 0.0),
            up: Vec3::Y,
            fov_y: 45f32.to_radians(),
            near: 0.1,
            far: 50.0,
        })
        .ambient(Vec3::splat(0.12));
    let ground = b.mesh(plane(12.0, 8));
    let cube = b.mesh(cuboid(Vec3::ONE));
    let sphere = b.mesh(uv_sphere(1.0, 48, 24));
    let ground_mat = b.material(Material {
        name: "ground".into(),
        base_color: Vec4::new(0.75, 0.75, 0.72, 1.0),
        checker: 12.0,
        roughness: 0.9,
        specular_factor: 0.2,
        ..Default::default()
    });
    b.object("ground", ground, ground_mat, Mat4::IDENTITY);
    let boxes = [
        (
            Vec3::new(-1.8, 0.5, -0.6),
            Vec3::ONE,
            0.3,
            Vec3::new(0.8, 0.25, 0.2),
        ),
        (
            Vec3::new(1.6, 0.35, 1.2),
            Vec3::splat(0.7),
            -0.5,
            Vec3::new(0.2, 0.45, 0.85),
        ),
        (
            Vec3::new(0.4, 1.0, -2.2),
            Vec3::new(0.8, 2.0, 0.8),
            0.8 + time * 0.5,
            Vec3::new(0.3, 0.7, 0.3),
        ),
    ];
    for (i, (pos, size, yaw, color)) in boxes.into_iter().enumerate() {
        let m = b.material(Material::color(&format!("box {i}"), color, 0.55));
        b.object(
            &format!("box {i}"),
            cube,
            m,
            Mat4::from_translation(pos) * Mat4::from_rotation_y(yaw) * Mat4::from_scale(size),
        );
    }
    let gold = b.material(Material {
        specular_factor: 1.0,
        ..Material::color("sphere", Vec3::new(0.9, 0.8, 0.3), 0.35)
    });
    b.object(
        "sphere",
        sphere,
        gold,
        Mat4::from_translation(Vec3::new(0.0, 0.8, 0.9)) * Mat4::from_scale(Vec3::splat(0.8)),
    );
    b.build()
}

/// The embedded texture-mapping demo: a checker-textured ground, a brick wall with a normal map
/// from its height field, a normal-mapped torus and cylinder, and a textured sphere, under a
/// directional and a point light.
pub fn material_demo() -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.4, 0.75, 0.55), Vec3::splat(0.9)))
        .lambertian_light(Light::Point {
            position: Vec3::new(1.5, 2.0, 2.5),
            color: Vec3::new(4.0, 3.6, 3.0),
            range: Some(12.0),
            casts_shadows: false,
        })
        .camera(Camera {
            eye: Vec3::new(0.0, 2.6, 6.5),
            target: Vec3::new(0.0, 0.9, 0.0),
            up: Vec3::Y,
            fov_y: 45f32.to_radians(),
            near: 0.1,
            far: 40.0,
        })
        .ambient(Vec3::splat(0.1));
    let checker = b.texture(
        checker_texture(256, 8, [230, 230, 225, 255], [90, 95, 105, 255]),
        SamplerInfo::default(),
    );
    let height = brick_height_texture(256, 8);
    let normals = b.texture(normal_from_height(&height, 6.0), SamplerInfo::default());
    let bricks_color = {
        let mut c = height.clone();
        for px in c.rgba8.chunks_exact_mut(4) {
            let h = px[0] as f32 / 255.0;
            let (r, g, bl) = (150.0 + 60.0 * h, 70.0 + 30.0 * h, 50.0 + 20.0 * h);
            let mortar = 1.0 - h;
            px[0] = (r * (1.0 - mortar) + 180.0 * mortar) as u8;
            px[1] = (g * (1.0 - mortar) + 175.0 * mortar) as u8;
            px[2] = (bl * (1.0 - mortar) + 165.0 * mortar) as u8;
        }
        c.name = "brick colour".into();
        b.texture(c, SamplerInfo::default())
    };
    let ground_tex = TextureRef {
        transform: UvTransform {
            scale: [4.0, 4.0],
            ..Default::default()
        },
        ..checker
    };
    let ground = b.material(Material {
        name: "ground".into(),
        base_color: Vec4::ONE,
        base_color_texture: Some(ground_tex),
        roughness: 0.8,
        ..Default::default()
    });
    let brick = b.material(Material {
        name: "brick".into(),
        base_color: Vec4::ONE,
        base_color_texture: Some(bricks_color),
        normal_texture: Some(normals),
        roughness: 0.7,
        ..Default::default()
    });
    let bumpy = b.material(Material {
        name: "bumpy metal".into(),
        base_color: Vec4::new(0.8, 0.75, 0.7, 1.0),
        normal_texture: Some(normals),
        metallic: 0.6,
        roughness: 0.35,
        ..Default::default()
    });
    let ball = b.material(Material {
        name: "checker ball".into(),
        base_color: Vec4::new(0.9, 0.5, 0.3, 1.0),
        base_color_texture: Some(checker),
        roughness: 0.3,
        ..Default::default()
    });
    let plane_mesh = b.mesh(plane(10.0, 4));
    let wall = b.mesh(cuboid(Vec3::new(4.0, 2.0, 0.3)));
    let torus_mesh = b.mesh(torus(0.6, 0.25, 48, 24));
    let cyl = b.mesh(cylinder(0.45, 1.2, 32));
    let sphere = b.mesh(uv_sphere(0.55, 48, 24));
    b.object("ground", plane_mesh, ground, Mat4::IDENTITY)
        .object(
            "wall",
            wall,
            brick,
            Mat4::from_translation(Vec3::new(0.0, 1.0, -1.8)),
        )
        .object(
            "torus",
            torus_mesh,
            bumpy,
            Mat4::from_translation(Vec3::new(-1.7, 0.85, 0.2)) * Mat4::from_rotation_x(1.1),
        )
        .object(
            "cylinder",
            cyl,
            bumpy,
            Mat4::from_translation(Vec3::new(1.7, 0.6, 0.3)),
        )
        .object(
            "sphere",
            sphere,
            ball,
            Mat4::from_translation(Vec3::new(0.0, 0.55, 0.8)),
        );
    b.build()
}

/// The light of [`shadow_demo`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShadowLight {
    /// A sun from the upper left.
    #[default]
    Directional,
    /// A spot light above the scene, 40° half-angle.
    Spot,
    /// A point light above the scene.
    Point,
}

/// The forward demo's objects under one shadow-casting light of `kind`.
pub fn shadow_demo(kind: ShadowLight) -> Scene {
    let mut s = forward_demo(0.0);
    s.lights = vec![lambertian_units(match kind {
        ShadowLight::Directional => Light::sun(Vec3::new(-0.45, 0.8, 0.4), Vec3::ONE),
        ShadowLight::Spot => {
            let position = Vec3::new(-2.5, 6.0, 2.5);
            Light::Spot {
                position,
                direction: (Vec3::new(0.0, 0.5, 0.0) - position).normalize(),
                color: Vec3::splat(45.0),
                range: None,
                inner_cone: 30f32.to_radians(),
                outer_cone: 40f32.to_radians(),
                casts_shadows: true,
            }
        }
        ShadowLight::Point => Light::Point {
            position: Vec3::new(-1.0, 3.5, 1.5),
            color: Vec3::splat(14.0),
            range: None,
            casts_shadows: true,
        },
    })];
    s
}

/// The embedded depth-of-field scene: a checkered ground and a row of spheres and boxes
/// receding from the camera, focused on the middle sphere (the camera's target).
pub fn depth_of_field_demo() -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.4, 0.8, 0.45), Vec3::ONE))
        .camera(Camera {
            eye: Vec3::new(1.6, 1.1, 7.5),
            target: Vec3::new(0.0, 0.5, -4.0),
            up: Vec3::Y,
            fov_y: 35f32.to_radians(),
            near: 0.1,
            far: 60.0,
        })
        .ambient(Vec3::splat(0.12));
    let ground = b.mesh(plane(30.0, 8));
    let ground_mat = b.material(Material {
        name: "ground".into(),
        base_color: Vec4::new(0.75, 0.75, 0.72, 1.0),
        checker: 30.0,
        roughness: 0.9,
        specular_factor: 0.2,
        ..Default::default()
    });
    b.object("ground", ground, ground_mat, Mat4::IDENTITY);
    let sphere = b.mesh(uv_sphere(0.5, 40, 20));
    let cube = b.mesh(cuboid(Vec3::splat(0.8)));
    let colors = [
        Vec3::new(0.85, 0.25, 0.2),
        Vec3::new(0.9, 0.75, 0.2),
        Vec3::new(0.25, 0.7, 0.3),
        Vec3::new(0.2, 0.45, 0.85),
        Vec3::new(0.6, 0.3, 0.8),
    ];
    for (i, c) in colors.into_iter().enumerate() {
        let z = 4.0 - 4.0 * i as f32;
        let x = -0.9 + 0.45 * i as f32;
        let m = b.material(Material::color(&format!("sphere {i}"), c, 0.35));
        b.object(
            &format!("sphere {i}"),
            sphere,
            m,
            Mat4::from_translation(Vec3::new(x, 0.5, z)),
        );
        let m = b.material(Material::color(&format!("box {i}"), c * 0.6, 0.6));
        b.object(
            &format!("box {i}"),
            cube,
            m,
            Mat4::from_translation(Vec3::new(x + 1.3, 0.4, z - 0.5)) * Mat4::from_rotation_y(0.5 * i as f32),
        );
    }
    b.build()
}

/// The embedded reflection scene at `time` seconds: a mirror sphere and a mirror torus on a
/// checkered ground among coloured boxes circling them (`with_torus` false: the sphere alone).
pub fn reflection_demo(time: f32, with_torus: bool) -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.45, 0.8, 0.4), Vec3::ONE))
        .camera(Camera {
            eye: Vec3::new(4.5, 3.0, 6.5),
            target: Vec3::new(0.0, 1.0, 0.0),
            up: Vec3::Y,
            fov_y: 45f32.to_radians(),
            near: 0.1,
            far: 60.0,
        })
        .ambient(Vec3::splat(0.15));
    let ground = b.mesh(plane(16.0, 8));
    let ground_mat = b.material(Material {
        name: "ground".into(),
        base_color: Vec4::new(0.75, 0.75, 0.72, 1.0),
        checker: 16.0,
        roughness: 0.9,
        specular_factor: 0.2,
        ..Default::default()
    });
    b.object("ground", ground, ground_mat, Mat4::IDENTITY);
    let sphere = b.mesh(uv_sphere(1.0, 64, 32));
    let chrome = b.material(mirror_material("mirror", Vec3::splat(0.95)));
    b.object(
        "mirror sphere",
        sphere,
        chrome,
        Mat4::from_translation(Vec3::new(0.0, 1.1, 0.0)),
    );
    if with_torus {
        let torus = b.mesh(torus(0.8, 0.28, 64, 24));
        let gold = b.material(mirror_material("gold mirror", Vec3::new(1.0, 0.8, 0.45)));
        b.object(
            "mirror torus",
            torus,
            gold,
            Mat4::from_translation(Vec3::new(2.6, 1.1, -1.2)) * Mat4::from_rotation_x(1.2),
        );
    }
    let cube = b.mesh(cuboid(Vec3::splat(0.7)));
    let colors = [
        Vec3::new(0.85, 0.2, 0.2),
        Vec3::new(0.2, 0.75, 0.3),
        Vec3::new(0.2, 0.4, 0.9),
        Vec3::new(0.9, 0.8, 0.2),
        Vec3::new(0.8, 0.3, 0.8),
    ];
    for (i, c) in colors.into_iter().enumerate() {
        let m = b.material(Material::color(&format!("box {i}"), c, 0.5));
        let a = time * 0.6 + i as f32 * TAU / colors.len() as f32;
        let r = 3.0 + 0.6 * (i % 2) as f32;
        b.object(
            &format!("box {i}"),
            cube,
            m,
            Mat4::from_translation(Vec3::new(r * a.cos(), 0.35 + 0.3 * (i % 3) as f32, r * a.sin()))
                * Mat4::from_rotation_y(a * 2.0),
        );
    }
    b.build()
}

/// A lit plane filling a top-down view, no occluders, a shadow-casting sun `elevation` degrees
/// above the horizon: every pixel is lit in truth, so any shadow is acne.
pub fn sunlit_plane(elevation: f32) -> Scene {
    let mut s = Scene::default();
    let m = s.add_mesh(plane(10.0, 4));
    let mat = s.add_material(Material::color("plane", Vec3::splat(0.8), 0.8));
    s.add_object("plane", m, mat, Mat4::IDENTITY);
    let e = elevation.to_radians();
    s.lights = vec![lambertian_units(Light::sun(
        Vec3::new(e.cos() * 0.8, e.sin(), e.cos() * 0.6),
        Vec3::ONE,
    ))];
    s.camera = Camera {
        eye: Vec3::new(0.0, 6.0, 0.01),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: 60f32.to_radians(),
        near: 0.1,
        far: 20.0,
    };
    s
}

/// The bump-mapping sample's scene: a 4 x 4 plane (u along +X, v along +Z, one texture over
/// it) and a sphere, both bump-mapped from `height` (None: no height field, for `--height-map`)
/// with bump scale `scale`, under a low sun that shows the relief.
pub fn bump_demo(height: Option<ImageData>, scale: f32) -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.8, 0.45, 0.35), Vec3::splat(1.0)))
        .camera(look(Vec3::new(0.0, 4.2, 4.2), Vec3::new(0.0, 0.0, 0.3)))
        .ambient(Vec3::splat(0.05));
    let tex = height.map(|h| {
        b.texture(
            h,
            SamplerInfo {
                wrap: [Wrap::Clamp; 2],
                ..Default::default()
            },
        )
    });
    let mat = b.material(Material {
        name: "bumpy plaster".into(),
        base_color: Vec4::new(0.8, 0.78, 0.74, 1.0),
        roughness: 0.55,
        height_texture: tex,
        bump_scale: scale,
        ..Default::default()
    });
    let ground = b.mesh(plane(4.0, 1));
    let ball = b.mesh(uv_sphere(0.6, 64, 32));
    b.object("plane", ground, mat, Mat4::IDENTITY).object(
        "sphere",
        ball,
        mat,
        Mat4::from_translation(Vec3::new(1.2, 0.6, -1.0)),
    );
    b.build()
}

/// The normal-mapping sample's scene: three 1.6 x 1.6 patches side by side, lit by the same low
/// sun, showing one height field three ways: bump mapping (left), the normal map baked from it
/// (middle), and real geometry displaced by it (right, a fine grid with per-vertex normals).
pub fn normal_mapping_demo(height: &ImageData, scale: f32) -> Scene {
    let size = 1.6;
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.7, 0.5, 0.5), Vec3::splat(1.0)))
        .camera(look(Vec3::new(0.0, 3.0, 2.6), Vec3::new(0.0, 0.0, 0.1)))
        .ambient(Vec3::splat(0.05));
    let clamp = SamplerInfo {
        wrap: [Wrap::Clamp; 2],
        ..Default::default()
    };
    let h_tex = b.texture(height.clone(), clamp);
    let k = scale * height.width as f32 / size;
    let n_tex = b.texture(bake_normal_map(height, k, false), clamp);
    let base = Material {
        base_color: Vec4::new(0.75, 0.75, 0.78, 1.0),
        roughness: 0.5,
        ..Default::default()
    };
    let bump = b.material(Material {
        name: "bump".into(),
        height_texture: Some(h_tex),
        bump_scale: scale,
        ..base.clone()
    });
    let mapped = b.material(Material {
        name: "normal map".into(),
        normal_texture: Some(n_tex),
        ..base.clone()
    });
    let geometry = b.material(Material {
        name: "geometry".into(),
        ..base
    });
    let flat = b.mesh(plane(size, 1));
    let displaced = b.mesh(displaced_plane(size, height, scale, 192));
    for (i, (name, mesh, mat)) in [
        ("bump", flat, bump),
        ("normal map", flat, mapped),
        ("geometry", displaced, geometry),
    ]
    .into_iter()
    .enumerate()
    {
        let x = (i as f32 - 1.0) * (size + 0.2);
        b.object(name, mesh, mat, Mat4::from_translation(Vec3::new(x, 0.0, 0.0)));
    }
    b.build()
}

/// The specular-map sample's scene: a glTF MetalRoughSpheres-like 5 x 5 grid (metalness grows
/// upward, roughness to the right, base colour a light gold), a floor whose metallicRoughness
/// texture is a checker of rough and smooth cells, and a tile whose classic specular map (one
/// texture: R specular intensity, G gloss) is converted to glTF's specular and roughness maps.
pub fn specular_demo() -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.4, 0.6, 0.7), Vec3::splat(1.0)))
        .camera(look(Vec3::new(0.0, 1.6, 9.5), Vec3::new(0.0, 1.3, 0.0)))
        .ambient(Vec3::splat(0.08));
    let ball = b.mesh(uv_sphere(0.4, 48, 24));
    for row in 0..5 {
        for col in 0..5 {
            let m = b.material(metal_rough_sphere(row, col));
            let p = Vec3::new((col as f32 - 2.0) * 1.0, 0.5 + row as f32 * 1.0, 0.0);
            b.object(
                &format!("sphere m{row} r{col}"),
                ball,
                m,
                Mat4::from_translation(p),
            );
        }
    }
    // metallicRoughness checker: G roughness 1 / 0.15, B metalness 0.
    let mr = checker_texture(256, 8, [0, 255, 0, 255], [0, 38, 0, 255]);
    let mr = b.texture(mr, SamplerInfo::default());
    let floor = b.material(Material {
        name: "checker roughness floor".into(),
        base_color: Vec4::new(0.35, 0.35, 0.38, 1.0),
        roughness: 1.0,
        metallic_roughness_texture: Some(mr),
        ..Default::default()
    });
    let ground = b.mesh(plane(12.0, 1));
    b.object(
        "floor",
        ground,
        floor,
        Mat4::from_translation(Vec3::new(0.0, 0.0, 2.0)),
    );
    let (spec, rough) = specular_gloss_maps(&stripes_specular_map(256));
    let spec = b.texture(spec, SamplerInfo::default());
    let rough = b.texture(rough, SamplerInfo::default());
    let tile = b.material(Material {
        name: "classic specular map".into(),
        base_color: Vec4::new(0.2, 0.25, 0.5, 1.0),
        roughness: 1.0,
        specular_texture: Some(spec),
        metallic_roughness_texture: Some(rough),
        ..Default::default()
    });
    let slab = b.mesh(cuboid(Vec3::new(1.6, 1.6, 0.1)));
    // Turned so that its face mirrors the sun toward the camera: the highlight lands on it, and
    // the map's intensity stripes and gloss bands shape it.
    let at = Vec3::new(3.6, 1.6, 0.0);
    let to_eye = (Vec3::new(0.0, 1.6, 9.5) - at).normalize();
    let half = (to_eye + Vec3::new(-0.4, 0.6, 0.7).normalize()).normalize();
    b.object(
        "specular-mapped tile",
        slab,
        tile,
        Mat4::from_translation(at) * Mat4::from_quat(glam::Quat::from_rotation_arc(Vec3::Z, half)),
    );
    b.build()
}

/// The image-based-lighting sample's scene: a 5 × 5 grid of spheres, metalness 0 to 1 upward
/// and perceptual roughness 0 to 1 rightward, base colour (1, 0.77, 0.34) (gold's F0 when
/// metal), and no punctual light: the environment is the only light.
pub fn ibl_demo() -> Scene {
    let mut b = SceneBuilder::new();
    b.camera(look(Vec3::new(0.0, 2.0, 7.0), Vec3::new(0.0, 2.0, 0.0)));
    gold_sphere_grid(&mut b, Vec3::ZERO);
    b.build()
}

/// The 5 × 5 grid of gold spheres of radius 0.42, 1 m apart, metalness up the rows and
/// roughness along the columns (0, 0.25, …, 1 each), the bottom-middle sphere at `origin`.
fn gold_sphere_grid(b: &mut SceneBuilder, origin: Vec3) {
    let ball = b.mesh(uv_sphere(0.42, 64, 32));
    for row in 0..5 {
        for col in 0..5 {
            let m = b.material(Material {
                name: format!("metal {row} rough {col}"),
                base_color: Vec4::new(1.0, 0.77, 0.34, 1.0),
                metallic: row as f32 / 4.0,
                roughness: col as f32 / 4.0,
                ..Default::default()
            });
            let p = origin + Vec3::new(col as f32 - 2.0, row as f32, 0.0);
            b.object(
                &format!("sphere m{row} r{col}"),
                ball,
                m,
                Mat4::from_translation(p),
            );
        }
    }
}

/// The metal-rough sphere grid of [`ibl_demo`] inside a closed room (12 × 6 × 10 m, walls facing
/// in: the left one red, the right one green, the others white) lit by one point light under
/// the ceiling: the "captured room" of image-based lighting from an environment probe. The
/// centre of the bounds, (0, 3, 0), is free (two metres in front of the grid), so a probe
/// placed there sees the room and the spheres; the room's walls are its bounds, so a
/// box-projected lookup is exact there.
pub fn ibl_room() -> Scene {
    let (w, h, d) = (12.0f32, 6.0f32, 10.0f32);
    let mut b = SceneBuilder::new();
    b.camera(look(Vec3::new(0.0, 2.5, 4.6), Vec3::new(0.0, 2.3, -2.0)));
    let wall = |b: &mut SceneBuilder, name: &str, color: Vec3| {
        b.material(Material {
            name: name.into(),
            base_color: color.extend(1.0),
            roughness: 0.9,
            ..Default::default()
        })
    };
    let white = wall(&mut b, "room white", Vec3::splat(0.8));
    let red = wall(&mut b, "room red", Vec3::new(0.8, 0.08, 0.06));
    let green = wall(&mut b, "room green", Vec3::new(0.08, 0.7, 0.12));
    inward_box(
        &mut b,
        Vec3::new(0.0, h / 2.0, 0.0),
        Vec3::new(w, h, d),
        [red, green, white, white, white, white],
    );
    gold_sphere_grid(&mut b, Vec3::new(0.0, 0.6, -2.0));
    b.lambertian_light(Light::Point {
        position: Vec3::new(0.0, h - 1.8, 1.0),
        color: Vec3::splat(12.0),
        range: None,
        casts_shadows: false,
    });
    b.ambient(Vec3::splat(0.02));
    b.build()
}

/// The light-map sample's scene: a 6 x 6 floor (UV1 one chart over it) with a box on it, lit by
/// a point light marked [`crate::scene::LightBake::Baked`] and a weak live sun; the floor is the
/// light-mapped object (the baker writes its map, see `texmap::bake`).
pub fn lightmap_demo() -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::Point {
        position: Vec3::new(-0.8, 2.2, 0.6),
        color: Vec3::new(2.0, 1.8, 1.5),
        range: None,
        casts_shadows: true,
    })
    .lambertian_light(Light::sun(Vec3::new(0.3, 0.9, 0.2), Vec3::splat(0.15)))
    .camera(look(Vec3::new(3.5, 4.5, 6.5), Vec3::new(0.0, 0.2, 0.0)))
    .ambient(Vec3::splat(0.03));
    let floor = b.material(Material {
        name: "floor".into(),
        base_color: Vec4::new(0.8, 0.8, 0.8, 1.0),
        roughness: 0.9,
        checker: 6.0,
        ..Default::default()
    });
    let crate_mat = b.material(Material::color("box", Vec3::new(0.7, 0.35, 0.2), 0.6));
    let ground = b.mesh(plane(6.0, 1));
    let boxm = b.mesh(cuboid(Vec3::new(1.0, 1.0, 1.0)));
    b.object("floor", ground, floor, Mat4::IDENTITY).object(
        "box",
        boxm,
        crate_mat,
        Mat4::from_translation(Vec3::new(0.4, 0.5, -0.3)),
    );
    let mut s = b.build();
    s.light_bake = vec![crate::scene::LightBake::Baked, crate::scene::LightBake::Live];
    s
}

/// The opacity-map sample's scene: rows of alpha-tested foliage cards (double-sided, the leaf
/// cut-out on MASK) receding from the camera, near to far, over a ground plane, with two
/// blended glass panes in front (sorted back to front every frame).
pub fn opacity_demo() -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.3, 0.8, 0.5), Vec3::splat(1.0)))
        .camera(look(Vec3::new(0.0, 1.2, 4.0), Vec3::new(0.0, 1.0, -10.0)))
        .ambient(Vec3::splat(0.15));
    let leaves = b.texture(leaf_texture(512, 24.0), SamplerInfo::default());
    let card = b.material(foliage_material(leaves, Vec4::ONE));
    let ground_mat = b.material(Material {
        name: "ground".into(),
        base_color: Vec4::new(0.45, 0.4, 0.3, 1.0),
        roughness: 1.0,
        ..Default::default()
    });
    let glass = [Vec4::new(0.9, 0.3, 0.3, 0.35), Vec4::new(0.3, 0.5, 0.9, 0.35)].map(|c| {
        b.material(Material {
            name: "glass".into(),
            base_color: c,
            alpha_mode: crate::scene::AlphaMode::Blend,
            double_sided: true,
            roughness: 0.1,
            ..Default::default()
        })
    });
    let quad = b.mesh(plane(2.0, 1));
    let ground = b.mesh(plane(60.0, 1));
    b.object(
        "ground",
        ground,
        ground_mat,
        Mat4::from_translation(Vec3::new(0.0, 0.0, -20.0)),
    );
    // Cards stand upright (the plane rotated to face +Z), every 3 m from 1 m to 40 m away.
    let upright = Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    for i in 0..14 {
        let z = -(i as f32) * 3.0;
        for x in [-2.2f32, 0.0, 2.2] {
            let t = Mat4::from_translation(Vec3::new(x + (i % 2) as f32 * 1.1, 1.0, z)) * upright;
            b.object(&format!("card {i} {x}"), quad, card, t);
        }
    }
    for (i, &m) in glass.iter().enumerate() {
        let t = Mat4::from_translation(Vec3::new(-0.6 + 1.0 * i as f32, 1.0, 2.0 - 0.6 * i as f32))
            * Mat4::from_scale(Vec3::splat(0.4))
            * upright;
        b.object(&format!("glass {i}"), quad, m, t);
    }
    b.build()
}

/// The anti-aliasing edge scene: `cells` x `cells` white triangles on the z = 0 plane, one per
/// square cell of a 2 m grid, each at a random size (0.5 to 0.9 of the cell) and rotation from
/// `seed`, seen head-on by a camera on +Z whose view the grid fills (no light: its unlit view is
/// each pixel's covered fraction, 1 on the triangles, 0 on the black background). A plane
/// parallel to the image plane projects affinely, so the edges stay straight at every angle and
/// [`crate::reference::coverage`] gives each pixel's exact covered area.
pub fn edge_field(cells: u32, seed: u32) -> Scene {
    let cells = cells.max(1);
    let mut rand = xorshift32(seed);
    let mut b = SceneBuilder::new();
    let white = b.material(Material {
        name: "white".into(),
        base_color: Vec4::ONE,
        double_sided: true,
        ..Default::default()
    });
    let cell = 2.0 / cells as f32;
    for j in 0..cells {
        for i in 0..cells {
            let centre = Vec3::new(
                -1.0 + (i as f32 + 0.5) * cell,
                -1.0 + (j as f32 + 0.5) * cell,
                0.0,
            );
            let radius = cell * 0.5 * (0.5 + 0.4 * rand());
            let turn = rand() * std::f32::consts::TAU;
            // A scalene triangle: corners at uneven angles around the centre.
            let angles = [0.0, 2.1 + 0.5 * rand(), 4.0 + 0.6 * rand()];
            let mut m = Builder::new("edge triangle");
            let v: Vec<u32> = angles
                .iter()
                .map(|a| {
                    let p = centre + radius * Vec3::new((a + turn).cos(), (a + turn).sin(), 0.0);
                    m.vertex(p, Vec3::Z, Vec2::ZERO, Vec2::ZERO)
                })
                .collect();
            m.tri(v[0], v[1], v[2]);
            let mesh = b.mesh(m.finish());
            b.object(&format!("triangle {i} {j}"), mesh, white, Mat4::IDENTITY);
        }
    }
    let fov = 40f32.to_radians();
    let dist = 1.0 / (fov * 0.5).tan();
    b.camera(Camera {
        eye: Vec3::new(0.0, 0.0, dist),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: fov,
        near: dist * 0.5,
        far: dist * 2.0,
    })
    .ambient(Vec3::ZERO);
    b.build()
}

/// Double-sided alpha-tested leaves (cutoff 0.5) from the texture `leaves`, tinted by `tint`.
fn foliage_material(leaves: TextureRef, tint: Vec4) -> Material {
    Material {
        name: "foliage".into(),
        base_color: tint,
        base_color_texture: Some(leaves),
        alpha_mode: crate::scene::AlphaMode::Mask,
        alpha_cutoff: 0.5,
        double_sided: true,
        roughness: 0.8,
        ..Default::default()
    }
}

/// The cascaded-shadow level: a 200 m square of ground, 44 boxes of 1 to 12 m, 24 poles 6 m
/// tall and 20 trees (a trunk and two crossed alpha-tested leaf cards), placed by a fixed seed,
/// under a low sun; the camera is [`level_flight`] at time 0.
pub fn cascade_level() -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.55, 0.45, 0.35), Vec3::splat(1.0)))
        .camera(level_flight(0.0))
        .ambient(Vec3::splat(0.12));
    let mut next = xorshift32(0x2545_F491);
    let ground_mat = b.material(Material {
        name: "ground".into(),
        base_color: Vec4::new(0.7, 0.7, 0.66, 1.0),
        checker: 100.0,
        roughness: 0.95,
        specular_factor: 0.2,
        ..Default::default()
    });
    let ground = b.mesh(plane(200.0, 40));
    b.object("ground", ground, ground_mat, Mat4::IDENTITY);
    let colours = [
        Vec4::new(0.8, 0.35, 0.3, 1.0),
        Vec4::new(0.35, 0.6, 0.8, 1.0),
        Vec4::new(0.85, 0.75, 0.4, 1.0),
        Vec4::new(0.5, 0.75, 0.45, 1.0),
    ];
    let box_mats: Vec<usize> = colours
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            b.material(Material {
                name: format!("box {i}"),
                base_color: c,
                roughness: 0.6,
                ..Default::default()
            })
        })
        .collect();
    let cube = b.mesh(cuboid(Vec3::ONE));
    // A street: 24 boxes lining the flight's lane (|x| < 6 stays clear), the sun casting the
    // left row's shadows across it; then 20 more on a jittered 9 m grid.
    let mut placed = 0;
    for i in 0..12 {
        for side in [-1.0f32, 1.0] {
            let size = Vec3::new(2.0 + next() * 3.0, 2.0 + next() * 8.0, 3.0 + next() * 6.0);
            let x = side * (7.0 + size.x * 0.5 + next() * 2.0);
            let z = 85.0 - i as f32 * 15.0 + next() * 4.0;
            let t = Mat4::from_translation(Vec3::new(x, size.y * 0.5, z))
                * Mat4::from_rotation_y((next() - 0.5) * 0.3)
                * Mat4::from_scale(size);
            b.object(
                &format!("box {placed}"),
                cube,
                box_mats[placed % box_mats.len()],
                t,
            );
            placed += 1;
        }
    }
    'boxes: for gz in -11..11 {
        for gx in -11..11 {
            if placed >= 44 {
                break 'boxes;
            }
            let keep = next();
            if keep > 0.1 {
                continue;
            }
            let (x, z) = (gx as f32 * 9.0 + next() * 3.0, gz as f32 * 9.0 + next() * 3.0);
            if x.abs() < 20.0 {
                continue;
            }
            let size = Vec3::new(1.0 + next() * 5.0, 1.0 + next() * 11.0, 1.0 + next() * 5.0);
            let t = Mat4::from_translation(Vec3::new(x, size.y * 0.5, z))
                * Mat4::from_rotation_y(next() * std::f32::consts::TAU)
                * Mat4::from_scale(size);
            b.object(
                &format!("box {placed}"),
                cube,
                box_mats[placed % box_mats.len()],
                t,
            );
            placed += 1;
        }
    }
    let pole_mat = b.material(Material {
        name: "pole".into(),
        base_color: Vec4::new(0.55, 0.55, 0.6, 1.0),
        metallic: 0.0,
        roughness: 0.5,
        ..Default::default()
    });
    let pole = b.mesh(cylinder(0.15, 6.0, 12));
    for i in 0..24 {
        // Two rows of poles along the flight, every 16 m.
        let side = if i % 2 == 0 { -4.0 } else { 4.0 };
        let z = 90.0 - (i / 2) as f32 * 16.0;
        b.object(
            &format!("pole {i}"),
            pole,
            pole_mat,
            Mat4::from_translation(Vec3::new(side, 3.0, z)),
        );
    }
    let leaves = b.texture(leaf_texture(256, 16.0), SamplerInfo::default());
    let foliage = b.material(foliage_material(leaves, Vec4::new(0.6, 0.85, 0.5, 1.0)));
    let bark = b.material(Material {
        name: "bark".into(),
        base_color: Vec4::new(0.35, 0.25, 0.15, 1.0),
        roughness: 0.9,
        ..Default::default()
    });
    let trunk = b.mesh(cylinder(0.25, 3.0, 10));
    let card = b.mesh(plane(4.0, 1));
    let upright = Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    for i in 0..20 {
        let x = (if i % 2 == 0 { -1.0 } else { 1.0 }) * (12.0 + next() * 60.0);
        let z = 95.0 - i as f32 * 10.0 + next() * 4.0;
        b.object(
            &format!("trunk {i}"),
            trunk,
            bark,
            Mat4::from_translation(Vec3::new(x, 1.5, z)),
        );
        for k in 0..2 {
            let t = Mat4::from_translation(Vec3::new(x, 4.5, z))
                * Mat4::from_rotation_y(k as f32 * std::f32::consts::FRAC_PI_2 + 0.3)
                * upright;
            b.object(&format!("leaves {i} {k}"), card, foliage, t);
        }
    }
    b.build()
}

/// The camera of [`cascade_level`] at time `t` seconds: 2 m above the ground, flying down the
/// level's lane (−Z) at 8 m/s from z = 90, weaving ±3 m, looking 20 m ahead and slightly down;
/// it loops every 22.5 s.
pub fn level_flight(t: f32) -> Camera {
    let s = (t * 8.0).rem_euclid(180.0);
    let at = |s: f32| Vec3::new(3.0 * (s * 0.05).sin(), 2.0, 90.0 - s);
    Camera {
        eye: at(s),
        target: at(s + 20.0) - Vec3::Y * 1.5,
        up: Vec3::Y,
        fov_y: 60f32.to_radians(),
        near: 0.1,
        far: 400.0,
    }
}

/// A `size` wide plane at the origin (normal +Y, u along +X, v along +Z) with the height field
/// `height` (clamp to edge, non-repeating: parallax discards what leaves [0, 1]²), depth `depth`
/// in texture-coordinate units and `parallax`, seen from `angle` (degrees from the normal) at
/// the plane's centre, the plane filling most of the view; light from above.
pub fn parallax_plane(height: ImageData, depth: f32, parallax: crate::scene::Parallax, angle: f32) -> Scene {
    let mut b = SceneBuilder::new();
    let tex = b.texture(
        height,
        SamplerInfo {
            wrap: [Wrap::Clamp; 2],
            ..Default::default()
        },
    );
    let m = b.material(Material {
        name: "height field".into(),
        base_color: Vec4::new(0.8, 0.75, 0.7, 1.0),
        height_texture: Some(tex),
        height_scale: depth,
        parallax: crate::scene::Parallax {
            clip: true,
            ..parallax
        },
        ..Default::default()
    });
    let p = b.mesh(plane(2.0, 1));
    b.object("plane", p, m, Mat4::IDENTITY);
    let a = angle.to_radians();
    let dist = 3.2;
    b.lambertian_light(Light::sun(Vec3::new(0.3, 1.0, 0.2), Vec3::ONE))
        .camera(Camera {
            eye: Vec3::new(0.0, a.cos(), a.sin()) * dist,
            target: Vec3::ZERO,
            // Perpendicular to the view at every angle (straight down: the image top is −Z).
            up: Vec3::new(0.0, a.sin(), -a.cos()),
            fov_y: 40f32.to_radians(),
            near: 0.05,
            far: 20.0,
        });
    b.build()
}

/// A brick colour texture from a brick height field: brick red on the bricks, grey mortar.
fn brick_color_texture(height: &ImageData) -> ImageData {
    let mut px = Vec::with_capacity(height.rgba8.len());
    for p in height.rgba8.chunks_exact(4) {
        let t = p[0] as f32 / 255.0;
        let mix = |a: f32, b: f32| (a * (1.0 - t) + b * t).round() as u8;
        px.extend_from_slice(&[mix(120.0, 170.0), mix(115.0, 80.0), mix(110.0, 60.0), 255]);
    }
    ImageData::rgba8("brick colour", height.width, height.height, px)
}

/// The parallax-mapping sample's scene: a brick wall and a brick floor (the same height field,
/// colour from it), each one texture repeat, depth 0.06 in texture coordinates, seen obliquely
/// under a low sun; `parallax` for both. Without `own_height` the materials have no height
/// field (for one given on the command line).
pub fn parallax_demo(parallax: crate::scene::Parallax, own_height: bool) -> Scene {
    let mut b = SceneBuilder::new();
    b.lambertian_light(Light::sun(Vec3::new(-0.5, 0.6, 0.6), Vec3::splat(1.0)))
        .camera(look(Vec3::new(2.2, 1.4, 3.0), Vec3::new(-0.2, 0.8, -0.6)))
        .ambient(Vec3::splat(0.1));
    let height = brick_height_texture(256, 8);
    let color = b.texture(brick_color_texture(&height), SamplerInfo::default());
    let h = own_height.then(|| b.texture(height, SamplerInfo::default()));
    let m = b.material(Material {
        name: "bricks".into(),
        base_color: Vec4::ONE,
        base_color_texture: Some(color),
        height_texture: h,
        height_scale: 0.06,
        // Bump mapping from the same field, at the shifted coordinates: S·L in world units.
        bump_scale: 0.06 * 2.4,
        roughness: 0.8,
        parallax,
        ..Default::default()
    });
    let quad = b.mesh(plane(2.4, 1));
    b.object("floor", quad, m, Mat4::IDENTITY).object(
        "wall",
        quad,
        m,
        Mat4::from_translation(Vec3::new(0.0, 1.2, -1.2))
            * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
    );
    b.build()
}

/// The relief-mapping sample's scene: the relief test field (thin walls, pits, bumps) on a
/// floor seen at a grazing angle, where a linear search alone steps through the walls. Without
/// `own_height` the floor has no height field (for one given on the command line).
pub fn relief_demo(parallax: crate::scene::Parallax, own_height: bool) -> Scene {
    let height = relief_test_height(256);
    let color = height_color_texture(&height);
    let mut s = parallax_plane(height, 0.08, parallax, 65.0);
    if !own_height {
        s.materials[0].height_texture = None;
    }
    s.images.push(color);
    s.samplers.push(SamplerInfo {
        wrap: [Wrap::Clamp; 2],
        ..Default::default()
    });
    let m = &mut s.materials[0];
    m.base_color = Vec4::ONE;
    m.base_color_texture = Some(TextureRef {
        image: s.images.len() - 1,
        sampler: s.samplers.len() - 1,
        tex_coord: 0,
        transform: UvTransform::default(),
    });
    // Bump mapping from the same field at the shifted coordinates: S·L = 0.08 · 2 world units.
    m.bump_scale = 0.16;
    s.lights = vec![lambertian_units(Light::sun(
        Vec3::new(-0.6, 0.5, -0.4),
        Vec3::ONE,
    ))];
    s.ambient = Vec3::splat(0.12);
    s
}

/// A stone-coloured ramp over a height field: dark in the pits, light on the tops.
fn height_color_texture(height: &ImageData) -> ImageData {
    let mut px = Vec::with_capacity(height.rgba8.len());
    for p in height.rgba8.chunks_exact(4) {
        let t = p[0] as f32 / 255.0;
        let c = |lo: f32, hi: f32| (lo + (hi - lo) * t).round() as u8;
        px.extend_from_slice(&[c(60.0, 215.0), c(50.0, 200.0), c(45.0, 170.0), 255]);
    }
    ImageData::rgba8("height colour", height.width, height.height, px)
}

/// A skinned tube: `rings` rings of `segments` vertices along +Y from 0 to `height`, bound to a
/// chain of `joints` joints spaced evenly up it (each vertex weighted between the two joints
/// around its height), with a clip that sways the chain (LINEAR rotations about z, 2 s long,
/// looping): the engine's own skinned model for the skinning sample without files.
pub fn skinned_tube(radius: f32, height: f32, joints: usize) -> Scene {
    use crate::scene::animation::{
        Animations, Clip, Interpolation, NodeRest, Property, Skin, SkinnedMesh, Track,
    };
    let joints = joints.max(2);
    let (segments, rings) = (24u32, 24u32);
    let mut b = Builder::new("tube");
    b.patch(
        (segments, rings),
        |s, t| {
            let a = s * std::f32::consts::TAU;
            let n = Vec3::new(a.cos(), 0.0, -a.sin());
            (n * radius + Vec3::Y * (t * height), n)
        },
        Vec2::new,
        Vec2::new,
    );
    let mesh = b.finish();
    let step = height / (joints - 1) as f32;
    let influences: Vec<([u32; 8], [f32; 8])> = mesh
        .vertices
        .iter()
        .map(|v| {
            let x = (v.position[1] / step).clamp(0.0, (joints - 1) as f32);
            let j = (x.floor() as usize).min(joints - 2);
            let f = x - j as f32;
            let mut ji = [0u32; 8];
            let mut w = [0.0f32; 8];
            ji[0] = j as u32;
            ji[1] = j as u32 + 1;
            w[0] = 1.0 - f;
            w[1] = f;
            (ji, w)
        })
        .collect();
    let mut sb = SceneBuilder::new();
    let m = sb.mesh(mesh);
    let mat = sb.material(Material {
        name: "tube".into(),
        base_color: Vec4::new(0.85, 0.45, 0.2, 1.0),
        roughness: 0.45,
        ..Default::default()
    });
    sb.object("tube", m, mat, Mat4::IDENTITY);
    let mut scene = sb.build();
    // The chain: joint 0 at the base, each next one `step` above its parent.
    let nodes: Vec<NodeRest> = (0..joints)
        .map(|k| {
            let t = if k == 0 { Vec3::ZERO } else { Vec3::Y * step };
            NodeRest {
                parent: k.checked_sub(1),
                matrix: Mat4::from_translation(t),
                translation: t,
                rotation: Quat::IDENTITY,
                scale: Vec3::ONE,
            }
        })
        .collect();
    let inverse_bind = (0..joints)
        .map(|k| Mat4::from_translation(-Vec3::Y * (k as f32 * step)))
        .collect();
    let skin = Skin {
        joints: (0..joints).collect(),
        inverse_bind,
    };
    let times: Vec<f32> = (0..=8).map(|k| k as f32 * 0.25).collect();
    let tracks = (1..joints)
        .map(|k| {
            let values = times
                .iter()
                .flat_map(|t| {
                    let angle = 0.35 * (t * std::f32::consts::PI + k as f32 * 0.6).sin();
                    Quat::from_rotation_z(angle).to_array()
                })
                .collect();
            Track {
                node: k,
                property: Property::Rotation,
                interpolation: Interpolation::Linear,
                times: times.clone(),
                values,
                width: 4,
            }
        })
        .collect();
    let positions: Vec<Vec3> = scene.meshes[0]
        .vertices
        .iter()
        .map(|v| Vec3::from(v.position))
        .collect();
    let joint_reach = SkinnedMesh::reach(&skin, &influences, &positions);
    scene.animations = Animations {
        nodes,
        clips: vec![Clip {
            name: "sway".into(),
            tracks,
        }],
        skins: vec![skin],
        skinned: vec![SkinnedMesh {
            object: 0,
            mesh: 0,
            skin: 0,
            influences,
            joint_reach,
        }],
        ..Default::default()
    };
    scene
}

/// `model` (a skinned or animated scene) placed `copies` times in a row on a floor under a
/// shadow-casting point light, each copy's clips `1 / copies` of the first clip's length apart:
/// the skinning sample's scene. Returns the scene and, per copy, its clips.
pub fn skinned_demo(model: Scene, copies: usize) -> (Scene, Vec<std::ops::Range<usize>>) {
    let copies = copies.max(1);
    let (lo, hi) = model.bounds();
    let size = (hi - lo).max(Vec3::splat(1e-3));
    let spacing = size.x.max(size.z) * 1.6;
    let mut scene = Scene {
        ambient: Vec3::splat(0.08),
        ..Default::default()
    };
    let mut clips = Vec::new();
    let centre = (lo + hi) * 0.5;
    for k in 0..copies {
        let x = (k as f32 - (copies - 1) as f32 * 0.5) * spacing;
        let place = Mat4::from_translation(Vec3::new(x - centre.x, -lo.y, -centre.z));
        clips.push(scene.merge(model.clone(), place).clips);
    }
    // The camera frames the copies; the floor reaches a little past them.
    let (blo, bhi) = scene.bounds();
    let extent = spacing * copies as f32 + size.x.max(size.z) * 2.0;
    let floor_mesh = scene.add_mesh(plane(extent, 8));
    let floor = scene.add_material(Material {
        name: "floor".into(),
        base_color: Vec4::new(0.7, 0.7, 0.72, 1.0),
        roughness: 0.8,
        ..Default::default()
    });
    scene.add_object("floor", floor_mesh, floor, Mat4::IDENTITY);
    let h = size.y;
    scene.lights.push(Light::Point {
        position: Vec3::new(h * 0.8, h * 2.2, h * 1.4),
        color: Vec3::splat(6.0 * h * h),
        range: None,
        casts_shadows: true,
    });
    let target = (blo + bhi) * 0.5;
    let dist = (bhi - blo).length() * 1.25;
    scene.camera = Camera {
        eye: target + Vec3::new(0.0, 0.35, 1.0).normalize() * dist,
        target,
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: dist * 0.01,
        far: dist * 4.0,
    };
    (scene, clips)
}
