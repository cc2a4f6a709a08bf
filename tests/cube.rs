//! Cube-map face selection and the face matrices, on the CPU (texmap::scene::cube).
#![forbid(unsafe_code)]

use glam::Vec3;
use texmap::scene::cube::{face_depth, face_st, face_view_proj, FACES};

/// The 26 directions of a 3x3x3 grid: 6 faces, 12 edges, 8 corners.
fn directions() -> Vec<Vec3> {
    let mut v = Vec::new();
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) != (0, 0, 0) {
                    v.push(Vec3::new(x as f32, y as f32, z as f32));
                }
            }
        }
    }
    v
}

#[test]
fn major_axis_picks_the_face_with_ties_to_x_then_y() {
    for d in directions() {
        let (face, s, t) = face_st(d);
        let a = d.abs();
        let expected = if a.x >= a.y && a.x >= a.z {
            if d.x > 0.0 {
                0
            } else {
                1
            }
        } else if a.y >= a.z {
            if d.y > 0.0 {
                2
            } else {
                3
            }
        } else if d.z > 0.0 {
            4
        } else {
            5
        };
        assert_eq!(face, expected, "{d}");
        assert!(
            (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t),
            "{d}: ({s}, {t})"
        );
    }
    // The specification's table at the face centres and a known corner of +X: up (+Y) is the
    // top row (t = 0) and −Z is to the right (s = 1).
    assert_eq!(face_st(Vec3::X), (0, 0.5, 0.5));
    let (f, s, t) = face_st(Vec3::new(1.0, 0.999, -0.999));
    assert_eq!(f, 0);
    assert!(s > 0.99 && t < 0.01, "({s}, {t})");
}

#[test]
fn face_matrices_render_where_the_lookup_samples() {
    let eye = Vec3::new(0.3, -0.2, 0.5);
    let (near, far) = (0.1, 50.0);
    let mut dirs = directions();
    // Plus directions inside each face, off its diagonals.
    for (axis, s, t) in FACES {
        dirs.push(axis + s * 0.3 - t * 0.6);
    }
    for d in dirs {
        // Nudge edge and corner directions into one face, as the hardware does.
        let d = d + Vec3::new(1e-3, 5e-4, 2e-4) * d.signum();
        let (face, s, t) = face_st(d);
        let p = eye + d * 3.0;
        let clip = face_view_proj(face, eye, near, far) * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        assert!(
            (ndc.x - (2.0 * s - 1.0)).abs() < 1e-4,
            "{d}: x {} vs s {s}",
            ndc.x
        );
        assert!(
            (ndc.y - (2.0 * t - 1.0)).abs() < 1e-4,
            "{d}: y {} vs t {t}",
            ndc.y
        );
        let ma = (p - eye).dot(FACES[face].0);
        assert!((ndc.z - face_depth(ma, near, far)).abs() < 1e-5);
        assert!((0.0..=1.0).contains(&ndc.z));
    }
}

#[test]
fn poisson_constants_match_the_generator() {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/shaders/include/poisson.glsl"
    ))
    .unwrap();
    let consts: Vec<[f32; 2]> = src
        .lines()
        .filter_map(|l| {
            l.trim()
                .strip_prefix("vec2(")?
                .split_once(')')
                .map(|(a, _)| a.to_string())
        })
        .map(|a| {
            let (x, y) = a.split_once(',').unwrap();
            [x.trim().parse().unwrap(), y.trim().parse().unwrap()]
        })
        .collect();
    let generated = texmap::passes::forward::poisson_disk();
    assert_eq!(consts.len(), 32);
    for (c, g) in consts.iter().zip(generated) {
        assert!(
            (c[0] - g[0]).abs() < 1e-5 && (c[1] - g[1]).abs() < 1e-5,
            "{c:?} vs {g:?}"
        );
    }
    // A Poisson disk: inside the unit disk, pairwise apart (0.38 among the first 16, 0.24 among all).
    for (i, a) in generated.iter().enumerate() {
        assert!(a[0] * a[0] + a[1] * a[1] <= 1.0);
        for (j, b) in generated.iter().enumerate().skip(i + 1) {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let min = if j < 16 { 0.38 } else { 0.24 };
            assert!(d >= min - 1e-6, "points {i} and {j} are {d} apart");
        }
    }
}
