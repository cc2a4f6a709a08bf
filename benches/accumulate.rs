//! The accumulation buffer's cost: N sub-frames accumulated (shadow + forward + add each, then
//! one return and display transform) against N plain frames of the same renderer (shadow +
//! forward + display transform each), at 1280x720 on the embedded shadow scene. Wall time per
//! image (min / median over runs, after a warm-up run), GPU time per sub-frame, and the ratio.
//!
//! `cargo bench --bench accumulate` (validation off; set VK_DRIVER_FILES to pick lavapipe).
#![forbid(unsafe_code)]

use std::time::Instant;

use ash::vk;
use texmap::effects::renderer::AccumRenderer;
use texmap::effects::AccumSettings;
use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::accumulate::AccumMethod;
use texmap::passes::lit::{LitOptions, LitRenderer};
use texmap::passes::shadow::ShadowSettings;
use texmap::scene::procedural::{self, ShadowLight};
use texmap::vk::{Context, ContextDesc, FrameRing, PassTiming};

const N: u32 = 32;
const RUNS: usize = 6;
const EXTENT: vk::Extent2D = vk::Extent2D {
    width: 1280,
    height: 720,
};

fn min_med(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

/// Per run: wall ms for N frames and every frame's timings.
type Runs = Vec<(f64, Vec<Vec<PassTiming>>)>;

fn run(
    ctx: &Context,
    mut frame: impl FnMut(&mut FrameRing, &mut GraphState, &mut GraphResources, u64) -> Vec<PassTiming>,
) -> Runs {
    let mut ring = FrameRing::new(ctx, 2, 16).expect("ring");
    let mut state = GraphState::new();
    let mut res = GraphResources::new(ctx);
    let mut out = Vec::new();
    let mut number = 0;
    for r in 0..=RUNS {
        ring.finish().expect("finish");
        let start = Instant::now();
        let mut timings = Vec::new();
        for _ in 0..N {
            timings.push(frame(&mut ring, &mut state, &mut res, number));
            number += 1;
        }
        timings.push(ring.finish().expect("finish"));
        if r > 0 {
            out.push((start.elapsed().as_secs_f64() * 1e3, timings));
        }
    }
    out
}

fn report(name: &str, runs: &Runs) -> f64 {
    let wall = min_med(runs.iter().map(|r| r.0).collect());
    let mut passes: Vec<String> = Vec::new();
    for t in runs.iter().flat_map(|r| r.1.iter().flatten()) {
        if !passes.contains(&t.name) {
            passes.push(t.name.clone());
        }
    }
    println!(
        "{name}: wall per {N} frames {:.1} / {:.1} ms (min / median of {RUNS})",
        wall.0, wall.1
    );
    for p in passes {
        let per_frame: Vec<f64> = runs
            .iter()
            .flat_map(|r| r.1.iter())
            .map(|f| f.iter().filter(|t| t.name == p).map(|t| t.ms).sum::<f64>())
            .filter(|&ms| ms > 0.0)
            .collect();
        if !per_frame.is_empty() {
            let (a, b) = min_med(per_frame);
            println!("    {p:<20} {a:7.3} / {b:7.3} ms");
        }
    }
    wall.1
}

fn main() {
    let ctx = Context::new(&ContextDesc {
        app_name: "accumulate bench".into(),
        validation: false,
        ..Default::default()
    })
    .expect("context");
    println!("device: {}", ctx.info().name);
    let scene = procedural::shadow_demo(ShadowLight::Directional);
    let options = LitOptions {
        shadows: Some(ShadowSettings::default()),
        ..Default::default()
    };
    let mut lit = LitRenderer::with_options(&ctx, scene.clone(), 2, options).expect("renderer");
    let plain = run(&ctx, |ring, state, res, _| {
        ring.record(|frame| {
            lit.update(frame.slot, EXTENT)?;
            let mut g = RenderGraph::new(state);
            let d = lit.frame(&mut g, frame.slot, EXTENT)?;
            g.export(d, texmap::vk::Access::FragmentSampled);
            g.compile()?.execute(frame, res)
        })
        .expect("frame")
        .2
    });
    let a = report("plain frames (shadow + forward + display)", &plain);
    for method in [AccumMethod::Blend, AccumMethod::Compute] {
        let settings = AccumSettings {
            samples: N,
            method,
            ..Default::default()
        };
        let mut acc =
            AccumRenderer::new(&ctx, scene.clone(), 2, options, settings, EXTENT, false).expect("accum");
        let accumulated = run(&ctx, |ring, state, res, _| {
            let sub = acc.next_subframe();
            ring.record(|frame| {
                acc.update(frame.slot, EXTENT, sub)?;
                let mut g = RenderGraph::new(state);
                if let Some(d) = acc.frame(&mut g, frame.slot, EXTENT, sub)? {
                    g.export(d, texmap::vk::Access::FragmentSampled);
                }
                g.compile()?.execute(frame, res)
            })
            .expect("frame")
            .2
        });
        let b = report(
            &format!("accumulated sub-frames, {method:?} add (shadow + forward + add; one return + display)"),
            &accumulated,
        );
        println!(
            "{method:?}: accumulation / plain wall (medians): {:.3} ({:+.1}%)",
            b / a,
            (b / a - 1.0) * 100.0
        );
    }
}
