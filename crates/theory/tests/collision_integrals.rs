//! Independent numerical checks of the two collision integrals behind the
//! closed forms: the current relaxation rate nu_D of (E A5) -> (E A6), and
//! the cooling rate zeta of (E 10) -> (E 14).
//!
//! Both are 2d-dimensional velocity integrals over a pair (v, v1). With
//! G = (v + v1)/2 and g = v - v1 (unit Jacobian) a product of two Maxwellians
//! at temperature T becomes a product of independent isotropic Gaussians:
//! G with variance T/(2m) per component, g with variance 2T/m. The first-Sonine
//! factors only depend on |G|, |g| and the angle between them, so each
//! integral is a 3-fold one: two radial Gauss–Legendre integrals on [0, R]
//! and one angular rule (Gauss–Legendre in cos(theta) for d = 3, the
//! trapezoid rule in theta for d = 2, exact for the trigonometric polynomials
//! that occur). Only the physical inputs (c*, the Sonine polynomial, nu0,
//! beta_d) come from the crate; the quadrature is written here.

use haff_theory::{c_star, nu0, nu_d, sonine_factor, zeta_star, Dim};
use std::f64::consts::PI;

/// Gauss–Legendre nodes and weights on [-1, 1], by Newton's method on P_n
/// (three-term recurrence), started from the Tricomi-type estimate
/// cos(pi (i + 3/4) / (n + 1/2)).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut rule = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut derivative = 0.0;
        for _ in 0..100 {
            // p1 = P_n(x), p0 = P_{n-1}(x)
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            derivative = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let step = p1 / derivative;
            x -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        rule.push((x, 2.0 / ((1.0 - x * x) * derivative * derivative)));
    }
    rule
}

/// Gauss–Legendre rule mapped to [0, upper].
fn radial_rule(n: usize, upper: f64) -> Vec<(f64, f64)> {
    gauss_legendre(n)
        .into_iter()
        .map(|(x, w)| (0.5 * upper * (x + 1.0), 0.5 * upper * w))
        .collect()
}

/// Density of |X| for X an isotropic d-dimensional Gaussian with variance
/// `variance` per component: S_d r^(d-1) (2 pi variance)^(-d/2) exp(-r^2 / (2 variance)).
fn radial_gaussian_density(r: f64, variance: f64, dim: Dim) -> f64 {
    let d = dim.as_f64();
    let unit_sphere_area = match dim {
        Dim::Two => 2.0 * PI,
        Dim::Three => 4.0 * PI,
    };
    unit_sphere_area
        * r.powi(dim.as_usize() as i32 - 1)
        * (2.0 * PI * variance).powf(-0.5 * d)
        * (-r * r / (2.0 * variance)).exp()
}

/// Angular rule for the cosine of the angle between G and g, weights summing
/// to 1 (the average over the relative orientation of two isotropic vectors).
fn angular_rule(n: usize, dim: Dim) -> Vec<(f64, f64)> {
    match dim {
        // Measure (1/2) d cos(theta) on [-1, 1].
        Dim::Three => gauss_legendre(n)
            .into_iter()
            .map(|(x, w)| (x, 0.5 * w))
            .collect(),
        // Measure d theta / (2 pi) on [0, 2 pi): trapezoid rule (periodic).
        Dim::Two => (0..n)
            .map(|j| ((2.0 * PI * j as f64 / n as f64).cos(), 1.0 / n as f64))
            .collect(),
    }
}

/// Physical parameters, deliberately not 1 so that every scaling is exercised.
const TEMPERATURE: f64 = 1.7;
const MASS: f64 = 0.6;
const DENSITY: f64 = 0.05;
const SIGMA: f64 = 1.3;

/// Averages over v ~ f_M, v1 ~ f_M, i.e. over (G, g), of a set of integrands
/// F(|G|, |g|, cos theta) -> [f64; K].
fn pair_average<const K: usize>(
    dim: Dim,
    radial_nodes: usize,
    angular_nodes: usize,
    integrand: impl Fn(f64, f64, f64) -> [f64; K],
) -> [f64; K] {
    let variance_centre = TEMPERATURE / (2.0 * MASS);
    let variance_relative = 2.0 * TEMPERATURE / MASS;
    // R = 12 standard deviations: exp(-72) ~ 5e-32, times the largest polynomial
    // weight used (r^(d-1) r^8 at r = 12 s, ~ 1e11) is far below 1e-15 relative.
    let centre = radial_rule(radial_nodes, 12.0 * variance_centre.sqrt());
    let relative = radial_rule(radial_nodes, 12.0 * variance_relative.sqrt());
    let angles = angular_rule(angular_nodes, dim);
    let mut sums = [0.0; K];
    for &(big_g, w_big_g) in &centre {
        let p_big_g = w_big_g * radial_gaussian_density(big_g, variance_centre, dim);
        for &(g, w_g) in &relative {
            let p_g = p_big_g * w_g * radial_gaussian_density(g, variance_relative, dim);
            for &(cos_theta, w_a) in &angles {
                let values = integrand(big_g, g, cos_theta);
                for k in 0..K {
                    sums[k] += p_g * w_a * values[k];
                }
            }
        }
    }
    sums
}

/// x = m |u|^2 / (2T) for u = G + sign g/2 (v for sign = +1, v1 for sign = -1).
fn reduced_energy(big_g: f64, g: f64, cos_theta: f64, sign: f64) -> f64 {
    let speed_squared = big_g * big_g + sign * big_g * g * cos_theta + 0.25 * g * g;
    MASS * speed_squared / (2.0 * TEMPERATURE)
}

/// Largest relative difference between two quadrature resolutions.
fn relative_difference<const K: usize>(coarse: &[f64; K], fine: &[f64; K]) -> f64 {
    coarse
        .iter()
        .zip(fine)
        .map(|(a, b)| ((a - b) / b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn nu_d_closed_form_matches_the_collision_integral() {
    // nu_D = (1+alpha)/2 beta_d sigma^(d-1) n <|g| (g.v)> / (d T/m)  (E A5 with B = v f_M, E A3),
    // tagged v ~ f_M, bath v1 ~ f_H (first Sonine, unclipped).
    // Tolerance: the closed form must agree within max(10 x |coarse - fine| / fine, 1e-10)
    // relative, where coarse/fine use N and 2N nodes: the doubling difference bounds the
    // coarse error, and the fine rule is far more accurate for this smooth integrand.
    let thermal = TEMPERATURE / MASS;
    for dim in Dim::ALL {
        let d = dim.as_f64();
        for alpha in [0.5, 0.7, 0.8, 0.9, 1.0] {
            let c = c_star(alpha, dim);
            let integrand = |big_g: f64, g: f64, cos_theta: f64| {
                let bath = sonine_factor(reduced_energy(big_g, g, cos_theta, -1.0), c, dim);
                let v_squared = big_g * big_g + big_g * g * cos_theta + 0.25 * g * g;
                let v1_squared = big_g * big_g - big_g * g * cos_theta + 0.25 * g * g;
                let g_dot_v = big_g * g * cos_theta + 0.5 * g * g;
                [
                    1.0,                            // normalisation of f_M f_M
                    bath,                           // normalisation of f_M f_H
                    v_squared,                      // <v^2>, v ~ f_M
                    v1_squared * bath,              // <v1^2>, v1 ~ f_H
                    v1_squared * v1_squared * bath, // <v1^4>, v1 ~ f_H (kurtosis)
                    g * g_dot_v * bath,             // <|g| g.v>, the collision integral
                ]
            };
            let coarse = pair_average(dim, 48, 8, integrand);
            let fine = pair_average(dim, 96, 16, integrand);
            let quadrature_error = relative_difference(&coarse, &fine);

            // The quadrature reproduces the distributions' known moments.
            assert!((fine[0] - 1.0).abs() < 1e-13, "int f_M = {}", fine[0]);
            assert!((fine[1] - 1.0).abs() < 1e-13, "int f_H = {}", fine[1]);
            assert!(
                (fine[2] / (d * thermal) - 1.0).abs() < 1e-13,
                "<v^2>_M = {}",
                fine[2]
            );
            assert!(
                (fine[3] / (d * thermal) - 1.0).abs() < 1e-13,
                "<v^2>_H = {}",
                fine[3]
            );
            // a2 = d <v^4> / ((d+2) <v^2>^2) - 1 = c*/2 (docs/physics.md, E 11).
            let kurtosis = d * fine[4] / ((d + 2.0) * fine[3] * fine[3]) - 1.0;
            assert!(
                (kurtosis - 0.5 * c).abs() < 1e-12,
                "a2 = {kurtosis} vs {}",
                0.5 * c
            );

            let beta = dim.collision_angular_factor();
            let quadrature =
                0.5 * (1.0 + alpha) * beta * dim.sigma_power(SIGMA) * DENSITY * fine[5]
                    / (d * thermal);
            let closed = nu_d(alpha, dim, nu0(DENSITY, TEMPERATURE, SIGMA, MASS, dim));
            let difference = (quadrature / closed - 1.0).abs();
            let tolerance = (10.0 * quadrature_error).max(1e-10);
            println!(
                "nu_D {dim:?} alpha={alpha}: quadrature/closed - 1 = {difference:.2e} \
                 (node-doubling difference {quadrature_error:.2e})"
            );
            assert!(
                difference < tolerance,
                "{dim:?} alpha {alpha}: {quadrature} vs {closed}"
            );
        }
    }
}

#[test]
fn nu_d_sonine_coefficient_is_minus_one_over_64() {
    // The c*-dependence of nu_D is exactly linear (only the bath is non-Maxwellian):
    // nu_D = nu0 (1+alpha)/d (1 + kappa c*), with kappa = <|g| g.v P(x1)/4> / <|g| g.v>,
    // P the Sonine polynomial of (E 11). (E A6) says kappa = -1/64.
    for dim in Dim::ALL {
        let integrand = |big_g: f64, g: f64, cos_theta: f64| {
            let sonine_part =
                sonine_factor(reduced_energy(big_g, g, cos_theta, -1.0), 1.0, dim) - 1.0;
            let weight = g * (big_g * g * cos_theta + 0.5 * g * g);
            [weight, weight * sonine_part]
        };
        let fine = pair_average(dim, 96, 16, integrand);
        let coarse = pair_average(dim, 48, 8, integrand);
        let kappa = fine[1] / fine[0];
        let tolerance = (10.0 * relative_difference(&coarse, &fine)).max(1e-10);
        println!(
            "{dim:?}: kappa = {kappa:.15} (closed form -1/64 = {:.15})",
            -1.0 / 64.0
        );
        assert!(
            (kappa * -64.0 - 1.0).abs() < tolerance,
            "{dim:?}: kappa = {kappa}"
        );
        // The Maxwellian part, beta_d sigma^(d-1) n <|g| g.v> / (d T/m) = nu_D / ((1+alpha)/2)
        // at c* = 0, must be 2 nu0 / d (with <|g| g.v> = <|g|^3>/2 for two Maxwellians).
        let d = dim.as_f64();
        let maxwell = dim.collision_angular_factor() * dim.sigma_power(SIGMA) * DENSITY * fine[0]
            / (d * TEMPERATURE / MASS);
        let expected = 2.0 * nu0(DENSITY, TEMPERATURE, SIGMA, MASS, dim) / d;
        assert!(
            (maxwell / expected - 1.0).abs() < 1e-12,
            "{maxwell} vs {expected}"
        );
    }
}

#[test]
fn cooling_rate_matches_the_collision_integral_to_first_order_in_c_star() {
    // (E 10): zeta = (1-alpha^2) pi^((d-1)/2) / (4 d Gamma((d+3)/2)) * m sigma^(d-1) / (n T)
    //         * integral dv1 dv2 |v1 - v2|^3 f_H(v1) f_H(v2),  f_H normalised to n,
    // i.e. zeta = (1-alpha^2) beta_d/(4d) * m sigma^(d-1) n / T * <|g|^3>_{H,H}.
    // With f_H = f_M (1 + c* P/4) the average is A0 + c* A1 + c*^2 A2; (E 14) keeps
    // zeta* = (1-alpha^2)(1 + 3 c*/32)/d, i.e. the claims are
    //   beta_d/(4d) m sigma^(d-1) n/T A0 = nu0/d   (pins the prefactor of (E 10) against (E 35)),
    //   A1 / A0 = 3/32                              (the first-order Sonine correction).
    for dim in Dim::ALL {
        let d = dim.as_f64();
        let integrand = |big_g: f64, g: f64, cos_theta: f64| {
            let p_v = sonine_factor(reduced_energy(big_g, g, cos_theta, 1.0), 1.0, dim) - 1.0;
            let p_v1 = sonine_factor(reduced_energy(big_g, g, cos_theta, -1.0), 1.0, dim) - 1.0;
            let g_cubed = g * g * g;
            [g_cubed, g_cubed * (p_v + p_v1), g_cubed * p_v * p_v1]
        };
        let fine = pair_average(dim, 96, 16, integrand);
        let coarse = pair_average(dim, 48, 8, integrand);
        let tolerance = (10.0 * relative_difference(&coarse, &fine)).max(1e-10);

        let prefactor =
            dim.collision_angular_factor() / (4.0 * d) * MASS * dim.sigma_power(SIGMA) * DENSITY
                / TEMPERATURE;
        let nu = nu0(DENSITY, TEMPERATURE, SIGMA, MASS, dim);
        assert!((prefactor * fine[0] / (nu / d) - 1.0).abs() < tolerance);

        let first_order = fine[1] / fine[0];
        println!(
            "{dim:?}: A1/A0 = {first_order:.15} (3/32 = {:.15})",
            3.0 / 32.0
        );
        assert!(
            (first_order / (3.0 / 32.0) - 1.0).abs() < tolerance,
            "{dim:?}: {first_order}"
        );
        // Beyond (E 14): the product of two first-Sonine factors adds c*^2 A2 with
        // A2/A0 = 9/4096, i.e. 9 a2^2/1024 in terms of a2 = c*/2 (the quadratic term of
        // the cooling rate in Brilliantov & Poeschel, Kinetic Theory of Granular Gases,
        // Oxford 2004). (E 14) drops it; it is below 7e-5 relative for alpha >= 0.5.
        let second_order = fine[2] / fine[0];
        println!(
            "{dim:?}: A2/A0 = {second_order:.15} (9/4096 = {:.15})",
            9.0 / 4096.0
        );
        assert!(
            (second_order / (9.0 / 4096.0) - 1.0).abs() < tolerance,
            "{dim:?}: {second_order}"
        );

        // And the crate's zeta* equals the quadrature truncated at first order, for each alpha.
        for alpha in [0.5, 0.7, 0.8, 0.9, 1.0] {
            let c = c_star(alpha, dim);
            let one_minus_alpha_squared = (1.0 - alpha) * (1.0 + alpha);
            let quadrature = one_minus_alpha_squared * prefactor * (fine[0] + c * fine[1]);
            let closed = zeta_star(alpha, dim) * nu;
            assert!(
                (quadrature - closed).abs() <= tolerance * closed.abs().max(1e-300),
                "{dim:?} alpha {alpha}: {quadrature} vs {closed}"
            );
        }
    }
}
