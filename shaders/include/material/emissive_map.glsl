// Feature FEATURE_EMISSIVE_MAP: the emissive texture times the emissive factor.
void feature_emissive_map(inout Surface s) {
    s.emissive *= SAMPLE(emissive_tex, v_tex23.zw).rgb;
}
