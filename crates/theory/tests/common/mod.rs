//! Helpers shared by the Boltzmann–Lorentz solver's tests.
#![allow(dead_code)]

use haff_theory::lorentz::distribution::unit_sphere_area;
use haff_theory::{Dim, IsotropicDistribution};

/// Histogram of the Maxwellian speed distribution, bin width `h` on `[0, c_max]`: exact bin
/// probabilities by a 20-point Gauss–Legendre rule per bin (exact to round-off for these smooth
/// integrands), renormalised by the solver.
pub fn maxwellian_histogram(dim: Dim, h: f64, c_max: f64) -> IsotropicDistribution {
    let n = (c_max / h).round() as usize;
    let edges: Vec<f64> = (0..=n).map(|i| i as f64 * h).collect();
    let rule = haff_theory::lorentz::quadrature::gauss_legendre(20);
    let d = dim.as_usize() as i32;
    let area = unit_sphere_area(dim);
    let norm = std::f64::consts::PI.powf(-0.5 * dim.as_f64());
    let probabilities: Vec<f64> = edges
        .windows(2)
        .map(|w| {
            let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            rule.iter()
                .map(|&(x, wx)| {
                    let c = mid + half * x;
                    half * wx * area * c.powi(d - 1) * norm * (-c * c).exp()
                })
                .sum()
        })
        .collect();
    IsotropicDistribution::tabulated(dim, &edges, &probabilities).expect("histogram")
}

// Monte Carlo helpers of the collision-integral tests (intruder.rs, rough.rs).

/// SplitMix64 (Steele, Lea & Flood 2014): a small, good generator for test sampling.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (2.0 * std::f64::consts::PI * self.uniform()).cos()
    }
    pub fn gaussian_vector(&mut self, d: usize, sd: f64) -> [f64; 3] {
        let mut v = [0.0; 3];
        for x in v.iter_mut().take(d) {
            *x = sd * self.normal();
        }
        v
    }
    pub fn unit_vector(&mut self, d: usize) -> [f64; 3] {
        loop {
            let v = self.gaussian_vector(d, 1.0);
            let n = dot(&v, &v).sqrt();
            if n > 1e-12 {
                return [v[0] / n, v[1] / n, v[2] / n];
            }
        }
    }
}

pub fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Mean and standard error of a sample, accumulated.
pub struct MeanSe {
    n: f64,
    sum: f64,
    sum2: f64,
}

impl MeanSe {
    pub fn new() -> MeanSe {
        MeanSe {
            n: 0.0,
            sum: 0.0,
            sum2: 0.0,
        }
    }
    pub fn push(&mut self, x: f64) {
        self.n += 1.0;
        self.sum += x;
        self.sum2 += x * x;
    }
    pub fn mean(&self) -> f64 {
        self.sum / self.n
    }
    pub fn se(&self) -> f64 {
        let m = self.mean();
        ((self.sum2 / self.n - m * m) / (self.n - 1.0)).sqrt()
    }
}
