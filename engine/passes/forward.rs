//! Forward Blinn-Phong shading of a scene under its lights (the first [`MAX_LIGHTS`]), with
//! base-colour, normal, occlusion and emissive textures, into an HDR target with a depth buffer.
//! Opaque and alpha-tested objects draw first; blended objects follow, back to front, without
//! depth writes. Both images are transient: a frame that does not read the result culls the pass
//! and allocates neither.

use ash::vk;
use glam::Vec3;

use crate::error::Result;
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::{AlphaMode, GpuScene, Light, Scene, Vertex, MAX_LIGHTS};
use crate::shaders;
use crate::vk::{
    Access, Binding, BindingKind, Blend, Buffer, Context, Descriptor, GraphicsPipelineDesc, Pipeline,
    VertexAttribute,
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
    /// The lights.
    pub lights: [LightGpu; MAX_LIGHTS],
}

impl FrameUniforms {
    /// Uniforms for `scene` seen at `aspect` = width / height.
    pub fn new(scene: &Scene, aspect: f32) -> Self {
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
            lights,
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

/// The forward pass's pipelines: opaque and blended, each with and without texture lookups,
/// specialised for a number of lights of each kind.
pub struct ForwardPass {
    /// Indexed by `blend as usize * 2 + textured as usize`.
    pipelines: [Pipeline; 4],
    light_counts: [u32; 3],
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
    /// Creates the pipelines for `light_counts` (see [`light_counts`]) lights of each kind.
    pub fn new(ctx: &Context, light_counts: [u32; 3]) -> Result<Self> {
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
        ];
        let make = |name: &str, blend: Blend, textured: bool| {
            let fs = if textured {
                &shaders::FORWARD_FRAG
            } else {
                &shaders::FORWARD_FRAG_PLAIN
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
            d.bindings = &bindings;
            d.fragment_constants = &light_counts;
            ctx.create_graphics_pipeline(&d)
        };
        Ok(Self {
            pipelines: [
                make("forward opaque", Blend::Off, false)?,
                make("forward opaque textured", Blend::Off, true)?,
                make("forward blend", Blend::Alpha, false)?,
                make("forward blend textured", Blend::Alpha, true)?,
            ],
            light_counts,
        })
    }

    /// The light counts the pipelines were specialised for.
    pub fn light_counts(&self) -> [u32; 3] {
        self.light_counts
    }

    /// Declares the pass: clears a transient HDR image and depth buffer of `extent`, draws every
    /// object of `scene`. `uniforms` holds this frame's [`FrameUniforms`], written by the host.
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        uniforms: &'a Buffer,
        extent: vk::Extent2D,
    ) -> ImageHandle {
        let hdr = g.create_image("hdr", GraphImageDesc::d2(HDR_FORMAT, extent.width, extent.height));
        let depth = g.create_image(
            "depth",
            GraphImageDesc::d2(DEPTH_FORMAT, extent.width, extent.height),
        );
        let ubo = g.import_buffer("frame uniforms", uniforms, Some(Access::HostWrite));
        let mut p = g.add_pass("forward", PassKind::Raster);
        p.read_buffer(ubo, Access::UniformRead);
        let sky = [0.45, 0.55, 0.7, 1.0];
        let hdr = p.color(hdr, Load::Clear(sky));
        p.depth(depth, Load::Clear(1.0));
        let counts = light_counts(&scene.lights);
        if counts != self.light_counts {
            log::warn!(
                "forward: pipelines specialised for {:?} lights, the scene has {counts:?}; extra lights are ignored",
                self.light_counts
            );
        }
        p.record(move |ctx| {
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
                cmd.push_descriptors(
                    pipeline,
                    &[
                        (
                            0,
                            Descriptor::Uniform(uniforms, 0, std::mem::size_of::<FrameUniforms>() as u64),
                        ),
                        (1, Descriptor::Storage(&gpu.materials, 0, vk::WHOLE_SIZE)),
                        (2, tex(0)),
                        (3, tex(1)),
                        (4, tex(2)),
                        (5, tex(3)),
                    ],
                );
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
