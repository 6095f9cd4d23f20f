//! `haff run` for `kind = "md"` scenes: every (alpha, trajectory) pair is an independent job
//! with its own RNG stream, run in parallel by rayon and written to its own H5MD file; the
//! summary per alpha compares the cooling with Haff's law and reports the homogeneity
//! indicators.
//!
//! A trajectory ends in exactly one outcome, written to its file (`/parameters/outcome`, and
//! `outcome_message` for a stop) and to `summary.json`: `completed`, `at_rest` (every particle
//! stopped: `T = 0`), or a typed stop that keeps the samples taken so far —
//! `inelastic_collapse`, `no_progress` (the engine's diagnostics), `resource_bound` (more
//! samples than [`MAX_SAMPLES_PER_RUN`]) or `float_range` (the real time or velocity scale at
//! the end of the float range: the engine's [`MdError::BeyondFloatRange`]). A stopped trajectory does not stop the others; the
//! run then exits non-zero, naming each stop.
//!
//! Temperatures are handled as `ln T` throughout (the engine's exact `ln T_real`), so a run
//! whose temperature falls below the float range (`T < 1e-308`) keeps correct Haff ratios,
//! `tau` and an exact `observables/ln_temperature`; `observables/temperature` then underflows
//! to 0.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::bail;
use crate::error::{Context, Result};
use glam::{DVec2, DVec3};
use haff_dsmc::fit::mean_and_std_error;
use haff_io::config::{
    MdObservables, MdScene, MdStart, MsdParticles, QueueChoice, SamplingGrid, Scene, SceneBody,
    ScenePoint,
};
use haff_io::h5md::{H5mdReader, H5mdWriter, ParticleFields, RunInfo};
use haff_md::observables::{mean_square_displacement, scaled_speeds, CoarseGrid, VelocityMoments};
use haff_md::{
    EventQueue, FastQueue, MdError, MdParams, NoObserver, ReferenceQueue, Simulation, Stop,
    StopReason, Vector, DEFAULT_RESCALE_BELOW,
};
use haff_numerics::cpu_time::thread_cpu_seconds;
use haff_numerics::speed_histogram::{PowerSums, SpeedHistogram};
use haff_theory::{
    binary_collisions, collisions_per_particle, nu0, sqrt_temperature_integral, Dim, HaffCooling,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{checkpoint_path, partial_path, sync_parent, Dec, Enc, Owner};
use crate::manifest::{
    keep_unverified_aside, sha256_file, verify_task_record, write_atomically, ManifestRecorder,
    TaskRecord,
};
use crate::output::SUMMARY_FILE;

use crate::progress::Progress;
use crate::resources::MAX_SAMPLES_PER_RUN;
use crate::tasks::{plan_run, RunPlan, TaskInfo};
use crate::{RunOptions, CREATOR_VERSION};

/// Progress units per trajectory (its run is reported in thousandths).
const PROGRESS_UNITS: u64 = 1000;

/// One trajectory's job: a task of the run.
pub struct Job {
    /// Position of `alpha` in the scene's alpha list (written to the file).
    pub alpha_index: usize,
    pub alpha: f64,
    pub trajectory: usize,
    /// The trajectory's RNG seed ([`crate::seeds::trajectory_seed`]).
    pub seed: u64,
    /// The output file, relative to the run's output directory.
    pub file: PathBuf,
}

/// How a trajectory ended.
#[derive(Clone, Debug, PartialEq)]
enum Outcome {
    /// It reached the end of the run.
    Completed,
    /// Every particle came to rest (`T = 0`) before the end: nothing more can happen.
    AtRest,
    /// A typed stop; the file holds the samples up to it.
    Stopped {
        /// `inelastic_collapse`, `no_progress`, `resource_bound` or `float_range`.
        kind: &'static str,
        /// The diagnostic, with what to change.
        message: String,
    },
}

impl Outcome {
    fn name(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::AtRest => "at_rest",
            Outcome::Stopped { kind, .. } => kind,
        }
    }

    fn message(&self) -> Option<&str> {
        match self {
            Outcome::Completed => None,
            Outcome::AtRest => Some(
                "every particle came to rest before the end of the run (T = 0, so \
                 ln_temperature = -inf at the last sample)",
            ),
            Outcome::Stopped { message, .. } => Some(message),
        }
    }

    /// The typed stop an engine error is, or `None` for other errors (which fail the run).
    fn of_engine_error(err: &MdError) -> Option<Outcome> {
        let kind = match err {
            MdError::InelasticCollapse { .. } => "inelastic_collapse",
            MdError::NoProgress { .. } => "no_progress",
            MdError::BeyondFloatRange { .. } => "float_range",
            _ => return None,
        };
        Some(Outcome::Stopped {
            kind,
            message: err.to_string(),
        })
    }
}

/// The per-sample series of one trajectory that the HCS check needs (kept in memory: 7
/// numbers per sample).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Series {
    time: Vec<f64>,
    ln_temperature: Vec<f64>,
    tau: Vec<f64>,
    /// density_rms, density_rms_ideal, flow_energy_ratio, flow_energy_ratio_ideal.
    homogeneity: Option<[Vec<f64>; 4]>,
}

/// What one trajectory reports for the summary (also kept, with its series, in the run's
/// results folder, [`RESULTS_DIR`], so that a resumed run or another process can summarise
/// a point without re-running its trajectories).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct TrajectoryResult {
    alpha: f64,
    trajectory: usize,
    file: PathBuf,
    /// `completed`, `at_rest`, or the typed stop (see the module docs).
    outcome: String,
    /// The diagnostic of a stop (null when completed).
    outcome_message: Option<String>,
    samples: usize,
    /// Binary collisions after equilibration.
    collisions: u64,
    /// Collisions per particle, `2 x collisions / N`.
    collisions_per_particle: f64,
    real_time: f64,
    /// t nu0(0) at the end (nu0 of (E 35) at T(0) = 1, Boltzmann).
    reduced_time: f64,
    /// T at the end, units of T(0) (0 when below the float range: see `ln_temperature`).
    temperature: f64,
    /// ln T at the end (exact).
    ln_temperature: f64,
    /// T / T_Haff at the end (Enskog-corrected zeta, first Sonine).
    temperature_over_haff: f64,
    /// Largest |T / T_Haff - 1| over the samples (those where it is finite).
    max_haff_deviation: f64,
    /// Samples whose T / T_Haff was not finite, left out of `max_haff_deviation`.
    non_finite_haff_ratios: usize,
    /// Largest density rms over its ideal-gas value (if homogeneity was asked for).
    max_density_rms_over_ideal: Option<f64>,
    /// Largest flow/thermal energy ratio over its ideal-gas value.
    max_flow_ratio_over_ideal: Option<f64>,
    /// Velocity rescales during the run.
    rescales: u64,
    /// CPU seconds of the trajectory's thread (`CLOCK_THREAD_CPUTIME_ID`; the trajectory runs
    /// on one thread), equilibration and file writing included; null if the clock is missing.
    cpu_seconds: Option<f64>,
    /// Wall-clock seconds of the trajectory.
    wall_seconds: f64,
    /// The HCS series: in the task's result record ([`ResultRecord::series`]), never in
    /// summary.json (a sweep point's summary would hold every sample of every trajectory).
    /// Read here only from result records written before the series had its own field.
    #[serde(default, skip_serializing)]
    series: Series,
    /// Per `[[md.species]]`, the mean of `T_s / T` over the second half of the samples; absent
    /// for one species.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    species_temperature_ratio: Option<Vec<f64>>,
    /// `[md.rough]`: the mean of `T_rot/T_tr` over the second half of the samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rotational_temperature_ratio: Option<f64>,
}

impl Series {
    fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

/// The per-alpha summary.
#[derive(Clone, Debug, Serialize)]
struct AlphaSummary {
    alpha: f64,
    trajectories: usize,
    zeta_star_theory: f64,
    contact_value: f64,
    mean_collisions_per_particle: f64,
    mean_reduced_time: f64,
    mean_temperature_over_haff: f64,
    /// Standard error between trajectories; null with one trajectory (see `notes`).
    stderr_temperature_over_haff: Option<f64>,
    max_haff_deviation: f64,
    max_density_rms_over_ideal: Option<f64>,
    max_flow_ratio_over_ideal: Option<f64>,
    /// Trajectories per outcome (`completed`, `at_rest`, typed stops).
    outcomes: std::collections::BTreeMap<String, usize>,
    /// CPU seconds summed over the trajectories (each one's thread CPU time); null if a
    /// trajectory's CPU clock was not available (see `notes`).
    cpu_seconds: Option<f64>,
    /// Wall-clock seconds summed over the trajectories.
    wall_seconds: f64,
    /// Whether the gas left the homogeneous cooling state by the rules of `haff-analyze`
    /// (`haff_analysis::hcs`); null when that could not be tested (see `hcs_warnings`).
    left_hcs: Option<bool>,
    /// The HCS check in words: which alpha left the HCS, from when, by how much, and which
    /// observables show it; or why it could not be checked.
    hcs_warnings: Vec<String>,
    /// Why a field is null, and other remarks.
    notes: Vec<String>,
    /// Per `[[md.species]]` (absent for one species): its constants and `T_s / T` with its
    /// standard error between trajectories.
    #[serde(skip_serializing_if = "Option::is_none")]
    species: Option<Vec<SpeciesSummary>>,
    /// `[md.rough]`: `T_rot/T_tr` and the Maxwellian theory (absent for smooth particles).
    #[serde(skip_serializing_if = "Option::is_none")]
    rough: Option<RoughMdSummary>,
}

/// Rough particles in the per-alpha summary (docs/kinetic_theory.md §9).
#[derive(Clone, Debug, Serialize)]
struct RoughMdSummary {
    beta: f64,
    kappa: f64,
    /// Mean over trajectories of each one's mean `T_rot/T_tr` over the second half of its
    /// samples.
    temperature_ratio: Option<f64>,
    /// Its standard error between trajectories (null with one).
    stderr_temperature_ratio: Option<f64>,
    /// The Maxwellian HCS ratio (null for `beta = -1`: none exists).
    temperature_ratio_maxwellian: Option<f64>,
    /// The Maxwellian HCS cooling rate `zeta*` (the Haff law compared with, times `g_e`);
    /// null for a mixture (no rough mixture theory in haff).
    cooling_rate_maxwellian: Option<f64>,
    /// The first-Sonine `D*` (dilute); `haff-analyze` measures D*. Null for a mixture.
    d_star_first_sonine: Option<f64>,
}

/// One species of the per-alpha summary.
#[derive(Clone, Debug, Serialize)]
struct SpeciesSummary {
    name: String,
    count: usize,
    /// Units of `m`.
    mass: f64,
    /// Units of `sigma`.
    diameter: f64,
    /// Mean over trajectories of each one's mean `T_s / T` over the second half of its
    /// samples (`T` the temperature of the whole gas, `sum m v^2 / (d N)`).
    temperature_ratio: Option<f64>,
    /// Its standard error between trajectories (null with one trajectory).
    stderr_temperature_ratio: Option<f64>,
    /// `T_s / T_1` against the first species (the gas), mean over trajectories of each
    /// one's ratio of the two second-half means; null for the first species itself.
    temperature_ratio_to_gas: Option<f64>,
    /// Its standard error between trajectories.
    stderr_temperature_ratio_to_gas: Option<f64>,
    /// The tracer-limit theory of `T_s / T_1`: the converged Boltzmann-Lorentz solution for
    /// an intruder of this mass, size and `alpha0` in the dilute first species's HCS (first
    /// Sonine gas; docs/kinetic_theory.md §8.7). Null for the first species, and where the
    /// first species holds less than 95 % of the particles (not the tracer limit).
    tracer_theory_temperature_ratio: Option<f64>,
}

#[derive(Serialize)]
struct Summary<'a> {
    kind: &'static str,
    config: String,
    dim: u32,
    n_particles: usize,
    packing_fraction: f64,
    seed: u64,
    wall_seconds: f64,
    alphas: Vec<AlphaSummary>,
    trajectories: &'a [TrajectoryResult],
}

/// The identity of an MD sweep point, from which its trajectories' seeds derive: the same
/// physics gives the same seeds whatever else a scene or sweep holds.
pub fn md_point_key(md: &MdScene, alpha: f64) -> String {
    format!(
        "md d={} N={} phi={:?} alpha={}",
        u32::from(md.dim),
        md.n_particles,
        md.packing_fraction,
        haff_io::config::alpha_file_label(alpha)
    )
}

/// Runs an MD scene (all its tasks, or those `options` selects) into `out_dir`. Each task
/// runs in the dimension of its own sweep point: a sweep may hold disks and spheres.
pub fn run(scene: &Scene, _md: &MdScene, out_dir: &Path, options: &RunOptions) -> Result<()> {
    let start = Instant::now();
    // Tasks an earlier run finished (with `resume`) are verified by their result records (the
    // file's checksum and the task's spec); anything not verified runs again.
    let RunPlan {
        points,
        all_tasks,
        todo,
        recorder,
    } = plan_run(scene, out_dir, options, |task| {
        Ok(verified_result(out_dir, task)?.map(|r| r.record))
    })?;
    for point in &points {
        let dir = out_dir.join(&point.name);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create the point folder {}", dir.display()))?;
    }
    let progress =
        Progress::with_tasks("md", todo.len() as u64 * PROGRESS_UNITS, todo.len() as u64);
    let cancelled = AtomicBool::new(false);
    // `None`: not started because another task had failed (that task's error is reported).
    let results: Vec<Option<Result<TrajectoryResult>>> = todo
        .par_iter()
        .map(|task| {
            if cancelled.load(Ordering::Relaxed) {
                return None;
            }
            let point = &points[task.point_index].scene;
            let dim = match &point.body {
                SceneBody::Md(md) => md.dim,
                SceneBody::Dsmc(dsmc) => dsmc.dim,
            };
            // The point's dimension, not the base table's (regression: a sweep over dim ran
            // every point in the base table's dimension).
            let result = match dim {
                Dim::Two => run_task::<DVec2>(point, task, out_dir, &progress, &recorder, options),
                Dim::Three => {
                    run_task::<DVec3>(point, task, out_dir, &progress, &recorder, options)
                }
            };
            // A failure (not a typed stop, which is an outcome) ends the run: the others
            // need not finish.
            if result.is_err() {
                cancelled.store(true, Ordering::Relaxed);
            }
            Some(result.with_context(|| format!("task {} ({})", task.index, task.name)))
        })
        .collect();
    progress.finish();
    recorder.flush()?;
    // The first error in task order, after every task has ended; a task left out because of
    // a failure is never reported in place of that failure.
    let mut finished = Vec::with_capacity(results.len());
    let mut first_error = None;
    for result in results {
        match result {
            Some(Ok(r)) => finished.push(r),
            Some(Err(e)) => {
                first_error.get_or_insert(e);
            }
            None => {}
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    if finished.len() != todo.len() {
        bail!("tasks were cancelled without a failed task (a bug of the runner)");
    }
    let results = finished;

    // Summaries of every point whose tasks are all finished, by this run or recorded ones
    // (other processes of a cluster array may have finished some): their result records,
    // for files that exist with the recorded size (checksums were verified when tasks were
    // skipped; re-hashing every file of a large sweep at every end would cost more than
    // the tasks).
    let mut rows: Vec<SweepRow> = Vec::new();
    let mut plain_summaries = None;
    for (point_index, point) in points.iter().enumerate() {
        let SceneBody::Md(md) = &point.scene.body else {
            continue;
        };
        let tasks: Vec<&TaskInfo> = all_tasks
            .iter()
            .filter(|t| t.point_index == point_index)
            .collect();
        let mut point_results = Vec::new();
        for task in &tasks {
            let fresh = todo
                .iter()
                .position(|t| t.index == task.index)
                .map(|i| results[i].clone());
            let result = match fresh {
                Some(r) => Some(r),
                None => load_record(out_dir, task)
                    .ok()
                    .filter(|r| {
                        r.record.spec == task.spec
                            && std::fs::metadata(out_dir.join(&task.file))
                                .is_ok_and(|m| m.len() == r.record.bytes)
                    })
                    .map(|r| r.result),
            };
            if let Some(r) = result {
                point_results.push(r);
            }
        }
        if point_results.len() < tasks.len() {
            rows.extend(
                md.alpha
                    .0
                    .iter()
                    .map(|&alpha| SweepRow::pending(point, md, alpha, &point_results)),
            );
            continue;
        }
        let summaries: Vec<AlphaSummary> = md
            .alpha
            .0
            .iter()
            .map(|&alpha| summarise(md, alpha, &point_results))
            .collect();
        rows.extend(summaries.iter().map(|s| SweepRow::of(point, md, s)));
        let summary = Summary {
            kind: "md",
            config: scene.source_path.display().to_string(),
            dim: u32::from(md.dim),
            n_particles: md.n_particles,
            packing_fraction: md.packing_fraction,
            seed: scene.seed,
            wall_seconds: start.elapsed().as_secs_f64(),
            alphas: summaries.clone(),
            trajectories: &point_results,
        };
        let path = out_dir.join(&point.name).join(SUMMARY_FILE);
        write_atomically(
            &path,
            (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
        )?;
        if scene.sweep.is_none() {
            plain_summaries = Some((md.clone(), summaries));
        }
    }
    match (&plain_summaries, &scene.sweep) {
        (Some((md, summaries)), None) => print_summary(md, summaries),
        _ => {
            print_sweep_table(&rows);
            let path = out_dir.join(SWEEP_SUMMARY_FILE);
            write_atomically(
                &path,
                (serde_json::to_string_pretty(&rows)? + "\n").as_bytes(),
            )?;
            eprintln!("haff: wrote {}", path.display());
        }
    }
    eprintln!(
        "haff: {} task(s) run in {:.1} s into {} (manifest: {})",
        results.len(),
        start.elapsed().as_secs_f64(),
        out_dir.display(),
        out_dir.join(crate::manifest::MANIFEST_FILE).display()
    );
    // Typed stops fail the run; `at_rest` (the gas came to rest) is an end, not a failure.
    let stopped: Vec<String> = results
        .iter()
        .filter(|r| !matches!(r.outcome.as_str(), "completed" | "at_rest"))
        .map(|r| {
            format!(
                "{}: {}: {}",
                r.file.display(),
                r.outcome,
                r.outcome_message.as_deref().unwrap_or("")
            )
        })
        .collect();
    if !stopped.is_empty() {
        bail!(
            "{} of {} trajectories did not complete (their files keep the samples up to the stop, \
             with /parameters/outcome):\n  {}",
            stopped.len(),
            results.len(),
            stopped.join("\n  ")
        );
    }
    Ok(())
}

/// Folder of the per-task result records (see [`crate::manifest::RESULTS_DIR`]).
pub use crate::manifest::RESULTS_DIR;

/// File name of a sweep's table of points.
pub const SWEEP_SUMMARY_FILE: &str = "sweep_summary.json";

fn result_path(out_dir: &Path, task: &TaskInfo) -> PathBuf {
    crate::manifest::result_record_path(out_dir, task)
}

/// A finished task's record: the manifest entry (with the file's checksum) and the result.
#[derive(Serialize, Deserialize)]
struct ResultRecord {
    record: TaskRecord,
    result: TrajectoryResult,
    /// The trajectory's HCS series (what a point's summary needs for its HCS verdict).
    #[serde(default, skip_serializing_if = "Series::is_empty")]
    series: Series,
}

fn load_record(out_dir: &Path, task: &TaskInfo) -> Result<ResultRecord> {
    let path = result_path(out_dir, task);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut record: ResultRecord = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a result record", path.display()))?;
    if !record.series.is_empty() {
        record.result.series = std::mem::take(&mut record.series);
    }
    Ok(record)
}

/// The record of `task` if it finished: a result record with the task's spec whose file
/// exists and matches the recorded checksum. `None` when the task has no record (never
/// finished); an error says why an existing record does not verify.
fn verified_result(out_dir: &Path, task: &TaskInfo) -> Result<Option<ResultRecord>> {
    if !result_path(out_dir, task).exists() {
        return Ok(None);
    }
    let record = load_record(out_dir, task)?;
    verify_task_record(out_dir, task, &record.record)?;
    Ok(Some(record))
}

mod marks;
mod observers;
mod species;
mod summary;
mod task;
mod trajectory;

use marks::*;
use observers::*;
pub(crate) use species::md_mixture;
use summary::*;
use task::*;
use trajectory::*;

#[cfg(test)]
mod tests;
