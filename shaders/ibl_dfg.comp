#version 460
// The split sum's view-dependent terms (Karis 2013), one texel per (n.v, roughness): column i is
// n.v = (i / (size - 1))^2 (the terms change fastest at grazing angles, so the columns crowd
// there), row j perceptual roughness j / (size - 1) (texel centres at the ends).
// R = A = int D V (1 - Fc) (n.l) dl and G = B = int D V Fc (n.l) dl with Fc = (1 - v.h)^5, so a
// specular lobe's directional albedo is F0 A + F90 B, and A + B is the single-scattering albedo
// the energy compensation divides by; B channel C = int Fc (n.l) / pi dl, so the glTF diffuse
// weight 1 - F integrates to (1 - F0) - (F90 - F0) C. GGX importance sampling for A and B,
// cosine sampling for C, Hammersley points. The CPU truth is engine/reference/ibl.rs `dfg`.
#include "ibl.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba16f) uniform writeonly image2D target;
layout(push_constant) uniform Push {
    uint size;
    uint samples;
} pc;

void main() {
    uvec2 id = gl_GlobalInvocationID.xy;
    if (id.x >= pc.size || id.y >= pc.size) {
        return;
    }
    float u = float(id.x) / float(pc.size - 1u);
    float ndv = max(u * u, 1e-4);
    float a2 = ibl_alpha2(float(id.y) / float(pc.size - 1u));
    vec3 n = vec3(0.0, 0.0, 1.0);
    vec3 v = vec3(sqrt(max(1.0 - ndv * ndv, 0.0)), 0.0, ndv);
    float a = 0.0;
    float b = 0.0;
    float c = 0.0;
    for (uint i = 0u; i < pc.samples; ++i) {
        vec2 xi = ibl_hammersley(i, pc.samples);
        vec3 h = ibl_ggx_half_vector(xi, n, a2);
        float vdh = dot(v, h);
        vec3 l = 2.0 * vdh * h - v;
        if (l.z > 0.0 && vdh > 0.0) {
            // D V (n.l) / pdf with pdf = D (n.h) / (4 v.h).
            float w = ibl_smith_vis(l.z, ndv, a2) * l.z * 4.0 * vdh / h.z;
            float fc = pow(1.0 - vdh, 5.0);
            a += w * (1.0 - fc);
            b += w * fc;
        }
        float rr = sqrt(xi.x);
        float phi = 2.0 * IBL_PI * xi.y;
        vec3 lc = vec3(rr * cos(phi), rr * sin(phi), sqrt(max(1.0 - xi.x, 0.0)));
        c += pow(1.0 - clamp(dot(v, normalize(lc + v)), 0.0, 1.0), 5.0);
    }
    imageStore(target, ivec2(id), vec4(vec3(a, b, c) / float(pc.samples), 1.0));
}
