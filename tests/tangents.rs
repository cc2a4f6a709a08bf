//! Tangent frames against analytic derivatives (CPU only).
//!
//! Convention under test (engine/scene/tangent.rs): T ∥ ∂P/∂u, and B = w (N × T) points toward
//! decreasing v (the top of the image in glTF), so the expected handedness is
//! sign((N × T_true) · (−∂P/∂v)).
#![forbid(unsafe_code)]

use std::f32::consts::{PI, TAU};

use glam::{Mat2, Vec2, Vec3};
use texmap::scene::procedural;
use texmap::scene::tangent::{self, solve_uv_basis, solve_uv_basis_as_printed, TangentMethod};
use texmap::scene::{Mesh, Vertex};

/// Analytic (∂P/∂u, ∂P/∂v) at a vertex, or None where they are undefined (poles).
type Analytic = dyn Fn(&Vertex) -> Option<(Vec3, Vec3)>;

struct Stats {
    max_angle_deg: f32,
    max_t_dot_n: f32,
    max_len_err: f32,
    wrong_handedness: usize,
    checked: usize,
}

/// `skip_seams`: leave out vertices on a u = 0 / u = 1 seam (MikkTSpace treats the two sides as
/// different vertices, so its seam tangents see one side only; the issue allows that).
fn check(mesh: &Mesh, analytic: &Analytic, skip_seams: bool) -> Stats {
    let mut s = Stats {
        max_angle_deg: 0.0,
        max_t_dot_n: 0.0,
        max_len_err: 0.0,
        wrong_handedness: 0,
        checked: 0,
    };
    // Only vertices that some triangle uses are meaningful.
    let mut used = vec![false; mesh.vertices.len()];
    for &i in &mesh.indices {
        used[i as usize] = true;
    }
    for (v, _) in mesh.vertices.iter().zip(&used).filter(|(_, u)| **u) {
        let t = Vec3::from_slice(&v.tangent[..3]);
        let n = Vec3::from(v.normal);
        assert!(
            v.tangent.iter().all(|x| x.is_finite()),
            "non-finite tangent {:?}",
            v.tangent
        );
        s.max_t_dot_n = s.max_t_dot_n.max(t.dot(n).abs());
        s.max_len_err = s.max_len_err.max((t.length() - 1.0).abs());
        if skip_seams && (v.uv0[0] <= 1e-6 || v.uv0[0] >= 1.0 - 1e-6) {
            continue;
        }
        let Some((du, dv)) = analytic(v) else { continue };
        let true_t = (du - n * n.dot(du)).normalize();
        let angle = t.dot(true_t).clamp(-1.0, 1.0).acos().to_degrees();
        s.max_angle_deg = s.max_angle_deg.max(angle);
        let expected_w = if n.cross(true_t).dot(-dv) < 0.0 { -1.0 } else { 1.0 };
        if v.tangent[3] != expected_w {
            s.wrong_handedness += 1;
        }
        s.checked += 1;
    }
    s
}

fn assert_accurate(name: &str, mesh: &Mesh, analytic: &Analytic) {
    let s = check(mesh, analytic, false);
    eprintln!(
        "{name}: {} vertices, max angle {:.4} deg, max |T.N| {:.2e}, max ||T|-1| {:.2e}, wrong w {}",
        s.checked, s.max_angle_deg, s.max_t_dot_n, s.max_len_err, s.wrong_handedness
    );
    assert!(s.checked > 0, "{name}: nothing checked");
    assert!(
        s.max_angle_deg < 0.5,
        "{name}: tangent off by {} deg",
        s.max_angle_deg
    );
    assert!(s.max_t_dot_n < 1e-5, "{name}: |T.N| = {}", s.max_t_dot_n);
    assert!(s.max_len_err < 1e-5, "{name}: |T| - 1 = {}", s.max_len_err);
    assert_eq!(s.wrong_handedness, 0, "{name}: wrong handedness");
}

fn regenerate(mut mesh: Mesh, method: TangentMethod) -> Mesh {
    for v in &mut mesh.vertices {
        v.tangent = [0.0; 4];
    }
    tangent::generate(&mut mesh, method);
    mesh
}

/// The plane with its UVs put through `a` (uv' = a · (uv − ½) + ½): ∂P/∂uv' = M a⁻¹ with M the
/// plane's own map (u along +X, v along +Z, `size` metres per unit).
fn plane_with_uv_map(a: Mat2) -> (Mesh, Vec3, Vec3) {
    let size = 4.0;
    let mut m = procedural::plane(size, 6);
    for v in &mut m.vertices {
        let uv = Vec2::from(v.uv0) - 0.5;
        v.uv0 = (a * uv + 0.5).to_array();
    }
    let inv = a.inverse();
    let to3 = |c: Vec2| Vec3::new(c.x * size, 0.0, c.y * size);
    (m, to3(inv.x_axis), to3(inv.y_axis))
}

#[test]
fn plane_with_rotated_scaled_and_mirrored_uvs() {
    let maps = [
        ("identity", Mat2::IDENTITY),
        ("rotated 30", Mat2::from_angle(30f32.to_radians())),
        (
            "rotated 135 scaled",
            Mat2::from_angle(135f32.to_radians()) * Mat2::from_diagonal(Vec2::new(3.0, 0.5)),
        ),
        ("mirrored u", Mat2::from_diagonal(Vec2::new(-1.0, 1.0))),
        (
            "mirrored v rotated",
            Mat2::from_diagonal(Vec2::new(1.0, -2.0)) * Mat2::from_angle(0.7),
        ),
        (
            "sheared",
            Mat2::from_cols(Vec2::new(1.0, 0.0), Vec2::new(0.8, 1.0)),
        ),
    ];
    for method in [TangentMethod::Seed, TangentMethod::MikkTSpace] {
        for (name, a) in maps {
            let (mesh, du, dv) = plane_with_uv_map(a);
            let mesh = regenerate(mesh, method);
            assert_accurate(&format!("plane {name} ({method:?})"), &mesh, &move |_| {
                Some((du, dv))
            });
        }
    }
}

fn sphere_derivs(v: &Vertex) -> Option<(Vec3, Vec3)> {
    let (u, w) = (v.uv0[0], v.uv0[1]);
    let (theta, phi) = (PI * w, TAU * u);
    if theta.sin() < 0.2 {
        return None; // the poles: ∂P/∂u vanishes
    }
    let du = Vec3::new(-phi.sin(), 0.0, -phi.cos()) * theta.sin() * TAU;
    let dv = Vec3::new(theta.cos() * phi.cos(), -theta.sin(), -theta.cos() * phi.sin()) * PI;
    Some((du, dv))
}

#[test]
fn sphere_cylinder_torus_match_their_derivatives() {
    let sphere = procedural::uv_sphere(1.0, 64, 32);
    let cylinder = procedural::cylinder(0.5, 2.0, 48);
    let torus = procedural::torus(1.0, 0.3, 64, 32);
    let cyl = |v: &Vertex| -> Option<(Vec3, Vec3)> {
        let p = Vec3::from(v.position);
        let n = Vec3::from(v.normal);
        if n.y.abs() > 0.5 {
            // Caps: u = 0.5 + x / 2r; v = 0.5 ∓ z / 2r (top / bottom).
            let s = n.y.signum();
            Some((Vec3::X, Vec3::Z * -s))
        } else {
            let phi = (-p.z).atan2(p.x);
            Some((Vec3::new(-phi.sin(), 0.0, -phi.cos()), Vec3::NEG_Y))
        }
    };
    let tor = |v: &Vertex| -> Option<(Vec3, Vec3)> {
        let (phi, theta) = (TAU * v.uv0[0], TAU * v.uv0[1]);
        let ring = Vec3::new(phi.cos(), 0.0, -phi.sin());
        let du = Vec3::new(-phi.sin(), 0.0, -phi.cos()) * (1.0 + 0.3 * theta.cos());
        let dv = (-ring * theta.sin() + Vec3::Y * theta.cos()) * 0.3;
        Some((du, dv))
    };
    for method in [TangentMethod::Seed, TangentMethod::MikkTSpace] {
        let seams = method == TangentMethod::MikkTSpace;
        let meshes: [(&str, &Mesh, &Analytic); 3] = [
            ("sphere", &sphere, &sphere_derivs),
            ("cylinder", &cylinder, &cyl),
            ("torus", &torus, &tor),
        ];
        for (name, mesh, f) in meshes {
            let m = regenerate(mesh.clone(), method);
            let s = check(&m, f, seams);
            eprintln!(
                "{name} ({method:?}{}): {} vertices, max angle {:.4} deg, max |T.N| {:.2e}, wrong w {}",
                if seams { ", seams excluded" } else { "" },
                s.checked,
                s.max_angle_deg,
                s.max_t_dot_n,
                s.wrong_handedness
            );
            assert!(
                s.max_angle_deg < 0.5,
                "{name} ({method:?}): off by {} deg",
                s.max_angle_deg
            );
            assert!(s.max_t_dot_n < 1e-5 && s.max_len_err < 1e-5);
            assert_eq!(s.wrong_handedness, 0, "{name} ({method:?})");
        }
    }
}

#[test]
fn the_printed_inverse_has_the_wrong_sign() {
    // A triangle with a UV map whose second row matters (s2 ≠ 0): the true inverse recovers the
    // derivatives exactly, the slide's +s2 version does not.
    let pu = Vec3::new(1.0, 0.2, 0.0);
    let pv = Vec3::new(0.3, 0.0, 1.5);
    let (st1, st2) = (Vec2::new(0.7, 0.2), Vec2::new(0.4, 0.9));
    let d1 = pu * st1.x + pv * st1.y;
    let d2 = pu * st2.x + pv * st2.y;
    let (gu, gv) = solve_uv_basis(d1, d2, st1, st2).unwrap();
    assert!((gu - pu).length() < 1e-5 && (gv - pv).length() < 1e-5);
    let (bu, bv) = solve_uv_basis_as_printed(d1, d2, st1, st2).unwrap();
    assert!((bu - pu).length() < 1e-5, "the first row is right as printed");
    let err = bv
        .normalize()
        .dot(pv.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    assert!(
        err > 0.5,
        "the printed formula should be visibly wrong, off by {err} deg"
    );
}

#[test]
fn mirrored_uvs_split_vertices_and_keep_handedness() {
    // Two quads sharing an edge; the second mirrors u, so the shared vertices need both signs.
    let v = |x: f32, z: f32, u: f32, vv: f32| Vertex {
        position: [x, 0.0, z],
        normal: [0.0, 1.0, 0.0],
        uv0: [u, vv],
        ..Default::default()
    };
    let mesh = Mesh {
        name: "mirror".into(),
        vertices: vec![
            v(-1.0, 0.0, 0.0, 0.0),
            v(0.0, 0.0, 1.0, 0.0),
            v(0.0, 1.0, 1.0, 1.0),
            v(-1.0, 1.0, 0.0, 1.0),
            v(1.0, 0.0, 0.0, 0.0),
            v(1.0, 1.0, 0.0, 1.0),
        ],
        // CCW seen from +Y.
        indices: vec![0, 2, 1, 0, 3, 2, 1, 5, 4, 1, 2, 5],
    };
    for method in [TangentMethod::Seed, TangentMethod::MikkTSpace] {
        let mut m = mesh.clone();
        let report = tangent::generate(&mut m, method);
        assert!(
            report.split_vertices >= 2,
            "{method:?}: shared edge not split: {report:?}"
        );
        for tri in m.indices.chunks_exact(3) {
            let left = tri.iter().all(|&i| m.vertices[i as usize].position[0] <= 0.0);
            for &i in tri {
                let t = &m.vertices[i as usize].tangent;
                // Left: u along +X, w = +1. Right: u mirrored, so T = −X and w = −1.
                let (want, w) = if left {
                    ([1.0, 0.0, 0.0], 1.0)
                } else {
                    ([-1.0, 0.0, 0.0], -1.0)
                };
                assert!(
                    (Vec3::from_slice(&t[..3]) - Vec3::from(want)).length() < 1e-5,
                    "{method:?}: {t:?}"
                );
                assert_eq!(t[3], w, "{method:?}: handedness");
            }
        }
    }
}

#[test]
fn degenerate_input_never_gives_nan_or_zero() {
    let v = |p: [f32; 3], n: [f32; 3], uv: [f32; 2]| Vertex {
        position: p,
        normal: n,
        uv0: uv,
        ..Default::default()
    };
    let cases = [
        // Zero UV area.
        [
            v([0.0; 3], [0.0, 1.0, 0.0], [0.5; 2]),
            v([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5; 2]),
            v([0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.5; 2]),
        ],
        // Zero area (coincident positions).
        [
            v([1.0; 3], [0.0, 0.0, 1.0], [0.0, 0.0]),
            v([1.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0]),
            v([1.0; 3], [0.0, 0.0, 1.0], [0.0, 1.0]),
        ],
        // Collinear positions.
        [
            v([0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0]),
            v([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0]),
            v([0.0, 2.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0]),
        ],
        // Collinear UVs.
        [
            v([0.0; 3], [0.0, 1.0, 0.0], [0.0, 0.0]),
            v([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5]),
            v([0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 1.0]),
        ],
        // Zero and NaN normals.
        [
            v([0.0; 3], [0.0; 3], [0.0, 0.0]),
            v([1.0, 0.0, 0.0], [f32::NAN; 3], [1.0, 0.0]),
            v([0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [0.0, 1.0]),
        ],
        // Normal parallel to the UV tangent.
        [
            v([0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0]),
            v([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0]),
            v([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0]),
        ],
    ];
    for method in [TangentMethod::Seed, TangentMethod::MikkTSpace] {
        for (i, vertices) in cases.iter().enumerate() {
            // Duplicate vertices too: the same triangle twice, sharing nothing.
            let mut mesh = Mesh {
                name: format!("degenerate {i}"),
                vertices: vertices.iter().chain(vertices.iter()).copied().collect(),
                indices: vec![0, 1, 2, 3, 4, 5],
            };
            tangent::generate(&mut mesh, method);
            for v in &mesh.vertices {
                let t = Vec3::from_slice(&v.tangent[..3]);
                let n = Vec3::from(v.normal);
                assert!(
                    v.tangent.iter().all(|x| x.is_finite()),
                    "{method:?} case {i}: {:?}",
                    v.tangent
                );
                assert!(
                    (t.length() - 1.0).abs() < 1e-4,
                    "{method:?} case {i}: |T| = {}",
                    t.length()
                );
                assert!(t.dot(n).abs() < 1e-4, "{method:?} case {i}: T.N = {}", t.dot(n));
                assert!(v.tangent[3] == 1.0 || v.tangent[3] == -1.0);
            }
        }
    }
}

#[test]
fn seed_and_mikktspace_agreement_is_reported() {
    let meshes = [
        procedural::uv_sphere(1.0, 48, 24),
        procedural::torus(1.0, 0.3, 48, 24),
        procedural::cylinder(0.5, 1.0, 32),
        procedural::cuboid(Vec3::ONE),
    ];
    for m in meshes {
        let a = regenerate(m.clone(), TangentMethod::Seed);
        let b = regenerate(m.clone(), TangentMethod::MikkTSpace);
        // Compare per triangle corner (vertex splits may renumber).
        let (mut agree, mut total) = (0, 0);
        for (ta, tb) in a.indices.chunks_exact(3).zip(b.indices.chunks_exact(3)) {
            for k in 0..3 {
                let (va, vb) = (&a.vertices[ta[k] as usize], &b.vertices[tb[k] as usize]);
                let angle = Vec3::from_slice(&va.tangent[..3])
                    .dot(Vec3::from_slice(&vb.tangent[..3]))
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees();
                total += 1;
                agree += usize::from(angle < 1.0 && va.tangent[3] == vb.tangent[3]);
            }
        }
        let frac = agree as f64 / total as f64;
        eprintln!(
            "{}: seed vs MikkTSpace agree (< 1 deg, same w) at {:.2}% of corners",
            m.name,
            frac * 100.0
        );
        assert!(frac > 0.9, "{}: only {:.1}% agree", m.name, frac * 100.0);
    }
}
