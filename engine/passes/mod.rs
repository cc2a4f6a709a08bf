//! One module per technique, each adding its passes to a [`crate::graph::RenderGraph`].
#![forbid(unsafe_code)]

pub mod accumulate;
pub mod cube_capture;
pub mod forward;
pub mod lit;
pub mod material;
pub mod mirror;
pub mod present;
pub mod readback;
pub mod reflect;
pub mod shadow;
pub mod tonemap;
pub mod vignette;

use std::sync::Arc;

use ash::vk;

use crate::error::Result;
use crate::shaders::ShaderModule;
use crate::vk::{
    Binding, BindingKind, Blend, Cmd, Context, Descriptor, GraphicsPipelineDesc, Pipeline, Sampler,
    SamplerDesc,
};

/// A full-screen pass's pipeline: `fullscreen.vert`, fragment shader `fs` writing `format` with
/// `blend`, `push` bytes of push constants, and (when `textured`) one texture at binding 0.
pub(crate) fn fullscreen_pipeline(
    ctx: &Context,
    name: &str,
    fs: &'static ShaderModule,
    format: vk::Format,
    blend: Blend,
    push: u32,
    textured: bool,
) -> Result<Arc<Pipeline>> {
    let bindings = [Binding {
        binding: 0,
        kind: BindingKind::Texture,
        stages: vk::ShaderStageFlags::FRAGMENT,
    }];
    let mut d = GraphicsPipelineDesc::new(name, &crate::shaders::FULLSCREEN_VERT, Some(fs));
    let formats = [format];
    d.color_formats = &formats;
    let blends = [blend];
    d.blend = &blends;
    d.depth_test = false;
    d.depth_write = false;
    d.cull = vk::CullModeFlags::NONE;
    d.push_constant_size = push;
    d.bindings = if textured { &bindings } else { &[] };
    ctx.graphics_pipeline(&d)
}

/// A nearest, clamp-to-edge sampler for texel-exact full-screen reads.
pub(crate) fn nearest_sampler(ctx: &Context, name: &str) -> Result<Sampler> {
    ctx.create_sampler(
        name,
        &SamplerDesc {
            filter: vk::Filter::NEAREST,
            mipmap: vk::SamplerMipmapMode::NEAREST,
            address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
            ..Default::default()
        },
    )
}

/// Records a full-screen triangle with `pipeline`: binding 0 samples `view` (when given), and
/// `params` are the four push-constant floats (when the pipeline has them).
pub(crate) fn draw_fullscreen(
    cmd: &mut Cmd<'_>,
    pipeline: &Pipeline,
    view: Option<vk::ImageView>,
    sampler: &Sampler,
    params: Option<[f32; 4]>,
) {
    cmd.bind_pipeline(pipeline);
    if let Some(view) = view {
        cmd.push_descriptors(
            pipeline,
            &[(
                0,
                Descriptor::Texture(view, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
            )],
        );
    }
    if let Some(p) = params {
        cmd.push_constants(pipeline, bytemuck::cast_slice(&p));
    }
    cmd.draw(3, 1, 0, 0);
}
