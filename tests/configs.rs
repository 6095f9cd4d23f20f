//! End-to-end tests of the `haff` binary against real config files.
//!
//! - every `tests/configs/good/*.toml` passes `haff check`;
//! - every `tests/configs/bad/*.toml` states on a `# expect: ...` line the message it must
//!   produce; `haff check` must fail (non-zero exit) with that message on stderr;
//! - every bad fixture is refused by `haff check` and by `haff run`, which create nothing;
//! - `haff theory` prints the values of the table in docs/physics.md;
//! - `haff run` refuses to touch an existing output without `--force`, changing no byte and no
//!   modification time;
//! - the resource estimates of `haff check` bound what a run takes (samples, peak memory);
//! - a few hundred mutated configs go through `haff check` without a panic, each failure
//!   naming its file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::SystemTime;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn haff(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("the haff binary runs")
}

/// Runs `haff` with `args` in the working directory `dir`.
fn haff_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the haff binary runs")
}

/// Every file and directory below `dir` (relative path -> bytes and modification time; `None`
/// for directories), to show that a command changed nothing.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<(Vec<u8>, SystemTime)>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("read dir") {
            let path = entry.expect("entry").path();
            let rel = path.strip_prefix(dir).expect("below dir").to_path_buf();
            let meta = std::fs::metadata(&path).expect("metadata");
            if meta.is_dir() {
                out.insert(rel, None);
                stack.push(path);
            } else {
                let bytes = std::fs::read(&path).expect("read");
                out.insert(rel, Some((bytes, meta.modified().expect("mtime"))));
            }
        }
    }
    out
}

/// A panic of the binary: Rust's exit code 101 or its message.
fn panicked(out: &Output) -> bool {
    out.status.code() == Some(101) || String::from_utf8_lossy(&out.stderr).contains("panicked")
}

fn toml_files(dir: &str) -> Vec<PathBuf> {
    let dir = repo_root().join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no fixtures in {}", dir.display());
    files
}

/// A format_version 1 file is read with its keys translated to their version 2 meaning, and
/// `haff check` says so, key by key; a version 2 file gets no such note.
#[test]
fn version_1_configs_are_read_with_notes() {
    let out = haff(&["check", "tests/configs/good/md_version_1.toml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    for note in [
        "note: version 1 config: md.run.collisions_per_particle = 5 read as \
         md.run.collisions_per_particle = 10 (version 2 counts both partners of each collision)",
        "note: version 1 config: md.equilibration_collisions_per_particle = 2 read as \
         md.equilibration_collisions_per_particle = 4",
        "note: version 1 config: md.sampling.every_tau = 0.5 read as \
         md.sampling.every_collisions_per_particle = 1",
    ] {
        assert!(stderr.contains(note), "missing {note:?} in:\n{stderr}");
    }
    let out = haff(&["check", "tests/configs/good/dsmc_version_1.toml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("dsmc.run.collisions_per_particle = 8 read as dsmc.run.tau = 8"),
        "{stderr}"
    );
    // The DSMC scheme's former name "stepped" (any version) is read as "refreshed", with a note.
    let out = haff(&["check", "tests/configs/good/dsmc_stepped_former_name.toml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains(
            "note: dsmc.scheme = \"stepped\" read as dsmc.scheme = \"refreshed\" (its new name, \
             same behaviour"
        ),
        "{stderr}"
    );
    let out = haff(&["check", "tests/configs/good/md_minimal.toml"]);
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("note:"));
}

#[test]
fn good_configs_validate() {
    let mut files = toml_files("tests/configs/good");
    // The shipped scenes must validate too (configs/ and its folders of scenes).
    for dir in [
        "configs",
        "configs/paper",
        "configs/studies",
        "configs/hcs",
        "configs/showcase",
    ] {
        if let Ok(entries) = std::fs::read_dir(repo_root().join(dir)) {
            files.extend(
                entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|e| e == "toml")),
            );
        }
    }
    for file in files {
        let out = haff(&["check", file.to_str().expect("utf-8 path")]);
        assert!(
            out.status.success(),
            "{} must validate; stderr:\n{}",
            file.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains(": ok: "), "{}: {stdout}", file.display());
        assert!(
            stdout.contains("  resources: <= ") && stdout.contains("(bound 1000000)"),
            "{}: the check states the resource estimates and bounds: {stdout}",
            file.display()
        );
    }
}

#[test]
fn bad_configs_fail_with_their_stated_message() {
    for file in toml_files("tests/configs/bad") {
        // Lossy: one fixture is not UTF-8 on purpose (its first line is).
        let bytes = std::fs::read(&file).expect("read fixture");
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let expected: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: "))
            .collect();
        assert!(
            !expected.is_empty(),
            "{} states no `# expect: ` message",
            file.display()
        );
        let out = haff(&["check", file.to_str().expect("utf-8 path")]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{} must be rejected", file.display());
        let name = file.file_name().expect("name").to_string_lossy();
        assert!(
            stderr.contains(name.as_ref()),
            "{}: the error must name the file; got:\n{stderr}",
            file.display()
        );
        for message in expected {
            assert!(
                stderr.contains(message),
                "{}: expected the message\n  {message}\ngot:\n{stderr}",
                file.display()
            );
        }
    }
}

/// The output directory a fixture names (`dir = "..."` under `[output]`), if any.
fn fixture_output_dir(text: &str) -> Option<PathBuf> {
    let mut in_output = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_output = line == "[output]";
        } else if in_output {
            if let Some(value) = line.strip_prefix("dir") {
                let value = value.trim_start().strip_prefix('=')?.trim();
                return Some(PathBuf::from(value.trim_matches('"')));
            }
        }
    }
    None
}

/// Every bad fixture is refused by `haff check` and by `haff run` (which goes through the same
/// checks) with a non-zero exit, no panic, and nothing created: each runs in an empty working
/// directory holding only the fixture and a plain file `Cargo.toml` (the file that
/// `output_dir_is_file.toml` writes below), which must hold exactly those two files afterwards;
/// an absolute output directory named by the fixture must not appear either.
#[test]
fn bad_configs_are_refused_by_check_and_run_and_create_nothing() {
    for file in toml_files("tests/configs/bad") {
        let name = file
            .file_name()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        // Lossy: one fixture is not UTF-8 on purpose (its first line is).
        let bytes = std::fs::read(&file).expect("read fixture");
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let absolute_out = fixture_output_dir(&text).filter(|d| d.is_absolute());
        if let Some(out) = &absolute_out {
            assert!(
                !out.exists(),
                "{name}: {} exists before the test",
                out.display()
            );
        }
        let work = tempfile::tempdir().expect("tempdir");
        std::fs::copy(&file, work.path().join(&name)).expect("copy fixture");
        std::fs::write(work.path().join("Cargo.toml"), b"not a directory").expect("write");
        let before = snapshot(work.path());
        for args in [
            vec!["check", name.as_str()],
            vec!["run", name.as_str(), "--threads", "1"],
        ] {
            let out = haff_in(work.path(), &args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "haff {args:?} must fail");
            assert!(!panicked(&out), "haff {args:?} panicked:\n{stderr}");
            assert!(
                stderr.contains(&name),
                "haff {args:?}: the error must name the file; got:\n{stderr}"
            );
            assert_eq!(
                snapshot(work.path()),
                before,
                "haff {args:?} changed its working directory"
            );
            if let Some(out) = &absolute_out {
                assert!(!out.exists(), "haff {args:?} created {}", out.display());
            }
        }
    }
}

/// The docs/physics.md table (first Sonine): alpha, c*, D*, zeta* for d = 3.
const TABLE_D3: [(f64, f64, f64, f64); 2] = [
    (0.5, 0.10492, 1.78755, 0.25246),
    (0.9, -0.02912, 1.10734, 0.06316),
];

#[test]
fn theory_prints_the_physics_table_values() {
    let out = haff(&[
        "theory", "--dim", "3", "--alpha", "0.5,0.9", "--format", "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    let rows = json["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), TABLE_D3.len());
    for (row, &(alpha, c_star, d_star, zeta_star)) in rows.iter().zip(&TABLE_D3) {
        let get = |k: &str| row[k].as_f64().unwrap_or_else(|| panic!("{k} missing"));
        // The table is rounded to 5 decimals.
        assert_eq!(get("alpha"), alpha);
        assert!((get("c_star") - c_star).abs() <= 5e-6, "c* at {alpha}");
        assert!(
            (get("d_star_first_sonine") - d_star).abs() <= 5e-6,
            "D* at {alpha}"
        );
        assert!(
            (get("zeta_star") - zeta_star).abs() <= 5e-6,
            "zeta* at {alpha}"
        );
        assert!((get("a2") - c_star / 2.0).abs() <= 5e-6);
        assert!((get("d_star_gaussian_bath") - 4.0 / (1.0 + alpha) / (1.0 + alpha)).abs() < 1e-12);
        assert!((get("d_star_elastic_form") - 2.0 / (1.0 + alpha)).abs() < 1e-12);
    }
    // The table format prints the same numbers to 5 decimals.
    let table = haff(&["theory", "--dim", "3", "--alpha", "0.5,0.9"]);
    let text = String::from_utf8_lossy(&table.stdout);
    for needle in [
        "0.10492", "1.78755", "0.25246", "-0.02912", "1.10734", "0.06316",
    ] {
        assert!(text.contains(needle), "table lacks {needle}:\n{text}");
    }
    // CSV: a header and one line per alpha.
    let csv = haff(&[
        "theory", "--dim", "2", "--alpha", "0.7,0.8", "--format", "csv", "--phi", "5e-4",
    ]);
    let text = String::from_utf8_lossy(&csv.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert!(lines[0].starts_with("alpha,c_star,a2,zeta_star,zeta_star_enskog,"));
}

/// `haff theory --converged`: at alpha = 1 the Galerkin sequence of the first-Sonine bath starts
/// with the closed forms (K = 1: (E 31); K = 2: the second Sonine form 59/58, derived
/// independently by computer algebra, docs/kinetic_theory.md), and it converges to the classical
/// Chapman–Enskog value of elastic spheres, 1.019 (Chapman & Cowling, 3rd ed., §10.51; three
/// digits known, so 5e-4); the tracer of the prescribed bath is hotter than the bath at
/// alpha = 0 (1.018 measured by DSMC with 1e6 particles, crates/dsmc/src/tracer.rs; band 2e-3:
/// that measurement's last digit plus the truncation of the tracer's 10 Sonine terms, which
/// moves T_s/T by 3e-4 from 10 to 16 terms).
#[test]
fn theory_converged_forms_start_from_the_closed_ones() {
    let out = haff(&[
        "theory",
        "--dim",
        "3",
        "--alpha",
        "0,1",
        "--converged",
        "--terms",
        "10",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    assert_eq!(json["schema"], "haff-theory/2");
    assert_eq!(json["terms"], 10);
    let rows = json["rows"].as_array().expect("rows");
    for row in rows {
        let alpha = row["alpha"].as_f64().expect("alpha");
        let forms = row["converged"].as_array().expect("converged forms");
        let names: Vec<&str> = forms.iter().filter_map(|f| f["form"].as_str()).collect();
        assert_eq!(
            names,
            [
                "converged_first_sonine_bath",
                "converged_dsmc_prescribed_bath",
                "converged_sonine_hcs_bath"
            ]
        );
        let first = &forms[0];
        let seq: Vec<f64> = first["sequence"]
            .as_array()
            .expect("sequence")
            .iter()
            .filter_map(|v| v.as_f64())
            .collect();
        assert_eq!(seq.len(), 10);
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        if alpha == 1.0 {
            // At alpha = 1 the converged form uses the standard (Maxwellian) weight: K = 1 is
            // (E 31) and K = 2 the second Sonine approximation 59/58 (below alpha = 1 the
            // exponential-tail weight makes K = 1, 2 differ from the closed forms).
            assert_eq!(first["weight"], "maxwellian");
            assert!(
                rel(seq[0], row["d_star_first_sonine"].as_f64().expect("E 31")) < 1e-10,
                "K = 1 at alpha {alpha}"
            );
            assert!(
                rel(seq[1], 59.0 / 58.0) < 1e-10,
                "K = 2 at alpha = 1: {}",
                seq[1]
            );
            let value = first["d_star"].as_f64().expect("converged");
            assert!(
                (value - 1.019).abs() <= 5e-4,
                "converged elastic spheres {value}"
            );
        } else {
            let ratio = forms[1]["tracer_temperature_ratio"]
                .as_f64()
                .expect("T_s/T");
            assert!(
                (ratio - 1.018).abs() <= 2e-3,
                "tracer temperature ratio at alpha = 0: {ratio}"
            );
        }
    }
    // The table says how to get the converged forms when they are not asked for.
    let table = haff(&["theory", "--dim", "2", "--alpha", "0:0.2:0.1"]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("add --converged"), "{text}");
    assert_eq!(
        text.matches("\n  0.10000").count(),
        2,
        "alpha 0.1 in both tables:\n{text}"
    );
}

#[test]
fn theory_rejects_bad_arguments_by_name() {
    for (args, message) in [
        (
            vec!["theory", "--dim", "4", "--alpha", "0.5"],
            "--dim: 4 is not supported",
        ),
        (
            vec!["theory", "--dim", "2", "--alpha", "1.2"],
            "--alpha: 1.2 is out of range",
        ),
        (
            vec!["theory", "--dim", "2", "--alpha", "x"],
            "--alpha: \"x\" is not a number",
        ),
        (
            vec!["theory", "--dim", "3", "--alpha", "0.5", "--phi", "0.8"],
            "--phi: 0.8 is out of range",
        ),
        (
            vec!["theory", "--dim", "3", "--alpha", "1:0:0.1"],
            "--alpha: range \"1:0:0.1\" needs START <= STOP and STEP > 0",
        ),
        (
            vec!["theory", "--dim", "3", "--alpha", "0:1:1e-9"],
            "has more than 10000 values",
        ),
        (
            vec![
                "theory",
                "--dim",
                "3",
                "--alpha",
                "0.5",
                "--converged",
                "--terms",
                "1",
            ],
            "--terms: 1 is out of range; allowed: 2 <= terms <= 16",
        ),
        (
            vec![
                "theory",
                "--dim",
                "3",
                "--alpha",
                "0.5",
                "--converged",
                "--terms",
                "17",
            ],
            "--terms: 17 is out of range",
        ),
        (
            vec![
                "theory",
                "--dim",
                "3",
                "--alpha",
                "0.5",
                "--converged",
                "--hcs-cumulants",
                "best",
            ],
            "--hcs-cumulants: \"best\" is not an approximation; allowed: van_noije_ernst",
        ),
        (
            // --terms without --converged is refused by the argument parser.
            vec!["theory", "--dim", "3", "--alpha", "0.5", "--terms", "4"],
            "--converged",
        ),
    ] {
        let out = haff(&args);
        assert!(!out.status.success(), "{args:?} must fail");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}

#[test]
fn run_refuses_to_replace_an_earlier_output() {
    let dir = tempfile::tempdir().expect("tempdir");
    // An earlier run's files (HDF5 and summary), a file of the user's and a subdirectory.
    std::fs::write(dir.path().join("traj_000.h5"), b"an earlier run").expect("write");
    std::fs::write(dir.path().join("summary.json"), b"{\"earlier\": true}\n").expect("write");
    std::fs::write(dir.path().join("notes.txt"), b"mine").expect("write");
    std::fs::create_dir(dir.path().join("plots")).expect("mkdir");
    std::fs::write(dir.path().join("plots/fig.svg"), b"<svg/>").expect("write");
    let before = snapshot(dir.path());
    let config = repo_root().join("tests/configs/good/md_minimal.toml");
    for threads in [None, Some("1")] {
        let mut args = vec![
            "run",
            config.to_str().expect("utf-8"),
            "--out",
            dir.path().to_str().expect("utf-8"),
        ];
        if let Some(t) = threads {
            args.extend(["--threads", t]);
        }
        let out = haff(&args);
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("already holds 2 run file(s) (summary.json, traj_000.h5)"),
            "{stderr}"
        );
        assert!(stderr.contains("nothing was changed"), "{stderr}");
        assert!(stderr.contains("--force"), "{stderr}");
        // Every file keeps its bytes and its modification time; nothing is added or removed.
        assert_eq!(
            snapshot(dir.path()),
            before,
            "{args:?} changed the output directory"
        );
    }
}

/// The check's sample bound is the runner's count: for a run in collisions per particle
/// sampled in the same measure the MD runner takes exactly
/// `1 + run / every_collisions_per_particle` samples (the
/// start and every grid point, the last one at the end), and the check says `<=` that.
#[test]
fn check_states_the_samples_an_md_run_takes() {
    let work = tempfile::tempdir().expect("tempdir");
    let config = repo_root().join("tests/configs/good/md_minimal.toml");
    let config = config.to_str().expect("utf-8");
    let check = haff_in(work.path(), &["check", config]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let stdout = String::from_utf8_lossy(&check.stdout);
    // md_minimal: 10 collisions per particle, the default grid every 0.2.
    let expected = 1 + 50;
    assert!(
        stdout.contains(&format!("resources: <= {expected} samples per trajectory")),
        "{stdout}"
    );
    let run = haff_in(
        work.path(),
        &["run", config, "--out", "out", "--threads", "1"],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(
        &std::fs::read(work.path().join("out/summary.json")).expect("summary"),
    )
    .expect("json");
    assert_eq!(
        summary["trajectories"][0]["samples"].as_u64(),
        Some(expected)
    );
}

/// The largest resident set of the process `child` until it ends (`VmHWM` of
/// `/proc/<pid>/status`, a high-water mark, polled), in bytes, and its output.
fn run_measuring_peak(dir: &Path, args: &[&str]) -> (u64, Output) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn haff");
    let status_path = format!("/proc/{}/status", child.id());
    let mut peak_kib = 0u64;
    loop {
        if let Ok(status) = std::fs::read_to_string(&status_path) {
            if let Some(kib) = status
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            {
                peak_kib = peak_kib.max(kib);
            }
        }
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    (peak_kib * 1024, child.wait_with_output().expect("output"))
}

/// The "memory ~ X" of a check line, in bytes.
fn estimated_memory(check_stdout: &str) -> u64 {
    let text = check_stdout
        .split("memory ~ ")
        .nth(1)
        .unwrap_or_else(|| panic!("no memory estimate in {check_stdout}"));
    let mut words = text.split_whitespace();
    let value: f64 = words.next().expect("number").parse().expect("a number");
    let scale = match words.next().expect("unit") {
        "B" => 1.0,
        "KiB" => 1024.0,
        "MiB" => 1024.0 * 1024.0,
        "GiB" => 1024.0 * 1024.0 * 1024.0,
        other => panic!("unit {other}"),
    };
    (value * scale) as u64
}

/// The memory estimate of `haff check` bounds the peak resident memory of the run, measured by
/// the kernel, for an MD scene with every buffer the runner can allocate (MSD of all particles,
/// a2, the coarse grid, trajectory frames) and a DSMC sine scene with wide per-replica and
/// profile observables; and it is an estimate, not a blanket: within a factor 1.6 of the peak.
#[test]
fn memory_estimate_bounds_the_measured_peak() {
    if std::fs::read_to_string("/proc/self/status").is_err() {
        eprintln!("skipped: no /proc/self/status to measure the peak resident memory");
        return;
    }
    let scenes = [
        (
            "md.toml",
            r#"format_version = 2
kind = "md"
[md]
dim = 3
n_particles = 200000
packing_fraction = 0.01
alpha = 0.9
equilibration_collisions_per_particle = 0.2
run = { collisions_per_particle = 0.2 }
sampling = { every_collisions_per_particle = 0.1 }
observables = { msd = "all", a2 = true, homogeneity = true, coarse_grid = 32 }
[output.trajectory]
every_samples = 1
velocity = true
"#,
        ),
        (
            "dsmc.toml",
            r#"format_version = 2
kind = "dsmc"
[dsmc]
dim = 3
method = "sine"
alpha = 0.8
n_particles = 500000
replicas = 500
fit_from_tau = 0.2
run = { tau = 0.5 }
sampling = { every_tau = 0.01 }
sine = { layers = 500 }
"#,
        ),
    ];
    for (name, text) in scenes {
        let work = tempfile::tempdir().expect("tempdir");
        std::fs::write(work.path().join(name), text).expect("write");
        let check = haff_in(work.path(), &["check", name]);
        assert!(
            check.status.success(),
            "{}",
            String::from_utf8_lossy(&check.stderr)
        );
        let estimate = estimated_memory(&String::from_utf8_lossy(&check.stdout));
        let (peak, run) = run_measuring_peak(work.path(), &["run", name, "--out", "out"]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(peak > 0, "{name}: no peak measured");
        assert!(
            peak <= estimate,
            "{name}: measured peak {peak} B above the estimate {estimate} B"
        );
        assert!(
            (estimate as f64) <= 1.6 * peak as f64,
            "{name}: estimate {estimate} B far above the measured peak {peak} B"
        );
    }
}

/// SplitMix64 (the one implementation, in haff-numerics, re-exported by haff-dsmc): a small
/// deterministic generator for the end-to-end fuzz cases.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        haff_dsmc::rng::splitmix64(&mut self.0)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values a number or a whole value is replaced by (the edges of the format's types).
const EXTREMES: [&str; 22] = [
    "0",
    "-1",
    "1e308",
    "1e-320",
    "5e-324",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "18446744073709551616",
    "9223372036854775807",
    "100000001",
    "0.70001",
    "2.5",
    "\"x\"",
    "[]",
    "[0, 1]",
    "{}",
    "true",
    "1e6",
    "3",
];

/// One mutated text of a corpus file (half the time one of the `valid` ones): 1 to 3 of byte
/// flips, deletions, duplications, lines spliced from another corpus file, numbers or values
/// replaced by extreme ones.
fn mutate(rng: &mut SplitMix, corpus: &[String], valid: &[String]) -> String {
    let base = if rng.below(2) == 0 {
        &valid[rng.below(valid.len())]
    } else {
        &corpus[rng.below(corpus.len())]
    };
    let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
    for _ in 0..1 + rng.below(3) {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let at = rng.below(lines.len());
        match rng.below(6) {
            0 => {
                // Flip a bit of one byte (kept as text by lossy decoding).
                let mut bytes = lines[at].clone().into_bytes();
                if !bytes.is_empty() {
                    let i = rng.below(bytes.len());
                    bytes[i] ^= 1 << rng.below(8);
                }
                lines[at] = String::from_utf8_lossy(&bytes).into_owned();
            }
            1 => {
                lines.remove(at);
            }
            2 => {
                let copy = lines[at].clone();
                lines.insert(at, copy);
            }
            3 => {
                let other = &corpus[rng.below(corpus.len())];
                let other: Vec<&str> = other.lines().collect();
                if !other.is_empty() {
                    lines.insert(at, other[rng.below(other.len())].to_string());
                }
            }
            4 => {
                // Replace the value of a `key = value` line.
                if let Some((key, _)) = lines[at].split_once('=') {
                    lines[at] = format!("{key}= {}", EXTREMES[rng.below(EXTREMES.len())]);
                }
            }
            _ => {
                // Replace the first number of the line.
                let line = &lines[at];
                if let Some(start) = line.find(|c: char| c.is_ascii_digit()) {
                    let end = line[start..]
                        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '_'))
                        .map_or(line.len(), |e| start + e);
                    let value = EXTREMES[rng.below(EXTREMES.len())];
                    lines[at] = format!("{}{value}{}", &line[..start], &line[end..]);
                }
            }
        }
    }
    lines.join("\n") + "\n"
}

/// A few hundred mutated configs through `haff check`: no panic, a non-zero exit that names the
/// file for every failure, an `ok` line naming it for every success, and nothing written into
/// the working directory.
#[test]
fn check_survives_mutated_configs() {
    const CASES: usize = 300;
    let read = |dir: &str| -> Vec<String> {
        toml_files(dir)
            .iter()
            .map(|p| String::from_utf8_lossy(&std::fs::read(p).expect("read corpus")).into_owned())
            .collect()
    };
    let valid = read("tests/configs/good");
    let mut corpus = valid.clone();
    corpus.extend(read("tests/configs/bad"));
    corpus.extend(read("tests/fuzz/corpus"));
    let work = tempfile::tempdir().expect("tempdir");
    let mut rng = SplitMix(20_000_876);
    let (mut accepted, mut refused) = (0, 0);
    for case in 0..CASES {
        let name = format!("case_{case:03}.toml");
        let text = mutate(&mut rng, &corpus, &valid);
        std::fs::write(work.path().join(&name), &text).expect("write case");
        let before = snapshot(work.path());
        let out = haff_in(work.path(), &["check", &name]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            !panicked(&out),
            "haff check panicked on {name}:\n{text}\nstderr:\n{stderr}"
        );
        if out.status.success() {
            assert!(
                stdout.contains(&format!("{name}: ok: ")),
                "{name}: {stdout}"
            );
            accepted += 1;
        } else {
            assert!(
                stderr.contains(&format!("haff: error: {name}: ")),
                "{name}: the error must name the file:\n{text}\nstderr:\n{stderr}"
            );
            refused += 1;
        }
        assert_eq!(
            snapshot(work.path()),
            before,
            "haff check wrote into {name}'s folder"
        );
    }
    // Both outcomes occur, so the cases reach past the TOML parser.
    assert!(
        accepted >= 5 && refused >= 5,
        "{accepted} accepted, {refused} refused"
    );
}

/// `haff theory --intruder`: the gas's own particle as the intruder is self-diffusion
/// (`D0* = 4/(1+alpha)^2`, equipartition), an elastic mixture is in equipartition at any mass
/// and size ratio, and a bad key, value or combination exits non-zero naming it.
#[test]
fn theory_intruder_reduces_to_self_diffusion_and_refuses_bad_input() {
    let out = haff(&[
        "theory",
        "--dim",
        "2",
        "--alpha",
        "0.5,1",
        "--intruder",
        "mass_ratio=1",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    assert_eq!(json["schema"], "haff-theory-intruder/1");
    for row in json["rows"].as_array().expect("rows") {
        let alpha = row["alpha"].as_f64().unwrap();
        let expected = 4.0 / ((1.0 + alpha) * (1.0 + alpha));
        assert!((row["temperature_ratio"].as_f64().unwrap() - 1.0).abs() < 1e-12);
        assert!((row["d0_star_first_sonine"].as_f64().unwrap() - expected).abs() < 1e-12);
        assert!((row["self_diffusion_check"].as_f64().unwrap() - expected).abs() < 1e-15);
    }
    let out = haff(&[
        "theory",
        "--dim",
        "3",
        "--alpha",
        "1",
        "--intruder",
        "mass_ratio=16,size_ratio=0.5",
        "--format",
        "csv",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().nth(1).expect("a data line");
    let gamma: f64 = line.split(',').nth(2).unwrap().parse().unwrap();
    assert!((gamma - 1.0).abs() < 1e-9, "{line}");
    for (args, needle) in [
        (vec!["--intruder", "size_ratio=2"], "mass_ratio is missing"),
        (
            vec!["--intruder", "mass_ratio=2,mass=1"],
            "unknown key \"mass\"",
        ),
        (
            vec!["--intruder", "mass_ratio=0"],
            "mass_ratio = 0: allowed range is",
        ),
        (
            vec!["--intruder", "mass_ratio=2", "--phi", "0.1"],
            "cannot be used with",
        ),
        (
            vec!["--intruder", "mass_ratio=2", "--converged", "--terms", "1"],
            "--terms: 1 is out of range",
        ),
    ] {
        let mut all = vec!["theory", "--dim", "3", "--alpha", "0.9"];
        all.extend(args);
        let out = haff(&all);
        assert!(!out.status.success(), "{all:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{all:?}: {err}");
        assert!(!panicked(&out), "{err}");
    }
    // --converged: the elastic gas particle as intruder converges to the Chapman–Enskog value of
    // elastic spheres, 1.019 (Chapman & Cowling, 3rd ed., §10.51; three digits: band 5e-4), in
    // equipartition.
    let out = haff(&[
        "theory",
        "--dim",
        "3",
        "--alpha",
        "1",
        "--intruder",
        "mass_ratio=1",
        "--converged",
        "--terms",
        "8",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    let converged = json["rows"][0]["converged"]
        .as_array()
        .expect("converged rows");
    assert_eq!(converged.len(), 4);
    for c in converged {
        assert!(
            (c["temperature_ratio"].as_f64().unwrap() - 1.0).abs() < 1e-9,
            "{c}"
        );
        assert!((c["d0_star"].as_f64().unwrap() - 1.019).abs() < 5e-4, "{c}");
    }
}
