//! The analysis of an MD group: the trajectories of one alpha.

use haff_theory::{reduced_slope_normalisation, DStarForm, Dim};

use super::*;
use crate::finite_size;
use crate::input::MdTrajectory;
use crate::windows::{self, RangeEnd, Regime, Status, UsableRange};

pub(super) fn analyse_md(
    alpha: f64,
    all: &[MdTrajectory],
    settings: &Settings,
) -> Result<GroupReport> {
    let mut notes: Vec<String> = Vec::new();
    // Runs that stopped early are left out: their shorter series would otherwise cut the
    // common sample grid of every trajectory, and they are not samples of the same process.
    let excluded: Vec<FileOutcome> = all
        .iter()
        .filter(|t| t.outcome.is_stop())
        .map(|t| file_outcome(&t.path, &t.outcome))
        .collect();
    let trajs: Vec<&MdTrajectory> = all.iter().filter(|t| !t.outcome.is_stop()).collect();
    let outcome_unknown = trajs
        .iter()
        .filter(|t| t.outcome == Outcome::Unknown)
        .count();
    if !excluded.is_empty() {
        notes.push(format!(
            "{} of {} trajectories stopped early and are left out of every estimate of this \
             alpha (D*, Haff, homogeneity, cost): {}; the estimates are over the {} that \
             completed, which biases them if the stops select trajectories (an inelastic \
             collapse picks those that cluster most)",
            excluded.len(),
            all.len(),
            stopped_list(&excluded),
            trajs.len()
        ));
    }
    if outcome_unknown > 0 {
        notes.push(format!(
            "{outcome_unknown} file(s) have no /parameters@outcome (written before it was \
             recorded): used as completed runs"
        ));
    }
    for t in all {
        notes.extend(t.notes.iter().cloned());
    }
    let first = trajs.first().copied().unwrap_or(&all[0]);
    let dim = first.dim;
    let mut report = GroupReport {
        kind: Kind::Md,
        method: "md_reduced_slope",
        alpha,
        dim: u32::from(dim),
        files: trajs.iter().map(|t| path_string(&t.path)).collect(),
        member_kind: "trajectories",
        members: trajs.len(),
        samples: 0,
        n_particles: first.n_particles,
        number_density: first.number_density,
        packing_fraction: Some(first.packing_fraction),
        contact_value: Some(first.contact_value),
        nu0_initial: first.nu0_initial,
        bath: None,
        primary_theory: DStarForm::FirstSonine.name(),
        d_star: None,
        theory: Vec::new(),
        slope: None,
        windows: None,
        finite_size: None,
        curve: None,
        msd_line: None,
        sine: None,
        haff: None,
        homogeneity: None,
        cost: None,
        writer_d_star: None,
        gas: None,
        hcs: None,
        green_kubo: None,
        excluded,
        stopped: None,
        outcome_unknown,
        notes: Vec::new(),
        intruder: None,
        rough: None,
    };
    if trajs.is_empty() {
        notes.push(format!(
            "every trajectory of this alpha stopped early ({}): nothing measured",
            all.len()
        ));
        report.notes = notes;
        return Ok(report);
    }
    let m = trajs.len();
    // The common sample grid.
    let n = trajs.iter().map(|t| t.time.len()).min().unwrap_or(0);
    let same_steps = trajs.iter().all(|t| t.step[..n] == first.step[..n]);
    let same_times = trajs.iter().all(|t| {
        t.time[..n]
            .iter()
            .zip(&first.time[..n])
            .all(|(a, b)| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0))
    });
    if !(same_steps || same_times) {
        let other = trajs
            .iter()
            .find(|t| t.step[..n] != first.step[..n])
            .copied()
            .unwrap_or(first);
        return Err(AnalysisError::Data {
            path: other.path.clone(),
            object: "dataset /observables/temperature/step".into(),
            reason: format!(
                "sampled on another grid (neither the same steps nor the same times) than {}",
                first.path.display()
            ),
        });
    }
    if m == 1 {
        notes.push(
            "one trajectory: no standard error between trajectories (errors are null, \"n/a\" \
             in the table)"
                .into(),
        );
    }

    // Has the gas left the HCS? The rules of haff run's warning, on the same members.
    let members: Vec<HcsMember> = trajs
        .iter()
        .map(|t| HcsMember {
            source: &t.path,
            time: &t.time,
            ln_temperature: &t.ln_temperature,
            tau: &t.tau,
            homogeneity: t.homogeneity.as_ref().map(|h| HomogeneitySlices {
                density_rms: &h.density_rms,
                density_rms_ideal: &h.density_rms_ideal,
                flow_energy_ratio: &h.flow_energy_ratio,
                flow_energy_ratio_ideal: &h.flow_energy_ratio_ideal,
            }),
        })
        .collect();
    let roughness =
        super::rough::group_roughness(trajs.iter().map(|t| (t.path.as_path(), t.rough.as_ref())))?;
    let rough_mixture = trajs
        .iter()
        .any(|t| t.rough.as_ref().is_some_and(|r| r.mixture));
    if roughness.is_some() && rough_mixture {
        notes.push(
            "rough mixture: haff has no theory of rough mixtures; D* and the Haff law are \
             compared with the smooth one-species forms (not a theory of this run)"
                .into(),
        );
    }
    let rough_theory = match roughness.filter(|_| !rough_mixture) {
        Some((beta, kappa)) => Some(super::rough::theory(alpha, dim, beta, kappa)?),
        None => None,
    };
    if rough_theory.is_some() {
        report.primary_theory = super::rough::ROUGH_FORM;
    }
    let setup = HcsSetup {
        alpha,
        dim,
        number_density: first.number_density,
        contact_value: first.contact_value,
        nu0_initial: first.nu0_initial,
        settings: *settings,
        zeta_star: rough_theory.map_or_else(
            || haff_theory::zeta_star(alpha, dim),
            |t| t.cooling_rate(dim),
        ),
    };
    let assessment = hcs::assess(&setup, &members)?;
    notes.extend(assessment.notes.iter().cloned());
    let (tau, t_nu0, bounds) = (&assessment.tau, &assessment.t_nu0, &assessment.bounds);
    let cut_block = assessment.cut_block;
    let usable = cut_block.unwrap_or(bounds.len());
    if let (Some(h), Some(b)) = (&assessment.homogeneity, cut_block) {
        let what = match (h.clustering, h.vortices) {
            (true, true) => "clustering and vortices",
            (true, false) => "clustering",
            _ => "vortices",
        };
        notes.push(format!(
            "{what} flagged from tau = {:.3} (t nu0(0) = {:.2}, block {b}); the D* window and \
             the Haff fit are cut to the homogeneous period before it",
            tau[bounds[b].0], t_nu0[bounds[b].0],
        ));
    } else if let Some(b) = assessment.homogeneity.as_ref().and_then(|h| h.end_block) {
        notes.push(format!(
            "the homogeneity flags fire from tau = {:.3} (block {b}); the D* window is NOT cut \
             (--no-homogeneity-cut)",
            tau[bounds[b].0]
        ));
    }

    // The theory clock: c(t) = int 2 d D0_E(T(t')) dt' (E 39), (E 46); D0_E is proportional to
    // sqrt(T) (E 32), so it is 2 d D0_E(1) int sqrt(T) dt, integrated between samples as tau
    // is (haff_theory::sqrt_temperature_integral: exact for a Haff law, from ln T, finite for
    // every T the file can hold).
    let clock: Vec<Vec<f64>> = trajs
        .iter()
        .map(|t| {
            let unit =
                reduced_slope_normalisation(t.number_density, 1.0, 1.0, 1.0, dim, t.contact_value);
            let mut c = vec![0.0; n];
            for i in 1..n {
                c[i] = c[i - 1]
                    + unit
                        * haff_theory::sqrt_temperature_integral(
                            t.time[i - 1],
                            t.ln_temperature[i - 1],
                            t.time[i],
                            t.ln_temperature[i],
                        );
            }
            c
        })
        .collect();
    let ens = Ensemble {
        tau: tau.clone(),
        t_nu0: t_nu0.clone(),
        y: trajs.iter().map(|t| t.msd[..n].to_vec()).collect(),
        clock,
    };
    // The block plateau rule, shown for comparison (D* is from the windows below).
    let slope_result = match slope::analyse(
        &ens,
        bounds,
        usable,
        &settings.plateau,
        alpha,
        slope::Error::BetweenMembers,
    ) {
        Ok(r) => Some(r),
        Err(AnalysisError::Insufficient { reason, .. }) => {
            notes.push(format!(
                "block plateau rule (for comparison) not applied: {reason}"
            ));
            None
        }
        Err(e) => return Err(e),
    };
    // The window analysis of D(t) ([`crate::windows`]) over the usable range: to the end of
    // the run, or (unless --no-homogeneity-cut) to where the gas leaves the HCS: the
    // homogeneity flags' cut or the departure from Haff's law, whichever is first.
    let hom_end = cut_block.map(|b| bounds[b].0);
    let haff_end = match &assessment.haff {
        // The last sample before the departure.
        Ok(h) if settings.homogeneity_cut && h.departs == Some(true) => h
            .departure_tau
            .map(|t| tau.partition_point(|&x| x < t).saturating_sub(1).min(n - 1)),
        _ => None,
    };
    let (end_sample, range_end) = match hom_end.into_iter().chain(haff_end).min() {
        Some(e) => (e, RangeEnd::Hcs),
        None => (n - 1, RangeEnd::RunEnd),
    };
    let wbounds = windows::doubling_bounds(tau, end_sample, settings.windows.first_tau);
    // Elastic spheres: the box's slowest shear mode, after a few of whose relaxation times the
    // tail is cut off (Enskog viscosity, crate::finite_size).
    let box_time = (dim == Dim::Three && alpha == 1.0)
        .then(|| {
            finite_size::shear_mode_tau(
                first.n_particles,
                first.number_density,
                first.packing_fraction,
                first.contact_value,
            )
        })
        .flatten();
    let regime = Regime::md(u32::from(dim), alpha).with_box_time(box_time);
    let conv = windows::assess(
        tau,
        &wbounds,
        &ens.block_values(&wbounds),
        regime,
        &settings.windows,
        settings.plateau.significance,
        UsableRange {
            end_tau: tau[end_sample],
            end: range_end,
        },
    );
    let d = match (conv.value, conv.std_error, conv.first_window) {
        (Some(value), Some(std_error), Some(first)) => {
            if !conv.transport_coefficient {
                notes.push(format!(
                    "D* is not a transport coefficient: {}",
                    conv.reason
                ));
            }
            Some(DStar {
                value,
                std_error,
                window: ens.span((wbounds[first].0, wbounds[wbounds.len() - 1].1)),
                plateau_found: conv.status == Status::Plateau,
                status: conv.status.name(),
                transport_coefficient: conv.transport_coefficient,
                reason: conv.reason.clone(),
                estimator: "windows",
                cut_to_homogeneous: range_end == RangeEnd::Hcs,
            })
        }
        _ => {
            notes.push(format!("D* not measured: {}", conv.reason));
            None
        }
    };
    let curve = slope::curve(&ens, settings.curve_points);

    // Haff's law: its failures are reported, never replaced by a number.
    match &assessment.haff {
        Ok(h) => {
            if !h.failed_members.is_empty() {
                let list: Vec<String> = h
                    .failed_members
                    .iter()
                    .map(|f| format!("{}: {}", file_label(&trajs[f.member].path), f.reason))
                    .collect();
                notes.push(format!(
                    "Haff fit failed for {} of {} trajectories, left out of the zeta* mean: {}",
                    h.failed_members.len(),
                    m,
                    list.join("; ")
                ));
            }
            if !h.running_fit_failures.is_empty() {
                let mut who: Vec<usize> = h.running_fit_failures.iter().map(|f| f.member).collect();
                who.sort_unstable();
                who.dedup();
                let f0 = &h.running_fit_failures[0];
                notes.push(format!(
                    "the running Haff fit failed in {} (trajectory, block) case(s), left out of \
                     those blocks' departure test: trajectories {}; first: {} in block {}: {}",
                    h.running_fit_failures.len(),
                    who.iter()
                        .map(|&j| file_label(&trajs[j].path))
                        .collect::<Vec<_>>()
                        .join(", "),
                    file_label(&trajs[f0.member].path),
                    f0.block.map_or("-".into(), |b| b.to_string()),
                    f0.reason
                ));
            }
            if h.fitted_members == 1 && m > 1 {
                notes.push("zeta* from a single fitted trajectory: no standard error".to_string());
            }
        }
        Err(reason) => notes.push(format!("Haff's law not measured: {reason}")),
    }

    // Error against cost. The cost of excluded (stopped) runs is not counted: the points
    // are over the members used.
    // Binary collisions of the equilibration: the file's value is collisions per particle,
    // 2 x binary collisions / N.
    let eq = haff_theory::binary_collisions(
        first.equilibration_collisions_per_particle,
        first.n_particles as usize,
    );
    let cpu: std::result::Result<Vec<f64>, String> = trajs
        .iter()
        .map(|t| {
            t.cpu_seconds
                .clone()
                .map_err(|why| format!("{}: {why}", file_label(&t.path)))
        })
        .collect();
    let (unit, member_costs): (&'static str, Vec<f64>) = match cpu {
        Ok(c) => ("cpu_seconds", c),
        Err(why) => {
            notes.push(format!(
                "CPU seconds unknown ({why}): cost in collisions (equilibration included)"
            ));
            (
                "collisions",
                trajs.iter().map(|t| eq + t.step[n - 1] as f64).collect(),
            )
        }
    };
    // Member subsets of the window estimator (its choice of start held fixed); no window
    // subsets: a shorter run has other windows.
    let cost = d.as_ref().map(|d| {
        let vals = conv.member_values.clone();
        let points = cost::member_points(&member_costs, d.window.tau_end, |idx| {
            let v: Vec<f64> = idx.iter().map(|&j| vals[j]).collect();
            Some(mean_and_std_error(&v))
        });
        cost_report(unit, &member_costs, points, settings, d.value)
    });
    if let Some(why) = cost.as_ref().and_then(|c| c.law_not_fitted.as_ref()) {
        notes.push(format!("cost law not fitted: {why}"));
    }

    match &first.intruder {
        // A species of a mixture other than the first: the intruder's theory, not the
        // self-diffusion forms. T_s/T_1 averaged over the trajectories, per sample.
        Some((name, file)) => {
            let mut mean = file.clone();
            mean.temperature_ratio_units = trajs
                .iter()
                .filter_map(|t| Some(t.intruder.as_ref()?.1.temperature_ratio.clone()))
                .collect();
            mean.temperature_ratio = (0..n)
                .map(|i| {
                    trajs
                        .iter()
                        .filter_map(|t| t.intruder.as_ref()?.1.temperature_ratio.get(i).copied())
                        .sum::<f64>()
                        / m as f64
                })
                .collect();
            if file.fraction.is_some() {
                notes.push(format!(
                    "species {name}: the MSD and D* are its own; the first species holds less \
                     than {} % of the particles: a mixture, not the tracer limit",
                    crate::input::TRACER_SHARE * 100.0
                ));
            } else {
                notes.push(format!(
                    "species {name}: the MSD and D* are its own; as an intruder in the first \
                 species, D0* and T0/T against the tracer-limit theory of a dilute gas (the \
                 Enskog factor g_e of the gas's packing fraction is taken out of D*; the \
                 intruder's own contact value is not known and not applied; its concentration is \
                 not in the theory)"
                ));
            }
            report.intruder = Some(super::dsmc::intruder_report(
                dim,
                alpha,
                &mean,
                ("sonine_hcs", haff_theory::intruder::GasModel::SonineHcs),
                1.0 / first.contact_value,
                d.as_ref(),
                &mut notes,
            ));
        }
        None => match &rough_theory {
            Some(t) => {
                report.theory = d
                    .as_ref()
                    .map(|d| vec![super::rough::theory_row(d.value, d.std_error, t, dim)])
                    .unwrap_or_default();
                let units: Vec<&[f64]> = trajs
                    .iter()
                    .filter_map(|t| t.rough.as_ref().map(|r| &r.temperature_ratio[..n]))
                    .collect();
                let window = d.as_ref().map(|d| (d.window.tau_start, d.window.tau_end));
                let tau_mean: Vec<f64> = (0..n)
                    .map(|i| trajs.iter().map(|t| t.tau[i]).sum::<f64>() / m as f64)
                    .collect();
                report.rough = Some(super::rough::report(t, dim, &tau_mean, &units, window));
                notes.push(
                    "rough particles: T, tau and D0_E are the translational ones; D* against \
                     the rough first-Sonine theory (dilute, Maxwellian HCS; the smooth forms do \
                     not apply); the Haff law with the rough Maxwellian cooling rate"
                        .into(),
                );
            }
            None => {
                report.theory = d
                    .as_ref()
                    .map(|d| theory_rows(d.value, d.std_error, alpha, dim))
                    .unwrap_or_default();
            }
        },
    }
    report.samples = n;
    report.d_star = d;
    report.slope = slope_result;
    report.curve = Some(curve);
    report.hcs = Some(assessment.verdict());
    report.haff = assessment.haff.ok();
    report.homogeneity = assessment.homogeneity;
    report.cost = cost;
    report.finite_size = settings.finite_size.and_then(|setting| {
        finite_size::yeh_hummer(
            setting,
            dim,
            alpha,
            first.n_particles,
            first.number_density,
            first.packing_fraction,
            first.contact_value,
            report
                .d_star
                .as_ref()
                .map(|d| (d.value, d.std_error, d.status)),
        )
    });
    let member_values = conv.member_values.clone();
    report.windows = Some(conv);
    report.green_kubo = md_green_kubo(
        &trajs,
        dim,
        regime,
        report
            .d_star
            .as_ref()
            .map(|d| (d.value, d.std_error, member_values.as_slice())),
        settings,
        &mut notes,
    )?;
    if let (Some(_), RangeEnd::Hcs) = (&report.green_kubo, range_end) {
        notes.push(format!(
            "the MSD D* windows end where the gas leaves the homogeneous cooling state (tau = \
             {:.3}), the VACF's origins do not: the Green-Kubo D* averages over the whole run \
             from its vacf_from_tau",
            tau[end_sample]
        ));
    }
    report.notes = notes;
    Ok(report)
}

/// The Green–Kubo D* of an MD group ([`crate::vacf`]): one unit per trajectory file, the
/// same trajectories as the MSD D*, paired with the per-trajectory values of its window
/// estimator (`own`: value, error, per-member values), with the window analysis of the
/// running integral.
fn md_green_kubo(
    trajs: &[&MdTrajectory],
    dim: Dim,
    regime: Regime,
    own: Option<(f64, f64, &[f64])>,
    settings: &Settings,
    notes: &mut Vec<String>,
) -> Result<Option<GreenKubo>> {
    let malformed: Vec<String> = trajs
        .iter()
        .filter_map(|t| t.vacf_error.as_ref())
        .cloned()
        .collect();
    if !malformed.is_empty() {
        notes.push(format!(
            "Green-Kubo D* not computed: {} of {} trajectories have a malformed /vacf: {}",
            malformed.len(),
            trajs.len(),
            malformed.join("; ")
        ));
        return Ok(None);
    }
    let with: Vec<(&std::path::Path, &VacfFile)> = trajs
        .iter()
        .filter_map(|t| t.vacf.as_ref().map(|v| (t.path.as_path(), v)))
        .collect();
    if with.is_empty() {
        return Ok(None);
    }
    if with.len() < trajs.len() {
        let missing: Vec<String> = trajs
            .iter()
            .filter(|t| t.vacf.is_none())
            .map(|t| file_label(&t.path))
            .collect();
        notes.push(format!(
            "Green-Kubo D* not computed: {} of {} trajectories have no /vacf ({}); it would be \
             over other trajectories than the MSD D*",
            missing.len(),
            trajs.len(),
            missing.join(", ")
        ));
        return Ok(None);
    }
    let window_rule = (regime, settings.windows, settings.plateau.significance);
    let mut gk = match vacf::group(&with, dim, "md_reduced_slope", Some(window_rule), notes) {
        Ok(Some(gk)) => gk,
        Ok(None) => return Ok(None),
        Err(e) => {
            notes.push(format!("Green-Kubo D* not computed: {e}"));
            return Ok(None);
        }
    };
    if let Some((value, std_error, member_values)) = own {
        let one_each = with.iter().all(|(_, v)| v.units.len() == 1);
        vacf::compare(&mut gk, value, std_error, one_each.then_some(member_values));
    }
    Ok(Some(gk))
}

/// The file name of a path, for notes.
fn file_label(p: &std::path::Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
