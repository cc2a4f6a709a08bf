#version 460
#include "common.glsl"

layout(location = 0) in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec2 v_uv;

layout(set = 0, binding = 0) uniform Frame { FrameUniforms u; };
layout(push_constant) uniform Push {
    mat4 model;
    vec4 color;
    vec4 material;
} pc;

layout(location = 0) out vec4 out_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 v = normalize(u.camera_pos.xyz - v_world);
    if (!gl_FrontFacing) {
        n = -n;
    }
    vec3 albedo = pc.color.rgb;
    if (pc.material.z > 0.0) {
        // A procedural checker keeps the first sample free of texture files.
        ivec2 cell = ivec2(floor(v_uv * pc.material.z));
        albedo *= ((cell.x + cell.y) & 1) == 0 ? 1.0 : 0.55;
    }
    vec3 lit = blinn_phong(n, normalize(u.light_dir.xyz), v, albedo, u.light_color.rgb,
                           pc.material.x, pc.material.y);
    out_color = vec4(lit + u.ambient.rgb * albedo, 1.0);
}
