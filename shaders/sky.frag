#version 460
// The environment cube seen along each pixel's direction (sky.vert: through the camera or through
// a cube face).
#include "display.glsl"
layout(location = 0) noperspective in vec3 v_dir;
layout(set = 0, binding = 0) uniform samplerCube env;
layout(push_constant) uniform Push {
    mat4 inv_view_proj;
    vec4 params;  // z: exposure (DISPLAY)
} pc;
// 1: the pass writes the display image (include/display.glsl, exposure params.z); 0: linear.
layout(constant_id = 1) const int DISPLAY = 0;
layout(location = 0) out vec4 out_color;

void main() {
    out_color = vec4(textureLod(env, v_dir, 0.0).rgb, 1.0);
    if (DISPLAY != 0) {
        out_color = display_encode(out_color, pc.params.z);
    }
}
