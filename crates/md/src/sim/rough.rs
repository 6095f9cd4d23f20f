//! Rough particles: spins, the rough collision rule's constants, and the rotational
//! observables (docs/kinetic_theory.md §9, docs/physics.md "Rough particles").
//!
//! The spin of particle `id` is stored as the velocity `W = (sigma/2) omega` in engine units
//! (scaled with the velocities at every rescale, `W_engine = S W_real`), by particle id (not
//! by slot: the renumbering never touches it), as three components (disks use `z` only: the
//! in-plane vectors and the formulas embed in 3D). The collision rule (applied in
//! `collision.rs`): with `s = r_ij/|r_ij|` (approach `s.g < 0`) and the tangential contact
//! velocity `g_t = g - (s.g) s + s x (W_i + W_j)`,
//! `v_i -= eta g_t`, `v_j += eta g_t`, `W_i += (eta/kappa) s x g_t`, `W_j += (eta/kappa) s x g_t`,
//! `eta = kappa (1 + beta)/(2 (1 + kappa))`, on top of the smooth normal rule. It conserves
//! linear momentum and the total angular momentum; the energy lost is
//! `(1/4)(1 - alpha^2)(s.g)^2 + (m_t/2)(1 - beta^2) g_t^2`, `m_t = kappa/(2 (1 + kappa))`
//! (`m = 1`). `beta = -1` (`eta = 0`) takes the smooth path: the spins never change and the
//! translational dynamics is the smooth engine's, bit for bit.

#[allow(unused_imports)]
use super::*;

/// The tangential restitution and the moment of inertia of rough particles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roughness {
    /// Tangential restitution `beta` in `[-1, 1]`.
    pub beta: f64,
    /// Reduced moment of inertia `kappa = 4 I/(m sigma^2)`: `(0, 1]` for disks, `(0, 2/3]` for
    /// spheres.
    pub kappa: f64,
}

/// The spins and constants of a rough gas.
#[derive(Clone, Debug)]
pub(super) struct RoughState {
    pub(super) roughness: Roughness,
    /// `eta = kappa (1 + beta)/(2 (1 + kappa))`.
    pub(super) eta: f64,
    /// `eta / kappa`.
    pub(super) eta_over_kappa: f64,
    /// `W = (sigma/2) omega` per particle id, engine units.
    pub(super) spin: Vec<[f64; 3]>,
    /// Engine rotational kinetic energy `(kappa/2) sum W^2` (`m = 1`), tracked per collision.
    pub(super) kinetic: f64,
}

impl RoughState {
    pub(super) fn new(roughness: Roughness, spin: Vec<[f64; 3]>) -> Self {
        let eta = roughness.kappa * (1.0 + roughness.beta) / (2.0 * (1.0 + roughness.kappa));
        let mut s = RoughState {
            roughness,
            eta,
            eta_over_kappa: eta / roughness.kappa,
            spin,
            kinetic: 0.0,
        };
        s.kinetic = s.kinetic_exact();
        s
    }

    pub(super) fn kinetic_exact(&self) -> f64 {
        0.5 * self.roughness.kappa
            * self
                .spin
                .iter()
                .map(|w| w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
                .sum::<f64>()
    }
}

/// `a x b`.
#[inline(always)]
pub(super) fn cross3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A vector of the engine embedded in 3D.
#[inline(always)]
pub(super) fn embed<V: Vector>(v: V) -> [f64; 3] {
    let mut e = [0.0; 3];
    for (k, x) in e.iter_mut().enumerate().take(V::D) {
        *x = v.get(k);
    }
    e
}

/// Rotational degrees of freedom: 1 for disks, 3 for spheres.
#[inline]
pub(super) fn rotational_dof(d: usize) -> usize {
    if d == 2 {
        1
    } else {
        3
    }
}

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    /// Makes the particles rough from now on: spins drawn Maxwellian from `rng` (z only for
    /// disks) and scaled so that `T_rot = start_ratio T_tr` exactly. One species only (a
    /// mixture is refused), once (a rough engine is refused). Errors name the parameter.
    pub fn enable_rotation(
        &mut self,
        roughness: Roughness,
        start_ratio: f64,
        rng: &mut Xoshiro256PlusPlus,
    ) -> Result<(), MdError> {
        if self.mix.is_some() {
            return Err(MdError::invalid(
                "rough",
                "(with species)",
                "rough particles of one species only (not with a mixture yet)",
            ));
        }
        if self.rough.is_some() {
            return Err(MdError::invalid(
                "rough",
                "(already rough)",
                "rotation enabled once per engine",
            ));
        }
        let dim = haff_theory::Dim::new(V::D as u32)
            .map_err(|e| MdError::invalid("dimension", V::D, e.to_string()))?;
        haff_theory::rough::Rough::new(self.alpha, roughness.beta, roughness.kappa, dim).map_err(
            |e| match e {
                haff_theory::rough::RoughError::OutOfRange {
                    name,
                    value,
                    allowed,
                } => MdError::invalid(name, value, allowed),
                other => MdError::invalid("rough", "(its parameters)", other.to_string()),
            },
        )?;
        if !(start_ratio.is_finite() && (0.0..=1e6).contains(&start_ratio)) {
            return Err(MdError::invalid(
                "rough.start_ratio",
                start_ratio,
                "0 <= start_ratio <= 1e6",
            ));
        }
        let n = self.n();
        let mut spin = Vec::with_capacity(n);
        for _ in 0..n {
            // Three Gaussian components; disks keep z only.
            let g = <DVec3 as Vector>::random_gaussian(rng);
            spin.push(if V::D == 2 {
                [0.0, 0.0, g.z]
            } else {
                [g.x, g.y, g.z]
            });
        }
        // T_rot = kappa sum W^2 / (d_r N) = start_ratio T_tr.
        let sum: f64 = spin
            .iter()
            .map(|w| w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            .sum();
        let dof = rotational_dof(V::D) as f64;
        let target = start_ratio * self.engine_temperature() * dof * n as f64 / roughness.kappa;
        let c = if sum > 0.0 {
            (target / sum).sqrt()
        } else {
            0.0
        };
        for w in &mut spin {
            for x in w.iter_mut() {
                *x *= c;
            }
        }
        self.rough = Some(Box::new(RoughState::new(roughness, spin)));
        Ok(())
    }

    /// The roughness, or `None` for smooth particles.
    pub fn roughness(&self) -> Option<Roughness> {
        self.rough.as_ref().map(|r| r.roughness)
    }

    /// Real rotational temperature `T_rot = kappa m <W^2>/d_r` (`I <omega^2>/d_r`), units of
    /// `T(0)`; `None` for smooth particles. O(1).
    pub fn rotational_temperature(&self) -> Option<f64> {
        let r = self.rough.as_ref()?;
        let dof = rotational_dof(V::D) as f64;
        Some(2.0 * r.kinetic / (self.n() as f64 * dof * self.scale * self.scale))
    }

    /// `T_rot/T_tr` (both from the tracked energies); `None` for smooth particles. O(1).
    pub fn rotational_temperature_ratio(&self) -> Option<f64> {
        let r = self.rough.as_ref()?;
        let dof = rotational_dof(V::D) as f64;
        Some((r.kinetic / dof) / (self.kinetic / V::D as f64))
    }

    /// Engine rotational kinetic energy `(kappa/2) sum W^2` (`m = 1`), tracked; `None` for
    /// smooth particles.
    pub fn rotational_kinetic_energy(&self) -> Option<f64> {
        self.rough.as_ref().map(|r| r.kinetic)
    }

    /// Engine spin `W = (sigma/2) omega` of particle `i` (velocity units of the engine);
    /// `None` for smooth particles.
    pub fn spin(&self, i: usize) -> Option<[f64; 3]> {
        self.rough.as_ref().map(|r| r.spin[i])
    }

    /// Real angular velocity `omega = 2 W / sigma` of particle `i` (units `sqrt(T(0)/m)/sigma`;
    /// disks: `[0, 0, omega_z]`); `None` for smooth particles.
    pub fn angular_velocity_real(&self, i: usize) -> Option<[f64; 3]> {
        let r = self.rough.as_ref()?;
        let f = 2.0 / (SIGMA * self.scale);
        Some(r.spin[i].map(|x| x * f))
    }

    /// The rotational cumulants over all particles: the kurtosis of the spins
    /// `d_r N sum W^4/((d_r + 2)(sum W^2)^2) - 1` and the translation-rotation correlation
    /// `N sum v^2 W^2/(sum v^2 sum W^2) - 1` (both 0 for independent Maxwellians;
    /// docs/config.md "Rough particles"); `None` for smooth particles or spins at rest. O(N).
    pub fn rotational_cumulants(&self) -> Option<(f64, f64)> {
        let r = self.rough.as_ref()?;
        let (mut w2, mut w4, mut v2, mut v2w2) = (0.0, 0.0, 0.0, 0.0);
        for (id, w) in r.spin.iter().enumerate() {
            let x = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
            let v = self.velocity(id).length_squared();
            w2 += x;
            w4 += x * x;
            v2 += v;
            v2w2 += v * x;
        }
        if !(w2 > 0.0 && v2 > 0.0) {
            return None;
        }
        let n = self.n() as f64;
        let dof = rotational_dof(V::D) as f64;
        Some((
            dof * n * w4 / ((dof + 2.0) * w2 * w2) - 1.0,
            n * v2w2 / (v2 * w2) - 1.0,
        ))
    }

    /// Total angular momentum about the origin in engine units, `sum r x v + I omega`
    /// (`m = 1`, unwrapped positions; disks: the `z` component in `[2]`); `None` for smooth
    /// particles. A test quantity: conserved by collisions (not by the periodic wrap, which
    /// the unwrapped positions undo).
    pub fn total_angular_momentum(&self) -> Option<[f64; 3]> {
        let r = self.rough.as_ref()?;
        // I omega = (kappa sigma^2/4)(2 W/sigma) = (kappa sigma/2) W.
        let f = 0.5 * r.roughness.kappa * SIGMA;
        let mut l = [0.0; 3];
        for id in 0..self.n() {
            let orbital = cross3(
                &embed(self.unwrapped_position(id)),
                &embed(self.velocity(id)),
            );
            for k in 0..3 {
                l[k] += orbital[k] + f * r.spin[id][k];
            }
        }
        Some(l)
    }
}
