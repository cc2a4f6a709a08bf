#version 460
// `--view shadowmap`: a shadow map's depth as linear grayscale (the stored value, 0 near, 1 far),
// stretched over the target; a point light's cube as a 3 x 2 grid of faces (+X −X +Y / −Y +Z −Z).
// @variant cube CUBE=1
layout(location = 0) in vec2 v_uv;
#ifdef CUBE
layout(set = 0, binding = 0) uniform sampler2DArray depth_map;
#else
layout(set = 0, binding = 0) uniform sampler2D depth_map;
#endif
layout(location = 0) out vec4 out_color;

// The target encodes sRGB on store: undo it so the stored byte is the value (IEC 61966-2-1).
vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}

void main() {
#ifdef CUBE
    vec2 cell = v_uv * vec2(3.0, 2.0);
    float face = floor(cell.x) + 3.0 * floor(cell.y);
    float d = textureLod(depth_map, vec3(fract(cell), face), 0.0).r;
#else
    float d = textureLod(depth_map, v_uv, 0.0).r;
#endif
    out_color = vec4(srgb_to_linear(vec3(clamp(d, 0.0, 1.0))), 1.0);
}
