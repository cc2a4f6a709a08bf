//! Tangent frames for normal mapping: the seed's per-triangle method and MikkTSpace.
//!
//! Convention (glTF's): the tangent T follows increasing u; the bitangent B = w · (N × T) points
//! toward the top of the image, i.e. toward *decreasing* v, because glTF puts v = 0 at the top.
//! Both methods therefore work on (s, t) = (u, 1 − v), where t grows upward like a normal map's
//! green channel.
//!
//! ## The seed's method, written out
//!
//! For a triangle p0 p1 p2 with texture coordinates (s_i, t_i), let d1 = p1 − p0, d2 = p2 − p0,
//! (s1, t1) = uv1 − uv0 and (s2, t2) = uv2 − uv0. The surface derivatives Pu = ∂P/∂s and
//! Pv = ∂P/∂t satisfy
//!
//! ```text
//! [d1]   [s1 t1] [Pu]          [Pu]        1        [ t2  −t1] [d1]
//! [d2] = [s2 t2] [Pv]    so    [Pv] = ------------- [−s2   s1] [d2]
//!                                      s1 t2 − s2 t1
//! ```
//!
//! (the slide prints +s2 in the second row; the inverse of [[s1, t1], [s2, t2]] has −s2, and
//! `tests/tangents.rs` checks that the printed version fails). Per vertex the face values are
//! averaged (weighted by the corner angle, over every face sharing the vertex's position and
//! normal, so UV seams do not bias the result), T is made orthogonal to N (Gram–Schmidt), and the
//! handedness is w = sign((N × T) · B). Where faces of both handednesses meet at a vertex
//! (mirrored UVs), the vertex is split. Where the UV determinant is (near) zero the face is
//! skipped, and a vertex with no usable face gets an orthonormal basis built from N alone
//! (Duff et al. 2017, "Building an Orthonormal Basis, Revisited"): never a NaN or a zero vector.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use super::{Mesh, Vertex};

/// Which algorithm generates tangents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TangentMethod {
    /// The seed's per-triangle solve, averaged per vertex (this module's docs).
    Seed,
    /// MikkTSpace (through `bevy_mikktspace`), what the glTF specification asks for.
    #[default]
    MikkTSpace,
}

/// What tangent generation did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TangentReport {
    /// Faces skipped for a (near) zero UV determinant or zero area.
    pub degenerate_faces: usize,
    /// Vertices that got the fallback basis.
    pub fallback_vertices: usize,
    /// Vertices added by splitting at handedness changes.
    pub split_vertices: usize,
}

/// Solves for (Pu, Pv) from the edge vectors and UV deltas; None when the UV triangle is
/// degenerate (|det| below `1e-12` relative to the UV edge lengths).
pub fn solve_uv_basis(d1: Vec3, d2: Vec3, st1: Vec2, st2: Vec2) -> Option<(Vec3, Vec3)> {
    let (s1, t1, s2, t2) = (st1.x, st1.y, st2.x, st2.y);
    let det = s1 * t2 - s2 * t1;
    let scale = st1.length_squared() * st2.length_squared();
    if !det.is_finite() || det * det <= 1e-12 * scale || scale == 0.0 {
        return None;
    }
    let r = 1.0 / det;
    Some(((d1 * t2 - d2 * t1) * r, (d2 * s1 - d1 * s2) * r))
}

/// The solve with the second row as the slide prints it (+s2). Wrong; kept as the negative
/// control of the tangent tests.
#[doc(hidden)]
pub fn solve_uv_basis_as_printed(d1: Vec3, d2: Vec3, st1: Vec2, st2: Vec2) -> Option<(Vec3, Vec3)> {
    let (s1, t1, s2, t2) = (st1.x, st1.y, st2.x, st2.y);
    let det = s1 * t2 - s2 * t1;
    if det.abs() < 1e-12 {
        return None;
    }
    let r = 1.0 / det;
    Some(((d1 * t2 - d2 * t1) * r, (d2 * s1 + d1 * s2) * r))
}

/// A unit tangent orthogonal to `n` (any unit `n`), by Duff et al. 2017.
pub fn orthonormal_tangent(n: Vec3) -> Vec3 {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x).normalize_or(Vec3::X)
}

fn st(v: &Vertex) -> Vec2 {
    Vec2::new(v.uv0[0], 1.0 - v.uv0[1])
}

fn safe_normal(v: &Vertex) -> Vec3 {
    let n = Vec3::from(v.normal);
    if n.is_finite() && n.length_squared() > 1e-20 {
        n.normalize()
    } else {
        Vec3::Y
    }
}

/// Gram–Schmidt of `t` against `n`, then handedness from `b`; falls back when `t` is (near)
/// parallel to `n` or zero.
fn finish_frame(n: Vec3, t: Vec3, b: Vec3) -> ([f32; 4], bool) {
    let t_orth = t - n * n.dot(t);
    let (t, fallback) = if t_orth.is_finite() && t_orth.length_squared() > 1e-16 {
        (t_orth.normalize(), false)
    } else {
        (orthonormal_tangent(n), true)
    };
    let w = if n.cross(t).dot(b) < 0.0 { -1.0 } else { 1.0 };
    ([t.x, t.y, t.z, w], fallback)
}

/// Generates tangents for every vertex of `mesh` (replacing any), splitting vertices where the
/// UV mapping changes handedness.
pub fn generate(mesh: &mut Mesh, method: TangentMethod) -> TangentReport {
    for v in &mut mesh.vertices {
        v.normal = safe_normal(v).to_array();
    }
    match method {
        TangentMethod::Seed => seed(mesh),
        TangentMethod::MikkTSpace => mikktspace(mesh),
    }
}

fn corner_angle(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let (u, v) = ((b - a).normalize_or_zero(), (c - a).normalize_or_zero());
    u.dot(v).clamp(-1.0, 1.0).acos()
}

fn seed(mesh: &mut Mesh) -> TangentReport {
    let mut report = TangentReport::default();
    // Vertices within 1e-5 (position, relative to the mesh size) and 1e-3 (normal) share a group:
    // seams where u wraps from 1 to 0 carry copies whose positions differ by rounding only.
    let extent = mesh
        .vertices
        .iter()
        .map(|v| Vec3::from(v.position).abs().max_element())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let key = move |v: &Vertex| {
        let q = |x: f32, s: f32| (x / s).round() as i64;
        let p = v.position.map(|x| q(x, extent * 1e-5));
        let n = v.normal.map(|x| q(x, 1e-3));
        (p, n)
    };
    // Accumulate per (position, normal, handedness) group.
    // Key: (quantised position, quantised normal, right-handed); value: summed unit Pu and Pv.
    type Group = (([i64; 3], [i64; 3]), bool);
    let mut sums: HashMap<Group, (Vec3, Vec3)> = HashMap::new();
    let mut face_hand: Vec<Option<bool>> = Vec::with_capacity(mesh.indices.len() / 3);
    for tri in mesh.indices.chunks_exact(3) {
        let v = [tri[0], tri[1], tri[2]].map(|i| mesh.vertices[i as usize]);
        let p = v.map(|v| Vec3::from(v.position));
        let d1 = p[1] - p[0];
        let d2 = p[2] - p[0];
        let area2 = d1.cross(d2).length_squared();
        let basis = if area2 > 0.0 && area2.is_finite() {
            solve_uv_basis(d1, d2, st(&v[1]) - st(&v[0]), st(&v[2]) - st(&v[0]))
        } else {
            None
        };
        let Some((pu, pv)) = basis.filter(|(a, b)| a.is_finite() && b.is_finite()) else {
            report.degenerate_faces += 1;
            face_hand.push(None);
            continue;
        };
        let (tu, tv) = (pu.normalize_or_zero(), pv.normalize_or_zero());
        // Handedness of the UV mapping on this face, against the geometric normal.
        let right = d1.cross(d2).cross(tu).dot(tv) >= 0.0;
        face_hand.push(Some(right));
        for k in 0..3 {
            let w = corner_angle(p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let e = sums
                .entry((key(&v[k]), right))
                .or_insert((Vec3::ZERO, Vec3::ZERO));
            e.0 += tu * w;
            e.1 += tv * w;
        }
    }
    // Each vertex takes the handedness of its first non-degenerate face; a face of the other
    // handedness gets a copy of the vertex (mirrored UVs split here).
    let original = mesh.vertices.len();
    let mut hand_of: Vec<Option<bool>> = vec![None; original];
    let mut copies: HashMap<u32, u32> = HashMap::new();
    for (f, hand) in face_hand.iter().enumerate() {
        let Some(hand) = *hand else { continue };
        for k in 0..3 {
            let vi = mesh.indices[f * 3 + k];
            match hand_of[vi as usize] {
                None => hand_of[vi as usize] = Some(hand),
                Some(h) if h == hand => {}
                Some(_) => {
                    let copy = *copies.entry(vi).or_insert_with(|| {
                        mesh.vertices.push(mesh.vertices[vi as usize]);
                        hand_of.push(Some(hand));
                        (mesh.vertices.len() - 1) as u32
                    });
                    mesh.indices[f * 3 + k] = copy;
                }
            }
        }
    }
    report.split_vertices = mesh.vertices.len() - original;
    for (i, v) in mesh.vertices.iter_mut().enumerate() {
        let n = Vec3::from(v.normal);
        let sum = hand_of[i].and_then(|h| sums.get(&(key(v), h)).copied());
        let (t, fallback) = match sum {
            Some((t, b)) => finish_frame(n, t, b),
            None => (finish_frame(n, Vec3::ZERO, Vec3::ZERO).0, true),
        };
        report.fallback_vertices += usize::from(fallback);
        v.tangent = t;
    }
    report
}

struct Mikk<'m> {
    mesh: &'m Mesh,
    out: Vec<Option<[f32; 4]>>,
}

impl bevy_mikktspace::Geometry for Mikk<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.vertices[self.mesh.indices[face * 3 + vert] as usize].position
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.vertices[self.mesh.indices[face * 3 + vert] as usize].normal
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        st(&self.mesh.vertices[self.mesh.indices[face * 3 + vert] as usize]).to_array()
    }
    fn set_tangent(&mut self, ts: Option<bevy_mikktspace::TangentSpace>, face: usize, vert: usize) {
        self.out[face * 3 + vert] = ts.map(|t| t.tangent_encoded());
    }
}

fn mikktspace(mesh: &mut Mesh) -> TangentReport {
    let mut report = TangentReport::default();
    let corners = mesh.indices.len();
    let mut m = Mikk {
        mesh,
        out: vec![None; corners],
    };
    // The generator reports no errors (its error type has no variants).
    let _ = bevy_mikktspace::generate_tangents(&mut m);
    let out = m.out;
    // Each corner's tangent goes to its vertex; a vertex whose corners disagree is split.
    let original = mesh.vertices.len();
    let mut set: Vec<Option<[u32; 4]>> = vec![None; original];
    let mut copies: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
    for (c, t) in out.iter().enumerate() {
        let vi = mesh.indices[c];
        let v = mesh.vertices[vi as usize];
        let n = Vec3::from(v.normal);
        let t = match t {
            Some(t)
                if t.iter().all(|x| x.is_finite()) && Vec3::from_slice(&t[..3]).length_squared() > 1e-12 =>
            {
                let (mut f, fb) = finish_frame(
                    n,
                    Vec3::from_slice(&t[..3]),
                    n.cross(Vec3::from_slice(&t[..3])) * t[3],
                );
                f[3] = if t[3] < 0.0 { -1.0 } else { 1.0 };
                report.fallback_vertices += usize::from(fb);
                f
            }
            _ => {
                report.degenerate_faces += usize::from(c % 3 == 0);
                finish_frame(n, Vec3::ZERO, Vec3::ZERO).0
            }
        };
        let bits = t.map(f32::to_bits);
        match set[vi as usize] {
            None => {
                set[vi as usize] = Some(bits);
                mesh.vertices[vi as usize].tangent = t;
            }
            Some(b) if b == bits => {}
            Some(_) => {
                let idx = *copies.entry((vi, bits)).or_insert_with(|| {
                    let mut nv = mesh.vertices[vi as usize];
                    nv.tangent = t;
                    mesh.vertices.push(nv);
                    (mesh.vertices.len() - 1) as u32
                });
                mesh.indices[c] = idx;
            }
        }
    }
    // Vertices no face uses still get a valid frame.
    for (i, s) in set.iter().enumerate() {
        if s.is_none() {
            let n = Vec3::from(mesh.vertices[i].normal);
            mesh.vertices[i].tangent = finish_frame(n, Vec3::ZERO, Vec3::ZERO).0;
        }
    }
    report.split_vertices = mesh.vertices.len() - original;
    report
}
