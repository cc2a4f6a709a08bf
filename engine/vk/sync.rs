//! The one access vocabulary of the engine and its lowering to synchronization2 terms.
//!
//! Every barrier the engine emits comes from [`Access::info`]: one table maps each access kind to
//! its pipeline stages, access flags, image layout and the usage bit the resource needs. The render
//! graph tracks [`SyncState`] per physical resource and asks [`SyncState::transition`] for the
//! barrier that orders the next access after everything before it. Pure data, no Vulkan calls.

use ash::vk;

/// How a pass touches a resource. Closed on purpose: a new kind of use is a new row in the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Access {
    /// Not accessed yet; contents undefined. Only valid as an initial state.
    None,
    /// Written as a colour attachment (contents cleared or discarded first).
    ColorAttachmentWrite,
    /// Read and written as a colour attachment (load op LOAD or blending).
    ColorAttachmentReadWrite,
    /// Depth tested and written.
    DepthAttachmentWrite,
    /// Depth tested only (read-only depth attachment).
    DepthAttachmentRead,
    /// Depth tested and written by a pass that also resolves it: the resolve reads the
    /// multisampled depth in the colour-output stage with colour-attachment reads (the
    /// specification's stage and access for every resolve, colour or depth).
    DepthAttachmentResolved,
    /// The single-sampled target of a depth resolve (colour-output stage, colour-attachment
    /// write, depth layout).
    DepthResolveWrite,
    /// Sampled in a fragment shader.
    FragmentSampled,
    /// Sampled in a vertex shader.
    VertexSampled,
    /// Sampled in a compute shader.
    ComputeSampled,
    /// Storage buffer read in a vertex shader (per-instance data).
    VertexStorageRead,
    /// Storage read in a compute shader.
    ComputeStorageRead,
    /// Storage write in a compute shader.
    ComputeStorageWrite,
    /// Storage read and write in a compute shader.
    ComputeStorageReadWrite,
    /// Uniform buffer read by any graphics or compute shader.
    UniformRead,
    /// Vertex buffer.
    VertexBuffer,
    /// Index buffer.
    IndexBuffer,
    /// Indirect draw/dispatch arguments.
    IndirectBuffer,
    /// Source of a copy or blit.
    TransferSrc,
    /// Destination of a copy, blit, clear or fill.
    TransferDst,
    /// Read by the host after the GPU is done (readback).
    HostRead,
    /// Written by the host before the GPU reads it.
    HostWrite,
    /// Handed to the presentation engine.
    Present,
}

/// One row of the access table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AccessInfo {
    /// Pipeline stages that perform the access.
    pub stage: vk::PipelineStageFlags2,
    /// Read access bits (made visible to these stages by a barrier).
    pub read: vk::AccessFlags2,
    /// Write access bits (made available by a barrier that follows).
    pub write: vk::AccessFlags2,
    /// Image layout for the access; `UNDEFINED` for accesses that carry none.
    pub layout: vk::ImageLayout,
    /// Usage an image needs for this access.
    pub image_usage: vk::ImageUsageFlags,
    /// Usage a buffer needs for this access.
    pub buffer_usage: vk::BufferUsageFlags,
}

type S = vk::PipelineStageFlags2;
type A = vk::AccessFlags2;
type L = vk::ImageLayout;
type IU = vk::ImageUsageFlags;
type BU = vk::BufferUsageFlags;

const fn row(stage: S, read: A, write: A, layout: L, image_usage: IU, buffer_usage: BU) -> AccessInfo {
    AccessInfo {
        stage,
        read,
        write,
        layout,
        image_usage,
        buffer_usage,
    }
}

const FRAG_TESTS: S = S::from_raw(S::EARLY_FRAGMENT_TESTS.as_raw() | S::LATE_FRAGMENT_TESTS.as_raw());
const ALL_SHADERS: S =
    S::from_raw(S::VERTEX_SHADER.as_raw() | S::FRAGMENT_SHADER.as_raw() | S::COMPUTE_SHADER.as_raw());

impl Access {
    /// Every access kind, for table tests and documentation.
    pub const ALL: [Access; 23] = [
        Access::None,
        Access::ColorAttachmentWrite,
        Access::ColorAttachmentReadWrite,
        Access::DepthAttachmentWrite,
        Access::DepthAttachmentRead,
        Access::DepthAttachmentResolved,
        Access::DepthResolveWrite,
        Access::FragmentSampled,
        Access::VertexSampled,
        Access::ComputeSampled,
        Access::VertexStorageRead,
        Access::ComputeStorageRead,
        Access::ComputeStorageWrite,
        Access::ComputeStorageReadWrite,
        Access::UniformRead,
        Access::VertexBuffer,
        Access::IndexBuffer,
        Access::IndirectBuffer,
        Access::TransferSrc,
        Access::TransferDst,
        Access::HostRead,
        Access::HostWrite,
        Access::Present,
    ];

    /// The table: stages, access bits, layout and usage of each kind.
    pub const fn info(self) -> AccessInfo {
        let none_u = BU::empty();
        let none_i = IU::empty();
        match self {
            Access::None => row(S::NONE, A::NONE, A::NONE, L::UNDEFINED, none_i, none_u),
            Access::ColorAttachmentWrite => row(
                S::COLOR_ATTACHMENT_OUTPUT,
                A::NONE,
                A::COLOR_ATTACHMENT_WRITE,
                L::COLOR_ATTACHMENT_OPTIMAL,
                IU::COLOR_ATTACHMENT,
                none_u,
            ),
            Access::ColorAttachmentReadWrite => row(
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_READ,
                A::COLOR_ATTACHMENT_WRITE,
                L::COLOR_ATTACHMENT_OPTIMAL,
                IU::COLOR_ATTACHMENT,
                none_u,
            ),
            Access::DepthAttachmentWrite => row(
                FRAG_TESTS,
                A::DEPTH_STENCIL_ATTACHMENT_READ,
                A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                L::DEPTH_ATTACHMENT_OPTIMAL,
                IU::DEPTH_STENCIL_ATTACHMENT,
                none_u,
            ),
            Access::DepthAttachmentRead => row(
                FRAG_TESTS,
                A::DEPTH_STENCIL_ATTACHMENT_READ,
                A::NONE,
                L::DEPTH_READ_ONLY_OPTIMAL,
                IU::DEPTH_STENCIL_ATTACHMENT,
                none_u,
            ),
            Access::DepthAttachmentResolved => row(
                S::from_raw(FRAG_TESTS.as_raw() | S::COLOR_ATTACHMENT_OUTPUT.as_raw()),
                A::from_raw(A::DEPTH_STENCIL_ATTACHMENT_READ.as_raw() | A::COLOR_ATTACHMENT_READ.as_raw()),
                A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                L::DEPTH_ATTACHMENT_OPTIMAL,
                IU::DEPTH_STENCIL_ATTACHMENT,
                none_u,
            ),
            Access::DepthResolveWrite => row(
                S::COLOR_ATTACHMENT_OUTPUT,
                A::NONE,
                A::COLOR_ATTACHMENT_WRITE,
                L::DEPTH_ATTACHMENT_OPTIMAL,
                IU::DEPTH_STENCIL_ATTACHMENT,
                none_u,
            ),
            Access::FragmentSampled => row(
                S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ,
                A::NONE,
                L::SHADER_READ_ONLY_OPTIMAL,
                IU::SAMPLED,
                BU::UNIFORM_TEXEL_BUFFER,
            ),
            Access::VertexSampled => row(
                S::VERTEX_SHADER,
                A::SHADER_SAMPLED_READ,
                A::NONE,
                L::SHADER_READ_ONLY_OPTIMAL,
                IU::SAMPLED,
                BU::UNIFORM_TEXEL_BUFFER,
            ),
            Access::ComputeSampled => row(
                S::COMPUTE_SHADER,
                A::SHADER_SAMPLED_READ,
                A::NONE,
                L::SHADER_READ_ONLY_OPTIMAL,
                IU::SAMPLED,
                BU::UNIFORM_TEXEL_BUFFER,
            ),
            Access::VertexStorageRead => row(
                S::VERTEX_SHADER,
                A::SHADER_STORAGE_READ,
                A::NONE,
                L::UNDEFINED,
                none_i,
                BU::STORAGE_BUFFER,
            ),
            Access::ComputeStorageRead => row(
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_READ,
                A::NONE,
                L::GENERAL,
                IU::STORAGE,
                BU::STORAGE_BUFFER,
            ),
            Access::ComputeStorageWrite => row(
                S::COMPUTE_SHADER,
                A::NONE,
                A::SHADER_STORAGE_WRITE,
                L::GENERAL,
                IU::STORAGE,
                BU::STORAGE_BUFFER,
            ),
            Access::ComputeStorageReadWrite => row(
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_READ,
                A::SHADER_STORAGE_WRITE,
                L::GENERAL,
                IU::STORAGE,
                BU::STORAGE_BUFFER,
            ),
            Access::UniformRead => row(
                ALL_SHADERS,
                A::UNIFORM_READ,
                A::NONE,
                L::UNDEFINED,
                none_i,
                BU::UNIFORM_BUFFER,
            ),
            Access::VertexBuffer => row(
                S::VERTEX_ATTRIBUTE_INPUT,
                A::VERTEX_ATTRIBUTE_READ,
                A::NONE,
                L::UNDEFINED,
                none_i,
                BU::VERTEX_BUFFER,
            ),
            Access::IndexBuffer => row(
                S::INDEX_INPUT,
                A::INDEX_READ,
                A::NONE,
                L::UNDEFINED,
                none_i,
                BU::INDEX_BUFFER,
            ),
            Access::IndirectBuffer => row(
                S::DRAW_INDIRECT,
                A::INDIRECT_COMMAND_READ,
                A::NONE,
                L::UNDEFINED,
                none_i,
                BU::INDIRECT_BUFFER,
            ),
            // ALL_TRANSFER rather than COPY/CLEAR: validation 1.3.239 models fills and clears as
            // copies, and a CLEAR-only scope is reported as a hazard.
            Access::TransferSrc => row(
                S::ALL_TRANSFER,
                A::TRANSFER_READ,
                A::NONE,
                L::TRANSFER_SRC_OPTIMAL,
                IU::TRANSFER_SRC,
                BU::TRANSFER_SRC,
            ),
            Access::TransferDst => row(
                S::ALL_TRANSFER,
                A::NONE,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                IU::TRANSFER_DST,
                BU::TRANSFER_DST,
            ),
            Access::HostRead => row(S::HOST, A::HOST_READ, A::NONE, L::GENERAL, none_i, none_u),
            Access::HostWrite => row(S::HOST, A::NONE, A::HOST_WRITE, L::GENERAL, none_i, none_u),
            // The presentation engine's reads are ordered by the semaphore, not by a stage.
            Access::Present => row(
                S::NONE,
                A::NONE,
                A::NONE,
                L::PRESENT_SRC_KHR,
                IU::COLOR_ATTACHMENT,
                none_u,
            ),
        }
    }

    /// Whether the access writes.
    pub const fn is_write(self) -> bool {
        !self.info().write.is_empty()
    }

    /// Whether the access is meaningful for an image.
    pub const fn for_image(self) -> bool {
        !matches!(
            self,
            Access::UniformRead
                | Access::VertexBuffer
                | Access::IndexBuffer
                | Access::IndirectBuffer
                | Access::VertexStorageRead
        )
    }

    /// Whether the access is meaningful for a buffer.
    pub const fn for_buffer(self) -> bool {
        !matches!(
            self,
            Access::ColorAttachmentWrite
                | Access::ColorAttachmentReadWrite
                | Access::DepthAttachmentWrite
                | Access::DepthAttachmentRead
                | Access::DepthAttachmentResolved
                | Access::DepthResolveWrite
                | Access::Present
        )
    }
}

/// One planned barrier between two accesses of a resource, in synchronization2 terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Barrier {
    /// Stages that must finish first.
    pub src_stage: vk::PipelineStageFlags2,
    /// Writes made available.
    pub src_access: vk::AccessFlags2,
    /// Stages that wait.
    pub dst_stage: vk::PipelineStageFlags2,
    /// Accesses made visible.
    pub dst_access: vk::AccessFlags2,
    /// Layout before (images only).
    pub old_layout: vk::ImageLayout,
    /// Layout after (images only).
    pub new_layout: vk::ImageLayout,
}

/// What is known about a resource's last accesses, as needed to order the next one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncState {
    /// Current image layout (`UNDEFINED` for buffers and for discarded contents).
    pub layout: vk::ImageLayout,
    /// Stages of the last write (or layout transition).
    pub write_stage: vk::PipelineStageFlags2,
    /// Access bits of the last write, still to be made available.
    pub write_access: vk::AccessFlags2,
    /// Stages that read since the last write (a later write must wait for them).
    pub read_stage: vk::PipelineStageFlags2,
    /// Stages the last write has been made visible to, with the access bits.
    pub visible_stage: vk::PipelineStageFlags2,
    /// Access bits the last write has been made visible to.
    pub visible_access: vk::AccessFlags2,
}

impl Default for SyncState {
    fn default() -> Self {
        Self::UNDEFINED
    }
}

impl SyncState {
    /// Never accessed.
    pub const UNDEFINED: SyncState = SyncState {
        layout: vk::ImageLayout::UNDEFINED,
        write_stage: S::NONE,
        write_access: A::NONE,
        read_stage: S::NONE,
        visible_stage: S::NONE,
        visible_access: A::NONE,
    };

    /// An image whose contents are not needed and whose previous use is ordered by a semaphore
    /// the frame's submission waits for at `wait_stage` (a swapchain image just acquired). The
    /// first barrier then waits at `wait_stage`, which chains it to that semaphore wait (a barrier
    /// from `NONE` would not), and transitions from `UNDEFINED`.
    pub const fn after_semaphore(wait_stage: vk::PipelineStageFlags2) -> SyncState {
        SyncState {
            layout: vk::ImageLayout::UNDEFINED,
            write_stage: wait_stage,
            write_access: A::NONE,
            read_stage: wait_stage,
            visible_stage: S::NONE,
            visible_access: A::NONE,
        }
    }

    /// The state right after `access` completed (for imports whose history the caller knows).
    pub fn after(access: Access, is_image: bool) -> SyncState {
        let mut s = SyncState::UNDEFINED;
        let _ = s.transition(access, is_image, false);
        s
    }

    /// Forgets the contents (next access starts from `UNDEFINED`) but keeps the stages to wait for.
    pub fn discard(&mut self) {
        self.layout = vk::ImageLayout::UNDEFINED;
    }

    /// Returns the barrier needed before `next`, if any, and updates the state to after `next`.
    ///
    /// `discard` says the previous contents are not needed (a clear or a fresh image): the layout
    /// transition then starts from `UNDEFINED`.
    pub fn transition(&mut self, next: Access, is_image: bool, discard: bool) -> Option<Barrier> {
        let info = next.info();
        let new_layout = if is_image {
            info.layout
        } else {
            vk::ImageLayout::UNDEFINED
        };
        let old_layout = if discard && is_image {
            vk::ImageLayout::UNDEFINED
        } else {
            self.layout
        };
        let layout_change = is_image && new_layout != self.layout;
        let all_access = info.read | info.write;

        let barrier = if !info.write.is_empty() || layout_change {
            // Write (or transition, which is a write): wait for the last write and every read since.
            let src_stage = self.write_stage | self.read_stage;
            if src_stage.is_empty() && !layout_change {
                None
            } else {
                Some(Barrier {
                    src_stage: if src_stage.is_empty() { S::NONE } else { src_stage },
                    src_access: self.write_access,
                    dst_stage: info.stage,
                    dst_access: all_access,
                    old_layout,
                    new_layout,
                })
            }
        } else {
            // Read in the current layout: only needs the last write made visible to this stage.
            let covered = self.visible_stage.contains(info.stage) && self.visible_access.contains(info.read);
            if self.write_stage.is_empty() || covered {
                None
            } else {
                Some(Barrier {
                    src_stage: self.write_stage,
                    src_access: self.write_access,
                    dst_stage: info.stage,
                    dst_access: all_access,
                    old_layout: self.layout,
                    new_layout: self.layout,
                })
            }
        };

        if !info.write.is_empty() || layout_change {
            self.layout = new_layout;
            self.write_stage = info.stage;
            self.write_access = info.write;
            self.read_stage = if info.read.is_empty() { S::NONE } else { info.stage };
            self.visible_stage = info.stage;
            self.visible_access = all_access;
        } else {
            self.read_stage |= info.stage;
            if barrier.is_some() {
                self.visible_stage |= info.stage;
                self.visible_access |= info.read;
            }
        }
        barrier
    }
}

/// Image aspect for a format: depth, stencil, both, or colour.
pub fn aspect_of(format: vk::Format) -> vk::ImageAspectFlags {
    match format {
        vk::Format::D16_UNORM | vk::Format::D32_SFLOAT | vk::Format::X8_D24_UNORM_PACK32 => {
            vk::ImageAspectFlags::DEPTH
        }
        vk::Format::S8_UINT => vk::ImageAspectFlags::STENCIL,
        vk::Format::D16_UNORM_S8_UINT | vk::Format::D24_UNORM_S8_UINT | vk::Format::D32_SFLOAT_S8_UINT => {
            vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL
        }
        _ => vk::ImageAspectFlags::COLOR,
    }
}

/// Whether a format is a depth and/or stencil format.
pub fn is_depth_format(format: vk::Format) -> bool {
    aspect_of(format) != vk::ImageAspectFlags::COLOR
}
