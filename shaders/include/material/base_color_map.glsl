// Feature FEATURE_BASE_COLOR_MAP: the base-colour texture (sRGB, decoded by the sampler) times
// the factor and the vertex colour, at the texture's own UV set and transform (v_tex01.xy).
void feature_base_color_map(inout Surface s) {
    s.base *= SAMPLE(base_tex, v_tex01.xy);
}
