//! Image-based lighting: the environment as a light for every lit material.
//!
//! An [`EnvironmentLighting`] turns an environment cube ([`Environment`]: the procedural sky, an
//! HDR file, six faces) into what the lighting shader reads (`shaders/include/environment.glsl`),
//! by three compute passes in the render graph, each writing a cached graph image that is filled
//! once and then only read (a static environment is filtered on the first frame that lights with
//! it, never again; [`IblUpdate::EveryFrame`] filters it each frame):
//! - **prefiltered specular** (`ibl_prefilter.comp`): a cube of `face_size`² faces whose mip m
//!   holds the environment convolved with the GGX lobe of perceptual roughness
//!   m / (mips − 1) (mips down to 8² faces); mip 0 is the environment itself. A mip whose lobe a
//!   small source mip resolves is convolved exactly over that mip's texels
//!   ([`convolution_source`]); the others by GGX importance sampling with filtered importance
//!   sampling (Křivánek and Colbert 2008), [`IblSettings::samples`] per texel. Importance
//!   sampling alone misses or double-counts a small very bright region (a sun) with a few
//!   samples: 20% RMSE at 256 samples under a 4° sun 10⁴ times the sky (`tests/ibl.rs`);
//! - **diffuse irradiance** (`ibl_irradiance.comp`): a 16² cube of the cosine convolution,
//!   computed by brute force over the environment's mip of at most 32² faces. Nine
//!   spherical-harmonic coefficients (Ramamoorthi and Hanrahan 2001) were measured against it:
//!   within 0.2% on average on the smooth sky, but 37% on average (up to 5× on the side away
//!   from it) under a 4° sun 10⁴ times brighter than the sky, where the band limit rings
//!   (`tests/ibl.rs`); the cube costs one filtered fetch per pixel instead of nine fetches and the
//!   basis;
//! - **the DFG table** (`ibl_dfg.comp`): the split sum's view-dependent terms (A, B, C) on a
//!   64 × 64 grid of √(n·v) and roughness (columns crowd at grazing angles, where the terms
//!   change fastest), for the lobes' albedo F0 A + F90 B, the multiple-scattering energy
//!   compensation, and the diffuse weight.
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
use crate::view::EnvironmentProbe;
use crate::vk::{reflected_bindings, Access, ComputePipelineDesc, Context, Descriptor, Pipeline, Sampler};

/// What the environment's light is filtered from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum IblSource {
    /// The renderer's static environment: the procedural sky or an HDR file.
    #[default]
    Environment,
    /// A cube captured from a point of the scene ([`EnvironmentProbe`]), filtered again whenever
    /// the capture runs (the reflection settings' update policy: on change, every frame, or k
    /// faces per frame round-robin, which refilters every frame).
    Probe(EnvironmentProbe),
}

/// The quality knobs of image-based lighting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IblSettings {
    /// GGX importance samples per texel of the importance-sampled mips (default 256: the fewest
    /// that keep every mip of roughness ≥ 0.25 within 2% of the brute-force prefiltered texel on
    /// a smooth sky, `tests/ibl.rs`; docs/ibl.md charts the rest).
    ///
    /// Default: `256`.
    pub samples: u32,
    /// Face size of the prefiltered specular cube, a power of two in 8..=1024 (default 128;
    /// at most the environment's own face size).
    ///
    /// Default: `128`.
    pub face_size: u32,
    /// Multiple-scattering energy compensation of the specular lobes, the environment's and
    /// the punctual lights' (default on; off: the glTF specification's single-scattering BRDF
    /// exactly).
    ///
    /// Default: `true`.
    pub energy_compensation: bool,
    /// When the environment is filtered again.
    ///
    /// Default: `IblUpdate::Once`.
    pub update: IblUpdate,
    /// What the light is filtered from (default: the static environment).
    ///
    /// Default: `IblSource::Environment`.
    pub source: IblSource,
}

/// When an environment's filtered images are computed again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IblUpdate {
    /// Once, on the first frame that lights with it (a static environment); the images are
    /// cached graph images from then on.
    #[default]
    Once,
    /// Every frame: the prefiltered and irradiance cubes are filtered anew (what an environment
    /// that changes every frame costs; the DFG table, which no environment changes, stays).
    EveryFrame,
}

/// Image-based lighting's quality knobs (`texmap::quality`): the prefiltered cube's face size and
/// its importance samples. The reference is 256 texels and 1024 samples.
pub const QUALITY: crate::knobs::Technique = crate::knobs::Technique {
    name: "ibl",
    knobs: &[
        crate::knobs::Knob {
            flag: "ibl-size",
            values: &["32", "64", "128"],
            reference: "256",
            passes: &["ibl"],
        },
        crate::knobs::Knob {
            flag: "ibl-samples",
            values: &["16", "64", "256"],
            reference: "1024",
            passes: &["ibl"],
        },
    ],
};

impl Default for IblSettings {
    fn default() -> Self {
        Self {
            samples: 256,
            face_size: 128,
            energy_compensation: true,
            update: IblUpdate::Once,
            source: IblSource::Environment,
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

pub use super::forward::IblImages;

/// Side of the DFG table.
pub const DFG_SIZE: u32 = 64;
/// Hammersley samples per DFG texel.
pub const DFG_SAMPLES: u32 = 16384;
/// The largest face the irradiance convolution reads (the environment's mip of at most this size).
pub const IRRADIANCE_SOURCE_FACE: u32 = 32;
/// Face size of the irradiance cube.
pub const IRRADIANCE_FACE: u32 = 32;
/// The smallest face of the prefiltered cube's mip chain.
pub const MIN_FACE: u32 = 8;

/// The filtered images' format.
pub const IBL_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct PrefilterPush {
    size: u32,
    samples: u32,
    roughness: f32,
    source_lod: f32,
    source_texel_solid_angle: f32,
    source_max_lod: f32,
    convolve_size: u32,
    convolve_lod: f32,
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct IrradiancePush {
    size: u32,
    source_size: u32,
    source_lod: f32,
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct DfgPush {
    size: u32,
    samples: u32,
}

crate::shader_layout::assert_glsl_layout!(shaders::IBL_PREFILTER_COMP.structs, "Push" => PrefilterPush {
    size, samples, roughness, source_lod, source_texel_solid_angle, source_max_lod, convolve_size,
    convolve_lod
});
crate::shader_layout::assert_glsl_layout!(shaders::IBL_IRRADIANCE_COMP.structs, "Push" => IrradiancePush {
    size, source_size, source_lod
});
crate::shader_layout::assert_glsl_layout!(shaders::IBL_DFG_COMP.structs, "Push" => DfgPush { size, samples });

/// The mips of a prefiltered cube of `face`² faces: down to [`MIN_FACE`]² (at least one).
pub fn prefiltered_mips(face: u32) -> u32 {
    let mut mips = 1;
    while (face >> mips) >= MIN_FACE {
        mips += 1;
    }
    mips
}

/// The most texel pairs (target texels × source texels) a mip is convolved over exactly;
/// mips that would need more are importance-sampled.
pub const CONVOLVE_BUDGET: u64 = 1 << 26;

/// The source mip (its level and face size) an exact convolution of mip `mip` of a `face`²
/// prefiltered cube reads, for a source of `source_face`² faces with `source_mips` mips, when the
/// convolution fits [`CONVOLVE_BUDGET`]: the smallest source mip whose texels still span at most
/// an eighth of the lobe (GGX with α = roughness², taken 2 atan α wide in l). None: importance
/// sampling.
pub fn convolution_source(
    mip: u32,
    mips: u32,
    face: u32,
    source_face: u32,
    source_mips: u32,
) -> Option<(u32, u32)> {
    let alpha = mip_roughness(mip, mips).powi(2);
    let lobe = 2.0 * alpha.atan();
    let mut level = 0;
    // Coarser while the next mip's texel (π/2 over its face) stays within an eighth of the lobe.
    while level + 1 < source_mips
        && (source_face >> (level + 1)) >= 1
        && std::f32::consts::FRAC_PI_2 / (source_face >> (level + 1)) as f32 <= lobe / 8.0
    {
        level += 1;
    }
    let size = (source_face >> level).max(1);
    let target = 6 * u64::from((face >> mip).max(1)).pow(2);
    (target * 6 * u64::from(size).pow(2) <= CONVOLVE_BUDGET).then_some((level, size))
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

/// The cube a frame filters: an imported static one or a graph image.
enum Source<'a> {
    Import((&'a crate::vk::Image, Access)),
    Graph(ImageHandle),
}

/// One environment made into light: its source cube, the three filters' pipelines and the
/// cached images they fill (keyed per instance, so two environments never share them).
pub struct EnvironmentLighting {
    /// The static environment (None: a probe's cube, given each frame).
    source: Option<Environment>,
    /// The source cube's face size and mips.
    source_shape: (u32, u32),
    settings: IblSettings,
    prefilter: Arc<Pipeline>,
    irradiance: Arc<Pipeline>,
    dfg: Arc<Pipeline>,
    sampler: Arc<Sampler>,
    key: u64,
    face: u32,
    mips: u32,
}

impl EnvironmentLighting {
    /// The pipelines for lighting with `source` under `settings`.
    pub fn new(ctx: &Context, source: Environment, settings: IblSettings) -> Result<Self> {
        let d = source.image().desc();
        let shape = (d.extent.width, d.mips);
        Self::with_source(ctx, Some(source), shape, settings)
    }

    /// The pipelines for lighting with a probe's cube of `face`² faces and `mips` mips, given to
    /// [`Self::add_probe`] each frame.
    pub fn for_probe(ctx: &Context, face: u32, mips: u32, settings: IblSettings) -> Result<Self> {
        Self::with_source(ctx, None, (face, mips.max(1)), settings)
    }

    fn with_source(
        ctx: &Context,
        source: Option<Environment>,
        source_shape: (u32, u32),
        settings: IblSettings,
    ) -> Result<Self> {
        settings.validate()?;
        let usage = vk::FormatFeatureFlags::STORAGE_IMAGE | vk::FormatFeatureFlags::SAMPLED_IMAGE;
        if !ctx.format_supports(IBL_FORMAT, usage) {
            return Err(Error::Unsupported(format!(
                "image-based lighting: the device cannot store to and sample {IBL_FORMAT:?} images"
            )));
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
        let source_face = source_shape.0;
        let face = settings.face_size.min(source_face.next_power_of_two()).max(8);
        Ok(Self {
            prefilter: compute(
                "ibl prefilter",
                &shaders::IBL_PREFILTER_COMP,
                std::mem::size_of::<PrefilterPush>(),
            )?,
            irradiance: compute(
                "ibl irradiance",
                &shaders::IBL_IRRADIANCE_COMP,
                std::mem::size_of::<IrradiancePush>(),
            )?,
            dfg: compute("ibl dfg", &shaders::IBL_DFG_COMP, std::mem::size_of::<DfgPush>())?,
            sampler: ctx.sampler("ibl", &crate::view::environment_sampler())?,
            key: NEXT_KEY.fetch_add(1, Ordering::Relaxed),
            face,
            mips: prefiltered_mips(face),
            source,
            source_shape,
            settings,
        })
    }

    /// The settings.
    pub fn settings(&self) -> IblSettings {
        self.settings
    }

    /// The static environment it lights with (None: a probe's cube).
    pub fn environment(&self) -> Option<&Environment> {
        self.source.as_ref()
    }

    /// Face size and mip count of the prefiltered cube.
    pub fn prefiltered_shape(&self) -> (u32, u32) {
        (self.face, self.mips)
    }

    /// Declares the filtered images, and the passes that fill the ones not filled yet, from the
    /// static environment (a renderer built with [`Self::for_probe`] reads black until
    /// [`Self::add_probe`] fills them).
    pub fn add<'a>(&'a self, g: &mut RenderGraph<'_, 'a>) -> IblImages {
        let source = self
            .source
            .as_ref()
            .map(|env| (env.image(), Access::FragmentSampled));
        self.add_from(g, source.map(Source::Import), false)
    }

    /// Declares the filtered images from a probe's `cube` (this frame's version), filtered when
    /// `captured` (the capture ran this frame) or when they are not filled yet.
    pub fn add_probe<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        cube: ImageHandle,
        captured: bool,
    ) -> IblImages {
        self.add_from(g, Some(Source::Graph(cube)), captured)
    }

    fn add_from<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        source: Option<Source<'a>>,
        changed: bool,
    ) -> IblImages {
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
                samples: 1,
            },
            usage,
        );
        let (irradiance, irr_fresh) = g.cached_image(
            &format!("ibl irradiance {k}"),
            GraphImageDesc {
                format: IBL_FORMAT,
                extent: vk::Extent2D {
                    width: IRRADIANCE_FACE,
                    height: IRRADIANCE_FACE,
                },
                layers: 6,
                mips: 1,
                cube: true,
                samples: 1,
            },
            usage,
        );
        let (dfg, dfg_fresh) = g.cached_image(
            &format!("ibl dfg {k}"),
            GraphImageDesc::d2(IBL_FORMAT, DFG_SIZE, DFG_SIZE),
            usage,
        );
        let every = self.settings.update == IblUpdate::EveryFrame || changed;
        let (spec_due, irr_due) = (
            every || spec_fresh == Fresh::Yes,
            every || irr_fresh == Fresh::Yes,
        );
        let source = source.filter(|_| spec_due || irr_due).map(|s| match s {
            Source::Import((image, access)) => g.import_image("environment", image, Some(access)),
            Source::Graph(h) => h,
        });
        let specular = match source {
            Some(src) if spec_due => self.add_prefilter(g, src, specular),
            _ => specular,
        };
        let irradiance = match source {
            Some(src) if irr_due => self.add_irradiance(g, src, irradiance),
            _ => irradiance,
        };
        let dfg = if dfg_fresh == Fresh::Yes {
            self.add_dfg(g, dfg)
        } else {
            dfg
        };
        IblImages {
            specular,
            dfg,
            irradiance,
        }
    }

    fn source_shape(&self) -> (u32, u32) {
        self.source_shape
    }

    fn add_prefilter<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        src: ImageHandle,
        dst: ImageHandle,
    ) -> ImageHandle {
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
                        (
                            0,
                            Descriptor::Texture(src, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
                        ),
                        (1, Descriptor::StorageImage(target.mip_view(mip))),
                    ],
                );
                let convolve = (mip > 0)
                    .then(|| convolution_source(mip, mips, face, source_face, source_mips))
                    .flatten();
                let push = PrefilterPush {
                    size,
                    samples: if mip == 0 { 0 } else { samples },
                    convolve_size: convolve.map_or(0, |c| c.1),
                    convolve_lod: convolve.map_or(0.0, |c| c.0 as f32),
                    roughness: mip_roughness(mip, mips),
                    source_lod: (source_face as f32 / size as f32).log2().max(0.0),
                    source_texel_solid_angle: 4.0 * std::f32::consts::PI
                        / (6.0 * (source_face * source_face) as f32),
                    source_max_lod: (source_mips - 1) as f32,
                };
                ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
                ctx.cmd.dispatch(size.div_ceil(8), size.div_ceil(8), 6);
            }
            Ok(())
        });
        out
    }

    fn add_irradiance<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        src: ImageHandle,
        dst: ImageHandle,
    ) -> ImageHandle {
        let mut p = g.add_pass("ibl irradiance", PassKind::Compute);
        p.read(src, Access::ComputeSampled);
        let out = p.write(dst, Access::ComputeStorageWrite);
        let (source_face, source_mips) = self.source_shape();
        let mut lod = 0;
        while (source_face >> lod) > IRRADIANCE_SOURCE_FACE && lod + 1 < source_mips {
            lod += 1;
        }
        let push = IrradiancePush {
            size: IRRADIANCE_FACE,
            source_size: (source_face >> lod).max(1),
            source_lod: lod as f32,
        };
        let (pipeline, sampler) = (&self.irradiance, &self.sampler);
        p.record(move |ctx| {
            let src = ctx.image(src)?.view();
            let target = ctx.image(out)?.mip_view(0);
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.push_descriptors(
                pipeline,
                &[
                    (
                        0,
                        Descriptor::Texture(src, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
                    ),
                    (1, Descriptor::StorageImage(target)),
                ],
            );
            ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
            ctx.cmd
                .dispatch(IRRADIANCE_FACE.div_ceil(8), IRRADIANCE_FACE.div_ceil(8), 6);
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
            ctx.cmd
                .push_descriptors(pipeline, &[(0, Descriptor::StorageImage(target))]);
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
