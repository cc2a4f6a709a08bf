//! Reflection mapping, put together: every perfect mirror of the scene (metallic 1, roughness 0)
//! gets a probe at the centre of its world bounds; the probe's cube (RGBA16F, `face_size`², a
//! mip chain for blurrier lookups) is captured from there without the mirror itself — the
//! seed's limit: no self-reflection — through the six 90° faces of `engine/scene/cube.rs`, in
//! six passes or one layered pass (`gl_Layer`, six instances; the multiview cube of point
//! shadows is not offered for captures). Other mirrors appear in a capture reflecting
//! the environment only (one bounce). The cube is a cached graph image: under
//! [`UpdatePolicy::OnChange`] the capture passes are simply not declared while nothing the probe
//! sees has changed, and under [`UpdatePolicy::RoundRobin`] k faces are refreshed per frame.
//!
//! The lighting pass leaves the mirrors out; the mirror pass draws them with
//! r = 2 (v·n) n − v looked up in their probe's cube (optionally box-projected), or in a sphere
//! map generated from the cube for the current view each frame.
//!
//! The pieces: [`super::cube_capture`] (captures), [`super::mirror`] (environment, sky, sphere
//! maps, mirror pass), and the probe vocabulary in [`crate::view`].

use ash::vk;
use glam::Mat4;

use super::cube_capture::CubeCapture;
use super::forward::ForwardOptions;
use super::mirror::MirrorPasses;
use crate::error::Result;
use crate::graph::{ImageHandle, RenderGraph};
use crate::scene::{GpuScene, Scene};
use crate::view::{ShadowProjection, ShadowSettings};
use crate::vk::{Buffer, Context};

// The vocabulary and the pieces, re-exported where they used to live.
pub use super::mirror::{equirect_radiance, f32_to_f16, sky_color, Environment, LinearImage};
pub use crate::view::{
    mirrors, object_bounds, probes, texel_direction, Lookup, Probe, ReflectionSettings, UpdatePolicy,
};

/// The reflection passes of one scene: its probes' captures and the mirror passes.
pub struct ReflectionPass {
    capture: CubeCapture,
    passes: MirrorPasses,
}

impl ReflectionPass {
    /// Pipelines, the environment and per-probe uniforms for `scene` (None when it has no
    /// mirror: no probe, no capture pass, no cube).
    pub fn new(
        ctx: &Context,
        scene: &Scene,
        forward: ForwardOptions,
        settings: ReflectionSettings,
        frames_in_flight: usize,
        environment: Option<Environment>,
        environment_probe: Option<crate::view::EnvironmentProbe>,
    ) -> Result<Option<Self>> {
        let Some(capture) = CubeCapture::new(
            ctx,
            scene,
            forward,
            &settings,
            frames_in_flight,
            environment_probe,
        )?
        else {
            return Ok(None);
        };
        let passes = MirrorPasses::new(
            ctx,
            forward.view,
            forward.draw_values,
            settings,
            capture.layered(),
            environment,
            forward.aa.msaa,
        )?;
        Ok(Some(Self { capture, passes }))
    }

    /// Rebuilds the probes when the scene's mirrors changed (one added or removed, a material made
    /// a mirror), keeping the mirror pipelines and the environment. `Ok(false)`: no mirror is
    /// left, and the caller drops the pass.
    pub fn sync_probes(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        forward: ForwardOptions,
        settings: ReflectionSettings,
        frames_in_flight: usize,
    ) -> Result<bool> {
        let now = mirrors(scene);
        let had: Vec<usize> = self.probes().iter().filter_map(|p| p.object).collect();
        if now == had {
            return Ok(true);
        }
        let environment_probe = self
            .capture
            .environment_probe()
            .map(|_| self.capture.environment_settings());
        match CubeCapture::new(
            ctx,
            scene,
            forward,
            &settings,
            frames_in_flight,
            environment_probe,
        )? {
            Some(c) if c.layered() == self.capture.layered() => {
                self.capture = c;
                Ok(true)
            }
            // The mirror pipelines were made for the capture's layering, which the settings and
            // the device fix; a different one would be an engine bug, not bad input.
            Some(_) => Err(crate::error::Error::Invalid(
                "the new probes' capture mode differs from the mirror passes'".into(),
            )),
            None => Ok(false),
        }
    }

    /// Re-specialises the capture pipelines for new lighting options.
    pub fn set_forward_options(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        forward: ForwardOptions,
    ) -> Result<()> {
        self.capture.set_forward_options(ctx, scene, forward)
    }

    /// The probes: the mirrors', then the environment probe.
    pub fn probes(&self) -> &[Probe] {
        self.capture.probes()
    }

    /// The environment probe's index among [`Self::probes`] and its cube's, and whether it is
    /// captured this frame (its light is then filtered again).
    pub fn environment_probe(&self) -> Option<(usize, bool)> {
        self.capture
            .environment_probe()
            .map(|k| (k, self.capture.captured(k)))
    }

    /// Moves the probes with their mirrors, decides this frame's captures and writes the capture
    /// uniforms of `slot`.
    pub fn update(
        &mut self,
        scene: &Scene,
        slot: usize,
        shadows: &[(ShadowProjection, ShadowSettings)],
    ) -> Result<()> {
        self.capture.update(scene, slot, shadows)
    }

    /// Declares each probe's capture (as the update policy says) and returns the probes' cubes,
    /// in probe order. `shadows` are the lighting pass's shadow maps in slot order.
    pub fn add_captures<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        slot: usize,
        shadows: &[ImageHandle],
    ) -> Vec<ImageHandle> {
        self.capture.add(g, scene, gpu, slot, shadows, &self.passes)
    }

    /// The settings.
    pub fn settings(&self) -> ReflectionSettings {
        self.passes.settings()
    }

    /// The environment drawn as the sky into a new HDR image (None unless the view is lit).
    pub fn add_sky<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        view_proj: Mat4,
        extent: vk::Extent2D,
    ) -> Option<ImageHandle> {
        self.passes.add_sky(g, view_proj, extent)
    }

    /// Whether [`Self::add_sky_behind`] draws a sky with `display` (it then covers every pixel
    /// the geometry leaves at the far plane).
    pub fn sky_behind_covers(&self, display: Option<f32>) -> bool {
        self.passes.sky_behind_covers(display)
    }

    /// The sky after the geometry, where `depth` is still at the far plane (lit view only).
    pub fn add_sky_behind<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        view_proj: Mat4,
        hdr: ImageHandle,
        depth: ImageHandle,
        display: Option<f32>,
    ) -> Option<(ImageHandle, ImageHandle)> {
        self.passes.add_sky_behind(g, view_proj, hdr, depth, display)
    }

    /// Sphere maps of the probes' cubes for the view `view` (world to eye), in probe order.
    pub fn add_sphere_maps<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        cubes: &[ImageHandle],
        view: Mat4,
    ) -> Vec<ImageHandle> {
        self.passes.add_sphere_maps(g, cubes, view)
    }

    /// Draws the mirrors over the lit image with their probes' cubes (or sphere maps).
    #[allow(clippy::too_many_arguments)]
    pub fn add_mirrors<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        ubo: &'a Buffer,
        hdr: ImageHandle,
        depth: ImageHandle,
        cubes: &[ImageHandle],
        maps: &[ImageHandle],
        display: Option<f32>,
    ) -> (ImageHandle, ImageHandle) {
        self.passes.add_mirrors(
            g,
            scene,
            gpu,
            ubo,
            hdr,
            depth,
            self.capture.probes(),
            cubes,
            maps,
            display,
        )
    }
}
