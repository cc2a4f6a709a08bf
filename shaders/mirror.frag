#version 460
// A perfect mirror (metallic 1, roughness 0): the base colour times what the reflection vector
// r = 2 (v·n) n − v (v toward the eye, world space) sees, looked up in the probe's cube (LOOKUP
// 0), in the cube after intersecting the ray with the probe's box (1: box-projected, Lagarde and
// Zanuttini 2012, "Local Image-based Lighting With Parallax-corrected Cubemap"), or in a sphere
// map with the classic m = 2 sqrt(rx² + ry² + (rz + 1)²), (s, t) = (rx/m + ½, ½ − ry/m) on the
// eye-space r (2; t grows downward in the image).
#include "scene.glsl"
#include "box_projection.glsl"
#include "display.glsl"

layout(location = 0) in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 4) in vec4 v_color;

layout(set = 0, binding = 0) uniform Frame { FrameUniforms u; };
layout(set = 0, binding = 1) uniform Materials { Material draw_material; };  // this draw's (scene/gpu.rs)
layout(set = 0, binding = 2) uniform samplerCube probe;
layout(set = 0, binding = 3) uniform sampler2D sphere_map;
layout(push_constant) uniform Push {
    mat4 model;
    uint material;
    float handedness;
    uint face;
    float exposure;  // DISPLAY: the display transform's exposure
    vec4 probe_pos;  // w: mip level of the lookup (blurrier reflections)
    vec4 box_min;
    vec4 box_max;
} pc;
#define DRAW_MATERIAL draw_material
#define DRAW_FRAME u
#define DRAW_EXPOSURE pc.exposure
#include "draw_values.glsl"
layout(constant_id = 0) const int LOOKUP = 0;
// 1: the pass writes the display image (include/display.glsl); 0: the linear image.
layout(constant_id = 1) const int DISPLAY = 0;

layout(location = 0) out vec4 out_color;

void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) {
        n = -n;
    }
    vec3 v = normalize(draw_camera_pos() - v_world);
    vec3 r = 2.0 * dot(v, n) * n - v;
    vec3 c;
    if (LOOKUP == 2) {
        vec3 re = mat3(u.view) * r;
        float m = 2.0 * sqrt(re.x * re.x + re.y * re.y + (re.z + 1.0) * (re.z + 1.0));
        vec2 st = vec2(re.x / max(m, 1e-8) + 0.5, 0.5 - re.y / max(m, 1e-8));
        c = textureLod(sphere_map, st, 0.0).rgb;
    } else {
        vec3 d = r;
        if (LOOKUP == 1) {
            d = box_project(v_world, r, pc.box_min.xyz, pc.box_max.xyz, pc.probe_pos.xyz);
        }
        c = textureLod(probe, d, pc.probe_pos.w).rgb;
    }
    // A perfect metal mirror reflects with Schlick's Fresnel (glTF's conductor Fresnel, F0 = the
    // base colour, F90 = 1): white at grazing angles.
    vec4 base = draw_material_values().base_color * v_color;
    float c1 = 1.0 - clamp(dot(n, v), 0.0, 1.0);
    float c2 = c1 * c1;
    vec3 fresnel = base.rgb + (vec3(1.0) - base.rgb) * (c2 * c2 * c1);
    out_color = vec4(fresnel * c, 1.0);
    if (DISPLAY != 0) {
        out_color = display_encode(out_color, draw_exposure());
    }
}
