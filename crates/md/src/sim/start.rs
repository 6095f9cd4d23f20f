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

use super::dense::*;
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

/// Maxwellian velocities (`m = 1`, `T = 1`): [`maxwellian_mixture`] with unit masses (whose
/// divisions and products by 1 are exact: the same bits as a one-mass formula).
pub(super) fn maxwellian<V: Vector>(n: usize, rng: &mut Xoshiro256PlusPlus) -> Vec<V> {
    maxwellian_mixture(&vec![1.0; n], rng)
}

/// Maxwellian velocities of a mixture: particle `i` of mass `masses[i]` gets Gaussian
/// components of variance `1/m_i` (every species at `T = 1`), the centre-of-mass velocity
/// `sum m v / sum m` is removed, then all are scaled so that `sum m |v|^2 = N d` exactly
/// (`T = sum m |v|^2 / (N d) = 1`, docs/physics.md, Notation).
pub(super) fn maxwellian_mixture<V: Vector>(
    masses: &[f64],
    rng: &mut Xoshiro256PlusPlus,
) -> Vec<V> {
    let n = masses.len();
    let mut v: Vec<V> = masses
        .iter()
        .map(|&m| V::random_gaussian(rng) / m.sqrt())
        .collect();
    let mut sum = V::zero();
    let mut total = 0.0;
    for (x, &m) in v.iter().zip(masses) {
        sum += *x * m;
        total += m;
    }
    let mean = sum / total;
    let mut sq = 0.0;
    for (x, &m) in v.iter_mut().zip(masses) {
        *x -= mean;
        sq += m * x.length_squared();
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
    random_insertion_in_order(n, side, diameter, None, rng)
}

/// [`random_insertion`] of particles whose diameters are `diameter` times `sizes[i]`
/// (`None`: all 1): a candidate is refused if it is closer than `diameter (s_i + s_j)/2` to an
/// inserted particle. The largest are inserted first (a large particle finds no hole among
/// small ones long before the small ones stop fitting), equal sizes in id order (so equal
/// sizes insert exactly as one species); the grid's cells are at least the largest contact.
pub(super) fn random_insertion_sized<V: Vector>(
    n: usize,
    side: f64,
    diameter: f64,
    sizes: Option<&[f64]>,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<V>, MdError> {
    let Some(sizes) = sizes else {
        return random_insertion_in_order(n, side, diameter, None, rng);
    };
    let mut order: Vec<usize> = (0..n).collect();
    // Stable: equal sizes keep id order.
    order.sort_by(|&a, &b| sizes[b].total_cmp(&sizes[a]));
    let sorted: Vec<f64> = order.iter().map(|&k| sizes[k]).collect();
    let placed = random_insertion_in_order::<V>(n, side, diameter, Some(&sorted), rng)?;
    let mut out = vec![V::zero(); n];
    for (p, &id) in placed.into_iter().zip(&order) {
        out[id] = p;
    }
    Ok(out)
}

/// Random sequential insertion in the order given (`sizes[k]` the size of the `k`-th inserted).
fn random_insertion_in_order<V: Vector>(
    n: usize,
    side: f64,
    diameter: f64,
    sizes: Option<&[f64]>,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<V>, MdError> {
    let diameter2 = diameter * diameter;
    let largest = sizes.map_or(1.0, |s| s.iter().copied().fold(0.0, f64::max));
    let m = insertion_cells_per_axis(V::D, n, side / largest);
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
                let contact2 = match sizes {
                    None => diameter2,
                    Some(s) => {
                        let c = 0.5 * diameter * (s[pos.len()] + s[j as usize]);
                        c * c
                    }
                };
                if r.length_squared() < contact2 {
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
        let (positions, velocities) = match &params.mixture {
            None => {
                let positions = if dense {
                    dense_start::<V>(n, geometry.side, phi, rng)?
                } else {
                    random_insertion::<V>(n, geometry.side, SIGMA, rng)?
                };
                (positions, maxwellian::<V>(n, rng))
            }
            Some(mixture) => {
                let of = |f: fn(&crate::params::Species) -> f64| -> Vec<f64> {
                    (0..n)
                        .map(|i| f(&mixture.species[mixture.species_of(i)]))
                        .collect()
                };
                let sizes = of(|s| s.diameter / SIGMA);
                let positions = if dense {
                    dense_start_sized::<V>(&sizes, geometry.side, phi, rng)?
                } else {
                    random_insertion_sized::<V>(n, geometry.side, SIGMA, Some(&sizes), rng)?
                };
                (positions, maxwellian_mixture::<V>(&of(|s| s.mass), rng))
            }
        };
        let sim = Self::from_parts(params.clone(), geometry, positions, velocities)?;
        if dense {
            if let Some((i, j, distance)) = sim.first_overlap(1.0 + 1e-9) {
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
        if params.max_contact() > SIGMA {
            return Err(MdError::invalid(
                "species.diameter",
                params.max_contact(),
                "at most sigma for the lattice start (its sites are spaced for sigma)",
            ));
        }
        let positions = lattice_start::<V>(n, geometry.side, rng)?;
        let velocities = match &params.mixture {
            None => maxwellian::<V>(n, rng),
            Some(m) => {
                let masses: Vec<f64> = (0..n).map(|i| m.species[m.species_of(i)].mass).collect();
                maxwellian_mixture::<V>(&masses, rng)
            }
        };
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
        if let Some((i, j, distance)) = sim.first_overlap(1.0 - 1e-9) {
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
        let mix = params
            .mixture
            .as_ref()
            .map(|m| Box::new(MixTables::new(m, params.alpha)));
        let species_of = |i: usize| -> u32 {
            params
                .mixture
                .as_ref()
                .map_or(0, |m| m.species_of(i) as u32)
        };
        let species: Vec<u32> = (0..n).map(species_of).collect();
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
            mix,
            rough: None,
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
        for ((p, v), &species) in positions.iter().zip(&velocities).zip(&species) {
            sim.hot.push(Hot {
                pos: *p,
                vel: *v,
                time: 0.0,
                counter: 0,
                species,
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
        let mixture_alphas = self.mix.as_mut().map(|t| {
            let saved = t.alpha.clone();
            t.alpha.fill(1.0);
            saved
        });
        let target = self.counts.collisions
            + haff_theory::binary_collisions(collisions_per_particle, self.hot.len()).round()
                as u64;
        let result = self.advance(Stop::at_collisions(target), &mut NoObserver);
        self.alpha = alpha;
        if let (Some(t), Some(saved)) = (self.mix.as_mut(), mixture_alphas) {
            t.alpha = saved;
        }
        result?;
        self.reset_origin();
        Ok(())
    }
}
