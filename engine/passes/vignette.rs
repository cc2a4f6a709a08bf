//! Natural vignetting, a full-screen technique on the linear image: each pixel is scaled by
//! cos⁴θ, θ its angle off the camera's axis (the cosine-fourth law of an ideal lens), blended
//! toward 1 by `strength`. Written as a graph function: its pipeline and sampler come from the
//! context's caches, so it owns nothing and a frame that does not read its output culls it.
#![forbid(unsafe_code)]

use ash::vk;

use crate::error::Result;
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::Camera;
use crate::shaders;
use crate::view::HDR_FORMAT;
use crate::vk::{
    Access, Binding, BindingKind, Blend, Context, Descriptor, GraphicsPipelineDesc, SamplerDesc,
};

/// What the vignette reads.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'c> {
    /// The linear image ([`HDR_FORMAT`]).
    pub hdr: ImageHandle,
    /// Its size.
    pub extent: vk::Extent2D,
    /// The camera it was seen through (its field of view sets θ).
    pub camera: &'c Camera,
    /// 0: none, 1: the full cos⁴ law.
    pub strength: f32,
}

/// The vignetting factor of the pixel at normalised device coordinates `ndc` (the CPU truth
/// of the shader): `mix(1, cos⁴θ, strength)`.
pub fn factor(ndc: [f32; 2], camera: &Camera, aspect: f32, strength: f32) -> f32 {
    let ty = (camera.fov_y * 0.5).tan();
    let (x, y) = (ndc[0] * ty * aspect, ndc[1] * ty);
    let cos2 = 1.0 / (1.0 + x * x + y * y);
    1.0 + (cos2 * cos2 - 1.0) * strength
}

/// Declares the pass; returns the vignetted image (a new transient of the same size).
pub fn add<'a>(g: &mut RenderGraph<'_, 'a>, ctx: &Context, i: Inputs<'_>) -> Result<ImageHandle> {
    let bindings = [Binding {
        binding: 0,
        kind: BindingKind::Texture,
        stages: vk::ShaderStageFlags::FRAGMENT,
    }];
    let mut d = GraphicsPipelineDesc::new(
        "vignette",
        &shaders::FULLSCREEN_VERT,
        Some(&shaders::VIGNETTE_FRAG),
    );
    d.color_formats = &[HDR_FORMAT];
    d.blend = &[Blend::Off];
    d.depth_test = false;
    d.depth_write = false;
    d.cull = vk::CullModeFlags::NONE;
    d.push_constant_size = 16;
    d.bindings = &bindings;
    let pipeline = ctx.graphics_pipeline(&d)?;
    let nearest = SamplerDesc {
        filter: vk::Filter::NEAREST,
        mipmap: vk::SamplerMipmapMode::NEAREST,
        address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
        ..Default::default()
    };
    let sampler = ctx.sampler("vignette", &nearest)?;
    let aspect = i.extent.width as f32 / i.extent.height.max(1) as f32;
    let ty = (i.camera.fov_y * 0.5).tan();
    let params = [ty * aspect, ty, i.strength, 0.0];
    let out = g.create_image(
        "vignetted",
        GraphImageDesc::d2(HDR_FORMAT, i.extent.width, i.extent.height),
    );
    let mut p = g.add_pass("vignette", PassKind::Raster);
    p.read(i.hdr, Access::FragmentSampled);
    let out = p.color(out, Load::DontCare);
    let hdr = i.hdr;
    p.record(move |ctx| {
        let view = ctx.image(hdr)?.view();
        ctx.cmd.bind_pipeline(&pipeline);
        ctx.cmd.push_descriptors(
            &pipeline,
            &[(
                0,
                Descriptor::Texture(view, &sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
            )],
        );
        ctx.cmd.push_constants(&pipeline, bytemuck::cast_slice(&params));
        ctx.cmd.draw(3, 1, 0, 0);
        Ok(())
    });
    Ok(out)
}
