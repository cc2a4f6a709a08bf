//! The accumulation buffer: edge RMSE by sample pattern and count against the exact half-plane
//! coverage, and the accumulation format's precision over N additions.

use super::*;

/// Edge RMSE against the exact coverage of a half-plane (`reference::coverage::HalfPlaneEdge`,
/// the accumulation test's measure).
fn edge_rmse(ctx: &Context, pattern: Pattern, n: u32) -> Result<f64> {
    let edge = texmap::reference::coverage::HalfPlaneEdge::new(17.0, 64);
    let settings = AccumSettings {
        samples: n,
        pattern,
        ..Default::default()
    };
    let options = LitOptions {
        view: ViewMode::Unlit,
        ..Default::default()
    };
    let extent = vk::Extent2D {
        width: edge.size(),
        height: edge.size(),
    };
    let img = render_accumulated(ctx, edge.scene.clone(), extent, options, settings)?;
    let red: Vec<f32> = img.chunks_exact(4).map(|p| p[0]).collect();
    Ok(edge.rmse(&red)?.0)
}

pub(super) fn accumulation_cases(quick: bool) -> Vec<Case> {
    let counts: &[u32] = if quick { &[1, 16] } else { &[1, 4, 16, 64, 256] };
    let patterns = [
        ("grid", Pattern::Grid),
        ("halton", Pattern::Halton),
        ("random", Pattern::Random),
    ];
    let mut out = Vec::new();
    for &n in counts {
        for (pname, pattern) in patterns {
            let config = format!("{n}-{pname}");
            out.push(Case {
                technique: "accumulation",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    // Time per accumulated image: the measured sub-frame times N, plus one return
                    // and display (sub-frames cost the same for every pattern).
                    let settings = AccumSettings {
                        // Images of `warmup` sub-frames: the warm-up covers the first return and display
                        // (llvmpipe compiles shaders on first use), the measured frames hold several.
                        samples: sz.warmup.max(2),
                        pattern,
                        ..Default::default()
                    };
                    let options = LitOptions {
                        shadows: Some(ShadowSettings::default()),
                        ..Default::default()
                    };
                    let scene = procedural::shadow_demo(ShadowLight::Directional);
                    let mut w = Accum(
                        AccumRenderer::new(ctx, scene, 2, options, settings, HD, false)?,
                        None,
                    );
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    let e = edge_rmse(ctx, pattern, n)?;
                    let scaled = per_accumulated_image(&t, n);
                    Ok(row("accumulation", &config, HD, &scaled, e, "edge RMSE"))
                }),
            });
        }
    }
    out
}

/// Max error in 8-bit codes of N copies of 254/255 added with weight 1/N (the precision test).
fn precision_error(ctx: &Context, format: AccumFormat, n: u32) -> Result<f64> {
    let size = vk::Extent2D { width: 4, height: 4 };
    let target = vk::Format::R32G32B32A32_SFLOAT;
    let acc = Accumulator::new(ctx, format, target)?;
    let rb = Readback::new(ctx, "precision", target, size)?;
    let mut driver = FrameDriver::with_timed_passes(ctx, 1, 4)?;
    let v = 254.0f32 / 255.0;
    driver.frame(|_, g| {
        let src = g.create_image("constant", GraphImageDesc::d2(target, 4, 4));
        let src: ImageHandle = {
            let mut p = g.add_pass("constant", PassKind::Raster);
            let h = p.color(src, Load::Clear([v, v, v, 1.0]));
            p.record(|_| Ok(()));
            h
        };
        let ops: Vec<AccumOp> = (0..n)
            .map(|_| AccumOp::Add {
                source: src,
                weight: 1.0 / n as f32,
            })
            .collect();
        let (buf, _) = acc.apply(g, "accum", size, &ops);
        let out = acc.return_scaled(g, buf, GraphImageDesc::d2(target, 4, 4), 1.0);
        rb.add(g, out);
        Ok(())
    })?;
    driver.finish()?;
    let px = rb.rgba_f32()?;
    Ok(px
        .chunks_exact(4)
        .map(|p| ((p[0] - v).abs() * 255.0) as f64)
        .fold(0.0, f64::max))
}

pub(super) fn precision_cases(quick: bool) -> Vec<Case> {
    let counts: &[u32] = if quick {
        &[16, 256, 1024]
    } else {
        &[1, 16, 64, 256, 257, 1024, 4096]
    };
    let mut out = Vec::new();
    for (fname, format) in [
        ("rgba32f", AccumFormat::Rgba32F),
        ("rgba16f", AccumFormat::Rgba16F),
        ("rgba16unorm", AccumFormat::Rgba16Unorm),
    ] {
        for &n in counts {
            out.push(Case {
                technique: "accumulation-precision",
                config: format!("{fname}-{n}"),
                run: Box::new(move |ctx, _| {
                    let e = precision_error(ctx, format, n)?;
                    let t = Timing {
                        gpu: (f64::NAN, f64::NAN),
                        wall: (f64::NAN, f64::NAN),
                        cpu_ms: f64::NAN,
                        passes: Vec::new(),
                    };
                    Ok(row(
                        "accumulation-precision",
                        &format!("{fname}-{n}"),
                        vk::Extent2D { width: 4, height: 4 },
                        &t,
                        e,
                        "max error (8-bit codes)",
                    ))
                }),
            });
        }
    }
    out
}
