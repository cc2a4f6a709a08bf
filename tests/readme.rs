//! The README's Rust blocks are code that compiles and runs: each block marked
//! `<!-- readme: NAME, from FILE ... -->` must equal the region between `// readme: NAME (begin)`
//! and `// readme: NAME (end)` in FILE (indentation aside). The render-graph block lives here and
//! is run under validation; the game-frame block lives in the example game, which CI builds.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use std::path::Path;

use ash::vk;
use texmap::graph::{GraphResources, GraphState, RenderGraph};
use texmap::passes::lit::{LitOptions, LitRenderer};
use texmap::passes::readback::Readback;
use texmap::passes::shadow::ShadowSettings;
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::passes::vignette;
use texmap::scene::procedural;
use texmap::vk::FrameRing;

/// The README's render-graph block, run for real.
#[test]
fn the_render_graph_block_runs() {
    let Some(ctx) = context("the_render_graph_block_runs") else {
        return;
    };
    let extent = vk::Extent2D {
        width: 96,
        height: 64,
    };
    let options = LitOptions {
        shadows: Some(ShadowSettings::default()),
        ..Default::default()
    };
    let mut lit = LitRenderer::with_options(&ctx, procedural::forward_demo(0.0), 1, options).unwrap();
    let mut ring = FrameRing::new(&ctx, 1, 16).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let readback = Readback::new(&ctx, "readme", DISPLAY_FORMAT, extent).unwrap();
    let camera = &lit.scene.camera.clone();
    let slot = 0;
    lit.update(slot, extent).unwrap();
    ring.record(|frame| {
        // readme: the render graph (begin)
        let mut g = RenderGraph::new(&mut state); // GraphState: history + transient cache
        let maps = lit.shadow_maps(&mut g, slot)?; // one depth pass per shadow-casting light
        let cubes = lit.captures(&mut g, slot, &maps); // reflection probes (none without mirrors)
        let hdr = lit.lighting(&mut g, slot, extent, &maps, &cubes);
        let hdr = vignette::add(
            &mut g,
            &ctx,
            vignette::Inputs {
                hdr,
                extent,
                camera,
                strength: 0.5,
            },
        )?;
        let display = lit.display(&mut g, hdr, extent);
        readback.add(&mut g, display); // exports the buffer as HostRead: a root
        let compiled = g.compile()?; // no Vulkan calls, no state change
        compiled.execute(frame, &mut resources)?; // records, and commits the state change
                                                  // readme: the render graph (end)
        Ok(())
    })
    .unwrap();
    ring.finish().unwrap();
    let px = readback.rgba8().unwrap();
    assert!(
        px.chunks_exact(4).any(|p| p != &px[..4]),
        "a picture, not a clear colour"
    );
    drop(lit);
    assert_clean(&ctx);
}

/// The region `name` of `file`, dedented.
fn region(file: &str, name: &str) -> String {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{file}: {e}"));
    let begin = format!("// readme: {name} (begin)");
    let end = format!("// readme: {name} (end)");
    let lines: Vec<&str> = text.lines().collect();
    let a = lines
        .iter()
        .position(|l| l.trim() == begin)
        .unwrap_or_else(|| panic!("{file}: no `{begin}`"));
    let b = lines
        .iter()
        .position(|l| l.trim() == end)
        .unwrap_or_else(|| panic!("{file}: no `{end}`"));
    let body = &lines[a + 1..b];
    let indent = body
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()
        .unwrap_or(0);
    body.iter()
        .map(|l| l.get(indent..).unwrap_or("").trim_end())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Collapses runs of spaces (the README aligns its comments; rustfmt does not).
fn normalise(s: &str) -> String {
    s.lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn every_marked_readme_block_is_compiled_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let lines: Vec<&str> = readme.lines().collect();
    let mut checked = 0;
    for (i, l) in lines.iter().enumerate() {
        let Some(rest) = l.strip_prefix("<!-- readme: ") else {
            continue;
        };
        let (name, rest) = rest
            .split_once(", from ")
            .expect("<!-- readme: NAME, from FILE ... -->");
        let file = rest.split_whitespace().next().unwrap();
        assert!(
            lines[i + 1].starts_with("```rust"),
            "README line {}: a ```rust block follows",
            i + 2
        );
        let end = lines[i + 2..].iter().position(|l| l.starts_with("```")).unwrap() + i + 2;
        let block = lines[i + 2..end].join("\n");
        let code = region(root.join(file).to_str().unwrap(), name);
        assert_eq!(
            normalise(&block),
            normalise(&code),
            "README block `{name}` differs from {file}"
        );
        checked += 1;
    }
    assert!(checked >= 2, "the README's marked blocks were found ({checked})");
}
