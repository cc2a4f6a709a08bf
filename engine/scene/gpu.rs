//! Scene data on the GPU: one vertex and one index buffer for all meshes, textures (sRGB or
//! linear by their role, with GPU-generated mips), samplers, and the material table.
//! Immutable after upload, so frames need no barriers for any of it.

use std::collections::HashMap;

use ash::vk;

use super::{AlphaMode, SamplerInfo, Scene, TextureRef, Vertex, Wrap};
use crate::error::{Error, Result};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders;
use crate::vk::{Buffer, Context, Image, Sampler, SamplerDesc};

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

/// One material as the shaders read it (std430); mirrors `Material` in `shaders/include/scene.glsl`.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct MaterialGpu {
    /// Linear base colour and alpha.
    pub base_color: [f32; 4],
    /// Emissive colour (rgb).
    pub emissive: [f32; 4],
    /// Specular colour × factor (rgb), metallic (a).
    pub specular: [f32; 4],
    /// normal scale, occlusion strength, alpha cutoff, alpha mode (0 opaque, 1 mask, 2 blend).
    pub params: [f32; 4],
    /// shininess, checker frequency, texture flags (bits: base, normal, occlusion, emissive), 0.
    pub params2: [f32; 4],
    /// Texture coordinate set of the base, normal, occlusion and emissive textures.
    pub tex_coords: [f32; 4],
    /// 2x3 UV transforms (two rows each) of the four textures.
    pub uv_transforms: [[f32; 4]; 8],
}

assert_glsl_layout!(shaders::STRUCTS, "Material" => MaterialGpu {
    base_color,
    emissive,
    specular,
    params,
    params2,
    tex_coords,
    uv_transforms: "uv_xform",
});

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
    /// Textures: the scene's images, each uploaded in the colour space(s) its uses need, and
    /// three 1x1 defaults at the end (white, flat normal, black).
    pub textures: Vec<Image>,
    /// Samplers (deduplicated).
    pub samplers: Vec<Sampler>,
    /// Material table (storage buffer of [`MaterialGpu`]).
    pub materials: Buffer,
    /// Per material: base, normal, occlusion, emissive bindings (defaults where absent).
    pub bindings: Vec<[Bound; 4]>,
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
        anisotropy: if s.mip_linear.is_some() { max_aniso } else { 1.0 },
        ..Default::default()
    }
}

impl GpuScene {
    /// Uploads every mesh, image and material of `scene`.
    pub fn upload(ctx: &Context, scene: &Scene) -> Result<GpuScene> {
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut ranges = Vec::new();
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

        // Textures by (image, sRGB): base colour and emissive are sRGB, normal and occlusion linear.
        let max_dim = ctx.info().limits.max_image_dimension2_d;
        let mut textures = Vec::new();
        let mut texture_of: HashMap<(usize, bool), usize> = HashMap::new();
        let mut samplers = Vec::new();
        let mut sampler_of: HashMap<SamplerInfo, usize> = HashMap::new();
        let aniso = if ctx.info().features.sampler_anisotropy {
            8.0
        } else {
            1.0
        };
        let mut resolve =
            |r: &Option<TextureRef>, srgb: bool, textures: &mut Vec<Image>| -> Result<Option<Bound>> {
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
                let texture = match texture_of.get(&(r.image, srgb)) {
                    Some(&t) => t,
                    None => {
                        let space = if srgb { "sRGB" } else { "linear" };
                        textures.push(ctx.upload_texture(
                            &format!("{} ({space})", img.name),
                            img.width,
                            img.height,
                            &img.rgba8,
                            srgb,
                            true,
                        )?);
                        texture_of.insert((r.image, srgb), textures.len() - 1);
                        textures.len() - 1
                    }
                };
                let info = scene.samplers.get(r.sampler).copied().unwrap_or_default();
                let sampler = match sampler_of.get(&info) {
                    Some(&s) => s,
                    None => {
                        samplers.push(ctx.create_sampler(
                            &format!("sampler {}", samplers.len()),
                            &sampler_desc(&info, aniso),
                        )?);
                        sampler_of.insert(info, samplers.len() - 1);
                        samplers.len() - 1
                    }
                };
                Ok(Some(Bound { texture, sampler }))
            };

        let mut table = Vec::with_capacity(scene.materials.len());
        let mut slots = Vec::with_capacity(scene.materials.len());
        for m in &scene.materials {
            let b = [
                resolve(&m.base_color_texture, true, &mut textures)?,
                resolve(&m.normal_texture, false, &mut textures)?,
                resolve(&m.occlusion_texture, false, &mut textures)?,
                resolve(&m.emissive_texture, true, &mut textures)?,
            ];
            let refs = [
                &m.base_color_texture,
                &m.normal_texture,
                &m.occlusion_texture,
                &m.emissive_texture,
            ];
            let mut flags = 0u32;
            let mut tex_coords = [0.0f32; 4];
            let mut uv_transforms = [[0.0f32; 4]; 8];
            for (i, r) in refs.iter().enumerate() {
                let t = r.map(|r| r.transform).unwrap_or_default();
                let rows = t.rows();
                uv_transforms[i * 2] = rows[0];
                uv_transforms[i * 2 + 1] = rows[1];
                if let Some(r) = r {
                    flags |= 1 << i;
                    tex_coords[i] = r.tex_coord.min(1) as f32;
                }
            }
            table.push(MaterialGpu {
                base_color: m.base_color.to_array(),
                emissive: m.emissive.extend(0.0).to_array(),
                specular: (m.specular_color * m.specular_factor)
                    .extend(m.metallic)
                    .to_array(),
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
                params2: [m.shininess(), m.checker, flags as f32, 0.0],
                tex_coords,
                uv_transforms,
            });
            slots.push(b);
        }
        // Defaults for absent textures: every binding is written (lavapipe dereferences unwritten ones).
        let defaults = [[255u8, 255, 255, 255], [128, 128, 255, 255], [0, 0, 0, 255]];
        let first_default = textures.len();
        for (i, px) in defaults.iter().enumerate() {
            let srgb = i != 1;
            textures.push(ctx.upload_texture(&format!("default texture {i}"), 1, 1, px, srgb, false)?);
        }
        samplers.push(ctx.create_sampler("default sampler", &SamplerDesc::default())?);
        let default_sampler = samplers.len() - 1;
        let fallback = [first_default, first_default + 1, first_default, first_default + 2];
        let bindings = slots
            .into_iter()
            .map(|b| {
                let mut out = [Bound {
                    texture: 0,
                    sampler: 0,
                }; 4];
                for i in 0..4 {
                    out[i] = b[i].unwrap_or(Bound {
                        texture: fallback[i],
                        sampler: default_sampler,
                    });
                }
                out
            })
            .collect();
        let materials = if table.is_empty() {
            table.push(bytemuck::Zeroable::zeroed());
            &table
        } else {
            &table
        };
        Ok(GpuScene {
            vertices: ctx.upload_buffer(
                "scene vertices",
                vk::BufferUsageFlags::VERTEX_BUFFER,
                bytemuck::cast_slice(&vertices),
            )?,
            indices: ctx.upload_buffer(
                "scene indices",
                vk::BufferUsageFlags::INDEX_BUFFER,
                bytemuck::cast_slice(&indices),
            )?,
            materials: ctx.upload_buffer(
                "materials",
                vk::BufferUsageFlags::STORAGE_BUFFER,
                bytemuck::cast_slice(materials),
            )?,
            ranges,
            textures,
            samplers,
            bindings,
        })
    }
}
