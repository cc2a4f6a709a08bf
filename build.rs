//! Compiles every GLSL stage under `shaders/` to SPIR-V (Vulkan 1.3) in `OUT_DIR` and generates
//! `shaders.rs`, one `ShaderModule` constant per module with its reflected interface, and
//! `config.rs`, the constants of `shaders/include/config.glsl`.
//!
//! - Stages are picked by extension: `.vert .frag .comp .geom .tesc .tese`. `shaders/include/` holds
//!   `#include` files only.
//! - Variants: a line `// @variant NAME DEFINE[=VALUE] ...` in a shader declares a variant compiled
//!   with those macro definitions; its constant is `<FILE>_<STAGE>_<NAME>`. A shader that declares
//!   variants also gets its plain module (no extra defines).
//! - Warnings are errors. Release builds optimise for performance; debug builds keep debug info.
//! - Errors are printed as `shaders/<file>:<line>: <message>` and fail the build.
//! - Reflection (`build/reflect.rs`): bindings, push-constant block, specialisation constants and
//!   struct layouts of each module. The optimiser strips `OpName`, so release builds reflect an
//!   unoptimised compile of the same source and defines; only the optimised one is shipped.
//! - `config.glsl`: each `#define NAME VALUE` (an unsigned integer) becomes a Rust constant, `usize`
//!   for `MAX_*` and `*_SLOTS` (counts, array lengths) and `u32` otherwise (values the GPU compares against); the
//!   comment lines above a define become its documentation.
//!
//! - The compiler is shaderc's `glslc`, run as a process (found as `$GLSLC`, on `PATH`, or in
//!   `$VULKAN_SDK/bin`). The build script links no C++ library, so a crate that depends on this one
//!   by path or git builds with no configuration of its own; a missing `glslc` is a build error
//!   naming the package. Modules compile in parallel, one process each.

#[path = "build/glslc.rs"]
mod glslc;
#[path = "build/reflect.rs"]
mod reflect;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The stages, by file extension (glslc's own stage names).
const STAGES: &[&str] = &["vert", "frag", "comp", "geom", "tesc", "tese"];

struct Variant {
    name: String,
    defines: Vec<(String, Option<String>)>,
}

/// One compiled module and its reflection.
struct Compiled {
    konst: String,
    module: String,
    rel: String,
    variant: String,
    /// The variant's macro names (`SHADOWS`, `TEXTURED`), as its `@variant` line lists them.
    defines: Vec<String>,
    /// `<FILE>_<STAGE>`: the constant of the file's plain module, which its variants share.
    group: String,
    file: String,
    reflection: reflect::Module,
}

fn main() {
    println!("cargo:rerun-if-changed=shaders");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR is set by cargo"));
    let release = std::env::var("PROFILE").map(|p| p == "release").unwrap_or(false);

    let mut files = Vec::new();
    collect(Path::new("shaders"), &mut files);
    files.sort();

    println!("cargo:rerun-if-env-changed=GLSLC");
    println!("cargo:rerun-if-env-changed=VULKAN_SDK");
    let Some(glslc) = glslc::locate() else {
        let message = format!(
            "texmap's build script compiles shaders/ with glslc: {}",
            glslc::MISSING
        );
        println!("cargo:warning={message}");
        eprintln!("error: {message}");
        std::process::exit(1);
    };
    let mut errors = Vec::new();
    let mut compiled = Vec::new();
    let mut jobs = Vec::new();

    match config(Path::new("shaders/include/config.glsl")) {
        Ok(rust) => std::fs::write(out_dir.join("config.rs"), rust).expect("write config.rs"),
        Err(e) => errors.extend(e),
    }

    for path in &files {
        let rel = path.to_string_lossy().replace('\\', "/");
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !STAGES.contains(&ext) {
            continue;
        }
        let source = match std::fs::read_to_string(path) {
            Ok(s) => s,
            Err(e) => {
                errors.push(format!("{rel}: cannot read: {e}"));
                continue;
            }
        };
        let mut variants = vec![Variant {
            name: String::new(),
            defines: Vec::new(),
        }];
        for (n, line) in source.lines().enumerate() {
            if let Some(rest) = line.trim().strip_prefix("// @variant ") {
                let mut words = rest.split_whitespace();
                let Some(name) = words.next() else {
                    errors.push(format!("{rel}:{}: @variant needs a name", n + 1));
                    continue;
                };
                let defines = words
                    .map(|w| match w.split_once('=') {
                        Some((k, v)) => (k.to_string(), Some(v.to_string())),
                        None => (w.to_string(), None),
                    })
                    .collect();
                variants.push(Variant {
                    name: name.to_string(),
                    defines,
                });
            }
        }
        // A key finds a variant by its set of defines: two variants with one set are an error.
        for (i, a) in variants.iter().enumerate() {
            fn set(v: &Variant) -> Vec<&str> {
                let mut k: Vec<&str> = v.defines.iter().map(|(k, _)| k.as_str()).collect();
                k.sort_unstable();
                k
            }
            if let Some(b) = variants[..i].iter().find(|b| set(b) == set(a)) {
                let name = |v: &Variant| {
                    if v.name.is_empty() {
                        "the plain module".to_string()
                    } else {
                        format!("`{}`", v.name)
                    }
                };
                errors.push(format!(
                    "{rel}: @variant {} has the same defines as {}",
                    name(a),
                    name(b)
                ));
            }
        }
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("shader")
            .to_string();
        for variant in variants {
            jobs.push(ModuleJob {
                path: path.clone(),
                rel: rel.clone(),
                ext: ext.to_string(),
                stem: stem.clone(),
                variant,
            });
        }
    }

    // One glslc process per compile, as many at once as there are cores; results keep job order.
    let results: Vec<ModuleResult> = {
        let next = std::sync::atomic::AtomicUsize::new(0);
        let slots: Vec<std::sync::Mutex<Option<ModuleResult>>> =
            jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
        let threads = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2)
            .min(jobs.len().max(1));
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let result = build_module(&glslc, job, &out_dir, release);
                    *slots[i].lock().expect("no compile thread panics") = Some(result);
                });
            }
        });
        slots
            .into_iter()
            .map(|s| {
                s.into_inner()
                    .expect("no compile thread panics")
                    .expect("every job ran")
            })
            .collect()
    };
    for result in results {
        match result {
            Ok(c) => compiled.push(c),
            Err(e) => errors.extend(e),
        }
    }

    if !errors.is_empty() {
        for e in &errors {
            eprintln!("{e}");
            println!("cargo:warning={e}");
        }
        eprintln!("shader compilation failed: {} error(s)", errors.len());
        std::process::exit(1);
    }

    std::fs::write(out_dir.join("shaders.rs"), generate(&compiled)).expect("write shaders.rs");
}

/// A compiled module, or its error lines.
type ModuleResult = Result<Compiled, Vec<String>>;

/// One variant of one stage file, to compile.
struct ModuleJob {
    path: PathBuf,
    rel: String,
    ext: String,
    stem: String,
    variant: Variant,
}

/// Compiles one module (and, in release builds, its unoptimised twin for reflection), writes its
/// SPIR-V into `OUT_DIR` and reflects it; errors as `shaders/<file>:<line>: <message>` lines.
fn build_module(glslc: &glslc::Glslc, job: &ModuleJob, out_dir: &Path, release: bool) -> ModuleResult {
    let ModuleJob {
        path,
        rel,
        ext,
        stem,
        variant,
    } = job;
    let tag = if variant.name.is_empty() {
        String::new()
    } else {
        format!(" [variant {}]", variant.name)
    };
    let compile = |optimise: bool, debug_info: bool| {
        let job = glslc::Job {
            source: path,
            stage: Some(ext),
            defines: &variant.defines,
            optimise,
            debug_info,
            include_dirs: &[Path::new("shaders/include")],
        };
        glslc.compile(&job)
    };
    let artifact = compile(release, !release).map_err(|e| {
        e.lines()
            .map(str::trim)
            // Drop glslc's summary line, keep `shaders/<file>:<line>: <message>`.
            .filter(|line| !line.is_empty() && !line.ends_with("generated."))
            .map(|line| format!("{line}{tag}"))
            .collect::<Vec<_>>()
    })?;
    // The optimised module has no names left to reflect: reflect an unoptimised compile of the
    // same source and defines (same interface), ship the optimised one.
    let reflected = if release {
        match compile(false, false) {
            Ok(a) => reflect::reflect(&a),
            Err(e) => Err(format!("unoptimised compile for reflection failed: {e}")),
        }
    } else {
        reflect::reflect(&artifact)
    };
    let reflection = reflected.map_err(|e| vec![format!("{rel}: reflection: {e}{tag}")])?;
    let mut module = format!("{stem}_{ext}");
    if !variant.name.is_empty() {
        module.push('_');
        module.push_str(&variant.name);
    }
    let file = format!("{module}.spv");
    std::fs::write(out_dir.join(&file), &artifact)
        .map_err(|e| vec![format!("{rel}: cannot write {file} into OUT_DIR: {e}")])?;
    Ok(Compiled {
        konst: module.to_uppercase().replace(['-', '.'], "_"),
        module,
        rel: rel.clone(),
        variant: variant.name.clone(),
        defines: variant.defines.iter().map(|(k, _)| k.clone()).collect(),
        group: format!("{stem}_{ext}").to_uppercase().replace(['-', '.'], "_"),
        file,
        reflection,
    })
}

/// `shaders.rs`: the distinct struct layouts as private constants, one `ShaderModule` per module,
/// `STRUCTS` (the layouts that are the same in every module using them) and `ALL`.
fn generate(compiled: &[Compiled]) -> String {
    let mut out = String::from("// Generated by build.rs from shaders/. Do not edit.\n");
    // Distinct layouts over all modules; a module refers to them by index.
    let mut layouts: Vec<&reflect::Struct> = Vec::new();
    let mut per_module: Vec<Vec<usize>> = Vec::new();
    for c in compiled {
        let mut mine: Vec<usize> = Vec::new();
        for s in &c.reflection.structs {
            let i = match layouts.iter().position(|l| *l == s) {
                Some(i) => i,
                None => {
                    layouts.push(s);
                    layouts.len() - 1
                }
            };
            if !mine.contains(&i) {
                mine.push(i);
            }
        }
        // One name with two layouts in one module (a struct in both std140 and std430 blocks):
        // a lookup by name would be ambiguous, so neither is listed.
        let ambiguous: Vec<&str> = mine
            .iter()
            .map(|&i| layouts[i].name.as_str())
            .filter(|n| mine.iter().filter(|&&j| layouts[j].name == *n).count() > 1)
            .collect();
        let ambiguous: Vec<String> = ambiguous.into_iter().map(String::from).collect();
        mine.retain(|&i| !ambiguous.contains(&layouts[i].name));
        per_module.push(mine);
    }
    for (i, l) in layouts.iter().enumerate() {
        let _ = writeln!(out, "/// `{}`, one of its layouts.", l.name);
        let _ = writeln!(out, "const STRUCT_{i}: ReflectedStruct = {};", rust_struct(l));
    }
    for (c, mine) in compiled.iter().zip(&per_module) {
        let r = &c.reflection;
        let bindings: Vec<String> = r
            .bindings
            .iter()
            .map(|b| {
                format!(
                    "\n        ReflectedBinding {{ set: {}, binding: {}, kind: DescriptorKind::{:?}, count: {}, name: {:?}, type_name: {:?} }},",
                    b.set, b.binding, b.kind, b.count, b.name, b.type_name
                )
            })
            .collect();
        let spec: Vec<String> = r
            .spec_constants
            .iter()
            .map(|s| {
                let ty = match s.ty {
                    reflect::Scalar::Bool => "SpecType::Bool".to_string(),
                    reflect::Scalar::Int { width, signed: true } => {
                        format!("SpecType::Int {{ bits: {width} }}")
                    }
                    reflect::Scalar::Int { width, signed: false } => {
                        format!("SpecType::Uint {{ bits: {width} }}")
                    }
                    reflect::Scalar::Float { width } => format!("SpecType::Float {{ bits: {width} }}"),
                };
                format!(
                    "\n        ReflectedSpecConstant {{ name: {:?}, id: {}, ty: {ty}, default: {:#x} }},",
                    s.name, s.id, s.default
                )
            })
            .collect();
        let structs: Vec<String> = mine.iter().map(|i| format!("STRUCT_{i}")).collect();
        let (push_block, push_size) = match &r.push {
            Some(p) => (format!("Some({:?})", p.type_name), p.size),
            None => ("None".to_string(), 0),
        };
        let variant = if c.variant.is_empty() {
            String::new()
        } else {
            format!(", variant `{}`", c.variant)
        };
        let _ = writeln!(out, "/// `{}`{variant}", c.rel);
        let _ = writeln!(
            out,
            "pub const {}: ShaderModule = ShaderModule {{\n    name: {:?},\n    source: {:?},\n    spirv: include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{}\")),\n    bindings: &[{}\n    ],\n    push_constant_block: {push_block},\n    push_constant_size: {push_size},\n    spec_constants: &[{}\n    ],\n    structs: &[{}],\n    input_locations: &{:?},\n    variant: {:?},\n    defines: &{:?},\n}};",
            c.konst,
            c.module,
            c.rel,
            c.file,
            bindings.concat(),
            spec.concat(),
            structs.join(", "),
            r.input_locations,
            c.variant,
            c.defines,
        );
    }
    // A name is global when every module that has it has the same layout.
    let mut global: Vec<usize> = Vec::new();
    for mine in &per_module {
        for &i in mine {
            let unique = per_module
                .iter()
                .flatten()
                .all(|&j| layouts[j].name != layouts[i].name || j == i);
            if unique && !global.contains(&i) {
                global.push(i);
            }
        }
    }
    global.sort_by(|&a, &b| layouts[a].name.cmp(&layouts[b].name));
    let _ = writeln!(
        out,
        "/// The struct layouts that are the same in every module that has them (by name, e.g.\n/// `FrameUniforms`); look one up with [`struct_layout`]."
    );
    let global: Vec<String> = global.iter().map(|i| format!("STRUCT_{i}")).collect();
    let _ = writeln!(
        out,
        "pub const STRUCTS: &[ReflectedStruct] = &[{}];",
        global.join(", ")
    );
    let _ = writeln!(
        out,
        "/// Every compiled module, for tools that list or validate them."
    );
    let all: Vec<&str> = compiled.iter().map(|c| c.konst.as_str()).collect();
    let _ = writeln!(out, "pub const ALL: &[ShaderModule] = &[{}];", all.join(", "));
    // Each file with variants: its modules, plain first, for `variant` lookups by key and for
    // checks that must cover every variant.
    let mut groups: Vec<&str> = compiled.iter().map(|c| c.group.as_str()).collect();
    groups.dedup();
    for g in groups {
        let members: Vec<&Compiled> = compiled.iter().filter(|c| c.group == g).collect();
        if members.len() < 2 {
            continue;
        }
        let _ = writeln!(
            out,
            "/// `{}` and its variants (plain first): look one up by its defines with [`variant`].",
            members[0].rel
        );
        let list: Vec<String> = members.iter().map(|c| format!("&{}", c.konst)).collect();
        let _ = writeln!(
            out,
            "pub const {g}_VARIANTS: &[&ShaderModule] = &[{}];",
            list.join(", ")
        );
    }
    out
}

fn rust_struct(s: &reflect::Struct) -> String {
    let members: Vec<String> = s
        .members
        .iter()
        .map(|m| {
            let array = match m.array {
                Some((count, stride)) => format!("Some(ReflectedArray {{ count: {count}, stride: {stride} }})"),
                None => "None".to_string(),
            };
            let struct_name = match &m.struct_name {
                Some(n) => format!("Some({n:?})"),
                None => "None".to_string(),
            };
            format!(
                "\n        ReflectedMember {{ name: {:?}, offset: {}, size: {}, ty: {:?}, array: {array}, struct_name: {struct_name} }},",
                m.name, m.offset, m.size, m.ty
            )
        })
        .collect();
    format!(
        "ReflectedStruct {{\n    name: {:?},\n    size: {},\n    members: &[{}\n    ],\n}}",
        s.name,
        s.size,
        members.concat()
    )
}

/// `config.rs` from `config.glsl`: `#define NAME VALUE` lines with an unsigned integer value
/// become constants documented by the comment lines just above them; defines without a value
/// (include guards) and other preprocessor lines are skipped.
fn config(path: &Path) -> Result<String, Vec<String>> {
    let rel = path.to_string_lossy().replace('\\', "/");
    let text = std::fs::read_to_string(path).map_err(|e| vec![format!("{rel}: cannot read: {e}")])?;
    let mut out = String::from("// Generated by build.rs from shaders/include/config.glsl. Do not edit.\n");
    let mut errors = Vec::new();
    let mut doc: Vec<String> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(c) = line.strip_prefix("//") {
            doc.push(c.trim().to_string());
            continue;
        }
        let Some(rest) = line.strip_prefix("#define") else {
            // Blank lines and other directives end a comment block without documenting anything.
            doc.clear();
            continue;
        };
        let rest = rest.split("//").next().unwrap_or("").trim();
        let mut words = rest.split_whitespace();
        let (Some(name), value) = (words.next(), words.collect::<Vec<_>>().join(" ")) else {
            errors.push(format!("{rel}:{}: #define without a name", n + 1));
            continue;
        };
        if value.is_empty() {
            doc.clear();
            continue;
        }
        let digits = value.trim_end_matches(['u', 'U']);
        let parsed = match digits.strip_prefix("0x").or_else(|| digits.strip_prefix("0X")) {
            Some(hex) => u32::from_str_radix(hex, 16),
            None => digits.parse::<u32>(),
        };
        let Ok(v) = parsed else {
            errors.push(format!(
                "{rel}:{}: `{name}`: `{value}` is not an unsigned integer literal (build.rs generates Rust constants only from those)",
                n + 1
            ));
            doc.clear();
            continue;
        };
        if names.iter().any(|m| m == name) {
            errors.push(format!("{rel}:{}: `{name}` defined twice", n + 1));
        }
        names.push(name.to_string());
        if doc.is_empty() {
            doc.push(format!("`{name}` of `shaders/include/config.glsl`."));
        }
        for d in doc.drain(..) {
            let _ = writeln!(out, "/// {d}");
        }
        let ty = if name.starts_with("MAX_") || name.ends_with("_SLOTS") {
            "usize"
        } else {
            "u32"
        };
        let _ = writeln!(out, "pub const {name}: {ty} = {v};");
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            if path.file_name().and_then(|n| n.to_str()) != Some("include") {
                collect(&path, out);
            }
        } else {
            out.push(path);
        }
    }
}
