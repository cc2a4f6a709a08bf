//! Equirectangular radiance (an HDR file's longitude–latitude image) to an environment cube on
//! the GPU: one compute pass writes mip 0 of the RGBA16F cube (`shaders/equirect_to_cube.comp`,
//! bilinear, the mapping of [`super::mirror::equirect_radiance`]), then the mip chain is blitted, in a graph of
//! its own run once. [`Environment::from_equirect_linear`] is the same conversion on the CPU
//! (the truth `tests/ibl.rs` compares this one with).
#![forbid(unsafe_code)]

use ash::vk;

use super::mirror::{f32_to_f16, Environment, LinearImage};
use crate::error::{Error, Result};
use crate::frame::FrameDriver;
use crate::graph::PassKind;
use crate::shaders;
use crate::vk::{mip_count, reflected_bindings, Access, ComputePipelineDesc, Context, Descriptor, ImageDesc};

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    size: u32,
}

crate::shader_layout::assert_glsl_layout!(shaders::EQUIRECT_TO_CUBE_COMP.structs, "Push" => Push { size });

/// The largest radiance a half float holds; brighter pixels are clamped to it.
const HALF_MAX: f32 = 65504.0;

/// `image` (linear radiance, twice as wide as high) times `intensity` as an environment cube of
/// `size`² faces with a full mip chain, converted on the GPU. Radiance beyond half floats is
/// clamped with a warning; NaN, infinite or negative pixels are refused ([`LinearImage::check`]).
pub fn environment_from_equirect(
    ctx: &Context,
    image: &LinearImage,
    size: u32,
    intensity: f32,
) -> Result<Environment> {
    image.check()?;
    if size == 0 || size > 4096 {
        return Err(Error::Invalid(format!(
            "environment `{}`: face size {size} not in 1..=4096",
            image.name
        )));
    }
    if !(intensity.is_finite() && intensity >= 0.0) {
        return Err(Error::Invalid(format!(
            "environment `{}`: intensity {intensity} must be finite and non-negative",
            image.name
        )));
    }
    let format = vk::Format::R16G16B16A16_SFLOAT;
    let features = vk::FormatFeatureFlags::STORAGE_IMAGE | vk::FormatFeatureFlags::SAMPLED_IMAGE;
    if !ctx.format_supports(format, features) {
        return Err(Error::Unsupported(format!(
            "environment `{}`: the device cannot store to and sample {format:?} images",
            image.name
        )));
    }
    // The intensity applies before the half-float clamp, so a dimmed sun keeps its light.
    let mut clamped = 0usize;
    let mut texels = Vec::with_capacity(image.rgb.len() / 3 * 8);
    for p in image.rgb.chunks_exact(3) {
        let c = [p[0] * intensity, p[1] * intensity, p[2] * intensity];
        if c.iter().any(|&v| v > HALF_MAX) {
            clamped += 1;
        }
        for v in [c[0], c[1], c[2], 1.0] {
            texels.extend_from_slice(&f32_to_f16(v.min(HALF_MAX)).to_le_bytes());
        }
    }
    if clamped > 0 {
        log::warn!(
            "environment `{}`: {clamped} pixel(s) brighter than {HALF_MAX} (the half-float cube's largest value) clamped to it; their light is lower than the file's",
            image.name
        );
    }
    let source = ctx.upload_texture_levels(
        &format!("{} (equirectangular)", image.name),
        image.width,
        image.height,
        format,
        &[&texels],
        false,
    )?;
    let cube = ctx.create_image(&ImageDesc {
        name: image.name.clone(),
        format,
        extent: vk::Extent2D {
            width: size,
            height: size,
        },
        layers: 6,
        mips: mip_count(size, size),
        usage: vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::TRANSFER_SRC
            | vk::ImageUsageFlags::TRANSFER_DST,
        cube: true,
        samples: 1,
    })?;
    let shader = &shaders::EQUIRECT_TO_CUBE_COMP;
    let bindings = reflected_bindings(&[(shader, vk::ShaderStageFlags::COMPUTE)])?;
    let pipeline = ctx.compute_pipeline(&ComputePipelineDesc {
        name: "equirect to cube",
        shader,
        push_constant_size: std::mem::size_of::<Push>() as u32,
        bindings: &bindings,
    })?;
    let sampler = ctx.sampler("equirect", &crate::view::environment_sampler())?;
    let mut driver = FrameDriver::with_timed_passes(ctx, 1, 4)?;
    driver.frame(|_, g| {
        let src = g.import_image("equirect", &source, Some(Access::FragmentSampled));
        let dst = g.import_image("environment", &cube, None);
        let mut p = g.add_pass("equirect to cube", PassKind::Compute);
        p.read(src, Access::ComputeSampled);
        let out = p.write(dst, Access::ComputeStorageWrite);
        let (pipeline, sampler) = (&pipeline, &sampler);
        p.record(move |ctx| {
            let view = ctx.image(src)?.view();
            let target = ctx.image(out)?.mip_view(0);
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.push_descriptors(
                pipeline,
                &[
                    (
                        0,
                        Descriptor::Texture(view, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
                    ),
                    (1, Descriptor::StorageImage(target)),
                ],
            );
            ctx.cmd
                .push_constants(pipeline, bytemuck::bytes_of(&Push { size }));
            ctx.cmd.dispatch(size.div_ceil(8), size.div_ceil(8), 6);
            Ok(())
        });
        let mut m = g.add_pass("environment mips", PassKind::Transfer);
        let out = m.write(out, Access::TransferDst);
        m.record(move |ctx| {
            crate::vk::record_mip_chain(ctx.cmd, ctx.image(out)?);
            Ok(())
        });
        // Where every later import of an environment expects it.
        g.export(out, Access::FragmentSampled);
        Ok(())
    })?;
    driver.finish()?;
    Ok(Environment::from_image(cube))
}
