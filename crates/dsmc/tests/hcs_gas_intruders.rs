//! Intruders in the gas engine (`haff_dsmc::hcs_gas` with [`GasIntruders`]): the tracer limit
//! and the binary mixture against physics that shares no code with the engine.
//!
//! - Equal species in a mixture are the one-species gas bit for bit (same random numbers, same
//!   arithmetic: `ln T`, the real time and every collision and candidate count per replica).
//! - An elastic mixture (`alpha = alpha0 = 1`) of unequal masses and sizes stays in
//!   equipartition: `T0/T_gas` within 4 standard errors (between replicas) of 1; its
//!   temperature is conserved to round-off (`|ln T| < 1e-10`: energy bookkeeping with masses)
//!   and its mass-weighted centre of mass stays at round-off (< 1e-12 thermal speeds: momentum).
//! - Tracer intruders against the converged Boltzmann–Lorentz theory with the gas's HCS
//!   (`GasModel::SonineHcs`, docs/kinetic_theory.md §8.7) at `mu = 1/16` and 16 and at unequal
//!   restitution: `D0*` and `T0/T` within 4 standard errors (Student t, 19 degrees of freedom:
//!   a false failure ~8e-4 per assertion) plus the theory's allowance: the spread of its last
//!   terms and the size of the gas's shape correction beyond first Sonine (the change from the
//!   first-Sonine gas to the Sonine HCS gas, standing for the omitted higher cumulants, as in
//!   `hcs_gas.rs`). The fit starts after six relaxation times of the intruder's velocity
//!   (first Sonine, `1/(2 (nu_D - zeta/2))` each, `haff theory --intruder`).

use haff_dsmc::hcs_gas::{Coupling, GasIntruders, HcsParams, HcsSimulation, DEFAULT_RESCALE_DROP};
use haff_dsmc::sim::TaggedSpecies;
use haff_dsmc::{DsmcError, Method};
use haff_theory::intruder::{converged, d0_reference, GasModel};
use haff_theory::{Dim, Intruder};

const REPLICAS: usize = 20;

fn params(dim: Dim, alpha: f64, n: usize, tau_end: f64, fit_from: f64) -> HcsParams {
    let k = (tau_end / 0.5).round() as usize;
    HcsParams {
        dim,
        alpha,
        method: Method::Msd,
        n_particles: n,
        replicas: REPLICAS,
        sample_taus: (0..=k).map(|i| i as f64 * tau_end / k as f64).collect(),
        fit_from_tau: fit_from,
        seed: 2207,
        stream: 5,
        rescale_drop: DEFAULT_RESCALE_DROP,
        speed_histogram: None,
        intruders: None,
        rotation: None,
    }
}

/// What the tests read from a run.
struct Run {
    d_star: haff_dsmc::Estimate,
    collisions: u64,
    candidates: u64,
    ln_t_rep: Vec<Vec<f64>>,
    time_rep: Vec<Vec<f64>>,
    ln_t: Vec<f64>,
    max_com: f64,
    /// `T0/T_gas` per replica averaged over the fit window.
    gamma_rep: Vec<f64>,
}

fn run(p: HcsParams) -> Run {
    let fit_from = p.fit_from_tau;
    let r = p.replicas;
    let sim = HcsSimulation::new(p).expect("valid parameters");
    let (mut ln_t_rep, mut time_rep, mut ln_t) = (vec![], vec![], vec![]);
    let (mut max_com, mut gamma_sum, mut counted) = (0.0f64, vec![0.0; r], 0usize);
    let out = sim
        .run(|s, e| {
            ln_t_rep.push(e.ln_temperature_replicas.to_vec());
            time_rep.push(e.time_replicas.to_vec());
            ln_t.push(s.ln_temperature_bath);
            max_com = max_com.max(e.max_com_speed);
            if s.tau >= fit_from && !e.species_temperature_ratio_replicas.is_empty() {
                for (g, x) in gamma_sum
                    .iter_mut()
                    .zip(e.species_temperature_ratio_replicas)
                {
                    *g += x;
                }
                counted += 1;
            }
            Ok::<(), DsmcError>(())
        })
        .expect("run");
    Run {
        d_star: out.outcome.d_star,
        collisions: out.outcome.collisions,
        candidates: out.candidates,
        ln_t_rep,
        time_rep,
        ln_t,
        max_com,
        gamma_rep: gamma_sum
            .into_iter()
            .map(|g| g / counted.max(1) as f64)
            .collect(),
    }
}

fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

fn species(mass_ratio: f64, size_ratio: f64, alpha0: f64) -> TaggedSpecies {
    TaggedSpecies {
        mass_ratio,
        size_ratio,
        alpha0,
    }
}

#[test]
fn equal_species_in_a_mixture_are_the_one_species_gas_bit_for_bit() {
    for dim in [Dim::Two, Dim::Three] {
        let base = params(dim, 0.8, 8000, 6.0, 2.0);
        let one = run(base.clone());
        let mixed = run(HcsParams {
            intruders: Some(GasIntruders {
                species: species(1.0, 1.0, 0.8),
                coupling: Coupling::Mixture { fraction: 0.3 },
            }),
            ..base
        });
        assert_eq!(one.collisions, mixed.collisions);
        assert_eq!(one.candidates, mixed.candidates);
        assert_eq!(one.ln_t_rep, mixed.ln_t_rep, "ln T per replica and sample");
        assert_eq!(
            one.time_rep, mixed.time_rep,
            "real time per replica and sample"
        );
    }
}

#[test]
fn an_elastic_mixture_of_unequal_particles_stays_in_equipartition() {
    for (dim, coupling) in [
        (Dim::Two, Coupling::Mixture { fraction: 0.3 }),
        (Dim::Three, Coupling::Mixture { fraction: 0.5 }),
        (Dim::Three, Coupling::Tracer { count: 40_000 }),
    ] {
        let r = run(HcsParams {
            intruders: Some(GasIntruders {
                species: species(4.0, 2.0, 1.0),
                coupling,
            }),
            ..params(dim, 1.0, 40_000, 12.0, 4.0)
        });
        let (gamma, se) = mean_se(&r.gamma_rep);
        println!(
            "d = {}, {coupling:?}: T0/T_gas = {gamma:.5} +- {se:.5}",
            u32::from(dim)
        );
        assert!(se < 0.01, "the run must resolve 1 %: s.e. {se}");
        assert!(
            (gamma - 1.0).abs() < 4.0 * se,
            "{coupling:?}: T0/T = {gamma} +- {se}, not 1"
        );
        let worst = r.ln_t.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(worst < 1e-10, "elastic: |ln T| reached {worst}");
        assert!(r.max_com < 1e-12, "centre-of-mass speed {}", r.max_com);
    }
}

/// Six first-Sonine relaxation times of the intruder's velocity, in tau.
fn settling_tau(i: &Intruder, dim: Dim) -> f64 {
    use haff_theory::intruder::{collision_frequency, gas_cooling_rate, temperature_ratio};
    let gamma = temperature_ratio(i, dim).unwrap();
    let rate = collision_frequency(i, gamma, dim) - 0.5 * gas_cooling_rate(i.alpha, dim);
    6.0 / (2.0 * rate)
}

#[test]
fn tracer_intruders_match_the_converged_theory_with_the_gas_hcs() {
    // (dim, M, omega, alpha, alpha0, gas particles, intruders)
    for &(dim, m, omega, alpha, alpha0, n_gas, n0) in &[
        (Dim::Three, 1.0 / 16.0, 1.0, 0.7, 0.7, 100_000, 200_000),
        (Dim::Three, 16.0, 2.0, 0.9, 0.9, 100_000, 200_000),
        (Dim::Two, 4.0, 2.0, 0.7, 0.5, 100_000, 200_000),
    ] {
        let intruder = Intruder::new(m, omega, alpha, alpha0).unwrap();
        let fit_from = settling_tau(&intruder, dim).max(10.0).ceil();
        let r = run(HcsParams {
            intruders: Some(GasIntruders {
                species: species(m, omega, alpha0),
                coupling: Coupling::Tracer { count: n0 },
            }),
            ..params(dim, alpha, n_gas, 4.0 * fit_from, fit_from)
        });
        let hcs = converged(&intruder, dim, GasModel::SonineHcs, 10, 10, None).unwrap();
        let first = converged(&intruder, dim, GasModel::FirstSonine, 10, 10, None).unwrap();
        let to_star = 0.5 * dim.as_f64() / d0_reference(&intruder, dim);
        let (d0, se) = (
            r.d_star.value * to_star,
            r.d_star.std_error.unwrap() * to_star,
        );
        let allowance = hcs.spread_last_terms + (hcs.d0_star - first.d0_star).abs();
        let (gamma, gamma_se) = mean_se(&r.gamma_rep);
        let gamma_allowance = (hcs.temperature_ratio - first.temperature_ratio).abs();
        println!(
            "d = {}, M = {m}, omega = {omega}, alpha = {alpha}, alpha0 = {alpha0} (fit from tau \
             {fit_from}): D0* = {d0:.5} +- {se:.5} vs {:.5} (allowance {allowance:.1e}, {:+.2} \
             se); T0/T = {gamma:.5} +- {gamma_se:.5} vs {:.5} (allowance {gamma_allowance:.1e})",
            u32::from(dim),
            hcs.d0_star,
            (d0 - hcs.d0_star) / se,
            hcs.temperature_ratio
        );
        assert!(se / d0 < 0.004, "the run must resolve 1 %: s.e. {se}");
        assert!(
            (d0 - hcs.d0_star).abs() <= 4.0 * se + allowance,
            "D0* {d0} +- {se} vs {}",
            hcs.d0_star
        );
        assert!(
            (gamma - hcs.temperature_ratio).abs() <= 4.0 * gamma_se + gamma_allowance,
            "T0/T {gamma} +- {gamma_se} vs {}",
            hcs.temperature_ratio
        );
    }
}

#[test]
fn bad_intruder_input_is_refused_naming_the_key() {
    let base = params(Dim::Three, 0.8, 4000, 4.0, 1.0);
    let with = |coupling: Coupling| HcsParams {
        intruders: Some(GasIntruders {
            species: species(2.0, 1.0, 0.8),
            coupling,
        }),
        ..base.clone()
    };
    for (p, key) in [
        (
            with(Coupling::Mixture { fraction: 1.0 }),
            "intruder.fraction",
        ),
        (
            with(Coupling::Mixture { fraction: 1e-6 }),
            "intruder.fraction",
        ),
        (with(Coupling::Tracer { count: 5 }), "intruder.count"),
    ] {
        match HcsSimulation::check(&p) {
            Err(DsmcError::InvalidParameter { name, .. }) => assert_eq!(name, key),
            other => panic!("{key}: expected an error naming it, got {other:?}"),
        }
    }
    let mass = HcsParams {
        intruders: Some(GasIntruders {
            species: species(1e9, 1.0, 0.8),
            coupling: Coupling::Tracer { count: 100 },
        }),
        ..base
    };
    match HcsSimulation::check(&mass) {
        Err(DsmcError::InvalidParameter { name, .. }) => assert_eq!(name, "mass_ratio"),
        other => panic!("expected mass_ratio refused, got {other:?}"),
    }
}
