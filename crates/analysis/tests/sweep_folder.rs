//! `haff-analyze` on a sweep's folder: one row per (point, alpha), sorted by (d, N, phi,
//! alpha); the ratio to the dilute first-Sonine D*(alpha) (E 31) of synthetic files whose MSD
//! grows with exactly that D* is 1 within its standard error; CPU seconds from the manifest;
//! a point that cannot be analysed is a `failed` row, not dropped; a plain run folder is not
//! taken for a sweep.

mod common;

use std::path::Path;

use common::SynthMd;
use haff_analysis::analysis::Settings;
use haff_analysis::sweep::{self, RowStatus};

/// Writes `trajectories` synthetic files per alpha into `OUT/<point>` and returns the
/// manifest entries (task name, relative file) of them.
fn write_point(
    out: &Path,
    point: &str,
    phi: f64,
    alphas: &[f64],
    trajectories: i64,
) -> Vec<String> {
    let dir = out.join(point);
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for &a in alphas {
        for t in 0..trajectories {
            let mut s = SynthMd::new(a, t);
            s.packing_fraction = phi;
            s.seed = 7000 + (1000.0 * phi) as u64 * 101 + t as u64 + (a * 1000.0) as u64 * 13;
            let path = s.write(&dir);
            let name = path.file_name().unwrap().to_str().unwrap().to_string();
            files.push(format!("{point}/{name}"));
        }
    }
    files
}

fn write_manifest(out: &Path, files: &[String], cpu_seconds: f64) {
    let tasks: serde_json::Map<String, serde_json::Value> = files
        .iter()
        .map(|f| {
            (
                f.trim_end_matches(".h5").to_string(),
                serde_json::json!({"file": f, "sha256": "0", "bytes": 1, "outcome": "completed",
                    "seed": "1", "cpu_seconds": cpu_seconds, "wall_seconds": cpu_seconds,
                    "collisions": 1}),
            )
        })
        .collect();
    let m = serde_json::json!({"format": "haff-manifest/1", "config_sha256": "0", "tasks": tasks});
    std::fs::write(out.join("manifest.json"), m.to_string()).unwrap();
}

#[test]
fn rows_per_point_and_alpha_with_ratio_to_theory_and_manifest_cost() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let alphas = [0.7, 0.9];
    let mut files = write_point(out, "d2_N1000_phi0.1", 0.1, &alphas, 6);
    files.extend(write_point(out, "d2_N1000_phi0.01", 0.01, &alphas, 6));
    write_manifest(out, &files, 0.25);
    assert!(sweep::is_sweep_dir(out));
    let r = sweep::analyse_sweep(out, &Settings::default()).unwrap();
    assert_eq!(r.failed_points, 0);
    assert_eq!(r.manifest_tasks, 24);
    // Sorted by phi then alpha: 0.01 before 0.1 although "phi0.01" < "phi0.1" either way;
    // check the numbers, not the names.
    let keys: Vec<(f64, f64)> = r
        .rows
        .iter()
        .map(|x| (x.packing_fraction.unwrap(), x.alpha.unwrap()))
        .collect();
    assert_eq!(keys, vec![(0.01, 0.7), (0.01, 0.9), (0.1, 0.7), (0.1, 0.9)]);
    for x in &r.rows {
        assert_eq!(x.status, RowStatus::Measured, "{x:?}");
        assert_eq!(
            (x.dim, x.n_particles, x.trajectories),
            (Some(2), Some(1000), Some(6))
        );
        let theory = haff_theory::d_star_first_sonine(x.alpha.unwrap(), haff_theory::Dim::Two);
        assert_eq!(x.theory_d_star, Some(theory));
        // The files' MSD grows with the theory D* (5 % noise per sample): the ratio must be 1
        // within 4 of its standard errors (the error is the measured one between members).
        let (ratio, se) = (x.ratio.unwrap(), x.ratio_std_error.unwrap());
        assert!(se > 0.0 && (ratio - 1.0).abs() < 4.0 * se, "{x:?}");
        assert!((x.d_star.unwrap() / theory - ratio).abs() < 1e-12);
        // Six tasks of 0.25 s each, from the manifest.
        assert_eq!(x.cpu_seconds_source, Some("manifest"));
        assert!((x.cpu_seconds.unwrap() - 1.5).abs() < 1e-12, "{x:?}");
        // The synthetic files hold no homogeneity series: unknown, not "homogeneous".
        assert_eq!(x.homogeneous, None);
    }
    // Every format carries every row.
    let csv = sweep::to_csv(&r);
    assert_eq!(csv.lines().count(), 1 + r.rows.len());
    assert_eq!(csv.lines().next().unwrap(), sweep::CSV_COLUMNS.join(","));
    let json: serde_json::Value = serde_json::from_str(&sweep::to_json(&r).unwrap()).unwrap();
    assert_eq!(json["schema"], sweep::SWEEP_SCHEMA);
    assert_eq!(json["rows"].as_array().unwrap().len(), 4);
    let table = sweep::to_table(&r);
    let point_lines = table
        .lines()
        .filter(|l| l.starts_with("d2_N1000_phi0.1 "))
        .count();
    assert_eq!(point_lines, 2, "{table}");
}

#[test]
fn a_failing_point_is_reported_not_dropped() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let files = write_point(out, "d2_N1000_phi0.1", 0.1, &[0.9], 4);
    // A point folder with a broken file, and a point the manifest names whose folder is gone.
    let bad = out.join("d3_N500_phi0.2");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("alpha_0.9000_traj_000.h5"), b"not hdf5").unwrap();
    let mut all = files.clone();
    all.push("d2_N64_phi0.3/alpha_0.9000_traj_000.h5".into());
    write_manifest(out, &all, 0.1);
    let r = sweep::analyse_sweep(out, &Settings::default()).unwrap();
    assert_eq!(r.failed_points, 2);
    let failed: Vec<_> = r
        .rows
        .iter()
        .filter(|x| x.status == RowStatus::Failed)
        .collect();
    assert_eq!(failed.len(), 2);
    let broken = failed.iter().find(|x| x.point == "d3_N500_phi0.2").unwrap();
    assert_eq!(
        (broken.dim, broken.n_particles, broken.packing_fraction),
        (Some(3), Some(500), Some(0.2))
    );
    assert!(
        broken.notes[0].contains("alpha_0.9000_traj_000.h5"),
        "{:?}",
        broken.notes
    );
    assert!(broken.d_star.is_none() && broken.ratio.is_none());
    let missing = failed.iter().find(|x| x.point == "d2_N64_phi0.3").unwrap();
    assert!(
        missing.notes[0].contains("d2_N64_phi0.3"),
        "{:?}",
        missing.notes
    );
    // The good point is still there, measured.
    let good: Vec<_> = r
        .rows
        .iter()
        .filter(|x| x.status == RowStatus::Measured)
        .collect();
    assert_eq!(good.len(), 1);
    assert_eq!(good[0].point, "d2_N1000_phi0.1");
    // The failed rows are in every format.
    assert!(sweep::to_csv(&r).contains("d3_N500_phi0.2,failed,3,500,0.2,"));
    assert!(sweep::to_table(&r).contains("failed"));
}

#[test]
fn cost_unknown_is_said_and_plain_folders_are_not_sweeps() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let files = write_point(out, "d2_N1000_phi0.1", 0.1, &[0.9], 4);
    // The manifest lists the files without cpu_seconds, and there is no summary.json.
    let tasks: serde_json::Map<String, serde_json::Value> = files
        .iter()
        .map(|f| (f.clone(), serde_json::json!({"file": f})))
        .collect();
    let m = serde_json::json!({"format": "haff-manifest/1", "tasks": tasks});
    std::fs::write(out.join("manifest.json"), m.to_string()).unwrap();
    let r = sweep::analyse_sweep(out, &Settings::default()).unwrap();
    let x = &r.rows[0];
    assert_eq!(x.cpu_seconds, None);
    assert!(
        x.notes.iter().any(|n| n.contains("CPU seconds unknown")),
        "{:?}",
        x.notes
    );
    // A plain run's folder (files at the top, a manifest beside them) is not a sweep.
    let plain = out.join("d2_N1000_phi0.1");
    std::fs::write(plain.join("manifest.json"), m.to_string()).unwrap();
    assert!(!sweep::is_sweep_dir(&plain));
    // A manifest of another format is an error naming the key.
    std::fs::write(
        out.join("manifest.json"),
        r#"{"format": "other/9", "tasks": {}}"#,
    )
    .unwrap();
    let e = sweep::analyse_sweep(out, &Settings::default()).unwrap_err();
    assert!(
        e.to_string().contains("format") && e.to_string().contains("other/9"),
        "{e}"
    );
}
