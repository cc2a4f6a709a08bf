//! Cascaded shadow maps on the level, the camera flying: cascades × map size × split × fit against
//! the ray caster's hard shadow.

use super::*;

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
pub(super) fn cascade_cases(quick: bool) -> Vec<Case> {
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
