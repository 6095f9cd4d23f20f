//! H5MD writer/reader: round trip, errors, byte reproducibility, crash safety and an independent
//! h5py check (scripts/check_h5md.py).

use std::path::{Path, PathBuf};
use std::process::Command;

use haff_io::h5md::{
    H5mdError, H5mdReader, H5mdWriter, ObservableWriter, ParticleFields, RunInfo, CREATOR_NAME,
};

const CONFIG: &str = "# scene\nkind = \"haff\"\nalpha = 0.9 # restitution α, été\n\n[box]\nn = 5\n";
const SEED: u64 = 0xfedc_ba98_7654_3210; // high bit set: must survive as u64
const VERSION: &str = "0.1.0 (git 1a2b3c4)";
const N: usize = 5;
const FRAMES: usize = 3;
const SCALAR_SAMPLES: usize = 2000; // crosses the 1024-sample chunk boundary twice

/// Held by the tests that start child processes and by those that must reopen files they
/// wrote: a child forked while a file is open inherits its HDF5 file lock, and an open of that
/// file then fails with EAGAIN until the child exits.
static CHILDREN: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn children_lock() -> std::sync::MutexGuard<'static, ()> {
    CHILDREN.lock().unwrap_or_else(|e| e.into_inner())
}

fn info() -> RunInfo<'static> {
    RunInfo {
        author: "Test Author",
        creator_version: VERSION,
        config_text: CONFIG,
        seed: SEED,
    }
}

/// Deterministic doubles with awkward bit patterns (signed zero, subnormals, extremes).
fn numbers(seed: u64, n: usize) -> Vec<f64> {
    let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    (0..n)
        .map(|i| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            match i % 11 {
                3 => -0.0,
                5 => f64::from_bits(x >> 12), // subnormal
                7 => f64::MAX,
                9 => -f64::MIN_POSITIVE,
                _ => (x >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0,
            }
        })
        .collect()
}

fn images(seed: u64, n: usize) -> Vec<i32> {
    numbers(seed, n)
        .iter()
        .enumerate()
        .map(|(i, v)| match i % 5 {
            0 => i32::MIN,
            1 => i32::MAX,
            _ => (v.to_bits() % 2001) as i32 - 1000,
        })
        .collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

struct Written {
    edges: Vec<f64>,
    positions: Vec<Vec<f64>>,
    images: Vec<Vec<i32>>,
    velocities: Vec<Vec<f64>>,
    frame_steps: Vec<i64>,
    frame_times: Vec<f64>,
    scalar: Vec<f64>,
    scalar_steps: Vec<i64>,
    scalar_times: Vec<f64>,
    vector: Vec<f64>,
    nested: Vec<f64>,
    /// The one row of `/histogram/counts`, an application root group's element.
    app_row: Vec<f64>,
}

/// Writes the fixture file for dimension `d` and returns what was written.
fn write_fixture(path: &Path, d: usize) -> Written {
    let w = H5mdWriter::create(path, &info()).expect("create");
    assert_eq!(w.path(), path);
    w.set_author_email("author@example.invalid").expect("email");
    w.set_parameter_str("kind", "haff").expect("kind");
    w.set_parameter_f64("alpha", 0.9).expect("alpha");
    w.set_parameter_i64("trajectory", 7).expect("trajectory");
    w.set_parameter_i64("negative", i64::MIN).expect("negative");

    let edges: Vec<f64> = (0..d).map(|k| 10.0 + 0.25 * k as f64).collect();
    let mut particles = w
        .add_particles("all", &edges, ParticleFields::ALL, N)
        .expect("particles");
    particles
        .set_reduced_unit("position", "sigma")
        .expect("unit");
    particles
        .set_reduced_unit("velocity", "sqrt(T0/m)")
        .expect("unit");
    particles.set_reduced_unit("box", "sigma").expect("unit");
    particles
        .set_reduced_unit("time", "sigma sqrt(m/T0)")
        .expect("unit");
    assert!(particles.set_reduced_unit("image", "1").is_err());
    assert!(particles.set_reduced_unit("time", "again").is_err());
    let mut temperature = w
        .add_scalar_observable("temperature", Some("T0"))
        .expect("temperature");
    let mut momentum = w
        .add_vector_observable("total_momentum", d, None)
        .expect("momentum");
    let mut nested = w
        .add_scalar_observable("msd/tagged", Some("sigma^2"))
        .expect("nested");
    assert_eq!(temperature.width(), 1);
    assert_eq!(momentum.width(), d);
    assert_eq!(nested.name(), "/observables/msd/tagged");
    let mut app = w
        .add_vector_series("histogram", "counts", 5, Some("counts"))
        .expect("series");
    assert_eq!(app.name(), "/histogram/counts");

    let mut out = Written {
        edges,
        positions: vec![],
        images: vec![],
        velocities: vec![],
        frame_steps: vec![],
        frame_times: vec![],
        scalar: numbers(1, SCALAR_SAMPLES),
        scalar_steps: vec![],
        scalar_times: vec![],
        vector: numbers(2, SCALAR_SAMPLES * d),
        nested: numbers(3, SCALAR_SAMPLES),
        app_row: numbers(4, 5),
    };
    // A NaN value must survive too (values, unlike times, may be anything).
    out.vector[1] = f64::from_bits(0x7ff8_0000_dead_beef);
    for i in 0..SCALAR_SAMPLES {
        let step = (i as i64) * 3 - 5; // negative steps are allowed
        let time = i as f64 * 0.1 + 1e-300;
        out.scalar_steps.push(step);
        out.scalar_times.push(time);
        let mut s = w.sample(step, time);
        s.scalar(&mut temperature, out.scalar[i])
            .expect("scalar")
            .observable(&mut momentum, &out.vector[i * d..(i + 1) * d])
            .expect("vector");
        nested
            .append_scalar(step, time, out.nested[i])
            .expect("nested");
        if i % 700 == 0 && out.positions.len() < FRAMES {
            let f = out.positions.len() as u64;
            let pos = numbers(10 + f, N * d);
            let img = images(20 + f, N * d);
            let vel = numbers(30 + f, N * d);
            s.frame(&mut particles, Some(&pos), Some(&img), Some(&vel))
                .expect("frame");
            out.positions.push(pos);
            out.images.push(img);
            out.velocities.push(vel);
            out.frame_steps.push(step);
            out.frame_times.push(time);
        }
        s.flush().expect("flush");
    }
    app.append(7, 0.5, &out.app_row).expect("series row");
    assert_eq!(temperature.len(), SCALAR_SAMPLES);
    assert_eq!(particles.len(), FRAMES);
    w.finish().expect("finish");
    out
}

fn check_fixture(path: &Path, d: usize, wr: &Written) {
    let r = H5mdReader::open(path).expect("open");
    assert_eq!(r.version().unwrap(), [1, 1]);
    assert_eq!(r.author().unwrap(), "Test Author");
    assert_eq!(r.creator_name().unwrap(), CREATOR_NAME);
    assert_eq!(CREATOR_NAME, "haff");
    assert_eq!(r.creator_version().unwrap(), VERSION);
    assert_eq!(r.config_text().unwrap(), CONFIG);
    assert_eq!(r.seed().unwrap(), SEED);
    assert_eq!(r.parameter_str("kind").unwrap(), "haff");
    assert_eq!(
        r.parameter_f64("alpha").unwrap().to_bits(),
        0.9f64.to_bits()
    );
    assert_eq!(r.parameter_i64("trajectory").unwrap(), 7);
    assert_eq!(r.parameter_i64("negative").unwrap(), i64::MIN);
    assert_eq!(
        r.parameter_names().unwrap(),
        ["alpha", "kind", "negative", "seed", "trajectory"]
    );

    assert_eq!(r.particle_groups().unwrap(), ["all"]);
    assert_eq!(r.box_dimension("all").unwrap(), d as i32);
    assert_eq!(r.box_boundary("all").unwrap(), vec!["periodic"; d]);
    assert_eq!(bits(&r.box_edges("all").unwrap()), bits(&wr.edges));

    for (field, expected) in [("position", &wr.positions), ("velocity", &wr.velocities)] {
        let f = r.particle_frames("all", field).expect(field);
        assert_eq!(f.shape(), [FRAMES, N, d], "{field}");
        assert_eq!(f.step, wr.frame_steps, "{field}");
        assert_eq!(bits(&f.time), bits(&wr.frame_times), "{field}");
        for (i, frame) in expected.iter().enumerate() {
            assert_eq!(bits(f.frame(i)), bits(frame), "{field} frame {i}");
        }
    }
    let img = r.particle_frames_i32("all", "image").expect("image");
    assert_eq!(img.shape(), [FRAMES, N, d]);
    assert_eq!(img.step, wr.frame_steps);
    assert_eq!(img.value, wr.images.concat());
    // Type checks: image is int32, position is f64.
    assert!(matches!(
        r.particle_frames("all", "image"),
        Err(H5mdError::Format { .. })
    ));
    assert!(matches!(
        r.particle_frames_i32("all", "position"),
        Err(H5mdError::Format { .. })
    ));

    assert_eq!(
        r.observable_names().unwrap(),
        ["msd/tagged", "temperature", "total_momentum"]
    );
    let t = r.observable("temperature").unwrap();
    assert_eq!((t.len(), t.width), (SCALAR_SAMPLES, 1));
    assert_eq!(t.step, wr.scalar_steps);
    assert_eq!(bits(&t.time), bits(&wr.scalar_times));
    assert_eq!(bits(&t.value), bits(&wr.scalar));
    let m = r.observable("total_momentum").unwrap();
    assert_eq!((m.len(), m.width), (SCALAR_SAMPLES, d));
    assert_eq!(m.step, wr.scalar_steps);
    assert_eq!(bits(&m.value), bits(&wr.vector));
    assert_eq!(bits(m.row(0)), bits(&wr.vector[..d]));
    let n = r.observable("msd/tagged").unwrap();
    assert_eq!(bits(&n.value), bits(&wr.nested));
    assert_eq!(bits(&n.time), bits(&wr.scalar_times));

    // An application root group: its element reads back through `series`, and is not an
    // observable; `observable(name)` is `series("observables", name)`.
    assert_eq!(r.series_names("histogram").unwrap(), ["counts"]);
    assert_eq!(r.series_names("absent").unwrap(), Vec::<String>::new());
    assert_eq!(
        r.series_names("observables").unwrap(),
        r.observable_names().unwrap()
    );
    let a = r.series("histogram", "counts").unwrap();
    assert_eq!((a.len(), a.width), (1, 5));
    assert_eq!((a.step.as_slice(), bits(&a.time)), (&[7][..], bits(&[0.5])));
    assert_eq!(bits(a.row(0)), bits(&wr.app_row));
    assert_eq!(
        bits(&r.series("observables", "temperature").unwrap().value),
        bits(&wr.scalar)
    );
    assert!(matches!(
        r.series("histogram", "edges"),
        Err(H5mdError::NotFound { .. })
    ));
}

fn roundtrip(d: usize) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("traj_{d}d.h5"));
    let written = write_fixture(&path, d);
    check_fixture(&path, d, &written);
}

/// The string attribute `name` of the dataset `path`, if there is one.
fn str_attr(f: &hdf5::File, path: &str, name: &str) -> Option<String> {
    let ds = f.dataset(path).unwrap();
    let names = ds.attr_names().unwrap();
    names.iter().any(|n| n == name).then(|| {
        ds.attr(name)
            .unwrap()
            .read_scalar::<hdf5::types::VarLenUnicode>()
            .unwrap()
            .as_str()
            .to_owned()
    })
}

/// The layout other tools need (README "Opening the files in other tools"): `box/edges` is a
/// time-dependent element with one row of the fixed edges per frame; `image`, `velocity` and
/// the box share position's `step` and `time` through hard links (H5MD 1.1 requires them for
/// `image` and the box); units are stated in `reduced_unit`, never in H5MD's `unit`. The reader
/// still takes a fixed `edges` dataset (files written before), and refuses a box that changes.
#[test]
fn box_per_frame_shared_clock_and_reduced_units() {
    let _children = children_lock();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("traj.h5");
    let wr = write_fixture(&path, 3);
    {
        let f = hdf5::File::open(&path).unwrap();
        let rows = f
            .dataset("/particles/all/box/edges/value")
            .unwrap()
            .read_raw::<f64>()
            .unwrap();
        assert_eq!(rows.len(), FRAMES * 3);
        for row in rows.chunks_exact(3) {
            assert_eq!(bits(row), bits(&wr.edges));
        }
        let token = |p: &str| f.dataset(p).unwrap().loc_info().unwrap().token;
        for what in ["step", "time"] {
            let clock = token(&format!("/particles/all/position/{what}"));
            for other in ["image", "velocity", "box/edges"] {
                assert_eq!(
                    token(&format!("/particles/all/{other}/{what}")),
                    clock,
                    "{other}/{what} is not a hard link to position/{what}"
                );
            }
        }
        for (ds, unit) in [
            ("/particles/all/position/value", "sigma"),
            ("/particles/all/velocity/value", "sqrt(T0/m)"),
            ("/particles/all/box/edges/value", "sigma"),
            ("/particles/all/position/time", "sigma sqrt(m/T0)"),
            ("/observables/temperature/value", "T0"),
        ] {
            assert_eq!(
                str_attr(&f, ds, "reduced_unit").as_deref(),
                Some(unit),
                "{ds}"
            );
            assert_eq!(str_attr(&f, ds, "unit"), None, "{ds}");
        }
    }

    // A file of the earlier layout: a fixed `edges` dataset.
    let fixed = dir.path().join("fixed.h5");
    std::fs::copy(&path, &fixed).unwrap();
    {
        let f = hdf5::File::open_rw(&fixed).unwrap();
        let bx = f.group("/particles/all/box").unwrap();
        bx.unlink("edges").unwrap();
        bx.new_dataset_builder()
            .with_data(&[4.0, 5.0, 6.0])
            .create("edges")
            .unwrap();
    }
    let r = H5mdReader::open(&fixed).unwrap();
    assert_eq!(r.box_edges("all").unwrap(), [4.0, 5.0, 6.0]);
    drop(r);

    // A box that changes between frames is refused, naming the dataset.
    let moving = dir.path().join("moving.h5");
    std::fs::copy(&path, &moving).unwrap();
    {
        let f = hdf5::File::open_rw(&moving).unwrap();
        let ds = f.dataset("/particles/all/box/edges/value").unwrap();
        let mut rows = ds.read_raw::<f64>().unwrap();
        rows[FRAMES * 3 - 1] += 1.0;
        ds.write_raw(&rows).unwrap();
    }
    let e = H5mdReader::open(&moving)
        .unwrap()
        .box_edges("all")
        .unwrap_err();
    assert!(matches!(e, H5mdError::Format { .. }), "{e:?}");
    let msg = err_text(&e);
    assert!(msg.contains("/particles/all/box/edges/value"), "{msg}");
    assert!(msg.contains("changes between frames"), "{msg}");

    // Without frames there is no row, and no box to report.
    let empty = dir.path().join("empty.h5");
    {
        let w = H5mdWriter::create(&empty, &info()).unwrap();
        let _p = w
            .add_particles("all", &[3.0, 3.0], ParticleFields::ALL, N)
            .unwrap();
        w.flush().unwrap();
    }
    let e = H5mdReader::open(&empty)
        .unwrap()
        .box_edges("all")
        .unwrap_err();
    assert!(err_text(&e).contains("no frames"), "{e}");
}

#[test]
fn roundtrip_2d() {
    roundtrip(2);
}

#[test]
fn roundtrip_3d() {
    roundtrip(3);
}

fn err_text(e: &H5mdError) -> String {
    e.to_string()
}

#[test]
fn create_refuses_existing_path_and_leaves_it_alone() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exists.h5");
    std::fs::write(&path, b"precious bytes").unwrap();
    let e = H5mdWriter::create(&path, &info()).unwrap_err();
    assert!(matches!(e, H5mdError::AlreadyExists { .. }), "{e:?}");
    assert!(err_text(&e).contains(&path.display().to_string()), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), b"precious bytes");

    // Same for an existing H5MD file.
    let h5 = dir.path().join("run.h5");
    drop(H5mdWriter::create(&h5, &info()).unwrap());
    let before = std::fs::read(&h5).unwrap();
    assert!(matches!(
        H5mdWriter::create(&h5, &info()),
        Err(H5mdError::AlreadyExists { .. })
    ));
    assert_eq!(std::fs::read(&h5).unwrap(), before);

    // A rejected header leaves no file behind.
    let no_author = dir.path().join("no_author.h5");
    let bad = RunInfo {
        author: " ",
        ..info()
    };
    let e = H5mdWriter::create(&no_author, &bad).unwrap_err();
    assert!(matches!(e, H5mdError::InvalidInput { .. }), "{e:?}");
    assert!(!no_author.exists());
}

#[test]
fn open_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();

    let missing = dir.path().join("missing.h5");
    let e = H5mdReader::open(&missing).unwrap_err();
    assert!(matches!(e, H5mdError::Io { .. }), "{e:?}");
    assert!(err_text(&e).contains(&missing.display().to_string()), "{e}");

    let text = dir.path().join("not_hdf5.h5");
    std::fs::write(&text, "this is no HDF5 file\n".repeat(100)).unwrap();
    let e = H5mdReader::open(&text).unwrap_err();
    assert!(matches!(e, H5mdError::NotHdf5 { .. }), "{e:?}");
    assert!(err_text(&e).contains(&text.display().to_string()), "{e}");

    let plain = dir.path().join("plain.h5");
    hdf5::File::create(&plain)
        .unwrap()
        .create_group("data")
        .unwrap();
    let e = H5mdReader::open(&plain).unwrap_err();
    assert!(matches!(e, H5mdError::NotFound { .. }), "{e:?}");
    let msg = err_text(&e);
    assert!(msg.contains(&plain.display().to_string()), "{msg}");
    assert!(msg.contains("/h5md"), "{msg}");

    // A /h5md group of another major version.
    let v2 = dir.path().join("v2.h5");
    {
        let f = hdf5::File::create(&v2).unwrap();
        let g = f.create_group("h5md").unwrap();
        g.new_attr::<i32>()
            .shape([2])
            .create("version")
            .unwrap()
            .write_raw(&[2, 0][..])
            .unwrap();
    }
    let e = H5mdReader::open(&v2).unwrap_err();
    assert!(matches!(e, H5mdError::Format { .. }), "{e:?}");
    assert!(err_text(&e).contains("version"), "{e}");
}

#[test]
fn read_errors_name_the_object() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.h5");
    {
        let w = H5mdWriter::create(&path, &info()).unwrap();
        let mut t = w.add_scalar_observable("temperature", None).unwrap();
        for i in 0..10 {
            t.append(i, i as f64, &[1.0]).unwrap();
        }
        w.flush().unwrap();
    }
    let r = H5mdReader::open(&path).unwrap();
    let e = r.observable("nope").unwrap_err();
    assert!(matches!(e, H5mdError::NotFound { .. }), "{e:?}");
    let msg = err_text(&e);
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    assert!(msg.contains("dataset /observables/nope/value"), "{msg}");
    let e = r.parameter_f64("absent").unwrap_err();
    assert!(err_text(&e).contains("absent"), "{e}");
    let e = r.box_edges("all").unwrap_err();
    assert!(err_text(&e).contains("/particles/all/box/edges"), "{e}");
    drop(r);

    // A truncated element (value shorter than step/time) is an error naming the element.
    {
        let f = hdf5::File::open_rw(&path).unwrap();
        f.dataset("/observables/temperature/value")
            .unwrap()
            .resize(7)
            .unwrap();
    }
    let r = H5mdReader::open(&path).unwrap();
    let e = r.observable("temperature").unwrap_err();
    assert!(matches!(e, H5mdError::Format { .. }), "{e:?}");
    let msg = err_text(&e);
    assert!(msg.contains("/observables/temperature"), "{msg}");
    assert!(msg.contains("step has 10 samples"), "{msg}");
}

#[test]
fn writer_rejects_bad_input_without_writing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.h5");
    let w = H5mdWriter::create(&path, &info()).unwrap();
    let mut v = w.add_vector_observable("momentum", 3, None).unwrap();
    v.append(0, 0.0, &[1.0, 2.0, 3.0]).unwrap();

    let e = v.append(1, 1.0, &[1.0, 2.0]).unwrap_err();
    assert!(matches!(e, H5mdError::InvalidInput { .. }), "{e:?}");
    assert!(
        err_text(&e).contains("dataset /observables/momentum/value"),
        "{e}"
    );
    let e = v.append(1, -1.0, &[1.0, 2.0, 3.0]).unwrap_err();
    assert!(err_text(&e).contains("/observables/momentum/time"), "{e}");
    let e = v.append(-1, 1.0, &[1.0, 2.0, 3.0]).unwrap_err();
    assert!(err_text(&e).contains("/observables/momentum/step"), "{e}");
    assert!(v.append(1, f64::NAN, &[1.0, 2.0, 3.0]).is_err());
    assert_eq!(v.len(), 1);

    let mut p = w
        .add_particles(
            "all",
            &[5.0, 5.0],
            ParticleFields {
                position: true,
                image: false,
                velocity: true,
            },
            N,
        )
        .unwrap();
    let pos = vec![0.5; N * 2];
    let e = p.append_frame(0, 0.0, Some(&pos), None, None).unwrap_err();
    assert!(err_text(&e).contains("/particles/all/velocity"), "{e}");
    let e = p
        .append_frame(0, 0.0, Some(&pos), Some(&[0; N * 2]), Some(&pos))
        .unwrap_err();
    assert!(err_text(&e).contains("/particles/all/image"), "{e}");
    let e = p
        .append_frame(0, 0.0, Some(&pos[1..]), None, Some(&pos))
        .unwrap_err();
    assert!(
        err_text(&e).contains("/particles/all/position/value"),
        "{e}"
    );
    assert_eq!(p.len(), 0);
    p.append_frame(0, 0.0, Some(&pos), None, Some(&pos))
        .unwrap();
    assert_eq!(p.len(), 1);

    // Bad names and duplicates.
    assert!(w.add_scalar_observable("momentum", None).is_err());
    assert!(w.add_scalar_observable("momentum/x", None).is_err());
    assert!(w.add_scalar_observable("a//b", None).is_err());
    assert!(w.add_scalar_observable("", None).is_err());
    assert!(w.add_vector_observable("w0", 0, None).is_err());
    // Application root groups: one name, not one of H5MD's groups of their own layout.
    for root in ["h5md", "particles", "parameters", "a/b", "", ".."] {
        let e = w.add_vector_series(root, "x", 1, None).unwrap_err();
        assert!(matches!(e, H5mdError::InvalidInput { .. }), "{root}: {e:?}");
        assert!(err_text(&e).contains(&format!("group /{root}")), "{e}");
    }
    assert!(w.add_vector_series("app", "x", 0, None).is_err());
    let mut same = w
        .add_vector_series("observables", "momentum2", 1, None)
        .unwrap();
    same.append(0, 0.0, &[1.0]).unwrap();
    drop(same);
    assert!(w
        .add_particles("all", &[5.0, 5.0], ParticleFields::ALL, N)
        .is_err());
    assert!(w
        .add_particles("b", &[5.0], ParticleFields::ALL, N)
        .is_err());
    assert!(w
        .add_particles("c", &[5.0, -1.0], ParticleFields::ALL, N)
        .is_err());
    assert!(w.set_parameter_i64("seed", 1).is_err());
    w.set_parameter_f64("alpha", 0.5).unwrap();
    assert!(w.set_parameter_f64("alpha", 0.5).is_err());
    w.flush().unwrap();
    drop((v, p, w));

    let r = H5mdReader::open(&path).unwrap();
    let m = r.observable("momentum").unwrap();
    assert_eq!((m.len(), m.width), (1, 3));
    assert_eq!(r.observable("momentum2").unwrap().value, [1.0]);
    assert_eq!(r.series_names("app").unwrap(), Vec::<String>::new());
    assert_eq!(r.particle_frames("all", "position").unwrap().len(), 1);
    assert_eq!(r.parameter_f64("alpha").unwrap(), 0.5);
}

#[test]
fn identical_writes_give_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.h5");
    let b = dir.path().join("b.h5");
    write_fixture(&a, 3);
    // Object time stamps have a one-second resolution: make sure they would differ.
    std::thread::sleep(std::time::Duration::from_millis(1100));
    write_fixture(&b, 3);
    let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(ba.len(), bb.len(), "file sizes differ");
    let first = ba.iter().zip(&bb).position(|(x, y)| x != y);
    assert!(first.is_none(), "files differ from byte {first:?} on");
}

const ABORT_ENV: &str = "HAFF_H5MD_ABORT_CHILD";
const ABORT_SAMPLES: usize = 37;

#[test]
fn killed_run_keeps_flushed_samples() {
    let _children = children_lock();
    if let Ok(path) = std::env::var(ABORT_ENV) {
        // Child: write and flush ABORT_SAMPLES samples, then die without closing anything.
        let path = PathBuf::from(path);
        let w = H5mdWriter::create(&path, &info()).expect("child create");
        let mut t = w.add_scalar_observable("temperature", None).expect("child");
        let mut m = w.add_vector_observable("momentum", 2, None).expect("child");
        let mut p = w
            .add_particles("all", &[4.0, 4.0], ParticleFields::ALL, N)
            .expect("child");
        for i in 0..ABORT_SAMPLES {
            let mut s = w.sample(i as i64, i as f64 * 0.5);
            s.scalar(&mut t, i as f64).expect("child");
            s.observable(&mut m, &[i as f64, -(i as f64)])
                .expect("child");
            if i % 10 == 0 {
                let x = vec![i as f64; N * 2];
                let img = vec![i as i32; N * 2];
                s.frame(&mut p, Some(&x), Some(&img), Some(&x))
                    .expect("child");
            }
            s.flush().expect("child flush");
        }
        std::process::abort();
    }

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.h5");
    let exe = std::env::current_exe().unwrap();
    let out = Command::new(exe)
        .args([
            "--exact",
            "killed_run_keeps_flushed_samples",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(ABORT_ENV, &path)
        .output()
        .expect("spawn the child test process");
    assert!(
        !out.status.success(),
        "the child should have aborted: {:?}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        path.exists(),
        "the child wrote no file; stderr:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let r = H5mdReader::open(&path).expect("open the killed run's file");
    let t = r.observable("temperature").expect("temperature");
    assert_eq!(t.len(), ABORT_SAMPLES);
    assert_eq!(
        t.value,
        (0..ABORT_SAMPLES).map(|i| i as f64).collect::<Vec<_>>()
    );
    assert_eq!(t.step, (0..ABORT_SAMPLES as i64).collect::<Vec<_>>());
    let m = r.observable("momentum").expect("momentum");
    assert_eq!((m.len(), m.width), (ABORT_SAMPLES, 2));
    assert_eq!(m.row(ABORT_SAMPLES - 1), [36.0, -36.0]);
    let f = r.particle_frames_i32("all", "image").expect("image");
    assert_eq!(f.step, [0, 10, 20, 30]);
    assert_eq!(f.frame(3), [30; N * 2]);
    assert_eq!(r.config_text().unwrap(), CONFIG);
}

const SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scripts/check_h5md.py");

fn run_checker(files: &[&Path]) -> std::process::Output {
    match Command::new("python3").arg(SCRIPT).args(files).output() {
        Ok(out) => out,
        Err(e) => panic!("cannot run python3 ({e}): run scripts/setup to install what haff needs"),
    }
}

#[test]
fn h5py_cross_check() {
    let _children = children_lock();
    let probe = Command::new("python3")
        .args(["-c", "import h5py, numpy"])
        .output();
    match probe {
        Err(e) => panic!("python3 is missing ({e}): run scripts/setup"),
        Ok(out) if !out.status.success() => panic!(
            "python3 cannot import h5py/numpy: run scripts/setup\n{}",
            String::from_utf8_lossy(&out.stderr)
        ),
        Ok(_) => {}
    }

    let dir = tempfile::tempdir().unwrap();
    let f2 = dir.path().join("run2d.h5");
    let f3 = dir.path().join("run3d.h5");
    write_fixture(&f2, 2);
    write_fixture(&f3, 3);
    let out = run_checker(&[&f2, &f3]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "check_h5md.py failed: {:?}\nstdout:\n{stdout}\nstderr:\n{stderr}",
        out.status
    );
    assert!(
        stdout.contains("run2d.h5") && stdout.contains("run3d.h5"),
        "{stdout}"
    );
    // The application root group's element is validated like an observable.
    assert!(stdout.contains("histogram: counts 1x5"), "{stdout}");

    // The checker must catch a broken file: drop the time dataset of an observable.
    let broken = dir.path().join("broken.h5");
    std::fs::copy(&f2, &broken).unwrap();
    hdf5::File::open_rw(&broken)
        .unwrap()
        .unlink("/observables/temperature/time")
        .unwrap();
    let out = run_checker(&[&broken]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("broken.h5"), "{stderr}");
    assert!(stderr.contains("/observables/temperature"), "{stderr}");

    // ... also in an application root group.
    let broken_app = dir.path().join("broken_app.h5");
    std::fs::copy(&f2, &broken_app).unwrap();
    hdf5::File::open_rw(&broken_app)
        .unwrap()
        .unlink("/histogram/counts/step")
        .unwrap();
    let out = run_checker(&[&broken_app]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/histogram/counts"), "{stderr}");

    // ... and image step/time that are copies, not hard links to position's (H5MD 1.1).
    let unlinked = dir.path().join("unlinked.h5");
    std::fs::copy(&f3, &unlinked).unwrap();
    {
        let f = hdf5::File::open_rw(&unlinked).unwrap();
        let g = f.group("/particles/all/image").unwrap();
        let steps = g.dataset("step").unwrap().read_raw::<i64>().unwrap();
        g.unlink("step").unwrap();
        g.new_dataset_builder()
            .with_data(&steps)
            .create("step")
            .unwrap();
    }
    let out = run_checker(&[&unlinked]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("/particles/all/image/step: is not a hard link"),
        "{stderr}"
    );
}

#[allow(dead_code)]
fn _writer_types_are_send(w: H5mdWriter, o: ObservableWriter) -> impl Send {
    (w, o)
}

/// A block append stores exactly the values of the same samples appended one by one (scalar
/// and vector observables), keeps the step/time order checks (a decreasing step inside a block
/// is refused and nothing is appended), and the same block calls give the same bytes.
#[test]
fn block_appends_equal_single_appends() {
    let _children = children_lock();
    let dir = tempfile::tempdir().expect("tempdir");
    let steps: Vec<i64> = (0..2500).map(|k| 3 * k).collect();
    let times: Vec<f64> = (0..2500).map(|k| 0.25 * k as f64).collect();
    let scalar = numbers(1, 2500);
    let vector = numbers(2, 3 * 2500);
    let write = |name: &str, block: bool| -> PathBuf {
        let path = dir.path().join(name);
        let w = H5mdWriter::create(&path, &info()).expect("create");
        let mut s = w.add_scalar_observable("s", Some("1")).expect("s");
        let mut v = w.add_vector_observable("v", 3, None).expect("v");
        if block {
            s.append_block(&steps, &times, &scalar).expect("block s");
            v.append_block(&steps, &times, &vector).expect("block v");
            assert_eq!(s.len(), 2500);
        } else {
            for k in 0..2500 {
                s.append(steps[k], times[k], &scalar[k..k + 1]).expect("s");
                v.append(steps[k], times[k], &vector[3 * k..3 * k + 3])
                    .expect("v");
            }
        }
        drop((s, v));
        w.finish().expect("finish");
        path
    };
    let one = write("one.h5", false);
    let block = write("block.h5", true);
    let again = write("again.h5", true);
    let (r1, r2) = (
        H5mdReader::open(&one).expect("open"),
        H5mdReader::open(&block).expect("open"),
    );
    for name in ["s", "v"] {
        let (a, b) = (
            r1.observable(name).expect("a"),
            r2.observable(name).expect("b"),
        );
        assert_eq!(a.step, b.step);
        assert_eq!(bits(&a.time), bits(&b.time));
        assert_eq!(bits(&a.value), bits(&b.value));
    }
    assert_eq!(r2.observable("s").expect("s").step, steps);
    assert_eq!(
        std::fs::read(&block).expect("read"),
        std::fs::read(&again).expect("read"),
        "the same block writes give the same bytes"
    );
    // A step going backwards inside a block: refused, nothing appended.
    let path = dir.path().join("bad.h5");
    let w = H5mdWriter::create(&path, &info()).expect("create");
    let mut s = w.add_scalar_observable("s", None).expect("s");
    let err = s
        .append_block(&[0, 5, 4], &[0.0, 1.0, 2.0], &[1.0, 2.0, 3.0])
        .expect_err("decreasing step");
    assert!(
        err.to_string()
            .contains("step 4 is before the previous step 5"),
        "{err}"
    );
    assert!(s.is_empty());
    let err = s
        .append_block(&[0, 1], &[0.0, 1.0], &[1.0])
        .expect_err("short values");
    assert!(
        err.to_string().contains("needs 2 times and 2 values"),
        "{err}"
    );
}

/// A writer told how many rows its observables will hold makes chunks no longer than that:
/// a short series no longer fills a 1024-row chunk (the file shrinks), the values read back
/// are the same, and appending beyond the hint still works (the datasets stay extendible).
#[test]
fn expected_rows_shrink_short_files_and_keep_their_data() {
    let _children = children_lock();
    let dir = tempfile::tempdir().expect("tempdir");
    let steps: Vec<i64> = (0..40).collect();
    let times: Vec<f64> = (0..40).map(|k| 0.5 * k as f64).collect();
    let values = numbers(7, 40 * 4);
    let write = |name: &str, hint: Option<usize>| -> PathBuf {
        let path = dir.path().join(name);
        let mut w = H5mdWriter::create(&path, &info()).expect("create");
        if let Some(rows) = hint {
            w.expect_rows(rows);
        }
        for k in 0..4 {
            let mut o = w
                .add_scalar_observable(&format!("o{k}"), None)
                .expect("observable");
            o.append_block(&steps, &times, &values[40 * k..40 * (k + 1)])
                .expect("append");
        }
        w.finish().expect("finish");
        path
    };
    let plain = write("plain.h5", None);
    let hinted = write("hinted.h5", Some(40));
    // Beyond the hint: 40 rows written with a hint of 10.
    let beyond = write("beyond.h5", Some(10));
    let size = |p: &Path| std::fs::metadata(p).expect("size").len();
    // 4 observables x 3 datasets x (1024 - 40) rows x 8 bytes of empty chunk space saved.
    assert!(
        size(&plain) >= size(&hinted) + 4 * 3 * (1024 - 40) * 8,
        "{} vs {}",
        size(&plain),
        size(&hinted)
    );
    for path in [&hinted, &beyond] {
        let r = H5mdReader::open(path).expect("open");
        for k in 0..4 {
            let o = r.observable(&format!("o{k}")).expect("read");
            assert_eq!(o.step, steps);
            assert_eq!(bits(&o.value), bits(&values[40 * k..40 * (k + 1)]));
        }
    }
}
