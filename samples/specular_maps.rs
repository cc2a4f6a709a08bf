//! Specular and metallic-roughness maps with the glTF BRDF (GGX, Smith, Schlick): a
//! MetalRoughSpheres-like grid (metalness up, roughness right), a floor whose metallicRoughness
//! texture alternates rough and smooth cells, and a tile with a classic specular map (intensity
//! and gloss) converted to glTF's specular and roughness textures.
//!
//! `cargo run --release --bin specular_maps -- --scene MetalRoughSpheres.gltf`
#![forbid(unsafe_code)]

use samples::demo::{Demo, DemoSample};
use samples::SampleArgs;
use texmap::scene::{procedural, Scene};
use texmap::Result;

struct Specular;

impl Demo for Specular {
    const NAME: &'static str = "specular_maps";

    fn scene(args: &SampleArgs) -> Result<Scene> {
        args.scene_or(procedural::specular_demo)
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<Specular>>()
}
