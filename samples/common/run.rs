//! The headless runner and `main` of every sample: context, frames in flight, the frame graph
//! (declare, compile, execute), readback of the last frame to PNG, and the exit status (non-zero
//! when anything failed or the validation layer reported anything); the windowed loop is
//! `window.rs`. Also the flags a sample does not read, and the reflection samples.
#![forbid(unsafe_code)]

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use texmap::frame::FrameDriver;
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::readback::Readback;
use texmap::passes::tonemap::DISPLAY_FORMAT;
use texmap::vk::{Context, ContextDesc};
use texmap::{Error, Result};

use crate::*;

/// Renders `args.frames` frames of `S` and writes the last one. Validation messages turn into an
/// [`Error::Validation`].
pub fn run<S: Sample>(args: &SampleArgs) -> Result<RunReport> {
    if args.windowed()? {
        return run_windowed::<S>(args);
    }
    if args.frames == Some(0) {
        return Err(Error::Invalid("--frames must be at least 1".into()));
    }
    let ctx = Context::new(&ContextDesc {
        app_name: S::NAME.to_string(),
        validation: args.validation || texmap::vk::validation_requested_by_env(),
        device: args.device.clone(),
        // The process is the engine's: keep a CPU driver's per-frame memory mapped.
        host_heap: texmap::vk::HostHeap::Auto,
        ..Default::default()
    })?;
    let report = match crate::quality::settle::<S>(&ctx, args) {
        Ok(settled) if settled.report_only => Ok(RunReport {
            quality_report: true,
            ..Default::default()
        }),
        Ok(settled) => render::<S>(&ctx, &settled.args, settled.follow),
        Err(e) => Err(e),
    };
    // Drop everything GPU-side before reading the final counts.
    ctx.wait_idle()?;
    let mut report = report?;
    report.validation = (ctx.messages().errors(), ctx.messages().warnings());
    ctx.messages().check()?;
    Ok(report)
}

#[cfg(feature = "window")]
fn run_windowed<S: Sample>(args: &SampleArgs) -> Result<RunReport> {
    crate::window::run::<S>(args)
}

#[cfg(not(feature = "window"))]
fn run_windowed<S: Sample>(_: &SampleArgs) -> Result<RunReport> {
    Err(Error::Unsupported(format!(
        "--window: {} was built without the `window` feature; run with --headless",
        S::NAME
    )))
}

/// Whether a display server is named in the environment (X11 or Wayland).
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

impl SampleArgs {
    /// Whether this run renders into a window: `--window`, or no `--headless` with a display set
    /// and the `window` feature built. `--window` without a display is an error that says so.
    pub fn windowed(&self) -> Result<bool> {
        if self.headless {
            return Ok(false);
        }
        if self.window {
            if !display_available() {
                return Err(Error::Unsupported(NO_DISPLAY.into()));
            }
            return Ok(true);
        }
        Ok(cfg!(feature = "window") && display_available())
    }
}

/// The error of `--window` without a display.
pub const NO_DISPLAY: &str =
    "--window: no display (DISPLAY and WAYLAND_DISPLAY are unset); run with --headless to render offscreen";

fn render<S: Sample>(
    ctx: &Context,
    args: &SampleArgs,
    follow: Option<(Vec<texmap::quality::Point>, usize, f64)>,
) -> Result<RunReport> {
    let extent = args.size;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/{}.png", S::NAME)));
    check_writable("--out", &out)?;
    if let Some(f) = &args.float_out {
        check_writable("--float-out", f)?;
    }
    let fif = args.frames_in_flight;
    let mut sample = S::new(ctx, args, fif)?;
    let path = orbit_path(args, &mut sample)?;
    let mut driver = FrameDriver::new(ctx, fif)?;
    let readbacks = (0..fif)
        .map(|i| Readback::new(ctx, &format!("readback slot {i}"), DISPLAY_FORMAT, extent))
        .collect::<Result<Vec<_>>>()?;
    let mut report = RunReport {
        output: args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("out/{}.png", S::NAME))),
        ..Default::default()
    };
    let mut last_slot = None;
    let mut last_start: Option<Instant> = None;
    let total = sample.frame_count(args);
    let mut progress = Progress::new(total, args.progress);
    let interrupt = Interrupt::install()?;
    // --budget-ms: the front the run steps along when the frame leaves the budget.
    let mut controller = follow.as_ref().map(|(front, at, budget)| {
        texmap::quality::Controller::new(front.iter().map(|p| p.ms).collect(), *at, *budget)
    });
    let run_start = Instant::now();
    for n in 0..total {
        if let Some(sig) = interrupt.signal() {
            report.interrupted = Some(sig);
            break;
        }
        report.frames = n + 1;
        let start = Instant::now();
        if let (Some(prev), true) = (last_start, args.timings) {
            push_bounded(
                &mut report.wall_ms,
                start.duration_since(prev).as_secs_f64() * 1e3,
            );
        }
        last_start = Some(start);
        let first = n == 0;
        let timings = driver
            .frame_inspect(
                |frame, g| {
                    let display = declare_frame(&mut sample, path.as_ref(), None, frame, g, extent)?;
                    if let Some(display) = display {
                        // Read back only what may be written out: the last frame, or every
                        // frame with --partial-ok (an interrupted run writes the last completed
                        // one). Other frames export the image, which keeps their passes.
                        if n + 1 == total || args.partial_ok {
                            readbacks[frame.slot].add(g, display);
                            last_slot = Some(frame.slot);
                        } else {
                            g.export(display, texmap::vk::Access::TransferSrc);
                        }
                    }
                    Ok(())
                },
                |compiled, ()| show_plan(args, compiled.plan(), first, n + 1 == total, n, &mut report.plan),
            )?
            .timings;
        // --budget-ms: the frame's GPU time (the wall time where the device has no timestamps).
        if let (Some(c), Some((front, _, budget))) = (&mut controller, &follow) {
            let ms = if timings.is_empty() {
                start.elapsed().as_secs_f64() * 1e3
            } else {
                timings.iter().map(|t| t.ms).sum()
            };
            if let Some(i) = c.observe(ms, start.duration_since(run_start).as_secs_f64()) {
                let chosen = &front[i];
                sayln!(
                    "quality: frame {n}: {ms:.2} ms against the {budget} ms budget: {}",
                    chosen.config.flags()
                );
                let next = crate::quality::with_config(args, &chosen.config)?;
                ctx.wait_idle()?;
                let camera = sample.camera().map(|c| *c);
                sample = S::new(ctx, &next, fif)?;
                if let (Some(c), Some(new)) = (camera, sample.camera()) {
                    *new = c;
                }
                report.quality_switches.push((n, chosen.config.flags()));
            }
        }
        // Per-frame timings only when asked for: a long run's memory stays flat.
        if args.timings && !timings.is_empty() && push_bounded(&mut report.gpu, timings) {
            report.timings_dropped += 1;
        }
        if args.timings && n == 3.min(total - 1) {
            report.allocations = Some((ctx.live_allocations().len(), 0));
        }
        progress.tick(n + 1);
    }
    let last = driver.finish()?;
    progress.done();
    if let Some((warm, _)) = report.allocations {
        ctx.collect_garbage()?;
        report.allocations = Some((warm, ctx.live_allocations().len()));
    }
    if args.timings && !last.is_empty() && push_bounded(&mut report.gpu, last) {
        report.timings_dropped += 1;
    }
    if report.interrupted.is_some() {
        // Stopped early: `--out` keeps what it held; with --partial-ok the last completed frame
        // goes to a file that says so.
        if let (true, Some(slot)) = (args.partial_ok, last_slot) {
            report.output = partial_path(&report.output);
            readbacks[slot].save_png(&report.output)?;
            if let (Some(path), Ok(Some(px))) = (&args.float_out, sample.float_image()) {
                texmap::effects::renderer::write_float_image(
                    &partial_path(path),
                    extent.width,
                    extent.height,
                    &px,
                )?;
            }
        } else {
            report.output = PathBuf::new();
        }
        return Ok(report);
    }
    let last_slot = last_slot.ok_or_else(|| Error::Invalid("no frame produced an image".into()))?;
    readbacks[last_slot].save_png(&report.output)?;
    if let Some(path) = &args.float_out {
        let px = sample.float_image()?.ok_or_else(|| {
            Error::Unsupported(format!("--float-out: {} has no linear image to write", S::NAME))
        })?;
        texmap::effects::renderer::write_float_image(path, extent.width, extent.height, &px)?;
    }
    sample.finish(args)?;
    if args.timings {
        print_timings(&report);
    }
    Ok(report)
}

/// `--plan` and `--dot`: the first frame's plan (kept in `first_plan` for the report) and, when
/// it differs, the last frame's (`n` counts from 0), the steady state where the caches saved
/// work (shadow maps, probes).
fn show_plan(
    args: &SampleArgs,
    plan: &texmap::graph::Plan,
    first: bool,
    last: bool,
    n: u32,
    first_plan: &mut String,
) -> Result<()> {
    if first {
        *first_plan = plan.to_text();
        if args.plan {
            say(format_args!("{first_plan}"));
        }
        if let Some(path) = &args.dot {
            texmap::error::write_atomic(path, plan.to_dot().as_bytes())?;
        }
    } else if args.plan && last {
        let text = plan.to_text();
        if text != *first_plan {
            say(format_args!("plan of the last frame ({}):\n{text}", n + 1));
        }
    }
    Ok(())
}

/// The flags given on the command line that `S` does not read, each with why (one warning line
/// each; the run goes on): accumulation flags on a sample that does not accumulate, `--env` and
/// `--env-faces` outside the reflection samples, reflection settings with reflections off, one
/// sample's own flags (`--objects`, `--edit-every`) on another.
pub fn ignored_flags<S: Sample>(m: &clap::ArgMatches, args: &SampleArgs) -> Vec<String> {
    use clap::parser::ValueSource;
    let ids = |cmd: clap::Command| -> Vec<(String, String)> {
        cmd.get_arguments()
            .filter_map(|a| Some((a.get_id().to_string(), a.get_long()?.to_string())))
            .collect()
    };
    let given = |id: &str| {
        m.try_get_raw(id).ok().flatten().is_some() && m.value_source(id) == Some(ValueSource::CommandLine)
    };
    let mut out = Vec::new();
    if !S::ACCUMULATES {
        for (id, long) in ids(<AccumArgs as clap::Args>::augment_args(clap::Command::new(
            "accum",
        ))) {
            if given(&id) {
                out.push(format!(
                    "--{long} ignored: {} accumulates nothing (it applies to accumulation_aa, motion_blur, depth_of_field, soft_shadows)",
                    S::NAME
                ));
            }
        }
    }
    let ibl = args.env.ibl.map_or(S::IBL, |t| t == Toggle::On);
    // An environment probe is captured by the reflection passes, which read their flags.
    let probe = ibl && matches!(args.env.env, Some(EnvSource::Probe(_)));
    let reflections = args
        .reflect
        .reflections
        .map_or(S::REFLECTS || probe, |t| t == Toggle::On);
    if given("env") || given("env_intensity") {
        let long = if given("env") { "env" } else { "env-intensity" };
        if S::ACCUMULATES && !S::REFLECTS {
            out.push(format!(
                "--{long} ignored: {} lights with the default sky (the environment applies to the reflection samples and to image-based lighting of the other lit samples)",
                S::NAME
            ));
        } else if !S::REFLECTS && !ibl && !reflections {
            out.push(format!(
                "--{long} ignored: the environment applies to the reflection samples and to image-based lighting (add --ibl on)"
            ));
        }
    }
    if !ibl {
        for (id, long) in [
            ("ibl_samples", "ibl-samples"),
            ("ibl_size", "ibl-size"),
            ("energy_compensation", "energy-compensation"),
            ("ibl_update", "ibl-update"),
        ] {
            if given(id) {
                out.push(format!(
                    "--{long} ignored: image-based lighting is off in {} (add --ibl on)",
                    S::NAME
                ));
            }
        }
    }
    for (id, long) in ids(<ReflectArgs as clap::Args>::augment_args(clap::Command::new(
        "reflect",
    ))) {
        if id == "reflections" || !given(&id) {
            continue;
        }
        if id == "env_faces" && !S::REFLECTS {
            out.push(format!(
                "--{long} ignored: the static environment applies to cube_reflection and sphere_mapping"
            ));
        } else if !reflections {
            out.push(format!(
                "--{long} ignored: reflections are off in {} (add --reflections on)",
                S::NAME
            ));
        }
    }
    // One sample's own flags.
    for (id, long, sample) in [
        ("objects", "objects", "many_objects"),
        ("edit_every", "edit-every", "dynamic_scene"),
        ("stream", "stream", "dynamic_scene"),
        ("upload_budget", "upload-budget", "dynamic_scene"),
    ] {
        if given(id) && S::NAME != sample {
            out.push(format!("--{long} ignored: it applies to {sample}"));
        }
    }
    out
}

/// Exit status of a command-line usage error (sysexits' EX_USAGE).
pub const EXIT_USAGE: u8 = 64;

/// Prints a command-line parse error (or the help / version it asked for) and returns its exit
/// status: 0 for help and version, [`EXIT_USAGE`] for a usage error.
pub fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    let _ = e.print();
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => ExitCode::SUCCESS,
        _ => ExitCode::from(EXIT_USAGE),
    }
}

/// `main` of a sample binary: parses arguments, runs, prints errors, maps them to exit codes
/// (0: ok, 1: error, 2: validation messages, 64: usage error).
pub fn main<S: Sample>() -> ExitCode {
    let _ = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).try_init();
    use clap::{CommandFactory as _, FromArgMatches as _};
    let matches = match SampleArgs::command().try_get_matches() {
        Ok(m) => m,
        Err(e) => return usage_error(e),
    };
    let mut args = match SampleArgs::from_arg_matches(&matches) {
        Ok(a) => a,
        Err(e) => return usage_error(e),
    };
    // The quality knobs given on the command line are kept as given.
    args.quality.explicit = texmap::quality::TECHNIQUES
        .iter()
        .flat_map(|t| t.knobs.iter())
        .filter(|k| {
            let id = k.flag.replace('-', "_");
            matches.value_source(&id) == Some(clap::parser::ValueSource::CommandLine)
        })
        .map(|k| k.flag.to_string())
        .collect();
    if let Err(e) = args.quality.mode() {
        let _ = writeln!(std::io::stderr(), "{}: error: {e}", S::NAME);
        return ExitCode::from(EXIT_USAGE);
    }
    for w in ignored_flags::<S>(&matches, &args) {
        let _ = writeln!(std::io::stderr(), "{}: warning: {w}", S::NAME);
    }
    match run::<S>(&args) {
        Ok(r) if r.interrupted.is_some() => {
            let sig = r.interrupted.unwrap_or(2);
            let name = if sig == 15 { "SIGTERM" } else { "SIGINT" };
            let what = if r.output.as_os_str().is_empty() {
                "nothing written (--partial-ok writes the last completed frame)".to_string()
            } else {
                format!("the last completed frame written to {}", r.output.display())
            };
            let _ = writeln!(
                std::io::stderr(),
                "{}: interrupted by {name} after {} frame(s); {what}",
                S::NAME,
                r.frames
            );
            ExitCode::from((128 + sig) as u8)
        }
        Ok(r) if r.quality_report => ExitCode::SUCCESS,
        Ok(r) => {
            if r.output.as_os_str().is_empty() {
                sayln!("{}: window closed", S::NAME);
            } else {
                sayln!("{}: wrote {}", S::NAME, r.output.display());
            }
            ExitCode::SUCCESS
        }
        Err(e @ Error::Validation { .. }) => {
            let _ = writeln!(std::io::stderr(), "{}: {e}", S::NAME);
            ExitCode::from(2)
        }
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "{}: error: {e}", S::NAME);
            ExitCode::from(1)
        }
    }
}

/// The reflection samples (`cube_reflection`, `sphere_mapping`): the embedded scene (mirror
/// sphere, and a mirror torus unless `SPHERE`, among circling boxes) or `--scene`, with the
/// reflection passes on; `SPHERE` makes the sphere map the default lookup.
pub struct ReflectionSample<const SPHERE: bool> {
    lit: texmap::passes::lit::LitRenderer,
    animate: bool,
    frame: crate::FrameOptions,
}

impl<const SPHERE: bool> Sample for ReflectionSample<SPHERE> {
    const NAME: &'static str = if SPHERE {
        "sphere_mapping"
    } else {
        "cube_reflection"
    };

    const REFLECTS: bool = true;

    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    fn new(ctx: &Context, args: &SampleArgs, fif: usize) -> Result<Self> {
        use texmap::passes::reflect::Lookup;
        let scene = args.scene_or(|| texmap::scene::procedural::reflection_demo(0.0, !SPHERE))?;
        let mut options = args.lit_options(true);
        let lookup = if SPHERE { Lookup::SphereMap } else { Lookup::Cube };
        options.reflections = args.reflect.settings(true, lookup);
        let lit = args.lit_renderer(ctx, scene, fif, options)?;
        Ok(Self {
            lit,
            animate: args.scene.is_none(),
            frame: crate::FrameOptions::new(ctx, args, fif)?,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        if self.animate {
            let posed = texmap::scene::procedural::reflection_demo(info.time, !SPHERE);
            for (o, p) in self.lit.scene.objects.iter_mut().zip(posed.objects) {
                o.transform = p.transform;
            }
        }
        self.lit.update(info.slot, info.extent)
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>> {
        crate::lit_frame(&self.lit, g, info.slot, info.extent, &self.frame).map(Some)
    }

    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        self.frame.float_image()
    }
}
