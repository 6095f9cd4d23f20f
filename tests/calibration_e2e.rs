//! The error bars of `haff-analyze` against the scatter between seeds, on one cheap real scene:
//! DSMC of tagged hard spheres in the prescribed first-Sonine bath (MSD method, 10 replicas of
//! 1000 particles, tau 40, the plateau from `fit_from_tau = 10`) at alpha = 0, 0.5 and 1, run
//! with 100 seeds by `haff run` and analysed by `haff-analyze --format json`, as a user runs
//! them. Per alpha, `ratio = sd(D* over seeds) / mean(reported error)` must be 1 within 4 of
//! its own standard deviations, `1/sqrt(2 (seeds - 1)) = 0.071` (a sample standard deviation's
//! relative spread; the mean error's own scatter is smaller). The errors before this
//! calibration were reported 1.2-1.6 times too small at some settings (README, "Error bars
//! against the scatter between seeds"; the full table comes from
//! `scripts/calibrate_errors.py`). The runs are deterministic: the test's outcome is fixed by
//! its seeds; a correct error bar fails it with probability ~6e-5 per alpha.

mod common;

use std::process::Command;

use common::{analyze_bin, run_ok};
use serde_json::Value;

const SEEDS: u64 = 100;

fn scene(seed: u64, out: &str) -> String {
    format!(
        r#"
format_version = 2
kind = "dsmc"
seed = {seed}
[dsmc]
dim = 3
method = "msd"
alpha = [0.0, 0.5, 1.0]
n_particles = 10000
bath = "first_sonine"
replicas = 10
run = {{ tau = 40 }}
sampling = {{ every_tau = 0.2 }}
fit_from_tau = 10
[output]
dir = "{out}"
"#
    )
}

#[test]
fn dsmc_msd_errors_match_the_scatter_between_seeds() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    // alpha -> (values, errors)
    let mut by_alpha: std::collections::BTreeMap<String, (Vec<f64>, Vec<f64>)> = Default::default();
    for seed in 1..=SEEDS {
        let out = format!("s{seed}");
        let cfg = format!("s{seed}.toml");
        std::fs::write(dir.join(&cfg), scene(900_000 + seed, &out)).expect("config");
        run_ok(dir, &["run", &cfg, "--threads", "2"]);
        let a = Command::new(analyze_bin())
            .arg(dir.join(&out))
            .args(["--format", "json"])
            .output()
            .expect("haff-analyze runs");
        assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
        let r: Value = serde_json::from_slice(&a.stdout).expect("JSON");
        for g in r["groups"].as_array().expect("groups") {
            let d = &g["d_star"];
            let e = by_alpha.entry(format!("{}", g["alpha"])).or_default();
            e.0.push(d["value"].as_f64().expect("value"));
            e.1.push(d["std_error"].as_f64().expect("error"));
        }
        std::fs::remove_dir_all(dir.join(&out)).expect("clean up");
    }
    let band = 4.0 / (2.0 * (SEEDS as f64 - 1.0)).sqrt();
    for (alpha, (v, e)) in &by_alpha {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let me = e.iter().sum::<f64>() / n;
        let ratio = sd / me;
        eprintln!(
            "alpha {alpha}: {} seeds, mean D* {m:.4}, scatter {sd:.5}, mean error {me:.5}, ratio \
             {ratio:.3} (band 1 +- {band:.3})",
            v.len()
        );
        assert_eq!(v.len() as u64, SEEDS);
        assert!((ratio - 1.0).abs() < band, "alpha {alpha}: ratio {ratio}");
    }
}
