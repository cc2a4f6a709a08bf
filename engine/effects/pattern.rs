//! Sample patterns over the unit square for the accumulation effects: a regular grid,
//! Halton(2, 3), the classic jitter tables and uniform random points, plus the maps from the
//! square to a disk (thin lens) and to a parallelogram (area light).

use glam::Vec2;

use crate::error::{Error, Result};

/// How the N sub-frames' sample positions are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pattern {
    /// An a × b grid of cell centres, a · b = N with a the largest divisor of N not above √N
    /// (a prime N degenerates to one row: stratified in x only).
    Grid,
    /// The first N points of the Halton sequence in bases 2 and 3, each coordinate centred in
    /// its stratum ([`centred_radical_inverse`]) (the default).
    #[default]
    Halton,
    /// The jitter tables of the OpenGL accumulation-buffer examples (2, 3, 4, 8, 15, 24 or 66
    /// points; 1 is the pixel centre). Other counts take the first N points of the 66-point
    /// table, or beyond 66 repeat it with a seeded random toroidal shift per repetition
    /// (Cranley–Patterson rotation), with a warning: only the table sizes are the classic ones.
    Jitter,
    /// Independent uniform random points (seeded, reproducible).
    Random,
}

impl std::str::FromStr for Pattern {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "grid" | "regular" => Ok(Pattern::Grid),
            "halton" => Ok(Pattern::Halton),
            "jitter" | "tables" | "jitter-tables" => Ok(Pattern::Jitter),
            "random" => Ok(Pattern::Random),
            _ => Err(format!("`{s}`: expected grid, halton, jitter or random")),
        }
    }
}

/// The radical inverse of `i` in `base` (van der Corput), in [0, 1).
pub fn radical_inverse(mut i: u64, base: u64) -> f64 {
    let inv = 1.0 / base as f64;
    let (mut f, mut r) = (inv, 0.0);
    while i > 0 {
        r += f * (i % base) as f64;
        i /= base;
        f *= inv;
    }
    r
}

/// Point `i` of the first `n` of the van der Corput sequence in `base`, centred: shifted by half
/// of the finest stratum those points fill (1 / (2 base^k), base^k the smallest power not below
/// `n`). The raw sequence starts at 0, a corner of the pixel: its first `n` points sit half a
/// stratum low on average, which for `n` a power of `base` is exactly the shift this undoes (the
/// points become the strata's centres, as a grid's are). For an edge through a pixel that bias
/// showed as a coverage error 2x a grid's at 16 sub-frames.
pub fn centred_radical_inverse(i: u64, base: u64, n: u64) -> f64 {
    let mut strata = 1u64;
    while strata < n.max(1) {
        strata = strata.saturating_mul(base);
    }
    (radical_inverse(i, base) + 0.5 / strata as f64).fract()
}

/// A small deterministic generator (SplitMix64, Steele et al. 2014), enough for sample
/// placement and shuffles.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A uniform random permutation of 0..n (Fisher–Yates).
    pub fn permutation(&mut self, n: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (self.next_u64() % (i as u64 + 1)) as usize;
            p.swap(i, j);
        }
        p
    }
}

// The jitter tables of the OpenGL Programming Guide's accumulation-buffer examples (jitter.h,
// Silicon Graphics 1993): offsets in pixels within (-0.5, 0.5).
const J2: [[f32; 2]; 2] = [[0.246490, 0.249999], [-0.246490, -0.249999]];
const J3: [[f32; 2]; 3] = [
    [-0.373411, -0.250550],
    [0.256263, 0.368119],
    [0.117148, -0.117570],
];
const J4: [[f32; 2]; 4] = [
    [-0.208147, 0.353730],
    [0.203849, -0.353780],
    [-0.292626, -0.149945],
    [0.296924, 0.149994],
];
const J8: [[f32; 2]; 8] = [
    [-0.334818, 0.435331],
    [0.286438, -0.393495],
    [0.459462, 0.141540],
    [-0.414498, -0.192829],
    [-0.183790, 0.082102],
    [-0.079263, -0.317383],
    [0.102254, 0.299133],
    [0.164216, -0.054399],
];
const J15: [[f32; 2]; 15] = [
    [0.285561, 0.188437],
    [0.360176, -0.065688],
    [-0.111751, 0.275019],
    [-0.055918, -0.215197],
    [-0.080231, -0.470965],
    [0.138721, 0.409168],
    [0.384120, 0.458500],
    [-0.454968, 0.134088],
    [0.179271, -0.331196],
    [-0.307049, -0.364927],
    [0.105354, -0.010099],
    [-0.154180, 0.021794],
    [-0.370135, -0.116425],
    [0.451636, -0.300013],
    [-0.370610, 0.387504],
];
const J24: [[f32; 2]; 24] = [
    [0.030245, 0.136384],
    [0.018865, -0.348867],
    [-0.350114, -0.472309],
    [0.222181, 0.149524],
    [-0.393670, -0.266873],
    [0.404568, 0.230436],
    [0.098381, 0.465337],
    [0.462671, 0.442116],
    [0.400373, -0.212720],
    [-0.409988, 0.263345],
    [-0.115878, -0.001981],
    [0.348425, -0.009237],
    [-0.464016, 0.066467],
    [-0.138674, -0.468006],
    [0.144932, -0.022780],
    [-0.250195, 0.150161],
    [-0.181400, -0.264219],
    [0.196097, -0.234139],
    [-0.311082, -0.078815],
    [0.268379, 0.366778],
    [-0.040601, 0.327109],
    [-0.234392, 0.354659],
    [-0.003102, -0.154402],
    [0.297997, -0.417965],
];
const J66: [[f32; 2]; 66] = [
    [0.266377, -0.218171],
    [-0.170919, -0.429368],
    [0.047356, -0.387135],
    [-0.430063, 0.363413],
    [-0.221638, -0.313768],
    [0.124758, -0.197109],
    [-0.400021, 0.482195],
    [0.247882, 0.152010],
    [-0.286709, -0.470214],
    [-0.426790, 0.004977],
    [-0.361249, -0.104549],
    [-0.040643, 0.123453],
    [-0.189296, 0.438963],
    [-0.453521, -0.299889],
    [0.408216, -0.457699],
    [0.328973, -0.101914],
    [-0.055540, -0.477952],
    [0.194421, 0.453510],
    [0.404051, 0.224974],
    [0.310136, 0.419700],
    [-0.021743, 0.403898],
    [-0.466210, 0.248839],
    [0.341369, 0.081490],
    [0.124156, -0.016859],
    [-0.461321, -0.176661],
    [0.013210, 0.234401],
    [0.174258, -0.311854],
    [0.294061, 0.263364],
    [-0.114836, 0.328189],
    [0.041206, -0.106205],
    [0.079227, 0.345021],
    [-0.109319, -0.242380],
    [0.425005, -0.332397],
    [0.009146, 0.015098],
    [-0.339084, -0.355707],
    [-0.224596, -0.189548],
    [0.083475, 0.117028],
    [0.295962, -0.334699],
    [0.452998, 0.025397],
    [0.206511, -0.104668],
    [0.447544, -0.096004],
    [-0.108006, -0.002471],
    [-0.380810, 0.130036],
    [-0.242440, 0.186934],
    [-0.200363, 0.070863],
    [-0.344844, -0.230814],
    [0.408660, 0.345826],
    [-0.233016, 0.305203],
    [0.158475, -0.430762],
    [0.486972, 0.139163],
    [-0.301610, 0.009319],
    [0.282245, -0.458671],
    [0.482046, 0.443890],
    [-0.121527, 0.210223],
    [-0.477606, -0.424878],
    [-0.083941, -0.121440],
    [-0.345773, 0.253779],
    [0.234646, 0.034549],
    [0.394102, -0.210901],
    [-0.312571, 0.397656],
    [0.200906, 0.333293],
    [0.018703, -0.261792],
    [-0.209349, -0.065383],
    [0.076248, 0.478538],
    [-0.073036, -0.355064],
    [0.145087, 0.221726],
];

/// The sizes the jitter tables come in.
pub const JITTER_TABLE_SIZES: [u32; 8] = [1, 2, 3, 4, 8, 15, 24, 66];

/// `n` points of `pattern` in [0, 1)² (`seed` drives the random pattern and the jitter tables'
/// extension past 66 points). Errors when `n` is 0.
pub fn points(pattern: Pattern, n: u32, seed: u64) -> Result<Vec<Vec2>> {
    if n == 0 {
        return Err(Error::Invalid("the number of samples must be at least 1".into()));
    }
    Ok(match pattern {
        Pattern::Grid => {
            let a = (1..=n).filter(|d| n % d == 0 && d * d <= n).max().unwrap_or(1);
            let b = n / a;
            // The longer side runs along x.
            (0..n)
                .map(|i| {
                    Vec2::new(
                        ((i % b) as f32 + 0.5) / b as f32,
                        ((i / b) as f32 + 0.5) / a as f32,
                    )
                })
                .collect()
        }
        Pattern::Halton => (0..n as u64)
            .map(|i| {
                Vec2::new(
                    centred_radical_inverse(i, 2, n as u64) as f32,
                    centred_radical_inverse(i, 3, n as u64) as f32,
                )
            })
            .collect(),
        Pattern::Random => {
            let mut rng = Rng::new(seed);
            (0..n)
                .map(|_| Vec2::new(rng.next_f32(), rng.next_f32()))
                .collect()
        }
        Pattern::Jitter => {
            let table: &[[f32; 2]] =
                match n {
                    1 => &[[0.0, 0.0]],
                    2 => &J2,
                    3 => &J3,
                    4 => &J4,
                    8 => &J8,
                    15 => &J15,
                    24 => &J24,
                    66 => &J66,
                    _ => {
                        log::warn!(
                        "the jitter tables hold {JITTER_TABLE_SIZES:?} points; {n} uses the 66-point table{}",
                        if n > 66 { " repeated with random shifts" } else { "'s first points" }
                    );
                        let mut rng = Rng::new(seed ^ 0x6A17);
                        let mut out = Vec::with_capacity(n as usize);
                        let mut shift = Vec2::ZERO;
                        for i in 0..n as usize {
                            if i > 0 && i % 66 == 0 {
                                shift = Vec2::new(rng.next_f32(), rng.next_f32());
                            }
                            let p = J66[i % 66];
                            let q = Vec2::new(p[0] + 0.5, p[1] + 0.5) + shift;
                            out.push(Vec2::new(q.x.fract(), q.y.fract()));
                        }
                        return Ok(out);
                    }
                };
            table.iter().map(|p| Vec2::new(p[0] + 0.5, p[1] + 0.5)).collect()
        }
    })
}

/// The concentric map of the unit square onto the unit disk (Shirley and Chiu 1997, "A Low
/// Distortion Map Between Disk and Square"): area-preserving, so uniform or stratified square
/// points stay uniform or stratified on the disk.
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let p = u * 2.0 - Vec2::ONE;
    if p == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let q = std::f32::consts::FRAC_PI_4;
    let (r, theta) = if p.x.abs() > p.y.abs() {
        (p.x, q * (p.y / p.x))
    } else {
        (p.y, 2.0 * q - q * (p.x / p.y))
    };
    Vec2::new(r * theta.cos(), r * theta.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_stay_in_the_square() {
        for pattern in [Pattern::Grid, Pattern::Halton, Pattern::Random] {
            for n in [1, 2, 7, 16, 257] {
                let p = points(pattern, n, 3).unwrap();
                assert_eq!(p.len(), n as usize);
                assert!(p
                    .iter()
                    .all(|q| (0.0..1.0).contains(&q.x) && (0.0..1.0).contains(&q.y)));
            }
        }
        for n in JITTER_TABLE_SIZES {
            let p = points(Pattern::Jitter, n, 0).unwrap();
            assert_eq!(p.len(), n as usize);
            assert!(p
                .iter()
                .all(|q| (0.0..1.0).contains(&q.x) && (0.0..1.0).contains(&q.y)));
        }
        for n in [5, 16, 200] {
            let p = points(Pattern::Jitter, n, 0).unwrap();
            assert_eq!(p.len(), n as usize);
            assert!(p
                .iter()
                .all(|q| (0.0..1.0).contains(&q.x) && (0.0..1.0).contains(&q.y)));
        }
        assert!(points(Pattern::Halton, 0, 0).is_err());
    }

    #[test]
    fn grid_is_stratified() {
        let p = points(Pattern::Grid, 12, 0).unwrap();
        // 3 rows of 4: every cell of the 4x3 grid holds exactly one point.
        let mut cells = [0; 12];
        for q in &p {
            cells[(q.y * 3.0) as usize * 4 + (q.x * 4.0) as usize] += 1;
        }
        assert!(cells.iter().all(|&c| c == 1), "{cells:?}");
    }

    #[test]
    fn halton_matches_the_centred_radical_inverse() {
        // Four points: base 2 fills 4 strata (shift 1/8), base 3 fills 9 (shift 1/18).
        let p = points(Pattern::Halton, 4, 0).unwrap();
        let want = [
            (0.125, 1.0 / 18.0),
            (0.625, 7.0 / 18.0),
            (0.375, 13.0 / 18.0),
            (0.875, 3.0 / 18.0),
        ];
        for (q, w) in p.iter().zip(want) {
            assert!(
                (q.x - w.0).abs() < 1e-6 && (q.y - w.1).abs() < 1e-6,
                "{q} vs {w:?}"
            );
        }
    }

    #[test]
    fn concentric_map_preserves_area() {
        // A fine grid on the square lands uniformly on the disk: the fraction inside radius r
        // is r².
        let n = 200;
        let mut inside_half = 0;
        for j in 0..n {
            for i in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let d = concentric_disk(u);
                assert!(d.length() <= 1.0 + 1e-5);
                if d.length() < 0.5 {
                    inside_half += 1;
                }
            }
        }
        let frac = inside_half as f64 / (n * n) as f64;
        assert!((frac - 0.25).abs() < 0.01, "{frac}");
    }
}
