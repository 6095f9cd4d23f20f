//! End-to-end tests of `[output.vacf]` (the velocity autocorrelation for the Green–Kubo
//! estimator of `D*`), driving the `haff` binary and reading the files' `/vacf` group:
//!
//! - MD, hard disks at phi = 0.001, alpha = 0.8, 6 trajectories of N = 2000: per trajectory,
//!   `D*_GK = (4/d^2) int C(s) ds` (trapezoid on the mean lags + one Richardson step, written
//!   here) against the MSD slope of the same file (`<|Delta l|^2> = (d^2/2) D* Delta tau`,
//!   (E 38), `l = g_e (K_d/2) n sigma^(d-1) r` (E 36) with the file's `contact_value` and number
//!   density, a least-squares line over `tau >= 5`, written here): the mean paired difference
//!   within 4 standard errors of the spread of the per-trajectory differences (two-sided
//!   false-failure rate `P(|t_5| > 4) = 1.03e-2` for 6 trajectories, Student t with 5 degrees
//!   of freedom).
//!   Lag 0 is `d` to round-off: in MD `T` is measured from the same frame, so `<|w|^2> = d`
//!   exactly (the normalisation check, not an independent one).
//! - DSMC, elastic Maxwellian bath: the `/vacf` layout (`units x lags`, the parameters),
//!   `C(0) = d` within 4 standard errors of the spread between replicas (`alpha = 1`: the
//!   tagged particles are distributed as the bath at every time), and byte-identical files on
//!   1 and 2 threads.
//! - Without the table nothing is written.
//! - An MD run SIGKILLed after its first checkpoint and resumed with `--resume` writes the same
//!   bytes (the `/vacf` sums, open origins and their stored velocities survive the checkpoint)
//!   as an uninterrupted run.

mod common;

use common::{h5_files, haff, kill_at_first_checkpoint, run_ok};
use haff_io::h5md::H5mdReader;

const MD: &str = r#"
format_version = 2
kind = "md"
seed = 7
[md]
dim = 2
n_particles = 2000
packing_fraction = 0.001
alpha = 0.8
trajectories = 6
equilibration_collisions_per_particle = 10
run = { collisions_per_particle = 80 }
sampling = { every_collisions_per_particle = 0.2 }
[md.observables]
temperature = true
collisions = true
msd = "all"
[output.vacf]
"#;

const DSMC: &str = r#"
format_version = 2
kind = "dsmc"
seed = 13
[dsmc]
dim = 3
method = "msd"
bath = "maxwellian"
alpha = 1.0
n_particles = 8000
replicas = 8
run = { tau = 12 }
sampling = { every_tau = 0.1 }
fit_from_tau = 2
[output.vacf]
window_tau = 4
origins_every_tau = 0.5
from_tau = 0
"#;

/// `/vacf` of a file: per unit `(C_j, s_j)` (value / origins, lag_tau / origins).
fn vacf_units(r: &H5mdReader) -> Vec<(Vec<f64>, Vec<f64>)> {
    let units = r.parameter_i64("vacf_units").expect("vacf_units") as usize;
    let lags = r.parameter_i64("vacf_lags").expect("vacf_lags") as usize;
    let get = |name: &str| {
        let s = r.series("vacf", name).expect("vacf series");
        assert_eq!(s.len(), 1, "one row");
        assert_eq!(s.width, units * lags, "{name}: width units x lags");
        s.value
    };
    let (value, lag_tau, origins) = (get("value"), get("lag_tau"), get("origins"));
    (0..units)
        .map(|u| {
            let range = u * lags..(u + 1) * lags;
            let o = &origins[range.clone()];
            let c = value[range.clone()]
                .iter()
                .zip(o)
                .map(|(v, n)| v / n)
                .collect();
            let s = lag_tau[range].iter().zip(o).map(|(v, n)| v / n).collect();
            (c, s)
        })
        .collect()
}

/// `(4/d^2) int_0^s_max C(s) ds`: trapezoid on the points `(s_j, C_j)` and on every other
/// point, one Richardson step (the grid is uniform up to MD's measured-tau jitter).
fn green_kubo(c: &[f64], s: &[f64], d: f64) -> f64 {
    let m = if (c.len() - 1) % 2 == 0 {
        c.len() - 1
    } else {
        c.len() - 2
    };
    let trap = |step: usize| {
        let idx: Vec<usize> = (0..=m).step_by(step).collect();
        idx.windows(2)
            .map(|w| 0.5 * (c[w[0]] + c[w[1]]) * (s[w[1]] - s[w[0]]))
            .sum::<f64>()
    };
    let (t1, t2) = (trap(1), trap(2));
    4.0 / (d * d) * (t1 + (t1 - t2) / 3.0)
}

fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Least-squares slope of `y` against `x`.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

#[test]
fn md_green_kubo_agrees_with_the_msd_slope_of_the_same_trajectories() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    std::fs::write(dir.join("md.toml"), MD).expect("config");
    run_ok(dir, &["run", "md.toml", "--out", "out"]);
    let files = h5_files(&dir.join("out"));
    assert_eq!(files.len(), 6);
    let d = 2.0;
    let (mut gk, mut msd) = (Vec::new(), Vec::new());
    for f in &files {
        let r = H5mdReader::open(f).expect("open");
        assert_eq!(r.parameter_str("vacf_unit").expect("unit"), "trajectory");
        assert_eq!(r.parameter_f64("vacf_from_tau").expect("from"), 5.0);
        let units = vacf_units(&r);
        assert_eq!(units.len(), 1);
        let (c, s) = &units[0];
        assert!(
            (c[0] - d).abs() < 1e-9,
            "C(0) = {} in {}",
            c[0],
            f.display()
        );
        assert_eq!(s[0], 0.0);
        // The window: the last mean lag within window_tau = 10 (MD's tau is measured).
        let last = *s.last().expect("lags");
        assert!(last <= 10.0 + 1e-6 && last > 9.5, "last mean lag {last}");
        gk.push(green_kubo(c, s, d));
        // MSD D* of the same file (E 36, E 38).
        let tau = r.observable("tau").expect("tau").value;
        let msd_r = r.observable("msd").expect("msd").value;
        let n = r.parameter_f64("number_density").expect("n");
        let g = r.parameter_f64("contact_value").expect("g_e");
        let k = 0.5 * 2.0 * std::f64::consts::PI.sqrt() * g * n; // g_e (K_2/2) n sigma
        let (x, y): (Vec<f64>, Vec<f64>) = tau
            .iter()
            .zip(&msd_r)
            .filter(|(t, _)| **t >= 5.0)
            .map(|(t, m)| (*t, m * k * k))
            .unzip();
        msd.push(slope(&x, &y) / (d * d / 2.0));
    }
    let diff: Vec<f64> = gk.iter().zip(&msd).map(|(a, b)| a - b).collect();
    let (dm, dse) = mean_se(&diff);
    let (g, gse) = mean_se(&gk);
    let (m, mse) = mean_se(&msd);
    eprintln!("MD: D*_GK = {g} +- {gse}, D*_MSD = {m} +- {mse}, paired {dm} +- {dse}");
    assert!(
        dm.abs() < 4.0 * dse,
        "D*_GK = {g} +- {gse}, D*_MSD = {m} +- {mse}: paired difference {dm} +- {dse} (band 4 \
         standard errors)"
    );
    // Power: the band is a few per cent of D*, and D* is the HCS value of dilute disks at
    // alpha = 0.8 (about 1.2: first Sonine (E 31) 1.15 plus a few per cent), not a broken one.
    assert!(4.0 * dse < 0.05 * g, "band {} of D* = {g}", 4.0 * dse);
    assert!((1.0..1.5).contains(&g), "D*_GK = {g}");
}

#[test]
fn dsmc_vacf_layout_lag_zero_and_thread_count() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    std::fs::write(dir.join("dsmc.toml"), DSMC).expect("config");
    run_ok(dir, &["run", "dsmc.toml", "--threads", "1", "--out", "a"]);
    run_ok(dir, &["run", "dsmc.toml", "--threads", "2", "--out", "b"]);
    let (fa, fb) = (h5_files(&dir.join("a")), h5_files(&dir.join("b")));
    assert_eq!(fa.len(), 1);
    assert!(
        std::fs::read(&fa[0]).expect("read") == std::fs::read(&fb[0]).expect("read"),
        "the files of 1 and 2 threads differ"
    );
    let r = H5mdReader::open(&fa[0]).expect("open");
    assert_eq!(r.parameter_i64("vacf_units").expect("units"), 8);
    assert_eq!(
        r.parameter_i64("vacf_lags").expect("lags"),
        41,
        "4 tau at 0.1, lag 0 too"
    );
    assert_eq!(r.parameter_str("vacf_unit").expect("unit"), "replica");
    assert_eq!(
        r.parameter_str("vacf_temperature").expect("T"),
        "bath temperature T_H(t)"
    );
    for (name, v) in [
        ("vacf_window_tau", 4.0),
        ("vacf_origins_every_tau", 0.5),
        ("vacf_from_tau", 0.0),
    ] {
        assert_eq!(r.parameter_f64(name).expect(name), v);
    }
    assert!(r
        .parameter_str("vacf_definition")
        .expect("def")
        .contains("D*_GK"));
    let origins = r.series("vacf", "origins").expect("origins").value;
    // Origins at tau 0, 0.5, ..., 12 (25); those up to tau 8 (17) reach the last lag.
    assert_eq!((origins[0], origins[40]), (25.0, 17.0));
    let units = vacf_units(&r);
    let c0: Vec<f64> = units.iter().map(|(c, _)| c[0]).collect();
    let (m, se) = mean_se(&c0);
    assert!(
        (m - 3.0).abs() < 4.0 * se,
        "C(0) = {m} +- {se}, expected d = 3"
    );
    for (_, s) in &units {
        for (j, x) in s.iter().enumerate() {
            assert!((x - 0.1 * j as f64).abs() < 1e-9, "lag {j}: {x}");
        }
    }
    // The paired Green–Kubo and MSD estimates are not compared here (crates/dsmc/tests/vacf.rs
    // does, with more particles); a sane D*: elastic hard spheres, about 1.02.
    let gk: Vec<f64> = units.iter().map(|(c, s)| green_kubo(c, s, 3.0)).collect();
    let (g, _) = mean_se(&gk);
    assert!((0.9..1.15).contains(&g), "D*_GK = {g}");
}

#[test]
fn without_the_table_nothing_is_written() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let text = DSMC.split("[output.vacf]").next().expect("head");
    std::fs::write(dir.join("dsmc.toml"), text).expect("config");
    run_ok(dir, &["run", "dsmc.toml", "--out", "out"]);
    let files = h5_files(&dir.join("out"));
    let r = H5mdReader::open(&files[0]).expect("open");
    assert!(r.series_names("vacf").map_or(true, |n| n.is_empty()));
    assert!(!r
        .parameter_names()
        .expect("parameters")
        .iter()
        .any(|n| n.starts_with("vacf")));
}

/// One MD trajectory of several seconds, checkpointed every 0.3 s of wall time, with origins
/// open across most checkpoints (window 20 tau, origins every 5 tau, samples about 1 tau
/// apart).
const CHECKPOINTED: &str = r#"
format_version = 2
kind = "md"
seed = 5
[md]
dim = 2
n_particles = 4000
packing_fraction = 0.2
alpha = 0.95
equilibration_collisions_per_particle = 2
run = { collisions_per_particle = 400 }
sampling = { every_collisions_per_particle = 2 }
observables = { msd = "all" }
[output]
checkpoint_seconds = 0.3
[output.vacf]
window_tau = 20
origins_every_tau = 5
from_tau = 2
"#;

#[test]
fn killed_and_resumed_md_run_keeps_the_vacf() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    std::fs::write(dir.join("scene.toml"), CHECKPOINTED).expect("config");
    run_ok(dir, &["run", "scene.toml", "--out", "a", "--threads", "1"]);
    let a = h5_files(&dir.join("a"));
    assert_eq!(a.len(), 1);
    kill_at_first_checkpoint(dir, "b", "1");
    let b_dir = dir.join("b");
    let out = haff(dir, &["run", "scene.toml", "--out", "b", "--resume"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "resume failed:\n{stderr}");
    assert!(stderr.contains("resumed from its checkpoint"), "{stderr}");
    let b = h5_files(&b_dir);
    assert_eq!(b.len(), 1);
    assert!(
        std::fs::read(&a[0]).expect("read") == std::fs::read(&b[0]).expect("read"),
        "the resumed file differs from the uninterrupted one"
    );
    let r = H5mdReader::open(&b[0]).expect("open");
    let origins = r.series("vacf", "origins").expect("origins").value;
    assert!(origins[0] >= 10.0, "origins: {}", origins[0]);
}
