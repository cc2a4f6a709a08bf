//! The windowed runner (feature `window`): the same sample, frame code and graph as the headless
//! run, presented to a winit window through the engine's swapchain.
//!
//! - The sample renders at `--size`; the present blit fits that image into the window with its
//!   aspect ratio kept (1:1 and exact when the window has that size).
//! - Camera: left-drag orbits the target, the wheel dollies, W/A/S/D move, Q/E move down/up,
//!   R resets. `--orbit` drives the camera instead (the scripted path of the headless run).
//! - Knobs are the command line: a key appends a flag value to the sample's arguments and the
//!   sample is rebuilt from them (pipelines come from the pipeline cache; the camera is kept), so
//!   every knob a flag has is live in every sample that reads it.
//! - The title shows the sample, the changed knobs and the GPU and CPU frame times; F12 writes
//!   a screenshot of the presented image; Esc or closing the window quits.
//! - A minimised or zero-sized window renders nothing and waits for events (no busy loop); a
//!   resize, `OUT_OF_DATE` or `SUBOPTIMAL` recreates the swapchain.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::time::Instant;

use ash::vk;
use clap::Parser as _;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::raw_window_handle::{HasDisplayHandle as _, HasWindowHandle as _};
use winit::window::{Window, WindowId};

use texmap::frame::FrameDriver;
use texmap::passes::present;
use texmap::passes::readback::Readback;
use texmap::scene::Camera;
use texmap::vk::{Context, ContextDesc, PresentMode, Surface, Swapchain, SyncState};
use texmap::{Error, Result};

use crate::{orbit_path, CameraPath, RunReport, Sample, SampleArgs};

/// A live knob: a key that cycles a flag through values.
struct Knob {
    key: char,
    flag: &'static str,
    values: &'static [&'static str],
}

const KNOBS: &[Knob] = &[
    Knob {
        key: 'f',
        flag: "--filter",
        values: &["hw", "nearest", "pcf3", "pcf5", "poisson16", "pcss"],
    },
    Knob {
        key: 'b',
        flag: "--bias",
        values: &["auto", "none", "hw:1.25,1.75", "normal:1.5"],
    },
    Knob {
        key: 'm',
        flag: "--shadow-size",
        values: &["2048", "4096", "512", "1024"],
    },
    Knob {
        key: 'c',
        flag: "--update",
        values: &["every", "change", "rr1"],
    },
    Knob {
        key: 'p',
        flag: "--parallax",
        values: &["relief", "pom", "steep", "limited", "offset", "none"],
    },
    Knob {
        key: 'l',
        flag: "--steps",
        values: &["16", "32", "64", "8"],
    },
    Knob {
        key: 'n',
        flag: "--samples",
        values: &["16", "64", "256", "4"],
    },
    Knob {
        key: 'v',
        flag: "--view",
        values: &["lit", "unlit", "normal", "shadow", "depth", "uv", "cascades"],
    },
    Knob {
        key: 'k',
        flag: "--cascades",
        values: &["4", "2", "8", "1", "0"],
    },
    Knob {
        key: 'j',
        flag: "--cascade-split",
        values: &["practical", "practical:0.5", "log", "uniform"],
    },
    Knob {
        key: 'z',
        flag: "--cascade-stabilize",
        values: &["on", "off"],
    },
    Knob {
        key: 'g',
        flag: "--cascade-fit",
        values: &["sphere", "sdsm"],
    },
    Knob {
        key: 'x',
        flag: "--cascade-blend",
        values: &["0.1", "0", "0.3"],
    },
    // 1 and 4 samples: the counts every Vulkan device supports for colour and depth.
    Knob {
        key: 'y',
        flag: "--msaa",
        values: &["4", "1"],
    },
    Knob {
        key: 't',
        flag: "--specular-aa",
        values: &["on", "off"],
    },
];

/// Runs `S` in a window until Esc, the window closes, or `--frames` frames were presented.
pub fn run<S: Sample>(args: &SampleArgs) -> Result<RunReport> {
    let event_loop = EventLoop::new().map_err(|e| {
        Error::Unsupported(format!(
            "--window: cannot connect to the display ({e}); run with --headless to render offscreen"
        ))
    })?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/{}.png", S::NAME)));
    crate::check_writable("--out", &out)?;
    if args.frames.is_none() {
        println!("{}: keys: {}", S::NAME, knob_help());
    }
    let reloader = if args.hot_reload {
        let r = texmap::shaders::runtime::ShaderReloader::new(texmap::shaders::runtime::SOURCE_ROOT)?;
        println!(
            "{}: hot reload: watching {}/shaders",
            S::NAME,
            texmap::shaders::runtime::SOURCE_ROOT
        );
        Some(r)
    } else {
        None
    };
    let mut app = App::<S> {
        interrupt: crate::Interrupt::install()?,
        reloader,
        last_poll: Instant::now(),
        args: args.clone(),
        base: std::env::args().collect(),
        overrides: Vec::new(),
        quality: Vec::new(),
        follow: None,
        started: Instant::now(),
        out,
        state: None,
        error: None,
        report: RunReport::default(),
        progress: args
            .frames
            .map(|n| crate::sample::Progress::new(n, args.progress)),
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| Error::Unsupported(format!("window event loop: {e}")))?;
    if let Some(e) = app.error {
        return Err(e);
    }
    if app.args.timings {
        crate::sample::print_timings(&app.report);
    }
    Ok(app.report)
}

fn knob_help() -> String {
    let mut parts: Vec<String> = KNOBS
        .iter()
        .map(|k| format!("{} {}", k.key.to_ascii_uppercase(), k.flag))
        .collect();
    parts.push("mouse/WASD/QE camera, R reset, F12 screenshot, Esc quit".into());
    parts.join(" · ")
}

struct App<S: Sample> {
    args: SampleArgs,
    /// The process's own argument list (knobs re-parse it with their values appended).
    base: Vec<String>,
    overrides: Vec<(&'static str, &'static str)>,
    /// `--quality`: the chosen settings' arguments (before the keys' overrides).
    quality: Vec<String>,
    /// `--budget-ms`: the front and the controller stepping along it on the GPU frame time.
    follow: Option<(Vec<texmap::quality::Point>, texmap::quality::Controller)>,
    started: Instant,
    out: PathBuf,
    reloader: Option<texmap::shaders::runtime::ShaderReloader>,
    last_poll: Instant,
    interrupt: crate::Interrupt,
    state: Option<Live<S>>,
    error: Option<Error>,
    report: RunReport,
    /// `--progress` over the presented frames (with `--frames`).
    progress: Option<crate::sample::Progress>,
}

/// Everything that exists while the window does. Field order is drop order: the swapchain (and
/// its surface) before the window, the context last.
struct Live<S: Sample> {
    sample: S,
    driver: FrameDriver,
    swapchain: Swapchain,
    window: Window,
    ctx: Context,
    path: Option<CameraPath>,
    home: Option<Camera>,
    recreate: bool,
    minimised: bool,
    frame: u64,
    shots: u32,
    shot: bool,
    /// The screenshot readback (kept between screenshots of the same size).
    screenshot: Option<Readback>,
    drag: Option<(f64, f64)>,
    cursor: (f64, f64),
    last_title: Instant,
    last_frame: Option<Instant>,
    cpu_ms: f64,
    gpu_ms: f64,
}

impl<S: Sample> App<S> {
    fn fail(&mut self, el: &ActiveEventLoop, e: Error) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        el.exit();
    }

    fn start(&mut self, el: &ActiveEventLoop) -> Result<Live<S>> {
        let size = self.args.size;
        let attrs = Window::default_attributes()
            .with_title(format!("texmap · {}", S::NAME))
            .with_inner_size(PhysicalSize::new(size.width, size.height));
        let window = el
            .create_window(attrs)
            .map_err(|e| Error::Unsupported(format!("cannot create a window: {e}")))?;
        let display = window
            .display_handle()
            .map_err(|e| Error::Unsupported(format!("window display handle: {e}")))?
            .as_raw();
        let handle = window
            .window_handle()
            .map_err(|e| Error::Unsupported(format!("window handle: {e}")))?
            .as_raw();
        let ctx = Context::new(&ContextDesc {
            app_name: S::NAME.to_string(),
            validation: self.args.validation || texmap::vk::validation_requested_by_env(),
            device: self.args.device.clone(),
            instance_extensions: Surface::required_extensions(display)?,
            device_extensions: Surface::required_device_extensions(),
            host_heap: texmap::vk::HostHeap::Auto,
            ..Default::default()
        })?;
        let settled = crate::quality::settle::<S>(&ctx, &self.args)?;
        if settled.report_only {
            return Err(Error::Invalid(
                "--quality report and check render nothing: run them with --headless".into(),
            ));
        }
        self.quality = settled.config.args();
        self.args = settled.args;
        self.follow = settled.follow.map(|(front, at, budget)| {
            let c = texmap::quality::Controller::new(front.iter().map(|p| p.ms).collect(), at, budget);
            (front, c)
        });
        let surface = Surface::new(&ctx, display, handle)?;
        let mode = match self.args.present.as_str() {
            "mailbox" => PresentMode::Mailbox,
            "immediate" => PresentMode::Immediate,
            _ => PresentMode::Fifo,
        };
        let fif = self.args.frames_in_flight;
        let extent = window_extent(&window);
        let swapchain = Swapchain::new(&ctx, surface, extent, mode, fif)?;
        let mut sample = S::new(&ctx, &self.args, fif)?;
        let path = orbit_path(&self.args, &mut sample)?;
        let home = sample.camera().map(|c| *c);
        Ok(Live {
            sample,
            driver: FrameDriver::new(&ctx, fif)?,
            swapchain,
            window,
            ctx,
            path,
            home,
            recreate: false,
            minimised: extent.width == 0 || extent.height == 0,
            frame: 0,
            shots: 0,
            shot: false,
            screenshot: None,
            drag: None,
            cursor: (0.0, 0.0),
            last_title: Instant::now(),
            last_frame: None,
            cpu_ms: 0.0,
            gpu_ms: 0.0,
        })
    }

    /// Rebuilds the sample from the arguments with the knobs' values appended.
    fn rebuild(&mut self) -> Result<()> {
        let mut argv = self.base.clone();
        argv.extend(self.quality.iter().cloned());
        for (flag, value) in &self.overrides {
            argv.push(flag.to_string());
            argv.push(value.to_string());
        }
        let args = SampleArgs::try_parse_from(&argv).map_err(|e| Error::Invalid(e.to_string()))?;
        let Some(live) = self.state.as_mut() else {
            return Ok(());
        };
        live.ctx.wait_idle()?;
        let camera = live.sample.camera().map(|c| *c);
        let mut sample = S::new(&live.ctx, &args, args.frames_in_flight)?;
        if let (Some(c), Some(new)) = (camera, sample.camera()) {
            *new = c;
        }
        live.sample = sample;
        self.args = args;
        Ok(())
    }

    fn knob(&mut self, key: char) -> Result<bool> {
        let Some(knob) = KNOBS.iter().find(|k| k.key == key) else {
            return Ok(false);
        };
        let current = self.overrides.iter().rposition(|(f, _)| *f == knob.flag);
        let next = match current {
            Some(i) => {
                let v = self.overrides[i].1;
                let at = knob.values.iter().position(|x| *x == v).unwrap_or(0);
                knob.values[(at + 1) % knob.values.len()]
            }
            None => knob.values[1 % knob.values.len()],
        };
        self.overrides.retain(|(f, _)| *f != knob.flag);
        self.overrides.push((knob.flag, next));
        self.rebuild()?;
        Ok(true)
    }

    /// `--hot-reload`: twice a second, recompile the engine's shaders if a source changed and
    /// rebuild the sample with them. A compile error is printed; the running shaders stay.
    fn hot_reload(&mut self) -> Result<()> {
        if self.last_poll.elapsed().as_secs_f64() < 0.5 {
            return Ok(());
        }
        self.last_poll = Instant::now();
        let Some(r) = self.reloader.as_mut() else {
            return Ok(());
        };
        match r.poll() {
            Ok(true) => {
                println!("{}: shaders reloaded", S::NAME);
                self.rebuild()
            }
            Ok(false) => Ok(()),
            Err(e) => {
                eprintln!(
                    "{}: shader reload failed, keeping the running shaders:\n{e}",
                    S::NAME
                );
                Ok(())
            }
        }
    }

    /// Renders and presents one frame; returns false when the run is over (`--frames` reached).
    fn frame(&mut self) -> Result<bool> {
        self.hot_reload()?;
        let total = self.args.frames;
        let extent = self.args.size;
        let Some(live) = self.state.as_mut() else {
            return Ok(true);
        };
        if live.minimised {
            return Ok(true);
        }
        let size = window_extent(&live.window);
        if size.width == 0 || size.height == 0 {
            live.minimised = true;
            return Ok(true);
        }
        if live.recreate || size != live.swapchain.extent() {
            live.swapchain.recreate(size)?;
            live.recreate = false;
        }
        let last = total.is_some_and(|t| live.frame + 1 >= t as u64);
        let want_shot = live.shot || last;
        // One readback of the swapchain's size, made when first wanted and kept while it fits.
        let (format, size) = (live.swapchain.format(), live.swapchain.extent());
        if want_shot
            && !live
                .screenshot
                .as_ref()
                .is_some_and(|r| r.format() == format && r.extent() == size)
        {
            live.screenshot = Some(Readback::new(&live.ctx, "screenshot", format, size)?);
        }
        let shot = live.screenshot.as_ref().filter(|_| want_shot);

        let Live {
            sample,
            driver,
            swapchain,
            path,
            ..
        } = live;
        let mut acquired = None;
        let mut out_of_date = false;
        let timings = driver
            .frame(|frame, g| {
                // The scripted path follows the frame number, as in the headless run.
                let display = crate::sample::declare_frame(sample, path.as_ref(), None, frame, g, extent)?;
                if let Some(display) = display {
                    match swapchain.acquire(frame.slot)? {
                        Some(acq) => {
                            let sc: &Swapchain = swapchain;
                            let target = g.import_external_image(
                                "swapchain image",
                                sc.image(acq.index),
                                SyncState::after_semaphore(texmap::vk::ACQUIRE_WAIT_STAGE),
                            );
                            let inputs = present::Inputs {
                                display,
                                display_extent: extent,
                                target,
                                target_extent: sc.extent(),
                            };
                            let shown = present::add(g, inputs);
                            if let Some(r) = shot {
                                r.add(g, shown);
                            }
                            g.present(shown);
                            frame.sync = acq.sync.clone();
                            acquired = Some(acq);
                        }
                        None => out_of_date = true,
                    }
                }
                Ok(())
            })?
            .timings;
        live.recreate |= out_of_date;
        let presented = acquired.is_some();
        if let Some(acq) = &acquired {
            live.recreate |= live.swapchain.present(acq)?;
        }
        let mut switch = None;
        if !timings.is_empty() {
            live.gpu_ms = timings.iter().map(|t| t.ms).sum();
            if let Some((front, c)) = &mut self.follow {
                if let Some(i) = c.observe(live.gpu_ms, self.started.elapsed().as_secs_f64()) {
                    switch = Some(front[i].config.clone());
                }
            }
        }
        let now = Instant::now();
        if let Some(prev) = live.last_frame {
            live.cpu_ms = now.duration_since(prev).as_secs_f64() * 1e3;
            if self.args.timings {
                crate::sample::push_bounded(&mut self.report.wall_ms, live.cpu_ms);
            }
        }
        if self.args.timings
            && !timings.is_empty()
            && crate::sample::push_bounded(&mut self.report.gpu, timings)
        {
            self.report.timings_dropped += 1;
        }
        live.last_frame = Some(now);
        if let Some(r) = live.screenshot.as_ref().filter(|_| want_shot && presented) {
            live.driver.finish()?;
            let path = if last {
                self.out.clone()
            } else {
                live.shots += 1;
                PathBuf::from(format!("out/{}-shot-{}.png", S::NAME, live.shots))
            };
            r.save_png(&path)?;
            if !last {
                println!("{}: screenshot {}", S::NAME, path.display());
            }
            live.shot = false;
            if last {
                self.report.output = path;
            }
        }
        if presented {
            live.frame += 1;
            if let Some(p) = &mut self.progress {
                p.tick(live.frame as u32);
                if last {
                    p.done();
                }
            }
        }
        if now.duration_since(live.last_title).as_secs_f64() > 0.5 {
            live.last_title = now;
            let knobs: Vec<String> = self.overrides.iter().map(|(f, v)| format!("{f} {v}")).collect();
            live.window.set_title(&format!(
                "texmap · {}{}{} · GPU {:.1} ms · frame {:.1} ms",
                S::NAME,
                if knobs.is_empty() { "" } else { " · " },
                knobs.join(" "),
                live.gpu_ms,
                live.cpu_ms
            ));
        }
        if let Some(c) = switch {
            println!(
                "{}: quality: GPU {:.2} ms against the budget: {}",
                S::NAME,
                live.gpu_ms,
                c.flags()
            );
            self.quality = c.args();
            self.rebuild()?;
        }
        Ok(!(last && presented))
    }

    fn camera_input(&mut self, event: &WindowEvent) {
        let Some(live) = self.state.as_mut() else {
            return;
        };
        if live.path.is_some() {
            return;
        }
        let Some(cam) = live.sample.camera() else {
            return;
        };
        match event {
            WindowEvent::MouseInput {
                state,
                button: MouseButton::Left,
                ..
            } => {
                live.drag = (*state == ElementState::Pressed).then_some(live.cursor);
            }
            WindowEvent::CursorMoved { position, .. } => {
                live.cursor = (position.x, position.y);
                if let Some((x0, y0)) = live.drag {
                    let (dx, dy) = ((position.x - x0) as f32, (position.y - y0) as f32);
                    live.drag = Some(live.cursor);
                    orbit(cam, -dx * 0.01, -dy * 0.01);
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => *y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                let offset = cam.eye - cam.target;
                let scaled = offset * 0.9f32.powf(lines);
                if scaled.length() > cam.near * 2.0 {
                    cam.eye = cam.target + scaled;
                }
            }
            _ => {}
        }
    }
}

/// Turns the camera about its target: `yaw` around world up, `pitch` around its right axis
/// (kept short of the poles).
fn orbit(cam: &mut Camera, yaw: f32, pitch: f32) {
    let up = glam::Vec3::Y;
    let offset = cam.eye - cam.target;
    let offset = glam::Quat::from_axis_angle(up, yaw) * offset;
    let right = offset.cross(up).normalize_or_zero();
    let pitched = glam::Quat::from_axis_angle(right, pitch) * offset;
    let cos = pitched.normalize_or_zero().dot(up).abs();
    cam.eye = cam.target + if cos < 0.99 { pitched } else { offset };
    cam.up = up;
}

/// Moves eye and target together: `forward` along the view direction, `right` and `up` in world
/// units scaled by the distance to the target.
fn fly(cam: &mut Camera, forward: f32, right: f32, up: f32) {
    let dir = (cam.target - cam.eye).normalize_or_zero();
    let side = dir.cross(glam::Vec3::Y).normalize_or_zero();
    let step = (cam.target - cam.eye).length().max(0.1) * 0.05;
    let d = (dir * forward + side * right + glam::Vec3::Y * up) * step;
    cam.eye += d;
    cam.target += d;
}

fn window_extent(window: &Window) -> vk::Extent2D {
    let s = window.inner_size();
    vk::Extent2D {
        width: s.width,
        height: s.height,
    }
}

impl<S: Sample> ApplicationHandler for App<S> {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.state.is_some() {
            return;
        }
        match self.start(el) {
            Ok(live) => {
                live.window.request_redraw();
                self.state = Some(live);
            }
            Err(e) => self.fail(el, e),
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        self.camera_input(&event);
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                if let Some(live) = self.state.as_mut() {
                    live.minimised = size.width == 0 || size.height == 0;
                    live.recreate = true;
                    if !live.minimised {
                        live.window.request_redraw();
                    }
                }
            }
            WindowEvent::Occluded(hidden) => {
                if let Some(live) = self.state.as_mut() {
                    live.minimised = hidden;
                    if !hidden {
                        live.recreate = true;
                        live.window.request_redraw();
                    }
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let result = match &event.logical_key {
                    Key::Named(NamedKey::Escape) => {
                        el.exit();
                        Ok(())
                    }
                    Key::Named(NamedKey::F12) => {
                        if let Some(live) = self.state.as_mut() {
                            live.shot = true;
                        }
                        Ok(())
                    }
                    Key::Character(c) => self.key(c.chars().next().unwrap_or(' ').to_ascii_lowercase()),
                    _ => Ok(()),
                };
                if let Err(e) = result {
                    self.fail(el, e);
                }
            }
            WindowEvent::RedrawRequested => match self.frame() {
                Ok(true) => {}
                Ok(false) => el.exit(),
                Err(e) => self.fail(el, e),
            },
            _ => {}
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        if let Some(sig) = self.interrupt.signal() {
            // SIGINT/SIGTERM: close the window cleanly; nothing more is written.
            self.report.interrupted = Some(sig);
            self.report.output = PathBuf::new();
            el.exit();
            return;
        }
        match self.state.as_ref() {
            // Minimised: sleep until the window manager sends an event.
            Some(live) if live.minimised => el.set_control_flow(ControlFlow::Wait),
            Some(live) => {
                el.set_control_flow(ControlFlow::Poll);
                live.window.request_redraw();
            }
            None => el.set_control_flow(ControlFlow::Wait),
        }
    }

    fn exiting(&mut self, _: &ActiveEventLoop) {
        if let Some(live) = self.state.take() {
            let _ = live.ctx.wait_idle();
            let ctx = live.ctx.clone();
            drop(live);
            let _ = ctx.wait_idle();
            self.report.validation = (ctx.messages().errors(), ctx.messages().warnings());
            if let Err(e) = ctx.messages().check() {
                if self.error.is_none() {
                    self.error = Some(e);
                }
            }
        }
    }
}

impl<S: Sample> App<S> {
    fn key(&mut self, key: char) -> Result<()> {
        if self.knob(key)? {
            return Ok(());
        }
        let Some(live) = self.state.as_mut() else {
            return Ok(());
        };
        if key == 'r' {
            if let (Some(home), Some(c)) = (live.home, live.sample.camera()) {
                *c = home;
            }
            return Ok(());
        }
        if live.path.is_some() {
            return Ok(());
        }
        if let Some(cam) = live.sample.camera() {
            match key {
                'w' => fly(cam, 1.0, 0.0, 0.0),
                's' => fly(cam, -1.0, 0.0, 0.0),
                'a' => fly(cam, 0.0, -1.0, 0.0),
                'd' => fly(cam, 0.0, 1.0, 0.0),
                'q' => fly(cam, 0.0, 0.0, -1.0),
                'e' => fly(cam, 0.0, 0.0, 1.0),
                _ => {}
            }
        }
        Ok(())
    }
}
