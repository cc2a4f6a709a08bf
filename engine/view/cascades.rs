//! Cascaded shadow maps for directional lights: the camera's view depth range up to the shadow
//! distance is cut into slices (cascades), each covered by its own orthographic map, one layer
//! of a layered depth image.
//!
//! Splits. `Practical(λ)` blends the logarithmic split, which gives every cascade the same
//! ratio of far to near distance (the distribution that keeps texels per screen pixel constant
//! along the view axis), with the uniform one: d_i = λ · n (f/n)^(i/N) + (1 − λ) (n + (f − n) i/N)
//! (Zhang et al. 2006, "Parallel-Split Shadow Maps for Large-scale Virtual Environments").
//!
//! Stable fitting (Valient 2008, "Stable Rendering of Cascaded Shadow Maps", ShaderX6). Each
//! cascade covers the bounding sphere of its view-frustum slice; the sphere's centre lies on the
//! view axis and its radius depends only on the slice's near and far distances, the field of
//! view and the aspect, so the map's world size does not change as the camera turns. The light's
//! view is a pure rotation (no camera-dependent translation) and the map's centre, in that
//! rotated frame, is snapped to whole texels: a camera translation moves the map by whole
//! texels, so every texel centre, and with it every stored depth, stays where it was (bit for
//! bit in f32 for power-of-two map sizes: the translation is written as a whole number of
//! texels, module code). Without
//! stabilisation each cascade is the tight light-space box of its slice's corners: more texels
//! on screen, but the texel grid slides and turns with the camera (shimmer).
//!
//! Depth. Every cascade's depth range spans the scene's bounds along the light, so casters
//! outside a slice but between it and the light still cast into it (the shadow pass clamps depth
//! as well, for casters in front of the near plane).
#![forbid(unsafe_code)]

use glam::{Mat4, Vec2, Vec3};

use super::LightView;
use crate::error::{Error, Result};
use crate::scene::Camera;

/// The most cascades a light can have (the layers of its map).
pub use crate::shaders::config::MAX_CASCADES;

/// How the camera's view depth range is divided among the cascades.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CascadeSplit {
    /// λ · logarithmic + (1 − λ) · uniform (module docs), λ in [0, 1].
    Practical(f32),
    /// Logarithmic: every cascade the same far / near ratio.
    Log,
    /// Uniform: every cascade the same depth.
    Uniform,
    /// The ends of the first `count − 1` cascades, in world units along the view axis (the last
    /// one ends at the shadow distance); increasing.
    Manual([f32; MAX_CASCADES - 1]),
}

/// The default λ of the practical split: on the time-against-error Pareto front of the
/// cascaded level for the sphere fit at 2 and 4 cascades of 1024² and 2048² (docs/shadows.md),
/// where λ = 0.5 and the log split are not.
pub const DEFAULT_LAMBDA: f32 = 0.75;

impl Default for CascadeSplit {
    fn default() -> Self {
        CascadeSplit::Practical(DEFAULT_LAMBDA)
    }
}

/// Which depth range the cascades divide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CascadeFit {
    /// The camera's near plane to the shadow distance.
    #[default]
    Sphere,
    /// Depth-fitted (SDSM, Lauritzen et al. 2011): the nearest to the farthest view depth the
    /// camera saw (a reduction of its depth buffer, `crate::passes::depth_range`, read one
    /// frame-in-flight later), within that range; the full range until a reduction arrives.
    Sdsm,
}

/// Cascades of a directional light's shadow (every knob of [`cascade_views`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeSettings {
    /// Cascades, 1 ..= [`MAX_CASCADES`].
    ///
    /// Default: `4`.
    pub count: u32,
    /// How the depth range is split.
    ///
    /// Default: `CascadeSplit::Practical(DEFAULT_LAMBDA)` (λ = 0.75).
    pub split: CascadeSplit,
    /// Distance along the view axis where the last cascade ends (None: the camera's far plane);
    /// either way no farther than the scene's farthest corner from the eye (snapped up to a
    /// 2^(1/8) grid, so that it changes in steps as the camera moves).
    ///
    /// Default: `None`.
    pub distance: Option<f32>,
    /// Bounding-sphere fit and whole-texel snapping (module docs); off: tight boxes that shimmer.
    ///
    /// Default: `true`.
    pub stabilize: bool,
    /// Fraction of each cascade's depth range, at its far end, over which its visibility is
    /// blended into the next cascade's (the last one's fades to lit); 0: a hard switch.
    ///
    /// Default: `0.1`.
    pub blend: f32,
    /// The depth range divided.
    ///
    /// Default: `CascadeFit::Sphere`.
    pub fit: CascadeFit,
}

/// Cascaded shadows' quality knob (`texmap::quality`): the number of cascades of a directional
/// light (0: one map fitted to the scene). The reference is four.
pub const CASCADE_QUALITY: crate::knobs::Technique = crate::knobs::Technique {
    name: "cascades",
    knobs: &[crate::knobs::Knob {
        flag: "cascades",
        values: &["0", "1", "2", "3"],
        reference: "4",
        passes: &["shadow"],
    }],
};

impl Default for CascadeSettings {
    fn default() -> Self {
        Self {
            count: 4,
            split: CascadeSplit::Practical(DEFAULT_LAMBDA),
            distance: None,
            stabilize: true,
            blend: 0.1,
            fit: CascadeFit::Sphere,
        }
    }
}

impl CascadeSettings {
    /// Checks the settings, naming what is wrong.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_CASCADES as u32).contains(&self.count) {
            return Err(Error::Invalid(format!(
                "cascades: {} asked, 1 to {MAX_CASCADES} supported",
                self.count
            )));
        }
        if !(0.0..=1.0).contains(&self.blend) {
            return Err(Error::Invalid(format!(
                "cascade blend {} is not in [0, 1]",
                self.blend
            )));
        }
        if let Some(d) = self.distance {
            if !(d.is_finite() && d > 0.0) {
                return Err(Error::Invalid(format!("shadow distance {d} must be positive")));
            }
        }
        match self.split {
            CascadeSplit::Practical(l) if !(0.0..=1.0).contains(&l) => {
                Err(Error::Invalid(format!("practical split λ {l} is not in [0, 1]")))
            }
            CascadeSplit::Manual(ends) => {
                let ends = &ends[..self.count as usize - 1];
                if ends.iter().any(|e| !(e.is_finite() && *e > 0.0)) || ends.windows(2).any(|w| w[1] <= w[0])
                {
                    Err(Error::Invalid(format!(
                        "manual cascade splits {ends:?} must be positive and increasing"
                    )))
                } else {
                    Ok(())
                }
            }
            _ => Ok(()),
        }
    }

    /// The far end of each cascade along the view axis, for a camera whose depth range is
    /// `near ..= far` (`far`: the shadow distance).
    pub fn ends(&self, near: f32, far: f32) -> Vec<f32> {
        let n = self.count.clamp(1, MAX_CASCADES as u32) as usize;
        let near = near.max(1e-4);
        let far = far.max(near * 1.001);
        let log = |i: usize| near * (far / near).powf(i as f32 / n as f32);
        let uni = |i: usize| near + (far - near) * i as f32 / n as f32;
        let mut ends: Vec<f32> = (1..=n)
            .map(|i| match self.split {
                CascadeSplit::Practical(l) => l * log(i) + (1.0 - l) * uni(i),
                CascadeSplit::Log => log(i),
                CascadeSplit::Uniform => uni(i),
                CascadeSplit::Manual(e) => {
                    if i < n {
                        e[i - 1]
                    } else {
                        far
                    }
                }
            })
            .collect();
        // The last ends at the shadow distance exactly; manual ends past it are clamped to it.
        ends[n - 1] = far;
        for e in &mut ends {
            *e = e.clamp(near, far);
        }
        ends
    }
}

/// A directional light's cascades for one camera: each one's projection and view depth range.
#[derive(Debug, Clone, PartialEq)]
pub struct CascadeSet {
    /// Each cascade's orthographic projection (layer i of the light's map).
    pub views: Vec<LightView>,
    /// Each cascade's far end along the view axis (world units from the eye).
    pub ends: Vec<f32>,
    /// Where the first cascade starts (the camera's near plane).
    pub start: f32,
    /// The camera the cascades were fitted to: its eye and unit view axis.
    pub eye: Vec3,
    /// The camera's unit view axis.
    pub forward: Vec3,
    /// The settings' blend fraction.
    pub blend: f32,
    /// Each cascade's map centre in the light's rotated frame, in texels (whole numbers when
    /// stabilised).
    pub origin_texels: Vec<Vec2>,
}

impl CascadeSet {
    /// The cascade whose depth range holds world point `p` (None past the shadow distance or
    /// behind the eye's near plane).
    pub fn cascade_of(&self, p: Vec3) -> Option<usize> {
        let d = (p - self.eye).dot(self.forward);
        if d < 0.0 {
            return None;
        }
        self.ends.iter().position(|&e| d <= e)
    }
}

fn up_for(dir: Vec3) -> Vec3 {
    if dir.y.abs() > 0.99 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// The light's rotation: world to a frame whose −Z looks along the light's rays (from the light
/// toward the scene), with no translation.
pub fn light_rotation(toward_light: Vec3) -> Mat4 {
    let d = toward_light.normalize_or(Vec3::Y);
    glam::camera::rh::view::look_at_mat4(Vec3::ZERO, -d, up_for(d))
}

/// The eight corners of the camera's view-frustum slice between view depths `n` and `f`.
fn slice_corners(cam: &Camera, aspect: f32, n: f32, f: f32) -> [Vec3; 8] {
    let fwd = (cam.target - cam.eye).normalize_or(-Vec3::Z);
    let right = fwd.cross(cam.up).normalize_or(Vec3::X);
    let up = right.cross(fwd);
    let ty = (cam.fov_y * 0.5).tan();
    let tx = ty * aspect;
    std::array::from_fn(|i| {
        let d = if i & 4 == 0 { n } else { f };
        let sx = if i & 1 == 0 { -1.0 } else { 1.0 };
        let sy = if i & 2 == 0 { -1.0 } else { 1.0 };
        cam.eye + fwd * d + right * (sx * tx * d) + up * (sy * ty * d)
    })
}

/// The bounding sphere of the slice between view depths `n` and `f` of a frustum whose corner
/// rays leave the axis at slope² `k` = tan²(fov_x / 2) + tan²(fov_y / 2): its centre's distance
/// along the axis and its radius. Both depend on n, f and k only (not on the camera's pose).
/// The centre equidistant from the near and far corners sits at z = (1 + k)(n + f) / 2, on the
/// far plane when that is farther.
pub fn slice_sphere(n: f32, f: f32, k: f32) -> (f32, f32) {
    let z = ((1.0 + k) * (n + f) * 0.5).min(f);
    let r_near = ((z - n).powi(2) + k * n * n).sqrt();
    let r_far = ((f - z).powi(2) + k * f * f).sqrt();
    (z, r_near.max(r_far))
}

/// The cascades of a directional light toward `toward_light` for `cam` at `aspect`, each map
/// `size` texels square, over the scene's `bounds` (which also limit the shadow distance).
pub fn cascade_views(
    toward_light: Vec3,
    cam: &Camera,
    aspect: f32,
    settings: &CascadeSettings,
    size: u32,
    bounds: (Vec3, Vec3),
) -> CascadeSet {
    cascade_views_fitted(toward_light, cam, aspect, settings, size, bounds, None)
}

/// Where a depth-fitted range ends are snapped: a geometric grid of 2^(1/8) steps, so that a
/// range that wavers by a few percent keeps the same cascades (their sizes, and so their texel
/// grids, change only when an end crosses a step).
pub fn snap_depth_range(range: (f32, f32)) -> (f32, f32) {
    let down = |z: f32| (z.max(1e-4).log2() * 8.0).floor() / 8.0;
    let up = |z: f32| (z.max(1e-4).log2() * 8.0).ceil() / 8.0;
    (down(range.0).exp2(), up(range.1).exp2())
}

/// [`cascade_views`] with the camera's visible view-depth range (nearest, farthest) for
/// [`CascadeFit::Sdsm`]: the cascades divide that range (snapped outward by
/// [`snap_depth_range`], within the camera's near plane and the shadow distance); None, or the
/// sphere fit, divides the whole range.
pub fn cascade_views_fitted(
    toward_light: Vec3,
    cam: &Camera,
    aspect: f32,
    settings: &CascadeSettings,
    size: u32,
    bounds: (Vec3, Vec3),
    visible: Option<(f32, f32)>,
) -> CascadeSet {
    let d = toward_light.normalize_or(Vec3::Y);
    let rot = light_rotation(d);
    let fwd = (cam.target - cam.eye).normalize_or(-Vec3::Z);
    let (lo, hi) = bounds;
    let corners: [Vec3; 8] = std::array::from_fn(|i| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    });
    // Nothing to shadow farther than the scene's farthest corner from the eye: measured as a
    // distance (independent of where the camera looks) and snapped up to the 2^(1/8) grid, so
    // that it does not change as the camera turns and only in steps as it moves (a bound that
    // followed the camera smoothly would resize every cascade every frame).
    let reach = snap_depth_range((
        1.0,
        corners
            .iter()
            .map(|c| (*c - cam.eye).length())
            .fold(0.0f32, f32::max),
    ))
    .1;
    let near = cam.near.max(1e-4);
    let far = settings
        .distance
        .unwrap_or(cam.far)
        .min(cam.far)
        .min(reach)
        .max(near * 1.01);
    let (near, far) = match (settings.fit, visible) {
        (CascadeFit::Sdsm, Some(v)) => {
            let (lo, hi) = snap_depth_range(v);
            let lo = lo.clamp(near, far * 0.999);
            (lo, hi.clamp(lo * 1.01, far))
        }
        _ => (near, far),
    };
    let ends = settings.ends(near, far);
    // The scene's depth range along the light (casters between a slice and the light cast).
    let (mut zlo, mut zhi) = (f32::MAX, f32::MIN);
    for c in &corners {
        let z = rot.transform_point3(*c).z;
        zlo = zlo.min(z);
        zhi = zhi.max(z);
    }
    let margin = (zhi - zlo).abs() * 1e-3 + 1e-3;
    let (znear, zfar) = (-zhi - margin, -zlo + margin);
    let ty = (cam.fov_y * 0.5).tan();
    let k = ty * ty * (1.0 + aspect * aspect);
    let size_f = size.max(1) as f32;
    let mut views = Vec::with_capacity(ends.len());
    let mut origin_texels = Vec::with_capacity(ends.len());
    for (i, &f) in ends.iter().enumerate() {
        let n = if i == 0 { near } else { ends[i - 1] };
        let (cx, cy, hx, hy, texel) = if settings.stabilize {
            let (z, r) = slice_sphere(n, f, k);
            // Half a texel of margin each side: the snapped map still holds the whole sphere.
            let half = r * (1.0 + 1.0 / size_f);
            let texel = 2.0 * half / size_f;
            let c = rot.transform_point3(cam.eye + fwd * z);
            let (sx, sy) = ((c.x / texel).round(), (c.y / texel).round());
            origin_texels.push(Vec2::new(sx, sy));
            (sx, sy, half, half, texel)
        } else {
            let (mut a, mut b) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
            for c in slice_corners(cam, aspect, n, f) {
                let p = rot.transform_point3(c).truncate();
                a = a.min(p);
                b = b.max(p);
            }
            let (c, h) = ((a + b) * 0.5, ((b - a) * 0.5).max(Vec2::splat(1e-4)));
            let texel = 2.0 * h.x.max(h.y) / size_f;
            origin_texels.push(c / Vec2::new(2.0 * h.x / size_f, 2.0 * h.y / size_f));
            (c.x, c.y, h.x, h.y, texel)
        };
        let proj = if settings.stabilize {
            // Centred, then moved by the whole texels (cx, cy) of the snapped centre. Written as
            // −2·cx / size (exact in f32 for a power-of-two size) rather than through the
            // translated box's edges, whose rounding would differ from frame to frame: so the
            // matrices of two frames share their linear part bit for bit and differ by whole
            // texels in translation, and a fixed point's fractional texel position is the same.
            let mut p = glam::camera::rh::proj::vulkan::orthographic(-hx, hx, -hy, hy, znear, zfar);
            p.w_axis.x = p.x_axis.x.signum() * (-2.0 * cx / size_f);
            p.w_axis.y = p.y_axis.y.signum() * (-2.0 * cy / size_f);
            p
        } else {
            glam::camera::rh::proj::vulkan::orthographic(cx - hx, cx + hx, cy - hy, cy + hy, znear, zfar)
        };
        views.push(LightView {
            view_proj: proj * rot,
            view: rot,
            perspective: false,
            near: znear,
            far: zfar,
            texel,
            light: d,
        });
    }
    CascadeSet {
        views,
        ends,
        start: near,
        eye: cam.eye,
        forward: fwd,
        blend: settings.blend,
        origin_texels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(eye: Vec3, yaw: f32) -> Camera {
        Camera {
            eye,
            target: eye + Vec3::new(yaw.sin(), -0.2, -yaw.cos()),
            up: Vec3::Y,
            fov_y: 60f32.to_radians(),
            near: 0.1,
            far: 300.0,
        }
    }

    #[test]
    fn splits_follow_their_formulas() {
        let s = |split| CascadeSettings {
            count: 4,
            split,
            ..Default::default()
        };
        let uni = s(CascadeSplit::Uniform).ends(1.0, 101.0);
        assert!(
            (uni[0] - 26.0).abs() < 1e-4 && (uni[3] - 101.0).abs() < 1e-4,
            "{uni:?}"
        );
        let log = s(CascadeSplit::Log).ends(1.0, 10_000.0);
        for (i, e) in log.iter().enumerate() {
            assert!((e / 10f32.powi(i as i32 + 1) - 1.0).abs() < 1e-4, "{log:?}");
        }
        let half = s(CascadeSplit::Practical(0.5)).ends(1.0, 101.0);
        let l0 = 101f32.powf(0.25);
        assert!((half[0] - 0.5 * (l0 + 26.0)).abs() < 1e-3, "{half:?}");
        let mut m = [0.0; MAX_CASCADES - 1];
        m[..3].copy_from_slice(&[5.0, 20.0, 50.0]);
        assert_eq!(
            s(CascadeSplit::Manual(m)).ends(0.5, 100.0),
            vec![5.0, 20.0, 50.0, 100.0]
        );
        assert!(s(CascadeSplit::Manual([0.0; MAX_CASCADES - 1]))
            .validate()
            .is_err());
        assert!(CascadeSettings {
            count: 9,
            ..Default::default()
        }
        .validate()
        .is_err());
        assert!(CascadeSettings {
            count: 0,
            ..Default::default()
        }
        .validate()
        .is_err());
    }

    #[test]
    fn depth_fitted_ranges_snap_outward_to_a_geometric_grid() {
        for (lo, hi) in [(2.3f32, 187.0f32), (0.5, 0.6), (10.0, 10.0)] {
            let (a, b) = snap_depth_range((lo, hi));
            assert!(a <= lo && b >= hi, "{lo}..{hi} snapped to {a}..{b}");
            let step = 2f32.powf(1.0 / 8.0) * 1.0001;
            assert!(lo / a <= step && b / hi <= step, "{lo}..{hi} snapped to {a}..{b}");
            // A range that wavers within a step keeps its ends.
            assert_eq!(snap_depth_range((a * 1.001, b * 0.999)), (a, b));
        }
    }

    #[test]
    fn the_slice_sphere_holds_its_corners() {
        let c = cam(Vec3::new(3.0, 2.0, 1.0), 0.7);
        let aspect = 16.0 / 9.0;
        let ty = (c.fov_y * 0.5).tan();
        let k = ty * ty * (1.0 + aspect * aspect);
        let fwd = (c.target - c.eye).normalize();
        for (n, f) in [(0.1, 5.0), (5.0, 20.0), (20.0, 300.0)] {
            let (z, r) = slice_sphere(n, f, k);
            let centre = c.eye + fwd * z;
            let worst = slice_corners(&c, aspect, n, f)
                .iter()
                .map(|p| (*p - centre).length())
                .fold(0.0f32, f32::max);
            assert!(
                worst <= r * (1.0 + 1e-5),
                "slice {n}..{f}: corner at {worst}, radius {r}"
            );
            assert!(worst >= r * 0.999, "the sphere is tight: {worst} against {r}");
        }
    }

    #[test]
    fn stable_cascades_keep_their_size_and_snap_to_whole_texels() {
        let bounds = (Vec3::new(-100.0, 0.0, -100.0), Vec3::new(100.0, 10.0, 100.0));
        let st = CascadeSettings::default();
        let light = Vec3::new(0.4, 1.0, 0.3);
        let a = cascade_views(light, &cam(Vec3::new(0.0, 2.0, 0.0), 0.0), 1.5, &st, 1024, bounds);
        let b = cascade_views(
            light,
            &cam(Vec3::new(0.37, 2.0, -1.3), 1.1),
            1.5,
            &st,
            1024,
            bounds,
        );
        for i in 0..4 {
            assert_eq!(
                a.views[i].texel, b.views[i].texel,
                "cascade {i}'s size follows the rotation"
            );
            for o in [a.origin_texels[i], b.origin_texels[i]] {
                assert_eq!(o, o.round());
            }
        }
        // The same world point lands at the same fractional texel position in both.
        let p = Vec3::new(1.234, 0.5, -2.345);
        let t = |s: &CascadeSet| {
            let c = s.views[0].view_proj.project_point3(p);
            (c.truncate() * 0.5 + 0.5) * 1024.0
        };
        let (ta, tb) = (t(&a), t(&b));
        assert!((ta.fract() - tb.fract()).abs().max_element() < 1e-2, "{ta} {tb}");
    }
}
