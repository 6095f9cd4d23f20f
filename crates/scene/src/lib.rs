//! The scene layer of haff: a validated scene in, finished HDF5 (H5MD) files and a summary out.
//!
//! `haff run`, the sweep runner and the tests call this crate; the `haff` binary is argument
//! parsing and printing around it. A scene is checked against this machine's resources
//! ([`resources::check_scene`]) before anything is written; its output directory is never
//! overwritten without `force` ([`output::prepare_dir`]).

pub mod dsmc_run;
pub mod error;
pub mod md_run;
pub mod output;
pub mod progress;
pub mod resources;
pub mod seeds;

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

/// Runs a scene into `out_dir` (which exists and holds no earlier run files) on the current
/// rayon pool.
pub fn run_scene(scene: &Scene, out_dir: &Path) -> Result<()> {
    match &scene.body {
        SceneBody::Md(md) => md_run::run(scene, md, out_dir),
        SceneBody::Dsmc(dsmc) => dsmc_run::run(scene, dsmc, out_dir),
    }
}
