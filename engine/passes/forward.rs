//! Forward shading of a scene under its lights (the first [`crate::scene::MAX_LIGHTS`]) with the
//! glTF BRDF and the material's features (`super::material`), into an HDR target with a depth buffer.
//! Opaque and alpha-tested objects draw first; blended objects follow, back to front, without
//! depth writes. Both images are transient: a frame that does not read the result culls the pass
//! and allocates neither.

use ash::vk;
use std::sync::Arc;

use glam::Vec3;

use super::material::{features_with, textured};
use crate::error::{Error, Result};
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::{AlphaMode, GpuScene, Light, Scene};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders::{self, config, ShaderModule};
// The shared vocabulary, re-exported where it used to live.
pub use crate::view::{
    light_counts, poisson_disk, shadowed_light, shadowed_lights, FrameUniforms, LightGpu, ShadowGpu,
    ViewMode, DEPTH_FORMAT, HDR_FORMAT, MAX_SHADOWED, VERTEX_ATTRIBUTES,
};
use crate::view::{scene_pipeline_desc, sorted_index, CubeMode, ShadowSettings};
use crate::vk::{
    reflected_bindings, Access, Binding, Blend, Buffer, Context, Descriptor, Image, Pipeline, Sampler,
    SamplerDesc,
};

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    model: [[f32; 4]; 4],
    material: u32,
    handedness: f32,
    /// Capture face (six-pass capture variant).
    face: u32,
    /// Exposure of the fused display transform (the `DISPLAY` variant of the lighting shader).
    exposure: f32,
}

// Every vertex and fragment variant of the forward pass reads this block (the vertex stage reads
// the exposure for the fragment stage: include/draw_values.glsl).
assert_glsl_layout!(
    variants shaders::FORWARD_VERT_VARIANTS,
    "Push" => Push { model, material, handedness, face, exposure }
);
assert_glsl_layout!(
    variants shaders::FORWARD_FRAG_VARIANTS,
    "Push" => Push { model, material, handedness, face, exposure }
);

/// The lighting shaders' variant key: one field per axis of the `@variant`s of `forward.vert`
/// and `forward.frag`. [`ForwardKey::vertex`] and [`ForwardKey::fragment`] map a key to its
/// modules by the macros each field defines ([`shaders::variant`]); every key has both (a
/// constant check over all keys fails the build otherwise). A new axis is a field here, its arm
/// in one of the two functions, and the shader's `@variant` lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ForwardKey {
    /// A cube capture's view: six passes (`CAPTURE`), or one layered or multiview pass
    /// (`CAPTURE LAYERED`); `None` for a camera view.
    pub capture: Option<CubeMode>,
    /// Per-instance transforms from the instance buffer (`INSTANCED`); camera views only (a
    /// capture draws object by object and ignores it).
    pub instanced: bool,
    /// Texture coordinates and tangents in the interface (`TEXTURED`).
    pub textured: bool,
    /// Shadow-map lookups (`SHADOWS`).
    pub shadows: bool,
    /// Image-based lighting (`IBL`).
    pub ibl: bool,
    /// The sample-mask output of alpha to coverage (`COVERAGE`).
    pub coverage: bool,
}

impl ForwardKey {
    /// The key's vertex module.
    pub const fn vertex(self) -> Option<&'static ShaderModule> {
        let mut d = [""; 3];
        let mut n = 0;
        match self.capture {
            Some(CubeMode::SixPasses) => {
                d[0] = "CAPTURE";
                n = 1;
            }
            Some(CubeMode::Layered | CubeMode::Multiview) => {
                d[0] = "CAPTURE";
                d[1] = "LAYERED";
                n = 2;
            }
            None if self.instanced => {
                d[0] = "INSTANCED";
                n = 1;
            }
            None => {}
        }
        if self.textured {
            d[n] = "TEXTURED";
            n += 1;
        }
        shaders::variant(shaders::FORWARD_VERT_VARIANTS, d.split_at(n).0)
    }

    /// The key's fragment module.
    pub const fn fragment(self) -> Option<&'static ShaderModule> {
        let mut d = [""; 4];
        let mut n = 0;
        let axes = [
            (self.shadows, "SHADOWS"),
            (self.textured, "TEXTURED"),
            (self.ibl, "IBL"),
            (self.coverage, "COVERAGE"),
        ];
        let mut i = 0;
        while i < axes.len() {
            if axes[i].0 {
                d[n] = axes[i].1;
                n += 1;
            }
            i += 1;
        }
        shaders::variant(shaders::FORWARD_FRAG_VARIANTS, d.split_at(n).0)
    }

    /// Every key (the captures × instanced × the four flags).
    pub const ALL: [ForwardKey; 160] = {
        let captures = [
            None,
            Some(CubeMode::SixPasses),
            Some(CubeMode::Layered),
            Some(CubeMode::Multiview),
        ];
        let mut all = [ForwardKey {
            capture: None,
            instanced: false,
            textured: false,
            shadows: false,
            ibl: false,
            coverage: false,
        }; 160];
        let mut i = 0;
        while i < 160 {
            let bits = i % 32;
            all[i] = ForwardKey {
                capture: captures[i / 32 % 4],
                instanced: bits & 1 != 0,
                textured: bits & 2 != 0,
                shadows: bits & 4 != 0,
                ibl: bits & 8 != 0,
                coverage: bits & 16 != 0,
            };
            i += 1;
        }
        all
    };
}

// Every key has its two modules.
const _: () = {
    let mut i = 0;
    while i < ForwardKey::ALL.len() {
        assert!(
            ForwardKey::ALL[i].vertex().is_some(),
            "a forward key has no forward.vert variant"
        );
        assert!(
            ForwardKey::ALL[i].fragment().is_some(),
            "a forward key has no forward.frag variant"
        );
        i += 1;
    }
};

/// How the forward pipelines are specialised.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForwardOptions {
    /// Directional, point and spot lights (see [`light_counts`]).
    ///
    /// Default: `[0, 0, 0]`.
    pub light_counts: [u32; 3],
    /// Shadow settings, when shadows are on.
    ///
    /// Default: `None`.
    pub shadow: Option<ShadowSettings>,
    /// Per shadow slot: the index in the kind-sorted light array of its light, and whether that
    /// is a point light (a cube map).
    ///
    /// Default: `[None; MAX_SHADOWED]`.
    pub shadowed: [Option<(u32, bool)>; MAX_SHADOWED],
    /// Per shadow slot: its cascades (0: not cascaded).
    ///
    /// Default: `[0; MAX_SHADOWED]`.
    pub cascades: [u32; MAX_SHADOWED],
    /// Debug view.
    ///
    /// Default: `ViewMode::Lit`.
    pub view: ViewMode,
    /// Pipelines for a reflection probe's capture (faces from `capture_faces`): six passes
    /// (face from the push constant) or one layered pass. None: the camera's view.
    ///
    /// Default: `None`.
    pub capture: Option<CubeMode>,
    /// Bit i: light i of the kind-sorted array is [`crate::scene::LightBake::Baked`], so
    /// light-mapped materials do not evaluate it.
    ///
    /// Default: `0`.
    pub baked: u32,
    /// The reflectance model.
    ///
    /// Default: `Shading::Gltf`.
    pub shading: crate::view::Shading,
    /// Where the fragment stage reads the draw's material, camera, exposure and first lights.
    ///
    /// Default: `DrawValues::Auto`.
    pub draw_values: DrawValues,
    /// Image-based lighting (the environment lights every material in place of the constant
    /// ambient; the images come in [`ForwardTarget::ibl`]); None: the ambient.
    ///
    /// Default: `None`.
    pub ibl: Option<IblShading>,
    /// Anti-aliasing: the sample count of the images the pass draws into (its own transients
    /// are made with it; given ones must have it), alpha to coverage, specular
    /// anti-aliasing, per-sample shading.
    ///
    /// Default: `Antialiasing::default()` (single-sampled).
    pub aa: crate::view::Antialiasing,
    /// Automatic instancing (camera views only, not captures): the transforms come from the
    /// [`ForwardTarget::instances`] buffer, and objects that share a mesh, a material and a
    /// handedness draw as one instanced draw.
    ///
    /// Default: `false`.
    pub instanced: bool,
    /// Opaque objects are drawn into the depth buffer alone first
    /// ([`crate::view::DepthPrepass`]); camera views only, not captures.
    ///
    /// Default: `false`.
    pub depth_prepass: bool,
}

/// A scene's objects in the order an instanced pass reads their transforms: batches of objects
/// that share a mesh, a material and a handedness (a blended object is a batch of its own, as
/// it is sorted on its own), each a contiguous range of [`InstanceLayout::order`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct InstanceLayout {
    /// Object indices in buffer order: entry i of the buffer holds the transform of object
    /// `order[i]`.
    pub order: Vec<u32>,
    /// The batches, as ranges of `order`.
    pub batches: Vec<std::ops::Range<u32>>,
}

impl InstanceLayout {
    /// The layout of `scene`'s objects (batches in order of their first object).
    pub fn of(scene: &Scene) -> InstanceLayout {
        let mut first: std::collections::HashMap<(usize, usize, bool), usize> = Default::default();
        let mut members: Vec<Vec<u32>> = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            let blend = scene
                .materials
                .get(o.material)
                .is_some_and(|m| m.alpha_mode == AlphaMode::Blend);
            let key = (o.mesh, o.material, o.transform.determinant() < 0.0);
            let b = match (blend, first.get(&key)) {
                (false, Some(&b)) => b,
                _ => {
                    members.push(Vec::new());
                    if !blend {
                        first.insert(key, members.len() - 1);
                    }
                    members.len() - 1
                }
            };
            members[b].push(i as u32);
        }
        let mut layout = InstanceLayout::default();
        for m in members {
            let start = layout.order.len() as u32;
            layout.order.extend(m);
            layout.batches.push(start..layout.order.len() as u32);
        }
        layout
    }

    /// The transforms in buffer order, as the shader reads them (column-major `mat4`).
    pub fn transforms<'s>(&'s self, scene: &'s Scene) -> impl Iterator<Item = [f32; 16]> + 's {
        self.order
            .iter()
            .map(|&i| scene.objects[i as usize].transform.to_cols_array())
    }
}

/// What an instanced pass reads: this frame slot's buffer of transforms (written from
/// [`InstanceLayout::transforms`]) and its layout.
#[derive(Debug, Clone, Copy)]
pub struct Instances<'a> {
    /// A storage buffer of `mat4`, at least one per object.
    pub buffer: &'a Buffer,
    /// The order it was written in.
    pub layout: &'a InstanceLayout,
}

/// How the lighting pass shades with the environment's light.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IblShading {
    /// Multiple-scattering energy compensation of the environment's specular lobes.
    pub energy_compensation: bool,
}

/// Where the scene fragment shaders read the values that are the same for a whole draw (the
/// material's factors, the camera position, the ambient light, the exposure, the first
/// `DRAW_VALUE_LIGHTS` lights; `shaders/include/draw_values.glsl`). Both give the same image
/// bit for bit; they differ in cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DrawValues {
    /// Flat varyings where the driver loads fragment uniforms lane by lane
    /// ([`crate::vk::DeviceInfo::fragment_uniforms_per_lane`]), the uniform blocks elsewhere.
    #[default]
    Auto,
    /// The uniform blocks and push constants where the values live.
    Uniforms,
    /// Flat varyings written by the vertex stage, which reads the blocks once per vertex.
    Varyings,
}

impl DrawValues {
    /// Whether the values travel as flat varyings on the device `info` describes.
    pub fn in_varyings(self, info: &crate::vk::DeviceInfo) -> bool {
        match self {
            DrawValues::Auto => info.fragment_uniforms_per_lane(),
            DrawValues::Uniforms => false,
            DrawValues::Varyings => true,
        }
    }
}

/// Where the forward pass draws, and what it leaves out.
#[derive(Debug, Clone, Default)]
pub struct ForwardTarget<'a> {
    /// Colour and depth images to draw into (None: new transients of the pass's extent).
    pub images: Option<(ImageHandle, ImageHandle)>,
    /// The layer of both images to draw into (a six-pass capture's face), None for all layers.
    pub layer: Option<u32>,
    /// Capture face index pushed to the six-pass capture variant.
    pub face: u32,
    /// Colour load (None: clear to the view's background).
    pub color_load: Option<Load<[f32; 4]>>,
    /// Objects not drawn, by index (mirrors, a probe's own reflector).
    pub skip: Vec<bool>,
    /// Reverse the front face (the cube faces' matrices mirror the image).
    pub flip_winding: bool,
    /// The view blended objects are sorted back to front in (None: the scene camera's); a
    /// second view of the frame passes its own.
    pub sort_view: Option<glam::Mat4>,
    /// The view-projection the uniforms draw with, to cull objects outside it
    /// ([`crate::view::culling`]); None: every object is drawn.
    pub cull: Option<glam::Mat4>,
    /// Write the display image ([`super::tonemap::DISPLAY_FORMAT`]) with this exposure instead
    /// of the linear one: the display transform fused into the lighting, for a frame where
    /// nothing else reads the linear image (exposure, clamp, sRGB encoding on store, opaque;
    /// the same transform as [`super::tonemap::TonemapPass`] without the 16-bit float
    /// intermediate). For the lit and unlit views of opaque and alpha-tested materials: clamping
    /// before blending would differ from blending in HDR, so callers keep the separate pass when
    /// the scene blends.
    pub display: Option<f32>,
    /// The environment's filtered images, read when the pass was made with
    /// [`ForwardOptions::ibl`] (required then; ignored otherwise).
    pub ibl: Option<IblImages>,
    /// The transforms of a pass made with [`ForwardOptions::instanced`] (required then;
    /// ignored otherwise).
    pub instances: Option<Instances<'a>>,
}

/// The images the lighting reads, in this frame's graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IblImages {
    /// The prefiltered specular cube (RGBA16F, one mip per roughness).
    pub specular: ImageHandle,
    /// The DFG table (RGBA16F, 64 × 64: A, B, C; `super::ibl`).
    pub dfg: ImageHandle,
    /// The irradiance cube (RGBA16F, [`super::ibl::IRRADIANCE_FACE`]² faces).
    pub irradiance: ImageHandle,
}

/// The forward pass's results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ForwardOutput {
    /// Linear colour.
    pub hdr: ImageHandle,
    /// Depth.
    pub depth: ImageHandle,
}

impl ForwardOptions {
    /// Options for `scene`: its light counts, and shadows (if `settings` is given and the scene
    /// has a shadow-casting directional or spot light among the first [`crate::scene::MAX_LIGHTS`]).
    pub fn for_scene(scene: &Scene, settings: Option<ShadowSettings>, view: ViewMode) -> Self {
        let mut shadowed = [None; MAX_SHADOWED];
        let mut cascades = [0; MAX_SHADOWED];
        if let Some(st) = settings {
            for (k, li) in shadowed_lights(scene).into_iter().enumerate() {
                let cube = matches!(scene.lights[li], Light::Point { .. });
                shadowed[k] = sorted_index(&scene.lights, li).map(|s| (s as u32, cube));
                if let (Light::Directional { .. }, Some(c)) = (scene.lights[li], st.cascades) {
                    cascades[k] = c.count.clamp(1, crate::view::MAX_CASCADES as u32);
                }
            }
        }
        let baked = (0..scene.lights.len())
            .filter(|&i| scene.light_bake(i) == crate::scene::LightBake::Baked)
            .filter_map(|i| sorted_index(&scene.lights, i))
            .fold(0u32, |m, s| m | 1 << s);
        Self {
            light_counts: light_counts(&scene.lights),
            shadow: settings.filter(|_| shadowed[0].is_some()),
            shadowed,
            cascades,
            view,
            capture: None,
            baked,
            shading: crate::view::Shading::Gltf,
            draw_values: DrawValues::Auto,
            ibl: None,
            aa: Default::default(),
            instanced: false,
            depth_prepass: false,
        }
    }

    /// The same options with automatic instancing on or off.
    pub fn with_instancing(self, instanced: bool) -> Self {
        Self { instanced, ..self }
    }

    /// The same options with the depth pre-pass on or off (never in a capture).
    pub fn with_depth_prepass(self, depth_prepass: bool) -> Self {
        Self {
            depth_prepass: depth_prepass && self.capture.is_none(),
            ..self
        }
    }

    /// The same options with anti-aliasing `aa`.
    pub fn with_aa(self, aa: crate::view::Antialiasing) -> Self {
        Self { aa, ..self }
    }

    /// The same options with image-based lighting `ibl` (kept only for the views the
    /// environment lights, [`ViewMode::lit_by_environment`]).
    pub fn with_ibl(self, ibl: Option<IblShading>) -> Self {
        Self {
            ibl: ibl.filter(|_| self.view.lit_by_environment()),
            ..self
        }
    }

    /// The same options with the draw's values read from `draw_values`.
    pub fn with_draw_values(self, draw_values: DrawValues) -> Self {
        Self { draw_values, ..self }
    }

    /// The same options with reflectance model `shading`.
    pub fn with_shading(self, shading: crate::view::Shading) -> Self {
        Self { shading, ..self }
    }
}

/// What `forward.vert` passes to a fragment stage and how many of each (shaders/include/
/// draw_values.glsl, shadow.glsl): the arrays on both sides are sized by specialisation constants
/// set from this one value, so they cannot disagree. (The validation layer did not report a
/// deliberate mismatch, so it does not guard this.) Lavapipe sets up every declared fragment
/// input for each triangle and copies every declared vertex output, read or not; an array cannot
/// be empty, so one light's and one slot's stay declared where none is passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct StageInterface {
    /// Draw values in flat varyings ([`DrawValues`]); false: the fragment stage reads them from
    /// the uniform blocks, the vertex stage writes none, and both declare the fewest.
    pub in_varyings: bool,
    /// The leading material value vectors passed (`config::MATERIAL_VALUES` or
    /// `config::MATERIAL_VALUES_UNTEXTURED`; the mirror reads four), clamped to 4 ..= 7.
    pub material_values: u32,
    /// Lights whose values are passed, clamped to `config::DRAW_VALUE_LIGHTS`.
    pub lights: usize,
    /// Leading shadow slots whose map coordinates are passed, clamped to
    /// `config::VERTEX_SHADOW_SLOTS`; None: the fragment stage has no shadow variant.
    pub shadow_slots: Option<usize>,
}

/// The material value vectors every material reads (the leading ones: base colour, emissive,
/// specular, params2), and so the fewest an interface declares.
pub(crate) const MATERIAL_VALUES_MIN: u32 = 4;

impl StageInterface {
    /// The counts both stages are specialised with: within the shaders' bounds, and the fewest
    /// when the draw values do not travel as varyings.
    fn counts(&self) -> (u32, u32, u32) {
        let (material, lights) = if self.in_varyings {
            (
                self.material_values
                    .clamp(MATERIAL_VALUES_MIN, config::MATERIAL_VALUES),
                self.lights.min(config::DRAW_VALUE_LIGHTS as usize) as u32,
            )
        } else {
            (MATERIAL_VALUES_MIN, 0)
        };
        let slots = self.shadow_slots.unwrap_or(0).min(config::VERTEX_SHADOW_SLOTS) as u32;
        (material, lights, slots)
    }

    /// The vertex stage's constants (any variant of `forward.vert`).
    pub fn vertex(&self, vs: &ShaderModule) -> Result<Vec<(u32, u32)>> {
        let (material, lights, slots) = self.counts();
        vs.specialization([
            ("DRAW_VALUES_WRITTEN", u32::from(self.in_varyings)),
            ("DRAW_MATERIAL_VALUES_WRITTEN", material),
            ("DRAW_VALUE_LIGHTS_WRITTEN", lights),
            ("VERTEX_SHADOW_SLOTS_WRITTEN", slots),
        ])
    }

    /// The fragment stage's constants, by name (to chain with its others).
    pub fn fragment<'a>(&self) -> impl Iterator<Item = (&'a str, u32)> {
        let (material, lights, slots) = self.counts();
        [
            Some(("DRAW_VALUES_IN_VARYINGS", u32::from(self.in_varyings))),
            Some(("DRAW_MATERIAL_VALUES_READ", material)),
            Some(("DRAW_VALUE_LIGHTS_READ", lights)),
            self.shadow_slots.map(|_| ("VERTEX_SHADOW_SLOTS_READ", slots)),
        ]
        .into_iter()
        .flatten()
    }
}

/// A binding of the lighting shader by its name in the GLSL, from the SPIR-V reflection (a name
/// the shader does not declare fails the build).
const fn binding(name: &str) -> u32 {
    match shaders::FORWARD_FRAG_SHADOW.binding(name) {
        Some(b) => b.binding,
        None => panic!("forward.frag (shadow variant) declares no such binding"),
    }
}

/// A binding of the image-based-lighting variant by its name (as [`binding`]).
const fn ibl_binding(name: &str) -> u32 {
    match shaders::FORWARD_FRAG_SHADOW_TEXTURED_IBL.binding(name) {
        Some(b) => b.binding,
        None => panic!("forward.frag (shadow, textured, ibl variant) declares no such binding"),
    }
}

/// The environment's prefiltered cube, DFG table and irradiance cube.
const IBL_SPECULAR: u32 = ibl_binding("ibl_specular");
const IBL_DFG: u32 = ibl_binding("ibl_dfg");
const IBL_IRRADIANCE: u32 = ibl_binding("ibl_irradiance");

const FRAME: u32 = binding("Frame");
/// The instanced vertex stage's transforms.
const INSTANCES: u32 = match shaders::FORWARD_VERT_INSTANCED.binding("Instances") {
    Some(b) => b.binding,
    None => panic!("forward.vert (instanced variant) declares no Instances buffer"),
};
const MATERIALS: u32 = binding("Materials");
/// The material textures in slot order (`TEX_BASE` ..).
const MATERIAL_TEXTURES: [u32; crate::scene::TEX_SLOTS] = [
    binding("base_tex"),
    binding("normal_tex"),
    binding("occlusion_tex"),
    binding("emissive_tex"),
    binding("metal_rough_tex"),
    binding("specular_tex"),
    binding("specular_color_tex"),
    binding("height_tex"),
    binding("light_map_tex"),
    binding("clearcoat_tex"),
    binding("clearcoat_roughness_tex"),
    binding("clearcoat_normal_tex"),
    binding("sheen_color_tex"),
    binding("sheen_roughness_tex"),
];
/// Per shadow slot: the comparison sampler, the raw depth (a cube slot's six faces as layers)
/// and the cube.
const SHADOW_SLOTS: [[u32; 3]; MAX_SHADOWED] = [
    [
        binding("shadow_cmp0"),
        binding("shadow_depth0"),
        binding("shadow_cube0"),
    ],
    [
        binding("shadow_cmp1"),
        binding("shadow_depth1"),
        binding("shadow_cube1"),
    ],
    [
        binding("shadow_cmp2"),
        binding("shadow_depth2"),
        binding("shadow_cube2"),
    ],
    [
        binding("shadow_cmp3"),
        binding("shadow_depth3"),
        binding("shadow_cube3"),
    ],
];
const _: () = assert!(
    MATERIAL_TEXTURES[config::TEX_BASE as usize] == binding("base_tex")
        && MATERIAL_TEXTURES[config::TEX_EMISSIVE as usize] == binding("emissive_tex")
        && MATERIAL_TEXTURES[config::TEX_METAL_ROUGH as usize] == binding("metal_rough_tex")
        && MATERIAL_TEXTURES[config::TEX_SPECULAR as usize] == binding("specular_tex")
        && MATERIAL_TEXTURES[config::TEX_SPECULAR_COLOR as usize] == binding("specular_color_tex")
        && MATERIAL_TEXTURES[config::TEX_HEIGHT as usize] == binding("height_tex")
        && MATERIAL_TEXTURES[config::TEX_LIGHT_MAP as usize] == binding("light_map_tex"),
    "material texture bindings out of slot order"
);

/// One interface of the lighting shaders: the stages and their constants.
struct Stages {
    vs: &'static ShaderModule,
    fs: &'static ShaderModule,
    /// The pass's specialisation constants (lights, shadows, view); MATERIAL_FEATURES is added
    /// per draw group.
    spec: Vec<(u32, u32)>,
    /// The vertex stage's ([`StageInterface::vertex`]).
    vs_spec: Vec<(u32, u32)>,
    features_id: u32,
    display_id: u32,
}

/// The lighting (forward) pass: its specialisation for the lights, the shadow filter and the
/// view; pipelines per blend mode and material feature set come from the context's cache.
pub struct ForwardPass {
    ctx: Context,
    /// Without and with texture coordinates and tangents (the shaders' `textured` variants):
    /// a material pays for the interpolants only when one of its features reads them
    /// ([`super::material::textured`]).
    /// Each also with the sample-mask output of alpha to coverage (`COVERAGE`), made only when
    /// the frame is multisampled with alpha to coverage on (else the plain ones again).
    stages: [[Stages; 2]; 2],
    bindings: Vec<Binding>,
    options: ForwardOptions,
    shadow_samplers: Option<(Sampler, Sampler)>,
    /// 1x1 depth placeholders (2D, cube) for the shadow bindings a slot does not use.
    placeholders: Option<(Image, Image)>,
    /// Whether the light-count mismatch was reported (once per pass, not per frame).
    warned: std::sync::atomic::AtomicBool,
    /// The sampler of the environment's images (image-based lighting only).
    ibl_sampler: Option<Arc<Sampler>>,
    /// The last recorded pass's drawn objects, culled objects and draw calls.
    draws: [std::sync::atomic::AtomicUsize; 4],
    /// Whether a recorded pass wrote the linear image (0) or the display image (1): the
    /// pipelines [`ForwardPass::prepare_like`] makes.
    outputs: [std::sync::atomic::AtomicBool; 2],
}

impl ForwardPass {
    /// The objects the last recorded pass drew, and those it culled as outside its view
    /// ([`ForwardTarget::cull`]).
    pub fn last_draws(&self) -> (usize, usize) {
        let get = |k: usize| self.draws[k].load(std::sync::atomic::Ordering::Relaxed);
        (get(0), get(1))
    }

    /// The draw calls the last recorded pass made (fewer than its objects when instanced).
    pub fn last_draw_calls(&self) -> usize {
        self.draws[2].load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The draw calls of the last recorded pass's depth pre-pass (0 without one).
    pub fn last_prepass_draw_calls(&self) -> usize {
        self.draws[3].load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Creates the pipelines for `options` (instancing applies to camera views only: a capture
    /// pass is made without it).
    pub fn new(ctx: &Context, options: ForwardOptions) -> Result<Self> {
        let options = ForwardOptions {
            instanced: options.instanced && options.capture.is_none(),
            ..options
        };
        use crate::view::{BiasMode, Filter};
        let shadows = options.shadow.is_some();
        let (filter, kernel, bias) = match options.shadow {
            Some(st) => {
                let (f, k) = match st.filter {
                    Filter::Nearest => (config::FILTER_NEAREST, 1),
                    Filter::Hardware2x2 => (config::FILTER_HARDWARE, 1),
                    Filter::Pcf(n) => (config::FILTER_PCF, n.clamp(1, 15)),
                    Filter::Poisson { taps, .. } => (config::FILTER_POISSON, taps.clamp(1, 32)),
                    Filter::Pcss { .. } => (config::FILTER_PCSS, 32),
                };
                let b = match st.bias {
                    BiasMode::None => config::BIAS_NONE,
                    BiasMode::Hardware { .. } => config::BIAS_HARDWARE,
                    BiasMode::NormalOffset { .. } => config::BIAS_NORMAL_OFFSET,
                    BiasMode::Auto => config::BIAS_AUTO,
                };
                (f, k, b)
            }
            None => (config::FILTER_HARDWARE, 1, config::BIAS_NONE),
        };
        let slot = |k: usize| options.shadowed[k].map(|(i, _)| i as i32).unwrap_or(-1) as u32;
        let cube = |k: usize| u32::from(matches!(options.shadowed[k], Some((_, true))));
        let view = match options.view {
            ViewMode::Lit => 0u32,
            ViewMode::Shadow => 1,
            ViewMode::Normal => 2,
            ViewMode::Depth => 3,
            ViewMode::ShadowMap => 0,
            ViewMode::Unlit => 4,
            ViewMode::Uv => 5,
            ViewMode::IblSpecular => 6,
            ViewMode::IblDiffuse => 7,
            ViewMode::Cascades => 8,
        };
        // The environment terms' views exist only with image-based lighting.
        if options.ibl.is_none() && matches!(options.view, ViewMode::IblSpecular | ViewMode::IblDiffuse) {
            return Err(crate::Error::Invalid(format!(
                "the {:?} view shows the environment's light: turn image-based lighting on (--ibl on)",
                options.view
            )));
        }
        let ibl = options.ibl.filter(|_| options.view.lit_by_environment());
        let [nd, np, ns] = options.light_counts;
        let in_varyings = options.draw_values.in_varyings(ctx.info());
        // Set by name: each variant's reflection gives the `constant_id`s (the same in all four).
        let named: Vec<(String, u32)> = [
            ("NUM_DIRECTIONAL", nd),
            ("NUM_POINT", np),
            ("NUM_SPOT", ns),
            ("FILTER", filter),
            ("KERNEL", kernel),
            ("BIAS", bias),
            ("VIEW", view),
            ("BAKED_LIGHTS", options.baked),
            (
                "SHADING",
                u32::from(options.shading == crate::view::Shading::Lambert),
            ),
        ]
        .into_iter()
        .map(|(n, v)| (n.to_string(), v))
        .chain((0..MAX_SHADOWED).map(|k| (format!("SHADOW_LIGHT{k}"), slot(k))))
        .chain((0..MAX_SHADOWED).map(|k| (format!("SHADOW_CUBE{k}"), cube(k))))
        .chain((0..MAX_SHADOWED).map(|k| (format!("SHADOW_CASCADES{k}"), options.cascades[k])))
        // Declared by the image-based-lighting variants only.
        .chain(ibl.map(|i| {
            (
                "ENERGY_COMPENSATION".to_string(),
                u32::from(i.energy_compensation),
            )
        }))
        .collect();
        // The vertex stage writes only what this fragment stage reads: the draw values (when in
        // varyings), the lights among them, and the leading shadow slots' coordinates; both
        // stages size those arrays by the same numbers.
        let lights = (nd + np + ns) as usize;
        let slots = if shadows {
            // Cascaded slots too: the vertex stage passes cascade 0's coordinates, the fragment
            // moves them to its cascade.
            options.shadowed.iter().take_while(|s| s.is_some()).count()
        } else {
            0
        };
        let stages = |textured: bool, coverage: bool| -> Result<Stages> {
            let key = ForwardKey {
                capture: options.capture,
                instanced: options.instanced,
                textured,
                shadows,
                ibl: ibl.is_some(),
                coverage,
            };
            let missing = || Error::Invalid(format!("no lighting shader variant for {key:?}"));
            let vs = key.vertex().ok_or_else(missing)?;
            let fs = key.fragment().ok_or_else(missing)?;
            let material_values = if textured {
                config::MATERIAL_VALUES
            } else {
                config::MATERIAL_VALUES_UNTEXTURED
            };
            let interface = StageInterface {
                in_varyings,
                material_values,
                lights,
                shadow_slots: shadows.then_some(slots),
            };
            let constants = named
                .iter()
                .map(|(n, v)| (n.as_str(), *v))
                .chain(coverage.then_some(("MSAA_SAMPLES", options.aa.msaa)));
            Ok(Stages {
                vs,
                fs,
                spec: fs.specialization(constants.chain(interface.fragment()))?,
                vs_spec: interface.vertex(vs)?,
                features_id: fs.specialization([("MATERIAL_FEATURES", 0)])?[0].0,
                display_id: fs.specialization([("DISPLAY", 0)])?[0].0,
            })
        };
        let coverage = options.aa.coverage();
        let stages = [
            [stages(false, false)?, stages(false, coverage)?],
            [stages(true, false)?, stages(true, coverage)?],
        ];
        // The layout is what the stages of both interfaces declare (reflected, merged), not a
        // list kept by hand.
        let bindings = reflected_bindings(&[
            (stages[0][0].vs, vk::ShaderStageFlags::VERTEX),
            (stages[0][0].fs, vk::ShaderStageFlags::FRAGMENT),
            (stages[1][0].vs, vk::ShaderStageFlags::VERTEX),
            (stages[1][0].fs, vk::ShaderStageFlags::FRAGMENT),
        ])?;
        let ibl_sampler = match ibl {
            Some(_) => Some(ctx.sampler("ibl", &crate::view::environment_sampler())?),
            None => None,
        };
        Ok(Self {
            ibl_sampler,
            warned: std::sync::atomic::AtomicBool::new(false),
            draws: Default::default(),
            outputs: Default::default(),
            ctx: ctx.clone(),
            stages,
            bindings,
            options,
            shadow_samplers: match options.shadow {
                Some(st) => {
                    // 2x2 comparison for the hardware filter, nearest taps otherwise; cubes filter
                    // with this sampler alone, so they get 2x2 for every filter but nearest.
                    let linear = matches!(st.filter, Filter::Hardware2x2);
                    let filter = if linear {
                        vk::Filter::LINEAR
                    } else {
                        vk::Filter::NEAREST
                    };
                    let cmp = SamplerDesc {
                        filter,
                        mipmap: vk::SamplerMipmapMode::NEAREST,
                        address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
                        compare: Some(vk::CompareOp::LESS_OR_EQUAL),
                        max_lod: Some(0.0),
                        ..Default::default()
                    };
                    let raw = SamplerDesc {
                        filter: vk::Filter::NEAREST,
                        compare: None,
                        ..cmp
                    };
                    Some((
                        ctx.create_sampler("shadow compare", &cmp)?,
                        ctx.create_sampler("shadow depth", &raw)?,
                    ))
                }
                None => None,
            },
            placeholders: match options.shadow {
                Some(_) => Some((
                    ctx.depth_placeholder("shadow placeholder", false)?,
                    ctx.depth_placeholder("shadow cube placeholder", true)?,
                )),
                None => None,
            },
        })
    }

    /// The pipeline for blended or opaque drawing of materials with the feature set `features`
    /// ([`super::material::features_of`]), from the context's cache.
    fn pipeline(&self, blend: bool, features: u32, display: bool) -> Result<Arc<Pipeline>> {
        // The texture-coordinate view shows the interpolants whatever the material reads.
        let coverage = features & (1 << config::FEATURE_ALPHA_TO_COVERAGE) != 0;
        let st = &self.stages[usize::from(textured(features) || self.options.view == ViewMode::Uv)]
            [usize::from(coverage)];
        // The pass's constants plus MATERIAL_FEATURES and DISPLAY, on the stack: a cache hit
        // allocates nothing.
        let mut spec = [(0u32, 0u32); 32];
        let n = st.spec.len();
        spec[..n].copy_from_slice(&st.spec);
        spec[n] = (st.features_id, features);
        spec[n + 1] = (st.display_id, u32::from(display));
        let blends = [if blend { Blend::Alpha } else { Blend::Off }];
        let name = match (blend, display) {
            (true, false) => "forward blend",
            (false, false) => "forward opaque",
            (true, true) => "forward blend display",
            (false, true) => "forward opaque display",
        };
        let color = [self.color_format(display)];
        let mut d = scene_pipeline_desc(name, st.vs, st.fs, &blends, &color);
        d.multisample = self.options.aa.pipeline_state();
        d.push_constant_size = std::mem::size_of::<Push>() as u32;
        d.bindings = &self.bindings;
        d.fragment_specialization = &spec[..n + 2];
        d.vertex_specialization = &st.vs_spec;
        self.ctx.graphics_pipeline(&d)
    }

    /// The depth-only pipeline of the pre-pass for materials with the feature set `features`:
    /// the same vertex stage and specialisation as their lighting pipeline (the same positions,
    /// so the lighting's `LESS_OR_EQUAL` test passes exactly where the pre-pass wrote), no
    /// fragment stage, no colour written.
    fn prepass_pipeline(&self, features: u32, display: bool) -> Result<Arc<Pipeline>> {
        let st = &self.stages[usize::from(textured(features) || self.options.view == ViewMode::Uv)][0];
        let color = [self.color_format(display)];
        let mut d = scene_pipeline_desc("forward depth pre-pass", st.vs, st.fs, &[Blend::NoWrite], &color);
        d.fragment = None;
        d.depth_write = true;
        d.multisample = self.options.aa.pipeline_state();
        d.multisample.alpha_to_coverage = false;
        d.multisample.sample_shading = false;
        d.push_constant_size = std::mem::size_of::<Push>() as u32;
        d.bindings = &self.bindings;
        d.vertex_specialization = &st.vs_spec;
        self.ctx.graphics_pipeline(&d)
    }

    fn color_format(&self, display: bool) -> vk::Format {
        if display {
            super::tonemap::DISPLAY_FORMAT
        } else {
            crate::view::linear_format(self.options.view)
        }
    }

    /// Creates the pipelines `scene`'s materials need now for the linear image, so that the
    /// first frame does not (and so that a pipeline that cannot be created fails here, not while
    /// recording).
    pub fn prepare(&self, scene: &Scene) -> Result<()> {
        self.prepare_outputs(scene, [true, false])
    }

    /// Which images the recorded passes drew: (linear, display).
    pub fn outputs_drawn(&self) -> [bool; 2] {
        self.outputs
            .each_ref()
            .map(|o| o.load(std::sync::atomic::Ordering::Relaxed))
    }

    /// [`ForwardPass::prepare`] for the images `previous` has drawn (the linear one, the
    /// display one or both; the linear one when it has drawn nothing yet): a pass that replaces
    /// another makes the pipelines its frames will use, and only those.
    pub fn prepare_like(&self, scene: &Scene, previous: &ForwardPass) -> Result<()> {
        let used = previous
            .outputs
            .each_ref()
            .map(|o| o.load(std::sync::atomic::Ordering::Relaxed));
        self.prepare_outputs(scene, if used.contains(&true) { used } else { [true, false] })
    }

    /// Creates the pipelines `scene`'s materials need for the images in `outputs` (linear,
    /// display), one after the other. (Made on several threads at once they took as long on
    /// lavapipe's two cores here, and a run of the suite so built crashed once in a way no rerun
    /// reproduced: serial until that is understood.)
    pub fn prepare_outputs(&self, scene: &Scene, outputs: [bool; 2]) -> Result<()> {
        let mut wanted: Vec<(bool, u32, bool)> = Vec::new();
        for m in &scene.materials {
            for (display, _) in outputs.iter().enumerate().filter(|o| *o.1) {
                let key = (
                    m.alpha_mode == AlphaMode::Blend,
                    features_with(m, &self.options.aa),
                    display == 1,
                );
                if !wanted.contains(&key) {
                    wanted.push(key);
                }
            }
        }
        wanted
            .iter()
            .try_for_each(|&(b, f, d)| self.pipeline(b, f, d).map(drop))
    }

    /// The options the pipelines were specialised for.
    pub fn options(&self) -> ForwardOptions {
        self.options
    }

    /// Declares the pass: clears a transient HDR image and depth buffer of `extent`, draws every
    /// object of `scene`. `uniforms` holds this frame's [`FrameUniforms`], written by the host;
    /// `shadows` are the slots' maps in slot order (read in the fragment shader).
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        uniforms: &'a Buffer,
        extent: vk::Extent2D,
        shadows: &[ImageHandle],
    ) -> ImageHandle {
        self.add_with(g, scene, gpu, uniforms, extent, shadows, ForwardTarget::default())
            .hdr
    }

    /// [`ForwardPass::add`] into `target`'s images (or new ones), leaving out `target.skip`.
    #[allow(clippy::too_many_arguments)]
    pub fn add_with<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        uniforms: &'a Buffer,
        extent: vk::Extent2D,
        shadows: &[ImageHandle],
        target: ForwardTarget<'a>,
    ) -> ForwardOutput {
        let display = target.display;
        let samples = self.options.aa.msaa.max(1);
        let (hdr, depth) = target.images.unwrap_or_else(|| {
            (
                g.create_image(
                    match (display.is_some(), samples > 1) {
                        (true, _) => "display",
                        (false, false) => "hdr",
                        (false, true) => "hdr (multisampled)",
                    },
                    GraphImageDesc::d2(self.color_format(display.is_some()), extent.width, extent.height)
                        .with_samples(samples),
                ),
                g.create_image(
                    if samples > 1 {
                        "depth (multisampled)"
                    } else {
                        "depth"
                    },
                    GraphImageDesc::d2(DEPTH_FORMAT, extent.width, extent.height).with_samples(samples),
                ),
            )
        });
        let ubo = g.import_buffer("frame uniforms", uniforms, Some(Access::HostWrite));
        let instances = target.instances.filter(|_| self.options.instanced);
        if self.options.instanced && instances.is_none() {
            log::error!("forward: made for instancing but given no instance buffer; the pass is skipped");
            return ForwardOutput { hdr, depth };
        }
        let instance_buffer =
            instances.map(|i| g.import_buffer("instances", i.buffer, Some(Access::HostWrite)));
        let name = match (self.options.capture, target.layer) {
            (None, _) => "forward",
            (Some(_), Some(_)) => "capture face",
            (Some(_), None) => "capture layered",
        };
        let mut p = g.add_pass(name, PassKind::Raster);
        p.read_buffer(ubo, Access::UniformRead);
        let shadows: Vec<ImageHandle> = if self.shadow_samplers.is_some() {
            shadows.iter().copied().take(MAX_SHADOWED).collect()
        } else {
            Vec::new()
        };
        for &s in &shadows {
            p.read(s, Access::FragmentSampled);
        }
        let ibl = self.ibl_sampler.as_ref().zip(target.ibl);
        if self.ibl_sampler.is_some() && target.ibl.is_none() {
            log::error!(
                "forward: made for image-based lighting but given no environment images; the pass is skipped"
            );
            return ForwardOutput { hdr, depth };
        }
        if let Some((_, images)) = ibl {
            for h in [images.specular, images.dfg, images.irradiance] {
                p.read(h, Access::FragmentSampled);
            }
        }
        let mut sky = match self.options.view {
            ViewMode::Lit => [0.45, 0.55, 0.7, 1.0],
            // No cascade, and alpha 0: the background (the display shows it black).
            ViewMode::Cascades => [-1.0, 0.0, 0.0, 0.0],
            _ => [0.0, 0.0, 0.0, 1.0],
        };
        if let Some(e) = display {
            // The background through the same transform as the shaded pixels.
            for c in &mut sky[..3] {
                *c = (*c * e).clamp(0.0, 1.0);
            }
        }
        let load = target.color_load.unwrap_or(Load::Clear(sky));
        let (hdr, depth) = match target.layer {
            Some(l) => (
                p.color_layer(hdr, l, load),
                p.depth_layer(depth, l, Load::Clear(1.0)),
            ),
            None => (p.color(hdr, load), p.depth(depth, Load::Clear(1.0))),
        };
        let layers = if self.options.capture == Some(CubeMode::Layered) {
            p.layers(6);
            6
        } else {
            1
        };
        if let Some(h) = instance_buffer {
            p.read_buffer(h, Access::VertexStorageRead);
        }
        let skip = target.skip.clone();
        let aa = self.options.aa;
        let flip = target.flip_winding;
        let sort_view = target.sort_view;
        let cull = target.cull.map(crate::view::Frustum::from_view_proj);
        let prepass = self.options.depth_prepass && self.options.capture.is_none();
        let view_mode = self.options.view;
        let counts = light_counts(&scene.lights);
        // LitRenderer re-specialises when the lights change; a caller driving the pass directly
        // is told once.
        if counts != self.options.light_counts
            && !self.warned.swap(true, std::sync::atomic::Ordering::Relaxed)
        {
            log::warn!(
                "forward: pipelines specialised for {:?} lights, the scene has {counts:?}; extra lights are ignored (make a new ForwardPass for the new light set)",
                self.options.light_counts
            );
        }
        p.record(move |ctx| {
            // Per slot: the sampled view, and the layers view (a cube's faces, for its raw depth).
            let shadow_views = shadows
                .iter()
                .map(|&h| {
                    let image = ctx.image(h)?;
                    Ok((image.sampled_array_view(), image.attachment_view()))
                })
                .collect::<Result<Vec<_>>>()?;
            let ibl_views = match ibl {
                Some((sampler, i)) => Some((
                    sampler,
                    ctx.image(i.specular)?.view(),
                    ctx.image(i.dfg)?.view(),
                    ctx.image(i.irradiance)?.view(),
                )),
                None => None,
            };
            let view = sort_view.unwrap_or_else(|| scene.camera.view());
            let seen = cull
                .map(|f| crate::view::culling::visible(&f, &crate::view::culling::object_boxes(scene, gpu)));
            // Opaque and masked first (grouped by feature set: one pipeline each, front to back
            // within a group so that the depth test rejects hidden fragments before they are
            // shaded), then blended back to front.
            // Each draw: (blended, feature set, view depth, the object whose material and
            // handedness it draws with, first instance, instances). Instanced: the runs of
            // visible objects of each batch (its nearest member's depth), else one per object.
            let visible =
                |i: usize| !skip.get(i).copied().unwrap_or(false) && seen.as_ref().is_none_or(|s| s[i]);
            let depth = |i: usize| {
                let center = scene.objects[i].transform.transform_point3(Vec3::ZERO);
                view.transform_point3(center).z
            };
            let entry = |i: usize, z: f32, first: u32, count: u32| {
                let m = &scene.materials[scene.objects[i].material];
                (
                    m.alpha_mode == AlphaMode::Blend,
                    features_with(m, &aa),
                    z,
                    i,
                    first,
                    count,
                )
            };
            let mut order: Vec<(bool, u32, f32, usize, u32, u32)> = Vec::new();
            match instances {
                Some(inst) => {
                    for b in &inst.layout.batches {
                        let mut run: Option<(u32, u32, f32)> = None;
                        for k in b.clone() {
                            let i = inst.layout.order[k as usize] as usize;
                            if visible(i) {
                                let z = depth(i);
                                run = Some(match run {
                                    Some((s, c, near)) => (s, c + 1, near.max(z)),
                                    None => (k, 1, z),
                                });
                            } else if let Some((s, c, z)) = run.take() {
                                order.push(entry(inst.layout.order[s as usize] as usize, z, s, c));
                            }
                        }
                        if let Some((s, c, z)) = run {
                            order.push(entry(inst.layout.order[s as usize] as usize, z, s, c));
                        }
                    }
                }
                None => order.extend(
                    (0..scene.objects.len())
                        .filter(|&i| visible(i))
                        .map(|i| entry(i, depth(i), 0, 1)),
                ),
            }
            order.sort_by(|a, b| {
                a.0.cmp(&b.0).then(if a.0 {
                    a.2.total_cmp(&b.2)
                } else {
                    a.1.cmp(&b.1).then(b.2.total_cmp(&a.2))
                })
            });
            let culled = seen.as_ref().map_or(0, |s| s.iter().filter(|v| !**v).count());
            let drawn = order.iter().map(|d| d.5 as usize).sum();
            for (k, v) in [drawn, culled, order.len()].into_iter().enumerate() {
                self.draws[k].store(v, std::sync::atomic::Ordering::Relaxed);
            }
            let cmd = &mut *ctx.cmd;
            // One descriptor list reused for every draw.
            let mut descriptors = Vec::with_capacity(3 + MATERIAL_TEXTURES.len() + 3 * MAX_SHADOWED + 3);
            // One draw of `order`'s entry with `pipeline` bound.
            let mut draw = |cmd: &mut crate::vk::Cmd,
                            pipeline: &Pipeline,
                            i: usize,
                            first_instance: u32,
                            count: u32| {
                let o = &scene.objects[i];
                let mat = &scene.materials[o.material];
                let b = &gpu.bindings[o.material];
                let tex = |k: usize| {
                    Descriptor::Texture(
                        gpu.textures[b[k].texture].view(),
                        &gpu.samplers[b[k].sampler],
                        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    )
                };
                descriptors.clear();
                descriptors.extend([
                    (
                        FRAME,
                        Descriptor::Uniform(uniforms, 0, std::mem::size_of::<FrameUniforms>() as u64),
                    ),
                    (MATERIALS, gpu.material(o.material)),
                ]);
                if let Some(inst) = instances {
                    descriptors.push((INSTANCES, Descriptor::Storage(inst.buffer, 0, inst.buffer.size())));
                }
                descriptors.extend(MATERIAL_TEXTURES.iter().enumerate().map(|(k, &b)| (b, tex(k))));
                if let (Some((cmp, raw)), Some((flat, cube))) = (&self.shadow_samplers, &self.placeholders) {
                    let layout = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
                    for (k, &[cmp_b, depth_b, cube_b]) in SHADOW_SLOTS.iter().enumerate() {
                        let flat = flat.sampled_array_view();
                        let (map, raw_view, cube_view) = match (shadow_views.get(k), self.options.shadowed[k])
                        {
                            (Some(&(v, faces)), Some((_, true))) => (flat, faces, v),
                            (Some(&(v, _)), _) => (v, v, cube.view()),
                            (None, _) => (flat, flat, cube.view()),
                        };
                        descriptors.push((cmp_b, Descriptor::Texture(map, cmp, layout)));
                        descriptors.push((depth_b, Descriptor::Texture(raw_view, raw, layout)));
                        descriptors.push((cube_b, Descriptor::Texture(cube_view, cmp, layout)));
                    }
                }
                if let Some((sampler, specular, dfg, irradiance)) = ibl_views {
                    let layout = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
                    descriptors.extend([
                        (IBL_SPECULAR, Descriptor::Texture(specular, sampler, layout)),
                        (IBL_DFG, Descriptor::Texture(dfg, sampler, layout)),
                        (IBL_IRRADIANCE, Descriptor::Texture(irradiance, sampler, layout)),
                    ]);
                }
                cmd.push_descriptors(pipeline, &descriptors);
                let mirrored = o.transform.determinant() < 0.0;
                let front_cw = mirrored != flip;
                cmd.set_cull_mode(if mat.double_sided {
                    vk::CullModeFlags::NONE
                } else {
                    vk::CullModeFlags::BACK
                });
                cmd.set_front_face(if front_cw {
                    vk::FrontFace::CLOCKWISE
                } else {
                    vk::FrontFace::COUNTER_CLOCKWISE
                });
                let push = Push {
                    model: o.transform.to_cols_array_2d(),
                    material: o.material as u32,
                    handedness: if mirrored { -1.0 } else { 1.0 },
                    face: target.face,
                    exposure: display.unwrap_or(1.0),
                };
                cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
                let r = gpu.ranges[o.mesh];
                cmd.draw_indexed(
                    r.index_count,
                    count * layers,
                    r.first_index,
                    r.base_vertex,
                    first_instance,
                );
            };
            let mut prepass_draws = 0;
            if prepass {
                // The opaque draws, in the same order, into the depth buffer alone; the lighting
                // below then passes its LESS_OR_EQUAL test only at the nearest surface.
                let mut bound: Option<(bool, Arc<Pipeline>)> = None;
                for &(blend, features, _, i, first_instance, count) in &order {
                    if blend || scene.materials[scene.objects[i].material].alpha_mode != AlphaMode::Opaque {
                        continue;
                    }
                    let key = textured(features) || view_mode == ViewMode::Uv;
                    if bound.as_ref().map(|b| b.0) != Some(key) {
                        let pipeline = self.prepass_pipeline(features, display.is_some())?;
                        cmd.bind_pipeline(&pipeline);
                        cmd.bind_vertex_buffer(&gpu.vertices, 0);
                        cmd.bind_index_buffer_u32(&gpu.indices, 0);
                        bound = Some((key, pipeline));
                    }
                    let pipeline = &bound.as_ref().expect("bound above").1;
                    draw(cmd, pipeline, i, first_instance, count);
                    prepass_draws += 1;
                }
            }
            self.draws[3].store(prepass_draws, std::sync::atomic::Ordering::Relaxed);
            let mut bound: Option<((bool, u32), Arc<Pipeline>)> = None;
            for (blend, features, _, i, first_instance, count) in order {
                if bound.as_ref().map(|b| b.0) != Some((blend, features)) {
                    let pipeline = self.pipeline(blend, features, display.is_some())?;
                    self.outputs[usize::from(display.is_some())]
                        .store(true, std::sync::atomic::Ordering::Relaxed);
                    cmd.bind_pipeline(&pipeline);
                    cmd.bind_vertex_buffer(&gpu.vertices, 0);
                    cmd.bind_index_buffer_u32(&gpu.indices, 0);
                    bound = Some(((blend, features), pipeline));
                }
                let pipeline = &bound.as_ref().expect("bound above").1;
                draw(cmd, pipeline, i, first_instance, count);
            }
            Ok(())
        });
        ForwardOutput { hdr, depth }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each key's modules define exactly the macros its fields name, and the lookup is by set
    /// (order-free, exact: a subset or an unknown macro finds nothing).
    #[test]
    fn forward_keys_pick_the_modules_their_fields_name() {
        for k in ForwardKey::ALL {
            let fs = k.fragment().unwrap();
            for (on, m) in [
                (k.shadows, "SHADOWS"),
                (k.textured, "TEXTURED"),
                (k.ibl, "IBL"),
                (k.coverage, "COVERAGE"),
            ] {
                assert_eq!(fs.defines.contains(&m), on, "{k:?}: {}", fs.name);
            }
            assert_eq!(
                fs.defines.len(),
                [k.shadows, k.textured, k.ibl, k.coverage]
                    .iter()
                    .filter(|b| **b)
                    .count()
            );
            let vs = k.vertex().unwrap();
            assert_eq!(vs.defines.contains(&"TEXTURED"), k.textured, "{k:?}: {}", vs.name);
            assert_eq!(
                vs.defines.contains(&"CAPTURE"),
                k.capture.is_some(),
                "{k:?}: {}",
                vs.name
            );
            assert_eq!(
                vs.defines.contains(&"LAYERED"),
                matches!(k.capture, Some(CubeMode::Layered | CubeMode::Multiview)),
                "{k:?}: {}",
                vs.name
            );
            assert_eq!(
                vs.defines.contains(&"INSTANCED"),
                k.instanced && k.capture.is_none()
            );
        }
        let key = ForwardKey {
            shadows: true,
            textured: true,
            ..Default::default()
        };
        assert_eq!(
            key.fragment().unwrap().name,
            shaders::FORWARD_FRAG_SHADOW_TEXTURED.name
        );
        assert_eq!(key.vertex().unwrap().name, shaders::FORWARD_VERT_TEXTURED.name);
        let frag = shaders::FORWARD_FRAG_VARIANTS;
        assert_eq!(
            shaders::variant(frag, &["TEXTURED", "SHADOWS"]).unwrap().name,
            shaders::FORWARD_FRAG_SHADOW_TEXTURED.name
        );
        assert_eq!(
            shaders::variant(frag, &[]).unwrap().name,
            shaders::FORWARD_FRAG.name
        );
        assert!(shaders::variant(frag, &["SHADOWS", "NO_SUCH_MACRO"]).is_none());
        assert!(shaders::variant(shaders::FORWARD_VERT_VARIANTS, &["LAYERED"]).is_none());
        assert_eq!(frag.len(), 16);
    }

    /// The vertex stage's constants by name, with their values.
    fn vertex_named(i: &StageInterface, vs: &ShaderModule) -> Vec<(&'static str, u32)> {
        i.vertex(vs)
            .unwrap()
            .into_iter()
            .map(|(id, v)| {
                let c = vs.spec_constants.iter().find(|c| c.id == id).unwrap();
                (c.name, v)
            })
            .collect()
    }

    #[test]
    fn both_stages_get_the_same_counts() {
        let cases = [
            // (in varyings, material vectors, lights, slots) -> (material, lights, slots)
            ((true, 5, 1, Some(1)), (5, 1, 1)),
            ((true, 7, 2, Some(2)), (7, 2, 2)),
            // Clamped to what the shaders declare at most and read at least.
            ((true, 2, 6, Some(4)), (4, 2, 2)),
            ((true, 9, 0, None), (7, 0, 0)),
            // Draw values from the uniform blocks: the fewest declared on both sides.
            ((false, 7, 2, Some(1)), (4, 0, 1)),
        ];
        for ((in_varyings, material_values, lights, shadow_slots), want) in cases {
            let i = StageInterface {
                in_varyings,
                material_values,
                lights,
                shadow_slots,
            };
            for vs in [
                &shaders::FORWARD_VERT,
                &shaders::FORWARD_VERT_CAPTURE_LAYERED_TEXTURED,
            ] {
                let v = vertex_named(&i, vs);
                let f: Vec<(&str, u32)> = i.fragment().collect();
                let get =
                    |list: &[(&str, u32)], name: &str| list.iter().find(|(n, _)| *n == name).map(|p| p.1);
                assert_eq!(get(&v, "DRAW_VALUES_WRITTEN"), get(&f, "DRAW_VALUES_IN_VARYINGS"));
                for (written, read) in [
                    ("DRAW_MATERIAL_VALUES_WRITTEN", "DRAW_MATERIAL_VALUES_READ"),
                    ("DRAW_VALUE_LIGHTS_WRITTEN", "DRAW_VALUE_LIGHTS_READ"),
                ] {
                    assert_eq!(get(&v, written), get(&f, read), "{written} / {read} for {i:?}");
                }
                let got = (
                    get(&v, "DRAW_MATERIAL_VALUES_WRITTEN").unwrap(),
                    get(&v, "DRAW_VALUE_LIGHTS_WRITTEN").unwrap(),
                    get(&v, "VERTEX_SHADOW_SLOTS_WRITTEN").unwrap(),
                );
                assert_eq!(got, want, "{i:?}");
                // The fragment stage names the slot count only with its shadow variant.
                let read_slots = get(&f, "VERTEX_SHADOW_SLOTS_READ");
                assert_eq!(read_slots, shadow_slots.map(|_| want.2), "{i:?}");
            }
        }
        // Every name the fragment side sets exists in the modules it is used with.
        let i = StageInterface {
            in_varyings: true,
            material_values: 5,
            lights: 1,
            shadow_slots: Some(1),
        };
        assert!(shaders::FORWARD_FRAG_SHADOW.specialization(i.fragment()).is_ok());
        let mirror = StageInterface {
            shadow_slots: None,
            ..i
        };
        assert!(shaders::MIRROR_FRAG.specialization(mirror.fragment()).is_ok());
        assert!(shaders::MIRROR_FRAG.specialization(i.fragment()).is_err());
    }
}
