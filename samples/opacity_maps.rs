//! Opacity (alpha) maps: rows of alpha-tested foliage cards from near to far, and two blended
//! glass panes sorted back to front each frame. The cut-out's mip chain keeps its coverage
//! (Castaño 2010) by default; `--alpha-mips plain` shows the far cards thinning and vanishing.
//!
//! `cargo run --release --bin opacity_maps -- --alpha-mips plain`
#![forbid(unsafe_code)]

use samples::demo::{Demo, DemoSample};
use samples::SampleArgs;
use texmap::scene::{procedural, Scene};
use texmap::Result;

struct Opacity;

impl Demo for Opacity {
    const NAME: &'static str = "opacity_maps";
    const SHADOWS: bool = true;

    fn scene(args: &SampleArgs) -> Result<Scene> {
        args.scene_or(procedural::opacity_demo)
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<Opacity>>()
}
