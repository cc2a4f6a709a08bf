//! Sphere mapping: a single view-dependent map generated each frame from the mirror's cube
//! capture, looked up with m = 2 sqrt(rx² + ry² + (rz + 1)²), (s, t) = (rx/m + ½, ½ − ry/m) on the
//! eye-space reflection vector. Its singularity — r pointing away from the viewer, at the sphere's
//! silhouette — shows as a smeared rim.
//!
//! ```text
//! sphere_mapping --sphere-size 512
//! sphere_mapping --lookup cube                 # the same mirror through the cube, to compare
//! sphere_mapping --scene file.glb --view unlit
//! ```
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    samples::main::<samples::ReflectionSample<true>>()
}
