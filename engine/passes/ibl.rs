//! Image-based lighting: the environment as a light for every lit material.
//!
//! An [`EnvironmentLighting`] turns an environment cube ([`Environment`]: the procedural sky, an
//! HDR file, six faces) into what the lighting shader reads (`shaders/include/environment.glsl`),
//! by three compute passes in the render graph, each writing a cached graph image that is filled
//! once and then only read (a static environment is filtered on the first frame that lights with
//! it, never again):
//! - **prefiltered specular** (`ibl_prefilter.comp`): a cube of `face_size`² faces whose mip m
//!   holds the environment convolved with the GGX lobe of perceptual roughness
//!   m / (mips − 1) (mips down to 4² faces), by GGX importance sampling with filtered importance
//!   sampling (Křivánek and Colbert 2008); mip 0 is the environment itself;
//! - **diffuse irradiance** (`ibl_sh.comp`): nine spherical-harmonic coefficients, evaluated per
//!   pixel (an irradiance cube would cost a cube fetch instead of nine texel fetches and has
//!   no band limit to ring, but nine numbers are exact for the cosine lobe's low frequencies
//!   that irradiance keeps: Ramamoorthi and Hanrahan 2001 bound its error at about 3% on average
//!   for natural lighting, and `tests/ibl.rs` measures it here);
//! - **the DFG table** (`ibl_dfg.comp`): the split sum's view-dependent terms (A, B, C) on a
//!   64 × 64 grid of n·v and roughness, for the lobes' albedo F0 A + F90 B, the
//!   multiple-scattering energy compensation, and the diffuse weight.
//!
//! The roughness → mip mapping is linear: lod = roughness × (mips − 1). Radiance is the
//! environment's texel value (times the intensity it was built with).
//!
//! The CPU truth for every term is [`crate::reference::ibl`].
#![forbid(unsafe_code)]

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use ash::vk;

use super::mirror::Environment;
use crate::error::{Error, Result};
use crate::graph::{Fresh, GraphImageDesc, ImageHandle, PassKind, RenderGraph};
use crate::shaders;
use crate::vk::{reflected_bindings, Access, ComputePipelineDesc, Context, Descriptor, Pipeline, Sampler, SamplerDesc};

/// The quality knobs of image-based lighting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IblSettings {
    /// GGX importance samples per prefiltered texel (default 64).
    pub samples: u32,
    /// Face size of the prefiltered specular cube, a power of two in 8..=1024 (default 128;
    /// at most the environment's own face size).
    pub face_size: u32,
    /// Multiple-scattering energy compensation of the specular lobes (default on; off: the
    /// glTF specification's single-scattering BRDF exactly).
    pub energy_compensation: bool,
}

impl Default for IblSettings {
    fn default() -> Self {
        Self {
            samples: 64,
            face_size: 128,
            energy_compensation: true,
        }
    }
}

impl IblSettings {
    /// The settings' own errors (a sample count of 0 or above 65536, a face size that is not a
    /// power of two in 8..=1024).
    pub fn validate(&self) -> Result<()> {
        if !(1..=65_536).contains(&self.samples) {
            return Err(Error::Invalid(format!(
                "image-based lighting: {} samples per texel; give 1..=65536",
                self.samples
            )));
        }
        if !self.face_size.is_power_of_two() || !(8..=1024).contains(&self.face_size) {
            return Err(Error::Invalid(format!(
                "image-based lighting: face size {} is not a power of two in 8..=1024",
                self.face_size
            )));
        }
        Ok(())
    }
}

/// The images the lighting reads, in this frame's graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IblImages {
    /// The prefiltered specular cube (RGBA16F, one mip per roughness).
    pub specular: ImageHandle,
    /// The DFG table (RGBA16F, 64 × 64: A, B, C).
    pub dfg: ImageHandle,
    /// The irradiance's nine spherical-harmonic coefficients (RGBA32F, 9 × 1, cosine-convolved).
    pub sh: ImageHandle,
}

/// Side of the DFG table.
pub const DFG_SIZE: u32 = 64;
/// Hammersley samples per DFG texel.
pub const DFG_SAMPLES: u32 = 1024;
/// The largest face the irradiance projection reads (the environment's mip of at most this size).
pub const SH_FACE: u32 = 32;
/// The smallest face of the prefiltered cube's mip chain.
pub const MIN_FACE: u32 = 4;

/// The filtered images' format (colour).
pub const IBL_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
/// The irradiance coefficients' format.
pub const SH_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct PrefilterPush {
    size: u32,
    samples: u32,
    roughness: f32,
    source_lod: f32,
    source_texel_solid_angle: f32,
    source_max_lod: f32,
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct ShPush {
    size: u32,
    lod: f32,
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct DfgPush {
    size: u32,
    samples: u32,
}

crate::shader_layout::assert_glsl_layout!(shaders::IBL_PREFILTER_COMP.structs, "Push" => PrefilterPush {
    size, samples, roughness, source_lod, source_texel_solid_angle, source_max_lod
});
crate::shader_layout::assert_glsl_layout!(shaders::IBL_SH_COMP.structs, "Push" => ShPush { size, lod });
crate::shader_layout::assert_glsl_layout!(shaders::IBL_DFG_COMP.structs, "Push" => DfgPush { size, samples });

/// The mips of a prefiltered cube of `face`² faces: down to [`MIN_FACE`]² (at least one).
pub fn prefiltered_mips(face: u32) -> u32 {
    let mut mips = 1;
    while (face >> mips) >= MIN_FACE {
        mips += 1;
    }
    mips
}

/// The perceptual roughness mip `mip` of a chain of `mips` is filtered for.
pub fn mip_roughness(mip: u32, mips: u32) -> f32 {
    if mips <= 1 {
        0.0
    } else {
        mip as f32 / (mips - 1) as f32
    }
}

static NEXT_KEY: AtomicU64 = AtomicU64::new(0);

/// One environment made into light: its source cube, the three filters' pipelines and the
/// cached images they fill (keyed per instance, so two environments never share them).
pub struct EnvironmentLighting {
    source: Environment,
    settings: IblSettings,
    prefilter: Arc<Pipeline>,
    sh: Arc<Pipeline>,
    dfg: Arc<Pipeline>,
    sampler: Arc<Sampler>,
    key: u64,
    face: u32,
    mips: u32,
}

impl EnvironmentLighting {
    /// The pipelines for lighting with `source` under `settings`.
    pub fn new(ctx: &Context, source: Environment, settings: IblSettings) -> Result<Self> {
        settings.validate()?;
        let usage = vk::FormatFeatureFlags::STORAGE_IMAGE | vk::FormatFeatureFlags::SAMPLED_IMAGE;
        for format in [IBL_FORMAT, SH_FORMAT] {
            if !ctx.format_supports(format, usage) {
                return Err(Error::Unsupported(format!(
                    "image-based lighting: the device cannot store to and sample {format:?} images"
                )));
            }
        }
        let compute = |name: &str, shader: &'static shaders::ShaderModule, push: usize| {
            let bindings = reflected_bindings(&[(shader, vk::ShaderStageFlags::COMPUTE)])?;
            ctx.compute_pipeline(&ComputePipelineDesc {
                name,
                shader,
                push_constant_size: push as u32,
                bindings: &bindings,
            })
        };
        let source_face = source.image().extent().width;
        let face = settings.face_size.min(source_face.next_power_of_two()).max(8);
        Ok(Self {
            prefilter: compute(
                "ibl prefilter",
                &shaders::IBL_PREFILTER_COMP,
                std::mem::size_of::<PrefilterPush>(),
            )?,
            sh: compute("ibl irradiance", &shaders::IBL_SH_COMP, std::mem::size_of::<ShPush>())?,
            dfg: compute("ibl dfg", &shaders::IBL_DFG_COMP, std::mem::size_of::<DfgPush>())?,
            sampler: ctx.sampler("ibl", &Self::sampler_desc())?,
            key: NEXT_KEY.fetch_add(1, Ordering::Relaxed),
            face,
            mips: prefiltered_mips(face),
            source,
            settings,
        })
    }

    /// The sampler the filters read the environment with, and the lighting reads the filtered
    /// images with (trilinear, clamped).
    pub fn sampler_desc() -> SamplerDesc {
        SamplerDesc {
            filter: vk::Filter::LINEAR,
            mipmap: vk::SamplerMipmapMode::LINEAR,
            address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
            ..Default::default()
        }
    }

    /// The settings.
    pub fn settings(&self) -> IblSettings {
        self.settings
    }

    /// The environment it lights with.
    pub fn environment(&self) -> &Environment {
        &self.source
    }

    /// Face size and mip count of the prefiltered cube.
    pub fn prefiltered_shape(&self) -> (u32, u32) {
        (self.face, self.mips)
    }

    /// Declares the filtered images, and the passes that fill the ones not filled yet.
    pub fn add<'a>(&'a self, g: &mut RenderGraph<'_, 'a>) -> IblImages {
        let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::STORAGE;
        let k = self.key;
        let (specular, spec_fresh) = g.cached_image(
            &format!("ibl specular {k}"),
            GraphImageDesc {
                format: IBL_FORMAT,
                extent: vk::Extent2D {
                    width: self.face,
                    height: self.face,
                },
                layers: 6,
                mips: self.mips,
                cube: true,
            },
            usage,
        );
        let (sh, sh_fresh) = g.cached_image(&format!("ibl sh {k}"), GraphImageDesc::d2(SH_FORMAT, 9, 1), usage);
        let (dfg, dfg_fresh) = g.cached_image(
            &format!("ibl dfg {k}"),
            GraphImageDesc::d2(IBL_FORMAT, DFG_SIZE, DFG_SIZE),
            usage,
        );
        let source = (spec_fresh == Fresh::Yes || sh_fresh == Fresh::Yes)
            .then(|| g.import_image("environment", self.source.image(), Some(Access::FragmentSampled)));
        let specular = match source {
            Some(src) if spec_fresh == Fresh::Yes => self.add_prefilter(g, src, specular),
            _ => specular,
        };
        let sh = match source {
            Some(src) if sh_fresh == Fresh::Yes => self.add_irradiance(g, src, sh),
            _ => sh,
        };
        let dfg = if dfg_fresh == Fresh::Yes {
            self.add_dfg(g, dfg)
        } else {
            dfg
        };
        IblImages { specular, dfg, sh }
    }

    fn source_shape(&self) -> (u32, u32) {
        let d = self.source.image().desc();
        (d.extent.width, d.mips)
    }

    fn add_prefilter<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, src: ImageHandle, dst: ImageHandle) -> ImageHandle {
        let mut p = g.add_pass("ibl prefilter", PassKind::Compute);
        p.read(src, Access::ComputeSampled);
        let out = p.write(dst, Access::ComputeStorageWrite);
        let (source_face, source_mips) = self.source_shape();
        let (face, mips, samples) = (self.face, self.mips, self.settings.samples);
        let (pipeline, sampler) = (&self.prefilter, &self.sampler);
        p.record(move |ctx| {
            let src = ctx.image(src)?.view();
            let target = ctx.image(out)?;
            ctx.cmd.bind_pipeline(pipeline);
            for mip in 0..mips {
                let size = (face >> mip).max(1);
                ctx.cmd.push_descriptors(
                    pipeline,
                    &[
                        (0, Descriptor::Texture(src, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)),
                        (1, Descriptor::StorageImage(target.mip_view(mip))),
                    ],
                );
                let push = PrefilterPush {
                    size,
                    samples: if mip == 0 { 0 } else { samples },
                    roughness: mip_roughness(mip, mips),
                    source_lod: (source_face as f32 / size as f32).log2().max(0.0),
                    source_texel_solid_angle: 4.0 * std::f32::consts::PI / (6.0 * (source_face * source_face) as f32),
                    source_max_lod: (source_mips - 1) as f32,
                };
                ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
                ctx.cmd.dispatch(size.div_ceil(8), size.div_ceil(8), 6);
            }
            Ok(())
        });
        out
    }

    fn add_irradiance<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, src: ImageHandle, dst: ImageHandle) -> ImageHandle {
        let mut p = g.add_pass("ibl irradiance", PassKind::Compute);
        p.read(src, Access::ComputeSampled);
        let out = p.write(dst, Access::ComputeStorageWrite);
        let (source_face, source_mips) = self.source_shape();
        let mut lod = 0;
        while (source_face >> lod) > SH_FACE && lod + 1 < source_mips {
            lod += 1;
        }
        let push = ShPush {
            size: (source_face >> lod).max(1),
            lod: lod as f32,
        };
        let (pipeline, sampler) = (&self.sh, &self.sampler);
        p.record(move |ctx| {
            let src = ctx.image(src)?.view();
            let target = ctx.image(out)?.view();
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.push_descriptors(
                pipeline,
                &[
                    (0, Descriptor::Texture(src, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)),
                    (1, Descriptor::StorageImage(target)),
                ],
            );
            ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
            ctx.cmd.dispatch(1, 1, 1);
            Ok(())
        });
        out
    }

    fn add_dfg<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, dst: ImageHandle) -> ImageHandle {
        let mut p = g.add_pass("ibl dfg", PassKind::Compute);
        let out = p.write(dst, Access::ComputeStorageWrite);
        let pipeline = &self.dfg;
        p.record(move |ctx| {
            let target = ctx.image(out)?.view();
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.push_descriptors(pipeline, &[(0, Descriptor::StorageImage(target))]);
            let push = DfgPush {
                size: DFG_SIZE,
                samples: DFG_SAMPLES,
            };
            ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
            ctx.cmd.dispatch(DFG_SIZE.div_ceil(8), DFG_SIZE.div_ceil(8), 1);
            Ok(())
        });
        out
    }
}
