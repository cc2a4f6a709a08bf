#version 460
// Display transform: exposure, then clamp to [0, 1]. The sRGB target encodes on store.
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform sampler2D hdr;
layout(push_constant) uniform Push { vec4 params; } pc;  // x: exposure
layout(location = 0) out vec4 out_color;

void main() {
    vec3 c = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb * pc.params.x;
    out_color = vec4(clamp(c, 0.0, 1.0), 1.0);
}
