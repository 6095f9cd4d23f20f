//! Rough particles' groups (docs/kinetic_theory.md §9): the files' roughness checked alike,
//! the theory's cooling rate for the HCS check, the rough first-Sonine `D*` in place of the
//! smooth forms, and `T_rot/T_tr` over the D* window against the Maxwellian HCS ratio.

use super::*;
use crate::input::RoughFile;

/// A rough group's rotation against its theory.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RoughReport {
    /// Tangential restitution.
    pub beta: f64,
    /// Reduced moment of inertia.
    pub kappa: f64,
    /// `T_rot/T_tr` averaged over the D* window (or the second half of the samples without
    /// one), and its standard error between the units (trajectories or replicas; `None` with
    /// one unit).
    pub temperature_ratio: f64,
    /// Its standard error.
    pub temperature_ratio_std_error: Option<f64>,
    /// The `tau` range averaged over.
    pub window_tau: (f64, f64),
    /// Maxwellian HCS `T_rot/T_tr` (`None` for `beta = -1`: none exists).
    pub temperature_ratio_maxwellian: Option<f64>,
    /// Maxwellian HCS cooling rate `zeta*` (the HCS check's Haff law).
    pub cooling_rate_maxwellian: f64,
    /// First-Sonine `D*` with the Maxwellian HCS.
    pub d_star_first_sonine: f64,
}

/// The group's common roughness: `None` if every file is smooth; an error naming the first
/// file that differs.
pub(crate) fn group_roughness<'a>(
    files: impl Iterator<Item = (&'a std::path::Path, Option<&'a RoughFile>)>,
) -> Result<Option<(f64, f64)>> {
    let mut first: Option<(Option<(f64, f64)>, &std::path::Path)> = None;
    for (path, r) in files {
        let this = r.map(|r| (r.beta, r.kappa));
        match &first {
            None => first = Some((this, path)),
            Some((f, p))
                if this.map(|x| (x.0.to_bits(), x.1.to_bits()))
                    != f.map(|x| (x.0.to_bits(), x.1.to_bits())) =>
            {
                return Err(crate::error::AnalysisError::Data {
                    path: path.to_path_buf(),
                    object: "parameters beta, kappa".to_string(),
                    reason: format!(
                        "roughness {this:?} (beta, kappa) differs from {f:?} of {}: a group is \
                         one kind of particle",
                        p.display()
                    ),
                });
            }
            _ => {}
        }
    }
    Ok(first.and_then(|f| f.0))
}

/// The theory of rough particles at `alpha`.
pub(crate) fn theory(
    alpha: f64,
    dim: Dim,
    beta: f64,
    kappa: f64,
) -> Result<haff_theory::rough::Rough> {
    haff_theory::rough::Rough::new(alpha, beta, kappa, dim).map_err(|e| {
        crate::error::AnalysisError::Data {
            path: std::path::PathBuf::new(),
            object: "parameters beta, kappa".to_string(),
            reason: e.to_string(),
        }
    })
}

/// The D* row of rough particles (their first-Sonine value replaces the smooth forms).
pub(crate) fn theory_row(
    value: f64,
    se: f64,
    t: &haff_theory::rough::Rough,
    dim: Dim,
) -> TheoryRow {
    let th = t.d_star_first_sonine(dim);
    TheoryRow {
        form: ROUGH_FORM,
        description: "rough particles, first Sonine with the Maxwellian HCS \
                      (docs/kinetic_theory.md §9.4)",
        value: th,
        deviation_percent: 100.0 * (value / th - 1.0),
        deviation_std_errors: Some((value - th) / se).filter(|v| v.is_finite()),
    }
}

/// The primary theory name of a rough group.
pub(crate) const ROUGH_FORM: &str = "rough_first_sonine";

/// `T_rot/T_tr` of each unit (a per-sample series each) averaged over the samples with `tau`
/// in `window`, then over the units, with the standard error between them.
pub(crate) fn report(
    t: &haff_theory::rough::Rough,
    dim: Dim,
    tau: &[f64],
    units: &[&[f64]],
    window: Option<(f64, f64)>,
) -> RoughReport {
    let n = tau.len();
    let (from, to) = window.unwrap_or((tau[n / 2], tau[n - 1]));
    let idx: Vec<usize> = (0..n)
        .filter(|&i| tau[i] >= from - 1e-12 && tau[i] <= to + 1e-12)
        .collect();
    let means: Vec<f64> = units
        .iter()
        .map(|u| idx.iter().map(|&i| u[i]).sum::<f64>() / idx.len().max(1) as f64)
        .collect();
    let (mean, se) = mean_and_std_error(&means);
    RoughReport {
        beta: t.beta,
        kappa: t.kappa,
        temperature_ratio: mean,
        temperature_ratio_std_error: (units.len() > 1 && se.is_finite()).then_some(se),
        window_tau: (from, to),
        temperature_ratio_maxwellian: t.temperature_ratio(dim).ok(),
        cooling_rate_maxwellian: t.cooling_rate(dim),
        d_star_first_sonine: t.d_star_first_sonine(dim),
    }
}
