#version 460
// Diffuse irradiance as a small cube: texel n holds E(n) = sum over every texel w of one source
// mip of L(w) max(n.w, 0) domega(w), the cosine convolution by brute force with each source
// texel's exact solid angle (the source mip engine/passes/ibl.rs picks: irradiance keeps only
// the lowest frequencies). Chosen over
// nine spherical-harmonic coefficients because those ring under a small bright source (a sun):
// engine/reference/ibl.rs measures both, and tests/ibl.rs reports the numbers.
#include "ibl_convolve.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform samplerCube source;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image2DArray target;
layout(push_constant) uniform Push {
    uint size;         // the target's face size
    uint source_size;  // face size of the source mip read
    float source_lod;  // that mip
} pc;

void main() {
    uvec3 id = gl_GlobalInvocationID;
    // Every invocation takes part in loading the shared tiles; those outside the face store nothing.
    bool inside = id.x < pc.size && id.y < pc.size;
    vec3 n = ibl_texel_direction(int(id.z), min(id.xy, uvec2(pc.size - 1u)), pc.size);
    vec3 e = vec3(0.0);
    float w = 0.0;
    IBL_CONVOLVE(source, n, pc.source_size, pc.source_lod, max(dot(n, l), 0.0), e, w)
    if (inside) {
        imageStore(target, ivec3(id), vec4(e, 1.0));
    }
}
