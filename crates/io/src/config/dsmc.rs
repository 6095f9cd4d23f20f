//! `[dsmc]`: the DSMC scene, its method, bath, scheme and sine options.

use super::*;

/// `[dsmc] method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DsmcMethod {
    /// Mean-square displacement of free tagged particles (E 38).
    Msd,
    /// Decay of a sine perturbation of the tagged density (E 41–42).
    Sine,
}

/// `[dsmc] bath`: the HCS velocity distribution collision partners are drawn from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BathDistribution {
    /// First-Sonine HCS distribution (E 11), clipped at zero where negative.
    #[default]
    FirstSonine,
    /// Maxwellian at the Haff temperature.
    Maxwellian,
    /// No prescribed bath: a nonlinear homogeneous DSMC of the inelastic gas itself, every
    /// particle a gas particle and tagged (`haff_dsmc::hcs_gas`); the bath is the true HCS.
    /// Exact scheme only; each replica is a gas of `n_particles / replicas >= 2` particles; the
    /// run is given in `tau` (the gas's real time is measured, not prescribed).
    Hcs,
}

impl BathDistribution {
    /// The name in configs and files: `first_sonine`, `maxwellian` or `hcs`.
    pub fn name(self) -> &'static str {
        match self {
            BathDistribution::FirstSonine => "first_sonine",
            BathDistribution::Maxwellian => "maxwellian",
            BathDistribution::Hcs => "hcs",
        }
    }
}

/// `[dsmc]`: DSMC of the Boltzmann–Lorentz equation, tagged particles in a prescribed HCS bath
/// (the paper's Sec. III). Defaults are the paper's.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DsmcScene {
    /// 2 (disks) or 3 (spheres).
    pub dim: Dim,
    /// `"msd"` or `"sine"`.
    pub method: DsmcMethod,
    /// Restitution coefficient(s), each in `[0, 1]`; a list runs as one batch. Values must
    /// differ in the 4 decimals of the output file names (`alpha_0.7000.h5`).
    pub alpha: AlphaList,
    /// Number of tagged particles (default 250 000, the paper's).
    #[serde(default = "default_dsmc_particles")]
    pub n_particles: usize,
    /// Bath distribution (default first Sonine).
    #[serde(default)]
    pub bath: BathDistribution,
    /// Collision generation: `"exact"` (default: event-driven thinning with a majorant kept
    /// current, no time step), `"refreshed"` (the same thinning with the majorant refreshed only
    /// every `time_step`; also exact, no step error: it forms no collision probability per step,
    /// so `time_step` changes the cost, not the result) or `"fixed_step"` (the paper's
    /// time-stepped DSMC: free flight for `time_step`, then at most one collision with a
    /// probability per step; an O(`time_step`) step error). docs/physics.md, Numerical setups
    /// of the engines; `crates/dsmc/src/engine/mod.rs`. `"stepped"`, this scheme's former name, is
    /// read as `"refreshed"` with a note.
    #[serde(default)]
    pub scheme: DsmcScheme,
    /// Refresh interval of the refreshed scheme or step of the fixed-step scheme, in units of
    /// the initial mean free time `lambda / sqrt(2 T(0)/m)`, in `(0, 1]` (default 0.05, the
    /// paper's step); only with `scheme = "refreshed"` or `"fixed_step"`.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Run length.
    pub run: RunLength,
    /// Sampling grid.
    #[serde(default)]
    pub sampling: Sampling,
    /// Independent replicas (particle blocks) for the standard error (default 10).
    #[serde(default = "default_replicas")]
    pub replicas: usize,
    /// Sine-method geometry; only with `method = "sine"`.
    #[serde(default)]
    pub sine: Option<SineOptions>,
    /// Start of the window over which D* is fitted, in `tau` (default 5: the paper's transient
    /// of about five collisions per particle), `>= 0` and below the run length.
    #[serde(default = "default_fit_from_tau")]
    pub fit_from_tau: f64,
    /// `[dsmc.intruder]`: the tagged particles as intruders of another mass, size and
    /// restitution in the prescribed bath (docs/config.md); absent: particles of the gas.
    #[serde(default)]
    pub intruder: Option<IntruderConfig>,
    /// `[dsmc.rough]`: rough particles (the gas engine, `bath = "hcs"`, one species);
    /// absent: smooth.
    #[serde(default)]
    pub rough: Option<RoughConfig>,
}

/// `[dsmc.intruder]`: tagged particles that differ from the gas (docs/kinetic_theory.md §8).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntruderConfig {
    /// `m0/m`, in `[1e-8, 1e8]` (required).
    pub mass_ratio: f64,
    /// `sigma0/sigma`, in `[1e-4, 1e4]` (default 1).
    #[serde(default = "one_f64")]
    pub size_ratio: f64,
    /// Intruder–gas restitution in `[0, 1]`; absent: equal to each run's `alpha`.
    #[serde(default)]
    pub alpha0: Option<f64>,
    /// With `bath = "hcs"`, the tracer limit: intruders over all replicas (default
    /// `n_particles`, at least `replicas`), colliding with the gas and not acting on it.
    #[serde(default)]
    pub count: Option<usize>,
    /// With `bath = "hcs"`, a binary mixture: the number fraction of intruders among the
    /// `n_particles`, in `(0, 1)`; they act on the gas as it acts on them (like pairs of
    /// intruders collide with `alpha`). Excludes `count`.
    #[serde(default)]
    pub fraction: Option<f64>,
}

fn one_f64() -> f64 {
    1.0
}

pub(crate) fn default_fit_from_tau() -> f64 {
    5.0
}

pub(crate) fn default_dsmc_particles() -> usize {
    250_000
}

/// Default `time_step` of the refreshed and fixed-step DSMC schemes (the paper's time step,
/// Brey et al. 2000, Sec. III), initial mean free times.
pub const DEFAULT_DSMC_TIME_STEP: f64 = 0.05;

/// `[dsmc] scheme`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DsmcScheme {
    /// Event-driven two-stream thinning: exact, no time step.
    #[default]
    Exact,
    /// The thinning with the collision majorant refreshed every `time_step`: also exact, no
    /// step error.
    Refreshed,
    /// The paper's time-stepped DSMC: free flight for `time_step`, then at most one collision
    /// with a probability per step; O(`time_step`) step error.
    FixedStep,
    /// `"stepped"`, the former name of [`DsmcScheme::Refreshed`] (same behaviour): accepted in
    /// files and replaced by `Refreshed` with a note when the file is read, so a loaded
    /// [`Scene`] never holds it.
    Stepped,
}

impl DsmcScheme {
    /// The config name: `exact`, `refreshed`, `fixed_step` (or `stepped`).
    pub fn name(&self) -> &'static str {
        match self {
            DsmcScheme::Exact => "exact",
            DsmcScheme::Refreshed => "refreshed",
            DsmcScheme::FixedStep => "fixed_step",
            DsmcScheme::Stepped => "stepped",
        }
    }
}

impl DsmcScene {
    /// The DSMC sampling grid (default every [`DEFAULT_EVERY_TAU`] in tau).
    pub fn sampling_grid(&self) -> SamplingGrid {
        self.sampling
            .grid_or(SamplingGrid::EveryTau(DEFAULT_EVERY_TAU))
    }

    /// The `time_step` of the refreshed or fixed-step scheme (its default if not set), initial
    /// mean free times; `None` for the exact scheme.
    pub fn scheme_time_step(&self) -> Option<f64> {
        match self.scheme {
            DsmcScheme::Exact => None,
            DsmcScheme::Refreshed | DsmcScheme::FixedStep | DsmcScheme::Stepped => {
                Some(self.time_step.unwrap_or(DEFAULT_DSMC_TIME_STEP))
            }
        }
    }
}

pub(crate) fn default_replicas() -> usize {
    10
}

/// `[dsmc.sine]`: the paper's sine-perturbation geometry.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SineOptions {
    /// Box length along x in mean free paths `lambda` (default 50).
    #[serde(default = "default_length_mfp")]
    pub length_mfp: f64,
    /// Layers along x for the written profile (default 100).
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// Relative amplitude `eps` of the initial perturbation, in `(0, 1]` (default 0.5).
    #[serde(default = "default_amplitude")]
    pub amplitude: f64,
}

impl Default for SineOptions {
    fn default() -> Self {
        SineOptions {
            length_mfp: default_length_mfp(),
            layers: default_layers(),
            amplitude: default_amplitude(),
        }
    }
}

pub(crate) fn default_length_mfp() -> f64 {
    50.0
}

pub(crate) fn default_layers() -> usize {
    100
}

pub(crate) fn default_amplitude() -> f64 {
    0.5
}
