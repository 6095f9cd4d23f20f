//! End-to-end tests of MD mixtures (`[[md.species]]`), driving the `haff` binary as a user
//! would:
//!
//! - the same config and seed give byte-identical files on 1 and 2 threads, and a run killed
//!   after its first checkpoint and resumed writes the same bytes;
//! - the files hold H5MD's `species` and `mass` and haff's `diameter` per particle, the
//!   species table in `/parameters`, the per-species temperature and MSD;
//! - heavy intruders (1 % of a dilute cooling gas of spheres) reach the temperature ratio of the
//!   converged Boltzmann-Lorentz theory, within 4 standard errors between trajectories plus a
//!   bound on what the 1 % concentration and the finite density add (module constant);
//! - `haff export` writes each particle's species and radius; `haff-analyze` refuses a mixture
//!   without `--species` and analyses one species with it (an intruder's D0* and T0/T).

mod common;

use common::{h5_files, haff, kill_at_first_checkpoint, run_ok};
use haff_io::h5md::H5mdReader;

const MIXTURE: &str = r#"
format_version = 2
kind = "md"
seed = 31
[md]
dim = 2
n_particles = 820
packing_fraction = 0.05
alpha = [0.9]
alpha0 = 0.7
trajectories = 2
equilibration_collisions_per_particle = 4
run = { collisions_per_particle = 10 }
sampling = { every_collisions_per_particle = 1 }
observables = { msd = "all", a2 = true, homogeneity = true }
[[md.species]]
name = "gas"
count = 800
[[md.species]]
name = "big"
count = 20
mass = 3
diameter = 1.5
[output.trajectory]
every_samples = 5
velocity = true
[output.speed_histogram]
from_tau = 1
"#;

#[test]
fn mixture_files_are_reproducible_and_hold_the_species() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), MIXTURE).expect("write scene");
    let printed = run_ok(
        dir.path(),
        &["run", "scene.toml", "--out", "one", "--threads", "1"],
    );
    run_ok(
        dir.path(),
        &["run", "scene.toml", "--out", "two", "--threads", "2"],
    );
    assert!(
        printed.contains("T_s/T_gas"),
        "no species table:\n{printed}"
    );
    let a = h5_files(&dir.path().join("one"));
    let b = h5_files(&dir.path().join("two"));
    assert_eq!(a.len(), 2);
    for (fa, fb) in a.iter().zip(&b) {
        assert!(
            std::fs::read(fa).expect("read") == std::fs::read(fb).expect("read"),
            "{} differs between 1 and 2 threads",
            fa.display()
        );
    }
    let reader = H5mdReader::open(&a[0]).expect("open");
    assert_eq!(
        reader.parameter_str("species_names").expect("names"),
        "gas,big"
    );
    assert_eq!(reader.parameter_i64("species_1_count").expect("count"), 20);
    assert_eq!(reader.parameter_f64("alpha0").expect("alpha0"), 0.7);
    let species = reader
        .particle_constant("all", "species")
        .expect("read")
        .expect("species dataset");
    let mass = reader
        .particle_constant("all", "mass")
        .expect("read")
        .expect("mass");
    let diameter = reader
        .particle_constant("all", "diameter")
        .expect("read")
        .expect("diameter");
    assert_eq!(species.len(), 820);
    assert_eq!((species[799], species[800]), (0.0, 1.0));
    assert_eq!((mass[0], mass[819]), (1.0, 3.0));
    assert_eq!((diameter[0], diameter[819]), (1.0, 1.5));
    let t = reader.observable("temperature").expect("T");
    let ts = reader
        .observable("species_temperature")
        .expect("species temperature");
    let msd = reader.observable("species_msd").expect("species msd");
    assert_eq!(ts.width, 2);
    assert_eq!(msd.width, 2);
    // a2 per species (a mixture's velocities mix masses: no a2 of the whole).
    let a2 = reader.observable("species_a2").expect("species a2");
    assert_eq!(a2.width, 2);
    assert!(reader.observable("a2").is_err());
    // The start is Maxwellian per species: the gas's a2 within 5 of its standard errors,
    // sqrt(8 / (d (d + 2) N_s)) for a Maxwellian sample of N_s (d = 2).
    let se = (8.0f64 / (2.0 * 4.0 * 800.0)).sqrt();
    assert!(
        a2.row(0)[0].abs() < 5.0 * se,
        "a2 of the gas at the start: {}",
        a2.row(0)[0]
    );
    // The mixture's T is the number-weighted mean of the species' (sum m v^2 / (d N)).
    for k in 0..t.len() {
        let mean = (800.0 * ts.row(k)[0] + 20.0 * ts.row(k)[1]) / 820.0;
        assert!(
            (mean - t.row(k)[0]).abs() < 1e-12 * t.row(k)[0],
            "sample {k}: {mean} vs {}",
            t.row(k)[0]
        );
    }
    // Collisions per particle of each species since the origin: their count-weighted mean is
    // the gas's collisions per particle (every binary collision counted once per partner).
    let cpp = reader.observable("collisions_per_particle").expect("cpp");
    let species_cpp = reader
        .observable("species_collisions_per_particle")
        .expect("species collisions");
    assert_eq!(species_cpp.width, 2);
    assert_eq!(species_cpp.row(0), [0.0, 0.0], "counted from the origin");
    for k in 0..cpp.len() {
        let mean = (800.0 * species_cpp.row(k)[0] + 20.0 * species_cpp.row(k)[1]) / 820.0;
        assert!(
            (mean - cpp.row(k)[0]).abs() <= 1e-12 * cpp.row(k)[0].max(1.0),
            "sample {k}: {mean} vs {}",
            cpp.row(k)[0]
        );
    }
    // One speed histogram per species, none of the whole (no common speed scale).
    assert_eq!(
        reader
            .parameter_str("speed_histogram_species")
            .expect("species of the histograms"),
        "gas,big"
    );
    assert!(reader
        .series_names("speed_histogram")
        .map_or(true, |n| n.is_empty()));
    for (name, count) in [("gas", 800.0), ("big", 20.0)] {
        let sums = reader
            .series(&format!("speed_histogram_{name}"), "power_sums")
            .expect("power sums");
        let samples = reader
            .parameter_i64("speed_histogram_samples")
            .expect("samples") as f64;
        assert_eq!(sums.row(0)[0], count * samples, "{name}: values counted");
    }
    // Homogeneity with masses (the flow mass-weighted): recorded, and this short dilute run
    // stays homogeneous by the summary's verdict.
    assert!(reader.observable("homogeneity/flow_energy_ratio").is_ok());
    // The summary has the species block.
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("one/summary.json")).expect("summary"),
    )
    .expect("json");
    assert_eq!(
        summary["alphas"][0]["left_hcs"], false,
        "{}",
        summary["alphas"][0]
    );
    let sp = &summary["alphas"][0]["species"];
    assert_eq!(sp[1]["name"], "big");
    assert!(sp[1]["temperature_ratio_to_gas"].as_f64().is_some());
    assert!(sp[1]["tracer_theory_temperature_ratio"].as_f64().is_some());

    // export: species names and radii.
    let out = haff(
        dir.path(),
        &["export", a[0].to_str().expect("utf-8"), "--format", "xyz"],
    );
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("radius:R:1"), "{}", &text[..200]);
    let last = text.lines().nth(821).expect("line of particle 819");
    assert!(
        last.starts_with("big ") && last.ends_with(" 0.75"),
        "{last}"
    );

    // haff-analyze refuses, naming the reason (its binary sits beside haff's in a workspace
    // build, `cargo test --workspace`).
    let analyze = std::path::Path::new(env!("CARGO_BIN_EXE_haff")).with_file_name("haff-analyze");
    assert!(
        analyze.exists(),
        "{} is missing: run the workspace's tests (cargo test --workspace)",
        analyze.display()
    );
    let out = std::process::Command::new(&analyze)
        .arg(dir.path().join("one"))
        .output()
        .expect("haff-analyze runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("analyse one with --species NAME"), "{err}");
    // One species at a time: the intruder's D0* and T0/T against its theory.
    let out = std::process::Command::new(&analyze)
        .arg(dir.path().join("one"))
        .args(["--species", "big", "--format", "json"])
        .output()
        .expect("haff-analyze runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let intruder = &json["groups"][0]["intruder"];
    assert_eq!(intruder["mass_ratio"], 3.0);
    assert_eq!(intruder["size_ratio"], 1.5);
    assert_eq!(intruder["alpha0"], 0.7);
    assert!(
        intruder["converged"]["d0_star"].as_f64().is_some(),
        "{intruder}"
    );
    let out = std::process::Command::new(&analyze)
        .arg(dir.path().join("one"))
        .args(["--species", "nobody"])
        .output()
        .expect("haff-analyze runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not a species of the file (gas, big)"),
        "{err}"
    );
}

#[test]
fn killed_and_resumed_mixture_run_gives_the_same_bytes() {
    let scene = MIXTURE
        .replace("n_particles = 820", "n_particles = 4020")
        .replace("count = 800", "count = 4000")
        .replace(
            "collisions_per_particle = 10 }",
            "collisions_per_particle = 300 }",
        )
        .replace(
            "every_collisions_per_particle = 1 }",
            "every_collisions_per_particle = 20 }",
        )
        + "[output]\ncheckpoint_seconds = 0.3\n";
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), &scene).expect("write scene");
    run_ok(
        dir.path(),
        &["run", "scene.toml", "--out", "a", "--threads", "2"],
    );
    kill_at_first_checkpoint(dir.path(), "b", "2");
    run_ok(
        dir.path(),
        &[
            "run",
            "scene.toml",
            "--out",
            "b",
            "--threads",
            "2",
            "--resume",
        ],
    );
    common::assert_same_h5_files(dir.path(), "a", "b", 2, "after the resume");
}

/// What a 1 % concentration (intruder-intruder collisions, about 0.8 % of an intruder's, and
/// the gas's response) and `phi = 0.002` (contact values within 1 % of 1) may shift `T0/T` by
/// at most, relative.
const CONCENTRATION_AND_DENSITY: f64 = 0.01;

#[test]
fn heavy_intruders_reach_the_tracer_theory_temperature_ratio() {
    let scene = r#"
format_version = 2
kind = "md"
seed = 22102
[md]
dim = 3
n_particles = 4040
packing_fraction = 0.002
alpha = [0.8]
trajectories = 32
equilibration_collisions_per_particle = 10
run = { collisions_per_particle = 40 }
sampling = { every_collisions_per_particle = 0.5 }
[[md.species]]
name = "gas"
count = 4000
[[md.species]]
name = "intruder"
count = 40
mass = 4
diameter = 2
"#;
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), scene).expect("write scene");
    run_ok(dir.path(), &["run", "scene.toml", "--out", "out"]);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/summary.json")).expect("summary"),
    )
    .expect("json");
    let alpha = &summary["alphas"][0];
    assert_eq!(alpha["left_hcs"], false, "the gas left the HCS: {alpha}");
    let sp = &alpha["species"][1];
    let measured = sp["temperature_ratio_to_gas"].as_f64().expect("ratio");
    let se = sp["stderr_temperature_ratio_to_gas"].as_f64().expect("se");
    let theory = sp["tracer_theory_temperature_ratio"]
        .as_f64()
        .expect("theory");
    eprintln!("T0/T = {measured} +- {se}, theory {theory}");
    assert!(se < 0.015, "standard error {se}: too few samples to test");
    assert!(
        (measured - theory).abs() < 4.0 * se + CONCENTRATION_AND_DENSITY * theory,
        "T0/T = {measured} +- {se} against the tracer theory {theory}"
    );
    // The theory is not equipartition: the test can tell them apart.
    assert!((theory - 1.0).abs() > 4.0 * se + CONCENTRATION_AND_DENSITY);
}

#[test]
fn a_mixture_starts_from_a_frame_of_the_same_mixture_only() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), MIXTURE).expect("write scene");
    run_ok(dir.path(), &["run", "scene.toml", "--out", "first"]);
    let file = h5_files(&dir.path().join("first"))[0].clone();
    let started = MIXTURE.replace("trajectories = 2", "trajectories = 1")
        + &format!("[md.start]\nfrom = \"{}\"\nframe = 1\n", file.display());
    std::fs::write(dir.path().join("start.toml"), &started).expect("write");
    run_ok(dir.path(), &["run", "start.toml", "--out", "second"]);
    let second = h5_files(&dir.path().join("second"))[0].clone();
    let a = H5mdReader::open(&file).expect("open");
    let b = H5mdReader::open(&second).expect("open");
    // The start is the frame: its positions are the second file's first frame.
    let pa = a.particle_frames("all", "position").expect("positions");
    let pb = b.particle_frames("all", "position").expect("positions");
    assert_eq!(pa.frame(1), pb.frame(0));
    // Another mass for the second species: refused, naming the key and the particle.
    let other = started.replace("mass = 3", "mass = 2");
    std::fs::write(dir.path().join("other.toml"), &other).expect("write");
    let out = haff(dir.path(), &["check", "other.toml"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("md.start.from") && err.contains("particle 800 is of species 1 (big, mass 2"),
        "{err}"
    );
}

/// An elastic mixture is in equilibrium: each species Maxwellian at its own temperature, so
/// the kurtosis of each species' speed histogram (about its own mean velocity and
/// temperature) is 0 within 4 standard errors between trajectories (the microcanonical
/// correction, O(1/N_s), is far below them).
#[test]
fn an_elastic_mixture_has_a_maxwellian_speed_histogram_per_species() {
    let scene = r#"
format_version = 2
kind = "md"
seed = 47
[md]
dim = 3
n_particles = 2000
packing_fraction = 0.01
alpha = [1.0]
alpha0 = 1.0
trajectories = 8
equilibration_collisions_per_particle = 10
run = { collisions_per_particle = 40 }
sampling = { every_collisions_per_particle = 1 }
[[md.species]]
name = "gas"
count = 1500
[[md.species]]
name = "heavy"
count = 500
mass = 5
diameter = 1.5
[output.speed_histogram]
from_tau = 2
"#;
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), scene).expect("write scene");
    run_ok(dir.path(), &["run", "scene.toml", "--out", "out"]);
    for name in ["gas", "heavy"] {
        let out = std::process::Command::new(common::analyze_bin())
            .arg(dir.path().join("out"))
            .args([
                "--speed-distribution",
                "--species",
                name,
                "--format",
                "json",
            ])
            .output()
            .expect("run haff-analyze");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let g = &report["groups"][0];
        assert_eq!(g["species"], name);
        let a2 = g["a2"]["value"].as_f64().expect("a2");
        let se = g["a2"]["std_error"].as_f64().expect("se");
        eprintln!("{name}: a2 = {a2} +- {se}");
        assert!(se < 0.01, "{name}: too few samples to test ({se})");
        assert!(
            a2.abs() < 4.0 * se,
            "{name}: a2 = {a2} +- {se}, not Maxwellian"
        );
    }
    // Without --species a mixture's histograms are refused, naming the species.
    let out = std::process::Command::new(common::analyze_bin())
        .arg(dir.path().join("out"))
        .arg("--speed-distribution")
        .output()
        .expect("run haff-analyze");
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("give --species (one of gas, heavy)"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
