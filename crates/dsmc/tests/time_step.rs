//! The time step of the refreshed and fixed-step schemes against the exact scheme, on one
//! scene: spheres, alpha = 0.9 (the paper's Fig. 2 range; the bath cools slowly, so the step
//! stays a large fraction of the mean free time over the run and a run is cheap), first-Sonine
//! bath, MSD method (E 38), to tau = 10, D* fitted over tau >= 3. The step error at
//! alpha = 0.5 on the paper's scene is measured by `haff bench dsmc --scheme-error`.
//!
//! - `scheme = "refreshed"` (`Scheme::Refreshed`) refreshes an exact majorant every
//!   `time_step` and has no step error: halving its step changes nothing.
//! - `scheme = "fixed_step"` (`Scheme::FixedStep`) is the paper's time-stepped DSMC (free flight
//!   for a step, then at most one collision with a probability per step): its error is O(dt).
//!
//! Statistics: every run has 20 replicas, so a standard error `s` has 19 degrees of freedom and
//! a band of `K = 4` standard errors of a difference is exceeded with probability
//! `P(|t_19| > 4) = 8e-4` per comparison (each comparison's standard error is the root of the
//! sum of its terms' squared errors: the runs are independent, each has its own seed). The
//! exact scheme's run is shared by both tests.

mod common;

use std::sync::OnceLock;

use common::{Run, Setup};
use haff_dsmc::{Params, Scheme};

/// Band in standard errors (module docs).
const K: f64 = 4.0;
/// Replicas of every run.
const REPLICAS: usize = 20;
/// Tagged particles of every run: standard error of D* ~0.002 (0.2 %).
const N: usize = 500_000;

/// The scene of both tests.
fn scene(n_particles: usize) -> Setup {
    Setup {
        fit_from_tau: 3.0,
        ..Setup::msd(0.9, n_particles, 10.0)
    }
}

/// Runs the scene with `scheme` (`n_particles`, seed `seed`, [`REPLICAS`] replicas) and returns
/// the run with (D*, its standard error).
fn run(scheme: Scheme, n_particles: usize, seed: u64) -> (Run, f64, f64) {
    let run = common::run_params(Params {
        replicas: REPLICAS,
        scheme,
        seed,
        ..scene(n_particles).params()
    });
    let (d, se) = (
        run.outcome.d_star.value,
        run.outcome.d_star.std_error.expect("20 replicas"),
    );
    println!(
        "{scheme:?}: D* = {d:.5} +- {se:.5}; collisions / (2 tau) = {:.5}; T/T_H = {:.4}",
        run.final_tagged_collisions / (2.0 * run.final_tau),
        run.final_temperature_ratio
    );
    (run, d, se)
}

/// The exact scheme's run, shared by the tests.
fn exact() -> &'static (Run, f64, f64) {
    static EXACT: OnceLock<(Run, f64, f64)> = OnceLock::new();
    EXACT.get_or_init(|| run(Scheme::Exact, N, 1))
}

/// Bound on the relative O(h^2) term of the fixed step's error, per initial mean free time
/// (the fixed-step test's docs).
const KAPPA: f64 = 0.6;

/// Allowed O(h^2) remainder of the collision-rate deficit's ratio `deficit(0.2) / (2
/// deficit(0.1))` (the fixed-step test's docs): the next term of `<1 - exp(-C g h)>`, a
/// relative `~C g h / 3 <= 4 %` at h = 0.2.
const DEFICIT_REMAINDER: f64 = 0.04;

/// Collisions per tagged particle and per `2 tau` at the end of a run.
fn collision_rate(run: &Run) -> f64 {
    run.final_tagged_collisions / (2.0 * run.final_tau)
}

/// Standard error of [`collision_rate`] (the spread of the tagged particles' counts).
fn collision_rate_std_error(run: &Run) -> f64 {
    run.final_tagged_collisions_std_error / (2.0 * run.final_tau)
}

/// The refreshed scheme has no step error: halving its refresh interval (0.2 -> 0.1 initial
/// mean free times) changes D* by less than K standard errors of the difference (4 x ~0.003 =
/// ~0.012, 1 %), and both agree with the exact scheme within K combined standard errors. At
/// the same steps the fixed-step scheme (next test) is off by ~0.086 and ~0.043 (~30 and ~15
/// standard errors) and its halving changes D* by ~0.043: a step dependence of that size fails
/// here. The collision rates agree with the exact scheme's within K combined standard errors
/// (each ~0.03 %: ~20 collisions per particle, Poisson-like spread, 5e5 particles; the fixed
/// step is ~10 % low at step 0.2).
#[test]
fn halving_the_refresh_interval_does_not_change_d_star() {
    let (exact_run, d_e, se_e) = exact();
    let (coarse_run, d_c, se_c) = run(Scheme::Refreshed { time_step: 0.2 }, N, 2);
    let (fine_run, d_f, se_f) = run(Scheme::Refreshed { time_step: 0.1 }, N, 3);
    let sigma = (se_c * se_c + se_f * se_f).sqrt();
    println!(
        "refreshed: halving the interval changes D* by {:+.5} = {:+.2} s.e.",
        d_f - d_c,
        (d_f - d_c) / sigma
    );
    assert!(
        sigma < 0.008,
        "the runs must resolve the step effect: {sigma}"
    );
    assert!(
        (d_f - d_c).abs() < K * sigma,
        "{d_c} vs {d_f} (s.e. {sigma})"
    );
    for (d, se) in [(d_c, se_c), (d_f, se_f)] {
        let sigma = (se * se + se_e * se_e).sqrt();
        assert!(
            (d - d_e).abs() < K * sigma,
            "refreshed {d} vs exact {d_e} (s.e. {sigma})"
        );
    }
    for r in [&coarse_run, &fine_run] {
        let sigma = (collision_rate_std_error(r).powi(2)
            + collision_rate_std_error(exact_run).powi(2))
        .sqrt();
        assert!(
            (collision_rate(r) - collision_rate(exact_run)).abs() < K * sigma,
            "collision rate {} vs {} (combined s.e. {sigma})",
            collision_rate(r),
            collision_rate(exact_run)
        );
    }
}

/// The paper's fixed step has an O(dt) error: with `Delta(h) = D*(h) - D*(exact)` at the steps
/// h = 0.4, 0.2, 0.1 initial mean free times,
///
/// 1. the error is resolved: `Delta(h) > K` of its standard errors at every step (~15 at 0.1,
///    ~60 at 0.4), and it is positive (the dominant source in `crates/dsmc/src/engine/mod.rs`: too
///    few collisions lengthen the free paths);
/// 2. it is linear in h: `Delta(2h) - 2 Delta(h) = D(2h) - 2 D(h) + D(exact)` vanishes for
///    (h, 2h) = (0.1, 0.2) and (0.2, 0.4), within K of its standard error
///    `sqrt(s(2h)^2 + 4 s(h)^2 + s_e^2)` (~0.005) plus the O(h^2) remainder: for
///    `Delta(h) = b h (1 + kappa h)`, `Delta(2h) - 2 Delta(h) = 2 kappa h Delta(h)`, allowed for
///    `|kappa| <=` [`KAPPA`] `= 0.6` per initial mean free time (runs of this scene at
///    4e5 particles gave Delta(0.8) / Delta(0.4) = 2.25 +- 0.04 and Delta(0.4) / Delta(0.2) =
///    2.11 +- 0.07, i.e. kappa = 0.36 and 0.29, +- 0.07 each): 0.005 at h = 0.1, 0.02 at
///    h = 0.2. The (0.1, 0.2) relation is the first-order Richardson extrapolation
///    `2 D(0.1) - D(0.2)` meeting the exact value.
///
/// What fails: no step error (1); an error that does not shrink with the step (a constant
/// `Delta` of the measured size 0.043 gives `-0.043` in 2 at h = 0.1, outside its band ~0.026);
/// a second-order error of the measured size at h = 0.4 (`Delta = c h^2`:
/// `Delta(0.4) - 2 Delta(0.2) = Delta(0.4) / 2 ~ 0.09` against the band ~0.04).
///
/// The collisions are fewer by the at-most-one-per-step rule, also linearly: the deficit of
/// the rate at h = 0.2 (~9.5 %) is twice that at 0.1 (~4.8 %) within K standard errors of the
/// ratio (~1 % each, from the ~0.03 % errors of the rates) plus the O(h^2) remainder of
/// `<1 - exp(-C g h)>`, a relative `~C g h / 3 <= 4 %` at h = 0.2 ([`DEFICIT_REMAINDER`]):
/// ~8 % in all (measured: ratio / 2 - 1 = -0.013). The flat 20 % this replaced was twice the
/// band these docs stated.
#[test]
fn the_fixed_step_error_is_first_order_in_the_step() {
    let (exact_run, d_e, se_e) = exact();
    let steps = [0.1, 0.2, 0.4];
    let runs: Vec<(Run, f64, f64)> = steps
        .iter()
        .enumerate()
        .map(|(i, &h)| run(Scheme::FixedStep { time_step: h }, N, 10 + i as u64))
        .collect();
    for (&h, (_, d, se)) in steps.iter().zip(&runs) {
        let sigma = (se * se + se_e * se_e).sqrt();
        println!(
            "h = {h}: Delta = {:+.5} = {:+.1} s.e.",
            d - d_e,
            (d - d_e) / sigma
        );
        assert!(
            d - d_e > K * sigma,
            "h = {h}: {d} vs exact {d_e} (s.e. {sigma})"
        );
    }
    for i in 0..2 {
        let (h, (_, d1, s1), (_, d2, s2)) = (steps[i], &runs[i], &runs[i + 1]);
        let second = d2 - 2.0 * d1 + d_e;
        let sigma = (s2 * s2 + 4.0 * s1 * s1 + se_e * se_e).sqrt();
        let remainder = 2.0 * KAPPA * h * (d1 - d_e).abs();
        println!(
            "h = {h}: Delta(2h) - 2 Delta(h) = {second:+.5} (s.e. {sigma:.5}, remainder \
             allowance {remainder:.5}); Delta(2h) / Delta(h) = {:.3}",
            (d2 - d_e) / (d1 - d_e)
        );
        assert!(
            sigma < 0.008,
            "the runs must resolve the linearity: {sigma}"
        );
        assert!(
            second.abs() <= K * sigma + remainder,
            "h = {h}: D*(2h) - 2 D*(h) + D*(exact) = {second} (band {})",
            K * sigma + remainder
        );
    }
    let deficit = |r: &Run| 1.0 - collision_rate(r) / collision_rate(exact_run);
    // Standard error of a deficit: the run's and the exact run's rate errors in quadrature
    // (the exact run's error enters both deficits with the same sign, which lowers the ratio's
    // spread: ignoring that is conservative).
    let deficit_se = |r: &Run| {
        let re = collision_rate(exact_run);
        let q = collision_rate(r) / re;
        ((collision_rate_std_error(r) / re).powi(2)
            + (q * collision_rate_std_error(exact_run) / re).powi(2))
        .sqrt()
    };
    let (low, high) = (deficit(&runs[0].0), deficit(&runs[1].0));
    let ratio = high / low / 2.0;
    let ratio_se = ratio
        * ((deficit_se(&runs[0].0) / low).powi(2) + (deficit_se(&runs[1].0) / high).powi(2)).sqrt();
    let ratio_band = K * ratio_se + DEFICIT_REMAINDER;
    println!(
        "collision-rate deficit: h = 0.1: {low:.5}, h = 0.2: {high:.5}; ratio / 2 - 1 = {:+.4} \
         (s.e. {ratio_se:.4}, band {ratio_band:.4})",
        ratio - 1.0
    );
    assert!(
        low > K * deficit_se(&runs[0].0) && (ratio - 1.0).abs() <= ratio_band,
        "deficits {low}, {high}: ratio / 2 - 1 = {} (band {ratio_band})",
        ratio - 1.0
    );
}
