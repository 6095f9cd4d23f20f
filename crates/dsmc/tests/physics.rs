//! Physics of the DSMC solver against the kinetic theory (Brey et al. 2000, Sec. III).
//!
//! Every tolerance is derived from the statistics: the standard error of `D*` comes from the
//! ten independent replicas (particle blocks) of a run; a run is sized so that this error is
//! well below the effect tested. The numbers measured are printed (`--nocapture`).

mod common;

use common::Setup;
use haff_dsmc::{BathKind, Method, Params, SineGeometry};
use haff_theory::{d_star_first_sonine, Dim, CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES};

/// Elastic spheres in a Maxwellian bath: the DSMC solves the Boltzmann–Lorentz equation exactly,
/// so D*/D0 is the exact Boltzmann value (converged Chapman–Enskog, 1.019), not the first Sonine
/// value 1. 2.5e5 particles to tau = 25 (1.25e7 collisions) give a standard error of ~0.2%.
#[test]
fn elastic_maxwellian_bath_gives_the_exact_boltzmann_coefficient() {
    let mut setup = Setup::msd(1.0, 250_000, 25.0);
    setup.bath = BathKind::Maxwellian;
    let run = setup.run();
    let e = &run.outcome.d_star;
    let exact = CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES;
    println!(
        "alpha = 1, Maxwellian bath: D* = {:.5} +- {:.5} ({:.2}%), exact {exact}: deviation {:+.2}%",
        e.value,
        e.std_error.expect("10 replicas"),
        100.0 * e.std_error.expect("10 replicas") / e.value,
        100.0 * (e.value / exact - 1.0)
    );
    assert!(
        e.std_error.expect("10 replicas") / e.value < 0.0035,
        "error must be well below 1%"
    );
    // Band: 4 standard errors between 10 replicas (P(|t_9| > 4) = 3e-3) plus the rounding of
    // the tabulated constant (last digit).
    let band = K_SIGMA * e.std_error.expect("10 replicas") + 5e-4;
    assert!(
        (e.value - exact).abs() <= band,
        "D* {} vs exact {exact} (band {band})",
        e.value
    );
    // And clearly not the first Sonine value 1 (> 4 standard errors away).
    assert!(e.value - 1.0 > 4.0 * e.std_error.expect("10 replicas"));
    // Elastic Maxwellian: the tagged particles stay at T(0) and collide at nu0 (E 35), i.e.
    // 2 tau times each (1.25e7 collisions: Poisson error ~0.03%).
    assert!((run.final_temperature_ratio - 1.0).abs() < 0.005);
    assert!((run.final_tagged_collisions / (2.0 * run.final_tau) - 1.0).abs() < 0.002);
}

/// Replicas of the trend runs: 20 independent particle blocks, so the standard error has a
/// Student t distribution with 19 degrees of freedom.
const REPLICAS: usize = 20;
/// Band in standard errors: P(|t_19| > 4) = 8e-4 per comparison, 3e-3 for the four alphas.
const K_SIGMA: f64 = 4.0;
/// Galerkin terms of the converged theory (as in `tests/converged_theory.rs`).
const TERMS: usize = 10;

/// [`Setup::run`] with [`REPLICAS`] replicas.
fn run_with_replicas(setup: &Setup) -> common::Run {
    common::run_params(Params {
        replicas: REPLICAS,
        ..setup.params()
    })
}

/// D* against the converged theory of the same bath, and the paper's Fig. 1 trend relative to
/// the first Sonine value (E 31): above it near alpha = 1, below it at strong dissipation.
///
/// Band of the first assertion: K_SIGMA = 4 standard errors between 20 replicas (false-failure
/// rate 3e-3 over the four alphas) plus the theory's truncation (spread of the last four
/// Galerkin terms plus the change of the tracer's truncation from 8 to 12 terms). Each alpha:
/// 2.5e5 particles to tau = 25, fitted from tau = 10 (the tagged tail fills in over the first
/// ~10 in tau at strong dissipation, docs/kinetic_theory.md §7); standard error ~0.2-0.3 %, so
/// the band is ~1 %.
///
/// The trend is asserted separately: the deviation from (E 31) at the two ends exceeds 4 of its
/// standard errors (E 31 is exact arithmetic, so the run's error is the only one), with the
/// paper's sign.
#[test]
fn d_star_matches_converged_theory_and_the_papers_trend() {
    let mut sigmas_e31 = Vec::new();
    for alpha in [0.5, 0.7, 0.9, 1.0] {
        let mut setup = Setup::msd(alpha, 250_000, 25.0);
        setup.fit_from_tau = 10.0;
        let run = run_with_replicas(&setup);
        let e = &run.outcome.d_star;
        let se = e.std_error.expect("20 replicas");
        let value = e.value;
        let (theory, step) = common::prescribed_theory(Dim::Three, alpha, 12, TERMS);
        let (theory_8, _) = common::prescribed_theory(Dim::Three, alpha, 8, TERMS);
        let truncation = step + (theory - theory_8).abs();
        let band = K_SIGMA * se + truncation;
        let first_sonine = d_star_first_sonine(alpha, Dim::Three);
        let sigma_e31 = (value - first_sonine) / se;
        println!(
            "alpha {alpha}: D* = {value:.5} +- {se:.5} ({:.2}%); converged theory {theory:.5} \
             (truncation {truncation:.1e}): {:+.2}% = {:+.2} s.e. (band {:.2}%); \
             first Sonine {first_sonine:.5}: {:+.2}% ({sigma_e31:+.1} s.e.); \
             T/T_H = {:.4}, collisions/(2 tau) = {:.4}",
            100.0 * se / value,
            100.0 * (value / theory - 1.0),
            (value - theory) / se,
            100.0 * band / theory,
            100.0 * (value / first_sonine - 1.0),
            run.final_temperature_ratio,
            run.final_tagged_collisions / (2.0 * run.final_tau)
        );
        assert!(se / value < 0.003, "the run must resolve 1 %: s.e. {se}");
        assert!(
            (value - theory).abs() <= band,
            "alpha {alpha}: DSMC {value} +- {se} vs converged theory {theory} (band {band})"
        );
        // The tagged particles relax to the bath: temperature and collision rate of the HCS
        // (first Sonine: within a fraction of a percent).
        assert!((run.final_temperature_ratio - 1.0).abs() < 0.01);
        assert!((run.final_tagged_collisions / (2.0 * run.final_tau) - 1.0).abs() < 0.01);
        sigmas_e31.push(sigma_e31);
    }
    // The paper's finding: the sign of D*(DSMC) - D*(E 31) changes between the ends.
    assert!(
        sigmas_e31[0] < -K_SIGMA,
        "alpha = 0.5 must be significantly below (E 31): {:+.1} s.e.",
        sigmas_e31[0]
    );
    assert!(
        sigmas_e31[3] > K_SIGMA,
        "alpha = 1 must be significantly above (E 31): {:+.1} s.e.",
        sigmas_e31[3]
    );
}

/// MSD and sine methods measure the same D* at alpha = 0.8 (the paper's Fig. 1 squares and
/// circles). The sine decay is the noisier estimator (~1% with 5e5 particles over tau = 50 at
/// L = 50 mean free paths); the check is at 3 combined standard errors.
#[test]
fn msd_and_sine_methods_agree() {
    let msd = Setup::msd(0.8, 250_000, 25.0).run();
    let mut sine_setup = Setup::msd(0.8, 500_000, 50.0);
    sine_setup.method = Method::Sine(SineGeometry {
        length_mfp: 50.0,
        layers: 100,
        amplitude: 0.5,
    });
    sine_setup.every_tau = 0.5;
    sine_setup.seed = 77;
    let sine = sine_setup.run();
    let (a, b) = (&msd.outcome.d_star, &sine.outcome.d_star);
    let combined = (a.std_error.expect("10 replicas").powi(2)
        + b.std_error.expect("10 replicas").powi(2))
    .sqrt();
    println!(
        "alpha 0.8: MSD D* = {:.5} +- {:.5}, sine D* = {:.5} +- {:.5}: difference {:+.2} combined s.e.",
        a.value,
        a.std_error.expect("10 replicas"),
        b.value,
        b.std_error.expect("10 replicas"),
        (b.value - a.value) / combined
    );
    assert!(b.std_error.expect("10 replicas") / b.value < 0.025);
    assert!((a.value - b.value).abs() < 3.0 * combined);
}

/// Disks work too: alpha = 1 Maxwellian bath, against the converged Boltzmann–Lorentz value
/// for disks (a few percent above the first Sonine D0 = 1, as for spheres). Band: 4 standard
/// errors between 10 replicas (P(|t_9| > 4) = 3e-3) plus the theory's truncation.
#[test]
fn disks_elastic_matches_converged_theory_above_first_sonine() {
    let mut setup = Setup::msd(1.0, 100_000, 20.0);
    setup.dim = Dim::Two;
    setup.bath = BathKind::Maxwellian;
    let run = setup.run();
    let e = &run.outcome.d_star;
    let se = e.std_error.expect("10 replicas");
    let (theory, step) = common::prescribed_theory(Dim::Two, 1.0, 12, TERMS);
    let (theory_8, _) = common::prescribed_theory(Dim::Two, 1.0, 8, TERMS);
    let band = K_SIGMA * se + step + (theory - theory_8).abs();
    println!(
        "disks alpha = 1: D* = {:.5} +- {se:.5}; converged theory {theory:.5}: {:+.2} s.e. (band {:.2}%)",
        e.value,
        (e.value - theory) / se,
        100.0 * band / theory
    );
    assert!(
        (e.value - theory).abs() <= band,
        "disks: DSMC {} +- {se} vs converged theory {theory} (band {band})",
        e.value
    );
    assert!(
        e.value > 1.0 + K_SIGMA * se,
        "must be above first Sonine D0 = 1"
    );
    assert!((run.final_tagged_collisions / (2.0 * run.final_tau) - 1.0).abs() < 0.005);
}
