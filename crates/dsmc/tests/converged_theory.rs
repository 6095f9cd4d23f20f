//! Both DSMC solvers against the converged kinetic theory of the equation each one solves
//! (docs/kinetic_theory.md §2 and §7): the numerical Galerkin solution of the linearised
//! Boltzmann–Lorentz equation for D*, which shares no code with the DSMC.
//!
//! - Prescribed first-Sonine bath (`haff_dsmc::Simulation`): the bath is (E 11) clipped at zero,
//!   the tagged particles relax to their own stationary distribution in it (hotter than the bath
//!   at strong dissipation) and the bath cools by Haff's law with (E 14). The theory solves that
//!   same equation (`TracerState::Stationary`, `CoolingRate::FirstSonine`, the clipped bath).
//! - Simulated HCS bath (`haff_dsmc::hcs_gas`): the theory is solved for the bath the run
//!   measured (Sonine shape with its `a2`, `a3`, its cooling rate) with the tracer like the bath.
//!
//! Band: 4 standard errors between 20 independent replicas (Student t with 19 degrees of
//! freedom: a false failure with probability 8e-4 per assertion) plus the theory's truncation,
//! estimated by the spread of the last four terms of the Galerkin sequence (at the alphas tested
//! here the steps shrink by 0.05-0.3 per K, docs/kinetic_theory.md §7, so that spread bounds the
//! rest of the series) and, for the prescribed bath, by the change of the tracer's truncation
//! from 8 to 12 terms; for the measured bath also the effect of the error of its
//! `a2`, `a3` on the theory (derived below). Runs to tau = 30, fitted from tau = 10: at strong
//! dissipation the tagged particles' high-speed tail fills in over the first ~10 in tau
//! (docs/kinetic_theory.md §7; README). 8e5 particles per case: the standard errors are
//! ~0.12-0.19 %, so the band is ~0.5-0.8 %: a 1 % bias in either the DSMC or the theory fails
//! every comparison (`scripts/planted_bias`; with 3e5 particles the errors were 0.2-0.3 %, the
//! bands up to 1.2 %, and a planted 1 % bias passed three of the five comparisons).

mod common;

use common::Setup;
use haff_dsmc::hcs_gas::{HcsParams, HcsSimulation, DEFAULT_RESCALE_DROP};
use haff_dsmc::{DsmcError, Method, Params, Simulation};
use haff_theory::lorentz::CoolingRate;
use haff_theory::{Dim, IsotropicDistribution, LorentzProblem};

const TERMS: usize = 10;
const REPLICAS: usize = 20;
const K_SIGMA: f64 = 4.0;

fn prescribed_run(dim: Dim, alpha: f64, n: usize) -> haff_dsmc::Estimate {
    let mut setup = Setup::msd(alpha, n, 30.0);
    setup.dim = dim;
    setup.fit_from_tau = 10.0;
    setup.seed = 1010;
    let params = Params {
        replicas: REPLICAS,
        ..setup.params()
    };
    let sim = Simulation::new(params).expect("valid parameters");
    sim.run(|_| Ok::<(), DsmcError>(())).expect("run").d_star
}

#[test]
fn prescribed_bath_dsmc_matches_the_converged_theory_of_its_equation() {
    for (dim, alpha) in [(Dim::Three, 0.3), (Dim::Three, 0.8), (Dim::Two, 0.5)] {
        let (theory, step) = common::prescribed_theory(dim, alpha, 12, TERMS);
        let (theory_8, _) = common::prescribed_theory(dim, alpha, 8, TERMS);
        let truncation = step + (theory - theory_8).abs();
        let e = prescribed_run(dim, alpha, 800_000);
        let se = e.std_error.expect("20 replicas");
        let band = K_SIGMA * se + truncation;
        println!(
            "d = {}, alpha = {alpha}: DSMC D* = {:.5} +- {se:.5}; converged theory {theory:.5} \
             (truncation {truncation:.1e}); deviation {:+.2} s.e.",
            u32::from(dim),
            e.value,
            (e.value - theory) / se
        );
        assert!(se / e.value < 0.003, "the run must resolve 1 %: s.e. {se}");
        assert!(
            (e.value - theory).abs() <= band,
            "d = {}, alpha = {alpha}: DSMC {} +- {se} vs theory {theory} (band {band})",
            u32::from(dim),
            e.value
        );
    }
}

#[test]
fn hcs_bath_dsmc_matches_the_converged_theory_of_its_measured_bath() {
    for (dim, alpha) in [(Dim::Three, 0.2), (Dim::Two, 0.6)] {
        let params = HcsParams {
            dim,
            alpha,
            method: Method::Msd,
            n_particles: 800_000,
            replicas: REPLICAS,
            sample_taus: (0..=120).map(|i| i as f64 * 0.25).collect(),
            fit_from_tau: 10.0,
            seed: 1011,
            stream: 0,
            rescale_drop: DEFAULT_RESCALE_DROP,
            speed_histogram: None,
            intruders: None,
            rotation: None,
        };
        let out = HcsSimulation::new(params)
            .expect("valid parameters")
            .run(|_, _| Ok::<(), DsmcError>(()))
            .expect("run");
        let d = &out.outcome.d_star;
        let se = d.std_error.expect("20 gases");
        let solve = |a2v: f64, a3v: f64| -> (f64, f64) {
            let bath = IsotropicDistribution::sonine(dim, &[a2v, a3v]).expect("bath");
            let mut problem = LorentzProblem::converged(dim, alpha, bath);
            problem.cooling_rate = CoolingRate::Value(out.cooling_rate.value);
            let seq = problem.d_star_sequence(TERMS).expect("converged solve");
            (seq[TERMS - 1], common::spread_last_terms(&seq))
        };
        let (a2v, a3v) = (out.a2.value, out.a3.value);
        let (theory, step) = solve(a2v, a3v);
        // The measured shape's own error moves the theory by |dD*/da2| s(a2) + |dD*/da3| s(a3)
        // (finite differences over 4 standard errors of each, divided back).
        let (sa2, sa3) = (
            out.a2.std_error.expect("20 gases"),
            out.a3.std_error.expect("20 gases"),
        );
        let shape_error = ((solve(a2v + 4.0 * sa2, a3v).0 - theory).abs()
            + (solve(a2v, a3v + 4.0 * sa3).0 - theory).abs())
            / 4.0;
        let band = K_SIGMA * (se * se + shape_error * shape_error).sqrt() + step;
        println!(
            "d = {}, alpha = {alpha}: gas DSMC D* = {:.5} +- {se:.5} (a2 {a2v:.5}, a3 {a3v:.5}, \
             zeta* {:.5}); converged theory of that bath {theory:.5} (shape error {shape_error:.1e}, \
             step {step:.1e}); deviation {:+.2} s.e.",
            u32::from(dim),
            d.value,
            out.cooling_rate.value,
            (d.value - theory) / se
        );
        assert!(se / d.value < 0.003, "the run must resolve 1 %: s.e. {se}");
        assert!(
            (d.value - theory).abs() <= band,
            "d = {}, alpha = {alpha}: gas DSMC {} +- {se} vs theory {theory} (band {band})",
            u32::from(dim),
            d.value
        );
    }
}
