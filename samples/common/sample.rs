//! What the headless and the windowed loops share: the [`Sample`] trait and its per-frame facts,
//! the run's report and timings, the `--orbit` path, the interrupt flags, the progress bar.
#![forbid(unsafe_code)]

use ash::vk;
use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::vk::{Context, PassTiming};
use texmap::{Error, Result};

use crate::*;
/// Per-frame facts handed to a sample.
#[derive(Debug, Clone, Copy)]
pub struct FrameInfo {
    /// Frame number from 0.
    pub number: u64,
    /// Frame-in-flight slot: index per-slot resources with it.
    pub slot: usize,
    /// Animation time in seconds (frame number / 60).
    pub time: f32,
    /// Output size.
    pub extent: vk::Extent2D,
}

/// A technique's sample: created once, then asked to declare each frame.
pub trait Sample: Sized {
    /// Name used for default output paths and logs.
    const NAME: &'static str;

    /// Whether the sample accumulates (reads the accumulation flags).
    const ACCUMULATES: bool = false;

    /// Whether reflections are on by default and `--env`/`--env-faces` are read.
    const REFLECTS: bool = false;

    /// Whether image-based lighting is on without `--ibl`.
    const IBL: bool = false;

    /// Creates pipelines and uploads the scene.
    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self>;

    /// Host-side updates for the frame (uniforms of `info.slot`); the slot's previous frame is done.
    fn update(&mut self, info: &FrameInfo) -> Result<()>;

    /// Declares the frame's passes; returns the display image (`DISPLAY_FORMAT`, `info.extent`),
    /// or None when the frame shows nothing (an accumulation's inner sub-frames).
    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>>;

    /// Frames to render (`--frames`, default 3).
    fn frame_count(&self, args: &SampleArgs) -> u32 {
        args.frames.unwrap_or(3)
    }

    /// Called once after the last frame has completed (extra outputs).
    fn finish(&mut self, _args: &SampleArgs) -> Result<()> {
        Ok(())
    }

    /// The last frame's linear image for `--float-out` (RGBA f32, rows top first), None when the
    /// sample has none.
    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        Ok(None)
    }

    /// The camera the runner may move (`--orbit`, the window's mouse and keys), None when the
    /// sample's camera is fixed. Read again by the next [`Sample::update`].
    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        None
    }
}

/// The samples' declaration of one frame, as the headless run, the window and the quality
/// measurement all make it: the frame's [`FrameInfo`] (time at 60 frames a second), the camera
/// on `path` (at `path_frame`, or the frame's number), the sample's update and its passes.
/// Returns the image the frame shows, if any.
pub fn declare_frame<'a, S: Sample>(
    sample: &'a mut S,
    path: Option<&CameraPath>,
    path_frame: Option<u64>,
    frame: &texmap::frame::Frame<'_>,
    g: &mut RenderGraph<'_, 'a>,
    extent: vk::Extent2D,
) -> Result<Option<ImageHandle>> {
    let info = FrameInfo {
        number: frame.number,
        slot: frame.slot,
        time: frame.number as f32 / 60.0,
        extent,
    };
    if let (Some(p), Some(c)) = (path, sample.camera()) {
        *c = p.at(path_frame.unwrap_or(info.number));
    }
    sample.update(&info)?;
    let sample: &'a S = sample;
    sample.frame(g, &info)
}

/// What a run produced.
#[derive(Debug, Clone, Default)]
pub struct RunReport {
    /// Where the PNG went (empty: nothing was written, an interactive window closed).
    pub output: PathBuf,
    /// GPU timings per frame that reported them, with `--timings`: the first
    /// [`TIMING_WARMUP`] frames and then the last ones, [`TIMING_WINDOW`] in all, so that a long
    /// run's memory stays flat.
    pub gpu: Vec<Vec<PassTiming>>,
    /// Wall time per frame in milliseconds (submission to submission), with `--timings`, kept
    /// as `gpu` is.
    pub wall_ms: Vec<f64>,
    /// Frames whose timings were let go (the middle of a run longer than the window).
    pub timings_dropped: usize,
    /// Plan text of the first frame.
    pub plan: String,
    /// Validation errors and warnings.
    pub validation: (u32, u32),
    /// GPU allocations alive after the warm-up frames and after the last frame (with
    /// `--timings`): equal in a run whose memory is flat.
    pub allocations: Option<(usize, usize)>,
    /// The signal that stopped the run early (SIGINT 2, SIGTERM 15), if one did.
    pub interrupted: Option<i32>,
    /// Frames rendered.
    pub frames: u32,
    /// `--quality report`: the front was printed and nothing rendered.
    pub quality_report: bool,
    /// `--budget-ms`: the frames at which the run switched settings, and the settings.
    pub quality_switches: Vec<(u32, String)>,
}

/// SIGINT and SIGTERM as flags checked between frames: the run stops cleanly after the current
/// frame (a second SIGINT ends the process at once).
pub struct Interrupt {
    int: std::sync::Arc<std::sync::atomic::AtomicBool>,
    term: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Interrupt {
    /// Installs the handlers.
    pub fn install() -> Result<Interrupt> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use std::sync::atomic::AtomicBool;
        use std::sync::Arc;
        let int = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        let fail = |e: std::io::Error| Error::Unsupported(format!("cannot install signal handlers: {e}"));
        signal_hook::flag::register_conditional_shutdown(SIGINT, 130, int.clone()).map_err(fail)?;
        signal_hook::flag::register(SIGINT, int.clone()).map_err(fail)?;
        signal_hook::flag::register(SIGTERM, term.clone()).map_err(fail)?;
        Ok(Interrupt { int, term })
    }

    /// The signal received, if any (2: SIGINT, 15: SIGTERM).
    pub fn signal(&self) -> Option<i32> {
        use std::sync::atomic::Ordering;
        if self.int.load(Ordering::Relaxed) {
            Some(signal_hook::consts::SIGINT)
        } else if self.term.load(Ordering::Relaxed) {
            Some(signal_hook::consts::SIGTERM)
        } else {
            None
        }
    }
}

/// Where `--partial-ok` writes a stopped run's output: `name.partial.ext` next to `path`.
pub fn partial_path(path: &std::path::Path) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let name = match path.extension().and_then(|e| e.to_str()) {
        Some(ext) => format!("{stem}.partial.{ext}"),
        None => format!("{stem}.partial"),
    };
    path.with_file_name(name)
}

/// Moves a sample's camera along the `--orbit` path: frame `n` sees the start camera turned by
/// `n × degrees` about its target, around the world up axis.
#[derive(Debug, Clone, Copy)]
pub struct CameraPath {
    start: texmap::scene::Camera,
    degrees: f32,
}

impl CameraPath {
    /// The path from `start`.
    pub fn new(start: texmap::scene::Camera, degrees: f32) -> Self {
        Self { start, degrees }
    }

    /// The camera at frame `n`.
    pub fn at(&self, n: u64) -> texmap::scene::Camera {
        let angle = (self.degrees as f64 * n as f64).rem_euclid(360.0).to_radians() as f32;
        let rot = glam::Quat::from_axis_angle(glam::Vec3::Y, angle);
        let mut c = self.start;
        c.eye = c.target + rot * (c.eye - c.target);
        c.up = rot * c.up;
        c
    }
}

/// The `--orbit` path of `sample`'s camera; an error when the sample's camera is fixed.
pub(crate) fn orbit_path<S: Sample>(args: &SampleArgs, sample: &mut S) -> Result<Option<CameraPath>> {
    let Some(degrees) = args.orbit else {
        return Ok(None);
    };
    match sample.camera() {
        Some(c) => Ok(Some(CameraPath::new(*c, degrees))),
        None => Err(Error::Invalid(format!(
            "--orbit: {}'s camera is fixed (it cannot follow a path)",
            S::NAME
        ))),
    }
}

/// Fails early when `path`'s folder cannot be created or written (not after every frame).
pub(crate) fn check_writable(flag: &str, path: &std::path::Path) -> Result<()> {
    let dir = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::Invalid(format!("{flag} {}: {e}", path.display())))?;
    let probe = dir.join(format!(".texmap-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| {
            Error::Invalid(format!(
                "{flag} {}: the folder is not writable ({e})",
                path.display()
            ))
        })?;
    if path.is_dir() {
        return Err(Error::Invalid(format!("{flag} {}: is a folder", path.display())));
    }
    Ok(())
}

/// A progress bar with ETA on stderr, for runs of many frames.
pub(crate) struct Progress {
    total: u32,
    start: Instant,
    last: Option<Instant>,
    on: bool,
}

impl Progress {
    pub(crate) fn new(total: u32, forced: bool) -> Self {
        use std::io::IsTerminal as _;
        Self {
            total,
            start: Instant::now(),
            last: None,
            on: total >= 16 && (forced || std::io::stderr().is_terminal()),
        }
    }

    pub(crate) fn tick(&mut self, done: u32) {
        if !self.on {
            return;
        }
        let now = Instant::now();
        if self
            .last
            .is_some_and(|t| now.duration_since(t).as_secs_f64() < 0.2)
            && done < self.total
        {
            return;
        }
        self.last = Some(now);
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let eta = elapsed / done.max(1) as f64 * (self.total - done) as f64;
        let width = 30;
        let filled = (done as usize * width) / self.total.max(1) as usize;
        let _ = write!(
            std::io::stderr(),
            "\r[{}{}] {done}/{} frames, {elapsed:.1} s, ETA {eta:.1} s ",
            "#".repeat(filled),
            " ".repeat(width - filled),
            self.total
        );
    }

    pub(crate) fn done(&self) {
        if self.on {
            let _ = writeln!(std::io::stderr());
        }
    }
}

/// Minimum and median of a list (NaN-free input), or None when empty.
pub fn min_median(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some((s[0], s[s.len() / 2]))
}

/// Frames at the start of a run whose timings are kept apart (llvmpipe compiles shaders on
/// first use) and left out of the statistics.
pub const TIMING_WARMUP: usize = 3;
/// Frames of timings a run keeps: the warm-up ones and the most recent.
pub const TIMING_WINDOW: usize = 1024;

/// Appends `x` to a run's per-frame record, keeping its first [`TIMING_WARMUP`] entries and the
/// most recent ones, at most [`TIMING_WINDOW`]; returns whether one was let go.
pub(crate) fn push_bounded<T>(v: &mut Vec<T>, x: T) -> bool {
    let full = v.len() >= TIMING_WINDOW;
    if full {
        v.remove(TIMING_WARMUP);
    }
    v.push(x);
    full
}

pub(crate) fn print_timings(r: &RunReport) {
    // Skip the first frames: llvmpipe compiles shaders on first use.
    let warm = r.gpu.len().min(TIMING_WARMUP);
    let frames = &r.gpu[warm..];
    let mut names: Vec<String> = Vec::new();
    for f in frames {
        for t in f {
            if !names.contains(&t.name) {
                names.push(t.name.clone());
            }
        }
    }
    let window = if r.timings_dropped > 0 {
        " (the last ones)"
    } else {
        ""
    };
    sayln!(
        "gpu timings over {} frame(s){window} after {warm} warm-up (ms, min / median):",
        frames.len()
    );
    for name in &names {
        let v: Vec<f64> = frames
            .iter()
            .flat_map(|f| f.iter().filter(|t| &t.name == name).map(|t| t.ms))
            .collect();
        if let Some((min, med)) = min_median(&v) {
            sayln!("  {name:<24} {min:8.3} / {med:8.3}");
        }
    }
    let totals: Vec<f64> = frames.iter().map(|f| f.iter().map(|t| t.ms).sum()).collect();
    if let Some((min, med)) = min_median(&totals) {
        sayln!("  {:<24} {min:8.3} / {med:8.3}", "total");
    }
    if let Some((warm, end)) = r.allocations {
        sayln!("gpu allocations: {warm} after warm-up, {end} after the last frame");
    }
    let wall = &r.wall_ms[r.wall_ms.len().min(TIMING_WARMUP)..];
    if let Some((min, med)) = min_median(wall) {
        let max = wall.iter().copied().fold(f64::MIN, f64::max);
        sayln!(
            "wall per frame (ms, min / median / max over {}): {min:.3} / {med:.3} / {max:.3}",
            wall.len()
        );
    }
}
