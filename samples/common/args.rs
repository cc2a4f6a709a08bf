//! The command line every sample shares ([`SampleArgs`] and its flag groups, their parsers, and
//! what they turn into: shadow, cascade, anti-aliasing, image-based-lighting, reflection and
//! surface settings; the scene of `--scene` or the embedded one).
#![forbid(unsafe_code)]

use ash::vk;
use clap::Parser;
use std::io::Write as _;
use std::path::PathBuf;
use texmap::vk::Context;
use texmap::{Error, Result};

/// Options every sample accepts.
#[derive(Debug, Clone, Parser)]
#[command(args_override_self = true)]
pub struct SampleArgs {
    /// Render offscreen only (the default when no display is set: neither DISPLAY nor
    /// WAYLAND_DISPLAY).
    #[arg(long, conflicts_with = "window")]
    pub headless: bool,
    /// Render into a window (the default when a display is set and the samples are built with
    /// the `window` feature): mouse and WASD move the camera, keys change the knobs live (listed
    /// at start), F12 saves a screenshot, Esc quits. With --frames it closes after that many
    /// frames and writes the last presented image to --out.
    #[arg(long)]
    pub window: bool,
    /// Windowed: recompile the engine's shaders (the `shaders/` folder of the source tree the
    /// binary was built from) when a file there changes, and rebuild the sample with them.
    #[arg(long)]
    pub hot_reload: bool,
    /// Present mode of the window: fifo (default, no tearing), mailbox or immediate.
    #[arg(long, default_value = "fifo", value_parser = ["fifo", "mailbox", "immediate"])]
    pub present: String,
    /// Scripted camera path: orbit the camera's target by this many degrees per frame (the same
    /// path headless and windowed, for comparisons).
    #[arg(long, allow_negative_numbers = true, value_parser = parse_orbit)]
    pub orbit: Option<f32>,
    /// Output size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: vk::Extent2D,
    /// Frames to render (default 3); the last one is written to --out. The accumulation
    /// samples render this many accumulated images (default 1) of --samples sub-frames each.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: Option<u32>,
    /// Frames in flight.
    #[arg(long, default_value_t = 2, value_parser = parse_frames_in_flight)]
    pub frames_in_flight: usize,
    /// PNG written from the last frame (default: `out/<sample>.png`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Enable the Khronos validation layer with synchronization validation (also ENGINE_VALIDATION=1).
    #[arg(long)]
    pub validation: bool,
    /// Device: index or name fragment (also ENGINE_DEVICE).
    #[arg(long)]
    pub device: Option<String>,
    /// Print GPU pass timings and frame wall times (min / median after warm-up).
    #[arg(long)]
    pub timings: bool,
    /// Print the compiled plan of the first frame.
    #[arg(long)]
    pub plan: bool,
    /// List the scene's materials (`--scene`, or the embedded one): each one's alpha mode, the
    /// material features it is drawn with, and the extensions of the file it uses that the
    /// engine ignores.
    #[arg(long)]
    pub materials: bool,
    /// Write the first frame's plan as Graphviz to this file.
    #[arg(long)]
    pub dot: Option<PathBuf>,
    /// Render this glTF 2.0 file (.gltf or .glb, with its camera and lights) instead of the
    /// sample's embedded scene.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Let the glTF file's external URIs resolve outside its folder (trusted files only).
    #[arg(long)]
    pub allow_outside_assets: bool,
    /// A glTF texture that cannot be read: error (default: the run fails naming it) or
    /// placeholder (a magenta-and-black checker in its place, with a warning per image).
    #[arg(long, value_enum, default_value = "error")]
    pub missing_textures: MissingTextures,
    /// Tangent generation for glTF meshes without tangents: mikktspace (default) or seed.
    #[arg(long, default_value = "mikktspace", value_parser = parse_tangents)]
    pub tangents: texmap::scene::tangent::TangentMethod,
    /// What to write: lit (default), unlit (base colours without lighting, background black),
    /// shadow (raw visibility of the first shadow-casting light, linear grayscale, background
    /// black), shadowmap (its depth map), normal, depth, uv (the final texture coordinates: R = u,
    /// G = v, B = 1 where kept), cascades (a colour per cascade of the first shadow slot; the
    /// float output holds R = cascade index, −1 past the last, G = shadow-map texels per screen
    /// pixel, B = visibility).
    #[arg(long, default_value = "lit", value_parser = parse_view)]
    pub view: texmap::passes::forward::ViewMode,
    /// The light of the embedded shadow scenes: directional (default), spot or point.
    #[arg(long, default_value = "directional", value_parser = parse_light)]
    pub light: texmap::scene::procedural::ShadowLight,
    /// Reflectance: gltf (default: the glTF BRDF) or lambert (diffuse only, no specular: the
    /// shading of the simple shadow demos, for timing against them).
    #[arg(long, value_enum, default_value = "gltf")]
    pub shading: ShadingChoice,
    /// Where the scene's fragment shaders read each draw's material, camera, exposure and first
    /// lights: auto (default: flat varyings on drivers that load fragment uniforms lane by lane,
    /// lavapipe before Mesa 24.1), uniforms or varyings. The image is the same; the cost is not.
    #[arg(long, value_enum, default_value = "auto")]
    pub draw_values: DrawValuesChoice,
    /// View-frustum culling of the objects in the camera's view and every shadow view: frustum
    /// (default) or off. The image is the same; the cost is not.
    #[arg(long, value_enum, default_value = "frustum")]
    pub culling: CullingChoice,
    /// Automatic instancing of the camera views: objects sharing a mesh, a material and a
    /// handedness draw as one instanced draw (on, default) or one draw each (off). The image is
    /// the same; the cost is not.
    #[arg(long, value_enum, default_value = "on")]
    pub instancing: Toggle,
    /// A depth-only pass over the camera view's opaque objects before the lighting, so that
    /// each visible sample is shaded and written once: on or off (default). The image is the
    /// same; the cost is not.
    #[arg(long, value_enum, default_value = "off")]
    pub depth_prepass: Toggle,
    /// The props of the `many_objects` level (1 to 200,000).
    #[arg(long, default_value_t = 4096, value_parser = clap::value_parser!(u32).range(1..=200_000))]
    pub objects: u32,
    /// The `dynamic_scene` sample's edits: every N frames it adds, then removes, a textured
    /// sphere and a shadow-casting spot light (0: never; default 10).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(0..=1_000_000))]
    pub edit_every: u32,
    /// The `dynamic_scene` sample with `--scene`: each add also loads the file again on a
    /// background thread and places the copy beside the first once it is loaded (removed with
    /// the sphere).
    #[arg(long)]
    pub stream: bool,
    /// The `dynamic_scene` sample: KiB of texels one frame uploads at most when the scene gains
    /// textures (at least one per frame; the rest follow in the next frames, drawn with neutral
    /// defaults meanwhile). Without it, all in the frame that needs them.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4_194_304))]
    pub upload_budget: Option<u32>,
    /// Shadow mapping on or off (each sample has its own default).
    #[arg(long)]
    pub shadows: Option<Toggle>,
    /// Shadow-map size in texels.
    #[arg(long, default_value_t = 2048, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub shadow_size: u32,
    /// Shadow-map depth format: d32 or d16.
    #[arg(long, default_value = "d32", value_parser = parse_depth_format)]
    pub shadow_format: texmap::passes::shadow::DepthFormat,
    /// Shadow bias: auto, none, `hw:CONSTANT,SLOPE[,CLAMP]` (rasteriser depth bias), or
    /// normal:TEXELS (receiver normal offset).
    #[arg(long, default_value = "auto", value_parser = parse_bias)]
    pub bias: texmap::passes::shadow::BiasMode,
    /// Shadow samples: the slide's three bias panels side by side, too little (none), too much
    /// (a large slope bias: detached shadows) and just right (auto).
    #[arg(long)]
    pub bias_panels: bool,
    /// How point lights' six cube faces are rendered: layered (one pass, gl_Layer), six, or
    /// multiview (one pass, a six-view mask; layered where the driver is not trusted with it).
    #[arg(long, value_enum, default_value = "layered")]
    pub cube: CubeChoice,
    /// When shadow maps are re-rendered: change (default: when the light, the settings or any
    /// object moved or changed; the map is kept otherwise) or every (frame).
    #[arg(long, default_value = "change", value_parser = parse_shadow_update)]
    pub shadow_update: texmap::passes::shadow::ShadowUpdate,
    /// Shadow filter: nearest, hw (2x2 comparison), pcf3, pcf5 (any pcfN), poisson16,
    /// poisson32 (optionally :RADIUS in texels), pcss (optionally :LIGHT_SIZE in map UV).
    #[arg(long, default_value = "hw", value_parser = parse_filter)]
    pub filter: texmap::passes::shadow::Filter,
    /// Cascaded shadow maps for directional lights.
    #[command(flatten)]
    pub cascade: CascadeArgs,
    /// Anti-aliasing of the real-time frame.
    #[command(flatten)]
    pub aa: AaArgs,
    /// On SIGINT/SIGTERM, write the last completed frame as `<out>.partial.png` (and the float
    /// output likewise) instead of nothing. Either way the run stops after the current frame and
    /// exits 130 (SIGINT) or 143 (SIGTERM), and `--out` keeps its previous contents.
    #[arg(long)]
    pub partial_ok: bool,
    /// Show a progress bar with ETA on stderr (on by default when stderr is a terminal).
    #[arg(long)]
    pub progress: bool,
    /// Natural vignetting (the cos⁴ law of the camera's field of view) of the lit samples'
    /// linear image, blended by this strength in [0, 1] (0: off).
    #[arg(long, default_value_t = 0.0, value_parser = parse_strength)]
    pub vignette: f32,
    /// Film grain of the lit samples' linear image: each pixel scaled by 1 ± up to this strength
    /// in [0, 1], a new pattern every frame (0: off).
    #[arg(long, default_value_t = 0.0, value_parser = parse_strength)]
    pub grain: f32,
    /// Also write the linear image the view shows as float32 RGBA .npy (height × width × 4, rows
    /// top first), or OpenEXR when the file ends in .exr: HDR radiance for lit (the accumulated
    /// image in the accumulation samples), base colour for unlit, the unit normal's xyz for
    /// normal, the texture coordinates for uv.
    #[arg(long)]
    pub float_out: Option<PathBuf>,
    /// The surface maps' options.
    #[command(flatten)]
    pub surface: SurfaceArgs,
    /// The accumulation samples' options.
    #[command(flatten)]
    pub accum: AccumArgs,
    /// The reflection samples' options.
    #[command(flatten)]
    pub reflect: ReflectArgs,
    /// Image-based lighting's options.
    #[command(flatten)]
    pub env: IblArgs,
    /// Animation playback (a file's animations).
    #[command(flatten)]
    pub anim: AnimArgs,
    /// Quality settings chosen from the scene's measured front (`--quality`).
    #[command(flatten)]
    pub quality: crate::quality::QualityArgs,
}

/// Anti-aliasing of the lit frame (engine/view/antialiasing.rs).
#[derive(Debug, Clone, clap::Args)]
pub struct AaArgs {
    /// Samples per pixel of the lit frame's colour and depth: 1 (off), 2, 4 or 8, as the device
    /// supports (the error lists its counts). Resolved in linear HDR before the display
    /// transform; shadow maps and probes stay single-sampled. In the accumulation samples each
    /// sub-frame is multisampled.
    #[arg(long, default_value_t = 1, value_parser = parse_msaa)]
    pub msaa: u32,
    /// How the samples are resolved: box (the mean) or tonemapped (each sample weighted by
    /// 1/(1 + luminance), so a highlight edge does not alias through the display transform).
    #[arg(long, value_enum, default_value = "box")]
    pub resolve: ResolveChoice,
    /// Alpha to coverage for alpha-tested materials when --msaa is above 1 (the alpha sharpened
    /// to the pixel's footprint sets the covered samples).
    #[arg(long, value_enum, default_value = "on")]
    pub alpha_to_coverage: Toggle,
    /// Specular anti-aliasing: roughness widened by the shading normal's screen-space variance
    /// (against sparkling normal maps and thin highlights), at any sample count.
    #[arg(long, value_enum, default_value = "off")]
    pub specular_aa: Toggle,
    /// Per-sample shading with --msaa (the shader runs for every sample: the expensive
    /// reference). `--sample-shading` alone means on.
    #[arg(long, value_enum, default_value = "off", num_args = 0..=1, default_missing_value = "on")]
    pub sample_shading: Toggle,
}

/// `--resolve`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ResolveChoice {
    /// The mean of the samples.
    Box,
    /// Tonemap-aware: weighted by 1/(1 + luminance).
    Tonemapped,
}

impl AaArgs {
    /// The engine's settings.
    pub fn settings(&self) -> texmap::view::Antialiasing {
        texmap::view::Antialiasing {
            msaa: self.msaa,
            resolve: match self.resolve {
                ResolveChoice::Box => texmap::view::Resolve::Box,
                ResolveChoice::Tonemapped => texmap::view::Resolve::Tonemapped,
            },
            alpha_to_coverage: self.alpha_to_coverage == Toggle::On,
            specular_aa: self.specular_aa == Toggle::On,
            sample_shading: self.sample_shading == Toggle::On,
        }
    }
}

fn parse_msaa(s: &str) -> std::result::Result<u32, String> {
    match s.parse::<u32>() {
        Ok(n @ (1 | 2 | 4 | 8 | 16 | 32 | 64)) => Ok(n),
        _ => Err(format!("`{s}`: expected a sample count per pixel, 1, 2, 4 or 8")),
    }
}

/// Cascaded shadow maps for directional lights (engine/view/cascades.rs).
#[derive(Debug, Clone, clap::Args)]
pub struct CascadeArgs {
    /// Cascades of a directional light's shadow map, 1 to 8 (one map per slice of the camera's
    /// view depth, fitted to the camera), or 0: one map fitted to the whole scene. Default: the
    /// sample's (0 except in cascaded_shadows, 4).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=8))]
    pub cascades: Option<u32>,
    /// How the view depth is split: `practical[:LAMBDA]` (λ·log + (1−λ)·uniform, default λ 0.75),
    /// log, uniform, or manual:D1,D2,... (the first N−1 cascades' far distances).
    #[arg(long, default_value = "practical", value_parser = parse_cascade_split)]
    pub cascade_split: texmap::view::CascadeSplit,
    /// Where the last cascade ends along the view axis (default: the camera's far plane; never
    /// past the scene).
    #[arg(long, value_parser = parse_positive)]
    pub shadow_distance: Option<f32>,
    /// Stable cascades (bounding-sphere fit, whole-texel snapping: no shimmer) or off (tight
    /// boxes: more texels, shimmer).
    #[arg(long, value_enum, default_value = "on")]
    pub cascade_stabilize: Toggle,
    /// Fraction of each cascade blended into the next at its far end (0: a hard switch).
    #[arg(long, default_value_t = 0.1, value_parser = parse_strength)]
    pub cascade_blend: f32,
    /// The depth range the cascades divide: sphere (near plane to the shadow distance) or sdsm
    /// (what the camera saw, from a reduction of its depth buffer, one frame in flight later).
    #[arg(long, value_enum, default_value = "sphere")]
    pub cascade_fit: CascadeFitChoice,
}

/// `--cascade-fit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CascadeFitChoice {
    /// The camera's near plane to the shadow distance.
    Sphere,
    /// Depth-fitted to what the camera saw (SDSM).
    Sdsm,
}

impl CascadeArgs {
    /// The cascade settings, None for one scene-fitted map (`default_count`: the sample's count
    /// when `--cascades` is not given).
    pub fn settings(&self, default_count: u32) -> Option<texmap::view::CascadeSettings> {
        let count = self.cascades.unwrap_or(default_count);
        (count > 0).then_some(texmap::view::CascadeSettings {
            count,
            split: self.cascade_split,
            distance: self.shadow_distance,
            stabilize: self.cascade_stabilize == Toggle::On,
            blend: self.cascade_blend,
            fit: match self.cascade_fit {
                CascadeFitChoice::Sphere => texmap::view::CascadeFit::Sphere,
                CascadeFitChoice::Sdsm => texmap::view::CascadeFit::Sdsm,
            },
        })
    }
}

fn parse_positive(s: &str) -> std::result::Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}`: expected a positive number")),
    }
}

fn parse_cascade_split(s: &str) -> std::result::Result<texmap::view::CascadeSplit, String> {
    use texmap::view::{CascadeSplit, MAX_CASCADES};
    let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
    match (kind, rest) {
        ("practical", "") => Ok(CascadeSplit::default()),
        ("practical", l) => match l.parse::<f32>() {
            Ok(l) if (0.0..=1.0).contains(&l) => Ok(CascadeSplit::Practical(l)),
            _ => Err(format!("`{s}`: λ must be in [0, 1]")),
        },
        ("log", "") => Ok(CascadeSplit::Log),
        ("uniform", "") => Ok(CascadeSplit::Uniform),
        ("manual", list) => {
            let v = parse_floats(list)?;
            if v.is_empty() || v.len() > MAX_CASCADES - 1 {
                return Err(format!("`{s}`: give 1 to {} distances", MAX_CASCADES - 1));
            }
            if v.iter().any(|d| *d <= 0.0) || v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(format!("`{s}`: distances must be positive and increasing"));
            }
            let mut ends = [0.0; MAX_CASCADES - 1];
            ends[..v.len()].copy_from_slice(&v);
            // Ends past the given ones repeat the last: `validate` then names a count that
            // does not match the list.
            Ok(CascadeSplit::Manual(ends))
        }
        _ => Err(format!(
            "`{s}`: expected practical[:LAMBDA], log, uniform or manual:D1,D2,..."
        )),
    }
}

/// Animation playback: a scene's clips at a time (node translation, rotation and scale).
#[derive(Debug, Clone, clap::Args)]
pub struct AnimArgs {
    /// The scene's time in seconds (clips loop): a headless run without --frames shows it in
    /// every frame it renders, the written one included; with --frames N (and in a window) it is
    /// the first frame's time, and each next frame advances by --dt x --speed.
    #[arg(long, default_value_t = 0.0, value_parser = parse_finite)]
    pub time: f32,
    /// Which clips play: auto (default: each clip that animates no node an earlier clip
    /// animates: every clip of a file whose clips move different nodes, the first of a
    /// character's walk, run and idle), all (every clip, those on the same node blended
    /// equally), none (the rest pose), or one clip by name or index.
    #[arg(long, default_value = "auto")]
    pub animation: String,
    /// Playback speed (time advances by --dt x this per frame).
    #[arg(long, default_value_t = 1.0, value_parser = parse_finite)]
    pub speed: f32,
    /// Seconds per frame of animation time (default 1/60), headless and in a window alike.
    #[arg(long, default_value_t = 1.0 / 60.0, value_parser = parse_non_negative)]
    pub dt: f32,
    /// Hold the time at --time (a headless run without --frames); set by
    /// [`SampleArgs::animation`].
    #[arg(skip)]
    pub hold: bool,
}

impl AnimArgs {
    /// The clips `--animation` names in `scene` (an error naming the clips when none matches).
    pub fn clips(&self, scene: &texmap::scene::Scene) -> Result<Vec<usize>> {
        let a = &scene.animations;
        Ok(match self.animation.as_str() {
            "all" => (0..a.clips.len()).collect(),
            "auto" => {
                let mut taken = std::collections::HashSet::new();
                (0..a.clips.len())
                    .filter(|&c| {
                        let nodes: Vec<usize> = a.clips[c].tracks.iter().map(|t| t.node).collect();
                        let free = nodes.iter().all(|n| !taken.contains(n));
                        if free {
                            taken.extend(nodes);
                        }
                        free
                    })
                    .collect()
            }
            "none" => Vec::new(),
            name => match a.find(name) {
                Some(i) => vec![i],
                None => {
                    let names: Vec<&str> = a.clips.iter().map(|c| c.name.as_str()).collect();
                    return Err(Error::Invalid(format!(
                        "--animation {name}: the scene has no such clip (its clips: {}; or auto, all, none)",
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    )));
                }
            },
        })
    }

    /// The time of frame `number`: --time, plus number x --dt x --speed unless held.
    pub fn time_at(&self, number: u64) -> f32 {
        if self.hold {
            self.time
        } else {
            self.time + number as f32 * self.dt * self.speed
        }
    }

    /// Poses `scene` at frame `number` ([`AnimArgs::time_at`]) with `clips`.
    pub fn pose(&self, scene: &mut texmap::scene::Scene, clips: &[usize], number: u64) {
        // No clip plays (none given, or a scene without any): the scene stays at rest.
        if clips.is_empty() {
            return;
        }
        let t = self.time_at(number);
        let playing: Vec<texmap::scene::animation::Playing> = clips
            .iter()
            .map(|&clip| texmap::scene::animation::Playing {
                clip,
                time: t,
                weight: 1.0,
                looping: true,
            })
            .collect();
        scene.animate(&playing);
    }
}

fn parse_finite(s: &str) -> std::result::Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("`{s}`: expected a finite number")),
    }
}

/// Reflection mapping options (cube_reflection, sphere_mapping; any sample with `--reflections on`).
#[derive(Debug, Clone, clap::Args)]
pub struct ReflectArgs {
    /// Reflection mapping for perfect mirrors (metallic 1, roughness 0): on or off (each sample
    /// has its own default).
    #[arg(long)]
    pub reflections: Option<Toggle>,
    /// Probe cube face size in texels.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=8192))]
    pub face_size: u32,
    /// How the probe's six faces are rendered: layered (one pass, gl_Layer) or six.
    #[arg(long, value_enum, default_value = "layered")]
    pub capture: CaptureChoice,
    /// When probes are re-rendered: change (default: when what they see changed), every
    /// (frame), rrK (K faces per frame, round-robin).
    #[arg(long, default_value = "change", value_parser = parse_policy)]
    pub update: texmap::passes::reflect::UpdatePolicy,
    /// Mip chain of the probe cubes: on (default) or off.
    #[arg(long, value_enum, default_value = "on")]
    pub mips: Toggle,
    /// Mip level of the reflection lookup (0: sharp; higher: blurrier).
    #[arg(long, default_value_t = 0.0)]
    pub lod: f32,
    /// Reflection lookup: cube, box (box-projected, parallax-corrected) or sphere (sphere map);
    /// box also box-projects an environment probe's light (`--env probe`) against the scene's
    /// bounds.
    #[arg(long, value_parser = parse_lookup)]
    pub lookup: Option<texmap::passes::reflect::Lookup>,
    /// Sphere-map size in texels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=8192))]
    pub sphere_size: u32,
    /// Static environment from six square faces "px,nx,py,ny,pz,nz" (Vulkan face order, sRGB
    /// PNG or JPEG).
    #[arg(long)]
    pub env_faces: Option<String>,
}

/// Where the environment comes from (`--env`).
#[derive(Debug, Clone, PartialEq)]
pub enum EnvSource {
    /// The procedural sky.
    Sky,
    /// An environment probe: the scene captured from a point (default: the centre of its
    /// bounds; `probe:x,y,z` places it), filtered into the light of image-based lighting.
    Probe(Option<[f32; 3]>),
    /// An equirectangular file: .hdr or .exr (linear radiance), .png or .jpg (sRGB).
    File(PathBuf),
}

fn parse_env(s: &str) -> std::result::Result<EnvSource, String> {
    Ok(match s {
        "sky" => EnvSource::Sky,
        "probe" => EnvSource::Probe(None),
        "" => {
            return Err(
                "expected sky, probe, probe:x,y,z or an equirectangular .hdr, .exr, .png or .jpg file".into(),
            )
        }
        s if s.starts_with("probe:") => {
            let v: Vec<f32> = s["probe:".len()..]
                .split(',')
                .map(|c| c.trim().parse::<f32>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| format!("`{s}`: expected probe:x,y,z (three numbers)"))?;
            match v[..] {
                [x, y, z] if v.iter().all(|c| c.is_finite()) => EnvSource::Probe(Some([x, y, z])),
                _ => return Err(format!("`{s}`: expected probe:x,y,z (three finite numbers)")),
            }
        }
        path => EnvSource::File(PathBuf::from(path)),
    })
}

/// Image-based lighting and the environment (every lit sample).
#[derive(Debug, Clone, clap::Args)]
pub struct IblArgs {
    /// Image-based lighting: the environment lights every material (specular and diffuse) in
    /// place of the constant ambient; on or off (default on in gltf_viewer and
    /// image_based_lighting; off in the technique samples, whose truths assume the ambient).
    #[arg(long)]
    pub ibl: Option<Toggle>,
    /// The environment (the sky behind the reflection samples' mirrors, and the light of --ibl):
    /// sky (the procedural sky, the default), an equirectangular file twice as wide as high
    /// (.hdr or .exr: linear radiance; .png or .jpg: sRGB), or probe (the scene
    /// captured from the centre of its bounds, or with probe:x,y,z from that point, with the reflection flags' face
    /// size, mips and --update, in front of the sky; looked up box-projected against the
    /// scene's bounds).
    /// Direction d (+Y up) reads u = 0.5 + atan2(d.x, -d.z) / 2pi, v = acos(d.y) / pi, row 0 at
    /// the top; the image's centre looks toward -Z.
    #[arg(long, value_parser = parse_env)]
    pub env: Option<EnvSource>,
    /// Radiance of the environment = pixel value x this.
    #[arg(long, default_value_t = 1.0, value_parser = parse_non_negative)]
    pub env_intensity: f32,
    /// GGX importance samples per texel of the prefiltered specular cube's importance-sampled
    /// mips (the rough mips are convolved exactly).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub ibl_samples: u32,
    /// Face size of the prefiltered specular cube (a power of two in 8..=1024, at most the
    /// environment's).
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(8..=1024))]
    pub ibl_size: u32,
    /// Multiple-scattering energy compensation of the environment's specular light: on
    /// (default) or off (the glTF specification's single-scattering BRDF exactly).
    #[arg(long, value_enum, default_value = "on")]
    pub energy_compensation: Toggle,
    /// When the environment is filtered: once (default: a static environment, filtered on the
    /// first frame) or every (frame: what a changing environment costs, for timing).
    #[arg(long, value_enum, default_value = "once")]
    pub ibl_update: IblUpdateChoice,
}

/// `--missing-textures`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MissingTextures {
    /// The run fails naming the image.
    Error,
    /// A checker stands in, with a warning.
    Placeholder,
}

/// `--ibl-update`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum IblUpdateChoice {
    /// Filtered once.
    Once,
    /// Filtered every frame.
    Every,
}

impl IblArgs {
    /// The settings when image-based lighting is on (`default_on` without `--ibl`).
    pub fn settings(&self, default_on: bool) -> Option<texmap::passes::ibl::IblSettings> {
        self.ibl
            .map_or(default_on, |t| t == Toggle::On)
            .then_some(texmap::passes::ibl::IblSettings {
                samples: self.ibl_samples,
                face_size: self.ibl_size,
                energy_compensation: self.energy_compensation == Toggle::On,
                update: match self.ibl_update {
                    IblUpdateChoice::Once => texmap::passes::ibl::IblUpdate::Once,
                    IblUpdateChoice::Every => texmap::passes::ibl::IblUpdate::EveryFrame,
                },
                source: match self.env {
                    Some(EnvSource::Probe(at)) => {
                        texmap::passes::ibl::IblSource::Probe(texmap::view::EnvironmentProbe {
                            at: at.map(glam::Vec3::from),
                            box_projected: false,
                        })
                    }
                    _ => texmap::passes::ibl::IblSource::Environment,
                },
            })
    }
}

fn parse_orbit(s: &str) -> std::result::Result<f32, String> {
    match s.parse::<f32>() {
        Ok(d) if d.is_finite() && d.abs() <= 360.0 => Ok(d),
        _ => Err(format!("`{s}`: expected degrees per frame in -360..=360")),
    }
}

fn parse_frames_in_flight(s: &str) -> std::result::Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=4).contains(&n) => Ok(n),
        _ => Err(format!("`{s}`: expected 1 to 4 frames in flight")),
    }
}

fn parse_policy(s: &str) -> std::result::Result<texmap::passes::reflect::UpdatePolicy, String> {
    use texmap::passes::reflect::UpdatePolicy;
    match s {
        "every" | "frame" => Ok(UpdatePolicy::EveryFrame),
        "change" | "on-change" => Ok(UpdatePolicy::OnChange),
        _ => match s.strip_prefix("rr").map(str::parse::<u32>) {
            Some(Ok(k)) if (1..=6).contains(&k) => Ok(UpdatePolicy::RoundRobin(k)),
            _ => Err(format!("`{s}`: expected every, change or rrK with K in 1..=6")),
        },
    }
}

fn parse_shadow_update(s: &str) -> std::result::Result<texmap::passes::shadow::ShadowUpdate, String> {
    use texmap::passes::shadow::ShadowUpdate;
    match s {
        "every" | "frame" => Ok(ShadowUpdate::EveryFrame),
        "change" | "on-change" => Ok(ShadowUpdate::OnChange),
        _ => Err(format!("`{s}`: expected every or change")),
    }
}

fn parse_lookup(s: &str) -> std::result::Result<texmap::passes::reflect::Lookup, String> {
    use texmap::passes::reflect::Lookup;
    match s {
        "cube" => Ok(Lookup::Cube),
        "box" | "parallax" => Ok(Lookup::BoxProjected),
        "sphere" | "spheremap" => Ok(Lookup::SphereMap),
        _ => Err(format!("`{s}`: expected cube, box or sphere")),
    }
}

fn load_image_data(path: &std::path::Path) -> Result<texmap::scene::ImageData> {
    let img = image::open(path)
        .map_err(|e| Error::Invalid(format!("{}: cannot read image: {e}", path.display())))?
        .to_rgba8();
    Ok(texmap::scene::ImageData {
        name: path.display().to_string(),
        width: img.width(),
        height: img.height(),
        rgba8: img.into_raw(),
        rgba16: None,
    })
}

impl ReflectArgs {
    /// Reflection settings, when on (`default_on` without `--reflections`; `lookup` the
    /// sample's default lookup).
    pub fn settings(
        &self,
        default_on: bool,
        lookup: texmap::passes::reflect::Lookup,
    ) -> Option<texmap::passes::reflect::ReflectionSettings> {
        let on = self.reflections.map_or(default_on, |t| t == Toggle::On);
        on.then_some(texmap::passes::reflect::ReflectionSettings {
            face_size: self.face_size,
            mode: self.capture.into(),
            policy: self.update,
            mips: self.mips == Toggle::On,
            lod: self.lod.max(0.0),
            lookup: self.lookup.unwrap_or(lookup),
            sphere_size: self.sphere_size,
            ..Default::default()
        })
    }

    /// The static environment of `--env-faces` (None: not given).
    pub fn environment_faces(&self, ctx: &Context) -> Result<Option<texmap::passes::reflect::Environment>> {
        use texmap::passes::reflect::Environment;
        if let Some(list) = &self.env_faces {
            let paths: Vec<&str> = list.split(',').map(str::trim).collect();
            if paths.len() != 6 {
                return Err(Error::Invalid(format!(
                    "--env-faces: expected six files px,nx,py,ny,pz,nz, got {}",
                    paths.len()
                )));
            }
            let faces = paths
                .iter()
                .map(|p| load_image_data(std::path::Path::new(p)))
                .collect::<Result<Vec<_>>>()?;
            let faces: [texmap::scene::ImageData; 6] =
                faces.try_into().map_err(|_| Error::Invalid("six faces".into()))?;
            return Ok(Some(Environment::from_faces(ctx, &faces)?));
        }
        Ok(None)
    }
}

/// Surface-map options (every sample; the surface-map samples read the rest).
#[derive(Debug, Clone, clap::Args)]
pub struct SurfaceArgs {
    /// Height field applied to every material of the scene that has none: an 8- or 16-bit
    /// grayscale PNG, linear, h in [0, 1] from the red channel, h = 1 on the polygon, high h
    /// outward; UV set 0, clamp to edge.
    #[arg(long)]
    pub height_map: Option<PathBuf>,
    /// Depth S of the height field in texture-coordinate units (parallax); with --height-map and
    /// no --bump-scale also the bump scale.
    #[arg(long, default_value_t = 0.05, value_parser = parse_non_negative)]
    pub height_scale: f32,
    /// Bump mapping: world height of h = 1 over h = 0, for every material with a height field
    /// (0: off).
    #[arg(long, value_parser = parse_non_negative)]
    pub bump_scale: Option<f32>,
    /// Bump mapping's derivatives: forward or central texel differences, or screen (dFdx/dFdy).
    #[arg(long, value_parser = parse_bump_diff)]
    pub bump_diff: Option<texmap::scene::BumpDiff>,
    /// Mip chains of alpha-tested textures: coverage (preserve the cut-out's coverage, default) or
    /// plain (box filter).
    #[arg(long, value_parser = parse_alpha_mips)]
    pub alpha_mips: Option<texmap::scene::AlphaMips>,
    /// Light maps: use this baked light map (a `bake_lightmap` PNG16 with its scale) for the
    /// embedded scene's light-mapped object instead of baking at start-up.
    #[arg(long)]
    pub lightmap: Option<PathBuf>,
    /// Parallax mapping of every material with a height field: none, offset, limited, steep, pom
    /// or relief (each sample has its own default).
    #[arg(long, value_parser = parse_parallax)]
    pub parallax: Option<texmap::scene::ParallaxMode>,
    /// Linear-search layers of steep, pom and relief (without it: --min-steps at normal
    /// incidence to --max-steps at grazing, by |N·V|).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    pub steps: Option<u32>,
    /// Layers at normal incidence when --steps is not given (default 8, or the material's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    pub min_steps: Option<u32>,
    /// Layers at grazing incidence when --steps is not given (default 32, or the material's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    pub max_steps: Option<u32>,
    /// Binary-search steps of relief mapping (default 6, or the material's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=16))]
    pub binary_steps: Option<u32>,
    /// Parallax self-shadowing for the first light: off, on (= hard), hard or soft.
    #[arg(long, value_parser = parse_parallax_shadows)]
    pub parallax_shadows: Option<texmap::scene::ParallaxShadows>,
    /// Light-map resolution (texels a side) of start-up bakes.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=8192))]
    pub lightmap_size: u32,
    /// Sample positions per light-map texel (rounded up to a square).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub bake_samples: u32,
}

fn parse_non_negative(s: &str) -> std::result::Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}`: expected a finite number >= 0")),
    }
}

fn parse_bump_diff(s: &str) -> std::result::Result<texmap::scene::BumpDiff, String> {
    use texmap::scene::BumpDiff;
    match s {
        "forward" => Ok(BumpDiff::Forward),
        "central" => Ok(BumpDiff::Central),
        "screen" => Ok(BumpDiff::Screen),
        _ => Err(format!("`{s}`: expected forward, central or screen")),
    }
}

fn parse_parallax(s: &str) -> std::result::Result<texmap::scene::ParallaxMode, String> {
    use texmap::scene::ParallaxMode;
    match s {
        "none" => Ok(ParallaxMode::None),
        "offset" => Ok(ParallaxMode::Offset),
        "limited" => Ok(ParallaxMode::Limited),
        "steep" => Ok(ParallaxMode::Steep),
        "pom" => Ok(ParallaxMode::Occlusion),
        "relief" => Ok(ParallaxMode::Relief),
        _ => Err(format!(
            "`{s}`: expected none, offset, limited, steep, pom or relief"
        )),
    }
}

fn parse_parallax_shadows(s: &str) -> std::result::Result<texmap::scene::ParallaxShadows, String> {
    use texmap::scene::ParallaxShadows;
    match s {
        "off" => Ok(ParallaxShadows::Off),
        "on" | "hard" => Ok(ParallaxShadows::Hard),
        "soft" => Ok(ParallaxShadows::Soft),
        _ => Err(format!("`{s}`: expected off, on, hard or soft")),
    }
}

fn parse_alpha_mips(s: &str) -> std::result::Result<texmap::scene::AlphaMips, String> {
    use texmap::scene::AlphaMips;
    match s {
        "plain" => Ok(AlphaMips::Plain),
        "coverage" => Ok(AlphaMips::Coverage),
        _ => Err(format!("`{s}`: expected plain or coverage")),
    }
}

impl SurfaceArgs {
    /// The options of `--height-map path --height-scale depth` alone (the other flags at their
    /// defaults), for tools and tests that apply a height map as the samples do.
    pub fn for_height_map(path: &std::path::Path, depth: f32) -> Self {
        // Through the parser, so that every other flag takes its command-line default.
        let depth = depth.to_string();
        let argv = [
            std::ffi::OsStr::new("sample"),
            "--height-map".as_ref(),
            path.as_os_str(),
            "--height-scale".as_ref(),
            depth.as_ref(),
        ];
        SampleArgs::parse_from(argv).surface
    }

    /// Applies the options to `scene`: the `--height-map` to every material without a height
    /// field (non-repeating: parallax discards what leaves [0, 1]²), `--bump-scale`,
    /// `--bump-diff`, `--alpha-mips` and the parallax options to every material.
    pub fn apply(&self, scene: &mut texmap::scene::Scene) -> Result<()> {
        for (flag, v) in [
            ("--steps", self.steps),
            ("--min-steps", self.min_steps),
            ("--max-steps", self.max_steps),
        ] {
            if let Some(n) = v {
                if !(1..=256).contains(&n) {
                    return Err(Error::Invalid(format!("{flag} {n}: expected 1..=256 layers")));
                }
            }
        }
        if self.binary_steps.is_some_and(|k| k > 16) {
            return Err(Error::Invalid("--binary-steps: at most 16".into()));
        }
        use texmap::scene::{SamplerInfo, TextureRef, Wrap};
        if let Some(path) = &self.height_map {
            let img = image::open(path).map_err(|e| {
                Error::Invalid(format!("--height-map {}: cannot read image: {e}", path.display()))
            })?;
            scene.images.push(texmap::scene::ImageData::from_dynamic(
                &path.display().to_string(),
                img,
            ));
            scene.samplers.push(SamplerInfo {
                wrap: [Wrap::Clamp; 2],
                ..Default::default()
            });
            let tex = TextureRef {
                image: scene.images.len() - 1,
                sampler: scene.samplers.len() - 1,
                tex_coord: 0,
                transform: Default::default(),
            };
            for m in &mut scene.materials {
                if m.height_texture.is_none() {
                    m.height_texture = Some(tex);
                    m.height_scale = self.height_scale;
                    // With a parallax mode the map displaces; otherwise it bumps.
                    m.bump_scale = match self.parallax {
                        Some(p) if p != texmap::scene::ParallaxMode::None => self.bump_scale.unwrap_or(0.0),
                        _ => self.bump_scale.unwrap_or(self.height_scale),
                    };
                    m.parallax.clip = true;
                }
            }
        }
        for m in &mut scene.materials {
            if let Some(b) = self.bump_scale {
                m.bump_scale = b;
            }
            if let Some(d) = self.bump_diff {
                m.bump_diff = d;
            }
            if let Some(a) = self.alpha_mips {
                m.alpha_mips = a;
            }
            if let Some(p) = self.parallax {
                m.parallax.mode = p;
            }
            if let Some(sh) = self.parallax_shadows {
                m.parallax.shadows = sh;
            }
            // --min-steps/--max-steps choose layers by angle, so they drop a fixed count.
            if self.min_steps.is_some() || self.max_steps.is_some() {
                m.parallax.steps = 0;
            }
            if let Some(n) = self.steps {
                m.parallax.steps = n;
            }
            if let Some(n) = self.min_steps {
                m.parallax.min_steps = n;
            }
            if let Some(n) = self.max_steps {
                m.parallax.max_steps = n;
            }
            if let Some(k) = self.binary_steps {
                m.parallax.binary_steps = k;
            }
        }
        // Parallax reads the tangent frame: a glTF mesh that had no TANGENT attribute (and no
        // normal map, so none was generated at import) gets MikkTSpace tangents once a height
        // field is applied to it. Such meshes carry the default tangent on every vertex.
        let needs: Vec<usize> = scene
            .objects
            .iter()
            .filter(|o| {
                scene
                    .materials
                    .get(o.material)
                    .is_some_and(|m| m.height_texture.is_some())
            })
            .map(|o| o.mesh)
            .collect();
        let default = texmap::scene::Vertex::default().tangent;
        for mi in needs {
            if let Some(mesh) = scene.meshes.get_mut(mi) {
                if mesh.vertices.iter().all(|v| v.tangent == default) {
                    texmap::scene::tangent::generate(mesh, texmap::scene::tangent::TangentMethod::MikkTSpace);
                }
            }
        }
        Ok(())
    }
}

/// The command line shared by the accumulation samples (accumulation_aa, motion_blur,
/// depth_of_field, soft_shadows); every effect works in each of them.
#[derive(Debug, Clone, clap::Args)]
pub struct AccumArgs {
    /// Sub-frames per accumulated image (each sample has its own default).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub samples: Option<u32>,
    /// Sample pattern of the jitter, lens, shutter and area-light positions: halton (default),
    /// grid, jitter (the classic tables of 1, 2, 3, 4, 8, 15, 24 or 66 points; other counts
    /// extend the 66-point table, with a warning) or random.
    #[arg(long, default_value = "halton")]
    pub pattern: texmap::effects::Pattern,
    /// Seed of the random pattern and the per-dimension shuffles.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Anti-aliasing jitter (a one-pixel box filter): on (default) or off (pixel centres).
    #[arg(long, value_enum, default_value = "on")]
    pub aa: Toggle,
    /// Thin-lens radius in world units (a disk around the eye in the camera's right/up plane).
    #[arg(long, allow_hyphen_values = true)]
    pub aperture: Option<f32>,
    /// Distance of the plane of focus along the view direction (default: autofocus on the surface
    /// under the image centre).
    #[arg(long, allow_hyphen_values = true)]
    pub focus: Option<f32>,
    /// Shutter interval in seconds; 0 turns motion blur off. --motion and --camera-motion are
    /// the displacements over the whole interval, the embedded scenes' motions are velocities.
    #[arg(long, allow_hyphen_values = true)]
    pub shutter: Option<f32>,
    /// Translation "dx,dy,dz" of the scene's first mesh node over the shutter.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub motion: Option<glam::Vec3>,
    /// Translation "dx,dy,dz" of the camera (eye and target) over the shutter.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub camera_motion: Option<glam::Vec3>,
    /// Area light "x,y,z x,y,z x,y,z x,y,z": a parallelogram by its corners in order. It replaces
    /// the scene's first light and is sampled uniformly over its area, one shadow-casting point
    /// light per sub-frame (a spot, with the replaced spot's direction and cone, if that was a
    /// spot).
    #[arg(long, value_parser = parse_area_light, allow_hyphen_values = true)]
    pub area_light: Option<texmap::effects::AreaLight>,
    /// Accumulation buffer precision: rgba32f (default), rgba16f or rgba16unorm.
    #[arg(long, default_value = "rgba32f", value_parser = parse_accum_format)]
    pub accum_format: texmap::passes::accumulate::AccumFormat,
    /// How "add with weight" runs: blend (default; a full-screen blended draw) or compute (a
    /// storage-image compute pass).
    #[arg(long, default_value = "blend", value_parser = parse_accum_method)]
    pub accum_method: texmap::passes::accumulate::AccumMethod,
}

fn parse_vec3(s: &str) -> std::result::Result<glam::Vec3, String> {
    texmap::effects::parse_vec3(s).map_err(|e| e.to_string())
}

fn parse_area_light(s: &str) -> std::result::Result<texmap::effects::AreaLight, String> {
    texmap::effects::AreaLight::parse(s).map_err(|e| e.to_string())
}

fn parse_accum_method(s: &str) -> std::result::Result<texmap::passes::accumulate::AccumMethod, String> {
    use texmap::passes::accumulate::AccumMethod;
    match s {
        "blend" => Ok(AccumMethod::Blend),
        "compute" => Ok(AccumMethod::Compute),
        _ => Err(format!("`{s}`: expected blend or compute")),
    }
}

fn parse_accum_format(s: &str) -> std::result::Result<texmap::passes::accumulate::AccumFormat, String> {
    use texmap::passes::accumulate::AccumFormat;
    match s.to_ascii_lowercase().as_str() {
        "rgba32f" | "f32" => Ok(AccumFormat::Rgba32F),
        "rgba16f" | "f16" => Ok(AccumFormat::Rgba16F),
        "rgba16unorm" | "rgba16" | "unorm16" => Ok(AccumFormat::Rgba16Unorm),
        _ => Err(format!("`{s}`: expected rgba32f, rgba16f or rgba16unorm")),
    }
}

/// `--cube`: how point-light cube faces are rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CubeChoice {
    /// One layered pass.
    Layered,
    /// Six passes.
    Six,
    /// One multiview pass (point-light shadows; layered where the driver is not trusted with it).
    Multiview,
}

/// `--capture`: how a probe's six faces are rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CaptureChoice {
    /// One layered pass.
    Layered,
    /// Six passes.
    Six,
}

impl From<CaptureChoice> for texmap::passes::shadow::CubeMode {
    fn from(c: CaptureChoice) -> Self {
        match c {
            CaptureChoice::Layered => texmap::passes::shadow::CubeMode::Layered,
            CaptureChoice::Six => texmap::passes::shadow::CubeMode::SixPasses,
        }
    }
}

impl From<CubeChoice> for texmap::passes::shadow::CubeMode {
    fn from(c: CubeChoice) -> Self {
        match c {
            CubeChoice::Layered => texmap::passes::shadow::CubeMode::Layered,
            CubeChoice::Six => texmap::passes::shadow::CubeMode::SixPasses,
            CubeChoice::Multiview => texmap::passes::shadow::CubeMode::Multiview,
        }
    }
}

/// `--shading`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ShadingChoice {
    /// The glTF metallic-roughness BRDF.
    Gltf,
    /// Lambert diffuse only.
    Lambert,
}

impl From<ShadingChoice> for texmap::view::Shading {
    fn from(c: ShadingChoice) -> Self {
        match c {
            ShadingChoice::Gltf => texmap::view::Shading::Gltf,
            ShadingChoice::Lambert => texmap::view::Shading::Lambert,
        }
    }
}

/// `--draw-values`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DrawValuesChoice {
    /// Chosen for the driver.
    Auto,
    /// The uniform blocks and push constants.
    Uniforms,
    /// Flat varyings from the vertex stage.
    Varyings,
}

impl From<DrawValuesChoice> for texmap::passes::forward::DrawValues {
    fn from(c: DrawValuesChoice) -> Self {
        use texmap::passes::forward::DrawValues;
        match c {
            DrawValuesChoice::Auto => DrawValues::Auto,
            DrawValuesChoice::Uniforms => DrawValues::Uniforms,
            DrawValuesChoice::Varyings => DrawValues::Varyings,
        }
    }
}

/// `--culling`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CullingChoice {
    /// Every object in every view.
    Off,
    /// Objects outside a view are not drawn in it.
    Frustum,
}

impl From<CullingChoice> for texmap::view::Culling {
    fn from(c: CullingChoice) -> Self {
        match c {
            CullingChoice::Off => texmap::view::Culling::Off,
            CullingChoice::Frustum => texmap::view::Culling::Frustum,
        }
    }
}

/// `on` or `off`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Toggle {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

fn parse_view(s: &str) -> std::result::Result<texmap::passes::forward::ViewMode, String> {
    use texmap::passes::forward::ViewMode;
    Ok(match s {
        "lit" => ViewMode::Lit,
        "shadow" => ViewMode::Shadow,
        "normal" => ViewMode::Normal,
        "depth" => ViewMode::Depth,
        "shadowmap" => ViewMode::ShadowMap,
        "unlit" => ViewMode::Unlit,
        "uv" => ViewMode::Uv,
        "ibl-specular" => ViewMode::IblSpecular,
        "ibl-diffuse" => ViewMode::IblDiffuse,
        "cascades" => ViewMode::Cascades,
        _ => {
            return Err(format!(
            "`{s}`: expected lit, unlit, shadow, shadowmap, normal, depth, uv, ibl-specular, ibl-diffuse or cascades"
        ))
        }
    })
}

fn parse_depth_format(s: &str) -> std::result::Result<texmap::passes::shadow::DepthFormat, String> {
    use texmap::passes::shadow::DepthFormat;
    match s.to_ascii_lowercase().as_str() {
        "d32" => Ok(DepthFormat::D32),
        "d16" => Ok(DepthFormat::D16),
        _ => Err(format!("`{s}`: expected d32 or d16")),
    }
}

fn parse_floats(s: &str) -> std::result::Result<Vec<f32>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f32>()
                .map_err(|_| format!("`{x}` is not a number"))
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .and_then(|v| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(v)
            } else {
                Err("not finite".into())
            }
        })
}

fn parse_bias(s: &str) -> std::result::Result<texmap::passes::shadow::BiasMode, String> {
    use texmap::passes::shadow::BiasMode;
    let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
    match kind {
        "auto" => Ok(BiasMode::Auto),
        "none" => Ok(BiasMode::None),
        "hw" => {
            let v = parse_floats(rest)?;
            match v.as_slice() {
                [c, sl] => Ok(BiasMode::Hardware {
                    constant: *c,
                    slope: *sl,
                    clamp: 0.0,
                }),
                [c, sl, cl] => Ok(BiasMode::Hardware {
                    constant: *c,
                    slope: *sl,
                    clamp: *cl,
                }),
                _ => Err(format!("`{s}`: expected hw:CONSTANT,SLOPE[,CLAMP]")),
            }
        }
        "normal" => match parse_floats(rest)?.as_slice() {
            [t] if *t >= 0.0 => Ok(BiasMode::NormalOffset { texels: *t }),
            _ => Err(format!("`{s}`: expected normal:TEXELS")),
        },
        _ => Err(format!(
            "`{s}`: expected auto, none, hw:C,S[,CLAMP] or normal:TEXELS"
        )),
    }
}

fn parse_filter(s: &str) -> std::result::Result<texmap::passes::shadow::Filter, String> {
    use texmap::passes::shadow::Filter;
    let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
    let arg = |default: f32| -> std::result::Result<f32, String> {
        if rest.is_empty() {
            Ok(default)
        } else {
            match parse_floats(rest)?.as_slice() {
                [x] if *x > 0.0 => Ok(*x),
                _ => Err(format!("`{s}`: bad parameter")),
            }
        }
    };
    match kind {
        "nearest" | "1tap" => Ok(Filter::Nearest),
        "hw" | "hardware" | "2x2" => Ok(Filter::Hardware2x2),
        "poisson16" => Ok(Filter::Poisson {
            taps: 16,
            radius: arg(2.5)?,
        }),
        "poisson32" => Ok(Filter::Poisson {
            taps: 32,
            radius: arg(2.5)?,
        }),
        "pcss" => Ok(Filter::Pcss {
            light_size: arg(0.02)?,
        }),
        k if k.starts_with("pcf") => match k[3..].parse::<u32>() {
            Ok(n) if (1..=15).contains(&n) => Ok(Filter::Pcf(n)),
            _ => Err(format!("`{s}`: expected pcfN with N in 1..=15")),
        },
        _ => Err(format!(
            "`{s}`: expected nearest, hw, pcfN, poisson16, poisson32 or pcss"
        )),
    }
}

impl SampleArgs {
    /// Shadow settings from the command line, when shadows are on (`default_on`: the sample's
    /// default when `--shadows` is not given).
    pub fn shadow_settings(&self, default_on: bool) -> Option<texmap::passes::shadow::ShadowSettings> {
        self.shadow_settings_cascaded(default_on, 0)
    }

    /// [`SampleArgs::shadow_settings`] with `default_cascades` for directional lights when
    /// `--cascades` is not given (0: one scene-fitted map).
    pub fn shadow_settings_cascaded(
        &self,
        default_on: bool,
        default_cascades: u32,
    ) -> Option<texmap::passes::shadow::ShadowSettings> {
        let on = match self.shadows {
            Some(t) => t == Toggle::On,
            None => {
                default_on
                    || matches!(
                        self.view,
                        texmap::passes::forward::ViewMode::Shadow
                            | texmap::passes::forward::ViewMode::ShadowMap
                    )
            }
        };
        on.then_some(texmap::passes::shadow::ShadowSettings {
            size: self.shadow_size,
            format: self.shadow_format,
            bias: self.bias,
            filter: self.filter,
            cube: self.cube.into(),
            update: self.shadow_update,
            cascades: self.cascade.settings(default_cascades),
        })
    }

    /// Renderer options from the command line, image-based lighting off unless `--ibl on`.
    pub fn lit_options(&self, shadows_by_default: bool) -> texmap::passes::lit::LitOptions {
        self.lit_options_ibl(shadows_by_default, false)
    }

    /// The environment of `--env` (or `--env-faces`) times `--env-intensity`; None for the
    /// default sky at intensity 1. With `--env probe` the sky (what the probe sees beyond the
    /// scene).
    pub fn environment(&self, ctx: &Context) -> Result<Option<texmap::passes::reflect::Environment>> {
        use texmap::passes::reflect::{Environment, LinearImage};
        let k = self.env.env_intensity;
        if let Some(e) = self.reflect.environment_faces(ctx)? {
            if k != 1.0 {
                return Err(Error::Invalid(
                    "--env-intensity applies to --env, not --env-faces".into(),
                ));
            }
            return Ok(Some(e));
        }
        match &self.env.env {
            None | Some(EnvSource::Sky) | Some(EnvSource::Probe(_)) if k == 1.0 => Ok(None),
            None | Some(EnvSource::Sky) | Some(EnvSource::Probe(_)) => {
                Ok(Some(Environment::sky_scaled(ctx, k)?))
            }
            Some(EnvSource::File(path)) => {
                let ext = path
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_ascii_lowercase)
                    .unwrap_or_default();
                let image = if ext == "hdr" || ext == "exr" {
                    LinearImage::open(path)?
                } else {
                    let img = load_image_data(path)?;
                    LinearImage::from_srgb8(&img)
                };
                image.check()?;
                let size = (image.height / 2).clamp(16, 1024).next_power_of_two();
                Ok(Some(texmap::passes::equirect::environment_from_equirect(
                    ctx, &image, size, k,
                )?))
            }
        }
    }

    /// A lit renderer of `scene` with `options` and the environment of the command line (read
    /// only when image-based lighting or reflections use it).
    pub fn lit_renderer(
        &self,
        ctx: &Context,
        scene: texmap::scene::Scene,
        frames_in_flight: usize,
        options: texmap::passes::lit::LitOptions,
    ) -> Result<texmap::passes::lit::LitRenderer> {
        let env = if options.ibl.is_some() || options.reflections.is_some() {
            self.environment(ctx)?
        } else {
            None
        };
        texmap::passes::lit::LitRenderer::with_environment(ctx, scene, frames_in_flight, options, env)
    }

    /// Renderer options from the command line, image-based lighting on by default when
    /// `ibl_by_default`.
    pub fn lit_options_ibl(
        &self,
        shadows_by_default: bool,
        ibl_by_default: bool,
    ) -> texmap::passes::lit::LitOptions {
        let mut ibl = self.env.settings(ibl_by_default);
        // `--lookup box` box-projects the environment probe's lookups too.
        if let Some(texmap::passes::ibl::IblSource::Probe(p)) = ibl.as_mut().map(|s| &mut s.source) {
            p.box_projected = self.reflect.lookup == Some(texmap::passes::reflect::Lookup::BoxProjected);
        }
        texmap::passes::lit::LitOptions {
            ibl,
            shadows: self.shadow_settings(shadows_by_default),
            view: self.view,
            // Off unless `--reflections on` or an environment probe's capture needs them; the
            // reflection samples turn it on by default.
            reflections: self.reflect.settings(
                matches!(self.env.env, Some(EnvSource::Probe(_)))
                    && self.env.settings(ibl_by_default).is_some(),
                texmap::passes::reflect::Lookup::Cube,
            ),
            shading: self.shading.into(),
            draw_values: self.draw_values.into(),
            aa: self.aa.settings(),
            culling: self.culling.into(),
            instancing: match self.instancing {
                Toggle::On => texmap::view::Instancing::On,
                Toggle::Off => texmap::view::Instancing::Off,
            },
            depth_prepass: match self.depth_prepass {
                Toggle::On => texmap::view::DepthPrepass::On,
                Toggle::Off => texmap::view::DepthPrepass::Off,
            },
        }
    }
}

fn parse_light(s: &str) -> std::result::Result<texmap::scene::procedural::ShadowLight, String> {
    use texmap::scene::procedural::ShadowLight;
    match s {
        "directional" | "sun" => Ok(ShadowLight::Directional),
        "spot" => Ok(ShadowLight::Spot),
        "point" => Ok(ShadowLight::Point),
        _ => Err(format!("`{s}`: expected directional, spot or point")),
    }
}

fn parse_strength(s: &str) -> std::result::Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}`: expected a strength in [0, 1]")),
    }
}

fn parse_tangents(s: &str) -> std::result::Result<texmap::scene::tangent::TangentMethod, String> {
    use texmap::scene::tangent::TangentMethod;
    match s {
        "mikktspace" | "mikk" => Ok(TangentMethod::MikkTSpace),
        "seed" => Ok(TangentMethod::Seed),
        _ => Err(format!("`{s}`: expected mikktspace or seed")),
    }
}

impl SampleArgs {
    /// The scene of `--scene`, or `embedded()` without it, with the surface-map options applied.
    pub fn scene_or(&self, embedded: impl FnOnce() -> texmap::scene::Scene) -> Result<texmap::scene::Scene> {
        self.scene_or_lit(embedded, true)
    }

    /// The animation options, the time held at --time for a headless run without --frames (its
    /// frames warm the caches up; the written one shows --time).
    pub fn animation(&self) -> AnimArgs {
        let mut a = self.anim.clone();
        a.hold = self.frames.is_none() && !self.windowed().unwrap_or(false);
        a
    }

    /// [`SampleArgs::scene_or`]; a file with no light gets the importer's default sun only when
    /// `default_light`.
    pub fn scene_or_lit(
        &self,
        embedded: impl FnOnce() -> texmap::scene::Scene,
        default_light: bool,
    ) -> Result<texmap::scene::Scene> {
        let mut scene = self.scene_file_or(embedded, default_light)?;
        self.surface.apply(&mut scene)?;
        Ok(scene)
    }

    fn scene_file_or(
        &self,
        embedded: impl FnOnce() -> texmap::scene::Scene,
        default_light: bool,
    ) -> Result<texmap::scene::Scene> {
        match &self.scene {
            Some(path) => {
                let scene = texmap::scene::gltf::load(
                    path,
                    texmap::scene::gltf::ImportOptions {
                        tangents: self.tangents,
                        allow_outside: self.allow_outside_assets,
                        default_light,
                        placeholder_textures: self.missing_textures == MissingTextures::Placeholder,
                        ..Default::default()
                    },
                )?;
                for w in &scene.warnings {
                    let _ = writeln!(std::io::stderr(), "{}: {w}", path.display());
                }
                self.list_materials(&scene);
                Ok(scene)
            }
            None => {
                let scene = embedded();
                self.list_materials(&scene);
                Ok(scene)
            }
        }
    }

    /// `--materials`: one line per material of `scene` on stdout.
    fn list_materials(&self, scene: &texmap::scene::Scene) {
        if !self.materials {
            return;
        }
        for (i, m) in scene.materials.iter().enumerate() {
            let features = texmap::passes::material::feature_names(texmap::passes::material::features_of(m));
            let ignored = if m.ignored_extensions.is_empty() {
                String::new()
            } else {
                format!("; ignored: {}", m.ignored_extensions.join(", "))
            };
            println!(
                "material {i} {:?}: {:?}, features [{}], ior {}{}",
                m.name,
                m.alpha_mode,
                features.join(", "),
                m.ior,
                ignored
            );
        }
    }
}

fn parse_size(s: &str) -> std::result::Result<vk::Extent2D, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT, e.g. 1280x720"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("`{s}`: bad width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("`{s}`: bad height"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("`{s}`: width and height must be 1..=16384"));
    }
    Ok(vk::Extent2D { width: w, height: h })
}
