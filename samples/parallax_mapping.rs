//! The parallax family on a brick wall and floor: the height field seen through the polygon,
//! from the one-tap offset (Kaneko et al. 2001) and offset limiting (Welsh 2004) to steep
//! parallax, parallax occlusion mapping (Tatarchuk 2006, the default) and relief mapping
//! (Policarpo et al. 2005). Silhouettes stay the polygon's.
//!
//! `cargo run --release --bin parallax_mapping -- --parallax pom --steps 32`
//! (`--parallax none|offset|limited|steep|pom|relief`, `--steps N` or `--min-steps/--max-steps`,
//! `--binary-steps K`; `--height-map file.png --height-scale S` for any scene's planes, with
//! `--view uv --float-out uv.npy` writing the final texture coordinates).
#![forbid(unsafe_code)]

use samples::demo::{Demo, DemoSample};
use samples::SampleArgs;
use texmap::scene::{procedural, Parallax, ParallaxMode, Scene};
use texmap::Result;

/// The sample's default mode when `--parallax` is not given.
pub const DEFAULT: ParallaxMode = ParallaxMode::Occlusion;

struct ParallaxMapping;

impl Demo for ParallaxMapping {
    const NAME: &'static str = "parallax_mapping";

    fn scene(args: &SampleArgs) -> Result<Scene> {
        let mut args = args.clone();
        args.surface.parallax.get_or_insert(DEFAULT);
        let parallax = Parallax {
            mode: DEFAULT,
            ..Default::default()
        };
        // With --height-map the planes start without their bricks' height, so the flag's is used.
        let own = args.surface.height_map.is_none();
        args.scene_or(|| procedural::parallax_demo(parallax, own))
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<ParallaxMapping>>()
}
