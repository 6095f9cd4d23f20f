//! `scripts/snapshot.py`: pictures and movies of MD trajectories.
//!
//! - Files with known positions and velocities (written with haff's own H5MD writer): every disk
//!   is painted where its data coordinates say (the box corners' pixels are in the PNG's text
//!   chunk `haff:box_pixels`, and the box frame is checked to be drawn there), with diameter
//!   sigma (a pixel 0.35 sigma from the centre is painted, one 0.65 sigma away is background),
//!   wrapped into the box, a disk across an edge drawn on both sides; its colour is the colour
//!   map at c = |v|/v0 with v0 = sqrt(2T/m) computed here from the definition, or at the cell's
//!   packing fraction on the stated grid; spheres projected along z (the highest on top) or
//!   cut to a slab.
//! - Short 2D and 3D runs of `haff run`: a PNG of each colouring decodes, has the requested size
//!   and is not uniform; `--movie` writes an MP4 with as many frames as the file (ffprobe).
//! - Bad `--frame`, `--colour`, a file without velocities for `--colour speed` are refused by
//!   name with a non-zero exit; an existing output is not replaced without `--force`.
//!
//! Needs python3 with numpy, h5py, matplotlib and Debian's ffmpeg: `./scripts/setup`. A missing
//! ffmpeg fails the test (it does not skip).

mod common;

use common::run_one_file;
use haff_io::h5md::{H5mdReader, H5mdWriter, ParticleFields, RunInfo};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn snapshot(dir: &Path, args: &[&str]) -> Output {
    Command::new("python3")
        .arg(repo_root().join("scripts/snapshot.py"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("python3 runs (run ./scripts/setup)")
}

fn snapshot_ok(dir: &Path, args: &[&str]) -> String {
    let out = snapshot(dir, args);
    assert!(
        out.status.success(),
        "snapshot.py {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn require_ffmpeg() {
    for tool in ["ffmpeg", "ffprobe"] {
        let ok = Command::new(tool)
            .arg("-version")
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        assert!(
            ok,
            "{tool} not found: run ./scripts/setup (it installs Debian's ffmpeg)"
        );
    }
}

/// A short MD run with positions and velocities every other sample; returns the file.
fn run_scene(dir: &Path, dim: u32) -> PathBuf {
    let config = format!(
        r#"format_version = 2
kind = "md"
seed = 12
[md]
dim = {dim}
n_particles = 120
packing_fraction = 0.1
alpha = [0.8]
equilibration_collisions_per_particle = 2
run = {{ collisions_per_particle = 8 }}
sampling = {{ every_collisions_per_particle = 1 }}
[output]
dir = "out"
[output.trajectory]
every_samples = 2
velocity = true
"#
    );
    run_one_file(dir, &config)
}

/// A one-frame file with the given box, positions and (optionally) velocities.
fn known_file(path: &Path, edges: &[f64], position: &[f64], velocity: Option<&[f64]>) {
    let info = RunInfo {
        author: "test",
        creator_version: "test",
        config_text: "",
        seed: 0,
    };
    let w = H5mdWriter::create(path, &info).expect("create");
    let n = position.len() / edges.len();
    let fields = ParticleFields {
        position: true,
        image: false,
        velocity: velocity.is_some(),
    };
    let mut p = w.add_particles("all", edges, fields, n).expect("particles");
    p.append_frame(0, 0.0, Some(position), None, velocity)
        .expect("frame");
    drop(p);
    w.finish().expect("finish");
}

/// Probes a PNG (python3 with Pillow, matplotlib's colour maps): prints
/// `size W H`, `colours K` (distinct RGB values), `dark K` (pixels with every channel below
/// 0.2), `meta KEY VALUE` per text chunk and, per probe
/// `x y` in data units, `probe R G B` of the pixel containing that point (0..1; pixel edges at
/// whole coordinates from the top-left corner), plus per extra argument
/// `cmap NAME VALUE` the colour map's RGB at VALUE: `expect R G B`.
const PROBE: &str = r#"
import sys
import numpy as np
from PIL import Image
path = sys.argv[1]
png = Image.open(path)
img = np.asarray(png.convert("RGB"), dtype=float) / 255.0
h, w = img.shape[:2]
print("size", w, h)
print("colours", len(np.unique((img * 255).round().astype(int).reshape(-1, 3), axis=0)))
print("dark", int(np.sum(img.max(axis=2) < 0.2)))
text = png.text
for k, v in text.items():
    print("meta", k, v.replace(" ", ","))
x0, y0, x1, y1 = map(float, text["haff:box_pixels"].split())
lx, ly = map(float, sys.argv[2].split(","))
args = sys.argv[3:]
i = 0
while i < len(args):
    if args[i] == "cmap":
        import matplotlib
        r, g, b, _ = matplotlib.colormaps[args[i + 1]](float(args[i + 2]))
        print("expect", r, g, b)
        i += 3
    else:
        x, y = float(args[i]), float(args[i + 1])
        col = x0 + (x1 - x0) * x / lx
        row = y0 + (y1 - y0) * y / ly
        r, g, b = img[int(np.floor(row)), int(np.floor(col))]
        print("probe", r, g, b)
        i += 2
"#;

struct Probe {
    size: (usize, usize),
    colours: usize,
    dark: usize,
    meta: Vec<(String, String)>,
    probes: Vec<[f64; 3]>,
    expect: Vec<[f64; 3]>,
}

impl Probe {
    fn meta(&self, key: &str) -> &str {
        &self
            .meta
            .iter()
            .find(|(k, _)| k == key)
            .unwrap_or_else(|| panic!("PNG text chunk {key} missing: {:?}", self.meta))
            .1
    }
}

fn probe(png: &Path, edges: (f64, f64), args: &[String]) -> Probe {
    let out = Command::new("python3")
        .arg("-c")
        .arg(PROBE)
        .arg(png)
        .arg(format!("{},{}", edges.0, edges.1))
        .args(args)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "probe of {}: {}",
        png.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let mut p = Probe {
        size: (0, 0),
        colours: 0,
        dark: 0,
        meta: Vec::new(),
        probes: Vec::new(),
        expect: Vec::new(),
    };
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let rgb =
            |w: &[&str]| -> [f64; 3] { [1, 2, 3].map(|i| w[i].parse::<f64>().expect("number")) };
        match w[0] {
            "size" => p.size = (w[1].parse().expect("w"), w[2].parse().expect("h")),
            "colours" => p.colours = w[1].parse().expect("colours"),
            "dark" => p.dark = w[1].parse().expect("dark"),
            "meta" => p
                .meta
                .push((w[1].to_string(), w[2..].join(" ").replace(',', " "))),
            "probe" => p.probes.push(rgb(&w)),
            "expect" => p.expect.push(rgb(&w)),
            other => panic!("probe output {other}"),
        }
    }
    p
}

fn is_white(c: [f64; 3]) -> bool {
    c.iter().all(|v| *v > 0.97)
}

fn is_dark(c: [f64; 3]) -> bool {
    c.iter().all(|v| *v < 0.5)
}

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    // PNG quantisation is 1/255; the centre of a disk is drawn without antialiasing blend.
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 0.02)
}

fn points(list: &[(f64, f64)]) -> Vec<String> {
    list.iter()
        .flat_map(|(x, y)| [x.to_string(), y.to_string()])
        .collect()
}

/// Three disks in a 10 x 10 box: A inside, B across the left edge (x = 0.3, its copy at 10.3
/// is drawn at the right edge), C given outside the box (-17, 22): drawn wrapped at (3, 2).
#[test]
fn disks_are_drawn_to_scale_where_and_in_the_colour_the_data_say() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let (l, sigma) = (10.0, 1.0);
    let pos = [2.5, 7.5, 0.3, 5.0, -17.0, 22.0];
    let vel = [1.0, 0.0, -1.0, 0.0, 0.0, 0.0];
    known_file(&d.join("disks.h5"), &[l, l], &pos, Some(&vel));
    // T = m sum |v|^2 / (d N) = 2 / 6; v0 = sqrt(2 T / m); c = |v| / v0.
    let v0 = (2.0 * 2.0 / 6.0_f64).sqrt();
    let c = [1.0 / v0, 1.0 / v0, 0.0];
    snapshot_ok(d, &["disks.h5", "--frame", "0", "-o", "speed.png"]);
    // Density on a 2 x 2 grid of 5 x 5 cells: A and B share cell (0, 1), C is alone in (0, 0);
    // phi = count (pi/4) / 25, the colour scale runs from 0 to the largest value.
    snapshot_ok(
        d,
        &[
            "disks.h5",
            "--colour",
            "density",
            "--grid",
            "2",
            "-o",
            "density.png",
        ],
    );
    let inside = 0.35 * sigma;
    let outside = 0.65 * sigma;
    let mut probes = vec![(2.5, 7.5), (0.3, 5.0), (3.0, 2.0)]; // A, B, C (wrapped)
    probes.push((9.9, 5.0)); // B's periodic copy: 0.4 sigma from its centre at x = 10.3
    for (x, y) in [(2.5, 7.5), (3.0, 2.0)] {
        for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            probes.push((x + dx * inside, y + dy * inside));
        }
        for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            probes.push((x + dx * outside, y + dy * outside));
        }
    }
    probes.push((9.4, 5.0)); // 0.9 sigma left of B's copy: background
    probes.push((5.0, 5.0)); // empty middle of the box
    probes.push((5.0, 0.0)); // the box frame, bottom edge
    probes.push((0.0, 8.7)); // the box frame, left edge (no disk there)

    let mut args = points(&probes);
    for ci in c {
        args.extend(["cmap".into(), "viridis".into(), (ci / 2.5).to_string()]);
    }
    let s = probe(&d.join("speed.png"), (l, l), &args);
    assert_eq!(s.meta("haff:drawn_circles"), "4", "3 disks and B's copy");
    let (a, b, cc, copy) = (s.probes[0], s.probes[1], s.probes[2], s.probes[3]);
    assert!(
        close(a, s.expect[0]),
        "A {a:?} vs viridis(c/2.5) {:?}",
        s.expect[0]
    );
    assert!(close(b, s.expect[1]), "B {b:?} vs {:?}", s.expect[1]);
    assert!(
        close(cc, s.expect[2]),
        "C (wrapped) {cc:?} vs {:?}",
        s.expect[2]
    );
    assert!(
        close(copy, s.expect[1]),
        "B's copy {copy:?} vs {:?}",
        s.expect[1]
    );
    for (i, p) in s.probes[4..20].iter().enumerate() {
        let disk = i / 8;
        if i % 8 < 4 {
            assert!(
                !is_white(*p),
                "disk {disk}: 0.35 sigma from the centre is painted: {p:?}"
            );
        } else {
            assert!(
                is_white(*p),
                "disk {disk}: 0.65 sigma from the centre is background: {p:?}"
            );
        }
    }
    assert!(
        is_white(s.probes[20]),
        "left of B's copy: {:?}",
        s.probes[20]
    );
    assert!(is_white(s.probes[21]), "middle: {:?}", s.probes[21]);
    assert!(is_dark(s.probes[22]), "frame bottom: {:?}", s.probes[22]);
    assert!(is_dark(s.probes[23]), "frame left: {:?}", s.probes[23]);

    let phi_ab = 2.0 * std::f64::consts::FRAC_PI_4 / 25.0;
    let phi_c = std::f64::consts::FRAC_PI_4 / 25.0;
    let mut args = points(&probes[..3]);
    for phi in [phi_ab, phi_ab, phi_c] {
        args.extend(["cmap".into(), "plasma".into(), (phi / phi_ab).to_string()]);
    }
    let dens = probe(&d.join("density.png"), (l, l), &args);
    for k in 0..3 {
        assert!(
            close(dens.probes[k], dens.expect[k]),
            "density colour of disk {k}: {:?} vs {:?}",
            dens.probes[k],
            dens.expect[k]
        );
    }

    // A file without velocities: --colour speed names the missing dataset; density works.
    known_file(&d.join("novel.h5"), &[l, l], &pos, None);
    let out = snapshot(d, &["novel.h5", "-o", "x.png"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--colour speed") && err.contains("velocity"),
        "{err}"
    );
    assert!(!d.join("x.png").exists());
    let out = snapshot(
        d,
        &["novel.h5", "--colour", "density", "--flow", "-o", "x.png"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--flow") && err.contains("velocity"), "{err}");
    assert!(!d.join("x.png").exists());
}

/// Two spheres on one vertical line in a 10^3 box: the projection shows the higher one (z = 8,
/// at rest), the slab 0 <= z < 5 only the lower one (moving).
#[test]
fn spheres_are_projected_with_the_highest_on_top_or_cut_to_a_slab() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let l = 10.0;
    let pos = [5.0, 5.0, 2.0, 5.0, 5.0, 8.0, 2.0, 2.0, 6.0];
    let vel = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    known_file(&d.join("spheres.h5"), &[l, l, l], &pos, Some(&vel));
    let v0 = (2.0 * 1.0 / 9.0_f64).sqrt();
    snapshot_ok(d, &["spheres.h5", "-o", "proj.png"]);
    snapshot_ok(d, &["spheres.h5", "--slab", "0:5", "-o", "slab.png"]);
    let probes = points(&[(5.0, 5.0), (2.0, 2.0)]);
    let mut args = probes.clone();
    args.extend(["cmap".into(), "viridis".into(), "0".into()]);
    let p = probe(&d.join("proj.png"), (l, l), &args);
    assert_eq!(p.meta("haff:drawn_circles"), "3");
    assert!(
        close(p.probes[0], p.expect[0]),
        "top sphere at rest: {:?}",
        p.probes[0]
    );
    assert!(
        close(p.probes[1], p.expect[0]),
        "third sphere: {:?}",
        p.probes[1]
    );
    let mut args = probes;
    args.extend([
        "cmap".into(),
        "viridis".into(),
        (1.0 / v0 / 2.5).to_string(),
    ]);
    let s = probe(&d.join("slab.png"), (l, l), &args);
    assert_eq!(s.meta("haff:drawn_circles"), "1");
    assert!(
        close(s.probes[0], s.expect[0]),
        "lower sphere: {:?}",
        s.probes[0]
    );
    assert!(
        is_white(s.probes[1]),
        "z = 6 is outside the slab: {:?}",
        s.probes[1]
    );
    let out = snapshot(d, &["spheres.h5", "--slab", "4:2", "-o", "bad.png"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--slab '4:2'") && err.contains("Z0 < Z1 <= 10"),
        "{err}"
    );
}

fn mp4_frames(path: &Path) -> usize {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=nb_read_frames",
            "-of",
            "csv=p=0",
        ])
        .arg(path)
        .output()
        .expect("ffprobe runs (run ./scripts/setup)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .expect("frame count")
}

#[test]
fn disk_runs_give_pictures_and_movies_and_bad_arguments_are_refused() {
    runs_give_pictures_and_movies_and_bad_arguments_are_refused(2);
}

#[test]
fn sphere_runs_give_pictures_and_movies_and_bad_arguments_are_refused() {
    runs_give_pictures_and_movies_and_bad_arguments_are_refused(3);
}

fn runs_give_pictures_and_movies_and_bad_arguments_are_refused(dim: u32) {
    require_ffmpeg();
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let file = run_scene(d, dim);
    let frames = H5mdReader::open(&file)
        .expect("open")
        .particle_frames("all", "position")
        .expect("positions")
        .len();
    assert!(frames >= 4, "{frames} frames");
    let f = file.to_str().expect("utf-8 path");
    let colour = if dim == 2 { "speed" } else { "density" };
    let other = "density";
    // Both colourings, 400 x even pixels at --size 4 --dpi 100.
    // Spheres: density here, speed in the projection test above.
    let mut pictures = vec![(colour, "a.png", false)];
    if dim == 2 {
        pictures.push((other, "b.png", false));
        pictures.push(("speed", "f.png", true));
    }
    let mut dark_a = usize::MAX;
    for (c, name, flow) in pictures {
        let mut args = vec![f, "--frame", "1", "--colour", c, "--size", "4", "-o", name];
        if flow {
            args.push("--flow");
        }
        snapshot_ok(d, &args);
        let p = probe(&d.join(name), (1.0, 1.0), &[]);
        assert_eq!(p.size.0, 400, "{name}: width");
        assert!(p.size.1 > 300 && p.size.1 % 2 == 0, "{name}: {:?}", p.size);
        if flow {
            // The streamlines add black pixels, which a disk in viridis never has (its darkest
            // colour has a channel at 0.33): more than the same picture without them.
            assert!(
                p.dark > dark_a,
                "{name}: {} dark pixels vs {dark_a}",
                p.dark
            );
        } else if name == "a.png" {
            dark_a = p.dark;
        }
        assert!(
            p.colours > 50,
            "{name}: {} colours: not a picture",
            p.colours
        );
        let drawn: usize = p.meta("haff:drawn_circles").parse().expect("count");
        assert!(drawn >= 120, "{name}: {drawn} circles for 120 particles");
        assert_eq!(p.meta("haff:frame"), "1");
    }
    // The movie: one video frame per file frame.
    let said = snapshot_ok(d, &[f, "--movie", "--size", "3", "-o", "m.mp4"]);
    assert!(said.contains(&format!("{frames} frames")), "{said}");
    assert_eq!(mp4_frames(&d.join("m.mp4")), frames);

    // Refusals: by name, exit status 2, nothing written or replaced.
    let before = std::fs::read(d.join("a.png")).expect("png");
    let mtime = std::fs::metadata(d.join("a.png"))
        .and_then(|m| m.modified())
        .expect("mtime");
    let mut refusals = vec![
        (
            vec![f, "--frame", "99", "-o", "c.png"],
            vec![
                "--frame 99".to_string(),
                format!("0 .. {}", frames - 1),
                format!("{frames} frames"),
            ],
        ),
        (
            vec![f, "--frame", "x", "-o", "c.png"],
            vec!["--frame 'x'".to_string()],
        ),
        (
            vec![f, "--colour", "temperature", "-o", "c.png"],
            vec!["--colour 'temperature'".into(), "speed, density".into()],
        ),
        (
            vec![
                f, "--frame", "1", "--colour", colour, "--size", "4", "-o", "a.png",
            ],
            vec!["'a.png'".into(), "--force".into()],
        ),
        (
            vec![f, "--movie", "-o", "m.mp4"],
            vec!["'m.mp4'".into(), "--force".into()],
        ),
    ];
    if dim == 3 {
        refusals.truncate(1);
    }
    for (args, needles) in refusals {
        let out = snapshot(d, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(&n), "{args:?}: {n:?} not in {err}");
        }
        assert!(!d.join("c.png").exists());
    }
    assert_eq!(std::fs::read(d.join("a.png")).expect("png"), before);
    assert_eq!(
        std::fs::metadata(d.join("a.png"))
            .and_then(|m| m.modified())
            .expect("mtime"),
        mtime
    );
    if dim == 2 {
        // --force replaces it.
        snapshot_ok(
            d,
            &[f, "--frame", "2", "--size", "4", "-o", "a.png", "--force"],
        );
        assert_ne!(std::fs::read(d.join("a.png")).expect("png"), before);
    }
}
