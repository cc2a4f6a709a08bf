// The compute filters' shared convolution loop (ibl_prefilter.comp, ibl_irradiance.comp).
#ifndef TEXMAP_IBL_CONVOLVE_GLSL
#define TEXMAP_IBL_CONVOLVE_GLSL

#include "ibl.glsl"

// Brute-force convolution over every texel of one source mip, shared by a workgroup of 64
// invocations: the texels are loaded 64 at a time into shared memory (direction, solid angle and
// radiance computed once per workgroup, not once per invocation), then every invocation adds the
// tile with its own weight. IBL_CONVOLVE(n, size, lod, WEIGHT, sum, weight) expands to the loop;
// WEIGHT is an expression of `n` and the texel direction `l` (0 where it does not contribute).
// Every invocation of the workgroup must reach it (it holds barriers).
shared vec4 ibl_tile_dir[64];       // xyz direction, w solid angle
shared vec3 ibl_tile_radiance[64];

#define IBL_CONVOLVE(source, n, size, lod, WEIGHT, sum, weight)                                  \
    {                                                                                          \
        uint ibl_total = 6u * (size) * (size);                                                \
        for (uint ibl_base = 0u; ibl_base < ibl_total; ibl_base += 64u) {                     \
            uint ibl_i = ibl_base + gl_LocalInvocationIndex;                                  \
            if (ibl_i < ibl_total) {                                                          \
                uint ibl_face = ibl_i / ((size) * (size));                                    \
                uint ibl_r = ibl_i % ((size) * (size));                                       \
                uvec2 ibl_xy = uvec2(ibl_r % (size), ibl_r / (size));                         \
                vec3 ibl_d = ibl_texel_direction(int(ibl_face), ibl_xy, (size));              \
                ibl_tile_dir[gl_LocalInvocationIndex] = vec4(ibl_d, ibl_texel_solid_angle(ibl_xy, (size))); \
                ibl_tile_radiance[gl_LocalInvocationIndex] = textureLod(source, ibl_d, (lod)).rgb; \
            } else {                                                                          \
                ibl_tile_dir[gl_LocalInvocationIndex] = vec4(0.0);                            \
                ibl_tile_radiance[gl_LocalInvocationIndex] = vec3(0.0);                       \
            }                                                                                 \
            barrier();                                                                        \
            for (uint ibl_k = 0u; ibl_k < 64u; ++ibl_k) {                                     \
                vec3 l = ibl_tile_dir[ibl_k].xyz;                                             \
                float ibl_w = (WEIGHT) * ibl_tile_dir[ibl_k].w;                               \
                sum += ibl_tile_radiance[ibl_k] * ibl_w;                                      \
                weight += ibl_w;                                                              \
            }                                                                                 \
            barrier();                                                                        \
        }                                                                                     \
    }

#endif
