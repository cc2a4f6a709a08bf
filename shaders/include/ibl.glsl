// Image-based lighting's shared math: the cube faces' directions and solid angles, GGX
// importance sampling. The compute passes that filter an environment
// (ibl_prefilter.comp, ibl_irradiance.comp, ibl_dfg.comp) and the lighting term (include/environment.glsl)
// use the same definitions; the CPU truth is engine/reference/ibl.rs.
#ifndef TEXMAP_IBL_GLSL
#define TEXMAP_IBL_GLSL

const float IBL_PI = 3.14159265358979;

// The cube faces in Vulkan order (+X, -X, +Y, -Y, +Z, -Z): axis, and the directions in which the
// texel column (s) and row (t) grow (the specification's face table; engine/view/probes.rs).
const vec3 IBL_AXIS[6] = vec3[6](vec3(1, 0, 0), vec3(-1, 0, 0), vec3(0, 1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1));
const vec3 IBL_S[6] = vec3[6](vec3(0, 0, -1), vec3(0, 0, 1), vec3(1, 0, 0), vec3(1, 0, 0), vec3(1, 0, 0), vec3(-1, 0, 0));
const vec3 IBL_T[6] = vec3[6](vec3(0, -1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1), vec3(0, -1, 0), vec3(0, -1, 0));

// The unit direction through the centre of texel (x, y) of face `face` of an n x n face.
vec3 ibl_texel_direction(int face, uvec2 xy, uint n) {
    vec2 c = (vec2(xy) + 0.5) / float(n) * 2.0 - 1.0;
    return normalize(IBL_AXIS[face] + c.x * IBL_S[face] + c.y * IBL_T[face]);
}

// The exact solid angle of texel (x, y) of an n x n face: the integral of
// du dv / (1 + u^2 + v^2)^(3/2) from its antiderivative atan(uv / sqrt(u^2 + v^2 + 1)).
float ibl_texel_solid_angle(uvec2 xy, uint n) {
    vec2 lo = vec2(xy) / float(n) * 2.0 - 1.0;
    vec2 hi = vec2(xy + 1u) / float(n) * 2.0 - 1.0;
    #define IBL_AREA(u, v) atan((u) * (v), sqrt((u) * (u) + (v) * (v) + 1.0))
    return IBL_AREA(hi.x, hi.y) - IBL_AREA(lo.x, hi.y) - IBL_AREA(hi.x, lo.y) + IBL_AREA(lo.x, lo.y);
    #undef IBL_AREA
}

// The i-th of n points of the Hammersley set.
vec2 ibl_hammersley(uint i, uint n) {
    return vec2((float(i) + 0.5) / float(n), float(bitfieldReverse(i)) * 2.3283064365386963e-10);
}

// An orthonormal basis around unit n (Duff et al. 2017, "Building an Orthonormal Basis,
// Revisited").
void ibl_basis(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

// A GGX-distributed half vector around n (pdf D(h) n.h) for alpha^2 = a2.
vec3 ibl_ggx_half_vector(vec2 xi, vec3 n, float a2) {
    float cos_t = sqrt(max((1.0 - xi.x) / (1.0 + (a2 - 1.0) * xi.x), 0.0));
    float sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
    float phi = 2.0 * IBL_PI * xi.y;
    vec3 t, b;
    ibl_basis(n, t, b);
    return normalize(t * (sin_t * cos(phi)) + b * (sin_t * sin(phi)) + n * cos_t);
}

float ibl_ggx_d(float ndh, float a2) {
    float d = ndh * ndh * (a2 - 1.0) + 1.0;
    return a2 / (IBL_PI * d * d);
}

float ibl_smith_vis(float ndl, float ndv, float a2) {
    return 1.0 / ((ndl + sqrt(a2 + (1.0 - a2) * ndl * ndl)) * (ndv + sqrt(a2 + (1.0 - a2) * ndv * ndv)));
}

// alpha^2 of perceptual roughness r (alpha = r^2), clamped as the lighting's BRDF clamps it.
float ibl_alpha2(float r) {
    float a = clamp(r, 0.0, 1.0);
    a *= a;
    return max(a * a, 1e-7);
}

#endif
