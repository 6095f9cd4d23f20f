//! The hard-particle collision kernel of the Boltzmann–Lorentz equation and the units of a run.
//!
//! A tagged particle of velocity `v` meets bath particles of velocity `v1` at the rate
//! `n sigma^(d-1) Omega_d |v - v1|` per unit time and bath density `f(v1)/n`, with
//! `Omega_d = integral ds Theta(s.g)(s.g) / |g|` over unit vectors (Brey et al. (E 2); the
//! Boltzmann–Lorentz collision operator). Averaging over two Maxwellians gives the collision
//! frequency `nu0` of (E 35) (tested). The impact direction `s` has the density
//! `Theta(s.g)(s.g)`; the tagged velocity changes by the restitution rule of docs/physics.md applied to
//! one particle: `v' = v - (1+alpha)/2 (s.g) s`.

use haff_theory::{nu0, reduced_length_factor, Dim, HaffCooling};
use rand::RngCore;

use crate::rng::{open01, unit_vector};

/// `Omega_d = integral ds Theta(s.g_hat)(s.g_hat) = pi^((d-1)/2) / Gamma((d+1)/2)` over the unit
/// sphere: `2` (d = 2, `integral_{-pi/2}^{pi/2} cos`), `pi` (d = 3, `2 pi integral_0^1 mu dmu`).
/// Dimensionless. (Brey et al. (E 2), the hemisphere integral of the collision cylinder.)
#[inline]
pub fn impact_factor(dim: Dim) -> f64 {
    match dim {
        Dim::Two => 2.0,
        Dim::Three => std::f64::consts::PI,
    }
}

/// Mean free path `lambda = <|v|>_M / nu0` (the mean Maxwellian speed over the collision
/// frequency (E 35)): `1 / (sqrt 2 pi n sigma^2)` for spheres (the paper's Sec. III),
/// `1 / (2 sqrt 2 n sigma)` for disks. Units: length, from `n` in length^-d and `sigma` in length.
#[inline]
pub fn mean_free_path(number_density: f64, sigma: f64, dim: Dim) -> f64 {
    let sqrt2 = std::f64::consts::SQRT_2;
    match dim {
        Dim::Two => 1.0 / (2.0 * sqrt2 * number_density * sigma),
        Dim::Three => 1.0 / (sqrt2 * std::f64::consts::PI * number_density * sigma * sigma),
    }
}

/// The units of a DSMC run. `sigma = m = T(0) = 1`, and the bath density `n` is chosen so that
/// the mean free path is one diameter, `lambda = sigma` ([`mean_free_path`]): results in the
/// reduced variables `tau`, `l` of (E 36) do not depend on that choice (only `n sigma^(d-1)`
/// enters the Boltzmann–Lorentz equation; tested).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    /// Dimension.
    pub dim: Dim,
    /// Bath number density `n` (sigma^-d).
    pub number_density: f64,
    /// Particle diameter (1).
    pub sigma: f64,
    /// Particle mass (1).
    pub mass: f64,
    /// Initial temperature (1).
    pub temperature0: f64,
    /// Mean free path `lambda` ([`mean_free_path`]), sigma.
    pub mean_free_path: f64,
    /// Initial mean free time `lambda / sqrt(2 T(0)/m)`, the unit of `time_step` of the
    /// refreshed and fixed-step schemes (the paper's Sec. III), in `sigma sqrt(m/T(0))`.
    pub mean_free_time: f64,
    /// `nu0(T(0))` (E 35), 1/time.
    pub nu0_initial: f64,
    /// Factor of the reduced length `l = factor * r` (E 36), 1/sigma.
    pub length_factor: f64,
    /// `n sigma^(d-1) Omega_d`: collision rate per unit relative speed (1/length).
    pub rate_per_speed: f64,
}

impl Units {
    /// The units of dimension `dim` with the number density that makes `lambda = sigma`.
    pub fn new(dim: Dim) -> Units {
        // lambda ~ 1/n, so lambda = 1 at n = lambda(n = 1).
        Units::with_density(dim, mean_free_path(1.0, 1.0, dim))
    }

    /// The units with an explicit bath number density (sigma^-d).
    pub fn with_density(dim: Dim, number_density: f64) -> Units {
        let (sigma, mass, temperature0) = (1.0, 1.0, 1.0);
        let lambda = mean_free_path(number_density, sigma, dim);
        Units {
            dim,
            number_density,
            sigma,
            mass,
            temperature0,
            mean_free_path: lambda,
            mean_free_time: lambda / (2.0 * temperature0 / mass).sqrt(),
            nu0_initial: nu0(number_density, temperature0, sigma, mass, dim),
            length_factor: reduced_length_factor(number_density, sigma, dim),
            rate_per_speed: number_density * dim.sigma_power(sigma) * impact_factor(dim),
        }
    }

    /// Haff's law of the bath (E 9) for restitution `alpha`, Boltzmann (contact value 1).
    pub fn haff(&self, alpha: f64) -> HaffCooling {
        HaffCooling::new(
            alpha,
            self.dim,
            self.number_density,
            self.temperature0,
            self.sigma,
            self.mass,
            1.0,
        )
    }
}

/// `2^-e` with `e = floor(log2 x)`: the inverse of the largest power of two not above `x`, for
/// a positive normal `x` (`x * inverse_power_of_two(x)` is in `[1, 2)`). Multiplying by a power
/// of two is exact in binary floating point (no rounding, while no result leaves the normal
/// range), so velocities scaled by it keep every bit: the engine squares `v 2^-e` instead of `v`
/// (module `engine`, "Exact scaling"), which keeps squared speeds near 1 however far the Haff
/// temperature has fallen. Read from the exponent bits (IEEE 754 binary64: 11 exponent bits,
/// bias 1023). Dimensionless factor in the units of `1/x`.
#[inline]
pub fn inverse_power_of_two(x: f64) -> f64 {
    debug_assert!(x.is_normal() && x > 0.0, "{x}");
    let biased_exponent = (x.to_bits() >> 52) & 0x7ff;
    // 2^-e has the biased exponent 1023 - e = 2046 - biased_exponent(x), in [1, 2045] for every
    // normal x except the largest binade (x >= 2^1023), whose inverse is subnormal: never a
    // thermal speed.
    f64::from_bits((2046 - biased_exponent.min(2045)) << 52)
}

/// The change of the tagged velocity in one collision with relative velocity `g = v - v1`:
/// returns `w = (s.g) s` with `s` drawn from the density `Theta(s.g)(s.g)` (the sign of `s`
/// does not matter, `w` is even in `s`); then `v' = v - (1+alpha)/2 w`.
///
/// - d = 3: with `n` uniform on the sphere, `g - 2 (s.g) s = |g| n` (hard spheres scatter
///   isotropically), so `w = (g - |g| n)/2`; then `cos(s, g) = sqrt((1 - n.g_hat)/2) = sqrt(U)`.
/// - d = 2: `s = cos t g_hat + sin t g_hat_perp` with density `cos t / 2` on `(-pi/2, pi/2)`,
///   i.e. `sin t = 2U - 1`; `w = cos^2 t g + cos t sin t g_perp`, `g_perp = (-g_y, g_x)`.
#[inline]
pub fn impact<R: RngCore, const D: usize>(g: &[f64; D], g_norm: f64, rng: &mut R) -> [f64; D] {
    if D == 3 {
        let n: [f64; D] = unit_vector(rng);
        let mut w = [0.0; D];
        for k in 0..D {
            w[k] = 0.5 * (g[k] - g_norm * n[k]);
        }
        w
    } else {
        let sin_t = 2.0 * open01(rng) - 1.0;
        let cos2 = 1.0 - sin_t * sin_t;
        let cs = cos2.sqrt() * sin_t;
        let mut w = [0.0; D];
        w[0] = cos2 * g[0] - cs * g[1];
        w[1] = cos2 * g[1] + cs * g[0];
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn mean_free_path_is_mean_speed_over_nu0() {
        for dim in Dim::ALL {
            let (n, t) = (0.37, 1.0);
            let mean_speed = match dim {
                Dim::Three => (8.0 * t / PI).sqrt(),
                Dim::Two => (PI * t / 2.0).sqrt(),
            };
            let lambda = mean_speed / nu0(n, t, 1.0, 1.0, dim);
            assert!((mean_free_path(n, 1.0, dim) - lambda).abs() < 1e-14);
            let u = Units::new(dim);
            assert!((u.mean_free_path - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn inverse_power_of_two_is_exact() {
        for x in [
            1.0,
            1.5,
            3.0,
            0.75,
            1e-150,
            3.7e-290,
            2.2250738585072014e-308,
            1e300,
        ] {
            let k = inverse_power_of_two(x);
            let scaled = x * k;
            assert!((1.0..2.0).contains(&scaled), "{x}: {scaled}");
            // A power of two: the mantissa bits are zero.
            assert_eq!(k.to_bits() & ((1u64 << 52) - 1), 0, "{x}");
            // Exact: scaling back returns x bit for bit.
            assert_eq!(scaled / k, x);
        }
    }

    #[test]
    fn impact_factor_is_the_hemisphere_integral() {
        // Omega_d = integral over the hemisphere s.g > 0 of (s.g^), computed by the midpoint
        // rule in the polar angle theta from g^: d = 2 integrates cos(theta) over
        // (-pi/2, pi/2); d = 3 integrates cos(theta) 2 pi sin(theta) over (0, pi/2).
        // Midpoint error ~ h^2/24 * max|f''| < 1e-9 for 20000 points.
        let m = 20_000;
        let h2 = PI / m as f64;
        let disks: f64 = (0..m)
            .map(|k| (-0.5 * PI + (k as f64 + 0.5) * h2).cos() * h2)
            .sum();
        let h3 = 0.5 * PI / m as f64;
        let spheres: f64 = (0..m)
            .map(|k| {
                let theta = (k as f64 + 0.5) * h3;
                theta.cos() * 2.0 * PI * theta.sin() * h3
            })
            .sum();
        assert!((impact_factor(Dim::Two) - disks).abs() < 1e-8, "{disks}");
        assert!(
            (impact_factor(Dim::Three) - spheres).abs() < 1e-8,
            "{spheres}"
        );
    }
}
