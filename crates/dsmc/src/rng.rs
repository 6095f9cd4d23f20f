//! Random numbers of the engine: per-block streams, uniforms, exponentials, a ziggurat normal
//! sampler and uniform directions. Nothing here allocates after construction.
//!
//! # Streams
//! Every particle block owns a Xoshiro256++ generator (Blackman & Vigna, "Scrambled linear
//! pseudorandom number generators", ACM TOMS 47, 36 (2021)) whose 256-bit state is derived from
//! `(seed, alpha index, block index)` by the SplitMix64 finaliser (Steele, Lea & Flood, OOPSLA
//! 2014). A block's results therefore do not depend on which thread runs it.

use rand::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The generator of one particle block.
pub type BlockRng = Xoshiro256PlusPlus;

/// SplitMix64 step (Steele, Lea & Flood 2014), the one implementation in `haff-numerics`.
/// Used only to derive seeds.
pub use haff_numerics::seeding::splitmix64_next as splitmix64;

/// The generator of block `block` of the run with master seed `seed` and restitution index
/// `alpha_index`: the three keys are folded through SplitMix64 (each fold mixes the previous
/// hash with the next key) and the 32-byte Xoshiro state is the next four SplitMix64 outputs.
pub fn block_rng(seed: u64, alpha_index: u64, block: u64) -> BlockRng {
    let mut h = seed;
    let mut key = splitmix64(&mut h);
    for k in [alpha_index, block] {
        let mut s = key ^ k.wrapping_mul(0xD1B5_4A32_D192_ED03);
        key = splitmix64(&mut s);
    }
    let mut state = key;
    let mut bytes = [0u8; 32];
    for chunk in bytes.chunks_exact_mut(8) {
        chunk.copy_from_slice(&splitmix64(&mut state).to_le_bytes());
    }
    Xoshiro256PlusPlus::from_seed(bytes)
}

/// 2^-52.
const TWO_POW_M52: f64 = 1.0 / (1u64 << 52) as f64;
/// 2^-53.
const TWO_POW_M53: f64 = 1.0 / (1u64 << 53) as f64;
/// 2^-32.
const TWO_POW_M32: f64 = 1.0 / 4_294_967_296.0;

/// Uniform in the open interval (0, 1) (safe for `ln`): the top 52 bits plus one half ulp.
#[inline]
pub fn open01<R: RngCore>(rng: &mut R) -> f64 {
    ((rng.next_u64() >> 12) as f64 + 0.5) * TWO_POW_M52
}

/// Standard exponential variate `-ln U`, `U` in (0, 1); mean 1.
#[inline]
pub fn exp1<R: RngCore>(rng: &mut R) -> f64 {
    -open01(rng).ln()
}

/// Gamma variate of integer shape `k` (1 to 4), `-ln(U_1 ... U_k)` (the sum of `k` standard
/// exponentials); 0 for `k = 0`. One logarithm per call.
#[inline]
pub fn gamma_int<R: RngCore>(rng: &mut R, k: u32) -> f64 {
    if k == 0 {
        return 0.0;
    }
    let mut p = open01(rng);
    for _ in 1..k {
        p *= open01(rng);
    }
    -p.ln()
}

/// Two uniforms in [-1, 1) from one 64-bit draw (32 bits each): enough resolution for the
/// direction samplers below, at half the generator calls.
#[inline]
fn two_symmetric<R: RngCore>(rng: &mut R) -> (f64, f64) {
    let bits = rng.next_u64();
    let a = (bits >> 32) as f64 * TWO_POW_M32;
    let b = (bits & 0xFFFF_FFFF) as f64 * TWO_POW_M32;
    (2.0 * a - 1.0, 2.0 * b - 1.0)
}

/// A uniformly distributed unit vector in `D` = 2 or 3 dimensions, without trigonometry.
///
/// - d = 3: Marsaglia, Ann. Math. Stat. 43, 645 (1972): `(u1, u2)` uniform in the unit disk,
///   `s = u1^2 + u2^2`, direction `(2 u1 sqrt(1-s), 2 u2 sqrt(1-s), 1 - 2 s)`.
/// - d = 2: von Neumann's angle doubling: `(u1, u2)` uniform in the unit disk has a uniform
///   polar angle `phi`; `((u1^2 - u2^2)/s, 2 u1 u2 / s) = (cos 2 phi, sin 2 phi)`.
#[inline]
pub fn unit_vector<R: RngCore, const D: usize>(rng: &mut R) -> [f64; D] {
    loop {
        let (u1, u2) = two_symmetric(rng);
        let s = u1 * u1 + u2 * u2;
        if s >= 1.0 || s == 0.0 {
            continue;
        }
        let mut out = [0.0; D];
        if D == 3 {
            let k = 2.0 * (1.0 - s).sqrt();
            out[0] = u1 * k;
            out[1] = u2 * k;
            out[D - 1] = 1.0 - 2.0 * s;
        } else {
            let inv = 1.0 / s;
            out[0] = (u1 * u1 - u2 * u2) * inv;
            out[1] = 2.0 * u1 * u2 * inv;
        }
        return out;
    }
}

/// Number of ziggurat layers.
const ZIG_LAYERS: usize = 256;
/// Right edge of the base layer of the 256-layer normal ziggurat, and the common layer area
/// (Marsaglia & Tsang, J. Stat. Softw. 5(8) (2000), Table for n = 256; unnormalised density
/// `exp(-x^2/2)`).
const ZIG_R: f64 = 3.654_152_885_361_009;
const ZIG_V: f64 = 4.928_673_233_99e-3;

/// Standard normal sampler: the ziggurat of Marsaglia & Tsang, J. Stat. Softw. 5(8) (2000), in
/// the form of Doornik (2005) (independent bits for the layer index and the abscissa; exact
/// tail by Marsaglia's method). Tables are built once by [`Ziggurat::new`].
#[derive(Clone, Debug)]
pub struct Ziggurat {
    /// Layer abscissae, decreasing: `x[0] = V / f(R)`, `x[1] = R`, ..., `x[256] = 0`.
    x: [f64; ZIG_LAYERS + 1],
    /// `f(x[i]) = exp(-x[i]^2 / 2)`.
    f: [f64; ZIG_LAYERS + 1],
}

impl Default for Ziggurat {
    fn default() -> Self {
        Self::new()
    }
}

impl Ziggurat {
    /// Builds the tables: `x[i+1] = f^-1(f(x[i]) + V / x[i])` (equal-area layers).
    pub fn new() -> Self {
        let pdf = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; ZIG_LAYERS + 1];
        let mut f = [0.0; ZIG_LAYERS + 1];
        x[0] = ZIG_V / pdf(ZIG_R);
        x[1] = ZIG_R;
        for i in 1..ZIG_LAYERS - 1 {
            let y = ZIG_V / x[i] + pdf(x[i]);
            // Rounding at the top layer could push y past 1; the abscissa there is ~0.
            x[i + 1] = if y < 1.0 { (-2.0 * y.ln()).sqrt() } else { 0.0 };
        }
        x[ZIG_LAYERS] = 0.0;
        for i in 0..=ZIG_LAYERS {
            f[i] = pdf(x[i]);
        }
        Ziggurat { x, f }
    }

    /// One standard normal variate (mean 0, variance 1).
    #[inline]
    pub fn sample<R: RngCore>(&self, rng: &mut R) -> f64 {
        loop {
            let bits = rng.next_u64();
            let i = (bits & 0xFF) as usize;
            // The top 53 bits give the abscissa in [-1, 1); the low 8 the layer.
            let u = 2.0 * ((bits >> 11) as f64 * TWO_POW_M53) - 1.0;
            let x = u * self.x[i];
            if x.abs() < self.x[i + 1] {
                return x;
            }
            if i == 0 {
                return self.tail(rng, u < 0.0);
            }
            let y = self.f[i + 1] + (self.f[i] - self.f[i + 1]) * open01(rng);
            if y < (-0.5 * x * x).exp() {
                return x;
            }
        }
    }

    /// Tail beyond `R` (Marsaglia, Technometrics 6, 101 (1964)).
    #[cold]
    fn tail<R: RngCore>(&self, rng: &mut R, negative: bool) -> f64 {
        loop {
            let x = exp1(rng) / ZIG_R;
            let y = exp1(rng);
            if 2.0 * y > x * x {
                let v = ZIG_R + x;
                return if negative { -v } else { v };
            }
        }
    }
}

/// Right edge of the base layer and common layer area of the 256-layer exponential ziggurat
/// (Marsaglia & Tsang 2000, density `exp(-x)`).
const ZIG_EXP_R: f64 = 7.697_117_470_131_05;
const ZIG_EXP_V: f64 = 3.949_659_822_581_572e-3;

/// Standard exponential sampler: the 256-layer ziggurat of Marsaglia & Tsang, J. Stat. Softw.
/// 5(8) (2000); the tail beyond `R` is `R` plus a fresh exponential (memorylessness). About four
/// times cheaper than `-ln U`.
#[derive(Clone, Debug)]
pub struct ZigguratExp {
    x: [f64; ZIG_LAYERS + 1],
    f: [f64; ZIG_LAYERS + 1],
}

impl Default for ZigguratExp {
    fn default() -> Self {
        Self::new()
    }
}

impl ZigguratExp {
    /// Builds the tables: `x[i+1] = -ln(V / x[i] + exp(-x[i]))`.
    pub fn new() -> Self {
        let mut x = [0.0; ZIG_LAYERS + 1];
        let mut f = [0.0; ZIG_LAYERS + 1];
        x[0] = ZIG_EXP_V / (-ZIG_EXP_R).exp();
        x[1] = ZIG_EXP_R;
        for i in 1..ZIG_LAYERS - 1 {
            let y = ZIG_EXP_V / x[i] + (-x[i]).exp();
            x[i + 1] = if y < 1.0 { -y.ln() } else { 0.0 };
        }
        x[ZIG_LAYERS] = 0.0;
        for i in 0..=ZIG_LAYERS {
            f[i] = (-x[i]).exp();
        }
        ZigguratExp { x, f }
    }

    /// One standard exponential variate (mean 1), strictly positive.
    #[inline]
    pub fn sample<R: RngCore>(&self, rng: &mut R) -> f64 {
        let mut offset = 0.0;
        loop {
            let bits = rng.next_u64();
            let i = (bits & 0xFF) as usize;
            // Upper 52 bits plus half an ulp: u in (0, 1), so x > 0.
            let u = ((bits >> 12) as f64 + 0.5) * TWO_POW_M52;
            let x = u * self.x[i];
            if x < self.x[i + 1] {
                return offset + x;
            }
            if i == 0 {
                // Tail: R + Exp(1).
                offset += ZIG_EXP_R;
                continue;
            }
            let y = self.f[i + 1] + (self.f[i] - self.f[i + 1]) * open01(rng);
            if y < (-x).exp() {
                return offset + x;
            }
        }
    }
}

/// The variate tables an engine needs, built once per run and shared read-only by all blocks.
#[derive(Clone, Debug, Default)]
pub struct Variates {
    /// Standard normal.
    pub normal: Ziggurat,
    /// Standard exponential.
    pub exp: ZigguratExp,
}

impl Variates {
    /// Builds both tables.
    pub fn new() -> Self {
        Variates {
            normal: Ziggurat::new(),
            exp: ZigguratExp::new(),
        }
    }

    /// Gamma variate of integer shape `k`: the sum of `k` standard exponentials (0 for `k = 0`).
    #[inline]
    pub fn gamma_int<R: RngCore>(&self, rng: &mut R, k: u32) -> f64 {
        let mut x = 0.0;
        for _ in 0..k {
            x += self.exp.sample(rng);
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ziggurat_top_layer_closes() {
        let z = Ziggurat::new();
        // Equal-area construction: the last layer's rectangle reaches the density's peak.
        let top = z.x[ZIG_LAYERS - 1] * (1.0 - z.f[ZIG_LAYERS - 1]);
        assert!((top / ZIG_V - 1.0).abs() < 1e-6, "{top}");
        assert!(z.x.windows(2).all(|w| w[0] > w[1]));
    }

    #[test]
    fn normal_moments() {
        let z = Ziggurat::new();
        let mut rng = block_rng(1, 0, 0);
        let n = 2_000_000;
        let (mut m1, mut m2, mut m4, mut tail) = (0.0, 0.0, 0.0, 0usize);
        for _ in 0..n {
            let x = z.sample(&mut rng);
            m1 += x;
            m2 += x * x;
            m4 += x * x * x * x;
            if x.abs() > ZIG_R {
                tail += 1;
            }
        }
        let nf = n as f64;
        let (m1, m2, m4) = (m1 / nf, m2 / nf, m4 / nf);
        // Standard errors: 1/sqrt(n), sqrt(2/n), sqrt(96/n).
        assert!(m1.abs() < 4.0 / nf.sqrt(), "{m1}");
        assert!((m2 - 1.0).abs() < 4.0 * (2.0 / nf).sqrt(), "{m2}");
        assert!((m4 - 3.0).abs() < 4.0 * (96.0 / nf).sqrt(), "{m4}");
        // P(|x| > R) = erfc(R/sqrt 2) = 2.58e-4.
        let expected = 2.58e-4 * nf;
        assert!(
            ((tail as f64) - expected).abs() < 5.0 * expected.sqrt(),
            "{tail}"
        );
    }

    #[test]
    fn unit_vectors_are_unit_and_isotropic() {
        let mut rng = block_rng(2, 0, 0);
        let n = 400_000;
        let mut m3 = [0.0; 3];
        let mut sq3 = [0.0; 3];
        for _ in 0..n {
            let u: [f64; 3] = unit_vector(&mut rng);
            let norm: f64 = u.iter().map(|c| c * c).sum();
            assert!((norm - 1.0).abs() < 1e-12);
            for k in 0..3 {
                m3[k] += u[k];
                sq3[k] += u[k] * u[k];
            }
        }
        for k in 0..3 {
            // <u_k> = 0, <u_k^2> = 1/3 (variance of u_k^2 is 4/45).
            assert!((m3[k] / n as f64).abs() < 4.0 * (1.0 / (3.0 * n as f64)).sqrt());
            assert!((sq3[k] / n as f64 - 1.0 / 3.0).abs() < 4.0 * (4.0 / 45.0 / n as f64).sqrt());
        }
        // 2D: the angle is uniform: <cos 2 phi> = <sin 2phi> = 0, <cos^2 phi> = 1/2.
        let (mut c2, mut s2, mut cc) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let u: [f64; 2] = unit_vector(&mut rng);
            assert!((u[0] * u[0] + u[1] * u[1] - 1.0).abs() < 1e-12);
            c2 += u[0] * u[0] - u[1] * u[1];
            s2 += 2.0 * u[0] * u[1];
            cc += u[0] * u[0];
        }
        let tol = 4.0 * (0.5 / n as f64).sqrt();
        assert!((c2 / n as f64).abs() < tol && (s2 / n as f64).abs() < tol);
        assert!((cc / n as f64 - 0.5).abs() < tol);
    }

    #[test]
    fn streams_differ_and_repeat() {
        let a1 = block_rng(5, 0, 0).next_u64();
        let a2 = block_rng(5, 0, 0).next_u64();
        assert_eq!(a1, a2);
        let others = [
            block_rng(5, 0, 1).next_u64(),
            block_rng(5, 1, 0).next_u64(),
            block_rng(6, 0, 0).next_u64(),
        ];
        assert!(others.iter().all(|&o| o != a1));
    }

    #[test]
    fn exponential_ziggurat_moments() {
        let z = ZigguratExp::new();
        let top = z.x[ZIG_LAYERS - 1] * (1.0 - z.f[ZIG_LAYERS - 1]);
        assert!((top / ZIG_EXP_V - 1.0).abs() < 1e-6, "{top}");
        let mut rng = block_rng(9, 0, 0);
        let n = 2_000_000;
        let (mut m1, mut m2, mut tail) = (0.0, 0.0, 0usize);
        for _ in 0..n {
            let x = z.sample(&mut rng);
            assert!(x > 0.0);
            m1 += x;
            m2 += x * x;
            if x > 3.0 {
                tail += 1;
            }
        }
        let nf = n as f64;
        // Exp(1): mean 1 (sd 1), <x^2> = 2 (sd sqrt 20), P(x > 3) = e^-3.
        assert!((m1 / nf - 1.0).abs() < 4.0 / nf.sqrt());
        assert!((m2 / nf - 2.0).abs() < 4.0 * (20.0 / nf).sqrt());
        let expected = (-3.0f64).exp() * nf;
        assert!(((tail as f64) - expected).abs() < 5.0 * expected.sqrt());
    }

    #[test]
    fn gamma_int_mean() {
        let mut rng = block_rng(3, 0, 0);
        for k in 1..=4u32 {
            let n = 200_000;
            let mean: f64 = (0..n).map(|_| gamma_int(&mut rng, k)).sum::<f64>() / n as f64;
            // Gamma(k): mean k, variance k.
            assert!((mean - k as f64).abs() < 4.0 * (k as f64 / n as f64).sqrt());
            let v = Variates::new();
            let mean: f64 = (0..n).map(|_| v.gamma_int(&mut rng, k)).sum::<f64>() / n as f64;
            assert!((mean - k as f64).abs() < 4.0 * (k as f64 / n as f64).sqrt());
        }
        assert_eq!(gamma_int(&mut rng, 0), 0.0);
    }
}
