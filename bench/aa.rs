//! Anti-aliasing in the real-time frame (MSAA, alpha to coverage) against accumulated sub-frames,
//! and the side-by-side crops.

use super::*;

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
pub(super) fn aa_cases(quick: bool, counts: &[u32]) -> Vec<Case> {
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
pub(super) fn aa_crops(ctx: &Context, path: &Path) -> Result<()> {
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
