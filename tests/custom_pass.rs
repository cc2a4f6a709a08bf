//! The custom-pass kit, under validation: GLSL compiled at run time (`compile_glsl`), a module
//! from its SPIR-V with the interface reflected at run time (`ShaderModule::from_spirv`), one
//! full-screen pass over a graph image (`fullscreen_pass`) whose output is checked against the
//! shader's formula, and a file watcher that swaps in an edited shader, keeps the last good one
//! when an edit does not compile, and interns identical SPIR-V.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use ash::vk;
use texmap::graph::{GraphImageDesc, GraphResources, GraphState, Load, PassKind, RenderGraph};
use texmap::passes::readback::Readback;
use texmap::shaders::runtime::{compile_glsl, GlslWatcher};
use texmap::shaders::{DescriptorKind, ShaderModule};
use texmap::view::HDR_FORMAT;
use texmap::vk::{Context, FrameRing};

const EXTENT: vk::Extent2D = vk::Extent2D {
    width: 32,
    height: 16,
};
const INPUT: [f32; 4] = [0.25, 0.5, 0.75, 1.0];

/// `out = src * params.x + params.y`, with the pixel's column added to red through a
/// specialisation constant's weight (so both the texture and gl_FragCoord are exercised).
const SCALE: &str = r#"#version 460
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform sampler2D src;
layout(push_constant) uniform Push { vec4 params; } pc;
layout(constant_id = 7) const uint COLUMN_WEIGHT = 0;
layout(location = 0) out vec4 out_color;
void main() {
    vec4 c = texelFetch(src, ivec2(gl_FragCoord.xy), 0);
    out_color = c * pc.params.x + pc.params.y;
    out_color.r += float(COLUMN_WEIGHT) * floor(gl_FragCoord.x);
}
"#;

fn temp_shader(name: &str, source: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("texmap-custom-pass-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, source).unwrap();
    path
}

/// Runs `fs` over a constant INPUT image and returns the output pixels.
fn run(ctx: &Context, fs: &'static ShaderModule, params: [f32; 4]) -> Vec<f32> {
    let readback = Readback::new(ctx, "custom pass readback", HDR_FORMAT, EXTENT).unwrap();
    let mut ring = FrameRing::new(ctx, 1, 8).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(ctx);
    ring.record(|frame| {
        let mut g = RenderGraph::new(&mut state);
        let img = g.create_image(
            "input",
            GraphImageDesc::d2(HDR_FORMAT, EXTENT.width, EXTENT.height),
        );
        let img = g
            .add_pass("input", PassKind::Raster)
            .color(img, Load::Clear(INPUT));
        let out =
            texmap::passes::fullscreen_pass(&mut g, ctx, "custom", fs, img, HDR_FORMAT, EXTENT, params)?;
        readback.add(&mut g, out);
        g.compile()?.execute(frame, &mut resources)
    })
    .unwrap();
    ring.finish().unwrap();
    readback.rgba_f32().unwrap()
}

#[test]
fn a_shader_compiled_at_run_time_runs_as_a_full_screen_pass() {
    let path = temp_shader("scale.frag", SCALE);
    let Some(ctx) = context("a_shader_compiled_at_run_time_runs_as_a_full_screen_pass") else {
        return;
    };
    let words = compile_glsl(&path, &[], &[]).unwrap();
    let fs = ShaderModule::from_spirv("scale.frag", words.clone()).unwrap();
    // The interface, reflected at run time.
    let b = fs.binding("src").expect("binding reflected");
    assert_eq!(
        (b.set, b.binding, b.kind),
        (0, 0, DescriptorKind::CombinedImageSampler)
    );
    assert_eq!(fs.push_constant_size, 16);
    assert_eq!(fs.spec_id("COLUMN_WEIGHT"), Some(7));
    // Identical SPIR-V under the same name is one module.
    assert!(std::ptr::eq(
        fs,
        ShaderModule::from_spirv("scale.frag", words).unwrap()
    ));

    let px = run(&ctx, fs, [2.0, 0.125, 0.0, 0.0]);
    for (i, p) in px.chunks_exact(4).enumerate() {
        for c in 0..4 {
            let want = INPUT[c] * 2.0 + 0.125;
            assert!(
                (p[c] - want).abs() < 1e-3,
                "pixel {i} channel {c}: {} != {want}",
                p[c]
            );
        }
    }
    assert_clean(&ctx);
}

#[test]
fn the_watcher_reloads_edits_and_keeps_the_last_good_module() {
    let path = temp_shader("watched.frag", SCALE);
    let Some(ctx) = context("the_watcher_reloads_edits_and_keeps_the_last_good_module") else {
        return;
    };
    let mut w = GlslWatcher::new(&path, &[]).unwrap();
    let first = w.module();
    assert!(!w.poll().unwrap(), "nothing changed");
    // An edit: a different formula.
    let edited = SCALE.replace("c * pc.params.x + pc.params.y", "c * pc.params.x - pc.params.y");
    std::fs::write(&path, &edited).unwrap();
    let later = std::time::SystemTime::now() + std::time::Duration::from_secs(2);
    std::fs::File::options()
        .write(true)
        .open(&path)
        .unwrap()
        .set_modified(later)
        .unwrap();
    assert!(w.poll().unwrap(), "the edit is picked up");
    assert!(!std::ptr::eq(first, w.module()));
    let px = run(&ctx, w.module(), [1.0, 0.25, 0.0, 0.0]);
    assert!((px[0] - (INPUT[0] - 0.25)).abs() < 1e-3, "{}", px[0]);
    // A broken edit: an error naming the file and line, the good module stays.
    std::fs::write(&path, edited.replace("out_color = c", "out_color = undeclared")).unwrap();
    std::fs::File::options()
        .write(true)
        .open(&path)
        .unwrap()
        .set_modified(later + std::time::Duration::from_secs(2))
        .unwrap();
    let good = w.module();
    let e = w.poll().unwrap_err().to_string();
    assert!(e.contains("watched.frag") && e.contains("undeclared"), "{e}");
    assert!(std::ptr::eq(good, w.module()));
    assert_clean(&ctx);
}
