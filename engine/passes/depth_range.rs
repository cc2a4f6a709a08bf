//! The camera's visible depth range, for depth-fitted cascades (SDSM, Lauritzen et al. 2011):
//! one compute pass reduces the frame's depth buffer to the nearest and farthest view depth
//! of anything drawn, into a small host-readable buffer per frame in flight.
//!
//! Latency. The result of the frame that last used a slot is read when the slot comes round
//! again ([`DepthRange::take`], called before the slot's uniforms are written, after its
//! previous frame completed): the cascades of frame n are fitted to the range of frame
//! n − frames in flight. The frame never waits for the reduction. After a camera cut the first
//! frames are fitted to the old view's range: what lies outside it falls past the last cascade
//! (lit) or into a coarser cascade until the new range arrives; [`DepthRange::forget`] drops
//! the pending results so a cut falls back to the full range instead.

use std::sync::Arc;

use ash::vk;

use crate::error::Result;
use crate::graph::{ImageHandle, PassKind, RenderGraph};
use crate::shaders;
use crate::vk::{
    reflected_bindings, Access, Buffer, BufferDesc, ComputePipelineDesc, Context, Descriptor, MemoryLocation,
    Pipeline, Sampler,
};

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    params: [f32; 4],
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct RangeGpu {
    z_min: u32,
    z_max: u32,
    pixels: u32,
    pad: u32,
}

const RESET: RangeGpu = RangeGpu {
    z_min: 0x7f7f_ffff,
    z_max: 0,
    pixels: 0,
    pad: 0,
};

/// The depth reduction's pipeline and its per-slot result buffers.
pub struct DepthRange {
    pipeline: Arc<Pipeline>,
    sampler: Sampler,
    results: Vec<Buffer>,
}

impl DepthRange {
    /// The pass and a result buffer for each of `frames_in_flight` slots.
    pub fn new(ctx: &Context, frames_in_flight: usize) -> Result<Self> {
        let shader = &shaders::DEPTH_RANGE_COMP;
        let bindings = reflected_bindings(&[(shader, vk::ShaderStageFlags::COMPUTE)])?;
        let pipeline = ctx.compute_pipeline(&ComputePipelineDesc {
            name: "depth range",
            shader,
            push_constant_size: std::mem::size_of::<Push>() as u32,
            bindings: &bindings,
        })?;
        let results = (0..frames_in_flight.max(1))
            .map(|i| {
                let mut b = ctx.create_buffer(&BufferDesc {
                    name: format!("depth range {i}"),
                    size: std::mem::size_of::<RangeGpu>() as u64,
                    usage: vk::BufferUsageFlags::STORAGE_BUFFER,
                    location: MemoryLocation::GpuToCpu,
                })?;
                b.write(0, bytemuck::bytes_of(&RESET))?;
                Ok(b)
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            pipeline,
            // Read with texelFetch; depth formats need not filter linearly.
            sampler: ctx.create_sampler(
                "depth range",
                &crate::vk::SamplerDesc {
                    filter: vk::Filter::NEAREST,
                    mipmap: vk::SamplerMipmapMode::NEAREST,
                    ..Default::default()
                },
            )?,
            results,
        })
    }

    /// Slot `slot`'s last result (its frame has completed): the nearest and farthest view depth
    /// drawn, None when nothing was drawn or no reduction ran; the buffer is reset for the
    /// slot's next frame.
    pub fn take(&mut self, slot: usize) -> Result<Option<(f32, f32)>> {
        let n = self.results.len();
        let b = &mut self.results[slot % n];
        let r: RangeGpu = b
            .mapped()
            .map(|m| bytemuck::pod_read_unaligned(&m[..std::mem::size_of::<RangeGpu>()]))
            .unwrap_or(RESET);
        b.write(0, bytemuck::bytes_of(&RESET))?;
        let (lo, hi) = (f32::from_bits(r.z_min), f32::from_bits(r.z_max));
        Ok((r.pixels > 0 && lo.is_finite() && hi >= lo && lo > 0.0).then_some((lo, hi)))
    }

    /// Drops every pending result (a camera cut): the next frames see no range until new
    /// reductions complete.
    pub fn forget(&mut self) -> Result<()> {
        for b in &mut self.results {
            b.write(0, bytemuck::bytes_of(&RESET))?;
        }
        Ok(())
    }

    /// Declares the reduction of `depth` (a frame's depth buffer through a camera with `near`
    /// and `far`, `extent` pixels) into slot `slot`'s result.
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        depth: ImageHandle,
        slot: usize,
        near_far: (f32, f32),
        extent: vk::Extent2D,
    ) {
        let result = &self.results[slot % self.results.len()];
        let buf = g.import_buffer("depth range", result, Some(Access::HostWrite));
        let mut p = g.add_pass("depth range", PassKind::Compute);
        p.read(depth, Access::ComputeSampled);
        let out = p.write_buffer(buf, Access::ComputeStorageReadWrite);
        let (pipeline, sampler) = (&self.pipeline, &self.sampler);
        p.record(move |ctx| {
            let view = ctx.image(depth)?.view();
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.push_descriptors(
                pipeline,
                &[
                    (
                        0,
                        Descriptor::Texture(view, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
                    ),
                    (1, Descriptor::Storage(result, 0, result.size())),
                ],
            );
            let push = Push {
                params: [near_far.0, near_far.1, extent.width as f32, extent.height as f32],
            };
            ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
            // 8 x 8 invocations a group, 8 x 8 pixels each (shaders/depth_range.comp).
            ctx.cmd
                .dispatch(extent.width.div_ceil(64), extent.height.div_ceil(64), 1);
            Ok(())
        });
        g.export_buffer(out, Access::HostRead);
    }
}
