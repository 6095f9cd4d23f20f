//! End-to-end tests of checkpoints and starts from a frame, driving the `haff` binary:
//!
//! - a run SIGKILLed after its first checkpoint and resumed with `--resume` writes the same
//!   bytes as an uninterrupted run; a refused checkpoint (garbage) is reported naming its file
//!   and that trajectory restarts from the beginning, with the same bytes too; no `.partial`,
//!   `.ckpt` or `.tmp` file remains;
//! - `[md.start]` from a frame of an earlier file starts from exactly that frame's positions
//!   and velocities (its temperature is the frame's), and a crafted file with an overlapping
//!   pair is refused naming the pair.

mod common;

use std::path::Path;
use std::time::Instant;

use common::{h5_files, haff, kill_at_first_checkpoint, run_ok};
use haff_io::h5md::{H5mdReader, H5mdWriter, ParticleFields, RunInfo};

/// Two trajectories of several seconds each (cooling with rescales, frames, MSD and the
/// homogeneity grid in the buffered state), checkpointed every 0.3 s of wall time.
const SCENE: &str = r#"
format_version = 1
kind = "md"
seed = 5
[md]
dim = 2
n_particles = 4000
packing_fraction = 0.2
alpha = [0.9, 0.95]
equilibration_collisions_per_particle = 2
run = { collisions_per_particle = 400 }
# 160000 collisions between samples: more than one wall-clock chunk (1e5 collisions), so
# checkpoints fall both between samples and inside a sampling interval.
sampling = { every_tau = 40.0 }
observables = { msd = "all", a2 = true, homogeneity = true, momentum = true }
[output]
checkpoint_seconds = 0.3
trajectory = { every_samples = 2, velocity = true }
"#;

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".partial") || n.ends_with(".ckpt") || n.ends_with(".tmp"))
        .collect()
}

#[test]
fn killed_and_resumed_run_gives_the_same_bytes() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), SCENE).expect("write scene");
    let started = Instant::now();
    run_ok(
        dir.path(),
        &["run", "scene.toml", "--out", "a", "--threads", "2"],
    );
    eprintln!(
        "uninterrupted run: {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let a = h5_files(&dir.path().join("a"));
    assert_eq!(a.len(), 2);
    assert!(leftovers(&dir.path().join("a")).is_empty());

    // Run B, killed with SIGKILL as soon as its first checkpoint is in place.
    let first = kill_at_first_checkpoint(dir.path(), "b", "2");
    let b_dir = dir.path().join("b");
    // The other trajectory's checkpoint, if it has none yet, is garbage: refused and restarted.
    let other = a
        .iter()
        .map(|p| format!("{}.ckpt", p.file_name().expect("name").to_string_lossy()))
        .find(|n| *n != first)
        .expect("two trajectories");
    let garbage = b_dir.join(&other);
    if !garbage.exists() {
        std::fs::write(&garbage, b"HAFFCKPT this is not a checkpoint").expect("write garbage");
    } else {
        // Flip one byte of its real checkpoint: the checksum refuses it.
        let mut bytes = std::fs::read(&garbage).expect("read");
        let mid = bytes.len() / 2;
        bytes[mid] ^= 0x40;
        std::fs::write(&garbage, bytes).expect("write");
    }

    let out = haff(dir.path(), &["run", "scene.toml", "--out", "b", "--resume"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "resume failed:\n{stderr}");
    assert!(
        stderr.contains(first.trim_end_matches(".ckpt"))
            && stderr.contains("resumed from its checkpoint"),
        "{stderr}"
    );
    assert!(
        stderr.contains("warning: checkpoint") && stderr.contains(&other),
        "the refused checkpoint is not reported:\n{stderr}"
    );
    let b = h5_files(&b_dir);
    assert_eq!(b.len(), 2);
    for (fa, fb) in a.iter().zip(&b) {
        assert_eq!(fa.file_name(), fb.file_name());
        assert!(
            std::fs::read(fa).expect("read") == std::fs::read(fb).expect("read"),
            "{} differs between the uninterrupted and the resumed run",
            fb.display()
        );
    }
    assert!(leftovers(&b_dir).is_empty(), "{:?}", leftovers(&b_dir));
    // The resumed trajectory's cost counts the segment before the kill too: its checkpoint
    // was written after at least one checkpoint interval (0.3 s) of wall time. (Regression:
    // the cost covered only the segment after the resume.)
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(b_dir.join("summary.json")).expect("summary"),
    )
    .expect("json");
    let resumed = first.trim_end_matches(".ckpt");
    let record = summary["trajectories"]
        .as_array()
        .expect("trajectories")
        .iter()
        .find(|t| t["file"].as_str().is_some_and(|f| f.ends_with(resumed)))
        .expect("the resumed trajectory");
    let wall = record["wall_seconds"].as_f64().expect("wall_seconds");
    assert!(
        wall >= 0.3,
        "{resumed}: wall_seconds {wall} < the checkpoint interval"
    );
    // The files hold what the scene asked for: frames with velocities, and rescales happened
    // (T fell by more than the rescale threshold's factor 100).
    let reader = H5mdReader::open(&a[0]).expect("open");
    let frames = reader.particle_frames("all", "velocity").expect("frames");
    assert!(frames.len() >= 2);
    let t = reader.observable("temperature").expect("T");
    assert!(t.row(t.len() - 1)[0] < 1e-2, "no rescale happened");
}

const SHORT: &str = r#"
format_version = 1
kind = "md"
seed = 9
[md]
dim = 2
n_particles = 500
packing_fraction = 0.1
alpha = 0.9
run = { collisions_per_particle = 6 }
sampling = { every_tau = 1.0 }
[output]
trajectory = { every_samples = 2, velocity = true }
"#;

#[test]
fn start_from_a_frame_of_an_earlier_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("first.toml"), SHORT).expect("write");
    run_ok(dir.path(), &["run", "first.toml", "--out", "first"]);
    let earlier = h5_files(&dir.path().join("first"))[0].clone();
    let reader = H5mdReader::open(&earlier).expect("open");
    let pos = reader.particle_frames("all", "position").expect("pos");
    let vel = reader.particle_frames("all", "velocity").expect("vel");
    assert!(pos.len() >= 3);
    let frame = 2;
    // The frame's temperature, T = m <|v|^2> / d, from its velocities.
    let v = vel.frame(frame);
    let t_frame = v.iter().map(|x| x * x).sum::<f64>() / 500.0 / 2.0;
    assert!(t_frame < 0.99, "the frame is of a cooled gas: {t_frame}");

    let second = SHORT.replace("seed = 9", "seed = 10")
        + &format!(
            "[md.start]\nfrom = \"{}\"\nframe = {frame}\n",
            earlier.display()
        );
    std::fs::write(dir.path().join("second.toml"), &second).expect("write");
    run_ok(dir.path(), &["check", "second.toml"]);
    run_ok(dir.path(), &["run", "second.toml", "--out", "second"]);
    let started = h5_files(&dir.path().join("second"))[0].clone();
    let r2 = H5mdReader::open(&started).expect("open");
    assert_eq!(r2.parameter_i64("start_frame").expect("start_frame"), 2);
    let t = r2.observable("temperature").expect("T");
    assert!(
        (t.row(0)[0] / t_frame - 1.0).abs() < 1e-12,
        "start temperature {} vs the frame's {t_frame}",
        t.row(0)[0]
    );
    let p2 = r2.particle_frames("all", "position").expect("pos");
    let v2 = r2.particle_frames("all", "velocity").expect("vel");
    assert_eq!(v2.frame(0), vel.frame(frame), "velocities as saved");
    assert_eq!(p2.frame(0), pos.frame(frame), "positions as saved");

    // A bad frame index is refused by the check, naming the key and the allowed range.
    let beyond = second.replace(&format!("frame = {frame}"), "frame = 999");
    std::fs::write(dir.path().join("beyond.toml"), beyond).expect("write");
    let out = haff(dir.path(), &["check", "beyond.toml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("md.start.frame = 999: allowed: 0 <= frame <"),
        "{stderr}"
    );

    // A crafted start file whose particles 3 and 7 overlap (0.5 sigma apart).
    let crafted = dir.path().join("crafted.h5");
    {
        let box_side = reader.box_edges("all").expect("edges")[0];
        let w = H5mdWriter::create(
            &crafted,
            &RunInfo {
                author: "test",
                creator_version: "test",
                config_text: "",
                seed: 0,
            },
        )
        .expect("create");
        let mut p = w
            .add_particles("all", &[box_side, box_side], ParticleFields::ALL, 500)
            .expect("particles");
        let mut positions = pos.frame(frame).to_vec();
        positions[14] = positions[6] + 0.5;
        positions[15] = positions[7];
        let images = vec![0i32; 1000];
        p.append_frame(
            0,
            0.0,
            Some(&positions),
            Some(&images),
            Some(vel.frame(frame)),
        )
        .expect("frame");
        drop(p);
        w.finish().expect("finish");
    }
    let bad =
        SHORT.to_string() + &format!("[md.start]\nfrom = \"{}\"\nframe = 0\n", crafted.display());
    std::fs::write(dir.path().join("bad.toml"), bad).expect("write");
    let out = haff(dir.path(), &["run", "bad.toml", "--out", "bad"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "an overlapping start was accepted");
    assert!(
        stderr.contains("particles 3 and 7 overlap") && stderr.contains("0.5"),
        "{stderr}"
    );
}
