//! Motion blur with the accumulation buffer: N instants over the shutter interval, with moving
//! objects and a moving camera, averaged.
//!
//! ```text
//! motion_blur --samples 32 --shutter 0.25              # the embedded scene's velocities
//! motion_blur --scene file.glb --motion 0.5,0,0        # the first mesh node over the shutter
//! motion_blur --camera-motion 0,0,-0.5 --view unlit
//! ```
#![forbid(unsafe_code)]

use glam::Vec3;

use samples::accum::{AccumSample, Effect, Embedded};
use samples::SampleArgs;
use texmap::scene::procedural;

struct MotionBlur;

impl Effect for MotionBlur {
    const NAME: &'static str = "motion_blur";
    const SAMPLES: u32 = 32;
    const SHUTTER: f32 = 0.25;
    fn embedded(args: &SampleArgs) -> Embedded {
        let scene = procedural::shadow_demo(args.light);
        let find = |name: &str| scene.objects.iter().position(|o| o.name == name);
        let mut velocities = Vec::new();
        if let Some(i) = find("sphere") {
            velocities.push((i, Vec3::new(-3.0, 0.0, 0.0), Vec3::ZERO));
        }
        if let Some(i) = find("box 2") {
            velocities.push((i, Vec3::ZERO, Vec3::new(0.0, 3.0, 0.0)));
        }
        if let Some(i) = find("box 1") {
            velocities.push((i, Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO));
        }
        Embedded {
            scene,
            velocities,
            camera_velocity: Vec3::new(0.6, 0.0, 0.0),
        }
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<AccumSample<MotionBlur>>()
}
