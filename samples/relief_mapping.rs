//! Relief mapping (Policarpo et al. 2005): a linear search along the view ray through the height
//! field, then a binary search between the last layer above it and the first below. The
//! embedded field has thin walls (two texels), pits and smooth bumps, seen at a grazing 72°:
//! with few layers the linear search steps through the walls (try `--steps 8`), the binary
//! search cannot bring them back.
//!
//! `cargo run --release --bin relief_mapping -- --steps 32 --binary-steps 8`
#![forbid(unsafe_code)]

use samples::demo::{Demo, DemoSample};
use samples::SampleArgs;
use texmap::scene::{procedural, Parallax, ParallaxMode, Scene};
use texmap::Result;

struct Relief;

impl Demo for Relief {
    const NAME: &'static str = "relief_mapping";

    fn scene(args: &SampleArgs) -> Result<Scene> {
        let mut args = args.clone();
        args.surface.parallax.get_or_insert(ParallaxMode::Relief);
        // With --height-map the floor starts without its own field, so the flag's is used.
        let own = args.surface.height_map.is_none();
        args.scene_or(|| {
            procedural::relief_demo(
                Parallax {
                    mode: ParallaxMode::Relief,
                    ..Default::default()
                },
                own,
            )
        })
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<Relief>>()
}
