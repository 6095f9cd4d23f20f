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
//! - `persist.rs`: saving and restoring the exact engine state.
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
mod persist;
mod prediction;
mod rescale;
mod start;

use cells::*;
pub use prediction::contact_time;
use prediction::*;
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
        0.5 * self.hot.iter().map(|h| h.vel.length_squared()).sum::<f64>()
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
        for h in &self.hot {
            p += h.vel;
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
        }
    }

    /// Deepest overlap `sigma - |r_ij|` over all pairs at the current time (negative
    /// if none touch), found through the cell list (O(N)).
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
                        worst = worst.max(SIGMA - r.length_squared().sqrt());
                    }
                    j = self.links[j as usize].next;
                }
            }
        }
        worst
    }

    /// Engine memory: the capacities of all its buffers times their element sizes, in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.hot.capacity() * std::mem::size_of::<Hot<V>>()
            + self.cold.capacity() * std::mem::size_of::<Cold<V>>()
            + self.links.capacity() * std::mem::size_of::<Link>()
            + self.heads.capacity() * std::mem::size_of::<u32>()
            + self.scratch_keys.capacity() * std::mem::size_of::<f64>()
            + self.queue.memory_bytes()
            + (self.id_of_slot.capacity() + self.slot_of_id.capacity() + self.new_of_old.capacity())
                * std::mem::size_of::<u32>()
            + self.sort_scratch.capacity() * std::mem::size_of::<u64>()
    }
}

#[cfg(test)]
mod tests {
    use super::start::*;
    use super::*;
    use glam::{DVec2, DVec3};
    use rand::SeedableRng;

    /// The branch-free crossing time of `predict_crossing` equals, bit for bit and with the
    /// same axis and direction, the branchy form it replaced (kept here as the reference),
    /// for positions on, inside and a hair outside the cell walls (the last cell's upper wall
    /// is `L`), velocity components `+-0.0`, subnormal, ordinary and huge, and ties of two axes.
    #[test]
    fn branch_free_crossing_matches_the_branchy_form() {
        fn reference<V: Vector, Q: EventQueue>(sim: &Simulation<V, Q>, i: u32) -> (f64, u8, i8) {
            let h = sim.hot[i as usize];
            let cs = sim.geometry.cell_side;
            let (mut best, mut axis, mut dir) = (f64::INFINITY, 0u8, 1i8);
            for (k, &ck) in sim.cold[i as usize].coords.as_ref().iter().enumerate() {
                let v = h.vel.get(k);
                let x = h.pos.get(k);
                let dt = if v > 0.0 {
                    let wall = if ck + 1 == sim.m {
                        sim.geometry.side
                    } else {
                        f64::from(ck + 1) * cs
                    };
                    (wall - x) / v
                } else if v < 0.0 {
                    (f64::from(ck) * cs - x) / v
                } else {
                    continue;
                };
                if dt < best {
                    best = dt;
                    axis = k as u8;
                    dir = if v > 0.0 { 1 } else { -1 };
                }
            }
            ((h.time + best.max(0.0)).max(sim.now), axis, dir)
        }
        let p = MdParams {
            n_particles: 300,
            packing_fraction: 0.05,
            ..MdParams::default()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(21);
        let mut sim: Simulation<DVec3> = Simulation::new(&p, &mut rng).expect("start");
        let (cs, side, m) = (sim.geometry.cell_side, sim.geometry.side, sim.m);
        for trial in 0..200_000u32 {
            let mut coords = sim.cold[0].coords;
            let mut pos = DVec3::ZERO;
            let mut vel = DVec3::ZERO;
            for k in 0..3 {
                let ck = rng.random_range(0..m);
                coords.as_mut()[k] = ck;
                let lower = f64::from(ck) * cs;
                let upper = if ck + 1 == m {
                    side
                } else {
                    f64::from(ck + 1) * cs
                };
                let x = match rng.random_range(0..6u32) {
                    0 => lower,
                    1 => upper,
                    2 => f64::from_bits(lower.to_bits().saturating_sub(1)),
                    3 => f64::from_bits(upper.to_bits() + 1),
                    // Ties: the same offset from the wall on every axis.
                    4 => lower + 0.25 * cs,
                    _ => lower + rng.random::<f64>() * (upper - lower),
                };
                let v = match rng.random_range(0..8u32) {
                    0 => 0.0,
                    1 => -0.0,
                    2 => 5e-324,
                    3 => -5e-324,
                    4 => 1e300,
                    5 => {
                        if trial % 2 == 0 {
                            1.0
                        } else {
                            -1.0
                        }
                    }
                    _ => rng.random::<f64>() * 4.0 - 2.0,
                };
                pos.set(k, x);
                vel.set(k, v);
            }
            sim.cold[0].coords = coords;
            sim.hot[0].pos = pos;
            sim.hot[0].vel = vel;
            let expected = reference(&sim, 0);
            sim.predict_crossing(0);
            let c = &sim.cold[0];
            assert_eq!(
                (c.t_cross.to_bits(), c.cross_axis, c.cross_dir),
                (expected.0.to_bits(), expected.1, expected.2),
                "x = {pos:?}, v = {vel:?}, cell {coords:?}"
            );
        }
    }

    /// The skip of a packed group ([`may_beat`]) never drops a pair that would have won:
    /// whenever it says no, the branch-free contact time is not below the best so far.
    /// Adversarial inputs: bests within a few ulps of the pair's own time and of the bound
    /// `c / (2 |b|)`, grazing pairs (`v^2 = b^2 / r^2`, `disc = 0` up to round-off), pairs at
    /// contact and overlapping (`c <= 0`), `b = -0.0`, NaN, `best = 0`, `+inf` and subnormal,
    /// `|b|` over the whole range where `b^2` is a normal number.
    #[test]
    // `!(t < best)`: "not a winner", NaN included.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn skipped_groups_hold_no_winner() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let ulps = |x: f64, k: i64| f64::from_bits((x.to_bits() as i64 + k) as u64);
        let mut checked = 0u64;
        let mut check = |b: f64, r2: f64, v2: f64, best: f64| {
            let t = contact_time_from(b, r2, v2);
            if !may_beat(b, r2, skip_bound(best)) {
                assert!(
                    !(t < best),
                    "skipped a winner: b = {b:e}, r2 = {r2:e}, v2 = {v2:e}, t = {t:e}, best = {best:e}"
                );
            }
            checked += 1;
        };
        for _ in 0..200_000 {
            // |b| log-uniform over [1e-150, 1e150]; c from overlapping to far.
            let b = -(10f64).powf(rng.random_range(-150.0..150.0));
            let c = match rng.random_range(0..6u32) {
                0 => -rng.random::<f64>() * 0.5,
                1 => 0.0,
                2 => f64::EPSILON * f64::from(rng.random_range(1..8u32)),
                3 => CONTACT_SLACK * rng.random::<f64>() * 2.0,
                _ => 10.0 * rng.random::<f64>(),
            };
            let r2 = SIGMA2 + c;
            // Cauchy-Schwarz: v^2 >= b^2 / r^2 (equality: a head-on pair, disc = b^2 - ...).
            let grazing = b * b / r2;
            let v2 = match rng.random_range(0..3u32) {
                0 => grazing,
                1 => grazing * (1.0 + rng.random::<f64>()),
                _ => grazing * (1.0 + 1e3 * rng.random::<f64>()),
            };
            let t = contact_time_from(b, r2, v2);
            let bound_time = c / (2.0 * -b);
            for base in [t, bound_time] {
                if base.is_finite() {
                    for k in -4..=4 {
                        check(b, r2, v2, ulps(base, k).max(0.0));
                    }
                }
            }
            for best in [0.0, f64::INFINITY, 5e-324, f64::MIN_POSITIVE, 1.0] {
                check(b, r2, v2, best);
            }
        }
        for best in [0.0, 1.0, f64::INFINITY] {
            for (b, r2, v2) in [
                (-0.0, 2.0, 1.0),
                (0.0, 2.0, 1.0),
                (f64::NAN, 2.0, 1.0),
                (-1.0, f64::NAN, 1.0),
                (-1.0, 2.0, f64::NAN),
                (-1.0, 0.5, 1.0),
                (-1.0, SIGMA2, 1.0),
            ] {
                check(b, r2, v2, best);
            }
        }
        assert!(checked > 2_000_000);
    }

    /// The branch-free and the packed (AVX) contact times agree bit for bit (so a dense
    /// gas's results do not depend on the CPU), and with the branchy (dilute) one to
    /// round-off, including overlapping, receding, grazing and missing pairs.
    #[test]
    fn contact_time_kernels_agree_bitwise() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut b = [0.0f64; LANES];
        let mut r2 = [0.0f64; LANES];
        let mut v2 = [0.0f64; LANES];
        for round in 0..20_000 {
            for l in 0..LANES {
                let r = DVec3::random_gaussian(&mut rng) * (0.3 + 2.0 * rng.random::<f64>());
                let v = DVec3::random_gaussian(&mut rng);
                let (r, v) = match round % 4 {
                    // Exactly touching, exactly zero relative velocity, and exact zeros.
                    0 => (r / r.length(), v),
                    1 => (r, DVec3::ZERO),
                    2 if l == 0 => (DVec3::ZERO, v),
                    _ => (r, v),
                };
                let scalar = contact_time(r, v);
                let branchless = contact_time_branchless(r, v);
                // The two discriminants differ by round-off only (within a few sigma):
                // the same times to a few ulps, and the same verdict away from grazing.
                let grazing = {
                    let d = v.length_squared() * SIGMA2 - r.cross_squared(v);
                    d.abs() <= 1e-12 * (v.length_squared() * r.length_squared()).max(1e-300)
                };
                if scalar.is_finite() && branchless.is_finite() {
                    assert!(
                        (scalar - branchless).abs() <= 1e-12 * scalar + 1e-15 || grazing,
                        "r = {r:?}, v = {v:?}: {scalar} vs {branchless}"
                    );
                } else {
                    assert!(
                        scalar.to_bits() == branchless.to_bits() || grazing,
                        "r = {r:?}, v = {v:?}: {scalar} vs {branchless}"
                    );
                }
                b[l] = r.dot(v);
                r2[l] = r.length_squared();
                v2[l] = v.length_squared();
            }
            #[cfg(target_arch = "x86_64")]
            if cpu_has_avx() {
                // SAFETY: AVX is present.
                let packed = unsafe { contact_times_avx(&b, &r2, &v2) };
                for l in 0..LANES {
                    let scalar = contact_time_from(b[l], r2[l], v2[l]);
                    assert_eq!(packed[l].to_bits(), scalar.to_bits(), "lane {l}");
                }
            }
        }
        // A 2D pair approaching head-on from distance 3: contact after (3 - 1) / 2 = 1.
        let t = contact_time(DVec2::new(3.0, 0.0), DVec2::new(-2.0, 0.0));
        assert!((t - 1.0).abs() < 1e-15);
        // Receding, and missing (impact parameter 1.5 > sigma).
        assert_eq!(
            contact_time(DVec2::new(3.0, 0.0), DVec2::new(2.0, 0.0)),
            f64::INFINITY
        );
        assert_eq!(
            contact_time(DVec2::new(3.0, 1.5), DVec2::new(-2.0, 0.0)),
            f64::INFINITY
        );
        // Overlapping and approaching: at once.
        assert_eq!(
            contact_time(DVec2::new(0.9, 0.0), DVec2::new(-1.0, 0.0)),
            0.0
        );
    }

    /// Far pairs (dilute gases: partners up to thousands of sigma away) meet exactly at
    /// contact: advanced to the predicted time, `|r + v t| = sigma` to round-off of the
    /// positions (`~ulp(r)`). With the discriminant taken as `b^2 - v^2 (r^2 - sigma^2)` the
    /// miss was up to `1e-9 sigma` at `r = 3000`.
    #[test]
    fn far_pairs_meet_at_contact() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let mut worst: f64 = 0.0;
        for _ in 0..100_000 {
            let distance = 10f64.powf(1.0 + 3.0 * rng.random::<f64>());
            let dir = DVec3::random_unit(&mut rng);
            let r = dir * distance;
            // Aim at a random point of the target disk (impact parameter below sigma).
            let mut side = DVec3::random_unit(&mut rng);
            side -= dir * side.dot(dir);
            let aim = side.normalize() * (0.999 * rng.random::<f64>());
            let speed = 0.1 + 3.0 * rng.random::<f64>();
            let v = (aim - r).normalize() * speed;
            let t = contact_time(r, v);
            assert!(t.is_finite(), "r = {r:?}, v = {v:?}");
            let miss = ((r + v * t).length() - SIGMA).abs();
            // Position round-off: a few ulps of |r| (the subtraction r + v t).
            worst = worst.max(miss / distance);
            assert!(
                miss <= 1e-14 * distance.max(1.0),
                "r = {distance}: missed by {miss:e}"
            );
        }
        eprintln!("worst miss / distance: {worst:e}");
    }

    #[test]
    fn per_particle_records_are_one_cache_line() {
        assert_eq!(std::mem::size_of::<Hot<DVec2>>(), 64);
        assert_eq!(std::mem::size_of::<Hot<DVec3>>(), 64);
        assert_eq!(std::mem::size_of::<Cold<DVec2>>(), 64);
        assert_eq!(std::mem::size_of::<Cold<DVec3>>(), 64);
        assert_eq!(std::mem::align_of::<Hot<DVec3>>(), 64);
    }

    /// The insertion grid holds at most 2 N cells whatever the density (it held up to 1024^3
    /// for dilute spheres: 4 GB at N = 1e6, phi = 5e-4), and cells of side >= sigma.
    #[test]
    fn insertion_grid_is_bounded_by_the_particle_count() {
        for (d, n, phi) in [
            (3, 1_000_000, 5e-4),
            (3, 30_000, 5e-4),
            (2, 1_000_000, 1e-6),
            (3, 1000, 0.25),
            (2, 2, 0.01),
        ] {
            let dim = Dim::new(d as u32).expect("d");
            let side = crate::vector::box_side_dim(dim, n, phi, SIGMA);
            let m = insertion_cells_per_axis(d, n, side);
            let cells = (m as f64).powi(d as i32);
            assert!(
                cells <= 2.0 * n as f64,
                "d = {d}, N = {n}, phi = {phi}: {cells} cells"
            );
            assert!(side / m as f64 >= SIGMA, "cell side below sigma");
            assert!(m == 1 || m >= 3);
        }
        // Dense enough that the sigma bound binds: cells of side about sigma.
        let side = crate::vector::box_side_dim(Dim::Two, 10_000, 0.4, SIGMA);
        assert_eq!(
            insertion_cells_per_axis(2, 10_000, side),
            side.floor() as usize
        );
    }

    #[test]
    fn morton_order_interleaves_bits() {
        assert_eq!(morton(&[0, 0]), 0);
        assert_eq!(morton(&[1, 0]), 1);
        assert_eq!(morton(&[0, 1]), 2);
        assert_eq!(morton(&[3, 3]), 15);
        assert_eq!(morton(&[1, 1, 1]), 7);
        assert_eq!(morton(&[2, 0, 0]), 8);
        // Fits in 32 bits for the largest grids (2^14 per axis in 2D, 2^10 in 3D).
        assert!(morton(&[(1 << 14) - 1, (1 << 14) - 1]) < 1 << 32);
        assert!(morton(&[1023, 1023, 1023]) < 1 << 32);
    }
}
