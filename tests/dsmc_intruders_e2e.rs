//! Intruders in the DSMC gas engine (`bath = "hcs"` with `[dsmc.intruder]`), driving the `haff`
//! and `haff-analyze` binaries as a user would:
//!
//! - the tracer limit: the file names the coupling and holds `T0/T_gas` per sample; the summary
//!   and haff-analyze compare D0* and T0/T with the converged theory with the gas's Sonine HCS
//!   (`sonine_hcs`) within 4 standard errors plus the theory's spread and its gas-shape
//!   allowance (the precise checks are `crates/dsmc/tests/hcs_gas_intruders.rs`);
//! - a binary mixture: no D0 theory is claimed (said), the Maxwellian mixture T0/T is given;
//! - MD = DSMC in the dilute limit: the same mixture (a fifth of heavy, large spheres) in MD at
//!   `phi = 0.002` and in the gas engine reach the same `T0/T_gas` within 4 combined standard
//!   errors plus what the finite density may shift it by (contact values within 1 % of 1 at
//!   this packing fraction: at most 1 % of the ratio).

mod common;

use common::{h5_files, run_ok};
use haff_io::h5md::H5mdReader;

fn analyze(out: &std::path::Path) -> serde_json::Value {
    let a = std::process::Command::new(common::analyze_bin())
        .arg(out)
        .args(["--format", "json"])
        .output()
        .expect("run haff-analyze");
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    serde_json::from_slice(&a.stdout).expect("json")
}

fn summary(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
        .expect("json")
}

#[test]
fn tracer_intruders_in_the_gas_report_d0_star_against_the_hcs_theory() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let scene = r#"
format_version = 2
kind = "dsmc"
seed = 41
[dsmc]
dim = 3
method = "msd"
alpha = 0.8
bath = "hcs"
n_particles = 20000
replicas = 10
run = { tau = 60 }
fit_from_tau = 15
[dsmc.intruder]
mass_ratio = 4
size_ratio = 2
alpha0 = 0.6
count = 60000
"#;
    std::fs::write(dir.join("tracer.toml"), scene).expect("write config");
    let stdout = run_ok(dir, &["run", "tracer.toml", "--out", "out"]);
    assert!(stdout.contains("converged (sonine_hcs"), "{stdout}");
    let files = h5_files(&dir.join("out"));
    let r = H5mdReader::open(&files[0]).expect("open");
    assert_eq!(
        r.parameter_str("intruder_coupling").expect("coupling"),
        "tracer"
    );
    assert_eq!(r.parameter_i64("intruder_count").expect("count"), 60000);
    assert!(r.observable("species_temperature_ratio/all").is_ok());
    let s = summary(&dir.join("out"));
    let i = &s["results"][0]["intruder"];
    assert_eq!(i["coupling"], "tracer");
    let theory = |name: &str| i["converged"][name].as_f64().expect("converged");
    let (d0, se) = (
        i["d0_star"].as_f64().expect("d0"),
        i["d0_star_std_error"].as_f64().expect("se"),
    );
    // The gas-shape allowance: first-Sonine gas against Sonine HCS gas.
    let intruder = haff_theory::Intruder::new(4.0, 2.0, 0.8, 0.6).unwrap();
    let first = haff_theory::intruder::converged(
        &intruder,
        haff_theory::Dim::Three,
        haff_theory::intruder::GasModel::FirstSonine,
        10,
        10,
        None,
    )
    .unwrap();
    let allowance = theory("spread_last_terms") + (theory("d0_star") - first.d0_star).abs();
    assert!(
        (d0 - theory("d0_star")).abs() <= 4.0 * se + allowance,
        "D0* {d0} +- {se} vs {}",
        theory("d0_star")
    );
    let (t0, t0_se) = (
        i["temperature_ratio"].as_f64().expect("T0/T"),
        i["temperature_ratio_std_error"].as_f64().expect("se"),
    );
    let t_allowance = (theory("temperature_ratio") - first.temperature_ratio).abs();
    assert!(
        (t0 - theory("temperature_ratio")).abs() <= 4.0 * t0_se + t_allowance,
        "T0/T {t0} +- {t0_se} vs {}",
        theory("temperature_ratio")
    );
    let report = analyze(&dir.join("out"));
    let g = &report["groups"][0];
    assert_eq!(g["theory"].as_array().map(|t| t.len()), Some(0));
    let i = &g["intruder"];
    assert_eq!(i["converged"]["gas"], "sonine_hcs");
    let d0 = i["d0_star"]["value"].as_f64().expect("analysed D0*");
    let se = i["d0_star"]["std_error"].as_f64().expect("its error");
    assert!(
        (d0 - theory("d0_star")).abs() <= 4.0 * se + allowance,
        "analysed D0* {d0} +- {se}"
    );
    // And against the theory with the gas's measured a2, a3 (no gas-shape allowance needed:
    // the shape is the run's own; the spread of the last terms is the theory's band).
    let m = &i["converged_measured_gas"];
    assert_eq!(m["gas"], "measured_sonine_hcs");
    let measured = m["d0_star"].as_f64().expect("measured-gas theory");
    let spread = m["spread_last_terms"].as_f64().expect("spread");
    assert!(
        (d0 - measured).abs() <= 4.0 * se + spread,
        "analysed D0* {d0} +- {se} vs {measured} (measured gas)"
    );
}

/// The MD and DSMC mixture of the module docs; returns `(T0/T_gas, standard error)`.
fn md_mixture(dir: &std::path::Path) -> (f64, f64) {
    let scene = r#"
format_version = 2
kind = "md"
seed = 43
[md]
dim = 3
n_particles = 2000
packing_fraction = 0.002
alpha = [0.8]
trajectories = 16
equilibration_collisions_per_particle = 10
run = { collisions_per_particle = 40 }
sampling = { every_collisions_per_particle = 0.5 }
[[md.species]]
name = "gas"
count = 1600
[[md.species]]
name = "intruder"
count = 400
mass = 4
diameter = 2
"#;
    std::fs::write(dir.join("md.toml"), scene).expect("write scene");
    run_ok(dir, &["run", "md.toml", "--out", "md"]);
    let s = summary(&dir.join("md"));
    let alpha = &s["alphas"][0];
    assert_eq!(alpha["left_hcs"], false, "the gas left the HCS: {alpha}");
    let sp = &alpha["species"][1];
    (
        sp["temperature_ratio_to_gas"].as_f64().expect("ratio"),
        sp["stderr_temperature_ratio_to_gas"].as_f64().expect("se"),
    )
}

#[test]
fn md_and_the_gas_engine_agree_on_a_dilute_mixture() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let (md, md_se) = md_mixture(dir);
    let scene = r#"
format_version = 2
kind = "dsmc"
seed = 43
[dsmc]
dim = 3
method = "msd"
alpha = 0.8
bath = "hcs"
n_particles = 100000
replicas = 20
run = { tau = 20 }
fit_from_tau = 10
[dsmc.intruder]
mass_ratio = 4
size_ratio = 2
fraction = 0.2
"#;
    std::fs::write(dir.join("dsmc.toml"), scene).expect("write config");
    let stdout = run_ok(dir, &["run", "dsmc.toml", "--out", "dsmc"]);
    assert!(
        stdout.contains("no D0 theory at finite fraction"),
        "{stdout}"
    );
    let files = h5_files(&dir.join("dsmc"));
    let r = H5mdReader::open(&files[0]).expect("open");
    assert_eq!(
        r.parameter_str("intruder_coupling").expect("coupling"),
        "mixture"
    );
    // T0/T_gas per replica over the same half of the run as MD's (tau 10-20).
    let tau = r.observable("tau").expect("tau").value;
    let rep = r
        .observable("species_temperature_ratio/replicas")
        .expect("per replica");
    let width = rep.width;
    let mut means = vec![0.0; width];
    let mut counted = 0.0;
    for (k, t) in tau.iter().enumerate() {
        if *t >= 10.0 {
            for (m, v) in means.iter_mut().zip(&rep.value[k * width..(k + 1) * width]) {
                *m += v;
            }
            counted += 1.0;
        }
    }
    means.iter_mut().for_each(|m| *m /= counted);
    let n = width as f64;
    let dsmc = means.iter().sum::<f64>() / n;
    let dsmc_se = (means.iter().map(|m| (m - dsmc).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    let combined = (md_se * md_se + dsmc_se * dsmc_se).sqrt();
    eprintln!("T0/T_gas: MD {md} +- {md_se}, DSMC {dsmc} +- {dsmc_se}");
    assert!(combined < 0.01, "too few samples to test: {combined}");
    assert!(
        (md - dsmc).abs() <= 4.0 * combined + 0.01 * dsmc,
        "MD {md} +- {md_se} vs DSMC {dsmc} +- {dsmc_se}"
    );
    // Not equipartition, and not the tracer limit: the test tells the mixture apart.
    let s = summary(&dir.join("dsmc"));
    let maxwellian = s["results"][0]["intruder"]["temperature_ratio_maxwellian"]
        .as_f64()
        .expect("Maxwellian mixture T0/T");
    assert!((maxwellian - 1.0).abs() > 4.0 * combined + 0.01);
}

/// Green–Kubo for intruders in the prescribed bath (`[output.vacf]` with `[dsmc.intruder]`):
/// `haff-analyze` gives `D0*` from the integral of the intruders' velocity autocorrelation,
/// within 4 standard errors plus the integral's quadrature and truncation estimates of the
/// converged theory of the run's equation. The window, 20 in tau, is 16 relaxation times of
/// the intruder's velocity (`1/(2 (nu_D - zeta/2)) = 1.27`, `haff theory --intruder`).
#[test]
fn green_kubo_gives_the_intruders_d0_star() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let scene = r#"
format_version = 2
kind = "dsmc"
seed = 31
[dsmc]
dim = 3
method = "msd"
alpha = 0.9
bath = "maxwellian"
n_particles = 100000
replicas = 20
run = { tau = 50 }
sampling = { every_tau = 0.05 }
fit_from_tau = 10
[dsmc.intruder]
mass_ratio = 4
size_ratio = 2
alpha0 = 0.8
[output.vacf]
window_tau = 20
origins_every_tau = 0.5
"#;
    std::fs::write(dir.join("gk.toml"), scene).expect("write config");
    run_ok(dir, &["run", "gk.toml", "--out", "out"]);
    let report = analyze(&dir.join("out"));
    let g = &report["groups"][0];
    let i = &g["intruder"];
    let gk = &i["d0_star_green_kubo"];
    let (d0, se) = (
        gk["value"].as_f64().expect("GK D0*"),
        gk["std_error"].as_f64().expect("its error"),
    );
    let theory = i["converged"]["d0_star"].as_f64().expect("converged");
    let to_star = d0 / g["green_kubo"]["d_star"].as_f64().expect("GK D*");
    let numerical = (g["green_kubo"]["discretisation"].as_f64().unwrap_or(0.0)
        + g["green_kubo"]["truncation"].as_f64().map_or(0.0, f64::abs))
        * to_star;
    eprintln!("Green-Kubo D0* = {d0} +- {se} against {theory} (numerical {numerical:.1e})");
    assert!(se / d0 < 0.004, "the run must resolve 1 %: {se}");
    assert!(
        (d0 - theory).abs() <= 4.0 * se + numerical,
        "Green-Kubo D0* {d0} +- {se} vs {theory}"
    );
}
