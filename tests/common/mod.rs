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

/// A constant `value` RGBA16F image of `extent`, passed through `effect` (a full-screen
/// technique's `add`), read back as RGBA f32 (`read`), or, with `read = false`, the original
/// read back so that nothing reads the effect; returns the pixels and the plan's culled passes.
pub fn constant_through(
    ctx: &Context,
    extent: ash::vk::Extent2D,
    value: f32,
    read: bool,
    effect: impl for<'a> Fn(
        &mut texmap::graph::RenderGraph<'_, 'a>,
        texmap::graph::ImageHandle,
    ) -> texmap::Result<texmap::graph::ImageHandle>,
) -> (Vec<f32>, Vec<String>) {
    use texmap::graph::{GraphImageDesc, GraphResources, GraphState, Load, PassKind, RenderGraph};
    use texmap::view::HDR_FORMAT;
    let readback =
        texmap::passes::readback::Readback::new(ctx, "effect readback", HDR_FORMAT, extent).unwrap();
    let mut ring = texmap::vk::FrameRing::new(ctx, 1, 8).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(ctx);
    let mut culled = Vec::new();
    ring.record(|frame| {
        let mut g = RenderGraph::new(&mut state);
        let img = g.create_image(
            "constant",
            GraphImageDesc::d2(HDR_FORMAT, extent.width, extent.height),
        );
        let img = g
            .add_pass("constant", PassKind::Raster)
            .color(img, Load::Clear([value, value, value, 1.0]));
        let out = effect(&mut g, img)?;
        readback.add(&mut g, if read { out } else { img });
        let compiled = g.compile()?;
        culled = compiled.plan().culled.iter().map(|c| c.to_string()).collect();
        compiled.execute(frame, &mut resources)
    })
    .unwrap();
    ring.finish().unwrap();
    (readback.rgba_f32().unwrap(), culled)
}
