//! End to end: small versions of the paper's scenes (`configs/paper/`) with `[output.vacf]`,
//! run by `haff`, analysed by `haff-analyze --format json`: the Green–Kubo `D*` (`green_kubo`
//! of every group, from `/vacf`) agrees with the group's own estimator (MSD slope or sine
//! decay) of the same runs.
//!
//! Band: `|difference| <= 4 difference_std_error + |discretisation| + |truncation|` — four
//! standard errors of the paired per-unit difference (replicas in DSMC, trajectories in MD)
//! plus the analysis' own estimates of the quadrature error and of the
//! lags beyond the window; those are asserted small (below 1 % of D*), so the band is the
//! statistics. The band must be tight enough to see a few per cent: `4 difference_std_error`
//! below 5 % of D* (MSD, MD), 10 % for the sine scene, whose own estimator spreads about 2 %
//! between replicas at this size (measured: sine D* = 1.206 +- 0.025 from `haff-analyze`, the
//! recorded VACF's Green–Kubo 1.228 +- 0.005).
//!
//! False-failure rate: the differences' standard errors come from few units, so `4 se` is a
//! Student-t band, not a normal one: two-sided `P(|t_9| > 4) = 3.1e-3` for each DSMC scene
//! (10 replicas; the sine scene's combined error is of the same order), `P(|t_5| > 4) =
//! 1.03e-2` for the 6 MD trajectories: about 1.6e-2 in all (not the normal 6e-5 an earlier
//! version of these docs stated). The runs are seeded, so a build passes or fails
//! deterministically: the rate is the chance that a correct change of seeds or random streams
//! fails it. Lowering it at the same power needs
//! more units (e.g. 12 MD trajectories: `P(|t_11| > 4) = 2e-3`).
//!
//! `haff-analyze` must be built (module `analyze_bin`).
//!
//! The shrinking: fewer particles (MSD 40000, sine 100000, MD 2000 at the paper's packing
//! fraction), one alpha (0.8), 6 MD trajectories; the sine scene sampled every 0.1 tau instead
//! of 0.5 (the Green–Kubo quadrature needs lags finer than the velocity decay time, about 0.8
//! tau) and run to tau 25 instead of 50 (at 40000 particles over 50 tau its amplitude sinks into
//! the noise and the sine D* came out 12 % low, 1.08 +- 0.03, against 1.23 of the theory and of
//! the MSD scene).

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::analyze_bin;

use serde_json::Value;

/// `haff-analyze`: next to the test executable (target/<profile>/haff-analyze, built by
/// `cargo test --workspace` or `cargo build -p haff-analysis` with the same profile), or at
/// `$HAFF_ANALYZE_BIN`. (This test is registered with the `haff` binary's crate, which cannot
/// name another crate's binary.)
fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The paper config `name` with the lines of `keys` replaced (`key = ...` at the start of a
/// line) and `[output.vacf]` appended (window 10 tau, origins every tau, from fit_from_tau or
/// 5 in MD).
fn small(name: &str, keys: &[(&str, &str)]) -> String {
    let text = std::fs::read_to_string(repo_root().join("configs/paper").join(name))
        .expect("paper config");
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        match keys.iter().find(|(k, _)| *k == key) {
            Some((k, v)) => out.push_str(&format!("{k} = {v}\n")),
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    for (k, _) in keys {
        assert!(
            text.lines()
                .any(|l| l.split('=').next().unwrap_or("").trim() == *k),
            "{name} has no key {k}"
        );
    }
    out.push_str("\n[output.vacf]\nwindow_tau = 10\norigins_every_tau = 1\n");
    out
}

fn ok(cmd: &mut Command, what: &str) {
    let out = cmd.output().expect("the command starts");
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("green_kubo.{key} is not a number: {v}"))
}

#[test]
fn green_kubo_agrees_with_the_groups_estimator_on_the_paper_scenes() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let scenes = [
        (
            "fig2_msd_spheres.toml",
            small(
                "fig2_msd_spheres.toml",
                &[("alpha", "[0.8]"), ("n_particles", "40000")],
            ),
            10,
            0.05,
        ),
        (
            "fig3_sine_spheres.toml",
            small(
                "fig3_sine_spheres.toml",
                &[
                    ("n_particles", "100000"),
                    ("run", "{ tau = 25 }"),
                    ("sampling", "{ every_tau = 0.1 }"),
                ],
            ),
            10,
            0.10,
        ),
        (
            "fig4_md_disks.toml",
            small(
                "fig4_md_disks.toml",
                &[
                    ("alpha", "[0.8]"),
                    ("n_particles", "2000"),
                    ("trajectories", "6"),
                ],
            ),
            6,
            0.05,
        ),
    ];
    for (name, text, units, power) in scenes {
        let cfg = dir.join(name);
        std::fs::write(&cfg, &text).expect("config");
        let out = dir.join(name.trim_end_matches(".toml"));
        ok(
            Command::new(env!("CARGO_BIN_EXE_haff"))
                .arg("run")
                .arg(&cfg)
                .arg("--out")
                .arg(&out),
            &format!("haff run {name}"),
        );
        let json = dir.join(format!("{name}.json"));
        ok(
            Command::new(analyze_bin())
                .arg(&out)
                .args(["--format", "json", "-o"])
                .arg(&json),
            &format!("haff-analyze {name}"),
        );
        let report: Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("JSON");
        let groups = report["groups"].as_array().expect("groups");
        assert!(!groups.is_empty(), "{name}: no group");
        for g in groups {
            let gk = &g["green_kubo"];
            assert!(
                gk.is_object(),
                "{name}: group {} alpha {} without green_kubo",
                g["method"],
                g["alpha"]
            );
            assert_eq!(gk["units"].as_u64(), Some(units), "{name}: units");
            assert_eq!(num(gk, "window_tau"), 10.0, "{name}");
            let d = num(gk, "d_star");
            let (diff, se) = (num(gk, "difference"), num(gk, "difference_std_error"));
            let (disc, trunc) = (num(gk, "discretisation"), num(gk, "truncation"));
            eprintln!(
                "{name}: D*_GK = {d} +- {}, difference {diff} +- {se}, discretisation {disc}, \
                 truncation {trunc}",
                num(gk, "std_error")
            );
            assert!(
                disc.abs() < 0.01 * d && trunc.abs() < 0.01 * d,
                "{name}: systematics {disc}, {trunc} of D* = {d}"
            );
            assert!(
                diff.abs() <= 4.0 * se + disc.abs() + trunc.abs(),
                "{name}: D*_GK - D*(group) = {diff} +- {se} (band 4 standard errors + \
                 systematics {disc}, {trunc})"
            );
            assert!(
                4.0 * se < power * d,
                "{name}: band {} of D* = {d}",
                4.0 * se
            );
            let running = gk["running_integral"].as_array().expect("running_integral");
            assert!(
                running.len() > 10,
                "{name}: running integral of {}",
                running.len()
            );
        }
    }
}
