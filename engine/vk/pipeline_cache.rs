//! Pipelines by description: the context's cache, so a technique asks for the pipeline its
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
use crate::error::Result;
use crate::shaders::ShaderModule;

/// A module by identity: its name and the address of its SPIR-V (modules are compiled in).
#[derive(Debug, Clone, Copy)]
struct ModuleId {
    name: &'static str,
    spirv: &'static [u8],
}

impl ModuleId {
    fn of(m: &ShaderModule) -> Self {
        Self {
            name: m.name,
            spirv: m.spirv,
        }
    }

    fn is(&self, m: &ShaderModule) -> bool {
        self.name == m.name && std::ptr::eq(self.spirv, m.spirv)
    }
}

fn hash_module<H: Hasher>(m: &ShaderModule, h: &mut H) {
    m.name.hash(h);
    (m.spirv.as_ptr() as usize).hash(h);
}

/// The owned form of a [`GraphicsPipelineDesc`], minus its name.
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
}

fn depth_state(d: &GraphicsPipelineDesc) -> (bool, bool, vk::CompareOp, bool, bool) {
    (
        d.depth_test,
        d.depth_write,
        d.depth_compare,
        d.dynamic_depth_bias,
        d.depth_clamp,
    )
}

impl GraphicsKey {
    fn of(d: &GraphicsPipelineDesc) -> Self {
        Self {
            vertex: ModuleId::of(d.vertex),
            fragment: d.fragment.map(ModuleId::of),
            vertex_stride: d.vertex_stride,
            attributes: d.attributes.to_vec(),
            color_formats: d.color_formats.to_vec(),
            blend: d.blend.to_vec(),
            depth_format: d.depth_format,
            depth: depth_state(d),
            cull: (d.cull, d.dynamic_cull, d.front_face),
            view_mask: d.view_mask,
            push_constant_size: d.push_constant_size,
            bindings: d.bindings.to_vec(),
            fragment_constants: d.fragment_constants.to_vec(),
        }
    }

    fn matches(&self, d: &GraphicsPipelineDesc) -> bool {
        self.vertex.is(d.vertex)
            && match (&self.fragment, d.fragment) {
                (Some(a), Some(b)) => a.is(b),
                (None, None) => true,
                _ => false,
            }
            && self.vertex_stride == d.vertex_stride
            && self.attributes == d.attributes
            && self.color_formats == d.color_formats
            && self.blend == d.blend
            && self.depth_format == d.depth_format
            && self.depth == depth_state(d)
            && self.cull == (d.cull, d.dynamic_cull, d.front_face)
            && self.view_mask == d.view_mask
            && self.push_constant_size == d.push_constant_size
            && self.bindings == d.bindings
            && self.fragment_constants == d.fragment_constants
    }
}

fn hash_graphics(d: &GraphicsPipelineDesc) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    hash_module(d.vertex, &mut h);
    if let Some(f) = d.fragment {
        hash_module(f, &mut h);
    }
    d.vertex_stride.hash(&mut h);
    d.attributes.hash(&mut h);
    d.color_formats.hash(&mut h);
    d.blend.hash(&mut h);
    d.depth_format.hash(&mut h);
    depth_state(d).hash(&mut h);
    (d.cull, d.dynamic_cull, d.front_face).hash(&mut h);
    d.view_mask.hash(&mut h);
    d.push_constant_size.hash(&mut h);
    d.bindings.hash(&mut h);
    d.fragment_constants.hash(&mut h);
    h.finish()
}

/// The owned form of a [`ComputePipelineDesc`], minus its name.
#[derive(Debug)]
struct ComputeKey {
    shader: ModuleId,
    push_constant_size: u32,
    bindings: Vec<Binding>,
}

impl ComputeKey {
    fn matches(&self, d: &ComputePipelineDesc) -> bool {
        self.shader.is(d.shader)
            && self.push_constant_size == d.push_constant_size
            && self.bindings == d.bindings
    }
}

fn hash_compute(d: &ComputePipelineDesc) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    hash_module(d.shader, &mut h);
    d.push_constant_size.hash(&mut h);
    d.bindings.hash(&mut h);
    h.finish()
}

/// The cached pipelines of one context (shared by its clones).
#[derive(Default)]
pub(crate) struct PipelineMap {
    graphics: HashMap<u64, Vec<(GraphicsKey, Arc<Pipeline>)>>,
    compute: HashMap<u64, Vec<(ComputeKey, Arc<Pipeline>)>>,
}

pub(crate) type SharedPipelineMap = Arc<Mutex<PipelineMap>>;

fn lock(m: &Mutex<PipelineMap>) -> std::sync::MutexGuard<'_, PipelineMap> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl super::Context {
    /// The graphics pipeline for `d` from the context's cache, created on first use. Two
    /// descriptions that differ only in their name share one pipeline.
    pub fn graphics_pipeline(&self, d: &GraphicsPipelineDesc) -> Result<Arc<Pipeline>> {
        let key = hash_graphics(d);
        if let Some(p) = lock(&self.pipelines)
            .graphics
            .get(&key)
            .and_then(|v| v.iter().find(|(k, _)| k.matches(d)))
        {
            return Ok(p.1.clone());
        }
        // Created outside the lock: pipeline creation is slow, and a concurrent miss for the same
        // key at worst creates a duplicate that the second insert finds and drops.
        let p = Arc::new(self.create_graphics_pipeline(d)?);
        let mut map = lock(&self.pipelines);
        let bucket = map.graphics.entry(key).or_default();
        if let Some(existing) = bucket.iter().find(|(k, _)| k.matches(d)) {
            return Ok(existing.1.clone());
        }
        bucket.push((GraphicsKey::of(d), p.clone()));
        Ok(p)
    }

    /// The compute pipeline for `d` from the context's cache, created on first use.
    pub fn compute_pipeline(&self, d: &ComputePipelineDesc) -> Result<Arc<Pipeline>> {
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
            ComputeKey {
                shader: ModuleId::of(d.shader),
                push_constant_size: d.push_constant_size,
                bindings: d.bindings.to_vec(),
            },
            p.clone(),
        ));
        Ok(p)
    }

    /// Pipelines in the context's cache (graphics and compute).
    pub fn cached_pipelines(&self) -> usize {
        let map = lock(&self.pipelines);
        map.graphics.values().map(Vec::len).sum::<usize>() + map.compute.values().map(Vec::len).sum::<usize>()
    }
}
