//! Shader modules made at run time: SPIR-V a caller brings ([`ShaderModule::from_spirv`]), GLSL
//! compiled by shaderc's `glslc` ([`compile_glsl`]), and a file watcher for reloading them
//! ([`GlslWatcher`]). The interface is reflected exactly as `build.rs` reflects the built-in
//! modules (the same reflector), so pipelines built from these modules get their descriptor
//! layout, push-constant size and specialisation ids the same way.
//!
//! Hot reload of the engine's own shaders: [`ShaderReloader`] watches `shaders/` in the source
//! tree the crate was built from, recompiles every built-in module when a file changes, and
//! registers the results as replacements; pipelines requested afterwards are built from them
//! (the pipeline cache keys on the replacement), so re-creating a renderer picks them up.
//!
//! Modules are interned for the life of the process, like the built-in constants (`&'static`,
//! which is what pipeline descriptions and the pipeline cache key on): the same SPIR-V under the
//! same name is stored once, so reloading an unchanged file costs nothing; each distinct version
//! of a reloaded shader stays resident (a few kilobytes each).
#![forbid(unsafe_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::SystemTime;

use super::{
    DescriptorKind, ReflectedArray, ReflectedBinding, ReflectedMember, ReflectedSpecConstant,
    ReflectedStruct, ShaderModule, SpecType,
};
use crate::error::{Error, Result};

#[path = "../../build/reflect.rs"]
#[allow(dead_code)]
mod reflect;

fn leak_str(s: &str) -> &'static str {
    Box::leak(s.to_owned().into_boxed_str())
}

fn leak<T>(v: Vec<T>) -> &'static [T] {
    Box::leak(v.into_boxed_slice())
}

fn kind(k: reflect::Kind) -> DescriptorKind {
    use reflect::Kind as K;
    match k {
        K::UniformBuffer => DescriptorKind::UniformBuffer,
        K::StorageBuffer => DescriptorKind::StorageBuffer,
        K::CombinedImageSampler => DescriptorKind::CombinedImageSampler,
        K::SampledImage => DescriptorKind::SampledImage,
        K::StorageImage => DescriptorKind::StorageImage,
        K::Sampler => DescriptorKind::Sampler,
        K::UniformTexelBuffer => DescriptorKind::UniformTexelBuffer,
        K::StorageTexelBuffer => DescriptorKind::StorageTexelBuffer,
        K::InputAttachment => DescriptorKind::InputAttachment,
        K::AccelerationStructure => DescriptorKind::AccelerationStructure,
    }
}

type Interned = HashMap<(String, Vec<u8>), &'static ShaderModule>;

fn interned() -> &'static Mutex<Interned> {
    static MODULES: OnceLock<Mutex<Interned>> = OnceLock::new();
    MODULES.get_or_init(|| Mutex::new(HashMap::new()))
}

impl ShaderModule {
    /// A module from SPIR-V words made elsewhere (an offline compiler, [`compile_glsl`], another
    /// tool), with its interface reflected. `name` names it in pipelines and errors. The module
    /// must keep its debug names (`OpName`: compile without stripping, e.g. glslc `-O0` or
    /// without `-O`), since bindings and blocks are reflected by name; an optimised module
    /// reflects with empty names.
    pub fn from_spirv(name: &str, words: Vec<u32>) -> Result<&'static ShaderModule> {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let key = (name.to_string(), bytes);
        let mut map = interned().lock().unwrap_or_else(|p| p.into_inner());
        if let Some(m) = map.get(&key) {
            return Ok(m);
        }
        let r = reflect::reflect(&key.1).map_err(|e| Error::Invalid(format!("shader {name}: {e}")))?;
        let bindings = r
            .bindings
            .iter()
            .map(|b| ReflectedBinding {
                set: b.set,
                binding: b.binding,
                kind: kind(b.kind),
                count: b.count,
                name: leak_str(&b.name),
                type_name: leak_str(&b.type_name),
            })
            .collect();
        let spec_constants = r
            .spec_constants
            .iter()
            .map(|s| ReflectedSpecConstant {
                name: leak_str(&s.name),
                id: s.id,
                ty: match s.ty {
                    reflect::Scalar::Bool => SpecType::Bool,
                    reflect::Scalar::Int { width, signed: true } => SpecType::Int { bits: width },
                    reflect::Scalar::Int { width, signed: false } => SpecType::Uint { bits: width },
                    reflect::Scalar::Float { width } => SpecType::Float { bits: width },
                },
                default: s.default,
            })
            .collect();
        let structs = r
            .structs
            .iter()
            .map(|s| ReflectedStruct {
                name: leak_str(&s.name),
                size: s.size,
                members: leak(
                    s.members
                        .iter()
                        .map(|m| ReflectedMember {
                            name: leak_str(&m.name),
                            offset: m.offset,
                            size: m.size,
                            ty: leak_str(&m.ty),
                            array: m.array.map(|(count, stride)| ReflectedArray { count, stride }),
                            struct_name: m.struct_name.as_deref().map(leak_str),
                        })
                        .collect(),
                ),
            })
            .collect();
        let module: &'static ShaderModule = Box::leak(Box::new(ShaderModule {
            name: leak_str(name),
            source: leak_str(name),
            spirv: leak(key.1.clone()),
            bindings: leak(bindings),
            push_constant_block: r.push.as_ref().map(|p| leak_str(&p.type_name)),
            push_constant_size: r.push.as_ref().map_or(0, |p| p.size),
            spec_constants: leak(spec_constants),
            structs: leak(structs),
            input_locations: leak(r.input_locations.clone()),
            variant: "",
            defines: &[],
        }));
        map.insert(key, module);
        Ok(module)
    }
}

#[path = "../../build/glslc.rs"]
mod glslc;

/// Compiles the GLSL file `path` (stage from its extension: `.vert`, `.frag`, `.comp`, ...) for
/// Vulkan 1.3 with shaderc's `glslc` (found as the build script finds it), unoptimised so that it
/// keeps the names reflection reads, with `#include` searched next to the file and in
/// `include_dirs`, and `defines` as `-D` macros. Returns the SPIR-V words; a compile error carries
/// glslc's `file:line: message` lines, a missing glslc says how to install it.
pub fn compile_glsl(
    path: &Path,
    include_dirs: &[&Path],
    defines: &[(&str, Option<&str>)],
) -> Result<Vec<u32>> {
    let compiler = glslc::locate().ok_or_else(|| {
        Error::Unsupported(format!("cannot compile {}: {}", path.display(), glslc::MISSING))
    })?;
    let defines: Vec<(String, Option<String>)> = defines
        .iter()
        .map(|(k, v)| (k.to_string(), v.map(str::to_string)))
        .collect();
    let job = glslc::Job {
        source: path,
        stage: None,
        defines: &defines,
        optimise: false,
        debug_info: false,
        include_dirs,
    };
    let bytes = compiler
        .compile(&job)
        .map_err(|e| Error::Invalid(format!("{}: glslc failed:\n{}", path.display(), e.trim())))?;
    Ok(bytes
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// A GLSL file compiled into a module and recompiled when it changes on disk (hot reload).
#[derive(Debug)]
pub struct GlslWatcher {
    path: PathBuf,
    include_dirs: Vec<PathBuf>,
    modified: Option<SystemTime>,
    module: &'static ShaderModule,
}

impl GlslWatcher {
    /// Compiles `path` once (an error if that fails) and watches it.
    pub fn new(path: impl Into<PathBuf>, include_dirs: &[&Path]) -> Result<GlslWatcher> {
        let path = path.into();
        let modified = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
        let module = Self::build(&path, include_dirs)?;
        Ok(GlslWatcher {
            path,
            include_dirs: include_dirs.iter().map(|p| p.to_path_buf()).collect(),
            modified,
            module,
        })
    }

    fn build(path: &Path, include_dirs: &[&Path]) -> Result<&'static ShaderModule> {
        let words = compile_glsl(path, include_dirs, &[])?;
        ShaderModule::from_spirv(&path.display().to_string(), words)
    }

    /// The current module (the last one that compiled).
    pub fn module(&self) -> &'static ShaderModule {
        self.module
    }

    /// Recompiles when the file's modification time changed: `Ok(true)` when a new module is in
    /// place, `Ok(false)` when nothing changed, an error (the old module stays) when the new
    /// source does not compile.
    pub fn poll(&mut self) -> Result<bool> {
        let modified = std::fs::metadata(&self.path).and_then(|m| m.modified()).ok();
        if modified == self.modified {
            return Ok(false);
        }
        self.modified = modified;
        let dirs: Vec<&Path> = self.include_dirs.iter().map(PathBuf::as_path).collect();
        let module = Self::build(&self.path, &dirs)?;
        let changed = !std::ptr::eq(module, self.module);
        self.module = module;
        Ok(changed)
    }
}

type Replacements = HashMap<&'static str, &'static ShaderModule>;

fn replacements() -> &'static Mutex<Replacements> {
    static MAP: OnceLock<Mutex<Replacements>> = OnceLock::new();
    MAP.get_or_init(|| Mutex::new(HashMap::new()))
}

static ANY_REPLACEMENT: AtomicBool = AtomicBool::new(false);

/// Whether any built-in module has a replacement (the pipeline cache's fast path).
pub fn has_replacements() -> bool {
    ANY_REPLACEMENT.load(Ordering::Relaxed)
}

/// Replaces the built-in module called `name` (e.g. `forward_frag_shadow`) by `module` for every
/// pipeline requested from now on.
pub fn replace_builtin(name: &'static str, module: &'static ShaderModule) {
    replacements()
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .insert(name, module);
    ANY_REPLACEMENT.store(true, Ordering::Relaxed);
}

/// The module to build with: `m`'s replacement when it is a replaced built-in, else `m`.
pub fn resolve(m: &ShaderModule) -> &ShaderModule {
    if !has_replacements() {
        return m;
    }
    let map = replacements().lock().unwrap_or_else(|p| p.into_inner());
    match map.get(m.name) {
        // Only the built-in itself is replaced, not a run-time module that shares its name.
        // (Compared by content: a constant's data need not have one address.)
        Some(r) if super::ALL.iter().any(|b| b.name == m.name && b.spirv == m.spirv) => r,
        _ => m,
    }
}

/// The folder the crate was built from (its `shaders/` are the built-in modules' sources).
pub const SOURCE_ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Watches the built-in shaders' sources and recompiles them all when any file under `shaders/`
/// changes (includes are shared, so one edit can touch every module).
#[derive(Debug)]
pub struct ShaderReloader {
    root: PathBuf,
    stamp: Option<SystemTime>,
}

fn newest(dir: &Path) -> Option<SystemTime> {
    let mut best = None;
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let p = e.path();
        let t = if p.is_dir() {
            newest(&p)
        } else {
            e.metadata().and_then(|m| m.modified()).ok()
        };
        best = best.max(t);
    }
    best
}

/// The macro definitions of variant `variant` of `source` (its `// @variant NAME DEFINE...`
/// line, as `build.rs` reads it; none for the plain module).
fn variant_defines(source: &str, variant: &str) -> Vec<(String, Option<String>)> {
    if variant.is_empty() {
        return Vec::new();
    }
    for line in source.lines() {
        let Some(rest) = line.trim().strip_prefix("// @variant ") else {
            continue;
        };
        let mut words = rest.split_whitespace();
        if words.next() != Some(variant) {
            continue;
        }
        return words
            .map(|w| match w.split_once('=') {
                Some((k, v)) => (k.to_string(), Some(v.to_string())),
                None => (w.to_string(), None),
            })
            .collect();
    }
    Vec::new()
}

impl ShaderReloader {
    /// Watches `root/shaders` (`root`: [`SOURCE_ROOT`] for the tree this binary was built from);
    /// an error when that folder is not there (an installed binary without its sources).
    pub fn new(root: impl Into<PathBuf>) -> Result<ShaderReloader> {
        let root = root.into();
        let dir = root.join("shaders");
        if !dir.is_dir() {
            return Err(Error::Invalid(format!(
                "hot reload: {} is not a folder (the engine's shader sources are needed)",
                dir.display()
            )));
        }
        Ok(ShaderReloader {
            stamp: newest(&dir),
            root,
        })
    }

    /// When a file changed since the last call: recompiles every built-in module and replaces
    /// them (`Ok(true)`: re-create renderers to use them). A compile error leaves every module
    /// as it was and is returned with glslc's messages.
    pub fn poll(&mut self) -> Result<bool> {
        let stamp = newest(&self.root.join("shaders"));
        if stamp == self.stamp {
            return Ok(false);
        }
        self.stamp = stamp;
        let include = self.root.join("shaders/include");
        let mut done = Vec::new();
        for m in super::ALL {
            let path = self.root.join(m.source);
            let source = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
            let stem_ext = Path::new(m.source)
                .file_name()
                .and_then(|f| f.to_str())
                .unwrap_or("")
                .replace('.', "_");
            let variant = m
                .name
                .strip_prefix(&stem_ext)
                .unwrap_or("")
                .trim_start_matches('_');
            let defines = variant_defines(&source, variant);
            let defs: Vec<(&str, Option<&str>)> =
                defines.iter().map(|(k, v)| (k.as_str(), v.as_deref())).collect();
            let words = compile_glsl(&path, &[include.as_path()], &defs)?;
            done.push((m.name, ShaderModule::from_spirv(m.name, words)?));
        }
        for (name, module) in done {
            replace_builtin(name, module);
        }
        Ok(true)
    }
}
