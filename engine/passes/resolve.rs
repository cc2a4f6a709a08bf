//! The multisample resolve of the lighting's images: the linear HDR colour (always before the
//! display transform) and, when a later pass reads it, the depth. Box resolve is the rendering's
//! resolve attachment, declared in a pass of its own that continues the last drawing's rendering
//! (the graph merges it: no extra load). The tonemap-aware resolve is a full-screen pass reading
//! the samples (`shaders/resolve.frag`).
#![forbid(unsafe_code)]

use std::sync::Arc;

use ash::vk;

use crate::error::Result;
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::view::{Resolve, DEPTH_FORMAT};
use crate::vk::{Access, Blend, Context, Pipeline, Sampler};

/// The resolve of a multisampled frame.
pub struct ResolvePass {
    /// The tonemap-aware resolve's pipeline and sampler (None: the box resolve).
    tonemapped: Option<(Arc<Pipeline>, Sampler)>,
}

/// What a resolve produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolved {
    /// The single-sampled linear image.
    pub hdr: ImageHandle,
    /// The single-sampled depth (sample 0 of each pixel), when it was asked for.
    pub depth: Option<ImageHandle>,
}

impl ResolvePass {
    /// The pipelines of `resolve` (linear images of `format`).
    pub fn new(ctx: &Context, resolve: Resolve, format: vk::Format) -> Result<Self> {
        let tonemapped = match resolve {
            Resolve::Box => None,
            Resolve::Tonemapped => Some((
                super::fullscreen_pipeline(
                    ctx,
                    "resolve (tonemap-aware)",
                    &crate::shaders::RESOLVE_FRAG,
                    format,
                    Blend::Off,
                    0,
                    true,
                )?,
                super::nearest_sampler(ctx, "resolve")?,
            )),
        };
        Ok(Self { tonemapped })
    }

    /// Declares the resolve of `hdr` (multisampled colour, the newest version) with `depth`
    /// (multisampled, the newest version of the same rendering) into new single-sampled images
    /// of the same size; the depth is resolved only when `with_depth`.
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        hdr: ImageHandle,
        depth: ImageHandle,
        format: vk::Format,
        extent: vk::Extent2D,
        with_depth: bool,
    ) -> Resolved {
        let (w, h) = (extent.width, extent.height);
        let mut hdr = hdr;
        let colour_target = self
            .tonemapped
            .is_none()
            .then(|| g.create_image("hdr", GraphImageDesc::d2(format, w, h)));
        let depth_target =
            with_depth.then(|| g.create_image("depth", GraphImageDesc::d2(DEPTH_FORMAT, w, h)));
        let mut resolved_hdr = None;
        let mut resolved_depth = None;
        if colour_target.is_some() || depth_target.is_some() {
            // Attached like the rendering before it (colour and depth loaded), so that the graph
            // records it inside that rendering: the resolve happens when the rendering ends.
            let mut p = g.add_pass("resolve", PassKind::Raster);
            hdr = p.color(hdr, Load::Load);
            resolved_hdr = colour_target.map(|t| p.resolve(t));
            p.depth(depth, Load::Load);
            resolved_depth = depth_target.map(|t| p.resolve_depth(t));
        }
        let hdr = match &self.tonemapped {
            // The box resolve made it above.
            None => resolved_hdr.unwrap_or(hdr),
            Some((pipeline, sampler)) => {
                let out = g.create_image("hdr", GraphImageDesc::d2(format, w, h));
                let mut p = g.add_pass("resolve (tonemap-aware)", PassKind::Raster);
                p.read(hdr, Access::FragmentSampled);
                let out = p.color(out, Load::DontCare);
                p.record(move |ctx| {
                    let view = ctx.image(hdr)?.view();
                    super::draw_fullscreen(ctx.cmd, pipeline, Some(view), sampler, None);
                    Ok(())
                });
                out
            }
        };
        Resolved {
            hdr,
            depth: resolved_depth,
        }
    }
}
