//! The samples' command-line contracts, run as their binaries: the forward sample against its
//! golden image, every accumulation sample's PNG and float output, and usage errors that are
//! clear messages, never panics.
#![forbid(unsafe_code)]

#[path = "../../tests/common/mod.rs"]
mod common;
use common::context;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The red channel of an RGBA float image.
fn red(px: &[f32]) -> Vec<f32> {
    px.chunks_exact(4).map(|p| p[0]).collect()
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Per-channel comparison: (mean absolute difference, max difference, fraction of pixels with a
/// channel off by more than 2 codes).
fn compare(a: &image::RgbaImage, b: &image::RgbaImage) -> (f64, u8, f64) {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut sum, mut max, mut off) = (0u64, 0u8, 0usize);
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        let d = (0..4).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0);
        sum += (0..3).map(|c| pa[c].abs_diff(pb[c]) as u64).sum::<u64>();
        max = max.max(d);
        off += usize::from(d > 2);
    }
    let n = (a.width() * a.height()) as f64;
    (sum as f64 / (3.0 * n), max, off as f64 / n)
}

/// The forward sample, run as its binary with validation, against the golden image: mean error
/// ≤ 0.5 codes, at most 0.5% of pixels more than 2 codes off, none more than 48 (an edge pixel
/// may flip between two surfaces on another rasterizer). The golden was rendered on lavapipe
/// (Mesa 22.3.6, LLVM 15, 256-bit) and inspected; `ENGINE_UPDATE_GOLDEN=1` rewrites it.
#[test]
fn forward_sample_matches_golden() {
    let Some(ctx) = context("forward_sample_matches_golden") else {
        return;
    };
    drop(ctx);
    let out = std::env::temp_dir().join(format!("texmap-forward-{}.png", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_forward"))
        .args(["--validation", "--size", "320x180", "--frames", "4", "--out"])
        .arg(&out)
        .env("ENGINE_PIPELINE_CACHE_DIR", "")
        .status()
        .expect("run forward");
    assert!(status.success(), "forward exited with {status}");
    let got = image::open(&out).expect("read output").to_rgba8();
    let _ = std::fs::remove_file(&out);
    let golden_path = golden_dir().join("forward_320x180.png");
    if std::env::var("ENGINE_UPDATE_GOLDEN").as_deref() == Ok("1") {
        got.save(&golden_path).unwrap();
        eprintln!("wrote {}", golden_path.display());
        return;
    }
    let golden = image::open(&golden_path).expect("golden image").to_rgba8();
    let (mean, max, off) = compare(&got, &golden);
    eprintln!(
        "forward vs golden: mean {mean:.4}, max {max}, off>2 {:.4}%",
        off * 100.0
    );
    assert!(
        mean <= 0.5 && off <= 0.005 && max <= 48,
        "mean {mean}, max {max}, off {off}"
    );

    // Negative control for the metric: a slightly different light must fail it.
    let mut shifted = golden.clone();
    for p in shifted.pixels_mut() {
        p[0] = p[0].saturating_add(6);
    }
    let (mean, _, off) = compare(&shifted, &golden);
    assert!(
        mean > 0.5 || off > 0.005,
        "the tolerance accepts a visibly different image"
    );
}

/// The sample fails loudly: a bad size is a usage error, not a panic.
#[test]
fn forward_sample_rejects_bad_arguments() {
    let out = Command::new(env!("CARGO_BIN_EXE_forward"))
        .args(["--size", "0x10"])
        .output()
        .expect("run forward");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("width and height"), "{err}");
}

// The command-line contract of the four accumulation samples

fn run_sample(exe: &str, args: &[&str]) -> std::process::Output {
    std::process::Command::new(exe)
        .args(args)
        .env("ENGINE_PIPELINE_CACHE_DIR", "")
        .output()
        .expect("run sample")
}

#[test]
fn samples_write_png_and_float_output() {
    let Some(ctx) = context("effects_samples") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-effects-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("soft.png");
    let npy = dir.join("soft.npy");
    let out = run_sample(
        env!("CARGO_BIN_EXE_soft_shadows"),
        &[
            "--validation",
            "--size",
            "64x48",
            "--samples",
            "8",
            "--view",
            "shadow",
            "--area-light",
            "-3,6,2 -2,6,2 -2,6,3 -3,6,3",
            "--out",
            png.to_str().unwrap(),
            "--float-out",
            npy.to_str().unwrap(),
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (w, h, px) = engine::effects::renderer::read_npy(&npy).unwrap();
    assert_eq!((w, h), (64, 48));
    assert!(px.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    // Some of the floor is in shadow, some lit, some partly: a visible fraction, not a mask.
    let vis = red(&px);
    assert!(vis.iter().any(|&v| v > 0.99) && vis.iter().any(|&v| v > 0.05 && v < 0.95));
    let img = image::open(&png).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (64, 48));
    // Past 256 images, in the 1990 precision: runs and stays finite.
    for (exe, extra) in [
        (
            env!("CARGO_BIN_EXE_accumulation_aa"),
            vec!["--samples", "300", "--accum-format", "rgba16unorm"],
        ),
        (
            env!("CARGO_BIN_EXE_motion_blur"),
            vec!["--samples", "4", "--view", "unlit"],
        ),
        (
            env!("CARGO_BIN_EXE_depth_of_field"),
            vec!["--samples", "4", "--aperture", "0.3", "--focus", "5"],
        ),
    ] {
        let npy = dir.join("x.npy");
        let mut args = vec!["--validation", "--size", "32x24", "--out"];
        let png = dir.join("x.png");
        args.push(png.to_str().unwrap());
        args.extend(["--float-out", npy.to_str().unwrap()]);
        args.extend(extra);
        let out = run_sample(exe, &args);
        assert!(
            out.status.success(),
            "{exe}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (_, _, px) = engine::effects::renderer::read_npy(&npy).unwrap();
        assert!(px.iter().all(|v| v.is_finite()), "{exe}: NaN in the output");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn samples_reject_bad_effect_arguments() {
    for (exe, args, needle) in [
        (
            env!("CARGO_BIN_EXE_soft_shadows"),
            vec!["--area-light", "0,0,0 1,0,0"],
            "four corners",
        ),
        (
            env!("CARGO_BIN_EXE_soft_shadows"),
            vec!["--area-light", "0,2,0 1,2,0 0,2,1 1,2,1"],
            "parallelogram",
        ),
        (
            env!("CARGO_BIN_EXE_accumulation_aa"),
            vec!["--pattern", "sobol"],
            "expected grid",
        ),
        (
            env!("CARGO_BIN_EXE_depth_of_field"),
            vec!["--aperture", "-1"],
            "aperture",
        ),
        (
            env!("CARGO_BIN_EXE_motion_blur"),
            vec!["--motion", "1,0"],
            "x,y,z",
        ),
        (
            env!("CARGO_BIN_EXE_motion_blur"),
            vec!["--samples", "0"],
            "at least 1",
        ),
    ] {
        let mut a = vec!["--size", "16x16"];
        a.extend(args.iter());
        let out = run_sample(exe, &a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{exe} {args:?} succeeded");
        assert!(err.contains(needle), "{exe} {args:?}: {err}");
        assert!(!err.contains("panicked"), "{exe} {args:?} panicked: {err}");
    }
}

/// Bad reflection arguments are clear errors, never panics.
#[test]
fn reflection_samples_reject_bad_arguments() {
    let dir = std::env::temp_dir().join(format!("texmap-refl-args-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let square = dir.join("square.png");
    image::RgbaImage::from_pixel(8, 8, image::Rgba([200, 100, 50, 255]))
        .save(&square)
        .unwrap();
    let sq = square.to_str().unwrap().to_string();
    let five = [sq.as_str(); 5].join(",");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--face-size", "0"], "face size"),
        (vec!["--update", "rr7"], "rrK"),
        (vec!["--lookup", "fisheye"], "expected cube"),
        (vec!["--env", sq.as_str()], "twice as wide"),
        (vec!["--env", "no-such-file.png"], "cannot read image"),
        (vec!["--env-faces", five.as_str()], "six files"),
    ];
    for (args, needle) in cases {
        let mut a = vec!["--size", "16x16", "--frames", "1"];
        a.extend(args.iter());
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_cube_reflection"))
            .args(&a)
            .env("ENGINE_PIPELINE_CACHE_DIR", "")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    // Six faces of one square image are a valid (uniform) environment.
    let six = [sq.as_str(); 6].join(",");
    let png = dir.join("ok.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cube_reflection"))
        .args([
            "--validation",
            "--size",
            "32x24",
            "--frames",
            "1",
            "--face-size",
            "16",
            "--env-faces",
            &six,
            "--out",
        ])
        .arg(&png)
        .env("ENGINE_PIPELINE_CACHE_DIR", "")
        .output()
        .unwrap();
    if common::context("reflections_env_faces").is_some() {
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
