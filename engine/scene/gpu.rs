//! Scene geometry on the GPU: one vertex and one index buffer for all meshes.

use ash::vk;

use super::{Scene, Vertex};
use crate::error::{Error, Result};
use crate::vk::{Buffer, Context};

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

/// Uploaded geometry. Immutable after upload, so frames need no barriers for it.
pub struct GpuScene {
    /// All vertices.
    pub vertices: Buffer,
    /// All indices (u32).
    pub indices: Buffer,
    /// Per mesh, in [`Scene::meshes`] order.
    pub ranges: Vec<DrawRange>,
}

impl GpuScene {
    /// Uploads every mesh of `scene`.
    pub fn upload(ctx: &Context, scene: &Scene) -> Result<GpuScene> {
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut ranges = Vec::new();
        for m in &scene.meshes {
            if let Some(&bad) = m.indices.iter().find(|&&i| i as usize >= m.vertices.len()) {
                return Err(Error::Invalid(format!(
                    "mesh `{}`: index {bad} out of range (vertex count {})",
                    m.name,
                    m.vertices.len()
                )));
            }
            ranges.push(DrawRange {
                first_index: indices.len() as u32,
                index_count: m.indices.len() as u32,
                base_vertex: vertices.len() as i32,
            });
            vertices.extend_from_slice(&m.vertices);
            indices.extend_from_slice(&m.indices);
        }
        if vertices.is_empty() || indices.is_empty() {
            return Err(Error::Invalid("scene has no geometry".into()));
        }
        Ok(GpuScene {
            vertices: ctx.upload_buffer(
                "scene vertices",
                vk::BufferUsageFlags::VERTEX_BUFFER,
                bytemuck::cast_slice(&vertices),
            )?,
            indices: ctx.upload_buffer(
                "scene indices",
                vk::BufferUsageFlags::INDEX_BUFFER,
                bytemuck::cast_slice(&indices),
            )?,
            ranges,
        })
    }
}
