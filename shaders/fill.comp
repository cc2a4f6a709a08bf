#version 460
// Test kernel: writes value[i] = i * scale + offset into a storage buffer.
// @variant squared SQUARED=1
layout(local_size_x = 64) in;
layout(set = 0, binding = 0) buffer Out { uint values[]; };
layout(push_constant) uniform Push { uint count; uint scale; uint offset; } pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
#ifdef SQUARED
    values[i] = i * i;
#else
    values[i] = i * pc.scale + pc.offset;
#endif
}
