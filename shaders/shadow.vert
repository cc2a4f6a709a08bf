#version 460
// Depth-only pass from a light. Alpha-tested casters also pass their base-colour UV.
#include "scene.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 2) in vec2 in_uv0;
layout(location = 3) in vec2 in_uv1;

layout(set = 0, binding = 1) uniform Materials { Material draw_material; };  // this draw's (scene/gpu.rs)
layout(push_constant) uniform Push {
    mat4 mvp;
    uint material;
} pc;

layout(location = 0) out vec2 v_uv;

void main() {
    v_uv = material_uv(draw_material, TEX_BASE, in_uv0, in_uv1);
    gl_Position = pc.mvp * vec4(in_position, 1.0);
}
