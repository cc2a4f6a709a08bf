// Shared declarations of the scene shaders. Layouts mirror engine/passes/forward.rs
// (FrameUniforms, LightGpu) and engine/scene/gpu.rs (MaterialGpu).
#ifndef TEXMAP_SCENE_GLSL
#define TEXMAP_SCENE_GLSL

#include "config.glsl"

struct Light {
    vec4 position;   // xyz: position (point, spot) or unit vector toward the light (directional); w: kind
    vec4 color;      // rgb: colour x intensity; w: range (0: infinite)
    vec4 direction;  // xyz: spot axis (pointing away from the light); w: cos(outer cone)
    vec4 params;     // x: cos(inner cone)
};

#include "shadow.glsl"

// The environment probe of image-based lighting (engine/view/uniforms.rs EnvironmentProbeGpu).
struct EnvironmentProbe {
    vec4 center;   // xyz: capture point; w: 1 when lookups are box-projected, 0 for a static environment
    vec4 box_min;
    vec4 box_max;
};

// std140
struct FrameUniforms {
    mat4 view_proj;
    vec4 camera_pos;
    vec4 ambient;
    uvec4 counts;    // lights are sorted by kind: x directional, y point, z spot; w total;
    vec4 view_params; // x: camera far (depth view), y: index (in sorted order) of the shadowed light
    Light lights[MAX_LIGHTS];
    ShadowInfo shadows[MAX_SHADOWED];
    mat4 view;                          // world to eye (sphere mapping)
    mat4 capture_faces[6];              // a reflection probe's six face matrices (capture passes)
    EnvironmentProbe probe;             // the environment probe (image-based lighting)
    CascadeInfo cascades[MAX_SHADOWED]; // cascaded slots' cascades (zero elsewhere)
    vec4 sheen_albedo[256];             // KHR_materials_sheen's albedo table (engine/view/sheen_albedo.rs)
};

// std430
struct Material {
    vec4 base_color;
    vec4 emissive;
    vec4 specular;      // rgb: KHR_materials_specular colour factor; a: metallic
    vec4 params;        // x: normal scale, y: occlusion strength, z: alpha cutoff, w: alpha mode
    vec4 params2;       // x: roughness, y: checker frequency, z: specular factor, w: light-map scale
    vec4 params3;       // x: bump scale (world), y: bump scheme, z: height scale (uv), w: texture flags
    vec4 params4;       // parallax: x fixed layers (0: by angle), y min layers, z max layers, w binary steps
    vec4 params5;       // clearcoat: x factor, y roughness, z normal scale, w the coat's F0
    vec4 params6;       // sheen: rgb colour, a roughness
    vec4 tex_coords[(TEX_SLOTS + 3) / 4]; // UV set of texture slot k at [k / 4][k % 4]
    vec4 uv_xform[2 * TEX_SLOTS];  // two rows of a 2x3 affine transform per texture slot
};

// Texture slot `slot`'s coordinates: its UV set, then its KHR_texture_transform.
vec2 material_uv(Material m, int slot, vec2 uv0, vec2 uv1) {
    vec2 uv = m.tex_coords[slot / 4][slot % 4] > 0.5 ? uv1 : uv0;
    return vec2(dot(m.uv_xform[slot * 2].xyz, vec3(uv, 1.0)), dot(m.uv_xform[slot * 2 + 1].xyz, vec3(uv, 1.0)));
}

// KHR_lights_punctual's recommended range window (Karis 2013): smooth falloff to zero at range.
float range_window(float d, float range) {
    if (range <= 0.0) {
        return 1.0;
    }
    float r = d / range;
    float w = clamp(1.0 - r * r * r * r, 0.0, 1.0);
    return w * w;
}

// Radiance scale and direction toward a point or spot light from world position `p`
// (inverse-square falloff, the range window, and for spots the cone falloff).
vec3 local_light_incident(Light l, vec3 p, bool spot, out vec3 dir) {
    vec3 d = l.position.xyz - p;
    float dist = max(length(d), 1e-4);
    dir = d / dist;
    float atten = range_window(dist, l.color.w) / (dist * dist);
    if (spot) {
        float cd = dot(-dir, l.direction.xyz);  // unit: normalised by the host (view/uniforms.rs)
        float t = clamp((cd - l.direction.w) / max(l.params.x - l.direction.w, 1e-4), 0.0, 1.0);
        atten *= t * t;
    }
    return l.color.rgb * atten;
}

// The glTF metallic-roughness BRDF (glTF 2.0 specification, Appendix B) with
// KHR_materials_specular and KHR_materials_ior: GGX distribution (Walter et al. 2007), the
// separable Smith-GGX visibility, Schlick's Fresnel. Dielectric: F0 = min(f0_ior * specular
// colour, 1) * specular with f0_ior = ((ior - 1) / (ior + 1))^2 (0.04 at IOR 1.5),
// F90 = specular, diffuse weighted by 1 - max(F); metal: F0 = base colour, F90 = 1; the two mixed by
// metalness. Returns f * (n.l) for unit n, l, v (0 below the horizon).
struct Brdf {
    vec3 base;        // base colour
    float metallic;
    float alpha;      // roughness squared
    vec3 f0_dielectric;
    float specular;   // dielectric F90 and weight
};

Brdf brdf_inputs(vec3 base, float metallic, float roughness, vec3 specular_color, float specular, float f0_ior) {
    Brdf b;
    b.base = base;
    b.metallic = clamp(metallic, 0.0, 1.0);
    float r = clamp(roughness, 0.0, 1.0);
    b.alpha = r * r;
    b.f0_dielectric = min(vec3(f0_ior) * specular_color, vec3(1.0)) * specular;
    b.specular = specular;
    return b;
}

// The BRDF with the dielectric's and the metal's specular lobes scaled by `scale_d` and
// `scale_m` (multiple-scattering energy compensation, include/environment.glsl); brdf_gltf below
// is the specification's, unscaled.
vec3 brdf_gltf_scaled(Brdf b, vec3 n, vec3 l, vec3 v, vec3 scale_d, vec3 scale_m) {
    float ndl = dot(n, l);
    if (ndl <= 0.0) {
        return vec3(0.0);
    }
    float ndv = abs(dot(n, v));
    vec3 h = normalize(l + v);
    float ndh = max(dot(n, h), 0.0);
    float vdh = abs(dot(v, h));
    float a2 = max(b.alpha * b.alpha, 1e-7);
    float dd = ndh * ndh * (a2 - 1.0) + 1.0;
    float d = a2 * 0.318309886 / (dd * dd);  // a2 / (pi dd^2)
    float vis = 1.0 / ((ndl + sqrt(a2 + (1.0 - a2) * ndl * ndl)) * (ndv + sqrt(a2 + (1.0 - a2) * ndv * ndv)));
    // (1 - v·h)^5 by multiplication: pow is exp2(5 log2 x), two polynomial evaluations per
    // pixel on a CPU rasteriser.
    float w1 = 1.0 - vdh;
    float w2 = w1 * w1;
    float w = w2 * w2 * w1;
    vec3 f_dielectric = b.f0_dielectric + (vec3(b.specular) - b.f0_dielectric) * w;
    vec3 f_metal = b.base + (vec3(1.0) - b.base) * w;
    float dv = d * vis;
    vec3 dielectric = (1.0 - max(f_dielectric.r, max(f_dielectric.g, f_dielectric.b))) * b.base * 0.318309886
                    + f_dielectric * dv * scale_d;
    vec3 metal = f_metal * dv * scale_m;
    return mix(dielectric, metal, b.metallic) * ndl;
}

vec3 brdf_gltf(Brdf b, vec3 n, vec3 l, vec3 v) {
    return brdf_gltf_scaled(b, n, l, v, vec3(1.0), vec3(1.0));
}

// KHR_materials_clearcoat's layer: the specification's specular_brdf (D V, no Fresnel) on the
// coat's normal nc with alpha = clearcoat roughness^2, times (nc.l); 0 below the coat's horizon.
float coat_brdf_cos(vec3 nc, vec3 l, vec3 v, float alpha) {
    float ndl = dot(nc, l);
    if (ndl <= 0.0) {
        return 0.0;
    }
    float ndv = abs(dot(nc, v));
    float ndh = max(dot(nc, normalize(l + v)), 0.0);
    float a2 = max(alpha * alpha, 1e-7);
    float dd = ndh * ndh * (a2 - 1.0) + 1.0;
    float d = a2 * 0.318309886 / (dd * dd);
    float vis = 1.0 / ((ndl + sqrt(a2 + (1.0 - a2) * ndl * ndl)) * (ndv + sqrt(a2 + (1.0 - a2) * ndv * ndv)));
    return d * vis * ndl;
}

// KHR_materials_sheen's lobe with a white colour: the "Charlie" distribution (Estevez and Kulla
// 2017) D = (2 + 1/a) sin(h)^(1/a) / (2 pi) and their visibility
// V = 1 / ((1 + L(n.v) + L(n.l)) 4 (n.v)(n.l)), with the extension's fits of L, a = roughness^2;
// times (n.l); 0 below the horizon.
float sheen_l(float x, float a) {
    float t = (1.0 - a) * (1.0 - a);
    float pa = mix(21.5473, 25.3245, t);
    float pb = mix(3.82987, 3.32435, t);
    float pc = mix(0.19823, 0.16801, t);
    float pd = mix(-1.97760, -1.27393, t);
    float pe = mix(-4.32054, -4.85967, t);
    return pa / (1.0 + pb * pow(x, pc)) + pd * x + pe;
}

float sheen_lambda(float c, float a) {
    return abs(c) < 0.5 ? exp(sheen_l(c, a)) : exp(2.0 * sheen_l(0.5, a) - sheen_l(1.0 - c, a));
}

float sheen_brdf_cos(vec3 n, vec3 l, vec3 v, float roughness) {
    float ndl = dot(n, l);
    if (ndl <= 0.0) {
        return 0.0;
    }
    float ndv = max(abs(dot(n, v)), 1e-4);
    float a = max(roughness * roughness, 1e-6);
    float ndh = dot(n, normalize(l + v));
    float sin2h = max(1.0 - ndh * ndh, 0.0);
    float d = (2.0 + 1.0 / a) * pow(sin2h, 0.5 / a) * 0.159154943;
    float vis = 1.0 / ((1.0 + sheen_lambda(ndv, a) + sheen_lambda(ndl, a)) * (4.0 * ndv * ndl));
    return d * vis * ndl;
}

// The coat's weight in fresnel_coat (KHR_materials_clearcoat): clearcoat x Schlick's Fresnel of
// the coat's F0 at the view, f0 + (1 - f0)(1 - |nc.v|)^5. The layers below are scaled by one
// minus it.
float coat_weight(float clearcoat, float f0, vec3 nc, vec3 v) {
    float w1 = 1.0 - abs(dot(nc, v));
    float w2 = w1 * w1;
    return clearcoat * (f0 + (1.0 - f0) * w2 * w2 * w1);
}

// The diffuse reflectance a light map's irradiance is multiplied with: the dielectric lobe's
// base colour / pi, weighted like the live diffuse term at normal incidence.
vec3 brdf_diffuse(Brdf b) {
    float f = max(b.f0_dielectric.r, max(b.f0_dielectric.g, b.f0_dielectric.b));
    return (1.0 - b.metallic) * (1.0 - f) * b.base * 0.318309886;
}

#endif
