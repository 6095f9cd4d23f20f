//! The one place where the engine knows whether it runs disks (`d = 2`) or
//! spheres (`d = 3`).
//!
//! [`Vector`] is implemented for glam's `DVec2` and `DVec3`. Everything
//! outside this module (and outside `haff_theory::dim`) is generic over
//! `V: Vector`; every dimension-dependent formula of the engine lives here:
//! the box side from `N` and `phi`, the `d`-th root, the random Gaussian and
//! unit vectors, and the start lattices (square/triangular, simple
//! cubic/fcc).

use glam::{DVec2, DVec3};
use haff_theory::Dim;
use rand::Rng;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A standard normal deviate by Marsaglia's polar form of the Box–Muller
/// transform (G. Marsaglia & T. A. Bray, SIAM Review 6, 260 (1964)):
/// draw `(u, w)` uniform in the unit disk, return `u sqrt(-2 ln s / s)`,
/// `s = u^2 + w^2`. The second deviate of the pair is discarded, which keeps
/// the sampler stateless (and the engine's random stream simple to reason about).
#[inline]
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    loop {
        let u = 2.0 * rng.random::<f64>() - 1.0;
        let w = 2.0 * rng.random::<f64>() - 1.0;
        let s = u * u + w * w;
        if s > 0.0 && s < 1.0 {
            return u * (-2.0 * s.ln() / s).sqrt();
        }
    }
}

/// A site set of a start lattice in the periodic box `[0, L)^d`.
#[derive(Clone, Debug)]
pub struct Lattice<V> {
    /// Site positions, in `[0, L)^d` (units of `sigma`).
    pub sites: Vec<V>,
    /// Smallest distance between two sites, periodic images included (units of `sigma`).
    pub nearest_neighbour_distance: f64,
    /// Human-readable name with the site counts per axis, for error messages.
    pub name: String,
}

/// A `d`-dimensional vector of `f64` (position, velocity, displacement).
///
/// The associated type [`Vector::Image`] is an integer `d`-tuple used both
/// for the periodic image counters and for cell coordinates.
pub trait Vector:
    Copy
    + Clone
    + Debug
    + PartialEq
    + Default
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + Neg<Output = Self>
{
    /// The spatial dimension.
    const DIM: Dim;
    /// `d` as an index bound.
    const D: usize;
    /// An integer `d`-tuple: periodic image counters, cell coordinates.
    type Image: Copy
        + Clone
        + Debug
        + Default
        + PartialEq
        + Eq
        + std::hash::Hash
        + Send
        + Sync
        + AsRef<[i32]>
        + AsMut<[i32]>
        + 'static;

    /// The zero vector.
    fn zero() -> Self;
    /// Component `k < d`.
    fn get(&self, k: usize) -> f64;
    /// Set component `k < d`.
    fn set(&mut self, k: usize, value: f64);
    /// Scalar product.
    fn dot(self, other: Self) -> f64;
    /// Squared Euclidean norm.
    fn length_squared(self) -> f64;
    /// `|a x b|^2 = |a|^2 |b|^2 - (a.b)^2` (Lagrange's identity), computed from the
    /// components of the cross product (in 2D its one component `a_x b_y - a_y b_x`), so it
    /// is accurate to its own size even when `|a| |b|` is huge (no cancellation).
    fn cross_squared(self, other: Self) -> f64;
    /// Vector of independent standard normal components.
    fn random_gaussian<R: Rng + ?Sized>(rng: &mut R) -> Self;
    /// Vector uniformly distributed in the unit cube `[0, 1)^d`.
    fn random_uniform<R: Rng + ?Sized>(rng: &mut R) -> Self;
    /// The minimum-image separation of `self` (a difference of two positions) in a cubic
    /// periodic box of side `side`: each component shifted by a whole number of sides into
    /// `[-side/2, side/2]` (length units of `side`). The one minimum-image convention of the
    /// engine and its checks.
    #[inline]
    fn minimum_image(self, side: f64) -> Self {
        let mut r = self;
        for k in 0..Self::D {
            let x = r.get(k);
            r.set(k, x - side * (x / side).round());
        }
        r
    }
    /// Unit vector uniformly distributed on the sphere `S^(d-1)` (normalised Gaussian).
    fn random_unit<R: Rng + ?Sized>(rng: &mut R) -> Self {
        loop {
            let g = Self::random_gaussian(rng);
            let l2 = g.length_squared();
            // Reject the (practically impossible) tiny vectors whose direction is ill-defined.
            if l2 > 1e-200 {
                return g / l2.sqrt();
            }
        }
    }
    /// From the first `d` entries of a slice; `None` if it is shorter than `d`.
    fn from_slice(values: &[f64]) -> Option<Self>;
    /// Write the `d` components into `out[..d]` (panics if `out` is shorter: a caller bug).
    fn write_to_slice(&self, out: &mut [f64]);
    /// The image counters as a float vector (to form `pos + image * L`).
    fn image_to_vector(image: &Self::Image) -> Self;
    /// `x^(1/d)`: the side of a `d`-cube of volume `x`.
    fn root_d(x: f64) -> f64;
    /// `x^d`.
    fn pow_d(x: f64) -> f64;
    /// Candidate start lattices holding at least `n` sites in the box `[0, side)^d`
    /// (see [`best_lattice`]). Disks: square and rectangular-triangular
    /// lattices (`nx` columns, `ny` rows, odd rows shifted by half a column);
    /// spheres: simple cubic and face-centred cubic with `kx, ky, kz` cubic
    /// cells per axis (4 sites per fcc cell).
    fn lattice_candidates(n: usize, side: f64) -> Vec<(String, Vec<usize>, LatticeKind)>;
    /// Build the sites of one candidate from [`Vector::lattice_candidates`].
    fn lattice_sites(counts: &[usize], kind: LatticeKind, side: f64) -> Vec<Self>;
    /// Smallest periodic site distance of one candidate (closed form, units of length).
    fn lattice_nearest_distance(counts: &[usize], kind: LatticeKind, side: f64) -> f64;
}

/// Which Bravais lattice a start configuration uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LatticeKind {
    /// Square (d = 2) or simple cubic (d = 3), one site per cell.
    Simple,
    /// Triangular with shifted rows (d = 2) or face-centred cubic (d = 3).
    Dense,
}

/// The candidate lattice with the largest nearest-neighbour distance that
/// holds at least `n` sites in the periodic box of side `side`.
pub fn best_lattice<V: Vector>(n: usize, side: f64) -> Lattice<V> {
    let mut best: Option<(f64, String, Vec<usize>, LatticeKind)> = None;
    for (name, counts, kind) in V::lattice_candidates(n, side) {
        let nn = V::lattice_nearest_distance(&counts, kind, side);
        if best.as_ref().is_none_or(|b| nn > b.0) {
            best = Some((nn, name, counts, kind));
        }
    }
    match best {
        Some((nn, name, counts, kind)) => Lattice {
            sites: V::lattice_sites(&counts, kind, side),
            nearest_neighbour_distance: nn,
            name,
        },
        None => Lattice {
            sites: Vec::new(),
            nearest_neighbour_distance: 0.0,
            name: "none".to_string(),
        },
    }
}

impl Vector for DVec2 {
    const DIM: Dim = Dim::Two;
    const D: usize = 2;
    type Image = [i32; 2];

    #[inline(always)]
    fn zero() -> Self {
        DVec2::ZERO
    }
    #[inline(always)]
    fn get(&self, k: usize) -> f64 {
        self[k]
    }
    #[inline(always)]
    fn set(&mut self, k: usize, value: f64) {
        self[k] = value;
    }
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        DVec2::dot(self, other)
    }
    #[inline(always)]
    fn length_squared(self) -> f64 {
        DVec2::length_squared(self)
    }
    #[inline(always)]
    fn cross_squared(self, other: Self) -> f64 {
        let c = self.x * other.y - self.y * other.x;
        c * c
    }
    #[inline]
    fn random_gaussian<R: Rng + ?Sized>(rng: &mut R) -> Self {
        let x = standard_normal(rng);
        let y = standard_normal(rng);
        DVec2::new(x, y)
    }
    #[inline]
    fn random_uniform<R: Rng + ?Sized>(rng: &mut R) -> Self {
        let x = rng.random::<f64>();
        let y = rng.random::<f64>();
        DVec2::new(x, y)
    }
    fn from_slice(values: &[f64]) -> Option<Self> {
        match values {
            [x, y, ..] => Some(DVec2::new(*x, *y)),
            _ => None,
        }
    }
    fn write_to_slice(&self, out: &mut [f64]) {
        out[0] = self.x;
        out[1] = self.y;
    }
    #[inline(always)]
    fn image_to_vector(image: &[i32; 2]) -> Self {
        DVec2::new(f64::from(image[0]), f64::from(image[1]))
    }
    #[inline]
    fn root_d(x: f64) -> f64 {
        x.sqrt()
    }
    #[inline]
    fn pow_d(x: f64) -> f64 {
        x * x
    }

    fn lattice_candidates(n: usize, _side: f64) -> Vec<(String, Vec<usize>, LatticeKind)> {
        // Every row count ny (nx = ceil(n/ny) columns): square (any ny) and
        // triangular (even ny, so that the shifted rows close periodically).
        let mut out = Vec::new();
        let max_rows = n.max(1);
        for ny in 1..=max_rows {
            let nx = n.div_ceil(ny);
            // Only near-square grids can be good; skip the hopeless elongated ones.
            if nx > 4 * ny + 4 || ny > 4 * nx + 4 {
                continue;
            }
            out.push((
                format!("square {nx}x{ny}"),
                vec![nx, ny],
                LatticeKind::Simple,
            ));
            if ny % 2 == 0 {
                out.push((
                    format!("triangular {nx}x{ny}"),
                    vec![nx, ny],
                    LatticeKind::Dense,
                ));
            }
        }
        out
    }

    fn lattice_sites(counts: &[usize], kind: LatticeKind, side: f64) -> Vec<Self> {
        let (nx, ny) = (counts[0], counts[1]);
        let (ax, ay) = (side / nx as f64, side / ny as f64);
        let mut sites = Vec::with_capacity(nx * ny);
        for row in 0..ny {
            let shift = match kind {
                LatticeKind::Dense if row % 2 == 1 => 0.5,
                _ => 0.0,
            };
            for col in 0..nx {
                sites.push(DVec2::new(
                    (col as f64 + 0.25 + shift) * ax,
                    (row as f64 + 0.5) * ay,
                ));
            }
        }
        sites
    }

    fn lattice_nearest_distance(counts: &[usize], kind: LatticeKind, side: f64) -> f64 {
        let (nx, ny) = (counts[0], counts[1]);
        let (ax, ay) = (side / nx as f64, side / ny as f64);
        // Periodic images: a single column (row) sees itself at distance `side`.
        let along_x = if nx == 1 { side } else { ax };
        match kind {
            LatticeKind::Simple => along_x.min(if ny == 1 { side } else { ay }),
            // Rows r and r+1 are shifted by ax/2: distance sqrt(ax^2/4 + ay^2); rows r and r+2
            // are aligned at 2 ay (ny = 2 makes that the periodic self-image, 2 ay = side).
            LatticeKind::Dense => along_x.min((0.25 * ax * ax + ay * ay).sqrt()).min(2.0 * ay),
        }
    }
}

impl Vector for DVec3 {
    const DIM: Dim = Dim::Three;
    const D: usize = 3;
    type Image = [i32; 3];

    #[inline(always)]
    fn zero() -> Self {
        DVec3::ZERO
    }
    #[inline(always)]
    fn get(&self, k: usize) -> f64 {
        self[k]
    }
    #[inline(always)]
    fn set(&mut self, k: usize, value: f64) {
        self[k] = value;
    }
    #[inline(always)]
    fn dot(self, other: Self) -> f64 {
        DVec3::dot(self, other)
    }
    #[inline(always)]
    fn length_squared(self) -> f64 {
        DVec3::length_squared(self)
    }
    #[inline(always)]
    fn cross_squared(self, other: Self) -> f64 {
        DVec3::cross(self, other).length_squared()
    }
    #[inline]
    fn random_gaussian<R: Rng + ?Sized>(rng: &mut R) -> Self {
        let x = standard_normal(rng);
        let y = standard_normal(rng);
        let z = standard_normal(rng);
        DVec3::new(x, y, z)
    }
    #[inline]
    fn random_uniform<R: Rng + ?Sized>(rng: &mut R) -> Self {
        let x = rng.random::<f64>();
        let y = rng.random::<f64>();
        let z = rng.random::<f64>();
        DVec3::new(x, y, z)
    }
    fn from_slice(values: &[f64]) -> Option<Self> {
        match values {
            [x, y, z, ..] => Some(DVec3::new(*x, *y, *z)),
            _ => None,
        }
    }
    fn write_to_slice(&self, out: &mut [f64]) {
        out[0] = self.x;
        out[1] = self.y;
        out[2] = self.z;
    }
    #[inline(always)]
    fn image_to_vector(image: &[i32; 3]) -> Self {
        DVec3::new(
            f64::from(image[0]),
            f64::from(image[1]),
            f64::from(image[2]),
        )
    }
    #[inline]
    fn root_d(x: f64) -> f64 {
        x.cbrt()
    }
    #[inline]
    fn pow_d(x: f64) -> f64 {
        x * x * x
    }

    fn lattice_candidates(n: usize, _side: f64) -> Vec<(String, Vec<usize>, LatticeKind)> {
        // Cell counts (kx, ky, kz) near the cube root, ordered kx >= ky >= kz (the box is cubic,
        // so permutations are equivalent), smallest kz such that the cells hold n sites.
        let mut out = Vec::new();
        for (kind, per_cell, label) in [
            (LatticeKind::Simple, 1usize, "simple cubic"),
            (LatticeKind::Dense, 4usize, "fcc"),
        ] {
            let cells = n.div_ceil(per_cell).max(1);
            let k0 = (cells as f64).cbrt().round().max(1.0) as usize;
            let lo = k0.saturating_sub(2).max(1);
            for kx in lo..=k0 + 2 {
                for ky in lo..=kx {
                    let kz = cells.div_ceil(kx * ky).max(1);
                    if kz > ky || kz + 3 < ky {
                        continue;
                    }
                    out.push((format!("{label} {kx}x{ky}x{kz}"), vec![kx, ky, kz], kind));
                }
            }
        }
        out
    }

    fn lattice_sites(counts: &[usize], kind: LatticeKind, side: f64) -> Vec<Self> {
        let (kx, ky, kz) = (counts[0], counts[1], counts[2]);
        let a = DVec3::new(side / kx as f64, side / ky as f64, side / kz as f64);
        let basis: &[DVec3] = match kind {
            LatticeKind::Simple => &[DVec3::ZERO],
            LatticeKind::Dense => &[
                DVec3::ZERO,
                DVec3::new(0.5, 0.5, 0.0),
                DVec3::new(0.5, 0.0, 0.5),
                DVec3::new(0.0, 0.5, 0.5),
            ],
        };
        let mut sites = Vec::with_capacity(kx * ky * kz * basis.len());
        for ix in 0..kx {
            for iy in 0..ky {
                for iz in 0..kz {
                    for b in basis {
                        let cell = DVec3::new(ix as f64, iy as f64, iz as f64) + *b + 0.25;
                        sites.push(cell * a);
                    }
                }
            }
        }
        sites
    }

    fn lattice_nearest_distance(counts: &[usize], kind: LatticeKind, side: f64) -> f64 {
        let a: Vec<f64> = counts.iter().map(|&k| side / k as f64).collect();
        match kind {
            LatticeKind::Simple => a.iter().copied().fold(f64::INFINITY, f64::min),
            // fcc neighbours sit at (a_i/2, a_j/2) in each pair of axes; the cube edge a_i
            // is longer than those whenever the cell is not extremely anisotropic.
            LatticeKind::Dense => {
                let mut nn = a.iter().copied().fold(f64::INFINITY, f64::min);
                for i in 0..3 {
                    for j in i + 1..3 {
                        nn = nn.min(0.5 * (a[i] * a[i] + a[j] * a[j]).sqrt());
                    }
                }
                nn
            }
        }
    }
}

/// Side `L` of the periodic box holding `n` particles of diameter `sigma` at packing fraction
/// `phi`: [`Dim::box_side`] (the one formula, `L^d = N v_d (sigma/2)^d / phi`). Units: `sigma`
/// in length, `L` in length.
pub fn box_side<V: Vector>(n_particles: usize, packing_fraction: f64, sigma: f64) -> f64 {
    V::DIM.box_side(n_particles, packing_fraction, sigma)
}

/// [`box_side`] for a dimension known at run time: [`Dim::box_side`].
pub fn box_side_dim(dim: Dim, n_particles: usize, packing_fraction: f64, sigma: f64) -> f64 {
    dim.box_side(n_particles, packing_fraction, sigma)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn brute_nearest<V: Vector>(sites: &[V], side: f64) -> f64 {
        let mut best = f64::INFINITY;
        for (a, &p) in sites.iter().enumerate() {
            for &q in &sites[a + 1..] {
                best = best.min((p - q).minimum_image(side).length_squared().sqrt());
            }
        }
        best
    }

    fn lattice_closed_form_matches<V: Vector>() {
        for n in [7usize, 30, 64, 100, 250, 500] {
            let side = 10.0;
            for (_, counts, kind) in V::lattice_candidates(n, side) {
                let sites = V::lattice_sites(&counts, kind, side);
                assert!(sites.len() >= n);
                let nn = V::lattice_nearest_distance(&counts, kind, side);
                let brute = brute_nearest(&sites, side);
                assert!(
                    (nn - brute).abs() < 1e-9 * side || nn <= brute,
                    "{counts:?} {kind:?}: closed form {nn} vs brute force {brute}"
                );
            }
        }
    }

    #[test]
    fn lattice_nearest_distance_is_exact_or_conservative() {
        lattice_closed_form_matches::<DVec2>();
        lattice_closed_form_matches::<DVec3>();
    }

    #[test]
    fn normal_sampler_moments() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let m = 200_000;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for _ in 0..m {
            let x = standard_normal(&mut rng);
            s1 += x;
            s2 += x * x;
            s4 += x * x * x * x;
        }
        let m = m as f64;
        // Standard errors: mean 1/sqrt(m) = 2.2e-3, <x^2> sqrt(2/m) = 3.2e-3, <x^4> sqrt(96/m) = 0.022.
        assert!((s1 / m).abs() < 0.012);
        assert!((s2 / m - 1.0).abs() < 0.016);
        assert!((s4 / m - 3.0).abs() < 0.11);
    }

    #[test]
    fn unit_vectors_are_unit() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        for _ in 0..100 {
            assert!((DVec2::random_unit(&mut rng).length_squared() - 1.0).abs() < 1e-14);
            assert!((DVec3::random_unit(&mut rng).length_squared() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn box_side_gives_the_packing_fraction() {
        let l2 = box_side::<DVec2>(6400, 5e-4, 1.0);
        // The paper: box side about 3171 sigma.
        assert!((l2 - 3171.0).abs() < 1.0, "{l2}");
        let l3 = box_side::<DVec3>(1000, 0.5, 1.0);
        let phi = 1000.0 * std::f64::consts::PI / 6.0 / (l3 * l3 * l3);
        assert!((phi - 0.5).abs() < 1e-12);
    }
}
