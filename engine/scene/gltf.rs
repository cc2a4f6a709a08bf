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

use glam::{Mat4, Vec3, Vec4};

use super::tangent::{self, TangentMethod};
use super::{
    AlphaMode, Camera, ImageData, Light, Material, Mesh, SamplerInfo, Scene, TextureRef, UvTransform, Vertex,
    Wrap,
};
use crate::error::{Error, Result};

mod features;
pub use features::{EXT_MESH_GPU_INSTANCING, KNOWN_UNIMPLEMENTED};

/// Extensions the importer understands (and accepts in `extensionsRequired`).
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_specular",
    "KHR_texture_transform",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_unlit",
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

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return None,
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let hex = std::str::from_utf8(&b[i + 1..i + 3]).ok();
            if let Some(v) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn uv_transform(ext: Option<&gltf::json::Value>) -> (UvTransform, Option<u32>) {
    let Some(v) = ext else {
        return (UvTransform::default(), None);
    };
    let pair = |key: &str, default: [f32; 2]| {
        v.get(key)
            .and_then(|a| a.as_array())
            .filter(|a| a.len() == 2)
            .and_then(|a| Some([a[0].as_f64()? as f32, a[1].as_f64()? as f32]))
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .unwrap_or(default)
    };
    let rotation = v
        .get("rotation")
        .and_then(|r| r.as_f64())
        .map(|r| r as f32)
        .filter(|r| r.is_finite())
        .unwrap_or(0.0);
    let tex_coord = v.get("texCoord").and_then(|t| t.as_u64()).map(|t| t as u32);
    (
        UvTransform {
            offset: pair("offset", [0.0; 2]),
            rotation,
            scale: pair("scale", [1.0; 2]),
        },
        tex_coord,
    )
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

    /// Reads an external or data URI, at most `limit` bytes (a buffer's declared length).
    ///
    /// The sandbox: only `data:` URIs and relative paths; the percent-decoded path is normalised
    /// (`.` and `..` removed), must stay inside the glTF file's folder, and after symlinks are
    /// resolved must still lie inside it (unless [`ImportOptions::allow_outside`]); only regular
    /// files are opened, no larger than [`ImportOptions::max_file_bytes`]. Errors name the URI
    /// and the rule it broke, never the file's contents.
    fn read_uri(&self, what: &str, uri: &str, limit: Option<usize>) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, data) = rest
                .split_once(";base64,")
                .ok_or_else(|| self.err(format!("{what}: only base64 data URIs are supported")))?;
            if data.len() as u64 / 4 * 3 > self.options.max_file_bytes {
                return Err(self.err(format!("{what}: data URI larger than the import limit")));
            }
            return base64_decode(data).ok_or_else(|| self.err(format!("{what}: invalid base64 data")));
        }
        // A scheme is letters, digits, `+`, `-` or `.` before the first `:` (RFC 3986 §3.1).
        if let Some((scheme, _)) = uri.split_once(':') {
            if !scheme.is_empty()
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
            {
                return Err(self.err(format!(
                    "{what}: URI scheme `{scheme}:` is not supported (only relative paths and data: URIs)"
                )));
            }
        }
        let base = self
            .base
            .ok_or_else(|| self.err(format!("{what}: external file `{uri}` but no base folder")))?;
        let decoded = percent_decode(uri);
        let relative = Path::new(&decoded);
        let outside = |why: &str| {
            self.err(format!(
                "{what}: `{uri}` {why}; external files must lie inside the glTF file's folder \
                 (--allow-outside-assets for trusted files)"
            ))
        };
        let mut normal = std::path::PathBuf::new();
        for c in relative.components() {
            use std::path::Component;
            match c {
                Component::Normal(p) => normal.push(p),
                Component::CurDir => {}
                Component::ParentDir => {
                    if !normal.pop() && !self.options.allow_outside {
                        return Err(outside("leaves the folder through `..`"));
                    }
                    if self.options.allow_outside && normal.as_os_str().is_empty() {
                        normal.push("..");
                    }
                }
                Component::RootDir | Component::Prefix(_) => {
                    if !self.options.allow_outside {
                        return Err(outside("is an absolute path"));
                    }
                    normal = relative.to_path_buf();
                    break;
                }
            }
        }
        let path = base.join(&normal);
        let io = |e: std::io::Error| self.err(format!("{what} (`{uri}`): {e}"));
        let real = std::fs::canonicalize(&path).map_err(io)?;
        if !self.options.allow_outside {
            let root = std::fs::canonicalize(if base.as_os_str().is_empty() {
                Path::new(".")
            } else {
                base
            })
            .map_err(io)?;
            if !real.starts_with(&root) {
                return Err(outside("resolves (through a link) outside the folder"));
            }
        }
        let meta = std::fs::metadata(&real).map_err(io)?;
        if !meta.is_file() {
            return Err(self.err(format!("{what} (`{uri}`): not a regular file")));
        }
        if meta.len() > self.options.max_file_bytes {
            return Err(self.err(format!(
                "{what} (`{uri}`): {} bytes, over the import limit of {} bytes",
                meta.len(),
                self.options.max_file_bytes
            )));
        }
        use std::io::Read as _;
        let file = std::fs::File::open(&real).map_err(io)?;
        let cap = limit.map_or(meta.len(), |l| (l as u64).min(meta.len()));
        let mut data = Vec::with_capacity(cap as usize);
        file.take(cap).read_to_end(&mut data).map_err(io)?;
        Ok(data)
    }

    /// A GLB file's 12-byte header (magic `glTF`, version, total length), checked before the
    /// parser subtracts the header size from the length: a length below 12 or beyond the data
    /// is refused here (found by fuzzing: the subtraction underflowed).
    fn check_glb_header(&self, bytes: &[u8]) -> Result<()> {
        if !bytes.starts_with(b"glTF") {
            return Ok(());
        }
        let word = |i: usize| {
            bytes
                .get(i..i + 4)
                .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        };
        let (Some(version), Some(length)) = (word(4), word(8)) else {
            return Err(self.err(format!("GLB header: {} bytes, the header needs 12", bytes.len())));
        };
        if version != 2 {
            return Err(self.err(format!("GLB version {version}: this importer reads GLB 2")));
        }
        if length < 12 || length as usize > bytes.len() {
            return Err(self.err(format!(
                "GLB header: total length {length} is not within the header size (12) and the data ({} bytes)",
                bytes.len()
            )));
        }
        Ok(())
    }

    fn import(mut self, bytes: &[u8]) -> Result<Scene> {
        self.check_glb_header(bytes)?;
        // Parse, check what gltf-json's validation indexes without bounds checks (it panics on a
        // POSITION accessor index out of range), then validate.
        let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| self.err(format!("{e}")))?;
        let json = raw.document.into_json();
        // asset.version is "<major>.<minor>"; this importer reads major version 2, and a file
        // whose minVersion is above 2.0 needs features it does not know.
        let major = |v: &str| v.split('.').next().and_then(|m| m.parse::<u32>().ok());
        if major(&json.asset.version) != Some(2) {
            return Err(self.err(format!(
                "asset version `{}`: this importer reads glTF 2.x",
                json.asset.version
            )));
        }
        if let Some(min) = &json.asset.min_version {
            if min.as_str() != "2.0" {
                return Err(self.err(format!(
                    "asset minVersion `{min}`: this importer implements glTF 2.0"
                )));
            }
        }
        // Before gltf-json's validation, which reports an unknown required extension as invalid
        // glTF: the engine names what it does not implement.
        for ext in &json.extensions_required {
            if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
                return Err(self.err(unsupported_required(ext)));
            }
        }
        for (m, mesh) in json.meshes.iter().enumerate() {
            for (p, prim) in mesh.primitives.iter().enumerate() {
                let bad = prim
                    .attributes
                    .values()
                    .chain(prim.indices.iter())
                    .map(|a| a.value())
                    .find(|&a| a >= json.accessors.len());
                if let Some(a) = bad {
                    return Err(self.err(format!(
                        "mesh {m} primitive {p}: accessor {a} out of range ({} accessors)",
                        json.accessors.len()
                    )));
                }
            }
        }
        let document = gltf::Document::from_json(json).map_err(|e| self.err(format!("{e}")))?;
        let gltf = gltf::Gltf {
            document,
            blob: raw.blob,
        };
        let doc = &gltf.document;
        self.warn_unimplemented_extensions(doc, SUPPORTED_EXTENSIONS);
        self.warn_motion(doc);
        // Buffers.
        let mut blob = gltf.blob.clone();
        let mut buffers: Vec<Vec<u8>> = Vec::new();
        for b in doc.buffers() {
            let what = format!("buffer {}", b.index());
            let data = match b.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                    self.err(format!(
                        "{what}: refers to the GLB binary chunk, which is missing"
                    ))
                })?,
                gltf::buffer::Source::Uri(uri) => self.read_uri(&what, uri, Some(b.length()))?,
            };
            if data.len() < b.length() {
                return Err(self.err(format!("{what}: {} bytes, {} declared", data.len(), b.length())));
            }
            buffers.push(data);
        }
        for v in doc.views() {
            let len = buffers.get(v.buffer().index()).map(Vec::len).unwrap_or(0);
            if v.offset().checked_add(v.length()).is_none_or(|end| end > len) {
                return Err(self.err(format!(
                    "buffer view {}: bytes {}..{} outside buffer {} ({len} bytes)",
                    v.index(),
                    v.offset(),
                    v.offset().saturating_add(v.length()),
                    v.buffer().index()
                )));
            }
        }

        let mut scene = Scene::default();
        // Images, decoded to RGBA8.
        for img in doc.images() {
            let what = format!("image {}", img.index());
            let (data, label) = match img.source() {
                gltf::image::Source::View { view, .. } => {
                    let b = &buffers[view.buffer().index()];
                    (
                        b[view.offset()..view.offset() + view.length()].to_vec(),
                        what.clone(),
                    )
                }
                gltf::image::Source::Uri { uri, .. } => {
                    let label = if uri.starts_with("data:") {
                        what.clone()
                    } else {
                        format!("{what} (`{uri}`)")
                    };
                    match self.read_uri(&what, uri, None) {
                        Ok(data) => (data, label),
                        Err(e) if self.options.placeholder_textures => {
                            self.warn(format!("{e}; drawn with a checker placeholder"));
                            scene.images.push(placeholder_image(&label));
                            continue;
                        }
                        Err(e) => return Err(e),
                    }
                }
            };
            let decoded = match image::load_from_memory(&data) {
                Ok(d) => d,
                Err(e) if self.options.placeholder_textures => {
                    self.warn(format!("{label}: {e}; drawn with a checker placeholder"));
                    scene.images.push(placeholder_image(&label));
                    continue;
                }
                Err(e) => return Err(self.err(format!("{label}: {e}"))),
            };
            let name = img.name().map(str::to_string).unwrap_or(label);
            scene.images.push(ImageData::from_dynamic(&name, decoded));
        }
        // Samplers: one per glTF texture (they are cheap and deduplicated at upload).
        let mut texture_sampler = Vec::new();
        let mut texture_image = Vec::new();
        for t in doc.textures() {
            texture_image.push(t.source().index());
            let s = t.sampler();
            use gltf::texture::{MagFilter, MinFilter, WrappingMode};
            let wrap = |w: WrappingMode| match w {
                WrappingMode::Repeat => Wrap::Repeat,
                WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
                WrappingMode::ClampToEdge => Wrap::Clamp,
            };
            let (min_linear, mip_linear) = match s.min_filter() {
                None | Some(MinFilter::LinearMipmapLinear) => (true, Some(true)),
                Some(MinFilter::Nearest) => (false, None),
                Some(MinFilter::Linear) => (true, None),
                Some(MinFilter::NearestMipmapNearest) => (false, Some(false)),
                Some(MinFilter::LinearMipmapNearest) => (true, Some(false)),
                Some(MinFilter::NearestMipmapLinear) => (false, Some(true)),
            };
            scene.samplers.push(SamplerInfo {
                mag_linear: !matches!(s.mag_filter(), Some(MagFilter::Nearest)),
                min_linear,
                mip_linear,
                wrap: [wrap(s.wrap_s()), wrap(s.wrap_t())],
            });
            texture_sampler.push(scene.samplers.len() - 1);
        }
        // Materials; the glTF default material goes last.
        for m in doc.materials() {
            let mat = self.material(&m, &texture_sampler, &texture_image)?;
            scene.materials.push(mat);
        }
        let default_material = scene.materials.len();
        scene.materials.push(Material {
            name: "default".into(),
            base_color: Vec4::ONE,
            roughness: 1.0,
            ..Default::default()
        });
        // Meshes: one engine mesh per primitive, morphed by the mesh's default weights (a node
        // with weights of its own gets its own copy, made where the node is reached).
        let mut prims: Vec<Vec<(usize, usize)>> = Vec::new();
        for mesh in doc.meshes() {
            let weights = self.morph_weights(None, &mesh)?;
            let list = self.mesh_primitives(&mesh, &buffers, &weights, default_material, &mut scene)?;
            prims.push(list);
        }
        // Keyed by mesh and weights' bits.
        type Morphed = std::collections::HashMap<(usize, Vec<u32>), Vec<(usize, usize)>>;
        let mut morphed = Morphed::new();
        // Nodes.
        let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(s) => s.nodes().collect(),
            None => {
                let mut child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        child[c.index()] = true;
                    }
                }
                doc.nodes().filter(|n| !child[n.index()]).collect()
            }
        };
        self.check_expansion(doc, &roots, &prims, &scene)?;
        let mut camera: Option<(gltf::Camera, Mat4)> = None;
        // The node instances in traversal order (parents first) and each glTF node's instances,
        // for the animations.
        let mut animations = crate::scene::animation::Animations::default();
        let mut instances: Vec<Vec<usize>> = vec![Vec::new(); doc.nodes().len()];
        // Skinned objects: (object, mesh, glTF skin).
        let mut pending_skins: Vec<(usize, usize, usize)> = Vec::new();
        let mut skinned_meshes = std::collections::HashSet::new();
        // How many nodes draw each glTF mesh.
        let mut mesh_users = vec![0usize; doc.meshes().len()];
        for n in doc.nodes() {
            if let Some(m) = n.mesh() {
                mesh_users[m.index()] += 1;
            }
        }
        // Depth-first in scene order: push in reverse so the first child pops first.
        let mut stack: Vec<(gltf::Node, Mat4, usize, Option<usize>)> = roots
            .into_iter()
            .rev()
            .map(|n| (n, Mat4::IDENTITY, 0, None))
            .collect();
        while let Some((node, parent, depth, parent_instance)) = stack.pop() {
            if depth > 256 {
                return Err(self.err(format!(
                    "node {}: hierarchy deeper than 256 (a cycle?)",
                    node.index()
                )));
            }
            if let gltf::scene::Transform::Decomposed { rotation, .. } = node.transform() {
                // The specification requires a unit quaternion.
                let len = rotation.iter().map(|x| x * x).sum::<f32>().sqrt();
                if !len.is_finite() || (len - 1.0).abs() > 1e-2 {
                    return Err(self.err(format!(
                        "node {}: rotation {rotation:?} is not a unit quaternion (length {len})",
                        node.index()
                    )));
                }
            }
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            let world = parent * local;
            if !world.is_finite() {
                return Err(self.err(format!("node {}: transform is not finite", node.index())));
            }
            let instance = animations.nodes.len();
            let (t, r, s) = node.transform().decomposed();
            animations.nodes.push(crate::scene::animation::NodeRest {
                parent: parent_instance,
                matrix: local,
                translation: Vec3::from(t),
                rotation: glam::Quat::from_array(r),
                scale: Vec3::from(s),
            });
            instances[node.index()].push(instance);
            // A zero scale (a common way to hide a node) has no inverse for its normals: the
            // mesh is not drawn, with a warning.
            let singular = world.determinant().abs() < 1e-18;
            if singular && node.mesh().is_some() {
                self.warn(format!(
                    "node {}: singular transform (a zero scale); its mesh is not drawn",
                    node.index()
                ));
            }
            if let Some(mesh) = node.mesh().filter(|_| !singular) {
                // A node's own morph weights (other than the mesh's) morph a copy of the mesh.
                let list = match node.weights() {
                    Some(w) if Some(w) != mesh.weights() => {
                        let weights = self.morph_weights(Some(&node), &mesh)?;
                        let key = (mesh.index(), weights.iter().map(|w| w.to_bits()).collect());
                        match morphed.get(&key) {
                            Some(list) => list.clone(),
                            None => {
                                let list = self.mesh_primitives(
                                    &mesh,
                                    &buffers,
                                    &weights,
                                    default_material,
                                    &mut scene,
                                )?;
                                morphed.insert(key, list.clone());
                                list
                            }
                        }
                    }
                    _ => prims[mesh.index()].clone(),
                };
                // A skinned node's meshes are its own (the skinning pass writes them in place),
                // made only for those whose primitives carry joints.
                let skin = node
                    .skin()
                    .filter(|_| list.iter().any(|(m, _)| self.influences.contains_key(m)));
                if let (Some(s), None) = (node.skin(), &skin) {
                    self.warn(format!(
                        "node {}: skin {} but its mesh has no JOINTS_0 and WEIGHTS_0; drawn unskinned",
                        node.index(),
                        s.index()
                    ));
                }
                let list = match &skin {
                    // The skinning pass writes a skinned mesh in place: a skinned node takes the
                    // mesh itself only when no other node draws it, else its own copy.
                    Some(_)
                        if mesh_users[mesh.index()] == 1
                            && list.iter().all(|(m, _)| skinned_meshes.insert(*m)) =>
                    {
                        list
                    }
                    Some(_) => {
                        let weights = self.morph_weights(Some(&node), &mesh)?;
                        self.mesh_primitives(&mesh, &buffers, &weights, default_material, &mut scene)?
                    }
                    None => list,
                };
                let instances = self.gpu_instances(doc, &node, &buffers)?;
                let transforms = match instances {
                    Some(t) => t.into_iter().map(|t| world * t).collect(),
                    None => vec![world],
                };
                let name = node.name().or(mesh.name()).unwrap_or("node").to_string();
                for (k, transform) in transforms.into_iter().enumerate() {
                    if transform.determinant().abs() < 1e-18 {
                        continue;
                    }
                    for &(m, material) in &list {
                        let label = if k == 0 {
                            name.clone()
                        } else {
                            format!("{name} #{k}")
                        };
                        if let (Some(s), Some(_)) = (&skin, self.influences.get(&m)) {
                            // The specification: a skinned mesh's node transform is ignored; the
                            // joints place its vertices in the world.
                            scene.add_object(&label, m, material, Mat4::IDENTITY);
                            if let Some(o) = scene.objects.last_mut() {
                                o.node = Some(node.index());
                            }
                            pending_skins.push((scene.objects.len() - 1, m, s.index()));
                            continue;
                        }
                        scene.add_object(&label, m, material, transform);
                        if let Some(o) = scene.objects.last_mut() {
                            o.node = Some(node.index());
                        }
                        let offset = world.inverse() * transform;
                        animations
                            .objects
                            .push((scene.objects.len() - 1, instance, offset));
                    }
                }
            }
            if let (None, Some(c)) = (&camera, node.camera()) {
                camera = Some((c, world));
            }
            if let Some(l) = node.light() {
                check_light(&l).map_err(|m| self.err(m))?;
                scene.lights.push(light(&l, world));
            }
            let children: Vec<_> = node.children().collect();
            for c in children.into_iter().rev() {
                stack.push((c, world, depth + 1, Some(instance)));
            }
        }
        if !pending_skins.is_empty() {
            self.skins(
                doc,
                &buffers,
                &instances,
                &pending_skins,
                &scene.meshes,
                &mut animations,
            )?;
        }
        if doc.animations().len() > 0 || !pending_skins.is_empty() {
            // Morph targets per node (the width of a weights track).
            let targets: Vec<usize> = doc
                .nodes()
                .map(|n| {
                    n.mesh().map_or(0, |m| {
                        m.primitives().map(|p| p.morph_targets().len()).max().unwrap_or(0)
                    })
                })
                .collect();
            if doc.animations().len() > 0 {
                animations.clips = self.clips(doc, &buffers, &instances, &targets)?;
            }
            animations.validate().map_err(|e| self.err(e.to_string()))?;
            scene.animations = animations;
        }
        let bounds = scene.bounds();
        let fov_default = 45f32.to_radians();
        scene.camera = match camera {
            Some((c, world)) => match c.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    // What the specification constrains: 0 < yfov < π, znear > 0, zfar > znear.
                    let cam = format!("camera {}", c.index());
                    if !(p.yfov().is_finite() && p.yfov() > 0.0 && p.yfov() < std::f32::consts::PI) {
                        return Err(self.err(format!("{cam}: yfov {} must lie in (0, pi)", p.yfov())));
                    }
                    if !(p.znear().is_finite() && p.znear() > 0.0) {
                        return Err(self.err(format!("{cam}: znear {} must be > 0", p.znear())));
                    }
                    if let Some(f) = p.zfar() {
                        if !(f.is_finite() && f > p.znear()) {
                            return Err(self.err(format!("{cam}: zfar {f} must be > znear {}", p.znear())));
                        }
                    }
                    if let Some(a) = p.aspect_ratio() {
                        if !(a.is_finite() && a > 0.0) {
                            return Err(self.err(format!("{cam}: aspectRatio {a} must be > 0")));
                        }
                    }
                    let eye = world.transform_point3(Vec3::ZERO);
                    let fwd = world.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
                    let up = world.transform_vector3(Vec3::Y).normalize_or(Vec3::Y);
                    let radius = (bounds.1 - bounds.0).length();
                    let far = p
                        .zfar()
                        .unwrap_or((eye - (bounds.0 + bounds.1) * 0.5).length() + radius * 2.0);
                    Camera {
                        eye,
                        target: eye + fwd,
                        up,
                        fov_y: p.yfov(),
                        near: p.znear(),
                        far: far.max(p.znear() * 2.0),
                    }
                }
                gltf::camera::Projection::Orthographic(_) => {
                    self.warn(format!(
                        "camera {}: orthographic cameras are not supported; framing the scene instead",
                        c.index()
                    ));
                    Camera::framing(bounds, fov_default)
                }
            },
            None => Camera::framing(bounds, fov_default),
        };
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

    /// Bounds the node graph's expansion before any object is made: every node's instance and
    /// triangle count (itself plus its children, counted with multiplicity, so a chain of nodes
    /// that each list the next twice is 2^depth) against [`MAX_INSTANCES`] and
    /// [`MAX_TRIANGLES`]; a cycle is an error.
    fn check_expansion(
        &self,
        doc: &gltf::Document,
        roots: &[gltf::Node],
        prims: &[Vec<(usize, usize)>],
        scene: &Scene,
    ) -> Result<()> {
        let n = doc.nodes().len();
        // (instances, triangles) per node, saturating; post-order over an explicit stack.
        let mut count: Vec<Option<(u64, u64)>> = vec![None; n];
        let mut on_path = vec![false; n];
        for root in roots {
            let mut stack = vec![(root.clone(), false)];
            while let Some((node, done)) = stack.pop() {
                let i = node.index();
                if count[i].is_some() {
                    continue;
                }
                if done {
                    on_path[i] = false;
                    let own_tris = node.mesh().map_or(0u64, |m| {
                        prims[m.index()]
                            .iter()
                            .map(|&(mesh, _)| scene.meshes[mesh].triangles() as u64)
                            .sum()
                    });
                    // EXT_mesh_gpu_instancing repeats the node's own mesh, not its children.
                    let copies = features::instance_count(doc, &node);
                    let (mut inst, mut tris) = (copies, own_tris.saturating_mul(copies));
                    for c in node.children() {
                        let (ci, ct) = count[c.index()].unwrap_or((0, 0));
                        inst = inst.saturating_add(ci);
                        tris = tris.saturating_add(ct);
                    }
                    count[i] = Some((inst, tris));
                    continue;
                }
                if on_path[i] {
                    return Err(self.err(format!("node {i}: the node graph has a cycle")));
                }
                on_path[i] = true;
                stack.push((node.clone(), true));
                for c in node.children() {
                    if on_path[c.index()] {
                        return Err(self.err(format!("node {}: the node graph has a cycle", c.index())));
                    }
                    if count[c.index()].is_none() {
                        stack.push((c, false));
                    }
                }
            }
        }
        let (inst, tris) = roots.iter().fold((0u64, 0u64), |(a, b), r| {
            let (i, t) = count[r.index()].unwrap_or((0, 0));
            (a.saturating_add(i), b.saturating_add(t))
        });
        if inst > MAX_INSTANCES {
            return Err(self.err(format!(
                "the node graph expands to {inst} node instances, over the limit of {MAX_INSTANCES}"
            )));
        }
        if tris > MAX_TRIANGLES {
            return Err(self.err(format!(
                "the scene expands to {tris} triangles, over the limit of {MAX_TRIANGLES}"
            )));
        }
        Ok(())
    }

    fn texture_ref(
        &self,
        what: &str,
        texture: gltf::Texture,
        tex_coord: u32,
        transform: (UvTransform, Option<u32>),
        samplers: &[usize],
    ) -> Result<TextureRef> {
        let (transform, override_set) = transform;
        Ok(TextureRef {
            image: texture.source().index(),
            sampler: *samplers
                .get(texture.index())
                .ok_or_else(|| self.err(format!("{what}: texture {} out of range", texture.index())))?,
            tex_coord: override_set.unwrap_or(tex_coord),
            transform,
        })
    }

    /// A texture reference written as a glTF `textureInfo` object inside an extension (the
    /// engine's own, [`TEXMAP_SURFACE_MAPS`]): `index`, optional `texCoord` (default
    /// `default_set`) and `KHR_texture_transform`.
    fn extension_texture(
        &self,
        what: &str,
        info: &gltf::json::Value,
        default_set: u32,
        samplers: &[usize],
        images: &[usize],
    ) -> Result<TextureRef> {
        let index = info
            .get("index")
            .and_then(|i| i.as_u64())
            .ok_or_else(|| self.err(format!("{what}: texture info without an `index`")))?
            as usize;
        let (&image, &sampler) = images
            .get(index)
            .zip(samplers.get(index))
            .ok_or_else(|| self.err(format!("{what}: texture {index} out of range")))?;
        let (transform, override_set) = uv_transform(
            info.get("extensions")
                .and_then(|e| e.get("KHR_texture_transform")),
        );
        let set = info
            .get("texCoord")
            .and_then(|t| t.as_u64())
            .map_or(default_set, |t| t as u32);
        Ok(TextureRef {
            image,
            sampler,
            tex_coord: override_set.unwrap_or(set),
            transform,
        })
    }

    /// The engine extension's maps and factors on `mat` (see [`TEXMAP_SURFACE_MAPS`]).
    fn surface_maps(
        &self,
        what: &str,
        ext: &gltf::json::Value,
        mat: &mut Material,
        samplers: &[usize],
        images: &[usize],
    ) -> Result<()> {
        let factor = |key: &str| -> Result<Option<f32>> {
            match ext.get(key) {
                None => Ok(None),
                Some(v) => match v.as_f64() {
                    Some(x) if x.is_finite() => Ok(Some(x as f32)),
                    _ => Err(self.err(format!(
                        "{what}: {TEXMAP_SURFACE_MAPS}.{key} must be a finite number"
                    ))),
                },
            }
        };
        if let Some(info) = ext.get("heightTexture") {
            mat.height_texture = Some(self.extension_texture(what, info, 0, samplers, images)?);
        }
        if let Some(info) = ext.get("lightMapTexture") {
            mat.light_map = Some(self.extension_texture(what, info, 1, samplers, images)?);
        }
        if let Some(x) = factor("bumpScale")? {
            mat.bump_scale = x;
        }
        if let Some(x) = factor("heightScale")? {
            mat.height_scale = x;
        }
        if let Some(x) = factor("lightMapScale")? {
            if x < 0.0 {
                return Err(self.err(format!("{what}: {TEXMAP_SURFACE_MAPS}.lightMapScale is negative")));
            }
            mat.light_map_scale = x;
        }
        match ext.get("parallax").and_then(|v| v.as_str()) {
            None => {}
            Some(mode) => {
                use super::ParallaxMode as P;
                mat.parallax.mode = match mode {
                    "none" => P::None,
                    "offset" => P::Offset,
                    "limited" => P::Limited,
                    "steep" => P::Steep,
                    "pom" => P::Occlusion,
                    "relief" => P::Relief,
                    other => {
                        return Err(self.err(format!(
                        "{what}: {TEXMAP_SURFACE_MAPS}.parallax `{other}`: expected none, offset, limited, \
                             steep, pom or relief"
                    )))
                    }
                };
            }
        }
        for (key, slot, max) in [
            ("parallaxSteps", &mut mat.parallax.steps, 256.0),
            ("binarySteps", &mut mat.parallax.binary_steps, 16.0),
        ] {
            if let Some(x) = factor(key)? {
                if !(0.0..=max).contains(&x) || x.fract() != 0.0 {
                    return Err(self.err(format!(
                        "{what}: {TEXMAP_SURFACE_MAPS}.{key} must be a whole number in 0..={max}"
                    )));
                }
                *slot = x as u32;
            }
        }
        match ext.get("normalSpace").and_then(|v| v.as_str()) {
            None | Some("tangent") => {}
            Some("object") => mat.normal_space = super::NormalSpace::Object,
            Some(other) => {
                return Err(self.err(format!(
                    "{what}: {TEXMAP_SURFACE_MAPS}.normalSpace `{other}`: expected tangent or object"
                )))
            }
        }
        Ok(())
    }

    fn material(&mut self, m: &gltf::Material, samplers: &[usize], images: &[usize]) -> Result<Material> {
        let what = format!("material {}", m.index().unwrap_or(0));
        let pbr = m.pbr_metallic_roughness();
        let tex = |t: gltf::Texture, set: u32, xf| self.texture_ref(&what, t, set, xf, samplers);
        let base_color_texture = pbr
            .base_color_texture()
            .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
            .transpose()?;
        let normal = m.normal_texture();
        let normal_texture = normal
            .as_ref()
            .map(|n| {
                tex(
                    n.texture(),
                    n.tex_coord(),
                    uv_transform(n.extension_value("KHR_texture_transform")),
                )
            })
            .transpose()?;
        let occ = m.occlusion_texture();
        let occlusion_texture = occ
            .as_ref()
            .map(|o| {
                tex(
                    o.texture(),
                    o.tex_coord(),
                    uv_transform(o.extension_value("KHR_texture_transform")),
                )
            })
            .transpose()?;
        let emissive_texture = m
            .emissive_texture()
            .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
            .transpose()?;
        let mut mat = Material {
            name: m.name().map(str::to_string).unwrap_or(what.clone()),
            base_color: Vec4::from(pbr.base_color_factor()),
            base_color_texture,
            normal_texture,
            normal_scale: normal.as_ref().map(|n| n.scale()).unwrap_or(1.0),
            occlusion_texture,
            occlusion_strength: occ.as_ref().map(|o| o.strength()).unwrap_or(1.0),
            emissive: Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0),
            emissive_texture,
            metallic: pbr.metallic_factor(),
            roughness: pbr.roughness_factor(),
            metallic_roughness_texture: pbr
                .metallic_roughness_texture()
                .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
                .transpose()?,
            specular_factor: 1.0,
            specular_color: Vec3::ONE,
            alpha_mode: match m.alpha_mode() {
                gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                gltf::material::AlphaMode::Mask => AlphaMode::Mask,
                gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            },
            alpha_cutoff: m.alpha_cutoff().unwrap_or(0.5),
            double_sided: m.double_sided(),
            checker: 0.0,
            ..Default::default()
        };
        if let Some(s) = m.specular() {
            mat.specular_factor = s.specular_factor();
            mat.specular_color = Vec3::from(s.specular_color_factor());
            mat.specular_texture = s
                .specular_texture()
                .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
                .transpose()?;
            mat.specular_color_texture = s
                .specular_color_texture()
                .map(|i| tex(i.texture(), i.tex_coord(), info_transform(&i)))
                .transpose()?;
        }
        // KHR_materials_ior: a number ≥ 1, or 0 (F₀ = 1); default 1.5.
        if let Some(ior) = m.ior() {
            if !(ior == 0.0 || (ior >= 1.0 && ior.is_finite())) {
                return Err(self.err(format!(
                    "{what}: KHR_materials_ior ior {ior} is outside the range the specification allows (≥ 1, or 0)"
                )));
            }
            mat.ior = ior;
        }
        mat.unlit = m.unlit();
        if let Some(ext) = m.extensions() {
            mat.ignored_extensions = ext
                .keys()
                .filter(|k| !SUPPORTED_EXTENSIONS.contains(&k.as_str()))
                .cloned()
                .collect();
        }
        if let Some(ext) = m.extension_value(TEXMAP_SURFACE_MAPS) {
            self.surface_maps(&what, ext, &mut mat, samplers, images)?;
        }
        for t in mat.textures_mut().into_iter().flatten() {
            if t.tex_coord > 1 {
                let set = t.tex_coord;
                t.tex_coord = 0;
                self.warnings.push(format!(
                    "{what}: TEXCOORD_{set} is not supported; using TEXCOORD_0"
                ));
            }
        }
        if !mat.base_color.is_finite() || !mat.emissive.is_finite() {
            return Err(self.err(format!("{what}: non-finite colour factor")));
        }
        // The factors' ranges the specification states (emissive before its strength).
        let unit = |x: f32| (0.0..=1.0).contains(&x);
        let checks = [
            ("metallicFactor", unit(pbr.metallic_factor())),
            ("roughnessFactor", unit(pbr.roughness_factor())),
            (
                "baseColorFactor",
                pbr.base_color_factor().iter().all(|&c| unit(c)),
            ),
            ("emissiveFactor", m.emissive_factor().iter().all(|&c| unit(c))),
            ("alphaCutoff", m.alpha_cutoff().is_none_or(|c| c >= 0.0)),
            (
                "emissiveStrength",
                m.emissive_strength().is_none_or(|s| s >= 0.0 && s.is_finite()),
            ),
        ];
        if let Some((field, _)) = checks.iter().find(|(_, ok)| !ok) {
            return Err(self.err(format!(
                "{what}: {field} is outside the range the specification allows"
            )));
        }
        Ok(mat)
    }

    /// Checks that an accessor can be read without leaving its buffer views: its own elements
    /// and, for a sparse accessor, its indices (which must increase strictly and stay below its
    /// count, or the reader would drop values) and values.
    fn check_accessor(&self, what: &str, a: &gltf::Accessor, buffers: &[Vec<u8>]) -> Result<()> {
        let size = a.size();
        let fits = |view: &gltf::buffer::View,
                    offset: usize,
                    count: usize,
                    elem: usize,
                    label: &str|
         -> Result<()> {
            if count == 0 {
                return Ok(());
            }
            let stride = view.stride().unwrap_or(elem);
            let end = (count - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(offset))
                .and_then(|x| x.checked_add(elem));
            if end.is_none_or(|e| e > view.length()) {
                return Err(self.err(format!(
                    "{what}: accessor {}{label} ({count} elements of {elem} bytes, stride {stride}, offset {offset}) overruns buffer view {} ({} bytes)",
                    a.index(),
                    view.index(),
                    view.length()
                )));
            }
            Ok(())
        };
        match (a.view(), a.sparse()) {
            (Some(view), _) => fits(&view, a.offset(), a.count(), size, "")?,
            (None, None) => {
                return Err(self.err(format!("{what}: accessor {} has no buffer view", a.index())));
            }
            // Sparse without a view: zeros, then the sparse values.
            (None, Some(_)) => {}
        }
        let Some(sparse) = a.sparse() else {
            return Ok(());
        };
        let n = sparse.count();
        if n == 0 || n > a.count() {
            return Err(self.err(format!(
                "{what}: accessor {} has {n} sparse values for {} elements (1 to its count)",
                a.index(),
                a.count()
            )));
        }
        let (indices, values) = (sparse.indices(), sparse.values());
        let isz = indices.index_type().size();
        fits(&indices.view(), indices.offset(), n, isz, " sparse indices")?;
        fits(&values.view(), values.offset(), n, size, " sparse values")?;
        let view = indices.view();
        let data = buffers
            .get(view.buffer().index())
            .map(|b| &b[view.offset() + indices.offset()..])
            .unwrap_or(&[]);
        let stride = view.stride().unwrap_or(isz);
        let mut previous: Option<u64> = None;
        for k in 0..n {
            let b = data.get(k * stride..k * stride + isz).unwrap_or(&[0; 4][..isz]);
            let index = match isz {
                1 => u64::from(b[0]),
                2 => u64::from(u16::from_le_bytes([b[0], b[1]])),
                _ => u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            };
            if index >= a.count() as u64 || previous.is_some_and(|p| index <= p) {
                return Err(self.err(format!(
                    "{what}: accessor {} sparse index {k} is {index}: sparse indices must increase strictly and stay below the count ({})",
                    a.index(),
                    a.count()
                )));
            }
            previous = Some(index);
        }
        Ok(())
    }

    /// A glTF mesh's primitives as engine meshes added to `scene`, morphed by `weights`, each with
    /// its material.
    fn mesh_primitives(
        &mut self,
        mesh: &gltf::Mesh,
        buffers: &[Vec<u8>],
        weights: &[f32],
        default_material: usize,
        scene: &mut Scene,
    ) -> Result<Vec<(usize, usize)>> {
        let mut list = Vec::new();
        for p in mesh.primitives() {
            let material = p.material().index().unwrap_or(default_material);
            let normal_mapped = scene.materials[material].normal_texture.is_some();
            if let Some((m, influences)) = self.primitive(mesh, &p, buffers, weights, normal_mapped)? {
                let index = scene.add_mesh(m);
                if let Some(i) = influences {
                    self.influences.insert(index, i);
                }
                list.push((index, material));
            }
        }
        Ok(list)
    }

    fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        p: &gltf::Primitive,
        buffers: &[Vec<u8>],
        weights: &[f32],
        normal_mapped: bool,
    ) -> Result<Option<(Mesh, Option<Vec<features::Influence>>)>> {
        let what = format!("mesh {} primitive {}", mesh.index(), p.index());
        use gltf::mesh::Mode;
        let mode = p.mode();
        if matches!(
            mode,
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
        ) {
            self.warn(format!(
                "{what}: {mode:?} primitives are not drawn (triangles only); skipped"
            ));
            return Ok(None);
        }
        for (_, a) in p.attributes() {
            self.check_accessor(&what, &a, buffers)?;
        }
        if let Some(a) = p.indices() {
            use gltf::accessor::{DataType, Dimensions};
            let unsigned = matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32);
            if !unsigned || a.dimensions() != Dimensions::Scalar || a.normalized() {
                return Err(self.err(format!(
                    "{what}: indices accessor {} is {:?} {:?}; the specification requires unsigned byte, short or int scalars",
                    a.index(),
                    a.data_type(),
                    a.dimensions()
                )));
            }
            self.check_accessor(&what, &a, buffers)?;
        }
        {
            // The accessor types glTF 2.0 allows for each attribute the importer reads (the
            // reader assumes them: any other combination is unreachable inside it).
            use gltf::accessor::{DataType, Dimensions};
            use gltf::Semantic;
            let float =
                |a: &gltf::Accessor, d: Dimensions| a.data_type() == DataType::F32 && a.dimensions() == d;
            let unorm = |a: &gltf::Accessor, d: Dimensions| {
                matches!(a.data_type(), DataType::U8 | DataType::U16) && a.normalized() && a.dimensions() == d
            };
            let rules: [(Semantic, &str, &str); 6] = [
                (Semantic::Positions, "POSITION", "float VEC3"),
                (Semantic::Normals, "NORMAL", "float VEC3"),
                (Semantic::Tangents, "TANGENT", "float VEC4"),
                (
                    Semantic::TexCoords(0),
                    "TEXCOORD_0",
                    "float, normalized unsigned byte or normalized unsigned short VEC2",
                ),
                (
                    Semantic::TexCoords(1),
                    "TEXCOORD_1",
                    "float, normalized unsigned byte or normalized unsigned short VEC2",
                ),
                (
                    Semantic::Colors(0),
                    "COLOR_0",
                    "float, normalized unsigned byte or normalized unsigned short VEC3 or VEC4",
                ),
            ];
            for (semantic, name, allowed) in rules {
                let Some(a) = p.get(&semantic) else {
                    continue;
                };
                let ok = match semantic {
                    Semantic::Positions | Semantic::Normals => float(&a, Dimensions::Vec3),
                    Semantic::Tangents => float(&a, Dimensions::Vec4),
                    Semantic::TexCoords(_) => float(&a, Dimensions::Vec2) || unorm(&a, Dimensions::Vec2),
                    _ => [Dimensions::Vec3, Dimensions::Vec4]
                        .into_iter()
                        .any(|d| float(&a, d) || unorm(&a, d)),
                };
                if !ok {
                    return Err(self.err(format!(
                        "{what}: {name} accessor {} is {:?} {:?}{}; the specification requires {allowed} (KHR_mesh_quantization is not supported)",
                        a.index(),
                        a.data_type(),
                        a.dimensions(),
                        if a.normalized() { " normalized" } else { "" }
                    )));
                }
            }
        }
        let reader = p.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
        let mut positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| self.err(format!("{what}: no POSITION attribute")))?
            .collect();
        let n = positions.len();
        if let Some(i) = positions.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(self.err(format!("{what}: position {i} is not finite")));
        }
        let count_check = |name: &str, len: usize| -> Result<()> {
            if len != n {
                return Err(self.err(format!("{what}: {name} has {len} elements, POSITION has {n}")));
            }
            Ok(())
        };
        let mut normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|i| i.collect());
        if let Some(v) = &normals {
            count_check("NORMAL", v.len())?;
        }
        let uv0: Option<Vec<[f32; 2]>> = reader.read_tex_coords(0).map(|i| i.into_f32().collect());
        if let Some(v) = &uv0 {
            count_check("TEXCOORD_0", v.len())?;
        }
        let uv1: Option<Vec<[f32; 2]>> = reader.read_tex_coords(1).map(|i| i.into_f32().collect());
        if let Some(v) = &uv1 {
            count_check("TEXCOORD_1", v.len())?;
        }
        let mut tangents: Option<Vec<[f32; 4]>> = reader.read_tangents().map(|i| i.collect());
        if let Some(v) = &tangents {
            count_check("TANGENT", v.len())?;
        }
        if weights.iter().any(|&w| w != 0.0) {
            self.apply_morph_targets(
                &what,
                p,
                buffers,
                weights,
                (&mut positions, normals.as_deref_mut(), tangents.as_deref_mut()),
            )?;
            if let Some(i) = positions.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
                return Err(self.err(format!("{what}: morphed position {i} is not finite")));
            }
        }
        let colors: Option<Vec<[f32; 4]>> = reader.read_colors(0).map(|i| i.into_rgba_f32().collect());
        if let Some(v) = &colors {
            count_check("COLOR_0", v.len())?;
        }
        let mut influences = self.influences(&what, p, buffers, n)?;
        let raw: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if let Some(&bad) = raw.iter().find(|&&i| i as usize >= n) {
            return Err(self.err(format!("{what}: index {bad} out of range (vertex count {n})")));
        }
        let mut indices = match mode {
            Mode::TriangleStrip => {
                let mut out = Vec::new();
                for i in 2..raw.len() {
                    if i % 2 == 0 {
                        out.extend([raw[i - 2], raw[i - 1], raw[i]]);
                    } else {
                        out.extend([raw[i - 1], raw[i - 2], raw[i]]);
                    }
                }
                out
            }
            Mode::TriangleFan => {
                let mut out = Vec::new();
                for i in 2..raw.len() {
                    out.extend([raw[i - 1], raw[i], raw[0]]);
                }
                out
            }
            _ => raw,
        };
        if indices.len() % 3 != 0 {
            self.warn(format!(
                "{what}: {} indices is not a multiple of 3; the rest is ignored",
                indices.len()
            ));
            indices.truncate(indices.len() / 3 * 3);
        }
        let finite2 = |v: [f32; 2]| {
            if v.iter().all(|x| x.is_finite()) {
                v
            } else {
                [0.0; 2]
            }
        };
        let mut vertices: Vec<Vertex> = (0..n)
            .map(|i| Vertex {
                position: positions[i],
                normal: normals.as_ref().map(|v| v[i]).unwrap_or([0.0, 1.0, 0.0]),
                uv0: uv0.as_ref().map(|v| finite2(v[i])).unwrap_or([0.0; 2]),
                uv1: uv1.as_ref().map(|v| finite2(v[i])).unwrap_or([0.0; 2]),
                tangent: tangents.as_ref().map(|v| v[i]).unwrap_or([1.0, 0.0, 0.0, 1.0]),
                color: colors.as_ref().map(|v| v[i]).unwrap_or([1.0; 4]),
            })
            .collect();
        // Drop zero-area triangles.
        let before = indices.len() / 3;
        let pos = |i: u32| Vec3::from(vertices[i as usize].position);
        let kept: Vec<u32> = indices
            .chunks_exact(3)
            .filter(|t| {
                (pos(t[1]) - pos(t[0]))
                    .cross(pos(t[2]) - pos(t[0]))
                    .length_squared()
                    > 0.0
            })
            .flatten()
            .copied()
            .collect();
        let dropped = before - kept.len() / 3;
        if dropped > 0 {
            self.warn(format!("{what}: {dropped} zero-area triangle(s) dropped"));
        }
        indices = kept;
        if indices.is_empty() {
            self.warn(format!("{what}: no drawable triangles; skipped"));
            return Ok(None);
        }
        if normals.is_none() {
            // Flat normals: every triangle gets its own three vertices.
            let mut flat = Vec::with_capacity(indices.len());
            for t in indices.chunks_exact(3) {
                let v = [t[0], t[1], t[2]].map(|i| vertices[i as usize]);
                let p = v.map(|v| Vec3::from(v.position));
                let nrm = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Y);
                for mut x in v {
                    x.normal = nrm.to_array();
                    flat.push(x);
                }
            }
            // Each new vertex follows the old one it copies.
            if let Some(inf) = &mut influences {
                *inf = indices.iter().map(|&i| inf[i as usize]).collect();
            }
            indices = (0..flat.len() as u32).collect();
            vertices = flat;
        }
        let mut m = Mesh {
            name: mesh.name().map(str::to_string).unwrap_or_else(|| what.clone()),
            vertices,
            indices,
        };
        if tangents.is_none() && normal_mapped {
            match &mut influences {
                None => {
                    tangent::generate(&mut m, self.options.tangents);
                }
                Some(inf) => {
                    // Generation may split and reorder vertices: each carries its source index in
                    // its colour through it (colours are copied as they are), then gets its
                    // colour and influences back.
                    let colors: Vec<[f32; 4]> = m.vertices.iter().map(|v| v.color).collect();
                    for (i, v) in m.vertices.iter_mut().enumerate() {
                        v.color = [i as f32, 0.0, 0.0, 0.0];
                    }
                    tangent::generate(&mut m, self.options.tangents);
                    let mut moved = Vec::with_capacity(m.vertices.len());
                    for v in &mut m.vertices {
                        let src = (v.color[0] as usize).min(colors.len() - 1);
                        v.color = colors[src];
                        moved.push(inf[src]);
                    }
                    *inf = moved;
                }
            }
        } else if tangents.is_some() {
            for v in &mut m.vertices {
                let t = Vec3::from_slice(&v.tangent[..3]);
                let n = Vec3::from(v.normal).normalize_or(Vec3::Y);
                let t = if t.is_finite() && t.length_squared() > 1e-12 {
                    t.normalize()
                } else {
                    tangent::orthonormal_tangent(n)
                };
                v.tangent = [t.x, t.y, t.z, if v.tangent[3] < 0.0 { -1.0 } else { 1.0 }];
            }
        }
        for v in &mut m.vertices {
            let n = Vec3::from(v.normal);
            v.normal = if n.is_finite() && n.length_squared() > 1e-20 {
                n.normalize()
            } else {
                Vec3::Y
            }
            .to_array();
            if !v.color.iter().all(|c| c.is_finite()) {
                v.color = [1.0; 4];
            }
        }
        Ok(Some((m, influences)))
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

/// `KHR_texture_transform` of a base-colour or emissive texture (parsed by gltf-json itself).
fn info_transform(info: &gltf::texture::Info) -> (UvTransform, Option<u32>) {
    match info.texture_transform() {
        Some(t) => {
            let finite2 = |v: [f32; 2], d: [f32; 2]| if v.iter().all(|x| x.is_finite()) { v } else { d };
            let r = t.rotation();
            (
                UvTransform {
                    offset: finite2(t.offset(), [0.0; 2]),
                    rotation: if r.is_finite() { r } else { 0.0 },
                    scale: finite2(t.scale(), [1.0; 2]),
                },
                t.tex_coord(),
            )
        }
        None => (UvTransform::default(), None),
    }
}

/// What `KHR_lights_punctual` constrains of light `l`: colour components in [0, 1], intensity
/// ≥ 0, range > 0, 0 ≤ inner cone < outer cone ≤ π/2 (all finite).
fn check_light(l: &gltf::khr_lights_punctual::Light) -> std::result::Result<(), String> {
    use gltf::khr_lights_punctual::Kind;
    let what = format!("light {}", l.index());
    let c = l.color();
    if !c.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) {
        return Err(format!("{what}: color {c:?} must lie in [0, 1]"));
    }
    if !(l.intensity().is_finite() && l.intensity() >= 0.0) {
        return Err(format!(
            "{what}: intensity {} must be finite and >= 0",
            l.intensity()
        ));
    }
    if let Some(r) = l.range() {
        if !(r.is_finite() && r > 0.0) {
            return Err(format!("{what}: range {r} must be > 0"));
        }
    }
    if let Kind::Spot {
        inner_cone_angle: inner,
        outer_cone_angle: outer,
    } = l.kind()
    {
        let half_pi = std::f32::consts::FRAC_PI_2;
        if !(inner.is_finite()
            && outer.is_finite()
            && 0.0 <= inner
            && inner < outer
            && outer <= half_pi + 1e-6)
        {
            return Err(format!(
                "{what}: spot cones inner {inner} and outer {outer} must satisfy 0 <= inner < outer <= pi/2"
            ));
        }
    }
    Ok(())
}

fn light(l: &gltf::khr_lights_punctual::Light, world: Mat4) -> Light {
    use gltf::khr_lights_punctual::Kind;
    let color = Vec3::from(l.color()) * l.intensity();
    let position = world.transform_point3(Vec3::ZERO);
    // Lights shine along the node's −Z.
    let forward = world.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
    match l.kind() {
        // KHR_lights_punctual has no shadow flag: every light casts shadows when a shadow
        // technique is on.
        Kind::Directional => Light::Directional {
            direction: -forward,
            color,
            casts_shadows: true,
        },
        Kind::Point => Light::Point {
            position,
            color,
            range: l.range(),
            casts_shadows: true,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => Light::Spot {
            position,
            direction: forward,
            color,
            range: l.range(),
            inner_cone: inner_cone_angle,
            outer_cone: outer_cone_angle,
            casts_shadows: true,
        },
    }
}
