//! Global bond-orientational order: is a configuration a disordered fluid or a crystal?
//!
//! - 3D: Steinhardt's global `Q6` (P. J. Steinhardt, D. R. Nelson & M. Ronchetti, Phys. Rev.
//!   B 28, 784 (1983), Eqs. (1.2)-(1.3)): over the `N_b` bonds (unordered pairs closer than a
//!   cutoff `r_c`), with `u_b` the unit bond vector,
//!
//!   `Q_6m = (1/N_b) sum_b Y_6m(u_b)`, `Q6 = sqrt( 4 pi / 13 sum_{m=-6..6} |Q_6m|^2 )`.
//!
//!   `Y_lm` are the orthonormal spherical harmonics; `Q6` does not depend on the orientation
//!   of the axes. Reference values (perfect lattices, nearest-neighbour shell only, from the
//!   addition theorem `4 pi / 13 sum_m Y_6m(u) Y_6m(u')^* = P_6(u.u')`): fcc `0.5745`, hcp
//!   `0.4848`, bcc (8 neighbours) `0.6285`, simple cubic `0.3536`, icosahedral cluster `0.6633`
//!   (Steinhardt et al., Table I).
//! - 2D: the global hexatic order `|psi6| = |(1/N_b) sum_b exp(6 i theta_b)|` (D. R. Nelson &
//!   B. I. Halperin, Phys. Rev. B 19, 2457 (1979); E. P. Bernard & W. Krauth, Phys. Rev. Lett.
//!   107, 155704 (2011) use the per-particle average, which weighs particles instead of
//!   bonds), `theta_b` the angle of bond `b` with the x axis. The ideal triangular lattice has
//!   `|psi6| = 1` (every bond at a multiple of 60 degrees); the square lattice `0`.
//!
//! # The random-fluid level
//! For `N_b` independent, isotropic bond directions (an uncorrelated fluid):
//! - 3D: `<|Q_6m|^2> = (1/N_b) <|Y_6m|^2> = 1 / (4 pi N_b)` (the average of `|Y_6m|^2` over
//!   the sphere is `1/(4 pi)` by normalisation), so `<Q6^2> = (4 pi / 13) 13 / (4 pi N_b) =
//!   1 / N_b`. By the central limit theorem the 13 real components of `(Q_6m)` (`m = 0`
//!   real, `m = 1..6` complex, `Q_{6,-m} = (-1)^m Q_6m^*`) are Gaussian with equal variances
//!   (the `2l+1` components of a rotation-invariant ensemble), so `13 N_b Q6^2` is
//!   chi-squared with 13 degrees of freedom.
//! - 2D: `<|psi6|^2> = (1/N_b) <|exp(6 i theta)|^2> = 1 / N_b`; the real and imaginary parts
//!   are Gaussian with variance `1 / (2 N_b)` each, so `N_b |psi6|^2` is exponential with
//!   mean 1.
//!
//! In both, the random level is `1 / sqrt(N_b)` ([`BondOrder::random_level`]). In a real
//! fluid neighbouring bonds are correlated over a few neighbour shells (local packing), so
//! `S6 = N_b value^2` ([`BondOrder::correlated_bonds`]) is the number of bonds per
//! orientationally correlated region: `1` for independent bonds, a size-independent `O(1-10)`
//! in a dense fluid, and `value^2 N_b`, growing like `N`, in a crystal. That last contrast is
//! the test of order: a fluid's value falls like `1/sqrt(N)`, a crystal's stays `O(1)`.
//!
//! # Bonds
//! A bond is a pair closer than the cutoff `r_c`, minimum image in the periodic box; each
//! pair once (`Y_6m(-u) = Y_6m(u)` and `exp(6 i (theta + pi)) = exp(6 i theta)`: the
//! direction's sign does not matter). [`default_cutoff`] puts `r_c` between the first and
//! second neighbour shells of the close-packed lattice at the same density, near the first
//! minimum of the dense fluid's pair correlation. The pairs are found through a cell grid
//! (cells of side `>= r_c`), `O(N)`.

use crate::error::MdError;
use crate::queue::EventQueue;
use crate::sim::Simulation;
use crate::vector::Vector;
use glam::{DVec2, DVec3};
use haff_theory::Dim;

/// "No particle" in the grid's lists.
const NONE: u32 = u32::MAX;

/// Global bond-orientational order of a configuration, with the bond count it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondOrder {
    /// `Q6` (3D) or `|psi6|` (2D), dimensionless, in `[0, 1]`.
    pub value: f64,
    /// Number of bonds `N_b` (unordered pairs closer than the cutoff).
    pub bonds: u64,
    /// The cutoff `r_c` (sigma).
    pub cutoff: f64,
}

impl BondOrder {
    /// `1 / sqrt(N_b)`: the root mean square value for `N_b` independent isotropic bond
    /// directions (module docs).
    pub fn random_level(&self) -> f64 {
        1.0 / (self.bonds as f64).sqrt()
    }

    /// `S6 = N_b value^2`: the number of bonds per orientationally correlated region
    /// (1 for independent bonds; about `N_b value^2`, growing like `N`, in a crystal).
    pub fn correlated_bonds(&self) -> f64 {
        self.bonds as f64 * self.value * self.value
    }
}

/// The default bond cutoff (sigma) at number density `density` (sigma^-d): midway between
/// the first and second neighbour shells of the close-packed lattice of that density,
/// `(1 + sqrt 2)/2 a` for fcc, `a = (sqrt 2 / n)^(1/3)` (4 sites per cubic cell of side
/// `sqrt 2 a`), and `(1 + sqrt 3)/2 a` for triangular, `a = (2 / (sqrt 3 n))^(1/2)` (one
/// site per rhombus of area `sqrt 3 a^2 / 2`). At `phi = 0.49` (spheres) it is
/// `1.385 sigma`, at `phi = 0.70` (disks) `1.554 sigma`: near the first minimum of the
/// dense fluid's `g(r)`, so a bond is a nearest-neighbour pair of the fluid as of the lattice.
pub fn default_cutoff(dim: Dim, density: f64) -> f64 {
    match dim {
        Dim::Two => 0.5 * (1.0 + 3.0f64.sqrt()) * (2.0 / (3.0f64.sqrt() * density)).sqrt(),
        Dim::Three => {
            0.5 * (1.0 + std::f64::consts::SQRT_2) * (std::f64::consts::SQRT_2 / density).cbrt()
        }
    }
}

/// Global `Q6` (3D) or `|psi6|` (2D) of the current configuration of `sim`, bonds = pairs
/// closer than `cutoff` (sigma; [`default_cutoff`] of the density is the usual choice).
///
/// `O(N)`; memory: a copy of the positions and the grid (`8 d + 4` bytes per particle and
/// at most 8 per particle for the cell heads), freed on return.
///
/// Errors: a cutoff that is not finite and positive, or not below half the box side (the
/// minimum image must be unique), or no bond at all ([`MdError::InvalidParameter`] naming
/// `cutoff`).
pub fn bond_order<V: Vector, Q: EventQueue>(
    sim: &Simulation<V, Q>,
    cutoff: f64,
) -> Result<BondOrder, MdError> {
    let positions: Vec<V> = sim.positions().collect();
    bond_order_of_positions(&positions, sim.box_side(), cutoff)
}

/// Steinhardt's global `Q6` of a sphere configuration ([`bond_order`]).
pub fn steinhardt_q6<Q: EventQueue>(
    sim: &Simulation<DVec3, Q>,
    cutoff: f64,
) -> Result<BondOrder, MdError> {
    bond_order(sim, cutoff)
}

/// The global hexatic order `|psi6|` of a disk configuration ([`bond_order`]).
pub fn hexatic_psi6<Q: EventQueue>(
    sim: &Simulation<DVec2, Q>,
    cutoff: f64,
) -> Result<BondOrder, MdError> {
    bond_order(sim, cutoff)
}

/// [`bond_order`] of bare positions in the periodic box `[0, side)^d` (any real coordinates:
/// they are wrapped), e.g. a lattice before it becomes a [`Simulation`].
pub fn bond_order_of_positions<V: Vector>(
    positions: &[V],
    side: f64,
    cutoff: f64,
) -> Result<BondOrder, MdError> {
    if !(cutoff.is_finite() && cutoff > 0.0 && cutoff < 0.5 * side) {
        return Err(MdError::invalid(
            "cutoff",
            cutoff,
            format!("0 < cutoff < half the box side ({:.6} sigma)", 0.5 * side),
        ));
    }
    let wrapped: Vec<V> = positions.iter().map(|p| wrap(*p, side)).collect();
    let mut grid = PairGrid::new(V::D, wrapped.len(), side, cutoff);
    grid.rebuild(&wrapped);
    let mut bonds = 0u64;
    let value = if V::D == 3 {
        let mut q6 = Q6Sum::default();
        grid.for_each_pair(&wrapped, cutoff * cutoff, |_, _, r, r2| {
            bonds += 1;
            q6.add(r.get(0), r.get(1), r.get(2), r2);
        });
        q6.value()
    } else {
        let mut psi6 = Psi6Sum::default();
        grid.for_each_pair(&wrapped, cutoff * cutoff, |_, _, r, r2| {
            bonds += 1;
            psi6.add(r.get(0), r.get(1), r2);
        });
        psi6.value()
    };
    if bonds == 0 {
        return Err(MdError::invalid(
            "cutoff",
            cutoff,
            "a cutoff with at least one pair closer than it",
        ));
    }
    Ok(BondOrder {
        value,
        bonds,
        cutoff,
    })
}

/// The running sums of `Q6`: `S_m = sum_b P~_6m(z_b) (x_b + i y_b)^m`, `m = 0..6` (see
/// [`y6_terms`]), over unit bond vectors.
#[derive(Clone, Copy, Debug, Default)]
struct Q6Sum {
    re: [f64; 7],
    im: [f64; 7],
    bonds: u64,
}

impl Q6Sum {
    /// Add the bond `(x, y, z)` of squared length `r2 > 0`.
    #[inline]
    fn add(&mut self, x: f64, y: f64, z: f64, r2: f64) {
        let inverse_length = 1.0 / r2.sqrt();
        let (tr, ti) = y6_terms(x * inverse_length, y * inverse_length, z * inverse_length);
        for m in 0..7 {
            self.re[m] += tr[m];
            self.im[m] += ti[m];
        }
        self.bonds += 1;
    }

    /// `Q6 = sqrt(4 pi/13 sum_m |Q_6m|^2)` with `Q_6m = N_6m S_m / N_b`,
    /// `N_6m^2 = 13/(4 pi) (6-m)!/(6+m)!`, the `m < 0` terms equal to the `m > 0` ones.
    fn value(&self) -> f64 {
        let mut sum = 0.0;
        for (m, ((norm2, re), im)) in Y6_NORM2_OVER_13
            .iter()
            .zip(&self.re)
            .zip(&self.im)
            .enumerate()
        {
            let weight = if m == 0 { 1.0 } else { 2.0 };
            sum += weight * norm2 * (re * re + im * im);
        }
        let nb = self.bonds as f64;
        (sum / (nb * nb)).sqrt()
    }
}

/// The running sum of `exp(6 i theta_b)` over bonds.
#[derive(Clone, Copy, Debug, Default)]
struct Psi6Sum {
    re: f64,
    im: f64,
    bonds: u64,
}

impl Psi6Sum {
    /// Add the bond `(x, y)` of squared length `r2 > 0`: `exp(6 i theta) = (x + i y)^6 / r^6`
    /// (no trigonometry).
    #[inline]
    fn add(&mut self, x: f64, y: f64, r2: f64) {
        let (a, b) = (x * x - y * y, 2.0 * x * y); // (x + i y)^2
        let (c, d) = (a * a - b * b, 2.0 * a * b); // ^4
        let (e, f) = (c * a - d * b, c * b + d * a); // ^6
        let r6 = r2 * r2 * r2;
        self.re += e / r6;
        self.im += f / r6;
        self.bonds += 1;
    }

    /// `|psi6| = |sum_b exp(6 i theta_b)| / N_b`.
    fn value(&self) -> f64 {
        (self.re * self.re + self.im * self.im).sqrt() / self.bonds as f64
    }
}

/// `(6 - m)! / (6 + m)!`, m = 0..6: the squared normalisation of `Y_6m` over `13 / (4 pi)`.
const Y6_NORM2_OVER_13: [f64; 7] = [
    1.0,
    1.0 / 42.0,        // 5!/7!
    1.0 / 1680.0,      // 4!/8!
    1.0 / 60480.0,     // 3!/9!
    1.0 / 1814400.0,   // 2!/10!
    1.0 / 39916800.0,  // 1!/11!
    1.0 / 479001600.0, // 0!/12!
];

/// The `m = 0..6` terms `P_6^m(z) / (1 - z^2)^(m/2) (x + i y)^m` of a unit vector `(x, y, z)`
/// (real and imaginary parts): `Y_6m = N_6m` times this (Condon-Shortley sign dropped; only
/// `|Q_6m|` is used), since `(1 - z^2)^(m/2) exp(i m phi) = (x + i y)^m`. The associated
/// Legendre functions `P_6^m` (Abramowitz & Stegun 8.6, by the recurrence 8.5.3):
/// `(231 z^6 - 315 z^4 + 105 z^2 - 5)/16`, `(21/8) z (33 z^4 - 30 z^2 + 5)`,
/// `(105/8)(33 z^4 - 18 z^2 + 1)`, `(315/2) z (11 z^2 - 3)`, `(945/2)(11 z^2 - 1)`,
/// `10395 z`, `10395`, each times `(1 - z^2)^(m/2)`.
#[inline]
fn y6_terms(x: f64, y: f64, z: f64) -> ([f64; 7], [f64; 7]) {
    let z2 = z * z;
    let z4 = z2 * z2;
    let legendre = [
        (231.0 * z4 * z2 - 315.0 * z4 + 105.0 * z2 - 5.0) / 16.0,
        21.0 / 8.0 * z * (33.0 * z4 - 30.0 * z2 + 5.0),
        105.0 / 8.0 * (33.0 * z4 - 18.0 * z2 + 1.0),
        315.0 / 2.0 * z * (11.0 * z2 - 3.0),
        945.0 / 2.0 * (11.0 * z2 - 1.0),
        10395.0 * z,
        10395.0,
    ];
    let mut re = [0.0; 7];
    let mut im = [0.0; 7];
    let (mut wr, mut wi) = (1.0, 0.0); // (x + i y)^m
    for m in 0..7 {
        re[m] = legendre[m] * wr;
        im[m] = legendre[m] * wi;
        let (nr, ni) = (wr * x - wi * y, wr * y + wi * x);
        wr = nr;
        wi = ni;
    }
    (re, im)
}

/// `p` wrapped into `[0, side)` per axis.
#[inline]
pub(crate) fn wrap<V: Vector>(p: V, side: f64) -> V {
    let mut w = p;
    for k in 0..V::D {
        let x = p.get(k).rem_euclid(side);
        w.set(k, if x >= side { 0.0 } else { x });
    }
    w
}

/// Most grid cells per particle (a dilute box holds far more cells of side `r_c` than
/// particles; bigger cells only cost more pair tests).
const GRID_CELLS_PER_PARTICLE: usize = 2;

/// A cell grid for pair loops within a range `r_max` in the periodic cube `[0, side)^d`:
/// `m` cells per axis of side `side / m >= r_max` and at least 3 per axis, so every pair
/// closer than `r_max` sits in the same or adjacent cells and has a unique minimum image
/// (`r_max <= side / 3`); with fewer than 3, a single cell (all pairs; the caller keeps
/// `r_max < side / 2`). Intrusive singly linked lists (`heads` per cell, `next` per
/// particle), rebuilt in place: no allocation after [`PairGrid::new`].
pub(crate) struct PairGrid {
    d: usize,
    m: usize,
    side: f64,
    inverse_cell_side: f64,
    heads: Vec<u32>,
    next: Vec<u32>,
    /// Half of the `3^d - 1` neighbour offsets (the first nonzero component positive), so
    /// each pair of adjacent cells is visited once.
    half_stencil: [[i32; 3]; 13],
    half_len: usize,
}

impl PairGrid {
    /// A grid for `n` particles and pairs closer than `r_max`.
    pub(crate) fn new(d: usize, n: usize, side: f64, r_max: f64) -> Self {
        let m = Self::cells_per_axis(d, n, side, r_max);
        let mut half_stencil = [[0i32; 3]; 13];
        let mut half_len = 0;
        if m >= 3 {
            for combo in 0..3usize.pow(d as u32) {
                let mut o = [0i32; 3];
                let mut rem = combo;
                for ok in o.iter_mut().take(d) {
                    *ok = (rem % 3) as i32 - 1;
                    rem /= 3;
                }
                // Keep o if its last nonzero component is positive (one of each +-o pair).
                if let Some(&last) = o[..d].iter().rev().find(|&&c| c != 0) {
                    if last > 0 {
                        half_stencil[half_len] = o;
                        half_len += 1;
                    }
                }
            }
        }
        PairGrid {
            d,
            m,
            side,
            inverse_cell_side: m as f64 / side,
            heads: vec![NONE; m.pow(d as u32)],
            next: vec![NONE; n],
            half_stencil,
            half_len,
        }
    }

    /// Cells per axis: as many of side `>= r_max (1 + 1e-9)` as fit (the margin keeps a
    /// position that round-off puts in the next cell within reach), at most
    /// [`GRID_CELLS_PER_PARTICLE`] `n` in all; 1 if fewer than 3 fit.
    pub(crate) fn cells_per_axis(d: usize, n: usize, side: f64, r_max: f64) -> usize {
        let by_range = (side / (r_max * (1.0 + 1e-9))).floor().max(1.0);
        let by_count = ((GRID_CELLS_PER_PARTICLE * n.max(1)) as f64)
            .powf(1.0 / d as f64)
            .floor();
        let m = by_range.min(by_count).max(1.0) as usize;
        if m >= 3 {
            m
        } else {
            1
        }
    }

    /// Sort every position (in `[0, side)`, [`wrap`]) into its cell.
    pub(crate) fn rebuild<V: Vector>(&mut self, positions: &[V]) {
        self.heads.fill(NONE);
        for (i, p) in positions.iter().enumerate() {
            let c = self.cell_of(*p);
            self.next[i] = self.heads[c];
            self.heads[c] = i as u32;
        }
    }

    /// Flat cell index of a position.
    #[inline]
    pub(crate) fn cell_of<V: Vector>(&self, p: V) -> usize {
        let mut flat = 0usize;
        let mut stride = 1usize;
        for k in 0..self.d {
            // In [0, side): floor in [0, m], m only by round-off just below the wall.
            let c = ((p.get(k) * self.inverse_cell_side) as usize).min(self.m - 1);
            flat += c * stride;
            stride *= self.m;
        }
        flat
    }

    /// Call `visit(i, j, r, r^2)` for every unordered pair `i != j` closer than
    /// `sqrt(range2) <= r_max`, `r` the minimum-image separation `x_i - x_j`, in a fixed
    /// order (cells in flat order; deterministic). The grid must be [`PairGrid::rebuild`]t
    /// from the same positions, which must lie in `[0, side)` ([`wrap`]). With 3 or more cells
    /// per axis the periodic image of a neighbour is fixed by its cell offset (`x_j` shifted
    /// by `+-L` where the offset wraps), the engine's convention, which is the minimum image
    /// for pairs closer than a cell side; with one cell, the minimum image of every pair.
    #[inline]
    pub(crate) fn for_each_pair<V: Vector, F: FnMut(usize, usize, V, f64)>(
        &self,
        positions: &[V],
        range2: f64,
        mut visit: F,
    ) {
        let m = self.m;
        let side = self.side;
        if self.half_len == 0 {
            // One cell: all pairs, minimum image.
            let mut i = self.heads[0];
            while i != NONE {
                let pi = positions[i as usize];
                let mut j = self.next[i as usize];
                while j != NONE {
                    let r = (pi - positions[j as usize]).minimum_image(side);
                    let r2 = r.length_squared();
                    if r2 < range2 {
                        visit(i as usize, j as usize, r, r2);
                    }
                    j = self.next[j as usize];
                }
                i = self.next[i as usize];
            }
            return;
        }
        let mut neighbours = [0usize; 13];
        let mut shifts = [V::zero(); 13];
        for c in 0..self.heads.len() {
            if self.heads[c] == NONE {
                continue;
            }
            let mut coords = [0usize; 3];
            let mut rem = c;
            for ck in coords.iter_mut().take(self.d) {
                *ck = rem % m;
                rem /= m;
            }
            for (s, o) in self.half_stencil[..self.half_len].iter().enumerate() {
                let mut flat = 0usize;
                let mut stride = 1usize;
                let mut shift = V::zero();
                for k in 0..self.d {
                    let x = coords[k] as i64 + o[k] as i64;
                    let wrapped = if x < 0 {
                        shift.set(k, -side);
                        m - 1
                    } else if x as usize >= m {
                        shift.set(k, side);
                        0
                    } else {
                        x as usize
                    };
                    flat += wrapped * stride;
                    stride *= m;
                }
                neighbours[s] = flat;
                shifts[s] = shift;
            }
            let mut i = self.heads[c];
            while i != NONE {
                let pi = positions[i as usize];
                let mut j = self.next[i as usize];
                while j != NONE {
                    let r = pi - positions[j as usize];
                    let r2 = r.length_squared();
                    if r2 < range2 {
                        visit(i as usize, j as usize, r, r2);
                    }
                    j = self.next[j as usize];
                }
                for (&nc, &shift) in neighbours[..self.half_len].iter().zip(&shifts) {
                    let mut j = self.heads[nc];
                    while j != NONE {
                        let r = pi - (positions[j as usize] + shift);
                        let r2 = r.length_squared();
                        if r2 < range2 {
                            visit(i as usize, j as usize, r, r2);
                        }
                        j = self.next[j as usize];
                    }
                }
                i = self.next[i as usize];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// The addition theorem: `sum_{m=-6..6} |Y_6m(u)|^2 = 13 / (4 pi)` for every unit vector,
    /// i.e. `sum_m w_m (6-m)!/(6+m)! |term_m|^2 = 1` (checks the Legendre polynomials).
    #[test]
    fn spherical_harmonics_obey_the_addition_theorem() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for _ in 0..1000 {
            let u = DVec3::random_unit(&mut rng);
            let (re, im) = y6_terms(u.x, u.y, u.z);
            let mut sum = 0.0;
            for m in 0..7 {
                let w = if m == 0 { 1.0 } else { 2.0 };
                sum += w * Y6_NORM2_OVER_13[m] * (re[m] * re[m] + im[m] * im[m]);
            }
            assert!((sum - 1.0).abs() < 1e-12, "{u:?}: {sum}");
        }
    }

    /// `Q6` of one neighbour shell.
    fn shell_q6(bonds: &[DVec3]) -> f64 {
        let mut q6 = Q6Sum::default();
        for b in bonds {
            q6.add(b.x, b.y, b.z, b.length_squared());
        }
        q6.value()
    }

    /// Steinhardt et al. (1983), Table I: fcc 0.5745, hcp 0.4848, bcc (8 neighbours)
    /// 0.6285, simple cubic 0.3536, icosahedron 0.6633, for one shell of each; and the
    /// perfect hexagonal shell has `|psi6| = 1`, a square one 0.
    #[test]
    fn shells_give_steinhardts_values() {
        let mut fcc = Vec::new();
        let mut bcc = Vec::new();
        for x in [-1.0, 0.0, 1.0] {
            for y in [-1.0, 0.0, 1.0] {
                for z in [-1.0, 0.0, 1.0] {
                    let v = DVec3::new(x, y, z);
                    let zeros = [x, y, z].iter().filter(|c| **c == 0.0).count();
                    if zeros == 1 {
                        fcc.push(v);
                    }
                    if zeros == 0 {
                        bcc.push(v);
                    }
                }
            }
        }
        let sc = [
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
        ];
        // hcp: 6 in the plane, 3 above and 3 below at the same azimuths (fcc would turn the
        // lower triangle by 60 degrees), ideal c/a = sqrt(8/3).
        let mut hcp = Vec::new();
        for k in 0..6 {
            let t = std::f64::consts::FRAC_PI_3 * k as f64;
            hcp.push(DVec3::new(t.cos(), t.sin(), 0.0));
        }
        for k in 0..3 {
            let t = std::f64::consts::FRAC_PI_6 + 2.0 * std::f64::consts::FRAC_PI_3 * k as f64;
            let (x, y) = (t.cos() / 3f64.sqrt(), t.sin() / 3f64.sqrt());
            let h = (2.0f64 / 3.0).sqrt();
            hcp.push(DVec3::new(x, y, h));
            hcp.push(DVec3::new(x, y, -h));
        }
        let g = 0.5 * (1.0 + 5f64.sqrt());
        let mut icosahedron = Vec::new();
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                icosahedron.push(DVec3::new(0.0, s1, s2 * g));
                icosahedron.push(DVec3::new(s1, s2 * g, 0.0));
                icosahedron.push(DVec3::new(s2 * g, 0.0, s1));
            }
        }
        for (name, shell, expected) in [
            ("fcc", fcc, 0.57452),
            ("hcp", hcp, 0.48476),
            ("bcc", bcc, 0.62854),
            ("sc", sc.to_vec(), 0.35355),
            ("icosahedron", icosahedron, 0.66332),
        ] {
            let q6 = shell_q6(&shell);
            assert!((q6 - expected).abs() < 1e-5, "{name}: {q6} vs {expected}");
        }
        let mut hexagon = Psi6Sum::default();
        let mut square = Psi6Sum::default();
        for k in 0..6 {
            let t = std::f64::consts::FRAC_PI_3 * k as f64 + 0.3;
            hexagon.add(t.cos(), t.sin(), 1.0);
        }
        for (x, y) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)] {
            square.add(x, y, 1.0);
        }
        assert!((hexagon.value() - 1.0).abs() < 1e-12);
        assert!(square.value() < 1e-12);
    }

    /// The pair loop finds exactly the pairs of an all-pairs minimum-image loop.
    #[test]
    fn grid_pairs_match_all_pairs() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        for (n, side, range) in [(300, 7.0, 1.3), (40, 3.5, 1.2), (200, 10.0, 2.5)] {
            let p: Vec<DVec3> = (0..n)
                .map(|_| DVec3::random_uniform(&mut rng) * side)
                .collect();
            let mut grid = PairGrid::new(3, n, side, range);
            grid.rebuild(&p);
            let mut found = Vec::new();
            grid.for_each_pair(&p, range * range, |i, j, _, _| {
                found.push((i.min(j), i.max(j)))
            });
            found.sort_unstable();
            let mut expected = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    if (p[i] - p[j]).minimum_image(side).length_squared() < range * range {
                        expected.push((i, j));
                    }
                }
            }
            assert_eq!(found, expected, "n {n} side {side} range {range}");
            let _ = rng.random::<f64>();
        }
    }
}
