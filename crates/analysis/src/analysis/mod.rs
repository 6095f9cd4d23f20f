//! The whole analysis of a set of run files: per restitution coefficient (and DSMC method),
//! D* with its window and error against every theory form, the sine fit, Haff's law, the
//! homogeneity flags and the error-against-cost study. The result is a [`Report`], serialised
//! as the JSON of `haff-analyze --format json` (schema [`SCHEMA`]).

use haff_theory::{d_star, DStarForm, Dim};

use crate::cost::{self, CostLaw, CostPoint, Subset, Target};
use crate::error::{AnalysisError, Result};
use crate::finite_size::{FiniteSizeReport, FiniteSizeSetting};
use crate::haff::HaffReport;
use crate::hcs::{self, HcsMember, HcsSetup, HcsVerdict, HomogeneitySlices};
use crate::homogeneity::{HomogeneityReport, HomogeneityRule};
use crate::input::{Inputs, Kind, Outcome};
use crate::plateau::{block_bounds, PlateauRule};
use crate::sine::{self, SineInput, SineReport};
use crate::slope::{self, Curve, Ensemble, SlopeResult, Span};
use crate::stats::{fit_line, mean, mean_and_std_error};
use crate::vacf::{self, GreenKubo, VacfFile};
use crate::windows::{Convergence, WindowRule};

mod dsmc;
mod md;
mod rough;

pub use rough::RoughReport;

/// Identifier of the JSON layout written by `haff-analyze --format json`.
pub const SCHEMA: &str = "haff-analyze/3";

/// The requested accuracy for the cost prediction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", content = "value", rename_all = "lowercase")]
pub enum TargetError {
    /// An absolute standard error of D*.
    Absolute(f64),
    /// A standard error relative to the measured D* (0.01 = 1 %).
    Relative(f64),
}

/// Every setting of the analysis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Analysis blocks, equal in tau (E 36) (default 20).
    pub blocks: usize,
    /// The plateau rule.
    pub plateau: PlateauRule,
    /// Intervals of the plotted curves (default 100).
    pub curve_points: usize,
    /// Homogeneity thresholds.
    pub homogeneity: HomogeneityRule,
    /// Cut the D* window to the homogeneous period (default true).
    pub homogeneity_cut: bool,
    /// k of the Haff departure test (default 3).
    pub haff_sigmas: f64,
    /// Signal-to-noise factor of the sine fit's end (default 3).
    pub sine_snr: f64,
    /// Target error for the cost prediction.
    pub target_error: Option<TargetError>,
    /// The window analysis of D(t) ([`crate::windows`]).
    pub windows: WindowRule,
    /// The Yeh–Hummer finite-size correction, if asked for ([`crate::finite_size`]).
    pub finite_size: Option<FiniteSizeSetting>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            blocks: 20,
            plateau: PlateauRule::default(),
            curve_points: 100,
            homogeneity: HomogeneityRule::default(),
            homogeneity_cut: true,
            haff_sigmas: 3.0,
            sine_snr: 3.0,
            target_error: None,
            windows: WindowRule::default(),
            finite_size: None,
        }
    }
}

impl Settings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, value: String, reason: &str| {
            Err(AnalysisError::Setting {
                name,
                value,
                reason: reason.into(),
            })
        };
        if self.blocks < 2 {
            return bad("blocks", self.blocks.to_string(), "allowed: at least 2");
        }
        if self.plateau.min_blocks < 2 || self.plateau.min_blocks > self.blocks {
            return bad(
                "min_blocks",
                self.plateau.min_blocks.to_string(),
                "allowed: 2 <= min_blocks <= blocks",
            );
        }
        if !(self.plateau.significance > 0.0 && self.plateau.significance < 1.0) {
            return bad(
                "significance",
                self.plateau.significance.to_string(),
                "allowed: 0 < significance < 1",
            );
        }
        if self.curve_points < 1 {
            return bad("curve_points", "0".into(), "allowed: at least 1");
        }
        for (name, v) in [
            ("density_threshold", self.homogeneity.density_threshold),
            ("flow_threshold", self.homogeneity.flow_threshold),
            ("flag_sigmas", self.homogeneity.sigmas),
            ("haff_sigmas", self.haff_sigmas),
            ("sine_snr", self.sine_snr),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v.to_string(), "allowed: a positive number");
            }
        }
        if !(self.windows.first_tau.is_finite() && self.windows.first_tau > 0.0) {
            return bad(
                "window_start",
                self.windows.first_tau.to_string(),
                "allowed: a positive number (tau)",
            );
        }
        if !(2..=16).contains(&self.windows.min_windows) {
            return bad(
                "min_windows",
                self.windows.min_windows.to_string(),
                "allowed: 2 <= min_windows <= 16 (16 windows span a factor 65536 in time)",
            );
        }
        if let Some(FiniteSizeSetting::Viscosity(eta)) = self.finite_size {
            if !(eta.is_finite() && eta > 0.0) {
                return bad(
                    "yeh_hummer_viscosity",
                    eta.to_string(),
                    "allowed: a positive number (sqrt(m T(0)) / sigma^2)",
                );
            }
        }
        match self.target_error {
            Some(TargetError::Absolute(e)) | Some(TargetError::Relative(e))
                if !(e.is_finite() && e > 0.0) =>
            {
                bad("target_error", e.to_string(), "allowed: a positive number")
            }
            _ => Ok(()),
        }
    }
}

/// D* against one theory form.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TheoryRow {
    /// `DStarForm::name`: "first_sonine", "gaussian_bath", "elastic_form".
    pub form: &'static str,
    /// The form's description and equation.
    pub description: &'static str,
    /// Its D* at this alpha and dimension.
    pub value: f64,
    /// `100 (D*/theory - 1)`.
    pub deviation_percent: f64,
    /// `(D* - theory) / se`.
    pub deviation_std_errors: Option<f64>,
}

/// The headline D* of a group.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DStar {
    /// The estimate (dimensionless, D/D0 of (E 32); MD: D/D0_E of (E 46)). A transport
    /// coefficient only where `transport_coefficient` is true; otherwise the value of the
    /// window `status` names (`reason` says what it is).
    pub value: f64,
    /// Its standard error: the jackknife over members of the complete procedure (MD windows,
    /// DSMC MSD plateau, sine), see [`crate::windows`], [`crate::slope`], [`crate::sine`].
    pub std_error: f64,
    /// The window used.
    pub window: Span,
    /// True if `status` is "plateau": a constant fits and the trend the physics predicts is
    /// not detected ([`crate::windows`]; DSMC MSD: the block rule as well).
    pub plateau_found: bool,
    /// The verdict ([`crate::windows::Status`] name): "plateau", "extrapolated",
    /// "window_value", "not_settled", "too_short", "left_hcs".
    pub status: &'static str,
    /// True for "plateau" and "extrapolated": the value is a transport coefficient.
    pub transport_coefficient: bool,
    /// The verdict in words.
    pub reason: String,
    /// The estimator: "windows" (MD: the doubling windows of D(t)), "block_plateau" (DSMC MSD:
    /// the block plateau rule, the windows as its test), "sine" (DSMC sine).
    pub estimator: &'static str,
    /// True if the window was cut to the homogeneous period.
    pub cut_to_homogeneous: bool,
}

/// A value with its standard error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ValueError {
    /// Value.
    pub value: f64,
    /// Standard error.
    pub std_error: f64,
}

/// The straight line through a DSMC MSD over its window, `<|dl|^2> = slope tau + intercept`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MsdLine {
    /// `(d^2/2) D*` (E 38).
    pub slope: f64,
    /// Mean of `<|dl|^2> - slope tau` over the window (reduced length^2).
    pub intercept: f64,
}

/// The error-against-cost study of a group.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CostReport {
    /// "cpu_seconds" (from summary.json), "collisions" (when the CPU time is unknown; the
    /// group's notes say why), or for DSMC files without collision counts "tau_particles"
    /// (reduced time (E 36) times particles, a proxy of the work, not a count).
    pub unit: &'static str,
    /// Total cost of the group's members.
    pub total: f64,
    /// Mean cost of one member.
    pub per_member: f64,
    /// Measured points.
    pub points: Vec<CostPoint>,
    /// The `1/sqrt(cost)` law fitted to the member-subset points and its check.
    pub law: Option<CostLaw>,
    /// Why there is no law (`law` is null).
    pub law_not_fitted: Option<String>,
    /// Exponent of a free power law through the window-subset points (for information).
    pub window_exponent: Option<f64>,
    /// The predicted cost of the requested error.
    pub target: Option<Target>,
}

/// The gas's own shape and cooling (DSMC with `bath = "hcs"`): the means over the samples
/// with `tau >= from_tau` (the writer's `fit_from_tau`, else the D* window's start), standard
/// errors between the replicas (independent gases), against the first-Sonine theory.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GasShapeReport {
    /// Start of the averaging window in `tau`.
    pub from_tau: f64,
    /// `a2` (docs/kinetic_theory.md §1).
    pub a2: ValueError,
    /// `a3`.
    pub a3: ValueError,
    /// `zeta* = zeta / nu0`.
    pub cooling_rate: ValueError,
    /// van Noije–Ernst `a2` (E 12).
    pub a2_van_noije_ernst: f64,
    /// First-Sonine `zeta*` (E 14).
    pub cooling_rate_first_sonine: f64,
    /// The converged Boltzmann–Lorentz `D*` of this measured bath (`None` with a note if the
    /// solver failed, or before `D*` is known).
    pub theory_measured_bath: Option<MeasuredBathTheory>,
}

/// `D*` of the linearised Boltzmann–Lorentz equation solved numerically
/// (`haff_theory::lorentz`, docs/kinetic_theory.md §7) for the bath the gas engine
/// measured: the Sonine shape `phi_M [1 + a2 S2 + a3 S3]` with the measured `a2`, `a3`, the
/// measured cooling rate `zeta*` in the cooling term, the tracer distributed like the bath
/// (it is the gas), Galerkin `K = 1..MEASURED_BATH_TERMS` with the exponential-tail weight.
/// Dimensionless. The statistical errors of `a2`, `a3`, `zeta*` move it by far less than the
/// error of the measured `D*` (they are ~0.5 % of `a2`); the shape's truncation after `a3` is
/// the approximation this comparison tests.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MeasuredBathTheory {
    /// `D*(K_max)`.
    pub d_star: f64,
    /// `|D*(K_max) - D*(K_max - 1)|`.
    pub last_step: f64,
    /// `max |D*(K) - D*(K_max)|` over `K_max - 3 <= K < K_max`: the truncation error to quote.
    /// The last step alone can be tiny where the sequence turns (alpha = 0, disks, measured
    /// bath: last step 7e-6, but D*(7) is 1.1e-3 below D*(10) and D*(16) 9e-5 above it).
    pub spread_last_terms: f64,
    /// `K_max`.
    pub terms: usize,
    /// `(measured D* - d_star) / its standard error`.
    pub deviation_std_errors: Option<f64>,
}

/// `K_max` of [`MeasuredBathTheory`].
pub const MEASURED_BATH_TERMS: usize = 10;

/// The analysis of one alpha (and method).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GroupReport {
    /// "md" or "dsmc".
    pub kind: Kind,
    /// "md_reduced_slope", "dsmc_msd" or "dsmc_sine".
    pub method: &'static str,
    /// Restitution coefficient.
    pub alpha: f64,
    /// Dimension.
    pub dim: u32,
    /// The files (absolute paths where they resolve).
    pub files: Vec<String>,
    /// "trajectories" or "replicas".
    pub member_kind: &'static str,
    /// Number of independent members.
    pub members: usize,
    /// Samples used (common to all members).
    pub samples: usize,
    /// Particles per run.
    pub n_particles: i64,
    /// Number density, sigma^-d.
    pub number_density: f64,
    /// Packing fraction (MD).
    pub packing_fraction: Option<f64>,
    /// Contact value g_e (MD).
    pub contact_value: Option<f64>,
    /// nu0 (E 35) at T(0) (1/time).
    pub nu0_initial: f64,
    /// DSMC bath distribution.
    pub bath: Option<String>,
    /// The theory form the method should reproduce: first_sonine, or gaussian_bath for a
    /// Maxwellian bath.
    pub primary_theory: &'static str,
    /// D*, if measured.
    pub d_star: Option<DStar>,
    /// D* against each theory form (`DStarForm::ALL`).
    pub theory: Vec<TheoryRow>,
    /// The block analysis and plateau rule (MD, DSMC MSD). For MD it is shown for
    /// comparison (the blocks of S(t)); D* comes from `windows`.
    pub slope: Option<SlopeResult>,
    /// Window-resolved D of the MSD and its verdict (MD, DSMC MSD), [`crate::windows`].
    pub windows: Option<Convergence>,
    /// The Yeh–Hummer finite-size correction of D* (3D MD, elastic), if asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub finite_size: Option<FiniteSizeReport>,
    /// The slope curve (MD: S(t), Fig. 4; DSMC MSD: local D*).
    pub curve: Option<Curve>,
    /// The fitted MSD line (DSMC MSD, Fig. 2).
    pub msd_line: Option<MsdLine>,
    /// The sine analysis (DSMC sine, Fig. 3).
    pub sine: Option<SineReport>,
    /// Haff's law (MD).
    pub haff: Option<HaffReport>,
    /// The homogeneity flags (MD with homogeneity recorded).
    pub homogeneity: Option<HomogeneityReport>,
    /// Error against cost.
    pub cost: Option<CostReport>,
    /// The D* the DSMC writer fitted (its own fixed window), for comparison.
    pub writer_d_star: Option<ValueError>,
    /// DSMC with `bath = "hcs"`: the gas's shape and cooling.
    pub gas: Option<GasShapeReport>,
    /// Has the gas left the homogeneous cooling state? (MD; the verdicts and the warnings of
    /// [`crate::hcs`], the same as `haff run` prints.)
    pub hcs: Option<HcsVerdict>,
    /// D* from the velocity autocorrelation (Green–Kubo form of (E 38), [`crate::vacf`]), with
    /// its difference from `d_star`; absent unless the files hold `/vacf`
    /// (`[output.vacf]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub green_kubo: Option<GreenKubo>,
    /// MD files left out of every estimate of the group because their run stopped early (a
    /// typed `/parameters@outcome`).
    pub excluded: Vec<FileOutcome>,
    /// A DSMC file whose run stopped early: analysed up to the stop, and flagged here.
    pub stopped: Option<FileOutcome>,
    /// Files of the group without `/parameters@outcome` (written before it existed): used
    /// as completed runs, and said so in the notes.
    pub outcome_unknown: usize,
    /// Notes on this group: what was not measured and why, what was left out, what was cut.
    pub notes: Vec<String>,
    /// DSMC intruders (`[dsmc.intruder]`): D0* and T0/T against the intruder's theory; `d_star`
    /// stays `D/D0` of the gas, and the self-diffusion `theory` rows are not given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub intruder: Option<IntruderReport>,
    /// Rough particles (`[md.rough]`, `[dsmc.rough]`): `T_rot/T_tr` against the Maxwellian
    /// theory; the `theory` rows are then the rough first-Sonine `D*` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rough: Option<RoughReport>,
}

/// An intruder group's result (docs/kinetic_theory.md §8; docs/physics.md, "Intruders").
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct IntruderReport {
    /// `m0/m`.
    pub mass_ratio: f64,
    /// `sigma0/sigma`.
    pub size_ratio: f64,
    /// Intruder–gas restitution.
    pub alpha0: f64,
    /// A binary mixture's number fraction of intruders (the DSMC gas engine); `None`: the
    /// tracer limit. In a mixture `T0/T` is over the gas species' `T`, the Maxwellian value is
    /// the mixture's (docs/kinetic_theory.md §8.9) and there is no `D0` theory.
    pub fraction: Option<f64>,
    /// `D0_ref` in `(T/m)/nu0`: `D0* = d_star (d/2)/d0_reference`.
    pub d0_reference: f64,
    /// `D0* = D0/D0_ref` from `d_star`, with its error and the same verdict.
    pub d0_star: Option<ValueError>,
    /// `D0*` from the Green–Kubo integral of the intruders' velocity autocorrelation (DSMC with
    /// `[output.vacf]`), same conversion; `None` without it.
    pub d0_star_green_kubo: Option<ValueError>,
    /// `T0/T` averaged over the D* window's samples (the run's `T0/T` per sample has the
    /// error of its particles' spread, `final_temperature_ratio_std_error` of the summary).
    pub temperature_ratio: Option<f64>,
    /// Its standard error between the units' window means (MD trajectories, gas-engine
    /// replicas); `None` where the file has no per-unit series.
    pub temperature_ratio_std_error: Option<f64>,
    /// Maxwellian-approximation `T0/T` and the first-Sonine `D0*`.
    pub temperature_ratio_maxwellian: f64,
    /// First-Sonine `D0*` at the Maxwellian `T0/T`.
    pub d0_star_first_sonine: Option<f64>,
    /// The converged theory of the run's equation: gas model, `T0/T`, `D0*`, spread of the
    /// last terms and `K_max`; `None` with a note if it could not be computed.
    pub converged: Option<IntruderConvergedReport>,
    /// Tracer intruders in the DSMC gas engine: the converged theory with the gas's measured
    /// `a2`, `a3` (gas `measured_sonine_hcs`; the errors of the measured cumulants are not
    /// propagated); `None` elsewhere.
    pub converged_measured_gas: Option<IntruderConvergedReport>,
}

/// The converged intruder theory a group is compared with.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct IntruderConvergedReport {
    /// `prescribed_maxwellian` (the run's equation) or `first_sonine` (unclipped).
    pub gas: &'static str,
    /// `K_max`.
    pub terms: usize,
    /// `T0/T`.
    pub temperature_ratio: f64,
    /// `D0*`.
    pub d0_star: f64,
    /// `max |D0*(K) - D0*(K_max)|` over the three `K` before `K_max`.
    pub spread_last_terms: f64,
    /// `(D0* - theory)/its error`.
    pub deviation_std_errors: Option<f64>,
}

/// A file and how its run ended.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FileOutcome {
    /// The file.
    pub file: String,
    /// `/parameters@outcome`.
    pub outcome: String,
    /// `/parameters@outcome_message`, if written.
    pub message: Option<String>,
}

/// The report of one `haff-analyze` run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// [`SCHEMA`].
    pub schema: &'static str,
    /// `"haff-analyze <version>"`.
    pub generator: String,
    /// "md" or "dsmc".
    pub kind: Kind,
    /// Dimension.
    pub dim: u32,
    /// Settings used.
    pub settings: Settings,
    /// One entry per alpha (and DSMC method).
    pub groups: Vec<GroupReport>,
    /// Paths of numbers that are not finite (written as `null` in JSON, empty in CSV). The
    /// report types hold `null` (an `Option`) with a note wherever a number can be unknown,
    /// so this list is empty unless something unforeseen happened; it is there so that no
    /// output holds a NaN or an infinity without saying so.
    pub non_finite_fields: Vec<String>,
}

fn theory_rows(value: f64, se: f64, alpha: f64, dim: Dim) -> Vec<TheoryRow> {
    DStarForm::ALL
        .iter()
        .map(|&f| {
            let th = d_star(f, alpha, dim);
            TheoryRow {
                form: f.name(),
                description: f.description(),
                value: th,
                deviation_percent: 100.0 * (value / th - 1.0),
                deviation_std_errors: Some((value - th) / se).filter(|v| v.is_finite()),
            }
        })
        .collect()
}

fn path_string(p: &std::path::Path) -> String {
    std::fs::canonicalize(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}

/// Analyses every group of the inputs.
pub fn analyse(inputs: &Inputs, settings: &Settings) -> Result<Report> {
    settings.validate()?;
    let (kind, dim, groups) = match inputs {
        Inputs::Md(groups) => {
            let dim = groups[0].1[0].dim;
            let reports = groups
                .iter()
                .map(|(alpha, g)| md::analyse_md(*alpha, g, settings))
                .collect::<Result<Vec<_>>>()?;
            (Kind::Md, dim, reports)
        }
        Inputs::Dsmc(runs) => {
            let dim = runs[0].dim;
            let reports = runs
                .iter()
                .map(|r| dsmc::analyse_dsmc(r, settings))
                .collect::<Result<Vec<_>>>()?;
            (Kind::Dsmc, dim, reports)
        }
    };
    let mut report = Report {
        schema: SCHEMA,
        generator: format!("haff-analyze {}", env!("CARGO_PKG_VERSION")),
        kind,
        dim: u32::from(dim),
        settings: *settings,
        groups,
        non_finite_fields: Vec::new(),
    };
    report.non_finite_fields = crate::finite::non_finite_fields(&report);
    Ok(report)
}

fn target_std_error(settings: &Settings, d: f64) -> Option<f64> {
    match settings.target_error? {
        TargetError::Absolute(e) => Some(e),
        TargetError::Relative(e) => Some(e * d.abs()),
    }
}

/// Builds the cost report from member points and window points.
fn cost_report(
    unit: &'static str,
    member_costs: &[f64],
    points: Vec<CostPoint>,
    settings: &Settings,
    d: f64,
) -> CostReport {
    let (law, law_not_fitted) = match cost::fit_law(&points, settings.plateau.significance) {
        Ok(l) => (Some(l), None),
        Err(reason) => (None, Some(reason)),
    };
    let per_member = mean(member_costs);
    let window: Vec<&CostPoint> = points
        .iter()
        .filter(|p| p.subset == Subset::Window && p.cost > 0.0 && p.std_error > 0.0)
        .collect();
    let window_exponent = if window.len() >= 2 {
        let x: Vec<f64> = window.iter().map(|p| p.cost.ln()).collect();
        let y: Vec<f64> = window.iter().map(|p| p.std_error.ln()).collect();
        fit_line(&x, &y).map(|f| f.slope)
    } else {
        None
    };
    let target = match (law, target_std_error(settings, d)) {
        (Some(l), Some(e)) => Some(cost::predict(&l, e, per_member)),
        _ => None,
    };
    CostReport {
        unit,
        total: member_costs.iter().sum(),
        per_member,
        points,
        law,
        law_not_fitted,
        window_exponent,
        target,
    }
}

/// Window-subset points of a block analysis: the plateau cut at each later block end.
fn slope_window_points(
    r: &SlopeResult,
    bounds: &[(usize, usize)],
    cost_at: &dyn Fn(usize) -> f64,
    tau: &[f64],
    min_blocks: usize,
) -> Vec<CostPoint> {
    let first = r.plateau.first_block;
    let mut out = Vec::new();
    for end in (first + min_blocks.min(2)).max(first + 1)..=r.plateau.end_block {
        let vals =
            crate::plateau::member_plateau_values(&r.member_blocks, &r.weight_errors, first..end);
        let (d, se) = mean_and_std_error(&vals);
        let last = bounds[end - 1].1;
        out.push(CostPoint {
            subset: Subset::Window,
            members: vals.len(),
            groups: 1,
            window_end_tau: tau[last],
            cost: cost_at(last),
            d_star: d,
            std_error: se,
            dof: vals.len().saturating_sub(1),
        });
    }
    out
}

fn file_outcome(path: &std::path::Path, outcome: &Outcome) -> FileOutcome {
    FileOutcome {
        file: path_string(path),
        outcome: outcome.name().to_string(),
        message: outcome.message().map(str::to_string),
    }
}

/// "name (outcome: message)" of stopped files, for the notes.
fn stopped_list(files: &[FileOutcome]) -> String {
    files
        .iter()
        .map(|f| {
            let name = std::path::Path::new(&f.file)
                .file_name()
                .map_or(f.file.clone(), |n| n.to_string_lossy().into_owned());
            match &f.message {
                Some(m) => format!("{name}: {} ({m})", f.outcome),
                None => format!("{name}: {}", f.outcome),
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}
