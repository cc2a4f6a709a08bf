#version 460
// The accumulation buffer's "add with weight" as a compute pass: accum += weight · source, read
// and written as a storage image (the alternative to the blend pass, for measurement). One
// variant per buffer format (the storage format qualifier is part of the shader).
// @variant f16 FMT_F16=1
// @variant unorm16 FMT_UNORM16=1
layout(local_size_x = 8, local_size_y = 8) in;
#if defined(FMT_F16)
layout(set = 0, binding = 0, rgba16f) uniform image2D accum;
#elif defined(FMT_UNORM16)
layout(set = 0, binding = 0, rgba16) uniform image2D accum;
#else
layout(set = 0, binding = 0, rgba32f) uniform image2D accum;
#endif
layout(set = 0, binding = 1) uniform sampler2D source;
layout(push_constant) uniform Push { vec4 params; } pc;  // x: weight, zw: size

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, ivec2(pc.params.zw)))) {
        return;
    }
    imageStore(accum, p, imageLoad(accum, p) + pc.params.x * texelFetch(source, p, 0));
}
