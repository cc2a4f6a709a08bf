//! A lit scene renderer built from the passes: forward shading, then the display transform.
//! Shared by the samples that show a scene as it is (`forward`, `gltf_viewer`).

use ash::vk;

use super::forward::{ForwardOptions, ForwardPass};
use super::shadow::ShadowPass;
use super::tonemap::TonemapPass;
use crate::error::Result;
use crate::graph::{ImageHandle, RenderGraph};
use crate::scene::{CameraShift, GpuScene, Scene};
use crate::view::{shadowed_lights, FrameUniforms, ShadowProjection, ShadowSettings, ViewMode};
use crate::vk::{Buffer, BufferDesc, Context, MemoryLocation};

/// Passes a caller adds at the named points of [`LitRenderer::frame_with`]; each default returns
/// its input unchanged (declares nothing).
pub trait FrameHooks<'a> {
    /// After lighting, before tonemapping: gets the linear image ([`crate::view::HDR_FORMAT`]),
    /// returns the one to tonemap (a post effect's output, or the input after reading it).
    fn after_lighting(
        &self,
        _g: &mut RenderGraph<'_, 'a>,
        hdr: ImageHandle,
        _extent: vk::Extent2D,
    ) -> Result<ImageHandle> {
        Ok(hdr)
    }

    /// After tonemapping: gets the display image ([`super::tonemap::DISPLAY_FORMAT`]), returns
    /// the frame's result (an overlay's output, or the input).
    fn after_tonemap(
        &self,
        _g: &mut RenderGraph<'_, 'a>,
        display: ImageHandle,
        _extent: vk::Extent2D,
    ) -> Result<ImageHandle> {
        Ok(display)
    }

    /// Whether [`FrameHooks::after_lighting`] declares anything this frame (true unless a hook
    /// says otherwise). When it does not, and the scene and view allow it, the lighting writes
    /// the display image itself (the display transform fused into its last colour pass, no
    /// linear image and no tonemap pass) and `after_lighting` is not called.
    fn uses_linear(&self) -> bool {
        true
    }
}

/// No hooks: [`LitRenderer::frame_with`] is then [`LitRenderer::frame`].
#[derive(Debug, Clone, Copy, Default)]
pub struct NoHooks;

impl FrameHooks<'_> for NoHooks {
    fn uses_linear(&self) -> bool {
        false
    }
}

/// What [`LitRenderer::shaded`] produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shaded {
    /// The linear image of the forward pass ([`crate::view::HDR_FORMAT`]).
    Hdr(ImageHandle),
    /// A finished display image (the shadow-map debug view).
    Display(ImageHandle),
}

/// The shadow maps of a frame in slot order, each with whether it is a point light's cube.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ShadowMaps(pub Vec<(ImageHandle, bool)>);

impl ShadowMaps {
    /// The maps alone, in slot order.
    pub fn images(&self) -> Vec<ImageHandle> {
        self.0.iter().map(|(m, _)| *m).collect()
    }
}

/// How a [`LitRenderer`] draws.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LitOptions {
    /// Shadow mapping for the shadow-casting lights (None: no shadows).
    ///
    /// Default: `None`.
    pub shadows: Option<ShadowSettings>,
    /// Debug view.
    ///
    /// Default: `ViewMode::Lit`.
    pub view: ViewMode,
    /// Reflection mapping for the scene's perfect mirrors (None: mirrors shade as metal).
    ///
    /// Default: `None`.
    pub reflections: Option<super::reflect::ReflectionSettings>,
    /// The reflectance model of the lighting.
    ///
    /// Default: `Shading::Gltf`.
    pub shading: crate::view::Shading,
    /// Where the scene's fragment shaders read each draw's values (same image either way).
    ///
    /// Default: `DrawValues::Auto`.
    pub draw_values: super::forward::DrawValues,
    /// Image-based lighting: the environment (the one given to
    /// [`LitRenderer::with_environment`], else the default sky) lights every material in place
    /// of the scene's constant ambient, in the lit view and the environment terms' views. None:
    /// the constant ambient.
    ///
    /// Default: `None`.
    pub ibl: Option<super::ibl::IblSettings>,
    /// Anti-aliasing of the lighting: multisampling (resolved in linear HDR before the display
    /// transform), alpha to coverage, specular anti-aliasing. Shadow maps and probe captures stay
    /// single-sampled.
    ///
    /// Default: `Antialiasing::default()` (single-sampled).
    pub aa: crate::view::Antialiasing,
    /// View-frustum culling of the objects in the camera's view and in every shadow view.
    ///
    /// Default: `Culling::Frustum`.
    pub culling: crate::view::Culling,
    /// Automatic instancing of the camera views' and the shadow passes' draws.
    ///
    /// Default: `Instancing::On`.
    pub instancing: crate::view::Instancing,
    /// A depth-only pass over the camera view's opaque objects before the lighting.
    ///
    /// Default: `DepthPrepass::Off`.
    pub depth_prepass: crate::view::DepthPrepass,
}

impl LitOptions {
    /// The environment probe image-based lighting reads, if it reads one.
    pub fn environment_probe(&self) -> Option<crate::view::EnvironmentProbe> {
        match self.ibl.filter(|_| self.view.lit_by_environment())?.source {
            super::ibl::IblSource::Probe(p) => Some(p),
            super::ibl::IblSource::Environment => None,
        }
    }

    /// The reflection passes' settings: the ones given, else the defaults where an environment
    /// probe needs a capture; none in the texture-coordinate view (data about the material, not
    /// a picture: no mirror passes).
    pub fn reflection_settings(&self) -> Option<super::reflect::ReflectionSettings> {
        self.reflections
            .or_else(|| self.environment_probe().map(|_| Default::default()))
            .filter(|_| self.view != ViewMode::Uv)
    }

    /// The lighting pass's options for `scene` under these options.
    fn forward(&self, scene: &Scene) -> ForwardOptions {
        ForwardOptions::for_scene(scene, self.shadows, self.view)
            .with_shading(self.shading)
            .with_draw_values(self.draw_values)
            .with_ibl(self.ibl.map(|i| super::forward::IblShading {
                energy_compensation: i.energy_compensation,
            }))
            .with_aa(self.aa)
            .with_instancing(self.instancing == crate::view::Instancing::On)
            .with_depth_prepass(self.depth_prepass == crate::view::DepthPrepass::On)
    }
}

/// Owns a scene on the GPU, the pipelines and one uniform buffer per frame in flight.
pub struct LitRenderer {
    ctx: Context,
    /// The scene (objects may be moved between frames; geometry is fixed at upload).
    pub scene: Scene,
    gpu: GpuScene,
    forward: ForwardPass,
    tonemap: TonemapPass,
    uniforms: Vec<Buffer>,
    shadow: ShadowPass,
    depth_view: Option<super::tonemap::DepthView>,
    options: LitOptions,
    reflect: Option<super::reflect::ReflectionPass>,
    /// The view-projection each slot's uniforms were written with.
    view_proj: Vec<glam::Mat4>,
    /// The last frame's width / height (cascades are fitted to the camera at it).
    aspect: f32,
    /// Depth-fitted cascades: the reduction of the main view's depth, and the latest visible
    /// view-depth range it returned.
    depth_range: Option<super::depth_range::DepthRange>,
    visible: Option<(f32, f32)>,
    /// Exposure applied before the display transform.
    pub exposure: f32,
    /// Whether [`LitRenderer::display`] keeps its image as a root of the frame (default `true`):
    /// the frame's view is rendered every frame even when nothing in the graph reads it (a
    /// headless frame that does not read back, or an image the caller uses in a later frame).
    /// With `false`, an unread display image is culled with the passes that feed it, and the
    /// graph warns once, naming it ([`crate::graph::RenderGraph::watch`]).
    pub keep_display: bool,
    /// Bytes of texels one [`LitRenderer::update`] uploads at most when the scene gained
    /// textures (at least one texture per frame): the rest follow in the next frames, drawn with
    /// their slots' neutral defaults meanwhile ([`GpuScene::sync_within`]). None (the default):
    /// every new texture in the frame that needs it.
    pub upload_budget: Option<u64>,
    /// Per frame slot, the objects' transforms in instancing order, and that order
    /// (instanced camera views only).
    instance_buffers: Vec<Buffer>,
    instance_layouts: Vec<super::forward::InstanceLayout>,
    /// What the latest scene synchronisation uploaded.
    uploaded: crate::scene::Uploaded,
    /// The frame's extra views ([`LitRenderer::update_views`]).
    views: Vec<ExtraView>,
    /// The environment's light (image-based lighting on, in a view it lights).
    ibl: Option<super::ibl::EnvironmentLighting>,
    /// The environment behind the geometry (image-based lighting in the lit view, where no
    /// mirror passes draw it).
    sky: Option<super::mirror::SkyBackground>,
    /// The skinned meshes' skinning pass (None without any).
    skinning: Option<super::skinning::SkinningPass>,
    /// The multisample resolve (None when single-sampled).
    resolve: Option<super::resolve::ResolvePass>,
}

/// One view of a scene in a frame: a camera and the size of the image it renders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// The camera.
    pub camera: crate::scene::Camera,
    /// The image size (its aspect ratio is the projection's).
    pub extent: vk::Extent2D,
}

struct ExtraView {
    view: View,
    uniforms: Vec<Buffer>,
    view_proj: Vec<glam::Mat4>,
}

impl LitRenderer {
    /// Uploads `scene` and creates the pipelines (no shadows, lit view).
    pub fn new(ctx: &Context, scene: Scene, frames_in_flight: usize) -> Result<Self> {
        Self::with_options(ctx, scene, frames_in_flight, LitOptions::default())
    }

    /// Uploads `scene` and creates the pipelines for `options`.
    pub fn with_options(
        ctx: &Context,
        scene: Scene,
        frames_in_flight: usize,
        options: LitOptions,
    ) -> Result<Self> {
        Self::with_environment(ctx, scene, frames_in_flight, options, None)
    }

    /// [`LitRenderer::with_options`] with a static environment cube for the sky and the mirrors
    /// (None: the default sky).
    pub fn with_environment(
        ctx: &Context,
        scene: Scene,
        frames_in_flight: usize,
        options: LitOptions,
        environment: Option<super::reflect::Environment>,
    ) -> Result<Self> {
        if let Some(c) = options.shadows.and_then(|s| s.cascades) {
            c.validate()?;
        }
        options.aa.validate(ctx.info())?;
        let gpu = GpuScene::upload(ctx, &scene)?;
        let skinning = super::skinning::SkinningPass::new(ctx, &scene, &gpu, frames_in_flight)?;
        let forward_options = options.forward(&scene);
        let forward = ForwardPass::new(ctx, forward_options)?;
        // The environment lights the scene (and is the mirrors' sky): the one given, else the
        // default sky.
        // An environment probe's light comes from its capture, made by the reflection passes
        // (with the default reflection settings where none are given).
        let probe = options.environment_probe();
        let reflections = options.reflection_settings();
        let (environment, ibl) = match options.ibl.filter(|_| options.view.lit_by_environment()) {
            Some(settings) => {
                let env = match environment {
                    Some(e) => e,
                    None => super::reflect::Environment::sky(ctx)?,
                };
                let ibl = match (probe, reflections) {
                    (Some(_), Some(r)) => {
                        let mips = if r.mips {
                            crate::vk::mip_count(r.face_size, r.face_size)
                        } else {
                            1
                        };
                        super::ibl::EnvironmentLighting::for_probe(ctx, r.face_size, mips, settings)?
                    }
                    _ => super::ibl::EnvironmentLighting::new(ctx, env.clone(), settings)?,
                };
                (Some(env), Some(ibl))
            }
            None => (environment, None),
        };
        let reflect = match reflections {
            Some(r) => super::reflect::ReflectionPass::new(
                ctx,
                &scene,
                forward_options,
                r,
                frames_in_flight,
                environment,
                probe,
            )?,
            None => None,
        };
        // Always there: it owns no pipeline until a shadow pass is recorded, and the graph culls
        // the passes when the lighting does not read their maps (shadows off).
        let mut shadow = ShadowPass::new(ctx, options.shadows.unwrap_or_default().format, frames_in_flight)?;
        shadow.set_culling(options.culling);
        let uniforms = (0..frames_in_flight.max(1))
            .map(|i| {
                ctx.create_buffer(&BufferDesc {
                    name: format!("frame uniforms {i}"),
                    size: std::mem::size_of::<FrameUniforms>() as u64,
                    usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                    location: MemoryLocation::CpuToGpu,
                })
            })
            .collect::<Result<_>>()?;
        let mut renderer = Self {
            ctx: ctx.clone(),
            scene,
            gpu,
            forward,
            tonemap: TonemapPass::new(ctx)?,
            uniforms,
            shadow,
            depth_view: if options.view == ViewMode::ShadowMap {
                Some(super::tonemap::DepthView::new(ctx)?)
            } else {
                None
            },
            options,
            reflect,
            view_proj: vec![glam::Mat4::IDENTITY; frames_in_flight.max(1)],
            exposure: 1.0,
            keep_display: true,
            upload_budget: None,
            instance_buffers: Vec::new(),
            instance_layouts: Vec::new(),
            aspect: 16.0 / 9.0,
            depth_range: match options.shadows.and_then(|s| s.cascades) {
                Some(c) if c.fit == crate::view::CascadeFit::Sdsm => {
                    Some(super::depth_range::DepthRange::new(ctx, frames_in_flight)?)
                }
                _ => None,
            },
            visible: None,
            uploaded: Default::default(),
            views: Vec::new(),
            sky: match (ibl.as_ref().and_then(|e| e.environment()), options.view) {
                (Some(env), ViewMode::Lit) => Some(super::mirror::SkyBackground::new(
                    ctx,
                    env.clone(),
                    options.aa.msaa,
                )?),
                _ => None,
            },
            ibl,
            skinning,
            resolve: match options.aa.multisampled() {
                true => Some(super::resolve::ResolvePass::new(
                    ctx,
                    options.aa.resolve,
                    crate::view::linear_format(options.view),
                )?),
                false => None,
            },
        };
        // Every slot's instances, so that a frame declared before the first update draws.
        for k in 0..renderer.uniforms.len() {
            renderer.update_instances(k)?;
        }
        // The pipelines of the image the frames will draw: the display image where the display
        // transform is fused into the lighting ([`LitRenderer::display`]), else the linear one
        // (the other is made on first use).
        let fused = renderer.fused_exposure().is_some();
        renderer
            .forward
            .prepare_outputs(&renderer.scene, [!fused, fused])?;
        Ok(renderer)
    }

    /// The shadow slots' projections this frame, in slot order (they follow the lights and the
    /// scene bounds; cascades follow the scene's camera at the last [`LitRenderer::update`]'s
    /// aspect, extra views included).
    pub fn shadow_projections(&self) -> Vec<(ShadowProjection, ShadowSettings)> {
        let Some(st) = self.options.shadows else {
            return Vec::new();
        };
        let bounds = self.scene.bounds();
        let cam = &self.scene.camera;
        shadowed_lights(&self.scene)
            .into_iter()
            .filter_map(|li| {
                ShadowProjection::for_view(
                    &self.scene.lights[li],
                    bounds,
                    &st,
                    cam,
                    self.aspect,
                    self.visible,
                )
                .map(|p| (p, st))
            })
            .collect()
    }

    /// Writes the uniforms of frame slot `slot` (whose previous frame has completed).
    ///
    /// The scene may change between frames: moved objects and lights need nothing; a light added
    /// or removed re-specialises the lighting pipelines (from the pipeline cache) before this
    /// frame; meshes, images, samplers and materials added, removed or replaced are synchronised
    /// incrementally ([`GpuScene::sync`]: only new meshes and images are uploaded, without
    /// waiting; what the scene no longer holds is freed once the frames in flight that used it
    /// complete; [`LitRenderer::last_upload`] says what was sent). A material edited in place is
    /// seen; a mesh's or image's data edited in place (the same allocation) is not: call
    /// [`LitRenderer::upload_scene`]. Mirrors added or removed get or lose their probes (a first
    /// mirror in a renderer built without one reflects the default sky).
    pub fn update(&mut self, slot: usize, extent: vk::Extent2D) -> Result<()> {
        self.update_shifted(slot, extent, &CameraShift::default())
    }

    /// [`LitRenderer::update`] through a jittered or lens-shifted camera.
    pub fn update_shifted(&mut self, slot: usize, extent: vk::Extent2D, shift: &CameraShift) -> Result<()> {
        if !self.gpu.is_current(&self.scene) {
            self.uploaded = self.gpu.sync_within(&self.ctx, &self.scene, self.upload_budget)?;
            self.scene_changed()?;
        } else {
            self.uploaded = Default::default();
        }
        let wanted = self.options.forward(&self.scene);
        if wanted != self.forward.options() {
            self.respecialise(wanted)?;
        }
        self.sync_probes()?;
        let (view_proj, eye) = self
            .scene
            .camera
            .shifted_view_proj((extent.width, extent.height), shift);
        self.aspect = extent.width.max(1) as f32 / extent.height.max(1) as f32;
        if let Some(r) = &mut self.depth_range {
            // The slot's previous frame has completed: its reduction is the freshest result.
            if let Some(v) = r.take(slot)? {
                self.visible = Some(v);
            }
        }
        let shadows = self.shadow_projections();
        let n = self.uniforms.len();
        self.view_proj[slot % n] = view_proj;
        self.shadow.update(slot, &shadows)?;
        if let Some(r) = &mut self.reflect {
            r.update(&self.scene, slot, &shadows)?;
        }
        if let Some(s) = &mut self.skinning {
            s.update(&self.scene, slot)?;
        }
        let u = self.frame_uniforms(view_proj, eye, &shadows);
        self.uniforms[slot % n].write(0, bytemuck::bytes_of(&u))?;
        self.update_instances(slot)
    }

    /// Writes slot `slot`'s instance buffer (instanced camera views): the objects' transforms
    /// in the layout's order, the buffer grown to the object count when it is short.
    fn update_instances(&mut self, slot: usize) -> Result<()> {
        if !self.forward.options().instanced {
            return Ok(());
        }
        let n = self.uniforms.len();
        while self.instance_buffers.len() < n {
            self.instance_buffers
                .push(self.instance_buffer(self.instance_buffers.len(), 1)?);
            self.instance_layouts.push(Default::default());
        }
        let k = slot % n;
        let layout = super::forward::InstanceLayout::of(&self.scene);
        let need = self.scene.objects.len().max(1);
        if (self.instance_buffers[k].size() as usize) < need * 64 {
            // Room for growth: a scene that adds objects one by one reallocates rarely.
            self.instance_buffers[k] = self.instance_buffer(k, need + need / 2)?;
        }
        let data: Vec<[f32; 16]> = layout.transforms(&self.scene).collect();
        self.instance_buffers[k].write(0, bytemuck::cast_slice(&data))?;
        self.instance_layouts[k] = layout;
        Ok(())
    }

    fn instance_buffer(&self, slot: usize, objects: usize) -> Result<Buffer> {
        self.ctx.create_buffer(&BufferDesc {
            name: format!("instances {slot}"),
            size: 64 * objects.max(1) as u64,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::CpuToGpu,
        })
    }

    /// Slot `slot`'s instances, when the camera views are instanced.
    fn instances(&self, slot: usize) -> Option<super::forward::Instances<'_>> {
        let k = slot % self.uniforms.len().max(1);
        match (self.instance_buffers.get(k), self.instance_layouts.get(k)) {
            (Some(buffer), Some(layout)) if self.forward.options().instanced => {
                Some(super::forward::Instances { buffer, layout })
            }
            _ => None,
        }
    }

    /// A view's uniforms: the camera, the lights, the shadow slots, and the environment probe
    /// where the environment's light comes from one.
    fn frame_uniforms(
        &self,
        view_proj: glam::Mat4,
        eye: glam::Vec3,
        shadows: &[(ShadowProjection, ShadowSettings)],
    ) -> FrameUniforms {
        let mut u = FrameUniforms::with_camera(&self.scene, view_proj, eye, shadows);
        let probe = self
            .reflect
            .as_ref()
            .and_then(|r| Some(&r.probes()[r.environment_probe()?.0]))
            .filter(|_| self.options.environment_probe().is_some_and(|e| e.box_projected));
        if let Some(p) = probe {
            u.probe = crate::view::EnvironmentProbeGpu::box_projected(p);
        }
        u
    }

    /// Uploads the scene's meshes, materials and images again, all of them (after editing a
    /// mesh's or an image's data in place; [`LitRenderer::update`] follows every other edit by
    /// itself). The previous upload is freed once the frames in flight that read it complete.
    pub fn upload_scene(&mut self) -> Result<()> {
        self.gpu = GpuScene::upload(&self.ctx, &self.scene)?;
        self.scene_changed()
    }

    /// What the latest [`LitRenderer::update`] uploaded to follow the scene's edits (nothing in
    /// a frame without one).
    pub fn last_upload(&self) -> crate::scene::Uploaded {
        self.uploaded
    }

    /// After the scene's data on the GPU changed: the skinning pass follows the meshes' places,
    /// cached shadow maps are drawn again, the pipelines follow the materials and lights.
    fn scene_changed(&mut self) -> Result<()> {
        self.skinning =
            super::skinning::SkinningPass::new(&self.ctx, &self.scene, &self.gpu, self.uniforms.len())?;
        self.shadow.invalidate();
        let wanted = self.options.forward(&self.scene);
        if wanted != self.forward.options() {
            return self.respecialise(wanted);
        }
        // The same specialisation: only new materials' pipelines are made (the rest are cache
        // hits), and the lighting pass (its placeholders, samplers) is kept.
        self.forward.prepare_like(&self.scene, &self.forward)?;
        if let Some(r) = &mut self.reflect {
            r.set_forward_options(&self.ctx, &self.scene, wanted)?;
        }
        Ok(())
    }

    /// Follows the scene's mirrors: new probes when mirrors were added or removed, the
    /// reflection passes dropped when none is left, and made (with the default sky) when the
    /// first mirror appears in a renderer built with reflections on.
    fn sync_probes(&mut self) -> Result<()> {
        let Some(settings) = self.options.reflection_settings() else {
            return Ok(());
        };
        let fif = self.uniforms.len();
        let forward = self.forward.options();
        if let Some(r) = &mut self.reflect {
            if !r.sync_probes(&self.ctx, &self.scene, forward, settings, fif)? {
                self.reflect = None;
            }
        } else if !super::reflect::mirrors(&self.scene).is_empty() {
            self.reflect = super::reflect::ReflectionPass::new(
                &self.ctx,
                &self.scene,
                forward,
                settings,
                fif,
                None,
                self.options.environment_probe(),
            )?;
        }
        Ok(())
    }

    /// A job that makes, ahead of time, the lighting pipelines this renderer would need were the
    /// scene's lights `lights` and its materials `materials` (for the images its frames draw;
    /// pass the scene's own materials with any the game will add): run it on any thread, and a
    /// later frame that reaches that light set takes them from the context's pipeline cache
    /// instead of stalling on their creation (the slow part of adding a light or a material of a
    /// new feature set: on lavapipe about 90 ms per lighting variant, one per material feature
    /// set). For the light sets and materials a game knows it will reach, as a level loads. The
    /// reflection captures' variants are not included (they are made at the change).
    pub fn pipeline_warmup(
        &self,
        lights: &[crate::scene::Light],
        materials: &[crate::scene::Material],
    ) -> impl FnOnce() -> Result<()> + Send + 'static {
        let mut scene = Scene {
            materials: materials.to_vec(),
            lights: lights.to_vec(),
            ..Default::default()
        };
        scene.light_bake = self.scene.light_bake.clone();
        scene.light_bake.truncate(lights.len());
        let wanted = self.options.forward(&scene);
        let drawn = self.forward.outputs_drawn();
        let fused = self.fused_exposure().is_some();
        let outputs = if drawn.contains(&true) {
            drawn
        } else {
            [!fused, fused]
        };
        let ctx = self.ctx.clone();
        move || ForwardPass::new(&ctx, wanted)?.prepare_outputs(&scene, outputs)
    }

    fn respecialise(&mut self, wanted: ForwardOptions) -> Result<()> {
        let forward = ForwardPass::new(&self.ctx, wanted)?;
        forward.prepare_like(&self.scene, &self.forward)?;
        self.forward = forward;
        if let Some(r) = &mut self.reflect {
            r.set_forward_options(&self.ctx, &self.scene, wanted)?;
        }
        Ok(())
    }

    /// Writes the uniforms of the frame's extra views for slot `slot` (after
    /// [`LitRenderer::update`], which writes the main view's): view `i` is then drawn by
    /// [`LitRenderer::lighting_view`] with index `i`.
    pub fn update_views(&mut self, slot: usize, views: &[View]) -> Result<()> {
        let n = self.uniforms.len();
        while self.views.len() < views.len() {
            let k = self.views.len();
            let uniforms = (0..n)
                .map(|i| {
                    self.ctx.create_buffer(&BufferDesc {
                        name: format!("view {k} uniforms {i}"),
                        size: std::mem::size_of::<FrameUniforms>() as u64,
                        usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                        location: MemoryLocation::CpuToGpu,
                    })
                })
                .collect::<Result<_>>()?;
            self.views.push(ExtraView {
                view: views[k],
                uniforms,
                view_proj: vec![glam::Mat4::IDENTITY; n],
            });
        }
        self.views.truncate(views.len());
        let shadows = self.shadow_projections();
        let frames: Vec<(glam::Mat4, FrameUniforms)> = views
            .iter()
            .map(|view| {
                let e = view.extent;
                let (view_proj, eye) = view
                    .camera
                    .shifted_view_proj((e.width, e.height), &CameraShift::default());
                (view_proj, self.frame_uniforms(view_proj, eye, &shadows))
            })
            .collect();
        for ((v, view), (view_proj, u)) in self.views.iter_mut().zip(views).zip(frames) {
            v.view = *view;
            v.view_proj[slot % n] = view_proj;
            v.uniforms[slot % n].write(0, bytemuck::bytes_of(&u))?;
        }
        Ok(())
    }

    /// The standard frame with named hook points: shadow maps → probe captures → lighting →
    /// [`FrameHooks::after_lighting`] (the linear image, before tonemapping) → the display
    /// transform → [`FrameHooks::after_tonemap`] (the display image); returns what the last hook
    /// returns. A game adds its own passes at those points without copying the frame. The
    /// shadow-map debug view has no lighting step, so it calls neither hook.
    pub fn frame_with<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        hooks: &dyn FrameHooks<'a>,
    ) -> Result<ImageHandle> {
        if let Some(exposure) = self.fused_exposure().filter(|_| !hooks.uses_linear()) {
            let maps = self.shadow_maps(g, slot)?;
            let cubes = self.captures(g, slot, &maps);
            let ubo = &self.uniforms[slot % self.uniforms.len()];
            let view_proj = self.view_proj[slot % self.view_proj.len()];
            let reduce = self.depth_range.as_ref().map(|r| (r, slot));
            let display = self.lighting_with(
                g,
                slot,
                ubo,
                view_proj,
                None,
                extent,
                &maps,
                &cubes,
                Some(exposure),
                reduce,
            );
            let out = hooks.after_tonemap(g, display, extent)?;
            self.root(g, out);
            return Ok(out);
        }
        let out = match self.shaded(g, slot, extent)? {
            Shaded::Display(d) => d,
            Shaded::Hdr(hdr) => {
                let hdr = hooks.after_lighting(g, hdr, extent)?;
                let display = self.display_transform(g, hdr, extent);
                hooks.after_tonemap(g, display, extent)?
            }
        };
        // The frame's result is its root (not the display image a hook replaced).
        self.root(g, out);
        Ok(out)
    }

    /// Declares the shadow passes (one per shadow-casting light; those the lighting does not read
    /// are culled), forward shading and the display transform; returns the display image.
    pub fn frame<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
    ) -> Result<ImageHandle> {
        self.frame_with(g, slot, extent, &NoHooks)
    }

    /// The exposure of the display transform when the lighting can apply it itself (the
    /// standard frame then has no linear image and no tonemap pass; with mirrors, the mirror and
    /// sky passes that follow the lighting apply it too): the lit view (its exposure) and the
    /// unlit view without mirrors (1), of a scene without blended materials. None otherwise.
    pub fn fused_exposure(&self) -> Option<f32> {
        let exposure = match self.options.view {
            ViewMode::Lit => self.exposure,
            ViewMode::Unlit => 1.0,
            _ => return None,
        };
        let mirrors_ok = self.reflect.is_none() || self.options.view == ViewMode::Lit;
        // Multisampled frames resolve in linear HDR, before the display transform.
        (mirrors_ok && self.depth_view.is_none() && !self.scene_blends() && self.resolve.is_none())
            .then_some(exposure)
    }

    /// The display transform of a linear image (`hdr`) for this renderer's view: exposure, clamp
    /// and sRGB encoding for the lit view; clamp and sRGB encoding for the unlit view (colours);
    /// the stored value itself for the data views (shadow, depth, normal as 0.5 + 0.5·n, uv).
    /// The result is kept as a root of the frame unless [`LitRenderer::keep_display`] is off.
    pub fn display<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        hdr: ImageHandle,
        extent: vk::Extent2D,
    ) -> ImageHandle {
        let out = self.display_transform(g, hdr, extent);
        self.root(g, out);
        out
    }

    /// [`LitRenderer::display`] without keeping the result.
    fn display_transform<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        hdr: ImageHandle,
        extent: vk::Extent2D,
    ) -> ImageHandle {
        let exposure = match self.options.view {
            ViewMode::Lit => self.exposure,
            // A colour view: base colours are colours, sRGB-encoded like the lit image (no
            // exposure). The data views below store their values themselves.
            ViewMode::Unlit => 1.0,
            ViewMode::Normal => TonemapPass::RAW_SIGNED,
            ViewMode::Cascades => TonemapPass::RAW_CASCADES,
            // The environment's terms are radiance: shown at exposure 1, like the lit view.
            ViewMode::IblSpecular | ViewMode::IblDiffuse => 1.0,
            _ => TonemapPass::RAW,
        };
        self.tonemap.add(g, hdr, extent, exposure)
    }

    /// Keeps `out` (a display image) as the frame's root, or watches it when keeping is off.
    fn root(&self, g: &mut RenderGraph<'_, '_>, out: ImageHandle) {
        if self.keep_display {
            g.keep(out);
        } else {
            g.watch(out);
        }
    }

    /// The shadow passes (their caster counts: [`ShadowPass::last_caster_draws`]).
    pub fn shadow_pass(&self) -> &ShadowPass {
        &self.shadow
    }

    /// The objects the last recorded lighting pass drew, and those it culled as outside the
    /// view ([`LitOptions::culling`]).
    pub fn last_draws(&self) -> (usize, usize) {
        self.forward.last_draws()
    }

    /// The draw calls of the last recorded lighting pass (fewer than the objects it drew when
    /// repeats are instanced, [`LitOptions::instancing`]).
    pub fn last_draw_calls(&self) -> usize {
        self.forward.last_draw_calls()
    }

    /// The draw calls of the camera view's last depth pre-pass (0 without one).
    pub fn last_prepass_draw_calls(&self) -> usize {
        self.forward.last_prepass_draw_calls()
    }

    /// The options the renderer was built with.
    pub fn options(&self) -> LitOptions {
        self.options
    }

    /// Declares the shadow passes and forward shading; returns the linear (HDR) image, or the
    /// finished display image for `--view shadowmap`. The standard frame's steps in order:
    /// [`LitRenderer::shadow_maps`], [`LitRenderer::captures`], [`LitRenderer::lighting`].
    pub fn shaded<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
    ) -> Result<Shaded> {
        let maps = self.shadow_maps(g, slot)?;
        if self.depth_view.is_some() {
            return self.shadow_map_view(g, &maps, extent).map(Shaded::Display);
        }
        let cubes = self.captures(g, slot, &maps);
        Ok(Shaded::Hdr(self.lighting(g, slot, extent, &maps, &cubes)))
    }

    /// Step 1, shadow mapping: one depth pass per shadow-casting light, declared whenever the
    /// scene has one; the maps in slot order. Whether the passes run is the graph's decision:
    /// with shadows off the lighting reads no map, so the passes are culled and no map is
    /// allocated.
    pub fn shadow_maps<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, slot: usize) -> Result<ShadowMaps> {
        // Step 0: the skinned meshes, before anything draws them.
        if let Some(s) = &self.skinning {
            s.add(g, &self.gpu, slot);
        }
        // With shadows off nothing reads the maps: transient ones (not cached), culled with
        // their passes.
        let st = self.options.shadows.unwrap_or(ShadowSettings {
            update: crate::view::ShadowUpdate::EveryFrame,
            ..Default::default()
        });
        let maps = self
            .shadow
            .add(g, &self.scene, &self.gpu, st, slot, self.instances(slot))?;
        // Slot order: the slots' lights, each found among the passes' maps.
        Ok(ShadowMaps(
            shadowed_lights(&self.scene)
                .into_iter()
                .filter_map(|li| maps.iter().find(|m| m.light == li))
                .map(|m| (m.image, m.cube))
                .collect(),
        ))
    }

    /// `--view shadowmap`: the first shadow map as a display image.
    pub fn shadow_map_view<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        maps: &ShadowMaps,
        extent: vk::Extent2D,
    ) -> Result<ImageHandle> {
        let dv = self.depth_view.as_ref().ok_or_else(|| {
            crate::error::Error::Invalid("the shadow-map view was not requested (--view shadowmap)".into())
        })?;
        // With shadows off the maps are declared (and culled) with default settings: not the view
        // the user asked to see.
        let &(map, cube) = self.options.shadows.and(maps.0.first()).ok_or_else(|| {
            crate::error::Error::Invalid("--view shadowmap needs shadows and a shadow-casting light".into())
        })?;
        let out = dv.add(g, map, cube, extent);
        self.root(g, out);
        Ok(out)
    }

    /// Step 2, reflection probes: each mirror's cube, captured as the update policy says, in
    /// probe order (empty without reflections or mirrors).
    pub fn captures<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        maps: &ShadowMaps,
    ) -> Vec<ImageHandle> {
        match &self.reflect {
            Some(reflect) => reflect.add_captures(g, &self.scene, &self.gpu, slot, &maps.images()),
            None => Vec::new(),
        }
    }

    /// Step 3, lighting: forward shading with the shadow maps into a linear image; with
    /// reflections, the scene without its mirrors, the mirrors looking up `cubes` (or sphere
    /// maps made from them), then the sky behind them at the far plane (before the geometry
    /// when the scene has blended objects, which need the background under them).
    pub fn lighting<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        maps: &ShadowMaps,
        cubes: &[ImageHandle],
    ) -> ImageHandle {
        let ubo = &self.uniforms[slot % self.uniforms.len()];
        let view_proj = self.view_proj[slot % self.view_proj.len()];
        let reduce = self.depth_range.as_ref().map(|r| (r, slot));
        self.lighting_with(g, slot, ubo, view_proj, None, extent, maps, cubes, None, reduce)
    }

    /// Forgets the visible depth range of depth-fitted cascades (after a camera cut): the next
    /// frames divide the full range until the new view's reduction arrives.
    pub fn camera_cut(&mut self) -> Result<()> {
        self.visible = None;
        match &mut self.depth_range {
            Some(r) => r.forget(),
            None => Ok(()),
        }
    }

    /// The visible view-depth range depth-fitted cascades divide this frame (None: the full
    /// range, or not depth-fitted).
    pub fn visible_depth_range(&self) -> Option<(f32, f32)> {
        self.visible
    }

    /// Step 3 for extra view `index` of the frame ([`LitRenderer::update_views`]): its own camera
    /// and size, the same shadow maps and probe cubes as the main view, so one frame renders
    /// several views with each shadow map and probe rendered once. None for an index
    /// `update_views` was not given.
    pub fn lighting_view<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        index: usize,
        maps: &ShadowMaps,
        cubes: &[ImageHandle],
    ) -> Option<ImageHandle> {
        let v = self.views.get(index)?;
        let k = slot % v.uniforms.len();
        let sort = Some(v.view.camera.view());
        Some(self.lighting_with(
            g,
            slot,
            &v.uniforms[k],
            v.view_proj[k],
            sort,
            v.view.extent,
            maps,
            cubes,
            None,
            None,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn lighting_with<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        ubo: &'a Buffer,
        view_proj: glam::Mat4,
        sort_view: Option<glam::Mat4>,
        extent: vk::Extent2D,
        maps: &ShadowMaps,
        cubes: &[ImageHandle],
        display: Option<f32>,
        reduce: Option<(&'a super::depth_range::DepthRange, usize)>,
    ) -> ImageHandle {
        let maps = maps.images();
        let (hdr, depth) = self.draw_lit(g, slot, ubo, view_proj, sort_view, extent, &maps, cubes, display);
        // The multisampled images resolve in linear HDR; the depth only when a reduction reads
        // it.
        let (hdr, depth) = match &self.resolve {
            Some(r) => {
                let format = crate::view::linear_format(self.options.view);
                let out = r.add(g, hdr, depth, format, extent, reduce.is_some());
                (out.hdr, out.depth)
            }
            None => (hdr, Some(depth)),
        };
        if let (Some((r, slot)), Some(depth)) = (reduce, depth) {
            let cam = &self.scene.camera;
            r.add(g, depth, slot, (cam.near, cam.far), extent);
        }
        hdr
    }

    /// The lighting's drawing passes (forward shading, the mirrors, the sky) into the lit
    /// images; returns their newest versions (multisampled when the frame is).
    #[allow(clippy::too_many_arguments)]
    fn draw_lit<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        ubo: &'a Buffer,
        view_proj: glam::Mat4,
        sort_view: Option<glam::Mat4>,
        extent: vk::Extent2D,
        maps: &[ImageHandle],
        cubes: &[ImageHandle],
        display: Option<f32>,
    ) -> (ImageHandle, ImageHandle) {
        let samples = self.options.aa.msaa.max(1);
        let cull = (self.options.culling == crate::view::Culling::Frustum).then_some(view_proj);
        let instances = self.instances(slot);
        let depth_image = |g: &mut RenderGraph<'_, 'a>| {
            g.create_image(
                if samples > 1 {
                    "depth (multisampled)"
                } else {
                    "depth"
                },
                crate::graph::GraphImageDesc::d2(crate::view::DEPTH_FORMAT, extent.width, extent.height)
                    .with_samples(samples),
            )
        };
        // From the environment probe's cube of this frame where the light comes from one.
        let probe = self.reflect.as_ref().and_then(|r| r.environment_probe());
        let ibl = self.ibl.as_ref().map(|e| match probe {
            Some((k, captured)) if k < cubes.len() => e.add_probe(g, cubes[k], captured),
            _ => e.add(g),
        });
        let Some(reflect) = &self.reflect else {
            let mut target = super::forward::ForwardTarget {
                sort_view,
                cull,
                instances,
                display,
                ibl,
                ..Default::default()
            };
            let Some(sky) = &self.sky else {
                let out = self
                    .forward
                    .add_with(g, &self.scene, &self.gpu, ubo, extent, maps, target);
                return (out.hdr, out.depth);
            };
            // The environment behind the geometry: drawn first under blended objects, else
            // after the geometry where the depth is still at the far plane (which then need
            // not clear the colour).
            if self.scene_blends() {
                let hdr = sky.add_first(g, view_proj, extent);
                let depth = depth_image(g);
                target.images = Some((hdr, depth));
                target.color_load = Some(crate::graph::Load::Load);
                target.display = None;
                let out = self
                    .forward
                    .add_with(g, &self.scene, &self.gpu, ubo, extent, maps, target);
                return (out.hdr, out.depth);
            }
            target.color_load = Some(crate::graph::Load::DontCare);
            let out = self
                .forward
                .add_with(g, &self.scene, &self.gpu, ubo, extent, maps, target);
            return sky.add_behind(g, view_proj, out.hdr, out.depth, display);
        };
        // The sky goes behind the geometry once that is drawn (only background pixels shade
        // it), unless blended objects are drawn over the background: they need it first.
        let sky_first = self.scene_blends();
        let sky = if sky_first {
            reflect.add_sky(g, view_proj, extent)
        } else {
            None
        };
        let mut skip = vec![false; self.scene.objects.len()];
        for p in reflect.probes() {
            if let Some(s) = p.object.and_then(|o| skip.get_mut(o)) {
                *s = true;
            }
        }
        let images = sky.map(|hdr| (hdr, depth_image(g)));
        let out = self.forward.add_with(
            g,
            &self.scene,
            &self.gpu,
            ubo,
            extent,
            maps,
            super::forward::ForwardTarget {
                // Over the sky drawn first; or not cleared at all when the sky drawn behind the
                // geometry writes every pixel the geometry leaves (nothing shows the clear).
                color_load: match images {
                    Some(_) => Some(crate::graph::Load::Load),
                    None if reflect.sky_behind_covers(display) => Some(crate::graph::Load::DontCare),
                    None => None,
                },
                images,
                skip,
                sort_view,
                cull,
                instances,
                // Sky first (blended objects) never fuses: see `fused_exposure`.
                display: display.filter(|_| !sky_first),
                ibl,
                ..Default::default()
            },
        );
        let eye_view = sort_view.unwrap_or_else(|| self.scene.camera.view());
        let spheres = reflect.add_sphere_maps(g, cubes, eye_view);
        let (hdr, depth) = reflect.add_mirrors(
            g,
            &self.scene,
            &self.gpu,
            ubo,
            out.hdr,
            out.depth,
            cubes,
            &spheres,
            display.filter(|_| !sky_first),
        );
        if sky_first {
            return (hdr, depth);
        }
        reflect
            .add_sky_behind(g, view_proj, hdr, depth, display)
            .unwrap_or((hdr, depth))
    }

    /// Whether any object of the scene has a blended material.
    fn scene_blends(&self) -> bool {
        self.scene.objects.iter().any(|o| {
            self.scene
                .materials
                .get(o.material)
                .is_some_and(|m| m.alpha_mode == crate::scene::AlphaMode::Blend)
        })
    }

    /// The context the renderer was built on (its pipeline and sampler caches).
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// The reflection passes, when the scene has mirrors and reflections are on.
    pub fn reflections(&self) -> Option<&super::reflect::ReflectionPass> {
        self.reflect.as_ref()
    }

    /// The environment's light, when image-based lighting is on (in a view it lights).
    pub fn environment_lighting(&self) -> Option<&super::ibl::EnvironmentLighting> {
        self.ibl.as_ref()
    }
}

/// Renders `scene` once (after `warmup` frames) at `extent` and returns the display image as
/// RGBA8 (sRGB-encoded), for tests and tools. Uses its own frame ring and graph state.
pub fn render_rgba8(ctx: &Context, scene: Scene, extent: vk::Extent2D, frames: u32) -> Result<Vec<u8>> {
    render_rgba8_with(ctx, scene, extent, frames, LitOptions::default())
}

/// [`render_rgba8`] with shadows or a debug view.
pub fn render_rgba8_with(
    ctx: &Context,
    scene: Scene,
    extent: vk::Extent2D,
    frames: u32,
    options: LitOptions,
) -> Result<Vec<u8>> {
    let format = super::tonemap::DISPLAY_FORMAT;
    render_frames(
        ctx,
        scene,
        extent,
        frames,
        options,
        None,
        format,
        |lit, g, slot| lit.frame(g, slot, extent),
    )?
    .rgba8()
}

/// Renders `scene` like [`render_rgba8_with`] and returns the linear image the view shows (the
/// lighting pass's HDR output, before the display transform) as RGBA f32, rows top first.
pub fn render_linear(
    ctx: &Context,
    scene: Scene,
    extent: vk::Extent2D,
    frames: u32,
    options: LitOptions,
) -> Result<Vec<f32>> {
    render_linear_lit_by(ctx, scene, extent, frames, options, None)
}

/// [`render_linear`] with `environment` as the static environment (the sky, and the light of
/// image-based lighting; None: the default sky).
pub fn render_linear_lit_by(
    ctx: &Context,
    scene: Scene,
    extent: vk::Extent2D,
    frames: u32,
    options: LitOptions,
    environment: Option<super::reflect::Environment>,
) -> Result<Vec<f32>> {
    render_frames(
        ctx,
        scene,
        extent,
        frames,
        options,
        environment,
        crate::view::linear_format(options.view),
        |lit, g, slot| match lit.shaded(g, slot, extent)? {
            Shaded::Hdr(hdr) => Ok(hdr),
            Shaded::Display(_) => Err(crate::Error::Invalid(
                "render_linear: the shadow-map view has no linear image".into(),
            )),
        },
    )?
    .rgba_f32()
}

/// Renders `frames` frames of `scene` (own frame ring and graph state) and reads back the image
/// of `format` that `image` declares in the last one.
#[allow(clippy::too_many_arguments)]
fn render_frames(
    ctx: &Context,
    scene: Scene,
    extent: vk::Extent2D,
    frames: u32,
    options: LitOptions,
    environment: Option<super::reflect::Environment>,
    format: vk::Format,
    image: impl for<'a> Fn(&'a LitRenderer, &mut RenderGraph<'_, 'a>, usize) -> Result<ImageHandle>,
) -> Result<super::readback::Readback> {
    use super::readback::Readback;
    let mut lit = LitRenderer::with_environment(ctx, scene, 2, options, environment)?;
    let mut driver = crate::frame::FrameDriver::with_timed_passes(ctx, 2, 8)?;
    let mut readbacks = vec![
        Readback::new(ctx, "readback 0", format, extent)?,
        Readback::new(ctx, "readback 1", format, extent)?,
    ];
    let mut last = 0;
    for _ in 0..frames.max(1) {
        last = driver
            .frame(|frame, g| {
                lit.update(frame.slot, extent)?;
                let out = image(&lit, g, frame.slot)?;
                readbacks[frame.slot].add(g, out);
                Ok(frame.slot)
            })?
            .value;
    }
    driver.finish()?;
    Ok(readbacks.swap_remove(last))
}
