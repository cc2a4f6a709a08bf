// Shared declarations for the engine's shaders. Layouts here mirror `engine/passes/*.rs`.
#ifndef TEXMAP_COMMON_GLSL
#define TEXMAP_COMMON_GLSL

// Per-frame uniforms (std140), written by the host into the frame slot's uniform buffer.
struct FrameUniforms {
    mat4 view_proj;
    vec4 camera_pos;   // xyz: eye position in world space
    vec4 light_dir;    // xyz: unit vector from the surface toward the light
    vec4 light_color;  // rgb: radiance scale
    vec4 ambient;      // rgb: constant ambient term
};

// Blinn-Phong (Blinn 1977): diffuse n.l plus (n.h)^shininess with h the half vector of l and v.
vec3 blinn_phong(vec3 n, vec3 l, vec3 v, vec3 albedo, vec3 light, float shininess, float ks) {
    float ndl = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float spec = ndl > 0.0 ? pow(max(dot(n, h), 0.0), shininess) : 0.0;
    return light * (albedo * ndl + vec3(ks * spec));
}

#endif
