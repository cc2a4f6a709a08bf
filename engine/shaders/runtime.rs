//! Shader modules made at run time: SPIR-V a caller brings ([`ShaderModule::from_spirv`]), GLSL
//! compiled by shaderc's `glslc` ([`compile_glsl`]), and a file watcher for reloading them
//! ([`GlslWatcher`]). The interface is reflected exactly as `build.rs` reflects the built-in
//! modules (the same reflector), so pipelines built from these modules get their descriptor
//! layout, push-constant size and specialisation ids the same way.
//!
//! Modules are interned for the life of the process, like the built-in constants (`&'static`,
//! which is what pipeline descriptions and the pipeline cache key on): the same SPIR-V under the
//! same name is stored once, so reloading an unchanged file costs nothing; each distinct version
//! of a reloaded shader stays resident (a few kilobytes each).
#![forbid(unsafe_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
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
        }));
        map.insert(key, module);
        Ok(module)
    }
}

/// The `glslc` to run: `$GLSLC`, `$VULKAN_SDK/bin/glslc`, or `glslc` on `PATH`.
fn glslc() -> PathBuf {
    if let Some(p) = std::env::var_os("GLSLC") {
        return PathBuf::from(p);
    }
    if let Some(sdk) = std::env::var_os("VULKAN_SDK") {
        let p = PathBuf::from(sdk).join("bin").join("glslc");
        if p.exists() {
            return p;
        }
    }
    PathBuf::from("glslc")
}

/// Compiles the GLSL file `path` (stage from its extension: `.vert`, `.frag`, `.comp`, ...) for
/// Vulkan 1.3 with shaderc's `glslc`, unoptimised so that it keeps the names reflection reads,
/// with `#include` searched next to the file and in `include_dirs`, and `defines` as `-D`
/// macros. Returns the SPIR-V words; a compile error carries glslc's `file:line: message`
/// lines, a missing glslc says how to install it.
pub fn compile_glsl(
    path: &Path,
    include_dirs: &[&Path],
    defines: &[(&str, Option<&str>)],
) -> Result<Vec<u32>> {
    let program = glslc();
    let mut cmd = Command::new(&program);
    cmd.arg("--target-env=vulkan1.3").arg("-Werror").arg("-O0");
    for dir in include_dirs {
        cmd.arg("-I").arg(dir);
    }
    for (k, v) in defines {
        match v {
            Some(v) => cmd.arg(format!("-D{k}={v}")),
            None => cmd.arg(format!("-D{k}")),
        };
    }
    cmd.arg("-o").arg("-").arg(path);
    let out = cmd.output().map_err(|e| {
        Error::Unsupported(format!(
            "cannot run {} to compile {} ({e}): install shaderc's glslc (Debian/Ubuntu: apt-get install glslc) or set GLSLC",
            program.display(),
            path.display()
        ))
    })?;
    if !out.status.success() {
        return Err(Error::Invalid(format!(
            "{}: glslc failed:\n{}",
            path.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    if out.stdout.len() < 20 || out.stdout.len() % 4 != 0 {
        return Err(Error::Invalid(format!(
            "{}: glslc wrote {} bytes, not a SPIR-V module",
            path.display(),
            out.stdout.len()
        )));
    }
    Ok(out
        .stdout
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
