//! Haff's law in MD runs: the fitted cooling rate against theory, the deviation of T(t) from
//! the theory curve, and a flag when the cooling departs from Haff's law.
//!
//! Every formula works on `ln T` (T in units of T(0)), never on `T` itself: a long cooling run
//! takes `T` below the smallest f64 (about `1e-308`, subnormals to `5e-324`), while `ln T`
//! stays an ordinary number. `T^(-1/2) = exp(-ln T / 2)` is finite for `ln T > -1419.6`
//! (`T > 1e-616.5`) and `sqrt(T) = exp(ln T / 2)` never overflows there; that is the range of
//! this module (a run that cools further is reported as a failed fit, not as a number).
//!
//! # Fit
//!
//! Haff's law (E 9), `T(t) = T0 / (1 + zeta0 t / 2)^2`, is a straight line in `T^(-1/2)`:
//! `T^(-1/2) = a + c t` with `a = T0^(-1/2)` and `c = a zeta0 / 2`. Each trajectory is fitted by
//! least squares with errors proportional to `T^(-1/2)` (a constant relative error of T;
//! unweighted, the late samples, where `T^(-1/2)` is hundreds of times larger, would leave the
//! intercept undetermined) and a free intercept (which absorbs the short kinetic transient
//! after the switch-on of alpha, when the velocity distribution relaxes from the Maxwellian to
//! the HCS one and zeta is not yet constant). With `y = T^(-1/2)` and errors `y`, the sum of
//! squares is `sum ((y_i - a - c t_i) / y_i)^2 = sum (1 - a u_i - c v_i)^2` with
//! `u_i = sqrt(T_i) = exp(ln T_i / 2)` and `v_i = t_i u_i`: a linear least-squares problem in
//! `(a, c)` whose terms never overflow (`v = t sqrt(T)` stays of order `1/c` along Haff's law)
//! and whose underflowing terms (`u^2` of the coldest samples) are negligible against those of
//! the first samples, which every fit holds. It is solved by its 2x2 normal equations.
//! Then `zeta0 = 2 c / a` (1/time, time in sigma sqrt(m/T(0))) and, since `nu0 ~ sqrt(T)`
//! (E 35), `zeta* = zeta0 / (g_e nu0(T0)) = 2 c / (g_e nu0(T = 1))`, dimensionless, compared
//! with the first-Sonine `zeta*` of (E 14) (the Enskog factor `g_e` of (E 45) is divided out).
//! The error is the standard error between trajectories. The fit covers the homogeneous
//! period (see [`crate::homogeneity`]) up to the departure from Haff's law below, if any.
//!
//! A fit fails (degenerate samples, a non-positive intercept, a line that predicts no
//! positive temperature at a sample of the run, a non-finite input): the trajectory is then
//! left out of the zeta* mean and listed with the reason in [`HaffReport::failed_members`];
//! when no trajectory can be fitted the analysis fails with the reasons. No failed fit is
//! ever replaced by a number.
//!
//! # Deviation from theory
//!
//! `T_theory(t) = 1 / (1 + g_e zeta* nu0(0) t / 2)^2` ([`haff_theory::HaffCooling`], T(0) = 1),
//! in logs `ln T_theory = -2 ln(1 + zeta0 t / 2)`; reported: the largest `|<T/T_theory> - 1|`
//! over the samples (`T/T_theory = exp(ln T - ln T_theory)`), the mean over trajectories.
//!
//! # Departure flag ("running fit")
//!
//! The run is split into the analysis blocks. For each block `b >= 2`, each trajectory's Haff
//! line is fitted on all samples before the block and extrapolated over it; the block residual
//! of a trajectory is the mean of `T / T_predicted - 1 = expm1(ln T + 2 ln(a + c t))` over the
//! block's samples. Their mean over the `m` trajectories, divided by its standard error between
//! them, is a Student-t variate with `m - 1` degrees of freedom; it is mapped to the normal
//! variate of equal tail probability ([`crate::stats::t_to_z`], as in the plateau rule), and the
//! block is flagged when `|z| > k` (default `k = 3`): under Haff's law each block is then a
//! false alarm with probability `P(|Z| > k) = 0.27 %` at `k = 3`, whatever the number of
//! trajectories. Residuals below [`RESOLUTION`] are never flagged. The cooling departs from
//! Haff's law at the first flagged block whose next [`PERSISTENCE`] = 2 blocks are flagged
//! too, with residuals of the same sign (blocks past the end of the run count as flagged): a
//! persistent departure in one direction. Successive block residuals of one run are strongly
//! correlated (the fluctuations of ln T accumulate like a random walk), so a flagged block is
//! often followed by another; requiring two more keeps the false departures of a run that
//! follows Haff's law rare: 4 in 400 ensembles of 6 trajectories with 18 tested blocks
//! (`crates/analysis/tests/hcs_assess.rs`; 3 of them a flag of the last block alone, the price of seeing a
//! departure that begins at the end of a run), against 6 with one confirming block. Each block
//! alone is a false alarm with probability `P(|Z| > k)`. The test needs at least
//! two trajectories; with fewer it is reported as not made ([`HaffReport::departs`] is
//! `None`), never as "no departure".
//!
//! How much: with the final fit (which stops at the departure), `<T/T_fit> - 1` over the
//! departure block ([`HaffReport::excess_at_departure`]) and at the last sample
//! ([`HaffReport::excess_at_end`]). Positive: slower cooling than Haff's law, the signature of
//! clustering and of shear (vortex) modes; negative: faster.

use haff_theory::{nu0, Dim, HaffCooling};

use crate::error::{AnalysisError, Result};
use crate::stats::{mean, mean_and_std_error, t_to_z};

/// Blocks after a flagged block that must be flagged too, with a residual of the same sign,
/// for a departure (blocks past the end of the run count as flagged, so that a departure in
/// the last blocks is reported).
pub const PERSISTENCE: usize = 2;

/// Relative deviations of T below this are never flagged: they are below the accuracy of the
/// engine's energy accounting (the bound on the energy drift of an elastic run is
/// 1e-10; a factor 10 of margin), so a "departure" of that size would be round-off, not physics.
pub const RESOLUTION: f64 = 1e-9;

/// One trajectory's temperature history.
#[derive(Clone, Copy, Debug)]
pub struct Cooling<'a> {
    /// Real time since the switch-on, sigma sqrt(m/T(0)).
    pub time: &'a [f64],
    /// `ln(T / T(0))` (dimensionless), exact even where T itself underflows an f64.
    pub ln_temperature: &'a [f64],
}

/// Parameters of the comparison.
#[derive(Clone, Copy, Debug)]
pub struct HaffSetup {
    /// Restitution coefficient.
    pub alpha: f64,
    /// Dimension.
    pub dim: Dim,
    /// Number density (sigma^-d).
    pub number_density: f64,
    /// Contact value g_e (E 45).
    pub contact_value: f64,
    /// k of the departure test.
    pub sigmas: f64,
    /// The theory's reduced cooling rate `zeta*`: (E 14) for smooth particles, the rough
    /// particles' Maxwellian HCS rate (docs/kinetic_theory.md §9.3) for rough ones.
    pub zeta_star: f64,
}

/// The Haff line `T^(-1/2) = a + c t` of one trajectory (T in units of T(0), t in
/// sigma sqrt(m/T(0))).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HaffLine {
    /// `a = T0^(-1/2)` (dimensionless).
    pub intercept: f64,
    /// `c = a zeta0 / 2` (1/time).
    pub slope: f64,
}

impl HaffLine {
    /// Fits the line to samples `0..=last` of `c` (see the module docs). `Err` says why not.
    pub fn fit(c: &Cooling, last: usize) -> std::result::Result<HaffLine, String> {
        if last == 0 || last >= c.time.len() || last >= c.ln_temperature.len() {
            return Err(format!(
                "{} sample(s) for the fit; at least 2 are needed",
                (last + 1).min(c.time.len())
            ));
        }
        let (mut suu, mut suv, mut svv, mut su, mut sv) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..=last {
            let (t, l) = (c.time[i], c.ln_temperature[i]);
            if !(t.is_finite() && l.is_finite()) {
                return Err(format!("sample {i}: time {t} or ln T {l} is not finite"));
            }
            // u = sqrt(T), v = t sqrt(T).
            let u = (0.5 * l).exp();
            let v = t * u;
            if !(u.is_finite() && v.is_finite()) {
                return Err(format!(
                    "sample {i}: ln T = {l} at t = {t} is beyond the range of the fit"
                ));
            }
            suu += u * u;
            suv += u * v;
            svv += v * v;
            su += u;
            sv += v;
        }
        let det = suu * svv - suv * suv;
        if !(det.is_finite() && det > 1e-13 * suu * svv) {
            return Err(format!(
                "the {} samples do not determine a line (degenerate normal equations, \
                 determinant {det:.3e})",
                last + 1
            ));
        }
        let a = (su * svv - sv * suv) / det;
        let slope = (suu * sv - suv * su) / det;
        if !(a.is_finite() && slope.is_finite()) {
            return Err(format!(
                "the fitted line is not finite (a = {a}, c = {slope})"
            ));
        }
        if a <= 0.0 {
            return Err(format!(
                "fitted intercept a = {a:.4e} <= 0: T^(-1/2) = a + c t is no cooling curve \
                 with T(0) > 0"
            ));
        }
        Ok(HaffLine {
            intercept: a,
            slope,
        })
    }

    /// `ln T_line(t) = -2 ln(a + c t)`; `None` where the line predicts no temperature
    /// (`a + c t <= 0`).
    pub fn ln_temperature(&self, t: f64) -> Option<f64> {
        let y = self.intercept + self.slope * t;
        (y > 0.0 && y.is_finite()).then(|| -2.0 * y.ln())
    }

    /// `T / T_line(t) - 1` for a sample `(t, ln T)`, `expm1(ln T - ln T_line)` (accurate for
    /// small deviations); `None` where [`HaffLine::ln_temperature`] is.
    pub fn excess(&self, t: f64, ln_t: f64) -> Option<f64> {
        self.ln_temperature(t).map(|l| (ln_t - l).exp_m1())
    }
}

/// A trajectory left out of part of the Haff analysis, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MemberFailure {
    /// Index of the trajectory among the members given (file order).
    pub member: usize,
    /// The analysis block of the running fit (`None`: the final fit of zeta*).
    pub block: Option<usize>,
    /// Why.
    pub reason: String,
}

/// The departure test of one block.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HaffBlock {
    /// First sample of the block.
    pub first_sample: usize,
    /// Last sample.
    pub last_sample: usize,
    /// tau (E 36) at the first sample.
    pub tau_start: f64,
    /// Trajectories in the test (those whose running fit succeeded).
    pub members: usize,
    /// Mean relative residual `<T/T_predicted - 1>` of the extrapolated fit (`None`: no member).
    pub residual: Option<f64>,
    /// Its standard error between trajectories (`None`: fewer than two).
    pub std_error: Option<f64>,
    /// Normal variate of the test (`None`: not tested, or no scatter at all).
    pub z: Option<f64>,
    /// True if the block was tested (at least two trajectories).
    pub tested: bool,
    /// True if `|z| > k` and `|residual| > RESOLUTION` (no scatter: `|residual| > RESOLUTION`).
    pub flagged: bool,
}

/// The Haff analysis of one alpha.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HaffReport {
    /// Trajectories given.
    pub members: usize,
    /// Trajectories whose final fit succeeded (those in the zeta* mean).
    pub fitted_members: usize,
    /// Trajectories left out of the zeta* mean, with the reason.
    pub failed_members: Vec<MemberFailure>,
    /// Trajectories left out of a block of the departure test, with the block and reason.
    pub running_fit_failures: Vec<MemberFailure>,
    /// Mean fitted `zeta0` (1/time).
    pub zeta0: f64,
    /// Its standard error (`None`: fewer than two fitted trajectories).
    pub zeta0_std_error: Option<f64>,
    /// Measured `zeta* = zeta0 / (g_e nu0(0))`.
    pub zeta_star: f64,
    /// Its standard error between trajectories (`None`: fewer than two fitted trajectories).
    pub zeta_star_std_error: Option<f64>,
    /// First-Sonine zeta* (E 14).
    pub zeta_star_theory: f64,
    /// `100 (zeta*/theory - 1)` (null for alpha = 1).
    pub deviation_percent: Option<f64>,
    /// `(zeta* - theory)/se` (null without a standard error).
    pub deviation_std_errors: Option<f64>,
    /// Each trajectory's zeta* (`None`: its fit failed, see `failed_members`).
    pub member_zeta_star: Vec<Option<f64>>,
    /// Samples used in the fit (from the start).
    pub fit_samples: usize,
    /// Largest `|<T/T_theory> - 1|` over the samples.
    pub max_deviation_from_theory: f64,
    /// t nu0(0) where it occurs.
    pub max_deviation_t_nu0: f64,
    /// Largest `|<T/T_fit> - 1|` (fitted curves) over the samples.
    pub max_deviation_from_fit: f64,
    /// k of the departure test.
    pub departure_sigmas: f64,
    /// True if the cooling departs from Haff's law; `None` if the test could not be made
    /// (`departure_not_tested` says why).
    pub departs: Option<bool>,
    /// Why the departure test was not made.
    pub departure_not_tested: Option<String>,
    /// First block of the departure.
    pub departure_block: Option<usize>,
    /// tau (E 36) at the start of the departure block.
    pub departure_tau: Option<f64>,
    /// t nu0(0) there.
    pub departure_t_nu0: Option<f64>,
    /// `<T/T_fit> - 1` over the departure block (the fit ends at the departure).
    pub excess_at_departure: Option<f64>,
    /// `<T/T_fit> - 1` at the last sample, if the cooling departs.
    pub excess_at_end: Option<f64>,
    /// tau (E 36) of the last sample.
    pub end_tau: f64,
    /// The departure test per block (from block 2 on).
    pub blocks: Vec<HaffBlock>,
    /// Mean T over trajectories at sampled points (for plots).
    pub curve: HaffCurve,
}

/// Temperature curves for plots, at a subset of the samples.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct HaffCurve {
    /// t nu0(0).
    pub t_nu0: Vec<f64>,
    /// Mean of T over trajectories (T(0) = 1); 0 where it is below the f64 range (about
    /// 1e-308; see `ln_temperature`).
    pub temperature: Vec<f64>,
    /// `ln` of the mean of T over trajectories (log-sum-exp, exact where T underflows).
    pub ln_temperature: Vec<f64>,
    /// Standard error of the mean T (`None`: one trajectory).
    pub temperature_std_error: Vec<Option<f64>>,
    /// Mean of `T / T_theory`.
    pub ratio_to_theory: Vec<f64>,
}

/// `ln` of the mean of `exp(l_j)` and the standard error of that mean, without forming
/// `exp(l_j)` (which may underflow): `lmax + ln mean exp(l_j - lmax)`. The error is `None`
/// for fewer than two values.
fn log_mean_exp(l: &[f64]) -> (f64, Option<f64>) {
    let lmax = l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let scaled: Vec<f64> = l.iter().map(|v| (v - lmax).exp()).collect();
    let (m, se) = mean_and_std_error(&scaled);
    let scale = lmax.exp();
    (lmax + m.ln(), se.is_finite().then_some(se * scale))
}

fn std_error(v: &[f64]) -> (f64, Option<f64>) {
    let (m, se) = mean_and_std_error(v);
    (m, se.is_finite().then_some(se))
}

/// Runs the Haff analysis. `bounds` are the analysis blocks (common sample indices), `t_nu0`
/// the common axis, `tau` the mean reduced time, `fit_last` the last sample of the fit
/// (the end of the homogeneous period, or the last sample). Fails (`Insufficient`) only when
/// no trajectory can be fitted.
pub fn analyse(
    members: &[Cooling],
    setup: &HaffSetup,
    bounds: &[(usize, usize)],
    t_nu0: &[f64],
    tau: &[f64],
    fit_last: usize,
    curve_points: usize,
) -> Result<HaffReport> {
    let n = t_nu0.len();
    let nu_unit = nu0(setup.number_density, 1.0, 1.0, 1.0, setup.dim);
    let mut theory = HaffCooling::new(
        setup.alpha,
        setup.dim,
        setup.number_density,
        1.0,
        1.0,
        1.0,
        setup.contact_value,
    );
    theory.zeta_star = setup.zeta_star;
    // ln T_theory(t) = -2 ln(1 + zeta0 t / 2) (E 9), T(0) = 1.
    let ln_theory = |t: f64| -2.0 * (0.5 * theory.zeta0() * t).ln_1p();

    // A member with a non-finite or missing sample is left out of everything.
    let mut failed_members = Vec::new();
    let valid: Vec<bool> = members
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let bad = if c.time.len() < n || c.ln_temperature.len() < n {
                Some(format!(
                    "{} times and {} ln T values for {n} samples",
                    c.time.len(),
                    c.ln_temperature.len()
                ))
            } else {
                (0..n)
                    .find(|&i| !(c.time[i].is_finite() && c.ln_temperature[i].is_finite()))
                    .map(|i| {
                        format!(
                            "sample {i}: time {} or ln T {} is not finite",
                            c.time[i], c.ln_temperature[i]
                        )
                    })
            };
            if let Some(reason) = &bad {
                failed_members.push(MemberFailure {
                    member: j,
                    block: None,
                    reason: reason.clone(),
                });
            }
            bad.is_none()
        })
        .collect();
    let usable = || members.iter().enumerate().filter(|(j, _)| valid[*j]);
    if !valid.iter().any(|&v| v) {
        return Err(AnalysisError::Insufficient {
            alpha: setup.alpha,
            reason: format!(
                "Haff's law: no trajectory could be fitted ({})",
                failed_members
                    .iter()
                    .map(|f| format!("trajectory {}: {}", f.member, f.reason))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        });
    }

    // Running-fit departure test.
    let mut blocks = Vec::new();
    let mut running_fit_failures = Vec::new();
    for (b, &(s, e)) in bounds.iter().enumerate().skip(2) {
        let mut res = Vec::with_capacity(members.len());
        for (j, c) in usable() {
            let line = match HaffLine::fit(c, s) {
                Ok(l) => l,
                Err(reason) => {
                    running_fit_failures.push(MemberFailure {
                        member: j,
                        block: Some(b),
                        reason,
                    });
                    continue;
                }
            };
            let r: Option<Vec<f64>> = (s + 1..=e)
                .map(|i| line.excess(c.time[i], c.ln_temperature[i]))
                .collect();
            match r {
                Some(r) => res.push(mean(&r)),
                None => running_fit_failures.push(MemberFailure {
                    member: j,
                    block: Some(b),
                    reason: "the line fitted before the block predicts no positive temperature \
                             in it (a + c t <= 0)"
                        .into(),
                }),
            }
        }
        let (m, se) = std_error(&res);
        let residual = (!res.is_empty()).then_some(m);
        let tested = res.len() >= 2;
        let (z, flagged) = match (tested, se) {
            (true, Some(se)) if se > 0.0 => {
                let z = t_to_z(m / se, (res.len() - 1) as f64);
                (Some(z), z.abs() > setup.sigmas && m.abs() > RESOLUTION)
            }
            // No scatter (e.g. elastic: T = 1 exactly): flagged only by a real residual.
            (true, _) => (None, m.abs() > RESOLUTION),
            _ => (None, false),
        };
        blocks.push(HaffBlock {
            first_sample: s,
            last_sample: e,
            tau_start: tau[s],
            members: res.len(),
            residual,
            std_error: se,
            z,
            tested,
            flagged,
        });
    }
    let any_tested = blocks.iter().any(|b| b.tested);
    let departure = (0..blocks.len()).find(|&k| {
        let sign = |b: &HaffBlock| b.residual.map(f64::signum);
        blocks[k].flagged
            && (1..=PERSISTENCE).all(|d| {
                blocks
                    .get(k + d)
                    .is_none_or(|next| next.flagged && sign(next) == sign(&blocks[k]))
            })
    });
    let departure_block = departure.map(|k| k + 2);
    let departure_not_tested = (!any_tested).then(|| {
        if members.len() < 2 {
            format!(
                "{} trajectory: the test compares the residual with the scatter between \
                 trajectories and needs at least 2",
                members.len()
            )
        } else if bounds.len() < 3 {
            format!(
                "{} analysis block(s): the running fit needs at least 3",
                bounds.len()
            )
        } else {
            "fewer than two trajectories could be fitted before any block".into()
        }
    });

    // The fit stops where the cooling departs from Haff's law.
    let fit_last = match departure_block {
        Some(b) => fit_last.min(bounds[b].0.max(2)),
        None => fit_last,
    }
    .max(1)
    .min(n.saturating_sub(1));
    let mut lines: Vec<Option<HaffLine>> = vec![None; members.len()];
    for (j, c) in usable() {
        let line = HaffLine::fit(c, fit_last).and_then(|l| {
            // The line must predict a temperature at every sample of the run.
            match (0..n).find(|&i| l.ln_temperature(c.time[i]).is_none()) {
                Some(i) => Err(format!(
                    "the fitted line predicts no positive temperature at sample {i} \
                     (a + c t <= 0)"
                )),
                None => Ok(l),
            }
        });
        match line {
            Ok(l) => lines[j] = Some(l),
            Err(reason) => failed_members.push(MemberFailure {
                member: j,
                block: None,
                reason,
            }),
        }
    }
    failed_members.sort_by_key(|f| f.member);
    let fitted: Vec<(usize, HaffLine)> = lines
        .iter()
        .enumerate()
        .filter_map(|(j, l)| l.map(|l| (j, l)))
        .collect();
    if fitted.is_empty() {
        let reasons: Vec<String> = failed_members
            .iter()
            .map(|f| format!("trajectory {}: {}", f.member, f.reason))
            .collect();
        return Err(AnalysisError::Insufficient {
            alpha: setup.alpha,
            reason: format!(
                "Haff's law: no trajectory could be fitted ({})",
                reasons.join("; ")
            ),
        });
    }
    let zeta0: Vec<f64> = fitted
        .iter()
        .map(|(_, l)| 2.0 * l.slope / l.intercept)
        .collect();
    let zstar_of = |l: &HaffLine| 2.0 * l.slope / (setup.contact_value * nu_unit);
    let zstar: Vec<f64> = fitted.iter().map(|(_, l)| zstar_of(l)).collect();
    let (z0, z0e) = std_error(&zeta0);
    let (zs, zse) = std_error(&zstar);
    let zt = setup.zeta_star;
    // No deviation in standard errors when there is no scatter (elastic: T = 1 exactly).
    let dev_se = zse
        .filter(|&e| e > 1e-12)
        .map(|e| (zs - zt) / e)
        .filter(|v| v.is_finite());
    let dev_pct = (zt > 0.0).then(|| 100.0 * (zs / zt - 1.0));

    // Deviations of the mean ratio from the theory and from the fits.
    let mut max_th = (0.0_f64, 0.0);
    let mut max_fit = 0.0_f64;
    let mut excess = vec![0.0; n];
    let mut ratio_th = vec![0.0; n];
    let mut scratch = Vec::with_capacity(members.len());
    for i in 0..n {
        scratch.clear();
        scratch.extend(usable().map(|(_, c)| (c.ln_temperature[i] - ln_theory(c.time[i])).exp()));
        ratio_th[i] = mean(&scratch);
        let d = (ratio_th[i] - 1.0).abs();
        if d > max_th.0 {
            max_th = (d, t_nu0[i]);
        }
        scratch.clear();
        scratch.extend(fitted.iter().filter_map(|&(j, l)| {
            let c = &members[j];
            l.excess(c.time[i], c.ln_temperature[i])
        }));
        excess[i] = mean(&scratch);
        max_fit = max_fit.max(excess[i].abs());
    }
    let (excess_at_departure, excess_at_end) = match departure_block {
        Some(b) => {
            let (s, e) = bounds[b];
            (Some(mean(&excess[s..=e])), Some(excess[n - 1]))
        }
        None => (None, None),
    };

    let mut curve = HaffCurve::default();
    let step = (n / curve_points.max(1)).max(1);
    for i in (0..n).step_by(step) {
        let l: Vec<f64> = usable().map(|(_, c)| c.ln_temperature[i]).collect();
        let (lm, se) = log_mean_exp(&l);
        curve.t_nu0.push(t_nu0[i]);
        curve.temperature.push(lm.exp());
        curve.ln_temperature.push(lm);
        curve.temperature_std_error.push(se);
        curve.ratio_to_theory.push(ratio_th[i]);
    }

    Ok(HaffReport {
        members: members.len(),
        fitted_members: fitted.len(),
        failed_members,
        running_fit_failures,
        zeta0: z0,
        zeta0_std_error: z0e,
        zeta_star: zs,
        zeta_star_std_error: zse,
        zeta_star_theory: zt,
        deviation_percent: dev_pct,
        deviation_std_errors: dev_se,
        member_zeta_star: lines.iter().map(|l| l.as_ref().map(zstar_of)).collect(),
        fit_samples: fit_last + 1,
        max_deviation_from_theory: max_th.0,
        max_deviation_t_nu0: max_th.1,
        max_deviation_from_fit: max_fit,
        departure_sigmas: setup.sigmas,
        departs: any_tested.then_some(departure.is_some()),
        departure_not_tested,
        departure_block,
        departure_tau: departure_block.map(|b| tau[bounds[b].0]),
        departure_t_nu0: departure_block.map(|b| t_nu0[bounds[b].0]),
        excess_at_departure,
        excess_at_end,
        end_tau: tau[n - 1],
        blocks,
        curve,
    })
}
