//! The start protocol: positions, Maxwellian velocities, building the engine from
//! positions and velocities, and the elastic equilibration.
//!
//! # Positions: a disordered fluid at every packing fraction
//! - Up to the insertion limit (`phi <= 0.40` disks, `0.25` spheres): random sequential
//!   insertion ([`random_insertion`]) through a cell grid of side `>= sigma`.
//! - Above, up to [`crate::params::max_packing_fraction`] (0.70 / 0.50), the dense start
//!   ([`dense_start`]): insertion at the reduced diameter `sigma (phi_seed/phi)^(1/d)`
//!   (`phi_seed` = 0.40 disks, 0.15 spheres, [`dense_seed_packing`]; overlaps of up to a
//!   quarter (disks) or a third (spheres) of a diameter), then the overlap removal
//!   ([`remove_overlaps`]): FIRE (Bitzek et al., Phys. Rev. Lett. 97, 170201 (2006))
//!   minimises `U = (1/2) sum (s - r)^2` over pairs closer than `s = 1.01 sigma` (a pair list
//!   with a skin of `0.35 sigma`, built through a cell grid), until no pair is closer than
//!   `sigma (1 + 2e-9)`, about 80 iterations at the densest `phi`; the engine's cell lists
//!   then confirm `sigma (1 + 1e-9)`. Below jamming (0.64 spheres, 0.84 disks)
//!   the energy goes to zero; a bounded iteration count ends a failure with
//!   [`MdError::Initialisation`]. The result is amorphous: its global bond-orientational
//!   order ([`crate::order`]: `Q6`, `|psi6|`) is at the random-fluid level `O(1/sqrt(N_b))`,
//!   where a lattice has `0.57` (fcc) or `~1` (triangular). Why not the lattice of earlier
//!   versions: near freezing (hard spheres freeze at 0.494; hard disks are liquid up to
//!   0.70, E. P. Bernard & W. Krauth, Phys. Rev. Lett. 107, 155704 (2011)) a lattice melts
//!   slowly: after the protocol's 20 collisions per particle a lattice start still has
//!   `Q6 = 0.36` (spheres, 0.49) and `|psi6| = 0.68` (disks, 0.70), against `0.01-0.03` for
//!   the dense start (`tests/dense_start.rs`), so runs and benchmarks there would time and
//!   measure a crystal. The lattice start stays available as [`Simulation::new_lattice`].
//!
//! Start time of the dense start (one core of a shared 2-core AMD EPYC, release build):
//! spheres at 0.49: 0.4 s for `N = 3e4`, 16 s for `N = 1e6`; disks at 0.70: 0.14 s and 8 s
//! (`crates/md/tests/dense_start.rs`, the ignored `dense_start_timing`). Peak resident memory
//! of the whole process for `N = 1e6`: 229 (spheres) and 214 (disks) bytes per particle.

#[allow(unused_imports)]
use super::*;

/// Up to this packing fraction the start is random sequential insertion; above, the dense
/// start ([`dense_start`]).
pub(super) fn insertion_limit(d: usize) -> f64 {
    if d == 2 {
        0.40
    } else {
        0.25
    }
}

/// Maxwellian velocities (`m = 1`, `T = 1`): Gaussian components, the mean
/// removed, then scaled so that `sum |v|^2 = N d` exactly, i.e. `T = m <|v|^2>/d = 1`
/// (docs/physics.md, Notation).
pub(super) fn maxwellian<V: Vector>(n: usize, rng: &mut Xoshiro256PlusPlus) -> Vec<V> {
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
pub(super) fn insertion_cells_per_axis(d: usize, n: usize, side: f64) -> usize {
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
pub(super) const INSERTION_CELLS_PER_PARTICLE: f64 = 2.0;

/// An upper estimate of the peak heap memory (bytes) of building and running one
/// [`Simulation`] of `n` particles in dimension `dim` on a grid of `cells` cells: the larger
/// of two phases that never coexist (the first's buffers are freed before the engine is
/// allocated):
/// - the engine's buffers ([`Simulation::memory_bytes`] counts the same ones) plus what the
///   start holds while it is built: positions (inserted points, or lattice sites, up to
///   `2 n` of them) and velocities, and the insertion grid (`n` links, up to `2 n` heads);
/// - the dense start's overlap removal (`remove_overlaps`): positions, velocities, forces
///   and anchors (`4 d` floats per particle; the sort by cell before needs only `1.5 d`),
///   its grid, and its pair list, reserved for
///   `n rho V_d(r_list)` pairs (twice the ideal-gas count), at the largest allowed
///   packing fraction.
///
/// For `N = 1e6` this is 260 bytes per particle for spheres and 236 for disks, plus 4 per grid
/// cell (264 / 240 at `phi = 0.49` / `0.70` with the default cell side; the engine phase; the
/// overlap removal needs 184 / 113); the measured peak resident memory of a dense
/// start (`phi = 0.49` / `0.70`) is 229 / 214. For resource checks before a run; the bench
/// (`haff bench md`) measures the real peak.
pub fn estimated_peak_bytes(dim: Dim, n: usize, cells: usize) -> u64 {
    match dim {
        Dim::Two => peak_bytes::<DVec2>(n, cells),
        Dim::Three => peak_bytes::<DVec3>(n, cells),
    }
}

pub(super) fn peak_bytes<V: Vector>(n: usize, cells: usize) -> u64 {
    use std::mem::size_of;
    let per_particle = size_of::<Hot<V>>()
        + size_of::<Cold<V>>()
        + size_of::<Link>()
        + size_of::<f64>() // scratch keys
        + 3 * size_of::<u32>() // id_of_slot, slot_of_id, new_of_old
        + size_of::<u64>() // sort scratch
        + crate::queue::BYTES_PER_PARTICLE;
    let engine = per_particle as u64 * n as u64 + size_of::<u32>() as u64 * cells as u64;
    // While the engine is built: positions (inserted or lattice sites, up to 2 n) and
    // velocities, and the insertion grid (heads and next links).
    let build = (3 * size_of::<V>() as u64 + size_of::<u32>() as u64) * n as u64
        + size_of::<u32>() as u64 * (INSERTION_CELLS_PER_PARTICLE as u64 * n as u64);
    engine
        .saturating_add(build)
        .max(overlap_removal_bytes::<V>(n))
}

/// Heap bytes of [`remove_overlaps`] for `n` particles at the largest allowed packing
/// fraction: `4 d` floats per particle, the pair grid (cells of side `>= r_list`, fewer
/// than particles) and the reserved pair list.
pub(super) fn overlap_removal_bytes<V: Vector>(n: usize) -> u64 {
    use std::mem::size_of;
    let density = V::DIM.number_density(crate::params::max_packing_fraction(V::DIM), SIGMA);
    let vectors = 4 * size_of::<V>() as u64 * n as u64;
    let grid = 2 * size_of::<u32>() as u64 * n as u64;
    let pairs = size_of::<[u32; 2]>() as u64 * overlap_pair_capacity(V::D, n, density) as u64;
    vectors + grid + pairs
}

/// Pairs reserved for the overlap removal's list of `n` particles at number density
/// `density`: `n rho V_d(r_list)`, `r_list = 1.01 sigma + skin` and `V_d` the volume of the
/// `d`-ball, i.e. twice the ideal-gas count `n rho V_d / 2` (the fluid's `g(r)` averaged over
/// the ball stays below 2: it is zero inside `sigma`; about 5 pairs per sphere are listed
/// at `phi = 0.50`, against 10 reserved). More pairs would only grow the list.
pub(super) fn overlap_pair_capacity(d: usize, n: usize, density: f64) -> usize {
    let r = OVERLAP_REMOVAL_CONTACT * SIGMA + OVERLAP_REMOVAL_SKIN * SIGMA;
    let ball = if d == 2 {
        std::f64::consts::PI * r * r
    } else {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r
    };
    (n as f64 * density * ball).ceil() as usize
}

/// Random sequential insertion: uniform candidates, rejected if closer than
/// `diameter <= sigma` to an inserted particle (checked through a cell grid of side
/// `>= sigma`).
pub(super) fn random_insertion<V: Vector>(
    n: usize,
    side: f64,
    diameter: f64,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<V>, MdError> {
    let diameter2 = diameter * diameter;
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
                if r.length_squared() < diameter2 {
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

/// Contact diameter of the overlap removal over `sigma`: pairs are pushed apart to
/// `sigma (1 + 0.01)`, so the minimisation stops (every pair `>= sigma (1 + 2e-9)`) well
/// before the soft-sphere energy reaches zero, at an effective packing fraction
/// `phi (1.01)^d` (0.505 for spheres at 0.49, 0.714 for disks at 0.70), far below jamming.
pub(super) const OVERLAP_REMOVAL_CONTACT: f64 = 1.01;

/// Smallest pair distance of the dense start over `sigma`: the overlap removal runs until
/// every pair is at least this far apart (minimum image); [`Simulation::new`] then asserts
/// `sigma (1 + 1e-9)` through the engine's cell lists, which round differently by a few ulps.
pub(super) const DENSE_START_SEPARATION: f64 = 1.0 + 2e-9;

/// Skin of the overlap removal's pair list (sigma): the list holds the pairs closer than
/// `1.01 sigma + skin` and is rebuilt when a particle may have moved by half the skin.
pub(super) const OVERLAP_REMOVAL_SKIN: f64 = 0.35;

/// Most iterations of the overlap removal before [`MdError::Initialisation`].
pub(super) const OVERLAP_REMOVAL_MAX_ITERATIONS: usize = 20_000;

/// FIRE parameters (E. Bitzek, P. Koskinen, F. Gaehler, M. Moseler & P. Gumbsch, Phys. Rev.
/// Lett. 97, 170201 (2006): `N_min = 5`, `f_inc = 1.1`, `f_dec = 0.5`, `alpha_start = 0.1`,
/// `f_alpha = 0.99`, `dt_max = 10 dt_MD`), in the units of the harmonic overlap energy
/// (mass 1, spring constant 1: a contact's period is `2 pi / sqrt 2 = 4.4`).
mod fire {
    pub const DELAY_STEPS: u32 = 5;
    pub const DT_GROWTH: f64 = 1.1;
    pub const DT_SHRINK: f64 = 0.5;
    pub const ALPHA_START: f64 = 0.1;
    pub const ALPHA_SHRINK: f64 = 0.99;
    pub const DT_START: f64 = 0.1;
    pub const DT_MAX: f64 = 1.0;
    pub const DT_MIN: f64 = 1e-3;
}

/// Packing fraction of the seed of the dense start: 0.40 for disks (the insertion limit),
/// 0.15 for spheres, where insertion is still cheap (a random candidate fits with
/// probability `exp(-mu_ex/T) = 0.19` in the hard-sphere fluid at 0.15, 0.03 at 0.25, by the
/// Carnahan-Starling `mu_ex/T = (8 phi - 9 phi^2 + 3 phi^3)/(1 - phi)^3`); the overlap
/// removal then needs about as many iterations (80 at `phi = 0.49`) as from 0.25, and the
/// start of `N = 2e5` spheres takes 3.9 s instead of 4.4 s.
pub(super) fn dense_seed_packing(d: usize) -> f64 {
    if d == 2 {
        0.40
    } else {
        0.15
    }
}

/// The dense start (`phi` above [`insertion_limit`]): random sequential insertion of `n`
/// points at the reduced diameter `sigma (phi_seed / phi)^(1/d)` (`phi_seed` of
/// [`dense_seed_packing`]), then [`remove_overlaps`] grows them to `sigma`, then the ids are shuffled
/// (Fisher-Yates) so that they carry no spatial order (the minimisation works in cell order
/// for locality). Deterministic in `rng`.
pub(super) fn dense_start<V: Vector>(
    n: usize,
    side: f64,
    phi: f64,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<V>, MdError> {
    let seed_diameter = SIGMA * (dense_seed_packing(V::D) / phi).powf(1.0 / V::D as f64);
    let mut positions = random_insertion::<V>(n, side, seed_diameter, rng)?;
    remove_overlaps(&mut positions, side, phi)?;
    for k in (1..n).rev() {
        let pick = rng.random_range(0..=k);
        positions.swap(k, pick);
    }
    Ok(positions)
}

/// Overlap removal: minimise the harmonic overlap energy
///
/// `U = (1/2) sum_{pairs, r < s} (s - r)^2`, `s = `[`OVERLAP_REMOVAL_CONTACT`]` sigma`
///
/// (soft spheres of diameter `s`; `r` the minimum-image distance) by FIRE ([`fire`]; the
/// semi-implicit Euler step of J. Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)),
/// pair forces from a pair list of the pairs closer than `s + skin`
/// ([`OVERLAP_REMOVAL_SKIN`]), built through a cell grid of side `>= s + skin` and rebuilt
/// when a particle has moved by more than half the skin since (so no pair closer than `s`
/// is ever missing; positions kept in `[0, L)`, sorted once by cell for locality), until
/// every pair is at least [`DENSE_START_SEPARATION`]` sigma` apart. Below jamming (random
/// close packing, 0.64 for spheres, 0.84 for disks; `phi <= 0.50` / `0.70` here) the
/// minimum of `U` is zero and reached. Returns the number of iterations;
/// [`MdError::Initialisation`] after [`OVERLAP_REMOVAL_MAX_ITERATIONS`] (no silent
/// fallback). Buffers: velocities, forces and the anchor positions of the list (`3 d`
/// floats per particle), the grid and the pair list (reserved once,
/// [`overlap_pair_capacity`]); nothing is allocated per iteration. Deterministic: a fixed
/// order of every sum.
pub(super) fn remove_overlaps<V: Vector>(
    positions: &mut [V],
    side: f64,
    phi: f64,
) -> Result<usize, MdError> {
    let n = positions.len();
    let contact = OVERLAP_REMOVAL_CONTACT * SIGMA;
    let contact2 = contact * contact;
    let target = DENSE_START_SEPARATION * SIGMA;
    let target2 = target * target;
    let list_range = contact + OVERLAP_REMOVAL_SKIN * SIGMA;
    let mut grid = crate::order::PairGrid::new(V::D, n, side, list_range);
    // A stable sort: the order within a cell is the insertion order, whatever the algorithm.
    positions.sort_by_key(|p| grid.cell_of(*p));
    let mut velocity = vec![V::zero(); n];
    let mut force = vec![V::zero(); n];
    let density = n as f64 / V::pow_d(side);
    let mut pairs: Vec<[u32; 2]> = Vec::with_capacity(overlap_pair_capacity(V::D, n, density));
    // Positions when the pair list was built, and the largest displacement since.
    let mut anchors = positions.to_vec();
    let mut moved = f64::INFINITY;
    let half_side = 0.5 * side;
    let mut dt = fire::DT_START;
    let mut alpha = fire::ALPHA_START;
    let mut downhill_steps = 0u32;
    let mut closest2 = 0.0;
    for iteration in 0..OVERLAP_REMOVAL_MAX_ITERATIONS {
        if 2.0 * moved > OVERLAP_REMOVAL_SKIN * SIGMA {
            // Every pair now closer than `contact` was closer than `list_range` then.
            grid.rebuild(positions);
            pairs.clear();
            grid.for_each_pair(positions, list_range * list_range, |i, j, _, _| {
                pairs.push([i as u32, j as u32]);
            });
            anchors.copy_from_slice(positions);
        }
        force.fill(V::zero());
        closest2 = f64::INFINITY;
        for &[i, j] in &pairs {
            let (i, j) = (i as usize, j as usize);
            let r = nearest_image(positions[i] - positions[j], side, half_side);
            let r2 = r.length_squared();
            if r2 < contact2 {
                closest2 = f64::min(closest2, r2);
                let distance = r2.sqrt();
                if distance > 0.0 {
                    // F_i = -dU/dx_i = (s - r) r_ij / r, r_ij = x_i - x_j.
                    let f = r * ((contact - distance) / distance);
                    force[i] += f;
                    force[j] -= f;
                }
            }
        }
        if closest2 >= target2 {
            return Ok(iteration);
        }
        let mut power = 0.0;
        for (f, v) in force.iter().zip(&velocity) {
            power += f.dot(*v);
        }
        if power > 0.0 {
            downhill_steps += 1;
            if downhill_steps > fire::DELAY_STEPS {
                dt = (dt * fire::DT_GROWTH).min(fire::DT_MAX);
                alpha *= fire::ALPHA_SHRINK;
            }
        } else {
            // Uphill: step back half a step, stop, and restart cautiously.
            downhill_steps = 0;
            dt = (dt * fire::DT_SHRINK).max(fire::DT_MIN);
            alpha = fire::ALPHA_START;
            for (x, v) in positions.iter_mut().zip(velocity.iter_mut()) {
                *x = wrap_small_step(*x - *v * (0.5 * dt), side);
                *v = V::zero();
            }
        }
        // Semi-implicit Euler, then FIRE's mixing v <- (1 - alpha) v + alpha |v| F / |F|.
        let mut v2 = 0.0;
        let mut f2 = 0.0;
        for (v, f) in velocity.iter_mut().zip(&force) {
            *v += *f * dt;
            v2 += v.length_squared();
            f2 += f.length_squared();
        }
        let mix = if f2 > 0.0 {
            alpha * (v2 / f2).sqrt()
        } else {
            0.0
        };
        let mut moved2: f64 = 0.0;
        for (((x, v), f), anchor) in positions
            .iter_mut()
            .zip(velocity.iter_mut())
            .zip(&force)
            .zip(&anchors)
        {
            *v = *v * (1.0 - alpha) + *f * mix;
            *x = wrap_small_step(*x + *v * dt, side);
            moved2 = moved2.max(nearest_image(*x - *anchor, side, half_side).length_squared());
        }
        moved = moved2.sqrt();
    }
    Err(MdError::Initialisation(format!(
        "the overlap removal of the dense start (phi = {phi}, N = {n}) did not converge in \
         {OVERLAP_REMOVAL_MAX_ITERATIONS} iterations: the closest pair is at {:.9} sigma \
         (needed: >= {target} sigma)",
        closest2.sqrt()
    )))
}

/// The minimum image of the difference `r` of two positions in `[0, L)`: one shift by `L`
/// at most per axis (cheaper than [`Vector::minimum_image`]'s rounding).
#[inline]
fn nearest_image<V: Vector>(mut r: V, side: f64, half_side: f64) -> V {
    for k in 0..V::D {
        let x = r.get(k);
        if x > half_side {
            r.set(k, x - side);
        } else if x < -half_side {
            r.set(k, x + side);
        }
    }
    r
}

/// A position moved by less than `L` from `[0, L)` back into `[0, L)`.
#[inline]
fn wrap_small_step<V: Vector>(mut p: V, side: f64) -> V {
    for k in 0..V::D {
        let mut x = p.get(k);
        if x < 0.0 {
            x += side;
            if x >= side {
                // -x below half an ulp of L: x + L rounds to L.
                x = 0.0;
            }
        } else if x >= side {
            x -= side;
        }
        p.set(k, x);
    }
    p
}

/// Lattice start: the best lattice of [`best_lattice`], `N` of its sites chosen at
/// random, each displaced uniformly in a ball of radius `0.49 (a - sigma)` (`a` the
/// nearest-site distance), so no two particles overlap.
pub(super) fn lattice_start<V: Vector>(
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

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    /// A new system in the paper's start protocol (Sec. IV), disordered at every allowed
    /// packing fraction:
    /// - `phi <= 0.40` (disks) / `0.25` (spheres): uniform random non-overlapping positions
    ///   by random sequential insertion through a cell grid;
    /// - above, up to the largest allowed `phi` (0.70 / 0.50): insertion at the reduced
    ///   diameter `sigma (phi_seed / phi)^(1/d)` (`phi_seed` = 0.40 disks, 0.15 spheres),
    ///   then the overlap removal (FIRE minimisation of the harmonic overlap energy of soft spheres
    ///   of diameter `1.01 sigma`, until every pair is `>= sigma (1 + 2e-9)` apart), checked
    ///   through the engine's cell lists ([`Simulation::first_overlap`] finds no pair closer
    ///   than `sigma (1 + 1e-9)`). This is an amorphous packing below jamming (a fluid's
    ///   bond-orientational order, [`crate::order`]), not a lattice, so the elastic run
    ///   starts from a fluid and no crystal has to melt. Start time at the densest `phi`
    ///   below 1 s for `N = 3e4`, 8-16 s for `N = 1e6` (module docs).
    ///
    /// Maxwellian velocities with zero total momentum, scaled to `T = m <|v|^2>/d = 1`
    /// exactly. Call [`Simulation::equilibrate`] next for the elastic run of the protocol.
    /// Deterministic in `rng`.
    ///
    /// Errors: invalid parameters (naming the field and its range), a box smaller than
    /// 3 sigma, a failed insertion, an overlap removal that did not converge in
    /// 20 000 iterations ([`MdError::Initialisation`]).
    pub fn new(params: &MdParams, rng: &mut Xoshiro256PlusPlus) -> Result<Self, MdError> {
        let geometry = params.geometry::<V>()?;
        let n = params.n_particles;
        let phi = params.packing_fraction;
        let dense = phi > insertion_limit(V::D);
        let positions = if dense {
            dense_start::<V>(n, geometry.side, phi, rng)?
        } else {
            random_insertion::<V>(n, geometry.side, SIGMA, rng)?
        };
        let velocities = maxwellian::<V>(n, rng);
        let sim = Self::from_parts(params.clone(), geometry, positions, velocities)?;
        if dense {
            if let Some((i, j, distance)) = sim.first_overlap(SIGMA * (1.0 + 1e-9)) {
                return Err(MdError::Initialisation(format!(
                    "the dense start left particles {i} and {j} at {distance:.12} sigma (a bug: \
                     the overlap removal guarantees >= sigma (1 + 2e-9))"
                )));
            }
        }
        Ok(sim)
    }

    /// A crystal start (the start of earlier versions above `phi = 0.40` / `0.25`, kept as
    /// the ordered reference of [`crate::order`] and for melting studies): the best of the
    /// square/triangular (disks) or simple-cubic/fcc (spheres) lattices filling the box
    /// ([`crate::vector::best_lattice`]; random vacancies when the site count exceeds `N`),
    /// each particle displaced uniformly within a ball of radius `0.49 (a - sigma)`, `a`
    /// the nearest-site distance; Maxwellian velocities as in [`Simulation::new`].
    ///
    /// Errors: invalid parameters, or no lattice holding `N` sites without overlap.
    pub fn new_lattice(params: &MdParams, rng: &mut Xoshiro256PlusPlus) -> Result<Self, MdError> {
        let geometry = params.geometry::<V>()?;
        let n = params.n_particles;
        let positions = lattice_start::<V>(n, geometry.side, rng)?;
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

    pub(super) fn from_parts(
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Above close packing (0.9069 for disks) no configuration is free of overlaps: the
    /// overlap removal must stop at its iteration bound with an error, not loop or fall back.
    #[test]
    fn overlap_removal_fails_loudly_above_close_packing() {
        let n = 100;
        let side = Dim::Two.box_side(n, 0.95, SIGMA);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut positions: Vec<DVec2> = (0..n)
            .map(|_| DVec2::random_uniform(&mut rng) * side)
            .collect();
        match remove_overlaps(&mut positions, side, 0.95) {
            Err(MdError::Initialisation(message)) => {
                assert!(message.contains("did not converge"), "{message}")
            }
            other => panic!("expected a convergence error, got {other:?}"),
        }
    }

    /// From uniform random points (overlaps of any depth) at the densest allowed packing,
    /// the removal converges to every pair `>= sigma (1 + 2e-9)` (all pairs checked).
    #[test]
    fn overlap_removal_separates_random_points() {
        let n = 400;
        let side = Dim::Two.box_side(n, 0.70, SIGMA);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let mut positions: Vec<DVec2> = (0..n)
            .map(|_| DVec2::random_uniform(&mut rng) * side)
            .collect();
        let iterations = remove_overlaps(&mut positions, side, 0.70).expect("converges");
        assert!(iterations > 0);
        for i in 0..n {
            for j in i + 1..n {
                let r = (positions[i] - positions[j]).minimum_image(side).length();
                assert!(r >= DENSE_START_SEPARATION * SIGMA, "{i} {j}: {r}");
            }
        }
    }
}
