//! Snapshot observables of a synced system: velocity moments (temperature, kinetic energy,
//! momentum, the kurtosis a2), mean-square displacement, and the paper's HCS homogeneity
//! checks on a coarse grid.
//!
//! They run only on sampling ticks and only if a scene asks for them; each works on slices
//! the caller fills once per tick (buffers reused, no allocation after the first tick).
//! Units: `m = 1`, `k_B = 1`; velocities in whatever units the caller passes (real or
//! rescaled), lengths in `sigma`.

use crate::vector::Vector;

/// First moments of a set of velocities, from which T, the kinetic energy and a2 follow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityMoments<V: Vector> {
    /// Number of velocities.
    pub n: usize,
    /// Mean velocity `u` (flow velocity of the whole system).
    pub mean: V,
    /// `<|v - u|^2>`.
    pub mean_c2: f64,
    /// `<|v - u|^4>`.
    pub mean_c4: f64,
    /// `<|v|^2>` (about zero, not the mean).
    pub mean_v2: f64,
}

impl<V: Vector> VelocityMoments<V> {
    /// Two passes over `velocities` (mean first, so the peculiar moments are accurate).
    pub fn of(velocities: &[V]) -> Self {
        let n = velocities.len();
        let inv_n = 1.0 / n.max(1) as f64;
        let mut sum = V::zero();
        for &v in velocities {
            sum += v;
        }
        let mean = sum * inv_n;
        let (mut c2, mut c4, mut v2) = (0.0, 0.0, 0.0);
        for &v in velocities {
            let c = (v - mean).length_squared();
            c2 += c;
            c4 += c * c;
            v2 += v.length_squared();
        }
        VelocityMoments {
            n,
            mean,
            mean_c2: c2 * inv_n,
            mean_c4: c4 * inv_n,
            mean_v2: v2 * inv_n,
        }
    }

    /// Granular temperature `T = m <|v - u|^2> / d` (docs/physics.md, Notation; `m = 1`).
    pub fn temperature(&self) -> f64 {
        self.mean_c2 / V::DIM.as_f64()
    }

    /// Total kinetic energy `(m/2) sum |v|^2` (`m = 1`).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mean_v2 * self.n as f64
    }

    /// Total momentum `m sum v` (`m = 1`).
    pub fn momentum(&self) -> V {
        self.mean * self.n as f64
    }

    /// Excess kurtosis `a2 = d <c^4> / ((d+2) <c^2>^2) - 1` (docs/physics.md, Kurtosis check of
    /// (E 11); van Noije & Ernst, Granular Matter 1, 57 (1998)); 0 for a Maxwellian.
    pub fn a2(&self) -> f64 {
        let d = V::DIM.as_f64();
        d * self.mean_c4 / ((d + 2.0) * self.mean_c2 * self.mean_c2) - 1.0
    }
}

/// The scaled speeds `c_i = |v_i - u| / v0`, `v0 = sqrt(2T/m)`, `T = m <|v - u|^2>/d` the
/// temperature of `moments` (computed from the same `velocities`), `u` their mean: the
/// variable of the speed histogram `[output.speed_histogram]` (van Noije & Ernst, Granular
/// Matter 1, 57 (1998), Eq. (9); `m = 1`). Scale-invariant: real and rescaled velocities give
/// the same `c`. Then `<c^2> = d/2` exactly (up to round-off).
pub fn scaled_speeds<'a, V: Vector>(
    velocities: &'a [V],
    moments: &VelocityMoments<V>,
) -> impl Iterator<Item = f64> + 'a {
    // v0^2 = 2 T / m = 2 <|v - u|^2> / d.
    let inv_v0 = (V::DIM.as_f64() / (2.0 * moments.mean_c2)).sqrt();
    let mean = moments.mean;
    velocities
        .iter()
        .map(move |&v| (v - mean).length_squared().sqrt() * inv_v0)
}

/// Mean-square displacement `<|r(t) - r(0)|^2>` over the first `count` particles, from
/// unwrapped positions (units `sigma^2`).
pub fn mean_square_displacement<V: Vector>(now: &[V], start: &[V], count: usize) -> f64 {
    let count = count.min(now.len()).min(start.len());
    if count == 0 {
        return 0.0;
    }
    let sum: f64 = now[..count]
        .iter()
        .zip(&start[..count])
        .map(|(&a, &b)| (a - b).length_squared())
        .sum();
    sum * PLANTED_MSD_FACTOR / count as f64
}

/// Factor on the recorded MSD: exactly 1 unless the `planted-bias-1pct` cargo feature is on.
/// That feature exists only for the demonstration of issue 13 that every physics test of `D*`
/// fails on a planted 1 % bias (`scripts/planted_bias`): the displacements scaled by
/// `sqrt(1.01)`, so the MSD and `D*` (E 38) by 1.01. Never enable it for a run.
#[cfg(feature = "planted-bias-1pct")]
const PLANTED_MSD_FACTOR: f64 = 1.01;
/// Factor on the recorded MSD: exactly 1 (see the `planted-bias-1pct` feature).
#[cfg(not(feature = "planted-bias-1pct"))]
const PLANTED_MSD_FACTOR: f64 = 1.0;

/// The paper's homogeneity indicators (Sec. IV) on a coarse grid, with the values an ideal
/// homogeneous gas with the same cell occupancy would show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homogeneity {
    /// Relative rms of the cell densities, `sqrt(<(N_c - N/M)^2>) / (N/M)`.
    pub density_rms: f64,
    /// The same for uncorrelated uniform positions (multinomial occupancy):
    /// `sqrt((1 - 1/M) M / N)`.
    pub density_rms_ideal: f64,
    /// Coarse-grained flow kinetic energy over thermal energy,
    /// `sum_c M_c |u_c|^2 / sum_i m_i |v_i - u_c(i)|^2`, `u_c = sum m v / M_c` the mass-weighted
    /// mean velocity of cell c and `M_c` its mass (`N_c` for particles of one mass).
    pub flow_energy_ratio: f64,
    /// The same for uncorrelated velocities: each occupied cell's `M_c |u_c|^2 = |P_c|^2/M_c`
    /// has mean `d T` (any masses at one temperature: `<|P_c|^2> = sum m_i^2 d T/m_i`) and the
    /// thermal part loses one `d T` per occupied cell, so `M_occ / (N - M_occ)` with `M_occ`
    /// the occupied cells.
    pub flow_energy_ratio_ideal: f64,
}

/// A coarse grid of `cells_per_axis^d` cells over the periodic box, with its buffers.
#[derive(Clone, Debug)]
pub struct CoarseGrid<V: Vector> {
    cells_per_axis: usize,
    box_side: f64,
    counts: Vec<u32>,
    momenta: Vec<V>,
    /// Mass per cell (the count for particles of unit mass).
    masses: Vec<f64>,
    /// Each particle's cell, kept between the two passes of `measure`.
    cell_of_particle: Vec<u32>,
}

impl<V: Vector> CoarseGrid<V> {
    /// A grid of `cells_per_axis` (>= 1) cells per axis over a box of side `box_side`.
    pub fn new(cells_per_axis: usize, box_side: f64) -> Self {
        let cells_per_axis = cells_per_axis.max(1);
        let cells = cells_per_axis.pow(V::D as u32);
        CoarseGrid {
            cells_per_axis,
            box_side,
            counts: vec![0; cells],
            momenta: vec![V::zero(); cells],
            masses: vec![0.0; cells],
            cell_of_particle: Vec::new(),
        }
    }

    /// Number of cells `M`.
    pub fn cells(&self) -> usize {
        self.counts.len()
    }

    fn cell_of(&self, position: V) -> usize {
        let scale = self.cells_per_axis as f64 / self.box_side;
        let mut index = 0;
        for k in (0..V::D).rev() {
            let x = position.get(k).rem_euclid(self.box_side);
            let c = ((x * scale) as usize).min(self.cells_per_axis - 1);
            index = index * self.cells_per_axis + c;
        }
        index
    }

    /// Measures both indicators for wrapped (or unwrapped) `positions` and `velocities`.
    pub fn measure(&mut self, positions: &[V], velocities: &[V]) -> Homogeneity {
        self.measure_with_masses(positions, velocities, |_| 1.0)
    }

    /// [`CoarseGrid::measure`] for particles of masses `mass(i)` (units of `m`; a mixture):
    /// the density counts particles, the flow is mass-weighted (the field docs). With unit
    /// masses the arithmetic is [`CoarseGrid::measure`]'s, bit for bit.
    pub fn measure_with_masses(
        &mut self,
        positions: &[V],
        velocities: &[V],
        mass: impl Fn(usize) -> f64,
    ) -> Homogeneity {
        self.counts.iter_mut().for_each(|c| *c = 0);
        self.momenta.iter_mut().for_each(|p| *p = V::zero());
        self.masses.iter_mut().for_each(|m| *m = 0.0);
        self.cell_of_particle.clear();
        for (i, (&r, &v)) in positions.iter().zip(velocities).enumerate() {
            let c = self.cell_of(r);
            let m = mass(i);
            self.cell_of_particle.push(c as u32);
            self.counts[c] += 1;
            self.masses[c] += m;
            self.momenta[c] += v * m;
        }
        let n = positions.len() as f64;
        let m = self.cells() as f64;
        let mean = n / m;
        let mut density_var = 0.0;
        let mut flow = 0.0;
        let mut occupied = 0usize;
        for ((&count, &p), &cell_mass) in self.counts.iter().zip(&self.momenta).zip(&self.masses) {
            let dn = count as f64 - mean;
            density_var += dn * dn;
            if count > 0 {
                occupied += 1;
                flow += p.length_squared() / cell_mass;
            }
        }
        let mut thermal = 0.0;
        for (i, (&c, &v)) in self.cell_of_particle.iter().zip(velocities).enumerate() {
            let c = c as usize;
            let u = self.momenta[c] / self.masses[c];
            thermal += mass(i) * (v - u).length_squared();
        }
        let occupied = occupied as f64;
        Homogeneity {
            density_rms: (density_var / m).sqrt() / mean,
            density_rms_ideal: ((1.0 - 1.0 / m) / mean).sqrt(),
            flow_energy_ratio: if thermal > 0.0 { flow / thermal } else { 0.0 },
            flow_energy_ratio_ideal: occupied / (n - occupied).max(1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec2, DVec3};
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn maxwellian_moments_have_zero_a2_and_the_set_temperature() {
        // 2e5 Gaussian velocities of unit variance per component: T = 1 and a2 = 0 within
        // their standard errors, sqrt(2/(dN)) for T and about sqrt(8/(d(d+2)N))... bounded
        // here by 5 / sqrt(N) for both (generous, still a 0.011 test of a2).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let n = 200_000;
        let v2: Vec<DVec2> = (0..n).map(|_| DVec2::random_gaussian(&mut rng)).collect();
        let v3: Vec<DVec3> = (0..n).map(|_| DVec3::random_gaussian(&mut rng)).collect();
        let tol = 5.0 / (n as f64).sqrt();
        let m2 = VelocityMoments::of(&v2);
        let m3 = VelocityMoments::of(&v3);
        assert!((m2.temperature() - 1.0).abs() < tol);
        assert!((m3.temperature() - 1.0).abs() < tol);
        assert!(m2.a2().abs() < tol, "{}", m2.a2());
        assert!(m3.a2().abs() < tol, "{}", m3.a2());
    }

    #[test]
    fn a2_of_a_two_speed_distribution_is_exact() {
        // Speeds 1 and 3 in equal numbers, opposite directions so u = 0:
        // <c^2> = 5, <c^4> = 41, a2 = d 41 / ((d+2) 25) - 1.
        let v = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(-3.0, 0.0, 0.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(3.0, 0.0, 0.0),
        ];
        let m = VelocityMoments::of(&v);
        assert!((m.a2() - (3.0 * 41.0 / (5.0 * 25.0) - 1.0)).abs() < 1e-14);
        assert!((m.kinetic_energy() - 0.5 * 20.0).abs() < 1e-14);
    }

    #[test]
    fn homogeneity_flags_a_cluster_and_not_a_uniform_gas() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let side = 100.0;
        let n = 40_000;
        let uniform: Vec<DVec2> = (0..n)
            .map(|_| DVec2::random_uniform(&mut rng) * side)
            .collect();
        let thermal: Vec<DVec2> = (0..n).map(|_| DVec2::random_gaussian(&mut rng)).collect();
        let mut grid = CoarseGrid::<DVec2>::new(8, side);
        let h = grid.measure(&uniform, &thermal);
        // Uniform positions: the rms is the multinomial one within ~10% (64 cells).
        assert!(
            (h.density_rms / h.density_rms_ideal - 1.0).abs() < 0.25,
            "{h:?}"
        );
        assert!(
            (h.flow_energy_ratio / h.flow_energy_ratio_ideal - 1.0).abs() < 0.5,
            "{h:?}"
        );
        // Half the particles in one corner cell, and a shear flow: both flags far above ideal.
        let clustered: Vec<DVec2> = uniform
            .iter()
            .enumerate()
            .map(|(i, &r)| if i % 2 == 0 { r * 0.1 } else { r })
            .collect();
        let sheared: Vec<DVec2> = uniform
            .iter()
            .zip(&thermal)
            .map(|(r, &v)| v + DVec2::new((r.y / side - 0.5) * 4.0, 0.0))
            .collect();
        let hc = grid.measure(&clustered, &thermal);
        assert!(hc.density_rms > 10.0 * hc.density_rms_ideal, "{hc:?}");
        let hs = grid.measure(&uniform, &sheared);
        assert!(
            hs.flow_energy_ratio > 10.0 * hs.flow_energy_ratio_ideal,
            "{hs:?}"
        );
    }

    #[test]
    fn mass_weighted_homogeneity_is_ideal_for_a_thermal_mixture_and_a_counterflow_and_flags_a_flow()
    {
        // Uniform positions; half the particles of mass 9 with velocities 1/3 as wide (one
        // temperature): the mass-weighted flow ratio is the ideal one within its noise (~5 %
        // here, 64 cells of ~600), as the one-mass test; unit masses are measure() bit for bit.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
        let side = 100.0;
        let n = 40_000;
        let r: Vec<DVec2> = (0..n)
            .map(|_| DVec2::random_uniform(&mut rng) * side)
            .collect();
        let mass = |i: usize| -> f64 {
            if i % 2 == 0 {
                9.0
            } else {
                1.0
            }
        };
        let v: Vec<DVec2> = (0..n)
            .map(|i| DVec2::random_gaussian(&mut rng) / mass(i).sqrt())
            .collect();
        let mut grid = CoarseGrid::<DVec2>::new(8, side);
        let h = grid.measure_with_masses(&r, &v, mass);
        assert!(
            (h.flow_energy_ratio / h.flow_energy_ratio_ideal - 1.0).abs() < 0.5,
            "{h:?}"
        );
        assert_eq!(
            grid.measure_with_masses(&r, &v, |_| 1.0),
            grid.measure(&r, &v)
        );
        // The species in counterflow with zero momentum in every cell (heavy +0.1, light
        // -0.9): no flow of the fluid, so the mass-weighted ratio stays ideal, while the
        // unweighted mean velocity (-0.4) would flag one; a common drift is flagged by both.
        let counter: Vec<DVec2> = v
            .iter()
            .enumerate()
            .map(|(i, &x)| x + DVec2::new(if i % 2 == 0 { 0.1 } else { -0.9 }, 0.0))
            .collect();
        let hc = grid.measure_with_masses(&r, &counter, mass);
        assert!(
            (hc.flow_energy_ratio / hc.flow_energy_ratio_ideal - 1.0).abs() < 0.5,
            "{hc:?}"
        );
        assert!(grid.measure(&r, &counter).flow_energy_ratio > 10.0 * hc.flow_energy_ratio_ideal);
        let sheared: Vec<DVec2> = r
            .iter()
            .zip(&v)
            .map(|(p, &x)| x + DVec2::new((p.y / side - 0.5) * 2.0, 0.0))
            .collect();
        let hs = grid.measure_with_masses(&r, &sheared, mass);
        assert!(
            hs.flow_energy_ratio > 10.0 * hs.flow_energy_ratio_ideal,
            "{hs:?}"
        );
    }

    #[test]
    fn scaled_speeds_have_the_mean_square_d_over_two_and_ignore_the_mean() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let drift = DVec3::new(3.0, -1.0, 0.5);
        let v: Vec<DVec3> = (0..1000)
            .map(|_| DVec3::random_gaussian(&mut rng) * 7.0 + drift)
            .collect();
        let m = VelocityMoments::of(&v);
        let c: Vec<f64> = scaled_speeds(&v, &m).collect();
        let mean_c2 = c.iter().map(|x| x * x).sum::<f64>() / c.len() as f64;
        assert!((mean_c2 - 1.5).abs() < 1e-12, "{mean_c2}");
        // The same velocities scaled by 1e-3: the same c.
        let w: Vec<DVec3> = v.iter().map(|&x| x * 1e-3).collect();
        let mw = VelocityMoments::of(&w);
        for (a, b) in c.iter().zip(scaled_speeds(&w, &mw)) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn msd_counts_only_the_tagged_particles() {
        let start = [DVec2::ZERO; 3];
        let now = [
            DVec2::new(1.0, 0.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(10.0, 0.0),
        ];
        assert_eq!(mean_square_displacement(&now, &start, 2), 2.5);
        assert_eq!(mean_square_displacement(&now, &start, 3), 35.0);
    }
}
