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
//! `eta = kappa (1 + beta)/(2 (1 + kappa))`, on top of the smooth normal rule (one species; a
//! mixture: the impulse `J_t = -m_t (1 + beta_ab) g_t`,
//! `m_t = 1/(1/mu + 1/(kappa_a m_a) + 1/(kappa_b m_b))`, `v_i += J_t/m_i`, `v_j -= J_t/m_j`,
//! `W_x -= s x J_t/(kappa_x m_x)`, each `W` with its particle's own diameter). It conserves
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

/// The roughness of a mixture's species ([`Simulation::enable_rotation_species`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SpeciesRoughness {
    /// Tangential restitution of like pairs, `[-1, 1]`.
    pub beta: f64,
    /// Tangential restitution of unlike pairs (`None`: `beta`).
    pub beta0: Option<f64>,
    /// `kappa` of each species, in species order.
    pub kappa: Vec<f64>,
}

/// The spins and constants of a rough gas (one species: tables of one entry, mass 1).
#[derive(Clone, Debug)]
pub(super) struct RoughState {
    /// `beta` of like pairs and `kappa` of the first species.
    pub(super) roughness: Roughness,
    /// `beta` of unlike pairs (mixtures).
    pub(super) beta0: Option<f64>,
    /// Species count `k` of the tables.
    pub(super) k: usize,
    /// `kappa` per species.
    pub(super) kappas: Vec<f64>,
    /// Mass per species (units of `m`).
    pub(super) masses: Vec<f64>,
    /// `m_t (1 + beta_ab)` per pair (`k x k`), `m_t = 1/(1/mu + 1/(kappa_a m_a) +
    /// 1/(kappa_b m_b))`: the tangential impulse is `-m_t (1 + beta) g_t`.
    pub(super) tangential: Vec<f64>,
    /// `1/(kappa_a m_a)` per species: `W_a' = W_a - s x J / (kappa_a m_a)`.
    pub(super) inv_kappa_mass: Vec<f64>,
    /// Species of each particle id (empty for one species).
    pub(super) species_of_id: Vec<u32>,
    /// `W = (sigma/2) omega` per particle id, engine units.
    pub(super) spin: Vec<[f64; 3]>,
    /// Engine rotational kinetic energy `sum (kappa m/2) W^2`, tracked per collision.
    pub(super) kinetic: f64,
}

impl RoughState {
    /// One species (`masses = [1]`, no `species_of_id`) or a mixture.
    pub(super) fn new(
        roughness: Roughness,
        beta0: Option<f64>,
        kappas: Vec<f64>,
        masses: Vec<f64>,
        species_of_id: Vec<u32>,
        spin: Vec<[f64; 3]>,
    ) -> Self {
        let k = kappas.len();
        let inv_kappa_mass: Vec<f64> = (0..k).map(|a| 1.0 / (kappas[a] * masses[a])).collect();
        let mut tangential = vec![0.0; k * k];
        for a in 0..k {
            for b in 0..k {
                let beta = if a == b {
                    roughness.beta
                } else {
                    beta0.unwrap_or(roughness.beta)
                };
                let mu = masses[a] * masses[b] / (masses[a] + masses[b]);
                let m_t = 1.0 / (1.0 / mu + inv_kappa_mass[a] + inv_kappa_mass[b]);
                tangential[a * k + b] = m_t * (1.0 + beta);
            }
        }
        let mut s = RoughState {
            roughness,
            beta0,
            k,
            kappas,
            masses,
            tangential,
            inv_kappa_mass,
            species_of_id,
            spin,
            kinetic: 0.0,
        };
        s.kinetic = s.kinetic_exact();
        s
    }

    /// Species of particle `id`.
    #[inline]
    pub(super) fn species(&self, id: usize) -> usize {
        self.species_of_id.get(id).map_or(0, |&a| a as usize)
    }

    pub(super) fn kinetic_exact(&self) -> f64 {
        self.spin
            .iter()
            .enumerate()
            .map(|(id, w)| {
                let a = self.species(id);
                0.5 * self.kappas[a] * self.masses[a] * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            })
            .sum()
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
    /// disks) and scaled so that `T_rot = start_ratio T_tr` exactly. One species (a
    /// mixture: [`Simulation::enable_rotation_species`]), once (a rough engine is refused).
    /// Errors name the parameter.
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
                "a mixture: use enable_rotation_species (a kappa per species)",
            ));
        }
        self.enable_rotation_inner(roughness, None, vec![roughness.kappa], start_ratio, rng)
    }

    /// Makes a mixture's particles rough: `beta` for like pairs, `beta0` (or `beta`) for
    /// unlike ones, `kappa` per species; spins Maxwellian at one rotational temperature
    /// `T_rot = start_ratio T_tr` (the mixture's). Refused without a mixture.
    pub fn enable_rotation_species(
        &mut self,
        roughness: &SpeciesRoughness,
        start_ratio: f64,
        rng: &mut Xoshiro256PlusPlus,
    ) -> Result<(), MdError> {
        let Some(t) = self.mix.as_deref() else {
            return Err(MdError::invalid(
                "rough",
                "(one species)",
                "enable_rotation_species needs a mixture; use enable_rotation",
            ));
        };
        if roughness.kappa.len() != t.k {
            return Err(MdError::invalid(
                "rough.kappa",
                format!("{} values", roughness.kappa.len()),
                format!("one per species ({})", t.k),
            ));
        }
        let first = Roughness {
            beta: roughness.beta,
            kappa: roughness.kappa[0],
        };
        self.enable_rotation_inner(
            first,
            roughness.beta0,
            roughness.kappa.clone(),
            start_ratio,
            rng,
        )
    }

    fn enable_rotation_inner(
        &mut self,
        roughness: Roughness,
        beta0: Option<f64>,
        kappas: Vec<f64>,
        start_ratio: f64,
        rng: &mut Xoshiro256PlusPlus,
    ) -> Result<(), MdError> {
        if self.rough.is_some() {
            return Err(MdError::invalid(
                "rough",
                "(already rough)",
                "rotation enabled once per engine",
            ));
        }
        let dim = haff_theory::Dim::new(V::D as u32)
            .map_err(|e| MdError::invalid("dimension", V::D, e.to_string()))?;
        for (beta, kappa) in kappas
            .iter()
            .map(|&k| (roughness.beta, k))
            .chain(beta0.map(|b| (b, roughness.kappa)))
        {
            haff_theory::rough::Rough::new(self.alpha, beta, kappa, dim).map_err(|e| match e {
                haff_theory::rough::RoughError::OutOfRange {
                    name,
                    value,
                    allowed,
                } => MdError::invalid(name, value, allowed),
                other => MdError::invalid("rough", "(its parameters)", other.to_string()),
            })?;
        }
        if !(start_ratio.is_finite() && (0.0..=1e6).contains(&start_ratio)) {
            return Err(MdError::invalid(
                "rough.start_ratio",
                start_ratio,
                "0 <= start_ratio <= 1e6",
            ));
        }
        let n = self.n();
        let (masses, species_of_id) = match self.mix.as_deref() {
            None => (vec![1.0], Vec::new()),
            Some(t) => (
                t.mass.clone(),
                (0..n).map(|id| self.species(id) as u32).collect(),
            ),
        };
        let mut spin = Vec::with_capacity(n);
        for id in 0..n {
            // Three Gaussian components (disks keep z), at one temperature for every species:
            // variance 1/(kappa_a m_a) before the common scale below.
            let a = species_of_id.get(id).map_or(0, |&a| a as usize);
            let sd = 1.0 / (kappas[a] * masses[a]).sqrt();
            let g = <DVec3 as Vector>::random_gaussian(rng) * sd;
            spin.push(if V::D == 2 {
                [0.0, 0.0, g.z]
            } else {
                [g.x, g.y, g.z]
            });
        }
        let mut state = RoughState::new(roughness, beta0, kappas, masses, species_of_id, spin);
        // T_rot = 2 K_rot / (d_r N) = start_ratio T_tr.
        let dof = rotational_dof(V::D) as f64;
        let target = 0.5 * start_ratio * self.engine_temperature() * dof * n as f64;
        let c = if state.kinetic > 0.0 {
            (target / state.kinetic).sqrt()
        } else {
            0.0
        };
        for w in &mut state.spin {
            for x in w.iter_mut() {
                *x *= c;
            }
        }
        state.kinetic = state.kinetic_exact();
        self.rough = Some(Box::new(state));
        Ok(())
    }

    /// The rough collision of the slots `i`, `j` (module docs; docs/kinetic_theory.md §9.1
    /// with masses): the smooth rule's normal changes `-r f_i`, `+r f_j` plus the tangential
    /// impulse `J_t = -m_t (1 + beta) g_t`: `v_i += J_t/m_i`, `v_j -= J_t/m_j`,
    /// `W_x -= s x J_t/(kappa_x m_x)`; the energies tracked. Returns the energy lost. A pair
    /// without a tangential impulse (`beta = -1`) takes the smooth rule exactly
    /// (`smooth_loss`, its loss).
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    pub(super) fn collide_rough(
        &mut self,
        i: u32,
        j: u32,
        r: V,
        r2: f64,
        b: f64,
        (vi, vj): (V, V),
        (f_i, f_j): (f64, f64),
        smooth_loss: f64,
    ) -> f64 {
        let (a, c) = (
            self.hot[i as usize].species as usize,
            self.hot[j as usize].species as usize,
        );
        let (id_i, id_j) = (
            self.id_of_slot[i as usize] as usize,
            self.id_of_slot[j as usize] as usize,
        );
        let t = self
            .rough
            .as_deref()
            .map_or(0.0, |rs| rs.tangential[a * rs.k + c]);
        let Some(rs) = self.rough.as_deref_mut().filter(|_| t > 0.0) else {
            self.hot[i as usize].vel = vi - r * f_i;
            self.hot[j as usize].vel = vj + r * f_j;
            self.kinetic -= smooth_loss;
            return smooth_loss;
        };
        let g = vi - vj;
        let inv = 1.0 / r2.sqrt();
        let s3 = embed(r * inv);
        let (wi, wj) = (rs.spin[id_i], rs.spin[id_j]);
        let sum = [wi[0] + wj[0], wi[1] + wj[1], wi[2] + wj[2]];
        let sw = cross3(&s3, &sum);
        let gn = b * inv;
        let mut gt = V::zero();
        for k in 0..V::D {
            gt.set(k, g.get(k) - gn * s3[k] + sw[k]);
        }
        let (m_i, m_j) = (rs.masses[a], rs.masses[c]);
        let vi_new = vi - r * f_i - gt * (t / m_i);
        let vj_new = vj + r * f_j + gt * (t / m_j);
        let dw = cross3(&s3, &embed(gt));
        let mut delta_rot = 0.0;
        for (id, w, x) in [(id_i, wi, a), (id_j, wj, c)] {
            let f = t * rs.inv_kappa_mass[x];
            let mut y = w;
            for k in 0..3 {
                y[k] += f * dw[k];
            }
            delta_rot += 0.5
                * rs.kappas[x]
                * rs.masses[x]
                * ((y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
                    - (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]));
            rs.spin[id] = y;
        }
        let delta_tr = 0.5
            * (m_i * (vi_new.length_squared() - vi.length_squared())
                + m_j * (vj_new.length_squared() - vj.length_squared()));
        rs.kinetic += delta_rot;
        self.hot[i as usize].vel = vi_new;
        self.hot[j as usize].vel = vj_new;
        self.kinetic += delta_tr;
        -(delta_tr + delta_rot)
    }

    /// The roughness (like pairs' `beta`, the first species' `kappa`), or `None` for smooth
    /// particles.
    pub fn roughness(&self) -> Option<Roughness> {
        self.rough.as_ref().map(|r| r.roughness)
    }

    /// The roughness per species (`None` for smooth particles; one species: its `kappa`, no
    /// `beta0`).
    pub fn species_roughness(&self) -> Option<SpeciesRoughness> {
        self.rough.as_ref().map(|r| SpeciesRoughness {
            beta: r.roughness.beta,
            beta0: r.beta0,
            kappa: r.kappas.clone(),
        })
    }

    /// Real rotational temperature `T_rot = kappa m <W^2>/d_r` (`I <omega^2>/d_r`), units of
    /// `T(0)`; `None` for smooth particles. O(1).
    pub fn rotational_temperature(&self) -> Option<f64> {
        let r = self.rough.as_ref()?;
        let dof = rotational_dof(V::D) as f64;
        Some(2.0 * r.kinetic / (self.n() as f64 * dof * self.scale * self.scale))
    }

    /// Real rotational temperature of each species, `kappa_a m_a <W^2>_a / d_r` (units of
    /// `T(0)`); `None` for smooth particles. O(N).
    pub fn species_rotational_temperatures(&self) -> Option<Vec<f64>> {
        let r = self.rough.as_ref()?;
        let mut sum = vec![0.0; r.k];
        let mut count = vec![0usize; r.k];
        for (id, w) in r.spin.iter().enumerate() {
            let a = r.species(id);
            sum[a] += r.kappas[a] * r.masses[a] * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
            count[a] += 1;
        }
        let dof = rotational_dof(V::D) as f64;
        let s2 = self.scale * self.scale;
        Some(
            (0..r.k)
                .map(|a| sum[a] / (count[a].max(1) as f64 * dof * s2))
                .collect(),
        )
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
        let f = 2.0 / (self.diameter(i) * self.scale);
        Some(r.spin[i].map(|x| x * f))
    }

    /// The rotational cumulants over all particles: the kurtosis of the spins
    /// `d_r N sum W^4/((d_r + 2)(sum W^2)^2) - 1` and the translation-rotation correlation
    /// `N sum v^2 W^2/(sum v^2 sum W^2) - 1` (both 0 for independent Maxwellians;
    /// docs/config.md "Rough particles"); `None` for smooth particles or spins at rest. O(N).
    pub fn rotational_cumulants(&self) -> Option<(f64, f64)> {
        let r = self.rough.as_ref()?;
        let (mut w2, mut w4, mut v2, mut v2w2) = (0.0, 0.0, 0.0, 0.0);
        let mut count = 0usize;
        // A mixture: the first species (the gas), whose particles share one scale.
        for (id, w) in r.spin.iter().enumerate() {
            if r.species(id) != 0 {
                continue;
            }
            count += 1;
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
        let n = count as f64;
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
        // I omega = (kappa m sigma^2/4)(2 W/sigma) = (kappa m sigma/2) W.
        let mut l = [0.0; 3];
        for id in 0..self.n() {
            let a = r.species(id);
            let m = r.masses[a];
            let f = 0.5 * r.kappas[a] * m * self.diameter(id);
            let orbital = cross3(
                &embed(self.unwrapped_position(id)),
                &embed(self.velocity(id) * m),
            );
            for k in 0..3 {
                l[k] += orbital[k] + f * r.spin[id][k];
            }
        }
        Some(l)
    }
}
