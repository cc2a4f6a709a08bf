//! Shadow-map cost against accuracy: for map sizes 512–4096 and each filter, the GPU time of the
//! shadow pass and of the lighting pass at 1280x720 (timestamps, min / median over 16 frames after
//! 4 of warm-up), and the mismatch against the ray-cast reference (320x180, light-facing pixels
//! outside a 2-pixel edge band). Then the point light's cube: six passes against one layered pass.
//!
//! `cargo bench --bench shadows` (validation off; set VK_DRIVER_FILES to pick lavapipe).
#![forbid(unsafe_code)]

use ash::vk;
use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::forward::ViewMode;
use texmap::passes::lit::{render_rgba8_with, LitOptions, LitRenderer};
use texmap::passes::readback::Readback;
use texmap::passes::shadow::{BiasMode, CubeMode, DepthFormat, Filter, ShadowSettings, ShadowUpdate};
use texmap::reference::{shadow_reference, Bvh};
use texmap::scene::procedural::{self, ShadowLight};
use texmap::scene::Scene;
use texmap::vk::{Context, ContextDesc, FrameRing};

fn min_med(mut v: Vec<f64>) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

/// GPU ms per pass-name prefix: (shadow passes, forward, whole frame), each (min, median).
fn time(ctx: &Context, scene: &Scene, st: ShadowSettings) -> [(f64, f64); 3] {
    let extent = vk::Extent2D {
        width: 1280,
        height: 720,
    };
    let options = LitOptions {
        shadows: Some(st),
        view: ViewMode::Lit,
        ..Default::default()
    };
    let mut lit = LitRenderer::with_options(ctx, scene.clone(), 2, options).expect("renderer");
    let mut ring = FrameRing::new(ctx, 2, 16).expect("ring");
    let rb = [
        Readback::new(ctx, "rb0", texmap::passes::tonemap::DISPLAY_FORMAT, extent).expect("rb"),
        Readback::new(ctx, "rb1", texmap::passes::tonemap::DISPLAY_FORMAT, extent).expect("rb"),
    ];
    let mut state = GraphState::new();
    let mut res = GraphResources::new(ctx);
    let (mut sh, mut fw, mut tot) = (Vec::new(), Vec::new(), Vec::new());
    for f in 0..22 {
        let (_, _, timings) = ring
            .record(|frame| {
                lit.update(frame.slot, extent)?;
                let mut g = RenderGraph::new(&mut state);
                let d = lit.frame(&mut g, frame.slot, extent)?;
                rb[frame.slot].add(&mut g, d);
                g.compile()?.execute(frame, &mut res)
            })
            .expect("frame");
        if f >= 6 && !timings.is_empty() {
            sh.push(
                timings
                    .iter()
                    .filter(|t| t.name.starts_with("shadow"))
                    .map(|t| t.ms)
                    .sum(),
            );
            fw.push(timings.iter().filter(|t| t.name == "forward").map(|t| t.ms).sum());
            tot.push(timings.iter().map(|t| t.ms).sum());
        }
    }
    ring.finish().expect("finish");
    [min_med(sh), min_med(fw), min_med(tot)]
}

fn mismatch(ctx: &Context, scene: &Scene, st: ShadowSettings) -> f64 {
    let (w, h) = (320, 180);
    let options = LitOptions {
        shadows: Some(st),
        view: ViewMode::Shadow,
        ..Default::default()
    };
    let img = render_rgba8_with(
        ctx,
        scene.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        options,
    )
    .expect("render");
    let bvh = Bvh::new(scene);
    let light = scene.lights.iter().find(|l| l.casts_shadows()).expect("caster");
    let r = shadow_reference(scene, &bvh, light, w, h);
    let vis: Vec<f32> = img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect();
    r.mismatch(&vis, 2).0
}

fn main() {
    let ctx = Context::new(&ContextDesc {
        app_name: "shadow bench".into(),
        validation: false,
        device: None,
        pipeline_cache_dir: None,
        ..Default::default()
    })
    .expect("a Vulkan device");
    println!("device: {} ({})", ctx.info().name, ctx.info().driver);
    let filters = [
        ("nearest", Filter::Nearest),
        ("hw2x2", Filter::Hardware2x2),
        ("pcf3", Filter::Pcf(3)),
        ("pcf5", Filter::Pcf(5)),
        (
            "poisson16",
            Filter::Poisson {
                taps: 16,
                radius: 2.5,
            },
        ),
        (
            "poisson32",
            Filter::Poisson {
                taps: 32,
                radius: 2.5,
            },
        ),
        ("pcss", Filter::Pcss { light_size: 0.02 }),
    ];
    for kind in [ShadowLight::Directional, ShadowLight::Spot] {
        let scene = procedural::shadow_demo(kind);
        println!("\n{kind:?} light, 1280x720, auto bias, D32: ms min/median (shadow pass | lighting | frame), mismatch");
        for size in [512u32, 1024, 2048, 4096] {
            for (name, filter) in filters {
                let st = ShadowSettings {
                    size,
                    format: DepthFormat::D32,
                    bias: BiasMode::Auto,
                    filter,
                    cube: CubeMode::Layered,
                    // The pass is what is timed: rendered every frame.
                    update: ShadowUpdate::EveryFrame,
                    cascades: None,
                };
                let [s, f, t] = time(&ctx, &scene, st);
                let m = mismatch(&ctx, &scene, st);
                println!(
                    "  {size:>4} {name:<9} {:7.2}/{:7.2} | {:7.2}/{:7.2} | {:7.2}/{:7.2}   {:.3}%",
                    s.0,
                    s.1,
                    f.0,
                    f.1,
                    t.0,
                    t.1,
                    m * 100.0
                );
            }
        }
    }
    let scene = procedural::shadow_demo(ShadowLight::Point);
    println!("\nPoint light cube, 1280x720, hw2x2: shadow passes ms min/median, six passes vs layered");
    for size in [256u32, 512, 1024] {
        let mut row = Vec::new();
        for cube in [CubeMode::SixPasses, CubeMode::Layered] {
            let st = ShadowSettings {
                size,
                format: DepthFormat::D32,
                bias: BiasMode::Auto,
                filter: Filter::Hardware2x2,
                cube,
                update: ShadowUpdate::EveryFrame,
                cascades: None,
            };
            row.push(time(&ctx, &scene, st)[0]);
        }
        println!(
            "  {size:>4}: six {:6.2}/{:6.2}  layered {:6.2}/{:6.2}  mismatch {:.3}%",
            row[0].0,
            row[0].1,
            row[1].0,
            row[1].1,
            mismatch(
                &ctx,
                &scene,
                ShadowSettings {
                    size,
                    ..Default::default()
                }
            ) * 100.0
        );
    }
}
