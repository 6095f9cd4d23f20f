//! End-to-end tests of the speed histogram `[output.speed_histogram]` (MD and both DSMC
//! engines) and of its analysis (`haff_analysis::velocity`, `haff-analyze --speed-distribution`):
//!
//! - an elastic MD gas (alpha = 1, after the elastic equilibration) has the Maxwell speed law:
//!   chi^2 of the pooled histogram (rebinned to >= 50 expected counts per bin) against the exact
//!   Maxwellian bin probabilities with p >= 1e-3, from samples 10 collisions per particle
//!   apart (independent: a velocity decorrelates within a few collisions), and a2, a3 within
//!   4 standard errors (between trajectories) of 0;
//! - an inelastic MD gas (alpha = 0.5, dilute disks, box of 7 mean free paths: homogeneous over
//!   the run) has the a2 of the DSMC of the Boltzmann gas (bath = "hcs") at the same alpha,
//!   within 4 combined standard errors, and both have a3 < 0;
//! - the moments of every file's binned histogram agree with its exact power sums within the
//!   binning bound, and the binning bias of a2 is below its standard error;
//! - the tagged particles of a prescribed Maxwellian bath at alpha = 1 are Maxwellian at the
//!   bath temperature (a2, a3 within 4 standard errors of 0, <c^2> = d/2 within 4 s.e.), and
//!   their histogram is the same for 1 and 2 threads;
//! - a file without the histogram is refused with a named error, a malformed one names the
//!   dataset.

mod common;

use std::path::Path;

use common::{h5_files, run_ok};
use haff_analysis::velocity::{analyse_speed_paths, SpeedGroup};
use haff_analysis::AnalysisError;
use haff_io::h5md::H5mdReader;
use haff_numerics::speed_histogram::{binned_moments, maxwellian_bin_probabilities};
use haff_numerics::stats::chi2_sf;

/// k of every "within k standard errors" check: a false failure has probability ~6e-5 per
/// check for Gaussian estimates.
const K: f64 = 4.0;

const ELASTIC_MD: &str = r#"
format_version = 2
kind = "md"
seed = 31
[md]
dim = 2
n_particles = 1000
packing_fraction = 0.01
alpha = 1.0
trajectories = 32
run = { collisions_per_particle = 20 }
sampling = { every_collisions_per_particle = 10 }
[output.speed_histogram]
from_tau = 0
"#;

const INELASTIC_MD: &str = r#"
format_version = 2
kind = "md"
seed = 32
[md]
dim = 2
n_particles = 500
packing_fraction = 0.01
alpha = 0.5
trajectories = 64
run = { collisions_per_particle = 40 }
sampling = { every_collisions_per_particle = 1 }
[output.speed_histogram]
from_tau = 5
"#;

const GAS_DSMC: &str = r#"
format_version = 2
kind = "dsmc"
seed = 33
[dsmc]
dim = 2
method = "msd"
bath = "hcs"
alpha = 0.5
n_particles = 200000
replicas = 10
run = { tau = 20 }
sampling = { every_tau = 0.25 }
fit_from_tau = 5
[output.speed_histogram]
"#;

const BATH_DSMC: &str = r#"
format_version = 2
kind = "dsmc"
seed = 34
[dsmc]
dim = 3
method = "msd"
bath = "maxwellian"
alpha = 1.0
n_particles = 40000
replicas = 8
run = { tau = 10 }
sampling = { every_tau = 2 }
fit_from_tau = 2
[output.speed_histogram]
bins = 60
c_max = 3
"#;

fn run(dir: &Path, name: &str, text: &str, extra: &[&str]) -> std::path::PathBuf {
    let cfg = format!("{name}.toml");
    std::fs::write(dir.join(&cfg), text).expect("write config");
    let mut args = vec!["run", cfg.as_str(), "--out", name];
    args.extend_from_slice(extra);
    run_ok(dir, &args);
    dir.join(name)
}

fn only_group(dir: &Path) -> SpeedGroup {
    let mut r = analyse_speed_paths(&[dir.to_path_buf()], None).expect("analysis");
    assert_eq!(r.groups.len(), 1);
    r.groups.remove(0)
}

fn se(x: Option<f64>) -> f64 {
    x.expect("several units give a standard error")
}

/// Pearson's chi^2 of `counts` (with `overflow` as the last cell) against `probs` (the last
/// entry beyond the edges), after merging adjacent cells to >= 50 expected counts; returns
/// (chi^2, degrees of freedom).
fn chi2_rebinned(counts: &[f64], overflow: f64, probs: &[f64]) -> (f64, usize) {
    let total: f64 = counts.iter().sum::<f64>() + overflow;
    let mut cells = Vec::new();
    let (mut o, mut e) = (0.0, 0.0);
    for (c, p) in counts.iter().chain([overflow].iter()).zip(probs) {
        o += c;
        e += p * total;
        if e >= 50.0 {
            cells.push((o, e));
            o = 0.0;
            e = 0.0;
        }
    }
    if let Some(last) = cells.last_mut() {
        last.0 += o;
        last.1 += e;
    }
    let chi2 = cells.iter().map(|(o, e)| (o - e) * (o - e) / e).sum();
    (chi2, cells.len() - 1)
}

#[test]
fn elastic_md_gas_is_maxwellian() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = run(tmp.path(), "elastic", ELASTIC_MD, &[]);
    let g = only_group(&out);
    assert_eq!(g.units.len(), 32);
    assert_eq!(
        g.samples, 3,
        "samples at 0, 10 and 20 collisions per particle"
    );
    // a2 of the microcanonical gas is -2/(dN) = -0.001 (hcs_gas module docs), 0.2 s.e.: below
    // the resolution of this test.
    for (name, e) in [("a2", g.a2), ("a3", g.a3)] {
        let s = se(e.std_error);
        assert!(e.value.abs() < K * s, "{name} = {} +- {s}", e.value);
        // And the error is the size statistics predicts (not inflated to pass): for 96000
        // values, se(a2) = sqrt(5/n) = 0.0072 in 2D for i.i.d. Maxwellian speeds.
        assert!(s < 0.02, "{name}: s.e. {s}");
    }
    let probs = maxwellian_bin_probabilities(2, &g.edges);
    let (chi2, dof) = chi2_rebinned(&g.counts, g.overflow, &probs);
    let p = chi2_sf(chi2, dof);
    assert!(dof >= 20, "{dof} cells");
    assert!(p >= 1e-3, "chi2 = {chi2} for {dof} dof: p = {p}");
    // The same test rejects the first-Sonine shape of alpha = 0.5 (a2 = 0.083): it can fail.
    let c_star_half = 2.0 * haff_theory::hcs::a2(0.5, haff_theory::Dim::Two);
    let sonine: Vec<f64> = g
        .edges
        .windows(2)
        .zip(&probs)
        .map(|(e, p)| {
            let c = 0.5 * (e[0] + e[1]);
            let x = c * c;
            // (E 11) with S2(x) = 1 - 2x + x^2/2 in 2D.
            p * (1.0 + 0.5 * c_star_half * (1.0 - 2.0 * x + 0.5 * x * x))
        })
        .chain([probs[probs.len() - 1]])
        .collect();
    let (chi2_s, dof_s) = chi2_rebinned(&g.counts, g.overflow, &sonine);
    assert!(
        chi2_sf(chi2_s, dof_s) < 1e-6,
        "first Sonine not rejected: {chi2_s}/{dof_s}"
    );
}

#[test]
fn inelastic_md_a2_agrees_with_the_dsmc_of_the_gas() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let md = only_group(&run(tmp.path(), "md", INELASTIC_MD, &[]));
    let gas = only_group(&run(tmp.path(), "gas", GAS_DSMC, &[]));
    assert_eq!(md.kind, "md");
    assert_eq!(gas.bath.as_deref(), Some("hcs"));
    assert_eq!((md.units.len(), gas.units.len()), (64, 10));
    let (sa, sb) = (se(md.a2.std_error), se(gas.a2.std_error));
    let combined = (sa * sa + sb * sb).sqrt();
    assert!(
        (md.a2.value - gas.a2.value).abs() < K * combined,
        "a2: MD {} +- {sa}, DSMC {} +- {sb}",
        md.a2.value,
        gas.a2.value
    );
    // a3 < 0 at alpha = 0.5 in both (Brilliantov & Poeschel, Europhys. Lett. 74, 424 (2006);
    // docs/kinetic_theory.md §5), each by more than K standard errors. Not compared between
    // the engines here: in the README's larger runs MD's a3 is 0.003-0.004 less negative than
    // the DSMC's (2.6 and 4.3 combined s.e. for disks and spheres), not yet explained.
    for (name, e) in [("MD", md.a3), ("DSMC", gas.a3)] {
        assert!(e.value < -K * se(e.std_error), "{name} a3 = {:?}", e);
    }
    // The measured a2 is well resolved and positive, below the first Sonine 0.0829 (E 12), as
    // known for alpha = 0.5 (docs/kinetic_theory.md §7): the check above is not trivially met.
    assert!(gas.a2.value > 0.05 && gas.a2.value < md.a2_first_sonine);
    assert!(se(md.a2.std_error) < 0.004, "{:?}", md.a2);
    // The DSMC gas writes a2 per sample too (records of the engine, a code path apart from
    // the histogram): its window mean equals the power sums' a2 up to the weighting of the
    // gases (equal here) and round-off.
    let file = &h5_files(&tmp.path().join("gas"))[0];
    let writer_a2 = H5mdReader::open(file)
        .expect("open")
        .parameter_f64("a2")
        .expect("a2");
    assert!(
        (writer_a2 - gas.a2.value).abs() < 1e-9,
        "{writer_a2} vs {}",
        gas.a2.value
    );
}

#[test]
fn binned_moments_agree_with_the_power_sums_within_the_binning_bound() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = run(tmp.path(), "md", INELASTIC_MD, &[]);
    let mut checked = 0;
    for file in h5_files(&out).iter().take(8) {
        let r = H5mdReader::open(file).expect("open");
        let edges = r.series("speed_histogram", "edges").expect("edges");
        let counts = r.series("speed_histogram", "counts").expect("counts");
        let overflow = r.series("speed_histogram", "overflow").expect("overflow");
        let sums = r.series("speed_histogram", "power_sums").expect("sums");
        assert_eq!(sums.width, 4);
        let s = sums.row(0);
        let (m, bound) = binned_moments(edges.row(0), counts.row(0), overflow.row(0)[0])
            .expect("no overflow below c = 6 in this run");
        let n = s[0];
        assert_eq!(counts.row(0).iter().sum::<f64>(), n);
        // <c^2> = d/2 exactly: c is scaled by each sample's own temperature.
        assert!((s[1] / n - 1.0).abs() < 1e-12, "<c^2> = {}", s[1] / n);
        for j in 0..3 {
            let exact = s[j + 1] / n;
            assert!(
                (m[j] - exact).abs() <= bound[j],
                "{}: <c^{}> binned {} exact {exact} bound {}",
                file.display(),
                2 * j + 2,
                m[j],
                bound[j]
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 8);
    // The binning bias of a2 (bins of 0.025) is far below its standard error.
    let g = only_group(&out);
    let b = g.binning.expect("no overflow");
    assert!(
        (b.a2_binned - g.a2_pooled).abs() < 0.1 * se(g.a2.std_error),
        "{b:?} vs {}",
        g.a2_pooled
    );
}

#[test]
fn tagged_particles_in_a_maxwellian_bath_are_maxwellian_and_thread_independent() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let one = run(tmp.path(), "one", BATH_DSMC, &["--threads", "1"]);
    let two = run(tmp.path(), "two", BATH_DSMC, &["--threads", "2"]);
    let g = only_group(&one);
    assert_eq!(g.bath.as_deref(), Some("maxwellian"));
    assert_eq!(g.units.len(), 8);
    assert_eq!(g.samples, 5, "tau = 2, 4, ..., 10");
    for (name, e) in [("a2", g.a2), ("a3", g.a3)] {
        let s = se(e.std_error);
        assert!(e.value.abs() < K * s, "{name} = {} +- {s}", e.value);
    }
    // c = |v|/sqrt(2 T_bath/m): <c^2> = d/2 T_tagged/T_bath, and T_tagged = T_bath at
    // alpha = 1. Per unit: 5 samples x 5000 particles; Var(c^2) = d/4 for a Maxwellian.
    let means: Vec<f64> = g
        .units
        .iter()
        .map(|u| {
            let r = H5mdReader::open(Path::new(&u.file)).expect("open");
            let s = r.series("speed_histogram", "power_sums").expect("sums");
            s.row(0)[4 * u.index + 1] / s.row(0)[4 * u.index]
        })
        .collect();
    let (m, s) = haff_numerics::stats::mean_and_std_error(&means);
    assert!((m - 1.5).abs() < K * s, "<c^2> = {m} +- {s}");
    let read = |dir: &Path| {
        let r = H5mdReader::open(&h5_files(dir)[0]).expect("open");
        (
            r.series("speed_histogram", "counts").expect("counts").value,
            r.series("speed_histogram", "power_sums")
                .expect("sums")
                .value,
        )
    };
    assert_eq!(read(&one), read(&two), "1 and 2 threads");
}

#[test]
fn a_file_without_the_histogram_is_refused_by_name() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let plain = ELASTIC_MD
        .replace("[output.speed_histogram]\nfrom_tau = 0\n", "")
        .replace("trajectories = 32", "trajectories = 1");
    let out = run(tmp.path(), "plain", &plain, &[]);
    let err = analyse_speed_paths(std::slice::from_ref(&out), None).expect_err("no histogram");
    assert!(
        matches!(err, AnalysisError::NoSpeedHistogram { .. }),
        "{err:?}"
    );
    let text = err.to_string();
    assert!(
        text.contains("group /speed_histogram: not found")
            && text.contains("[output.speed_histogram]"),
        "{text}"
    );
    // A histogram whose counts do not fit its bins is malformed: the dataset is named.
    let path = tmp.path().join("bad.h5");
    {
        let w = haff_io::h5md::H5mdWriter::create(
            &path,
            &haff_io::h5md::RunInfo {
                author: "test",
                creator_version: "0",
                config_text: "",
                seed: 1,
            },
        )
        .expect("create");
        w.set_parameter_str("kind", "md").expect("kind");
        w.set_parameter_i64("dim", 2).expect("dim");
        w.set_parameter_f64("alpha", 0.5).expect("alpha");
        w.set_parameter_i64("speed_histogram_units", 1)
            .expect("units");
        w.set_parameter_i64("speed_histogram_bins", 4)
            .expect("bins");
        let mut e = w
            .add_vector_series("speed_histogram", "edges", 5, None)
            .expect("edges");
        e.append(0, 0.0, &[0.0, 1.0, 2.0, 3.0, 4.0]).expect("row");
        let mut c = w
            .add_vector_series("speed_histogram", "counts", 3, None)
            .expect("counts");
        c.append(0, 0.0, &[1.0, 2.0, 3.0]).expect("row");
        drop((e, c));
        w.finish().expect("finish");
    }
    let err = analyse_speed_paths(&[path], None).expect_err("malformed");
    let text = err.to_string();
    assert!(
        text.contains("dataset /speed_histogram/counts/value: width 3, expected 4"),
        "{text}"
    );
    // A histogram in /observables (haff up to 9e20dfd) is named as such, not "not found".
    let old = tmp.path().join("old.h5");
    {
        let w = haff_io::h5md::H5mdWriter::create(
            &old,
            &haff_io::h5md::RunInfo {
                author: "test",
                creator_version: "0",
                config_text: "",
                seed: 1,
            },
        )
        .expect("create");
        let mut c = w
            .add_vector_observable("speed_histogram/counts", 4, None)
            .expect("counts");
        c.append(0, 0.0, &[1.0, 2.0, 3.0, 4.0]).expect("row");
        drop(c);
        w.finish().expect("finish");
    }
    let text = analyse_speed_paths(&[old], None)
        .expect_err("old layout")
        .to_string();
    assert!(
        text.contains("group /observables/speed_histogram: the histogram of an earlier haff"),
        "{text}"
    );
}
