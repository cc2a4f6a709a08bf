//! Dynamic cube capture for reflection probes: one probe per perfect mirror, its surroundings
//! rendered (without the mirror) from the centre of the mirror's bounds into a cube-compatible
//! RGBA16F cached graph image through the six 90° faces of `engine/scene/cube.rs` — six passes
//! over per-face layer views, or one layered pass (`gl_Layer` = instance) — with a mip chain,
//! under an update policy (every frame, on change, k faces round-robin). The lookups that read
//! the cube live in [`super::mirror`].

use ash::vk;
use glam::{Mat4, Vec3};

use super::forward::{ForwardOptions, ForwardPass, ForwardTarget};
use super::mirror::{MirrorDraw, MirrorPasses};
use crate::error::{Error, Result};
use crate::graph::{Fresh, GraphImageDesc, ImageHandle, Load, PassKind, RenderGraph};
use crate::scene::cube::face_view_proj;
use crate::scene::{GpuScene, Light, Scene};
use crate::view::{
    mirrors, object_bounds, probes, CubeMode, EnvironmentProbe, FrameUniforms, Probe, ReflectionSettings,
    ShadowProjection, ShadowSettings, UpdatePolicy, ViewMode, HDR_FORMAT,
};
use crate::vk::{Access, Buffer, BufferDesc, Context, MemoryLocation};

/// Per probe and frame: which faces to capture.
#[derive(Debug, Clone, Default)]
struct ProbeState {
    signature: Option<u64>,
    pending: Vec<u32>,
    turn: u32,
}

/// The capture passes of a scene's probes.
pub struct CubeCapture {
    settings: ReflectionSettings,
    view: ViewMode,
    forward: ForwardPass,
    uniforms: Vec<Vec<Buffer>>,
    probes: Vec<Probe>,
    state: Vec<ProbeState>,
    environment: Option<EnvironmentProbe>,
}

fn far_of(scene: &Scene) -> (f32, f32) {
    let (lo, hi) = scene.bounds();
    let size = (hi - lo).length().max(1e-3);
    (size * 1e-3, size * 4.0)
}

impl CubeCapture {
    /// Capture pipelines and per-probe uniforms for `scene`'s mirrors and, last, the
    /// environment probe (None without either).
    pub fn new(
        ctx: &Context,
        scene: &Scene,
        forward: ForwardOptions,
        settings: &ReflectionSettings,
        frames_in_flight: usize,
        environment: Option<EnvironmentProbe>,
    ) -> Result<Option<Self>> {
        let mut probes = probes(scene);
        probes.extend(environment.map(|e| e.probe(scene)));
        if probes.is_empty() {
            return Ok(None);
        }
        if settings.face_size == 0 || settings.face_size > 4096 {
            return Err(Error::Invalid(format!(
                "cube face size {} not in 1..=4096",
                settings.face_size
            )));
        }
        if let UpdatePolicy::RoundRobin(k) = settings.policy {
            if !(1..=6).contains(&k) {
                return Err(Error::Invalid(format!(
                    "round-robin faces per frame {k} not in 1..=6"
                )));
            }
        }
        // Probes have no multiview capture: a multiview request captures layered.
        let layered = matches!(settings.mode, CubeMode::Layered | CubeMode::Multiview)
            && matches!(settings.policy, UpdatePolicy::EveryFrame | UpdatePolicy::OnChange);
        // Without gl_Layer from the vertex shader the six-pass capture renders the same cube.
        let layered = layered && {
            let f = ctx.info().features;
            let ok = f.shader_output_layer && f.shader_output_viewport_index;
            if !ok {
                log::warn!("layered cube capture needs shaderOutputLayer; capturing in six passes");
            }
            ok
        };
        let mode = if layered {
            CubeMode::Layered
        } else {
            CubeMode::SixPasses
        };
        let pass = ForwardPass::new(ctx, capture_options(forward, Some(mode)))?;
        pass.prepare(scene)?;
        let uniforms = (0..probes.len())
            .map(|k| {
                (0..frames_in_flight.max(1))
                    .map(|i| {
                        ctx.create_buffer(&BufferDesc {
                            name: format!("probe {k} uniforms {i}"),
                            size: std::mem::size_of::<FrameUniforms>() as u64,
                            usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                            location: MemoryLocation::CpuToGpu,
                        })
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(Self {
            settings: *settings,
            view: forward.view,
            forward: pass,
            uniforms,
            state: vec![ProbeState::default(); probes.len()],
            probes,
            environment,
        }))
    }

    /// Re-specialises the capture pipelines for new lighting options (a light added or removed;
    /// the pipelines come from the context's cache), keeping the capture mode.
    pub fn set_forward_options(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        forward: ForwardOptions,
    ) -> Result<()> {
        let pass = ForwardPass::new(ctx, capture_options(forward, self.forward.options().capture))?;
        pass.prepare(scene)?;
        self.forward = pass;
        // New pipelines (or a scene uploaded again): what the cubes hold is out of date.
        for st in &mut self.state {
            st.signature = None;
        }
        Ok(())
    }

    /// Whether the capture is one layered pass (else six passes).
    pub fn layered(&self) -> bool {
        self.forward.options().capture == Some(CubeMode::Layered)
    }

    /// The probes: the mirrors', then the environment probe.
    pub fn probes(&self) -> &[Probe] {
        &self.probes
    }

    /// The environment probe's index among [`Self::probes`].
    pub fn environment_probe(&self) -> Option<usize> {
        self.environment.map(|_| self.probes.len() - 1)
    }

    /// The environment probe's placement (the default where there is none).
    pub fn environment_settings(&self) -> EnvironmentProbe {
        self.environment.unwrap_or_default()
    }

    /// Whether probe `k` is captured this frame (some face is due under its update policy).
    pub fn captured(&self, k: usize) -> bool {
        self.state.get(k).is_some_and(|s| !s.pending.is_empty())
    }

    fn mips(&self) -> u32 {
        if self.settings.mips {
            crate::vk::mip_count(self.settings.face_size, self.settings.face_size)
        } else {
            1
        }
    }

    /// Moves the probes with their mirrors, decides this frame's captures and writes the capture
    /// uniforms of `slot`.
    pub fn update(
        &mut self,
        scene: &Scene,
        slot: usize,
        shadows: &[(ShadowProjection, ShadowSettings)],
    ) -> Result<()> {
        let (near, far) = far_of(scene);
        let bounds = scene.bounds();
        for k in 0..self.probes.len() {
            self.probes[k] = match (self.probes[k].object, self.environment) {
                (Some(object), _) => {
                    let (lo, hi) = object_bounds(scene, object);
                    Probe {
                        object: Some(object),
                        center: (lo + hi) * 0.5,
                        bounds,
                    }
                }
                (None, Some(e)) => e.probe(scene),
                (None, None) => self.probes[k].clone(),
            };
            let center = self.probes[k].center;
            let st = &mut self.state[k];
            st.pending = match self.settings.policy {
                UpdatePolicy::EveryFrame => (0..6).collect(),
                UpdatePolicy::OnChange => {
                    // Only this policy needs to know what changed.
                    let sig = signature(scene, center);
                    let changed = st.signature != Some(sig);
                    st.signature = Some(sig);
                    if changed {
                        (0..6).collect()
                    } else {
                        Vec::new()
                    }
                }
                UpdatePolicy::RoundRobin(n) => {
                    let faces = (0..n).map(|i| (st.turn * n + i) % 6).collect();
                    st.turn = st.turn.wrapping_add(1);
                    faces
                }
            };
            let mut u = FrameUniforms::with_camera(scene, Mat4::IDENTITY, center, shadows);
            for f in 0..6 {
                let from = self.settings.face_order[f] as usize % 6;
                u.capture_faces[f] = face_view_proj(from, center, near, far).to_cols_array_2d();
            }
            let n = self.uniforms[k].len();
            self.uniforms[k][slot % n].write(0, bytemuck::bytes_of(&u))?;
        }
        Ok(())
    }

    /// Declares each probe's capture (as the policy says) and returns the probes' cubes, in
    /// probe order; `shared` holds the sky and mirror pipelines and the environment.
    pub(super) fn add<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        scene: &'a Scene,
        gpu: &'a GpuScene,
        slot: usize,
        shadows: &[ImageHandle],
        shared: &'a MirrorPasses,
    ) -> Vec<ImageHandle> {
        let n = self.settings.face_size;
        let mips = self.mips();
        let desc = GraphImageDesc {
            format: HDR_FORMAT,
            extent: vk::Extent2D { width: n, height: n },
            layers: 6,
            mips,
            cube: true,
            samples: 1,
        };
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT
            | vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_SRC
            | vk::ImageUsageFlags::TRANSFER_DST;
        let others = mirrors(scene);
        let mut cubes = Vec::new();
        for (k, probe) in self.probes.iter().enumerate() {
            let (mut cube, fresh) = g.cached_image(&format!("probe {k} cube"), desc, usage);
            let faces: Vec<u32> = if fresh == Fresh::Yes {
                (0..6).collect()
            } else {
                self.state[k].pending.clone()
            };
            if faces.is_empty() {
                cubes.push(cube);
                continue;
            }
            let ubo = &self.uniforms[k][slot % self.uniforms[k].len()];
            let depth = g.create_image(
                "probe depth",
                GraphImageDesc {
                    format: crate::view::DEPTH_FORMAT,
                    extent: vk::Extent2D { width: n, height: n },
                    layers: 6,
                    mips: 1,
                    cube: false,
                    samples: 1,
                },
            );
            let mut skip = vec![false; scene.objects.len()];
            for &m in &others {
                skip[m] = true;
            }
            let layered = self.forward.options().capture == Some(CubeMode::Layered);
            let targets: Vec<Option<u32>> = if layered {
                vec![None]
            } else {
                faces.iter().map(|&f| Some(f)).collect()
            };
            let mut depth = depth;
            for layer in targets {
                // Sky (lit view) or black, then the scene without mirrors, then the other mirrors.
                let color_load = if self.view == ViewMode::Lit {
                    cube = shared.capture_sky(g, cube, layer);
                    Some(Load::Load)
                } else {
                    None
                };
                let out = self.forward.add_with(
                    g,
                    scene,
                    gpu,
                    ubo,
                    desc.extent,
                    shadows,
                    ForwardTarget {
                        images: Some((cube, depth)),
                        layer,
                        face: layer.unwrap_or(0),
                        color_load,
                        skip: skip.clone(),
                        flip_winding: true,
                        sort_view: None,
                        // A layered capture draws each object into six faces at once.
                        cull: None,
                        display: None,
                        ibl: None,
                        instances: None,
                    },
                );
                cube = out.hdr;
                depth = out.depth;
                let inner: Vec<usize> = others
                    .iter()
                    .copied()
                    .filter(|&m| Some(m) != probe.object)
                    .collect();
                if !inner.is_empty() {
                    let env = g.import_image(
                        "environment",
                        shared.environment.image(),
                        Some(Access::FragmentSampled),
                    );
                    let draws: Vec<(usize, ImageHandle, Option<&Probe>)> =
                        inner.into_iter().map(|m| (m, env, None)).collect();
                    (cube, depth) = shared.mirror_pass(
                        g,
                        MirrorDraw {
                            scene,
                            gpu,
                            ubo,
                            hdr: cube,
                            depth,
                            layer,
                            face: layer.unwrap_or(0),
                            capture: true,
                            display: None,
                        },
                        draws,
                    );
                }
            }
            if mips > 1 {
                let mut p = g.add_pass("probe mips", PassKind::Transfer);
                let out = p.write(cube, Access::TransferDst);
                p.record(move |ctx| {
                    let img = ctx.image(out)?;
                    crate::vk::record_mip_chain(ctx.cmd, img);
                    Ok(())
                });
                cube = out;
            }
            cubes.push(cube);
        }
        cubes
    }
}

/// A hash of what a probe at `center` sees: every object's transform and material, the lights,
/// the ambient term and the probe's position.
fn signature(scene: &Scene, center: Vec3) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    let mut floats = |v: &[f32]| v.iter().for_each(|c| c.to_bits().hash(&mut h));
    floats(&center.to_array());
    floats(&scene.ambient.to_array());
    for o in &scene.objects {
        floats(&o.transform.to_cols_array());
    }
    for l in &scene.lights {
        match *l {
            Light::Directional { direction, color, .. } => {
                floats(&[0.0]);
                floats(&direction.to_array());
                floats(&color.to_array());
            }
            Light::Point {
                position,
                color,
                range,
                ..
            } => {
                floats(&[1.0, range.unwrap_or(-1.0)]);
                floats(&position.to_array());
                floats(&color.to_array());
            }
            Light::Spot {
                position,
                direction,
                color,
                range,
                inner_cone,
                outer_cone,
                ..
            } => {
                floats(&[2.0, range.unwrap_or(-1.0), inner_cone, outer_cone]);
                floats(&position.to_array());
                floats(&direction.to_array());
                floats(&color.to_array());
            }
        }
    }
    for o in &scene.objects {
        (o.mesh, o.material).hash(&mut h);
    }
    scene.animations.hash_skinned_pose(&mut h);
    h.finish()
}

/// The lighting options of a probe's capture: the view's, through a cube face, lit by the
/// punctual lights and the constant ambient (captures do not read the environment's filtered
/// light; the environment terms' views capture the lit view).
fn capture_options(forward: ForwardOptions, capture: Option<CubeMode>) -> ForwardOptions {
    let view = if forward.view.lit_by_environment() {
        crate::view::ViewMode::Lit
    } else {
        forward.view
    };
    ForwardOptions {
        capture,
        view,
        ibl: None,
        // Probes stay single-sampled.
        aa: forward.aa.single_sampled(),
        ..forward
    }
}
