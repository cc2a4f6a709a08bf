#version 460
// @variant shadow SHADOWS=1
// @variant textured TEXTURED=1
// @variant shadow_textured SHADOWS=1 TEXTURED=1
// @variant ibl IBL=1
// @variant shadow_ibl SHADOWS=1 IBL=1
// @variant textured_ibl TEXTURED=1 IBL=1
// @variant shadow_textured_ibl SHADOWS=1 TEXTURED=1 IBL=1
// @variant coverage COVERAGE=1
// @variant shadow_coverage SHADOWS=1 COVERAGE=1
// @variant textured_coverage TEXTURED=1 COVERAGE=1
// @variant shadow_textured_coverage SHADOWS=1 TEXTURED=1 COVERAGE=1
// @variant ibl_coverage IBL=1 COVERAGE=1
// @variant shadow_ibl_coverage SHADOWS=1 IBL=1 COVERAGE=1
// @variant textured_ibl_coverage TEXTURED=1 IBL=1 COVERAGE=1
// @variant shadow_textured_ibl_coverage SHADOWS=1 TEXTURED=1 IBL=1 COVERAGE=1
// The lighting pass. What the surface is comes from the material stage (include/material.glsl:
// one specialised pipeline per feature set, so untaken features cost nothing, not even on
// lavapipe, which runs both sides of a runtime branch); how it is lit is below.
#include "scene.glsl"
#include "display.glsl"
// IBL: the environment lights every material (include/environment.glsl) in place of the
// constant ambient.
#ifdef IBL
#include "environment.glsl"
#endif
// COVERAGE: the variant of alpha-tested materials in a multisampled frame, which writes the
// fragment's sample mask (include/material/alpha_to_coverage.glsl); the others never write it,
// so their depth tests may run early.
#ifdef COVERAGE
layout(constant_id = 28) const int MSAA_SAMPLES = 4;
#endif

layout(location = 0) in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 4) in vec4 v_color;
// TEXTURED (forward.vert): the texture coordinates and tangents. Without it the stage declares
// none of them (a declared input costs on lavapipe even unread) and the material features that
// read them are never enabled (engine/passes/material.rs `Feature::textured`); the names stay
// defined so that every feature compiles in both variants.
#ifdef TEXTURED
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec4 v_uv;
layout(location = 5) in vec4 v_tex01;  // transformed UVs of the base (xy) and normal (zw) textures
layout(location = 6) in vec4 v_tex23;  // occlusion (xy) and emissive (zw)
layout(location = 7) in vec4 v_tex45;  // metallic-roughness (xy) and specular (zw)
layout(location = 8) in vec4 v_tex67;  // specular colour (xy) and height (zw)
layout(location = 9) in vec2 v_tex8;   // light map
#else
const vec4 v_tangent = vec4(0.0, 0.0, 0.0, 1.0);
const vec4 v_uv = vec4(0.0);
const vec4 v_tex01 = vec4(0.0);
const vec4 v_tex23 = vec4(0.0);
const vec4 v_tex45 = vec4(0.0);
const vec4 v_tex67 = vec4(0.0);
const vec2 v_tex8 = vec2(0.0);
#endif
#ifdef SHADOWS
// The first shadow slots' coordinates (forward.vert, include/shadow.glsl): as many slots as the
// vertex stage writes (its VERTEX_SHADOW_SLOTS_WRITTEN, at most VERTEX_SHADOW_SLOTS), the inputs
// sized by it (one slot's at least).
layout(constant_id = 21) const int VERTEX_SHADOW_SLOTS_READ = VERTEX_SHADOW_SLOTS;
const int VERTEX_SHADOW_SLOT_DECL = VERTEX_SHADOW_SLOTS_READ > 0 ? VERTEX_SHADOW_SLOTS_READ : 1;
layout(location = 26) in vec4 v_shadow_clip[2 * VERTEX_SHADOW_SLOT_DECL];
layout(location = 30) in vec4 v_shadow_axis;
#endif

layout(set = 0, binding = 0) uniform Frame { FrameUniforms u; };
layout(set = 0, binding = 1) uniform Materials { Material draw_material; };  // this draw's (scene/gpu.rs)
layout(set = 0, binding = 2) uniform sampler2D base_tex;
layout(set = 0, binding = 3) uniform sampler2D normal_tex;
layout(set = 0, binding = 4) uniform sampler2D occlusion_tex;
layout(set = 0, binding = 5) uniform sampler2D emissive_tex;
layout(set = 0, binding = 18) uniform sampler2D metal_rough_tex;
layout(set = 0, binding = 19) uniform sampler2D specular_tex;
layout(set = 0, binding = 20) uniform sampler2D specular_color_tex;
layout(set = 0, binding = 21) uniform sampler2D height_tex;
layout(set = 0, binding = 22) uniform sampler2D light_map_tex;
layout(set = 0, binding = 26) uniform sampler2D clearcoat_tex;
layout(set = 0, binding = 27) uniform sampler2D clearcoat_roughness_tex;
layout(set = 0, binding = 28) uniform sampler2D clearcoat_normal_tex;
layout(set = 0, binding = 29) uniform sampler2D sheen_color_tex;
layout(set = 0, binding = 31) uniform sampler2D sheen_roughness_tex;  // (30: forward.vert's Instances)
layout(push_constant) uniform Push {
    mat4 model;
    uint material;
    float handedness;
    uint face;
    float exposure;  // DISPLAY: the display transform's exposure
} pc;
#define DRAW_MATERIAL draw_material
#define DRAW_FRAME u
#define DRAW_EXPOSURE pc.exposure
#include "draw_values.glsl"

layout(location = 0) out vec4 out_color;

// Light counts per kind, fixed when the pipeline is created (the lights in the uniform block are
// sorted by kind). Constant trip counts let the driver unroll the loops and read each light at a
// constant offset; on lavapipe a loop over a count read from the uniform block costs about
// three times the rest of the shader.
layout(constant_id = 0) const int NUM_DIRECTIONAL = 1;
layout(constant_id = 1) const int NUM_POINT = 0;
layout(constant_id = 2) const int NUM_SPOT = 0;
// Shadow filter, kernel (PCF size or Poisson taps), bias mode (include/shadow.glsl) and debug
// view (0 lit, 1 shadow visibility, 2 normals, 3 depth, 4 unlit, 5 texture coordinates, 6 and 7
// the environment's specular and diffuse terms alone, IBL variants only); then, per shadow slot k, the index in the
// kind-sorted light array of the light it shadows (-1: none) and whether that is a point light.
layout(constant_id = 3) const int FILTER = 1;
layout(constant_id = 4) const int KERNEL = 3;
layout(constant_id = 5) const int BIAS = 3;
layout(constant_id = 6) const int VIEW = 0;
layout(constant_id = 7) const int SHADOW_LIGHT0 = -1;
layout(constant_id = 8) const int SHADOW_LIGHT1 = -1;
layout(constant_id = 9) const int SHADOW_LIGHT2 = -1;
layout(constant_id = 10) const int SHADOW_LIGHT3 = -1;
layout(constant_id = 11) const int SHADOW_CUBE0 = 0;
layout(constant_id = 12) const int SHADOW_CUBE1 = 0;
layout(constant_id = 13) const int SHADOW_CUBE2 = 0;
layout(constant_id = 14) const int SHADOW_CUBE3 = 0;
// Per shadow slot: its cascades (0: not cascaded; engine/view/cascades.rs).
layout(constant_id = 24) const int SHADOW_CASCADES0 = 0;
layout(constant_id = 25) const int SHADOW_CASCADES1 = 0;
layout(constant_id = 26) const int SHADOW_CASCADES2 = 0;
layout(constant_id = 27) const int SHADOW_CASCADES3 = 0;
// Bit i: sorted light i is baked into the light maps, so light-mapped materials skip it (folded
// at pipeline creation like the light counts).
layout(constant_id = 16) const int BAKED_LIGHTS = 0;
// 1: the pass writes the display image with the display transform applied (include/display.glsl,
// exposure pc.exposure, include/draw_values.glsl); 0: the linear (HDR) image.
layout(constant_id = 17) const int DISPLAY = 0;
// 0: the glTF BRDF; 1: Lambert diffuse only (a peer-matched setting, engine/view/mod.rs Shading).
layout(constant_id = 18) const int SHADING = 0;
#ifdef IBL
// The specular lobes' energy compensation at this fragment's view (include/environment.glsl).
vec3 spec_scale_d = vec3(1.0);
vec3 spec_scale_m = vec3(1.0);
#endif
// The draw's material factors (include/draw_values.glsl), read once at the top of main.
MaterialValues draw_values;
#define M draw_values
#include "material.glsl"

// KHR_materials_clearcoat at this fragment (include/material/clearcoat.glsl): the coat's weight
// clearcoat * Fc(nc.v) (0 without the feature), its normal and its alpha (roughness squared).
float coat_w = 0.0;
vec3 coat_n = vec3(0.0, 0.0, 1.0);
float coat_alpha = 0.0;
// KHR_materials_sheen at this fragment (include/material/sheen.glsl): its colour, roughness, the
// colour's largest component and the layers' albedo scaling at the view, 1 - max E(n.v).
vec3 sheen_color = vec3(0.0);
float sheen_rough = 0.0;
float sheen_max = 0.0;
float sheen_scale_v = 1.0;
vec3 reflectance(Brdf b, vec3 n, vec3 l, vec3 v) {
#ifdef IBL
    vec3 f = SHADING == 1 ? b.base * (0.318309886 * max(dot(n, l), 0.0))
                          : brdf_gltf_scaled(b, n, l, v, spec_scale_d, spec_scale_m);
#else
    vec3 f = SHADING == 1 ? b.base * (0.318309886 * max(dot(n, l), 0.0)) : brdf_gltf(b, n, l, v);
#endif
    if (HAS_FEATURE(FEATURE_SHEEN)) {
        // The sheen's lobe over the material, which keeps what the lobe's albedo leaves.
        float scale = max(min(sheen_scale_v, 1.0 - sheen_max * sheen_albedo(max(dot(n, l), 0.0), sheen_rough)), 0.0);
        f = f * scale + sheen_color * sheen_brdf_cos(n, l, v, sheen_rough);
    }
    if (HAS_FEATURE(FEATURE_CLEARCOAT)) {
        // fresnel_coat: the material under the coat, the coat's lobe over it.
        f = f * (1.0 - coat_w) + vec3(coat_w * coat_brdf_cos(coat_n, l, v, coat_alpha));
    }
    return f;
}
vec4 display(vec4 c) {
    return DISPLAY != 0 ? display_encode(c, draw_exposure()) : c;
}
#define LIVE(i) (!HAS_FEATURE(FEATURE_LIGHT_MAP) || (BAKED_LIGHTS & (1 << (i))) == 0)

#ifdef SHADOWS
// Slot k: comparison sampler, raw depth (PCSS) and cube at bindings 6 + 3k, 7 + 3k, 8 + 3k; the
// kind a slot does not use holds a 1x1 placeholder (but a cube slot's raw depth is its cube's
// faces, below). 2D maps are arrays: one layer, or one per cascade of a cascaded slot.
layout(set = 0, binding = 6) uniform sampler2DArrayShadow shadow_cmp0;
layout(set = 0, binding = 7) uniform sampler2DArray shadow_depth0;
layout(set = 0, binding = 8) uniform samplerCubeShadow shadow_cube0;
layout(set = 0, binding = 9) uniform sampler2DArrayShadow shadow_cmp1;
layout(set = 0, binding = 10) uniform sampler2DArray shadow_depth1;
layout(set = 0, binding = 11) uniform samplerCubeShadow shadow_cube1;
layout(set = 0, binding = 12) uniform sampler2DArrayShadow shadow_cmp2;
layout(set = 0, binding = 13) uniform sampler2DArray shadow_depth2;
layout(set = 0, binding = 14) uniform samplerCubeShadow shadow_cube2;
layout(set = 0, binding = 15) uniform sampler2DArrayShadow shadow_cmp3;
layout(set = 0, binding = 16) uniform sampler2DArray shadow_depth3;
layout(set = 0, binding = 17) uniform samplerCubeShadow shadow_cube3;
// A cube slot's raw depth (the PCSS blocker search) is read through the slot's 2D-array binding
// (shadow_depthK), which then holds the cube's six faces as layers: a 2D slot and a cube slot
// never need both, and a binding each would pass the 32 descriptors a push-descriptor set may
// hold (maxPushDescriptors is 32 on lavapipe and on common desktop drivers).

// The raw depth of a cube, bound as its six layers, along direction t: the face and its
// coordinates by the Vulkan specification's cube-map face selection table (faces +X -X +Y -Y +Z
// -Z as layers 0..5).
float cube_raw_depth(sampler2DArray faces, vec3 t) {
    vec3 a = abs(t);
    float layer;
    vec2 sc;
    float ma;
    if (a.x >= a.y && a.x >= a.z) {
        layer = t.x >= 0.0 ? 0.0 : 1.0;
        sc = vec2(t.x >= 0.0 ? -t.z : t.z, -t.y);
        ma = a.x;
    } else if (a.y >= a.z) {
        layer = t.y >= 0.0 ? 2.0 : 3.0;
        sc = vec2(t.x, t.y >= 0.0 ? t.z : -t.z);
        ma = a.y;
    } else {
        layer = t.z >= 0.0 ? 4.0 : 5.0;
        sc = vec2(t.z >= 0.0 ? t.x : -t.x, -t.y);
        ma = a.z;
    }
    return textureLod(faces, vec3(0.5 * (sc / ma + 1.0), layer), 0.0).r;
}

// A cube's stored depth for distance `ma` along the face's axis, and back.
float cube_depth(int k, float ma) {
    float n = u.shadows[k].axis.w;
    float f = u.shadows[k].params2.w;
    return f / (f - n) * (1.0 - n / max(ma, n));
}
float cube_distance(int k, float z) {
    float n = u.shadows[k].axis.w;
    float f = u.shadows[k].params2.w;
    return n / max(1.0 - z * (f - n) / f, 1e-6);
}
float max3(vec3 a) {
    return max(a.x, max(a.y, a.z));
}

// One comparison of the receiver point q (relative to the light) moved by `d` across the light's
// direction: the moved point's own face and depth (a tap may cross into another face).
float cube_tap(int k, samplerCubeShadow cube, vec3 q, vec3 d, float bias) {
    vec3 t = q + d;
    return texture(cube, vec4(t, cube_depth(k, max3(abs(t))) - bias));
}

// A point light's cube (engine/scene/cube.rs): the face the direction selects stores
// far / (far - near) * (1 - near / ma), ma the distance along the face's axis. Filters: the
// hardware 2x2 comparison (and nearest); PCF, Poisson and PCSS take their taps on a disc in the
// receiver's plane, each with the hardware comparison, spaced in texels of the receiver's face
// (the spot's kernels, on the sphere of directions). PCSS's light size is the light's width
// in world units.
float cube_visibility(int k, samplerCubeShadow cube, sampler2DArray cube_depth_map, vec3 p, vec3 ng) {
    vec3 r = p - u.shadows[k].light.xyz;
    vec3 a = abs(r);
    float ma = max(a.x, max(a.y, a.z));
    vec3 axis = a.x >= a.y && a.x >= a.z ? vec3(sign(r.x), 0.0, 0.0)
              : (a.y >= a.z ? vec3(0.0, sign(r.y), 0.0) : vec3(0.0, 0.0, sign(r.z)));
    float texel = u.shadows[k].params.x * ma;
    float offset = 0.0;
    if (BIAS == BIAS_NORMAL_OFFSET) {
        offset = u.shadows[k].params.y * texel;
    } else if (BIAS == BIAS_AUTO) {
        float c = clamp(dot(ng, axis), -1.0, 1.0);
        offset = 1.41421356 * texel * (u.shadows[k].params2.x + 1.0) * sqrt(max(1.0 - c * c, 0.0));
    }
    vec3 q = r + ng * offset;
    vec3 aq = abs(q);
    float mq = max(aq.x, max(aq.y, aq.z));
    float n = u.shadows[k].axis.w;
    float f = u.shadows[k].params2.w;
    if (mq >= f) {
        return 1.0;
    }
    float z = f / (f - n) * (1.0 - n / max(mq, n));
    float bias = BIAS == BIAS_AUTO ? 8.0 * u.shadows[k].params.z : 0.0;
    if (FILTER == FILTER_NEAREST || FILTER == FILTER_HARDWARE) {
        return texture(cube, vec4(q, z - bias));
    }
    // The disc in the receiver's own plane (so that a tap's reference depth is that of the
    // surface it lands on: a disc across the light's direction would put half the taps of a
    // plane seen at an angle behind it), one receiver-face texel (texel · mq world units at the
    // receiver) a unit.
    vec3 tx = normalize(cross(abs(ng.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0), ng));
    vec3 ty = cross(ng, tx);
    float unit = u.shadows[k].params.x * mq;
    if (FILTER == FILTER_PCF) {
        float h = float(KERNEL - 1) * 0.5;
        float sum = 0.0;
        for (int j = 0; j < KERNEL; ++j) {
            for (int i = 0; i < KERNEL; ++i) {
                sum += cube_tap(k, cube, q, (tx * (float(i) - h) + ty * (float(j) - h)) * unit, bias);
            }
        }
        return sum / float(KERNEL * KERNEL);
    }
    float spin = 6.2831853 * ign(gl_FragCoord.xy);
    mat2 rot = mat2(cos(spin), sin(spin), -sin(spin), cos(spin));
    float radius = u.shadows[k].params2.y * unit;
    if (FILTER == FILTER_PCSS) {
        // Blocker search over the cone from the receiver to the light's disc (width L): at the
        // receiver it spans L / 2 (a blocker anywhere between shadows within that), then the
        // penumbra w = L (d_r - d_b) / d_b at the receiver (Fernando 2005), distances along the
        // receiver's face axis.
        float light_size = u.shadows[k].params2.z;
        float search = 0.5 * light_size;
        float sum = 0.0;
        float count = 0.0;
        for (int i = 0; i < KERNEL; ++i) {
            vec2 o = rot * POISSON[i] * search;
            vec3 t = q + tx * o.x + ty * o.y;
            float d = cube_raw_depth(cube_depth_map, t);
            float zt = cube_depth(k, max3(abs(t)));
            if (d < zt - bias) {
                // The blocker's distance along this tap's axis, scaled to the receiver's.
                sum += cube_distance(k, d) * mq / max3(abs(t));
                count += 1.0;
            }
        }
        if (count == 0.0) {
            return 1.0;
        }
        float db = sum / count;
        radius = clamp(0.5 * light_size * (mq - db) / max(db, 1e-6), unit, 16.0 * unit);
    }
    float lit = 0.0;
    for (int i = 0; i < KERNEL; ++i) {
        vec2 o = rot * POISSON[i] * radius;
        lit += cube_tap(k, cube, q, tx * o.x + ty * o.y, bias);
    }
    return lit / float(KERNEL);
}

float linear_depth(int k, float z, bool spot) {
    float n = u.shadows[k].axis.w;
    float f = u.shadows[k].params2.w;
    // Spot (perspective, Vulkan depth 0..1) or directional (orthographic: linear already).
    return spot ? n * f / (f - z * (f - n)) : z;
}

// Visibility through slot k's 2D map at world position p with geometric normal ng (1 lit).
// `spot` (perspective) or not (a directional light's orthographic map) is a constant of the
// pipeline (the slot's light index against the light counts), so only one kind's code is kept.
// The first VERTEX_SHADOW_SLOTS_READ slots take their coordinates from the vertex stage (`k` is a
// constant, so the choice folds); ng is then normalize(v_normal), flipped on back faces.
// A cascaded slot reads layer `layer` with texel size `texel_size`, its map coordinates cascade
// 0's (the slot's matrix, from the vertex stage for the leading slots) through `xform`; other
// slots pass layer 0, the identity xform and their own texel.
float map_visibility(int k, sampler2DArrayShadow shadow_cmp, sampler2DArray shadow_depth, vec3 p, vec3 ng, bool spot,
                     float layer, vec4 xform, float texel_size, bool cascaded) {
    // A cascaded slot's vertex-stage coordinates are cascade 0's (the slot's matrix); `xform`
    // takes them to the fragment's cascade below, after the normal offset (all of it affine).
    bool vertex = k < VERTEX_SHADOW_SLOTS_READ;
    int kv = min(k, VERTEX_SHADOW_SLOT_DECL - 1);  // in range on the side not taken
    float ng_scale = (gl_FrontFacing ? 1.0 : -1.0) / length(v_normal);
    float texel = texel_size;
    if (spot) {
        float along = vertex ? v_shadow_axis[2 * kv] : dot(p - u.shadows[k].light.xyz, u.shadows[k].axis.xyz);
        texel *= max(along, 1e-4);
    }
    float offset = 0.0;
    if (BIAS == BIAS_NORMAL_OFFSET) {
        offset = u.shadows[k].params.y * texel;
    } else if (BIAS == BIAS_AUTO) {
        // The stored depth is measured along the light's axis (the light direction for a
        // directional light, the spot axis for a spot), so the slope that matters is the
        // receiver's tilt against that axis.
        float slope = vertex ? v_shadow_axis[2 * kv + 1] * ng_scale
                             : dot(ng, spot ? u.shadows[k].axis.xyz : u.shadows[k].light.xyz);
        float c = clamp(slope, -1.0, 1.0);
        offset = 1.41421356 * texel * (u.shadows[k].params2.x + 1.0) * sqrt(max(1.0 - c * c, 0.0));
    }
    vec4 clip = vertex ? v_shadow_clip[2 * kv] + (offset * ng_scale) * v_shadow_clip[2 * kv + 1]
                       : u.shadows[k].view_proj * vec4(p + ng * offset, 1.0);
    if (cascaded) {
        clip.xy = xform.xy * clip.xy + xform.zw;  // orthographic: w = 1
    }
    if (spot && clip.w <= 0.0) {
        return 1.0;
    }
    // An orthographic projection has w = 1 exactly.
    vec3 ndc = spot ? clip.xyz / clip.w : clip.xyz;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    float z = ndc.z;
    // Outside the light's frustum nothing was rendered: lit.
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0))) || z > 1.0 || z < 0.0) {
        return 1.0;
    }
    if (BIAS == BIAS_AUTO) {
        z -= 8.0 * u.shadows[k].params.z;
    }
    float size = u.shadows[k].params.w;
    if (FILTER == FILTER_NEAREST || FILTER == FILTER_HARDWARE) {
        return texture(shadow_cmp, vec4(uv, layer, z));
    }
    if (FILTER == FILTER_PCF) {
        // N x N nearest comparisons at uv + (i - h, j - h) / size, h = (N - 1) / 2: the texels
        // t0 .. t0 + N - 1 per axis, t0 = floor(uv size - h). Gathered two by two: a gather at the
        // corner between texels t and t + 1 compares the 2x2 block t, t + 1 (components x: (t,
        // t+1), y: (t+1, t+1), z: (t+1, t), w: (t, t) as (column, row)), so ceil(N/2)^2 gathers
        // replace N^2 taps, and a last odd column or row keeps only its first texels.
        float h = float(KERNEL - 1) * 0.5;
        vec2 t0 = floor(uv * size - h);
        float sum = 0.0;
        for (int bj = 0; bj < (KERNEL + 1) / 2; ++bj) {
            for (int bi = 0; bi < (KERNEL + 1) / 2; ++bi) {
                vec4 g = textureGather(shadow_cmp, vec3((t0 + vec2(2 * bi + 1, 2 * bj + 1)) / size, layer), z);
                bool col = 2 * bi + 1 < KERNEL;
                bool row = 2 * bj + 1 < KERNEL;
                sum += g.w + (col ? g.z : 0.0) + (row ? g.x : 0.0) + (col && row ? g.y : 0.0);
            }
        }
        return sum / float(KERNEL * KERNEL);
    }
    float a = 6.2831853 * ign(gl_FragCoord.xy);
    mat2 rot = mat2(cos(a), sin(a), -sin(a), cos(a));
    float radius = u.shadows[k].params2.y / size;
    if (FILTER == FILTER_PCSS) {
        // Blocker search over the light's footprint, then the penumbra estimate
        // w = light_size * (d_receiver - d_blocker) / d_blocker (Fernando 2005).
        float light_size = u.shadows[k].params2.z;
        float zr = linear_depth(k, z, spot);
        float sum = 0.0;
        float count = 0.0;
        for (int i = 0; i < KERNEL; ++i) {
            float d = textureLod(shadow_depth, vec3(uv + rot * POISSON[i] * light_size, layer), 0.0).r;
            if (d < z) {
                sum += linear_depth(k, d, spot);
                count += 1.0;
            }
        }
        if (count == 0.0) {
            return 1.0;
        }
        float zb = sum / count;
        radius = clamp(light_size * (zr - zb) / max(zb, 1e-6), 1.0 / size, 16.0 / size);
    }
    float lit = 0.0;
    for (int i = 0; i < KERNEL; ++i) {
        lit += texture(shadow_cmp, vec4(uv + rot * POISSON[i] * radius, layer, z));
    }
    return lit / float(KERNEL);
}

// The cascade (view depth along the fitted camera's axis) of world point p in slot k, -1 past the
// last; `t` is where p sits in the cascade's blend band (1 outside it, 0 at the cascade's end).
int cascade_of(int k, int count, vec3 p, out float t) {
    float d = dot(p - u.cascades[k].eye.xyz, u.cascades[k].forward.xyz);
    t = 1.0;
    for (int i = 0; i < count; ++i) {
        float end = u.cascades[k].ends[i / 4][i % 4];
        if (d <= end) {
            float start = i == 0 ? u.cascades[k].forward.w : u.cascades[k].ends[(i - 1) / 4][(i - 1) % 4];
            float band = u.cascades[k].eye.w * (end - start);
            t = band > 0.0 ? clamp((end - d) / band, 0.0, 1.0) : 1.0;
            return i;
        }
    }
    return -1;
}

// Cascade i of slot k: its xform and texel, one vec4 and one float read at the fragment's
// cascade (a mat4 per cascade read the same way cost lavapipe more; a chain of constant-index
// selects, more still).
float cascade_lookup(int k, sampler2DArrayShadow cmp, sampler2DArray depth, int i, vec3 p, vec3 ng) {
    vec4 xf = u.cascades[k].xform[i];
    float texel = u.cascades[k].texel[i / 4][i % 4];
    return map_visibility(k, cmp, depth, p, ng, false, float(i), xf, texel, true);
}

#define CASCADE_VISIBILITY(k, i, p, ng) cascade_lookup(k, shadow_cmp##k, shadow_depth##k, i, p, ng)

// A cascaded slot's visibility: its cascade's, blended into the next one's (the last one's into
// lit) across the band at the cascade's far end; lit past the last cascade.
#define CASCADED_VISIBILITY(k, p, ng) { \
    float t; \
    int i = cascade_of(k, SHADOW_CASCADES##k, p, t); \
    if (i < 0) { \
        slot_vis[k] = 1.0; \
    } else { \
        float vis = CASCADE_VISIBILITY(k, i, p, ng); \
        if (t < 1.0) { \
            float next = i + 1 < SHADOW_CASCADES##k ? CASCADE_VISIBILITY(k, i + 1, p, ng) : 1.0; \
            vis = mix(next, vis, t); \
        } \
        slot_vis[k] = vis; \
    } \
}

#define SLOT_VISIBILITY(k, p, ng) (SHADOW_CUBE##k != 0 ? cube_visibility(k, shadow_cube##k, shadow_depth##k, p, ng) \
    : map_visibility(k, shadow_cmp##k, shadow_depth##k, p, ng, SHADOW_LIGHT##k >= NUM_DIRECTIONAL + NUM_POINT, \
                     0.0, vec4(1.0, 1.0, 0.0, 0.0), u.shadows[k].params.x, false))
#endif

// Each slot's visibility, computed once per fragment before the light loops: the guards are
// specialization constants, so unused slots fold away. (Selecting the slot inside the loops, by
// comparing the loop index, ran every slot's filter on lavapipe: four times the taps.)
float slot_vis[4] = float[4](1.0, 1.0, 1.0, 1.0);

void compute_shadow_slots(vec3 p, vec3 ng) {
#ifdef SHADOWS
    if (SHADOW_LIGHT0 >= 0 && SHADOW_CASCADES0 > 0) CASCADED_VISIBILITY(0, p, ng)
    else if (SHADOW_LIGHT0 >= 0) {
        slot_vis[0] = SLOT_VISIBILITY(0, p, ng);
    }
    if (SHADOW_LIGHT1 >= 0 && SHADOW_CASCADES1 > 0) CASCADED_VISIBILITY(1, p, ng)
    else if (SHADOW_LIGHT1 >= 0) {
        slot_vis[1] = SLOT_VISIBILITY(1, p, ng);
    }
    if (SHADOW_LIGHT2 >= 0 && SHADOW_CASCADES2 > 0) CASCADED_VISIBILITY(2, p, ng)
    else if (SHADOW_LIGHT2 >= 0) {
        slot_vis[2] = SLOT_VISIBILITY(2, p, ng);
    }
    if (SHADOW_LIGHT3 >= 0 && SHADOW_CASCADES3 > 0) CASCADED_VISIBILITY(3, p, ng)
    else if (SHADOW_LIGHT3 >= 0) {
        slot_vis[3] = SLOT_VISIBILITY(3, p, ng);
    }
#endif
}

// The cascade view (VIEW 8): R the first slot's cascade (-1 past the last, or not cascaded), G
// its shadow-map texels per screen pixel (the geometric mean of the map coordinates' screen
// derivatives, in texels), B the slot's visibility.
vec3 cascade_view(vec3 p) {
    // The world position's screen derivatives, taken in uniform control flow; the orthographic
    // map is affine in p, so the map coordinates' derivatives are its linear part times these.
    vec3 px = dFdx(p);
    vec3 py = dFdy(p);
#ifdef SHADOWS
    if (SHADOW_CASCADES0 > 0) {
        float t;
        int i = cascade_of(0, SHADOW_CASCADES0, p, t);
        if (i >= 0) {
            float half_size = 0.5 * u.shadows[0].params.w;
            vec2 dx = (u.cascades[0].view_proj[i] * vec4(px, 0.0)).xy * half_size;
            vec2 dy = (u.cascades[0].view_proj[i] * vec4(py, 0.0)).xy * half_size;
            float area = abs(dx.x * dy.y - dx.y * dy.x);
            return vec3(float(i), sqrt(area), slot_vis[0]);
        }
        return vec3(-1.0, 0.0, slot_vis[0]);
    }
#endif
    return vec3(-1.0, 0.0, slot_vis[0]);
}

// Visibility of sorted light `light_index` (1 where it has no shadow map).
float visibility_of(int light_index) {
    return light_index == SHADOW_LIGHT0 ? slot_vis[0]
         : light_index == SHADOW_LIGHT1 ? slot_vis[1]
         : light_index == SHADOW_LIGHT2 ? slot_vis[2]
         : light_index == SHADOW_LIGHT3 ? slot_vis[3]
         : 1.0;
}


void main() {
    draw_values = draw_material_values();
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) {
        n = -n;  // double-sided: light the back face with the reversed normal
    }
    // The parallax family moves every texture's coordinates first (or drops the fragment).
    if (!material_parallax(n, normalize(draw_camera_pos() - v_world))) {
        discard;
    }
    if (VIEW == 5) {
        // The coordinates the material is finally sampled at (the height map's, else UV0):
        // R = u, G = v, B = 1 (kept; discarded fragments leave the black background).
        bool height = (uint(M.params3.w) & (1u << TEX_HEIGHT)) != 0u;
        out_color = vec4((height ? v_tex67.zw : v_uv.xy) + parallax_shift, 1.0, 1.0);
        return;
    }
    Surface s = material_color(M.base_color * v_color);
    vec4 base = s.base;
    if (VIEW == 4 || (HAS_FEATURE(FEATURE_UNLIT) && VIEW == 0)) {
        // The unlit view, and KHR_materials_unlit in the lit view: the base colour alone
        // (blended materials keep their alpha).
        out_color = display(vec4(base.rgb, material_alpha(s)));
        return;
    }

    compute_shadow_slots(v_world, n);
    material_shading(s, n, M.emissive.rgb);
    n = s.n;
    float occlusion = s.occlusion;
    vec3 emissive = s.emissive;

    Brdf brdf = brdf_inputs(base.rgb, s.metallic, s.roughness, s.specular_color, s.specular, M.emissive.w);
    vec3 v = normalize(draw_camera_pos() - v_world);
    float sheen_e = 0.0;  // the sheen lobe's albedo at the view
    if (HAS_FEATURE(FEATURE_SHEEN)) {
        sheen_color = clamp(s.sheen_color, 0.0, 1.0);
        sheen_rough = clamp(s.sheen_roughness, 0.0, 1.0);
        sheen_max = max(sheen_color.r, max(sheen_color.g, sheen_color.b));
        sheen_e = sheen_albedo(abs(dot(n, v)), sheen_rough);
        // At least 0: at grazing views the albedo of a smooth sheen passes 1 (include/material/sheen.glsl).
        sheen_scale_v = max(1.0 - sheen_max * sheen_e, 0.0);
    }
    if (HAS_FEATURE(FEATURE_CLEARCOAT)) {
        coat_n = s.clearcoat_n;
        coat_w = coat_weight(clamp(s.clearcoat, 0.0, 1.0), s.clearcoat_f0, coat_n, v);
        float r = clamp(s.clearcoat_roughness, 0.0, 1.0);
        coat_alpha = r * r;
    }
    // The height field's own shadow for the first light (sorted order), 1 without the feature.
    float first_light_vis = 1.0;
    if (HAS_FEATURE(FEATURE_PARALLAX_SHADOWS) && NUM_DIRECTIONAL + NUM_POINT + NUM_SPOT > 0) {
        vec3 l0 = draw_light(0).position.w < 0.5 ? normalize(draw_light(0).position.xyz)
                                                : normalize(draw_light(0).position.xyz - v_world);
        first_light_vis = parallax_shadow(l0);
    }
#ifdef IBL
    // The environment's light, occluded by the occlusion texture (punctual lights are not).
    EnvironmentLight env = environment_light(brdf, s.roughness, n, v, v_world, u.probe);
    spec_scale_d = env.scale_d;
    spec_scale_m = env.scale_m;
    if (SHADING == 1) {
        env.specular = vec3(0.0);
        env.diffuse = environment_irradiance(n) * base.rgb * 0.318309886;
    }
    if (VIEW == 6 || VIEW == 7) {
        out_color = vec4((VIEW == 6 ? env.specular : env.diffuse) * occlusion, 1.0);
        return;
    }
    vec3 color = (env.specular + env.diffuse) * occlusion;
    if (HAS_FEATURE(FEATURE_SHEEN)) {
        // The layers below keep 1 - max E(n.v); the sheen lobe reflects the environment's mean
        // radiance over the hemisphere, irradiance / pi, times its albedo (exact for a uniform
        // environment; the lobe's own shape is not prefiltered).
        color = color * sheen_scale_v + sheen_color * sheen_e * environment_irradiance(n) * (0.318309886 * occlusion);
    }
    color += emissive;
    if (HAS_FEATURE(FEATURE_CLEARCOAT)) {
        // The layers under the coat (emission included: the specification puts the coat above
        // it), then the coat's own reflection of the environment.
        color = color * (1.0 - coat_w)
              + coat_w * environment_coat(s.clearcoat_roughness, coat_n, v, v_world, u.probe) * occlusion;
    }
#else
    vec3 color = draw_ambient() * base.rgb * occlusion;
    if (HAS_FEATURE(FEATURE_SHEEN)) {
        color = color * sheen_scale_v + sheen_color * sheen_e * draw_ambient() * occlusion;
    }
    color += emissive;
    if (HAS_FEATURE(FEATURE_CLEARCOAT)) {
        // The constant ambient reflected by the coat as if its lobe's albedo were 1 (an ambient
        // term is no environment; with image-based lighting the coat reflects the real one).
        color = color * (1.0 - coat_w) + coat_w * draw_ambient() * occlusion;
    }
#endif
    if (VIEW == 1) {
        // Raw visibility of the shadowed light (times the height field's own shadow of the first
        // light): no shading (the display transform passes it through).
        out_color = vec4(vec3(visibility_of(SHADOW_LIGHT0) * first_light_vis), 1.0);
        return;
    } else if (VIEW == 2) {
        // The shaded normal (world space), as the unit vector's xyz (the display encodes it).
        out_color = vec4(n, 1.0);
        return;
    } else if (VIEW == 8) {
        out_color = vec4(cascade_view(v_world), 1.0);
        return;
    } else if (VIEW == 3) {
        out_color = vec4(vec3(clamp(length(draw_camera_pos() - v_world) / u.view_params.x, 0.0, 1.0)), 1.0);
        return;
    }
    if (HAS_FEATURE(FEATURE_LIGHT_MAP)) {
        color += s.irradiance * brdf_diffuse(brdf) * sheen_scale_v * (1.0 - coat_w);
    }
    for (int i = 0; i < NUM_DIRECTIONAL; ++i) {
        if (LIVE(i)) {
            vec3 radiance = draw_light(i).color.rgb * visibility_of(i) * (i == 0 ? first_light_vis : 1.0);
            // Unit: normalised by the host (view/uniforms.rs).
            color += radiance * reflectance(brdf, n, draw_light(i).position.xyz, v);
        }
    }
    for (int i = NUM_DIRECTIONAL; i < NUM_DIRECTIONAL + NUM_POINT; ++i) {
        if (LIVE(i)) {
            vec3 l;
            vec3 radiance = local_light_incident(draw_light(i), v_world, false, l) * visibility_of(i) * (i == 0 ? first_light_vis : 1.0);
            color += radiance * reflectance(brdf, n, l, v);
        }
    }
    for (int i = NUM_DIRECTIONAL + NUM_POINT; i < NUM_DIRECTIONAL + NUM_POINT + NUM_SPOT; ++i) {
        if (LIVE(i)) {
            vec3 l;
            vec3 radiance = local_light_incident(draw_light(i), v_world, true, l) * visibility_of(i) * (i == 0 ? first_light_vis : 1.0);
            color += radiance * reflectance(brdf, n, l, v);
        }
    }
    out_color = display(vec4(color, material_alpha(s)));
}
