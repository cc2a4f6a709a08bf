// Feature FEATURE_SPECULAR_AA: geometric and normal-map specular anti-aliasing. The shading
// normal's change across the pixel (its screen-space derivatives) is a distribution of normals
// the pixel averages; its variance widens the GGX lobe (alpha^2 += min(2 sigma^2 |dn|^2, kappa)),
// so a highlight smaller than a pixel spreads over the pixel instead of flickering on and off
// as the surface moves. Kernel variance sigma^2 = 0.25 and clamp kappa = 0.18 from Tokuyoshi and
// Kaplanyan, "Improved Geometric Specular Antialiasing" (I3D 2019).
const float SPECULAR_AA_VARIANCE = 0.25;
const float SPECULAR_AA_CLAMP = 0.18;

void feature_specular_aa(inout Surface s) {
    vec3 dx = dFdx(s.n);
    vec3 dy = dFdy(s.n);
    float kernel = min(2.0 * SPECULAR_AA_VARIANCE * (dot(dx, dx) + dot(dy, dy)), SPECULAR_AA_CLAMP);
    float alpha = s.roughness * s.roughness;
    s.roughness = sqrt(sqrt(clamp(alpha * alpha + kernel, 0.0, 1.0)));
}
