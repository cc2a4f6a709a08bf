#version 460
// Alpha-tested casters: a texel below the cutoff casts no shadow (blended materials use 0.5).
#include "scene.glsl"

layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 1) uniform Materials { Material draw_material; };  // this draw's (scene/gpu.rs)
layout(set = 0, binding = 2) uniform sampler2D base_tex;
layout(push_constant) uniform Push {
    mat4 mvp;
    uint material;
} pc;

void main() {
    float alpha = draw_material.base_color.a;
    if ((uint(draw_material.params3.w) & (1u << TEX_BASE)) != 0u) {
        alpha *= texture(base_tex, v_uv).a;
    }
    float cutoff = int(draw_material.params.w) == 1 ? draw_material.params.z : 0.5;
    if (alpha < cutoff) {
        discard;
    }
}
