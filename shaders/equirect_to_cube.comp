#version 460
// An equirectangular (longitude-latitude) radiance image to mip 0 of a cube: texel direction
// d (+Y up) reads u = 0.5 + atan2(d.x, -d.z) / 2pi, v = acos(clamp(d.y, -1, 1)) / pi, pixel row 0
// at the top, bilinear, wrapping in u and clamped at the poles (the CPU twin is
// engine/passes/mirror.rs `equirect_radiance`). The source is RGBA16F, already times the
// intensity and clamped to the half float's range on upload (engine/passes/equirect.rs), read
// by texelFetch: one sampler cannot wrap in u and clamp in v, so the bilinear weights are
// computed here.
#include "ibl.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler2D equirect;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image2DArray cube;
layout(push_constant) uniform Push {
    uint size;  // face size
} pc;

vec3 texel(ivec2 p, ivec2 dim) {
    p.x = ((p.x % dim.x) + dim.x) % dim.x;
    p.y = clamp(p.y, 0, dim.y - 1);
    return texelFetch(equirect, p, 0).rgb;
}

void main() {
    uvec3 id = gl_GlobalInvocationID;
    if (id.x >= pc.size || id.y >= pc.size) {
        return;
    }
    vec3 d = ibl_texel_direction(int(id.z), id.xy, pc.size);
    ivec2 dim = textureSize(equirect, 0);
    float u = 0.5 + atan(d.x, -d.z) / 6.283185307;
    float v = acos(clamp(d.y, -1.0, 1.0)) / 3.141592654;
    vec2 xy = vec2(u * float(dim.x), v * float(dim.y)) - 0.5;
    vec2 f = xy - floor(xy);
    ivec2 p = ivec2(floor(xy));
    vec3 top = mix(texel(p, dim), texel(p + ivec2(1, 0), dim), f.x);
    vec3 bottom = mix(texel(p + ivec2(0, 1), dim), texel(p + ivec2(1, 1), dim), f.x);
    vec3 c = mix(top, bottom, f.y);
    imageStore(cube, ivec3(id), vec4(c, 1.0));
}
