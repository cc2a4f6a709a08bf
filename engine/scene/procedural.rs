//! Procedural meshes and the embedded demo scene. Needs no files.

use std::f32::consts::{PI, TAU};

use glam::{Mat4, Vec2, Vec3};

use super::{Camera, Light, Material, Mesh, Scene, Vertex};

/// Builds meshes with consistent winding: `tri` orders each triangle counter-clockwise around
/// its vertices' mean normal, so builders need not track orientation by hand.
struct Builder {
    mesh: Mesh,
}

impl Builder {
    fn new(name: &str) -> Self {
        Self {
            mesh: Mesh {
                name: name.to_string(),
                ..Default::default()
            },
        }
    }

    fn vertex(&mut self, p: Vec3, n: Vec3, uv: Vec2) -> u32 {
        self.mesh.vertices.push(Vertex {
            position: p.to_array(),
            normal: n.normalize_or_zero().to_array(),
            uv: uv.to_array(),
        });
        (self.mesh.vertices.len() - 1) as u32
    }

    fn tri(&mut self, a: u32, b: u32, c: u32) {
        let v = &self.mesh.vertices;
        let p = |i: u32| Vec3::from(v[i as usize].position);
        let n = |i: u32| Vec3::from(v[i as usize].normal);
        let geometric = (p(b) - p(a)).cross(p(c) - p(a));
        if geometric.length_squared() == 0.0 {
            return; // degenerate (a sphere pole): nothing to draw
        }
        if geometric.dot(n(a) + n(b) + n(c)) >= 0.0 {
            self.mesh.indices.extend([a, b, c]);
        } else {
            self.mesh.indices.extend([a, c, b]);
        }
    }

    /// A grid of `nx` x `ny` quads over `origin + s*du + t*dv`, s, t in [0, 1].
    fn grid(&mut self, origin: Vec3, du: Vec3, dv: Vec3, n: Vec3, cells: (u32, u32)) {
        let (nx, ny) = cells;
        let base = self.mesh.vertices.len() as u32;
        for j in 0..=ny {
            for i in 0..=nx {
                let (s, t) = (i as f32 / nx as f32, j as f32 / ny as f32);
                self.vertex(origin + du * s + dv * t, n, Vec2::new(s, t));
            }
        }
        let row = nx + 1;
        for j in 0..ny {
            for i in 0..nx {
                let a = base + j * row + i;
                self.tri(a, a + 1, a + row + 1);
                self.tri(a, a + row + 1, a + row);
            }
        }
    }

    fn finish(self) -> Mesh {
        self.mesh
    }
}

/// A square in the XZ plane centred at the origin, normal +Y, `size` wide, `cells` quads a side;
/// UV spans [0, 1].
pub fn plane(size: f32, cells: u32) -> Mesh {
    let mut b = Builder::new("plane");
    let h = size * 0.5;
    b.grid(
        Vec3::new(-h, 0.0, -h),
        Vec3::new(size, 0.0, 0.0),
        Vec3::new(0.0, 0.0, size),
        Vec3::Y,
        (cells.max(1), cells.max(1)),
    );
    b.finish()
}

/// An axis-aligned box centred at the origin with the given full extents; UV [0, 1] per face.
pub fn cuboid(size: Vec3) -> Mesh {
    let mut b = Builder::new("box");
    let h = size * 0.5;
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut du = Vec3::ZERO;
            du[ua] = size[ua];
            let mut dv = Vec3::ZERO;
            dv[va] = size[va];
            let origin = n * h[axis] - du * 0.5 - dv * 0.5;
            b.grid(origin, du, dv, n, (1, 1));
        }
    }
    b.finish()
}

/// A UV sphere of `radius` with `segments` around and `rings` from pole to pole.
/// u = longitude / 2π, v = colatitude / π.
pub fn uv_sphere(radius: f32, segments: u32, rings: u32) -> Mesh {
    let (segments, rings) = (segments.max(3), rings.max(2));
    let mut b = Builder::new("sphere");
    for j in 0..=rings {
        let theta = PI * j as f32 / rings as f32;
        for i in 0..=segments {
            let phi = TAU * i as f32 / segments as f32;
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
            b.vertex(
                n * radius,
                n,
                Vec2::new(i as f32 / segments as f32, j as f32 / rings as f32),
            );
        }
    }
    let row = segments + 1;
    for j in 0..rings {
        for i in 0..segments {
            let a = j * row + i;
            b.tri(a, a + 1, a + row + 1);
            b.tri(a, a + row + 1, a + row);
        }
    }
    b.finish()
}

/// The embedded scene of the first lit sample: a checkered ground plane, three boxes and a
/// sphere under one directional light. `time` (seconds) turns the tall box.
pub fn forward_demo(time: f32) -> Scene {
    let mut s = Scene {
        meshes: Vec::new(),
        objects: Vec::new(),
        lights: vec![Light::Directional {
            direction: Vec3::new(-0.45, 0.8, 0.4).normalize(),
            color: Vec3::splat(1.0),
        }],
        camera: Camera {
            eye: Vec3::new(5.5, 4.0, 7.0),
            target: Vec3::new(0.0, 0.6, 0.0),
            up: Vec3::Y,
            fov_y: 45f32.to_radians(),
            near: 0.1,
            far: 50.0,
        },
        ambient: Vec3::splat(0.12),
    };
    let ground = s.add_mesh(plane(12.0, 8));
    let cube = s.add_mesh(cuboid(Vec3::ONE));
    let sphere = s.add_mesh(uv_sphere(1.0, 48, 24));
    s.add_object(
        "ground",
        ground,
        Mat4::IDENTITY,
        Material {
            color: Vec3::new(0.75, 0.75, 0.72),
            checker: 12.0,
            specular: 0.05,
            ..Default::default()
        },
    );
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
        s.add_object(
            &format!("box {i}"),
            cube,
            Mat4::from_translation(pos) * Mat4::from_rotation_y(yaw) * Mat4::from_scale(size),
            Material {
                color,
                ..Default::default()
            },
        );
    }
    s.add_object(
        "sphere",
        sphere,
        Mat4::from_translation(Vec3::new(0.0, 0.8, 0.9)) * Mat4::from_scale(Vec3::splat(0.8)),
        Material {
            color: Vec3::new(0.9, 0.8, 0.3),
            shininess: 64.0,
            specular: 0.6,
            ..Default::default()
        },
    );
    s
}
