// The environment as a light for every lit material (image-based lighting): the split sum
// (Karis 2013, "Real Shading in Unreal Engine 4") of the glTF BRDF of include/scene.glsl.
// - Specular: the prefiltered cube (ibl_prefilter.comp) along r = reflect(-v, n) at the mip of
//   the perceptual roughness (lod = roughness x (mips - 1)), times the lobe's directional albedo
//   F0 A + F90 B from the DFG table (ibl_dfg.comp), per lobe (the dielectric's F0 and F90, the
//   metal's base colour and 1); with ENERGY_COMPENSATION times 1 + F0 (1 / (A + B) - 1) for the
//   energy that single scattering loses (Fdez-Aguera 2019; Filament's form), a factor of the view
//   alone that the punctual lights' specular lobes take too.
// - Diffuse: the irradiance cube (ibl_irradiance.comp) along n times base / pi and the glTF diffuse weight 1 - max F integrated over the view's lobe,
//   (1 - F0) - (F90 - F0) C (the table's third term).
// The CPU truth of the whole term is engine/reference/ibl.rs `shade_environment`.
#ifndef TEXMAP_ENVIRONMENT_GLSL
#define TEXMAP_ENVIRONMENT_GLSL

#include "ibl.glsl"
#include "box_projection.glsl"

layout(set = 0, binding = 23) uniform samplerCube ibl_specular;
layout(set = 0, binding = 24) uniform sampler2D ibl_dfg;
layout(set = 0, binding = 25) uniform samplerCube ibl_irradiance;
// 1: the specular lobes get the multiple-scattering energy compensation; 0: the specification's
// single-scattering BRDF exactly.
layout(constant_id = 23) const int ENERGY_COMPENSATION = 1;

struct EnvironmentLight {
    vec3 specular;
    vec3 diffuse;
    // The energy compensation of the dielectric's and the metal's specular lobes at this view
    // (1 without it), for the punctual lights' BRDF too.
    vec3 scale_d;
    vec3 scale_m;
};

// Irradiance at unit normal n.
vec3 environment_irradiance(vec3 n) {
    return textureLod(ibl_irradiance, n, 0.0).rgb;
}

// The specular lookup direction of the reflected ray r at p: r itself for a static environment
// (infinitely far), box-projected for an environment probe. The irradiance stays along n: it
// integrates a whole hemisphere, which no single corrected direction stands for.
vec3 environment_direction(EnvironmentProbe probe, vec3 p, vec3 r) {
    if (probe.center.w > 0.5) {
        return box_project(p, r, probe.box_min.xyz, probe.box_max.xyz, probe.center.xyz);
    }
    return r;
}

// The environment's light at p (world), unit normal n, unit direction toward the eye v.
// The DFG table's terms (A, B, C) at unit n, v and perceptual roughness r (columns at n.v = u^2:
// ibl_dfg.comp).
vec3 environment_dfg(vec3 n, vec3 v, float r) {
    float ndv = clamp(dot(n, v), 1e-4, 1.0);
    float size = float(textureSize(ibl_dfg, 0).x);
    return textureLod(ibl_dfg, (vec2(sqrt(ndv), r) * (size - 1.0) + 0.5) / size, 0.0).rgb;
}

// The prefiltered radiance along n's reflection of v at p, at the mip of perceptual roughness r.
vec3 environment_prefiltered(vec3 n, vec3 v, float r, vec3 p, EnvironmentProbe probe) {
    float lod = r * float(textureQueryLevels(ibl_specular) - 1);
    return textureLod(ibl_specular, environment_direction(probe, p, reflect(-v, n)), lod).rgb;
}

EnvironmentLight environment_light(Brdf b, float roughness, vec3 n, vec3 v, vec3 p, EnvironmentProbe probe) {
    float r = clamp(roughness, 0.0, 1.0);
    vec3 dfg = environment_dfg(n, v, r);
    vec3 radiance = environment_prefiltered(n, v, r, p, probe);
    vec3 spec_d = b.f0_dielectric * dfg.x + b.specular * dfg.y;
    vec3 spec_m = b.base * dfg.x + dfg.y;
    EnvironmentLight o;
    o.scale_d = vec3(1.0);
    o.scale_m = vec3(1.0);
    if (ENERGY_COMPENSATION != 0) {
        float inv_e = 1.0 / max(dfg.x + dfg.y, 1e-4) - 1.0;
        o.scale_d = 1.0 + b.f0_dielectric * inv_e;
        o.scale_m = 1.0 + b.base * inv_e;
        spec_d *= o.scale_d;
        spec_m *= o.scale_m;
    }
    float f0 = max(b.f0_dielectric.r, max(b.f0_dielectric.g, b.f0_dielectric.b));
    float weight = (1.0 - f0) - (b.specular - f0) * dfg.z;
    o.specular = radiance * mix(spec_d, spec_m, b.metallic);
    o.diffuse = environment_irradiance(n) * b.base * (0.318309886 * weight * (1.0 - b.metallic));
    return o;
}

// KHR_materials_clearcoat's layer lit by the environment: the prefiltered radiance along the
// coat's reflected ray at its roughness's mip, times the coat lobe's directional albedo A + B
// from the DFG table (the layer has no Fresnel of its own: fresnel_coat weighs it, forward.frag).
vec3 environment_coat(float roughness, vec3 nc, vec3 v, vec3 p, EnvironmentProbe probe) {
    float r = clamp(roughness, 0.0, 1.0);
    vec3 dfg = environment_dfg(nc, v, r);
    return environment_prefiltered(nc, v, r, p, probe) * (dfg.x + dfg.y);
}

#endif
