#version 460
// The accumulation buffer's passes: "add" and "return" output params.x · source (the add's weight
// is the blend constant: dst + w · src); the multiply variant outputs nothing useful, its blend
// is dst · k.
// @variant multiply MULTIPLY=1
layout(location = 0) in vec2 v_uv;
#ifndef MULTIPLY
layout(set = 0, binding = 0) uniform sampler2D source;
#endif
layout(push_constant) uniform Push { vec4 params; } pc;
layout(location = 0) out vec4 out_color;

void main() {
#ifdef MULTIPLY
    out_color = vec4(0.0);
#else
    out_color = texelFetch(source, ivec2(gl_FragCoord.xy), 0) * pc.params.x;
#endif
}
