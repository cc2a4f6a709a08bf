//! Bump mapping (Blinn 1978): a height field perturbs the normal through the surface's
//! derivatives, N' = N + (B_u (N × P_v) − B_v (N × P_u)) / |N|, so a flat plane and a sphere show
//! relief under a low sun without any extra geometry. The embedded height field is
//! h = 0.5 + 0.25 sin(2π·4u) sin(2π·4v) (16-bit); `--height-map` brings your own.
//!
//! `cargo run --release --bin bump_mapping -- --bump-diff central --bump-scale 0.08`
//! (`--bump-diff forward|central|screen`; `--view normal --float-out n.npy` writes the shaded
//! normals).
#![forbid(unsafe_code)]

use samples::demo::{Demo, DemoSample};
use samples::SampleArgs;
use texmap::scene::{procedural, Scene};
use texmap::Result;

struct Bump;

impl Demo for Bump {
    const NAME: &'static str = "bump_mapping";

    fn scene(args: &SampleArgs) -> Result<Scene> {
        let scale = args.surface.bump_scale.unwrap_or(0.08);
        // With --height-map the planes start without one, so the flag's map is the one used.
        let height = args
            .surface
            .height_map
            .is_none()
            .then(|| procedural::sine_height_texture(256, 4.0, 0.25, true));
        args.scene_or(|| procedural::bump_demo(height, scale))
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<Bump>>()
}
