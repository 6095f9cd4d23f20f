//! The intruder formulas of `haff_theory::intruder` against independent estimates: the
//! Maxwellian collision integrals (cooling rate, momentum relaxation) by Monte Carlo over the
//! two Maxwellians and the impact direction, the Lorentz gas by a random flight among fixed
//! hard scatterers with geometric (specular) reflection, and the limits of
//! docs/kinetic_theory.md §8 (equipartition of an elastic mixture, the heavy intruder).
//! Tolerances: 4 standard errors of the Monte Carlo mean (a false failure ~6e-5 per check;
//! the runs are deterministic, seeded below).

use haff_theory::intruder::{
    collision_frequency, d0_first_sonine, heavy_intruder_beta, heavy_intruder_temperature_ratio,
    intruder_cooling_rate, lorentz_exact_over_first_sonine, lorentz_gas_diffusion,
    temperature_ratio, Intruder,
};
mod common;

use common::{dot, MeanSe, Rng};
use haff_theory::{nu0, Dim};
use std::f64::consts::PI;

/// Monte Carlo of the intruder's collision integrals with Maxwellian intruder (T0/m0) and gas
/// (T/m = 1), n = sigma = 1: returns (zeta0/nu0, nu_D/nu0) with their standard errors. The
/// impact direction is uniform on the unit sphere with the weight
/// `S_d Theta(s.g)(s.g) sigma12^(d-1)` (the collision rate density).
fn monte_carlo_rates(
    p: &Intruder,
    gamma: f64,
    dim: Dim,
    samples: usize,
    seed: u64,
) -> [(f64, f64); 2] {
    let d = dim.as_usize();
    let area = match dim {
        Dim::Two => 2.0 * PI,
        Dim::Three => 4.0 * PI,
    };
    let sigma12 = 0.5 * (1.0 + p.size_ratio);
    let contact = sigma12.powi(d as i32 - 1);
    let lambda = (1.0 + p.alpha0) / (1.0 + p.mass_ratio);
    let t0_over_m0 = gamma / p.mass_ratio;
    let mut rng = Rng(seed);
    let (mut energy, mut momentum) = (MeanSe::new(), MeanSe::new());
    for _ in 0..samples {
        let v0 = rng.gaussian_vector(d, t0_over_m0.sqrt());
        let v = rng.gaussian_vector(d, 1.0);
        let g = [v0[0] - v[0], v0[1] - v[1], v0[2] - v[2]];
        let s = rng.unit_vector(d);
        let sg = dot(&s, &g);
        if sg <= 0.0 {
            energy.push(0.0);
            momentum.push(0.0);
            continue;
        }
        let rate = area * contact * sg;
        // Intruder velocity change: -lambda (s.g) s.
        let dv0_dot_v0 = -lambda * sg * dot(&s, &v0);
        let dv0_sq = lambda * lambda * sg * sg;
        // Energy change over (d/2) T0, per unit m0: (2 v0.dv0 + dv0^2)/2 / ((d/2) T0/m0).
        let de = (dv0_dot_v0 + 0.5 * dv0_sq) / (0.5 * d as f64 * t0_over_m0);
        energy.push(-rate * de);
        // nu_D = -(1/(d T0/m0)) <rate dv0 . v0>.
        momentum.push(-rate * dv0_dot_v0 / (d as f64 * t0_over_m0));
    }
    let collision_frequency_unit = nu0(1.0, 1.0, 1.0, 1.0, dim);
    [
        (
            energy.mean() / collision_frequency_unit,
            energy.se() / collision_frequency_unit,
        ),
        (
            momentum.mean() / collision_frequency_unit,
            momentum.se() / collision_frequency_unit,
        ),
    ]
}

#[test]
fn maxwellian_collision_integrals_match_monte_carlo() {
    let cases = [
        (Dim::Two, 5.0, 1.0, 0.9, 0.9, 1.7),
        (Dim::Two, 0.3, 2.0, 0.8, 0.7, 0.8),
        (Dim::Three, 5.0, 1.0, 0.9, 0.9, 1.7),
        (Dim::Three, 10.0, 0.5, 1.0, 1.0, 3.0),
        (Dim::Three, 1.0 / 16.0, 1.0, 0.5, 0.7, 0.6),
    ];
    for (k, &(dim, mass_ratio, size_ratio, alpha, alpha0, gamma)) in cases.iter().enumerate() {
        let p = Intruder::new(mass_ratio, size_ratio, alpha, alpha0).unwrap();
        let [(zeta0, zeta0_se), (nu_d, nu_d_se)] =
            monte_carlo_rates(&p, gamma, dim, 2_000_000, 0x1234_5678 + k as u64);
        let zeta0_theory = intruder_cooling_rate(&p, gamma, dim);
        let nu_d_theory = collision_frequency(&p, gamma, dim);
        println!(
            "d = {}, M = {mass_ratio}, omega = {size_ratio}, alpha0 = {alpha0}, gamma = {gamma}: \
             zeta0 MC {zeta0:.5} +- {zeta0_se:.5} vs {zeta0_theory:.5}; nu_D MC {nu_d:.5} +- \
             {nu_d_se:.5} vs {nu_d_theory:.5}",
            dim.as_usize()
        );
        assert!(
            (zeta0 - zeta0_theory).abs() < 4.0 * zeta0_se,
            "zeta0 case {k}"
        );
        assert!((nu_d - nu_d_theory).abs() < 4.0 * nu_d_se, "nu_D case {k}");
    }
}

#[test]
fn an_elastic_mixture_is_in_equipartition() {
    for dim in [Dim::Two, Dim::Three] {
        for mass_ratio in [1.0 / 16.0, 0.5, 3.0, 16.0, 1e4] {
            for size_ratio in [0.5, 1.0, 2.0] {
                let p = Intruder::new(mass_ratio, size_ratio, 1.0, 1.0).unwrap();
                let gamma = temperature_ratio(&p, dim).unwrap();
                assert!(
                    (gamma - 1.0).abs() < 1e-12,
                    "M = {mass_ratio}: gamma = {gamma}"
                );
            }
        }
    }
}

#[test]
fn the_balance_has_one_root_and_unequal_intruders_break_equipartition() {
    // zeta0 - zeta increases with gamma (docs/kinetic_theory.md §8.1), so the root is unique;
    // a heavier intruder (same size and restitution) is hotter than the gas, a lighter one colder.
    for dim in [Dim::Two, Dim::Three] {
        let mut last = f64::NEG_INFINITY;
        let p = Intruder::new(4.0, 1.0, 0.7, 0.7).unwrap();
        for k in 0..400 {
            let gamma = 10f64.powf(-3.0 + 0.02 * k as f64);
            let zeta0 = intruder_cooling_rate(&p, gamma, dim);
            assert!(zeta0 > last, "not increasing at gamma = {gamma}");
            last = zeta0;
        }
        let heavy = temperature_ratio(&Intruder::new(4.0, 1.0, 0.7, 0.7).unwrap(), dim).unwrap();
        let light = temperature_ratio(&Intruder::new(0.25, 1.0, 0.7, 0.7).unwrap(), dim).unwrap();
        assert!(heavy > 1.0 && light < 1.0, "{heavy} {light}");
    }
}

#[test]
fn a_heavy_intruder_reaches_the_brownian_limits() {
    // M -> infinity at fixed beta: gamma -> (1 + alpha0)/(2(1 - beta)) below beta = 1, and
    // gamma/M -> beta^2 - 1 above (docs/kinetic_theory.md §8.5). The size ratio is chosen so that
    // beta takes the wanted value at M = 1e7.
    let mass_ratio = 1e7;
    let (alpha, alpha0) = (0.9999, 0.8);
    for dim in [Dim::Two, Dim::Three] {
        for beta in [0.3, 0.6, 0.9, 1.5, 2.0] {
            let cross = (1.0 + mass_ratio) * (1.0 - alpha * alpha)
                / (2.0 * 2f64.sqrt() * (1.0 + alpha0) * beta);
            let half_sum = match dim {
                Dim::Two => cross,
                Dim::Three => cross.sqrt(),
            };
            let p = Intruder::new(mass_ratio, 2.0 * half_sum - 1.0, alpha, alpha0).unwrap();
            assert!((heavy_intruder_beta(&p, dim) / beta - 1.0).abs() < 1e-12);
            let gamma = temperature_ratio(&p, dim).unwrap();
            match heavy_intruder_temperature_ratio(alpha0, beta) {
                Some(limit) => assert!(
                    (gamma / limit - 1.0).abs() < 1e-5,
                    "beta {beta}: {gamma} vs {limit}"
                ),
                None => {
                    let phi = gamma / mass_ratio;
                    assert!(
                        (phi / (beta * beta - 1.0) - 1.0).abs() < 1e-5,
                        "beta {beta}: {phi}"
                    );
                }
            }
        }
    }
}

/// Random flight of point particles (m0 = T0 = 1) among fixed hard scatterers of radius R = 1
/// at n = 1, elastic specular reflection with a uniform impact parameter: the estimator
/// `D = (1/d) < sum_k v0 . v_k E[t_k] >` (flight k's time replaced by its mean l/v, l =
/// 1/(n sigma_tot): the speed is conserved), truncated after `flights` flights (the direction
/// correlation decays like <cos chi>^k: 0 in d = 3, (-1/3)^k in d = 2).
fn lorentz_random_flight(dim: Dim, particles: usize, flights: usize, seed: u64) -> (f64, f64) {
    let d = dim.as_usize();
    let total_cross_section = match dim {
        Dim::Two => 2.0,
        Dim::Three => PI,
    };
    let mean_free_path = 1.0 / total_cross_section;
    let mut rng = Rng(seed);
    let mut estimate = MeanSe::new();
    for _ in 0..particles {
        let v0 = rng.gaussian_vector(d, 1.0);
        let speed = dot(&v0, &v0).sqrt();
        let mut direction = [v0[0] / speed, v0[1] / speed, v0[2] / speed];
        let first = direction;
        let mut sum = 0.0;
        for _ in 0..flights {
            sum += speed * mean_free_path * dot(&first, &direction);
            // The scatterer's centre seen from the flight line: impact vector b perpendicular to
            // the direction, uniform over the cross section; the contact normal is
            // n = (b - sqrt(1 - b^2) u) for unit radius, u the direction.
            let b = match dim {
                Dim::Two => {
                    let perpendicular = [-direction[1], direction[0], 0.0];
                    let x = 2.0 * rng.uniform() - 1.0;
                    [x * perpendicular[0], x * perpendicular[1], 0.0]
                }
                Dim::Three => {
                    let mut e = rng.unit_vector(3);
                    let along = dot(&e, &direction);
                    for i in 0..3 {
                        e[i] -= along * direction[i];
                    }
                    let ne = dot(&e, &e).sqrt();
                    let r = rng.uniform().sqrt();
                    [r * e[0] / ne, r * e[1] / ne, r * e[2] / ne]
                }
            };
            let depth = (1.0 - dot(&b, &b)).max(0.0).sqrt();
            let normal = [
                b[0] - depth * direction[0],
                b[1] - depth * direction[1],
                b[2] - depth * direction[2],
            ];
            let vn = dot(&direction, &normal);
            for i in 0..3 {
                direction[i] -= 2.0 * vn * normal[i];
            }
            // Rounding in |n| = 1 would compound over the flights: renormalise.
            let norm = dot(&direction, &direction).sqrt();
            for x in direction.iter_mut() {
                *x /= norm;
            }
        }
        estimate.push(sum / d as f64);
    }
    (estimate.mean(), estimate.se())
}

#[test]
fn the_lorentz_gas_coefficient_matches_a_random_flight() {
    for (k, dim) in [Dim::Two, Dim::Three].into_iter().enumerate() {
        let (d_mc, se) = lorentz_random_flight(dim, 2_000_000, 40, 0xABCD + k as u64);
        let exact = lorentz_gas_diffusion(1.0, 1.0, 1.0, 1.0, dim);
        println!(
            "d = {}: random flight {d_mc:.5} +- {se:.5}, exact {exact:.5}",
            dim.as_usize()
        );
        assert!((d_mc - exact).abs() < 4.0 * se, "d = {}", dim.as_usize());
    }
}

#[test]
fn the_light_elastic_intruder_is_the_lorentz_gas() {
    // M -> 0, alpha = alpha0 = 1: the first-Sonine D0 in physical units (n = sigma = m = T = 1,
    // so (T/m)/nu0 = 1/nu0 and D0 is for the intruder at T0 = T) against the exact Lorentz
    // coefficient with R = sigma12: their ratio is the closed form of §8.4.
    for dim in [Dim::Two, Dim::Three] {
        for size_ratio in [0.5, 1.0, 3.0] {
            let mass_ratio = 1e-8;
            let p = Intruder::new(mass_ratio, size_ratio, 1.0, 1.0).unwrap();
            let first = d0_first_sonine(&p, 1.0, dim).unwrap() / nu0(1.0, 1.0, 1.0, 1.0, dim);
            let exact = lorentz_gas_diffusion(1.0, 0.5 * (1.0 + size_ratio), 1.0, mass_ratio, dim);
            let ratio = exact / first;
            // The reduced mass m m0/(m + m0) differs from m0 by M: relative 1e-8.
            assert!(
                (ratio / lorentz_exact_over_first_sonine(dim) - 1.0).abs() < 1e-7,
                "{ratio}"
            );
        }
    }
}

/// The pair cooling rate of a mixture (docs/kinetic_theory.md §8.9) is §8.1's intruder rate for
/// the intruder against the gas, and the gas's `(1 - alpha^2)/d` for like gas pairs; the
/// mixture's temperature ratio tends to the tracer's as the fraction vanishes, is 1 for elastic
/// mixtures and equal species, and does not depend on which species is called the gas:
/// `gamma(M, omega, x) gamma(1/M, 1/omega, 1 - x) = 1` (the balance of cooling rates is free of
/// units; both like pairs have `alpha`).
#[test]
fn mixture_temperature_ratio_limits_and_symmetry() {
    use haff_theory::intruder::{gas_cooling_rate, mixture_temperature_ratio, pair_cooling_rate};
    for dim in [Dim::Two, Dim::Three] {
        for &(m, omega, alpha, alpha0) in &[
            (1.0 / 16.0, 1.0, 0.7, 0.7),
            (4.0, 2.0, 0.9, 0.5),
            (16.0, 0.5, 0.5, 0.8),
        ] {
            let i = Intruder::new(m, omega, alpha, alpha0).unwrap();
            for gamma in [0.3, 1.0, 2.5] {
                let pair =
                    pair_cooling_rate((m, gamma), (1.0, 1.0), 0.5 * (1.0 + omega), alpha0, dim);
                let tracer = intruder_cooling_rate(&i, gamma, dim);
                assert!(
                    (pair - tracer).abs() <= 1e-14 * tracer.abs().max(1.0),
                    "{pair} {tracer}"
                );
            }
            let like = pair_cooling_rate((1.0, 1.0), (1.0, 1.0), 1.0, alpha, dim);
            assert!((like - gas_cooling_rate(alpha, dim)).abs() < 1e-15);
            let tracer = temperature_ratio(&i, dim).unwrap();
            let dilute = mixture_temperature_ratio(&i, 0.0, dim).unwrap();
            assert!((dilute / tracer - 1.0).abs() < 1e-13, "{dilute} {tracer}");
            for x in [0.1, 0.5, 0.9] {
                let g = mixture_temperature_ratio(&i, x, dim).unwrap();
                let swapped = Intruder::new(1.0 / m, 1.0 / omega, alpha, alpha0).unwrap();
                let g_swapped = mixture_temperature_ratio(&swapped, 1.0 - x, dim).unwrap();
                assert!(
                    (g * g_swapped - 1.0).abs() < 1e-12,
                    "{g} {g_swapped} at x = {x}"
                );
                let elastic = Intruder::new(m, omega, 1.0, 1.0).unwrap();
                let e = mixture_temperature_ratio(&elastic, x, dim).unwrap();
                assert!((e - 1.0).abs() < 1e-13, "elastic mixture: {e}");
                let same = Intruder::new(1.0, 1.0, alpha, alpha).unwrap();
                let s = mixture_temperature_ratio(&same, x, dim).unwrap();
                assert!((s - 1.0).abs() < 1e-13, "equal species: {s}");
            }
        }
    }
}

/// Over a wide grid (mass ratios 1e-3..1e3, size ratios 1/4..4, restitutions 0..1, fractions
/// 0.01..0.99) the mixture's balance of cooling rates changes sign once: one HCS temperature
/// ratio, found (no `SeveralRoots`), and the balance holds at it.
#[test]
fn the_mixture_temperature_ratio_is_unique_over_a_wide_grid() {
    use haff_theory::intruder::{mixture_temperature_ratio, pair_cooling_rate};
    for dim in [Dim::Two, Dim::Three] {
        for m in [1e-3, 0.1, 0.5, 2.0, 10.0, 1e3] {
            for omega in [0.25, 1.0, 4.0] {
                for (alpha, alpha0) in [(0.0, 0.0), (0.5, 1.0), (1.0, 0.2), (0.9, 0.9)] {
                    for x in [0.01, 0.3, 0.7, 0.99] {
                        let i = Intruder::new(m, omega, alpha, alpha0).unwrap();
                        let g = mixture_temperature_ratio(&i, x, dim)
                            .unwrap_or_else(|e| panic!("{m} {omega} {alpha} {alpha0} {x}: {e}"));
                        let half = 0.5 * (1.0 + omega);
                        let z0 = (1.0 - x)
                            * pair_cooling_rate((m, g), (1.0, 1.0), half, alpha0, dim)
                            + x * pair_cooling_rate((m, g), (m, g), omega, alpha, dim);
                        let zg = (1.0 - x)
                            * pair_cooling_rate((1.0, 1.0), (1.0, 1.0), 1.0, alpha, dim)
                            + x * pair_cooling_rate((1.0, 1.0), (m, g), half, alpha0, dim);
                        let scale = z0.abs().max(zg.abs()).max(1e-300);
                        assert!(
                            (z0 - zg).abs() <= 1e-9 * scale,
                            "{m} {omega} {alpha} {alpha0} {x}: {z0} {zg}"
                        );
                    }
                }
            }
        }
    }
}
