//! The lit samples' frame, declared over the engine's graph functions in the order the
//! techniques run: shadow maps → probe captures → lighting → vignette → display. Every pass is
//! declared only when the scene and the command line ask for it, and anything the display does
//! not read is culled by the graph.

use ash::vk;
use engine::graph::{ImageHandle, RenderGraph};
use engine::passes::lit::LitRenderer;
use engine::passes::vignette;
use engine::view::ViewMode;
use engine::Result;

use crate::SampleArgs;

/// The command line's choices for the lit frame's optional steps (a new post effect is a field
/// here and a step in [`lit_frame`], not an edit of every sample).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameOptions {
    /// `--vignette`: strength of the cos⁴ vignette (0: none, no pass).
    pub vignette: f32,
}

impl FrameOptions {
    /// The options `args` asks for.
    pub fn new(args: &SampleArgs) -> Self {
        Self {
            vignette: args.vignette,
        }
    }
}

/// The lit frame of `lit` at `extent` for frame slot `slot`, with the optional steps of `options`.
pub fn lit_frame<'a>(
    lit: &'a LitRenderer,
    g: &mut RenderGraph<'_, 'a>,
    slot: usize,
    extent: vk::Extent2D,
    options: &FrameOptions,
) -> Result<ImageHandle> {
    let maps = lit.shadow_maps(g, slot)?;
    if lit.options().view == ViewMode::ShadowMap {
        return lit.shadow_map_view(g, &maps, extent);
    }
    let cubes = lit.captures(g, slot, &maps);
    let mut hdr = lit.lighting(g, slot, extent, &maps, &cubes);
    if options.vignette > 0.0 {
        let inputs = vignette::Inputs {
            hdr,
            extent,
            camera: &lit.scene.camera,
            strength: options.vignette,
        };
        hdr = vignette::add(g, lit.context(), inputs)?;
    }
    Ok(lit.display(g, hdr, extent))
}
