//! Light maps: the direct light of a point light, with its shadow, baked on the CPU (ray caster,
//! several samples per texel, dilated charts) into a 16-bit light map on the floor's second UV
//! set, multiplied with the diffuse term; the baked light is not evaluated live on the floor, a
//! weak sun stays live. `--lightmap map.png` uses a map written by `bake_lightmap` instead of
//! baking at start-up; with `--scene`, every light is baked into every object with a TEXCOORD_1
//! chart.
//!
//! With `--area-light "x,y,z x,y,z x,y,z x,y,z"` the baked light is that parallelogram instead
//! (two-sided, radiance I / area for the replaced light's intensity I, so the light it sends
//! straight down matches): a soft shadow, baked once.
//!
//! `cargo run --release --bin light_maps -- --lightmap-size 512 --bake-samples 16`
#![forbid(unsafe_code)]

use samples::demo::{progress_bar, Demo, DemoSample};
use samples::SampleArgs;
use texmap::bake::{self, BakeSettings};
use texmap::scene::{procedural, LightBake, Scene};
use texmap::{Error, Result};

struct LightMaps;

impl Demo for LightMaps {
    const NAME: &'static str = "light_maps";

    fn scene(args: &SampleArgs) -> Result<Scene> {
        let mut scene = args.scene_or(procedural::lightmap_demo)?;
        if args.scene.is_some() {
            scene.light_bake = vec![LightBake::Baked; scene.lights.len()];
        }
        let maps = match &args.surface.lightmap {
            Some(path) => {
                if args.scene.is_some() {
                    return Err(Error::Invalid(
                        "--lightmap is for the embedded scene's floor; a glTF file references its light \
                         maps through TEXMAP_surface_maps"
                            .into(),
                    ));
                }
                let (map, _) = bake::read_png16(path)?;
                vec![(0, map)]
            }
            None => {
                let settings = BakeSettings {
                    resolution: args.surface.lightmap_size,
                    samples: args.surface.bake_samples,
                    ..Default::default()
                };
                let mut lights = bake::baked_lights(&scene);
                let mut area = Vec::new();
                if let Some(a) = args.accum.area_light {
                    let replaced = lights.first().map(|&i| scene.lights[i].color()).ok_or_else(|| {
                        Error::Invalid("--area-light replaces a baked light; the scene has none".into())
                    })?;
                    area.push(bake::BakeAreaLight {
                        two_sided: true,
                        ..bake::BakeAreaLight::new(a, replaced / a.area())
                    });
                    lights.remove(0);
                }
                let progress = progress_bar("baking light maps", args.progress);
                let mut maps = bake::bake_scene(&scene, &lights, &area, &settings, &progress)?;
                if args.scene.is_none() {
                    // The embedded scene's floor (object 0) is the light-mapped object; the box
                    // stays lit live.
                    maps.retain(|(o, _)| *o == 0);
                }
                maps
            }
        };
        if maps.is_empty() {
            return Err(Error::Invalid(
                "light_maps: no object has a TEXCOORD_1 light-map chart to bake".into(),
            ));
        }
        bake::apply_light_maps(&mut scene, &maps)?;
        Ok(scene)
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DemoSample<LightMaps>>()
}
