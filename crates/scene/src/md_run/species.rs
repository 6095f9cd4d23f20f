//! `[[md.species]]` in an MD scene: the engine's mixture, the per-species observables and the
//! temperature ratios of the summary.

use super::*;
use haff_md::params::{Mixture, Species};

/// The engine's mixture for a scene's `[[md.species]]` (`None` for one species); counts from
/// `count` or `round(fraction N)` (validation checked that they add up to `n_particles`).
pub(crate) fn md_mixture(md: &MdScene) -> Option<Mixture> {
    if md.species.is_empty() {
        return None;
    }
    let counts = md.species_counts();
    Some(Mixture {
        species: md
            .species
            .iter()
            .zip(counts)
            .map(|(s, count)| Species {
                name: s.name.clone(),
                count,
                mass: s.mass,
                diameter: s.diameter,
            })
            .collect(),
        alpha0: md.alpha0,
    })
}

/// The species blocks of the ids: `[start, end)` per species, in table order.
pub(crate) fn species_ranges(mixture: &Mixture) -> Vec<(usize, usize)> {
    let mut start = 0;
    mixture
        .species
        .iter()
        .map(|s| {
            let r = (start, start + s.count);
            start += s.count;
            r
        })
        .collect()
}

/// The mean-square displacement of each species' particles (`positions` and `start`
/// unwrapped, all `N` of them), sigma^2.
pub(crate) fn species_msd<V: Vector>(
    positions: &[V],
    start: &[V],
    ranges: &[(usize, usize)],
) -> Vec<f64> {
    ranges
        .iter()
        .map(|&(a, b)| {
            let sum: f64 = positions[a..b]
                .iter()
                .zip(&start[a..b])
                .map(|(p, q)| (*p - *q).length_squared())
                .sum();
            sum / (b - a) as f64
        })
        .collect()
}

/// Per species, the mean of `T_s / T` over the second half of a trajectory's samples (the
/// first half lets a cooling mixture reach its ratio); `None` without the observable.
pub(crate) fn temperature_ratios(
    specs: &[ObservableSpec],
    recorded: &Recorded,
    species: usize,
) -> Option<Vec<f64>> {
    let index = |name: &str| specs.iter().position(|s| s.name == name);
    let ts = &recorded.values[index("species_temperature")?];
    let t = &recorded.values[index("temperature")?];
    let samples = t.len();
    if samples == 0 || ts.len() != samples * species {
        return None;
    }
    let from = samples / 2;
    let mut out = vec![0.0; species];
    let mut used = 0usize;
    for k in from..samples {
        if t[k] > 0.0 && t[k].is_finite() {
            for (s, o) in out.iter_mut().enumerate() {
                *o += ts[k * species + s] / t[k];
            }
            used += 1;
        }
    }
    if used == 0 {
        return None;
    }
    Some(out.into_iter().map(|x| x / used as f64).collect())
}

/// Per particle (ids in order): species index, mass (m) and diameter (sigma).
pub(crate) fn particle_constants(mixture: &Mixture) -> (Vec<i32>, Vec<f64>, Vec<f64>) {
    let mut out = (Vec::new(), Vec::new(), Vec::new());
    for (k, s) in mixture.species.iter().enumerate() {
        for _ in 0..s.count {
            out.0.push(k as i32);
            out.1.push(s.mass);
            out.2.push(s.diameter);
        }
    }
    out
}

/// The species table in `/parameters`: `species_names` (comma-separated, in index order),
/// `species_count`, and per species `species_<k>_count`, `_mass` (m), `_diameter` (sigma);
/// `alpha0`, the restitution of unlike pairs (the like pairs' `alpha` when not given).
pub(crate) fn write_parameters(writer: &H5mdWriter, mixture: &Mixture, md: &MdScene) -> Result<()> {
    let names: Vec<&str> = mixture.species.iter().map(|s| s.name.as_str()).collect();
    writer.set_parameter_str("species_names", &names.join(","))?;
    writer.set_parameter_i64("species_count", mixture.species.len() as i64)?;
    for (k, s) in mixture.species.iter().enumerate() {
        writer.set_parameter_i64(&format!("species_{k}_count"), s.count as i64)?;
        writer.set_parameter_f64(&format!("species_{k}_mass"), s.mass)?;
        writer.set_parameter_f64(&format!("species_{k}_diameter"), s.diameter)?;
    }
    if let Some(a0) = md.alpha0 {
        writer.set_parameter_f64("alpha0", a0)?;
    }
    Ok(())
}

/// Sonine terms of the summary's tracer theory (the spread of `T0/T` between 6 and more terms
/// is below 1e-4 over the grid of `scripts/intruder_study.py`; `haff theory --intruder
/// --converged --terms K` shows it for any case).
const TRACER_THEORY_TERMS: usize = 6;

/// `T0/T` of one intruder (mass and size ratios to the gas, `alpha0`) in the dilute gas's HCS
/// at `alpha`: the converged Boltzmann-Lorentz solution with the gas's Sonine HCS
/// (`haff_theory::intruder::converged`, `GasModel::SonineHcs`, docs/kinetic_theory.md §8.10,
/// as for the DSMC gas engine's tracers); `None` outside the
/// theory's ranges or if it does not converge.
pub(crate) fn tracer_temperature_ratio(
    dim: Dim,
    alpha: f64,
    alpha0: f64,
    mass_ratio: f64,
    size_ratio: f64,
) -> Option<f64> {
    use haff_theory::intruder::{converged, GasModel, Intruder};
    let intruder = Intruder::new(mass_ratio, size_ratio, alpha, alpha0).ok()?;
    converged(
        &intruder,
        dim,
        GasModel::SonineHcs,
        TRACER_THEORY_TERMS,
        TRACER_THEORY_TERMS,
        None,
    )
    .ok()
    .map(|c| c.temperature_ratio)
}
