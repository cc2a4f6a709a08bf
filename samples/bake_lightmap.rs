//! Bakes a light map (direct irradiance with visibility from the CPU ray caster, dilated) for
//! one object and writes it as a 16-bit PNG whose `texmap:lightmap-scale` text chunk gives the
//! irradiance of code 65535; a glTF material references it through `TEXMAP_surface_maps`
//! (`lightMapTexture`, `lightMapScale`), the `light_maps` sample through `--lightmap`.
//!
//! `cargo run --release --bin bake_lightmap -- --out floor.png --size 512 --samples 16`
//! (default: the `light_maps` sample's floor under its baked point light; `--scene file.gltf
//! --object NAME` bakes every light of a file into the named object).
#![forbid(unsafe_code)]

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use texmap::bake::{self, BakeSettings};
use texmap::scene::{procedural, LightBake};
use texmap::{Error, Result};

/// Light-map baker.
#[derive(Debug, Parser)]
struct Args {
    /// glTF 2.0 scene (default: the light_maps sample's embedded scene).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Object to bake: name or index (default: the first object with a TEXCOORD_1 chart).
    #[arg(long)]
    object: Option<String>,
    /// Output PNG (16-bit RGB with its scale).
    #[arg(long, default_value = "out/lightmap.png")]
    out: PathBuf,
    /// Texels a side.
    #[arg(long, default_value_t = 256)]
    size: u32,
    /// Sample positions per texel (rounded up to a square).
    #[arg(long, default_value_t = 4)]
    samples: u32,
    /// Rings of texels the charts are dilated by.
    #[arg(long, default_value_t = 4)]
    dilate: u32,
    /// Show the progress bar even when stderr is not a terminal.
    #[arg(long)]
    progress: bool,
}

fn run(args: &Args) -> Result<()> {
    let mut scene = match &args.scene {
        Some(path) => texmap::scene::gltf::load(path, Default::default())?,
        None => procedural::lightmap_demo(),
    };
    if args.scene.is_some() {
        scene.light_bake = vec![LightBake::Baked; scene.lights.len()];
    }
    let object = match &args.object {
        None => (0..scene.objects.len())
            .find(|&i| {
                let m = &scene.meshes[scene.objects[i].mesh];
                m.vertices.iter().any(|v| v.uv1 != [0.0, 0.0])
            })
            .ok_or_else(|| Error::Invalid("no object has a TEXCOORD_1 chart".into()))?,
        Some(key) => match key.parse::<usize>() {
            Ok(i) if i < scene.objects.len() => i,
            _ => scene
                .objects
                .iter()
                .position(|o| &o.name == key)
                .ok_or_else(|| Error::Invalid(format!("--object `{key}`: no such object")))?,
        },
    };
    let settings = BakeSettings {
        resolution: args.size,
        samples: args.samples,
        dilate: args.dilate,
        ..Default::default()
    };
    let bvh = texmap::reference::Bvh::new(&scene);
    let lights = bake::baked_lights(&scene);
    let start = std::time::Instant::now();
    let progress = samples::demo::progress_bar("baking", args.progress);
    let map = bake::bake_object_with_progress(&scene, &bvh, object, &lights, &[], &settings, &progress)?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let scale = bake::write_png16(&map, &args.out)?;
    let _ = writeln!(
        std::io::stdout(),
        "bake_lightmap: `{}` {}x{} in {:.2} s, scale {scale} -> {}",
        scene.objects[object].name,
        map.width,
        map.height,
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => return samples::usage_error(e),
    };
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "bake_lightmap: error: {e}");
            ExitCode::from(1)
        }
    }
}
