#version 460
#include "common.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;

layout(set = 0, binding = 0) uniform Frame { FrameUniforms u; };
layout(push_constant) uniform Push {
    mat4 model;
    vec4 color;     // rgb: albedo
    vec4 material;  // x: shininess, y: specular strength, z: checker frequency (0: none)
} pc;

layout(location = 0) out vec3 v_world;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec2 v_uv;

void main() {
    vec4 world = pc.model * vec4(in_position, 1.0);
    v_world = world.xyz;
    // Inverse transpose keeps normals perpendicular under non-uniform scale.
    v_normal = transpose(inverse(mat3(pc.model))) * in_normal;
    v_uv = in_uv;
    gl_Position = u.view_proj * world;
}
