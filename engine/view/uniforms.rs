//! The per-frame uniform block and the light and shadow blocks inside it, as the shaders read
//! them (their layouts are checked against the SPIR-V at build time).

use glam::{Mat4, Vec3};

use super::{light_counts, light_kind, ShadowProjection};
use crate::scene::{Light, Scene, MAX_LIGHTS};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders::{self, config};

/// One light as the shaders read it; mirrors `Light` in `shaders/include/scene.glsl`.
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct LightGpu {
    /// Position or direction toward the light (xyz), kind (w).
    pub position: [f32; 4],
    /// Colour × intensity (rgb), range (w, 0: infinite).
    pub color: [f32; 4],
    /// Spot axis (xyz), cos of the outer cone (w).
    pub direction: [f32; 4],
    /// cos of the inner cone (x).
    pub params: [f32; 4],
}

impl From<&Light> for LightGpu {
    fn from(l: &Light) -> Self {
        match *l {
            Light::Directional { direction, color, .. } => Self {
                position: direction
                    .normalize_or(Vec3::Y)
                    .extend(config::LIGHT_DIRECTIONAL as f32)
                    .to_array(),
                color: color.extend(0.0).to_array(),
                ..Default::default()
            },
            Light::Point {
                position,
                color,
                range,
                ..
            } => Self {
                position: position.extend(config::LIGHT_POINT as f32).to_array(),
                color: color.extend(range.unwrap_or(0.0)).to_array(),
                ..Default::default()
            },
            Light::Spot {
                position,
                direction,
                color,
                range,
                inner_cone,
                outer_cone,
                ..
            } => Self {
                position: position.extend(config::LIGHT_SPOT as f32).to_array(),
                color: color.extend(range.unwrap_or(0.0)).to_array(),
                direction: direction
                    .normalize_or(-Vec3::Y)
                    .extend(outer_cone.cos())
                    .to_array(),
                params: [inner_cone.cos(), 0.0, 0.0, 0.0],
            },
        }
    }
}

/// Per-frame uniforms; mirrors `FrameUniforms` in `shaders/include/scene.glsl` (std140).
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct FrameUniforms {
    /// Projection times view.
    pub view_proj: [[f32; 4]; 4],
    /// Eye position (xyz).
    pub camera_pos: [f32; 4],
    /// Ambient (rgb).
    pub ambient: [f32; 4],
    /// Lights per kind (directional, point, spot) and in total; `lights` is sorted by kind.
    pub counts: [u32; 4],
    /// Camera far distance (depth view).
    pub view_params: [f32; 4],
    /// The lights.
    pub lights: [LightGpu; MAX_LIGHTS],
    /// Projection and parameters of each shadow slot (zero where unused).
    pub shadows: [ShadowGpu; MAX_SHADOWED],
    /// World to eye (sphere mapping).
    pub view: [[f32; 4]; 4],
    /// A reflection probe's six face view-projections (read by the capture passes).
    pub capture_faces: [[[f32; 4]; 4]; 6],
    /// The environment probe the environment's light was captured by (zero: a static
    /// environment, looked up along the reflected ray alone).
    pub probe: EnvironmentProbeGpu,
    /// Each cascaded shadow slot's cascades (zero for other slots).
    pub cascades: [CascadeGpu; MAX_SHADOWED],
    /// `KHR_materials_sheen`'s albedo table E(n·v, roughness), 32 × 32 values four to a vector
    /// ([`super::sheen_albedo::SHEEN_ALBEDO`]).
    pub sheen_albedo: [[f32; 4]; 256],
}

/// A cascaded shadow slot's block of [`FrameUniforms`]; mirrors `CascadeInfo` in
/// `shaders/include/shadow.glsl`.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct CascadeGpu {
    /// World to light clip space, per cascade (layer).
    pub view_proj: [[[f32; 4]; 4]; super::MAX_CASCADES],
    /// Cascade i's map coordinates from cascade 0's: xy scale, zw offset.
    pub xform: [[f32; 4]; super::MAX_CASCADES],
    /// Each cascade's far end along the view axis.
    pub ends: [[f32; 4]; super::MAX_CASCADES / 4],
    /// Each cascade's texel size (world units).
    pub texel: [[f32; 4]; super::MAX_CASCADES / 4],
    /// The fitted camera's eye (xyz), the blend fraction (w).
    pub eye: [f32; 4],
    /// The fitted camera's unit view axis (xyz), the first cascade's start (w).
    pub forward: [f32; 4],
}

assert_glsl_layout!(shaders::STRUCTS, "CascadeInfo" => CascadeGpu { view_proj, xform, ends, texel, eye, forward });

impl CascadeGpu {
    /// The block of `c`.
    pub fn new(c: &super::CascadeSet) -> Self {
        let mut g: Self = bytemuck::Zeroable::zeroed();
        let m0 = c.views.first().map_or(glam::Mat4::IDENTITY, |v| v.view_proj);
        let row = |m: &glam::Mat4, r: usize| Vec3::new(m.x_axis[r], m.y_axis[r], m.z_axis[r]);
        for (i, v) in c.views.iter().enumerate().take(super::MAX_CASCADES) {
            g.view_proj[i] = v.view_proj.to_cols_array_2d();
            // The rows are parallel (one rotation): their lengths' ratio is the scale.
            let m = &v.view_proj;
            let ax = row(m, 0).dot(row(&m0, 0)) / row(&m0, 0).length_squared().max(1e-30);
            let ay = row(m, 1).dot(row(&m0, 1)) / row(&m0, 1).length_squared().max(1e-30);
            g.xform[i] = [
                ax,
                ay,
                m.w_axis.x - ax * m0.w_axis.x,
                m.w_axis.y - ay * m0.w_axis.y,
            ];
            g.ends[i / 4][i % 4] = c.ends[i];
            g.texel[i / 4][i % 4] = v.texel;
        }
        g.eye = c.eye.extend(c.blend).to_array();
        g.forward = c.forward.extend(c.start).to_array();
        g
    }
}

/// The environment probe block of [`FrameUniforms`]; mirrors `EnvironmentProbe` in
/// `shaders/include/scene.glsl`.
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct EnvironmentProbeGpu {
    /// Capture point (xyz); w: 1 when the lookups are box-projected.
    pub center: [f32; 4],
    /// The box's low corner (xyz).
    pub box_min: [f32; 4],
    /// The box's high corner (xyz).
    pub box_max: [f32; 4],
}

impl EnvironmentProbeGpu {
    /// Lookups box-projected against `probe`'s bounds, from its centre.
    pub fn box_projected(probe: &super::Probe) -> Self {
        Self {
            center: probe.center.extend(1.0).to_array(),
            box_min: probe.bounds.0.extend(0.0).to_array(),
            box_max: probe.bounds.1.extend(0.0).to_array(),
        }
    }
}

assert_glsl_layout!(shaders::STRUCTS, "EnvironmentProbe" => EnvironmentProbeGpu { center, box_min, box_max });

assert_glsl_layout!(shaders::STRUCTS, "Light" => LightGpu { position, color, direction, params });
assert_glsl_layout!(shaders::STRUCTS, "FrameUniforms" => FrameUniforms {
    view_proj,
    camera_pos,
    ambient,
    counts,
    view_params,
    lights,
    shadows,
    view,
    capture_faces,
    probe,
    cascades,
    sheen_albedo,
});

/// The shadow block of [`FrameUniforms`]; mirrors `ShadowInfo` in `shaders/include/shadow.glsl`.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct ShadowGpu {
    /// World to light clip space.
    pub view_proj: [[f32; 4]; 4],
    /// Direction toward the light or its position (xyz); 1 for spot (w).
    pub light: [f32; 4],
    /// Spot axis (xyz), near distance (w).
    pub axis: [f32; 4],
    /// Texel size, normal-offset texels, depth quantum, map size.
    pub params: [f32; 4],
    /// Filter radius (texels), Poisson radius (texels), PCSS light size (UV), far distance.
    pub params2: [f32; 4],
}

assert_glsl_layout!(shaders::STRUCTS, "ShadowInfo" => ShadowGpu { view_proj, light, axis, params, params2 });

// Defined once, in shaders/include/config.glsl.
pub use crate::shaders::config::MAX_SHADOWED;

/// 32 points of a Poisson disk in the unit disk: dart throwing (Cook 1986, "Stochastic Sampling
/// in Computer Graphics") with a fixed seed and the largest minimum distance that still places 32
/// points, ordered so that the first 16 are a Poisson disk by themselves.
pub fn poisson_disk() -> [[f32; 2]; 32] {
    let mut next = crate::scene::procedural::xorshift32(0x9E37_79B9);
    let mut pts: Vec<[f32; 2]> = Vec::new();
    for (count, min_dist) in [(16usize, 0.38f32), (32, 0.24)] {
        let mut tries = 0;
        while pts.len() < count && tries < 200_000 {
            tries += 1;
            let (x, y) = (next() * 2.0 - 1.0, next() * 2.0 - 1.0);
            if x * x + y * y > 1.0 {
                continue;
            }
            if pts
                .iter()
                .all(|p| (p[0] - x).powi(2) + (p[1] - y).powi(2) >= min_dist * min_dist)
            {
                pts.push([x, y]);
            }
        }
    }
    let mut out = [[0.0f32; 2]; 32];
    for (o, p) in out.iter_mut().zip(pts) {
        *o = p;
    }
    out
}

impl ShadowGpu {
    /// The block for a point light's cube rendered with `st`.
    pub fn cube(p: &super::PointView, st: &super::ShadowSettings) -> Self {
        use super::{BiasMode, Filter};
        let normal_offset = match st.bias {
            BiasMode::NormalOffset { texels } => texels,
            _ => 0.0,
        };
        // PCSS's light size is the light's width in world units for a cube.
        let (poisson_radius, light_size) = match st.filter {
            Filter::Poisson { radius, .. } => (radius, 0.0),
            Filter::Pcss { light_size } => (0.0, light_size),
            _ => (0.0, 0.0),
        };
        Self {
            view_proj: Mat4::IDENTITY.to_cols_array_2d(),
            light: p.position.extend(2.0).to_array(),
            axis: Vec3::ZERO.extend(p.near).to_array(),
            params: [p.texel, normal_offset, st.format.quantum(), st.size as f32],
            params2: [st.filter.radius_texels(), poisson_radius, light_size, p.far],
        }
    }

    /// The block for a light's projection rendered with `st`.
    pub fn new(v: &super::LightView, st: &super::ShadowSettings) -> Self {
        use super::{BiasMode, Filter};
        let (spot, axis) = if v.perspective {
            // The view's −Z row is the spot axis.
            let inv = v.view.inverse();
            (1.0, inv.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Y))
        } else {
            (0.0, Vec3::ZERO)
        };
        let normal_offset = match st.bias {
            BiasMode::NormalOffset { texels } => texels,
            _ => 0.0,
        };
        let (poisson_radius, light_size) = match st.filter {
            Filter::Poisson { radius, .. } => (radius, 0.0),
            Filter::Pcss { light_size } => (0.0, light_size),
            _ => (0.0, 0.0),
        };
        Self {
            view_proj: v.view_proj.to_cols_array_2d(),
            light: v.light.extend(spot).to_array(),
            axis: axis.extend(v.near).to_array(),
            params: [v.texel, normal_offset, st.format.quantum(), st.size as f32],
            params2: [st.filter.radius_texels(), poisson_radius, light_size, v.far],
        }
    }
}

impl FrameUniforms {
    /// Uniforms for `scene` seen at `aspect` = width / height, with one shadow block per slot.
    pub fn new(scene: &Scene, aspect: f32, shadows: &[(ShadowProjection, super::ShadowSettings)]) -> Self {
        let cam = &scene.camera;
        Self::with_camera(scene, cam.projection(aspect) * cam.view(), cam.eye, shadows)
    }

    /// [`FrameUniforms::new`] seen through `view_proj` from `eye` instead of the scene's camera
    /// (a jittered or lens-shifted sub-frame).
    pub fn with_camera(
        scene: &Scene,
        view_proj: glam::Mat4,
        eye: Vec3,
        shadows: &[(ShadowProjection, super::ShadowSettings)],
    ) -> Self {
        let cam = &scene.camera;
        // The first MAX_LIGHTS lights in scene order, sorted by kind for the shader's loops.
        let used = &scene.lights[..scene.lights.len().min(MAX_LIGHTS)];
        let mut sorted: Vec<&Light> = used.iter().collect();
        sorted.sort_by_key(|l| light_kind(l));
        let mut lights = [LightGpu::default(); MAX_LIGHTS];
        for (dst, l) in lights.iter_mut().zip(&sorted) {
            *dst = (*l).into();
        }
        let c = light_counts(used);
        Self {
            view_proj: view_proj.to_cols_array_2d(),
            camera_pos: eye.extend(1.0).to_array(),
            ambient: scene.ambient.extend(1.0).to_array(),
            counts: [c[0], c[1], c[2], used.len() as u32],
            view_params: [cam.far, 0.0, 0.0, 0.0],
            lights,
            shadows: std::array::from_fn(|k| match shadows.get(k) {
                Some((ShadowProjection::Map(v), st)) => ShadowGpu::new(v, st),
                Some((ShadowProjection::Cube(p), st)) => ShadowGpu::cube(p, st),
                Some((ShadowProjection::Cascades(c), st)) => ShadowGpu::new(&c.views[0], st),
                None => bytemuck::Zeroable::zeroed(),
            }),
            view: cam.view().to_cols_array_2d(),
            capture_faces: [[[0.0; 4]; 4]; 6],
            probe: EnvironmentProbeGpu::default(),
            cascades: std::array::from_fn(|k| match shadows.get(k) {
                Some((ShadowProjection::Cascades(c), _)) => CascadeGpu::new(c),
                _ => bytemuck::Zeroable::zeroed(),
            }),
            sheen_albedo: super::sheen_albedo::SHEEN_ALBEDO,
        }
    }
}
