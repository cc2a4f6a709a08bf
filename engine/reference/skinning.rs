//! The CPU truth of GPU skinning (`crate::passes::skinning`): the same linear blend of the
//! joints' matrices, in double precision, and a scene whose skinned meshes are replaced by their
//! skinned vertices at its current pose (a static scene that draws the same triangles).

use glam::{DMat3, DMat4, DVec3, DVec4};

use crate::scene::animation::SkinnedMesh;
use crate::scene::{Scene, Vertex};

/// The vertices of skinned mesh `s` of `scene` at its current pose: positions through the
/// weighted sum of world(joint) × inverse bind, normals through its inverse transpose (as the
/// signed cofactor matrix, defined for a singular blend), tangents
/// through it (unit length, handedness kept), the rest copied.
pub fn skinned_vertices(scene: &Scene, s: &SkinnedMesh) -> Vec<Vertex> {
    let a = &scene.animations;
    let world = a.posed();
    let skin = &a.skins[s.skin];
    let joints: Vec<DMat4> = skin.joint_matrices(&world).iter().map(|m| m.as_dmat4()).collect();
    scene.meshes[s.mesh]
        .vertices
        .iter()
        .zip(&s.influences)
        .map(|(v, (j, w))| {
            let mut m = DMat4::ZERO;
            for k in 0..8 {
                if w[k] > 0.0 {
                    m += joints[j[k] as usize] * f64::from(w[k]);
                }
            }
            let m3 = DMat3::from_mat4(m);
            let p = m * DVec4::from((DVec3::from(v.position.map(f64::from)), 1.0));
            // The cofactor matrix (det × inverse transpose, defined when M is singular), signed
            // by det(M), as the GPU pass.
            let cof = DMat3::from_cols(
                m3.y_axis.cross(m3.z_axis),
                m3.z_axis.cross(m3.x_axis),
                m3.x_axis.cross(m3.y_axis),
            );
            let sign = if m3.determinant() < 0.0 { -1.0 } else { 1.0 };
            let n = cof * DVec3::from(v.normal.map(f64::from)) * sign;
            let t = m3 * DVec3::new(v.tangent[0] as f64, v.tangent[1] as f64, v.tangent[2] as f64);
            let unit = |x: DVec3, fallback: DVec3| {
                if x.length_squared() > 1e-20 {
                    x.normalize()
                } else {
                    fallback
                }
            };
            let n = unit(n, DVec3::from(v.normal.map(f64::from)));
            let t = unit(
                t,
                DVec3::new(v.tangent[0] as f64, v.tangent[1] as f64, v.tangent[2] as f64),
            );
            Vertex {
                position: p.truncate().as_vec3().to_array(),
                normal: n.as_vec3().to_array(),
                tangent: [t.x as f32, t.y as f32, t.z as f32, v.tangent[3]],
                ..*v
            }
        })
        .collect()
}

/// `scene` with every skinned mesh's vertices replaced by [`skinned_vertices`] at its current
/// pose and no skinning left: what the GPU pass should draw.
pub fn baked(scene: &Scene) -> Scene {
    let mut out = scene.clone();
    for s in &scene.animations.skinned {
        out.meshes[s.mesh].vertices = skinned_vertices(scene, s);
    }
    out.animations.skinned.clear();
    out
}
