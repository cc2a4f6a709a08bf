//! A command buffer in the recording state, with the commands the engine records.
//!
//! A `Cmd` exists only between `vkBeginCommandBuffer` and `vkEndCommandBuffer` (it is created by
//! the frame ring or `submit_and_wait` and finished by them), so every method records into a
//! buffer that is recording. Objects passed by reference are alive for the call and, through the
//! retire list, until the submission completes.

use std::ffi::CString;

use ash::vk;

use super::pipeline::Pipeline;
use super::resources::{Buffer, Image, Sampler};
use super::Shared;
use crate::error::{Result, VkResultExt};

/// One descriptor for [`Cmd::push_descriptors`], bound at the index given with it.
#[derive(Debug, Clone, Copy)]
pub enum Descriptor<'a> {
    /// A uniform buffer range.
    Uniform(&'a Buffer, u64, u64),
    /// A storage buffer range.
    Storage(&'a Buffer, u64, u64),
    /// A combined image sampler: view, sampler, layout the image is in when sampled.
    Texture(vk::ImageView, &'a Sampler, vk::ImageLayout),
    /// A storage image in GENERAL layout.
    StorageImage(vk::ImageView),
}

/// A command buffer being recorded.
pub struct Cmd<'a> {
    pub(crate) shared: &'a Shared,
    raw: vk::CommandBuffer,
}

impl<'a> Cmd<'a> {
    pub(crate) fn begin(shared: &'a Shared, raw: vk::CommandBuffer) -> Result<Self> {
        let info = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: `raw` is allocated from a pool of this device and not recording.
        unsafe { shared.device.begin_command_buffer(raw, &info) }.vk("vkBeginCommandBuffer")?;
        Ok(Self { shared, raw })
    }

    pub(crate) fn finish(self) -> Result<()> {
        // SAFETY: the buffer is recording (invariant of `Cmd`).
        unsafe { self.shared.device.end_command_buffer(self.raw) }.vk("vkEndCommandBuffer")
    }

    /// The raw handle, for commands this wrapper does not cover.
    pub fn raw(&self) -> vk::CommandBuffer {
        self.raw
    }

    fn d(&self) -> &ash::Device {
        &self.shared.device
    }

    /// Records one `vkCmdPipelineBarrier2` with the given barriers (nothing if all are empty).
    pub fn pipeline_barrier(
        &mut self,
        memory: &[vk::MemoryBarrier2],
        buffers: &[vk::BufferMemoryBarrier2],
        images: &[vk::ImageMemoryBarrier2],
    ) {
        if memory.is_empty() && buffers.is_empty() && images.is_empty() {
            return;
        }
        let dep = vk::DependencyInfo::default()
            .memory_barriers(memory)
            .buffer_memory_barriers(buffers)
            .image_memory_barriers(images);
        // SAFETY: recording; the barriers name live objects of this device.
        unsafe { self.d().cmd_pipeline_barrier2(self.raw, &dep) };
    }

    /// A global memory barrier.
    pub fn memory_barrier(
        &mut self,
        src_stage: vk::PipelineStageFlags2,
        src_access: vk::AccessFlags2,
        dst_stage: vk::PipelineStageFlags2,
        dst_access: vk::AccessFlags2,
    ) {
        let b = [vk::MemoryBarrier2::default()
            .src_stage_mask(src_stage)
            .src_access_mask(src_access)
            .dst_stage_mask(dst_stage)
            .dst_access_mask(dst_access)];
        self.pipeline_barrier(&b, &[], &[]);
    }

    /// Begins dynamic rendering.
    pub fn begin_rendering(&mut self, info: &vk::RenderingInfo) {
        // SAFETY: recording, outside rendering; attachments are live views.
        unsafe { self.d().cmd_begin_rendering(self.raw, info) };
    }

    /// Ends dynamic rendering.
    pub fn end_rendering(&mut self) {
        // SAFETY: recording, inside rendering begun by `begin_rendering`.
        unsafe { self.d().cmd_end_rendering(self.raw) };
    }

    /// Sets viewport (Vulkan's y-down convention) and scissor to the whole `extent`.
    pub fn set_viewport_scissor(&mut self, extent: vk::Extent2D) {
        let vp = [vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: extent.width as f32,
            height: extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        }];
        let sc = [vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        }];
        // SAFETY: recording; pipelines declare viewport and scissor dynamic.
        unsafe {
            self.d().cmd_set_viewport(self.raw, 0, &vp);
            self.d().cmd_set_scissor(self.raw, 0, &sc);
        }
    }

    /// Sets the dynamic depth bias (constant factor, clamp, slope factor).
    pub fn set_depth_bias(&mut self, constant: f32, clamp: f32, slope: f32) {
        // SAFETY: recording; pipelines that use it declare DEPTH_BIAS dynamic.
        unsafe { self.d().cmd_set_depth_bias(self.raw, constant, clamp, slope) };
    }

    /// Binds a pipeline at its bind point.
    pub fn bind_pipeline(&mut self, p: &Pipeline) {
        // SAFETY: recording; the pipeline is alive.
        unsafe { self.d().cmd_bind_pipeline(self.raw, p.bind_point, p.raw) };
    }

    /// Pushes constants for all the stages of the pipeline's push range.
    pub fn push_constants(&mut self, p: &Pipeline, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        let len = bytes.len().min(p.push_size as usize);
        // SAFETY: recording; `len` is within the layout's push range.
        unsafe {
            self.d()
                .cmd_push_constants(self.raw, p.layout, p.push_stages, 0, &bytes[..len])
        };
    }

    /// Pushes descriptors for set 0 of the pipeline; `(binding, descriptor)` pairs. Up to 32
    /// descriptors are staged on the stack (no heap allocation per draw).
    pub fn push_descriptors(&mut self, p: &Pipeline, descriptors: &[(u32, Descriptor<'_>)]) {
        const STACK: usize = 32;
        let n = descriptors.len();
        if n <= STACK {
            let mut buffers = [vk::DescriptorBufferInfo::default(); STACK];
            let mut images = [vk::DescriptorImageInfo::default(); STACK];
            let mut writes = [vk::WriteDescriptorSet::default(); STACK];
            self.push_staged(
                p,
                descriptors,
                &mut buffers[..n],
                &mut images[..n],
                &mut writes[..n],
            );
        } else {
            let mut buffers = vec![vk::DescriptorBufferInfo::default(); n];
            let mut images = vec![vk::DescriptorImageInfo::default(); n];
            let mut writes = vec![vk::WriteDescriptorSet::default(); n];
            self.push_staged(p, descriptors, &mut buffers, &mut images, &mut writes);
        }
    }

    /// Fills `buffers`/`images` (one slot per descriptor) and `writes`, then pushes them.
    fn push_staged<'w>(
        &mut self,
        p: &Pipeline,
        descriptors: &[(u32, Descriptor<'_>)],
        buffers: &'w mut [vk::DescriptorBufferInfo],
        images: &'w mut [vk::DescriptorImageInfo],
        writes: &mut [vk::WriteDescriptorSet<'w>],
    ) {
        for (i, (_, d)) in descriptors.iter().enumerate() {
            match *d {
                Descriptor::Uniform(b, o, r) | Descriptor::Storage(b, o, r) => {
                    buffers[i] = vk::DescriptorBufferInfo::default()
                        .buffer(b.raw())
                        .offset(o)
                        .range(r);
                }
                Descriptor::Texture(v, s, l) => {
                    images[i] = vk::DescriptorImageInfo::default()
                        .image_view(v)
                        .sampler(s.raw())
                        .image_layout(l);
                }
                Descriptor::StorageImage(v) => {
                    images[i] = vk::DescriptorImageInfo::default()
                        .image_view(v)
                        .image_layout(vk::ImageLayout::GENERAL);
                }
            }
        }
        let (buffers, images) = (&*buffers, &*images);
        for (i, (binding, d)) in descriptors.iter().enumerate() {
            let w = vk::WriteDescriptorSet::default().dst_binding(*binding);
            writes[i] = match d {
                Descriptor::Uniform(..) => w
                    .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                    .buffer_info(std::slice::from_ref(&buffers[i])),
                Descriptor::Storage(..) => w
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(std::slice::from_ref(&buffers[i])),
                Descriptor::Texture(..) => w
                    .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                    .image_info(std::slice::from_ref(&images[i])),
                Descriptor::StorageImage(..) => w
                    .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                    .image_info(std::slice::from_ref(&images[i])),
            };
        }
        // SAFETY: recording; the pipeline layout's set 0 is a push-descriptor layout; the info
        // arrays the writes point into outlive the call.
        unsafe {
            self.shared
                .push
                .cmd_push_descriptor_set(self.raw, p.bind_point, p.layout, 0, writes)
        };
    }

    /// Binds one vertex buffer at binding 0.
    pub fn bind_vertex_buffer(&mut self, b: &Buffer, offset: u64) {
        // SAFETY: recording; the buffer is alive.
        unsafe {
            self.d()
                .cmd_bind_vertex_buffers(self.raw, 0, &[b.raw()], &[offset])
        };
    }

    /// Binds a 32-bit index buffer.
    pub fn bind_index_buffer_u32(&mut self, b: &Buffer, offset: u64) {
        // SAFETY: recording; the buffer is alive.
        unsafe {
            self.d()
                .cmd_bind_index_buffer(self.raw, b.raw(), offset, vk::IndexType::UINT32)
        };
    }

    /// Non-indexed draw.
    pub fn draw(&mut self, vertices: u32, instances: u32, first_vertex: u32, first_instance: u32) {
        // SAFETY: recording inside rendering with a graphics pipeline bound.
        unsafe {
            self.d()
                .cmd_draw(self.raw, vertices, instances, first_vertex, first_instance)
        };
    }

    /// Indexed draw.
    pub fn draw_indexed(
        &mut self,
        indices: u32,
        instances: u32,
        first_index: u32,
        vertex_offset: i32,
        first_instance: u32,
    ) {
        // SAFETY: recording inside rendering with a graphics pipeline and index buffer bound.
        unsafe {
            self.d().cmd_draw_indexed(
                self.raw,
                indices,
                instances,
                first_index,
                vertex_offset,
                first_instance,
            )
        };
    }

    /// Compute dispatch.
    pub fn dispatch(&mut self, x: u32, y: u32, z: u32) {
        // SAFETY: recording outside rendering with a compute pipeline bound.
        unsafe { self.d().cmd_dispatch(self.raw, x, y, z) };
    }

    /// Copies `size` bytes from the start of `src` to the start of `dst`.
    pub fn copy_buffer(&mut self, src: &Buffer, dst: &Buffer, size: u64) {
        let region = [vk::BufferCopy::default().size(size)];
        // SAFETY: recording; both buffers are alive and at least `size` bytes.
        unsafe { self.d().cmd_copy_buffer(self.raw, src.raw(), dst.raw(), &region) };
    }

    /// Copies `size` bytes at `src_offset` of `src` to `dst_offset` of `dst`.
    pub fn copy_buffer_region(
        &mut self,
        src: &Buffer,
        src_offset: u64,
        dst: &Buffer,
        dst_offset: u64,
        size: u64,
    ) {
        let region = [vk::BufferCopy::default()
            .src_offset(src_offset)
            .dst_offset(dst_offset)
            .size(size)];
        // SAFETY: recording; both buffers are alive and hold the ranges (the caller checks).
        unsafe { self.d().cmd_copy_buffer(self.raw, src.raw(), dst.raw(), &region) };
    }

    /// Copies mip 0, layer `layer` of an image in TRANSFER_SRC_OPTIMAL into a tightly packed buffer.
    pub fn copy_image_to_buffer(
        &mut self,
        image: vk::Image,
        format: vk::Format,
        extent: vk::Extent2D,
        layer: u32,
        dst: &Buffer,
    ) {
        let region = [vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: super::sync::aspect_of(format),
                mip_level: 0,
                base_array_layer: layer,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: 1,
            })];
        // SAFETY: recording; the image is in TRANSFER_SRC_OPTIMAL (the caller's barrier) and the
        // buffer is large enough (checked by the readback helpers).
        unsafe {
            self.d().cmd_copy_image_to_buffer(
                self.raw,
                image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst.raw(),
                &region,
            )
        };
    }

    /// Copies a tightly packed buffer into mip 0, layer `layer` of an image in TRANSFER_DST_OPTIMAL.
    pub fn copy_buffer_to_image(&mut self, src: &Buffer, image: &Image, layer: u32) {
        self.copy_buffer_to_image_level(src, 0, image, layer, 0);
    }

    /// Copies tightly packed texels at byte `offset` of `src` into mip `level` of `layer` (the
    /// level's whole extent); the level must be in TRANSFER_DST_OPTIMAL.
    pub fn copy_buffer_to_image_level(
        &mut self,
        src: &Buffer,
        offset: u64,
        image: &Image,
        layer: u32,
        level: u32,
    ) {
        let e = image.extent();
        let region = [vk::BufferImageCopy::default()
            .buffer_offset(offset)
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: super::sync::aspect_of(image.format()),
                mip_level: level,
                base_array_layer: layer,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: (e.width >> level).max(1),
                height: (e.height >> level).max(1),
                depth: 1,
            })];
        // SAFETY: recording; the level is in TRANSFER_DST_OPTIMAL (the caller's barrier) and the
        // caller sized `src` for it.
        unsafe {
            self.d().cmd_copy_buffer_to_image(
                self.raw,
                src.raw(),
                image.raw(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
            )
        };
    }

    /// Blits colour mip `src` (size `src_size`) to mip `dst` of the same image with linear
    /// filtering, for the first `layers` layers; `src` must be in TRANSFER_SRC_OPTIMAL and `dst`
    /// in TRANSFER_DST_OPTIMAL.
    pub fn blit_level(
        &mut self,
        image: vk::Image,
        layers: u32,
        src: u32,
        src_size: [i32; 2],
        dst: u32,
        dst_size: [i32; 2],
    ) {
        let layer_count = layers.max(1);
        let layers = |mip| vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: mip,
            base_array_layer: 0,
            layer_count,
        };
        let region = [vk::ImageBlit {
            src_subresource: layers(src),
            src_offsets: [
                vk::Offset3D::default(),
                vk::Offset3D {
                    x: src_size[0],
                    y: src_size[1],
                    z: 1,
                },
            ],
            dst_subresource: layers(dst),
            dst_offsets: [
                vk::Offset3D::default(),
                vk::Offset3D {
                    x: dst_size[0],
                    y: dst_size[1],
                    z: 1,
                },
            ],
        }];
        // SAFETY: recording outside rendering; the levels exist and are in the stated layouts
        // (the texture upload's barriers).
        unsafe {
            self.d().cmd_blit_image(
                self.raw,
                image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
                vk::Filter::LINEAR,
            )
        };
    }

    /// Blits the rectangle `src_rect` (`[x0, y0, x1, y1]`) of mip 0, layer 0 of colour image `src`
    /// (TRANSFER_SRC_OPTIMAL) to `dst_rect` of `dst` (TRANSFER_DST_OPTIMAL), scaling with
    /// `filter` and converting between formats (an sRGB source is decoded, an sRGB destination
    /// encoded).
    pub fn blit_image(
        &mut self,
        src: vk::Image,
        src_rect: [i32; 4],
        dst: vk::Image,
        dst_rect: [i32; 4],
        filter: vk::Filter,
    ) {
        let layers = vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        };
        let offsets = |r: [i32; 4]| {
            [
                vk::Offset3D {
                    x: r[0],
                    y: r[1],
                    z: 0,
                },
                vk::Offset3D {
                    x: r[2],
                    y: r[3],
                    z: 1,
                },
            ]
        };
        let region = [vk::ImageBlit {
            src_subresource: layers,
            src_offsets: offsets(src_rect),
            dst_subresource: layers,
            dst_offsets: offsets(dst_rect),
        }];
        // SAFETY: recording outside rendering; the images are in the stated layouts (the graph's
        // barriers) and the rectangles lie inside them (the caller's contract, checked by the
        // validation layer).
        unsafe {
            self.d().cmd_blit_image(
                self.raw,
                src,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
                filter,
            )
        };
    }

    /// Sets the dynamic blend constants.
    pub fn set_blend_constants(&mut self, c: [f32; 4]) {
        // SAFETY: recording; pipelines blending with constants declare them dynamic.
        unsafe { self.d().cmd_set_blend_constants(self.raw, &c) };
    }

    /// Sets the dynamic cull mode (core in Vulkan 1.3).
    pub fn set_cull_mode(&mut self, mode: vk::CullModeFlags) {
        // SAFETY: recording; pipelines that use it declare CULL_MODE dynamic.
        unsafe { self.d().cmd_set_cull_mode(self.raw, mode) };
    }

    /// Sets the dynamic front face (core in Vulkan 1.3).
    pub fn set_front_face(&mut self, face: vk::FrontFace) {
        // SAFETY: recording; pipelines that use it declare FRONT_FACE dynamic.
        unsafe { self.d().cmd_set_front_face(self.raw, face) };
    }

    /// Copies all of `src` (mip 0, layer 0, in TRANSFER_SRC_OPTIMAL) into `dst` (TRANSFER_DST_OPTIMAL)
    /// at `offset`; the formats must be compatible and the region must fit.
    pub fn copy_image(&mut self, src: &Image, dst: &Image, offset: [i32; 2]) {
        let layers = |img: &Image| vk::ImageSubresourceLayers {
            aspect_mask: super::sync::aspect_of(img.format()),
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        };
        let e = src.extent();
        let region = [vk::ImageCopy {
            src_subresource: layers(src),
            src_offset: vk::Offset3D::default(),
            dst_subresource: layers(dst),
            dst_offset: vk::Offset3D {
                x: offset[0],
                y: offset[1],
                z: 0,
            },
            extent: vk::Extent3D {
                width: e.width,
                height: e.height,
                depth: 1,
            },
        }];
        // SAFETY: recording outside rendering; the images are in the stated layouts (the graph's
        // barriers) and the region lies inside both (callers size it).
        unsafe {
            self.d().cmd_copy_image(
                self.raw,
                src.raw(),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst.raw(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
            )
        };
    }

    /// Clears all of a depth image in TRANSFER_DST_OPTIMAL.
    pub fn clear_depth_image(&mut self, image: vk::Image, depth: f32) {
        let range = [vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::DEPTH,
            base_mip_level: 0,
            level_count: vk::REMAINING_MIP_LEVELS,
            base_array_layer: 0,
            layer_count: vk::REMAINING_ARRAY_LAYERS,
        }];
        let value = vk::ClearDepthStencilValue { depth, stencil: 0 };
        // SAFETY: recording outside rendering; the image is in TRANSFER_DST_OPTIMAL.
        unsafe {
            self.d().cmd_clear_depth_stencil_image(
                self.raw,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &value,
                &range,
            )
        };
    }

    /// Clears all of a colour image in TRANSFER_DST_OPTIMAL.
    pub fn clear_color_image(&mut self, image: vk::Image, value: [f32; 4]) {
        let range = [vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: vk::REMAINING_MIP_LEVELS,
            base_array_layer: 0,
            layer_count: vk::REMAINING_ARRAY_LAYERS,
        }];
        let color = vk::ClearColorValue { float32: value };
        // SAFETY: recording outside rendering; the image is in TRANSFER_DST_OPTIMAL.
        unsafe {
            self.d().cmd_clear_color_image(
                self.raw,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &color,
                &range,
            )
        };
    }

    /// Opens a debug-utils label (no-op without debug utils).
    pub fn begin_label(&mut self, name: &str) {
        let Some(debug) = &self.shared.debug else { return };
        let Ok(name) = CString::new(name) else { return };
        let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
        // SAFETY: recording; labels are balanced by `end_label` (the graph pairs them).
        unsafe { debug.cmd_begin_debug_utils_label(self.raw, &label) };
    }

    /// Closes the innermost debug-utils label.
    pub fn end_label(&mut self) {
        let Some(debug) = &self.shared.debug else { return };
        // SAFETY: recording; paired with `begin_label`.
        unsafe { debug.cmd_end_debug_utils_label(self.raw) };
    }

    /// Writes a timestamp after all prior commands complete.
    pub(crate) fn write_timestamp(&mut self, pool: vk::QueryPool, query: u32) {
        // SAFETY: recording; the query index is within the pool and was reset this frame.
        unsafe {
            self.d()
                .cmd_write_timestamp2(self.raw, vk::PipelineStageFlags2::ALL_COMMANDS, pool, query)
        };
    }

    pub(crate) fn reset_queries(&mut self, pool: vk::QueryPool, count: u32) {
        // SAFETY: recording outside rendering; the range lies within the pool.
        unsafe { self.d().cmd_reset_query_pool(self.raw, pool, 0, count) };
    }
}
