//! Presentation to a window (cargo feature `window`): a surface from raw-window-handle handles and a
//! swapchain whose images enter the render graph as external images.
//!
//! Synchronization: one image-available semaphore per frame slot (free again once the slot's
//! previous frame completed, which [`FrameRing::wait_next_slot`] waits for) and one
//! render-finished semaphore per swapchain image (present has no completion signal; the image's
//! next acquire is what proves the semaphore is free). The frame waits for the acquire semaphore
//! at [`ACQUIRE_WAIT_STAGE`], and the graph's first barrier on the image starts from
//! [`SyncState::after_semaphore`] at that same stage, which chains the two.
//!
//! [`FrameRing::record`]: super::FrameRing::record
//! [`SyncState::after_semaphore`]: super::SyncState::after_semaphore

use std::ffi::CStr;

use ash::vk;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};

use super::{Context, Image, ImageDesc, SubmitSync};
use crate::error::{Error, Result, VkResultExt};

/// The stage at which a frame waits for its swapchain image: every stage, so whatever pass
/// touches the image first (a clear, a blit, a draw) is ordered after the acquire.
pub const ACQUIRE_WAIT_STAGE: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::ALL_COMMANDS;

/// How presented images are queued.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PresentMode {
    /// Wait for vertical blank, never tear (always supported; the default).
    Fifo,
    /// Replace the queued image at vertical blank: low latency without tearing.
    Mailbox,
    /// Present at once (may tear).
    Immediate,
}

impl PresentMode {
    fn vk(self) -> vk::PresentModeKHR {
        match self {
            PresentMode::Fifo => vk::PresentModeKHR::FIFO,
            PresentMode::Mailbox => vk::PresentModeKHR::MAILBOX,
            PresentMode::Immediate => vk::PresentModeKHR::IMMEDIATE,
        }
    }
}

/// A window's Vulkan surface.
pub struct Surface {
    ctx: Context,
    loader: ash::khr::surface::Instance,
    raw: vk::SurfaceKHR,
}

impl Surface {
    /// The instance extensions a surface on `display` needs (put them in
    /// [`super::ContextDesc::instance_extensions`]).
    pub fn required_extensions(display: RawDisplayHandle) -> Result<Vec<&'static CStr>> {
        let names =
            ash_window::enumerate_required_extensions(display).vk("surface extensions for this display")?;
        Ok(names
            .iter()
            // SAFETY: ash-window returns pointers to its static, NUL-terminated extension names.
            .map(|&p| unsafe { CStr::from_ptr(p) })
            .collect())
    }

    /// The device extensions presentation needs (`VK_KHR_swapchain`).
    pub fn required_device_extensions() -> Vec<&'static CStr> {
        vec![ash::khr::swapchain::NAME]
    }

    /// Creates the surface of a window. The context must have been created with
    /// [`Surface::required_extensions`] and [`Surface::required_device_extensions`]; its queue
    /// must be able to present to the surface.
    ///
    /// The handles must belong to a window that outlives the surface (keep the window alive until
    /// the surface and its swapchain are dropped).
    pub fn new(ctx: &Context, display: RawDisplayHandle, window: RawWindowHandle) -> Result<Surface> {
        let s = &ctx.shared;
        let inst = &s.inst;
        // SAFETY: the handles come from a live window (the caller's contract above); the instance
        // was created with the extensions ash-window needs for this display (checked by the
        // loader: a missing one fails the call with an error, not UB).
        let raw = unsafe { ash_window::create_surface(&inst.entry, &inst.instance, display, window, None) }
            .vk("vkCreate*SurfaceKHR")?;
        let loader = ash::khr::surface::Instance::new(&inst.entry, &inst.instance);
        let surface = Surface {
            ctx: ctx.clone(),
            loader,
            raw,
        };
        // SAFETY: plain query on live handles.
        let ok = unsafe {
            surface
                .loader
                .get_physical_device_surface_support(s.physical, s.info.queue_family, raw)
        }
        .vk("vkGetPhysicalDeviceSurfaceSupportKHR")?;
        if !ok {
            return Err(Error::Unsupported(format!(
                "{}: its queue family {} cannot present to this window",
                s.info.name, s.info.queue_family
            )));
        }
        Ok(surface)
    }

    /// The surface's current size as the windowing system reports it (None when it leaves the
    /// size to the swapchain).
    pub fn current_extent(&self) -> Result<Option<vk::Extent2D>> {
        let caps = self.capabilities()?;
        Ok((caps.current_extent.width != u32::MAX).then_some(caps.current_extent))
    }

    fn capabilities(&self) -> Result<vk::SurfaceCapabilitiesKHR> {
        // SAFETY: plain query on live handles.
        unsafe {
            self.loader
                .get_physical_device_surface_capabilities(self.ctx.shared.physical, self.raw)
        }
        .vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")
    }
}

impl Drop for Surface {
    fn drop(&mut self) {
        // SAFETY: the swapchain that used it (if any) was destroyed first: a Swapchain owns its
        // Surface and drops it after its own handle.
        unsafe { self.loader.destroy_surface(self.raw, None) };
    }
}

/// An acquired swapchain image: what the frame's submission waits for and signals, and the image.
#[derive(Debug, Clone)]
pub struct Acquired {
    /// Index into [`Swapchain::image`].
    pub index: u32,
    /// Put into [`super::Frame::sync`] of the frame that writes the image.
    pub sync: SubmitSync,
    /// The swapchain no longer matches the surface exactly (still presentable; recreate soon).
    pub suboptimal: bool,
}

/// A swapchain over a [`Surface`], with its images wrapped for the render graph.
pub struct Swapchain {
    ctx: Context,
    loader: ash::khr::swapchain::Device,
    raw: vk::SwapchainKHR,
    images: Vec<Image>,
    /// One per frame slot.
    available: Vec<vk::Semaphore>,
    /// One per swapchain image.
    finished: Vec<vk::Semaphore>,
    format: vk::SurfaceFormatKHR,
    extent: vk::Extent2D,
    mode: vk::PresentModeKHR,
    requested: PresentMode,
    // Declared last: dropped after the swapchain handle.
    surface: Surface,
}

impl Swapchain {
    /// Usage of the swapchain images: the graph blits or draws into them and reads them back for
    /// screenshots.
    pub const USAGE: vk::ImageUsageFlags = vk::ImageUsageFlags::from_raw(
        vk::ImageUsageFlags::COLOR_ATTACHMENT.as_raw()
            | vk::ImageUsageFlags::TRANSFER_DST.as_raw()
            | vk::ImageUsageFlags::TRANSFER_SRC.as_raw(),
    );

    /// A swapchain of `extent` (the window's size in pixels, used where the surface leaves the
    /// size to the swapchain) with `mode` (FIFO, with a logged note, where `mode` is not
    /// supported), for `frames_in_flight` frame slots. The format is 8-bit sRGB (B8G8R8A8 or
    /// R8G8B8A8) in the sRGB colour space. A zero `extent` (a minimised window) is an error: wait
    /// for a non-zero size first.
    pub fn new(
        ctx: &Context,
        surface: Surface,
        extent: vk::Extent2D,
        mode: PresentMode,
        frames_in_flight: usize,
    ) -> Result<Swapchain> {
        let s = &ctx.shared;
        let loader = ash::khr::swapchain::Device::new(&s.inst.instance, &s.device);
        let mut available = Vec::new();
        for i in 0..frames_in_flight.max(1) {
            available.push(semaphore(ctx, &format!("image available {i}"))?);
        }
        let mut sc = Swapchain {
            ctx: ctx.clone(),
            loader,
            raw: vk::SwapchainKHR::null(),
            images: Vec::new(),
            available,
            finished: Vec::new(),
            format: vk::SurfaceFormatKHR::default(),
            extent,
            mode: vk::PresentModeKHR::FIFO,
            requested: mode,
            surface,
        };
        sc.recreate(extent)?;
        Ok(sc)
    }

    /// Rebuilds the swapchain for a new window size (after a resize, `OUT_OF_DATE` or
    /// `SUBOPTIMAL`). Waits for the GPU first. A zero size is an error (see [`Swapchain::new`]).
    pub fn recreate(&mut self, extent: vk::Extent2D) -> Result<()> {
        self.ctx.wait_idle()?;
        let s = &self.ctx.shared;
        // The frames' timeline says their command buffers are done, but not that the
        // presentation engine is done with the semaphores the presents waited on: a device-wide
        // wait retires those too before the old semaphores are destroyed (without it the
        // validation layer intermittently saw `render finished` still in use under load).
        // SAFETY: a live device; no other thread submits to its queue during the call.
        unsafe { s.device.device_wait_idle() }.vk("vkDeviceWaitIdle")?;
        let caps = self.surface.capabilities()?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: extent
                    .width
                    .clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: extent
                    .height
                    .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        if extent.width == 0 || extent.height == 0 {
            return Err(Error::Invalid(
                "the window has no area (minimised): no swapchain of size 0".into(),
            ));
        }
        if !caps.supported_usage_flags.contains(Self::USAGE) {
            return Err(Error::Unsupported(format!(
                "the surface's images do not support {:?} (they support {:?})",
                Self::USAGE,
                caps.supported_usage_flags
            )));
        }
        // SAFETY: plain queries on live handles.
        let formats = unsafe {
            self.surface
                .loader
                .get_physical_device_surface_formats(s.physical, self.surface.raw)
        }
        .vk("vkGetPhysicalDeviceSurfaceFormatsKHR")?;
        let format = [vk::Format::B8G8R8A8_SRGB, vk::Format::R8G8B8A8_SRGB]
            .iter()
            .find_map(|&f| {
                formats
                    .iter()
                    .find(|sf| sf.format == f && sf.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR)
            })
            .copied()
            .ok_or_else(|| {
                Error::Unsupported(format!(
                    "the surface offers no 8-bit sRGB format (it offers {:?})",
                    formats.iter().map(|f| f.format).collect::<Vec<_>>()
                ))
            })?;
        // SAFETY: as above.
        let modes = unsafe {
            self.surface
                .loader
                .get_physical_device_surface_present_modes(s.physical, self.surface.raw)
        }
        .vk("vkGetPhysicalDeviceSurfacePresentModesKHR")?;
        let mode = if modes.contains(&self.requested.vk()) {
            self.requested.vk()
        } else {
            log::warn!(
                "present mode {:?} is not supported by this surface; using FIFO",
                self.requested
            );
            vk::PresentModeKHR::FIFO
        };
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let alpha = [
            vk::CompositeAlphaFlagsKHR::OPAQUE,
            vk::CompositeAlphaFlagsKHR::INHERIT,
            vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
            vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
        ]
        .into_iter()
        .find(|&a| caps.supported_composite_alpha.contains(a))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);
        let old = self.raw;
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface.raw)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(Self::USAGE)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(alpha)
            .present_mode(mode)
            .clipped(true)
            .old_swapchain(old);
        // SAFETY: the create info holds values the surface reported as supported; `old` (if
        // any) is idle (waited above) and retired by this call.
        let raw = unsafe { self.loader.create_swapchain(&info, None) }.vk("vkCreateSwapchainKHR")?;
        // The old images' views go first (they refer to the old swapchain's images), then the old
        // swapchain and its per-image semaphores; the GPU is idle.
        self.images.clear();
        s.collect_idle()?;
        // SAFETY: idle; nothing refers to the old swapchain or its semaphores any more.
        unsafe {
            if old != vk::SwapchainKHR::null() {
                self.loader.destroy_swapchain(old, None);
            }
            for sem in self.finished.drain(..) {
                s.device.destroy_semaphore(sem, None);
            }
        }
        self.raw = raw;
        // SAFETY: `raw` was just created.
        let raws = unsafe { self.loader.get_swapchain_images(raw) }.vk("vkGetSwapchainImagesKHR")?;
        for (i, image) in raws.into_iter().enumerate() {
            let desc = ImageDesc::d2(
                &format!("swapchain image {i}"),
                format.format,
                extent,
                Self::USAGE,
            );
            // SAFETY: a live image of this swapchain, created with exactly `desc`; the swapchain
            // outlives the wrapper (`images` is cleared before the swapchain is destroyed).
            self.images
                .push(unsafe { self.ctx.wrap_external_image(&desc, image) }?);
            self.finished
                .push(semaphore(&self.ctx, &format!("render finished {i}"))?);
        }
        self.format = format;
        self.extent = extent;
        self.mode = mode;
        log::info!(
            "swapchain: {} image(s) {}x{} {:?} {:?}",
            self.images.len(),
            extent.width,
            extent.height,
            format.format,
            mode
        );
        Ok(())
    }

    /// Acquires the next image for the frame being recorded in slot `slot` (inside
    /// [`super::FrameRing::record`], which has waited for the slot's previous frame). `Ok(None)`: the swapchain is out of date; recreate it.
    pub fn acquire(&mut self, slot: usize) -> Result<Option<Acquired>> {
        let available = self.available[slot % self.available.len()];
        // SAFETY: the semaphore is unsignalled: the frame that last waited for it has completed
        // (the caller waited for the slot), and a failed acquire leaves it untouched.
        match unsafe {
            self.loader
                .acquire_next_image(self.raw, u64::MAX, available, vk::Fence::null())
        } {
            Ok((index, suboptimal)) => Ok(Some(Acquired {
                index,
                sync: SubmitSync {
                    wait: vec![(available, ACQUIRE_WAIT_STAGE)],
                    signal: vec![self.finished[index as usize]],
                },
                suboptimal,
            })),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(None),
            Err(e) => Err(Error::vk("vkAcquireNextImageKHR", e)),
        }
    }

    /// Presents an acquired image once the frame that signalled its semaphore completes. Returns
    /// true when the swapchain should be recreated (`OUT_OF_DATE` or `SUBOPTIMAL`).
    pub fn present(&mut self, acquired: &Acquired) -> Result<bool> {
        let waits = [self.finished[acquired.index as usize]];
        let swapchains = [self.raw];
        let indices = [acquired.index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        let queue = self.ctx.shared.queue_guard();
        // SAFETY: the queue is locked; the image was acquired and the frame that signals `waits`
        // has been submitted.
        match unsafe { self.loader.queue_present(*queue, &info) } {
            Ok(suboptimal) => Ok(suboptimal || acquired.suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(true),
            Err(e) => Err(Error::vk("vkQueuePresentKHR", e)),
        }
    }

    /// Swapchain image `index`, to import into the graph with
    /// [`crate::graph::RenderGraph::import_external_image`].
    pub fn image(&self, index: u32) -> &Image {
        &self.images[index as usize]
    }

    /// The images' size.
    pub fn extent(&self) -> vk::Extent2D {
        self.extent
    }

    /// The images' format.
    pub fn format(&self) -> vk::Format {
        self.format.format
    }

    /// The present mode in use.
    pub fn present_mode(&self) -> vk::PresentModeKHR {
        self.mode
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        let _ = self.ctx.wait_idle();
        self.images.clear();
        let s = &self.ctx.shared;
        // As in `recreate`: the presents' semaphore waits are retired device-wide too.
        // SAFETY: a live device; no other thread submits to its queue during the call.
        let _ = unsafe { s.device.device_wait_idle() };
        let _ = s.collect_idle();
        // SAFETY: the GPU is idle and the image views are destroyed; nothing uses these handles.
        unsafe {
            self.loader.destroy_swapchain(self.raw, None);
            for sem in self.available.drain(..).chain(self.finished.drain(..)) {
                s.device.destroy_semaphore(sem, None);
            }
        }
    }
}

fn semaphore(ctx: &Context, name: &str) -> Result<vk::Semaphore> {
    let s = &ctx.shared;
    // SAFETY: valid create info on a live device.
    let sem = unsafe {
        s.device
            .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
    }
    .vk("vkCreateSemaphore")?;
    s.name(sem, name);
    Ok(sem)
}
