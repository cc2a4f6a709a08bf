//! GPU skinning against its CPU truth (`reference::skinning`, double precision), on the
//! Khronos skinned models (skipped with a message where `../shared/assets` is absent): at
//! several clip times the GPU-skinned model and the CPU-skinned static model render the same
//! image in the normal view (positions decide which pixels are covered, normals their values),
//! clean under validation; the bounds hold every skinned vertex at every pose.

mod common;

use ash::vk;
use common::{assert_clean, context};
use glam::Vec3;
use texmap::passes::lit::{render_linear, LitOptions};
use texmap::reference::skinning::{baked, skinned_vertices};
use texmap::scene::animation::Playing;
use texmap::view::ViewMode;

#[test]
fn gpu_skinning_matches_the_cpu() {
    let Some(ctx) = context("gpu_skinning_matches_the_cpu") else {
        return;
    };
    let extent = vk::Extent2D {
        width: 96,
        height: 96,
    };
    let options = LitOptions {
        view: ViewMode::Normal,
        ..Default::default()
    };
    let mut models = 0;
    for name in ["RiggedSimple", "CesiumMan", "Fox"] {
        let Some(dir) = common::asset_dir(name) else {
            continue;
        };
        let file = std::fs::read_dir(dir.join("glTF"))
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .find(|p| p.extension().is_some_and(|e| e == "gltf"))
            .unwrap();
        let scene = texmap::scene::gltf::load(&file, Default::default()).unwrap();
        assert!(!scene.animations.skinned.is_empty(), "{name}: no skinned mesh");
        let duration = scene.animations.clips[0].duration();
        models += 1;
        for k in 0..4 {
            let mut posed = scene.clone();
            let t = duration * k as f32 / 4.0 + 0.1;
            posed.animate(&[Playing {
                clip: 0,
                time: t,
                weight: 1.0,
                looping: true,
            }]);
            // The bounds hold every CPU-skinned vertex.
            let (lo, hi) = posed.bounds();
            let size = (hi - lo).length();
            for s in &posed.animations.skinned {
                for v in skinned_vertices(&posed, s) {
                    let p = Vec3::from(v.position);
                    assert!(
                        p.cmpge(lo - 1e-4 * size).all() && p.cmple(hi + 1e-4 * size).all(),
                        "{name} at {t}: vertex {p} outside the bounds {lo}..{hi}"
                    );
                }
            }
            let gpu = render_linear(&ctx, posed.clone(), extent, 2, options).unwrap();
            let cpu = render_linear(&ctx, baked(&posed), extent, 2, options).unwrap();
            assert!(
                gpu.iter().all(|v| v.is_finite()),
                "{name}: a NaN in the skinned image"
            );
            let px = (extent.width * extent.height) as usize;
            let mut differ = 0;
            let mut worst = 0.0f32;
            for i in 0..px {
                let d = (0..3)
                    .map(|c| (gpu[i * 4 + c] - cpu[i * 4 + c]).abs())
                    .fold(0.0, f32::max);
                if d > 1e-3 {
                    differ += 1;
                }
                if d < 0.5 {
                    worst = worst.max(d);
                }
            }
            let covered = (0..px)
                .filter(|&i| cpu[i * 4..i * 4 + 3].iter().any(|&c| c != 0.0))
                .count();
            eprintln!(
                "{name} t = {t:.2}: {differ} of {px} pixels differ by more than 1e-3 (covered {covered}); worst interior difference {worst:.2e}"
            );
            assert!(covered > 50, "{name} at {t}: the model covers {covered} pixels");
            assert!(
                differ * 100 <= covered.max(1),
                "{name} at {t}: {differ} pixels differ (of {covered} covered)"
            );
        }
    }
    if models == 0 {
        eprintln!("skipped: no skinned model found");
    }
    assert_clean(&ctx);
}
