#version 460
// Reflection-probe capture variants: through face `pc.face` of the probe's cube (six passes),
// or all six faces in one layered pass, instance i drawing face i into layer i (gl_Layer).
// TEXTURED: the interface of materials that read texture coordinates or tangents (v_tangent,
// v_uv, v_tex01 .. v_tex8); without it the stage writes only what an untextured material reads.
// Lavapipe 22.3 copies every vertex output and sets up every declared fragment input for each
// triangle, read or not, so on a dense mesh the unused interpolants cost more than the shading
// (engine/passes/material.rs `Feature::textured` picks the variant).
// INSTANCED: the camera views' automatic instancing (engine/passes/forward.rs `Instances`):
// the object-to-world transform of instance i is entry i of the Instances buffer (the first
// instance of a draw is its batch's place there), not the push constant.
// @variant textured TEXTURED=1
// @variant instanced INSTANCED=1
// @variant instanced_textured INSTANCED=1 TEXTURED=1
// @variant capture CAPTURE=1
// @variant capture_textured CAPTURE=1 TEXTURED=1
// @variant capture_layered CAPTURE=1 LAYERED=1
// @variant capture_layered_textured CAPTURE=1 LAYERED=1 TEXTURED=1
#ifdef LAYERED
#extension GL_ARB_shader_viewport_layer_array : require
#endif
#include "scene.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
#ifdef TEXTURED
layout(location = 2) in vec2 in_uv0;
layout(location = 3) in vec2 in_uv1;
layout(location = 4) in vec4 in_tangent;
#endif
layout(location = 5) in vec4 in_color;

layout(set = 0, binding = 0) uniform Frame { FrameUniforms u; };
layout(set = 0, binding = 1) uniform Materials { Material draw_material; };  // this draw's (scene/gpu.rs)
#ifdef INSTANCED
layout(set = 0, binding = 30, std430) readonly buffer Instances { mat4 instance_model[]; };
#define MODEL instance_model[gl_InstanceIndex]
#else
#define MODEL pc.model
#endif
layout(push_constant) uniform Push {
    mat4 model;
    uint material;
    float handedness;  // sign of det(model): a mirroring transform flips the bitangent
    uint face;         // capture face (six-pass capture variant)
    float exposure;    // the fragment stage's display exposure (include/draw_values.glsl)
} pc;

layout(location = 0) out vec3 v_world;
layout(location = 1) out vec3 v_normal;
layout(location = 4) out vec4 v_color;
#ifdef TEXTURED
layout(location = 2) out vec4 v_tangent;
layout(location = 3) out vec4 v_uv;
layout(location = 5) out vec4 v_tex01;
layout(location = 6) out vec4 v_tex23;
layout(location = 7) out vec4 v_tex45;
layout(location = 8) out vec4 v_tex67;
layout(location = 9) out vec2 v_tex8;
#endif
// Locations 10-25: the draw's values for the fragment stage, flat.
#define DRAW_VALUES_VERTEX
#define DRAW_MATERIAL draw_material
#define DRAW_FRAME u
#define DRAW_EXPOSURE pc.exposure
#include "draw_values.glsl"
// Per shadow slot k < VERTEX_SHADOW_SLOTS (include/shadow.glsl): the light's clip position of
// the vertex (2k) and of its normal as a direction (2k + 1); (p - light) . axis (component 2k)
// and n . slope axis (2k + 1), the slope axis the spot's axis or the direction to the sun.
// How many of those slots the pipeline's fragment stage reads (the leading ones; its
// VERTEX_SHADOW_SLOTS_READ): the outputs are sized by it, one slot's at least.
layout(constant_id = 2) const int VERTEX_SHADOW_SLOTS_WRITTEN = VERTEX_SHADOW_SLOTS;
const int VERTEX_SHADOW_SLOT_DECL = VERTEX_SHADOW_SLOTS_WRITTEN > 0 ? VERTEX_SHADOW_SLOTS_WRITTEN : 1;
layout(location = 26) out vec4 v_shadow_clip[2 * VERTEX_SHADOW_SLOT_DECL];
layout(location = 30) out vec4 v_shadow_axis;

// UV set and KHR_texture_transform of texture `slot`, applied per vertex: the transform is
// affine, so it commutes with interpolation. (Applying it per fragment, from the storage buffer,
// samples wrong texels in some 2x2 quads on lavapipe 22.3.)
#ifdef TEXTURED
vec2 tex_uv(int slot) {
    return material_uv(draw_material, slot, in_uv0, in_uv1);
}
#endif

void main() {
    mat4 model = MODEL;
    vec4 world = model * vec4(in_position, 1.0);
    v_world = world.xyz;
    // Inverse transpose keeps normals perpendicular under non-uniform scale.
    v_normal = transpose(inverse(mat3(model))) * in_normal;
    v_color = in_color;
#ifdef TEXTURED
    v_tangent = vec4(mat3(model) * in_tangent.xyz, in_tangent.w * pc.handedness);
    v_uv = vec4(in_uv0, in_uv1);
    v_tex01 = vec4(tex_uv(TEX_BASE), tex_uv(TEX_NORMAL));
    v_tex23 = vec4(tex_uv(TEX_OCCLUSION), tex_uv(TEX_EMISSIVE));
    v_tex45 = vec4(tex_uv(TEX_METAL_ROUGH), tex_uv(TEX_SPECULAR));
    v_tex67 = vec4(tex_uv(TEX_SPECULAR_COLOR), tex_uv(TEX_HEIGHT));
    v_tex8 = tex_uv(TEX_LIGHT_MAP);
#endif
    write_draw_values();
    for (int k = 0; k < min(VERTEX_SHADOW_SLOTS_WRITTEN, VERTEX_SHADOW_SLOT_DECL); ++k) {
        v_shadow_clip[2 * k] = u.shadows[k].view_proj * world;
        v_shadow_clip[2 * k + 1] = u.shadows[k].view_proj * vec4(v_normal, 0.0);
        bool spot = u.shadows[k].light.w > 0.5;
        v_shadow_axis[2 * k] = dot(world.xyz - u.shadows[k].light.xyz, u.shadows[k].axis.xyz);
        v_shadow_axis[2 * k + 1] = dot(v_normal, spot ? u.shadows[k].axis.xyz : u.shadows[k].light.xyz);
    }
#if defined(LAYERED)
    gl_Layer = gl_InstanceIndex;
    gl_Position = u.capture_faces[gl_InstanceIndex] * world;
#elif defined(CAPTURE)
    gl_Position = u.capture_faces[pc.face] * world;
#else
    gl_Position = u.view_proj * world;
#endif
}
