//! Depth of field with the accumulation buffer: a thin lens. Each sub-frame moves the eye to a
//! point of a disk of radius --aperture in the camera's right/up plane and shifts the frustum so
//! that the window stays fixed on the plane of focus at --focus; averaged, points off that plane
//! spread over their circle of confusion.
//!
//! ```text
//! depth_of_field --samples 32 --aperture 0.12          # focused on what the centre pixel sees
//! depth_of_field --aperture 0.3 --focus 6 --pattern grid
//! depth_of_field --scene file.glb --aperture 0.05 --focus 3 --view unlit
//! ```
#![forbid(unsafe_code)]

use samples::accum::{AccumSample, Effect, Embedded};
use samples::SampleArgs;
use texmap::scene::procedural;

struct DepthOfField;

impl Effect for DepthOfField {
    const NAME: &'static str = "depth_of_field";
    const SAMPLES: u32 = 32;
    fn embedded(_args: &SampleArgs) -> Embedded {
        Embedded::still(procedural::depth_of_field_demo())
    }
    /// 2% of the distance to the plane of focus: a visible blur for any scene scale.
    const APERTURE: f32 = 0.02;
}

fn main() -> std::process::ExitCode {
    samples::main::<AccumSample<DepthOfField>>()
}
