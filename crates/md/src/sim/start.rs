//! The start protocol: random sequential insertion or a lattice, Maxwellian velocities,
//! building the engine from positions and velocities, and the elastic equilibration.

#[allow(unused_imports)]
use super::*;

/// Above this packing fraction the start is a lattice; below, random sequential insertion.
pub(super) fn insertion_limit(d: usize) -> f64 {
    if d == 2 {
        0.40
    } else {
        0.25
    }
}

/// Maxwellian velocities (`m = 1`, `T = 1`): Gaussian components, the mean
/// removed, then scaled so that `sum |v|^2 = N d` exactly, i.e. `T = m <|v|^2>/d = 1`
/// (physics.md, Notation).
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
    // The start: positions (inserted or lattice sites, up to 2 n) and velocities, and the
    // insertion grid (heads and next links).
    let start = (3 * size_of::<V>() as u64 + size_of::<u32>() as u64) * n as u64
        + size_of::<u32>() as u64 * (INSERTION_CELLS_PER_PARTICLE as u64 * n as u64);
    engine + start
}

/// Random sequential insertion: uniform candidates, rejected if closer than
/// `sigma` to an inserted particle (checked through a cell grid of side `>= sigma`).
pub(super) fn random_insertion<V: Vector>(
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
