//! Anti-aliasing with the accumulation buffer: N sub-frames, each with the projection jittered
//! by a sub-pixel offset, averaged (a box filter of exactly one pixel).
//!
//! ```text
//! accumulation_aa --samples 16 --pattern halton        # grid, halton, jitter (tables), random
//! accumulation_aa --samples 66 --pattern jitter --view unlit --float-out out/aa.npy
//! accumulation_aa --scene file.glb --aperture 0.05     # every accumulation effect works here
//! ```
#![forbid(unsafe_code)]

use samples::accum::{AccumSample, Effect, Embedded};
use samples::SampleArgs;
use texmap::scene::procedural;

struct Aa;

impl Effect for Aa {
    const NAME: &'static str = "accumulation_aa";
    const SAMPLES: u32 = 16;
    fn embedded(args: &SampleArgs) -> Embedded {
        Embedded::still(procedural::shadow_demo(args.light))
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<AccumSample<Aa>>()
}
