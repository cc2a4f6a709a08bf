//! Helpers shared by the GPU test files: a validated context (or a printed skip) and the check
//! that the validation layer stayed silent.
#![allow(dead_code)]

use texmap::vk::{Context, ContextDesc};

/// A context with validation and synchronization validation, or None (the test is skipped with
/// a printed reason) when no Vulkan device is available, unless `ENGINE_REQUIRE_GPU=1`.
pub fn context(test: &str) -> Option<Context> {
    let desc = ContextDesc {
        app_name: test.to_string(),
        validation: true,
        device: None,
        pipeline_cache_dir: None,
        ..Default::default()
    };
    match Context::new(&desc) {
        Ok(c) => Some(c),
        Err(e) if std::env::var("ENGINE_REQUIRE_GPU").as_deref() != Ok("1") => {
            eprintln!("SKIPPED {test}: no usable Vulkan device with validation ({e}); set ENGINE_REQUIRE_GPU=1 to fail instead");
            None
        }
        Err(e) => panic!("{test}: ENGINE_REQUIRE_GPU=1 but no device: {e}"),
    }
}

/// Waits for the GPU, then fails on any validation error or warning.
pub fn assert_clean(ctx: &Context) {
    ctx.wait_idle().unwrap();
    let m = ctx.messages();
    assert_eq!(
        (m.errors(), m.warnings()),
        (0, 0),
        "validation messages: {:#?}",
        m.texts()
    );
}

/// The folder of the shared glTF test model `name` (`../shared/assets/gltf/NAME`), or None with
/// a printed skip when the shared assets are absent.
pub fn asset_dir(name: &str) -> Option<std::path::PathBuf> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets/gltf")
        .join(name);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "SKIPPED: {} not found (the shared glTF test assets are absent)",
            p.display()
        );
        None
    }
}

/// The width of a visibility profile rising along x (`(x, visibility)` samples in x order) from
/// its 10% to its 90% crossing, divided by 0.8: the full width of a linear ramp (a penumbra).
pub fn ramp_width(prof: &[(f32, f32)]) -> f32 {
    let crossing = |level: f32| -> f32 {
        let w = prof
            .windows(2)
            .find(|w| w[0].1 < level && w[1].1 >= level)
            .expect("no crossing");
        let t = (level - w[0].1) / (w[1].1 - w[0].1);
        w[0].0 + t * (w[1].0 - w[0].0)
    };
    (crossing(0.9) - crossing(0.1)) / 0.8
}
