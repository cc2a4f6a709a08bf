//! The scenes of the side-by-side comparison with other engines' samples
//! (`docs/performance.md`): each matches a peer sample's geometry, lights and map sizes.

use glam::{Mat4, Vec3};

use super::*;
use crate::scene::{Camera, Light, Material, Scene};

/// Peer scene (a): a ground plane and four cubes (176 triangles) under two shadow-casting spot
/// lights of 60° and 45° full cone angle (for 1024x768, 512² D32 maps, hardware 2x2 PCF).
pub fn peer_plane_and_cubes() -> Scene {
    let mut b = SceneBuilder::new();
    b.camera(Camera {
        eye: Vec3::new(0.0, 6.0, 11.0),
        target: Vec3::new(0.0, 0.5, 0.0),
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 50.0,
    })
    .ambient(Vec3::splat(0.08));
    for (pos, full_cone) in [
        (Vec3::new(-4.0, 8.0, 3.0), 60f32),
        (Vec3::new(5.0, 7.0, -2.0), 45f32),
    ] {
        let half = (full_cone * 0.5).to_radians();
        b.lambertian_light(Light::Spot {
            position: pos,
            direction: (Vec3::new(0.0, 0.0, 0.0) - pos).normalize(),
            color: Vec3::splat(60.0),
            range: None,
            inner_cone: half * 0.85,
            outer_cone: half,
            casts_shadows: true,
        });
    }
    let ground = b.mesh(plane(16.0, 8));
    let gm = b.material(Material::color("ground", Vec3::splat(0.7), 0.9));
    b.object("ground", ground, gm, Mat4::IDENTITY);
    let cube = b.mesh(cuboid(Vec3::ONE));
    for (i, p) in [(-2.0f32, -1.0f32), (1.5, -2.0), (-0.5, 2.0), (2.5, 1.5)]
        .into_iter()
        .enumerate()
    {
        let m = b.material(Material::color(
            &format!("cube {i}"),
            Vec3::new(0.3 + 0.15 * i as f32, 0.5, 0.8 - 0.15 * i as f32),
            0.6,
        ));
        b.object(
            &format!("cube {i}"),
            cube,
            m,
            Mat4::from_translation(Vec3::new(p.0, 0.5, p.1)),
        );
    }
    b.build()
}

/// Peer scene (b): about 54k triangles (nine 64x47 spheres and a ground) under one spot light
/// (for 1280x720, 2048² D16 map, 3x3 PCF).
pub fn peer_54k() -> Scene {
    let mut b = SceneBuilder::new();
    b.camera(Camera {
        eye: Vec3::new(0.0, 7.0, 12.0),
        target: Vec3::new(0.0, 0.8, 0.0),
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 60.0,
    });
    peer_54k_ground_and_light(&mut b);
    let sphere = b.mesh(uv_sphere(0.8, 64, 47));
    for i in 0..9 {
        let (x, z) = ((i % 3) as f32 * 2.4 - 2.4, (i / 3) as f32 * 2.4 - 2.4);
        let m = b.material(Material::color(
            &format!("sphere {i}"),
            Vec3::new(0.2 + 0.08 * i as f32, 0.6, 0.9 - 0.08 * i as f32),
            0.4,
        ));
        b.object(
            &format!("sphere {i}"),
            sphere,
            m,
            Mat4::from_translation(Vec3::new(x, 0.8, z)),
        );
    }
    b.build()
}

/// A bound for peer scene (b), not a peer scene: its ground and spot light with the camera
/// looking straight down, so that the ground fills a 16:9 frame and every pixel is shaded exactly
/// once (32 triangles, no spheres). What shading a whole frame with (b)'s shading costs with no
/// geometry to draw and no partly covered 4x4 pixel blocks (llvmpipe shades whole blocks): what
/// a path that shades each pixel once (deferred, or a visibility buffer) pays for a frame that
/// its geometry covers.
pub fn peer_54k_screen() -> Scene {
    let mut b = SceneBuilder::new();
    // Half the view 12 tan(22.5°) = 4.97 deep and 8.84 wide at 16:9, inside the 20 x 20 ground.
    b.camera(Camera {
        eye: Vec3::new(0.0, 12.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 60.0,
    });
    peer_54k_ground_and_light(&mut b);
    b.build()
}

fn peer_54k_ground_and_light(b: &mut SceneBuilder) {
    b.ambient(Vec3::splat(0.08));
    let pos = Vec3::new(-3.0, 10.0, 4.0);
    b.lambertian_light(Light::Spot {
        position: pos,
        direction: (Vec3::ZERO - pos).normalize(),
        color: Vec3::splat(120.0),
        range: None,
        inner_cone: 30f32.to_radians(),
        outer_cone: 36f32.to_radians(),
        casts_shadows: true,
    });
    let ground = b.mesh(plane(20.0, 4));
    let gm = b.material(Material::color("ground", Vec3::splat(0.7), 0.9));
    b.object("ground", ground, gm, Mat4::IDENTITY);
}

/// Peer scene (c): the shadow scene under one shadow-casting point light (for 1280x720 and six
/// 1024² cube faces).
pub fn peer_point_light() -> Scene {
    shadow_demo(ShadowLight::Point)
}

/// Peer scene (d): a mirror sphere of about 4.5k triangles among boxes (for 1024x768 and a 256²
/// probe cube).
pub fn peer_mirror_sphere() -> Scene {
    let mut s = reflection_demo(0.0, false);
    if let Some(i) = s.objects.iter().position(|o| o.name == "mirror sphere") {
        s.meshes.push(uv_sphere(1.0, 48, 48));
        s.objects[i].mesh = s.meshes.len() - 1;
    }
    s
}
