#version 460
// Display transform: exposure, then clamp to [0, 1]. The sRGB target encodes on store.
// The raw variant is the pass-through of the debug views (a variant, not a branch: lavapipe
// pays for both sides of a branch).
// @variant raw RAW=1
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform sampler2D hdr;
layout(push_constant) uniform Push { vec4 params; } pc;  // x: exposure; y: 1 for a signed vector (raw)
layout(location = 0) out vec4 out_color;

// The inverse of the sRGB encoding the target applies on store (IEC 61966-2-1).
vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}

void main() {
    vec3 c = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb;
#ifdef RAW
    // Debug views: the stored 8-bit value is the value itself (linear 0..1), so undo the
    // encoding the sRGB target is about to apply.
    // A signed unit vector (the normal view) is stored as 0.5 + 0.5 v.
    c = pc.params.y > 0.5 ? c * 0.5 + 0.5 : c;
    out_color = vec4(srgb_to_linear(clamp(c, 0.0, 1.0)), 1.0);
#else
    out_color = vec4(clamp(c * pc.params.x, 0.0, 1.0), 1.0);
#endif
}
