//! The homogeneous cooling state of the MD engine against kinetic theory:
//! Haff's law (E 9) with the Enskog-corrected first-Sonine cooling rate (E 14), continuing
//! through velocity rescales, and the kurtosis a2 against the HCS cumulant theory (E 12, KT §5.3).

use glam::{DVec2, DVec3};
use haff_md::observables::VelocityMoments;
use haff_md::{MdParams, NoObserver, Simulation, Stop, Vector};
use haff_theory::{a2, hcs_cumulants, CumulantApproximation, HaffCooling};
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

/// a2 in the HCS at alpha = 0.8 against the HCS cumulant theory.
///
/// # Band
/// `lo - K s < a2 < hi + K s` with `K = 4` and `s` the standard error of the run's own mean:
///
/// - **Theory and its systematic.** `[lo, hi]` is the range of a2 over the four approximations
///   of the HCS moment equations that `crates/theory` computes (`hcs_cumulants`,
///   docs/kinetic_theory.md §5.3): van Noije–Ernst `a2 = c*/2` (E 12) (Granular Matter 1, 57
///   (1998)), a2 alone nonlinear (Brilliantov & Pöschel, Phys. Rev. E 61, 2809 (2000)), and a2
///   with a3 linearised and nonlinear (Brilliantov & Pöschel, Europhys. Lett. 74, 424 (2006);
///   Santos & Montanero, Granular Matter 11, 157 (2009)). At alpha = 0.8 these are -0.0126 to
///   -0.0141 (d = 3) and -0.0219 to -0.0255 (d = 2): including a3 moves a2 by 12 % (d = 3) and
///   16 % (d = 2) of itself, and the truncation error of that series (a4 and beyond) is taken to
///   be no larger than its last retained correction, i.e. the true HCS a2 is taken to lie in
///   this range. It is the dominant term of the band.
/// - **Finite N.** Both ends are shifted by `-2/(dN)`, the kurtosis of a gas whose `sum c^2` is
///   fixed per sample (docs/physics.md, "Beyond the paper"): -7e-5 (d = 3, N = 1e4) and -5e-4
///   (d = 2, N = 2000). The box is kept in the homogeneous regime (see the tests).
/// - **Statistics.** Each of `runs` independent runs (own seed, start state and elastic
///   equilibration) relaxes `RELAX` collisions per particle into the HCS and then averages a2
///   over `snapshots` snapshots one collision per particle apart: one independent piece per run.
///   `s` is the standard error of the run means, computed here. (Blocks of 10 collisions per
///   particle within a run are not independent: their lag-1 correlation was measured at
///   +0.26 (d = 2) and +0.39 (d = 3), and the naive error of consecutive snapshots is 0.5-0.6 of
///   the true one; hence whole runs.) With 23 (d = 2) and 9 (d = 3) degrees of freedom, `|t| > 4`
///   has probability 5.6e-4 and 3.1e-3 (Student t; 6.3e-5 for a Gaussian), ~4e-3 for both
///   tests together (an upper bound if the true a2 lies in `[lo, hi]`: the mean must then
///   move more than `K s` away from it on one side).
/// - **Can fail.** Shifting the measured a2 by -0.005 (the finite-box shift of the spheres at
///   N = 2000, see `a2_spheres`) in a test build made both tests fail (d = 2: -0.0306 against
///   a band down to -0.0302; d = 3: -0.0187 against -0.0166); a shift of +0.005 made the
///   spheres fail and left the disks inside (their band reaches 0.0067 above the measured
///   value: the 2D band resolves 25 % of a2, the 3D one ~25 % on the low side, 30 % high).
fn a2_in_hcs<V: Vector>(n: usize, runs: u64, snapshots: u64) {
    /// Band in standard errors.
    const K: f64 = 4.0;
    /// Elastic equilibration, then relaxation to the HCS before sampling, in collisions per
    /// particle.
    const EQUILIBRATION: f64 = 2.0;
    const RELAX: u64 = 5;
    let alpha = 0.8;
    let dim = V::DIM;
    let mut pieces = Vec::new();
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
        sim.equilibrate(EQUILIBRATION).expect("elastic run");
        sim.set_alpha(alpha).expect("alpha");
        // Relax to the HCS distribution first. One collision per particle is n/2 collisions.
        let relax = RELAX * n as u64 / 2;
        sim.advance(Stop::at_collisions(relax), &mut NoObserver)
            .expect("relax");
        let mut sum = 0.0;
        for k in 1..=snapshots {
            sim.advance(
                Stop::at_collisions(relax + k * n as u64 / 2),
                &mut NoObserver,
            )
            .expect("advance");
            velocities.clear();
            velocities.extend(sim.velocities());
            sum += VelocityMoments::of(&velocities).a2();
        }
        pieces.push(sum / snapshots as f64);
    }
    let m = pieces.len() as f64;
    let mean = pieces.iter().sum::<f64>() / m;
    let var = pieces.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (m - 1.0);
    let stderr = (var / m).sqrt();
    let values: Vec<f64> = [
        CumulantApproximation::VanNoijeErnst,
        CumulantApproximation::NonlinearA2,
        CumulantApproximation::Linear,
        CumulantApproximation::Nonlinear,
    ]
    .iter()
    .map(|&approx| hcs_cumulants(approx, alpha, dim).expect("theory").a2)
    .collect();
    let finite_n = -2.0 / (dim.as_f64() * n as f64);
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min) + finite_n;
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max) + finite_n;
    assert!((values[0] - a2(alpha, dim)).abs() < 1e-12);
    eprintln!(
        "d = {}: a2 = {mean:.5} +- {stderr:.5} ({} runs); \
         theory [{lo:.5}, {hi:.5}] (incl. -2/(dN) = {finite_n:.5}); band [{:.5}, {:.5}]",
        dim.as_usize(),
        pieces.len(),
        lo - K * stderr,
        hi + K * stderr
    );
    assert!(
        stderr < 0.0015,
        "a2 standard error {stderr} too large for a tight band"
    );
    assert!(
        mean > lo - K * stderr && mean < hi + K * stderr,
        "a2 = {mean:.5} +- {stderr:.5} outside the theory range [{lo:.5}, {hi:.5}] +- {K} s.e."
    );
    assert!(
        mean < -K * stderr,
        "a2 = {mean} +- {stderr} must be negative at alpha = 0.8"
    );
}

/// Disks: N = 2000 keeps the box at 14 mean free paths, inside the homogeneous regime at
/// alpha = 0.8 (vortices would add flow to the velocities and bias a2).
#[test]
fn a2_disks() {
    a2_in_hcs::<DVec2>(2000, 24, 43);
}

/// Spheres: N = 1e4 (6.8 mean free paths). In a box of only 4 mean free paths (N = 2000) a2
/// came out at -0.0178 (measured with the earlier, correlated-snapshot error of 0.0009), a
/// finite-size effect of -0.005, outside this band.
#[test]
fn a2_spheres() {
    a2_in_hcs::<DVec3>(10_000, 10, 31);
}
