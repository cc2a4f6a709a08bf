#version 460
// Film grain: each pixel's linear colour times 1 + strength * (2u - 1), u uniform in [0, 1)
// from a hash of the pixel and the frame's seed, so the image's mean is kept and the grain's
// variance is strength^2 / 3 of the squared colour. The hash is PCG (Jarzynski and Olano, "Hash
// Functions for GPU Rendering", JCGT 9(3), 2020), chained over x, y and the seed;
// engine/passes/grain.rs `noise` is the same function on the CPU.
layout(location = 0) in vec2 v_uv;
layout(set = 0, binding = 0) uniform sampler2D hdr;
// x: strength in [0, 1]; y: the seed (an integer below 2^24).
layout(push_constant) uniform Push { vec4 params; } pc;
layout(location = 0) out vec4 out_color;

uint pcg(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 c = texelFetch(hdr, p, 0);
    uint h = pcg(uint(p.x) + pcg(uint(p.y) + pcg(uint(pc.params.y))));
    float u = float(h >> 8) * (1.0 / 16777216.0);
    out_color = vec4(c.rgb * (1.0 + pc.params.x * (2.0 * u - 1.0)), c.a);
}
