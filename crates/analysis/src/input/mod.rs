//! Reading haff run files (H5MD, written by `haff run`) into memory, checking that they belong
//! together, and grouping them by restitution coefficient.
//!
//! What is read (see `crates/scene/src/md_run/` and `crates/scene/src/dsmc_run.rs`):
//!
//! - MD (`/parameters@kind = "md"`), one file per (alpha, trajectory): parameters `dim`,
//!   `n_particles`, `packing_fraction`, `number_density`, `alpha`, `trajectory`,
//!   `trajectory_seed`, `contact_value` (g_e), `nu0_initial` (nu0 of (E 35) at T(0) = 1),
//!   `equilibration_collisions_per_particle`, all required (a missing one is an error naming
//!   the file and the attribute: none has a default that could pass for a measurement);
//!   observables `temperature` (T(0) = 1) and `msd` (sigma^2) are required,
//!   `ln_temperature` (`ln(T/T(0))`, exact where T underflows an f64; used instead of
//!   `ln(temperature)` when present, and checked against it where T is a normal f64),
//!   `tau` ((E 36)) and `homogeneity/*` are optional.
//! - DSMC (`/parameters@kind = "dsmc"`, or older files without `kind` but with
//!   `/parameters@method` = "msd" or "sine"), one file per alpha: parameters `alpha`, `dim`,
//!   `method`, `bath`, `n_particles`, `replicas`, `number_density`, `nu0_initial`, and for the
//!   sine method `sine_reduced_wave_number` (k of (E 42)), all required; optional
//!   `sine_wave_number`, `fit_from_tau` and the writer's fit `d_star` with
//!   `d_star_std_error`; observables `tau` and `msd/replicas` (reduced length^2, (E 36)) or
//!   `sine/amplitude/replicas` (units of n0), `tagged_collisions_per_particle`.
//! - Both, optional: the velocity autocorrelation `/vacf/*` with its `vacf_*` parameters
//!   (`[output.vacf]`; read and checked by [`crate::vacf::read`]; a malformed `/vacf` costs
//!   the file only its Green–Kubo D*, and the group's notes say why).
//! - Both: `/parameters@outcome` ("completed", or a typed stop "inelastic_collapse",
//!   "no_progress", "resource_bound", "float_range", or "at_rest", with `outcome_message`; the
//!   file then holds the samples up to the stop). Files written before the attribute existed have none: their outcome is
//!   [`Outcome::Unknown`], reported in the group's notes, not an error.
//! - `summary.json` beside the files, if present, for the CPU cost: per MD trajectory and per
//!   DSMC alpha `cpu_seconds` (real CPU time: the trajectory's thread, the DSMC process over
//!   the alpha's run), never `wall_seconds`, which is not CPU time (summaries written before
//!   the MD trajectories recorded `cpu_seconds` have none: their cost is counted in collisions). When the CPU time is not known, the reason is
//!   kept ([`MdTrajectory::cpu_seconds`]) and the cost is counted in collisions.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use haff_io::h5md::{H5mdError, H5mdReader, TimeSeries};
use haff_theory::Dim;

use crate::error::{AnalysisError, Duplicate, Mismatch, Result};

/// What kind of run a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Event-driven molecular dynamics (`haff run`, kind = "md").
    Md,
    /// DSMC of the Boltzmann-Lorentz equation (kind = "dsmc").
    Dsmc,
}

impl Kind {
    /// "md" or "dsmc".
    pub fn name(self) -> &'static str {
        match self {
            Kind::Md => "md",
            Kind::Dsmc => "dsmc",
        }
    }
}

/// The DSMC method of a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DsmcMethod {
    /// Mean-square displacement (E 38).
    Msd,
    /// Decay of a sine perturbation (E 41)-(E 44).
    Sine,
}

/// The typed stops a run file may record in `/parameters@outcome`.
/// `at_rest` (every particle stopped before the end: `T = 0`) ends a trajectory early too, so
/// it is treated like a stop.
pub const STOP_OUTCOMES: [&str; 5] = [
    "inelastic_collapse",
    "no_progress",
    "resource_bound",
    "float_range",
    "at_rest",
];

/// How the run of a file ended (`/parameters@outcome`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// "completed": the run reached its end.
    Completed,
    /// A typed stop (one of [`STOP_OUTCOMES`]); the file holds the samples up to it.
    Stopped {
        /// The stop's name.
        kind: String,
        /// `/parameters@outcome_message`, if written.
        message: Option<String>,
    },
    /// No `outcome` attribute (a file written before it existed).
    Unknown,
}

impl Outcome {
    /// "completed", the stop's name, or "unknown".
    pub fn name(&self) -> &str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Stopped { kind, .. } => kind,
            Outcome::Unknown => "unknown",
        }
    }

    /// True for a typed stop.
    pub fn is_stop(&self) -> bool {
        matches!(self, Outcome::Stopped { .. })
    }

    /// The stop's message, if any.
    pub fn message(&self) -> Option<&str> {
        match self {
            Outcome::Stopped { message, .. } => message.as_deref(),
            _ => None,
        }
    }
}

/// Reads `/parameters@outcome` (and `outcome_message`).
fn outcome_of(reader: &H5mdReader) -> Result<Outcome> {
    match reader.parameter_str("outcome") {
        Ok(o) if o == "completed" => Ok(Outcome::Completed),
        Ok(o) if STOP_OUTCOMES.contains(&o.as_str()) => Ok(Outcome::Stopped {
            kind: o,
            message: opt(reader.parameter_str("outcome_message"))?,
        }),
        Ok(o) => Err(data_err(
            reader.path(),
            param_object("outcome"),
            format!(
                "unknown value {o:?} (allowed: \"completed\", {})",
                STOP_OUTCOMES
                    .iter()
                    .map(|s| format!("{s:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
        Err(H5mdError::NotFound { .. }) => Ok(Outcome::Unknown),
        Err(e) => Err(e.into()),
    }
}

/// An optional attribute: absent is `None`, any other failure (wrong type, ...) an error.
fn opt<T>(r: std::result::Result<T, H5mdError>) -> Result<Option<T>> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(H5mdError::NotFound { .. }) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

/// The homogeneity series of one MD trajectory (Sec. IV of the paper; dimensionless), as
/// written by `haff_md::observables::CoarseGrid`.
#[derive(Clone, Debug)]
pub struct HomogeneitySeries {
    /// Relative rms of the coarse-grained density.
    pub density_rms: Vec<f64>,
    /// Its value for an ideal (uncorrelated, uniform) gas with the same occupancy.
    pub density_rms_ideal: Vec<f64>,
    /// Coarse-grained flow kinetic energy over thermal energy.
    pub flow_energy_ratio: Vec<f64>,
    /// Its ideal-gas value.
    pub flow_energy_ratio_ideal: Vec<f64>,
}

/// One MD trajectory.
#[derive(Clone, Debug)]
pub struct MdTrajectory {
    /// The file.
    pub path: PathBuf,
    /// Restitution coefficient.
    pub alpha: f64,
    /// Spatial dimension.
    pub dim: Dim,
    /// Number of particles N.
    pub n_particles: i64,
    /// Packing fraction phi.
    pub packing_fraction: f64,
    /// Number density n (sigma^-d).
    pub number_density: f64,
    /// Contact value g_e of the pair correlation (E 45)-(E 46).
    pub contact_value: f64,
    /// nu0 (E 35) at T(0) = 1 (Boltzmann), 1/time.
    pub nu0_initial: f64,
    /// Elastic equilibration before alpha was switched on, collisions per particle.
    pub equilibration_collisions_per_particle: f64,
    /// Trajectory index within its alpha.
    pub trajectory: i64,
    /// The trajectory's RNG seed (identifies the run).
    pub trajectory_seed: String,
    /// Collisions since the switch-on, per sample.
    pub step: Vec<i64>,
    /// Real time since the switch-on, sigma sqrt(m/T(0)).
    pub time: Vec<f64>,
    /// `ln(T/T(0))` per sample: from `observables/ln_temperature` if the file has it (exact
    /// where T underflows an f64), else `ln` of `observables/temperature`.
    pub ln_temperature: Vec<f64>,
    /// Which dataset `ln_temperature` came from: "ln_temperature" or "temperature".
    pub temperature_source: &'static str,
    /// Mean-square displacement since the switch-on, sigma^2.
    pub msd: Vec<f64>,
    /// Reduced time tau (E 36) (from the file's `tau`, else integrated here from T).
    pub tau: Vec<f64>,
    /// Homogeneity indicators, if recorded.
    pub homogeneity: Option<HomogeneitySeries>,
    /// The velocity autocorrelation of `[output.vacf]` (`/vacf`), if recorded
    /// ([`crate::vacf`]).
    pub vacf: Option<crate::vacf::VacfFile>,
    /// Why the file's `/vacf` could not be read, if it is malformed: the rest of the file is
    /// analysed and the group's notes say why it has no Green–Kubo D*.
    pub vacf_error: Option<String>,
    /// How the run ended.
    pub outcome: Outcome,
    /// CPU seconds of the trajectory's job (from summary.json), or why they are not known.
    pub cpu_seconds: std::result::Result<f64, String>,
    /// Notes on the file (reported in its group's notes).
    pub notes: Vec<String>,
    /// With `--species` on a mixture, for a species other than the first: its name and its
    /// description as an intruder in the first species (its `msd` is then the species' own).
    pub intruder: Option<(String, IntruderFile)>,
    /// `[md.rough]`: rough particles (`None`: smooth).
    pub rough: Option<RoughFile>,
}

/// A rough-particle run's parameters and `T_rot/T_tr` series (docs/kinetic_theory.md §9;
/// `/parameters@beta`, `kappa`, `observables/rotation/temperature_ratio`).
#[derive(Clone, Debug, PartialEq)]
pub struct RoughFile {
    /// Tangential restitution.
    pub beta: f64,
    /// Reduced moment of inertia `4 I/(m sigma^2)`.
    pub kappa: f64,
    /// `T_rot/T_tr` per sample.
    pub temperature_ratio: Vec<f64>,
    /// The same per independent unit (gas-engine replica; empty for MD, whose unit is the
    /// trajectory: the group gathers them).
    pub temperature_ratio_units: Vec<Vec<f64>>,
    /// An MD mixture (`/parameters@species_names`): no rough theory applies.
    pub mixture: bool,
}

/// The rough section of a file, if `/parameters@beta` exists; `n` samples of its ratio (the
/// DSMC gas engine's `rotation/temperature_ratio/all` and `/replicas`, MD's
/// `rotation/temperature_ratio`).
pub(crate) fn read_rough(reader: &H5mdReader, n: usize, dsmc: bool) -> Result<Option<RoughFile>> {
    let Some(beta) = opt(reader.parameter_f64("beta"))? else {
        return Ok(None);
    };
    let path = reader.path().to_path_buf();
    let name = if dsmc {
        "rotation/temperature_ratio/all"
    } else {
        "rotation/temperature_ratio"
    };
    let ratio = scalar(reader, name)?;
    if ratio.value.len() < n {
        return Err(data_err(
            &path,
            format!("observables/{name}"),
            format!("{} samples, fewer than the run's {n}", ratio.value.len()),
        ));
    }
    let temperature_ratio_units = if dsmc {
        match opt(reader.observable("rotation/temperature_ratio/replicas"))? {
            Some(s) if s.width >= 1 && s.len() >= n => (0..s.width)
                .map(|j| (0..n).map(|k| s.value[k * s.width + j]).collect())
                .collect(),
            _ => Vec::new(),
        }
    } else {
        Vec::new()
    };
    let mixture = reader
        .parameter_names()?
        .iter()
        .any(|p| p == "species_names");
    Ok(Some(RoughFile {
        mixture,
        beta,
        kappa: reader.parameter_f64("kappa")?,
        temperature_ratio: ratio.value[..n].to_vec(),
        temperature_ratio_units,
    }))
}

/// The per-replica series of one DSMC file.
#[derive(Clone, Debug)]
pub enum DsmcSeries {
    /// `msd/replicas`: reduced MSD (E 36)-(E 38), per sample a row of `replicas` values.
    Msd(Vec<Vec<f64>>),
    /// `sine/amplitude/replicas`: amplitude (units of n0) per sample and replica, with the
    /// reduced wave number k (E 42) of the run.
    Sine {
        /// Amplitudes, `[sample][replica]`.
        amplitude: Vec<Vec<f64>>,
        /// Reduced wave number k (dimensionless).
        k: f64,
        /// Wave number q = 2 pi / L (1/sigma), if recorded.
        q: Option<f64>,
    },
}

/// The gas's own shape and cooling of a `bath = "hcs"` DSMC file (`a2/replicas`,
/// `a3/replicas`, `cooling_rate/replicas`, written by the gas engine `haff_dsmc::hcs_gas`):
/// per sample a row of `replicas` values, dimensionless (`a2`, `a3` of docs/kinetic_theory.md §1; `zeta*` =
/// `zeta / nu0` over the interval ending at the sample).
#[derive(Clone, Debug)]
pub struct GasShape {
    /// `a2`, `[sample][replica]`.
    pub a2: Vec<Vec<f64>>,
    /// `a3`, `[sample][replica]`.
    pub a3: Vec<Vec<f64>>,
    /// `zeta*`, `[sample][replica]`.
    pub cooling_rate: Vec<Vec<f64>>,
}

/// One DSMC run (one alpha).
#[derive(Clone, Debug)]
pub struct DsmcRun {
    /// The file.
    pub path: PathBuf,
    /// Restitution coefficient.
    pub alpha: f64,
    /// Spatial dimension.
    pub dim: Dim,
    /// MSD or sine.
    pub method: DsmcMethod,
    /// "first_sonine" or "maxwellian".
    pub bath: String,
    /// Tagged particles.
    pub n_particles: i64,
    /// Independent replicas (particle blocks).
    pub replicas: usize,
    /// Number density n (sigma^-d) of the bath.
    pub number_density: f64,
    /// nu0 (E 35) at T(0), 1/time.
    pub nu0_initial: f64,
    /// Real time, sigma sqrt(m/T(0)).
    pub time: Vec<f64>,
    /// Reduced time tau (E 36).
    pub tau: Vec<f64>,
    /// Collisions suffered per tagged particle, per sample (the cost clock).
    pub tagged_collisions_per_particle: Option<Vec<f64>>,
    /// The replica series.
    pub series: DsmcSeries,
    /// `bath = "hcs"`: the gas's shape and cooling per sample and replica (`None` for a
    /// prescribed bath, or a file without them).
    pub gas_shape: Option<GasShape>,
    /// The D* and error the writer fitted (`/parameters@d_star`, `d_star_std_error`), if both
    /// are present and finite (otherwise a note says why it is not shown).
    pub writer_d_star: Option<(f64, f64)>,
    /// The writer's fit start (`fit_from_tau`), if any.
    pub fit_from_tau: Option<f64>,
    /// The velocity autocorrelation of `[output.vacf]` (`/vacf`), one unit per replica, if
    /// recorded ([`crate::vacf`]).
    pub vacf: Option<crate::vacf::VacfFile>,
    /// Why the file's `/vacf` could not be read, if it is malformed (as for MD).
    pub vacf_error: Option<String>,
    /// How the run ended.
    pub outcome: Outcome,
    /// CPU seconds of this alpha's run (summary.json), or why they are not known.
    pub cpu_seconds: std::result::Result<f64, String>,
    /// Notes on the file (reported in its group's notes).
    pub notes: Vec<String>,
    /// `[dsmc.intruder]`: the tagged particles are intruders (`None`: particles of the gas).
    pub intruder: Option<IntruderFile>,
    /// `[dsmc.rough]`: rough particles (`None`: smooth).
    pub rough: Option<RoughFile>,
}

/// An intruder run's parameters and temperature series (docs/kinetic_theory.md §8).
#[derive(Clone, Debug, PartialEq)]
pub struct IntruderFile {
    /// `m0/m`.
    pub mass_ratio: f64,
    /// `sigma0/sigma`.
    pub size_ratio: f64,
    /// Intruder–gas restitution.
    pub alpha0: f64,
    /// `T0/T` per sample: `observables/temperature` (the intruders', with their mass) over
    /// `observables/temperature_bath`; in a DSMC mixture `observables/species_temperature_ratio`
    /// (over the gas species' `T`, the theory's `gamma`).
    pub temperature_ratio: Vec<f64>,
    /// The same per independent unit (MD trajectory, gas-engine replica) for its standard
    /// error; empty where the file has no per-unit series (the prescribed bath).
    pub temperature_ratio_units: Vec<Vec<f64>>,
    /// A mixture's number fraction of this species (DSMC gas engine with `intruder_coupling =
    /// "mixture"`; MD where the first species holds less than [`TRACER_SHARE`] of the
    /// particles); `None`: the tracer limit.
    pub fraction: Option<f64>,
    /// Species besides the gas and this one (MD; 0 in DSMC): with any, no binary theory.
    pub other_species: usize,
}

/// The share of the particles the first species must hold for another species to be compared
/// with the tracer-limit theory (as the MD summary's tracer theory).
pub const TRACER_SHARE: f64 = 0.95;

/// All inputs, of one kind.
#[derive(Clone, Debug)]
pub enum Inputs {
    /// MD trajectories grouped by alpha (ascending), each group sorted by trajectory.
    Md(Vec<(f64, Vec<MdTrajectory>)>),
    /// DSMC runs, sorted by (method, alpha).
    Dsmc(Vec<DsmcRun>),
}

/// Expands directories into their `*.h5` files (sorted), keeps files as given.
pub fn expand_paths(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    if paths.is_empty() {
        return Err(AnalysisError::NoInput);
    }
    let mut files = Vec::new();
    for p in paths {
        let meta = std::fs::metadata(p).map_err(|error| AnalysisError::Io {
            path: p.clone(),
            error,
        })?;
        if meta.is_dir() {
            let entries = std::fs::read_dir(p).map_err(|error| AnalysisError::Io {
                path: p.clone(),
                error,
            })?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && f.extension().is_some_and(|e| e == "h5"))
                .collect();
            if found.is_empty() {
                return Err(AnalysisError::EmptyDirectory { path: p.clone() });
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    Ok(files)
}

/// Parameter attribute object name, for errors.
fn param_object(name: &str) -> String {
    format!("attribute {name} of group /parameters")
}

fn data_err(path: &Path, object: impl Into<String>, reason: impl Into<String>) -> AnalysisError {
    AnalysisError::Data {
        path: path.to_path_buf(),
        object: object.into(),
        reason: reason.into(),
    }
}

/// The kind of an open file: `/parameters@kind` if present, otherwise DSMC when
/// `/parameters@method` is present (the DSMC writer records no `kind`).
fn kind_of(reader: &H5mdReader) -> Result<Kind> {
    let path = reader.path();
    match reader.parameter_str("kind") {
        Ok(k) if k == "md" => Ok(Kind::Md),
        Ok(k) if k == "dsmc" => Ok(Kind::Dsmc),
        Ok(k) => Err(AnalysisError::UnknownKind {
            path: path.to_path_buf(),
            reason: format!("unknown value {k:?} (allowed: \"md\", \"dsmc\")"),
        }),
        Err(H5mdError::NotFound { .. }) => match reader.parameter_str("method") {
            Ok(_) => Ok(Kind::Dsmc),
            Err(H5mdError::NotFound { .. }) => Err(AnalysisError::UnknownKind {
                path: path.to_path_buf(),
                reason: "not found (nor attribute method of a DSMC run)".into(),
            }),
            Err(e) => Err(e.into()),
        },
        Err(e) => Err(e.into()),
    }
}

fn dim_of(reader: &H5mdReader) -> Result<Dim> {
    let d = reader.parameter_i64("dim")?;
    u32::try_from(d)
        .ok()
        .and_then(|d| Dim::new(d).ok())
        .ok_or_else(|| {
            data_err(
                reader.path(),
                param_object("dim"),
                format!("{d}: allowed 2 or 3"),
            )
        })
}

/// Reads a scalar observable and checks its values are finite.
fn scalar(reader: &H5mdReader, name: &str) -> Result<TimeSeries> {
    let s = reader.observable(name)?;
    if s.width != 1 {
        return Err(data_err(
            reader.path(),
            format!("dataset /observables/{name}/value"),
            format!(
                "expected a scalar series, found {} values per sample",
                s.width
            ),
        ));
    }
    check_finite(reader.path(), name, &s)?;
    Ok(s)
}

fn check_finite(path: &Path, name: &str, s: &TimeSeries) -> Result<()> {
    if let Some(i) = s.value.iter().position(|v| !v.is_finite()) {
        return Err(data_err(
            path,
            format!("dataset /observables/{name}/value"),
            format!("non-finite value at element {i}"),
        ));
    }
    if let Some(i) = s.time.iter().position(|v| !v.is_finite()) {
        return Err(data_err(
            path,
            format!("dataset /observables/{name}/time"),
            format!("non-finite time at sample {i}"),
        ));
    }
    Ok(())
}

/// Checks that `s` was sampled at the same steps as `reference` over their common length, and
/// returns that length.
fn common_samples(
    path: &Path,
    name: &str,
    s: &TimeSeries,
    reference: &TimeSeries,
) -> Result<usize> {
    let n = s.len().min(reference.len());
    if s.step[..n] != reference.step[..n] {
        return Err(data_err(
            path,
            format!("dataset /observables/{name}/step"),
            "sampled at other steps than the other observables of the file",
        ));
    }
    Ok(n)
}

/// Largest difference between `observables/ln_temperature` and `ln` of
/// `observables/temperature` accepted where T is a normal f64: both come from the same kinetic
/// energy, so they agree to round-off (about 1e-15 relative in T); 1e-9 leaves a wide margin
/// and still catches a series written in other units (e.g. the engine's rescaled T).
pub const LN_TEMPERATURE_TOLERANCE: f64 = 1e-9;

mod checks;
mod dsmc;
mod md;

use checks::*;
use dsmc::*;
pub use md::*;

/// The run summary beside a file (`summary.json`), parsed: `Ok(None)` if there is none,
/// `Err` with the reason if it cannot be read or parsed.
fn summary_beside(
    path: &Path,
    cache: &mut BTreeMap<PathBuf, std::result::Result<Option<serde_json::Value>, String>>,
) -> std::result::Result<Option<serde_json::Value>, String> {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    cache
        .entry(dir.clone())
        .or_insert_with(|| {
            let file = dir.join("summary.json");
            let text = match std::fs::read_to_string(&file) {
                Ok(t) => t,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
                Err(e) => return Err(format!("{}: cannot be read: {e}", file.display())),
            };
            serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| format!("{}: not valid JSON: {e}", file.display()))
        })
        .clone()
}

fn file_name(p: &Path) -> Option<String> {
    p.file_name().map(|n| n.to_string_lossy().into_owned())
}

/// Finds the entry of `path` in the summary's list `list_key` (entries with a "file" field
/// naming the file by path or by file name) and returns its `key` as a number of seconds, or
/// why it is not known.
fn summary_seconds(
    summary: std::result::Result<Option<serde_json::Value>, String>,
    list_key: &str,
    path: &Path,
    key: &str,
) -> std::result::Result<f64, String> {
    let summary = summary?.ok_or_else(|| "no summary.json beside the file".to_string())?;
    let name = file_name(path).ok_or_else(|| "the file has no name".to_string())?;
    let entry = summary
        .get(list_key)
        .and_then(|l| l.as_array())
        .and_then(|l| {
            l.iter().find(|e| {
                e.get("file")
                    .and_then(|f| f.as_str())
                    .and_then(|f| file_name(Path::new(f)))
                    .is_some_and(|f| f == name)
            })
        })
        .ok_or_else(|| format!("summary.json has no entry for {name} in {list_key:?}"))?;
    match entry.get(key) {
        Some(v) => match v.as_f64() {
            Some(s) if s.is_finite() && s >= 0.0 => Ok(s),
            _ => Err(format!(
                "summary.json: {key} of {name} is {v} (not measured, or not a time)"
            )),
        },
        None => Err(format!("summary.json: no {key} for {name}")),
    }
}

fn mismatch(
    path: &Path,
    other: &Path,
    attr: &str,
    what: &str,
    value: impl std::fmt::Display,
    other_value: impl std::fmt::Display,
    scope: &str,
) -> AnalysisError {
    AnalysisError::Mismatch(Box::new(Mismatch {
        path: path.to_path_buf(),
        object: param_object(attr),
        what: what.into(),
        value: value.to_string(),
        other: other.to_path_buf(),
        other_value: other_value.to_string(),
        scope: scope.into(),
    }))
}

/// Relative closeness of two parameters written from the same config.
fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

/// Opens every file, checks that they can be analysed together and groups them.
///
/// Rules: all files of one kind (MD or DSMC) and one dimension; MD files must also agree on
/// `n_particles`, `packing_fraction` and `equilibration_collisions_per_particle` (one scene,
/// possibly run in several batches with different seeds), and no trajectory (by its seed) may
/// appear twice; DSMC files must agree on the bath, and each (method, alpha) may appear once.
pub fn load(paths: &[PathBuf]) -> Result<Inputs> {
    load_species(paths, None)
}

/// [`load`], analysing one species of MD mixtures (`--species NAME`): its own MSD and, for a
/// species other than the first, its temperature ratio to the first (the intruder's report).
pub fn load_species(paths: &[PathBuf], species: Option<&str>) -> Result<Inputs> {
    let files = expand_paths(paths)?;
    let mut md: Vec<MdTrajectory> = Vec::new();
    let mut dsmc: Vec<DsmcRun> = Vec::new();
    let mut first: Option<(PathBuf, Kind)> = None;
    let mut summaries = BTreeMap::new();
    for file in &files {
        let reader = H5mdReader::open(file)?;
        let kind = kind_of(&reader)?;
        if let Some((p0, k0)) = &first {
            if *k0 != kind {
                return Err(mismatch(
                    file,
                    p0,
                    "kind",
                    "the run kind",
                    kind.name(),
                    k0.name(),
                    "kinds (MD and DSMC)",
                ));
            }
        } else {
            first = Some((file.clone(), kind));
        }
        match kind {
            Kind::Md => {
                let mut t = read_md(&reader, species)?;
                let summary = summary_beside(file, &mut summaries);
                t.cpu_seconds = summary_seconds(summary, "trajectories", file, "cpu_seconds");
                md.push(t);
            }
            Kind::Dsmc => {
                let mut r = read_dsmc(&reader)?;
                let summary = summary_beside(file, &mut summaries);
                r.cpu_seconds = summary_seconds(summary, "results", file, "cpu_seconds");
                dsmc.push(r);
            }
        }
    }
    if !md.is_empty() {
        check_md(&md)?;
        let mut groups: Vec<(f64, Vec<MdTrajectory>)> = Vec::new();
        for t in md {
            match groups.iter_mut().find(|(a, _)| *a == t.alpha) {
                Some((_, g)) => g.push(t),
                None => groups.push((t.alpha, vec![t])),
            }
        }
        groups.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, g) in &mut groups {
            g.sort_by(|a, b| {
                (a.trajectory, &a.trajectory_seed).cmp(&(b.trajectory, &b.trajectory_seed))
            });
        }
        Ok(Inputs::Md(groups))
    } else {
        check_dsmc(&dsmc)?;
        dsmc.sort_by(|a, b| {
            (a.method, a.alpha)
                .partial_cmp(&(b.method, b.alpha))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        Ok(Inputs::Dsmc(dsmc))
    }
}
