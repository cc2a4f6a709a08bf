//! Shadow mapping (Williams 1978) for directional and spot lights: a depth pass from the light,
//! then the comparison w ≤ w' + ε in the lighting pass, with every knob on the command line.
//!
//! ```text
//! shadow_mapping --light spot --shadow-size 1024 --filter pcf3 --bias auto
//! shadow_mapping --bias none --view shadow            # acne: the negative control
//! shadow_mapping --bias-panels --view shadow          # too little, too much, just right
//! shadow_mapping --scene file.glb                     # KHR_lights_punctual lights and camera
//! ```
#![forbid(unsafe_code)]

use ash::vk;
use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{GraphImageDesc, ImageHandle, PassKind, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::passes::shadow::{BiasMode, ShadowSettings};
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::scene::procedural;
use texmap::vk::Access;
use texmap::vk::Context;
use texmap::Result;

struct ShadowMapping {
    /// One renderer, or three for `--bias-panels` (too little, too much, just right).
    lit: Vec<LitRenderer>,
    /// The lit frame's optional steps (`--vignette`).
    frame: samples::FrameOptions,
}

/// The slide's three panels.
fn panel_biases() -> [BiasMode; 3] {
    [
        BiasMode::None,
        BiasMode::Hardware {
            constant: 0.0,
            slope: 3000.0,
            clamp: 0.0,
        },
        BiasMode::Auto,
    ]
}

impl Sample for ShadowMapping {
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        // The panels share the first renderer's camera (copied in `update`).
        self.lit.first_mut().map(|l| &mut l.scene.camera)
    }

    const NAME: &'static str = "shadow_mapping";

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = args.scene_or(|| procedural::shadow_demo(args.light))?;
        let options = args.lit_options(true);
        if args.bias_panels && args.float_out.is_some() {
            return Err(texmap::Error::Invalid(
                "--float-out writes one linear image; --bias-panels shows three".into(),
            ));
        }
        let lit = if args.bias_panels {
            let base = options.shadows.unwrap_or_default();
            panel_biases()
                .into_iter()
                .map(|bias| {
                    let mut o = options;
                    o.shadows = Some(ShadowSettings { bias, ..base });
                    args.lit_renderer(ctx, scene.clone(), frames_in_flight, o)
                })
                .collect::<Result<_>>()?
        } else {
            vec![args.lit_renderer(ctx, scene, frames_in_flight, options)?]
        };
        Ok(Self {
            lit,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        let panel = panel_extent(info.extent, self.lit.len());
        if let Some(camera) = self.lit.first().map(|l| l.scene.camera) {
            for lit in &mut self.lit[1..] {
                lit.scene.camera = camera;
            }
        }
        for lit in &mut self.lit {
            lit.update(info.slot, panel)?;
        }
        Ok(())
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>> {
        if self.lit.len() == 1 {
            return samples::lit_frame(&self.lit[0], g, info.slot, info.extent, &self.frame).map(Some);
        }
        // Three panels rendered at a third of the width each, copied side by side.
        let panel = panel_extent(info.extent, self.lit.len());
        let panels = self
            .lit
            .iter()
            .map(|lit| samples::lit_frame(lit, g, info.slot, panel, &self.frame))
            .collect::<Result<Vec<_>>>()?;
        let out = g.create_image(
            "panels",
            GraphImageDesc::d2(DISPLAY_FORMAT, info.extent.width, info.extent.height),
        );
        let mut p = g.add_pass("bias panels", PassKind::Transfer);
        for &h in &panels {
            p.read(h, Access::TransferSrc);
        }
        let out = p.write_discard(out, Access::TransferDst);
        p.record(move |ctx| {
            let dst = ctx.image(out)?;
            for (i, &h) in panels.iter().enumerate() {
                ctx.cmd
                    .copy_image(ctx.image(h)?, dst, [(i as u32 * panel.width) as i32, 0]);
            }
            Ok(())
        });
        Ok(Some(out))
    }

    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        self.frame.float_image()
    }
}

/// Each of `n` panels gets an equal share of the width (the remainder stays black).
fn panel_extent(e: vk::Extent2D, n: usize) -> vk::Extent2D {
    vk::Extent2D {
        width: (e.width / n as u32).max(1),
        height: e.height,
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<ShadowMapping>()
}
