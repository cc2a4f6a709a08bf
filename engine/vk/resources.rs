//! RAII buffers, images (with their views) and samplers.
//!
//! Dropping one never destroys it on the spot: its handles retire into the context's list, tagged
//! with the next timeline value, and are destroyed once the GPU has passed it.

use std::sync::Arc;

use ash::vk;

use super::sync::aspect_of;
use super::{Mem, MemoryLocation, Retired, Shared};
use crate::error::{Error, Result, VkResultExt};

/// Description of a buffer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BufferDesc {
    /// Debug name (object name and allocation name).
    pub name: String,
    /// Size in bytes (> 0).
    pub size: u64,
    /// Usage flags.
    pub usage: vk::BufferUsageFlags,
    /// Where the memory lives.
    pub location: MemoryLocation,
}

/// A buffer and its memory.
pub struct Buffer {
    shared: Arc<Shared>,
    raw: vk::Buffer,
    mem: Option<Mem>,
    size: u64,
    name: String,
}

impl std::fmt::Debug for Buffer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Buffer")
            .field("name", &self.name)
            .field("size", &self.size)
            .finish()
    }
}

impl super::Context {
    /// Creates a buffer and binds memory to it.
    pub fn create_buffer(&self, desc: &BufferDesc) -> Result<Buffer> {
        if desc.size == 0 {
            return Err(Error::Invalid(format!("buffer `{}` has size 0", desc.name)));
        }
        let s = &self.shared;
        let info = vk::BufferCreateInfo::default()
            .size(desc.size)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { s.device.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        // SAFETY: `raw` was just created from this device.
        let req = unsafe { s.device.get_buffer_memory_requirements(raw) };
        let mem = match s.allocate(&desc.name, req, desc.location, true) {
            Ok(m) => m,
            Err(e) => {
                s.retire(Retired::Buffer(raw, None));
                return Err(e);
            }
        };
        // SAFETY: the allocation satisfies `req`; the buffer has no memory bound yet.
        let bound = unsafe {
            s.device
                .bind_buffer_memory(raw, mem.alloc.memory(), mem.alloc.offset())
        };
        if let Err(e) = bound {
            s.retire(Retired::Buffer(raw, Some(mem)));
            return Err(Error::vk("vkBindBufferMemory", e));
        }
        s.name(raw, &desc.name);
        Ok(Buffer {
            shared: s.clone(),
            raw,
            mem: Some(mem),
            size: desc.size,
            name: desc.name.clone(),
        })
    }
}

impl Buffer {
    /// The raw handle.
    pub fn raw(&self) -> vk::Buffer {
        self.raw
    }
    /// Size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }
    /// Debug name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Host view of the memory, for host-visible buffers.
    pub fn mapped(&self) -> Option<&[u8]> {
        let m = self.mem.as_ref()?;
        m.alloc.mapped_slice().map(|s| &s[..self.size as usize])
    }
    /// Copies `data` into a host-visible buffer at `offset`.
    pub fn write(&mut self, offset: u64, data: &[u8]) -> Result<()> {
        let name = self.name.clone();
        let size = self.size;
        let m = self
            .mem
            .as_mut()
            .and_then(|m| m.alloc.mapped_slice_mut())
            .ok_or_else(|| Error::Invalid(format!("buffer `{name}` is not host-visible")))?;
        let end = offset
            .checked_add(data.len() as u64)
            .filter(|&e| e <= size)
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "write of {} bytes at {offset} overflows buffer `{name}` ({size} bytes)",
                    data.len()
                ))
            })?;
        m[offset as usize..end as usize].copy_from_slice(data);
        Ok(())
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        self.shared.retire(Retired::Buffer(self.raw, self.mem.take()));
    }
}

/// Description of an image.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ImageDesc {
    /// Debug name.
    pub name: String,
    /// Pixel format.
    pub format: vk::Format,
    /// Size of mip 0.
    pub extent: vk::Extent2D,
    /// Array layers (6 for a cube).
    pub layers: u32,
    /// Mip levels.
    pub mips: u32,
    /// Usage flags.
    pub usage: vk::ImageUsageFlags,
    /// Cube-compatible (needs `layers` a multiple of 6).
    pub cube: bool,
    /// Samples per pixel (1, or a count of the device's `framebuffer*SampleCounts`; more than 1
    /// needs one mip and no cube).
    pub samples: u32,
}

impl ImageDesc {
    /// A single-layer, single-mip 2D image.
    pub fn d2(name: &str, format: vk::Format, extent: vk::Extent2D, usage: vk::ImageUsageFlags) -> Self {
        Self {
            name: name.to_string(),
            format,
            extent,
            layers: 1,
            mips: 1,
            usage,
            cube: false,
            samples: 1,
        }
    }
}

/// An image, its memory, a default view over all layers and mips, and one view per layer.
pub struct Image {
    shared: Arc<Shared>,
    raw: vk::Image,
    view: vk::ImageView,
    /// 2D-array view over all layers of a cube (attachments cannot use a cube view).
    array_view: vk::ImageView,
    /// A one-layer sampled depth image's 2D-array view (shaders read every 2D shadow map as an
    /// array, cascaded or not).
    sampled_array: vk::ImageView,
    layer_views: Vec<vk::ImageView>,
    /// Storage images with several mips: per mip, a view of that mip over all layers (2D array
    /// for layered images), for compute passes that write one mip at a time.
    mip_views: Vec<vk::ImageView>,
    mem: Option<Mem>,
    desc: ImageDesc,
    /// Owned elsewhere (a swapchain image): dropping destroys only the views.
    external: bool,
}

impl std::fmt::Debug for Image {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Image").field("desc", &self.desc).finish()
    }
}

impl super::Context {
    /// Creates an image with device-local memory and its views.
    pub fn create_image(&self, desc: &ImageDesc) -> Result<Image> {
        let s = &self.shared;
        let limits = &s.info.limits;
        let e = desc.extent;
        if e.width == 0 || e.height == 0 || desc.layers == 0 || desc.mips == 0 {
            return Err(Error::Invalid(format!(
                "image `{}`: empty extent {}x{}, {} layer(s), {} mip(s)",
                desc.name, e.width, e.height, desc.layers, desc.mips
            )));
        }
        let max = if desc.cube {
            limits.max_image_dimension_cube
        } else {
            limits.max_image_dimension2_d
        };
        if e.width > max || e.height > max {
            return Err(Error::Unsupported(format!(
                "image `{}`: {}x{} exceeds the device limit of {max}",
                desc.name, e.width, e.height
            )));
        }
        if desc.samples != 1 {
            let counts = sample_counts_for(limits, desc.format, desc.usage);
            if desc.mips != 1
                || desc.cube
                || !desc.samples.is_power_of_two()
                || !counts.contains(&desc.samples)
            {
                return Err(Error::Unsupported(format!(
                    "image `{}`: {} samples per pixel with {} mip(s){}: the device supports {:?} for {:?} with usage {:?} (one mip, no cube)",
                    desc.name,
                    desc.samples,
                    desc.mips,
                    if desc.cube { ", cube" } else { "" },
                    counts,
                    desc.format,
                    desc.usage
                )));
            }
        }
        if desc.cube && desc.layers % 6 != 0 {
            return Err(Error::Invalid(format!(
                "image `{}`: a cube needs a multiple of 6 layers, not {}",
                desc.name, desc.layers
            )));
        }
        // SAFETY: plain query.
        let fmt = unsafe {
            s.inst
                .instance
                .get_physical_device_format_properties(s.physical, desc.format)
        };
        let needed = format_features_for(desc.usage);
        if !fmt.optimal_tiling_features.contains(needed) {
            return Err(Error::Unsupported(format!(
                "image `{}`: format {:?} lacks {:?} for usage {:?}",
                desc.name,
                desc.format,
                needed & !fmt.optimal_tiling_features,
                desc.usage
            )));
        }
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: e.width,
                height: e.height,
                depth: 1,
            })
            .mip_levels(desc.mips)
            .array_layers(desc.layers)
            .samples(vk::SampleCountFlags::from_raw(desc.samples))
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .flags(if desc.cube {
                vk::ImageCreateFlags::CUBE_COMPATIBLE
            } else {
                vk::ImageCreateFlags::empty()
            });
        // SAFETY: valid create info (limits and format support checked above).
        let raw = unsafe { s.device.create_image(&info, None) }.vk("vkCreateImage")?;
        // SAFETY: `raw` was just created from this device.
        let req = unsafe { s.device.get_image_memory_requirements(raw) };
        let mem = match s.allocate(&desc.name, req, MemoryLocation::GpuOnly, false) {
            Ok(m) => m,
            Err(e) => {
                s.retire(Retired::Image(raw, Vec::new(), None));
                return Err(e);
            }
        };
        // SAFETY: the allocation satisfies `req`.
        if let Err(e) = unsafe {
            s.device
                .bind_image_memory(raw, mem.alloc.memory(), mem.alloc.offset())
        } {
            s.retire(Retired::Image(raw, Vec::new(), Some(mem)));
            return Err(Error::vk("vkBindImageMemory", e));
        }
        s.name(raw, &desc.name);
        let mut image = Image {
            shared: s.clone(),
            raw,
            view: vk::ImageView::null(),
            array_view: vk::ImageView::null(),
            sampled_array: vk::ImageView::null(),
            layer_views: Vec::new(),
            mip_views: Vec::new(),
            mem: Some(mem),
            desc: desc.clone(),
            external: false,
        };
        let view_type = if desc.cube && desc.layers == 6 {
            vk::ImageViewType::CUBE
        } else if desc.layers > 1 {
            vk::ImageViewType::TYPE_2D_ARRAY
        } else {
            vk::ImageViewType::TYPE_2D
        };
        // Views need a usage that views serve; a transfer-only image has none.
        let view_usage = vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::COLOR_ATTACHMENT
            | vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
            | vk::ImageUsageFlags::INPUT_ATTACHMENT;
        if !desc.usage.intersects(view_usage) {
            return Ok(image);
        }
        image.view = image.make_view(view_type, 0, desc.layers, desc.mips, &desc.name)?;
        if view_type == vk::ImageViewType::CUBE {
            image.array_view = image.make_view(
                vk::ImageViewType::TYPE_2D_ARRAY,
                0,
                desc.layers,
                1,
                &format!("{} array", desc.name),
            )?;
        }
        if view_type == vk::ImageViewType::TYPE_2D
            && desc.usage.contains(vk::ImageUsageFlags::SAMPLED)
            && super::sync::is_depth_format(desc.format)
        {
            image.sampled_array = image.make_view(
                vk::ImageViewType::TYPE_2D_ARRAY,
                0,
                1,
                desc.mips,
                &format!("{} array", desc.name),
            )?;
        }
        if desc.usage.contains(vk::ImageUsageFlags::STORAGE) && desc.mips > 1 {
            let ty = if desc.layers > 1 {
                vk::ImageViewType::TYPE_2D_ARRAY
            } else {
                vk::ImageViewType::TYPE_2D
            };
            for m in 0..desc.mips {
                let v = image.make_view_at(ty, 0, desc.layers, m, 1, &format!("{} mip {m}", desc.name))?;
                image.mip_views.push(v);
            }
        }
        if desc.layers > 1 {
            for l in 0..desc.layers {
                let v = image.make_view(
                    vk::ImageViewType::TYPE_2D,
                    l,
                    1,
                    1,
                    &format!("{} layer {l}", desc.name),
                )?;
                image.layer_views.push(v);
            }
        }
        Ok(image)
    }
}

impl super::Context {
    /// Wraps a 2D image this context's device created but the engine does not own (a swapchain
    /// image, an image shared with another renderer) with a view, so it can enter the render
    /// graph like any other image. Dropping the wrapper destroys only the view.
    ///
    /// # Safety
    /// `raw` must be a live single-mip, single-layer 2D image of this context's device, created
    /// with `desc.format`, `desc.extent` and at least `desc.usage`, and it must outlive the
    /// wrapper and every frame that uses it.
    pub unsafe fn wrap_external_image(&self, desc: &ImageDesc, raw: vk::Image) -> Result<Image> {
        let s = &self.shared;
        s.name(raw, &desc.name);
        let mut image = Image {
            shared: s.clone(),
            raw,
            view: vk::ImageView::null(),
            array_view: vk::ImageView::null(),
            sampled_array: vk::ImageView::null(),
            layer_views: Vec::new(),
            mip_views: Vec::new(),
            mem: None,
            desc: ImageDesc {
                layers: 1,
                mips: 1,
                cube: false,
                ..desc.clone()
            },
            external: true,
        };
        if desc.usage.intersects(
            vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::STORAGE
                | vk::ImageUsageFlags::COLOR_ATTACHMENT,
        ) {
            image.view = image.make_view(vk::ImageViewType::TYPE_2D, 0, 1, 1, &desc.name)?;
        }
        Ok(image)
    }
}

/// The sample counts an image of `format` with `usage` may have on a device with `limits`
/// (framebuffer counts for attachments, sampled-image counts for sampling, storage counts for
/// storage), as numbers.
pub fn sample_counts_for(
    limits: &vk::PhysicalDeviceLimits,
    format: vk::Format,
    usage: vk::ImageUsageFlags,
) -> Vec<u32> {
    let depth = super::sync::is_depth_format(format);
    let mut flags = vk::SampleCountFlags::from_raw(0x7f);
    if usage.contains(vk::ImageUsageFlags::COLOR_ATTACHMENT) {
        flags &= limits.framebuffer_color_sample_counts;
    }
    if usage.contains(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT) {
        flags &= limits.framebuffer_depth_sample_counts;
    }
    if usage.contains(vk::ImageUsageFlags::SAMPLED) {
        flags &= if depth {
            limits.sampled_image_depth_sample_counts
        } else {
            limits.sampled_image_color_sample_counts
        };
    }
    if usage.contains(vk::ImageUsageFlags::STORAGE) {
        flags &= limits.storage_image_sample_counts;
    }
    (0..7)
        .map(|b| 1u32 << b)
        .filter(|&c| flags.contains(vk::SampleCountFlags::from_raw(c)))
        .collect()
}

/// Format features an image with `usage` needs.
fn format_features_for(usage: vk::ImageUsageFlags) -> vk::FormatFeatureFlags {
    let mut f = vk::FormatFeatureFlags::empty();
    let pairs = [
        (
            vk::ImageUsageFlags::SAMPLED,
            vk::FormatFeatureFlags::SAMPLED_IMAGE,
        ),
        (
            vk::ImageUsageFlags::STORAGE,
            vk::FormatFeatureFlags::STORAGE_IMAGE,
        ),
        (
            vk::ImageUsageFlags::COLOR_ATTACHMENT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT,
        ),
        (
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT,
        ),
        (
            vk::ImageUsageFlags::TRANSFER_SRC,
            vk::FormatFeatureFlags::TRANSFER_SRC,
        ),
        (
            vk::ImageUsageFlags::TRANSFER_DST,
            vk::FormatFeatureFlags::TRANSFER_DST,
        ),
    ];
    for (u, feat) in pairs {
        if usage.contains(u) {
            f |= feat;
        }
    }
    f
}

impl Image {
    fn make_view(
        &self,
        ty: vk::ImageViewType,
        base_layer: u32,
        layers: u32,
        levels: u32,
        name: &str,
    ) -> Result<vk::ImageView> {
        self.make_view_at(ty, base_layer, layers, 0, levels, name)
    }

    fn make_view_at(
        &self,
        ty: vk::ImageViewType,
        base_layer: u32,
        layers: u32,
        base_mip: u32,
        levels: u32,
        name: &str,
    ) -> Result<vk::ImageView> {
        let info = vk::ImageViewCreateInfo::default()
            .image(self.raw)
            .view_type(ty)
            .format(self.desc.format)
            .subresource_range(vk::ImageSubresourceRange {
                aspect_mask: aspect_of(self.desc.format),
                base_mip_level: base_mip,
                level_count: levels,
                base_array_layer: base_layer,
                layer_count: layers,
            });
        // SAFETY: the image is alive and the range lies within it.
        let v = unsafe { self.shared.device.create_image_view(&info, None) }.vk("vkCreateImageView")?;
        self.shared.name(v, name);
        Ok(v)
    }
    /// The raw handle.
    pub fn raw(&self) -> vk::Image {
        self.raw
    }
    /// The view over all layers and mips (2D, 2D array, or cube); null for transfer-only images.
    pub fn view(&self) -> vk::ImageView {
        self.view
    }
    /// The view to render all layers into: the 2D-array view of a cube (mip 0), else
    /// [`Image::view`].
    pub fn attachment_view(&self) -> vk::ImageView {
        if self.array_view != vk::ImageView::null() {
            self.array_view
        } else {
            self.view
        }
    }

    /// The 2D-array view over all layers and mips of a 2D depth image (one layer or several):
    /// how the lighting samples shadow maps. Other images: [`Image::view`].
    pub fn sampled_array_view(&self) -> vk::ImageView {
        if self.sampled_array != vk::ImageView::null() {
            self.sampled_array
        } else {
            self.view
        }
    }

    /// The 2D view of mip 0 of one layer (the default view for single-layer images).
    pub fn layer_view(&self, layer: u32) -> vk::ImageView {
        self.layer_views.get(layer as usize).copied().unwrap_or(self.view)
    }
    /// The view of mip `mip` over all layers (2D array for a layered image) of a storage image
    /// with several mips; otherwise (mip 0 of a single-mip image) [`Image::attachment_view`].
    pub fn mip_view(&self, mip: u32) -> vk::ImageView {
        self.mip_views
            .get(mip as usize)
            .copied()
            .unwrap_or_else(|| self.attachment_view())
    }
    /// The description it was created from.
    pub fn desc(&self) -> &ImageDesc {
        &self.desc
    }
    /// Format.
    pub fn format(&self) -> vk::Format {
        self.desc.format
    }
    /// Extent of mip 0.
    pub fn extent(&self) -> vk::Extent2D {
        self.desc.extent
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        let mut views = std::mem::take(&mut self.layer_views);
        views.append(&mut self.mip_views);
        for v in [self.view, self.array_view, self.sampled_array] {
            if v != vk::ImageView::null() {
                views.push(v);
            }
        }
        let raw = if self.external {
            vk::Image::null()
        } else {
            self.raw
        };
        self.shared.retire(Retired::Image(raw, views, self.mem.take()));
    }
}

/// Description of a sampler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplerDesc {
    /// Magnification and minification filter.
    ///
    /// Default: `vk::Filter::LINEAR`.
    pub filter: vk::Filter,
    /// Mip filter.
    ///
    /// Default: `vk::SamplerMipmapMode::LINEAR`.
    pub mipmap: vk::SamplerMipmapMode,
    /// Address mode for u (and v and w unless `address_v` is set).
    ///
    /// Default: `vk::SamplerAddressMode::REPEAT`.
    pub address: vk::SamplerAddressMode,
    /// Address mode for v, when it differs from u.
    ///
    /// Default: `None`.
    pub address_v: Option<vk::SamplerAddressMode>,
    /// Highest mip level used (None: all).
    ///
    /// Default: `None`.
    pub max_lod: Option<f32>,
    /// Depth comparison (shadow samplers).
    ///
    /// Default: `None`.
    pub compare: Option<vk::CompareOp>,
    /// Anisotropy (1 disables; clamped to the device limit, ignored without the feature).
    ///
    /// Default: `1.0`.
    pub anisotropy: f32,
    /// Border colour for CLAMP_TO_BORDER.
    ///
    /// Default: `vk::BorderColor::FLOAT_OPAQUE_WHITE`.
    pub border: vk::BorderColor,
}

impl Default for SamplerDesc {
    fn default() -> Self {
        Self {
            filter: vk::Filter::LINEAR,
            mipmap: vk::SamplerMipmapMode::LINEAR,
            address: vk::SamplerAddressMode::REPEAT,
            address_v: None,
            max_lod: None,
            compare: None,
            anisotropy: 1.0,
            border: vk::BorderColor::FLOAT_OPAQUE_WHITE,
        }
    }
}

/// A sampler.
pub struct Sampler {
    shared: Arc<Shared>,
    raw: vk::Sampler,
}

impl super::Context {
    /// Creates a sampler.
    pub fn create_sampler(&self, name: &str, d: &SamplerDesc) -> Result<Sampler> {
        let s = &self.shared;
        let aniso = s.info.features.sampler_anisotropy && d.anisotropy > 1.0;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(d.filter)
            .min_filter(d.filter)
            .mipmap_mode(d.mipmap)
            .address_mode_u(d.address)
            .address_mode_v(d.address_v.unwrap_or(d.address))
            .address_mode_w(d.address)
            .anisotropy_enable(aniso)
            .max_anisotropy(if aniso {
                d.anisotropy.min(s.info.limits.max_sampler_anisotropy)
            } else {
                1.0
            })
            .compare_enable(d.compare.is_some())
            .compare_op(d.compare.unwrap_or(vk::CompareOp::ALWAYS))
            .min_lod(0.0)
            .max_lod(d.max_lod.unwrap_or(vk::LOD_CLAMP_NONE))
            .border_color(d.border);
        // SAFETY: valid create info; anisotropy only with the feature enabled.
        let raw = unsafe { s.device.create_sampler(&info, None) }.vk("vkCreateSampler")?;
        s.name(raw, name);
        Ok(Sampler {
            shared: s.clone(),
            raw,
        })
    }
}

impl std::fmt::Debug for Sampler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Sampler").field(&self.raw).finish()
    }
}

impl Sampler {
    /// The raw handle.
    pub fn raw(&self) -> vk::Sampler {
        self.raw
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        self.shared.retire(Retired::Sampler(self.raw));
    }
}
