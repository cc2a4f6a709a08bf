#version 460
// Diffuse irradiance as nine spherical-harmonic coefficients (Ramamoorthi and Hanrahan 2001):
// the source's radiance at one mip projected on the basis with each texel's exact solid angle,
// then convolved with the cosine lobe (band factors pi, 2 pi / 3, pi / 4), so that the irradiance
// at normal n is sum_k c_k Y_k(n). One workgroup; texel k of the 9 x 1 target is c_k. The CPU
// truth is engine/reference/ibl.rs `sh9_project` and `irradiance`.
#include "ibl.glsl"
layout(local_size_x = 64) in;
layout(set = 0, binding = 0) uniform samplerCube source;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D target;
layout(push_constant) uniform Push {
    uint size;  // face size of the source mip read
    float lod;  // that mip
} pc;

shared vec3 partial[9][64];

void main() {
    uint tid = gl_LocalInvocationID.x;
    vec3 c[9];
    for (int k = 0; k < 9; ++k) {
        c[k] = vec3(0.0);
    }
    uint per_face = pc.size * pc.size;
    for (uint i = tid; i < 6u * per_face; i += 64u) {
        uint r = i % per_face;
        uvec2 xy = uvec2(r % pc.size, r / pc.size);
        vec3 d = ibl_texel_direction(int(i / per_face), xy, pc.size);
        vec3 radiance = textureLod(source, d, pc.lod).rgb * ibl_texel_solid_angle(xy, pc.size);
        float y[9];
        ibl_sh9_basis(d, y);
        for (int k = 0; k < 9; ++k) {
            c[k] += radiance * y[k];
        }
    }
    for (int k = 0; k < 9; ++k) {
        partial[k][tid] = c[k];
    }
    barrier();
    if (tid < 9u) {
        vec3 sum = vec3(0.0);
        for (int j = 0; j < 64; ++j) {
            sum += partial[tid][j];
        }
        imageStore(target, ivec2(int(tid), 0), vec4(sum * IBL_SH9_COSINE[tid], 0.0));
    }
}
