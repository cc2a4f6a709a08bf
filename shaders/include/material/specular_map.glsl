// Feature FEATURE_SPECULAR_MAP: KHR_materials_specular's specularTexture (linear): A scales the
// specular strength (the dielectric F0 and F90).
void feature_specular_map(inout Surface s) {
    s.specular *= SAMPLE(specular_tex, v_tex45.zw).a;
}
