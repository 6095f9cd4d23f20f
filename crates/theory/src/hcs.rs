//! The homogeneous cooling state (HCS) of a gas of smooth inelastic hard
//! disks or spheres: first-Sonine velocity distribution, cooling rate and
//! Haff's law, and the reduced time and length of Brey et al. (E 9)-(E 14),
//! (E 35)-(E 36).
//!
//! Domain: restitution coefficient `alpha` in `[0, 1]` (`1` = elastic). The
//! functions do not validate their inputs: configurations are validated by
//! the callers. Units: `k_B = 1`, any consistent mechanical units
//! (temperature is an energy; callers use `sigma = m = T(0) = 1`).

use crate::dim::Dim;

/// Sonine coefficient `c*(alpha)` of the HCS distribution in the first
/// Sonine approximation (E 12), from van Noije & Ernst, Granular Matter 1,
/// 57 (1998) (their `a2 = c*/2`):
///
/// `c* = 32 (1-alpha)(1-2 alpha^2) / [9 + 24 d + (8 d - 41) alpha + 30 alpha^2 (1-alpha)]`.
///
/// Dimensionless. Vanishes at `alpha = 1` and at `alpha = 1/sqrt 2`, and is
/// negative in between.
#[inline]
pub fn c_star(alpha: f64, dim: Dim) -> f64 {
    let d = dim.as_f64();
    let numerator = 32.0 * (1.0 - alpha) * (1.0 - 2.0 * alpha * alpha);
    let denominator =
        9.0 + 24.0 * d + (8.0 * d - 41.0) * alpha + 30.0 * alpha * alpha * (1.0 - alpha);
    numerator / denominator
}

/// Kurtosis coefficient `a2 = c*/2` of the HCS (van Noije & Ernst, Granular
/// Matter 1, 57 (1998)): `a2 = d <v^4> / ((d+2) <v^2>^2) - 1` for the first-Sonine
/// distribution (E 11). Dimensionless.
#[inline]
pub fn a2(alpha: f64, dim: Dim) -> f64 {
    0.5 * c_star(alpha, dim)
}

/// Reduced cooling rate `zeta* = zeta / nu0` (E 14):
/// `zeta* = (1 - alpha^2)(1 + 3 c*/32) / d`. Dimensionless, `>= 0` on `[0, 1]`.
///
/// `1 - alpha^2` is evaluated as `(1-alpha)(1+alpha)` so that it stays
/// accurate (no cancellation) as `alpha -> 1`.
#[inline]
pub fn zeta_star(alpha: f64, dim: Dim) -> f64 {
    let one_minus_alpha_squared = (1.0 - alpha) * (1.0 + alpha);
    one_minus_alpha_squared * (1.0 + 3.0 * c_star(alpha, dim) / 32.0) / dim.as_f64()
}

/// The first-Sonine factor `f_H(v) / f_M(v)` of the HCS distribution (E 11):
///
/// `1 + (c*/4) (x^2 - (d+2) x + d(d+2)/4)`, with `x = m v^2 / (2T)` (dimensionless).
///
/// Unclipped: for `c* < 0` (`1/sqrt 2 < alpha < 1`) it becomes negative at
/// large `x`, as the polynomial form of (E 11) does. A sampler must clip it at
/// zero; the closed-form moments of this crate assume the unclipped form.
#[inline]
pub fn sonine_factor(x: f64, c_star: f64, dim: Dim) -> f64 {
    let d = dim.as_f64();
    1.0 + 0.25 * c_star * (x * x - (d + 2.0) * x + 0.25 * d * (d + 2.0))
}

/// Maxwellian (Boltzmann) collision frequency (E 35):
/// `nu0 = K_d n sigma^(d-1) sqrt(T/m)`, `K_d = 2 pi^((d-1)/2)/Gamma(d/2)`.
///
/// Each particle of a dilute Maxwellian gas suffers `nu0` collisions per unit
/// time. Units: `n` in length^-d, `temperature` an energy, `sigma` a length,
/// `mass` a mass; result in 1/time.
#[inline]
pub fn nu0(number_density: f64, temperature: f64, sigma: f64, mass: f64, dim: Dim) -> f64 {
    dim.collision_frequency_prefactor()
        * number_density
        * dim.sigma_power(sigma)
        * (temperature / mass).sqrt()
}

/// Factor `(K_d/2) n sigma^(d-1)` of the reduced length `l = factor * r` (E 36):
/// `l = (nu0(t)/2) sqrt(m/T(t)) r`, which is time independent because
/// `nu0 ~ sqrt(T)`. Units: 1/length (so `l` is dimensionless).
#[inline]
pub fn reduced_length_factor(number_density: f64, sigma: f64, dim: Dim) -> f64 {
    0.5 * dim.collision_frequency_prefactor() * number_density * dim.sigma_power(sigma)
}

/// Haff's law for the homogeneous cooling state (E 9), with the reduced time
/// `tau` of (E 36).
///
/// The collision frequency used for both the cooling and the reduced time is
/// `nu(t) = g_e nu0(T(t))`, with `g_e` the contact value (`1` for the
/// Boltzmann equation, `g_e(phi)` for the Enskog equation, (E 45)-(E 46)); the
/// cooling rate is `zeta(t) = zeta* nu(t)`. Then
/// `tau(t) = (1/2) integral_0^t nu(t') dt'`: half the number of collisions
/// suffered per particle, i.e. the number of binary collision events per
/// particle.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HaffCooling {
    /// Initial temperature `T(0)` (energy, `k_B = 1`).
    pub temperature0: f64,
    /// Initial collision frequency `g_e nu0(T(0))` (1/time), (E 35) times the contact value.
    pub nu0_initial: f64,
    /// Reduced cooling rate `zeta*` of (E 14) (dimensionless).
    pub zeta_star: f64,
}

impl HaffCooling {
    /// Cooling of a gas of restitution coefficient `alpha` in `[0, 1]`, in
    /// dimension `dim`, at number density `number_density` (length^-d), from
    /// temperature `temperature0` (energy), particle diameter `sigma` (length)
    /// and `mass`; `contact_value` = 1 (Boltzmann) or `g_e` (Enskog).
    ///
    /// Stores `nu0_initial = g_e nu0(T(0))` (E 35) and `zeta*` (E 14).
    #[inline]
    pub fn new(
        alpha: f64,
        dim: Dim,
        number_density: f64,
        temperature0: f64,
        sigma: f64,
        mass: f64,
        contact_value: f64,
    ) -> HaffCooling {
        HaffCooling {
            temperature0,
            nu0_initial: contact_value * nu0(number_density, temperature0, sigma, mass, dim),
            zeta_star: zeta_star(alpha, dim),
        }
    }

    /// Initial cooling rate `zeta(0) = zeta* g_e nu0(T(0))` (1/time), (E 9) and (E 14).
    #[inline]
    pub fn zeta0(&self) -> f64 {
        self.zeta_star * self.nu0_initial
    }

    /// Haff's law (E 9): `T(t) = T(0) / (1 + zeta(0) t / 2)^2`. `t` in time
    /// units from the start of the inelastic evolution; result an energy.
    #[inline]
    pub fn temperature(&self, t: f64) -> f64 {
        let stretch = 1.0 + 0.5 * self.zeta0() * t;
        self.temperature0 / (stretch * stretch)
    }

    /// `ln T(t)` of Haff's law (E 9): `ln T(0) - 2 ln(1 + zeta(0) t / 2)`, exact where
    /// [`HaffCooling::temperature`] underflows (`T < 1e-308`, runs of thousands of collisions
    /// per particle). Natural logarithm of an energy in the units of `T(0)`.
    #[inline]
    pub fn ln_temperature(&self, t: f64) -> f64 {
        self.temperature0.ln() - 2.0 * (0.5 * self.zeta0() * t).ln_1p()
    }

    /// Collision frequency `g_e nu0(T(t)) = nu0_initial / (1 + zeta(0) t/2)` (1/time):
    /// (E 35) with `sqrt(T)` from Haff's law (E 9). Equals `2 d tau / dt`.
    #[inline]
    pub fn collision_frequency(&self, t: f64) -> f64 {
        self.nu0_initial / (1.0 + 0.5 * self.zeta0() * t)
    }

    /// Reduced time (E 36) under Haff's law:
    /// `tau(t) = (1/2) integral_0^t g_e nu0(t') dt' = ln(1 + zeta(0) t/2) / zeta*`
    /// (dimensionless), with the elastic limit `tau = nu0_initial t / 2`.
    ///
    /// `ln_1p` keeps full relative precision when `zeta(0) t` is tiny, so the
    /// result is smooth through `zeta* -> 0`; `zeta* == 0` is taken exactly.
    #[inline]
    pub fn tau(&self, t: f64) -> f64 {
        if self.zeta_star == 0.0 {
            0.5 * self.nu0_initial * t
        } else {
            (0.5 * self.zeta0() * t).ln_1p() / self.zeta_star
        }
    }

    /// Inverse of [`HaffCooling::tau`]: `t(tau) = 2 (exp(zeta* tau) - 1) / zeta(0)`
    /// (time units), `2 tau / nu0_initial` in the elastic limit. `exp_m1` keeps
    /// it accurate as `zeta* -> 0`.
    #[inline]
    pub fn time(&self, tau: f64) -> f64 {
        if self.zeta_star == 0.0 {
            2.0 * tau / self.nu0_initial
        } else {
            2.0 * (self.zeta_star * tau).exp_m1() / self.zeta0()
        }
    }

    /// `ln T(tau) = ln T(0) - 2 zeta* tau` (E 36), exact below the float range of `T`.
    #[inline]
    pub fn ln_temperature_at_tau(&self, tau: f64) -> f64 {
        self.temperature0.ln() - 2.0 * self.zeta_star * tau
    }

    /// Haff's law in the reduced time (E 36): `T(tau) = T(0) exp(-2 zeta* tau)` (energy).
    #[inline]
    pub fn temperature_at_tau(&self, tau: f64) -> f64 {
        self.temperature0 * (-2.0 * self.zeta_star * tau).exp()
    }
}

/// `int_{t1}^{t2} sqrt(T(t)) dt` from the two ends' `ln T` (T in units of `T(0)`, time in
/// `sigma sqrt(m/T(0))`), assuming Haff's form `sqrt(T) = 1/(a + b t)` in between (E 9): then
/// `1/sqrt(T)` is linear in `t` and the integral is `(t2 - t1) ln(f1/f2) / (1/f2 - 1/f1)`,
/// `f = sqrt(T)`. It is exact for any Haff law, where the trapezoid rule overestimates by 9.6 %
/// when T falls by e^1.5 between two samples. With `x = (ln T1 - ln T2)/2` it reads
/// `(t2 - t1) x f2 / (-expm1(-x))`, which needs no `T` itself (valid down to `T ~ 1e-616`); the
/// trapezoid where `x` is at round-off level, or where an end is `T = 0` (every particle at
/// rest).
///
/// `tau` of (E 36), `(1/2) int g_e nu0(T(t)) dt` with `nu0 ~ sqrt(T)` (E 35), is this integral
/// times `g_e nu0(T = 1) / 2` over each interval: the MD runner and the analysis both
/// accumulate `tau` from measured temperatures this way.
pub fn sqrt_temperature_integral(t1: f64, ln_t1: f64, t2: f64, ln_t2: f64) -> f64 {
    let dt = t2 - t1;
    let (f1, f2) = ((0.5 * ln_t1).exp(), (0.5 * ln_t2).exp());
    let x = 0.5 * (ln_t1 - ln_t2);
    if !(x.is_finite()) || x.abs() < 1e-9 {
        return 0.5 * (f1 + f2) * dt;
    }
    dt * x * f2 / -(-x).exp_m1()
}

/// Collisions per particle, the mean number of collisions each of `n_particles` particles
/// suffered: `2 x binary_collisions / N`, since every binary collision counts for both
/// partners (dimensionless). In the dilute limit it is `2 tau` of (E 36), `tau` being half the
/// collisions of a particle. The one meaning of `collisions_per_particle` in configs,
/// observables and summaries (docs/config.md).
#[inline]
pub fn collisions_per_particle(binary_collisions: u64, n_particles: usize) -> f64 {
    2.0 * binary_collisions as f64 / n_particles as f64
}

/// Inverse of [`collisions_per_particle`]: the binary collisions (rounded to the nearest
/// integer, as a float so that absurd requests stay visible instead of wrapping) after which
/// `n_particles` particles have suffered `collisions_per_particle` collisions each on average.
#[inline]
pub fn binary_collisions(collisions_per_particle: f64, n_particles: usize) -> f64 {
    (0.5 * collisions_per_particle * n_particles as f64).round()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn c_star_vanishes_at_elastic_and_at_inverse_sqrt_two() {
        for dim in Dim::ALL {
            assert_eq!(c_star(1.0, dim), 0.0);
            assert!(c_star(std::f64::consts::FRAC_1_SQRT_2, dim).abs() < 1e-15);
            assert!(c_star(0.8, dim) < 0.0 && c_star(0.6, dim) > 0.0);
            assert_eq!(a2(0.5, dim), 0.5 * c_star(0.5, dim));
        }
    }

    #[test]
    fn sonine_factor_polynomial_and_negativity() {
        // At x = 0 the bracket is 1 + c* d(d+2)/16; it goes negative for c* < 0 at large x.
        for dim in Dim::ALL {
            let d = dim.as_f64();
            let c = -0.05;
            assert!((sonine_factor(0.0, c, dim) - (1.0 + c * d * (d + 2.0) / 16.0)).abs() < 1e-15);
            assert!(sonine_factor(30.0, c, dim) < 0.0);
            assert_eq!(sonine_factor(7.3, 0.0, dim), 1.0);
        }
    }

    #[test]
    fn ln_temperature_matches_haff_where_representable_and_beyond() {
        let h = HaffCooling::new(0.5, Dim::Two, 0.1, 1.0, 1.0, 1.0, 1.2);
        for t in [0.0, 1e-3, 1.0, 1e3, 1e6] {
            let direct = h.temperature(t).ln();
            assert!((h.ln_temperature(t) - direct).abs() <= 1e-13 * direct.abs().max(1.0));
            let tau = h.tau(t);
            assert!(
                (h.ln_temperature_at_tau(tau) - h.ln_temperature(t)).abs() <= 1e-12 * tau.max(1.0)
            );
        }
        // Below the float range: T = exp(-2 zeta* tau) = 1e-330 at tau = 1000 (t ~ 1e165).
        let t = h.time(1000.0);
        assert!(t.is_finite());
        assert_eq!(h.temperature(t), 0.0);
        let expected = -2.0 * h.zeta_star * 1000.0;
        assert!(
            (h.ln_temperature(t) / expected - 1.0).abs() < 1e-12,
            "{}",
            h.ln_temperature(t)
        );
    }

    #[test]
    fn nu0_closed_forms() {
        // docs/physics.md: K_2 = 2 sqrt(pi), K_3 = 4 sqrt(pi).
        let (n, t, s, m): (f64, f64, f64, f64) = (0.2, 2.5, 1.3, 0.7);
        let sp = std::f64::consts::PI.sqrt();
        let v = (t / m).sqrt();
        assert!((nu0(n, t, s, m, Dim::Two) - 2.0 * sp * n * s * v).abs() < 1e-14);
        assert!((nu0(n, t, s, m, Dim::Three) - 4.0 * sp * n * s * s * v).abs() < 1e-14);
        // l = (nu0/2) sqrt(m/T) r (E 36).
        for dim in Dim::ALL {
            let direct = 0.5 * nu0(n, t, s, m, dim) * (m / t).sqrt();
            assert!((reduced_length_factor(n, s, dim) - direct).abs() < 1e-14);
        }
    }

    /// The quadrature is exact for Haff's law (E 9) over any interval, where `T` falls by
    /// factors the trapezoid rule gets wrong, and below the float range of `T`.
    #[test]
    fn sqrt_temperature_integral_is_exact_for_haff() {
        let h = HaffCooling::new(0.5, Dim::Two, 0.1, 1.0, 1.0, 1.0, 1.0);
        for (t1, t2) in [
            (0.0, 1e-3),
            (0.0, 10.0),
            (3.0, 400.0),
            (h.time(500.0), h.time(502.0)),
        ] {
            // tau(t) = (1/2) int nu0 sqrt(T) dt, so int sqrt(T) dt = 2 (tau2 - tau1) / nu0(1).
            let exact = 2.0 * (h.tau(t2) - h.tau(t1)) / h.nu0_initial;
            let got = sqrt_temperature_integral(t1, h.ln_temperature(t1), t2, h.ln_temperature(t2));
            assert!(
                (got / exact - 1.0).abs() < 1e-11,
                "[{t1}, {t2}]: {got} vs {exact}"
            );
        }
        // Equal temperatures: the plain product.
        assert_eq!(
            sqrt_temperature_integral(1.0, -2.0, 3.0, -2.0),
            2.0 * (-1.0f64).exp()
        );
        // At rest at the end: finite.
        assert!(sqrt_temperature_integral(1.0, -2.0, 3.0, f64::NEG_INFINITY).is_finite());
        // The doc comment's figure: where T falls by e^1.5 over the interval (x = 0.75), the
        // trapezoid (f1 + f2)/2 exceeds the exact x f2/(1 - e^-x) by
        // (e^0.75 + 1)(1 - e^-0.75)/1.5 - 1 = 9.64 %.
        let exact = sqrt_temperature_integral(0.0, 0.0, 1.0, -1.5);
        let trapezoid = 0.5 * (1.0 + (-0.75f64).exp());
        let over = trapezoid / exact - 1.0;
        assert!((over - 0.0964).abs() < 5e-4, "{over}");
    }

    /// Each binary collision counts for both partners.
    #[test]
    fn collisions_per_particle_counts_both_partners() {
        assert_eq!(collisions_per_particle(500, 1000), 1.0);
        assert_eq!(binary_collisions(1.0, 1000), 500.0);
        assert_eq!(binary_collisions(80.0, 1000), 40_000.0);
        for c in [0u64, 1, 7, 123_456_789] {
            assert_eq!(
                binary_collisions(collisions_per_particle(c, 999), 999),
                c as f64
            );
        }
    }
}
