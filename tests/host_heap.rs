//! The host heap under a CPU device ([`texmap::vk::HostHeap`]): a CPU driver does each frame's
//! work in memory it takes from `malloc` and frees after the frame. With `HostHeap::Auto` (the
//! samples' and the bench's setting) the freed memory stays mapped, so a dense frame in steady state faults in (almost) no pages; with
//! the allocator left alone the same frame faults megabytes back in every frame.
//!
//! Each setting runs in a child process (the setting is process-wide), under validation, and
//! reports its minor page faults per frame after a warm-up.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use glam::{Mat4, Vec3};
use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::lit::{LitOptions, LitRenderer};
use texmap::passes::readback::Readback;
use texmap::passes::shadow::ShadowSettings;
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::scene::procedural::{plane, uv_sphere, SceneBuilder};
use texmap::scene::{Camera, Light, Material};
use texmap::vk::{Access, FrameRing};

const WARM_UP: u32 = 12;
const COUNTED: u32 = 24;
/// Pages (4 KiB) a steady-state frame may fault in with freed memory retained: 8 MiB. Without
/// validation the samples' frames fault in none; the validation layer's own bookkeeping faults
/// in about 4 MiB per frame of this scene. Left alone, the allocator faults in about 50 MiB.
const RETAINED_MAX: f64 = 2048.0;

/// This process's minor page faults so far (`/proc/self/stat`, field 10), all threads.
fn minor_faults() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command name (which may hold spaces) start at the state, field 3.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(7)?.parse().ok()
}

fn faults_per_frame(setting: &str) -> f64 {
    let child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "host_heap_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("ENGINE_HOST_HEAP", setting)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&child.stdout);
    assert!(
        child.status.success(),
        "child with ENGINE_HOST_HEAP={setting} failed: {:?}\n{stdout}\n{}",
        child.status,
        String::from_utf8_lossy(&child.stderr)
    );
    stdout
        .lines()
        .find_map(|l| l.split_once("FAULTS PER FRAME ").map(|(_, v)| v))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("child with ENGINE_HOST_HEAP={setting} printed no count:\n{stdout}"))
}

#[test]
fn a_cpu_device_keeps_the_drivers_frame_memory_mapped() {
    let Some(ctx) = context("a_cpu_device_keeps_the_drivers_frame_memory_mapped") else {
        return;
    };
    let listed = ctx
        .info()
        .workarounds
        .has(texmap::vk::Workaround::CpuDriverHeapChurn);
    let name = ctx.info().name.clone();
    drop(ctx);
    if !listed {
        eprintln!("SKIPPED host heap check: {name}'s driver is not on the workaround table for it");
        return;
    }
    if minor_faults().is_none() {
        eprintln!("SKIPPED host heap check: no /proc/self/stat on this system");
        return;
    }
    let retained = faults_per_frame("auto");
    let system = faults_per_frame("system");
    eprintln!("{name}: minor faults per frame, retained {retained:.0}, allocator left alone {system:.0}");
    assert!(
        retained <= RETAINED_MAX,
        "with the freed memory retained a steady frame still faults {retained:.0} pages (at most {RETAINED_MAX})"
    );
    // The allocator's own behaviour decides the other side; where it keeps the memory anyway
    // (another C library), there is nothing to compare.
    if system > 4.0 * RETAINED_MAX {
        assert!(
            retained * 4.0 <= system,
            "retaining saves less than 4x: {retained:.0} against {system:.0} pages per frame"
        );
    } else {
        eprintln!("the allocator left alone keeps this frame's memory too ({system:.0} pages per frame)");
    }
}

/// Renders a dense shadowed scene and prints its minor faults per counted frame (run by the
/// test above, in a child process with `ENGINE_HOST_HEAP` set).
#[test]
#[ignore = "run by a_cpu_device_keeps_the_drivers_frame_memory_mapped in a child process"]
fn host_heap_child() {
    let Some(ctx) = context("host_heap_child") else {
        return;
    };
    let mut b = SceneBuilder::new();
    let ground = b.mesh(plane(12.0, 4));
    let ball = b.mesh(uv_sphere(0.7, 96, 48));
    let grey = b.material(Material::default());
    b.object("ground", ground, grey, Mat4::IDENTITY);
    for i in 0..9 {
        let p = Vec3::new((i % 3) as f32 * 2.4 - 2.4, 0.8, (i / 3) as f32 * 2.4 - 2.4);
        b.object("ball", ball, grey, Mat4::from_translation(p));
    }
    b.lambertian_light(Light::Spot {
        position: Vec3::new(0.0, 8.0, 4.0),
        direction: Vec3::new(0.0, -8.0, -4.0).normalize(),
        color: Vec3::splat(60.0),
        range: None,
        inner_cone: 0.5,
        outer_cone: 0.6,
        casts_shadows: true,
    });
    b.camera(Camera {
        eye: Vec3::new(0.0, 6.0, 9.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 50f32.to_radians(),
        near: 0.1,
        far: 40.0,
    });
    let options = LitOptions {
        shadows: Some(ShadowSettings {
            size: 1024,
            ..Default::default()
        }),
        ..Default::default()
    };
    let extent = vk::Extent2D {
        width: 1280,
        height: 720,
    };
    let fif = 2;
    let mut lit = LitRenderer::with_options(&ctx, b.build(), fif, options).unwrap();
    let readback = Readback::new(&ctx, "readback", DISPLAY_FORMAT, extent).unwrap();
    let mut ring = FrameRing::new(&ctx, fif, 64).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let mut start = None;
    for n in 0..WARM_UP + COUNTED {
        if n == WARM_UP {
            ctx.wait_idle().unwrap();
            start = minor_faults();
        }
        ring.record(|frame| {
            lit.update(frame.slot, extent)?;
            let mut g = RenderGraph::new(&mut state);
            let display = lit.frame(&mut g, frame.slot, extent)?;
            // Read back the last frame only, as the samples do.
            if n + 1 == WARM_UP + COUNTED {
                readback.add(&mut g, display);
            } else {
                g.export(display, Access::TransferSrc);
            }
            g.compile()?.execute(frame, &mut resources)
        })
        .unwrap();
    }
    ring.finish().unwrap();
    let end = minor_faults();
    let image = readback.rgba8().unwrap();
    assert!(
        image.chunks(4).any(|p| p[..3] != image[..3]),
        "the frame rendered something"
    );
    let (Some(start), Some(end)) = (start, end) else {
        panic!("no /proc/self/stat");
    };
    println!("FAULTS PER FRAME {}", (end - start) as f64 / COUNTED as f64);
    drop(lit);
    assert_clean(&ctx);
}
