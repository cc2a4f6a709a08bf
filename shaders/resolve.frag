#version 460
// Tonemap-aware resolve of a multisampled linear image (engine/passes/resolve.rs): each sample
// is compressed by T(c) = c / (1 + luminance(c)) before averaging and the mean expanded by
// T^-1(m) = m / (1 - luminance(m)) after. With w_i = 1 / (1 + l_i) the result is the weighted
// mean sum(w_i c_i) / sum(w_i) (luminance(m) = 1 - mean(w_i)), computed that way: a highlight far
// above white then covers its pixel in proportion to its coverage of the display, not of the
// radiance (Karis 2014, "High-quality temporal supersampling").
layout(binding = 0) uniform sampler2DMS samples_tex;
layout(location = 0) out vec4 out_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    int n = textureSamples(samples_tex);
    vec4 sum = vec4(0.0);
    float weights = 0.0;
    for (int i = 0; i < n; ++i) {
        vec4 c = texelFetch(samples_tex, p, i);
        float w = 1.0 / (1.0 + max(dot(c.rgb, vec3(0.2126, 0.7152, 0.0722)), 0.0));
        sum += c * w;
        weights += w;
    }
    out_color = sum / weights;
}
