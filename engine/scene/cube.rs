//! Cube-map conventions (the Vulkan specification's "Cube Map Face Selection" table), on the CPU:
//! the face and (s, t) a direction selects, and the matrices that render each face so that
//! rendering and sampling agree by construction.

use glam::{Mat4, Vec3, Vec4};

/// Per face (+X, −X, +Y, −Y, +Z, −Z): the major axis, and the axes along which s and t grow
/// (`sc`, `tc` of the specification's table; t grows downward in the face image).
pub const FACES: [(Vec3, Vec3, Vec3); 6] = [
    (Vec3::X, Vec3::NEG_Z, Vec3::NEG_Y),
    (Vec3::NEG_X, Vec3::Z, Vec3::NEG_Y),
    (Vec3::Y, Vec3::X, Vec3::Z),
    (Vec3::NEG_Y, Vec3::X, Vec3::NEG_Z),
    (Vec3::Z, Vec3::X, Vec3::NEG_Y),
    (Vec3::NEG_Z, Vec3::NEG_X, Vec3::NEG_Y),
];

/// The face a direction selects (the largest |component|; ties go to x, then y, as the hardware
/// breaks them) and the (s, t) in [0, 1]² within it.
pub fn face_st(r: Vec3) -> (usize, f32, f32) {
    let a = r.abs();
    let face = if a.x >= a.y && a.x >= a.z {
        if r.x >= 0.0 {
            0
        } else {
            1
        }
    } else if a.y >= a.z {
        if r.y >= 0.0 {
            2
        } else {
            3
        }
    } else if r.z >= 0.0 {
        4
    } else {
        5
    };
    let (axis, s_axis, t_axis) = FACES[face];
    let ma = r.dot(axis).max(1e-30);
    (
        face,
        0.5 * (r.dot(s_axis) / ma + 1.0),
        0.5 * (r.dot(t_axis) / ma + 1.0),
    )
}

/// World to clip space of face `face` seen from `eye`, with Vulkan depth in [0, 1] over
/// [`near`, `far`] of the distance along the face's axis: x_ndc = sc/ma, y_ndc = tc/ma. The
/// result is mirrored relative to a look-at camera (the face table is left-handed), so draw
/// with both faces or flip the front face.
pub fn face_view_proj(face: usize, eye: Vec3, near: f32, far: f32) -> Mat4 {
    let (axis, s_axis, t_axis) = FACES[face % 6];
    let k = far / (far - near);
    // Rows act on (p − eye, 1).
    let rows = [
        s_axis.extend(-s_axis.dot(eye)),
        t_axis.extend(-t_axis.dot(eye)),
        (axis * k).extend(-k * axis.dot(eye) - k * near),
        axis.extend(-axis.dot(eye)),
    ];
    Mat4::from_cols(
        Vec4::new(rows[0].x, rows[1].x, rows[2].x, rows[3].x),
        Vec4::new(rows[0].y, rows[1].y, rows[2].y, rows[3].y),
        Vec4::new(rows[0].z, rows[1].z, rows[2].z, rows[3].z),
        Vec4::new(rows[0].w, rows[1].w, rows[2].w, rows[3].w),
    )
}

/// The depth a face stores for a point at distance `ma` along its axis.
pub fn face_depth(ma: f32, near: f32, far: f32) -> f32 {
    far / (far - near) * (1.0 - near / ma)
}
