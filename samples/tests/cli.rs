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
/// A flag the sample does not read is a one-line warning naming it and why, and the run goes on;
/// a flag it reads gives none.
#[test]
fn flags_a_sample_does_not_read_are_warned_about() {
    let Some(ctx) = context("flags_a_sample_does_not_read_are_warned_about") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-ignored-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("f.png");
    let out = run_sample(
        env!("CARGO_BIN_EXE_forward"),
        &[
            "--headless",
            "--size",
            "32x24",
            "--frames",
            "1",
            "--env",
            "missing.png",
            "--samples",
            "8",
            "--face-size",
            "64",
            "--edit-every",
            "5",
            "--out",
            png.to_str().unwrap(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let warnings: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("forward: warning: "))
        .collect();
    assert_eq!(warnings.len(), 4, "{stderr}");
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("--edit-every ignored") && w.contains("dynamic_scene")),
        "{stderr}"
    );
    assert!(warnings.iter().any(|w| w.contains("--env ignored")), "{stderr}");
    assert!(
        warnings.iter().any(|w| w.contains("--samples ignored")),
        "{stderr}"
    );
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("--face-size ignored") && w.contains("--reflections on")),
        "{stderr}"
    );
    // Read flags: no warning.
    let out = run_sample(
        env!("CARGO_BIN_EXE_forward"),
        &[
            "--headless",
            "--size",
            "32x24",
            "--frames",
            "1",
            "--reflections",
            "on",
            "--face-size",
            "16",
            "--out",
            png.to_str().unwrap(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("warning:"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// SIGINT or SIGTERM during a long accumulation: the run stops after the current sub-frame,
/// exits 130 or 143, leaves the previous `--out` as it was and writes no float output; with
/// `--partial-ok` the last completed image goes to `<out>.partial.png`.
#[test]
fn a_signal_stops_a_long_accumulation_cleanly() {
    let Some(ctx) = context("a_signal_stops_a_long_accumulation_cleanly") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-signal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (signal, code, partial) in [("INT", 130, false), ("TERM", 143, true)] {
        let png = dir.join("acc.png");
        let npy = dir.join("acc.npy");
        std::fs::write(&png, b"previous contents").unwrap();
        let _ = std::fs::remove_file(&npy);
        let mut args = vec![
            "--headless".to_string(),
            "--validation".into(),
            "--size".into(),
            "32x24".into(),
            "--samples".into(),
            "4".into(),
            "--frames".into(),
            "100000".into(),
            "--out".into(),
            png.to_str().unwrap().into(),
            "--float-out".into(),
            npy.to_str().unwrap().into(),
        ];
        if partial {
            args.push("--partial-ok".into());
        }
        let child = Command::new(env!("CARGO_BIN_EXE_accumulation_aa"))
            .args(&args)
            .env("ENGINE_PIPELINE_CACHE_DIR", "")
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn");
        std::thread::sleep(std::time::Duration::from_millis(2500));
        let sent = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .expect("kill");
        assert!(sent.success());
        let out = child.wait_with_output().expect("wait");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "SIG{signal}: {stderr}");
        assert!(
            stderr.contains(&format!("interrupted by SIG{signal}")),
            "{stderr}"
        );
        assert_eq!(
            std::fs::read(&png).unwrap(),
            b"previous contents",
            "--out untouched"
        );
        assert!(!npy.exists(), "no float output from a stopped run");
        let partial_png = dir.join("acc.partial.png");
        assert_eq!(partial_png.exists(), partial, "{stderr}");
        if partial {
            let img = image::open(&partial_png)
                .expect("the partial image is a PNG")
                .to_rgba8();
            assert_eq!(img.dimensions(), (32, 24));
            assert!(dir.join("acc.partial.npy").exists());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Degraded environments give a clear message or a working fallback: no loader, no driver, no
/// validation layer, a misspelt feature switch, and a masked feature (layered rendering hidden:
/// point shadows and probe captures fall back to six passes, with the same image).
#[test]
fn degraded_environments_are_named_or_fall_back() {
    let Some(ctx) = context("degraded_environments_are_named_or_fall_back") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-degraded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |exe: &str, env: &[(&str, &str)], args: &[&str]| {
        let mut c = Command::new(exe);
        c.args(args).env("ENGINE_PIPELINE_CACHE_DIR", "");
        for (k, v) in env {
            c.env(k, v);
        }
        c.output().expect("run")
    };
    let forward = env!("CARGO_BIN_EXE_forward");
    let png = dir.join("f.png");
    let out_args = [
        "--headless",
        "--frames",
        "1",
        "--size",
        "32x24",
        "--out",
        png.to_str().unwrap(),
    ];
    for (env, args, needle) in [
        (
            vec![("ENGINE_VULKAN_LOADER", "/nonexistent/libvulkan.so.1")],
            vec![],
            "Vulkan loader not available: /nonexistent/libvulkan.so.1 (ENGINE_VULKAN_LOADER)",
        ),
        (
            vec![
                ("VK_DRIVER_FILES", "/nonexistent.json"),
                ("VK_ICD_FILENAMES", "/nonexistent.json"),
            ],
            vec![],
            "no Vulkan driver found",
        ),
        (
            vec![("VK_LAYER_PATH", "/nonexistent")],
            vec!["--validation"],
            "VK_LAYER_KHRONOS_validation is not installed",
        ),
        (
            vec![("ENGINE_DISABLE_FEATURES", "shaderOutputLayr")],
            vec![],
            "unknown feature `shaderOutputLayr`",
        ),
    ] {
        let mut a: Vec<&str> = out_args.to_vec();
        a.extend(args);
        let out = run(forward, &env, &a);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{env:?}: {stderr}");
        assert!(stderr.contains(needle), "{env:?}: `{stderr}` lacks `{needle}`");
    }
    // Layered rendering hidden: six passes instead of one, the same image, no validation message.
    let shadow_passes = |plan: &str| {
        plan.lines()
            .filter(|l| l.starts_with("pass ") && l.contains("\"shadow"))
            .count()
    };
    let mut images = Vec::new();
    let mut counts = Vec::new();
    for masked in [false, true] {
        let png = dir.join(format!("p{masked}.png"));
        let env: Vec<(&str, &str)> = if masked {
            vec![("ENGINE_DISABLE_FEATURES", "shaderOutputLayer")]
        } else {
            vec![]
        };
        let out = run(
            env!("CARGO_BIN_EXE_point_shadows"),
            &env,
            &[
                "--headless",
                "--validation",
                "--frames",
                "2",
                "--size",
                "96x64",
                "--plan",
                "--out",
                png.to_str().unwrap(),
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        counts.push(shadow_passes(&String::from_utf8_lossy(&out.stdout)));
        images.push(std::fs::read(&png).unwrap());
    }
    assert_eq!(
        counts,
        [1, 6],
        "one layered cube pass, or six faces without gl_Layer"
    );
    assert_eq!(images[0], images[1], "the fallback renders the same shadows");
    let out = run(
        env!("CARGO_BIN_EXE_cube_reflection"),
        &[("ENGINE_DISABLE_FEATURES", "shaderOutputLayer")],
        &[
            "--headless",
            "--validation",
            "--frames",
            "1",
            "--size",
            "64x48",
            "--capture",
            "layered",
            "--plan",
            "--out",
            png.to_str().unwrap(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("capturing in six passes"), "{stderr}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"capture face\""));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--window` without a display fails before any Vulkan work with the exact message that points to
/// `--headless`, and without a display the default is headless.
#[test]
fn window_without_a_display_says_so() {
    let out = Command::new(env!("CARGO_BIN_EXE_forward"))
        .args(["--window", "--frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("run forward");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(
        stderr.trim(),
        format!("forward: error: unsupported: {}", samples::NO_DISPLAY),
        "{stderr}"
    );
    let both = Command::new(env!("CARGO_BIN_EXE_forward"))
        .args(["--window", "--headless"])
        .output()
        .expect("run forward");
    assert_eq!(both.status.code(), Some(64), "--window and --headless conflict");
}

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
    assert_eq!(out.status.code(), Some(64), "usage errors exit 64");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("width and height"), "{err}");
    // The exit-code table: usage errors 64 (unknown flag, out-of-range value, in a sample and
    // in the tool), help 0.
    for (exe, args, code) in [
        (env!("CARGO_BIN_EXE_forward"), vec!["--no-such-flag"], 64),
        (env!("CARGO_BIN_EXE_relief_mapping"), vec!["--steps", "0"], 64),
        (
            env!("CARGO_BIN_EXE_relief_mapping"),
            vec!["--binary-steps", "17"],
            64,
        ),
        (env!("CARGO_BIN_EXE_bake_lightmap"), vec!["--size", "big"], 64),
        (env!("CARGO_BIN_EXE_forward"), vec!["--help"], 0),
    ] {
        let out = Command::new(exe).args(&args).output().expect("run");
        assert_eq!(
            out.status.code(),
            Some(code),
            "{exe} {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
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
    let (w, h, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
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
        let (_, _, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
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
            "--samples",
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
        (vec!["--face-size", "0"], "--face-size"),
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

fn srgb_code(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    let c = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    c * 255.0
}

/// `--float-out` on the lit samples: the linear image of what `--view` shows, agreeing with the
/// PNG (lit: the display transform of the HDR radiance; normal: unit vectors encoded
/// 0.5 + 0.5·n as values; unlit: the base colour, sRGB-encoded as a colour).
#[test]
fn float_out_is_the_linear_image_of_the_view() {
    let Some(ctx) = context("float_out_is_the_linear_image_of_the_view") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-float-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (exe, view) in [
        (env!("CARGO_BIN_EXE_bump_mapping"), "lit"),
        (env!("CARGO_BIN_EXE_bump_mapping"), "normal"),
        (env!("CARGO_BIN_EXE_specular_maps"), "unlit"),
        (env!("CARGO_BIN_EXE_forward"), "lit"),
    ] {
        let (png, npy) = (dir.join("f.png"), dir.join("f.npy"));
        let out = run_sample(
            exe,
            &[
                "--validation",
                "--size",
                "96x64",
                "--frames",
                "1",
                "--view",
                view,
                "--out",
                png.to_str().unwrap(),
                "--float-out",
                npy.to_str().unwrap(),
            ],
        );
        assert!(
            out.status.success(),
            "{exe} {view}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (w, h, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
        assert_eq!((w, h), (96, 64));
        let img = image::open(&png).unwrap().to_rgba8();
        let mut worst = 0.0f32;
        let mut unit = 0usize;
        for (i, p) in img.pixels().enumerate() {
            let f = &px[i * 4..i * 4 + 3];
            assert!(f.iter().all(|v| v.is_finite()), "{exe} {view}: NaN");
            let len = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            for c in 0..3 {
                let expect = match view {
                    // The PNG stores 0.5 + 0.5 n as a value (not as a colour).
                    "normal" => (f[c] * 0.5 + 0.5).clamp(0.0, 1.0) * 255.0,
                    // Base colours are colours: sRGB-encoded, as the lit view.
                    "unlit" => srgb_code(f[c]),
                    _ => srgb_code(f[c]),
                };
                worst = worst.max((expect - p[c] as f32).abs());
            }
            unit += usize::from((len - 1.0).abs() < 2e-3);
        }
        eprintln!("{exe} --view {view}: PNG vs float-out within {worst:.2} codes");
        // The same image as OpenEXR: identical floats.
        let exr = dir.join("f.exr");
        let out = run_sample(
            exe,
            &[
                "--size",
                "96x64",
                "--frames",
                "1",
                "--view",
                view,
                "--out",
                png.to_str().unwrap(),
                "--float-out",
                exr.to_str().unwrap(),
            ],
        );
        assert!(
            out.status.success(),
            "{exe} {view} exr: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let e = image::open(&exr).unwrap().to_rgba32f();
        assert_eq!(e.dimensions(), (96, 64));
        let same = e
            .as_raw()
            .iter()
            .zip(&px)
            .all(|(a, b)| a == b || (a.is_nan() && b.is_nan()));
        assert!(same, "{exe} {view}: the EXR differs from the .npy");
        assert!(worst <= 1.0, "{exe} {view}: {worst}");
        if view == "normal" {
            // Geometry covers most of the image; there the vectors are unit length.
            assert!(unit > (w * h / 3) as usize, "{unit} unit normals");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--height-map` (a 16-bit grayscale PNG) with `--bump-scale` on the bump sample's plane:
/// the shaded normals of `--view normal --float-out` are n − S∇h of the file's height field.
#[test]
fn height_map_flag_bumps_the_plane_by_its_gradient() {
    let Some(ctx) = context("height_map_flag_bumps_the_plane_by_its_gradient") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-height-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // h = 0.5 + 0.3 sin(2π·2u): a ridge pattern along u only, 16 bits.
    let n = 256u32;
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(n, n, |x, _| {
        let u = (x as f32 + 0.5) / n as f32;
        image::Luma([((0.5 + 0.3 * (std::f32::consts::TAU * 2.0 * u).sin()) * 65535.0).round() as u16])
    });
    let height = dir.join("ridges.png");
    img.save(&height).unwrap();
    let npy = dir.join("n.npy");
    let scale = 0.1f32;
    let out = run_sample(
        env!("CARGO_BIN_EXE_bump_mapping"),
        &[
            "--validation",
            "--size",
            "160x120",
            "--frames",
            "1",
            "--view",
            "normal",
            "--height-map",
            height.to_str().unwrap(),
            "--bump-scale",
            &scale.to_string(),
            "--out",
            dir.join("n.png").to_str().unwrap(),
            "--float-out",
            npy.to_str().unwrap(),
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (w, h, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
    // The sample's plane: 4 x 4 world units centred at the origin, u along +X; its camera.
    let scene = texmap::scene::procedural::bump_demo(None, scale);
    let (mut sum, mut count, mut tilt) = (0.0f32, 0usize, 0.0f32);
    for y in 0..h {
        for x in 0..w {
            let (o, d) = texmap::reference::camera_ray(&scene.camera, w, h, x, y);
            let p = o + d * (-o.y / d.y);
            let u = (p.x + 2.0) / 4.0;
            if !(0.05..0.95).contains(&u) || !(-1.9..1.9).contains(&p.z) || d.y >= 0.0 {
                continue;
            }
            // The sphere stands on the plane: skip what it covers.
            if (p - glam::Vec3::new(1.2, 0.0, -1.0)).length() < 1.2 {
                continue;
            }
            let dhdx = 0.3 * std::f32::consts::TAU * 2.0 * (std::f32::consts::TAU * 2.0 * u).cos() / 4.0;
            let truth = glam::Vec3::new(-scale * dhdx, 1.0, 0.0).normalize();
            let i = ((y * w + x) * 4) as usize;
            let got = glam::Vec3::new(px[i], px[i + 1], px[i + 2]);
            let err = got.normalize().dot(truth).clamp(-1.0, 1.0).acos().to_degrees();
            sum += err;
            count += 1;
            tilt = tilt.max(truth.dot(glam::Vec3::Y).acos().to_degrees());
        }
    }
    let mean = sum / count as f32;
    eprintln!("--height-map ridges: mean normal error {mean:.3}° over {count} pixels (max tilt {tilt:.1}°)");
    assert!(count > 2000 && tilt > 4.0, "{count} pixels, tilt {tilt}");
    assert!(mean < 0.3, "mean error {mean}°");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `bake_lightmap` writes a PNG16 light map the `light_maps` sample reads back with
/// `--lightmap`: the same image as a start-up bake with the same settings.
#[test]
fn baked_light_map_files_round_trip_through_the_sample() {
    let Some(ctx) = context("baked_light_map_files_round_trip_through_the_sample") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-lightmap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("floor.png");
    let out = Command::new(env!("CARGO_BIN_EXE_bake_lightmap"))
        .args(["--size", "128", "--samples", "4", "--out", map.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (baked, scale) = texmap::bake::read_png16(&map).unwrap();
    assert_eq!((baked.width, baked.height), (128, 128));
    assert!(scale > 0.0);
    let render = |extra: &[&str]| {
        let png = dir.join("lm.png");
        let mut args = vec![
            "--validation",
            "--size",
            "96x64",
            "--frames",
            "1",
            "--out",
            png.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = run_sample(env!("CARGO_BIN_EXE_light_maps"), &args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        image::open(&png).unwrap().to_rgba8()
    };
    let from_file = render(&["--lightmap", map.to_str().unwrap()]);
    let at_start = render(&["--lightmap-size", "128", "--bake-samples", "4"]);
    let (mean, max, _) = compare(&from_file, &at_start);
    eprintln!("light map from file vs start-up bake: mean {mean:.3}, max {max} codes");
    assert!(max <= 1, "mean {mean}, max {max}");
    // A missing file is a clear error naming it.
    let out = run_sample(
        env!("CARGO_BIN_EXE_light_maps"),
        &[
            "--size",
            "32x32",
            "--lightmap",
            dir.join("missing.png").to_str().unwrap(),
        ],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.png"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The parallax contract as written: a plane from a glTF file, `--height-map` (16-bit PNG) with
/// `--height-scale`, `--parallax relief --steps 32 --binary-steps 8 --view uv --float-out`,
/// judged against the exact height-field intersection in texels; `--parallax none` fails it.
#[test]
fn parallax_uv_view_of_a_height_mapped_plane_matches_the_exact_intersection() {
    let Some(ctx) = context("parallax_uv_view_of_a_height_mapped_plane_matches_the_exact_intersection")
    else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-parallax-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The scene: the tests' plane at 60°, exported without textures (geometry, tangents, camera).
    let field = texmap::scene::procedural::relief_test_height(256);
    let scene = texmap::scene::procedural::parallax_plane(field.clone(), 0.05, Default::default(), 60.0);
    let gltf = dir.join("plane.gltf");
    texmap::scene::export::write_gltf(&scene, &gltf).unwrap();
    let png = dir.join("height.png");
    let wide = field.rgba16.clone().unwrap();
    let gray: Vec<u16> = wide.chunks_exact(4).map(|p| p[0]).collect();
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(256, 256, gray)
        .unwrap()
        .save(&png)
        .unwrap();
    let (w, h) = (160u32, 120u32);
    let run = |mode: &str| {
        let npy = dir.join(format!("{mode}.npy"));
        let out = run_sample(
            env!("CARGO_BIN_EXE_parallax_mapping"),
            &[
                "--validation",
                "--size",
                &format!("{w}x{h}"),
                "--frames",
                "1",
                "--scene",
                gltf.to_str().unwrap(),
                "--height-map",
                png.to_str().unwrap(),
                "--height-scale",
                "0.05",
                "--parallax",
                mode,
                "--steps",
                "32",
                "--binary-steps",
                "8",
                "--view",
                "uv",
                "--out",
                dir.join(format!("{mode}.png")).to_str().unwrap(),
                "--float-out",
                npy.to_str().unwrap(),
            ],
        );
        assert!(
            out.status.success(),
            "{mode}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (fw, fh, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
        assert_eq!((fw, fh), (w, h));
        px
    };
    // The truth on the same file with the same map, as the sample loads them.
    let mut loaded = texmap::scene::gltf::load(&gltf, Default::default()).unwrap();
    let mut args = samples::SurfaceArgs::for_height_map(&png, 0.05);
    args.parallax = Some(texmap::scene::ParallaxMode::Relief);
    args.apply(&mut loaded).unwrap();
    let bvh = texmap::reference::Bvh::new(&loaded);
    let truth = texmap::reference::parallax::height_field_uv(&loaded, &bvh, 0, w, h, true).unwrap();
    let errors = |px: &[f32]| {
        let mut e: Vec<f32> = px
            .chunks_exact(4)
            .zip(&truth)
            .filter_map(|(p, t)| match (p[2] > 0.5, t) {
                (true, Some(t)) => Some((glam::Vec2::new(p[0], p[1]) - *t).length() * 256.0),
                _ => None,
            })
            .collect();
        e.sort_by(f32::total_cmp);
        (e.len(), e[e.len() * 95 / 100])
    };
    let (n, relief) = errors(&run("relief"));
    let (_, none) = errors(&run("none"));
    eprintln!("--view uv from the CLI: relief 32+8 p95 {relief:.3} texels over {n} pixels; none {none:.2}");
    assert!(n > 3000);
    assert!(relief <= 0.25, "relief p95 {relief}");
    assert!(none > 2.0, "none passes: {none}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A height map applied to a mesh imported without tangents (no TANGENT, no normal map) gives it
/// MikkTSpace tangents, so parallax shifts along the mesh's own u, not the default +X.
#[test]
fn height_maps_give_tangent_less_meshes_their_frame() {
    let dir = std::env::temp_dir().join(format!("texmap-tangentless-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("h.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(4, 4, image::Luma([30000]))
        .save(&png)
        .unwrap();
    // A plane whose u runs along +Z (UVs rotated), tangents reset to the default.
    let mut scene = texmap::scene::procedural::parallax_plane(
        texmap::scene::ImageData::rgba8("x", 1, 1, vec![255; 4]),
        0.05,
        Default::default(),
        45.0,
    );
    scene.materials[0].height_texture = None;
    for v in &mut scene.meshes[0].vertices {
        v.uv0 = [v.uv0[1], 1.0 - v.uv0[0]];
        v.tangent = texmap::scene::Vertex::default().tangent;
    }
    samples::SurfaceArgs::for_height_map(&png, 0.05)
        .apply(&mut scene)
        .unwrap();
    for v in &scene.meshes[0].vertices {
        let t = glam::Vec3::from_slice(&v.tangent[..3]);
        assert!(
            t.dot(glam::Vec3::Z) > 0.999,
            "tangent {t} should follow u along +Z"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// An equirectangular Radiance `.hdr` file of `width` x `width / 2` pixels from `f(u, v)`.
fn write_hdr(path: &Path, width: u32, f: impl Fn(f32, f32) -> [f32; 3]) {
    let height = width / 2;
    let pixels: Vec<image::Rgb<f32>> = (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| {
            image::Rgb(f(
                (x as f32 + 0.5) / width as f32,
                (y as f32 + 0.5) / height as f32,
            ))
        })
        .collect();
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    image::codecs::hdr::HdrEncoder::new(file)
        .encode(&pixels, width as usize, height as usize)
        .unwrap();
}

/// `gltf_viewer --scene m.gltf --env e.hdr --float-out f.npy` is the model lit by that
/// environment alone, radiance at exposure 1: a rough metal sphere with F0 = 1 in a uniform
/// environment of radiance 0.5 × `--env-intensity 2` (a white furnace read from a file) is 1
/// everywhere, and the background is the environment (1); with the single-scattering BRDF the
/// sphere loses energy, so the same pixels are darker.
#[test]
fn gltf_viewer_lit_by_an_hdr_file_alone() {
    let Some(ctx) = context("gltf_viewer_lit_by_an_hdr_file_alone") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-ibl-hdr-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hdr = dir.join("white.hdr");
    write_hdr(&hdr, 64, |_, _| [0.5, 0.5, 0.5]);
    let mut b = texmap::scene::procedural::SceneBuilder::new();
    b.camera(texmap::scene::Camera {
        eye: glam::Vec3::new(0.0, 0.0, 3.0),
        target: glam::Vec3::ZERO,
        up: glam::Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 10.0,
    });
    let m = b.material(texmap::scene::Material {
        name: "rough metal".into(),
        base_color: glam::Vec4::ONE,
        metallic: 1.0,
        roughness: 1.0,
        ..Default::default()
    });
    let s = b.mesh(texmap::scene::procedural::uv_sphere(1.0, 64, 32));
    b.object("sphere", s, m, glam::Mat4::IDENTITY);
    let gltf = dir.join("sphere.gltf");
    texmap::scene::export::write_gltf(&b.build(), &gltf).unwrap();
    let mut means = Vec::new();
    for compensation in ["on", "off"] {
        let npy = dir.join(format!("f-{compensation}.npy"));
        let out = run_sample(
            env!("CARGO_BIN_EXE_gltf_viewer"),
            &[
                "--headless",
                "--validation",
                "--size",
                "48x48",
                "--frames",
                "2",
                "--scene",
                gltf.to_str().unwrap(),
                "--env",
                hdr.to_str().unwrap(),
                "--env-intensity",
                "2",
                "--energy-compensation",
                compensation,
                "--out",
                dir.join("f.png").to_str().unwrap(),
                "--float-out",
                npy.to_str().unwrap(),
            ],
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        let (w, h, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
        assert_eq!((w, h), (48, 48));
        let w = w as usize;
        // The centre pixel is the sphere, the corner the background.
        let at = |x: usize, y: usize| &px[(y * w + x) * 4..(y * w + x) * 4 + 3];
        for c in at(0, 0) {
            assert!((c - 1.0).abs() < 0.01, "background {:?}", at(0, 0));
        }
        let sphere: Vec<f32> = (16..32)
            .flat_map(|y| (16..32).map(move |x| (x, y)))
            .map(|(x, y)| at(x, y)[0])
            .collect();
        let mean = sphere.iter().sum::<f32>() / sphere.len() as f32;
        if compensation == "on" {
            for v in &sphere {
                assert!((v - 1.0).abs() <= 0.02, "compensated furnace pixel {v}");
            }
        }
        means.push(mean);
    }
    assert!(
        means[1] < means[0] - 0.2,
        "single scattering loses energy: {means:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--env probe`: the sample's room captured by an environment probe lights the grid, clean
/// under validation, with no warning; box projection (`--lookup box`) changes the metals'
/// reflections and nothing else of the command line, and `--env probe:x,y,z` moves the probe.
#[test]
fn image_based_lighting_from_an_environment_probe() {
    let Some(ctx) = context("image_based_lighting_from_an_environment_probe") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-ibl-probe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut images = Vec::new();
    for (k, extra) in [
        vec!["--env", "probe"],
        vec!["--env", "probe", "--lookup", "box"],
        vec!["--env", "probe:0,1,2"],
    ]
    .into_iter()
    .enumerate()
    {
        let npy = dir.join(format!("p{k}.npy"));
        let mut args = vec!["--headless", "--validation", "--size", "64x48", "--frames", "2"];
        args.extend(extra.iter());
        let npy_arg = npy.to_str().unwrap().to_string();
        let png = dir.join("p.png").to_str().unwrap().to_string();
        args.extend(["--out", png.as_str(), "--float-out", npy_arg.as_str()]);
        let out = run_sample(env!("CARGO_BIN_EXE_image_based_lighting"), &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{extra:?}: {stderr}");
        assert!(!stderr.contains("warning"), "{extra:?}: {stderr}");
        let (_, _, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
        assert!(px.iter().all(|v| v.is_finite()), "{extra:?}: a NaN or infinity");
        images.push(px);
    }
    let differ = |a: &[f32], b: &[f32]| a.iter().zip(b).filter(|(x, y)| (*x - *y).abs() > 1e-3).count();
    assert!(
        differ(&images[0], &images[1]) > 20,
        "box projection changed nothing"
    );
    assert!(
        differ(&images[0], &images[2]) > 20,
        "moving the probe changed nothing"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad image-based-lighting arguments are clear errors, never panics.
#[test]
fn image_based_lighting_rejects_bad_arguments() {
    let dir = std::env::temp_dir().join(format!("texmap-ibl-args-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let square = dir.join("square.hdr");
    let pixels = vec![image::Rgb([1.0f32, 1.0, 1.0]); 64];
    image::codecs::hdr::HdrEncoder::new(std::fs::File::create(&square).unwrap())
        .encode(&pixels, 8, 8)
        .unwrap();
    let sq = square.to_str().unwrap().to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--env", "probe:1,2"], "probe:x,y,z"),
        (vec!["--env", "probe:1,nan,2"], "probe:x,y,z"),
        (vec!["--env", sq.as_str()], "twice as wide"),
        (vec!["--env", "no-such-file.hdr"], "cannot read image"),
        (
            vec!["--ibl", "off", "--view", "ibl-specular"],
            "turn image-based lighting on",
        ),
        (vec!["--ibl-size", "100"], "power of two"),
        (vec!["--ibl-samples", "0"], "--ibl-samples"),
        (vec!["--env-intensity=-1"], "--env-intensity"),
    ];
    for (args, needle) in cases {
        let mut a = vec!["--headless", "--size", "16x16", "--frames", "1"];
        a.extend(args.iter());
        let out = run_sample(env!("CARGO_BIN_EXE_image_based_lighting"), &a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A Khronos sample model under `../shared/assets/gltf/` (`rel`), for a test that also needs a
/// device: `None`, with the reason printed, where either is absent.
fn shared_model(test: &str, rel: &str) -> Option<PathBuf> {
    drop(context(test)?);
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/assets/gltf")
        .join(rel);
    if !file.exists() {
        eprintln!("skipped: {} is absent", file.display());
        return None;
    }
    Some(file)
}

/// `--time`: a headless run without `--frames` shows the scene at that time (its warm-up frames
/// included); with `--frames N` frame k shows time + k x dt. On the Khronos InterpolationTest
/// model (skipped where `../shared/assets` is absent).
#[test]
fn gltf_viewer_time_is_the_written_frames_time() {
    let Some(file) = shared_model(
        "gltf_viewer_time_is_the_written_frames_time",
        "InterpolationTest/glTF/InterpolationTest.gltf",
    ) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("texmap-time-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let render = |k: usize, extra: &[&str]| {
        let npy = dir.join(format!("t{k}.npy"));
        let mut args = vec![
            "--headless",
            "--validation",
            "--size",
            "64x36",
            "--scene",
            file.to_str().unwrap(),
            "--view",
            "unlit",
        ];
        args.extend(extra);
        let npy_arg = npy.to_str().unwrap().to_string();
        let png = dir.join("t.png").to_str().unwrap().to_string();
        args.extend(["--out", png.as_str(), "--float-out", npy_arg.as_str()]);
        let out = run_sample(env!("CARGO_BIN_EXE_gltf_viewer"), &args);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        texmap::effects::renderer::read_npy(&npy).unwrap().2
    };
    let diff = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    let held = render(0, &["--time", "0.6"]);
    let first = render(1, &["--time", "0.6", "--frames", "1"]);
    let advanced = render(2, &["--time", "0.2", "--frames", "3", "--dt", "0.2"]);
    let rest = render(3, &["--time", "0"]);
    assert_eq!(
        diff(&held, &first),
        0.0,
        "the held time differs from the first frame's"
    );
    assert!(diff(&held, &advanced) < 1e-3, "0.2 + 2 x 0.2 is not 0.6");
    assert!(
        diff(&held, &rest) > 0.1,
        "nothing moved between t = 0 and t = 0.6"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Cascaded shadows on the command line: one layered pass for the four cascades, or four passes
/// where the device cannot pick a layer in the vertex stage, rendering the same image under
/// validation; bad cascade arguments are refused with a message naming them.
#[test]
fn cascaded_shadows_fall_back_to_a_pass_per_cascade_and_refuse_bad_arguments() {
    let Some(ctx) = context("cascaded_shadows_cli") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-cascades-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = env!("CARGO_BIN_EXE_cascaded_shadows");
    let run = |env: &[(&str, &str)], args: &[&str]| {
        let mut c = Command::new(exe);
        c.args(args).env("ENGINE_PIPELINE_CACHE_DIR", "");
        for (k, v) in env {
            c.env(k, v);
        }
        c.output().expect("run")
    };
    let mut images = Vec::new();
    let mut passes = Vec::new();
    for masked in [false, true] {
        let png = dir.join(format!("c{masked}.png"));
        let env: Vec<(&str, &str)> = if masked {
            vec![("ENGINE_DISABLE_FEATURES", "shaderOutputLayer")]
        } else {
            vec![]
        };
        let out = run(
            &env,
            &[
                "--headless",
                "--validation",
                "--size",
                "160x90",
                "--shadow-size",
                "256",
                "--plan",
                "--out",
                png.to_str().unwrap(),
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        // The first frame's plan (a later one is printed when it differs).
        let plan = stdout.split("\nplan:").next().unwrap_or_default();
        passes.push(
            plan.lines()
                .filter(|l| l.starts_with("pass ") && l.contains("\"shadow 0 cascade"))
                .count(),
        );
        images.push(std::fs::read(&png).unwrap());
    }
    assert_eq!(
        passes,
        [1, 4],
        "one layered pass, or one pass per cascade without gl_Layer"
    );
    assert_eq!(images[0], images[1], "the fallback renders the same shadows");
    for (args, needle) in [
        (vec!["--cascades", "9"], "--cascades"),
        (vec!["--cascade-split", "manual:5,2"], "increasing"),
        (vec!["--cascade-split", "practical:1.5"], "[0, 1]"),
        (vec!["--cascade-split", "manual:5,20"], "manual cascade splits"),
        (vec!["--shadow-distance", "0"], "positive"),
    ] {
        let png = dir.join("bad.png");
        let mut a = vec!["--headless", "--size", "32x32", "--out", png.to_str().unwrap()];
        a.extend(&args);
        let out = run(&[], &a);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(needle), "{args:?}: `{stderr}` lacks `{needle}`");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--msaa` on the command line: the float output of a multisampled unlit frame is each pixel's
/// resolved base colour (the covered fraction of white triangles on black, near the exact
/// coverage), a sample count the device lacks is refused naming the counts it has, and
/// per-sample shading without samples is refused.
#[test]
fn msaa_float_output_is_the_resolved_image_and_bad_counts_are_refused() {
    let Some(ctx) = context("msaa_cli") else {
        return;
    };
    let counts = ctx.info().msaa_sample_counts();
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-msaa-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = texmap::scene::procedural::edge_field(4, 3);
    let gltf = dir.join("edges.gltf");
    texmap::scene::export::write_gltf(&scene, &gltf).unwrap();
    let exact = texmap::reference::coverage::coverage(&scene, (128, 128));
    let exe = env!("CARGO_BIN_EXE_forward");
    let mut errors = Vec::new();
    for n in [1, 4].into_iter().filter(|n| counts.contains(n)) {
        let (png, npy) = (dir.join(format!("e{n}.png")), dir.join(format!("e{n}.npy")));
        let msaa = n.to_string();
        let out = run_sample(
            exe,
            &[
                "--headless",
                "--validation",
                "--scene",
                gltf.to_str().unwrap(),
                "--size",
                "128x128",
                "--frames",
                "1",
                "--msaa",
                &msaa,
                "--view",
                "unlit",
                "--float-out",
                npy.to_str().unwrap(),
                "--out",
                png.to_str().unwrap(),
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let (w, h, px) = texmap::effects::renderer::read_npy(&npy).unwrap();
        assert_eq!((w, h), (128, 128));
        let edge: Vec<(f32, f32)> = exact
            .iter()
            .zip(px.chunks_exact(4))
            .filter(|(c, _)| **c > 1e-3 && **c < 1.0 - 1e-3)
            .map(|(c, p)| (*c, p[0]))
            .collect();
        let e = edge.iter().map(|(c, v)| (c - v).abs()).sum::<f32>() / edge.len() as f32;
        // Resolved values are multiples of 1/n.
        assert!(
            px.chunks_exact(4)
                .all(|p| ((p[0] * n as f32) - (p[0] * n as f32).round()).abs() < 1e-2),
            "{n}x: a value that is not k/{n}"
        );
        errors.push((n, e));
    }
    assert!(errors.windows(2).all(|w| w[1].1 < 0.5 * w[0].1), "{errors:?}");
    // Every kind of lit frame at 4x under validation: a post effect's hook (the vignette reads
    // the resolved image), the sky behind image-based lighting, mirrors, blended and
    // alpha-tested cards, accumulated sub-frames, and depth-fitted cascades (the depth resolved
    // for the reduction).
    if counts.contains(&4) {
        let png = dir.join("kinds.png");
        for (exe, extra) in [
            (
                env!("CARGO_BIN_EXE_forward"),
                vec!["--vignette", "0.5", "--resolve", "tonemapped"],
            ),
            (
                env!("CARGO_BIN_EXE_image_based_lighting"),
                vec!["--ibl-size", "32"],
            ),
            (env!("CARGO_BIN_EXE_cube_reflection"), vec!["--face-size", "32"]),
            (env!("CARGO_BIN_EXE_opacity_maps"), vec![]),
            (env!("CARGO_BIN_EXE_accumulation_aa"), vec!["--samples", "2"]),
            (
                env!("CARGO_BIN_EXE_cascaded_shadows"),
                vec!["--cascade-fit", "sdsm", "--shadow-size", "256"],
            ),
        ] {
            let mut a = vec![
                "--headless",
                "--validation",
                "--msaa",
                "4",
                "--size",
                "64x36",
                "--frames",
                "2",
                "--out",
                png.to_str().unwrap(),
            ];
            a.extend(extra);
            let out = run_sample(exe, &a);
            assert!(
                out.status.success(),
                "{exe} {a:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
    let png = dir.join("bad.png");
    let unsupported = [2u32, 8, 16].into_iter().find(|n| !counts.contains(n));
    let mut cases: Vec<(Vec<String>, String)> = vec![
        (
            vec!["--msaa".into(), "3".into()],
            "expected a sample count".into(),
        ),
        (
            vec!["--sample-shading".into()],
            "--sample-shading shades every sample".into(),
        ),
    ];
    if let Some(n) = unsupported {
        cases.push((
            vec!["--msaa".into(), n.to_string()],
            format!(
                "supports {}",
                counts.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
            ),
        ));
    }
    for (args, needle) in cases {
        let mut a = vec!["--headless", "--size", "32x32", "--out", png.to_str().unwrap()];
        a.extend(args.iter().map(String::as_str));
        let out = run_sample(exe, &a);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(&needle), "{args:?}: `{stderr}` lacks `{needle}`");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--materials` lists each material with the features it is drawn with and the extensions the
/// engine ignores: an exported scene with an unlit and an IOR material, and (when the shared
/// assets are there) ClearCoatTest, whose coated materials are drawn with the clear coat.
#[test]
fn materials_lists_features_and_ignored_extensions() {
    let Some(ctx) = context("materials_cli") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-materials-{}", std::process::id()));
    let mut b = texmap::scene::procedural::SceneBuilder::new();
    let ball = b.mesh(texmap::scene::procedural::uv_sphere(0.5, 16, 8));
    let unlit = b.material(texmap::scene::Material {
        name: "flat".into(),
        unlit: true,
        ..Default::default()
    });
    let water = b.material(texmap::scene::Material {
        name: "water".into(),
        ior: 1.33,
        ..Default::default()
    });
    b.object("a", ball, unlit, glam::Mat4::IDENTITY);
    b.object("b", ball, water, glam::Mat4::from_translation(glam::Vec3::X));
    let gltf = dir.join("materials.gltf");
    texmap::scene::export::write_gltf(&b.build(), &gltf).unwrap();
    let png = dir.join("m.png");
    let exe = env!("CARGO_BIN_EXE_gltf_viewer");
    let list = |scene: &Path| {
        let out = run_sample(
            exe,
            &[
                "--headless",
                "--materials",
                "--scene",
                scene.to_str().unwrap(),
                "--size",
                "32x18",
                "--frames",
                "1",
                "--out",
                png.to_str().unwrap(),
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let text = list(&gltf);
    assert!(
        text.contains("\"flat\": Opaque, features [unlit], ior 1.5"),
        "{text}"
    );
    assert!(
        text.contains("\"water\": Opaque, features [], ior 1.33"),
        "{text}"
    );
    if let Some(d) = common::asset_dir("ClearCoatTest") {
        let text = list(&d.join("glTF/ClearCoatTest.gltf"));
        assert!(
            text.contains("\"Simple_Coated\": Opaque, features [clearcoat]")
                && !text.contains("ignored: KHR_materials_clearcoat"),
            "{text}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `many_objects`: the level renders under validation, and its image is the same with culling
/// and instancing off as with them on (the default); `--objects` is checked.
#[test]
fn many_objects_renders_the_same_with_culling_and_instancing_off() {
    let Some(ctx) = context("many_objects_cli") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-many-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = env!("CARGO_BIN_EXE_many_objects");
    let mut images = Vec::new();
    for extra in [&[][..], &["--culling", "off", "--instancing", "off"][..]] {
        let png = dir.join(format!("many{}.png", images.len()));
        let mut args = vec![
            "--validation",
            "--size",
            "160x90",
            "--objects",
            "600",
            "--frames",
            "3",
        ];
        args.extend(["--out", png.to_str().unwrap()]);
        args.extend(extra);
        let out = run_sample(exe, &args);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        images.push(image::open(&png).unwrap().to_rgba8().into_raw());
    }
    let differ = images[0].iter().zip(&images[1]).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} bytes differ with culling and instancing off");
    // Not an empty frame: the props stand out from the ground and the sky.
    let colours: std::collections::HashSet<&[u8]> = images[0].chunks(4).collect();
    assert!(colours.len() > 200, "{} colours", colours.len());
    let out = run_sample(
        exe,
        &["--objects", "0", "--out", dir.join("x.png").to_str().unwrap()],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--objects"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `dynamic_scene`: edits under validation with two frames in flight. A run whose edits have
/// added and then removed the sphere and the light ends on the same image, to the byte, as a
/// run without edits; a run that ends while they are in the scene differs (the control).
#[test]
fn dynamic_scene_after_add_then_remove_equals_the_unedited_scene() {
    let Some(ctx) = context("dynamic_scene_cli") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-dynamic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = env!("CARGO_BIN_EXE_dynamic_scene");
    let mut images = Vec::new();
    // Edits at frames 4 (added) and 8 (removed); the run of 10 ends after the removal, the run
    // of 7 while the sphere is in.
    for (frames, every) in [("10", "0"), ("10", "4"), ("7", "4")] {
        let png = dir.join(format!("dynamic{}.png", images.len()));
        let out = run_sample(
            exe,
            &[
                "--headless",
                "--validation",
                "--size",
                "160x90",
                "--frames-in-flight",
                "2",
                "--frames",
                frames,
                "--edit-every",
                every,
                "--out",
                png.to_str().unwrap(),
            ],
        );
        assert!(
            out.status.success(),
            "--frames {frames} --edit-every {every}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        images.push(image::open(&png).unwrap().to_rgba8().into_raw());
    }
    let differ = |a: &[u8], b: &[u8]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    assert_eq!(
        differ(&images[0], &images[1]),
        0,
        "the image after adding and removing differs from the unedited one"
    );
    assert!(
        differ(&images[0], &images[2]) > 100,
        "the sphere and its light do not show while they are in the scene"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `dynamic_scene --stream`: each add loads the `--scene` file again on a background thread and
/// places the copy once loaded; with `--upload-budget 1` its textures arrive one per frame. The
/// run shows the placement and the spread uploads, and after the removal its image equals, to the
/// byte, the unedited run's. On the Khronos NormalTangentTest model (skipped where
/// `../shared/assets` is absent).
#[test]
fn dynamic_scene_streams_a_model_in_and_out() {
    let Some(file) = shared_model(
        "dynamic_scene_streams_a_model_in_and_out",
        "NormalTangentTest/glTF-Binary/NormalTangentTest.glb",
    ) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("texmap-stream-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = env!("CARGO_BIN_EXE_dynamic_scene");
    let run = |frames: u32, every: u32, name: &str| {
        let png = dir.join(name);
        let (frames, every) = (frames.to_string(), every.to_string());
        let out = run_sample(
            exe,
            &[
                "--headless",
                "--validation",
                "--size",
                "160x90",
                "--scene",
                file.to_str().unwrap(),
                "--stream",
                "--upload-budget",
                "1",
                "--timings",
                "--frames",
                &frames,
                "--edit-every",
                &every,
                "--out",
                png.to_str().unwrap(),
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        (
            String::from_utf8_lossy(&out.stdout).into_owned(),
            image::open(&png).unwrap().to_rgba8().into_raw(),
        )
    };
    // Added at frame N (the load starts), removed at 2N. The load runs on its own thread, so
    // how many frames it takes depends on the machine's load: a run whose copy was placed too
    // late for its uploads to show before the removal is run again with a longer window.
    let mut text = String::new();
    for every in [40, 120, 360] {
        let frames = 2 * every + 4;
        let edited;
        (text, edited) = run(frames, every, "edited.png");
        if !(text.contains("(placed)") && text.contains("(upload)")) {
            eprintln!("placed too late for its uploads to show with --edit-every {every}; again");
            continue;
        }
        assert!(
            text.contains("texture slots pending"),
            "its textures arrived over several frames: {text}"
        );
        let (_, still) = run(frames, 0, "still.png");
        assert!(
            still == edited,
            "after the removal the image equals the unedited run's"
        );
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    panic!("the loaded copy was placed, and its textures arrived over several frames: {text}");
}
