//! What every sample binary shares: the command line ([`SampleArgs`]), the one frame loop
//! ([`run`], [`main`]: context, frames in flight, declare / compile / execute, readback of the
//! last frame to PNG, timings, exit codes) and the families of samples built over it (the
//! accumulation effects in [`accum`], the reflection samples in [`ReflectionSample`], the
//! surface-map samples in [`demo`]).
//!
//! The engine library carries none of this: a game brings its own loop and window.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

/// Writes to stdout, ignoring a closed pipe (`sample | head` must not panic).
fn say(args: std::fmt::Arguments<'_>) {
    use std::io::Write as _;
    let _ = std::io::stdout().write_fmt(args);
}

/// `println!` through [`say`]. Defined before the modules, so that each of them can use it.
macro_rules! sayln {
    ($($t:tt)*) => { $crate::say(format_args!("{}\n", format_args!($($t)*))) };
}

pub mod accum;
mod args;
pub mod demo;
mod frame;
pub mod quality;
mod run;
mod sample;
#[cfg(feature = "window")]
mod window;

pub use args::*;
pub use frame::{lit_frame, FrameOptions};
pub use run::*;
pub use sample::*;
