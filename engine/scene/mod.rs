//! Scenes: meshes, objects, materials, a camera and lights; procedural builders; GPU upload.
//!
//! Conventions: right-handed, Y up, metres. Triangles wind counter-clockwise seen from their
//! front side (the side the vertex normals point to).
#![forbid(unsafe_code)]

mod gpu;
pub mod procedural;

use glam::{Mat4, Vec3};

pub use gpu::{DrawRange, GpuScene};

/// One vertex: position, normal, texture coordinate.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Vertex {
    /// Object-space position.
    pub position: [f32; 3],
    /// Object-space unit normal.
    pub normal: [f32; 3],
    /// Texture coordinate.
    pub uv: [f32; 2],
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

/// Blinn-Phong material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Linear albedo.
    pub color: Vec3,
    /// Specular exponent.
    pub shininess: f32,
    /// Specular strength.
    pub specular: f32,
    /// Procedural checker frequency over UV (0: plain colour).
    pub checker: f32,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            color: Vec3::splat(0.8),
            shininess: 32.0,
            specular: 0.25,
            checker: 0.0,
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
    /// Object-to-world transform.
    pub transform: Mat4,
    /// Material.
    pub material: Material,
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
}

/// A light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Parallel light from `direction` (unit vector from the scene toward the light).
    Directional {
        /// Toward the light.
        direction: Vec3,
        /// Linear colour times intensity.
        color: Vec3,
    },
}

/// Everything a frame draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Meshes.
    pub meshes: Vec<Mesh>,
    /// Placed objects.
    pub objects: Vec<Object>,
    /// Lights, in scene order.
    pub lights: Vec<Light>,
    /// Camera.
    pub camera: Camera,
    /// Constant ambient light.
    pub ambient: Vec3,
}

impl Scene {
    /// Index of a new mesh.
    pub fn add_mesh(&mut self, mesh: Mesh) -> usize {
        self.meshes.push(mesh);
        self.meshes.len() - 1
    }

    /// Adds an object.
    pub fn add_object(&mut self, name: &str, mesh: usize, transform: Mat4, material: Material) {
        self.objects.push(Object {
            name: name.to_string(),
            mesh,
            transform,
            material,
        });
    }

    /// Total triangles drawn per frame.
    pub fn triangles(&self) -> usize {
        self.objects.iter().map(|o| self.meshes[o.mesh].triangles()).sum()
    }
}
