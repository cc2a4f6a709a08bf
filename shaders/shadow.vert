#version 460
// Depth-only pass from a light. Alpha-tested casters also pass their base-colour UV.
// INSTANCED: the casters of one mesh and material drawn as one instanced draw (engine/passes/
// shadow.rs): instance i's object-to-world transform is entry `instance_base + i` of the
// camera views' Instances buffer (engine/passes/forward.rs `InstanceLayout`), and `mvp` is the
// light's view-projection alone.
// @variant instanced INSTANCED=1
#include "scene.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 2) in vec2 in_uv0;
layout(location = 3) in vec2 in_uv1;

layout(set = 0, binding = 1) uniform Materials { Material draw_material; };  // this draw's (scene/gpu.rs)
#ifdef INSTANCED
layout(set = 0, binding = 3, std430) readonly buffer Instances { mat4 instance_model[]; };
#endif
layout(push_constant) uniform Push {
    mat4 mvp;
    uint material;
#ifdef INSTANCED
    uint face_base;  // unused here (the layered pass's)
    uint instance_base;
#endif
} pc;

layout(location = 0) out vec2 v_uv;

void main() {
    v_uv = material_uv(draw_material, TEX_BASE, in_uv0, in_uv1);
#ifdef INSTANCED
    gl_Position = pc.mvp * (instance_model[pc.instance_base + gl_InstanceIndex] * vec4(in_position, 1.0));
#else
    gl_Position = pc.mvp * vec4(in_position, 1.0);
#endif
}
