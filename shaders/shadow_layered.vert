#version 460
// One pass over the layers of a shadow map: a point light's six cube faces (engine/scene/cube.rs)
// or a directional light's cascades (engine/view/cascades.rs). Instance i draws into layer i with
// the layer's matrix (a draw's first instance skips the cascades its caster cannot reach). The
// multiview variant (cubes) draws once with a six-view mask instead: view i is layer i.
// @variant multiview MULTIVIEW=1
#ifdef MULTIVIEW
#extension GL_EXT_multiview : require
#define FACE gl_ViewIndex
#else
#extension GL_ARB_shader_viewport_layer_array : require
#define FACE gl_InstanceIndex
#endif
#include "scene.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 2) in vec2 in_uv0;
layout(location = 3) in vec2 in_uv1;

// The shadow pass's own block: each shadow slot's layer matrices, MAX_CASCADES per slot (a
// point light's six faces, a directional light's cascades; engine/passes/shadow.rs,
// ShadowFacesGpu).
struct ShadowFaces {
    mat4 layers[MAX_CASCADES * MAX_SHADOWED];
};
layout(set = 0, binding = 0) uniform Faces { ShadowFaces f; };
layout(set = 0, binding = 1) uniform Materials { Material draw_material; };  // this draw's (scene/gpu.rs)
layout(push_constant) uniform Push {
    mat4 model;
    uint material;
    uint face_base;  // MAX_CASCADES x the light's shadow slot
} pc;

layout(location = 0) out vec2 v_uv;

void main() {
    v_uv = material_uv(draw_material, TEX_BASE, in_uv0, in_uv1);
#ifndef MULTIVIEW
    gl_Layer = gl_InstanceIndex;
#endif
    gl_Position = f.layers[pc.face_base + FACE] * pc.model * vec4(in_position, 1.0);
}
