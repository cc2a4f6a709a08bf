//! Speed against accuracy for every technique: for a grid of each technique's quality knobs, GPU
//! time per pass (timestamps) and frame wall time (warm-up, then several frames; min and median)
//! against the error from the engine's CPU ground truth; a floor (clear + depth + one constant
//! full-screen triangle) at each resolution for ratios; peer-equivalent scenes; render-graph
//! overhead. Writes CSV, JSON and charts (SVG and PNG, time against error with the Pareto front
//! marked, and stability charts).
//!
//! ```text
//! bench                      # the default grid into docs/bench/ (resumes: finished rows are kept)
//! bench --quick --out out/bench-quick
//! bench --fresh --only shadows
//! ```
//!
//! One module per technique (`shadows.rs`, `cascades.rs`, `aa.rs`, ...) on the shared harness
//! here (the workloads, `time`, `Case`, `row`). Adding a technique: a module with a
//! `pub(super) fn my_cases(quick: bool) -> Vec<Case>` whose cases measure one configuration each
//! (see `shadows.rs`), declared below and added to `all_cases`.
#![forbid(unsafe_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use ash::vk;
use clap::Parser;
use glam::{Mat4, Vec3, Vec4};

use texmap::effects::renderer::{render_accumulated, AccumRenderer};
use texmap::effects::{AccumSettings, Pattern};
use texmap::frame::FrameDriver;
use texmap::graph::{GraphImageDesc, GraphResources, GraphState, ImageHandle, Load, PassKind, RenderGraph};
use texmap::passes::accumulate::{AccumFormat, AccumOp, Accumulator};
use texmap::passes::forward::{ViewMode, HDR_FORMAT};
use texmap::passes::lit::{render_rgba8_with, LitOptions, LitRenderer, Shaded};
use texmap::passes::readback::Readback;
use texmap::passes::reflect::{Lookup, ReflectionSettings, UpdatePolicy};
use texmap::passes::shadow::{BiasMode, CubeMode, DepthFormat, Filter, ShadowSettings};
use texmap::reference::{mirror_reference, shadow_reference, Bvh};
use texmap::scene::procedural::{self, ShadowLight};
use texmap::scene::{Camera, Light, Material, Scene};
use texmap::vk::{Access, Context, ContextDesc, CountingAlloc, FrameRing, PassTiming};
use texmap::{Error, Result};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc::new();

#[derive(Debug, Parser)]
#[command(about = "Speed against accuracy for every technique")]
struct Args {
    /// A small grid for CI (under two minutes on two cores).
    #[arg(long)]
    quick: bool,
    /// Output folder (CSV, JSON, charts).
    #[arg(long, default_value = "docs/bench")]
    out: PathBuf,
    /// Where the peer scenes are written as glTF.
    #[arg(long, default_value = "out/peers")]
    peers: PathBuf,
    /// Start over instead of keeping the rows already in the output's results.csv.
    #[arg(long)]
    fresh: bool,
    /// Only techniques whose name contains this; with a slash, only the row whose
    /// `technique/config` it is (`culling/memory-per-object`: a row of its own process).
    #[arg(long)]
    only: Option<String>,
    /// Device: index or name fragment.
    #[arg(long)]
    device: Option<String>,
}

/// One measured configuration.
#[derive(Debug, Clone, Default)]
struct Row {
    technique: String,
    config: String,
    width: u32,
    height: u32,
    gpu_min: f64,
    gpu_med: f64,
    wall_min: f64,
    wall_med: f64,
    cpu_ms: f64,
    floor_ratio: f64,
    error: f64,
    metric: String,
    passes: String,
}

impl Row {
    const HEADER: &'static str =
        "technique,config,width,height,gpu_ms_min,gpu_ms_median,wall_ms_min,wall_ms_median,cpu_ms,floor_ratio,error,metric,passes";

    fn key(&self) -> String {
        format!("{}/{}", self.technique, self.config)
    }

    fn csv(&self) -> String {
        format!(
            "{},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{:.6},{},{}",
            self.technique,
            self.config,
            self.width,
            self.height,
            self.gpu_min,
            self.gpu_med,
            self.wall_min,
            self.wall_med,
            self.cpu_ms,
            self.floor_ratio,
            self.error,
            self.metric,
            self.passes
        )
    }

    fn parse(line: &str) -> Option<Row> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 13 {
            return None;
        }
        let n = |i: usize| f[i].parse::<f64>().ok();
        Some(Row {
            technique: f[0].into(),
            config: f[1].into(),
            width: f[2].parse().ok()?,
            height: f[3].parse().ok()?,
            gpu_min: n(4)?,
            gpu_med: n(5)?,
            wall_min: n(6)?,
            wall_med: n(7)?,
            cpu_ms: n(8)?,
            floor_ratio: n(9)?,
            error: n(10)?,
            metric: f[11].into(),
            passes: f[12].into(),
        })
    }

    fn json(&self) -> String {
        let j = |v: f64| {
            if v.is_finite() {
                format!("{v}")
            } else {
                "null".into()
            }
        };
        format!(
            "{{\"technique\":{:?},\"config\":{:?},\"width\":{},\"height\":{},\"gpu_ms_min\":{},\"gpu_ms_median\":{},\"wall_ms_min\":{},\"wall_ms_median\":{},\"cpu_ms\":{},\"floor_ratio\":{},\"error\":{},\"metric\":{:?},\"passes\":{:?}}}",
            self.technique,
            self.config,
            self.width,
            self.height,
            j(self.gpu_min),
            j(self.gpu_med),
            j(self.wall_min),
            j(self.wall_med),
            j(self.cpu_ms),
            j(self.floor_ratio),
            j(self.error),
            self.metric,
            self.passes
        )
    }
}

fn min_med(v: &[f64]) -> (f64, f64) {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    s.sort_by(f64::total_cmp);
    (s[0], s[s.len() / 2])
}

/// Process CPU time (user + system, all threads) in milliseconds, from /proc (Linux).
fn process_cpu_ms() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which is in parentheses and may hold spaces).
    let Some(rest) = stat.rsplit(')').next() else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    // utime and stime are fields 14 and 15 of the stat line, 11 and 12 after the name and state.
    (ticks(11) + ticks(12)) * 10.0
}

/// Something the timing loop can run frame after frame.
trait Workload {
    fn update(&mut self, slot: usize, extent: vk::Extent2D, n: u64) -> Result<()>;
    fn declare<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        n: u64,
    ) -> Result<()>;
}

struct Lit(LitRenderer);

impl Workload for Lit {
    fn update(&mut self, slot: usize, extent: vk::Extent2D, _: u64) -> Result<()> {
        self.0.update(slot, extent)
    }
    fn declare<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        _: u64,
    ) -> Result<()> {
        let d = self.0.frame(g, slot, extent)?;
        g.export(d, Access::FragmentSampled);
        Ok(())
    }
}

struct Accum(AccumRenderer, Option<texmap::effects::renderer::Subframe>);

impl Workload for Accum {
    fn update(&mut self, slot: usize, extent: vk::Extent2D, _: u64) -> Result<()> {
        let sub = self.0.next_subframe();
        self.1 = Some(sub);
        self.0.update(slot, extent, sub)
    }
    fn declare<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        _: u64,
    ) -> Result<()> {
        let sub = self
            .1
            .ok_or_else(|| texmap::Error::Invalid("accumulation frame declared before its update".into()))?;
        if let Some(d) = self.0.frame(g, slot, extent, sub)? {
            g.export(d, Access::FragmentSampled);
        }
        Ok(())
    }
}

/// Timing of one workload: GPU ms per frame (sum of passes) and per pass, wall ms between
/// submissions, process CPU ms per frame.
struct Timing {
    gpu: (f64, f64),
    wall: (f64, f64),
    cpu_ms: f64,
    passes: Vec<(String, f64)>,
}

fn time(
    ctx: &Context,
    w: &mut dyn Workload,
    extent: vk::Extent2D,
    warmup: u32,
    frames: u32,
) -> Result<Timing> {
    let mut driver = FrameDriver::new(ctx, 2)?;
    let mut gpu = Vec::new();
    let mut per_pass: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut wall = Vec::new();
    let mut last = None;
    let mut cpu0 = 0.0;
    for n in 0..(warmup + frames) as u64 {
        if n == warmup as u64 {
            // Drain the warm-up frames still in flight first, so that the CPU window holds the
            // counted frames' work and nothing else (lavapipe executes on the CPU).
            driver.finish()?;
            cpu0 = process_cpu_ms();
        }
        let start = Instant::now();
        if let Some(prev) = last {
            // After the drain the ring has free slots: frames `warmup` and `warmup + 1` record
            // without waiting, so the first interval that holds a whole frame ends at
            // `warmup + 3`.
            if n > warmup as u64 + 2 {
                wall.push(start.duration_since(prev).as_secs_f64() * 1e3);
            }
        }
        last = Some(start);
        let t = driver
            .frame(|frame, g| {
                w.update(frame.slot, extent, frame.number)?;
                w.declare(g, frame.slot, extent, frame.number)
            })?
            .timings;
        if n > warmup as u64 + 1 {
            collect(&t, &mut gpu, &mut per_pass);
        }
    }
    let t = driver.finish()?;
    collect(&t, &mut gpu, &mut per_pass);
    let cpu_ms = (process_cpu_ms() - cpu0) / frames as f64;
    Ok(Timing {
        gpu: min_med(&gpu),
        wall: min_med(&wall),
        cpu_ms,
        passes: per_pass.into_iter().map(|(k, v)| (k, min_med(&v).1)).collect(),
    })
}

fn collect(t: &[PassTiming], gpu: &mut Vec<f64>, per_pass: &mut BTreeMap<String, Vec<f64>>) {
    if t.is_empty() {
        return;
    }
    gpu.push(t.iter().map(|p| p.ms).sum());
    let mut sums: BTreeMap<&str, f64> = BTreeMap::new();
    for p in t {
        *sums.entry(&p.name).or_default() += p.ms;
    }
    for (k, v) in sums {
        per_pass.entry(k.to_string()).or_default().push(v);
    }
}

/// Measures one configuration.
type Measure = Box<dyn Fn(&Context, &Sizes) -> Result<Row>>;

/// A measurement of one configuration.
struct Case {
    technique: &'static str,
    config: String,
    run: Measure,
}

/// Frames per measurement.
struct Sizes {
    warmup: u32,
    frames: u32,
}

fn row(technique: &str, config: &str, extent: vk::Extent2D, t: &Timing, error: f64, metric: &str) -> Row {
    Row {
        technique: technique.into(),
        config: config.into(),
        width: extent.width,
        height: extent.height,
        gpu_min: t.gpu.0,
        gpu_med: t.gpu.1,
        wall_min: t.wall.0,
        wall_med: t.wall.1,
        cpu_ms: t.cpu_ms,
        floor_ratio: f64::NAN,
        error,
        metric: metric.into(),
        passes: t
            .passes
            .iter()
            .map(|(k, v)| format!("{k}={v:.3}"))
            .collect::<Vec<_>>()
            .join(";"),
    }
}

const HD: vk::Extent2D = vk::Extent2D {
    width: 1280,
    height: 720,
};
const XGA: vk::Extent2D = vk::Extent2D {
    width: 1024,
    height: 768,
};

/// The time of one accumulated image of `n` sub-frames from the timing of an accumulation's
/// frames: the per-pass medians of a sub-frame's passes times `n`, plus the once-per-image passes
/// (the return and the display).
fn per_accumulated_image(t: &Timing, n: u32) -> Timing {
    let image_passes = ["accumulate return", "tonemap"];
    let sum = |once: bool| -> f64 {
        t.passes
            .iter()
            .filter(|p| image_passes.contains(&p.0.as_str()) == once)
            .map(|p| p.1)
            .sum()
    };
    let (once, sub) = (sum(true), sum(false));
    let sub_min = sub * t.gpu.0 / t.gpu.1.max(1e-9);
    let n = n as f64;
    Timing {
        gpu: (sub_min * n + once, sub * n + once),
        wall: (t.wall.0 * n, t.wall.1 * n),
        cpu_ms: t.cpu_ms * n,
        passes: t.passes.clone(),
    }
}

mod aa;
mod accumulation;
mod alpha_mips;
mod bump;
mod cascades;
mod culling;
mod ibl;
mod lightmap;
mod materials;
mod overhead;
mod parallax;
mod peers;
mod reflections;
mod shadows;
mod skinning;

// The display of a linear image and its mean FLIP, shared with the tests.

#[path = "../tests/common/flip.rs"]
mod flip;
use flip::{mean_flip, srgb8};

fn all_cases(quick: bool, peers: &Path, msaa_counts: &[u32]) -> Vec<Case> {
    let mut v = peers::floor_cases();
    v.extend(shadows::shadow_cases(quick));
    v.extend(shadows::bias_stability_cases(quick));
    v.extend(reflections::reflection_cases(quick));
    v.extend(accumulation::accumulation_cases(quick));
    v.extend(accumulation::precision_cases(quick));
    v.extend(bump::bump_cases(quick));
    v.extend(materials::material_cases(quick));
    v.extend(lightmap::lightmap_cases(quick));
    v.extend(alpha_mips::alpha_mips_cases(quick));
    v.extend(parallax::parallax_cases(quick));
    v.extend(ibl::ibl_cases(quick));
    v.extend(skinning::skinning_cases(quick));
    v.extend(cascades::cascade_cases(quick));
    v.extend(aa::aa_cases(quick, msaa_counts));
    v.extend(culling::cases(quick));
    v.extend(peers::peer_cases(peers.to_path_buf()));
    v
}

// ---------------------------------------------------------------------------------------------
// Charts

mod charts;

// ---------------------------------------------------------------------------------------------

fn main() -> std::process::ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            // Help and version exit 0, usage errors 64 (sysexits' EX_USAGE), as the samples.
            use clap::error::ErrorKind;
            let _ = e.print();
            return match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => std::process::ExitCode::SUCCESS,
                _ => std::process::ExitCode::from(64),
            };
        }
    };
    match run(&args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench: error: {e}");
            std::process::ExitCode::from(1)
        }
    }
}

fn run(args: &Args) -> Result<()> {
    let ctx = Context::new(&ContextDesc {
        app_name: "bench".into(),
        validation: false,
        device: args.device.clone(),
        // The process is the engine's: keep a CPU driver's per-frame memory mapped.
        host_heap: texmap::vk::HostHeap::Auto,
        ..Default::default()
    })?;
    let machine = format!(
        "{} ({}), {} CPU core(s)",
        ctx.info().name,
        ctx.info().driver,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    println!(
        "bench on {machine}{}",
        if args.quick { ", quick grid" } else { "" }
    );
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    let csv = args.out.join("results.csv");
    let mut rows: Vec<Row> = Vec::new();
    if !args.fresh {
        if let Ok(text) = std::fs::read_to_string(&csv) {
            rows = text.lines().skip(1).filter_map(Row::parse).collect();
        }
    }
    let sizes = if args.quick {
        Sizes { warmup: 2, frames: 4 }
    } else {
        Sizes {
            warmup: 4,
            frames: 12,
        }
    };
    let cases: Vec<Case> = all_cases(args.quick, &args.peers, &ctx.info().msaa_sample_counts())
        .into_iter()
        .filter(|c| {
            args.only.as_ref().is_none_or(|o| match o.contains('/') {
                true => format!("{}/{}", c.technique, c.config) == *o,
                false => c.technique.contains(o.as_str()),
            })
        })
        .collect();
    let total = cases.len();
    let start = Instant::now();
    for (i, case) in cases.iter().enumerate() {
        let key = format!("{}/{}", case.technique, case.config);
        if rows.iter().any(|r| r.key() == key) {
            continue;
        }
        let r = (case.run)(&ctx, &sizes).map_err(|e| Error::Invalid(format!("{key}: {e}")))?;
        rows.push(r);
        write_csv(&csv, &rows)?;
        let done = i + 1;
        let elapsed = start.elapsed().as_secs_f64();
        eprintln!(
            "[{done}/{total}] {key}  ({elapsed:.0} s, ETA {:.0} s)",
            elapsed / done as f64 * (total - done) as f64
        );
    }
    // Floor ratios: each timed row against the floor at its resolution.
    let floors: Vec<(u32, u32, f64)> = rows
        .iter()
        .filter(|r| r.technique == "floor")
        .map(|r| (r.width, r.height, r.gpu_med))
        .collect();
    for r in &mut rows {
        if let Some(f) = floors.iter().find(|f| f.0 == r.width && f.1 == r.height) {
            r.floor_ratio = r.gpu_med / f.2;
        }
    }
    write_csv(&csv, &rows)?;
    let overhead = if args.only.as_ref().is_none_or(|o| "graph".contains(o.as_str())) {
        overhead::graph_overhead(&ctx, args.quick)?
    } else {
        Vec::new()
    };
    let mut json = format!("{{\"machine\":{machine:?},\"quick\":{},\"rows\":[", args.quick);
    json.push_str(&rows.iter().map(Row::json).collect::<Vec<_>>().join(","));
    json.push_str("],\"graph_overhead\":[");
    json.push_str(
        &overhead
            .iter()
            .map(|o| {
                format!(
                    "{{\"frame\":{:?},\"declare_compile_us_min\":{:.2},\"declare_compile_us_median\":{:.2},\"allocations_per_frame\":{:.1},\"allocations_declare\":{:.1},\"allocations_compile\":{:.1},\"allocations_execute\":{:.1},\"passes\":{},\"barriers\":{}}}",
                    o.frame, o.declare_compile_us.0, o.declare_compile_us.1, o.allocations, o.phases[0], o.phases[1], o.phases[2], o.passes, o.barriers
                )
            })
            .collect::<Vec<_>>()
            .join(","),
    );
    json.push_str("]}");
    let jpath = args.out.join("results.json");
    texmap::error::write_atomic(&jpath, json.as_bytes())?;
    charts::write_all(&args.out, &rows, &machine)?;
    if args.only.as_ref().is_none_or(|o| "aa-edges".contains(o.as_str())) && !args.quick {
        aa::aa_crops(&ctx, &args.out.join("charts/aa-crops.png"))?;
    }
    print_summary(&rows, &overhead);
    println!(
        "bench: wrote {} rows, charts and JSON into {}",
        rows.len(),
        args.out.display()
    );
    Ok(())
}

fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let mut s = String::from(Row::HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.csv());
        s.push('\n');
    }
    // Atomic: an interrupted run leaves the last complete table, never a torn row.
    texmap::error::write_atomic(path, s.as_bytes())
}

fn print_summary(rows: &[Row], overhead: &[overhead::Overhead]) {
    println!("technique,config,gpu ms (min/median),wall ms (median),x floor,error");
    for r in rows {
        println!(
            "{},{},{:.2}/{:.2},{:.2},{:.2},{:.5} {}",
            r.technique, r.config, r.gpu_min, r.gpu_med, r.wall_med, r.floor_ratio, r.error, r.metric
        );
    }
    println!("graph overhead (declare + compile at 1280x720):");
    for o in overhead {
        println!(
            "  {:<24} {:8.1} / {:8.1} us (min / median), {:6.1} allocations per frame (declare {:.0}, compile {:.0}, execute {:.0}), {} passes, {} barriers",
            o.frame, o.declare_compile_us.0, o.declare_compile_us.1, o.allocations, o.phases[0], o.phases[1], o.phases[2], o.passes, o.barriers
        );
    }
}
