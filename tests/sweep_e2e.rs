//! End-to-end tests of sweeps, the manifest and `haff run --resume` / `--tasks`: a sweep
//! run in pieces (subsets, a resume after files were lost or damaged) gives the same bytes,
//! file for file, as the sweep run in one go; tasks keep their seeds when a sweep grows.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{haff, run_ok};

/// A small sweep: 2 disk densities x 2 alphas x 3 trajectories, and one sphere point with
/// 2 trajectories: 14 tasks of N = 200-300, a fraction of a second each.
const SWEEP: &str = r#"
format_version = 1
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
collisions = true
msd = "all"

[[sweep]]
packing_fraction = [0.01, 0.1]
alpha = [0.7, 1.0]
trajectories = 3

[[sweep]]
dim = [3]
n_particles = [300]
"#;

fn write_config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write config");
    path
}

/// The manifest's tasks: name -> (sha256, seed).
fn manifest(dir: &Path) -> BTreeMap<String, (String, String)> {
    let text = std::fs::read_to_string(dir.join("manifest.json")).expect("manifest");
    let value: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(value["format"], "haff-manifest/1");
    value["tasks"]
        .as_object()
        .expect("tasks")
        .iter()
        .map(|(name, r)| {
            let file = dir.join(r["file"].as_str().expect("file"));
            let bytes = std::fs::read(&file).expect("task file exists");
            assert_eq!(r["bytes"].as_u64(), Some(bytes.len() as u64), "{name}");
            (
                name.clone(),
                (
                    r["sha256"].as_str().expect("sha").to_string(),
                    r["seed"].as_str().expect("seed").to_string(),
                ),
            )
        })
        .collect()
}

#[test]
fn a_sweep_run_in_pieces_equals_the_sweep_run_at_once() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = write_config(tmp.path(), "sweep.toml", SWEEP);
    let config = config.to_str().expect("utf-8");
    run_ok(
        tmp.path(),
        &["run", config, "--out", "whole", "--threads", "2"],
    );
    let whole = manifest(&tmp.path().join("whole"));
    assert_eq!(whole.len(), 14);
    for point in ["d2_N200_phi0.01", "d2_N200_phi0.1", "d3_N300_phi0.05"] {
        assert!(
            tmp.path()
                .join("whole")
                .join(point)
                .join("summary.json")
                .is_file(),
            "{point}"
        );
    }
    let rows: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("whole/sweep_summary.json")).expect("table"),
    )
    .expect("json");
    assert_eq!(rows.as_array().expect("rows").len(), 5);
    assert!(rows
        .as_array()
        .expect("rows")
        .iter()
        .all(|r| r["summary"].is_object()));
    // A point's summary holds the per-trajectory results, not every sample of them.
    let summary = std::fs::read_to_string(tmp.path().join("whole/d2_N200_phi0.1/summary.json"))
        .expect("summary");
    assert!(summary.contains("\"trajectories\"") && !summary.contains("\"series\""));
    // Each point runs in its own dimension, with its own N and box (regression: every point
    // of a sweep over dim ran in the base table's dimension).
    for (point, dim, n, phi) in [
        ("d2_N200_phi0.1", 2, 200, 0.1),
        ("d3_N300_phi0.05", 3, 300, 0.05),
    ] {
        let file = common::h5_files(&tmp.path().join("whole").join(point))[0].clone();
        let r = haff_io::h5md::H5mdReader::open(&file).expect("open");
        assert_eq!(r.parameter_i64("dim").expect("dim"), dim, "{point}");
        assert_eq!(r.parameter_i64("n_particles").expect("n"), n, "{point}");
        let side = r.parameter_f64("box_side").expect("box side");
        let expected = haff_theory::Dim::new(dim as u32)
            .expect("dim")
            .box_side(n as usize, phi, 1.0);
        assert!(
            (side / expected - 1.0).abs() < 1e-12,
            "{point}: box {side} vs {expected}"
        );
    }

    // Pieces: a subset on one thread, then the rest with --resume.
    run_ok(
        tmp.path(),
        &[
            "run",
            config,
            "--out",
            "pieces",
            "--threads",
            "1",
            "--tasks",
            "0-3,9",
        ],
    );
    let part = manifest(&tmp.path().join("pieces"));
    assert_eq!(part.len(), 5);
    let table = std::fs::read_to_string(tmp.path().join("pieces/sweep_summary.json")).expect("t");
    assert!(
        table.contains("\"summary\": null"),
        "incomplete points have no summary yet"
    );
    // Without --resume the earlier run is never touched.
    let refused = haff(tmp.path(), &["run", config, "--out", "pieces"]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--force"));
    assert_eq!(manifest(&tmp.path().join("pieces")), part);
    let out = run_ok(tmp.path(), &["run", config, "--out", "pieces", "--resume"]);
    assert!(out.contains("d3_N300_phi0.05"), "{out}");
    assert_eq!(manifest(&tmp.path().join("pieces")), whole);

    // Lost and damaged files: --resume reruns exactly those, keeps the damaged one aside.
    let dir = tmp.path().join("pieces");
    std::fs::remove_file(dir.join("d2_N200_phi0.1/alpha_0.7000_traj_001.h5")).expect("rm");
    let damaged = dir.join("d3_N300_phi0.05/alpha_0.9000_traj_000.h5");
    let mut bytes = std::fs::read(&damaged).expect("read");
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&damaged, &bytes).expect("damage");
    let run = haff(tmp.path(), &["run", config, "--out", "pieces", "--resume"]);
    assert!(run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("12 already complete (verified), 2 to run"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(damaged.with_extension("h5.unverified")).expect("kept"),
        bytes
    );
    assert_eq!(manifest(&dir), whole);
}

/// A task keeps its seed, and its file its data, when the sweep around it grows.
#[test]
fn tasks_keep_their_seeds_when_the_sweep_grows() {
    let tmp = tempfile::tempdir().expect("tmp");
    let small = SWEEP.replace("packing_fraction = [0.01, 0.1]", "packing_fraction = [0.1]");
    let small = write_config(tmp.path(), "small.toml", &small);
    let large = write_config(tmp.path(), "large.toml", SWEEP);
    run_ok(
        tmp.path(),
        &["run", small.to_str().expect("utf-8"), "--out", "small"],
    );
    // The larger sweep resumed in the small one's folder: the small one's tasks are complete
    // (same spec), only the new ones run.
    std::fs::create_dir_all(tmp.path().join("grown")).expect("mkdir");
    let small_tasks = manifest(&tmp.path().join("small"));
    let run = haff(
        tmp.path(),
        &["run", small.to_str().expect("utf-8"), "--out", "grown"],
    );
    assert!(run.status.success());
    let run = haff(
        tmp.path(),
        &[
            "run",
            large.to_str().expect("utf-8"),
            "--out",
            "grown",
            "--resume",
        ],
    );
    assert!(run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains(&format!(
            "{} already complete (verified)",
            small_tasks.len()
        )),
        "{stderr}"
    );
    let grown = manifest(&tmp.path().join("grown"));
    for (name, (sha, seed)) in &small_tasks {
        assert_eq!(&grown[name].1, seed, "{name}: seed");
        assert_eq!(&grown[name].0, sha, "{name}: bytes");
    }
    assert_eq!(grown.len(), 14);
}

#[test]
fn force_and_resume_exclude_each_other_and_bad_task_specs_are_refused() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = write_config(tmp.path(), "sweep.toml", SWEEP);
    let config = config.to_str().expect("utf-8");
    let out = haff(tmp.path(), &["run", config, "--force", "--resume"]);
    assert!(!out.status.success());
    for (spec, message) in [
        ("3-1", "allowed: task indices and ranges"),
        ("x", "allowed: task indices and ranges"),
        ("14", "task 14 does not exist; allowed: 0-13"),
    ] {
        let out = haff(tmp.path(), &["run", config, "--out", "o", "--tasks", spec]);
        assert!(!out.status.success(), "{spec}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(message), "{spec}: {stderr}");
    }
}

/// A DSMC sweep (dim x alpha): its tasks are alphas of points; a subset and a resume give
/// the files of the whole run, and the point summaries appear when every alpha finished.
#[test]
fn a_dsmc_sweep_resumes_to_the_same_bytes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let config = write_config(
        tmp.path(),
        "dsmc.toml",
        r#"
format_version = 2
kind = "dsmc"
seed = 8
[dsmc]
dim = 3
method = "msd"
alpha = [0.9]
n_particles = 2000
replicas = 2
run = { tau = 6 }
fit_from_tau = 2
[sweep]
dim = [2, 3]
alpha = [0.6, 1.0]
"#,
    );
    let config = config.to_str().expect("utf-8");
    run_ok(tmp.path(), &["run", config, "--out", "whole"]);
    let whole = manifest(&tmp.path().join("whole"));
    assert_eq!(
        whole.keys().cloned().collect::<Vec<_>>(),
        [
            "d2_N2000/alpha_0.6000",
            "d2_N2000/alpha_1.0000",
            "d3_N2000/alpha_0.6000",
            "d3_N2000/alpha_1.0000"
        ]
    );
    run_ok(
        tmp.path(),
        &["run", config, "--out", "pieces", "--tasks", "1,2"],
    );
    assert!(!tmp.path().join("pieces/d2_N2000/summary.json").exists());
    run_ok(tmp.path(), &["run", config, "--out", "pieces", "--resume"]);
    assert_eq!(manifest(&tmp.path().join("pieces")), whole);
    for point in ["d2_N2000", "d3_N2000"] {
        assert!(tmp
            .path()
            .join("pieces")
            .join(point)
            .join("summary.json")
            .is_file());
    }
}
