//! Error values for the whole engine. Panics are bugs; everything a user, a file or a device can
//! get wrong comes back as an [`Error`].
#![forbid(unsafe_code)]

use ash::vk;

/// Result alias used across the engine.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in the engine.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A Vulkan call failed; `call` is the entry point's name.
    #[error("{call} failed: {result:?}")]
    Vk {
        /// Name of the Vulkan entry point, e.g. `vkCreateImage`.
        call: &'static str,
        /// The `VkResult` it returned.
        result: vk::Result,
    },
    /// The device was lost; nothing recorded after this point will run.
    #[error("device lost during {call}")]
    DeviceLost {
        /// The call that reported it.
        call: &'static str,
    },
    /// Host or device memory ran out.
    #[error("{call} failed: out of {kind} memory")]
    OutOfMemory {
        /// The call that reported it.
        call: &'static str,
        /// `host` or `device`.
        kind: &'static str,
    },
    /// The instance, device or driver lacks something the engine needs.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// The Vulkan loader could not be found or opened.
    #[error("Vulkan loader not available: {0}")]
    Loader(String),
    /// Misuse of the render graph, found by `compile()`.
    #[error("render graph: {0}")]
    Graph(#[from] GraphError),
    /// Memory allocation through gpu-allocator failed.
    #[error("allocation of `{name}` failed: {source}")]
    Alloc {
        /// Debug name of the resource being allocated.
        name: String,
        /// The allocator's error.
        source: gpu_allocator::AllocationError,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An image could not be encoded or decoded.
    #[error("{path}: {source}")]
    Image {
        /// The path involved.
        path: String,
        /// The underlying error.
        source: image::ImageError,
    },
    /// A scene file is malformed or uses something the importer does not support.
    #[error("{file}: {message}")]
    Scene {
        /// The file.
        file: String,
        /// What is wrong, naming the element (`mesh 3 primitive 0: ...`).
        message: String,
    },
    /// A caller passed a value the engine cannot use (bad size, empty mesh, wrong format, ...).
    #[error("invalid argument: {0}")]
    Invalid(String),
    /// The validation layer reported errors or warnings.
    #[error("validation layer reported {errors} error(s) and {warnings} warning(s); first: {first}")]
    Validation {
        /// Number of error messages.
        errors: u32,
        /// Number of warning messages.
        warnings: u32,
        /// The first message, for the log line.
        first: String,
    },
}

impl Error {
    /// Maps a `VkResult` from `call` to an engine error, keeping device loss and OOM distinct.
    pub fn vk(call: &'static str, result: vk::Result) -> Self {
        match result {
            vk::Result::ERROR_DEVICE_LOST => Error::DeviceLost { call },
            vk::Result::ERROR_OUT_OF_HOST_MEMORY => Error::OutOfMemory { call, kind: "host" },
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY => Error::OutOfMemory { call, kind: "device" },
            result => Error::Vk { call, result },
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}

/// Writes `bytes` to `path` atomically: into a temporary file in the same folder (created if
/// missing), flushed, then renamed over `path`, so that a reader or a killed run sees the old
/// file or the new one, never a torn or empty one.
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    if let Some(dir) = dir {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let name = path
        .file_name()
        .ok_or_else(|| Error::Invalid(format!("{}: not a file path", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Extension to tag a `VkResult` with the call's name: `unsafe { .. }.vk("vkCreateImage")?`.
pub trait VkResultExt<T> {
    /// Converts the error side into [`Error::vk`] for `call`.
    fn vk(self, call: &'static str) -> Result<T>;
}

impl<T> VkResultExt<T> for std::result::Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T> {
        self.map_err(|r| Error::vk(call, r))
    }
}

/// Misuse of the render graph. Returned by declaration calls and `compile()`, never panicked.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GraphError {
    /// A pass reads a resource that nothing has written (and that was not imported).
    #[error("pass `{pass}` reads `{resource}`, which no earlier pass writes and which was not imported")]
    ReadOfUnwritten {
        /// The reading pass.
        pass: String,
        /// The resource's name.
        resource: String,
    },
    /// A pass uses an old version of a resource after a newer one was written.
    #[error(
        "pass `{pass}` uses `{resource}` version {used}, but version {current} has already been written"
    )]
    StaleVersion {
        /// The offending pass.
        pass: String,
        /// The resource's name.
        resource: String,
        /// The version the pass named.
        used: u32,
        /// The newest version.
        current: u32,
    },
    /// An access kind does not fit how it was declared (a write access in `read()`, a buffer
    /// access on an image, a sampled read of a depth attachment in `color()`, ...).
    #[error("pass `{pass}`: access {access} is not valid for `{resource}` here: {why}")]
    WrongAccess {
        /// The offending pass.
        pass: String,
        /// The resource's name.
        resource: String,
        /// The access, as written.
        access: String,
        /// What is wrong with it.
        why: String,
    },
    /// The graph has no roots (no export, no present, no side-effect pass): everything would be culled.
    #[error("the graph has no roots: export or present a resource, or mark a pass side_effect()")]
    NoRoots,
    /// A handle from another graph or an out-of-range index.
    #[error("unknown handle {0}")]
    UnknownHandle(String),
    /// Attachments of one raster pass disagree in size or layer count, or the view mask does not fit.
    #[error("pass `{pass}`: {why}")]
    AttachmentMismatch {
        /// The offending pass.
        pass: String,
        /// What disagrees.
        why: String,
    },
    /// A multisampled colour image is drawn into, but no pass resolves it (a resolve attachment,
    /// [`crate::graph::PassBuilder::resolve`], or a shader that samples it) and it is not exported.
    #[error("`{resource}` has {samples} samples per pixel and is drawn into, but nothing resolves it: add a resolve attachment (PassBuilder::resolve) in its last pass")]
    Unresolved {
        /// The multisampled image.
        resource: String,
        /// Its sample count.
        samples: u32,
    },
    /// A persistent key was declared twice with different descriptions in one frame.
    #[error("persistent image `{0}` declared twice in one frame")]
    DuplicatePersistent(String),
    /// More than one declaration error, in declaration order.
    #[error("{} errors in the frame graph: {}", .0.len(), list(.0))]
    Several(Vec<GraphError>),
}

fn list(errors: &[GraphError]) -> String {
    errors
        .iter()
        .enumerate()
        .map(|(i, e)| format!("({}) {e}", i + 1))
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::write_atomic;

    #[test]
    fn atomic_writes_replace_whole_files_and_leave_nothing_behind() {
        let dir = std::env::temp_dir().join(format!("texmap-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("out.bin");
        write_atomic(&path, b"first version").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["out.bin"], "temporary files left behind");
        // A write that cannot happen (the target is a folder) fails and keeps what was there.
        let blocked = dir.join("blocked");
        std::fs::create_dir_all(blocked.join("inner")).unwrap();
        assert!(write_atomic(&blocked, b"x").is_err());
        assert!(blocked.join("inner").is_dir());
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
