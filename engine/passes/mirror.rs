//! The passes that show reflections: the static environment cube (and the sky drawn from it),
//! the sky inside a probe's capture, sphere maps generated from a probe's cube, and the mirror
//! pass, which draws each perfect mirror with r = 2 (v·n) n − v looked up in its probe's cube
//! (optionally box-projected) or its sphere map. Captures (`super::cube_capture`) use the sky
//! and mirror draws; `super::reflect` puts captures and these passes together.

use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3};

use super::tonemap::DISPLAY_FORMAT;
use crate::error::{Error, Result};
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::{GpuScene, ImageData, Scene};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders::{self, ShaderModule};
use crate::view::{texel_direction, FrameUniforms, Lookup, Probe, ReflectionSettings, ViewMode, HDR_FORMAT};
use crate::vk::{
    reflected_bindings, Access, Binding, BindingKind, Blend, Buffer, Context, Descriptor,
    GraphicsPipelineDesc, Image, Pipeline, Sampler, SamplerDesc,
};

/// IEEE 754 half from f32, rounding to nearest (even), with overflow to infinity.
pub fn f32_to_f16(x: f32) -> u16 {
    let b = x.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32;
    let man = b & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = 1u32 << (shift - 1);
        let rounded = (m + half - 1 + ((m >> shift) & 1)) >> shift;
        return sign | rounded as u16;
    }
    let rounded = man + 0xfff + ((man >> 13) & 1);
    if rounded & 0x80_0000 != 0 {
        let e = e + 1;
        if e >= 0x1f {
            return sign | 0x7c00;
        }
        return sign | ((e as u16) << 10);
    }
    sign | ((e as u16) << 10) | (rounded >> 13) as u16
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A static environment cube (RGBA16F, with mips), sampled by mirrors where nothing was
/// captured, drawn as the sky, and filtered into light by [`super::ibl`]. Clones share the cube.
#[derive(Clone)]
pub struct Environment {
    image: Arc<Image>,
}

impl Environment {
    /// Every texel of six `size`² faces from `f(direction)` (linear radiance).
    pub fn from_fn(ctx: &Context, name: &str, size: u32, f: impl Fn(Vec3) -> Vec3) -> Result<Self> {
        if size == 0 || size > 4096 {
            return Err(Error::Invalid(format!(
                "environment `{name}`: face size {size} not in 1..=4096"
            )));
        }
        // Half floats hold radiance up to 65504: brighter texels (an HDR file's sun) are clamped
        // there, with a warning; a NaN, infinite or negative radiance is an error.
        const HALF_MAX: f32 = 65504.0;
        let mut clamped = 0usize;
        let mut bad = None;
        let faces: [Vec<u8>; 6] = std::array::from_fn(|face| {
            let mut bytes = Vec::with_capacity((size * size * 8) as usize);
            for y in 0..size {
                for x in 0..size {
                    let c = f(texel_direction(face, x, y, size));
                    if !c.is_finite() || c.min_element() < 0.0 {
                        bad.get_or_insert((face, x, y, c));
                    }
                    if c.max_element() > HALF_MAX {
                        clamped += 1;
                    }
                    let c = c.clamp(Vec3::ZERO, Vec3::splat(HALF_MAX));
                    for v in [c.x, c.y, c.z, 1.0] {
                        bytes.extend_from_slice(&f32_to_f16(v).to_le_bytes());
                    }
                }
            }
            bytes
        });
        if let Some((face, x, y, c)) = bad {
            return Err(Error::Invalid(format!(
                "environment `{name}`: radiance {c} at texel ({x}, {y}) of face {face}; it must be finite and non-negative"
            )));
        }
        if clamped > 0 {
            log::warn!(
                "environment `{name}`: {clamped} texel(s) brighter than {HALF_MAX} (the half-float cube's largest value) clamped to it; their light is lower than the file's"
            );
        }
        Ok(Self {
            image: Arc::new(ctx.upload_cube(name, size, vk::Format::R16G16B16A16_SFLOAT, &faces, true)?),
        })
    }

    /// Six square sRGB faces in the order +X, −X, +Y, −Y, +Z, −Z (the Vulkan face order; in each,
    /// s grows to the right and t downward as in the specification's face table).
    pub fn from_faces(ctx: &Context, faces: &[ImageData; 6]) -> Result<Self> {
        let n = faces[0].width;
        for (i, f) in faces.iter().enumerate() {
            if f.width != n || f.height != n || f.rgba8.len() != (n * n * 4) as usize {
                return Err(Error::Invalid(format!(
                    "environment face {i} (`{}`) is {}x{}; all six faces must be square and equal ({n}x{n})",
                    f.name, f.width, f.height
                )));
            }
        }
        Self::from_fn(ctx, "environment faces", n, |d| {
            let (face, s, t) = crate::scene::cube::face_st(d);
            sample_rgba8(&faces[face], s, t)
        })
    }

    /// An equirectangular (longitude–latitude) sRGB image, width = 2 × height, converted to a
    /// cube of `size`² faces: longitude φ = atan2(d.x, −d.z) across, latitude from +Y down.
    pub fn from_equirect(ctx: &Context, image: &ImageData, size: u32) -> Result<Self> {
        if image.width != 2 * image.height || image.height == 0 {
            return Err(Error::Invalid(format!(
                "equirectangular environment `{}` is {}x{}; it must be twice as wide as high",
                image.name, image.width, image.height
            )));
        }
        Self::from_fn(ctx, &image.name, size, |d| {
            let u = 0.5 + d.x.atan2(-d.z) / std::f32::consts::TAU;
            let v = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
            sample_rgba8(image, u, v)
        })
    }

    /// A linear equirectangular (longitude–latitude) image of `rgb` f32 triples, rows top first,
    /// converted to a cube of `size`² faces with bilinear filtering (see [`equirect_radiance`]
    /// for the mapping), each radiance times `intensity`.
    pub fn from_equirect_linear(
        ctx: &Context,
        image: &LinearImage,
        size: u32,
        intensity: f32,
    ) -> Result<Self> {
        image.check()?;
        Self::from_fn(ctx, &image.name, size, |d| {
            equirect_radiance(image, d) * intensity
        })
    }

    /// The default sky: a zenith-to-horizon gradient over a dim ground, matching the forward
    /// pass's clear colour at the horizon.
    pub fn sky(ctx: &Context) -> Result<Self> {
        Self::sky_scaled(ctx, 1.0)
    }

    /// The default sky with its radiance times `intensity`.
    pub fn sky_scaled(ctx: &Context, intensity: f32) -> Result<Self> {
        Self::from_fn(ctx, "sky", 64, |d| sky_color(d) * intensity)
    }

    /// An environment of a cube made elsewhere (an RGBA16F cube-compatible image with mips,
    /// left in the fragment-sampled state).
    pub(crate) fn from_image(image: Image) -> Self {
        Self {
            image: Arc::new(image),
        }
    }

    /// The cube.
    pub fn image(&self) -> &Image {
        &self.image
    }
}

/// A linear-radiance image (an HDR file's pixels): `rgb` holds width × height triples, rows top
/// first.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearImage {
    /// Where it came from (for messages).
    pub name: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGB, width × height × 3.
    pub rgb: Vec<f32>,
}

impl LinearImage {
    /// Reads a Radiance `.hdr` (RGBE) or OpenEXR `.exr` file (through `image`).
    pub fn open(path: &std::path::Path) -> Result<Self> {
        let img = image::open(path)
            .map_err(|e| Error::Invalid(format!("{}: cannot read image: {e}", path.display())))?
            .into_rgb32f();
        Ok(Self {
            name: path.display().to_string(),
            width: img.width(),
            height: img.height(),
            rgb: img.into_raw(),
        })
    }

    /// The linear radiance of an sRGB image (its RGB; alpha is dropped).
    pub fn from_srgb8(image: &ImageData) -> Self {
        Self {
            name: image.name.clone(),
            width: image.width,
            height: image.height,
            rgb: image
                .rgba8
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .map(|c| srgb_to_linear(c as f32 / 255.0))
                .collect(),
        }
    }

    /// An equirectangular image must be twice as wide as high, hold every pixel, and hold no
    /// NaN, infinite or negative value.
    pub fn check(&self) -> Result<()> {
        if self.height == 0 || self.width != 2 * self.height {
            return Err(Error::Invalid(format!(
                "equirectangular environment `{}` is {}x{}; it must be twice as wide as high",
                self.name, self.width, self.height
            )));
        }
        if self.rgb.len() != (self.width as usize) * (self.height as usize) * 3 {
            return Err(Error::Invalid(format!(
                "environment `{}`: {} values for {}x{} RGB pixels",
                self.name,
                self.rgb.len(),
                self.width,
                self.height
            )));
        }
        if let Some(i) = self.rgb.iter().position(|v| !v.is_finite() || *v < 0.0) {
            let p = i / 3;
            return Err(Error::Invalid(format!(
                "environment `{}`: pixel ({}, {}) holds {} (radiance must be finite and non-negative)",
                self.name,
                p % self.width as usize,
                p / self.width as usize,
                self.rgb[i]
            )));
        }
        Ok(())
    }

    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let w = self.width as i64;
        let x = x.rem_euclid(w) as usize;
        let y = y.clamp(0, self.height as i64 - 1) as usize;
        let i = (y * self.width as usize + x) * 3;
        Vec3::new(self.rgb[i], self.rgb[i + 1], self.rgb[i + 2])
    }
}

/// The radiance of an equirectangular image along world direction `d` (+Y up), bilinear,
/// wrapping around in longitude and clamped at the poles: u = 0.5 + atan2(d.x, −d.z) / 2π,
/// v = acos(d.y) / π, pixel row 0 at the top (+Y), the image centre looking toward −Z.
pub fn equirect_radiance(image: &LinearImage, d: Vec3) -> Vec3 {
    let d = d.normalize_or(Vec3::Y);
    let u = 0.5 + d.x.atan2(-d.z) / std::f32::consts::TAU;
    let v = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
    let x = u * image.width as f32 - 0.5;
    let y = v * image.height as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let top = image.texel(x0, y0).lerp(image.texel(x0 + 1, y0), fx);
    let bottom = image.texel(x0, y0 + 1).lerp(image.texel(x0 + 1, y0 + 1), fx);
    top.lerp(bottom, fy)
}

/// The default sky's radiance along `d`.
pub fn sky_color(d: Vec3) -> Vec3 {
    let horizon = Vec3::new(0.45, 0.55, 0.7);
    let zenith = Vec3::new(0.18, 0.32, 0.62);
    let ground = Vec3::new(0.22, 0.2, 0.18);
    let y = d.normalize_or(Vec3::Y).y;
    if y >= 0.0 {
        horizon.lerp(zenith, y.sqrt())
    } else {
        horizon.lerp(ground, (-y).sqrt().min(1.0))
    }
}

/// Bilinear-free nearest sample of an sRGB image at (u, v) ∈ [0, 1]², as linear colour.
fn sample_rgba8(img: &ImageData, u: f32, v: f32) -> Vec3 {
    let x = ((u * img.width as f32) as i64).clamp(0, img.width as i64 - 1) as usize;
    let y = ((v * img.height as f32) as i64).clamp(0, img.height as i64 - 1) as usize;
    let i = (y * img.width as usize + x) * 4;
    let c = |k: usize| srgb_to_linear(img.rgba8[i + k] as f32 / 255.0);
    Vec3::new(c(0), c(1), c(2))
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct MirrorPush {
    model: [[f32; 4]; 4],
    material: u32,
    handedness: f32,
    face: u32,
    /// Exposure of the fused display transform (the `DISPLAY` variant).
    exposure: f32,
    probe: [f32; 4],
    box_min: [f32; 4],
    box_max: [f32; 4],
}

assert_glsl_layout!(shaders::MIRROR_FRAG.structs, "Push" => MirrorPush {
    model,
    material,
    handedness,
    face,
    exposure,
    probe: "probe_pos",
    box_min,
    box_max,
});
// The mirror pipelines' vertex shaders read the forward pass's block, a prefix of this one.
assert_glsl_layout!(
    [
        shaders::FORWARD_VERT.structs,
        shaders::FORWARD_VERT_CAPTURE.structs,
        shaders::FORWARD_VERT_CAPTURE_LAYERED.structs,
    ],
    "Push" => MirrorPush { model, material, handedness, face, exposure } beyond { probe, box_min, box_max }
);

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct SkyPush {
    inv_view_proj: [[f32; 4]; 4],
    params: [f32; 4],
}

assert_glsl_layout!(
    [
        shaders::SKY_VERT.structs,
        shaders::SKY_VERT_LAYERED.structs,
        shaders::SKY_VERT_FAR.structs,
        shaders::SKY_FRAG.structs
    ],
    "Push" => SkyPush { inv_view_proj, params }
);

/// A binding of the mirror shader by its GLSL name, from the SPIR-V reflection (checked at
/// compile time).
const fn mirror_binding(name: &str) -> u32 {
    match shaders::MIRROR_FRAG.binding(name) {
        Some(b) => b.binding,
        None => panic!("mirror.frag declares no such binding"),
    }
}

const MIRROR_FRAME: u32 = mirror_binding("Frame");
const MIRROR_MATERIALS: u32 = mirror_binding("Materials");
const MIRROR_PROBE: u32 = mirror_binding("probe");
const MIRROR_SPHERE_MAP: u32 = mirror_binding("sphere_map");

/// The environment and the sky, sphere-map and mirror pipelines of one scene's reflections.
pub struct MirrorPasses {
    settings: ReflectionSettings,
    view: ViewMode,
    mirror: Arc<Pipeline>,
    pub(super) mirror_capture: Arc<Pipeline>,
    sky: Arc<Pipeline>,
    /// The sky drawn after the geometry, where the depth is still at the far plane.
    sky_far: Arc<Pipeline>,
    /// Display variants (lit view): the last passes of a frame with the display transform fused.
    sky_far_display: Option<Arc<Pipeline>>,
    mirror_display: Option<Arc<Pipeline>>,
    pub(super) sky_capture: Arc<Pipeline>,
    spheremap: Option<Arc<Pipeline>>,
    pub(super) environment: Environment,
    placeholder: Image,
    pub(super) sampler: Sampler,
    /// Samples per pixel of the lighting's images (the mirrors and the sky draw into them).
    samples: u32,
}

impl MirrorPasses {
    /// Pipelines for the lighting's `view`, `draw_values` and `settings`, the capture variants
    /// layered or not, `environment` (None: the default sky), and the lighting's `samples` per
    /// pixel (the captures are single-sampled).
    pub fn new(
        ctx: &Context,
        view: ViewMode,
        draw_values: super::forward::DrawValues,
        settings: ReflectionSettings,
        layered: bool,
        environment: Option<Environment>,
        samples: u32,
    ) -> Result<Self> {
        let samples = samples.max(1);
        let in_varyings = draw_values.in_varyings(ctx.info());
        let mirror = |name: &str, vs: &'static ShaderModule, lookup: Lookup, display: bool| {
            // The capture variant draws into a probe's single-sampled faces.
            let samples = if std::ptr::eq(vs, &shaders::FORWARD_VERT) {
                samples
            } else {
                1
            };
            let lookup = match lookup {
                Lookup::Cube => 0u32,
                Lookup::BoxProjected => 1,
                Lookup::SphereMap => 2,
            };
            // Of the draw values the mirror reads the base colour (the leading four vectors), no
            // light and no shadow coordinates; the vertex stage writes just those.
            let interface = super::forward::StageInterface {
                in_varyings,
                material_values: super::forward::MATERIAL_VALUES_MIN,
                lights: 0,
                shadow_slots: None,
            };
            let spec = shaders::MIRROR_FRAG.specialization(
                [("LOOKUP", lookup), ("DISPLAY", u32::from(display))]
                    .into_iter()
                    .chain(interface.fragment()),
            )?;
            let formats = [if display { DISPLAY_FORMAT } else { HDR_FORMAT }];
            // Frame uniforms, materials, the probe cube and the sphere map, as the stages declare them.
            let bindings = reflected_bindings(&[
                (vs, vk::ShaderStageFlags::VERTEX),
                (&shaders::MIRROR_FRAG, vk::ShaderStageFlags::FRAGMENT),
            ])?;
            let mut d =
                crate::view::scene_pipeline_desc(name, vs, &shaders::MIRROR_FRAG, &[Blend::Off], &formats);
            d.push_constant_size = std::mem::size_of::<MirrorPush>() as u32;
            d.multisample.samples = samples;
            d.bindings = &bindings;
            d.fragment_specialization = &spec;
            let vs_spec = interface.vertex(vs)?;
            d.vertex_specialization = &vs_spec;
            ctx.graphics_pipeline(&d)
        };
        let capture_vs = if layered {
            &shaders::FORWARD_VERT_CAPTURE_LAYERED
        } else {
            &shaders::FORWARD_VERT_CAPTURE
        };
        let sky = |name: &str, vs, display: bool, samples: u32| sky_pipeline(ctx, name, vs, display, samples);
        let sky_vs = if layered {
            &shaders::SKY_VERT_LAYERED
        } else {
            &shaders::SKY_VERT
        };
        let spheremap = if settings.lookup == Lookup::SphereMap {
            Some(super::fullscreen_pipeline(
                ctx,
                "sphere map",
                &shaders::SPHEREMAP_FRAG,
                HDR_FORMAT,
                Blend::Off,
                64,
                true,
            )?)
        } else {
            None
        };
        let environment = match environment {
            Some(e) => e,
            None => Environment::sky(ctx)?,
        };
        Ok(Self {
            settings,
            view,
            mirror: mirror("mirror", &shaders::FORWARD_VERT, settings.lookup, false)?,
            // The display variants of the lit view's last passes (the fused display transform).
            mirror_display: match view {
                ViewMode::Lit => Some(mirror(
                    "mirror display",
                    &shaders::FORWARD_VERT,
                    settings.lookup,
                    true,
                )?),
                _ => None,
            },
            // Inside a capture other mirrors reflect the environment along r (one bounce).
            mirror_capture: mirror("mirror (capture)", capture_vs, Lookup::Cube, false)?,
            sky: sky("sky", &shaders::SKY_VERT, false, samples)?,
            sky_far: sky("sky (far plane)", &shaders::SKY_VERT_FAR, false, samples)?,
            sky_far_display: match view {
                ViewMode::Lit => Some(sky(
                    "sky (far plane) display",
                    &shaders::SKY_VERT_FAR,
                    true,
                    samples,
                )?),
                _ => None,
            },
            sky_capture: sky("sky (capture)", sky_vs, false, 1)?,
            spheremap,
            environment,
            placeholder: ctx.upload_texture("mirror placeholder", 1, 1, &[0, 0, 0, 255], false, false)?,
            sampler: ctx.create_sampler(
                "reflection",
                &SamplerDesc {
                    filter: vk::Filter::LINEAR,
                    mipmap: vk::SamplerMipmapMode::LINEAR,
                    address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
                    ..Default::default()
                },
            )?,
            samples,
        })
    }

    /// The settings.
    pub fn settings(&self) -> ReflectionSettings {
        self.settings
    }

    /// Draws the environment into a new HDR image of `extent` seen through `view_proj` (the
    /// lit view; the debug views keep their black background). None when the view is not lit.
    pub fn add_sky<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        view_proj: Mat4,
        extent: vk::Extent2D,
    ) -> Option<ImageHandle> {
        if self.view != ViewMode::Lit {
            return None;
        }
        let hdr = g.create_image(
            lighting_name(self.samples),
            GraphImageDesc::d2(HDR_FORMAT, extent.width, extent.height).with_samples(self.samples),
        );
        Some(self.camera_sky(g, &self.sky, view_proj, hdr, None, 1.0).0)
    }

    /// Whether [`Self::add_sky_behind`] draws a sky for `display`: it then writes every pixel the
    /// geometry left at the far plane, so the geometry need not clear the colour first.
    pub fn sky_behind_covers(&self, display: Option<f32>) -> bool {
        self.view == ViewMode::Lit && (display.is_none() || self.sky_far_display.is_some())
    }

    /// The sky behind what `hdr` and `depth` hold: drawn at the far plane where the depth test
    /// finds nothing nearer, so only the background pixels run the sky shader (None outside the
    /// lit view: the background stays as cleared). Returns the new versions of both.
    pub fn add_sky_behind<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        view_proj: Mat4,
        hdr: ImageHandle,
        depth: ImageHandle,
        display: Option<f32>,
    ) -> Option<(ImageHandle, ImageHandle)> {
        if !self.sky_behind_covers(display) {
            return None;
        }
        let pipeline = match display {
            Some(_) => self.sky_far_display.as_ref()?,
            None => &self.sky_far,
        };
        let (hdr, d) = self.camera_sky(g, pipeline, view_proj, hdr, Some(depth), display.unwrap_or(1.0));
        Some((hdr, d.unwrap_or(depth)))
    }

    /// The "sky" pass through the camera: over all of `hdr` (written whole), or, with `depth`,
    /// behind it (loaded, depth-tested, not written).
    fn camera_sky<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        pipeline: &'a Pipeline,
        view_proj: Mat4,
        hdr: ImageHandle,
        depth: Option<ImageHandle>,
        exposure: f32,
    ) -> (ImageHandle, Option<ImageHandle>) {
        camera_sky(
            g,
            pipeline,
            &self.environment,
            &self.sampler,
            view_proj,
            hdr,
            depth,
            exposure,
        )
    }

    pub(super) fn capture_sky<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        cube: ImageHandle,
        layer: Option<u32>,
    ) -> ImageHandle {
        let env = g.import_image(
            "environment",
            self.environment.image(),
            Some(Access::FragmentSampled),
        );
        let mut p = g.add_pass("probe sky", PassKind::Raster);
        p.read(env, Access::FragmentSampled);
        let out = match layer {
            Some(l) => p.color_layer(cube, l, Load::DontCare),
            None => {
                p.layers(6);
                p.color(cube, Load::DontCare)
            }
        };
        let push = SkyPush {
            inv_view_proj: Mat4::IDENTITY.to_cols_array_2d(),
            params: [1.0, layer.unwrap_or(0) as f32, 0.0, 0.0],
        };
        let instances = if layer.is_none() { 6 } else { 1 };
        let (pipeline, sampler, image) = (&self.sky_capture, &self.sampler, self.environment.image());
        p.record(move |ctx| {
            draw_sky(ctx.cmd, pipeline, image.view(), sampler, push, instances);
            Ok(())
        });
        out
    }

    /// Sphere maps of the probes' cubes for the view `view` (world to eye), in probe order.
    pub fn add_sphere_maps<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        cubes: &[ImageHandle],
        view: Mat4,
    ) -> Vec<ImageHandle> {
        let Some(pipeline) = &self.spheremap else {
            return Vec::new();
        };
        let n = self.settings.sphere_size.max(1);
        let eye_to_world = Mat4::from_mat3(glam::Mat3::from_mat4(view).transpose());
        cubes
            .iter()
            .map(|&cube| {
                let out = g.create_image("sphere map", GraphImageDesc::d2(HDR_FORMAT, n, n));
                let mut p = g.add_pass("sphere map", PassKind::Raster);
                p.read(cube, Access::FragmentSampled);
                let out = p.color(out, Load::DontCare);
                let sampler = &self.sampler;
                p.record(move |ctx| {
                    let view = ctx.image(cube)?.view();
                    ctx.cmd.bind_pipeline(pipeline);
                    ctx.cmd.push_descriptors(
                        pipeline,
                        &[(
                            0,
                            Descriptor::Texture(view, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
                        )],
                    );
                    ctx.cmd
                        .push_constants(pipeline, bytemuck::bytes_of(&eye_to_world.to_cols_array_2d()));
                    ctx.cmd.draw(3, 1, 0, 0);
                    Ok(())
                });
                out
            })
            .collect()
    }

    /// Draws the mirrors over the lit image: each with its probe's cube, or its sphere map when
    /// `maps` holds them (in the order of `probes`). Returns the new colour and depth versions.
    #[allow(clippy::too_many_arguments)]
    pub fn add_mirrors<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        ubo: &'a Buffer,
        hdr: ImageHandle,
        depth: ImageHandle,
        probes: &'a [Probe],
        cubes: &[ImageHandle],
        maps: &[ImageHandle],
        display: Option<f32>,
    ) -> (ImageHandle, ImageHandle) {
        // The mirrors' probes (the environment probe serves no mirror).
        let draws: Vec<(usize, ImageHandle, Option<&Probe>)> = probes
            .iter()
            .enumerate()
            .filter_map(|(k, p)| Some((p.object?, maps.get(k).copied().unwrap_or(cubes[k]), Some(p))))
            .collect();
        self.mirror_pass(
            g,
            MirrorDraw {
                scene,
                gpu,
                ubo,
                hdr,
                depth,
                layer: None,
                face: 0,
                capture: false,
                display,
            },
            draws,
        )
    }

    pub(super) fn mirror_pass<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        d: MirrorDraw<'a>,
        draws: Vec<(usize, ImageHandle, Option<&'a Probe>)>,
    ) -> (ImageHandle, ImageHandle) {
        let ubo = g.import_buffer("frame uniforms", d.ubo, Some(Access::HostWrite));
        let sphere = !d.capture && self.settings.lookup == Lookup::SphereMap;
        // The cube binding the sphere-map lookup does not use holds the environment.
        let env = sphere.then(|| {
            g.import_image(
                "environment",
                self.environment.image(),
                Some(Access::FragmentSampled),
            )
        });
        let mut p = g.add_pass(
            if d.capture { "probe mirrors" } else { "mirrors" },
            PassKind::Raster,
        );
        p.read_buffer(ubo, Access::UniformRead);
        let mut seen = Vec::new();
        if let Some(e) = env {
            p.read(e, Access::FragmentSampled);
            seen.push(e);
        }
        for (_, img, _) in &draws {
            if !seen.contains(img) {
                p.read(*img, Access::FragmentSampled);
                seen.push(*img);
            }
        }
        let (hdr, depth) = match d.layer {
            Some(l) => (
                p.color_layer(d.hdr, l, Load::Load),
                p.depth_layer(d.depth, l, Load::Load),
            ),
            None => (p.color(d.hdr, Load::Load), p.depth(d.depth, Load::Load)),
        };
        let layered = d.capture && d.layer.is_none();
        if layered {
            p.layers(6);
        }
        let pipeline = match (d.capture, d.display.and(self.mirror_display.as_ref())) {
            (true, _) => &self.mirror_capture,
            (false, Some(p)) => p,
            (false, None) => &self.mirror,
        };
        let exposure = d.display.unwrap_or(1.0);
        let (sampler, lod) = (&self.sampler, self.settings.lod);
        let (scene, gpu, uniforms, face) = (d.scene, d.gpu, d.ubo, d.face);
        let flip = d.capture;
        let (env_view, flat_view) = (self.environment.image().view(), self.placeholder.view());
        p.record(move |ctx| {
            let views = draws
                .iter()
                .map(|(_, img, _)| Ok(ctx.image(*img)?.view()))
                .collect::<Result<Vec<_>>>()?;
            let cmd = &mut *ctx.cmd;
            cmd.bind_pipeline(pipeline);
            cmd.bind_vertex_buffer(&gpu.vertices, 0);
            cmd.bind_index_buffer_u32(&gpu.indices, 0);
            for ((object, _, probe), view) in draws.into_iter().zip(views) {
                let layout = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
                // Every binding is written: the one the lookup does not use gets a placeholder.
                let (cube_view, map_view) = if sphere {
                    (env_view, view)
                } else {
                    (view, flat_view)
                };
                let o = &scene.objects[object];
                let descriptors = [
                    (
                        MIRROR_FRAME,
                        Descriptor::Uniform(uniforms, 0, std::mem::size_of::<FrameUniforms>() as u64),
                    ),
                    (MIRROR_MATERIALS, gpu.material(o.material)),
                    (MIRROR_PROBE, Descriptor::Texture(cube_view, sampler, layout)),
                    (MIRROR_SPHERE_MAP, Descriptor::Texture(map_view, sampler, layout)),
                ];
                cmd.push_descriptors(pipeline, &descriptors);
                let mat = &scene.materials[o.material];
                let mirrored = (o.transform.determinant() < 0.0) != flip;
                cmd.set_cull_mode(if mat.double_sided {
                    vk::CullModeFlags::NONE
                } else {
                    vk::CullModeFlags::BACK
                });
                cmd.set_front_face(if mirrored {
                    vk::FrontFace::CLOCKWISE
                } else {
                    vk::FrontFace::COUNTER_CLOCKWISE
                });
                let (center, bmin, bmax) = match probe {
                    Some(p) => (p.center, p.bounds.0, p.bounds.1),
                    None => (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO),
                };
                let push = MirrorPush {
                    model: o.transform.to_cols_array_2d(),
                    material: o.material as u32,
                    handedness: if o.transform.determinant() < 0.0 {
                        -1.0
                    } else {
                        1.0
                    },
                    face,
                    exposure,
                    probe: center.extend(if probe.is_some() { lod } else { 0.0 }).to_array(),
                    box_min: bmin.extend(0.0).to_array(),
                    box_max: bmax.extend(0.0).to_array(),
                };
                cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
                let r = gpu.ranges[o.mesh];
                let instances = if layered { 6 } else { 1 };
                cmd.draw_indexed(r.index_count, instances, r.first_index, r.base_vertex, 0);
            }
            Ok(())
        });
        (hdr, depth)
    }
}

pub(super) struct MirrorDraw<'a> {
    /// Write the display image with this exposure (the lit view's last pass; None: linear).
    pub(super) display: Option<f32>,
    pub(super) scene: &'a Scene,
    pub(super) gpu: &'a GpuScene,
    pub(super) ubo: &'a Buffer,
    pub(super) hdr: ImageHandle,
    pub(super) depth: ImageHandle,
    pub(super) layer: Option<u32>,
    pub(super) face: u32,
    pub(super) capture: bool,
}

/// The environment drawn behind a frame's geometry, where no mirror passes draw it (image-based
/// lighting shows the environment that lights the scene).
pub struct SkyBackground {
    environment: Environment,
    sky: Arc<Pipeline>,
    far: Arc<Pipeline>,
    far_display: Arc<Pipeline>,
    sampler: Arc<Sampler>,
    samples: u32,
}

/// The name of the lighting's linear image with `samples` per pixel.
pub(crate) fn lighting_name(samples: u32) -> &'static str {
    if samples > 1 {
        "hdr (multisampled)"
    } else {
        "hdr"
    }
}

impl SkyBackground {
    /// The pipelines that draw `environment` through the camera into images of `samples` per
    /// pixel.
    pub fn new(ctx: &Context, environment: Environment, samples: u32) -> Result<Self> {
        let samples = samples.max(1);
        Ok(Self {
            sky: sky_pipeline(ctx, "sky", &shaders::SKY_VERT, false, samples)?,
            far: sky_pipeline(ctx, "sky (far plane)", &shaders::SKY_VERT_FAR, false, samples)?,
            far_display: sky_pipeline(
                ctx,
                "sky (far plane) display",
                &shaders::SKY_VERT_FAR,
                true,
                samples,
            )?,
            sampler: ctx.sampler("environment", &crate::view::environment_sampler())?,
            environment,
            samples,
        })
    }

    /// The environment over the whole of a new linear image of `extent` (before geometry that
    /// blends over it).
    pub fn add_first<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        view_proj: Mat4,
        extent: vk::Extent2D,
    ) -> ImageHandle {
        let hdr = g.create_image(
            lighting_name(self.samples),
            GraphImageDesc::d2(HDR_FORMAT, extent.width, extent.height).with_samples(self.samples),
        );
        camera_sky(
            g,
            &self.sky,
            &self.environment,
            &self.sampler,
            view_proj,
            hdr,
            None,
            1.0,
        )
        .0
    }

    /// The environment behind what `hdr` and `depth` hold (where the depth is still at the far
    /// plane); `display`: `hdr` is the display image, with this exposure. Returns the new
    /// versions of both.
    pub fn add_behind<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        view_proj: Mat4,
        hdr: ImageHandle,
        depth: ImageHandle,
        display: Option<f32>,
    ) -> (ImageHandle, ImageHandle) {
        let pipeline = if display.is_some() {
            &self.far_display
        } else {
            &self.far
        };
        let (hdr, d) = camera_sky(
            g,
            pipeline,
            &self.environment,
            &self.sampler,
            view_proj,
            hdr,
            Some(depth),
            display.unwrap_or(1.0),
        );
        (hdr, d.unwrap_or(depth))
    }
}

/// A sky pipeline: through the camera (`SKY_VERT`), at the far plane behind a depth test
/// (`SKY_VERT_FAR`), or into a probe's faces; writing the display image when `display`.
fn sky_pipeline(
    ctx: &Context,
    name: &str,
    vs: &'static ShaderModule,
    display: bool,
    samples: u32,
) -> Result<Arc<Pipeline>> {
    let sky_bindings = [Binding {
        binding: 0,
        kind: BindingKind::Texture,
        stages: vk::ShaderStageFlags::FRAGMENT,
    }];
    let spec = shaders::SKY_FRAG.specialization([("DISPLAY", u32::from(display))])?;
    let mut d = GraphicsPipelineDesc::new(name, vs, Some(&shaders::SKY_FRAG));
    let formats = [if display { DISPLAY_FORMAT } else { HDR_FORMAT }];
    d.color_formats = &formats;
    d.blend = &[Blend::Off];
    // The far-plane variant tests against the lighting's depth (read-only).
    let far = std::ptr::eq(vs, &shaders::SKY_VERT_FAR);
    d.depth_format = far.then_some(crate::view::DEPTH_FORMAT);
    d.depth_test = far;
    d.depth_compare = vk::CompareOp::LESS_OR_EQUAL;
    d.depth_write = false;
    d.cull = vk::CullModeFlags::NONE;
    d.push_constant_size = std::mem::size_of::<SkyPush>() as u32;
    d.multisample.samples = samples;
    d.bindings = &sky_bindings;
    d.fragment_specialization = &spec;
    ctx.graphics_pipeline(&d)
}

/// The "sky" pass through the camera, drawing `environment`: over all of `hdr` (written
/// whole), or, with `depth`, behind it (loaded, depth-tested, not written).
#[allow(clippy::too_many_arguments)]
fn camera_sky<'a>(
    g: &mut RenderGraph<'_, 'a>,
    pipeline: &'a Pipeline,
    environment: &'a Environment,
    sampler: &'a Sampler,
    view_proj: Mat4,
    hdr: ImageHandle,
    depth: Option<ImageHandle>,
    exposure: f32,
) -> (ImageHandle, Option<ImageHandle>) {
    let env = g.import_image("environment", environment.image(), Some(Access::FragmentSampled));
    let mut p = g.add_pass("sky", PassKind::Raster);
    p.read(env, Access::FragmentSampled);
    let (hdr, depth) = match depth {
        Some(d) => {
            // Declared writable although the pipeline only tests it: the attachment keeps
            // the layout the geometry left it in, so the graph can record the sky inside
            // the geometry's rendering (and a resolve can follow in it).
            let d = p.depth(d, Load::Load);
            (p.color(hdr, Load::Load), Some(d))
        }
        None => (p.color(hdr, Load::DontCare), None),
    };
    let push = SkyPush {
        inv_view_proj: view_proj.inverse().to_cols_array_2d(),
        params: [0.0, 0.0, exposure, 0.0],
    };
    let image = environment.image();
    p.record(move |ctx| {
        draw_sky(ctx.cmd, pipeline, image.view(), sampler, push, 1);
        Ok(())
    });
    (hdr, depth)
}

fn draw_sky(
    cmd: &mut crate::vk::Cmd<'_>,
    pipeline: &Pipeline,
    env: vk::ImageView,
    sampler: &Sampler,
    push: SkyPush,
    instances: u32,
) {
    cmd.bind_pipeline(pipeline);
    cmd.push_descriptors(
        pipeline,
        &[(
            0,
            Descriptor::Texture(env, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
        )],
    );
    cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
    cmd.draw(3, instances, 0, 0);
}
