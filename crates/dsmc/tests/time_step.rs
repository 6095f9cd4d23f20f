//! The time step of the refreshed and fixed-step schemes against the exact scheme, on one
//! scene: spheres, alpha = 0.5, first-Sonine bath, MSD method (E 38), to tau = 10, D* fitted
//! over tau >= 3.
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
/// Tagged particles of the refreshed and fixed-step runs: standard error of D* ~0.35 %.
const N_STEPPED: usize = 150_000;
/// Tagged particles of the exact run (cheap): standard error ~0.2 %.
const N_EXACT: usize = 400_000;

/// The scene of both tests.
fn scene(n_particles: usize) -> Setup {
    Setup {
        fit_from_tau: 3.0,
        ..Setup::msd(0.5, n_particles, 10.0)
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
    EXACT.get_or_init(|| run(Scheme::Exact, N_EXACT, 1))
}

/// Collisions per tagged particle and per `2 tau` at the end of a run.
fn collision_rate(run: &Run) -> f64 {
    run.final_tagged_collisions / (2.0 * run.final_tau)
}

/// The refreshed scheme has no step error: halving its refresh interval (0.2 -> 0.1 initial
/// mean free times) changes D* by less than K standard errors of the difference (4 x ~0.006 =
/// ~0.023, 1.4 %), and both agree with the exact scheme within K combined standard errors. At
/// the same steps the fixed-step scheme (next test) is off by ~0.1 and ~0.04 (~15 and ~6
/// standard errors) and its halving changes D* by ~0.06: a step dependence of that size fails
/// here. The collision rates agree with the exact scheme's to 0.5 % (their standard errors are
/// ~0.06 %: ~20 collisions per particle, Poisson-like spread, 1.5e5 particles; the fixed step
/// is ~5 % low at step 0.2).
#[test]
fn halving_the_refresh_interval_does_not_change_d_star() {
    let (exact_run, d_e, se_e) = exact();
    let (coarse_run, d_c, se_c) = run(Scheme::Refreshed { time_step: 0.2 }, N_STEPPED, 2);
    let (fine_run, d_f, se_f) = run(Scheme::Refreshed { time_step: 0.1 }, N_STEPPED, 3);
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
        assert!(
            (collision_rate(r) / collision_rate(exact_run) - 1.0).abs() < 0.005,
            "{} vs {}",
            collision_rate(r),
            collision_rate(exact_run)
        );
    }
}

/// The paper's fixed step has an O(dt) error: with `Delta(h) = D*(h) - D*(exact)` at the steps
/// h = 0.4, 0.2, 0.1 initial mean free times,
///
/// 1. the error is resolved: `Delta(h) > K` of its standard errors at every step (~6 at 0.1,
///    ~35 at 0.4), and it is positive (the sources in `crates/dsmc/src/engine.rs`: too few
///    collisions and a velocity held over whole steps both lengthen the free paths);
/// 2. it is linear in h: `Delta(2h) - 2 Delta(h) = D(2h) - 2 D(h) + D(exact)` vanishes for
///    (h, 2h) = (0.1, 0.2) and (0.2, 0.4), within K of its standard error
///    `sqrt(s(2h)^2 + 4 s(h)^2 + s_e^2)` (~0.013) plus the O(h^2) remainder: for
///    `Delta(h) = b h (1 + kappa h)`, `Delta(2h) - 2 Delta(h) = 2 kappa h Delta(h)`, with
///    `|kappa| <= 0.5` per initial mean free time (a run of this scene at h = 0.8 gave
///    Delta(0.8) / Delta(0.4) = 2.37, i.e. kappa = 0.5), at most 0.02 at h = 0.2. The (0.1, 0.2)
///    relation is the first-order Richardson extrapolation `2 D(0.1) - D(0.2)` meeting the exact
///    value. A second-order error of the same size at h = 0.4 (`Delta = c h^2`) would give
///    `Delta(0.4) - 2 Delta(0.2) = 0.08 c = Delta(0.4) / 2 ~ 0.095`, outside the band (~0.075);
///    no step error fails 1.
///
/// The collisions are fewer by the at-most-one-per-step rule, also linearly: the deficit of
/// the rate at h = 0.2 is twice that at 0.1 within 20 % (its standard errors are ~0.06 % of
/// ~2.5 % and ~5 %; the O(h^2) remainder of `<1 - exp(-C g h)>` is ~`C g h / 3` of it, a few
/// percent).
#[test]
fn the_fixed_step_error_is_first_order_in_the_step() {
    let (exact_run, d_e, se_e) = exact();
    let steps = [0.1, 0.2, 0.4];
    let runs: Vec<(Run, f64, f64)> = steps
        .iter()
        .enumerate()
        .map(|(i, &h)| run(Scheme::FixedStep { time_step: h }, N_STEPPED, 10 + i as u64))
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
    const KAPPA: f64 = 0.5;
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
        assert!(sigma < 0.02, "the runs must resolve the linearity: {sigma}");
        assert!(
            second.abs() <= K * sigma + remainder,
            "h = {h}: D*(2h) - 2 D*(h) + D*(exact) = {second} (band {})",
            K * sigma + remainder
        );
    }
    let deficit = |r: &Run| 1.0 - collision_rate(r) / collision_rate(exact_run);
    let (low, high) = (deficit(&runs[0].0), deficit(&runs[1].0));
    println!("collision-rate deficit: h = 0.1: {low:.5}, h = 0.2: {high:.5}");
    assert!(
        low > 0.0 && (high / low / 2.0 - 1.0).abs() < 0.2,
        "{low} {high}"
    );
}
