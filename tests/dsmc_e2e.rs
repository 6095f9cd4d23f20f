//! End-to-end tests of `haff run` on DSMC scenes, driving the `haff` binary:
//!
//! - the same seed gives byte-identical HDF5 files on 1 and 2 threads (MSD and sine methods);
//! - the files hold the documented observables and parameters, and `summary.json` the fitted
//!   D* with its error, the three theory forms, the clipped mass and the run times;
//! - the clipped mass is reported at alpha = 0.9;
//! - a run to a bath temperature below 1e-330 keeps every output finite (exact `ln T`);
//! - runs beyond the engine's lowest temperature or the sample bound are refused before any
//!   file is written, naming the key;
//! - one replica gives no standard error ("n/a", a note in the files), never NaN;
//! - `[dsmc.intruder]`: D0* and T0/T against the converged theory, in the summary and in
//!   haff-analyze.

mod common;

use common::{h5_files, run_ok};
use haff_io::h5md::H5mdReader;

const MSD: &str = r#"
format_version = 2
kind = "dsmc"
seed = 11
[dsmc]
dim = 3
method = "msd"
alpha = [0.9, 1.0]
n_particles = 6000
replicas = 4
run = { tau = 6 }
sampling = { every_tau = 0.25 }
fit_from_tau = 2
"#;

const SINE: &str = r#"
format_version = 2
kind = "dsmc"
seed = 12
[dsmc]
dim = 2
method = "sine"
alpha = 0.8
n_particles = 8000
replicas = 2
bath = "maxwellian"
run = { tau = 6 }
sampling = { every_tau = 0.5 }
fit_from_tau = 1
sine = { length_mfp = 20, layers = 10, amplitude = 0.5 }
"#;

#[test]
fn same_seed_gives_identical_files_on_one_and_two_threads() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    // The paper's time-stepped scheme too; its file names the scheme and the step.
    let fixed_step = MSD.replace(
        "fit_from_tau = 2",
        "fit_from_tau = 2\nscheme = \"fixed_step\"\ntime_step = 0.1",
    );
    for (name, text) in [("msd", MSD), ("sine", SINE), ("fixed_step", &fixed_step)] {
        let cfg = format!("{name}.toml");
        std::fs::write(dir.join(&cfg), text).expect("write config");
        let (a, b) = (format!("{name}_1"), format!("{name}_2"));
        run_ok(dir, &["run", &cfg, "--threads", "1", "--out", &a]);
        run_ok(dir, &["run", &cfg, "--threads", "2", "--out", &b]);
        let (fa, fb) = (h5_files(&dir.join(&a)), h5_files(&dir.join(&b)));
        assert!(!fa.is_empty());
        assert_eq!(
            fa.iter().map(|p| p.file_name()).collect::<Vec<_>>(),
            fb.iter().map(|p| p.file_name()).collect::<Vec<_>>()
        );
        for (x, y) in fa.iter().zip(&fb) {
            let (bx, by) = (
                std::fs::read(x).expect("read"),
                std::fs::read(y).expect("read"),
            );
            assert!(bx == by, "{} and {} differ", x.display(), y.display());
        }
    }
    let r = H5mdReader::open(&h5_files(&dir.join("fixed_step_1"))[0]).expect("open");
    assert_eq!(r.parameter_str("scheme").expect("scheme"), "fixed_step");
    assert_eq!(r.parameter_f64("time_step").expect("time_step"), 0.1);
}

#[test]
fn files_and_summary_hold_the_documented_numbers() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    std::fs::write(dir.join("msd.toml"), MSD).expect("write config");
    let stdout = run_ok(dir, &["run", "msd.toml", "--out", "out"]);
    assert!(stdout.contains("alpha 0.9000: D* = "), "{stdout}");
    assert!(stdout.contains("first_sonine") && stdout.contains("standard errors"));
    assert!(stdout.contains("clipped mass") && stdout.contains("CPU"));

    let out = dir.join("out");
    let files = h5_files(&out);
    assert_eq!(files.len(), 2);
    assert!(files[0].ends_with("alpha_0.9000.h5"));
    let r = H5mdReader::open(&files[0]).expect("open");
    // Every haff file records how its run ended; a DSMC run that was not refused completed.
    assert_eq!(r.parameter_str("outcome").expect("outcome"), "completed");
    let names = r.observable_names().expect("names");
    for name in [
        "msd/all",
        "msd/replicas",
        "tau",
        "temperature",
        "temperature_bath",
        "tagged_collisions_per_particle",
    ] {
        assert!(names.iter().any(|n| n == name), "{name} missing: {names:?}");
    }
    let msd = r.observable("msd/replicas").expect("msd");
    assert_eq!(msd.width, 4);
    let tau = r.observable("tau").expect("tau");
    // step = sample index, time = real time; every_tau 0.25 to tau 6: 25 samples.
    assert_eq!(tau.step, (0..25).collect::<Vec<i64>>());
    assert!((tau.value[24] - 6.0).abs() < 1e-9);
    assert!(tau.time[24] > tau.time[0]);
    assert_eq!(r.parameter_f64("alpha").expect("alpha"), 0.9);
    assert_eq!(r.parameter_i64("replicas").expect("replicas"), 4);
    let clipped = r.parameter_f64("clipped_mass").expect("clipped");
    assert!(clipped > 0.0 && clipped < 1e-5, "{clipped}");
    assert_eq!(r.parameter_str("method").expect("method"), "msd");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("json");
    let results = summary["results"].as_array().expect("results");
    assert_eq!(results.len(), 2);
    let first = &results[0];
    assert_eq!(first["alpha"], 0.9);
    assert_eq!(first["clipped_mass"].as_f64(), Some(clipped));
    let d = first["d_star"].as_f64().expect("d_star");
    let e = first["d_star_std_error"].as_f64().expect("error");
    assert_eq!(r.parameter_f64("d_star").expect("d_star"), d);
    // Within the 6% by which DSMC may differ from the first-Sonine theory (the issue's band,
    // see crates/dsmc/tests/physics.rs) plus three of this small run's standard errors.
    let theory = haff_theory::d_star_first_sonine(0.9, haff_theory::Dim::Three);
    assert!(e > 0.0 && e < 0.05, "standard error {e}");
    assert!(
        (d - theory).abs() < 0.06 * theory + 3.0 * e,
        "{d} +- {e} vs {theory}"
    );
    for form in ["first_sonine", "gaussian_bath", "elastic_form"] {
        assert!(first["theory"][form].as_f64().is_some(), "{form}");
    }
    assert!(first["wall_seconds"].as_f64().is_some());
    assert_eq!(results[1]["clipped_mass"].as_f64(), Some(0.0));
}

/// A run whose bath cools below 1e-330 (alpha = 0.01, tau = 1100: T = e^-760): the files hold
/// the exact logarithms `ln_temperature_bath = -2 zeta* tau` (E 36) and `ln_temperature` beside
/// the plain temperatures, which underflow to 0 there (documented); the tagged temperature
/// follows the bath's (their log difference stays within 0.1, i.e. the ratio within ~10%,
/// however far the bath has cooled; the precise check is in crates/dsmc/tests); summary.json
/// and the printed summary hold no NaN. Regression: squared speeds underflowed, the particles
/// stopped colliding and D* came out ~100 times too large, with no ln T in the files.
#[test]
fn a_run_below_1e_330_keeps_every_output_finite() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let config = r#"
format_version = 2
kind = "dsmc"
seed = 21
[dsmc]
dim = 3
method = "msd"
alpha = 0.01
n_particles = 3000
replicas = 4
run = { tau = 1100 }
sampling = { every_tau = 20 }
fit_from_tau = 600
"#;
    std::fs::write(dir.join("long.toml"), config).expect("write config");
    let stdout = run_ok(dir, &["run", "long.toml", "--out", "out"]);
    assert!(
        !stdout.contains("NaN") && !stdout.contains("inf"),
        "{stdout}"
    );
    let files = h5_files(&dir.join("out"));
    let r = H5mdReader::open(&files[0]).expect("open");
    let tau = r.observable("tau").expect("tau").value;
    let ln_bath = r
        .observable("ln_temperature_bath")
        .expect("ln T bath")
        .value;
    let ln_tagged = r.observable("ln_temperature").expect("ln T").value;
    let bath = r.observable("temperature_bath").expect("T bath").value;
    let zeta = haff_theory::zeta_star(0.01, haff_theory::Dim::Three);
    for i in 0..tau.len() {
        let exact = -2.0 * zeta * tau[i];
        assert!(
            (ln_bath[i] - exact).abs() <= 1e-12 * exact.abs().max(1.0),
            "{} vs {exact}",
            ln_bath[i]
        );
        assert!(ln_tagged[i].is_finite() && (ln_tagged[i] - ln_bath[i]).abs() < 0.1);
    }
    assert!(*ln_bath.last().expect("samples") < -330.0 * std::f64::consts::LN_10);
    assert_eq!(*bath.last().expect("samples"), 0.0);
    let text = std::fs::read_to_string(dir.join("out/summary.json")).expect("summary");
    let summary: serde_json::Value = serde_json::from_str(&text).expect("json");
    let result = &summary["results"][0];
    let d = result["d_star"].as_f64().expect("d_star");
    assert!(d > 2.0 && d < 6.0, "D* = {d}: the particles kept colliding");
    assert!(result["final_temperature_ratio"].as_f64().is_some());
    assert!(result["final_ln_temperature_bath"].as_f64().expect("ln T") < -759.0);
}

/// A run that would cool the bath below the engine's lowest temperature, and a sampling grid
/// beyond the sample bound, are refused before anything is written, with errors naming the key;
/// nothing panics. A scene whose second alpha cannot run writes nothing for the first either.
/// Regression: `every_tau = 1e-300` panicked with "capacity overflow"; a too-long run ran and
/// produced nonsense.
#[test]
fn impossible_runs_are_refused_before_any_output() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let base = |alpha: &str, run: &str, sampling: &str| {
        format!(
            "format_version = 2\nkind = \"dsmc\"\n[dsmc]\ndim = 3\nmethod = \"msd\"\n\
             alpha = {alpha}\nn_particles = 100\nreplicas = 2\nrun = {run}\n\
             sampling = {sampling}\nfit_from_tau = 1\n"
        )
    };
    for (name, text, expected) in [
        (
            "cold",
            base("[0.5, 0.01]", "{ tau = 2000 }", "{ every_tau = 100 }"),
            "dsmc.run.tau = 2000",
        ),
        (
            "fine",
            base("0.5", "{ tau = 5 }", "{ every_tau = 1e-300 }"),
            "dsmc.sampling.every_tau = 1e-300",
        ),
    ] {
        let cfg = format!("{name}.toml");
        std::fs::write(dir.join(&cfg), text).expect("write config");
        let out = common::haff(dir, &["run", &cfg, "--out", name]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: must fail");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        let out_dir = dir.join(name);
        if out_dir.exists() {
            assert!(h5_files(&out_dir).is_empty(), "{name}: files were written");
            assert!(!out_dir.join("summary.json").exists());
        }
    }
}

/// One replica: D* has no standard error. The printed summary says "n/a", summary.json leaves
/// the error out with a `*_unavailable` note, the file has no `d_star_std_error` attribute but
/// a `d_star_std_error_unavailable` note; no NaN anywhere. Regression: it printed `+- NaN` and
/// wrote a NaN attribute.
#[test]
fn one_replica_reports_no_standard_error_instead_of_nan() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let config = r#"
format_version = 2
kind = "dsmc"
seed = 3
[dsmc]
dim = 2
method = "msd"
alpha = 0.5
n_particles = 500
replicas = 1
run = { tau = 4 }
sampling = { every_tau = 0.5 }
fit_from_tau = 1
"#;
    std::fs::write(dir.join("one.toml"), config).expect("write config");
    let stdout = run_ok(dir, &["run", "one.toml", "--out", "out"]);
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(stdout.contains("n/a"), "{stdout}");
    let text = std::fs::read_to_string(dir.join("out/summary.json")).expect("summary");
    assert!(!text.contains("NaN"), "{text}");
    let summary: serde_json::Value = serde_json::from_str(&text).expect("json");
    let result = &summary["results"][0];
    // Every number of the result exists; what does not is left out with a note.
    let result_text = result.to_string();
    assert!(!result_text.contains("null"), "{result_text}");
    assert!(result["d_star"].as_f64().is_some());
    assert!(result.get("d_star_std_error").is_none());
    assert!(result["d_star_std_error_unavailable"]
        .as_str()
        .is_some_and(|s| s.contains("one replica")));
    assert!(result["deviation_from_first_sonine_std_errors_unavailable"].is_string());
    let r = H5mdReader::open(&h5_files(&dir.join("out"))[0]).expect("open");
    assert!(r.parameter_f64("d_star").expect("d_star").is_finite());
    assert!(r.parameter_f64("d_star_std_error").is_err());
    assert!(r
        .parameter_str("d_star_std_error_unavailable")
        .expect("note")
        .contains("one replica"));
}

/// `bath = "hcs"` (the gas engine), MSD and sine, as small runs.
const HCS_MSD: &str = r#"
format_version = 2
kind = "dsmc"
seed = 13
[dsmc]
dim = 3
method = "msd"
bath = "hcs"
alpha = [0.0, 0.8]
n_particles = 8000
replicas = 4
run = { tau = 6 }
sampling = { every_tau = 0.25 }
fit_from_tau = 2
[output.speed_histogram]
"#;

const HCS_SINE: &str = r#"
format_version = 2
kind = "dsmc"
seed = 14
[dsmc]
dim = 2
method = "sine"
bath = "hcs"
alpha = 0.8
n_particles = 8000
replicas = 2
run = { tau = 6 }
sampling = { every_tau = 0.5 }
fit_from_tau = 1
sine = { length_mfp = 20, layers = 10, amplitude = 0.5 }
"#;

/// The gas engine keeps the guarantee of the prescribed-bath runs: the same config and seed
/// give the same bytes on 1 and 2 threads (each replica gas has its own stream and the sums
/// are combined in replica order).
#[test]
fn hcs_bath_gives_identical_files_on_one_and_two_threads() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    for (name, text) in [("msd", HCS_MSD), ("sine", HCS_SINE)] {
        let cfg = format!("{name}.toml");
        std::fs::write(dir.join(&cfg), text).expect("write config");
        let (a, b) = (format!("{name}_1"), format!("{name}_2"));
        run_ok(dir, &["run", &cfg, "--threads", "1", "--out", &a]);
        run_ok(dir, &["run", &cfg, "--threads", "2", "--out", &b]);
        let (fa, fb) = (h5_files(&dir.join(&a)), h5_files(&dir.join(&b)));
        assert!(!fa.is_empty());
        assert_eq!(fa.len(), fb.len());
        for (x, y) in fa.iter().zip(&fb) {
            let (bx, by) = (
                std::fs::read(x).expect("read"),
                std::fs::read(y).expect("read"),
            );
            assert!(bx == by, "{} and {} differ", x.display(), y.display());
        }
    }
}

/// The gas run's file has the prescribed-bath layout (so `haff-analyze` reads it unchanged:
/// checked by loading it with `haff_analysis`) plus the gas's own observables, and its
/// summary the time averages of a2, a3 and zeta* with their errors. Collisions per particle
/// are 2 x binary collisions / N (E 36); with the measured shape they are 2 tau x the
/// collision rate of that shape within 5 % in this small run (the rate factor is 1 - a2/16
/// + ..., a2 <= 0.2: the check is of the counting, a factor 2 would fail it).
#[test]
fn hcs_bath_files_and_summary_hold_the_documented_numbers() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    std::fs::write(dir.join("hcs.toml"), HCS_MSD).expect("write config");
    let stdout = run_ok(dir, &["run", "hcs.toml", "--out", "out"]);
    assert!(stdout.contains("gas (bath = hcs): a2 = "), "{stdout}");
    let out = dir.join("out");
    let files = h5_files(&out);
    assert_eq!(files.len(), 2);
    let r = H5mdReader::open(&files[1]).expect("open");
    assert_eq!(r.parameter_str("bath").expect("bath"), "hcs");
    assert_eq!(r.parameter_str("scheme").expect("scheme"), "exact");
    let names = r.observable_names().expect("names");
    for name in [
        "msd/all",
        "msd/replicas",
        "tau",
        "temperature",
        "ln_temperature",
        "tagged_collisions_per_particle",
        "a2/all",
        "a2/replicas",
        "a3/all",
        "a3/replicas",
        "cooling_rate/all",
        "cooling_rate/replicas",
        "gas/ln_temperature",
        "gas/time",
        "center_of_mass_speed",
    ] {
        assert!(names.iter().any(|n| n == name), "{name} missing: {names:?}");
    }
    // The histogram is in its own root group, not among the observables (MDAnalysis reads
    // every observable at every frame: haff_io::h5md "Other tools").
    assert!(
        !names.iter().any(|n| n.starts_with("speed_histogram")),
        "{names:?}"
    );
    assert_eq!(
        r.series_names("speed_histogram").expect("histogram names"),
        ["counts", "edges", "overflow", "power_sums"]
    );
    assert_eq!(r.observable("a2/replicas").expect("a2").width, 4);
    let counts = r.series("speed_histogram", "counts").expect("counts");
    // One histogram of 240 bins per gas (4 replicas).
    assert_eq!(counts.width, 4 * 240);
    // Every particle of every sample with tau >= 2 (17 of the 25 samples) is in the histogram.
    let total: f64 = counts.row(0).iter().sum::<f64>()
        + r.series("speed_histogram", "overflow")
            .expect("overflow")
            .row(0)
            .iter()
            .sum::<f64>();
    assert_eq!(total, 17.0 * 8000.0);
    // Temperature: the gas cools, ln T falls at 2 zeta* per unit tau (E 36).
    let ln_t = r.observable("ln_temperature").expect("ln T");
    let zeta = r.parameter_f64("cooling_rate").expect("zeta");
    assert!(zeta > 0.0 && ln_t.value[24] < -1.0);

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["bath"], "hcs");
    for result in summary["results"].as_array().expect("results") {
        for key in [
            "d_star",
            "d_star_std_error",
            "a2",
            "a2_std_error",
            "a3",
            "a3_std_error",
            "cooling_rate",
            "cooling_rate_std_error",
            "candidates_per_collision",
            "cpu_seconds",
        ] {
            assert!(result[key].as_f64().is_some(), "{key} in {result}");
        }
        let n = result["tagged_collisions_per_particle"]
            .as_f64()
            .expect("n");
        let expected = result["expected_tagged_collisions_per_particle"]
            .as_f64()
            .expect("expected");
        // Band: 4 standard errors of the mean count over the particles, plus the collision-rate
        // formula's omitted a3^2 term (about 0.0065 a3^2 relative, below 2e-4 for |a3| < 0.17).
        let se = result["final_tagged_collisions_std_error"]
            .as_f64()
            .expect("standard error of the count");
        let band = 4.0 * se + 2e-4 * expected;
        assert!(
            (n - expected).abs() < band,
            "{n} vs {expected} (band {band})"
        );
    }
    let inputs = haff_analysis::input::load(&files).expect("haff-analyze reads the gas files");
    let haff_analysis::input::Inputs::Dsmc(runs) = inputs else {
        panic!("DSMC inputs")
    };
    assert_eq!(runs.len(), 2);
    for run in &runs {
        let shape = run
            .gas_shape
            .as_ref()
            .expect("the gas's a2, a3, zeta* are read");
        assert_eq!(shape.a2.len(), 25);
        assert_eq!(shape.a2[0].len(), 4);
    }
}

/// The bad configs of the gas engine are refused before any file is written, naming the key.
#[test]
fn hcs_bath_refuses_the_refreshed_and_fixed_step_schemes_and_one_particle_gases() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    for (edit, key) in [
        ("scheme = \"refreshed\"\n", "dsmc.scheme = \"refreshed\""),
        ("scheme = \"fixed_step\"\n", "dsmc.scheme = \"fixed_step\""),
        // The former name of "refreshed", refused under its own name.
        ("scheme = \"stepped\"\n", "dsmc.scheme = \"stepped\""),
        ("replicas = 5000\n", "dsmc.replicas = 5000"),
    ] {
        let text = HCS_MSD.replace("replicas = 4\n", edit);
        std::fs::write(dir.join("bad.toml"), text).expect("write");
        let out = common::haff(dir, &["run", "bad.toml", "--out", "out"]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{err}");
        assert!(!dir.join("out").exists());
    }
}

/// `[dsmc.intruder]` as a user runs it: the file names the intruder and the reference of D0*,
/// the summary holds D0* and T0/T with their errors against the converged theory of the run's
/// equation (agreeing within 4 standard errors plus the theory's spread: the precise check is
/// `crates/dsmc/tests/intruder.rs`), the collision count matches its Maxwellian estimate within
/// 1 % (an estimate at the Maxwellian T0/T), and haff-analyze reports D0* against the same
/// theory instead of the self-diffusion forms.
#[test]
fn intruder_runs_report_d0_star_against_their_theory() {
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
n_particles = 40000
replicas = 10
run = { tau = 40 }
fit_from_tau = 20
[dsmc.intruder]
mass_ratio = 4
size_ratio = 2
alpha0 = 0.8
"#;
    std::fs::write(dir.join("intruder.toml"), scene).expect("write config");
    let stdout = run_ok(dir, &["run", "intruder.toml", "--out", "out"]);
    assert!(
        stdout.contains("D0* = D0/D0_ref = ")
            && stdout.contains("converged (prescribed_maxwellian"),
        "{stdout}"
    );
    let files = h5_files(&dir.join("out"));
    let r = H5mdReader::open(&files[0]).expect("open");
    assert_eq!(
        r.parameter_f64("intruder_mass_ratio").expect("mass ratio"),
        4.0
    );
    assert_eq!(r.parameter_f64("intruder_alpha0").expect("alpha0"), 0.8);
    let text = std::fs::read_to_string(dir.join("out/summary.json")).expect("summary");
    let summary: serde_json::Value = serde_json::from_str(&text).expect("json");
    let result = &summary["results"][0];
    assert!(
        result.get("theory").is_none(),
        "self-diffusion forms must not be given for an intruder"
    );
    let i = &result["intruder"];
    let d0 = i["d0_star"].as_f64().expect("d0_star");
    let se = i["d0_star_std_error"].as_f64().expect("error");
    let theory = i["converged"]["d0_star"].as_f64().expect("converged");
    let spread = i["converged"]["spread_last_terms"]
        .as_f64()
        .expect("spread");
    assert!(
        (d0 - theory).abs() <= 4.0 * se + spread,
        "D0* {d0} +- {se} vs {theory}"
    );
    let t0 = i["temperature_ratio"].as_f64().expect("T0/T");
    let t0_se = i["temperature_ratio_std_error"].as_f64().expect("error");
    let t0_theory = i["converged"]["temperature_ratio"]
        .as_f64()
        .expect("converged T0/T");
    assert!(
        (t0 - t0_theory).abs() <= 4.0 * t0_se,
        "T0/T {t0} +- {t0_se} vs {t0_theory}"
    );
    let collisions = result["tagged_collisions_per_particle"]
        .as_f64()
        .expect("collisions");
    let expected = result["expected_tagged_collisions_per_particle"]
        .as_f64()
        .expect("expected");
    assert!(
        (collisions / expected - 1.0).abs() < 0.01,
        "{collisions} vs {expected}"
    );
    let a = std::process::Command::new(common::analyze_bin())
        .arg(dir.join("out"))
        .args(["--format", "json"])
        .output()
        .expect("run haff-analyze");
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let report: serde_json::Value = serde_json::from_slice(&a.stdout).expect("json");
    let g = &report["groups"][0];
    assert_eq!(
        g["theory"].as_array().map(|t| t.len()),
        Some(0),
        "no self-diffusion forms"
    );
    let i = &g["intruder"];
    let d0 = i["d0_star"]["value"].as_f64().expect("analysed D0*");
    let se = i["d0_star"]["std_error"].as_f64().expect("its error");
    let theory = i["converged"]["d0_star"].as_f64().expect("converged");
    assert!(
        (d0 - theory).abs() <= 4.0 * se + spread,
        "analysed D0* {d0} +- {se} vs {theory}"
    );
}
