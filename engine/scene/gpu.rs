//! Scene data on the GPU: one vertex and one index buffer for all meshes, textures (sRGB or
//! linear by their role, with GPU-generated mips), samplers, and the material table.
//! Immutable after upload, so frames need no barriers for any of it.

use std::collections::HashMap;

use ash::vk;

use super::{
    AlphaMips, AlphaMode, BumpDiff, ImageData, SamplerInfo, Scene, TextureRef, Vertex, Wrap, TEX_SLOTS,
};
use crate::error::{Error, Result};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders::{self, config};
use crate::vk::{Buffer, Context, Descriptor, Image, Sampler, SamplerDesc};

// Defined once, in shaders/include/config.glsl.
pub use crate::shaders::config::MAX_LIGHTS;

/// Where one mesh lives in the shared buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DrawRange {
    /// First index.
    pub first_index: u32,
    /// Index count.
    pub index_count: u32,
    /// Added to each index.
    pub base_vertex: i32,
}

/// One material as the shaders read it (a uniform block, std140: every member is a vec4 or an
/// array of vec4); mirrors `Material` in `shaders/include/scene.glsl`.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct MaterialGpu {
    /// Linear base colour and alpha.
    pub base_color: [f32; 4],
    /// Emissive colour (rgb), the dielectric F₀ from the index of refraction (a).
    pub emissive: [f32; 4],
    /// `KHR_materials_specular` colour factor (rgb), metallic (a).
    pub specular: [f32; 4],
    /// normal scale, occlusion strength, alpha cutoff, alpha mode (0 opaque, 1 mask, 2 blend).
    pub params: [f32; 4],
    /// roughness, checker frequency, specular factor, light-map scale.
    pub params2: [f32; 4],
    /// bump scale (world), bump scheme (`BUMP_*`), height scale (uv), texture flags (bit k: slot k).
    pub params3: [f32; 4],
    /// parallax: fixed layers (0: by the view angle), min layers, max layers, binary steps.
    pub params4: [f32; 4],
    /// Texture coordinate set of slot k at `[k / 4][k % 4]`.
    pub tex_coords: [[f32; 4]; 3],
    /// 2x3 UV transforms (two rows each) of the texture slots.
    pub uv_transforms: [[f32; 4]; 2 * TEX_SLOTS],
}

assert_glsl_layout!(shaders::STRUCTS, "Material" => MaterialGpu {
    base_color,
    emissive,
    specular,
    params,
    params2,
    params3,
    params4,
    tex_coords,
    uv_transforms: "uv_xform",
});

/// Per texture slot (`TEX_BASE` ..): whether its texels are sRGB-encoded colours.
const SLOT_SRGB: [bool; TEX_SLOTS] = [true, false, false, true, false, false, true, false, false];

/// How an image is uploaded for a slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Upload {
    /// sRGB colour, mips blitted.
    Srgb,
    /// Linear data (16-bit when the source has it), mips blitted.
    Linear,
    /// Linear data without mips (light maps: charts must not bleed into each other).
    LinearNoMips,
    /// sRGB colour with coverage-preserving alpha mips for this cutoff (bits of the f32), its
    /// coverage measured as a linear (true) or a nearest sampler reads it.
    Coverage(u32, bool),
}

/// A texture slot of a material: the image and the sampler to bind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bound {
    /// Index into [`GpuScene::textures`].
    pub texture: usize,
    /// Index into [`GpuScene::samplers`].
    pub sampler: usize,
}

/// Uploaded scene data.
pub struct GpuScene {
    /// All vertices.
    pub vertices: Buffer,
    /// All indices (u32).
    pub indices: Buffer,
    /// Per mesh, in [`Scene::meshes`] order.
    pub ranges: Vec<DrawRange>,
    /// Per mesh, the box of its vertices' positions (lo > hi for a mesh without vertices), for
    /// culling (`crate::view::culling`).
    pub mesh_bounds: Vec<(glam::Vec3, glam::Vec3)>,
    /// Textures: the scene's images, each uploaded in the colour space(s) its uses need, and
    /// three 1x1 defaults at the end (white, flat normal, black).
    pub textures: Vec<Image>,
    /// Samplers (deduplicated).
    pub samplers: Vec<Sampler>,
    /// Material table: one [`MaterialGpu`] every [`GpuScene::material_stride`] bytes, each bound
    /// on its own as a draw's uniform block ([`GpuScene::material`]).
    pub materials: Buffer,
    /// Bytes between consecutive materials in [`GpuScene::materials`]: the size of
    /// [`MaterialGpu`] rounded up to the device's uniform-buffer offset alignment.
    pub material_stride: u64,
    /// Per material, per texture slot (`TEX_BASE` ..): the binding (defaults where absent).
    pub bindings: Vec<[Bound; TEX_SLOTS]>,
}

impl GpuScene {
    /// Material `index` as a draw's uniform block (`Materials` in the scene shaders).
    pub fn material(&self, index: usize) -> Descriptor<'_> {
        Descriptor::Uniform(
            &self.materials,
            index as u64 * self.material_stride,
            std::mem::size_of::<MaterialGpu>() as u64,
        )
    }
}

fn sampler_desc(s: &SamplerInfo, max_aniso: f32) -> SamplerDesc {
    let wrap = |w: Wrap| match w {
        Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
        Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
        Wrap::Clamp => vk::SamplerAddressMode::CLAMP_TO_EDGE,
    };
    SamplerDesc {
        filter: if s.mag_linear && s.min_linear {
            vk::Filter::LINEAR
        } else {
            vk::Filter::NEAREST
        },
        mipmap: if s.mip_linear == Some(false) {
            vk::SamplerMipmapMode::NEAREST
        } else {
            vk::SamplerMipmapMode::LINEAR
        },
        address: wrap(s.wrap[0]),
        address_v: Some(wrap(s.wrap[1])),
        max_lod: if s.mip_linear.is_none() { Some(0.0) } else { None },
        // Anisotropic filtering averages taps: only for linearly filtered, mipmapped textures.
        anisotropy: if s.mip_linear.is_some() && s.min_linear {
            max_aniso
        } else {
            1.0
        },
        ..Default::default()
    }
}

/// Uploads `img` the way `upload` asks.
fn upload_image(ctx: &Context, img: &ImageData, upload: Upload) -> Result<Image> {
    let (w, h) = (img.width, img.height);
    match upload {
        Upload::Srgb => ctx.upload_texture(&format!("{} (sRGB)", img.name), w, h, &img.rgba8, true, true),
        Upload::Coverage(bits, bilinear) => {
            let levels = super::mips::coverage_mip_chain(img, f32::from_bits(bits), bilinear);
            let refs: Vec<&[u8]> = levels.iter().map(Vec::as_slice).collect();
            ctx.upload_texture_levels(
                &format!("{} (sRGB, coverage mips)", img.name),
                w,
                h,
                vk::Format::R8G8B8A8_SRGB,
                &refs,
                false,
            )
        }
        Upload::Linear | Upload::LinearNoMips => {
            let mips = upload == Upload::Linear;
            match &img.rgba16 {
                Some(wide) => ctx.upload_texture_levels(
                    &format!("{} (linear, 16-bit)", img.name),
                    w,
                    h,
                    vk::Format::R16G16B16A16_UNORM,
                    &[bytemuck::cast_slice(wide)],
                    mips,
                ),
                None => ctx.upload_texture(&format!("{} (linear)", img.name), w, h, &img.rgba8, false, mips),
            }
        }
    }
}

impl GpuScene {
    /// Uploads every mesh, image and material of `scene`.
    pub fn upload(ctx: &Context, scene: &Scene) -> Result<GpuScene> {
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut ranges = Vec::new();
        let mut mesh_bounds = Vec::with_capacity(scene.meshes.len());
        for m in &scene.meshes {
            if let Some(&bad) = m.indices.iter().find(|&&i| i as usize >= m.vertices.len()) {
                return Err(Error::Invalid(format!(
                    "mesh `{}`: index {bad} out of range (vertex count {})",
                    m.name,
                    m.vertices.len()
                )));
            }
            ranges.push(DrawRange {
                first_index: indices.len() as u32,
                index_count: m.indices.len() as u32,
                base_vertex: vertices.len() as i32,
            });
            mesh_bounds.push(m.vertices.iter().fold(
                (
                    glam::Vec3::splat(f32::INFINITY),
                    glam::Vec3::splat(f32::NEG_INFINITY),
                ),
                |(lo, hi), v| {
                    let p = glam::Vec3::from(v.position);
                    (lo.min(p), hi.max(p))
                },
            ));
            vertices.extend_from_slice(&m.vertices);
            indices.extend_from_slice(&m.indices);
        }
        if vertices.is_empty() || indices.is_empty() {
            return Err(Error::Invalid("scene has no geometry".into()));
        }
        for o in &scene.objects {
            if o.mesh >= scene.meshes.len() || o.material >= scene.materials.len() {
                return Err(Error::Invalid(format!(
                    "object `{}` refers to a missing mesh or material",
                    o.name
                )));
            }
        }

        // Textures by (image, upload): colours sRGB, data linear (at 16 bits when the source had
        // them), light maps without mips, alpha-tested base colours with coverage mips.
        let max_dim = ctx.info().limits.max_image_dimension2_d;
        let mut textures = Vec::new();
        let mut texture_of: HashMap<(usize, Upload), usize> = HashMap::new();
        let mut samplers = Vec::new();
        let mut sampler_of: HashMap<(SamplerInfo, bool), usize> = HashMap::new();
        let aniso = if ctx.info().features.sampler_anisotropy {
            8.0
        } else {
            1.0
        };
        // `no_aniso`: no anisotropic filtering: for slots the shader samples with textureLod
        // only (height fields), where it has no footprint to work with (and lavapipe 22.3 never
        // returns from anisotropic taps at an explicit LOD in some quads), and for cut-outs.
        let mut resolve = |r: Option<&TextureRef>,
                           upload: Upload,
                           no_aniso: bool,
                           textures: &mut Vec<Image>|
         -> Result<Option<Bound>> {
            let Some(r) = r else { return Ok(None) };
            let img = scene
                .images
                .get(r.image)
                .ok_or_else(|| Error::Invalid(format!("texture refers to missing image {}", r.image)))?;
            if img.width > max_dim || img.height > max_dim {
                return Err(Error::Unsupported(format!(
                    "image {} (`{}`): {}x{} exceeds the device limit of {max_dim}",
                    r.image, img.name, img.width, img.height
                )));
            }
            let texture = match texture_of.get(&(r.image, upload)) {
                Some(&t) => t,
                None => {
                    textures.push(upload_image(ctx, img, upload)?);
                    texture_of.insert((r.image, upload), textures.len() - 1);
                    textures.len() - 1
                }
            };
            let info = scene.samplers.get(r.sampler).copied().unwrap_or_default();
            let sampler = match sampler_of.get(&(info, no_aniso)) {
                Some(&s) => s,
                None => {
                    samplers.push(ctx.create_sampler(
                        &format!("sampler {}", samplers.len()),
                        &sampler_desc(&info, if no_aniso { 1.0 } else { aniso }),
                    )?);
                    sampler_of.insert((info, no_aniso), samplers.len() - 1);
                    samplers.len() - 1
                }
            };
            Ok(Some(Bound { texture, sampler }))
        };

        let mut table = Vec::with_capacity(scene.materials.len());
        let mut slots = Vec::with_capacity(scene.materials.len());
        for m in &scene.materials {
            let refs = m.textures();
            let mut b = [None; TEX_SLOTS];
            for (k, r) in refs.iter().enumerate() {
                let upload = match k as u32 {
                    config::TEX_BASE
                        if m.alpha_mode == AlphaMode::Mask && m.alpha_mips == AlphaMips::Coverage =>
                    {
                        Upload::Coverage(
                            m.alpha_cutoff.to_bits(),
                            r.and_then(|r| scene.samplers.get(r.sampler))
                                .is_none_or(|s| s.min_linear),
                        )
                    }
                    config::TEX_LIGHT_MAP => Upload::LinearNoMips,
                    _ if SLOT_SRGB[k] => Upload::Srgb,
                    _ => Upload::Linear,
                };
                // Height fields are read at an explicit LOD; a coverage-preserving cut-out's
                // alpha must be tested as its level holds it, and anisotropic taps average it
                // (at 16x minification the kept fraction fell 44% short with them, 0.3% without).
                let no_aniso = k as u32 == config::TEX_HEIGHT || matches!(upload, Upload::Coverage(..));
                b[k] = resolve(*r, upload, no_aniso, &mut textures)?;
            }
            let mut flags = 0u32;
            let mut tex_coords = [[0.0f32; 4]; 3];
            let mut uv_transforms = [[0.0f32; 4]; 2 * TEX_SLOTS];
            for (i, r) in refs.iter().enumerate() {
                let t = r.map(|r| r.transform).unwrap_or_default();
                let rows = t.rows();
                uv_transforms[i * 2] = rows[0];
                uv_transforms[i * 2 + 1] = rows[1];
                if let Some(r) = r {
                    flags |= 1 << i;
                    tex_coords[i / 4][i % 4] = r.tex_coord.min(1) as f32;
                }
            }
            table.push(MaterialGpu {
                base_color: m.base_color.to_array(),
                emissive: m.emissive.extend(m.ior_f0()).to_array(),
                specular: m.specular_color.extend(m.metallic).to_array(),
                params: [
                    m.normal_scale,
                    m.occlusion_strength,
                    m.alpha_cutoff,
                    match m.alpha_mode {
                        AlphaMode::Opaque => 0.0,
                        AlphaMode::Mask => 1.0,
                        AlphaMode::Blend => 2.0,
                    },
                ],
                params2: [m.roughness, m.checker, m.specular_factor, m.light_map_scale],
                params3: [
                    m.bump_scale,
                    match m.bump_diff {
                        BumpDiff::Forward => config::BUMP_FORWARD,
                        BumpDiff::Central => config::BUMP_CENTRAL,
                        BumpDiff::Screen => config::BUMP_SCREEN,
                    } as f32,
                    m.height_scale,
                    flags as f32,
                ],
                params4: [
                    m.parallax.steps as f32,
                    m.parallax.min_steps.max(1) as f32,
                    m.parallax.max_steps.max(1) as f32,
                    m.parallax.binary_steps as f32,
                ],
                tex_coords,
                uv_transforms,
            });
            slots.push(b);
        }
        // Defaults for absent textures: every binding is written (lavapipe dereferences unwritten
        // ones). Each is the neutral input of its slot: white multiplies by one, the flat normal
        // bends nothing, h = 1 lies on the polygon, black emits and lights nothing.
        let defaults = [[255u8, 255, 255, 255], [128, 128, 255, 255], [0, 0, 0, 255]];
        let first_default = textures.len();
        for (i, px) in defaults.iter().enumerate() {
            let srgb = i != 1;
            textures.push(ctx.upload_texture(&format!("default texture {i}"), 1, 1, px, srgb, false)?);
        }
        samplers.push(ctx.create_sampler("default sampler", &SamplerDesc::default())?);
        let default_sampler = samplers.len() - 1;
        let (white, flat, black) = (first_default, first_default + 1, first_default + 2);
        let fallback: [usize; TEX_SLOTS] = [white, flat, white, black, white, white, white, white, black];
        let bindings = slots
            .into_iter()
            .map(|b| {
                std::array::from_fn(|i| {
                    b[i].unwrap_or(Bound {
                        texture: fallback[i],
                        sampler: default_sampler,
                    })
                })
            })
            .collect();
        if table.is_empty() {
            table.push(bytemuck::Zeroable::zeroed());
        }
        // Each draw binds its material as a uniform block at the material's offset. The shaders
        // then read it at constant offsets, which every driver serves from its constant path
        // (llvmpipe before Mesa 23 loads a storage buffer lane by lane even at a uniform index:
        // about half the lighting pass's time went there).
        let align = ctx.info().limits.min_uniform_buffer_offset_alignment.max(1);
        let material_stride = (std::mem::size_of::<MaterialGpu>() as u64).div_ceil(align) * align;
        let mut material_bytes = vec![0u8; table.len() * material_stride as usize];
        for (i, m) in table.iter().enumerate() {
            let at = i * material_stride as usize;
            material_bytes[at..at + std::mem::size_of::<MaterialGpu>()]
                .copy_from_slice(bytemuck::bytes_of(m));
        }
        Ok(GpuScene {
            // Skinned meshes are written in place by the skinning pass (a storage buffer too).
            vertices: ctx.upload_buffer(
                "scene vertices",
                if scene.animations.skinned.is_empty() {
                    vk::BufferUsageFlags::VERTEX_BUFFER
                } else {
                    vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER
                },
                bytemuck::cast_slice(&vertices),
            )?,
            indices: ctx.upload_buffer(
                "scene indices",
                vk::BufferUsageFlags::INDEX_BUFFER,
                bytemuck::cast_slice(&indices),
            )?,
            materials: ctx.upload_buffer(
                "materials",
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                &material_bytes,
            )?,
            material_stride,
            ranges,
            mesh_bounds,
            textures,
            samplers,
            bindings,
        })
    }
}
