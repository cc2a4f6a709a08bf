//! CPU ground truth: a ray caster over the scene's triangles, for judging the GPU techniques.
//!
//! A bounding-volume hierarchy (median split on the longest centroid axis, four triangles a leaf)
//! over world-space triangles, ray–triangle tests by Möller and Trumbore (1997, "Fast, Minimum
//! Storage Ray/Triangle Intersection"). [`shadow_reference`] casts one ray per pixel centre
//! through the camera, then a shadow ray to the light, and returns the exact visibility, the
//! background mask and the light-facing mask for the same camera and light the GPU used.
#![forbid(unsafe_code)]

use glam::{Mat4, Vec3};

use crate::scene::{Camera, Light, Scene};

pub mod cascades;
pub mod coverage;
pub mod ibl;
pub mod parallax;
pub mod sheen;
pub mod skinning;

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: first triangle; inner: left child (right child = left + 1).
    first: u32,
    /// Triangles in a leaf; 0 for inner nodes.
    count: u32,
}

/// A BVH over world-space triangles.
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<[Vec3; 3]>,
    /// Object index of each triangle.
    objects: Vec<u32>,
    normals: Vec<[Vec3; 3]>,
    /// Per triangle vertex: the base-colour texture's coordinates (its UV set and transform),
    /// for the alpha test.
    base_uvs: Vec<[glam::Vec2; 3]>,
}

/// A ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray.
    pub t: f32,
    /// Triangle index (in build order).
    pub triangle: u32,
    /// Object index in the scene.
    pub object: u32,
    /// Unit geometric normal of the triangle (as wound).
    pub normal: Vec3,
    /// Unit interpolated vertex normal (world space) at the hit.
    pub shading_normal: Vec3,
}

fn slab(lo: Vec3, hi: Vec3, o: Vec3, inv: Vec3, t_max: f32) -> bool {
    let t0 = (lo - o) * inv;
    let t1 = (hi - o) * inv;
    let tmin = t0.min(t1).max_element().max(0.0);
    let tmax = t0.max(t1).min_element().min(t_max);
    tmin <= tmax
}

/// Möller–Trumbore; returns (t, u, v) for a hit in (1e-7, t_max), u and v the barycentric
/// weights of the second and third vertex.
fn intersect(tri: &[Vec3; 3], o: Vec3, d: Vec3, t_max: f32) -> Option<(f32, f32, f32)> {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - tri[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > 1e-7 && t < t_max).then_some((t, u, v))
}

impl Bvh {
    /// Builds over every object of `scene` (world space).
    pub fn new(scene: &Scene) -> Bvh {
        let mut tris = Vec::new();
        let mut objects = Vec::new();
        let mut normals = Vec::new();
        let mut base_uvs = Vec::new();
        for (oi, o) in scene.objects.iter().enumerate() {
            let m = &scene.meshes[o.mesh];
            let tex = scene.materials.get(o.material).and_then(|m| m.base_color_texture);
            let uv = |i: u32| {
                let v = &m.vertices[i as usize];
                let Some(t) = tex else { return glam::Vec2::ZERO };
                let set = glam::Vec2::from(if t.tex_coord == 1 { v.uv1 } else { v.uv0 });
                let [r0, r1] = t.transform.rows();
                glam::Vec2::new(
                    r0[0] * set.x + r0[1] * set.y + r0[2],
                    r1[0] * set.x + r1[1] * set.y + r1[2],
                )
            };
            let nm = glam::Mat3::from_mat4(o.transform).inverse().transpose();
            for t in m.indices.chunks_exact(3) {
                let p = |i: u32| {
                    o.transform
                        .transform_point3(Vec3::from(m.vertices[i as usize].position))
                };
                let n = |i: u32| (nm * Vec3::from(m.vertices[i as usize].normal)).normalize_or(Vec3::Y);
                tris.push([p(t[0]), p(t[1]), p(t[2])]);
                normals.push([n(t[0]), n(t[1]), n(t[2])]);
                base_uvs.push([uv(t[0]), uv(t[1]), uv(t[2])]);
                objects.push(oi as u32);
            }
        }
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let centroids: Vec<Vec3> = tris.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let mut nodes = vec![Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            first: 0,
            count: 0,
        }];
        let mut stack = vec![(0usize, 0usize, order.len())];
        while let Some((ni, start, end)) = stack.pop() {
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            let (mut clo, mut chi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            for &t in &order[start..end] {
                for v in &tris[t as usize] {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
                clo = clo.min(centroids[t as usize]);
                chi = chi.max(centroids[t as usize]);
            }
            nodes[ni].lo = lo;
            nodes[ni].hi = hi;
            let extent = chi - clo;
            if end - start <= 4 || extent.max_element() <= 0.0 {
                nodes[ni].first = start as u32;
                nodes[ni].count = (end - start) as u32;
                continue;
            }
            let axis = if extent.x >= extent.y && extent.x >= extent.z {
                0
            } else if extent.y >= extent.z {
                1
            } else {
                2
            };
            let mid = (start + end) / 2;
            order[start..end].select_nth_unstable_by(mid - start, |a, b| {
                centroids[*a as usize][axis].total_cmp(&centroids[*b as usize][axis])
            });
            let left = nodes.len();
            nodes.push(nodes[ni]);
            nodes.push(nodes[ni]);
            nodes[ni].first = left as u32;
            nodes[ni].count = 0;
            stack.push((left, start, mid));
            stack.push((left + 1, mid, end));
        }
        let tris_sorted: Vec<[Vec3; 3]> = order.iter().map(|&t| tris[t as usize]).collect();
        let objects_sorted: Vec<u32> = order.iter().map(|&t| objects[t as usize]).collect();
        let normals_sorted: Vec<[Vec3; 3]> = order.iter().map(|&t| normals[t as usize]).collect();
        let uvs_sorted: Vec<[glam::Vec2; 3]> = order.iter().map(|&t| base_uvs[t as usize]).collect();
        Bvh {
            nodes,
            tris: tris_sorted,
            objects: objects_sorted,
            normals: normals_sorted,
            base_uvs: uvs_sorted,
        }
    }

    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.tris.len()
    }

    /// Triangle `i`'s world-space corners and its object's index (build order, as
    /// [`Hit::triangle`]).
    pub fn triangle(&self, i: usize) -> ([Vec3; 3], u32) {
        (self.tris[i], self.objects[i])
    }

    fn traverse(&self, o: Vec3, d: Vec3, t_max: f32, any: bool) -> Option<Hit> {
        self.traverse_filtered(o, d, t_max, any, &|_, _, _| true)
    }

    /// Traversal that counts a hit only where `accept(triangle, u, v)` (barycentric weights of
    /// the second and third vertex) says so.
    fn traverse_filtered(
        &self,
        o: Vec3,
        d: Vec3,
        mut t_max: f32,
        any: bool,
        accept: &dyn Fn(u32, f32, f32) -> bool,
    ) -> Option<Hit> {
        if self.tris.is_empty() {
            return None;
        }
        let inv = Vec3::ONE / d;
        let mut best: Option<Hit> = None;
        let mut stack = vec![0usize];
        while let Some(ni) = stack.pop() {
            let n = self.nodes[ni];
            if !slab(n.lo, n.hi, o, inv, t_max) {
                continue;
            }
            if n.count == 0 {
                stack.push(n.first as usize);
                stack.push(n.first as usize + 1);
                continue;
            }
            for ti in n.first..n.first + n.count {
                let tri = &self.tris[ti as usize];
                if let Some((t, u, v)) = intersect(tri, o, d, t_max) {
                    if !accept(ti, u, v) {
                        continue;
                    }
                    t_max = t;
                    let n = &self.normals[ti as usize];
                    best = Some(Hit {
                        t,
                        triangle: ti,
                        object: self.objects[ti as usize],
                        normal: (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or(Vec3::Y),
                        shading_normal: (n[0] * (1.0 - u - v) + n[1] * u + n[2] * v).normalize_or(Vec3::Y),
                    });
                    if any {
                        return best;
                    }
                }
            }
        }
        best
    }

    /// The closest hit along the unit direction `d` before `t_max`.
    pub fn closest(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<Hit> {
        self.traverse(o, d, t_max, false)
    }

    /// Whether anything lies along `d` before `t_max`.
    pub fn occluded(&self, o: Vec3, d: Vec3, t_max: f32) -> bool {
        self.traverse(o, d, t_max, true).is_some()
    }

    /// Whether triangle `ti` at barycentrics (u, v) passes its material's alpha test as the
    /// engine's passes apply it: MASK below the cutoff and BLEND below 0.5 are holes (the shadow
    /// pass's rule), alpha = base colour factor × the base texture's texel (nearest, level 0,
    /// with the sampler's wrap) at the interpolated coordinates.
    pub fn solid_at(&self, scene: &Scene, ti: u32, u: f32, v: f32) -> bool {
        use crate::scene::{AlphaMode, Wrap};
        let Some(obj) = scene.objects.get(self.objects[ti as usize] as usize) else {
            return true;
        };
        let Some(m) = scene.materials.get(obj.material) else {
            return true;
        };
        let cutoff = match m.alpha_mode {
            AlphaMode::Opaque => return true,
            AlphaMode::Mask => m.alpha_cutoff,
            AlphaMode::Blend => 0.5,
        };
        let mut alpha = m.base_color.w;
        if let Some(t) = m.base_color_texture {
            if let Some(img) = scene.images.get(t.image) {
                let uv = self.base_uvs[ti as usize];
                let p = uv[0] * (1.0 - u - v) + uv[1] * u + uv[2] * v;
                let wrap = scene
                    .samplers
                    .get(t.sampler)
                    .map_or([Wrap::Repeat; 2], |s| s.wrap);
                let texel = |c: f32, n: u32, w: Wrap| -> u32 {
                    let i = (c * n as f32).floor() as i64;
                    let n = n as i64;
                    (match w {
                        Wrap::Repeat => i.rem_euclid(n),
                        Wrap::Clamp => i.clamp(0, n - 1),
                        Wrap::MirroredRepeat => {
                            let k = i.rem_euclid(2 * n);
                            if k < n {
                                k
                            } else {
                                2 * n - 1 - k
                            }
                        }
                    }) as u32
                };
                let (x, y) = (
                    texel(p.x, img.width.max(1), wrap[0]),
                    texel(p.y, img.height.max(1), wrap[1]),
                );
                alpha *= img.channel(x, y, 3);
            }
        }
        alpha >= cutoff
    }

    /// [`Bvh::closest`] through alpha-tested holes ([`Bvh::solid_at`]).
    pub fn closest_alpha(&self, scene: &Scene, o: Vec3, d: Vec3, t_max: f32) -> Option<Hit> {
        self.traverse_filtered(o, d, t_max, false, &|ti, u, v| self.solid_at(scene, ti, u, v))
    }

    /// [`Bvh::occluded`] through alpha-tested holes ([`Bvh::solid_at`]).
    pub fn occluded_alpha(&self, scene: &Scene, o: Vec3, d: Vec3, t_max: f32) -> bool {
        self.traverse_filtered(o, d, t_max, true, &|ti, u, v| self.solid_at(scene, ti, u, v))
            .is_some()
    }
}

/// Per-pixel ground truth for one light.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowReference {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 1 where the light reaches the surface seen through the pixel centre, else 0.
    pub visibility: Vec<f32>,
    /// True where the pixel centre sees no geometry.
    pub background: Vec<bool>,
    /// True where the surface faces the light (and, for a spot, lies inside its outer cone).
    pub light_facing: Vec<bool>,
    /// Object seen through the pixel (u32::MAX for background), for silhouette bands.
    pub object: Vec<u32>,
}

/// The primary ray through pixel centre (x + ½, y + ½) of a `width` x `height` image.
pub fn camera_ray(camera: &Camera, width: u32, height: u32, x: u32, y: u32) -> (Vec3, Vec3) {
    let inv: Mat4 = (camera.projection(width as f32 / height as f32) * camera.view()).inverse();
    let ndc_x = (x as f32 + 0.5) / width as f32 * 2.0 - 1.0;
    let ndc_y = (y as f32 + 0.5) / height as f32 * 2.0 - 1.0;
    let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
    let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    (near, (far - near).normalize_or(Vec3::NEG_Z))
}

/// Casts the scene's camera rays and shadow rays toward `light` (which need not cast shadows on
/// the GPU: the reference ignores the flag); alpha-tested surfaces are holes where their alpha
/// test fails ([`Bvh::solid_at`]), for both.
pub fn shadow_reference(scene: &Scene, bvh: &Bvh, light: &Light, width: u32, height: u32) -> ShadowReference {
    let n = (width * height) as usize;
    let mut out = ShadowReference {
        width,
        height,
        visibility: vec![0.0; n],
        background: vec![true; n],
        light_facing: vec![false; n],
        object: vec![u32::MAX; n],
    };
    let (lo, hi) = scene.bounds();
    let scale = (hi - lo).length().max(1e-3);
    for y in 0..height {
        for x in 0..width {
            let i = (y * width + x) as usize;
            let (o, d) = camera_ray(&scene.camera, width, height, x, y);
            // Alpha-tested surfaces are holes where their alpha fails, for the camera (the
            // lighting pass discards there) and for the light (the shadow pass does).
            let Some(hit) = bvh.closest_alpha(scene, o, d, f32::MAX) else {
                continue;
            };
            out.background[i] = false;
            out.object[i] = hit.object;
            let p = o + d * hit.t;
            // The side of the surface the camera sees.
            let nrm = if hit.normal.dot(d) > 0.0 {
                -hit.normal
            } else {
                hit.normal
            };
            let (to_light, dist, in_cone) = match *light {
                Light::Directional { direction, .. } => (direction.normalize_or(Vec3::Y), f32::MAX, true),
                Light::Point { position, .. } => {
                    let v = position - p;
                    (v.normalize_or(Vec3::Y), v.length(), true)
                }
                Light::Spot {
                    position,
                    direction,
                    outer_cone,
                    ..
                } => {
                    let v = position - p;
                    let l = v.normalize_or(Vec3::Y);
                    (
                        l,
                        v.length(),
                        (-l).dot(direction.normalize_or(-Vec3::Y)) >= outer_cone.cos(),
                    )
                }
            };
            out.light_facing[i] = nrm.dot(to_light) > 0.0 && in_cone;
            let origin = p + nrm * (scale * 1e-5);
            let blocked = bvh.occluded_alpha(scene, origin, to_light, dist);
            out.visibility[i] = if blocked || nrm.dot(to_light) <= 0.0 {
                0.0
            } else {
                1.0
            };
        }
    }
    out
}

impl ShadowReference {
    /// How well a rendered visibility image (0..1 per pixel, same size) matches: the fraction of
    /// light-facing pixels outside a `band`-pixel band around shadow and silhouette edges where
    /// the two differ by more than one half, and the number of pixels compared.
    pub fn mismatch(&self, visibility: &[f32], band: u32) -> (f64, usize) {
        let band = self.edge_band(band);
        let (mut bad, mut n) = (0usize, 0usize);
        for (i, v) in visibility.iter().enumerate().take(self.visibility.len()) {
            if self.background[i] || !self.light_facing[i] || band[i] {
                continue;
            }
            n += 1;
            bad += usize::from((v - self.visibility[i]).abs() > 0.5);
        }
        (bad as f64 / n.max(1) as f64, n)
    }

    /// Mean |rendered − true| visibility over the light-facing, non-background pixels, edges
    /// included: what a benchmark charts (aliasing, blur and acne all count).
    pub fn mean_error(&self, visibility: &[f32]) -> f64 {
        let (mut sum, mut n) = (0.0f64, 0usize);
        for (i, v) in visibility.iter().enumerate().take(self.visibility.len()) {
            if self.background[i] || !self.light_facing[i] {
                continue;
            }
            n += 1;
            sum += (v - self.visibility[i]).abs() as f64;
        }
        sum / n.max(1) as f64
    }

    /// Pixels within `radius` pixels of a visibility edge or a silhouette (object or background
    /// change): the band a shadow map cannot be expected to match exactly.
    pub fn edge_band(&self, radius: u32) -> Vec<bool> {
        let (w, h) = (self.width as i64, self.height as i64);
        let idx = |x: i64, y: i64| (y * w + x) as usize;
        let mut edge = vec![false; self.visibility.len()];
        for y in 0..h {
            for x in 0..w {
                let i = idx(x, y);
                for (dx, dy) in [(1i64, 0i64), (0, 1)] {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= w || ny >= h {
                        continue;
                    }
                    let j = idx(nx, ny);
                    if self.object[i] != self.object[j]
                        || (self.visibility[i] - self.visibility[j]).abs() > 0.5
                    {
                        edge[i] = true;
                        edge[j] = true;
                    }
                }
            }
        }
        let r = radius as i64;
        let mut band = vec![false; edge.len()];
        for y in 0..h {
            for x in 0..w {
                if !edge[idx(x, y)] {
                    continue;
                }
                for yy in (y - r).max(0)..=(y + r).min(h - 1) {
                    for xx in (x - r).max(0)..=(x + r).min(w - 1) {
                        band[idx(xx, yy)] = true;
                    }
                }
            }
        }
        band
    }
}

/// The visible fraction of an area light from the surface seen through each pixel centre:
/// `m` × `m` stratified points on the parallelogram (cell centres), a point counting when the
/// segment to it is unoccluded and the surface faces it. None where the pixel sees background.
pub fn area_light_visibility(
    scene: &Scene,
    bvh: &Bvh,
    light: &crate::scene::area_light::AreaLight,
    width: u32,
    height: u32,
    m: u32,
) -> Vec<Option<f32>> {
    let (lo, hi) = scene.bounds();
    let scale = (hi - lo).length().max(1e-3);
    let m = m.max(1);
    let points: Vec<Vec3> = (0..m * m)
        .map(|k| {
            light.point(glam::Vec2::new(
                ((k % m) as f32 + 0.5) / m as f32,
                ((k / m) as f32 + 0.5) / m as f32,
            ))
        })
        .collect();
    let mut out = vec![None; (width * height) as usize];
    for y in 0..height {
        for x in 0..width {
            let (o, d) = camera_ray(&scene.camera, width, height, x, y);
            let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                continue;
            };
            let p = o + d * hit.t;
            let nrm = if hit.normal.dot(d) > 0.0 {
                -hit.normal
            } else {
                hit.normal
            };
            let origin = p + nrm * (scale * 1e-5);
            let visible = points
                .iter()
                .filter(|&&q| {
                    let v = q - origin;
                    nrm.dot(v) > 0.0 && !bvh.occluded(origin, v.normalize(), v.length())
                })
                .count();
            out[(y * width + x) as usize] = Some(visible as f32 / points.len() as f32);
        }
    }
    out
}

/// What a mirror ray tracer sees through one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorSample {
    /// Colour: the product of the mirrors' Fresnel reflectances along the path (Schlick, F0 = the
    /// mirror's base colour) times the base colour of the
    /// first non-mirror surface (unlit), or times `background(direction)` when the path escapes.
    pub color: Vec3,
    /// Objects along the path, up to four: the mirrors hit, then the surface seen (if any).
    pub path: [Option<u32>; 4],
    /// Mirror bounces taken.
    pub bounces: u32,
    /// Where the path ended on a surface (None when it escaped).
    pub end: Option<Vec3>,
}

/// The true reflection of an unlit scene: rays from the camera through pixel centres reflect
/// off perfect mirrors (interpolated normals, self-reflection included; each bounce weighted by
/// the metal's Schlick Fresnel, F0 = base colour) up to `max_bounces`
/// times and take the base colour (factor × vertex colour, checker ignored) of the surface they
/// end on, or `background` of their direction. Row-major, rows top first.
pub fn mirror_reference(
    scene: &Scene,
    bvh: &Bvh,
    width: u32,
    height: u32,
    max_bounces: u32,
    background: &dyn Fn(Vec3) -> Vec3,
) -> Vec<MirrorSample> {
    let (lo, hi) = scene.bounds();
    let eps = (hi - lo).length().max(1e-3) * 1e-5;
    let mut out = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let (mut o, mut d) = camera_ray(&scene.camera, width, height, x, y);
            let mut tint = Vec3::ONE;
            let mut path = [None; 4];
            let mut bounces = 0;
            let mut end = None;
            let color = loop {
                let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                    break tint * background(d);
                };
                end = Some(o + d * hit.t);
                if (bounces as usize) < path.len() {
                    path[bounces as usize] = Some(hit.object);
                }
                let obj = &scene.objects[hit.object as usize];
                let mat = &scene.materials[obj.material];
                if !mat.is_mirror() || bounces >= max_bounces {
                    break tint * mat.base_color.truncate();
                }
                let mut n = hit.shading_normal;
                if n.dot(d) > 0.0 {
                    n = -n;
                }
                let p = o + d * hit.t;
                // Schlick's Fresnel of a metal (F0 = base colour, F90 = 1), as glTF's BRDF.
                let base = mat.base_color.truncate();
                let cos = (-d.dot(n)).clamp(0.0, 1.0);
                tint *= base + (Vec3::ONE - base) * (1.0 - cos).powi(5);
                d = (d - 2.0 * d.dot(n) * n).normalize();
                o = p + n * eps;
                bounces += 1;
            };
            out.push(MirrorSample {
                color,
                path,
                bounces,
                end,
            });
        }
    }
    out
}

/// Area of the unit pixel square [x, x+1] × [y, y+1] on the side n · (q − a) ≥ 0 of a line
/// (polygon clipping): the exact coverage a one-pixel box filter converges to at an edge.
pub fn half_plane_coverage(x: f32, y: f32, a: glam::Vec2, n: glam::Vec2) -> f32 {
    use glam::Vec2;
    let square = [
        Vec2::new(x, y),
        Vec2::new(x + 1.0, y),
        Vec2::new(x + 1.0, y + 1.0),
        Vec2::new(x, y + 1.0),
    ];
    let side = |q: Vec2| n.dot(q - a);
    let mut poly = Vec::with_capacity(6);
    for i in 0..4 {
        let (p, q) = (square[i], square[(i + 1) % 4]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            poly.push(p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            poly.push(p + (q - p) * (sp / (sp - sq)));
        }
    }
    let mut area = 0.0;
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        area += p.x * q.y - q.x * p.y;
    }
    (area * 0.5).abs()
}

/// The analytic shaded normal of bump mapping (n − S∇h, normalised) on a `size` x `size` plane
/// (normal +Y, u along +X, v along +Z) with the height field
/// h = 0.5 + A sin(2π f u) sin(2π f v) and bump scale `scale`, at texture coordinates (u, v).
pub fn sine_bump_normal(u: f32, v: f32, amplitude: f32, frequency: f32, size: f32, scale: f32) -> Vec3 {
    let k = std::f32::consts::TAU * frequency;
    let dhdx = amplitude * k * (k * u).cos() * (k * v).sin() / size;
    let dhdz = amplitude * k * (k * u).sin() * (k * v).cos() / size;
    Vec3::new(-scale * dhdx, 1.0, -scale * dhdz).normalize()
}

/// The glTF 2.0 metallic-roughness BRDF times n·l, evaluated on the CPU from the specification's
/// Appendix B (and `KHR_materials_specular`), written out term by term to judge the shader:
///
/// - D = α² / (π ((n·h)² (α² − 1) + 1)²), α = roughness², with χ⁺(n·h);
/// - V = G / (4 |n·l| |n·v|), G = G₁(l) G₁(v), G₁(x) = 2 |n·x| / (|n·x| + √(α² + (1 − α²)(n·x)²));
/// - F = F₀ + (F₉₀ − F₀)(1 − |v·h|)⁵;
/// - dielectric: F₀ = min(0.04 · specular colour, 1) · specular, F₉₀ = specular, and
///   f = (1 − max(F)) · base / π + F · D · V; metal: F₀ = base, F₉₀ = 1, f = F · D · V;
/// - the two mixed by metalness.
#[allow(clippy::too_many_arguments)]
pub fn gltf_brdf_cos(
    base: Vec3,
    metallic: f32,
    roughness: f32,
    specular_color: Vec3,
    specular: f32,
    n: Vec3,
    l: Vec3,
    v: Vec3,
) -> Vec3 {
    gltf_brdf_cos_ior(base, metallic, roughness, specular_color, specular, 1.5, n, l, v)
}

/// [`gltf_brdf_cos`] with `KHR_materials_ior`: the dielectric's F₀ is
/// min(((ior − 1) / (ior + 1))² · specular colour, 1) · specular (the extension's combination
/// with `KHR_materials_specular`).
#[allow(clippy::too_many_arguments)]
pub fn gltf_brdf_cos_ior(
    base: Vec3,
    metallic: f32,
    roughness: f32,
    specular_color: Vec3,
    specular: f32,
    ior: f32,
    n: Vec3,
    l: Vec3,
    v: Vec3,
) -> Vec3 {
    let (n, l, v) = (n.normalize(), l.normalize(), v.normalize());
    let nl = n.dot(l);
    if nl <= 0.0 {
        return Vec3::ZERO;
    }
    let h = (l + v).normalize();
    let vh = v.dot(h).abs();
    let dv = ggx_dv(roughness, n, l, v);
    let schlick = |f0: Vec3, f90: Vec3| f0 + (f90 - f0) * (1.0 - vh).powi(5);
    let f0_ior = ((ior - 1.0) / (ior + 1.0)).powi(2);
    let f0_d = (f0_ior * specular_color).min(Vec3::ONE) * specular;
    let f_d = schlick(f0_d, Vec3::splat(specular));
    let dielectric = (1.0 - f_d.max_element()) * base / std::f32::consts::PI + f_d * dv;
    let metal = schlick(base, Vec3::ONE) * dv;
    (dielectric * (1.0 - metallic) + metal * metallic) * nl
}

/// Appendix B's `specular_brdf` without its Fresnel: D · V for unit n, l (n · l > 0) and v, with
/// D = α² / (π ((n·h)² (α² − 1) + 1)²), α = roughness², χ⁺(n·h), and V = G / (4 |n·l| |n·v|),
/// G the separable Smith-GGX term.
fn ggx_dv(roughness: f32, n: Vec3, l: Vec3, v: Vec3) -> f32 {
    let (nl, nv) = (n.dot(l), n.dot(v).abs());
    let nh = n.dot((l + v).normalize());
    let alpha = roughness.clamp(0.0, 1.0).powi(2);
    let a2 = (alpha * alpha).max(1e-7);
    let d = if nh > 0.0 {
        a2 / (std::f32::consts::PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2))
    } else {
        0.0
    };
    let g1 = |x: f32| 2.0 * x / (x + (a2 + (1.0 - a2) * x * x).sqrt());
    d * g1(nl) * g1(nv) / (4.0 * nl * nv).max(1e-12)
}

/// `KHR_materials_clearcoat` over a base material, from the extension's specification:
/// `coated = mix(base, clearcoat_brdf, clearcoat · Fc)`, the layer `clearcoat_brdf` Appendix B's
/// `specular_brdf` (D · V, no Fresnel) on the coat's normal `nc` with α = roughness², and the
/// weight's Fresnel Fc = 0.04 + 0.96 (1 − |v · nc|)⁵ (IOR 1.5, at the view, not the half
/// vector). `base_cos` is the base material's f · (n · l) at the same directions (for instance
/// [`gltf_brdf_cos_ior`] on the base's own normal); the result is the coated f · cos, each layer
/// with its own cosine.
pub fn clearcoat_cos(base_cos: Vec3, factor: f32, roughness: f32, nc: Vec3, l: Vec3, v: Vec3) -> Vec3 {
    let (nc, l, v) = (nc.normalize(), l.normalize(), v.normalize());
    let fc = 0.04 + 0.96 * (1.0 - nc.dot(v).abs()).powi(5);
    let weight = factor.clamp(0.0, 1.0) * fc;
    let nl = nc.dot(l);
    let layer = if nl <= 0.0 {
        0.0
    } else {
        ggx_dv(roughness, nc, l, v) * nl
    };
    base_cos * (1.0 - weight) + Vec3::splat(weight * layer)
}
