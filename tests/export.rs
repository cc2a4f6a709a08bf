//! glTF export round trip: the peer scenes written by the benchmark load back with the same
//! meshes, materials, camera and lights (CPU only).
#![forbid(unsafe_code)]

use texmap::scene::export::write_gltf;
use texmap::scene::gltf::{load, ImportOptions};
use texmap::scene::procedural;
use texmap::scene::{Light, Scene};

fn round_trip(name: &str, scene: &Scene) -> Scene {
    let dir = std::env::temp_dir().join(format!("texmap-export-{}-{name}", std::process::id()));
    let path = dir.join(format!("{name}.gltf"));
    write_gltf(scene, &path).unwrap();
    let back = load(&path, ImportOptions::default()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    back
}

#[test]
fn peer_scenes_round_trip_through_gltf() {
    for (name, scene) in [
        ("a", procedural::peer_plane_and_cubes()),
        ("b", procedural::peer_54k()),
        ("b-screen", procedural::peer_54k_screen()),
        ("c", procedural::peer_point_light()),
        ("d", procedural::peer_mirror_sphere()),
    ] {
        let back = round_trip(name, &scene);
        assert_eq!(back.triangles(), scene.triangles(), "{name}: triangles");
        assert_eq!(back.objects.len(), scene.objects.len(), "{name}: objects");
        assert_eq!(back.lights.len(), scene.lights.len(), "{name}: lights");
        for (a, b) in scene.lights.iter().zip(&back.lights) {
            match (a, b) {
                (
                    Light::Spot {
                        position: p,
                        direction: d,
                        outer_cone: c,
                        ..
                    },
                    Light::Spot {
                        position: q,
                        direction: e,
                        outer_cone: k,
                        ..
                    },
                ) => {
                    assert!(
                        (*p - *q).length() < 1e-4 && (*d - *e).length() < 1e-4 && (c - k).abs() < 1e-5,
                        "{name}: spot"
                    );
                }
                (
                    Light::Point {
                        position: p,
                        color: c,
                        ..
                    },
                    Light::Point {
                        position: q,
                        color: k,
                        ..
                    },
                ) => {
                    assert!(
                        (*p - *q).length() < 1e-4 && (*c - *k).length() < 1e-3,
                        "{name}: point"
                    );
                }
                (Light::Directional { direction: d, .. }, Light::Directional { direction: e, .. }) => {
                    assert!((*d - *e).length() < 1e-4, "{name}: directional");
                }
                _ => panic!("{name}: light kind changed: {a:?} vs {b:?}"),
            }
        }
        let (c, d) = (&scene.camera, &back.camera);
        assert!(
            (c.eye - d.eye).length() < 1e-3,
            "{name}: eye {} vs {}",
            c.eye,
            d.eye
        );
        let dir = |x: &texmap::scene::Camera| (x.target - x.eye).normalize();
        assert!((dir(c) - dir(d)).length() < 1e-4, "{name}: view direction");
        assert!((c.fov_y - d.fov_y).abs() < 1e-5, "{name}: fov");
        // Mirrors stay mirrors (metallic 1, roughness 0).
        let mirrors = |s: &Scene| {
            s.objects
                .iter()
                .filter(|o| s.materials[o.material].is_mirror())
                .count()
        };
        assert_eq!(mirrors(&back), mirrors(&scene), "{name}: mirrors");
    }
}

/// The (b) shading bound is (b) without its spheres, seen straight down so that its ground fills
/// a 16:9 frame: every pixel ray of a 1280x720 view (the corners and edges decide it) hits the
/// ground inside the extent of its vertices, under the same light.
#[test]
fn b_screen_is_the_b_ground_filling_the_frame() {
    let (b, screen) = (procedural::peer_54k(), procedural::peer_54k_screen());
    assert_eq!(screen.objects.len(), 1, "the ground only");
    assert_eq!(screen.triangles(), 32);
    assert_eq!(screen.lights, b.lights, "the same light");
    let ground = b
        .objects
        .iter()
        .find(|o| o.name == "ground")
        .expect("(b) has a ground");
    let object = &screen.objects[0];
    assert_eq!(
        screen.materials[object.material], b.materials[ground.material],
        "the same ground material"
    );
    // The ground's extent in x and z, from its vertices (its transform is the identity).
    assert_eq!(object.transform, glam::Mat4::IDENTITY);
    let reach = |axis: usize| {
        screen.meshes[object.mesh]
            .vertices
            .iter()
            .map(|v| v.position[axis].abs())
            .fold(0.0f32, f32::max)
    };
    let (reach_x, reach_z) = (reach(0), reach(2));
    let (w, h) = (1280, 720);
    for (x, y) in [
        (0, 0),
        (w - 1, 0),
        (0, h - 1),
        (w - 1, h - 1),
        (w / 2, 0),
        (0, h / 2),
    ] {
        let (o, d) = texmap::reference::camera_ray(&screen.camera, w, h, x, y);
        assert!(d.y < 0.0, "pixel ({x}, {y}) looks up");
        let p = o + d * (-o.y / d.y);
        assert!(
            p.x.abs() < reach_x && p.z.abs() < reach_z,
            "pixel ({x}, {y}) sees {p}, off the ground (|x| < {reach_x}, |z| < {reach_z})"
        );
    }
}

/// `KHR_materials_clearcoat`'s and `KHR_materials_sheen`'s factors survive an export and
/// import; a material without them gains none.
#[test]
fn clear_coats_round_trip_through_gltf() {
    let mut b = procedural::SceneBuilder::new();
    let ball = b.mesh(procedural::uv_sphere(0.5, 16, 8));
    let mut paint = texmap::scene::Material {
        name: "paint".into(),
        ..Default::default()
    };
    paint.clearcoat.factor = 0.8;
    paint.clearcoat.roughness = 0.25;
    paint.sheen.color = glam::Vec3::new(0.5, 0.25, 1.0);
    paint.sheen.roughness = 0.75;
    let paint = b.material(paint);
    let bare = b.material(texmap::scene::Material {
        name: "bare".into(),
        ..Default::default()
    });
    b.object("a", ball, paint, glam::Mat4::IDENTITY);
    b.object("b", ball, bare, glam::Mat4::from_translation(glam::Vec3::X));
    let back = round_trip("clearcoat", &b.build());
    let find = |name: &str| back.materials.iter().find(|m| m.name == name).unwrap();
    let c = &find("paint").clearcoat;
    assert_eq!((c.factor, c.roughness), (0.8, 0.25));
    let sh = &find("paint").sheen;
    assert_eq!((sh.color, sh.roughness), (glam::Vec3::new(0.5, 0.25, 1.0), 0.75));
    assert!(!find("bare").clearcoat.is_on() && !find("bare").sheen.is_on());
}
