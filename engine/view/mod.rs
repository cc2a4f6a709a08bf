//! The vocabulary every technique shares about the frame being drawn, below every technique:
//! the scene pipelines' vertex layout, formats and shared pipeline state, the light list as the shaders
//! read it (sorted by kind, the shadow slots), the per-frame uniform block, the debug views, and
//! the shadow settings and projections a lighting pass and a shadow pass must agree on.
//!
//! Techniques (`crate::passes::*`) import from here, never from each other's internals; this
//! module imports no technique.
#![forbid(unsafe_code)]

mod antialiasing;
mod cascades;
pub mod culling;
mod probes;
mod shadow;
pub mod sheen_albedo;
mod uniforms;

pub use antialiasing::*;
pub use cascades::*;
pub use culling::{Culling, DepthPrepass, Frustum, Instancing};
pub use probes::*;
pub use shadow::*;
pub use uniforms::*;

use ash::vk;

use crate::scene::{Light, Scene, Vertex, MAX_LIGHTS};
use crate::vk::{Blend, GraphicsPipelineDesc, VertexAttribute};

/// HDR colour format of the lit image.
pub const HDR_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
/// Format of the texture-coordinate view (`ViewMode::Uv`): coordinates are data that must keep
/// well under a texel of precision (RGBA16F keeps 1/2048 near 1: an eighth of a 256² texel).
pub const UV_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// The format of the linear image the lighting pass writes for `view`.
pub fn linear_format(view: ViewMode) -> vk::Format {
    if view == ViewMode::Uv {
        UV_FORMAT
    } else {
        HDR_FORMAT
    }
}

/// The sampler environment cubes and their filtered images are read with: trilinear, clamped
/// to the edge (the sky, image-based lighting's filters and the lighting's lookups).
pub fn environment_sampler() -> crate::vk::SamplerDesc {
    crate::vk::SamplerDesc {
        filter: vk::Filter::LINEAR,
        mipmap: vk::SamplerMipmapMode::LINEAR,
        address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
        ..Default::default()
    }
}

/// Depth format.
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// The lighting pass's reflectance model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Shading {
    /// The glTF metallic-roughness BRDF (GGX, Smith, Schlick) with KHR_materials_specular.
    #[default]
    Gltf,
    /// Diffuse only: base colour / π · n·l, no specular lobe. The shading of the simple
    /// shadow-mapping demos the engine is timed against (a peer-matched setting, not a
    /// physically complete one); lights, falloff, cones and shadows are unchanged.
    Lambert,
}

/// What the lighting pass writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ViewMode {
    /// Shaded (the default).
    #[default]
    Lit,
    /// Raw visibility of the first shadow-casting light, linear 0..1, background black.
    Shadow,
    /// The shaded normal (world space): the linear image holds n, the display 0.5 + 0.5·n.
    Normal,
    /// Distance to the camera over the far plane, linear.
    Depth,
    /// The first shadow-casting light's shadow map (stored depth, linear grayscale).
    ShadowMap,
    /// Base colour (factor × texture × vertex colour), no lighting, background black: what is
    /// left is purely the geometry of an effect, the view a ground truth can match exactly.
    Unlit,
    /// The texture coordinates the material is finally sampled at (after parallax): R = u,
    /// G = v, B = 1 where a fragment is kept, 0 where it is discarded or background. Data, linear.
    Uv,
    /// The environment's specular term alone (image-based lighting on), linear radiance,
    /// background black.
    IblSpecular,
    /// The environment's diffuse term alone (image-based lighting on), linear radiance,
    /// background black.
    IblDiffuse,
    /// The first shadow slot's cascades: a colour per cascade, shaded by its visibility. The
    /// linear image holds R = the cascade index (−1 past the last, or when the slot is not
    /// cascaded), G = shadow-map texels per screen pixel, B = the visibility; the background
    /// holds R = −1 and alpha 0 (shown black).
    Cascades,
}

impl ViewMode {
    /// Whether the lighting of this view reads the environment's light when image-based
    /// lighting is on: the lit view and the environment terms' views.
    pub fn lit_by_environment(self) -> bool {
        matches!(self, ViewMode::Lit | ViewMode::IblSpecular | ViewMode::IblDiffuse)
    }
}

/// The shadow-casting lights the lighting pass shades with their maps: the first
/// [`MAX_SHADOWED`] among the first [`MAX_LIGHTS`], in scene order (slot order).
pub fn shadowed_lights(scene: &Scene) -> Vec<usize> {
    (0..scene.lights.len().min(MAX_LIGHTS))
        .filter(|&i| scene.lights[i].casts_shadows())
        .take(MAX_SHADOWED)
        .collect()
}

/// The first shadow-casting light among the first [`MAX_LIGHTS`], in scene order: the one the
/// lighting pass shades with its shadow map (the `--view shadow` light).
pub fn shadowed_light(scene: &Scene) -> Option<usize> {
    scene
        .lights
        .iter()
        .take(MAX_LIGHTS)
        .position(|l| l.casts_shadows())
}

pub(crate) fn sorted_index(lights: &[Light], i: usize) -> Option<usize> {
    let used = &lights[..lights.len().min(MAX_LIGHTS)];
    let mut order: Vec<usize> = (0..used.len()).collect();
    order.sort_by_key(|&k| light_kind(&used[k]));
    order.iter().position(|&k| k == i)
}

/// Directional, point and spot lights among the first [`MAX_LIGHTS`] of `lights`.
pub fn light_counts(lights: &[Light]) -> [u32; 3] {
    let mut c = [0u32; 3];
    for l in lights.iter().take(MAX_LIGHTS) {
        c[light_kind(l)] += 1;
    }
    c
}

pub(crate) fn light_kind(l: &Light) -> usize {
    match l {
        Light::Directional { .. } => 0,
        Light::Point { .. } => 1,
        Light::Spot { .. } => 2,
    }
}

/// The vertex layout of [`Vertex`].
pub const VERTEX_ATTRIBUTES: [VertexAttribute; 6] = [
    VertexAttribute {
        location: 0,
        format: vk::Format::R32G32B32_SFLOAT,
        offset: 0,
    },
    VertexAttribute {
        location: 1,
        format: vk::Format::R32G32B32_SFLOAT,
        offset: 12,
    },
    VertexAttribute {
        location: 2,
        format: vk::Format::R32G32_SFLOAT,
        offset: 24,
    },
    VertexAttribute {
        location: 3,
        format: vk::Format::R32G32_SFLOAT,
        offset: 32,
    },
    VertexAttribute {
        location: 4,
        format: vk::Format::R32G32B32A32_SFLOAT,
        offset: 40,
    },
    VertexAttribute {
        location: 5,
        format: vk::Format::R32G32B32A32_SFLOAT,
        offset: 56,
    },
];

/// A pipeline drawing scene meshes ([`Vertex`] layout) into a `color` target with a
/// [`DEPTH_FORMAT`] buffer (less-or-equal, written unless blending, dynamic cull mode and front
/// face): the forward and mirror passes' common state.
pub(crate) fn scene_pipeline_desc<'a>(
    name: &'a str,
    vs: &'a crate::shaders::ShaderModule,
    fs: &'a crate::shaders::ShaderModule,
    blend: &'a [Blend],
    color: &'a [vk::Format],
) -> GraphicsPipelineDesc<'a> {
    let mut d = GraphicsPipelineDesc::new(name, vs, Some(fs));
    d.vertex_stride = std::mem::size_of::<Vertex>() as u32;
    d.attributes = &VERTEX_ATTRIBUTES;
    d.color_formats = color;
    d.blend = blend;
    d.depth_format = Some(DEPTH_FORMAT);
    d.depth_write = blend.first() == Some(&Blend::Off);
    d.depth_compare = vk::CompareOp::LESS_OR_EQUAL;
    d.dynamic_cull = true;
    d
}
