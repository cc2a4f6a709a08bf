//! glTF 2.0 import (.gltf with external or data-URI buffers, and .glb) into a [`Scene`].
//!
//! Bad input never panics: every accessor a primitive uses is range-checked against its buffer
//! view and buffer before it is read, and every problem is an [`Error::Scene`] naming the file and
//! the element (`mesh 3 primitive 0: index 812 out of range (vertex count 800)`). Documented
//! fallbacks, each recorded in [`Scene::warnings`] (the samples print each one once):
//! - points and lines primitives are skipped (the engine draws triangles); strips and fans are
//!   converted to lists;
//! - zero-area triangles are dropped;
//! - missing normals become flat normals (as the specification says);
//! - missing tangents where a normal map is used are generated (MikkTSpace by default);
//! - texture coordinate sets past TEXCOORD_1 fall back to set 0;
//! - an orthographic camera is replaced by a perspective camera framing the scene;
//! - morph targets are applied with the node's (else the mesh's) default weights;
//!   `EXT_mesh_gpu_instancing` makes one object per instance;
//! - animations and skins are read into [`Scene::animations`] (node translation, rotation and
//!   scale play, [`Scene::animate`]; skinned meshes are skinned on the GPU, their node transform
//!   ignored as the specification says); morph-weight tracks are named in a warning and not
//!   applied (morph targets at their default weights), and every
//!   extension of `extensionsUsed` the importer does not implement is named with what is drawn
//!   instead ([`KNOWN_UNIMPLEMENTED`]); a required one is refused with the engine's message;
//! - no camera: a camera framing the scene's bounds; no light: one directional light of
//!   illuminance π (a white surface facing it reflects radiance 1).
//!
//! Sparse accessors are read (their indices must increase strictly and stay below the count).
//!
//! Not supported (clear errors): images other than PNG and JPEG, URIs other
//! than relative file paths and base64 data URIs, required extensions not listed in
//! [`SUPPORTED_EXTENSIONS`].
//!
//! External files are sandboxed: a URI resolves only inside the glTF file's folder (after
//! percent-decoding, `..` and symlinks), only regular files are opened, and reads are bounded by
//! the buffer's declared length and [`ImportOptions::max_file_bytes`] (see
//! [`ImportOptions::allow_outside`] for trusted pipelines).

use std::path::Path;

use glam::Vec3;

use super::tangent::TangentMethod;
use super::{ImageData, Light, Scene};
use crate::error::{Error, Result};

mod features;
mod lights;
mod materials;
mod meshes;
mod nodes;
mod read;
pub use features::{EXT_MESH_GPU_INSTANCING, KNOWN_UNIMPLEMENTED};

/// Extensions the importer understands (and accepts in `extensionsRequired`).
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_specular",
    "KHR_texture_transform",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_unlit",
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    EXT_MESH_GPU_INSTANCING,
    TEXMAP_SURFACE_MAPS,
];

/// The engine's material extension for the maps glTF has no slot for (document it with the
/// README's "Surface maps" section):
///
/// ```json
/// "extensions": { "TEXMAP_surface_maps": {
///     "heightTexture": { "index": 3 },           // R: h in [0, 1], 1 on the polygon (8/16-bit)
///     "bumpScale": 0.02,                         // world height of h = 1 over h = 0 (bump mapping)
///     "heightScale": 0.05,                       // parallax depth in texture-coordinate units
///     "lightMapTexture": { "index": 4, "texCoord": 1 },  // RGB irradiance (default TEXCOORD_1)
///     "lightMapScale": 2.5,                      // irradiance of a texel value of 1.0
///     "parallax": "pom",                         // none (default), offset, limited, steep, pom, relief
///     "parallaxSteps": 32, "binarySteps": 6,     // layers (0: by the view angle) and relief's steps
///     "normalSpace": "object"                    // or "tangent" (default): the normal map's space
/// } }
/// ```
pub const TEXMAP_SURFACE_MAPS: &str = "TEXMAP_surface_maps";

/// Import options.
#[derive(Debug, Clone, Copy)]
pub struct ImportOptions {
    /// How missing tangents are generated.
    ///
    /// Default: `TangentMethod::MikkTSpace`.
    pub tangents: TangentMethod,
    /// Let external URIs resolve outside the glTF file's folder (absolute paths, `..`, symlinks
    /// that leave it): for trusted asset pipelines only. Off by default.
    ///
    /// Default: `false`.
    pub allow_outside: bool,
    /// The largest external file (buffer or image) the importer reads, in bytes.
    ///
    /// Default: `MAX_FILE_BYTES` (2 GiB).
    pub max_file_bytes: u64,
    /// Add a default sun (direction (0.3, 0.8, 0.5), irradiance π) to a file with no light
    /// (default on; off for a model lit only by an environment).
    ///
    /// Default: `true`.
    pub default_light: bool,
    /// An image that cannot be read or decoded is an error (default off) or, on, a visible
    /// magenta-and-black checker in its place, named in a warning.
    ///
    /// Default: `false`.
    pub placeholder_textures: bool,
}

/// The most node instances a scene may expand to (nodes reached through the hierarchy, counted
/// with multiplicity). Each mesh instance is a draw: at about 0.24 ms a draw on lavapipe, a
/// million of them ran into the 30 s device timeout; 65,536 stay well inside it.
pub const MAX_INSTANCES: u64 = 65_536;
/// The most triangles a scene may expand to.
pub const MAX_TRIANGLES: u64 = 100_000_000;

/// Default [`ImportOptions::max_file_bytes`]: 2 GiB.
pub const MAX_FILE_BYTES: u64 = 2 << 30;

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            tangents: TangentMethod::MikkTSpace,
            allow_outside: false,
            max_file_bytes: MAX_FILE_BYTES,
            default_light: true,
            placeholder_textures: false,
        }
    }
}

fn scene_err(file: &str, message: impl Into<String>) -> Error {
    Error::Scene {
        file: file.to_string(),
        message: message.into(),
    }
}

/// Loads a .gltf or .glb file.
pub fn load(path: &Path, options: ImportOptions) -> Result<Scene> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| scene_err(&file, format!("cannot read: {e}")))?;
    load_slice(&bytes, path.parent(), &file, options)
}

/// Loads glTF or GLB bytes; relative URIs resolve against `base` (None: only embedded data).
pub fn load_slice(bytes: &[u8], base: Option<&Path>, file: &str, options: ImportOptions) -> Result<Scene> {
    // The checks below are meant to make every read safe; a panic in the parser on input they
    // miss is still turned into an error rather than taking the process down.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        Importer::new(file, base, options).import(bytes)
    }));
    match result {
        Ok(r) => r,
        Err(_) => Err(scene_err(
            file,
            "internal error while importing (malformed data the checks missed)",
        )),
    }
}

struct Importer<'a> {
    file: &'a str,
    base: Option<&'a Path>,
    options: ImportOptions,
    warnings: Vec<String>,
    /// Per engine mesh made from a primitive with JOINTS_0: its vertices' joint influences.
    influences: std::collections::HashMap<usize, Vec<features::Influence>>,
}

/// Warnings of one kind repeated over a file's meshes, counted into one line: messages
/// `where: what` whose `what` is the same once its numbers are set aside, more than three of
/// them, become `what` (its one number summed, if it has one) with the places counted and the
/// first and last named. "mesh 4 primitive 0: 2 zero-area triangle(s) dropped" a hundred times
/// is one line.
pub fn coalesce_warnings(warnings: Vec<String>) -> Vec<String> {
    let shape = |what: &str| -> String {
        what.chars()
            .map(|c| if c.is_ascii_digit() { '#' } else { c })
            .collect::<String>()
            .split('#')
            .filter(|p| !p.is_empty())
            .collect::<Vec<_>>()
            .join("#")
    };
    // Groups by kind, in the order each kind first appears.
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, w) in warnings.iter().enumerate() {
        let key = match w.split_once(": ") {
            Some((_, what)) => shape(what),
            None => format!("\u{0}{i}"),
        };
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(i),
            None => groups.push((key, vec![i])),
        }
    }
    let mut out = Vec::with_capacity(groups.len());
    for (_, members) in groups {
        if members.len() <= 3 {
            out.extend(members.iter().map(|&i| warnings[i].clone()));
            continue;
        }
        let split = |i: usize| warnings[i].split_once(": ").unwrap_or(("", &warnings[i]));
        let (first, what) = split(members[0]);
        let (last, _) = split(members[members.len() - 1]);
        let numbers = |s: &str| -> Vec<u64> {
            s.split(|c: char| !c.is_ascii_digit())
                .filter(|t| !t.is_empty())
                .filter_map(|t| t.parse().ok())
                .collect()
        };
        let summed = if numbers(what).len() == 1 {
            let total: u64 = members.iter().map(|&i| numbers(split(i).1)[0]).sum();
            let n = numbers(what)[0].to_string();
            what.replacen(&n, &total.to_string(), 1)
        } else {
            what.to_string()
        };
        out.push(format!(
            "{summed} in {} places (first {first}, last {last})",
            members.len()
        ));
    }
    out
}

impl<'a> Importer<'a> {
    fn new(file: &'a str, base: Option<&'a Path>, options: ImportOptions) -> Self {
        Self {
            file,
            base,
            options,
            warnings: Vec::new(),
            influences: std::collections::HashMap::new(),
        }
    }

    fn err(&self, message: impl Into<String>) -> Error {
        scene_err(self.file, message)
    }

    /// Records a documented fallback in [`Scene::warnings`] (the caller prints them, once).
    fn warn(&mut self, message: String) {
        log::debug!("{}: {message}", self.file);
        self.warnings.push(message);
    }

    /// The import's steps, in order: each reads what the ones before it made.
    fn import(mut self, bytes: &[u8]) -> Result<Scene> {
        let gltf = self.parse(bytes)?;
        let doc = &gltf.document;
        self.warn_unimplemented_extensions(doc, SUPPORTED_EXTENSIONS);
        self.warn_motion(doc);
        let buffers = self.buffers(doc, gltf.blob.clone())?;
        let mut scene = Scene::default();
        self.images(doc, &buffers, &mut scene)?;
        let (texture_sampler, texture_image) = materials::samplers(doc, &mut scene);
        let default_material = self.materials(doc, &texture_sampler, &texture_image, &mut scene)?;
        // One engine mesh per primitive, morphed by the mesh's default weights (a node with
        // weights of its own gets its own copy, made where the node is reached).
        let prims = self.meshes(doc, &buffers, default_material, &mut scene)?;
        let camera = self.nodes(doc, &buffers, &prims, default_material, &mut scene)?;
        scene.camera = self.camera(camera, scene.bounds())?;
        if scene.lights.is_empty() && self.options.default_light {
            scene.lights.push(Light::sun(
                Vec3::new(0.3, 0.8, 0.5),
                Vec3::splat(std::f32::consts::PI),
            ));
        }
        if scene.objects.is_empty() {
            return Err(self.err("the scene has no triangles to draw"));
        }
        scene.warnings = coalesce_warnings(std::mem::take(&mut self.warnings));
        Ok(scene)
    }
}

/// The stand-in for an image that could not be read: an 8 × 8 magenta-and-black checker of 64²
/// texels, unmistakable on any model.
fn placeholder_image(label: &str) -> ImageData {
    let n = 64u32;
    let mut px = Vec::with_capacity((n * n * 4) as usize);
    for y in 0..n {
        for x in 0..n {
            let on = ((x / 8) + (y / 8)) % 2 == 0;
            px.extend_from_slice(if on { &[255, 0, 255, 255] } else { &[0, 0, 0, 255] });
        }
    }
    ImageData::rgba8(&format!("{label} (placeholder)"), n, n, px)
}

/// The message refusing a file that requires extension `ext`, which the engine does not implement.
fn unsupported_required(ext: &str) -> String {
    match KNOWN_UNIMPLEMENTED.iter().find(|(n, _)| *n == ext) {
        Some((_, without)) => format!(
            "requires extension `{ext}`, which this engine does not implement (without it: {without})"
        ),
        None => format!("requires extension `{ext}`, which this engine does not know"),
    }
}
