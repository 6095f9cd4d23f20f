//! Haff's law fit and departure flag on synthetic cooling curves with a known answer.
//!
//! Exact Haff curves (E 9) with the first-Sonine, Enskog-corrected cooling rate (E 14), times
//! noise that is a random walk in ln T (as the fluctuations of a finite MD system accumulate),
//! independent between trajectories: zeta* must be recovered within 3 of its standard errors and
//! no departure flagged. The same curves with a late, growing deviation (the slowing down of the
//! cooling at the onset of clustering) must be flagged, late.

mod common;

use haff_analysis::haff::{self, Cooling, HaffSetup};
use haff_analysis::plateau::block_bounds;
use haff_theory::{nu0, zeta_star, Dim, HaffCooling};

const ALPHA: f64 = 0.8;
const N: f64 = 6.366e-4;
const G_E: f64 = 1.00078;

struct Synthetic {
    time: Vec<f64>,
    tau: Vec<f64>,
    t_nu0: Vec<f64>,
    /// ln T per trajectory and sample.
    temps: Vec<Vec<f64>>,
}

fn synthetic(
    members: usize,
    step_noise: f64,
    departure_from_tau: Option<f64>,
    seed: u64,
) -> Synthetic {
    let haff = HaffCooling::new(ALPHA, Dim::Two, N, 1.0, 1.0, 1.0, G_E);
    let tau_end = 20.0;
    let samples = 400;
    let tau: Vec<f64> = (0..=samples)
        .map(|i| tau_end * i as f64 / samples as f64)
        .collect();
    let time: Vec<f64> = tau.iter().map(|&t| haff.time(t)).collect();
    let nu = nu0(N, 1.0, 1.0, 1.0, Dim::Two);
    let t_nu0 = time.iter().map(|t| t * nu).collect();
    let mut rng = common::rng(seed);
    let temps = (0..members)
        .map(|_| {
            let mut walk = 0.0;
            time.iter()
                .zip(&tau)
                .enumerate()
                .map(|(i, (&t, &ta))| {
                    if i > 0 {
                        walk += step_noise * common::gauss(&mut rng);
                    }
                    let late = match departure_from_tau {
                        Some(tc) if ta > tc => 1.0 + 0.1 * ((ta - tc) / (tau_end - tc)).powi(2),
                        _ => 1.0,
                    };
                    haff.temperature(t).ln() + walk + late.ln()
                })
                .collect()
        })
        .collect();
    Synthetic {
        time,
        tau,
        t_nu0,
        temps,
    }
}

fn run(s: &Synthetic) -> haff::HaffReport {
    let members: Vec<Cooling> = s
        .temps
        .iter()
        .map(|t| Cooling {
            time: &s.time,
            ln_temperature: t,
        })
        .collect();
    let bounds = block_bounds(&s.tau, 20);
    haff::analyse(
        &members,
        &HaffSetup {
            alpha: ALPHA,
            dim: Dim::Two,
            number_density: N,
            contact_value: G_E,
            sigmas: 3.0,
            zeta_star: haff_theory::zeta_star(ALPHA, Dim::Two),
        },
        &bounds,
        &s.t_nu0,
        &s.tau,
        s.tau.len() - 1,
        50,
    )
    .expect("Haff analysis")
}

#[test]
fn haff_curve_with_noise_gives_zeta_star_within_error() {
    let theory = zeta_star(ALPHA, Dim::Two);
    for seed in 0..5 {
        let r = run(&synthetic(20, 0.002, None, seed));
        eprintln!(
            "seed {seed}: zeta* = {:.5} +- {:.5} (theory {theory:.5}), max dev {:.4}, departs {:?}",
            r.zeta_star,
            r.zeta_star_std_error.unwrap(),
            r.max_deviation_from_theory,
            r.departs
        );
        let se = r
            .zeta_star_std_error
            .expect("20 trajectories: a standard error");
        assert!(
            (r.zeta_star - theory).abs() < 3.0 * se,
            "seed {seed}: {r:?}"
        );
        assert!(se < 0.01 * theory, "seed {seed}: error {se}");
        assert!((r.zeta_star_theory - theory).abs() < 1e-15);
        assert_eq!(
            r.departs,
            Some(false),
            "seed {seed}: false departure: {:?}",
            r.blocks
        );
        // The mean of 20 walks of 400 steps of 0.002: about 0.04/sqrt(20) = 0.009 at the end.
        assert!(
            r.max_deviation_from_theory < 0.05,
            "seed {seed}: {}",
            r.max_deviation_from_theory
        );
    }
    // Noise-free: exact.
    let r = run(&synthetic(3, 0.0, None, 0));
    assert!(
        (r.zeta_star - theory).abs() < 1e-9 * theory,
        "{}",
        r.zeta_star
    );
    assert!(r.max_deviation_from_theory < 1e-9);
}

#[test]
fn late_departure_is_flagged_late() {
    for seed in 0..5 {
        let r = run(&synthetic(20, 0.002, Some(15.0), 100 + seed));
        eprintln!(
            "seed {seed}: departs {:?} from tau = {:?}, zeta* = {:.5}",
            r.departs, r.departure_tau, r.zeta_star
        );
        assert_eq!(
            r.departs,
            Some(true),
            "seed {seed}: departure not flagged: {:?}",
            r.blocks
        );
        let from = r.departure_tau.expect("departure tau");
        assert!(
            (14.0..20.0).contains(&from),
            "seed {seed}: departure flagged at tau = {from}"
        );
        // The fit stops at the departure, so zeta* is still that of Haff's law.
        let theory = zeta_star(ALPHA, Dim::Two);
        assert!(
            (r.zeta_star - theory).abs() < 3.0 * r.zeta_star_std_error.unwrap(),
            "seed {seed}: {}",
            r.zeta_star
        );
        // Samples are 0.05 apart in tau: the fit ends at the departure's first sample.
        assert!(
            r.fit_samples as f64 <= from / 0.05 + 1.5,
            "seed {seed}: fit over {} samples",
            r.fit_samples
        );
    }
}
