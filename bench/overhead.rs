//! The render graph's overhead per frame: declare and compile time, allocations by phase, passes
//! and barriers, on the samples' frames.

use super::*;

pub(super) struct Overhead {
    pub(super) frame: &'static str,
    pub(super) declare_compile_us: (f64, f64),
    pub(super) allocations: f64,
    /// Allocations per frame in declare, compile and execute.
    pub(super) phases: [f64; 3],
    pub(super) passes: usize,
    pub(super) barriers: usize,
}

fn barrier_count(plan: &str) -> usize {
    plan.lines()
        .next()
        .and_then(|l| l.split(", ").find(|s| s.contains("barrier(s)")))
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

fn overhead(ctx: &Context, frame: &'static str, w: &mut dyn Workload, iterations: u32) -> Result<Overhead> {
    let extent = HD;
    // The graph's own phases, each counted apart: this loop opens the frame driver's step
    // (texmap::frame) to put marks between declare, compile and execute.
    let mut ring = FrameRing::new(ctx, 2, 64)?;
    let mut state = GraphState::new();
    let mut res = GraphResources::new(ctx);
    let mut plan = String::new();
    // Warm up, then count allocations over 20 whole frames, split by phase.
    let mut allocs = 0u64;
    let mut phases = [0u64; 3];
    for n in 0..30u64 {
        let before = ALLOC.allocations();
        let mut marks = [0u64; 3];
        ring.record(|f| {
            w.update(f.slot, extent, f.number)?;
            let m0 = ALLOC.allocations();
            let mut g = RenderGraph::new(&mut state);
            w.declare(&mut g, f.slot, extent, f.number)?;
            let m1 = ALLOC.allocations();
            let c = g.compile()?;
            let m2 = ALLOC.allocations();
            if n == 0 {
                plan = c.plan().to_text();
            }
            let r = c.execute(f, &mut res);
            marks = [m1 - m0, m2 - m1, ALLOC.allocations() - m2];
            r
        })?;
        if n >= 10 {
            allocs += ALLOC.allocations() - before;
            for (p, m) in phases.iter_mut().zip(marks) {
                *p += m;
            }
        }
    }
    ring.finish()?;
    // Declare + compile only, against a state that has seen the frame.
    let mut times = Vec::with_capacity(iterations as usize);
    for i in 0..iterations {
        let start = Instant::now();
        let mut g = RenderGraph::new(&mut state);
        w.declare(&mut g, 0, extent, i as u64 % 2)?;
        let c = g.compile()?;
        times.push(start.elapsed().as_secs_f64() * 1e6);
        drop(c);
    }
    Ok(Overhead {
        frame,
        declare_compile_us: min_med(&times),
        allocations: allocs as f64 / 20.0,
        phases: phases.map(|p| p as f64 / 20.0),
        passes: plan.lines().filter(|l| l.starts_with("pass ")).count(),
        barriers: barrier_count(&plan),
    })
}

pub(super) fn graph_overhead(ctx: &Context, quick: bool) -> Result<Vec<Overhead>> {
    let it = if quick { 500 } else { 10_000 };
    let lit = |scene: Scene, options: LitOptions| -> Result<Lit> {
        Ok(Lit(LitRenderer::with_options(ctx, scene, 2, options)?))
    };
    let shadows = LitOptions {
        shadows: Some(ShadowSettings::default()),
        ..Default::default()
    };
    let mut out = vec![
        overhead(
            ctx,
            "forward",
            &mut lit(procedural::forward_demo(0.0), LitOptions::default())?,
            it,
        )?,
        overhead(
            ctx,
            "shadow_mapping",
            &mut lit(procedural::shadow_demo(ShadowLight::Spot), shadows)?,
            it,
        )?,
        overhead(
            ctx,
            "point_shadows",
            &mut lit(procedural::shadow_demo(ShadowLight::Point), shadows)?,
            it,
        )?,
    ];
    let settings = AccumSettings {
        samples: 16,
        ..Default::default()
    };
    let mut acc = Accum(
        AccumRenderer::new(
            ctx,
            procedural::shadow_demo(ShadowLight::Directional),
            2,
            shadows,
            settings,
            HD,
            false,
        )?,
        None,
    );
    out.push(overhead(ctx, "accumulation sub-frame", &mut acc, it)?);
    let refl = LitOptions {
        shadows: Some(ShadowSettings::default()),
        reflections: Some(ReflectionSettings::default()),
        ..Default::default()
    };
    out.push(overhead(
        ctx,
        "cube_reflection",
        &mut lit(procedural::reflection_demo(0.0, true), refl)?,
        it,
    )?);
    Ok(out)
}
