//! Physics at the strongest dissipation, `alpha = 0` and `0.01`, spheres and disks, against
//! checks that do not depend on the first-Sonine theory of `D*` (E 31):
//!
//! - the tagged temperature: mechanically identical to the bath particles, the tagged particles
//!   would stay at the bath temperature if the bath were the exact homogeneous cooling state;
//!   with the first-Sonine bath (E 11) they settle slightly hotter, by an amount the energy
//!   balance fixes from their measured shape (`haff_dsmc::tracer`, closed forms checked against
//!   Monte Carlo in `samplers.rs`);
//! - the collision count: `2 R` per unit of `tau` (E 36), `R` the mean relative speed of a
//!   tagged and a bath particle over the Maxwellian one, for the measured temperature and shape.
//!
//! - both also against the converged theory of the prescribed bath (the stationary tracer of the
//!   linearised Boltzmann–Lorentz equation, `common::stationary_tracer`).
//!
//! Tolerances: 4 standard errors (from the scatter of samples 4 apart in `tau`, which are
//! nearly independent, see `extremes.rs`), plus the size of the last term kept in the Sonine
//! series of the tagged shape (`tracer::truncation_allowance`): a truncated series is off by
//! about its next term, which is smaller than the last kept one; against the converged theory,
//! its truncation (12 against 8 tracer terms). The documented bounds
//! `TEMPERATURE_RATIO_BIAS_BOUND` and `COLLISION_RATE_BIAS_BOUND` (flat, 0.04 and 0.015) are
//! asserted as what they are: checks of those documented constants, not the physics bands.
//! Measured values are printed (`--nocapture`).

mod common;

use common::Setup;
use haff_dsmc::tracer::{collision_rate, stationary_temperature_ratio, truncation_allowance};
use haff_dsmc::{
    Bath, BathKind, DsmcError, Simulation, COLLISION_RATE_BIAS_BOUND, TEMPERATURE_RATIO_BIAS_BOUND,
};
use haff_theory::{a2, Dim};

/// Mean and standard error of samples treated as independent (the crate's own estimator).
use haff_dsmc::fit::mean_and_std_error as mean_and_error;

#[test]
fn tagged_temperature_and_collision_rate_follow_the_energy_balance_at_alpha_0() {
    for dim in Dim::ALL {
        for (alpha, seed) in [(0.0, 51), (0.01, 52)] {
            check(dim, alpha, seed);
        }
    }
}

fn check(dim: Dim, alpha: f64, seed: u64) {
    let setup = Setup {
        dim,
        every_tau: 4.0,
        fit_from_tau: 8.0,
        seed,
        ..Setup::msd(alpha, 200_000, 44.0)
    };
    let bath_a2 = a2(alpha, dim);
    let bath = Bath::new(BathKind::FirstSonine, alpha, dim);
    assert_eq!(bath.clipped_mass(), 0.0);
    let (mut ratio, mut at, mut a3) = (Vec::new(), Vec::new(), Vec::new());
    let mut counts = Vec::new();
    Simulation::new(setup.params())
        .expect("valid")
        .run(|s| {
            if s.tau >= setup.fit_from_tau - 1e-9 {
                ratio.push(s.temperature_ratio);
                at.push(s.tagged_a2);
                a3.push(s.tagged_a3);
                counts.push((
                    s.tau,
                    s.tagged_collisions_per_particle,
                    s.tagged_collisions_std_error.expect("N > 1"),
                ));
            }
            Ok::<(), DsmcError>(())
        })
        .expect("run");
    let (gamma, e_gamma) = mean_and_error(&ratio);
    let (at, e_at) = mean_and_error(&at);
    let (a3, e_a3) = mean_and_error(&a3);
    let (first, last) = (counts[0], counts[counts.len() - 1]);
    let span = last.0 - first.0;
    // Collisions per particle per unit tau over the window; the two counts are correlated, so
    // the error of their difference is at most the sum of their errors.
    let (rate, e_rate) = ((last.1 - first.1) / span, (last.2 + first.2) / span);

    // The energy balance: the ratio at which the measured shape cools at the bath's zeta*.
    let predicted = stationary_temperature_ratio(at, a3, bath_a2, alpha, dim).expect("root");
    let h = 1e-4;
    let d_at = (stationary_temperature_ratio(at + h, a3, bath_a2, alpha, dim).expect("root")
        - predicted)
        / h;
    let d_a3 = (stationary_temperature_ratio(at, a3 + h, bath_a2, alpha, dim).expect("root")
        - predicted)
        / h;
    let e_predicted = ((d_at * e_at).powi(2) + (d_a3 * e_a3).powi(2)).sqrt();
    let (allow_gamma, allow_rate) =
        truncation_allowance(gamma, at, a3, bath_a2, alpha, dim).expect("root");
    // The collision rate of that population: 2 R per unit tau.
    let expected_rate = 2.0 * collision_rate(gamma, at, a3, bath_a2);
    let e_expected = 2.0
        * ((collision_rate(gamma + h, at, a3, bath_a2) - collision_rate(gamma, at, a3, bath_a2))
            / h
            * e_gamma)
            .abs();
    let bath_rate = 2.0 * bath.collision_rate_factor();
    println!(
        "d = {} alpha = {alpha}: T/T_bath = {gamma:.5} +- {e_gamma:.5} (energy balance \
         {predicted:.5} +- {e_predicted:.5}, allowance {allow_gamma:.5}); tagged a2 = {at:.4} +- \
         {e_at:.4} (bath {bath_a2:.4}), a3 = {a3:.4} +- {e_a3:.4}; collisions per tau \
         {rate:.5} +- {e_rate:.5} (expected {expected_rate:.5}, allowance {:.5}; bath-shaped \
         {bath_rate:.5})",
        dim.as_usize(),
        2.0 * allow_rate
    );
    let z = 4.0;
    assert!(
        (gamma - predicted).abs()
            <= allow_gamma + z * (e_gamma * e_gamma + e_predicted * e_predicted).sqrt(),
        "temperature ratio"
    );
    assert!(
        (rate - expected_rate).abs()
            <= 2.0 * allow_rate + z * (e_rate * e_rate + e_expected * e_expected).sqrt(),
        "collision rate"
    );
    // The same temperature and rate from the converged theory of the prescribed bath (the
    // stationary tracer of the linearised Boltzmann–Lorentz equation, docs/kinetic_theory.md
    // §7; `common::stationary_tracer`), which shares nothing with the DSMC: band z standard
    // errors plus its truncation (12 against 8 tracer Sonine terms; at alpha = 0 disks 1.0354,
    // 1.0339, 1.0334 with 8, 12, 16 terms, crates/cli/src/theory_cmd.rs, so the 8-to-12 change
    // bounds the rest) and, for the rate, the a3-truncation of the closed-form rate
    // `tracer::collision_rate` (`allow_rate`, as above).
    let (t_s, rate_s) = common::stationary_tracer(dim, alpha, 12);
    let (t_s8, rate_s8) = common::stationary_tracer(dim, alpha, 8);
    let band_t = z * e_gamma + (t_s - t_s8).abs();
    let theory_rate = rate_s * bath_rate;
    let band_rate = z * e_rate + (rate_s - rate_s8).abs() * bath_rate + 2.0 * allow_rate;
    println!(
        "  converged theory: T_s/T_bath = {t_s:.5} (8 terms {t_s8:.5}; band {band_t:.5}); \
         collisions per tau {theory_rate:.5} (band {band_rate:.5})"
    );
    assert!(
        (gamma - t_s).abs() <= band_t,
        "T/T_bath = {gamma} +- {e_gamma} vs converged theory {t_s} (band {band_t})"
    );
    assert!(
        (rate - theory_rate).abs() <= band_rate,
        "collisions per tau {rate} +- {e_rate} vs converged theory {theory_rate} (band {band_rate})"
    );
    // The documented bounds of the shifts from the bath's first-Sonine values hold, and the
    // shifts are real (many standard errors): the tagged particles are hotter and collide more.
    assert!((gamma - 1.0).abs() < TEMPERATURE_RATIO_BIAS_BOUND);
    assert!(gamma - 1.0 > z * e_gamma);
    assert!((rate / bath_rate - 1.0).abs() < COLLISION_RATE_BIAS_BOUND);
    assert!(rate - bath_rate > z * e_rate);
}
