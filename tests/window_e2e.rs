//! End-to-end tests of the window analysis of D(t) (`haff_analysis::windows`) on real MD:
//! `haff run` then `haff-analyze --format json`, as a user runs them.
//!
//! - **Dense elastic spheres** (phi = 0.3, N = 1372, 30 trajectories): the running D(t) of a
//!   dense fluid rises for tens of mean free times (the t^(-3/2) tail of the velocity
//!   autocorrelation, cut off in a periodic box once its slowest shear mode has decayed).
//!   A run of 21 collisions per particle (tau ~ 10.5; the earlier D*(alpha, phi) study ran 20)
//!   has one window, [5.2, 10.5]: it must be refused as a transport coefficient
//!   (`too_short`). A run of 640 (tau ~ 320) must give a transport coefficient (plateau or
//!   t^(-1/2) extrapolation) above the short window's value by more than 4 combined standard
//!   errors, its windows must rise from the first to the last by more than 4 combined errors,
//!   and it must not be a plateau from the first window. (The box's slowest shear mode relaxes
//!   in tau ~ 18 (Enskog viscosity), so the run reaches past its cut-off: the verdict is the
//!   box's plateau, or "not settled", never an extrapolation.)
//! - **Dilute elastic spheres** (phi = 0.01, N = 500, 30 trajectories, 80 collisions per
//!   particle, windows [5, 10], [10, 20], [20, 40]): the windows agree, the verdict is a
//!   plateau from the first window, and the value is the converged Chapman–Enskog D* of
//!   elastic spheres (`haff_theory::CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES`) within 4
//!   standard errors plus 1 % (an allowance, not derived, for the correlated-collision
//!   corrections at phi = 0.01, which this run cannot resolve). On a true
//!   plateau the three tests at 5 % reject it in 6-9 % of seeds (measured on synthetic data,
//!   `crates/analysis/tests/window_convergence.rs`): that is this test's false-failure rate
//!   per seed (the runs are deterministic: a given seed passes or fails for good).
//!
//! `haff-analyze` must be built (`analyze_bin`).

mod common;

use std::path::Path;
use std::process::Command;

use common::{analyze_bin, run_ok};
use serde_json::Value;

fn scene(n: usize, phi: f64, cpp: f64, out: &str) -> String {
    format!(
        r#"
format_version = 2
kind = "md"
seed = 2121
[md]
dim = 3
n_particles = {n}
packing_fraction = {phi}
alpha = 1.0
trajectories = 30
equilibration_collisions_per_particle = 10
run = {{ collisions_per_particle = {cpp} }}
sampling = {{ every_collisions_per_particle = 0.5 }}
[md.observables]
temperature = true
collisions = true
msd = "all"
[output]
dir = "{out}"
"#
    )
}

/// Runs the scene and returns the one group of `haff-analyze --format json`.
fn run_and_analyse(dir: &Path, name: &str, config: &str) -> Value {
    std::fs::write(dir.join(format!("{name}.toml")), config).expect("config");
    run_ok(dir, &["run", &format!("{name}.toml")]);
    let out = Command::new(analyze_bin())
        .arg(dir.join(name))
        .args(["--format", "json"])
        .output()
        .expect("haff-analyze runs");
    assert!(
        out.status.success(),
        "haff-analyze failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(r["non_finite_fields"], Value::Array(vec![]));
    r["groups"][0].clone()
}

fn num(v: &Value, path: &str) -> f64 {
    let mut x = v;
    for k in path.split('.') {
        x = &x[k];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path}: {x}"))
}

#[test]
fn dense_elastic_spheres_rise_and_a_short_window_is_refused() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    // 21 collisions per particle: tau ~ 10.5, one window [5.2, 10.5].
    let short = run_and_analyse(dir, "short", &scene(1372, 0.3, 21.0, "short"));
    let s = &short["d_star"];
    assert_eq!(s["status"], "too_short", "{s}");
    assert_eq!(s["transport_coefficient"], false);
    assert_eq!(s["plateau_found"], false);
    assert_eq!(
        short["windows"]["windows"].as_array().map(Vec::len),
        Some(1)
    );
    let (v_short, e_short) = (num(s, "value"), num(s, "std_error"));

    let long = run_and_analyse(dir, "long", &scene(1372, 0.3, 660.0, "long"));
    let d = &long["d_star"];
    eprintln!(
        "dense: short window {v_short:.4} +- {e_short:.4}; long run {} {:.4} +- {:.4}: {}",
        d["status"],
        num(d, "value"),
        num(d, "std_error"),
        d["reason"]
    );
    assert_eq!(d["transport_coefficient"], true, "{d}");
    // Past the box's cut-off: its plateau, never an extrapolation of the infinite fluid's tail.
    assert_eq!(d["status"], "plateau", "{d}");
    let (v, e) = (num(d, "value"), num(d, "std_error"));
    let z = (v - v_short) / (e * e + e_short * e_short).sqrt();
    assert!(
        z > 4.0,
        "long-run D* {v} +- {e} vs short {v_short} +- {e_short}: {z:.1} se"
    );
    let w = long["windows"]["windows"].as_array().expect("windows");
    assert!(w.len() >= 4, "{w:?}");
    let (first, last) = (&w[0], &w[w.len() - 1]);
    let rise = num(last, "value") - num(first, "value");
    let se = (num(first, "std_error").powi(2) + num(last, "std_error").powi(2)).sqrt();
    assert!(rise > 4.0 * se, "windows rise by {rise} +- {se}");
    // Not a plateau from the first window: the rise is seen.
    assert!(
        !(d["status"] == "plateau" && long["windows"]["first_window"] == 0),
        "{}",
        long["windows"]
    );
}

#[test]
fn dilute_elastic_spheres_have_a_plateau_at_the_converged_theory() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let g = run_and_analyse(tmp.path(), "dilute", &scene(500, 0.01, 80.0, "dilute"));
    let d = &g["d_star"];
    let w = &g["windows"];
    eprintln!(
        "dilute: {} {:.4} +- {:.4}; windows {}",
        d["status"],
        num(d, "value"),
        num(d, "std_error"),
        w["windows"]
    );
    assert_eq!(w["windows"].as_array().map(Vec::len), Some(3), "{w}");
    assert_eq!(d["status"], "plateau", "{d}");
    assert_eq!(w["first_window"], 0, "{w}");
    let c0 = &w["candidates"][0];
    assert!(
        num(c0, "constant_p_value") >= 0.05 && num(c0, "trend_p_value") >= 0.05,
        "{c0}"
    );
    let theory = haff_theory::CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES;
    let (v, e) = (num(d, "value"), num(d, "std_error"));
    assert!(
        (v - theory).abs() < 4.0 * e + 0.01 * theory,
        "dilute D* {v} +- {e} against the converged {theory}"
    );
}
