//! Compile-time checks that the Rust mirrors of shader structs (the `#[repr(C)]` types written
//! into uniform, storage and push-constant blocks) have the layout the SPIR-V reflection reports
//! for their GLSL counterparts ([`crate::shaders`]).
//!
//! [`assert_glsl_layout!`] is invoked next to each mirror. Every check is a constant assertion, so
//! a mismatch fails the build with a message naming the struct and the member, e.g.
//! `FrameUniforms.lights: offset differs between GLSL and Rust (shaders::STRUCTS)`.
#![forbid(unsafe_code)]

/// Bytes of the field that `project` selects (`|v: &T| &v.field`): a constant check has no value
/// to pass to `size_of_val`, but the projection's type names the field's type.
pub(crate) const fn field_size<T, F>(_project: fn(&T) -> &F) -> usize {
    std::mem::size_of::<F>()
}

/// The GLSL name of a mirrored field: the field's own name unless the mapping gives one.
macro_rules! glsl_member {
    ($field:ident) => {
        stringify!($field)
    };
    ($field:ident $member:literal) => {
        $member
    };
}
pub(crate) use glsl_member;

/// Asserts, at compile time, that a `#[repr(C)]` Rust struct mirrors a reflected GLSL struct:
///
/// ```ignore
/// assert_glsl_layout!(shaders::STRUCTS, "Material" => MaterialGpu {
///     base_color, emissive, /* ... */ uv_transforms: "uv_xform",
/// });
/// assert_glsl_layout!(shaders::SHADOW_VERT.structs, "Push" => Push { mvp, material } beyond { face_base });
/// ```
///
/// - The first argument is the table to look the GLSL struct up in: [`crate::shaders::STRUCTS`]
///   for structs every module lays out alike, a module's `structs` for its own blocks (`Push`),
///   a list `[a, b, ...]` of tables to check each of, or `variants <FILE>_<STAGE>_VARIANTS` for
///   every variant of a shader file.
/// - Each Rust field is listed once, with the GLSL member name after a colon where the two differ.
///   Every GLSL member must be listed, and (by an exhaustive pattern) every Rust field too.
/// - For each: the offset and the size must match (sizes of arrays are count × stride, so an
///   array of a mirrored struct also checks the element stride against the Rust element size).
/// - The struct sizes must match, except that fields listed after `beyond` are Rust-only (data
///   another shader reads, padding): they must start at or after the GLSL block's end.
macro_rules! assert_glsl_layout {
    // A list of tables: the same check against each (every module that reads the block).
    ([$first:expr $(, $more:expr)* $(,)?], $($rest:tt)*) => {
        $crate::shader_layout::assert_glsl_layout!($first, $($rest)*);
        $crate::shader_layout::assert_glsl_layout!([$($more),*], $($rest)*);
    };
    ([], $($rest:tt)*) => {};
    // Every module of a file's variant table (`shaders::FORWARD_FRAG_VARIANTS`): a variant
    // added to the shader is checked without being listed here.
    (variants $variants:expr, $($rest:tt)*) => {
        const _: () = {
            let variants: &[&$crate::shaders::ShaderModule] = $variants;
            assert!(variants.len() > 1, concat!(stringify!($variants), ": not a variant table"));
            let mut i = 0;
            while i < variants.len() {
                $crate::shader_layout::assert_glsl_layout!(@check variants[i].structs, $($rest)*);
                i += 1;
            }
        };
    };
    ($table:expr, $glsl:literal => $rust:ident {
        $($field:ident $(: $member:literal)?),+ $(,)?
    } $(beyond { $($extra:ident),+ $(,)? })?) => {
        const _: () = {
            $crate::shader_layout::assert_glsl_layout!(@check $table, $glsl => $rust {
                $($field $(: $member)?),+
            } $(beyond { $($extra),+ })?);
        };
    };
    (@check $table:expr, $glsl:literal => $rust:ident {
        $($field:ident $(: $member:literal)?),+ $(,)?
    } $(beyond { $($extra:ident),+ $(,)? })?) => {
        {
            let s = match $crate::shaders::find_struct($table, $glsl) {
                Some(s) => s,
                None => panic!(concat!(
                    $glsl, ": no struct of that name in the reflection (", stringify!($table), ")"
                )),
            };
            $(
                let m = match s.member($crate::shader_layout::glsl_member!($field $($member)?)) {
                    Some(m) => m,
                    None => panic!(concat!(
                        $glsl, ".", $crate::shader_layout::glsl_member!($field $($member)?),
                        ": not a member of the GLSL struct (", stringify!($table), ")"
                    )),
                };
                assert!(
                    m.offset as usize == std::mem::offset_of!($rust, $field),
                    concat!(
                        $glsl, ".", $crate::shader_layout::glsl_member!($field $($member)?),
                        ": offset differs between GLSL and Rust (", stringify!($table), ")"
                    )
                );
                assert!(
                    m.size as usize == $crate::shader_layout::field_size(|v: &$rust| &v.$field),
                    concat!(
                        $glsl, ".", $crate::shader_layout::glsl_member!($field $($member)?),
                        ": size differs between GLSL and Rust (", stringify!($table), ")"
                    )
                );
            )+
            let listed: &[&str] = &[$($crate::shader_layout::glsl_member!($field $($member)?)),+];
            assert!(
                listed.len() == s.members.len(),
                concat!(
                    $glsl, ": the GLSL struct has members the Rust mirror does not list (",
                    stringify!($table), ")"
                )
            );
            let extras: &[&str] = &[$($(stringify!($extra)),+)?];
            if extras.is_empty() {
                assert!(
                    s.size as usize == std::mem::size_of::<$rust>(),
                    concat!($glsl, ": size differs between GLSL and Rust (", stringify!($table), ")")
                );
            }
            $($(
                assert!(
                    std::mem::offset_of!($rust, $extra) >= s.size as usize,
                    concat!(
                        $glsl, ": the Rust-only field `", stringify!($extra),
                        "` overlaps the GLSL struct (", stringify!($table), ")"
                    )
                );
            )+)?
            // Every Rust field is listed: the pattern fails to compile when the mirror gains a
            // field the check does not cover (rustc says "pattern requires `..`", pointing here).
            #[allow(dead_code)]
            fn exhaustive(v: &$rust) {
                let $rust { $($field: _,)+ $($($extra: _,)+)? } = v;
            }
        }
    };
}
pub(crate) use assert_glsl_layout;
