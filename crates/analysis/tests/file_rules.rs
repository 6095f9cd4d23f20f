//! Regression tests of issue 8 on synthetic run files written through haff-io, read and
//! analysed as `haff-analyze` does (`analyse_paths`), the result inspected in its JSON, table
//! and CSV forms. Each test states the defect it guards against; each failed on the code before
//! its fix.
//!
//! - A temperature below the f64 range (T from 1 to 1e-330 along Haff's law, so that
//!   `observables/temperature` holds subnormals and zeros) is analysed from
//!   `observables/ln_temperature`: zeta* equals its input to round-off, D* from S(t) is right.
//!   (Before: "non-positive temperature", or a failed fit silently became zeta* = 0.)
//! - A missing equilibration, trajectory_seed or bath attribute is an error naming the file
//!   and the attribute. (Before: silently 0, the file name, "first_sonine".)
//! - One trajectory: no `NaN` anywhere, "n/a" error bars, `null` errors with a note.
//! - A run that stopped early (`/parameters@outcome` a typed stop) is left out of the MD
//!   estimates and listed; a stopped DSMC run is flagged. An unknown outcome is a note.
//! - A DSMC summary with `cpu_seconds: null` is not replaced by its wall time.
//! - Without `observables/tau`, the reduced time is that of the MD writer, (E 36) with the
//!   Enskog frequency g_e nu0 (before: Boltzmann nu0, a factor g_e off).
//! - The HCS warnings (Haff departure; clustering) are in the table and the JSON.

mod common;

use std::path::{Path, PathBuf};

use common::{write_dsmc_msd, SynthMd};
use haff_analysis::{analyse_paths, report, Settings};
use haff_theory::{d_star_first_sonine, zeta_star, Dim};
use serde_json::Value;

fn analyse_json(paths: &[PathBuf]) -> Value {
    let r = analyse_paths(paths, &Settings::default()).expect("analysis");
    serde_json::from_str(&report::to_json(&r).expect("JSON")).expect("valid JSON")
}

fn analyse_err(paths: &[PathBuf]) -> String {
    match analyse_paths(paths, &Settings::default()) {
        Ok(_) => panic!("the analysis of {paths:?} should fail"),
        Err(e) => e.to_string(),
    }
}

fn write_all(dir: &Path, files: &[SynthMd]) -> Vec<PathBuf> {
    files.iter().map(|f| f.write(dir)).collect()
}

fn notes(g: &Value) -> Vec<String> {
    g["notes"]
        .as_array()
        .unwrap_or_else(|| panic!("no notes in {g}"))
        .iter()
        .map(|n| n.as_str().expect("note").to_string())
        .collect()
}

#[test]
fn temperature_below_the_f64_range_is_analysed_from_ln_temperature() {
    let tmp = tempfile::tempdir().unwrap();
    let alpha = 0.5;
    let zs = zeta_star(alpha, Dim::Two);
    // T(tau) = exp(-2 zeta* tau) down to 1e-330: subnormal from 2.2e-308, zero below 4.9e-324.
    let tau_end = 330.0 * std::f64::consts::LN_10 / (2.0 * zs);
    let files: Vec<SynthMd> = (0..4)
        .map(|j| {
            let mut s = SynthMd::new(alpha, j);
            s.tau_end = tau_end;
            s.samples = 2000;
            s
        })
        .collect();
    let paths = write_all(tmp.path(), &files);
    let r = analyse_json(&paths);
    let g = &r["groups"][0];
    let h = &g["haff"];
    let z = h["zeta_star"].as_f64().expect("zeta*");
    eprintln!(
        "zeta* = {z:.17} (input {zs:.17}), relative error {:.2e}; D* = {} +- {} (E 31: {})",
        (z / zs - 1.0).abs(),
        g["d_star"]["value"],
        g["d_star"]["std_error"],
        d_star_first_sonine(alpha, Dim::Two)
    );
    // The samples are exact to a few ulp in sqrt(T) = exp(ln T / 2) and t (|ln T| <= 760 is
    // exact as stored; t and exp round to 1 ulp); the 2x2 normal equations of the fit amplify
    // them by 1/(1 - rho^2), rho the correlation of their columns, which is well below 0.9 for
    // a run sampled over the whole cooling. So the slope is exact to ~1e-14; 1e-12 leaves a
    // factor 100 and is still 1e10 times below the old failure (zeta* = 0 or an error).
    assert!(
        (z / zs - 1.0).abs() < 1e-12,
        "zeta* = {z} against the input {zs}"
    );
    assert!(
        h["max_deviation_from_theory"].as_f64().unwrap() < 1e-10,
        "{h}"
    );
    assert_eq!(h["departs"], false, "{}", h["blocks"]);
    // D* from S(t), whose D0_E(T) ~ sqrt(T) is exp(ln T / 2): within 3 of its standard errors.
    let d = g["d_star"]["value"].as_f64().expect("D*");
    let se = g["d_star"]["std_error"].as_f64().expect("D* error");
    let th = d_star_first_sonine(alpha, Dim::Two);
    assert!((d - th).abs() < 3.0 * se, "D* = {d} +- {se} against {th}");
    // The reduced time reaches the input's (the file's tau is exact here).
    let tau_last = g["d_star"]["window"]["tau_end"].as_f64().unwrap();
    assert!((tau_last / tau_end - 1.0).abs() < 1e-12, "{tau_last}");
    assert_eq!(r["non_finite_fields"], Value::Array(vec![]));
}

#[test]
fn a_fit_that_cannot_be_made_in_t_is_never_zeta_star_zero() {
    // An older file (no ln_temperature) whose T falls into the subnormals (1e-312): T itself
    // is positive, so it is read, and its logarithm is exact to ~1e-13. The old fit weighted by
    // T^-1 overflowed there, failed, and each failure became zeta* = 0.
    let tmp = tempfile::tempdir().unwrap();
    let alpha = 0.5;
    let zs = zeta_star(alpha, Dim::Two);
    let tau_end = 312.0 * std::f64::consts::LN_10 / (2.0 * zs);
    let files: Vec<SynthMd> = (0..3)
        .map(|j| {
            let mut s = SynthMd::new(alpha, j);
            s.tau_end = tau_end;
            s.samples = 1000;
            s.ln_temperature = false;
            s
        })
        .collect();
    let paths = write_all(tmp.path(), &files);
    let r = analyse_json(&paths);
    let h = &r["groups"][0]["haff"];
    let members: Vec<f64> = h["member_zeta_star"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().expect("every member fitted"))
        .collect();
    eprintln!("member zeta* {members:?} (input {zs})");
    // ln of a subnormal near 1e-312 carries ~1e-12 relative error in T (quantum 4.9e-324), so
    // 1e-10 on zeta* is generous and still far from 0.
    for z in members {
        assert!((z / zs - 1.0).abs() < 1e-10, "{z} against {zs}");
    }
    assert_eq!(h["failed_members"], Value::Array(vec![]));
}

#[test]
fn missing_attributes_are_errors_naming_the_file_and_the_attribute() {
    for attr in ["equilibration_collisions_per_particle", "trajectory_seed"] {
        let tmp = tempfile::tempdir().unwrap();
        let mut files: Vec<SynthMd> = (0..3).map(|j| SynthMd::new(0.8, j)).collect();
        files[1].omit = vec![attr];
        let paths = write_all(tmp.path(), &files);
        let e = analyse_err(&paths);
        eprintln!("{attr}: {e}");
        assert!(
            e.contains("alpha_0.8000_traj_001.h5") && e.contains(attr) && e.contains("not found"),
            "{e}"
        );
    }
    let tmp = tempfile::tempdir().unwrap();
    let p = write_dsmc_msd(tmp.path(), 0.8, Some(("completed", None)), &["bath"], 1);
    let e = analyse_err(&[p]);
    eprintln!("bath: {e}");
    assert!(
        e.contains("alpha_0.8000.h5") && e.contains("bath") && e.contains("not found"),
        "{e}"
    );
}

#[test]
fn one_trajectory_prints_no_nan_and_flags_every_missing_error() {
    let tmp = tempfile::tempdir().unwrap();
    let mut s = SynthMd::new(0.8, 0);
    s.homogeneity = true;
    s.ln_t_walk = 0.002;
    let paths = vec![s.write(tmp.path())];
    let rep = analyse_paths(&paths, &Settings::default()).expect("analysis");
    let table = report::to_table(&rep);
    eprintln!("{table}");
    assert!(!table.contains("NaN") && !table.contains("inf"), "{table}");
    assert!(
        table.contains("zeta* = ") && table.contains("+- n/a"),
        "{table}"
    );
    let json = report::to_json(&rep).unwrap();
    assert!(!json.contains("NaN"));
    let r: Value = serde_json::from_str(&json).unwrap();
    assert_eq!(r["non_finite_fields"], Value::Array(vec![]));
    let g = &r["groups"][0];
    assert_eq!(g["haff"]["zeta_star_std_error"], Value::Null);
    assert!(g["haff"]["zeta_star"].is_number());
    // The departure test is not made, and said so (not "no departure").
    assert_eq!(g["haff"]["departs"], Value::Null);
    assert!(g["haff"]["departure_not_tested"]
        .as_str()
        .is_some_and(|s| s.contains("at least 2")));
    assert!(
        notes(g).iter().any(|n| n.contains("one trajectory")),
        "{:?}",
        notes(g)
    );
    let warnings = g["hcs"]["warnings"].as_array().expect("hcs warnings");
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("not tested")),
        "{warnings:?}"
    );
    // CSV: the empty error cell, and the notes column says why.
    let csv = report::to_csv(&rep);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row = lines.next().unwrap();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(*header.last().unwrap(), "notes");
    let cells: Vec<&str> = row.splitn(header.len(), ',').collect();
    assert_eq!(cells[col("zeta_star_std_error")], "");
    assert!(cells[col("notes")].contains("one trajectory"), "{row}");
    assert!(!csv.contains("NaN"));
}

#[test]
fn stopped_runs_are_left_out_of_md_estimates_and_flagged_in_dsmc() {
    let tmp = tempfile::tempdir().unwrap();
    let mut files: Vec<SynthMd> = (0..5).map(|j| SynthMd::new(0.8, j)).collect();
    files[2].outcome = Some((
        "inelastic_collapse",
        Some("particles 3 and 7 collided 1e6 times within 1e-12 sigma"),
    ));
    files[2].keep = Some(150);
    let paths = write_all(tmp.path(), &files);
    let r = analyse_json(&paths);
    let g = &r["groups"][0];
    assert_eq!(g["members"], 4, "{}", g["notes"]);
    assert_eq!(g["samples"], 401, "a stopped run must not cut the others");
    let ex = g["excluded"].as_array().expect("excluded");
    assert_eq!(ex.len(), 1);
    assert!(ex[0]["file"].as_str().unwrap().ends_with("traj_002.h5"));
    assert_eq!(ex[0]["outcome"], "inelastic_collapse");
    assert!(notes(g)
        .iter()
        .any(|n| n.contains("stopped early") && n.contains("traj_002.h5")));
    assert!(g["d_star"]["value"].is_number());

    // DSMC: a single file per alpha, analysed up to the stop and flagged.
    let tmp = tempfile::tempdir().unwrap();
    let p = write_dsmc_msd(
        tmp.path(),
        0.8,
        Some(("resource_bound", Some("sample bound reached"))),
        &[],
        2,
    );
    let r = analyse_json(&[p]);
    let g = &r["groups"][0];
    assert_eq!(g["stopped"]["outcome"], "resource_bound", "{g}");
    assert!(notes(g).iter().any(|n| n.contains("stopped early")));
    let table = report::to_table(
        &analyse_paths(&[tmp.path().to_path_buf()], &Settings::default()).unwrap(),
    );
    assert!(table.contains("STOPPED EARLY (resource_bound"), "{table}");

    // No outcome attribute (an older file): used, and said so.
    let tmp = tempfile::tempdir().unwrap();
    let p = write_dsmc_msd(tmp.path(), 0.8, None, &[], 3);
    let r = analyse_json(&[p]);
    let g = &r["groups"][0];
    assert_eq!(g["outcome_unknown"], 1);
    assert!(notes(g)
        .iter()
        .any(|n| n.contains("no /parameters@outcome")));

    // An outcome that is none of the allowed ones: an error naming them.
    let tmp = tempfile::tempdir().unwrap();
    let p = write_dsmc_msd(tmp.path(), 0.8, Some(("exploded", None)), &[], 4);
    let e = analyse_err(&[p]);
    assert!(
        e.contains("outcome") && e.contains("exploded") && e.contains("resource_bound"),
        "{e}"
    );
}

#[test]
fn dsmc_cpu_seconds_are_not_replaced_by_wall_seconds() {
    let tmp = tempfile::tempdir().unwrap();
    let p = write_dsmc_msd(tmp.path(), 0.8, Some(("completed", None)), &[], 5);
    std::fs::write(
        tmp.path().join("summary.json"),
        r#"{"results": [{"file": "alpha_0.8000.h5", "wall_seconds": 5.0, "cpu_seconds": null}]}"#,
    )
    .unwrap();
    let r = analyse_json(&[p]);
    let g = &r["groups"][0];
    assert_eq!(g["cost"]["unit"], "collisions", "{}", g["cost"]);
    assert!(
        notes(g)
            .iter()
            .any(|n| n.contains("CPU seconds unknown") && n.contains("cpu_seconds")),
        "{:?}",
        notes(g)
    );
}

#[test]
fn reduced_time_without_tau_is_that_of_the_md_writer() {
    // A dense gas, g_e = 1.43 (Henderson, phi = 0.2): (E 36) with the Enskog frequency.
    let tmp = tempfile::tempdir().unwrap();
    let files: Vec<SynthMd> = (0..3)
        .map(|j| {
            let mut s = SynthMd::new(0.8, j);
            s.packing_fraction = 0.2;
            s.tau = false;
            s
        })
        .collect();
    let paths = write_all(tmp.path(), &files);
    let r = analyse_json(&paths);
    let tau_end = r["groups"][0]["d_star"]["window"]["tau_end"]
        .as_f64()
        .unwrap();
    // The writer's quadrature (haff_theory::sqrt_temperature_integral) is exact for a Haff law
    // between samples, as this noise-free T is: what is left is round-off, a few ulps per
    // interval over 400 positive terms (400 x 4 x 1.1e-16 < 2e-13; 1e-12 leaves room for the
    // t(tau) conversion of the grid). The trapezoid rule errs by (zeta* dtau)^2/6 ~ 1e-5 per
    // interval here, and a factor g_e = 1.43 (the Boltzmann frequency of an old fallback) by 30 %.
    let bound = 1e-12;
    eprintln!(
        "tau at the end {tau_end}, relative error {:.2e}, bound {bound:.2e}",
        tau_end / 20.0 - 1.0
    );
    assert!(
        (tau_end / 20.0 - 1.0).abs() < bound,
        "tau at the end = {tau_end}, the grid's 20"
    );
}

#[test]
fn hcs_warnings_are_in_the_table_and_the_json() {
    // Haff's law, then from tau = 12 a cooling 30 % slower; no homogeneity observable.
    let tmp = tempfile::tempdir().unwrap();
    let files: Vec<SynthMd> = (0..10)
        .map(|j| {
            let mut s = SynthMd::new(0.8, j);
            s.ln_t_walk = 0.002;
            s.slow_down = Some((12.0, 0.3));
            s
        })
        .collect();
    let paths = write_all(tmp.path(), &files);
    let rep = analyse_paths(&paths, &Settings::default()).unwrap();
    let table = report::to_table(&rep);
    eprintln!("{table}");
    assert!(table.contains("HCS WARNING: alpha = 0.8"), "{table}");
    assert!(table.contains("homogeneity = true"), "{table}");
    let r: Value = serde_json::from_str(&report::to_json(&rep).unwrap()).unwrap();
    let v = &r["groups"][0]["hcs"];
    assert_eq!(v["left_hcs"], true, "{v}");
    assert_eq!(v["haff_departure"], true);
    assert_eq!(v["clustering"], Value::Null);
    let w = v["warnings"][0].as_str().unwrap();
    assert!(
        w.contains("above Haff's law") && w.contains("from tau = "),
        "{w}"
    );

    // The same with clustering in the homogeneity series from tau = 12.
    let tmp = tempfile::tempdir().unwrap();
    let files: Vec<SynthMd> = files
        .iter()
        .map(|s| {
            let mut s = s.clone();
            s.homogeneity = true;
            s.cluster_from_tau = Some(12.0);
            s
        })
        .collect();
    let paths = write_all(tmp.path(), &files);
    let rep = analyse_paths(&paths, &Settings::default()).unwrap();
    let table = report::to_table(&rep);
    eprintln!("{table}");
    let r: Value = serde_json::from_str(&report::to_json(&rep).unwrap()).unwrap();
    let v = &r["groups"][0]["hcs"];
    assert_eq!(v["clustering"], true, "{v}");
    assert_eq!(v["vortices"], false, "{v}");
    let all: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        all.iter()
            .any(|w| w.contains("clustering: from tau = ") && w.contains("density_rms")),
        "{all:?}"
    );
    assert!(
        table.contains("HCS WARNING: alpha = 0.8: clustering"),
        "{table}"
    );
}
