//! The sine fit window's end rule (cut at the first sample whose mean amplitude is not above
//! `snr` standard errors) is data-dependent; this checks on synthetic data with a known decay
//! rate that the whole estimator (window rule, plateau start, weighted fit, jackknife error)
//! is unbiased at its stated error and that the stated error matches the scatter.
//!
//! Synthetic data with the structure the DSMC's layer amplitude estimator produces: `R`
//! replicas, each an amplitude `A0 exp(-s_D tau) + N(0, sigma_r^2)`, independent per sample and
//! replica; the analysis averages over replicas and takes the standard error between them.
//! The signal-to-noise at tau = 0 is `A0 / (sigma_r / sqrt(R))`.
//!
//! The second test runs the default procedure (start from the data too) with the same checks.
//!
//! Over `M` seeded realisations of each case with estimates `x_m` and reported errors `e_m`,
//! the bias of `mean(x)` and the ratio `rms(e) / scatter(x)` are checked (bands in the doc of
//! `check`).

mod common;

use haff_analysis::plateau::PlateauRule;
use haff_analysis::sine::{analyse, SineInput};
use haff_theory::{sine_decay_rate, Dim};

const M: usize = 2000;
const R: usize = 10;
const BLOCKS: usize = 10;

struct Outcome {
    mean: f64,
    scatter: f64,
    rms_error: f64,
    rms_error_se: f64,
    failures: usize,
}

fn run_case(snr0: f64, decays: f64, seed: u64, rule: &PlateauRule) -> (f64, Outcome) {
    let (d_star, k, dim) = (1.0, 0.2, Dim::Three);
    let s_d = sine_decay_rate(d_star, k, dim);
    let n = 80;
    // The series spans `decays` e-foldings.
    let tau: Vec<f64> = (0..n)
        .map(|i| i as f64 * decays / s_d / (n - 1) as f64)
        .collect();
    let a0 = 0.5;
    let sigma_r = a0 / snr0 * (R as f64).sqrt();
    let mut rng = common::rng(seed);
    let mut est = Vec::with_capacity(M);
    let mut err2 = Vec::with_capacity(M);
    let mut failures = 0;
    let mut amp = vec![vec![0.0; R]; n];
    for _ in 0..M {
        for (i, &t) in tau.iter().enumerate() {
            let mean = a0 * (-s_d * t).exp();
            for a in amp[i].iter_mut() {
                *a = mean + sigma_r * common::gauss(&mut rng);
            }
        }
        let input = SineInput {
            tau: &tau,
            t_nu0: &tau,
            amplitude: &amp,
            k,
            dim,
        };
        match analyse(&input, BLOCKS, rule, 3.0, 0.8) {
            Ok(rep) => {
                est.push(rep.decay_rate);
                err2.push(rep.decay_rate_std_error.powi(2));
            }
            Err(_) => failures += 1,
        }
    }
    let m = est.len() as f64;
    let mean = est.iter().sum::<f64>() / m;
    let scatter = (est.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    let ms = err2.iter().sum::<f64>() / m;
    let ms_sd = (err2.iter().map(|x| (x - ms).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    let rms_error = ms.sqrt();
    // d sqrt(ms) = d ms / (2 sqrt(ms)).
    let rms_error_se = ms_sd / m.sqrt() / (2.0 * rms_error);
    (
        s_d,
        Outcome {
            mean,
            scatter,
            rms_error,
            rms_error_se,
            failures,
        },
    )
}

/// Signal-to-noise at tau = 0 and e-foldings spanned by the series: with 80 samples the
/// expected amplitude reaches 3 standard errors inside the series in all but (1000, 3).
const CASES: [(f64, f64); 6] = [
    (30.0, 2.0),
    (30.0, 6.0),
    (100.0, 2.0),
    (100.0, 8.0),
    (1000.0, 3.0),
    (1000.0, 10.0),
];

/// Allowance above the band for an error that over-reports: the delete-one jackknife of the
/// complete procedure sees the end of the window (and the smoothly weighted start) move by a
/// sample when a replica is left out, a small non-smooth part that makes it conservative at
/// low signal-to-noise (measured: +5.5 % at snr0 = 30, 6 e-foldings with the start pinned,
/// +9.1 % with the default start; at most +5.7 % elsewhere). An under-report gets none.
const OVER_REPORT_ALLOWANCE: f64 = 0.04;

/// Largest relative standard error of `rms(e)` itself: an erratic error (a jackknife of a
/// discontinuous selection, whose values jump when the selection flips) has a heavy-tailed
/// `e_m` and fails this (measured: 0.007 with this procedure, 0.09 with the plateau start
/// held fixed in the jackknife).
const MAX_RMS_ERROR_SPREAD: f64 = 0.015;

/// Runs every case; returns the failed checks.
///
/// - bias: `|mean(x) - s_D| < 3 se_mean`, `se_mean = scatter / sqrt(M)` (false-failure rate
///   0.27 % per case for a Gaussian mean);
/// - error: the ratio `rms(e) / scatter` within `[1 - 4 sd, 1 + 4 sd + OVER_REPORT_ALLOWANCE]`
///   with `sd^2 = 1 / (2 (M - 1)) + (se(rms e) / rms e)^2` (the chi-square spread of the sample
///   scatter, 1.6 % for M = 2000, and the measured spread of `rms(e)`; 4 sd: false-failure
///   rate 6e-5 per case), and `se(rms e) / rms e < MAX_RMS_ERROR_SPREAD`.
fn check(rule: &PlateauRule, seed: u64) -> Vec<String> {
    let mut bad = Vec::new();
    for (c, &(snr0, decays)) in CASES.iter().enumerate() {
        let (s_d, o) = run_case(snr0, decays, seed + c as u64, rule);
        let m = (M - o.failures) as f64;
        let se_mean = o.scatter / m.sqrt();
        let bias = o.mean - s_d;
        let ratio = o.rms_error / o.scatter;
        let spread = o.rms_error_se / o.rms_error;
        let sd = ((1.0 / (2.0 * (m - 1.0))) + spread.powi(2)).sqrt();
        let (lo, hi) = (1.0 - 4.0 * sd, 1.0 + 4.0 * sd + OVER_REPORT_ALLOWANCE);
        eprintln!(
            "snr0 {snr0:>6}, {decays:>4} e-foldings: s_D {s_d:.5}, mean {:.5}, bias {:+.2e} \
             ({:+.2} se_mean, {:+.3} % of s_D), scatter {:.2e}, rms error {:.2e} (spread \
             {spread:.4}), ratio {ratio:.3} (band {lo:.3}..{hi:.3}), failures {}",
            o.mean,
            bias,
            bias / se_mean,
            100.0 * bias / s_d,
            o.scatter,
            o.rms_error,
            o.failures
        );
        if o.failures > 0 {
            bad.push(format!(
                "snr0 {snr0}, {decays}: {} failed analyses",
                o.failures
            ));
        }
        if bias.abs() >= 3.0 * se_mean {
            bad.push(format!(
                "snr0 {snr0}, {decays}: bias {bias:e} >= 3 x {se_mean:e}"
            ));
        }
        if !(lo..=hi).contains(&ratio) {
            bad.push(format!(
                "snr0 {snr0}, {decays}: error ratio {ratio} outside {lo}..{hi}"
            ));
        }
        if spread >= MAX_RMS_ERROR_SPREAD {
            bad.push(format!(
                "snr0 {snr0}, {decays}: relative spread of rms(e) {spread} >= \
                 {MAX_RMS_ERROR_SPREAD} (an erratic error)"
            ));
        }
    }
    bad
}

/// The end rule alone: the plateau start is pinned to sample 0 (`min_blocks` = all blocks
/// leaves one candidate), which is right for data without a transient.
#[test]
fn end_rule_is_unbiased_and_its_error_matches_the_scatter() {
    let rule = PlateauRule {
        min_blocks: BLOCKS,
        ..PlateauRule::default()
    };
    let bad = check(&rule, 9100);
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The whole default procedure, the start chosen from the data too (smoothly weighted
/// candidate starts, `crates/analysis/src/sine.rs`), its error the jackknife of the complete
/// procedure. With the start chosen once and held fixed in the jackknife (the previous
/// error), this failed: ratio 0.70-0.93, spread of rms(e) up to 0.09.
#[test]
fn default_procedure_is_unbiased_and_its_error_matches_the_scatter() {
    let bad = check(&PlateauRule::default(), 9200);
    assert!(bad.is_empty(), "{bad:#?}");
}
