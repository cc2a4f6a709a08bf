//! Shadow maps (Williams 1978): a depth-only pass from each shadow-casting light, then the
//! lighting pass compares each receiver's light-space depth w with the stored depth w':
//! lit when w ≤ w' + ε.
//!
//! - Directional lights: orthographic, fitted to the scene's bounds (tight near and far).
//! - Spot lights: perspective from the outer cone angle, near and far fitted to the bounds.
//! - Directional lights with cascades ([`crate::view::CascadeSettings`]): one orthographic map
//!   per slice of the camera's view depth, the layers of one depth image, drawn by one layered
//!   pass (`gl_Layer`, each caster instanced over the cascades its bounds reach) or one pass per
//!   layer; fitting and stabilisation in [`crate::view::cascade_views`].
//! - Point lights: a cube of six 90° shadow maps, rendered as six passes, one layered pass
//!   (`gl_Layer`) or one multiview pass (a six-view mask, where the driver is trusted with it); the face matrices come from [`crate::scene::cube`], so rendering and the
//!   lighting's cube lookup agree by construction.
//!
//! The passes are declared in the render graph: a scene without shadow-casting lights declares
//! none and allocates no shadow map; a map nothing reads is culled with its pass.
//!
//! Bias. `Hardware` is the rasteriser's constant + slope-scaled depth bias (`vkCmdSetDepthBias`,
//! dynamic, with clamp). `NormalOffset` moves the receiver along its normal by a number of shadow
//! texels (Holbert 2011, "Normal Offset Shadows"). `Auto` derives the offset from the texel's
//! world-space footprint t, the receiver slope θ (angle between normal and light) and the filter
//! radius r (texels): a receiver point lifted by d along its normal sits d / cos θ above its own
//! plane along the light ray (θ: normal to light), while across a texel's footprint on the plane
//! (t / cos θ long) the stored depth, measured along the light's axis, varies by up to
//! t · sin φ / cos θ (φ: normal to axis; φ = θ for a directional light). Lifting by
//! d = √2 · t · (r + 1) · sin φ clears the (r + 1)-texel footprint at every slope (√2: the texel
//! diagonal), plus two depth-format quanta along the light for rounding. This is the slope-scaled
//! bias of "Common Techniques to Improve Shadow Depth Maps" (Microsoft, 2012) applied as a
//! receiver offset, bounded as θ → 90° because sin θ ≤ 1.

use std::cell::OnceCell;
use std::rc::Rc;
use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3};

use super::forward::Instances;
use crate::error::{Error, Result};
use crate::graph::{BufferHandle, Fresh, GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::{AlphaMode, GpuScene, Light, Scene, Vertex};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders;
use crate::view::{CascadeSet, MAX_CASCADES, MAX_SHADOWED};
// The shared vocabulary, re-exported where it used to live.
pub use crate::view::{
    light_view, point_view, BiasMode, CubeMode, DepthFormat, Filter, LightView, PointView, ShadowProjection,
    ShadowSettings, ShadowUpdate,
};
use crate::vk::{
    Binding, BindingKind, Buffer, BufferDesc, Context, Descriptor, GraphicsPipelineDesc, MemoryLocation,
    Pipeline,
};

/// A shadow map declared in the graph, with its projection.
#[derive(Debug, Clone, Copy)]
pub struct ShadowMap {
    /// The depth image (read it with `Access::FragmentSampled`); a cube for point lights.
    pub image: ImageHandle,
    /// Whether it is a point light's cube (else a 2D map: directional and spot lights). The
    /// projections themselves are [`crate::view::ShadowProjection::of`] the light.
    pub cube: bool,
    /// Index of the light in the scene.
    pub light: usize,
    /// The settings it was rendered with.
    pub settings: ShadowSettings,
}

#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    mvp: [[f32; 4]; 4],
    material: u32,
    /// Layered cube pass: the first of the light's six faces in [`ShadowFacesGpu`].
    face_base: u32,
    /// Instanced variants: the draw's first caster in the instance buffer.
    instance_base: u32,
    /// Instanced layered variants: the first layer and the layers per caster.
    layer_first: u32,
    layer_count: u32,
}

// The single-face pass reads `mvp` and `material` only (its instanced variant the instance
// base too); the layered one calls the matrix `model` (the light's faces multiply it in the
// shader).
assert_glsl_layout!(
    [shaders::SHADOW_VERT.structs, shaders::SHADOW_FRAG.structs],
    "Push" => Push { mvp, material } beyond { face_base, instance_base, layer_first, layer_count }
);
assert_glsl_layout!(
    shaders::SHADOW_VERT_INSTANCED.structs,
    "Push" => Push { mvp, material, face_base, instance_base } beyond { layer_first, layer_count }
);
assert_glsl_layout!(
    [shaders::SHADOW_LAYERED_VERT.structs, shaders::SHADOW_LAYERED_VERT_MULTIVIEW.structs],
    "Push" => Push { mvp: "model", material, face_base } beyond { instance_base, layer_first, layer_count }
);
assert_glsl_layout!(
    [shaders::SHADOW_LAYERED_VERT_INSTANCED.structs, shaders::SHADOW_LAYERED_VERT_MULTIVIEW_INSTANCED.structs],
    "Push" => Push { mvp: "model", material, face_base, instance_base, layer_first, layer_count }
);

/// The instanced variants' transforms (the camera views' instance buffer).
const INSTANCES: u32 = match shaders::SHADOW_VERT_INSTANCED.binding("Instances") {
    Some(b) => b.binding,
    None => panic!("shadow.vert (instanced variant) declares no Instances buffer"),
};
const _: () = assert!(
    matches!(shaders::SHADOW_LAYERED_VERT_INSTANCED.binding("Instances"), Some(b) if b.binding == INSTANCES),
    "the shadow vertex stages read their instances at one binding"
);

/// The layered shadow passes' own uniform block: each shadow slot's layer matrices (world to
/// layer clip space), [`MAX_CASCADES`] a slot: a point light's six cube faces or a directional
/// light's cascades; mirrors `ShadowFaces` in `shaders/shadow_layered.vert`.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct ShadowFacesGpu {
    /// [`MAX_CASCADES`] matrices per shadow slot (zero where unused).
    pub layers: [[[f32; 4]; 4]; MAX_CASCADES * MAX_SHADOWED],
}

assert_glsl_layout!(shaders::SHADOW_LAYERED_VERT.structs, "ShadowFaces" => ShadowFacesGpu { layers });

impl ShadowFacesGpu {
    /// The layers of the slots' projections (`projections` in slot order).
    pub fn new(projections: &[(ShadowProjection, ShadowSettings)]) -> Self {
        Self {
            layers: std::array::from_fn(|i| match projections.get(i / MAX_CASCADES) {
                Some((ShadowProjection::Cube(p), _)) => p
                    .faces
                    .get(i % MAX_CASCADES)
                    .map_or([[0.0; 4]; 4], |f| f.to_cols_array_2d()),
                Some((ShadowProjection::Cascades(c), _)) => c
                    .views
                    .get(i % MAX_CASCADES)
                    .map_or([[0.0; 4]; 4], |v| v.view_proj.to_cols_array_2d()),
                _ => [[0.0; 4]; 4],
            }),
        }
    }
}

/// The shadow passes of one depth format. Their pipelines (opaque casters, alpha-tested casters
/// — masked and blended materials test their alpha in the shadow pass too — each single-face or
/// layered) come from the context's cache when a pass is first recorded: a frame whose shadow
/// maps nothing reads culls the passes and creates no pipeline.
pub struct ShadowPass {
    ctx: Context,
    /// One [`ShadowFacesGpu`] per frame in flight (the layered point-shadow pass's block).
    faces: Vec<Buffer>,
    /// Layered cube rendering (needs `shaderOutputLayer` and `shaderOutputViewportIndex`).
    layered: bool,
    /// Multiview cube rendering (needs `multiview` on a driver that renders it right).
    multiview: bool,
    /// Whether the fallback from an untrusted multiview cube was logged.
    fallback_warned: std::cell::Cell<bool>,
    format: DepthFormat,
    /// Per light index: the signature ([`ShadowPass::signature`]) of what its cached map holds,
    /// set when the map's pass is recorded (a declared pass the graph culls writes nothing).
    written: std::cell::RefCell<std::collections::HashMap<usize, u64>>,
    /// Per frame slot: the shadow slots' projections [`ShadowPass::update`] was given (the
    /// cascaded maps are drawn with them).
    projections: Vec<Vec<(ShadowProjection, ShadowSettings)>>,
    /// The casters drawn into each cascade of the last cascaded map recorded.
    cascade_draws: std::cell::RefCell<Vec<u32>>,
    /// Whether casters outside a shadow view are left out of it.
    culling: crate::view::Culling,
    /// The last recorded pass's (drawn, culled) casters (a single map, a cube face or a
    /// layered cube; not cascades).
    caster_draws: std::cell::Cell<(usize, usize)>,
    /// The draw calls of the last recorded pass (any kind).
    draw_calls: std::cell::Cell<usize>,
}

impl ShadowPass {
    /// The passes for `format`, with their uniform block for each of `frames_in_flight` slots.
    pub fn new(ctx: &Context, format: DepthFormat, frames_in_flight: usize) -> Result<Self> {
        let f = ctx.info().features;
        let faces = (0..frames_in_flight.max(1))
            .map(|i| {
                ctx.create_buffer(&BufferDesc {
                    name: format!("shadow faces {i}"),
                    size: std::mem::size_of::<ShadowFacesGpu>() as u64,
                    usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                    location: MemoryLocation::CpuToGpu,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            ctx: ctx.clone(),
            faces,
            layered: f.shader_output_layer && f.shader_output_viewport_index,
            multiview: ctx.info().multiview_cube_trusted(),
            fallback_warned: Default::default(),
            culling: crate::view::Culling::default(),
            caster_draws: Default::default(),
            draw_calls: Default::default(),
            format,
            written: Default::default(),
            projections: vec![Vec::new(); frames_in_flight.max(1)],
            cascade_draws: Default::default(),
        })
    }

    /// The casters drawn into each cascade of the last cascaded map recorded (a caster is drawn
    /// into the cascades whose light-space box its bounds overlap).
    pub fn cascade_draws(&self) -> Vec<u32> {
        self.cascade_draws.borrow().clone()
    }

    /// Forgets every cached map (after the scene's meshes or materials were edited in place and
    /// uploaded again): the next frame renders each map.
    pub fn invalidate(&self) {
        self.written.borrow_mut().clear();
    }

    /// What every map depends on alike: each object's transform, mesh and material, and the
    /// skinned meshes' poses (the casters, and the scene bounds the projections are fitted to).
    /// Hashed once per frame.
    fn casters_signature(scene: &Scene) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        scene.animations.hash_skinned_pose(&mut h);
        for o in &scene.objects {
            (o.mesh, o.material).hash(&mut h);
            o.transform
                .to_cols_array()
                .iter()
                .for_each(|c| c.to_bits().hash(&mut h));
        }
        h.finish()
    }

    /// What light `li`'s map depends on: the light's placement, cone and range (not its colour),
    /// the settings, and the casters (`casters`, [`ShadowPass::casters_signature`]).
    fn signature(scene: &Scene, li: usize, settings: &ShadowSettings, casters: u64) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        format!("{:?} {settings:?}", scene.lights[li].with_color(Vec3::ZERO)).hash(&mut h);
        casters.hash(&mut h);
        h.finish()
    }

    /// Light `li`'s map as a graph image of `desc`: the cached one, when it holds what `sig`
    /// describes (then nothing is to be rendered: `None` as the second value), else the image to
    /// render into.
    fn map_image(
        &self,
        g: &mut RenderGraph<'_, '_>,
        scene: &Scene,
        li: usize,
        desc: GraphImageDesc,
        settings: &ShadowSettings,
        sig: u64,
    ) -> (ImageHandle, bool) {
        let name = if desc.cube {
            format!("shadow cube {li}")
        } else {
            format!("shadow map {li}")
        };
        // Only the maps the lighting's shadow slots read are cached: writing a cached image
        // keeps its pass (the graph cannot cull what a later frame may read), so a light past
        // the slots keeps a transient map, which is culled with its pass.
        let slot = crate::view::shadowed_lights(scene).contains(&li);
        if settings.update == ShadowUpdate::EveryFrame || !slot {
            return (g.create_image(name, desc), true);
        }
        let usage = vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
        let (img, fresh) = g.cached_image(&name, desc, usage);
        let current = fresh == Fresh::No && self.written.borrow().get(&li) == Some(&sig);
        (img, !current)
    }

    /// A square depth map of `layers` layers (a cube's six when `cube`), one mip.
    fn layered_desc(&self, size: u32, layers: u32, cube: bool) -> GraphImageDesc {
        GraphImageDesc {
            format: self.format.vk(),
            extent: vk::Extent2D {
                width: size,
                height: size,
            },
            layers,
            mips: 1,
            cube,
            samples: 1,
        }
    }

    /// Notes that light `li`'s map now holds `sig` (from the recording of its pass).
    fn mark_written(&self, li: usize, sig: u64) {
        self.written.borrow_mut().insert(li, sig);
    }

    /// Writes frame slot `slot`'s block (the slot's previous frame has completed): the cube faces
    /// of the shadowed point lights among `projections` (slot order).
    pub fn update(&mut self, slot: usize, projections: &[(ShadowProjection, ShadowSettings)]) -> Result<()> {
        let n = self.faces.len();
        self.projections[slot % n] = projections.to_vec();
        self.faces[slot % n].write(0, bytemuck::bytes_of(&ShadowFacesGpu::new(projections)))
    }

    /// How a point light's cube is rendered under `asked`: what the device can do of it.
    fn cube_mode(&self, asked: CubeMode) -> CubeMode {
        match asked {
            CubeMode::Multiview if self.multiview => CubeMode::Multiview,
            CubeMode::Multiview | CubeMode::Layered if self.layered => CubeMode::Layered,
            _ => CubeMode::SixPasses,
        }
    }

    /// The depth pipeline for opaque or alpha-tested casters: one face (`SixPasses`, also the
    /// 2D maps), six layers or six views; `instanced`: transforms from the instance buffer.
    fn pipeline(&self, masked: bool, mode: CubeMode, instanced: bool) -> Result<Arc<Pipeline>> {
        let all = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let frame = Binding {
            binding: 0,
            kind: BindingKind::UniformBuffer,
            stages: vk::ShaderStageFlags::VERTEX,
        };
        let materials = Binding {
            binding: 1,
            kind: BindingKind::UniformBuffer,
            stages: all,
        };
        let base = Binding {
            binding: 2,
            kind: BindingKind::Texture,
            stages: vk::ShaderStageFlags::FRAGMENT,
        };
        let instances = Binding {
            binding: INSTANCES,
            kind: BindingKind::StorageBuffer,
            stages: vk::ShaderStageFlags::VERTEX,
        };
        let layered = mode != CubeMode::SixPasses;
        let name = format!(
            "shadow {}{}{}",
            match mode {
                CubeMode::SixPasses => "opaque",
                CubeMode::Layered => "layered",
                CubeMode::Multiview => "multiview",
            },
            if masked { " masked" } else { "" },
            if instanced { " instanced" } else { "" }
        );
        let fs = if masked { Some(&shaders::SHADOW_FRAG) } else { None };
        let vs = match (mode, instanced) {
            (CubeMode::SixPasses, false) => &shaders::SHADOW_VERT,
            (CubeMode::SixPasses, true) => &shaders::SHADOW_VERT_INSTANCED,
            (CubeMode::Layered, false) => &shaders::SHADOW_LAYERED_VERT,
            (CubeMode::Layered, true) => &shaders::SHADOW_LAYERED_VERT_INSTANCED,
            (CubeMode::Multiview, false) => &shaders::SHADOW_LAYERED_VERT_MULTIVIEW,
            (CubeMode::Multiview, true) => &shaders::SHADOW_LAYERED_VERT_MULTIVIEW_INSTANCED,
        };
        let bindings: Vec<Binding> = [
            (layered, frame),
            (true, materials),
            (masked, base),
            (instanced, instances),
        ]
        .into_iter()
        .filter_map(|(used, b)| used.then_some(b))
        .collect();
        let mut d = GraphicsPipelineDesc::new(&name, vs, fs);
        d.vertex_stride = std::mem::size_of::<Vertex>() as u32;
        d.attributes = &crate::view::VERTEX_ATTRIBUTES;
        d.depth_format = Some(self.format.vk());
        d.dynamic_depth_bias = true;
        d.depth_clamp = true;
        d.dynamic_cull = true;
        d.push_constant_size = std::mem::size_of::<Push>() as u32;
        if mode == CubeMode::Multiview {
            d.view_mask = 0b11_1111;
        }
        d.bindings = &bindings;
        self.ctx.graphics_pipeline(&d)
    }

    /// Declares the depth passes of each shadow-casting light, in scene order (one for a 2D map,
    /// one layered pass or six for a point light's cube); returns their maps. A scene without
    /// such lights declares nothing.
    /// `slot` is the frame-in-flight slot whose [`ShadowPass::update`] wrote the faces the
    /// layered cube pass reads. With `instances` (the camera views' transforms, in their
    /// [`InstanceLayout`](super::forward::InstanceLayout) order), the casters of one batch that
    /// reach the same layers are one instanced draw; without, each caster is its own draw (the
    /// maps agree up to the rounding of the transform's product, which the instanced single-face
    /// pass forms on the GPU).
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        settings: ShadowSettings,
        slot: usize,
        instances: Option<Instances<'a>>,
    ) -> Result<Vec<ShadowMap>> {
        let uniforms = &self.faces[slot % self.faces.len()];
        if settings.format != self.format {
            return Err(Error::Invalid(format!(
                "shadow pipelines built for {:?}, settings ask for {:?}",
                self.format, settings.format
            )));
        }
        if settings.size == 0 {
            return Err(Error::Invalid("shadow map size must be at least 1".into()));
        }
        // The projections fit the scene's bounds (a walk over every vertex): computed by the first
        // pass that is recorded, so passes the graph culls cost no more than their declaration.
        let bounds: Rc<OnceCell<(Vec3, Vec3)>> = Rc::default();
        let casters = Self::casters_signature(scene);
        let inst = instances
            .filter(|_| scene.lights.iter().any(Light::casts_shadows))
            .map(|i| {
                (
                    i,
                    g.import_buffer("instances", i.buffer, Some(crate::vk::Access::HostWrite)),
                )
            });
        let mut maps = Vec::new();
        for (li, light) in scene.lights.iter().enumerate() {
            if !light.casts_shadows() {
                continue;
            }
            if matches!(light, Light::Point { .. }) {
                let sig = Self::signature(scene, li, &settings, casters);
                let image =
                    self.add_cube(g, scene, gpu, inst, settings, li, bounds.clone(), uniforms, sig)?;
                maps.push(ShadowMap {
                    image,
                    cube: true,
                    light: li,
                    settings,
                });
                continue;
            }
            let slot_index = crate::view::shadowed_lights(scene).iter().position(|&l| l == li);
            let cascades =
                slot_index.and_then(|k| match self.projections[slot % self.projections.len()].get(k) {
                    Some((ShadowProjection::Cascades(c), _)) => Some(&**c),
                    _ => None,
                });
            if let (Some(c), Some(k)) = (cascades, slot_index) {
                let image = self.add_cascades(g, scene, gpu, inst, settings, li, k, c, uniforms, casters)?;
                maps.push(ShadowMap {
                    image,
                    cube: false,
                    light: li,
                    settings,
                });
                continue;
            }
            let sig = Self::signature(scene, li, &settings, casters);
            let desc = GraphImageDesc::d2(self.format.vk(), settings.size, settings.size);
            let (img, render) = self.map_image(g, scene, li, desc, &settings, sig);
            if !render {
                maps.push(ShadowMap {
                    image: img,
                    cube: false,
                    light: li,
                    settings,
                });
                continue;
            }
            let mut p = g.add_pass(format!("shadow {li}"), PassKind::Raster);
            read_instances(&mut p, inst);
            let img = p.depth(img, Load::Clear(1.0));
            let bias = settings.bias;
            let bounds = bounds.clone();
            p.record(move |ctx| {
                let bounds = *bounds.get_or_init(|| scene.bounds());
                let view = light_view(light, bounds, settings.size).expect("directional or spot light");
                self.mark_written(li, sig);
                let ranges = self.caster_views(scene, gpu, &[view.view_proj]);
                self.draw_casters(ctx.cmd, scene, gpu, inst, bias, view.view_proj, None, 0, &|o| {
                    ranges[o]
                })
            });
            maps.push(ShadowMap {
                image: img,
                cube: false,
                light: li,
                settings,
            });
        }
        Ok(maps)
    }

    /// Declares light `li`'s cascaded map (shadow slot `k`): one layered pass over the cascades,
    /// or one pass per cascade where the device cannot pick a layer in the vertex stage.
    #[allow(clippy::too_many_arguments)]
    fn add_cascades<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        inst: Option<(Instances<'a>, BufferHandle)>,
        settings: ShadowSettings,
        li: usize,
        k: usize,
        cascades: &'a CascadeSet,
        uniforms: &'a crate::vk::Buffer,
        casters: u64,
    ) -> Result<ImageHandle> {
        use std::hash::{Hash, Hasher};
        let n = cascades.views.len() as u32;
        // The cached map holds these cascades' matrices: a camera that stays within a snapped
        // texel keeps them (stabilised), so the map is kept.
        let mut h = std::collections::hash_map::DefaultHasher::new();
        Self::signature(scene, li, &settings, casters).hash(&mut h);
        for v in &cascades.views {
            v.view_proj
                .to_cols_array()
                .iter()
                .for_each(|c| c.to_bits().hash(&mut h));
        }
        let sig = h.finish();
        let desc = self.layered_desc(settings.size, n, false);
        let (mut img, render) = self.map_image(g, scene, li, desc, &settings, sig);
        if !render {
            return Ok(img);
        }
        let bias = settings.bias;
        // Each caster's cascades: those whose light-space box its bounds overlap (every box spans
        // the scene's depth along the light, so a caster between a slice and the light is kept),
        // found when the pass is declared (`ShadowPass::cascade_draws` reports each cascade's
        // draws; a pass name that held them would split the timings frame by frame).
        let ranges: Rc<Vec<InstanceRange>> = Rc::new(caster_cascades(scene, cascades));
        let draws = cascade_draw_counts(&ranges, n);
        let face_base = (MAX_CASCADES * k) as u32;
        if self.layered {
            let ubo = g.import_buffer("shadow faces", uniforms, Some(crate::vk::Access::HostWrite));
            let mut p = g.add_pass(format!("shadow {li} cascades"), PassKind::Raster);
            p.read_buffer(ubo, crate::vk::Access::UniformRead);
            read_instances(&mut p, inst);
            p.layers(n);
            img = p.depth(img, Load::Clear(1.0));
            p.record(move |ctx| {
                *self.cascade_draws.borrow_mut() = draws;
                self.mark_written(li, sig);
                self.draw_casters(
                    ctx.cmd,
                    scene,
                    gpu,
                    inst,
                    bias,
                    Mat4::IDENTITY,
                    Some((uniforms, CubeMode::Layered)),
                    face_base,
                    &|o| ranges[o],
                )
            });
        } else {
            for c in 0..n {
                let mut p = g.add_pass(format!("shadow {li} cascade {c}"), PassKind::Raster);
                read_instances(&mut p, inst);
                img = p.depth_layer(img, c, Load::Clear(1.0));
                let ranges = ranges.clone();
                let draws = draws.clone();
                p.record(move |ctx| {
                    if c == 0 {
                        *self.cascade_draws.borrow_mut() = draws;
                    }
                    if c == n - 1 {
                        self.mark_written(li, sig);
                    }
                    let inside = |o: usize| {
                        ranges[o]
                            .filter(|&(a, m)| (a..a + m).contains(&c))
                            .map(|_| (0, 1))
                    };
                    let vp = cascades.views[c as usize].view_proj;
                    self.draw_casters(ctx.cmd, scene, gpu, inst, bias, vp, None, 0, &inside)
                });
            }
        }
        Ok(img)
    }

    /// Whether casters outside a shadow view are left out of it (on by default).
    pub fn set_culling(&mut self, culling: crate::view::Culling) {
        self.culling = culling;
    }

    /// The casters the last recorded shadow pass (a spot or directional map, a cube face or a
    /// layered cube; cascades report [`ShadowPass::cascade_draws`]) drew, and those it left
    /// out as outside its views.
    pub fn last_caster_draws(&self) -> (usize, usize) {
        self.caster_draws.get()
    }

    /// The draw calls the last recorded shadow pass (of any kind) made: one per caster drawn,
    /// fewer when instanced.
    pub fn last_draw_calls(&self) -> usize {
        self.draw_calls.get()
    }

    /// Each caster's (first, count) range of `views` (view-projections) it may reach, None:
    /// none. The views' near planes are ignored (the pipelines clamp depth, so a caster between
    /// the light and the near plane still writes the map); with culling off, every view.
    fn caster_views(&self, scene: &Scene, gpu: &GpuScene, views: &[Mat4]) -> Vec<InstanceRange> {
        let n = views.len() as u32;
        if self.culling == crate::view::Culling::Off {
            self.caster_draws.set((scene.objects.len(), 0));
            return vec![Some((0, n)); scene.objects.len()];
        }
        let boxes = crate::view::culling::object_boxes(scene, gpu);
        let frusta: Vec<crate::view::Frustum> = views
            .iter()
            .map(|&v| crate::view::Frustum::from_view_proj(v).without_near())
            .collect();
        let ranges: Vec<InstanceRange> = boxes
            .iter()
            .map(|b| {
                let hits = |f: &crate::view::Frustum| b.is_none_or(|(lo, hi)| f.overlaps_box(lo, hi));
                let first = frusta.iter().position(hits)? as u32;
                let last = frusta.iter().rposition(hits)? as u32;
                Some((first, last - first + 1))
            })
            .collect();
        let drawn = ranges.iter().filter(|r| r.is_some()).count();
        self.caster_draws.set((drawn, ranges.len() - drawn));
        ranges
    }

    /// Records the casters of one depth pass: `mvp` per object, or, when `faces` (the pass's
    /// [`ShadowFacesGpu`] buffer) is given, the pipelines of `mode`'s one-pass layers (instanced
    /// over the layers for the layered pass, one instance for multiview). `ranges` gives each
    /// object's (first layer, layer count), None: not drawn. With `inst`, the runs of a batch's
    /// members with the same range are one draw ([`caster_draws`]).
    #[allow(clippy::too_many_arguments)] // one call site per pass kind; a struct would only rename them
    fn draw_casters(
        &self,
        cmd: &mut crate::vk::Cmd<'_>,
        scene: &Scene,
        gpu: &GpuScene,
        inst: Option<(Instances<'_>, BufferHandle)>,
        bias: BiasMode,
        view_proj: Mat4,
        faces: Option<(&crate::vk::Buffer, CubeMode)>,
        face_base: u32,
        ranges: &dyn Fn(usize) -> InstanceRange,
    ) -> Result<()> {
        let (constant, slope, clamp) = match bias {
            BiasMode::Hardware {
                constant,
                slope,
                clamp,
            } => (constant, slope, clamp),
            _ => (0.0, 0.0, 0.0),
        };
        let instances = inst.map(|i| i.0);
        let mut bound: Option<(bool, Arc<Pipeline>)> = None;
        let mode = faces.map_or(CubeMode::SixPasses, |f| f.1);
        let mut descriptors = Vec::with_capacity(4);
        let draws = caster_draws(scene, instances.map(|i| i.layout), ranges);
        self.draw_calls.set(draws.len());
        for d in draws {
            let o = &scene.objects[d.object];
            let mat = &scene.materials[o.material];
            let masked = mat.alpha_mode != AlphaMode::Opaque;
            if bound.as_ref().map(|b| b.0) != Some(masked) {
                let pipeline = self.pipeline(masked, mode, instances.is_some())?;
                cmd.bind_pipeline(&pipeline);
                cmd.bind_vertex_buffer(&gpu.vertices, 0);
                cmd.bind_index_buffer_u32(&gpu.indices, 0);
                cmd.set_depth_bias(constant, clamp, slope);
                cmd.set_cull_mode(vk::CullModeFlags::NONE);
                cmd.set_front_face(vk::FrontFace::COUNTER_CLOCKWISE);
                bound = Some((masked, pipeline));
            }
            let pipeline = &bound.as_ref().expect("bound above").1;
            let b = gpu.bindings[o.material][0];
            descriptors.clear();
            descriptors.push((1, gpu.material(o.material)));
            if masked {
                descriptors.push((
                    2,
                    Descriptor::Texture(
                        gpu.textures[b.texture].view(),
                        &gpu.samplers[b.sampler],
                        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    ),
                ));
            }
            if let Some((u, _)) = faces {
                descriptors.push((0, Descriptor::Uniform(u, 0, vk::WHOLE_SIZE)));
            }
            if let Some(i) = instances {
                descriptors.push((INSTANCES, Descriptor::Storage(i.buffer, 0, i.buffer.size())));
            }
            cmd.push_descriptors(pipeline, &descriptors);
            let m = match (faces.is_some(), instances.is_some()) {
                (true, _) => o.transform,
                (false, true) => view_proj,
                (false, false) => view_proj * o.transform,
            };
            let (first_instance, instance_count, members) = match d.members {
                Some((_, n)) => (0, n * d.layers.1, n),
                None => (d.layers.0, d.layers.1, 1),
            };
            debug_assert!(members > 0);
            let push = Push {
                mvp: m.to_cols_array_2d(),
                material: o.material as u32,
                face_base,
                instance_base: d.members.map_or(0, |m| m.0),
                layer_first: d.layers.0,
                layer_count: d.layers.1,
            };
            cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
            let r = gpu.ranges[o.mesh];
            cmd.draw_indexed(
                r.index_count,
                instance_count,
                r.first_index,
                r.base_vertex,
                first_instance,
            );
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn add_cube<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        inst: Option<(Instances<'a>, BufferHandle)>,
        settings: ShadowSettings,
        li: usize,
        bounds: Rc<OnceCell<(Vec3, Vec3)>>,
        uniforms: &'a crate::vk::Buffer,
        sig: u64,
    ) -> Result<ImageHandle> {
        let light = &scene.lights[li];
        let desc = self.layered_desc(settings.size, 6, true);
        let (mut img, render) = self.map_image(g, scene, li, desc, &settings, sig);
        if !render {
            return Ok(img);
        }
        let bias = settings.bias;
        // The light's shadow slot gives its faces' place in [`ShadowFacesGpu`]; lights past the
        // slots are culled (the lighting does not read them), so their faces are never needed.
        let face_base = MAX_CASCADES as u32
            * crate::view::shadowed_lights(scene)
                .iter()
                .position(|&l| l == li)
                .unwrap_or(0) as u32;
        let mode = self.cube_mode(settings.cube);
        let fell_back = mode != settings.cube && settings.cube == CubeMode::Multiview;
        if fell_back && !self.fallback_warned.replace(true) {
            log::warn!(
                "multiview cube not trusted on {} ({}); rendering point-light cubes as {mode:?}",
                self.ctx.info().name,
                self.ctx.info().driver
            );
        }
        if mode != CubeMode::SixPasses {
            let ubo = g.import_buffer("shadow faces", uniforms, Some(crate::vk::Access::HostWrite));
            let mut p = g.add_pass(format!("shadow {li} cube"), PassKind::Raster);
            p.read_buffer(ubo, crate::vk::Access::UniformRead);
            read_instances(&mut p, inst);
            if mode == CubeMode::Multiview {
                p.view_mask(0b11_1111);
            } else {
                p.layers(6);
            }
            img = p.depth(img, Load::Clear(1.0));
            let bounds = bounds.clone();
            p.record(move |ctx| {
                self.mark_written(li, sig);
                let bounds = *bounds.get_or_init(|| scene.bounds());
                let point = point_view(light, bounds, settings.size).expect("a point light");
                // Layered: each caster's range of faces (the layer is the instance); multiview
                // draws all six views at once, so a caster is left out only when it reaches none.
                let mut ranges = self.caster_views(scene, gpu, &point.faces);
                if mode == CubeMode::Multiview {
                    ranges.iter_mut().for_each(|r| *r = r.map(|_| (0, 1)));
                }
                self.draw_casters(
                    ctx.cmd,
                    scene,
                    gpu,
                    inst,
                    bias,
                    Mat4::IDENTITY,
                    Some((uniforms, mode)),
                    face_base,
                    &|o| ranges[o],
                )
            });
        } else {
            for face in 0..6 {
                let mut p = g.add_pass(format!("shadow {li} face {face}"), PassKind::Raster);
                read_instances(&mut p, inst);
                img = p.depth_layer(img, face as u32, Load::Clear(1.0));
                let bounds = bounds.clone();
                p.record(move |ctx| {
                    let bounds = *bounds.get_or_init(|| scene.bounds());
                    let point = point_view(light, bounds, settings.size).expect("a point light");
                    // The six faces are one write: the last one recorded marks the map.
                    if face == 5 {
                        self.mark_written(li, sig);
                    }
                    let ranges = self.caster_views(scene, gpu, &point.faces[face..face + 1]);
                    self.draw_casters(
                        ctx.cmd,
                        scene,
                        gpu,
                        inst,
                        bias,
                        point.faces[face],
                        None,
                        0,
                        &|o| ranges[o],
                    )
                });
            }
        }
        Ok(img)
    }
}

/// A caster's (first instance, instance count) in a layered pass, None: not drawn.
type InstanceRange = Option<(u32, u32)>;

/// One draw of a depth pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct CasterDraw {
    /// The object whose mesh and material it draws (a batch's first member drawn).
    object: usize,
    /// Instanced: (first entry in the instance buffer, casters); None: `object` alone.
    members: Option<(u32, u32)>,
    /// (first layer, layers) each caster is drawn into.
    layers: (u32, u32),
}

/// The draws of one depth pass, from each object's range of layers: one per caster drawn, or,
/// with `layout`, one per run of consecutive members of a batch (one mesh and material) that
/// reach the same layers.
fn caster_draws(
    scene: &Scene,
    layout: Option<&super::forward::InstanceLayout>,
    ranges: &dyn Fn(usize) -> InstanceRange,
) -> Vec<CasterDraw> {
    let Some(layout) = layout else {
        return (0..scene.objects.len())
            .filter_map(|o| {
                ranges(o).map(|layers| CasterDraw {
                    object: o,
                    members: None,
                    layers,
                })
            })
            .collect();
    };
    let mut draws = Vec::new();
    for b in &layout.batches {
        let mut run: Option<CasterDraw> = None;
        for k in b.clone() {
            let o = layout.order[k as usize] as usize;
            let r = ranges(o);
            match (&mut run, r) {
                (Some(d), Some(layers)) if d.layers == layers => {
                    if let Some(m) = &mut d.members {
                        m.1 += 1;
                    }
                }
                _ => {
                    draws.extend(run.take());
                    run = r.map(|layers| CasterDraw {
                        object: o,
                        members: Some((k, 1)),
                        layers,
                    });
                }
            }
        }
        draws.extend(run);
    }
    draws
}

/// Declares a depth pass's read of the instance buffer, when it draws instanced.
fn read_instances(
    p: &mut crate::graph::PassBuilder<'_, '_, '_>,
    inst: Option<(Instances<'_>, BufferHandle)>,
) {
    if let Some((_, h)) = inst {
        p.read_buffer(h, crate::vk::Access::VertexStorageRead);
    }
}

/// How many casters each of `n` cascades draws, from their ranges.
fn cascade_draw_counts(ranges: &[InstanceRange], n: u32) -> Vec<u32> {
    let mut d = vec![0u32; n as usize];
    for &(a, m) in ranges.iter().flatten() {
        for c in a..(a + m).min(n) {
            d[c as usize] += 1;
        }
    }
    d
}

/// Each object's cascades as (first, count): the range of cascades whose light-space box (x and
/// y; every box spans the scene's depth along the light) its world bounds overlap, None when it
/// reaches none. Skinned objects, whose vertices move on the GPU, reach every cascade.
pub fn caster_cascades(scene: &Scene, cascades: &CascadeSet) -> Vec<InstanceRange> {
    let n = cascades.views.len() as u32;
    let skinned: std::collections::HashSet<usize> =
        scene.animations.skinned.iter().map(|s| s.object).collect();
    let mut local: Vec<Option<(Vec3, Vec3)>> = vec![None; scene.meshes.len()];
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(oi, o)| {
            if skinned.contains(&oi) {
                return Some((0, n));
            }
            let (lo, hi) = *local[o.mesh].get_or_insert_with(|| {
                scene.meshes[o.mesh].vertices.iter().fold(
                    (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                    |(a, b), v| {
                        let p = Vec3::from(v.position);
                        (a.min(p), b.max(p))
                    },
                )
            });
            if lo.x > hi.x {
                return None;
            }
            let corners: [Vec3; 8] = std::array::from_fn(|i| {
                o.transform.transform_point3(Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                ))
            });
            let hits: Vec<u32> = (0..n)
                .filter(|&c| {
                    let vp = cascades.views[c as usize].view_proj;
                    let (mut a, mut b) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
                    for p in &corners {
                        let q = vp.project_point3(*p).truncate();
                        a = a.min(q);
                        b = b.max(q);
                    }
                    a.x <= 1.0 && b.x >= -1.0 && a.y <= 1.0 && b.y >= -1.0
                })
                .collect();
            match (hits.first(), hits.last()) {
                (Some(&a), Some(&b)) => Some((a, b - a + 1)),
                _ => None,
            }
        })
        .collect()
}
