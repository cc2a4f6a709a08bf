//! Plan snapshots: the compiled plan of each sample's first frame (passes, culling, barriers,
//! resources) as text, compared with `tests/golden/plans/<sample>.txt`. The plans depend on the
//! device's optional features (layered or six-pass cubes), so they are compared on lavapipe only
//! and skipped with a message elsewhere. `ENGINE_UPDATE_GOLDEN=1` rewrites them (review the diff).
#![forbid(unsafe_code)]

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;
use std::process::Command;

fn plan_of(exe: &str, args: &[&str]) -> String {
    let out = std::env::temp_dir().join(format!("texmap-plan-{}.png", std::process::id()));
    let o = Command::new(exe)
        .args([
            "--validation",
            "--plan",
            "--size",
            "320x180",
            "--frames",
            "1",
            "--out",
        ])
        .arg(&out)
        .args(args)
        .env("ENGINE_PIPELINE_CACHE_DIR", "")
        .output()
        .expect("run sample");
    let _ = std::fs::remove_file(&out);
    assert!(
        o.status.success(),
        "{exe}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .take_while(|l| !l.contains(": wrote "))
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn sample_plans_match_their_snapshots() {
    let Some(ctx) = common::context("plans") else {
        return;
    };
    if !ctx.info().is_lavapipe() {
        eprintln!(
            "SKIPPED plan snapshots: they are pinned on lavapipe, this is {}",
            ctx.info().name
        );
        return;
    }
    drop(ctx);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/plans");
    let cases: Vec<(&str, &str, Vec<&str>)> = vec![
        ("forward", env!("CARGO_BIN_EXE_forward"), vec![]),
        // Multisampled: the resolve continues the lighting's rendering.
        (
            "forward_msaa4",
            env!("CARGO_BIN_EXE_forward"),
            vec!["--msaa", "4"],
        ),
        (
            "opacity_maps_msaa4",
            env!("CARGO_BIN_EXE_opacity_maps"),
            vec!["--msaa", "4", "--resolve", "tonemapped"],
        ),
        ("shadow_mapping", env!("CARGO_BIN_EXE_shadow_mapping"), vec![]),
        ("point_shadows", env!("CARGO_BIN_EXE_point_shadows"), vec![]),
        (
            "cascaded_shadows",
            env!("CARGO_BIN_EXE_cascaded_shadows"),
            vec!["--shadow-size", "256"],
        ),
        (
            "accumulation_aa",
            env!("CARGO_BIN_EXE_accumulation_aa"),
            vec!["--samples", "1"],
        ),
        (
            "soft_shadows",
            env!("CARGO_BIN_EXE_soft_shadows"),
            vec!["--samples", "2"],
        ),
        (
            "cube_reflection",
            env!("CARGO_BIN_EXE_cube_reflection"),
            vec!["--face-size", "64"],
        ),
        (
            "sphere_mapping",
            env!("CARGO_BIN_EXE_sphere_mapping"),
            vec!["--face-size", "64"],
        ),
        (
            "image_based_lighting",
            env!("CARGO_BIN_EXE_image_based_lighting"),
            vec!["--ibl-size", "32"],
        ),
        (
            "skinned_animation",
            env!("CARGO_BIN_EXE_skinned_animation"),
            vec!["--shadow-size", "256"],
        ),
    ];
    let update = std::env::var("ENGINE_UPDATE_GOLDEN").as_deref() == Ok("1");
    let mut failures = Vec::new();
    for (name, exe, args) in cases {
        let got = plan_of(exe, &args);
        let path = dir.join(format!("{name}.txt"));
        if update {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &got).unwrap();
            eprintln!("wrote {}", path.display());
            continue;
        }
        let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if got != want {
            failures.push(format!("{name}: plan differs from {}:\n{got}", path.display()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
