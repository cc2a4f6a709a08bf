//! Forward Blinn-Phong shading of a scene under its first directional light, into an HDR target
//! with a depth buffer. Both images are transient: a frame that does not read the result culls
//! the pass and allocates neither.

use ash::vk;
use glam::{Vec3, Vec4};

use crate::error::Result;
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::{GpuScene, Light, Scene, Vertex};
use crate::shaders;
use crate::vk::{
    Access, Binding, BindingKind, Buffer, Context, Descriptor, GraphicsPipelineDesc, Pipeline,
    VertexAttribute,
};

/// HDR colour format of the lit image.
pub const HDR_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
/// Depth format.
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// Per-frame uniforms; mirrors `FrameUniforms` in `shaders/include/common.glsl` (std140).
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct FrameUniforms {
    /// Projection times view.
    pub view_proj: [[f32; 4]; 4],
    /// Eye position (xyz).
    pub camera_pos: [f32; 4],
    /// Unit vector toward the light (xyz).
    pub light_dir: [f32; 4],
    /// Light colour (rgb).
    pub light_color: [f32; 4],
    /// Ambient (rgb).
    pub ambient: [f32; 4],
}

impl FrameUniforms {
    /// Uniforms for `scene` seen at `aspect` = width / height. Without a directional light the
    /// surfaces get ambient light only.
    pub fn new(scene: &Scene, aspect: f32) -> Self {
        let cam = &scene.camera;
        let view_proj = cam.projection(aspect) * cam.view();
        let (dir, color) = scene
            .lights
            .iter()
            .map(|l| match *l {
                Light::Directional { direction, color } => (direction.normalize_or(Vec3::Y), color),
            })
            .next()
            .unwrap_or((Vec3::Y, Vec3::ZERO));
        Self {
            view_proj: view_proj.to_cols_array_2d(),
            camera_pos: cam.eye.extend(1.0).to_array(),
            light_dir: dir.extend(0.0).to_array(),
            light_color: color.extend(1.0).to_array(),
            ambient: scene.ambient.extend(1.0).to_array(),
        }
    }
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    model: [[f32; 4]; 4],
    color: [f32; 4],
    material: [f32; 4],
}

/// The forward pass's pipeline.
pub struct ForwardPass {
    pipeline: Pipeline,
}

impl ForwardPass {
    /// Creates the pipeline.
    pub fn new(ctx: &Context) -> Result<Self> {
        let attributes = [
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
        ];
        let bindings = [Binding {
            binding: 0,
            kind: BindingKind::UniformBuffer,
            stages: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
        }];
        let mut d =
            GraphicsPipelineDesc::new("forward", &shaders::FORWARD_VERT, Some(&shaders::FORWARD_FRAG));
        d.vertex_stride = std::mem::size_of::<Vertex>() as u32;
        d.attributes = &attributes;
        d.color_formats = &[HDR_FORMAT];
        d.depth_format = Some(DEPTH_FORMAT);
        d.push_constant_size = std::mem::size_of::<Push>() as u32;
        d.bindings = &bindings;
        Ok(Self {
            pipeline: ctx.create_graphics_pipeline(&d)?,
        })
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
        let pipeline = &self.pipeline;
        p.record(move |ctx| {
            let cmd = &mut *ctx.cmd;
            cmd.bind_pipeline(pipeline);
            cmd.push_descriptors(
                pipeline,
                &[(
                    0,
                    Descriptor::Uniform(uniforms, 0, std::mem::size_of::<FrameUniforms>() as u64),
                )],
            );
            cmd.bind_vertex_buffer(&gpu.vertices, 0);
            cmd.bind_index_buffer_u32(&gpu.indices, 0);
            for o in &scene.objects {
                let r = gpu.ranges[o.mesh];
                let m = &o.material;
                let push = Push {
                    model: o.transform.to_cols_array_2d(),
                    color: Vec4::from((m.color, 1.0)).to_array(),
                    material: [m.shininess, m.specular, m.checker, 0.0],
                };
                cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
                cmd.draw_indexed(r.index_count, 1, r.first_index, r.base_vertex, 0);
            }
            Ok(())
        });
        hdr
    }
}
