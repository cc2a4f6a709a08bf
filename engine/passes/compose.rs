//! Composition: one view's image placed into a rectangle of another's, scaled to fit it, as a
//! pass like any other (minimaps, picture-in-picture, split screen). The destination keeps its
//! pixels outside the rectangle. At the source's own size the pass is a copy (exactly the
//! source's pixels) when the formats match, a nearest-filtered blit when they differ only in
//! encoding; scaled, a linear blit (an sRGB source is decoded, an sRGB destination encoded).
#![forbid(unsafe_code)]

use ash::vk;

use crate::error::{Error, Result};
use crate::graph::{ImageHandle, PassKind, RenderGraph};
use crate::vk::Access;

/// A rectangle of an image, in pixels from its top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    /// Left edge.
    pub x: u32,
    /// Top edge.
    pub y: u32,
    /// Width (at least 1).
    pub width: u32,
    /// Height (at least 1).
    pub height: u32,
}

impl Rect {
    /// The rectangle of `size` whose top-right corner is `margin` pixels in from `extent`'s (a
    /// minimap's place).
    pub fn top_right(extent: vk::Extent2D, size: vk::Extent2D, margin: u32) -> Rect {
        Rect {
            x: extent.width.saturating_sub(size.width + margin),
            y: margin,
            width: size.width,
            height: size.height,
        }
    }

    /// Half `extent` side by side: the left (`0`) or right (`1`) half (split screen).
    pub fn half(extent: vk::Extent2D, side: u32) -> Rect {
        let w = extent.width / 2;
        Rect {
            x: if side == 0 { 0 } else { w },
            y: 0,
            width: if side == 0 { w } else { extent.width - w },
            height: extent.height,
        }
    }
}

/// Places `source` (of `source_extent`) into `rect` of `target` (of `target_extent`), scaled to
/// the rectangle; returns the written target. Both are colour images of one mip and layer whose
/// formats support blits (the display and HDR formats do). A rectangle that is empty or
/// reaches outside the target, or a source placed into itself, is an error naming it.
pub fn place<'a>(
    g: &mut RenderGraph<'_, 'a>,
    source: ImageHandle,
    source_extent: vk::Extent2D,
    target: ImageHandle,
    target_extent: vk::Extent2D,
    rect: Rect,
) -> Result<ImageHandle> {
    if rect.width == 0 || rect.height == 0 {
        return Err(Error::Invalid(format!("compose: empty rectangle {rect:?}")));
    }
    let (x1, y1) = (
        rect.x as u64 + rect.width as u64,
        rect.y as u64 + rect.height as u64,
    );
    if x1 > target_extent.width as u64 || y1 > target_extent.height as u64 {
        return Err(Error::Invalid(format!(
            "compose: rectangle {rect:?} reaches outside the {}x{} target",
            target_extent.width, target_extent.height
        )));
    }
    if source_extent.width == 0 || source_extent.height == 0 {
        return Err(Error::Invalid("compose: the source image is empty".into()));
    }
    if source.same_resource(target) {
        return Err(Error::Invalid(
            "compose: an image cannot be placed into itself".into(),
        ));
    }
    let mut p = g.add_pass("compose", PassKind::Transfer);
    p.read(source, Access::TransferSrc);
    // The target keeps its pixels outside the rectangle.
    let out = p.write(target, Access::TransferDst);
    let one_to_one = rect.width == source_extent.width && rect.height == source_extent.height;
    p.record(move |ctx| {
        let (src, dst) = (ctx.image(source)?, ctx.image(out)?);
        if one_to_one && src.format() == dst.format() {
            ctx.cmd.copy_image(src, dst, [rect.x as i32, rect.y as i32]);
            return Ok(());
        }
        let filter = if one_to_one {
            vk::Filter::NEAREST
        } else {
            vk::Filter::LINEAR
        };
        ctx.cmd.blit_image(
            src.raw(),
            [0, 0, source_extent.width as i32, source_extent.height as i32],
            dst.raw(),
            [rect.x as i32, rect.y as i32, x1 as i32, y1 as i32],
            filter,
        );
        Ok(())
    });
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangles_for_a_minimap_and_a_split_screen() {
        let e = vk::Extent2D {
            width: 641,
            height: 360,
        };
        let s = vk::Extent2D {
            width: 160,
            height: 90,
        };
        assert_eq!(
            Rect::top_right(e, s, 8),
            Rect {
                x: 473,
                y: 8,
                width: 160,
                height: 90
            }
        );
        let (l, r) = (Rect::half(e, 0), Rect::half(e, 1));
        assert_eq!((l.x, l.width, r.x, r.width), (0, 320, 320, 321));
    }
}
