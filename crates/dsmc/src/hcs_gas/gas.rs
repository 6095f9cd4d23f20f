//! One gas of the HCS engine: `N_g` particles colliding with each other by the homogeneous
//! Kac/Bird master equation in scaled variables (algorithm and exactness: the parent module's
//! documentation).

use rand::RngCore;

use haff_numerics::speed_histogram::SpeedHistogram;

use super::mixture::MixTables;
use super::SpeedHistogramParams;
use crate::kernel::impact;
use crate::rng::{open01, BlockRng, Variates};

pub(crate) use crate::engine::RecordKind;

/// Read-only data shared by every gas of a run.
pub(crate) struct Shared<'a> {
    /// `(1 + alpha)/2`.
    pub half_one_plus_alpha: f64,
    /// `C = n sigma^(d-1) beta_d` (1/length): the pair rate is `C |g| / (N_g - 1)`.
    pub rate_per_speed: f64,
    /// `nu0(T)/2 / sqrt(T/m)` (E 35): `d tau / ds = half_nu0_unit sqrt(T_u/m)`.
    pub half_nu0_unit: f64,
    /// Mass `m` (1).
    pub mass: f64,
    /// Target scaled temperature `T(0)` after each rescale (1).
    pub temperature0: f64,
    /// Rescale when the scaled temperature fell below `(1 - drop) T(0)`.
    pub rescale_drop: f64,
    /// Rescale at the latest after this many binary collisions (round-off clean-up; matters
    /// only at `alpha = 1`, where the temperature never falls).
    pub rescale_every: u64,
    /// What to record.
    pub record: RecordKind,
    /// Sampling times in `tau`, increasing.
    pub taus: &'a [f64],
    /// The speed histogram, if asked for; samples with `tau >= from_tau` (less a round-off
    /// margin) enter it.
    pub histogram: Option<SpeedHistogramParams>,
    /// Normal and exponential sampler tables.
    pub variates: &'a Variates,
}

/// One particle (the speed is kept apart, in a dense array, for the speed-biased choice).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Particle<const D: usize> {
    /// Scaled velocity `u = v / lambda`.
    pub u: [f64; D],
    /// Position (unwrapped, sigma) at scaled time `s`.
    pub x: [f64; D],
    /// Scaled time of the last position update.
    pub s: f64,
    /// Collisions suffered.
    pub collisions: u64,
}

/// The sums of one gas at one sampling time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct GasRecord {
    /// `sum |l|^2` (MSD) or `sum sin(q x)` (sine).
    pub primary: f64,
    /// `sum cos(q x)` (sine).
    pub secondary: f64,
    /// `sum u^2`, `sum u^4`, `sum u^6` (scaled velocities).
    pub u2: f64,
    /// `sum u^4`.
    pub u4: f64,
    /// `sum u^6`.
    pub u6: f64,
    /// `sum collisions` over the particles (= 2 x binary collisions).
    pub collisions: f64,
    /// `sum collisions^2`.
    pub collisions_sq: f64,
    /// `ln(T/T(0))` of the gas (real units), exact.
    pub ln_temperature: f64,
    /// Real time, `sigma sqrt(m/T(0))`.
    pub time: f64,
    /// `|sum u| / (N_g sqrt(T_u/m))`: the centre-of-mass speed in thermal units.
    pub com_speed: f64,
    /// `sum u^2` over the tagged particles (scaled; with intruders, over them; else `u2`).
    pub tagged_u2: f64,
}

#[inline]
fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        s += a[k] * b[k];
    }
    s
}

/// A uniform index in `0..n` (Lemire's multiply-shift; bias below `n / 2^64`).
#[inline]
fn uniform_index(rng: &mut BlockRng, n: usize) -> usize {
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

/// One gas.
pub(crate) struct Gas<const D: usize> {
    particles: Vec<Particle<D>>,
    /// `|u_i|`.
    speed: Vec<f64>,
    rng: BlockRng,
    /// Scaled time.
    s: f64,
    /// Reduced time (E 36).
    tau: f64,
    /// Real time.
    time: f64,
    /// `ln lambda`, `v = lambda u`.
    ln_lambda: f64,
    /// `1/lambda`: `dt = ds / lambda`.
    inv_lambda: f64,
    sum_u2: f64,
    sum_speed: f64,
    /// A bound `>= max |u_i|`.
    max_speed: f64,
    /// `d tau / d s`.
    tau_rate: f64,
    binary: u64,
    candidates: u64,
    rescales: u64,
    since_rescale: u64,
    /// The gas's speed histogram (`[output.speed_histogram]`), if asked for.
    pub histogram: Option<SpeedHistogram>,
    /// Records of the current pass.
    pub records: Vec<GasRecord>,
    /// Layer counts of the current pass (sine), index `k * layers + layer`.
    pub profile: Vec<f64>,
    /// Intruders (species 1 from index `n_gas` on), or none: one species, every particle
    /// tagged.
    mix: Option<MixTables>,
    /// Particles that make the gas's temperature (`n_gas` in the tracer limit, else all).
    n_acting: usize,
}

impl<const D: usize> Gas<D> {
    /// A gas of `n` particles: Maxwellian velocities at `T(0)`, centre-of-mass velocity removed
    /// and the temperature set to `T(0)` exactly; positions at the origin (MSD) or with the
    /// density `1 + eps sin(q x)` on `[0, L)` (sine, by rejection).
    ///
    /// With intruders (`mix`), `n` counts gas particles and intruders, the intruders last and
    /// at their own thermal speed ([`MixTables::thermal`]); the random numbers are drawn in the
    /// same order, so equal species start as one species does, bit for bit.
    pub fn new(
        sh: &Shared,
        n: usize,
        mut rng: BlockRng,
        sine_amplitude: f64,
        mix: Option<MixTables>,
    ) -> Result<Self, std::collections::TryReserveError> {
        let normal = &sh.variates.normal;
        let gas_thermal = (sh.temperature0 / sh.mass).sqrt();
        let mut particles = Vec::new();
        particles.try_reserve_exact(n)?;
        let mut speed = Vec::new();
        speed.try_reserve_exact(n)?;
        for i in 0..n {
            let thermal = match &mix {
                Some(m) => gas_thermal * m.thermal[m.species(i)],
                None => gas_thermal,
            };
            let u: [f64; D] = std::array::from_fn(|_| thermal * normal.sample(&mut rng));
            let mut x = [0.0; D];
            if let RecordKind::Sine { q, length, .. } = sh.record {
                x[0] = loop {
                    let x0 = length * open01(&mut rng);
                    if open01(&mut rng) * (1.0 + sine_amplitude)
                        < 1.0 + sine_amplitude * (q * x0).sin()
                    {
                        break x0;
                    }
                };
            }
            particles.push(Particle {
                u,
                x,
                s: 0.0,
                collisions: 0,
            });
            speed.push(0.0);
        }
        let mut gas = Gas {
            particles,
            speed,
            rng,
            s: 0.0,
            tau: 0.0,
            time: 0.0,
            ln_lambda: 0.0,
            inv_lambda: 1.0,
            sum_u2: 0.0,
            sum_speed: 0.0,
            max_speed: 0.0,
            tau_rate: 0.0,
            binary: 0,
            candidates: 0,
            rescales: 0,
            since_rescale: 0,
            histogram: sh.histogram.map(|h| SpeedHistogram::new(h.bins, h.c_max)),
            records: Vec::new(),
            profile: Vec::new(),
            n_acting: match &mix {
                Some(m) if !m.acting[1] => m.n_gas,
                _ => n,
            },
            mix,
        };
        gas.rescale(sh);
        // The initial rescale is the choice of units, not a rescale of the dynamics.
        gas.ln_lambda = 0.0;
        gas.inv_lambda = 1.0;
        gas.rescales = 0;
        Ok(gas)
    }

    /// Binary collisions so far.
    pub fn binary_collisions(&self) -> u64 {
        self.binary
    }

    /// Candidate pairs tested so far.
    pub fn candidates(&self) -> u64 {
        self.candidates
    }

    /// Rescales so far.
    pub fn rescales(&self) -> u64 {
        self.rescales
    }

    /// Particles that make the gas's temperature (all of them without intruders): fixed at
    /// the start, kept so that the per-collision temperature costs no branch.
    #[inline]
    fn n_acting(&self) -> usize {
        self.n_acting
    }

    /// Weight of particle `i` in the gas's temperature and centre of mass: its mass over the
    /// gas particle's if it makes the gas, else 0 (1 for every particle of one species).
    #[inline]
    fn weight(&self, i: usize) -> f64 {
        match &self.mix {
            Some(m) => {
                let a = m.species(i);
                if m.acting[a] {
                    m.mass[a]
                } else {
                    0.0
                }
            }
            None => 1.0,
        }
    }

    /// Scaled kinetic temperature `sum m u^2 / (d N)` of the particles that make the gas
    /// (`sum_u2` holds `sum (m_a/m) u^2` over them).
    #[inline]
    fn scaled_temperature(&self, sh: &Shared) -> f64 {
        sh.mass * self.sum_u2 / (D as f64 * self.n_acting() as f64)
    }

    /// Brings every position to the current scaled time, removes the centre-of-mass velocity
    /// of the particles that make the gas (from every particle: a Galilean shift) and
    /// multiplies all velocities by `c = sqrt(T(0)/T_u)`: time runs `c` times faster in the
    /// scaled variables (`lambda -> lambda / c`), nothing else changes (module docs). The sums
    /// and the speed bound are recomputed from scratch. With unit weights the arithmetic is
    /// that of one species, bit for bit.
    fn rescale(&mut self, sh: &Shared) {
        let mut mean = [0.0; D];
        let mut total_weight = 0.0;
        for i in 0..self.particles.len() {
            let w = self.weight(i);
            let p = &mut self.particles[i];
            let dt = self.s - p.s;
            for ((x, u), m) in p.x.iter_mut().zip(&p.u).zip(mean.iter_mut()) {
                *x += u * dt * crate::DISPLACEMENT_SCALE;
                *m += w * u;
            }
            p.s = self.s;
            total_weight += w;
        }
        for m in &mut mean {
            *m /= total_weight;
        }
        let mut sum_u2 = 0.0;
        for i in 0..self.particles.len() {
            let w = self.weight(i);
            let p = &mut self.particles[i];
            for (u, m) in p.u.iter_mut().zip(&mean) {
                *u -= m;
            }
            sum_u2 += w * dot(&p.u, &p.u);
        }
        let t_u = sh.mass * sum_u2 / (D as f64 * self.n_acting() as f64);
        let c = (sh.temperature0 / t_u).sqrt();
        let (mut sum_u2, mut sum_speed, mut max_speed) = (0.0, 0.0, 0.0f64);
        for i in 0..self.particles.len() {
            let w = self.weight(i);
            let (p, sp) = (&mut self.particles[i], &mut self.speed[i]);
            for k in 0..D {
                p.u[k] *= c;
            }
            let u2 = dot(&p.u, &p.u);
            sum_u2 += w * u2;
            *sp = u2.sqrt();
            sum_speed += *sp;
            max_speed = max_speed.max(*sp);
        }
        self.sum_u2 = sum_u2;
        self.sum_speed = sum_speed;
        self.max_speed = max_speed;
        self.ln_lambda -= c.ln();
        self.inv_lambda = (-self.ln_lambda).exp();
        self.tau_rate = sh.half_nu0_unit * (self.scaled_temperature(sh) / sh.mass).sqrt();
        self.rescales += 1;
        self.since_rescale = 0;
    }

    /// Advances the gas through the sampling times `sh.taus[s0..s1]`, recording each.
    pub fn advance(&mut self, sh: &Shared, s0: usize, s1: usize) {
        // One species keeps its own instance of the loop (no pair tables on its hot path).
        match self.mix {
            Some(m) => self.advance_with::<true>(sh, &m, s0, s1),
            None => self.advance_with::<false>(sh, &MixTables::NONE, s0, s1),
        }
    }

    fn advance_with<const MIX: bool>(
        &mut self,
        sh: &Shared,
        mix: &MixTables,
        s0: usize,
        s1: usize,
    ) {
        let layers = match sh.record {
            RecordKind::Sine { layers, .. } => layers,
            RecordKind::Msd { .. } => 0,
        };
        self.records.clear();
        self.records.resize(s1 - s0, GasRecord::default());
        self.profile.clear();
        self.profile.resize((s1 - s0) * layers, 0.0);
        let n = self.particles.len();
        let rate_per_speed = if MIX {
            sh.rate_per_speed * mix.rate_scale
        } else {
            sh.rate_per_speed
        };
        let mut k = s0;
        loop {
            // Candidates form a Poisson stream of rate C sum_i |u_i| in scaled time (module
            // docs; times the pair tables' scale with intruders); the state is constant until
            // the next one.
            let ds = sh.variates.exp.sample(&mut self.rng) / (rate_per_speed * self.sum_speed);
            let tau_next = self.tau + self.tau_rate * ds;
            while k < s1 && sh.taus[k] <= tau_next {
                let target = sh.taus[k];
                let ds_k = (target - self.tau) / self.tau_rate;
                self.record(
                    sh,
                    k - s0,
                    self.s + ds_k,
                    self.time + ds_k * self.inv_lambda,
                    k,
                );
                k += 1;
            }
            if k == s1 {
                // Stop at the last sample of the pass; the pending candidate is dropped
                // (memorylessness: the next pass draws afresh from here).
                let target = sh.taus[s1 - 1];
                let ds_k = (target - self.tau) / self.tau_rate;
                self.s += ds_k;
                self.time += ds_k * self.inv_lambda;
                self.tau = target;
                return;
            }
            self.s += ds;
            self.time += ds * self.inv_lambda;
            self.tau = tau_next;
            self.candidates += 1;
            // i with probability |u_i| / sum |u|: uniform, accepted with |u_i| / max.
            let i = loop {
                let i = uniform_index(&mut self.rng, n);
                if open01(&mut self.rng) * self.max_speed < self.speed[i] {
                    break i;
                }
            };
            let j = {
                let r = uniform_index(&mut self.rng, n - 1);
                if r >= i {
                    r + 1
                } else {
                    r
                }
            };
            let (ui, uj) = (self.particles[i].u, self.particles[j].u);
            let mut g = ui;
            for c in 0..D {
                g[c] -= uj[c];
            }
            let g2 = dot(&g, &g);
            let bound = open01(&mut self.rng) * (self.speed[i] + self.speed[j]);
            if MIX {
                // Accepted with (w_ab/w_max) |g|/(|u_i| + |u_j|) (mixture module docs).
                let Some(scale2) = mix.accept2[mix.species(i)][mix.species(j)] else {
                    continue;
                };
                if bound * bound * scale2 >= g2 {
                    continue;
                }
            } else if bound * bound >= g2 {
                continue;
            }
            self.collide::<MIX>(sh, mix, i, j, &g, g2);
        }
    }

    /// The collision of `i` and `j` (relative velocity `g`, `|g|^2 = g2`) at the current scaled
    /// time: positions brought up to date, `u_i' = u_i - (1+alpha)/2 (s.g) s`,
    /// `u_j' = u_j + (1+alpha)/2 (s.g) s` with `s` from the hard-particle kernel
    /// ([`impact`]; with intruders the shares of [`MixTables::share`]); sums, speed bound and
    /// `d tau/ds` updated; rescale if due. A particle not acted on (a gas particle meeting an
    /// intruder in the tracer limit) keeps its velocity and its collision count.
    #[inline]
    fn collide<const MIX: bool>(
        &mut self,
        sh: &Shared,
        mix: &MixTables,
        i: usize,
        j: usize,
        g: &[f64; D],
        g2: f64,
    ) {
        let w = impact(g, g2.sqrt(), &mut self.rng);
        let s = self.s;
        let (h_i, h_j, weight) = if MIX {
            let (a, b) = (mix.species(i), mix.species(j));
            let weight = |x: usize| if mix.acting[x] { mix.mass[x] } else { 0.0 };
            (-mix.share[a][b], mix.share[b][a], [weight(a), weight(b)])
        } else {
            let h = sh.half_one_plus_alpha;
            (-h, h, [1.0, 1.0])
        };
        let mut delta_u2 = 0.0;
        let mut delta_speed = 0.0;
        for (k, (idx, h)) in [(i, h_i), (j, h_j)].into_iter().enumerate() {
            if MIX && h == 0.0 {
                continue;
            }
            let p = &mut self.particles[idx];
            let dt = s - p.s;
            for ((x, u), wc) in p.x.iter_mut().zip(p.u.iter_mut()).zip(&w) {
                *x += *u * dt * crate::DISPLACEMENT_SCALE;
                *u += h * wc;
            }
            p.s = s;
            p.collisions += 1;
            let u2 = dot(&p.u, &p.u);
            let sp = u2.sqrt();
            let old = self.speed[idx];
            if MIX {
                delta_u2 += weight[k] * (u2 - old * old);
            } else {
                delta_u2 += u2 - old * old;
            }
            delta_speed += sp - old;
            self.speed[idx] = sp;
            if sp > self.max_speed {
                self.max_speed = sp;
            }
        }
        self.sum_u2 += delta_u2;
        self.sum_speed += delta_speed;
        self.binary += 1;
        self.since_rescale += 1;
        let t_u = self.scaled_temperature(sh);
        if t_u < (1.0 - sh.rescale_drop) * sh.temperature0 || self.since_rescale >= sh.rescale_every
        {
            self.rescale(sh);
        } else {
            self.tau_rate = sh.half_nu0_unit * (t_u / sh.mass).sqrt();
        }
    }

    /// Records the gas at scaled time `s` (real time `time`), sample `k` of the pass (global
    /// index `global`). With intruders, `u2`, `u4`, `u6` are the gas species' sums (its shape)
    /// and `primary`, `secondary`, the collisions and `tagged_u2` the intruders'.
    fn record(&mut self, sh: &Shared, k: usize, s: f64, time: f64, global: usize) {
        let n_acting = self.n_acting() as f64;
        let histogram = match sh.histogram {
            Some(h) if sh.taus[global] >= h.from_tau - 1e-9 * h.from_tau.max(1.0) => {
                self.histogram.as_mut()
            }
            _ => None,
        };
        let mut r = GasRecord::default();
        let mut com = [0.0; D];
        let mut acting_u2 = 0.0;
        for (idx, (p, &sp)) in self.particles.iter().zip(&self.speed).enumerate() {
            let (tagged, gas_species, weight) = match &self.mix {
                Some(m) => {
                    let a = m.species(idx);
                    (a == 1, a == 0, if m.acting[a] { m.mass[a] } else { 0.0 })
                }
                None => (true, true, 1.0),
            };
            let dt = s - p.s;
            let mut pos = p.x;
            for c in 0..D {
                pos[c] += p.u[c] * dt * crate::DISPLACEMENT_SCALE;
                com[c] += weight * p.u[c];
            }
            let u2 = sp * sp;
            acting_u2 += weight * u2;
            if gas_species {
                r.u2 += u2;
                let u4 = u2 * u2;
                r.u4 += u4;
                r.u6 += u4 * u2;
            }
            if !tagged {
                continue;
            }
            r.tagged_u2 += u2;
            let nc = p.collisions as f64;
            r.collisions += nc;
            r.collisions_sq += nc * nc;
            match sh.record {
                RecordKind::Msd { length_factor_sq } => {
                    r.primary += length_factor_sq * dot(&pos, &pos);
                }
                RecordKind::Sine {
                    q,
                    length,
                    layers,
                    inv_width,
                } => {
                    let (sn, cs) = (q * pos[0]).sin_cos();
                    r.primary += sn;
                    r.secondary += cs;
                    let layer = ((pos[0].rem_euclid(length) * inv_width) as usize).min(layers - 1);
                    self.profile[k * layers + layer] += 1.0;
                }
            }
        }
        if let Some(h) = histogram {
            // A second pass over the dense speeds, only on the samples that count (one
            // species only: the config refuses a histogram with intruders).
            // c = |u| / sqrt(2 T_u/m), T_u = m sum u^2 / (d N).
            let inv_v0 = (D as f64 * n_acting / (2.0 * self.sum_u2)).sqrt();
            h.add_sample(self.speed.iter().map(|&sp| sp * inv_v0));
        }
        let t_u = sh.mass * acting_u2 / (D as f64 * n_acting);
        r.ln_temperature = t_u.ln() + 2.0 * self.ln_lambda;
        r.time = time;
        let total_weight = match &self.mix {
            Some(m) => {
                m.mass[0] * m.n_gas as f64
                    + if m.acting[1] {
                        m.mass[1] * (self.particles.len() - m.n_gas) as f64
                    } else {
                        0.0
                    }
            }
            None => n_acting,
        };
        r.com_speed = dot(&com, &com).sqrt() / (total_weight * (t_u / sh.mass).sqrt());
        self.records[k] = r;
    }
}
