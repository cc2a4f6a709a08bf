//! Scale: a level of thousands of props, repeats of a handful of meshes (crates, poles, rocks,
//! barrels), under a sun with cascaded shadows, seen by a camera flying low over it. The camera
//! views draw only what their frustum may see (`--culling frustum`, default) and draw repeats of
//! a mesh and material as instanced draws (`--instancing on`, default); `--timings` shows what
//! each costs. The image is the same with either off.
//!
//! ```text
//! many_objects --objects 10000 --timings
//! many_objects --objects 50000 --culling off --instancing off --timings   # one draw per prop
//! many_objects --time 4                                                    # the flight 4 s in
//! ```
#![forbid(unsafe_code)]

use glam::{Mat4, Quat, Vec3};
use samples::{FrameInfo, Sample, SampleArgs};
use texmap::graph::{ImageHandle, RenderGraph};
use texmap::passes::lit::LitRenderer;
use texmap::scene::procedural::{cuboid, cylinder, plane, uv_sphere, SceneBuilder};
use texmap::scene::{Camera, Light, Material, Scene};
use texmap::vk::Context;
use texmap::Result;

/// Cascades of the sun's shadow.
const CASCADES: u32 = 4;

/// The level: `n` props on a square field (4 m apart), deterministic.
fn level(n: usize) -> Scene {
    let mut b = SceneBuilder::new();
    let side = (n as f32).sqrt().ceil().max(1.0) as usize;
    let size = side as f32 * 4.0;
    let ground = b.mesh(plane(size + 8.0, 8));
    let crate_mesh = b.mesh(cuboid(Vec3::ONE));
    let pole = b.mesh(cylinder(0.15, 4.0, 12));
    let rock = b.mesh(uv_sphere(0.8, 10, 6));
    let barrel = b.mesh(cylinder(0.45, 1.1, 16));
    let grass = b.material(Material::color("ground", Vec3::new(0.32, 0.42, 0.25), 0.9));
    let wood = b.material(Material::color("wood", Vec3::new(0.55, 0.38, 0.2), 0.7));
    let metal = b.material(Material {
        name: "metal".into(),
        base_color: glam::Vec4::new(0.7, 0.7, 0.72, 1.0),
        metallic: 1.0,
        roughness: 0.35,
        ..Default::default()
    });
    let stone = b.material(Material::color("stone", Vec3::splat(0.45), 0.95));
    let paint = b.material(Material::color("paint", Vec3::new(0.7, 0.15, 0.1), 0.5));
    b.object("ground", ground, grass, Mat4::IDENTITY);
    // A small deterministic generator: the same level every run.
    let mut s = 0x9e37_79b9u32;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s as f32 / u32::MAX as f32
    };
    for i in 0..n {
        let (x, z) = ((i % side) as f32, (i / side) as f32);
        let p = Vec3::new(
            (x + 0.2 + 0.6 * rnd()) * 4.0 - size * 0.5,
            0.0,
            (z + 0.2 + 0.6 * rnd()) * 4.0 - size * 0.5,
        );
        let turn = Quat::from_rotation_y(rnd() * std::f32::consts::TAU);
        let (mesh, material, lift, scale) = match (rnd() * 4.0) as u32 {
            0 => (crate_mesh, wood, 0.5, Vec3::ONE),
            1 => (pole, metal, 2.0, Vec3::ONE),
            2 => (rock, stone, 0.3, Vec3::new(1.0, 0.6, 1.2)),
            _ => (barrel, paint, 0.55, Vec3::ONE),
        };
        let t = Mat4::from_scale_rotation_translation(scale, turn, p + Vec3::Y * lift);
        b.object("prop", mesh, material, t);
    }
    b.light(Light::directional_lux(
        Vec3::new(-0.45, 0.7, 0.35),
        Vec3::new(1.0, 0.96, 0.9),
        std::f32::consts::PI,
    ));
    b.ambient(Vec3::new(0.12, 0.14, 0.18));
    b.camera(flight(n, 0.0));
    b.build()
}

/// The camera at `t` seconds: low over the field, circling its middle.
fn flight(n: usize, t: f32) -> Camera {
    let size = (n as f32).sqrt().ceil().max(1.0) * 4.0;
    let a = 0.15 * t;
    let r = size * 0.3;
    let eye = Vec3::new(r * a.cos(), 6.0, r * a.sin());
    Camera {
        eye,
        target: eye + Vec3::new(-a.sin(), -0.25, a.cos()) * 10.0,
        up: Vec3::Y,
        fov_y: 55f32.to_radians(),
        near: 0.2,
        far: size.max(60.0),
    }
}

struct ManyObjects {
    lit: LitRenderer,
    /// The lit frame's optional steps (`--vignette`, `--grain`).
    frame: samples::FrameOptions,
    objects: usize,
    /// Whether the camera flies (the embedded level, headless, no `--orbit`).
    fly: bool,
    /// The flight's time at frame 0 (`--time`).
    start: f32,
}

impl Sample for ManyObjects {
    const NAME: &'static str = "many_objects";

    fn camera(&mut self) -> Option<&mut Camera> {
        Some(&mut self.lit.scene.camera)
    }

    fn new(ctx: &Context, args: &SampleArgs, frames_in_flight: usize) -> Result<Self> {
        let objects = args.objects as usize;
        let scene = args.scene_or(|| level(objects))?;
        let mut options = args.lit_options(true);
        options.shadows = args.shadow_settings_cascaded(true, CASCADES);
        Ok(Self {
            lit: args.lit_renderer(ctx, scene, frames_in_flight, options)?,
            frame: samples::FrameOptions::new(ctx, args, frames_in_flight)?,
            objects,
            fly: args.scene.is_none() && args.orbit.is_none() && !args.window,
            start: args.anim.time,
        })
    }

    fn update(&mut self, info: &FrameInfo) -> Result<()> {
        if self.fly {
            self.lit.scene.camera = flight(self.objects, self.start + info.time);
        }
        self.lit.update(info.slot, info.extent)
    }

    fn frame<'a>(&'a self, g: &mut RenderGraph<'_, 'a>, info: &FrameInfo) -> Result<Option<ImageHandle>> {
        samples::lit_frame(&self.lit, g, info.slot, info.extent, &self.frame).map(Some)
    }

    fn float_image(&self) -> Result<Option<Vec<f32>>> {
        self.frame.float_image()
    }
}

fn main() -> std::process::ExitCode {
    samples::main::<ManyObjects>()
}
