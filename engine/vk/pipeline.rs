//! Graphics pipelines for dynamic rendering and compute pipelines, each with its own layout:
//! set 0 is a push-descriptor set, plus one push-constant range. Created through the context's
//! pipeline cache, which is loaded from and saved to disk.

use std::sync::Arc;

use ash::vk;

use super::device::DeviceInfo;
use super::{Retired, Shared};
use crate::error::{Error, Result, VkResultExt};
use crate::shaders::ShaderModule;

/// Kind of a descriptor binding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BindingKind {
    /// Uniform buffer.
    UniformBuffer,
    /// Storage buffer.
    StorageBuffer,
    /// Combined image sampler.
    Texture,
    /// Storage image.
    StorageImage,
}

/// One binding of set 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Binding {
    /// Binding index.
    pub binding: u32,
    /// Kind.
    pub kind: BindingKind,
    /// Stages that see it.
    pub stages: vk::ShaderStageFlags,
}

/// The set-0 bindings `modules` declare (their reflected interfaces), each visible to the stages
/// of the modules that declare it: a pipeline layout from the shaders themselves, not from a
/// binding list kept by hand. Errors name a binding kind the engine does not bind.
pub fn reflected_bindings(modules: &[(&ShaderModule, vk::ShaderStageFlags)]) -> Result<Vec<Binding>> {
    use crate::shaders::DescriptorKind;
    let mut out: Vec<Binding> = Vec::new();
    for (m, stage) in modules {
        for b in m.bindings.iter().filter(|b| b.set == 0) {
            let kind = match b.kind {
                DescriptorKind::UniformBuffer => BindingKind::UniformBuffer,
                DescriptorKind::StorageBuffer => BindingKind::StorageBuffer,
                DescriptorKind::CombinedImageSampler => BindingKind::Texture,
                DescriptorKind::StorageImage => BindingKind::StorageImage,
                other => {
                    return Err(Error::Unsupported(format!(
                        "{}: binding `{}` is a {other:?}, which push descriptors here do not bind",
                        m.name, b.name
                    )))
                }
            };
            match out.iter_mut().find(|o| o.binding == b.binding) {
                Some(o) if o.kind == kind => o.stages |= *stage,
                Some(_) => {
                    return Err(Error::Invalid(format!(
                        "{}: binding {} (`{}`) has another kind in another stage",
                        m.name, b.binding, b.name
                    )))
                }
                None => out.push(Binding {
                    binding: b.binding,
                    kind,
                    stages: *stage,
                }),
            }
        }
    }
    out.sort_by_key(|b| b.binding);
    Ok(out)
}

/// One vertex attribute of binding 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VertexAttribute {
    /// Shader location.
    pub location: u32,
    /// Format.
    pub format: vk::Format,
    /// Byte offset in the vertex.
    pub offset: u32,
}

/// Blend state of one colour attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Blend {
    /// Overwrite.
    Off,
    /// Premultiplied-style `src * a + dst * (1 - a)`.
    Alpha,
    /// `dst + src * constant` (weights via blend constants).
    AddConstant,
    /// `dst * constant` (the source is ignored).
    MultiplyConstant,
    /// Nothing written (an empty colour write mask): a depth-only draw into a rendering that
    /// has this colour attachment.
    NoWrite,
}

/// Description of a graphics pipeline.
#[derive(Debug, Clone)]
pub struct GraphicsPipelineDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Vertex shader.
    pub vertex: &'a ShaderModule,
    /// Fragment shader (None: depth only).
    pub fragment: Option<&'a ShaderModule>,
    /// Vertex stride of binding 0 (0: no vertex input).
    pub vertex_stride: u32,
    /// Attributes of binding 0 (the vertex layout); the pipeline binds those the vertex stage
    /// consumes (`ShaderModule::input_locations`).
    pub attributes: &'a [VertexAttribute],
    /// Colour attachment formats.
    pub color_formats: &'a [vk::Format],
    /// Blend per colour attachment (missing entries: off).
    pub blend: &'a [Blend],
    /// Depth attachment format, if any.
    pub depth_format: Option<vk::Format>,
    /// Depth test.
    pub depth_test: bool,
    /// Depth write.
    pub depth_write: bool,
    /// Depth compare op.
    pub depth_compare: vk::CompareOp,
    /// Depth bias set per draw with `Cmd::set_depth_bias`.
    pub dynamic_depth_bias: bool,
    /// Depth clamp (when the device has it).
    pub depth_clamp: bool,
    /// Cull mode.
    pub cull: vk::CullModeFlags,
    /// Cull mode and front face set per draw (`Cmd::set_cull_mode`, `Cmd::set_front_face`).
    pub dynamic_cull: bool,
    /// Which winding is front-facing.
    pub front_face: vk::FrontFace,
    /// Multiview mask (0: off).
    pub view_mask: u32,
    /// Push-constant bytes (≤ 128 is portable).
    pub push_constant_size: u32,
    /// Set-0 bindings (push descriptors).
    pub bindings: &'a [Binding],
    /// Fragment-shader specialization constants: `constant_id = i` gets `fragment_constants[i]`.
    pub fragment_constants: &'a [u32],
    /// More fragment-shader specialization constants as `(constant_id, value)` pairs, e.g. from
    /// [`ShaderModule::specialization`] (by name, through the reflected ids). An id must not also
    /// be set through `fragment_constants`.
    pub fragment_specialization: &'a [(u32, u32)],
    /// Vertex-shader specialization constants as `(constant_id, value)` pairs.
    pub vertex_specialization: &'a [(u32, u32)],
    /// Samples per pixel of the attachments, alpha to coverage and per-sample shading.
    pub multisample: Multisample,
}

/// A pipeline's multisample state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Multisample {
    /// Samples per pixel of the attachments it draws into (1: single-sampled).
    ///
    /// Default: `1`.
    pub samples: u32,
    /// The fragment's alpha sets its coverage (more of the pixel's samples as alpha grows).
    ///
    /// Default: `false`.
    pub alpha_to_coverage: bool,
    /// The fragment shader runs once per covered sample instead of once per pixel (needs the
    /// `sampleRateShading` feature; ignored without it).
    ///
    /// Default: `false`.
    pub sample_shading: bool,
}

impl Default for Multisample {
    fn default() -> Self {
        Self {
            samples: 1,
            alpha_to_coverage: false,
            sample_shading: false,
        }
    }
}

impl<'a> GraphicsPipelineDesc<'a> {
    /// Defaults: depth test less, depth write, back-face culling, CCW front faces, no blending.
    pub fn new(name: &'a str, vertex: &'a ShaderModule, fragment: Option<&'a ShaderModule>) -> Self {
        Self {
            name,
            vertex,
            fragment,
            vertex_stride: 0,
            attributes: &[],
            color_formats: &[],
            blend: &[],
            depth_format: None,
            depth_test: true,
            depth_write: true,
            depth_compare: vk::CompareOp::LESS,
            dynamic_depth_bias: false,
            depth_clamp: false,
            cull: vk::CullModeFlags::BACK,
            dynamic_cull: false,
            front_face: vk::FrontFace::COUNTER_CLOCKWISE,
            view_mask: 0,
            push_constant_size: 0,
            bindings: &[],
            fragment_constants: &[],
            fragment_specialization: &[],
            vertex_specialization: &[],
            multisample: Multisample::default(),
        }
    }
}

/// Description of a compute pipeline.
#[derive(Debug, Clone)]
pub struct ComputePipelineDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Compute shader.
    pub shader: &'a ShaderModule,
    /// Push-constant bytes.
    pub push_constant_size: u32,
    /// Set-0 bindings.
    pub bindings: &'a [Binding],
}

/// A pipeline with its layout and push-descriptor set layout.
pub struct Pipeline {
    shared: Arc<Shared>,
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    set_layout: vk::DescriptorSetLayout,
    pub(crate) bind_point: vk::PipelineBindPoint,
    pub(crate) push_size: u32,
    pub(crate) push_stages: vk::ShaderStageFlags,
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        self.shared
            .retire(Retired::Pipeline(self.raw, self.layout, self.set_layout));
    }
}

/// Header check for on-disk pipeline cache data (the fields of `VkPipelineCacheHeaderVersionOne`).
pub fn cache_header_matches(data: &[u8], info: &DeviceInfo) -> bool {
    if data.len() < 32 {
        return false;
    }
    let u32_at = |o: usize| u32::from_le_bytes([data[o], data[o + 1], data[o + 2], data[o + 3]]);
    u32_at(0) as usize <= data.len()
        && u32_at(4) == vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32
        && u32_at(8) == info.vendor_id
        && u32_at(12) == info.device_id
        && data[16..32] == info.pipeline_cache_uuid
}

impl Shared {
    fn module(&self, m: &ShaderModule) -> Result<vk::ShaderModule> {
        let code = ash::util::read_spv(&mut std::io::Cursor::new(m.spirv))
            .map_err(|e| Error::Invalid(format!("shader {}: bad SPIR-V: {e}", m.name)))?;
        let info = vk::ShaderModuleCreateInfo::default().code(&code);
        // SAFETY: the code is SPIR-V produced by the build (read_spv checked size and magic).
        let raw = unsafe { self.device.create_shader_module(&info, None) }.vk("vkCreateShaderModule")?;
        self.name(raw, m.name);
        Ok(raw)
    }

    fn layout(
        &self,
        name: &str,
        bindings: &[Binding],
        push: u32,
        push_stages: vk::ShaderStageFlags,
    ) -> Result<(vk::DescriptorSetLayout, vk::PipelineLayout)> {
        if push > self.info.limits.max_push_constants_size {
            return Err(Error::Unsupported(format!(
                "pipeline `{name}`: {push} push-constant bytes, device allows {}",
                self.info.limits.max_push_constants_size
            )));
        }
        let b: Vec<_> = bindings
            .iter()
            .map(|b| {
                let ty = match b.kind {
                    BindingKind::UniformBuffer => vk::DescriptorType::UNIFORM_BUFFER,
                    BindingKind::StorageBuffer => vk::DescriptorType::STORAGE_BUFFER,
                    BindingKind::Texture => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                    BindingKind::StorageImage => vk::DescriptorType::STORAGE_IMAGE,
                };
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(ty)
                    .descriptor_count(1)
                    .stage_flags(b.stages)
            })
            .collect();
        let set_info = vk::DescriptorSetLayoutCreateInfo::default()
            .flags(vk::DescriptorSetLayoutCreateFlags::PUSH_DESCRIPTOR_KHR)
            .bindings(&b);
        // SAFETY: valid create info; VK_KHR_push_descriptor is enabled.
        let set = unsafe { self.device.create_descriptor_set_layout(&set_info, None) }
            .vk("vkCreateDescriptorSetLayout")?;
        self.name(set, &format!("{name} set 0"));
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(push_stages)
            .offset(0)
            .size(push)];
        let sets = [set];
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&sets)
            .push_constant_ranges(if push > 0 { &ranges } else { &[] });
        // SAFETY: valid create info.
        match unsafe { self.device.create_pipeline_layout(&info, None) } {
            Ok(l) => {
                self.name(l, &format!("{name} layout"));
                Ok((set, l))
            }
            Err(e) => {
                // SAFETY: just created, unused.
                unsafe { self.device.destroy_descriptor_set_layout(set, None) };
                Err(Error::vk("vkCreatePipelineLayout", e))
            }
        }
    }
}

impl super::Context {
    /// Creates a graphics pipeline for dynamic rendering. Viewport and scissor are dynamic.
    pub fn create_graphics_pipeline(&self, d: &GraphicsPipelineDesc) -> Result<Pipeline> {
        let s = &self.shared;
        // Positional constants first (ids 0..n), then the pairs; the data holds the values, 4
        // bytes each, in the same order.
        let spec_ids: Vec<u32> = (0..d.fragment_constants.len() as u32)
            .chain(d.fragment_specialization.iter().map(|&(id, _)| id))
            .collect();
        let vs_ids: Vec<u32> = d.vertex_specialization.iter().map(|&(id, _)| id).collect();
        for (stage, ids) in [("vertex", &vs_ids), ("fragment", &spec_ids)] {
            if let Some(id) = ids
                .iter()
                .enumerate()
                .find_map(|(i, id)| ids[..i].contains(id).then_some(id))
            {
                return Err(Error::Invalid(format!(
                    "pipeline `{}`: {stage} specialization constant {id} set twice",
                    d.name
                )));
            }
        }
        let push_stages = vk::ShaderStageFlags::VERTEX
            | if d.fragment.is_some() {
                vk::ShaderStageFlags::FRAGMENT
            } else {
                vk::ShaderStageFlags::empty()
            };
        let (set_layout, layout) = s.layout(d.name, d.bindings, d.push_constant_size, push_stages)?;
        let retire_layout =
            |s: &Shared| s.retire(Retired::Pipeline(vk::Pipeline::null(), layout, set_layout));
        let vs = match s.module(d.vertex) {
            Ok(m) => m,
            Err(e) => {
                retire_layout(s);
                return Err(e);
            }
        };
        let fs = match d.fragment.map(|f| s.module(f)).transpose() {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: unused module.
                unsafe { s.device.destroy_shader_module(vs, None) };
                retire_layout(s);
                return Err(e);
            }
        };
        let (vs_entries, vs_data) = spec_block(&vs_ids, d.vertex_specialization.iter().map(|&(_, v)| v));
        let vs_spec = vk::SpecializationInfo::default()
            .map_entries(&vs_entries)
            .data(&vs_data);
        let mut vs_stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vs)
            .name(c"main");
        if !vs_entries.is_empty() {
            vs_stage = vs_stage.specialization_info(&vs_spec);
        }
        let mut stages = vec![vs_stage];
        let (entries, data) = spec_block(
            &spec_ids,
            d.fragment_constants
                .iter()
                .chain(d.fragment_specialization.iter().map(|(_, v)| v))
                .copied(),
        );
        let spec = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(&data);
        if let Some(fs) = fs {
            let mut stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fs)
                .name(c"main");
            if !entries.is_empty() {
                stage = stage.specialization_info(&spec);
            }
            stages.push(stage);
        }
        let vb = [vk::VertexInputBindingDescription {
            binding: 0,
            stride: d.vertex_stride,
            input_rate: vk::VertexInputRate::VERTEX,
        }];
        // Only the attributes the vertex stage consumes (reflected): a variant that reads fewer
        // (an untextured interface, a depth-only pass) shares the vertex layout, and the
        // validation layer warns about attributes a shader leaves unread.
        let attrs: Vec<_> = d
            .attributes
            .iter()
            .filter(|a| d.vertex.input_locations.contains(&a.location))
            .map(|a| vk::VertexInputAttributeDescription {
                location: a.location,
                binding: 0,
                format: a.format,
                offset: a.offset,
            })
            .collect();
        let vertex_input = if d.vertex_stride > 0 {
            vk::PipelineVertexInputStateCreateInfo::default()
                .vertex_binding_descriptions(&vb)
                .vertex_attribute_descriptions(&attrs)
        } else {
            vk::PipelineVertexInputStateCreateInfo::default()
        };
        let ia = vk::PipelineInputAssemblyStateCreateInfo::default()
            .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let vp = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(d.cull)
            .front_face(d.front_face)
            .depth_clamp_enable(d.depth_clamp && s.info.features.depth_clamp)
            .depth_bias_enable(d.dynamic_depth_bias)
            .line_width(1.0);
        let m = d.multisample;
        let per_sample = m.sample_shading && m.samples > 1 && s.info.features.sample_rate_shading;
        let ms = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::from_raw(m.samples.max(1)))
            .alpha_to_coverage_enable(m.alpha_to_coverage && m.samples > 1)
            .sample_shading_enable(per_sample)
            .min_sample_shading(if per_sample { 1.0 } else { 0.0 });
        let ds = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(d.depth_test && d.depth_format.is_some())
            .depth_write_enable(d.depth_write && d.depth_format.is_some())
            .depth_compare_op(d.depth_compare);
        let blends: Vec<_> = (0..d.color_formats.len())
            .map(|i| {
                let b = vk::PipelineColorBlendAttachmentState::default()
                    .color_write_mask(vk::ColorComponentFlags::RGBA);
                match d.blend.get(i).copied().unwrap_or(Blend::Off) {
                    Blend::Off => b,
                    Blend::NoWrite => b.color_write_mask(vk::ColorComponentFlags::empty()),
                    Blend::Alpha => b
                        .blend_enable(true)
                        .src_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
                        .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
                        .color_blend_op(vk::BlendOp::ADD)
                        .src_alpha_blend_factor(vk::BlendFactor::ONE)
                        .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
                        .alpha_blend_op(vk::BlendOp::ADD),
                    Blend::AddConstant => b
                        .blend_enable(true)
                        .src_color_blend_factor(vk::BlendFactor::CONSTANT_COLOR)
                        .dst_color_blend_factor(vk::BlendFactor::ONE)
                        .color_blend_op(vk::BlendOp::ADD)
                        .src_alpha_blend_factor(vk::BlendFactor::CONSTANT_ALPHA)
                        .dst_alpha_blend_factor(vk::BlendFactor::ONE)
                        .alpha_blend_op(vk::BlendOp::ADD),
                    Blend::MultiplyConstant => b
                        .blend_enable(true)
                        .src_color_blend_factor(vk::BlendFactor::ZERO)
                        .dst_color_blend_factor(vk::BlendFactor::CONSTANT_COLOR)
                        .color_blend_op(vk::BlendOp::ADD)
                        .src_alpha_blend_factor(vk::BlendFactor::ZERO)
                        .dst_alpha_blend_factor(vk::BlendFactor::CONSTANT_ALPHA)
                        .alpha_blend_op(vk::BlendOp::ADD),
                }
            })
            .collect();
        let cb = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blends);
        let mut dynamic = vec![vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        if d.dynamic_depth_bias {
            dynamic.push(vk::DynamicState::DEPTH_BIAS);
        }
        if d.dynamic_cull {
            dynamic.push(vk::DynamicState::CULL_MODE);
            dynamic.push(vk::DynamicState::FRONT_FACE);
        }
        if d.blend.contains(&Blend::AddConstant) || d.blend.contains(&Blend::MultiplyConstant) {
            dynamic.push(vk::DynamicState::BLEND_CONSTANTS);
        }
        let dyn_state = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic);
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .view_mask(d.view_mask)
            .color_attachment_formats(d.color_formats)
            .depth_attachment_format(d.depth_format.unwrap_or(vk::Format::UNDEFINED));
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&ia)
            .viewport_state(&vp)
            .rasterization_state(&raster)
            .multisample_state(&ms)
            .depth_stencil_state(&ds)
            .color_blend_state(&cb)
            .dynamic_state(&dyn_state)
            .layout(layout)
            .push_next(&mut rendering);
        // SAFETY: every pointer refers to locals alive across the call; modules and layout are live.
        let result = unsafe {
            s.device
                .create_graphics_pipelines(s.pipeline_cache, &[info], None)
        };
        // SAFETY: modules are no longer needed once the pipeline exists (or failed).
        unsafe {
            s.device.destroy_shader_module(vs, None);
            if let Some(fs) = fs {
                s.device.destroy_shader_module(fs, None);
            }
        }
        let raw = match result {
            Ok(p) => p[0],
            Err((_, e)) => {
                retire_layout(s);
                return Err(Error::vk("vkCreateGraphicsPipelines", e));
            }
        };
        s.name(raw, d.name);
        Ok(Pipeline {
            shared: s.clone(),
            raw,
            layout,
            set_layout,
            bind_point: vk::PipelineBindPoint::GRAPHICS,
            push_size: d.push_constant_size,
            push_stages,
        })
    }

    /// Creates a compute pipeline.
    pub fn create_compute_pipeline(&self, d: &ComputePipelineDesc) -> Result<Pipeline> {
        let s = &self.shared;
        let push_stages = vk::ShaderStageFlags::COMPUTE;
        let (set_layout, layout) = s.layout(d.name, d.bindings, d.push_constant_size, push_stages)?;
        let module = match s.module(d.shader) {
            Ok(m) => m,
            Err(e) => {
                s.retire(Retired::Pipeline(vk::Pipeline::null(), layout, set_layout));
                return Err(e);
            }
        };
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main");
        let info = vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(layout);
        // SAFETY: valid create info; module and layout are live.
        let result = unsafe { s.device.create_compute_pipelines(s.pipeline_cache, &[info], None) };
        // SAFETY: no longer needed.
        unsafe { s.device.destroy_shader_module(module, None) };
        let raw = match result {
            Ok(p) => p[0],
            Err((_, e)) => {
                s.retire(Retired::Pipeline(vk::Pipeline::null(), layout, set_layout));
                return Err(Error::vk("vkCreateComputePipelines", e));
            }
        };
        s.name(raw, d.name);
        Ok(Pipeline {
            shared: s.clone(),
            raw,
            layout,
            set_layout,
            bind_point: vk::PipelineBindPoint::COMPUTE,
            push_size: d.push_constant_size,
            push_stages,
        })
    }
}

/// Map entries for 4-byte specialization constants `ids` and their `values`, packed in that order.
fn spec_block(ids: &[u32], values: impl Iterator<Item = u32>) -> (Vec<vk::SpecializationMapEntry>, Vec<u8>) {
    let entries = ids
        .iter()
        .enumerate()
        .map(|(i, &id)| vk::SpecializationMapEntry {
            constant_id: id,
            offset: i as u32 * 4,
            size: 4,
        })
        .collect();
    (entries, values.flat_map(u32::to_le_bytes).collect())
}
