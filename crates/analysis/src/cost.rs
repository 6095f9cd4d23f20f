//! Error against run time: what a target accuracy of D* costs.
//!
//! # Points
//!
//! - **Member subsets.** For subset sizes `m = 2, 3, 4, 6, 8, 12, 16, 24, ...` up to the number
//!   of members `M` (and `M` itself), the members are split into `G = floor(M/m)` disjoint
//!   groups of `m` (in file order). Each group gives an estimate and its standard error; the
//!   point's error is the pooled one, `sqrt(mean_g se_g^2)`, and its cost the mean cost of a
//!   group (sum of its members' CPU seconds; DSMC replicas are charged pro rata,
//!   `cpu_seconds / replicas` each). The relative uncertainty of a pooled standard error with
//!   `G (m - 1)` degrees of freedom is `1/sqrt(2 G (m - 1))` (the chi-squared distribution of a
//!   sample variance).
//! - **Window subsets.** With all members, the plateau window is cut at each later block
//!   boundary (start fixed); the cost is the CPU time spent up to the window's end (pro rata of
//!   the collisions, for MD including the elastic equilibration). These points show the price of
//!   run length, transient included; they are reported, not fitted.
//!
//! # The law and its check
//!
//! Independent members give `se = A cost^p` with `p = -1/2`. The exponent `p` is fitted
//! (weighted least squares of `ln se` on `ln cost`, weights `2 G (m - 1)`) and reported with
//! its formal error; the prefactor `A` is fitted with `p = -1/2` fixed
//! (`ln A = weighted mean of ln se + ln(cost)/2`), and the law is checked against the points by
//! `chi2 = sum w (ln se - ln A + ln(cost)/2)^2` with `n - 1` degrees of freedom (consistent if its
//! p-value is at least the significance level). The cost of a target error `E` is
//! `(A / E)^2` (CPU seconds, or the cost unit in use), i.e. `(A/E)^2 / c1` members of the
//! mean cost `c1` each.

use crate::stats::{chi2_sf, fit_line_weighted, mean};

/// Which subset a point comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Subset {
    /// Disjoint groups of `members` members, whole window.
    Members,
    /// All members, window cut at `window_end_tau`.
    Window,
}

/// One measured point of error against cost.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CostPoint {
    /// Member or window subset.
    pub subset: Subset,
    /// Members per group.
    pub members: usize,
    /// Disjoint groups pooled.
    pub groups: usize,
    /// End of the window, tau (E 36).
    pub window_end_tau: f64,
    /// Cost of one group, in the cost unit.
    pub cost: f64,
    /// D* estimate (mean over the groups).
    pub d_star: f64,
    /// Pooled standard error.
    pub std_error: f64,
    /// Degrees of freedom of the pooled error, `G (m - 1)`.
    pub dof: usize,
}

/// The fitted law `se = A cost^p` and its check.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CostLaw {
    /// Fitted exponent p (expected -1/2).
    pub exponent: f64,
    /// Its formal standard error.
    pub exponent_std_error: f64,
    /// `(p + 1/2) / se(p)`.
    pub exponent_deviation_std_errors: f64,
    /// Prefactor A of `se = A cost^(-1/2)` (units of D* times sqrt(cost unit)).
    pub prefactor: f64,
    /// Chi-squared of the `p = -1/2` law against the points.
    pub chi2: f64,
    /// Its degrees of freedom.
    pub dof: usize,
    /// Its p-value.
    pub p_value: f64,
    /// True if the p-value is at least the significance level.
    pub consistent: bool,
    /// Largest `|ln(se / (A cost^-1/2))|` over the points.
    pub max_abs_log_ratio: f64,
}

/// The predicted cost of a target error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Target {
    /// The target standard error of D* (absolute).
    pub std_error: f64,
    /// Predicted cost `(A/E)^2`, cost unit.
    pub cost: f64,
    /// Equivalent number of members at the mean cost of one member.
    pub members: f64,
}

/// Subset sizes: 2, 3, 4, 6, 8, 12, 16, 24, ... below `m`, and `m`.
pub fn subset_sizes(m: usize) -> Vec<usize> {
    let mut v = Vec::new();
    let mut a = 2usize;
    while a < m {
        v.push(a);
        // 2 3 4 6 8 12 16 24 ...
        a = if a.is_power_of_two() {
            a + a / 2
        } else {
            a / 3 * 4
        };
        if a < 3 {
            a = 3;
        }
    }
    if m >= 2 {
        v.push(m);
    }
    v.dedup();
    v
}

/// Member-subset points: `estimate(indices)` gives a group's value and standard error.
pub fn member_points(
    member_costs: &[f64],
    window_end_tau: f64,
    estimate: impl Fn(&[usize]) -> Option<(f64, f64)>,
) -> Vec<CostPoint> {
    let m_total = member_costs.len();
    let mut out = Vec::new();
    for m in subset_sizes(m_total) {
        let groups = m_total / m;
        let mut values = Vec::new();
        let mut vars = Vec::new();
        let mut costs = Vec::new();
        for g in 0..groups {
            let idx: Vec<usize> = (g * m..(g + 1) * m).collect();
            if let Some((v, se)) = estimate(&idx) {
                if se.is_finite() {
                    values.push(v);
                    vars.push(se * se);
                    costs.push(idx.iter().map(|&j| member_costs[j]).sum::<f64>());
                }
            }
        }
        if values.is_empty() {
            continue;
        }
        out.push(CostPoint {
            subset: Subset::Members,
            members: m,
            groups: values.len(),
            window_end_tau,
            cost: mean(&costs),
            d_star: mean(&values),
            std_error: mean(&vars).sqrt(),
            dof: values.len() * (m - 1),
        });
    }
    out
}

/// Fits and checks the law on the member-subset points. `Err` says why there is none (fewer
/// than two usable points, no spread in cost). `significance` as in the plateau rule.
pub fn fit_law(points: &[CostPoint], significance: f64) -> Result<CostLaw, String> {
    let pts: Vec<&CostPoint> = points
        .iter()
        .filter(|p| {
            p.subset == Subset::Members
                && p.cost > 0.0
                && p.std_error > 0.0
                && p.std_error.is_finite()
                && p.dof > 0
        })
        .collect();
    if pts.len() < 2 {
        return Err(format!(
            "{} member-subset point(s) with a positive cost and a finite positive standard \
             error; the law needs at least 2 (at least 3 members)",
            pts.len()
        ));
    }
    let x: Vec<f64> = pts.iter().map(|p| p.cost.ln()).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.std_error.ln()).collect();
    // Standard deviation of ln(se) for dof degrees of freedom: 1/sqrt(2 dof).
    let s: Vec<f64> = pts
        .iter()
        .map(|p| 1.0 / (2.0 * p.dof as f64).sqrt())
        .collect();
    let w: Vec<f64> = s.iter().map(|v| 1.0 / (v * v)).collect();
    let sw: f64 = w.iter().sum();
    let ln_a = (0..pts.len())
        .map(|i| w[i] * (y[i] + 0.5 * x[i]))
        .sum::<f64>()
        / sw;
    let resid: Vec<f64> = (0..pts.len()).map(|i| y[i] - ln_a + 0.5 * x[i]).collect();
    let chi2: f64 = (0..pts.len()).map(|i| w[i] * resid[i] * resid[i]).sum();
    let dof = pts.len() - 1;
    let p_value = chi2_sf(chi2, dof);
    let f = fit_line_weighted(&x, &y, &s)
        .ok_or_else(|| "the member-subset points have no spread in cost".to_string())?;
    let (exponent, exponent_std_error) = (f.slope, f.slope_std_error);
    Ok(CostLaw {
        exponent,
        exponent_std_error,
        exponent_deviation_std_errors: (exponent + 0.5) / exponent_std_error,
        prefactor: ln_a.exp(),
        chi2,
        dof,
        p_value,
        consistent: p_value >= significance,
        max_abs_log_ratio: resid.iter().fold(0.0, |m, r| m.max(r.abs())),
    })
}

/// The cost of a target standard error under the fitted law.
pub fn predict(law: &CostLaw, target_std_error: f64, cost_per_member: f64) -> Target {
    let cost = (law.prefactor / target_std_error).powi(2);
    Target {
        std_error: target_std_error,
        cost,
        members: cost / cost_per_member,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes() {
        assert_eq!(subset_sizes(30), vec![2, 3, 4, 6, 8, 12, 16, 24, 30]);
        assert_eq!(subset_sizes(4), vec![2, 3, 4]);
        assert_eq!(subset_sizes(2), vec![2]);
        assert!(subset_sizes(1).is_empty());
    }
}
