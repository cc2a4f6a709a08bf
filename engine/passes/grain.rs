//! Film grain, a full-screen technique on the linear image: each pixel is scaled by
//! 1 + strength · (2u − 1), u uniform in [0, 1) from a hash of the pixel and a seed (a new seed
//! per frame animates the grain). The grain keeps the image's mean; its standard deviation is
//! strength / √3 of the colour. One call of [`super::fullscreen_pass`], like the vignette.
#![forbid(unsafe_code)]

use ash::vk;

use crate::error::{Error, Result};
use crate::graph::{ImageHandle, RenderGraph};
use crate::shaders;
use crate::view::HDR_FORMAT;
use crate::vk::Context;

/// What the grain reads.
#[derive(Debug, Clone, Copy)]
pub struct Inputs {
    /// The linear image ([`HDR_FORMAT`]).
    pub hdr: ImageHandle,
    /// Its size.
    pub extent: vk::Extent2D,
    /// 0: none, 1: the colour scaled by up to ±100%.
    pub strength: f32,
    /// The grain pattern: the same seed gives the same grain (below 2²⁴).
    pub seed: u32,
}

/// The largest seed (the shader receives it as an exact float).
pub const MAX_SEED: u32 = (1 << 24) - 1;

/// PCG's output permutation of one 32-bit state step (Jarzynski and Olano, "Hash Functions for
/// GPU Rendering", JCGT 9(3), 2020): the shader's hash.
fn pcg(v: u32) -> u32 {
    let state = v.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// The uniform number u in [0, 1) of pixel (`x`, `y`) under `seed` (the CPU truth of the
/// shader's).
pub fn noise(x: u32, y: u32, seed: u32) -> f32 {
    let h = pcg(x.wrapping_add(pcg(y.wrapping_add(pcg(seed)))));
    (h >> 8) as f32 / 16_777_216.0
}

/// The factor the pixel's colour is scaled by: `1 + strength · (2u − 1)`.
pub fn factor(x: u32, y: u32, seed: u32, strength: f32) -> f32 {
    1.0 + strength * (2.0 * noise(x, y, seed) - 1.0)
}

/// Declares the pass; returns the grained image (a new transient of the same size). A strength
/// outside [0, 1] or a seed above [`MAX_SEED`] is an error.
pub fn add<'a>(g: &mut RenderGraph<'_, 'a>, ctx: &Context, i: Inputs) -> Result<ImageHandle> {
    if !(0.0..=1.0).contains(&i.strength) {
        return Err(Error::Invalid(format!(
            "grain: strength {} outside [0, 1]",
            i.strength
        )));
    }
    if i.seed > MAX_SEED {
        return Err(Error::Invalid(format!("grain: seed {} above {MAX_SEED}", i.seed)));
    }
    let params = [i.strength, i.seed as f32, 0.0, 0.0];
    super::fullscreen_pass(
        g,
        ctx,
        "grain",
        &shaders::GRAIN_FRAG,
        i.hdr,
        HDR_FORMAT,
        i.extent,
        params,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_is_uniform_and_decorrelated() {
        let n = 256u32;
        let (mut sum, mut sum2, mut lag) = (0.0f64, 0.0f64, 0.0f64);
        for y in 0..n {
            for x in 0..n {
                let u = noise(x, y, 7) as f64;
                assert!((0.0..1.0).contains(&u));
                sum += u;
                sum2 += u * u;
                lag += (u - 0.5) * (noise(x + 1, y, 7) as f64 - 0.5);
            }
        }
        let count = (n * n) as f64;
        let mean = sum / count;
        let var = sum2 / count - mean * mean;
        // Uniform on [0, 1): mean 1/2, variance 1/12; neighbours uncorrelated.
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "variance {var}");
        assert!((lag / count).abs() < 0.002, "lag-1 covariance {}", lag / count);
        assert_ne!(noise(3, 4, 7), noise(3, 4, 8), "the seed changes the pattern");
    }
}
