#version 460
// Display transform: exposure, then clamp to [0, 1]. The sRGB target encodes on store.
// The raw variant is the pass-through of the debug views (a variant, not a branch: lavapipe
// pays for both sides of a branch).
// @variant raw RAW=1
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform sampler2D hdr;
layout(push_constant) uniform Push { vec4 params; } pc;  // x: exposure; y: 1 signed vector, 2 cascades (raw)
layout(location = 0) out vec4 out_color;

// The inverse of the sRGB encoding the target applies on store (IEC 61966-2-1).
vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}

void main() {
    vec4 texel = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0);
    vec3 c = texel.rgb;
#ifdef RAW
    // Debug views: the stored 8-bit value is the value itself (linear 0..1), so undo the
    // encoding the sRGB target is about to apply.
    // A signed unit vector (the normal view) is stored as 0.5 + 0.5 v.
    c = pc.params.y > 0.5 && pc.params.y < 1.5 ? c * 0.5 + 0.5 : c;
    if (pc.params.y > 1.5) {
        // The cascade view: a colour per cascade (R: its index, -1 none: grey), shaded by the
        // visibility (B).
        const vec3 palette[8] = vec3[8](vec3(1.0, 0.25, 0.2), vec3(0.25, 0.85, 0.25), vec3(0.3, 0.45, 1.0),
            vec3(1.0, 0.85, 0.2), vec3(0.85, 0.3, 0.95), vec3(0.2, 0.9, 0.9), vec3(1.0, 0.6, 0.2), vec3(0.6, 0.6, 0.9));
        int i = int(round(c.r));
        vec3 base = i >= 0 && i < 8 ? palette[i] : vec3(0.5);
        c = texel.a > 0.5 ? base * (0.35 + 0.65 * clamp(c.b, 0.0, 1.0)) : vec3(0.0);
    }
    out_color = vec4(srgb_to_linear(clamp(c, 0.0, 1.0)), 1.0);
#else
    out_color = vec4(clamp(c * pc.params.x, 0.0, 1.0), 1.0);
#endif
}
