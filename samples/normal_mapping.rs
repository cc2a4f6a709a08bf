//! Normal mapping, side by side with the two things it stands for: bump mapping from a height
//! field (left), the tangent-space normal map baked from that height field (middle, glTF
//! convention, 8 bits) and real geometry displaced by it (right). The three should shade alike;
//! where they differ is the technique's error (the map's 8-bit quantisation, the missing
//! silhouette and self-shadowing of the flat patches).
//!
//! `cargo run --release --bin normal_mapping -- --view normal`
#![forbid(unsafe_code)]

use samples::demo::{Demo, DemoSample};
use samples::SampleArgs;
use texmap::scene::{procedural, Scene};
use texmap::Result;

struct NormalMapping;

impl Demo for NormalMapping {
    const NAME: &'static str = "normal_mapping";

    fn scene(args: &SampleArgs) -> Result<Scene> {
        let height = match &args.surface.height_map {
            Some(path) => {
                let img = image::open(path).map_err(|e| {
                    texmap::Error::Invalid(format!("--height-map {}: cannot read image: {e}", path.display()))
                })?;
                texmap::scene::ImageData::from_dynamic(&path.display().to_string(), img)
            }
            None => procedural::brick_height_texture(256, 6),
        };
        let scale = args.surface.bump_scale.unwrap_or(0.04);
        // The height map is this sample's subject, not an extra for every material.
        let mut plain = args.clone();
        plain.surface.height_map = None;
        plain.scene_or(|| procedural::normal_mapping_demo(&height, scale))
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<NormalMapping>>()
}
