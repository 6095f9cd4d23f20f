//! The scene layer of haff: a validated scene in, finished HDF5 (H5MD) files and a summary out.
//!
//! `haff run`, the sweep runner and the tests call this crate; the `haff` binary is argument
//! parsing and printing around it. A scene is checked against this machine's resources
//! ([`resources::check_scene`]) before anything is written; its output directory is never
//! overwritten without `force` ([`output::prepare_dir`]).

pub mod checkpoint;
pub mod dsmc_run;
pub mod error;
pub mod manifest;
pub mod md_run;
pub mod output;
pub mod progress;
pub mod resources;
pub mod seeds;
pub mod speed_histogram;
pub mod tasks;
pub mod vacf;

use std::path::Path;

use haff_io::config::{Scene, SceneBody};

pub use error::{Context, Result, SceneError};

/// The version written into every output file: crate version and git revision.
pub const CREATOR_VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (git ",
    env!("HAFF_GIT_REVISION"),
    ")"
);

/// How a run treats earlier work in its output directory and which of its tasks it runs.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Skip tasks the manifest records as completed (and whose files verify), resume tasks
    /// from their checkpoints, and run the rest.
    pub resume: bool,
    /// Run only these tasks (indices into the scene's task list); `None`: all.
    pub tasks: Option<Vec<usize>>,
    /// Wall-time interval between checkpoints of a running task; `None`: the scene's own
    /// setting.
    pub checkpoint_every: Option<std::time::Duration>,
}

/// Checks every resource bound of every point of a validated scene on `machine` (a scene
/// without a sweep is its one point); a violation of a sweep point names the point. The
/// report returned is the point with the largest memory estimate (trajectories of different
/// points run at the same time, so that point times the worker threads bounds the run).
pub fn check_points(
    scene: &Scene,
    machine: resources::Machine,
) -> std::result::Result<resources::ResourceReport, Vec<haff_io::config::Violation>> {
    let points = scene.points();
    let mut violations = Vec::new();
    let mut worst: Option<resources::ResourceReport> = None;
    let mut tasks: u64 = 0;
    for point in &points {
        tasks = tasks.saturating_add(match &point.scene.body {
            SceneBody::Md(md) => (md.alpha.0.len() as u64).saturating_mul(md.trajectories as u64),
            SceneBody::Dsmc(dsmc) => dsmc.alpha.0.len() as u64,
        });
        match resources::check_scene(&point.scene, machine) {
            Ok(report) => {
                if worst
                    .as_ref()
                    .is_none_or(|w| report.memory_bytes > w.memory_bytes)
                {
                    worst = Some(report);
                }
            }
            Err(list) => violations.extend(list.into_iter().map(|mut v| {
                if !point.name.is_empty() {
                    v.key = format!("point {}: {}", point.name, v.key);
                }
                v
            })),
        }
    }
    if points.len() > 1 && tasks > resources::MAX_FILES_PER_SCENE {
        violations.push(haff_io::config::Violation {
            key: "sweep".to_string(),
            value: format!("{tasks} output files"),
            allowed: format!(
                "at most {} HDF5 files per scene (one per task): split the sweep into several \
                 configs",
                resources::MAX_FILES_PER_SCENE
            ),
        });
    }
    match (violations.is_empty(), worst) {
        (true, Some(report)) => Ok(report),
        _ => Err(violations),
    }
}

/// Runs a scene into `out_dir` on the current rayon pool.
pub fn run_scene(scene: &Scene, out_dir: &Path, options: &RunOptions) -> Result<()> {
    match &scene.body {
        SceneBody::Md(md) => md_run::run(scene, md, out_dir, options),
        SceneBody::Dsmc(dsmc) => dsmc_run::run(scene, dsmc, out_dir, options),
    }
}
