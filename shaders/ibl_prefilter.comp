#version 460
// Prefiltered specular environment (the split sum's first factor, Karis 2013): mip m of the
// target holds the source convolved with the GGX lobe of perceptual roughness m / (mips - 1)
// around n = v = r, by GGX importance sampling with filtered importance sampling (Krivanek and
// Colbert 2008, "Real-time Shading with Filtered Importance Sampling"): each sample reads the
// source mip whose texel solid angle matches the sample's, lod = 0.5 log2(omega_s / omega_p) + 1.
// A dispatch with no samples copies the source's mip of the same size (mip 0: a perfect mirror
// sees the capture itself). Where the lobe is wide enough that a small source mip resolves it
// (engine/passes/ibl.rs picks per mip), the convolution is exact instead: every texel of that
// source mip weighted by D(h) (n.l) domega, so a small very bright region (a sun) is integrated,
// not hit or missed by a few samples. The CPU truth is engine/reference/ibl.rs `prefiltered`.
#include "ibl_convolve.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform samplerCube source;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image2DArray target;
layout(push_constant) uniform Push {
    uint size;                       // this mip's face size
    uint samples;                    // importance samples per texel (0: copy)
    float roughness;                 // perceptual roughness of this mip
    float source_lod;                // the source mip of this mip's size (copy)
    float source_texel_solid_angle;  // mean solid angle of a texel of the source's mip 0
    float source_max_lod;            // the source's last mip
    uint convolve_size;              // > 0: convolve exactly over the source mip of this face size
    float convolve_lod;              // that mip
} pc;

void main() {
    uvec3 id = gl_GlobalInvocationID;
    // The exact convolution loads shared tiles with every invocation of the workgroup; those
    // outside the face store nothing.
    bool inside = id.x < pc.size && id.y < pc.size;
    vec3 n = ibl_texel_direction(int(id.z), min(id.xy, uvec2(pc.size - 1u)), pc.size);
    float a2 = ibl_alpha2(pc.roughness);
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    if (pc.convolve_size > 0u) {
        IBL_CONVOLVE(source, n, pc.convolve_size, pc.convolve_lod,
                     (dot(n, l) > 0.0 ? ibl_ggx_d(dot(n, normalize(l + n)), a2) * dot(n, l) : 0.0), sum, weight)
    }
    if (!inside) {
        return;
    }
    if (pc.samples == 0u) {
        imageStore(target, ivec3(id), vec4(textureLod(source, n, pc.source_lod).rgb, 1.0));
        return;
    }
    for (uint i = 0u; i < pc.samples && pc.convolve_size == 0u; ++i) {
        vec3 h = ibl_ggx_half_vector(ibl_hammersley(i, pc.samples), n, a2);
        float ndh = dot(n, h);
        vec3 l = 2.0 * ndh * h - n;
        float ndl = dot(n, l);
        if (ndl > 0.0) {
            // The pdf of l with n = v: D(h) (n.h) / (4 v.h) = D(h) / 4.
            float pdf = ibl_ggx_d(ndh, a2) * 0.25;
            float omega_s = 1.0 / (float(pc.samples) * pdf);
            float lod = clamp(0.5 * log2(omega_s / pc.source_texel_solid_angle) + 1.0, 0.0, pc.source_max_lod);
            sum += textureLod(source, l, lod).rgb * ndl;
            weight += ndl;
        }
    }
    vec3 c = weight > 0.0 ? sum / weight : textureLod(source, n, 0.0).rgb;
    imageStore(target, ivec3(id), vec4(c, 1.0));
}
