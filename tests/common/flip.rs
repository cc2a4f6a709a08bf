//! The display of a linear image and its mean FLIP against another: the anti-aliasing tests'
//! and the bench's error (one file, included by both).

/// sRGB 8-bit RGB of a linear RGBA image, clamped (the lit view's display transform at
/// exposure 1).
pub fn srgb8(linear: &[f32]) -> Vec<u8> {
    let enc = |c: f32| {
        let c = c.clamp(0.0, 1.0);
        let s = if c <= 0.003_130_8 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    linear
        .chunks_exact(4)
        .flat_map(|p| [enc(p[0]), enc(p[1]), enc(p[2])])
        .collect()
}

/// Mean FLIP (LDR, the default 67 pixels per degree, through `nv-flip`) of the display of `test`
/// against that of `reference` (linear RGBA of `extent`).
pub fn mean_flip(reference: &[f32], test: &[f32], extent: ash::vk::Extent2D) -> f32 {
    let r = nv_flip::FlipImageRgb8::with_data(extent.width, extent.height, &srgb8(reference));
    let t = nv_flip::FlipImageRgb8::with_data(extent.width, extent.height, &srgb8(test));
    let err = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    nv_flip::FlipPool::from_image(&err).mean()
}
