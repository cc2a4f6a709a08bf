// Feature FEATURE_SHEEN: KHR_materials_sheen, the "Charlie" sheen lobe (include/scene.glsl
// sheen_brdf_cos) in the sheen colour over the material, whose layers are scaled by
// min(1 - max(colour) E(n.v), 1 - max(colour) E(n.l)) (the extension's albedo scaling; the
// environment's share by 1 - max(colour) E(n.v)), E the white lobe's directional albedo from
// the generated table (sheen_table, below); the scaling is kept at least 0, since at
// grazing views a smooth sheen's albedo passes 1 (E(0.05, 0.1) = 1.03: the visibility fit does
// not bound it there). Under the clear coat, if there is one.
// Its textures (FEATURE_SHEEN_COLOR_MAP, _ROUGHNESS_MAP) take coordinates computed per fragment
// (include/material.glsl fragment_uv).

// One value of the albedo table (the frame uniforms' sheen_albedo: engine/view/sheen_albedo.rs,
// 32 x 32 values, four to a vector; a uniform block, not a constant array, which lavapipe would
// copy into every invocation).
float sheen_table(int k) {
    return DRAW_FRAME.sheen_albedo[k / 4][k % 4];
}

// E(n.v, roughness), bilinear in the table (both axes 0..1 over its points).
float sheen_albedo(float ndv, float roughness) {
    const int n = 32;
    vec2 p = clamp(vec2(ndv, roughness), 0.0, 1.0) * float(n - 1);
    ivec2 i = min(ivec2(p), ivec2(n - 2));
    vec2 f = p - vec2(i);
    int k = i.y * n + i.x;
    float lo = mix(sheen_table(k), sheen_table(k + 1), f.x);
    float hi = mix(sheen_table(k + n), sheen_table(k + n + 1), f.x);
    return mix(lo, hi, f.y);
}

void feature_sheen(inout Surface s) {
    s.sheen_color = DRAW_MATERIAL.params6.rgb;
    s.sheen_roughness = DRAW_MATERIAL.params6.a;
}

// Feature FEATURE_SHEEN_COLOR_MAP: sheenColorTexture's RGB (sRGB) scales the colour.
void feature_sheen_color_map(inout Surface s) {
    s.sheen_color *= SAMPLE(sheen_color_tex, fragment_uv(TEX_SHEEN_COLOR)).rgb;
}

// Feature FEATURE_SHEEN_ROUGHNESS_MAP: sheenRoughnessTexture's A scales the roughness.
void feature_sheen_roughness_map(inout Surface s) {
    s.sheen_roughness *= SAMPLE(sheen_roughness_tex, fragment_uv(TEX_SHEEN_ROUGHNESS)).a;
}
