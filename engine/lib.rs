//! texmap: a low-level Vulkan engine (on `ash`) for the classic applications of texture mapping,
//! written as render-graph passes.
//!
//! - [`vk`]: the thin Vulkan layer (the only `unsafe` code): context, validation counting, RAII
//!   resources with deferred destruction, frames in flight, pipelines, push descriptors.
//! - [`graph`]: the render graph: versioned handles, a pure `compile()` that culls, orders and
//!   plans synchronization2 barriers, and `execute()`.
//! - [`frame`]: the frame driver: frames in flight and the graph's declare → compile → execute
//!   step, with pass timings, for every caller.
//! - [`passes`]: one module per technique.
//! - [`scene`]: meshes, materials, camera, lights, procedural scenes, GPU upload.
//! - [`bake`]: the CPU light-map baker: direct irradiance with shadows into the uv1 charts,
//!   dilation, 16-bit PNG files.
//! - [`knobs`] and [`quality`]: every technique's quality knobs as data, Pareto fronts of time against error,
//!   the choosers and the run-time budget controller.
//! - [`effects`]: the accumulation-buffer effects (anti-aliasing, motion blur, depth of field,
//!   soft shadows).
//!
//! The command line, the windowed loop and the charts live with the samples and the bench (workspace
//! members `samples/` and `bench/`), not here.
#![deny(unsafe_op_in_unsafe_fn)]
#![cfg_attr(docsrs, feature(doc_cfg))]
#![warn(missing_docs)]

pub mod bake;
pub mod effects;
pub mod error;
pub mod frame;
pub mod graph;
pub mod knobs;
pub mod passes;
pub mod quality;
pub mod reference;
pub mod scene;
mod shader_layout;
pub mod shaders;
pub mod view;
pub mod vk;

pub use error::{Error, GraphError, Result};

/// The Vulkan bindings the engine is written in: every `vk::` type in its API is this crate's, so a
/// dependent uses `texmap::ash` instead of pinning a matching version itself.
pub use ash;
/// The math library of the engine's API (`Vec3`, `Mat4`, ...), re-exported for the same reason.
pub use glam;
