//! Shadow maps (Williams 1978): a depth-only pass from each shadow-casting light, then the
//! lighting pass compares each receiver's light-space depth w with the stored depth w':
//! lit when w ≤ w' + ε.
//!
//! - Directional lights: orthographic, fitted to the scene's bounds (tight near and far).
//! - Spot lights: perspective from the outer cone angle, near and far fitted to the bounds.
//! - Point lights: a cube of six 90° shadow maps, rendered as six passes or one layered pass
//!   (`gl_Layer`); the face matrices come from [`crate::scene::cube`], so rendering and the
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

use ash::vk;
use glam::{Mat4, Vec3};

use crate::error::{Error, Result};
use crate::graph::{GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::{AlphaMode, GpuScene, Light, Scene, Vertex};
use crate::shader_layout::assert_glsl_layout;
use crate::shaders;
use crate::vk::{Binding, BindingKind, Context, Descriptor, GraphicsPipelineDesc, Pipeline};

/// Shadow-map depth format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthFormat {
    /// 32-bit float (default).
    D32,
    /// 16-bit unorm.
    D16,
}

impl DepthFormat {
    /// The Vulkan format.
    pub fn vk(self) -> vk::Format {
        match self {
            DepthFormat::D32 => vk::Format::D32_SFLOAT,
            DepthFormat::D16 => vk::Format::D16_UNORM,
        }
    }
    /// One quantum of the stored depth (the resolution of the comparison).
    pub fn quantum(self) -> f32 {
        match self {
            DepthFormat::D32 => 1.0 / (1u32 << 23) as f32,
            DepthFormat::D16 => 1.0 / 65535.0,
        }
    }
}

/// How acne is fought.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BiasMode {
    /// No bias (acne, the negative control).
    None,
    /// Rasteriser depth bias: constant factor, slope factor, clamp (see `vkCmdSetDepthBias`).
    Hardware {
        /// Constant factor (in depth-format quanta).
        constant: f32,
        /// Slope factor.
        slope: f32,
        /// Clamp (0: none).
        clamp: f32,
    },
    /// Receiver moved along its normal by this many shadow texels.
    NormalOffset {
        /// Offset in texels of the receiver's footprint.
        texels: f32,
    },
    /// Derived from texel footprint, slope and filter radius (module docs).
    Auto,
}

/// How the comparison is filtered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Filter {
    /// One comparison at the nearest texel.
    Nearest,
    /// The sampler's LINEAR comparison (bilinear weights of four comparisons).
    Hardware2x2,
    /// Percentage-closer filtering (Reeves et al. 1987) over an N x N block of texels.
    Pcf(u32),
    /// A rotated Poisson disk of N taps (16 or 32) over `radius` texels.
    Poisson {
        /// Taps (16 or 32).
        taps: u32,
        /// Disk radius in texels.
        radius: f32,
    },
    /// Percentage-closer soft shadows (Fernando 2005): blocker search, penumbra estimate,
    /// variable-size Poisson PCF. `light_size` is the light's width in shadow-map UV units.
    Pcss {
        /// Light width, in UV units of the shadow map.
        light_size: f32,
    },
}

impl Filter {
    /// Filter radius in texels (what the automatic bias must clear).
    pub fn radius_texels(&self) -> f32 {
        match *self {
            Filter::Nearest => 0.5,
            Filter::Hardware2x2 => 1.0,
            Filter::Pcf(n) => n as f32 * 0.5,
            Filter::Poisson { radius, .. } => radius,
            Filter::Pcss { .. } => 8.0,
        }
    }
}

/// Shadow-map settings (every knob the sample exposes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowSettings {
    /// Map width and height in texels.
    pub size: u32,
    /// Depth format.
    pub format: DepthFormat,
    /// Bias.
    pub bias: BiasMode,
    /// Filter (point lights use the nearest or the hardware 2x2 comparison).
    pub filter: Filter,
    /// How point lights' cube faces are rendered.
    pub cube: CubeMode,
}

impl Default for ShadowSettings {
    fn default() -> Self {
        Self {
            size: 2048,
            format: DepthFormat::D32,
            bias: BiasMode::Auto,
            filter: Filter::Hardware2x2,
            cube: CubeMode::Layered,
        }
    }
}

/// A light's shadow projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightView {
    /// World to light clip space (Vulkan: y down, depth 0..1).
    pub view_proj: Mat4,
    /// World to light view space.
    pub view: Mat4,
    /// Perspective (spot) or orthographic (directional).
    pub perspective: bool,
    /// Near and far distances.
    pub near: f32,
    /// Far distance.
    pub far: f32,
    /// Orthographic: texel size in world units. Perspective: texel size per unit of distance.
    pub texel: f32,
    /// Position (spot) or direction toward the light (directional).
    pub light: Vec3,
}

fn up_for(dir: Vec3) -> Vec3 {
    if dir.y.abs() > 0.99 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// The shadow projection of `light` over `bounds`, or None for lights without a 2D shadow map.
pub fn light_view(light: &Light, bounds: (Vec3, Vec3), size: u32) -> Option<LightView> {
    let (lo, hi) = bounds;
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let corners: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    match *light {
        Light::Directional { direction, .. } => {
            let d = direction.normalize_or(Vec3::Y);
            let eye = center + d * radius * 2.0;
            let view = glam::camera::rh::view::look_at_mat4(eye, center, up_for(d));
            let (mut a, mut b) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            for c in &corners {
                let p = view.transform_point3(*c);
                a = a.min(p);
                b = b.max(p);
            }
            // Tight fit; a small margin keeps the bounds' own faces inside the depth range.
            let margin = (b - a).max_element() * 1e-3 + 1e-4;
            let (near, far) = (-b.z - margin, -a.z + margin);
            let (w, h) = (b.x - a.x, b.y - a.y);
            let side = w.max(h) + 2.0 * margin;
            let (cx, cy) = ((a.x + b.x) * 0.5, (a.y + b.y) * 0.5);
            let proj = glam::camera::rh::proj::vulkan::orthographic(
                cx - side * 0.5,
                cx + side * 0.5,
                cy - side * 0.5,
                cy + side * 0.5,
                near,
                far,
            );
            Some(LightView {
                view_proj: proj * view,
                view,
                perspective: false,
                near,
                far,
                texel: side / size as f32,
                light: d,
            })
        }
        Light::Spot {
            position,
            direction,
            outer_cone,
            ..
        } => {
            let d = direction.normalize_or(-Vec3::Y);
            let view = glam::camera::rh::view::look_at_mat4(position, position + d, up_for(d));
            let dists: Vec<f32> = corners.iter().map(|c| -view.transform_point3(*c).z).collect();
            let far = dists.iter().copied().fold(f32::MIN, f32::max).max(1e-2) * 1.01;
            // Near: the distance from the light to the bounds (nothing drawn is closer), which
            // keeps the perspective depth precise; a light inside the bounds falls back to a
            // small fraction of the far distance.
            let gap = (position.clamp(lo, hi) - position).length();
            let near = if gap > far * 1e-3 { gap * 0.98 } else { far * 2e-3 };
            let fov = (outer_cone * 2.0).clamp(1e-3, 3.0);
            let proj = glam::camera::rh::proj::vulkan::perspective(fov, 1.0, near, far);
            Some(LightView {
                view_proj: proj * view,
                view,
                perspective: true,
                near,
                far,
                texel: 2.0 * (fov * 0.5).tan() / size as f32,
                light: position,
            })
        }
        Light::Point { .. } => None,
    }
}

/// A point light's cube of six shadow maps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointView {
    /// Light position.
    pub position: Vec3,
    /// Near distance (along each face's axis).
    pub near: f32,
    /// Far distance.
    pub far: f32,
    /// World to clip of each face (+X, −X, +Y, −Y, +Z, −Z), see [`crate::scene::cube`].
    pub faces: [Mat4; 6],
    /// Texel size per unit of distance along a face's axis (90° faces: 2 / size).
    pub texel: f32,
}

/// The cube projection of a point light over `bounds`, or None for other lights.
pub fn point_view(light: &Light, bounds: (Vec3, Vec3), size: u32) -> Option<PointView> {
    let Light::Point { position, range, .. } = *light else {
        return None;
    };
    let (lo, hi) = bounds;
    let far_corner = (0..8)
        .map(|i| {
            let c = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            (c - position).abs().max_element()
        })
        .fold(0.0f32, f32::max);
    // A margin keeps receivers on the bounds themselves (a room's walls) inside the far plane.
    let far = range.map(|r| r.min(far_corner)).unwrap_or(far_corner).max(1e-2) * 1.01;
    let gap = (position.clamp(lo, hi) - position).abs().max_element();
    let near = if gap > far * 1e-3 { gap * 0.98 } else { far * 2e-3 };
    let faces = std::array::from_fn(|f| crate::scene::cube::face_view_proj(f, position, near, far));
    Some(PointView {
        position,
        near,
        far,
        faces,
        texel: 2.0 / size as f32,
    })
}

/// A shadow slot's projection: a 2D map's or a cube's.
#[derive(Debug, Clone, PartialEq)]
pub enum ShadowProjection {
    /// A directional or spot light's map.
    Map(LightView),
    /// A point light's cube (boxed: six matrices).
    Cube(Box<PointView>),
}

impl ShadowProjection {
    /// The projection of `light` over `bounds`, or None when it has none.
    pub fn of(light: &Light, bounds: (Vec3, Vec3), size: u32) -> Option<Self> {
        match (light_view(light, bounds, size), point_view(light, bounds, size)) {
            (Some(v), _) => Some(Self::Map(v)),
            (None, Some(c)) => Some(Self::Cube(Box::new(c))),
            _ => None,
        }
    }
}

/// How a point light's six faces are rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CubeMode {
    /// Six passes, one per face (a 2D view of each layer).
    SixPasses,
    /// One layered pass: six instances, `gl_Layer = gl_InstanceIndex`.
    #[default]
    Layered,
}

/// A shadow map declared in the graph, with its projection.
#[derive(Debug, Clone, Copy)]
pub struct ShadowMap {
    /// The depth image (read it with `Access::FragmentSampled`); a cube for point lights.
    pub image: ImageHandle,
    /// The projection (directional and spot lights).
    pub view: Option<LightView>,
    /// The cube projection (point lights).
    pub point: Option<PointView>,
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
    /// Layered cube pass: the first of the light's six faces in `FrameUniforms::point_faces`.
    face_base: u32,
}

// The single-face pass reads `mvp` and `material` only; the layered one calls the matrix `model`
// (the light's faces multiply it in the shader).
assert_glsl_layout!(
    [shaders::SHADOW_VERT.structs, shaders::SHADOW_FRAG.structs],
    "Push" => Push { mvp, material } beyond { face_base }
);
assert_glsl_layout!(shaders::SHADOW_LAYERED_VERT.structs, "Push" => Push { mvp: "model", material, face_base });

/// The depth-only pipelines: opaque casters, and alpha-tested casters (masked and blended
/// materials test their alpha in the shadow pass too).
pub struct ShadowPass {
    opaque: Pipeline,
    masked: Pipeline,
    /// Layered cube rendering (needs `shaderOutputLayer`).
    layered: Option<(Pipeline, Pipeline)>,
    format: DepthFormat,
}

impl ShadowPass {
    /// Creates the pipelines for `format`.
    pub fn new(ctx: &Context, format: DepthFormat) -> Result<Self> {
        let all = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let bindings = [
            Binding {
                binding: 1,
                kind: BindingKind::StorageBuffer,
                stages: all,
            },
            Binding {
                binding: 2,
                kind: BindingKind::Texture,
                stages: vk::ShaderStageFlags::FRAGMENT,
            },
        ];
        let a = &super::forward::VERTEX_ATTRIBUTES;
        let attributes = [a[0], a[2], a[3]];
        let layered_bindings = [
            Binding {
                binding: 0,
                kind: BindingKind::UniformBuffer,
                stages: vk::ShaderStageFlags::VERTEX,
            },
            Binding {
                binding: 1,
                kind: BindingKind::StorageBuffer,
                stages: all,
            },
            Binding {
                binding: 2,
                kind: BindingKind::Texture,
                stages: vk::ShaderStageFlags::FRAGMENT,
            },
        ];
        let make = |name: &str, masked: bool, layered: bool| {
            let fs = if masked { Some(&shaders::SHADOW_FRAG) } else { None };
            let vs = if layered {
                &shaders::SHADOW_LAYERED_VERT
            } else {
                &shaders::SHADOW_VERT
            };
            let mut d = GraphicsPipelineDesc::new(name, vs, fs);
            d.vertex_stride = std::mem::size_of::<Vertex>() as u32;
            // Only what shadow.vert reads (position and the two UV sets): validation warns about
            // attributes a shader does not consume.
            d.attributes = &attributes;
            d.depth_format = Some(format.vk());
            d.dynamic_depth_bias = true;
            d.depth_clamp = true;
            d.dynamic_cull = true;
            d.push_constant_size = std::mem::size_of::<Push>() as u32;
            d.bindings = match (layered, masked) {
                (false, true) => &bindings[..],
                (false, false) => &bindings[..1],
                (true, true) => &layered_bindings[..],
                (true, false) => &layered_bindings[..2],
            };
            ctx.create_graphics_pipeline(&d)
        };
        let f = ctx.info().features;
        let layered = if f.shader_output_layer && f.shader_output_viewport_index {
            Some((
                make("shadow layered", false, true)?,
                make("shadow layered masked", true, true)?,
            ))
        } else {
            None
        };
        Ok(Self {
            opaque: make("shadow opaque", false, false)?,
            masked: make("shadow masked", true, false)?,
            layered,
            format,
        })
    }

    /// Declares one depth pass for each shadow-casting light with a 2D projection, in scene
    /// order; returns their maps. A scene without such lights declares nothing.
    /// `uniforms` is the frame's uniform buffer ([`super::forward::FrameUniforms`]), whose
    /// `point_faces` the layered cube pass reads.
    pub fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        settings: ShadowSettings,
        uniforms: &'a crate::vk::Buffer,
    ) -> Result<Vec<ShadowMap>> {
        if settings.format != self.format {
            return Err(Error::Invalid(format!(
                "shadow pipelines built for {:?}, settings ask for {:?}",
                self.format, settings.format
            )));
        }
        if settings.size == 0 {
            return Err(Error::Invalid("shadow map size must be at least 1".into()));
        }
        let bounds = scene.bounds();
        let mut maps = Vec::new();
        for (li, light) in scene.lights.iter().enumerate() {
            if !light.casts_shadows() {
                continue;
            }
            if let Some(point) = point_view(light, bounds, settings.size) {
                let image = self.add_cube(g, scene, gpu, settings, li, point, uniforms)?;
                maps.push(ShadowMap {
                    image,
                    view: None,
                    point: Some(point),
                    light: li,
                    settings,
                });
                continue;
            }
            let Some(view) = light_view(light, bounds, settings.size) else {
                continue;
            };
            let name = format!("shadow map {li}");
            let img = g.create_image(
                &name,
                GraphImageDesc::d2(self.format.vk(), settings.size, settings.size),
            );
            let mut p = g.add_pass(&format!("shadow {li}"), PassKind::Raster);
            let img = p.depth(img, Load::Clear(1.0));
            let bias = settings.bias;
            p.record(move |ctx| {
                self.draw_casters(ctx.cmd, scene, gpu, bias, view.view_proj, None, 0);
                Ok(())
            });
            maps.push(ShadowMap {
                image: img,
                view: Some(view),
                point: None,
                light: li,
                settings,
            });
        }
        Ok(maps)
    }

    /// Records the casters of one depth pass: `mvp` per object, or the layered pipelines with
    /// six instances when `faces` (the frame uniforms) is given.
    #[allow(clippy::too_many_arguments)] // one call site per pass kind; a struct would only rename them
    fn draw_casters(
        &self,
        cmd: &mut crate::vk::Cmd<'_>,
        scene: &Scene,
        gpu: &GpuScene,
        bias: BiasMode,
        view_proj: Mat4,
        faces: Option<&crate::vk::Buffer>,
        face_base: u32,
    ) {
        let (constant, slope, clamp) = match bias {
            BiasMode::Hardware {
                constant,
                slope,
                clamp,
            } => (constant, slope, clamp),
            _ => (0.0, 0.0, 0.0),
        };
        let mut bound: Option<bool> = None;
        for o in &scene.objects {
            let mat = &scene.materials[o.material];
            let masked = mat.alpha_mode != AlphaMode::Opaque;
            let pipeline = match (faces.is_some(), &self.layered, masked) {
                (true, Some((_, m)), true) => m,
                (true, Some((op, _)), false) => op,
                (_, _, true) => &self.masked,
                _ => &self.opaque,
            };
            if bound != Some(masked) {
                cmd.bind_pipeline(pipeline);
                cmd.bind_vertex_buffer(&gpu.vertices, 0);
                cmd.bind_index_buffer_u32(&gpu.indices, 0);
                cmd.set_depth_bias(constant, clamp, slope);
                bound = Some(masked);
            }
            let b = gpu.bindings[o.material][0];
            let mut descriptors = vec![(1, Descriptor::Storage(&gpu.materials, 0, vk::WHOLE_SIZE))];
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
            if let Some(u) = faces {
                descriptors.push((0, Descriptor::Uniform(u, 0, vk::WHOLE_SIZE)));
            }
            cmd.push_descriptors(pipeline, &descriptors);
            cmd.set_cull_mode(vk::CullModeFlags::NONE);
            cmd.set_front_face(vk::FrontFace::COUNTER_CLOCKWISE);
            let m = if faces.is_some() {
                o.transform
            } else {
                view_proj * o.transform
            };
            let push = Push {
                mvp: m.to_cols_array_2d(),
                material: o.material as u32,
                face_base,
            };
            cmd.push_constants(pipeline, bytemuck::bytes_of(&push));
            let r = gpu.ranges[o.mesh];
            cmd.draw_indexed(
                r.index_count,
                if faces.is_some() { 6 } else { 1 },
                r.first_index,
                r.base_vertex,
                0,
            );
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn add_cube<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        settings: ShadowSettings,
        li: usize,
        point: PointView,
        uniforms: &'a crate::vk::Buffer,
    ) -> Result<ImageHandle> {
        let desc = GraphImageDesc {
            format: self.format.vk(),
            extent: vk::Extent2D {
                width: settings.size,
                height: settings.size,
            },
            layers: 6,
            mips: 1,
            cube: true,
        };
        let mut img = g.create_image(&format!("shadow cube {li}"), desc);
        let bias = settings.bias;
        // The light's shadow slot gives its faces' place in the frame uniforms; lights past the
        // slots are culled (the lighting does not read them), so their faces are never needed.
        let face_base = 6 * super::forward::shadowed_lights(scene)
            .iter()
            .position(|&l| l == li)
            .unwrap_or(0) as u32;
        let layered = settings.cube == CubeMode::Layered && self.layered.is_some();
        if layered {
            let ubo = g.import_buffer(
                "frame uniforms (faces)",
                uniforms,
                Some(crate::vk::Access::HostWrite),
            );
            let mut p = g.add_pass(&format!("shadow {li} cube"), PassKind::Raster);
            p.read_buffer(ubo, crate::vk::Access::UniformRead);
            p.layers(6);
            img = p.depth(img, Load::Clear(1.0));
            p.record(move |ctx| {
                self.draw_casters(
                    ctx.cmd,
                    scene,
                    gpu,
                    bias,
                    Mat4::IDENTITY,
                    Some(uniforms),
                    face_base,
                );
                Ok(())
            });
        } else {
            for face in 0..6 {
                let mut p = g.add_pass(&format!("shadow {li} face {face}"), PassKind::Raster);
                img = p.depth_layer(img, face as u32, Load::Clear(1.0));
                let vp = point.faces[face];
                p.record(move |ctx| {
                    self.draw_casters(ctx.cmd, scene, gpu, bias, vp, None, 0);
                    Ok(())
                });
            }
        }
        Ok(img)
    }
}
