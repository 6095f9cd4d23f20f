//! End to end: `haff run` (small MD and DSMC scenes) -> `haff-analyze --format json` ->
//! `python3 scripts/compare_theory.py`, and the error cases of `haff-analyze`.
//!
//! - MD, hard disks, alpha = 0.8 and 1 (6 trajectories of N = 1000 at phi = 0.001, 25
//!   collisions per particle): the elastic D* (reduced by the Enskog D0_E (E 46)) must have its
//!   3-standard-error interval overlap the band [1.0, 1.1] (first Sonine is 1; the converged
//!   Chapman-Enskog value of dilute disks lies a few per cent above), with a standard error below
//!   0.02 so that the check has teeth; alpha = 0.8 and the Haff fit sane (within 10 % of (E 31)
//!   and 5 % of (E 14)); no homogeneity flag in this dilute small box.
//! - DSMC, hard spheres, MSD (alpha = 0.8, 1) and sine (alpha = 0.8): D* within 6 % of the first
//!   Sonine (E 31).
//! - The comparison script writes every figure it has data for, and the numbers it reports
//!   having plotted are those of the analysis JSON.
//! - One MD trajectory: no NaN in table, JSON or CSV; "n/a" error bars, `null` errors with a
//!   note ("one trajectory").
//! - No NaN or infinity anywhere (`non_finite_fields` empty); the MD groups are in the HCS
//!   (`hcs.left_hcs` false, no warning).
//! - Errors: a non-HDF5 file, a truncated file, a missing dataset, MD and DSMC mixed: non-zero
//!   exit, the file and the dataset (or attribute) named.
//!
//! The `haff` binary is found next to the test executable (target/<profile>/haff, built by
//! `cargo test --workspace`), or at `$HAFF_BIN`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn haff_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("HAFF_BIN") {
        return PathBuf::from(p);
    }
    // target/<profile>/deps/<test> -> target/<profile>/haff
    let exe = std::env::current_exe().expect("the test executable's path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/<profile>")
        .to_path_buf();
    let bin = dir.join(format!("haff{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.is_file(),
        "the haff binary is missing at {}: build it first (`cargo build -p haff-cli` with the same \
         profile, or run `cargo test --workspace`), or set HAFF_BIN",
        bin.display()
    );
    bin
}

fn analyze_bin() -> &'static str {
    env!("CARGO_BIN_EXE_haff-analyze")
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("the command starts")
}

fn ok(cmd: &mut Command, what: &str) -> String {
    let out = run(cmd);
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn haff_run(dir: &Path, name: &str, config: &str) -> PathBuf {
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, config).expect("write the config");
    let out = dir.join(name);
    ok(
        Command::new(haff_bin())
            .arg("run")
            .arg(&cfg)
            .arg("--out")
            .arg(&out),
        &format!("haff run {name}"),
    );
    out
}

const MD: &str = r#"
format_version = 2
kind = "md"
seed = 2024
[md]
dim = 2
n_particles = 1000
packing_fraction = 0.001
alpha = [0.8, 1.0]
trajectories = 6
equilibration_collisions_per_particle = 10
run = { collisions_per_particle = 50 }
sampling = { every_collisions_per_particle = 0.2 }
[md.observables]
temperature = true
collisions = true
msd = "all"
homogeneity = true
coarse_grid = 4
"#;

const DSMC_MSD: &str = r#"
format_version = 2
kind = "dsmc"
seed = 31
[dsmc]
dim = 3
method = "msd"
alpha = [0.8, 1.0]
n_particles = 20000
replicas = 10
run = { tau = 15 }
sampling = { every_tau = 0.1 }
fit_from_tau = 5
"#;

const DSMC_SINE: &str = r#"
format_version = 2
kind = "dsmc"
seed = 32
[dsmc]
dim = 3
method = "sine"
alpha = 0.8
n_particles = 200000
replicas = 10
run = { tau = 30 }
sampling = { every_tau = 0.5 }
fit_from_tau = 5
# 50 mean free paths: with 30 the mode decays into the noise by tau ~ 20 and the fitted D*
# had a 7 % standard error (the 6 % test below then had no power; a new seed failed it).
sine = { length_mfp = 50, layers = 50, amplitude = 0.5 }
"#;

fn analyze_json(inputs: &[&Path], out: &Path) -> Value {
    let mut cmd = Command::new(analyze_bin());
    cmd.args(inputs)
        .args(["--format", "json", "--target-error", "1%", "-o"])
        .arg(out);
    ok(&mut cmd, "haff-analyze --format json");
    serde_json::from_str(&std::fs::read_to_string(out).expect("analysis JSON")).expect("valid JSON")
}

fn f(v: &Value, path: &str) -> f64 {
    let mut x = v;
    for k in path.split('.') {
        x = &x[k];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number: {x}"))
}

fn group<'a>(report: &'a Value, method: &str, alpha: f64) -> &'a Value {
    report["groups"]
        .as_array()
        .expect("groups")
        .iter()
        .find(|g| g["method"] == method && g["alpha"].as_f64() == Some(alpha))
        .unwrap_or_else(|| panic!("no group {method} alpha {alpha}"))
}

fn theory(g: &Value, form: &str) -> f64 {
    g["theory"]
        .as_array()
        .expect("theory")
        .iter()
        .find(|t| t["form"] == form)
        .map(|t| t["value"].as_f64().expect("value"))
        .unwrap_or_else(|| panic!("no theory form {form}"))
}

/// Resolves a dotted field of the analysis JSON; `a[].b` maps over an array.
fn resolve(v: &Value, path: &str) -> Value {
    if let Some((head, tail)) = path.split_once("[].") {
        let arr = resolve(v, head);
        return Value::Array(
            arr.as_array()
                .expect("array field")
                .iter()
                .map(|e| resolve(e, tail))
                .collect(),
        );
    }
    let mut x = v;
    for k in path.split('.') {
        x = &x[k];
    }
    x.clone()
}

fn nums(v: &Value) -> Vec<Option<f64>> {
    match v {
        Value::Array(a) => a.iter().map(|x| x.as_f64()).collect(),
        x => vec![x.as_f64()],
    }
}

fn same_numbers(a: &[Option<f64>], b: &[Option<f64>]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| match (x, y) {
            (Some(x), Some(y)) => (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1e-300),
            (None, None) => true,
            _ => false,
        })
}

/// Checks every analysis-sourced series of plotted.json against the analysis JSONs.
fn check_plotted(plotted: &Value) -> usize {
    let mut checked = 0;
    let mut cache: std::collections::HashMap<String, Value> = Default::default();
    for (name, fig) in plotted["figures"].as_object().expect("figures") {
        for s in fig["series"].as_array().expect("series") {
            if s["source"] != "analysis" {
                continue;
            }
            let json = s["json"].as_str().expect("json path").to_string();
            let report = cache.entry(json.clone()).or_insert_with(|| {
                serde_json::from_str(&std::fs::read_to_string(&json).expect("analysis JSON"))
                    .expect("JSON")
            });
            let groups: Vec<usize> = s["groups"]
                .as_array()
                .expect("groups")
                .iter()
                .map(|g| g.as_u64().expect("index") as usize)
                .collect();
            for (role, field) in s["fields"].as_object().expect("fields") {
                let field = field.as_str().expect("field");
                let expected: Vec<Option<f64>> = if groups.len() == 1 {
                    nums(&resolve(&report["groups"][groups[0]], field))
                } else {
                    groups
                        .iter()
                        .map(|&g| resolve(&report["groups"][g], field).as_f64())
                        .collect()
                };
                // The plotted values: x, y, yerr directly; scalars stored beside them.
                let plotted_values: Vec<Option<f64>> = match role.as_str() {
                    "x" | "y" | "yerr" => {
                        let v = nums(&s[role.as_str()]);
                        // A constant line (plateau, fit ends) repeats a scalar.
                        if expected.len() == 1 && v.len() > 1 && v.iter().all(|x| *x == v[0]) {
                            vec![v[0]]
                        } else if let Some(idx) = s["point_indices"].as_array() {
                            let idx: Vec<usize> =
                                idx.iter().map(|i| i.as_u64().unwrap() as usize).collect();
                            let full = expected.clone();
                            let picked: Vec<Option<f64>> = idx.iter().map(|&i| full[i]).collect();
                            assert!(
                                same_numbers(&v, &picked),
                                "{name}: {}: {role} = {v:?}, JSON {field} = {picked:?}",
                                s["label"]
                            );
                            checked += 1;
                            continue;
                        } else {
                            v
                        }
                    }
                    "x0" => vec![nums(&s["x"])[0]],
                    "x1" => vec![*nums(&s["x"]).last().expect("x")],
                    "amplitude" | "amplitude_error" => {
                        // ln(amplitude) was plotted for the positive amplitudes.
                        let a = nums(&resolve(
                            &report["groups"][groups[0]],
                            "sine.series.amplitude",
                        ));
                        let e = nums(&resolve(
                            &report["groups"][groups[0]],
                            "sine.series.std_error",
                        ));
                        let keep: Vec<usize> = (0..a.len())
                            .filter(|&i| a[i].is_some_and(|v| v > 0.0))
                            .collect();
                        let y: Vec<Option<f64>> = keep.iter().map(|&i| a[i].map(f64::ln)).collect();
                        let ye: Vec<Option<f64>> = keep
                            .iter()
                            .map(|&i| Some(e[i].unwrap() / a[i].unwrap()))
                            .collect();
                        let (want, got) = if role == "amplitude" {
                            (y, nums(&s["y"]))
                        } else {
                            (ye, nums(&s["yerr"]))
                        };
                        assert!(same_numbers(&got, &want), "{name}: {}: {role}", s["label"]);
                        checked += 1;
                        continue;
                    }
                    other => nums(&s[other]),
                };
                assert!(
                    same_numbers(&plotted_values, &expected),
                    "{name}: series {}: plotted {role} = {plotted_values:?} but the JSON's {field} = {expected:?}",
                    s["label"]
                );
                checked += 1;
            }
        }
    }
    checked
}

#[test]
fn runs_analysis_and_figures() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let md = haff_run(dir, "md", MD);
    let msd = haff_run(dir, "dsmc_msd", DSMC_MSD);
    let sine = haff_run(dir, "dsmc_sine", DSMC_SINE);

    // The table output works and names the groups.
    let table = ok(Command::new(analyze_bin()).arg(&md), "haff-analyze (table)");
    assert!(
        table.contains("alpha = 0.8") && table.contains("D* ="),
        "{table}"
    );
    let csv = ok(
        Command::new(analyze_bin())
            .arg(&msd)
            .args(["--format", "csv"]),
        "haff-analyze --format csv",
    );
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(csv.starts_with("kind,method,dim,alpha,members,d_star,d_star_std_error,"));

    // MD.
    let md_json = dir.join("md.json");
    let r = analyze_json(&[&md], &md_json);
    // An existing -o file is kept without --force (refused before the analysis runs, by name),
    // and replaced with it.
    let before = std::fs::read(&md_json).expect("md.json");
    let refused = Command::new(analyze_bin())
        .arg(&md)
        .args(["--format", "json", "-o"])
        .arg(&md_json)
        .output()
        .expect("haff-analyze runs");
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "an existing -o was replaced");
    assert!(stderr.contains("the file exists; give --force"), "{stderr}");
    assert_eq!(std::fs::read(&md_json).expect("md.json"), before);
    ok(
        Command::new(analyze_bin())
            .arg(&md)
            .args(["--format", "json", "--target-error", "1%", "--force", "-o"])
            .arg(&md_json),
        "haff-analyze --force -o",
    );
    assert_eq!(
        std::fs::read(&md_json).expect("md.json"),
        before,
        "same analysis, same bytes"
    );
    assert_eq!(r["schema"], "haff-analyze/2");
    assert_eq!(r["kind"], "md");
    assert_eq!(
        r["non_finite_fields"],
        Value::Array(vec![]),
        "no NaN or infinity"
    );
    let el = group(&r, "md_reduced_slope", 1.0);
    let (d, se) = (f(el, "d_star.value"), f(el, "d_star.std_error"));
    eprintln!("MD elastic: D* = {d:.4} +- {se:.4}");
    assert!(se > 0.0 && se < 0.02, "MD elastic standard error {se}");
    assert!(
        d - 3.0 * se <= 1.1 && d + 3.0 * se >= 1.0,
        "MD elastic D* = {d} +- {se} misses [1.0, 1.1]"
    );
    for key in [
        "d_star.window.tau_start",
        "d_star.window.tau_end",
        "d_star.window.t_nu0_start",
        "d_star.window.t_nu0_end",
    ] {
        assert!(f(el, key).is_finite(), "{key}");
    }
    assert_eq!(el["members"], 6);
    // Every closed form of `DStarForm::ALL` (first, second, modified Sonine, Gaussian bath,
    // elastic form).
    assert_eq!(
        el["theory"].as_array().map(|a| a.len()),
        Some(haff_theory::DStarForm::ALL.len())
    );
    assert!(el["slope"]["plateau"]["p_value"].is_number());
    assert!(el["curve"]["t_nu0"]
        .as_array()
        .is_some_and(|a| a.len() > 10));
    let g8 = group(&r, "md_reduced_slope", 0.8);
    let (d8, se8) = (f(g8, "d_star.value"), f(g8, "d_star.std_error"));
    let th8 = theory(g8, "first_sonine");
    eprintln!("MD alpha 0.8: D* = {d8:.4} +- {se8:.4} (E 31: {th8:.4})");
    assert!(
        (d8 / th8 - 1.0).abs() < 0.1,
        "MD alpha 0.8: {d8} against {th8}"
    );
    let z = f(g8, "haff.zeta_star");
    let zt = f(g8, "haff.zeta_star_theory");
    eprintln!(
        "MD alpha 0.8: zeta* = {z:.5} +- {:.5} (E 14: {zt:.5})",
        f(g8, "haff.zeta_star_std_error")
    );
    assert!((z / zt - 1.0).abs() < 0.05, "zeta* {z} against {zt}");
    assert!(g8["haff"]["max_deviation_from_theory"].is_number());
    for g in [el, g8] {
        assert_eq!(
            g["homogeneity"]["clustering"], false,
            "{}",
            g["homogeneity"]
        );
        // Still in the HCS: the verdict of the same rules as haff run's warning.
        assert_eq!(g["hcs"]["left_hcs"], false, "{}", g["hcs"]);
        assert_eq!(g["hcs"]["haff_departure"], false, "{}", g["hcs"]);
        assert_eq!(g["hcs"]["warnings"], Value::Array(vec![]));
        assert_eq!(g["haff"]["fitted_members"], 6);
        assert_eq!(g["homogeneity"]["vortices"], false);
        assert_eq!(g["d_star"]["cut_to_homogeneous"], false);
        assert_eq!(g["cost"]["unit"], "cpu_seconds");
        assert!(g["cost"]["law"]["exponent"].is_number());
        assert!(f(g, "cost.target.cost") > 0.0);
    }

    // One trajectory: no error bars ("n/a"), no NaN, and the missing errors flagged.
    let one = haff_run(
        dir,
        "md_one",
        &MD.replace("trajectories = 6", "trajectories = 1"),
    );
    let table = ok(
        Command::new(analyze_bin()).arg(&one),
        "haff-analyze, one trajectory",
    );
    eprintln!("{table}");
    assert!(
        !table.contains("NaN") && table.contains("+- n/a"),
        "{table}"
    );
    let r1 = analyze_json(&[&one], &dir.join("md_one.json"));
    assert_eq!(r1["non_finite_fields"], Value::Array(vec![]));
    for g in r1["groups"].as_array().expect("groups") {
        assert_eq!(g["members"], 1);
        assert_eq!(g["haff"]["zeta_star_std_error"], Value::Null);
        assert_eq!(g["haff"]["departs"], Value::Null);
        assert!(g["notes"]
            .as_array()
            .expect("notes")
            .iter()
            .any(|n| n.as_str().is_some_and(|n| n.contains("one trajectory"))));
    }
    let csv = ok(
        Command::new(analyze_bin())
            .arg(&one)
            .args(["--format", "csv"]),
        "haff-analyze --format csv, one trajectory",
    );
    assert!(
        !csv.contains("NaN") && csv.contains("one trajectory"),
        "{csv}"
    );

    // DSMC, MSD and sine together.
    let dsmc_json = dir.join("dsmc.json");
    let r = analyze_json(&[&msd, &sine], &dsmc_json);
    assert_eq!(r["kind"], "dsmc");
    assert_eq!(r["non_finite_fields"], Value::Array(vec![]));
    for (method, alpha) in [("dsmc_msd", 0.8), ("dsmc_msd", 1.0), ("dsmc_sine", 0.8)] {
        let g = group(&r, method, alpha);
        let (d, se) = (f(g, "d_star.value"), f(g, "d_star.std_error"));
        let th = theory(g, "first_sonine");
        eprintln!("{method} alpha {alpha}: D* = {d:.4} +- {se:.4} (E 31: {th:.4})");
        assert!(
            (d / th - 1.0).abs() < 0.06,
            "{method} alpha {alpha}: D* = {d} against {th}"
        );
        assert!(se > 0.0);
        // The 6 % band must be a test: it must span at least 2 standard errors, of which the
        // first Sonine approximation's own deviation (~1 % at alpha = 0.8) takes little.
        assert!(
            2.0 * se < 0.06 * th,
            "{method} alpha {alpha}: standard error {se} too large for the 6 % test"
        );
        assert_eq!(g["cost"]["unit"], "cpu_seconds");
    }
    let s = &group(&r, "dsmc_sine", 0.8)["sine"];
    for key in [
        "chi2_per_dof",
        "r_squared",
        "decay_rate",
        "k",
        "d_star_fit_error",
    ] {
        assert!(s[key].is_number(), "sine.{key}");
    }

    // The figures.
    let figs = dir.join("figures");
    let out = ok(
        Command::new("python3")
            .arg(repo_root().join("scripts/compare_theory.py"))
            .arg(&md_json)
            .arg(&dsmc_json)
            .arg("--out")
            .arg(&figs),
        "python3 scripts/compare_theory.py (needs numpy, h5py, matplotlib: scripts/setup)",
    );
    eprintln!("{out}");
    let plotted: Value = serde_json::from_str(
        &std::fs::read_to_string(figs.join("plotted.json")).expect("plotted.json"),
    )
    .expect("JSON");
    for name in [
        "fig1_dstar_vs_alpha",
        "fig2_msd_vs_tau",
        "fig3_sine_decay",
        "fig4_md_reduced_slope",
        "fig5_md_dstar_vs_alpha",
        "md_haff",
        "md_homogeneity",
        "cost_error",
    ] {
        let png = figs.join(format!("{name}.png"));
        let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert!(bytes.starts_with(b"\x89PNG"), "{} is no PNG", png.display());
        assert!(
            plotted["figures"][name].is_object(),
            "{name} missing from plotted.json"
        );
    }
    assert_eq!(
        plotted["skipped"].as_object().map(|o| o.len()),
        Some(0),
        "{}",
        plotted["skipped"]
    );
    assert!(plotted["theory_check"]["checked"].as_u64() > Some(0));
    let checked = check_plotted(&plotted);
    eprintln!("{checked} plotted series fields equal the analysis JSON");
    assert!(checked >= 20, "only {checked} plotted fields checked");

    // A subset: MD only -> the DSMC figures are skipped, and said so.
    let figs_md = dir.join("figures_md");
    let out = ok(
        Command::new("python3")
            .arg(repo_root().join("scripts/compare_theory.py"))
            .arg(&md_json)
            .arg("--out")
            .arg(&figs_md),
        "compare_theory.py on MD only",
    );
    assert!(
        out.contains("skipped fig1_dstar_vs_alpha") && out.contains("skipped fig3_sine_decay"),
        "{out}"
    );
    assert!(figs_md.join("fig4_md_reduced_slope.png").is_file());
    assert!(!figs_md.join("fig2_msd_vs_tau.png").exists());

    // Error cases.
    let fail = |args: &[&Path], needles: &[&str]| {
        let out = run(Command::new(analyze_bin()).args(args));
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(!out.status.success(), "{args:?} should fail; stderr: {err}");
        for n in needles {
            assert!(
                err.contains(n),
                "{args:?}: the error does not name {n:?}:\n{err}"
            );
        }
    };
    let text = dir.join("not_hdf5.h5");
    std::fs::write(&text, "this is not an HDF5 file\n").expect("write");
    fail(&[&text], &["not_hdf5.h5", "not an HDF5 file"]);
    let md_file = md.join("alpha_0.8000_traj_000.h5");
    let bytes = std::fs::read(&md_file).expect("read an MD file");
    let truncated = dir.join("truncated.h5");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).expect("write");
    fail(&[&truncated], &["truncated.h5", "truncated"]);
    // An MD file without its MSD, written through haff-io.
    let missing = dir.join("missing_msd.h5");
    {
        use haff_io::h5md::{H5mdWriter, RunInfo};
        let w = H5mdWriter::create(
            &missing,
            &RunInfo {
                author: "test",
                creator_version: "0",
                config_text: "",
                seed: 1,
            },
        )
        .expect("create");
        w.set_parameter_str("kind", "md").expect("kind");
        let mut t = w
            .add_scalar_observable("temperature", None)
            .expect("observable");
        for i in 0..5 {
            t.append_scalar(i, i as f64, 1.0).expect("append");
        }
        drop(t);
        w.finish().expect("finish");
    }
    fail(
        &[&missing],
        &["missing_msd.h5", "/observables/msd/value", "not found"],
    );
    fail(
        &[&md_file, &msd.join("alpha_0.8000.h5")],
        &[
            "alpha_0.8000_traj_000.h5",
            "alpha_0.8000.h5",
            "kind",
            "MD and DSMC",
        ],
    );
    fail(&[&md, &msd], &["kind", "MD and DSMC"]);
}
