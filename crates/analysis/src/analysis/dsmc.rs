//! The analysis of a DSMC group: one file (method, alpha) and its replicas.

use haff_theory::{msd_reduced, DStarForm, Dim};

use super::*;
use crate::input::{DsmcMethod, DsmcRun, DsmcSeries};
use crate::windows::{self, RangeEnd, Regime, Status, UsableRange};

/// The converged `D*` for a measured Sonine shape and cooling rate ([`MeasuredBathTheory`]).
fn measured_bath_d_star(
    alpha: f64,
    dim: Dim,
    gas: &GasShapeReport,
) -> std::result::Result<(f64, f64, f64), haff_theory::LorentzError> {
    let bath = haff_theory::IsotropicDistribution::sonine(dim, &[gas.a2.value, gas.a3.value])?;
    let mut problem = haff_theory::LorentzProblem::converged(dim, alpha, bath);
    problem.cooling_rate = haff_theory::lorentz::CoolingRate::Value(gas.cooling_rate.value);
    let seq = problem.d_star_sequence(MEASURED_BATH_TERMS)?;
    let last = seq[MEASURED_BATH_TERMS - 1];
    let spread = seq[MEASURED_BATH_TERMS - 4..MEASURED_BATH_TERMS - 1]
        .iter()
        .map(|d| (d - last).abs())
        .fold(0.0, f64::max);
    Ok((last, (last - seq[MEASURED_BATH_TERMS - 2]).abs(), spread))
}
/// The window means of a gas file's shape and cooling ([`GasShapeReport`]) over
/// `tau >= from_tau`; `None` without them, or with fewer than two replicas (no error) or no
/// sample in the window.
fn gas_shape_report(run: &DsmcRun, from_tau: f64) -> Option<GasShapeReport> {
    let shape = run.gas_shape.as_ref()?;
    let window: Vec<usize> = (0..run.tau.len())
        .filter(|&i| run.tau[i] >= from_tau - 1e-9 * from_tau.max(1.0))
        .collect();
    if window.is_empty() || run.replicas < 2 {
        return None;
    }
    let estimate = |rows: &[Vec<f64>]| -> ValueError {
        let per_replica: Vec<f64> = (0..run.replicas)
            .map(|j| window.iter().map(|&i| rows[i][j]).sum::<f64>() / window.len() as f64)
            .collect();
        let (value, std_error) = haff_numerics::stats::mean_and_std_error(&per_replica);
        ValueError { value, std_error }
    };
    Some(GasShapeReport {
        from_tau,
        a2: estimate(&shape.a2),
        a3: estimate(&shape.a3),
        // Row 0 repeats the first interval: the window's rows are intervals inside it.
        cooling_rate: estimate(&shape.cooling_rate),
        a2_van_noije_ernst: haff_theory::a2(run.alpha, run.dim),
        cooling_rate_first_sonine: haff_theory::zeta_star(run.alpha, run.dim),
        theory_measured_bath: None,
    })
}

pub(super) fn analyse_dsmc(run: &DsmcRun, settings: &Settings) -> Result<GroupReport> {
    let mut notes: Vec<String> = run.notes.clone();
    let stopped = run
        .outcome
        .is_stop()
        .then(|| file_outcome(&run.path, &run.outcome));
    if let Some(s) = &stopped {
        notes.push(format!(
            "the run stopped early ({}{}): analysed up to the stop (tau = {:.3}); its D* is \
             that of a shorter run than the scene asked for",
            s.outcome,
            s.message
                .as_ref()
                .map_or(String::new(), |m| format!(": {m}")),
            run.tau[run.tau.len() - 1]
        ));
    }
    if run.outcome == Outcome::Unknown {
        notes.push(
            "the file has no /parameters@outcome (written before it was recorded): used as a \
             completed run"
                .into(),
        );
    }
    let dim = run.dim;
    let alpha = run.alpha;
    let n = run.tau.len();
    let t_nu0: Vec<f64> = run.time.iter().map(|t| t * run.nu0_initial).collect();
    let primary = if run.bath == "maxwellian" {
        DStarForm::GaussianBath.name()
    } else {
        DStarForm::FirstSonine.name()
    };
    // Cost per replica, pro rata.
    let total_collisions = run
        .tagged_collisions_per_particle
        .as_ref()
        .map(|c| c[n - 1] * run.n_particles as f64);
    let (unit, total): (&'static str, f64) = match (&run.cpu_seconds, total_collisions) {
        (Ok(c), _) => ("cpu_seconds", *c),
        (Err(why), Some(c)) => {
            notes.push(format!(
                "CPU seconds unknown ({why}): cost in collisions of the tagged particles"
            ));
            ("collisions", c)
        }
        (Err(why), None) => {
            notes.push(format!(
                "CPU seconds unknown ({why}) and no observables/tagged_collisions_per_particle: \
                 cost in tau x particles (unit \"tau_particles\", a proxy of the work, not a count)"
            ));
            ("tau_particles", run.tau[n - 1] * run.n_particles as f64)
        }
    };
    let member_costs = vec![total / run.replicas as f64; run.replicas];
    let fraction_at = |i: usize| -> f64 {
        match &run.tagged_collisions_per_particle {
            Some(c) if c[n - 1] > 0.0 => c[i] / c[n - 1],
            _ => run.tau[i] / run.tau[n - 1],
        }
    };
    let mut report = GroupReport {
        kind: Kind::Dsmc,
        method: match run.method {
            DsmcMethod::Msd => "dsmc_msd",
            DsmcMethod::Sine => "dsmc_sine",
        },
        alpha,
        dim: u32::from(dim),
        files: vec![path_string(&run.path)],
        member_kind: "replicas",
        members: run.replicas,
        samples: n,
        n_particles: run.n_particles,
        number_density: run.number_density,
        packing_fraction: None,
        contact_value: None,
        nu0_initial: run.nu0_initial,
        bath: Some(run.bath.clone()),
        primary_theory: primary,
        d_star: None,
        theory: Vec::new(),
        slope: None,
        curve: None,
        msd_line: None,
        sine: None,
        haff: None,
        homogeneity: None,
        cost: None,
        windows: None,
        finite_size: None,
        writer_d_star: run
            .writer_d_star
            .map(|(value, std_error)| ValueError { value, std_error }),
        // The writer's window; without one, the D* window's start (set below, once known),
        // never tau = 0, where the gas is still the Maxwellian it started from.
        gas: run
            .fit_from_tau
            .and_then(|from_tau| gas_shape_report(run, from_tau)),
        hcs: None,
        green_kubo: None,
        excluded: Vec::new(),
        stopped,
        outcome_unknown: usize::from(run.outcome == Outcome::Unknown),
        notes: Vec::new(),
        intruder: None,
        rough: None,
    };
    let rough_theory = match &run.rough {
        Some(r) => Some(super::rough::theory(alpha, dim, r.beta, r.kappa)?),
        None => None,
    };
    if rough_theory.is_some() {
        report.primary_theory = super::rough::ROUGH_FORM;
    }
    match &run.series {
        DsmcSeries::Msd(rows) => {
            let r_count = run.replicas;
            let unit_slope = msd_reduced(1.0, 1.0, dim);
            let clock: Vec<f64> = run.tau.iter().map(|t| unit_slope * t).collect();
            let ens = Ensemble {
                tau: run.tau.clone(),
                t_nu0: t_nu0.clone(),
                y: (0..r_count)
                    .map(|r| rows.iter().map(|row| row[r]).collect())
                    .collect(),
                clock: vec![clock; r_count],
            };
            let mut bounds = block_bounds(&run.tau, settings.blocks);
            // The writer's fit_from_tau is the end of the transient the scene declared: no
            // plateau starts before it (at strong dissipation the rule alone can accept an
            // early start whose slope is still rising; a block that straddles it is dropped).
            if let Some(from) = run.fit_from_tau {
                let before = bounds.len();
                bounds.retain(|&(first, _)| run.tau[first] >= from - 1e-9 * from.max(1.0));
                if bounds.len() < before {
                    notes.push(format!(
                        "plateau search from the writer's fit_from_tau = {from}: {} of {before} blocks before it left out",
                        before - bounds.len()
                    ));
                }
            }
            // The windows of D(t) test the plateau for a trend (the Boltzmann equation has no
            // long-time tail: a trend is a transient still settling), from the writer's
            // fit_from_tau if it is later than the rule's first window.
            let mut rule = settings.windows;
            if let Some(from) = run.fit_from_tau {
                rule.first_tau = rule.first_tau.max(from);
            }
            let wbounds = windows::doubling_bounds(&run.tau, n - 1, rule.first_tau);
            let conv = windows::assess(
                &run.tau,
                &wbounds,
                &ens.block_values(&wbounds),
                Regime::boltzmann(),
                &rule,
                settings.plateau.significance,
                UsableRange {
                    end_tau: run.tau[n - 1],
                    end: RangeEnd::RunEnd,
                },
            );
            match slope::analyse(
                &ens,
                &bounds,
                bounds.len(),
                &settings.plateau,
                alpha,
                slope::Error::Jackknife,
            ) {
                Ok(r) => {
                    let (status, reason) = if !r.plateau.found {
                        (
                            Status::NotSettled,
                            format!(
                                "no block start passes the plateau test at significance {}; the \
                                 best window (p = {:.3}) is used, not a transport coefficient",
                                settings.plateau.significance, r.plateau.p_value
                            ),
                        )
                    } else if conv.status == Status::Plateau {
                        (
                            Status::Plateau,
                            format!(
                                "block plateau rule from tau {:.4}; the windows agree: {}",
                                r.window.tau_start, conv.reason
                            ),
                        )
                    } else {
                        (
                            conv.status,
                            format!(
                                "the block plateau rule accepts tau {:.4} .. {:.4}, but the \
                                 windows of D(t) do not: {}",
                                r.window.tau_start, r.window.tau_end, conv.reason
                            ),
                        )
                    };
                    if status != Status::Plateau {
                        notes.push(format!("D* is not a transport coefficient: {reason}"));
                    }
                    let slope_v = unit_slope * r.value;
                    let w = r.window;
                    let icpt: Vec<f64> = (w.first_sample..=w.last_sample)
                        .map(|i| mean(&rows[i]) - slope_v * run.tau[i])
                        .collect();
                    report.msd_line = Some(MsdLine {
                        slope: slope_v,
                        intercept: mean(&icpt),
                    });
                    let vals = r.member_values.clone();
                    let mut points = cost::member_points(&member_costs, w.tau_end, |idx| {
                        let v: Vec<f64> = idx.iter().map(|&j| vals[j]).collect();
                        Some(mean_and_std_error(&v))
                    });
                    let cost_at = |i: usize| total * fraction_at(i);
                    points.extend(slope_window_points(
                        &r,
                        &bounds,
                        &cost_at,
                        &run.tau,
                        settings.plateau.min_blocks,
                    ));
                    report.cost = Some(cost_report(unit, &member_costs, points, settings, r.value));
                    report.d_star = Some(DStar {
                        value: r.value,
                        std_error: r.std_error,
                        window: r.window,
                        plateau_found: status == Status::Plateau,
                        status: status.name(),
                        transport_coefficient: status.transport_coefficient(),
                        reason,
                        estimator: "block_plateau",
                        cut_to_homogeneous: false,
                    });
                    report.slope = Some(r);
                }
                Err(AnalysisError::Insufficient { reason, .. }) => {
                    notes.push(format!("D* not measured: {reason}"));
                }
                Err(e) => return Err(e),
            }
            report.windows = Some(conv);
            report.curve = Some(slope::curve(&ens, settings.curve_points));
        }
        DsmcSeries::Sine { amplitude, k, q } => {
            let input = SineInput {
                tau: &run.tau,
                t_nu0: &t_nu0,
                amplitude,
                k: *k,
                dim,
            };
            if let Some(q) = q {
                // (E 42): k = q / ((K_d/2) n sigma^(d-1)).
                let expected = haff_theory::reduced_wave_number(*q, run.number_density, 1.0, dim);
                if (expected / k - 1.0).abs() > 1e-9 {
                    notes.push(format!(
                        "the file's reduced wave number k = {k} differs from (E 42) with its q = {q}: {expected}; the file's k is used"
                    ));
                }
            }
            match sine::analyse(
                &input,
                settings.blocks,
                &settings.plateau,
                settings.sine_snr,
                alpha,
            ) {
                Ok(s) => {
                    if !s.plateau.found {
                        notes.push(format!(
                            "no block start passes the plateau test on the local decay rate at significance {}; the best start (p = {:.3}) is used",
                            settings.plateau.significance, s.plateau.p_value
                        ));
                    }
                    let all_window = (s.window.first_sample, s.window.last_sample);
                    let mut points = cost::member_points(&member_costs, s.window.tau_end, |idx| {
                        sine::estimate_subset(&input, idx, all_window)
                    });
                    let all: Vec<usize> = (0..run.replicas).collect();
                    let start = s.window.first_sample;
                    for b in s.blocks.iter().filter(|b| b.span.last_sample > start + 2) {
                        let end = b.span.last_sample;
                        if let Some((d, se)) = sine::estimate_subset(&input, &all, (start, end)) {
                            points.push(CostPoint {
                                subset: Subset::Window,
                                members: run.replicas,
                                groups: 1,
                                window_end_tau: run.tau[end],
                                cost: total * fraction_at(end),
                                d_star: d,
                                std_error: se,
                                dof: run.replicas - 1,
                            });
                        }
                    }
                    report.cost =
                        Some(cost_report(unit, &member_costs, points, settings, s.d_star));
                    let status = if s.plateau.found {
                        Status::Plateau
                    } else {
                        Status::NotSettled
                    };
                    report.d_star = Some(DStar {
                        value: s.d_star,
                        std_error: s.d_star_std_error,
                        window: s.window,
                        plateau_found: s.plateau.found,
                        status: status.name(),
                        transport_coefficient: s.plateau.found,
                        reason: if s.plateau.found {
                            format!(
                                "the local decay rate has its plateau from tau {:.4} (block rule)",
                                s.window.tau_start
                            )
                        } else {
                            "no block start passes the plateau test on the local decay rate: \
                             the best start is used, not a transport coefficient"
                                .into()
                        },
                        estimator: "sine",
                        cut_to_homogeneous: false,
                    });
                    report.sine = Some(s);
                }
                Err(AnalysisError::Insufficient { reason, .. }) => {
                    notes.push(format!("D* not measured: {reason}"));
                }
                Err(e) => return Err(e),
            }
        }
    }
    if let Some(intruder) = &run.intruder {
        // The self-diffusion forms do not apply: the intruder's theory instead.
        use haff_theory::intruder::GasModel;
        let gas = match run.bath.as_str() {
            "maxwellian" => ("prescribed_maxwellian", GasModel::PrescribedMaxwellian),
            "hcs" => ("sonine_hcs", GasModel::SonineHcs),
            _ => {
                notes.push(
                    "intruder theory: the first-Sonine bath unclipped (the run clips it where \
                     negative; the clipped mass is in the file)"
                        .into(),
                );
                ("first_sonine", GasModel::FirstSonine)
            }
        };
        report.intruder = Some(intruder_report(
            run.dim,
            run.alpha,
            intruder,
            gas,
            1.0,
            report.d_star.as_ref(),
            &mut notes,
        ));
    } else if let (Some(d), Some(t)) = (&report.d_star, &rough_theory) {
        report.theory = vec![super::rough::theory_row(d.value, d.std_error, t, dim)];
    } else if let Some(d) = &report.d_star {
        report.theory = theory_rows(d.value, d.std_error, alpha, dim);
    }
    if let (Some(r), Some(t)) = (&run.rough, &rough_theory) {
        let units: Vec<&[f64]> = if r.temperature_ratio_units.is_empty() {
            vec![r.temperature_ratio.as_slice()]
        } else {
            r.temperature_ratio_units
                .iter()
                .map(Vec::as_slice)
                .collect()
        };
        let window = report
            .d_star
            .as_ref()
            .map(|d| (d.window.tau_start, d.window.tau_end));
        report.rough = Some(super::rough::report(t, dim, &run.tau, &units, window));
        notes.push(
            "rough particles: T, tau and D0 are the translational ones; D* against the rough \
             first-Sonine theory (the smooth forms do not apply); the gas's a2, a3 are \
             translational, and the smooth theories of the gas's shape do not apply"
                .into(),
        );
    }
    if let (None, None, Some(d)) = (&report.gas, run.fit_from_tau, &report.d_star) {
        let from_tau = run.tau[d.window.first_sample];
        report.gas = gas_shape_report(run, from_tau);
        if report.gas.is_some() {
            notes.push(format!(
                "the file has no /parameters@fit_from_tau: the gas's a2, a3, zeta* are averaged \
                 from the D* window's start, tau = {from_tau}"
            ));
        }
    }
    // Tracer intruders in the gas engine: also the converged theory with the gas's measured
    // shape (its a2, a3 over the window), as the gas's own D* is compared with its measured
    // bath: the linear cumulants of `sonine_hcs` can be off where the gas is far from
    // Maxwellian (disks at strong dissipation).
    if let (Some(gas), Some(i), Some(file)) = (
        report.gas.as_ref(),
        report.intruder.as_mut(),
        run.intruder.as_ref(),
    ) {
        if file.fraction.is_none() && run.bath == "hcs" {
            let model = haff_theory::intruder::GasModel::SonineShape {
                a2: gas.a2.value,
                a3: gas.a3.value,
            };
            match haff_theory::Intruder::new(file.mass_ratio, file.size_ratio, alpha, file.alpha0)
                .map_err(haff_theory::intruder::ConvergedError::from)
                .and_then(|p| {
                    haff_theory::intruder::converged(
                        &p,
                        dim,
                        model,
                        INTRUDER_TERMS,
                        INTRUDER_TERMS,
                        None,
                    )
                }) {
                Ok(c) => {
                    i.converged_measured_gas = Some(IntruderConvergedReport {
                        gas: "measured_sonine_hcs",
                        terms: INTRUDER_TERMS,
                        temperature_ratio: c.temperature_ratio,
                        d0_star: c.d0_star,
                        spread_last_terms: c.spread_last_terms,
                        deviation_std_errors: i
                            .d0_star
                            .as_ref()
                            .filter(|d| d.std_error > 0.0)
                            .map(|d| (d.value - c.d0_star) / d.std_error),
                    })
                }
                Err(e) => notes.push(format!(
                    "converged intruder theory with the measured gas shape not computed: {e}"
                )),
            }
        }
    }
    // The self-diffusion theory of the measured bath is the gas's own D*: not an intruder's.
    let self_diffusion = run.intruder.is_none() && run.rough.is_none();
    if let (Some(gas), Some(d), true) = (report.gas.as_mut(), &report.d_star, self_diffusion) {
        match measured_bath_d_star(alpha, dim, gas) {
            Ok((value, last_step, spread_last_terms)) => {
                gas.theory_measured_bath = Some(MeasuredBathTheory {
                    d_star: value,
                    last_step,
                    spread_last_terms,
                    terms: MEASURED_BATH_TERMS,
                    deviation_std_errors: (d.std_error > 0.0)
                        .then(|| (d.value - value) / d.std_error),
                })
            }
            Err(e) => notes.push(format!(
                "converged theory of the measured bath (a2 = {}, a3 = {}, zeta* = {}) not computed: {e}",
                gas.a2.value, gas.a3.value, gas.cooling_rate.value
            )),
        }
    }
    if let Some(why) = report.cost.as_ref().and_then(|c| c.law_not_fitted.as_ref()) {
        notes.push(format!("cost law not fitted: {why}"));
    }
    if let Some(e) = &run.vacf_error {
        notes.push(format!("Green-Kubo D* not computed: {e}"));
    }
    if let Some(v) = &run.vacf {
        // One unit per replica; paired with the MSD's per-replica plateau values.
        let window_rule = (
            Regime::boltzmann(),
            settings.windows,
            settings.plateau.significance,
        );
        let mut gk = match vacf::group(
            &[(run.path.as_path(), v)],
            dim,
            report.method,
            Some(window_rule),
            &mut notes,
        ) {
            Ok(gk) => gk,
            Err(e) => {
                notes.push(format!("Green-Kubo D* not computed: {e}"));
                None
            }
        };
        if let (Some(gk), Some(d)) = (gk.as_mut(), &report.d_star) {
            let per_unit = match &report.slope {
                Some(r) if v.units.len() == run.replicas => Some(r.member_values.as_slice()),
                Some(_) => {
                    notes.push(format!(
                        "Green-Kubo: vacf_units = {} but {} replicas: the difference is not \
                         paired per replica (errors combined)",
                        v.units.len(),
                        run.replicas
                    ));
                    None
                }
                None => None,
            };
            vacf::compare(gk, d.value, d.std_error, per_unit);
        }
        // An intruder's D0* from the same integral: C is of the intruders' velocities in the
        // bath's thermal unit, so D*_GK is D/D0 of the gas as the MSD's d_star is.
        if let (Some(gk), Some(i)) = (gk.as_ref(), report.intruder.as_mut()) {
            let to_star = 0.5 * dim.as_f64() / i.d0_reference;
            i.d0_star_green_kubo = gk.std_error.map(|e| ValueError {
                value: gk.d_star * to_star,
                std_error: e * to_star,
            });
        }
        report.green_kubo = gk;
    }
    report.notes = notes;
    Ok(report)
}

/// `K_max` of the converged intruder theory of [`IntruderReport`].
pub const INTRUDER_TERMS: usize = 10;

/// An intruder group's D0* and T0/T against its theory (docs/kinetic_theory.md §8): `gas` the
/// theory's gas (name, model); `d_over_d0` turns the group's `d_star` into `D/D0` of the gas
/// (1 for DSMC, `1/g_e` for MD's Enskog-reduced D*).
pub(super) fn intruder_report(
    dim: Dim,
    alpha: f64,
    file: &crate::input::IntruderFile,
    gas: (&'static str, haff_theory::intruder::GasModel),
    d_over_d0: f64,
    d_star: Option<&DStar>,
    notes: &mut Vec<String>,
) -> IntruderReport {
    use haff_theory::intruder::{converged, d0_reference, d0_star_first_sonine, temperature_ratio};
    let intruder =
        match haff_theory::Intruder::new(file.mass_ratio, file.size_ratio, alpha, file.alpha0) {
            Ok(i) => i,
            Err(e) => {
                notes.push(format!("intruder parameters out of range ({e}): no theory"));
                return IntruderReport {
                    mass_ratio: file.mass_ratio,
                    size_ratio: file.size_ratio,
                    alpha0: file.alpha0,
                    fraction: file.fraction,
                    d0_reference: f64::NAN,
                    d0_star: None,
                    d0_star_green_kubo: None,
                    temperature_ratio: None,
                    temperature_ratio_std_error: None,
                    temperature_ratio_maxwellian: f64::NAN,
                    d0_star_first_sonine: None,
                    converged: None,
                    converged_measured_gas: None,
                };
            }
        };
    let reference = d0_reference(&intruder, dim);
    let to_star = d_over_d0 * 0.5 * dim.as_f64() / reference;
    let d0_star = d_star.map(|d| ValueError {
        value: d.value * to_star,
        std_error: d.std_error * to_star,
    });
    let window_mean = |series: &[f64]| {
        d_star.and_then(|d| {
            let (a, b) = (
                d.window.first_sample,
                d.window.last_sample.min(series.len().checked_sub(1)?),
            );
            let values = series.get(a..=b)?;
            Some(values.iter().sum::<f64>() / values.len() as f64)
        })
    };
    let temperature_ratio_window = window_mean(&file.temperature_ratio);
    let unit_means: Vec<f64> = file
        .temperature_ratio_units
        .iter()
        .filter_map(|u| window_mean(u))
        .collect();
    let temperature_ratio_std_error =
        (unit_means.len() >= 2).then(|| crate::stats::mean_and_std_error(&unit_means).1);
    let gamma = match (file.fraction, file.other_species) {
        (Some(_), others) if others > 0 => {
            notes.push(format!(
                "{others} other species: no binary mixture theory for this species' T0/T"
            ));
            Ok(f64::NAN)
        }
        (Some(x), _) => haff_theory::intruder::mixture_temperature_ratio(&intruder, x, dim),
        (None, _) => temperature_ratio(&intruder, dim),
    };
    let gamma = match gamma {
        Ok(g) => g,
        Err(e) => {
            notes.push(format!(
                "Maxwellian intruder temperature ratio not computed: {e}"
            ));
            f64::NAN
        }
    };
    let first = match file.fraction {
        Some(_) => None,
        None => d0_star_first_sonine(&intruder, dim).ok().flatten(),
    };
    let (gas, model) = gas;
    let solved = match file.fraction {
        Some(x) => {
            notes.push(format!(
                "a binary mixture (intruder fraction {x}): no D0 theory at finite fraction; T0/T \
                 (over the gas species' T) against the mixture's Maxwellian value \
                 (docs/kinetic_theory.md §8.9)"
            ));
            None
        }
        None => Some(converged(
            &intruder,
            dim,
            model,
            INTRUDER_TERMS,
            INTRUDER_TERMS,
            None,
        )),
    };
    let converged = match solved {
        None => None,
        Some(Ok(c)) => Some(IntruderConvergedReport {
            gas,
            terms: INTRUDER_TERMS,
            temperature_ratio: c.temperature_ratio,
            d0_star: c.d0_star,
            spread_last_terms: c.spread_last_terms,
            deviation_std_errors: d0_star
                .as_ref()
                .filter(|d| d.std_error > 0.0)
                .map(|d| (d.value - c.d0_star) / d.std_error),
        }),
        Some(Err(e)) => {
            notes.push(format!("converged intruder theory not computed: {e}"));
            None
        }
    };
    notes.push(format!(
        "intruder (m0/m = {}, sigma0/sigma = {}, alpha0 = {}): D0* = D0/D0_ref = (D/D0 of the \
         gas) (d/2)/{reference:.6} (docs/physics.md, Intruders), D/D0 = {} d_star",
        file.mass_ratio, file.size_ratio, file.alpha0, d_over_d0
    ));
    IntruderReport {
        mass_ratio: file.mass_ratio,
        size_ratio: file.size_ratio,
        alpha0: file.alpha0,
        fraction: file.fraction,
        d0_reference: reference,
        d0_star,
        d0_star_green_kubo: None,
        temperature_ratio: temperature_ratio_window,
        temperature_ratio_std_error,
        temperature_ratio_maxwellian: gamma,
        d0_star_first_sonine: first,
        converged,
        converged_measured_gas: None,
    }
}
