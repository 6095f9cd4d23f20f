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

/// "No particle" in the intrusive lists and as "no partner".
const NONE: u32 = u32::MAX;

/// `sigma^2`.
const SIGMA2: f64 = SIGMA * SIGMA;

/// Partners collected per batch in a neighbour scan (see `Simulation::scan`).
const GATHER: usize = 48;

/// Pairs tested together in the packed (dense-gas) pair test.
const LANES: usize = 4;

/// Base-3 digits of `0..27`: the offsets (0, 1, 2 for -1, 0, +1) of each stencil cell.
const DIGITS: [[u8; 3]; 27] = {
    let mut t = [[0u8; 3]; 27];
    let mut c = 0;
    while c < 27 {
        t[c] = [(c % 3) as u8, ((c / 3) % 3) as u8, (c / 9) as u8];
        c += 1;
    }
    t
};

/// The cells to search and the image shift of each.
///
/// The arrays are left uninitialised beyond `len` (zeroing them was a visible
/// cost of every prediction); entries are only read below `len`.
struct Stencil<V> {
    cells: [MaybeUninit<u32>; 27],
    shifts: [MaybeUninit<V>; 27],
    len: usize,
    /// No cell of the stencil wraps through the box: every shift is zero (and
    /// `shifts` is not written).
    interior: bool,
}

impl<V: Copy> Stencil<V> {
    #[inline(always)]
    fn push(&mut self, cell: u32, shift: V) {
        self.cells[self.len] = MaybeUninit::new(cell);
        self.shifts[self.len] = MaybeUninit::new(shift);
        self.len += 1;
    }
    #[inline(always)]
    fn push_interior(&mut self, cell: u32) {
        self.cells[self.len] = MaybeUninit::new(cell);
        self.len += 1;
    }
    #[inline(always)]
    fn cell(&self, s: usize) -> u32 {
        debug_assert!(s < self.len);
        // SAFETY: entries below `len` were written by `push`.
        unsafe { self.cells[s].assume_init() }
    }
    #[inline(always)]
    fn shift(&self, s: usize) -> V {
        debug_assert!(s < self.len);
        // SAFETY: callers pass s < len (indices produced while walking 0..len).
        unsafe { self.shifts.get_unchecked(s).assume_init() }
    }
}

/// [`contact_time_from`] for four pairs with AVX intrinsics; bit-identical to it
/// (`max_pd(x, 0)` is `x > 0 ? x : 0`, as the scalar selects; no FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn contact_times_avx(
    b: &[f64; LANES],
    r2: &[f64; LANES],
    v2: &[f64; LANES],
) -> [f64; LANES] {
    use std::arch::x86_64::*;
    let mut out = [0.0f64; LANES];
    // SAFETY: the pointers cover four f64 each (unaligned loads and stores).
    unsafe {
        let b = _mm256_loadu_pd(b.as_ptr());
        let r2 = _mm256_loadu_pd(r2.as_ptr());
        let v2 = _mm256_loadu_pd(v2.as_ptr());
        let zero = _mm256_setzero_pd();
        let c = _mm256_sub_pd(r2, _mm256_set1_pd(SIGMA2));
        let bb = _mm256_mul_pd(b, b);
        let disc = _mm256_sub_pd(bb, _mm256_mul_pd(v2, c));
        let c_pos = _mm256_max_pd(c, zero);
        let disc_pos = _mm256_max_pd(disc, zero);
        let t = _mm256_div_pd(c_pos, _mm256_sub_pd(_mm256_sqrt_pd(disc_pos), b));
        let sliding = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_LE_OQ>(c, _mm256_set1_pd(CONTACT_SLACK)),
            _mm256_cmp_pd::<_CMP_LE_OQ>(
                bb,
                _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(SLIDING_COS2), r2), v2),
            ),
        );
        let ok = _mm256_andnot_pd(
            sliding,
            _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_LT_OQ>(b, zero),
                _mm256_cmp_pd::<_CMP_GE_OQ>(disc, zero),
            ),
        );
        let res = _mm256_blendv_pd(_mm256_set1_pd(f64::INFINITY), t, ok);
        _mm256_storeu_pd(out.as_mut_ptr(), res);
    }
    out
}

/// Whether the CPU supports AVX (run-time detection).
fn cpu_has_avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Hint the CPU to fetch particle `j`'s data (no effect on results).
#[inline(always)]
fn prefetch<T>(data: &[T], j: u32) {
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(p) = data.get(j as usize) {
            // SAFETY: a prefetch of a valid address has no architectural effect.
            #[allow(unused_unsafe)]
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                    (p as *const T).cast::<i8>(),
                );
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (data, j);
    }
}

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

/// From this packing fraction on, pair tests are branch-free (see `Simulation::branchless`).
const BRANCHLESS_FROM_PHI: f64 = 0.1;

/// Morton (Z-order) key of cell coordinates: the bits of the coordinates interleaved
/// (each coordinate has at most 14 bits in 2D and 10 in 3D, as `M^d <= 2^28`), so the
/// key fits in 32 bits.
fn morton(coords: &[i32]) -> u64 {
    let d = coords.len();
    let bits = 32 / d;
    let mut key = 0u64;
    for b in 0..bits {
        for (k, &c) in coords.iter().enumerate() {
            key |= (((c as u64) >> b) & 1) << (b * d + k);
        }
    }
    key
}

/// Above this packing fraction the start is a lattice; below, random sequential insertion.
fn insertion_limit(d: usize) -> f64 {
    if d == 2 {
        0.40
    } else {
        0.25
    }
}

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

/// Time until contact of a pair at separation `r` (minimum-image, from j to i)
/// with relative velocity `v = v_i - v_j`: `b = r.v`; none (`+inf`) if `b >= 0` (receding);
/// the discriminant `disc = b^2 - v^2 (r^2 - sigma^2)`, evaluated as
/// `v^2 sigma^2 - |r x v|^2` (Lagrange's identity, [`Vector::cross_squared`]); none if
/// `disc < 0`; `t = (r^2 - sigma^2) / (-b + sqrt(disc))` (the smaller root of
/// `|r + v t| = sigma` in the form without cancellation); an approaching pair found overlapping
/// (`r^2 < sigma^2`, by round-off) collides at once, `t = 0`, unless it is sliding at contact
/// (within [`CONTACT_SLACK`] of contact with `|s.g| <= 1e-12 |g|`, [`SLIDING_COS2`]): then
/// none. Units: `r` in sigma, `v` in engine velocity units; `t` in engine time units.
///
/// Why the cross product: `b^2` and `v^2 r^2` are both about `(r v)^2`, so for a pair `r`
/// apart their difference loses `log10(r^2)` digits: at `r = 3000 sigma` (dilute gases,
/// `phi = 1e-6`, cells of 1500 sigma) the contact time of a head-on pair came out `1e-9`
/// time units wrong and the pair met `1e-9 sigma` deep. `|r x v|^2` is the squared impact
/// parameter times `v^2`, computed without that cancellation.
#[inline(always)]
// The negated comparisons are deliberate: they also reject NaN.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn contact_time<V: Vector>(r: V, v: V) -> f64 {
    let b = r.dot(v);
    // `!(b < 0)` also rejects NaN.
    if !(b < 0.0) {
        return f64::INFINITY;
    }
    let v2 = v.length_squared();
    let r2 = r.length_squared();
    let c = r2 - SIGMA2;
    if c <= CONTACT_SLACK && b * b <= SLIDING_COS2 * r2 * v2 {
        return f64::INFINITY;
    }
    let disc = v2 * SIGMA2 - r.cross_squared(v);
    if !(disc >= 0.0) {
        return f64::INFINITY;
    }
    if c <= 0.0 {
        return 0.0;
    }
    c / (disc.sqrt() - b)
}

/// `r^2 - sigma^2` below which a pair counts as at contact (a gap below `5e-13 sigma`).
const CONTACT_SLACK: f64 = 1e-12;

/// `cos^2` of the angle between `r` and `v` below which a pair at contact is sliding, not
/// approaching: `|s.g| <= 1e-12 |g|`.
///
/// Why: after a collision with `alpha = 0` the normal relative velocity is zero, and its
/// computed value is a few ulps of either sign; taken as an approach, the pair collided again
/// at the same instant, with nothing to lose, over and over (a zero-time loop that looked like
/// an inelastic collapse). Round-off gives `|s.g| ~ 1e-15 |g|`; a real approach this slow at
/// contact would change the velocities by less than `1e-12 |g|` and overlap by less than
/// `1e-12 sigma` before the pair slides apart.
const SLIDING_COS2: f64 = 1e-24;

/// The contact time without data-dependent branches, for dense gases (`phi >= 0.1`): in a
/// neighbour scan half the pairs recede, at random, so the branchy form pays a
/// misprediction per pair while this one pipelines the square root and division of
/// consecutive pairs. It takes the discriminant as `b^2 - v^2 (r^2 - sigma^2)`: partners
/// are within a few sigma there (cells of about sigma), so the cancellation that
/// [`contact_time`] avoids costs at most a few ulps, and the packed form stays at three
/// dot products per pair. Same value as [`contact_time_from`] and the AVX lanes, bit for bit.
#[inline(always)]
fn contact_time_branchless<V: Vector>(r: V, v: V) -> f64 {
    contact_time_from(r.dot(v), r.length_squared(), v.length_squared())
}

/// The branch-free contact time from `b = r.v`, `r^2`, `v^2` (selects, no branches,
/// so that it also vectorises).
#[inline(always)]
fn contact_time_from(b: f64, r2: f64, v2: f64) -> f64 {
    let c = r2 - SIGMA2;
    let bb = b * b;
    let disc = bb - v2 * c;
    let c_pos = if c > 0.0 { c } else { 0.0 };
    let disc_pos = if disc > 0.0 { disc } else { 0.0 };
    let t = c_pos / (disc_pos.sqrt() - b);
    let sliding = (c <= CONTACT_SLACK) & (bb <= SLIDING_COS2 * r2 * v2);
    // `&`, not `&&`: no short-circuit branch, so the select vectorises.
    if (b < 0.0) & (disc >= 0.0) & !sliding {
        t
    } else {
        f64::INFINITY
    }
}

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    /// A new system in the paper's start protocol (Sec. IV): uniform random
    /// non-overlapping positions by random sequential insertion with the cell
    /// grid for `phi <= 0.40` (disks) / `0.25` (spheres); above, the best of
    /// the square/triangular (disks) or simple-cubic/fcc (spheres) lattices
    /// filling the box (random vacancies when the site count exceeds `N`),
    /// each particle displaced uniformly within half the gap to its
    /// neighbours. Maxwellian velocities with zero total momentum, scaled to
    /// `T = m <|v|^2>/d = 1` exactly. Call [`Simulation::equilibrate`] next for
    /// the elastic run of the protocol.
    ///
    /// Errors: invalid parameters (naming the field and its range), a box
    /// smaller than 3 sigma, or a failed insertion/lattice.
    pub fn new(params: &MdParams, rng: &mut Xoshiro256PlusPlus) -> Result<Self, MdError> {
        let geometry = params.geometry::<V>()?;
        let n = params.n_particles;
        let positions = if params.packing_fraction <= insertion_limit(V::D) {
            random_insertion::<V>(n, &geometry, rng)?
        } else {
            lattice_start::<V>(n, geometry.side, rng)?
        };
        let velocities = maxwellian::<V>(n, rng);
        Self::from_parts(params.clone(), geometry, positions, velocities)
    }

    /// A system in a given state, e.g. a frame of an earlier run: `positions` (any real
    /// coordinates; wrapped into the box, which has the side of `params`; image counters start
    /// at zero) and engine `velocities` (taken as they are; the temperature unit is then
    /// theirs). Pairs closer than `sigma (1 - 1e-9)` are rejected with [`MdError::Overlap`]
    /// naming the first pair in id order ([`Simulation::first_overlap`], through the cell
    /// lists).
    pub fn from_state(
        params: &MdParams,
        positions: &[V],
        velocities: &[V],
    ) -> Result<Self, MdError> {
        let geometry = params.geometry::<V>()?;
        let n = params.n_particles;
        if positions.len() != n || velocities.len() != n {
            return Err(MdError::invalid(
                "positions/velocities",
                format!("{} / {} entries", positions.len(), velocities.len()),
                format!("exactly n_particles = {n} each"),
            ));
        }
        let side = geometry.side;
        let mut wrapped = Vec::with_capacity(n);
        for (i, p) in positions.iter().enumerate() {
            let mut w = *p;
            for k in 0..V::D {
                let x = p.get(k);
                let v = velocities[i].get(k);
                if !(x.is_finite() && v.is_finite()) {
                    return Err(MdError::invalid(
                        "positions/velocities",
                        format!("particle {i}: x = {x}, v = {v}"),
                        "finite numbers",
                    ));
                }
                let mut y = x.rem_euclid(side);
                if y >= side {
                    y = 0.0;
                }
                w.set(k, y);
            }
            wrapped.push(w);
        }
        let sim = Self::from_parts(params.clone(), geometry, wrapped, velocities.to_vec())?;
        if let Some((i, j, distance)) = sim.first_overlap(SIGMA * (1.0 - 1e-9)) {
            return Err(MdError::Overlap { i, j, distance });
        }
        Ok(sim)
    }

    /// The first pair (in id order: smallest `i`, then smallest `j > i`) closer than `limit`
    /// at the current time, with its distance (sigma), found through the cell lists (O(N)).
    pub fn first_overlap(&self, limit: f64) -> Option<(usize, usize, f64)> {
        let limit2 = limit * limit;
        for i in 0..self.n() {
            let si = self.slot_of_id[i];
            let ri = self.current_pos(si);
            let st = self.stencil(&self.cold[si as usize].coords, None);
            let mut best: Option<(usize, f64)> = None;
            for s in 0..st.len {
                let mut j = self.heads[st.cell(s) as usize];
                while j != NONE {
                    let id = self.id_of_slot[j as usize] as usize;
                    if id > i && best.is_none_or(|(b, _)| id < b) {
                        let shift = if st.interior { V::zero() } else { st.shift(s) };
                        let r2 = (ri - (self.current_pos(j) + shift)).length_squared();
                        if r2 < limit2 {
                            best = Some((id, r2.sqrt()));
                        }
                    }
                    j = self.links[j as usize].next;
                }
            }
            if let Some((j, distance)) = best {
                return Some((i, j, distance));
            }
        }
        None
    }

    /// Flat-index strides, cell count and stencil offsets of a grid of `m` cells per axis.
    #[allow(clippy::type_complexity)]
    fn layout(m: usize) -> ([u32; 3], usize, [i32; 27], [[[i32; 9]; 2]; 3]) {
        let mut stride = [0u32; 3];
        let mut total = 1usize;
        for s in stride.iter_mut().take(V::D) {
            *s = total as u32;
            total *= m;
        }
        // The same enumeration as `stencil` (digit k of a combination is the offset along
        // the k-th axis; for a layer, the free axes take the digits in order).
        let mut full_offsets = [0i32; 27];
        for (combo, digits) in DIGITS.iter().enumerate().take(3usize.pow(V::D as u32)) {
            full_offsets[combo] = (0..V::D)
                .map(|k| (i32::from(digits[k]) - 1) * stride[k] as i32)
                .sum();
        }
        let mut layer_offsets = [[[0i32; 9]; 2]; 3];
        for (axis, per_axis) in layer_offsets.iter_mut().enumerate().take(V::D) {
            for (up, offs) in per_axis.iter_mut().enumerate() {
                let fixed: i32 = if up == 1 { 1 } else { -1 };
                for (combo, digits) in DIGITS.iter().enumerate().take(3usize.pow(V::D as u32 - 1)) {
                    offs[combo] = (0..V::D)
                        .map(|k| {
                            let o = if k == axis {
                                fixed
                            } else {
                                i32::from(digits[k - usize::from(k > axis)]) - 1
                            };
                            o * stride[k] as i32
                        })
                        .sum();
                }
            }
        }
        (stride, total, full_offsets, layer_offsets)
    }

    fn from_parts(
        params: MdParams,
        geometry: Geometry,
        positions: Vec<V>,
        velocities: Vec<V>,
    ) -> Result<Self, MdError> {
        let n = positions.len();
        let m = geometry.cells_per_axis;
        let (stride, total, full_offsets, layer_offsets) = Self::layout(m);
        let branchless = params.packing_fraction >= BRANCHLESS_FROM_PHI;
        let mut sim = Simulation {
            alpha: params.alpha,
            params,
            geometry,
            m: m as i32,
            stride,
            full_offsets,
            layer_offsets,
            hot: Vec::with_capacity(n),
            cold: Vec::with_capacity(n),
            links: Vec::with_capacity(n),
            heads: Vec::with_capacity(total),
            queue: Q::from_keys(&[]),
            scratch_keys: Vec::with_capacity(n),
            now: 0.0,
            engine_offset: 0.0,
            real_base: 0.0,
            scale: 1.0,
            ln_scale: 0.0,
            kinetic: 0.0,
            kinetic_ref: 0.0,
            counts: EventCounts::default(),
            next_rebase_at: REBASE_EVERY_N * n as u64,
            id_of_slot: (0..n as u32).collect(),
            slot_of_id: (0..n as u32).collect(),
            sort_scratch: Vec::with_capacity(n),
            new_of_old: vec![0; n],
            branchless: false,
            avx: cpu_has_avx(),
            stall_time: f64::NEG_INFINITY,
            stall_count: 0,
            idle_events: 0,
            tc_engine: 0.0,
            threshold_engine_sq: 0.0,
            recent: Box::new([Recent::default(); RECENT]),
            recent_next: 0,
        };
        sim.refresh_protection();
        // Huge pages before the buffers are first touched (see `advise_huge_pages`).
        advise_huge_pages(&sim.hot);
        advise_huge_pages(&sim.cold);
        advise_huge_pages(&sim.links);
        advise_huge_pages(&sim.heads);
        sim.links.resize(
            n,
            Link {
                next: NONE,
                prev: NONE,
            },
        );
        sim.heads.resize(total, NONE);
        for (p, v) in positions.iter().zip(&velocities) {
            sim.hot.push(Hot {
                pos: *p,
                vel: *v,
                time: 0.0,
                counter: 0,
            });
            let coords = sim.cell_coords_of(*p);
            sim.cold.push(Cold {
                t_coll: f64::INFINITY,
                t_cross: f64::INFINITY,
                t_last: f64::NEG_INFINITY,
                partner: NONE,
                partner_counter: 0,
                cell: sim.flat(&coords),
                coords,
                image: V::Image::default(),
                zero_streak: 0,
                cross_axis: 0,
                cross_dir: 1,
            });
        }
        sim.branchless = branchless;
        for i in 0..n as u32 {
            sim.link(i);
        }
        sim.renumber();
        sim.kinetic = sim.kinetic_energy_exact();
        sim.kinetic_ref = sim.kinetic;
        for i in 0..n as u32 {
            sim.predict_full(i);
            sim.predict_crossing(i);
        }
        sim.rebuild_queue();
        Ok(sim)
    }

    // ----------------------------------------------------------------- cells

    /// Cell coordinates of a wrapped position (clamped into the grid).
    fn cell_coords_of(&self, p: V) -> V::Image {
        let mut c = V::Image::default();
        let inv = 1.0 / self.geometry.cell_side;
        for (k, ck) in c.as_mut().iter_mut().enumerate() {
            let raw = (p.get(k) * inv).floor();
            *ck = (raw.max(0.0) as i32).min(self.m - 1);
        }
        c
    }

    #[inline(always)]
    fn flat(&self, coords: &V::Image) -> u32 {
        let mut f = 0u32;
        for (k, &c) in coords.as_ref().iter().enumerate() {
            f += c as u32 * self.stride[k];
        }
        f
    }

    #[inline(always)]
    fn link(&mut self, i: u32) {
        let cell = self.cold[i as usize].cell as usize;
        let head = self.heads[cell];
        self.links[i as usize] = Link {
            next: head,
            prev: NONE,
        };
        if head != NONE {
            self.links[head as usize].prev = i;
        }
        self.heads[cell] = i;
    }

    #[inline(always)]
    fn unlink(&mut self, i: u32) {
        let Link { next, prev } = self.links[i as usize];
        if prev == NONE {
            let cell = self.cold[i as usize].cell as usize;
            self.heads[cell] = next;
        } else {
            self.links[prev as usize].next = next;
        }
        if next != NONE {
            self.links[next as usize].prev = prev;
        }
    }

    /// The neighbour cell at offset `o` (0, 1, 2 for -1, 0, +1) of coordinate `c` along
    /// one axis, and the shift to add to a position in it to image it next to `c`.
    #[inline(always)]
    fn axis_neighbour(&self, c: i32, o: usize) -> (i32, f64) {
        let side = self.geometry.side;
        match o {
            0 if c == 0 => (self.m - 1, -side),
            0 => (c - 1, 0.0),
            1 => (c, 0.0),
            _ if c == self.m - 1 => (0, side),
            _ => (c + 1, 0.0),
        }
    }

    // ------------------------------------------------------------ prediction

    /// The cells of the full `3^d` stencil around `coords` (`layer = None`), or of the
    /// `3^(d-1)` layer at offset `+1`/`-1` along `axis` (`layer = Some((axis, dir))`),
    /// each with the shift that images its particles next to `coords`.
    #[inline(always)]
    fn stencil(&self, coords: &V::Image, layer: Option<(usize, i8)>) -> Stencil<V> {
        let c = coords.as_ref();
        let mut st = Stencil {
            cells: [MaybeUninit::uninit(); 27],
            shifts: [MaybeUninit::uninit(); 27],
            len: 0,
            interior: false,
        };
        // Fast path away from the box faces: fixed flat offsets, no image shifts.
        if c.iter().all(|&ck| ck >= 1 && ck <= self.m - 2) {
            let base = self.flat(coords) as i64;
            let offsets: &[i32] = match layer {
                None => &self.full_offsets[..3usize.pow(V::D as u32)],
                Some((axis, dir)) => {
                    &self.layer_offsets[axis][usize::from(dir > 0)][..3usize.pow(V::D as u32 - 1)]
                }
            };
            for &o in offsets {
                st.push_interior((base + i64::from(o)) as u32);
            }
            st.interior = true;
            return st;
        }
        let mut contrib = [[0u32; 3]; 3];
        let mut shift_k = [[0.0f64; 3]; 3];
        for k in 0..V::D {
            for o in 0..3 {
                let (ck, sk) = self.axis_neighbour(c[k], o);
                contrib[k][o] = ck as u32 * self.stride[k];
                shift_k[k][o] = sk;
            }
        }
        let (combos, axis, fixed) = match layer {
            None => (3usize.pow(V::D as u32), usize::MAX, 0),
            Some((axis, dir)) => (
                3usize.pow(V::D as u32 - 1),
                axis,
                if dir > 0 { 2 } else { 0 },
            ),
        };
        for digits in &DIGITS[..combos] {
            let mut cell = 0u32;
            let mut shift = V::zero();
            for k in 0..V::D {
                let o = if k == axis {
                    fixed
                } else {
                    // Free axes take the digits in order, skipping the fixed axis.
                    digits[k - usize::from(k > axis)] as usize
                };
                cell += contrib[k][o];
                shift.set(k, shift_k[k][o]);
            }
            st.push(cell, shift);
        }
        st
    }

    /// Earliest collision of `i` (at `ri`, velocity `vi`, at the current clock) with
    /// the particles of the stencil's cells: `(dt, partner, partner counter)`.
    ///
    /// Two passes: walk the lists (compact `links` array) collecting partners and
    /// prefetching their data, then test them; so the cache misses on the partners
    /// overlap instead of queueing behind each other.
    #[inline(always)]
    fn scan(&self, ri: V, vi: V, st: &Stencil<V>) -> (f64, u32, u32) {
        let mut best = (f64::INFINITY, NONE, 0u32);
        // Load every head first (independent loads, no branches), and note the non-empty
        // cells in a bit mask, so that empty cells (most of them in a dense gas) cost no
        // mispredicted branch.
        let mut heads = [NONE; 27];
        let mut mask = 0u32;
        for (s, head) in heads.iter_mut().enumerate().take(st.len) {
            // SAFETY: stencil cells are < M^d = heads.len() (built from coordinates in 0..M).
            let h = unsafe { *self.heads.get_unchecked(st.cell(s) as usize) };
            *head = h;
            mask |= u32::from(h != NONE) << s;
        }
        let mut batch = [MaybeUninit::<(u32, u8)>::uninit(); GATHER];
        let mut len = 0;
        while mask != 0 {
            let s = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let mut j = heads[s];
            loop {
                prefetch(&self.hot, j);
                batch[len] = MaybeUninit::new((j, s as u8));
                len += 1;
                if len == GATHER {
                    self.test_batch(ri, vi, &batch[..len], st, &mut best);
                    len = 0;
                }
                // SAFETY: list entries are particle indices < N = links.len().
                j = unsafe { self.links.get_unchecked(j as usize).next };
                if j == NONE {
                    break;
                }
            }
        }
        self.test_batch(ri, vi, &batch[..len], st, &mut best);
        best
    }

    #[inline(always)]
    fn test_batch(
        &self,
        ri: V,
        vi: V,
        batch: &[MaybeUninit<(u32, u8)>],
        st: &Stencil<V>,
        best: &mut (f64, u32, u32),
    ) {
        let mut rest = batch;
        if self.branchless {
            // Four pairs at a time in component-major lanes, so the compiler can use
            // packed square roots and divisions. Same operations in the same order as
            // the scalar path: the times are bit-identical.
            while rest.len() >= LANES {
                let (chunk, tail) = rest.split_at(LANES);
                #[cfg(target_arch = "x86_64")]
                if self.avx {
                    // SAFETY: `avx` is set only if the CPU reports AVX at run time.
                    unsafe { self.test_lanes_avx(ri, vi, chunk, st, best) };
                } else {
                    self.test_lanes(ri, vi, chunk, st, best);
                }
                #[cfg(not(target_arch = "x86_64"))]
                self.test_lanes(ri, vi, chunk, st, best);
                rest = tail;
            }
        }
        let now = self.now;
        let interior = st.interior;
        for e in rest {
            // SAFETY: the caller passes only the entries it has written.
            let (j, s) = unsafe { e.assume_init() };
            // SAFETY: j < N (see `scan`).
            let h = unsafe { self.hot.get_unchecked(j as usize) };
            let mut rj = h.pos + h.vel * (now - h.time);
            if !interior {
                rj += st.shift(s as usize);
            }
            let dt = if self.branchless {
                contact_time_branchless(ri - rj, vi - h.vel)
            } else {
                contact_time(ri - rj, vi - h.vel)
            };
            // i itself is in its own cell: r = 0 gives b = 0, i.e. no collision (+inf).
            if dt < best.0 {
                *best = (dt, j, h.counter);
            }
        }
    }

    /// [`Self::test_lanes`] compiled with AVX (4-wide packed square roots and
    /// divisions). No FMA: the results are bit-identical to the SSE2 build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn test_lanes_avx(
        &self,
        ri: V,
        vi: V,
        chunk: &[MaybeUninit<(u32, u8)>],
        st: &Stencil<V>,
        best: &mut (f64, u32, u32),
    ) {
        self.test_lanes_with(ri, vi, chunk, st, best, |b, r2, v2| {
            // SAFETY: this function only runs when AVX is present.
            unsafe { contact_times_avx(b, r2, v2) }
        });
    }

    /// [`contact_time_branchless`] for `LANES` pairs at once (see `test_batch`).
    #[inline(always)]
    fn test_lanes(
        &self,
        ri: V,
        vi: V,
        chunk: &[MaybeUninit<(u32, u8)>],
        st: &Stencil<V>,
        best: &mut (f64, u32, u32),
    ) {
        self.test_lanes_with(ri, vi, chunk, st, best, |b, r2, v2| {
            let mut t = [0.0f64; LANES];
            for l in 0..LANES {
                t[l] = contact_time_from(b[l], r2[l], v2[l]);
            }
            t
        });
    }

    #[inline(always)]
    fn test_lanes_with(
        &self,
        ri: V,
        vi: V,
        chunk: &[MaybeUninit<(u32, u8)>],
        st: &Stencil<V>,
        best: &mut (f64, u32, u32),
        times: impl Fn(&[f64; LANES], &[f64; LANES], &[f64; LANES]) -> [f64; LANES],
    ) {
        let now = self.now;
        let mut r = [[0.0f64; LANES]; 3];
        let mut v = [[0.0f64; LANES]; 3];
        let mut ids = [0u32; LANES];
        let mut counters = [0u32; LANES];
        for (l, e) in chunk.iter().enumerate().take(LANES) {
            // SAFETY: as in `test_batch`.
            let (j, s) = unsafe { e.assume_init() };
            let h = unsafe { self.hot.get_unchecked(j as usize) };
            let mut rj = h.pos + h.vel * (now - h.time);
            if !st.interior {
                rj += st.shift(s as usize);
            }
            let rij = ri - rj;
            let vij = vi - h.vel;
            for k in 0..V::D {
                r[k][l] = rij.get(k);
                v[k][l] = vij.get(k);
            }
            ids[l] = j;
            counters[l] = h.counter;
        }
        // Left-to-right sums, as `Vector::dot` and `length_squared` do; one loop per
        // step so that each is a packed operation.
        let mut b = [0.0f64; LANES];
        let mut r2 = [0.0f64; LANES];
        let mut v2 = [0.0f64; LANES];
        for l in 0..LANES {
            b[l] = r[0][l] * v[0][l];
            r2[l] = r[0][l] * r[0][l];
            v2[l] = v[0][l] * v[0][l];
        }
        for k in 1..V::D {
            for l in 0..LANES {
                b[l] += r[k][l] * v[k][l];
                r2[l] += r[k][l] * r[k][l];
                v2[l] += v[k][l] * v[k][l];
            }
        }
        let t = times(&b, &r2, &v2);
        for l in 0..LANES {
            if t[l] < best.0 {
                *best = (t[l], ids[l], counters[l]);
            }
        }
    }

    /// Position of `i` at the current clock, without storing it.
    #[inline(always)]
    fn current_pos(&self, i: u32) -> V {
        let h = &self.hot[i as usize];
        h.pos + h.vel * (self.now - h.time)
    }

    /// Earliest collision of `i` against all `3^d` neighbour cells; stores the candidate.
    fn predict_full(&mut self, i: u32) {
        let ri = self.current_pos(i);
        let vi = self.hot[i as usize].vel;
        let st = self.stencil(&self.cold[i as usize].coords, None);
        let best = self.scan(ri, vi, &st);
        let cold = &mut self.cold[i as usize];
        cold.t_coll = self.now + best.0;
        cold.partner = best.1;
        cold.partner_counter = best.2;
    }

    /// After `i` crossed into its current cell along `axis` in direction `dir`:
    /// search the `3^(d-1)` newly adjacent cells, keeping the existing (valid) candidate.
    fn predict_layer(&mut self, i: u32, axis: usize, dir: i8) {
        let ri = self.current_pos(i);
        let vi = self.hot[i as usize].vel;
        let st = self.stencil(&self.cold[i as usize].coords, Some((axis, dir)));
        let best = self.scan(ri, vi, &st);
        let t = self.now + best.0;
        let cold = &mut self.cold[i as usize];
        if t < cold.t_coll {
            cold.t_coll = t;
            cold.partner = best.1;
            cold.partner_counter = best.2;
        }
    }

    /// Next cell-wall crossing of `i` from its stored state.
    fn predict_crossing(&mut self, i: u32) {
        let h = self.hot[i as usize];
        let cold = &self.cold[i as usize];
        let c = cold.coords;
        let cs = self.geometry.cell_side;
        let mut best = f64::INFINITY;
        let mut axis = 0u8;
        let mut dir = 1i8;
        for (k, &ck) in c.as_ref().iter().enumerate() {
            let v = h.vel.get(k);
            let x = h.pos.get(k);
            let dt = if v > 0.0 {
                // The last cell's upper wall is L itself, not M * side (round-off).
                let wall = if ck + 1 == self.m {
                    self.geometry.side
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
        // Round-off can put a particle a hair outside its cell: cross at once.
        let t = (h.time + best.max(0.0)).max(self.now);
        let cold = &mut self.cold[i as usize];
        cold.t_cross = t;
        cold.cross_axis = axis;
        cold.cross_dir = dir;
    }

    #[inline(always)]
    fn key(&self, i: u32) -> f64 {
        let c = &self.cold[i as usize];
        c.t_coll.min(c.t_cross)
    }

    fn rebuild_queue(&mut self) {
        let n = self.hot.len() as u32;
        self.scratch_keys.clear();
        for i in 0..n {
            let k = self.key(i);
            self.scratch_keys.push(k);
        }
        self.queue.rebuild(&self.scratch_keys);
    }

    #[inline(always)]
    fn advance_particle(&mut self, i: u32) {
        let now = self.now;
        let h = &mut self.hot[i as usize];
        h.pos += h.vel * (now - h.time);
        h.time = now;
    }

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
            // The next event is most likely one of the top's heap children: fetch their
            // data while this event is processed (the first touch of an event's particle
            // is otherwise a cache miss).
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

    /// Separation `r_i - r_j` of two particles at their (common) current time, imaged
    /// through their cells exactly as a prediction images them; minimum image if the
    /// cells are not adjacent (only possible through round-off at a wall).
    fn separation(&self, i: u32, j: u32) -> V {
        let ci = self.cold[i as usize].coords;
        let cj = self.cold[j as usize].coords;
        let mut shift = V::zero();
        let side = self.geometry.side;
        let mut adjacent = true;
        for k in 0..V::D {
            let (a, b) = (ci.as_ref()[k], cj.as_ref()[k]);
            let mut found = false;
            for o in 0..3 {
                let (ck, sk) = self.axis_neighbour(a, o);
                if ck == b {
                    shift.set(k, sk);
                    found = true;
                    break;
                }
            }
            adjacent &= found;
        }
        let ri = self.current_pos(i);
        let rj = self.current_pos(j);
        if adjacent {
            ri - (rj + shift)
        } else {
            let mut r = ri - rj;
            for k in 0..V::D {
                let x = r.get(k);
                r.set(k, x - side * (x / side).round());
            }
            r
        }
    }

    // The negated comparison is deliberate: it also catches NaN.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn collide<O: EventObserver>(
        &mut self,
        i: u32,
        j: u32,
        observer: &mut O,
    ) -> Result<bool, MdError> {
        let now = self.now;
        self.advance_particle(i);
        self.advance_particle(j);
        let r = self.separation(i, j);
        let (vi, vj) = (self.hot[i as usize].vel, self.hot[j as usize].vel);
        let g = vi - vj;
        let b = r.dot(g);
        if !(b < 0.0) {
            // Grazing contact that round-off turned receding: nothing to do but re-predict
            // (the same expression now gives b >= 0, so this cannot repeat).
            self.counts.null_collisions += 1;
            for p in [i, j] {
                self.predict_full(p);
                let k = self.key(p);
                self.queue.update(p, k);
            }
            return Ok(false);
        }
        let r2 = r.length_squared();
        let mut alpha = self.alpha;
        if alpha < 1.0 {
            let (ti, tj) = (self.cold[i as usize].t_last, self.cold[j as usize].t_last);
            // TC model: elastic if either collided less than tc ago (real time, held in
            // engine units as tc / S).
            let tc = self.tc_engine;
            if tc > 0.0 && (now - ti < tc || now - tj < tc) {
                alpha = 1.0;
            }
            // Elastic below a normal relative speed |s.g| = |b| / |r| (real velocity units,
            // held in engine units squared as (threshold S)^2).
            if self.threshold_engine_sq > 0.0 && b * b < self.threshold_engine_sq * r2 {
                alpha = 1.0;
            }
        }
        // physics.md collision rule: v_i' = v_i - (1+alpha)/2 (s.g) s, v_j' = v_j + ...,
        // with s (s.g) = r (r.g)/r^2 (no square root); the same delta on both keeps
        // momentum exact up to the rounding of the two additions.
        let f = 0.5 * (1.0 + alpha) * b / r2;
        let delta = r * f;
        self.hot[i as usize].vel = vi - delta;
        self.hot[j as usize].vel = vj + delta;
        // Energy lost (m/4)(1 - alpha^2)(s.g)^2 (physics.md), with 1 - alpha^2 = (1-a)(1+a).
        let sg2 = b * b / r2;
        let loss = 0.25 * (1.0 - alpha) * (1.0 + alpha) * sg2;
        self.kinetic -= loss;
        self.counts.collisions += 1;
        let real_time = self.real_base + self.scale * now;
        self.recent[self.recent_next] = Recent { real_time, i, j };
        self.recent_next = (self.recent_next + 1) % RECENT;
        for (p, q) in [(i, j), (j, i)] {
            let h = &mut self.hot[p as usize];
            h.counter = h.counter.wrapping_add(1);
            let c = &mut self.cold[p as usize];
            if c.t_last == now {
                c.zero_streak += 1;
                if c.zero_streak >= ZERO_TIME_LIMIT {
                    let count = u32::from(c.zero_streak);
                    if self.alpha == 1.0 {
                        // An elastic gas does not collapse: a zero-time loop there is an
                        // overlapping configuration or a numerical failure.
                        return Err(MdError::NoProgress {
                            events: u64::from(count),
                            what: "of one particle colliding at the same time in an elastic \
                                   gas",
                            i: self.id_of_slot[p as usize] as usize,
                            engine_time: now,
                        });
                    }
                    return Err(MdError::InelasticCollapse {
                        i: self.id_of_slot[p as usize] as usize,
                        j: self.id_of_slot[q as usize] as usize,
                        count,
                        engine_time: now,
                        real_time,
                        collisions_per_particle: self.collisions_per_particle(),
                        report: self.collapse_report(),
                    });
                }
            } else {
                c.zero_streak = 0;
            }
            c.t_last = now;
        }
        observer.on_collision(&CollisionRecord {
            engine_time: now,
            real_time,
            i: self.id_of_slot[i as usize] as usize,
            j: self.id_of_slot[j as usize] as usize,
            normal_speed: sg2.sqrt(),
            alpha,
            energy_loss: loss,
            collisions: self.counts.collisions,
        });
        for p in [i, j] {
            self.predict_full(p);
            self.predict_crossing(p);
            let k = self.key(p);
            self.queue.update(p, k);
        }
        Ok(true)
    }

    fn cross<O: EventObserver>(&mut self, i: u32, axis: usize, dir: i8, observer: &mut O) {
        self.advance_particle(i);
        self.unlink(i);
        let side = self.geometry.side;
        let m = self.m;
        {
            let cold = &mut self.cold[i as usize];
            let hot = &mut self.hot[i as usize];
            let c = &mut cold.coords.as_mut()[axis];
            *c += i32::from(dir);
            // Through the periodic boundary: wrap the position and count the image.
            if *c == m {
                *c = 0;
                let x = hot.pos.get(axis);
                hot.pos.set(axis, x - side);
                cold.image.as_mut()[axis] += 1;
            } else if *c < 0 {
                *c = m - 1;
                let x = hot.pos.get(axis);
                hot.pos.set(axis, x + side);
                cold.image.as_mut()[axis] -= 1;
            }
        }
        let coords = self.cold[i as usize].coords;
        self.cold[i as usize].cell = self.flat(&coords);
        self.link(i);
        self.counts.cell_crossings += 1;
        observer.on_cell_crossing(&CrossingRecord {
            engine_time_bits: self.now.to_bits(),
            i: self.id_of_slot[i as usize] as usize,
            axis,
            direction: i32::from(dir),
        });
        // The candidate is the earliest collision with the old neighbourhood, all of
        // which is still around; "none" (NONE) is as good an answer as a partner whose
        // trajectory has not changed. Only a stale partner forces a full search.
        let cold = &self.cold[i as usize];
        let valid =
            cold.partner == NONE || self.hot[cold.partner as usize].counter == cold.partner_counter;
        if valid {
            self.predict_layer(i, axis, dir);
        } else {
            self.predict_full(i);
        }
        self.predict_crossing(i);
        let k = self.key(i);
        self.queue.update(i, k);
    }

    /// Shift every stored time by `-now` and divide the differences by `factor`
    /// (`t' = (t - now)/factor`, monotone); the clock becomes 0.
    fn rebase(&mut self, factor: f64) {
        let now = self.now;
        let inv = 1.0 / factor;
        for (h, c) in self.hot.iter_mut().zip(self.cold.iter_mut()) {
            h.time = (h.time - now) * inv;
            c.t_coll = (c.t_coll - now) * inv;
            c.t_cross = (c.t_cross - now) * inv;
            c.t_last = (c.t_last - now) * inv;
        }
        self.engine_offset += now;
        self.real_base += self.scale * now;
        if self.stall_time.is_finite() {
            self.stall_time = (self.stall_time - now) * inv;
        }
        self.now = 0.0;
    }

    /// Renumber the internal slots in Morton (Z-curve) order of the cells, so that
    /// particles close in space are close in memory: a neighbour scan then touches
    /// few cache lines and pages. Ids, the dynamics and every stored time are
    /// unchanged; the cell lists and (by the caller) the queue are rebuilt.
    fn renumber(&mut self) {
        let n = self.hot.len();
        self.sort_scratch.clear();
        for (slot, c) in self.cold.iter().enumerate() {
            self.sort_scratch
                .push((morton(c.coords.as_ref()) << 32) | slot as u64);
        }
        self.sort_scratch.sort_unstable();
        for (new, &e) in self.sort_scratch.iter().enumerate() {
            self.new_of_old[(e as u32) as usize] = new as u32;
        }
        // Apply the permutation new <- old in place, cycle by cycle; a visited slot is
        // marked by setting bit 31 of its (32-bit) old-slot field.
        const MARK: u64 = 1 << 31;
        for start in 0..n {
            if self.sort_scratch[start] & MARK != 0 {
                continue;
            }
            let hot = self.hot[start];
            let cold = self.cold[start];
            let id = self.id_of_slot[start];
            let mut k = start;
            loop {
                let src = (self.sort_scratch[k] as u32 & !(MARK as u32)) as usize;
                self.sort_scratch[k] |= MARK;
                if src == start {
                    self.hot[k] = hot;
                    self.cold[k] = cold;
                    self.id_of_slot[k] = id;
                    break;
                }
                self.hot[k] = self.hot[src];
                self.cold[k] = self.cold[src];
                self.id_of_slot[k] = self.id_of_slot[src];
                k = src;
            }
        }
        for (slot, c) in self.cold.iter_mut().enumerate() {
            if c.partner != NONE {
                c.partner = self.new_of_old[c.partner as usize];
            }
            self.slot_of_id[self.id_of_slot[slot] as usize] = slot as u32;
        }
        // The ring of recent collisions holds slots too (entries not yet written hold slot 0,
        // which stays a valid slot).
        for e in self.recent.iter_mut() {
            e.i = self.new_of_old[e.i as usize];
            e.j = self.new_of_old[e.j as usize];
        }
        self.heads.fill(NONE);
        // Link in reverse so each list runs in increasing slot order.
        for i in (0..n as u32).rev() {
            self.link(i);
        }
    }

    /// The rescale of long cooling runs (module docs). Returns false (and does
    /// nothing) if the kinetic energy is not positive.
    fn rescale<O: EventObserver>(&mut self, observer: &mut O) -> bool {
        self.sync();
        let n = self.hot.len() as f64;
        let mut sum = V::zero();
        let mut speeds = 0.0;
        for h in &self.hot {
            sum += h.vel;
            speeds += h.vel.length_squared().sqrt();
        }
        let momentum_ratio_removed = if speeds > 0.0 {
            sum.length_squared().sqrt() / speeds
        } else {
            0.0
        };
        let u = sum / n;
        for h in self.hot.iter_mut() {
            h.vel -= u;
        }
        let ke = self.kinetic_energy_exact();
        let t_engine = 2.0 * ke / (n * V::D as f64);
        if !(t_engine > 0.0 && t_engine.is_finite()) {
            return false;
        }
        let s = (1.0 / t_engine).sqrt();
        for h in self.hot.iter_mut() {
            h.vel *= s;
        }
        // Durations shrink by s: t' = (t - now)/s. Collision predictions survive (relative
        // velocities are unchanged by the centre-of-mass shift); crossings are recomputed.
        self.rebase(s);
        self.scale *= s;
        self.ln_scale += s.ln();
        self.refresh_protection();
        self.kinetic = self.kinetic_energy_exact();
        self.kinetic_ref = self.kinetic;
        for i in 0..self.hot.len() as u32 {
            self.predict_crossing(i);
        }
        self.rebuild_queue();
        self.counts.rescales += 1;
        observer.on_rescale(&RescaleRecord {
            real_time: self.real_base,
            engine_temperature_before: t_engine,
            factor: s,
            cumulative_scale: self.scale,
            momentum_ratio_removed,
        });
        true
    }

    /// [`MdError::BeyondFloatRange`] once the real time or the velocity scale has passed
    /// [`FLOAT_RANGE_LIMIT`] (checked at each rescale and re-basing, where both change).
    // The negated comparisons are deliberate: they also catch NaN.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn check_float_range(&self) -> Result<(), MdError> {
        use crate::error::RangeQuantity;
        let quantity = if !(self.real_base <= FLOAT_RANGE_LIMIT) {
            RangeQuantity::RealTime
        } else if !(self.scale <= FLOAT_RANGE_LIMIT) {
            RangeQuantity::VelocityScale
        } else {
            return Ok(());
        };
        Err(MdError::BeyondFloatRange {
            quantity,
            limit: FLOAT_RANGE_LIMIT,
            ln_temperature: self.ln_temperature(),
            collisions_per_particle: self.collisions_per_particle(),
        })
    }

    /// The collapse protections in the current engine units: `tc / S` and
    /// `(threshold S)^2` (`dt_real = S dt_engine`, `v_engine = S v_real`).
    fn refresh_protection(&mut self) {
        self.tc_engine = self.params.tc / self.scale;
        let v = self.params.elastic_threshold * self.scale;
        self.threshold_engine_sq = v * v;
    }

    /// The last collisions of the gas (the ring of [`RECENT`]), for the collapse error:
    /// who took part and their rate against the Enskog collision rate of the whole gas,
    /// `(N/2) g_e nu0(T)`, `nu0 = K_d n sigma^(d-1) sqrt(T/m)` (E 35), `g_e` (E 45), evaluated
    /// in logarithms so that it holds below the float range of `T`.
    fn collapse_report(&self) -> crate::error::CollapseReport {
        let filled = (self.counts.collisions as usize).min(RECENT);
        let entries =
            (0..filled).map(|k| self.recent[(self.recent_next + RECENT - 1 - k) % RECENT]);
        let mut ids: Vec<usize> = Vec::new();
        let (mut first, mut last) = (f64::INFINITY, f64::NEG_INFINITY);
        for e in entries {
            for p in [e.i, e.j] {
                let id = self.id_of_slot[p as usize] as usize;
                if !ids.contains(&id) {
                    ids.push(id);
                }
            }
            first = first.min(e.real_time);
            last = last.max(e.real_time);
        }
        ids.sort_unstable();
        const LISTED: usize = 16;
        let more = ids.len() > LISTED;
        ids.truncate(LISTED);
        let span = if filled > 0 { last - first } else { 0.0 };
        let rate_over_enskog = (filled > 1 && span > 0.0).then(|| {
            let dim = V::DIM;
            let n = self.hot.len() as f64;
            let density = self.number_density();
            let g_e = dim.contact_value(self.params.packing_fraction);
            // nu0 at T = 1 times sqrt(T): ln nu0(T) = ln nu0(1) + ln T / 2.
            let ln_enskog = (0.5 * n * g_e * haff_theory::nu0(density, 1.0, SIGMA, 1.0, dim)).ln()
                + 0.5 * self.ln_temperature();
            ((filled - 1) as f64 / span).ln() - ln_enskog
        });
        crate::error::CollapseReport {
            collisions: filled,
            particles: ids,
            more_particles: more,
            real_span: span,
            rate_over_enskog: rate_over_enskog.map(f64::exp),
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

    /// The elastic run of the start protocol (paper, Sec. IV): run until each particle has
    /// suffered `collisions_per_particle` collisions on average, i.e.
    /// `collisions_per_particle * N / 2` binary collisions, with `alpha = 1` (whatever
    /// `alpha` is set to; it is restored after), then make this the origin:
    /// remove the centre-of-mass velocity, scale to `T = 1` exactly, and reset
    /// the real and engine clocks, the scale factor and all event counts to
    /// zero. Image counters are kept (unwrapped positions stay continuous).
    pub fn equilibrate(&mut self, collisions_per_particle: f64) -> Result<(), MdError> {
        if !(collisions_per_particle.is_finite() && collisions_per_particle >= 0.0) {
            return Err(MdError::invalid(
                "collisions_per_particle",
                collisions_per_particle,
                "a finite number >= 0",
            ));
        }
        let alpha = self.alpha;
        self.alpha = 1.0;
        let target = self.counts.collisions
            + haff_theory::binary_collisions(collisions_per_particle, self.hot.len()).round()
                as u64;
        let result = self.advance(Stop::at_collisions(target), &mut NoObserver);
        self.alpha = alpha;
        result?;
        self.reset_origin();
        Ok(())
    }

    /// Make the current state the origin: remove the centre-of-mass velocity,
    /// scale velocities to `T = 1`, clocks and counts to zero, `S = 1`.
    pub fn reset_origin(&mut self) {
        self.rescale(&mut NoObserver);
        self.scale = 1.0;
        self.ln_scale = 0.0;
        self.refresh_protection();
        self.idle_events = 0;
        self.stall_count = 0;
        self.real_base = 0.0;
        self.engine_offset = 0.0;
        self.counts = EventCounts::default();
        self.next_rebase_at = REBASE_EVERY_N * self.hot.len() as u64;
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
    /// Engine temperature `T = 2 E / (N d)` (`m = k_B = 1`; physics.md's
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

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    /// The complete engine state as bytes (layout in [`crate::state`]): parameters, every
    /// per-particle record, the cell lists, the queue's keys, clocks, scale, counters, the ring
    /// of recent collisions and the progress detectors: everything that affects later events.
    /// Scratch buffers (re-filled before each use) and what the parameters determine (grid
    /// strides, stencil offsets, the pair-test kind) are rebuilt on load. The engine holds no
    /// RNG (it is used only by [`Simulation::new`]).
    ///
    /// Size: `24 d + 72` bytes per particle (120 for disks, 144 for spheres) plus 4 per cell
    /// and about 2 kB of header, scalars and the ring.
    pub fn state_bytes(&self) -> Vec<u8> {
        let n = self.n();
        let mut e = Encoder::default();
        e.bytes
            .reserve(n * (16 * V::D + 64) + 4 * self.heads.len() + 4096);
        e.bytes.extend_from_slice(STATE_MAGIC);
        e.u32(STATE_FORMAT_VERSION);
        e.u32(V::D as u32);
        e.str(Q::NAME);
        e.u64(n as u64);
        let p = &self.params;
        e.u64(p.n_particles as u64);
        e.f64(p.packing_fraction);
        e.f64(p.alpha);
        e.u8(u8::from(p.cell_side.is_some()));
        e.f64(p.cell_side.unwrap_or(0.0));
        e.f64(p.tc);
        e.f64(p.elastic_threshold);
        e.f64(p.rescale_below);
        e.f64(self.geometry.side);
        e.u64(self.geometry.cells_per_axis as u64);
        e.f64(self.geometry.cell_side);
        let vector = |e: &mut Encoder, v: V| {
            for k in 0..V::D {
                e.f64(v.get(k));
            }
        };
        for h in &self.hot {
            vector(&mut e, h.pos);
            vector(&mut e, h.vel);
            e.f64(h.time);
            e.u32(h.counter);
        }
        for c in &self.cold {
            e.f64(c.t_coll);
            e.f64(c.t_cross);
            e.f64(c.t_last);
            e.u32(c.partner);
            e.u32(c.partner_counter);
            e.u32(c.cell);
            for &x in c.coords.as_ref() {
                e.i32(x);
            }
            for &x in c.image.as_ref() {
                e.i32(x);
            }
            e.u16(c.zero_streak);
            e.u8(c.cross_axis);
            e.u8(c.cross_dir as u8);
        }
        for l in &self.links {
            e.u32(l.next);
            e.u32(l.prev);
        }
        e.u64(self.heads.len() as u64);
        for &h in &self.heads {
            e.u32(h);
        }
        for i in 0..n as u32 {
            e.f64(self.queue.key_of(i));
        }
        for x in [
            self.now,
            self.engine_offset,
            self.real_base,
            self.scale,
            self.ln_scale,
            self.kinetic,
            self.kinetic_ref,
            self.alpha,
        ] {
            e.f64(x);
        }
        let c = self.counts;
        for x in [
            c.collisions,
            c.null_collisions,
            c.cell_crossings,
            c.invalidated,
            c.rescales,
            c.rebases,
            self.next_rebase_at,
        ] {
            e.u64(x);
        }
        for &id in &self.id_of_slot {
            e.u32(id);
        }
        e.f64(self.stall_time);
        e.u64(self.stall_count);
        e.u64(self.idle_events);
        e.f64(self.tc_engine);
        e.f64(self.threshold_engine_sq);
        for r in self.recent.iter() {
            e.f64(r.real_time);
            e.u32(r.i);
            e.u32(r.j);
        }
        e.u64(self.recent_next as u64);
        let sum = fnv1a64(&e.bytes);
        e.u64(sum);
        e.bytes
    }

    /// Writes [`Simulation::state_bytes`] to `w`.
    pub fn save_state(&self, mut w: impl std::io::Write) -> Result<(), MdError> {
        w.write_all(&self.state_bytes())
            .and_then(|()| w.flush())
            .map_err(|e| StateError::Io(e.to_string()).into())
    }

    /// Reads a state written by [`Simulation::save_state`] from `r` (to its end) and restores
    /// it: the result continues bit for bit as the saved simulation would have.
    pub fn load_state(mut r: impl std::io::Read) -> Result<Self, MdError> {
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes)
            .map_err(|e| StateError::Io(e.to_string()))?;
        Self::from_state_bytes(&bytes)
    }

    /// Restores a state from [`Simulation::state_bytes`]. Errors ([`MdError::State`]) name
    /// what is wrong: not a state (magic), another format version, dimension or queue, a
    /// truncated or altered file (checksum), or a value the engine cannot hold (every index,
    /// the cell lists and the slot permutation are checked, so a crafted state cannot make
    /// the engine read out of bounds or loop); never a panic.
    pub fn from_state_bytes(bytes: &[u8]) -> Result<Self, MdError> {
        Ok(Self::decode_state(bytes)?)
    }

    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn decode_state(bytes: &[u8]) -> Result<Self, StateError> {
        let bad = |field: &'static str, why: String| StateError::Inconsistent { field, why };
        let mut d = Decoder::new(bytes);
        let magic =
            d.take(STATE_MAGIC.len(), "the magic number")
                .map_err(|_| StateError::Magic {
                    found: bytes[..bytes.len().min(8)].to_vec(),
                    expected: STATE_MAGIC,
                })?;
        if magic != STATE_MAGIC {
            return Err(StateError::Magic {
                found: magic.to_vec(),
                expected: STATE_MAGIC,
            });
        }
        let version = d.u32("the format version")?;
        if version != STATE_FORMAT_VERSION {
            return Err(StateError::Mismatch {
                field: "format version",
                found: version.to_string(),
                expected: format!("{STATE_FORMAT_VERSION} (the version this build reads)"),
            });
        }
        let dim = d.u32("the dimension")?;
        if dim as usize != V::D {
            return Err(StateError::Mismatch {
                field: "dimension",
                found: dim.to_string(),
                expected: format!("{} (the simulation restored into)", V::D),
            });
        }
        let queue = d.str("the queue name", 64)?;
        if queue != Q::NAME {
            return Err(StateError::Mismatch {
                field: "queue",
                found: format!("{queue:?}"),
                expected: format!("{:?} (the simulation restored into)", Q::NAME),
            });
        }
        let n64 = d.u64("the particle count")?;
        // The checksum covers every byte before it: check it before trusting any count.
        if bytes.len() < d.at + 8 {
            return Err(StateError::Truncated {
                field: "the body",
                offset: bytes.len(),
                len: bytes.len(),
            });
        }
        let body_end = bytes.len() - 8;
        let mut stored = [0u8; 8];
        stored.copy_from_slice(&bytes[body_end..]);
        let stored = u64::from_le_bytes(stored);
        let computed = fnv1a64(&bytes[..body_end]);
        if stored != computed {
            return Err(StateError::Checksum { stored, computed });
        }
        let mut d = Decoder::new(&bytes[..body_end]);
        d.take(d_header_len(&queue), "the header")?;
        let n = usize::try_from(n64)
            .ok()
            .filter(|&n| n >= 2 && n <= (u32::MAX / 2) as usize)
            .ok_or_else(|| bad("N", format!("{n64}: allowed 2 <= N <= 2^31 - 1")))?;
        let per_particle = 2 * 8 * V::D + 12 + 24 + 12 + 8 * V::D + 4 + 8 + 8 + 4;
        if d.remaining() < n.saturating_mul(per_particle) {
            return Err(StateError::Truncated {
                field: "the particles",
                offset: bytes.len(),
                len: bytes.len(),
            });
        }
        let params_n = d.u64("params.n_particles")?;
        if params_n != n64 {
            return Err(bad(
                "params.n_particles",
                format!("{params_n}, but N = {n}"),
            ));
        }
        let packing_fraction = d.f64("params.packing_fraction")?;
        let alpha = d.f64("params.alpha")?;
        let has_cell_side = d.u8("params.cell_side")?;
        let cell_side = d.f64("params.cell_side")?;
        let params = MdParams {
            n_particles: n,
            packing_fraction,
            alpha,
            cell_side: (has_cell_side != 0).then_some(cell_side),
            tc: d.f64("params.tc")?,
            elastic_threshold: d.f64("params.elastic_threshold")?,
            rescale_below: d.f64("params.rescale_below")?,
        };
        let geometry = params
            .geometry::<V>()
            .map_err(|e| bad("params", e.to_string()))?;
        let saved = Geometry {
            side: d.f64("geometry.side")?,
            cells_per_axis: d.u64("geometry.cells_per_axis")? as usize,
            cell_side: d.f64("geometry.cell_side")?,
        };
        if saved.side.to_bits() != geometry.side.to_bits()
            || saved.cells_per_axis != geometry.cells_per_axis
            || saved.cell_side.to_bits() != geometry.cell_side.to_bits()
        {
            return Err(bad(
                "geometry",
                format!("saved {saved:?}, but these parameters give {geometry:?} in this build"),
            ));
        }
        let m = geometry.cells_per_axis;
        let (stride, total, full_offsets, layer_offsets) = Self::layout(m);
        let vector = |d: &mut Decoder, field: &'static str| -> Result<V, StateError> {
            let mut v = V::zero();
            for k in 0..V::D {
                v.set(k, d.f64(field)?);
            }
            Ok(v)
        };
        let not_nan = |x: f64, field: &'static str| {
            if x.is_nan() {
                Err(bad(field, "NaN".to_string()))
            } else {
                Ok(x)
            }
        };
        let mut hot = Vec::with_capacity(n);
        advise_huge_pages(&hot);
        for _ in 0..n {
            hot.push(Hot {
                pos: vector(&mut d, "hot.pos")?,
                vel: vector(&mut d, "hot.vel")?,
                time: not_nan(d.f64("hot.time")?, "hot.time")?,
                counter: d.u32("hot.counter")?,
            });
        }
        let index = |x: u32, limit: usize, field: &'static str| {
            if x == NONE || (x as usize) < limit {
                Ok(x)
            } else {
                Err(bad(field, format!("{x}, beyond {limit}")))
            }
        };
        let mut cold = Vec::with_capacity(n);
        advise_huge_pages(&cold);
        for slot in 0..n {
            let t_coll = not_nan(d.f64("cold.t_coll")?, "cold.t_coll")?;
            let t_cross = not_nan(d.f64("cold.t_cross")?, "cold.t_cross")?;
            let t_last = not_nan(d.f64("cold.t_last")?, "cold.t_last")?;
            let partner = index(d.u32("cold.partner")?, n, "cold.partner")?;
            let partner_counter = d.u32("cold.partner_counter")?;
            let cell = d.u32("cold.cell")?;
            let mut coords = V::Image::default();
            for x in coords.as_mut() {
                *x = d.i32("cold.coords")?;
                if !(0..m as i32).contains(x) {
                    return Err(bad("cold.coords", format!("{x} outside 0..{m}")));
                }
            }
            let mut image = V::Image::default();
            for x in image.as_mut() {
                *x = d.i32("cold.image")?;
            }
            let flat: u32 = coords
                .as_ref()
                .iter()
                .zip(&stride)
                .map(|(&c, &s)| c as u32 * s)
                .sum();
            if cell != flat {
                return Err(bad(
                    "cold.cell",
                    format!("slot {slot}: cell {cell}, but its coordinates give {flat}"),
                ));
            }
            let zero_streak = d.u16("cold.zero_streak")?;
            let cross_axis = d.u8("cold.cross_axis")?;
            let cross_dir = d.u8("cold.cross_dir")? as i8;
            if cross_axis as usize >= V::D || !(cross_dir == 1 || cross_dir == -1) {
                return Err(bad(
                    "cold.cross_axis",
                    format!("slot {slot}: axis {cross_axis}, direction {cross_dir}"),
                ));
            }
            cold.push(Cold {
                t_coll,
                t_cross,
                t_last,
                partner,
                partner_counter,
                cell,
                coords,
                image,
                zero_streak,
                cross_axis,
                cross_dir,
            });
        }
        let mut links = Vec::with_capacity(n);
        advise_huge_pages(&links);
        for _ in 0..n {
            links.push(Link {
                next: index(d.u32("links.next")?, n, "links.next")?,
                prev: index(d.u32("links.prev")?, n, "links.prev")?,
            });
        }
        let cells = d.u64("heads.len")?;
        if cells != total as u64 {
            return Err(bad("heads", format!("{cells} cells, the grid has {total}")));
        }
        if d.remaining() < total.saturating_mul(4) {
            return Err(StateError::Truncated {
                field: "heads",
                offset: d.at,
                len: bytes.len(),
            });
        }
        let mut heads = Vec::with_capacity(total);
        advise_huge_pages(&heads);
        for _ in 0..total {
            heads.push(index(d.u32("heads")?, n, "heads")?);
        }
        // Every list well formed: each particle in exactly one list, the one of its cell, with
        // matching back links (so no walk can loop).
        let mut seen = vec![false; n];
        for (c, &head) in heads.iter().enumerate() {
            let (mut j, mut prev) = (head, NONE);
            while j != NONE {
                let slot = j as usize;
                if seen[slot] || links[slot].prev != prev || cold[slot].cell as usize != c {
                    return Err(bad(
                        "links",
                        format!("the list of cell {c} is broken at slot {slot}"),
                    ));
                }
                seen[slot] = true;
                prev = j;
                j = links[slot].next;
            }
        }
        if let Some(slot) = seen.iter().position(|&s| !s) {
            return Err(bad("links", format!("slot {slot} is in no cell list")));
        }
        let mut keys = Vec::with_capacity(n);
        for _ in 0..n {
            keys.push(not_nan(d.f64("queue keys")?, "queue keys")?);
        }
        let now = d.f64("now")?;
        let engine_offset = d.f64("engine_offset")?;
        let real_base = d.f64("real_base")?;
        let scale = d.f64("scale")?;
        let ln_scale = d.f64("ln_scale")?;
        let kinetic = d.f64("kinetic")?;
        let kinetic_ref = d.f64("kinetic_ref")?;
        let alpha_now = d.f64("alpha")?;
        let counts = EventCounts {
            collisions: d.u64("counts")?,
            null_collisions: d.u64("counts")?,
            cell_crossings: d.u64("counts")?,
            invalidated: d.u64("counts")?,
            rescales: d.u64("counts")?,
            rebases: d.u64("counts")?,
        };
        let next_rebase_at = d.u64("next_rebase_at")?;
        let mut id_of_slot = Vec::with_capacity(n);
        let mut slot_of_id = vec![NONE; n];
        for slot in 0..n {
            let id = d.u32("id_of_slot")?;
            if id as usize >= n || slot_of_id[id as usize] != NONE {
                return Err(bad(
                    "id_of_slot",
                    format!("slot {slot}: id {id} out of range or repeated"),
                ));
            }
            slot_of_id[id as usize] = slot as u32;
            id_of_slot.push(id);
        }
        let stall_time = d.f64("stall_time")?;
        let stall_count = d.u64("stall_count")?;
        let idle_events = d.u64("idle_events")?;
        let tc_engine = d.f64("tc_engine")?;
        let threshold_engine_sq = d.f64("threshold_engine_sq")?;
        let mut recent = Box::new([Recent::default(); RECENT]);
        for r in recent.iter_mut() {
            r.real_time = d.f64("recent")?;
            r.i = d.u32("recent")?;
            r.j = d.u32("recent")?;
            if r.i as usize >= n || r.j as usize >= n {
                return Err(bad("recent", format!("slots {} {} beyond N", r.i, r.j)));
            }
        }
        let recent_next = d.u64("recent_next")? as usize;
        if recent_next >= RECENT {
            return Err(bad("recent_next", format!("{recent_next} >= {RECENT}")));
        }
        if d.remaining() != 0 {
            return Err(bad(
                "the body",
                format!("{} bytes after its end", d.remaining()),
            ));
        }
        if !(0.0..=1.0).contains(&alpha_now) {
            return Err(bad(
                "alpha",
                format!("{alpha_now}: allowed 0 <= alpha <= 1"),
            ));
        }
        let mut sim = Simulation {
            params,
            geometry,
            m: m as i32,
            stride,
            full_offsets,
            layer_offsets,
            hot,
            cold,
            links,
            heads,
            queue: Q::from_keys(&keys),
            scratch_keys: keys,
            now,
            engine_offset,
            real_base,
            scale,
            ln_scale,
            kinetic,
            kinetic_ref,
            alpha: alpha_now,
            counts,
            next_rebase_at,
            id_of_slot,
            slot_of_id,
            sort_scratch: Vec::with_capacity(n),
            new_of_old: vec![0; n],
            branchless: packing_fraction >= BRANCHLESS_FROM_PHI,
            avx: cpu_has_avx(),
            stall_time,
            stall_count,
            idle_events,
            tc_engine,
            threshold_engine_sq,
            recent,
            recent_next,
        };
        sim.scratch_keys.clear();
        Ok(sim)
    }
}

/// Bytes of the header before the body: magic, version, dimension, queue name, N.
fn d_header_len(queue: &str) -> usize {
    STATE_MAGIC.len() + 4 + 4 + 4 + queue.len() + 8
}

/// Maxwellian velocities (`m = 1`, `T = 1`): Gaussian components, the mean
/// removed, then scaled so that `sum |v|^2 = N d` exactly, i.e. `T = m <|v|^2>/d = 1`
/// (physics.md, Notation).
fn maxwellian<V: Vector>(n: usize, rng: &mut Xoshiro256PlusPlus) -> Vec<V> {
    let mut v: Vec<V> = (0..n).map(|_| V::random_gaussian(rng)).collect();
    let mut sum = V::zero();
    for x in &v {
        sum += *x;
    }
    let mean = sum / n as f64;
    let mut sq = 0.0;
    for x in v.iter_mut() {
        *x -= mean;
        sq += x.length_squared();
    }
    let s = (n as f64 * V::D as f64 / sq).sqrt();
    for x in v.iter_mut() {
        *x *= s;
    }
    v
}

/// Cells per axis of the insertion grid: cells of side `>= sigma` (so a candidate is tested
/// against the `3^d` cells around it), as fine as that allows but never more than
/// [`INSERTION_CELLS_PER_PARTICLE`] `N` cells in total (a dilute box holds far more cells of
/// side sigma than particles: 1e9 for `N = 1e6` spheres at `phi = 5e-4`); 1 (a single cell,
/// all pairs) when fewer than 3 fit per axis.
fn insertion_cells_per_axis(d: usize, n: usize, side: f64) -> usize {
    let by_sigma = (side / SIGMA).floor().max(1.0);
    let by_count = (INSERTION_CELLS_PER_PARTICLE * n as f64)
        .powf(1.0 / d as f64)
        .floor();
    let m = by_sigma.min(by_count).max(1.0) as usize;
    if m >= 3 {
        m
    } else {
        1
    }
}

/// Largest number of insertion-grid cells per particle (see [`insertion_cells_per_axis`]).
const INSERTION_CELLS_PER_PARTICLE: f64 = 2.0;

/// An upper estimate of the peak heap memory (bytes) of building and running one
/// [`Simulation`] of `n` particles in dimension `dim` on a grid of `cells` cells: the
/// engine's buffers ([`Simulation::memory_bytes`] counts the same ones), plus what the start
/// holds at the same time (positions and velocities before they move into the engine, the
/// insertion grid or the start lattice, which has at most twice `n` sites). For resource
/// checks before a run; the bench (`haff bench md`) measures the real peak.
pub fn estimated_peak_bytes(dim: Dim, n: usize, cells: usize) -> u64 {
    match dim {
        Dim::Two => peak_bytes::<DVec2>(n, cells),
        Dim::Three => peak_bytes::<DVec3>(n, cells),
    }
}

fn peak_bytes<V: Vector>(n: usize, cells: usize) -> u64 {
    use std::mem::size_of;
    let per_particle = size_of::<Hot<V>>()
        + size_of::<Cold<V>>()
        + size_of::<Link>()
        + size_of::<f64>() // scratch keys
        + 3 * size_of::<u32>() // id_of_slot, slot_of_id, new_of_old
        + size_of::<u64>() // sort scratch
        + crate::queue::BYTES_PER_PARTICLE;
    let engine = per_particle as u64 * n as u64 + size_of::<u32>() as u64 * cells as u64;
    // The start: positions (inserted or lattice sites, up to 2 n) and velocities, and the
    // insertion grid (heads and next links).
    let start = (3 * size_of::<V>() as u64 + size_of::<u32>() as u64) * n as u64
        + size_of::<u32>() as u64 * (INSERTION_CELLS_PER_PARTICLE as u64 * n as u64);
    engine + start
}

/// Random sequential insertion: uniform candidates, rejected if closer than
/// `sigma` to an inserted particle (checked through a cell grid of side `>= sigma`).
fn random_insertion<V: Vector>(
    n: usize,
    geometry: &Geometry,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<V>, MdError> {
    let side = geometry.side;
    let m = insertion_cells_per_axis(V::D, n, side);
    let cell = side / m as f64;
    let cells = m.pow(V::D as u32);
    let mut heads = vec![NONE; cells];
    let mut next: Vec<u32> = Vec::with_capacity(n);
    let mut pos: Vec<V> = Vec::with_capacity(n);
    let max_attempts = 1000 * n as u64 + 10_000;
    let mut attempts = 0u64;
    let coords = |p: V| -> [usize; 3] {
        let mut c = [0usize; 3];
        for (k, ck) in c.iter_mut().enumerate().take(V::D) {
            *ck = ((p.get(k) / cell).floor().max(0.0) as usize).min(m - 1);
        }
        c
    };
    while pos.len() < n {
        attempts += 1;
        if attempts > max_attempts {
            return Err(MdError::Initialisation(format!(
                "random sequential insertion placed only {} of {n} particles in {max_attempts} \
                 attempts",
                pos.len()
            )));
        }
        let p = V::random_uniform(rng) * side;
        let c = coords(p);
        let mut ok = true;
        let span: usize = if m >= 3 { 3 } else { 1 };
        'outer: for combo in 0..span.pow(V::D as u32) {
            let mut rem = combo;
            let mut flat = 0usize;
            let mut stride = 1usize;
            for ck in c.iter().take(V::D) {
                let o = rem % span;
                rem /= span;
                let idx = if span == 1 { *ck } else { (ck + m + o - 1) % m };
                flat += idx * stride;
                stride *= m;
            }
            let mut j = heads[flat];
            while j != NONE {
                let mut r = p - pos[j as usize];
                for k in 0..V::D {
                    let x = r.get(k);
                    r.set(k, x - side * (x / side).round());
                }
                if r.length_squared() < SIGMA2 {
                    ok = false;
                    break 'outer;
                }
                j = next[j as usize];
            }
        }
        if ok {
            let mut flat = 0usize;
            let mut stride = 1usize;
            for ck in c.iter().take(V::D) {
                flat += ck * stride;
                stride *= m;
            }
            next.push(heads[flat]);
            heads[flat] = pos.len() as u32;
            pos.push(p);
        }
    }
    Ok(pos)
}

/// Lattice start: the best lattice of [`best_lattice`], `N` of its sites chosen at
/// random, each displaced uniformly in a ball of radius `0.49 (a - sigma)` (`a` the
/// nearest-site distance), so no two particles overlap.
fn lattice_start<V: Vector>(
    n: usize,
    side: f64,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<V>, MdError> {
    let lattice = best_lattice::<V>(n, side);
    let gap = lattice.nearest_neighbour_distance - SIGMA;
    if lattice.sites.len() < n || gap.is_nan() || gap <= 1e-6 {
        return Err(MdError::Initialisation(format!(
            "no start lattice holds {n} particles in a box of side {side:.6} sigma without \
             overlap (best: {}, nearest-site distance {:.6} sigma)",
            lattice.name, lattice.nearest_neighbour_distance
        )));
    }
    let mut sites = lattice.sites;
    // Partial Fisher-Yates: the first n entries become a uniform random subset.
    for k in 0..n {
        let pick = rng.random_range(k..sites.len());
        sites.swap(k, pick);
    }
    sites.truncate(n);
    let radius = 0.49 * gap;
    for s in sites.iter_mut() {
        let u: f64 = rng.random::<f64>();
        let r = radius * u.powf(1.0 / V::D as f64);
        let mut p = *s + V::random_unit(rng) * r;
        for k in 0..V::D {
            let x = p.get(k).rem_euclid(side);
            p.set(k, if x >= side { 0.0 } else { x });
        }
        *s = p;
    }
    Ok(sites)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec2, DVec3};
    use rand::SeedableRng;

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
