//! The homogeneous cooling state of the MD engine against kinetic theory:
//! Haff's law (E 9) with the Enskog-corrected first-Sonine cooling rate (E 14), continuing
//! through velocity rescales, and the kurtosis a2 against its first-Sonine value c*/2 (E 12).

use glam::{DVec2, DVec3};
use haff_md::observables::VelocityMoments;
use haff_md::{MdParams, NoObserver, Simulation, Stop, Vector};
use haff_theory::{a2, HaffCooling};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Haff's law over 20 collisions per particle at phi = 0.01, alpha = 0.9: the temperature
/// averaged over `trajectories` independent runs stays within 1% of (E 9) with the
/// Enskog-corrected first-Sonine cooling rate, sampled every half collision per particle and
/// through several velocity rescales (a jump at a rescale would show as a step).
///
/// Tolerance 1%: one trajectory's T/T_Haff wanders by ~0.6% (measured spread at the end of
/// the run, N = 1e4); the mean over `trajectories` runs by 0.6%/sqrt(K) ~ 0.2-0.3%; the
/// relaxation from the Maxwellian start to the HCS over the first collisions shifts zeta by at
/// most 3|c*|/32 ~ 0.5% during those few collisions, ~0.3% in T. So 1% is >= 2.5 of those
/// combined.
fn haff_law<V: Vector>(n: usize, trajectories: u64) {
    let alpha = 0.9;
    let phi = 0.01;
    let samples = 40usize;
    let dim = V::DIM;
    let mut ratio_sum = vec![0.0; samples];
    let mut rescales = u64::MAX;
    let mut velocities = Vec::new();
    for seed in 0..trajectories {
        let params = MdParams {
            n_particles: n,
            packing_fraction: phi,
            alpha: 1.0,
            // Rescale whenever T has halved: several rescales inside the run.
            rescale_below: 0.5,
            ..MdParams::default()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1000 + seed);
        let mut sim = Simulation::<V>::new(&params, &mut rng).expect("start state");
        sim.equilibrate(20.0).expect("elastic run");
        sim.set_alpha(alpha).expect("alpha");
        let haff = HaffCooling::new(
            alpha,
            dim,
            sim.number_density(),
            1.0,
            1.0,
            1.0,
            dim.contact_value(phi),
        );
        for (k, sum) in ratio_sum.iter_mut().enumerate() {
            let target = (k as u64 + 1) * n as u64 / 2;
            sim.advance(Stop::at_collisions(target), &mut NoObserver)
                .expect("advance");
            let temperature = sim.temperature();
            // The engine's incremental temperature equals the one from the velocities.
            velocities.clear();
            velocities.extend(sim.velocities_real());
            let direct = VelocityMoments::of(&velocities).temperature();
            assert!(
                (direct / temperature - 1.0).abs() < 1e-9,
                "T tracking {temperature} vs {direct}"
            );
            *sum += temperature / haff.temperature(sim.real_time());
        }
        rescales = rescales.min(sim.event_counts().rescales);
    }
    let mut worst: f64 = 0.0;
    for (k, sum) in ratio_sum.iter().enumerate() {
        let deviation = sum / trajectories as f64 - 1.0;
        worst = worst.max(deviation.abs());
        assert!(
            deviation.abs() < 0.01,
            "d = {}: at {} collisions per particle <T/T_Haff> - 1 = {deviation:.4}",
            dim.as_usize(),
            (k + 1) as f64 / 2.0
        );
    }
    // T falls to ~0.02 (d = 2) / ~0.08 (d = 3) of T(0): several halvings, each a rescale.
    assert!(
        rescales >= 3,
        "only {rescales} rescales: the continuity check did not happen"
    );
    eprintln!(
        "d = {}: worst |<T/T_Haff> - 1| = {worst:.4}, >= {rescales} rescales per run",
        dim.as_usize()
    );
}

/// Disks: N = 2500, 32 runs. At N = 1e4 the square box is 32 mean free paths wide, beyond
/// the shear-mode stability threshold at alpha = 0.9: measured over 20 collisions per particle,
/// the coarse-grained flow energy grows to ~1.7x its ideal-gas level (vortices) and T ends
/// 1.0% +- 0.25% above Haff (6 runs), i.e. the system leaves the HCS that Haff's law
/// describes. At N = 2500 (16 mean free paths) it stays homogeneous and T ends at
/// 1.002 +- 0.004 of Haff.
#[test]
fn haff_law_disks() {
    haff_law::<DVec2>(2500, 32);
}

/// Spheres: N = 1e4 (a box of 6.8 mean free paths: homogeneous throughout), 8 runs.
#[test]
fn haff_law_spheres() {
    haff_law::<DVec3>(10_000, 8);
}
/// a2 in the HCS at alpha = 0.8 against c*/2 within 0.008 (the first-Sonine estimate of a2 is
/// itself only approximate at about that level), with the right sign.
///
/// Statistics: a2 of one snapshot of N velocities has a standard error near 1.3/sqrt(N);
/// snapshots one collision per particle apart are nearly independent, and `runs` x 80
/// snapshots give a standard error near 0.001 (asserted below 0.003), so the 0.008 band is
/// several standard errors wide and the sign (|a2| ~ 0.013-0.022) is resolved at > 5 of them.
fn a2_in_hcs<V: Vector>(n: usize, runs: u64) {
    let alpha = 0.8;
    let dim = V::DIM;
    let mut values = Vec::new();
    let mut velocities = Vec::new();
    for seed in 0..runs {
        let params = MdParams {
            n_particles: n,
            packing_fraction: 0.01,
            alpha: 1.0,
            ..MdParams::default()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(100 + seed);
        let mut sim = Simulation::<V>::new(&params, &mut rng).expect("start state");
        sim.equilibrate(20.0).expect("elastic run");
        sim.set_alpha(alpha).expect("alpha");
        // Relax to the HCS distribution first (a few collisions per particle).
        let relax = 5 * n as u64;
        sim.advance(Stop::at_collisions(relax), &mut NoObserver)
            .expect("relax");
        for k in 1..=80u64 {
            sim.advance(
                Stop::at_collisions(relax + k * n as u64 / 2),
                &mut NoObserver,
            )
            .expect("advance");
            velocities.clear();
            velocities.extend(sim.velocities());
            values.push(VelocityMoments::of(&velocities).a2());
        }
    }
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let var = values.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64;
    let stderr = (var / values.len() as f64).sqrt();
    let theory = a2(alpha, dim);
    eprintln!(
        "d = {}: a2 = {mean:.5} +- {stderr:.5}, first Sonine c*/2 = {theory:.5}",
        dim.as_usize()
    );
    assert!(
        stderr < 0.003,
        "a2 standard error {stderr} too large for the test to mean anything"
    );
    assert!(
        (mean - theory).abs() < 0.008,
        "a2 = {mean} vs c*/2 = {theory}"
    );
    assert!(
        mean < -3.0 * stderr,
        "a2 = {mean} +- {stderr} must be negative at alpha = 0.8"
    );
}

/// Disks: N = 2000 keeps the box at 14 mean free paths, inside the homogeneous regime at
/// alpha = 0.8 (vortices would add flow to the velocities and bias a2).
#[test]
fn a2_disks() {
    a2_in_hcs::<DVec2>(2000, 4);
}

/// Spheres: N = 1e4 (6.8 mean free paths). In a box of only 4 mean free paths (N = 2000) a2
/// comes out at -0.0178 +- 0.0009, a finite-size effect; at N = 1e4 it is -0.0130 +- 0.0006
/// (measured, phi = 0.01, and -0.0137 +- 0.0008 at phi = 0.001) against c*/2 = -0.0126.
#[test]
fn a2_spheres() {
    a2_in_hcs::<DVec3>(10_000, 2);
}
