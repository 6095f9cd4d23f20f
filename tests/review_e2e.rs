//! Regression tests of defects found in the issue 9 review: each drives the `haff` binary.

mod common;

use std::path::{Path, PathBuf};

use common::haff;

/// 2 points x 2 alphas x 2 trajectories of N = 200 disks: 8 tasks of a fraction of a second.
const SWEEP: &str = r#"
format_version = 2
kind = "md"
seed = 3
[md]
dim = 2
n_particles = 200
packing_fraction = 0.05
alpha = [0.9]
trajectories = 2
run = { collisions_per_particle = 10 }
[md.observables]
temperature = true
[[sweep]]
packing_fraction = [0.01, 0.1]
alpha = [0.7, 1.0]
"#;

fn write_config(dir: &Path) -> PathBuf {
    let path = dir.join("sweep.toml");
    std::fs::write(&path, SWEEP).expect("write config");
    path
}

/// A `--tasks` range far beyond any scene's task list is refused with a message naming it,
/// before anything is allocated for it (it used to abort with a failed allocation of the
/// expanded range).
#[test]
fn a_huge_task_range_is_refused_not_expanded() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = write_config(tmp.path());
    let out = haff(
        tmp.path(),
        &[
            "run",
            config.to_str().expect("utf-8"),
            "--out",
            "o",
            "--tasks",
            "0-100000000000",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "exit code; stderr:\n{stderr}");
    assert!(
        stderr.contains("--tasks") && stderr.contains("100000000000"),
        "{stderr}"
    );
}

/// When one task fails, the error reported is that task's, not the "cancelled" of a task
/// that was not started because of it.
#[test]
fn a_failed_task_reports_its_own_error() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = write_config(tmp.path());
    // Task 4 (the first of the second point) cannot replace its stale partial file: a
    // non-empty directory stands in its place.
    let blocker = tmp
        .path()
        .join("o/d2_N200_phi0.1/alpha_0.7000_traj_000.h5.partial/x");
    std::fs::create_dir_all(&blocker).expect("mkdir");
    let out = haff(
        tmp.path(),
        &[
            "run",
            config.to_str().expect("utf-8"),
            "--out",
            "o",
            "--threads",
            "2",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("alpha_0.7000_traj_000.h5.partial"),
        "the error must name the failing task's file:\n{stderr}"
    );
}
