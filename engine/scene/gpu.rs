//! Scene data on the GPU: one vertex and one index buffer for all meshes, textures (sRGB or
//! linear by their role, with GPU-generated mips), samplers, and the material table.
//!
//! An edited scene is synchronised incrementally ([`GpuScene::sync`]): a mesh keeps its place in
//! the shared buffers and a texture stays resident while the scene holds the same data (the same
//! allocation: a mesh's vertices and indices, an image's texels); only new meshes and images are
//! uploaded, and the material table is rewritten when a material changed. Uploads are submitted
//! without waiting and ordered before every later frame; the ranges a removed mesh held are
//! reused only once the frames in flight that read them complete. What frames read is never
//! written while they may read it, so frames need no barriers for any of it.

use std::collections::{HashMap, HashSet};

use ash::vk;

use super::{AlphaMips, AlphaMode, BumpDiff, ImageData, SamplerInfo, Scene, Vertex, Wrap, TEX_SLOTS};
use super::{Material, Mesh};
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
    /// `KHR_materials_clearcoat`: factor, roughness, normal scale, the coat's F₀.
    pub params5: [f32; 4],
    /// `KHR_materials_sheen`: colour (rgb), roughness (a).
    pub params6: [f32; 4],
    /// Texture coordinate set of slot k at `[k / 4][k % 4]`.
    pub tex_coords: [[f32; 4]; TEX_SLOTS.div_ceil(4)],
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
    params5,
    params6,
    tex_coords,
    uv_transforms: "uv_xform",
});

/// Per texture slot (`TEX_BASE` ..): whether its texels are sRGB-encoded colours.
const SLOT_SRGB: [bool; TEX_SLOTS] = [
    true, false, false, true, false, false, true, false, false, false, false, false, true, false,
];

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
    /// What is resident, by the scene data it came from.
    resident: Resident,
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

/// A mesh's data by identity: its vertex and index allocations, and its revision (bumped by an
/// edit through [`Scene::mesh_mut`]; a mesh edited in place otherwise keeps its key:
/// [`GpuScene::upload`] then uploads it again).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct MeshKey([u64; 5]);

impl MeshKey {
    fn of(scene: &Scene, index: usize) -> Self {
        let m = &scene.meshes[index];
        Self([
            m.vertices.as_ptr() as u64,
            m.vertices.len() as u64,
            m.indices.as_ptr() as u64,
            m.indices.len() as u64,
            scene.ids.meshes.revision(index),
        ])
    }
}

/// An image's texels by identity (as [`MeshKey`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct ImageKey([u64; 6]);

impl ImageKey {
    fn of(scene: &Scene, index: usize) -> Self {
        let i = &scene.images[index];
        let wide = i
            .rgba16
            .as_ref()
            .map_or([0, 0], |w| [w.as_ptr() as u64, w.len() as u64]);
        Self([
            i.rgba8.as_ptr() as u64,
            i.rgba8.len() as u64,
            wide[0],
            wide[1],
            i.width as u64,
            scene.ids.images.revision(index),
        ])
    }
}

/// What a material's texture slot binds: the image's data as uploaded for the slot, and the
/// sampler (with whether anisotropy is off).
type SlotKey = (ImageKey, Upload, SamplerInfo, bool);

/// What slot `k` of material `m` should bind in `scene` (None when absent).
fn slot_key(scene: &Scene, m: &Material, k: usize, (upload, no_aniso): (Upload, bool)) -> Option<SlotKey> {
    let t = m.textures()[k]?;
    (t.image < scene.images.len()).then(|| {
        (
            ImageKey::of(scene, t.image),
            upload,
            scene.samplers.get(t.sampler).copied().unwrap_or_default(),
            no_aniso,
        )
    })
}

/// Free ranges of a buffer, in elements; a freed range is reused once the timeline value it was
/// freed at has completed.
#[derive(Debug, Default)]
struct Space {
    capacity: u64,
    /// (start, length, reusable once this value completed), sorted by start.
    free: Vec<(u64, u64, u64)>,
}

impl Space {
    fn alloc(&mut self, n: u64, completed: u64) -> Option<u64> {
        if n == 0 {
            return Some(0);
        }
        // Ranges whose frames completed are free alike, and merge with their free neighbours.
        for f in &mut self.free {
            if f.2 <= completed {
                f.2 = 0;
            }
        }
        self.merge();
        let k = self.free.iter().position(|&(_, len, tag)| len >= n && tag == 0)?;
        let (start, len, tag) = self.free[k];
        if len == n {
            self.free.remove(k);
        } else {
            self.free[k] = (start + n, len - n, tag);
        }
        Some(start)
    }

    fn release(&mut self, start: u64, n: u64, tag: u64) {
        if n == 0 {
            return;
        }
        let k = self.free.partition_point(|f| f.0 < start);
        self.free.insert(k, (start, n, tag));
        self.merge();
    }

    /// Merges neighbouring ranges that become reusable at the same value.
    fn merge(&mut self) {
        let mut merged: Vec<(u64, u64, u64)> = Vec::with_capacity(self.free.len());
        for f in self.free.drain(..) {
            match merged.last_mut() {
                Some(last) if last.0 + last.1 == f.0 && last.2 == f.2 => last.1 += f.1,
                _ => merged.push(f),
            }
        }
        self.free = merged;
    }

    /// Grows to `capacity`: the new tail is free at once.
    fn grow(&mut self, capacity: u64) {
        let old = self.capacity;
        self.capacity = capacity;
        self.release(old, capacity - old, 0);
    }

    /// Elements free now (their frames completed).
    fn free_elements(&self, completed: u64) -> u64 {
        self.free.iter().filter(|f| f.2 <= completed).map(|f| f.1).sum()
    }
}

/// A resident mesh: where it lives and its box.
#[derive(Debug, Clone, Copy)]
struct Placed {
    range: DrawRange,
    vertices: u64,
    bounds: (glam::Vec3, glam::Vec3),
}

/// What a [`GpuScene`] holds, by the scene data it came from.
#[derive(Default)]
struct Resident {
    meshes: HashMap<MeshKey, Placed>,
    /// Per mesh of the scene (its order), its key: `ranges` follow it.
    mesh_keys: Vec<MeshKey>,
    /// Per material of the scene, per texture slot: what `bindings` binds there (None: the
    /// slot's default, for an absent texture or one the upload budget left pending).
    slot_keys: Vec<[Option<SlotKey>; TEX_SLOTS]>,
    vertex_space: Space,
    index_space: Space,
    /// Per texture (before the defaults), its image and upload.
    texture_keys: Vec<(ImageKey, Upload)>,
    /// Per sampler (before the default), its description.
    sampler_keys: Vec<(SamplerInfo, bool)>,
    /// The materials the table was written from, and its bytes.
    materials: Vec<Material>,
    material_bytes: Vec<u8>,
    /// Whether the vertex buffer is a storage buffer too (skinning writes it).
    storage: bool,
}

/// What one [`GpuScene::sync`] (or upload) sent to the GPU.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Uploaded {
    /// Meshes uploaded (new or changed) and their bytes (vertices and indices).
    pub meshes: usize,
    /// Bytes of mesh data uploaded.
    pub mesh_bytes: u64,
    /// Meshes whose ranges were freed.
    pub meshes_freed: usize,
    /// Textures uploaded and their level-0 bytes.
    pub textures: usize,
    /// Bytes of texels uploaded (the given levels; generated mips are made on the GPU).
    pub texture_bytes: u64,
    /// Textures freed.
    pub textures_freed: usize,
    /// Texture slots left for a later sync by the upload budget (drawn with their slot's neutral
    /// default meanwhile).
    pub textures_pending: usize,
    /// Bytes of the material table when it was rewritten (0: unchanged).
    pub material_bytes: u64,
    /// Whether a shared buffer grew (its contents copied on the GPU) and by how many bytes.
    pub grown_bytes: u64,
}

impl Uploaded {
    /// Every byte sent from the host.
    pub fn bytes(&self) -> u64 {
        self.mesh_bytes + self.texture_bytes + self.material_bytes
    }
}

impl std::fmt::Display for Uploaded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} KiB uploaded ({} meshes {} KiB, {} textures {} KiB, materials {} KiB), {} meshes and {} textures freed",
            self.bytes().div_ceil(1024),
            self.meshes,
            self.mesh_bytes.div_ceil(1024),
            self.textures,
            self.texture_bytes.div_ceil(1024),
            self.material_bytes.div_ceil(1024),
            self.meshes_freed,
            self.textures_freed
        )?;
        if self.grown_bytes > 0 {
            write!(f, ", buffers grown by {} KiB", self.grown_bytes.div_ceil(1024))?;
        }
        if self.textures_pending > 0 {
            write!(f, ", {} texture slots pending", self.textures_pending)?;
        }
        Ok(())
    }
}

const VERTEX_SIZE: u64 = std::mem::size_of::<Vertex>() as u64;

/// The vertex buffer's usage (a storage buffer too when skinning writes it).
fn vertex_usage(storage: bool) -> vk::BufferUsageFlags {
    if storage {
        vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER
    } else {
        vk::BufferUsageFlags::VERTEX_BUFFER
    }
}

/// Grows `buffer` (elements of `element` bytes, their ranges in `space`) by half, or by `need`
/// elements when that is more, its contents copied on the GPU; returns the bytes added.
fn grow(
    ctx: &Context,
    buffer: &mut Buffer,
    space: &mut Space,
    need: u64,
    element: u64,
    usage: vk::BufferUsageFlags,
) -> Result<u64> {
    let cap = space.capacity;
    let new_cap = (cap + cap / 2).max(cap + need);
    *buffer = ctx.grow_buffer(buffer, new_cap * element, usage)?;
    space.grow(new_cap);
    Ok((new_cap - cap) * element)
}

/// The box of a mesh's vertex positions (lo > hi without vertices).
fn bounds_of(m: &Mesh) -> (glam::Vec3, glam::Vec3) {
    m.vertices.iter().fold(
        (
            glam::Vec3::splat(f32::INFINITY),
            glam::Vec3::splat(f32::NEG_INFINITY),
        ),
        |(lo, hi), v| {
            let p = glam::Vec3::from(v.position);
            (lo.min(p), hi.max(p))
        },
    )
}

/// How each texture slot of `m` is uploaded (by its role), and whether it is sampled without
/// anisotropy.
fn slot_uploads(scene: &Scene, m: &Material) -> [(Upload, bool); TEX_SLOTS] {
    let refs = m.textures();
    std::array::from_fn(|k| {
        let upload = match k as u32 {
            config::TEX_BASE if m.alpha_mode == AlphaMode::Mask && m.alpha_mips == AlphaMips::Coverage => {
                Upload::Coverage(
                    m.alpha_cutoff.to_bits(),
                    refs[k]
                        .and_then(|r| scene.samplers.get(r.sampler))
                        .is_none_or(|s| s.min_linear),
                )
            }
            config::TEX_LIGHT_MAP => Upload::LinearNoMips,
            _ if SLOT_SRGB[k] => Upload::Srgb,
            _ => Upload::Linear,
        };
        // Height fields are read at an explicit LOD; a coverage-preserving cut-out's alpha must
        // be tested as its level holds it, and anisotropic taps average it (at 16x minification
        // the kept fraction fell 44% short with them, 0.3% without).
        let no_aniso = k as u32 == config::TEX_HEIGHT || matches!(upload, Upload::Coverage(..));
        (upload, no_aniso)
    })
}

/// Material `m` as the shaders read it.
fn material_gpu(m: &Material) -> MaterialGpu {
    let refs = m.textures();
    let mut flags = 0u32;
    let mut tex_coords = [[0.0f32; 4]; TEX_SLOTS.div_ceil(4)];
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
    MaterialGpu {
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
        params5: [
            m.clearcoat.factor,
            m.clearcoat.roughness,
            m.clearcoat.normal_scale,
            super::Clearcoat::F0,
        ],
        params6: m.sheen.color.extend(m.sheen.roughness).to_array(),
        tex_coords,
        uv_transforms,
    }
}

/// Checks what an upload of `scene` depends on, before anything is changed: object references,
/// texture references and image sizes, and the indices of the meshes `fresh` says are new.
fn validate(ctx: &Context, scene: &Scene, fresh: impl Fn(usize) -> bool) -> Result<()> {
    for (_, m) in scene.meshes.iter().enumerate().filter(|(i, _)| fresh(*i)) {
        if let Some(&bad) = m.indices.iter().find(|&&i| i as usize >= m.vertices.len()) {
            return Err(Error::Invalid(format!(
                "mesh `{}`: index {bad} out of range (vertex count {})",
                m.name,
                m.vertices.len()
            )));
        }
    }
    if scene
        .meshes
        .iter()
        .all(|m| m.vertices.is_empty() || m.indices.is_empty())
    {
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
    let max_dim = ctx.info().limits.max_image_dimension2_d;
    for r in scene.materials.iter().flat_map(|m| m.textures()).flatten() {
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
    }
    Ok(())
}

impl GpuScene {
    /// Uploads every mesh, image and material of `scene`.
    pub fn upload(ctx: &Context, scene: &Scene) -> Result<GpuScene> {
        validate(ctx, scene, |_| true)?;
        let storage = !scene.animations.skinned.is_empty();
        // Room for the scene as it is; the first mesh added grows the buffers.
        let vertex_count: u64 = scene.meshes.iter().map(|m| m.vertices.len() as u64).sum();
        let index_count: u64 = scene.meshes.iter().map(|m| m.indices.len() as u64).sum();
        let placeholder = |name: &str, usage, size: u64| {
            ctx.create_buffer(&crate::vk::BufferDesc {
                name: name.into(),
                size: size.max(4),
                usage: usage | vk::BufferUsageFlags::TRANSFER_DST | vk::BufferUsageFlags::TRANSFER_SRC,
                location: crate::vk::MemoryLocation::GpuOnly,
            })
        };
        let mut gpu = GpuScene {
            vertices: placeholder(
                "scene vertices",
                vertex_usage(storage),
                vertex_count * VERTEX_SIZE,
            )?,
            indices: placeholder(
                "scene indices",
                vk::BufferUsageFlags::INDEX_BUFFER,
                index_count * 4,
            )?,
            ranges: Vec::new(),
            mesh_bounds: Vec::new(),
            textures: Vec::new(),
            samplers: Vec::new(),
            materials: placeholder("materials", vk::BufferUsageFlags::UNIFORM_BUFFER, 4)?,
            material_stride: 0,
            bindings: Vec::new(),
            resident: Resident {
                storage,
                ..Default::default()
            },
        };
        gpu.resident.vertex_space.grow(vertex_count);
        gpu.resident.index_space.grow(index_count);
        gpu.sync(ctx, scene)?;
        Ok(gpu)
    }

    /// Whether the GPU holds `scene` as it is (the same mesh and image data, samplers and
    /// materials): when not, [`GpuScene::sync`] brings it up to date.
    pub fn is_current(&self, scene: &Scene) -> bool {
        let r = &self.resident;
        r.mesh_keys.len() == scene.meshes.len()
            && r.mesh_keys
                .iter()
                .enumerate()
                .all(|(i, k)| *k == MeshKey::of(scene, i))
            && scene.materials == r.materials
            && (r.storage || scene.animations.skinned.is_empty())
            && r.slot_keys.len() == scene.materials.len()
            && scene.materials.iter().zip(&r.slot_keys).all(|(m, keys)| {
                let uploads = slot_uploads(scene, m);
                (0..TEX_SLOTS).all(|k| keys[k] == slot_key(scene, m, k, uploads[k]))
            })
    }

    /// Brings the GPU up to date with `scene`, uploading only what is new: meshes and images not
    /// resident are uploaded (into free ranges of the shared buffers, which grow when they are
    /// full), those the scene no longer holds are freed (their ranges reused once the frames in
    /// flight complete), and the material table is rewritten when it changed. Nothing waits for
    /// the GPU. On an error (a bad index, a missing image, an image over the device limit) nothing
    /// is changed.
    pub fn sync(&mut self, ctx: &Context, scene: &Scene) -> Result<Uploaded> {
        self.sync_within(ctx, scene, None)
    }

    /// [`GpuScene::sync`] uploading at most `texture_budget` bytes of texels (None: no limit; at
    /// least one new texture either way, so that a sync always makes progress). A texture left
    /// out is drawn with its slot's neutral default (white, the flat normal, black emission) and
    /// counted in [`Uploaded::textures_pending`]; the scene is not current until it is resident,
    /// so the next sync goes on with it. Large uploads (a model's 2048² textures) are spread over
    /// frames this way instead of delaying one.
    pub fn sync_within(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        texture_budget: Option<u64>,
    ) -> Result<Uploaded> {
        let resident_meshes = &self.resident.meshes;
        validate(ctx, scene, |i| {
            !resident_meshes.contains_key(&MeshKey::of(scene, i))
        })?;
        let mut up = Uploaded::default();
        let completed = ctx.completed_value()?;
        // Frames submitted so far may read what is freed now.
        let freed_at = ctx.submitted_value() + 1;

        // Meshes: free the ranges of those gone, place the new ones.
        let wanted: HashSet<MeshKey> = (0..scene.meshes.len()).map(|i| MeshKey::of(scene, i)).collect();
        let r = &mut self.resident;
        let gone: Vec<MeshKey> = r.meshes.keys().filter(|k| !wanted.contains(k)).copied().collect();
        for k in gone {
            let p = r.meshes.remove(&k).expect("listed above");
            r.vertex_space
                .release(p.range.base_vertex as u64, p.vertices, freed_at);
            r.index_space
                .release(p.range.first_index as u64, p.range.index_count as u64, freed_at);
            up.meshes_freed += 1;
        }
        let mut fresh: Vec<(MeshKey, &Mesh)> = Vec::new();
        let mut seen = HashSet::new();
        for (i, m) in scene.meshes.iter().enumerate() {
            let k = MeshKey::of(scene, i);
            if !r.meshes.contains_key(&k) && seen.insert(k) {
                fresh.push((k, m));
            }
        }
        let need_v: u64 = fresh.iter().map(|m| m.1.vertices.len() as u64).sum();
        let need_i: u64 = fresh.iter().map(|m| m.1.indices.len() as u64).sum();
        // Grow a buffer whose free space cannot hold the new meshes (by half again, so meshes
        // added one by one grow it rarely), or the vertex buffer when skinning must write it.
        let skinned = !scene.animations.skinned.is_empty();
        let grow_v = r.vertex_space.free_elements(completed) < need_v || (skinned && !r.storage);
        if grow_v {
            r.storage |= skinned;
            up.grown_bytes += grow(
                ctx,
                &mut self.vertices,
                &mut r.vertex_space,
                need_v,
                VERTEX_SIZE,
                vertex_usage(r.storage),
            )?;
        }
        if r.index_space.free_elements(completed) < need_i {
            up.grown_bytes += grow(
                ctx,
                &mut self.indices,
                &mut r.index_space,
                need_i,
                4,
                vk::BufferUsageFlags::INDEX_BUFFER,
            )?;
        }
        let mut vertex_writes: Vec<(u64, &[u8])> = Vec::new();
        let mut index_writes: Vec<(u64, &[u8])> = Vec::new();
        for (key, m) in fresh {
            let (nv, ni) = (m.vertices.len() as u64, m.indices.len() as u64);
            // Free space may be split, or not yet reusable: grow until a range fits.
            let v = match r.vertex_space.alloc(nv, completed) {
                Some(v) => v,
                None => {
                    // The writes so far go to the buffer they were planned for (the growth
                    // copies them).
                    ctx.write_buffer_async(&self.vertices, &vertex_writes)?;
                    vertex_writes.clear();
                    up.grown_bytes += grow(
                        ctx,
                        &mut self.vertices,
                        &mut r.vertex_space,
                        nv,
                        VERTEX_SIZE,
                        vertex_usage(r.storage),
                    )?;
                    r.vertex_space
                        .alloc(nv, completed)
                        .expect("the new tail holds it")
                }
            };
            let i = match r.index_space.alloc(ni, completed) {
                Some(i) => i,
                None => {
                    ctx.write_buffer_async(&self.indices, &index_writes)?;
                    index_writes.clear();
                    up.grown_bytes += grow(
                        ctx,
                        &mut self.indices,
                        &mut r.index_space,
                        ni,
                        4,
                        vk::BufferUsageFlags::INDEX_BUFFER,
                    )?;
                    r.index_space.alloc(ni, completed).expect("the new tail holds it")
                }
            };
            vertex_writes.push((v * VERTEX_SIZE, bytemuck::cast_slice(&m.vertices)));
            index_writes.push((i * 4, bytemuck::cast_slice(&m.indices)));
            up.meshes += 1;
            up.mesh_bytes += nv * VERTEX_SIZE + ni * 4;
            r.meshes.insert(
                key,
                Placed {
                    range: DrawRange {
                        first_index: i as u32,
                        index_count: ni as u32,
                        base_vertex: v as i32,
                    },
                    vertices: nv,
                    bounds: bounds_of(m),
                },
            );
        }
        ctx.write_buffer_async(&self.vertices, &vertex_writes)?;
        ctx.write_buffer_async(&self.indices, &index_writes)?;
        self.ranges.clear();
        self.mesh_bounds.clear();
        r.mesh_keys.clear();
        for i in 0..scene.meshes.len() {
            let key = MeshKey::of(scene, i);
            let p = r.meshes[&key];
            self.ranges.push(p.range);
            self.mesh_bounds.push(p.bounds);
            r.mesh_keys.push(key);
        }

        self.sync_textures(ctx, scene, texture_budget, &mut up)?;

        // The material table, when a material changed.
        if scene.materials != self.resident.materials || self.material_stride == 0 {
            let mut table: Vec<MaterialGpu> = scene.materials.iter().map(material_gpu).collect();
            if table.is_empty() {
                table.push(bytemuck::Zeroable::zeroed());
            }
            // Each draw binds its material as a uniform block at the material's offset. The
            // shaders then read it at constant offsets, which every driver serves from its
            // constant path (llvmpipe before Mesa 23 loads a storage buffer lane by lane even at a
            // uniform index: about half the lighting pass's time went there).
            let align = ctx.info().limits.min_uniform_buffer_offset_alignment.max(1);
            let stride = (std::mem::size_of::<MaterialGpu>() as u64).div_ceil(align) * align;
            let mut bytes = vec![0u8; table.len() * stride as usize];
            for (i, m) in table.iter().enumerate() {
                let at = i * stride as usize;
                bytes[at..at + std::mem::size_of::<MaterialGpu>()].copy_from_slice(bytemuck::bytes_of(m));
            }
            if bytes != self.resident.material_bytes {
                // A new buffer: frames in flight keep reading the old one until they complete.
                self.materials =
                    ctx.upload_buffer("materials", vk::BufferUsageFlags::UNIFORM_BUFFER, &bytes)?;
                up.material_bytes = bytes.len() as u64;
                self.resident.material_bytes = bytes;
            }
            self.material_stride = stride;
            self.resident.materials = scene.materials.clone();
        }
        Ok(up)
    }

    /// The textures and samplers the materials use (resident ones kept, new ones uploaded, the
    /// rest freed), three 1x1 defaults after them, and every material's bindings.
    fn sync_textures(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        budget: Option<u64>,
        up: &mut Uploaded,
    ) -> Result<()> {
        let r = &mut self.resident;
        // The old textures and samplers by key (the defaults, last, are made again: 1x1 each).
        let mut old_textures: HashMap<(ImageKey, Upload), Image> =
            r.texture_keys.drain(..).zip(self.textures.drain(..)).collect();
        let mut old_samplers: HashMap<(SamplerInfo, bool), Sampler> =
            r.sampler_keys.drain(..).zip(self.samplers.drain(..)).collect();
        let mut texture_of: HashMap<(ImageKey, Upload), usize> = HashMap::new();
        let mut sampler_of: HashMap<(SamplerInfo, bool), usize> = HashMap::new();
        let aniso = if ctx.info().features.sampler_anisotropy {
            8.0
        } else {
            1.0
        };
        let mut slots = Vec::with_capacity(scene.materials.len());
        r.slot_keys.clear();
        for m in &scene.materials {
            let uploads = slot_uploads(scene, m);
            let mut b = [None; TEX_SLOTS];
            r.slot_keys.push([None; TEX_SLOTS]);
            for (k, (tex, (upload, no_aniso))) in m.textures().iter().zip(uploads).enumerate() {
                let Some(t) = tex else { continue };
                let img = &scene.images[t.image];
                let key = (ImageKey::of(scene, t.image), upload);
                let texture = match texture_of.get(&key) {
                    Some(&i) => i,
                    None => {
                        let image = match old_textures.remove(&key) {
                            Some(image) => image,
                            None => {
                                let bytes = match (&img.rgba16, upload) {
                                    (Some(w), Upload::Linear | Upload::LinearNoMips) => w.len() as u64 * 2,
                                    _ => img.rgba8.len() as u64,
                                };
                                if budget.is_some_and(|b| up.textures > 0 && up.texture_bytes + bytes > b) {
                                    // Left for a later sync: the slot binds its default.
                                    up.textures_pending += 1;
                                    continue;
                                }
                                up.textures += 1;
                                up.texture_bytes += bytes;
                                upload_image(ctx, img, upload)?
                            }
                        };
                        self.textures.push(image);
                        r.texture_keys.push(key);
                        texture_of.insert(key, self.textures.len() - 1);
                        self.textures.len() - 1
                    }
                };
                let info = scene.samplers.get(t.sampler).copied().unwrap_or_default();
                let skey = (info, no_aniso);
                let sampler = match sampler_of.get(&skey) {
                    Some(&s) => s,
                    None => {
                        let s = match old_samplers.remove(&skey) {
                            Some(s) => s,
                            None => ctx.create_sampler(
                                &format!("sampler {}", self.samplers.len()),
                                &sampler_desc(&info, if no_aniso { 1.0 } else { aniso }),
                            )?,
                        };
                        self.samplers.push(s);
                        r.sampler_keys.push(skey);
                        sampler_of.insert(skey, self.samplers.len() - 1);
                        self.samplers.len() - 1
                    }
                };
                b[k] = Some(Bound { texture, sampler });
                r.slot_keys.last_mut().expect("pushed above")[k] = slot_key(scene, m, k, uploads[k]);
            }
            slots.push(b);
        }
        // What is left of the old ones is no longer used (freed once frames in flight complete;
        // the old defaults were never keyed and go too).
        up.textures_freed += old_textures.len();
        drop(old_textures);
        drop(old_samplers);
        // Defaults for absent textures: every binding is written (lavapipe dereferences unwritten
        // ones). Each is the neutral input of its slot: white multiplies by one, the flat normal
        // bends nothing, h = 1 lies on the polygon, black emits and lights nothing.
        let defaults = [[255u8, 255, 255, 255], [128, 128, 255, 255], [0, 0, 0, 255]];
        let first_default = self.textures.len();
        for (i, px) in defaults.iter().enumerate() {
            let srgb = i != 1;
            self.textures
                .push(ctx.upload_texture(&format!("default texture {i}"), 1, 1, px, srgb, false)?);
        }
        self.samplers
            .push(ctx.create_sampler("default sampler", &SamplerDesc::default())?);
        let default_sampler = self.samplers.len() - 1;
        let (white, flat, black) = (first_default, first_default + 1, first_default + 2);
        let fallback: [usize; TEX_SLOTS] = [
            white, flat, white, black, white, white, white, white, black, white, white, flat, white, white,
        ];
        self.bindings = slots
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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Space;

    #[test]
    fn freed_ranges_wait_for_their_frames_then_merge_and_are_reused() {
        let mut s = Space::default();
        s.grow(100);
        let a = s.alloc(40, 0).unwrap();
        let b = s.alloc(40, 0).unwrap();
        assert_eq!((a, b), (0, 40));
        assert_eq!(s.alloc(30, 0), None, "20 left");
        // Freed at value 5: not reusable before it completes.
        s.release(a, 40, 5);
        assert_eq!(s.alloc(30, 4), None);
        assert_eq!(s.free_elements(4), 20);
        assert_eq!(s.alloc(30, 5), Some(0));
        // Neighbours freed at different values merge once both completed.
        s.release(0, 30, 7);
        s.release(b, 40, 8);
        assert_eq!(s.alloc(100, 7), None, "the second range is still in flight");
        assert_eq!(s.alloc(100, 8), Some(0), "all of it, merged: {:?}", s.free);
        assert_eq!(s.free_elements(8), 0);
        // Growing adds a free tail at once.
        s.grow(150);
        assert_eq!(s.alloc(50, 0), Some(100));
        assert_eq!(s.alloc(0, 0), Some(0), "an empty mesh takes no room");
    }
}
