//! The compiled plan: pure data, printable as stable text and as Graphviz.

use std::borrow::Cow;

use std::fmt::Write as _;

use ash::vk;

use super::{GraphImageDesc, PassKind};
use crate::vk::Barrier;

/// Where a planned resource's memory comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ResourceOrigin {
    /// From the transient cache; `slot` identifies the physical image or buffer.
    Transient {
        /// Physical slot id (stable across frames while cached).
        slot: u64,
        /// Created this frame (not found in the cache).
        new: bool,
    },
    /// Owned outside the graph.
    Imported,
    /// A persistent (history) image.
    Persistent {
        /// Its key.
        key: String,
        /// Physical id.
        slot: u64,
        /// Whether its contents were fresh (undefined) this frame.
        fresh: bool,
    },
}

/// One logical resource of the frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlannedResource {
    /// Name given at declaration.
    pub name: Cow<'static, str>,
    /// Image description (None for buffers).
    pub image: Option<GraphImageDesc>,
    /// Buffer size (0 for images).
    pub buffer_size: u64,
    /// Image usage derived from the kept accesses (or declared, for persistent images).
    pub image_usage: vk::ImageUsageFlags,
    /// Buffer usage derived from the kept accesses.
    pub buffer_usage: vk::BufferUsageFlags,
    /// Memory origin.
    pub origin: ResourceOrigin,
    /// Whether any kept pass or export touches it (unused resources get no memory).
    pub used: bool,
}

/// One barrier of the plan, on one resource.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BarrierRecord {
    /// Index into [`Plan::resources`].
    pub resource: u32,
    /// Whether the resource is an image.
    pub is_image: bool,
    /// The synchronization2 terms.
    pub barrier: Barrier,
}

/// One attachment of a raster pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    /// Index into [`Plan::resources`].
    pub resource: u32,
    /// Single layer rendered to, or all layers.
    pub layer: Option<u32>,
    /// Load op.
    pub load: vk::AttachmentLoadOp,
    /// Store op (DONT_CARE when nothing reads the result).
    pub store: vk::AttachmentStoreOp,
    /// Clear value (colour, or depth in `[0]`).
    pub clear: [f32; 4],
    /// Read-only depth.
    pub read_only: bool,
    /// The single-sampled image this (multisampled) attachment resolves into when the
    /// rendering ends, as an index into [`Plan::resources`].
    pub resolve: Option<u32>,
}

/// A pass that survived culling.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPass {
    /// Name.
    pub name: Cow<'static, str>,
    /// Kind.
    pub kind: PassKind,
    /// Index in declaration order.
    pub decl_index: usize,
    /// Recorded inside the previous pass's rendering (the same attachments, loaded): no
    /// barriers, no end and begin of rendering between them. The first pass of such a chain
    /// carries the chain's store ops.
    pub merged: bool,
    /// The barriers recorded before it, as one `vkCmdPipelineBarrier2`.
    pub barriers: Vec<BarrierRecord>,
    /// Colour attachments in location order.
    pub colors: Vec<Attachment>,
    /// Depth attachment.
    pub depth: Option<Attachment>,
    /// Render area (attachment size).
    pub extent: vk::Extent2D,
    /// Layer count of the rendering.
    pub layers: u32,
    /// Multiview mask.
    pub view_mask: u32,
    /// Resources the pass depends on (reads), as indices into [`Plan::resources`].
    pub reads: Vec<u32>,
    /// Resources the pass writes.
    pub writes: Vec<u32>,
}

/// Counts reported for every compiled frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GraphStats {
    /// Passes declared.
    pub declared_passes: usize,
    /// Passes kept.
    pub kept_passes: usize,
    /// Passes culled (their closures never run).
    pub culled_passes: usize,
    /// Barriers planned, final ones included.
    pub barriers: usize,
    /// Of which change an image layout.
    pub layout_transitions: usize,
    /// `vkCmdPipelineBarrier2` calls the plan makes.
    pub barrier_batches: usize,
    /// Transient resources that kept passes use.
    pub transient_resources: usize,
    /// Distinct physical slots they occupy this frame.
    pub physical_slots: usize,
    /// Slots created this frame (cache misses).
    pub new_slots: usize,
    /// Declared resources no kept pass uses (no memory assigned).
    pub unused_resources: usize,
    /// Passes recorded inside the rendering of the pass before them.
    pub merged_passes: usize,
    /// Attachment barriers those merges made unnecessary.
    pub merged_barriers: usize,
}

/// The result of `compile()`: everything `execute()` needs, as data.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Kept passes in execution order.
    pub passes: Vec<PlannedPass>,
    /// Barriers after the last pass, leaving exports in their export access.
    pub final_barriers: Vec<BarrierRecord>,
    /// Every declared resource.
    pub resources: Vec<PlannedResource>,
    /// Names of culled passes, in declaration order.
    pub culled: Vec<Cow<'static, str>>,
    /// Watched images ([`super::RenderGraph::watch`]) whose writers were culled: declared views
    /// nothing reads or keeps.
    pub unread_views: Vec<Cow<'static, str>>,
    /// Counts.
    pub stats: GraphStats,
    /// Physical ids the cache let go of (freed by execute).
    pub evicted: Vec<u64>,
}

/// Flags as `A | B`, or `NONE` when empty (Debug prints nothing for empty flags).
fn flags<T: std::fmt::Debug + PartialEq + Default>(f: T) -> String {
    if f == T::default() {
        "NONE".into()
    } else {
        format!("{f:?}")
    }
}

fn fmt_barrier(out: &mut String, plan: &Plan, b: &BarrierRecord) {
    let r = &plan.resources[b.resource as usize];
    let x = &b.barrier;
    let _ = write!(
        out,
        "    barrier {} \"{}\": {}/{} -> {}/{}",
        if b.is_image { "image" } else { "buffer" },
        r.name,
        flags(x.src_stage),
        flags(x.src_access),
        flags(x.dst_stage),
        flags(x.dst_access)
    );
    if b.is_image {
        let _ = write!(out, " layout {:?} -> {:?}", x.old_layout, x.new_layout);
    }
    out.push('\n');
}

fn fmt_attachment(out: &mut String, plan: &Plan, what: &str, a: &Attachment) {
    let r = &plan.resources[a.resource as usize];
    let _ = write!(out, "    {what} \"{}\"", r.name);
    if let Some(l) = a.layer {
        let _ = write!(out, " layer {l}");
    }
    let _ = write!(
        out,
        " load {:?} store {:?}{}",
        a.load,
        a.store,
        if a.read_only { " read-only" } else { "" }
    );
    if let Some(t) = a.resolve {
        let _ = write!(out, " resolve into \"{}\"", plan.resources[t as usize].name);
    }
    out.push('\n');
}

impl Plan {
    /// A stable, line-oriented text form (diffed in review and pinned by snapshot tests).
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let s = &self.stats;
        let _ = writeln!(
            out,
            "plan: {} pass(es) kept, {} culled, {} barrier(s) in {} batch(es), {} layout transition(s)",
            s.kept_passes, s.culled_passes, s.barriers, s.barrier_batches, s.layout_transitions
        );
        for (i, p) in self.passes.iter().enumerate() {
            let _ = write!(out, "pass {i} \"{}\" {:?}", p.name, p.kind);
            if p.kind == PassKind::Raster {
                let _ = write!(out, " {}x{}", p.extent.width, p.extent.height);
                if p.layers > 1 {
                    let _ = write!(out, " layers {}", p.layers);
                }
                if p.view_mask != 0 {
                    let _ = write!(out, " view_mask {:#b}", p.view_mask);
                }
                if p.merged {
                    let _ = write!(out, " continues the rendering of pass {}", i - 1);
                }
            }
            out.push('\n');
            for b in &p.barriers {
                fmt_barrier(&mut out, self, b);
            }
            for (i, a) in p.colors.iter().enumerate() {
                fmt_attachment(&mut out, self, &format!("color {i}"), a);
            }
            if let Some(d) = &p.depth {
                fmt_attachment(&mut out, self, "depth", d);
            }
        }
        if !self.final_barriers.is_empty() {
            out.push_str("final\n");
            for b in &self.final_barriers {
                fmt_barrier(&mut out, self, b);
            }
        }
        for c in &self.culled {
            let _ = writeln!(out, "culled \"{c}\"");
        }
        out.push_str("resources\n");
        for r in &self.resources {
            let _ = write!(out, "    \"{}\" ", r.name);
            match &r.image {
                Some(d) => {
                    let _ = write!(out, "image {:?} {}x{}", d.format, d.extent.width, d.extent.height);
                    if d.layers > 1 {
                        let _ = write!(out, "x{}", d.layers);
                    }
                    if d.cube {
                        out.push_str(" cube");
                    }
                    if d.samples > 1 {
                        let _ = write!(out, " {}x samples", d.samples);
                    }
                    let _ = write!(out, " usage {}", flags(r.image_usage));
                }
                None => {
                    let _ = write!(
                        out,
                        "buffer {} bytes usage {}",
                        r.buffer_size,
                        flags(r.buffer_usage)
                    );
                }
            }
            match &r.origin {
                _ if !r.used => out.push_str(" unused"),
                ResourceOrigin::Transient { .. } => out.push_str(" transient"),
                ResourceOrigin::Imported => out.push_str(" imported"),
                ResourceOrigin::Persistent { fresh, .. } => out.push_str(if *fresh {
                    " persistent fresh"
                } else {
                    " persistent"
                }),
            }
            out.push('\n');
        }
        out
    }

    /// Graphviz: passes as boxes (culled ones dashed), resources as ellipses, edges for uses.
    pub fn to_dot(&self) -> String {
        let mut out = String::from("digraph frame {\n  rankdir=LR;\n  node [fontname=\"monospace\"];\n");
        for (i, p) in self.passes.iter().enumerate() {
            let _ = writeln!(out, "  p{i} [shape=box, label=\"{}\\n{:?}\"];", p.name, p.kind);
        }
        for (i, c) in self.culled.iter().enumerate() {
            let _ = writeln!(out, "  c{i} [shape=box, style=dashed, label=\"{c}\\nculled\"];");
        }
        for (i, r) in self.resources.iter().enumerate() {
            let style = if r.used { "solid" } else { "dashed" };
            let _ = writeln!(
                out,
                "  r{i} [shape=ellipse, style={style}, label=\"{}\"];",
                r.name
            );
        }
        for (i, p) in self.passes.iter().enumerate() {
            for r in &p.reads {
                let _ = writeln!(out, "  r{r} -> p{i};");
            }
            for w in &p.writes {
                let _ = writeln!(out, "  p{i} -> r{w};");
            }
        }
        out.push_str("}\n");
        out
    }
}
