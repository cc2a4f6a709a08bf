//! A small SPIR-V reflector for `build.rs`: reads the binary module (no SPIR-V library, so the build
//! script stays quick to compile) and extracts what the Rust side mirrors by hand otherwise:
//! descriptor bindings, the push-constant block, specialisation constants, and the byte layout of
//! every struct reached from a uniform, storage or push-constant block.
//!
//! Only the instructions that describe the interface are read (names, decorations, types,
//! constants, global variables); function bodies are skipped. Names come from `OpName` and
//! `OpMemberName`, so the module must not have been stripped of debug names (an optimised compile
//! is; `build.rs` reflects an unoptimised compile of the same source instead).

use std::collections::HashMap;

/// Kind of a descriptor binding (the names match `texmap::shaders::DescriptorKind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    UniformBuffer,
    StorageBuffer,
    CombinedImageSampler,
    SampledImage,
    StorageImage,
    Sampler,
    UniformTexelBuffer,
    StorageTexelBuffer,
    InputAttachment,
    AccelerationStructure,
}

/// One descriptor binding.
#[derive(Debug, Clone)]
pub struct Binding {
    pub set: u32,
    pub binding: u32,
    pub kind: Kind,
    /// Array elements: 1 for a single descriptor, 0 for a runtime-sized array.
    pub count: u32,
    /// The variable's name, or the block's type name when the instance is anonymous.
    pub name: String,
    /// The block's type name (buffers), empty otherwise.
    pub type_name: String,
}

/// Scalar type of a specialisation constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    Bool,
    Int { width: u32, signed: bool },
    Float { width: u32 },
}

/// One specialisation constant (`layout(constant_id = N)`).
#[derive(Debug, Clone)]
pub struct SpecConstant {
    pub name: String,
    pub id: u32,
    pub ty: Scalar,
    /// The default's first 32-bit word (booleans: 0 or 1).
    pub default: u32,
}

/// One member of a struct, at its byte offset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Member {
    pub name: String,
    pub offset: u32,
    /// Bytes the member spans: arrays count × stride, matrices columns × stride, runtime arrays 0.
    pub size: u32,
    /// GLSL spelling of the type (`mat4`, `Light[8]`, `Material[]`).
    pub ty: String,
    /// Outermost array: element count (0: runtime-sized) and stride.
    pub array: Option<(u32, u32)>,
    /// Struct type name of the member or of its array elements.
    pub struct_name: Option<String>,
}

/// A struct type with explicit layout (a block, or a struct inside one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Struct {
    pub name: String,
    /// Maximum over the members of offset + size (the bytes a block needs; not rounded up to the
    /// struct's alignment).
    pub size: u32,
    pub members: Vec<Member>,
}

/// The push-constant block.
#[derive(Debug, Clone)]
pub struct Push {
    pub type_name: String,
    pub size: u32,
}

/// Everything reflected from one module.
#[derive(Debug, Clone, Default)]
pub struct Module {
    pub bindings: Vec<Binding>,
    pub push: Option<Push>,
    pub spec_constants: Vec<SpecConstant>,
    /// Structs reached from the blocks, each once, in the order first reached.
    pub structs: Vec<Struct>,
    /// Locations of the stage's user-defined inputs (built-ins excluded), ascending; an array or
    /// a matrix input counts every location it occupies. For a vertex stage: the attributes it
    /// consumes.
    pub input_locations: Vec<u32>,
}

#[derive(Debug, Clone)]
enum Type {
    Void,
    Bool,
    Int { width: u32, signed: bool },
    Float { width: u32 },
    Vector { component: u32, count: u32 },
    Matrix { column: u32, columns: u32 },
    Image { dim: u32, sampled: u32 },
    Sampler,
    SampledImage,
    Array { element: u32, length: u32 },
    RuntimeArray { element: u32 },
    Struct { members: Vec<u32> },
    Pointer { pointee: u32 },
    AccelerationStructure,
}

// Opcodes (SPIR-V specification, section 3.52).
const OP_NAME: u32 = 5;
const OP_MEMBER_NAME: u32 = 6;
const OP_TYPE_VOID: u32 = 19;
const OP_TYPE_BOOL: u32 = 20;
const OP_TYPE_INT: u32 = 21;
const OP_TYPE_FLOAT: u32 = 22;
const OP_TYPE_VECTOR: u32 = 23;
const OP_TYPE_MATRIX: u32 = 24;
const OP_TYPE_IMAGE: u32 = 25;
const OP_TYPE_SAMPLER: u32 = 26;
const OP_TYPE_SAMPLED_IMAGE: u32 = 27;
const OP_TYPE_ARRAY: u32 = 28;
const OP_TYPE_RUNTIME_ARRAY: u32 = 29;
const OP_TYPE_STRUCT: u32 = 30;
const OP_TYPE_POINTER: u32 = 32;
const OP_CONSTANT_TRUE: u32 = 41;
const OP_CONSTANT_FALSE: u32 = 42;
const OP_CONSTANT: u32 = 43;
const OP_SPEC_CONSTANT_TRUE: u32 = 48;
const OP_SPEC_CONSTANT_FALSE: u32 = 49;
const OP_SPEC_CONSTANT: u32 = 50;
const OP_SPEC_CONSTANT_OP: u32 = 52;
// Operations an OpSpecConstantOp may apply that the reflector evaluates.
const OP_I_ADD: u32 = 128;
const OP_I_SUB: u32 = 130;
const OP_I_MUL: u32 = 132;
const OP_SELECT: u32 = 169;
const OP_I_EQUAL: u32 = 170;
const OP_I_NOT_EQUAL: u32 = 171;
const OP_S_GREATER_THAN: u32 = 173;
const OP_S_GREATER_THAN_EQUAL: u32 = 175;
const OP_S_LESS_THAN: u32 = 177;
const OP_S_LESS_THAN_EQUAL: u32 = 179;
const OP_VARIABLE: u32 = 59;
const OP_DECORATE: u32 = 71;
const OP_MEMBER_DECORATE: u32 = 72;
const OP_FUNCTION: u32 = 54;
const OP_TYPE_ACCELERATION_STRUCTURE: u32 = 5341;

// Decorations.
const DEC_SPEC_ID: u32 = 1;
const DEC_BLOCK: u32 = 2;
const DEC_BUFFER_BLOCK: u32 = 3;
const DEC_ROW_MAJOR: u32 = 4;
const DEC_ARRAY_STRIDE: u32 = 6;
const DEC_MATRIX_STRIDE: u32 = 7;
const DEC_BINDING: u32 = 33;
const DEC_DESCRIPTOR_SET: u32 = 34;
const DEC_OFFSET: u32 = 35;
const DEC_BUILT_IN: u32 = 11;
const DEC_LOCATION: u32 = 30;

// Storage classes.
const SC_UNIFORM_CONSTANT: u32 = 0;
const SC_INPUT: u32 = 1;
const SC_UNIFORM: u32 = 2;
const SC_PUSH_CONSTANT: u32 = 9;
const SC_STORAGE_BUFFER: u32 = 12;

// Image dimensions.
const DIM_BUFFER: u32 = 5;
const DIM_SUBPASS_DATA: u32 = 6;

#[derive(Default)]
struct Parser {
    names: HashMap<u32, String>,
    member_names: HashMap<(u32, u32), String>,
    /// Decorations of an id: (decoration, first operand or 0).
    decorations: HashMap<u32, Vec<(u32, u32)>>,
    member_decorations: HashMap<(u32, u32), Vec<(u32, u32)>>,
    types: HashMap<u32, Type>,
    /// Scalar constants: id → first word of the value.
    constants: HashMap<u32, u32>,
    /// Specialisation constants in declaration order: (id, type, default word).
    spec: Vec<(u32, u32, u32)>,
    /// Global variables: (id, pointer type, storage class).
    variables: Vec<(u32, u32, u32)>,
}

/// Reflects a SPIR-V module given as bytes.
pub fn reflect(bytes: &[u8]) -> Result<Module, String> {
    if bytes.len() % 4 != 0 || bytes.len() < 20 {
        return Err(format!("SPIR-V of {} bytes is not a whole module", bytes.len()));
    }
    let words: Vec<u32> = bytes
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if words[0] != 0x0723_0203 {
        return Err(format!("bad SPIR-V magic {:#010x}", words[0]));
    }
    let mut p = Parser::default();
    let mut at = 5;
    while at < words.len() {
        let count = (words[at] >> 16) as usize;
        let op = words[at] & 0xffff;
        if count == 0 || at + count > words.len() {
            return Err(format!("truncated instruction (opcode {op}) at word {at}"));
        }
        // Everything the reflection needs precedes the first function.
        if op == OP_FUNCTION {
            break;
        }
        p.instruction(op, &words[at + 1..at + count])?;
        at += count;
    }
    p.module()
}

/// A literal string operand: UTF-8, NUL-terminated, padded to whole words.
fn string(words: &[u32]) -> String {
    let bytes: Vec<u8> = words
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .take_while(|&b| b != 0)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

fn operand(ops: &[u32], i: usize, op: u32) -> Result<u32, String> {
    ops.get(i)
        .copied()
        .ok_or_else(|| format!("opcode {op}: missing operand {i}"))
}

impl Parser {
    fn instruction(&mut self, op: u32, ops: &[u32]) -> Result<(), String> {
        let w = |i: usize| operand(ops, i, op);
        match op {
            OP_NAME => {
                self.names.insert(w(0)?, string(&ops[1..]));
            }
            OP_MEMBER_NAME => {
                self.member_names.insert((w(0)?, w(1)?), string(&ops[2..]));
            }
            OP_DECORATE => {
                let arg = ops.get(2).copied().unwrap_or(0);
                self.decorations.entry(w(0)?).or_default().push((w(1)?, arg));
            }
            OP_MEMBER_DECORATE => {
                let arg = ops.get(3).copied().unwrap_or(0);
                self.member_decorations
                    .entry((w(0)?, w(1)?))
                    .or_default()
                    .push((w(2)?, arg));
            }
            OP_TYPE_VOID => {
                self.types.insert(w(0)?, Type::Void);
            }
            OP_TYPE_BOOL => {
                self.types.insert(w(0)?, Type::Bool);
            }
            OP_TYPE_INT => {
                let ty = Type::Int {
                    width: w(1)?,
                    signed: w(2)? != 0,
                };
                self.types.insert(w(0)?, ty);
            }
            OP_TYPE_FLOAT => {
                self.types.insert(w(0)?, Type::Float { width: w(1)? });
            }
            OP_TYPE_VECTOR => {
                let ty = Type::Vector {
                    component: w(1)?,
                    count: w(2)?,
                };
                self.types.insert(w(0)?, ty);
            }
            OP_TYPE_MATRIX => {
                let ty = Type::Matrix {
                    column: w(1)?,
                    columns: w(2)?,
                };
                self.types.insert(w(0)?, ty);
            }
            OP_TYPE_IMAGE => {
                // Operands: result, sampled type, dim, depth, arrayed, MS, sampled, format.
                let ty = Type::Image {
                    dim: w(2)?,
                    sampled: w(6)?,
                };
                self.types.insert(w(0)?, ty);
            }
            OP_TYPE_SAMPLER => {
                self.types.insert(w(0)?, Type::Sampler);
            }
            OP_TYPE_SAMPLED_IMAGE => {
                self.types.insert(w(0)?, Type::SampledImage);
            }
            OP_TYPE_ARRAY => {
                let ty = Type::Array {
                    element: w(1)?,
                    length: w(2)?,
                };
                self.types.insert(w(0)?, ty);
            }
            OP_TYPE_RUNTIME_ARRAY => {
                self.types.insert(w(0)?, Type::RuntimeArray { element: w(1)? });
            }
            OP_TYPE_STRUCT => {
                self.types.insert(
                    w(0)?,
                    Type::Struct {
                        members: ops[1..].to_vec(),
                    },
                );
            }
            OP_TYPE_POINTER => {
                // The storage class is read from the variable (operand 1 here).
                self.types.insert(w(0)?, Type::Pointer { pointee: w(2)? });
            }
            OP_TYPE_ACCELERATION_STRUCTURE => {
                self.types.insert(w(0)?, Type::AccelerationStructure);
            }
            OP_CONSTANT => {
                self.constants.insert(w(1)?, w(2)?);
            }
            OP_CONSTANT_TRUE => {
                self.constants.insert(w(1)?, 1);
            }
            OP_CONSTANT_FALSE => {
                self.constants.insert(w(1)?, 0);
            }
            OP_SPEC_CONSTANT | OP_SPEC_CONSTANT_TRUE | OP_SPEC_CONSTANT_FALSE => {
                let default = match op {
                    OP_SPEC_CONSTANT => w(2)?,
                    OP_SPEC_CONSTANT_TRUE => 1,
                    _ => 0,
                };
                self.spec.push((w(1)?, w(0)?, default));
                // An array sized by a specialisation constant takes its default length.
                self.constants.insert(w(1)?, default);
            }
            OP_SPEC_CONSTANT_OP => {
                // Integer arithmetic on specialisation constants (e.g. an array length such as
                // `3 * (N > 0 ? N : 1)`), evaluated at the defaults; an operation not listed
                // leaves the id unknown (an array it sizes then fails the reflection).
                let arg = |i: usize| ops.get(3 + i).and_then(|id| self.constants.get(id)).copied();
                let (a, b, c) = (arg(0), arg(1), arg(2));
                let int = |x: Option<u32>| x.map(|v| v as i32);
                let value = match w(2)? {
                    OP_I_ADD => a.zip(b).map(|(a, b)| a.wrapping_add(b)),
                    OP_I_SUB => a.zip(b).map(|(a, b)| a.wrapping_sub(b)),
                    OP_I_MUL => a.zip(b).map(|(a, b)| a.wrapping_mul(b)),
                    OP_SELECT => a.zip(b).zip(c).map(|((a, b), c)| if a != 0 { b } else { c }),
                    OP_I_EQUAL => a.zip(b).map(|(a, b)| u32::from(a == b)),
                    OP_I_NOT_EQUAL => a.zip(b).map(|(a, b)| u32::from(a != b)),
                    OP_S_GREATER_THAN => int(a).zip(int(b)).map(|(a, b)| u32::from(a > b)),
                    OP_S_GREATER_THAN_EQUAL => int(a).zip(int(b)).map(|(a, b)| u32::from(a >= b)),
                    OP_S_LESS_THAN => int(a).zip(int(b)).map(|(a, b)| u32::from(a < b)),
                    OP_S_LESS_THAN_EQUAL => int(a).zip(int(b)).map(|(a, b)| u32::from(a <= b)),
                    _ => None,
                };
                if let Some(v) = value {
                    self.constants.insert(w(1)?, v);
                }
            }
            OP_VARIABLE => {
                self.variables.push((w(1)?, w(0)?, w(2)?));
            }
            _ => {}
        }
        Ok(())
    }

    /// Interface locations a value of type `id` occupies (one per scalar, vector or 64-bit-free
    /// matrix column; arrays multiply).
    fn locations(&self, id: u32) -> Result<u32, String> {
        Ok(match *self.ty(id)? {
            Type::Array { element, length } => self.array_length(length)? * self.locations(element)?,
            Type::Matrix { columns, .. } => columns,
            Type::Struct { ref members } => {
                let mut n = 0;
                for &m in members {
                    n += self.locations(m)?;
                }
                n
            }
            _ => 1,
        })
    }

    fn decoration(&self, id: u32, dec: u32) -> Option<u32> {
        self.decorations
            .get(&id)?
            .iter()
            .find(|(d, _)| *d == dec)
            .map(|&(_, a)| a)
    }

    fn member_decoration(&self, ty: u32, member: u32, dec: u32) -> Option<u32> {
        self.member_decorations
            .get(&(ty, member))?
            .iter()
            .find(|(d, _)| *d == dec)
            .map(|&(_, a)| a)
    }

    fn ty(&self, id: u32) -> Result<&Type, String> {
        self.types
            .get(&id)
            .ok_or_else(|| format!("id {id} is not a declared type"))
    }

    fn name(&self, id: u32) -> String {
        self.names.get(&id).cloned().unwrap_or_default()
    }

    /// A struct's name; anonymous ones (never emitted by glslang) get their id.
    fn struct_name(&self, id: u32) -> String {
        match self.names.get(&id) {
            Some(n) if !n.is_empty() => n.clone(),
            _ => format!("_struct_{id}"),
        }
    }

    fn array_length(&self, length: u32) -> Result<u32, String> {
        self.constants
            .get(&length)
            .copied()
            .ok_or_else(|| format!("array length id {length} is not a scalar constant"))
    }

    fn scalar_size(&self, id: u32) -> Result<u32, String> {
        match *self.ty(id)? {
            // Booleans cannot appear in explicitly laid out blocks; 4 is their size elsewhere.
            Type::Bool => Ok(4),
            Type::Int { width, .. } | Type::Float { width } => Ok(width / 8),
            ref t => Err(format!("{t:?} is not a scalar")),
        }
    }

    /// Bytes of a value of type `id`; `matrix` is the (stride, row-major) decoration of the member
    /// that holds it, for matrices and arrays of matrices.
    fn size(&self, id: u32, matrix: Option<(u32, bool)>) -> Result<u32, String> {
        Ok(match *self.ty(id)? {
            Type::Bool | Type::Int { .. } | Type::Float { .. } => self.scalar_size(id)?,
            Type::Vector { component, count } => count * self.scalar_size(component)?,
            Type::Matrix { column, columns } => {
                let Type::Vector {
                    component,
                    count: rows,
                } = *self.ty(column)?
                else {
                    return Err(format!("matrix {id} has a column type that is not a vector"));
                };
                match matrix {
                    Some((stride, false)) => columns * stride,
                    Some((stride, true)) => rows * stride,
                    None => columns * rows * self.scalar_size(component)?,
                }
            }
            Type::Array { element, length } => {
                let n = self.array_length(length)?;
                match self.decoration(id, DEC_ARRAY_STRIDE) {
                    Some(stride) => n * stride,
                    None => n * self.size(element, matrix)?,
                }
            }
            Type::RuntimeArray { .. } => 0,
            Type::Struct { .. } => self.layout(id)?.size,
            ref t => return Err(format!("{t:?} has no size in a block")),
        })
    }

    /// GLSL spelling of a type.
    fn glsl(&self, id: u32) -> Result<String, String> {
        let scalar = |id: u32| -> Result<(&'static str, &'static str), String> {
            Ok(match *self.ty(id)? {
                Type::Bool => ("bool", "b"),
                Type::Int { signed: true, .. } => ("int", "i"),
                Type::Int { signed: false, .. } => ("uint", "u"),
                Type::Float { width: 64 } => ("double", "d"),
                Type::Float { .. } => ("float", ""),
                ref t => return Err(format!("{t:?} is not a scalar")),
            })
        };
        Ok(match *self.ty(id)? {
            Type::Bool | Type::Int { .. } | Type::Float { .. } => scalar(id)?.0.to_string(),
            Type::Vector { component, count } => format!("{}vec{count}", scalar(component)?.1),
            Type::Matrix { column, columns } => {
                let Type::Vector {
                    component,
                    count: rows,
                } = *self.ty(column)?
                else {
                    return Err(format!("matrix {id} has a column type that is not a vector"));
                };
                let prefix = scalar(component)?.1;
                if rows == columns {
                    format!("{prefix}mat{columns}")
                } else {
                    format!("{prefix}mat{columns}x{rows}")
                }
            }
            Type::Array { .. } | Type::RuntimeArray { .. } => {
                // GLSL writes the outermost dimension first: `float a[2][3]` is two arrays of three.
                let mut dims = String::new();
                let mut at = id;
                loop {
                    match *self.ty(at)? {
                        Type::Array { element, length } => {
                            dims.push_str(&format!("[{}]", self.array_length(length)?));
                            at = element;
                        }
                        Type::RuntimeArray { element } => {
                            dims.push_str("[]");
                            at = element;
                        }
                        _ => break,
                    }
                }
                format!("{}{dims}", self.glsl(at)?)
            }
            Type::Struct { .. } => self.struct_name(id),
            ref t => return Err(format!("{t:?} cannot be a block member")),
        })
    }

    /// The struct at the bottom of any arrays of `id`, if there is one.
    fn element_struct(&self, mut id: u32) -> Result<Option<u32>, String> {
        loop {
            match *self.ty(id)? {
                Type::Array { element, .. } | Type::RuntimeArray { element } => id = element,
                Type::Struct { .. } => return Ok(Some(id)),
                _ => return Ok(None),
            }
        }
    }

    /// The layout of struct `id` from its Offset, ArrayStride and MatrixStride decorations.
    fn layout(&self, id: u32) -> Result<Struct, String> {
        let Type::Struct { members } = self.ty(id)? else {
            return Err(format!("id {id} is not a struct"));
        };
        let name = self.struct_name(id);
        let mut out = Vec::with_capacity(members.len());
        for (i, &m) in members.iter().enumerate() {
            let i = i as u32;
            let member_name = self.member_names.get(&(id, i)).cloned().unwrap_or_default();
            let offset = self
                .member_decoration(id, i, DEC_OFFSET)
                .ok_or_else(|| format!("{name}.{member_name}: no Offset decoration"))?;
            let matrix = self
                .member_decoration(id, i, DEC_MATRIX_STRIDE)
                .map(|s| (s, self.member_decoration(id, i, DEC_ROW_MAJOR).is_some()));
            let size = self
                .size(m, matrix)
                .map_err(|e| format!("{name}.{member_name}: {e}"))?;
            let array = match *self.ty(m)? {
                Type::Array { length, .. } => Some((
                    self.array_length(length)?,
                    self.decoration(m, DEC_ARRAY_STRIDE).unwrap_or(0),
                )),
                Type::RuntimeArray { .. } => Some((0, self.decoration(m, DEC_ARRAY_STRIDE).unwrap_or(0))),
                _ => None,
            };
            out.push(Member {
                name: member_name,
                offset,
                size,
                ty: self.glsl(m)?,
                array,
                struct_name: self.element_struct(m)?.map(|s| self.struct_name(s)),
            });
        }
        Ok(Struct {
            name,
            size: out.iter().map(|m| m.offset + m.size).max().unwrap_or(0),
            members: out,
        })
    }

    /// Adds struct `id` and every struct it reaches to `out` (each once, by id).
    fn collect_structs(&self, id: u32, seen: &mut Vec<u32>, out: &mut Vec<Struct>) -> Result<(), String> {
        let Some(s) = self.element_struct(id)? else {
            return Ok(());
        };
        if seen.contains(&s) {
            return Ok(());
        }
        seen.push(s);
        out.push(self.layout(s)?);
        if let Type::Struct { members } = self.ty(s)? {
            for &m in members {
                self.collect_structs(m, seen, out)?;
            }
        }
        Ok(())
    }

    fn module(&self) -> Result<Module, String> {
        let mut module = Module::default();
        let mut seen = Vec::new();
        for &(var, ptr, storage) in &self.variables {
            let Type::Pointer { pointee, .. } = *self.ty(ptr)? else {
                return Err(format!("variable {var} does not have a pointer type"));
            };
            // Unwrap descriptor arrays: the kind is the element's.
            let (element, count) = match *self.ty(pointee)? {
                Type::Array { element, length } => (element, self.array_length(length)?),
                Type::RuntimeArray { element } => (element, 0),
                _ => (pointee, 1),
            };
            let block = matches!(self.ty(element)?, Type::Struct { .. });
            let kind = match (storage, self.ty(element)?) {
                (SC_UNIFORM, Type::Struct { .. }) => {
                    if self.decoration(element, DEC_BUFFER_BLOCK).is_some() {
                        Some(Kind::StorageBuffer)
                    } else if self.decoration(element, DEC_BLOCK).is_some() {
                        Some(Kind::UniformBuffer)
                    } else {
                        None
                    }
                }
                (SC_STORAGE_BUFFER, Type::Struct { .. }) => Some(Kind::StorageBuffer),
                (SC_UNIFORM_CONSTANT, Type::SampledImage) => Some(Kind::CombinedImageSampler),
                (SC_UNIFORM_CONSTANT, Type::Sampler) => Some(Kind::Sampler),
                (SC_UNIFORM_CONSTANT, Type::AccelerationStructure) => Some(Kind::AccelerationStructure),
                (SC_UNIFORM_CONSTANT, &Type::Image { dim, sampled }) => Some(match (dim, sampled) {
                    (DIM_SUBPASS_DATA, _) => Kind::InputAttachment,
                    (DIM_BUFFER, 2) => Kind::StorageTexelBuffer,
                    (DIM_BUFFER, _) => Kind::UniformTexelBuffer,
                    (_, 2) => Kind::StorageImage,
                    _ => Kind::SampledImage,
                }),
                _ => None,
            };
            if storage == SC_INPUT {
                if let (Some(location), None) = (
                    self.decoration(var, DEC_LOCATION),
                    self.decoration(var, DEC_BUILT_IN),
                ) {
                    let n = self.locations(pointee)?;
                    module.input_locations.extend(location..location + n);
                }
                continue;
            }
            if storage == SC_PUSH_CONSTANT {
                self.collect_structs(pointee, &mut seen, &mut module.structs)?;
                module.push = Some(Push {
                    type_name: self.struct_name(pointee),
                    size: self.layout(pointee)?.size,
                });
                continue;
            }
            let Some(kind) = kind else {
                continue;
            };
            let (Some(set), Some(binding)) = (
                self.decoration(var, DEC_DESCRIPTOR_SET),
                self.decoration(var, DEC_BINDING),
            ) else {
                return Err(format!("resource `{}` has no set or binding", self.name(var)));
            };
            let type_name = if block {
                self.collect_structs(element, &mut seen, &mut module.structs)?;
                self.struct_name(element)
            } else {
                String::new()
            };
            let var_name = self.name(var);
            module.bindings.push(Binding {
                set,
                binding,
                kind,
                count,
                name: if var_name.is_empty() {
                    type_name.clone()
                } else {
                    var_name
                },
                type_name,
            });
        }
        module.bindings.sort_by_key(|b| (b.set, b.binding));
        module.input_locations.sort_unstable();
        module.input_locations.dedup();
        for &(id, ty, default) in &self.spec {
            let Some(spec_id) = self.decoration(id, DEC_SPEC_ID) else {
                // A specialisation constant without SpecId (e.g. folded from others) is not settable.
                continue;
            };
            let ty = match *self.ty(ty)? {
                Type::Bool => Scalar::Bool,
                Type::Int { width, signed } => Scalar::Int { width, signed },
                Type::Float { width } => Scalar::Float { width },
                ref t => return Err(format!("specialisation constant of type {t:?}")),
            };
            module.spec_constants.push(SpecConstant {
                name: self.name(id),
                id: spec_id,
                ty,
                default,
            });
        }
        module.spec_constants.sort_by_key(|s| s.id);
        Ok(module)
    }
}
