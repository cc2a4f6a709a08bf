//! GPU skinning, a technique of its own: each skinned mesh's vertices through its joints'
//! matrices (linear blend skinning, up to eight influences), computed once per frame by one
//! compute pass that writes them in place into the scene's vertex buffer, so that every draw of
//! the frame (shadow maps, probe captures, lighting, mirrors) reads the skinned mesh without
//! knowing it is skinned: skin once, draw many times. The rest pose stays in a buffer of its
//! own. The graph orders the write before the draws through a pass that declares the buffer's
//! use as vertex input (the draws bind the scene's vertex buffer directly).
//!
//! The CPU truth is [`crate::reference::skinning`].
#![forbid(unsafe_code)]

use std::sync::Arc;

use ash::vk;

use crate::error::{Error, Result};
use crate::graph::{PassKind, RenderGraph};
use crate::scene::{GpuScene, Scene};
use crate::shaders;
use crate::vk::{
    reflected_bindings, Access, Buffer, BufferDesc, ComputePipelineDesc, Context, Descriptor, MemoryLocation,
    Pipeline,
};

#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Push {
    first: u32,
    dst: u32,
    count: u32,
    palette: u32,
}

crate::shader_layout::assert_glsl_layout!(shaders::SKINNING_COMP.structs, "Push" => Push {
    first, dst, count, palette
});

/// One influence record as the shader reads it (`Influence` in `shaders/skinning.comp`).
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct InfluenceGpu {
    joints0: [u32; 4],
    joints1: [u32; 4],
    weights0: [f32; 4],
    weights1: [f32; 4],
}

crate::shader_layout::assert_glsl_layout!(shaders::SKINNING_COMP.structs, "Influence" => InfluenceGpu {
    joints0, joints1, weights0, weights1
});

/// One skinned mesh's dispatch.
#[derive(Debug, Clone, Copy)]
struct Draw {
    push: Push,
    skinned: usize,
}

/// One vertex's influences with every joint index inside a skin of `count` joints: an index past
/// them becomes joint 0 at weight 0.
fn sanitize(j: &[u32; 8], w: &[f32; 8], count: u32) -> ([u32; 8], [f32; 8]) {
    let (mut j, mut w) = (*j, *w);
    for k in 0..8 {
        if j[k] >= count || !w[k].is_finite() {
            j[k] = 0;
            w[k] = 0.0;
        }
    }
    (j, w)
}

/// The skinning pass of a scene's skinned meshes.
pub struct SkinningPass {
    pipeline: Arc<Pipeline>,
    rest: Buffer,
    influences: Buffer,
    palettes: Vec<Buffer>,
    draws: Vec<Draw>,
}

impl SkinningPass {
    /// The buffers and pipeline for `scene`'s skinned meshes as uploaded in `gpu` (None when it
    /// has none: no pass, no buffer).
    pub fn new(
        ctx: &Context,
        scene: &Scene,
        gpu: &GpuScene,
        frames_in_flight: usize,
    ) -> Result<Option<Self>> {
        let a = &scene.animations;
        if a.skinned.is_empty() {
            return Ok(None);
        }
        let mut rest = Vec::new();
        let mut influences = Vec::new();
        let mut draws = Vec::new();
        let mut palette = 0u32;
        let mut skin_palette = vec![None; a.skins.len()];
        for (k, s) in a.skinned.iter().enumerate() {
            let mesh = scene
                .meshes
                .get(s.mesh)
                .ok_or_else(|| Error::Invalid(format!("skinned mesh {}: no such mesh", s.mesh)))?;
            if s.influences.len() != mesh.vertices.len() {
                return Err(Error::Invalid(format!(
                    "skinned mesh `{}`: {} influences for {} vertices",
                    mesh.name,
                    s.influences.len(),
                    mesh.vertices.len()
                )));
            }
            let range = gpu.ranges[s.mesh];
            let first = rest.len() as u32;
            rest.extend_from_slice(&mesh.vertices);
            // Every slot is read: a joint past the skin's (weight 0, or a scene built by hand)
            // reads joint 0 at weight 0 instead of past the palette.
            let count = a.skins[s.skin].joints.len() as u32;
            influences.extend(s.influences.iter().map(|(j, w)| {
                let (j, w) = sanitize(j, w, count);
                InfluenceGpu {
                    joints0: [j[0], j[1], j[2], j[3]],
                    joints1: [j[4], j[5], j[6], j[7]],
                    weights0: [w[0], w[1], w[2], w[3]],
                    weights1: [w[4], w[5], w[6], w[7]],
                }
            }));
            let base = *skin_palette[s.skin].get_or_insert_with(|| {
                let b = palette;
                palette += a.skins[s.skin].joints.len() as u32;
                b
            });
            draws.push(Draw {
                push: Push {
                    first,
                    dst: range.base_vertex as u32,
                    count: mesh.vertices.len() as u32,
                    palette: base,
                },
                skinned: k,
            });
        }
        let shader = &shaders::SKINNING_COMP;
        let bindings = reflected_bindings(&[(shader, vk::ShaderStageFlags::COMPUTE)])?;
        let pipeline = ctx.compute_pipeline(&ComputePipelineDesc {
            name: "skinning",
            shader,
            push_constant_size: std::mem::size_of::<Push>() as u32,
            bindings: &bindings,
        })?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let palettes = (0..frames_in_flight.max(1))
            .map(|i| {
                ctx.create_buffer(&BufferDesc {
                    name: format!("joint matrices {i}"),
                    size: u64::from(palette.max(1)) * 64,
                    usage: storage,
                    location: MemoryLocation::CpuToGpu,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(Self {
            pipeline,
            rest: ctx.upload_buffer("skinning rest vertices", storage, bytemuck::cast_slice(&rest))?,
            influences: ctx.upload_buffer(
                "skinning influences",
                storage,
                bytemuck::cast_slice(&influences),
            )?,
            palettes,
            draws,
        }))
    }

    /// Writes the joint matrices of slot `slot` for the scene's current pose.
    pub fn update(&mut self, scene: &Scene, slot: usize) -> Result<()> {
        let a = &scene.animations;
        let world = a.posed();
        let n = self.palettes.len();
        let buf = &mut self.palettes[slot % n];
        let mut written = vec![false; a.skins.len()];
        for d in &self.draws {
            let skin = a.skinned[d.skinned].skin;
            if std::mem::replace(&mut written[skin], true) {
                continue;
            }
            let m = a.skins[skin].joint_matrices(&world);
            let cols: Vec<[f32; 16]> = m.iter().map(|m| m.to_cols_array()).collect();
            buf.write(u64::from(d.push.palette) * 64, bytemuck::cast_slice(&cols))?;
        }
        Ok(())
    }

    /// Declares the skinning of slot `slot` into `gpu`'s vertex buffer, and the use of that
    /// buffer as vertex input by the frame's later draws.
    pub fn add<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, gpu: &'a GpuScene, slot: usize) {
        let palette = &self.palettes[slot % self.palettes.len()];
        // Last frame's draws read the buffer as vertex input; the write waits for them.
        let vertices = g.import_buffer("scene vertices", &gpu.vertices, Some(Access::VertexBuffer));
        let joints = g.import_buffer("joint matrices", palette, Some(Access::HostWrite));
        let mut p = g.add_pass("skinning", PassKind::Compute);
        p.read_buffer(joints, Access::ComputeStorageRead);
        let out = p.write_buffer(vertices, Access::ComputeStorageWrite);
        let (pipeline, rest, influences, dst) = (&self.pipeline, &self.rest, &self.influences, &gpu.vertices);
        let draws = &self.draws;
        p.record(move |ctx| {
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.push_descriptors(
                pipeline,
                &[
                    (0, Descriptor::Storage(rest, 0, rest.size())),
                    (1, Descriptor::Storage(influences, 0, influences.size())),
                    (2, Descriptor::Storage(palette, 0, palette.size())),
                    (3, Descriptor::Storage(dst, 0, dst.size())),
                ],
            );
            for d in draws {
                ctx.cmd.push_constants(pipeline, bytemuck::bytes_of(&d.push));
                ctx.cmd.dispatch(d.push.count.div_ceil(64), 1, 1);
            }
            Ok(())
        });
        // The draws that follow bind the scene's vertex buffer directly: this pass stands for
        // their reads, so the write is made visible to vertex input before them.
        let mut f = g.add_pass("skinned vertices", PassKind::Compute);
        f.read_buffer(out, Access::VertexBuffer);
        f.side_effect();
        f.record(|_| Ok(()));
    }
}
