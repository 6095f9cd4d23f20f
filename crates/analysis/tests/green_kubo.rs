//! The Green–Kubo estimator of D* (`haff_analysis::vacf`; docs/physics.md, Green–Kubo form of
//! (E 38), (E 36)-(E 38)) against known answers:
//!
//! (a) an exact `C(s) = d exp(-s/t_v)` on a lag grid: `D*_GK = 4 t_v/d` to the quadrature
//!     error the Euler–Maclaurin expansion predicts (extrapolated: relative `(h/t_v)^4/180`;
//!     the plain trapezoid misses by `(h/t_v)^2/12`), the truncation estimate closes a short
//!     window, and a non-uniform (MD-like) grid keeps the `O(h^4)` error;
//! (b) a simulated Ornstein–Uhlenbeck velocity (exact AR(1) update, `C = d exp(-s/t_v)`), written
//!     in the contract's file layout: `D*_GK` within 4 standard errors (z) of the exact value, and
//!     over 1000 seeded repetitions the error bar covers the truth at the stated rate;
//! (c) malformed files give named errors;
//! (d) the text, CSV and JSON reports show both estimators, and a file without `/vacf` shows
//!     none.

mod common;

use common::{ou_units, SynthMd, SynthVacf};
use haff_analysis::report::{to_csv, to_json, to_table};
use haff_analysis::vacf::{self, VacfUnit};
use haff_analysis::{analyse_paths, Settings};
use haff_theory::Dim;

/// A unit holding the exact `C` on the grid `s` (every lag reached by `origins` origins).
fn exact_unit(s: &[f64], c: impl Fn(f64) -> f64, origins: f64) -> VacfUnit {
    VacfUnit {
        value: s.iter().map(|&x| origins * c(x)).collect(),
        lag_tau: s.iter().map(|&x| origins * x).collect(),
        origins: vec![origins; s.len()],
    }
}

#[test]
fn exact_exponential_gives_four_t_v_over_d_to_the_stated_quadrature_error() {
    let (t_v, d) = (1.3, 3.0);
    let c = |s: f64| d * (-s / t_v).exp();
    for (h, lags) in [(0.1, 301), (0.1, 302), (0.2, 151)] {
        let s: Vec<f64> = (0..lags).map(|j| h * j as f64).collect();
        let w = s[lags - 1];
        let unit = exact_unit(&s, c, 7.0);
        let gk = vacf::estimate(&[&unit], lags, w, Dim::Three, "replica", "T", "dsmc_msd");
        // The exact windowed integral, (4/d^2) d t_v (1 - exp(-W/t_v)).
        let exact = 4.0 * t_v / d * (1.0 - (-w / t_v).exp());
        let x = h / t_v;
        let ext_rel = gk.d_star / exact - 1.0;
        let trap = vacf::unit_integral(&unit, lags, Dim::Three);
        let trap_rel = trap.trapezoid[lags - 1] / exact - 1.0;
        // Euler–Maclaurin: trapezoid - I = (h^2/12)(C'(W) - C'(0)) = (h/t_v)^2/12 relative (+
        // O(h^4)); Simpson - I = (h^4/180)(C'''(W) - C'''(0)) = (h/t_v)^4/180 relative.
        assert!(
            (trap_rel / (x * x / 12.0) - 1.0).abs() < 0.01,
            "h = {h}: trapezoid relative error {trap_rel:e}, predicted {:e}",
            x * x / 12.0
        );
        assert!(
            (ext_rel / (x.powi(4) / 180.0) - 1.0).abs() < 0.25,
            "h = {h}, {lags} lags: extrapolated relative error {ext_rel:e}, predicted {:e}",
            x.powi(4) / 180.0
        );
        // The reported discretisation is the trapezoid's error (what Richardson removed).
        assert!(((gk.discretisation / exact) / (x * x / 12.0) - 1.0).abs() < 0.01);
        // The running integral ends at D* and starts at 0.
        assert_eq!(gk.running_integral[0], [0.0, 0.0]);
        assert_eq!(gk.running_integral[lags - 1][1], gk.d_star);
        assert!(gk.std_error.is_none() && gk.units == 1);
    }
}

#[test]
fn truncation_estimate_closes_a_short_window_of_an_exponential() {
    let (t_v, d, h) = (0.8, 2.0, 0.05);
    let lags = 49; // W = 2.4 = 3 t_v: 5 % of the integral is beyond the window
    let s: Vec<f64> = (0..lags).map(|j| h * j as f64).collect();
    let unit = exact_unit(&s, |x| d * (-x / t_v).exp(), 3.0);
    let gk = vacf::estimate(
        &[&unit],
        lags,
        s[lags - 1],
        Dim::Two,
        "trajectory",
        "T",
        "md",
    );
    let full = 4.0 * t_v / d;
    let tail = full * (-s[lags - 1] / t_v).exp();
    assert!(tail / full > 0.04);
    let t = gk.truncation.expect("truncation");
    // Exact for an exponential up to the quadrature error, (h/t_v)^4/180 = 8.5e-8 relative.
    assert!(
        ((gk.d_star + t) / full - 1.0).abs() < 1e-6,
        "{} + {t} vs {full}",
        gk.d_star
    );
    assert!((t / tail - 1.0).abs() < 1e-5, "{t} vs {tail}");
}

#[test]
fn a_non_uniform_md_like_grid_keeps_the_fourth_order_error() {
    // The MD's measured tau: a smooth, slightly non-uniform lag grid.
    let (t_v, d, h) = (1.0, 2.0, 0.1);
    let lags = 201;
    let s: Vec<f64> = (0..lags)
        .map(|j| {
            let x = j as f64;
            h * (x + 0.3 * (x / 9.0).sin())
        })
        .collect();
    let unit = exact_unit(&s, |x| d * (-x / t_v).exp(), 11.0);
    let gk = vacf::estimate(
        &[&unit],
        lags,
        s[lags - 1],
        Dim::Two,
        "trajectory",
        "T",
        "md",
    );
    let exact = 4.0 * t_v / d * (1.0 - (-s[lags - 1] / t_v).exp());
    let trap = vacf::unit_integral(&unit, lags, Dim::Two).trapezoid[lags - 1];
    // Local spacings up to 1.033 h: the trapezoid misses by ~ 1e-3, the extrapolation by
    // O(h^4) ~ 1e-6.
    assert!((trap / exact - 1.0) > 5e-4);
    assert!(
        (gk.d_star / exact - 1.0).abs() < 3e-6,
        "{}",
        gk.d_star / exact - 1.0
    );
}

#[test]
fn ou_velocity_in_a_file_and_the_coverage_of_the_error_bar() {
    // One DSMC MSD file (3D, 8 replicas, first-Sonine D* at alpha = 0.8), whose /vacf is an OU
    // velocity with 4 t_v/d = the file's D*.
    let dir = tempfile::tempdir().unwrap();
    let alpha = 0.8;
    let d_fs = haff_theory::d_star_first_sonine(alpha, Dim::Three);
    let t_v = 3.0 * d_fs / 4.0;
    let (h, lags) = (0.2, 51);
    let w = h * (lags - 1) as f64;
    let units = ou_units(8, 200, 3, t_v, h, 1000, 5, lags, 42);
    let v = SynthVacf {
        window_tau: w,
        origins_every_tau: 5.0 * h,
        from_tau: 0.0,
        unit: "replica",
        units,
        omit: vec![],
        lags_attr: None,
    };
    let path = common::write_dsmc_msd_vacf(dir.path(), alpha, None, &[], 9, Some(&v));
    let rep = analyse_paths(&[path], &Settings::default()).unwrap();
    let gk = rep.groups[0].green_kubo.as_ref().expect("green_kubo");
    let exact = 4.0 * t_v / 3.0 * (1.0 - (-w / t_v).exp());
    let se = gk.std_error.unwrap();
    assert_eq!(gk.units, 8);
    eprintln!("OU file: D*_GK = {} +- {se}, exact {exact}", gk.d_star);
    // 8 replicas: the t variate (7 dof) mapped to z; |z| < 4 fails falsely with p = 6e-5.
    let z = haff_numerics::stats::t_to_z((gk.d_star - exact) / se, 7.0);
    assert!(
        z.abs() < 4.0,
        "D*_GK = {} +- {se}, exact {exact}, z = {z}",
        gk.d_star
    );
    assert!(se / exact < 0.02, "relative se {}", se / exact);

    // Coverage: 1000 repetitions of 10 units; z = Phi^-1(F_t(t; 9)) of (D - exact)/se; P(|z| < 2)
    // = 0.9545, binomial sd sqrt(p(1-p)/n) = 0.0066: a 4 sd band [0.928, 0.981].
    let (t_v, h, lags) = (1.0, 0.25, 33);
    let w = h * (lags - 1) as f64;
    let exact = 4.0 * t_v / 2.0 * (1.0 - (-w / t_v).exp());
    let n = 1000;
    let mut inside = 0;
    let mut z_sum = 0.0;
    for rep in 0..n {
        let units = ou_units(10, 10, 2, t_v, h, 400, 4, lags, 1000 + rep);
        let refs: Vec<&VacfUnit> = units.iter().collect();
        let gk = vacf::estimate(&refs, lags, w, Dim::Two, "trajectory", "T", "md");
        let t = (gk.d_star - exact) / gk.std_error.unwrap();
        let z = haff_numerics::stats::t_to_z(t, 9.0);
        z_sum += z;
        if z.abs() < 2.0 {
            inside += 1;
        }
    }
    let rate = inside as f64 / n as f64;
    eprintln!(
        "coverage P(|z| < 2) = {rate} over {n} repetitions, mean z {}",
        z_sum / n as f64
    );
    assert!((0.928..=0.981).contains(&rate), "coverage {rate}");
    // No bias: the mean z of 1000 repetitions has sd 1/sqrt(1000) = 0.032.
    let mean_z = z_sum / n as f64;
    assert!(mean_z.abs() < 4.0 / (n as f64).sqrt(), "mean z {mean_z}");
}

/// A DSMC file with a /vacf of 8 small OU units, modified by `f`, analysed: the file's other
/// estimates are kept (its MSD D*), it has no Green–Kubo D*, and the group's note says why:
/// the note's text.
fn malformed(f: impl FnOnce(&mut SynthVacf)) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut v = SynthVacf {
        window_tau: 2.0,
        origins_every_tau: 0.5,
        from_tau: 1.0,
        unit: "replica",
        units: ou_units(8, 5, 3, 0.5, 0.1, 60, 5, 21, 3),
        omit: vec![],
        lags_attr: None,
    };
    f(&mut v);
    let path = common::write_dsmc_msd_vacf(dir.path(), 0.8, None, &[], 9, Some(&v));
    let rep = analyse_paths(&[path], &Settings::default()).expect("the rest of the file analyses");
    let g = &rep.groups[0];
    assert!(
        g.green_kubo.is_none(),
        "a malformed /vacf gave a Green-Kubo D*"
    );
    assert!(
        g.d_star.is_some(),
        "the MSD D* was lost with the malformed /vacf"
    );
    g.notes
        .iter()
        .find(|n| n.starts_with("Green-Kubo D* not computed"))
        .cloned()
        .unwrap_or_else(|| panic!("no note on the malformed /vacf: {:?}", g.notes))
}

#[test]
fn malformed_files_give_named_errors() {
    type Case = (
        &'static str,
        Box<dyn FnOnce(&mut SynthVacf)>,
        &'static [&'static str],
    );
    let cases: Vec<Case> = vec![
        (
            "missing element",
            Box::new(|v| v.omit = vec!["origins"]),
            &["group /vacf/origins", "not found"],
        ),
        (
            "no elements, attributes present",
            Box::new(|v| v.omit = vec!["value", "lag_tau", "origins"]),
            &["group /vacf", "not found", "vacf_lags"],
        ),
        (
            "missing attribute",
            Box::new(|v| v.omit = vec!["vacf_window_tau"]),
            &["vacf_window_tau", "not found"],
        ),
        (
            "missing string attribute",
            Box::new(|v| v.omit = vec!["vacf_temperature"]),
            &["vacf_temperature", "not found"],
        ),
        (
            "width",
            Box::new(|v| v.lags_attr = Some(22)),
            &["/vacf/value/value", "width 168", "8 x 22"],
        ),
        (
            "no lags",
            Box::new(|v| v.lags_attr = Some(0)),
            &["vacf_lags", "allowed: >= 1"],
        ),
        (
            "a lag no origin reached holds a value",
            Box::new(|v| {
                for u in &mut v.units {
                    let last = u.origins.len() - 1;
                    u.origins[last] = 0.0;
                    u.lag_tau[last] = 0.0;
                }
            }),
            &["/vacf/value/value", "unit 0, lag 20: no origin reached it"],
        ),
        (
            "window",
            Box::new(|v| v.window_tau = -1.0),
            &["vacf_window_tau", "-1", "allowed"],
        ),
        (
            "origins grow",
            Box::new(|v| v.units[2].origins[5] = v.units[2].origins[4] + 1.0),
            &["/vacf/origins/value", "unit 2, lag 5", "more than"],
        ),
        (
            "origins not whole",
            Box::new(|v| v.units[0].origins[3] += 0.5),
            &["/vacf/origins/value", "unit 0, lag 3", "not a whole number"],
        ),
        (
            "lag 0",
            Box::new(|v| v.units[1].lag_tau[0] = 0.1),
            &["/vacf/lag_tau/value", "unit 1, lag 0"],
        ),
        (
            "mean lag not increasing",
            Box::new(|v| {
                let o = v.units[3].origins[8];
                v.units[3].lag_tau[8] = 0.65 * o;
            }),
            &[
                "/vacf/lag_tau/value",
                "unit 3: mean lag 0.65",
                "not uniform in tau",
            ],
        ),
        (
            "lag beyond the window",
            Box::new(|v| v.window_tau = 1.5),
            &["/vacf/lag_tau/value", "beyond vacf_window_tau = 1.5"],
        ),
        (
            "non-finite",
            Box::new(|v| v.units[7].value[9] = f64::NAN),
            &["/vacf/value/value", "not finite"],
        ),
        (
            "lag 0 value",
            Box::new(|v| v.units[4].value[0] = 0.0),
            &["/vacf/value/value", "unit 4, lag 0"],
        ),
    ];
    for (what, f, expect) in cases {
        let msg = malformed(f);
        assert!(msg.contains("alpha_0.8000.h5"), "{what}: no file in {msg}");
        for e in expect {
            assert!(msg.contains(e), "{what}: {e:?} not in {msg}");
        }
    }
}

/// MD trajectories at alpha = 0.8 (2D), each with one OU unit whose 4 t_v/d is the files' MSD
/// D* (first Sonine (E 31)).
fn md_files(
    dir: &std::path::Path,
    n: i64,
    window_of: impl Fn(i64) -> f64,
) -> Vec<std::path::PathBuf> {
    let d_fs = haff_theory::d_star_first_sonine(0.8, Dim::Two);
    let t_v = d_fs / 2.0;
    (0..n)
        .map(|i| {
            let mut t = SynthMd::new(0.8, i);
            let w = window_of(i);
            t.vacf = Some(SynthVacf {
                window_tau: w,
                origins_every_tau: 0.5,
                from_tau: 5.0,
                unit: "trajectory",
                units: ou_units(1, 400, 2, t_v, 0.1, 150, 5, 51, 77 + i as u64),
                omit: vec![],
                lags_attr: None,
            });
            t.write(dir)
        })
        .collect()
}

#[test]
fn reports_show_both_estimators_and_nothing_without_vacf() {
    let dir = tempfile::tempdir().unwrap();
    let files = md_files(dir.path(), 6, |_| 5.0);
    let rep = analyse_paths(&files, &Settings::default()).unwrap();
    let json: serde_json::Value = serde_json::from_str(&to_json(&rep).unwrap()).unwrap();
    let g = &json["groups"][0];
    let k = &g["green_kubo"];
    for key in [
        "d_star",
        "std_error",
        "window_tau",
        "discretisation",
        "truncation",
        "difference",
        "difference_std_error",
    ] {
        assert!(k[key].as_f64().is_some_and(f64::is_finite), "{key}: {k}");
    }
    assert_eq!(k["units"], 6);
    assert_eq!(k["window_tau"], 5.0);
    assert_eq!(k["difference_method"], "paired");
    let ri = k["running_integral"].as_array().unwrap();
    assert_eq!(ri.len(), 51);
    assert_eq!(ri[50][1], k["d_star"]);
    // The paired difference is the mean GK minus the MSD D*.
    let diff = k["difference"].as_f64().unwrap();
    let msd = g["d_star"]["value"].as_f64().unwrap();
    assert!((diff - (k["d_star"].as_f64().unwrap() - msd)).abs() < 1e-12);
    // Both unbiased for the same D* (independent synthetic noise): |z| < 4 (false failure
    // 6e-5 for a t with 5 dof mapped to z).
    let z = k["difference_z"].as_f64().unwrap();
    eprintln!("MD: GK {} MSD {msd} difference {diff} z {z}", k["d_star"]);
    assert!(
        z.abs() < 4.0,
        "GK - MSD = {diff} +- {}, z = {z}",
        k["difference_std_error"]
    );
    let text = to_table(&rep);
    for s in ["MSD slope S(t)", "Green-Kubo VACF", "GK - own", "paired"] {
        assert!(text.contains(s), "{s:?} not in\n{text}");
    }
    let csv = to_csv(&rep);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "green_kubo_d_star")
        .unwrap();
    assert_eq!(
        row[col].parse::<f64>().unwrap(),
        k["d_star"].as_f64().unwrap()
    );

    // The same trajectories without /vacf: no green_kubo, nothing printed.
    let plain = tempfile::tempdir().unwrap();
    let files: Vec<_> = (0..3)
        .map(|i| SynthMd::new(0.8, i).write(plain.path()))
        .collect();
    let rep = analyse_paths(&files, &Settings::default()).unwrap();
    let json = to_json(&rep).unwrap();
    assert!(!json.contains("green_kubo"), "{json}");
    assert!(!to_table(&rep).contains("Green-Kubo"));
    let csv = to_csv(&rep);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "green_kubo_d_star")
        .unwrap();
    assert_eq!(row[col], "");

    // Mixed: one trajectory without /vacf: not computed, and said so.
    let mixed = tempfile::tempdir().unwrap();
    let mut files = md_files(mixed.path(), 3, |_| 5.0);
    files.push(SynthMd::new(0.8, 9).write(mixed.path()));
    let rep = analyse_paths(&files, &Settings::default()).unwrap();
    assert!(rep.groups[0].green_kubo.is_none());
    assert!(rep.groups[0]
        .notes
        .iter()
        .any(|n| n.contains("Green-Kubo D* not computed: 1 of 4")));
}

#[test]
fn a_run_that_opened_no_origin_is_analysed_without_green_kubo() {
    // As the MD writer records a run whose tau never reached from_tau: one lag, no origin.
    let dir = tempfile::tempdir().unwrap();
    let none = VacfUnit {
        value: vec![0.0],
        lag_tau: vec![0.0],
        origins: vec![0.0],
    };
    let v = SynthVacf {
        window_tau: 4.0,
        origins_every_tau: 0.5,
        from_tau: 30.0,
        unit: "replica",
        units: vec![none; 8],
        omit: vec![],
        lags_attr: None,
    };
    let path = common::write_dsmc_msd_vacf(dir.path(), 0.8, None, &[], 9, Some(&v));
    let rep = analyse_paths(&[path], &Settings::default()).unwrap();
    let g = &rep.groups[0];
    assert!(g.green_kubo.is_none() && g.d_star.is_some());
    assert!(
        g.notes
            .iter()
            .any(|n| n.contains("Green-Kubo D* not computed")
                && n.contains("alpha_0.8000.h5: unit 0 of /vacf reached 0 lag(s)")),
        "{:?}",
        g.notes
    );
    // Trailing lags no origin reached (an MD trajectory whose last origins were cut by the
    // run's end reach fewer lags than the first): integrated over the lags every unit reached,
    // and said so.
    let dir = tempfile::tempdir().unwrap();
    let mut units = ou_units(8, 20, 3, 0.9, 0.1, 100, 5, 21, 8);
    for u in &mut units[..3] {
        for j in 18..21 {
            u.value[j] = 0.0;
            u.lag_tau[j] = 0.0;
            u.origins[j] = 0.0;
        }
    }
    let v = SynthVacf {
        window_tau: 2.0,
        origins_every_tau: 0.5,
        from_tau: 2.0,
        unit: "replica",
        units,
        omit: vec![],
        lags_attr: None,
    };
    let path = common::write_dsmc_msd_vacf(dir.path(), 0.8, None, &[], 9, Some(&v));
    let rep = analyse_paths(&[path], &Settings::default()).unwrap();
    let g = &rep.groups[0];
    let k = g.green_kubo.as_ref().unwrap();
    assert_eq!(k.lags, 18);
    assert!(
        g.notes
            .iter()
            .any(|n| n.contains("integrated over the 18 lags every unit reached")),
        "{:?}",
        g.notes
    );
}

#[test]
fn md_files_of_other_windows_are_not_one_ensemble() {
    let dir = tempfile::tempdir().unwrap();
    let files = md_files(dir.path(), 3, |i| if i == 2 { 6.0 } else { 5.0 });
    let rep = analyse_paths(&files, &Settings::default()).expect("the MSD analysis is kept");
    let g = &rep.groups[0];
    assert!(g.green_kubo.is_none() && g.d_star.is_some());
    assert!(
        g.notes
            .iter()
            .any(|e| e.starts_with("Green-Kubo D* not computed")
                && e.contains("alpha_0.8000_traj_002.h5")
                && e.contains("not one ensemble")),
        "{:?}",
        g.notes
    );
}

#[test]
fn dsmc_report_pairs_per_replica() {
    let dir = tempfile::tempdir().unwrap();
    let d_fs = haff_theory::d_star_first_sonine(0.8, Dim::Three);
    let v = SynthVacf {
        window_tau: 4.0,
        origins_every_tau: 0.5,
        from_tau: 2.0,
        unit: "replica",
        units: ou_units(8, 100, 3, 3.0 * d_fs / 4.0, 0.1, 200, 5, 41, 5),
        omit: vec![],
        lags_attr: None,
    };
    let path = common::write_dsmc_msd_vacf(dir.path(), 0.8, None, &[], 9, Some(&v));
    let rep = analyse_paths(&[path], &Settings::default()).unwrap();
    let g = &rep.groups[0];
    let k = g.green_kubo.as_ref().unwrap();
    assert_eq!((k.units, k.difference_method), (8, Some("paired")));
    assert_eq!(k.compared_with, "dsmc_msd");
    let text = to_table(&rep);
    assert!(
        text.contains("MSD slope ") && text.contains("Green-Kubo VACF"),
        "{text}"
    );
}
