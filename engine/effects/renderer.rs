//! The accumulation renderer: a [`LitRenderer`] whose scene, camera and lights are perturbed per
//! sub-frame, and an [`Accumulator`] that averages the sub-frames.

use std::path::Path;

use ash::vk;
use glam::Mat4;

use super::{subframes, with_area_light, AccumSettings, SubFrame};
use crate::error::{Error, Result};
use crate::graph::{Fresh, GraphImageDesc, ImageHandle, RenderGraph};
use crate::passes::accumulate::{AccumOp, Accumulator};
use crate::passes::lit::{LitOptions, LitRenderer, Shaded};
use crate::passes::readback::Readback;
use crate::passes::tonemap::DISPLAY_FORMAT;
use crate::scene::{Camera, CameraShift, Light, Scene};
use crate::vk::Context;

/// Format the buffer is returned into before the display transform (and the float output).
pub const RETURN_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// One sub-frame of an accumulated image, handed out by [`AccumRenderer::next_subframe`] and
/// given to [`AccumRenderer::update`] and [`AccumRenderer::frame`]: sub-frames cannot be skipped,
/// repeated or reordered by an integer mistake, and a camera change restarts the image where the
/// renderer says so.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Subframe {
    image: u64,
    index: u32,
    hold: bool,
}

impl Subframe {
    /// The accumulated image it belongs to (from 0).
    pub fn image(&self) -> u64 {
        self.image
    }

    /// Its index within the image (0 clears the buffer).
    pub fn index(&self) -> u32 {
        self.index
    }

    /// A progressive renderer's converged image shown again (nothing rendered or added).
    pub fn holds(&self) -> bool {
        self.hold
    }
}

/// Renders accumulated images: sub-frame `index` of image `index / N`.
pub struct AccumRenderer {
    lit: LitRenderer,
    acc: Accumulator,
    settings: AccumSettings,
    frames: Vec<SubFrame>,
    base_transforms: Vec<Mat4>,
    base_camera: Camera,
    /// A camera set for the next image (None: unchanged).
    pending_camera: Option<Camera>,
    replaced: Option<Light>,
    target: glam::Vec3,
    focus: f32,
    float: Vec<Readback>,
    float_slot: usize,
    /// The next sub-frame to hand out.
    next_image: u64,
    next_index: u32,
    /// Progressive display: every sub-frame shows the running average, a completed image is
    /// held until the camera changes.
    progressive: bool,
    converged: bool,
    /// The held image was lost (the graph's cache dropped it): restart.
    lost: std::cell::Cell<bool>,
}

impl AccumRenderer {
    /// Uploads `scene` (its first light replaced by the area light, when there is one) and
    /// creates the pipelines; `float_output` keeps a float readback of each returned image.
    pub fn new(
        ctx: &Context,
        scene: Scene,
        frames_in_flight: usize,
        options: LitOptions,
        settings: AccumSettings,
        extent: vk::Extent2D,
        float_output: bool,
    ) -> Result<Self> {
        if options.view == crate::view::ViewMode::ShadowMap {
            return Err(Error::Invalid(
                "the accumulation samples do not accumulate --view shadowmap".into(),
            ));
        }
        let frames = subframes(&settings)?;
        for m in &settings.motions {
            if m.object >= scene.objects.len() {
                return Err(Error::Invalid(format!(
                    "motion of object {} but the scene has {} objects",
                    m.object,
                    scene.objects.len()
                )));
            }
        }
        let replaced = scene.lights.first().copied();
        let target = {
            let (lo, hi) = scene.bounds();
            (lo + hi) * 0.5
        };
        let scene = match &settings.area_light {
            Some(a) => with_area_light(scene, a),
            None => scene,
        };
        let focus = match settings.focus {
            Some(f) => f,
            // Only a lens needs a plane of focus (the autofocus ray cast builds a BVH).
            None if settings.aperture > 0.0 => super::autofocus(&scene),
            None => scene.camera.target_distance(),
        };
        let base_transforms = scene.objects.iter().map(|o| o.transform).collect();
        let base_camera = scene.camera;
        let lit = LitRenderer::with_options(ctx, scene, frames_in_flight, options)?;
        let float = if float_output {
            (0..frames_in_flight.max(1))
                .map(|i| Readback::new(ctx, &format!("float readback {i}"), RETURN_FORMAT, extent))
                .collect::<Result<_>>()?
        } else {
            Vec::new()
        };
        Ok(Self {
            lit,
            acc: Accumulator::with_method(ctx, settings.format, RETURN_FORMAT, settings.method)?,
            settings,
            frames,
            base_transforms,
            base_camera,
            pending_camera: None,
            replaced,
            target,
            focus,
            float,
            float_slot: 0,
            next_image: 0,
            next_index: 0,
            progressive: false,
            converged: false,
            lost: std::cell::Cell::new(false),
        })
    }

    /// Progressive display (interactive use): [`AccumRenderer::frame`] returns the running
    /// average after every sub-frame, a completed image is then held (shown again, nothing
    /// rendered) until [`AccumRenderer::set_camera`] changes the camera, which restarts the image
    /// at once. Off (the default): only completed images are returned, images repeat, and a
    /// camera change takes effect at the next image.
    pub fn set_progressive(&mut self, on: bool) {
        self.progressive = on;
    }

    /// The camera of the images (before the per-sub-frame jitter, lens and motion).
    pub fn camera(&self) -> Camera {
        self.base_camera
    }

    /// Sets the camera: from the next image, or at once (restarting the image) when progressive.
    /// The plane of focus stays where it was.
    pub fn set_camera(&mut self, camera: Camera) {
        self.pending_camera = (camera != self.base_camera).then_some(camera);
    }

    /// The next sub-frame, for this frame's [`AccumRenderer::update`] and
    /// [`AccumRenderer::frame`].
    pub fn next_subframe(&mut self) -> Subframe {
        let n = self.frames.len() as u32;
        if self.lost.replace(false) {
            self.converged = false;
            self.next_index = 0;
        }
        if self.pending_camera.is_some() && (self.progressive || self.next_index == 0) {
            if let Some(c) = self.pending_camera.take() {
                self.base_camera = c;
            }
            if self.next_index != 0 {
                self.next_image += 1;
            }
            self.next_index = 0;
            self.converged = false;
        }
        if self.progressive && self.converged {
            return Subframe {
                image: self.next_image - 1,
                index: n - 1,
                hold: true,
            };
        }
        let sf = Subframe {
            image: self.next_image,
            index: self.next_index,
            hold: false,
        };
        self.next_index += 1;
        if self.next_index == n {
            self.next_index = 0;
            self.next_image += 1;
            self.converged = self.progressive;
        }
        sf
    }

    /// Sub-frames per accumulated image.
    pub fn samples(&self) -> u32 {
        self.frames.len() as u32
    }

    /// The sub-frames of one image.
    pub fn subframes(&self) -> &[SubFrame] {
        &self.frames
    }

    /// The settings.
    pub fn settings(&self) -> &AccumSettings {
        &self.settings
    }

    /// The renderer (its scene as of the last update).
    pub fn lit(&self) -> &LitRenderer {
        &self.lit
    }

    /// The plane of focus in use.
    pub fn focus(&self) -> f32 {
        self.focus
    }

    /// Poses the scene for sub-frame `index` and writes the uniforms of `slot`.
    pub fn update(&mut self, slot: usize, extent: vk::Extent2D, sub: Subframe) -> Result<()> {
        if sub.hold {
            return Ok(());
        }
        let index = sub.index as usize;
        let sf = self.frames[index];
        let scene = &mut self.lit.scene;
        for (o, base) in scene.objects.iter_mut().zip(&self.base_transforms) {
            o.transform = *base;
        }
        scene.camera = self.base_camera;
        if self.settings.motion_blur {
            for m in &self.settings.motions {
                scene.objects[m.object].transform = m.at(self.base_transforms[m.object], sf.time);
            }
            let d = self.settings.camera_motion * sf.time;
            scene.camera.eye += d;
            scene.camera.target += d;
        }
        if let Some(area) = &self.settings.area_light {
            scene.lights[0] = area.sample_light(sf.light, self.replaced.as_ref(), self.target);
        }
        let shift = CameraShift {
            pixel: sf.pixel,
            lens: sf.lens,
            focus: self.focus,
        };
        if self.is_last(index) {
            self.float_slot = slot;
        }
        self.lit.update_shifted(slot, extent, &shift)
    }

    fn is_last(&self, index: usize) -> bool {
        index == self.frames.len() - 1
    }

    /// Declares sub-frame `index`: shading, the add into the buffer, and after the image's last
    /// sub-frame the return (scale 1) and the display transform, whose image it returns.
    pub fn frame<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        sub: Subframe,
    ) -> Result<Option<ImageHandle>> {
        let held = GraphImageDesc::d2(RETURN_FORMAT, extent.width, extent.height);
        let held_usage = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::SAMPLED;
        if sub.hold {
            let (image, fresh) = g.cached_image("accumulated image", held, held_usage);
            if fresh == Fresh::Yes {
                self.lost.set(true);
                return Ok(None);
            }
            return Ok(Some(self.lit.display(g, image, extent)));
        }
        let i = sub.index as usize;
        let index = i;
        let hdr = match self.lit.shaded(g, slot, extent)? {
            Shaded::Hdr(h) => h,
            Shaded::Display(_) => {
                return Err(Error::Invalid(
                    "the accumulation samples do not accumulate --view shadowmap".into(),
                ))
            }
        };
        let add = AccumOp::Add {
            source: hdr,
            weight: self.frames[i].weight,
        };
        let ops: &[AccumOp] = if i == 0 {
            &[AccumOp::Clear([0.0; 4]), add]
        } else {
            &[add]
        };
        let (buffer, fresh) = self.acc.apply(g, "accumulation buffer", extent, ops);
        if fresh == Fresh::Yes && i != 0 {
            return Err(Error::Invalid(format!(
                "the accumulation buffer restarted at sub-frame {i} (resized, or not written last frame)"
            )));
        }
        let last = self.is_last(index);
        if !last && !self.progressive {
            return Ok(None);
        }
        // The running average: the weights so far sum to W, so 1/W scales it to an image
        // (exactly 1 for the completed image, whose weights sum to one).
        let so_far: f32 = self.frames[..=i].iter().map(|f| f.weight).sum();
        let scale = if last {
            1.0
        } else {
            1.0 / so_far.max(f32::MIN_POSITIVE)
        };
        let out = self.acc.return_scaled(
            g,
            buffer,
            GraphImageDesc::d2(RETURN_FORMAT, extent.width, extent.height),
            scale,
        );
        if last && self.progressive {
            // Keep the completed image for the frames that hold it.
            let (keep, _) = g.cached_image("accumulated image", held, held_usage);
            let mut p = g.add_pass("keep accumulated image", crate::graph::PassKind::Transfer);
            p.read(out, crate::vk::Access::TransferSrc);
            let keep = p.write_discard(keep, crate::vk::Access::TransferDst);
            p.record(move |ctx| {
                let (src, dst) = (ctx.image(out)?, ctx.image(keep)?);
                ctx.cmd.copy_image(src, dst, [0, 0]);
                Ok(())
            });
        }
        if let Some(r) = self.float.get(slot % self.float.len().max(1)) {
            r.add(g, out);
        }
        let display = self.lit.display(g, out, extent);
        debug_assert!(DISPLAY_FORMAT != RETURN_FORMAT);
        Ok(Some(display))
    }

    /// The last returned image as linear RGBA f32 rows (top first), when float output is on and
    /// an image has completed.
    pub fn float_image(&self) -> Result<Option<Vec<f32>>> {
        match self.float.get(self.float_slot) {
            Some(r) => Ok(Some(r.rgba_f32()?)),
            None => Ok(None),
        }
    }
}

/// Writes `rgba` (height × width × 4 f32, rows top first) as a NumPy `.npy` file (version 1.0,
/// little-endian float32, C order, shape (height, width, 4)).
pub fn write_npy(path: &Path, width: u32, height: u32, rgba: &[f32]) -> Result<()> {
    if rgba.len() != (width as usize) * (height as usize) * 4 {
        return Err(Error::Invalid(format!(
            "write_npy: {} floats for a {width}x{height} RGBA image",
            rgba.len()
        )));
    }
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({height}, {width}, 4), }}");
    // Magic (6) + version (2) + header length (2) + header + newline, padded to 64 bytes.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + rgba.len() * 4);
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in rgba {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    crate::error::write_atomic(path, &bytes)
}

/// Writes `rgba` (height × width × 4 f32, rows top first) as an OpenEXR image (RGBA, 32-bit
/// float), atomically.
pub fn write_exr(path: &Path, width: u32, height: u32, rgba: &[f32]) -> Result<()> {
    let img = image::Rgba32FImage::from_raw(width, height, rgba.to_vec()).ok_or_else(|| {
        Error::Invalid(format!(
            "write_exr: {} floats for a {width}x{height} RGBA image",
            rgba.len()
        ))
    })?;
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgba32F(img)
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::OpenExr)
        .map_err(|source| Error::Image {
            path: path.display().to_string(),
            source,
        })?;
    crate::error::write_atomic(path, &bytes)
}

/// Writes a linear float image by `path`'s extension: `.exr` as OpenEXR ([`write_exr`]),
/// anything else as `.npy` ([`write_npy`]).
pub fn write_float_image(path: &Path, width: u32, height: u32, rgba: &[f32]) -> Result<()> {
    let exr = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if exr {
        write_exr(path, width, height, rgba)
    } else {
        write_npy(path, width, height, rgba)
    }
}

/// Reads a `.npy` written by [`write_npy`]: (width, height, RGBA f32).
pub fn read_npy(path: &Path) -> Result<(u32, u32, Vec<f32>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let bad = || Error::Invalid(format!("{}: not a float32 RGBA .npy", path.display()));
    if bytes.len() < 10 || &bytes[..8] != b"\x93NUMPY\x01\x00" {
        return Err(bad());
    }
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(bytes.get(10..10 + hlen).ok_or_else(bad)?).map_err(|_| bad())?;
    if !header.contains("'<f4'") {
        return Err(bad());
    }
    let shape = header
        .split("'shape': (")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or_else(bad)?;
    let dims: Vec<u32> = shape
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().map_err(|_| bad()))
        .collect::<Result<_>>()?;
    let [h, w, 4] = dims[..] else {
        return Err(bad());
    };
    let data: Vec<f32> = bytes[10 + hlen..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if data.len() != (w * h * 4) as usize {
        return Err(bad());
    }
    Ok((w, h, data))
}

/// Renders one accumulated image of `scene` at `extent` and returns it as linear RGBA f32
/// (rows top first), for tests and tools. Uses its own frame ring and graph state.
pub fn render_accumulated(
    ctx: &Context,
    scene: Scene,
    extent: vk::Extent2D,
    options: LitOptions,
    settings: AccumSettings,
) -> Result<Vec<f32>> {
    let fif = 2;
    let mut r = AccumRenderer::new(ctx, scene, fif, options, settings, extent, true)?;
    let mut driver = crate::frame::FrameDriver::with_timed_passes(ctx, fif, 8)?;
    for _ in 0..r.samples() {
        let sub = r.next_subframe();
        driver.frame(|frame, g| {
            r.update(frame.slot, extent, sub)?;
            r.frame(g, frame.slot, extent, sub).map(|_| ())
        })?;
    }
    driver.finish()?;
    r.float_image()?
        .ok_or_else(|| Error::Invalid("no accumulated image".into()))
}
