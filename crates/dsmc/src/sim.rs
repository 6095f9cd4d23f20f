//! A DSMC run for one restitution coefficient: parameters, the run loop, its samples and the
//! fitted `D*`.
//!
//! The particles are split into fixed blocks of [`BLOCK_SIZE`] with their own random streams
//! (seeded from `(seed, stream, block index)`, [`crate::rng::block_rng`]); blocks are advanced
//! in parallel with rayon and their sums are combined in block order, so every number is
//! bit-identical for any thread count. Replicas (for the standard error) are `R` contiguous,
//! near-equal ranges of particles, independent of the blocks.

use haff_theory::{reduced_wave_number, Dim, HaffCooling};
use rayon::prelude::*;

use crate::bath::{Bath, BathKind};
use crate::engine::{Accumulators, Block, RecordKind, SchemeKind, Shared};
use crate::error::DsmcError;
use crate::fit::{d_star_from_msd, d_star_from_sine, fit_window, mean_and_std_error, Estimate};
use crate::kernel::Units;
use crate::rng::{block_rng, Variates};

/// Particles per block: the unit of parallel work and of random streams. Fixed, so that results
/// do not depend on the thread count.
pub const BLOCK_SIZE: usize = 1024;

/// Sampling times handled per pass over the particles (the particle state is loaded once per
/// pass; the samples of a pass are handed out together at its end).
pub const PASS_SAMPLES: usize = 16;

/// An upper estimate of the peak heap memory (bytes) of one run ([`Simulation::new`] then
/// [`Simulation::run`]) of `n_particles` tagged particles in dimension `dim` with `replicas`
/// replicas, `samples` sampling times and `layers` profile layers (0 for the MSD method): the
/// particles, every block's per-pass sums ([`PASS_SAMPLES`] samples of `2 R + 2 + layers`
/// numbers), the per-replica and overall series kept for the fit, and the sampling times.
/// For resource checks before a run.
pub fn estimated_peak_bytes(
    dim: Dim,
    n_particles: usize,
    replicas: usize,
    samples: usize,
    layers: usize,
) -> u64 {
    let particle = match dim {
        Dim::Two => std::mem::size_of::<crate::engine::Particle<2>>(),
        Dim::Three => std::mem::size_of::<crate::engine::Particle<3>>(),
    } as u64;
    let f64_bytes = std::mem::size_of::<f64>() as u64;
    let (n, r, s, l) = (
        n_particles as u64,
        replicas as u64,
        samples as u64,
        layers as u64,
    );
    let blocks = n.div_ceil(BLOCK_SIZE as u64);
    let per_pass = PASS_SAMPLES as u64 * (2 * r + 2 + l) * f64_bytes;
    n * particle + blocks * (per_pass + 64) + (r + 3) * s * f64_bytes + 2 * per_pass
}

/// The sine-perturbation geometry (E 43).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineGeometry {
    /// Box length along x, in mean free paths `lambda` (the paper: 50).
    pub length_mfp: f64,
    /// Layers of the written density profile (the paper: 100).
    pub layers: usize,
    /// Relative amplitude `eps` of the initial density `n0 (1 + eps sin(q x))`, in (0, 1].
    pub amplitude: f64,
}

/// Which observable measures `D*`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Mean-square displacement of free tagged particles (E 38); no box.
    Msd,
    /// Decay of a sine perturbation of the tagged density (E 41)-(E 44), periodic in x.
    Sine(SineGeometry),
}

impl Method {
    /// `msd` or `sine`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Msd => "msd",
            Method::Sine(_) => "sine",
        }
    }
}

/// How the particles are advanced (see the `engine` module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scheme {
    /// Event-driven two-stream thinning: exact, no time step (the default).
    Exact,
    /// Thinning with the majorant refreshed every `time_step` initial mean free times
    /// `lambda / sqrt(2 T(0)/m)`: also exact, slower; for checks.
    Stepped {
        /// Step in units of the initial mean free time.
        time_step: f64,
    },
}

impl Scheme {
    /// `exact` or `stepped`.
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::Exact => "exact",
            Scheme::Stepped { .. } => "stepped",
        }
    }
}

/// Everything one run needs. Units: `sigma = m = T(0) = 1`, `lambda = sigma` ([`Units`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// Dimension.
    pub dim: Dim,
    /// Restitution coefficient in (0, 1].
    pub alpha: f64,
    /// Bath shape.
    pub bath: BathKind,
    /// Measurement method.
    pub method: Method,
    /// Advance scheme.
    pub scheme: Scheme,
    /// Number of tagged particles.
    pub n_particles: usize,
    /// Independent replicas for the standard error, `1 <= R <= N`.
    pub replicas: usize,
    /// Sampling times in time units `sigma sqrt(m/T(0))`, strictly increasing, `>= 0`; the run
    /// ends at the last one.
    pub sample_times: Vec<f64>,
    /// Start of the fit window in `tau`.
    pub fit_from_tau: f64,
    /// Master seed.
    pub seed: u64,
    /// Stream index (the position of `alpha` in a batch), mixed into every block's seed.
    pub stream: u64,
    /// Bath number density (sigma^-d); `None`: the density with `lambda = sigma`
    /// ([`Units::new`]). Reduced results do not depend on it (tested).
    pub number_density: Option<f64>,
}

/// The observables of one sample beyond the scalars of [`Sample`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Observables<'a> {
    /// MSD method.
    Msd {
        /// `<|dl|^2>` over all particles, reduced length (E 36).
        all: f64,
        /// The same per replica.
        replicas: &'a [f64],
    },
    /// Sine method.
    Sine {
        /// `A = (2/N) sum sin(q x_i)`: the perturbation amplitude in units of `n0`.
        amplitude: f64,
        /// The same per replica (`2/N_r` over its particles).
        amplitude_replicas: &'a [f64],
        /// `(2/N) sum cos(q x_i)` (stays ~0: a check of the phase).
        cos: f64,
        /// The same per replica.
        cos_replicas: &'a [f64],
        /// Density per layer relative to the mean (layer `j` covers `[j L/layers, (j+1) L/layers)`).
        profile: &'a [f64],
    },
}

/// One recorded sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<'a> {
    /// Sample index (0-based).
    pub index: usize,
    /// Time, `sigma sqrt(m/T(0))`.
    pub time: f64,
    /// Reduced time `tau` (E 36) under Haff's law.
    pub tau: f64,
    /// Haff temperature of the bath (E 9), units `T(0)`.
    pub temperature_bath: f64,
    /// Kinetic temperature of the tagged particles `m <v^2> / d`, units `T(0)`.
    pub temperature: f64,
    /// Collisions suffered per tagged particle so far: on average `2 tau` (each binary
    /// collision of the gas involves two particles; `tau` counts collisions / N of the gas).
    pub tagged_collisions_per_particle: f64,
    /// Method-specific observables.
    pub observables: Observables<'a>,
}

/// What a finished run returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The fitted `D*`.
    pub d_star: Estimate,
    /// Total collisions suffered by the tagged particles.
    pub collisions: u64,
    /// Reduced time of every sample.
    pub tau: Vec<f64>,
    /// The fitted series of all particles (MSD or sine amplitude), per sample.
    pub series: Vec<f64>,
    /// Samples in the fit window.
    pub fit_points: usize,
}

/// The particle blocks, in the run's dimension.
enum Blocks {
    Two(Vec<Block<2>>),
    Three(Vec<Block<3>>),
}

/// One DSMC run (one `alpha`). Build with [`Simulation::new`], then [`Simulation::run`].
pub struct Simulation {
    params: Params,
    units: Units,
    haff: HaffCooling,
    bath: Bath,
    variates: Variates,
    record: RecordKind,
    scheme: SchemeKind,
    replica_sizes: Vec<usize>,
    blocks: Blocks,
}

fn invalid(name: &'static str, value: impl std::fmt::Display, allowed: &str) -> DsmcError {
    DsmcError::InvalidParameter {
        name,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

impl Simulation {
    /// Validates `params`, builds the bath and places the particles at `t = 0`.
    pub fn new(params: Params) -> Result<Simulation, DsmcError> {
        let p = &params;
        if !(p.alpha > 0.0 && p.alpha <= 1.0) {
            return Err(invalid("alpha", p.alpha, "0 < alpha <= 1"));
        }
        if p.n_particles == 0 {
            return Err(invalid("n_particles", p.n_particles, "an integer >= 1"));
        }
        if p.replicas == 0 || p.replicas > p.n_particles {
            return Err(invalid(
                "replicas",
                p.replicas,
                &format!("1 <= replicas <= n_particles ({})", p.n_particles),
            ));
        }
        if p.sample_times.is_empty() {
            return Err(invalid("sample_times", "[]", "at least one sampling time"));
        }
        if let Some(bad) = p
            .sample_times
            .iter()
            .find(|t| !(t.is_finite() && **t >= 0.0))
        {
            return Err(invalid("sample_times", bad, "finite times >= 0"));
        }
        if p.sample_times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(invalid(
                "sample_times",
                "(not increasing)",
                "strictly increasing times",
            ));
        }
        if !(p.fit_from_tau.is_finite() && p.fit_from_tau >= 0.0) {
            return Err(invalid(
                "fit_from_tau",
                p.fit_from_tau,
                "a finite number >= 0",
            ));
        }
        let units = match p.number_density {
            None => Units::new(p.dim),
            Some(n) if n.is_finite() && n > 0.0 => Units::with_density(p.dim, n),
            Some(n) => return Err(invalid("number_density", n, "a finite number > 0")),
        };
        let haff = units.haff(p.alpha);
        let scheme = match p.scheme {
            Scheme::Exact => SchemeKind::Exact,
            Scheme::Stepped { time_step } => {
                if !(time_step.is_finite() && time_step > 0.0) {
                    return Err(invalid(
                        "time_step",
                        time_step,
                        "a finite number > 0 (initial mean free times)",
                    ));
                }
                SchemeKind::Stepped {
                    step: time_step * units.mean_free_time,
                }
            }
        };
        let record = match p.method {
            Method::Msd => RecordKind::Msd {
                length_factor_sq: units.length_factor * units.length_factor,
            },
            Method::Sine(g) => {
                if !(g.length_mfp.is_finite() && g.length_mfp > 0.0) {
                    return Err(invalid(
                        "sine.length_mfp",
                        g.length_mfp,
                        "a finite number > 0",
                    ));
                }
                if g.layers == 0 {
                    return Err(invalid("sine.layers", g.layers, "an integer >= 1"));
                }
                if !(g.amplitude > 0.0 && g.amplitude <= 1.0) {
                    return Err(invalid("sine.amplitude", g.amplitude, "0 < amplitude <= 1"));
                }
                let length = g.length_mfp * units.mean_free_path;
                RecordKind::Sine {
                    q: 2.0 * std::f64::consts::PI / length,
                    length,
                    layers: g.layers,
                    inv_width: g.layers as f64 / length,
                }
            }
        };
        let bath = Bath::new(p.bath, p.alpha, p.dim);
        let variates = Variates::new();
        let mut replica_sizes = vec![0usize; p.replicas];
        for (r, size) in replica_sizes.iter_mut().enumerate() {
            // Particles i with floor(i R / N) = r: i in [ceil(r N / R), ceil((r+1) N / R)).
            let lo = (r * p.n_particles).div_ceil(p.replicas);
            let hi = ((r + 1) * p.n_particles).div_ceil(p.replicas);
            *size = hi - lo;
        }
        let amplitude = match p.method {
            Method::Sine(g) => g.amplitude,
            Method::Msd => 0.0,
        };
        let mut sim = Simulation {
            params: params.clone(),
            units,
            haff,
            bath,
            variates,
            record,
            scheme,
            replica_sizes,
            blocks: Blocks::Two(Vec::new()),
        };
        let n_blocks = sim.params.n_particles.div_ceil(BLOCK_SIZE);
        let blocks = {
            let sh = sim.shared();
            let make = |b: usize| {
                let start = b * BLOCK_SIZE;
                let count = BLOCK_SIZE.min(sh.n_particles - start);
                let rng = block_rng(sim.params.seed, sim.params.stream, b as u64);
                (start, count, rng)
            };
            match sim.params.dim {
                Dim::Two => Blocks::Two(
                    (0..n_blocks)
                        .into_par_iter()
                        .map(|b| {
                            let (start, count, rng) = make(b);
                            Block::new(&sh, start, count, rng, amplitude)
                        })
                        .collect(),
                ),
                Dim::Three => Blocks::Three(
                    (0..n_blocks)
                        .into_par_iter()
                        .map(|b| {
                            let (start, count, rng) = make(b);
                            Block::new(&sh, start, count, rng, amplitude)
                        })
                        .collect(),
                ),
            }
        };
        sim.blocks = blocks;
        Ok(sim)
    }

    fn shared(&self) -> Shared<'_> {
        Shared {
            half_one_plus_alpha: 0.5 * (1.0 + self.params.alpha),
            haff: self.haff,
            bath: &self.bath,
            variates: &self.variates,
            rate_per_speed: self.units.rate_per_speed,
            bath_mean_speed: self.bath.mean_speed(),
            thermal_speed0: (self.units.temperature0 / self.units.mass).sqrt(),
            inv_nu0_initial: 1.0 / self.haff.nu0_initial,
            scheme: self.scheme,
            record: self.record,
            replicas: self.params.replicas,
            n_particles: self.params.n_particles,
            times: &self.params.sample_times,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The units (number density, mean free path and time, ...).
    pub fn units(&self) -> &Units {
        &self.units
    }

    /// Haff's law of the bath.
    pub fn haff(&self) -> &HaffCooling {
        &self.haff
    }

    /// The bath (clipped mass, moments).
    pub fn bath(&self) -> &Bath {
        &self.bath
    }

    /// Particles per replica.
    pub fn replica_sizes(&self) -> &[usize] {
        &self.replica_sizes
    }

    /// Sine method: the box length `L` (sigma), the wave number `q = 2 pi/L` and the reduced
    /// wave number `k` of (E 42).
    pub fn sine_wave(&self) -> Option<(f64, f64, f64)> {
        match self.record {
            RecordKind::Sine { q, length, .. } => Some((
                length,
                q,
                reduced_wave_number(
                    q,
                    self.units.number_density,
                    self.units.sigma,
                    self.params.dim,
                ),
            )),
            RecordKind::Msd { .. } => None,
        }
    }

    /// Runs to the last sampling time, calling `on_sample` for every sample in order (a
    /// pass of up to [`PASS_SAMPLES`] at a time), then fits `D*` over `tau >= fit_from_tau`.
    /// An error of `on_sample` stops the run and is returned.
    pub fn run<E: From<DsmcError>>(
        mut self,
        mut on_sample: impl FnMut(&Sample) -> Result<(), E>,
    ) -> Result<Outcome, E> {
        let n = self.params.sample_times.len();
        let r = self.params.replicas;
        let dim = self.params.dim;
        let d = dim.as_f64();
        let layers = match self.record {
            RecordKind::Sine { layers, .. } => layers,
            RecordKind::Msd { .. } => 0,
        };
        let n_total = self.params.n_particles as f64;
        let mut blocks = std::mem::replace(&mut self.blocks, Blocks::Two(Vec::new()));
        let mut tau = Vec::with_capacity(n);
        let mut series_all = Vec::with_capacity(n);
        let mut series_rep: Vec<Vec<f64>> = vec![Vec::with_capacity(n); r];
        let mut combined = Accumulators::default();
        let (mut rep_a, mut rep_b, mut profile) = (vec![0.0; r], vec![0.0; r], vec![0.0; layers]);
        let mut s0 = 0;
        while s0 < n {
            let s1 = (s0 + PASS_SAMPLES).min(n);
            {
                let sh = self.shared();
                match &mut blocks {
                    Blocks::Two(b) => b.par_iter_mut().for_each(|blk| blk.advance(&sh, s0, s1)),
                    Blocks::Three(b) => b.par_iter_mut().for_each(|blk| blk.advance(&sh, s0, s1)),
                }
            }
            let accs: Vec<&Accumulators> = match &blocks {
                Blocks::Two(b) => b.iter().map(|blk| &blk.acc).collect(),
                Blocks::Three(b) => b.iter().map(|blk| &blk.acc).collect(),
            };
            sum_in_order(&mut combined, &accs);
            for s in s0..s1 {
                let k = s - s0;
                let time = self.params.sample_times[s];
                let tau_s = self.haff.tau(time);
                let rows = &combined.primary[k * r..(k + 1) * r];
                let observables = match self.record {
                    RecordKind::Msd { .. } => {
                        for (j, v) in rows.iter().enumerate() {
                            rep_a[j] = v / self.replica_sizes[j] as f64;
                        }
                        let all = rows.iter().sum::<f64>() / n_total;
                        series_all.push(all);
                        Observables::Msd {
                            all,
                            replicas: &rep_a,
                        }
                    }
                    RecordKind::Sine { .. } => {
                        let cos_rows = &combined.secondary[k * r..(k + 1) * r];
                        for j in 0..r {
                            let size = self.replica_sizes[j] as f64;
                            rep_a[j] = 2.0 * rows[j] / size;
                            rep_b[j] = 2.0 * cos_rows[j] / size;
                        }
                        for (j, c) in profile.iter_mut().enumerate() {
                            *c = combined.profile[k * layers + j] * layers as f64 / n_total;
                        }
                        let amplitude = 2.0 * rows.iter().sum::<f64>() / n_total;
                        series_all.push(amplitude);
                        Observables::Sine {
                            amplitude,
                            amplitude_replicas: &rep_a,
                            cos: 2.0 * cos_rows.iter().sum::<f64>() / n_total,
                            cos_replicas: &rep_b,
                            profile: &profile,
                        }
                    }
                };
                for j in 0..r {
                    series_rep[j].push(rep_a[j]);
                }
                tau.push(tau_s);
                let sample = Sample {
                    index: s,
                    time,
                    tau: tau_s,
                    temperature_bath: self.haff.temperature(time),
                    temperature: self.units.mass * combined.v2[k] / (d * n_total),
                    tagged_collisions_per_particle: combined.collisions[k] / n_total,
                    observables,
                };
                on_sample(&sample)?;
            }
            s0 = s1;
        }
        let collisions = match &blocks {
            Blocks::Two(b) => b.iter().map(Block::collisions).sum(),
            Blocks::Three(b) => b.iter().map(Block::collisions).sum(),
        };
        let window = fit_window(&tau, self.params.fit_from_tau)?;
        let fit = |series: &[f64], which: &str| -> Result<f64, DsmcError> {
            match self.sine_wave() {
                None => Ok(d_star_from_msd(&tau, series, &window, dim)),
                Some((_, _, k)) => d_star_from_sine(&tau, series, &window, k, dim, which),
            }
        };
        let value = fit(&series_all, "all particles")?;
        let replicas = series_rep
            .iter()
            .enumerate()
            .map(|(j, s)| fit(s, &format!("replica {j}")))
            .collect::<Result<Vec<f64>, DsmcError>>()?;
        let (_, std_error) = mean_and_std_error(&replicas);
        Ok(Outcome {
            d_star: Estimate {
                value,
                std_error,
                replicas,
            },
            collisions,
            tau,
            series: series_all,
            fit_points: window.len(),
        })
    }
}

/// `out = sum of accs`, element by element, in the order given (fixed: block order).
fn sum_in_order(out: &mut Accumulators, accs: &[&Accumulators]) {
    let Some(first) = accs.first() else {
        return;
    };
    out.clone_from(first);
    for a in &accs[1..] {
        for (o, v) in [
            (&mut out.primary, &a.primary),
            (&mut out.secondary, &a.secondary),
            (&mut out.v2, &a.v2),
            (&mut out.collisions, &a.collisions),
            (&mut out.profile, &a.profile),
        ] {
            for (x, y) in o.iter_mut().zip(v.iter()) {
                *x += y;
            }
        }
    }
}
