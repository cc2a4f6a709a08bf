#version 460
// @variant plain PLAIN=1
// The plain variant has no texture lookups: lavapipe runs both sides of a branch, so a texture
// fetch behind an untaken `if` still costs; materials without textures use this variant.
#include "scene.glsl"

layout(location = 0) in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec4 v_uv;
layout(location = 4) in vec4 v_color;
layout(location = 5) in vec4 v_tex01;  // transformed UVs of the base (xy) and normal (zw) textures
layout(location = 6) in vec4 v_tex23;  // occlusion (xy) and emissive (zw)

layout(set = 0, binding = 0) uniform Frame { FrameUniforms u; };
layout(set = 0, binding = 1) readonly buffer Materials { Material materials[]; };
layout(set = 0, binding = 2) uniform sampler2D base_tex;
layout(set = 0, binding = 3) uniform sampler2D normal_tex;
layout(set = 0, binding = 4) uniform sampler2D occlusion_tex;
layout(set = 0, binding = 5) uniform sampler2D emissive_tex;
layout(push_constant) uniform Push {
    mat4 model;
    uint material;
    float handedness;
} pc;

layout(location = 0) out vec4 out_color;

// Light counts per kind, fixed when the pipeline is created (the lights in the uniform block are
// sorted by kind). Constant trip counts let the driver unroll the loops and read each light at a
// constant offset; on lavapipe a loop over a count read from the uniform block costs about
// three times the rest of the shader.
layout(constant_id = 0) const int NUM_DIRECTIONAL = 1;
layout(constant_id = 1) const int NUM_POINT = 0;
layout(constant_id = 2) const int NUM_SPOT = 0;

#define M materials[pc.material]

void main() {
    uint flags = uint(M.params2.z);
    vec4 base = M.base_color * v_color;
#ifndef PLAIN
    if ((flags & (1u << TEX_BASE)) != 0u) {
        base *= texture(base_tex, v_tex01.xy);
    }
#endif
    if (M.params2.y > 0.0) {
        // A procedural checker keeps the embedded scenes free of texture files.
        ivec2 cell = ivec2(floor(v_uv.xy * M.params2.y));
        base.rgb *= ((cell.x + cell.y) & 1) == 0 ? 1.0 : 0.55;
    }
    int alpha_mode = int(M.params.w);
    if (alpha_mode == 1 && base.a < M.params.z) {
        discard;
    }

    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) {
        n = -n;  // double-sided: light the back face with the reversed normal
    }
#ifndef PLAIN
    if ((flags & (1u << TEX_NORMAL)) != 0u) {
        vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
        t = dot(t, t) > 1e-12 ? normalize(t) : vec3(1.0, 0.0, 0.0);
        vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
        vec3 ts = texture(normal_tex, v_tex01.zw).xyz * 2.0 - 1.0;
        ts.xy *= M.params.x;
        vec3 mapped = t * ts.x + b * ts.y + n * ts.z;
        n = dot(mapped, mapped) > 1e-12 ? normalize(mapped) : n;
    }
#endif
    float occlusion = 1.0;
    vec3 emissive = M.emissive.rgb;
#ifndef PLAIN
    if ((flags & (1u << TEX_OCCLUSION)) != 0u) {
        occlusion = mix(1.0, texture(occlusion_tex, v_tex23.xy).r, M.params.y);
    }
    if ((flags & (1u << TEX_EMISSIVE)) != 0u) {
        emissive *= texture(emissive_tex, v_tex23.zw).rgb;
    }
#endif

    float metallic = clamp(M.specular.a, 0.0, 1.0);
    vec3 diffuse = base.rgb * (1.0 - metallic);
    vec3 f0 = mix(vec3(0.04) * M.specular.rgb, base.rgb, metallic);
    vec3 v = normalize(u.camera_pos.xyz - v_world);
    vec3 color = u.ambient.rgb * base.rgb * occlusion + emissive;
    float shininess = M.params2.x;
    for (int i = 0; i < NUM_DIRECTIONAL; ++i) {
        color += u.lights[i].color.rgb * blinn_phong(n, normalize(u.lights[i].position.xyz), v, diffuse, f0, shininess);
    }
    for (int i = NUM_DIRECTIONAL; i < NUM_DIRECTIONAL + NUM_POINT; ++i) {
        vec3 l;
        vec3 radiance = local_light_incident(u.lights[i], v_world, false, l);
        color += radiance * blinn_phong(n, l, v, diffuse, f0, shininess);
    }
    for (int i = NUM_DIRECTIONAL + NUM_POINT; i < NUM_DIRECTIONAL + NUM_POINT + NUM_SPOT; ++i) {
        vec3 l;
        vec3 radiance = local_light_incident(u.lights[i], v_world, true, l);
        color += radiance * blinn_phong(n, l, v, diffuse, f0, shininess);
    }
    out_color = vec4(color, alpha_mode == 2 ? base.a : 1.0);
}
