//! Scene configs: one scene per TOML file, parsed by serde with unknown keys rejected, then
//! validated completely before anything runs.
//!
//! # Units
//! haff works in reduced units: particle diameter `sigma = 1`, mass `m = 1`, initial
//! temperature `T(0) = 1` (`k_B = 1`). Times are in `sigma sqrt(m / T(0))`.
//!
//! # One meaning per word (format_version 2; docs/config.md has the table of every key)
//! - `collisions_per_particle`: the mean number of collisions each particle suffered. In MD
//!   `2 x (binary collisions) / N` (each collision counts for both partners); in DSMC the
//!   tagged particles' collisions / tagged particles, an output only. Dilute limit:
//!   `collisions_per_particle = 2 tau`.
//! - `tau`: the reduced time of (E 36), `tau = (1/2) int nu(t') dt'`, in every engine. DSMC runs
//!   and samples in it (`run.tau`, `sampling.every_tau`); MD measures it.
//! - MD runs are given in `run.collisions_per_particle` or `run.time` and sampled on
//!   `sampling.every_collisions_per_particle`, `every_time` or `log_points`.
//!
//! Version 1 files still load: MD's `run.collisions_per_particle`,
//! `equilibration_collisions_per_particle`, `sampling.every_tau` (and `log_first_time` of a run
//! in collisions) counted binary collisions / N and are doubled into the version 2 keys; DSMC's
//! `run.collisions_per_particle` meant `tau` and becomes `run.tau`. Each translation is a line
//! of [`Scene::notes`], which `haff check` and `haff run` print.
//!
//! # Layout of a scene file
//! ```toml
//! format_version = 2          # required; this reader knows versions 1 and 2
//! kind = "md"                 # "md" or "dsmc"; the table of that name must be present
//! seed = 20000876             # optional, default 1
//! title = "free text"         # optional
//!
//! [md]                        # or [dsmc]; see MdScene and DsmcScene for every key
//! ...
//!
//! [output]                    # optional
//! dir = "runs/my_scene"       # default: runs/<config file stem>, relative to the working directory
//! ```
//!
//! Validation collects every problem; each one names the key path, the value and what is
//! allowed (see [`Violation`]).

use std::fmt;
use std::path::{Path, PathBuf};

use haff_theory::Dim;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

/// The config format this reader validates against; version 1 files are still read, their
/// keys translated (module docs).
pub const FORMAT_VERSION: u32 = 2;

/// The oldest config format still read.
pub const OLDEST_FORMAT_VERSION: u32 = 1;

/// Default seed when a scene does not set one.
pub const DEFAULT_SEED: u64 = 1;

/// The label of a restitution coefficient in output file names (`alpha_0.7000.h5`,
/// `alpha_0.7000_traj_000.h5`): 4 decimals, as the runners format it; `-0` gets the label of
/// `0` so that the two count as one value.
pub fn alpha_file_label(alpha: f64) -> String {
    format!("{:.4}", alpha + 0.0)
}

/// A number as messages show it: plain decimals for ordinary magnitudes (`0.05`, `-3`,
/// `250000`), scientific notation for very small or large ones (`1e-300`, not 300 zeros).
pub fn format_number(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&magnitude) {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// Largest number of particles (MD or DSMC) a scene may ask for: memory and run time beyond this
/// are not what this machine class is for.
pub const MAX_PARTICLES: usize = 100_000_000;

/// Errors of reading and validating a scene config.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    // The OS error is part of the message and not a `source`, so that a chain-printing caller
    // (`{:#}` of anyhow) does not print it twice.
    #[error("{path}: cannot read the config: {error}")]
    Read {
        /// The config file.
        path: PathBuf,
        /// The operating-system error.
        error: std::io::Error,
    },
    /// The file is larger than any scene config ([`MAX_CONFIG_BYTES`]): not read further.
    #[error(
        "{path}: allowed: a scene config of at most {limit} bytes (this file is larger; is it \
         the right file?)"
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// [`MAX_CONFIG_BYTES`].
        limit: u64,
    },
    /// The file is not valid TOML, or a key is unknown, missing or of the wrong type.
    #[error("{path}: {key}: {message}")]
    Parse {
        /// The config file.
        path: PathBuf,
        /// The key path (`md.alpha`), or `(top level)`.
        key: String,
        /// What the parser said.
        message: String,
    },
    /// The file parsed, but one or more values are not allowed.
    #[error("{path}: {} invalid value(s):\n{}", .violations.len(), ViolationList(.violations))]
    Invalid {
        /// The config file.
        path: PathBuf,
        /// Every problem found.
        violations: Vec<Violation>,
    },
}

/// One value that is not allowed: the key path, the value found and what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// Key path, e.g. `md.alpha[2]`.
    pub key: String,
    /// The value as written (or `(missing)`).
    pub value: String,
    /// What is allowed, e.g. `0 <= alpha <= 1`.
    pub allowed: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {}: allowed: {}",
            self.key, self.value, self.allowed
        )
    }
}

struct ViolationList<'a>(&'a [Violation]);

impl fmt::Display for ViolationList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, v) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "  {v}")?;
        }
        Ok(())
    }
}

/// Which engine a scene runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// Event-driven molecular dynamics (`[md]`).
    Md,
    /// DSMC of the Boltzmann–Lorentz equation (`[dsmc]`).
    Dsmc,
}

impl SceneKind {
    /// The name used in configs.
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::Md => "md",
            SceneKind::Dsmc => "dsmc",
        }
    }
}

/// The raw file, as serde reads it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    format_version: u32,
    kind: SceneKind,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(default)]
    title: Option<String>,
    #[serde(default)]
    md: Option<MdScene>,
    #[serde(default)]
    dsmc: Option<DsmcScene>,
    #[serde(default)]
    output: OutputConfig,
    /// `[sweep]` / `[[sweep]]`, read by [`crate::sweep::parse_sweep`].
    #[serde(default)]
    sweep: Option<toml::Value>,
}

fn default_seed() -> u64 {
    DEFAULT_SEED
}

/// A validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The config file it was read from.
    pub source_path: PathBuf,
    /// The config's full text, stored with every output file.
    pub source_text: String,
    /// The master seed; RNG streams are derived from it per trajectory / particle block.
    pub seed: u64,
    /// Free-text title.
    pub title: Option<String>,
    /// The engine and its parameters.
    pub body: SceneBody,
    /// Where and what to write.
    pub output: OutputConfig,
    /// The sweep, if the scene has one: [`Scene::points`] expands it.
    pub sweep: Option<crate::sweep::Sweep>,
    /// The `format_version` of the file (1 or 2); the values above are in version 2's meaning.
    pub format_version: u32,
    /// Remarks on how the file was read, one line each: every version 1 key whose value was
    /// translated to its version 2 meaning. `haff check` and `haff run` print them.
    pub notes: Vec<String>,
}

/// One point of a scene: its output folder (relative to the scene's output directory; empty
/// for a scene without a sweep) and the plain scene (no sweep) that runs it.
#[derive(Clone, Debug)]
pub struct ScenePoint {
    /// Folder name ([`crate::sweep::SweepPoint::name`]), or empty without a sweep.
    pub name: String,
    /// The point as a plain scene: the engine table with the point's values.
    pub scene: Scene,
}

/// The engine-specific part of a scene.
#[derive(Clone, Debug)]
pub enum SceneBody {
    /// `kind = "md"`.
    Md(MdScene),
    /// `kind = "dsmc"`.
    Dsmc(DsmcScene),
}

impl Scene {
    /// The scene's points: itself (folder `""`) without a sweep, else one per sweep point in
    /// sweep order, each a plain scene with the point's values (validated when the scene was
    /// loaded).
    pub fn points(&self) -> Vec<ScenePoint> {
        let Some(sweep) = &self.sweep else {
            return vec![ScenePoint {
                name: String::new(),
                scene: self.clone(),
            }];
        };
        let base = self.sweep_base();
        // Validated at load: the expansion cannot fail here.
        let points = sweep.points(&base).unwrap_or_default();
        points
            .iter()
            .map(|p| {
                let mut scene = self.clone();
                scene.sweep = None;
                scene.body = crate::sweep::apply_point(&self.body, p);
                ScenePoint {
                    name: p.name(),
                    scene,
                }
            })
            .collect()
    }

    /// The values a sweep product's absent keys take.
    fn sweep_base(&self) -> crate::sweep::SweepPoint {
        match &self.body {
            SceneBody::Md(md) => crate::sweep::SweepPoint {
                product: 0,
                dim: md.dim,
                n_particles: md.n_particles,
                packing_fraction: Some(md.packing_fraction),
                alpha: md.alpha.0.clone(),
                trajectories: Some(md.trajectories),
            },
            SceneBody::Dsmc(d) => crate::sweep::SweepPoint {
                product: 0,
                dim: d.dim,
                n_particles: d.n_particles,
                packing_fraction: None,
                alpha: d.alpha.0.clone(),
                trajectories: None,
            },
        }
    }

    /// The scene's kind.
    pub fn kind(&self) -> SceneKind {
        match self.body {
            SceneBody::Md(_) => SceneKind::Md,
            SceneBody::Dsmc(_) => SceneKind::Dsmc,
        }
    }

    /// The output directory: `override_dir` (the CLI's `--out`) if given, else `[output] dir`,
    /// else `runs/<config file stem>`; relative paths are relative to the working directory.
    pub fn output_dir(&self, override_dir: Option<&Path>) -> PathBuf {
        if let Some(dir) = override_dir {
            return dir.to_path_buf();
        }
        if let Some(dir) = &self.output.dir {
            return dir.clone();
        }
        let stem = self
            .source_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".to_string());
        Path::new("runs").join(stem)
    }
}

/// A list of restitution coefficients; a config may give one number or an array.
#[derive(Clone, Debug, PartialEq)]
pub struct AlphaList(pub Vec<f64>);

impl<'de> Deserialize<'de> for AlphaList {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct AlphaVisitor;
        impl<'de> Visitor<'de> for AlphaVisitor {
            type Value = AlphaList;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or an array of numbers")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<AlphaList, E> {
                Ok(AlphaList(vec![v]))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<AlphaList, E> {
                Ok(AlphaList(vec![v as f64]))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<AlphaList, E> {
                Ok(AlphaList(vec![v as f64]))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<AlphaList, A::Error> {
                let mut values = Vec::new();
                while let Some(v) = seq.next_element::<f64>()? {
                    values.push(v);
                }
                Ok(AlphaList(values))
            }
        }
        deserializer.deserialize_any(AlphaVisitor)
    }
}

/// How long a run lasts after equilibration: exactly one key. MD: `collisions_per_particle`
/// or `time`; DSMC: `tau` or `time`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunLength {
    /// MD run length in collisions per particle: `2 x (binary collisions) / N`, the mean number
    /// of collisions each particle suffers (dimensionless). Not a DSMC run length from version
    /// 2 (there it is an output; version 1 DSMC files meant `tau` by it).
    pub collisions_per_particle: Option<f64>,
    /// DSMC run length in `tau` of (E 36) (dimensionless). Not an MD run length (MD measures
    /// `tau`).
    pub tau: Option<f64>,
    /// Run length in time, units `sigma sqrt(m/T(0))` (both engines).
    pub time: Option<f64>,
}

/// When observables are sampled: at most one grid. Defaults: MD every 0.2 collisions per
/// particle ([`DEFAULT_EVERY_COLLISIONS_PER_PARTICLE`]), DSMC every 0.1 tau
/// ([`DEFAULT_EVERY_TAU`]).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sampling {
    /// MD: a uniform grid in collisions per particle (`2 x binary collisions / N`), this far
    /// apart.
    pub every_collisions_per_particle: Option<f64>,
    /// DSMC: a uniform grid in `tau` of (E 36), this far apart (version 1 MD files: binary
    /// collisions / N, translated to `every_collisions_per_particle`).
    pub every_tau: Option<f64>,
    /// A uniform grid in time, this far apart (units `sigma sqrt(m/T(0))`).
    pub every_time: Option<f64>,
    /// This many log-spaced sampling points from `log_first_time` to the end of the run,
    /// spaced in the run's own measure: time if the run length is a `time`, else collisions
    /// per particle (MD) or `tau` (DSMC).
    pub log_points: Option<u32>,
    /// First point of the log grid, in the run's own measure (time, collisions per particle
    /// or tau); default 0.01 of the run length.
    pub log_first_time: Option<f64>,
}

/// The resolved sampling grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SamplingGrid {
    /// MD: uniform in collisions per particle (`2 x binary collisions / N`).
    EveryCollisionsPerParticle(f64),
    /// DSMC: uniform in `tau` of (E 36).
    EveryTau(f64),
    /// Uniform in time.
    EveryTime(f64),
    /// Log-spaced in the run's own measure: `points` samples from `first_time` to the end.
    Log {
        /// Number of samples.
        points: u32,
        /// First sampling time, if set (else chosen from the run length).
        first_time: Option<f64>,
    },
}

/// Default DSMC sampling interval in `tau` of (E 36).
pub const DEFAULT_EVERY_TAU: f64 = 0.1;

/// Default MD sampling interval in collisions per particle: 0.2, i.e. 0.1 binary collisions
/// per particle, the version 1 default (`every_tau = 0.1` counted binary collisions / N).
pub const DEFAULT_EVERY_COLLISIONS_PER_PARTICLE: f64 = 0.2;

impl Sampling {
    /// The grid this table selects, `default` when it sets none (call after validation, which
    /// leaves at most one grid key).
    fn grid_or(&self, default: SamplingGrid) -> SamplingGrid {
        match (
            self.every_collisions_per_particle,
            self.every_tau,
            self.every_time,
            self.log_points,
        ) {
            (_, _, Some(dt), _) => SamplingGrid::EveryTime(dt),
            (_, _, _, Some(points)) => SamplingGrid::Log {
                points,
                first_time: self.log_first_time,
            },
            (Some(dc), _, _, _) => SamplingGrid::EveryCollisionsPerParticle(dc),
            (None, Some(dtau), _, _) => SamplingGrid::EveryTau(dtau),
            (None, None, None, None) => default,
        }
    }

    /// True if the table sets no grid (the engine's default applies).
    pub fn is_default(&self) -> bool {
        self.every_collisions_per_particle.is_none()
            && self.every_tau.is_none()
            && self.every_time.is_none()
            && self.log_points.is_none()
    }
}

impl MdScene {
    /// The MD sampling grid (default every [`DEFAULT_EVERY_COLLISIONS_PER_PARTICLE`]).
    pub fn sampling_grid(&self) -> SamplingGrid {
        self.sampling
            .grid_or(SamplingGrid::EveryCollisionsPerParticle(
                DEFAULT_EVERY_COLLISIONS_PER_PARTICLE,
            ))
    }
}

/// `[md]`: event-driven MD of inelastic hard disks (`dim = 2`) or spheres (`dim = 3`) in a
/// periodic box. Defaults are the paper's setup where it has one (Sec. IV).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MdScene {
    /// 2 (disks) or 3 (spheres).
    pub dim: Dim,
    /// Number of particles, `N >= 2`.
    pub n_particles: usize,
    /// Packing (solid) fraction `phi = n v_d (sigma/2)^d`, in `(0, close packing)`; the MD
    /// engine accepts up to `haff_md::params::max_packing_fraction(dim)` (0.70 disks, 0.50
    /// spheres), checked by the scene layer.
    pub packing_fraction: f64,
    /// Restitution coefficient(s), each in `[0, 1]` (0: the normal relative velocity is lost
    /// completely; 1: elastic); the scene runs once per value. Values must differ in the 4
    /// decimals of the output file names (`alpha_0.7000...`).
    pub alpha: AlphaList,
    /// Independent trajectories per alpha (default 1).
    #[serde(default = "one")]
    pub trajectories: usize,
    /// Elastic run before alpha is switched on, in collisions per particle
    /// (`2 x binary collisions / N`; default 40, i.e. the version 1 default of 20 binary
    /// collisions per particle): the paper's "elastic until the velocity distribution is
    /// Maxwellian".
    #[serde(default = "default_equilibration")]
    pub equilibration_collisions_per_particle: f64,
    /// Run length after equilibration.
    pub run: RunLength,
    /// Sampling grid of the observables.
    #[serde(default)]
    pub sampling: Sampling,
    /// Which observables to compute and write (each opt-in except the cheap T and collisions).
    #[serde(default)]
    pub observables: MdObservables,
    /// Engine knobs: cell side, collapse protection, rescaling.
    #[serde(default)]
    pub engine: MdEngineOptions,
    /// `[md.start]`: start every trajectory from a frame of an earlier file instead of the
    /// random insertion and the elastic equilibration.
    #[serde(default)]
    pub start: Option<MdStart>,
}

/// `[md.start]`: the start configuration from a frame of an earlier H5MD file of haff.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MdStart {
    /// The file (relative paths are relative to the working directory, as `output.dir`). It
    /// must hold `/particles/all` positions and velocities of the scene's dimension, particle
    /// count and box side.
    pub from: PathBuf,
    /// Index of the frame in `/particles/all` (default 0, the first).
    #[serde(default)]
    pub frame: u64,
}

/// Default of `[output] checkpoint_seconds`: a checkpoint every 10 minutes of wall time.
pub const DEFAULT_CHECKPOINT_SECONDS: f64 = 600.0;

/// `[md.observables]`: each observable costs only when asked for. `temperature` and
/// `collisions` are tracked incrementally by the engine and need no global sync; the others
/// need all positions or velocities at each sample.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MdObservables {
    /// Granular temperature `T = m <|v - u|^2> / d` in units of `T(0)` (default true).
    #[serde(default = "yes")]
    pub temperature: bool,
    /// Total kinetic energy (default false).
    #[serde(default)]
    pub kinetic_energy: bool,
    /// Total momentum, d components (default false).
    #[serde(default)]
    pub momentum: bool,
    /// Collisions per particle counted (`2 x binary collisions / N`) and `tau` from (E 36)
    /// (default true).
    #[serde(default = "yes")]
    pub collisions: bool,
    /// Mean-square displacement: of `"all"` particles, of `"tagged"` ones, or `"none"` (default).
    #[serde(default)]
    pub msd: MsdParticles,
    /// With `msd = "tagged"`: how many particles are tagged (the first ones; positions are
    /// uncorrelated with indices). `1 <= tagged < N`.
    #[serde(default)]
    pub tagged: Option<usize>,
    /// Excess kurtosis `a2 = d <v^4> / ((d+2) <v^2>^2) - 1` (default false).
    #[serde(default)]
    pub a2: bool,
    /// HCS homogeneity: rms of the local density on a coarse grid and the ratio of the
    /// coarse-grained flow kinetic energy to the thermal energy (default false).
    #[serde(default)]
    pub homogeneity: bool,
    /// Coarse-grid cells per axis for `homogeneity` (default 8), `2 <= coarse_grid <= 256`.
    #[serde(default = "default_coarse_grid")]
    pub coarse_grid: usize,
}

impl Default for MdObservables {
    fn default() -> Self {
        MdObservables {
            temperature: true,
            kinetic_energy: false,
            momentum: false,
            collisions: true,
            msd: MsdParticles::None,
            tagged: None,
            a2: false,
            homogeneity: false,
            coarse_grid: default_coarse_grid(),
        }
    }
}

fn default_coarse_grid() -> usize {
    8
}

/// `[md.observables] msd`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MsdParticles {
    /// No MSD.
    #[default]
    None,
    /// Every particle.
    All,
    /// The first `tagged` particles.
    Tagged,
}

/// Which event queue the engine uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QueueChoice {
    /// The fast indexed heap (default).
    #[default]
    Fast,
    /// The simple reference queue (same event sequence, slower); for checks.
    Reference,
}

/// `[md.engine]`: knobs of the event-driven engine; the defaults suit every scene.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MdEngineOptions {
    /// Cell side in `sigma` (>= 1); default chosen from density and N.
    pub cell_side: Option<f64>,
    /// TC model (Luding & McNamara, Granular Matter 1, 113 (1998)): a collision is elastic if
    /// either particle collided less than this long before, in real time units
    /// `sigma sqrt(m/T(0))` (a contact duration, whatever the rescales). Default 0 (off).
    #[serde(default)]
    pub tc: f64,
    /// A collision is elastic when the normal relative speed is below this, in real velocity
    /// units `sqrt(T(0)/m)` (whatever the rescales). Default 0 (off).
    #[serde(default)]
    pub elastic_threshold: f64,
    /// Rescale velocities to `T = 1` when `T` has fallen by this factor since the last rescale,
    /// in `(0, 1)`; default: the engine's.
    pub rescale_below: Option<f64>,
    /// Event queue (default "fast").
    #[serde(default)]
    pub queue: QueueChoice,
}

fn one() -> usize {
    1
}

/// Default MD equilibration, collisions per particle (`2 x binary collisions / N`).
pub const DEFAULT_EQUILIBRATION_COLLISIONS_PER_PARTICLE: f64 = 40.0;

fn default_equilibration() -> f64 {
    DEFAULT_EQUILIBRATION_COLLISIONS_PER_PARTICLE
}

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
    /// of the engines; `crates/dsmc/src/engine.rs`. `"stepped"`, this scheme's former name, is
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
}

fn default_fit_from_tau() -> f64 {
    5.0
}

fn default_dsmc_particles() -> usize {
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

fn default_replicas() -> usize {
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

fn default_length_mfp() -> f64 {
    50.0
}

fn default_layers() -> usize {
    100
}

fn default_amplitude() -> f64 {
    0.5
}

/// `[output]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Output directory (default `runs/<config file stem>`), relative to the working directory.
    pub dir: Option<PathBuf>,
    /// Written as the H5MD author (default "haff user").
    pub author: Option<String>,
    /// Trajectory frames (MD only); absent means none are written and none are gathered.
    pub trajectory: Option<TrajectoryOutput>,
    /// Wall-time seconds between checkpoints of a running MD trajectory (`>= 0`; default
    /// [`DEFAULT_CHECKPOINT_SECONDS`]; 0 = none).
    pub checkpoint_seconds: Option<f64>,
    /// The histogram of the scaled speed `c = v/v0` (every engine); absent means none is
    /// computed and none is written.
    pub speed_histogram: Option<SpeedHistogramOutput>,
    /// The velocity autocorrelation function of `w = v / sqrt(T(t)/m)` for the Green–Kubo
    /// estimator of `D*` (MD and the prescribed-bath DSMC, format_version 2); absent means none
    /// is computed and none is written.
    pub vacf: Option<VacfOutput>,
}

/// Default of `[output.vacf] window_tau`, the longest lag, in `tau` of (E 36).
pub const DEFAULT_VACF_WINDOW_TAU: f64 = 10.0;
/// Default of `[output.vacf] origins_every_tau`, the spacing of the time origins, in `tau`.
pub const DEFAULT_VACF_ORIGINS_EVERY_TAU: f64 = 1.0;
/// Largest `window_tau / origins_every_tau` (the stored origin velocities are
/// `(window_tau / origins_every_tau + 1) x N x d` floats).
pub const MAX_VACF_ACTIVE_ORIGINS: f64 = 10_000.0;
/// Fewest sampling intervals in `[output.vacf] window_tau` (grids uniform in tau): lag 0 and two
/// more, the lags the Green–Kubo quadrature of `haff-analyze` needs (its `MIN_LAGS = 3`).
pub const MIN_VACF_LAG_INTERVALS: f64 = 2.0;

/// `[output.vacf]`: the velocity autocorrelation function `C(s) = <w(tau0 + s) . w(tau0)>` of
/// `w = v / sqrt(T(t)/m)` (docs/physics.md (E 36)-(E 38): `dl/dtau = w`, so
/// `D*_GK = (4/d^2) int_0^inf C(s) ds`, dimensionless, `C(0) = d`), with `T` the bath's
/// `T_H(t)` (prescribed-bath DSMC) or the frame's measured kinetic temperature (MD). Origins
/// open at the first sample with `tau >= from_tau + k origins_every_tau`, each stays open for the
/// samples with `tau - tau_origin <= window_tau`; the lags are the run's own (uniform) sampling
/// grid. Computed on sampling ticks only, and only when this table is present (layout:
/// docs/config.md "Velocity autocorrelation").
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VacfOutput {
    /// Longest lag in `tau` (E 36): finite, `> 0`, `< ` the run length in tau less `from_tau`
    /// (default [`DEFAULT_VACF_WINDOW_TAU`]).
    #[serde(default = "default_vacf_window_tau")]
    pub window_tau: f64,
    /// Spacing of the time origins in `tau`: finite, `> 0` (default
    /// [`DEFAULT_VACF_ORIGINS_EVERY_TAU`]).
    #[serde(default = "default_vacf_origins_every_tau")]
    pub origins_every_tau: f64,
    /// First origin in `tau`, `>= 0` and below the run length in tau. Default: `dsmc.fit_from_tau`
    /// in DSMC scenes, [`DEFAULT_MD_SPEED_HISTOGRAM_FROM_TAU`] in MD scenes (the speed
    /// histogram's rule).
    pub from_tau: Option<f64>,
}

fn default_vacf_window_tau() -> f64 {
    DEFAULT_VACF_WINDOW_TAU
}

fn default_vacf_origins_every_tau() -> f64 {
    DEFAULT_VACF_ORIGINS_EVERY_TAU
}

impl VacfOutput {
    /// `from_tau` of an MD scene (its default if not set).
    pub fn md_from_tau(&self) -> f64 {
        self.from_tau.unwrap_or(DEFAULT_MD_SPEED_HISTOGRAM_FROM_TAU)
    }

    /// `from_tau` of a DSMC scene (`fit_from_tau` if not set).
    pub fn dsmc_from_tau(&self, dsmc: &DsmcScene) -> f64 {
        self.from_tau.unwrap_or(dsmc.fit_from_tau)
    }

    /// A bound on the origins open at once: `floor(window_tau / origins_every_tau) + 2`. An
    /// origin is open for `window_tau` after its opening and a sample opens at most one; the
    /// targets `from_tau + k origins_every_tau` of the origins opened after the oldest open one
    /// lie in a window of length `window_tau` (at most `floor(window/every) + 1` of them), the
    /// oldest one adds one. On a grid finer than the origins' spacing it is `+ 1`.
    pub fn active_origins(&self) -> usize {
        let r = self.window_tau / self.origins_every_tau;
        if r.is_finite() && r >= 0.0 {
            (r.floor() as usize).saturating_add(2)
        } else {
            2
        }
    }
}

/// Default of `[output.speed_histogram] bins` (width 0.025 on `0 <= c < 6`).
pub const DEFAULT_SPEED_HISTOGRAM_BINS: usize = 240;
/// Default of `[output.speed_histogram] c_max`, in `c = v/v0`.
pub const DEFAULT_SPEED_HISTOGRAM_C_MAX: f64 = 6.0;
/// Largest `[output.speed_histogram] bins`.
pub const MAX_SPEED_HISTOGRAM_BINS: usize = 100_000;
/// Largest `[output.speed_histogram] c_max` (a Maxwellian has `P(c > 10) ~ e^-100`).
pub const MAX_SPEED_HISTOGRAM_C_MAX: f64 = 100.0;
/// Largest `bins x replicas` of a DSMC scene's speed histograms (80 MB of counts).
pub const MAX_SPEED_HISTOGRAM_CELLS: u64 = 10_000_000;
/// Default of `[output.speed_histogram] from_tau` in MD scenes, in `tau` of (E 36): the
/// DSMC default of `fit_from_tau` (the paper's transient of about five collisions per
/// particle). DSMC scenes default to their own `dsmc.fit_from_tau`.
pub const DEFAULT_MD_SPEED_HISTOGRAM_FROM_TAU: f64 = 5.0;

/// `[output.speed_histogram]`: the histogram of the scaled speed `c = |v - u|/v0`,
/// `v0 = sqrt(2 T/m)` with `T` the gas's current temperature (DSMC with a prescribed bath: the
/// tagged particles' speeds, `u = 0` and `T` the bath's), over every particle of every sample
/// with `tau >= from_tau`, with the exact power sums `sum c^2, c^4, c^6` beside the bins; one
/// histogram per trajectory (MD: one per file) or replica (DSMC). Computed on sampling ticks
/// only, and only when this table is present.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpeedHistogramOutput {
    /// Equal bins on `0 <= c < c_max`, `1 <= bins <= 100000` (default 240).
    #[serde(default = "default_speed_histogram_bins")]
    pub bins: usize,
    /// Upper edge of the binned range in `c` (dimensionless), `0 < c_max <= 100` (default 6);
    /// larger `c` are counted in the overflow (and in the power sums).
    #[serde(default = "default_speed_histogram_c_max")]
    pub c_max: f64,
    /// Samples with `tau >= from_tau` (E 36) are counted, `from_tau >= 0` and, in DSMC, below
    /// the run length in tau. Default: `dsmc.fit_from_tau` in DSMC scenes,
    /// [`DEFAULT_MD_SPEED_HISTOGRAM_FROM_TAU`] in MD scenes.
    pub from_tau: Option<f64>,
}

fn default_speed_histogram_bins() -> usize {
    DEFAULT_SPEED_HISTOGRAM_BINS
}

fn default_speed_histogram_c_max() -> f64 {
    DEFAULT_SPEED_HISTOGRAM_C_MAX
}

impl SpeedHistogramOutput {
    /// `from_tau` of an MD scene (its default if not set).
    pub fn md_from_tau(&self) -> f64 {
        self.from_tau.unwrap_or(DEFAULT_MD_SPEED_HISTOGRAM_FROM_TAU)
    }

    /// `from_tau` of a DSMC scene (`fit_from_tau` if not set).
    pub fn dsmc_from_tau(&self, dsmc: &DsmcScene) -> f64 {
        self.from_tau.unwrap_or(dsmc.fit_from_tau)
    }
}

impl OutputConfig {
    /// The wall time between checkpoints (`None`: no checkpoints).
    pub fn checkpoint_interval(&self) -> Option<std::time::Duration> {
        let s = self
            .checkpoint_seconds
            .unwrap_or(DEFAULT_CHECKPOINT_SECONDS);
        (s > 0.0).then(|| std::time::Duration::from_secs_f64(s))
    }

    /// The H5MD author name.
    pub fn author_name(&self) -> &str {
        self.author.as_deref().unwrap_or("haff user")
    }
}

/// `[output.trajectory]`: which particle data to write, and how often.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryOutput {
    /// A frame every this many observable samples (>= 1).
    pub every_samples: u64,
    /// Write positions (wrapped into the box) and image counters (default true).
    #[serde(default = "yes")]
    pub position: bool,
    /// Write velocities (default false).
    #[serde(default)]
    pub velocity: bool,
}

fn yes() -> bool {
    true
}

/// Largest config file read, in bytes. A scene is a few kB even with a long alpha list; a
/// larger "config" is another file (or a device such as `/dev/zero`, which would otherwise be
/// read until memory runs out).
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Reads and validates a scene config file.
pub fn load_scene(path: &Path) -> Result<Scene, ConfigError> {
    use std::io::Read;
    let read_error = |error| ConfigError::Read {
        path: path.to_path_buf(),
        error,
    };
    let file = std::fs::File::open(path).map_err(read_error)?;
    let mut bytes = Vec::new();
    file.take(MAX_CONFIG_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 > MAX_CONFIG_BYTES {
        return Err(ConfigError::TooLarge {
            path: path.to_path_buf(),
            limit: MAX_CONFIG_BYTES,
        });
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        read_error(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text ({e})"),
        ))
    })?;
    parse_scene(path, &text)
}

/// Parses and validates a scene from its text; `path` is used for messages and the default
/// output directory.
pub fn parse_scene(path: &Path, text: &str) -> Result<Scene, ConfigError> {
    let deserializer = toml::Deserializer::new(text);
    let file: SceneFile = serde_path_to_error::deserialize(deserializer).map_err(|err| {
        let key = err.path().to_string();
        let raw = err.into_inner().to_string();
        let message = toml_message(&raw);
        let key = if key == "." || key.is_empty() {
            // Syntax errors (and integers beyond 64 bits) come from the TOML parser, before
            // serde knows the key: name it from the line the parser points at.
            error_line(&raw)
                .and_then(|line| key_at_line(text, line))
                .unwrap_or_else(|| "(top level)".to_string())
        } else {
            key
        };
        ConfigError::Parse {
            path: path.to_path_buf(),
            key,
            message,
        }
    })?;
    let mut v = Validator::default();
    v.check_file(&file);
    if !v.violations.is_empty() {
        return Err(ConfigError::Invalid {
            path: path.to_path_buf(),
            violations: v.violations,
        });
    }
    let mut body = match (file.kind, file.md, file.dsmc) {
        (SceneKind::Md, Some(md), None) => SceneBody::Md(md),
        (SceneKind::Dsmc, None, Some(dsmc)) => SceneBody::Dsmc(dsmc),
        // The validator reported every other combination.
        _ => unreachable!("scene kind and tables were validated"),
    };
    let mut notes = Vec::new();
    if file.format_version == 1 {
        let equilibration_given = text
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| {
                t.get("md")?
                    .as_table()?
                    .get("equilibration_collisions_per_particle")
                    .cloned()
            })
            .is_some();
        translate_version_1(&mut body, equilibration_given, &mut notes);
    }
    translate_scheme_names(&mut body, &mut notes);
    let mut scene = Scene {
        source_path: path.to_path_buf(),
        source_text: text.to_string(),
        seed: file.seed,
        title: file.title,
        body,
        output: file.output,
        sweep: None,
        format_version: file.format_version,
        notes,
    };
    if let Some(value) = &file.sweep {
        let engine = scene.kind().name();
        let sweep = crate::sweep::parse_sweep(value, engine).map_err(|violations| {
            ConfigError::Invalid {
                path: path.to_path_buf(),
                violations,
            }
        })?;
        let points =
            sweep
                .points(&scene.sweep_base())
                .map_err(|violations| ConfigError::Invalid {
                    path: path.to_path_buf(),
                    violations,
                })?;
        // Every point is checked as the plain scene it runs as; a violation names the point.
        let mut v = Validator::default();
        for point in &points {
            let before = v.violations.len();
            match crate::sweep::apply_point(&scene.body, point) {
                SceneBody::Md(md) => v.check_md(&md),
                SceneBody::Dsmc(dsmc) => v.check_dsmc(&dsmc),
            }
            for violation in &mut v.violations[before..] {
                violation.key = format!(
                    "sweep[{}] point {}: {}",
                    point.product,
                    point.name(),
                    violation.key
                );
            }
        }
        if !v.violations.is_empty() {
            return Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                violations: v.violations,
            });
        }
        scene.sweep = Some(sweep);
    }
    Ok(scene)
}

/// Rewrites a validated version 1 scene into the version 2 meanings (module docs), one note
/// per translated value. MD: binary collisions / N -> collisions per particle (x 2) for the run
/// length, the equilibration (given or the version 1 default of 20), the `every_tau` grid and
/// a log grid's first point of a run in collisions. DSMC: `run.collisions_per_particle` -> `run.tau`.
fn translate_version_1(body: &mut SceneBody, equilibration_given: bool, notes: &mut Vec<String>) {
    const WHY: &str = "version 2 counts both partners of each collision";
    let doubled = |notes: &mut Vec<String>, from: &str, to: &str, value: &mut f64| {
        let old = *value;
        *value = 2.0 * old;
        notes.push(format!(
            "version 1 config: {from} = {} read as {to} = {} ({WHY})",
            format_number(old),
            format_number(*value)
        ));
    };
    match body {
        SceneBody::Md(md) => {
            let run_in_collisions = md.run.collisions_per_particle.is_some();
            if let Some(c) = md.run.collisions_per_particle.as_mut() {
                doubled(
                    notes,
                    "md.run.collisions_per_particle",
                    "md.run.collisions_per_particle",
                    c,
                );
            }
            if equilibration_given {
                doubled(
                    notes,
                    "md.equilibration_collisions_per_particle",
                    "md.equilibration_collisions_per_particle",
                    &mut md.equilibration_collisions_per_particle,
                );
            } else {
                // Version 1's default was 20 binary collisions per particle: the same physics
                // as version 2's default of 40.
                md.equilibration_collisions_per_particle =
                    DEFAULT_EQUILIBRATION_COLLISIONS_PER_PARTICLE;
            }
            if let Some(mut dtau) = md.sampling.every_tau.take() {
                doubled(
                    notes,
                    "md.sampling.every_tau",
                    "md.sampling.every_collisions_per_particle",
                    &mut dtau,
                );
                md.sampling.every_collisions_per_particle = Some(dtau);
            }
            if run_in_collisions {
                if let Some(first) = md.sampling.log_first_time.as_mut() {
                    doubled(
                        notes,
                        "md.sampling.log_first_time",
                        "md.sampling.log_first_time (collisions per particle)",
                        first,
                    );
                }
            }
        }
        SceneBody::Dsmc(dsmc) => {
            if let Some(tau) = dsmc.run.collisions_per_particle.take() {
                dsmc.run.tau = Some(tau);
                notes.push(format!(
                    "version 1 config: dsmc.run.collisions_per_particle = {} read as dsmc.run.tau \
                     = {} (it meant tau of (E 36); version 2 calls it run.tau)",
                    format_number(tau),
                    format_number(tau)
                ));
            }
        }
    }
}

/// Reads the DSMC scheme's former name `"stepped"` (any format version) as `"refreshed"`, the
/// same exact scheme, with a note: it refreshes an exact majorant every `time_step` and has no
/// step error, while `"fixed_step"` is the paper's time-stepped DSMC.
fn translate_scheme_names(body: &mut SceneBody, notes: &mut Vec<String>) {
    if let SceneBody::Dsmc(dsmc) = body {
        if dsmc.scheme == DsmcScheme::Stepped {
            dsmc.scheme = DsmcScheme::Refreshed;
            notes.push(
                "dsmc.scheme = \"stepped\" read as dsmc.scheme = \"refreshed\" (its new name, \
                 same behaviour: exact, the majorant refreshed every time_step, no step error; \
                 the paper's time-stepped DSMC is scheme = \"fixed_step\")"
                    .to_string(),
            );
        }
    }
}

/// toml's messages open with "TOML parse error at line L, column C", then a source excerpt,
/// then the message: keep "(line L, column C) message" on one line.
fn toml_message(message: &str) -> String {
    let mut location = None;
    let mut parts = Vec::new();
    for line in message.lines().map(str::trim) {
        if let Some(at) = line.strip_prefix("TOML parse error at ") {
            location = Some(at.to_string());
        } else if !line.is_empty() && !is_excerpt_line(line) {
            parts.push(line);
        }
    }
    let mut text = parts.join(": ");
    if text.is_empty() {
        // toml says nothing beyond the location for some inputs (e.g. a file ending inside an
        // inline table): never print an empty reason.
        text.push_str("invalid TOML syntax");
    }
    if text.contains("number too large to fit in target type") {
        text.push_str(&format!(
            ": TOML integers are 64-bit signed, at most {}",
            i64::MAX
        ));
    }
    match location {
        Some(at) => format!("{text} ({at})"),
        None => text,
    }
}

/// The 1-based line of a toml error message ("TOML parse error at line L, column C").
fn error_line(message: &str) -> Option<usize> {
    let rest = message.split("TOML parse error at line ").nth(1)?;
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

/// The dotted key written on 1-based line `line` of `text` (`md.engine.cell_side` for
/// `cell_side = 0` below `[md.engine]`), if that line is a plain `key = value` line; a best
/// effort for messages only (quoted keys and inline tables are named as written).
fn key_at_line(text: &str, line: usize) -> Option<String> {
    let mut table = String::new();
    for (index, raw) in text.lines().enumerate() {
        let content = raw.trim();
        if index + 1 == line {
            let (key, _) = content.split_once('=')?;
            let key = key.trim();
            if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
                return None;
            }
            return Some(if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            });
        }
        if let Some(header) = content.strip_prefix('[') {
            if let Some(end) = header.find(']') {
                table = header[..end]
                    .trim_matches(|c| c == '[' || c == ' ')
                    .to_string();
            }
        }
    }
    None
}

/// A line of toml's source excerpt: `  |`, `5 | dim = 4`, or the `^^^` marker.
fn is_excerpt_line(line: &str) -> bool {
    let after_number = line
        .trim_start_matches(|c: char| c.is_ascii_digit())
        .trim_start();
    after_number.starts_with('|') || line.chars().all(|c| c == '^' || c == ' ')
}

#[derive(Default)]
struct Validator {
    violations: Vec<Violation>,
    /// The file's format_version (set before any table is checked).
    version: u32,
}

/// The run-length and sampling keys an engine accepts in a format version, and why the others
/// are refused.
struct EngineKeys {
    /// The two run-length keys (exactly one must be given).
    run: [&'static str; 2],
    /// The uniform sampling grids besides `every_time` (one key).
    grid: &'static str,
}

impl EngineKeys {
    fn of(kind: SceneKind, version: u32) -> EngineKeys {
        match (kind, version) {
            (_, 1) => EngineKeys {
                run: ["collisions_per_particle", "time"],
                grid: "every_tau",
            },
            (SceneKind::Md, _) => EngineKeys {
                run: ["collisions_per_particle", "time"],
                grid: "every_collisions_per_particle",
            },
            (SceneKind::Dsmc, _) => EngineKeys {
                run: ["tau", "time"],
                grid: "every_tau",
            },
        }
    }
}

/// Why a key is not accepted by `table` in format `version`, and what to use instead.
fn refused_key_reason(table: &str, key: &str, version: u32) -> String {
    match (table, key, version) {
        (_, "tau" | "every_collisions_per_particle", 1) => {
            format!("not in format_version 1 (set format_version = 2 to use {key}; docs/config.md)")
        }
        ("md", "tau", _) => "not in MD: MD runs are given in collisions_per_particle \
             (2 x binary collisions / N) or time; tau of (E 36) is measured by MD, not a \
             stop condition"
            .to_string(),
        ("md", "every_tau", _) => "not in MD from format_version 2: use \
             every_collisions_per_particle (2 x binary collisions / N; version 1's every_tau \
             counted binary collisions / N, so every_tau = x there is \
             every_collisions_per_particle = 2x), every_time or log_points; tau of (E 36) is \
             measured by MD, not a sampling clock"
            .to_string(),
        ("dsmc", "collisions_per_particle", _) => "not in DSMC from format_version 2: use \
             run.tau (version 1's dsmc.run.collisions_per_particle meant tau of (E 36)) or \
             run.time; collisions per particle is a DSMC output \
             (observables/tagged_collisions_per_particle)"
            .to_string(),
        ("dsmc", "every_collisions_per_particle", _) => "not in DSMC: use every_tau (tau of \
             (E 36)), every_time or log_points; collisions per particle is a DSMC output"
            .to_string(),
        _ => format!("not in {table}"),
    }
}

impl Validator {
    fn reject(&mut self, key: impl Into<String>, value: impl fmt::Display, allowed: &str) {
        self.violations.push(Violation {
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        });
    }

    /// `value` must be finite and in `(low, high]` (or `(low, inf)` with `high = None`).
    fn positive_range(&mut self, key: &str, value: f64, high: Option<f64>, allowed: &str) {
        let ok = value.is_finite() && value > 0.0 && high.is_none_or(|h| value <= h);
        if !ok {
            self.reject(key, format_number(value), allowed);
        }
    }

    fn check_file(&mut self, file: &SceneFile) {
        if !(OLDEST_FORMAT_VERSION..=FORMAT_VERSION).contains(&file.format_version) {
            self.reject(
                "format_version",
                file.format_version,
                &format!(
                    "{OLDEST_FORMAT_VERSION} or {FORMAT_VERSION} (the versions this haff reads; \
                     {FORMAT_VERSION} is current)"
                ),
            );
            // The keys' meanings depend on the version: nothing more can be checked.
            return;
        }
        self.version = file.format_version;
        match file.kind {
            SceneKind::Md => {
                if file.dsmc.is_some() {
                    self.reject(
                        "dsmc",
                        "(a table)",
                        "no [dsmc] table in a scene with kind = \"md\"",
                    );
                }
                match &file.md {
                    Some(md) => {
                        self.check_md(md);
                        self.check_md_histogram_window(md, &file.output);
                        self.check_md_vacf(md, &file.output);
                    }
                    None => self.reject("md", "(missing)", "an [md] table, since kind = \"md\""),
                }
            }
            SceneKind::Dsmc => {
                if file.md.is_some() {
                    self.reject(
                        "md",
                        "(a table)",
                        "no [md] table in a scene with kind = \"dsmc\"",
                    );
                }
                match &file.dsmc {
                    Some(dsmc) => {
                        self.check_dsmc(dsmc);
                        self.check_dsmc_histogram_window(dsmc, &file.output);
                        self.check_dsmc_vacf(dsmc, &file.output);
                    }
                    None => {
                        self.reject("dsmc", "(missing)", "a [dsmc] table, since kind = \"dsmc\"")
                    }
                }
                if file.output.trajectory.is_some() {
                    self.reject(
                        "output.trajectory",
                        "(a table)",
                        "trajectory frames only in MD scenes (kind = \"md\")",
                    );
                }
            }
        }
        self.check_output(&file.output);
        self.check_checkpoint_and_start(file);
    }

    /// `[output] checkpoint_seconds` and `[md.start]`: the start file must be an H5MD file of
    /// haff with positions and velocities of the scene's dimension, particle count and box
    /// side, and hold the frame asked for.
    fn check_checkpoint_and_start(&mut self, file: &SceneFile) {
        if let Some(s) = file.output.checkpoint_seconds {
            // Below 1e9 s (30 years): a Duration holds it.
            if !(s.is_finite() && (0.0..=1e9).contains(&s)) {
                self.reject(
                    "output.checkpoint_seconds",
                    format_number(s),
                    "a number of seconds, 0 <= checkpoint_seconds <= 1e9 (0 = no checkpoints)",
                );
            }
        }
        let Some(md) = &file.md else { return };
        let Some(start) = &md.start else { return };
        if md.trajectories > 1 {
            self.reject(
                "md.trajectories",
                md.trajectories,
                "1 with [md.start] (every trajectory would start from the same frame and, the \
                 dynamics being deterministic, repeat the first)",
            );
        }
        let from = format!("\"{}\"", start.from.display());
        match read_start_frame_shape(&start.from) {
            Err(why) => self.reject(
                "md.start.from",
                &from,
                &format!(
                    "an H5MD file of haff with /particles/all position and velocity frames \
                     ({why})"
                ),
            ),
            Ok(shape) => {
                let d = u32::from(md.dim) as usize;
                if shape.dim != d {
                    self.reject(
                        "md.start.from",
                        &from,
                        &format!(
                            "a file of dimension {d} (md.dim); this one has dimension {}",
                            shape.dim
                        ),
                    );
                }
                if shape.n_particles != md.n_particles {
                    self.reject(
                        "md.start.from",
                        &from,
                        &format!(
                            "a file of {} particles (md.n_particles); this one has {}",
                            md.n_particles, shape.n_particles
                        ),
                    );
                }
                let phi = md.packing_fraction;
                if phi > 0.0 && phi.is_finite() && md.n_particles >= 2 {
                    let side = md.dim.box_side(md.n_particles, phi, 1.0);
                    let off = shape.edges.iter().any(|&e| (e / side - 1.0).abs() > 1e-12);
                    if off || shape.edges.len() != d {
                        self.reject(
                            "md.start.from",
                            &from,
                            &format!(
                                "a file with the scene's box side {side} sigma (from md.n_particles \
                                 and md.packing_fraction); this one has box edges {:?}",
                                shape.edges
                            ),
                        );
                    }
                }
                if start.frame >= shape.frames as u64 {
                    self.reject(
                        "md.start.frame",
                        start.frame,
                        &format!(
                            "0 <= frame < {} (the frames with positions and velocities in {from})",
                            shape.frames
                        ),
                    );
                }
            }
        }
    }

    fn check_alpha(&mut self, table: &str, alpha: &AlphaList) {
        if alpha.0.is_empty() {
            self.reject(
                format!("{table}.alpha"),
                "[]",
                "at least one value, each 0 <= alpha <= 1",
            );
        }
        // Output files are named by alpha to 4 decimals (`alpha_{:.4}`): two values with the
        // same name would write to the same file. A map keeps this linear in the list length.
        let mut by_file_name: std::collections::HashMap<String, usize> =
            std::collections::HashMap::new();
        for (i, &a) in alpha.0.iter().enumerate() {
            if !(a.is_finite() && (0.0..=1.0).contains(&a)) {
                self.reject(
                    format!("{table}.alpha[{i}]"),
                    format_number(a),
                    "0 <= alpha <= 1",
                );
                continue;
            }
            let name = alpha_file_label(a);
            match by_file_name.get(&name) {
                Some(&j) if alpha.0[j] == a => self.reject(
                    format!("{table}.alpha[{i}]"),
                    format_number(a),
                    &format!("each value once (it is already in the list as {table}.alpha[{j}])"),
                ),
                Some(&j) => self.reject(
                    format!("{table}.alpha[{i}]"),
                    format_number(a),
                    &format!(
                        "a value that differs from {table}.alpha[{j}] = {} in the first 4 \
                         decimals: output files are named by alpha to 4 decimals, and both \
                         would be written as alpha_{name}",
                        alpha.0[j]
                    ),
                ),
                None => {
                    by_file_name.insert(name, i);
                }
            }
        }
    }

    /// `min <= n <= MAX_PARTICLES`: MD needs two particles to collide, DSMC's tagged particles
    /// are independent, so one is a run.
    fn check_particles(&mut self, key: &str, n: usize, min: usize) {
        if !(min..=MAX_PARTICLES).contains(&n) {
            self.reject(key, n, &format!("{min} <= N <= {MAX_PARTICLES}"));
        }
    }

    fn check_run(&mut self, kind: SceneKind, run: &RunLength) {
        let table = kind.name();
        let keys = EngineKeys::of(kind, self.version);
        let given = [
            ("collisions_per_particle", run.collisions_per_particle),
            ("tau", run.tau),
            ("time", run.time),
        ];
        let mut chosen = 0;
        for (key, value) in given {
            let Some(value) = value else { continue };
            if keys.run.contains(&key) {
                chosen += 1;
                self.positive_range(
                    &format!("{table}.run.{key}"),
                    value,
                    None,
                    "a finite number > 0",
                );
            } else {
                self.reject(
                    format!("{table}.run.{key}"),
                    format_number(value),
                    &refused_key_reason(table, key, self.version),
                );
            }
        }
        let allowed = format!("exactly one of {} or {}", keys.run[0], keys.run[1]);
        match chosen {
            1 => {}
            0 if given.iter().all(|(_, v)| v.is_none()) => {
                self.reject(format!("{table}.run"), "(neither key)", &allowed)
            }
            0 => {}
            _ => self.reject(format!("{table}.run"), "(both keys)", &allowed),
        }
    }

    fn check_sampling(&mut self, kind: SceneKind, s: &Sampling) {
        let table = kind.name();
        let keys = EngineKeys::of(kind, self.version);
        let uniform = [
            (
                "every_collisions_per_particle",
                s.every_collisions_per_particle,
            ),
            ("every_tau", s.every_tau),
        ];
        let mut chosen = usize::from(s.every_time.is_some()) + usize::from(s.log_points.is_some());
        for (key, value) in uniform {
            let Some(value) = value else { continue };
            if key == keys.grid {
                chosen += 1;
                self.positive_range(
                    &format!("{table}.sampling.{key}"),
                    value,
                    None,
                    "a finite number > 0",
                );
            } else {
                self.reject(
                    format!("{table}.sampling.{key}"),
                    format_number(value),
                    &refused_key_reason(table, key, self.version),
                );
            }
        }
        if chosen > 1 {
            self.reject(
                format!("{table}.sampling"),
                "(several grids)",
                &format!("at most one of {}, every_time, log_points", keys.grid),
            );
        }
        if let Some(x) = s.every_time {
            self.positive_range(
                &format!("{table}.sampling.every_time"),
                x,
                None,
                "a finite number > 0",
            );
        }
        if let Some(p) = s.log_points {
            if p < 2 {
                self.reject(format!("{table}.sampling.log_points"), p, "an integer >= 2");
            }
        }
        match (s.log_first_time, s.log_points) {
            (Some(t), Some(_)) => self.positive_range(
                &format!("{table}.sampling.log_first_time"),
                t,
                None,
                "a finite number > 0",
            ),
            (Some(t), None) => self.reject(
                format!("{table}.sampling.log_first_time"),
                format_number(t),
                "only together with log_points",
            ),
            _ => {}
        }
    }

    fn check_md(&mut self, md: &MdScene) {
        self.check_particles("md.n_particles", md.n_particles, 2);
        // The geometric bound only; the MD engine's own limits (largest packing fraction of its
        // lattice start, smallest box) are checked by the scene layer
        // (haff_scene::resources::check_scene), which `haff check` and `haff run` both call.
        let close = md.dim.close_packing_fraction();
        let phi = md.packing_fraction;
        if !(phi.is_finite() && phi > 0.0 && phi < close) {
            self.reject(
                "md.packing_fraction",
                format_number(phi),
                &format!(
                    "0 < phi < {close:.4} for dim = {} (close packing)",
                    u32::from(md.dim)
                ),
            );
        }
        self.check_alpha("md", &md.alpha);
        if md.trajectories == 0 {
            self.reject("md.trajectories", 0, "an integer >= 1");
        }
        let eq = md.equilibration_collisions_per_particle;
        if !(eq.is_finite() && eq >= 0.0) {
            self.reject(
                "md.equilibration_collisions_per_particle",
                format_number(eq),
                "a finite number >= 0",
            );
        }
        self.check_run(SceneKind::Md, &md.run);
        self.check_sampling(SceneKind::Md, &md.sampling);
        let obs = &md.observables;
        match (obs.msd, obs.tagged) {
            (MsdParticles::Tagged, None) => self.reject(
                "md.observables.tagged",
                "(missing)",
                "a number of tagged particles, since msd = \"tagged\"",
            ),
            (MsdParticles::Tagged, Some(k)) if k == 0 || k >= md.n_particles => self.reject(
                "md.observables.tagged",
                k,
                &format!("1 <= tagged < n_particles ({})", md.n_particles),
            ),
            (MsdParticles::None | MsdParticles::All, Some(k)) => self.reject(
                "md.observables.tagged",
                k,
                "only together with msd = \"tagged\"",
            ),
            _ => {}
        }
        if obs.homogeneity && !(2..=256).contains(&obs.coarse_grid) {
            self.reject(
                "md.observables.coarse_grid",
                obs.coarse_grid,
                "2 <= coarse_grid <= 256",
            );
        }
        let eng = &md.engine;
        if let Some(side) = eng.cell_side {
            if !(side.is_finite() && side >= 1.0) {
                self.reject(
                    "md.engine.cell_side",
                    format_number(side),
                    "a finite number >= 1 (sigma)",
                );
            }
        }
        if !(eng.tc.is_finite() && eng.tc >= 0.0) {
            self.reject(
                "md.engine.tc",
                format_number(eng.tc),
                "a finite number >= 0 (0 = off)",
            );
        }
        if !(eng.elastic_threshold.is_finite() && eng.elastic_threshold >= 0.0) {
            self.reject(
                "md.engine.elastic_threshold",
                format_number(eng.elastic_threshold),
                "a finite number >= 0 (0 = off)",
            );
        }
        if let Some(r) = eng.rescale_below {
            // The engine's smallest value is checked by the scene layer (check_scene).
            if !(r > 0.0 && r < 1.0) {
                self.reject(
                    "md.engine.rescale_below",
                    format_number(r),
                    "0 < rescale_below < 1",
                );
            }
        }
    }

    fn check_dsmc(&mut self, dsmc: &DsmcScene) {
        self.check_particles("dsmc.n_particles", dsmc.n_particles, 1);
        self.check_alpha("dsmc", &dsmc.alpha);
        match (dsmc.scheme, dsmc.time_step) {
            (DsmcScheme::Exact, Some(dt)) => self.reject(
                "dsmc.time_step",
                format_number(dt),
                "only with scheme = \"refreshed\" or \"fixed_step\" (the exact scheme has no \
                 time step)",
            ),
            (_, Some(dt)) => self.positive_range(
                "dsmc.time_step",
                dt,
                Some(1.0),
                "0 < time_step <= 1 (units of the initial mean free time)",
            ),
            (_, None) => {}
        }
        if dsmc.bath == BathDistribution::Hcs {
            self.check_hcs_bath(dsmc);
        } else if dsmc.replicas == 0 || dsmc.replicas > dsmc.n_particles {
            self.reject(
                "dsmc.replicas",
                dsmc.replicas,
                &format!("1 <= replicas <= n_particles ({})", dsmc.n_particles),
            );
        }
        self.check_run(SceneKind::Dsmc, &dsmc.run);
        self.check_sampling(SceneKind::Dsmc, &dsmc.sampling);
        // A run given in time is converted to tau with the engine's units by the scene layer's
        // resource check (crates/scene/src/resources.rs), which also counts the fit window.
        let fit = dsmc.fit_from_tau;
        // The run in tau: `run.tau` (version 2) or `run.collisions_per_particle` (version 1).
        let given_tau = match self.version {
            1 => dsmc.run.collisions_per_particle,
            _ => dsmc.run.tau,
        };
        let run_tau = given_tau.unwrap_or(f64::INFINITY);
        if !(fit.is_finite() && fit >= 0.0 && fit < run_tau) {
            let allowed = match given_tau {
                Some(c) => format!(
                    "0 <= fit_from_tau < the run length in tau ({})",
                    format_number(c)
                ),
                None => "a finite number >= 0, below the run length in tau".to_string(),
            };
            self.reject("dsmc.fit_from_tau", format_number(fit), &allowed);
        }
        match (&dsmc.sine, dsmc.method) {
            (Some(sine), DsmcMethod::Sine) => {
                self.positive_range(
                    "dsmc.sine.length_mfp",
                    sine.length_mfp,
                    None,
                    "a finite number > 0 (mean free paths)",
                );
                if sine.layers < 2 {
                    self.reject("dsmc.sine.layers", sine.layers, "an integer >= 2");
                }
                self.positive_range(
                    "dsmc.sine.amplitude",
                    sine.amplitude,
                    Some(1.0),
                    "0 < amplitude <= 1 (the density must stay >= 0)",
                );
            }
            (Some(_), DsmcMethod::Msd) => self.reject(
                "dsmc.sine",
                "(a table)",
                "only with method = \"sine\" (the MSD method has no box)",
            ),
            (None, _) => {}
        }
    }

    /// The keys `bath = "hcs"` restricts (the gas engine, `haff_dsmc::hcs_gas`).
    fn check_hcs_bath(&mut self, dsmc: &DsmcScene) {
        if dsmc.scheme != DsmcScheme::Exact {
            self.reject(
                "dsmc.scheme",
                format!("\"{}\"", dsmc.scheme.name()),
                "\"exact\" with bath = \"hcs\" (the gas engine is event-driven with an exact \
                 majorant; it has no refreshed or fixed-step variant)",
            );
        }
        if dsmc.replicas == 0 || dsmc.replicas.saturating_mul(2) > dsmc.n_particles {
            self.reject(
                "dsmc.replicas",
                dsmc.replicas,
                &format!(
                    "1 <= replicas <= n_particles / 2 ({}) with bath = \"hcs\": each replica is \
                     a gas of n_particles / replicas particles, at least 2 to collide",
                    dsmc.n_particles / 2
                ),
            );
        }
        if let Some(t) = dsmc.run.time {
            self.reject(
                "dsmc.run.time",
                format_number(t),
                "not with bath = \"hcs\": the gas's real time is measured, not prescribed; \
                 give the run length as run.tau",
            );
        }
        if let Some(dt) = dsmc.sampling.every_time {
            self.reject(
                "dsmc.sampling.every_time",
                format_number(dt),
                "not with bath = \"hcs\": the gas is sampled in tau (use every_tau)",
            );
        }
    }

    fn check_output(&mut self, output: &OutputConfig) {
        if let Some(dir) = &output.dir {
            if dir.as_os_str().is_empty() {
                self.reject("output.dir", "\"\"", "a non-empty path");
            }
        }
        if let Some(author) = &output.author {
            if author.trim().is_empty() {
                self.reject("output.author", "\"\"", "a non-empty name");
            }
        }
        if let Some(traj) = &output.trajectory {
            if traj.every_samples == 0 {
                self.reject("output.trajectory.every_samples", 0, "an integer >= 1");
            }
            if !traj.position && !traj.velocity {
                self.reject(
                    "output.trajectory",
                    "position = false, velocity = false",
                    "at least one of position or velocity (or leave out the table)",
                );
            }
        }
        if let Some(h) = &output.speed_histogram {
            if !(1..=MAX_SPEED_HISTOGRAM_BINS).contains(&h.bins) {
                self.reject(
                    "output.speed_histogram.bins",
                    h.bins,
                    &format!("an integer, 1 <= bins <= {MAX_SPEED_HISTOGRAM_BINS}"),
                );
            }
            self.positive_range(
                "output.speed_histogram.c_max",
                h.c_max,
                Some(MAX_SPEED_HISTOGRAM_C_MAX),
                &format!(
                    "0 < c_max <= {} (c = v/v0, v0 = sqrt(2T/m))",
                    format_number(MAX_SPEED_HISTOGRAM_C_MAX)
                ),
            );
            if let Some(t) = h.from_tau {
                if !(t.is_finite() && t >= 0.0) {
                    self.reject(
                        "output.speed_histogram.from_tau",
                        format_number(t),
                        "a finite number >= 0 (tau of (E 36))",
                    );
                }
            }
        }
    }

    /// `[output.vacf]` keys of every engine: the format version and the ranges of its keys.
    fn check_vacf_keys(&mut self, v: &VacfOutput) {
        if self.version == 1 {
            self.reject(
                "output.vacf",
                "(a table)",
                "not in format_version 1 (set format_version = 2 to use [output.vacf]; \
                 docs/config.md)",
            );
        }
        self.positive_range(
            "output.vacf.window_tau",
            v.window_tau,
            None,
            "a finite number > 0 (tau of (E 36)), below the run length in tau less from_tau",
        );
        self.positive_range(
            "output.vacf.origins_every_tau",
            v.origins_every_tau,
            None,
            "a finite number > 0 (tau of (E 36))",
        );
        if v.window_tau.is_finite()
            && v.origins_every_tau.is_finite()
            && v.origins_every_tau > 0.0
            && v.window_tau / v.origins_every_tau > MAX_VACF_ACTIVE_ORIGINS
        {
            self.reject(
                "output.vacf.origins_every_tau",
                format_number(v.origins_every_tau),
                &format!(
                    "window_tau / origins_every_tau <= {} (each open origin stores N x d \
                     velocities)",
                    format_number(MAX_VACF_ACTIVE_ORIGINS)
                ),
            );
        }
        if let Some(t) = v.from_tau {
            if !(t.is_finite() && t >= 0.0) {
                self.reject(
                    "output.vacf.from_tau",
                    format_number(t),
                    "a finite number >= 0 (tau of (E 36))",
                );
            }
        }
    }

    /// `from_tau` (given or defaulted: `default_note` says which) and `window_tau` inside a run
    /// of `run_tau` in tau (`what` names the run length's key).
    fn check_vacf_window(
        &mut self,
        v: &VacfOutput,
        from: f64,
        run_tau: f64,
        default_note: &str,
        what: &str,
    ) {
        if !(from.is_finite() && run_tau.is_finite()) {
            return;
        }
        if from >= run_tau {
            let given = if v.from_tau.is_some() {
                ""
            } else {
                default_note
            };
            self.reject(
                "output.vacf.from_tau",
                format!("{}{given}", format_number(from)),
                &format!(
                    "0 <= from_tau < the run length in tau{what} ({})",
                    format_number(run_tau)
                ),
            );
        } else if v.window_tau.is_finite() && v.window_tau >= run_tau - from {
            self.reject(
                "output.vacf.window_tau",
                format_number(v.window_tau),
                &format!(
                    "0 < window_tau < the run length in tau{what} less from_tau ({} - {} = {})",
                    format_number(run_tau),
                    format_number(from),
                    format_number(run_tau - from)
                ),
            );
        }
    }

    /// A log or `every_time` grid: the VACF's lags are the samples, which must be uniform in
    /// tau (`every_time` is not while the gas cools: the haff-analyze checks of the mean lags
    /// refused such a DSMC file at alpha = 0.5, tau 5 to 20, after the run). On a grid
    /// uniform in tau (DSMC `every_tau`; MD `every_collisions_per_particle`, about half of it
    /// in tau, (E 36)) the window must hold [`MIN_VACF_LAG_INTERVALS`] sampling intervals: with
    /// fewer, every origin reaches fewer than the 3 lags the Green–Kubo quadrature needs
    /// (`haff_analysis::vacf::MIN_LAGS`) and the run would record a VACF nobody can integrate.
    fn check_vacf_grid(&mut self, v: &VacfOutput, grid: SamplingGrid, table: &str, uniform: &str) {
        let spacing = match grid {
            SamplingGrid::Log { points, .. } => {
                self.reject(
                    "output.vacf",
                    format!("(a table, with {table}.sampling.log_points = {points})"),
                    &format!(
                        "a sampling grid uniform in tau ({table}.sampling.{uniform}): the VACF's \
                         lags are the run's samples"
                    ),
                );
                return;
            }
            SamplingGrid::EveryTime(dt) => {
                // Uniform in time is not uniform in tau while the gas cools (dtau/dt falls as
                // sqrt(T(t))): one lag index is a different tau lag for each origin, so the
                // per-lag average mixes lags (biased where C is curved) and, over a long run,
                // the mean lags stop increasing and haff-analyze refuses the whole file.
                self.reject(
                    "output.vacf",
                    format!(
                        "(a table, with {table}.sampling.every_time = {})",
                        format_number(dt)
                    ),
                    &format!(
                        "a sampling grid uniform in tau ({table}.sampling.{uniform}): with \
                         every_time one lag index is a different lag in tau for each origin \
                         while the gas cools"
                    ),
                );
                return;
            }
            SamplingGrid::EveryTau(x) => Some((
                x,
                format!("{table}.sampling.every_tau = {}", format_number(x)),
            )),
            SamplingGrid::EveryCollisionsPerParticle(c) => Some((
                0.5 * c,
                format!(
                    "{table}.sampling.every_collisions_per_particle = {}, about {} in tau",
                    format_number(c),
                    format_number(0.5 * c)
                ),
            )),
        };
        if let Some((h, what)) = spacing {
            let need = MIN_VACF_LAG_INTERVALS * h;
            if h.is_finite()
                && h > 0.0
                && v.window_tau.is_finite()
                && v.window_tau < need * (1.0 - 1e-9)
            {
                self.reject(
                    "output.vacf.window_tau",
                    format_number(v.window_tau),
                    &format!(
                        "window_tau >= {} sampling intervals in tau ({what}: >= {}): the \
                         Green-Kubo integral needs lag 0 and at least two more; raise window_tau \
                         or sample more often",
                        format_number(MIN_VACF_LAG_INTERVALS),
                        format_number(need)
                    ),
                );
            }
        }
    }

    /// `[output.vacf]` of an MD scene: a uniform grid, and with a run given in collisions per
    /// particle `from_tau` and `window_tau` inside the run (about half the collisions per
    /// particle in tau, as for the speed histogram; a run in `time` is not bounded here).
    fn check_md_vacf(&mut self, md: &MdScene, output: &OutputConfig) {
        let Some(v) = &output.vacf else { return };
        self.check_vacf_keys(v);
        self.check_vacf_grid(v, md.sampling_grid(), "md", "every_collisions_per_particle");
        if let Some(cpp) = md.run.collisions_per_particle {
            self.check_vacf_window(
                v,
                v.md_from_tau(),
                0.5 * cpp,
                " (the MD default; set from_tau lower or run longer)",
                ", about half of md.run.collisions_per_particle",
            );
        }
    }

    /// `[output.vacf]` of a DSMC scene: a prescribed bath, a uniform grid, `from_tau` and
    /// `window_tau` inside the run.
    fn check_dsmc_vacf(&mut self, dsmc: &DsmcScene, output: &OutputConfig) {
        let Some(v) = &output.vacf else { return };
        self.check_vacf_keys(v);
        if dsmc.bath == BathDistribution::Hcs {
            self.reject(
                "output.vacf",
                "(a table, with dsmc.bath = \"hcs\")",
                "only with bath = \"first_sonine\" or \"maxwellian\" (not supported by the \
                 gas engine)",
            );
        }
        self.check_vacf_grid(v, dsmc.sampling_grid(), "dsmc", "every_tau");
        if let Some(run) = dsmc.run.tau {
            self.check_vacf_window(v, v.dsmc_from_tau(dsmc), run, " (dsmc.fit_from_tau)", "");
        }
    }

    /// `[output.speed_histogram]` of an MD scene whose run is given in collisions per
    /// particle: `from_tau` (given or its default) below the run length in tau, which is about
    /// half the collisions per particle (`2 x binary collisions / N`; (E 36) counts binary
    /// collisions, version 1's `run.collisions_per_particle` counted them too). A later
    /// `from_tau` would leave the histogram empty, which the run would only find at its end.
    /// A run given in `time` is not bounded here (its length in tau is measured).
    fn check_md_histogram_window(&mut self, md: &MdScene, output: &OutputConfig) {
        let Some(h) = &output.speed_histogram else {
            return;
        };
        let Some(cpp) = md.run.collisions_per_particle else {
            return;
        };
        let run_tau = match self.version {
            1 => cpp,
            _ => 0.5 * cpp,
        };
        let t = h.md_from_tau();
        if t.is_finite() && cpp.is_finite() && t >= run_tau {
            let given = if h.from_tau.is_some() {
                ""
            } else {
                " (the MD default; set from_tau lower or run longer)"
            };
            self.reject(
                "output.speed_histogram.from_tau",
                format!("{}{given}", format_number(t)),
                &format!(
                    "0 <= from_tau < the run length in tau, about half of md.run.\
                     collisions_per_particle ({})",
                    format_number(run_tau)
                ),
            );
        }
    }

    /// `[output.speed_histogram]` of a DSMC scene: `from_tau` inside its run, and the
    /// histograms of all replicas within [`MAX_SPEED_HISTOGRAM_CELLS`].
    fn check_dsmc_histogram_window(&mut self, dsmc: &DsmcScene, output: &OutputConfig) {
        let Some(h) = &output.speed_histogram else {
            return;
        };
        // One histogram per replica, 8 bytes per bin, in memory until the end of the run.
        let cells = (h.bins as u128) * (dsmc.replicas as u128);
        if h.bins >= 1 && cells > MAX_SPEED_HISTOGRAM_CELLS as u128 {
            self.reject(
                "output.speed_histogram.bins",
                h.bins,
                &format!(
                    "bins x dsmc.replicas ({}) <= {MAX_SPEED_HISTOGRAM_CELLS} (one histogram per \
                     replica, 8 bytes a bin)",
                    dsmc.replicas
                ),
            );
        }
        let Some(t) = h.from_tau else { return };
        let given_tau = match self.version {
            1 => dsmc.run.collisions_per_particle,
            _ => dsmc.run.tau,
        };
        if let Some(run) = given_tau {
            if t.is_finite() && t >= run {
                self.reject(
                    "output.speed_histogram.from_tau",
                    format_number(t),
                    &format!(
                        "0 <= from_tau < the run length in tau ({})",
                        format_number(run)
                    ),
                );
            }
        }
    }
}

/// What [`read_start_frame_shape`] finds in a start file.
struct StartShape {
    dim: usize,
    n_particles: usize,
    edges: Vec<f64>,
    /// Frames holding both positions and velocities.
    frames: usize,
}

/// The shape of `/particles/all` in a start file, or why it cannot serve as one.
fn read_start_frame_shape(path: &Path) -> Result<StartShape, String> {
    use crate::h5md::H5mdReader;
    let reader = H5mdReader::open(path).map_err(|e| e.to_string())?;
    let edges = reader.box_edges("all").map_err(|e| e.to_string())?;
    let position = reader
        .particle_frames("all", "position")
        .map_err(|e| e.to_string())?;
    let velocity = reader
        .particle_frames("all", "velocity")
        .map_err(|e| e.to_string())?;
    let [np, n, d] = position.shape();
    let [nv, n2, d2] = velocity.shape();
    if (n, d) != (n2, d2) {
        return Err(format!(
            "positions are {n} x {d} but velocities {n2} x {d2} per frame"
        ));
    }
    Ok(StartShape {
        dim: d,
        n_particles: n,
        edges,
        frames: np.min(nv),
    })
}

/// Checks that `dir` could be created and written: it is a directory or can be made one below
/// its nearest existing ancestor, and that ancestor accepts a new file. Leaves nothing behind.
pub fn check_output_writable(dir: &Path) -> Result<(), Violation> {
    let violation = |allowed: String| Violation {
        key: "output.dir".to_string(),
        value: format!("\"{}\"", dir.display()),
        allowed,
    };
    let mut ancestor = dir;
    loop {
        if ancestor.exists() {
            break;
        }
        match ancestor.parent() {
            Some(p) if !p.as_os_str().is_empty() => ancestor = p,
            _ => {
                ancestor = Path::new(".");
                break;
            }
        }
    }
    if !ancestor.is_dir() {
        return Err(violation(format!(
            "a directory path ({} exists and is not a directory)",
            ancestor.display()
        )));
    }
    let probe = ancestor.join(format!(".haff-write-probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(violation(format!(
            "a writable location ({} does not accept new files: {e})",
            ancestor.display()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene, ConfigError> {
        parse_scene(Path::new("test.toml"), text)
    }

    const MD: &str = r#"
format_version = 2
kind = "md"
[md]
dim = 2
n_particles = 100
packing_fraction = 0.01
alpha = 0.9
run = { collisions_per_particle = 5 }
"#;

    #[test]
    fn minimal_md_scene_gets_the_documented_defaults() {
        let scene = parse(MD).expect("valid");
        assert_eq!(scene.seed, DEFAULT_SEED);
        let SceneBody::Md(md) = &scene.body else {
            panic!("md scene expected")
        };
        assert_eq!(md.alpha.0, vec![0.9]);
        assert_eq!(md.trajectories, 1);
        assert_eq!(md.equilibration_collisions_per_particle, 40.0);
        assert_eq!(
            md.sampling_grid(),
            SamplingGrid::EveryCollisionsPerParticle(DEFAULT_EVERY_COLLISIONS_PER_PARTICLE)
        );
        assert_eq!(scene.format_version, 2);
        assert!(scene.notes.is_empty());
        assert_eq!(scene.output_dir(None), Path::new("runs/test"));
        assert_eq!(
            scene.output_dir(Some(Path::new("elsewhere"))),
            Path::new("elsewhere")
        );
    }

    #[test]
    fn integer_alpha_is_accepted() {
        let text = MD.replace("alpha = 0.9", "alpha = [1, 0.5]");
        let scene = parse(&text).expect("valid");
        let SceneBody::Md(md) = &scene.body else {
            panic!()
        };
        assert_eq!(md.alpha.0, vec![1.0, 0.5]);
    }

    #[test]
    fn every_violation_is_reported_at_once() {
        let text = MD
            .replace("alpha = 0.9", "alpha = [0.9, 1.5]")
            .replace("n_particles = 100", "n_particles = 1");
        let Err(ConfigError::Invalid { violations, .. }) = parse(&text) else {
            panic!("expected invalid")
        };
        let keys: Vec<&str> = violations.iter().map(|v| v.key.as_str()).collect();
        assert_eq!(keys, vec!["md.n_particles", "md.alpha[1]"]);
    }

    #[test]
    fn unknown_key_names_its_path() {
        let text = MD.replace("dim = 2", "dim = 2\nalpah = 0.3");
        let Err(ConfigError::Parse { key, message, .. }) = parse(&text) else {
            panic!("expected parse error")
        };
        assert!(key.starts_with("md"), "{key}");
        assert!(message.contains("unknown field `alpah`"), "{message}");
    }

    #[test]
    fn syntax_errors_get_a_reason_and_the_key_of_their_line() {
        // toml reports no reason for a file ending inside an inline table (found by the fuzz
        // test): the message must still say what is wrong, and where.
        let text = "format_version = 2\nkind = \"md\"\n[md]\nrun = { time =";
        let Err(ConfigError::Parse { key, message, .. }) = parse(text) else {
            panic!("expected a parse error")
        };
        assert_eq!(key, "md.run");
        assert_eq!(message, "invalid TOML syntax (line 4, column 15)");
        // An integer beyond 64 bits fails in the TOML parser, before serde knows the key.
        let text = MD.replace("n_particles = 100", "n_particles = 18446744073709551616");
        let Err(ConfigError::Parse { key, message, .. }) = parse(&text) else {
            panic!("expected a parse error")
        };
        assert_eq!(key, "md.n_particles");
        assert!(message.contains("at most 9223372036854775807"), "{message}");
    }

    #[test]
    fn alpha_range_includes_zero_and_file_names_must_differ() {
        let ok = MD.replace("alpha = 0.9", "alpha = [0, 1, 0.7, 0.7001]");
        assert!(parse(&ok).is_ok());
        let text = MD.replace("alpha = 0.9", "alpha = [0.7, 0.70001, -0.0, 0, 0.69996]");
        let Err(ConfigError::Invalid { violations, .. }) = parse(&text) else {
            panic!("expected invalid")
        };
        let found: Vec<(&str, &str)> = violations
            .iter()
            .map(|v| (v.key.as_str(), v.value.as_str()))
            .collect();
        // 0.70001 and 0.69996 both round to 0.7000; -0 and 0 are one value.
        assert_eq!(
            found,
            vec![
                ("md.alpha[1]", "0.70001"),
                ("md.alpha[3]", "0"),
                ("md.alpha[4]", "0.69996")
            ]
        );
        assert!(violations[0].allowed.contains("md.alpha[0] = 0.7"));
        assert!(violations[0].allowed.contains("alpha_0.7000"));
        assert!(violations[1].allowed.contains("each value once"));
        for bad in ["-0.1", "nan", "inf", "1.0000000000000002"] {
            let text = MD.replace("alpha = 0.9", &format!("alpha = {bad}"));
            let Err(ConfigError::Invalid { violations, .. }) = parse(&text) else {
                panic!("{bad}: expected invalid")
            };
            assert_eq!(violations[0].allowed, "0 <= alpha <= 1", "{bad}");
        }
    }

    #[test]
    fn numbers_are_shown_readably() {
        assert_eq!(format_number(1e-300), "1e-300");
        assert_eq!(format_number(0.05), "0.05");
        assert_eq!(format_number(-3.0), "-3");
        assert_eq!(format_number(250000.0), "250000");
        assert_eq!(format_number(1e300), "1e300");
        assert_eq!(format_number(f64::NAN), "NaN");
    }

    #[test]
    fn load_scene_reads_at_most_the_config_bound() {
        // Regression: `haff check /dev/zero` read until memory ran out.
        if Path::new("/dev/zero").exists() {
            let err = load_scene(Path::new("/dev/zero")).expect_err("not a config");
            assert!(matches!(err, ConfigError::TooLarge { .. }), "{err}");
            assert!(err.to_string().contains("at most 1048576 bytes"), "{err}");
        }
        let dir = tempfile::tempdir().expect("tempdir");
        let binary = dir.path().join("binary.toml");
        std::fs::write(&binary, [0xff, 0xfe, b'\n']).expect("write");
        let err = load_scene(&binary).expect_err("not UTF-8");
        assert!(err.to_string().contains("not UTF-8 text"), "{err}");
        let good = dir.path().join("good.toml");
        std::fs::write(&good, MD).expect("write");
        assert!(load_scene(&good).is_ok());
    }

    const DSMC: &str = r#"
format_version = 2
kind = "dsmc"
[dsmc]
dim = 3
method = "msd"
alpha = 0.9
run = { tau = 20 }
"#;

    /// Version 1 files keep their physics: MD's binary-collision counts are doubled into
    /// collisions per particle, DSMC's `run.collisions_per_particle` (which meant tau) becomes
    /// `run.tau`, and every translation is a note. The paper's fig4 run of "40" (version 1)
    /// is 80 collisions per particle.
    #[test]
    fn version_1_files_are_translated_with_notes() {
        let v1 = MD
            .replace("format_version = 2", "format_version = 1")
            .replace(
                "collisions_per_particle = 5",
                "collisions_per_particle = 40",
            )
            + "equilibration_collisions_per_particle = 20\nsampling = { every_tau = 0.1 }\n";
        let scene = parse(&v1).expect("a valid version 1 file");
        let SceneBody::Md(md) = &scene.body else {
            panic!("md")
        };
        assert_eq!(scene.format_version, 1);
        assert_eq!(md.run.collisions_per_particle, Some(80.0));
        assert_eq!(md.equilibration_collisions_per_particle, 40.0);
        assert_eq!(md.sampling.every_tau, None);
        assert_eq!(
            md.sampling_grid(),
            SamplingGrid::EveryCollisionsPerParticle(0.2)
        );
        assert_eq!(scene.notes.len(), 3, "{:?}", scene.notes);
        assert_eq!(
            scene.notes[0],
            "version 1 config: md.run.collisions_per_particle = 40 read as \
             md.run.collisions_per_particle = 80 (version 2 counts both partners of each \
             collision)"
        );
        assert!(scene.notes[2].contains(
            "md.sampling.every_tau = 0.1 read as md.sampling.every_collisions_per_particle = 0.2"
        ));
        // The version 1 default equilibration (20 binary collisions / N) is version 2's 40.
        let scene = parse(&MD.replace("format_version = 2", "format_version = 1")).expect("v1");
        let SceneBody::Md(md) = &scene.body else {
            panic!("md")
        };
        assert_eq!(md.equilibration_collisions_per_particle, 40.0);
        assert_eq!(md.run.collisions_per_particle, Some(10.0));
        // A log grid's first point of a run in collisions is in collisions too.
        let log = MD.replace("format_version = 2", "format_version = 1")
            + "sampling = { log_points = 10, log_first_time = 0.5 }\n";
        let SceneBody::Md(md) = parse(&log).expect("v1").body else {
            panic!("md")
        };
        assert_eq!(md.sampling.log_first_time, Some(1.0));
        // DSMC: the key that meant tau.
        let v1 = DSMC
            .replace("format_version = 2", "format_version = 1")
            .replace(
                "run = { tau = 20 }",
                "run = { collisions_per_particle = 20 }\nfit_from_tau = 4",
            );
        let scene = parse(&v1).expect("a valid version 1 DSMC file");
        let SceneBody::Dsmc(dsmc) = &scene.body else {
            panic!("dsmc")
        };
        assert_eq!(dsmc.run.tau, Some(20.0));
        assert_eq!(dsmc.run.collisions_per_particle, None);
        assert_eq!(
            dsmc.sampling_grid(),
            SamplingGrid::EveryTau(DEFAULT_EVERY_TAU)
        );
        assert_eq!(scene.notes.len(), 1);
        assert!(scene.notes[0]
            .contains("dsmc.run.collisions_per_particle = 20 read as dsmc.run.tau = 20"));
        // A version 2 file is read as written, without notes.
        let scene = parse(DSMC).expect("v2");
        assert!(scene.notes.is_empty());
    }

    /// `scheme = "stepped"`, the former name of the exact refreshed scheme, is read as
    /// `"refreshed"` with one note, in either format version; `"refreshed"` and `"fixed_step"`
    /// are read as written without notes, with the default step if none is given.
    #[test]
    fn the_former_scheme_name_is_read_as_refreshed_with_a_note() {
        for version in ["format_version = 2", "format_version = 1"] {
            let text = DSMC.replace("format_version = 2", version).replace(
                "run = { tau = 20 }",
                if version.ends_with('1') {
                    "run = { collisions_per_particle = 20 }"
                } else {
                    "run = { tau = 20 }"
                },
            ) + "scheme = \"stepped\"\ntime_step = 0.1\n";
            let scene = parse(&text).expect("valid");
            let SceneBody::Dsmc(dsmc) = &scene.body else {
                panic!("dsmc")
            };
            assert_eq!(dsmc.scheme, DsmcScheme::Refreshed);
            assert_eq!(dsmc.scheme_time_step(), Some(0.1));
            // Version 1 also translates its run length.
            assert!(
                scene.notes.len() == 1 + usize::from(version.ends_with('1')),
                "{:?}",
                scene.notes
            );
            assert!(scene
                .notes
                .last()
                .expect("a note")
                .starts_with("dsmc.scheme = \"stepped\" read as dsmc.scheme = \"refreshed\""));
        }
        for (name, scheme) in [
            ("refreshed", DsmcScheme::Refreshed),
            ("fixed_step", DsmcScheme::FixedStep),
        ] {
            let scene =
                parse(&(DSMC.to_string() + &format!("scheme = \"{name}\"\n"))).expect("valid");
            let SceneBody::Dsmc(dsmc) = &scene.body else {
                panic!("dsmc")
            };
            assert_eq!(dsmc.scheme, scheme);
            assert_eq!(dsmc.scheme.name(), name);
            assert_eq!(dsmc.scheme_time_step(), Some(DEFAULT_DSMC_TIME_STEP));
            assert!(scene.notes.is_empty());
        }
    }

    /// Version 2 refuses the keys whose meaning changed, naming the key and what to use.
    #[test]
    fn version_2_refuses_keys_of_the_other_engine() {
        let refused = |text: &str| -> Vec<Violation> {
            match parse(text) {
                Err(ConfigError::Invalid { violations, .. }) => violations,
                other => panic!("expected invalid, got {other:?}"),
            }
        };
        let v = refused(&DSMC.replace(
            "run = { tau = 20 }",
            "run = { collisions_per_particle = 20 }",
        ));
        assert_eq!(v[0].key, "dsmc.run.collisions_per_particle");
        assert!(v[0].allowed.contains("use run.tau"), "{}", v[0].allowed);
        assert_eq!(v.len(), 1, "{v:?}");
        let v = refused(&(MD.to_string() + "sampling = { every_tau = 0.1 }\n"));
        assert_eq!(v[0].key, "md.sampling.every_tau");
        assert!(
            v[0].allowed.contains("use every_collisions_per_particle"),
            "{}",
            v[0].allowed
        );
        let v = refused(&MD.replace("collisions_per_particle = 5", "tau = 5"));
        assert_eq!(v[0].key, "md.run.tau");
        assert!(
            v[0].allowed.contains("collisions_per_particle"),
            "{}",
            v[0].allowed
        );
        let v =
            refused(&(DSMC.to_string() + "sampling = { every_collisions_per_particle = 0.1 }\n"));
        assert_eq!(v[0].key, "dsmc.sampling.every_collisions_per_particle");
        assert!(v[0].allowed.contains("use every_tau"), "{}", v[0].allowed);
        // Version 2 keys in a version 1 file.
        let v = refused(&DSMC.replace("format_version = 2", "format_version = 1"));
        assert_eq!(v[0].key, "dsmc.run.tau");
        assert!(
            v[0].allowed.contains("format_version = 2"),
            "{}",
            v[0].allowed
        );
        // Version 3 and later are refused.
        let v = refused(&MD.replace("format_version = 2", "format_version = 3"));
        assert_eq!(v[0].key, "format_version");
        assert_eq!(
            v[0].allowed,
            "1 or 2 (the versions this haff reads; 2 is current)"
        );
    }

    #[test]
    fn writable_probe_rejects_a_file_as_directory() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("plain");
        std::fs::write(&file, b"x").expect("write");
        assert!(check_output_writable(&file.join("sub")).is_err());
        assert!(check_output_writable(&dir.path().join("new/deeper")).is_ok());
        // The probe leaves nothing behind.
        let left: Vec<_> = std::fs::read_dir(dir.path()).expect("read").collect();
        assert_eq!(left.len(), 1);
    }
}
