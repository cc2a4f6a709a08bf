//! Display transform: HDR (linear) to the 8-bit sRGB display target. Exposure, then clamp; the
//! sRGB format encodes on store.

use std::sync::Arc;

use ash::vk;

use crate::error::Result;
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::shaders;
use crate::vk::{Access, Blend, Context, Pipeline, Sampler};

/// Format of the display target: 8-bit sRGB in BGRA order, the order swapchains offer first (on
/// X11 the only one), so that showing a frame in a window of its size is a copy
/// ([`crate::passes::present`]), not a format-converting blit.
pub const DISPLAY_FORMAT: vk::Format = vk::Format::B8G8R8A8_SRGB;

/// The display-transform pipeline.
pub struct TonemapPass {
    pipeline: Arc<Pipeline>,
    /// Pass-through for the debug views (selected by a negative exposure; −2 also encodes a
    /// signed unit vector as 0.5 + 0.5·v, the normal view).
    raw: Arc<Pipeline>,
    sampler: Sampler,
}

impl TonemapPass {
    /// Creates the pipelines and their sampler.
    pub fn new(ctx: &Context) -> Result<Self> {
        let make =
            |name: &str, fs| super::fullscreen_pipeline(ctx, name, fs, DISPLAY_FORMAT, Blend::Off, 16, true);
        Ok(Self {
            pipeline: make("tonemap", &shaders::TONEMAP_FRAG)?,
            raw: make("tonemap raw", &shaders::TONEMAP_FRAG_RAW)?,
            sampler: super::nearest_sampler(ctx, "tonemap nearest")?,
        })
    }

    /// Exposure value that selects the pass-through of a debug view.
    pub const RAW: f32 = -1.0;
    /// Exposure value that selects the pass-through of a signed unit vector, encoded 0.5 + 0.5·v.
    pub const RAW_SIGNED: f32 = -2.0;
    /// Exposure value that selects the cascade view's palette (R: cascade index, B: visibility).
    pub const RAW_CASCADES: f32 = -3.0;

    /// Declares the pass: reads `hdr`, writes a new transient display image of the same size
    /// (`exposure` ≥ 0, or [`TonemapPass::RAW`] / [`TonemapPass::RAW_SIGNED`]).
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        hdr: ImageHandle,
        extent: vk::Extent2D,
        exposure: f32,
    ) -> ImageHandle {
        let out = g.create_image(
            "display",
            GraphImageDesc::d2(DISPLAY_FORMAT, extent.width, extent.height),
        );
        let mut p = g.add_pass("tonemap", PassKind::Raster);
        p.read(hdr, Access::FragmentSampled);
        let out = p.color(out, Load::DontCare);
        let pipeline = if exposure < 0.0 { &self.raw } else { &self.pipeline };
        let sampler = &self.sampler;
        p.record(move |ctx| {
            let view = ctx.image(hdr)?.view();
            super::draw_fullscreen(
                ctx.cmd,
                pipeline,
                Some(view),
                sampler,
                Some([
                    exposure,
                    if exposure == Self::RAW_SIGNED {
                        1.0
                    } else if exposure == Self::RAW_CASCADES {
                        2.0
                    } else {
                        0.0
                    },
                    0.0,
                    0.0,
                ]),
            );
            Ok(())
        });
        out
    }
}

/// `--view shadowmap`: draws a shadow map's stored depth as linear grayscale into the display
/// target (a cube as a 3 x 2 grid of its faces).
pub struct DepthView {
    flat: Arc<Pipeline>,
    cube: Arc<Pipeline>,
    sampler: Sampler,
}

impl DepthView {
    /// Creates the pipelines.
    pub fn new(ctx: &Context) -> Result<Self> {
        let make =
            |name: &str, fs| super::fullscreen_pipeline(ctx, name, fs, DISPLAY_FORMAT, Blend::Off, 0, true);
        Ok(Self {
            flat: make("depth view", &shaders::DEPTH_VIEW_FRAG)?,
            cube: make("depth view cube", &shaders::DEPTH_VIEW_FRAG_CUBE)?,
            sampler: super::nearest_sampler(ctx, "depth view")?,
        })
    }

    /// Declares the pass: reads `map` (a cube when `cube`), writes a new display image.
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        map: ImageHandle,
        cube: bool,
        extent: vk::Extent2D,
    ) -> ImageHandle {
        let out = g.create_image(
            "display",
            GraphImageDesc::d2(DISPLAY_FORMAT, extent.width, extent.height),
        );
        let mut p = g.add_pass("shadow map view", PassKind::Raster);
        p.read(map, Access::FragmentSampled);
        let out = p.color(out, Load::DontCare);
        let pipeline = if cube { &self.cube } else { &self.flat };
        let sampler = &self.sampler;
        p.record(move |ctx| {
            let img = ctx.image(map)?;
            // A cascaded map shows its first cascade.
            let view = if cube {
                img.attachment_view()
            } else {
                img.layer_view(0)
            };
            super::draw_fullscreen(ctx.cmd, pipeline, Some(view), sampler, None);
            Ok(())
        });
        out
    }
}
