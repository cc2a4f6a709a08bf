// Feature FEATURE_ALPHA_TO_COVERAGE: glTF MASK in a multisampled frame. The alpha is sharpened
// to the pixel's footprint, (alpha - cutoff) / fwidth(alpha) + 0.5, so that the cutoff's contour
// crosses the pixel over one pixel's width of alpha instead of the texture's blur, then rounded
// to the nearest count of the pixel's MSAA_SAMPLES samples, which the fragment covers through its
// sample mask (no samples: dropped). The shader writes the mask itself rather than leaving it to
// the pipeline's alpha to coverage, whose alpha-to-mask mapping is the implementation's: one
// rounded up, biasing every partly covered edge pixel by about half a sample. The covered
// samples start at an offset hashed from the fragment's depth, so overlapping cards cover
// different samples (as the union of their coverage should) instead of the same ones.
// Only the COVERAGE variants of the lighting shader are made with this bit.
#ifdef COVERAGE
// A 32-bit integer hash ("lowbias32", C. Wellons 2018, hash-prospector).
uint coverage_hash(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}
#endif

void feature_alpha_to_coverage(inout Surface s) {
    float a = s.base.a;
    float coverage = clamp((a - M.params.z) / max(fwidth(a), 1e-4) + 0.5, 0.0, 1.0);
#ifdef COVERAGE
    uint n = uint(MSAA_SAMPLES);
    uint k = uint(coverage * float(n) + 0.5);
    if (k == 0u) {
        discard;
    }
    uint all_samples = n >= 32u ? 0xffffffffu : (1u << n) - 1u;
    uint first = k >= 32u ? 0xffffffffu : (1u << k) - 1u;
    uint r = coverage_hash(floatBitsToUint(gl_FragCoord.z)) % n;
    uint mask = r == 0u ? first : ((first << r) | (first >> (n - r))) & all_samples;
    gl_SampleMask[0] = int(mask);
    // The coverage is in the mask: the covered samples are opaque.
    s.base.a = 1.0;
#else
    s.base.a = coverage;
    if (coverage <= 0.0) {
        discard;
    }
#endif
}
