//! Lights (`KHR_lights_punctual`, checked against the ranges it states) and the camera (a
//! perspective camera checked the same way; an orthographic one, or none, frames the scene).

use glam::{Mat4, Vec3};

use super::Importer;
use crate::error::Result;
use crate::scene::{Camera, Light};

/// What `KHR_lights_punctual` constrains of light `l`: colour components in [0, 1], intensity
/// ≥ 0, range > 0, 0 ≤ inner cone < outer cone ≤ π/2 (all finite).
pub(super) fn check_light(l: &gltf::khr_lights_punctual::Light) -> std::result::Result<(), String> {
    use gltf::khr_lights_punctual::Kind;
    let what = format!("light {}", l.index());
    let c = l.color();
    if !c.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) {
        return Err(format!("{what}: color {c:?} must lie in [0, 1]"));
    }
    if !(l.intensity().is_finite() && l.intensity() >= 0.0) {
        return Err(format!(
            "{what}: intensity {} must be finite and >= 0",
            l.intensity()
        ));
    }
    if let Some(r) = l.range() {
        if !(r.is_finite() && r > 0.0) {
            return Err(format!("{what}: range {r} must be > 0"));
        }
    }
    if let Kind::Spot {
        inner_cone_angle: inner,
        outer_cone_angle: outer,
    } = l.kind()
    {
        let half_pi = std::f32::consts::FRAC_PI_2;
        if !(inner.is_finite()
            && outer.is_finite()
            && 0.0 <= inner
            && inner < outer
            && outer <= half_pi + 1e-6)
        {
            return Err(format!(
                "{what}: spot cones inner {inner} and outer {outer} must satisfy 0 <= inner < outer <= pi/2"
            ));
        }
    }
    Ok(())
}

pub(super) fn light(l: &gltf::khr_lights_punctual::Light, world: Mat4) -> Light {
    use gltf::khr_lights_punctual::Kind;
    let color = Vec3::from(l.color()) * l.intensity();
    let position = world.transform_point3(Vec3::ZERO);
    // Lights shine along the node's −Z.
    let forward = world.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
    match l.kind() {
        // KHR_lights_punctual has no shadow flag: every light casts shadows when a shadow
        // technique is on.
        Kind::Directional => Light::Directional {
            direction: -forward,
            color,
            casts_shadows: true,
        },
        Kind::Point => Light::Point {
            position,
            color,
            range: l.range(),
            casts_shadows: true,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => Light::Spot {
            position,
            direction: forward,
            color,
            range: l.range(),
            inner_cone: inner_cone_angle,
            outer_cone: outer_cone_angle,
            casts_shadows: true,
        },
    }
}

impl Importer<'_> {
    /// The scene's camera: the first camera node's (`camera`, with its world transform), else
    /// one framing `bounds`.
    pub(super) fn camera(
        &mut self,
        camera: Option<(gltf::Camera, Mat4)>,
        bounds: (Vec3, Vec3),
    ) -> Result<Camera> {
        let fov_default = 45f32.to_radians();
        Ok(match camera {
            Some((c, world)) => match c.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    // What the specification constrains: 0 < yfov < π, znear > 0, zfar > znear.
                    let cam = format!("camera {}", c.index());
                    if !(p.yfov().is_finite() && p.yfov() > 0.0 && p.yfov() < std::f32::consts::PI) {
                        return Err(self.err(format!("{cam}: yfov {} must lie in (0, pi)", p.yfov())));
                    }
                    if !(p.znear().is_finite() && p.znear() > 0.0) {
                        return Err(self.err(format!("{cam}: znear {} must be > 0", p.znear())));
                    }
                    if let Some(f) = p.zfar() {
                        if !(f.is_finite() && f > p.znear()) {
                            return Err(self.err(format!("{cam}: zfar {f} must be > znear {}", p.znear())));
                        }
                    }
                    if let Some(a) = p.aspect_ratio() {
                        if !(a.is_finite() && a > 0.0) {
                            return Err(self.err(format!("{cam}: aspectRatio {a} must be > 0")));
                        }
                    }
                    let eye = world.transform_point3(Vec3::ZERO);
                    let fwd = world.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
                    let up = world.transform_vector3(Vec3::Y).normalize_or(Vec3::Y);
                    let radius = (bounds.1 - bounds.0).length();
                    let far = p
                        .zfar()
                        .unwrap_or((eye - (bounds.0 + bounds.1) * 0.5).length() + radius * 2.0);
                    Camera {
                        eye,
                        target: eye + fwd,
                        up,
                        fov_y: p.yfov(),
                        near: p.znear(),
                        far: far.max(p.znear() * 2.0),
                    }
                }
                gltf::camera::Projection::Orthographic(_) => {
                    self.warn(format!(
                        "camera {}: orthographic cameras are not supported; framing the scene instead",
                        c.index()
                    ));
                    Camera::framing(bounds, fov_default)
                }
            },
            None => Camera::framing(bounds, fov_default),
        })
    }
}
