//! End-to-end tests of `haff run` on MD scenes, driving the `haff` binary:
//!
//! - the same config and seed give byte-identical HDF5 files on 1 and 2 threads;
//! - a different seed gives different trajectories;
//! - the files hold what the scene asked for and nothing else (pay for what you use), and the
//!   elastic trajectories conserve the temperature exactly while the inelastic ones cool;
//! - `--force` replaces exactly an earlier run's files;
//! - a cooling run to below `T = 1e-300` keeps every output finite and correct (`ln T`);
//! - an inelastic collapse stops its trajectories with a typed outcome in the file and the
//!   summary, keeps their samples, and the run exits non-zero naming them;
//! - one trajectory prints no NaN (no error bar instead).

mod common;

use common::{h5_files, haff, run_ok};
use haff_io::h5md::H5mdReader;

const SCENE: &str = r#"
format_version = 2
kind = "md"
seed = 21
[md]
dim = 2
n_particles = 600
packing_fraction = 0.05
alpha = [0.8, 1.0]
trajectories = 3
equilibration_collisions_per_particle = 6
run = { collisions_per_particle = 8 }
sampling = { every_collisions_per_particle = 1 }
observables = { msd = "all", a2 = true }
"#;

#[test]
fn md_runs_are_reproducible_for_any_thread_count() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), SCENE).expect("write scene");
    let one = run_ok(
        dir.path(),
        &["run", "scene.toml", "--out", "one", "--threads", "1"],
    );
    run_ok(
        dir.path(),
        &["run", "scene.toml", "--out", "two", "--threads", "2"],
    );
    assert!(one.contains("T/T_Haff"), "summary table missing:\n{one}");
    let a = h5_files(&dir.path().join("one"));
    let b = h5_files(&dir.path().join("two"));
    assert_eq!(a.len(), 6, "2 alpha x 3 trajectories");
    for (fa, fb) in a.iter().zip(&b) {
        assert_eq!(fa.file_name(), fb.file_name());
        assert!(
            std::fs::read(fa).expect("read") == std::fs::read(fb).expect("read"),
            "{} differs between 1 and 2 threads",
            fa.display()
        );
    }

    // What the scene asked for, and nothing else.
    let reader = H5mdReader::open(&a[0]).expect("open");
    let names = reader.observable_names().expect("names");
    for wanted in ["a2", "collisions_per_particle", "msd", "tau", "temperature"] {
        assert!(
            names.iter().any(|n| n == wanted),
            "{wanted} missing: {names:?}"
        );
    }
    for unwanted in ["kinetic_energy", "momentum", "homogeneity/density_rms"] {
        assert!(
            !names.iter().any(|n| n == unwanted),
            "{unwanted} written: {names:?}"
        );
    }
    assert!(
        reader.particle_groups().expect("groups").is_empty(),
        "no frames were asked for"
    );

    // Elastic trajectories keep T = 1 to round-off; inelastic ones cool; collisions are counted.
    for file in &a {
        let reader = H5mdReader::open(file).expect("open");
        let alpha = reader.parameter_f64("alpha").expect("alpha");
        let t = reader.observable("temperature").expect("temperature");
        let last = *t.value.last().expect("samples");
        assert!(
            (t.value[0] - 1.0).abs() < 1e-14,
            "T(0) = 1 to round-off after the elastic run: {}",
            t.value[0]
        );
        if alpha == 1.0 {
            assert!(
                (last - 1.0).abs() < 1e-12,
                "{}: elastic T = {last}",
                file.display()
            );
        } else {
            // Haff's law (E 9) with the Enskog first-Sonine cooling rate: with N = 600 one
            // trajectory's T/T_Haff wanders by ~5% (measured spread ~3% at N = 2000, scaling
            // as N^(-1/2)), so 15% is three of those; the cooling itself is a factor ~4.
            let g_e = reader.parameter_f64("contact_value").expect("g_e");
            let n = reader.parameter_f64("number_density").expect("n");
            let haff =
                haff_theory::HaffCooling::new(alpha, haff_theory::Dim::Two, n, 1.0, 1.0, 1.0, g_e);
            let t_end = *t.time.last().expect("samples");
            let ratio = last / haff.temperature(t_end);
            assert!(
                (ratio - 1.0).abs() < 0.15,
                "{}: T/T_Haff = {ratio}",
                file.display()
            );
            assert!(last < 0.5, "{}: T = {last} did not cool", file.display());
        }
        let c = reader
            .observable("collisions_per_particle")
            .expect("collisions");
        // run = 8 collisions per particle (2 x binary collisions / N), reached exactly.
        assert!((c.value.last().expect("samples") - 8.0).abs() < 1e-9);
    }

    // Another seed, other trajectories.
    std::fs::write(
        dir.path().join("other.toml"),
        SCENE.replace("seed = 21", "seed = 22"),
    )
    .expect("write");
    run_ok(dir.path(), &["run", "other.toml", "--out", "other"]);
    let c = h5_files(&dir.path().join("other"));
    assert!(std::fs::read(&a[0]).expect("read") != std::fs::read(&c[0]).expect("read"));
}

#[test]
fn force_replaces_an_earlier_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = SCENE.replace("trajectories = 3", "trajectories = 1");
    std::fs::write(dir.path().join("scene.toml"), &scene).expect("write scene");
    std::fs::create_dir(dir.path().join("out")).expect("mkdir");
    std::fs::write(dir.path().join("out/notes.txt"), "mine").expect("write");
    run_ok(dir.path(), &["run", "scene.toml", "--out", "out"]);
    let refused = haff(dir.path(), &["run", "scene.toml", "--out", "out"]);
    assert!(
        !refused.status.success(),
        "a second run must refuse without --force"
    );
    run_ok(
        dir.path(),
        &["run", "scene.toml", "--out", "out", "--force"],
    );
    assert_eq!(h5_files(&dir.path().join("out")).len(), 2);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out/notes.txt")).expect("kept"),
        "mine",
        "--force removes only run files"
    );
}

/// 2000 collisions per particle (both partners counted; tau = 1000) at alpha = 0.5 take disks
/// to T ~ 1e-330, below the float range: `ln_temperature` stays exact (equal to ln T wherever T
/// is a normal float, and below ln 1e-300 at the end), `temperature` underflows to 0 without
/// NaN, and `tau` of (E 36), integrated over the samples from ln T, is still half the counted
/// collisions per particle (dilute: g_e = 1.0016 at phi = 1e-3), with samples 4 collisions per
/// particle apart while T falls by e^1.5 between them.
#[test]
fn cooling_below_the_float_range_keeps_outputs_finite_and_correct() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = r#"
format_version = 2
kind = "md"
seed = 5
[md]
dim = 2
n_particles = 100
packing_fraction = 1e-3
alpha = 0.5
trajectories = 2
equilibration_collisions_per_particle = 10
run = { collisions_per_particle = 2000 }
sampling = { every_collisions_per_particle = 4 }
"#;
    std::fs::write(dir.path().join("cold.toml"), scene).expect("write scene");
    let stdout = run_ok(dir.path(), &["run", "cold.toml", "--out", "out"]);
    assert!(
        !stdout.contains("NaN") && !stdout.contains("inf"),
        "{stdout}"
    );
    for file in h5_files(&dir.path().join("out")) {
        let reader = H5mdReader::open(&file).expect("open");
        assert_eq!(
            reader.parameter_str("outcome").expect("outcome"),
            "completed"
        );
        let t = reader.observable("temperature").expect("temperature");
        let ln_t = reader.observable("ln_temperature").expect("ln_temperature");
        let tau = reader.observable("tau").expect("tau");
        let c = reader
            .observable("collisions_per_particle")
            .expect("collisions");
        assert_eq!(t.value.len(), ln_t.value.len());
        for (k, (&temp, &ln)) in t.value.iter().zip(&ln_t.value).enumerate() {
            assert!(
                temp.is_finite() && ln.is_finite(),
                "sample {k}: {temp}, {ln}"
            );
            if temp >= f64::MIN_POSITIVE {
                assert!(
                    (temp.ln() - ln).abs() <= 1e-12 * ln.abs().max(1.0),
                    "sample {k}"
                );
            }
        }
        let last = *ln_t.value.last().expect("samples");
        assert!(last < (1e-300f64).ln(), "ln T = {last} at the end");
        assert_eq!(*t.value.last().expect("samples"), 0.0, "T underflows");
        // ln T falls steadily: no sample above its predecessor by more than the temperature
        // fluctuation of 100 disks (relative sqrt(2/(d N)) = 0.1).
        for w in ln_t.value.windows(2) {
            assert!(w[1] < w[0] + 0.5, "ln T rose from {} to {}", w[0], w[1]);
        }
        let (tau_end, counted) = (*tau.value.last().expect("tau"), *c.value.last().expect("c"));
        assert!(tau.value.iter().all(|x| x.is_finite()));
        // (E 36): tau is half the collisions each particle suffers (dilute limit, where the
        // Enskog frequency is the counted one); collisions per particle count both partners.
        assert!(
            (2.0 * tau_end / counted - 1.0).abs() < 0.05,
            "tau (E 36) = {tau_end} against {counted} collisions per particle (2 tau expected)"
        );
    }
}

/// Dense, strongly inelastic disks: without protection they collapse within a few collisions
/// per particle.
const COLLAPSING: &str = r#"
format_version = 2
kind = "md"
seed = 9
[md]
dim = 2
n_particles = 1000
packing_fraction = 0.25
alpha = 0.1
trajectories = 2
equilibration_collisions_per_particle = 4
run = { collisions_per_particle = 100 }
sampling = { every_collisions_per_particle = 0.1 }
"#;

/// Dense, strongly inelastic disks collapse: each trajectory ends `inelastic_collapse`, its
/// file keeps the samples up to the stop and says so, the summary lists the outcome, and
/// `haff run` exits non-zero naming the particles and suggesting the protections.
#[test]
fn inelastic_collapse_is_a_typed_stop_that_keeps_the_data() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("collapse.toml"), COLLAPSING).expect("write scene");
    let out = haff(dir.path(), &["run", "collapse.toml", "--out", "out"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a collapse must exit non-zero");
    for word in [
        "2 of 2 trajectories did not complete",
        "inelastic collapse",
        "tc > 0",
    ] {
        assert!(stderr.contains(word), "{word}:\n{stderr}");
    }
    let files = h5_files(&dir.path().join("out"));
    assert_eq!(files.len(), 2, "the stopped trajectories keep their files");
    for file in &files {
        let reader = H5mdReader::open(file).expect("open");
        assert_eq!(
            reader.parameter_str("outcome").expect("outcome"),
            "inelastic_collapse"
        );
        let message = reader.parameter_str("outcome_message").expect("message");
        assert!(message.contains("particles"), "{message}");
        let t = reader.observable("temperature").expect("temperature");
        assert!(t.value.len() >= 2, "samples up to the stop");
        assert!(t.value.iter().all(|x| x.is_finite()));
    }
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/summary.json")).expect("summary"),
    )
    .expect("json");
    let trajectories = summary["trajectories"].as_array().expect("trajectories");
    assert!(trajectories
        .iter()
        .all(|t| t["outcome"] == "inelastic_collapse"));
    assert_eq!(summary["alphas"][0]["outcomes"]["inelastic_collapse"], 2);
}

/// With the TC model, the same scene runs to its end.
#[test]
fn the_tc_model_lets_the_collapsing_scene_complete() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = COLLAPSING.replace(
        "every_collisions_per_particle = 0.1",
        "every_collisions_per_particle = 2",
    ) + "[md.engine]\ntc = 1e-3\n";
    std::fs::write(dir.path().join("tc.toml"), scene).expect("write scene");
    run_ok(dir.path(), &["run", "tc.toml", "--out", "out"]);
    for file in h5_files(&dir.path().join("out")) {
        let reader = H5mdReader::open(&file).expect("open");
        assert_eq!(
            reader.parameter_str("outcome").expect("outcome"),
            "completed"
        );
    }
}

/// One trajectory has no standard error: the table prints "n/a", the summary null with a
/// note, never NaN.
#[test]
fn one_trajectory_prints_no_nan() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = SCENE.replace("trajectories = 3", "trajectories = 1");
    std::fs::write(dir.path().join("one.toml"), scene).expect("write scene");
    let stdout = run_ok(dir.path(), &["run", "one.toml", "--out", "out"]);
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(stdout.contains("+- n/a"), "{stdout}");
    let text = std::fs::read_to_string(dir.path().join("out/summary.json")).expect("summary");
    assert!(!text.contains("NaN"));
    let summary: serde_json::Value = serde_json::from_str(&text).expect("json");
    let alpha = &summary["alphas"][0];
    assert!(alpha["stderr_temperature_over_haff"].is_null());
    let notes = alpha["notes"].as_array().expect("notes");
    assert!(notes.iter().any(|n| n
        .as_str()
        .is_some_and(|s| s.contains("stderr_temperature_over_haff"))));
}
