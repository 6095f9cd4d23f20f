//! The stationary state of the tagged particles in closed form: their collision rate and
//! cooling rate for a given temperature ratio and Sonine shape, and the temperature ratio the
//! energy balance then fixes. For checking a run (the invariants of [`crate::sim`]).
//!
//! # Why the tagged temperature is not exactly the bath's
//! The tagged particles are mechanically identical to the bath particles, so if the bath were
//! the exact homogeneous cooling state they would stay distributed like it (`T_t = T_b`). The
//! bath is its first-Sonine approximation (E 11), which is not a fixed point of the collisions:
//! the tagged particles relax to a slightly different shape (at `alpha = 0`, kurtosis
//! `a2 = 0.161` and third Sonine coefficient `a3 = -0.086` for spheres instead of the bath's
//! `0.198` and 0; for disks 0.212 and -0.150 instead of 0.281), cool more slowly than the bath
//! is prescribed to (Haff's law with the linearised `zeta*` (E 14)), and settle at a higher
//! temperature: `T_t/T_b = 1.018` (spheres), `1.033` (disks) at `alpha = 0`, `1.002` and `1.003`
//! at `alpha = 0.5` (measured, 1e6 particles). This module computes what that shape implies.
//!
//! # Formulas
//! Tagged velocities `f_M(gamma T_b) [1 + a_t S2(x) + a3 S3(x)]`, `x = m v^2 / (2 gamma T_b)`,
//! bath `f_M(T_b) [1 + a2 S2(x1)]`, `S_k` the Laguerre polynomials `L_k^(d/2-1)` (so `S2` is the
//! bracket of (E 11) with `c* = 2 a2`). Every moment below is an exact Gaussian integral: with
//! `g = v - v1`, `v = beta g + w`, `beta = gamma/(1 + gamma)`, `w` is a Gaussian independent of
//! `g` with variance `beta T_b/m` per component, and the integrands are polynomials in `w`, `g`
//! times powers of `|g|` (derived with computer algebra; checked in the tests against the known
//! limits and against Monte Carlo with this crate's samplers). With `s = sqrt((1 + gamma)/2)`:
//!
//! Collision rate over `nu0(T_b)` (E 35) ([`collision_rate`]); at `gamma = 1`, `a_t = a2`,
//! `a3 = 0` it is `1 - a2/16 - 15 a2^2/1024` ([`crate::Bath::collision_rate_factor`]):
//!
//! ```text
//! R = s [1 - a2 (1-beta)^2/8 - a_t beta^2 (8 + 15 a2 (1-beta)^2)/64
//!          - a3 beta^3 (8 + 35 a2 (1-beta)^2)/128]
//! ```
//!
//! Cooling rate `-(d ln T_t/dt) / nu0(T_b)` ([`cooling_rate`]), from the mean energy change per
//! collision `-(1+alpha) <mu^2> (v.g) + (1+alpha)^2/4 <mu^2> |g|^2`, `<mu^2> = 2/(d+1)` over the
//! impact directions of the hard-particle kernel; at `gamma = 1`, `a_t = a2`, `a3 = 0` it is
//! `(1 - alpha^2)/d (1 + 3 a2/16 + 9 a2^2/1024)`, the cooling rate of the first-Sonine gas with
//! its `a2^2` term (Brilliantov & Pöschel, Kinetic Theory of Granular Gases, OUP 2004):
//!
//! ```text
//! Z = s (1+alpha)/(2d) [-(1 + alpha - 4 beta)/beta
//!                       - a2 (1-beta)^2 (3 alpha + 4 beta + 3)/(8 beta)
//!                       - a_t beta (24 alpha + 32 beta - 104 + a2 P1)/64
//!                       - a3 beta^2 (8 alpha + 32 beta - 56 + a2 P2)/128]
//! P1 = 9 alpha (1-beta)^2 + 60 beta^3 - 159 beta^2 + 138 beta - 39
//! P2 = 15 alpha (1-beta)^2 + 140 beta^3 - 385 beta^2 + 350 beta - 105
//! ```
//!
//! The stationary ratio ([`stationary_temperature_ratio`]) is the `gamma` where `Z` equals the
//! bath's prescribed `zeta*` (E 14).
//!
//! With the measured `a_t` and `a3`, the predicted ratio and collision rate agree with the DSMC to
//! 1e-3 (spheres) and 3e-3 (disks) at `alpha = 0`; the error of a Sonine series truncated after
//! `a3` is of the order of its last term, which [`truncation_allowance`] returns for the checks.

use haff_theory::{zeta_star, Dim};

/// `beta = gamma/(1 + gamma)` and `s = sqrt((1 + gamma)/2)`.
fn beta_and_s(gamma: f64) -> (f64, f64) {
    (gamma / (1.0 + gamma), (0.5 * (1.0 + gamma)).sqrt())
}

/// Mean collision rate of a tagged particle over `nu0(T_b)` (E 35), for tagged temperature
/// `gamma T_b` and Sonine coefficients `a_t`, `a3`, in a first-Sonine bath of kurtosis
/// `bath_a2` (module docs; the same in every dimension). Dimensionless. A tagged particle
/// suffers on average `2 R` collisions per unit of `tau` (E 36).
pub fn collision_rate(gamma: f64, a_t: f64, a3: f64, bath_a2: f64) -> f64 {
    let (b, s) = beta_and_s(gamma);
    let q = (1.0 - b) * (1.0 - b);
    s * (1.0
        - bath_a2 * q / 8.0
        - a_t * b * b * (8.0 + 15.0 * bath_a2 * q) / 64.0
        - a3 * b * b * b * (8.0 + 35.0 * bath_a2 * q) / 128.0)
}

/// Cooling rate of the tagged particles, `-(1/T_t) dT_t/dt` over `nu0(T_b)` (E 35), at
/// restitution `alpha` in dimension `dim` (module docs). Dimensionless.
pub fn cooling_rate(gamma: f64, a_t: f64, a3: f64, bath_a2: f64, alpha: f64, dim: Dim) -> f64 {
    let d = dim.as_f64();
    let (b, s) = beta_and_s(gamma);
    let q = (1.0 - b) * (1.0 - b);
    let a2 = bath_a2;
    let p1 = 9.0 * alpha * q + 60.0 * b * b * b - 159.0 * b * b + 138.0 * b - 39.0;
    let p2 = 15.0 * alpha * q + 140.0 * b * b * b - 385.0 * b * b + 350.0 * b - 105.0;
    s * (1.0 + alpha) / (2.0 * d)
        * (-(1.0 + alpha - 4.0 * b) / b
            - a2 * q * (3.0 * alpha + 4.0 * b + 3.0) / (8.0 * b)
            - a_t * b * (24.0 * alpha + 32.0 * b - 104.0 + a2 * p1) / 64.0
            - a3 * b * b * (8.0 * alpha + 32.0 * b - 56.0 + a2 * p2) / 128.0)
}

/// The tagged temperature ratio `gamma = T_t/T_b` at which the tagged particles, of shape
/// `a_t`, `a3`, cool at the bath's prescribed rate `zeta*` (E 14): the root of
/// [`cooling_rate`]` = zeta*`, by bisection on `[0.5, 2]` (the cooling rate grows with `gamma`:
/// a hotter tagged population loses heat to the bath). `None` if there is no root there.
pub fn stationary_temperature_ratio(
    a_t: f64,
    a3: f64,
    bath_a2: f64,
    alpha: f64,
    dim: Dim,
) -> Option<f64> {
    let target = zeta_star(alpha, dim);
    let f = |g: f64| cooling_rate(g, a_t, a3, bath_a2, alpha, dim) - target;
    let (mut lo, mut hi) = (0.5, 2.0);
    if !(f(lo) < 0.0 && f(hi) > 0.0) {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The size of the last term of the Sonine series used here, as an allowance for the error of
/// its truncation after `a3`: how much `a3` changes the predicted temperature ratio and the
/// collision rate, `(|gamma(a_t, a3) - gamma(a_t, 0)|, |R(a3) - R(0)|)` at the measured
/// `gamma`. `None` where [`stationary_temperature_ratio`] has no root.
pub fn truncation_allowance(
    gamma: f64,
    a_t: f64,
    a3: f64,
    bath_a2: f64,
    alpha: f64,
    dim: Dim,
) -> Option<(f64, f64)> {
    let with = stationary_temperature_ratio(a_t, a3, bath_a2, alpha, dim)?;
    let without = stationary_temperature_ratio(a_t, 0.0, bath_a2, alpha, dim)?;
    let rate = collision_rate(gamma, a_t, a3, bath_a2) - collision_rate(gamma, a_t, 0.0, bath_a2);
    Some(((with - without).abs(), rate.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use haff_theory::a2;

    #[test]
    fn limits_of_the_closed_forms() {
        for dim in Dim::ALL {
            let d = dim.as_f64();
            for alpha in [0.0, 0.3, 0.8, 1.0] {
                let a = a2(alpha, dim);
                // Tagged like the bath: the bath's collision rate and its cooling rate with the
                // a2^2 term.
                let r = collision_rate(1.0, a, 0.0, a);
                assert!((r - (1.0 - a / 16.0 - 15.0 * a * a / 1024.0)).abs() < 1e-14);
                let z = cooling_rate(1.0, a, 0.0, a, alpha, dim);
                let expected =
                    (1.0 - alpha * alpha) / d * (1.0 + 3.0 * a / 16.0 + 9.0 * a * a / 1024.0);
                assert!((z - expected).abs() < 1e-14, "{z} vs {expected}");
                // Two Maxwellians: the collision rate grows as sqrt of the mean temperature;
                // the linearised heat exchange (derived by hand for two Maxwellians at
                // different temperatures) is d Z/d gamma = [(1 + alpha) - (1 - alpha^2)/4] / d.
                let g = 1.3;
                assert!(
                    (collision_rate(g, 0.0, 0.0, 0.0) - (0.5 * (1.0 + g)).sqrt()).abs() < 1e-14
                );
                let h = 1e-6;
                let slope = (cooling_rate(1.0 + h, 0.0, 0.0, 0.0, alpha, dim)
                    - cooling_rate(1.0 - h, 0.0, 0.0, 0.0, alpha, dim))
                    / (2.0 * h);
                let kappa = ((1.0 + alpha) - (1.0 - alpha * alpha) / 4.0) / d;
                assert!((slope - kappa).abs() < 1e-8, "{slope} vs {kappa}");
            }
            // Elastic Maxwellian bath and tagged: the heat exchange equalises the temperatures.
            let g = stationary_temperature_ratio(0.0, 0.0, 0.0, 1.0, dim).expect("root");
            assert!((g - 1.0).abs() < 1e-12, "{g}");
            let g = stationary_temperature_ratio(0.0, 0.0, 0.0, 0.5, dim).expect("root");
            // A Maxwellian bath with the first-Sonine zeta*: cools faster than the Maxwellian
            // tagged particles would, so they end up hotter.
            assert!(g > 1.0 && g < 1.05, "{g}");
        }
    }
}
