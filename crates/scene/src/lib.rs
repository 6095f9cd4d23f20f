//! The scene layer of haff: a validated scene in, finished HDF5 (H5MD) files and a summary out.
//!
//! `haff run`, the sweep runner and the tests call this crate; the `haff` binary is argument
//! parsing and printing around it. A scene is checked against this machine's resources
//! ([`resources::check_scene`]) before anything is written; its output directory is never
//! overwritten without `force` ([`output::prepare_dir`]).

pub mod dsmc_run;
pub mod error;
pub mod manifest;
pub mod md_run;
pub mod output;
pub mod progress;
pub mod resources;
pub mod seeds;
pub mod tasks;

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

/// Runs a scene into `out_dir` on the current rayon pool.
pub fn run_scene(scene: &Scene, out_dir: &Path, options: &RunOptions) -> Result<()> {
    match &scene.body {
        SceneBody::Md(md) => md_run::run(scene, md, out_dir, options),
        SceneBody::Dsmc(dsmc) => dsmc_run::run(scene, dsmc, out_dir, options),
    }
}
