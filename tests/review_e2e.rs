//! Regression tests of defects found in the issue 9 review: each drives the `haff` binary.

mod common;

use std::path::{Path, PathBuf};

use common::{haff, run_ok};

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

/// `--force` removes the files of the earlier run and nothing else: files of the user in
/// other subfolders of the output directory (here a start frame kept beside the run, and a
/// notes folder) stay.
#[test]
fn force_removes_only_the_run_files() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = write_config(tmp.path());
    let config = config.to_str().expect("utf-8");
    run_ok(tmp.path(), &["run", config, "--out", "o"]);
    let out = tmp.path().join("o");
    let mine = [
        out.join("inputs/start_frame.h5"),
        out.join("notes/summary.json"),
        out.join("my_notes.partial"),
    ];
    for f in &mine {
        std::fs::create_dir_all(f.parent().expect("parent")).expect("mkdir");
        std::fs::write(f, b"user data").expect("write");
    }
    run_ok(tmp.path(), &["run", config, "--out", "o", "--force"]);
    for f in &mine {
        assert_eq!(
            std::fs::read(f).ok().as_deref(),
            Some(&b"user data"[..]),
            "{} was removed or changed by --force",
            f.display()
        );
    }
    // The run's own files were replaced: the manifest holds all 8 tasks again.
    let manifest = std::fs::read_to_string(out.join("manifest.json")).expect("manifest");
    assert_eq!(manifest.matches("\"sha256\"").count(), 8, "{manifest}");
}
