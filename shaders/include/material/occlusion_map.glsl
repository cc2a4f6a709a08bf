// Feature FEATURE_OCCLUSION_MAP: ambient occlusion from the texture's red channel, blended
// toward 1 by the material's occlusion strength; it darkens the ambient term only.
void feature_occlusion_map(inout Surface s) {
    s.occlusion = mix(1.0, SAMPLE(occlusion_tex, v_tex23.xy).r, M.params.y);
}
