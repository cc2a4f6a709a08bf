//! A scene edited while it renders: every `--edit-every N` frames (default 10; 0: never) the
//! sample adds a textured sphere (a new mesh, a new material with a new texture) and a
//! shadow-casting spot light over the scene, and N frames later removes them again. Frames in
//! flight keep what they read until they complete; the frame after a removal equals the scene
//! that never had them. `--timings` shows what an edit costs (the wall time's maximum against
//! its median). As a level would, it makes the lighting pipelines for the light set the edits
//! reach at load time (`LitRenderer::pipeline_warmup`), so that no edit waits for them.
//!
//! ```text
//! dynamic_scene --headless --frames 120 --edit-every 10 --timings
//! dynamic_scene --scene DamagedHelmet.glb --edit-every 5 --timings   # a model on a floor
//! ```
#![forbid(unsafe_code)]

use glam::{Mat4, Vec3, Vec4};
use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::procedural::{self, checker_texture, uv_sphere};
use texmap::scene::{
    ImageId, Light, LightId, Material, MaterialId, MeshId, ObjectId, SamplerId, SamplerInfo, Scene,
};
use texmap::vk::Context;
use texmap::Result;

/// What one edit adds, by id.
#[derive(Debug, Clone, Copy)]
struct Added {
    mesh: MeshId,
    material: MaterialId,
    image: ImageId,
    sampler: SamplerId,
    object: ObjectId,
    light: LightId,
}

struct DynamicScene {
    lit: LitRenderer,
    frame: samples::FrameOptions,
    /// Frames between edits (0: none).
    every: u64,
    /// What the last edit added, while it is in the scene.
    added: Option<Added>,
    /// Where the sphere goes and the spot light shines: above the middle of the scene.
    top: Vec3,
    /// The scene's size (the bounds' diagonal).
    size: f32,
    /// `--timings`: when the last frame's update began, and each frame's wall time (start to
    /// start) with the edit it made.
    timings: bool,
    last_start: Option<std::time::Instant>,
    walls: Vec<(u64, Option<&'static str>, f64)>,
    /// The edit the frame now running made.
    edit: Option<&'static str>,
    /// Per edit frame, what its update uploaded.
    uploads: std::collections::HashMap<u64, texmap::scene::Uploaded>,
    /// After each removal's update: GPU memory (allocated bytes, block bytes, allocations).
    memory: Vec<(u64, u64, usize)>,
    /// `--stream`: the arguments a background load reads the file with, the load under way, and
    /// the list lengths before the loaded copy was placed (what a removal truncates to).
    stream: Option<SampleArgs>,
    loading: Option<std::thread::JoinHandle<Result<Scene>>>,
    placed: Option<([usize; 6], texmap::scene::animation::Animations)>,
}

/// A file's scene on a floor under its bounds (the embedded scene has a ground of its own).
fn on_a_floor(mut scene: Scene) -> Scene {
    let (lo, hi) = scene.bounds();
    let size = (hi - lo).length().max(1e-3);
    let floor = scene.add_mesh(procedural::plane(size * 3.0, 4));
    let grey = scene.add_material(Material::color("floor", Vec3::splat(0.6), 0.8));
    let centre = (lo + hi) * 0.5;
    scene.add_object(
        "floor",
        floor,
        grey,
        Mat4::from_translation(Vec3::new(centre.x, lo.y - size * 0.01, centre.z)),
    );
    scene
}

/// The material an edit adds, its texture the scene's image `image`.
fn edit_material(image: usize) -> Material {
    Material {
        base_color: Vec4::ONE,
        base_color_texture: Some(texmap::scene::TextureRef {
            image,
            sampler: 0,
            tex_coord: 0,
            transform: Default::default(),
        }),
        ..Material::color("edit", Vec3::ONE, 0.4)
    }
}

/// The shadow-casting spot light an edit adds, shining on `top` from above.
fn edit_light(top: Vec3, size: f32) -> Light {
    let eye = top + Vec3::new(0.3, 1.0, 0.2) * size * 0.6;
    Light::spot_candela(
        eye,
        top - eye,
        Vec3::new(1.0, 0.9, 0.8),
        size * size * 0.8,
        0.35,
        0.6,
    )
}

impl DynamicScene {
    /// Adds the sphere, its material and texture, and the spot light.
    fn add(&mut self) {
        let s = &mut self.lit.scene;
        let radius = self.size * 0.05;
        let mesh = s.add_mesh(uv_sphere(radius, 32, 16));
        let image = s.add_image(checker_texture(256, 8, [230, 200, 40, 255], [40, 60, 200, 255]));
        let sampler = s.add_sampler(SamplerInfo::default());
        let material = s.add_material(Material {
            base_color_texture: s.texture(image, sampler),
            ..edit_material(0)
        });
        let object = s.add_object(
            "edit sphere",
            mesh,
            material,
            Mat4::from_translation(self.top + Vec3::Y * radius),
        );
        let light = s.add_light(edit_light(self.top, self.size));
        self.added = Some(Added {
            mesh,
            material,
            image,
            sampler,
            object,
            light,
        });
    }

    /// `--stream`: places the background load's copy of the file beside the scene once it is
    /// loaded; returns whether it did.
    fn place_loaded(&mut self) -> Result<bool> {
        if !self.loading.as_ref().is_some_and(|l| l.is_finished()) {
            return Ok(false);
        }
        let loaded = match self.loading.take().map(std::thread::JoinHandle::join) {
            Some(Ok(scene)) => scene?,
            _ => return Err(texmap::Error::Invalid("the background load panicked".into())),
        };
        let s = &mut self.lit.scene;
        self.placed = Some((
            [
                s.meshes.len(),
                s.materials.len(),
                s.images.len(),
                s.samplers.len(),
                s.objects.len(),
                s.lights.len(),
            ],
            s.animations.clone(),
        ));
        // Beside the first copy, without the file's own lights.
        let mut copy = loaded;
        copy.lights.clear();
        s.merge(copy, Mat4::from_translation(Vec3::X * self.size * 0.6));
        Ok(true)
    }

    /// Removes what [`DynamicScene::add`] added, by id: the light first, then each element once
    /// nothing uses it; and a placed copy of the file (everything after the lengths it found).
    fn remove(&mut self, a: Added) -> Result<()> {
        if let Some(([meshes, materials, images, samplers, objects, lights], animations)) = self.placed.take()
        {
            let s = &mut self.lit.scene;
            s.animations = animations;
            s.objects.truncate(objects);
            s.lights.truncate(lights);
            s.materials.truncate(materials);
            s.images.truncate(images);
            s.samplers.truncate(samplers);
            s.meshes.truncate(meshes);
        }
        // A load still under way is let go (its copy is never placed).
        self.loading = None;
        let s = &mut self.lit.scene;
        s.remove_light(a.light)?;
        s.remove_object(a.object)?;
        s.remove_material(a.material)?;
        s.remove_image(a.image)?;
        s.remove_sampler(a.sampler)?;
        s.remove_mesh(a.mesh)?;
        self.added = None;
        Ok(())
    }
}

impl Sample for DynamicScene {
    const NAME: &'static str = "dynamic_scene";

    fn camera(&mut self) -> Option<&mut texmap::scene::Camera> {
        Some(&mut self.lit.scene.camera)
    }

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let scene = match args.scene {
            Some(_) => on_a_floor(args.scene_or(Scene::default)?),
            None => procedural::forward_demo(0.0),
        };
        let (lo, hi) = scene.bounds();
        let centre = (lo + hi) * 0.5;
        let options = args.lit_options(true);
        let (top, size) = (Vec3::new(centre.x, hi.y, centre.z), (hi - lo).length().max(1e-3));
        let mut lit = args.lit_renderer(ctx, scene, frames_in_flight, options)?;
        lit.upload_budget = args.upload_budget.map(|k| u64::from(k) * 1024);
        // As a level loads: the lighting pipelines for the light set the edits reach, so that
        // the first edit does not wait for their creation.
        let mut lights = lit.scene.lights.clone();
        lights.push(edit_light(top, size));
        let mut materials = lit.scene.materials.clone();
        materials.push(edit_material(0));
        let t0 = std::time::Instant::now();
        if u64::from(args.edit_every) > 0 {
            lit.pipeline_warmup(&lights, &materials)()?;
            if args.timings {
                println!(
                    "pipelines for the edited light set made at load: {:.1} ms",
                    t0.elapsed().as_secs_f64() * 1e3
                );
            }
        }
        Ok(Self {
            top,
            size,
            lit,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
            every: u64::from(args.edit_every),
            added: None,
            timings: args.timings,
            last_start: None,
            walls: Vec::new(),
            edit: None,
            uploads: Default::default(),
            memory: Vec::new(),
            stream: match (args.stream, &args.scene) {
                (true, Some(_)) => Some(args.clone()),
                (true, None) => {
                    eprintln!("dynamic_scene: --stream ignored: it loads the --scene file again");
                    None
                }
                _ => None,
            },
            loading: None,
            placed: None,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        if self.timings {
            let now = std::time::Instant::now();
            if let Some(prev) = self.last_start {
                let ms = now.duration_since(prev).as_secs_f64() * 1e3;
                self.walls.push((info.number - 1, self.edit, ms));
            }
            self.last_start = Some(now);
        }
        self.edit = None;
        if self.every > 0 && info.number > 0 && info.number % self.every == 0 {
            self.edit = Some(match self.added {
                Some(a) => {
                    self.remove(a)?;
                    "remove"
                }
                None => {
                    self.add();
                    if let Some(args) = self.stream.clone() {
                        // Off the render thread: the frames go on while the file loads.
                        self.loading = Some(std::thread::spawn(move || args.scene_or(Scene::default)));
                    }
                    "add"
                }
            });
        }
        if self.edit.is_none() && self.place_loaded()? {
            self.edit = Some("placed");
        }
        self.lit.update(info.slot, info.extent)?;
        if self.edit.is_none() && self.lit.last_upload().bytes() > 0 {
            // The rest of an earlier edit, spread by --upload-budget.
            self.edit = Some("upload");
        }
        if self.edit.is_some() {
            self.uploads.insert(info.number, self.lit.last_upload());
        }
        if self.edit == Some("remove") {
            self.memory.push(self.lit.context().memory_in_use());
        }
        Ok(())
    }

    fn finish(&mut self, _args: &SampleArgs) -> Result<()> {
        // Memory after each add-remove cycle: the first cycle's level against the last's.
        if let (Some(first), Some(last)) = (self.memory.first(), self.memory.last()) {
            let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
            println!(
                "gpu memory after add-remove cycle 1: {:.3} MiB allocated in {} allocations ({:.3} MiB of blocks); after cycle {}: {:.3} MiB in {} ({:.3} MiB of blocks)",
                mib(first.0),
                first.2,
                mib(first.1),
                self.memory.len(),
                mib(last.0),
                last.2,
                mib(last.1)
            );
        }
        // Each edit's frame against the frames without one (the run's own lines give the
        // whole distribution).
        let mut plain: Vec<f64> = self.walls.iter().filter(|w| w.1.is_none()).map(|w| w.2).collect();
        if plain.is_empty() || self.walls.iter().all(|w| w.1.is_none()) {
            return Ok(());
        }
        plain.sort_by(f64::total_cmp);
        let median = plain[plain.len() / 2];
        println!(
            "frames without an edit: median wall {median:.3} ms over {}",
            plain.len()
        );
        for (number, edit, ms) in self.walls.iter().filter_map(|w| w.1.map(|e| (w.0, e, w.2))) {
            println!(
                "  frame {number:>4} ({edit:<6}) wall {ms:9.3} ms = {:6.1} x the median; {}",
                ms / median,
                self.uploads.get(&number).copied().unwrap_or_default()
            );
        }
        Ok(())
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>> {
        samples::lit_frame(&self.lit, g, info.slot, info.extent, &self.frame).map(Some)
    }

    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        self.frame.float_image()
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<DynamicScene>()
}
