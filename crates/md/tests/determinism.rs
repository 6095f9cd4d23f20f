//! Determinism: the same seed gives the same bytes of every state, and the
//! reference and fast event queues give the identical event sequence (time
//! bits, particles, kind), for disks and spheres, elastic and inelastic.

use haff_md::{
    BlockQueue, CollisionRecord, CrossingRecord, EventObserver, EventQueue, FastQueue, HeapQueue,
    MdParams, ReferenceQueue, Simulation, Stop, Vector, Xoshiro256PlusPlus,
};
use haff_md::{DVec2, DVec3};
use rand::SeedableRng;

/// One event: `(engine time bits, i, j or axis, kind)`; kind 0 = collision, 1 = crossing.
type Event = (u64, usize, usize, u8);

/// Every event of a run.
#[derive(Default)]
struct Recorder {
    events: Vec<Event>,
}

impl EventObserver for Recorder {
    fn on_collision(&mut self, ev: &CollisionRecord) {
        self.events.push((ev.engine_time.to_bits(), ev.i, ev.j, 0));
    }
    fn on_cell_crossing(&mut self, ev: &CrossingRecord) {
        self.events.push((ev.engine_time_bits, ev.i, ev.axis, 1));
    }
}

fn params(n: usize, phi: f64, alpha: f64) -> MdParams {
    MdParams {
        n_particles: n,
        packing_fraction: phi,
        alpha,
        // Rescale often, so that the runs below cross several rescales.
        rescale_below: 0.5,
        ..MdParams::default()
    }
}

fn run<V: Vector, Q: EventQueue>(
    p: &MdParams,
    seed: u64,
    collisions: u64,
) -> (Vec<Event>, Vec<u64>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut sim: Simulation<V, Q> = Simulation::new(p, &mut rng).expect("init");
    let mut rec = Recorder::default();
    sim.advance(Stop::at_collisions(collisions), &mut rec)
        .expect("advance");
    (rec.events, sim.snapshot().bits())
}

fn same_seed_same_bytes<V: Vector>() {
    for alpha in [1.0, 0.7] {
        let p = params(500, 0.2, alpha);
        let (ev_a, a) = run::<V, FastQueue>(&p, 5, 20_000);
        let (ev_b, b) = run::<V, FastQueue>(&p, 5, 20_000);
        assert_eq!(a, b, "d={} alpha={alpha}: states differ", V::D);
        assert_eq!(ev_a, ev_b);
        let (_, c) = run::<V, FastQueue>(&p, 6, 20_000);
        assert_ne!(a, c, "a different seed must give a different state");
    }
}

#[test]
fn same_seed_same_bytes_2d() {
    same_seed_same_bytes::<DVec2>();
}

#[test]
fn same_seed_same_bytes_3d() {
    same_seed_same_bytes::<DVec3>();
}

fn queues_agree<V: Vector>() {
    for (phi, alpha) in [
        (0.05, 1.0),
        (0.3, 1.0),
        (0.05, 0.8),
        (0.3, 0.8),
        (5e-4, 0.8),
    ] {
        let p = params(400, phi, alpha);
        let (fast, fast_state) = run::<V, FastQueue>(&p, 17, 3_000);
        let (reference, reference_state) = run::<V, ReferenceQueue>(&p, 17, 3_000);
        let (heap, heap_state) = run::<V, HeapQueue>(&p, 17, 3_000);
        let (block, block_state) = run::<V, BlockQueue>(&p, 17, 3_000);
        assert_eq!(block, reference, "block vs reference");
        assert_eq!(block_state, reference_state);
        assert_eq!(heap, reference, "heap vs reference");
        assert_eq!(heap_state, reference_state);
        assert!(fast.len() >= 3_000);
        assert_eq!(
            fast.len(),
            reference.len(),
            "d={} phi={phi} alpha={alpha}: event counts differ",
            V::D
        );
        if let Some(k) = fast.iter().zip(&reference).position(|(a, b)| a != b) {
            panic!(
                "d={} phi={phi} alpha={alpha}: event {k} differs: {:?} vs {:?}",
                V::D,
                fast[k],
                reference[k]
            );
        }
        assert_eq!(fast_state, reference_state);
    }
}

#[test]
fn fast_and_reference_queues_give_the_same_events_2d() {
    queues_agree::<DVec2>();
}

#[test]
fn fast_and_reference_queues_give_the_same_events_3d() {
    queues_agree::<DVec3>();
}
