#version 460
// The environment cube seen along each pixel's direction: through the camera (MODE 0) or through
// a cube face (MODE 1: direction = axis + x_ndc · s_axis + y_ndc · t_axis, engine/scene/cube.rs).
#include "display.glsl"
layout(location = 0) in vec2 v_ndc;
layout(location = 1) flat in int v_face;
layout(set = 0, binding = 0) uniform samplerCube env;
layout(push_constant) uniform Push {
    mat4 inv_view_proj;
    vec4 params;
} pc;
layout(constant_id = 0) const int MODE = 0;
// 1: the pass writes the display image (include/display.glsl, exposure params.z); 0: linear.
layout(constant_id = 1) const int DISPLAY = 0;
layout(location = 0) out vec4 out_color;

const vec3 AXIS[6] = vec3[6](vec3(1, 0, 0), vec3(-1, 0, 0), vec3(0, 1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1));
const vec3 S_AXIS[6] = vec3[6](vec3(0, 0, -1), vec3(0, 0, 1), vec3(1, 0, 0), vec3(1, 0, 0), vec3(1, 0, 0), vec3(-1, 0, 0));
const vec3 T_AXIS[6] = vec3[6](vec3(0, -1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1), vec3(0, -1, 0), vec3(0, -1, 0));

void main() {
    vec3 dir;
    if (MODE == 0) {
        vec4 a = pc.inv_view_proj * vec4(v_ndc, 0.0, 1.0);
        vec4 b = pc.inv_view_proj * vec4(v_ndc, 1.0, 1.0);
        dir = b.xyz / b.w - a.xyz / a.w;
    } else {
        dir = AXIS[v_face] + v_ndc.x * S_AXIS[v_face] + v_ndc.y * T_AXIS[v_face];
    }
    out_color = vec4(textureLod(env, dir, 0.0).rgb, 1.0);
    if (DISPLAY != 0) {
        out_color = display_encode(out_color, pc.params.z);
    }
}
