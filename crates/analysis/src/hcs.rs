//! Has the gas left the homogeneous cooling state (HCS)? One verdict per alpha from the
//! trajectories held in memory, for `haff-analyze` and for the warning at the end of each alpha
//! of `haff run` alike: the same rules and the same [`Settings`] defaults, so that one rule has
//! one meaning.
//!
//! Two independent signs, each with its rule:
//!
//! - **Haff's law** ([`crate::haff`]): the running-fit departure test over the analysis blocks
//!   (equal in tau (E 36)), `k = Settings::haff_sigmas` standard errors between trajectories.
//!   It needs only the temperature, so every scene gets it. A departure above the line (slower
//!   cooling) is the signature of clustering and of shear (vortex) modes.
//! - **Homogeneity** ([`crate::homogeneity`]), when every trajectory recorded
//!   `observables/homogeneity/*`: the density rms (clustering) and the flow energy (shear or
//!   vortices) against their ideal-gas values, thresholds and `k` of
//!   `Settings::homogeneity`. They tell which of the two it is.
//!
//! The Haff fit covers the homogeneous period only (as in `haff-analyze`, with
//! `Settings::homogeneity_cut`). [`HcsAssessment::warnings`] puts the verdicts into words: which
//! alpha, from when (tau and t nu0(0)), by how much, and which observables show it; a test that
//! could not be made (one trajectory, too few samples) is said too, never passed off as "no
//! departure".
//!
//! Units: times in sigma sqrt(m/T(0)), `ln T` of T in units of T(0), tau (E 36) and
//! t nu0(0) dimensionless.

use std::path::Path;

use haff_theory::{nu0, Dim};

use crate::analysis::Settings;
use crate::error::{AnalysisError, Result};
use crate::haff::{self, Cooling, HaffReport, HaffSetup};
use crate::homogeneity::{self, HomogeneityReport};
use crate::plateau::block_bounds;
use crate::stats::mean;

/// The scene of one alpha.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HcsSetup {
    /// Restitution coefficient.
    pub alpha: f64,
    /// Dimension.
    pub dim: Dim,
    /// Number density n (sigma^-d).
    pub number_density: f64,
    /// Contact value g_e (E 45).
    pub contact_value: f64,
    /// nu0 (E 35) at T(0) = 1 (Boltzmann, no g_e), 1/time: the unit of t nu0(0).
    pub nu0_initial: f64,
    /// The rules (blocks, k of the Haff test, homogeneity thresholds and cut).
    pub settings: Settings,
    /// The theory's `zeta*` ([`crate::haff::HaffSetup::zeta_star`]).
    pub zeta_star: f64,
}

impl HcsSetup {
    /// The setup with `nu0_initial = nu0(n, T = 1)` (E 35), as the MD runner writes it, and the
    /// default [`Settings`] (those of `haff-analyze` without options).
    pub fn new(alpha: f64, dim: Dim, number_density: f64, contact_value: f64) -> Self {
        Self {
            alpha,
            dim,
            number_density,
            contact_value,
            nu0_initial: nu0(number_density, 1.0, 1.0, 1.0, dim),
            settings: Settings::default(),
            zeta_star: haff_theory::zeta_star(alpha, dim),
        }
    }
}

/// The four homogeneity series of one trajectory, per sample (dimensionless), as written by
/// `haff_md::observables::CoarseGrid`.
#[derive(Clone, Copy, Debug)]
pub struct HomogeneitySlices<'a> {
    /// `observables/homogeneity/density_rms`.
    pub density_rms: &'a [f64],
    /// `observables/homogeneity/density_rms_ideal`.
    pub density_rms_ideal: &'a [f64],
    /// `observables/homogeneity/flow_energy_ratio`.
    pub flow_energy_ratio: &'a [f64],
    /// `observables/homogeneity/flow_energy_ratio_ideal`.
    pub flow_energy_ratio_ideal: &'a [f64],
}

/// One trajectory, sampled on the grid common to the alpha (sample `i` of every member at the
/// same collision count or the same time).
#[derive(Clone, Copy, Debug)]
pub struct HcsMember<'a> {
    /// Its file (named in errors).
    pub source: &'a Path,
    /// Real time since the switch-on of alpha, sigma sqrt(m/T(0)), strictly increasing.
    pub time: &'a [f64],
    /// `ln(T/T(0))` per sample.
    pub ln_temperature: &'a [f64],
    /// Reduced time tau (E 36) per sample, strictly increasing.
    pub tau: &'a [f64],
    /// The homogeneity series, if recorded.
    pub homogeneity: Option<HomogeneitySlices<'a>>,
}

/// The verdicts of one alpha as written into the JSON of `haff-analyze` (`groups[].hcs`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HcsVerdict {
    /// True if any test says the gas has left the HCS.
    pub left_hcs: bool,
    /// The Haff departure test (`None`: not made; the warnings say why).
    pub haff_departure: Option<bool>,
    /// The clustering flag (`None`: homogeneity not recorded by every trajectory).
    pub clustering: Option<bool>,
    /// The vortex (shear) flag (`None` as for `clustering`).
    pub vortices: Option<bool>,
    /// Trajectories that recorded `observables/homogeneity/*`, of `members`.
    pub members_with_homogeneity: usize,
    /// Trajectories assessed.
    pub members: usize,
    /// [`HcsAssessment::warnings`].
    pub warnings: Vec<String>,
}

/// The assessment of one alpha.
#[derive(Clone, Debug, PartialEq)]
pub struct HcsAssessment {
    /// Restitution coefficient.
    pub alpha: f64,
    /// Trajectories assessed.
    pub members: usize,
    /// Samples common to all of them.
    pub samples: usize,
    /// Trajectories with homogeneity series.
    pub members_with_homogeneity: usize,
    /// Mean tau (E 36) per common sample.
    pub tau: Vec<f64>,
    /// Mean t nu0(0) per common sample.
    pub t_nu0: Vec<f64>,
    /// The analysis blocks (first and last sample), equal in tau.
    pub bounds: Vec<(usize, usize)>,
    /// First block outside the homogeneous period, if the Haff fit was cut there.
    pub cut_block: Option<usize>,
    /// The Haff analysis, or why there is none (no trajectory could be fitted).
    pub haff: std::result::Result<HaffReport, String>,
    /// The homogeneity flags (every trajectory recorded them).
    pub homogeneity: Option<HomogeneityReport>,
    /// Notes on the inputs (different lengths, homogeneity in only some trajectories).
    pub notes: Vec<String>,
}

/// A number in about four significant digits, in exponent form outside `[1e-3, 1e5)`.
fn g4(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        format!("{x:.decimals$}")
    }
}

/// A relative deviation as a percentage, two significant digits at least.
fn percent(x: f64) -> String {
    let p = 100.0 * x.abs();
    if p >= 10.0 {
        format!("{p:.0} %")
    } else if p >= 1.0 {
        format!("{p:.1} %")
    } else {
        format!("{} %", g4(p))
    }
}

impl HcsAssessment {
    /// True if the Haff test or a homogeneity flag says the gas has left the HCS.
    pub fn left_hcs(&self) -> bool {
        let haff = matches!(&self.haff, Ok(h) if h.departs == Some(true));
        let homog = self
            .homogeneity
            .as_ref()
            .is_some_and(|h| h.clustering || h.vortices);
        haff || homog
    }

    /// The verdicts for the JSON.
    pub fn verdict(&self) -> HcsVerdict {
        HcsVerdict {
            left_hcs: self.left_hcs(),
            haff_departure: self.haff.as_ref().ok().and_then(|h| h.departs),
            clustering: self.homogeneity.as_ref().map(|h| h.clustering),
            vortices: self.homogeneity.as_ref().map(|h| h.vortices),
            members_with_homogeneity: self.members_with_homogeneity,
            members: self.members,
            warnings: self.warnings(),
        }
    }

    /// The verdicts in words, one sentence each: that the gas has left the HCS (which alpha,
    /// from when, by how much, which observables show it), or that a test could not be made.
    /// Empty when every test was made and none fired.
    pub fn warnings(&self) -> Vec<String> {
        let alpha = self.alpha;
        let mut out = Vec::new();
        let homog_hint = match &self.homogeneity {
            Some(h) if h.clustering || h.vortices => {
                " observables/homogeneity/* show which: see the homogeneity warning(s) of this \
                 alpha."
                    .to_string()
            }
            Some(_) => " observables/homogeneity/* show no clustering (density) and no shear or \
                        vortices (flow) above their thresholds."
                .to_string(),
            None if self.members_with_homogeneity == 0 => {
                " The scene recorded no homogeneity observable, so whether this is clustering \
                 (density) or shear/vortices (flow) is not known: set `homogeneity = true` in \
                 [md.observables] to record observables/homogeneity/*."
                    .to_string()
            }
            None => format!(
                " Only {} of {} trajectories recorded observables/homogeneity/*, so whether this \
                 is clustering (density) or shear/vortices (flow) was not tested.",
                self.members_with_homogeneity, self.members
            ),
        };
        match &self.haff {
            Err(reason) => out.push(format!(
                "alpha = {alpha}: whether T follows Haff's law could not be checked: {reason}."
            )),
            Ok(h) => {
                if let Some(reason) = &h.departure_not_tested {
                    out.push(format!(
                        "alpha = {alpha}: the departure from Haff's law was not tested: {reason}."
                    ));
                }
                if let (Some(true), Some(tau), Some(t), Some(at)) = (
                    h.departs,
                    h.departure_tau,
                    h.departure_t_nu0,
                    h.excess_at_departure,
                ) {
                    let how = if at >= 0.0 {
                        (
                            "above",
                            "slower cooling, as in clustering or shear (vortex) modes",
                        )
                    } else {
                        ("below", "faster cooling than Haff's law")
                    };
                    let end = match h.excess_at_end {
                        Some(e) => format!(
                            ", and {} {} it at the end of the run (tau = {})",
                            percent(e),
                            if e >= 0.0 { "above" } else { "below" },
                            g4(h.end_tau)
                        ),
                        None => String::new(),
                    };
                    out.push(format!(
                        "alpha = {alpha}: the gas leaves the homogeneous cooling state: from \
                         tau = {} (t nu0(0) = {}) on, T is {} {} Haff's law (the line fitted \
                         before it){end}: {}. See observables/temperature and \
                         observables/ln_temperature.{homog_hint}",
                        g4(tau),
                        g4(t),
                        percent(at),
                        how.0,
                        how.1
                    ));
                }
            }
        }
        if let Some(h) = &self.homogeneity {
            for (ind, name, what, series) in [
                (
                    &h.density,
                    "clustering",
                    "the density rms",
                    "observables/homogeneity/density_rms and density_rms_ideal",
                ),
                (
                    &h.flow,
                    "shear/vortex modes",
                    "the coarse-grained flow energy",
                    "observables/homogeneity/flow_energy_ratio and flow_energy_ratio_ideal",
                ),
            ] {
                if let (Some(tau), Some(t), Some(v)) =
                    (ind.onset_tau, ind.onset_t_nu0, ind.onset_value)
                {
                    // With one trajectory there is no standard error: the rule is then the
                    // threshold alone (crate::homogeneity), and the words must say so.
                    let margin = if self.members_with_homogeneity >= 2 {
                        format!("by more than {} standard errors", h.rule.sigmas)
                    } else {
                        "one trajectory: no standard error, the threshold alone".to_string()
                    };
                    out.push(format!(
                        "alpha = {alpha}: {name}: from tau = {} (t nu0(0) = {}) on, {what} is \
                         {} times its ideal-gas value (threshold {}, {margin}), up to {} times; \
                         see {series}.",
                        g4(tau),
                        g4(t),
                        g4(v),
                        ind.threshold,
                        g4(ind.max_value)
                    ));
                }
            }
        }
        out
    }
}

fn bad(source: &Path, object: &str, reason: String) -> AnalysisError {
    AnalysisError::Data {
        path: source.to_path_buf(),
        object: object.into(),
        reason,
    }
}

/// Checks one member's series: equal lengths, finite values, strictly increasing time and tau.
fn check_member(m: &HcsMember) -> Result<()> {
    let n = m.time.len();
    let mut lengths = vec![
        ("ln_temperature", m.ln_temperature.len()),
        ("tau", m.tau.len()),
    ];
    if let Some(h) = &m.homogeneity {
        lengths.extend([
            ("homogeneity/density_rms", h.density_rms.len()),
            ("homogeneity/density_rms_ideal", h.density_rms_ideal.len()),
            ("homogeneity/flow_energy_ratio", h.flow_energy_ratio.len()),
            (
                "homogeneity/flow_energy_ratio_ideal",
                h.flow_energy_ratio_ideal.len(),
            ),
        ]);
    }
    for (name, len) in lengths {
        if len != n {
            return Err(bad(
                m.source,
                &format!("series {name}"),
                format!("{len} samples, but {n} times"),
            ));
        }
    }
    for (name, s) in [
        ("time", m.time),
        ("ln_temperature", m.ln_temperature),
        ("tau", m.tau),
    ] {
        if let Some(i) = s.iter().position(|v| !v.is_finite()) {
            return Err(bad(
                m.source,
                &format!("series {name}"),
                format!("non-finite value {} at sample {i}", s[i]),
            ));
        }
    }
    for (name, s) in [("time", m.time), ("tau", m.tau)] {
        if let Some(i) = s.windows(2).position(|w| w[1] <= w[0]) {
            return Err(bad(
                m.source,
                &format!("series {name}"),
                format!(
                    "not strictly increasing at sample {} ({} after {})",
                    i + 1,
                    s[i + 1],
                    s[i]
                ),
            ));
        }
    }
    Ok(())
}

/// Assesses one alpha. Errors: no member, inconsistent or non-finite series (naming the
/// member's file), fewer than 3 common samples, settings out of range. A Haff fit that fails
/// for every trajectory is no error: `haff` then holds the reason, and the warnings say it.
pub fn assess(setup: &HcsSetup, members: &[HcsMember]) -> Result<HcsAssessment> {
    let settings = &setup.settings;
    settings.validate()?;
    let alpha = setup.alpha;
    if members.is_empty() {
        return Err(AnalysisError::Insufficient {
            alpha,
            reason: "no trajectory to assess".into(),
        });
    }
    for m in members {
        check_member(m)?;
    }
    let mut notes = Vec::new();
    let n = members.iter().map(|m| m.time.len()).min().unwrap_or(0);
    if n < 3 {
        return Err(AnalysisError::Insufficient {
            alpha,
            reason: format!("{n} sample(s) common to all trajectories; at least 3 are needed"),
        });
    }
    if members.iter().any(|m| m.time.len() != n) {
        notes.push(format!(
            "trajectories have different lengths; the first {n} samples, common to all, are used"
        ));
    }
    let mut scratch = Vec::with_capacity(members.len());
    let mut column = |f: &dyn Fn(&HcsMember) -> f64| -> f64 {
        scratch.clear();
        scratch.extend(members.iter().map(f));
        mean(&scratch)
    };
    let t_nu0: Vec<f64> = (0..n)
        .map(|i| column(&|m| m.time[i]) * setup.nu0_initial)
        .collect();
    let tau: Vec<f64> = (0..n).map(|i| column(&|m| m.tau[i])).collect();
    let bounds = block_bounds(&tau, settings.blocks);

    let with_h = members.iter().filter(|m| m.homogeneity.is_some()).count();
    let homog = if with_h == members.len() {
        let mut dens = Vec::with_capacity(members.len());
        let mut flow = Vec::with_capacity(members.len());
        for m in members {
            let Some(h) = &m.homogeneity else { continue };
            dens.push(
                homogeneity::ratio_to_ideal(&h.density_rms[..n], &h.density_rms_ideal[..n])
                    .map_err(|r| {
                        bad(m.source, "dataset /observables/homogeneity/density_rms", r)
                    })?,
            );
            flow.push(
                homogeneity::ratio_to_ideal(
                    &h.flow_energy_ratio[..n],
                    &h.flow_energy_ratio_ideal[..n],
                )
                .map_err(|r| {
                    bad(
                        m.source,
                        "dataset /observables/homogeneity/flow_energy_ratio",
                        r,
                    )
                })?,
            );
        }
        if members.len() == 1 {
            notes.push(
                "one trajectory: the homogeneity flags compare the block means with the \
                 thresholds directly (no standard error)"
                    .into(),
            );
        }
        Some(homogeneity::analyse(
            &dens,
            &flow,
            &bounds,
            &tau,
            &t_nu0,
            &settings.homogeneity,
        ))
    } else {
        if with_h > 0 {
            notes.push(format!(
                "homogeneity was recorded in only {with_h} of {} trajectories; not analysed",
                members.len()
            ));
        } else {
            notes.push("homogeneity not recorded; the homogeneous period is not checked".into());
        }
        None
    };
    let cut_block = homog
        .as_ref()
        .and_then(|h| h.end_block)
        .filter(|_| settings.homogeneity_cut);
    let fit_last = cut_block.map_or(n - 1, |b| bounds[b].0.max(2));
    let coolings: Vec<Cooling> = members
        .iter()
        .map(|m| Cooling {
            time: &m.time[..n],
            ln_temperature: &m.ln_temperature[..n],
        })
        .collect();
    let haff = match haff::analyse(
        &coolings,
        &HaffSetup {
            alpha,
            dim: setup.dim,
            number_density: setup.number_density,
            contact_value: setup.contact_value,
            sigmas: settings.haff_sigmas,
            zeta_star: setup.zeta_star,
        },
        &bounds,
        &t_nu0,
        &tau,
        fit_last,
        settings.curve_points,
    ) {
        Ok(h) => Ok(h),
        Err(AnalysisError::Insufficient { reason, .. }) => Err(reason),
        Err(e) => return Err(e),
    };
    Ok(HcsAssessment {
        alpha,
        members: members.len(),
        samples: n,
        members_with_homogeneity: with_h,
        tau,
        t_nu0,
        bounds,
        cut_block,
        haff,
        homogeneity: homog,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_words() {
        assert_eq!(g4(38.0), "38.00");
        assert_eq!(g4(1234.7), "1235");
        assert_eq!(g4(0.5), "0.5000");
        assert_eq!(g4(2.5e163), "2.500e163");
        assert_eq!(percent(0.041), "4.1 %");
        assert_eq!(percent(-0.25), "25 %");
        assert_eq!(percent(0.0012), "0.1200 %");
    }
}
