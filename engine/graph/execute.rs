//! `execute()`: creates the physical resources a plan needs, then records each kept pass inside a
//! debug label: one `vkCmdPipelineBarrier2`, dynamic rendering for raster passes, the closure.

use std::collections::HashMap;

use ash::vk;

use super::plan::{Attachment, BarrierRecord, Plan, PlannedPass, ResourceOrigin};
use super::state::GraphState;
use super::{BufferHandle, ImageHandle, PassKind, RecordFn};
use crate::error::{Error, Result};
use crate::vk::sync::aspect_of;
use crate::vk::{Buffer, BufferDesc, Cmd, Context, Frame, Image, ImageDesc, MemoryLocation};

pub(crate) enum ImportRef<'a> {
    Image(&'a Image),
    Buffer(&'a Buffer),
}

#[derive(Clone, Copy)]
enum Resolved<'x> {
    None,
    Image(&'x Image),
    Buffer(&'x Buffer),
}

/// A compiled frame: the [`Plan`] and the closures of the kept passes.
/// Executing it commits the graph state the compile computed (`next`); dropping it leaves the
/// state as it was.
pub struct CompiledGraph<'s, 'a> {
    pub(crate) plan: Plan,
    pub(crate) records: Vec<Option<RecordFn<'a>>>,
    pub(crate) imports: Vec<Option<ImportRef<'a>>>,
    pub(crate) state: &'s mut GraphState,
    pub(crate) next: GraphState,
}

impl std::fmt::Debug for CompiledGraph<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CompiledGraph").field("plan", &self.plan).finish()
    }
}

/// What a pass closure gets: the command buffer and its resources.
pub struct PassContext<'c, 'r> {
    /// The frame's command buffer (inside dynamic rendering for raster passes).
    pub cmd: &'c mut Cmd<'r>,
    /// The planned pass.
    pub pass: &'c PlannedPass,
    resolved: &'c [Resolved<'c>],
    names: &'c Plan,
}

impl<'c> PassContext<'c, '_> {
    /// The physical image behind a handle (borrowed from the frame, not from the context, so it
    /// can be used while recording into `cmd`).
    pub fn image(&self, h: ImageHandle) -> Result<&'c Image> {
        match self.resolved.get(h.id as usize) {
            Some(Resolved::Image(i)) => Ok(i),
            _ => Err(Error::Invalid(format!(
                "pass `{}`: image #{} is not available (not declared by this pass?)",
                self.pass.name, h.id
            ))),
        }
    }

    /// The physical buffer behind a handle.
    pub fn buffer(&self, h: BufferHandle) -> Result<&'c Buffer> {
        match self.resolved.get(h.id as usize) {
            Some(Resolved::Buffer(b)) => Ok(b),
            _ => Err(Error::Invalid(format!(
                "pass `{}`: buffer `{}` is not available",
                self.pass.name,
                self.names
                    .resources
                    .get(h.id as usize)
                    .map(|r| r.name.as_ref())
                    .unwrap_or("?")
            ))),
        }
    }

    /// Render area of a raster pass.
    pub fn extent(&self) -> vk::Extent2D {
        self.pass.extent
    }
}

/// Physical images and buffers behind transient slots and persistent images. Keep one per frame
/// loop, beside its [`super::GraphState`].
pub struct GraphResources {
    ctx: Context,
    images: HashMap<u64, Image>,
    buffers: HashMap<u64, Buffer>,
}

impl GraphResources {
    /// An empty set on `ctx`.
    pub fn new(ctx: &Context) -> Self {
        Self {
            ctx: ctx.clone(),
            images: HashMap::new(),
            buffers: HashMap::new(),
        }
    }

    /// Number of physical images and buffers held.
    pub fn len(&self) -> usize {
        self.images.len() + self.buffers.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn realize(&mut self, plan: &Plan) -> Result<()> {
        for id in &plan.evicted {
            self.images.remove(id);
            self.buffers.remove(id);
        }
        for r in plan.resources.iter().filter(|r| r.used) {
            let slot = match &r.origin {
                ResourceOrigin::Transient { slot, .. } | ResourceOrigin::Persistent { slot, .. } => *slot,
                ResourceOrigin::Imported => continue,
            };
            match &r.image {
                Some(d) if !self.images.contains_key(&slot) => {
                    let img = self.ctx.create_image(&ImageDesc {
                        name: r.name.to_string(),
                        format: d.format,
                        extent: d.extent,
                        layers: d.layers,
                        mips: d.mips,
                        usage: r.image_usage,
                        cube: d.cube,
                        samples: d.samples,
                    })?;
                    self.images.insert(slot, img);
                }
                None if !self.buffers.contains_key(&slot) => {
                    let buf = self.ctx.create_buffer(&BufferDesc {
                        name: r.name.to_string(),
                        size: r.buffer_size,
                        usage: r.buffer_usage,
                        location: MemoryLocation::GpuOnly,
                    })?;
                    self.buffers.insert(slot, buf);
                }
                _ => {}
            }
        }
        Ok(())
    }
}

fn lower<'x>(
    records: &[BarrierRecord],
    resolved: &[Resolved<'x>],
) -> (
    Vec<vk::BufferMemoryBarrier2<'x>>,
    Vec<vk::ImageMemoryBarrier2<'x>>,
) {
    let mut buffers = Vec::new();
    let mut images = Vec::new();
    for r in records {
        let b = &r.barrier;
        match resolved
            .get(r.resource as usize)
            .copied()
            .unwrap_or(Resolved::None)
        {
            Resolved::Image(img) => images.push(
                vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(b.src_stage)
                    .src_access_mask(b.src_access)
                    .dst_stage_mask(b.dst_stage)
                    .dst_access_mask(b.dst_access)
                    .old_layout(b.old_layout)
                    .new_layout(b.new_layout)
                    .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .image(img.raw())
                    .subresource_range(vk::ImageSubresourceRange {
                        aspect_mask: aspect_of(img.format()),
                        base_mip_level: 0,
                        level_count: vk::REMAINING_MIP_LEVELS,
                        base_array_layer: 0,
                        layer_count: vk::REMAINING_ARRAY_LAYERS,
                    }),
            ),
            Resolved::Buffer(buf) => buffers.push(
                vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(b.src_stage)
                    .src_access_mask(b.src_access)
                    .dst_stage_mask(b.dst_stage)
                    .dst_access_mask(b.dst_access)
                    .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .buffer(buf.raw())
                    .offset(0)
                    .size(vk::WHOLE_SIZE),
            ),
            Resolved::None => {}
        }
    }
    (buffers, images)
}

fn rendering_attachment(
    a: &Attachment,
    img: &Image,
    resolve: Option<&Image>,
    depth: bool,
) -> vk::RenderingAttachmentInfo<'static> {
    let view = match a.layer {
        Some(l) => img.layer_view(l),
        None => img.attachment_view(),
    };
    let layout = if a.read_only {
        vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL
    } else if depth {
        vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL
    } else {
        vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL
    };
    let clear = if depth {
        vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue {
                depth: a.clear[0],
                stencil: 0,
            },
        }
    } else {
        vk::ClearValue {
            color: vk::ClearColorValue { float32: a.clear },
        }
    };
    let info = vk::RenderingAttachmentInfo::default()
        .image_view(view)
        .image_layout(layout)
        .load_op(a.load)
        .store_op(a.store)
        .clear_value(clear);
    match resolve {
        // Colour: the average of the samples (float formats); depth: sample 0, the mode every
        // device with depth resolves supports.
        Some(target) => info
            .resolve_mode(if depth {
                vk::ResolveModeFlags::SAMPLE_ZERO
            } else {
                vk::ResolveModeFlags::AVERAGE
            })
            .resolve_image_view(target.attachment_view())
            .resolve_image_layout(if depth {
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL
            } else {
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL
            }),
        None => info,
    }
}

impl<'a> CompiledGraph<'_, 'a> {
    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The plan, mutable: for tools and for tests that break a plan on purpose (a removed barrier
    /// must be caught by synchronization validation). A test hook, not public API.
    #[doc(hidden)]
    pub fn plan_mut(&mut self) -> &mut Plan {
        &mut self.plan
    }

    /// Number of kept passes that have a closure.
    pub fn recorded_passes(&self) -> usize {
        self.records.iter().filter(|r| r.is_some()).count()
    }

    /// Commits the plan's state change without recording anything and returns the plan: the
    /// next graph sees this frame as executed (its barriers done, its transients cached, its
    /// persistent writes made). For CPU tests and tools that step the graph without a device.
    pub fn commit(mut self) -> Plan {
        std::mem::swap(self.state, &mut self.next);
        self.plan
    }

    /// Records the frame into `frame`'s command buffer, creating physical resources as needed.
    /// Once every pass has recorded, the plan's state change is committed. When recording fails
    /// (a pass closure's error, a resource that cannot be created), the graph state stays as it
    /// was, except that the ids the plan handed out are never reused and the resources created
    /// for them are freed by the next execute.
    pub fn execute(mut self, frame: &mut Frame<'_>, resources: &mut GraphResources) -> Result<()> {
        let result = self.record(frame, resources);
        match result {
            Ok(()) => std::mem::swap(self.state, &mut self.next),
            Err(_) => self.state.abandon(&self.next, &self.plan),
        }
        result
    }

    fn record(&mut self, frame: &mut Frame<'_>, resources: &mut GraphResources) -> Result<()> {
        resources.realize(&self.plan)?;
        let resolved: Vec<Resolved<'_>> = self
            .plan
            .resources
            .iter()
            .enumerate()
            .map(|(i, r)| {
                if !r.used {
                    return Resolved::None;
                }
                match (&r.origin, self.imports.get(i).and_then(|x| x.as_ref())) {
                    (ResourceOrigin::Imported, Some(ImportRef::Image(img))) => Resolved::Image(img),
                    (ResourceOrigin::Imported, Some(ImportRef::Buffer(b))) => Resolved::Buffer(b),
                    (ResourceOrigin::Transient { slot, .. } | ResourceOrigin::Persistent { slot, .. }, _) => {
                        match (resources.images.get(slot), resources.buffers.get(slot)) {
                            (Some(img), _) if r.image.is_some() => Resolved::Image(img),
                            (_, Some(b)) => Resolved::Buffer(b),
                            _ => Resolved::None,
                        }
                    }
                    _ => Resolved::None,
                }
            })
            .collect();

        let plan = &self.plan;
        // Passes merged into one rendering are timed as one span, named after all of them: a
        // driver may do their work when the rendering ends (lavapipe does), so timestamps between
        // them would not say which pass it belonged to.
        let mut timed = false;
        for (i, pass) in plan.passes.iter().enumerate() {
            let cmd = &mut frame.cmd;
            cmd.begin_label(&pass.name);
            if !pass.merged {
                timed = match frame.timestamps.as_deref_mut() {
                    Some(t) => {
                        let chain = plan.passes[i + 1..].iter().take_while(|n| n.merged);
                        let name = chain.fold(pass.name.to_string(), |n, q| format!("{n} + {}", q.name));
                        t.begin(cmd, &name)
                    }
                    None => false,
                };
            }
            let (bufs, imgs) = lower(&pass.barriers, &resolved);
            cmd.pipeline_barrier(&[], &bufs, &imgs);
            let raster = pass.kind == PassKind::Raster;
            // A merged pass records inside the rendering its chain's first pass began.
            let continued = plan.passes.get(i + 1).is_some_and(|n| n.merged);
            if raster && !pass.merged {
                let image = |r: u32| match resolved.get(r as usize) {
                    Some(Resolved::Image(img)) => Ok(*img),
                    _ => Err(Error::Invalid(format!(
                        "pass `{}`: attachment without an image",
                        pass.name
                    ))),
                };
                let att = |a: &Attachment, depth: bool| -> Result<vk::RenderingAttachmentInfo<'static>> {
                    let target = a.resolve.map(image).transpose()?;
                    Ok(rendering_attachment(a, image(a.resource)?, target, depth))
                };
                let colors = pass
                    .colors
                    .iter()
                    .map(|a| att(a, false))
                    .collect::<Result<Vec<_>>>()?;
                let depth = pass.depth.as_ref().map(|a| att(a, true)).transpose()?;
                let mut info = vk::RenderingInfo::default()
                    .render_area(vk::Rect2D {
                        offset: vk::Offset2D::default(),
                        extent: pass.extent,
                    })
                    .layer_count(if pass.view_mask != 0 { 1 } else { pass.layers })
                    .view_mask(pass.view_mask)
                    .color_attachments(&colors);
                if let Some(d) = depth.as_ref() {
                    info = info.depth_attachment(d);
                }
                cmd.begin_rendering(&info);
            }
            if raster {
                cmd.set_viewport_scissor(pass.extent);
            }
            let result = match self.records.get_mut(i).and_then(Option::take) {
                Some(f) => f(&mut PassContext {
                    cmd,
                    pass,
                    resolved: &resolved,
                    names: plan,
                }),
                None => Ok(()),
            };
            let cmd = &mut frame.cmd;
            // A failed pass ends the rendering it is in, so the command buffer can be ended.
            if raster && (!continued || result.is_err()) {
                cmd.end_rendering();
            }
            if let (true, false, Some(t)) = (timed, continued, frame.timestamps.as_deref_mut()) {
                t.end(cmd);
            }
            cmd.end_label();
            result?;
        }
        let (bufs, imgs) = lower(&plan.final_barriers, &resolved);
        frame.cmd.pipeline_barrier(&[], &bufs, &imgs);
        Ok(())
    }
}
