//! Intruders in the gas engine: the pair tables of a gas with two species (the gas, species 0,
//! and the intruders, species 1), in the tracer limit or as a binary mixture.
//!
//! # Pair rates (the Kac/Bird master equation with species)
//! The pair `(i, j)` of species `(a, b)` collides at the rate `C w_ab |g_ij|`, `C = n sigma^(d-1)
//! beta_d` of [`crate::kernel::Units`] (`n` the number density of the particles that make the
//! gas, `sigma` the gas particle's diameter) and `w_ab` the pair weight:
//! - **binary mixture** of `N` particles: `w_ab = K_ab / (N - 1)`, `K_ab = (sigma_ab/sigma)^(d-1)`,
//!   `sigma_ab = (sigma_a + sigma_b)/2` (`K_00 = 1`, `K_01 = ((1 + omega)/2)^(d-1)`,
//!   `K_11 = omega^(d-1)`): a particle of species `a` meets those of `b` at `n_b sigma_ab^(d-1)
//!   beta_d <|g|>` with `n_b = n (N_b - delta_ab)/(N - 1)`, the Boltzmann rate of the mixture of
//!   number fractions `N_b/N` up to `O(1/N)` (as the one-species `1/(N_g - 1)`). `n` is the
//!   density of all particles. Equal species give the one-species engine bit for bit.
//! - **tracer limit** (`N_g` gas particles, `N_0` intruders): `w_00 = 1/(N_g - 1)` (the gas as
//!   without intruders), `w_10 = K_01 / N_g` (an intruder meets the gas at `n sigma_01^(d-1) beta_d
//!   <|g|>` exactly), `w_11 = 0` (intruders never meet); a gas particle's velocity is not changed
//!   by an intruder (share 0 below): the intruders do not act on the gas, as in the
//!   Boltzmann–Lorentz equation (docs/kinetic_theory.md §8).
//!
//! # Majorant (exact, as for one species)
//! `|g_ij| <= |u_i| + |u_j|`, so candidates at the total rate `C w_max (N - 1) S` (`S = sum |u|`,
//! `w_max = max w_ab`) with `i` speed-biased and `j` uniform among the others, accepted with
//! probability `(w_ab / w_max) |g| / (|u_i| + |u_j|) <= 1`, are exactly the collisions.
//!
//! # Collision rule with masses
//! `v_i' = v_i - (1 + alpha_ab) m_b/(m_a + m_b) (s.g) s`, `v_j' = v_j + (1 + alpha_ab) m_a/(m_a +
//! m_b) (s.g) s` (momentum conserved, relative normal velocity times `-alpha_ab`; docs/physics.md
//! "Collision rule with masses"); in the tracer limit the gas particle's share is 0.
//! Restitution: `alpha` for like pairs (gas–gas and, in a mixture, intruder–intruder), `alpha0`
//! for the intruder–gas pair, as `[[md.species]]` (docs/config.md).
//!
//! # Temperature
//! `T` is that of the particles that make the gas (the gas alone in the tracer limit, the
//! mixture's `sum m v^2 / (d N)` in a mixture): the rescale, `ln T`, `tau` (E 36) and the
//! centre of mass are taken over them. Units: `sigma = m = T(0) = 1` of the gas species.

use crate::sim::TaggedSpecies;

/// How intruders couple to the gas engine's gas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coupling {
    /// The tracer limit: `count` intruders over all replicas (split among them like the gas),
    /// colliding with gas particles only and not acting on them.
    Tracer {
        /// Intruders over all replicas, at least one per replica.
        count: usize,
    },
    /// A binary mixture: a number fraction `fraction` of the `n_particles` (each replica:
    /// `round(fraction N_r)`, at least one of each species) are intruders, acting on the gas as
    /// it acts on them.
    Mixture {
        /// `N_0 / N`, in `(0, 1)`.
        fraction: f64,
    },
}

/// Intruders in the gas engine ([`crate::hcs_gas::HcsParams::intruders`]): the tagged
/// particles are the intruders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasIntruders {
    /// Mass, size and intruder–gas restitution.
    pub species: TaggedSpecies,
    /// Tracer limit or binary mixture.
    pub coupling: Coupling,
}

impl GasIntruders {
    /// `(gas particles, intruders)` of a replica of `size` particles (`size` gas particles in
    /// the tracer limit, all particles in a mixture), the intruders of replica `j` of `r`.
    pub(crate) fn split(&self, size: usize, j: usize, r: usize) -> (usize, usize) {
        match self.coupling {
            Coupling::Tracer { count } => {
                let (c, r, j) = (count as u128, r as u128, j as u128);
                (
                    size,
                    (((j + 1) * c).div_ceil(r) - (j * c).div_ceil(r)) as usize,
                )
            }
            Coupling::Mixture { fraction } => {
                let n0 = (fraction * size as f64).round() as usize;
                (size - n0, n0)
            }
        }
    }
}

/// The pair tables of one gas with intruders (module docs). Index 0: gas, 1: intruder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MixTables {
    /// Particles `0..n_gas` are gas particles, the rest intruders.
    pub n_gas: usize,
    /// `w_max (N - 1)`: the candidate rate is `C rate_scale S`.
    pub rate_scale: f64,
    /// `(w_max / w_ab)^2` (acceptance test on squares); `None`: the pair never collides.
    pub accept2: [[Option<f64>; 2]; 2],
    /// `share[a][b] = (1 + alpha_ab) m_b / (m_a + m_b)`: a particle of species `a` colliding
    /// with one of `b` changes velocity by `share (s.g) s` (0: not acted on).
    pub share: [[f64; 2]; 2],
    /// Masses `[1, M]`.
    pub mass: [f64; 2],
    /// Whether a species makes the gas's temperature (module docs).
    pub acting: [bool; 2],
    /// Initial thermal-speed factors `sqrt(T_a/(m_a T(0)))`: 1 for the gas, `sqrt(gamma/M)`
    /// for intruders (the Maxwellian-approximation `T0/T`; they relax to their own state).
    pub thermal: [f64; 2],
}

impl MixTables {
    /// Placeholder tables of a one-species gas (never read: its loop has no pair tables).
    pub(crate) const NONE: MixTables = MixTables {
        n_gas: usize::MAX,
        rate_scale: 1.0,
        accept2: [[Some(1.0); 2]; 2],
        share: [[0.0; 2]; 2],
        mass: [1.0; 2],
        acting: [true; 2],
        thermal: [1.0; 2],
    };

    /// The tables of a gas of `n_gas` gas particles and `n_intruders` intruders in dimension
    /// `dim` with gas restitution `alpha`; `gamma` the initial `T0/T`.
    pub(crate) fn new(
        intruders: &GasIntruders,
        dim: haff_theory::Dim,
        alpha: f64,
        gamma: f64,
        n_gas: usize,
        n_intruders: usize,
    ) -> MixTables {
        let s = &intruders.species;
        let cross = |ratio: f64| match dim {
            haff_theory::Dim::Two => ratio,
            haff_theory::Dim::Three => ratio * ratio,
        };
        let k01 = cross(0.5 * (1.0 + s.size_ratio));
        let (m0, m1) = (1.0, s.mass_ratio);
        let share_of =
            |restitution: f64, own: f64, other: f64| (1.0 + restitution) * other / (own + other);
        let n = (n_gas + n_intruders) as f64;
        let (weights, share, acting) = match intruders.coupling {
            Coupling::Mixture { .. } => (
                [[1.0, k01], [k01, cross(s.size_ratio)]],
                [
                    [share_of(alpha, m0, m0), share_of(s.alpha0, m0, m1)],
                    [share_of(s.alpha0, m1, m0), share_of(alpha, m1, m1)],
                ],
                [true, true],
            ),
            Coupling::Tracer { .. } => (
                [
                    [1.0 / (n_gas as f64 - 1.0), k01 / n_gas as f64],
                    [k01 / n_gas as f64, 0.0],
                ],
                [
                    [share_of(alpha, m0, m0), 0.0],
                    [share_of(s.alpha0, m1, m0), 0.0],
                ],
                [true, false],
            ),
        };
        let w_max = weights.iter().flatten().copied().fold(0.0, f64::max);
        let rate_scale = match intruders.coupling {
            // w_ab = K_ab/(N - 1): the scale is K_max exactly (1 for equal species).
            Coupling::Mixture { .. } => w_max,
            Coupling::Tracer { .. } => w_max * (n - 1.0),
        };
        let accept2 = weights.map(|row| {
            row.map(|w| {
                (w > 0.0).then(|| {
                    let r = w_max / w;
                    r * r
                })
            })
        });
        MixTables {
            n_gas,
            rate_scale,
            accept2,
            share,
            mass: [m0, m1],
            acting,
            thermal: [1.0, (gamma / s.mass_ratio).sqrt()],
        }
    }

    /// The species of particle `i`.
    #[inline]
    pub fn species(&self, i: usize) -> usize {
        usize::from(i >= self.n_gas)
    }
}
