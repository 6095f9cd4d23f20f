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

/// Runs one task and records it: the result record, then the manifest entry (the file's
/// checksum), so that a task is only ever marked complete after its file and record exist.
fn run_task<V: Vector>(
    scene: &Scene,
    task: &TaskInfo,
    out_dir: &Path,
    progress: &Progress,
    recorder: &ManifestRecorder,
    options: &RunOptions,
) -> Result<TrajectoryResult> {
    let SceneBody::Md(md) = &scene.body else {
        bail!("task {}: not an MD point", task.name);
    };
    let job = Job {
        alpha_index: task.alpha_index,
        alpha: task.alpha,
        trajectory: task.trajectory,
        seed: task.seed,
        file: task.file.clone(),
    };
    // A file of this task that is not verified complete (a run killed after writing it, or a
    // file that no longer matches its checksum) is kept aside, never overwritten.
    let file = out_dir.join(&task.file);
    keep_unverified_aside(&file)?;
    let result = match md.engine.queue {
        QueueChoice::Fast => {
            run_trajectory::<V, FastQueue>(scene, md, &job, out_dir, progress, options)
        }
        QueueChoice::Reference => {
            run_trajectory::<V, ReferenceQueue>(scene, md, &job, out_dir, progress, options)
        }
    }?;
    let bytes = std::fs::metadata(&file)
        .with_context(|| format!("cannot read {}", file.display()))?
        .len();
    let record = TaskRecord {
        file: task.file.to_string_lossy().into_owned(),
        sha256: sha256_file(&file)?,
        bytes,
        outcome: result.outcome.clone(),
        seed: task.seed.to_string(),
        spec: task.spec.clone(),
        collisions: result.collisions,
        cpu_seconds: result.cpu_seconds,
        // The trajectory's own, over every segment of a resumed one.
        wall_seconds: result.wall_seconds,
    };
    let record_path = result_path(out_dir, task);
    if let Some(dir) = record_path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut full = ResultRecord {
        record: record.clone(),
        series: result.series.clone(),
        result,
    };
    write_atomically(&record_path, serde_json::to_string(&full)?.as_bytes())?;
    recorder.record(&task.name, record)?;
    full.result.series = full.series;
    let result = full.result;
    progress.task_finished(result.collisions);
    Ok(result)
}

/// One row of a sweep's table: a point and alpha.
#[derive(Clone, Debug, Serialize)]
struct SweepRow {
    point: String,
    dim: u32,
    n_particles: usize,
    packing_fraction: f64,
    alpha: f64,
    /// Trajectories the point runs, and how many have finished.
    trajectories: usize,
    finished: usize,
    /// The per-alpha summary once every trajectory of the point finished.
    summary: Option<AlphaSummary>,
}

impl SweepRow {
    fn of(point: &ScenePoint, md: &MdScene, s: &AlphaSummary) -> SweepRow {
        SweepRow {
            point: point.name.clone(),
            dim: u32::from(md.dim),
            n_particles: md.n_particles,
            packing_fraction: md.packing_fraction,
            alpha: s.alpha,
            trajectories: md.trajectories,
            finished: s.trajectories,
            summary: Some(s.clone()),
        }
    }

    fn pending(
        point: &ScenePoint,
        md: &MdScene,
        alpha: f64,
        done: &[TrajectoryResult],
    ) -> SweepRow {
        SweepRow {
            point: point.name.clone(),
            dim: u32::from(md.dim),
            n_particles: md.n_particles,
            packing_fraction: md.packing_fraction,
            alpha,
            trajectories: md.trajectories,
            finished: done.iter().filter(|r| r.alpha == alpha).count(),
            summary: None,
        }
    }
}

/// The sweep's table: one line per point and alpha.
fn print_sweep_table(rows: &[SweepRow]) {
    println!(
        "{:<24} {:>7} {:>9} {:>20} {:>10} {:>14} {:>9} {:>9}",
        "point",
        "alpha",
        "traj",
        "T/T_Haff at end",
        "max|dev|",
        "rho_rms/ideal",
        "left HCS",
        "cpu s"
    );
    for r in rows {
        let Some(s) = &r.summary else {
            println!(
                "{:<24} {:>7.4} {:>4}/{:<4} (not all trajectories finished yet: `haff run --resume` runs the rest)",
                r.point, r.alpha, r.finished, r.trajectories
            );
            continue;
        };
        let error_bar = s
            .stderr_temperature_over_haff
            .map_or("n/a".to_string(), |e| format!("{e:.5}"));
        println!(
            "{:<24} {:>7.4} {:>9} {:>11.5} +- {:<7} {:>9.2e} {:>14} {:>9} {:>9}",
            r.point,
            r.alpha,
            s.trajectories,
            s.mean_temperature_over_haff,
            error_bar,
            s.max_haff_deviation,
            s.max_density_rms_over_ideal
                .map_or("-".to_string(), |v| format!("{v:.2}")),
            s.left_hcs.map_or("n/a", |l| if l { "yes" } else { "no" }),
            s.cpu_seconds
                .map_or("n/a".to_string(), |c| format!("{c:.1}"))
        );
    }
    println!("(D* per point: haff-analyze on the output folder; HCS warnings in each point's summary.json)");
}

/// The next sampling target and the end of the run, as engine stop conditions.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mark {
    Collisions(u64),
    Time(f64),
}

impl Mark {
    fn reached<V: Vector, Q: EventQueue>(self, sim: &Simulation<V, Q>) -> bool {
        match self {
            Mark::Collisions(c) => sim.collisions() >= c,
            // The clock stops exactly on a real-time limit, but real time is rebuilt from the
            // engine clock and the velocity scale, so allow a few ulps of round-off.
            Mark::Time(t) => sim.real_time() >= t - 8.0 * f64::EPSILON * t.abs(),
        }
    }

    fn stop(self) -> Stop {
        match self {
            Mark::Collisions(c) => Stop::at_collisions(c),
            Mark::Time(t) => Stop::at_real_time(t),
        }
    }

    /// Stop at whichever of the two marks comes first (a `Stop` holds one limit per kind).
    fn first_of(self, other: Mark) -> Stop {
        match (self, other) {
            (Mark::Collisions(a), Mark::Collisions(b)) => Stop::at_collisions(a.min(b)),
            (Mark::Time(a), Mark::Time(b)) => Stop::at_real_time(a.min(b)),
            (Mark::Collisions(c), Mark::Time(t)) | (Mark::Time(t), Mark::Collisions(c)) => {
                Stop::at_collisions(c).or_real_time(t)
            }
        }
    }

    /// Fraction of the run done, for progress.
    fn fraction<V: Vector, Q: EventQueue>(self, sim: &Simulation<V, Q>) -> f64 {
        match self {
            Mark::Collisions(c) => sim.collisions() as f64 / c.max(1) as f64,
            Mark::Time(t) => sim.real_time() / t,
        }
    }
}

/// The k-th sampling mark (k >= 1; k = 0 is the start), or None past the grid's last point.
fn sampling_mark(grid: SamplingGrid, k: u64, n: usize, end: Mark) -> Option<Mark> {
    match grid {
        SamplingGrid::EveryCollisionsPerParticle(dc) => {
            Some(Mark::Collisions(binary_collisions(k as f64 * dc, n) as u64))
        }
        // Refused for MD by the config validator (and by `run_trajectory`): tau is measured.
        SamplingGrid::EveryTau(_) => None,
        SamplingGrid::EveryTime(dt) => Some(Mark::Time(k as f64 * dt)),
        SamplingGrid::Log { points, first_time } => {
            // Log-spaced in the run's own measure: time, or collisions per particle (the marks
            // are binary collisions, so a first point in collisions per particle is halved).
            if k > points as u64 {
                return None;
            }
            let (total, is_time) = match end {
                Mark::Time(t) => (t, true),
                Mark::Collisions(c) => (c as f64, false),
            };
            let first = match first_time {
                Some(f) if is_time => f.min(total),
                Some(f) => binary_collisions(f, n).min(total),
                None => total * 0.01,
            };
            let x = if points <= 1 {
                total
            } else {
                first * (total / first).powf((k - 1) as f64 / (points - 1) as f64)
            };
            Some(if is_time {
                Mark::Time(x)
            } else {
                Mark::Collisions(x.round() as u64)
            })
        }
    }
}

/// The index `k > after` of the first sampling mark not yet reached, or None if the grid has
/// none left. Marks do not decrease with `k`, so "reached" is true up to some index and false
/// after: uniform grids find the first unreached index by an exponential then a binary search
/// (from an estimate of the index at the current count or time), so a grid far finer than the
/// dynamics (e.g. `every_collisions_per_particle = 1e-300`, where astronomically many marks round to the same
/// collision count) costs a few dozen evaluations instead of a loop without end. The log grid
/// has at most `log_points` marks and is stepped through.
fn next_mark<V: Vector, Q: EventQueue>(
    grid: SamplingGrid,
    after: u64,
    n: usize,
    end: Mark,
    sim: &Simulation<V, Q>,
) -> Option<(u64, Mark)> {
    let unreached = |k: u64| sampling_mark(grid, k, n, end).filter(|m| !m.reached(sim));
    let estimate = match grid {
        SamplingGrid::EveryCollisionsPerParticle(dc) => {
            sim.collisions() as f64 / (0.5 * dc * n as f64)
        }
        SamplingGrid::EveryTau(_) => return None,
        SamplingGrid::EveryTime(dt) => sim.real_time() / dt,
        SamplingGrid::Log { .. } => {
            let mut k = after + 1;
            loop {
                let mark = sampling_mark(grid, k, n, end)?;
                if !mark.reached(sim) {
                    return Some((k, mark));
                }
                k += 1;
            }
        }
    };
    // Exponential search for an unreached index `hi`, starting near the estimate.
    let first = after.saturating_add(1);
    let mut hi = if estimate.is_finite() && estimate > first as f64 {
        // `as` saturates at u64::MAX for estimates beyond it.
        estimate as u64
    } else {
        first
    };
    let mut step = 1u64;
    while unreached(hi).is_none() {
        if hi == u64::MAX {
            // No representable mark lies ahead: the grid is exhausted.
            return None;
        }
        hi = hi.saturating_add(step);
        step = step.saturating_mul(2);
    }
    // Binary search in [first, hi] for the first unreached index.
    let mut lo = first;
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if unreached(mid).is_some() {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    unreached(lo).map(|mark| (lo, mark))
}

/// Collisions between two looks at the wall clock (for checkpoints) inside one sampling
/// interval: a clock read per chunk, never one per event.
const CHECKPOINT_CHUNK_COLLISIONS: u64 = 100_000;

/// One observable of a trajectory file, in the order the file holds them.
struct ObservableSpec {
    name: &'static str,
    unit: &'static str,
    width: usize,
}

/// The observables a scene asks for, in file order.
fn observable_specs(obs: &MdObservables, tagged: usize, d: usize) -> Vec<ObservableSpec> {
    let spec = |name, unit, width| ObservableSpec { name, unit, width };
    let mut specs = Vec::new();
    if obs.temperature {
        specs.push(spec("temperature", "T(0)", 1));
        specs.push(spec("ln_temperature", "ln(T / T(0))", 1));
    }
    if obs.kinetic_energy {
        specs.push(spec("kinetic_energy", "T(0)", 1));
    }
    if obs.momentum {
        specs.push(spec("momentum", "sqrt(m T(0))", d));
    }
    if obs.collisions {
        specs.push(spec("collisions_per_particle", "1", 1));
        specs.push(spec(
            "tau",
            "1 (E 36) with g_e nu0, Haff-exact quadrature between samples",
            1,
        ));
    }
    if tagged > 0 {
        specs.push(spec("msd", "sigma^2", 1));
    }
    if obs.a2 {
        specs.push(spec("a2", "1", 1));
    }
    if obs.homogeneity {
        for name in [
            "homogeneity/density_rms",
            "homogeneity/density_rms_ideal",
            "homogeneity/flow_energy_ratio",
            "homogeneity/flow_energy_ratio_ideal",
        ] {
            specs.push(spec(name, "1", 1));
        }
    }
    specs
}

/// A trajectory's samples, kept in memory until its file is written in one pass at the end.
#[derive(Clone, Debug, Default, PartialEq)]
struct Recorded {
    /// Step (collision count) and real time of each sample.
    steps: Vec<i64>,
    times: Vec<f64>,
    /// Per observable (in [`observable_specs`] order), `width` values per sample.
    values: Vec<Vec<f64>>,
    /// Particle frames: step, time, and `N d` positions / images / velocities each.
    frame_steps: Vec<i64>,
    frame_times: Vec<f64>,
    frame_positions: Vec<f64>,
    frame_images: Vec<i32>,
    frame_velocities: Vec<f64>,
}

/// Everything the sampling loop carries between samples besides the engine: what a checkpoint
/// saves with the engine state.
#[derive(Clone, Debug, PartialEq)]
struct LoopState {
    /// Index of the last sampling mark taken or aimed at.
    k: u64,
    /// The mark being advanced to (`None`: the end of the run).
    target: Option<Mark>,
    samples: usize,
    tau_e36: f64,
    /// (real time, ln T) of the previous sample.
    last: (f64, f64),
    max_haff_deviation: f64,
    non_finite_haff_ratios: usize,
    max_density: Option<f64>,
    max_flow: Option<f64>,
    /// Temperature at the origin (units of T(0)): 1 after the equilibration, the frame's
    /// temperature for a start from a frame.
    temperature0: f64,
    /// CPU and wall seconds the trajectory used before the current process took it up (0
    /// for a fresh start; what a checkpoint recorded when resumed), so that a resumed task's
    /// cost counts every segment. `None`: the CPU clock was unavailable in some segment.
    cpu_before: Option<f64>,
    wall_before: f64,
    series: Series,
    recorded: Recorded,
    /// Unwrapped start positions of the tagged particles (MSD), `d` numbers each.
    unwrapped_start: Vec<f64>,
    /// `[output.speed_histogram]`: the trajectory's histogram so far.
    speed_histogram: Option<SpeedHistogram>,
    /// `[output.vacf]`: the trajectory's velocity autocorrelation so far.
    vacf: Option<crate::vacf::MdVacf>,
}

impl Mark {
    fn encode(this: Option<Mark>, e: &mut Enc) {
        match this {
            None => e.u64(0),
            Some(Mark::Collisions(c)) => {
                e.u64(1);
                e.u64(c);
            }
            Some(Mark::Time(t)) => {
                e.u64(2);
                e.f64(t);
            }
        }
    }

    fn decode(d: &mut Dec) -> std::result::Result<Option<Mark>, String> {
        Ok(match d.u64()? {
            0 => None,
            1 => Some(Mark::Collisions(d.u64()?)),
            2 => Some(Mark::Time(d.f64()?)),
            tag => return Err(format!("unknown sampling mark kind {tag}")),
        })
    }
}

fn encode_option(e: &mut Enc, x: Option<f64>) {
    match x {
        None => e.u64(0),
        Some(v) => {
            e.u64(1);
            e.f64(v);
        }
    }
}

fn decode_option(d: &mut Dec) -> std::result::Result<Option<f64>, String> {
    Ok(match d.u64()? {
        0 => None,
        1 => Some(d.f64()?),
        tag => return Err(format!("bad option tag {tag}")),
    })
}

impl LoopState {
    fn encode(&self) -> Vec<u8> {
        let mut e = Enc::default();
        e.u64(self.k);
        Mark::encode(self.target, &mut e);
        e.u64(self.samples as u64);
        e.f64(self.tau_e36);
        e.f64(self.last.0);
        e.f64(self.last.1);
        e.f64(self.max_haff_deviation);
        e.u64(self.non_finite_haff_ratios as u64);
        encode_option(&mut e, self.max_density);
        encode_option(&mut e, self.max_flow);
        e.f64(self.temperature0);
        encode_option(&mut e, self.cpu_before);
        e.f64(self.wall_before);
        e.f64s(&self.series.time);
        e.f64s(&self.series.ln_temperature);
        e.f64s(&self.series.tau);
        match &self.series.homogeneity {
            None => e.u64(0),
            Some(h) => {
                e.u64(1);
                for v in h {
                    e.f64s(v);
                }
            }
        }
        let r = &self.recorded;
        e.i64s(&r.steps);
        e.f64s(&r.times);
        e.u64(r.values.len() as u64);
        for v in &r.values {
            e.f64s(v);
        }
        e.i64s(&r.frame_steps);
        e.f64s(&r.frame_times);
        e.f64s(&r.frame_positions);
        e.i32s(&r.frame_images);
        e.f64s(&r.frame_velocities);
        e.f64s(&self.unwrapped_start);
        match &self.speed_histogram {
            None => e.u64(0),
            Some(h) => {
                e.u64(1);
                e.f64(h.c_max());
                e.f64s(&h.counts_f64());
                e.u64(h.overflow);
                e.f64s(&h.sums.to_array());
                e.u64(h.samples);
            }
        }
        match &self.vacf {
            None => e.u64(0),
            Some(v) => {
                e.u64(1);
                v.encode(&mut e);
            }
        }
        e.bytes
    }

    fn decode(bytes: &[u8]) -> std::result::Result<LoopState, String> {
        let mut d = Dec::new(bytes);
        let k = d.u64()?;
        let target = Mark::decode(&mut d)?;
        let samples = d.u64()? as usize;
        let tau_e36 = d.f64()?;
        let last = (d.f64()?, d.f64()?);
        let max_haff_deviation = d.f64()?;
        let non_finite_haff_ratios = d.u64()? as usize;
        let max_density = decode_option(&mut d)?;
        let max_flow = decode_option(&mut d)?;
        let temperature0 = d.f64()?;
        let cpu_before = decode_option(&mut d)?;
        let wall_before = d.f64()?;
        let mut series = Series {
            time: d.f64s()?,
            ln_temperature: d.f64s()?,
            tau: d.f64s()?,
            homogeneity: None,
        };
        series.homogeneity = match d.u64()? {
            0 => None,
            1 => Some([d.f64s()?, d.f64s()?, d.f64s()?, d.f64s()?]),
            tag => return Err(format!("bad homogeneity tag {tag}")),
        };
        let steps = d.i64s()?;
        let times = d.f64s()?;
        let columns = d.u64()?;
        if columns > 64 {
            return Err(format!("{columns} observables"));
        }
        let values = (0..columns)
            .map(|_| d.f64s())
            .collect::<std::result::Result<_, _>>()?;
        let recorded = Recorded {
            steps,
            times,
            values,
            frame_steps: d.i64s()?,
            frame_times: d.f64s()?,
            frame_positions: d.f64s()?,
            frame_images: d.i32s()?,
            frame_velocities: d.f64s()?,
        };
        let unwrapped_start = d.f64s()?;
        // Checkpoints written before `[output.speed_histogram]` existed end here: no histogram
        // (and `check_shape` refuses them for a scene that asks for one).
        let tag = if d.at_end() { 0 } else { d.u64()? };
        let speed_histogram = match tag {
            0 => None,
            1 => {
                let c_max = d.f64()?;
                let counts = d.f64s()?;
                let mut h = SpeedHistogram::new(counts.len(), c_max);
                h.counts = counts.iter().map(|&c| c as u64).collect();
                h.overflow = d.u64()?;
                let sums = d.f64s()?;
                let sums: [f64; 4] = sums
                    .try_into()
                    .map_err(|_| "speed histogram power sums of the wrong length".to_string())?;
                h.sums = PowerSums::from_array(sums);
                h.samples = d.u64()?;
                Some(h)
            }
            tag => return Err(format!("bad speed histogram tag {tag}")),
        };
        // Checkpoints written before `[output.vacf]` existed end here: no VACF (and
        // `check_shape` refuses them for a scene that asks for one).
        let tag = if d.at_end() { 0 } else { d.u64()? };
        let vacf = match tag {
            0 => None,
            1 => Some(crate::vacf::MdVacf::decode(&mut d)?),
            tag => return Err(format!("bad VACF tag {tag}")),
        };
        d.finish()?;
        Ok(LoopState {
            k,
            target,
            samples,
            tau_e36,
            cpu_before,
            wall_before,
            last,
            max_haff_deviation,
            non_finite_haff_ratios,
            max_density,
            max_flow,
            temperature0,
            series,
            recorded,
            unwrapped_start,
            speed_histogram,
            vacf,
        })
    }

    /// Whether the buffers fit the scene (a checkpoint of the same config always does).
    fn check_shape(
        &self,
        specs: &[ObservableSpec],
        sampler: &Sampler,
    ) -> std::result::Result<(), String> {
        let n = self.samples;
        let r = &self.recorded;
        let series_ok = self.series.time.len() == n
            && self.series.ln_temperature.len() == n
            && self.series.tau.len() == n
            && self.series.homogeneity.is_some() == sampler.homogeneity
            && self
                .series
                .homogeneity
                .as_ref()
                .is_none_or(|h| h.iter().all(|v| v.len() == n));
        let values_ok = r.values.len() == specs.len()
            && r.values
                .iter()
                .zip(specs)
                .all(|(v, s)| v.len() == n * s.width);
        let frames = r.frame_steps.len();
        let per_frame = sampler.n * sampler.d;
        let frames_ok = r.frame_times.len() == frames
            && r.frame_positions.len()
                == if sampler.want_pos {
                    frames * per_frame
                } else {
                    0
                }
            && r.frame_images.len()
                == if sampler.want_pos {
                    frames * per_frame
                } else {
                    0
                }
            && r.frame_velocities.len()
                == if sampler.want_vel {
                    frames * per_frame
                } else {
                    0
                };
        if !(series_ok && values_ok && frames_ok && r.steps.len() == n && r.times.len() == n) {
            return Err(format!(
                "its buffered samples do not fit this scene's observables ({n} samples)"
            ));
        }
        let histogram_ok = match (&self.speed_histogram, &sampler.speed_histogram) {
            (None, None) => true,
            (Some(h), Some(want)) => h.bins() == want.bins && h.c_max() == want.c_max,
            _ => false,
        };
        if !histogram_ok {
            return Err("its speed histogram does not fit [output.speed_histogram]".to_string());
        }
        let vacf_ok = match (&self.vacf, &sampler.vacf) {
            (None, None) => true,
            (Some(v), Some(_)) => v.fits(sampler.n * sampler.d),
            _ => false,
        };
        if !vacf_ok {
            return Err("its velocity autocorrelation does not fit [output.vacf]".to_string());
        }
        if self.unwrapped_start.len() != sampler.tagged * sampler.d {
            return Err("its tagged start positions do not fit this scene".to_string());
        }
        Ok(())
    }
}

/// `[output.speed_histogram]` resolved for an MD scene.
#[derive(Clone, Copy, Debug)]
struct HistogramSpec {
    bins: usize,
    c_max: f64,
    /// Samples with `tau (E 36) >= from_tau` count (less a round-off margin of 1e-9 relative,
    /// as in the DSMC engines, so that a sample at exactly `from_tau` counts).
    from_tau: f64,
}

/// What a sample measures, and the scratch it measures with.
struct Sampler {
    n: usize,
    d: usize,
    tagged: usize,
    homogeneity: bool,
    a2: bool,
    temperature: bool,
    kinetic_energy: bool,
    momentum: bool,
    collisions: bool,
    frame_every: Option<u64>,
    want_pos: bool,
    want_vel: bool,
    /// (E 36) prefactor: half the Enskog collision frequency at T = 1, `g_e nu0(1) / 2`.
    half_nu_at_unit_t: f64,
    /// `[output.speed_histogram]`, if asked for.
    speed_histogram: Option<HistogramSpec>,
    /// `[output.vacf]`, if asked for.
    vacf: Option<crate::vacf::MdVacfSpec>,
    haff: HaffCooling,
}

impl Sampler {
    /// Takes the sample at the current state into `st` (its buffers and running extremes).
    fn sample<V: Vector, Q: EventQueue>(
        &self,
        sim: &Simulation<V, Q>,
        st: &mut LoopState,
        grid: &mut Option<CoarseGrid<V>>,
        positions: &mut Vec<V>,
        velocities: &mut Vec<V>,
        start: &[V],
    ) {
        let t = sim.real_time();
        let ln_temperature = sim.ln_temperature();
        // (E 36) tau = (1/2) int nu(T(t')) dt' with the Enskog collision frequency g_e nu0
        // (E 35) at the measured T(t), integrated over the samples by `sqrt_temperature_integral` (exact
        // when T follows a Haff law between two samples); in the dilute limit it is half the
        // counted collisions per particle (binary collisions / N).
        st.tau_e36 += self.half_nu_at_unit_t
            * sqrt_temperature_integral(st.last.0, st.last.1, t, ln_temperature);
        st.last = (t, ln_temperature);
        // T / T_Haff from the logarithms: exact where both underflow.
        let ratio = (ln_temperature - self.haff.ln_temperature(t)).exp();
        if ratio.is_finite() {
            st.max_haff_deviation = st.max_haff_deviation.max((ratio - 1.0).abs());
        } else {
            st.non_finite_haff_ratios += 1;
        }
        st.series.time.push(t);
        st.series.ln_temperature.push(ln_temperature);
        st.series.tau.push(st.tau_e36);
        let r = &mut st.recorded;
        r.steps.push(sim.collisions() as i64);
        r.times.push(t);
        let mut columns = r.values.iter_mut();
        let mut put = |values: &[f64]| {
            if let Some(c) = columns.next() {
                c.extend_from_slice(values);
            }
        };
        if self.temperature {
            put(&[sim.temperature()]);
            put(&[ln_temperature]);
        }
        if self.kinetic_energy {
            put(&[sim.kinetic_energy_real()]);
        }
        if self.momentum {
            let mut comps = [0.0; 3];
            sim.total_momentum_real().write_to_slice(&mut comps);
            put(&comps[..V::D]);
        }
        if self.collisions {
            put(&[collisions_per_particle(sim.collisions(), self.n)]);
            put(&[st.tau_e36]);
        }
        if self.tagged > 0 {
            positions.clear();
            positions.extend(sim.unwrapped_positions().take(self.tagged));
            put(&[mean_square_displacement(positions, start, self.tagged)]);
        }
        let histogram = self
            .speed_histogram
            .filter(|h| st.tau_e36 >= h.from_tau - 1e-9 * h.from_tau.max(1.0))
            .and(st.speed_histogram.as_mut());
        let vacf = self.vacf.as_ref().zip(st.vacf.as_mut());
        if self.a2 || self.homogeneity || histogram.is_some() || vacf.is_some() {
            velocities.clear();
            velocities.extend(sim.velocities());
        }
        if let Some((spec, acc)) = vacf {
            // w = v / sqrt(T/m) with the frame's kinetic temperature in the same (rescaled)
            // units as the velocities: scale-invariant (m = 1; the total momentum is zero).
            let moments = VelocityMoments::of(velocities);
            acc.add_frame(
                spec,
                st.tau_e36,
                st.samples as u64,
                velocities,
                moments.temperature(),
            );
        }
        if self.a2 || histogram.is_some() {
            let moments = VelocityMoments::of(velocities);
            if self.a2 {
                put(&[moments.a2()]);
            }
            // A gas at rest (T = 0, the `at_rest` end) has no speed scale v0: its sample has
            // no c and is not counted (it would put NaN into the power sums).
            if let Some(h) = histogram.filter(|_| moments.mean_c2 > 0.0) {
                h.add_sample(scaled_speeds(velocities, &moments));
            }
        }
        if let Some(g) = grid.as_mut() {
            positions.clear();
            positions.extend(sim.positions());
            let h = g.measure(positions, velocities);
            let values = [
                h.density_rms,
                h.density_rms_ideal,
                h.flow_energy_ratio,
                h.flow_energy_ratio_ideal,
            ];
            for x in values {
                put(&[x]);
            }
            if let Some(hs) = st.series.homogeneity.as_mut() {
                for (v, x) in hs.iter_mut().zip(values) {
                    v.push(x);
                }
            }
            let d = h.density_rms / h.density_rms_ideal;
            let f = h.flow_energy_ratio / h.flow_energy_ratio_ideal.max(f64::MIN_POSITIVE);
            st.max_density = Some(st.max_density.map_or(d, |m: f64| m.max(d)));
            st.max_flow = Some(st.max_flow.map_or(f, |m: f64| m.max(f)));
        }
        if let Some(every) = self.frame_every {
            if st.samples as u64 % every == 0 {
                r.frame_steps.push(sim.collisions() as i64);
                r.frame_times.push(t);
                if self.want_pos {
                    for (i, p) in sim.positions().enumerate() {
                        r.frame_positions.extend((0..V::D).map(|k| p.get(k)));
                        r.frame_images.extend_from_slice(sim.image(i).as_ref());
                    }
                }
                if self.want_vel {
                    for v in sim.velocities_real() {
                        r.frame_velocities.extend((0..V::D).map(|k| v.get(k)));
                    }
                }
            }
        }
        st.samples += 1;
    }
}

/// The parameters every trajectory file of the scene holds, in file order.
struct FileParameters {
    dim: usize,
    n: usize,
    density: f64,
    box_side: f64,
    cell_side: f64,
    contact_value: f64,
    nu0_initial: f64,
    equilibration: f64,
}

/// Writes the trajectory's file in one pass from its buffered samples: to `<file>.partial`
/// (removing a stale one of a killed run), then renamed to `<file>` and the directory synced,
/// so a killed run never leaves a half-written `.h5`. The bytes depend only on the buffered
/// data (the same calls in the same order; HDF5 object times are off).
#[allow(clippy::too_many_arguments)]
fn write_trajectory_file(
    scene: &Scene,
    md: &MdScene,
    job: &Job,
    path: &Path,
    p: &FileParameters,
    specs: &[ObservableSpec],
    st: &LoopState,
    outcome: &Outcome,
) -> Result<()> {
    let partial = partial_path(path);
    crate::checkpoint::remove_stale_partial(&partial)?;
    let mut writer = H5mdWriter::create(
        &partial,
        &RunInfo {
            author: scene.output.author_name(),
            creator_version: CREATOR_VERSION,
            config_text: &scene.source_text,
            seed: scene.seed,
        },
    )?;
    // Chunks no longer than the run (the file is written once, its length known).
    writer.expect_rows(st.recorded.steps.len());
    writer.set_parameter_str("kind", "md")?;
    writer.set_parameter_i64("dim", p.dim as i64)?;
    writer.set_parameter_i64("n_particles", p.n as i64)?;
    writer.set_parameter_f64("packing_fraction", md.packing_fraction)?;
    writer.set_parameter_f64("number_density", p.density)?;
    writer.set_parameter_f64("box_side", p.box_side)?;
    writer.set_parameter_f64("cell_side", p.cell_side)?;
    writer.set_parameter_f64("alpha", job.alpha)?;
    writer.set_parameter_i64("alpha_index", job.alpha_index as i64)?;
    writer.set_parameter_i64("trajectory", job.trajectory as i64)?;
    writer.set_parameter_str("trajectory_seed", &job.seed.to_string())?;
    writer.set_parameter_f64("contact_value", p.contact_value)?;
    writer.set_parameter_f64("nu0_initial", p.nu0_initial)?;
    writer.set_parameter_f64("equilibration_collisions_per_particle", p.equilibration)?;
    if let Some(start) = &md.start {
        writer.set_parameter_str("start_from", &start.from.display().to_string())?;
        writer.set_parameter_i64("start_frame", start.frame as i64)?;
    }
    let mut observables = Vec::with_capacity(specs.len());
    for s in specs {
        observables.push(if s.width == 1 && s.name != "momentum" {
            writer.add_scalar_observable(s.name, Some(s.unit))?
        } else {
            writer.add_vector_observable(s.name, s.width, Some(s.unit))?
        });
    }
    let mut particles = match &scene.output.trajectory {
        Some(t) => {
            let fields = ParticleFields {
                position: t.position,
                image: t.position,
                velocity: t.velocity,
            };
            let edges = vec![p.box_side; p.dim];
            let w = writer.add_particles("all", &edges, fields, p.n)?;
            // Reduced units (README "Units and conventions"), in `reduced_unit`: H5MD's `unit`
            // takes SI strings, which reduced units have none of (haff_io::h5md "Units").
            if t.position {
                w.set_reduced_unit("position", "sigma")?;
            }
            if t.velocity {
                w.set_reduced_unit("velocity", "sqrt(T(0)/m)")?;
            }
            // The config asks for at least one of the two, so box and time are there.
            w.set_reduced_unit("box", "sigma")?;
            w.set_reduced_unit("time", "sigma sqrt(m/T(0))")?;
            Some(w)
        }
        None => None,
    };
    let r = &st.recorded;
    for (w, values) in observables.iter_mut().zip(&r.values) {
        w.append_block(&r.steps, &r.times, values)?;
    }
    if let Some(w) = particles.as_mut() {
        let per_frame = p.n * p.dim;
        let want_pos = !r.frame_positions.is_empty();
        let want_vel = !r.frame_velocities.is_empty();
        for (f, (&step, &time)) in r.frame_steps.iter().zip(&r.frame_times).enumerate() {
            let range = f * per_frame..(f + 1) * per_frame;
            w.append_frame(
                step,
                time,
                want_pos.then(|| &r.frame_positions[range.clone()]),
                want_pos.then(|| &r.frame_images[range.clone()]),
                want_vel.then(|| &r.frame_velocities[range.clone()]),
            )?;
        }
    }
    if let Some(h) = &st.speed_histogram {
        let from_tau = scene
            .output
            .speed_histogram
            .as_ref()
            .map_or(0.0, |s| s.md_from_tau());
        let last = r.steps.len().checked_sub(1);
        crate::speed_histogram::write(
            &writer,
            std::slice::from_ref(h),
            &crate::speed_histogram::Meta {
                from_tau,
                speed: crate::speed_histogram::GAS_SPEED,
                unit: "trajectory (this file)",
                step: last.map_or(0, |i| r.steps[i]),
                time: last.map_or(0.0, |i| r.times[i]),
            },
        )?;
    }
    if let (Some(v), Some(spec)) = (&st.vacf, &scene.output.vacf) {
        let last = r.steps.len().checked_sub(1);
        // A run given in time whose tau never reached from_tau opened no origin: one lag
        // with no origin (origins = 0), not an empty dataset.
        let pad = |x: Vec<f64>| if x.is_empty() { vec![0.0] } else { x };
        let (value, lag_tau, origins) = (
            pad(v.finish_value(p.n)),
            pad(v.lag_tau.clone()),
            pad(v.origins.clone()),
        );
        crate::vacf::write(
            &writer,
            1,
            value.len(),
            &value,
            &lag_tau,
            &origins,
            &crate::vacf::Meta {
                window_tau: spec.window_tau,
                origins_every_tau: spec.origins_every_tau,
                from_tau: spec.md_from_tau(),
                unit: "trajectory",
                temperature: crate::vacf::MEASURED_TEMPERATURE,
                step: last.map_or(0, |i| r.steps[i]),
                time: last.map_or(0.0, |i| r.times[i]),
            },
        )?;
    }
    writer.set_parameter_str("outcome", outcome.name())?;
    if let Some(message) = outcome.message() {
        writer.set_parameter_str("outcome_message", message)?;
    }
    drop(observables);
    drop(particles);
    writer.finish()?;
    std::fs::rename(&partial, path)
        .with_context(|| format!("cannot rename {} to {}", partial.display(), path.display()))?;
    sync_parent(path)
        .with_context(|| format!("cannot sync the directory of {}", path.display()))?;
    Ok(())
}

/// The start frame of `[md.start]`: positions and velocities (as saved) of frame `frame`.
fn start_frame<V: Vector>(start: &MdStart, n: usize) -> Result<(Vec<V>, Vec<V>)> {
    let what = || {
        format!(
            "md.start.from = \"{}\", frame {}",
            start.from.display(),
            start.frame
        )
    };
    let reader = H5mdReader::open(&start.from).with_context(what)?;
    let position = reader
        .particle_frames("all", "position")
        .with_context(what)?;
    let velocity = reader
        .particle_frames("all", "velocity")
        .with_context(what)?;
    let frames = position.len().min(velocity.len());
    let f = usize::try_from(start.frame).unwrap_or(usize::MAX);
    if f >= frames {
        bail!(
            "{}: allowed: 0 <= frame < {frames} (the frames with positions and velocities)",
            what()
        );
    }
    if position.n_particles != n || position.dimension != V::D || velocity.dimension != V::D {
        bail!(
            "{}: allowed: a file of {n} particles in dimension {}; it has {} in dimension {}",
            what(),
            V::D,
            position.n_particles,
            position.dimension
        );
    }
    let to_vectors = |values: &[f64]| -> Vec<V> {
        values
            .chunks_exact(V::D)
            .map(|c| {
                let mut v = V::zero();
                for (k, &x) in c.iter().enumerate() {
                    v.set(k, x);
                }
                v
            })
            .collect()
    };
    Ok((to_vectors(position.frame(f)), to_vectors(velocity.frame(f))))
}

/// A trajectory restored from its checkpoint, or why the checkpoint is refused.
fn read_checkpoint<V: Vector, Q: EventQueue>(
    path: &Path,
    owner: &Owner,
    params: &MdParams,
    alpha: f64,
    specs: &[ObservableSpec],
    sampler: &Sampler,
) -> std::result::Result<(Simulation<V, Q>, LoopState), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read it: {e}"))?;
    let (loop_bytes, engine_bytes) = crate::checkpoint::decode(&bytes, owner)?;
    let sim = Simulation::<V, Q>::from_state_bytes(engine_bytes).map_err(|e| e.to_string())?;
    let saved = sim.params();
    let same = saved.n_particles == params.n_particles
        && saved.packing_fraction.to_bits() == params.packing_fraction.to_bits()
        && saved.cell_side.map(f64::to_bits) == params.cell_side.map(f64::to_bits)
        && saved.tc.to_bits() == params.tc.to_bits()
        && saved.elastic_threshold.to_bits() == params.elastic_threshold.to_bits()
        && saved.rescale_below.to_bits() == params.rescale_below.to_bits()
        && sim.alpha().to_bits() == alpha.to_bits();
    if !same {
        return Err(format!(
            "its engine parameters ({saved:?}) are not this task's ({params:?}, alpha = {alpha})"
        ));
    }
    let st = LoopState::decode(loop_bytes)?;
    st.check_shape(specs, sampler)?;
    Ok((sim, st))
}

fn run_trajectory<V: Vector, Q: EventQueue>(
    scene: &Scene,
    md: &MdScene,
    job: &Job,
    out_dir: &Path,
    progress: &Progress,
    options: &RunOptions,
) -> Result<TrajectoryResult> {
    if md.dim != V::DIM {
        bail!(
            "internal: trajectory of a d = {} point run with {}-dimensional vectors",
            u32::from(md.dim),
            V::D
        );
    }
    let started = Instant::now();
    let started_cpu = thread_cpu_seconds();
    let seed = job.seed;
    let path = out_dir.join(&job.file);
    if path.exists() {
        return Err(haff_io::h5md::H5mdError::AlreadyExists { path }.into());
    }
    let ckpt = checkpoint_path(&path);
    let owner = Owner {
        task: job.file.display().to_string(),
        seed,
        config_hash: crate::seeds::key_hash(&scene.source_text),
    };
    let checkpoint_every = options
        .checkpoint_every
        .or_else(|| scene.output.checkpoint_interval())
        .filter(|d| !d.is_zero());
    let params = MdParams {
        n_particles: md.n_particles,
        packing_fraction: md.packing_fraction,
        alpha: 1.0,
        cell_side: md.engine.cell_side,
        tc: md.engine.tc,
        elastic_threshold: md.engine.elastic_threshold,
        rescale_below: md.engine.rescale_below.unwrap_or(DEFAULT_RESCALE_BELOW),
    };
    let n = md.n_particles;
    let dim = V::DIM;
    let density = dim.number_density(md.packing_fraction, 1.0);
    let contact_value = dim.contact_value(md.packing_fraction);
    let obs = &md.observables;
    let tagged = match obs.msd {
        MsdParticles::None => 0,
        MsdParticles::All => n,
        MsdParticles::Tagged => obs.tagged.unwrap_or(n).min(n),
    };
    let specs = observable_specs(obs, tagged, V::D);
    let trajectory_output = scene.output.trajectory.as_ref();
    let mut sampler = Sampler {
        n,
        d: V::D,
        tagged,
        homogeneity: obs.homogeneity,
        a2: obs.a2,
        temperature: obs.temperature,
        kinetic_energy: obs.kinetic_energy,
        momentum: obs.momentum,
        collisions: obs.collisions,
        frame_every: trajectory_output.map(|t| t.every_samples),
        want_pos: trajectory_output.is_some_and(|t| t.position),
        want_vel: trajectory_output.is_some_and(|t| t.velocity),
        half_nu_at_unit_t: 0.5 * contact_value * nu0(density, 1.0, 1.0, 1.0, dim),
        speed_histogram: scene
            .output
            .speed_histogram
            .as_ref()
            .map(|h| HistogramSpec {
                bins: h.bins,
                c_max: h.c_max,
                from_tau: h.md_from_tau(),
            }),
        vacf: scene.output.vacf.as_ref().map(|v| crate::vacf::MdVacfSpec {
            window_tau: v.window_tau,
            origins_every_tau: v.origins_every_tau,
            from_tau: v.md_from_tau(),
        }),
        // Replaced below by the law from the start temperature.
        haff: HaffCooling::new(job.alpha, dim, density, 1.0, 1.0, 1.0, contact_value),
    };

    let resumed = if options.resume && ckpt.exists() {
        match read_checkpoint::<V, Q>(&ckpt, &owner, &params, job.alpha, &specs, &sampler) {
            Ok(restored) => {
                eprintln!("haff: {}: resumed from its checkpoint", path.display());
                Some(restored)
            }
            Err(why) => {
                eprintln!(
                    "haff: warning: checkpoint {} refused: {why}; the trajectory restarts from \
                     the beginning",
                    ckpt.display()
                );
                None
            }
        }
    } else {
        None
    };
    let advancing = resumed.is_some();
    let (mut sim, mut st) = match resumed {
        Some(restored) => restored,
        None => {
            let sim = match &md.start {
                Some(start) => {
                    let (positions, velocities) = start_frame::<V>(start, n)?;
                    Simulation::<V, Q>::from_state(&params, &positions, &velocities).with_context(
                        || {
                            format!(
                                "md.start.from = \"{}\", frame {}",
                                start.from.display(),
                                start.frame
                            )
                        },
                    )?
                }
                None => {
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
                    let mut sim = Simulation::<V, Q>::new(&params, &mut rng)?;
                    sim.equilibrate(md.equilibration_collisions_per_particle)?;
                    sim
                }
            };
            let mut start = Vec::with_capacity(tagged * V::D);
            for p in sim.unwrapped_positions().take(tagged) {
                start.extend((0..V::D).map(|k| p.get(k)));
            }
            let st = LoopState {
                k: 0,
                target: None,
                samples: 0,
                tau_e36: 0.0,
                cpu_before: Some(0.0),
                wall_before: 0.0,
                last: (0.0, sim.ln_temperature()),
                max_haff_deviation: 0.0,
                non_finite_haff_ratios: 0,
                max_density: None,
                max_flow: None,
                // T(0) = 1 by the equilibration's final rescale (the unit of temperature);
                // a frame's own temperature in the units of the run that wrote it.
                temperature0: if md.start.is_some() {
                    sim.temperature()
                } else {
                    1.0
                },
                series: Series {
                    homogeneity: obs.homogeneity.then(Default::default),
                    ..Series::default()
                },
                recorded: Recorded {
                    values: specs.iter().map(|_| Vec::new()).collect(),
                    ..Recorded::default()
                },
                unwrapped_start: start,
                speed_histogram: sampler
                    .speed_histogram
                    .map(|h| SpeedHistogram::new(h.bins, h.c_max)),
                vacf: sampler.vacf.map(|_| crate::vacf::MdVacf::new()),
            };
            (sim, st)
        }
    };
    sim.set_alpha(job.alpha)?;
    // Haff's law with the Enskog-corrected cooling rate and first-Sonine zeta* (E 9, E 14),
    // from the temperature at the origin.
    sampler.haff = HaffCooling::new(
        job.alpha,
        dim,
        density,
        st.temperature0,
        1.0,
        1.0,
        contact_value,
    );
    let nu0_initial = nu0(density, st.temperature0, 1.0, 1.0, dim);
    let file_parameters = FileParameters {
        dim: V::D,
        n,
        density: sim.number_density(),
        box_side: sim.box_side(),
        cell_side: sim.cell_side(),
        contact_value,
        nu0_initial,
        equilibration: if md.start.is_some() {
            0.0
        } else {
            md.equilibration_collisions_per_particle
        },
    };

    // Scratch of the snapshot observables, filled only when asked for.
    let unwrapped_start: Vec<V> = st
        .unwrapped_start
        .chunks_exact(V::D)
        .map(|c| {
            let mut v = V::zero();
            for (k, &x) in c.iter().enumerate() {
                v.set(k, x);
            }
            v
        })
        .collect();
    let mut positions: Vec<V> = Vec::new();
    let mut velocities: Vec<V> = Vec::new();
    let mut grid = obs
        .homogeneity
        .then(|| CoarseGrid::<V>::new(obs.coarse_grid, sim.box_side()));

    let end = match (md.run.collisions_per_particle, md.run.time) {
        (Some(c), _) => Mark::Collisions(binary_collisions(c, n) as u64),
        (None, Some(t)) => Mark::Time(t),
        (None, None) => bail!("md.run: no run length (validation should have caught it)"),
    };
    let grid_kind = md.sampling_grid();
    if let SamplingGrid::EveryTau(_) = grid_kind {
        bail!("md.sampling.every_tau: MD samples on every_collisions_per_particle, every_time or log_points (validation should have caught it)");
    }
    let mut reported = 0u64;
    let mut outcome = Outcome::Completed;
    let mut last_checkpoint = Instant::now();
    // A restored trajectory is between two samples, advancing to `st.target`.
    let mut skip_sample = advancing;
    loop {
        if !skip_sample {
            sampler.sample(
                &sim,
                &mut st,
                &mut grid,
                &mut positions,
                &mut velocities,
                &unwrapped_start,
            );
            let done = (end.fraction(&sim).clamp(0.0, 1.0) * PROGRESS_UNITS as f64) as u64;
            if done > reported {
                progress.advance(done - reported);
                reported = done;
            }
            if end.reached(&sim) || outcome != Outcome::Completed {
                break;
            }
            if st.samples as u64 >= MAX_SAMPLES_PER_RUN {
                outcome = Outcome::Stopped {
                    kind: "resource_bound",
                    message: format!(
                        "the sampling grid asks for more than {MAX_SAMPLES_PER_RUN} samples in \
                         one trajectory (md.sampling); stopped at the limit, at {:.4} collisions \
                         per particle; use a coarser grid",
                        collisions_per_particle(sim.collisions(), n)
                    ),
                };
                break;
            }
            // Advance to the next sampling mark that lies ahead, or to the end.
            st.target = match next_mark(grid_kind, st.k, n, end, &sim) {
                Some((index, mark)) => {
                    st.k = index;
                    Some(mark)
                }
                None => None,
            };
        }
        skip_sample = false;
        let stop = match st.target {
            Some(mark) => end.first_of(mark),
            None => end.stop(),
        };
        // In chunks of collisions, with a look at the wall clock between them (cutting a run
        // into `advance` calls does not change its events).
        loop {
            if let Some(every) = checkpoint_every {
                if last_checkpoint.elapsed() >= every {
                    // The cost so far goes into the checkpoint (and back out: the loop
                    // state's own fields keep the segments before this process).
                    let (cpu0, wall0) = (st.cpu_before, st.wall_before);
                    st.cpu_before = cpu0
                        .zip(thread_cpu_seconds().zip(started_cpu).map(|(a, b)| a - b))
                        .map(|(before, now)| before + now);
                    st.wall_before = wall0 + started.elapsed().as_secs_f64();
                    let bytes = crate::checkpoint::encode(&owner, &st.encode(), &sim.state_bytes());
                    (st.cpu_before, st.wall_before) = (cpu0, wall0);
                    if let Err(e) = crate::checkpoint::write_atomic(&ckpt, &bytes) {
                        eprintln!(
                            "haff: warning: cannot write the checkpoint {}: {e}; the run goes on \
                             without it",
                            ckpt.display()
                        );
                    }
                    last_checkpoint = Instant::now();
                }
            }
            let cap = sim.collisions().saturating_add(CHECKPOINT_CHUNK_COLLISIONS);
            let chunk = Stop {
                collisions: Some(stop.collisions.map_or(cap, |c| c.min(cap))),
                ..stop
            };
            match sim.advance(chunk, &mut NoObserver) {
                Ok(StopReason::Collisions)
                    if stop.collisions.is_none_or(|c| sim.collisions() < c) =>
                {
                    continue
                }
                Ok(StopReason::NoEvents) => outcome = Outcome::AtRest,
                Ok(_) => {}
                Err(err) => match Outcome::of_engine_error(&err) {
                    // Keep the samples so far; one more at the state of the stop.
                    Some(stop) => outcome = stop,
                    None => return Err(err.into()),
                },
            }
            break;
        }
    }
    progress.advance(PROGRESS_UNITS.saturating_sub(reported));
    write_trajectory_file(
        scene,
        md,
        job,
        &path,
        &file_parameters,
        &specs,
        &st,
        &outcome,
    )?;
    match std::fs::remove_file(&ckpt) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => {
            return Err(e).with_context(|| {
                format!(
                    "the file {} is complete, but its checkpoint cannot be removed",
                    path.display()
                )
            })
        }
    }
    let t = sim.real_time();
    let ln_temperature = sim.ln_temperature();
    Ok(TrajectoryResult {
        alpha: job.alpha,
        trajectory: job.trajectory,
        file: path,
        outcome: outcome.name().to_string(),
        outcome_message: outcome.message().map(str::to_string),
        samples: st.samples,
        collisions: sim.collisions(),
        collisions_per_particle: collisions_per_particle(sim.collisions(), n),
        real_time: t,
        reduced_time: t * nu0_initial,
        temperature: sim.temperature(),
        ln_temperature,
        temperature_over_haff: (ln_temperature - sampler.haff.ln_temperature(t)).exp(),
        max_haff_deviation: st.max_haff_deviation,
        non_finite_haff_ratios: st.non_finite_haff_ratios,
        max_density_rms_over_ideal: st.max_density,
        max_flow_ratio_over_ideal: st.max_flow,
        rescales: sim.event_counts().rescales,
        cpu_seconds: thread_cpu_seconds()
            .zip(started_cpu)
            .zip(st.cpu_before)
            .map(|((end, start), before)| before + end - start),
        wall_seconds: st.wall_before + started.elapsed().as_secs_f64(),
        series: st.series,
    })
}

fn summarise(md: &MdScene, alpha: f64, results: &[TrajectoryResult]) -> AlphaSummary {
    let mine: Vec<&TrajectoryResult> = results.iter().filter(|r| r.alpha == alpha).collect();
    let ratios: Vec<f64> = mine.iter().map(|r| r.temperature_over_haff).collect();
    let (mean_ratio, se_ratio) = mean_and_std_error(&ratios);
    let max_opt =
        |f: fn(&TrajectoryResult) -> Option<f64>| mine.iter().filter_map(|r| f(r)).reduce(f64::max);
    let count = mine.len().max(1) as f64;
    let mut outcomes = std::collections::BTreeMap::new();
    for r in &mine {
        *outcomes.entry(r.outcome.clone()).or_insert(0) += 1;
    }
    let mut notes = Vec::new();
    let stderr = if se_ratio.is_finite() {
        Some(se_ratio)
    } else {
        notes.push(format!(
            "stderr_temperature_over_haff is null: {} trajectory, no spread to estimate it from",
            mine.len()
        ));
        None
    };
    let skipped: usize = mine.iter().map(|r| r.non_finite_haff_ratios).sum();
    if skipped > 0 {
        notes.push(format!(
            "max_haff_deviation leaves out {skipped} sample(s) whose T/T_Haff was not finite \
             (see non_finite_haff_ratios per trajectory)"
        ));
    }
    if let Some((name, _)) = outcomes
        .iter()
        .find(|(name, _)| name.as_str() != "completed")
    {
        notes.push(format!(
            "not every trajectory completed (first other outcome: {name}); the means include \
             the stopped ones up to their stop"
        ));
    }
    let cpu_seconds = mine.iter().map(|r| r.cpu_seconds).sum::<Option<f64>>();
    if cpu_seconds.is_none() {
        notes.push(
            "cpu_seconds is null: the thread CPU clock (CLOCK_THREAD_CPUTIME_ID) was not \
             available for every trajectory"
                .to_string(),
        );
    }
    let (left_hcs, hcs_warnings) = assess_hcs(md, alpha, &mine);
    AlphaSummary {
        alpha,
        trajectories: mine.len(),
        zeta_star_theory: haff_theory::zeta_star(alpha, md.dim),
        contact_value: md.dim.contact_value(md.packing_fraction),
        mean_collisions_per_particle: mine.iter().map(|r| r.collisions_per_particle).sum::<f64>()
            / count,
        mean_reduced_time: mine.iter().map(|r| r.reduced_time).sum::<f64>() / count,
        mean_temperature_over_haff: mean_ratio,
        stderr_temperature_over_haff: stderr,
        max_haff_deviation: mine
            .iter()
            .map(|r| r.max_haff_deviation)
            .fold(0.0, f64::max),
        max_density_rms_over_ideal: max_opt(|r| r.max_density_rms_over_ideal),
        max_flow_ratio_over_ideal: max_opt(|r| r.max_flow_ratio_over_ideal),
        outcomes,
        cpu_seconds,
        wall_seconds: mine.iter().map(|r| r.wall_seconds).sum(),
        left_hcs,
        hcs_warnings,
        notes,
    }
}

/// The HCS check of one alpha with the rules of `haff-analyze` (`haff_analysis::hcs`), on the
/// completed trajectories cut to their common number of samples (the grid is the same for
/// all: sample `i` at the same collision count or time). Returns the verdict (None if it could
/// not be made) and its words.
fn assess_hcs(md: &MdScene, alpha: f64, mine: &[&TrajectoryResult]) -> (Option<bool>, Vec<String>) {
    use haff_analysis::hcs::{assess, HcsMember, HcsSetup, HomogeneitySlices};
    let mut completed: Vec<&TrajectoryResult> = mine
        .iter()
        .copied()
        .filter(|r| r.outcome == "completed")
        .collect();
    let mut preface = Vec::new();
    if completed.is_empty() {
        // Every trajectory stopped: check the samples before the earliest stop (what the
        // gas did on its way to the stop is the most useful thing to know then).
        completed = mine.to_vec();
        preface.push(format!(
            "alpha = {alpha}: no trajectory completed; the HCS check below covers the samples \
             before the earliest stop"
        ));
    }
    let len = completed
        .iter()
        .map(|r| r.series.time.len())
        .min()
        .unwrap_or(0);
    let members: Vec<HcsMember> = completed
        .iter()
        .map(|r| HcsMember {
            source: r.file.as_path(),
            time: &r.series.time[..len],
            ln_temperature: &r.series.ln_temperature[..len],
            tau: &r.series.tau[..len],
            homogeneity: r.series.homogeneity.as_ref().map(|h| HomogeneitySlices {
                density_rms: &h[0][..len],
                density_rms_ideal: &h[1][..len],
                flow_energy_ratio: &h[2][..len],
                flow_energy_ratio_ideal: &h[3][..len],
            }),
        })
        .collect();
    let density = md.dim.number_density(md.packing_fraction, 1.0);
    let setup = HcsSetup::new(
        alpha,
        md.dim,
        density,
        md.dim.contact_value(md.packing_fraction),
    );
    match assess(&setup, &members) {
        Ok(a) => {
            let tested = a.haff.as_ref().is_ok_and(|h| h.departs.is_some());
            let warnings = a.warnings();
            if let (true, true, false, Some(&end)) =
                (warnings.is_empty(), tested, a.left_hcs(), a.tau.last())
            {
                // Say it when the gas stayed in the HCS too: silence is not a verdict.
                let homogeneity = match &a.homogeneity {
                    Some(_) => "and the density and flow indicators stay below their thresholds",
                    None => {
                        "(no homogeneity observable recorded: `homogeneity = true` adds the \
                             clustering and vortex checks)"
                    }
                };
                preface.push(format!(
                    "alpha = {alpha}: the gas stays in the homogeneous cooling state up to tau = \
                     {end:.4}: T follows Haff's law (no departure over {} blocks, {} \
                     trajectories) {homogeneity}",
                    a.bounds.len(),
                    a.members
                ));
            }
            preface.extend(warnings);
            if !tested {
                // No verdict, but the numbers against the theory curve, so that a gross
                // departure is not passed over in silence.
                let worst = completed
                    .iter()
                    .map(|r| r.max_haff_deviation)
                    .fold(0.0, f64::max);
                preface.push(format!(
                    "alpha = {alpha}: without the departure test, against the theory curve \
                     (E 9 with the Enskog zeta): T/T_Haff ends at {} and deviates by up to {:.2} \
                     % ({} trajectory(ies)); more trajectories give the test",
                    completed
                        .iter()
                        .map(|r| format!("{:.4}", r.temperature_over_haff))
                        .collect::<Vec<_>>()
                        .join(", "),
                    100.0 * worst,
                    completed.len()
                ));
            }
            ((tested || a.left_hcs()).then(|| a.left_hcs()), preface)
        }
        Err(err) => {
            preface.push(format!(
                "alpha = {alpha}: whether the gas stayed in the homogeneous cooling state could \
                 not be checked: {err}"
            ));
            (None, preface)
        }
    }
}

fn print_summary(md: &MdScene, summaries: &[AlphaSummary]) {
    println!(
        "MD, d = {}, N = {}, packing fraction {} (g_e = {:.5}); Haff's law with Enskog zeta = g_e zeta* nu0 (E 9, E 14)",
        u32::from(md.dim),
        md.n_particles,
        md.packing_fraction,
        md.dim.contact_value(md.packing_fraction)
    );
    println!(
        "{:>7} {:>5} {:>9} {:>11} {:>9} {:>20} {:>10} {:>14} {:>13} {:>8}",
        "alpha",
        "traj",
        "zeta*",
        "coll/part",
        "t nu0(0)",
        "T/T_Haff at end",
        "max|dev|",
        "rho_rms/ideal",
        "flow/ideal",
        "cpu s"
    );
    for s in summaries {
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
        // One trajectory has no standard error: print none rather than NaN.
        let error_bar = s
            .stderr_temperature_over_haff
            .map_or("n/a".to_string(), |e| format!("{e:.5}"));
        println!(
            "{:>7.4} {:>5} {:>9.5} {:>11.2} {:>9.1} {:>11.5} +- {:<7} {:>9.2e} {:>14} {:>13} {:>8}",
            s.alpha,
            s.trajectories,
            s.zeta_star_theory,
            s.mean_collisions_per_particle,
            s.mean_reduced_time,
            s.mean_temperature_over_haff,
            error_bar,
            s.max_haff_deviation,
            opt(s.max_density_rms_over_ideal),
            opt(s.max_flow_ratio_over_ideal),
            s.cpu_seconds
                .map_or("n/a".to_string(), |c| format!("{c:.1}"))
        );
        let others: Vec<String> = s
            .outcomes
            .iter()
            .filter(|(name, _)| name.as_str() != "completed")
            .map(|(name, count)| format!("{count} {name}"))
            .collect();
        if !others.is_empty() {
            println!(
                "        not completed: {} of {} trajectories ({})",
                s.outcomes
                    .iter()
                    .filter(|(name, _)| name.as_str() != "completed")
                    .map(|(_, c)| c)
                    .sum::<usize>(),
                s.trajectories,
                others.join(", ")
            );
        }
    }
    println!(
        "(rho_rms/ideal, flow/ideal: largest ratio over the run of the local-density rms and of the flow/thermal kinetic-energy ratio to those of an ideal homogeneous gas with the same cell occupancy; ~1 = homogeneous)"
    );
    for s in summaries {
        for w in &s.hcs_warnings {
            println!("HCS: {w}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loop_state(speed_histogram: Option<SpeedHistogram>) -> LoopState {
        LoopState {
            k: 7,
            target: Some(Mark::Collisions(1234)),
            samples: 3,
            tau_e36: 2.5,
            last: (10.0, -0.25),
            max_haff_deviation: 1e-3,
            non_finite_haff_ratios: 0,
            max_density: Some(0.1),
            max_flow: None,
            temperature0: 1.0,
            cpu_before: Some(4.0),
            wall_before: 5.0,
            series: Series::default(),
            recorded: Recorded::default(),
            unwrapped_start: vec![1.0, 2.0, 3.0, 4.0],
            speed_histogram,
            vacf: None,
        }
    }

    /// A checkpoint of the layout before `[output.speed_histogram]` (the same bytes without
    /// the trailing histogram tag) still decodes, with no histogram; one with a histogram
    /// decodes to the same counts and sums; a cut one is refused.
    #[test]
    fn checkpoints_with_and_without_the_histogram_field_decode() {
        let bytes = loop_state(None).encode();
        // The histogram tag, then the VACF tag, are the last fields.
        let (old, tags) = bytes.split_at(bytes.len() - 16);
        assert_eq!(
            tags, [0u8; 16],
            "the histogram and VACF tags are the last fields"
        );
        for b in [&bytes[..], old, &bytes[..bytes.len() - 8]] {
            let st = LoopState::decode(b).expect("decodes");
            assert!(st.speed_histogram.is_none());
            assert_eq!((st.k, st.samples, st.unwrapped_start.len()), (7, 3, 4));
        }
        let mut h = SpeedHistogram::new(4, 2.0);
        h.add_sample([0.1, 0.7, 1.9, 2.5]);
        let st = LoopState::decode(&loop_state(Some(h.clone())).encode()).expect("decodes");
        let back = st.speed_histogram.expect("histogram");
        assert_eq!(back.counts, h.counts);
        assert_eq!((back.overflow, back.samples), (h.overflow, h.samples));
        assert_eq!(back.sums.to_array(), h.sums.to_array());
        let with = loop_state(Some(h)).encode();
        assert!(LoopState::decode(&with[..with.len() - 3]).is_err());
    }

    /// A checkpoint with a VACF in progress (open origins, per-lag sums) decodes to the same
    /// state and continues to the same sums as the uninterrupted accumulator; one without the
    /// VACF field (before `[output.vacf]`) decodes with none; a cut one is refused.
    #[test]
    fn checkpoints_keep_the_vacf_state() {
        let spec = crate::vacf::MdVacfSpec {
            window_tau: 1.0,
            origins_every_tau: 0.5,
            from_tau: 0.0,
        };
        let mut a = crate::vacf::MdVacf::new();
        let frame =
            |s: u64| -> Vec<f64> { (0..6).map(|i| ((s * 7 + i) as f64 * 0.37).sin()).collect() };
        for s in 0..5 {
            a.add_sample(&spec, 0.3 * s as f64, s, &frame(s), 0.4);
        }
        let mut st = loop_state(None);
        st.vacf = Some(a.clone());
        let bytes = st.encode();
        let mut back = LoopState::decode(&bytes).expect("decodes");
        assert_eq!(back, st);
        assert!(LoopState::decode(&bytes[..bytes.len() - 5]).is_err());
        let mut b = back.vacf.take().expect("vacf");
        for s in 5..9 {
            a.add_sample(&spec, 0.3 * s as f64, s, &frame(s), 0.4);
            b.add_sample(&spec, 0.3 * s as f64, s, &frame(s), 0.4);
        }
        assert_eq!(a, b);
        // Lag 0 of every origin is the mean |w|^2 = <|v|^2> / T; here T is not the frames'
        // own, so compare with the direct sum. Samples 0.3 apart in tau, origin targets 0.5
        // apart: the first samples at or past 0, 0.5, 1, 1.5, 2 are at tau 0, 0.6, 1.2, 1.5,
        // 2.1 (samples 0, 2, 4, 5, 7).
        assert_eq!(a.origins[0], 5.0);
        let direct: f64 = [0u64, 2, 4, 5, 7]
            .iter()
            .map(|&s| frame(s).iter().map(|v| v * v / 0.4).sum::<f64>())
            .sum();
        assert!((a.value[0] - direct).abs() < 1e-12 * direct);
    }

    /// A grid far finer than the dynamics (every_collisions_per_particle = 2e-300:
    /// astronomically many marks round to the same collision count) finds its next mark at
    /// once; the old loop stepped through the marks one by one, for ever.
    #[test]
    fn next_mark_skips_marks_that_round_to_the_present() {
        let params = MdParams {
            n_particles: 200,
            packing_fraction: 0.05,
            ..MdParams::default()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut sim = Simulation::<DVec2>::new(&params, &mut rng).expect("init");
        sim.advance(Stop::at_collisions(500), &mut NoObserver)
            .expect("advance");
        let end = Mark::Collisions(2000);
        // Marks finer than one collision (5000 of them per collision here) or than the
        // time between collisions, but with representable indices.
        for (grid, k0) in [
            (SamplingGrid::EveryCollisionsPerParticle(2e-6), 0),
            (SamplingGrid::EveryCollisionsPerParticle(2e-6), 7),
            (SamplingGrid::EveryTime(1e-9), 0),
            (SamplingGrid::EveryCollisionsPerParticle(1.0), 0),
            (SamplingGrid::EveryTime(0.01), 3),
        ] {
            let (k, mark) = next_mark(grid, k0, 200, end, &sim).expect("a mark ahead");
            assert!(k > k0);
            assert!(!mark.reached(&sim), "{grid:?}");
            // The first one: the mark before it is reached (or is the one given).
            if k > k0 + 1 {
                let before = sampling_mark(grid, k - 1, 200, end).expect("mark");
                assert!(before.reached(&sim), "{grid:?}: mark {} not reached", k - 1);
            }
        }
        // every_collisions_per_particle = 2e-300: the next mark's index (2.5e300) is beyond u64, so no mark lies
        // ahead and the run goes to its end (the config check refuses such grids first).
        for grid in [
            SamplingGrid::EveryCollisionsPerParticle(2e-300),
            SamplingGrid::EveryTime(1e-300),
        ] {
            assert!(next_mark(grid, 0, 200, end, &sim).is_none(), "{grid:?}");
        }
    }
}
