//! Hot reload of the engine's own shaders, under validation, in a process of its own (the
//! replacements are global): a copy of `shaders/` is edited, the reloader recompiles every
//! built-in module, and a renderer created afterwards draws with the edit; a broken edit is an
//! error that leaves the running modules in place.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use std::path::{Path, PathBuf};

use ash::vk;
use texmap::passes::forward::ViewMode;
use texmap::passes::lit::{render_rgba8_with, LitOptions, LitRenderer};
use texmap::scene::procedural;
use texmap::shaders::runtime::ShaderReloader;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let dest = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

fn touch_later(path: &Path, secs: u64) {
    let t = std::time::SystemTime::now() + std::time::Duration::from_secs(secs);
    std::fs::File::options()
        .write(true)
        .open(path)
        .unwrap()
        .set_modified(t)
        .unwrap();
}

#[test]
fn an_edited_engine_shader_is_used_by_renderers_created_after_the_reload() {
    let Some(ctx) = context("an_edited_engine_shader_is_used_by_renderers_created_after_the_reload") else {
        return;
    };
    let root: PathBuf = std::env::temp_dir().join(format!("texmap-hot-reload-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders"),
        &root.join("shaders"),
    );
    let extent = vk::Extent2D {
        width: 48,
        height: 32,
    };
    // The normal view: its display transform is a pass of its own (the lit view's is fused into
    // the lighting), the pass-through path of tonemap.frag.
    let options = LitOptions {
        view: ViewMode::Normal,
        ..Default::default()
    };
    let render = || render_rgba8_with(&ctx, procedural::forward_demo(0.0), extent, 2, options).unwrap();
    let before = render();
    assert!(
        before.chunks_exact(4).any(|p| p[0] != 255 || p[1] != 0),
        "not already red"
    );

    let mut reloader = ShaderReloader::new(&root).unwrap();
    assert!(!reloader.poll().unwrap(), "nothing changed yet");
    // The display transform's pass-through path now writes pure red.
    let tonemap = root.join("shaders/tonemap.frag");
    let src = std::fs::read_to_string(&tonemap).unwrap();
    let line = "out_color = vec4(srgb_to_linear(clamp(c, 0.0, 1.0)), 1.0);";
    assert!(src.contains(line), "tonemap.frag still has its pass-through line");
    std::fs::write(
        &tonemap,
        src.replace(line, "out_color = vec4(1.0, 0.0, 0.0, 1.0);"),
    )
    .unwrap();
    touch_later(&tonemap, 2);
    assert!(reloader.poll().unwrap(), "the edit is picked up");
    let after = render();
    assert!(
        after.chunks_exact(4).all(|p| p[..3] == [255, 0, 0]),
        "a renderer created after the reload uses the edited shader"
    );

    // A broken edit: an error naming the file; renderers keep the last good modules.
    std::fs::write(&tonemap, src.replace(line, "out_color = undeclared_thing;")).unwrap();
    touch_later(&tonemap, 4);
    let e = reloader.poll().unwrap_err().to_string();
    assert!(
        e.contains("tonemap.frag") && e.contains("undeclared_thing"),
        "{e}"
    );
    let still = render();
    assert_eq!(still, after);
    drop(LitRenderer::new(&ctx, procedural::forward_demo(0.0), 1).unwrap());
    let _ = std::fs::remove_dir_all(&root);
    assert_clean(&ctx);
}
