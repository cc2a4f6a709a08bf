//! CPU-only render-graph tests: culling, exact barrier plans, errors, history freshness and
//! transient reuse. `compile()` makes no Vulkan calls, so none of these needs a device.
#![forbid(unsafe_code)]

use std::rc::Rc;

use ash::vk;
use texmap::graph::{Fresh, GraphImageDesc, GraphState, Load, PassKind, RenderGraph, ResourceOrigin};
use texmap::vk::{Access, Barrier};
use texmap::GraphError;

const COLOR: vk::Format = vk::Format::R8G8B8A8_UNORM;
const DEPTH: vk::Format = vk::Format::D32_SFLOAT;

fn d2(format: vk::Format) -> GraphImageDesc {
    GraphImageDesc::d2(format, 64, 32)
}

#[test]
fn culled_pass_closure_is_dropped_without_running() {
    let mut state = GraphState::new();
    let ran = Rc::new(std::cell::Cell::new(false));
    let mut g = RenderGraph::new(&mut state);
    let unused = g.create_image("unused", d2(COLOR));
    let out = g.create_image("out", d2(COLOR));
    {
        let flag = ran.clone();
        let mut p = g.add_pass("nobody reads me", PassKind::Raster);
        p.color(unused, Load::Clear([0.0; 4]));
        p.record(move |_| {
            flag.set(true);
            Ok(())
        });
    }
    let out = {
        let mut p = g.add_pass("kept", PassKind::Raster);
        let out = p.color(out, Load::Clear([1.0; 4]));
        p.record(|_| Ok(()));
        out
    };
    g.export(out, Access::TransferSrc);
    let compiled = g.compile().expect("compiles");
    let plan = compiled.plan();
    assert_eq!(plan.culled, vec!["nobody reads me".to_string()]);
    assert_eq!(plan.passes.len(), 1);
    assert_eq!(plan.passes[0].name, "kept");
    assert_eq!(plan.stats.culled_passes, 1);
    assert_eq!(compiled.recorded_passes(), 1);
    // The culled closure was dropped by compile (its captured Rc released) and never ran.
    assert_eq!(Rc::strong_count(&ran), 1);
    assert!(!ran.get());
    // The culled pass's image gets no memory.
    let unused_res = plan.resources.iter().find(|r| r.name == "unused").unwrap();
    assert!(!unused_res.used);
    assert_eq!(plan.stats.transient_resources, 1);
    assert_eq!(plan.stats.unused_resources, 1);
}

/// A frame whose output nothing in the frame reads: a shadow pass feeds the lighting, the
/// lighting writes the view, a HUD pass draws over it.
fn view_frame(state: &mut GraphState, keep: bool, watch: bool) -> Result<texmap::graph::Plan, GraphError> {
    let mut g = RenderGraph::new(state);
    let map = g.create_image("map", d2(DEPTH));
    let view = g.create_image("view", d2(COLOR));
    let map = g
        .add_pass("shadow", PassKind::Raster)
        .depth(map, Load::Clear(1.0));
    let view = {
        let mut p = g.add_pass("lighting", PassKind::Raster);
        p.read(map, Access::FragmentSampled);
        p.color(view, Load::Clear([0.0; 4]))
    };
    if keep {
        g.keep(view);
    }
    if watch {
        g.watch(view);
    }
    // A later write of the kept image is allowed; nothing reads or keeps this version.
    g.add_pass("hud", PassKind::Raster).color(view, Load::Load);
    g.compile().map(|c| c.commit())
}

#[test]
fn kept_views_are_roots_and_watched_views_are_reported() {
    let mut state = GraphState::new();
    // Nothing reads the view: without a root the frame has nothing to do.
    assert_eq!(
        view_frame(&mut state, false, false).unwrap_err(),
        GraphError::NoRoots
    );
    // Kept: the lighting and the shadow pass feeding it run; the HUD after it is culled; the
    // view is stored, alive to the end of the frame, and gets no final barrier.
    let plan = view_frame(&mut state, true, false).unwrap();
    let kept: Vec<_> = plan.passes.iter().map(|p| p.name.as_ref()).collect();
    assert_eq!(kept, ["shadow", "lighting"]);
    assert_eq!(plan.culled, ["hud"]);
    assert!(plan.final_barriers.is_empty());
    assert!(plan.unread_views.is_empty());
    assert_eq!(plan.passes[1].colors[0].store, vk::AttachmentStoreOp::STORE);
    // Watched, not kept, with another root in the frame: the view's passes are culled and the
    // plan names it (the graph logs one warning for it).
    let mut g = RenderGraph::new(&mut state);
    let other = g.create_image("other", d2(COLOR));
    let other = g
        .add_pass("other", PassKind::Raster)
        .color(other, Load::Clear([0.0; 4]));
    g.export(other, Access::TransferSrc);
    let view = g.create_image("view", d2(COLOR));
    let view = g
        .add_pass("lighting", PassKind::Raster)
        .color(view, Load::Clear([0.0; 4]));
    g.watch(view);
    let plan = g.compile().unwrap().commit();
    assert_eq!(plan.culled, ["lighting"]);
    assert_eq!(plan.unread_views, ["view"]);
    // Kept and watched: nothing to report.
    let plan = view_frame(&mut state, true, true).unwrap();
    assert!(plan.unread_views.is_empty());
    // Keeping a version nothing wrote is an error.
    let mut g = RenderGraph::new(&mut state);
    let never = g.create_image("never", d2(COLOR));
    g.keep(never);
    assert!(matches!(g.compile(), Err(GraphError::ReadOfUnwritten { .. })));
}

#[test]
fn culling_follows_reads_transitively() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let a = g.create_image("a", d2(COLOR));
    let b = g.create_image("b", d2(COLOR));
    let c = g.create_image("c", d2(COLOR));
    let a = g
        .add_pass("make a", PassKind::Raster)
        .color(a, Load::Clear([0.0; 4]));
    let b = {
        let mut p = g.add_pass("a to b", PassKind::Raster);
        p.read(a, Access::FragmentSampled);
        p.color(b, Load::Clear([0.0; 4]))
    };
    // Overwrites b without reading it: "a to b" and "make a" feed nothing that is kept.
    let b2 = g
        .add_pass("clear b", PassKind::Raster)
        .color(b, Load::Clear([0.5; 4]));
    let c = {
        let mut p = g.add_pass("b to c", PassKind::Raster);
        p.read(b2, Access::FragmentSampled);
        p.color(c, Load::Clear([0.0; 4]))
    };
    g.export(c, Access::TransferSrc);
    let plan = g.compile().unwrap().plan().clone();
    let kept: Vec<_> = plan.passes.iter().map(|p| p.name.as_ref()).collect();
    assert_eq!(kept, ["clear b", "b to c"]);
    assert_eq!(plan.culled, ["make a", "a to b"]);
}

#[test]
fn depth_write_then_fragment_sampled_read_gives_exactly_one_depth_barrier() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let shadow = g.create_image("shadow map", d2(DEPTH));
    let lit = g.create_image("lit", d2(COLOR));
    let shadow = g
        .add_pass("shadow", PassKind::Raster)
        .depth(shadow, Load::Clear(1.0));
    let lit = {
        let mut p = g.add_pass("lighting", PassKind::Raster);
        p.read(shadow, Access::FragmentSampled);
        p.color(lit, Load::Clear([0.0; 4]))
    };
    g.export(lit, Access::TransferSrc);
    let plan = g.compile().unwrap().plan().clone();
    let shadow_id = plan
        .resources
        .iter()
        .position(|r| r.name == "shadow map")
        .unwrap() as u32;
    let b: Vec<_> = plan.passes[1]
        .barriers
        .iter()
        .filter(|b| b.resource == shadow_id)
        .collect();
    assert_eq!(b.len(), 1);
    assert!(b[0].is_image);
    assert_eq!(
        b[0].barrier,
        Barrier {
            src_stage: vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
            src_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
            dst_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
            dst_access: vk::AccessFlags2::SHADER_SAMPLED_READ,
            old_layout: vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            new_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }
    );
    // The first use of the shadow map discards: UNDEFINED, nothing to wait for.
    assert_eq!(
        plan.passes[0].barriers[0].barrier,
        Barrier {
            src_stage: vk::PipelineStageFlags2::NONE,
            src_access: vk::AccessFlags2::NONE,
            dst_stage: vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
            dst_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ
                | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
            old_layout: vk::ImageLayout::UNDEFINED,
            new_layout: vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
        }
    );
    // The shadow map's usage is derived from its accesses.
    assert_eq!(
        plan.resources[shadow_id as usize].image_usage,
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED
    );
}

#[test]
fn color_write_then_transfer_read_barrier() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let img = g.create_image("color", d2(COLOR));
    let buf = g.create_buffer("copy", 64 * 32 * 4);
    let img = g
        .add_pass("draw", PassKind::Raster)
        .color(img, Load::Clear([0.0; 4]));
    let buf = {
        let mut p = g.add_pass("copy", PassKind::Transfer);
        p.read(img, Access::TransferSrc);
        p.write_buffer_discard(buf, Access::TransferDst)
    };
    g.export_buffer(buf, Access::HostRead);
    let plan = g.compile().unwrap().plan().clone();
    let copy = &plan.passes[1];
    let img_barriers: Vec<_> = copy.barriers.iter().filter(|b| b.is_image).collect();
    assert_eq!(img_barriers.len(), 1);
    assert_eq!(
        img_barriers[0].barrier,
        Barrier {
            src_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
            dst_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
            dst_access: vk::AccessFlags2::TRANSFER_READ,
            old_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            new_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        }
    );
    // The transient buffer's first write needs no barrier; the export makes it host-visible.
    assert!(copy.barriers.iter().all(|b| b.is_image));
    assert_eq!(plan.final_barriers.len(), 1);
    assert_eq!(
        plan.final_barriers[0].barrier,
        Barrier {
            src_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
            src_access: vk::AccessFlags2::TRANSFER_WRITE,
            dst_stage: vk::PipelineStageFlags2::HOST,
            dst_access: vk::AccessFlags2::HOST_READ,
            old_layout: vk::ImageLayout::UNDEFINED,
            new_layout: vk::ImageLayout::UNDEFINED,
        }
    );
    assert_eq!(plan.stats.barrier_batches, 3);
}

#[test]
fn read_after_read_in_the_same_layout_needs_no_second_barrier() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let src = g.create_image("src", d2(COLOR));
    let (o1, o2) = (g.create_image("o1", d2(COLOR)), g.create_image("o2", d2(COLOR)));
    let src = g
        .add_pass("make", PassKind::Raster)
        .color(src, Load::Clear([0.0; 4]));
    let mut outs = Vec::new();
    for (name, o) in [("use 1", o1), ("use 2", o2)] {
        let mut p = g.add_pass(name, PassKind::Raster);
        p.read(src, Access::FragmentSampled);
        outs.push(p.color(o, Load::Clear([0.0; 4])));
    }
    for o in outs {
        g.export(o, Access::TransferSrc);
    }
    let plan = g.compile().unwrap().plan().clone();
    let src_id = 0;
    let count = |i: usize| {
        plan.passes[i]
            .barriers
            .iter()
            .filter(|b| b.resource == src_id)
            .count()
    };
    assert_eq!((count(1), count(2)), (1, 0));
}

#[test]
fn misuse_is_reported_as_graph_errors() {
    // Read of a transient nothing wrote.
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let img = g.create_image("never written", d2(COLOR));
    let out = g.create_image("out", d2(COLOR));
    let out = {
        let mut p = g.add_pass("reader", PassKind::Raster);
        p.read(img, Access::FragmentSampled);
        p.color(out, Load::Clear([0.0; 4]))
    };
    g.export(out, Access::TransferSrc);
    assert!(
        matches!(g.compile(), Err(GraphError::ReadOfUnwritten { pass, resource }) if pass == "reader" && resource == "never written")
    );

    // Stale version: reading v1 after v2 was written.
    let mut g = RenderGraph::new(&mut state);
    let img = g.create_image("img", d2(COLOR));
    let out = g.create_image("out", d2(COLOR));
    let v1 = g
        .add_pass("w1", PassKind::Raster)
        .color(img, Load::Clear([0.0; 4]));
    let _v2 = g.add_pass("w2", PassKind::Raster).color(v1, Load::Load);
    let out = {
        let mut p = g.add_pass("late reader", PassKind::Raster);
        p.read(v1, Access::FragmentSampled);
        p.color(out, Load::Clear([0.0; 4]))
    };
    g.export(out, Access::TransferSrc);
    assert!(matches!(
        g.compile(),
        Err(GraphError::StaleVersion {
            used: 1,
            current: 2,
            ..
        })
    ));

    // Wrong access kind: a write access passed to read().
    let mut g = RenderGraph::new(&mut state);
    let img = g.create_image("img", d2(COLOR));
    let img = g
        .add_pass("w", PassKind::Raster)
        .color(img, Load::Clear([0.0; 4]));
    g.add_pass("bad", PassKind::Compute)
        .read(img, Access::ComputeStorageWrite);
    g.export(img, Access::TransferSrc);
    assert!(matches!(g.compile(), Err(GraphError::WrongAccess { .. })));

    // A colour attachment on a depth image.
    let mut g = RenderGraph::new(&mut state);
    let depth = g.create_image("depth", d2(DEPTH));
    let depth = g
        .add_pass("bad", PassKind::Raster)
        .color(depth, Load::Clear([0.0; 4]));
    g.export(depth, Access::TransferSrc);
    assert!(matches!(g.compile(), Err(GraphError::WrongAccess { .. })));

    // No roots at all.
    let mut g = RenderGraph::new(&mut state);
    let img = g.create_image("img", d2(COLOR));
    g.add_pass("orphan", PassKind::Raster)
        .color(img, Load::Clear([0.0; 4]));
    assert_eq!(g.compile().unwrap_err(), GraphError::NoRoots);

    // Attachments of different sizes.
    let mut g = RenderGraph::new(&mut state);
    let a = g.create_image("a", GraphImageDesc::d2(COLOR, 64, 64));
    let b = g.create_image("b", GraphImageDesc::d2(DEPTH, 32, 32));
    let a = {
        let mut p = g.add_pass("mismatch", PassKind::Raster);
        p.depth(b, Load::Clear(1.0));
        p.color(a, Load::Clear([0.0; 4]))
    };
    g.export(a, Access::TransferSrc);
    assert!(matches!(g.compile(), Err(GraphError::AttachmentMismatch { .. })));
}

fn accumulate_frame(state: &mut GraphState, write: bool, width: u32) -> Fresh {
    let mut g = RenderGraph::new(state);
    let desc = GraphImageDesc::d2(vk::Format::R32G32B32A32_SFLOAT, width, 16);
    let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
    let (h, fresh) = g.persistent_image("accum", desc, usage);
    let out = g.create_image("out", d2(COLOR));
    if write {
        let load = if fresh == Fresh::Yes {
            Load::Clear([0.0; 4])
        } else {
            Load::Load
        };
        let h = g.add_pass("accumulate", PassKind::Raster).color(h, load);
        let out = {
            let mut p = g.add_pass("resolve", PassKind::Raster);
            p.read(h, Access::FragmentSampled);
            p.color(out, Load::Clear([0.0; 4]))
        };
        g.export(out, Access::TransferSrc);
    } else {
        let out = g
            .add_pass("other", PassKind::Raster)
            .color(out, Load::Clear([0.0; 4]));
        g.export(out, Access::TransferSrc);
    }
    g.compile().expect("compiles").commit();
    fresh
}

#[test]
fn history_freshness() {
    let mut state = GraphState::new();
    assert_eq!(accumulate_frame(&mut state, true, 16), Fresh::Yes, "new");
    assert_eq!(
        accumulate_frame(&mut state, true, 16),
        Fresh::No,
        "written last frame"
    );
    assert_eq!(accumulate_frame(&mut state, true, 16), Fresh::No);
    assert_eq!(
        accumulate_frame(&mut state, false, 16),
        Fresh::No,
        "declared, still fresh from the frame before"
    );
    assert_eq!(
        accumulate_frame(&mut state, true, 16),
        Fresh::Yes,
        "not written last frame"
    );
    assert_eq!(accumulate_frame(&mut state, true, 32), Fresh::Yes, "resized");
    assert_eq!(accumulate_frame(&mut state, true, 32), Fresh::No);

    // A fresh history image is at version 0: loading it is a read of unwritten contents.
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let (h, fresh) = g.persistent_image("hist", d2(COLOR), vk::ImageUsageFlags::COLOR_ATTACHMENT);
    assert_eq!(fresh, Fresh::Yes);
    g.add_pass("blend into stale", PassKind::Raster)
        .color(h, Load::Load);
    assert!(matches!(g.compile(), Err(GraphError::ReadOfUnwritten { .. })));
}

#[test]
fn persistent_write_is_a_root_and_usage_is_checked() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let (h, _) = g.persistent_image("hist", d2(COLOR), vk::ImageUsageFlags::COLOR_ATTACHMENT);
    g.add_pass("write history", PassKind::Raster)
        .color(h, Load::Clear([0.0; 4]));
    let plan = g.compile().expect("a persistent write is a root").plan().clone();
    assert_eq!(plan.passes.len(), 1);
    assert!(matches!(
        plan.resources[0].origin,
        ResourceOrigin::Persistent { fresh: true, .. }
    ));

    let mut g = RenderGraph::new(&mut state);
    let (h, _) = g.persistent_image("hist2", d2(COLOR), vk::ImageUsageFlags::COLOR_ATTACHMENT);
    let h = g
        .add_pass("write", PassKind::Raster)
        .color(h, Load::Clear([0.0; 4]));
    let out = g.create_image("out", d2(COLOR));
    let out = {
        let mut p = g.add_pass("sample it", PassKind::Raster);
        p.read(h, Access::FragmentSampled);
        p.color(out, Load::Clear([0.0; 4]))
    };
    g.export(out, Access::TransferSrc);
    assert!(
        matches!(g.compile(), Err(GraphError::WrongAccess { .. })),
        "SAMPLED was not declared"
    );
}

fn chain_frame(state: &mut GraphState, overlap: bool) -> texmap::graph::Plan {
    let mut g = RenderGraph::new(state);
    let a = g.create_image("a", d2(COLOR));
    let b = g.create_image("b", d2(COLOR));
    let out = g.create_image("out", d2(vk::Format::R16G16B16A16_SFLOAT));
    let a = g.add_pass("a", PassKind::Raster).color(a, Load::Clear([0.0; 4]));
    let b = {
        let mut p = g.add_pass("b", PassKind::Raster);
        if overlap {
            p.read(a, Access::FragmentSampled);
        }
        p.color(b, Load::Clear([0.0; 4]))
    };
    let out = {
        let mut p = g.add_pass("out", PassKind::Raster);
        p.read(b, Access::FragmentSampled);
        if !overlap {
            p.read(a, Access::TransferSrc);
        }
        p.color(out, Load::Clear([0.0; 4]))
    };
    g.export(out, Access::TransferSrc);
    g.compile().unwrap().commit()
}

#[test]
fn transients_alias_by_description_and_are_reused_across_frames() {
    // a: passes 0-1, b: passes 1-2 overlap -> two slots (same description, different usage
    // would differ; here both are sampled colour attachments).
    let mut state = GraphState::new();
    let plan = chain_frame(&mut state, true);
    assert_eq!(plan.stats.transient_resources, 3);
    assert_eq!(plan.stats.physical_slots, 3);
    // Next frame: everything comes from the cache.
    let plan2 = chain_frame(&mut state, true);
    assert_eq!(plan2.stats.new_slots, 0);
    assert_eq!(plan2.stats.physical_slots, 3);

    // Disjoint lifetimes with equal description and usage share one slot.
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let t1 = g.create_image("t1", d2(COLOR));
    let t2 = g.create_image("t2", d2(COLOR));
    let o1 = g.create_image("o1", d2(vk::Format::R16G16B16A16_SFLOAT));
    let o2 = g.create_image("o2", d2(vk::Format::R16G16B16A16_SFLOAT));
    let t1 = g
        .add_pass("t1", PassKind::Raster)
        .color(t1, Load::Clear([0.0; 4]));
    let o1 = {
        let mut p = g.add_pass("o1", PassKind::Raster);
        p.read(t1, Access::FragmentSampled);
        p.color(o1, Load::Clear([0.0; 4]))
    };
    let t2 = g
        .add_pass("t2", PassKind::Raster)
        .color(t2, Load::Clear([0.0; 4]));
    let o2 = {
        let mut p = g.add_pass("o2", PassKind::Raster);
        p.read(t2, Access::FragmentSampled);
        p.color(o2, Load::Clear([0.0; 4]))
    };
    g.export(o1, Access::TransferSrc);
    g.export(o2, Access::TransferSrc);
    let plan = g.compile().unwrap().plan().clone();
    let slot = |name: &str| match plan.resources.iter().find(|r| r.name == name).unwrap().origin {
        ResourceOrigin::Transient { slot, .. } => slot,
        _ => unreachable!(),
    };
    assert_eq!(slot("t1"), slot("t2"), "disjoint lifetimes alias");
    assert_ne!(slot("o1"), slot("o2"), "exports live to the end");
    // The second user of the shared slot waits for the first one's reads (write after read).
    let t2_pass = plan.passes.iter().find(|p| p.name == "t2").unwrap();
    assert_eq!(
        t2_pass.barriers[0].barrier.src_stage,
        vk::PipelineStageFlags2::FRAGMENT_SHADER
    );
    assert_eq!(t2_pass.barriers[0].barrier.old_layout, vk::ImageLayout::UNDEFINED);
}

#[test]
fn plan_text_is_stable_and_dot_lists_every_pass() {
    let text = |state: &mut GraphState| {
        let mut g = RenderGraph::new(state);
        let s = g.create_image("shadow", d2(DEPTH));
        let c = g.create_image("color", d2(COLOR));
        let s = g.add_pass("shadow", PassKind::Raster).depth(s, Load::Clear(1.0));
        let c = {
            let mut p = g.add_pass("lit", PassKind::Raster);
            p.read(s, Access::FragmentSampled);
            p.color(c, Load::Clear([0.0; 4]))
        };
        g.export(c, Access::TransferSrc);
        let compiled = g.compile().unwrap();
        (compiled.plan().to_text(), compiled.plan().to_dot())
    };
    let mut s1 = GraphState::new();
    let mut s2 = GraphState::new();
    let (t1, dot) = text(&mut s1);
    let (t2, _) = text(&mut s2);
    assert_eq!(t1, t2);
    assert!(t1.contains("pass 0 \"shadow\" Raster 64x32"), "{t1}");
    assert!(
        t1.contains("layout DEPTH_ATTACHMENT_OPTIMAL -> SHADER_READ_ONLY_OPTIMAL"),
        "{t1}"
    );
    assert!(
        dot.starts_with("digraph") && dot.contains("\"shadow\\nRaster\"") && dot.contains("\"lit\\nRaster\"")
    );
}

#[test]
fn access_table_is_consistent() {
    for a in Access::ALL {
        let i = a.info();
        if a != Access::None && a != Access::Present {
            assert!(!i.stage.is_empty(), "{a:?} has no stage");
            assert!(!(i.read | i.write).is_empty(), "{a:?} accesses nothing");
        }
        if a.for_image()
            && !matches!(
                a,
                Access::None | Access::HostRead | Access::HostWrite | Access::Present
            )
        {
            assert!(!i.image_usage.is_empty(), "{a:?} needs an image usage");
            assert_ne!(i.layout, vk::ImageLayout::UNDEFINED, "{a:?} needs a layout");
        }
    }
}

#[test]
fn clearing_one_layer_keeps_the_others() {
    // Six passes each clear and draw one layer of a cube: no barrier may discard the image.
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let desc = GraphImageDesc {
        layers: 6,
        cube: true,
        samples: 1,
        ..d2(DEPTH)
    };
    let mut cube = g.create_image("cube", desc);
    for face in 0..6 {
        cube = g
            .add_pass(format!("face {face}"), PassKind::Raster)
            .depth_layer(cube, face, Load::Clear(1.0));
    }
    g.export(cube, Access::FragmentSampled);
    let plan = g.compile().unwrap().plan().clone();
    assert_eq!(plan.passes.len(), 6, "every face pass is kept");
    for p in &plan.passes[1..] {
        let b = &p.barriers[0].barrier;
        assert_eq!(
            b.old_layout,
            vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            "{}: contents discarded",
            p.name
        );
    }
}

/// `compile()` changes nothing until the plan is executed (or committed): a plan compiled and
/// dropped, or a compile that fails, leaves the next frame's barriers, transient slots and
/// history freshness exactly as they were.
#[test]
fn compile_is_pure_until_the_plan_is_committed() {
    let mut state = GraphState::new();
    assert_eq!(accumulate_frame(&mut state, true, 16), Fresh::Yes);
    fn frame(state: &mut GraphState) -> (Fresh, texmap::graph::CompiledGraph<'_, 'static>) {
        let mut g = RenderGraph::new(state);
        let desc = GraphImageDesc::d2(vk::Format::R32G32B32A32_SFLOAT, 16, 16);
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
        let (h, fresh) = g.persistent_image("accum", desc, usage);
        let load = if fresh == Fresh::Yes {
            Load::Clear([0.0; 4])
        } else {
            Load::Load
        };
        let h = g.add_pass("accumulate", PassKind::Raster).color(h, load);
        let out = g.create_image("out", d2(COLOR));
        let out = {
            let mut p = g.add_pass("resolve", PassKind::Raster);
            p.read(h, Access::FragmentSampled);
            p.color(out, Load::Clear([0.0; 4]))
        };
        g.export(out, Access::TransferSrc);
        (fresh, g.compile().expect("compiles"))
    }
    let (fresh, first) = frame(&mut state);
    assert_eq!(fresh, Fresh::No);
    let first = first.plan().to_text();
    // Dropped, so compiling the same frame again gives the same plan (same barriers: the
    // history image is still in the state the committed frame left it in; same slots).
    let (fresh, again) = frame(&mut state);
    assert_eq!(fresh, Fresh::No);
    assert_eq!(again.plan().to_text(), first);
    drop(again);
    // A failing compile changes nothing either.
    {
        let mut g = RenderGraph::new(&mut state);
        let ghost = g.create_image("ghost", d2(COLOR));
        let out = g.create_image("out", d2(COLOR));
        let out = {
            let mut p = g.add_pass("reads nothing written", PassKind::Raster);
            p.read(ghost, Access::FragmentSampled);
            p.color(out, Load::Clear([0.0; 4]))
        };
        g.export(out, Access::TransferSrc);
        assert!(g.compile().is_err());
    }
    let (_, third) = frame(&mut state);
    assert_eq!(third.plan().to_text(), first);
    third.commit();
    // A frame that does not write the history, compiled and dropped: the history is still
    // fresh from the committed frame...
    fn idle(state: &mut GraphState) -> texmap::graph::CompiledGraph<'_, 'static> {
        let mut g = RenderGraph::new(state);
        let out = g.create_image("out", d2(COLOR));
        let out = g
            .add_pass("other", PassKind::Raster)
            .color(out, Load::Clear([0.0; 4]));
        g.export(out, Access::TransferSrc);
        g.compile().expect("compiles")
    }
    drop(idle(&mut state));
    assert_eq!(frame(&mut state).0, Fresh::No, "a dropped plan is not a frame");
    // ...while the same frame committed breaks the chain (the negative control: commit matters).
    idle(&mut state).commit();
    assert_eq!(
        frame(&mut state).0,
        Fresh::Yes,
        "a committed frame that skipped the history"
    );
}

/// Every declaration error is reported, not only the first.
#[test]
fn every_declaration_error_is_reported() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let ghost = g.create_image("ghost", d2(COLOR));
    let small = g.create_image("small", GraphImageDesc::d2(COLOR, 8, 8));
    let big = g.create_image("big", GraphImageDesc::d2(DEPTH, 64, 64));
    let out = g.create_image("out", d2(COLOR));
    let out = {
        let mut p = g.add_pass("reads a ghost", PassKind::Raster);
        p.read(ghost, Access::FragmentSampled);
        p.color(out, Load::Clear([0.0; 4]))
    };
    let small = {
        let mut p = g.add_pass("mismatched attachments", PassKind::Raster);
        p.depth(big, Load::Clear(1.0));
        p.color(small, Load::Clear([0.0; 4]))
    };
    g.export(out, Access::TransferSrc);
    g.export(small, Access::TransferSrc);
    match g.compile() {
        Err(GraphError::Several(errors)) => {
            assert_eq!(errors.len(), 2, "{errors:?}");
            assert!(
                matches!(errors[0], GraphError::ReadOfUnwritten { .. }),
                "{errors:?}"
            );
            assert!(
                matches!(errors[1], GraphError::AttachmentMismatch { .. }),
                "{errors:?}"
            );
            let text = GraphError::Several(errors).to_string();
            assert!(
                text.contains("ghost") && text.contains("mismatched attachments"),
                "{text}"
            );
        }
        other => panic!("expected both errors, got {other:?}"),
    }
}

/// One frame: optionally declares the cached image "probe" (rendered when fresh, else only read),
/// and always some other work. Returns the freshness (None when not declared) and the plan.
fn cache_frame(state: &mut GraphState, declare: bool) -> (Option<Fresh>, texmap::graph::Plan) {
    let mut g = RenderGraph::new(state);
    let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED;
    let out = g.create_image("out", d2(COLOR));
    let mut fresh = None;
    let out = if declare {
        let (mut cube, f) = g.cached_image("probe", d2(COLOR), usage);
        fresh = Some(f);
        if f == Fresh::Yes {
            cube = g
                .add_pass("capture", PassKind::Raster)
                .color(cube, Load::Clear([0.0; 4]));
        }
        let mut p = g.add_pass("mirror", PassKind::Raster);
        p.read(cube, Access::FragmentSampled);
        p.color(out, Load::Clear([0.0; 4]))
    } else {
        g.add_pass("other", PassKind::Raster)
            .color(out, Load::Clear([0.0; 4]))
    };
    g.export(out, Access::TransferSrc);
    let compiled = g.compile().expect("compiles");
    let plan = compiled.plan().clone();
    compiled.commit();
    (fresh, plan)
}

#[test]
fn cached_images_nothing_declares_are_evicted_and_come_back_fresh() {
    use texmap::graph::PERSISTENT_KEEP_FRAMES;
    let mut state = GraphState::new();
    assert_eq!(cache_frame(&mut state, true).0, Some(Fresh::Yes));
    // Declared every frame and written once: kept however long it is only read.
    for _ in 0..3 * PERSISTENT_KEEP_FRAMES {
        let (fresh, plan) = cache_frame(&mut state, true);
        assert_eq!(fresh, Some(Fresh::No));
        assert!(plan.evicted.is_empty());
    }
    assert_eq!(state.persistent_images(), 1);
    // Its mirror removed: kept for PERSISTENT_KEEP_FRAMES frames, then freed.
    let mut evicted_at = None;
    for k in 1..=2 * PERSISTENT_KEEP_FRAMES {
        let (_, plan) = cache_frame(&mut state, false);
        if !plan.evicted.is_empty() {
            assert_eq!(plan.evicted.len(), 1, "only the cube goes");
            evicted_at.get_or_insert(k);
        }
    }
    assert_eq!(evicted_at, Some(PERSISTENT_KEEP_FRAMES + 1));
    assert_eq!(state.persistent_images(), 0);
    // Declared again: a new image, rendered again.
    assert_eq!(cache_frame(&mut state, true).0, Some(Fresh::Yes));
    assert_eq!(state.persistent_images(), 1);
}

/// A multisampled frame: `draw` into 4x colour and depth, a `resolve` pass into a single-sampled
/// image, exported; `resolve_depth` also resolves the depth.
fn resolved_frame(state: &mut GraphState, resolve_depth: bool) -> Result<texmap::graph::Plan, GraphError> {
    let mut g = RenderGraph::new(state);
    let ms = g.create_image("colour 4x", d2(COLOR).with_samples(4));
    let ms_depth = g.create_image("depth 4x", d2(DEPTH).with_samples(4));
    let target = g.create_image("colour", d2(COLOR));
    let depth_target = g.create_image("depth", d2(DEPTH));
    let (ms, ms_depth) = {
        let mut p = g.add_pass("draw", PassKind::Raster);
        let c = p.color(ms, Load::Clear([0.0; 4]));
        let d = p.depth(ms_depth, Load::Clear(1.0));
        p.record(|_| Ok(()));
        (c, d)
    };
    let (out, depth_out) = {
        let mut p = g.add_pass("resolve", PassKind::Raster);
        p.color(ms, Load::Load);
        let out = p.resolve(target);
        p.depth(ms_depth, Load::Load);
        let d = resolve_depth.then(|| p.resolve_depth(depth_target));
        (out, d)
    };
    g.export(out, Access::FragmentSampled);
    if let Some(d) = depth_out {
        g.export(d, Access::ComputeSampled);
    }
    Ok(g.compile()?.commit())
}

#[test]
fn a_resolve_continues_the_rendering_it_resolves() {
    let mut state = GraphState::new();
    let plan = resolved_frame(&mut state, false).expect("compiles");
    assert_eq!(plan.passes.len(), 2);
    assert!(plan.passes[1].merged, "{}", plan.to_text());
    let index = |name: &str| plan.resources.iter().position(|r| r.name == name).unwrap() as u32;
    let (ms, target) = (index("colour 4x"), index("colour"));
    // The chain's first pass carries the resolve and the last pass's store ops: the samples are
    // not stored (nothing reads them), the resolved image is.
    let head = &plan.passes[0];
    assert_eq!(head.colors[0].resource, ms);
    assert_eq!(head.colors[0].resolve, Some(target));
    assert_eq!(head.colors[0].store, vk::AttachmentStoreOp::DONT_CARE);
    assert_eq!(head.depth.unwrap().resolve, None);
    // The resolve target's transition (colour-output stage, colour-attachment write) goes before
    // the rendering.
    let b = head
        .barriers
        .iter()
        .find(|b| b.resource == target)
        .expect("resolve target barrier");
    assert_eq!(
        b.barrier.dst_stage,
        vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT
    );
    assert_eq!(b.barrier.dst_access, vk::AccessFlags2::COLOR_ATTACHMENT_WRITE);
    assert_eq!(b.barrier.new_layout, vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL);
    let text = plan.to_text();
    assert!(text.contains("resolve into \"colour\""), "{text}");
    assert!(text.contains("4x samples"), "{text}");
    // Resolving the depth too: the resolve reads it in the colour-output stage.
    let plan = resolved_frame(&mut GraphState::new(), true).expect("compiles");
    let head = &plan.passes[0];
    assert!(plan.passes[1].merged);
    let depth_target = plan.resources.iter().position(|r| r.name == "depth").unwrap() as u32;
    assert_eq!(head.depth.unwrap().resolve, Some(depth_target));
    let b = head
        .barriers
        .iter()
        .find(|b| b.resource == depth_target)
        .expect("depth resolve target barrier");
    assert_eq!(b.barrier.dst_access, vk::AccessFlags2::COLOR_ATTACHMENT_WRITE);
    assert_eq!(b.barrier.new_layout, vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL);
}

#[test]
fn nothing_draws_into_a_rendering_after_its_resolve() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let ms = g.create_image("colour 4x", d2(COLOR).with_samples(4));
    let target = g.create_image("colour", d2(COLOR));
    let ms = g
        .add_pass("draw", PassKind::Raster)
        .color(ms, Load::Clear([0.0; 4]));
    let (ms, out) = {
        let mut p = g.add_pass("resolve", PassKind::Raster);
        let ms = p.color(ms, Load::Load);
        (ms, p.resolve(target))
    };
    // A later pass over the same samples must not join the resolving rendering: the resolved
    // version would hold its draws.
    let ms = g.add_pass("more", PassKind::Raster).color(ms, Load::Load);
    let target2 = g.create_image("colour again", d2(COLOR));
    let out2 = {
        let mut p = g.add_pass("resolve again", PassKind::Raster);
        p.color(ms, Load::Load);
        p.resolve(target2)
    };
    g.export(out, Access::FragmentSampled);
    g.export(out2, Access::FragmentSampled);
    let plan = g.compile().expect("compiles").commit();
    let merged: Vec<bool> = plan.passes.iter().map(|p| p.merged).collect();
    assert_eq!(merged, [false, true, false, true], "{}", plan.to_text());
}

#[test]
fn multisampling_errors_name_the_problem() {
    let err = |f: &dyn Fn(&mut RenderGraph<'_, '_>)| {
        let mut state = GraphState::new();
        let mut g = RenderGraph::new(&mut state);
        f(&mut g);
        g.compile().err().map(|e| e.to_string()).unwrap_or_default()
    };
    // Drawn into and never resolved.
    let e = err(&|g| {
        let ms = g.create_image("colour 4x", d2(COLOR).with_samples(4));
        let ms = g
            .add_pass("draw", PassKind::Raster)
            .color(ms, Load::Clear([0.0; 4]));
        let out = g.create_image("out", d2(COLOR));
        let out = {
            let mut p = g.add_pass("copy", PassKind::Transfer);
            p.read(ms, Access::TransferSrc);
            p.write(out, Access::TransferDst)
        };
        let _ = out;
        g.add_pass("side", PassKind::Transfer).side_effect();
    });
    // A transfer read is how a copy resolves (vkCmdResolveImage): not an error.
    assert!(!e.contains("nothing resolves"), "{e}");
    let e = err(&|g| {
        let ms = g.create_image("colour 4x", d2(COLOR).with_samples(4));
        let ms = g
            .add_pass("draw", PassKind::Raster)
            .color(ms, Load::Clear([0.0; 4]));
        let _ = ms;
        g.add_pass("side", PassKind::Transfer).side_effect();
    });
    assert!(
        e.contains("`colour 4x` has 4 samples per pixel") && e.contains("nothing resolves"),
        "{e}"
    );
    // Colour and depth of different sample counts in one rendering.
    let e = err(&|g| {
        let ms = g.create_image("colour 4x", d2(COLOR).with_samples(4));
        let depth = g.create_image("depth 1x", d2(DEPTH));
        let target = g.create_image("colour", d2(COLOR));
        let out = {
            let mut p = g.add_pass("draw", PassKind::Raster);
            p.color(ms, Load::Clear([0.0; 4]));
            let out = p.resolve(target);
            p.depth(depth, Load::Clear(1.0));
            out
        };
        g.export(out, Access::FragmentSampled);
    });
    assert!(e.contains("one rendering has one sample count"), "{e}");
    // A resolve target of another format, and a resolve of a single-sampled image.
    let e = err(&|g| {
        let ms = g.create_image("colour 4x", d2(COLOR).with_samples(4));
        let target = g.create_image("hdr", d2(vk::Format::R16G16B16A16_SFLOAT));
        let out = {
            let mut p = g.add_pass("draw", PassKind::Raster);
            p.color(ms, Load::Clear([0.0; 4]));
            p.resolve(target)
        };
        g.export(out, Access::FragmentSampled);
    });
    assert!(e.contains("resolve target `hdr`") && e.contains("differs"), "{e}");
    let e = err(&|g| {
        let one = g.create_image("colour 1x", d2(COLOR));
        let target = g.create_image("colour", d2(COLOR));
        let out = {
            let mut p = g.add_pass("draw", PassKind::Raster);
            p.color(one, Load::Clear([0.0; 4]));
            p.resolve(target)
        };
        g.export(out, Access::FragmentSampled);
    });
    assert!(e.contains("single-sampled: nothing to resolve"), "{e}");
    // resolve() before any colour attachment.
    let e = err(&|g| {
        let target = g.create_image("colour", d2(COLOR));
        let out = g.add_pass("draw", PassKind::Raster).resolve(target);
        g.export(out, Access::FragmentSampled);
    });
    assert!(e.contains("resolve() needs a colour attachment first"), "{e}");
}
