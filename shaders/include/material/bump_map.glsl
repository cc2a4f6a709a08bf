// Feature FEATURE_BUMP_MAP: bump mapping (Blinn 1978, "Simulation of Wrinkled Surfaces"). The
// surface is displaced by B = S h along its normal (S: the material's bump scale in world units,
// h: the height field in [0, 1], high h outward), and the perturbed normal is
//     N' = N + (B_u (N x P_v) - B_v (N x P_u)) / |N|,   N = P_u x P_v,
// with P_u, P_v the surface's derivatives along the height map's u and v. glTF's v runs down the
// image, so P_u x P_v can point inward: it is oriented by the facing normal first. On a plane this
// is exactly n - S grad(h), the gradient in world units.
//
// P_u and P_v come from the screen-space derivatives of the world position and of uv: within a
// triangle P is affine in uv, so dP = P_u du + P_v dv holds exactly for the 2x2 quad's
// differences. B_u, B_v: forward or central differences of the height one texel apart (bilinear,
// mip 0), or (BUMP_SCREEN) the screen-space derivatives of the height itself through the surface
// gradient (Mikkelsen 2010, "Bump Mapping Unparametrized Surfaces on the GPU"), which needs no
// extra taps and no parameterisation. Degenerate texture coordinates keep the normal.
float bump_height(vec2 uv) {
    return textureLod(height_tex, uv, 0.0).r;
}

void feature_bump_map(inout Surface s) {
    // Heights at the (parallax-shifted) coordinates; P_u, P_v from the unshifted ones, which
    // are affine over the triangle.
    vec2 uv = TEXCOORD(v_tex67.zw);
    vec3 n = s.n;
    float scale = M.params3.x;
    int scheme = int(M.params3.y + 0.5);
    vec3 dpdx = dFdx(v_world);
    vec3 dpdy = dFdy(v_world);
    vec3 bumped;
    if (scheme == BUMP_SCREEN) {
        float h = texture(height_tex, uv).r;
        float dbx = scale * dFdx(h);
        float dby = scale * dFdy(h);
        vec3 r1 = cross(dpdy, n);
        vec3 r2 = cross(n, dpdx);
        float det = dot(dpdx, r1);
        bumped = abs(det) * n - (det < 0.0 ? -1.0 : 1.0) * (dbx * r1 + dby * r2);
    } else {
        vec2 duvdx = dFdx(v_tex67.zw);
        vec2 duvdy = dFdy(v_tex67.zw);
        float det = duvdx.x * duvdy.y - duvdx.y * duvdy.x;
        if (!(abs(det) > 1e-20)) {
            return;
        }
        vec3 pu = (dpdx * duvdy.y - dpdy * duvdx.y) / det;
        vec3 pv = (dpdy * duvdx.x - dpdx * duvdy.x) / det;
        vec2 texel = 1.0 / vec2(textureSize(height_tex, 0));
        vec2 du = vec2(texel.x, 0.0);
        vec2 dv = vec2(0.0, texel.y);
        float hu;
        float hv;
        if (scheme == BUMP_FORWARD) {
            float h0 = bump_height(uv);
            hu = (bump_height(uv + du) - h0) / texel.x;
            hv = (bump_height(uv + dv) - h0) / texel.y;
        } else {
            hu = (bump_height(uv + du) - bump_height(uv - du)) / (2.0 * texel.x);
            hv = (bump_height(uv + dv) - bump_height(uv - dv)) / (2.0 * texel.y);
        }
        vec3 big_n = cross(pu, pv);
        float sigma = dot(big_n, n) < 0.0 ? -1.0 : 1.0;
        bumped = length(big_n) * n + sigma * scale * (hu * cross(n, pv) - hv * cross(n, pu));
    }
    s.n = dot(bumped, bumped) > 1e-30 ? normalize(bumped) : n;
}
