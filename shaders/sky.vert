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
    vec4 params;         // y: cube face (six-pass capture)
} pc;
layout(location = 0) out vec2 v_ndc;
layout(location = 1) flat out int v_face;

void main() {
    vec2 p = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    v_ndc = p * 2.0 - 1.0;
#ifdef FAR_PLANE
    gl_Position = vec4(v_ndc, 1.0, 1.0);
#else
    gl_Position = vec4(v_ndc, 0.0, 1.0);
#endif
#ifdef LAYERED
    gl_Layer = gl_InstanceIndex;
    v_face = gl_InstanceIndex;
#else
    v_face = int(pc.params.y);
#endif
}
