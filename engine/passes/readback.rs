//! Copies an image into a host-visible buffer at the end of the frame, and turns the bytes into a
//! PNG once the frame has completed. The buffer is imported, so the graph orders the copy after
//! the image's last write and leaves the buffer in `HostRead`.

use std::path::Path;

use ash::vk;

use crate::error::{Error, Result};
use crate::graph::{ImageHandle, PassKind, RenderGraph};
use crate::vk::{Access, Buffer, BufferDesc, Context, MemoryLocation};

pub use crate::vk::texel_size;

/// A host-visible buffer sized for one image.
pub struct Readback {
    buffer: Buffer,
    format: vk::Format,
    extent: vk::Extent2D,
}

impl Readback {
    /// A buffer for an image of `format` and `extent`.
    pub fn new(ctx: &Context, name: &str, format: vk::Format, extent: vk::Extent2D) -> Result<Self> {
        let texel =
            texel_size(format).ok_or_else(|| Error::Unsupported(format!("readback of {format:?}")))?;
        let buffer = ctx.create_buffer(&BufferDesc {
            name: name.to_string(),
            size: extent.width as u64 * extent.height as u64 * texel as u64,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        })?;
        Ok(Self {
            buffer,
            format,
            extent,
        })
    }

    /// Declares the copy of `image` (layer 0, mip 0) into this buffer; the buffer is a root.
    pub fn add<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, image: ImageHandle) {
        // The previous use of this buffer was the copy of an earlier frame, read by the host since.
        let buf = g.import_buffer("readback", &self.buffer, None);
        let mut p = g.add_pass("readback", PassKind::Transfer);
        p.read(image, Access::TransferSrc);
        let buf = p.write_buffer_discard(buf, Access::TransferDst);
        let (format, extent, dst) = (self.format, self.extent, &self.buffer);
        p.record(move |ctx| {
            let img = ctx.image(image)?;
            if img.format() != format || img.extent() != extent {
                return Err(Error::Invalid(format!(
                    "readback sized for {format:?} {}x{}, image is {:?} {}x{}",
                    extent.width,
                    extent.height,
                    img.format(),
                    img.extent().width,
                    img.extent().height
                )));
            }
            ctx.cmd.copy_image_to_buffer(img.raw(), format, extent, 0, dst);
            Ok(())
        });
        g.export_buffer(buf, Access::HostRead);
    }

    /// The bytes, as copied. Valid once the frame that copied them has completed.
    pub fn bytes(&self) -> Result<&[u8]> {
        self.buffer
            .mapped()
            .ok_or_else(|| Error::Invalid("readback buffer is not host-visible".into()))
    }

    /// Image size.
    pub fn extent(&self) -> vk::Extent2D {
        self.extent
    }

    /// Format.
    pub fn format(&self) -> vk::Format {
        self.format
    }

    /// The image as f32 RGBA (RGBA32F, RGBA16F and RGBA16_UNORM; 8-bit formats as unorm).
    pub fn rgba_f32(&self) -> Result<Vec<f32>> {
        let b = self.bytes()?;
        Ok(match self.format {
            vk::Format::R32G32B32A32_SFLOAT => b
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
            vk::Format::R16G16B16A16_SFLOAT => b
                .chunks_exact(2)
                .map(|c| half_to_f32(u16::from_le_bytes([c[0], c[1]])))
                .collect(),
            vk::Format::R16G16B16A16_UNORM => b
                .chunks_exact(2)
                .map(|c| u16::from_le_bytes([c[0], c[1]]) as f32 / 65535.0)
                .collect(),
            vk::Format::R8G8B8A8_UNORM | vk::Format::R8G8B8A8_SRGB => {
                b.iter().map(|&x| x as f32 / 255.0).collect()
            }
            vk::Format::B8G8R8A8_UNORM | vk::Format::B8G8R8A8_SRGB => b
                .chunks_exact(4)
                .flat_map(|p| [p[2], p[1], p[0], p[3]].map(|x| x as f32 / 255.0))
                .collect(),
            f => return Err(Error::Unsupported(format!("float readback of {f:?}"))),
        })
    }

    /// Writes the image as an 8-bit RGBA PNG (8-bit formats only; BGRA is swizzled).
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let rgba = self.rgba8()?;
        save_png(path, self.extent.width, self.extent.height, rgba)
    }

    /// The image as RGBA8 bytes (8-bit formats only).
    pub fn rgba8(&self) -> Result<Vec<u8>> {
        let bytes = self.bytes()?;
        match self.format {
            vk::Format::R8G8B8A8_UNORM | vk::Format::R8G8B8A8_SRGB => Ok(bytes.to_vec()),
            vk::Format::B8G8R8A8_UNORM | vk::Format::B8G8R8A8_SRGB => Ok(bytes
                .chunks_exact(4)
                .flat_map(|p| [p[2], p[1], p[0], p[3]])
                .collect()),
            f => Err(Error::Unsupported(format!("PNG output of {f:?}"))),
        }
    }
}

/// Writes RGBA8 pixels as a PNG, creating the parent folder; atomically (encoded in memory,
/// then [`crate::error::write_atomic`]).
pub fn save_png(path: &Path, width: u32, height: u32, rgba: Vec<u8>) -> Result<()> {
    let img = image::RgbaImage::from_raw(width, height, rgba)
        .ok_or_else(|| Error::Invalid(format!("{width}x{height} does not match the pixel data")))?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|source| Error::Image {
            path: path.display().to_string(),
            source,
        })?;
    crate::error::write_atomic(path, &bytes)
}

/// IEEE 754 binary16 to f32.
pub fn half_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let frac = (h & 0x3ff) as f32;
    match exp {
        0 => sign * frac * 2f32.powi(-24),
        31 => {
            if frac == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        e => sign * (1.0 + frac / 1024.0) * 2f32.powi(e - 15),
    }
}
