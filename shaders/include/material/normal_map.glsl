// Feature FEATURE_NORMAL_MAP: a tangent-space normal map (glTF: +Y up, scaled in xy by the
// material's normal scale) through the per-vertex tangent frame, re-orthogonalised per fragment
// (Gram-Schmidt); the bitangent's sign comes from the tangent's w (mirrored UVs, mirroring
// transforms). Degenerate frames and maps keep the interpolated normal.
void feature_normal_map(inout Surface s) {
    vec3 n = s.n;
    vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
    t = dot(t, t) > 1e-12 ? normalize(t) : vec3(1.0, 0.0, 0.0);
    vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
    vec3 ts = texture(normal_tex, v_tex01.zw).xyz * 2.0 - 1.0;
    ts.xy *= M.params.x;
    vec3 mapped = t * ts.x + b * ts.y + n * ts.z;
    s.n = dot(mapped, mapped) > 1e-12 ? normalize(mapped) : n;
}
