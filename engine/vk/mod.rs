//! The thin Vulkan layer: the only module with `unsafe` code.
//!
//! `ash` types stay visible. What this layer adds is ownership (RAII objects that retire into a
//! timeline-tagged list and are destroyed only once the GPU has passed the submission that may use
//! them), errors as values, validation counting, and a few helpers (staging upload, readback,
//! pipelines for dynamic rendering, push descriptors, timestamps, debug names).
//!
//! Invariants kept here so that the wrappers can be safe to call:
//! - every handle a wrapper passes to Vulkan belongs to a live object of the same [`Context`];
//! - objects are never destroyed while a submission that may use them is pending (retire list);
//! - the single queue is externally synchronised by a mutex.
//!
//! Misuse that Vulkan defines as invalid (a wrong layout, a missing barrier) is not prevented by
//! types; it is what the validation layer, enabled in every test, reports.

mod cmd;
mod counting_alloc;
mod device;
mod frame;
mod host_heap;
mod instance;
mod pipeline;
mod pipeline_cache;
mod query;
mod resources;
pub mod sync;
mod texture;
pub mod workarounds;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use ash::vk;
use gpu_allocator::vulkan::{Allocation, Allocator, AllocatorCreateDesc};

use crate::error::{Error, Result, VkResultExt};

pub use cmd::{Cmd, Descriptor};
/// A benchmark and test hook (heap allocations per frame), not part of the engine's API.
#[doc(hidden)]
pub use counting_alloc::CountingAlloc;
pub use device::{DeviceInfo, OptionalFeatures};
pub use frame::{Frame, FrameRing};
pub use gpu_allocator::MemoryLocation;
pub use host_heap::HostHeap;
pub use instance::{Messages, ALLOWED_MESSAGE_IDS};
pub use pipeline::{
    cache_header_matches, reflected_bindings, Binding, BindingKind, Blend, ComputePipelineDesc,
    GraphicsPipelineDesc, Multisample, Pipeline, VertexAttribute,
};
pub use query::{PassTiming, TimestampPool};
pub use workarounds::{Workaround, Workarounds};
#[cfg(feature = "window")]
mod swapchain;
#[cfg(feature = "window")]
#[cfg_attr(docsrs, doc(cfg(feature = "window")))]
pub use swapchain::{Acquired, PresentMode, Surface, Swapchain, ACQUIRE_WAIT_STAGE};

pub use resources::{Buffer, BufferDesc, Image, ImageDesc, Sampler, SamplerDesc};
pub use sync::{Access, AccessInfo, Barrier, SyncState};
pub use texture::{mip_count, record_mip_chain, texel_size};

/// How long a CPU wait on the GPU may take before it is reported as an error instead of a hang.
const GPU_TIMEOUT_NS: u64 = 30_000_000_000;

/// Options for [`Context::new`].
#[derive(Debug, Clone)]
pub struct ContextDesc {
    /// Application name reported to the driver.
    ///
    /// Default: `"texmap".into()`.
    pub app_name: String,
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronization validation.
    ///
    /// Default: `validation_requested_by_env()` (on when `ENGINE_VALIDATION=1`).
    pub validation: bool,
    /// Device request: an index or a name fragment (else `ENGINE_DEVICE`, else automatic).
    ///
    /// Default: `None`.
    pub device: Option<String>,
    /// Where to keep the pipeline cache; `None` disables the on-disk cache.
    ///
    /// Default: `default_cache_dir()` (`ENGINE_PIPELINE_CACHE_DIR`, else the user's cache
    /// folder's `texmap`).
    pub pipeline_cache_dir: Option<PathBuf>,
    /// Instance extensions to enable besides the engine's own (e.g. `VK_KHR_surface` and the
    /// platform's surface extension); one the loader lacks is an [`Error::Unsupported`] naming it.
    ///
    /// Default: `Vec::new()`.
    pub instance_extensions: Vec<&'static std::ffi::CStr>,
    /// Device extensions to enable besides the engine's own (e.g. `VK_KHR_swapchain`); devices
    /// without them are not selected, and the error lists what each device lacks.
    ///
    /// Default: `Vec::new()`.
    pub device_extensions: Vec<&'static std::ffi::CStr>,
    /// Vulkan 1.0 core device features to enable besides the engine's own, by their Vulkan names
    /// (`"wideLines"`, `"shaderInt64"`, ...); devices without them are not selected, and an
    /// unknown name is an error listing the known ones.
    ///
    /// Default: `Vec::new()`.
    pub device_features: Vec<&'static str>,
    /// Whether to tune the process's `malloc` for a CPU driver (see [`HostHeap`]): a
    /// process-wide setting, so the library leaves it alone unless the program opts in
    /// (`HostHeap::Auto`, as the samples and the bench do). `ENGINE_HOST_HEAP`, when set,
    /// overrides it.
    ///
    /// Default: `HostHeap::System`.
    pub host_heap: HostHeap,
}

impl Default for ContextDesc {
    fn default() -> Self {
        Self {
            app_name: "texmap".into(),
            validation: validation_requested_by_env(),
            device: None,
            pipeline_cache_dir: default_cache_dir(),
            instance_extensions: Vec::new(),
            device_extensions: Vec::new(),
            device_features: Vec::new(),
            host_heap: HostHeap::System,
        }
    }
}

/// `ENGINE_VALIDATION=1` turns validation on for every context created with defaults.
pub fn validation_requested_by_env() -> bool {
    matches!(
        std::env::var("ENGINE_VALIDATION").as_deref(),
        Ok("1") | Ok("true") | Ok("on")
    )
}

/// `ENGINE_PIPELINE_CACHE_DIR`, else `$XDG_CACHE_HOME/texmap`, else `$HOME/.cache/texmap`.
pub fn default_cache_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("ENGINE_PIPELINE_CACHE_DIR") {
        return if d.is_empty() { None } else { Some(d.into()) };
    }
    if let Ok(d) = std::env::var("XDG_CACHE_HOME") {
        if !d.is_empty() {
            return Some(PathBuf::from(d).join("texmap"));
        }
    }
    std::env::var("HOME")
        .ok()
        .filter(|h| !h.is_empty())
        .map(|h| PathBuf::from(h).join(".cache").join("texmap"))
}

/// An allocation and its entry in the live list.
pub(crate) struct Mem {
    pub alloc: Allocation,
    pub id: u64,
}

/// A handle waiting for the GPU to pass `value` on the timeline before it is destroyed.
/// Binary semaphores a frame's submission waits for and signals besides the timeline (a
/// swapchain's image-available and render-finished semaphores).
#[derive(Debug, Clone, Default)]
pub struct SubmitSync {
    /// Semaphores to wait for, each before the given stages.
    pub wait: Vec<(vk::Semaphore, vk::PipelineStageFlags2)>,
    /// Semaphores to signal when the frame's commands complete.
    pub signal: Vec<vk::Semaphore>,
}

pub(crate) enum Retired {
    Buffer(vk::Buffer, Option<Mem>),
    Image(vk::Image, Vec<vk::ImageView>, Option<Mem>),
    Sampler(vk::Sampler),
    Pipeline(vk::Pipeline, vk::PipelineLayout, vk::DescriptorSetLayout),
    QueryPool(vk::QueryPool),
    CommandPool(vk::CommandPool),
}

pub(crate) struct Shared {
    pub inst: instance::InstanceParts,
    pub physical: vk::PhysicalDevice,
    pub info: DeviceInfo,
    pub device: ash::Device,
    pub queue: Mutex<vk::Queue>,
    pub push: ash::khr::push_descriptor::Device,
    pub debug: Option<ash::ext::debug_utils::Device>,
    pub allocator: Mutex<Option<Allocator>>,
    pub live: Mutex<HashMap<u64, String>>,
    pub next_alloc_id: AtomicU64,
    pub retired: Mutex<Vec<(u64, Retired)>>,
    pub timeline: vk::Semaphore,
    /// Highest timeline value submitted so far.
    pub submitted: AtomicU64,
    pub pipeline_cache: vk::PipelineCache,
    pub cache_path: Option<PathBuf>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    /// Names a Vulkan object for debuggers and validation messages.
    pub fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(debug) = &self.debug else { return };
        let Ok(name) = std::ffi::CString::new(name) else {
            return;
        };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: the handle belongs to this device; naming has no other effect.
        let _ = unsafe { debug.set_debug_utils_object_name(&info) };
    }

    /// Queues `r` for destruction once the next submission has completed.
    pub fn retire(&self, r: Retired) {
        let tag = self.submitted.load(Ordering::SeqCst) + 1;
        lock(&self.retired).push((tag, r));
    }

    /// Queues `r` for destruction once timeline value `tag` has completed.
    pub fn retire_at(&self, tag: u64, r: Retired) {
        lock(&self.retired).push((tag, r));
    }

    pub fn completed(&self) -> Result<u64> {
        // SAFETY: the timeline semaphore is owned by this device.
        unsafe { self.device.get_semaphore_counter_value(self.timeline) }.vk("vkGetSemaphoreCounterValue")
    }

    /// Destroys every retired object whose tag the GPU has passed.
    pub fn collect(&self) -> Result<()> {
        let done = self.completed()?;
        let ready: Vec<Retired> = {
            let mut list = lock(&self.retired);
            let (ready, keep): (Vec<_>, Vec<_>) = list.drain(..).partition(|(t, _)| *t <= done);
            *list = keep;
            ready.into_iter().map(|(_, r)| r).collect()
        };
        for r in ready {
            self.destroy(r);
        }
        Ok(())
    }

    /// Waits for every submission, then destroys everything retired, whatever its tag (objects
    /// retired after the last submission are not referenced by any either).
    #[cfg(feature = "window")]
    #[cfg_attr(docsrs, doc(cfg(feature = "window")))]
    pub fn collect_idle(&self) -> Result<()> {
        self.wait_value(self.submitted.load(Ordering::SeqCst))?;
        let all: Vec<Retired> = lock(&self.retired).drain(..).map(|(_, r)| r).collect();
        for r in all {
            self.destroy(r);
        }
        Ok(())
    }

    /// The queue, locked (presentation submits to it too).
    #[cfg(feature = "window")]
    #[cfg_attr(docsrs, doc(cfg(feature = "window")))]
    pub fn queue_guard(&self) -> MutexGuard<'_, vk::Queue> {
        lock(&self.queue)
    }

    fn destroy(&self, r: Retired) {
        let d = &self.device;
        // SAFETY: each handle was created from this device, is no longer referenced by any pending
        // submission (its retire tag has completed, or the device is idle), and is destroyed once.
        unsafe {
            match r {
                Retired::Buffer(b, a) => {
                    d.destroy_buffer(b, None);
                    self.free(a);
                }
                Retired::Image(i, views, a) => {
                    for v in views {
                        d.destroy_image_view(v, None);
                    }
                    // A null image: the views of an image owned elsewhere (a swapchain's).
                    if i != vk::Image::null() {
                        d.destroy_image(i, None);
                    }
                    self.free(a);
                }
                Retired::Sampler(s) => d.destroy_sampler(s, None),
                Retired::Pipeline(p, l, s) => {
                    d.destroy_pipeline(p, None);
                    d.destroy_pipeline_layout(l, None);
                    d.destroy_descriptor_set_layout(s, None);
                }
                Retired::QueryPool(q) => d.destroy_query_pool(q, None),
                Retired::CommandPool(p) => d.destroy_command_pool(p, None),
            }
        }
    }

    fn free(&self, m: Option<Mem>) {
        let Some(m) = m else { return };
        lock(&self.live).remove(&m.id);
        if let Some(alloc) = lock(&self.allocator).as_mut() {
            if let Err(e) = alloc.free(m.alloc) {
                log::error!("gpu-allocator free failed: {e}");
            }
        }
    }

    /// Allocates memory for a resource and remembers it for the leak report.
    pub fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
    ) -> Result<Mem> {
        let mut guard = lock(&self.allocator);
        let alloc = guard
            .as_mut()
            .ok_or_else(|| Error::Invalid("allocator already shut down".into()))?;
        let a = alloc
            .allocate(&gpu_allocator::vulkan::AllocationCreateDesc {
                name,
                requirements,
                location,
                linear,
                allocation_scheme: gpu_allocator::vulkan::AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|source| Error::Alloc {
                name: name.to_string(),
                source,
            })?;
        let id = self.next_alloc_id.fetch_add(1, Ordering::Relaxed);
        lock(&self.live).insert(id, name.to_string());
        Ok(Mem { alloc: a, id })
    }

    /// Waits until the timeline reaches `value`.
    pub fn wait_value(&self, value: u64) -> Result<()> {
        if value == 0 {
            return Ok(());
        }
        let sems = [self.timeline];
        let values = [value];
        let info = vk::SemaphoreWaitInfo::default().semaphores(&sems).values(&values);
        // SAFETY: the semaphore is owned by this device.
        match unsafe { self.device.wait_semaphores(&info, GPU_TIMEOUT_NS) } {
            Ok(()) => Ok(()),
            Err(vk::Result::TIMEOUT) => Err(Error::Vk {
                call: "vkWaitSemaphores (GPU did not finish within 30 s)",
                result: vk::Result::TIMEOUT,
            }),
            Err(e) => Err(Error::vk("vkWaitSemaphores", e)),
        }
    }

    /// Submits one command buffer, signalling the next timeline value; returns that value.
    pub fn submit(&self, cmd: vk::CommandBuffer) -> Result<u64> {
        self.submit_with(cmd, &SubmitSync::default())
    }

    /// [`Shared::submit`], also waiting for and signalling the binary semaphores of `sync`.
    pub fn submit_with(&self, cmd: vk::CommandBuffer, sync: &SubmitSync) -> Result<u64> {
        let queue = lock(&self.queue);
        let value = self.submitted.load(Ordering::SeqCst) + 1;
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let mut signals = vec![vk::SemaphoreSubmitInfo::default()
            .semaphore(self.timeline)
            .value(value)
            .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
        signals.extend(sync.signal.iter().map(|&s| {
            vk::SemaphoreSubmitInfo::default()
                .semaphore(s)
                .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
        }));
        let waits: Vec<_> = sync
            .wait
            .iter()
            .map(|&(s, stage)| vk::SemaphoreSubmitInfo::default().semaphore(s).stage_mask(stage))
            .collect();
        let submit = [vk::SubmitInfo2::default()
            .command_buffer_infos(&cmds)
            .wait_semaphore_infos(&waits)
            .signal_semaphore_infos(&signals)];
        // SAFETY: the queue is locked; the command buffer is fully recorded and all objects it uses
        // are alive (retired objects wait for this value).
        unsafe { self.device.queue_submit2(*queue, &submit, vk::Fence::null()) }.vk("vkQueueSubmit2")?;
        self.submitted.store(value, Ordering::SeqCst);
        Ok(value)
    }

    fn save_pipeline_cache(&self) {
        let Some(path) = &self.cache_path else { return };
        // SAFETY: the cache belongs to this device.
        let Ok(data) = (unsafe { self.device.get_pipeline_cache_data(self.pipeline_cache) }) else {
            return;
        };
        if let Some(dir) = path.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        // Write then rename, so a crash never leaves a torn cache behind.
        let tmp = path.with_extension("tmp");
        if std::fs::write(&tmp, &data).is_ok() {
            let _ = std::fs::rename(&tmp, path);
        }
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        // SAFETY: last owner; wait for the GPU before destroying anything.
        unsafe {
            let _ = self.device.device_wait_idle();
        }
        let all: Vec<Retired> = lock(&self.retired).drain(..).map(|(_, r)| r).collect();
        for r in all {
            self.destroy(r);
        }
        self.save_pipeline_cache();
        let leaks = lock(&self.live).clone();
        if !leaks.is_empty() {
            let mut names: Vec<_> = leaks.values().cloned().collect();
            names.sort();
            log::error!(
                "{} GPU allocation(s) leaked at teardown: {}",
                names.len(),
                names.join(", ")
            );
        }
        if let Some(alloc) = lock(&self.allocator).take() {
            alloc.report_memory_leaks(log::Level::Error);
            drop(alloc);
        }
        // SAFETY: all children are destroyed; the device is idle.
        unsafe {
            self.device.destroy_pipeline_cache(self.pipeline_cache, None);
            self.device.destroy_semaphore(self.timeline, None);
            self.device.destroy_device(None);
        }
        self.inst.destroy();
    }
}

/// An instance, one device and its queue, memory and deferred destruction. Cheap to clone.
#[derive(Clone)]
pub struct Context {
    pub(crate) shared: Arc<Shared>,
    /// Pipelines by description ([`Context::graphics_pipeline`]), shared by the clones.
    pub(crate) pipelines: pipeline_cache::SharedPipelineMap,
}

impl std::fmt::Debug for Context {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Context")
            .field("device", &self.shared.info.name)
            .finish()
    }
}

impl Context {
    /// Creates the instance (validation as asked), picks and creates the device.
    pub fn new(desc: &ContextDesc) -> Result<Context> {
        // A misspelt switch is an error before anything is created.
        let host_heap = HostHeap::from_env()
            .map_err(Error::Invalid)?
            .unwrap_or(desc.host_heap);
        let mut inst = instance::create_instance(&desc.app_name, desc.validation, &desc.instance_extensions)?;
        let sel = match device::select(
            &inst.instance,
            desc.device.as_deref(),
            &desc.device_extensions,
            &desc.device_features,
        ) {
            Ok(s) => s,
            Err(e) => {
                inst.destroy();
                return Err(e);
            }
        };
        let (device, queue) = match device::create_device(
            &inst.instance,
            &sel,
            &desc.device_extensions,
            &desc.device_features,
        ) {
            Ok(d) => d,
            Err(e) => {
                inst.destroy();
                return Err(e);
            }
        };
        log::info!(
            "device: {} ({:?}, driver {})",
            sel.info.name,
            sel.info.device_type,
            sel.info.driver
        );
        log::info!("driver workarounds: {}", sel.info.workarounds.summary());
        let retain = match host_heap {
            HostHeap::Auto => sel.info.workarounds.has(Workaround::CpuDriverHeapChurn),
            HostHeap::Retain => true,
            HostHeap::System => false,
        };
        if retain {
            host_heap::retain_freed_memory();
        }
        let push = ash::khr::push_descriptor::Device::new(&inst.instance, &device);
        let debug = inst
            .debug_utils
            .as_ref()
            .map(|_| ash::ext::debug_utils::Device::new(&inst.instance, &device));
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: inst.instance.clone(),
            device: device.clone(),
            physical_device: sel.physical,
            debug_settings: {
                let mut d = gpu_allocator::AllocatorDebugSettings::default();
                // The engine reports leaks itself, by resource name.
                d.log_leaks_on_shutdown = false;
                d
            },
            buffer_device_address: false,
            allocation_sizes: gpu_allocator::AllocationSizes::new(64 << 20, 32 << 20),
        })
        .map_err(|source| Error::Alloc {
            name: "allocator".into(),
            source,
        })?;
        let mut type_info = vk::SemaphoreTypeCreateInfo::default()
            .semaphore_type(vk::SemaphoreType::TIMELINE)
            .initial_value(0);
        let sem_info = vk::SemaphoreCreateInfo::default().push_next(&mut type_info);
        // SAFETY: valid create info on a live device.
        let timeline = unsafe { device.create_semaphore(&sem_info, None) }.vk("vkCreateSemaphore")?;

        let cache_path = desc.pipeline_cache_dir.as_ref().map(|d| {
            let uuid: String = sel
                .info
                .pipeline_cache_uuid
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            d.join(format!(
                "pipelines-{:04x}-{:04x}-{uuid}.bin",
                sel.info.vendor_id, sel.info.device_id
            ))
        });
        let initial = cache_path
            .as_ref()
            .and_then(|p| std::fs::read(p).ok())
            .filter(|data| pipeline::cache_header_matches(data, &sel.info))
            .unwrap_or_default();
        let cache_info = vk::PipelineCacheCreateInfo::default().initial_data(&initial);
        // SAFETY: the initial data's header was checked against this device; the driver validates
        // the rest and ignores data it does not accept.
        let pipeline_cache = unsafe { device.create_pipeline_cache(&cache_info, None) }
            .or_else(|_| {
                // SAFETY: as above, with no initial data.
                unsafe { device.create_pipeline_cache(&vk::PipelineCacheCreateInfo::default(), None) }
            })
            .vk("vkCreatePipelineCache")?;

        let shared = Arc::new(Shared {
            physical: sel.physical,
            info: sel.info,
            device,
            queue: Mutex::new(queue),
            push,
            debug,
            allocator: Mutex::new(Some(allocator)),
            live: Mutex::new(HashMap::new()),
            next_alloc_id: AtomicU64::new(1),
            retired: Mutex::new(Vec::new()),
            timeline,
            submitted: AtomicU64::new(0),
            pipeline_cache,
            cache_path,
            inst,
        });
        shared.name(timeline, "frame timeline");
        shared.name(pipeline_cache, "pipeline cache");
        Ok(Context {
            shared,
            pipelines: Default::default(),
        })
    }

    /// The chosen device.
    pub fn info(&self) -> &DeviceInfo {
        &self.shared.info
    }

    /// The validation messages counted for this context.
    pub fn messages(&self) -> &Messages {
        &self.shared.inst.messages
    }

    /// Whether the validation layer is enabled.
    pub fn validation_enabled(&self) -> bool {
        self.shared.inst.validation
    }

    /// The raw `ash::Device`, for calls the layer does not wrap. Using it is `unsafe` anyway.
    pub fn device(&self) -> &ash::Device {
        &self.shared.device
    }

    /// Names of the GPU allocations alive right now (the teardown leak report uses the same list).
    pub fn live_allocations(&self) -> Vec<String> {
        let mut v: Vec<String> = lock(&self.shared.live).values().cloned().collect();
        v.sort();
        v
    }

    /// GPU memory now: (bytes of live allocations, bytes of the memory blocks they are
    /// sub-allocated from, live allocations).
    pub fn memory_in_use(&self) -> (u64, u64, usize) {
        match lock(&self.shared.allocator).as_ref() {
            Some(a) => {
                let r = a.generate_report();
                (
                    r.total_allocated_bytes,
                    r.total_capacity_bytes,
                    r.allocations.len(),
                )
            }
            None => (0, 0, 0),
        }
    }

    /// Number of retired objects still waiting for the GPU.
    pub fn pending_destructions(&self) -> usize {
        lock(&self.shared.retired).len()
    }

    /// Destroys retired objects the GPU is done with.
    pub fn collect_garbage(&self) -> Result<()> {
        self.shared.collect()
    }

    /// Blocks until the GPU is idle and destroys everything retired.
    pub fn wait_idle(&self) -> Result<()> {
        let v = self.shared.submitted.load(Ordering::SeqCst);
        self.shared.wait_value(v)?;
        self.shared.collect()
    }

    /// Records `f` into a one-off command buffer, submits it and waits for it.
    pub fn submit_and_wait<T>(&self, name: &str, f: impl FnOnce(&mut Cmd) -> Result<T>) -> Result<T> {
        let (out, value) = self.submit_one_off(name, f)?;
        self.shared.wait_value(value)?;
        self.shared.collect()?;
        Ok(out)
    }

    /// Records `f` into a one-off command buffer and submits it without waiting: returns what `f`
    /// returned and the submission's timeline value. Later submissions on the queue come after it
    /// in submission order, so the barriers `f` records at its end order it before them; the
    /// command buffer is freed once the value completes.
    pub fn submit_async<T>(&self, name: &str, f: impl FnOnce(&mut Cmd) -> Result<T>) -> Result<(T, u64)> {
        let r = self.submit_one_off(name, f);
        self.shared.collect()?;
        r
    }

    fn submit_one_off<T>(&self, name: &str, f: impl FnOnce(&mut Cmd) -> Result<T>) -> Result<(T, u64)> {
        let s = &self.shared;
        let info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(s.info.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid create info on a live device.
        let pool = unsafe { s.device.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool was just created.
        let raw = match unsafe { s.device.allocate_command_buffers(&alloc) } {
            Ok(v) => v[0],
            Err(e) => {
                s.retire(Retired::CommandPool(pool));
                return Err(Error::vk("vkAllocateCommandBuffers", e));
            }
        };
        s.name(raw, name);
        let mut submitted = None;
        let result = (|| {
            let mut cmd = Cmd::begin(s, raw)?;
            let out = f(&mut cmd);
            let finished = cmd.finish();
            let out = out?;
            finished?;
            let value = s.submit(raw)?;
            submitted = Some(value);
            Ok((out, value))
        })();
        match submitted {
            Some(v) => s.retire_at(v, Retired::CommandPool(pool)),
            None => s.retire(Retired::CommandPool(pool)),
        }
        result
    }

    /// The timeline value of the latest submission.
    pub fn submitted_value(&self) -> u64 {
        self.shared.submitted.load(Ordering::SeqCst)
    }

    /// The timeline value the GPU has completed.
    pub fn completed_value(&self) -> Result<u64> {
        self.shared.completed()
    }

    /// Copies `writes` (byte offset, bytes) into the device-local buffer `dst` through one
    /// staging buffer, without waiting: the copy waits on the GPU for every earlier submission
    /// (work in flight may still read `dst` where it writes) and is made visible to every later
    /// one. The caller keeps frames in flight away from the ranges it writes until they complete.
    /// Returns the submission's timeline value (None when there was nothing to write).
    pub fn write_buffer_async(&self, dst: &Buffer, writes: &[(u64, &[u8])]) -> Result<Option<u64>> {
        let total: u64 = writes.iter().map(|w| w.1.len() as u64).sum();
        if total == 0 {
            return Ok(None);
        }
        if let Some(&(at, bytes)) = writes.iter().find(|w| w.0 + w.1.len() as u64 > dst.size()) {
            return Err(Error::Invalid(format!(
                "buffer `{}`: a write of {} bytes at {at} ends past its {} bytes",
                dst.name(),
                bytes.len(),
                dst.size()
            )));
        }
        let mut staging = self.create_buffer(&BufferDesc {
            name: format!("{} (staging)", dst.name()),
            size: total,
            usage: vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::CpuToGpu,
        })?;
        let mut regions = Vec::with_capacity(writes.len());
        let mut at = 0u64;
        for &(offset, bytes) in writes.iter().filter(|w| !w.1.is_empty()) {
            staging.write(at, bytes)?;
            regions.push((at, offset, bytes.len() as u64));
            at += bytes.len() as u64;
        }
        let ((), value) = self.submit_async(&format!("write {}", dst.name()), |cmd| {
            after_everything(cmd);
            for &(src, dst_offset, size) in &regions {
                cmd.copy_buffer_region(&staging, src, dst, dst_offset, size);
            }
            before_everything(cmd);
            Ok(())
        })?;
        Ok(Some(value))
    }

    /// A device-local buffer of `size` bytes (at least `old`'s) holding `old`'s contents at the
    /// start, copied on the GPU without waiting (`old` may be dropped right after: it is freed
    /// once the copy and the frames in flight that read it complete).
    pub fn grow_buffer(&self, old: &Buffer, size: u64, usage: vk::BufferUsageFlags) -> Result<Buffer> {
        let size = size.max(old.size());
        let new = self.create_buffer(&BufferDesc {
            name: old.name().to_string(),
            size,
            usage: usage | vk::BufferUsageFlags::TRANSFER_DST | vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::GpuOnly,
        })?;
        self.submit_async(&format!("grow {}", old.name()), |cmd| {
            after_everything(cmd);
            cmd.copy_buffer(old, &new, old.size());
            before_everything(cmd);
            Ok(())
        })?;
        Ok(new)
    }

    /// Creates a device-local buffer holding `data`, through a staging copy.
    pub fn upload_buffer(&self, name: &str, usage: vk::BufferUsageFlags, data: &[u8]) -> Result<Buffer> {
        if data.is_empty() {
            return Err(Error::Invalid(format!("buffer `{name}` has no data")));
        }
        let size = data.len() as u64;
        let dst = self.create_buffer(&BufferDesc {
            name: name.to_string(),
            size,
            usage: usage | vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuOnly,
        })?;
        let mut staging = self.create_buffer(&BufferDesc {
            name: format!("{name} (staging)"),
            size,
            usage: vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::CpuToGpu,
        })?;
        staging.write(0, data)?;
        // Not waited for: later submissions come after the copy's closing barrier.
        self.submit_async(&format!("upload {name}"), |cmd| {
            cmd.copy_buffer(&staging, &dst, size);
            before_everything(cmd);
            Ok(())
        })?;
        Ok(dst)
    }
}

/// A dependency on everything submitted before: a copy that follows may write what earlier work
/// read, or read what it wrote.
fn after_everything(cmd: &mut Cmd) {
    cmd.memory_barrier(
        vk::PipelineStageFlags2::ALL_COMMANDS,
        vk::AccessFlags2::MEMORY_WRITE,
        vk::PipelineStageFlags2::ALL_TRANSFER,
        vk::AccessFlags2::TRANSFER_WRITE | vk::AccessFlags2::TRANSFER_READ,
    );
}

/// Makes a copy's writes visible to everything submitted after it (reads and writes).
fn before_everything(cmd: &mut Cmd) {
    cmd.memory_barrier(
        vk::PipelineStageFlags2::ALL_TRANSFER,
        vk::AccessFlags2::TRANSFER_WRITE,
        vk::PipelineStageFlags2::ALL_COMMANDS,
        vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE,
    );
}
