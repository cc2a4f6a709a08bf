//! Forward Blinn-Phong shading of a scene under its lights (the first [`MAX_LIGHTS`]), with
//! base-colour, normal, occlusion and emissive textures, into an HDR target with a depth buffer.
//! Opaque and alpha-tested objects draw first; blended objects follow, back to front, without
//! depth writes. Both images are transient: a frame that does not read the result culls the pass
//! and allocates neither.

use ash::vk;
use glam::{Mat4, Vec3};

use crate::error::Result;
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::{AlphaMode, GpuScene, Light, Scene, Vertex, MAX_LIGHTS};
use crate::shaders;
use crate::vk::{
    Access, Binding, BindingKind, Blend, Buffer, Context, Descriptor, GraphicsPipelineDesc, Pipeline,
    Sampler, SamplerDesc, VertexAttribute,
};

/// HDR colour format of the lit image.
pub const HDR_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
/// Depth format.
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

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
                position: direction.normalize_or(Vec3::Y).extend(0.0).to_array(),
                color: color.extend(0.0).to_array(),
                ..Default::default()
            },
            Light::Point {
                position,
                color,
                range,
                ..
            } => Self {
                position: position.extend(1.0).to_array(),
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
                position: position.extend(2.0).to_array(),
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
    /// The shadowed light's projection and parameters (zero without shadows).
    pub shadow: ShadowGpu,
    /// The shadowed point light's cube faces (read by the layered shadow pass).
    pub point_faces: [[[f32; 4]; 4]; 6],
}

/// A light's shadow projection, as [`FrameUniforms`] needs it.
#[derive(Debug, Clone, Copy)]
pub enum ShadowProjection<'a> {
    /// Directional or spot.
    Map(&'a super::shadow::LightView),
    /// Point.
    Cube(&'a super::shadow::PointView),
}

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
    /// 32 Poisson-disk points, two per entry.
    pub disk: [[f32; 4]; 16],
}

/// 32 points of a Poisson disk in the unit disk: dart throwing (Cook 1986, "Stochastic Sampling
/// in Computer Graphics") with a fixed seed and the largest minimum distance that still places 32
/// points, ordered so that the first 16 are a Poisson disk by themselves.
pub fn poisson_disk() -> [[f32; 2]; 32] {
    let mut rng = 0x9E37_79B9u32;
    let mut next = move || {
        // xorshift32
        rng ^= rng << 13;
        rng ^= rng >> 17;
        rng ^= rng << 5;
        rng as f32 / u32::MAX as f32
    };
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
    pub fn cube(p: &super::shadow::PointView, st: &super::shadow::ShadowSettings) -> Self {
        use super::shadow::BiasMode;
        let normal_offset = match st.bias {
            BiasMode::NormalOffset { texels } => texels,
            _ => 0.0,
        };
        Self {
            view_proj: Mat4::IDENTITY.to_cols_array_2d(),
            light: p.position.extend(2.0).to_array(),
            axis: Vec3::ZERO.extend(p.near).to_array(),
            params: [p.texel, normal_offset, st.format.quantum(), st.size as f32],
            params2: [st.filter.radius_texels(), 0.0, 0.0, p.far],
            disk: [[0.0; 4]; 16],
        }
    }

    /// The block for a light's projection rendered with `st`.
    pub fn new(v: &super::shadow::LightView, st: &super::shadow::ShadowSettings) -> Self {
        use super::shadow::{BiasMode, Filter};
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
        let d = poisson_disk();
        let mut disk = [[0.0f32; 4]; 16];
        for (i, e) in disk.iter_mut().enumerate() {
            *e = [d[2 * i][0], d[2 * i][1], d[2 * i + 1][0], d[2 * i + 1][1]];
        }
        Self {
            view_proj: v.view_proj.to_cols_array_2d(),
            light: v.light.extend(spot).to_array(),
            axis: axis.extend(v.near).to_array(),
            params: [v.texel, normal_offset, st.format.quantum(), st.size as f32],
            params2: [st.filter.radius_texels(), poisson_radius, light_size, v.far],
            disk,
        }
    }
}

impl FrameUniforms {
    /// Uniforms for `scene` seen at `aspect` = width / height, with the shadow block of `shadow`.
    pub fn new(
        scene: &Scene,
        aspect: f32,
        shadow: Option<(ShadowProjection<'_>, &super::shadow::ShadowSettings)>,
    ) -> Self {
        let cam = &scene.camera;
        let view_proj = cam.projection(aspect) * cam.view();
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
            camera_pos: cam.eye.extend(1.0).to_array(),
            ambient: scene.ambient.extend(1.0).to_array(),
            counts: [c[0], c[1], c[2], used.len() as u32],
            view_params: [cam.far, 0.0, 0.0, 0.0],
            lights,
            shadow: match shadow {
                Some((ShadowProjection::Map(v), st)) => ShadowGpu::new(v, st),
                Some((ShadowProjection::Cube(p), st)) => ShadowGpu::cube(p, st),
                None => bytemuck::Zeroable::zeroed(),
            },
            point_faces: match shadow {
                Some((ShadowProjection::Cube(p), _)) => p.faces.map(|m| m.to_cols_array_2d()),
                _ => [[[0.0; 4]; 4]; 6],
            },
        }
    }
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    model: [[f32; 4]; 4],
    material: u32,
    handedness: f32,
}

/// What the lighting pass writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ViewMode {
    /// Shaded (the default).
    #[default]
    Lit,
    /// Raw visibility of the first shadow-casting light, linear 0..1, background black.
    Shadow,
    /// World-space normals, n / 2 + 1/2.
    Normal,
    /// Distance to the camera over the far plane, linear.
    Depth,
    /// The first shadow-casting light's shadow map (stored depth, linear grayscale).
    ShadowMap,
}

/// How the forward pipelines are specialised.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForwardOptions {
    /// Directional, point and spot lights (see [`light_counts`]).
    pub light_counts: [u32; 3],
    /// Shadow settings, the index in the kind-sorted light array of the shadowed light, and
    /// whether it is a point light (a cube map).
    pub shadow: Option<(super::shadow::ShadowSettings, u32, bool)>,
    /// Debug view.
    pub view: ViewMode,
}

impl ForwardOptions {
    /// Options for `scene`: its light counts, and shadows (if `settings` is given and the scene
    /// has a shadow-casting directional or spot light among the first [`MAX_LIGHTS`]).
    pub fn for_scene(scene: &Scene, settings: Option<super::shadow::ShadowSettings>, view: ViewMode) -> Self {
        let shadow = settings.and_then(|st| {
            let first = shadowed_light(scene)?;
            let cube = matches!(scene.lights[first], Light::Point { .. });
            Some((st, sorted_index(&scene.lights, first)? as u32, cube))
        });
        Self {
            light_counts: light_counts(&scene.lights),
            shadow,
            view,
        }
    }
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

fn sorted_index(lights: &[Light], i: usize) -> Option<usize> {
    let used = &lights[..lights.len().min(MAX_LIGHTS)];
    let mut order: Vec<usize> = (0..used.len()).collect();
    order.sort_by_key(|&k| light_kind(&used[k]));
    order.iter().position(|&k| k == i)
}

/// The forward pass's pipelines: opaque and blended, each with and without texture lookups,
/// specialised for a number of lights of each kind, the shadow filter and the view.
pub struct ForwardPass {
    /// Indexed by `blend as usize * 2 + textured as usize`.
    pipelines: [Pipeline; 4],
    options: ForwardOptions,
    shadow_samplers: Option<(Sampler, Sampler)>,
}

/// Directional, point and spot lights among the first [`MAX_LIGHTS`] of `lights`.
pub fn light_counts(lights: &[Light]) -> [u32; 3] {
    let mut c = [0u32; 3];
    for l in lights.iter().take(MAX_LIGHTS) {
        c[light_kind(l)] += 1;
    }
    c
}

fn light_kind(l: &Light) -> usize {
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

impl ForwardPass {
    /// Creates the pipelines for `options`.
    pub fn new(ctx: &Context, options: ForwardOptions) -> Result<Self> {
        use super::shadow::{BiasMode, Filter};
        let all = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let frag = vk::ShaderStageFlags::FRAGMENT;
        let bindings = [
            Binding {
                binding: 0,
                kind: BindingKind::UniformBuffer,
                stages: all,
            },
            Binding {
                binding: 1,
                kind: BindingKind::StorageBuffer,
                stages: all,
            },
            Binding {
                binding: 2,
                kind: BindingKind::Texture,
                stages: frag,
            },
            Binding {
                binding: 3,
                kind: BindingKind::Texture,
                stages: frag,
            },
            Binding {
                binding: 4,
                kind: BindingKind::Texture,
                stages: frag,
            },
            Binding {
                binding: 5,
                kind: BindingKind::Texture,
                stages: frag,
            },
            Binding {
                binding: 6,
                kind: BindingKind::Texture,
                stages: frag,
            },
            Binding {
                binding: 7,
                kind: BindingKind::Texture,
                stages: frag,
            },
        ];
        let shadows = options.shadow.is_some();
        let cube = matches!(options.shadow, Some((_, _, true)));
        let (filter, kernel, bias, shadow_light) = match options.shadow {
            Some((st, index, _)) => {
                let (f, k) = match st.filter {
                    Filter::Nearest => (0, 1),
                    Filter::Hardware2x2 => (1, 1),
                    Filter::Pcf(n) => (2, n.clamp(1, 15)),
                    Filter::Poisson { taps, .. } => (3, taps.clamp(1, 32)),
                    Filter::Pcss { .. } => (4, 32),
                };
                let b = match st.bias {
                    BiasMode::None => 0,
                    BiasMode::Hardware { .. } => 1,
                    BiasMode::NormalOffset { .. } => 2,
                    BiasMode::Auto => 3,
                };
                (f, k, b, index as i32)
            }
            None => (1, 1, 0, -1),
        };
        let view = match options.view {
            ViewMode::Lit => 0u32,
            ViewMode::Shadow => 1,
            ViewMode::Normal => 2,
            ViewMode::Depth => 3,
            ViewMode::ShadowMap => 0,
        };
        let [nd, np, ns] = options.light_counts;
        let constants = [nd, np, ns, filter, kernel, bias, view, shadow_light as u32];
        let make = |name: &str, blend: Blend, textured: bool| {
            let fs = match (textured, shadows, cube) {
                (true, false, _) => &shaders::FORWARD_FRAG,
                (false, false, _) => &shaders::FORWARD_FRAG_PLAIN,
                (true, true, false) => &shaders::FORWARD_FRAG_SHADOW,
                (false, true, false) => &shaders::FORWARD_FRAG_PLAIN_SHADOW,
                (true, true, true) => &shaders::FORWARD_FRAG_CUBE,
                (false, true, true) => &shaders::FORWARD_FRAG_PLAIN_CUBE,
            };
            let mut d = GraphicsPipelineDesc::new(name, &shaders::FORWARD_VERT, Some(fs));
            d.vertex_stride = std::mem::size_of::<Vertex>() as u32;
            d.attributes = &VERTEX_ATTRIBUTES;
            d.color_formats = &[HDR_FORMAT];
            let blends = [blend];
            d.blend = &blends;
            d.depth_format = Some(DEPTH_FORMAT);
            d.depth_write = blend == Blend::Off;
            d.depth_compare = vk::CompareOp::LESS_OR_EQUAL;
            d.dynamic_cull = true;
            d.push_constant_size = std::mem::size_of::<Push>() as u32;
            d.bindings = match (shadows, cube) {
                (false, _) => &bindings[..6],
                (true, false) => &bindings[..],
                (true, true) => &bindings[..7],
            };
            d.fragment_constants = &constants;
            ctx.create_graphics_pipeline(&d)
        };
        Ok(Self {
            pipelines: [
                make("forward opaque", Blend::Off, false)?,
                make("forward opaque textured", Blend::Off, true)?,
                make("forward blend", Blend::Alpha, false)?,
                make("forward blend textured", Blend::Alpha, true)?,
            ],
            options,
            shadow_samplers: match options.shadow {
                Some((st, _, cube)) => {
                    // Cubes filter with the sampler alone: nearest, or the 2x2 comparison.
                    let linear =
                        matches!(st.filter, Filter::Hardware2x2) || (cube && st.filter != Filter::Nearest);
                    let filter = if linear {
                        vk::Filter::LINEAR
                    } else {
                        vk::Filter::NEAREST
                    };
                    let cmp = SamplerDesc {
                        filter,
                        mipmap: vk::SamplerMipmapMode::NEAREST,
                        address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
                        compare: Some(vk::CompareOp::LESS_OR_EQUAL),
                        max_lod: Some(0.0),
                        ..Default::default()
                    };
                    let raw = SamplerDesc {
                        filter: vk::Filter::NEAREST,
                        compare: None,
                        ..cmp
                    };
                    Some((
                        ctx.create_sampler("shadow compare", &cmp)?,
                        ctx.create_sampler("shadow depth", &raw)?,
                    ))
                }
                None => None,
            },
        })
    }

    /// The options the pipelines were specialised for.
    pub fn options(&self) -> ForwardOptions {
        self.options
    }

    /// Declares the pass: clears a transient HDR image and depth buffer of `extent`, draws every
    /// object of `scene`. `uniforms` holds this frame's [`FrameUniforms`], written by the host;
    /// `shadow` is the shadowed light's map (read in the fragment shader) when shadows are on.
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        uniforms: &'a Buffer,
        extent: vk::Extent2D,
        shadow: Option<ImageHandle>,
    ) -> ImageHandle {
        let hdr = g.create_image("hdr", GraphImageDesc::d2(HDR_FORMAT, extent.width, extent.height));
        let depth = g.create_image(
            "depth",
            GraphImageDesc::d2(DEPTH_FORMAT, extent.width, extent.height),
        );
        let ubo = g.import_buffer("frame uniforms", uniforms, Some(Access::HostWrite));
        let mut p = g.add_pass("forward", PassKind::Raster);
        p.read_buffer(ubo, Access::UniformRead);
        let shadow = shadow.filter(|_| self.shadow_samplers.is_some());
        if let Some(s) = shadow {
            p.read(s, Access::FragmentSampled);
        }
        let sky = if self.options.view == ViewMode::Lit {
            [0.45, 0.55, 0.7, 1.0]
        } else {
            [0.0, 0.0, 0.0, 1.0]
        };
        let hdr = p.color(hdr, Load::Clear(sky));
        p.depth(depth, Load::Clear(1.0));
        let counts = light_counts(&scene.lights);
        if counts != self.options.light_counts {
            log::warn!(
                "forward: pipelines specialised for {:?} lights, the scene has {counts:?}; extra lights are ignored",
                self.options.light_counts
            );
        }
        p.record(move |ctx| {
            let shadow_view = match shadow {
                Some(h) => Some(ctx.image(h)?.view()),
                None => None,
            };
            let view = scene.camera.view();
            // Opaque and masked first (grouped by pipeline), then blended back to front.
            let mut order: Vec<(bool, usize, f32, usize)> = scene
                .objects
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    let m = &scene.materials[o.material];
                    let blend = m.alpha_mode == AlphaMode::Blend;
                    let textured = m.base_color_texture.is_some()
                        || m.normal_texture.is_some()
                        || m.occlusion_texture.is_some()
                        || m.emissive_texture.is_some();
                    let center = o.transform.transform_point3(Vec3::ZERO);
                    let z = view.transform_point3(center).z;
                    (blend, usize::from(blend) * 2 + usize::from(textured), z, i)
                })
                .collect();
            order.sort_by(|a, b| {
                a.0.cmp(&b.0)
                    .then(if a.0 { a.2.total_cmp(&b.2) } else { a.1.cmp(&b.1) })
            });
            let cmd = &mut *ctx.cmd;
            let mut bound: Option<usize> = None;
            for (_, which, _, i) in order {
                let o = &scene.objects[i];
                let pipeline = &self.pipelines[which];
                if bound != Some(which) {
                    cmd.bind_pipeline(pipeline);
                    cmd.bind_vertex_buffer(&gpu.vertices, 0);
                    cmd.bind_index_buffer_u32(&gpu.indices, 0);
                    bound = Some(which);
                }
                let mat = &scene.materials[o.material];
                let b = &gpu.bindings[o.material];
                let tex = |k: usize| {
                    Descriptor::Texture(
                        gpu.textures[b[k].texture].view(),
                        &gpu.samplers[b[k].sampler],
                        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    )
                };
                let mut descriptors = vec![
                    (
                        0,
                        Descriptor::Uniform(uniforms, 0, std::mem::size_of::<FrameUniforms>() as u64),
                    ),
                    (1, Descriptor::Storage(&gpu.materials, 0, vk::WHOLE_SIZE)),
                    (2, tex(0)),
                    (3, tex(1)),
                    (4, tex(2)),
                    (5, tex(3)),
                ];
                if let (Some(v), Some((cmp, raw))) = (shadow_view, &self.shadow_samplers) {
                    let layout = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
                    descriptors.push((6, Descriptor::Texture(v, cmp, layout)));
                    if !matches!(self.options.shadow, Some((_, _, true))) {
                        descriptors.push((7, Descriptor::Texture(v, raw, layout)));
                    }
                }
                cmd.push_descriptors(pipeline, &descriptors);
                let mirrored = o.transform.determinant() < 0.0;
                cmd.set_cull_mode(if mat.double_sided {
                    vk::CullModeFlags::NONE
                } else {
                    vk::CullModeFlags::BACK
                });
                cmd.set_front_face(if mirrored {
                    vk::FrontFace::CLOCKWISE
                } else {
                    vk::FrontFace::COUNTER_CLOCKWISE
                });
                let push = Push {
                    model: o.transform.to_cols_array_2d(),
                    material: o.material as u32,
                    handedness: if mirrored { -1.0 } else { 1.0 },
                };
                cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
                let r = gpu.ranges[o.mesh];
                cmd.draw_indexed(r.index_count, 1, r.first_index, r.base_vertex, 0);
            }
            Ok(())
        });
        hdr
    }
}
