#version 460
// The environment behind everything: one full-screen triangle per view. The layered variant draws
// instance i into layer i of a cube capture (gl_Layer).
// @variant layered LAYERED=1
// The far variant draws at the far plane (depth 1) behind a depth test: the sky after the opaque
// geometry, shaded only where nothing was drawn.
// @variant far FAR_PLANE=1
#ifdef LAYERED
#extension GL_ARB_shader_viewport_layer_array : require
#endif
layout(push_constant) uniform Push {
    mat4 inv_view_proj;  // camera mode: clip to world
    vec4 params;         // x: 1 through a cube face, 0 through the camera; y: cube face (six-pass capture)
} pc;
// The view direction, per vertex: it is affine in NDC, so interpolating it linearly in screen
// space gives each pixel's own direction (up to rounding) without a matrix product per pixel.
// Through a face (engine/scene/cube.rs): axis + x_ndc · s_axis + y_ndc · t_axis. Through the
// camera: far point minus near point of the pixel's ray, affine wherever the inverse projection's
// w row has no x or y term (perspective and orthographic projections, jittered or not).
layout(location = 0) noperspective out vec3 v_dir;

const vec3 AXIS[6] = vec3[6](vec3(1, 0, 0), vec3(-1, 0, 0), vec3(0, 1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1));
const vec3 S_AXIS[6] = vec3[6](vec3(0, 0, -1), vec3(0, 0, 1), vec3(1, 0, 0), vec3(1, 0, 0), vec3(1, 0, 0), vec3(-1, 0, 0));
const vec3 T_AXIS[6] = vec3[6](vec3(0, -1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1), vec3(0, -1, 0), vec3(0, -1, 0));

void main() {
    vec2 p = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    vec2 ndc = p * 2.0 - 1.0;
#ifdef FAR_PLANE
    gl_Position = vec4(ndc, 1.0, 1.0);
#else
    gl_Position = vec4(ndc, 0.0, 1.0);
#endif
#ifdef LAYERED
    gl_Layer = gl_InstanceIndex;
    int face = gl_InstanceIndex;
#else
    int face = int(pc.params.y);
#endif
    if (pc.params.x > 0.5) {
        v_dir = AXIS[face] + ndc.x * S_AXIS[face] + ndc.y * T_AXIS[face];
    } else {
        vec4 a = pc.inv_view_proj * vec4(ndc, 0.0, 1.0);
        vec4 b = pc.inv_view_proj * vec4(ndc, 1.0, 1.0);
        v_dir = b.xyz / b.w - a.xyz / a.w;
    }
}
