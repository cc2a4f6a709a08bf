//! What every sample binary shares: the command line ([`SampleArgs`]), the one frame loop
//! ([`run`], [`main`]: context, frames in flight, declare / compile / execute, readback of the
//! last frame to PNG, timings, exit codes) and the families of samples built over it (the
//! accumulation effects in [`accum`], the reflection samples in [`ReflectionSample`], the
//! surface-map samples in [`demo`]).
//!
//! The engine library carries none of this: a game brings its own loop and window.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod accum;
pub mod demo;
mod frame;
mod run;
#[cfg(feature = "window")]
mod window;

pub use frame::{lit_frame, FrameOptions};
pub use run::*;
