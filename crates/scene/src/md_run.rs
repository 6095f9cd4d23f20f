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
    MdScene, MsdParticles, QueueChoice, SamplingGrid, Scene, SceneBody, ScenePoint,
};
use haff_io::h5md::{H5mdWriter, ObservableWriter, ParticleFields, ParticlesWriter, RunInfo};
use haff_md::observables::{mean_square_displacement, CoarseGrid, VelocityMoments};
use haff_md::{
    EventQueue, FastQueue, MdError, MdParams, NoObserver, ReferenceQueue, Simulation, Stop,
    StopReason, Vector, DEFAULT_RESCALE_BELOW,
};
use haff_numerics::cpu_time::thread_cpu_seconds;
use haff_theory::{
    binary_collisions, collisions_per_particle, nu0, sqrt_temperature_integral, Dim, HaffCooling,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::manifest::{sha256_file, write_atomically, Manifest, ManifestRecorder, TaskRecord};
use crate::output::SUMMARY_FILE;
use crate::progress::Progress;
use crate::resources::MAX_SAMPLES_PER_RUN;
use crate::tasks::{select, task_list, TaskInfo};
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
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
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
    /// The HCS series (in the results folder; left out of summary.json).
    #[serde(default, skip_serializing_if = "Series::is_empty")]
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

/// Runs an MD scene into `out_dir` (which exists and holds no earlier run files).
pub fn run(scene: &Scene, md: &MdScene, out_dir: &Path, options: &RunOptions) -> Result<()> {
    match md.dim {
        Dim::Two => run_dim::<DVec2>(scene, md, out_dir, options),
        Dim::Three => run_dim::<DVec3>(scene, md, out_dir, options),
    }
}

fn run_dim<V: Vector>(
    scene: &Scene,
    _md: &MdScene,
    out_dir: &Path,
    options: &RunOptions,
) -> Result<()> {
    let start = Instant::now();
    let points = scene.points();
    let all_tasks = task_list(scene)?;
    let selected = select(&all_tasks, options.tasks.as_deref())?;
    let manifest = Manifest::load(out_dir)?;
    let recorder = ManifestRecorder::new(out_dir);
    // Tasks an earlier run finished (with `resume`): verified by their result records (the
    // file's checksum and the task's spec); anything not verified runs again.
    let mut todo: Vec<TaskInfo> = Vec::new();
    let mut skipped = 0usize;
    for task in selected {
        if options.resume {
            match verified_result(out_dir, &task) {
                Ok(Some(record)) => {
                    skipped += 1;
                    let known = manifest.as_ref().and_then(|m| m.tasks.get(&task.name));
                    if known != Some(&record.record) {
                        // Finished but not yet in the manifest (killed before its flush).
                        recorder.record(&task.name, record.record)?;
                    }
                    continue;
                }
                Ok(None) => {}
                Err(err) => eprintln!("haff: warning: task {}: {err}; running it again", task.name),
            }
        }
        todo.push(task);
    }
    if options.resume || options.tasks.is_some() {
        eprintln!(
            "haff: {} task(s) of {} selected: {skipped} already complete (verified), {} to run",
            skipped + todo.len(),
            all_tasks.len(),
            todo.len()
        );
    }
    for point in &points {
        let dir = out_dir.join(&point.name);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create the point folder {}", dir.display()))?;
    }
    let progress =
        Progress::with_tasks("md", todo.len() as u64 * PROGRESS_UNITS, todo.len() as u64);
    let cancelled = AtomicBool::new(false);
    let results: Vec<Result<TrajectoryResult>> = todo
        .par_iter()
        .map(|task| {
            if cancelled.load(Ordering::Relaxed) {
                bail!("cancelled after an earlier trajectory failed");
            }
            let result = run_task::<V>(
                &points[task.point_index].scene,
                task,
                out_dir,
                &progress,
                &recorder,
            );
            // A failure (not a typed stop, which is an outcome) ends the run: the others
            // need not finish.
            if result.is_err() {
                cancelled.store(true, Ordering::Relaxed);
            }
            result.with_context(|| format!("task {} ({})", task.index, task.name))
        })
        .collect();
    progress.finish();
    recorder.flush()?;
    // The first error in task order (deterministic), after every task has ended.
    let results: Vec<TrajectoryResult> = results.into_iter().collect::<Result<_>>()?;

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

/// Folder (in the output directory) of the per-task result records.
pub const RESULTS_DIR: &str = ".haff-results";

/// File name of a sweep's table of points.
pub const SWEEP_SUMMARY_FILE: &str = "sweep_summary.json";

fn result_path(out_dir: &Path, task: &TaskInfo) -> PathBuf {
    out_dir
        .join(RESULTS_DIR)
        .join(format!("{}.json", task.name))
}

/// A finished task's record: the manifest entry (with the file's checksum) and the result.
#[derive(Serialize, Deserialize)]
struct ResultRecord {
    record: TaskRecord,
    result: TrajectoryResult,
}

fn load_record(out_dir: &Path, task: &TaskInfo) -> Result<ResultRecord> {
    let path = result_path(out_dir, task);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not a result record", path.display()))
}

/// The record of `task` if it finished: a result record with the task's spec whose file
/// exists and matches the recorded checksum. `None` when the task has no record (never
/// finished); an error says why an existing record does not verify.
fn verified_result(out_dir: &Path, task: &TaskInfo) -> Result<Option<ResultRecord>> {
    if !result_path(out_dir, task).exists() {
        return Ok(None);
    }
    let record = load_record(out_dir, task)?;
    if record.record.spec != task.spec {
        bail!(
            "its result record is of another spec ({}, now {}): the config changed what the \
             task runs",
            record.record.spec,
            task.spec
        );
    }
    let file = out_dir.join(&task.file);
    let sum = sha256_file(&file)?;
    if sum != record.record.sha256 {
        bail!(
            "{} does not match its recorded checksum (sha256 {sum}, recorded {})",
            file.display(),
            record.record.sha256
        );
    }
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
    if file.exists() {
        let aside = file.with_extension("h5.unverified");
        std::fs::rename(&file, &aside)
            .with_context(|| format!("cannot move the unverified {} aside", file.display()))?;
        eprintln!(
            "haff: warning: {} was not verified complete; kept as {} and the task runs again",
            file.display(),
            aside.display()
        );
    }
    let started = Instant::now();
    let result = match md.engine.queue {
        QueueChoice::Fast => run_trajectory::<V, FastQueue>(scene, md, &job, out_dir, progress),
        QueueChoice::Reference => {
            run_trajectory::<V, ReferenceQueue>(scene, md, &job, out_dir, progress)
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
        wall_seconds: started.elapsed().as_secs_f64(),
    };
    let record_path = result_path(out_dir, task);
    if let Some(dir) = record_path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let full = ResultRecord {
        record: record.clone(),
        result,
    };
    write_atomically(&record_path, serde_json::to_string(&full)?.as_bytes())?;
    recorder.record(&task.name, record)?;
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
#[derive(Clone, Copy)]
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

/// The observable writers a scene asked for.
struct Writers {
    /// `temperature` and `ln_temperature` (exact below the float range).
    temperature: Option<(ObservableWriter, ObservableWriter)>,
    kinetic_energy: Option<ObservableWriter>,
    momentum: Option<ObservableWriter>,
    collisions: Option<(ObservableWriter, ObservableWriter)>,
    msd: Option<ObservableWriter>,
    a2: Option<ObservableWriter>,
    homogeneity: Option<[ObservableWriter; 4]>,
    particles: Option<ParticlesWriter>,
}

fn run_trajectory<V: Vector, Q: EventQueue>(
    scene: &Scene,
    md: &MdScene,
    job: &Job,
    out_dir: &Path,
    progress: &Progress,
) -> Result<TrajectoryResult> {
    let started = Instant::now();
    let started_cpu = thread_cpu_seconds();
    let seed = job.seed;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let params = MdParams {
        n_particles: md.n_particles,
        packing_fraction: md.packing_fraction,
        alpha: 1.0,
        cell_side: md.engine.cell_side,
        tc: md.engine.tc,
        elastic_threshold: md.engine.elastic_threshold,
        rescale_below: md.engine.rescale_below.unwrap_or(DEFAULT_RESCALE_BELOW),
    };
    let mut sim = Simulation::<V, Q>::new(&params, &mut rng)?;
    // The engine's `equilibrate` takes binary collisions / N; the config gives collisions per
    // particle (2 x binary collisions / N).
    sim.equilibrate(0.5 * md.equilibration_collisions_per_particle)?;
    sim.set_alpha(job.alpha)?;

    let n = sim.n();
    let dim = V::DIM;
    let density = sim.number_density();
    let contact_value = dim.contact_value(md.packing_fraction);
    // Haff's law with the Enskog-corrected cooling rate and first-Sonine zeta* (E 9, E 14).
    let haff = HaffCooling::new(job.alpha, dim, density, 1.0, 1.0, 1.0, contact_value);
    let nu0_initial = nu0(density, 1.0, 1.0, 1.0, dim);

    let path = out_dir.join(&job.file);
    let writer = H5mdWriter::create(
        &path,
        &RunInfo {
            author: scene.output.author_name(),
            creator_version: CREATOR_VERSION,
            config_text: &scene.source_text,
            seed: scene.seed,
        },
    )?;
    writer.set_parameter_str("kind", "md")?;
    writer.set_parameter_i64("dim", dim.as_usize() as i64)?;
    writer.set_parameter_i64("n_particles", n as i64)?;
    writer.set_parameter_f64("packing_fraction", md.packing_fraction)?;
    writer.set_parameter_f64("number_density", density)?;
    writer.set_parameter_f64("box_side", sim.box_side())?;
    writer.set_parameter_f64("cell_side", sim.cell_side())?;
    writer.set_parameter_f64("alpha", job.alpha)?;
    writer.set_parameter_i64("alpha_index", job.alpha_index as i64)?;
    writer.set_parameter_i64("trajectory", job.trajectory as i64)?;
    writer.set_parameter_str("trajectory_seed", &seed.to_string())?;
    writer.set_parameter_f64("contact_value", contact_value)?;
    writer.set_parameter_f64("nu0_initial", nu0_initial)?;
    writer.set_parameter_f64(
        "equilibration_collisions_per_particle",
        md.equilibration_collisions_per_particle,
    )?;

    let obs = &md.observables;
    let tagged = match obs.msd {
        MsdParticles::None => 0,
        MsdParticles::All => n,
        MsdParticles::Tagged => obs.tagged.unwrap_or(n).min(n),
    };
    let mut writers = Writers {
        temperature: if obs.temperature {
            Some((
                writer.add_scalar_observable("temperature", Some("T(0)"))?,
                writer.add_scalar_observable("ln_temperature", Some("ln(T / T(0))"))?,
            ))
        } else {
            None
        },
        kinetic_energy: obs
            .kinetic_energy
            .then(|| writer.add_scalar_observable("kinetic_energy", Some("T(0)")))
            .transpose()?,
        momentum: obs
            .momentum
            .then(|| writer.add_vector_observable("momentum", dim.as_usize(), Some("sqrt(m T(0))")))
            .transpose()?,
        collisions: if obs.collisions {
            Some((
                writer.add_scalar_observable(
                    "collisions_per_particle",
                    Some("1 (2 x binary collisions / N)"),
                )?,
                writer.add_scalar_observable(
                    "tau",
                    Some("1 (E 36) with g_e nu0, Haff-exact quadrature between samples"),
                )?,
            ))
        } else {
            None
        },
        msd: (tagged > 0)
            .then(|| writer.add_scalar_observable("msd", Some("sigma^2")))
            .transpose()?,
        a2: obs
            .a2
            .then(|| writer.add_scalar_observable("a2", Some("1")))
            .transpose()?,
        homogeneity: if obs.homogeneity {
            Some([
                writer.add_scalar_observable("homogeneity/density_rms", Some("1"))?,
                writer.add_scalar_observable("homogeneity/density_rms_ideal", Some("1"))?,
                writer.add_scalar_observable("homogeneity/flow_energy_ratio", Some("1"))?,
                writer.add_scalar_observable("homogeneity/flow_energy_ratio_ideal", Some("1"))?,
            ])
        } else {
            None
        },
        particles: match &scene.output.trajectory {
            Some(t) => {
                let fields = ParticleFields {
                    position: t.position,
                    image: t.position,
                    velocity: t.velocity,
                };
                let edges = vec![sim.box_side(); dim.as_usize()];
                Some(writer.add_particles("all", &edges, fields, n)?)
            }
            None => None,
        },
    };
    if let Some(p) = &writers.particles {
        if scene.output.trajectory.as_ref().is_some_and(|t| t.position) {
            p.set_unit("position", "sigma")?;
        }
        if scene.output.trajectory.as_ref().is_some_and(|t| t.velocity) {
            p.set_unit("velocity", "sqrt(T(0)/m)")?;
        }
    }
    writer.flush()?;

    // Buffers for snapshot observables, filled only when asked for.
    let needs_velocities = obs.a2 || obs.homogeneity;
    let mut unwrapped_start: Vec<V> = if tagged > 0 {
        sim.unwrapped_positions().take(tagged).collect()
    } else {
        Vec::new()
    };
    let mut positions: Vec<V> = Vec::new();
    let mut velocities: Vec<V> = Vec::new();
    let mut grid = obs
        .homogeneity
        .then(|| CoarseGrid::<V>::new(obs.coarse_grid, sim.box_side()));
    let frame_every = scene.output.trajectory.as_ref().map(|t| t.every_samples);
    let mut frame_buffers = (Vec::<f64>::new(), Vec::<i32>::new(), Vec::<f64>::new());

    let end = match (md.run.collisions_per_particle, md.run.time) {
        (Some(c), _) => Mark::Collisions(binary_collisions(c, n) as u64),
        (None, Some(t)) => Mark::Time(t),
        (None, None) => bail!("md.run: no run length (validation should have caught it)"),
    };
    let grid_kind = md.sampling_grid();
    if let SamplingGrid::EveryTau(_) = grid_kind {
        bail!("md.sampling.every_tau: not an MD sampling grid (validation should have caught it)");
    }

    // (E 36) tau = (1/2) int nu(T(t')) dt' with the Enskog collision frequency g_e nu0 (E 35)
    // at the measured T(t), integrated over the samples by `sqrt_temperature_integral` (exact when T
    // follows a Haff law between two samples); in the dilute limit it equals the counted
    // collisions per particle.
    let half_nu_at_unit_t = 0.5 * contact_value * nu0(density, 1.0, 1.0, 1.0, dim);
    let mut tau_e36 = 0.0;
    let mut last = (0.0_f64, sim.ln_temperature());
    let mut max_haff_deviation: f64 = 0.0;
    let mut non_finite_haff_ratios = 0usize;
    let mut max_density: Option<f64> = None;
    let mut max_flow: Option<f64> = None;
    let mut samples = 0usize;
    let mut reported = 0u64;
    let mut k = 0u64;
    let mut outcome = Outcome::Completed;
    let mut series = Series {
        homogeneity: obs.homogeneity.then(Default::default),
        ..Series::default()
    };
    loop {
        // Take sample k at the current state.
        let t = sim.real_time();
        let ln_temperature = sim.ln_temperature();
        tau_e36 += half_nu_at_unit_t * sqrt_temperature_integral(last.0, last.1, t, ln_temperature);
        last = (t, ln_temperature);
        // T / T_Haff from the logarithms: exact where both underflow.
        let ratio = (ln_temperature - haff.ln_temperature(t)).exp();
        if ratio.is_finite() {
            max_haff_deviation = max_haff_deviation.max((ratio - 1.0).abs());
        } else {
            non_finite_haff_ratios += 1;
        }
        series.time.push(t);
        series.ln_temperature.push(ln_temperature);
        series.tau.push(tau_e36);
        let step = sim.collisions() as i64;
        let mut sample = writer.sample(step, t);
        if let Some((w, ln_w)) = writers.temperature.as_mut() {
            sample.scalar(w, sim.temperature())?;
            sample.scalar(ln_w, ln_temperature)?;
        }
        if let Some(w) = writers.kinetic_energy.as_mut() {
            sample.scalar(w, sim.kinetic_energy_real())?;
        }
        if let Some(w) = writers.momentum.as_mut() {
            let mut comps = [0.0; 3];
            sim.total_momentum_real().write_to_slice(&mut comps);
            sample.observable(w, &comps[..V::D])?;
        }
        if let Some((c, tau)) = writers.collisions.as_mut() {
            sample.scalar(c, collisions_per_particle(sim.collisions(), n))?;
            sample.scalar(tau, tau_e36)?;
        }
        if let Some(w) = writers.msd.as_mut() {
            positions.clear();
            positions.extend(sim.unwrapped_positions().take(tagged));
            sample.scalar(
                w,
                mean_square_displacement(&positions, &unwrapped_start, tagged),
            )?;
        }
        if needs_velocities {
            velocities.clear();
            velocities.extend(sim.velocities());
        }
        if let Some(w) = writers.a2.as_mut() {
            sample.scalar(w, VelocityMoments::of(&velocities).a2())?;
        }
        if let (Some(ws), Some(g)) = (writers.homogeneity.as_mut(), grid.as_mut()) {
            positions.clear();
            positions.extend(sim.positions());
            let h = g.measure(&positions, &velocities);
            let [rms, rms_ideal, flow, flow_ideal] = ws;
            sample.scalar(rms, h.density_rms)?;
            sample.scalar(rms_ideal, h.density_rms_ideal)?;
            sample.scalar(flow, h.flow_energy_ratio)?;
            sample.scalar(flow_ideal, h.flow_energy_ratio_ideal)?;
            if let Some(hs) = series.homogeneity.as_mut() {
                for (v, x) in hs.iter_mut().zip([
                    h.density_rms,
                    h.density_rms_ideal,
                    h.flow_energy_ratio,
                    h.flow_energy_ratio_ideal,
                ]) {
                    v.push(x);
                }
            }
            let d = h.density_rms / h.density_rms_ideal;
            let f = h.flow_energy_ratio / h.flow_energy_ratio_ideal.max(f64::MIN_POSITIVE);
            max_density = Some(max_density.map_or(d, |m: f64| m.max(d)));
            max_flow = Some(max_flow.map_or(f, |m: f64| m.max(f)));
        }
        if let (Some(p), Some(every)) = (writers.particles.as_mut(), frame_every) {
            if samples as u64 % every == 0 {
                let (pos, img, vel) = &mut frame_buffers;
                let want_pos = scene.output.trajectory.as_ref().is_some_and(|t| t.position);
                let want_vel = scene.output.trajectory.as_ref().is_some_and(|t| t.velocity);
                pos.clear();
                img.clear();
                vel.clear();
                if want_pos {
                    for (i, r) in sim.positions().enumerate() {
                        pos.extend((0..V::D).map(|k| r.get(k)));
                        img.extend_from_slice(sim.image(i).as_ref());
                    }
                }
                if want_vel {
                    for v in sim.velocities_real() {
                        vel.extend((0..V::D).map(|k| v.get(k)));
                    }
                }
                sample.frame(
                    p,
                    want_pos.then_some(pos.as_slice()),
                    want_pos.then_some(img.as_slice()),
                    want_vel.then_some(vel.as_slice()),
                )?;
            }
        }
        sample.flush()?;
        samples += 1;

        let done = (end.fraction(&sim).clamp(0.0, 1.0) * PROGRESS_UNITS as f64) as u64;
        if done > reported {
            progress.advance(done - reported);
            reported = done;
        }
        if end.reached(&sim) || outcome != Outcome::Completed {
            break;
        }
        if samples as u64 >= MAX_SAMPLES_PER_RUN {
            outcome = Outcome::Stopped {
                kind: "resource_bound",
                message: format!(
                    "the sampling grid asks for more than {MAX_SAMPLES_PER_RUN} samples in one \
                     trajectory (md.sampling); stopped at the limit, at {:.4} collisions per \
                     particle; use a coarser grid",
                    collisions_per_particle(sim.collisions(), n)
                ),
            };
            break;
        }
        // Advance to the next sampling mark that lies ahead, or to the end.
        let next = next_mark(grid_kind, k, n, end, &sim);
        let stop = match next {
            Some((index, mark)) => {
                k = index;
                end.first_of(mark)
            }
            None => end.stop(),
        };
        match sim.advance(stop, &mut NoObserver) {
            Ok(StopReason::NoEvents) => outcome = Outcome::AtRest,
            Ok(_) => {}
            Err(err) => match Outcome::of_engine_error(&err) {
                // Keep the samples so far; one more at the state of the stop.
                Some(stop) => outcome = stop,
                None => return Err(err.into()),
            },
        }
    }
    progress.advance(PROGRESS_UNITS.saturating_sub(reported));
    writer.set_parameter_str("outcome", outcome.name())?;
    if let Some(message) = outcome.message() {
        writer.set_parameter_str("outcome_message", message)?;
    }
    drop(writers);
    writer.finish()?;
    // Releases the start positions before the result is built (they can be large).
    unwrapped_start.clear();
    let t = sim.real_time();
    let ln_temperature = sim.ln_temperature();
    Ok(TrajectoryResult {
        alpha: job.alpha,
        trajectory: job.trajectory,
        file: path,
        outcome: outcome.name().to_string(),
        outcome_message: outcome.message().map(str::to_string),
        samples,
        collisions: sim.collisions(),
        collisions_per_particle: collisions_per_particle(sim.collisions(), n),
        real_time: t,
        reduced_time: t * nu0_initial,
        temperature: sim.temperature(),
        ln_temperature,
        temperature_over_haff: (ln_temperature - haff.ln_temperature(t)).exp(),
        max_haff_deviation,
        non_finite_haff_ratios,
        max_density_rms_over_ideal: max_density,
        max_flow_ratio_over_ideal: max_flow,
        rescales: sim.event_counts().rescales,
        cpu_seconds: thread_cpu_seconds()
            .zip(started_cpu)
            .map(|(end, start)| end - start),
        wall_seconds: started.elapsed().as_secs_f64(),
        series,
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
            "{:>7.4} {:>5} {:>9.5} {:>11.2} {:>9.1} {:>11.5} +- {:<7} {:>9.2e} {:>14} {:>13} {:>8.1}",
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
            s.cpu_seconds.unwrap_or(f64::NAN)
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
