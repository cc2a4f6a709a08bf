//! The accumulation buffer's precision (Haeberli and Akeley 1990's claim: 16 bits per channel are
//! exact up to 256 images): N copies of a constant image v added with weight 1/N, returned with
//! scale 1 into RGBA32F, compared in 8-bit codes.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use texmap::graph::{GraphImageDesc, GraphResources, GraphState, Load, PassKind, RenderGraph};
use texmap::passes::accumulate::{AccumFormat, AccumMethod, AccumOp, Accumulator};
use texmap::passes::readback::Readback;
use texmap::vk::FrameRing;

const SIZE: vk::Extent2D = vk::Extent2D { width: 4, height: 4 };

/// (max, mean) error in 8-bit codes of accumulating `n` copies of `v` with weight 1/n.
fn accumulate(ctx: &texmap::vk::Context, acc: &Accumulator, v: f32, n: u32) -> (f64, f64) {
    let target = vk::Format::R32G32B32A32_SFLOAT;
    let readback = Readback::new(ctx, "readback", target, SIZE).unwrap();
    let mut ring = FrameRing::new(ctx, 1, 4).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(ctx);
    ring.record(|frame| {
        let mut g = RenderGraph::new(&mut state);
        let src = g.create_image("constant", GraphImageDesc::d2(target, SIZE.width, SIZE.height));
        let src = {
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
        let (buf, _) = acc.apply(&mut g, "accum", SIZE, &ops);
        let out = acc.return_scaled(
            &mut g,
            buf,
            GraphImageDesc::d2(target, SIZE.width, SIZE.height),
            1.0,
        );
        readback.add(&mut g, out);
        g.compile()?.execute(frame, &mut resources)
    })
    .unwrap();
    ring.finish().unwrap();
    let px = readback.rgba_f32().unwrap();
    let errs: Vec<f64> = px
        .chunks_exact(4)
        .flat_map(|p| p[..3].iter().map(|x| ((*x as f64) - v as f64).abs() * 255.0))
        .collect();
    let max = errs.iter().copied().fold(0.0, f64::max);
    (max, errs.iter().sum::<f64>() / errs.len() as f64)
}

#[test]
fn precision_by_format_and_count() {
    let Some(ctx) = context("accumulation_precision") else {
        return;
    };
    let counts = [1u32, 16, 64, 256, 257, 1024, 4096];
    let values = [1.0f32 / 255.0, 0.5, 254.0 / 255.0];
    let mut table = String::new();
    for (format, method) in [
        (AccumFormat::Rgba32F, AccumMethod::Blend),
        (AccumFormat::Rgba16F, AccumMethod::Blend),
        (AccumFormat::Rgba16Unorm, AccumMethod::Blend),
        (AccumFormat::Rgba32F, AccumMethod::Compute),
        (AccumFormat::Rgba16F, AccumMethod::Compute),
        (AccumFormat::Rgba16Unorm, AccumMethod::Compute),
    ] {
        let acc = match Accumulator::with_method(&ctx, format, vk::Format::R32G32B32A32_SFLOAT, method) {
            Ok(a) => a,
            Err(texmap::Error::Unsupported(why)) => {
                eprintln!("{format:?} {method:?}: skipped ({why})");
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        let mut worst = vec![0.0f64; counts.len()];
        for v in values {
            let mut row = Vec::new();
            for n in counts {
                let (max, mean) = accumulate(&ctx, &acc, v, n);
                row.push((n, max, mean));
            }
            table.push_str(&format!("{format:?} {method:?} v = {v:.4}: "));
            for (n, max, mean) in &row {
                table.push_str(&format!("N={n}: max {max:.3} mean {mean:.3}; "));
            }
            table.push('\n');
            for (w, r) in worst.iter_mut().zip(&row) {
                *w = w.max(r.1);
            }
        }
        // Worst case over the values (0.5 / N is exact in UNORM16 for powers of two, so the error
        // shows on the other two values).
        let at = |k: u32| worst[counts.iter().position(|&c| c == k).unwrap()];
        match format {
            AccumFormat::Rgba32F => assert!(at(4096) <= 0.5, "RGBA32F at 4096: {} codes", at(4096)),
            AccumFormat::Rgba16Unorm => {
                for k in [1, 16, 64, 256] {
                    assert!(at(k) <= 0.5, "UNORM16 at {k}: {} codes", at(k));
                }
                assert!(
                    at(4096) > 0.5 && at(4096) > 2.0 * at(256),
                    "UNORM16 must get worse past 256: {worst:?}"
                );
            }
            AccumFormat::Rgba16F => {}
        }
    }
    eprintln!("accumulation error in 8-bit codes (max, mean):\n{table}");
    assert_clean(&ctx);
}
