//! Image-based lighting: the environment as the only light of a roughness x metalness grid of
//! spheres (metalness up, roughness right), or of any model (`--scene`). The environment is the
//! procedural sky, or an equirectangular HDR file:
//!
//! `cargo run --release --bin image_based_lighting -- --env studio.hdr --env-intensity 1`
//!
//! With `--env probe` the grid stands in a closed room (`procedural::ibl_room`) captured by an
//! environment probe at the room's centre, its light filtered from that capture
//! (`--lookup box`: box-projected against the room's walls):
//!
//! `cargo run --release --bin image_based_lighting -- --env probe --lookup box`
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
        // An environment probe captures the room around the grid; the sky and files light the
        // grid in the open.
        let probe = matches!(args.env.env, Some(samples::EnvSource::Probe(_)));
        args.scene_or_lit(
            if probe {
                procedural::ibl_room
            } else {
                procedural::ibl_demo
            },
            default_light,
        )
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<Ibl>>()
}
