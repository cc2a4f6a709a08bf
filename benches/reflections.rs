//! Probe capture cost: for face sizes 128–1024, six passes against one layered pass (and the
//! mip chain), GPU time of the capture passes of the embedded reflection scene's two probes per
//! frame at 1280x720 (timestamps, min / median over 12 frames after 4 of warm-up), and the frame.
//!
//! `cargo bench --bench reflections` (validation off; set VK_DRIVER_FILES to pick lavapipe).
#![forbid(unsafe_code)]

use ash::vk;
use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::lit::{LitOptions, LitRenderer};
use texmap::passes::reflect::ReflectionSettings;
use texmap::passes::shadow::{CubeMode, ShadowSettings};
use texmap::scene::procedural;
use texmap::vk::{Context, ContextDesc, FrameRing};

fn min_med(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

fn main() {
    let ctx = Context::new(&ContextDesc {
        app_name: "reflections bench".into(),
        validation: false,
        ..Default::default()
    })
    .expect("context");
    println!("device: {}", ctx.info().name);
    let extent = vk::Extent2D {
        width: 1280,
        height: 720,
    };
    println!("face  mode     capture ms (min / median)   mips ms   frame ms (min / median)");
    for face_size in [128u32, 256, 512, 1024] {
        for mode in [CubeMode::SixPasses, CubeMode::Layered] {
            let options = LitOptions {
                shadows: Some(ShadowSettings::default()),
                reflections: Some(ReflectionSettings {
                    face_size,
                    mode,
                    ..Default::default()
                }),
                ..Default::default()
            };
            let scene = procedural::reflection_demo(0.0, true);
            let mut lit = LitRenderer::with_options(&ctx, scene, 2, options).expect("renderer");
            let mut ring = FrameRing::new(&ctx, 2, 64).expect("ring");
            let mut state = GraphState::new();
            let mut res = GraphResources::new(&ctx);
            let (mut cap, mut mips, mut total) = (Vec::new(), Vec::new(), Vec::new());
            for f in 0..16 {
                let (_, _, t) = ring
                    .record(|frame| {
                        lit.update(frame.slot, extent)?;
                        let mut g = RenderGraph::new(&mut state);
                        let d = lit.frame(&mut g, frame.slot, extent)?;
                        g.export(d, texmap::vk::Access::FragmentSampled);
                        g.compile()?.execute(frame, &mut res)
                    })
                    .expect("frame");
                if f >= 6 && !t.is_empty() {
                    let sum = |pred: &dyn Fn(&str) -> bool| {
                        t.iter().filter(|p| pred(&p.name)).map(|p| p.ms).sum::<f64>()
                    };
                    cap.push(sum(&|n| {
                        n.starts_with("probe sky") || n.starts_with("capture") || n == "probe mirrors"
                    }));
                    mips.push(sum(&|n| n == "probe mips"));
                    total.push(t.iter().map(|p| p.ms).sum());
                }
            }
            ring.finish().expect("finish");
            let (c0, c1) = min_med(cap);
            let (m0, _) = min_med(mips);
            let (t0, t1) = min_med(total);
            println!(
                "{face_size:<5} {:<8} {c0:9.2} / {c1:9.2}        {m0:7.2}   {t0:8.2} / {t1:8.2}",
                format!("{mode:?}")
            );
        }
    }
}
