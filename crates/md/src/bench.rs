//! Throughput benchmark of the engine (wired into `haff bench` by the CLI).

use crate::error::MdError;
use crate::observer::{NoObserver, Stop};
use crate::order::{bond_order, default_cutoff, BondOrder};
use crate::params::MdParams;
use crate::queue::{BlockQueue, EventQueue, FastQueue, HeapQueue};
use crate::sim::Simulation;
use crate::vector::Vector;
use glam::{DVec2, DVec3};
use haff_theory::Dim;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Instant;

/// Result of one benchmark case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchResult {
    /// Collisions carried out in the timed part.
    pub collisions: u64,
    /// Events of every kind (collisions, crossings, stale candidates) in the timed part.
    pub events: u64,
    /// Collisions per second of wall time.
    pub collisions_per_s: f64,
    /// Events per second of wall time.
    pub events_per_s: f64,
    /// Wall time of the timed part (s).
    pub wall_s: f64,
    /// Engine memory per particle (bytes), from `Simulation::memory_bytes`.
    pub engine_bytes_per_particle: f64,
    /// Real temperature at the end of the timed part (units of T(0)).
    pub final_temperature: f64,
    /// Velocity rescales during the timed part.
    pub rescales: u64,
    /// Cell crossings per collision in the timed part.
    pub crossings_per_collision: f64,
    /// Stale candidates popped per collision in the timed part.
    pub invalidated_per_collision: f64,
    /// Cell side used (sigma).
    pub cell_side: f64,
    /// Bond-orientational order of the state at the end of the timed part, if asked for
    /// ([`BenchOptions::order`]): Q6 for spheres, |psi6| for disks ([`crate::order`], bonds
    /// within [`crate::order::default_cutoff`]); `None` also when that cutoff is not below
    /// half the box side (boxes of a few sigma).
    pub order: Option<BondOrder>,
}

/// Elastic warm-up before timing, in collisions per particle.
pub const WARMUP_COLLISIONS_PER_PARTICLE: f64 = 4.0;

/// Run one case: `n` particles in dimension `dim` at packing fraction `phi`;
/// a short elastic warm-up ([`WARMUP_COLLISIONS_PER_PARTICLE`]), then
/// `collisions` collisions at restitution `alpha`, timed. Seed 1.
pub fn run_case(
    dim: Dim,
    n: usize,
    phi: f64,
    alpha: f64,
    collisions: u64,
) -> Result<BenchResult, MdError> {
    run_case_with(dim, n, phi, alpha, collisions, BenchOptions::default())
}

/// Engine options of a benchmark case beyond the system itself.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BenchOptions {
    /// Cell side (sigma); `None` is the engine's rule.
    pub cell_side: Option<f64>,
    /// Event queue.
    pub queue: QueueKind,
    /// TC model's contact duration, real time units (0 = off).
    pub tc: f64,
    /// Elastic threshold, real velocity units (0 = off).
    pub elastic_threshold: f64,
    /// Elastic warm-up before timing, collisions per particle; `None`:
    /// [`WARMUP_COLLISIONS_PER_PARTICLE`].
    pub warmup: Option<f64>,
    /// Measure the bond-orientational order of the timed state (after the timing).
    pub order: bool,
}

/// [`run_case`] with explicit engine options (cell side, queue, collapse protections).
pub fn run_case_with(
    dim: Dim,
    n: usize,
    phi: f64,
    alpha: f64,
    collisions: u64,
    options: BenchOptions,
) -> Result<BenchResult, MdError> {
    use QueueKind::*;
    match (dim, options.queue) {
        (Dim::Two, Fast) => run::<DVec2, FastQueue>(n, phi, alpha, collisions, options),
        (Dim::Three, Fast) => run::<DVec3, FastQueue>(n, phi, alpha, collisions, options),
        (Dim::Two, Heap) => run::<DVec2, HeapQueue>(n, phi, alpha, collisions, options),
        (Dim::Three, Heap) => run::<DVec3, HeapQueue>(n, phi, alpha, collisions, options),
        (Dim::Two, Block) => run::<DVec2, BlockQueue>(n, phi, alpha, collisions, options),
        (Dim::Three, Block) => run::<DVec3, BlockQueue>(n, phi, alpha, collisions, options),
    }
}

/// Which event queue a benchmark uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum QueueKind {
    /// The default, [`crate::FastQueue`].
    #[default]
    Fast,
    /// [`HeapQueue`].
    Heap,
    /// [`BlockQueue`].
    Block,
}

fn run<V: Vector, Q: EventQueue>(
    n: usize,
    phi: f64,
    alpha: f64,
    collisions: u64,
    options: BenchOptions,
) -> Result<BenchResult, MdError> {
    let params = MdParams {
        n_particles: n,
        packing_fraction: phi,
        alpha: 1.0,
        cell_side: options.cell_side,
        tc: options.tc,
        elastic_threshold: options.elastic_threshold,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut sim: Simulation<V, Q> = Simulation::new(&params, &mut rng)?;
    sim.equilibrate(options.warmup.unwrap_or(WARMUP_COLLISIONS_PER_PARTICLE))?;
    sim.set_alpha(alpha)?;
    let before = sim.event_counts();
    let start = Instant::now();
    sim.advance(
        Stop::at_collisions(before.collisions + collisions),
        &mut NoObserver,
    )?;
    let wall_s = start.elapsed().as_secs_f64();
    let after = sim.event_counts();
    let done = after.collisions - before.collisions;
    let events = after.total() - before.total();
    Ok(BenchResult {
        collisions: done,
        events,
        collisions_per_s: done as f64 / wall_s,
        events_per_s: events as f64 / wall_s,
        wall_s,
        engine_bytes_per_particle: sim.memory_bytes() as f64 / n as f64,
        final_temperature: sim.temperature(),
        rescales: after.rescales - before.rescales,
        crossings_per_collision: (after.cell_crossings - before.cell_crossings) as f64
            / done.max(1) as f64,
        invalidated_per_collision: (after.invalidated - before.invalidated) as f64
            / done.max(1) as f64,
        cell_side: sim.cell_side(),
        // The bond cutoff must be below half the box side (a unique minimum image): a box of a
        // few sigma (`N` of a few) has no order column rather than a failed case.
        order: match default_cutoff(V::DIM, sim.number_density()) {
            cutoff if options.order && cutoff < 0.5 * sim.box_side() => {
                Some(bond_order(&sim, cutoff)?)
            }
            _ => None,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box too small for the bond cutoff (4 disks at phi = 0.3: side 3.24 sigma, cutoff
    /// 2.38 sigma) still gives its rates, without the order, instead of failing the case.
    #[test]
    fn tiny_box_times_without_the_order() {
        let options = BenchOptions {
            warmup: Some(1.0),
            order: true,
            ..BenchOptions::default()
        };
        let r = run_case_with(Dim::Two, 4, 0.3, 1.0, 20, options).expect("tiny box runs");
        assert_eq!(r.collisions, 20);
        assert!(r.order.is_none());
        // Large enough: the order is there.
        let r = run_case_with(Dim::Two, 400, 0.3, 1.0, 200, options).expect("runs");
        assert!(r.order.is_some_and(|o| (0.0..=1.0).contains(&o.value)));
    }
}
