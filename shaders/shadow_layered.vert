#version 460
// One pass over the layers of a shadow map: a point light's six cube faces (engine/scene/cube.rs)
// or a directional light's cascades (engine/view/cascades.rs). Instance i draws into layer i with
// the layer's matrix (a draw's first instance skips the cascades its caster cannot reach). The
// multiview variant (cubes) draws once with a six-view mask instead: view i is layer i.
// INSTANCED: a run of casters of one mesh and material in one draw (engine/passes/shadow.rs):
// `layer_count` instances per caster, caster `instance_base + i / layer_count` of the camera
// views' Instances buffer into layer `layer_first + i % layer_count` (multiview: one instance
// per caster, `layer_count` 1).
// @variant multiview MULTIVIEW=1
// @variant instanced INSTANCED=1
// @variant multiview_instanced MULTIVIEW=1 INSTANCED=1
#ifdef MULTIVIEW
#extension GL_EXT_multiview : require
#else
#extension GL_ARB_shader_viewport_layer_array : require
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
#ifdef INSTANCED
layout(set = 0, binding = 3, std430) readonly buffer Instances { mat4 instance_model[]; };
#endif
layout(push_constant) uniform Push {
    mat4 model;
    uint material;
    uint face_base;  // MAX_CASCADES x the light's shadow slot
#ifdef INSTANCED
    uint instance_base;
    uint layer_first;
    uint layer_count;
#endif
} pc;

layout(location = 0) out vec2 v_uv;

void main() {
    v_uv = material_uv(draw_material, TEX_BASE, in_uv0, in_uv1);
#ifdef INSTANCED
    uint i = uint(gl_InstanceIndex);
    mat4 model = instance_model[pc.instance_base + i / pc.layer_count];
    uint layer = pc.layer_first + i % pc.layer_count;
#else
    mat4 model = pc.model;
    uint layer = uint(gl_InstanceIndex);
#endif
#ifdef MULTIVIEW
    uint face = gl_ViewIndex;
#else
    uint face = layer;
    gl_Layer = int(layer);
#endif
    gl_Position = f.layers[pc.face_base + face] * model * vec4(in_position, 1.0);
}
