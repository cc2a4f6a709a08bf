#version 460
// Diffuse irradiance as a small cube: texel n holds E(n) = sum over every texel w of one source
// mip of L(w) max(n.w, 0) domega(w), the cosine convolution by brute force with each source
// texel's exact solid angle (the source mip of at most 32 x 32 faces: irradiance keeps only the
// lowest frequencies, and a source texel of 2.8 degrees moves it by well under 1%). Chosen over
// nine spherical-harmonic coefficients because those ring under a small bright source (a sun):
// engine/reference/ibl.rs measures both, and tests/ibl.rs reports the numbers.
#include "ibl.glsl"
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
    if (id.x >= pc.size || id.y >= pc.size) {
        return;
    }
    vec3 n = ibl_texel_direction(int(id.z), id.xy, pc.size);
    vec3 e = vec3(0.0);
    for (int face = 0; face < 6; ++face) {
        for (uint y = 0u; y < pc.source_size; ++y) {
            for (uint x = 0u; x < pc.source_size; ++x) {
                uvec2 xy = uvec2(x, y);
                vec3 w = ibl_texel_direction(face, xy, pc.source_size);
                float c = dot(n, w);
                if (c > 0.0) {
                    e += textureLod(source, w, pc.source_lod).rgb * (c * ibl_texel_solid_angle(xy, pc.source_size));
                }
            }
        }
    }
    imageStore(target, ivec3(id), vec4(e, 1.0));
}
