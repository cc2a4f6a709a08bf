//! The render-graph compiler's fuzz case, shared by the `cargo fuzz` target
//! (`fuzz_targets/graph_compile.rs`) and the stable smoke test (`tests/fuzz_smoke.rs`): bytes
//! decode into a random frame (images and buffers, passes of every kind reading and writing
//! them, exports), the graph compiles it (no device needed), and every hazard the frame has is
//! checked against the barriers the plan emits, by a reference model that knows only the access
//! table: each read after a write, write after a write or write after a read of the same resource
//! between kept passes needs a barrier in the later pass's batch whose source covers the earlier
//! accesses and whose destination covers the later one, in the later access's layout.

use texmap::ash::vk;
use texmap::graph::{GraphImageDesc, GraphState, ImageHandle, Load, PassKind, Plan, RenderGraph};
use texmap::vk::Access;

/// Reads bytes as choices (0 when they run out).
struct Bytes<'a>(&'a [u8], usize);

impl Bytes<'_> {
    fn next(&mut self) -> u8 {
        let b = self.0.get(self.1).copied().unwrap_or(0);
        self.1 += 1;
        b
    }
    fn below(&mut self, n: usize) -> usize {
        self.next() as usize % n.max(1)
    }
    fn done(&self) -> bool {
        self.1 >= self.0.len()
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Color,
    Depth,
    Storage,
    Buffer,
}

/// One use of a resource by a pass, as declared.
#[derive(Debug, Clone, Copy)]
struct Use {
    res: usize,
    access: Access,
}

/// Decodes, compiles and checks one frame; returns how many barriers the compiled plan had and
/// how many of its passes were merged into the rendering before them (None when the frame did
/// not compile, which is allowed: only a panic or a missed hazard is a finding).
pub fn graph_case(data: &[u8]) -> Option<(usize, usize)> {
    let mut b = Bytes(data, 0);
    let kinds: Vec<Kind> = (0..1 + b.below(6))
        .map(|_| [Kind::Color, Kind::Depth, Kind::Storage, Kind::Buffer][b.below(4)])
        .collect();
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let mut images: Vec<Option<ImageHandle>> = Vec::new();
    let mut buffers = Vec::new();
    for (i, k) in kinds.iter().enumerate() {
        let name = format!("r{i}");
        let format = match k {
            Kind::Color => Some(vk::Format::R8G8B8A8_UNORM),
            Kind::Depth => Some(vk::Format::D32_SFLOAT),
            Kind::Storage => Some(vk::Format::R32_SFLOAT),
            Kind::Buffer => None,
        };
        match format {
            Some(f) => {
                images.push(Some(g.create_image(name, GraphImageDesc::d2(f, 16, 8))));
                buffers.push(None);
            }
            None => {
                images.push(None);
                buffers.push(Some(g.create_buffer(name, 256)));
            }
        }
    }
    let mut written = vec![false; kinds.len()];
    let mut passes: Vec<Vec<Use>> = Vec::new();
    let n_passes = 1 + b.below(10);
    for pi in 0..n_passes {
        if b.done() && pi > 0 {
            break;
        }
        let kind = [PassKind::Raster, PassKind::Compute, PassKind::Transfer][b.below(3)];
        // A raster pass without attachments among its uses renders to a target of its own (the
        // graph sizes the rendering from its attachments); unused, it gets no memory.
        let target = g.create_image(
            format!("t{pi}"),
            GraphImageDesc::d2(vk::Format::R8G8B8A8_UNORM, 16, 8),
        );
        let mut p = g.add_pass(format!("p{pi}"), kind);
        let mut uses = Vec::new();
        let mut touched = vec![false; kinds.len()];
        let mut has_attachment = false;
        for _ in 0..1 + b.below(4) {
            let r = b.below(kinds.len());
            if touched[r] {
                continue;
            }
            let read = written[r] && b.below(2) == 0;
            let access = match (kinds[r], kind, read) {
                (Kind::Color, PassKind::Raster, false) => Access::ColorAttachmentWrite,
                (Kind::Depth, PassKind::Raster, false) => Access::DepthAttachmentWrite,
                (Kind::Color | Kind::Depth | Kind::Storage, PassKind::Raster, true) => {
                    Access::FragmentSampled
                }
                (Kind::Storage, PassKind::Compute, false) => Access::ComputeStorageWrite,
                (Kind::Color | Kind::Depth | Kind::Storage, PassKind::Compute, true) => {
                    Access::ComputeSampled
                }
                (Kind::Color | Kind::Storage, PassKind::Transfer, false) => Access::TransferDst,
                (Kind::Color | Kind::Depth | Kind::Storage, PassKind::Transfer, true) => Access::TransferSrc,
                (Kind::Buffer, PassKind::Compute, false) => Access::ComputeStorageWrite,
                (Kind::Buffer, PassKind::Compute, true) => Access::ComputeStorageRead,
                (Kind::Buffer, PassKind::Raster, true) => Access::UniformRead,
                (Kind::Buffer, PassKind::Transfer, false) => Access::TransferDst,
                (Kind::Buffer, PassKind::Transfer, true) => Access::TransferSrc,
                _ => continue,
            };
            touched[r] = true;
            match (images[r], buffers[r]) {
                (Some(h), _) => {
                    // An attachment written before is sometimes loaded: consecutive passes on
                    // the same attachments are then merged into one rendering.
                    let load = written[r] && b.below(2) == 0;
                    let h = match access {
                        Access::ColorAttachmentWrite => {
                            has_attachment = true;
                            p.color(h, if load { Load::Load } else { Load::Clear([0.0; 4]) })
                        }
                        Access::DepthAttachmentWrite => {
                            has_attachment = true;
                            p.depth(h, if load { Load::Load } else { Load::Clear(1.0) })
                        }
                        Access::ComputeStorageWrite | Access::TransferDst => p.write(h, access),
                        _ => {
                            p.read(h, access);
                            h
                        }
                    };
                    images[r] = Some(h);
                }
                (None, Some(h)) => {
                    let h = match access {
                        Access::ComputeStorageWrite | Access::TransferDst => p.write_buffer(h, access),
                        _ => {
                            p.read_buffer(h, access);
                            h
                        }
                    };
                    buffers[r] = Some(h);
                }
                _ => unreachable!("every resource is an image or a buffer"),
            }
            if access.info().write != vk::AccessFlags2::NONE {
                written[r] = true;
            }
            uses.push(Use { res: r, access });
        }
        if kind == PassKind::Raster && !has_attachment {
            p.color(target, Load::Clear([0.0; 4]));
        }
        p.record(|_| Ok(()));
        passes.push(uses);
    }
    // Exports: some written resources leave the frame in an access of their own.
    let mut exports = Vec::new();
    for r in 0..kinds.len() {
        if written[r] && b.below(3) != 0 {
            let access = match kinds[r] {
                Kind::Buffer => [Access::HostRead, Access::UniformRead][b.below(2)],
                _ => [Access::TransferSrc, Access::FragmentSampled][b.below(2)],
            };
            match (images[r], buffers[r]) {
                (Some(h), _) => g.export(h, access),
                (None, Some(h)) => g.export_buffer(h, access),
                _ => {}
            }
            exports.push((r, access));
        }
    }
    let Ok(compiled) = g.compile() else {
        // An invalid frame is an error, which is fine; only a panic is a finding.
        return None;
    };
    let plan = compiled.plan();
    check_or_explain(plan, &passes, &exports);
    let barriers = plan.passes.iter().map(|p| p.barriers.len()).sum::<usize>() + plan.final_barriers.len();
    Some((barriers, plan.stats.merged_passes))
}

/// [`check`], with the frame and its plan added to a failure's message.
fn check_or_explain(plan: &Plan, passes: &[Vec<Use>], exports: &[(usize, Access)]) {
    if let Err(e) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(plan, passes, exports))) {
        let msg = e
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        panic!(
            "{msg}\nuses per declared pass: {passes:?}\nexports: {exports:?}\n{}",
            plan.to_text()
        );
    }
}

/// The model catches a missing barrier: a frame that writes a colour target and samples it,
/// compiled, then its plan with the sampling pass's barriers removed must fail the check.
pub fn fault_injection_is_caught() {
    let mut state = GraphState::new();
    let mut g = RenderGraph::new(&mut state);
    let img = g.create_image("r0", GraphImageDesc::d2(vk::Format::R8G8B8A8_UNORM, 16, 8));
    let out = g.create_image("r1", GraphImageDesc::d2(vk::Format::R8G8B8A8_UNORM, 16, 8));
    let mut p = g.add_pass("p0", PassKind::Raster);
    let img = p.color(img, Load::Clear([0.0; 4]));
    p.record(|_| Ok(()));
    let mut p = g.add_pass("p1", PassKind::Raster);
    p.read(img, Access::FragmentSampled);
    let out = p.color(out, Load::Clear([0.0; 4]));
    p.record(|_| Ok(()));
    g.export(out, Access::TransferSrc);
    let compiled = g.compile().expect("compiles");
    let uses = vec![
        vec![Use {
            res: 0,
            access: Access::ColorAttachmentWrite,
        }],
        vec![
            Use {
                res: 0,
                access: Access::FragmentSampled,
            },
            Use {
                res: 1,
                access: Access::ColorAttachmentWrite,
            },
        ],
    ];
    let exports = [(1, Access::TransferSrc)];
    check(compiled.plan(), &uses, &exports);
    let mut broken = compiled.plan().clone();
    broken.passes[1].barriers.clear();
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&broken, &uses, &exports)));
    assert!(
        caught.is_err(),
        "a plan without the sampling barrier passed the model"
    );
}

fn covers_stage(have: vk::PipelineStageFlags2, need: vk::PipelineStageFlags2) -> bool {
    have.contains(need) || have.contains(vk::PipelineStageFlags2::ALL_COMMANDS)
}

fn covers_access(have: vk::AccessFlags2, need: vk::AccessFlags2, write: bool) -> bool {
    let all = if write {
        vk::AccessFlags2::MEMORY_WRITE
    } else {
        vk::AccessFlags2::MEMORY_READ
    };
    have.contains(need) || have.contains(all)
}

/// The reference model's view of one resource.
#[derive(Clone, Copy, Default)]
struct St {
    /// The last write's stage and access bits.
    write: Option<(vk::PipelineStageFlags2, vk::AccessFlags2)>,
    /// Whether a barrier since that write made it available (then later barriers need only an
    /// execution dependency on what followed it).
    available: bool,
    /// The accesses that write was made visible to.
    visible: vk::AccessFlags2,
    /// Stages that read since the last write.
    reads: vk::PipelineStageFlags2,
    layout: vk::ImageLayout,
}

/// Checks access `access` of resource `r` (plan index `ri`) against `barrier`, the one the plan
/// recorded for it before the access (None: none), and updates `s`. `at` names the place.
fn step(
    at: &str,
    r: usize,
    is_image: bool,
    access: Access,
    barrier: Option<texmap::vk::Barrier>,
    s: &mut St,
) {
    let info = access.info();
    let writes = info.write != vk::AccessFlags2::NONE;
    let layout_change = is_image && info.layout != vk::ImageLayout::UNDEFINED && info.layout != s.layout;
    let unseen = s.write.is_some() && !s.visible.contains(info.read);
    let need = layout_change
        || if writes {
            s.write.is_some() || s.reads != vk::PipelineStageFlags2::NONE
        } else {
            unseen
        };
    if need {
        let b = barrier.unwrap_or_else(|| {
            panic!("{at}: {access:?} of r{r} needs a barrier (layout change {layout_change}, unseen write {unseen}) and has none")
        });
        assert!(
            covers_stage(b.dst_stage, info.stage),
            "{at}: r{r} dst stage {:?} misses {:?}",
            b.dst_stage,
            info.stage
        );
        assert!(
            covers_access(b.dst_access, info.read, false),
            "{at}: r{r} dst access {:?} misses {:?}",
            b.dst_access,
            info.read
        );
        if let Some((ws, wa)) = s.write {
            if s.available {
                // Chained: the source waits for the write's stage or for what followed it.
                assert!(
                    covers_stage(b.src_stage, ws) || b.src_stage.intersects(s.reads),
                    "{at}: r{r} src stage {:?} neither waits for the write ({ws:?}) nor for the reads after it ({:?})",
                    b.src_stage,
                    s.reads
                );
            } else {
                assert!(
                    covers_stage(b.src_stage, ws),
                    "{at}: r{r} src stage {:?} misses the write's {ws:?}",
                    b.src_stage
                );
                assert!(
                    covers_access(b.src_access, wa, true),
                    "{at}: r{r} src access {:?} misses {wa:?}",
                    b.src_access
                );
            }
        }
        if (writes || layout_change) && s.reads != vk::PipelineStageFlags2::NONE {
            assert!(
                covers_stage(b.src_stage, s.reads),
                "{at}: r{r} src stage {:?} misses the reads' {:?}",
                b.src_stage,
                s.reads
            );
        }
        if is_image && info.layout != vk::ImageLayout::UNDEFINED {
            assert_eq!(b.new_layout, info.layout, "{at}: r{r} layout");
        }
    }
    if writes {
        *s = St {
            write: Some((info.stage, info.write)),
            layout: if is_image { info.layout } else { s.layout },
            ..St::default()
        };
    } else {
        if need {
            s.available = true;
            s.visible |= info.read;
            if layout_change {
                // A transition is a write of its own: later readers need only see it.
                s.reads = vk::PipelineStageFlags2::NONE;
            }
        }
        s.reads |= info.stage;
        if is_image && info.layout != vk::ImageLayout::UNDEFINED {
            s.layout = info.layout;
        }
    }
}

/// The reference model over the kept passes in plan order, then the exports.
fn check(plan: &Plan, passes: &[Vec<Use>], exports: &[(usize, Access)]) {
    let index = |r: usize| -> Option<u32> {
        plan.resources
            .iter()
            .position(|x| x.name == format!("r{r}"))
            .map(|i| i as u32)
    };
    let mut st = vec![St::default(); 16];
    let attaches = |pp: &texmap::graph::PlannedPass, ri: u32| {
        pp.colors.iter().chain(&pp.depth).any(|a| a.resource == ri)
    };
    let mut head = 0;
    for (pi, pp) in plan.passes.iter().enumerate() {
        if !pp.merged {
            head = pi;
        }
        let Some(uses) = passes.get(pp.decl_index) else {
            continue;
        };
        for u in uses {
            let Some(ri) = index(u.res) else { continue };
            let is_image = plan.resources[ri as usize].image.is_some();
            let mut barrier = pp.barriers.iter().find(|b| b.resource == ri).map(|b| b.barrier);
            if pp.merged && !attaches(pp, ri) && barrier.is_none() {
                // A merged pass's barriers of other resources go before its chain's first pass
                // when no pass of the chain before it uses the resource.
                let touched = plan.passes[head..pi].iter().any(|q| {
                    passes
                        .get(q.decl_index)
                        .is_some_and(|us| us.iter().any(|x| x.res == u.res))
                });
                if !touched {
                    barrier = plan.passes[head]
                        .barriers
                        .iter()
                        .find(|b| b.resource == ri)
                        .map(|b| b.barrier);
                }
            }
            if pp.merged && attaches(pp, ri) {
                // Inside the previous pass's rendering: rasterization order orders the accesses
                // of an attachment both passes have, in the layout it already is in.
                let at = format!("pass {} (merged)", pp.name);
                assert!(
                    pi > 0 && attaches(&plan.passes[pi - 1], ri),
                    "{at}: r{} is not the previous pass's attachment",
                    u.res
                );
                let layout = u.access.info().layout;
                assert_eq!(
                    layout, st[u.res].layout,
                    "{at}: r{} changes layout inside a rendering",
                    u.res
                );
                assert!(barrier.is_none(), "{at}: a barrier inside a rendering");
                barrier = Some(texmap::vk::Barrier {
                    src_stage: vk::PipelineStageFlags2::ALL_COMMANDS,
                    src_access: vk::AccessFlags2::MEMORY_WRITE,
                    dst_stage: vk::PipelineStageFlags2::ALL_COMMANDS,
                    dst_access: vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE,
                    old_layout: layout,
                    new_layout: layout,
                });
            }
            step(
                &format!("pass {}", pp.name),
                u.res,
                is_image,
                u.access,
                barrier,
                &mut st[u.res],
            );
        }
    }
    for &(r, access) in exports {
        let Some(ri) = index(r) else { continue };
        let is_image = plan.resources[ri as usize].image.is_some();
        let barrier = plan
            .final_barriers
            .iter()
            .find(|b| b.resource == ri)
            .map(|b| b.barrier);
        step("export", r, is_image, access, barrier, &mut st[r]);
    }
}
