//! Dilute elastic gas: the measured collision frequency per particle, `2 C / (N t)`, against
//! the Enskog value `g_e nu0` (docs/physics.md: (E 35) times the contact value of (E 45)), at
//! `phi = 0.01`, for disks and spheres.
//!
//! # Band
//! `|nu / (g_e nu0) - 1| < K s + SYSTEMATIC`, with `s` the relative standard error of the run's
//! own estimate and `K = 4`.
//!
//! - **Statistics.** `s` comes from `TRAJECTORIES = 24` independent trajectories (own seed,
//!   own start state and elastic equilibration), each giving one frequency over
//!   `COLLISIONS_PER_PARTICLE = 10` collisions per particle: the standard error of their mean,
//!   computed here (`s` ~ 0.1 %). With 23 degrees of freedom, `|t| > 4` has probability
//!   5.6e-4 per comparison (Student t; 6.3e-5 for a Gaussian), ~1.1e-3 for the two comparisons
//!   of this file. `s` itself is asserted below 0.2 %, so the band stays tight (~0.45 %) and a
//!   1 % bias fails (demonstrated by scaling the measured frequency by 1.01 in a test build:
//!   both tests failed).
//! - **Systematics of the theory compared with** (`SYSTEMATIC = 5e-4`, a bound on their sum):
//!   - `nu = g(sigma+) nu0` is exact for an elastic hard-sphere gas in equilibrium (the
//!     velocities at contact are Maxwellian and uncorrelated with the positions, so the
//!     collision rate is `g(sigma+)` times the ideal-gas rate), so the only approximation is
//!     the contact value `g_e`.
//!   - `g_e`: d = 3 Carnahan–Starling, `g = 1 + 5/2 phi + 4.5 phi^2 + ...`, against the exact
//!     virial series `1 + 5/2 phi + 4.59 phi^2 + ...` (from the exact B4 = 18.365 b^3, Nijboer &
//!     van Hove, Phys. Rev. 85, 777 (1952)): 1e-5 at phi = 0.01. d = 2 Henderson, `g = 1 + 1.5625 phi + ...` against the
//!     exact `1 + 1.5640 phi + ...` (the exact disk B3 = `(4/3 - sqrt 3/pi) B2^2`; Henderson,
//!     Mol. Phys. 30, 971 (1975)): 2e-5 at phi = 0.01.
//!   - The velocity distribution: elastic, so `a2 = 0` up to the microcanonical
//!     `a2 = -2/(dN)` of a gas with fixed `sum c^2` (docs/physics.md, "Beyond the paper"); its
//!     effect on the frequency, a factor `1 - a2/16` to first order (van Noije & Ernst,
//!     Granular Matter 1, 57 (1998)), is 1e-5 at N = 1e4.
//!   - Finite N otherwise (the canonical-vs-microcanonical pair correlation, `T` defined with
//!     `dN` rather than `d(N-1)` degrees of freedom): O(1/N) = 1e-4.
//!   - The start: Maxwellian velocities and a few collisions per particle of elastic
//!     equilibration (`EQUILIBRATION`); the contact structure relaxes in a time `sigma / v`,
//!     1/50 of a mean free time at phi = 0.01: no measurable remnant.
//!
//!   The sum, ~1.5e-4, is bounded by 5e-4.

use haff_md::{DVec2, DVec3};
use haff_md::{MdParams, NoObserver, Simulation, Stop, Vector, Xoshiro256PlusPlus};
use rand::SeedableRng;

/// Band in standard errors (see the module docs for the false-failure rate).
const K: f64 = 4.0;
/// Bound on the known systematics of `g_e nu0` at phi = 0.01, N = 1e4 (module docs).
const SYSTEMATIC: f64 = 5e-4;
/// Independent trajectories: the pieces of the standard error.
const TRAJECTORIES: u64 = 24;
/// Measured collisions per particle per trajectory.
const COLLISIONS_PER_PARTICLE: f64 = 10.0;
/// Elastic equilibration per trajectory, in collisions per particle.
const EQUILIBRATION: f64 = 5.0;

fn collision_frequency<V: Vector>(seed: u64) {
    let dim = V::DIM;
    let phi = 0.01;
    let params = MdParams {
        n_particles: 10_000,
        packing_fraction: phi,
        ..MdParams::default()
    };
    let mut rates = Vec::with_capacity(TRAJECTORIES as usize);
    let mut expected = f64::NAN;
    for trajectory in 0..TRAJECTORIES {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed * 1000 + trajectory);
        let mut sim: Simulation<V> = Simulation::new(&params, &mut rng).expect("init");
        sim.equilibrate(EQUILIBRATION).expect("equilibrate");
        let n = sim.n() as f64;
        let density = sim.number_density();
        expected = dim.contact_value(phi) * haff_theory::nu0(density, 1.0, 1.0, 1.0, dim);
        let run_time = COLLISIONS_PER_PARTICLE / expected;
        let reason = sim
            .advance(Stop::at_real_time(run_time), &mut NoObserver)
            .expect("advance");
        assert_eq!(reason, haff_md::StopReason::RealTime);
        assert!((sim.real_time() - run_time).abs() < 1e-9 * run_time);
        rates.push(2.0 * sim.collisions() as f64 / (n * sim.real_time()));
        // The temperature stays exactly 1 (elastic).
        assert!((sim.temperature() - 1.0).abs() < 1e-12);
    }
    let k = rates.len() as f64;
    let mean = rates.iter().sum::<f64>() / k;
    let var = rates.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (k - 1.0);
    let stderr = (var / k).sqrt() / expected;
    let rel = mean / expected - 1.0;
    let band = K * stderr + SYSTEMATIC;
    eprintln!(
        "d={}: collision frequency {mean:.6} vs Enskog {expected:.6}: rel. deviation {rel:+.5} \
         +- {stderr:.5} (s.e., {TRAJECTORIES} trajectories); band {band:.5}",
        V::D,
    );
    assert!(
        stderr < 2e-3,
        "relative standard error {stderr} too large for a tight band"
    );
    assert!(
        rel.abs() < band,
        "collision frequency off by {rel:+.5} = {:.1} standard errors ({stderr:.5}); \
         band {K} s.e. + {SYSTEMATIC}",
        rel / stderr
    );
}

#[test]
fn collision_frequency_2d() {
    collision_frequency::<DVec2>(31);
}

#[test]
fn collision_frequency_3d() {
    collision_frequency::<DVec3>(32);
}
