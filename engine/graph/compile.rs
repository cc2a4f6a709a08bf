//! `compile()` in named phases: validate (every declaration error), cull (reachability from the
//! roots), lifetimes, allocate (transient slots, persistent and imported state), barriers. No
//! Vulkan calls, and no change to the [`GraphState`] until the plan is executed.

use std::collections::{HashMap, HashSet};

use ash::vk;

use super::execute::{CompiledGraph, ImportRef};
use super::plan::{
    Attachment, BarrierRecord, GraphStats, Plan, PlannedPass, PlannedResource, ResourceOrigin,
};
use super::state::{GraphState, ImportEntry, TransientKey};
use super::{AttachmentDecl, Fresh, Origin, PassKind, RenderGraph, Resource};
use crate::error::GraphError;
use crate::vk::{Access, SyncState};

/// Where a logical resource's synchronization state lives.
#[derive(Debug, Clone)]
enum Phys {
    None,
    Slot(TransientKey, usize),
    Persistent(String),
    Import(u64),
}

fn sync_of<'s>(state: &'s mut GraphState, p: &Phys) -> Option<&'s mut SyncState> {
    match p {
        Phys::None => None,
        Phys::Slot(k, i) => state
            .slots
            .get_mut(k)
            .and_then(|v| v.get_mut(*i))
            .map(|s| &mut s.sync),
        Phys::Persistent(k) => state.persistent.get_mut(k).map(|e| &mut e.sync),
        Phys::Import(k) => state.imports.get_mut(k).map(|e| &mut e.sync),
    }
}

/// Stages of attachment accesses: their hazards inside one rendering are ordered by
/// rasterization order.
const ATTACHMENT_STAGES: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::from_raw(
    vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT.as_raw()
        | vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS.as_raw()
        | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS.as_raw(),
);

/// Whether a raster pass with these attachments and barriers can be recorded inside the
/// rendering of `chain` (a pass and the passes merged into it): the same attachments as its last
/// pass (resource and layer), every one loaded, the same area, layers and no multiview; barriers
/// of those attachments only between attachment accesses that keep their layout, and barriers
/// of other resources only where no pass of the chain uses them (they can go before it).
#[allow(clippy::too_many_arguments)] // the parts of the pass being planned, not yet a PlannedPass
fn continues_rendering(
    chain: &[PlannedPass],
    kind: PassKind,
    colors: &[Attachment],
    depth: Option<&Attachment>,
    extent: vk::Extent2D,
    layers: u32,
    view_mask: u32,
    barriers: &[BarrierRecord],
) -> bool {
    let Some(prev) = chain.last() else {
        return false;
    };
    // A resolve happens when the rendering ends: nothing may draw into a rendering after a pass
    // that resolves it (the resolved version would include those draws).
    if chain
        .iter()
        .any(|q| q.colors.iter().chain(&q.depth).any(|a| a.resolve.is_some()))
    {
        return false;
    }
    let same = |a: &Attachment, b: &Attachment| {
        a.resource == b.resource
            && a.layer == b.layer
            && a.read_only == b.read_only
            && b.load == vk::AttachmentLoadOp::LOAD
    };
    let attachments_match = prev.colors.len() == colors.len()
        && prev.colors.iter().zip(colors).all(|(a, b)| same(a, b))
        && match (prev.depth.as_ref(), depth) {
            (None, None) => true,
            (Some(a), Some(b)) => same(a, b),
            _ => false,
        };
    let is_attachment = |r: u32| colors.iter().chain(depth).any(|a| a.resource == r);
    kind == PassKind::Raster
        && prev.kind == PassKind::Raster
        && (!colors.is_empty() || depth.is_some())
        && prev.extent == extent
        && prev.layers == layers
        && view_mask == 0
        && prev.view_mask == 0
        && attachments_match
        && barriers.iter().all(|b| {
            if is_attachment(b.resource) {
                b.barrier.old_layout == b.barrier.new_layout
                    && ATTACHMENT_STAGES.contains(b.barrier.src_stage)
                    && ATTACHMENT_STAGES.contains(b.barrier.dst_stage)
            } else {
                !chain
                    .iter()
                    .any(|q| q.reads.contains(&b.resource) || q.writes.contains(&b.resource))
            }
        })
}

/// Phase 1, validate: every structural error of the declaration (final accesses of exports,
/// resources used twice in a pass, attachments that disagree), each reported once.
fn validate(resources: &[Resource<'_>], passes: &[super::Pass<'_>], errors: &mut Vec<GraphError>) {
    for r in resources {
        for &v in r.roots.iter().chain(&r.watched) {
            if v == 0 {
                errors.push(GraphError::ReadOfUnwritten {
                    pass: "<keep>".into(),
                    resource: r.name.to_string(),
                });
            }
        }
        for &(v, access) in &r.exports {
            if v < r.version {
                errors.push(GraphError::StaleVersion {
                    pass: "<export>".into(),
                    resource: r.name.to_string(),
                    used: v,
                    current: r.version,
                });
            } else if v == 0 {
                errors.push(GraphError::ReadOfUnwritten {
                    pass: "<export>".into(),
                    resource: r.name.to_string(),
                });
            }
            let ok = if r.image.is_some() {
                access.for_image()
            } else {
                access.for_buffer()
            };
            if !ok || access == Access::None {
                errors.push(GraphError::WrongAccess {
                    pass: "<export>".into(),
                    resource: r.name.to_string(),
                    access: format!("{access:?}"),
                    why: "not a valid final access for this resource".into(),
                });
            }
        }
    }
    for p in passes {
        // A pass has a handful of uses: a quadratic scan allocates nothing.
        for (k, u) in p.uses.iter().enumerate() {
            if p.uses[..k].iter().any(|e| e.res == u.res) {
                errors.push(GraphError::WrongAccess {
                    pass: p.name.to_string(),
                    resource: resources[u.res as usize].name.to_string(),
                    access: format!("{:?}", u.access),
                    why: "a resource may be used once per pass (split the pass)".into(),
                });
            }
        }
        if p.kind == PassKind::Raster {
            if let Err(e) = check_attachments(resources, p) {
                errors.push(e);
            }
        }
    }
    // A multisampled colour image drawn into must be resolved (by a resolve attachment, or by a
    // shader that samples it): otherwise its samples are drawn for nothing.
    for (r, res) in resources.iter().enumerate() {
        let Some(d) = res
            .image
            .filter(|d| d.samples > 1 && !crate::vk::sync::is_depth_format(d.format))
        else {
            continue;
        };
        let r = r as u32;
        let drawn = passes.iter().any(|p| p.colors.iter().any(|a| a.res == r));
        let resolved = passes.iter().any(|p| {
            p.colors.iter().any(|a| a.res == r && a.resolve.is_some())
                || p.uses.iter().any(|u| {
                    u.res == r
                        && u.reads.is_some()
                        && matches!(
                            u.access,
                            Access::FragmentSampled | Access::ComputeSampled | Access::TransferSrc
                        )
                })
        });
        if drawn && !resolved && res.exports.is_empty() {
            errors.push(GraphError::Unresolved {
                resource: res.name.to_string(),
                samples: d.samples,
            });
        }
    }
}

/// One raster pass's attachments: at least one, one extent, layers that exist.
fn check_attachments(resources: &[Resource<'_>], p: &super::Pass<'_>) -> Result<(), GraphError> {
    let atts = || p.colors.iter().chain(p.depth.iter());
    let Some(first) = atts().next() else {
        return Err(GraphError::AttachmentMismatch {
            pass: p.name.to_string(),
            why: "a raster pass needs at least one attachment".into(),
        });
    };
    let extent = resources[first.res as usize].image.map(|d| d.extent);
    let samples = resources[first.res as usize].image.map_or(1, |d| d.samples);
    for a in atts() {
        let d = resources[a.res as usize].image.expect("attachments are images");
        let name = &resources[a.res as usize].name;
        if d.samples != samples {
            return Err(GraphError::AttachmentMismatch {
                pass: p.name.to_string(),
                why: format!(
                    "attachment `{name}` has {} sample(s) per pixel, `{}` {samples}: one rendering has one sample count",
                    d.samples, resources[first.res as usize].name
                ),
            });
        }
        if let Some(t) = a.resolve {
            let td = resources[t as usize].image.expect("resolve targets are images");
            let tname = &resources[t as usize].name;
            let why = if d.samples < 2 {
                Some(format!(
                    "`{name}` is single-sampled: nothing to resolve into `{tname}`"
                ))
            } else if td.samples != 1 {
                Some(format!(
                    "resolve target `{tname}` has {} samples; it must have one",
                    td.samples
                ))
            } else if td.format != d.format || td.extent != d.extent {
                Some(format!(
                    "resolve target `{tname}` ({:?} {}x{}) differs from `{name}` ({:?} {}x{})",
                    td.format, td.extent.width, td.extent.height, d.format, d.extent.width, d.extent.height
                ))
            } else if td.layers != 1 || d.layers != 1 || a.layer.is_some() {
                Some(format!(
                    "resolving `{name}` into `{tname}`: resolves are of single-layer images"
                ))
            } else {
                None
            };
            if let Some(why) = why {
                return Err(GraphError::AttachmentMismatch {
                    pass: p.name.to_string(),
                    why,
                });
            }
        }
    }
    for a in atts() {
        let d = resources[a.res as usize].image.expect("attachments are images");
        if Some(d.extent) != extent {
            return Err(GraphError::AttachmentMismatch {
                pass: p.name.to_string(),
                why: format!(
                    "attachment `{}` is {}x{}, others differ",
                    resources[a.res as usize].name, d.extent.width, d.extent.height
                ),
            });
        }
        if let Some(l) = a.layer {
            if l >= d.layers {
                return Err(GraphError::AttachmentMismatch {
                    pass: p.name.to_string(),
                    why: format!(
                        "layer {l} of `{}`, which has {}",
                        resources[a.res as usize].name, d.layers
                    ),
                });
            }
        } else {
            let needed = (32 - p.view_mask.leading_zeros()).max(p.layers);
            if needed > d.layers {
                return Err(GraphError::AttachmentMismatch {
                    pass: p.name.to_string(),
                    why: format!(
                        "view mask {:#b} / {} layer(s) need {needed} layers; `{}` has {}",
                        p.view_mask, p.layers, resources[a.res as usize].name, d.layers
                    ),
                });
            }
        }
    }
    Ok(())
}
/// Which versions the roots need, and which passes survive culling.
struct Culled {
    needed: HashSet<(u32, u32)>,
    keep: Vec<bool>,
    kept: Vec<usize>,
}

/// Phase 2, cull: roots are exported versions, the final version of written persistent images
/// and side-effect passes; a pass survives when it writes a needed version, and then needs what
/// it reads.
fn cull(
    resources: &[Resource<'_>],
    passes: &[super::Pass<'_>],
    state: &GraphState,
) -> Result<Culled, GraphError> {
    let mut needed: HashSet<(u32, u32)> = HashSet::with_capacity(2 * resources.len() + passes.len());
    for (i, r) in resources.iter().enumerate() {
        for &(v, _) in &r.exports {
            needed.insert((i as u32, v));
        }
        for &v in &r.roots {
            needed.insert((i as u32, v));
        }
        if let Origin::Persistent { key, usage, retain } = &r.origin {
            let fresh = state.persistent_fresh(
                key,
                r.image.as_ref().expect("image"),
                *usage,
                *retain,
                state.frame(),
            );
            let initial = if fresh == Fresh::Yes { 0 } else { 1 };
            if r.version > initial {
                needed.insert((i as u32, r.version));
            }
        }
    }
    if needed.is_empty() && !passes.iter().any(|p| p.side_effect) {
        return Err(GraphError::NoRoots);
    }
    let mut keep = vec![false; passes.len()];
    for (i, p) in passes.iter().enumerate().rev() {
        let k = p.side_effect
            || p.uses
                .iter()
                .any(|u| u.writes.is_some_and(|v| needed.contains(&(u.res, v))));
        if k {
            keep[i] = true;
            for u in &p.uses {
                if let Some(v) = u.reads {
                    needed.insert((u.res, v));
                }
            }
        }
    }
    let kept = (0..passes.len()).filter(|&i| keep[i]).collect();
    Ok(Culled { needed, keep, kept })
}

/// Usage flags and first / last use (positions among the kept passes) of every resource.
struct Lifetimes {
    image_usage: Vec<vk::ImageUsageFlags>,
    buffer_usage: Vec<vk::BufferUsageFlags>,
    first: Vec<usize>,
    last: Vec<usize>,
    used: Vec<bool>,
}

/// Phase 3, lifetimes: over the kept passes; exports stay alive to the end of the frame.
fn lifetimes(resources: &[Resource<'_>], passes: &[super::Pass<'_>], kept: &[usize]) -> Lifetimes {
    let n = resources.len();
    let mut image_usage = vec![vk::ImageUsageFlags::empty(); n];
    let mut buffer_usage = vec![vk::BufferUsageFlags::empty(); n];
    let mut first = vec![usize::MAX; n];
    let mut last = vec![0usize; n];
    for (pos, &pi) in kept.iter().enumerate() {
        for u in &passes[pi].uses {
            let r = u.res as usize;
            let info = u.access.info();
            image_usage[r] |= info.image_usage;
            buffer_usage[r] |= info.buffer_usage;
            first[r] = first[r].min(pos);
            last[r] = last[r].max(pos);
        }
    }
    for (r, res) in resources.iter().enumerate() {
        for &(_, a) in &res.exports {
            let info = a.info();
            if a != Access::Present {
                image_usage[r] |= info.image_usage;
            }
            buffer_usage[r] |= info.buffer_usage;
            first[r] = first[r].min(kept.len());
            last[r] = kept.len();
        }
        if !res.roots.is_empty() && first[r] != usize::MAX {
            last[r] = kept.len();
        }
    }
    let used = first.iter().map(|&f| f != usize::MAX).collect();
    Lifetimes {
        image_usage,
        buffer_usage,
        first,
        last,
        used,
    }
}

/// Where each resource lives and the allocation statistics.
struct Allocation {
    phys: Vec<Phys>,
    origins: Vec<ResourceOrigin>,
    new_slots: usize,
    transient_count: usize,
    distinct: usize,
}

/// Phase 4, allocate: imports and persistent images first (no lifetimes to schedule), then
/// transients: a slot is taken at first use and given back after last use, so resources whose
/// lifetimes do not overlap share memory. Writes only to `next`.
fn allocate(
    resources: &[Resource<'_>],
    life: &Lifetimes,
    kept: usize,
    next: &mut GraphState,
) -> Result<Allocation, GraphError> {
    let n = resources.len();
    let frame = next.frame();
    let mut phys = vec![Phys::None; n];
    let mut origins: Vec<ResourceOrigin> = Vec::with_capacity(n);
    let mut available: HashMap<TransientKey, Vec<usize>> = HashMap::new();
    for (k, v) in &next.slots {
        available.insert(*k, (0..v.len()).rev().collect());
    }
    let mut new_slots = 0;
    let mut transient_count = 0;
    let mut distinct: HashSet<u64> = HashSet::new();
    for (r, res) in resources.iter().enumerate() {
        let origin = match &res.origin {
            Origin::Transient => ResourceOrigin::Transient { slot: 0, new: false },
            Origin::ImportedImage(img, current) => {
                if res.replaced {
                    // Forwarded away: the forwarded resource stands for the image.
                    if life.used[r] {
                        return Err(GraphError::WrongAccess {
                            pass: "<forwarded>".into(),
                            resource: res.name.to_string(),
                            access: format!("{:?}", life.image_usage[r]),
                            why: "another image was forwarded onto it (RenderGraph::forward_to); use that image's handle".into(),
                        });
                    }
                    origins.push(ResourceOrigin::Imported);
                    continue;
                }
                let usage = img.desc().usage;
                if !usage.contains(life.image_usage[r]) {
                    return Err(GraphError::WrongAccess {
                        pass: "<imported>".into(),
                        resource: res.name.to_string(),
                        access: format!("{:?}", life.image_usage[r]),
                        why: format!(
                            "the image was created with usage {usage:?}, which lacks what its accesses need"
                        ),
                    });
                }
                let key = ash::vk::Handle::as_raw(img.raw());
                import_state(next, key, *current, frame);
                if life.used[r] {
                    phys[r] = Phys::Import(key);
                }
                ResourceOrigin::Imported
            }
            Origin::ImportedBuffer(buf, current) => {
                let key = ash::vk::Handle::as_raw(buf.raw());
                import_state(next, key, *current, frame);
                if life.used[r] {
                    phys[r] = Phys::Import(key);
                }
                ResourceOrigin::Imported
            }
            Origin::Persistent { key, usage, retain } => {
                let desc = res.image.expect("persistent images are images");
                if !usage.contains(life.image_usage[r]) {
                    return Err(GraphError::WrongAccess {
                        pass: "<persistent>".into(),
                        resource: key.to_string(),
                        access: format!("{:?}", life.image_usage[r]),
                        why: format!("declared usage {usage:?} lacks what its accesses need"),
                    });
                }
                let fresh = next.persistent_fresh(key, &desc, *usage, *retain, frame) == Fresh::Yes;
                let entry = next.persistent_entry(key, desc, *usage);
                entry.last_declared = frame;
                if fresh {
                    entry.sync.discard();
                }
                let slot = entry.id;
                phys[r] = Phys::Persistent(key.clone());
                ResourceOrigin::Persistent {
                    key: key.clone(),
                    slot,
                    fresh,
                }
            }
        };
        origins.push(origin);
    }
    for pos in 0..=kept {
        for r in 0..n {
            if !matches!(resources[r].origin, Origin::Transient) || !life.used[r] || life.first[r] != pos {
                continue;
            }
            let key = match resources[r].image {
                Some(d) => TransientKey::Image(d, life.image_usage[r]),
                None => TransientKey::Buffer(resources[r].buffer_size, life.buffer_usage[r]),
            };
            let mut is_new = false;
            let idx = match available.get_mut(&key).and_then(Vec::pop) {
                Some(i) => i,
                None => {
                    is_new = true;
                    let id = next.new_id();
                    let slots = next.slots.entry(key).or_default();
                    slots.push(super::state::Slot {
                        id,
                        sync: SyncState::UNDEFINED,
                        last_used: frame,
                    });
                    new_slots += 1;
                    slots.len() - 1
                }
            };
            let slot = &mut next.slots.get_mut(&key).expect("slot exists")[idx];
            slot.last_used = frame;
            origins[r] = ResourceOrigin::Transient {
                slot: slot.id,
                new: is_new,
            };
            distinct.insert(slot.id);
            transient_count += 1;
            phys[r] = Phys::Slot(key, idx);
        }
        for (r, ph) in phys.iter().enumerate() {
            if let Phys::Slot(key, idx) = ph {
                if life.last[r] == pos && life.first[r] <= pos {
                    available.entry(*key).or_default().push(*idx);
                }
            }
        }
    }
    Ok(Allocation {
        phys,
        origins,
        new_slots,
        transient_count,
        distinct: distinct.len(),
    })
}

/// Compiles a declared frame. Pure with respect to the graph's [`GraphState`]: every change
/// (new transient slots, synchronization states, persistent freshness, evictions, the frame
/// counter) is made to a copy that [`CompiledGraph::execute`] commits, so a failed compile, or a
/// plan that is inspected and dropped, leaves the next frame exactly as if it never happened.
pub(crate) fn compile<'s, 'a>(g: RenderGraph<'s, 'a>) -> Result<CompiledGraph<'s, 'a>, GraphError> {
    let RenderGraph {
        state,
        resources,
        mut passes,
        mut errors,
    } = g;
    validate(&resources, &passes, &mut errors);
    match errors.len() {
        0 => {}
        1 => return Err(errors.remove(0)),
        _ => return Err(GraphError::Several(errors)),
    }
    let mut next = state.clone();
    next.begin_frame();
    let no_merge = next.no_merge;
    let Culled { needed, keep, kept } = cull(&resources, &passes, &next)?;
    let life = lifetimes(&resources, &passes, &kept);
    let Allocation {
        phys,
        origins,
        new_slots,
        transient_count,
        distinct,
    } = allocate(&resources, &life, kept.len(), &mut next)?;
    let frame = next.frame();
    let used = &life.used;

    // Phase 5, barriers: pass by pass, each use's transition from the resource's last state.
    let mut planned = Vec::with_capacity(kept.len());
    let mut records = Vec::with_capacity(kept.len());
    let mut stats = GraphStats {
        declared_passes: passes.len(),
        kept_passes: kept.len(),
        culled_passes: passes.len() - kept.len(),
        transient_resources: transient_count,
        physical_slots: distinct,
        new_slots,
        unused_resources: used.iter().filter(|u| !**u).count(),
        ..Default::default()
    };
    // Watched views nothing keeps: listed, and warned about once per name.
    let mut unread_views = Vec::new();
    for (i, r) in resources.iter().enumerate() {
        if r.watched.iter().any(|&v| !needed.contains(&(i as u32, v))) {
            unread_views.push(r.name.clone());
            if next.warned_views.insert(r.name.to_string()) {
                log::warn!(
                    "render graph: the view `{}` is declared but nothing reads or keeps it; its passes are culled (keep it with RenderGraph::keep, or stop declaring it)",
                    r.name
                );
            }
        }
    }
    let mut culled = Vec::new();
    for (pi, p) in passes.iter_mut().enumerate() {
        if !keep[pi] {
            culled.push(p.name.clone());
            continue;
        }
        let mut barriers = Vec::new();
        for u in &p.uses {
            let is_image = resources[u.res as usize].image.is_some();
            let discard = u.reads.is_none();
            let Some(sync) = sync_of(&mut next, &phys[u.res as usize]) else {
                continue;
            };
            if let Some(b) = sync.transition(u.access, is_image, discard) {
                barriers.push(BarrierRecord {
                    resource: u.res,
                    is_image,
                    barrier: b,
                });
            }
        }
        let attachment = |a: &AttachmentDecl| {
            let res = &resources[a.res as usize];
            let written = p.uses.iter().find(|u| u.res == a.res).and_then(|u| u.writes);
            let store = if a.read_only {
                vk::AttachmentStoreOp::NONE
            } else if !matches!(res.origin, Origin::Transient)
                || written.is_some_and(|v| needed.contains(&(a.res, v)))
            {
                vk::AttachmentStoreOp::STORE
            } else {
                vk::AttachmentStoreOp::DONT_CARE
            };
            Attachment {
                resource: a.res,
                layer: a.layer,
                load: if a.load {
                    vk::AttachmentLoadOp::LOAD
                } else if a.clear.is_some() {
                    vk::AttachmentLoadOp::CLEAR
                } else {
                    vk::AttachmentLoadOp::DONT_CARE
                },
                store,
                clear: a.clear.unwrap_or([0.0; 4]),
                read_only: a.read_only,
                resolve: a.resolve,
            }
        };
        let colors: Vec<Attachment> = p.colors.iter().map(attachment).collect();
        let depth = p.depth.as_ref().map(attachment);
        let extent = colors
            .first()
            .or(depth.as_ref())
            .and_then(|a| resources[a.resource as usize].image)
            .map(|d| d.extent)
            .unwrap_or_default();
        // A raster pass that loads exactly the attachments of the rendering before it, and needs
        // no barrier but those attachments' own, continues that rendering: rasterization order
        // orders its attachment accesses after the earlier draws, one store instead of a store
        // and a load. The chain's first pass takes the last one's store ops.
        let head = planned.iter().rposition(|q: &PlannedPass| !q.merged);
        let merged = !no_merge
            && head.is_some_and(|h| {
                continues_rendering(
                    &planned[h..],
                    p.kind,
                    &colors,
                    depth.as_ref(),
                    extent,
                    p.layers,
                    p.view_mask,
                    &barriers,
                )
            });
        if merged {
            let head = &mut planned[head.expect("merged into a chain")];
            // The barriers of other resources go before the chain (nothing in it touches them);
            // the attachments' own are covered by rasterization order.
            let is_attachment = |r: u32| colors.iter().chain(&depth).any(|a| a.resource == r);
            head.barriers
                .extend(barriers.iter().filter(|b| !is_attachment(b.resource)).copied());
            barriers.retain(|b| !is_attachment(b.resource));
            for (h, c) in head.colors.iter_mut().zip(&colors) {
                h.store = c.store;
                h.resolve = c.resolve;
            }
            if let (Some(h), Some(d)) = (head.depth.as_mut(), depth.as_ref()) {
                h.store = d.store;
                h.resolve = d.resolve;
            }
            stats.merged_passes += 1;
            stats.merged_barriers += barriers.len();
            barriers.clear();
        }
        planned.push(PlannedPass {
            merged,
            name: p.name.clone(),
            kind: p.kind,
            decl_index: pi,
            barriers,
            colors,
            depth,
            extent,
            layers: p.layers,
            view_mask: p.view_mask,
            reads: p
                .uses
                .iter()
                .filter(|u| u.reads.is_some())
                .map(|u| u.res)
                .collect(),
            writes: p
                .uses
                .iter()
                .filter(|u| u.writes.is_some())
                .map(|u| u.res)
                .collect(),
        });
        records.push(p.record.take());
    }

    // Exports end in their export access.
    let mut final_barriers = Vec::new();
    for (r, res) in resources.iter().enumerate() {
        let Some(&(_, access)) = res.exports.last() else {
            continue;
        };
        let is_image = res.image.is_some();
        let Some(sync) = sync_of(&mut next, &phys[r]) else {
            continue;
        };
        if let Some(b) = sync.transition(access, is_image, false) {
            final_barriers.push(BarrierRecord {
                resource: r as u32,
                is_image,
                barrier: b,
            });
        }
    }

    // Persistent images written by a kept pass are not fresh next frame.
    for &pi in &kept {
        for u in &passes[pi].uses {
            if let (Some(_), Origin::Persistent { key, .. }) = (u.writes, &resources[u.res as usize].origin) {
                if let Some(e) = next.persistent.get_mut(key) {
                    e.last_written = Some(frame);
                }
            }
        }
    }
    next.evict_unused();
    let evicted = std::mem::take(&mut next.evicted);

    let all_barriers = planned
        .iter()
        .flat_map(|p| p.barriers.iter())
        .chain(final_barriers.iter());
    for b in all_barriers {
        stats.barriers += 1;
        if b.is_image && b.barrier.old_layout != b.barrier.new_layout {
            stats.layout_transitions += 1;
        }
    }
    stats.barrier_batches =
        planned.iter().filter(|p| !p.barriers.is_empty()).count() + usize::from(!final_barriers.is_empty());

    let planned_resources = resources
        .iter()
        .enumerate()
        .map(|(r, res)| PlannedResource {
            name: res.name.clone(),
            image: res.image,
            buffer_size: res.buffer_size,
            image_usage: match &res.origin {
                Origin::Persistent { usage, .. } => *usage,
                _ => life.image_usage[r],
            },
            buffer_usage: life.buffer_usage[r],
            origin: origins[r].clone(),
            used: used[r],
        })
        .collect();
    let imports = resources
        .iter()
        .map(|r| match r.origin {
            Origin::ImportedImage(i, _) => Some(ImportRef::Image(i)),
            Origin::ImportedBuffer(b, _) => Some(ImportRef::Buffer(b)),
            _ => None,
        })
        .collect();
    Ok(CompiledGraph {
        plan: Plan {
            passes: planned,
            final_barriers,
            resources: planned_resources,
            culled,
            unread_views,
            stats,
            evicted,
        },
        records,
        imports,
        state,
        next,
    })
}

fn import_state(state: &mut GraphState, key: u64, current: Option<SyncState>, frame: u64) {
    let sync = match current {
        Some(s) => s,
        None => state
            .imports
            .get(&key)
            .map(|e| e.sync)
            .unwrap_or(SyncState::UNDEFINED),
    };
    state.imports.insert(
        key,
        ImportEntry {
            sync,
            last_seen: frame,
        },
    );
}
