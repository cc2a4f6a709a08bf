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
//! Adding a technique: write a `fn my_cases(quick: bool) -> Vec<Case>` whose cases measure one
//! configuration each (see `shadow_cases`), and add it to `all_cases`.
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

/// The floor: clear colour and depth, one constant full-screen triangle.
struct Floor(texmap::vk::Pipeline);

impl Floor {
    fn new(ctx: &Context) -> Result<Self> {
        let mut d = texmap::vk::GraphicsPipelineDesc::new(
            "floor",
            &texmap::shaders::FULLSCREEN_VERT,
            Some(&texmap::shaders::FLOOR_FRAG),
        );
        d.color_formats = &[HDR_FORMAT];
        d.blend = &[texmap::vk::Blend::Off];
        d.depth_format = Some(texmap::passes::forward::DEPTH_FORMAT);
        d.depth_write = true;
        d.depth_compare = vk::CompareOp::LESS_OR_EQUAL;
        d.cull = vk::CullModeFlags::NONE;
        Ok(Self(ctx.create_graphics_pipeline(&d)?))
    }
}

impl Workload for Floor {
    fn update(&mut self, _: usize, _: vk::Extent2D, _: u64) -> Result<()> {
        Ok(())
    }
    fn declare<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, _: usize, e: vk::Extent2D, _: u64) -> Result<()> {
        let c = g.create_image("floor colour", GraphImageDesc::d2(HDR_FORMAT, e.width, e.height));
        let d = g.create_image(
            "floor depth",
            GraphImageDesc::d2(texmap::passes::forward::DEPTH_FORMAT, e.width, e.height),
        );
        let mut p = g.add_pass("floor", PassKind::Raster);
        let c = p.color(c, Load::Clear([0.0, 0.0, 0.0, 1.0]));
        p.depth(d, Load::Clear(1.0));
        let pipeline = &self.0;
        p.record(move |ctx| {
            ctx.cmd.bind_pipeline(pipeline);
            ctx.cmd.draw(3, 1, 0, 0);
            Ok(())
        });
        g.export(c, Access::FragmentSampled);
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

// ---------------------------------------------------------------------------------------------
// Techniques

fn shadow_error(ctx: &Context, scene: &Scene, st: ShadowSettings) -> Result<f64> {
    let (w, h) = (640, 360);
    let options = LitOptions {
        shadows: Some(st),
        view: ViewMode::Shadow,
        ..Default::default()
    };
    let img = render_rgba8_with(
        ctx,
        scene.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        options,
    )?;
    let bvh = Bvh::new(scene);
    let light = scene
        .lights
        .iter()
        .find(|l| l.casts_shadows())
        .ok_or_else(|| Error::Invalid("no shadow caster".into()))?;
    let r = shadow_reference(scene, &bvh, light, w, h);
    let vis: Vec<f32> = img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect();
    Ok(r.mean_error(&vis))
}

fn shadow_cases(quick: bool) -> Vec<Case> {
    let sizes: &[u32] = if quick {
        &[512, 2048]
    } else {
        &[512, 1024, 2048, 4096]
    };
    let filters: Vec<(&str, Filter)> = if quick {
        vec![("hw", Filter::Hardware2x2), ("pcf3", Filter::Pcf(3))]
    } else {
        vec![
            ("nearest", Filter::Nearest),
            ("hw", Filter::Hardware2x2),
            ("pcf3", Filter::Pcf(3)),
            ("pcf5", Filter::Pcf(5)),
            (
                "poisson16",
                Filter::Poisson {
                    taps: 16,
                    radius: 2.5,
                },
            ),
            ("pcss", Filter::Pcss { light_size: 0.02 }),
        ]
    };
    let biases: Vec<(&str, BiasMode)> = if quick {
        vec![("auto", BiasMode::Auto)]
    } else {
        vec![
            ("auto", BiasMode::Auto),
            ("normal1", BiasMode::NormalOffset { texels: 1.0 }),
            (
                "hw",
                BiasMode::Hardware {
                    constant: 2.0,
                    slope: 2.0,
                    clamp: 0.0,
                },
            ),
        ]
    };
    let mut out = Vec::new();
    for &size in sizes {
        for &(fname, filter) in &filters {
            for &(bname, bias) in &biases {
                let st = ShadowSettings {
                    size,
                    filter,
                    bias,
                    // The technique's cost is charted: its pass runs every frame.
                    update: texmap::passes::shadow::ShadowUpdate::EveryFrame,
                    ..Default::default()
                };
                out.push(Case {
                    technique: "shadows",
                    config: format!("{size}-{fname}-{bname}"),
                    run: Box::new(move |ctx, sz| {
                        let scene = procedural::shadow_demo(ShadowLight::Directional);
                        let options = LitOptions {
                            shadows: Some(st),
                            ..Default::default()
                        };
                        let mut w = Lit(LitRenderer::with_options(ctx, scene.clone(), 2, options)?);
                        let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                        let e = shadow_error(ctx, &scene, st)?;
                        Ok(row(
                            "shadows",
                            &format!("{size}-{fname}-{bname}"),
                            HD,
                            &t,
                            e,
                            "mean visibility error",
                        ))
                    }),
                });
            }
        }
    }
    out
}

fn bias_stability_cases(quick: bool) -> Vec<Case> {
    let elevations: &[f32] = if quick {
        &[60.0, 15.0]
    } else {
        &[90.0, 60.0, 45.0, 30.0, 15.0, 10.0, 5.0]
    };
    let biases = [
        ("none", BiasMode::None),
        (
            "hw",
            BiasMode::Hardware {
                constant: 2.0,
                slope: 2.0,
                clamp: 0.0,
            },
        ),
        ("normal1", BiasMode::NormalOffset { texels: 1.0 }),
        ("auto", BiasMode::Auto),
    ];
    let mut out = Vec::new();
    for &e in elevations {
        for (bname, bias) in biases {
            out.push(Case {
                technique: "bias-stability",
                config: format!("{bname}-{e}"),
                run: Box::new(move |ctx, _| {
                    // The shadow scene (boxes, a sphere, the ground) under a sun at elevation `e`.
                    let mut scene = procedural::shadow_demo(ShadowLight::Directional);
                    let er = e.to_radians();
                    scene.lights = vec![Light::sun(
                        Vec3::new(-er.cos() * 0.6, er.sin(), er.cos() * 0.8),
                        Vec3::ONE,
                    )];
                    // A 5x5 PCF kernel: a fixed bias must cover the kernel's reach at every slope.
                    let st = ShadowSettings {
                        size: 2048,
                        bias,
                        filter: Filter::Pcf(5),
                        ..Default::default()
                    };
                    let (w, h) = (320, 180);
                    let options = LitOptions {
                        shadows: Some(st),
                        view: ViewMode::Shadow,
                        ..Default::default()
                    };
                    let img = render_rgba8_with(
                        ctx,
                        scene.clone(),
                        vk::Extent2D { width: w, height: h },
                        1,
                        options,
                    )?;
                    // False shadowing: the mean darkening (1 − visibility) of pixels lit in truth,
                    // outside a 2-pixel edge band (partial acne under the kernel counts partly).
                    let bvh = Bvh::new(&scene);
                    let r = shadow_reference(&scene, &bvh, &scene.lights[0], w, h);
                    let band = r.edge_band(2);
                    let (mut dark, mut n) = (0.0f64, 0usize);
                    for i in 0..(w * h) as usize {
                        if r.background[i] || !r.light_facing[i] || band[i] || r.visibility[i] < 0.5 {
                            continue;
                        }
                        n += 1;
                        dark += 1.0 - img[i * 4] as f64 / 255.0;
                    }
                    let false_rate = dark / n.max(1) as f64;
                    let t = Timing {
                        gpu: (f64::NAN, f64::NAN),
                        wall: (f64::NAN, f64::NAN),
                        cpu_ms: f64::NAN,
                        passes: Vec::new(),
                    };
                    Ok(row(
                        "bias-stability",
                        &format!("{bname}-{e}"),
                        vk::Extent2D { width: w, height: h },
                        &t,
                        false_rate,
                        "mean false shadowing",
                    ))
                }),
            });
        }
    }
    out
}

/// Wrong mirror pixels (unlit, vs the CPU mirror tracer) of a sphere reflecting a box that moved
/// every frame, after `frames` frames (stale faces show under round-robin).
fn reflection_error(ctx: &Context, st: ReflectionSettings) -> Result<f64> {
    let size = 96;
    let extent = vk::Extent2D {
        width: size,
        height: size,
    };
    let mut scene = Scene::default();
    let sm = scene.add_mesh(procedural::uv_sphere(1.0, 64, 32));
    let mm = scene.add_material(Material {
        base_color: Vec4::ONE,
        ..procedural::mirror_material("mirror", Vec3::ONE)
    });
    scene.add_object("mirror", sm, mm, Mat4::IDENTITY);
    let bm = scene.add_mesh(procedural::cuboid(Vec3::splat(0.8)));
    let bmat = scene.add_material(Material::color("box", Vec3::new(0.8, 0.2, 0.2), 0.5));
    scene.add_object("box", bm, bmat, Mat4::IDENTITY);
    scene.camera = Camera {
        eye: Vec3::new(0.0, 0.0, 5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 30f32.to_radians(),
        near: 0.05,
        far: 50.0,
    };
    let pose = |f: u32| Mat4::from_translation(Vec3::new(0.9, 0.2 + 0.15 * f as f32, 0.4).normalize() * 2.5);
    let options = LitOptions {
        shadows: None,
        view: ViewMode::Unlit,
        reflections: Some(st),
        ..Default::default()
    };
    let mut lit = LitRenderer::with_options(ctx, scene.clone(), 2, options)?;
    let mut driver = FrameDriver::new(ctx, 2)?;
    let rb = [
        Readback::new(ctx, "r0", HDR_FORMAT, extent)?,
        Readback::new(ctx, "r1", HDR_FORMAT, extent)?,
    ];
    let frames = 6;
    let mut last = 0;
    for f in 0..frames {
        lit.scene.objects[1].transform = pose(f);
        last = driver
            .frame(|frame, g| {
                lit.update(frame.slot, extent)?;
                let Shaded::Hdr(h) = lit.shaded(g, frame.slot, extent)? else {
                    return Err(Error::Invalid("unexpected display".into()));
                };
                rb[frame.slot].add(g, h);
                Ok(frame.slot)
            })?
            .value;
    }
    driver.finish()?;
    let px = rb[last].rgba_f32()?;
    scene.objects[1].transform = pose(frames - 1);
    let bvh = Bvh::new(&scene);
    let reference = mirror_reference(&scene, &bvh, size, size, 1, &|_| Vec3::ZERO);
    let (mut bad, mut n) = (0usize, 0usize);
    for (i, r) in reference.iter().enumerate() {
        if r.path[0] != Some(0) || r.path[1] == Some(0) {
            continue;
        }
        n += 1;
        let c = Vec3::new(px[i * 4], px[i * 4 + 1], px[i * 4 + 2]);
        bad += usize::from((c - r.color).abs().max_element() > 0.1);
    }
    Ok(bad as f64 / n.max(1) as f64)
}

fn reflection_cases(quick: bool) -> Vec<Case> {
    let faces: &[u32] = if quick { &[64, 256] } else { &[64, 128, 256, 512] };
    let policies: Vec<(&str, UpdatePolicy, CubeMode)> = if quick {
        vec![
            ("every-layered", UpdatePolicy::EveryFrame, CubeMode::Layered),
            ("rr2", UpdatePolicy::RoundRobin(2), CubeMode::SixPasses),
        ]
    } else {
        vec![
            ("every-layered", UpdatePolicy::EveryFrame, CubeMode::Layered),
            ("every-six", UpdatePolicy::EveryFrame, CubeMode::SixPasses),
            ("rr1", UpdatePolicy::RoundRobin(1), CubeMode::SixPasses),
            ("rr2", UpdatePolicy::RoundRobin(2), CubeMode::SixPasses),
            ("rr3", UpdatePolicy::RoundRobin(3), CubeMode::SixPasses),
        ]
    };
    let mut out = Vec::new();
    for &face_size in faces {
        for &(pname, policy, mode) in &policies {
            let config = format!("{face_size}-{pname}");
            out.push(Case {
                technique: "reflections",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let st = ReflectionSettings {
                        face_size,
                        policy,
                        mode,
                        ..Default::default()
                    };
                    let options = LitOptions {
                        shadows: Some(ShadowSettings::default()),
                        reflections: Some(st),
                        ..Default::default()
                    };
                    let mut w = Animated(LitRenderer::with_options(
                        ctx,
                        procedural::reflection_demo(0.0, true),
                        2,
                        options,
                    )?);
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    let e = reflection_error(ctx, st)?;
                    Ok(row("reflections", &config, HD, &t, e, "wrong mirror pixels"))
                }),
            });
        }
    }
    out
}

/// The embedded reflection scene with its boxes circling (so every policy has work to do).
struct Animated(LitRenderer);

impl Workload for Animated {
    fn update(&mut self, slot: usize, extent: vk::Extent2D, n: u64) -> Result<()> {
        let posed = procedural::reflection_demo(n as f32 / 60.0, true);
        for (o, p) in self.0.scene.objects.iter_mut().zip(posed.objects) {
            o.transform = p.transform;
        }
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

/// Edge RMSE against the exact coverage of a half-plane (the accumulation test's measure).
fn edge_rmse(ctx: &Context, pattern: Pattern, n: u32) -> Result<f64> {
    const S: u32 = 64;
    let rot = Mat4::from_rotation_y(17f32.to_radians());
    let cam = Camera {
        eye: Vec3::new(0.0, 4.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: 45f32.to_radians(),
        near: 0.05,
        far: 100.0,
    };
    let mut scene = Scene {
        camera: cam,
        ..Default::default()
    };
    let m = scene.add_material(Material {
        base_color: Vec4::ONE,
        ..Material::color("white", Vec3::ONE, 0.5)
    });
    let k = scene.add_mesh(procedural::plane(40.0, 1));
    scene.add_object(
        "half plane",
        k,
        m,
        rot * Mat4::from_translation(Vec3::new(20.0, 0.0, 0.0)),
    );
    let vp = cam.projection(1.0) * cam.view();
    let px = |p: Vec3| {
        let q = vp.project_point3(p);
        glam::Vec2::new((q.x + 1.0) * 0.5 * S as f32, (q.y + 1.0) * 0.5 * S as f32)
    };
    let a = px(rot.transform_point3(Vec3::new(0.0, 0.0, -1.0)));
    let b = px(rot.transform_point3(Vec3::new(0.0, 0.0, 1.0)));
    let inside = px(rot.transform_point3(Vec3::X));
    let dir = (b - a).normalize();
    let mut nrm = glam::Vec2::new(-dir.y, dir.x);
    if nrm.dot(inside - a) < 0.0 {
        nrm = -nrm;
    }
    let settings = AccumSettings {
        samples: n,
        pattern,
        ..Default::default()
    };
    let options = LitOptions {
        view: ViewMode::Unlit,
        ..Default::default()
    };
    let img = render_accumulated(
        ctx,
        scene,
        vk::Extent2D { width: S, height: S },
        options,
        settings,
    )?;
    let (mut sum, mut count) = (0.0f64, 0usize);
    for y in 0..S {
        for x in 0..S {
            let c = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            if nrm.dot(c - a).abs() > 1.5 {
                continue;
            }
            let cov = texmap::reference::half_plane_coverage(x as f32, y as f32, a, nrm);
            sum += ((img[((y * S + x) * 4) as usize] - cov) as f64).powi(2);
            count += 1;
        }
    }
    Ok((sum / count.max(1) as f64).sqrt())
}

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

fn accumulation_cases(quick: bool) -> Vec<Case> {
    let counts: &[u32] = if quick { &[1, 16] } else { &[1, 4, 16, 64, 256] };
    let patterns = [
        ("grid", Pattern::Grid),
        ("halton", Pattern::Halton),
        ("random", Pattern::Random),
    ];
    let mut out = Vec::new();
    for &n in counts {
        for (pname, pattern) in patterns {
            let config = format!("{n}-{pname}");
            out.push(Case {
                technique: "accumulation",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    // Time per accumulated image: the measured sub-frame times N, plus one return
                    // and display (sub-frames cost the same for every pattern).
                    let settings = AccumSettings {
                        // Images of `warmup` sub-frames: the warm-up covers the first return and display
                        // (llvmpipe compiles shaders on first use), the measured frames hold several.
                        samples: sz.warmup.max(2),
                        pattern,
                        ..Default::default()
                    };
                    let options = LitOptions {
                        shadows: Some(ShadowSettings::default()),
                        ..Default::default()
                    };
                    let scene = procedural::shadow_demo(ShadowLight::Directional);
                    let mut w = Accum(
                        AccumRenderer::new(ctx, scene, 2, options, settings, HD, false)?,
                        None,
                    );
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    let e = edge_rmse(ctx, pattern, n)?;
                    let scaled = per_accumulated_image(&t, n);
                    Ok(row("accumulation", &config, HD, &scaled, e, "edge RMSE"))
                }),
            });
        }
    }
    out
}

/// Max error in 8-bit codes of N copies of 254/255 added with weight 1/N (the precision test).
fn precision_error(ctx: &Context, format: AccumFormat, n: u32) -> Result<f64> {
    let size = vk::Extent2D { width: 4, height: 4 };
    let target = vk::Format::R32G32B32A32_SFLOAT;
    let acc = Accumulator::new(ctx, format, target)?;
    let rb = Readback::new(ctx, "precision", target, size)?;
    let mut driver = FrameDriver::with_timed_passes(ctx, 1, 4)?;
    let v = 254.0f32 / 255.0;
    driver.frame(|_, g| {
        let src = g.create_image("constant", GraphImageDesc::d2(target, 4, 4));
        let src: ImageHandle = {
            let mut p = g.add_pass("constant", PassKind::Raster);
            let h = p.color(src, Load::Clear([v, v, v, 1.0]));
            p.record(|_| Ok(()));
            h
        };
        let ops: Vec<AccumOp> = (0..n)
            .map(|_| AccumOp::Add {
                source: src,
                weight: 1.0 / n as f32,
            })
            .collect();
        let (buf, _) = acc.apply(g, "accum", size, &ops);
        let out = acc.return_scaled(g, buf, GraphImageDesc::d2(target, 4, 4), 1.0);
        rb.add(g, out);
        Ok(())
    })?;
    driver.finish()?;
    let px = rb.rgba_f32()?;
    Ok(px
        .chunks_exact(4)
        .map(|p| ((p[0] - v).abs() * 255.0) as f64)
        .fold(0.0, f64::max))
}

fn precision_cases(quick: bool) -> Vec<Case> {
    let counts: &[u32] = if quick {
        &[16, 256, 1024]
    } else {
        &[1, 16, 64, 256, 257, 1024, 4096]
    };
    let mut out = Vec::new();
    for (fname, format) in [
        ("rgba32f", AccumFormat::Rgba32F),
        ("rgba16f", AccumFormat::Rgba16F),
        ("rgba16unorm", AccumFormat::Rgba16Unorm),
    ] {
        for &n in counts {
            out.push(Case {
                technique: "accumulation-precision",
                config: format!("{fname}-{n}"),
                run: Box::new(move |ctx, _| {
                    let e = precision_error(ctx, format, n)?;
                    let t = Timing {
                        gpu: (f64::NAN, f64::NAN),
                        wall: (f64::NAN, f64::NAN),
                        cpu_ms: f64::NAN,
                        passes: Vec::new(),
                    };
                    Ok(row(
                        "accumulation-precision",
                        &format!("{fname}-{n}"),
                        vk::Extent2D { width: 4, height: 4 },
                        &t,
                        e,
                        "max error (8-bit codes)",
                    ))
                }),
            });
        }
    }
    out
}

fn floor_cases() -> Vec<Case> {
    [HD, XGA]
        .into_iter()
        .map(|e| Case {
            technique: "floor",
            config: format!("{}x{}", e.width, e.height),
            run: Box::new(move |ctx, sz| {
                let mut w = Floor::new(ctx)?;
                let t = time(ctx, &mut w, e, sz.warmup, sz.frames)?;
                Ok(row(
                    "floor",
                    &format!("{}x{}", e.width, e.height),
                    e,
                    &t,
                    f64::NAN,
                    "none",
                ))
            }),
        })
        .collect()
}

fn peer_cases(peers: PathBuf) -> Vec<Case> {
    type Make = fn() -> Scene;
    let b_options = LitOptions {
        shadows: Some(ShadowSettings {
            size: 2048,
            format: DepthFormat::D16,
            filter: Filter::Pcf(3),
            ..Default::default()
        }),
        ..Default::default()
    };
    let list: Vec<(&'static str, Make, vk::Extent2D, LitOptions)> = vec![
        (
            "a-plane-4-cubes-2-spots",
            procedural::peer_plane_and_cubes,
            XGA,
            LitOptions {
                shadows: Some(ShadowSettings {
                    size: 512,
                    format: DepthFormat::D32,
                    filter: Filter::Hardware2x2,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ),
        ("b-54k-spot", procedural::peer_54k, HD, b_options),
        // Not a peer scene: (b)'s shading over every pixel once, without the spheres (a bound).
        ("b-screen", procedural::peer_54k_screen, HD, b_options),
        (
            "c-point-cube-1024",
            procedural::peer_point_light,
            HD,
            LitOptions {
                shadows: Some(ShadowSettings {
                    size: 1024,
                    format: DepthFormat::D32,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ),
        (
            "d-mirror-sphere-256",
            procedural::peer_mirror_sphere,
            XGA,
            LitOptions {
                reflections: Some(ReflectionSettings {
                    face_size: 256,
                    lookup: Lookup::Cube,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ),
    ];
    list.into_iter()
        .map(|(name, make, extent, options)| {
            let peers = peers.clone();
            Case {
                technique: "peers",
                config: name.to_string(),
                run: Box::new(move |ctx, sz| {
                    let scene = make();
                    texmap::scene::export::write_gltf(&scene, &peers.join(format!("{name}.gltf")))?;
                    let tris = scene.triangles();
                    let mut w = Lit(LitRenderer::with_options(ctx, scene, 2, options)?);
                    let t = time(ctx, &mut w, extent, sz.warmup, sz.frames)?;
                    let mut r = row("peers", name, extent, &t, f64::NAN, &format!("{tris} triangles"));
                    r.metric = format!("{tris} triangles");
                    Ok(r)
                }),
            }
        })
        .collect()
}

/// Mean angle (degrees) between the shaded normals of the bump sample's plane, seen from above
/// at 256², and the analytic n − S∇h of its height field h = 0.5 + 0.25 sin(2π·4u) sin(2π·4v).
fn bump_error(ctx: &Context, scene: &Scene, scale: f32) -> Result<f64> {
    let (w, h) = (256, 256);
    let mut scene = scene.clone();
    scene.camera = Camera {
        eye: Vec3::new(0.0, 4.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: 50f32.to_radians(),
        near: 0.05,
        far: 16.0,
    };
    let options = LitOptions {
        view: ViewMode::Normal,
        ..Default::default()
    };
    let px = texmap::passes::lit::render_linear(
        ctx,
        scene.clone(),
        vk::Extent2D { width: w, height: h },
        1,
        options,
    )?;
    let (a, f, size) = (0.25f32, 4.0f32, 4.0f32);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for y in 0..h {
        for x in 0..w {
            let (o, d) = texmap::reference::camera_ray(&scene.camera, w, h, x, y);
            let p = o + d * (-o.y / d.y);
            let (u, v) = ((p.x + size / 2.0) / size, (p.z + size / 2.0) / size);
            if !(0.03..=0.97).contains(&u) || !(0.03..=0.97).contains(&v) {
                continue;
            }
            let truth = texmap::reference::sine_bump_normal(u, v, a, f, size, scale);
            let i = ((y * w + x) * 4) as usize;
            let got = Vec3::new(px[i], px[i + 1], px[i + 2]).normalize();
            sum += got.dot(truth).clamp(-1.0, 1.0).acos().to_degrees() as f64;
            n += 1;
        }
    }
    Ok(sum / n.max(1) as f64)
}

fn bump_cases(quick: bool) -> Vec<Case> {
    use texmap::scene::BumpDiff;
    let grid: Vec<(u32, bool)> = if quick {
        vec![(256, true)]
    } else {
        vec![(64, true), (256, false), (256, true), (1024, true)]
    };
    let mut out = Vec::new();
    for (res, bits16) in grid {
        for (dname, diff) in [
            ("none", None),
            ("forward", Some(BumpDiff::Forward)),
            ("central", Some(BumpDiff::Central)),
            ("screen", Some(BumpDiff::Screen)),
        ] {
            if dname == "none" && (res, bits16) != (256, true) {
                continue;
            }
            let config = format!("{dname}-{res}-{}bit", if bits16 { 16 } else { 8 });
            out.push(Case {
                technique: "bump",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let scale = 0.08;
                    let height = procedural::sine_height_texture(res, 4.0, 0.25, bits16);
                    let mut scene =
                        procedural::bump_demo(Some(height), if diff.is_some() { scale } else { 0.0 });
                    scene.objects.truncate(1);
                    for m in &mut scene.materials {
                        m.bump_diff = diff.unwrap_or_default();
                    }
                    let e = bump_error(ctx, &scene, scale)?;
                    let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    Ok(row("bump", &config, HD, &t, e, "mean normal error (degrees)"))
                }),
            });
        }
    }
    out
}

/// A point light over the light-map scene's 6 x 6 floor: the largest relative error of the map
/// as the renderer reads it (bilinear between texel centres) against E = I cosθ / d², over a
/// grid three times finer than the texels that avoids their centres, two texels inside the edge;
/// and the bake's wall time in ms.
fn lightmap_error(res: u32, samples: u32) -> Result<(f64, f64)> {
    let mut scene = procedural::lightmap_demo();
    scene.objects.truncate(1);
    scene.lights.truncate(1);
    let settings = texmap::bake::BakeSettings {
        resolution: res,
        samples,
        ..Default::default()
    };
    let bvh = Bvh::new(&scene);
    let start = Instant::now();
    let map = texmap::bake::bake_object(&scene, &bvh, 0, &[0], &[], &settings)?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let Light::Point { position, color, .. } = scene.lights[0] else {
        return Err(Error::Invalid(
            "the light-map scene's light is a point light".into(),
        ));
    };
    let mut worst = 0.0f64;
    let n = res * 3;
    for j in 6..n - 6 {
        for i in 6..n - 6 {
            // UV1 = UV0 over the 6 x 6 plane: u along +X, v along +Z.
            let (u, v) = ((i as f32 + 0.37) / n as f32, (j as f32 + 0.61) / n as f32);
            let p = Vec3::new(-3.0 + 6.0 * u, 0.0, -3.0 + 6.0 * v);
            let d = position - p;
            let e = color.x * d.normalize().y / d.length_squared();
            let got = map.sample(glam::Vec2::new(u, v))[0];
            worst = worst.max(((got - e) / e).abs() as f64);
        }
    }
    Ok((worst, ms))
}

fn lightmap_cases(quick: bool) -> Vec<Case> {
    let grid: &[(u32, u32)] = if quick {
        &[(64, 1), (256, 4)]
    } else {
        &[
            (16, 1),
            (32, 1),
            (64, 1),
            (64, 4),
            (128, 4),
            (256, 1),
            (256, 4),
            (512, 4),
            (512, 16),
        ]
    };
    let mut out: Vec<Case> = grid
        .iter()
        .map(|&(res, samples)| {
            let config = format!("{res}-s{samples}");
            Case {
                technique: "lightmap",
                config: config.clone(),
                run: Box::new(move |_, _| {
                    let (e, ms) = lightmap_error(res, samples)?;
                    let t = Timing {
                        gpu: (f64::NAN, f64::NAN),
                        wall: (ms, ms),
                        cpu_ms: ms,
                        passes: Vec::new(),
                    };
                    Ok(row(
                        "lightmap",
                        &config,
                        vk::Extent2D {
                            width: res,
                            height: res,
                        },
                        &t,
                        e,
                        "max relative error of the bilinear map vs I cos/d^2",
                    ))
                }),
            }
        })
        .collect();
    // The frame: the floor lit live by the point light, or by its light map.
    for baked in [false, true] {
        let config = if baked { "frame-baked" } else { "frame-live" };
        out.push(Case {
            technique: "lightmap-frame",
            config: config.into(),
            run: Box::new(move |ctx, sz| {
                let mut scene = procedural::lightmap_demo();
                if baked {
                    let settings = texmap::bake::BakeSettings::default();
                    let lights = texmap::bake::baked_lights(&scene);
                    let mut maps = texmap::bake::bake_scene(&scene, &lights, &[], &settings, &|_| {})?;
                    maps.retain(|(o, _)| *o == 0);
                    texmap::bake::apply_light_maps(&mut scene, &maps)?;
                } else {
                    scene.light_bake.clear();
                }
                let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                Ok(row("lightmap-frame", config, HD, &t, f64::NAN, "none"))
            }),
        });
    }
    out
}

/// Kept fraction of a foliage cut-out (MASK 0.5) drawn `minify` times smaller than its 512²
/// texture, against its level-0 coverage: |kept − level 0| / level 0.
fn alpha_coverage_error(ctx: &Context, mips: texmap::scene::AlphaMips, minify: u32) -> Result<f64> {
    use texmap::scene::{AlphaMode, SamplerInfo, Wrap};
    let leaves = procedural::leaf_texture(512, 24.0);
    let c0 = texmap::scene::mips::coverage(&leaves.rgba8, 0.5, 1.0) as f64;
    let mut b = procedural::SceneBuilder::new();
    let tex = b.texture(
        leaves,
        SamplerInfo {
            wrap: [Wrap::Clamp; 2],
            ..Default::default()
        },
    );
    let m = b.material(Material {
        base_color: Vec4::ONE,
        base_color_texture: Some(tex),
        alpha_mode: AlphaMode::Mask,
        alpha_mips: mips,
        ..Default::default()
    });
    let p = b.mesh(procedural::plane(1.0, 1));
    b.object("card", p, m, Mat4::IDENTITY);
    let mut scene = b.build();
    let fov = 40f32.to_radians();
    scene.camera = Camera {
        eye: Vec3::new(0.0, 0.5 / (fov * 0.5).tan(), 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: fov,
        near: 0.05,
        far: 10.0,
    };
    let size = (512 / minify).max(1);
    let options = LitOptions {
        view: ViewMode::Unlit,
        ..Default::default()
    };
    let px = texmap::passes::lit::render_linear(
        ctx,
        scene,
        vk::Extent2D {
            width: size,
            height: size,
        },
        1,
        options,
    )?;
    let kept = px.chunks_exact(4).filter(|p| p[1] > 0.02).count() as f64 / (size * size) as f64;
    Ok((kept - c0).abs() / c0)
}

fn alpha_mips_cases(quick: bool) -> Vec<Case> {
    use texmap::scene::AlphaMips;
    let minify: &[u32] = if quick { &[16] } else { &[1, 2, 4, 8, 16, 32] };
    let mut out = Vec::new();
    for (name, mips) in [("plain", AlphaMips::Plain), ("coverage", AlphaMips::Coverage)] {
        for &k in minify {
            let config = format!("{name}-{k}x");
            out.push(Case {
                technique: "alpha-mips",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let e = alpha_coverage_error(ctx, mips, k)?;
                    let mut scene = procedural::opacity_demo();
                    for m in &mut scene.materials {
                        m.alpha_mips = mips;
                    }
                    let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    Ok(row("alpha-mips", &config, HD, &t, e, "relative coverage error"))
                }),
            });
        }
    }
    out
}

/// Per pixel, the exact height-field coordinates (None: no hit).
type UvTruth = std::sync::Arc<Vec<Option<glam::Vec2>>>;

/// The exact height-field coordinates of the parallax plane seen from `angle` at 192², cached
/// per angle (the CPU march is the slow part of a row).
fn parallax_truth(angle: u32) -> Result<UvTruth> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<u32, UvTruth>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(t) = cache
        .lock()
        .map_err(|_| Error::Invalid("truth cache".into()))?
        .get(&angle)
    {
        return Ok(t.clone());
    }
    let scene = procedural::parallax_plane(
        procedural::relief_test_height(256),
        0.05,
        Default::default(),
        angle as f32,
    );
    let truth = Arc::new(texmap::reference::parallax::height_field_uv(
        &scene,
        &Bvh::new(&scene),
        0,
        192,
        192,
        true,
    )?);
    cache
        .lock()
        .map_err(|_| Error::Invalid("truth cache".into()))?
        .insert(angle, truth.clone());
    Ok(truth)
}

fn parallax_cases(quick: bool) -> Vec<Case> {
    use texmap::scene::{Parallax, ParallaxMode};
    let p = |mode, steps, binary_steps| Parallax {
        mode,
        steps,
        binary_steps,
        clip: true,
        ..Default::default()
    };
    let mut configs: Vec<(String, Parallax)> = vec![
        ("none".into(), p(ParallaxMode::None, 0, 0)),
        ("offset".into(), p(ParallaxMode::Offset, 0, 0)),
        ("limited".into(), p(ParallaxMode::Limited, 0, 0)),
    ];
    for n in [8, 16, 32, 64] {
        configs.push((format!("steep-{n}"), p(ParallaxMode::Steep, n, 0)));
        configs.push((format!("pom-{n}"), p(ParallaxMode::Occlusion, n, 0)));
        configs.push((format!("relief-{n}+6"), p(ParallaxMode::Relief, n, 6)));
    }
    configs.push(("pom-auto8-32".into(), p(ParallaxMode::Occlusion, 0, 0)));
    let angles: &[u32] = if quick { &[60] } else { &[30, 60, 75] };
    if quick {
        configs.retain(|(n, _)| ["offset", "pom-32", "relief-32+6"].contains(&n.as_str()));
    }
    let mut out = Vec::new();
    for &angle in angles {
        for (name, par) in &configs {
            let config = format!("{name}-{angle}deg");
            let par = *par;
            out.push(Case {
                technique: "parallax",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let scene = procedural::parallax_plane(
                        procedural::relief_test_height(256),
                        0.05,
                        par,
                        angle as f32,
                    );
                    let truth = parallax_truth(angle)?;
                    let options = LitOptions {
                        view: ViewMode::Uv,
                        ..Default::default()
                    };
                    let px = texmap::passes::lit::render_linear(
                        ctx,
                        scene.clone(),
                        vk::Extent2D {
                            width: 192,
                            height: 192,
                        },
                        1,
                        options,
                    )?;
                    let mut errs: Vec<f32> = px
                        .chunks_exact(4)
                        .zip(truth.iter())
                        .filter_map(|(q, t)| match (q[2] > 0.5, t) {
                            (true, Some(t)) => Some((glam::Vec2::new(q[0], q[1]) - *t).length() * 256.0),
                            _ => None,
                        })
                        .collect();
                    errs.sort_by(f32::total_cmp);
                    let p95 = errs.get(errs.len() * 95 / 100).copied().unwrap_or(f32::NAN) as f64;
                    let mut w = Lit(LitRenderer::new(ctx, scene, 2)?);
                    let t = time(ctx, &mut w, HD, sz.warmup, sz.frames)?;
                    Ok(row(
                        "parallax",
                        &config,
                        HD,
                        &t,
                        p95,
                        "p95 uv error (texels of 256^2)",
                    ))
                }),
            });
        }
    }
    out
}

/// The relative RMSE (luminance) of the prefiltered cube's mip `mip` against the brute-force
/// prefiltered texel: a unit metal sphere with F0 = 1 at that mip's roughness in the specular
/// view (which then shows the prefiltered radiance itself), the CPU casting the same pixel rays.
fn ibl_error(
    ctx: &Context,
    env_face: u32,
    settings: texmap::passes::ibl::IblSettings,
    mip: u32,
) -> Result<f64> {
    use glam::DVec3;
    use texmap::passes::ibl::{mip_roughness, prefiltered_mips};
    use texmap::reference::ibl::{prefiltered, CubeEnv};
    let face = settings.face_size.min(env_face);
    let r = mip_roughness(mip, prefiltered_mips(face));
    let mut b = procedural::SceneBuilder::new();
    b.camera(Camera {
        eye: Vec3::new(0.0, 0.4, 3.2),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y: 45f32.to_radians(),
        near: 0.1,
        far: 10.0,
    });
    let m = b.material(Material {
        name: "probe".into(),
        base_color: Vec4::ONE,
        metallic: 1.0,
        roughness: r,
        ..Default::default()
    });
    let sphere = b.mesh(procedural::uv_sphere(1.0, 128, 64));
    b.object("sphere", sphere, m, Mat4::IDENTITY);
    let scene = b.build();
    let env = texmap::passes::reflect::Environment::from_fn(
        ctx,
        "sky",
        env_face,
        texmap::passes::reflect::sky_color,
    )?;
    let extent = vk::Extent2D {
        width: 96,
        height: 96,
    };
    let options = LitOptions {
        view: ViewMode::IblSpecular,
        ibl: Some(settings),
        ..Default::default()
    };
    let img = texmap::passes::lit::render_linear_lit_by(ctx, scene.clone(), extent, 2, options, Some(env))?;
    let cpu = CubeEnv::from_fn(env_face, |d| {
        texmap::passes::reflect::sky_color(d.as_vec3()).as_dvec3()
    });
    let bvh = Bvh::new(&scene);
    let lum = |c: DVec3| c.dot(DVec3::new(0.2126, 0.7152, 0.0722));
    let (mut se, mut sum, mut n) = (0.0, 0.0, 0usize);
    for y in (0..extent.height).step_by(3) {
        for x in (0..extent.width).step_by(3) {
            let (o, d) = texmap::reference::camera_ray(&scene.camera, extent.width, extent.height, x, y);
            let Some(hit) = bvh.closest(o, d, f32::MAX) else {
                continue;
            };
            let nn = hit.shading_normal.as_dvec3().normalize();
            let v = -d.as_dvec3().normalize();
            if nn.dot(v) < 0.1 {
                continue;
            }
            let i = ((y * extent.width + x) * 4) as usize;
            let got = lum(DVec3::new(img[i] as f64, img[i + 1] as f64, img[i + 2] as f64));
            let want = lum(prefiltered(&cpu, nn * (2.0 * nn.dot(v)) - v, r as f64));
            se += (got - want).powi(2);
            sum += want;
            n += 1;
        }
    }
    Ok((se / n.max(1) as f64).sqrt() / (sum / n.max(1) as f64))
}

/// Image-based lighting: GGX samples per texel of the importance-sampled mip × face size, the
/// environment filtered every frame (the cost of a changing environment: prefilter + irradiance +
/// the lit frame); error: relative RMSE of mip 1 (the importance-sampled one) against the
/// brute-force prefiltered texel on the smooth sky.
fn ibl_cases(quick: bool) -> Vec<Case> {
    use texmap::passes::ibl::{IblSettings, IblUpdate};
    let grid: Vec<(u32, u32)> = if quick {
        vec![(64, 64)]
    } else {
        [64, 128]
            .into_iter()
            .flat_map(|f| [16, 64, 256, 1024].into_iter().map(move |s| (f, s)))
            .collect()
    };
    grid.into_iter()
        .map(|(face, samples)| {
            let config = format!("face{face}-samples{samples}");
            Case {
                technique: "ibl",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let settings = IblSettings {
                        samples,
                        face_size: face,
                        update: IblUpdate::EveryFrame,
                        ..Default::default()
                    };
                    let e = ibl_error(ctx, face, settings, 1)?;
                    let env = texmap::passes::reflect::Environment::from_fn(
                        ctx,
                        "sky",
                        face,
                        texmap::passes::reflect::sky_color,
                    )?;
                    let options = LitOptions {
                        ibl: Some(settings),
                        ..Default::default()
                    };
                    let lit =
                        LitRenderer::with_environment(ctx, procedural::ibl_demo(), 2, options, Some(env))?;
                    let mut w = Lit(lit);
                    let t = time(ctx, &mut w, HD, sz.warmup.min(2), sz.frames.min(6))?;
                    Ok(row(
                        "ibl",
                        &config,
                        HD,
                        &t,
                        e,
                        "prefiltered relative RMSE (mip 1, smooth sky)",
                    ))
                }),
            }
        })
        .collect()
}

/// The cascaded-shadow level flown low: frame n's camera is `level_flight(3 + n / 60)`, so the
/// cascades move (and are re-rendered) every frame.
struct Flight(Lit);

impl Workload for Flight {
    fn update(&mut self, slot: usize, extent: vk::Extent2D, n: u64) -> Result<()> {
        self.0 .0.scene.camera = procedural::level_flight(3.0 + n as f32 / 60.0);
        self.0.update(slot, extent, n)
    }
    fn declare<'a>(
        &'a self,
        g: &mut RenderGraph<'_, 'a>,
        slot: usize,
        extent: vk::Extent2D,
        n: u64,
    ) -> Result<()> {
        self.0.declare(g, slot, extent, n)
    }
}

/// Cascaded shadows on `procedural::cascade_level` at 1280x720, the camera flying (speed
/// against accuracy): cascades x map size x split x fit, and one map fitted to the level.
/// Error: the mean |visibility − the ray caster's exact hard shadow| over light-facing pixels,
/// edges included (aliasing and blur count), at the flight's 3 s (after 4 frames, so that
/// depth-fitted cascades have their range).
fn cascade_cases(quick: bool) -> Vec<Case> {
    use texmap::view::{CascadeFit, CascadeSettings, CascadeSplit};
    let mut configs: Vec<(String, u32, Option<CascadeSettings>)> = Vec::new();
    let single: &[u32] = if quick { &[2048] } else { &[2048, 4096] };
    for &size in single {
        configs.push((format!("one-map-{size}"), size, None));
    }
    let counts: &[u32] = if quick { &[4] } else { &[2, 4] };
    let sizes: &[u32] = if quick { &[1024] } else { &[1024, 2048] };
    let splits: Vec<(&str, CascadeSplit)> = if quick {
        vec![("practical0.75", CascadeSplit::Practical(0.75))]
    } else {
        vec![
            ("practical0.5", CascadeSplit::Practical(0.5)),
            ("practical0.75", CascadeSplit::Practical(0.75)),
            ("log", CascadeSplit::Log),
        ]
    };
    let fits: &[(&str, CascadeFit)] = if quick {
        &[("sphere", CascadeFit::Sphere)]
    } else {
        &[("sphere", CascadeFit::Sphere), ("sdsm", CascadeFit::Sdsm)]
    };
    for &n in counts {
        for &size in sizes {
            for (sname, split) in &splits {
                for &(fname, fit) in fits {
                    configs.push((
                        format!("{n}x{size}-{sname}-{fname}"),
                        size,
                        Some(CascadeSettings {
                            count: n,
                            split: *split,
                            fit,
                            ..Default::default()
                        }),
                    ));
                }
            }
        }
    }
    configs
        .into_iter()
        .map(|(config, size, cascades)| Case {
            technique: "cascades",
            config: config.clone(),
            run: Box::new(move |ctx, sz| {
                let st = ShadowSettings {
                    size,
                    cascades,
                    update: texmap::passes::shadow::ShadowUpdate::EveryFrame,
                    ..Default::default()
                };
                let mut level = procedural::cascade_level();
                level.camera = procedural::level_flight(3.0);
                let options = LitOptions {
                    shadows: Some(st),
                    ..Default::default()
                };
                let mut w = Flight(Lit(LitRenderer::with_options(ctx, level.clone(), 2, options)?));
                let t = time(ctx, &mut w, HD, sz.warmup.min(3), sz.frames.min(10))?;
                let img = render_rgba8_with(
                    ctx,
                    level.clone(),
                    HD,
                    4,
                    LitOptions {
                        shadows: Some(st),
                        view: ViewMode::Shadow,
                        ..Default::default()
                    },
                )?;
                let vis: Vec<f32> = img.chunks_exact(4).map(|p| p[0] as f32 / 255.0).collect();
                let bvh = Bvh::new(&level);
                let truth = shadow_reference(&level, &bvh, &level.lights[0], HD.width, HD.height);
                Ok(row(
                    "cascades",
                    &config,
                    HD,
                    &t,
                    truth.mean_error(&vis),
                    "mean visibility error (edges included)",
                ))
            }),
        })
        .collect()
}

/// GPU skinning: `copies` of the engine's skinned tube (625 vertices each, five joints) on the
/// shadowed floor of `procedural::skinned_demo`, posed once; the skinning pass runs every frame
/// (its GPU time is the row's `skinning` pass). Error: the fraction of pixels of the normal view
/// (96 × 96) that differ by more than 1e-3 from the CPU-skinned static scene's
/// (`reference::skinning::baked`).
fn skinning_cases(quick: bool) -> Vec<Case> {
    let copies: Vec<usize> = if quick { vec![1] } else { vec![1, 4, 16, 64] };
    copies
        .into_iter()
        .map(|n| {
            let config = format!("tubes{n}-vertices{}", n * 625);
            Case {
                technique: "skinning",
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let (mut scene, clips) =
                        procedural::skinned_demo(procedural::skinned_tube(0.25, 3.0, 5), n);
                    let playing: Vec<texmap::scene::animation::Playing> = clips
                        .iter()
                        .enumerate()
                        .map(|(k, r)| texmap::scene::animation::Playing {
                            clip: r.start,
                            time: 0.3 + k as f32 * 0.1,
                            weight: 1.0,
                            looping: true,
                        })
                        .collect();
                    scene.animate(&playing);
                    let small = vk::Extent2D {
                        width: 96,
                        height: 96,
                    };
                    let normal = LitOptions {
                        view: ViewMode::Normal,
                        ..Default::default()
                    };
                    let gpu = texmap::passes::lit::render_linear(ctx, scene.clone(), small, 2, normal)?;
                    let cpu = texmap::passes::lit::render_linear(
                        ctx,
                        texmap::reference::skinning::baked(&scene),
                        small,
                        2,
                        normal,
                    )?;
                    let px = gpu.len() / 4;
                    let differ = (0..px)
                        .filter(|&i| (0..3).any(|c| (gpu[i * 4 + c] - cpu[i * 4 + c]).abs() > 1e-3))
                        .count();
                    let options = LitOptions {
                        shadows: Some(ShadowSettings::default()),
                        ..Default::default()
                    };
                    let mut w = Lit(LitRenderer::with_options(ctx, scene, 2, options)?);
                    let t = time(ctx, &mut w, HD, sz.warmup.min(3), sz.frames.min(8))?;
                    Ok(row(
                        "skinning",
                        &config,
                        HD,
                        &t,
                        differ as f64 / px as f64,
                        "fraction of normal-view pixels off the CPU-skinned render by > 1e-3",
                    ))
                }),
            }
        })
        .collect()
}

// The display of a linear image and its mean FLIP, shared with the tests.
mod culling;

#[path = "../tests/common/flip.rs"]
mod flip;
use flip::{mean_flip, srgb8};

/// One anti-aliasing method of the lit frame.
#[derive(Debug, Clone, Copy)]
enum AaMethod {
    /// The real-time frame with these settings.
    Frame(texmap::view::Antialiasing),
    /// The accumulation buffer: N jittered sub-frames (grid points), each with these settings.
    Accumulated(u32, texmap::view::Antialiasing),
}

/// Anti-aliasing's time against error, on two scenes: `edges` (the forward sample's boxes,
/// sphere and checkered floor) and `foliage` (the opacity sample's alpha-tested card field). Time:
/// the frame at 1280x720 (the accumulation: N sub-frames and one return). Error: mean FLIP of the
/// display image against an accumulation of 256 sub-frames on a grid (64 in the quick grid) of
/// the same view at 640x360 (the reference's cost on lavapipe), computed once per scene. Sample
/// counts the device lacks are left out.
fn aa_cases(quick: bool, counts: &[u32]) -> Vec<Case> {
    use texmap::view::{Antialiasing, Resolve};
    let msaa = |n: u32| Antialiasing {
        msaa: n,
        ..Default::default()
    };
    let mut methods: Vec<(String, AaMethod)> = vec![("1x".into(), AaMethod::Frame(msaa(1)))];
    for &n in counts.iter().filter(|&&n| n > 1 && n <= 8) {
        methods.push((format!("msaa{n}"), AaMethod::Frame(msaa(n))));
    }
    if counts.contains(&4) {
        let four = msaa(4);
        methods.extend([
            (
                "msaa4-no-a2c".to_string(),
                AaMethod::Frame(Antialiasing {
                    alpha_to_coverage: false,
                    ..four
                }),
            ),
            (
                "msaa4-tonemapped".into(),
                AaMethod::Frame(Antialiasing {
                    resolve: Resolve::Tonemapped,
                    ..four
                }),
            ),
            (
                "msaa4-specular-aa".into(),
                AaMethod::Frame(Antialiasing {
                    specular_aa: true,
                    ..four
                }),
            ),
            (
                "msaa4-sample-shading".into(),
                AaMethod::Frame(Antialiasing {
                    sample_shading: true,
                    ..four
                }),
            ),
            ("accum4-msaa4".into(), AaMethod::Accumulated(4, four)),
        ]);
    }
    let subframes: &[u32] = if quick { &[4] } else { &[4, 16, 64] };
    for &n in subframes {
        methods.push((format!("accum{n}"), AaMethod::Accumulated(n, msaa(1))));
    }
    let small = vk::Extent2D {
        width: 640,
        height: 360,
    };
    let reference_subframes = if quick { 64 } else { 256 };
    let mut out = Vec::new();
    for (scene_name, make) in [
        ("edges", (|| procedural::forward_demo(0.0)) as fn() -> Scene),
        ("foliage", procedural::opacity_demo),
    ] {
        let reference: std::rc::Rc<std::cell::RefCell<Option<Vec<f32>>>> = Default::default();
        for (name, method) in &methods {
            if scene_name == "edges" && name == "msaa4-no-a2c" {
                continue;
            }
            let technique = if scene_name == "edges" {
                "aa-edges"
            } else {
                "aa-foliage"
            };
            let config = name.clone();
            let method = *method;
            let reference = reference.clone();
            out.push(Case {
                technique,
                config: config.clone(),
                run: Box::new(move |ctx, sz| {
                    let scene = make();
                    let lit = |aa| LitOptions {
                        aa,
                        ..Default::default()
                    };
                    let truth = {
                        let mut r = reference.borrow_mut();
                        if r.is_none() {
                            let settings = AccumSettings {
                                samples: reference_subframes,
                                pattern: Pattern::Grid,
                                ..Default::default()
                            };
                            *r = Some(render_accumulated(
                                ctx,
                                scene.clone(),
                                small,
                                lit(Default::default()),
                                settings,
                            )?);
                        }
                        r.clone().unwrap_or_default()
                    };
                    let (image, t) = match method {
                        AaMethod::Frame(aa) => {
                            let img =
                                texmap::passes::lit::render_linear(ctx, scene.clone(), small, 1, lit(aa))?;
                            let mut w = Lit(LitRenderer::with_options(ctx, scene, 2, lit(aa))?);
                            (img, time(ctx, &mut w, HD, sz.warmup.min(3), sz.frames.min(10))?)
                        }
                        AaMethod::Accumulated(n, aa) => {
                            let settings = AccumSettings {
                                samples: n,
                                pattern: Pattern::Grid,
                                ..Default::default()
                            };
                            let img =
                                render_accumulated(ctx, scene.clone(), small, lit(aa), settings.clone())?;
                            // Time: sub-frames as the accumulation sample records them, scaled to
                            // the image (as the accumulation rows).
                            let timing_settings = AccumSettings {
                                samples: sz.warmup.max(2),
                                ..settings
                            };
                            let mut w = Accum(
                                AccumRenderer::new(ctx, scene, 2, lit(aa), timing_settings, HD, false)?,
                                None,
                            );
                            let t = time(ctx, &mut w, HD, sz.warmup.min(3), sz.frames.min(10))?;
                            (img, per_accumulated_image(&t, n))
                        }
                    };
                    let e = mean_flip(&truth, &image, small) as f64;
                    let metric = format!(
                        "mean FLIP against {reference_subframes} accumulated grid sub-frames (640x360)"
                    );
                    Ok(row(technique, &config, HD, &t, e, &metric))
                }),
            });
        }
    }
    out
}

/// A crop of the same edges and foliage at 1x, MSAA 4x and 64 accumulated sub-frames, side by
/// side (each crop 96 × 64 pixels of a 640x360 frame, magnified 4x with nearest texels): the
/// forward scene's sphere against the floor, and the opacity scene's near cards.
fn aa_crops(ctx: &Context, path: &Path) -> Result<()> {
    use texmap::view::Antialiasing;
    let size = vk::Extent2D {
        width: 640,
        height: 360,
    };
    let (cw, ch, zoom) = (96usize, 64usize, 4usize);
    let methods: [(Option<u32>, u32); 3] = [(None, 1), (None, 4), (Some(64), 1)];
    type MakeScene = fn() -> Scene;
    let scenes: [(MakeScene, (usize, usize)); 2] = [
        (|| procedural::forward_demo(0.0), (250, 150)),
        (procedural::opacity_demo, (40, 100)),
    ];
    let (w, h) = (cw * zoom * methods.len(), ch * zoom * scenes.len());
    let mut out = vec![255u8; w * h * 4];
    for (row, (make, (x0, y0))) in scenes.iter().enumerate() {
        for (col, &(accumulated, msaa)) in methods.iter().enumerate() {
            let lit = LitOptions {
                aa: Antialiasing {
                    msaa,
                    ..Default::default()
                },
                ..Default::default()
            };
            let img = match accumulated {
                Some(n) => render_accumulated(
                    ctx,
                    make(),
                    size,
                    lit,
                    AccumSettings {
                        samples: n,
                        pattern: Pattern::Grid,
                        ..Default::default()
                    },
                )?,
                None => texmap::passes::lit::render_linear(ctx, make(), size, 1, lit)?,
            };
            let rgb = srgb8(&img);
            for y in 0..ch * zoom {
                for x in 0..cw * zoom {
                    let (sx, sy) = (x0 + x / zoom, y0 + y / zoom);
                    let s = &rgb[3 * (sy * size.width as usize + sx)..][..3];
                    let (dx, dy) = (col * cw * zoom + x, row * ch * zoom + y);
                    // A one-pixel white gutter between crops.
                    if x == 0 || y == 0 {
                        continue;
                    }
                    out[4 * (dy * w + dx)..][..3].copy_from_slice(s);
                }
            }
        }
    }
    texmap::passes::readback::save_png(path, w as u32, h as u32, out)
}

fn all_cases(quick: bool, peers: &Path, msaa_counts: &[u32]) -> Vec<Case> {
    let mut v = floor_cases();
    v.extend(shadow_cases(quick));
    v.extend(bias_stability_cases(quick));
    v.extend(reflection_cases(quick));
    v.extend(accumulation_cases(quick));
    v.extend(precision_cases(quick));
    v.extend(bump_cases(quick));
    v.extend(lightmap_cases(quick));
    v.extend(alpha_mips_cases(quick));
    v.extend(parallax_cases(quick));
    v.extend(ibl_cases(quick));
    v.extend(skinning_cases(quick));
    v.extend(cascade_cases(quick));
    v.extend(aa_cases(quick, msaa_counts));
    v.extend(culling::cases(quick));
    v.extend(peer_cases(peers.to_path_buf()));
    v
}

// ---------------------------------------------------------------------------------------------
// Render-graph overhead

struct Overhead {
    frame: &'static str,
    declare_compile_us: (f64, f64),
    allocations: f64,
    /// Allocations per frame in declare, compile and execute.
    phases: [f64; 3],
    passes: usize,
    barriers: usize,
}

fn barrier_count(plan: &str) -> usize {
    plan.lines()
        .next()
        .and_then(|l| l.split(", ").find(|s| s.contains("barrier(s)")))
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

fn overhead(ctx: &Context, frame: &'static str, w: &mut dyn Workload, iterations: u32) -> Result<Overhead> {
    let extent = HD;
    // The graph's own phases, each counted apart: this loop opens the frame driver's step
    // (texmap::frame) to put marks between declare, compile and execute.
    let mut ring = FrameRing::new(ctx, 2, 64)?;
    let mut state = GraphState::new();
    let mut res = GraphResources::new(ctx);
    let mut plan = String::new();
    // Warm up, then count allocations over 20 whole frames, split by phase.
    let mut allocs = 0u64;
    let mut phases = [0u64; 3];
    for n in 0..30u64 {
        let before = ALLOC.allocations();
        let mut marks = [0u64; 3];
        ring.record(|f| {
            w.update(f.slot, extent, f.number)?;
            let m0 = ALLOC.allocations();
            let mut g = RenderGraph::new(&mut state);
            w.declare(&mut g, f.slot, extent, f.number)?;
            let m1 = ALLOC.allocations();
            let c = g.compile()?;
            let m2 = ALLOC.allocations();
            if n == 0 {
                plan = c.plan().to_text();
            }
            let r = c.execute(f, &mut res);
            marks = [m1 - m0, m2 - m1, ALLOC.allocations() - m2];
            r
        })?;
        if n >= 10 {
            allocs += ALLOC.allocations() - before;
            for (p, m) in phases.iter_mut().zip(marks) {
                *p += m;
            }
        }
    }
    ring.finish()?;
    // Declare + compile only, against a state that has seen the frame.
    let mut times = Vec::with_capacity(iterations as usize);
    for i in 0..iterations {
        let start = Instant::now();
        let mut g = RenderGraph::new(&mut state);
        w.declare(&mut g, 0, extent, i as u64 % 2)?;
        let c = g.compile()?;
        times.push(start.elapsed().as_secs_f64() * 1e6);
        drop(c);
    }
    Ok(Overhead {
        frame,
        declare_compile_us: min_med(&times),
        allocations: allocs as f64 / 20.0,
        phases: phases.map(|p| p as f64 / 20.0),
        passes: plan.lines().filter(|l| l.starts_with("pass ")).count(),
        barriers: barrier_count(&plan),
    })
}

fn graph_overhead(ctx: &Context, quick: bool) -> Result<Vec<Overhead>> {
    let it = if quick { 500 } else { 10_000 };
    let lit = |scene: Scene, options: LitOptions| -> Result<Lit> {
        Ok(Lit(LitRenderer::with_options(ctx, scene, 2, options)?))
    };
    let shadows = LitOptions {
        shadows: Some(ShadowSettings::default()),
        ..Default::default()
    };
    let mut out = vec![
        overhead(
            ctx,
            "forward",
            &mut lit(procedural::forward_demo(0.0), LitOptions::default())?,
            it,
        )?,
        overhead(
            ctx,
            "shadow_mapping",
            &mut lit(procedural::shadow_demo(ShadowLight::Spot), shadows)?,
            it,
        )?,
        overhead(
            ctx,
            "point_shadows",
            &mut lit(procedural::shadow_demo(ShadowLight::Point), shadows)?,
            it,
        )?,
    ];
    let settings = AccumSettings {
        samples: 16,
        ..Default::default()
    };
    let mut acc = Accum(
        AccumRenderer::new(
            ctx,
            procedural::shadow_demo(ShadowLight::Directional),
            2,
            shadows,
            settings,
            HD,
            false,
        )?,
        None,
    );
    out.push(overhead(ctx, "accumulation sub-frame", &mut acc, it)?);
    let refl = LitOptions {
        shadows: Some(ShadowSettings::default()),
        reflections: Some(ReflectionSettings::default()),
        ..Default::default()
    };
    out.push(overhead(
        ctx,
        "cube_reflection",
        &mut lit(procedural::reflection_demo(0.0, true), refl)?,
        it,
    )?);
    Ok(out)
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
        graph_overhead(&ctx, args.quick)?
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
        aa_crops(&ctx, &args.out.join("charts/aa-crops.png"))?;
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

fn print_summary(rows: &[Row], overhead: &[Overhead]) {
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
