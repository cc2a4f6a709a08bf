//! `--quality`: the calibrated choice, its front, its cache, the presets and the run-time budget,
//! run as the samples' binaries with validation on.
#![forbid(unsafe_code)]

#[path = "../../tests/common/mod.rs"]
mod common;
use common::context;

use std::path::Path;
use std::process::{Command, Output};

fn run(exe: &str, args: &[&str]) -> Output {
    Command::new(exe)
        .args(args)
        .env("ENGINE_PIPELINE_CACHE_DIR", "")
        .output()
        .expect("run sample")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `ms,error,flags` rows of a front file.
fn read_points(path: &Path) -> Vec<(f64, f64, String)> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .skip(1)
        .map(|l| {
            let mut f = l.splitn(3, ',');
            let ms = f.next().unwrap().parse().unwrap();
            let err = f.next().unwrap().parse().unwrap();
            (ms, err, f.next().unwrap().to_string())
        })
        .collect()
}

/// The settings of the `quality: --flag value ...  (T ms, error E)` line.
fn chosen(out: &str) -> (String, f64) {
    let line = out
        .lines()
        .find(|l| l.starts_with("quality: --"))
        .unwrap_or_else(|| panic!("no choice printed:\n{out}"));
    let (flags, rest) = line["quality: ".len()..].split_once("  (").unwrap();
    let err = rest
        .split("error ")
        .nth(1)
        .unwrap()
        .trim_end_matches(')')
        .parse()
        .unwrap();
    (flags.to_string(), err)
}

#[test]
fn the_choice_meets_the_error_comes_from_a_non_dominated_front_and_is_cached() {
    let Some(ctx) = context("quality_auto") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-quality-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (cache, front) = (dir.join("cache"), dir.join("front"));
    let png = dir.join("out.png");
    let args = [
        "--validation",
        "--size",
        "160x90",
        "--quality",
        "auto",
        "--max-error",
        "0.005",
        "--quality-views",
        "1",
        "--quality-cache",
        cache.to_str().unwrap(),
        "--quality-out",
        front.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ];
    let exe = env!("CARGO_BIN_EXE_shadow_mapping");
    let first = run(exe, &args);
    let out = stdout(&first);
    assert!(
        first.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&first.stderr)
    );
    // A scene without height maps or probes leaves their knobs as given.
    assert!(
        out.contains("left as given: --steps (the image does not change)"),
        "{out}"
    );
    assert!(
        out.contains("left as given: --face-size (no probe pass runs)"),
        "{out}"
    );
    let (flags, err) = chosen(&out);
    assert!(
        flags.contains("--shadow-size") && !flags.contains("--steps"),
        "{flags}"
    );
    // The margin: E × 0.9 on the calibration views.
    assert!(err <= 0.005 * 0.9 + 1e-9, "{err}");
    assert!(png.exists());
    // The front: only non-dominated points, every non-dominated measured point on it.
    let measured = read_points(&front.join("measured.csv"));
    let on_front = read_points(&front.join("front.csv"));
    assert!(measured.len() > 10 && !on_front.is_empty());
    let dominates =
        |a: &(f64, f64, String), b: &(f64, f64, String)| a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1);
    for f in &on_front {
        assert!(!measured.iter().any(|m| dominates(m, f)), "{f:?} is dominated");
    }
    for m in &measured {
        let dominated = measured.iter().any(|q| dominates(q, m));
        let listed = on_front.iter().any(|f| f.0 == m.0 && f.1 == m.1);
        assert!(dominated || listed, "{m:?} is missing from the front");
    }
    // The choice was measured, and no measured point meets the error faster by more than the
    // noise (0.2).
    let me = measured
        .iter()
        .find(|m| m.2 == flags)
        .expect("the choice was measured");
    assert!(
        !measured.iter().any(|m| m.1 <= 0.005 * 0.9 && m.0 * 1.2 < me.0),
        "{me:?}: a faster point meets the error"
    );
    for name in ["front.json", "front.svg", "front.png"] {
        assert!(front.join(name).exists(), "{name}");
    }
    // The second run reads the cache and chooses the same.
    let second = run(exe, &args);
    let out2 = stdout(&second);
    assert!(second.status.success(), "{out2}");
    assert!(out2.contains("calibration read from"), "{out2}");
    assert_eq!(chosen(&out2).0, flags);
    // The printed flags reproduce the choice.
    let mut again: Vec<&str> = vec![
        "--validation",
        "--size",
        "160x90",
        "--frames",
        "1",
        "--out",
        png.to_str().unwrap(),
    ];
    again.extend(flags.split_whitespace());
    let third = run(exe, &again);
    assert!(
        third.status.success(),
        "{}",
        String::from_utf8_lossy(&third.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_height_mapped_scene_calibrates_its_steps_and_no_shadow_knob() {
    let Some(ctx) = context("quality_parallax") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-quality-pom-{}", std::process::id()));
    let o = run(
        env!("CARGO_BIN_EXE_parallax_mapping"),
        &[
            "--validation",
            "--size",
            "160x90",
            "--quality",
            "report",
            "--quality-views",
            "1",
            "--quality-cache",
            "none",
            "--quality-out",
            dir.to_str().unwrap(),
        ],
    );
    let out = stdout(&o);
    assert!(
        o.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains("left as given: --shadow-size (no shadow pass runs)"),
        "{out}"
    );
    assert!(!out.contains("left as given: --steps"), "{out}");
    let front = read_points(&dir.join("front.csv"));
    assert!(front.iter().all(|f| f.2.contains("--steps")), "{front:?}");
    // More layers cost more and err less: the front's cheapest point has the fewest.
    let steps = |f: &str| -> u32 {
        let w: Vec<&str> = f.split_whitespace().collect();
        w[w.iter().position(|x| *x == "--steps").unwrap() + 1]
            .parse()
            .unwrap()
    };
    assert!(steps(&front[0].2) < steps(&front[front.len() - 1].2), "{front:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn presets_print_their_flags_and_a_budget_steps_down_and_stays() {
    let Some(ctx) = context("quality_presets") else {
        return;
    };
    drop(ctx);
    let dir = std::env::temp_dir().join(format!("texmap-quality-budget-{}", std::process::id()));
    let png = dir.join("out.png");
    let exe = env!("CARGO_BIN_EXE_shadow_mapping");
    let o = run(
        exe,
        &[
            "--validation",
            "--size",
            "64x36",
            "--quality",
            "low",
            "--frames",
            "1",
            "--out",
            png.to_str().unwrap(),
        ],
    );
    let out = stdout(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("quality: --shadow-size 256 --filter nearest --cascades 0"),
        "{out}"
    );
    // An impossible budget: the run steps toward the cheapest point, never back up.
    let o = run(
        exe,
        &[
            "--validation",
            "--size",
            "160x90",
            "--budget-ms",
            "0.001",
            "--quality-views",
            "1",
            "--quality-cache",
            "none",
            "--quality-out",
            dir.to_str().unwrap(),
            "--frames",
            "400",
            "--out",
            png.to_str().unwrap(),
        ],
    );
    let out = stdout(&o);
    assert!(
        o.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let front = read_points(&dir.join("front.csv"));
    let index = |flags: &str| front.iter().position(|f| f.2 == flags).unwrap();
    let (start, _) = chosen(&out);
    assert_eq!(
        index(&start),
        0,
        "the cheapest point is the best within an impossible budget"
    );
    let switches: Vec<&str> = out.lines().filter(|l| l.starts_with("quality: frame ")).collect();
    assert!(
        switches.is_empty(),
        "a switch away from the cheapest point: {switches:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quality_flags_are_checked_before_anything_runs() {
    let exe = env!("CARGO_BIN_EXE_shadow_mapping");
    for (args, needle) in [
        (vec!["--quality", "auto"], "give --max-error"),
        (vec!["--max-error", "0.1"], "applies to --quality auto"),
        (
            vec!["--quality", "auto", "--max-error", "2"],
            "mean FLIP error in [0, 1]",
        ),
        (vec!["--budget-ms", "0"], "positive number of milliseconds"),
        (vec!["--quality", "best"], "possible values"),
    ] {
        let o = run(exe, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(64), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
