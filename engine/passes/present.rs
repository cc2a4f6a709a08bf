//! Output to an image the engine does not own (a swapchain image, another renderer's target):
//! the display image is blitted into it, scaled to fit with its aspect ratio kept and the
//! uncovered bars cleared to black. At equal sizes the blit is 1:1 (nearest), so the target holds
//! exactly the display image's pixels; at equal sizes and formats it is a copy, and where the
//! graph can forward the display image onto the target (a transient display image, a target not
//! used before, with the usage the display's passes need) there is no copy at all: the passes
//! render into the target.
#![forbid(unsafe_code)]

use ash::vk;

use crate::graph::{ImageHandle, PassKind, RenderGraph};
use crate::vk::Access;

/// What the blit reads and writes.
#[derive(Debug, Clone, Copy)]
pub struct Inputs {
    /// The finished image (e.g. [`crate::passes::tonemap::DISPLAY_FORMAT`]).
    pub display: ImageHandle,
    /// Its size.
    pub display_extent: vk::Extent2D,
    /// The target (imported; its contents are discarded).
    pub target: ImageHandle,
    /// The target's size.
    pub target_extent: vk::Extent2D,
}

/// The rectangle `[x0, y0, x1, y1]` of a `target`-sized image that shows a `source`-sized image
/// scaled to fit, centred, with its aspect ratio kept.
pub fn fit_rect(source: vk::Extent2D, target: vk::Extent2D) -> [i32; 4] {
    let (sw, sh) = (source.width.max(1) as u64, source.height.max(1) as u64);
    let (tw, th) = (target.width as u64, target.height as u64);
    // The largest scale at which both sides fit, in integers: w = tw or h = th.
    let (w, h) = if tw * sh <= th * sw {
        (tw, (tw * sh + sw / 2) / sw)
    } else {
        ((th * sw + sh / 2) / sh, th)
    };
    let (w, h) = (w.clamp(1, tw.max(1)), h.clamp(1, th.max(1)));
    let x0 = (tw - w) / 2;
    let y0 = (th - h) / 2;
    [x0 as i32, y0 as i32, (x0 + w) as i32, (y0 + h) as i32]
}

/// Forwards the display image onto the target where it can ([`RenderGraph::forward_to`]: the
/// returned handle is then the display's), else declares the copy or blit (and, when the display
/// does not cover the target, a clear of the bars first); returns the written target, ready for
/// [`RenderGraph::present`] or a readback.
pub fn add<'a>(g: &mut RenderGraph<'_, 'a>, i: Inputs) -> ImageHandle {
    let rect = fit_rect(i.display_extent, i.target_extent);
    let covers = rect == [0, 0, i.target_extent.width as i32, i.target_extent.height as i32];
    // Same size and format, and the target not used yet: the passes render into it directly.
    if i.display_extent == i.target_extent && g.forward_to(i.display, i.target) {
        return i.display;
    }
    let mut target = i.target;
    if !covers {
        let mut p = g.add_pass("letterbox", PassKind::Transfer);
        target = p.write_discard(target, Access::TransferDst);
        p.record(move |ctx| {
            let img = ctx.image(target)?.raw();
            ctx.cmd.clear_color_image(img, [0.0, 0.0, 0.0, 1.0]);
            Ok(())
        });
    }
    let mut p = g.add_pass("present blit", PassKind::Transfer);
    p.read(i.display, Access::TransferSrc);
    let out = if covers {
        p.write_discard(target, Access::TransferDst)
    } else {
        p.write(target, Access::TransferDst)
    };
    let (display, extent) = (i.display, i.display_extent);
    let same_size = covers && i.display_extent == i.target_extent;
    p.record(move |ctx| {
        let (src, dst) = (ctx.image(display)?, ctx.image(out)?);
        if same_size && src.format() == dst.format() {
            // 1:1 in the same format: a copy (a blit converts through the sampler, several times
            // the cost on a CPU rasteriser).
            ctx.cmd.copy_image(src, dst, [0, 0]);
            return Ok(());
        }
        let (src, dst) = (src.raw(), dst.raw());
        let filter = if same_size {
            vk::Filter::NEAREST
        } else {
            vk::Filter::LINEAR
        };
        ctx.cmd.blit_image(
            src,
            [0, 0, extent.width as i32, extent.height as i32],
            dst,
            rect,
            filter,
        );
        Ok(())
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(width: u32, height: u32) -> vk::Extent2D {
        vk::Extent2D { width, height }
    }

    #[test]
    fn fit_rect_keeps_the_aspect_and_centres() {
        assert_eq!(fit_rect(e(1280, 720), e(1280, 720)), [0, 0, 1280, 720]);
        // Wider window: bars left and right.
        assert_eq!(fit_rect(e(1280, 720), e(1600, 720)), [160, 0, 1440, 720]);
        // Taller window: bars top and bottom.
        assert_eq!(fit_rect(e(1280, 720), e(640, 720)), [0, 180, 640, 540]);
        // Tiny windows never give an empty rectangle.
        let r = fit_rect(e(1280, 720), e(1, 1));
        assert!(r[2] > r[0] && r[3] > r[1]);
    }
}
