//! shaderc's `glslc`, driven as a process by `build.rs`.
//!
//! Running the compiler instead of linking `libshaderc` keeps the build script free of C++ link
//! recipes: Debian's `libshaderc.so` is under-linked and its `libshaderc_combined.a` holds only
//! shaderc itself, so linking needs a per-distribution archive list that Cargo reads only from the
//! invoking workspace's `.cargo/config.toml`, never for a dependent crate. `glslc` is the same
//! library behind a stable command line, shipped by Debian/Ubuntu (`glslc`), Fedora (`glslc` in
//! `shaderc`), Arch (`shaderc`) and the LunarG Vulkan SDK on every platform.
//!
//! The engine includes this file too, for its run-time compiles (`shaders::runtime`).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The located compiler.
pub struct Glslc {
    program: PathBuf,
}

/// One compile: a stage file with its macro definitions.
pub struct Job<'a> {
    pub source: &'a Path,
    /// glslc's stage name, which is also the file extension: `vert`, `frag`, `comp`, ...; None
    /// lets glslc take it from the extension.
    pub stage: Option<&'a str>,
    pub defines: &'a [(String, Option<String>)],
    pub optimise: bool,
    pub debug_info: bool,
    pub include_dirs: &'a [&'a Path],
}

/// The first `glslc` that runs among `$GLSLC`, `$VULKAN_SDK/bin/glslc` and `glslc` on `PATH`.
pub fn locate() -> Option<Glslc> {
    let exe = if cfg!(windows) { "glslc.exe" } else { "glslc" };
    let mut candidates = Vec::new();
    if let Some(p) = std::env::var_os("GLSLC") {
        candidates.push(PathBuf::from(p));
    }
    if let Some(sdk) = std::env::var_os("VULKAN_SDK") {
        candidates.push(PathBuf::from(sdk).join("bin").join(exe));
    }
    candidates.push(PathBuf::from(exe));
    candidates.into_iter().find_map(|program| {
        let out = Command::new(&program).arg("--version").output().ok()?;
        out.status.success().then_some(Glslc { program })
    })
}

/// What to do without glslc: the packages that have it.
pub const MISSING: &str =
    "shaderc's `glslc` was not found (tried $GLSLC, $VULKAN_SDK/bin and PATH). Install it: \
                           Debian/Ubuntu `apt-get install glslc`, Fedora `dnf install glslc`, Arch \
                           `pacman -S shaderc`, or the LunarG Vulkan SDK; or set GLSLC to its path.";

impl Glslc {
    /// Compiles `job` for Vulkan 1.3 with warnings as errors; returns the SPIR-V bytes, or glslc's
    /// diagnostics (`file:line: error: ...` lines).
    pub fn compile(&self, job: &Job) -> Result<Vec<u8>, String> {
        let mut cmd = Command::new(&self.program);
        cmd.arg("--target-env=vulkan1.3")
            .arg("-Werror")
            .arg(if job.optimise { "-O" } else { "-O0" });
        if let Some(stage) = job.stage {
            cmd.arg(format!("-fshader-stage={stage}"));
        }
        for dir in job.include_dirs {
            cmd.arg("-I").arg(dir);
        }
        if job.debug_info {
            cmd.arg("-g");
        }
        for (name, value) in job.defines {
            match value {
                Some(v) => cmd.arg(format!("-D{name}={v}")),
                None => cmd.arg(format!("-D{name}")),
            };
        }
        cmd.arg("-o").arg("-").arg(job.source);
        let out = cmd.output().map_err(|e| {
            format!(
                "{}: cannot run {}: {e}",
                job.source.display(),
                self.program.display()
            )
        })?;
        if !out.status.success() {
            let text = String::from_utf8_lossy(&out.stderr).into_owned();
            return Err(if text.trim().is_empty() {
                format!("{}: glslc failed ({})", job.source.display(), out.status)
            } else {
                text
            });
        }
        if out.stdout.len() < 20 || out.stdout.len() % 4 != 0 {
            return Err(format!(
                "{}: glslc wrote {} bytes, not a SPIR-V module",
                job.source.display(),
                out.stdout.len()
            ));
        }
        Ok(out.stdout)
    }
}
