//! A parallelogram area light: the soft-shadow effect samples points on it, and the CPU
//! reference integrates its visibility. Scene vocabulary, so that neither depends on the other.

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::scene::Light;

/// A parallelogram area light given by its corners in order (c0, c1, c2, c3), c3 = c0 + c2 − c1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaLight {
    /// The corners in order around the parallelogram.
    pub corners: [Vec3; 4],
}

impl AreaLight {
    /// An area light from four corners; errors when they are not finite, not a parallelogram
    /// (c0 + c2 ≠ c1 + c3 beyond 0.1% of its size) or degenerate (zero area).
    pub fn new(corners: [Vec3; 4]) -> Result<Self> {
        if corners.iter().any(|c| !c.is_finite()) {
            return Err(Error::Invalid("--area-light: corners must be finite".into()));
        }
        // The checks in f64 and relative to the light's own size, so that a valid light of
        // 1e-7 or 1e30 units passes (f32 products of such sides underflow or overflow).
        let d = |v: Vec3| v.as_dvec3();
        let [c0, c1, c2, c3] = corners.map(d);
        let (e1, e3) = (c1 - c0, c3 - c0);
        let size = e1.length().max(e3.length());
        if size == 0.0 || (c0 + c2 - c1 - c3).length() > 1e-3 * size {
            let [a, b, c, e] = corners;
            return Err(Error::Invalid(format!(
                "--area-light: the corners {a} {b} {c} {e} are not a parallelogram in order \
                 (c0 + c2 must equal c1 + c3)"
            )));
        }
        let light = AreaLight { corners };
        // Degenerate: the sides (nearly) parallel, sin of their angle below 1e-6.
        if e1.cross(e3).length() <= 1e-6 * e1.length() * e3.length() {
            return Err(Error::Invalid(
                "--area-light: the parallelogram has no area (collinear corners)".into(),
            ));
        }
        Ok(light)
    }

    /// Parses `"x,y,z x,y,z x,y,z x,y,z"` (corners separated by spaces or semicolons).
    pub fn parse(s: &str) -> Result<Self> {
        let corners: Vec<Vec3> = s
            .split([' ', ';'])
            .filter(|c| !c.trim().is_empty())
            .map(parse_vec3)
            .collect::<Result<_>>()?;
        let corners: [Vec3; 4] = corners.try_into().map_err(|v: Vec<Vec3>| {
            Error::Invalid(format!(
                "--area-light: expected four corners \"x,y,z x,y,z x,y,z x,y,z\", got {}",
                v.len()
            ))
        })?;
        Self::new(corners)
    }

    /// The point at parameters `u` ∈ [0, 1)²: c0 + u.x (c1 − c0) + u.y (c3 − c0).
    pub fn point(&self, u: Vec2) -> Vec3 {
        let [c0, c1, _, c3] = self.corners;
        c0 + (c1 - c0) * u.x + (c3 - c0) * u.y
    }

    /// Its centre.
    pub fn center(&self) -> Vec3 {
        self.point(Vec2::splat(0.5))
    }

    /// Its area.
    pub fn area(&self) -> f32 {
        let [c0, c1, _, c3] = self.corners;
        (c1 - c0).cross(c3 - c0).length()
    }

    /// The point light (or spot, when `replaced` is a spot: its direction and cone kept) at
    /// parameters `u`, casting shadows, with the replaced light's intensity (a directional
    /// light's illuminance becomes the intensity giving that illuminance at `target`).
    pub fn sample_light(&self, u: Vec2, replaced: Option<&Light>, target: Vec3) -> Light {
        let position = self.point(u);
        let d2 = (target - self.center()).length_squared().max(1e-6);
        match replaced {
            Some(&Light::Spot {
                direction,
                color,
                range,
                inner_cone,
                outer_cone,
                ..
            }) => Light::Spot {
                position,
                direction,
                color,
                range,
                inner_cone,
                outer_cone,
                casts_shadows: true,
            },
            Some(&Light::Point { color, range, .. }) => Light::Point {
                position,
                color,
                range,
                casts_shadows: true,
            },
            Some(&Light::Directional { color, .. }) => Light::Point {
                position,
                color: color * d2,
                range: None,
                casts_shadows: true,
            },
            None => Light::Point {
                position,
                color: Vec3::splat(d2),
                range: None,
                casts_shadows: true,
            },
        }
    }
}

/// Parses `"x,y,z"`.
pub fn parse_vec3(s: &str) -> Result<Vec3> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::Invalid(format!("`{s}`: expected x,y,z")))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vec3::new(*x, *y, *z)),
        _ => Err(Error::Invalid(format!(
            "`{s}`: expected three finite numbers x,y,z"
        ))),
    }
}
