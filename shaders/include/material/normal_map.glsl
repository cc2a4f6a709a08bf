// Feature FEATURE_NORMAL_MAP: a tangent-space normal map (glTF: +Y up, scaled in xy by the
// material's normal scale) through the per-vertex tangent frame, re-orthogonalised per fragment
// (Gram-Schmidt); the bitangent's sign comes from the tangent's w (mirrored UVs, mirroring
// transforms). Degenerate frames and maps keep the interpolated normal. With
// FEATURE_OBJECT_NORMALS the map holds object-space normals instead, transformed like vertex
// normals (inverse transpose of the model matrix) and turned to the viewer's side on back faces.
// The normal a tangent-space map's texel `texel` (in [0, 1]) gives around unit normal n, its xy
// scaled by `scale` (also the clearcoat layer's normal map, include/material/clearcoat.glsl).
vec3 tangent_space_normal(vec3 n, vec3 texel, float scale) {
    vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
    t = dot(t, t) > 1e-12 ? normalize(t) : vec3(1.0, 0.0, 0.0);
    vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
    vec3 ts = texel * 2.0 - 1.0;
    ts.xy *= scale;
    vec3 mapped = t * ts.x + b * ts.y + n * ts.z;
    return dot(mapped, mapped) > 1e-12 ? normalize(mapped) : n;
}

void feature_normal_map(inout Surface s) {
    vec3 n = s.n;
    if (HAS_FEATURE(FEATURE_OBJECT_NORMALS)) {
        vec3 o = SAMPLE(normal_tex, v_tex01.zw).xyz * 2.0 - 1.0;
        vec3 w = transpose(inverse(mat3(pc.model))) * o;
        w = gl_FrontFacing ? w : -w;
        s.n = dot(w, w) > 1e-12 ? normalize(w) : n;
        return;
    }
    s.n = tangent_space_normal(n, SAMPLE(normal_tex, v_tex01.zw).xyz, M.params.x);
}
