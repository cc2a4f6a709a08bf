// Shadow-map lookups for the lighting pass. Filter, bias mode and kernel are specialization
// constants (engine/passes/forward.rs), so each pipeline holds exactly one filter.
#ifndef TEXMAP_SHADOW_GLSL
#define TEXMAP_SHADOW_GLSL

#include "config.glsl"

struct ShadowInfo {
    mat4 view_proj;
    vec4 light;    // xyz: direction toward the light (directional) or position; w: 0 directional, 1 spot, 2 point
    vec4 axis;     // xyz: spot axis; w: near distance (spot)
    vec4 params;   // x: texel (world units, or per unit of distance for spots), y: normal-offset texels,
                   // z: depth quantum, w: map size
    vec4 params2;  // x: filter radius (texels), y: Poisson radius (texels), z: PCSS light size (UV), w: far
};

// A cascaded slot's cascades (engine/view/cascades.rs): layer i of the slot's map is cascade i,
// for view depths (along `forward` from `eye`) up to ends[i / 4][i % 4].
struct CascadeInfo {
    mat4 view_proj[MAX_CASCADES];
    // Cascade i's map coordinates from cascade 0's (the cascades share the light's rotation and
    // depth range): ndc_i.xy = xform[i].xy * ndc_0.xy + xform[i].zw.
    vec4 xform[MAX_CASCADES];
    vec4 ends[MAX_CASCADES / 4];
    vec4 texel[MAX_CASCADES / 4];  // each cascade's texel size (world units)
    vec4 eye;      // xyz: the camera the cascades were fitted to; w: blend fraction
    vec4 forward;  // xyz: its unit view axis; w: where the first cascade starts
};

// The first VERTEX_SHADOW_SLOTS slots' map coordinates come from the vertex stage (forward.vert),
// where they are exact: the light's clip position VP (p, 1) and the clip offset of the normal
// VP (n, 0) are linear in the world position p and the unnormalised normal n, so interpolating
// them gives each pixel's own values, and the pixel adds the normal offset as
// clip = VP (p, 1) + offset / |n| VP (n, 0). The same holds for a spot's distance along its axis,
// (p - light) . axis, and for the normal's slope against the light, n . axis. Slots beyond
// those, and point lights' cubes, are computed per pixel from the uniform block.
// (VERTEX_SHADOW_SLOTS is in config.glsl.)

// Interleaved gradient noise (Jimenez 2014, "Next Generation Post Processing in Call of Duty:
// Advanced Warfare"): a per-pixel rotation that turns banding into fine noise.
float ign(vec2 pixel) {
    return fract(52.9829189 * fract(dot(pixel, vec2(0.06711056, 0.00583715))));
}

#include "poisson.glsl"


#endif
