//! The host heap under a CPU driver.
//!
//! A CPU Vulkan driver (lavapipe) does a frame's work in memory it takes from `malloc`: the vertex
//! outputs of each draw and the binned triangles with their interpolation setup (per triangle,
//! three `vec4` per varying slot). It frees that memory when the frame has been rasterised. glibc
//! hands the free top of a thread's heap back to the kernel once it exceeds the trim threshold
//! (128 KiB until freed mmapped chunks raise it), so every frame the driver faults the same
//! megabytes back in, zero-filled, page by page, on the thread that records the draws.
//!
//! A program that opts in ([`HostHeap::Auto`], as the samples and the bench do) has the engine
//! raise glibc's trim threshold to [`TRIM_THRESHOLD`] and its mmap threshold to
//! [`MMAP_THRESHOLD`] (glibc's own ceiling for the dynamic one) when the device's driver is on
//! the workaround table for it ([`super::Workaround::CpuDriverHeapChurn`]), once per process,
//! so that the freed memory stays mapped for the next frame. What is kept is what the next frame
//! takes again, so the peak resident set barely grows (about 3% on a 53,600-triangle shadowed
//! frame at 1280x720). This is a process-wide setting, so the library's default,
//! [`HostHeap::System`], leaves the allocator as it is; `ENGINE_HOST_HEAP` overrides the
//! program's choice.

/// Whether the engine tunes the process's `malloc` for a CPU driver ([`super::ContextDesc`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HostHeap {
    /// Retain freed memory when the selected device's driver needs it
    /// ([`super::Workaround::CpuDriverHeapChurn`]: lavapipe).
    Auto,
    /// Retain freed memory whatever the device.
    Retain,
    /// Leave `malloc`'s settings as they are (the library's default).
    #[default]
    System,
}

impl HostHeap {
    /// `ENGINE_HOST_HEAP`: `auto`, `retain` or `system`; None when unset or empty.
    pub fn from_env() -> Result<Option<HostHeap>, String> {
        match std::env::var("ENGINE_HOST_HEAP").ok().as_deref() {
            None | Some("") => Ok(None),
            Some("auto") => Ok(Some(HostHeap::Auto)),
            Some("retain") => Ok(Some(HostHeap::Retain)),
            Some("system") => Ok(Some(HostHeap::System)),
            Some(other) => Err(format!(
                "ENGINE_HOST_HEAP must be auto, retain or system, not `{other}`"
            )),
        }
    }
}

/// Free memory glibc keeps at the top of a heap before returning it to the kernel.
pub const TRIM_THRESHOLD: usize = 128 << 20;
/// Allocations at least this large get their own mapping (glibc's `DEFAULT_MMAP_THRESHOLD_MAX`
/// on 64-bit targets, the most its dynamic threshold reaches).
pub const MMAP_THRESHOLD: usize = 32 << 20;

/// Applies the thresholds once per process (the outcome is logged).
pub(crate) fn retain_freed_memory() {
    static APPLIED: std::sync::Once = std::sync::Once::new();
    APPLIED.call_once(apply);
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn apply() {
    // SAFETY: `mallopt` only changes the allocator's thresholds; glibc takes its arena lock, so
    // the call is safe while other threads allocate. Both values fit in a C int.
    let ok = unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD as libc::c_int) == 1
            && libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD as libc::c_int) == 1
    };
    if ok {
        log::info!(
            "host heap: CPU device, malloc keeps up to {} MiB of freed memory mapped (ENGINE_HOST_HEAP=system to leave it)",
            TRIM_THRESHOLD >> 20
        );
    } else {
        log::warn!("host heap: mallopt refused the thresholds; the allocator is unchanged");
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn apply() {
    log::info!("host heap: no glibc on this target; the allocator is unchanged");
}
