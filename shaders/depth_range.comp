#version 460
// Depth-fitted cascades (SDSM, Lauritzen et al. 2011, "Sample Distribution Shadow Maps"): the
// camera's depth buffer reduced to the nearest and farthest view depth of what it sees
// (engine/passes/depth_range.rs). Each workgroup reduces 16 x 16 pixels in shared memory, then
// one atomic per workgroup merges into the result; positive floats order as their bits, so the
// atomics compare the bits.
layout(local_size_x = 16, local_size_y = 16) in;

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

shared uint s_min;
shared uint s_max;
shared uint s_pixels;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        s_min = 0x7f7fffffu;
        s_max = 0u;
        s_pixels = 0u;
    }
    barrier();
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x < int(pc.params.z) && p.y < int(pc.params.w)) {
        float d = texelFetch(depth_map, p, 0).r;
        if (d < 1.0) {
            // Vulkan perspective depth (0 at near, 1 at far) to the distance along the view axis.
            float n = pc.params.x;
            float f = pc.params.y;
            float z = n * f / (f - d * (f - n));
            atomicMin(s_min, floatBitsToUint(z));
            atomicMax(s_max, floatBitsToUint(z));
            atomicAdd(s_pixels, 1u);
        }
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u && s_pixels > 0u) {
        atomicMin(range.z_min, s_min);
        atomicMax(range.z_max, s_max);
        atomicAdd(range.pixels, s_pixels);
    }
}
