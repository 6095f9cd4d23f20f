//! Is the MD gas still in the homogeneous cooling state? The paper's indicators (Sec. IV):
//! the relative rms of the coarse-grained density and the ratio of the coarse-grained flow
//! kinetic energy to the thermal energy, each divided by its value for an ideal homogeneous gas
//! with the same occupancy (written beside it by the MD run, `haff_md::observables::CoarseGrid`).
//! Both ratios are dimensionless and about 1 in the HCS.
//!
//! # Rule
//!
//! Per analysis block (equal in tau (E 36)), each trajectory's ratio is averaged over the
//! block's samples; the block value is the mean over trajectories and its standard error the
//! one between trajectories. A block is flagged when the ratio exceeds its threshold
//! **significantly**: `mean - k se > threshold` (one-sided; default `k = 3`; with a single
//! trajectory there is no error and the test is `mean > threshold`). Default thresholds:
//! density rms ratio 1.5 (the density variance 2.25 times the ideal one: clustering), flow
//! energy ratio 2 (twice the thermal noise of the coarse-grained flow: vortices). The
//! homogeneous period ends at the start of the first flagged block of either indicator; the D*
//! plateau is searched within it.

use crate::stats::{mean, mean_and_std_error};

/// Thresholds and significance of the flags.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HomogeneityRule {
    /// Threshold of `density_rms / density_rms_ideal` (default 1.5).
    pub density_threshold: f64,
    /// Threshold of `flow_energy_ratio / flow_energy_ratio_ideal` (default 2.0).
    pub flow_threshold: f64,
    /// Standard errors by which the threshold must be exceeded (default 3).
    pub sigmas: f64,
}

impl Default for HomogeneityRule {
    fn default() -> Self {
        Self {
            density_threshold: 1.5,
            flow_threshold: 2.0,
            sigmas: 3.0,
        }
    }
}

/// One indicator's test.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Indicator {
    /// The threshold.
    pub threshold: f64,
    /// Per block: mean ratio to ideal over trajectories.
    pub value: Vec<f64>,
    /// Per block: its standard error (`None`: one trajectory, no error).
    pub std_error: Vec<Option<f64>>,
    /// Per block: flagged.
    pub flagged: Vec<bool>,
    /// First flagged block.
    pub onset_block: Option<usize>,
    /// tau (E 36) at its start.
    pub onset_tau: Option<f64>,
    /// t nu0(0) at its start.
    pub onset_t_nu0: Option<f64>,
    /// The block value at the onset.
    pub onset_value: Option<f64>,
    /// Largest block value.
    pub max_value: f64,
}

/// The homogeneity analysis of one alpha.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HomogeneityReport {
    /// The rule.
    pub rule: HomogeneityRule,
    /// Centre of each block in tau (E 36).
    pub block_tau: Vec<f64>,
    /// Centre of each block in t nu0(0).
    pub block_t_nu0: Vec<f64>,
    /// Density (clustering) indicator.
    pub density: Indicator,
    /// Flow (vortex) indicator.
    pub flow: Indicator,
    /// True if clustering was flagged.
    pub clustering: bool,
    /// True if vortices were flagged.
    pub vortices: bool,
    /// First block outside the homogeneous period (None: homogeneous throughout).
    pub end_block: Option<usize>,
    /// tau (E 36) where the homogeneous period ends.
    pub homogeneous_until_tau: Option<f64>,
    /// t nu0(0) where it ends.
    pub homogeneous_until_t_nu0: Option<f64>,
}

/// Samples of block `k` `(s, e)` averaged over: `s..=e` for the first block, `s+1..=e` after
/// (a boundary sample belongs to the block it ends).
fn block_samples(k: usize, (s, e): (usize, usize)) -> std::ops::RangeInclusive<usize> {
    if k == 0 {
        s..=e
    } else {
        s + 1..=e
    }
}

/// Tests one indicator: `ratios[j][i]` is trajectory `j`'s ratio to ideal at sample `i`.
pub fn indicator(
    ratios: &[Vec<f64>],
    bounds: &[(usize, usize)],
    threshold: f64,
    sigmas: f64,
) -> Indicator {
    let mut ind = Indicator {
        threshold,
        value: Vec::new(),
        std_error: Vec::new(),
        flagged: Vec::new(),
        onset_block: None,
        onset_tau: None,
        onset_t_nu0: None,
        onset_value: None,
        max_value: f64::NEG_INFINITY,
    };
    for (k, &b) in bounds.iter().enumerate() {
        let per: Vec<f64> = ratios
            .iter()
            .map(|r| {
                let v: Vec<f64> = block_samples(k, b).map(|i| r[i]).collect();
                mean(&v)
            })
            .collect();
        let (m, se) = mean_and_std_error(&per);
        let se = se.is_finite().then_some(se);
        let excess = match se {
            Some(se) => m - sigmas * se,
            None => m,
        };
        let flagged = excess > threshold;
        if flagged && ind.onset_block.is_none() {
            ind.onset_block = Some(k);
            ind.onset_value = Some(m);
        }
        ind.max_value = ind.max_value.max(m);
        ind.value.push(m);
        ind.std_error.push(se);
        ind.flagged.push(flagged);
    }
    ind
}

/// Ratio of a measured series to its ideal-gas reference. The ideal values are positive for
/// every grid the MD runner accepts (at least 2 cells per axis, at least one particle), so a
/// non-positive or non-finite ideal value, or a non-finite ratio, is bad data: `Err` names
/// the sample and the values.
pub fn ratio_to_ideal(measured: &[f64], ideal: &[f64]) -> std::result::Result<Vec<f64>, String> {
    measured
        .iter()
        .zip(ideal)
        .enumerate()
        .map(|(k, (&m, &i))| {
            let r = m / i;
            if i > 0.0 && i.is_finite() && r.is_finite() {
                Ok(r)
            } else {
                Err(format!(
                    "sample {k}: measured {m} over ideal-gas value {i} is no finite ratio \
                     (the ideal value must be positive)"
                ))
            }
        })
        .collect()
}

/// Runs both tests. `density[j]`, `flow[j]`: trajectory `j`'s ratios to ideal per sample.
pub fn analyse(
    density: &[Vec<f64>],
    flow: &[Vec<f64>],
    bounds: &[(usize, usize)],
    tau: &[f64],
    t_nu0: &[f64],
    rule: &HomogeneityRule,
) -> HomogeneityReport {
    let mut d = indicator(density, bounds, rule.density_threshold, rule.sigmas);
    let mut f = indicator(flow, bounds, rule.flow_threshold, rule.sigmas);
    for ind in [&mut d, &mut f] {
        ind.onset_tau = ind.onset_block.map(|b| tau[bounds[b].0]);
        ind.onset_t_nu0 = ind.onset_block.map(|b| t_nu0[bounds[b].0]);
    }
    let end_block = match (d.onset_block, f.onset_block) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    HomogeneityReport {
        rule: *rule,
        block_tau: bounds
            .iter()
            .map(|&(s, e)| 0.5 * (tau[s] + tau[e]))
            .collect(),
        block_t_nu0: bounds
            .iter()
            .map(|&(s, e)| 0.5 * (t_nu0[s] + t_nu0[e]))
            .collect(),
        clustering: d.onset_block.is_some(),
        vortices: f.onset_block.is_some(),
        density: d,
        flow: f,
        end_block,
        homogeneous_until_tau: end_block.map(|b| tau[bounds[b].0]),
        homogeneous_until_t_nu0: end_block.map(|b| t_nu0[bounds[b].0]),
    }
}
