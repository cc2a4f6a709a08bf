//! Image-based lighting: the environment as the only light of a roughness x metalness grid of
//! spheres (metalness up, roughness right), or of any model (`--scene`). The environment is the
//! procedural sky, or an equirectangular HDR file:
//!
//! `cargo run --release --bin image_based_lighting -- --env studio.hdr --env-intensity 1`
//!
//! The knobs: `--ibl-samples`, `--ibl-size`, `--energy-compensation on|off`, and the views
//! `--view ibl-specular|ibl-diffuse` (each environment term alone, linear).
#![forbid(unsafe_code)]

use samples::demo::{Demo, DemoSample};
use samples::SampleArgs;
use texmap::scene::{procedural, Scene};
use texmap::Result;

struct Ibl;

impl Demo for Ibl {
    const NAME: &'static str = "image_based_lighting";
    const IBL: bool = true;

    fn scene(args: &SampleArgs) -> Result<Scene> {
        // A model given an environment is lit by it alone: no default sun.
        let default_light = !(args.env.ibl != Some(samples::Toggle::Off) && args.env.env.is_some());
        args.scene_or_lit(procedural::ibl_demo, default_light)
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<Ibl>>()
}
