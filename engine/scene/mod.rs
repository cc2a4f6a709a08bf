//! Scenes: meshes, materials, textures, a camera and lights; procedural builders, glTF import,
//! tangent frames and GPU upload.
//!
//! Conventions: right-handed, Y up, metres. Triangles wind counter-clockwise seen from their
//! front side; an object whose transform has a negative determinant is drawn with the opposite
//! winding. UV (0, 0) is the top-left of an image (the glTF convention).
#![forbid(unsafe_code)]

pub mod animation;
pub mod area_light;
pub mod cube;
pub mod export;
pub mod gltf;
mod gpu;
pub mod ids;
pub mod mips;
pub mod procedural;
pub mod tangent;

use glam::{Mat4, Vec2, Vec3, Vec4};

pub use gpu::{DrawRange, GpuScene, MaterialGpu, Uploaded, MAX_LIGHTS};
pub use ids::{Id, ImageId, LightId, MaterialId, MeshId, ObjectId, SamplerId};

/// Texture slots of a material (`TEX_BASE` .. `TEX_LIGHT_MAP` in `config.glsl`).
pub const TEX_SLOTS: usize = crate::shaders::config::TEX_SLOTS;

/// One vertex.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Vertex {
    /// Object-space position.
    pub position: [f32; 3],
    /// Object-space unit normal.
    pub normal: [f32; 3],
    /// First texture coordinate set.
    pub uv0: [f32; 2],
    /// Second texture coordinate set (light-map charts).
    pub uv1: [f32; 2],
    /// Unit tangent (xyz) and handedness w = ±1: bitangent = w · (normal × tangent).
    pub tangent: [f32; 4],
    /// Linear vertex colour (multiplies the base colour).
    pub color: [f32; 4],
}

impl Default for Vertex {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            normal: [0.0, 1.0, 0.0],
            uv0: [0.0; 2],
            uv1: [0.0; 2],
            tangent: [1.0, 0.0, 0.0, 1.0],
            color: [1.0; 4],
        }
    }
}

/// An indexed triangle mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Name, for errors and debug labels.
    pub name: String,
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Triangle list indices.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }
}

/// How alpha is used (glTF `alphaMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AlphaMode {
    /// Alpha ignored.
    #[default]
    Opaque,
    /// Discard below the cutoff.
    Mask,
    /// Blended over what is behind, drawn after opaque surfaces, back to front.
    Blend,
}

/// Texture coordinate transform (`KHR_texture_transform`): uv' = T · R · S · uv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvTransform {
    /// Offset.
    pub offset: [f32; 2],
    /// Rotation, radians (counter-clockwise in UV space).
    pub rotation: f32,
    /// Scale.
    pub scale: [f32; 2],
}

impl Default for UvTransform {
    fn default() -> Self {
        Self {
            offset: [0.0; 2],
            rotation: 0.0,
            scale: [1.0; 2],
        }
    }
}

impl UvTransform {
    /// The two rows of the 2x3 affine matrix.
    pub fn rows(&self) -> [[f32; 4]; 2] {
        let (s, c) = self.rotation.sin_cos();
        let [sx, sy] = self.scale;
        let [tx, ty] = self.offset;
        // Rotation as the extension defines it: [[c, s], [-s, c]] applied to (u, v).
        [[c * sx, s * sy, tx, 0.0], [-s * sx, c * sy, ty, 0.0]]
    }
}

/// A texture reference of a material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextureRef {
    /// Index into [`Scene::images`].
    pub image: usize,
    /// Index into [`Scene::samplers`].
    pub sampler: usize,
    /// Texture coordinate set (0 or 1).
    pub tex_coord: u32,
    /// UV transform.
    pub transform: UvTransform,
}

/// How a height field perturbs the normal (bump mapping, Blinn 1978).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BumpDiff {
    /// Forward differences of the height texture, one texel apart: (h(u + 1/W) − h(u)) · W.
    Forward,
    /// Central differences, one texel either side (second-order accurate).
    #[default]
    Central,
    /// Screen-space derivatives of the height (`dFdx`/`dFdy`, Mikkelsen 2010), no extra taps.
    Screen,
}

/// The space a normal map's vectors are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NormalSpace {
    /// Tangent space (glTF): x along the tangent, y along the bitangent, z along the normal.
    #[default]
    Tangent,
    /// Object space: the vector is the object's normal, transformed like vertex normals.
    Object,
}

/// How the height field displaces the texture coordinates seen through the polygon (the
/// parallax family; h = 1 on the polygon, h = 0 at depth S·L below, S the material's
/// `height_scale` in texture-coordinate units, L the world length of one unit of u).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParallaxMode {
    /// No displacement.
    #[default]
    None,
    /// Offset parallax: uv' = uv − (V_xy / V_z)(1 − h) S (Kaneko et al. 2001).
    Offset,
    /// Offset limiting: uv' = uv − V_xy (1 − h) S, no division by V_z (Welsh 2004).
    Limited,
    /// Steep parallax: uniform layers, the first layer below the surface (McGuire and McGuire
    /// 2005), no refinement.
    Steep,
    /// Parallax occlusion mapping: the linear search, then the secant between the last two
    /// layers (Tatarchuk 2006).
    Occlusion,
    /// Relief mapping: the linear search, then a binary search (Policarpo et al. 2005).
    Relief,
}

/// Self-shadowing of a parallax-mapped height field for the first light: a second march from
/// the hit toward the light.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParallaxShadows {
    /// None.
    #[default]
    Off,
    /// Lit or not: any sample of the field above the ray toward the light shadows.
    Hard,
    /// Penumbra-like: the deepest occlusion along the ray, weighted by how close to the hit it is
    /// (after Tatarchuk 2006).
    Soft,
}

/// The parallax family's knobs (see [`ParallaxMode`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parallax {
    /// The mode.
    pub mode: ParallaxMode,
    /// Linear-search layers from the polygon (h = 1) to depth S (h = 0) along the view ray;
    /// 0: between `min_steps` (facing) and `max_steps` (grazing) by the view angle.
    pub steps: u32,
    /// Layers at normal incidence when `steps` is 0.
    pub min_steps: u32,
    /// Layers at grazing incidence when `steps` is 0.
    pub max_steps: u32,
    /// Binary-search steps after the linear search (relief mapping).
    pub binary_steps: u32,
    /// Non-repeating material: fragments whose final coordinates leave [0, 1]² are discarded.
    pub clip: bool,
    /// Self-shadowing for the first light.
    pub shadows: ParallaxShadows,
}

/// The parallax family's quality knob (`texmap::quality`): linear-search layers (a scene without
/// parallax-mapped materials renders the same image at every value, and the calibrator leaves it
/// alone). The reference is 128 layers.
pub const PARALLAX_QUALITY: crate::knobs::Technique = crate::knobs::Technique {
    name: "parallax",
    knobs: &[crate::knobs::Knob {
        flag: "steps",
        values: &["4", "8", "16", "32"],
        reference: "128",
        passes: &[],
    }],
};

impl Default for Parallax {
    fn default() -> Self {
        Self {
            mode: ParallaxMode::None,
            steps: 0,
            min_steps: 8,
            max_steps: 32,
            binary_steps: 6,
            clip: false,
            shadows: ParallaxShadows::Off,
        }
    }
}

/// How the mip chain of an alpha-tested (MASK) base-colour texture is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AlphaMips {
    /// Box-filtered alpha like the colour: the cut-out thins and vanishes with distance.
    Plain,
    /// Coverage-preserving (Castaño 2010): each level's alpha is scaled so that the fraction of
    /// texels at or above the cutoff matches level 0.
    #[default]
    Coverage,
}

/// A material: glTF's metallic-roughness model (with `KHR_materials_specular`), shaded with the
/// glTF BRDF (GGX, Smith, Schlick: the specification's Appendix B), plus the engine's surface
/// techniques (light, height and object-space normal maps).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name.
    pub name: String,
    /// Linear base colour and alpha.
    pub base_color: Vec4,
    /// Base colour texture (sRGB).
    pub base_color_texture: Option<TextureRef>,
    /// Tangent-space normal map (linear).
    pub normal_texture: Option<TextureRef>,
    /// Normal map xy scale.
    pub normal_scale: f32,
    /// Ambient occlusion texture (linear, red channel).
    pub occlusion_texture: Option<TextureRef>,
    /// Occlusion strength.
    pub occlusion_strength: f32,
    /// Emissive colour.
    pub emissive: Vec3,
    /// Emissive texture (sRGB).
    pub emissive_texture: Option<TextureRef>,
    /// Metalness.
    pub metallic: f32,
    /// Perceptual roughness.
    pub roughness: f32,
    /// glTF `metallicRoughnessTexture` (linear): G scales the roughness, B the metalness.
    pub metallic_roughness_texture: Option<TextureRef>,
    /// `KHR_materials_specular`: specular strength factor.
    pub specular_factor: f32,
    /// `KHR_materials_specular`: specular colour factor.
    pub specular_color: Vec3,
    /// `KHR_materials_specular` `specularTexture` (linear): A scales the specular strength.
    pub specular_texture: Option<TextureRef>,
    /// `KHR_materials_specular` `specularColorTexture` (sRGB): RGB scales the specular colour.
    pub specular_color_texture: Option<TextureRef>,
    /// `KHR_materials_ior`: the dielectric's index of refraction (1.5: F₀ = 0.04); its F₀ is
    /// ((ior − 1) / (ior + 1))², scaled by the specular colour as `KHR_materials_specular` says.
    pub ior: f32,
    /// `KHR_materials_unlit`: the lit view shows the base colour alone (no lights, no shadows
    /// received, no environment).
    pub unlit: bool,
    /// The space of `normal_texture`'s vectors.
    pub normal_space: NormalSpace,
    /// Height field (linear, red channel, 8 or 16 bits): h in [0, 1], h = 1 on the polygon, high
    /// h outward. Read by bump mapping (and the parallax family).
    pub height_texture: Option<TextureRef>,
    /// Bump mapping: world height of h = 1 above h = 0 (0: no bump mapping).
    pub bump_scale: f32,
    /// Bump mapping: how the height's derivatives are taken.
    pub bump_diff: BumpDiff,
    /// Parallax depth S of the height field in texture-coordinate units.
    pub height_scale: f32,
    /// The parallax family: how the height field displaces the texture coordinates.
    pub parallax: Parallax,
    /// Light map (linear RGB irradiance, usually on TEXCOORD_1), times `light_map_scale`:
    /// multiplies the diffuse term in place of the lights baked into it.
    pub light_map: Option<TextureRef>,
    /// The irradiance a light-map code of 1.0 stands for.
    pub light_map_scale: f32,
    /// Mip chain of the base-colour texture's alpha when alpha-tested.
    pub alpha_mips: AlphaMips,
    /// Alpha mode.
    pub alpha_mode: AlphaMode,
    /// Alpha cutoff for [`AlphaMode::Mask`].
    pub alpha_cutoff: f32,
    /// Both faces are drawn and lit.
    pub double_sided: bool,
    /// Procedural checker frequency over UV0 (0: none); for embedded scenes.
    pub checker: f32,
    /// `KHR_materials_clearcoat`: a clear coat over the material (none at factor 0).
    pub clearcoat: Clearcoat,
    /// `KHR_materials_sheen`: a sheen over the material (none at colour 0).
    pub sheen: Sheen,
    /// The material extensions of the file's material that the engine does not implement (named
    /// in the scene's warnings too; drawn without them).
    pub ignored_extensions: Vec<String>,
}

/// `KHR_materials_clearcoat`: a clear dielectric coat (IOR 1.5) over the material, lit as a
/// second GGX specular layer with its own roughness and normal. The layers under it (emission
/// included) are weighted by 1 − factor · F_c(n_c · v), F_c Schlick's Fresnel of F₀ 0.04; the
/// coat's lobe by factor · F_c (the specification's `fresnel_coat`).
#[derive(Debug, Clone, PartialEq)]
pub struct Clearcoat {
    /// `clearcoatFactor` (0: no coat).
    pub factor: f32,
    /// `clearcoatRoughness` (perceptual).
    pub roughness: f32,
    /// `clearcoatTexture` (linear): R scales the factor.
    pub texture: Option<TextureRef>,
    /// `clearcoatRoughnessTexture` (linear): G scales the roughness.
    pub roughness_texture: Option<TextureRef>,
    /// `clearcoatNormalTexture` (tangent space, linear): the coat's own normal; without it the
    /// coat follows the geometric normal, not the base's normal map.
    pub normal_texture: Option<TextureRef>,
    /// The coat's normal map xy scale.
    pub normal_scale: f32,
}

impl Default for Clearcoat {
    fn default() -> Self {
        Self {
            factor: 0.0,
            roughness: 0.0,
            texture: None,
            roughness_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
        }
    }
}

/// `KHR_materials_sheen`: the back-scattering of cloth fibres, the "Charlie" sheen lobe
/// (Estevez and Kulla 2017) in `color` over the material, whose layers are scaled by what the
/// lobe's albedo leaves (the extension's albedo scaling); under the clear coat, if any.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sheen {
    /// `sheenColorFactor` (linear; black: no sheen).
    pub color: Vec3,
    /// `sheenRoughnessFactor` (α = roughness²).
    pub roughness: f32,
    /// `sheenColorTexture` (sRGB): RGB scales the colour.
    pub color_texture: Option<TextureRef>,
    /// `sheenRoughnessTexture` (linear): A scales the roughness.
    pub roughness_texture: Option<TextureRef>,
}

impl Sheen {
    /// Whether the material has a sheen at all.
    pub fn is_on(&self) -> bool {
        self.color.max_element() > 0.0
    }
}

impl Clearcoat {
    /// The coat's F₀: ((1.5 − 1) / (1.5 + 1))² = 0.04 (the specification's fixed IOR).
    pub const F0: f32 = 0.04;

    /// Whether the material has a coat at all.
    pub fn is_on(&self) -> bool {
        self.factor > 0.0
    }
}

impl Material {
    /// The dielectric F₀ of [`Material::ior`] before the specular colour: ((ior − 1) / (ior + 1))²
    /// (`KHR_materials_ior`; 0.04 at the default 1.5, 1 at the extension's special value 0).
    pub fn ior_f0(&self) -> f32 {
        let r = (self.ior - 1.0) / (self.ior + 1.0);
        r * r
    }
}

impl Default for Material {
    fn default() -> Self {
        Self {
            name: String::new(),
            base_color: Vec4::new(0.8, 0.8, 0.8, 1.0),
            base_color_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            occlusion_texture: None,
            occlusion_strength: 1.0,
            emissive: Vec3::ZERO,
            emissive_texture: None,
            metallic: 0.0,
            roughness: 0.5,
            metallic_roughness_texture: None,
            specular_factor: 1.0,
            specular_color: Vec3::ONE,
            specular_texture: None,
            specular_color_texture: None,
            ior: 1.5,
            unlit: false,
            normal_space: NormalSpace::Tangent,
            height_texture: None,
            bump_scale: 0.0,
            bump_diff: BumpDiff::Central,
            height_scale: 0.0,
            parallax: Parallax::default(),
            light_map: None,
            light_map_scale: 1.0,
            alpha_mips: AlphaMips::Coverage,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
            checker: 0.0,
            clearcoat: Clearcoat::default(),
            sheen: Sheen::default(),
            ignored_extensions: Vec::new(),
        }
    }
}

impl Material {
    /// A plain coloured material.
    pub fn color(name: &str, rgb: Vec3, roughness: f32) -> Self {
        Self {
            name: name.to_string(),
            base_color: rgb.extend(1.0),
            roughness,
            ..Default::default()
        }
    }

    /// The texture slots in shader order (`TEX_BASE` ..): what each one samples.
    pub fn textures(&self) -> [Option<&TextureRef>; TEX_SLOTS] {
        [
            self.base_color_texture.as_ref(),
            self.normal_texture.as_ref(),
            self.occlusion_texture.as_ref(),
            self.emissive_texture.as_ref(),
            self.metallic_roughness_texture.as_ref(),
            self.specular_texture.as_ref(),
            self.specular_color_texture.as_ref(),
            self.height_texture.as_ref(),
            self.light_map.as_ref(),
            self.clearcoat.texture.as_ref(),
            self.clearcoat.roughness_texture.as_ref(),
            self.clearcoat.normal_texture.as_ref(),
            self.sheen.color_texture.as_ref(),
            self.sheen.roughness_texture.as_ref(),
        ]
    }

    /// Mutable [`Material::textures`].
    pub fn textures_mut(&mut self) -> [&mut Option<TextureRef>; TEX_SLOTS] {
        [
            &mut self.base_color_texture,
            &mut self.normal_texture,
            &mut self.occlusion_texture,
            &mut self.emissive_texture,
            &mut self.metallic_roughness_texture,
            &mut self.specular_texture,
            &mut self.specular_color_texture,
            &mut self.height_texture,
            &mut self.light_map,
            &mut self.clearcoat.texture,
            &mut self.clearcoat.roughness_texture,
            &mut self.clearcoat.normal_texture,
            &mut self.sheen.color_texture,
            &mut self.sheen.roughness_texture,
        ]
    }

    /// A perfect mirror in this engine's terms: metallic 1, roughness 0.
    pub fn is_mirror(&self) -> bool {
        self.metallic >= 1.0 && self.roughness <= 0.0
    }
}

/// Texture filtering and wrapping (glTF sampler).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SamplerInfo {
    /// Magnification filter linear (else nearest).
    pub mag_linear: bool,
    /// Minification filter linear (else nearest).
    pub min_linear: bool,
    /// Mip filter linear (else nearest); `None`: no mips used.
    pub mip_linear: Option<bool>,
    /// Wrap in u and v.
    pub wrap: [Wrap; 2],
}

impl Default for SamplerInfo {
    fn default() -> Self {
        Self {
            mag_linear: true,
            min_linear: true,
            mip_linear: Some(true),
            wrap: [Wrap::Repeat; 2],
        }
    }
}

/// Texture wrap mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// Repeat.
    Repeat,
    /// Mirrored repeat.
    MirroredRepeat,
    /// Clamp to edge.
    Clamp,
}

/// A decoded image: RGBA8, row-major from the top row, and the 16-bit original when the source
/// had more than 8 bits per channel (height fields, light maps).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImageData {
    /// Name (file or element), for errors.
    pub name: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGBA8 pixels.
    pub rgba8: Vec<u8>,
    /// RGBA16 pixels of a 16-bit source (linear uses are uploaded from these).
    pub rgba16: Option<Vec<u16>>,
}

impl ImageData {
    /// An 8-bit image.
    pub fn rgba8(name: &str, width: u32, height: u32, rgba8: Vec<u8>) -> Self {
        Self {
            name: name.to_string(),
            width,
            height,
            rgba8,
            rgba16: None,
        }
    }

    /// A 16-bit image (the 8-bit version derived by rounding).
    pub fn rgba16(name: &str, width: u32, height: u32, rgba16: Vec<u16>) -> Self {
        let rgba8 = rgba16
            .iter()
            .map(|&c| ((c as u32 * 255 + 32767) / 65535) as u8)
            .collect();
        Self {
            name: name.to_string(),
            width,
            height,
            rgba8,
            rgba16: Some(rgba16),
        }
    }

    /// Decodes `image` keeping 16 bits per channel when it has them.
    pub fn from_dynamic(name: &str, image: image::DynamicImage) -> Self {
        use image::DynamicImage as D;
        let (w, h) = (image.width(), image.height());
        match image {
            D::ImageLuma16(_) | D::ImageLumaA16(_) | D::ImageRgb16(_) | D::ImageRgba16(_) => {
                Self::rgba16(name, w, h, image.to_rgba16().into_raw())
            }
            other => Self::rgba8(name, w, h, other.to_rgba8().into_raw()),
        }
    }

    /// Channel `c` (0 red .. 3 alpha) of texel (x, y) in [0, 1], at 16 bits when available.
    pub fn channel(&self, x: u32, y: u32, c: usize) -> f32 {
        let i = (y as usize * self.width as usize + x as usize) * 4 + c;
        match &self.rgba16 {
            Some(v) => v.get(i).map_or(0.0, |&c| c as f32 / 65535.0),
            None => self.rgba8.get(i).map_or(0.0, |&c| c as f32 / 255.0),
        }
    }
}

/// A mesh placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Name.
    pub name: String,
    /// Index into [`Scene::meshes`].
    pub mesh: usize,
    /// Index into [`Scene::materials`].
    pub material: usize,
    /// Object-to-world transform.
    pub transform: Mat4,
    /// The glTF node it came from (the primitives of one mesh node share it).
    pub node: Option<usize>,
}

/// Where [`Scene::merge`] put a scene's objects and clips.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Merged {
    /// The merged scene's objects.
    pub objects: std::ops::Range<usize>,
    /// Its clips.
    pub clips: std::ops::Range<usize>,
}

/// A perspective camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Near plane distance.
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
}

impl Camera {
    /// World-to-view matrix.
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up)
    }

    /// View-to-clip matrix for Vulkan (Y down, depth 0..1) at `aspect` = width / height.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        glam::camera::rh::proj::vulkan::perspective(self.fov_y, aspect, self.near, self.far)
    }

    /// View-projection of a perturbed sub-frame at `extent` (width, height), and the eye it
    /// sees from (for shading).
    ///
    /// `shift.pixel` moves the image by a sub-pixel offset (pixels, +x right, +y down: the
    /// accumulation buffer's anti-aliasing jitter). `shift.lens` moves the eye by (right, up)
    /// world units in the camera's right/up plane while the window stays fixed on the plane of
    /// focus at distance `shift.focus` along the view direction (the classic off-axis frustum
    /// shift of a thin lens): a point on that plane lands on the same pixel for every lens
    /// offset, a point at distance d moves by `lens · P00 · (1/focus − 1/d)` in NDC.
    pub fn shifted_view_proj(&self, extent: (u32, u32), shift: &CameraShift) -> (Mat4, Vec3) {
        let view = self.view();
        let aspect = extent.0 as f32 / extent.1.max(1) as f32;
        let proj = self.projection(aspect);
        let inv = view.inverse();
        let right = inv.x_axis.truncate();
        let up = inv.y_axis.truncate();
        let eye = self.eye + right * shift.lens.x + up * shift.lens.y;
        let view = Mat4::from_translation(-shift.lens.extend(0.0)) * view;
        let focus = shift.focus.max(1e-6);
        let ndc = Vec2::new(
            2.0 * shift.pixel.x / extent.0.max(1) as f32 + proj.x_axis.x * shift.lens.x / focus,
            2.0 * shift.pixel.y / extent.1.max(1) as f32 + proj.y_axis.y * shift.lens.y / focus,
        );
        // clip' = clip + (ndc.x, ndc.y, 0, 0) · clip.w: a translation of the image after division.
        let s = Mat4::from_cols(Vec4::X, Vec4::Y, Vec4::Z, Vec4::new(ndc.x, ndc.y, 0.0, 1.0));
        (s * proj * view, eye)
    }

    /// Distance from the eye to the target (the default plane of focus).
    pub fn target_distance(&self) -> f32 {
        (self.target - self.eye).length()
    }

    /// A camera that frames the bounding sphere of `bounds` (min, max) from the front, a little
    /// above (looking along −Z, 10° down, as glTF viewers show a file without a camera: a model's
    /// front faces +Z).
    pub fn framing(bounds: (Vec3, Vec3), fov_y: f32) -> Camera {
        let (lo, hi) = bounds;
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        let dist = radius / (fov_y * 0.5).sin() * 1.1;
        let down = 10f32.to_radians();
        let dir = Vec3::new(0.0, down.sin(), down.cos());
        Camera {
            eye: center + dir * dist,
            target: center,
            up: Vec3::Y,
            fov_y,
            near: (dist - radius).max(dist * 1e-3),
            far: dist + radius * 2.0,
        }
    }
}

/// A sub-frame's perturbation of the camera (see [`Camera::shifted_view_proj`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CameraShift {
    /// Sub-pixel image offset in pixels (+x right, +y down).
    pub pixel: Vec2,
    /// Eye offset in world units along the camera's right and up axes (a point on the lens).
    pub lens: Vec2,
    /// Distance of the plane of focus (used when `lens` is not zero).
    pub focus: f32,
}

/// A light (`KHR_lights_punctual` semantics: directional in lux, point and spot in candela).
///
/// `color` is the linear colour times the intensity, in these units:
///
/// | light | unit of `color` | constructors | what 1 unit does |
/// |---|---|---|---|
/// | [`Light::Directional`] | lux (lm/m², illuminance on a surface facing it) | [`Light::directional_lux`], [`Light::sun`] | a white Lambertian surface facing it reflects radiance 1/π |
/// | [`Light::Point`] | candela (lm/sr, intensity) | [`Light::point_candela`], [`Light::point_lumens`] (cd = lm / 4π) | 1 lux on a surface facing it at 1 m (inverse-square falloff, ended smoothly at `range`) |
/// | [`Light::Spot`] | candela | [`Light::spot_candela`], [`Light::spot_lumens`] (cd = lm / 4π) | as a point light, inside the inner cone |
///
/// A spot light given in lumens is converted as a point light of that power masked by its cone
/// (`KHR_lights_punctual`'s convention), so narrowing the cone does not brighten it. The
/// display transform shows radiance × exposure (exposure 1 by default): a white floor under a
/// π-lux sun is displayed at 1.0. The embedded scenes give colours in those "Lambertian
/// units" ([`crate::scene::procedural::lambertian_units`], ×π); [`Scene::lights`] and
/// [`crate::scene::procedural::SceneBuilder::light`] take the photometric units above, and
/// glTF files' lights are read in them unchanged. [`Scene::ambient`] is radiance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Parallel light from `direction` (unit vector from the scene toward the light).
    Directional {
        /// Toward the light.
        direction: Vec3,
        /// Linear colour times intensity.
        color: Vec3,
        /// Whether a shadow technique renders a shadow map for it.
        casts_shadows: bool,
    },
    /// Omnidirectional light.
    Point {
        /// Position.
        position: Vec3,
        /// Linear colour times intensity.
        color: Vec3,
        /// Distance where the light's influence ends (None: infinite).
        range: Option<f32>,
        /// Whether a shadow technique renders a shadow map for it.
        casts_shadows: bool,
    },
    /// Cone light.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit direction the light points to.
        direction: Vec3,
        /// Linear colour times intensity.
        color: Vec3,
        /// Range (None: infinite).
        range: Option<f32>,
        /// Angle from the axis where falloff starts, radians.
        inner_cone: f32,
        /// Angle from the axis where the light ends, radians.
        outer_cone: f32,
        /// Whether a shadow technique renders a shadow map for it.
        casts_shadows: bool,
    },
}

impl Light {
    /// Whether a shadow technique renders a shadow map for this light.
    pub fn casts_shadows(&self) -> bool {
        match *self {
            Light::Directional { casts_shadows, .. }
            | Light::Point { casts_shadows, .. }
            | Light::Spot { casts_shadows, .. } => casts_shadows,
        }
    }

    /// Linear colour times intensity.
    pub fn color(&self) -> Vec3 {
        match *self {
            Light::Directional { color, .. } | Light::Point { color, .. } | Light::Spot { color, .. } => {
                color
            }
        }
    }

    /// The same light with colour × intensity `color`.
    pub fn with_color(mut self, new: Vec3) -> Light {
        match &mut self {
            Light::Directional { color, .. } | Light::Point { color, .. } | Light::Spot { color, .. } => {
                *color = new
            }
        }
        self
    }

    /// A shadow-casting directional light from `direction` (toward the light): linear `color`
    /// times `lux` (illuminance on a surface facing it).
    pub fn directional_lux(direction: Vec3, color: Vec3, lux: f32) -> Light {
        Light::sun(direction, color * lux)
    }

    /// A shadow-casting point light at `position`: linear `color` times `candela` (luminous
    /// intensity), no range.
    pub fn point_candela(position: Vec3, color: Vec3, candela: f32) -> Light {
        Light::Point {
            position,
            color: color * candela,
            range: None,
            casts_shadows: true,
        }
    }

    /// A point light of luminous power `lumens` (candela = lumens / 4π).
    pub fn point_lumens(position: Vec3, color: Vec3, lumens: f32) -> Light {
        Light::point_candela(position, color, lumens / (4.0 * std::f32::consts::PI))
    }

    /// A shadow-casting spot light at `position` pointing along `direction`: linear `color`
    /// times `candela` on its axis, full inside `inner_cone` and ending at `outer_cone`
    /// (radians from the axis; `inner_cone` is clamped to `outer_cone`), no range.
    pub fn spot_candela(
        position: Vec3,
        direction: Vec3,
        color: Vec3,
        candela: f32,
        inner_cone: f32,
        outer_cone: f32,
    ) -> Light {
        Light::Spot {
            position,
            direction: direction.normalize_or(Vec3::NEG_Y),
            color: color * candela,
            range: None,
            inner_cone: inner_cone.min(outer_cone),
            outer_cone,
            casts_shadows: true,
        }
    }

    /// A spot light of luminous power `lumens`, converted as a point light of that power masked
    /// by its cone (candela = lumens / 4π, `KHR_lights_punctual`'s convention).
    pub fn spot_lumens(
        position: Vec3,
        direction: Vec3,
        color: Vec3,
        lumens: f32,
        inner_cone: f32,
        outer_cone: f32,
    ) -> Light {
        let cd = lumens / (4.0 * std::f32::consts::PI);
        Light::spot_candela(position, direction, color, cd, inner_cone, outer_cone)
    }

    /// A shadow-casting directional light from `direction` (toward the light); `color` in lux.
    pub fn sun(direction: Vec3, color: Vec3) -> Light {
        Light::Directional {
            direction: direction.normalize_or(Vec3::Y),
            color,
            casts_shadows: true,
        }
    }
}

/// Whether a light's direct contribution is baked into the light maps, evaluated live, or both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LightBake {
    /// Evaluated every frame only (the default).
    #[default]
    Live,
    /// Baked into the light maps: surfaces with a light map do not also evaluate it live
    /// (surfaces without one still do).
    Baked,
    /// Baked and also evaluated live (a debugging aid: light-mapped surfaces get it twice).
    Both,
}

impl LightBake {
    /// Whether the baker includes the light.
    pub fn is_baked(self) -> bool {
        self != LightBake::Live
    }
}

/// Everything a frame draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Meshes.
    pub meshes: Vec<Mesh>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Decoded images.
    pub images: Vec<ImageData>,
    /// Samplers.
    pub samplers: Vec<SamplerInfo>,
    /// Placed objects.
    pub objects: Vec<Object>,
    /// Lights, in scene order.
    pub lights: Vec<Light>,
    /// Per light (scene order), whether it is baked into the light maps; lights past the end
    /// of the list are [`LightBake::Live`].
    pub light_bake: Vec<LightBake>,
    /// Camera.
    pub camera: Camera,
    /// Constant ambient light: the radiance of a uniform environment (a white Lambertian surface
    /// reflects it unchanged), used where image-based lighting is off.
    pub ambient: Vec3,
    /// What the importer had to work around (documented fallbacks), one line each.
    pub warnings: Vec<String>,
    /// The node hierarchy and animation clips of an animated file (empty otherwise):
    /// [`Scene::animate`] poses the objects at a time.
    pub animations: animation::Animations,
    /// The stable ids of the lists' elements ([`ids`]; kept by the scene's own methods, opaque
    /// to everything else: a scene literal takes the default, `..Default::default()`).
    pub ids: ids::Registry,
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            meshes: Vec::new(),
            materials: Vec::new(),
            images: Vec::new(),
            samplers: Vec::new(),
            objects: Vec::new(),
            lights: Vec::new(),
            light_bake: Vec::new(),
            camera: Camera::framing((Vec3::splat(-1.0), Vec3::splat(1.0)), 45f32.to_radians()),
            ambient: Vec3::splat(0.1),
            warnings: Vec::new(),
            animations: animation::Animations::default(),
            ids: ids::Registry::default(),
        }
    }
}

impl Scene {
    /// Adds a mesh; returns its id.
    pub fn add_mesh(&mut self, mesh: Mesh) -> MeshId {
        self.meshes.push(mesh);
        self.mesh_id(self.meshes.len() - 1).expect("just added")
    }

    /// Adds a material; returns its id.
    pub fn add_material(&mut self, material: Material) -> MaterialId {
        self.materials.push(material);
        self.material_id(self.materials.len() - 1).expect("just added")
    }

    /// Adds an image; returns its id (a material refers to it through [`Scene::texture`]).
    pub fn add_image(&mut self, image: ImageData) -> ImageId {
        self.images.push(image);
        self.image_id(self.images.len() - 1).expect("just added")
    }

    /// Adds a sampler; returns its id.
    pub fn add_sampler(&mut self, sampler: SamplerInfo) -> SamplerId {
        self.samplers.push(sampler);
        self.sampler_id(self.samplers.len() - 1).expect("just added")
    }

    /// Adds a light (live, not baked); returns its id.
    pub fn add_light(&mut self, light: Light) -> LightId {
        self.lights.push(light);
        self.light_id(self.lights.len() - 1).expect("just added")
    }

    /// Places `mesh` with `material`; returns the object's id. An id no longer in the scene
    /// leaves the object referring to nothing: the next upload fails, naming the object.
    pub fn add_object(
        &mut self,
        name: &str,
        mesh: MeshId,
        material: MaterialId,
        transform: Mat4,
    ) -> ObjectId {
        let (mesh, material) = (
            self.mesh_index(mesh).unwrap_or(usize::MAX),
            self.material_index(material).unwrap_or(usize::MAX),
        );
        self.objects.push(Object {
            name: name.to_string(),
            mesh,
            material,
            transform,
            node: None,
        });
        self.object_id(self.objects.len() - 1).expect("just added")
    }

    /// A texture slot's reference to `image` sampled by `sampler` (None when either is no longer
    /// in the scene), with the first texture-coordinate set and no transform.
    pub fn texture(&self, image: ImageId, sampler: SamplerId) -> Option<TextureRef> {
        Some(TextureRef {
            image: self.image_index(image)?,
            sampler: self.sampler_index(sampler)?,
            tex_coord: 0,
            transform: UvTransform::default(),
        })
    }

    /// Removes a mesh by id (the objects' mesh indices past it are renumbered); refused, naming
    /// them, while objects use it.
    pub fn remove_mesh(&mut self, id: MeshId) -> crate::Result<Mesh> {
        let p = self.mesh_index(id).ok_or_else(|| gone("mesh", id))?;
        let users = self
            .objects
            .iter()
            .filter(|o| o.mesh == p)
            .map(|o| o.name.as_str());
        in_use("mesh", &self.meshes[p].name, "objects", users)?;
        self.ids.meshes.sync(self.meshes.len());
        self.ids.meshes.remove(p);
        let mesh = self.meshes.remove(p);
        for o in &mut self.objects {
            o.mesh -= usize::from(o.mesh > p && o.mesh != usize::MAX);
        }
        for s in &mut self.animations.skinned {
            s.mesh -= usize::from(s.mesh > p);
        }
        Ok(mesh)
    }

    /// Removes a material by id (the objects' material indices past it are renumbered);
    /// refused, naming them, while objects use it.
    pub fn remove_material(&mut self, id: MaterialId) -> crate::Result<Material> {
        let p = self.material_index(id).ok_or_else(|| gone("material", id))?;
        let users = self
            .objects
            .iter()
            .filter(|o| o.material == p)
            .map(|o| o.name.as_str());
        in_use("material", &self.materials[p].name, "objects", users)?;
        self.ids.materials.sync(self.materials.len());
        self.ids.materials.remove(p);
        let material = self.materials.remove(p);
        for o in &mut self.objects {
            o.material -= usize::from(o.material > p && o.material != usize::MAX);
        }
        Ok(material)
    }

    /// Removes an image by id (the materials' image indices past it are renumbered); refused,
    /// naming them, while materials use it.
    pub fn remove_image(&mut self, id: ImageId) -> crate::Result<ImageData> {
        let p = self.image_index(id).ok_or_else(|| gone("image", id))?;
        let users = self
            .materials
            .iter()
            .filter(|m| m.textures().iter().flatten().any(|t| t.image == p))
            .map(|m| m.name.as_str());
        in_use("image", &self.images[p].name, "materials", users)?;
        self.ids.images.sync(self.images.len());
        self.ids.images.remove(p);
        let image = self.images.remove(p);
        for m in &mut self.materials {
            for t in m.textures_mut().into_iter().flatten() {
                t.image -= usize::from(t.image > p);
            }
        }
        Ok(image)
    }

    /// Removes a sampler by id (the materials' sampler indices past it are renumbered); refused,
    /// naming them, while materials use it.
    pub fn remove_sampler(&mut self, id: SamplerId) -> crate::Result<SamplerInfo> {
        let p = self.sampler_index(id).ok_or_else(|| gone("sampler", id))?;
        let users = self
            .materials
            .iter()
            .filter(|m| m.textures().iter().flatten().any(|t| t.sampler == p))
            .map(|m| m.name.as_str());
        in_use("sampler", &format!("{p}"), "materials", users)?;
        self.ids.samplers.sync(self.samplers.len());
        self.ids.samplers.remove(p);
        let sampler = self.samplers.remove(p);
        for m in &mut self.materials {
            for t in m.textures_mut().into_iter().flatten() {
                t.sampler -= usize::from(t.sampler > p);
            }
        }
        Ok(sampler)
    }

    /// Removes a placed object by id (its mesh and material stay; an animated object stops
    /// following its node, a skinned one's skinning entry goes with it).
    pub fn remove_object(&mut self, id: ObjectId) -> crate::Result<Object> {
        let p = self.object_index(id).ok_or_else(|| gone("object", id))?;
        self.ids.objects.sync(self.objects.len());
        self.ids.objects.remove(p);
        let object = self.objects.remove(p);
        let a = &mut self.animations;
        a.objects.retain(|o| o.0 != p);
        for o in &mut a.objects {
            o.0 -= usize::from(o.0 > p);
        }
        a.skinned.retain(|s| s.object != p);
        for s in &mut a.skinned {
            s.object -= usize::from(s.object > p);
        }
        Ok(object)
    }

    /// Removes a light by id (with its bake flag).
    pub fn remove_light(&mut self, id: LightId) -> crate::Result<Light> {
        let p = self.light_index(id).ok_or_else(|| gone("light", id))?;
        self.ids.lights.sync(self.lights.len());
        self.ids.lights.remove(p);
        if p < self.light_bake.len() {
            self.light_bake.remove(p);
        }
        Ok(self.lights.remove(p))
    }

    /// Poses the objects that follow animated nodes with `playing` (clips at their times and
    /// weights; nodes no playing clip animates keep their rest transform). A scene without
    /// animations is left as it is.
    pub fn animate(&mut self, playing: &[animation::Playing]) {
        if self.animations.clips.is_empty() {
            return;
        }
        let world = self.animations.world(playing);
        for &(object, node, offset) in &self.animations.objects {
            if let (Some(o), Some(w)) = (self.objects.get_mut(object), world.get(node)) {
                o.transform = *w * offset;
            }
        }
        // The skinned meshes follow their joints (the skinning pass reads the pose).
        self.animations.pose = world;
    }

    /// Adds every mesh, material, image, sampler, object, light and animation of `other`,
    /// placed by `transform` (its animated nodes and skins under a new root node holding
    /// `transform`), so one file can be placed several times. Returns the indices its objects
    /// and its clips got (play an instance's clips by these). Its camera, ambient light and
    /// warnings are not taken.
    pub fn merge(&mut self, other: Scene, transform: Mat4) -> Merged {
        let (meshes, materials) = (self.meshes.len(), self.materials.len());
        let (images, samplers) = (self.images.len(), self.samplers.len());
        let objects = self.objects.len();
        self.meshes.extend(other.meshes);
        self.images.extend(other.images);
        self.samplers.extend(other.samplers);
        for mut m in other.materials {
            for t in m.textures_mut().into_iter().flatten() {
                t.image += images;
                t.sampler += samplers;
            }
            self.materials.push(m);
        }
        let a = other.animations;
        for (i, mut o) in other.objects.into_iter().enumerate() {
            o.mesh += meshes;
            o.material += materials;
            // Skinned objects stay at the identity (their joints, under the new root, place
            // them); objects that follow nodes are placed again by the next pose, from the root.
            if !a.skinned.iter().any(|s| s.object == i) {
                o.transform = transform * o.transform;
            }
            // Its glTF node index names a node of the other file, not of this scene.
            o.node = None;
            self.objects.push(o);
        }
        // The merged lights keep their bake modes (lights past the list are live).
        let lights = self.lights.len();
        if !other.light_bake.is_empty() {
            self.light_bake.resize(lights, LightBake::default());
            self.light_bake
                .extend(other.light_bake.iter().take(other.lights.len()));
        }
        for l in other.lights {
            self.lights.push(match l {
                Light::Directional {
                    direction,
                    color,
                    casts_shadows,
                } => Light::Directional {
                    direction: transform.transform_vector3(direction).normalize_or(direction),
                    color,
                    casts_shadows,
                },
                Light::Point {
                    position,
                    color,
                    range,
                    casts_shadows,
                } => Light::Point {
                    position: transform.transform_point3(position),
                    color,
                    range,
                    casts_shadows,
                },
                Light::Spot {
                    position,
                    direction,
                    color,
                    range,
                    inner_cone,
                    outer_cone,
                    casts_shadows,
                } => Light::Spot {
                    position: transform.transform_point3(position),
                    direction: transform.transform_vector3(direction).normalize_or(direction),
                    color,
                    range,
                    inner_cone,
                    outer_cone,
                    casts_shadows,
                },
            });
        }
        let clips = self.animations.clips.len();
        if !a.nodes.is_empty() {
            let root = self.animations.nodes.len();
            let (scale, rotation, translation) = transform.to_scale_rotation_translation();
            self.animations.nodes.push(animation::NodeRest {
                parent: None,
                matrix: transform,
                translation,
                rotation,
                scale,
            });
            let base = root + 1;
            for mut n in a.nodes {
                n.parent = Some(n.parent.map_or(root, |p| p + base));
                self.animations.nodes.push(n);
            }
            for (o, n, offset) in a.objects {
                self.animations.objects.push((o + objects, n + base, offset));
            }
            let skins = self.animations.skins.len();
            for mut s in a.skins {
                s.joints.iter_mut().for_each(|j| *j += base);
                self.animations.skins.push(s);
            }
            for mut s in a.skinned {
                s.object += objects;
                s.mesh += meshes;
                s.skin += skins;
                self.animations.skinned.push(s);
            }
            for mut c in a.clips {
                c.tracks.iter_mut().for_each(|t| t.node += base);
                self.animations.clips.push(c);
            }
            self.animations.pose.clear();
        }
        Merged {
            objects: objects..self.objects.len(),
            clips: clips..self.animations.clips.len(),
        }
    }

    /// Every clip at time `t`, looping, weight 1 each ([`Scene::animate`]).
    pub fn animate_all(&mut self, t: f32) {
        let playing: Vec<animation::Playing> = (0..self.animations.clips.len())
            .map(|clip| animation::Playing {
                clip,
                time: t,
                weight: 1.0,
                looping: true,
            })
            .collect();
        self.animate(&playing);
    }

    /// Light `i`'s bake mode.
    pub fn light_bake(&self, i: usize) -> LightBake {
        self.light_bake.get(i).copied().unwrap_or_default()
    }

    /// Total triangles drawn per frame.
    pub fn triangles(&self) -> usize {
        self.objects.iter().map(|o| self.meshes[o.mesh].triangles()).sum()
    }

    /// World-space bounds of every object (a unit cube around the origin when empty).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let a = &self.animations;
        let mut skinned = vec![false; self.objects.len()];
        if !a.skinned.is_empty() {
            // A skinned vertex is a weighted mean of its joints' images of it, each within the
            // joint's sphere (its position, the joint's reach over its vertices times its
            // scale): the box of those spheres holds the skinned mesh at any pose.
            let world = a.posed();
            for s in &a.skinned {
                if let Some(flag) = skinned.get_mut(s.object) {
                    *flag = true;
                }
                let Some(skin) = a.skins.get(s.skin) else { continue };
                for (&j, &r) in skin.joints.iter().zip(&s.joint_reach) {
                    if r < 0.0 {
                        continue;
                    }
                    let w = world.get(j).copied().unwrap_or(Mat4::IDENTITY);
                    // The Frobenius norm of the 3 × 3 part bounds its largest stretch (shear and
                    // non-uniform scale under rotation included).
                    let scale = (w.x_axis.truncate().length_squared()
                        + w.y_axis.truncate().length_squared()
                        + w.z_axis.truncate().length_squared())
                    .sqrt();
                    let c = w.w_axis.truncate();
                    lo = lo.min(c - Vec3::splat(r * scale));
                    hi = hi.max(c + Vec3::splat(r * scale));
                }
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            if skinned[i] {
                continue;
            }
            for v in &self.meshes[o.mesh].vertices {
                let p = o.transform.transform_point3(Vec3::from(v.position));
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        if lo.x > hi.x {
            (Vec3::splat(-1.0), Vec3::splat(1.0))
        } else {
            (lo, hi)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::procedural::SceneBuilder;
    use std::f32::consts::PI;

    #[test]
    fn unit_named_light_constructors_convert_as_documented() {
        let d = Vec3::new(0.3, 0.8, 0.5);
        let c = Vec3::new(1.0, 0.5, 0.25);
        // π lux is one Lambertian unit: the embedded scenes' lights are the photometric ones ×π.
        let mut a = SceneBuilder::new();
        a.lambertian_light(Light::sun(d, c));
        let mut b = SceneBuilder::new();
        b.light(Light::directional_lux(d, c, PI));
        assert_eq!(a.build().lights, b.build().lights);
        // 4π lumens of a point light are 1 candela.
        let p = Vec3::new(1.0, 2.0, 3.0);
        let lm = Light::point_lumens(p, c, 4.0 * PI);
        let cd = Light::point_candela(p, c, 1.0);
        assert!((lm.color() - cd.color()).abs().max_element() < 1e-6);
        assert_eq!(cd.color(), c);
        // A spot in lumens is the point light of that power, masked by its cone.
        let s = Light::spot_lumens(p, -Vec3::Y, c, 400.0, 0.3, 0.5);
        assert!((s.color() - c * (400.0 / (4.0 * PI))).abs().max_element() < 1e-4);
        // The inner cone never exceeds the outer one.
        let Light::Spot {
            inner_cone,
            outer_cone,
            ..
        } = Light::spot_candela(p, Vec3::new(0.0, -2.0, 0.0), c, 1.0, 0.9, 0.5)
        else {
            unreachable!()
        };
        assert_eq!((inner_cone, outer_cone), (0.5, 0.5));
    }
}

/// The error for an id whose element is no longer in the scene.
fn gone<T>(what: &str, id: Id<T>) -> crate::Error {
    crate::Error::Invalid(format!(
        "{what} {id:?} is not in the scene (removed, or never in this one)"
    ))
}

/// Refuses a removal while `users` (of kind `whose`) use the element.
fn in_use<'a>(
    what: &str,
    name: &str,
    whose: &str,
    users: impl Iterator<Item = &'a str>,
) -> crate::Result<()> {
    let users: Vec<String> = users.map(|u| format!("`{u}`")).collect();
    if users.is_empty() {
        return Ok(());
    }
    let shown = users.iter().take(5).cloned().collect::<Vec<_>>().join(", ");
    let more = if users.len() > 5 {
        format!(" and {} more", users.len() - 5)
    } else {
        String::new()
    };
    Err(crate::Error::Invalid(format!(
        "{what} `{name}` is still used by {whose} {shown}{more}: remove or change them first"
    )))
}

/// Per list: the id of an index, the index of an id, and the element by id (a mutable borrow
/// marks it edited: the GPU's copy is replaced at the next upload).
macro_rules! id_accessors {
    ($($list:ident, $Elem:ty, $Id:ty, $what:literal: $id:ident, $index:ident, $get:ident, $get_mut:ident;)*) => {
        impl Scene {
            $(
                #[doc = concat!("The id of the ", $what, " at `index` in [`Scene::", stringify!($list), "`] (None past its end).")]
                pub fn $id(&mut self, index: usize) -> Option<$Id> {
                    let len = self.$list.len();
                    self.ids.$list.id(index, len)
                }

                #[doc = concat!("The index in [`Scene::", stringify!($list), "`] of the ", $what, " `id` (None once it is removed).")]
                pub fn $index(&self, id: $Id) -> Option<usize> {
                    self.ids.$list.position(id, self.$list.len())
                }

                #[doc = concat!("The ", $what, " `id`.")]
                pub fn $get(&self, id: $Id) -> Option<&$Elem> {
                    self.$list.get(self.$index(id)?)
                }

                #[doc = concat!("The ", $what, " `id`, to edit in place (the GPU's copy follows at the next upload).")]
                pub fn $get_mut(&mut self, id: $Id) -> Option<&mut $Elem> {
                    let p = self.$index(id)?;
                    self.ids.$list.touch(p);
                    self.$list.get_mut(p)
                }
            )*
        }
    };
}

id_accessors! {
    meshes, Mesh, MeshId, "mesh": mesh_id, mesh_index, mesh, mesh_mut;
    materials, Material, MaterialId, "material": material_id, material_index, material, material_mut;
    images, ImageData, ImageId, "image": image_id, image_index, image, image_mut;
    samplers, SamplerInfo, SamplerId, "sampler": sampler_id, sampler_index, sampler, sampler_mut;
    objects, Object, ObjectId, "object": object_id, object_index, object, object_mut;
    lights, Light, LightId, "light": light_id, light_index, light, light_mut;
}
