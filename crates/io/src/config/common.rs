//! Keys shared by the engines' tables: alpha lists, run lengths, sampling grids.

use super::*;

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
    pub(crate) fn grid_or(&self, default: SamplingGrid) -> SamplingGrid {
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

/// `[md.rough]` and `[dsmc.rough]`: rough particles, whose collisions exchange energy between
/// translation and rotation (docs/kinetic_theory.md §9, docs/config.md "Rough particles").
/// Absent: smooth particles (no rotation stored, none computed).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RoughConfig {
    /// Tangential restitution in `[-1, 1]` (required): `-1` smooth (the rotation decouples),
    /// `+1` perfectly rough (the tangential contact velocity is reversed).
    pub beta: f64,
    /// Reduced moment of inertia `4 I/(m sigma^2)`: default the uniform solid's (1/2 disks,
    /// 2/5 spheres); `0 < kappa <= 1` for disks (a ring), `<= 2/3` for spheres (a thin shell).
    #[serde(default)]
    pub kappa: Option<f64>,
    /// `T_rot/T_tr` at the start (Maxwellian spins at that temperature), `0 <= start_ratio
    /// <= 1e6` (default 1, equipartition).
    #[serde(default = "one")]
    pub start_ratio: f64,
    /// MD mixtures: the tangential restitution of unlike pairs (default `beta`); only with
    /// `[[md.species]]` (each species' `kappa` is in its table).
    #[serde(default)]
    pub beta0: Option<f64>,
}

fn one() -> f64 {
    1.0
}

impl RoughConfig {
    /// `kappa`, or the uniform solid particle's in `dim`.
    pub fn kappa_or_default(&self, dim: Dim) -> f64 {
        self.kappa
            .unwrap_or_else(|| haff_theory::rough::kappa_uniform(dim))
    }
}
