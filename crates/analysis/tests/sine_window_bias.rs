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
//! The second test runs the default procedure (plateau start from the data) and checks the
//! bias only, to a stated allowance (see its doc).
//!
//! Over `M` seeded realisations of each case with estimates `x_m` and reported errors `e_m`:
//! - bias: `|mean(x) - s_D| < 3 * scatter / sqrt(M)` (false-failure rate 0.27 % per case for a
//!   Gaussian mean);
//! - error: `rms(e) / scatter` within `1 +- 3 / sqrt(2 (M - 1))`, the 3-sigma band of the
//!   ratio of a sample standard deviation to the true one (chi-square with `M - 1` degrees of
//!   freedom, `sd(s)/sigma ~ 1/sqrt(2 (M - 1))`), widened by the relative spread of `rms(e)`
//!   itself measured from the `e_m` (added in quadrature).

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

/// Runs every case; returns the failed checks. The bias must be below `3 se_mean` and, if
/// `allowance` is given, may exceed it by up to `allowance * s_D`; `check_error` also checks
/// the error ratio.
fn check(rule: &PlateauRule, seed: u64, check_error: bool, allowance: f64) -> Vec<String> {
    let mut bad = Vec::new();
    for (c, &(snr0, decays)) in CASES.iter().enumerate() {
        let (s_d, o) = run_case(snr0, decays, seed + c as u64, rule);
        let m = (M - o.failures) as f64;
        let se_mean = o.scatter / m.sqrt();
        let bias = o.mean - s_d;
        let ratio = o.rms_error / o.scatter;
        let band =
            3.0 * ((1.0 / (2.0 * (m - 1.0))) + (o.rms_error_se / o.rms_error).powi(2)).sqrt();
        eprintln!(
            "snr0 {snr0:>6}, {decays:>4} e-foldings: s_D {s_d:.5}, mean {:.5}, bias {:+.2e} \
             ({:+.2} se_mean, {:+.3} % of s_D), scatter {:.2e}, rms error {:.2e}, ratio \
             {ratio:.3} (band 1 +- {band:.3}), failures {}",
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
        if bias.abs() >= 3.0 * se_mean + allowance * s_d {
            bad.push(format!(
                "snr0 {snr0}, {decays}: bias {bias:e} >= 3 x {se_mean:e}"
            ));
        }
        if check_error && (ratio - 1.0).abs() >= band {
            bad.push(format!(
                "snr0 {snr0}, {decays}: error ratio {ratio} outside 1 +- {band}"
            ));
        }
    }
    bad
}

/// The end rule alone: the plateau start is pinned to sample 0 (`min_blocks` = all blocks
/// leaves one candidate), which is right for data without a transient. Bias and error ratio.
#[test]
fn end_rule_is_unbiased_and_its_error_matches_the_scatter() {
    let rule = PlateauRule {
        min_blocks: BLOCKS,
        ..PlateauRule::default()
    };
    let bad = check(&rule, 9100, true, 0.0);
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The whole default procedure, the plateau start chosen from the data too. The start is a
/// pre-test (block 0 is dropped when it looks discrepant), whose choice the jackknife does not
/// see: it adds a small bias at low signal-to-noise and scatter the reported error misses
/// (measured: bias up to +0.22 % of s_D at snr0 = 30, error ratio 0.70-0.93; see
/// docs/reproducing.md). Asserted: bias below 3 se_mean + 0.5 % of s_D, half the 1 % bias in
/// D* the physics tests must detect (issue 13); the error ratio is printed, not asserted.
#[test]
fn default_procedure_is_unbiased_to_half_a_percent() {
    let bad = check(&PlateauRule::default(), 9200, false, 0.005);
    assert!(bad.is_empty(), "{bad:#?}");
}
