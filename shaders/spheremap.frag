#version 460
// A sphere map generated from a cube: texel (s, t) holds what the mirror sphere seen
// orthographically along the eye's −z reflects there: n = (2s − 1, 1 − 2t, √(1 − nx² − ny²)),
// r = 2 n_z n − (0, 0, 1) in eye space, turned to world space by the inverse view rotation.
// Outside the unit disk: black.
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform samplerCube probe;
layout(push_constant) uniform Push { mat4 eye_to_world; } pc;
layout(location = 0) out vec4 out_color;

void main() {
    vec2 nxy = vec2(2.0 * v_uv.x - 1.0, 1.0 - 2.0 * v_uv.y);
    float q = dot(nxy, nxy);
    if (q > 1.0) {
        out_color = vec4(0.0, 0.0, 0.0, 1.0);
        return;
    }
    vec3 n = vec3(nxy, sqrt(1.0 - q));
    vec3 re = 2.0 * n.z * n - vec3(0.0, 0.0, 1.0);
    out_color = vec4(textureLod(probe, mat3(pc.eye_to_world) * re, 0.0).rgb, 1.0);
}
