//! Texture upload: a staging copy into mip 0, then the mip chain generated on the GPU by a chain
//! of linear blits, leaving every level in SHADER_READ_ONLY_OPTIMAL. Barriers here are per mip
//! level, which the graph's whole-image tracking does not express; uploads run outside frames,
//! submitted without waiting (their closing barrier orders them before every later submission),
//! so frames see finished, immutable textures and an upload never stalls the host.

use ash::vk;

use super::{BufferDesc, Context, Image, ImageDesc, MemoryLocation};
use crate::error::{Error, Result};

fn level_barrier<'a>(
    image: vk::Image,
    aspect: vk::ImageAspectFlags,
    levels: (u32, u32),
    src: (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
) -> vk::ImageMemoryBarrier2<'a> {
    vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .old_layout(src.2)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)
        .new_layout(dst.2)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(vk::ImageSubresourceRange {
            aspect_mask: aspect,
            base_mip_level: levels.0,
            level_count: levels.1,
            base_array_layer: 0,
            layer_count: vk::REMAINING_ARRAY_LAYERS,
        })
}

/// Number of levels of a full mip chain for `w` x `h`.
pub fn mip_count(w: u32, h: u32) -> u32 {
    32 - w.max(h).max(1).leading_zeros()
}

impl Context {
    /// A 1x1 D32 depth image (a 6-layer cube when `cube`) cleared to 1 and left in
    /// SHADER_READ_ONLY_OPTIMAL: what a shadow binding holds when no map is bound (lavapipe
    /// dereferences every binding of a pipeline, so none may stay unwritten).
    pub fn depth_placeholder(&self, name: &str, cube: bool) -> Result<Image> {
        let image = self.create_image(&ImageDesc {
            name: name.to_string(),
            format: vk::Format::D32_SFLOAT,
            extent: vk::Extent2D { width: 1, height: 1 },
            layers: if cube { 6 } else { 1 },
            mips: 1,
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            cube,
            samples: 1,
        })?;
        let raw = image.raw();
        let barrier = |src, dst| level_barrier(raw, vk::ImageAspectFlags::DEPTH, (0, 1), src, dst);
        type S = vk::PipelineStageFlags2;
        type A = vk::AccessFlags2;
        type L = vk::ImageLayout;
        self.submit_async(&format!("clear {name}"), |cmd| {
            cmd.pipeline_barrier(
                &[],
                &[],
                &[barrier(
                    (S::NONE, A::NONE, L::UNDEFINED),
                    (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
                )],
            );
            cmd.clear_depth_image(raw, 1.0);
            cmd.pipeline_barrier(
                &[],
                &[],
                &[barrier(
                    (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
                    (
                        S::FRAGMENT_SHADER,
                        A::SHADER_SAMPLED_READ,
                        L::SHADER_READ_ONLY_OPTIMAL,
                    ),
                )],
            );
            Ok(())
        })?;
        Ok(image)
    }

    /// Uploads RGBA8 pixels as a sampled 2D texture (`srgb` picks R8G8B8A8_SRGB or _UNORM), with a
    /// full mip chain when `mips` is set and the format can be blitted with linear filtering.
    pub fn upload_texture(
        &self,
        name: &str,
        width: u32,
        height: u32,
        rgba8: &[u8],
        srgb: bool,
        mips: bool,
    ) -> Result<Image> {
        let format = if srgb {
            vk::Format::R8G8B8A8_SRGB
        } else {
            vk::Format::R8G8B8A8_UNORM
        };
        self.upload_texture_levels(name, width, height, format, &[rgba8], mips)
    }

    /// Uploads a sampled 2D texture of `format` from tightly packed levels: `levels[0]` is the
    /// picture, further entries are given mips (each half the size of the last, rounded down, at
    /// least 1). With `generate` the rest of the full mip chain is blitted from the last given
    /// level (when the format supports linear blits; otherwise only the given levels exist).
    pub fn upload_texture_levels(
        &self,
        name: &str,
        width: u32,
        height: u32,
        format: vk::Format,
        levels: &[&[u8]],
        generate: bool,
    ) -> Result<Image> {
        let texel = texel_size(format)
            .ok_or_else(|| Error::Unsupported(format!("texture `{name}`: upload of {format:?}")))?
            as u64;
        let full = mip_count(width, height);
        if levels.is_empty() || levels.len() as u32 > full {
            return Err(Error::Invalid(format!(
                "texture `{name}`: {} levels for {width}x{height} (1..={full})",
                levels.len()
            )));
        }
        let mut offsets = Vec::with_capacity(levels.len());
        let mut total = 0u64;
        for (i, l) in levels.iter().enumerate() {
            let (w, h) = ((width >> i).max(1) as u64, (height >> i).max(1) as u64);
            if l.len() as u64 != w * h * texel {
                return Err(Error::Invalid(format!(
                    "texture `{name}`: level {i} has {} bytes, {w}x{h} {format:?} needs {}",
                    l.len(),
                    w * h * texel
                )));
            }
            // Copy offsets must be multiples of the texel size (and 4).
            total = total.next_multiple_of(texel.max(4));
            offsets.push(total);
            total += l.len() as u64;
        }
        let blit = vk::FormatFeatureFlags::BLIT_SRC
            | vk::FormatFeatureFlags::BLIT_DST
            | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR;
        let count = if generate && self.format_supports(format, blit) {
            full
        } else {
            levels.len() as u32
        };
        let image = self.create_image(&ImageDesc {
            name: name.to_string(),
            format,
            extent: vk::Extent2D { width, height },
            layers: 1,
            mips: count,
            usage: vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_DST
                | vk::ImageUsageFlags::TRANSFER_SRC,
            cube: false,
            samples: 1,
        })?;
        let mut staging = self.create_buffer(&BufferDesc {
            name: format!("{name} (staging)"),
            size: total,
            usage: vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::CpuToGpu,
        })?;
        for (l, &o) in levels.iter().zip(&offsets) {
            staging.write(o, l)?;
        }
        type S = vk::PipelineStageFlags2;
        type A = vk::AccessFlags2;
        type L = vk::ImageLayout;
        let raw = image.raw();
        let color = vk::ImageAspectFlags::COLOR;
        let given = levels.len() as u32;
        let read_stages = S::VERTEX_SHADER | S::FRAGMENT_SHADER | S::COMPUTE_SHADER;
        let dst = (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL);
        let src = (S::ALL_TRANSFER, A::TRANSFER_READ, L::TRANSFER_SRC_OPTIMAL);
        self.submit_async(&format!("upload {name}"), |cmd| {
            cmd.pipeline_barrier(
                &[],
                &[],
                &[level_barrier(
                    raw,
                    color,
                    (0, count),
                    (S::NONE, A::NONE, L::UNDEFINED),
                    dst,
                )],
            );
            for (i, &o) in offsets.iter().enumerate() {
                cmd.copy_buffer_to_image_level(&staging, o, &image, 0, i as u32);
            }
            // The missing levels, blitted level by level from the last given one.
            let (mut w, mut h) = (
                (width >> (given - 1)).max(1) as i32,
                (height >> (given - 1)).max(1) as i32,
            );
            for level in given..count {
                cmd.pipeline_barrier(&[], &[], &[level_barrier(raw, color, (level - 1, 1), dst, src)]);
                let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
                cmd.blit_level(raw, 1, level - 1, [w, h], level, [nw, nh]);
                cmd.pipeline_barrier(&[], &[], &[level_barrier(raw, color, (level - 1, 1), src, dst)]);
                (w, h) = (nw, nh);
            }
            cmd.pipeline_barrier(
                &[],
                &[],
                &[level_barrier(
                    raw,
                    color,
                    (0, count),
                    dst,
                    (read_stages, A::SHADER_SAMPLED_READ, L::SHADER_READ_ONLY_OPTIMAL),
                )],
            );
            Ok(())
        })?;
        Ok(image)
    }
}

impl Context {
    /// Whether optimally tiled images of `format` support all of `features`.
    pub fn format_supports(&self, format: vk::Format, features: vk::FormatFeatureFlags) -> bool {
        // SAFETY: plain query on a live physical device.
        let props = unsafe {
            self.shared
                .inst
                .instance
                .get_physical_device_format_properties(self.shared.physical, format)
        };
        props.optimal_tiling_features.contains(features)
    }

    /// Uploads six tightly packed faces (+X, −X, +Y, −Y, +Z, −Z) of `size`² texels of `format`
    /// as a sampled cube, with a full mip chain when `mips` is set (linear blits over all faces).
    pub fn upload_cube(
        &self,
        name: &str,
        size: u32,
        format: vk::Format,
        faces: &[Vec<u8>; 6],
        mips: bool,
    ) -> Result<Image> {
        let texel = texel_size(format)
            .ok_or_else(|| Error::Unsupported(format!("cube `{name}`: upload of {format:?}")))?;
        let bytes = size as usize * size as usize * texel as usize;
        if let Some(f) = faces.iter().position(|f| f.len() != bytes) {
            return Err(Error::Invalid(format!(
                "cube `{name}`: face {f} has {} bytes, {size}x{size} {format:?} needs {bytes}",
                faces[f].len()
            )));
        }
        let levels = if mips { mip_count(size, size) } else { 1 };
        let image = self.create_image(&ImageDesc {
            name: name.to_string(),
            format,
            extent: vk::Extent2D {
                width: size,
                height: size,
            },
            layers: 6,
            mips: levels,
            usage: vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_DST
                | vk::ImageUsageFlags::TRANSFER_SRC,
            cube: true,
            samples: 1,
        })?;
        let staging = faces
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut b = self.create_buffer(&BufferDesc {
                    name: format!("{name} face {i} (staging)"),
                    size: f.len() as u64,
                    usage: vk::BufferUsageFlags::TRANSFER_SRC,
                    location: MemoryLocation::CpuToGpu,
                })?;
                b.write(0, f)?;
                Ok(b)
            })
            .collect::<Result<Vec<_>>>()?;
        type S = vk::PipelineStageFlags2;
        type A = vk::AccessFlags2;
        type L = vk::ImageLayout;
        let raw = image.raw();
        let color = vk::ImageAspectFlags::COLOR;
        self.submit_async(&format!("upload {name}"), |cmd| {
            cmd.pipeline_barrier(
                &[],
                &[],
                &[level_barrier(
                    raw,
                    color,
                    (0, levels),
                    (S::NONE, A::NONE, L::UNDEFINED),
                    (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
                )],
            );
            for (layer, b) in staging.iter().enumerate() {
                cmd.copy_buffer_to_image(b, &image, layer as u32);
            }
            record_mip_chain(cmd, &image);
            let read = S::VERTEX_SHADER | S::FRAGMENT_SHADER | S::COMPUTE_SHADER;
            cmd.pipeline_barrier(
                &[],
                &[],
                &[level_barrier(
                    raw,
                    color,
                    (0, levels),
                    (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
                    (read, A::SHADER_SAMPLED_READ, L::SHADER_READ_ONLY_OPTIMAL),
                )],
            );
            Ok(())
        })?;
        Ok(image)
    }
}

/// Records the mip chain of a colour image whose every level and layer is in
/// TRANSFER_DST_OPTIMAL after transfer writes (mip 0 holding the picture): linear blits level by
/// level over all layers, leaving every level in TRANSFER_DST_OPTIMAL again, so that a graph
/// pass declaring the image as a transfer destination stays truthful about its state.
pub fn record_mip_chain(cmd: &mut super::Cmd, image: &Image) {
    type S = vk::PipelineStageFlags2;
    type A = vk::AccessFlags2;
    type L = vk::ImageLayout;
    let levels = image.desc().mips;
    if levels < 2 {
        return;
    }
    let raw = image.raw();
    let color = vk::ImageAspectFlags::COLOR;
    let dst = (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL);
    let src = (S::ALL_TRANSFER, A::TRANSFER_READ, L::TRANSFER_SRC_OPTIMAL);
    let e = image.extent();
    let (mut w, mut h) = (e.width as i32, e.height as i32);
    for level in 1..levels {
        cmd.pipeline_barrier(&[], &[], &[level_barrier(raw, color, (level - 1, 1), dst, src)]);
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        cmd.blit_level(raw, image.desc().layers, level - 1, [w, h], level, [nw, nh]);
        (w, h) = (nw, nh);
    }
    // Levels 0..n-1 are sources now, the last one a destination: all back to destinations.
    let back = (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL);
    cmd.pipeline_barrier(&[], &[], &[level_barrier(raw, color, (0, levels - 1), src, back)]);
}

/// Bytes per texel of the formats uploads and readbacks understand (None: not one of them).
pub fn texel_size(format: vk::Format) -> Option<u32> {
    Some(match format {
        vk::Format::R8G8B8A8_UNORM
        | vk::Format::R8G8B8A8_SRGB
        | vk::Format::B8G8R8A8_UNORM
        | vk::Format::B8G8R8A8_SRGB => 4,
        vk::Format::R16G16B16A16_SFLOAT | vk::Format::R16G16B16A16_UNORM => 8,
        vk::Format::R32G32B32A32_SFLOAT => 16,
        vk::Format::R32_SFLOAT | vk::Format::D32_SFLOAT => 4,
        vk::Format::D16_UNORM => 2,
        _ => return None,
    })
}
