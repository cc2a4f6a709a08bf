//! CPU truth for image-based lighting, in double precision: the split-sum's terms (the DFG
//! table), the brute-force prefiltered texel, spherical-harmonic and brute-force irradiance, and a
//! Monte Carlo integral of the glTF BRDF against an environment at one surface point.
//!
//! The BRDF is the lighting shader's (`shaders/include/scene.glsl` `brdf_gltf`): GGX
//! distribution D, the separable Smith-GGX visibility V (which holds 1 / (4 n·l n·v)), Schlick's
//! Fresnel F = F0 + (F90 − F0)(1 − v·h)⁵; dielectric = (1 − max F) base / π + F D V, metal =
//! F D V with F0 = base, F90 = 1, mixed by metalness. With energy compensation the specular lobes
//! are scaled by 1 + F0 (1 / E(n·v) − 1), E the lobe's directional albedo for F0 = F90 = 1
//! (Fdez-Agüera 2019, "A Multiple-Scattering Microfacet Model for Real-Time Image-based
//! Lighting"; the form Filament uses).
//!
//! Randomness is a stratified (jittered) grid from a fixed-seed SplitMix64, so every truth is
//! reproducible.
#![forbid(unsafe_code)]

use glam::DVec3;
use std::f64::consts::PI;

/// The cube faces in Vulkan order (+X, −X, +Y, −Y, +Z, −Z): the face's axis, and the
/// directions in which s (texel column) and t (texel row) grow.
pub const FACES: [[DVec3; 3]; 6] = [
    [DVec3::X, DVec3::NEG_Z, DVec3::NEG_Y],
    [DVec3::NEG_X, DVec3::Z, DVec3::NEG_Y],
    [DVec3::Y, DVec3::X, DVec3::Z],
    [DVec3::NEG_Y, DVec3::X, DVec3::NEG_Z],
    [DVec3::Z, DVec3::X, DVec3::NEG_Y],
    [DVec3::NEG_Z, DVec3::NEG_X, DVec3::NEG_Y],
];

/// The unit direction through the centre of texel (x, y) of face `face` of an `n`² cube.
pub fn texel_direction(face: usize, x: u32, y: u32, n: u32) -> DVec3 {
    let [axis, s, t] = FACES[face];
    let sc = (x as f64 + 0.5) / n as f64 * 2.0 - 1.0;
    let tc = (y as f64 + 0.5) / n as f64 * 2.0 - 1.0;
    (axis + s * sc + t * tc).normalize()
}

/// The exact solid angle of texel (x, y) of an `n`² cube face: the integral of
/// du dv / (1 + u² + v²)^{3/2} over the texel, from its antiderivative atan2(uv, √(u² + v² + 1)).
pub fn texel_solid_angle(x: u32, y: u32, n: u32) -> f64 {
    let f = |u: f64, v: f64| (u * v).atan2((u * u + v * v + 1.0).sqrt());
    let c = |i: u32| i as f64 / n as f64 * 2.0 - 1.0;
    let (u0, u1, v0, v1) = (c(x), c(x + 1), c(y), c(y + 1));
    f(u1, v1) - f(u0, v1) - f(u1, v0) + f(u0, v0)
}

/// The face and the texel coordinates s, t ∈ [0, 1] that direction `d` meets.
pub fn face_st(d: DVec3) -> (usize, f64, f64) {
    let a = d.abs();
    let face = if a.x >= a.y && a.x >= a.z {
        usize::from(d.x < 0.0)
    } else if a.y >= a.z {
        2 + usize::from(d.y < 0.0)
    } else {
        4 + usize::from(d.z < 0.0)
    };
    let [axis, s, t] = FACES[face];
    let ma = d.dot(axis).max(1e-300);
    (face, 0.5 * (d.dot(s) / ma + 1.0), 0.5 * (d.dot(t) / ma + 1.0))
}

/// An environment as a cube of linear radiance texels (face-major, rows top first).
#[derive(Debug, Clone)]
pub struct CubeEnv {
    /// Face size in texels.
    pub size: u32,
    /// `6 · size²` texels.
    pub texels: Vec<DVec3>,
}

impl CubeEnv {
    /// Every texel from `f(direction through its centre)`.
    pub fn from_fn(size: u32, f: impl Fn(DVec3) -> DVec3) -> Self {
        let mut texels = Vec::with_capacity(6 * (size * size) as usize);
        for face in 0..6 {
            for y in 0..size {
                for x in 0..size {
                    texels.push(f(texel_direction(face, x, y, size)));
                }
            }
        }
        Self { size, texels }
    }

    /// Every texel: (direction, solid angle, radiance).
    pub fn texels(&self) -> impl Iterator<Item = (DVec3, f64, DVec3)> + '_ {
        let n = self.size;
        (0..6usize).flat_map(move |face| {
            (0..n).flat_map(move |y| {
                (0..n).map(move |x| {
                    let i = (face as u32 * n * n + y * n + x) as usize;
                    (
                        texel_direction(face, x, y, n),
                        texel_solid_angle(x, y, n),
                        self.texels[i],
                    )
                })
            })
        })
    }

    /// The texel direction `d` meets (nearest, no filtering).
    pub fn nearest(&self, d: DVec3) -> DVec3 {
        let (face, s, t) = face_st(d);
        let n = self.size;
        let x = ((s * n as f64) as u32).min(n - 1);
        let y = ((t * n as f64) as u32).min(n - 1);
        self.texels[(face as u32 * n * n + y * n + x) as usize]
    }
}

/// The GGX distribution at n·h for α² = `a2`.
pub fn ggx_d(ndh: f64, a2: f64) -> f64 {
    let d = ndh * ndh * (a2 - 1.0) + 1.0;
    a2 / (PI * d * d)
}

/// The separable Smith-GGX visibility V = G / (4 n·l n·v) for α² = `a2`.
pub fn smith_vis(ndl: f64, ndv: f64, a2: f64) -> f64 {
    let gl = ndl + (a2 + (1.0 - a2) * ndl * ndl).sqrt();
    let gv = ndv + (a2 + (1.0 - a2) * ndv * ndv).sqrt();
    1.0 / (gl * gv)
}

/// α² of perceptual roughness `r` (α = r², clamped as the shader does).
pub fn alpha2(r: f64) -> f64 {
    let a = r.clamp(0.0, 1.0).powi(2);
    (a * a).max(1e-7)
}

/// An orthonormal basis (t, b) around unit `n` (Duff et al. 2017, "Building an Orthonormal
/// Basis, Revisited").
pub fn basis(n: DVec3) -> (DVec3, DVec3) {
    let s = 1f64.copysign(n.z);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x),
        DVec3::new(b, s + n.y * n.y * a, -n.y),
    )
}

/// A GGX-distributed half vector around `n` from (u1, u2) ∈ [0, 1)²: pdf D(h) (n·h).
pub fn ggx_half_vector(n: DVec3, u1: f64, u2: f64, a2: f64) -> DVec3 {
    let cos = ((1.0 - u1) / (1.0 + (a2 - 1.0) * u1)).max(0.0).sqrt();
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let phi = 2.0 * PI * u2;
    let (t, b) = basis(n);
    (t * (sin * phi.cos()) + b * (sin * phi.sin()) + n * cos).normalize()
}

/// A cosine-distributed direction around `n` from (u1, u2): pdf (n·l) / π.
pub fn cosine_direction(n: DVec3, u1: f64, u2: f64) -> DVec3 {
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    let (t, b) = basis(n);
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}

/// A reproducible stream of uniform numbers in [0, 1) (SplitMix64).
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next number in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `strata`² jittered points of the unit square.
fn stratified(strata: u32, rng: &mut Rng) -> impl Iterator<Item = (f64, f64)> + '_ {
    let n = strata.max(1);
    (0..n * n).map(move |i| {
        let (x, y) = ((i % n) as f64, (i / n) as f64);
        ((x + rng.uniform()) / n as f64, (y + rng.uniform()) / n as f64)
    })
}

/// The split sum's view-dependent terms at n·v = `ndv` and perceptual roughness `r`, by
/// stratified Monte Carlo with `strata`² samples per term:
/// - `[0]` A = ∫ D V (1 − Fc) (n·l) dl and `[1]` B = ∫ D V Fc (n·l) dl, Fc = (1 − v·h)⁵, so a
///   specular lobe's directional albedo is F0 A + F90 B;
/// - `[2]` C = ∫ Fc (n·l) / π dl, so the glTF diffuse lobe's weight 1 − F integrates to
///   (1 − F0) − (F90 − F0) C (independent of roughness).
pub fn dfg(ndv: f64, r: f64, strata: u32) -> [f64; 3] {
    let ndv = ndv.clamp(1e-4, 1.0);
    let a2 = alpha2(r);
    let n = DVec3::Z;
    let v = DVec3::new((1.0 - ndv * ndv).max(0.0).sqrt(), 0.0, ndv);
    let mut rng = Rng::new(0x5eed_0001 ^ (ndv.to_bits() >> 7) ^ r.to_bits());
    let count = (strata.max(1) * strata.max(1)) as f64;
    let (mut a, mut b) = (0.0, 0.0);
    for (u1, u2) in stratified(strata, &mut rng) {
        let h = ggx_half_vector(n, u1, u2, a2);
        let vdh = v.dot(h);
        let l = h * (2.0 * vdh) - v;
        let (ndl, ndh) = (l.z, h.z);
        if ndl <= 0.0 || vdh <= 0.0 {
            continue;
        }
        // D V (n·l) / pdf, pdf = D (n·h) / (4 v·h).
        let w = smith_vis(ndl, ndv, a2) * ndl * 4.0 * vdh / ndh;
        let fc = (1.0 - vdh).powi(5);
        a += w * (1.0 - fc);
        b += w * fc;
    }
    let mut c = 0.0;
    for (u1, u2) in stratified(strata, &mut rng) {
        let l = cosine_direction(n, u1, u2);
        let h = (l + v).normalize();
        c += (1.0 - v.dot(h).clamp(0.0, 1.0)).powi(5);
    }
    [a / count, b / count, c / count]
}

/// The prefiltered radiance along `n` for perceptual roughness `r`, by brute force over every
/// texel of `env`: the mean of L(l) weighted by D(h) (n·l) with n = v = r̂ (the split sum's
/// assumption) and h the half vector of l and n. At r = 0 the texel along n.
pub fn prefiltered(env: &CubeEnv, n: DVec3, r: f64) -> DVec3 {
    let n = n.normalize();
    if r <= 0.0 {
        return env.nearest(n);
    }
    let a2 = alpha2(r);
    let (mut sum, mut weight) = (DVec3::ZERO, 0.0);
    for (l, dw, radiance) in env.texels() {
        let ndl = n.dot(l);
        if ndl <= 0.0 {
            continue;
        }
        let h = (l + n).normalize();
        let w = ggx_d(n.dot(h), a2) * ndl * dw;
        sum += radiance * w;
        weight += w;
    }
    if weight > 0.0 {
        sum / weight
    } else {
        env.nearest(n)
    }
}

/// The nine real spherical-harmonic basis functions of bands 0–2 at unit `d` (Ramamoorthi and
/// Hanrahan 2001, "An Efficient Representation for Irradiance Environment Maps", eq. 3).
pub fn sh9_basis(d: DVec3) -> [f64; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        0.282_094_791_773_878_1,
        0.488_602_511_902_919_9 * y,
        0.488_602_511_902_919_9 * z,
        0.488_602_511_902_919_9 * x,
        1.092_548_430_592_079_2 * x * y,
        1.092_548_430_592_079_2 * y * z,
        0.315_391_565_252_52 * (3.0 * z * z - 1.0),
        1.092_548_430_592_079_2 * x * z,
        0.546_274_215_296_039_6 * (x * x - y * y),
    ]
}

/// The cosine lobe's band factors Â_l (π, 2π/3, π/4) per coefficient.
pub const SH9_COSINE: [f64; 9] = [
    PI,
    2.0 * PI / 3.0,
    2.0 * PI / 3.0,
    2.0 * PI / 3.0,
    PI / 4.0,
    PI / 4.0,
    PI / 4.0,
    PI / 4.0,
    PI / 4.0,
];

/// The environment's radiance projected on the nine basis functions (exact texel solid angles).
pub fn sh9_project(env: &CubeEnv) -> [DVec3; 9] {
    let mut c = [DVec3::ZERO; 9];
    for (d, dw, radiance) in env.texels() {
        for (ck, yk) in c.iter_mut().zip(sh9_basis(d)) {
            *ck += radiance * (yk * dw);
        }
    }
    c
}

/// Irradiance at normal `n` from projected coefficients `c` (the cosine-convolved expansion,
/// negative values clamped to 0 as the shader does).
pub fn sh9_irradiance(c: &[DVec3; 9], n: DVec3) -> DVec3 {
    let y = sh9_basis(n.normalize());
    let mut e = DVec3::ZERO;
    for k in 0..9 {
        e += c[k] * (SH9_COSINE[k] * y[k]);
    }
    e.max(DVec3::ZERO)
}

/// Irradiance at normal `n` by brute force: Σ L(ω) max(n·ω, 0) dω over every texel.
pub fn irradiance(env: &CubeEnv, n: DVec3) -> DVec3 {
    let n = n.normalize();
    env.texels()
        .map(|(d, dw, radiance)| radiance * (n.dot(d).max(0.0) * dw))
        .sum()
}

/// The inputs of the glTF BRDF at a surface point, as the lighting shader takes them
/// (`brdf_inputs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceBrdf {
    /// Base colour (linear).
    pub base: DVec3,
    /// Metalness.
    pub metallic: f64,
    /// Perceptual roughness.
    pub roughness: f64,
    /// The dielectric F0: min(0.04 × specular colour, 1) × specular.
    pub f0_dielectric: DVec3,
    /// The dielectric F90 and weight (`KHR_materials_specular` strength; 1 without it).
    pub specular: f64,
}

impl SurfaceBrdf {
    /// A material without `KHR_materials_specular` (F0 = 0.04, F90 = 1 for dielectrics).
    pub fn metal_rough(base: DVec3, metallic: f64, roughness: f64) -> Self {
        Self {
            base,
            metallic,
            roughness,
            f0_dielectric: DVec3::splat(0.04),
            specular: 1.0,
        }
    }
}

/// The energy compensation factor 1 + F0 (1 / E − 1) of a lobe with directional albedo `e`
/// (F0 = F90 = 1) at this view.
pub fn energy_compensation(f0: DVec3, e: f64) -> DVec3 {
    DVec3::ONE + f0 * (1.0 / e.max(1e-6) - 1.0)
}

/// Outgoing radiance toward `v` from a surface with normal `n` and BRDF `m` lit only by the
/// environment `env` (radiance along a world direction): ∫ L(l) f(l, v) (n·l) dl by stratified
/// Monte Carlo, `strata`² samples for the specular lobe (GGX importance sampling) and as many for
/// the diffuse lobe (cosine sampling). With `compensation`, the specular lobes are scaled as the
/// shader scales them, with E(n·v) from [`dfg`] at `strata`² samples.
pub fn shade_environment(
    env: &dyn Fn(DVec3) -> DVec3,
    m: &SurfaceBrdf,
    n: DVec3,
    v: DVec3,
    strata: u32,
    compensation: bool,
) -> DVec3 {
    let n = n.normalize();
    let v = v.normalize();
    let ndv = n.dot(v).clamp(1e-4, 1.0);
    let a2 = alpha2(m.roughness);
    let metallic = m.metallic.clamp(0.0, 1.0);
    let f0m = m.f0_dielectric.max_element();
    let mut rng = Rng::new(0x5eed_0002);
    let count = (strata.max(1) * strata.max(1)) as f64;
    let (mut spec_d, mut spec_m) = (DVec3::ZERO, DVec3::ZERO);
    for (u1, u2) in stratified(strata, &mut rng) {
        let h = ggx_half_vector(n, u1, u2, a2);
        let vdh = v.dot(h);
        let l = h * (2.0 * vdh) - v;
        let ndl = n.dot(l);
        if ndl <= 0.0 || vdh <= 0.0 {
            continue;
        }
        let w = smith_vis(ndl, ndv, a2) * ndl * 4.0 * vdh / n.dot(h);
        let fc = (1.0 - vdh).powi(5);
        let radiance = env(l);
        spec_d += radiance * (m.f0_dielectric * (1.0 - fc) + DVec3::splat(m.specular * fc)) * w;
        spec_m += radiance * (m.base * (1.0 - fc) + DVec3::splat(fc)) * w;
    }
    let mut diffuse = DVec3::ZERO;
    for (u1, u2) in stratified(strata, &mut rng) {
        let l = cosine_direction(n, u1, u2);
        let h = (l + v).normalize();
        let fc = (1.0 - v.dot(h).clamp(0.0, 1.0)).powi(5);
        // (1 − max F) base / π · (n·l) / pdf, pdf = (n·l) / π.
        let weight = 1.0 - (f0m * (1.0 - fc) + m.specular * fc);
        diffuse += env(l) * m.base * weight;
    }
    let (mut spec_d, mut spec_m, diffuse) = (spec_d / count, spec_m / count, diffuse / count);
    if compensation {
        let [a, b, _] = dfg(ndv, m.roughness, strata);
        spec_d *= energy_compensation(m.f0_dielectric, a + b);
        spec_m *= energy_compensation(m.base, a + b);
    }
    (spec_d + diffuse) * (1.0 - metallic) + spec_m * metallic
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texel_solid_angles_cover_the_sphere() {
        for n in [1, 3, 16] {
            let total: f64 = (0..n)
                .flat_map(|y| (0..n).map(move |x| texel_solid_angle(x, y, n)))
                .sum::<f64>()
                * 6.0;
            assert!((total - 4.0 * PI).abs() < 1e-9, "n = {n}: {total}");
        }
    }

    #[test]
    fn face_st_inverts_texel_direction() {
        for face in 0..6 {
            let d = texel_direction(face, 3, 5, 8);
            let (f, s, t) = face_st(d);
            assert_eq!(f, face);
            assert!((s - 3.5 / 8.0).abs() < 1e-12 && (t - 5.5 / 8.0).abs() < 1e-12);
        }
    }

    #[test]
    fn sh9_reproduces_a_linear_environment_exactly() {
        // L = 1 + d.y lies in bands 0 and 1: its irradiance is π + (2π/3) n.y exactly.
        let env = CubeEnv::from_fn(24, |d| DVec3::splat(1.0 + d.y));
        let c = sh9_project(&env);
        for n in [
            DVec3::Y,
            DVec3::NEG_Y,
            DVec3::X,
            DVec3::new(1.0, 2.0, -0.5).normalize(),
        ] {
            let want = PI + 2.0 * PI / 3.0 * n.y;
            let got = sh9_irradiance(&c, n).x;
            // The cube's texels are piecewise constant: L is exact only to the texel size.
            assert!((got - want).abs() < 2e-3 * want.max(1.0), "{n}: {got} vs {want}");
            let brute = irradiance(&env, n).x;
            assert!(
                (brute - want).abs() < 2e-3 * want.max(1.0),
                "{n}: brute {brute} vs {want}"
            );
        }
    }

    #[test]
    fn white_furnace_terms() {
        // A uniform environment: prefiltering keeps 1, irradiance is π.
        let env = CubeEnv::from_fn(8, |_| DVec3::ONE);
        for r in [0.0, 0.3, 1.0] {
            let p = prefiltered(&env, DVec3::new(0.3, -0.4, 0.8), r);
            assert!((p - DVec3::ONE).abs().max_element() < 1e-12, "r = {r}: {p}");
        }
        // The cosine at each texel's centre: a midpoint rule, exact to the texel size.
        let fine = CubeEnv::from_fn(32, |_| DVec3::ONE);
        let e = irradiance(&fine, DVec3::Z).x;
        assert!((e - PI).abs() < 1e-3 * PI, "{e}");
        // The diffuse weight integral C at normal incidence: ∫ (1 - cos(θ/2))^5 (n·l)/π dl.
        let [a, b, c] = dfg(1.0, 1.0, 64);
        assert!(a > 0.0 && b > 0.0 && c > 0.0 && c < 0.1, "{a} {b} {c}");
        // Single scattering loses energy at roughness 1; the compensation restores it for
        // F0 = 1 exactly (up to the Monte Carlo noise shared by both integrals).
        let furnace = |_: DVec3| DVec3::ONE;
        let metal = SurfaceBrdf::metal_rough(DVec3::ONE, 1.0, 1.0);
        let v = DVec3::new(0.6, 0.0, 0.8);
        let single = shade_environment(&furnace, &metal, DVec3::Z, v, 64, false).x;
        let multi = shade_environment(&furnace, &metal, DVec3::Z, v, 64, true).x;
        assert!(single < 0.9, "single scattering at roughness 1 keeps {single}");
        assert!((multi - 1.0).abs() < 5e-3, "compensated {multi}");
        // A white Lambertian-like dielectric: diffuse plus its specular, never above 1.
        let white = SurfaceBrdf::metal_rough(DVec3::ONE, 0.0, 0.5);
        let e = shade_environment(&furnace, &white, DVec3::Z, v, 64, false).x;
        assert!(e > 0.9 && e <= 1.0 + 1e-3, "{e}");
    }
}
