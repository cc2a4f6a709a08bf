//! Soft shadows with the accumulation buffer: an area light sampled by N point (or spot)
//! lights, each rendering its own shadow map through the shadow pass, averaged.
//!
//! ```text
//! soft_shadows --samples 64                           # the embedded spot becomes an area light
//! soft_shadows --view shadow --float-out out/vis.npy  # visible fraction of the light, linear
//! soft_shadows --area-light "-1,5,-1 1,5,-1 1,5,1 -1,5,1" --scene file.glb
//! ```
#![forbid(unsafe_code)]

use samples::accum::{area_light_around_first_light, AccumSample, Effect, Embedded};
use samples::SampleArgs;
use texmap::effects::AreaLight;
use texmap::scene::procedural::{self, ShadowLight};
use texmap::scene::Scene;

struct SoftShadows;

impl Effect for SoftShadows {
    const NAME: &'static str = "soft_shadows";
    const SAMPLES: u32 = 64;
    fn embedded(_args: &SampleArgs) -> Embedded {
        Embedded::still(procedural::shadow_demo(ShadowLight::Spot))
    }
    /// A square a fifth of the scene's radius wide around the first light.
    fn area_light(scene: &Scene, _embedded: bool) -> Option<AreaLight> {
        area_light_around_first_light(scene, 0.2)
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<AccumSample<SoftShadows>>()
}
