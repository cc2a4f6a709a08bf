//! The accumulation buffer (Haeberli and Akeley, SIGGRAPH 1990, "The Accumulation Buffer:
//! Hardware Support for High-Quality Rendering"): a persistent high-precision image with the
//! operations clear, add with weight, multiply, and return with scale.
//!
//! Blend-based: "add with weight" draws the source image over the buffer with the blend
//! `dst + w · src` (the weight as blend constant), "multiply" blends `dst · k`; "return" draws
//! `scale · accum` into a target. Blending keeps the buffer in COLOR_ATTACHMENT_OPTIMAL between
//! adds and needs no storage-image support of the format (RGBA16_UNORM has none on some
//! devices). The buffer is a persistent graph image: it restarts (is cleared) when it is new,
//! resized, or was not written last frame (`Fresh::Yes`), so stale sums never blend in.

use std::sync::Arc;

use ash::vk;

use crate::error::Result;
use crate::graph::{Fresh, GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders;
use crate::vk::{Access, Blend, Context, Pipeline, Sampler};

/// Precision of the buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AccumFormat {
    /// 32-bit float per channel (the default).
    #[default]
    Rgba32F,
    /// 16-bit float per channel.
    Rgba16F,
    /// 16-bit unsigned normalised: the 1990 precision, for comparison.
    Rgba16Unorm,
}

impl AccumFormat {
    /// The Vulkan format.
    pub fn vk(self) -> vk::Format {
        match self {
            AccumFormat::Rgba32F => vk::Format::R32G32B32A32_SFLOAT,
            AccumFormat::Rgba16F => vk::Format::R16G16B16A16_SFLOAT,
            AccumFormat::Rgba16Unorm => vk::Format::R16G16B16A16_UNORM,
        }
    }
}

/// How "add with weight" runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AccumMethod {
    /// A full-screen draw blending `dst + w · src` (the default: no storage-image support of the
    /// format needed, one layout throughout).
    #[default]
    Blend,
    /// A compute pass reading and writing the buffer as a storage image.
    Compute,
}

/// One operation on the buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AccumOp {
    /// accum = value.
    Clear([f32; 4]),
    /// accum += weight · source (weights may be negative on float formats).
    Add {
        /// The image added (sampled).
        source: ImageHandle,
        /// Its weight.
        weight: f32,
    },
    /// accum *= factor.
    Multiply(f32),
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    params: [f32; 4],
}

assert_glsl_layout!(
    [
        shaders::ACCUMULATE_FRAG.structs,
        shaders::ACCUMULATE_FRAG_MULTIPLY.structs,
        shaders::ACCUMULATE_COMP.structs,
        shaders::ACCUMULATE_COMP_F16.structs,
        shaders::ACCUMULATE_COMP_UNORM16.structs,
    ],
    "Push" => Push { params }
);

/// Pipelines of the buffer's operations for one format and one return-target format.
pub struct Accumulator {
    add: Arc<Pipeline>,
    add_compute: Option<Arc<Pipeline>>,
    multiply: Arc<Pipeline>,
    ret: Arc<Pipeline>,
    sampler: Sampler,
    format: AccumFormat,
}

impl Accumulator {
    /// Pipelines for a buffer of `format` returning into images of `target` (blend adds).
    pub fn new(ctx: &Context, format: AccumFormat, target: vk::Format) -> Result<Self> {
        Self::with_method(ctx, format, target, AccumMethod::Blend)
    }

    /// [`Accumulator::new`] with the add running as `method`; the compute add needs storage-image
    /// support of the format (an `Unsupported` error names it otherwise).
    pub fn with_method(
        ctx: &Context,
        format: AccumFormat,
        target: vk::Format,
        method: AccumMethod,
    ) -> Result<Self> {
        let add_compute = match method {
            AccumMethod::Blend => None,
            AccumMethod::Compute => {
                if !ctx.format_supports(format.vk(), vk::FormatFeatureFlags::STORAGE_IMAGE) {
                    return Err(crate::error::Error::Unsupported(format!(
                        "compute accumulation: {:?} has no storage-image support on this device",
                        format.vk()
                    )));
                }
                let shader = match format {
                    AccumFormat::Rgba32F => &shaders::ACCUMULATE_COMP,
                    AccumFormat::Rgba16F => &shaders::ACCUMULATE_COMP_F16,
                    AccumFormat::Rgba16Unorm => &shaders::ACCUMULATE_COMP_UNORM16,
                };
                let bindings = [
                    crate::vk::Binding {
                        binding: 0,
                        kind: crate::vk::BindingKind::StorageImage,
                        stages: vk::ShaderStageFlags::COMPUTE,
                    },
                    crate::vk::Binding {
                        binding: 1,
                        kind: crate::vk::BindingKind::Texture,
                        stages: vk::ShaderStageFlags::COMPUTE,
                    },
                ];
                Some(ctx.compute_pipeline(&crate::vk::ComputePipelineDesc {
                    name: "accumulate add (compute)",
                    shader,
                    push_constant_size: std::mem::size_of::<Push>() as u32,
                    bindings: &bindings,
                })?)
            }
        };
        let push = std::mem::size_of::<Push>() as u32;
        let make = |name: &str, fs, color, blend, textured| {
            super::fullscreen_pipeline(ctx, name, fs, color, blend, push, textured)
        };
        Ok(Self {
            add: make(
                "accumulate add",
                &shaders::ACCUMULATE_FRAG,
                format.vk(),
                Blend::AddConstant,
                true,
            )?,
            // The multiply pass samples nothing (and every declared binding must be written).
            multiply: make(
                "accumulate multiply",
                &shaders::ACCUMULATE_FRAG_MULTIPLY,
                format.vk(),
                Blend::MultiplyConstant,
                false,
            )?,
            ret: make(
                "accumulate return",
                &shaders::ACCUMULATE_FRAG,
                target,
                Blend::Off,
                true,
            )?,
            sampler: super::nearest_sampler(ctx, "accumulate nearest")?,
            format,
            add_compute,
        })
    }

    /// How adds run.
    pub fn method(&self) -> AccumMethod {
        if self.add_compute.is_some() {
            AccumMethod::Compute
        } else {
            AccumMethod::Blend
        }
    }

    /// The buffer's format.
    pub fn format(&self) -> AccumFormat {
        self.format
    }

    /// Declares the persistent buffer `key` of `extent` and `ops` on it, in order; a fresh buffer
    /// is cleared to zero first. Returns the buffer's final version and whether it was fresh.
    pub fn apply<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        key: &str,
        extent: vk::Extent2D,
        ops: &[AccumOp],
    ) -> (ImageHandle, Fresh) {
        let desc = GraphImageDesc::d2(self.format.vk(), extent.width, extent.height);
        let mut usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
        if self.add_compute.is_some() {
            usage |= vk::ImageUsageFlags::STORAGE;
        }
        let (mut acc, fresh) = g.persistent_image(key, desc, usage);
        // A clear followed by an add or multiply folds into that pass's load operation.
        let mut pending = (fresh == Fresh::Yes).then_some([0.0; 4]);
        for op in ops {
            match *op {
                // A clear replaces whatever was pending (a later load op discards it anyway).
                AccumOp::Clear(v) => pending = Some(v),
                AccumOp::Add { source, weight } => {
                    acc = match &self.add_compute {
                        Some(pipeline) => {
                            if let Some(v) = pending.take() {
                                acc = self.clear(g, acc, v);
                            }
                            self.compute_add(g, pipeline, acc, source, weight, extent)
                        }
                        None => self.blend(g, acc, pending.take(), Some(source), weight),
                    };
                }
                AccumOp::Multiply(k) => acc = self.blend(g, acc, pending.take(), None, k),
            }
        }
        if let Some(v) = pending {
            acc = self.clear(g, acc, v);
        }
        (acc, fresh)
    }

    fn compute_add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        pipeline: &'a Pipeline,
        acc: ImageHandle,
        source: ImageHandle,
        weight: f32,
        extent: vk::Extent2D,
    ) -> ImageHandle {
        let mut p = g.add_pass("accumulate add", PassKind::Compute);
        p.read(source, Access::ComputeSampled);
        let out = p.write(acc, Access::ComputeStorageReadWrite);
        let sampler = &self.sampler;
        p.record(move |ctx| {
            let src = ctx.image(source)?.view();
            let dst = ctx.image(out)?.view();
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.push_descriptors(
                pipeline,
                &[
                    (0, crate::vk::Descriptor::StorageImage(dst)),
                    (
                        1,
                        crate::vk::Descriptor::Texture(
                            src,
                            sampler,
                            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                        ),
                    ),
                ],
            );
            let push = Push {
                params: [weight, 1.0, extent.width as f32, extent.height as f32],
            };
            ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
            ctx.cmd
                .dispatch(extent.width.div_ceil(8), extent.height.div_ceil(8), 1);
            Ok(())
        });
        out
    }

    fn clear<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, acc: ImageHandle, value: [f32; 4]) -> ImageHandle {
        let mut p = g.add_pass("accumulate clear", PassKind::Raster);
        let out = p.color(acc, Load::Clear(value));
        p.record(|_| Ok(()));
        out
    }

    fn blend<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        acc: ImageHandle,
        clear: Option<[f32; 4]>,
        source: Option<ImageHandle>,
        k: f32,
    ) -> ImageHandle {
        let name = if source.is_some() {
            "accumulate add"
        } else {
            "accumulate multiply"
        };
        let mut p = g.add_pass(name, PassKind::Raster);
        if let Some(s) = source {
            p.read(s, Access::FragmentSampled);
        }
        let out = p.color(acc, clear.map_or(Load::Load, Load::Clear));
        let pipeline = if source.is_some() {
            &self.add
        } else {
            &self.multiply
        };
        let sampler = &self.sampler;
        p.record(move |ctx| {
            let view = match source {
                Some(s) => Some(ctx.image(s)?.view()),
                None => None,
            };
            // The weight (or factor) is the blend constant; the shader passes the source through.
            ctx.cmd.set_blend_constants([k; 4]);
            super::draw_fullscreen(ctx.cmd, pipeline, view, sampler, Some([1.0, 0.0, 0.0, 0.0]));
            Ok(())
        });
        out
    }

    /// Declares "return with scale": `target = scale · accum` (a new transient of `target_desc`).
    pub fn return_scaled<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        acc: ImageHandle,
        target: GraphImageDesc,
        scale: f32,
    ) -> ImageHandle {
        let out = g.create_image("accumulate return", target);
        let mut p = g.add_pass("accumulate return", PassKind::Raster);
        p.read(acc, Access::FragmentSampled);
        let out = p.color(out, Load::DontCare);
        let (pipeline, sampler) = (&self.ret, &self.sampler);
        p.record(move |ctx| {
            let view = ctx.image(acc)?.view();
            super::draw_fullscreen(
                ctx.cmd,
                pipeline,
                Some(view),
                sampler,
                Some([scale, 0.0, 0.0, 0.0]),
            );
            Ok(())
        });
        out
    }
}
