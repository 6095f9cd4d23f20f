//! The summary per alpha: Haff's law, the homogeneity verdicts, the printed table.

use super::*;

pub(crate) fn summarise(md: &MdScene, alpha: f64, results: &[TrajectoryResult]) -> AlphaSummary {
    let mine: Vec<&TrajectoryResult> = results.iter().filter(|r| r.alpha == alpha).collect();
    let ratios: Vec<f64> = mine.iter().map(|r| r.temperature_over_haff).collect();
    let (mean_ratio, se_ratio) = mean_and_std_error(&ratios);
    let max_opt =
        |f: fn(&TrajectoryResult) -> Option<f64>| mine.iter().filter_map(|r| f(r)).reduce(f64::max);
    let count = mine.len().max(1) as f64;
    let mut outcomes = std::collections::BTreeMap::new();
    for r in &mine {
        *outcomes.entry(r.outcome.clone()).or_insert(0) += 1;
    }
    let mut notes = Vec::new();
    let stderr = if se_ratio.is_finite() {
        Some(se_ratio)
    } else {
        notes.push(format!(
            "stderr_temperature_over_haff is null: {} trajectory, no spread to estimate it from",
            mine.len()
        ));
        None
    };
    let skipped: usize = mine.iter().map(|r| r.non_finite_haff_ratios).sum();
    if skipped > 0 {
        notes.push(format!(
            "max_haff_deviation leaves out {skipped} sample(s) whose T/T_Haff was not finite \
             (see non_finite_haff_ratios per trajectory)"
        ));
    }
    if let Some((name, _)) = outcomes
        .iter()
        .find(|(name, _)| name.as_str() != "completed")
    {
        notes.push(format!(
            "not every trajectory completed (first other outcome: {name}); the means include \
             the stopped ones up to their stop"
        ));
    }
    let cpu_seconds = mine.iter().map(|r| r.cpu_seconds).sum::<Option<f64>>();
    if cpu_seconds.is_none() {
        notes.push(
            "cpu_seconds is null: the thread CPU clock (CLOCK_THREAD_CPUTIME_ID) was not \
             available for every trajectory"
                .to_string(),
        );
    }
    let (left_hcs, hcs_warnings) = assess_hcs(md, alpha, &mine);
    let species = super::species::md_mixture(md).map(|m| {
        notes.push(
            "with [[md.species]] the Haff's law compared with is that of one species with the \
             scene's packing fraction (the cooling rate of a mixture is not in haff's theory \
             yet): T/T_Haff measures the mixture against it, not a mixture's own law"
                .to_string(),
        );
        m.species
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let values: Vec<f64> = mine
                    .iter()
                    .filter_map(|r| r.species_temperature_ratio.as_ref()?.get(k).copied())
                    .collect();
                let (mean, se) = mean_and_std_error(&values);
                let to_gas: Vec<f64> = mine
                    .iter()
                    .filter_map(|r| {
                        let v = r.species_temperature_ratio.as_ref()?;
                        Some(v.get(k)? / v.first()?)
                    })
                    .collect();
                let (mean_gas, se_gas) = mean_and_std_error(&to_gas);
                let gas = &m.species[0];
                let tracer = k > 0 && gas.count as f64 >= 0.95 * md.n_particles as f64;
                SpeciesSummary {
                    name: s.name.clone(),
                    count: s.count,
                    mass: s.mass,
                    diameter: s.diameter,
                    temperature_ratio: (!values.is_empty()).then_some(mean),
                    stderr_temperature_ratio: se.is_finite().then_some(se),
                    temperature_ratio_to_gas: (k > 0 && !to_gas.is_empty()).then_some(mean_gas),
                    stderr_temperature_ratio_to_gas: (k > 0 && se_gas.is_finite())
                        .then_some(se_gas),
                    tracer_theory_temperature_ratio: tracer
                        .then(|| {
                            super::species::tracer_temperature_ratio(
                                md.dim,
                                alpha,
                                m.alpha0.unwrap_or(alpha),
                                s.mass / gas.mass,
                                s.diameter / gas.diameter,
                            )
                        })
                        .flatten(),
                }
            })
            .collect()
    });
    let rough = md.rough.map(|r| {
        let kappa = r.kappa_or_default(md.dim);
        let values: Vec<f64> = mine
            .iter()
            .filter_map(|t| t.rotational_temperature_ratio)
            .collect();
        let (mean, se) = mean_and_std_error(&values);
        // One species only: haff has no theory of rough mixtures.
        let theory = haff_theory::rough::Rough::new(alpha, r.beta, kappa, md.dim)
            .ok()
            .filter(|_| md.species.is_empty());
        RoughMdSummary {
            beta: r.beta,
            kappa,
            temperature_ratio: (!values.is_empty()).then_some(mean),
            stderr_temperature_ratio: se.is_finite().then_some(se),
            temperature_ratio_maxwellian: theory.and_then(|t| t.temperature_ratio(md.dim).ok()),
            cooling_rate_maxwellian: theory.map(|t| t.cooling_rate(md.dim)),
            d_star_first_sonine: theory.map(|t| t.d_star_first_sonine(md.dim)),
        }
    });
    AlphaSummary {
        alpha,
        trajectories: mine.len(),
        // Rough particles: their Maxwellian HCS rate (the Haff law compared with).
        zeta_star_theory: rough
            .as_ref()
            .and_then(|r| r.cooling_rate_maxwellian)
            .unwrap_or_else(|| haff_theory::zeta_star(alpha, md.dim)),
        contact_value: md.dim.contact_value(md.packing_fraction),
        mean_collisions_per_particle: mine.iter().map(|r| r.collisions_per_particle).sum::<f64>()
            / count,
        mean_reduced_time: mine.iter().map(|r| r.reduced_time).sum::<f64>() / count,
        mean_temperature_over_haff: mean_ratio,
        stderr_temperature_over_haff: stderr,
        max_haff_deviation: mine
            .iter()
            .map(|r| r.max_haff_deviation)
            .fold(0.0, f64::max),
        max_density_rms_over_ideal: max_opt(|r| r.max_density_rms_over_ideal),
        max_flow_ratio_over_ideal: max_opt(|r| r.max_flow_ratio_over_ideal),
        outcomes,
        cpu_seconds,
        wall_seconds: mine.iter().map(|r| r.wall_seconds).sum(),
        left_hcs,
        hcs_warnings,
        notes,
        species,
        rough,
    }
}

/// The HCS check of one alpha with the rules of `haff-analyze` (`haff_analysis::hcs`), on the
/// completed trajectories cut to their common number of samples (the grid is the same for
/// all: sample `i` at the same collision count or time). Returns the verdict (None if it could
/// not be made) and its words.
pub(crate) fn assess_hcs(
    md: &MdScene,
    alpha: f64,
    mine: &[&TrajectoryResult],
) -> (Option<bool>, Vec<String>) {
    use haff_analysis::hcs::{assess, HcsMember, HcsSetup, HomogeneitySlices};
    let mut completed: Vec<&TrajectoryResult> = mine
        .iter()
        .copied()
        .filter(|r| r.outcome == "completed")
        .collect();
    let mut preface = Vec::new();
    if completed.is_empty() {
        // Every trajectory stopped: check the samples before the earliest stop (what the
        // gas did on its way to the stop is the most useful thing to know then).
        completed = mine.to_vec();
        preface.push(format!(
            "alpha = {alpha}: no trajectory completed; the HCS check below covers the samples \
             before the earliest stop"
        ));
    }
    let len = completed
        .iter()
        .map(|r| r.series.time.len())
        .min()
        .unwrap_or(0);
    let members: Vec<HcsMember> = completed
        .iter()
        .map(|r| HcsMember {
            source: r.file.as_path(),
            time: &r.series.time[..len],
            ln_temperature: &r.series.ln_temperature[..len],
            tau: &r.series.tau[..len],
            homogeneity: r.series.homogeneity.as_ref().map(|h| HomogeneitySlices {
                density_rms: &h[0][..len],
                density_rms_ideal: &h[1][..len],
                flow_energy_ratio: &h[2][..len],
                flow_energy_ratio_ideal: &h[3][..len],
            }),
        })
        .collect();
    let density = md.dim.number_density(md.packing_fraction, 1.0);
    let mut setup = HcsSetup::new(
        alpha,
        md.dim,
        density,
        md.dim.contact_value(md.packing_fraction),
    );
    if let Some(r) = md.rough.as_ref().filter(|_| md.species.is_empty()) {
        // Rough particles cool at their own (Maxwellian HCS) rate.
        if let Ok(t) =
            haff_theory::rough::Rough::new(alpha, r.beta, r.kappa_or_default(md.dim), md.dim)
        {
            setup.zeta_star = t.cooling_rate(md.dim);
        }
    }
    match assess(&setup, &members) {
        Ok(a) => {
            let tested = a.haff.as_ref().is_ok_and(|h| h.departs.is_some());
            let warnings = a.warnings();
            if let (true, true, false, Some(&end)) =
                (warnings.is_empty(), tested, a.left_hcs(), a.tau.last())
            {
                // Say it when the gas stayed in the HCS too: silence is not a verdict.
                let homogeneity = match &a.homogeneity {
                    Some(_) => "and the density and flow indicators stay below their thresholds",
                    None => {
                        "(no homogeneity observable recorded: `homogeneity = true` adds the \
                             clustering and vortex checks)"
                    }
                };
                preface.push(format!(
                    "alpha = {alpha}: the gas stays in the homogeneous cooling state up to tau = \
                     {end:.4}: T follows Haff's law (no departure over {} blocks, {} \
                     trajectories) {homogeneity}",
                    a.bounds.len(),
                    a.members
                ));
            }
            preface.extend(warnings);
            if !tested {
                // No verdict, but the numbers against the theory curve, so that a gross
                // departure is not passed over in silence.
                let worst = completed
                    .iter()
                    .map(|r| r.max_haff_deviation)
                    .fold(0.0, f64::max);
                preface.push(format!(
                    "alpha = {alpha}: without the departure test, against the theory curve \
                     (E 9 with the Enskog zeta): T/T_Haff ends at {} and deviates by up to {:.2} \
                     % ({} trajectory(ies)); more trajectories give the test",
                    completed
                        .iter()
                        .map(|r| format!("{:.4}", r.temperature_over_haff))
                        .collect::<Vec<_>>()
                        .join(", "),
                    100.0 * worst,
                    completed.len()
                ));
            }
            ((tested || a.left_hcs()).then(|| a.left_hcs()), preface)
        }
        Err(err) => {
            preface.push(format!(
                "alpha = {alpha}: whether the gas stayed in the homogeneous cooling state could \
                 not be checked: {err}"
            ));
            (None, preface)
        }
    }
}

pub(crate) fn print_summary(md: &MdScene, summaries: &[AlphaSummary]) {
    println!(
        "MD, d = {}, N = {}, packing fraction {} (g_e = {:.5}); Haff's law with Enskog zeta = g_e zeta* nu0 (E 9, E 14)",
        u32::from(md.dim),
        md.n_particles,
        md.packing_fraction,
        md.dim.contact_value(md.packing_fraction)
    );
    println!(
        "{:>7} {:>5} {:>9} {:>11} {:>9} {:>20} {:>10} {:>14} {:>13} {:>8}",
        "alpha",
        "traj",
        "zeta*",
        "coll/part",
        "t nu0(0)",
        "T/T_Haff at end",
        "max|dev|",
        "rho_rms/ideal",
        "flow/ideal",
        "cpu s"
    );
    for s in summaries {
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
        // One trajectory has no standard error: print none rather than NaN.
        let error_bar = s
            .stderr_temperature_over_haff
            .map_or("n/a".to_string(), |e| format!("{e:.5}"));
        println!(
            "{:>7.4} {:>5} {:>9.5} {:>11.2} {:>9.1} {:>11.5} +- {:<7} {:>9.2e} {:>14} {:>13} {:>8}",
            s.alpha,
            s.trajectories,
            s.zeta_star_theory,
            s.mean_collisions_per_particle,
            s.mean_reduced_time,
            s.mean_temperature_over_haff,
            error_bar,
            s.max_haff_deviation,
            opt(s.max_density_rms_over_ideal),
            opt(s.max_flow_ratio_over_ideal),
            s.cpu_seconds
                .map_or("n/a".to_string(), |c| format!("{c:.1}"))
        );
        let others: Vec<String> = s
            .outcomes
            .iter()
            .filter(|(name, _)| name.as_str() != "completed")
            .map(|(name, count)| format!("{count} {name}"))
            .collect();
        if !others.is_empty() {
            println!(
                "        not completed: {} of {} trajectories ({})",
                s.outcomes
                    .iter()
                    .filter(|(name, _)| name.as_str() != "completed")
                    .map(|(_, c)| c)
                    .sum::<usize>(),
                s.trajectories,
                others.join(", ")
            );
        }
    }
    println!(
        "(rho_rms/ideal, flow/ideal: largest ratio over the run of the local-density rms and of the flow/thermal kinetic-energy ratio to those of an ideal homogeneous gas with the same cell occupancy; ~1 = homogeneous)"
    );
    for s in summaries {
        for w in &s.hcs_warnings {
            println!("HCS: {w}");
        }
    }
    print_species(summaries);
    print_rough(summaries);
}

/// Rough particles: `T_rot/T_tr` per alpha against the Maxwellian HCS ratio.
fn print_rough(summaries: &[AlphaSummary]) {
    for s in summaries {
        let Some(r) = &s.rough else { continue };
        let measured = match (r.temperature_ratio, r.stderr_temperature_ratio) {
            (Some(t), Some(e)) => format!("{t:.5} +- {e:.5}"),
            (Some(t), None) => format!("{t:.5} +- n/a"),
            _ => "n/a".to_string(),
        };
        let theory = match (r.temperature_ratio_maxwellian, r.cooling_rate_maxwellian) {
            (Some(t), _) => format!("Maxwellian HCS {t:.5}"),
            (None, Some(_)) => "no HCS value: beta = -1".to_string(),
            (None, None) => "no theory of rough mixtures in haff".to_string(),
        };
        let rates = match (r.cooling_rate_maxwellian, r.d_star_first_sonine) {
            (Some(z), Some(d)) => format!(
                "; zeta* (rough, Maxwellian) {z:.5}; first-Sonine D* {d:.5} (haff-analyze measures D*)"
            ),
            _ => String::new(),
        };
        println!(
            "rough alpha {:.4} (beta = {}, kappa = {}): T_rot/T_tr = {measured} over the second \
             half of each trajectory ({theory}){rates}",
            s.alpha, r.beta, r.kappa
        );
    }
}

/// The species table: `T_s / T` per alpha and species (second half of each trajectory).
fn print_species(summaries: &[AlphaSummary]) {
    if summaries.iter().all(|s| s.species.is_none()) {
        return;
    }
    println!(
        "species: T_s/T over the second half of each trajectory, mean +- standard error between trajectories (T: the whole gas)"
    );
    println!(
        "{:>7} {:>16} {:>8} {:>9} {:>9} {:>22} {:>22} {:>12}",
        "alpha", "species", "count", "mass", "diameter", "T_s/T", "T_s/T_gas", "tracer theory"
    );
    let pm = |value: Option<f64>, error: Option<f64>| match (value, error) {
        (Some(r), Some(e)) => format!("{r:.5} +- {e:.5}"),
        (Some(r), None) => format!("{r:.5} +- n/a"),
        _ => "-".to_string(),
    };
    for s in summaries {
        for sp in s.species.iter().flatten() {
            println!(
                "{:>7.4} {:>16} {:>8} {:>9.4} {:>9.4} {:>22} {:>22} {:>12}",
                s.alpha,
                sp.name,
                sp.count,
                sp.mass,
                sp.diameter,
                pm(sp.temperature_ratio, sp.stderr_temperature_ratio),
                pm(
                    sp.temperature_ratio_to_gas,
                    sp.stderr_temperature_ratio_to_gas
                ),
                sp.tracer_theory_temperature_ratio
                    .map_or("-".to_string(), |t| format!("{t:.5}"))
            );
        }
    }
    println!(
        "(T_s/T_gas against the first species; tracer theory: the converged Boltzmann-Lorentz T0/T of one such intruder in the dilute gas's HCS (its Sonine a2, a3), where the first species holds >= 95 % of the particles; T_s includes any flow of the species, so a gas that left the HCS (vortices) raises it for heavy species)"
    );
}
