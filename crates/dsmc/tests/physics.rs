//! Physics of the DSMC solver against the kinetic theory (Brey et al. 2000, Sec. III).
//!
//! Every tolerance is derived from the statistics plus a stated systematic: the standard error
//! of `D*` comes from the independent replicas (particle blocks) of a run (20 for the
//! comparisons with theory, 10 for the comparisons of two runs), those of the tagged
//! temperature and collision count from the spread of the `N` i.i.d. tagged particles at the
//! last sample; bands are `K_SIGMA = 4` of them (false-failure rates stated per test) plus the
//! truncation of the theory compared with. The runs compared with theory are sized so that the
//! band on `D*` is ~0.7 %: a 1 % bias in `D*` fails them (`scripts/planted_bias`). The
//! numbers measured are printed (`--nocapture`).

mod common;

use common::Setup;
use haff_dsmc::{BathKind, Method, Params, SineGeometry};
use haff_theory::{d_star_first_sonine, Dim, CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES};

/// Elastic spheres in a Maxwellian bath: the DSMC solves the Boltzmann–Lorentz equation exactly,
/// so D*/D0 is the exact Boltzmann value (converged Chapman–Enskog, 1.019), not the first Sonine
/// value 1: the alpha = 1 end of the paper's trend (`d_star_matches_converged_theory_and_the_papers_trend`).
/// 5e5 particles in 20 replicas to tau = 25 (2.5e7 collisions) give a standard error of ~0.16%,
/// a band of ~0.7%: a 1% bias in D* fails it.
#[test]
fn elastic_maxwellian_bath_gives_the_exact_boltzmann_coefficient() {
    let mut setup = Setup::msd(1.0, 500_000, 25.0);
    setup.bath = BathKind::Maxwellian;
    let run = run_with_replicas(&setup);
    let e = &run.outcome.d_star;
    let exact = CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES;
    println!(
        "alpha = 1, Maxwellian bath: D* = {:.5} +- {:.5} ({:.2}%), exact {exact}: deviation {:+.2}%",
        e.value,
        e.std_error.expect("20 replicas"),
        100.0 * e.std_error.expect("20 replicas") / e.value,
        100.0 * (e.value / exact - 1.0)
    );
    assert!(
        e.std_error.expect("20 replicas") / e.value < 0.002,
        "error must be well below 1%"
    );
    // Band: 4 standard errors between 20 replicas (P(|t_19| > 4) = 8e-4) plus the rounding of
    // the tabulated constant (last digit).
    let band = K_SIGMA * e.std_error.expect("20 replicas") + 5e-4;
    assert!(
        (e.value - exact).abs() <= band,
        "D* {} vs exact {exact} (band {band})",
        e.value
    );
    // And clearly not the first Sonine value 1 (> 4 standard errors away): the paper's finding
    // that the DSMC lies above (E 31) at alpha = 1.
    assert!(e.value - 1.0 > 4.0 * e.std_error.expect("20 replicas"));
    // Elastic Maxwellian: the tagged particles stay Maxwellian at T(0) and collide at nu0
    // (E 35), i.e. 2 tau times each; both exact, so the bands are K_SIGMA standard errors of the
    // last sample alone (means over the N = 2.5e5 i.i.d. tagged particles: normal, a false
    // failure with probability 6e-5 each).
    check_tagged_particles(&run, 1.0, 0.0, 1.0, 0.0);
}

/// The tagged particles' temperature and collision count at the last sample (tau ~ 25) against
/// the stationary tagged state `(t_s, rate_s)` of the converged theory
/// ([`common::stationary_tracer`]), within K_SIGMA standard errors of the last sample (means over
/// `N` i.i.d. particles, [`haff_dsmc::Sample`]) plus the systematics:
///
/// - `T/T_H` against `t_s`: the theory's truncation `trunc_t` (`t_s` with 12 against 8 tracer
///   Sonine terms); the tagged particles start bath-shaped and relax over a few units of tau
///   (`extremes.rs`), gone by tau = 25 (e^-10).
/// - collisions per particle over `2 tau R` (`R` the bath-shaped rate,
///   `Simulation::expected_tagged_collisions_per_particle`) against `rate_s = R_s/R`: the count
///   integrates the rate from tau = 0, where the tagged particles are bath-shaped (rate `R`), so
///   it lies between `R` and `R_s`: systematic `|rate_s - 1|` plus the truncation `trunc_rate`.
fn check_tagged_particles(run: &common::Run, t_s: f64, trunc_t: f64, rate_s: f64, trunc_rate: f64) {
    let ratio = run.final_temperature_ratio;
    let se_t = run.final_temperature_ratio_std_error;
    let band_t = K_SIGMA * se_t + trunc_t;
    let rate = run.final_tagged_collisions / run.expected_bath_collisions;
    let se_rate = run.final_tagged_collisions_std_error / run.expected_bath_collisions;
    let band_rate = K_SIGMA * se_rate + (rate_s - 1.0).abs() + trunc_rate;
    println!(
        "  T/T_H = {ratio:.5} +- {se_t:.5} vs stationary theory {t_s:.5} (band {band_t:.5}); \
         collisions/(2 tau R) = {rate:.5} +- {se_rate:.5} vs {rate_s:.5} (band {band_rate:.5})"
    );
    assert!(se_t > 0.0 && se_rate > 0.0, "standard errors missing");
    assert!(
        (ratio - t_s).abs() <= band_t,
        "T/T_H = {ratio} +- {se_t} vs {t_s} (band {band_t})"
    );
    assert!(
        (rate - rate_s).abs() <= band_rate,
        "collisions/(2 tau R) = {rate} +- {se_rate} vs {rate_s} (band {band_rate})"
    );
}

/// Replicas of the trend runs: 20 independent particle blocks, so the standard error has a
/// Student t distribution with 19 degrees of freedom.
const REPLICAS: usize = 20;
/// Band in standard errors: P(|t_19| > 4) = 8e-4 per comparison, 2.4e-3 for the three alphas.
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
/// rate 2.4e-3 over the three alphas) plus the theory's truncation (spread of the last four
/// Galerkin terms plus the change of the tracer's truncation from 8 to 12 terms). Each alpha:
/// 5e5 particles to tau = 25, fitted from tau = 10 (the tagged tail fills in over the first
/// ~10 in tau at strong dissipation, docs/kinetic_theory.md §7); standard error ~0.15-0.18 %,
/// so the band is ~0.7 %: a 1 % bias in D* fails it (with 2.5e5 particles the band was ~1 %
/// and a planted 1 % bias passed at some alphas).
///
/// The trend is asserted separately: the deviation from (E 31) at alpha = 0.5 is below -4 of
/// its standard errors (E 31 is exact arithmetic, so the run's error is the only one), the
/// paper's sign; the other end, alpha = 1 above (E 31), is asserted by
/// `elastic_maxwellian_bath_gives_the_exact_boltzmann_coefficient` (at alpha = 1 the
/// first-Sonine bath is the Maxwellian).
#[test]
fn d_star_matches_converged_theory_and_the_papers_trend() {
    let mut sigmas_e31 = Vec::new();
    for alpha in [0.5, 0.7, 0.9] {
        let mut setup = Setup::msd(alpha, 500_000, 25.0);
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
        assert!(se / value < 0.002, "the run must resolve 1 %: s.e. {se}");
        assert!(
            (value - theory).abs() <= band,
            "alpha {alpha}: DSMC {value} +- {se} vs converged theory {theory} (band {band})"
        );
        // The tagged particles relax to their stationary state in the bath: its temperature
        // and collision rate from the converged theory (`check_tagged_particles`).
        let (t_s, rate_s) = common::stationary_tracer(Dim::Three, alpha, 12);
        let (t_s8, rate_s8) = common::stationary_tracer(Dim::Three, alpha, 8);
        check_tagged_particles(
            &run,
            t_s,
            (t_s - t_s8).abs(),
            rate_s,
            (rate_s - rate_s8).abs(),
        );
        sigmas_e31.push(sigma_e31);
    }
    // The paper's finding: strong dissipation lies below (E 31) (alpha = 1 lies above it: the
    // elastic test).
    assert!(
        sigmas_e31[0] < -K_SIGMA,
        "alpha = 0.5 must be significantly below (E 31): {:+.1} s.e.",
        sigmas_e31[0]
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
/// errors between 20 replicas (P(|t_19| > 4) = 8e-4) plus the theory's truncation. 4e5 disks to
/// tau = 20: standard error ~0.16 %, band ~0.7 % (a 1 % bias fails it; with 1e5 disks the band
/// was 1.2 %).
#[test]
fn disks_elastic_matches_converged_theory_above_first_sonine() {
    let mut setup = Setup::msd(1.0, 400_000, 20.0);
    setup.dim = Dim::Two;
    setup.bath = BathKind::Maxwellian;
    let run = run_with_replicas(&setup);
    let e = &run.outcome.d_star;
    let se = e.std_error.expect("20 replicas");
    assert!(se / e.value < 0.002, "the run must resolve 1 %: s.e. {se}");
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
    // Elastic Maxwellian: T/T_H = 1 and 2 tau collisions per particle, exactly.
    check_tagged_particles(&run, 1.0, 0.0, 1.0, 0.0);
}
