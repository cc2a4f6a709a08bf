// Feature FEATURE_CLEARCOAT: KHR_materials_clearcoat, a clear coat over the material: the
// factor, the roughness, the coat's normal (the geometric normal unless its own map bends it)
// and its F0 (0.04: IOR 1.5). The layering itself is in the lighting (forward.frag): the
// specification's fresnel_coat, the layers below (emission included) scaled by
// 1 - clearcoat * Fc(nc.v) and the coat's GGX lobe added with weight clearcoat * Fc(nc.v).
// Its textures (FEATURE_CLEARCOAT_MAP, _ROUGHNESS_MAP, _NORMAL_MAP) are sampled at coordinates
// computed per fragment (include/material.glsl fragment_uv).
void feature_clearcoat(inout Surface s) {
    vec4 p = DRAW_MATERIAL.params5;
    s.clearcoat = p.x;
    s.clearcoat_roughness = p.y;
    s.clearcoat_f0 = p.w;
    s.clearcoat_n = s.ng;
}

// Feature FEATURE_CLEARCOAT_MAP: clearcoatTexture's R scales the factor.
void feature_clearcoat_map(inout Surface s) {
    s.clearcoat *= SAMPLE(clearcoat_tex, fragment_uv(TEX_CLEARCOAT)).r;
}

// Feature FEATURE_CLEARCOAT_ROUGHNESS_MAP: clearcoatRoughnessTexture's G scales the roughness.
void feature_clearcoat_roughness_map(inout Surface s) {
    s.clearcoat_roughness *= SAMPLE(clearcoat_roughness_tex, fragment_uv(TEX_CLEARCOAT_ROUGHNESS)).g;
}

// Feature FEATURE_CLEARCOAT_NORMAL_MAP: clearcoatNormalTexture bends the coat's normal through
// the same tangent frame as the base's normal map (scaled by its own scale); the base keeps its
// own normal.
void feature_clearcoat_normal_map(inout Surface s) {
    vec3 texel = SAMPLE(clearcoat_normal_tex, fragment_uv(TEX_CLEARCOAT_NORMAL)).xyz;
    s.clearcoat_n = tangent_space_normal(s.ng, texel, DRAW_MATERIAL.params5.z);
}
