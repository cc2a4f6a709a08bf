#version 460
// Natural vignetting: the cosine-fourth law of illumination (Slater's "cos^4 law"; e.g.
// W. J. Smith, Modern Optical Engineering, 4th ed., section 9.3): through an ideal thin lens
// the image-plane illuminance of an off-axis point at angle theta from the axis falls as
// cos^4(theta). cos^2(theta) = 1 / (1 + tan^2(theta)), and tan(theta) of a pixel is its NDC
// position times the tangents of the half field of view.
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform sampler2D hdr;
// xy: tan(fov_x / 2), tan(fov_y / 2); z: strength (0: none, 1: the full law).
layout(push_constant) uniform Push { vec4 params; } pc;
layout(location = 0) out vec4 out_color;

void main() {
    vec4 c = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0);
    vec2 ndc = gl_FragCoord.xy / vec2(textureSize(hdr, 0)) * 2.0 - 1.0;
    vec2 t = ndc * pc.params.xy;
    float cos2 = 1.0 / (1.0 + dot(t, t));
    out_color = vec4(c.rgb * mix(1.0, cos2 * cos2, pc.params.z), c.a);
}
