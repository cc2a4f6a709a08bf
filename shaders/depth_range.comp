#version 460
// Depth-fitted cascades (SDSM, Lauritzen et al. 2011, "Sample Distribution Shadow Maps"): the
// camera's depth buffer reduced to the nearest and farthest view depth of what it sees
// (engine/passes/depth_range.rs); positive floats order as their bits, so the global atomics
// compare the bits.
layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler2D depth_map;
layout(std430, set = 0, binding = 1) buffer Range {
    uint z_min;  // float bits; reset by the host to the largest float before the frame
    uint z_max;  // float bits; reset to 0
    uint pixels;
    uint pad;
} range;

layout(push_constant) uniform Push {
    vec4 params;  // x: camera near, y: camera far, z: width, w: height
} pc;

// Each invocation reduces an 8 x 8 block of pixels in registers and merges it with three global
// atomics: no shared memory and no barrier (on lavapipe a workgroup barrier, or a halving
// reduction in shared memory, cost more than the whole reduction).
const uint BLOCK = 8u;

void main() {
    float n = pc.params.x;
    float f = pc.params.y;
    ivec2 size = ivec2(pc.params.zw);
    ivec2 base = ivec2(gl_GlobalInvocationID.xy) * int(BLOCK);
    float lo = 3.4e38;
    float hi = 0.0;
    uint count = 0u;
    for (uint j = 0u; j < BLOCK; ++j) {
        for (uint i = 0u; i < BLOCK; ++i) {
            ivec2 p = base + ivec2(i, j);
            if (p.x < size.x && p.y < size.y) {
                float d = texelFetch(depth_map, p, 0).r;
                if (d < 1.0) {
                    lo = min(lo, d);
                    hi = max(hi, d);
                    count += 1u;
                }
            }
        }
    }
    if (count > 0u) {
        // Vulkan perspective depth (0 at near, 1 at far) to the distance along the view axis:
        // monotonic, so the block's extremes convert once.
        atomicMin(range.z_min, floatBitsToUint(n * f / (f - lo * (f - n))));
        atomicMax(range.z_max, floatBitsToUint(n * f / (f - hi * (f - n))));
        atomicAdd(range.pixels, count);
    }
}
