// Feature FEATURE_CHECKER: a procedural checker keeps the embedded scenes free of texture files;
// cells of 1 / frequency in UV set 0, every other one at 55%.
void feature_checker(inout Surface s) {
    ivec2 cell = ivec2(floor(TEXCOORD(v_uv.xy) * M.params2.y));
    s.base.rgb *= ((cell.x + cell.y) & 1) == 0 ? 1.0 : 0.55;
}
