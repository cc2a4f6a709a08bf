// Feature FEATURE_LIGHT_MAP: the baked lights' direct irradiance (linear RGB, usually on
// TEXCOORD_1) times the material's light-map scale; the lighting multiplies it with the diffuse
// reflectance and skips the lights baked into it.
void feature_light_map(inout Surface s) {
    s.irradiance = texture(light_map_tex, v_tex8).rgb * M.params2.w;
}
