//! Mip chains built on the CPU, for the textures whose mips must not be plain box filters:
//! alpha-tested cut-outs, whose coverage would otherwise shrink level by level.
//!
//! Coverage-preserving alpha (Castaño 2010, "Computing Alpha Mipmaps", the NVIDIA Texture Tools
//! method): after box filtering, each level's alpha is scaled by the factor that makes the
//! fraction of the level passing the alpha test (alpha ≥ cutoff) equal to level 0's texels',
//! found by bisection. The fraction is measured as the sampler reads the level: texel by texel
//! for a nearest-filtered texture, and for a linearly filtered one over a 4 x 4 grid of points
//! per texel interpolated bilinearly ([`sampled_coverage`]), the average over wherever the pixels
//! fall. At a distance each texel is about one pixel and an isolated texel above the cutoff
//! passes over less than its own area once interpolated with its neighbours, so a texel count
//! overstates what a linear alpha test keeps (the leaf cards at 16x minification, averaged over
//! sub-pixel offsets, kept 24% against level 0's 31% with texel counting, 31% with the sampled
//! measure; texel-aligned pixels, which read texel centres only, see the level's texel count
//! either way). Colour is averaged in linear light (sRGB decoded, averaged, encoded again).
#![forbid(unsafe_code)]

use super::ImageData;

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(l: f32) -> u8 {
    let l = l.clamp(0.0, 1.0);
    let c = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round() as u8
}

/// Fraction of the texels of an RGBA8 level whose alpha × `scale` passes the test
/// `alpha ≥ cutoff` (the shader's: fragments below the cutoff are discarded).
pub fn coverage(rgba8: &[u8], cutoff: f32, scale: f32) -> f32 {
    let n = rgba8.len() / 4;
    if n == 0 {
        return 0.0;
    }
    let kept = rgba8
        .chunks_exact(4)
        .filter(|p| (p[3] as f32 / 255.0 * scale).min(1.0) >= cutoff)
        .count();
    kept as f32 / n as f32
}

/// Fraction of an RGBA8 level of `width` x `height` passing `alpha ≥ cutoff` after its alpha is
/// scaled by `scale` (stored clamped to 1, as the texture holds it), sampled bilinearly with
/// repeat addressing on a 4 x 4 grid of points in each texel (offsets ±⅛, ±⅜ from its centre):
/// the alpha test's coverage as the shader's sampler reads the level, averaged over where the
/// pixels fall.
pub fn sampled_coverage(rgba8: &[u8], width: usize, height: usize, cutoff: f32, scale: f32) -> f32 {
    let n = width * height;
    if n == 0 || rgba8.len() < 4 * n {
        return 0.0;
    }
    let a: Vec<f32> = rgba8
        .chunks_exact(4)
        .take(n)
        .map(|p| (p[3] as f32 / 255.0 * scale).min(1.0))
        .collect();
    let at = |x: usize, y: usize| a[(y % height) * width + x % width];
    let mut kept = 0usize;
    // A point t texels from a centre interpolates that texel (1 − |t|) with its neighbour (|t|)
    // on each axis: the neighbour before it for t < 0, after it for t > 0.
    const OFFSETS: [f32; 4] = [-0.375, -0.125, 0.125, 0.375];
    for y in 0..height {
        for x in 0..width {
            for ty in OFFSETS {
                let ny = if ty < 0.0 { y + height - 1 } else { y + 1 };
                for tx in OFFSETS {
                    let nx = if tx < 0.0 { x + width - 1 } else { x + 1 };
                    let (wx, wy) = (tx.abs(), ty.abs());
                    let v = (1.0 - wx) * (1.0 - wy) * at(x, y)
                        + wx * (1.0 - wy) * at(nx, y)
                        + (1.0 - wx) * wy * at(x, ny)
                        + wx * wy * at(nx, ny);
                    kept += usize::from(v >= cutoff);
                }
            }
        }
    }
    kept as f32 / (16 * n) as f32
}

/// The box-filtered RGBA8 chain of `img` from level 0 down to 1x1 (sRGB colour averaged in
/// linear light, alpha linearly); odd sizes fold their last row or column into the one before.
pub fn box_mip_chain(img: &ImageData) -> Vec<Vec<u8>> {
    let (mut w, mut h) = (img.width.max(1) as usize, img.height.max(1) as usize);
    let mut levels = vec![img.rgba8.clone()];
    let lut: Vec<f32> = (0..=255u8).map(srgb_to_linear).collect();
    while w > 1 || h > 1 {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let prev = levels.last().expect("level 0 exists");
        let mut next = vec![0u8; nw * nh * 4];
        for y in 0..nh {
            // Source rows and columns of this texel: 2 (3 at an odd edge), 1 when the axis is 1.
            let ys = y * h / nh..((y + 1) * h / nh).max(y * h / nh + 1);
            for x in 0..nw {
                let xs = x * w / nw..((x + 1) * w / nw).max(x * w / nw + 1);
                let mut acc = [0.0f32; 4];
                let mut count = 0.0;
                for sy in ys.clone() {
                    for sx in xs.clone() {
                        let p = &prev[(sy * w + sx) * 4..][..4];
                        for c in 0..3 {
                            acc[c] += lut[p[c] as usize];
                        }
                        acc[3] += p[3] as f32 / 255.0;
                        count += 1.0;
                    }
                }
                let o = &mut next[(y * nw + x) * 4..][..4];
                for c in 0..3 {
                    o[c] = linear_to_srgb(acc[c] / count);
                }
                o[3] = (acc[3] / count * 255.0).round() as u8;
            }
        }
        levels.push(next);
        (w, h) = (nw, nh);
    }
    levels
}

/// The alpha scale that brings the coverage at `cutoff` of a `width` x `height` level closest to
/// `target`, measured texel by texel ([`coverage`]) or, when `bilinear`, as a linear sampler reads
/// it ([`sampled_coverage`]): bisection over [0, 4] (coverage grows monotonically with the scale).
pub fn coverage_scale(
    level: &[u8],
    width: usize,
    height: usize,
    cutoff: f32,
    target: f32,
    bilinear: bool,
) -> f32 {
    let measure = |s: f32| {
        if bilinear {
            sampled_coverage(level, width, height, cutoff, s)
        } else {
            coverage(level, cutoff, s)
        }
    };
    let (mut lo, mut hi) = (0.0f32, 4.0f32);
    for _ in 0..16 {
        let mid = 0.5 * (lo + hi);
        if measure(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // `hi` reaches the target from above; take whichever side is closer.
    let (c_lo, c_hi) = (measure(lo), measure(hi));
    if (c_lo - target).abs() < (c_hi - target).abs() {
        lo
    } else {
        hi
    }
}

/// [`box_mip_chain`] with each level's alpha rescaled to keep level 0's coverage at `cutoff`, as
/// a linear (`bilinear`) or a nearest sampler reads the level.
pub fn coverage_mip_chain(img: &ImageData, cutoff: f32, bilinear: bool) -> Vec<Vec<u8>> {
    let cutoff = cutoff.clamp(1.0 / 255.0, 1.0);
    let mut levels = box_mip_chain(img);
    let target = coverage(&levels[0], cutoff, 1.0);
    let (mut w, mut h) = (img.width.max(1) as usize, img.height.max(1) as usize);
    for level in levels.iter_mut().skip(1) {
        (w, h) = ((w / 2).max(1), (h / 2).max(1));
        let scale = coverage_scale(level, w, h, cutoff, target, bilinear);
        for p in level.chunks_exact_mut(4) {
            p[3] = (p[3] as f32 * scale).round().min(255.0) as u8;
        }
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A foliage-like cut-out: soft-edged discs of random sizes on a lattice that does not align
    /// with the mip grid, about a third of the texels passing a 0.5 cutoff (mean alpha below it).
    pub(super) fn leaves(size: u32) -> ImageData {
        let mut px = Vec::new();
        for y in 0..size {
            for x in 0..size {
                let (fx, fy) = ((x as f32 + 0.5) / 12.0, (y as f32 + 0.5) / 12.0);
                let (cx, cy) = (fx.round() as i32, fy.round() as i32);
                // A per-leaf radius from an integer hash of the cell.
                let hash = (cx.wrapping_mul(73_856_093) ^ cy.wrapping_mul(19_349_663)) as u32;
                let radius = 0.6 + 0.35 * ((hash.wrapping_mul(2_654_435_761) >> 16) as f32 / 65535.0);
                let d = ((fx - cx as f32).powi(2) + (fy - cy as f32).powi(2)).sqrt() * 2.0;
                let a = ((radius - d) / 0.3).clamp(0.0, 1.0);
                px.extend_from_slice(&[40, 160, 40, (a * 255.0).round() as u8]);
            }
        }
        ImageData::rgba8("leaves", size, size, px)
    }

    #[test]
    fn chain_sizes_halve_to_one_texel() {
        let img = ImageData::rgba8("odd", 5, 3, vec![255; 5 * 3 * 4]);
        let chain = box_mip_chain(&img);
        let sizes: Vec<usize> = chain.iter().map(|l| l.len() / 4).collect();
        assert_eq!(sizes, [15, 2, 1]);
        assert!(chain.iter().all(|l| l.iter().all(|&c| c == 255)));
    }

    #[test]
    fn coverage_mips_keep_the_cut_out_and_plain_mips_lose_it() {
        let img = leaves(256);
        let cutoff = 0.5;
        let plain = box_mip_chain(&img);
        let kept = coverage_mip_chain(&img, cutoff, true);
        let nearest = coverage_mip_chain(&img, cutoff, false);
        let c0 = coverage(&plain[0], cutoff, 1.0);
        assert!((0.2..0.5).contains(&c0), "level 0 coverage {c0}");
        for (level, kept) in kept.iter().enumerate().take(5).skip(1) {
            let side = 256 >> level;
            let texels = (side * side) as f32;
            let c = sampled_coverage(kept, side, side, cutoff, 1.0);
            assert!(
                (c - c0).abs() <= 0.05 * c0 + 0.5 / texels,
                "coverage mips, level {level}: {c} vs level 0 {c0}"
            );
            let c = coverage(&nearest[level], cutoff, 1.0);
            assert!(
                (c - c0).abs() <= 0.05 * c0 + 0.5 / texels,
                "coverage mips for nearest texels, level {level}: {c} vs level 0 {c0}"
            );
        }
        let plain4 = coverage(&plain[4], cutoff, 1.0);
        assert!(
            plain4 < 0.5 * c0,
            "plain level 4 coverage {plain4} should fall well below {c0}"
        );
        // Colour is untouched by the alpha scaling.
        assert_eq!(plain[2][0..3], kept[2][0..3]);
    }
}
