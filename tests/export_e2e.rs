//! `haff export`: the frames of an MD trajectory as extended XYZ and as a LAMMPS dump, read back
//! and compared, number for number, with the HDF5 file (positions, velocities, images, box,
//! time, step; disks padded with z = 0); the output is never overwritten without `--force`.

mod common;

use common::{haff, run_ok, run_one_file};
use haff_io::h5md::H5mdReader;
use std::path::Path;

/// A short MD run with a trajectory of positions, images and velocities.
fn trajectory_file(dir: &Path, dim: u32) -> std::path::PathBuf {
    let config = format!(
        r#"format_version = 2
kind = "md"
seed = 11
title = "export test"
[md]
dim = {dim}
n_particles = 60
packing_fraction = 0.05
alpha = [0.9]
trajectories = 1
equilibration_collisions_per_particle = 2
run = {{ collisions_per_particle = 6 }}
sampling = {{ every_collisions_per_particle = 1 }}
[md.observables]
temperature = true
[output]
dir = "out"
[output.trajectory]
every_samples = 2
position = true
velocity = true
"#
    );
    run_one_file(dir, &config)
}

fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .map(|w| {
            w.parse::<f64>()
                .unwrap_or_else(|_| panic!("{w:?} in {line:?}"))
        })
        .collect()
}

#[test]
fn xyz_and_lammps_dump_read_back_exactly() {
    for dim in [2u32, 3] {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = trajectory_file(dir.path(), dim);
        let reader = H5mdReader::open(&file).expect("open");
        let edges = reader.box_edges("all").expect("edges");
        let pos = reader
            .particle_frames("all", "position")
            .expect("positions");
        let vel = reader
            .particle_frames("all", "velocity")
            .expect("velocities");
        let img = reader.particle_frames_i32("all", "image").expect("images");
        let (d, n, frames) = (dim as usize, pos.n_particles, pos.len());
        assert!(frames >= 2, "{frames} frames");
        let file_arg = file.to_str().expect("utf-8 path");

        // Extended XYZ on standard output.
        let xyz = run_ok(dir.path(), &["export", file_arg, "--format", "xyz"]);
        let mut lines = xyz.lines();
        for k in 0..frames {
            assert_eq!(lines.next().expect("count"), n.to_string());
            let comment = lines.next().expect("comment");
            let lz = if d == 3 { edges[2] } else { 1.0 };
            let lattice = format!("Lattice=\"{} 0 0 0 {} 0 0 0 {lz}\"", edges[0], edges[1]);
            assert!(comment.starts_with(&lattice), "{comment}");
            assert!(
                comment.contains("Properties=species:S:1:pos:R:3:velo:R:3"),
                "{comment}"
            );
            assert!(
                comment.contains(&format!("Time={} ", pos.time[k])),
                "{comment}"
            );
            assert!(
                comment.contains(&format!("Step={} ", pos.step[k])),
                "{comment}"
            );
            assert!(comment.ends_with(if d == 3 {
                "pbc=\"T T T\""
            } else {
                "pbc=\"T T F\""
            }));
            for i in 0..n {
                let line = lines.next().expect("particle");
                let values = numbers(line.strip_prefix("A ").expect("species"));
                for c in 0..3 {
                    let (p, v) = if c < d {
                        (pos.frame(k)[i * d + c], vel.frame(k)[i * d + c])
                    } else {
                        (0.0, 0.0)
                    };
                    assert_eq!(values[c].to_bits(), p.to_bits(), "frame {k} particle {i}");
                    assert_eq!(
                        values[3 + c].to_bits(),
                        v.to_bits(),
                        "frame {k} particle {i}"
                    );
                }
            }
        }
        assert!(lines.next().is_none());

        // LAMMPS dump to a file; not replaced without --force.
        run_ok(
            dir.path(),
            &[
                "export",
                file_arg,
                "--format",
                "lammps-dump",
                "-o",
                "t.lammpstrj",
            ],
        );
        let again = haff(
            dir.path(),
            &[
                "export",
                file_arg,
                "--format",
                "lammps-dump",
                "-o",
                "t.lammpstrj",
            ],
        );
        assert!(!again.status.success());
        assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
        let dump = std::fs::read_to_string(dir.path().join("t.lammpstrj")).expect("dump");
        let mut lines = dump.lines();
        let expect =
            |lines: &mut std::str::Lines, text: &str| assert_eq!(lines.next().expect("line"), text);
        for k in 0..frames {
            expect(&mut lines, "ITEM: TIME");
            expect(&mut lines, &pos.time[k].to_string());
            expect(&mut lines, "ITEM: TIMESTEP");
            expect(&mut lines, &pos.step[k].to_string());
            expect(&mut lines, "ITEM: NUMBER OF ATOMS");
            expect(&mut lines, &n.to_string());
            if d == 3 {
                expect(&mut lines, "ITEM: BOX BOUNDS pp pp pp");
                expect(&mut lines, &format!("0 {}", edges[0]));
                expect(&mut lines, &format!("0 {}", edges[1]));
                expect(&mut lines, &format!("0 {}", edges[2]));
            } else {
                expect(&mut lines, "ITEM: BOX BOUNDS pp pp ff");
                expect(&mut lines, &format!("0 {}", edges[0]));
                expect(&mut lines, &format!("0 {}", edges[1]));
                expect(&mut lines, "-0.5 0.5");
            }
            expect(&mut lines, "ITEM: ATOMS id type x y z vx vy vz ix iy iz");
            for i in 0..n {
                let values = numbers(lines.next().expect("atom"));
                assert_eq!(values[0], (i + 1) as f64);
                assert_eq!(values[1], 1.0);
                for c in 0..3 {
                    let (p, v, m) = if c < d {
                        (
                            pos.frame(k)[i * d + c],
                            vel.frame(k)[i * d + c],
                            img.frame(k)[i * d + c],
                        )
                    } else {
                        (0.0, 0.0, 0)
                    };
                    assert_eq!(
                        values[2 + c].to_bits(),
                        p.to_bits(),
                        "frame {k} particle {i}"
                    );
                    assert_eq!(
                        values[5 + c].to_bits(),
                        v.to_bits(),
                        "frame {k} particle {i}"
                    );
                    assert_eq!(values[8 + c], f64::from(m), "frame {k} particle {i}");
                }
            }
        }
        assert!(lines.next().is_none());
        assert!(!dir.path().join("t.partial").exists());
    }
}

#[test]
fn bad_format_and_files_without_frames_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = haff(dir.path(), &["export", "x.h5", "--format", "pdb"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--format") && stderr.contains("xyz, lammps-dump"),
        "{stderr}"
    );
    let out = haff(dir.path(), &["export", "missing.h5", "--format", "xyz"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.h5"));
}
