// Feature FEATURE_METAL_ROUGH_MAP: glTF's metallicRoughnessTexture (linear): G scales the
// roughness factor, B the metalness factor.
void feature_metal_rough_map(inout Surface s) {
    vec4 t = SAMPLE(metal_rough_tex, v_tex45.xy);
    s.roughness *= t.g;
    s.metallic *= t.b;
}
