//! Cube reflection mapping with a dynamic probe: each mirror's surroundings are rendered into the
//! six 90° faces of a cube from the centre of the mirror (without the mirror itself), and the
//! mirror looks up r = 2 (v·n) n − v in it. A mirror sphere and a mirror torus among moving boxes.
//!
//! ```text
//! cube_reflection --face-size 256 --capture layered --update every
//! cube_reflection --capture six --update rr2 --lod 2       # two faces a frame, blurrier lookups
//! cube_reflection --lookup box                            # parallax-corrected (box-projected)
//! cube_reflection --view unlit --env sky.png              # the unlit scene in the mirrors
//! cube_reflection --scene file.glb                        # metallic 1 + roughness 0 = mirror
//! ```
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    samples::main::<samples::ReflectionSample<false>>()
}
