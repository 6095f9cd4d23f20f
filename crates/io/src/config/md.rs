//! `[md]`: the MD scene, its start, observables and engine options.

use super::*;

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
    /// `[[md.species]]`: several species (a mixture, or a few intruders in a gas); empty:
    /// one species of mass 1 and diameter 1. Particle ids are given in blocks, in the order of
    /// the tables.
    #[serde(default)]
    pub species: Vec<SpeciesConfig>,
    /// Restitution of unlike pairs (two different species), in `[0, 1]`; only with
    /// `[[md.species]]`; default: `alpha`, which is the restitution of like pairs.
    #[serde(default)]
    pub alpha0: Option<f64>,
    /// `[md.rough]`: rough particles (one species); absent: smooth.
    #[serde(default)]
    pub rough: Option<RoughConfig>,
}

/// `[[md.species]]`: one species of an MD mixture.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpeciesConfig {
    /// Name (files and reports), unique, letters, digits and `_` (it names H5MD groups).
    pub name: String,
    /// Number of particles of the species (`>= 1`); give this or `fraction`.
    #[serde(default)]
    pub count: Option<usize>,
    /// Number fraction of the species, in `(0, 1]`: `count = round(fraction n_particles)`;
    /// give this or `count`.
    #[serde(default)]
    pub fraction: Option<f64>,
    /// Mass in units of `m` (default 1), `> 0`.
    #[serde(default = "unit")]
    pub mass: f64,
    /// Diameter in units of `sigma` (default 1), `> 0`.
    #[serde(default = "unit")]
    pub diameter: f64,
    /// Rough particles: the species' reduced moment of inertia (default `[md.rough] kappa`,
    /// else the uniform solid's); only with `[md.rough]`.
    #[serde(default)]
    pub kappa: Option<f64>,
}

fn unit() -> f64 {
    1.0
}

impl MdScene {
    /// The particle count of each species (`count`, or `round(fraction N)`), in table order;
    /// empty for one species. Validation checks that they add up to `n_particles`.
    pub fn species_counts(&self) -> Vec<usize> {
        self.species
            .iter()
            .map(|s| match (s.count, s.fraction) {
                (Some(c), _) => c,
                (None, Some(f)) if f.is_finite() && f > 0.0 => {
                    (f * self.n_particles as f64).round() as usize
                }
                _ => 0,
            })
            .collect()
    }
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

pub(crate) fn default_coarse_grid() -> usize {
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

pub(crate) fn one() -> usize {
    1
}

/// Default MD equilibration, collisions per particle (`2 x binary collisions / N`).
pub const DEFAULT_EQUILIBRATION_COLLISIONS_PER_PARTICLE: f64 = 40.0;

pub(crate) fn default_equilibration() -> f64 {
    DEFAULT_EQUILIBRATION_COLLISIONS_PER_PARTICLE
}
