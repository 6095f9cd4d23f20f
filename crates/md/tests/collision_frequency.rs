//! Dilute elastic gas: the measured collision frequency per particle,
//! `2 C / (N t)`, against the Enskog value `g_e nu0` (docs/physics.md: (E 35) times
//! the contact value), at `phi = 0.01`, for disks and spheres.
//!
//! Tolerance 1%. The statistical error is estimated from 40 consecutive blocks
//! (standard error of the block mean; about 0.1% here) and asserted to be below 0.25%, so the 1%
//! test is not a statistical accident. Finite-N corrections are O(1/N) = 1e-4,
//! the uncertainty of the contact value at phi = 0.01 is O(phi^2) = 1e-4.

use haff_md::{DVec2, DVec3};
use haff_md::{MdParams, NoObserver, Simulation, Stop, Vector, Xoshiro256PlusPlus};
use rand::SeedableRng;

fn collision_frequency<V: Vector>(seed: u64) {
    let dim = V::DIM;
    let phi = 0.01;
    let params = MdParams {
        n_particles: 10_000,
        packing_fraction: phi,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut sim: Simulation<V> = Simulation::new(&params, &mut rng).expect("init");
    sim.equilibrate(10.0).expect("equilibrate");
    let n = sim.n() as f64;
    let density = sim.number_density();
    let expected = dim.contact_value(phi) * haff_theory::nu0(density, 1.0, 1.0, 1.0, dim);
    // Blocks of ~ 2.5 collisions per particle each.
    let block_time = 5.0 / expected;
    let blocks = 40;
    let mut rates = Vec::with_capacity(blocks);
    for b in 1..=blocks {
        let c0 = sim.collisions();
        let reason = sim
            .advance(Stop::at_real_time(block_time * b as f64), &mut NoObserver)
            .expect("advance");
        assert_eq!(reason, haff_md::StopReason::RealTime);
        rates.push(2.0 * (sim.collisions() - c0) as f64 / (n * block_time));
    }
    assert!((sim.real_time() - block_time * blocks as f64).abs() < 1e-9 * sim.real_time());
    let mean = rates.iter().sum::<f64>() / blocks as f64;
    let var = rates.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    let stderr = (var / blocks as f64).sqrt();
    let rel = mean / expected - 1.0;
    eprintln!(
        "d={}: collision frequency {mean:.6} vs Enskog {expected:.6}: rel. deviation {rel:+.5}, \
         rel. standard error {:.5}",
        V::D,
        stderr / expected
    );
    assert!(
        stderr / expected < 2.5e-3,
        "statistical error too large: {}",
        stderr / expected
    );
    assert!(rel.abs() < 0.01, "collision frequency off by {rel}");
    // The temperature stays exactly 1 (elastic).
    assert!((sim.temperature() - 1.0).abs() < 1e-12);
}

#[test]
fn collision_frequency_2d() {
    collision_frequency::<DVec2>(31);
}

#[test]
fn collision_frequency_3d() {
    collision_frequency::<DVec3>(32);
}
