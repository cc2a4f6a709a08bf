// The material stage of the lighting pass: a Surface built from the material's features.
//
// Each feature is one include under material/ defining `feature_<name>(inout Surface)`, and one
// bit in config.glsl. MATERIAL_FEATURES is a specialisation constant, so the branches below fold
// when the pipeline is created: a material without a normal map runs no normal-map code and
// fetches no normal texture (engine/passes/material.rs picks the bits per material, and the
// pipeline cache holds one pipeline per feature set in use).
//
// The including stage declares the inputs the features read: the material values (M), the
// material block (DRAW_MATERIAL, for what the values do not carry), the push constants
// (pc.model), the interpolants (v_world, v_uv, v_tangent, v_tex01 .. v_tex8) and the material
// textures.
#ifndef TEXMAP_MATERIAL_GLSL
#define TEXMAP_MATERIAL_GLSL

layout(constant_id = 15) const int MATERIAL_FEATURES = 0;
#define HAS_FEATURE(bit) ((MATERIAL_FEATURES & (1 << (bit))) != 0)

struct Surface {
    vec4 base;        // base colour: factor x vertex colour x features (alpha included)
    vec3 n;           // shading normal (world), facing the viewer's side
    vec3 ng;          // geometric normal (world), facing the viewer's side
    float occlusion;  // ambient occlusion (1: none)
    vec3 emissive;    // emitted radiance
    float metallic;   // metalness
    float roughness;  // perceptual roughness
    vec3 specular_color;  // KHR_materials_specular colour
    float specular;   // KHR_materials_specular strength
    vec3 irradiance;  // the baked lights' irradiance from the light map (light-mapped only)
    float clearcoat;  // KHR_materials_clearcoat factor (0: no coat)
    float clearcoat_roughness;
    float clearcoat_f0;
    vec3 clearcoat_n; // the coat's shading normal (world)
    vec3 sheen_color; // KHR_materials_sheen colour (0: no sheen)
    float sheen_roughness;
};

#include "material/parallax.glsl"
// A texture's coordinates after the parallax shift (zero without parallax), and a lookup there
// with the unshifted coordinates' derivatives (the shift is not smooth across the quad); without
// parallax the plain lookup.
#define TEXCOORD(c) ((c) + parallax_shift)
#define SAMPLE(tex, c) (PARALLAX_MODE == 0 ? texture(tex, c) : textureGrad(tex, TEXCOORD(c), dFdx(c), dFdy(c)))

// Coordinates of texture slot `slot` computed in the fragment stage: the slots from
// TEX_CLEARCOAT on, for which the textured vertex stage's outputs are full
// (include/draw_values.glsl). The UV set and transform are read from the material block, unless
// FEATURE_FRAGMENT_UV0 says every such texture reads TEXCOORD_0 untransformed.
vec2 fragment_uv(int slot) {
    if (HAS_FEATURE(FEATURE_FRAGMENT_UV0)) {
        return v_uv.xy;
    }
    vec2 uv = DRAW_MATERIAL.tex_coords[slot / 4][slot % 4] > 0.5 ? v_uv.zw : v_uv.xy;
    return vec2(dot(DRAW_MATERIAL.uv_xform[slot * 2].xyz, vec3(uv, 1.0)),
                dot(DRAW_MATERIAL.uv_xform[slot * 2 + 1].xyz, vec3(uv, 1.0)));
}

#include "material/base_color_map.glsl"
#include "material/checker.glsl"
#include "material/alpha_test.glsl"
#include "material/alpha_to_coverage.glsl"
#include "material/normal_map.glsl"
#include "material/occlusion_map.glsl"
#include "material/emissive_map.glsl"
#include "material/metal_rough_map.glsl"
#include "material/specular_map.glsl"
#include "material/specular_color_map.glsl"
#include "material/bump_map.glsl"
#include "material/light_map.glsl"
#include "material/specular_aa.glsl"
#include "material/clearcoat.glsl"
#include "material/sheen.glsl"

// The base colour and coverage: may discard (alpha test).
Surface material_color(vec4 factor) {
    Surface s;
    s.base = factor;
    if (HAS_FEATURE(FEATURE_BASE_COLOR_MAP)) {
        feature_base_color_map(s);
    }
    if (HAS_FEATURE(FEATURE_CHECKER)) {
        feature_checker(s);
    }
    if (HAS_FEATURE(FEATURE_ALPHA_TO_COVERAGE)) {
        feature_alpha_to_coverage(s);
    } else if (HAS_FEATURE(FEATURE_ALPHA_TEST)) {
        feature_alpha_test(s);
    }
    s.occlusion = 1.0;
    s.emissive = vec3(0.0);
    return s;
}

// The shading inputs: normals (the geometric normal `n`, already facing the viewer; bump
// mapping perturbs it, then a normal map replaces it), occlusion, emission, the BRDF's
// parameters and the light map.
void material_shading(inout Surface s, vec3 n, vec3 emissive_factor) {
    s.n = n;
    s.ng = n;
    if (HAS_FEATURE(FEATURE_BUMP_MAP)) {
        feature_bump_map(s);
    }
    if (HAS_FEATURE(FEATURE_NORMAL_MAP)) {
        feature_normal_map(s);
    }
    s.metallic = M.specular.a;
    s.roughness = M.params2.x;
    s.specular_color = M.specular.rgb;
    s.specular = M.params2.z;
    if (HAS_FEATURE(FEATURE_METAL_ROUGH_MAP)) {
        feature_metal_rough_map(s);
    }
    if (HAS_FEATURE(FEATURE_SPECULAR_MAP)) {
        feature_specular_map(s);
    }
    if (HAS_FEATURE(FEATURE_SPECULAR_COLOR_MAP)) {
        feature_specular_color_map(s);
    }
    if (HAS_FEATURE(FEATURE_SPECULAR_AA)) {
        feature_specular_aa(s);
    }
    s.clearcoat = 0.0;
    s.clearcoat_roughness = 0.0;
    s.clearcoat_f0 = 0.04;
    s.clearcoat_n = s.ng;
    if (HAS_FEATURE(FEATURE_CLEARCOAT)) {
        feature_clearcoat(s);
        if (HAS_FEATURE(FEATURE_CLEARCOAT_MAP)) {
            feature_clearcoat_map(s);
        }
        if (HAS_FEATURE(FEATURE_CLEARCOAT_ROUGHNESS_MAP)) {
            feature_clearcoat_roughness_map(s);
        }
        if (HAS_FEATURE(FEATURE_CLEARCOAT_NORMAL_MAP)) {
            feature_clearcoat_normal_map(s);
        }
    }
    s.sheen_color = vec3(0.0);
    s.sheen_roughness = 0.0;
    if (HAS_FEATURE(FEATURE_SHEEN)) {
        feature_sheen(s);
        if (HAS_FEATURE(FEATURE_SHEEN_COLOR_MAP)) {
            feature_sheen_color_map(s);
        }
        if (HAS_FEATURE(FEATURE_SHEEN_ROUGHNESS_MAP)) {
            feature_sheen_roughness_map(s);
        }
    }
    s.irradiance = vec3(0.0);
    if (HAS_FEATURE(FEATURE_LIGHT_MAP)) {
        feature_light_map(s);
    }
    s.emissive = emissive_factor;
    if (HAS_FEATURE(FEATURE_OCCLUSION_MAP)) {
        feature_occlusion_map(s);
    }
    if (HAS_FEATURE(FEATURE_EMISSIVE_MAP)) {
        feature_emissive_map(s);
    }
}

// The fragment's output alpha: the base alpha when blended, the sample coverage with alpha to
// coverage, else opaque.
float material_alpha(Surface s) {
    return HAS_FEATURE(FEATURE_ALPHA_BLEND) || HAS_FEATURE(FEATURE_ALPHA_TO_COVERAGE) ? s.base.a : 1.0;
}

#endif
