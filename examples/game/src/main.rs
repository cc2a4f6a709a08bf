//! A small game loop on texmap: its own scene (a checkered floor, boxes, a mirror sphere, a sun
//! with shadows), its own main loop with frames in flight and a camera flying around the scene,
//! the engine's shadow, reflection and lighting passes, and a custom full-screen pass of its own
//! (`shaders/grade.frag`, compiled at start-up) between lighting and the display transform.
//!
//! `cargo run --release -- --frames 60 --out game.png [--validation] [--check] [--plans]`
//!
//! `--plans` prints each frame's passes (kept and culled); `--check` also fails when a frame did
//! not render its lit view (the graph keeps the display image of every frame as a root, read
//! back or not).
#![forbid(unsafe_code)]

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use texmap::ash::vk;
use texmap::frame::FrameDriver;
use texmap::glam::{Mat4, Vec3, Vec4};
use texmap::graph::Plan;
use texmap::passes::lit::{LitOptions, LitRenderer};
use texmap::passes::readback::Readback;
use texmap::passes::reflect::ReflectionSettings;
use texmap::passes::shadow::ShadowSettings;
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::scene::procedural::{cuboid, mirror_material, plane, uv_sphere, SceneBuilder};
use texmap::scene::{Camera, Light, Material, Scene};
use texmap::shaders::ShaderModule;
use texmap::view::HDR_FORMAT;
use texmap::vk::{Context, ContextDesc};

const FRAMES_IN_FLIGHT: usize = 2;

struct Options {
    frames: u32,
    out: PathBuf,
    validation: bool,
    extent: vk::Extent2D,
    check: bool,
    plans: bool,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        frames: 60,
        out: PathBuf::from("game.png"),
        validation: false,
        check: false,
        plans: false,
        extent: vk::Extent2D {
            width: 640,
            height: 360,
        },
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => {
                o.frames = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|&n| n >= 1)
                    .ok_or("--frames needs a count ≥ 1")?
            }
            "--out" => o.out = args.next().ok_or("--out needs a path")?.into(),
            "--validation" => o.validation = true,
            "--check" => o.check = true,
            "--plans" => o.plans = true,
            _ => {
                return Err(format!(
                    "unknown argument `{a}` (expected --frames N, --out PATH, --validation, --check, --plans)"
                ))
            }
        }
    }
    Ok(o)
}

/// The game's level: built from the engine's mesh generators, nothing loaded from disk.
fn level() -> Scene {
    let mut b = SceneBuilder::new();
    // Photometric units: a π-lux sun makes a white floor facing it reflect radiance 1 (shown at
    // 1.0 with exposure 1); the ambient is the radiance of a uniform sky.
    b.light(Light::directional_lux(
        Vec3::new(-0.5, 0.8, 0.3),
        Vec3::ONE,
        std::f32::consts::PI,
    ))
    .camera(Camera {
        eye: Vec3::new(6.0, 3.0, 6.0),
        target: Vec3::new(0.0, 0.8, 0.0),
        up: Vec3::Y,
        fov_y: 50f32.to_radians(),
        near: 0.1,
        far: 60.0,
    })
    .ambient(Vec3::splat(0.15));
    let floor = b.mesh(plane(16.0, 8));
    let cube = b.mesh(cuboid(Vec3::ONE));
    let ball = b.mesh(uv_sphere(1.0, 48, 24));
    let floor_mat = b.material(Material {
        name: "floor".into(),
        base_color: Vec4::new(0.8, 0.8, 0.78, 1.0),
        checker: 16.0,
        roughness: 0.8,
        ..Default::default()
    });
    b.object("floor", floor, floor_mat, Mat4::IDENTITY);
    for i in 0..6 {
        let a = i as f32 / 6.0 * std::f32::consts::TAU;
        let color = Vec3::new(
            0.3 + 0.5 * (i % 2) as f32,
            0.3 + 0.1 * i as f32,
            0.8 - 0.1 * i as f32,
        );
        let m = b.material(Material::color(&format!("crate {i}"), color, 0.5));
        let h = 0.6 + 0.3 * (i % 3) as f32;
        b.object(
            &format!("crate {i}"),
            cube,
            m,
            Mat4::from_translation(Vec3::new(3.0 * a.cos(), h * 0.5, 3.0 * a.sin()))
                * Mat4::from_rotation_y(a)
                * Mat4::from_scale(Vec3::new(0.7, h, 0.7)),
        );
    }
    let mirror = b.material(mirror_material("mirror ball", Vec3::splat(0.95)));
    b.object(
        "mirror ball",
        ball,
        mirror,
        Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)),
    );
    b.build()
}

fn run(o: &Options) -> texmap::Result<()> {
    let ctx = Context::new(&ContextDesc {
        app_name: "texmap example game".into(),
        validation: o.validation || texmap::vk::validation_requested_by_env(),
        ..Default::default()
    })?;
    let options = LitOptions {
        shadows: Some(ShadowSettings::default()),
        reflections: Some(ReflectionSettings::default()),
        ..Default::default()
    };
    let mut lit = LitRenderer::with_options(&ctx, level(), FRAMES_IN_FLIGHT, options)?;
    let grade_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/grade.frag");
    let grade: &'static ShaderModule = ShaderModule::from_spirv(
        "grade.frag",
        texmap::shaders::runtime::compile_glsl(&grade_path, &[], &[])?,
    )?;
    let mut driver = FrameDriver::new(&ctx, FRAMES_IN_FLIGHT)?;
    let readback = Readback::new(&ctx, "game output", DISPLAY_FORMAT, o.extent)?;
    let start = lit.scene.camera;
    let mut plans = PlanLog {
        print: o.plans,
        unlit_frames: Vec::new(),
    };
    for n in 0..o.frames {
        // The game's camera: a slow fly-around that also rises and falls.
        let t = n as f32 / 60.0;
        let angle = t * 0.8;
        lit.scene.camera.eye = Vec3::new(
            7.0 * angle.cos(),
            start.eye.y + 0.8 * (t * 1.3).sin(),
            7.0 * angle.sin(),
        );
        // The crates turn; geometry stays uploaded, only transforms change.
        for (i, obj) in lit
            .scene
            .objects
            .iter_mut()
            .enumerate()
            .filter(|(_, o)| o.name.starts_with("crate"))
        {
            let a = (i as f32 - 1.0) / 6.0 * std::f32::consts::TAU;
            let h = obj.transform.to_scale_rotation_translation().0.y;
            obj.transform = Mat4::from_translation(Vec3::new(3.0 * a.cos(), h * 0.5, 3.0 * a.sin()))
                * Mat4::from_rotation_y(a + t)
                * Mat4::from_scale(Vec3::new(0.7, h, 0.7));
        }
        let last = n + 1 == o.frames;
        // readme: the game frame (begin)
        driver.frame_inspect(
            |frame, g| {
                lit.update(frame.slot, o.extent)?;
                let maps = lit.shadow_maps(g, frame.slot)?;
                let cubes = lit.captures(g, frame.slot, &maps);
                let hdr = lit.lighting(g, frame.slot, o.extent, &maps, &cubes);
                let graded = texmap::passes::fullscreen_pass(
                    g,
                    &ctx,
                    "grade",
                    grade,
                    hdr,
                    HDR_FORMAT,
                    o.extent,
                    [0.35, 0.2, 0.05, 1.15],
                )?;
                let display = lit.display(g, graded, o.extent);
                if last {
                    readback.add(g, display);
                }
                Ok(())
            },
            |compiled, ()| {
                plans.observe(n, compiled.plan());
                Ok(())
            },
        )?;
        // readme: the game frame (end)
    }
    driver.finish()?;
    readback.save_png(&o.out)?;
    if o.check {
        if !plans.unlit_frames.is_empty() {
            return Err(texmap::Error::Invalid(format!(
                "--check: {} of {} frames did not render the lit view (frames {:?})",
                plans.unlit_frames.len(),
                o.frames,
                plans.unlit_frames
            )));
        }
        check_image(&readback.rgba8()?)?;
    }
    ctx.wait_idle()?;
    ctx.messages().check()?;
    Ok(())
}

/// Each frame's plan: printed with `--plans`; frames that culled a pass of the lit view noted.
struct PlanLog {
    print: bool,
    unlit_frames: Vec<u32>,
}

impl PlanLog {
    fn observe(&mut self, n: u32, plan: &Plan) {
        let kept: Vec<&str> = plan.passes.iter().map(|p| p.name.as_ref()).collect();
        if self.print {
            println!("frame {n}: kept {kept:?}, culled {:?}", plan.culled);
        }
        // The game's own pass and the display transform: the end of the lit view.
        if !["grade", "tonemap"].iter().all(|p| kept.contains(p)) {
            self.unlit_frames.push(n);
        }
    }
}

/// `--check`: the frame is a picture, not a clear colour: its luminance spreads over a range and
/// no single colour covers most of it.
fn check_image(rgba: &[u8]) -> texmap::Result<()> {
    let px: Vec<&[u8]> = rgba.chunks_exact(4).collect();
    let luma: Vec<f64> = px
        .iter()
        .map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64)
        .collect();
    let mean = luma.iter().sum::<f64>() / luma.len() as f64;
    let sd = (luma.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / luma.len() as f64).sqrt();
    let mut counts = std::collections::HashMap::new();
    for p in &px {
        *counts.entry(*p).or_insert(0usize) += 1;
    }
    let top = counts.values().max().copied().unwrap_or(0) as f64 / px.len() as f64;
    if sd < 20.0 || top > 0.5 || counts.len() < 500 {
        return Err(texmap::Error::Invalid(format!(
            "--check: the frame looks empty (luminance sd {sd:.1}, {} colours, the commonest covers {:.0}%)",
            counts.len(),
            top * 100.0
        )));
    }
    println!(
        "texmap-example-game: check passed (luminance mean {mean:.1}, sd {sd:.1}, {} colours)",
        counts.len()
    );
    Ok(())
}

fn main() -> ExitCode {
    let o = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("texmap-example-game: {e}");
            return ExitCode::from(64);
        }
    };
    match run(&o) {
        Ok(()) => {
            println!(
                "texmap-example-game: {} frame(s), wrote {}",
                o.frames,
                o.out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("texmap-example-game: error: {e}");
            ExitCode::from(1)
        }
    }
}
