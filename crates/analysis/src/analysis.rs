//! The whole analysis of a set of run files: per restitution coefficient (and DSMC method),
//! D* with its window and error against every theory form, the sine fit, Haff's law, the
//! homogeneity flags and the error-against-cost study. The result is a [`Report`], serialised
//! as the JSON of `haff-analyze --format json` (schema [`SCHEMA`]).

use haff_theory::{d_star, msd_reduced, reduced_slope_normalisation, DStarForm, Dim};

use crate::cost::{self, CostLaw, CostPoint, Subset, Target};
use crate::error::{AnalysisError, Result};
use crate::haff::HaffReport;
use crate::hcs::{self, HcsMember, HcsSetup, HcsVerdict, HomogeneitySlices};
use crate::homogeneity::{HomogeneityReport, HomogeneityRule};
use crate::input::{DsmcMethod, DsmcRun, DsmcSeries, Inputs, Kind, MdTrajectory, Outcome};
use crate::plateau::{block_bounds, PlateauRule};
use crate::sine::{self, SineInput, SineReport};
use crate::slope::{self, Curve, Ensemble, SlopeResult, Span};
use crate::stats::{fit_line, mean, mean_and_std_error};
use crate::vacf::{self, GreenKubo, VacfFile};

/// Identifier of the JSON layout written by `haff-analyze --format json`.
pub const SCHEMA: &str = "haff-analyze/2";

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
    /// The estimate (dimensionless, D/D0 of (E 32); MD: D/D0_E of (E 46)).
    pub value: f64,
    /// Standard error between members (MD, DSMC MSD) or jackknife over replicas (sine).
    pub std_error: f64,
    /// The window used.
    pub window: Span,
    /// True if the plateau rule found a window passing its test.
    pub plateau_found: bool,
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

/// The converged `D*` for a measured Sonine shape and cooling rate ([`MeasuredBathTheory`]).
fn measured_bath_d_star(
    alpha: f64,
    dim: Dim,
    gas: &GasShapeReport,
) -> std::result::Result<(f64, f64, f64), haff_theory::LorentzError> {
    let bath = haff_theory::IsotropicDistribution::sonine(dim, &[gas.a2.value, gas.a3.value])?;
    let mut problem = haff_theory::LorentzProblem::converged(dim, alpha, bath);
    problem.cooling_rate = haff_theory::lorentz::CoolingRate::Value(gas.cooling_rate.value);
    let seq = problem.d_star_sequence(MEASURED_BATH_TERMS)?;
    let last = seq[MEASURED_BATH_TERMS - 1];
    let spread = seq[MEASURED_BATH_TERMS - 4..MEASURED_BATH_TERMS - 1]
        .iter()
        .map(|d| (d - last).abs())
        .fold(0.0, f64::max);
    Ok((last, (last - seq[MEASURED_BATH_TERMS - 2]).abs(), spread))
}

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
    /// The block analysis and plateau (MD, DSMC MSD).
    pub slope: Option<SlopeResult>,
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
                .map(|(alpha, g)| analyse_md(*alpha, g, settings))
                .collect::<Result<Vec<_>>>()?;
            (Kind::Md, dim, reports)
        }
        Inputs::Dsmc(runs) => {
            let dim = runs[0].dim;
            let reports = runs
                .iter()
                .map(|r| analyse_dsmc(r, settings))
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

fn analyse_md(alpha: f64, all: &[MdTrajectory], settings: &Settings) -> Result<GroupReport> {
    let mut notes: Vec<String> = Vec::new();
    // Runs that stopped early are left out: their shorter series would otherwise cut the
    // common sample grid of every trajectory, and they are not samples of the same process.
    let excluded: Vec<FileOutcome> = all
        .iter()
        .filter(|t| t.outcome.is_stop())
        .map(|t| file_outcome(&t.path, &t.outcome))
        .collect();
    let trajs: Vec<&MdTrajectory> = all.iter().filter(|t| !t.outcome.is_stop()).collect();
    let outcome_unknown = trajs
        .iter()
        .filter(|t| t.outcome == Outcome::Unknown)
        .count();
    if !excluded.is_empty() {
        notes.push(format!(
            "{} of {} trajectories stopped early and are left out of every estimate of this \
             alpha (D*, Haff, homogeneity, cost): {}; the estimates are over the {} that \
             completed, which biases them if the stops select trajectories (an inelastic \
             collapse picks those that cluster most)",
            excluded.len(),
            all.len(),
            stopped_list(&excluded),
            trajs.len()
        ));
    }
    if outcome_unknown > 0 {
        notes.push(format!(
            "{outcome_unknown} file(s) have no /parameters@outcome (written before it was \
             recorded): used as completed runs"
        ));
    }
    for t in all {
        notes.extend(t.notes.iter().cloned());
    }
    let first = trajs.first().copied().unwrap_or(&all[0]);
    let dim = first.dim;
    let mut report = GroupReport {
        kind: Kind::Md,
        method: "md_reduced_slope",
        alpha,
        dim: u32::from(dim),
        files: trajs.iter().map(|t| path_string(&t.path)).collect(),
        member_kind: "trajectories",
        members: trajs.len(),
        samples: 0,
        n_particles: first.n_particles,
        number_density: first.number_density,
        packing_fraction: Some(first.packing_fraction),
        contact_value: Some(first.contact_value),
        nu0_initial: first.nu0_initial,
        bath: None,
        primary_theory: DStarForm::FirstSonine.name(),
        d_star: None,
        theory: Vec::new(),
        slope: None,
        curve: None,
        msd_line: None,
        sine: None,
        haff: None,
        homogeneity: None,
        cost: None,
        writer_d_star: None,
        gas: None,
        hcs: None,
        green_kubo: None,
        excluded,
        stopped: None,
        outcome_unknown,
        notes: Vec::new(),
    };
    if trajs.is_empty() {
        notes.push(format!(
            "every trajectory of this alpha stopped early ({}): nothing measured",
            all.len()
        ));
        report.notes = notes;
        return Ok(report);
    }
    let m = trajs.len();
    // The common sample grid.
    let n = trajs.iter().map(|t| t.time.len()).min().unwrap_or(0);
    let same_steps = trajs.iter().all(|t| t.step[..n] == first.step[..n]);
    let same_times = trajs.iter().all(|t| {
        t.time[..n]
            .iter()
            .zip(&first.time[..n])
            .all(|(a, b)| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0))
    });
    if !(same_steps || same_times) {
        let other = trajs
            .iter()
            .find(|t| t.step[..n] != first.step[..n])
            .copied()
            .unwrap_or(first);
        return Err(AnalysisError::Data {
            path: other.path.clone(),
            object: "dataset /observables/temperature/step".into(),
            reason: format!(
                "sampled on another grid (neither the same steps nor the same times) than {}",
                first.path.display()
            ),
        });
    }
    if m == 1 {
        notes.push(
            "one trajectory: no standard error between trajectories (errors are null, \"n/a\" \
             in the table)"
                .into(),
        );
    }

    // Has the gas left the HCS? The rules of haff run's warning, on the same members.
    let members: Vec<HcsMember> = trajs
        .iter()
        .map(|t| HcsMember {
            source: &t.path,
            time: &t.time,
            ln_temperature: &t.ln_temperature,
            tau: &t.tau,
            homogeneity: t.homogeneity.as_ref().map(|h| HomogeneitySlices {
                density_rms: &h.density_rms,
                density_rms_ideal: &h.density_rms_ideal,
                flow_energy_ratio: &h.flow_energy_ratio,
                flow_energy_ratio_ideal: &h.flow_energy_ratio_ideal,
            }),
        })
        .collect();
    let setup = HcsSetup {
        alpha,
        dim,
        number_density: first.number_density,
        contact_value: first.contact_value,
        nu0_initial: first.nu0_initial,
        settings: *settings,
    };
    let assessment = hcs::assess(&setup, &members)?;
    notes.extend(assessment.notes.iter().cloned());
    let (tau, t_nu0, bounds) = (&assessment.tau, &assessment.t_nu0, &assessment.bounds);
    let cut_block = assessment.cut_block;
    let usable = cut_block.unwrap_or(bounds.len());
    if let (Some(h), Some(b)) = (&assessment.homogeneity, cut_block) {
        let what = match (h.clustering, h.vortices) {
            (true, true) => "clustering and vortices",
            (true, false) => "clustering",
            _ => "vortices",
        };
        notes.push(format!(
            "{what} flagged from tau = {:.3} (t nu0(0) = {:.2}, block {b}); the D* window and \
             the Haff fit are cut to the homogeneous period before it",
            tau[bounds[b].0], t_nu0[bounds[b].0],
        ));
    } else if let Some(b) = assessment.homogeneity.as_ref().and_then(|h| h.end_block) {
        notes.push(format!(
            "the homogeneity flags fire from tau = {:.3} (block {b}); the D* window is NOT cut \
             (--no-homogeneity-cut)",
            tau[bounds[b].0]
        ));
    }

    // The theory clock: c(t) = int 2 d D0_E(T(t')) dt' (E 39), (E 46); D0_E is proportional to
    // sqrt(T) (E 32), so it is 2 d D0_E(1) int sqrt(T) dt, integrated between samples as tau
    // is (haff_theory::sqrt_temperature_integral: exact for a Haff law, from ln T, finite for
    // every T the file can hold).
    let clock: Vec<Vec<f64>> = trajs
        .iter()
        .map(|t| {
            let unit =
                reduced_slope_normalisation(t.number_density, 1.0, 1.0, 1.0, dim, t.contact_value);
            let mut c = vec![0.0; n];
            for i in 1..n {
                c[i] = c[i - 1]
                    + unit
                        * haff_theory::sqrt_temperature_integral(
                            t.time[i - 1],
                            t.ln_temperature[i - 1],
                            t.time[i],
                            t.ln_temperature[i],
                        );
            }
            c
        })
        .collect();
    let ens = Ensemble {
        tau: tau.clone(),
        t_nu0: t_nu0.clone(),
        y: trajs.iter().map(|t| t.msd[..n].to_vec()).collect(),
        clock,
    };
    let slope_result = match slope::analyse(&ens, bounds, usable, &settings.plateau, alpha) {
        Ok(r) => Some(r),
        Err(AnalysisError::Insufficient { reason, .. }) => {
            notes.push(format!("D* not measured: {reason}"));
            None
        }
        Err(e) => return Err(e),
    };
    if let Some(r) = &slope_result {
        if !r.plateau.found {
            notes.push(format!(
                "no block start passes the plateau test at significance {}; the best window (p = {:.3}) is used",
                settings.plateau.significance, r.plateau.p_value
            ));
        }
    }
    let curve = slope::curve(&ens, settings.curve_points);

    // Haff's law: its failures are reported, never replaced by a number.
    match &assessment.haff {
        Ok(h) => {
            if !h.failed_members.is_empty() {
                let list: Vec<String> = h
                    .failed_members
                    .iter()
                    .map(|f| format!("{}: {}", file_label(&trajs[f.member].path), f.reason))
                    .collect();
                notes.push(format!(
                    "Haff fit failed for {} of {} trajectories, left out of the zeta* mean: {}",
                    h.failed_members.len(),
                    m,
                    list.join("; ")
                ));
            }
            if !h.running_fit_failures.is_empty() {
                let mut who: Vec<usize> = h.running_fit_failures.iter().map(|f| f.member).collect();
                who.sort_unstable();
                who.dedup();
                let f0 = &h.running_fit_failures[0];
                notes.push(format!(
                    "the running Haff fit failed in {} (trajectory, block) case(s), left out of \
                     those blocks' departure test: trajectories {}; first: {} in block {}: {}",
                    h.running_fit_failures.len(),
                    who.iter()
                        .map(|&j| file_label(&trajs[j].path))
                        .collect::<Vec<_>>()
                        .join(", "),
                    file_label(&trajs[f0.member].path),
                    f0.block.map_or("-".into(), |b| b.to_string()),
                    f0.reason
                ));
            }
            if h.fitted_members == 1 && m > 1 {
                notes.push("zeta* from a single fitted trajectory: no standard error".to_string());
            }
        }
        Err(reason) => notes.push(format!("Haff's law not measured: {reason}")),
    }

    // Error against cost. The cost of excluded (stopped) runs is not counted: the points
    // are over the members used.
    // Binary collisions of the equilibration: the file's value is collisions per particle,
    // 2 x binary collisions / N.
    let eq = haff_theory::binary_collisions(
        first.equilibration_collisions_per_particle,
        first.n_particles as usize,
    );
    let cpu: std::result::Result<Vec<f64>, String> = trajs
        .iter()
        .map(|t| {
            t.cpu_seconds
                .clone()
                .map_err(|why| format!("{}: {why}", file_label(&t.path)))
        })
        .collect();
    let (unit, member_costs): (&'static str, Vec<f64>) = match cpu {
        Ok(c) => ("cpu_seconds", c),
        Err(why) => {
            notes.push(format!(
                "CPU seconds unknown ({why}): cost in collisions (equilibration included)"
            ));
            (
                "collisions",
                trajs.iter().map(|t| eq + t.step[n - 1] as f64).collect(),
            )
        }
    };
    let cost = slope_result.as_ref().map(|r| {
        let vals = r.member_values.clone();
        let mut points = cost::member_points(&member_costs, r.window.tau_end, |idx| {
            let v: Vec<f64> = idx.iter().map(|&j| vals[j]).collect();
            Some(mean_and_std_error(&v))
        });
        let cost_at = |i: usize| -> f64 {
            trajs
                .iter()
                .zip(&member_costs)
                .map(|(t, c)| c * (eq + t.step[i] as f64) / (eq + t.step[n - 1] as f64).max(1.0))
                .sum()
        };
        points.extend(slope_window_points(
            r,
            bounds,
            &cost_at,
            tau,
            settings.plateau.min_blocks,
        ));
        cost_report(unit, &member_costs, points, settings, r.value)
    });
    if let Some(why) = cost.as_ref().and_then(|c| c.law_not_fitted.as_ref()) {
        notes.push(format!("cost law not fitted: {why}"));
    }

    let d = slope_result.as_ref().map(|r| DStar {
        value: r.value,
        std_error: r.std_error,
        window: r.window,
        plateau_found: r.plateau.found,
        cut_to_homogeneous: cut_block.is_some(),
    });
    report.theory = d
        .as_ref()
        .map(|d| theory_rows(d.value, d.std_error, alpha, dim))
        .unwrap_or_default();
    report.samples = n;
    report.d_star = d;
    report.slope = slope_result;
    report.curve = Some(curve);
    report.hcs = Some(assessment.verdict());
    report.haff = assessment.haff.ok();
    report.homogeneity = assessment.homogeneity;
    report.cost = cost;
    report.green_kubo = md_green_kubo(&trajs, dim, report.slope.as_ref(), &mut notes)?;
    if let (Some(_), Some(b)) = (&report.green_kubo, cut_block) {
        notes.push(format!(
            "the MSD D* window is cut to the homogeneous period (tau < {:.3}), the VACF's origins \
             are not: the Green-Kubo D* averages over the whole run from its vacf_from_tau",
            tau[bounds[b].0]
        ));
    }
    report.notes = notes;
    Ok(report)
}

/// The Green–Kubo D* of an MD group ([`crate::vacf`]): one unit per trajectory file, the
/// same trajectories as the MSD D*, paired with its per-trajectory plateau values.
fn md_green_kubo(
    trajs: &[&MdTrajectory],
    dim: Dim,
    slope: Option<&SlopeResult>,
    notes: &mut Vec<String>,
) -> Result<Option<GreenKubo>> {
    let malformed: Vec<String> = trajs
        .iter()
        .filter_map(|t| t.vacf_error.as_ref())
        .cloned()
        .collect();
    if !malformed.is_empty() {
        notes.push(format!(
            "Green-Kubo D* not computed: {} of {} trajectories have a malformed /vacf: {}",
            malformed.len(),
            trajs.len(),
            malformed.join("; ")
        ));
        return Ok(None);
    }
    let with: Vec<(&std::path::Path, &VacfFile)> = trajs
        .iter()
        .filter_map(|t| t.vacf.as_ref().map(|v| (t.path.as_path(), v)))
        .collect();
    if with.is_empty() {
        return Ok(None);
    }
    if with.len() < trajs.len() {
        let missing: Vec<String> = trajs
            .iter()
            .filter(|t| t.vacf.is_none())
            .map(|t| file_label(&t.path))
            .collect();
        notes.push(format!(
            "Green-Kubo D* not computed: {} of {} trajectories have no /vacf ({}); it would be \
             over other trajectories than the MSD D*",
            missing.len(),
            trajs.len(),
            missing.join(", ")
        ));
        return Ok(None);
    }
    let mut gk = match vacf::group(&with, dim, "md_reduced_slope", notes) {
        Ok(Some(gk)) => gk,
        Ok(None) => return Ok(None),
        Err(e) => {
            notes.push(format!("Green-Kubo D* not computed: {e}"));
            return Ok(None);
        }
    };
    if let Some(r) = slope {
        let one_each = with.iter().all(|(_, v)| v.units.len() == 1);
        vacf::compare(
            &mut gk,
            r.value,
            r.std_error,
            one_each.then_some(r.member_values.as_slice()),
        );
    }
    Ok(Some(gk))
}

/// The file name of a path, for notes.
fn file_label(p: &std::path::Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The window means of a gas file's shape and cooling ([`GasShapeReport`]) over
/// `tau >= from_tau`; `None` without them, or with fewer than two replicas (no error) or no
/// sample in the window.
fn gas_shape_report(run: &DsmcRun, from_tau: f64) -> Option<GasShapeReport> {
    let shape = run.gas_shape.as_ref()?;
    let window: Vec<usize> = (0..run.tau.len())
        .filter(|&i| run.tau[i] >= from_tau - 1e-9 * from_tau.max(1.0))
        .collect();
    if window.is_empty() || run.replicas < 2 {
        return None;
    }
    let estimate = |rows: &[Vec<f64>]| -> ValueError {
        let per_replica: Vec<f64> = (0..run.replicas)
            .map(|j| window.iter().map(|&i| rows[i][j]).sum::<f64>() / window.len() as f64)
            .collect();
        let (value, std_error) = haff_numerics::stats::mean_and_std_error(&per_replica);
        ValueError { value, std_error }
    };
    Some(GasShapeReport {
        from_tau,
        a2: estimate(&shape.a2),
        a3: estimate(&shape.a3),
        // Row 0 repeats the first interval: the window's rows are intervals inside it.
        cooling_rate: estimate(&shape.cooling_rate),
        a2_van_noije_ernst: haff_theory::a2(run.alpha, run.dim),
        cooling_rate_first_sonine: haff_theory::zeta_star(run.alpha, run.dim),
        theory_measured_bath: None,
    })
}

fn analyse_dsmc(run: &DsmcRun, settings: &Settings) -> Result<GroupReport> {
    let mut notes: Vec<String> = run.notes.clone();
    let stopped = run
        .outcome
        .is_stop()
        .then(|| file_outcome(&run.path, &run.outcome));
    if let Some(s) = &stopped {
        notes.push(format!(
            "the run stopped early ({}{}): analysed up to the stop (tau = {:.3}); its D* is \
             that of a shorter run than the scene asked for",
            s.outcome,
            s.message
                .as_ref()
                .map_or(String::new(), |m| format!(": {m}")),
            run.tau[run.tau.len() - 1]
        ));
    }
    if run.outcome == Outcome::Unknown {
        notes.push(
            "the file has no /parameters@outcome (written before it was recorded): used as a \
             completed run"
                .into(),
        );
    }
    let dim = run.dim;
    let alpha = run.alpha;
    let n = run.tau.len();
    let t_nu0: Vec<f64> = run.time.iter().map(|t| t * run.nu0_initial).collect();
    let primary = if run.bath == "maxwellian" {
        DStarForm::GaussianBath.name()
    } else {
        DStarForm::FirstSonine.name()
    };
    // Cost per replica, pro rata.
    let total_collisions = run
        .tagged_collisions_per_particle
        .as_ref()
        .map(|c| c[n - 1] * run.n_particles as f64);
    let (unit, total): (&'static str, f64) = match (&run.cpu_seconds, total_collisions) {
        (Ok(c), _) => ("cpu_seconds", *c),
        (Err(why), Some(c)) => {
            notes.push(format!(
                "CPU seconds unknown ({why}): cost in collisions of the tagged particles"
            ));
            ("collisions", c)
        }
        (Err(why), None) => {
            notes.push(format!(
                "CPU seconds unknown ({why}) and no observables/tagged_collisions_per_particle: \
                 cost in tau x particles (unit \"tau_particles\", a proxy of the work, not a count)"
            ));
            ("tau_particles", run.tau[n - 1] * run.n_particles as f64)
        }
    };
    let member_costs = vec![total / run.replicas as f64; run.replicas];
    let fraction_at = |i: usize| -> f64 {
        match &run.tagged_collisions_per_particle {
            Some(c) if c[n - 1] > 0.0 => c[i] / c[n - 1],
            _ => run.tau[i] / run.tau[n - 1],
        }
    };
    let mut report = GroupReport {
        kind: Kind::Dsmc,
        method: match run.method {
            DsmcMethod::Msd => "dsmc_msd",
            DsmcMethod::Sine => "dsmc_sine",
        },
        alpha,
        dim: u32::from(dim),
        files: vec![path_string(&run.path)],
        member_kind: "replicas",
        members: run.replicas,
        samples: n,
        n_particles: run.n_particles,
        number_density: run.number_density,
        packing_fraction: None,
        contact_value: None,
        nu0_initial: run.nu0_initial,
        bath: Some(run.bath.clone()),
        primary_theory: primary,
        d_star: None,
        theory: Vec::new(),
        slope: None,
        curve: None,
        msd_line: None,
        sine: None,
        haff: None,
        homogeneity: None,
        cost: None,
        writer_d_star: run
            .writer_d_star
            .map(|(value, std_error)| ValueError { value, std_error }),
        // The writer's window; without one, the D* window's start (set below, once known),
        // never tau = 0, where the gas is still the Maxwellian it started from.
        gas: run
            .fit_from_tau
            .and_then(|from_tau| gas_shape_report(run, from_tau)),
        hcs: None,
        green_kubo: None,
        excluded: Vec::new(),
        stopped,
        outcome_unknown: usize::from(run.outcome == Outcome::Unknown),
        notes: Vec::new(),
    };
    match &run.series {
        DsmcSeries::Msd(rows) => {
            let r_count = run.replicas;
            let unit_slope = msd_reduced(1.0, 1.0, dim);
            let clock: Vec<f64> = run.tau.iter().map(|t| unit_slope * t).collect();
            let ens = Ensemble {
                tau: run.tau.clone(),
                t_nu0: t_nu0.clone(),
                y: (0..r_count)
                    .map(|r| rows.iter().map(|row| row[r]).collect())
                    .collect(),
                clock: vec![clock; r_count],
            };
            let mut bounds = block_bounds(&run.tau, settings.blocks);
            // The writer's fit_from_tau is the end of the transient the scene declared: no
            // plateau starts before it (at strong dissipation the rule alone can accept an
            // early start whose slope is still rising; a block that straddles it is dropped).
            if let Some(from) = run.fit_from_tau {
                let before = bounds.len();
                bounds.retain(|&(first, _)| run.tau[first] >= from - 1e-9 * from.max(1.0));
                if bounds.len() < before {
                    notes.push(format!(
                        "plateau search from the writer's fit_from_tau = {from}: {} of {before} blocks before it left out",
                        before - bounds.len()
                    ));
                }
            }
            match slope::analyse(&ens, &bounds, bounds.len(), &settings.plateau, alpha) {
                Ok(r) => {
                    if !r.plateau.found {
                        notes.push(format!(
                            "no block start passes the plateau test at significance {}; the best window (p = {:.3}) is used",
                            settings.plateau.significance, r.plateau.p_value
                        ));
                    }
                    let slope_v = unit_slope * r.value;
                    let w = r.window;
                    let icpt: Vec<f64> = (w.first_sample..=w.last_sample)
                        .map(|i| mean(&rows[i]) - slope_v * run.tau[i])
                        .collect();
                    report.msd_line = Some(MsdLine {
                        slope: slope_v,
                        intercept: mean(&icpt),
                    });
                    let vals = r.member_values.clone();
                    let mut points = cost::member_points(&member_costs, w.tau_end, |idx| {
                        let v: Vec<f64> = idx.iter().map(|&j| vals[j]).collect();
                        Some(mean_and_std_error(&v))
                    });
                    let cost_at = |i: usize| total * fraction_at(i);
                    points.extend(slope_window_points(
                        &r,
                        &bounds,
                        &cost_at,
                        &run.tau,
                        settings.plateau.min_blocks,
                    ));
                    report.cost = Some(cost_report(unit, &member_costs, points, settings, r.value));
                    report.d_star = Some(DStar {
                        value: r.value,
                        std_error: r.std_error,
                        window: r.window,
                        plateau_found: r.plateau.found,
                        cut_to_homogeneous: false,
                    });
                    report.slope = Some(r);
                }
                Err(AnalysisError::Insufficient { reason, .. }) => {
                    notes.push(format!("D* not measured: {reason}"));
                }
                Err(e) => return Err(e),
            }
            report.curve = Some(slope::curve(&ens, settings.curve_points));
        }
        DsmcSeries::Sine { amplitude, k, q } => {
            let input = SineInput {
                tau: &run.tau,
                t_nu0: &t_nu0,
                amplitude,
                k: *k,
                dim,
            };
            if let Some(q) = q {
                // (E 42): k = q / ((K_d/2) n sigma^(d-1)).
                let expected = haff_theory::reduced_wave_number(*q, run.number_density, 1.0, dim);
                if (expected / k - 1.0).abs() > 1e-9 {
                    notes.push(format!(
                        "the file's reduced wave number k = {k} differs from (E 42) with its q = {q}: {expected}; the file's k is used"
                    ));
                }
            }
            match sine::analyse(
                &input,
                settings.blocks,
                &settings.plateau,
                settings.sine_snr,
                alpha,
            ) {
                Ok(s) => {
                    if !s.plateau.found {
                        notes.push(format!(
                            "no block start passes the plateau test on the local decay rate at significance {}; the best start (p = {:.3}) is used",
                            settings.plateau.significance, s.plateau.p_value
                        ));
                    }
                    let all_window = (s.window.first_sample, s.window.last_sample);
                    let mut points = cost::member_points(&member_costs, s.window.tau_end, |idx| {
                        sine::estimate_subset(&input, idx, all_window)
                    });
                    let all: Vec<usize> = (0..run.replicas).collect();
                    let start = s.window.first_sample;
                    for b in s.blocks.iter().filter(|b| b.span.last_sample > start + 2) {
                        let end = b.span.last_sample;
                        if let Some((d, se)) = sine::estimate_subset(&input, &all, (start, end)) {
                            points.push(CostPoint {
                                subset: Subset::Window,
                                members: run.replicas,
                                groups: 1,
                                window_end_tau: run.tau[end],
                                cost: total * fraction_at(end),
                                d_star: d,
                                std_error: se,
                                dof: run.replicas - 1,
                            });
                        }
                    }
                    report.cost =
                        Some(cost_report(unit, &member_costs, points, settings, s.d_star));
                    report.d_star = Some(DStar {
                        value: s.d_star,
                        std_error: s.d_star_std_error,
                        window: s.window,
                        plateau_found: s.plateau.found,
                        cut_to_homogeneous: false,
                    });
                    report.sine = Some(s);
                }
                Err(AnalysisError::Insufficient { reason, .. }) => {
                    notes.push(format!("D* not measured: {reason}"));
                }
                Err(e) => return Err(e),
            }
        }
    }
    if let Some(d) = &report.d_star {
        report.theory = theory_rows(d.value, d.std_error, alpha, dim);
    }
    if let (None, None, Some(d)) = (&report.gas, run.fit_from_tau, &report.d_star) {
        let from_tau = run.tau[d.window.first_sample];
        report.gas = gas_shape_report(run, from_tau);
        if report.gas.is_some() {
            notes.push(format!(
                "the file has no /parameters@fit_from_tau: the gas's a2, a3, zeta* are averaged \
                 from the D* window's start, tau = {from_tau}"
            ));
        }
    }
    if let (Some(gas), Some(d)) = (report.gas.as_mut(), &report.d_star) {
        match measured_bath_d_star(alpha, dim, gas) {
            Ok((value, last_step, spread_last_terms)) => {
                gas.theory_measured_bath = Some(MeasuredBathTheory {
                    d_star: value,
                    last_step,
                    spread_last_terms,
                    terms: MEASURED_BATH_TERMS,
                    deviation_std_errors: (d.std_error > 0.0)
                        .then(|| (d.value - value) / d.std_error),
                })
            }
            Err(e) => notes.push(format!(
                "converged theory of the measured bath (a2 = {}, a3 = {}, zeta* = {}) not computed: {e}",
                gas.a2.value, gas.a3.value, gas.cooling_rate.value
            )),
        }
    }
    if let Some(why) = report.cost.as_ref().and_then(|c| c.law_not_fitted.as_ref()) {
        notes.push(format!("cost law not fitted: {why}"));
    }
    if let Some(e) = &run.vacf_error {
        notes.push(format!("Green-Kubo D* not computed: {e}"));
    }
    if let Some(v) = &run.vacf {
        // One unit per replica; paired with the MSD's per-replica plateau values.
        let mut gk = match vacf::group(&[(run.path.as_path(), v)], dim, report.method, &mut notes) {
            Ok(gk) => gk,
            Err(e) => {
                notes.push(format!("Green-Kubo D* not computed: {e}"));
                None
            }
        };
        if let (Some(gk), Some(d)) = (gk.as_mut(), &report.d_star) {
            let per_unit = match &report.slope {
                Some(r) if v.units.len() == run.replicas => Some(r.member_values.as_slice()),
                Some(_) => {
                    notes.push(format!(
                        "Green-Kubo: vacf_units = {} but {} replicas: the difference is not \
                         paired per replica (errors combined)",
                        v.units.len(),
                        run.replicas
                    ));
                    None
                }
                None => None,
            };
            vacf::compare(gk, d.value, d.std_error, per_unit);
        }
        report.green_kubo = gk;
    }
    report.notes = notes;
    Ok(report)
}
