//! The render graph: declare, compile, execute, every frame.
//!
//! Passes declare what they read and write through versioned handles: every write returns a new
//! version, so declaration order is a valid execution order and a cycle cannot be written. Using a
//! version after a newer one exists is a [`GraphError::StaleVersion`]; reading a version nothing
//! wrote is [`GraphError::ReadOfUnwritten`]. Declaration never fails; errors are collected and
//! returned by [`RenderGraph::compile`].
//!
//! `compile` is pure (no Vulkan calls): it culls passes nothing reachable from the roots reads
//! (exports, presents, kept images, persistent-image writes and side-effect passes), plans one barrier batch per
//! kept pass from the [`Access`] table, and assigns transient images to physical slots from a
//! cache keyed by description (aliasing slots whose lifetimes do not overlap). Culled passes'
//! closures are dropped without running.
//!
//! Invariant: a compiled graph must be executed (or its [`GraphState`] discarded), because compile
//! records the resources' final synchronization state for the next frame.
#![forbid(unsafe_code)]

mod compile;
mod execute;
mod plan;
mod state;

use std::borrow::Cow;

use ash::vk;

use crate::error::GraphError;
use crate::vk::{Access, Buffer, Image, SyncState};

pub use execute::{CompiledGraph, GraphResources, PassContext};
pub use plan::{Attachment, BarrierRecord, GraphStats, Plan, PlannedPass, PlannedResource, ResourceOrigin};
pub use state::{GraphState, PERSISTENT_KEEP_FRAMES};

/// Description of a graph-managed image. Transient images derive their usage from their accesses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct GraphImageDesc {
    /// Pixel format.
    pub format: vk::Format,
    /// Size.
    pub extent: vk::Extent2D,
    /// Array layers (6 for a cube).
    pub layers: u32,
    /// Mip levels.
    pub mips: u32,
    /// Cube-compatible.
    pub cube: bool,
    /// Samples per pixel (1: single-sampled). A multisampled image has one mip, and a
    /// multisampled colour attachment must be resolved ([`PassBuilder::resolve`]).
    pub samples: u32,
}

impl GraphImageDesc {
    /// A single-layer, single-mip 2D image.
    pub fn d2(format: vk::Format, width: u32, height: u32) -> Self {
        Self {
            format,
            extent: vk::Extent2D { width, height },
            layers: 1,
            mips: 1,
            cube: false,
            samples: 1,
        }
    }

    /// The same description with `samples` samples per pixel.
    pub fn with_samples(self, samples: u32) -> Self {
        Self { samples, ..self }
    }
}

/// A versioned image handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ImageHandle {
    pub(crate) id: u32,
    pub(crate) version: u32,
}

/// A versioned buffer handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BufferHandle {
    pub(crate) id: u32,
    pub(crate) version: u32,
}

impl ImageHandle {
    /// Whether `other` names the same image (any version).
    pub fn same_resource(self, other: ImageHandle) -> bool {
        self.id == other.id
    }

    /// The version this handle names (0: not written yet).
    pub fn version(self) -> u32 {
        self.version
    }
}

impl BufferHandle {
    /// The version this handle names (0: not written yet).
    pub fn version(self) -> u32 {
        self.version
    }
}

/// Whether a persistent image's previous contents are usable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fresh {
    /// New, resized, or not written last frame: contents undefined; the handle is at version 0,
    /// so the first use must write it without loading (a clear).
    Yes,
    /// Holds what the previous frame wrote.
    No,
}

/// What an attachment starts with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Load<T> {
    /// Clear to a value.
    Clear(T),
    /// Keep the previous contents.
    Load,
    /// Contents undefined (everything will be overwritten).
    DontCare,
}

/// What kind of work a pass records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PassKind {
    /// Draws inside dynamic rendering over the declared attachments.
    Raster,
    /// Dispatches.
    Compute,
    /// Copies, clears, fills.
    Transfer,
}

#[derive(Debug, Clone)]
pub(crate) enum Origin<'a> {
    Transient,
    ImportedImage(&'a Image, Option<SyncState>),
    ImportedBuffer(&'a Buffer, Option<SyncState>),
    Persistent {
        key: String,
        usage: vk::ImageUsageFlags,
        /// Contents stay valid across frames that do not write it ([`RenderGraph::cached_image`]).
        retain: bool,
    },
}

pub(crate) struct Resource<'a> {
    pub name: Cow<'static, str>,
    pub image: Option<GraphImageDesc>,
    pub buffer_size: u64,
    pub origin: Origin<'a>,
    /// Newest version declared so far.
    pub version: u32,
    pub exports: Vec<(u32, Access)>,
    /// Versions kept without a final access ([`RenderGraph::keep`]).
    pub roots: Vec<u32>,
    /// Versions whose writer, when culled, is reported once ([`RenderGraph::watch`]).
    pub watched: Vec<u32>,
    /// Another resource was forwarded onto this one ([`RenderGraph::forward_to`]): using it is
    /// an error.
    pub replaced: bool,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct Use {
    pub res: u32,
    /// Version read (the contents the pass depends on), if any.
    pub reads: Option<u32>,
    /// Version written, if any.
    pub writes: Option<u32>,
    pub access: Access,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct AttachmentDecl {
    pub res: u32,
    pub layer: Option<u32>,
    pub clear: Option<[f32; 4]>,
    pub load: bool,
    pub read_only: bool,
    /// The single-sampled image this multisampled attachment resolves into when the rendering
    /// ends.
    pub resolve: Option<u32>,
}

type RecordFn<'a> = Box<dyn FnOnce(&mut PassContext<'_, '_>) -> crate::Result<()> + 'a>;

pub(crate) struct Pass<'a> {
    pub name: Cow<'static, str>,
    pub kind: PassKind,
    pub uses: Vec<Use>,
    pub colors: Vec<AttachmentDecl>,
    pub depth: Option<AttachmentDecl>,
    pub view_mask: u32,
    pub layers: u32,
    pub side_effect: bool,
    pub record: Option<RecordFn<'a>>,
}

/// A frame's graph under declaration.
pub struct RenderGraph<'s, 'a> {
    pub(crate) state: &'s mut GraphState,
    pub(crate) resources: Vec<Resource<'a>>,
    pub(crate) passes: Vec<Pass<'a>>,
    pub(crate) errors: Vec<GraphError>,
}

impl<'s, 'a> RenderGraph<'s, 'a> {
    /// Starts a new frame's graph over `state` (history, transient cache, synchronization state).
    pub fn new(state: &'s mut GraphState) -> Self {
        Self {
            state,
            resources: Vec::new(),
            passes: Vec::new(),
            errors: Vec::new(),
        }
    }

    fn add_resource(&mut self, r: Resource<'a>) -> u32 {
        self.resources.push(r);
        (self.resources.len() - 1) as u32
    }

    /// A transient image: lives for this frame only, memory shared by description.
    pub fn create_image(&mut self, name: impl Into<Cow<'static, str>>, desc: GraphImageDesc) -> ImageHandle {
        let id = self.add_resource(Resource {
            name: name.into(),
            image: Some(desc),
            buffer_size: 0,
            origin: Origin::Transient,
            version: 0,
            exports: Vec::new(),
            roots: Vec::new(),
            watched: Vec::new(),
            replaced: false,
        });
        ImageHandle { id, version: 0 }
    }

    /// A transient buffer.
    pub fn create_buffer(&mut self, name: impl Into<Cow<'static, str>>, size: u64) -> BufferHandle {
        let id = self.add_resource(Resource {
            name: name.into(),
            image: None,
            buffer_size: size,
            origin: Origin::Transient,
            version: 0,
            exports: Vec::new(),
            roots: Vec::new(),
            watched: Vec::new(),
            replaced: false,
        });
        BufferHandle { id, version: 0 }
    }

    /// An image owned outside the graph. `current`: the access it was last used with; `None` lets
    /// the graph use what it recorded for this image at the end of its previous frame (or
    /// undefined contents the first time).
    pub fn import_image(
        &mut self,
        name: impl Into<Cow<'static, str>>,
        image: &'a Image,
        current: Option<Access>,
    ) -> ImageHandle {
        let d = image.desc();
        let id = self.add_resource(Resource {
            name: name.into(),
            image: Some(GraphImageDesc {
                format: d.format,
                extent: d.extent,
                layers: d.layers,
                mips: d.mips,
                cube: d.cube,
                samples: d.samples,
            }),
            buffer_size: 0,
            origin: Origin::ImportedImage(image, current.map(|a| SyncState::after(a, true))),
            version: 1,
            exports: Vec::new(),
            roots: Vec::new(),
            watched: Vec::new(),
            replaced: false,
        });
        ImageHandle { id, version: 1 }
    }

    /// An image owned outside the graph whose synchronization state the caller knows exactly,
    /// e.g. [`SyncState::after_semaphore`] for a swapchain image just acquired (its first barrier
    /// chains to the acquire semaphore's wait). Otherwise as [`RenderGraph::import_image`].
    pub fn import_external_image(
        &mut self,
        name: impl Into<Cow<'static, str>>,
        image: &'a Image,
        state: SyncState,
    ) -> ImageHandle {
        let h = self.import_image(name, image, None);
        if let Some(r) = self.resources.get_mut(h.id as usize) {
            r.origin = Origin::ImportedImage(image, Some(state));
        }
        h
    }

    /// Renders `image` straight into `target` instead of copying it there afterwards (resource
    /// forwarding, as in Filament's frame graph): when `image` is a transient image of
    /// `target`'s description and `target` is an imported image that this graph has not used
    /// yet and whose usage covers what `image`'s accesses so far need, `image` becomes
    /// `target`: the passes that write `image` write the imported image, starting from its
    /// imported state. `target`'s handle must not be used afterwards (compile reports it);
    /// `image`'s handles stand for it. Returns whether it forwarded; when not, nothing changed and
    /// the caller copies. The plan lists `image` as imported, "forwarded onto" `target`.
    pub fn forward_to(&mut self, image: ImageHandle, target: ImageHandle) -> bool {
        let (Some(src), Some(dst)) = (
            self.resources.get(image.id as usize),
            self.resources.get(target.id as usize),
        ) else {
            return false;
        };
        let Origin::ImportedImage(img, state) = &dst.origin else {
            return false;
        };
        // Attachments are uses too (their accesses are declared through them).
        let unused = |id: u32| !self.passes.iter().any(|p| p.uses.iter().any(|u| u.res == id));
        let fits = matches!(src.origin, Origin::Transient)
            && src.image.is_some()
            && src.image == dst.image
            && image.id != target.id
            && !dst.replaced
            && target.version == dst.version
            && dst.exports.is_empty()
            && dst.roots.is_empty()
            && unused(target.id);
        if !fits {
            return false;
        }
        let needed = self
            .passes
            .iter()
            .flat_map(|p| &p.uses)
            .filter(|u| u.res == image.id)
            .fold(vk::ImageUsageFlags::empty(), |acc, u| {
                acc | u.access.info().image_usage
            });
        if !img.desc().usage.contains(needed) {
            return false;
        }
        let origin = Origin::ImportedImage(img, *state);
        let name = format!("{} (forwarded onto {})", src.name, dst.name);
        self.resources[target.id as usize].replaced = true;
        let src = &mut self.resources[image.id as usize];
        src.origin = origin;
        src.name = name.into();
        true
    }

    /// A buffer owned outside the graph; `current` as for [`RenderGraph::import_image`].
    pub fn import_buffer(
        &mut self,
        name: impl Into<Cow<'static, str>>,
        buffer: &'a Buffer,
        current: Option<Access>,
    ) -> BufferHandle {
        let id = self.add_resource(Resource {
            name: name.into(),
            image: None,
            buffer_size: buffer.size(),
            origin: Origin::ImportedBuffer(buffer, current.map(|a| SyncState::after(a, false))),
            version: 1,
            exports: Vec::new(),
            roots: Vec::new(),
            watched: Vec::new(),
            replaced: false,
        });
        BufferHandle { id, version: 1 }
    }

    /// A persistent (history) image kept across frames under `key`, with explicit `usage`.
    /// Returns [`Fresh::Yes`] when it is new, its description changed, or it was not written in
    /// the previous frame; its handle is then at version 0 and must be written before it is read.
    pub fn persistent_image(
        &mut self,
        key: &str,
        desc: GraphImageDesc,
        usage: vk::ImageUsageFlags,
    ) -> (ImageHandle, Fresh) {
        self.persistent(key, desc, usage, false)
    }

    fn persistent(
        &mut self,
        key: &str,
        desc: GraphImageDesc,
        usage: vk::ImageUsageFlags,
        retain: bool,
    ) -> (ImageHandle, Fresh) {
        if self
            .resources
            .iter()
            .any(|r| matches!(&r.origin, Origin::Persistent { key: k, .. } if k == key))
        {
            self.errors.push(GraphError::DuplicatePersistent(key.to_string()));
        }
        let fresh = self
            .state
            .persistent_fresh(key, &desc, usage, retain, self.frame());
        let version = if fresh == Fresh::Yes { 0 } else { 1 };
        let id = self.add_resource(Resource {
            name: key.to_string().into(),
            image: Some(desc),
            buffer_size: 0,
            origin: Origin::Persistent {
                key: key.to_string(),
                usage,
                retain,
            },
            version,
            exports: Vec::new(),
            roots: Vec::new(),
            watched: Vec::new(),
            replaced: false,
        });
        (ImageHandle { id, version }, fresh)
    }

    /// A persistent image whose contents stay valid while nothing writes it (a cache, such as a
    /// reflection probe updated only when its surroundings change): [`Fresh::Yes`] only when it
    /// is new, its description changed, or it was never written. Otherwise as
    /// [`RenderGraph::persistent_image`].
    pub fn cached_image(
        &mut self,
        key: &str,
        desc: GraphImageDesc,
        usage: vk::ImageUsageFlags,
    ) -> (ImageHandle, Fresh) {
        self.persistent(key, desc, usage, true)
    }

    /// Marks `h` as a result of the frame, left in `access` after the last pass (a root).
    pub fn export(&mut self, h: ImageHandle, access: Access) {
        self.export_res(h.id, h.version, access);
    }

    /// Marks a buffer as a result of the frame (a root), e.g. `Access::HostRead` for readback.
    pub fn export_buffer(&mut self, h: BufferHandle, access: Access) {
        self.export_res(h.id, h.version, access);
    }

    /// Marks `h` for presentation (a root).
    pub fn present(&mut self, h: ImageHandle) {
        self.export(h, Access::Present);
    }

    /// Keeps the pass that wrote this version of `h` (a root) with no final access: a frame's
    /// own output, such as the image the caller presents or reads in a later frame's pass, is
    /// never culled because nothing in this frame reads it. Unlike [`RenderGraph::export`], a
    /// later write to `h` is allowed (the kept version is still produced), and no barrier is
    /// added after the last pass. The image stays alive (not aliased) to the end of the frame
    /// and its attachments are stored.
    pub fn keep(&mut self, h: ImageHandle) {
        match self.resources.get_mut(h.id as usize) {
            Some(r) => r.roots.push(h.version),
            None => self.errors.push(GraphError::UnknownHandle(format!("#{}", h.id))),
        }
    }

    /// Reports the culling of the pass that wrote this version of `h`: when nothing keeps it,
    /// compile logs one warning naming the image (once per image name for the life of the
    /// [`GraphState`]) and lists it in [`Plan::unread_views`]. For a declared view the caller
    /// chose not to keep ([`RenderGraph::keep`]): dropping it is then a visible decision, not a
    /// silent one.
    pub fn watch(&mut self, h: ImageHandle) {
        match self.resources.get_mut(h.id as usize) {
            Some(r) => r.watched.push(h.version),
            None => self.errors.push(GraphError::UnknownHandle(format!("#{}", h.id))),
        }
    }

    fn export_res(&mut self, id: u32, version: u32, access: Access) {
        match self.resources.get_mut(id as usize) {
            Some(r) => r.exports.push((version, access)),
            None => self.errors.push(GraphError::UnknownHandle(format!("#{id}"))),
        }
    }

    /// Starts declaring a pass. Passes run in declaration order.
    pub fn add_pass(
        &mut self,
        name: impl Into<Cow<'static, str>>,
        kind: PassKind,
    ) -> PassBuilder<'_, 's, 'a> {
        self.passes.push(Pass {
            name: name.into(),
            kind,
            uses: Vec::new(),
            colors: Vec::new(),
            depth: None,
            view_mask: 0,
            layers: 1,
            side_effect: false,
            record: None,
        });
        let index = self.passes.len() - 1;
        PassBuilder { g: self, index }
    }

    /// Number of passes declared so far.
    pub fn pass_count(&self) -> usize {
        self.passes.len()
    }

    /// The state's frame counter for this graph.
    pub fn frame(&self) -> u64 {
        // The state counts executed frames; this graph is the next one.
        self.state.frame() + 1
    }

    /// Compiles the frame: validates, culls, orders, plans barriers and assigns resources.
    pub fn compile(self) -> Result<CompiledGraph<'s, 'a>, GraphError> {
        compile::compile(self)
    }
}

/// Declares one pass's accesses and its recording closure.
pub struct PassBuilder<'g, 's, 'a> {
    g: &'g mut RenderGraph<'s, 'a>,
    index: usize,
}

impl<'a> PassBuilder<'_, '_, 'a> {
    fn pass(&mut self) -> &mut Pass<'a> {
        &mut self.g.passes[self.index]
    }

    fn err_access(&mut self, res: u32, access: Access, why: &str) {
        let pass = self.g.passes[self.index].name.to_string();
        let resource = self
            .g
            .resources
            .get(res as usize)
            .map(|r| r.name.to_string())
            .unwrap_or_default();
        self.g.errors.push(GraphError::WrongAccess {
            pass,
            resource,
            access: format!("{access:?}"),
            why: why.to_string(),
        });
    }

    /// Checks a handle for reading; records errors. Returns whether the handle is usable.
    /// (Names are copied into an error only when there is one: a clean declaration allocates
    /// nothing here.)
    fn check_read(&mut self, id: u32, version: u32) -> bool {
        let error = match self.g.resources.get(id as usize) {
            None => Some(GraphError::UnknownHandle(format!(
                "#{id} in pass `{}`",
                self.g.passes[self.index].name
            ))),
            Some(r) if version < r.version => Some(GraphError::StaleVersion {
                pass: self.g.passes[self.index].name.to_string(),
                resource: r.name.to_string(),
                used: version,
                current: r.version,
            }),
            Some(r) if version == 0 || version > r.version => Some(GraphError::ReadOfUnwritten {
                pass: self.g.passes[self.index].name.to_string(),
                resource: r.name.to_string(),
            }),
            Some(_) => None,
        };
        match error {
            Some(e) => {
                self.g.errors.push(e);
                false
            }
            None => true,
        }
    }

    /// Checks a handle for writing; bumps the version. Returns the new version.
    fn bump(&mut self, id: u32, version: u32) -> Option<u32> {
        let error = match self.g.resources.get(id as usize) {
            None => GraphError::UnknownHandle(format!("#{id} in pass `{}`", self.g.passes[self.index].name)),
            Some(r) if version != r.version => GraphError::StaleVersion {
                pass: self.g.passes[self.index].name.to_string(),
                resource: r.name.to_string(),
                used: version,
                current: r.version,
            },
            Some(_) => {
                let r = &mut self.g.resources[id as usize];
                r.version += 1;
                return Some(r.version);
            }
        };
        self.g.errors.push(error);
        None
    }

    fn is_image(&self, id: u32) -> bool {
        self.g
            .resources
            .get(id as usize)
            .is_some_and(|r| r.image.is_some())
    }

    /// Reads an image with a read-only access (sampled, transfer source, depth read...).
    pub fn read(&mut self, h: ImageHandle, access: Access) -> &mut Self {
        if access.is_write() || !access.for_image() || access == Access::None {
            self.err_access(h.id, access, "read() needs a read-only image access");
        } else if self.is_image(h.id) && self.check_read(h.id, h.version) {
            self.pass().uses.push(Use {
                res: h.id,
                reads: Some(h.version),
                writes: None,
                access,
            });
        } else if !self.is_image(h.id) {
            self.err_access(h.id, access, "not an image");
        }
        self
    }

    /// Reads a buffer (uniform, vertex, index, storage read, transfer source...).
    pub fn read_buffer(&mut self, h: BufferHandle, access: Access) -> &mut Self {
        if access.is_write() || !access.for_buffer() || access == Access::None {
            self.err_access(h.id, access, "read_buffer() needs a read-only buffer access");
        } else if !self.is_image(h.id) && self.check_read(h.id, h.version) {
            self.pass().uses.push(Use {
                res: h.id,
                reads: Some(h.version),
                writes: None,
                access,
            });
        }
        self
    }

    fn write_res(&mut self, id: u32, version: u32, access: Access, keep: bool) -> u32 {
        if !access.is_write() {
            self.err_access(id, access, "write needs a writing access");
        }
        // Keeping the contents depends on them: they must exist.
        let reads = if keep && version > 0 { Some(version) } else { None };
        match self.bump(id, version) {
            Some(v) => {
                self.pass().uses.push(Use {
                    res: id,
                    reads,
                    writes: Some(v),
                    access,
                });
                v
            }
            None => version,
        }
    }

    /// Writes an image (storage, transfer destination), keeping what it does not overwrite.
    pub fn write(&mut self, h: ImageHandle, access: Access) -> ImageHandle {
        if !access.for_image()
            || matches!(
                access,
                Access::ColorAttachmentWrite
                    | Access::ColorAttachmentReadWrite
                    | Access::DepthAttachmentWrite
            )
        {
            self.err_access(
                h.id,
                access,
                "use color()/depth() for attachments; write() is for storage and transfer",
            );
        }
        let version = self.write_res(h.id, h.version, access, true);
        ImageHandle { id: h.id, version }
    }

    /// Writes an image whose previous contents are not needed (all of it is overwritten).
    pub fn write_discard(&mut self, h: ImageHandle, access: Access) -> ImageHandle {
        let version = self.write_res(h.id, h.version, access, false);
        ImageHandle { id: h.id, version }
    }

    /// Writes a buffer, keeping what it does not overwrite.
    pub fn write_buffer(&mut self, h: BufferHandle, access: Access) -> BufferHandle {
        if !access.for_buffer() {
            self.err_access(h.id, access, "not a buffer access");
        }
        let version = self.write_res(h.id, h.version, access, true);
        BufferHandle { id: h.id, version }
    }

    /// Writes a buffer whose previous contents are not needed.
    pub fn write_buffer_discard(&mut self, h: BufferHandle, access: Access) -> BufferHandle {
        let version = self.write_res(h.id, h.version, access, false);
        BufferHandle { id: h.id, version }
    }

    fn attachment(
        &mut self,
        h: ImageHandle,
        layer: Option<u32>,
        load: Load<[f32; 4]>,
        depth: bool,
    ) -> ImageHandle {
        let keep = matches!(load, Load::Load);
        let access = match (depth, keep) {
            (true, _) => Access::DepthAttachmentWrite,
            (false, true) => Access::ColorAttachmentReadWrite,
            (false, false) => Access::ColorAttachmentWrite,
        };
        if self.g.passes[self.index].kind != PassKind::Raster {
            self.err_access(h.id, access, "attachments need a Raster pass");
        }
        let is_depth = self
            .g
            .resources
            .get(h.id as usize)
            .and_then(|r| r.image)
            .map(|d| crate::vk::sync::is_depth_format(d.format));
        if is_depth != Some(depth) {
            self.err_access(
                h.id,
                access,
                if depth {
                    "not a depth image"
                } else {
                    "not a colour image"
                },
            );
        }
        if keep {
            self.check_read(h.id, h.version);
        }
        // Clearing one layer keeps the others: the pass depends on the previous contents, and the
        // barrier must not discard them (barriers cover the whole image).
        let version = self.write_res(h.id, h.version, access, keep || layer.is_some());
        let decl = AttachmentDecl {
            res: h.id,
            layer,
            clear: match load {
                Load::Clear(c) => Some(c),
                _ => None,
            },
            load: keep,
            read_only: false,
            resolve: None,
        };
        if depth {
            self.pass().depth = Some(decl);
        } else {
            self.pass().colors.push(decl);
        }
        ImageHandle { id: h.id, version }
    }

    /// Adds the next colour attachment (location = number of colour attachments so far).
    pub fn color(&mut self, h: ImageHandle, load: Load<[f32; 4]>) -> ImageHandle {
        self.attachment(h, None, load, false)
    }

    /// A colour attachment rendering into one layer of a layered image.
    pub fn color_layer(&mut self, h: ImageHandle, layer: u32, load: Load<[f32; 4]>) -> ImageHandle {
        self.attachment(h, Some(layer), load, false)
    }

    /// The depth attachment, tested and written.
    pub fn depth(&mut self, h: ImageHandle, load: Load<f32>) -> ImageHandle {
        let load = match load {
            Load::Clear(d) => Load::Clear([d, 0.0, 0.0, 0.0]),
            Load::Load => Load::Load,
            Load::DontCare => Load::DontCare,
        };
        self.attachment(h, None, load, true)
    }

    /// The depth attachment of one layer.
    pub fn depth_layer(&mut self, h: ImageHandle, layer: u32, load: Load<f32>) -> ImageHandle {
        let load = match load {
            Load::Clear(d) => Load::Clear([d, 0.0, 0.0, 0.0]),
            Load::Load => Load::Load,
            Load::DontCare => Load::DontCare,
        };
        self.attachment(h, Some(layer), load, true)
    }

    /// A read-only depth attachment (depth test without writes).
    pub fn depth_read(&mut self, h: ImageHandle) -> &mut Self {
        if self.check_read(h.id, h.version) {
            self.pass().uses.push(Use {
                res: h.id,
                reads: Some(h.version),
                writes: None,
                access: Access::DepthAttachmentRead,
            });
            self.pass().depth = Some(AttachmentDecl {
                res: h.id,
                layer: None,
                clear: None,
                load: true,
                read_only: true,
                resolve: None,
            });
        }
        self
    }

    /// Resolves the pass's last colour attachment (multisampled) into `target` when the
    /// rendering ends: each pixel the average of its samples, in the attachment's format (linear
    /// HDR for the lighting). `target` is single-sampled, of the same format and size, and is
    /// written whole (its previous contents are not needed). A resolve is declared like any
    /// write: the graph derives its barrier (colour-output stage, colour-attachment write), the
    /// plan lists it, and a pass that only resolves continues the rendering before it (no extra
    /// load). Returns `target`'s new version.
    pub fn resolve(&mut self, target: ImageHandle) -> ImageHandle {
        let Some(src) = self.g.passes[self.index].colors.last().map(|a| a.res) else {
            self.err_access(
                target.id,
                Access::ColorAttachmentWrite,
                "resolve() needs a colour attachment first",
            );
            return target;
        };
        let version = self.write_res(target.id, target.version, Access::ColorAttachmentWrite, false);
        if let Some(a) = self.pass().colors.last_mut() {
            debug_assert_eq!(a.res, src);
            a.resolve = Some(target.id);
        }
        ImageHandle {
            id: target.id,
            version,
        }
    }

    /// Resolves the pass's depth attachment (multisampled, declared with [`PassBuilder::depth`])
    /// into `target` when the rendering ends, taking each pixel's sample 0 (the resolve every
    /// Vulkan 1.2 device supports for depth). For a later pass that reads the depth; a frame whose
    /// depth only serves the depth test resolves none. Returns `target`'s new version.
    pub fn resolve_depth(&mut self, target: ImageHandle) -> ImageHandle {
        let Some(src) = self.g.passes[self.index]
            .depth
            .filter(|d| !d.read_only)
            .map(|d| d.res)
        else {
            self.err_access(
                target.id,
                Access::DepthResolveWrite,
                "resolve_depth() needs a written depth attachment first (depth())",
            );
            return target;
        };
        // The resolve reads the multisampled depth in the colour-output stage.
        if let Some(u) = self.pass().uses.iter_mut().find(|u| u.res == src) {
            u.access = Access::DepthAttachmentResolved;
        }
        let version = self.write_res(target.id, target.version, Access::DepthResolveWrite, false);
        if let Some(d) = self.pass().depth.as_mut() {
            d.resolve = Some(target.id);
        }
        ImageHandle {
            id: target.id,
            version,
        }
    }

    /// Multiview mask for the rendering (0: off).
    pub fn view_mask(&mut self, mask: u32) -> &mut Self {
        self.pass().view_mask = mask;
        self
    }

    /// Layer count for layered rendering (`gl_Layer`); attachments use their all-layer view.
    pub fn layers(&mut self, layers: u32) -> &mut Self {
        self.pass().layers = layers.max(1);
        self
    }

    /// Keeps the pass even if nothing reads its results (it acts outside the graph).
    pub fn side_effect(&mut self) -> &mut Self {
        self.pass().side_effect = true;
        self
    }

    /// Sets the recording closure. It runs only if the pass survives culling.
    pub fn record(&mut self, f: impl FnOnce(&mut PassContext<'_, '_>) -> crate::Result<()> + 'a) {
        self.pass().record = Some(Box::new(f));
    }
}
