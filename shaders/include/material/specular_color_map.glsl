// Feature FEATURE_SPECULAR_COLOR_MAP: KHR_materials_specular's specularColorTexture (sRGB,
// decoded by the sampler): RGB scales the dielectric F0's colour.
void feature_specular_color_map(inout Surface s) {
    s.specular_color *= SAMPLE(specular_color_tex, v_tex67.xy).rgb;
}
