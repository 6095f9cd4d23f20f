//! The event-driven engine.
//!
//! # Algorithm
//! - **One pending event per particle** (its earliest): a collision candidate
//!   `(time, partner, partner's event counter at prediction)` and the next
//!   cell-wall crossing are stored per particle; the queue key is the earlier
//!   of the two. The queue ([`EventQueue`]) is indexed by particle.
//! - **Lazy invalidation**: each particle has an event counter, bumped when
//!   its velocity changes. A collision candidate whose partner's counter has
//!   moved on is stale; it is discovered when it reaches the top (or at the
//!   particle's next crossing) and the particle is re-predicted.
//! - **Cell list** as intrusive doubly linked lists in flat arrays (a head per
//!   cell, `next`/`prev` per particle). Cells have side `>= sigma`, at least
//!   3 per axis, so a collision before the next crossing of either particle
//!   can only involve the `3^d` cells around a particle. The periodic image
//!   of a neighbour is fixed by the cell offset (not by minimum image), which
//!   is exact even for 3 cells per axis.
//! - **Crossings predict against the new layer only**: on entering a cell
//!   the `3^(d-1)` newly adjacent cells are searched; the collision candidate
//!   found before is kept if still valid (it is the minimum over the rest of
//!   the new neighbourhood, all of which was in the old one).
//! - **Lazy streaming**: a particle's position is stored at its own time and
//!   advanced only when it collides or crosses a wall; [`Simulation::sync`]
//!   advances everyone (only needed before a rescale; the accessors compute
//!   current positions on the fly).
//! - **Collision times** in the cancellation-free form: `b = r.v`, none if
//!   `b >= 0`; `disc = b^2 - v^2 (r^2 - sigma^2)` (in dilute gases evaluated as
//!   `v^2 sigma^2 - |r x v|^2`, exact for partners far apart; see [`contact_time`]),
//!   none if `disc < 0`; `t = (r^2 - sigma^2) / (-b + sqrt(disc))`, clamped at 0
//!   for an approaching pair found overlapping by round-off; a pair sliding at
//!   contact (normal speed at round-off level, e.g. after an `alpha = 0`
//!   collision) does not collide.
//! - **Rescaling** for long cooling runs: when the engine temperature has
//!   fallen below `rescale_below` times its value at the last rescale, the
//!   state is synced, the centre-of-mass velocity (zero up to round-off) is
//!   removed, velocities are scaled by `s = 1/sqrt(T)` to `T = 1` and every
//!   stored time maps as `t' = (t - now)/s` (monotone: the queue order and
//!   every collision prediction survive; only crossing times are recomputed,
//!   since the centre-of-mass shift moves them), and the clock is re-based
//!   to 0. The real time, the cumulative scale `S` (`v_engine = S v_real`,
//!   `dt_real = S dt_engine`, `T_real = T_engine / S^2`, also kept as `ln S`)
//!   and the positions (so displacements) are exact through it.
//! - **Clock re-basing**: every `4 N` collisions all stored times are shifted
//!   by `-now` (no rescale), so that time differences keep full precision in
//!   long runs.
//! - **Memory locality**: at each re-basing the internal slots are renumbered
//!   in Morton order of their cells (ids, seen by every accessor, observer and
//!   error, never change), so neighbours sit close in memory; the per-particle
//!   data a neighbour scan reads is one compact struct (48 bytes for disks,
//!   64 for spheres), the list links a separate 8-byte array; scans collect
//!   partners first and prefetch them, and the next event's particle is
//!   prefetched while the current one is processed. Large buffers ask for
//!   transparent huge pages.
//! - **Pair tests**: with an early exit in dilute gases (almost no pair can
//!   meet), branch-free and four at a time (AVX when the CPU has it, detected
//!   at run time; no FMA, so the scalar and packed branch-free paths give
//!   bit-identical times, whatever the CPU) for `phi >= 0.1`, where half the
//!   pairs approach at random.
//! - **Inelastic collapse**: a particle with [`ZERO_TIME_LIMIT`] consecutive
//!   collisions at the same clock value stops the run with
//!   [`MdError::InelasticCollapse`] (a collapse always ends that way, since its
//!   geometrically shrinking intervals soon fall below an ulp of the clock and
//!   round to zero), naming the particles of the last [`RECENT`] collisions of
//!   the gas and their rate against the Enskog rate. More than
//!   `10^6 + 100 N` consecutive events at one time of any particles, or more
//!   than `10^7 + 10^4 N` events without a collision, give
//!   [`MdError::NoProgress`].
//! - **Collapse protection in real units**: the TC model compares the time since
//!   a particle's last collision with `tc` in real time, and the elastic
//!   threshold compares the normal relative speed with `elastic_threshold` in
//!   real velocity units, whatever rescales happened (the engine holds both
//!   converted to its current units, refreshed at every rescale), so their
//!   strength does not depend on `rescale_below`.
//! - **Mixtures** ([`crate::params::Mixture`]): each particle's species index rides in its
//!   hot record (the 4 spare bytes of the sphere's cache line), so a pair's contact distance
//!   `((sigma_a + sigma_b)/2)^2` is a lookup in a small table row chosen once per scan; the
//!   scans, pair tests and collisions of a mixture are separate instances (a `const` generic),
//!   so one species keeps its constant `sigma^2` and equal-mass rule, unchanged. Collisions use
//!   the masses' shares and the pair's restitution (docs/physics.md, "Collision rule"); cells
//!   are at least the largest diameter; rescales remove the mass-weighted centre-of-mass
//!   velocity.
//! - **Box too small**: there is no all-pairs fallback: a box side below
//!   `3 sigma` (3 cells of side `sigma`) is an [`MdError::InvalidParameter`]
//!   naming `n_particles` and the smallest `N` that works.
//!
//! # Files
//! - `mod.rs`: the per-particle records, the [`Simulation`] struct, the event loop
//!   ([`Simulation::advance`]), controls and accessors;
//! - `cells.rs`: the cell grid, the intrusive lists, the stencils, the Morton renumbering;
//! - `prediction.rs`: contact times (branchy, branch-free, AVX), neighbour scans, crossings;
//! - `collision.rs`: collisions (collision rule, protections, collapse) and cell crossings;
//! - `rescale.rs`: clock re-basing, temperature rescales, float-range guard, origin reset;
//! - `start.rs`: the start protocol (insertion, lattice, velocities, equilibration);
//! - `dense.rs`: the dense start (reduced-diameter insertion, the FIRE overlap removal);
//! - `mixture.rs`: a mixture's pair tables (masses, contacts, restitutions);
//! - `rough.rs`: rough particles (spins, the rough rule's constants, rotational observables);
//! - `persist.rs`: saving and restoring the exact engine state;
//! - `tests.rs`: unit tests of the kernels and records.
//!
//! # Units
//! `sigma = m = k_B = 1`, `T(0) = 1`; time in `sigma sqrt(m/T(0))`.
//! "Engine" quantities are in the rescaled units (velocities `v_engine = S v_real`);
//! "real" quantities in the units of the start. "Collisions per particle" is
//! the total number of binary collisions divided by `N`, which is `tau` of
//! (E 36) in the dilute limit (each collision involves two particles).

use crate::error::MdError;
use crate::error::StateError;
use crate::memory::advise_huge_pages;
use crate::observer::{
    CollisionRecord, CrossingRecord, EventObserver, NoObserver, RescaleRecord, Stop, StopReason,
};
use crate::params::{check_alpha, Geometry, MdParams, SIGMA};
use crate::queue::{EventQueue, FastQueue};
use crate::state::{fnv1a64, Decoder, Encoder, STATE_FORMAT_VERSION, STATE_MAGIC};
use crate::vector::{best_lattice, Vector};
use glam::{DVec2, DVec3};
use haff_theory::Dim;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::mem::MaybeUninit;

mod cells;
mod collision;
mod dense;
mod mixture;
mod persist;
mod prediction;
mod rescale;
mod rough;
mod start;

use cells::*;
use mixture::MixTables;
pub use prediction::contact_time;
use prediction::*;
use rough::RoughState;
pub use rough::{Roughness, SpeciesRoughness};
pub use start::estimated_peak_bytes;

/// "No particle" in the intrusive lists and as "no partner".
const NONE: u32 = u32::MAX;

/// `sigma^2`.
const SIGMA2: f64 = SIGMA * SIGMA;

/// A particle colliding this many times in a row at the same engine time is a
/// stalled (collapsed) dynamics: [`MdError::InelasticCollapse`].
pub const ZERO_TIME_LIMIT: u16 = 64;

/// Largest real time and velocity scale a run may reach: [`MdError::BeyondFloatRange`] stops
/// it there, about eight decades before either leaves the float range (the real time grows
/// by `1/sqrt(rescale_below)` per rescale, so the next rescales still fit), while every
/// number of the state is finite. The real temperature is then about `1e-600`.
pub const FLOAT_RANGE_LIMIT: f64 = 1e300;

/// Collisions kept in the ring of recent collisions for the collapse report.
pub const RECENT: usize = 128;

/// Consecutive events at one engine time (any particles) beyond `STALL_BASE + STALL_PER_N N`:
/// [`MdError::NoProgress`].
const STALL_BASE: u64 = 1_000_000;
const STALL_PER_N: u64 = 100;

/// Events without a single collision beyond `IDLE_BASE + IDLE_PER_N N`:
/// [`MdError::NoProgress`]. A dilute gas needs a few hundred crossings per collision at
/// most (about 600 for `phi = 1e-6`); this is ten thousand times more.
const IDLE_BASE: u64 = 10_000_000;
const IDLE_PER_N: u64 = 10_000;

/// One entry of the ring of recent collisions.
#[derive(Clone, Copy, Debug, Default)]
struct Recent {
    real_time: f64,
    i: u32,
    j: u32,
}

/// Engine clock value beyond which the clock is re-based whatever the collision count: the
/// round-off of an absolute time, `ulp(now)`, times a speed of a few thermal speeds, stays
/// below `1e-13 sigma` (engine temperatures stay within `[rescale_below, 1]`). Dense gases
/// never reach it between their collision-count re-basings; in dilute ones it costs an
/// `O(N)` shift every few `N` events.
const CLOCK_LIMIT: f64 = 256.0;

/// Collisions between clock re-basings (and slot renumberings), in units of `N`.
const REBASE_EVERY_N: u64 = 4;

/// The per-particle data read by every neighbour scan: one struct aligned to a
/// 64-byte cache line (44 bytes of data for disks, 60 for spheres), so a candidate
/// partner costs exactly one cache line.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Hot<V> {
    /// Wrapped position at `time` (lazy streaming).
    pos: V,
    /// Velocity (engine units).
    vel: V,
    /// The particle's own time: `pos` is its position then.
    time: f64,
    /// Event counter: bumped at every velocity change (lazy invalidation).
    counter: u32,
    /// Species index (0 without a mixture): in the record the scan reads anyway, so the
    /// contact distance of a pair costs no further cache line.
    species: u32,
}

/// Intrusive cell-list links of one particle, kept apart from the particle data:
/// walking a list touches only this compact array (8 bytes per particle, cache
/// resident), so the partners' data can be prefetched all at once.
#[derive(Clone, Copy, Debug)]
struct Link {
    /// Next particle in the same cell, or `NONE`.
    next: u32,
    /// Previous particle in the same cell, or `NONE`.
    prev: u32,
}

/// The rest of the per-particle state: exactly one 64-byte cache line (58 bytes of
/// data for disks, 64 for spheres).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Cold<V: Vector> {
    /// Collision candidate: time (engine clock), `+inf` if none.
    t_coll: f64,
    /// Next cell-wall crossing time, `+inf` if at rest.
    t_cross: f64,
    /// Time of the last collision (`-inf` if none): TC model and stall detector.
    t_last: f64,
    /// Collision candidate's partner, or `NONE`.
    partner: u32,
    /// The partner's event counter when the candidate was predicted.
    partner_counter: u32,
    /// Flat cell index.
    cell: u32,
    /// Cell coordinates.
    coords: V::Image,
    /// Periodic image counters: unwrapped position = `pos + image * L`.
    image: V::Image,
    /// Consecutive collisions at the same engine time (at most `ZERO_TIME_LIMIT`).
    zero_streak: u16,
    /// Axis of the next crossing.
    cross_axis: u8,
    /// Direction of the next crossing (`+1` / `-1`).
    cross_dir: i8,
}

/// Counts of processed events by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EventCounts {
    /// Binary collisions carried out.
    pub collisions: u64,
    /// Predicted collisions found not approaching when due (grazing contact
    /// resolved by round-off): no velocity change.
    pub null_collisions: u64,
    /// Cell-wall crossings.
    pub cell_crossings: u64,
    /// Stale collision candidates popped and re-predicted.
    pub invalidated: u64,
    /// Velocity rescales.
    pub rescales: u64,
    /// Clock re-basings (without rescale).
    pub rebases: u64,
}

impl EventCounts {
    /// Every event taken from the queue: collisions, null collisions, crossings, stale ones.
    pub fn total(&self) -> u64 {
        self.collisions + self.null_collisions + self.cell_crossings + self.invalidated
    }
}

/// A copy of the full dynamical state, for comparisons (e.g. determinism tests).
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot<V: Vector> {
    /// Wrapped positions at the current time.
    pub positions: Vec<V>,
    /// Image counters.
    pub images: Vec<V::Image>,
    /// Engine velocities.
    pub velocities: Vec<V>,
    /// Engine clock.
    pub engine_time: f64,
    /// Real time.
    pub real_time: f64,
    /// Event counts.
    pub counts: EventCounts,
    /// Rough particles: the engine spins `W = (sigma/2) omega` by id (empty when smooth).
    pub spins: Vec<[f64; 3]>,
}

impl<V: Vector> Snapshot<V> {
    /// Every float of the state as its IEEE-754 bits, and every integer, in one vector
    /// (two snapshots are bitwise identical iff these are equal).
    pub fn bits(&self) -> Vec<u64> {
        let mut out = Vec::new();
        let mut buf = [0.0f64; 3];
        for (p, v) in self.positions.iter().zip(&self.velocities) {
            p.write_to_slice(&mut buf);
            out.extend(buf[..V::D].iter().map(|x| x.to_bits()));
            v.write_to_slice(&mut buf);
            out.extend(buf[..V::D].iter().map(|x| x.to_bits()));
        }
        for im in &self.images {
            out.extend(im.as_ref().iter().map(|&k| k as u32 as u64));
        }
        out.push(self.engine_time.to_bits());
        out.push(self.real_time.to_bits());
        out.extend([
            self.counts.collisions,
            self.counts.null_collisions,
            self.counts.cell_crossings,
            self.counts.invalidated,
            self.counts.rescales,
            self.counts.rebases,
        ]);
        out.extend(self.spins.iter().flatten().map(|x| x.to_bits()));
        out
    }
}

/// An event-driven simulation of `N` smooth inelastic hard disks (`V = DVec2`)
/// or spheres (`V = DVec3`) in a periodic box; `Q` is the event queue
/// ([`FastQueue`] by default, [`crate::ReferenceQueue`] for checks).
///
/// See the [module documentation](self) for the algorithm and units.
#[derive(Clone, Debug)]
pub struct Simulation<V: Vector, Q: EventQueue = FastQueue> {
    params: MdParams,
    geometry: Geometry,
    /// Cells per axis, as `i32` for coordinate arithmetic.
    m: i32,
    /// Flat index stride per axis (`M^k`).
    stride: [u32; 3],
    /// Flat-index offsets of the `3^d` stencil (in `DIGITS` order), for interior cells.
    full_offsets: [i32; 27],
    /// Flat-index offsets of the `3^(d-1)` layer cells, per `[axis][dir > 0]`, for interior cells.
    layer_offsets: [[[i32; 9]; 2]; 3],
    hot: Vec<Hot<V>>,
    cold: Vec<Cold<V>>,
    links: Vec<Link>,
    heads: Vec<u32>,
    queue: Q,
    /// Keys for queue rebuilds (kept to avoid allocating at a rescale).
    scratch_keys: Vec<f64>,
    /// Engine clock (re-based to 0 at rescales and re-basings).
    now: f64,
    /// Engine time accumulated before the last re-basing.
    engine_offset: f64,
    /// Real time at engine clock 0.
    real_base: f64,
    /// Cumulative velocity scale `S = v_engine / v_real` (= `dt_real / dt_engine`).
    scale: f64,
    /// `ln S`, summed exactly over rescales (for `T_real` below the float range).
    ln_scale: f64,
    /// Engine kinetic energy, updated incrementally at each collision.
    kinetic: f64,
    /// Kinetic energy at the last rescale (or start).
    kinetic_ref: f64,
    alpha: f64,
    counts: EventCounts,
    /// Collision count at which the clock is next re-based (every `4 N` collisions).
    next_rebase_at: u64,
    /// Internal slot -> particle id (slots are renumbered in space-filling order at
    /// each re-basing, for memory locality; ids never change).
    id_of_slot: Vec<u32>,
    /// Particle id -> internal slot.
    slot_of_id: Vec<u32>,
    /// Scratch of the renumbering: `(Morton key << 32) | old slot`, sorted.
    sort_scratch: Vec<u64>,
    /// Scratch of the renumbering: old slot -> new slot.
    new_of_old: Vec<u32>,
    /// Pair tests without data-dependent branches (dense gases, where half the pairs
    /// approach at random), or with an early exit (dilute gases, where almost none can meet).
    branchless: bool,
    /// The CPU has AVX (checked once at construction): the packed pair test uses it.
    avx: bool,
    /// Time of the last event and how many events in a row happened at it.
    stall_time: f64,
    stall_count: u64,
    /// Events since the last collision.
    idle_events: u64,
    /// The TC model's `tc` in engine time units, `tc / S` (`dt_real = S dt_engine`).
    tc_engine: f64,
    /// The elastic threshold squared in engine velocity units, `(threshold S)^2`.
    threshold_engine_sq: f64,
    /// The last [`RECENT`] collisions (ids, real time), a ring written at `recent_next`.
    recent: Box<[Recent; RECENT]>,
    recent_next: usize,
    /// The pair tables of a mixture; `None` for one species (whose scans and collisions
    /// keep their constant contact distance and equal masses).
    mix: Option<Box<MixTables>>,
    /// Rough particles' spins and constants ([`Simulation::enable_rotation`]); `None`:
    /// smooth (nothing stored, one untaken branch per collision).
    rough: Option<Box<RoughState>>,
}

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    // ------------------------------------------------------------ event loop

    /// Run events until the first limit of `stop` is reached, reporting each
    /// event to `observer`. Returns why it stopped, or an error: an invalid `stop`
    /// (nothing has happened then), or a stalled dynamics ([`MdError::InelasticCollapse`],
    /// [`MdError::NoProgress`]), after which the state is not meant to be continued.
    ///
    /// Runs cut into several calls give the same events as one call.
    pub fn advance<O: EventObserver>(
        &mut self,
        stop: Stop,
        observer: &mut O,
    ) -> Result<StopReason, MdError> {
        for (name, value) in [
            ("stop.engine_time", stop.engine_time),
            ("stop.real_time", stop.real_time),
        ] {
            if let Some(t) = value {
                if t.is_nan() {
                    return Err(MdError::invalid(name, t, "a number (not NaN)"));
                }
            }
        }
        if stop.engine_time.is_none() && stop.real_time.is_none() && stop.collisions.is_none() {
            return Err(MdError::invalid(
                "stop",
                "no limit",
                "at least one of engine_time, real_time, collisions",
            ));
        }
        if let Some(c) = stop.collisions {
            if self.counts.collisions >= c {
                return Ok(StopReason::Collisions);
            }
        }
        let mut limit = self.clock_limit(&stop);
        if limit.0 < self.now {
            return Ok(limit.1);
        }
        loop {
            let Some((i, t)) = self.queue.top() else {
                return Ok(StopReason::NoEvents);
            };
            if t > limit.0 {
                if limit.0.is_finite() {
                    self.now = limit.0;
                    return Ok(limit.1);
                }
                // t = +inf and no time limit: nothing will ever happen.
                return Ok(StopReason::NoEvents);
            }
            let n = self.hot.len() as u64;
            if t == self.stall_time {
                self.stall_count += 1;
                if self.stall_count > STALL_BASE + STALL_PER_N * n {
                    return Err(MdError::NoProgress {
                        events: self.stall_count,
                        what: "at the same time",
                        i: self.id_of_slot[i as usize] as usize,
                        engine_time: t,
                    });
                }
            } else {
                self.stall_time = t;
                self.stall_count = 0;
            }
            self.idle_events += 1;
            if self.idle_events > IDLE_BASE + IDLE_PER_N * n {
                return Err(MdError::NoProgress {
                    events: self.idle_events,
                    what: "without a collision",
                    i: self.id_of_slot[i as usize] as usize,
                    engine_time: t,
                });
            }
            self.now = t;
            // The next event is most likely one of the queue's runners-up (the winners of the
            // subtrees next to the top's path): fetch their data while this event is
            // processed (the first touch of an event's particle is otherwise a cache miss).
            for r in self.queue.runners_up() {
                prefetch(&self.cold, r);
                prefetch(&self.hot, r);
            }
            let collided = self.process(i, observer)?;
            let mut moved = false;
            if collided {
                self.idle_events = 0;
                // Rescale and re-base before the collision limit is checked, so that the
                // dynamics does not depend on how a run is cut into `advance` calls.
                moved = self.kinetic < self.params.rescale_below * self.kinetic_ref
                    && self.rescale(observer);
                // On a fixed schedule of collision counts (rescales do not shift it).
                if self.counts.collisions >= self.next_rebase_at {
                    self.next_rebase_at += REBASE_EVERY_N * self.hot.len() as u64;
                    self.rebase(1.0);
                    self.counts.rebases += 1;
                    self.renumber();
                    self.rebuild_queue();
                    moved = true;
                }
            }
            // A dilute gas's clock runs far between collisions (a free flight is ~2e5 time
            // units at phi = 1e-6): shift it back to 0 whenever it passes CLOCK_LIMIT, so the
            // absolute times of predictions keep their precision against sigma.
            if self.now > CLOCK_LIMIT {
                self.rebase(1.0);
                self.counts.rebases += 1;
                self.rebuild_queue();
                moved = true;
            }
            if moved {
                self.check_float_range()?;
            }
            if collided {
                if let Some(c) = stop.collisions {
                    if self.counts.collisions >= c {
                        return Ok(StopReason::Collisions);
                    }
                }
            }
            if moved {
                limit = self.clock_limit(&stop);
            }
        }
    }

    /// The engine-clock time at which `stop` halts the clock, and which limit it is.
    fn clock_limit(&self, stop: &Stop) -> (f64, StopReason) {
        let mut limit = (f64::INFINITY, StopReason::Collisions);
        if let Some(t) = stop.engine_time {
            limit = (t - self.engine_offset, StopReason::EngineTime);
        }
        if let Some(t) = stop.real_time {
            let c = (t - self.real_base) / self.scale;
            if c < limit.0 {
                limit = (c, StopReason::RealTime);
            }
        }
        limit
    }

    /// Carry out the event of `i` at `self.now`; `Ok(true)` if it was a collision.
    #[inline]
    fn process<O: EventObserver>(&mut self, i: u32, observer: &mut O) -> Result<bool, MdError> {
        let cold = self.cold[i as usize];
        if cold.t_coll <= cold.t_cross {
            let j = cold.partner;
            // Both of the partner's records are needed (counter now, cell and history if
            // valid): start both fetches at once.
            prefetch(&self.hot, j);
            prefetch(&self.cold, j);
            if self.hot[j as usize].counter != cold.partner_counter {
                self.counts.invalidated += 1;
                self.predict_full(i);
                let k = self.key(i);
                self.queue.update(i, k);
                return Ok(false);
            }
            self.collide(i, j, observer)
        } else {
            self.cross(i, cold.cross_axis as usize, cold.cross_dir, observer);
            Ok(false)
        }
    }

    // ------------------------------------------------------------- controls

    /// Advance every particle to the current clock (lazy streaming made current).
    /// Accessors do not need it (they compute current positions on the fly); it
    /// does not change the dynamics beyond round-off.
    pub fn sync(&mut self) {
        let now = self.now;
        for h in self.hot.iter_mut() {
            h.pos += h.vel * (now - h.time);
            h.time = now;
        }
    }

    /// Change the restitution coefficient (`0 < alpha <= 1`) from now on.
    pub fn set_alpha(&mut self, alpha: f64) -> Result<(), MdError> {
        check_alpha(alpha)?;
        self.alpha = alpha;
        self.params.alpha = alpha;
        let alpha0 = self.params.mixture.as_ref().and_then(|m| m.alpha0);
        if let Some(t) = self.mix.as_mut() {
            t.set_alpha(alpha, alpha0);
        }
        Ok(())
    }

    // ------------------------------------------------------------ accessors
    //
    // Per-particle accessors take the particle id `0..n()` (the order of the start
    // configuration, never changed) and panic if `i >= n()`, like slice indexing.
    // They are valid at any time, without a sync: positions are computed at the
    // current clock from the lazily streamed state.

    /// Number of particles `N`.
    pub fn n(&self) -> usize {
        self.hot.len()
    }
    /// Box side `L` (sigma).
    pub fn box_side(&self) -> f64 {
        self.geometry.side
    }
    /// Cells per axis.
    pub fn cells_per_axis(&self) -> usize {
        self.geometry.cells_per_axis
    }
    /// Cell side `L / M` (sigma).
    pub fn cell_side(&self) -> f64 {
        self.geometry.cell_side
    }
    /// Number density `N / L^d` (sigma^-d).
    pub fn number_density(&self) -> f64 {
        self.n() as f64 / V::pow_d(self.geometry.side)
    }
    /// The parameters (with the current `alpha`).
    pub fn params(&self) -> &MdParams {
        &self.params
    }
    /// Current restitution coefficient.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// Engine clock (re-based at rescales and every `4 N` collisions).
    pub fn engine_clock(&self) -> f64 {
        self.now
    }
    /// Total engine time since the origin (sum of engine-clock intervals).
    pub fn engine_time(&self) -> f64 {
        self.engine_offset + self.now
    }
    /// Real time since the origin, units of `sigma sqrt(m/T(0))`.
    pub fn real_time(&self) -> f64 {
        self.real_base + self.scale * self.now
    }
    /// Cumulative velocity scale `S = v_engine / v_real`.
    pub fn velocity_scale(&self) -> f64 {
        self.scale
    }
    /// `ln S`.
    pub fn ln_velocity_scale(&self) -> f64 {
        self.ln_scale
    }
    /// Engine kinetic energy `sum m v^2 / 2` (incrementally tracked: O(1)).
    pub fn kinetic_energy(&self) -> f64 {
        self.kinetic
    }
    /// Engine kinetic energy recomputed from the velocities (O(N)).
    pub fn kinetic_energy_exact(&self) -> f64 {
        match &self.mix {
            None => 0.5 * self.hot.iter().map(|h| h.vel.length_squared()).sum::<f64>(),
            Some(t) => {
                0.5 * self
                    .hot
                    .iter()
                    .map(|h| t.mass[h.species as usize] * h.vel.length_squared())
                    .sum::<f64>()
            }
        }
    }
    /// Every pair collides elastically.
    pub(super) fn all_elastic(&self) -> bool {
        match self.mix.as_deref() {
            None => self.alpha == 1.0,
            Some(t) => t.all_elastic(),
        }
    }
    /// Number of species (1 without a mixture).
    pub fn species_count(&self) -> usize {
        self.mix.as_ref().map_or(1, |t| t.k)
    }
    /// Species index of particle `i` (0 without a mixture).
    pub fn species(&self, i: usize) -> usize {
        self.hot[self.slot_of_id[i] as usize].species as usize
    }
    /// Mass of particle `i` (units of `m`).
    pub fn mass(&self, i: usize) -> f64 {
        self.mix.as_ref().map_or(1.0, |t| t.mass[self.species(i)])
    }
    /// Diameter of particle `i` (sigma).
    pub fn diameter(&self, i: usize) -> f64 {
        self.mix
            .as_ref()
            .map_or(SIGMA, |t| t.diameter[self.species(i)])
    }
    /// Real temperature of each species, `T_s = m_s <|v|^2>_s / d` over its particles (units
    /// of `T(0)`; the mean velocity of a species is not removed: the total momentum is zero,
    /// a species' own drift is part of its kinetic energy). O(N).
    pub fn species_temperatures(&self) -> Vec<f64> {
        let k = self.species_count();
        let mut sum = vec![0.0; k];
        let mut count = vec![0usize; k];
        for h in &self.hot {
            let s = h.species as usize;
            sum[s] += h.vel.length_squared();
            count[s] += 1;
        }
        let s2 = self.scale * self.scale;
        (0..k)
            .map(|s| {
                let m = self.mix.as_ref().map_or(1.0, |t| t.mass[s]);
                m * sum[s] / (count[s].max(1) as f64 * V::D as f64 * s2)
            })
            .collect()
    }
    /// Collisions suffered by the particles of each species since the engine was built (each
    /// binary collision counts once for each partner's species; from the per-particle event
    /// counters, which wrap at 2^32 per particle). Differences between two calls count the
    /// collisions between them. O(N).
    pub fn species_collision_counts(&self) -> Vec<u64> {
        let mut sum = vec![0u64; self.species_count()];
        for h in &self.hot {
            sum[h.species as usize] += u64::from(h.counter);
        }
        sum
    }
    /// Real kinetic energy `E_engine / S^2` (O(1)).
    pub fn kinetic_energy_real(&self) -> f64 {
        self.kinetic / (self.scale * self.scale)
    }
    /// Engine temperature `T = 2 E / (N d)` (`m = k_B = 1`; docs/physics.md's
    /// `m <|v - u|^2>/d`, the mean velocity `u` being zero up to round-off). O(1).
    pub fn engine_temperature(&self) -> f64 {
        2.0 * self.kinetic / (self.n() as f64 * V::D as f64)
    }
    /// Real temperature `T_engine / S^2`, units of `T(0)`. O(1).
    pub fn temperature(&self) -> f64 {
        self.engine_temperature() / (self.scale * self.scale)
    }
    /// `ln T_real = ln T_engine - 2 ln S`, valid below the float range. O(1).
    pub fn ln_temperature(&self) -> f64 {
        self.engine_temperature().ln() - 2.0 * self.ln_scale
    }
    /// Total number of binary collisions since the origin.
    pub fn collisions(&self) -> u64 {
        self.counts.collisions
    }
    /// Collisions per particle: the mean number of collisions each particle suffered, both
    /// partners counted, `2 x binary collisions / N` (twice `tau` of (E 36) in the dilute
    /// limit); dimensionless.
    pub fn collisions_per_particle(&self) -> f64 {
        haff_theory::collisions_per_particle(self.counts.collisions, self.n())
    }
    /// Event counts by kind.
    pub fn event_counts(&self) -> EventCounts {
        self.counts
    }
    /// Wrapped position of particle `i` at the current time, in `[0, L)` per axis up to
    /// round-off of a few ulps at a wall (the cell index is authoritative).
    pub fn position(&self, i: usize) -> V {
        self.current_pos(self.slot_of_id[i])
    }
    /// Periodic image counters of particle `i`.
    pub fn image(&self, i: usize) -> V::Image {
        self.cold[self.slot_of_id[i] as usize].image
    }
    /// Unwrapped position `pos + image * L` of particle `i` at the current time.
    pub fn unwrapped_position(&self, i: usize) -> V {
        self.position(i) + V::image_to_vector(&self.image(i)) * self.geometry.side
    }
    /// Engine (rescaled) velocity of particle `i`.
    pub fn velocity(&self, i: usize) -> V {
        self.hot[self.slot_of_id[i] as usize].vel
    }
    /// Real velocity `v_engine / S` of particle `i`.
    pub fn velocity_real(&self, i: usize) -> V {
        self.velocity(i) / self.scale
    }
    /// All wrapped positions at the current time.
    pub fn positions(&self) -> impl ExactSizeIterator<Item = V> + '_ {
        (0..self.n()).map(|i| self.position(i))
    }
    /// All unwrapped positions at the current time.
    pub fn unwrapped_positions(&self) -> impl ExactSizeIterator<Item = V> + '_ {
        (0..self.n()).map(|i| self.unwrapped_position(i))
    }
    /// All engine velocities.
    pub fn velocities(&self) -> impl ExactSizeIterator<Item = V> + '_ {
        (0..self.n()).map(|i| self.velocity(i))
    }
    /// All real velocities.
    pub fn velocities_real(&self) -> impl ExactSizeIterator<Item = V> + '_ {
        (0..self.n()).map(|i| self.velocity_real(i))
    }
    /// Total momentum `sum m v` in engine units (zero up to round-off).
    pub fn total_momentum(&self) -> V {
        let mut p = V::zero();
        match &self.mix {
            None => {
                for h in &self.hot {
                    p += h.vel;
                }
            }
            Some(t) => {
                for h in &self.hot {
                    p += h.vel * t.mass[h.species as usize];
                }
            }
        }
        p
    }
    /// Total momentum in real units.
    pub fn total_momentum_real(&self) -> V {
        self.total_momentum() / self.scale
    }
    /// A copy of the dynamical state.
    pub fn snapshot(&self) -> Snapshot<V> {
        Snapshot {
            positions: self.positions().collect(),
            images: (0..self.n()).map(|i| self.image(i)).collect(),
            velocities: self.velocities().collect(),
            engine_time: self.engine_time(),
            real_time: self.real_time(),
            counts: self.counts,
            spins: self
                .rough
                .as_ref()
                .map_or_else(Vec::new, |r| r.spin.clone()),
        }
    }

    /// Squared contact distance of the particles in slots `i` and `j`.
    #[inline(always)]
    pub(super) fn contact2_of_slots(&self, i: u32, j: u32) -> f64 {
        match &self.mix {
            None => SIGMA2,
            Some(t) => {
                t.contact2[self.hot[i as usize].species as usize * t.k
                    + self.hot[j as usize].species as usize]
            }
        }
    }

    /// Deepest overlap `sigma_ij - |r_ij|` over all pairs at the current time (negative
    /// if none touch), found through the cell list (O(N)); `sigma_ij` the pair's contact
    /// distance.
    pub fn max_overlap(&self) -> f64 {
        let mut worst = f64::NEG_INFINITY;
        for i in 0..self.n() as u32 {
            let ri = self.current_pos(i);
            let st = self.stencil(&self.cold[i as usize].coords, None);
            for s in 0..st.len {
                let mut j = self.heads[st.cell(s) as usize];
                while j != NONE {
                    if j > i {
                        let shift = if st.interior { V::zero() } else { st.shift(s) };
                        let r = ri - (self.current_pos(j) + shift);
                        let contact = self.contact2_of_slots(i, j).sqrt();
                        worst = worst.max(contact - r.length_squared().sqrt());
                    }
                    j = self.links[j as usize].next;
                }
            }
        }
        worst
    }

    /// Engine memory: the capacities of all its buffers times their element sizes, in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.mix.as_ref().map_or(0, |t| 6 * t.k * t.k * 8)
            + self.hot.capacity() * std::mem::size_of::<Hot<V>>()
            + self.cold.capacity() * std::mem::size_of::<Cold<V>>()
            + self.links.capacity() * std::mem::size_of::<Link>()
            + self.heads.capacity() * std::mem::size_of::<u32>()
            + self.scratch_keys.capacity() * std::mem::size_of::<f64>()
            + self.queue.memory_bytes()
            + (self.id_of_slot.capacity() + self.slot_of_id.capacity() + self.new_of_old.capacity())
                * std::mem::size_of::<u32>()
            + self.sort_scratch.capacity() * std::mem::size_of::<u64>()
            + self
                .rough
                .as_ref()
                .map_or(0, |r| r.spin.capacity() * std::mem::size_of::<[f64; 3]>())
    }
}

#[cfg(test)]
mod tests;
