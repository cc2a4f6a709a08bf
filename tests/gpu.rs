//! GPU tests on whatever Vulkan device is present (lavapipe in CI), always with the validation
//! layer and synchronization validation on; any error or warning from the layer fails the test.
//! Without a device they skip with a printed reason, unless `ENGINE_REQUIRE_GPU=1`.
#![forbid(unsafe_code)]

mod common;
use common::{assert_clean, context};

use std::cell::Cell;

use ash::vk;
use texmap::graph::{GraphImageDesc, GraphResources, GraphState, Load, PassKind, RenderGraph};
use texmap::passes::readback::Readback;
use texmap::vk::{Access, Context, ContextDesc, FrameRing};

const SIZE: vk::Extent2D = vk::Extent2D { width: 8, height: 8 };

/// Clears an image through the graph and reads it back: exact bytes, no validation message.
#[test]
fn clear_then_readback_is_exact() {
    let Some(ctx) = context("clear_then_readback_is_exact") else {
        return;
    };
    let readback = Readback::new(&ctx, "readback", vk::Format::R8G8B8A8_UNORM, SIZE).unwrap();
    let mut ring = FrameRing::new(&ctx, 2, 8).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let culled_ran = Cell::new(false);
    // Values k/255 are exactly representable in UNORM8.
    let value = [51.0 / 255.0, 102.0 / 255.0, 1.0, 0.0];
    for _ in 0..3 {
        ring.record(|frame| {
            let mut g = RenderGraph::new(&mut state);
            let img = g.create_image("cleared", GraphImageDesc::d2(vk::Format::R8G8B8A8_UNORM, 8, 8));
            let unused = g.create_image("unused", GraphImageDesc::d2(vk::Format::R8G8B8A8_UNORM, 8, 8));
            {
                let mut p = g.add_pass("culled", PassKind::Transfer);
                p.write_discard(unused, Access::TransferDst);
                p.record(|_| {
                    culled_ran.set(true);
                    Ok(())
                });
            }
            let img = {
                let mut p = g.add_pass("clear", PassKind::Transfer);
                let out = p.write_discard(img, Access::TransferDst);
                p.record(move |ctx| {
                    let raw = ctx.image(img)?.raw();
                    ctx.cmd.clear_color_image(raw, value);
                    Ok(())
                });
                out
            };
            readback.add(&mut g, img);
            let compiled = g.compile()?;
            assert_eq!(compiled.plan().culled, ["culled"]);
            compiled.execute(frame, &mut resources)
        })
        .unwrap();
    }
    ring.finish().unwrap();
    assert!(!culled_ran.get(), "a culled pass's closure ran");
    let bytes = readback.bytes().unwrap();
    assert_eq!(bytes.len(), 8 * 8 * 4);
    for px in bytes.chunks_exact(4) {
        assert_eq!(px, [51, 102, 255, 0]);
    }
    // Only the kept pass's image was allocated.
    assert_eq!(resources.len(), 1);
    drop(resources);
    ctx.wait_idle().unwrap();
    assert_clean(&ctx);
}

/// The negative control: the same frame as a colour write followed by a copy, once as planned
/// (clean) and once with the copy's image barrier removed, which synchronization validation must
/// report as a hazard. Proves the harness catches a missing barrier.
#[test]
fn removing_a_barrier_is_caught_by_sync_validation() {
    for remove in [false, true] {
        let Some(ctx) = context("removing_a_barrier_is_caught_by_sync_validation") else {
            return;
        };
        let pipeline = texmap::passes::tonemap::TonemapPass::new(&ctx).unwrap();
        let readback =
            Readback::new(&ctx, "readback", texmap::passes::tonemap::DISPLAY_FORMAT, SIZE).unwrap();
        let mut ring = FrameRing::new(&ctx, 1, 8).unwrap();
        let mut state = GraphState::new();
        let mut resources = GraphResources::new(&ctx);
        ring.record(|frame| {
            let mut g = RenderGraph::new(&mut state);
            let hdr = g.create_image("hdr", GraphImageDesc::d2(vk::Format::R16G16B16A16_SFLOAT, 8, 8));
            let hdr = {
                let mut p = g.add_pass("clear hdr", PassKind::Raster);
                let h = p.color(hdr, Load::Clear([0.25, 0.5, 1.0, 1.0]));
                p.record(|_| Ok(()));
                h
            };
            let display = pipeline.add(&mut g, hdr, SIZE, 1.0);
            readback.add(&mut g, display);
            let mut compiled = g.compile()?;
            if remove {
                let copy = compiled
                    .plan_mut()
                    .passes
                    .iter_mut()
                    .find(|p| p.name == "readback")
                    .unwrap();
                let before = copy.barriers.len();
                copy.barriers.retain(|b| !b.is_image);
                assert_eq!(
                    before - copy.barriers.len(),
                    1,
                    "exactly one image barrier removed"
                );
            }
            compiled.execute(frame, &mut resources)
        })
        .unwrap();
        ring.finish().unwrap();
        drop(resources);
        ctx.wait_idle().unwrap();
        let m = ctx.messages();
        if remove {
            assert!(
                m.errors() > 0,
                "sync validation did not report the missing barrier"
            );
            assert!(
                m.texts().iter().any(|t| t.contains("SYNC-HAZARD")),
                "expected a SYNC-HAZARD message, got {:#?}",
                m.texts()
            );
        } else {
            assert_clean(&ctx);
        }
    }
}

/// Resources dropped while a frame may still use them are destroyed only after the GPU is done,
/// and nothing is left allocated once everything is dropped.
#[test]
fn deferred_destruction_and_no_leaks() {
    let Some(ctx) = context("deferred_destruction_and_no_leaks") else {
        return;
    };
    let baseline = ctx.live_allocations().len();
    {
        let img = ctx
            .create_image(&texmap::vk::ImageDesc::d2(
                "short-lived",
                vk::Format::R8G8B8A8_UNORM,
                SIZE,
                vk::ImageUsageFlags::TRANSFER_DST,
            ))
            .unwrap();
        assert!(ctx.live_allocations().contains(&"short-lived".to_string()));
        drop(img);
        // Retired, not yet destroyed: the next submission might still use it.
        assert!(ctx.pending_destructions() >= 1);
    }
    ctx.submit_and_wait("empty", |_| Ok(())).unwrap();
    ctx.collect_garbage().unwrap();
    assert_eq!(ctx.live_allocations().len(), baseline);
    assert_eq!(ctx.pending_destructions(), 0);
    assert_clean(&ctx);
}

/// Bad arguments come back as errors, never panics or validation messages.
#[test]
fn invalid_requests_are_errors() {
    let Some(ctx) = context("invalid_requests_are_errors") else {
        return;
    };
    let too_big = ctx.info().limits.max_image_dimension2_d + 1;
    let e = ctx
        .create_image(&texmap::vk::ImageDesc::d2(
            "huge",
            vk::Format::R8G8B8A8_UNORM,
            vk::Extent2D {
                width: too_big,
                height: 4,
            },
            vk::ImageUsageFlags::SAMPLED,
        ))
        .unwrap_err();
    assert!(matches!(e, texmap::Error::Unsupported(_)), "{e}");
    let e = ctx
        .create_image(&texmap::vk::ImageDesc::d2(
            "srgb storage",
            vk::Format::R8G8B8A8_SRGB,
            SIZE,
            vk::ImageUsageFlags::STORAGE,
        ))
        .unwrap_err();
    assert!(e.to_string().contains("srgb storage"), "{e}");
    let e = ctx
        .create_buffer(&texmap::vk::BufferDesc {
            name: "empty".into(),
            size: 0,
            usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
            location: texmap::vk::MemoryLocation::CpuToGpu,
        })
        .unwrap_err();
    assert!(matches!(e, texmap::Error::Invalid(_)));
    let e = Context::new(&ContextDesc {
        device: Some("no such device".into()),
        validation: true,
        pipeline_cache_dir: None,
        ..Default::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("no device matches"), "{e}");
    // A format the device cannot use for the asked usage is named, not a validation error.
    let e = ctx
        .create_image(&texmap::vk::ImageDesc::d2(
            "wide",
            vk::Format::R64G64B64A64_SFLOAT,
            vk::Extent2D { width: 4, height: 4 },
            vk::ImageUsageFlags::COLOR_ATTACHMENT,
        ))
        .unwrap_err()
        .to_string();
    assert!(e.contains("R64G64B64A64_SFLOAT") && e.contains("lacks"), "{e}");
    // Extra core features: enabled when the device has them, named when it has not, and an
    // unknown name lists the known ones.
    let with_features = |f: Vec<&'static str>| {
        Context::new(&ContextDesc {
            validation: true,
            pipeline_cache_dir: None,
            device_features: f,
            ..Default::default()
        })
    };
    let e = with_features(vec!["wideLinez"]).unwrap_err().to_string();
    assert!(
        e.contains("unknown device feature `wideLinez`") && e.contains("wideLines"),
        "{e}"
    );
    if ctx.info().is_lavapipe() {
        // What lavapipe 22.3 has and lacks.
        let c = with_features(vec!["wideLines", "shaderFloat64"]).expect("features lavapipe has");
        assert_clean(&c);
        let e = with_features(vec!["textureCompressionASTC_LDR"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("feature textureCompressionASTC_LDR"), "{e}");
    }
    // Extra extensions a caller asks for are checked, and a missing one is named.
    let e = Context::new(&ContextDesc {
        validation: true,
        pipeline_cache_dir: None,
        instance_extensions: vec![c"VK_TEXMAP_no_such_instance_extension"],
        ..Default::default()
    })
    .unwrap_err();
    assert!(
        e.to_string().contains("VK_TEXMAP_no_such_instance_extension"),
        "{e}"
    );
    let e = Context::new(&ContextDesc {
        validation: true,
        pipeline_cache_dir: None,
        device_extensions: vec![c"VK_TEXMAP_no_such_device_extension"],
        ..Default::default()
    })
    .unwrap_err();
    assert!(
        e.to_string().contains("VK_TEXMAP_no_such_device_extension"),
        "{e}"
    );
    assert_clean(&ctx);
}

/// The pipeline cache is written at teardown with a header naming this device, and read back by
/// the next context (a corrupt file is ignored, not fatal).
#[test]
fn pipeline_cache_round_trips_through_disk() {
    let dir = std::env::temp_dir().join(format!("texmap-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let desc = ContextDesc {
        app_name: "pipeline cache".into(),
        validation: true,
        device: None,
        pipeline_cache_dir: Some(dir.clone()),
        ..Default::default()
    };
    let Some(ctx) = context("pipeline_cache_round_trips_through_disk") else {
        return;
    };
    drop(ctx);
    let ctx = Context::new(&desc).unwrap();
    let info = ctx.info().clone();
    drop(texmap::passes::tonemap::TonemapPass::new(&ctx).unwrap());
    assert_clean(&ctx);
    drop(ctx);
    let files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let data = std::fs::read(&files[0]).unwrap();
    assert!(
        texmap::vk::cache_header_matches(&data, &info),
        "cache header does not name this device"
    );
    // Corrupt it: the next context must start with an empty cache and stay clean.
    std::fs::write(&files[0], b"not a pipeline cache").unwrap();
    let ctx = Context::new(&desc).unwrap();
    drop(texmap::passes::tonemap::TonemapPass::new(&ctx).unwrap());
    assert_clean(&ctx);
    drop(ctx);
    assert!(texmap::vk::cache_header_matches(
        &std::fs::read(&files[0]).unwrap(),
        &info
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A compute pass (and a shader variant) through the graph: storage writes made visible to the
/// host by the graph's final barrier.
#[test]
fn compute_pass_writes_a_storage_buffer() {
    let Some(ctx) = context("compute_pass_writes_a_storage_buffer") else {
        return;
    };
    const N: u32 = 1000;
    let bindings = [texmap::vk::Binding {
        binding: 0,
        kind: texmap::vk::BindingKind::StorageBuffer,
        stages: vk::ShaderStageFlags::COMPUTE,
    }];
    let mut results = Vec::new();
    for module in [&texmap::shaders::FILL_COMP, &texmap::shaders::FILL_COMP_SQUARED] {
        let pipeline = ctx
            .create_compute_pipeline(&texmap::vk::ComputePipelineDesc {
                name: module.name,
                shader: module,
                push_constant_size: 12,
                bindings: &bindings,
            })
            .unwrap();
        let out = ctx
            .create_buffer(&texmap::vk::BufferDesc {
                name: "values".into(),
                size: N as u64 * 4,
                usage: vk::BufferUsageFlags::STORAGE_BUFFER,
                location: texmap::vk::MemoryLocation::GpuToCpu,
            })
            .unwrap();
        let mut ring = FrameRing::new(&ctx, 1, 4).unwrap();
        let mut state = GraphState::new();
        let mut resources = GraphResources::new(&ctx);
        ring.record(|frame| {
            let mut g = RenderGraph::new(&mut state);
            let buf = g.import_buffer("values", &out, None);
            let buf = {
                let mut p = g.add_pass("fill", PassKind::Compute);
                let b = p.write_buffer_discard(buf, Access::ComputeStorageWrite);
                let (pipeline, out) = (&pipeline, &out);
                p.record(move |c| {
                    c.cmd.bind_pipeline(pipeline);
                    c.cmd.push_descriptors(
                        pipeline,
                        &[(0, texmap::vk::Descriptor::Storage(out, 0, vk::WHOLE_SIZE))],
                    );
                    c.cmd
                        .push_constants(pipeline, bytemuck::cast_slice(&[N, 3u32, 7u32]));
                    c.cmd.dispatch(N.div_ceil(64), 1, 1);
                    Ok(())
                });
                b
            };
            g.export_buffer(buf, Access::HostRead);
            g.compile()?.execute(frame, &mut resources)
        })
        .unwrap();
        ring.finish().unwrap();
        let values: Vec<u32> = bytemuck::cast_slice(out.mapped().unwrap()).to_vec();
        results.push(values);
    }
    assert!(results[0].iter().enumerate().all(|(i, &v)| v == i as u32 * 3 + 7));
    assert!(results[1].iter().enumerate().all(|(i, &v)| v == (i * i) as u32));
    ctx.wait_idle().unwrap();
    assert_clean(&ctx);
}

/// Every module built from shaders/ is SPIR-V and named after its file.
#[test]
fn shader_modules_are_spirv() {
    assert!(texmap::shaders::ALL.len() >= 6);
    for m in texmap::shaders::ALL {
        assert_eq!(&m.spirv[..4], &0x0723_0203u32.to_le_bytes(), "{}", m.name);
        assert!(m.source.starts_with("shaders/"), "{}", m.source);
    }
    assert_ne!(
        texmap::shaders::FILL_COMP.spirv,
        texmap::shaders::FILL_COMP_SQUARED.spirv
    );
}

/// The context's pipeline cache: one pipeline per description (the name aside), a new one for
/// any field that differs (a specialisation constant, the blend state), shared by clones of the
/// context.
#[test]
fn pipeline_cache_keys_on_every_field_but_the_name() {
    let Some(ctx) = context("pipeline_cache_keys") else {
        return;
    };
    use texmap::shaders::{SKY_FRAG, SKY_VERT};
    use texmap::vk::{Blend, GraphicsPipelineDesc};
    let formats = [vk::Format::R16G16B16A16_SFLOAT];
    let bindings = [texmap::vk::Binding {
        binding: 0,
        kind: texmap::vk::BindingKind::Texture,
        stages: vk::ShaderStageFlags::FRAGMENT,
    }];
    // sky.frag's DISPLAY constant (id 1), 0 or 1.
    let desc = |name, display: u32, blend: &'static [Blend]| {
        let spec: &'static [(u32, u32)] = match display {
            0 => &[(1, 0)],
            _ => &[(1, 1)],
        };
        let mut d = GraphicsPipelineDesc::new(name, &SKY_VERT, Some(&SKY_FRAG));
        d.color_formats = &formats;
        d.blend = blend;
        d.depth_test = false;
        d.depth_write = false;
        d.push_constant_size = 80;
        d.bindings = &bindings;
        d.fragment_specialization = spec;
        d
    };
    let before = ctx.cached_pipelines();
    let a = ctx.graphics_pipeline(&desc("a", 0, &[Blend::Off])).unwrap();
    let renamed = ctx.graphics_pipeline(&desc("renamed", 0, &[Blend::Off])).unwrap();
    assert!(
        std::sync::Arc::ptr_eq(&a, &renamed),
        "the name is not part of the key"
    );
    let other_constant = ctx.graphics_pipeline(&desc("a", 1, &[Blend::Off])).unwrap();
    assert!(
        !std::sync::Arc::ptr_eq(&a, &other_constant),
        "a specialisation constant is"
    );
    let other_blend = ctx.graphics_pipeline(&desc("a", 0, &[Blend::Alpha])).unwrap();
    assert!(!std::sync::Arc::ptr_eq(&a, &other_blend), "the blend state is");
    let clone = ctx.clone();
    let again = clone.graphics_pipeline(&desc("a", 1, &[Blend::Off])).unwrap();
    assert!(
        std::sync::Arc::ptr_eq(&other_constant, &again),
        "clones share the cache"
    );
    assert_eq!(ctx.cached_pipelines() - before, 3);
    drop((a, renamed, other_constant, other_blend, again, clone));
    assert_clean(&ctx);
}

/// A frame whose recording fails (a pass closure's error) commits nothing: the graph state keeps
/// its frame count, history and layouts, so the frames after it run clean under synchronization
/// validation (a state that claimed the failed frame's layouts would give wrong barriers).
#[test]
fn a_failed_frame_leaves_the_graph_state_as_it_was() {
    let Some(ctx) = context("a_failed_frame_leaves_the_graph_state_as_it_was") else {
        return;
    };
    let readback = Readback::new(&ctx, "readback", vk::Format::R8G8B8A8_UNORM, SIZE).unwrap();
    let mut ring = FrameRing::new(&ctx, 1, 8).unwrap();
    let mut state = GraphState::new();
    let mut resources = GraphResources::new(&ctx);
    let mut frame = |state: &mut GraphState, fail: bool| {
        ring.record(|f| {
            let mut g = RenderGraph::new(state);
            let desc = GraphImageDesc::d2(vk::Format::R8G8B8A8_UNORM, SIZE.width, SIZE.height);
            let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC;
            let (h, fresh) = g.persistent_image("history", desc, usage);
            let load = if fresh == texmap::graph::Fresh::Yes {
                Load::Clear([0.2, 0.4, 0.6, 1.0])
            } else {
                Load::Load
            };
            let h = {
                let mut p = g.add_pass("history", PassKind::Raster);
                let h = p.color(h, load);
                p.record(move |_| {
                    if fail {
                        Err(texmap::Error::Invalid("injected failure".into()))
                    } else {
                        Ok(())
                    }
                });
                h
            };
            readback.add(&mut g, h);
            g.compile()?.execute(f, &mut resources)
        })
        .map(|_| ())
    };
    frame(&mut state, false).unwrap();
    frame(&mut state, false).unwrap();
    assert_eq!(state.frame(), 2);
    let err = frame(&mut state, true).unwrap_err();
    assert!(err.to_string().contains("injected failure"), "{err}");
    assert_eq!(state.frame(), 2, "the failed frame was not counted");
    frame(&mut state, false).unwrap();
    frame(&mut state, false).unwrap();
    assert_eq!(state.frame(), 4);
    ring.finish().unwrap();
    // The history kept its first clear through every frame, the failed one included.
    assert!(readback
        .bytes()
        .unwrap()
        .chunks_exact(4)
        .all(|p| p == [51, 102, 153, 255]));
    drop(resources);
    assert_clean(&ctx);
}

/// `Shading::Lambert` is diffuse only: a grey plane lit straight along a tilted sun gives
/// base · cos θ · E (the light's colour in Lambertian units, no ambient), where the glTF BRDF adds
/// its specular lobe on top of a slightly smaller diffuse term.
#[test]
fn lambert_shading_is_base_times_cosine() {
    use glam::{Mat4, Vec3, Vec4};
    use texmap::passes::lit::{render_linear, LitOptions};
    use texmap::scene::procedural::{plane, SceneBuilder};
    use texmap::scene::{Camera, Light, Material};
    use texmap::view::Shading;
    let Some(ctx) = context("lambert_shading_is_base_times_cosine") else {
        return;
    };
    let mut b = SceneBuilder::new();
    let (cos, sin) = (0.8f32, 0.6f32);
    b.lambertian_light(Light::sun(Vec3::new(sin, cos, 0.0), Vec3::ONE))
        .ambient(Vec3::ZERO)
        .camera(Camera {
            eye: Vec3::new(0.0, 3.0, 0.01),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 30f32.to_radians(),
            near: 0.1,
            far: 10.0,
        });
    let mesh = b.mesh(plane(4.0, 1));
    let mat = b.material(Material {
        name: "grey".into(),
        base_color: Vec4::new(0.5, 0.5, 0.5, 1.0),
        roughness: 0.5,
        ..Default::default()
    });
    b.object("plane", mesh, mat, Mat4::IDENTITY);
    let scene = b.build();
    let extent = vk::Extent2D {
        width: 16,
        height: 16,
    };
    let centre = |shading| {
        let options = LitOptions {
            shading,
            ..Default::default()
        };
        let px = render_linear(&ctx, scene.clone(), extent, 1, options).unwrap();
        let i = ((8 * 16 + 8) * 4) as usize;
        Vec3::new(px[i], px[i + 1], px[i + 2])
    };
    let lambert = centre(Shading::Lambert);
    let want = 0.5 * cos;
    assert!(
        (lambert - Vec3::splat(want)).abs().max_element() < 2e-3,
        "Lambert {lambert} against base · cos θ = {want}"
    );
    let gltf = centre(Shading::Gltf);
    assert!(
        (gltf - lambert).abs().max_element() > 1e-2,
        "the glTF BRDF differs ({gltf} against {lambert})"
    );
    assert_clean(&ctx);
}

/// The present step into an external target: at the display's size and format, into a target
/// that can be rendered to, no copy at all (the display forwarded onto the target: the plan has no
/// present pass, and the target holds the same bytes as the copy path's); at the display's size
/// and format a copy, at its size in another format a blit, both the display's exact bytes (RGBA
/// order after readback); in a wider target the display 1:1 in the middle and black bars either
/// side. Validation clean.
#[test]
fn present_copies_or_blits_the_display_image_exactly() {
    use texmap::passes::lit::{LitOptions, LitRenderer};
    use texmap::passes::present;
    use texmap::passes::tonemap::DISPLAY_FORMAT;
    use texmap::vk::ImageDesc;
    let Some(ctx) = context("present_copies_or_blits_the_display_image_exactly") else {
        return;
    };
    let extent = vk::Extent2D {
        width: 96,
        height: 64,
    };
    let wide = vk::Extent2D {
        width: 128,
        height: 64,
    };
    let usage = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC;
    let renderable = usage | vk::ImageUsageFlags::COLOR_ATTACHMENT;
    // (name, format, size, usage, the step expected in the plan)
    let targets = [
        ("same size and format", DISPLAY_FORMAT, extent, usage, "copy"),
        (
            "same size, RGBA",
            vk::Format::R8G8B8A8_SRGB,
            extent,
            usage,
            "blit",
        ),
        ("wider", DISPLAY_FORMAT, wide, usage, "blit"),
        (
            "renderable, same size and format",
            DISPLAY_FORMAT,
            extent,
            renderable,
            "forward",
        ),
    ];
    let mut lit = LitRenderer::with_options(
        &ctx,
        texmap::scene::procedural::forward_demo(0.0),
        1,
        LitOptions::default(),
    )
    .unwrap();
    let mut ring = FrameRing::new(&ctx, 1, 8).unwrap();
    let mut state = GraphState::new();
    let mut res = GraphResources::new(&ctx);
    // All made up front: an image made after another was destroyed can reuse its handle.
    let made: Vec<_> = targets
        .iter()
        .map(|&(name, format, size, usage, _)| {
            (
                ctx.create_image(&ImageDesc::d2(name, format, size, usage))
                    .unwrap(),
                Readback::new(&ctx, "display", DISPLAY_FORMAT, extent).unwrap(),
                Readback::new(&ctx, "target", format, size).unwrap(),
            )
        })
        .collect();
    let mut copied: Option<Vec<u8>> = None;
    for ((name, _, size, _, step), (target, source, shown)) in targets.into_iter().zip(&made) {
        let mut plan = String::new();
        ring.record(|frame| {
            lit.update(frame.slot, extent)?;
            let mut g = RenderGraph::new(&mut state);
            let display = lit.frame(&mut g, frame.slot, extent)?;
            source.add(&mut g, display);
            let t = g.import_image("target", target, None);
            let out = present::add(
                &mut g,
                present::Inputs {
                    display,
                    display_extent: extent,
                    target: t,
                    target_extent: size,
                },
            );
            shown.add(&mut g, out);
            let compiled = g.compile()?;
            plan = compiled.plan().to_text();
            compiled.execute(frame, &mut res)
        })
        .unwrap();
        ring.finish().unwrap();
        let forwarded = plan.contains("display (forwarded onto target)");
        let present_pass = plan.contains("pass ") && plan.contains("\"present blit\"");
        assert_eq!(
            (forwarded, present_pass),
            (step == "forward", step != "forward"),
            "{name}: expected the {step} step:\n{plan}"
        );
        let (src, dst) = (source.rgba8().unwrap(), shown.rgba8().unwrap());
        match (step, &copied) {
            ("copy", _) => copied = Some(dst.clone()),
            ("forward", Some(c)) => assert!(
                *c == dst,
                "{name}: the forwarded frame differs from the copied one"
            ),
            _ => {}
        }
        assert!(
            src.chunks(4).any(|p| p[0] != p[2]),
            "{name}: a grey image cannot show the channel order"
        );
        let x0 = ((size.width - extent.width) / 2) as usize;
        let (sw, tw) = (extent.width as usize * 4, size.width as usize * 4);
        for y in 0..extent.height as usize {
            let row = &dst[y * tw..(y + 1) * tw];
            assert_eq!(
                &row[x0 * 4..x0 * 4 + sw],
                &src[y * sw..(y + 1) * sw],
                "{name}: row {y} differs"
            );
            let bars = row[..x0 * 4].iter().chain(&row[x0 * 4 + sw..]);
            assert!(
                bars.collect::<Vec<_>>()
                    .chunks(4)
                    .all(|p| *p[0] == 0 && *p[1] == 0 && *p[2] == 0),
                "{name}: bars not black in row {y}"
            );
        }
    }
    assert_clean(&ctx);
}

/// Forwarding a transient image onto an imported one ([`RenderGraph::forward_to`]) is refused,
/// changing nothing, when the descriptions differ, the target was already used, or the target
/// lacks a usage the image's passes need; once forwarded, the target's own handle is an error at
/// compile, as is an imported image used beyond the usage it was created with.
#[test]
fn forwarding_is_refused_unless_it_fits_and_misuse_is_an_error() {
    use texmap::graph::ImageHandle;
    use texmap::vk::ImageDesc;
    fn draw(g: &mut RenderGraph<'_, '_>, h: ImageHandle) -> ImageHandle {
        let mut p = g.add_pass("draw", PassKind::Raster);
        let out = p.color(h, Load::Clear([0.0; 4]));
        p.record(|_| Ok(()));
        out
    }
    // Each case in a graph of its own; the body says whether forward_to forwarded.
    macro_rules! refused {
        ($why:expr, |$g:ident| $body:block) => {{
            let mut state = GraphState::new();
            let mut $g = RenderGraph::new(&mut state);
            let forwarded: bool = $body;
            assert!(!forwarded, "forwarded although {}", $why);
        }};
    }
    let Some(ctx) = context("forwarding_is_refused_unless_it_fits_and_misuse_is_an_error") else {
        return;
    };
    let format = vk::Format::B8G8R8A8_SRGB;
    let extent = vk::Extent2D {
        width: 64,
        height: 32,
    };
    let copy = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC;
    let renderable = ctx
        .create_image(&ImageDesc::d2(
            "renderable",
            format,
            extent,
            copy | vk::ImageUsageFlags::COLOR_ATTACHMENT,
        ))
        .unwrap();
    let copy_only = ctx
        .create_image(&ImageDesc::d2("copy only", format, extent, copy))
        .unwrap();
    let desc = GraphImageDesc::d2(format, extent.width, extent.height);
    refused!("the sizes differ", |g| {
        let d = g.create_image("display", GraphImageDesc::d2(format, 32, 32));
        let d = draw(&mut g, d);
        let t = g.import_image("target", &renderable, None);
        g.forward_to(d, t)
    });
    refused!("the target was used before", |g| {
        let t = g.import_image("target", &renderable, None);
        let mut p = g.add_pass("clear target", PassKind::Transfer);
        p.write(t, Access::TransferDst);
        p.record(|_| Ok(()));
        let d = g.create_image("display", desc);
        let d = draw(&mut g, d);
        g.forward_to(d, t)
    });
    refused!("the target cannot be rendered to", |g| {
        let d = g.create_image("display", desc);
        let d = draw(&mut g, d);
        let t = g.import_image("target", &copy_only, None);
        g.forward_to(d, t)
    });
    refused!("the image is imported", |g| {
        let d = g.import_image("display", &copy_only, None);
        let t = g.import_image("target", &renderable, None);
        g.forward_to(d, t)
    });

    // Forwarded: the target's handle is no longer usable.
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let d = g.create_image("display", desc);
    let d = draw(&mut g, d);
    let t = g.import_image("target", &renderable, None);
    assert!(g.forward_to(d, t), "a fitting forward was refused");
    g.export(t, Access::TransferSrc);
    let Err(err) = g.compile() else {
        panic!("using the replaced handle compiled");
    };
    let err = err.to_string();
    assert!(err.contains("forward_to"), "{err}");

    // Rendering into an imported image created without COLOR_ATTACHMENT.
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let t = g.import_image("copy only", &copy_only, None);
    let out = draw(&mut g, t);
    g.export(out, Access::TransferSrc);
    let Err(err) = g.compile() else {
        panic!("a render into a copy-only image compiled");
    };
    let err = err.to_string();
    assert!(err.contains("created with usage"), "{err}");
    drop((renderable, copy_only));
    assert_clean(&ctx);
}

/// The frame driver: frames get consecutive numbers and ring slots, the plan is inspectable
/// before execution, a slot's timings arrive when the slot comes round again (and `finish` gives
/// the last frame's), and a frame whose declaration fails leaves the driver usable.
#[test]
fn frame_driver_numbers_slots_timings_and_failures() {
    let Some(ctx) = context("frame_driver_numbers_slots_timings_and_failures") else {
        return;
    };
    let format = vk::Format::R8G8B8A8_UNORM;
    let readbacks: Vec<Readback> = (0..2)
        .map(|i| Readback::new(&ctx, &format!("readback {i}"), format, SIZE).unwrap())
        .collect();
    let mut driver = texmap::frame::FrameDriver::new(&ctx, 2).unwrap();
    assert_eq!(driver.frames_in_flight(), 2);
    let timed = ctx.info().timestamp_valid_bits > 0;
    // Frame k clears to k·51/255 in red (exact in UNORM8).
    let frame = |driver: &mut texmap::frame::FrameDriver, k: u32, fail: bool| {
        driver.frame_inspect(
            |frame, g| {
                let img = g.create_image("target", GraphImageDesc::d2(format, SIZE.width, SIZE.height));
                let img = {
                    let mut p = g.add_pass("clear", PassKind::Transfer);
                    let out = p.write_discard(img, Access::TransferDst);
                    let value = [k as f32 * 51.0 / 255.0, 0.0, 0.0, 1.0];
                    p.record(move |ctx| {
                        let raw = ctx.image(img)?.raw();
                        ctx.cmd.clear_color_image(raw, value);
                        Ok(())
                    });
                    out
                };
                readbacks[frame.slot].add(g, img);
                if fail {
                    return Err(texmap::Error::Invalid("declaration failed".into()));
                }
                Ok((frame.number, frame.slot, 0usize))
            },
            |compiled, value| {
                value.2 = compiled.plan().passes.len();
                assert!(compiled.plan().passes.iter().any(|p| p.name == "clear"));
                Ok(())
            },
        )
    };
    for k in 0..4u32 {
        let done = frame(&mut driver, k, false).unwrap();
        assert_eq!(done.number, k as u64);
        assert_eq!(done.slot, k as usize % 2);
        assert_eq!(
            done.value.0, done.number,
            "the declaration saw the frame's number"
        );
        assert_eq!(done.value.1, done.slot, "the declaration saw the frame's slot");
        assert!(done.value.2 >= 1, "inspect saw the compiled plan");
        if k < 2 || !timed {
            assert!(
                done.timings.is_empty(),
                "frame {k}: timings before the slot's first frame ended"
            );
        } else {
            assert!(
                done.timings.iter().any(|t| t.name == "clear" && t.ms >= 0.0),
                "{:?}",
                done.timings
            );
        }
        // The slot that comes next holds the frame before this one: once waited, its
        // read-back holds that frame's colour.
        if k >= 1 {
            driver.wait(done.timeline).unwrap();
            let previous = &readbacks[(k as usize - 1) % 2];
            let red = (k - 1) as u8 * 51;
            assert!(previous
                .bytes()
                .unwrap()
                .chunks_exact(4)
                .all(|p| p == [red, 0, 0, 255]));
        }
    }
    let err = frame(&mut driver, 9, true).unwrap_err();
    assert!(err.to_string().contains("declaration failed"), "{err}");
    let done = frame(&mut driver, 4, false).unwrap();
    let last = driver.finish().unwrap();
    assert_eq!(timed, last.iter().any(|t| t.name == "clear"), "{last:?}");
    let red = 4 * 51;
    assert!(readbacks[done.slot]
        .bytes()
        .unwrap()
        .chunks_exact(4)
        .all(|p| p == [red, 0, 0, 255]));
    drop(driver);
    assert_clean(&ctx);
}
