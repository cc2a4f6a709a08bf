//! `--quality`: settings chosen from the scene's own measured front of time against error.
//!
//! The calibrator renders the sample's scene from a few views around its camera with candidate
//! configurations of the registry's knobs ([`texmap::quality::TECHNIQUES`]), times each (GPU
//! timestamps, the median of measured frames after warm-up, the mean over views) and scores it
//! against the reference configuration (every knob at its reference value) by mean FLIP of the
//! displayed image, the worst view counting. It searches per technique first (each technique's
//! knobs over their grid, the others at the reference), keeps each technique's front, walks the
//! combination of those fronts by marginal error per millisecond and measures every step; the
//! front of everything measured is what the choosers read.
#![forbid(unsafe_code)]

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use texmap::passes::readback::Readback;
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::quality::{Config, Knob, Point, Preset, TECHNIQUES};
use texmap::vk::Context;
use texmap::{Error, Result};

use crate::*;

/// `--quality` and its companions.
#[derive(Debug, Clone, clap::Args)]
pub struct QualityArgs {
    /// Quality settings: off (default: each flag as given), low, medium, high (every registry
    /// knob at its cheapest, middle or reference value), auto (calibrated on this scene: with
    /// --max-error, the cheapest configuration whose error is at most E; with --budget-ms, the
    /// least error within T ms, followed at run time), or report (print and write the scene's
    /// front, render nothing). Knobs given on the command line are kept as given.
    #[arg(long, value_enum, default_value = "off")]
    pub quality: QualityMode,
    /// `--quality auto`: the largest error allowed (mean FLIP of the displayed image against the
    /// reference configuration, worst calibration view), e.g. 0.02.
    #[arg(long, value_parser = parse_error_budget)]
    pub max_error: Option<f64>,
    /// `--quality auto`: the frame's GPU time budget in milliseconds; with it the run steps along
    /// the front when the measured frame time leaves the budget (at most one switch per 2 s).
    /// Implies --quality auto.
    #[arg(long, value_parser = parse_budget)]
    pub budget_ms: Option<f64>,
    /// Folder of the calibration cache (one file per scene content, device, size and flags; a
    /// second run starts at once), or `none`.
    #[arg(long, default_value = "out/quality-cache")]
    pub quality_cache: PathBuf,
    /// Folder the front is written to (front.csv, front.json, front.svg and .png, measured.csv); default
    /// `out/quality/<sample>`.
    #[arg(long)]
    pub quality_out: Option<PathBuf>,
    /// Calibration views: the camera and this many minus one turned about its target, spread
    /// over ±30 degrees (1: the camera alone; a fixed camera always gives one).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub quality_views: u32,
    /// Fraction of timing noise within which two configurations count as equally fast (the
    /// lower nominal cost wins): what keeps the choice stable from run to run.
    #[arg(long, default_value_t = 0.2, value_parser = parse_noise)]
    pub quality_noise: f64,
    /// `--max-error`'s safety margin: the choice meets E × (1 − margin) on the calibration
    /// views, so that views between them (where the error differs a little) meet E too.
    #[arg(long, default_value_t = 0.1, value_parser = parse_noise)]
    pub quality_margin: f64,
    /// `--quality check`: the targets to check, comma-separated `error:E` and `ms:T` (default:
    /// the one of --max-error or --budget-ms).
    #[arg(long, default_value = "")]
    pub check_targets: String,
    /// The knobs' flags given on the command line (never calibrated), filled by `main`.
    #[arg(skip)]
    pub explicit: Vec<String>,
}

/// `--quality`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum QualityMode {
    /// The flags as given.
    Off,
    /// Every knob at its cheapest value.
    Low,
    /// Every knob at the middle of its values.
    Medium,
    /// Every knob at its reference value.
    High,
    /// Calibrated on the scene.
    Auto,
    /// Print and write the scene's front; render nothing.
    Report,
    /// Calibrate afresh, choose (--max-error or --budget-ms), then check the choice: against an
    /// exhaustive search of the calibrated knobs' grid, and on held-out views; render nothing.
    Check,
}

fn parse_error_budget(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}`: expected a mean FLIP error in [0, 1]")),
    }
}

fn parse_budget(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}`: expected a positive number of milliseconds")),
    }
}

fn parse_noise(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}`: expected a fraction in [0, 1]")),
    }
}

impl QualityArgs {
    /// The mode after implications (`--budget-ms` alone means auto); an error for auto without a
    /// target, or a target without auto.
    pub fn mode(&self) -> Result<QualityMode> {
        let mode = match (self.quality, self.budget_ms) {
            (QualityMode::Off, Some(_)) => QualityMode::Auto,
            (m, _) => m,
        };
        let targets = self.max_error.is_some() || self.budget_ms.is_some();
        match mode {
            QualityMode::Check if !targets && !self.check_targets.is_empty() => Ok(mode),
            QualityMode::Auto | QualityMode::Check if !targets => Err(Error::Invalid(
                "--quality auto and check: give --max-error E (the cheapest settings within error E) or --budget-ms T (the least error within T ms)".into(),
            )),
            QualityMode::Off | QualityMode::Low | QualityMode::Medium | QualityMode::High if targets => {
                Err(Error::Invalid(
                    "--max-error applies to --quality auto (or report)".into(),
                ))
            }
            m => Ok(m),
        }
    }
}

/// The knobs a run may set: every registry knob not given on the command line.
fn free_knobs(args: &SampleArgs) -> Vec<(&'static str, &'static Knob)> {
    TECHNIQUES
        .iter()
        .flat_map(|t| t.knobs.iter().map(move |k| (t.name, k)))
        .filter(|(_, k)| !args.quality.explicit.iter().any(|f| f == k.flag))
        .collect()
}

/// `args` with `config`'s flags applied (as if appended to the command line): the flags are
/// parsed by the samples' own command line with its defaults removed, so only they change.
pub fn with_config(args: &SampleArgs, config: &Config) -> Result<SampleArgs> {
    use clap::{CommandFactory as _, FromArgMatches as _};
    // The command line without defaults (flags that take no value would default to false:
    // they become valued, never given here), so the update changes nothing else.
    let cmd = SampleArgs::command().mut_args(|a| {
        let takes = a.get_action().takes_values();
        let a = a.default_values(Vec::<&str>::new());
        if takes {
            a
        } else {
            a.action(clap::ArgAction::Set)
        }
    });
    let argv = std::iter::once("sample".to_string()).chain(config.args());
    let fail =
        |e: clap::Error| Error::Invalid(format!("quality settings `{}`: {}", config.flags(), e.kind()));
    let matches = cmd.try_get_matches_from(argv).map_err(fail)?;
    let mut a = args.clone();
    a.update_from_arg_matches(&matches).map_err(fail)?;
    a.quality.quality = QualityMode::Off;
    a.quality.max_error = None;
    a.quality.budget_ms = None;
    Ok(a)
}

/// A preset's configuration of the free knobs.
/// A preset's configuration of the free knobs on `ctx`'s device: a value the device lacks
/// (`--msaa 2` on a device with 1 and 4) gives way to the nearest cheaper one it has.
pub fn preset_config(ctx: &Context, args: &SampleArgs, preset: Preset) -> Config {
    let mut c = Config::default();
    for (_, k) in free_knobs(args) {
        let wanted = preset.value(k);
        let mut candidates: Vec<&str> = k.values.to_vec();
        candidates.push(k.reference);
        let at = candidates.iter().rposition(|v| *v == wanted).unwrap_or(0);
        let value = candidates[..=at]
            .iter()
            .rev()
            .find(|v| supported(ctx, k.flag, v))
            .unwrap_or(&wanted);
        c.set(k.flag, value);
    }
    c
}

/// Whether `ctx`'s device can take `value` for the knob `flag` (the sample counts of `--msaa`;
/// every other knob's values are device-independent).
fn supported(ctx: &Context, flag: &str, value: &str) -> bool {
    match (flag, value.parse::<u32>()) {
        ("msaa", Ok(n)) => ctx.info().msaa_sample_counts().contains(&n),
        _ => true,
    }
}

/// Every configuration of `configs` with `flag` set to each of `values` in turn (one step of a
/// grid's cartesian product).
fn with_each(configs: &[Config], flag: &str, values: &[&str]) -> Vec<Config> {
    configs
        .iter()
        .flat_map(|c| {
            values.iter().map(move |v| {
                let mut c = c.clone();
                c.set(flag, v);
                c
            })
        })
        .collect()
}

/// One configuration rendered from every view.
struct Measured {
    /// GPU time of a frame (median of the measured frames, mean over views), ms.
    ms: f64,
    /// The displayed image of each view's last frame (RGB8).
    images: Vec<Vec<u8>>,
    /// Every pass any frame ran.
    passes: Vec<String>,
}

/// Frames rendered before the first view's measured frames (shader compilation, first captures).
const WARMUP_FIRST: u32 = 3;
/// Frames rendered before each later view's measured frames.
const WARMUP_VIEW: u32 = 1;
/// Measured frames per view.
const MEASURED: u32 = 4;
/// Frames (records) a displayed image may take (an accumulation's sub-frames).
const MAX_RECORDS: usize = 1 << 20;
/// At most this many combinations of the per-technique fronts are measured all (a number, not a
/// time: the candidates must not depend on how fast the machine happens to be); past it the
/// fronts are walked by marginal error per millisecond.
const COMBINATIONS: usize = 64;
/// Configurations a choice is refined among (re-measured), and how many more times each.
const FINALISTS: usize = 6;
const ROUNDS: usize = 4;

/// The calibration views' angles about the camera's target, in degrees.
pub fn view_angles(n: u32) -> Vec<f32> {
    if n <= 1 {
        return vec![0.0];
    }
    (0..n).map(|i| -20.0 + 40.0 * i as f32 / (n - 1) as f32).collect()
}

/// Renders `args`' sample from `angles`; None when the device or the sample refuses the
/// configuration (the reason in the second field).
fn measure<S: Sample>(
    ctx: &Context,
    args: &SampleArgs,
    angles: &[f32],
) -> Result<std::result::Result<Measured, String>> {
    let mut sample = match S::new(ctx, args, 1) {
        Ok(s) => s,
        Err(e @ (Error::Unsupported(_) | Error::Invalid(_))) => return Ok(Err(e.to_string())),
        Err(e) => return Err(e),
    };
    let start = sample.camera().map(|c| *c);
    let angles: Vec<f32> = if start.is_some() {
        angles.to_vec()
    } else {
        vec![0.0]
    };
    let extent = args.size;
    let mut driver = texmap::frame::FrameDriver::with_timed_passes(ctx, 1, 128)?;
    let readbacks = (0..angles.len())
        .map(|i| Readback::new(ctx, &format!("quality view {i}"), DISPLAY_FORMAT, extent))
        .collect::<Result<Vec<_>>>()?;
    let mut passes = BTreeSet::new();
    // (frame number, GPU ms), and per view the records of each measured displayed frame.
    let mut gpu: BTreeMap<u64, f64> = BTreeMap::new();
    let mut wall: BTreeMap<u64, f64> = BTreeMap::new();
    let mut measured: Vec<Vec<Vec<u64>>> = vec![Vec::new(); angles.len()];
    let mut number = 0u64;
    let mut last = Instant::now();
    for (v, angle) in angles.iter().enumerate() {
        let path = start.map(|c| CameraPath::new(c, *angle));
        let warm = if v == 0 { WARMUP_FIRST } else { WARMUP_VIEW };
        // A displayed frame is the records up to the one that shows an image (an accumulation
        // sample's sub-frames show nothing until the last).
        for f in 0..warm + MEASURED {
            let is_last = f + 1 == warm + MEASURED;
            let mut records = Vec::new();
            let mut shown = false;
            while !shown {
                if records.len() >= MAX_RECORDS {
                    return Err(Error::Invalid(format!(
                        "--quality: {} showed no image in {MAX_RECORDS} frames",
                        S::NAME
                    )));
                }
                records.push(number);
                let timings = driver
                    .frame_inspect(
                        |frame, g| {
                            let display =
                                declare_frame(&mut sample, path.as_ref(), Some(1), frame, g, extent)?;
                            if let Some(d) = display {
                                shown = true;
                                if is_last {
                                    readbacks[v].add(g, d);
                                } else {
                                    g.export(d, texmap::vk::Access::TransferSrc);
                                }
                            }
                            Ok(())
                        },
                        |compiled, ()| {
                            for p in &compiled.plan().passes {
                                passes.insert(p.name.to_string());
                            }
                            Ok(())
                        },
                    )?
                    .timings;
                let now = Instant::now();
                if number > 0 {
                    wall.insert(number - 1, now.duration_since(last).as_secs_f64() * 1e3);
                    if !timings.is_empty() {
                        gpu.insert(number - 1, timings.iter().map(|t| t.ms).sum());
                    }
                }
                last = now;
                number += 1;
            }
            if f >= warm {
                measured[v].push(records);
            }
        }
    }
    let t = driver.finish()?;
    if !t.is_empty() {
        gpu.insert(number - 1, t.iter().map(|t| t.ms).sum());
    }
    wall.insert(number - 1, last.elapsed().as_secs_f64() * 1e3);
    let times = if gpu.is_empty() { &wall } else { &gpu };
    let mut per_view = Vec::new();
    for frames in &measured {
        let v: Vec<f64> = frames
            .iter()
            .filter_map(|records| records.iter().map(|n| times.get(n).copied()).sum::<Option<f64>>())
            .collect();
        if let Some((_, med)) = min_median(&v) {
            per_view.push(med);
        }
    }
    let ms = per_view.iter().sum::<f64>() / per_view.len().max(1) as f64;
    if let Some(dir) = std::env::var_os("TEXMAP_QUALITY_DUMP") {
        for (i, r) in readbacks.iter().enumerate() {
            let _ = r.save_png(&PathBuf::from(&dir).join(format!("view{i}.png")));
        }
    }
    let images = readbacks
        .iter()
        .map(|r| {
            Ok(r.rgba8()?
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect())
        })
        .collect::<Result<Vec<Vec<u8>>>>()?;
    Ok(Ok(Measured {
        ms,
        images,
        passes: passes.into_iter().collect(),
    }))
}

/// Mean FLIP (LDR, 67 pixels per degree) of `test` against `reference` (RGB8 of `extent`).
pub fn mean_flip(reference: &[u8], test: &[u8], extent: ash::vk::Extent2D) -> f64 {
    if reference == test {
        return 0.0;
    }
    let r = nv_flip::FlipImageRgb8::with_data(extent.width, extent.height, reference);
    let t = nv_flip::FlipImageRgb8::with_data(extent.width, extent.height, test);
    let err = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    f64::from(nv_flip::FlipPool::from_image(&err).mean())
}

/// The worst view's mean FLIP of `test` against `reference`.
fn worst_flip(reference: &Measured, test: &Measured, extent: ash::vk::Extent2D) -> f64 {
    test.images
        .iter()
        .zip(&reference.images)
        .map(|(t, r)| mean_flip(r, t, extent))
        .fold(0.0, f64::max)
}

/// What a calibration found.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// Every configuration measured (time, error).
    pub points: Vec<Point>,
    /// The non-dominated ones, by time ascending.
    pub front: Vec<Point>,
    /// Knobs left as given, each with why (none of its passes runs; the image does not change).
    pub untouched: Vec<String>,
    /// Configurations the device or sample refused, each with why.
    pub refused: Vec<String>,
    /// Seconds the calibration took (0 when read from the cache).
    pub seconds: f64,
    /// The cache file read or written, if any.
    pub cache: Option<PathBuf>,
    /// The calibrated knobs and the values tried (empty when read from the cache).
    pub grid: Vec<(&'static str, Vec<&'static str>)>,
}

/// The progress line of a calibration on stderr.
struct Bar {
    start: Instant,
    on: bool,
}

impl Bar {
    /// A bar from `start`, shown with `--progress` or when stderr is a terminal.
    fn new(args: &SampleArgs, start: Instant) -> Self {
        Self {
            start,
            on: args.progress || std::io::IsTerminal::is_terminal(&std::io::stderr()),
        }
    }

    fn tick(&self, done: usize, total: usize, what: &str) {
        if !self.on {
            return;
        }
        let width = 24;
        let filled = (done * width) / total.max(1);
        let elapsed = self.start.elapsed().as_secs_f64();
        let eta = elapsed / done.max(1) as f64 * total.saturating_sub(done) as f64;
        let _ = write!(
            std::io::stderr(),
            "\rquality: [{}{}] {done}/{total} configurations, {elapsed:.0} s, ETA {eta:.0} s {what:<40.40}",
            "#".repeat(filled),
            " ".repeat(width - filled),
        );
        if done >= total {
            let _ = writeln!(std::io::stderr());
        }
    }
}

/// The cache key of a calibration: the sample, the scene file's bytes, the device and driver,
/// the size, the flags other than the quality ones and the views.
fn cache_key<S: Sample>(ctx: &Context, args: &SampleArgs) -> u64 {
    use texmap::quality::fnv1a;
    let mut base = args.clone();
    base.quality.quality = QualityMode::Off;
    base.quality.max_error = None;
    base.quality.budget_ms = None;
    base.quality.quality_out = None;
    base.quality.quality_cache = PathBuf::new();
    base.out = None;
    base.float_out = None;
    base.frames = None;
    base.timings = false;
    base.progress = false;
    base.plan = false;
    base.dot = None;
    let info = ctx.info();
    let mut h = fnv1a(S::NAME.as_bytes(), 0);
    h = fnv1a(format!("{base:?}").as_bytes(), h);
    h = fnv1a(
        format!(
            "{}|{}|{:?}|{}",
            info.name,
            info.driver,
            info.driver_id,
            env!("CARGO_PKG_VERSION")
        )
        .as_bytes(),
        h,
    );
    if let Some(scene) = &args.scene {
        h = fnv1a(&std::fs::read(scene).unwrap_or_default(), h);
    }
    h
}

/// Calibrates `S` on `args`' scene (or reads the cache).
pub fn calibrate<S: Sample>(ctx: &Context, args: &SampleArgs) -> Result<Calibration> {
    let fresh = args.quality.quality == QualityMode::Check;
    let cache = (args.quality.quality_cache.as_os_str() != "none" && !fresh).then(|| {
        args.quality
            .quality_cache
            .join(format!("{}-{:016x}.csv", S::NAME, cache_key::<S>(ctx, args)))
    });
    if let Some(path) = &cache {
        if let Ok(text) = std::fs::read_to_string(path) {
            if let Some(points) = texmap::quality::parse_front_csv(&text) {
                let front = texmap::quality::pareto_front(&points);
                if !front.is_empty() {
                    return Ok(Calibration {
                        points,
                        front,
                        untouched: Vec::new(),
                        refused: Vec::new(),
                        seconds: 0.0,
                        cache: Some(path.clone()),
                        grid: Vec::new(),
                    });
                }
            }
        }
    }
    let started = Instant::now();
    let base = with_config(args, &Config::default())?;
    let angles = view_angles(args.quality.quality_views);
    let extent = args.size;
    let knobs = free_knobs(args);
    let mut reference = Config::default();
    for (_, k) in &knobs {
        reference.set(k.flag, k.reference);
    }
    let bar = Bar::new(args, started);
    bar.tick(0, 1, "reference");
    let reference_run = measure::<S>(ctx, &with_config(&base, &reference)?, &angles)?.map_err(|why| {
        Error::Invalid(format!(
            "--quality: the reference settings `{}` fail: {why}",
            reference.flags()
        ))
    })?;
    // Knobs none of whose passes the reference frame runs are left as given.
    let mut untouched = Vec::new();
    let mut active: Vec<(&'static str, &'static Knob)> = Vec::new();
    for (t, k) in &knobs {
        if k.applies_to(&reference_run.passes) {
            active.push((t, k));
        } else {
            untouched.push(format!("--{} (no {} pass runs)", k.flag, k.passes.join("/")));
        }
    }
    // Per technique: its knobs' grid, the others at the reference.
    let mut grids: Vec<(Vec<&'static Knob>, Vec<Config>)> = Vec::new();
    for t in TECHNIQUES {
        let ks: Vec<&'static Knob> = active
            .iter()
            .filter(|(n, _)| *n == t.name)
            .map(|(_, k)| *k)
            .collect();
        if ks.is_empty() {
            continue;
        }
        let mut grid = vec![reference.clone()];
        for k in &ks {
            // Values the device lacks are not tried.
            let mut values: Vec<&str> = k
                .values
                .iter()
                .copied()
                .filter(|v| supported(ctx, k.flag, v))
                .collect();
            if !values.contains(&k.reference) {
                values.push(k.reference);
            }
            grid = with_each(&grid, k.flag, &values);
        }
        grids.push((ks, grid));
    }
    let total_guess = grids.iter().map(|(_, g)| g.len()).sum::<usize>() + 6;
    let mut done = 1usize;
    let mut seen: BTreeMap<Config, Option<Point>> = BTreeMap::new();
    seen.insert(
        reference.clone(),
        Some(Point {
            config: reference.clone(),
            ms: reference_run.ms,
            error: 0.0,
        }),
    );
    let mut refused = Vec::new();
    let mut run = |c: &Config, done: &mut usize, total: usize| -> Result<Option<Point>> {
        if let Some(p) = seen.get(c) {
            return Ok(p.clone());
        }
        bar.tick(*done, total, &c.flags());
        let m = measure::<S>(ctx, &with_config(&base, c)?, &angles)?;
        *done += 1;
        let p = match m {
            Ok(m) => {
                let error = worst_flip(&reference_run, &m, extent);
                Some(Point {
                    config: c.clone(),
                    ms: m.ms,
                    error,
                })
            }
            Err(why) => {
                refused.push(format!("{}: {why}", c.flags()));
                None
            }
        };
        seen.insert(c.clone(), p.clone());
        Ok(p)
    };
    let differs_only_in = |c: &Config, flag: &str| {
        c.0.iter()
            .all(|(f, v)| (f == flag) != (reference.get(f) == Some(v.as_str())))
    };
    let mut fronts: Vec<Vec<Point>> = Vec::new();
    let mut timed_fronts: Vec<Vec<Point>> = Vec::new();
    for (ks, grid) in &grids {
        let mut pts = Vec::new();
        for c in grid {
            if let Some(p) = run(c, &mut done, total_guess)? {
                pts.push(p);
            }
        }
        // A knob that changes nothing in this scene's images (alone, the others at the
        // reference) is left as given.
        let mut own = Vec::new();
        for k in ks {
            let alone: Vec<&Point> = pts
                .iter()
                .filter(|p| differs_only_in(&p.config, k.flag))
                .collect();
            if !alone.is_empty() && alone.iter().all(|p| p.error == 0.0) {
                untouched.push(format!("--{} (the image does not change)", k.flag));
                pts.retain(|p| p.config.get(k.flag) == Some(k.reference));
            } else {
                own.push(k.flag);
            }
        }
        if own.is_empty() {
            continue;
        }
        // The technique's candidates, restricted to its own knobs: its front by nominal cost and
        // error (the same set whatever the clock did), and its front by time robust to the
        // noise for the walk when the combinations are too many.
        let restrict = |v: Vec<Point>| -> Vec<Point> {
            v.into_iter()
                .map(|mut p| {
                    p.config.0.retain(|(f, _)| own.contains(&f.as_str()));
                    p
                })
                .collect()
        };
        fronts.push(restrict(texmap::quality::rank_front(&pts)));
        timed_fronts.push(restrict(texmap::quality::pareto_front(&pts)));
    }
    // The combination of the fronts: every combination when there are few, else the walk by
    // marginal error per millisecond; each measured.
    let steps = texmap::quality::combinations(&fronts, COMBINATIONS)
        .unwrap_or_else(|| texmap::quality::combine(&timed_fronts));
    let total = done + steps.len();
    for step in &steps {
        let mut c = reference.clone();
        for (f, v) in &step.0 {
            c.set(f, v);
        }
        run(&c, &mut done, total)?;
    }
    bar.tick(total, total, "");
    // Knobs left alone take no part in the chosen configurations.
    let drop: Vec<String> = untouched
        .iter()
        .filter_map(|u| u.split_whitespace().next())
        .map(|f| f.trim_start_matches("--").to_string())
        .collect();
    // Measured configurations that vary a knob left alone are not candidates.
    seen.retain(|c, _| {
        drop.iter()
            .all(|f| c.get(f).is_none() || c.get(f) == reference.get(f))
    });
    let mut points: Vec<Point> = seen.into_values().flatten().collect();
    for p in &mut points {
        p.config.0.retain(|(f, _)| !drop.contains(f));
    }
    let front = texmap::quality::pareto_front(&points);
    let seconds = started.elapsed().as_secs_f64();
    if let Some(path) = &cache {
        if let Some(dir) = path.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        texmap::error::write_atomic(path, texmap::quality::front_csv(&points).as_bytes())?;
    }
    let grid = active
        .iter()
        .filter(|(_, k)| !drop.iter().any(|f| f == k.flag))
        .map(|(_, k)| {
            let mut v: Vec<&'static str> = k
                .values
                .iter()
                .copied()
                .filter(|v| supported(ctx, k.flag, v))
                .collect();
            if !v.contains(&k.reference) {
                v.push(k.reference);
            }
            (k.flag, v)
        })
        .collect();
    Ok(Calibration {
        points,
        front,
        untouched,
        refused,
        seconds,
        cache,
        grid,
    })
}

/// The configurations a choice is made among, re-measured: with `max_error`, those within it
/// whose time is within 35% of the fastest; with `budget_ms`, those within 35% over it of the
/// least error. At most [`FINALISTS`], the likeliest first.
fn finalists(cal: &Calibration, max_error: Option<f64>, budget_ms: Option<f64>) -> Vec<Config> {
    let mut v: Vec<&Point> = match (max_error, budget_ms) {
        (Some(e), _) => {
            let ok: Vec<&Point> = cal.points.iter().filter(|p| p.error <= e).collect();
            let fastest = ok.iter().map(|p| p.ms).fold(f64::INFINITY, f64::min);
            let mut v: Vec<&Point> = ok.into_iter().filter(|p| p.ms <= fastest * 1.35).collect();
            v.sort_by(|a, b| a.ms.total_cmp(&b.ms));
            v
        }
        (None, Some(t)) => {
            let mut v: Vec<&Point> = cal.points.iter().filter(|p| p.ms <= t * 1.35).collect();
            v.sort_by(|a, b| a.error.total_cmp(&b.error).then(a.ms.total_cmp(&b.ms)));
            v
        }
        (None, None) => Vec::new(),
    };
    v.truncate(FINALISTS);
    v.into_iter().map(|p| p.config.clone()).collect()
}

/// Re-measures `finalists` [`ROUNDS`] more times, interleaved (a slow spell of the machine
/// slows them alike); each keeps the median of its times.
fn refine<S: Sample>(
    ctx: &Context,
    args: &SampleArgs,
    cal: &mut Calibration,
    finalists: &[Config],
) -> Result<()> {
    if finalists.len() < 2 {
        return Ok(());
    }
    let base = with_config(args, &Config::default())?;
    let angles = view_angles(args.quality.quality_views);
    let mut times: BTreeMap<&Config, Vec<f64>> = BTreeMap::new();
    for p in &cal.points {
        if finalists.contains(&p.config) {
            times.entry(&p.config).or_default().push(p.ms);
        }
    }
    let bar = Bar::new(args, Instant::now());
    let total = ROUNDS * finalists.len();
    for r in 0..ROUNDS {
        for (i, c) in finalists.iter().enumerate() {
            bar.tick(r * finalists.len() + i, total, &format!("refining {}", c.flags()));
            if let Ok(m) = measure::<S>(ctx, &with_config(&base, c)?, &angles)? {
                times.entry(c).or_default().push(m.ms);
            }
        }
    }
    bar.tick(total, total, "");
    let medians: BTreeMap<Config, f64> = times
        .into_iter()
        .filter_map(|(c, v)| Some((c.clone(), min_median(&v)?.1)))
        .collect();
    for p in &mut cal.points {
        if let Some(ms) = medians.get(&p.config) {
            p.ms = *ms;
        }
    }
    cal.front = texmap::quality::pareto_front(&cal.points);
    if let Some(path) = &cal.cache {
        texmap::error::write_atomic(path, texmap::quality::front_csv(&cal.points).as_bytes())?;
    }
    Ok(())
}

/// Held-out views of `--quality check`: angles about the camera's target between the
/// calibration views (±30 degrees), none of them one.
pub const HELD_OUT: [f32; 8] = [-25.0, -15.0, -10.0, -5.0, 5.0, 10.0, 15.0, 25.0];

/// The exhaustive search of `--quality check` covers at most this many configurations: past it
/// each knob keeps three of its values (the cheapest, the middle one, the reference).
const SMALL_GRID: usize = 240;

/// `--quality check`: each choice (its target and point) against the configuration the
/// exhaustive search of a small grid of the calibrated knobs finds for the same target (both
/// then timed again side by side, interleaved, 3 rounds, medians), and its error on [`HELD_OUT`]
/// views.
fn check<S: Sample>(
    ctx: &Context,
    args: &SampleArgs,
    cal: &Calibration,
    choices: &[(Option<f64>, Option<f64>, Point)],
) -> Result<()> {
    let base = with_config(args, &Config::default())?;
    let angles = view_angles(args.quality.quality_views);
    let extent = args.size;
    let started = Instant::now();
    let product: usize = cal.grid.iter().map(|(_, v)| v.len()).product();
    let grid: Vec<(&str, Vec<&str>)> = cal
        .grid
        .iter()
        .map(|(f, v)| {
            if product <= SMALL_GRID || v.len() <= 3 {
                (*f, v.clone())
            } else {
                // The cheapest, the middle one and the reference.
                let reference = texmap::quality::knob(f).map_or(v[v.len() - 1], |(_, k)| k.reference);
                let mut small = vec![v[0], v[v.len() / 2], reference];
                small.dedup();
                (*f, small)
            }
        })
        .collect();
    let mut all = vec![Config::default()];
    for (flag, values) in &grid {
        all = with_each(&all, flag, values);
    }
    let mut reference = Config::default();
    for (flag, _) in &grid {
        if let Some((_, k)) = texmap::quality::knob(flag) {
            reference.set(flag, k.reference);
        }
    }
    let bar = Bar::new(args, started);
    let reference_run = measure::<S>(ctx, &with_config(&base, &reference)?, &angles)?
        .map_err(|why| Error::Invalid(format!("--quality check: the reference fails: {why}")))?;
    let mut points = Vec::new();
    for (i, c) in all.iter().enumerate() {
        bar.tick(i, all.len(), &format!("exhaustive {}", c.flags()));
        if let Ok(m) = measure::<S>(ctx, &with_config(&base, c)?, &angles)? {
            let error = worst_flip(&reference_run, &m, extent);
            points.push(Point {
                config: c.clone(),
                ms: m.ms,
                error,
            });
        }
    }
    bar.tick(all.len(), all.len(), "");
    let grid_text: Vec<String> = grid
        .iter()
        .map(|(f, v)| format!("--{f} {}", v.join("|")))
        .collect();
    sayln!(
        "check: exhaustive search of {} configurations ({}) in {:.1} s; calibration {:.1} s",
        points.len(),
        grid_text.join(" "),
        started.elapsed().as_secs_f64(),
        cal.seconds
    );
    let reference_held = measure::<S>(ctx, &with_config(&base, &reference)?, &HELD_OUT)?
        .map_err(|why| Error::Invalid(format!("--quality check: the reference fails: {why}")))?;
    let med = |v: &[f64]| min_median(v).map_or(f64::NAN, |m| m.1);
    for (e, t, chosen) in choices {
        let target = match (e, t) {
            (Some(e), _) => format!("--max-error {e}"),
            (None, Some(t)) => format!("--budget-ms {t}"),
            (None, None) => continue,
        };
        sayln!(
            "check: {target}: chosen {} ({:.3} ms, error {:.5})",
            chosen.config.flags(),
            chosen.ms,
            chosen.error
        );
        let best = match (e, t) {
            (Some(e), _) => points
                .iter()
                .filter(|p| p.error <= *e)
                .min_by(|a, b| a.ms.total_cmp(&b.ms)),
            (None, Some(t)) => points
                .iter()
                .filter(|p| p.ms <= *t)
                .min_by(|a, b| a.error.total_cmp(&b.error)),
            (None, None) => None,
        };
        match best {
            None => sayln!("check: {target}: no configuration of the grid meets it"),
            Some(b) if b.config == chosen.config => sayln!(
                "check: {target}: exhaustive: the same configuration ({:.3} ms, error {:.5})",
                b.ms,
                b.error
            ),
            Some(b) => {
                let (mut tc, mut tb) = (Vec::new(), Vec::new());
                for _ in 0..3 {
                    for (c, v) in [(&chosen.config, &mut tc), (&b.config, &mut tb)] {
                        if let Ok(m) = measure::<S>(ctx, &with_config(&base, c)?, &angles)? {
                            v.push(m.ms);
                        }
                    }
                }
                sayln!(
                    "check: {target}: exhaustive: {} ({:.3} ms, error {:.5}); side by side: chosen {:.3} ms, exhaustive {:.3} ms: {:.0}%",
                    b.config.flags(),
                    b.ms,
                    b.error,
                    med(&tc),
                    med(&tb),
                    100.0 * med(&tc) / med(&tb)
                );
            }
        }
        let held_run = measure::<S>(ctx, &with_config(&base, &chosen.config)?, &HELD_OUT)?
            .map_err(|why| Error::Invalid(format!("--quality check: the choice fails: {why}")))?;
        let held: Vec<f64> = held_run
            .images
            .iter()
            .zip(&reference_held.images)
            .map(|(t, r)| mean_flip(r, t, extent))
            .collect();
        let list = held
            .iter()
            .map(|x| format!("{x:.5}"))
            .collect::<Vec<_>>()
            .join(" ");
        match e {
            Some(e) => sayln!(
                "check: {target}: held-out views meeting it: {}/{} (errors {list})",
                held.iter().filter(|x| **x <= *e).count(),
                held.len()
            ),
            None => sayln!(
                "check: {target}: held-out views: {:.3} ms, errors {list} (calibrated {:.5})",
                held_run.ms,
                chosen.error
            ),
        }
    }
    Ok(())
}

/// Writes the front as CSV, JSON and an SVG chart (with every measured point) into `dir`.
pub fn write_front(dir: &Path, cal: &Calibration, chosen: Option<&Point>) -> Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::Invalid(format!("--quality-out {}: {e}", dir.display())))?;
    let w = |name: &str, text: String| texmap::error::write_atomic(&dir.join(name), text.as_bytes());
    w("front.csv", texmap::quality::front_csv(&cal.front))?;
    w("front.json", texmap::quality::front_json(&cal.front))?;
    w("measured.csv", texmap::quality::front_csv(&cal.points))?;
    chart(&dir.join("front.svg"), cal, chosen)
}

fn chart(path: &Path, cal: &Calibration, chosen: Option<&Point>) -> Result<()> {
    use plotters::prelude::*;
    let fail = |e: String| Error::Invalid(format!("{}: {e}", path.display()));
    draw(SVGBackend::new(path, (720, 480)).into_drawing_area(), cal, chosen).map_err(fail)?;
    let png = path.with_extension("png");
    draw(
        BitMapBackend::new(&png, (720, 480)).into_drawing_area(),
        cal,
        chosen,
    )
    .map_err(fail)
}

fn draw<DB: plotters::prelude::DrawingBackend>(
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    cal: &Calibration,
    chosen: Option<&Point>,
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let max_ms = cal.points.iter().map(|p| p.ms).fold(0.0, f64::max).max(1e-3) * 1.1;
    let max_err = cal.points.iter().map(|p| p.error).fold(0.0, f64::max).max(1e-4) * 1.1;
    root.fill(&WHITE).map_err(e)?;
    let mut c = ChartBuilder::on(&root)
        .caption("measured configurations and their front", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..max_ms, 0.0..max_err)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("frame GPU time (ms)")
        .y_desc("mean FLIP (worst view)")
        .draw()
        .map_err(e)?;
    c.draw_series(
        cal.points
            .iter()
            .map(|p| Circle::new((p.ms, p.error), 3, BLUE.mix(0.35).filled())),
    )
    .map_err(e)?;
    c.draw_series(LineSeries::new(cal.front.iter().map(|p| (p.ms, p.error)), &RED))
        .map_err(e)?;
    if let Some(p) = chosen {
        c.draw_series(std::iter::once(Circle::new(
            (p.ms, p.error),
            7,
            BLACK.stroke_width(2),
        )))
        .map_err(e)?;
    }
    root.present().map_err(e)
}

/// The choice of `args`' target (`--max-error` or `--budget-ms`) on `cal`, its finalists refined
/// first when the calibration was just measured.
fn choose<S: Sample>(ctx: &Context, args: &SampleArgs, cal: &mut Calibration) -> Result<Option<Point>> {
    let noise = args.quality.quality_noise;
    let target = args
        .quality
        .max_error
        .map(|e| e * (1.0 - args.quality.quality_margin));
    if cal.seconds > 0.0 {
        let f = finalists(cal, target, args.quality.budget_ms);
        let started = Instant::now();
        refine::<S>(ctx, args, cal, &f)?;
        cal.seconds += started.elapsed().as_secs_f64();
    }
    Ok(match (target, args.quality.budget_ms) {
        // Among every measured point, not only the front: a point the noise pushed just off it
        // (slower by less than the noise) competes on nominal cost.
        (Some(e), _) => texmap::quality::cheapest_within(&cal.points, e, noise).or_else(|| cal.front.last()),
        // Errors are deterministic: no tolerance on them.
        (None, Some(t)) => texmap::quality::best_within(&cal.front, t, 0.0).or_else(|| cal.front.first()),
        (None, None) => None,
    }
    .cloned())
}

/// `--check-targets` (or the one of `--max-error` / `--budget-ms`): (error, budget) pairs.
fn check_targets(args: &SampleArgs) -> Result<Vec<(Option<f64>, Option<f64>)>> {
    if args.quality.check_targets.is_empty() {
        return Ok(vec![(args.quality.max_error, args.quality.budget_ms)]);
    }
    args.quality
        .check_targets
        .split(',')
        .map(|t| {
            let bad = || Error::Invalid(format!("--check-targets `{t}`: expected error:E or ms:T"));
            let (kind, v) = t.trim().split_once(':').ok_or_else(bad)?;
            let v: f64 = v.parse().map_err(|_| bad())?;
            match kind {
                "error" if (0.0..=1.0).contains(&v) => Ok((Some(v), None)),
                "ms" if v > 0.0 && v.is_finite() => Ok((None, Some(v))),
                _ => Err(bad()),
            }
        })
        .collect()
}

/// What `--quality` settled before the run: the arguments to render with and, with
/// `--budget-ms`, the front and the point the run-time controller starts at.
pub struct Settled {
    /// The arguments with the chosen settings applied.
    pub args: SampleArgs,
    /// The chosen settings (empty with `--quality off`).
    pub config: Config,
    /// The front and the chosen point's index on it, for the run-time controller.
    pub follow: Option<(Vec<Point>, usize, f64)>,
    /// `--quality report`: nothing is rendered.
    pub report_only: bool,
}

/// Settles `--quality` for `S` on `ctx`: a preset's flags, or a calibration and a choice, printed
/// as the flags that reproduce it.
pub fn settle<S: Sample>(ctx: &Context, args: &SampleArgs) -> Result<Settled> {
    let mode = args.quality.mode()?;
    let preset = match mode {
        QualityMode::Off => {
            return Ok(Settled {
                args: args.clone(),
                config: Config::default(),
                follow: None,
                report_only: false,
            })
        }
        QualityMode::Low => Some(Preset::Low),
        QualityMode::Medium => Some(Preset::Medium),
        QualityMode::High => Some(Preset::High),
        QualityMode::Auto | QualityMode::Report | QualityMode::Check => None,
    };
    if let Some(p) = preset {
        let c = preset_config(ctx, args, p);
        sayln!("quality: {}", c.flags());
        return Ok(Settled {
            args: with_config(args, &c)?,
            config: c,
            follow: None,
            report_only: false,
        });
    }
    let mut cal = calibrate::<S>(ctx, args)?;
    if mode == QualityMode::Check {
        let mut chosen = Vec::new();
        for (e, t) in check_targets(args)? {
            let mut a = args.clone();
            a.quality.max_error = e;
            a.quality.budget_ms = t;
            if let Some(p) = choose::<S>(ctx, &a, &mut cal)? {
                chosen.push((e, t, p));
            }
        }
        check::<S>(ctx, args, &cal, &chosen)?;
        return Ok(Settled {
            args: args.clone(),
            config: Config::default(),
            follow: None,
            report_only: true,
        });
    }
    let chosen = choose::<S>(ctx, args, &mut cal)?;
    let out = args
        .quality
        .quality_out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/quality/{}", S::NAME)));
    write_front(&out, &cal, chosen.as_ref())?;
    match &cal.cache {
        Some(c) if cal.seconds == 0.0 => sayln!("quality: calibration read from {}", c.display()),
        _ => sayln!(
            "quality: calibrated {} configurations in {:.1} s ({} view(s) at {}x{})",
            cal.points.len(),
            cal.seconds,
            view_angles(args.quality.quality_views).len(),
            args.size.width,
            args.size.height
        ),
    }
    for u in &cal.untouched {
        sayln!("quality: left as given: {u}");
    }
    for r in &cal.refused {
        sayln!("quality: refused: {r}");
    }
    if mode == QualityMode::Report || args.quality.max_error.is_none() && args.quality.budget_ms.is_none() {
        sayln!(
            "quality: front of {} ({} points; ms, mean FLIP, settings):",
            S::NAME,
            cal.front.len()
        );
        for p in &cal.front {
            sayln!("  {:9.3} {:8.5}  {}", p.ms, p.error, p.config.flags());
        }
    }
    sayln!("quality: front written to {}", out.display());
    if let (Some(e), Some(p)) = (args.quality.max_error, &chosen) {
        if p.error > e {
            sayln!(
                "quality: no configuration meets --max-error {e}; the least error is {:.5}",
                p.error
            );
        }
    }
    if let (Some(t), Some(p)) = (args.quality.budget_ms, &chosen) {
        if p.ms > t {
            sayln!(
                "quality: no configuration fits --budget-ms {t}; the fastest takes {:.3} ms",
                p.ms
            );
        }
    }
    let Some(p) = chosen else {
        return Ok(Settled {
            args: args.clone(),
            config: Config::default(),
            follow: None,
            report_only: true,
        });
    };
    sayln!(
        "quality: {}  ({:.3} ms, error {:.5})",
        p.config.flags(),
        p.ms,
        p.error
    );
    let report_only = mode == QualityMode::Report;
    let follow = args.quality.budget_ms.filter(|_| !report_only).map(|t| {
        // The front point the choice is (or, chosen within the noise, the dearest not slower).
        let at = cal
            .front
            .iter()
            .rposition(|q| q.config == p.config || q.ms <= p.ms)
            .unwrap_or(0);
        (cal.front.clone(), at, t)
    });
    Ok(Settled {
        args: with_config(args, &p.config)?,
        config: p.config,
        follow,
        report_only,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser as _;

    #[test]
    fn a_configuration_applies_over_the_command_line() {
        let args = SampleArgs::try_parse_from([
            "s",
            "--size",
            "64x32",
            "--filter",
            "pcf5",
            "--headless",
            "--timings",
            "--cascades",
            "3",
        ])
        .unwrap();
        let c = Config::parse("--shadow-size 512 --cascades 2 --msaa 4").unwrap();
        let a = with_config(&args, &c).unwrap();
        assert_eq!(a.shadow_size, 512);
        assert_eq!(a.cascade.cascades, Some(2));
        assert_eq!(a.aa.msaa, 4);
        assert_eq!(a.size.width, 64);
        assert!(a.headless && a.timings);
        let b = with_config(&args, &Config::parse("--msaa 4").unwrap()).unwrap();
        assert_eq!(b.cascade.cascades, Some(3));
        assert!(with_config(&args, &Config::parse("--msaa x").unwrap()).is_err());
        assert_eq!(format!("{:?}", a.filter), format!("{:?}", args.filter));
    }
}
