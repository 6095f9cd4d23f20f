//! Conservation laws and geometric consistency of the engine, for disks and spheres alike.
//!
//! - alpha = 1: relative energy drift < 1e-10 over 1e6 collisions.
//! - any alpha: total momentum conserved to 1e-12 (absolute, engine velocity units,
//!   where the thermal speed is O(1)).
//! - no overlap deeper than 1e-9 sigma at any sync (all pairs through the cell list,
//!   and brute force for a small system).

use haff_md::{DVec2, DVec3};
use haff_md::{MdParams, NoObserver, Simulation, Stop, Vector, Xoshiro256PlusPlus};
use rand::SeedableRng;

fn brute_force_overlap<V: Vector>(sim: &Simulation<V>) -> f64 {
    let l = sim.box_side();
    let pos: Vec<V> = sim.positions().collect();
    let mut worst = f64::NEG_INFINITY;
    for a in 0..pos.len() {
        for b in a + 1..pos.len() {
            let r = (pos[a] - pos[b]).minimum_image(l);
            worst = worst.max(1.0 - r.length_squared().sqrt());
        }
    }
    worst
}

fn elastic_energy_drift<V: Vector>(n: usize, phi: f64, seed: u64) {
    let params = MdParams {
        n_particles: n,
        packing_fraction: phi,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut sim: Simulation<V> = Simulation::new(&params, &mut rng).expect("init");
    let e0 = sim.kinetic_energy_exact();
    let p0 = sim.total_momentum();
    assert!(
        p0.length_squared().sqrt() < 1e-12,
        "initial momentum {p0:?}"
    );
    let total = 1_000_000u64;
    let chunks = 10;
    let mut worst_drift: f64 = 0.0;
    for c in 1..=chunks {
        sim.advance(Stop::at_collisions(total * c / chunks), &mut NoObserver)
            .expect("advance");
        sim.sync();
        let e = sim.kinetic_energy_exact();
        worst_drift = worst_drift.max(((e - e0) / e0).abs());
        let p = sim.total_momentum();
        assert!(
            p.length_squared().sqrt() < 1e-12,
            "momentum {p:?} after {} collisions",
            sim.collisions()
        );
        let overlap = sim.max_overlap();
        assert!(
            overlap < 1e-9,
            "overlap {overlap} after {} collisions",
            sim.collisions()
        );
    }
    assert_eq!(sim.collisions(), total);
    assert!(worst_drift < 1e-10, "relative energy drift {worst_drift:e}");
    // The incrementally tracked energy agrees with the recomputed one.
    let tracked = sim.kinetic_energy();
    assert!(
        ((tracked - e0) / e0).abs() < 1e-10,
        "tracked {tracked} vs {e0}"
    );
    eprintln!(
        "d={} N={n} phi={phi}: energy drift {worst_drift:.2e} over {total} collisions, events {:?}",
        V::D,
        sim.event_counts()
    );
}

#[test]
fn elastic_energy_drift_2d() {
    elastic_energy_drift::<DVec2>(1000, 0.2, 11);
}

#[test]
fn elastic_energy_drift_3d() {
    elastic_energy_drift::<DVec3>(1500, 0.2, 12);
}

fn inelastic_momentum_and_overlap<V: Vector>(alpha: f64, phi: f64) {
    let params = MdParams {
        n_particles: 400,
        packing_fraction: phi,
        alpha,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(21);
    let mut sim: Simulation<V> = Simulation::new(&params, &mut rng).expect("init");
    for c in 1..=20u64 {
        sim.advance(Stop::at_collisions(c * 2_000), &mut NoObserver)
            .expect("advance");
        sim.sync();
        // Engine velocities are O(1) (rescaled), so 1e-12 absolute is ~1e4 roundings.
        let p = sim.total_momentum();
        assert!(p.length_squared().sqrt() < 1e-12, "momentum {p:?}");
        let overlap = brute_force_overlap(&sim);
        assert!(overlap < 1e-9, "overlap {overlap}");
        assert!((sim.max_overlap() - overlap).abs() < 1e-12 || overlap < 0.0);
    }
    assert!(sim.temperature() < 1.0);
}

#[test]
fn inelastic_momentum_and_overlap_2d() {
    inelastic_momentum_and_overlap::<DVec2>(0.8, 0.1);
    inelastic_momentum_and_overlap::<DVec2>(0.95, 0.4);
}

#[test]
fn inelastic_momentum_and_overlap_3d() {
    inelastic_momentum_and_overlap::<DVec3>(0.8, 0.1);
    inelastic_momentum_and_overlap::<DVec3>(0.95, 0.3);
}
