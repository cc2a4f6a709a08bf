// Shared declarations of the scene shaders. Layouts mirror engine/passes/forward.rs
// (FrameUniforms, LightGpu) and engine/scene/gpu.rs (MaterialGpu).
#ifndef TEXMAP_SCENE_GLSL
#define TEXMAP_SCENE_GLSL

#include "config.glsl"

struct Light {
    vec4 position;   // xyz: position (point, spot) or unit vector toward the light (directional); w: kind
    vec4 color;      // rgb: colour x intensity; w: range (0: infinite)
    vec4 direction;  // xyz: spot axis (pointing away from the light); w: cos(outer cone)
    vec4 params;     // x: cos(inner cone)
};

#include "shadow.glsl"

// std140
struct FrameUniforms {
    mat4 view_proj;
    vec4 camera_pos;
    vec4 ambient;
    uvec4 counts;    // lights are sorted by kind: x directional, y point, z spot; w total;
    vec4 view_params; // x: camera far (depth view), y: index (in sorted order) of the shadowed light
    Light lights[MAX_LIGHTS];
    ShadowInfo shadows[MAX_SHADOWED];
    mat4 view;                          // world to eye (sphere mapping)
    mat4 capture_faces[6];              // a reflection probe's six face matrices (capture passes)
};

// std430
struct Material {
    vec4 base_color;
    vec4 emissive;
    vec4 specular;      // rgb: specular colour x factor; a: metallic
    vec4 params;        // x: normal scale, y: occlusion strength, z: alpha cutoff, w: alpha mode
    vec4 params2;       // x: shininess, y: checker frequency, z: texture flags
    vec4 tex_coords;    // UV set of base, normal, occlusion, emissive
    vec4 uv_xform[8];   // two rows of a 2x3 affine transform per texture
};

// KHR_lights_punctual's recommended range window (Karis 2013): smooth falloff to zero at range.
float range_window(float d, float range) {
    if (range <= 0.0) {
        return 1.0;
    }
    float r = d / range;
    float w = clamp(1.0 - r * r * r * r, 0.0, 1.0);
    return w * w;
}

// Radiance scale and direction toward a point or spot light from world position `p`
// (inverse-square falloff, the range window, and for spots the cone falloff).
vec3 local_light_incident(Light l, vec3 p, bool spot, out vec3 dir) {
    vec3 d = l.position.xyz - p;
    float dist = max(length(d), 1e-4);
    dir = d / dist;
    float atten = range_window(dist, l.color.w) / (dist * dist);
    if (spot) {
        float cd = dot(-dir, normalize(l.direction.xyz));
        float t = clamp((cd - l.direction.w) / max(l.params.x - l.direction.w, 1e-4), 0.0, 1.0);
        atten *= t * t;
    }
    return l.color.rgb * atten;
}

// Energy-normalised Blinn-Phong (Blinn 1977; the (n + 8) / 8 factor keeps highlights from
// dimming as they sharpen, Akenine-Moller et al., Real-Time Rendering 3rd ed., 7.6).
vec3 blinn_phong(vec3 n, vec3 l, vec3 v, vec3 diffuse, vec3 f0, float shininess) {
    float ndl = max(dot(n, l), 0.0);
    if (ndl <= 0.0) {
        return vec3(0.0);
    }
    vec3 h = normalize(l + v);
    float spec = pow(max(dot(n, h), 0.0), shininess) * (shininess + 8.0) / 8.0;
    return (diffuse + f0 * spec) * ndl;
}

#endif
