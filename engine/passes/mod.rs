//! One module per technique, each adding its passes to a [`crate::graph::RenderGraph`].
#![forbid(unsafe_code)]

pub mod accumulate;
pub mod compose;
pub mod cube_capture;
pub mod depth_range;
pub mod equirect;
pub mod forward;
pub mod grain;
pub mod ibl;
pub mod lit;
pub mod material;
pub mod mirror;
pub mod present;
pub mod readback;
pub mod reflect;
pub mod resolve;
pub mod shadow;
pub mod skinning;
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
pub fn fullscreen_pipeline(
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

/// A complete full-screen pass (the custom-pass kit's one call): fragment shader `fs` reads
/// `input` at binding 0 (a `sampler2D`, nearest, clamp to edge) and up to four floats of push
/// constants (`params`, when the shader declares a push block of at most 16 bytes), and writes a
/// new `format` image of `extent`, which it returns. Pipeline and sampler come from the
/// context's caches, so the caller owns nothing; a frame that does not read the output culls
/// the pass. `fs` is a built-in module or one from [`ShaderModule::from_spirv`].
#[allow(clippy::too_many_arguments)]
pub fn fullscreen_pass<'a>(
    g: &mut crate::graph::RenderGraph<'_, 'a>,
    ctx: &Context,
    name: &'static str,
    fs: &'static ShaderModule,
    input: crate::graph::ImageHandle,
    format: vk::Format,
    extent: vk::Extent2D,
    params: [f32; 4],
) -> Result<crate::graph::ImageHandle> {
    use crate::graph::{GraphImageDesc, Load, PassKind};
    use crate::vk::Access;
    let push = fs.push_constant_size;
    if push > 16 {
        return Err(crate::Error::Invalid(format!(
            "full-screen pass {name}: shader {} has a {push}-byte push block; at most 16 (a vec4)",
            fs.name
        )));
    }
    let pipeline = fullscreen_pipeline(
        ctx,
        name,
        fs,
        format,
        Blend::Off,
        if push > 0 { 16 } else { 0 },
        true,
    )?;
    let sampler = ctx.sampler(
        "full-screen nearest",
        &SamplerDesc {
            filter: vk::Filter::NEAREST,
            mipmap: vk::SamplerMipmapMode::NEAREST,
            address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
            ..Default::default()
        },
    )?;
    let out = g.create_image(name, GraphImageDesc::d2(format, extent.width, extent.height));
    let mut p = g.add_pass(name, PassKind::Raster);
    p.read(input, Access::FragmentSampled);
    let out = p.color(out, Load::DontCare);
    p.record(move |c| {
        let view = c.image(input)?.view();
        draw_fullscreen(
            c.cmd,
            &pipeline,
            Some(view),
            &sampler,
            (push > 0).then_some(params),
        );
        Ok(())
    });
    Ok(out)
}

/// A nearest, clamp-to-edge sampler for texel-exact full-screen reads.
pub fn nearest_sampler(ctx: &Context, name: &str) -> Result<Sampler> {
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
pub fn draw_fullscreen(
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
