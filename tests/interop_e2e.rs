//! Files other tools open: the two Python blocks of README.md "Opening the files in other
//! tools", taken from the README itself (by their `<!-- tested by tests/interop_e2e.rs: NAME -->`
//! markers, so README and test cannot drift), run on short MD trajectories and compared, frame
//! by frame, with haff's own reader (`haff_io::h5md::H5mdReader`):
//! - `mdanalysis`: MDAnalysis opens a 3D file; positions, velocities and the box come back as
//!   float32, so each must be the f64 value rounded to float32: within the unit roundoff
//!   u = 2^-24 relative (half a float32 ulp; round-to-nearest gives at most that); time (float64
//!   in MDAnalysis) and step are exact.
//! - `h5py-frame`: the five-line h5py recipe on a 2D file, for every frame: all float64, exact.
//!
//! MDAnalysis, h5py and numpy are installed by `./scripts/setup` (scripts/requirements.txt):
//! without them the test fails, it never skips.

mod common;

use common::run_one_file;
use haff_io::h5md::{Frames, H5mdReader};
use std::path::{Path, PathBuf};
use std::process::Command;

const README: &str = include_str!("../README.md");

/// The unit roundoff of float32 (round to nearest): |fl(x) - x| <= U32 |x|.
const U32: f64 = 1.0 / (1u64 << 24) as f64;

/// The code of the ```python block that follows `<!-- tested by tests/interop_e2e.rs: NAME -->`.
fn readme_block(name: &str) -> String {
    let marker = format!("<!-- tested by tests/interop_e2e.rs: {name} -->");
    let at = README
        .find(&marker)
        .unwrap_or_else(|| panic!("README.md has no marker {marker}"));
    let rest = &README[at + marker.len()..];
    let start = rest
        .find("```python\n")
        .unwrap_or_else(|| panic!("no ```python block after {marker}"))
        + "```python\n".len();
    assert!(
        rest[..start].trim_start().starts_with("```python"),
        "the block must follow {marker} directly"
    );
    let len = rest[start..]
        .find("\n```")
        .unwrap_or_else(|| panic!("the block after {marker} is not closed"));
    rest[start..start + len + 1].to_owned()
}

/// Fails (never skips) when python3 cannot import `modules`.
fn require_python(modules: &str) {
    let probe = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output();
    match probe {
        Err(e) => panic!("python3 is missing ({e}): run ./scripts/setup"),
        Ok(out) if !out.status.success() => panic!(
            "python3 cannot import {modules}: run ./scripts/setup (it installs \
             scripts/requirements.txt)\n{}",
            String::from_utf8_lossy(&out.stderr)
        ),
        Ok(_) => {}
    }
}

/// Runs `code` with python3 and `args`; returns stdout.
fn python(code: &str, args: &[&str]) -> String {
    let out = Command::new("python3")
        .arg("-c")
        .arg(code)
        .args(args)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "python3 failed: {:?}\ncode:\n{code}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A short MD run of `dim`-dimensional particles with positions and velocities in every frame,
/// and the end-of-run speed histogram `[output.speed_histogram]` if `histogram`.
fn trajectory_file(dir: &Path, dim: u32, histogram: bool) -> PathBuf {
    let histogram = if histogram {
        "[output.speed_histogram]\nfrom_tau = 0\n"
    } else {
        ""
    };
    let config = format!(
        r#"format_version = 2
kind = "md"
seed = 5
title = "interop test"
[md]
dim = {dim}
n_particles = 50
packing_fraction = 0.05
alpha = [0.8]
trajectories = 1
equilibration_collisions_per_particle = 2
run = {{ collisions_per_particle = 5 }}
sampling = {{ every_collisions_per_particle = 1 }}
[md.observables]
temperature = true
[output]
dir = "out"
[output.trajectory]
every_samples = 1
position = true
velocity = true
{histogram}"#
    );
    run_one_file(dir, &config)
}

/// The numbers after `key` on the line that starts with it.
fn numbers(line: &str, key: &str) -> Vec<f64> {
    let rest = line
        .strip_prefix(key)
        .unwrap_or_else(|| panic!("expected {key:?}, got {line:?}"));
    rest.split_whitespace()
        .map(|w| {
            w.parse::<f64>()
                .unwrap_or_else(|_| panic!("{w:?} in {line:?}"))
        })
        .collect()
}

/// Asserts that each of `got` is the float32 rounding of the f64 in `want` (within U32 |x|).
fn assert_f32_of(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= U32 * w.abs(),
            "{what}[{i}]: MDAnalysis {g:e}, haff {w:e}: off by {:.2} u (allowed: 1 u = 2^-24 \
             relative, float32 rounding)",
            (g - w).abs() / (U32 * w.abs())
        );
    }
}

fn frames(r: &H5mdReader, field: &str) -> Frames<f64> {
    r.particle_frames("all", field).expect(field)
}

#[test]
fn mdanalysis_opens_3d_trajectories_as_the_readme_says() {
    require_python("MDAnalysis, h5py, numpy");
    let dir = tempfile::tempdir().expect("tempdir");
    // With the histogram: its one-row elements must not stop MDAnalysis, which reads every
    // `/observables/*/value` at each frame's index (haff_io::h5md, "Other tools").
    let file = trajectory_file(dir.path(), 3, true);
    let r = H5mdReader::open(&file).expect("open");
    let (pos, vel) = (frames(&r, "position"), frames(&r, "velocity"));
    let edges = r.box_edges("all").expect("edges");
    let n_frames = pos.len();
    let hist = r
        .series("speed_histogram", "counts")
        .expect("the histogram");
    assert_eq!(hist.len(), 1, "one row, fewer than the {n_frames} frames");
    assert!(n_frames >= 4, "{n_frames} frames");
    assert_ne!(pos.frame(0), pos.frame(n_frames - 1), "the particles move");

    // The README's block, then a dump of what it opened; repr() round-trips a float exactly.
    let dump = r#"
print("frames", len(u.trajectory))
for ts in u.trajectory:
    print("frame", ts.frame)
    print("time", repr(float(ts.time)))
    print("step", int(ts.data["step"]))
    print("box", *map(repr, ts.dimensions.tolist()))
    print("pos", *map(repr, ts.positions.ravel().tolist()))
    print("vel", *map(repr, ts.velocities.ravel().tolist()))
"#;
    let code = readme_block("mdanalysis") + dump;
    let out = python(&code, &[file.to_str().expect("utf-8 path")]);
    let mut lines = out.lines().filter(|l| !l.is_empty());
    let mut next = |key: &str| numbers(lines.next().expect(key), key);
    assert_eq!(next("frames "), [n_frames as f64], "frame count");
    for k in 0..n_frames {
        assert_eq!(next("frame "), [k as f64]);
        let t = next("time ");
        assert_eq!(t[0].to_bits(), pos.time[k].to_bits(), "frame {k}: time");
        assert_eq!(next("step "), [pos.step[k] as f64], "frame {k}: step");
        let bx = next("box ");
        assert_f32_of(&bx[..3], &edges, &format!("frame {k}: box edges"));
        assert_eq!(bx[3..], [90.0; 3], "frame {k}: box angles");
        assert_f32_of(
            &next("pos "),
            pos.frame(k),
            &format!("frame {k}: positions"),
        );
        assert_f32_of(
            &next("vel "),
            vel.frame(k),
            &format!("frame {k}: velocities"),
        );
    }
    assert_eq!(lines.next(), None, "unexpected output");
}

#[test]
fn h5py_recipe_reads_2d_frames_as_the_readme_says() {
    require_python("h5py, numpy");
    let recipe = readme_block("h5py-frame");
    assert_eq!(
        recipe.lines().count(),
        5,
        "the README promises five lines:\n{recipe}"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let file = trajectory_file(dir.path(), 2, false);
    let r = H5mdReader::open(&file).expect("open");
    let (pos, vel) = (frames(&r, "position"), frames(&r, "velocity"));
    let edges = r.box_edges("all").expect("edges");
    assert_eq!(edges.len(), 2);
    assert!(pos.len() >= 4, "{} frames", pos.len());
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();

    let dump = r#"
print("time", repr(float(t)))
print("box", *map(repr, box.tolist()))
print("pos", *map(repr, pos.ravel().tolist()))
print("vel", *map(repr, vel.ravel().tolist()))
"#;
    let code = recipe + dump;
    let path = file.to_str().expect("utf-8 path");
    for k in 0..pos.len() {
        let out = python(&code, &[path, &k.to_string()]);
        let mut lines = out.lines();
        let mut next = |key: &str| numbers(lines.next().expect(key), key);
        assert_eq!(
            bits(&next("time ")),
            bits(&[pos.time[k]]),
            "frame {k}: time"
        );
        assert_eq!(bits(&next("box ")), bits(&edges), "frame {k}: box");
        assert_eq!(
            bits(&next("pos ")),
            bits(pos.frame(k)),
            "frame {k}: positions"
        );
        assert_eq!(
            bits(&next("vel ")),
            bits(vel.frame(k)),
            "frame {k}: velocities"
        );
    }
}
