//! Natural vignetting, a full-screen technique on the linear image: each pixel is scaled by
//! cos⁴θ, θ its angle off the camera's axis (the cosine-fourth law of an ideal lens), blended
//! toward 1 by `strength`. One call of [`super::fullscreen_pass`]: its pipeline and sampler
//! come from the context's caches, so it owns nothing and a frame that does not read its output
//! culls it.
#![forbid(unsafe_code)]

use ash::vk;

use crate::error::Result;
use crate::graph::{ImageHandle, RenderGraph};
use crate::scene::Camera;
use crate::shaders;
use crate::view::HDR_FORMAT;
use crate::vk::Context;

/// What the vignette reads.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'c> {
    /// The linear image ([`HDR_FORMAT`]).
    pub hdr: ImageHandle,
    /// Its size.
    pub extent: vk::Extent2D,
    /// The camera it was seen through (its field of view sets θ).
    pub camera: &'c Camera,
    /// 0: none, 1: the full cos⁴ law.
    pub strength: f32,
}

/// The vignetting factor of the pixel at normalised device coordinates `ndc` (the CPU truth
/// of the shader): `mix(1, cos⁴θ, strength)`.
pub fn factor(ndc: [f32; 2], camera: &Camera, aspect: f32, strength: f32) -> f32 {
    let ty = (camera.fov_y * 0.5).tan();
    let (x, y) = (ndc[0] * ty * aspect, ndc[1] * ty);
    let cos2 = 1.0 / (1.0 + x * x + y * y);
    1.0 + (cos2 * cos2 - 1.0) * strength
}

/// Declares the pass; returns the vignetted image (a new transient of the same size).
pub fn add<'a>(g: &mut RenderGraph<'_, 'a>, ctx: &Context, i: Inputs<'_>) -> Result<ImageHandle> {
    let aspect = i.extent.width as f32 / i.extent.height.max(1) as f32;
    let ty = (i.camera.fov_y * 0.5).tan();
    let params = [ty * aspect, ty, i.strength, 0.0];
    super::fullscreen_pass(
        g,
        ctx,
        "vignette",
        &shaders::VIGNETTE_FRAG,
        i.hdr,
        HDR_FORMAT,
        i.extent,
        params,
    )
}
