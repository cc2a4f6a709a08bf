//! Pipelines (and samplers) by description: the context's cache, so a technique asks for the pipeline its
//! state needs (modules, formats, blend, depth state, vertex layout, bindings, specialisation
//! constants) instead of owning one struct per variant. A new shadow format or material
//! feature set is a new key, created on first use and shared from then on.
//!
//! Lookups allocate nothing: the description is hashed field by field and compared with the
//! stored keys in place; only a miss builds an owned key. The debug name is not part of the key
//! (the first creator's name is kept).
//!
//! The map lives in the [`Context`](super::Context), not in the shared device state: every
//! [`Pipeline`] holds the device alive, so a cache inside it would be a reference cycle.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::{Arc, Mutex};

use ash::vk;

use super::pipeline::{Binding, Blend, ComputePipelineDesc, GraphicsPipelineDesc, Pipeline, VertexAttribute};
use super::{Sampler, SamplerDesc};
use crate::error::Result;
use crate::shaders::ShaderModule;

/// A module by identity: its name and the address of its SPIR-V (modules are compiled in).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct ModuleId {
    name: &'static str,
    spirv: usize,
}

impl ModuleId {
    fn of(m: &ShaderModule) -> Self {
        Self {
            name: m.name,
            spirv: m.spirv.as_ptr() as usize,
        }
    }
}

/// Everything of a [`GraphicsPipelineDesc`] that makes a pipeline (all but its name), borrowed.
#[derive(Debug, PartialEq, Hash)]
struct GraphicsKeyRef<'d> {
    vertex: ModuleId,
    fragment: Option<ModuleId>,
    vertex_stride: u32,
    attributes: &'d [VertexAttribute],
    color_formats: &'d [vk::Format],
    blend: &'d [Blend],
    depth_format: Option<vk::Format>,
    depth: (bool, bool, vk::CompareOp, bool, bool),
    cull: (vk::CullModeFlags, bool, vk::FrontFace),
    view_mask: u32,
    push_constant_size: u32,
    bindings: &'d [Binding],
    fragment_constants: &'d [u32],
    fragment_specialization: &'d [(u32, u32)],
    vertex_specialization: &'d [(u32, u32)],
    multisample: super::Multisample,
}

impl<'d> GraphicsKeyRef<'d> {
    fn of(d: &GraphicsPipelineDesc<'d>) -> Self {
        // Exhaustive: a new description field is a compile error here until the key has it.
        let GraphicsPipelineDesc {
            name: _,
            vertex,
            fragment,
            vertex_stride,
            attributes,
            color_formats,
            blend,
            depth_format,
            depth_test,
            depth_write,
            depth_compare,
            dynamic_depth_bias,
            depth_clamp,
            cull,
            dynamic_cull,
            front_face,
            view_mask,
            push_constant_size,
            bindings,
            fragment_constants,
            fragment_specialization,
            vertex_specialization,
            multisample,
        } = *d;
        Self {
            vertex: ModuleId::of(vertex),
            fragment: fragment.map(ModuleId::of),
            vertex_stride,
            attributes,
            color_formats,
            blend,
            depth_format,
            depth: (
                depth_test,
                depth_write,
                depth_compare,
                dynamic_depth_bias,
                depth_clamp,
            ),
            cull: (cull, dynamic_cull, front_face),
            view_mask,
            push_constant_size,
            bindings,
            fragment_constants,
            fragment_specialization,
            vertex_specialization,
            multisample,
        }
    }

    fn hash(&self) -> u64 {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        Hash::hash(self, &mut h);
        h.finish()
    }
}

/// The owned form of a [`GraphicsKeyRef`], stored in the cache.
#[derive(Debug)]
struct GraphicsKey {
    vertex: ModuleId,
    fragment: Option<ModuleId>,
    vertex_stride: u32,
    attributes: Vec<VertexAttribute>,
    color_formats: Vec<vk::Format>,
    blend: Vec<Blend>,
    depth_format: Option<vk::Format>,
    depth: (bool, bool, vk::CompareOp, bool, bool),
    cull: (vk::CullModeFlags, bool, vk::FrontFace),
    view_mask: u32,
    push_constant_size: u32,
    bindings: Vec<Binding>,
    fragment_constants: Vec<u32>,
    fragment_specialization: Vec<(u32, u32)>,
    vertex_specialization: Vec<(u32, u32)>,
    multisample: super::Multisample,
}

impl GraphicsKey {
    fn of(k: &GraphicsKeyRef<'_>) -> Self {
        Self {
            vertex: k.vertex,
            fragment: k.fragment,
            vertex_stride: k.vertex_stride,
            attributes: k.attributes.to_vec(),
            color_formats: k.color_formats.to_vec(),
            blend: k.blend.to_vec(),
            depth_format: k.depth_format,
            depth: k.depth,
            cull: k.cull,
            view_mask: k.view_mask,
            push_constant_size: k.push_constant_size,
            bindings: k.bindings.to_vec(),
            fragment_constants: k.fragment_constants.to_vec(),
            fragment_specialization: k.fragment_specialization.to_vec(),
            vertex_specialization: k.vertex_specialization.to_vec(),
            multisample: k.multisample,
        }
    }

    fn as_ref(&self) -> GraphicsKeyRef<'_> {
        GraphicsKeyRef {
            vertex: self.vertex,
            fragment: self.fragment,
            vertex_stride: self.vertex_stride,
            attributes: &self.attributes,
            color_formats: &self.color_formats,
            blend: &self.blend,
            depth_format: self.depth_format,
            depth: self.depth,
            cull: self.cull,
            view_mask: self.view_mask,
            push_constant_size: self.push_constant_size,
            bindings: &self.bindings,
            fragment_constants: &self.fragment_constants,
            fragment_specialization: &self.fragment_specialization,
            vertex_specialization: &self.vertex_specialization,
            multisample: self.multisample,
        }
    }
}

/// The owned form of a [`ComputePipelineDesc`], minus its name.
#[derive(Debug)]
struct ComputeKey {
    shader: ModuleId,
    push_constant_size: u32,
    bindings: Vec<Binding>,
}

impl ComputeKey {
    /// The key fields of `d`, destructured exhaustively (a new field is a compile error here).
    fn parts<'d>(d: &ComputePipelineDesc<'d>) -> (ModuleId, u32, &'d [Binding]) {
        let ComputePipelineDesc {
            name: _,
            shader,
            push_constant_size,
            bindings,
        } = *d;
        (ModuleId::of(shader), push_constant_size, bindings)
    }

    fn matches(&self, d: &ComputePipelineDesc) -> bool {
        (self.shader, self.push_constant_size, self.bindings.as_slice()) == Self::parts(d)
    }
}

fn hash_compute(d: &ComputePipelineDesc) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    ComputeKey::parts(d).hash(&mut h);
    h.finish()
}

/// The cached pipelines of one context (shared by its clones).
#[derive(Default)]
pub(crate) struct PipelineMap {
    graphics: HashMap<u64, Vec<(GraphicsKey, Arc<Pipeline>)>>,
    compute: HashMap<u64, Vec<(ComputeKey, Arc<Pipeline>)>>,
    /// Few and small: a list.
    samplers: Vec<(SamplerDesc, Arc<Sampler>)>,
}

pub(crate) type SharedPipelineMap = Arc<Mutex<PipelineMap>>;

fn lock(m: &Mutex<PipelineMap>) -> std::sync::MutexGuard<'_, PipelineMap> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl super::Context {
    /// The graphics pipeline for `d` from the context's cache, created on first use. Two
    /// descriptions that differ only in their name share one pipeline.
    pub fn graphics_pipeline(&self, d: &GraphicsPipelineDesc) -> Result<Arc<Pipeline>> {
        // Built-in modules replaced at run time (hot reload) make new pipelines: the key holds the
        // replacement.
        let resolved;
        let d = if crate::shaders::runtime::has_replacements() {
            resolved = GraphicsPipelineDesc {
                vertex: crate::shaders::runtime::resolve(d.vertex),
                fragment: d.fragment.map(crate::shaders::runtime::resolve),
                ..d.clone()
            };
            &resolved
        } else {
            d
        };
        let want = GraphicsKeyRef::of(d);
        let key = want.hash();
        if let Some(p) = lock(&self.pipelines)
            .graphics
            .get(&key)
            .and_then(|v| v.iter().find(|(k, _)| k.as_ref() == want))
        {
            return Ok(p.1.clone());
        }
        // Created outside the lock: pipeline creation is slow, and a concurrent miss for the same
        // key at worst creates a duplicate that the second insert finds and drops.
        let p = Arc::new(self.create_graphics_pipeline(d)?);
        let mut map = lock(&self.pipelines);
        let bucket = map.graphics.entry(key).or_default();
        if let Some(existing) = bucket.iter().find(|(k, _)| k.as_ref() == want) {
            return Ok(existing.1.clone());
        }
        bucket.push((GraphicsKey::of(&want), p.clone()));
        Ok(p)
    }

    /// The compute pipeline for `d` from the context's cache, created on first use.
    pub fn compute_pipeline(&self, d: &ComputePipelineDesc) -> Result<Arc<Pipeline>> {
        let resolved;
        let d = if crate::shaders::runtime::has_replacements() {
            resolved = ComputePipelineDesc {
                shader: crate::shaders::runtime::resolve(d.shader),
                ..d.clone()
            };
            &resolved
        } else {
            d
        };
        let key = hash_compute(d);
        if let Some(p) = lock(&self.pipelines)
            .compute
            .get(&key)
            .and_then(|v| v.iter().find(|(k, _)| k.matches(d)))
        {
            return Ok(p.1.clone());
        }
        let p = Arc::new(self.create_compute_pipeline(d)?);
        let mut map = lock(&self.pipelines);
        let bucket = map.compute.entry(key).or_default();
        if let Some(existing) = bucket.iter().find(|(k, _)| k.matches(d)) {
            return Ok(existing.1.clone());
        }
        bucket.push((
            {
                let (shader, push_constant_size, bindings) = ComputeKey::parts(d);
                ComputeKey {
                    shader,
                    push_constant_size,
                    bindings: bindings.to_vec(),
                }
            },
            p.clone(),
        ));
        Ok(p)
    }

    /// The sampler for `d` from the context's cache, created on first use (named after its
    /// first user), so that a technique written as a function needs no struct to own it.
    pub fn sampler(&self, name: &str, d: &SamplerDesc) -> Result<Arc<Sampler>> {
        // Floats compared by their bits: a NaN field matches itself instead of making a new
        // sampler on every call.
        let same = |k: &SamplerDesc| {
            let bits = |s: &SamplerDesc| (s.max_lod.map(f32::to_bits), s.anisotropy.to_bits());
            let SamplerDesc {
                filter,
                mipmap,
                address,
                address_v,
                max_lod: _,
                compare,
                anisotropy: _,
                border,
            } = *k;
            (filter, mipmap, address, address_v, compare, border)
                == (d.filter, d.mipmap, d.address, d.address_v, d.compare, d.border)
                && bits(k) == bits(d)
        };
        if let Some((_, s)) = lock(&self.pipelines).samplers.iter().find(|(k, _)| same(k)) {
            return Ok(s.clone());
        }
        let s = Arc::new(self.create_sampler(name, d)?);
        lock(&self.pipelines).samplers.push((*d, s.clone()));
        Ok(s)
    }

    /// Pipelines in the context's cache (graphics and compute).
    pub fn cached_pipelines(&self) -> usize {
        let map = lock(&self.pipelines);
        map.graphics.values().map(Vec::len).sum::<usize>() + map.compute.values().map(Vec::len).sum::<usize>()
    }
}
