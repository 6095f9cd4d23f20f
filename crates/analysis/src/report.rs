//! Rendering a [`Report`] as a readable table, as JSON and as CSV.

use std::fmt::Write as _;

use crate::analysis::{GroupReport, Report};

fn opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.prec$}"),
        _ => "-".into(),
    }
}

fn num(x: f64, prec: usize) -> String {
    opt(Some(x), prec)
}

/// A standard error, "n/a" where there is none (one member).
fn err(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.prec$}"),
        _ => "n/a".into(),
    }
}

/// JSON (pretty-printed). Unknown numbers are `null` with a note saying why; a non-finite
/// number (none is expected) is `null` too and listed in `non_finite_fields`.
pub fn to_json(report: &Report) -> serde_json::Result<String> {
    serde_json::to_string_pretty(report).map(|s| s + "\n")
}

/// The columns of the CSV output, one row per group.
pub const CSV_COLUMNS: &[&str] = &[
    "kind",
    "method",
    "dim",
    "alpha",
    "members",
    "d_star",
    "d_star_std_error",
    "d_star_fixed_start_std_error",
    "window_tau_start",
    "window_tau_end",
    "window_t_nu0_start",
    "window_t_nu0_end",
    "plateau_found",
    "d_star_status",
    "d_star_transport_coefficient",
    "d_star_estimator",
    "plateau_chi2_per_dof",
    "plateau_p_value",
    "cut_to_homogeneous",
    "theory_first_sonine",
    "deviation_first_sonine_percent",
    "deviation_first_sonine_std_errors",
    "theory_gaussian_bath",
    "deviation_gaussian_bath_percent",
    "deviation_gaussian_bath_std_errors",
    "theory_elastic_form",
    "deviation_elastic_form_percent",
    "deviation_elastic_form_std_errors",
    "sine_chi2_per_dof",
    "sine_r_squared",
    "zeta_star",
    "zeta_star_std_error",
    "zeta_star_theory",
    "haff_max_deviation",
    "haff_departure_tau",
    "clustering_from_tau",
    "vortices_from_tau",
    "cost_unit",
    "cost_total",
    "cost_exponent",
    "cost_exponent_std_error",
    "target_std_error",
    "target_cost",
    "haff_fitted_members",
    "haff_failed_members",
    "left_hcs",
    "excluded_files",
    "stopped_early",
    "green_kubo_d_star",
    "green_kubo_std_error",
    "green_kubo_difference",
    "green_kubo_difference_std_error",
    "green_kubo_status",
    "windows",
    "last_window_tau_start",
    "last_window_tau_end",
    "last_window_value",
    "last_window_std_error",
    "d_inf",
    "d_inf_std_error",
    "tail_amplitude",
    "tail_amplitude_std_error",
    "extrapolation",
    "growth_per_efold",
    "growth_per_efold_std_error",
    "yeh_hummer_shift",
    "yeh_hummer_corrected",
    "notes",
];

fn csv_field(s: String) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

fn csv_num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x}"),
        _ => String::new(),
    }
}

/// CSV: a header and one row per group. An empty cell is a quantity that does not apply or
/// is not known (e.g. a standard error with one member); the last column, `notes`, says why
/// (the group's notes and HCS warnings, joined by " | ").
pub fn to_csv(report: &Report) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for g in &report.groups {
        let d = g.d_star.as_ref();
        let th = |form: &str| g.theory.iter().find(|t| t.form == form);
        // The test of the value's own procedure: for MD the windows' chosen candidate (the
        // block rule is shown there for comparison only), else the block rule's.
        let plateau = if d.is_some_and(|d| d.estimator == "windows") {
            None
        } else {
            g.slope
                .as_ref()
                .map(|s| &s.plateau)
                .or(g.sine.as_ref().map(|s| &s.plateau))
        };
        let chosen = g
            .windows
            .as_ref()
            .filter(|_| plateau.is_none())
            .and_then(|w| {
                w.first_window
                    .and_then(|k| w.candidates.iter().find(|c| c.first_window == k))
            });
        let mut row: Vec<String> = vec![
            g.kind.name().into(),
            g.method.into(),
            g.dim.to_string(),
            format!("{}", g.alpha),
            g.members.to_string(),
            csv_num(d.map(|d| d.value)),
            csv_num(d.map(|d| d.std_error)),
            csv_num(match d.map(|d| d.estimator) {
                Some("windows") => g.windows.as_ref().and_then(|w| w.fixed_start_std_error),
                Some("block_plateau") => g.slope.as_ref().map(|s| s.fixed_start_std_error),
                Some("sine") => g.sine.as_ref().map(|s| s.d_star_fixed_window_std_error),
                _ => None,
            }),
            csv_num(d.map(|d| d.window.tau_start)),
            csv_num(d.map(|d| d.window.tau_end)),
            csv_num(d.map(|d| d.window.t_nu0_start)),
            csv_num(d.map(|d| d.window.t_nu0_end)),
            d.map_or(String::new(), |d| d.plateau_found.to_string()),
            d.map_or(String::new(), |d| d.status.to_string()),
            d.map_or(String::new(), |d| d.transport_coefficient.to_string()),
            d.map_or(String::new(), |d| d.estimator.to_string()),
            csv_num(
                plateau
                    .map(|p| p.chi2 / p.dof as f64)
                    .or(chosen.map(|c| c.constant_chi2 / (c.windows - 1) as f64)),
            ),
            csv_num(
                plateau
                    .map(|p| p.p_value)
                    .or(chosen.map(|c| c.constant_p_value)),
            ),
            d.map_or(String::new(), |d| d.cut_to_homogeneous.to_string()),
        ];
        for form in ["first_sonine", "gaussian_bath", "elastic_form"] {
            let t = th(form);
            row.push(csv_num(t.map(|t| t.value)));
            row.push(csv_num(t.map(|t| t.deviation_percent)));
            row.push(csv_num(t.and_then(|t| t.deviation_std_errors)));
        }
        row.push(csv_num(g.sine.as_ref().map(|s| s.chi2_per_dof)));
        row.push(csv_num(g.sine.as_ref().map(|s| s.r_squared)));
        let h = g.haff.as_ref();
        row.push(csv_num(h.map(|h| h.zeta_star)));
        row.push(csv_num(h.and_then(|h| h.zeta_star_std_error)));
        row.push(csv_num(h.map(|h| h.zeta_star_theory)));
        row.push(csv_num(h.map(|h| h.max_deviation_from_theory)));
        row.push(csv_num(h.and_then(|h| h.departure_tau)));
        let hom = g.homogeneity.as_ref();
        row.push(csv_num(hom.and_then(|h| h.density.onset_tau)));
        row.push(csv_num(hom.and_then(|h| h.flow.onset_tau)));
        let c = g.cost.as_ref();
        row.push(c.map_or(String::new(), |c| c.unit.into()));
        row.push(csv_num(c.map(|c| c.total)));
        row.push(csv_num(c.and_then(|c| c.law).map(|l| l.exponent)));
        row.push(csv_num(c.and_then(|c| c.law).map(|l| l.exponent_std_error)));
        row.push(csv_num(c.and_then(|c| c.target).map(|t| t.std_error)));
        row.push(csv_num(c.and_then(|c| c.target).map(|t| t.cost)));
        row.push(h.map_or(String::new(), |h| h.fitted_members.to_string()));
        row.push(h.map_or(String::new(), |h| h.failed_members.len().to_string()));
        row.push(
            g.hcs
                .as_ref()
                .map_or(String::new(), |v| v.left_hcs.to_string()),
        );
        row.push(g.excluded.len().to_string());
        row.push(
            g.stopped
                .as_ref()
                .map_or(String::new(), |s| s.outcome.clone()),
        );
        let gk = g.green_kubo.as_ref();
        row.push(csv_num(gk.map(|k| k.d_star)));
        row.push(csv_num(gk.and_then(|k| k.std_error)));
        row.push(csv_num(gk.and_then(|k| k.difference)));
        row.push(csv_num(gk.and_then(|k| k.difference_std_error)));
        row.push(
            gk.and_then(|k| k.windows.as_ref())
                .map_or(String::new(), |w| w.status.name().to_string()),
        );
        let w = g.windows.as_ref();
        let last = w.and_then(|w| w.windows.last());
        let trend = w.and_then(|w| w.trend.as_ref());
        row.push(w.map_or(String::new(), |w| w.windows.len().to_string()));
        row.push(csv_num(last.map(|l| l.tau_start)));
        row.push(csv_num(last.map(|l| l.tau_end)));
        row.push(csv_num(last.map(|l| l.value)));
        row.push(csv_num(last.and_then(|l| l.std_error)));
        for e in [trend.and_then(|t| t.d_inf), trend.and_then(|t| t.amplitude)] {
            row.push(csv_num(e.map(|e| e.value)));
            row.push(csv_num(e.map(|e| e.std_error)));
        }
        row.push(csv_num(
            trend.and_then(|t| t.extrapolation).map(|e| e.value),
        ));
        let growth = trend.and_then(|t| t.growth_per_efold);
        row.push(csv_num(growth.map(|e| e.value)));
        row.push(csv_num(growth.map(|e| e.std_error)));
        let fs = g.finite_size.as_ref();
        row.push(csv_num(fs.map(|f| f.shift)));
        row.push(csv_num(fs.and_then(|f| f.corrected)));
        let mut notes: Vec<&str> = g.notes.iter().map(String::as_str).collect();
        if let Some(v) = &g.hcs {
            notes.extend(v.warnings.iter().map(String::as_str));
        }
        row.push(notes.join(" | "));
        let row: Vec<String> = row.into_iter().map(csv_field).collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// The two estimators of D* side by side: the group's own (MSD slope, or sine) and the
/// Green–Kubo integral of the VACF (docs/physics.md, Green–Kubo form of (E 38)), and their
/// difference.
fn green_kubo_table(g: &GroupReport, out: &mut String) {
    let Some(k) = &g.green_kubo else {
        return;
    };
    let own = match g.method {
        "dsmc_sine" => "sine decay",
        "md_reduced_slope" => "MSD slope S(t)",
        _ => "MSD slope",
    };
    let _ = writeln!(
        out,
        "  D* by two estimators ({} units: {}):",
        k.units, k.unit
    );
    let _ = writeln!(out, "  {:<16} {:>9} {:>10}", "estimator", "D*", "std err");
    if let Some(d) = &g.d_star {
        let _ = writeln!(
            out,
            "  {:<16} {:>9} {:>10}",
            own,
            num(d.value, 5),
            err(Some(d.std_error), 5)
        );
    }
    let _ = writeln!(
        out,
        "  {:<16} {:>9} {:>10}  (window tau {}, {} lags; quadrature error {:.1e}, truncation {})",
        "Green-Kubo VACF",
        num(k.d_star, 5),
        err(k.std_error, 5),
        num(k.window_tau, 3),
        k.lags,
        k.discretisation,
        k.truncation
            .map_or("n/a".to_string(), |t| format!("{t:.1e}"))
    );
    if let Some(w) = &k.windows {
        let _ = writeln!(
            out,
            "  Green-Kubo verdict: {}{} ({})",
            w.status.name(),
            match (w.value, w.std_error) {
                (Some(v), Some(e)) => format!(", window value {} +- {}", num(v, 5), num(e, 5)),
                _ => String::new(),
            },
            w.reason
        );
        windows_table(w, "Green-Kubo running integral", out);
    }
    if let Some(diff) = k.difference {
        let _ = writeln!(
            out,
            "  {:<16} {:>+9.5} {:>10}  ({}{})",
            "GK - own",
            diff,
            err(k.difference_std_error, 5),
            k.difference_method.unwrap_or("-"),
            k.difference_z
                .map_or(String::new(), |z| format!(", {} se", num(z, 2)))
        );
    }
}

/// The windows of D(t) of one estimator and the trend law fitted over them.
fn windows_table(w: &crate::windows::Convergence, what: &str, out: &mut String) {
    if w.windows.is_empty() {
        let _ = writeln!(out, "  windows of D(t) ({what}): none ({})", w.reason);
        return;
    }
    let _ = writeln!(
        out,
        "  windows of D(t) ({what}, doubling in tau; * = in the value): {}",
        w.windows
            .iter()
            .map(|x| format!(
                "[{}, {}] {} +- {}{}",
                num(x.tau_start, 1),
                num(x.tau_end, 1),
                num(x.value, 4),
                err(x.std_error, 4),
                if x.in_estimate { "*" } else { "" }
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(t) = &w.trend {
        let fit = match (t.chi2, t.p_value) {
            (Some(c), Some(p)) => {
                format!("; chi2/dof = {}/{} (p = {})", num(c, 2), t.dof, num(p, 3))
            }
            _ => String::new(),
        };
        if let (Some(di), Some(a), Some(x)) = (t.d_inf, t.amplitude, t.extrapolation) {
            let _ = writeln!(
                out,
                "  {} from window {} ({} windows): D_inf = {} +- {}, A = {} +- {}, D_inf - last window = {} +- {}{fit}",
                t.law,
                t.first_window,
                t.windows,
                num(di.value, 5),
                num(di.std_error, 5),
                num(a.value, 4),
                num(a.std_error, 4),
                num(x.value, 5),
                num(x.std_error, 5)
            );
        }
        if let Some(b) = t.growth_per_efold {
            let _ = writeln!(
                out,
                "  {} over {} windows: growth per e-fold of time B = {} +- {}{fit}",
                t.law,
                t.windows,
                num(b.value, 5),
                num(b.std_error, 5)
            );
        }
    }
}

fn group_table(g: &GroupReport, out: &mut String) {
    let _ = writeln!(
        out,
        "== alpha = {} ({}, d = {}, {} {}, {} samples, N = {}) ==",
        g.alpha,
        g.method,
        g.dim,
        g.members,
        if g.members == 1 {
            g.member_kind
                .trim_end_matches('s')
                .replace("trajectorie", "trajectory")
        } else {
            g.member_kind.to_string()
        },
        g.samples,
        g.n_particles
    );
    match &g.d_star {
        Some(d) => {
            let error_kind = if g.members >= 3 {
                format!("jackknife over {} of the whole procedure", g.member_kind)
            } else {
                format!("standard error between {}, the choice held", g.member_kind)
            };
            let head = if d.transport_coefficient {
                format!(
                    "D* = {} +- {} ({}, {error_kind})",
                    num(d.value, 5),
                    err(Some(d.std_error), 5),
                    d.status
                )
            } else {
                format!(
                    "NOT A TRANSPORT COEFFICIENT ({}): value {} +- {} ({error_kind})",
                    d.status,
                    num(d.value, 5),
                    err(Some(d.std_error), 5)
                )
            };
            let _ = writeln!(
                out,
                "{head}; window tau {} .. {} (t nu0(0) {} .. {}){}",
                num(d.window.tau_start, 3),
                num(d.window.tau_end, 3),
                num(d.window.t_nu0_start, 2),
                num(d.window.t_nu0_end, 2),
                if d.cut_to_homogeneous {
                    " [range cut where the gas leaves the HCS]"
                } else {
                    ""
                },
            );
            let _ = writeln!(out, "  verdict: {}", d.reason);
            if let Some(w) = &g.windows {
                windows_table(w, "MSD", out);
            }
            if let Some(p) = g
                .slope
                .as_ref()
                .map(|s| &s.plateau)
                .or(g.sine.as_ref().map(|s| &s.plateau))
            {
                let _ = writeln!(
                    out,
                    "  block plateau rule{}: from block {} of {}; chi2/dof = {}/{} (p = {}), start test p = {}",
                    if d.estimator == "windows" { " (for comparison; D* is from the windows)" } else { "" },
                    p.first_block,
                    p.end_block,
                    num(p.chi2, 2),
                    p.dof,
                    num(p.p_value, 3),
                    num(p.start_p_value, 3)
                );
            }
            if let Some(f) = &g.finite_size {
                let _ = writeln!(
                    out,
                    "  finite size (Yeh-Hummer): {}{}",
                    match (f.corrected, f.corrected_std_error) {
                        (Some(v), Some(e)) => format!("D*_inf = {} +- {}; ", num(v, 5), num(e, 5)),
                        _ => String::new(),
                    },
                    f.note
                );
                let _ = writeln!(
                    out,
                    "    slowest shear mode of the box: 1/(nu k_min^2) = tau {} (the hydrodynamic tail is cut off after a few)",
                    num(f.shear_mode_tau, 3)
                );
            }
            if let Some(i) = &g.intruder {
                intruder_table(i, out);
            } else {
                let _ = writeln!(
                    out,
                    "  {:<14} {:>9} {:>10} {:>12}",
                    "theory", "D*", "dev %", "dev / se"
                );
            }
            for t in &g.theory {
                let mark = if t.form == g.primary_theory { " *" } else { "" };
                let _ = writeln!(
                    out,
                    "  {:<14} {:>9} {:>+10.2} {:>12}{mark}",
                    t.form,
                    num(t.value, 5),
                    t.deviation_percent,
                    opt(t.deviation_std_errors.map(|v| (v * 10.0).round() / 10.0), 1)
                );
            }
        }
        None => {
            let _ = writeln!(out, "D* not measured");
        }
    }
    rough_lines(g, out);
    green_kubo_table(g, out);
    if let Some(w) = &g.writer_d_star {
        let _ = writeln!(
            out,
            "  (the DSMC run's own fit, fixed window: {} +- {})",
            num(w.value, 5),
            num(w.std_error, 5)
        );
    }
    if let Some(gas) = &g.gas {
        let _ = writeln!(
            out,
            "  gas (bath = hcs), tau >= {}: a2 = {} +- {} (van Noije-Ernst {}), a3 = {} +- {}, \
             zeta* = {} +- {} (first Sonine {})",
            num(gas.from_tau, 3),
            num(gas.a2.value, 5),
            num(gas.a2.std_error, 5),
            num(gas.a2_van_noije_ernst, 5),
            num(gas.a3.value, 5),
            num(gas.a3.std_error, 5),
            num(gas.cooling_rate.value, 5),
            num(gas.cooling_rate.std_error, 5),
            num(gas.cooling_rate_first_sonine, 5)
        );
        if let Some(t) = &gas.theory_measured_bath {
            let _ = writeln!(
                out,
                "  converged Boltzmann-Lorentz D* of this measured bath (Sonine a2, a3; measured zeta*; K = 1..{}): {} (last step {}, spread over the last four K {}), measured - theory = {} se",
                t.terms,
                num(t.d_star, 5),
                num(t.last_step, 6),
                num(t.spread_last_terms, 6),
                t.deviation_std_errors.map_or("n/a".to_string(), |z| num(z, 2))
            );
        }
    }
    if let Some(s) = &g.sine {
        let _ = writeln!(
            out,
            "  sine fit: s_D = {} +- {} per unit tau, k = {}, chi2/dof = {} ({} dof), R^2 = {}, formal D* error {}",
            num(s.decay_rate, 6),
            num(s.decay_rate_std_error, 6),
            num(s.k, 5),
            num(s.chi2_per_dof, 3),
            s.dof,
            num(s.r_squared, 5),
            num(s.d_star_fit_error, 5)
        );
    }
    if let Some(h) = &g.haff {
        let _ = writeln!(
            out,
            "Haff: zeta* = {} +- {} (theory {}, {}% = {} se; {} of {} trajectories fitted); max |T/T_theory - 1| = {} at t nu0(0) = {}; {}",
            num(h.zeta_star, 5),
            err(h.zeta_star_std_error, 5),
            num(h.zeta_star_theory, 5),
            err(h.deviation_percent, 2),
            err(h.deviation_std_errors, 1),
            h.fitted_members,
            h.members,
            num(h.max_deviation_from_theory, 4),
            num(h.max_deviation_t_nu0, 1),
            match (h.departs, h.departure_tau) {
                (Some(true), Some(t)) => format!("DEPARTS from Haff's law from tau = {t:.3}"),
                (None, _) => "departure not tested".into(),
                _ => format!("no departure (running fit, {} se)", h.departure_sigmas),
            }
        );
    }
    if let Some(h) = &g.homogeneity {
        let _ = writeln!(
            out,
            "Homogeneity: max density rms / ideal = {} (threshold {}), max flow / ideal = {} (threshold {}); {}",
            num(h.density.max_value, 3),
            h.rule.density_threshold,
            num(h.flow.max_value, 3),
            h.rule.flow_threshold,
            match h.homogeneous_until_tau {
                Some(t) => format!(
                    "{}{}{} flagged from tau = {t:.3}",
                    if h.clustering { "clustering" } else { "" },
                    if h.clustering && h.vortices { " and " } else { "" },
                    if h.vortices { "vortices" } else { "" }
                ),
                None => "homogeneous throughout".into(),
            }
        );
    }
    if let Some(c) = &g.cost {
        let _ = writeln!(
            out,
            "Cost: {} {} in all ({} per {})",
            num(c.total, 3),
            c.unit,
            num(c.per_member, 3),
            if g.member_kind == "trajectories" {
                "trajectory"
            } else {
                "replica"
            }
        );
        let _ = writeln!(
            out,
            "  {:<8} {:>7} {:>6} {:>10} {:>12} {:>9} {:>10}",
            "subset", "members", "groups", "tau end", "cost", "D*", "std err"
        );
        for p in &c.points {
            let _ = writeln!(
                out,
                "  {:<8} {:>7} {:>6} {:>10} {:>12} {:>9} {:>10}",
                format!("{:?}", p.subset).to_lowercase(),
                p.members,
                p.groups,
                num(p.window_end_tau, 2),
                format!("{:.4e}", p.cost),
                num(p.d_star, 5),
                num(p.std_error, 5)
            );
        }
        if let Some(l) = &c.law {
            let _ = writeln!(
                out,
                "  law se = A cost^p: fitted p = {} +- {} ({} se from -1/2); A = {:.4e}; p = -1/2 against the points: chi2/dof = {}/{} (p = {}) -> {}",
                num(l.exponent, 3),
                num(l.exponent_std_error, 3),
                num(l.exponent_deviation_std_errors, 1),
                l.prefactor,
                num(l.chi2, 2),
                l.dof,
                num(l.p_value, 3),
                if l.consistent { "consistent" } else { "NOT consistent" }
            );
        }
        if let Some(e) = c.window_exponent {
            let _ = writeln!(out, "  (window subsets: free exponent {})", num(e, 3));
        }
        if let Some(t) = &c.target {
            let _ = writeln!(
                out,
                "  target standard error {}: predicted cost {:.4e} {} (= {} {})",
                num(t.std_error, 5),
                t.cost,
                c.unit,
                num(t.members, 1),
                g.member_kind
            );
        }
    }
    if let Some(v) = &g.hcs {
        for w in &v.warnings {
            let _ = writeln!(out, "  HCS WARNING: {w}");
        }
    }
    for f in &g.excluded {
        let _ = writeln!(
            out,
            "  excluded (stopped early: {}{}): {}",
            f.outcome,
            f.message
                .as_ref()
                .map_or(String::new(), |m| format!(": {m}")),
            f.file
        );
    }
    if let Some(f) = &g.stopped {
        let _ = writeln!(
            out,
            "  STOPPED EARLY ({}{}), analysed up to the stop: {}",
            f.outcome,
            f.message
                .as_ref()
                .map_or(String::new(), |m| format!(": {m}")),
            f.file
        );
    }
    for w in &g.notes {
        let _ = writeln!(out, "  note: {w}");
    }
    out.push('\n');
}

/// The readable table.
pub fn to_table(report: &Report) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} — {} runs, d = {}; plateau rule: {} blocks equal in tau, earliest start with chi2 p >= {} (at least {} blocks)",
        report.generator,
        report.kind.name().to_uppercase(),
        report.dim,
        report.settings.blocks,
        report.settings.plateau.significance,
        report.settings.plateau.min_blocks
    );
    let rough = report.groups.iter().any(|g| g.rough.is_some());
    let _ = writeln!(
        out,
        "D* = D/D0 (E 32){}; theory: {}; * = the form this method should reproduce\n",
        if report.kind == crate::input::Kind::Md {
            ", MD reduced by D0_E = D0/g_e (E 46)"
        } else {
            ""
        },
        if rough {
            "rough particles: first Sonine with the Maxwellian HCS (docs/kinetic_theory.md §9.4), D0 at T_tr"
        } else {
            "(E 31) first Sonine, Gaussian bath 4/(1+alpha)^2, elastic form 2/(1+alpha) (E 34)"
        }
    );
    for g in &report.groups {
        group_table(g, &mut out);
    }
    if !report.non_finite_fields.is_empty() {
        let _ = writeln!(
            out,
            "note: {} number(s) are not finite (shown as \"-\"): {}",
            report.non_finite_fields.len(),
            report.non_finite_fields.join(", ")
        );
    }
    out
}

/// The rough particles' lines of a group (docs/kinetic_theory.md §9).
fn rough_lines(g: &crate::analysis::GroupReport, out: &mut String) {
    let Some(r) = &g.rough else {
        return;
    };
    let theory = match r.temperature_ratio_maxwellian {
        Some(t) => format!(
            "Maxwellian HCS {}, dev {:+.2} %{}",
            num(t, 5),
            100.0 * (r.temperature_ratio / t - 1.0),
            r.temperature_ratio_std_error
                .map_or(String::new(), |e| format!(
                    " = {:+.1} se",
                    (r.temperature_ratio - t) / e
                ))
        ),
        None => "no HCS value: beta = -1".to_string(),
    };
    let _ = writeln!(
        out,
        "  rough beta = {}, kappa = {}: T_rot/T_tr = {} +- {} over tau [{}, {}] ({theory}); \
         zeta* (Maxwellian) {}",
        r.beta,
        r.kappa,
        num(r.temperature_ratio, 5),
        opt(r.temperature_ratio_std_error, 5),
        num(r.window_tau.0, 3),
        num(r.window_tau.1, 3),
        num(r.cooling_rate_maxwellian, 5)
    );
}

/// The intruder's lines of a group (docs/kinetic_theory.md §8).
fn intruder_table(i: &crate::analysis::IntruderReport, out: &mut String) {
    let _ = writeln!(
        out,
        "  intruder m0/m = {}, sigma0/sigma = {}, alpha0 = {} (D* above: its D reduced by the gas's D0, or D0_E in MD)",
        i.mass_ratio, i.size_ratio, i.alpha0
    );
    match &i.d0_star {
        Some(d) => {
            let _ = writeln!(
                out,
                "  D0* = D0/D0_ref = {} +- {}; T0/T over the window = {}{}",
                num(d.value, 5),
                num(d.std_error, 5),
                opt(i.temperature_ratio, 5),
                i.temperature_ratio_std_error
                    .map_or(String::new(), |e| format!(" +- {}", num(e, 5)))
            );
        }
        None => {
            let _ = writeln!(out, "  D0* not measured");
        }
    }
    if let Some(g) = &i.d0_star_green_kubo {
        let _ = writeln!(
            out,
            "  D0* from Green-Kubo = {} +- {}",
            num(g.value, 5),
            num(g.std_error, 5)
        );
    }
    if let Some(x) = i.fraction {
        let _ = writeln!(
            out,
            "  binary mixture, intruder fraction {x}: T0/T over the gas species' T; no D0 theory"
        );
    }
    let _ = writeln!(
        out,
        "  theory: Maxwellian T0/T {}, first Sonine D0* {}",
        num(i.temperature_ratio_maxwellian, 5),
        opt(i.d0_star_first_sonine, 5)
    );
    for c in i.converged.iter().chain(&i.converged_measured_gas) {
        let _ = writeln!(
            out,
            "  converged ({}, K = {}): T0/T {}, D0* {} (spread {:.1e}); D0* - theory = {} se",
            c.gas,
            c.terms,
            num(c.temperature_ratio, 5),
            num(c.d0_star, 5),
            c.spread_last_terms,
            opt(c.deviation_std_errors.map(|v| (v * 10.0).round() / 10.0), 1)
        );
    }
}
