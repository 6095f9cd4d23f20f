//! `haff_analysis::hcs::assess`, the HCS verdict of one alpha from in-memory series (the API
//! the MD runner calls at the end of each alpha), and the Haff analysis beneath it, on
//! synthetic ensembles with a known answer:
//!
//! - Haff's law (E 9) with zeta* of (E 14) and a random walk in ln T: no warning; the per-block
//!   false-alarm rate of the departure test is `P(|Z| > k)`, what its `k` implies, whatever the
//!   number of trajectories (measured over 400 ensembles at k = 1.5 and 2), and the rate of a
//!   declared departure at the default k = 3 is below the union bound of its blocks.
//! - The same, cooling 30 % slower from tau_c on: one warning, naming alpha, an onset within one
//!   analysis block of tau_c, "above" Haff's law.
//! - One trajectory: the departure test is "not tested", said in the warnings.
//! - A trajectory whose fit fails is left out of the zeta* mean and listed (never zeta* = 0); if
//!   all fail, no zeta* at all.
//! - T from 1 to 1e-320 (below the normal f64 range): zeta* to round-off.

mod common;

use std::path::{Path, PathBuf};

use common::SynthMd;
use haff_analysis::haff::{self, Cooling, HaffSetup};
use haff_analysis::hcs::{assess, HcsAssessment, HcsMember, HcsSetup, HomogeneitySlices};
use haff_analysis::plateau::block_bounds;
use haff_analysis::stats::{mean_and_std_error, normal_two_sided_p};
use haff_analysis::Settings;
use haff_theory::{zeta_star, Dim};

/// The in-memory series of a synthetic ensemble.
struct Ensemble {
    paths: Vec<PathBuf>,
    series: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    ones: Vec<f64>,
}

fn ensemble(files: &[SynthMd]) -> Ensemble {
    Ensemble {
        paths: files
            .iter()
            .map(|f| PathBuf::from(format!("traj_{:03}.h5", f.trajectory)))
            .collect(),
        series: files
            .iter()
            .map(|f| {
                let (t, l, tau, _) = f.series();
                (t, l, tau)
            })
            .collect(),
        ones: vec![1.0; files[0].samples + 1],
    }
}

fn run(e: &Ensemble, setup: &HcsSetup, homogeneity: bool) -> HcsAssessment {
    let members: Vec<HcsMember> = e
        .series
        .iter()
        .zip(&e.paths)
        .map(|((t, l, tau), p)| HcsMember {
            source: p.as_path(),
            time: t,
            ln_temperature: l,
            tau,
            // An ideal gas: every ratio to ideal exactly 1.
            homogeneity: homogeneity.then_some(HomogeneitySlices {
                density_rms: &e.ones,
                density_rms_ideal: &e.ones,
                flow_energy_ratio: &e.ones,
                flow_energy_ratio_ideal: &e.ones,
            }),
        })
        .collect();
    assess(setup, &members).expect("assessment")
}

fn setup_of(s: &SynthMd) -> HcsSetup {
    let (n, g_e, _) = s.scene();
    HcsSetup::new(s.alpha, Dim::Two, n, g_e)
}

fn haff_members(alpha: f64, m: usize, seed: u64, slow: Option<(f64, f64)>) -> Vec<SynthMd> {
    (0..m)
        .map(|j| {
            let mut s = SynthMd::new(alpha, j as i64);
            s.seed = seed * 1000 + j as u64;
            s.ln_t_walk = 0.002;
            s.slow_down = slow;
            s
        })
        .collect()
}

#[test]
fn setup_uses_the_default_rules_of_haff_analyze() {
    let s = HcsSetup::new(0.8, Dim::Two, 0.01, 1.0);
    assert_eq!(s.settings, Settings::default());
    assert!((s.nu0_initial - haff_theory::nu0(0.01, 1.0, 1.0, 1.0, Dim::Two)).abs() < 1e-18);
}

#[test]
fn haff_ensemble_gives_no_warning() {
    for seed in 0..8 {
        let files = haff_members(0.8, 10, seed, None);
        let a = run(&ensemble(&files), &setup_of(&files[0]), true);
        let w = a.warnings();
        assert!(w.is_empty(), "seed {seed}: {w:?}");
        assert!(!a.left_hcs());
        let h = a.haff.as_ref().expect("Haff analysis");
        assert_eq!(h.departs, Some(false));
        let v = a.verdict();
        assert_eq!(
            (v.clustering, v.vortices, v.haff_departure),
            (Some(false), Some(false), Some(false))
        );
    }
}

#[test]
fn slower_cooling_is_named_from_its_onset_within_one_block() {
    let tau_c = 12.0;
    for seed in 0..6 {
        let files = haff_members(0.8, 10, 50 + seed, Some((tau_c, 0.3)));
        let a = run(&ensemble(&files), &setup_of(&files[0]), false);
        let h = a.haff.as_ref().expect("Haff analysis");
        let b = h.departure_block.expect("a departure");
        let (s, e) = a.bounds[b];
        let width = a.tau[e] - a.tau[s];
        let from = h.departure_tau.expect("departure tau");
        eprintln!(
            "seed {seed}: departure from tau = {from:.3} (block {b}, width {width:.3}), excess {:?}",
            h.excess_at_departure
        );
        assert!(
            (from - tau_c).abs() <= width,
            "seed {seed}: onset at tau = {from}, the input's {tau_c}, block width {width}"
        );
        assert!(h.excess_at_departure.unwrap() > 0.0);
        let w = a.warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].starts_with("alpha = 0.8: ")
                && w[0].contains(&format!("from tau = {from:.2}"))
                && w[0].contains("above Haff's law")
                && w[0].contains("observables/temperature")
                && w[0].contains("homogeneity = true"),
            "{}",
            w[0]
        );
        assert!(a.left_hcs());
    }
}

#[test]
fn false_alarm_rate_is_what_k_implies() {
    // Under Haff's law the block statistic is Student-t with m - 1 degrees of freedom, mapped
    // to a normal variate: a block is flagged with probability P(|Z| > k), whatever m. The
    // blocks of one ensemble are correlated (a random walk persists), so the error of the
    // measured rate is taken from the scatter of the per-ensemble rates.
    let ensembles = 400;
    let m = 6;
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); 2];
    let mut departures = 0;
    let mut blocks_tested = 0;
    for seed in 0..ensembles {
        let files = haff_members(0.8, m, 10_000 + seed, None);
        let e = ensemble(&files);
        for (r, k) in rates.iter_mut().zip([1.5, 2.0]) {
            let mut setup = setup_of(&files[0]);
            setup.settings.haff_sigmas = k;
            let a = run(&e, &setup, false);
            let h = a.haff.as_ref().unwrap();
            let tested: Vec<_> = h.blocks.iter().filter(|b| b.tested).collect();
            r.push(tested.iter().filter(|b| b.flagged).count() as f64 / tested.len() as f64);
        }
        let a = run(&e, &setup_of(&files[0]), false);
        let h = a.haff.as_ref().unwrap();
        blocks_tested = h.blocks.len();
        if h.departs == Some(true) {
            eprintln!(
                "seed {seed}: departure block {:?} of {}",
                h.departure_block,
                h.blocks.len() + 2
            );
        }
        departures += usize::from(h.departs == Some(true));
    }
    for (r, k) in rates.iter().zip([1.5, 2.0]) {
        let (rate, se) = mean_and_std_error(r);
        let expected = normal_two_sided_p(k);
        eprintln!("k = {k}: flagged fraction {rate:.4} +- {se:.4}, P(|Z| > k) = {expected:.4}");
        assert!(
            (rate - expected).abs() < 4.0 * se,
            "k = {k}: rate {rate} +- {se} against {expected}"
        );
        // Teeth: the unmapped t test (5 degrees of freedom) would flag 0.195 at k = 1.5 and
        // 0.102 at k = 2, many standard errors away.
        assert!(se < 0.25 * expected, "se {se}");
    }
    // A declared departure needs a flagged block: at most the sum over blocks of P(|Z| > 3).
    let bound = blocks_tested as f64 * normal_two_sided_p(3.0) * ensembles as f64;
    eprintln!("k = 3: {departures} departures in {ensembles} ensembles (union bound {bound:.1})");
    assert!(
        (departures as f64) < bound + 4.0 * bound.sqrt(),
        "{departures} false departures, bound {bound}"
    );
}

#[test]
fn one_trajectory_is_not_tested_and_says_so() {
    let files = haff_members(0.8, 1, 7, None);
    let a = run(&ensemble(&files), &setup_of(&files[0]), false);
    let h = a.haff.as_ref().unwrap();
    assert_eq!(h.departs, None);
    assert!(h.zeta_star_std_error.is_none());
    let w = a.warnings();
    assert!(
        w.iter()
            .any(|w| w.contains("not tested") && w.contains("at least 2")),
        "{w:?}"
    );
    assert!(!a.left_hcs());
}

#[test]
fn bad_series_are_errors_naming_the_member() {
    let files = haff_members(0.8, 2, 9, None);
    let mut e = ensemble(&files);
    let setup = setup_of(&files[0]);
    e.series[1].2[5] = e.series[1].2[4];
    let members: Vec<HcsMember> = e
        .series
        .iter()
        .zip(&e.paths)
        .map(|((t, l, tau), p)| HcsMember {
            source: p,
            time: t,
            ln_temperature: l,
            tau,
            homogeneity: None,
        })
        .collect();
    let err = assess(&setup, &members).unwrap_err().to_string();
    assert!(
        err.contains("traj_001.h5") && err.contains("tau") && err.contains("sample 5"),
        "{err}"
    );
    let err = assess(&setup, &[]).unwrap_err().to_string();
    assert!(err.contains("no trajectory"), "{err}");
}

/// Noise-free Haff curves (E 9) of `m` members on a grid equal in tau, `ln T = -2 zeta* tau`.
fn exact_haff(
    alpha: f64,
    tau_end: f64,
    samples: usize,
) -> (HaffSetup, Vec<f64>, Vec<f64>, Vec<f64>) {
    let s = SynthMd::new(alpha, 0);
    let (n, g_e, _) = s.scene();
    let h = haff_theory::HaffCooling::new(alpha, Dim::Two, n, 1.0, 1.0, 1.0, g_e);
    let zs = zeta_star(alpha, Dim::Two);
    let tau: Vec<f64> = (0..=samples)
        .map(|i| tau_end * i as f64 / samples as f64)
        .collect();
    let time: Vec<f64> = tau.iter().map(|&t| h.time(t)).collect();
    let ln_t: Vec<f64> = tau.iter().map(|&t| -2.0 * zs * t).collect();
    (
        HaffSetup {
            alpha,
            dim: Dim::Two,
            number_density: n,
            contact_value: g_e,
            sigmas: 3.0,
            zeta_star: haff_theory::zeta_star(alpha, Dim::Two),
        },
        tau,
        time,
        ln_t,
    )
}

#[test]
fn a_failed_fit_is_left_out_and_listed_never_zero() {
    let (setup, tau, time, ln_t) = exact_haff(0.8, 20.0, 400);
    let mut broken = ln_t.clone();
    broken[17] = f64::NAN;
    let still = vec![time[3]; time.len()]; // every sample at one time: no line
    let members = [
        Cooling {
            time: &time,
            ln_temperature: &ln_t,
        },
        Cooling {
            time: &time,
            ln_temperature: &broken,
        },
        Cooling {
            time: &still,
            ln_temperature: &ln_t,
        },
        Cooling {
            time: &time,
            ln_temperature: &ln_t,
        },
    ];
    let bounds = block_bounds(&tau, 20);
    let n = tau.len();
    let r = haff::analyse(&members, &setup, &bounds, &tau, &tau, n - 1, 20).expect("two fit");
    let zs = zeta_star(0.8, Dim::Two);
    eprintln!(
        "zeta* = {} ({zs}); failed {:?}",
        r.zeta_star, r.failed_members
    );
    // The two good members are exact Haff curves: their mean is the input to round-off; a
    // failed member counted as zeta* = 0 would give half of it.
    assert!((r.zeta_star / zs - 1.0).abs() < 1e-12, "{}", r.zeta_star);
    assert_eq!(r.fitted_members, 2);
    let failed: Vec<usize> = r.failed_members.iter().map(|f| f.member).collect();
    assert_eq!(failed, vec![1, 2]);
    assert!(
        r.failed_members[0].reason.contains("sample 17"),
        "{:?}",
        r.failed_members
    );
    assert!(r.failed_members[1]
        .reason
        .contains("do not determine a line"));
    assert_eq!(r.member_zeta_star[1], None);
    assert_eq!(r.member_zeta_star[2], None);
    // All members failing: no zeta* at all, and the reasons.
    let bad = [members[1], members[2]];
    let e = haff::analyse(&bad, &setup, &bounds, &tau, &tau, n - 1, 20).unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains("no trajectory could be fitted") && e.contains("trajectory 1"),
        "{e}"
    );
}

#[test]
fn haff_fit_holds_below_the_f64_range() {
    // T from 1 to 1e-320 (subnormal) along Haff's law; T itself would underflow the old fit's
    // weights T^-1 at 1e-308.
    let zs = zeta_star(0.5, Dim::Two);
    let tau_end = 320.0 * std::f64::consts::LN_10 / (2.0 * zs);
    let (setup, tau, time, ln_t) = exact_haff(0.5, tau_end, 3000);
    assert!(ln_t[ln_t.len() - 1].exp() < 1e-319);
    let path = Path::new("synthetic.h5");
    let members: Vec<HcsMember> = (0..3)
        .map(|_| HcsMember {
            source: path,
            time: &time,
            ln_temperature: &ln_t,
            tau: &tau,
            homogeneity: None,
        })
        .collect();
    let hs = HcsSetup::new(0.5, Dim::Two, setup.number_density, setup.contact_value);
    let a = assess(&hs, &members).unwrap();
    let h = a.haff.as_ref().unwrap();
    eprintln!(
        "zeta* = {:.17} against {zs:.17}: {:.2e}",
        h.zeta_star,
        (h.zeta_star / zs - 1.0).abs()
    );
    // Round-off only (see file_rules.rs for the bound): 1e-12.
    assert!((h.zeta_star / zs - 1.0).abs() < 1e-12, "{}", h.zeta_star);
    assert!(h.max_deviation_from_theory < 1e-10);
    assert_eq!(h.departs, Some(false));
    // The curve: ln of the mean T is exact where T underflows.
    let last = h.curve.ln_temperature.len() - 1;
    assert!(h.curve.ln_temperature[last] < -700.0);
    assert!(h.curve.temperature.iter().all(|t| t.is_finite()));
    // Warnings: only that homogeneity was not recorded? No: that is a note, not a warning.
    assert!(a.warnings().is_empty(), "{:?}", a.warnings());
}
