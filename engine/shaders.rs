//! The SPIR-V modules compiled from `shaders/` by `build.rs`, one constant per module (and per
//! declared variant).
#![forbid(unsafe_code)]

/// One compiled shader module.
#[derive(Debug, Clone, Copy)]
pub struct ShaderModule {
    /// Module name: `<file stem>_<stage>[_<variant>]`.
    pub name: &'static str,
    /// Source file, relative to the package root.
    pub source: &'static str,
    /// SPIR-V words as bytes (1-byte aligned; load with `ash::util::read_spv`).
    pub spirv: &'static [u8],
}

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
