// Feature FEATURE_ALPHA_TO_COVERAGE: glTF MASK in a multisampled frame. The alpha is sharpened
// to the pixel's footprint, (alpha - cutoff) / fwidth(alpha) + 0.5, so the cutoff's contour
// crosses the pixel over one pixel's width of alpha instead of the texture's blur, and the
// pipeline's alpha to coverage turns it into the fraction of the pixel's samples covered. A
// fragment that covers no sample is dropped (what the coverage would do, without shading it).
void feature_alpha_to_coverage(inout Surface s) {
    float a = s.base.a;
    s.base.a = clamp((a - M.params.z) / max(fwidth(a), 1e-4) + 0.5, 0.0, 1.0);
    if (s.base.a <= 0.0) {
        discard;
    }
}
