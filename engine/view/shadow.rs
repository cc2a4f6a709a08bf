//! Shadow settings (depth format, bias, filter, cube mode) and each shadowed light's projection:
//! what the shadow pass renders with and the lighting pass reads back with. The bias and
//! projection math is explained in `crate::passes::shadow`.

use ash::vk;
use glam::{Mat4, Vec3};

use crate::scene::Light;

/// Shadow-map depth format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthFormat {
    /// 32-bit float (default).
    D32,
    /// 16-bit unorm.
    D16,
}

impl DepthFormat {
    /// The Vulkan format.
    pub fn vk(self) -> vk::Format {
        match self {
            DepthFormat::D32 => vk::Format::D32_SFLOAT,
            DepthFormat::D16 => vk::Format::D16_UNORM,
        }
    }
    /// One quantum of the stored depth (the resolution of the comparison).
    pub fn quantum(self) -> f32 {
        match self {
            DepthFormat::D32 => 1.0 / (1u32 << 23) as f32,
            DepthFormat::D16 => 1.0 / 65535.0,
        }
    }
}

/// How acne is fought.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BiasMode {
    /// No bias (acne, the negative control).
    None,
    /// Rasteriser depth bias: constant factor, slope factor, clamp (see `vkCmdSetDepthBias`).
    Hardware {
        /// Constant factor (in depth-format quanta).
        constant: f32,
        /// Slope factor.
        slope: f32,
        /// Clamp (0: none).
        clamp: f32,
    },
    /// Receiver moved along its normal by this many shadow texels.
    NormalOffset {
        /// Offset in texels of the receiver's footprint.
        texels: f32,
    },
    /// Derived from texel footprint, slope and filter radius (module docs).
    Auto,
}

/// How the comparison is filtered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Filter {
    /// One comparison at the nearest texel.
    Nearest,
    /// The sampler's LINEAR comparison (bilinear weights of four comparisons).
    Hardware2x2,
    /// Percentage-closer filtering (Reeves et al. 1987) over an N x N block of texels.
    Pcf(u32),
    /// A rotated Poisson disk of N taps (16 or 32) over `radius` texels.
    Poisson {
        /// Taps (16 or 32).
        taps: u32,
        /// Disk radius in texels.
        radius: f32,
    },
    /// Percentage-closer soft shadows (Fernando 2005): blocker search, penumbra estimate,
    /// variable-size Poisson PCF. `light_size` is the light's width in shadow-map UV units (a
    /// point light's cube: in world units).
    Pcss {
        /// Light width, in UV units of the shadow map.
        light_size: f32,
    },
}

impl Filter {
    /// Filter radius in texels (what the automatic bias must clear).
    pub fn radius_texels(&self) -> f32 {
        match *self {
            Filter::Nearest => 0.5,
            Filter::Hardware2x2 => 1.0,
            Filter::Pcf(n) => n as f32 * 0.5,
            Filter::Poisson { radius, .. } => radius,
            Filter::Pcss { .. } => 8.0,
        }
    }
}

/// Shadow-map settings (every knob the sample exposes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowSettings {
    /// Map width and height in texels.
    ///
    /// Default: `2048`.
    pub size: u32,
    /// Depth format.
    ///
    /// Default: `DepthFormat::D32`.
    pub format: DepthFormat,
    /// Bias.
    ///
    /// Default: `BiasMode::Auto`.
    pub bias: BiasMode,
    /// Filter (point lights' cubes take every filter too: taps on a disc across the lookup
    /// direction).
    ///
    /// Default: `Filter::Hardware2x2`.
    pub filter: Filter,
    /// How point lights' cube faces are rendered.
    ///
    /// Default: `CubeMode::Layered`.
    pub cube: CubeMode,
    /// When a map is re-rendered.
    ///
    /// Default: `ShadowUpdate::OnChange`.
    pub update: ShadowUpdate,
    /// Directional lights: cascades fitted to the camera (None: one map fitted to the scene's
    /// bounds).
    ///
    /// Default: `None`.
    pub cascades: Option<super::CascadeSettings>,
}

/// When a shadow map is re-rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShadowUpdate {
    /// Every frame.
    EveryFrame,
    /// When what the map depends on changed: the light's placement, cone and range, the map's
    /// settings, any object's transform, mesh or material, or the scene's upload (in-place
    /// edits). Otherwise the map rendered earlier is kept (a cached graph image) and its pass is
    /// not declared.
    #[default]
    OnChange,
}

/// Shadow mapping's quality knobs (`texmap::quality`): the map's size and its filter. The
/// reference is the 2x2 hardware comparison at 4096 texels: the hard shadow of a point or
/// directional light, resolved finer than the others.
pub const SHADOW_QUALITY: crate::knobs::Technique = crate::knobs::Technique {
    name: "shadows",
    knobs: &[
        crate::knobs::Knob {
            flag: "shadow-size",
            values: &["256", "512", "1024", "2048"],
            reference: "4096",
            passes: &["shadow"],
        },
        crate::knobs::Knob {
            flag: "filter",
            values: &["nearest", "hw", "pcf3", "pcf5"],
            reference: "hw",
            passes: &["shadow"],
        },
    ],
};

impl Default for ShadowSettings {
    fn default() -> Self {
        Self {
            size: 2048,
            format: DepthFormat::D32,
            bias: BiasMode::Auto,
            filter: Filter::Hardware2x2,
            cube: CubeMode::Layered,
            update: ShadowUpdate::OnChange,
            cascades: None,
        }
    }
}

/// A light's shadow projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightView {
    /// World to light clip space (Vulkan: y down, depth 0..1).
    pub view_proj: Mat4,
    /// World to light view space.
    pub view: Mat4,
    /// Perspective (spot) or orthographic (directional).
    pub perspective: bool,
    /// Near and far distances.
    pub near: f32,
    /// Far distance.
    pub far: f32,
    /// Orthographic: texel size in world units. Perspective: texel size per unit of distance.
    pub texel: f32,
    /// Position (spot) or direction toward the light (directional).
    pub light: Vec3,
}

fn up_for(dir: Vec3) -> Vec3 {
    if dir.y.abs() > 0.99 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// The shadow projection of `light` over `bounds`, or None for lights without a 2D shadow map.
pub fn light_view(light: &Light, bounds: (Vec3, Vec3), size: u32) -> Option<LightView> {
    let (lo, hi) = bounds;
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let corners: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    match *light {
        Light::Directional { direction, .. } => {
            let d = direction.normalize_or(Vec3::Y);
            let eye = center + d * radius * 2.0;
            let view = glam::camera::rh::view::look_at_mat4(eye, center, up_for(d));
            let (mut a, mut b) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            for c in &corners {
                let p = view.transform_point3(*c);
                a = a.min(p);
                b = b.max(p);
            }
            // Tight fit; a small margin keeps the bounds' own faces inside the depth range.
            let margin = (b - a).max_element() * 1e-3 + 1e-4;
            let (near, far) = (-b.z - margin, -a.z + margin);
            let (w, h) = (b.x - a.x, b.y - a.y);
            let side = w.max(h) + 2.0 * margin;
            let (cx, cy) = ((a.x + b.x) * 0.5, (a.y + b.y) * 0.5);
            let proj = glam::camera::rh::proj::vulkan::orthographic(
                cx - side * 0.5,
                cx + side * 0.5,
                cy - side * 0.5,
                cy + side * 0.5,
                near,
                far,
            );
            Some(LightView {
                view_proj: proj * view,
                view,
                perspective: false,
                near,
                far,
                texel: side / size as f32,
                light: d,
            })
        }
        Light::Spot {
            position,
            direction,
            outer_cone,
            ..
        } => {
            let d = direction.normalize_or(-Vec3::Y);
            let view = glam::camera::rh::view::look_at_mat4(position, position + d, up_for(d));
            let dists: Vec<f32> = corners.iter().map(|c| -view.transform_point3(*c).z).collect();
            let far = dists.iter().copied().fold(f32::MIN, f32::max).max(1e-2) * 1.01;
            // Near: the distance from the light to the bounds (nothing drawn is closer), which
            // keeps the perspective depth precise; a light inside the bounds falls back to a
            // small fraction of the far distance.
            let gap = (position.clamp(lo, hi) - position).length();
            let near = if gap > far * 1e-3 { gap * 0.98 } else { far * 2e-3 };
            let fov = (outer_cone * 2.0).clamp(1e-3, 3.0);
            let proj = glam::camera::rh::proj::vulkan::perspective(fov, 1.0, near, far);
            Some(LightView {
                view_proj: proj * view,
                view,
                perspective: true,
                near,
                far,
                texel: 2.0 * (fov * 0.5).tan() / size as f32,
                light: position,
            })
        }
        Light::Point { .. } => None,
    }
}

/// A point light's cube of six shadow maps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointView {
    /// Light position.
    pub position: Vec3,
    /// Near distance (along each face's axis).
    pub near: f32,
    /// Far distance.
    pub far: f32,
    /// World to clip of each face (+X, −X, +Y, −Y, +Z, −Z), see [`crate::scene::cube`].
    pub faces: [Mat4; 6],
    /// Texel size per unit of distance along a face's axis (90° faces: 2 / size).
    pub texel: f32,
}

/// The cube projection of a point light over `bounds`, or None for other lights.
pub fn point_view(light: &Light, bounds: (Vec3, Vec3), size: u32) -> Option<PointView> {
    let Light::Point { position, range, .. } = *light else {
        return None;
    };
    let (lo, hi) = bounds;
    let far_corner = (0..8)
        .map(|i| {
            let c = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            (c - position).abs().max_element()
        })
        .fold(0.0f32, f32::max);
    // A margin keeps receivers on the bounds themselves (a room's walls) inside the far plane.
    let far = range.map(|r| r.min(far_corner)).unwrap_or(far_corner).max(1e-2) * 1.01;
    let gap = (position.clamp(lo, hi) - position).abs().max_element();
    let near = if gap > far * 1e-3 { gap * 0.98 } else { far * 2e-3 };
    let faces = std::array::from_fn(|f| crate::scene::cube::face_view_proj(f, position, near, far));
    Some(PointView {
        position,
        near,
        far,
        faces,
        texel: 2.0 / size as f32,
    })
}

/// A shadow slot's projection: a 2D map's or a cube's.
#[derive(Debug, Clone, PartialEq)]
pub enum ShadowProjection {
    /// A directional or spot light's map.
    Map(LightView),
    /// A point light's cube (boxed: six matrices).
    Cube(Box<PointView>),
    /// A directional light's cascades (layers of one map).
    Cascades(Box<super::CascadeSet>),
}

impl ShadowProjection {
    /// The projection of `light` over `bounds`, or None when it has none.
    pub fn of(light: &Light, bounds: (Vec3, Vec3), size: u32) -> Option<Self> {
        match (light_view(light, bounds, size), point_view(light, bounds, size)) {
            (Some(v), _) => Some(Self::Map(v)),
            (None, Some(c)) => Some(Self::Cube(Box::new(c))),
            _ => None,
        }
    }

    /// The projection `settings` give `light` over `bounds` seen by `camera` at `aspect`
    /// (width / height): a directional light's cascades when `settings.cascades` asks for them
    /// (depth-fitted to `visible`, the camera's visible view-depth range, when they are
    /// [`super::CascadeFit::Sdsm`]), else [`ShadowProjection::of`].
    pub fn for_view(
        light: &Light,
        bounds: (Vec3, Vec3),
        settings: &ShadowSettings,
        camera: &crate::scene::Camera,
        aspect: f32,
        visible: Option<(f32, f32)>,
    ) -> Option<Self> {
        match (light, settings.cascades) {
            (Light::Directional { direction, .. }, Some(c)) => Some(Self::Cascades(Box::new(
                super::cascade_views_fitted(*direction, camera, aspect, &c, settings.size, bounds, visible),
            ))),
            _ => Self::of(light, bounds, settings.size),
        }
    }
}

/// How a point light's six faces are rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum CubeMode {
    /// Six passes, one per face (a 2D view of each layer).
    SixPasses,
    /// One layered pass: six instances, `gl_Layer = gl_InstanceIndex`.
    #[default]
    Layered,
    /// One multiview pass (a six-view mask, `gl_ViewIndex` picks the face), for point-light
    /// shadow cubes. Taken only where the device has `multiview` and its driver is not known to
    /// render six-view masks wrong ([`crate::vk::DeviceInfo::multiview_cube_trusted`]); the
    /// layered pass otherwise (with a warning). Reflection probes capture layered.
    Multiview,
}
