//! D* from the growth of a mean-square displacement: the MD reduced slope S(t) and the DSMC
//! MSD slope, block by block, with the plateau rule of [`crate::plateau`].
//!
//! An [`Ensemble`] holds, for each independent member (MD trajectory or DSMC replica) `j`, a
//! cumulative signal `y_j(i)` and a cumulative "theory clock" `c_j(i)` at samples `i` of a
//! common grid, such that the slope `dy/dc` is D*:
//!
//! - MD: `y = <|dr|^2>` (sigma^2) and `c(t) = int_0^t 2 d D0_E(T(t')) dt'` (sigma^2), with the
//!   member's own measured `T(t)` and `D0_E = D0/g_e` (E 32), (E 46); then
//!   `dy/dc = (d<|dr|^2>/dt) / (2 d D0_E(T(t))) = S(t)` (E 39), the paper's Fig. 4 slope. The
//!   integral between samples is [`haff_theory::sqrt_temperature_integral`], as for `tau`.
//! - DSMC MSD: `y = <|dl|^2>` (reduced length^2, (E 36)) and `c = (d^2/2) tau`, so that
//!   `dy/dc = D*` by (E 38).
//!
//! The value of block `(s, e)` for member `j` is `(y_j(e) - y_j(s)) / (c_j(e) - c_j(s))`, the
//! mean slope over the block (dimensionless).

use crate::error::{AnalysisError, Result};
use crate::plateau::{
    block_bounds, find_plateau, member_plateau_values, model_errors, Plateau, PlateauRule,
};
use crate::stats::mean_and_std_error;

/// Independent members sampled on a common grid.
#[derive(Clone, Debug)]
pub struct Ensemble {
    /// Reduced time tau (E 36) of each sample, averaged over the members.
    pub tau: Vec<f64>,
    /// `t nu0(0)` of each sample (real time times nu0 (E 35) at T(0)), averaged over members.
    pub t_nu0: Vec<f64>,
    /// Cumulative signal per member, `y[j][i]`.
    pub y: Vec<Vec<f64>>,
    /// Cumulative theory clock per member, `clock[j][i]`.
    pub clock: Vec<Vec<f64>>,
}

/// A span of samples with its reduced and real times.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Span {
    /// First sample.
    pub first_sample: usize,
    /// Last sample.
    pub last_sample: usize,
    /// tau (E 36) at the first sample.
    pub tau_start: f64,
    /// tau at the last sample.
    pub tau_end: f64,
    /// t nu0(0) at the first sample.
    pub t_nu0_start: f64,
    /// t nu0(0) at the last sample.
    pub t_nu0_end: f64,
}

impl Ensemble {
    /// Number of members.
    pub fn members(&self) -> usize {
        self.y.len()
    }

    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.tau.len()
    }

    /// The span of samples `(s, e)`.
    pub fn span(&self, (s, e): (usize, usize)) -> Span {
        Span {
            first_sample: s,
            last_sample: e,
            tau_start: self.tau[s],
            tau_end: self.tau[e],
            t_nu0_start: self.t_nu0[s],
            t_nu0_end: self.t_nu0[e],
        }
    }

    /// Member `j`'s mean slope over `(s, e)`.
    pub fn slope(&self, j: usize, (s, e): (usize, usize)) -> f64 {
        (self.y[j][e] - self.y[j][s]) / (self.clock[j][e] - self.clock[j][s])
    }

    /// `values[b][j]`: the slope of member `j` over block `b`.
    pub fn block_values(&self, bounds: &[(usize, usize)]) -> Vec<Vec<f64>> {
        bounds
            .iter()
            .map(|&b| (0..self.members()).map(|j| self.slope(j, b)).collect())
            .collect()
    }
}

/// One block of the D* analysis.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Block {
    /// Samples and times.
    #[serde(flatten)]
    pub span: Span,
    /// Mean slope over the members (D* units: dimensionless).
    pub value: f64,
    /// Standard error between the members.
    pub std_error: f64,
    /// True if the block lies in the homogeneous period (the plateau may use it).
    pub usable: bool,
    /// True if the block is part of the plateau.
    pub in_plateau: bool,
}

/// A curve of mean slopes over consecutive intervals (for plots: the paper's Fig. 4).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Curve {
    /// Interval midpoints in tau (E 36).
    pub tau: Vec<f64>,
    /// Interval midpoints in t nu0(0).
    pub t_nu0: Vec<f64>,
    /// Mean slope over the members.
    pub value: Vec<f64>,
    /// Standard error between the members (`None`: one member).
    pub std_error: Vec<Option<f64>>,
}

/// The D* found on the plateau.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SlopeResult {
    /// Every block, with its value and error.
    pub blocks: Vec<Block>,
    /// The plateau test.
    pub plateau: Plateau,
    /// The plateau window.
    pub window: Span,
    /// D*: the mean of the members' plateau values.
    pub value: f64,
    /// Its standard error between the members.
    pub std_error: f64,
    /// Each member's plateau value (weighted mean of its blocks, common weights).
    pub member_values: Vec<f64>,
    /// The smoothed block errors of the weights (usable blocks), see
    /// [`crate::plateau::model_errors`].
    pub weight_errors: Vec<f64>,
    /// Per-block member values, `[block][member]` (kept for the cost analysis; not written).
    #[serde(skip)]
    pub member_blocks: Vec<Vec<f64>>,
}

/// Block statistics: mean and standard error between members.
pub fn block_stats(member_blocks: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    member_blocks.iter().map(|v| mean_and_std_error(v)).unzip()
}

/// Applies the plateau rule to the first `usable` blocks of `bounds` and returns D*.
pub fn analyse(
    ens: &Ensemble,
    bounds: &[(usize, usize)],
    usable: usize,
    rule: &PlateauRule,
    alpha: f64,
) -> Result<SlopeResult> {
    let m = ens.members();
    if m < 2 {
        return Err(AnalysisError::Insufficient {
            alpha,
            reason: format!(
                "{m} independent member(s); the standard error between members needs at least 2"
            ),
        });
    }
    let member_blocks = ens.block_values(bounds);
    let (value, err) = block_stats(&member_blocks);
    if usable < rule.min_blocks {
        return Err(AnalysisError::Insufficient {
            alpha,
            reason: format!(
                "only {usable} block(s) usable (homogeneous period), the plateau needs at least {}",
                rule.min_blocks
            ),
        });
    }
    if let Some(b) = err[..usable]
        .iter()
        .position(|e| !(e.is_finite() && *e > 0.0))
    {
        return Err(AnalysisError::Insufficient {
            alpha,
            reason: format!(
                "block {b}: standard error {} between the members; the plateau test needs a \
                 positive scatter in every block",
                err[b]
            ),
        });
    }
    let centres: Vec<f64> = bounds[..usable]
        .iter()
        .map(|&(s, e)| 0.5 * (ens.tau[s] + ens.tau[e]))
        .collect();
    let weights = model_errors(&centres, &err[..usable]);
    let plateau = find_plateau(
        &value[..usable],
        &err[..usable],
        &weights,
        (m - 1) as f64,
        rule,
    )?;
    let range = plateau.first_block..plateau.end_block;
    let member_values = member_plateau_values(&member_blocks, &weights, range.clone());
    let (d, se) = mean_and_std_error(&member_values);
    let window = ens.span((bounds[range.start].0, bounds[range.end - 1].1));
    let blocks = bounds
        .iter()
        .enumerate()
        .map(|(b, &bd)| Block {
            span: ens.span(bd),
            value: value[b],
            std_error: err[b],
            usable: b < usable,
            in_plateau: range.contains(&b),
        })
        .collect();
    Ok(SlopeResult {
        blocks,
        plateau,
        window,
        value: d,
        std_error: se,
        member_values,
        weight_errors: weights,
        member_blocks,
    })
}

/// The curve of mean slopes over `points` intervals equal in tau.
pub fn curve(ens: &Ensemble, points: usize) -> Curve {
    let bounds = block_bounds(&ens.tau, points);
    let mut c = Curve::default();
    for &(s, e) in &bounds {
        let v: Vec<f64> = (0..ens.members()).map(|j| ens.slope(j, (s, e))).collect();
        let (m, se) = mean_and_std_error(&v);
        c.tau.push(0.5 * (ens.tau[s] + ens.tau[e]));
        c.t_nu0.push(0.5 * (ens.t_nu0[s] + ens.t_nu0[e]));
        c.value.push(m);
        c.std_error.push(se.is_finite().then_some(se));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_members_give_their_slope() {
        let tau: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        let clock: Vec<f64> = tau.iter().map(|t| 4.5 * t).collect();
        let y: Vec<Vec<f64>> = [1.2, 1.3]
            .iter()
            .map(|d| clock.iter().map(|c| d * c).collect())
            .collect();
        let ens = Ensemble {
            t_nu0: tau.clone(),
            tau,
            clock: vec![clock.clone(), clock],
            y,
        };
        let bounds = block_bounds(&ens.tau, 10);
        let r = analyse(&ens, &bounds, 10, &PlateauRule::default(), 0.8).unwrap();
        assert!((r.value - 1.25).abs() < 1e-12);
        assert!((r.std_error - 0.05).abs() < 1e-12);
        let c = curve(&ens, 5);
        assert_eq!(c.value.len(), 5);
        assert!((c.value[2] - 1.25).abs() < 1e-12);
    }
}
