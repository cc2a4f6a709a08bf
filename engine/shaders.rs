//! The SPIR-V modules compiled from `shaders/` by `build.rs`, one constant per module (and per
//! declared variant), each with its interface reflected from the SPIR-V: descriptor bindings, the
//! push-constant block, specialisation constants, and the byte layout of every struct reached
//! from a uniform, storage or push-constant block.
//!
//! The Rust mirrors of those structs are checked against the layouts when the crate compiles (a
//! mismatch is a build error naming the block and member), and the constants GLSL and Rust share
//! are defined once, in `shaders/include/config.glsl`, and generated into [`config`].
//!
//! The lookups are `const fn`, so they can run in constant assertions:
//!
//! ```
//! use texmap::shaders;
//! const FILTER: Option<u32> = shaders::FORWARD_FRAG.spec_id("FILTER");
//! assert_eq!(FILTER, Some(3));
//! let lights = shaders::struct_layout("FrameUniforms").unwrap().member("lights").unwrap();
//! assert_eq!(lights.array.unwrap().count as usize, shaders::config::MAX_LIGHTS);
//! ```
#![forbid(unsafe_code)]

use crate::error::{Error, Result};

pub mod runtime;

/// Kind of a descriptor binding, as the shader declares it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DescriptorKind {
    /// `uniform Block { ... }`.
    UniformBuffer,
    /// `buffer Block { ... }`.
    StorageBuffer,
    /// `sampler2D`, `samplerCube`, `sampler2DShadow`, ...
    CombinedImageSampler,
    /// `texture2D`, ... (no sampler).
    SampledImage,
    /// `image2D`, ...
    StorageImage,
    /// `sampler`.
    Sampler,
    /// `textureBuffer`.
    UniformTexelBuffer,
    /// `imageBuffer`.
    StorageTexelBuffer,
    /// `subpassInput`.
    InputAttachment,
    /// `accelerationStructureEXT`.
    AccelerationStructure,
}

/// One descriptor binding of a module.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReflectedBinding {
    /// Descriptor set.
    pub set: u32,
    /// Binding index.
    pub binding: u32,
    /// Kind.
    pub kind: DescriptorKind,
    /// Descriptors: 1 for a single one, the array length for an array, 0 for a runtime array.
    pub count: u32,
    /// The variable's name (`base_tex`), or the block's name when the instance is anonymous
    /// (`Frame` for `uniform Frame { FrameUniforms u; };`).
    pub name: &'static str,
    /// The block's type name for buffers (`Frame`, `Materials`), empty otherwise.
    pub type_name: &'static str,
}

/// Scalar type of a specialisation constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpecType {
    /// `bool` (set as a `u32`, 0 or 1).
    Bool,
    /// Signed integer of `bits`.
    Int {
        /// Width.
        bits: u32,
    },
    /// Unsigned integer of `bits`.
    Uint {
        /// Width.
        bits: u32,
    },
    /// Floating point of `bits`.
    Float {
        /// Width.
        bits: u32,
    },
}

/// One specialisation constant (`layout(constant_id = ID) const TYPE NAME = DEFAULT;`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReflectedSpecConstant {
    /// GLSL name.
    pub name: &'static str,
    /// The `constant_id`.
    pub id: u32,
    /// Type.
    pub ty: SpecType,
    /// The default value's first 32-bit word (its bits: an `int` of -1 is `0xffffffff`).
    pub default: u32,
}

/// Element count and stride of an array member.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReflectedArray {
    /// Elements (0: runtime-sized).
    pub count: u32,
    /// Bytes from one element to the next (the `ArrayStride` decoration).
    pub stride: u32,
}

/// One member of a struct with explicit layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReflectedMember {
    /// GLSL member name.
    pub name: &'static str,
    /// Byte offset in the struct.
    pub offset: u32,
    /// Bytes it spans: an array count × stride (runtime arrays 0), a matrix columns × stride.
    pub size: u32,
    /// GLSL spelling of its type (`mat4`, `uvec4`, `Light[8]`, `Material[]`).
    pub ty: &'static str,
    /// The outermost array dimension, for arrays.
    pub array: Option<ReflectedArray>,
    /// Struct type of the member or of its array elements (`Light` for `lights`).
    pub struct_name: Option<&'static str>,
}

/// A struct with explicit layout: a block (`Push`, `Frame`) or a struct inside one
/// (`FrameUniforms`, `Light`), laid out as that block's rules (std140, std430) place it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReflectedStruct {
    /// GLSL type name.
    pub name: &'static str,
    /// Maximum over the members of offset + size: the bytes a block needs, not rounded up to the
    /// struct's alignment (a runtime array adds nothing).
    pub size: u32,
    /// Members in declaration order.
    pub members: &'static [ReflectedMember],
}

impl ReflectedStruct {
    /// The member called `name`.
    pub const fn member(&self, name: &str) -> Option<&'static ReflectedMember> {
        let members = self.members;
        let mut i = 0;
        while i < members.len() {
            if str_eq(members[i].name, name) {
                return Some(&members[i]);
            }
            i += 1;
        }
        None
    }
}

/// One compiled shader module.
#[derive(Debug, Clone, Copy)]
pub struct ShaderModule {
    /// Module name: `<file stem>_<stage>[_<variant>]`.
    pub name: &'static str,
    /// Source file, relative to the package root.
    pub source: &'static str,
    /// SPIR-V words as bytes (1-byte aligned; load with `ash::util::read_spv`).
    pub spirv: &'static [u8],
    /// Descriptor bindings the source declares, by set and binding (the optimiser may drop
    /// unused ones from `spirv`; a pipeline layout may still declare them).
    pub bindings: &'static [ReflectedBinding],
    /// Type name of the push-constant block, if there is one.
    pub push_constant_block: Option<&'static str>,
    /// Bytes of the push-constant block (its last member's offset + size; 0 without one).
    pub push_constant_size: u32,
    /// Specialisation constants by id.
    pub spec_constants: &'static [ReflectedSpecConstant],
    /// Layouts of the structs reached from the module's blocks, blocks included.
    pub structs: &'static [ReflectedStruct],
    /// Locations of the stage's user-defined inputs, ascending (a vertex stage: the attributes
    /// it consumes; pipelines bind only those, `vk::GraphicsPipelineDesc::attributes`).
    pub input_locations: &'static [u32],
    /// The variant's name (`shadow_textured`; empty for a file's plain module).
    pub variant: &'static str,
    /// The macros the variant defines (`SHADOWS`, `TEXTURED`; none for the plain module).
    pub defines: &'static [&'static str],
}

impl ShaderModule {
    /// The `constant_id` of the specialisation constant called `name`.
    pub const fn spec_id(&self, name: &str) -> Option<u32> {
        let spec = self.spec_constants;
        let mut i = 0;
        while i < spec.len() {
            if str_eq(spec[i].name, name) {
                return Some(spec[i].id);
            }
            i += 1;
        }
        None
    }

    /// The binding whose variable name, or block type name, is `name`.
    pub const fn binding(&self, name: &str) -> Option<&'static ReflectedBinding> {
        let bindings = self.bindings;
        let mut i = 0;
        while i < bindings.len() {
            if str_eq(bindings[i].name, name) || str_eq(bindings[i].type_name, name) {
                return Some(&bindings[i]);
            }
            i += 1;
        }
        None
    }

    /// The layout of the struct called `name` in this module.
    pub const fn struct_layout(&self, name: &str) -> Option<&'static ReflectedStruct> {
        find_struct(self.structs, name)
    }

    /// `(constant_id, value)` pairs for specialisation constants given by name, in the order
    /// given (for `GraphicsPipelineDesc::fragment_specialization`). A name the module does not
    /// declare is an error naming the module, rather than a constant silently left at its default.
    pub fn specialization<'n>(
        &self,
        values: impl IntoIterator<Item = (&'n str, u32)>,
    ) -> Result<Vec<(u32, u32)>> {
        values
            .into_iter()
            .map(|(name, value)| match self.spec_id(name) {
                Some(id) => Ok((id, value)),
                None => Err(Error::Invalid(format!(
                    "shader {} ({}): no specialisation constant `{name}`",
                    self.name, self.source
                ))),
            })
            .collect()
    }
}

/// The struct called `name` in [`STRUCTS`] (the layouts every module agrees on).
pub const fn struct_layout(name: &str) -> Option<&'static ReflectedStruct> {
    find_struct(STRUCTS, name)
}

/// The struct called `name` in `structs` ([`STRUCTS`] or a module's [`ShaderModule::structs`]).
pub const fn find_struct(
    structs: &'static [ReflectedStruct],
    name: &str,
) -> Option<&'static ReflectedStruct> {
    let mut i = 0;
    while i < structs.len() {
        if str_eq(structs[i].name, name) {
            return Some(&structs[i]);
        }
        i += 1;
    }
    None
}

/// `a == b` in a `const fn` (`PartialEq` is not const yet).
/// The module of `variants` (a file's `<FILE>_<STAGE>_VARIANTS`) that defines exactly the
/// macros `defines`, in any order (`&[]`: the plain module). A pass's variant key maps its
/// fields to macro names and looks its module up here, in a constant so that a key with no
/// module fails the build.
pub const fn variant(
    variants: &'static [&'static ShaderModule],
    defines: &[&str],
) -> Option<&'static ShaderModule> {
    let mut i = 0;
    while i < variants.len() {
        let m = variants[i];
        if m.defines.len() == defines.len() {
            let mut all = true;
            let mut d = 0;
            while d < defines.len() {
                let mut found = false;
                let mut k = 0;
                while k < m.defines.len() {
                    found |= str_eq(m.defines[k], defines[d]);
                    k += 1;
                }
                all &= found;
                d += 1;
            }
            if all {
                return Some(m);
            }
        }
        i += 1;
    }
    None
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The constants of `shaders/include/config.glsl`, shared by GLSL and Rust: `MAX_*` counts as
/// `usize`, every other define (values the shaders compare against) as `u32`.
pub mod config {
    include!(concat!(env!("OUT_DIR"), "/config.rs"));
}

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_frag_interface() {
        let m = FORWARD_FRAG_SHADOW;
        assert_eq!(m.spec_id("NUM_DIRECTIONAL"), Some(0));
        assert_eq!(m.spec_id("VIEW"), Some(6));
        assert_eq!(m.spec_id("SHADOW_CUBE3"), Some(14));
        assert_eq!(m.spec_id("NO_SUCH"), None);
        assert_eq!(m.spec_id("MATERIAL_FEATURES"), Some(15));
        assert_eq!(m.spec_id("BAKED_LIGHTS"), Some(16));
        assert_eq!(m.spec_id("DISPLAY"), Some(17));
        assert_eq!(m.spec_id("SHADING"), Some(18));
        assert_eq!(m.spec_id("DRAW_VALUES_IN_VARYINGS"), Some(19));
        // The interface's array sizes (include/draw_values.glsl, the shadow coordinates).
        assert_eq!(m.spec_id("DRAW_VALUE_LIGHTS_READ"), Some(20));
        assert_eq!(m.spec_id("VERTEX_SHADOW_SLOTS_READ"), Some(21));
        assert_eq!(m.spec_id("DRAW_MATERIAL_VALUES_READ"), Some(22));
        assert_eq!(m.spec_id("SHADOW_CASCADES0"), Some(24));
        assert_eq!(m.spec_id("SHADOW_CASCADES3"), Some(27));
        assert_eq!(m.spec_constants.len(), 27);
        let s = m
            .spec_constants
            .iter()
            .find(|s| s.name == "SHADOW_LIGHT0")
            .unwrap();
        assert_eq!((s.ty, s.default), (SpecType::Int { bits: 32 }, u32::MAX));
        let frame = m.binding("Frame").unwrap();
        assert_eq!(
            (frame.set, frame.binding, frame.kind, frame.count),
            (0, 0, DescriptorKind::UniformBuffer, 1)
        );
        let mats = m.binding("Materials").unwrap();
        assert_eq!((mats.binding, mats.kind), (1, DescriptorKind::UniformBuffer));
        let base = m.binding("base_tex").unwrap();
        assert_eq!(
            (base.binding, base.kind),
            (2, DescriptorKind::CombinedImageSampler)
        );
        assert_eq!(m.binding("shadow_cube3").unwrap().binding, 17);
        assert_eq!(m.binding("light_map_tex").unwrap().binding, 22);
        assert_eq!(m.binding("clearcoat_normal_tex").unwrap().binding, 28);
        assert_eq!(m.binding("sheen_roughness_tex").unwrap().binding, 31);
        assert_eq!(m.bindings.len(), 28);
        // The largest lighting pipeline (every fragment-stage binding, and the instanced vertex
        // stage's transforms) fits one push-descriptor set: maxPushDescriptors is 32 on lavapipe
        // and on common desktop drivers.
        let mut all: Vec<u32> = FORWARD_FRAG_SHADOW_TEXTURED_IBL_COVERAGE
            .bindings
            .iter()
            .chain(FORWARD_VERT_INSTANCED_TEXTURED.bindings.iter())
            .map(|b| b.binding)
            .collect();
        all.sort_unstable();
        all.dedup();
        assert!(
            all.len() <= 32,
            "{} descriptors in the largest lighting pipeline",
            all.len()
        );
        // The variant without SHADOWS declares no shadow maps.
        assert!(FORWARD_FRAG.binding("shadow_cmp0").is_none());
        assert_eq!(m.push_constant_block, Some("Push"));
        assert_eq!(m.push_constant_size, 64 + 4 * 4);
        assert_eq!(
            m.specialization([("FILTER", 2), ("BIAS", 1)]).unwrap(),
            vec![(3, 2), (5, 1)]
        );
        assert!(m.specialization([("FILTR", 2)]).is_err());
    }

    #[test]
    fn vertex_inputs_are_reflected() {
        // Position, normal, colour; the textured interface adds both UV sets and the tangent.
        assert_eq!(FORWARD_VERT.input_locations, [0, 1, 5]);
        assert_eq!(FORWARD_VERT_TEXTURED.input_locations, [0, 1, 2, 3, 4, 5]);
        assert_eq!(FORWARD_VERT_CAPTURE_LAYERED.input_locations, [0, 1, 5]);
        // Depth only: position and the UV sets (alpha-tested casters).
        assert_eq!(SHADOW_VERT.input_locations, [0, 2, 3]);
        // Fragment inputs: the untextured interface has no texture coordinates or tangents, and
        // no shadow coordinates without shadows.
        assert_eq!(
            FORWARD_FRAG.input_locations,
            (0..2).chain(4..5).chain(10..26).collect::<Vec<_>>()
        );
        assert!(FORWARD_FRAG_SHADOW
            .input_locations
            .ends_with(&[26, 27, 28, 29, 30]));
        assert_eq!(
            FORWARD_FRAG_SHADOW_TEXTURED.input_locations,
            (0..31).collect::<Vec<_>>()
        );
        assert_eq!(FULLSCREEN_VERT.input_locations, [] as [u32; 0]);
    }

    #[test]
    fn interface_arrays_are_sized_by_paired_constants() {
        // The draw values' material vectors, their lights and the shadow coordinates are arrays
        // sized by specialisation constants (one light's and one slot's at least), reflected at
        // their defaults (`vertex_inputs_are_reflected`: 10..16 the seven material vectors,
        // 19..24 two lights, from `3 * (N > 0 ? N : 1)`, an OpSpecConstantOp chain the reflector
        // evaluates; 26..29 two slots).
        // Each count the fragment stages read has the vertex stage's writing counterpart, in
        // every variant, and the fragment stages declare the same names.
        for vs in [
            &FORWARD_VERT,
            &FORWARD_VERT_TEXTURED,
            &FORWARD_VERT_CAPTURE,
            &FORWARD_VERT_CAPTURE_TEXTURED,
            &FORWARD_VERT_CAPTURE_LAYERED,
            &FORWARD_VERT_CAPTURE_LAYERED_TEXTURED,
        ] {
            for name in [
                "DRAW_MATERIAL_VALUES_WRITTEN",
                "DRAW_VALUE_LIGHTS_WRITTEN",
                "VERTEX_SHADOW_SLOTS_WRITTEN",
            ] {
                assert!(vs.spec_id(name).is_some(), "{} lacks {name}", vs.name);
            }
        }
        for fs in [
            &FORWARD_FRAG,
            &FORWARD_FRAG_TEXTURED,
            &FORWARD_FRAG_SHADOW,
            &FORWARD_FRAG_SHADOW_TEXTURED,
            &MIRROR_FRAG,
        ] {
            for name in ["DRAW_MATERIAL_VALUES_READ", "DRAW_VALUE_LIGHTS_READ"] {
                assert!(fs.spec_id(name).is_some(), "{} lacks {name}", fs.name);
            }
        }
        assert!(FORWARD_FRAG_SHADOW.spec_id("VERTEX_SHADOW_SLOTS_READ").is_some());
        assert!(FORWARD_FRAG.spec_id("VERTEX_SHADOW_SLOTS_READ").is_none());
    }

    #[test]
    fn nested_layouts() {
        let frame = struct_layout("FrameUniforms").unwrap();
        let lights = frame.member("lights").unwrap();
        assert_eq!(lights.ty, "Light[8]");
        assert_eq!(lights.struct_name, Some("Light"));
        assert_eq!(lights.array, Some(ReflectedArray { count: 8, stride: 64 }));
        assert_eq!(lights.size, 8 * 64);
        let light = struct_layout("Light").unwrap();
        assert_eq!((light.size, light.member("color").unwrap().offset), (64, 16));
        let view_proj = frame.member("view_proj").unwrap();
        assert_eq!((view_proj.ty, view_proj.offset, view_proj.size), ("mat4", 0, 64));
        assert_eq!(frame.member("counts").unwrap().ty, "uvec4");
        let faces = SHADOW_LAYERED_VERT.struct_layout("ShadowFaces").unwrap();
        let faces = faces.member("layers").unwrap();
        assert_eq!(
            faces.array.unwrap().count as usize,
            config::MAX_CASCADES * config::MAX_SHADOWED
        );
        assert!(
            frame.member("point_faces").is_none(),
            "the shadow pass owns its faces"
        );
        // The draw's material: one struct, no array.
        let mats = struct_layout("Materials").unwrap();
        let m = mats.member("draw_material").unwrap();
        assert_eq!(
            (m.ty, m.size),
            ("Material", struct_layout("Material").unwrap().size)
        );
        assert!(m.array.is_none());
        // `Push` differs between modules, so it is only in each module's own table.
        assert!(struct_layout("Push").is_none());
        assert_eq!(SHADOW_VERT.struct_layout("Push").unwrap().size, 68);
        assert_eq!(SHADOW_LAYERED_VERT.struct_layout("Push").unwrap().size, 72);
    }

    #[test]
    fn other_kinds() {
        let accum = ACCUMULATE_COMP.binding("accum").unwrap();
        assert_eq!(accum.kind, DescriptorKind::StorageImage);
        let fill = FILL_COMP.binding("Out").unwrap();
        assert_eq!(
            (fill.kind, fill.type_name),
            (DescriptorKind::StorageBuffer, "Out")
        );
        assert_eq!(FILL_COMP.push_constant_size, 12);
        assert_eq!(FULLSCREEN_VERT.push_constant_block, None);
        assert_eq!(FULLSCREEN_VERT.push_constant_size, 0);
        assert!(FULLSCREEN_VERT.bindings.is_empty());
        assert_eq!(SPHEREMAP_FRAG.push_constant_size, 64);
        let depth = DEPTH_VIEW_FRAG_CUBE.binding("depth_map").unwrap();
        assert_eq!(depth.kind, DescriptorKind::CombinedImageSampler);
    }
}
