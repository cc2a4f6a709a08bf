//! Procedural meshes, textures, materials and the scene builder, and the embedded scenes built
//! from them (the samples', tests' and bench's in `procedural/demos.rs`; the side-by-side
//! comparison's in `procedural/peers.rs`; both re-exported here). Needs no files.
//!
//! Every mesh has UV0 (the texture mapping), UV1 (non-overlapping charts in [0, 1]², for light
//! maps) and tangents from the seed's method. UV orientation follows glTF: v = 0 at the top.

mod demos;
mod peers;

pub use demos::*;
pub use peers::*;

use std::f32::consts::{PI, TAU};

use glam::{Mat4, Vec2, Vec3, Vec4};

use super::tangent::{self, TangentMethod};

use super::{Camera, ImageData, Light, Material, Mesh, SamplerInfo, Scene, TextureRef, UvTransform, Vertex};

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

    fn vertex(&mut self, p: Vec3, n: Vec3, uv: Vec2, uv1: Vec2) -> u32 {
        self.mesh.vertices.push(Vertex {
            position: p.to_array(),
            normal: n.normalize_or(Vec3::Y).to_array(),
            uv0: uv.to_array(),
            uv1: uv1.to_array(),
            ..Default::default()
        });
        (self.mesh.vertices.len() - 1) as u32
    }

    fn tri(&mut self, a: u32, b: u32, c: u32) {
        let v = &self.mesh.vertices;
        let p = |i: u32| Vec3::from(v[i as usize].position);
        let n = |i: u32| Vec3::from(v[i as usize].normal);
        let geometric = (p(b) - p(a)).cross(p(c) - p(a));
        if geometric.length_squared() == 0.0 {
            return; // degenerate (a pole): nothing to draw
        }
        if geometric.dot(n(a) + n(b) + n(c)) >= 0.0 {
            self.mesh.indices.extend([a, b, c]);
        } else {
            self.mesh.indices.extend([a, c, b]);
        }
    }

    /// A grid of quads over a parametric patch: `f(s, t)` gives (position, normal), s and t in
    /// [0, 1]; `uv` and `uv1` map (s, t) to the two coordinate sets.
    fn patch(
        &mut self,
        cells: (u32, u32),
        f: impl Fn(f32, f32) -> (Vec3, Vec3),
        uv: impl Fn(f32, f32) -> Vec2,
        uv1: impl Fn(f32, f32) -> Vec2,
    ) {
        let (nx, ny) = (cells.0.max(1), cells.1.max(1));
        let base = self.mesh.vertices.len() as u32;
        for j in 0..=ny {
            for i in 0..=nx {
                let (s, t) = (i as f32 / nx as f32, j as f32 / ny as f32);
                let (p, n) = f(s, t);
                self.vertex(p, n, uv(s, t), uv1(s, t));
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

    fn finish(mut self) -> Mesh {
        tangent::generate(&mut self.mesh, TangentMethod::Seed);
        self.mesh
    }
}

/// Maps (s, t) into cell `(col, row)` of a `cols` x `rows` atlas with a small gutter.
fn chart(col: u32, row: u32, cols: u32, rows: u32) -> impl Fn(f32, f32) -> Vec2 {
    let pad = 0.02;
    move |s, t| {
        let (w, h) = (1.0 / cols as f32, 1.0 / rows as f32);
        Vec2::new(
            (col as f32 + pad + s * (1.0 - 2.0 * pad)) * w,
            (row as f32 + pad + t * (1.0 - 2.0 * pad)) * h,
        )
    }
}

/// A square in the XZ plane centred at the origin, normal +Y, `size` wide, `cells` quads a side.
/// u runs along +X, v along +Z (so the image's top edge lies at −Z); UV0 = UV1 in [0, 1].
pub fn plane(size: f32, cells: u32) -> Mesh {
    let mut b = Builder::new("plane");
    let h = size * 0.5;
    b.patch(
        (cells, cells),
        |s, t| (Vec3::new(-h + s * size, 0.0, -h + t * size), Vec3::Y),
        Vec2::new,
        Vec2::new,
    );
    b.finish()
}

/// An axis-aligned box centred at the origin with the given full extents; UV0 spans [0, 1] on
/// each face, UV1 packs the six faces into a 3 x 2 atlas.
pub fn cuboid(size: Vec3) -> Mesh {
    let mut b = Builder::new("box");
    let h = size * 0.5;
    let mut face = 0;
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
            b.patch(
                (1, 1),
                |s, t| (origin + du * s + dv * t, n),
                Vec2::new,
                chart(face % 3, face / 3, 3, 2),
            );
            face += 1;
        }
    }
    b.finish()
}

/// A UV sphere of `radius`: u = longitude / 2π (increasing eastward, toward −Z from +X), v =
/// colatitude / π (0 at the north pole). UV1 = UV0.
pub fn uv_sphere(radius: f32, segments: u32, rings: u32) -> Mesh {
    let mut b = Builder::new("sphere");
    let f = |s: f32, t: f32| {
        let (theta, phi) = (PI * t, TAU * s);
        let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        (n * radius, n)
    };
    b.patch((segments.max(3), rings.max(2)), f, Vec2::new, Vec2::new);
    b.finish()
}

/// A capped cylinder around +Y, centred at the origin. Side: u = angle / 2π, v = 0 at the top;
/// caps: planar. UV1: side in the top half, caps side by side in the bottom half.
pub fn cylinder(radius: f32, height: f32, segments: u32) -> Mesh {
    let mut b = Builder::new("cylinder");
    let seg = segments.max(3);
    let hh = height * 0.5;
    b.patch(
        (seg, 1),
        |s, t| {
            let phi = TAU * s;
            let n = Vec3::new(phi.cos(), 0.0, -phi.sin());
            (n * radius + Vec3::Y * (hh - t * height), n)
        },
        Vec2::new,
        |s, t| Vec2::new(0.02 + s * 0.96, 0.02 + t * 0.46),
    );
    for (cap, y) in [(0u32, hh), (1u32, -hh)] {
        let n = Vec3::Y * y.signum();
        b.patch(
            (seg, 1),
            |s, t| {
                let phi = TAU * s;
                let r = radius * (1.0 - t);
                (Vec3::new(r * phi.cos(), y, -r * phi.sin()), n)
            },
            |s, t| {
                let phi = TAU * s;
                let r = 0.5 * (1.0 - t);
                Vec2::new(0.5 + r * phi.cos(), 0.5 + r * phi.sin() * y.signum())
            },
            move |s, t| {
                let phi = TAU * s;
                let r = 0.23 * (1.0 - t);
                Vec2::new(0.25 + 0.5 * cap as f32 + r * phi.cos(), 0.75 + r * phi.sin())
            },
        );
    }
    b.finish()
}

/// A torus around +Y: `major` radius of the ring, `minor` radius of the tube. u = angle around
/// the ring / 2π, v = angle around the tube / 2π. UV1 = UV0.
pub fn torus(major: f32, minor: f32, segments: u32, sides: u32) -> Mesh {
    let mut b = Builder::new("torus");
    b.patch(
        (segments.max(3), sides.max(3)),
        |s, t| {
            let (phi, theta) = (TAU * s, TAU * t);
            let ring = Vec3::new(phi.cos(), 0.0, -phi.sin());
            let n = ring * theta.cos() + Vec3::Y * theta.sin();
            (ring * major + n * minor, n)
        },
        Vec2::new,
        Vec2::new,
    );
    b.finish()
}

/// A checkerboard: `cells` squares a side alternating `a` and `b` (RGBA8).
pub fn checker_texture(size: u32, cells: u32, a: [u8; 4], b: [u8; 4]) -> ImageData {
    let size = size.max(1);
    let cells = cells.clamp(1, size);
    let mut rgba8 = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let odd = (x * cells / size + y * cells / size) % 2 == 1;
            rgba8.extend_from_slice(if odd { &b } else { &a });
        }
    }
    ImageData {
        name: "checker".into(),
        width: size,
        height: size,
        rgba8,
        rgba16: None,
    }
}

/// A brick height field in [0, 1]: 1 on the bricks, 0 in the mortar, with bevelled edges.
/// `rows` brick courses, offset by half a brick every other course (all channels = height).
pub fn brick_height_texture(size: u32, rows: u32) -> ImageData {
    let size = size.max(4);
    let rows = rows.clamp(1, size / 2);
    let course = size as f32 / rows as f32;
    let brick_w = course * 2.0;
    let mortar = (course * 0.08).max(1.0);
    let bevel = (course * 0.12).max(1.0);
    let mut rgba8 = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let (fy, row) = ((y as f32 + 0.5) % course, ((y as f32 + 0.5) / course) as u32);
            let shift = if row % 2 == 1 { brick_w * 0.5 } else { 0.0 };
            let fx = (x as f32 + 0.5 + shift) % brick_w;
            // Distance to the nearest mortar line.
            let d = fy.min(course - fy).min(fx).min(brick_w - fx) - mortar * 0.5;
            let h = (d / bevel).clamp(0.0, 1.0);
            let v = (h * 255.0).round() as u8;
            rgba8.extend_from_slice(&[v, v, v, 255]);
        }
    }
    ImageData {
        name: "brick height".into(),
        width: size,
        height: size,
        rgba8,
        rgba16: None,
    }
}

/// A tangent-space normal map from a height field (red channel, wrapping), by central
/// differences: n = normalize(−∂h/∂x · k, −∂h/∂y_up · k, 1) with y_up toward the image top and
/// k = `strength` (height units per texel). Encoded as (n + 1) / 2.
pub fn normal_from_height(height: &ImageData, strength: f32) -> ImageData {
    bake_normal_map(height, strength, true)
}

/// A glTF tangent-space normal map (x along the tangent = +u, y along the bitangent = toward the
/// image top, 8 bits, encoded (n + 1) / 2) from a height field's red channel (8 or 16 bits), by
/// central differences one texel apart (one-sided at the border unless `wrap`):
/// n = normalize(−k ∂h/∂x, −k ∂h/∂y_up, 1) per texel (the normal leans away from the uphill
/// direction), with `k` the height units per texel.
///
/// For a surface mapped uniformly with L world units per unit of u and v and a bump scale S
/// (world height of h = 1), k = S · W / L for a W-texel-wide map: then the map reproduces bump
/// mapping's n − S∇h (the engine's `bump_map` feature) up to the 8-bit encoding.
pub fn bake_normal_map(height: &ImageData, k: f32, wrap: bool) -> ImageData {
    let (w, h) = (height.width.max(1), height.height.max(1));
    let at = |x: i64, y: i64| {
        let (x, y) = if wrap {
            (x.rem_euclid(w as i64) as u32, y.rem_euclid(h as i64) as u32)
        } else {
            (x.clamp(0, w as i64 - 1) as u32, y.clamp(0, h as i64 - 1) as u32)
        };
        height.channel(x, y, 0)
    };
    let mut rgba8 = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            // One-sided at a clamped border: the span is what the two taps really cover.
            let span = |lo: i64, hi: i64, n: u32| -> f32 {
                if wrap {
                    (hi - lo) as f32
                } else {
                    (hi.min(n as i64 - 1) - lo.max(0)) as f32
                }
            };
            let dx = (at(x + 1, y) - at(x - 1, y)) / span(x - 1, x + 1, w).max(1.0);
            // Rows grow downward: the upward derivative is the negated row derivative.
            let dy_up = -(at(x, y + 1) - at(x, y - 1)) / span(y - 1, y + 1, h).max(1.0);
            let n = Vec3::new(-dx * k, -dy_up * k, 1.0).normalize();
            let e = |c: f32| ((c * 0.5 + 0.5) * 255.0).round() as u8;
            rgba8.extend_from_slice(&[e(n.x), e(n.y), e(n.z), 255]);
        }
    }
    ImageData::rgba8(&format!("{} normals", height.name), w, h, rgba8)
}

/// The bump test's height field h = 0.5 + A sin(2π f u) sin(2π f v) sampled at texel centres
/// ((i + 0.5) / size), as 16-bit or 8-bit grayscale (A ≤ 0.5 keeps h in [0, 1]).
pub fn sine_height_texture(size: u32, frequency: f32, amplitude: f32, sixteen_bits: bool) -> ImageData {
    let size = size.max(1);
    let mut wide = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = ((x as f32 + 0.5) / size as f32, (y as f32 + 0.5) / size as f32);
            let h = 0.5 + amplitude * (TAU * frequency * u).sin() * (TAU * frequency * v).sin();
            let c = (h.clamp(0.0, 1.0) * 65535.0).round() as u16;
            wide.extend_from_slice(&[c, c, c, 65535]);
        }
    }
    let img = ImageData::rgba16("sine height", size, size, wide);
    if sixteen_bits {
        img
    } else {
        ImageData::rgba8("sine height (8-bit)", size, size, img.rgba8)
    }
}

/// A foliage cut-out: soft-edged leaves of random sizes, jittered around a lattice `cell` texels
/// apart (green, alpha the coverage), about a third of the texels above a 0.5 cutoff.
pub fn leaf_texture(size: u32, cell: f32) -> ImageData {
    let mut px = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let (fx, fy) = ((x as f32 + 0.5) / cell, (y as f32 + 0.5) / cell);
            // The nearest of the 3x3 neighbouring leaves, each with its own size and a centre
            // jittered by up to a quarter cell (a per-leaf integer hash).
            let mut best = (f32::MAX, 0.0f32);
            for (dx, dy) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
                let (cx, cy) = (fx.floor() as i32 + dx, fy.floor() as i32 + dy);
                let hash = (cx.wrapping_mul(73_856_093) ^ cy.wrapping_mul(19_349_663)) as u32;
                let r =
                    |k: u32| (hash.wrapping_mul(2_654_435_761).rotate_left(k * 11) >> 16) as f32 / 65535.0;
                let (ox, oy) = (cx as f32 + 0.25 + 0.5 * r(1), cy as f32 + 0.25 + 0.5 * r(2));
                let radius = 0.6 + 0.35 * r(0);
                let d = ((fx - ox).powi(2) + (fy - oy).powi(2)).sqrt() * 2.0;
                if d - radius < best.0 - best.1 {
                    best = (d, radius);
                }
            }
            let (d, radius) = best;
            let a = ((radius - d) / 0.3).clamp(0.0, 1.0);
            let g = (110.0 + 90.0 * (1.0 - d).clamp(0.0, 1.0)) as u8;
            px.extend_from_slice(&[50, g, 40, (a * 255.0).round() as u8]);
        }
    }
    ImageData::rgba8("leaves", size, size, px)
}

/// The embedded scenes give a light's colour as the radiance a white Lambertian surface facing
/// it reflects (directional) or reflects at unit distance (point, spot); the scene's lights are
/// in `KHR_lights_punctual`'s photometric units, π times that (L = albedo / π · E). This scales
/// the colour by π.
pub fn lambertian_units(light: Light) -> Light {
    light.with_color(light.color() * std::f32::consts::PI)
}

/// A small builder over [`Scene`] shared by samples and tests.
#[derive(Debug, Default)]
pub struct SceneBuilder {
    scene: Scene,
}

impl SceneBuilder {
    /// An empty scene with a default camera and ambient light.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a mesh, returns its index.
    pub fn mesh(&mut self, mesh: Mesh) -> usize {
        self.scene.meshes.push(mesh);
        self.scene.meshes.len() - 1
    }

    /// Adds a material, returns its index.
    pub fn material(&mut self, material: Material) -> usize {
        self.scene.materials.push(material);
        self.scene.materials.len() - 1
    }

    /// Adds an image with a default (linear, repeating) sampler; returns a texture reference.
    pub fn texture(&mut self, image: ImageData, sampler: SamplerInfo) -> TextureRef {
        self.scene.images.push(image);
        self.scene.samplers.push(sampler);
        TextureRef {
            image: self.scene.images.len() - 1,
            sampler: self.scene.samplers.len() - 1,
            tex_coord: 0,
            transform: UvTransform::default(),
        }
    }

    /// Places a mesh with a material.
    pub fn object(&mut self, name: &str, mesh: usize, material: usize, transform: Mat4) -> &mut Self {
        self.scene.objects.push(super::Object {
            name: name.to_string(),
            mesh,
            material,
            transform,
            node: None,
        });
        self
    }

    /// Adds a light in the scene's photometric units, as [`Scene::lights`] holds it
    /// (directional in lux, point and spot in candela: see [`Light`] and its unit-named
    /// constructors).
    pub fn light(&mut self, light: Light) -> &mut Self {
        self.scene.lights.push(light);
        self
    }

    /// Adds a light whose colour is given in [`lambertian_units`] (the embedded scenes' way:
    /// 1 is the radiance a white Lambertian surface facing the light reflects); stored ×π.
    pub fn lambertian_light(&mut self, light: Light) -> &mut Self {
        self.scene.lights.push(lambertian_units(light));
        self
    }

    /// Sets the camera.
    pub fn camera(&mut self, camera: Camera) -> &mut Self {
        self.scene.camera = camera;
        self
    }

    /// Sets the ambient light.
    pub fn ambient(&mut self, ambient: Vec3) -> &mut Self {
        self.scene.ambient = ambient;
        self
    }

    /// The scene.
    pub fn build(self) -> Scene {
        self.scene
    }
}

/// A perfect mirror (metallic 1, roughness 0) tinted `tint`.
pub fn mirror_material(name: &str, tint: Vec3) -> Material {
    Material {
        metallic: 1.0,
        roughness: 0.0,
        ..Material::color(name, tint, 0.0)
    }
}

/// A camera looking at `target` from `eye` (45° field of view, near 0.05, far 60).
fn look(eye: Vec3, target: Vec3) -> Camera {
    Camera {
        eye,
        target,
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.05,
        far: 60.0,
    }
}

/// A `size` wide plane (as [`plane`]) displaced along +Y by `scale` · (h − 1) from `height`'s
/// red channel (bilinear, clamped), `cells` quads a side, with normals from the displaced
/// surface's analytic gradient (central differences of the bilinear height).
pub fn displaced_plane(size: f32, height: &ImageData, scale: f32, cells: u32) -> Mesh {
    let sample = |u: f32, v: f32| -> f32 {
        let (w, hh) = (height.width.max(1), height.height.max(1));
        let (x, y) = (u * w as f32 - 0.5, v * hh as f32 - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at = |i: f32, j: f32| {
            height.channel(
                (i as i64).clamp(0, w as i64 - 1) as u32,
                (j as i64).clamp(0, hh as i64 - 1) as u32,
                0,
            )
        };
        let a = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
        let c = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
        a * (1.0 - fy) + c * fy
    };
    let mut b = Builder::new("displaced plane");
    let half = size * 0.5;
    let e = 0.5 / height.width.max(1) as f32;
    b.patch(
        (cells, cells),
        |s, t| {
            let y = scale * (sample(s, t) - 1.0);
            let dhdu = (sample(s + e, t) - sample(s - e, t)) / (2.0 * e);
            let dhdv = (sample(s, t + e) - sample(s, t - e)) / (2.0 * e);
            let n = Vec3::new(-scale * dhdu / size, 1.0, -scale * dhdv / size);
            (Vec3::new(-half + s * size, y, -half + t * size), n)
        },
        Vec2::new,
        Vec2::new,
    );
    b.finish()
}

/// The six walls of a closed box facing in (a room), centred at `center` with full extents
/// `size`, with materials in the order −X, +X, −Y (floor), +Y (ceiling), −Z, +Z; objects named
/// after their wall.
pub fn inward_box(b: &mut SceneBuilder, center: Vec3, size: Vec3, materials: [usize; 6]) {
    use std::f32::consts::{FRAC_PI_2, PI};
    let quad = b.mesh(plane(1.0, 4));
    let (w, h, d) = (size.x, size.y, size.z);
    let t = |p: Vec3| Mat4::from_translation(center + p);
    let walls = [
        (
            "left wall",
            t(Vec3::new(-w / 2.0, 0.0, 0.0)) * Mat4::from_rotation_z(-FRAC_PI_2),
            Vec3::new(h, 1.0, d),
        ),
        (
            "right wall",
            t(Vec3::new(w / 2.0, 0.0, 0.0)) * Mat4::from_rotation_z(FRAC_PI_2),
            Vec3::new(h, 1.0, d),
        ),
        ("floor", t(Vec3::new(0.0, -h / 2.0, 0.0)), Vec3::new(w, 1.0, d)),
        (
            "ceiling",
            t(Vec3::new(0.0, h / 2.0, 0.0)) * Mat4::from_rotation_x(PI),
            Vec3::new(w, 1.0, d),
        ),
        (
            "back wall",
            t(Vec3::new(0.0, 0.0, -d / 2.0)) * Mat4::from_rotation_x(FRAC_PI_2),
            Vec3::new(w, 1.0, h),
        ),
        (
            "front wall",
            t(Vec3::new(0.0, 0.0, d / 2.0)) * Mat4::from_rotation_x(-FRAC_PI_2),
            Vec3::new(w, 1.0, h),
        ),
    ];
    for ((name, place, scale), m) in walls.into_iter().zip(materials) {
        b.object(name, quad, m, place * Mat4::from_scale(scale));
    }
}

/// Sphere (row, col) of the metal-rough grid: metalness row / 4, roughness col / 4 (clamped to
/// 0.05 so the sharpest highlight stays wider than a pixel), base colour (1, 0.8, 0.5).
pub fn metal_rough_sphere(row: u32, col: u32) -> Material {
    Material {
        name: format!("metal {row} rough {col}"),
        base_color: Vec4::new(1.0, 0.8, 0.5, 1.0),
        metallic: row as f32 / 4.0,
        roughness: (col as f32 / 4.0).max(0.05),
        ..Default::default()
    }
}

/// A classic specular map for the sample: stripes of specular intensity (R) crossed with gloss
/// (G) bands.
pub fn stripes_specular_map(size: u32) -> ImageData {
    let mut px = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let intensity = if (x * 4 / size) % 2 == 0 { 255 } else { 40 };
            let gloss = (255 - y * 255 / size.max(1)) as u8;
            px.extend_from_slice(&[intensity, gloss, 0, 255]);
        }
    }
    ImageData::rgba8("specular map", size, size, px)
}

/// Converts a classic specular map (R: specular intensity, G: gloss, linear) to glTF's inputs:
/// a `KHR_materials_specular` specular texture (A = intensity) and a metallicRoughness texture
/// (G = roughness = 1 − gloss, B = 0: dielectric).
pub fn specular_gloss_maps(map: &ImageData) -> (ImageData, ImageData) {
    let mut spec = Vec::with_capacity(map.rgba8.len());
    let mut rough = Vec::with_capacity(map.rgba8.len());
    for p in map.rgba8.chunks_exact(4) {
        spec.extend_from_slice(&[255, 255, 255, p[0]]);
        rough.extend_from_slice(&[0, 255 - p[1], 0, 255]);
    }
    (
        ImageData::rgba8(&format!("{} (specular)", map.name), map.width, map.height, spec),
        ImageData::rgba8(&format!("{} (roughness)", map.name), map.width, map.height, rough),
    )
}

/// A xorshift32 generator (Marsaglia 2003, "Xorshift RNGs", shifts 13, 17, 5) of floats in
/// [0, 1] from `seed` (0 is taken as 1): the fixed-seed randomness of the procedural scenes, the
/// shadow filters' Poisson disk and the reference's sample points.
pub fn xorshift32(seed: u32) -> impl FnMut() -> f32 {
    let mut s = seed.max(1);
    move || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s as f32 / u32::MAX as f32
    }
}

/// The parallax tests' height field (16-bit, `size`² texels): smooth bumps
/// (h = 0.6 + 0.25 sin(2π·3u) sin(2π·3v)), thin walls of 2 texels at h = 1 every quarter of the
/// map, and round pits down to h = 0.05.
pub fn relief_test_height(size: u32) -> ImageData {
    let size = size.max(8);
    let mut wide = Vec::with_capacity((size * size * 4) as usize);
    let wall = (size / 4).max(4);
    let pit_r = size as f32 / 40.0;
    for y in 0..size {
        for x in 0..size {
            let (u, v) = ((x as f32 + 0.5) / size as f32, (y as f32 + 0.5) / size as f32);
            let mut h = 0.6 + 0.25 * (TAU * 3.0 * u).sin() * (TAU * 3.0 * v).sin();
            if x % wall < 2 || y % wall < 2 {
                h = 1.0;
            }
            // Pits at the centres of the walled cells, offset by an eighth.
            let (cx, cy) = (
                ((x / wall) as f32 + 0.62) * wall as f32,
                ((y / wall) as f32 + 0.38) * wall as f32,
            );
            if ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt() < pit_r {
                h = 0.05;
            }
            let c = (h.clamp(0.0, 1.0) * 65535.0).round() as u16;
            wide.extend_from_slice(&[c, c, c, 65535]);
        }
    }
    ImageData::rgba16("relief test height", size, size, wide)
}
