// The display transform fused into a frame's last colour passes (engine/passes/lit.rs): they
// then write the display image (an sRGB target that encodes on store) instead of the linear one.
#ifndef TEXMAP_DISPLAY_GLSL
#define TEXMAP_DISPLAY_GLSL

// The colour times `exposure`, clamped to [0, 1], opaque. It is first cut to the 10 mantissa bits
// of a 16-bit float (toward zero, as lavapipe stores the linear image), so that the fused and
// the separate display transforms give the same 8-bit values there (within one code elsewhere).
vec4 display_encode(vec4 c, float exposure) {
    vec3 h = uintBitsToFloat(floatBitsToUint(c.rgb) & uvec3(0xFFFFE000u));
    return vec4(clamp(h * exposure, 0.0, 1.0), 1.0);
}

#endif
