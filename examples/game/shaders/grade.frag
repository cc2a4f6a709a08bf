#version 460
// The game's own full-screen pass, compiled at start-up: a colour grade on the linear image
// (lift toward a warm tint in the darks, then a saturation change).
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform sampler2D hdr;
// rgb: tint of the darks; a: saturation (1: unchanged).
layout(push_constant) uniform Push { vec4 params; } pc;
layout(location = 0) out vec4 out_color;

void main() {
    vec3 c = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb;
    float luma = dot(c, vec3(0.2126, 0.7152, 0.0722));
    vec3 lifted = c + pc.params.rgb * (1.0 - clamp(luma, 0.0, 1.0)) * 0.1;
    out_color = vec4(mix(vec3(luma), lifted, pc.params.a), 1.0);
}
