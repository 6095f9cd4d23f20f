//! Reading an MD trajectory file.

use super::*;

pub(crate) fn read_md(reader: &H5mdReader, species: Option<&str>) -> Result<MdTrajectory> {
    let path = reader.path().to_path_buf();
    // A mixture's `msd` mixes species of different masses and sizes, and D0_E is that of one
    // species: no D* of it is a transport coefficient. One species is analysed at a time.
    let names: Option<Vec<String>> = if reader
        .parameter_names()?
        .iter()
        .any(|p| p == "species_names")
    {
        Some(
            reader
                .parameter_str("species_names")?
                .split(',')
                .map(str::to_string)
                .collect(),
        )
    } else {
        None
    };
    let chosen = match (&names, species) {
        (None, None) => None,
        (Some(names), None) => {
            return Err(data_err(
                &path,
                "parameter /parameters/species_names",
                format!(
                    "an MD mixture ([[md.species]]: {}); its MSD mixes the species: analyse one \
                     with --species NAME",
                    names.join(", ")
                ),
            ))
        }
        (None, Some(s)) => {
            return Err(data_err(
                &path,
                "parameter /parameters/species_names",
                format!("--species {s}: the file holds one species (no [[md.species]])"),
            ))
        }
        (Some(names), Some(s)) => match names.iter().position(|n| n == s) {
            Some(k) => Some((k, names.len())),
            None => {
                return Err(data_err(
                    &path,
                    "parameter /parameters/species_names",
                    format!(
                        "--species {s}: not a species of the file ({})",
                        names.join(", ")
                    ),
                ))
            }
        },
    };
    let temperature = scalar(reader, "temperature")?;
    let (msd, intruder) = match chosen {
        None => (scalar(reader, "msd")?, None),
        Some((k, count)) => species_series(reader, k, count)?,
    };
    let mut n = common_samples(&path, "msd", &msd, &temperature)?;
    let optional = |name: &str, n: &mut usize| -> Result<Option<TimeSeries>> {
        match reader.observable(name) {
            Ok(_) => {
                let s = scalar(reader, name)?;
                *n = (*n).min(common_samples(&path, name, &s, &temperature)?);
                Ok(Some(s))
            }
            Err(H5mdError::NotFound { .. }) => Ok(None),
            Err(e) => Err(e.into()),
        }
    };
    let tau = optional("tau", &mut n)?;
    let ln_temperature = optional("ln_temperature", &mut n)?;
    let names = reader.observable_names()?;
    let homogeneity = if names.iter().any(|n| n == "homogeneity/density_rms") {
        let mut parts = Vec::new();
        for name in [
            "homogeneity/density_rms",
            "homogeneity/density_rms_ideal",
            "homogeneity/flow_energy_ratio",
            "homogeneity/flow_energy_ratio_ideal",
        ] {
            let s = scalar(reader, name)?;
            n = n.min(common_samples(&path, name, &s, &temperature)?);
            parts.push(s.value);
        }
        Some(parts)
    } else {
        None
    };
    // A run that stopped (an inelastic collapse: many collisions at one time) may end with
    // samples at the same time; it is left out of every estimate (crate::analysis), so its
    // series are read up to the last strictly increasing sample, with a note, instead of
    // failing the whole group.
    let outcome = outcome_of(reader)?;
    let mut notes = Vec::new();
    if outcome.is_stop() {
        let mono = |v: &[f64]| {
            v.windows(2)
                .position(|w| w[1] <= w[0])
                .map_or(v.len(), |i| i + 1)
        };
        let mut keep = mono(&temperature.time[..n]);
        if let Some(t) = &tau {
            keep = keep.min(mono(&t.value[..n]));
        }
        if keep < n {
            notes.push(format!(
                "{}: the run stopped ({}) and its samples from {keep} on do not advance in time \
                 (or tau); read up to sample {} (the file is left out of the estimates)",
                path.file_name().map_or_else(
                    || path.display().to_string(),
                    |f| f.to_string_lossy().into()
                ),
                outcome.name(),
                keep - 1
            ));
            n = keep;
        }
    }
    if n < 3 {
        return Err(data_err(
            &path,
            "dataset /observables/msd/value",
            format!("{n} sample(s); at least 3 are needed"),
        ));
    }
    let temp = &temperature.value[..n];
    let (ln_t, temperature_source) = match &ln_temperature {
        Some(l) => {
            let l = &l.value[..n];
            if let Some(i) = temp.iter().position(|&t| t < 0.0) {
                return Err(data_err(
                    &path,
                    "dataset /observables/temperature/value",
                    format!("negative temperature {} at sample {i}", temp[i]),
                ));
            }
            // Where T is a normal f64 its log must be ln T; where it is 0 or subnormal, ln T
            // must lie below the normal range.
            let ln_min = f64::MIN_POSITIVE.ln();
            let bad = (0..n).find(|&i| {
                if temp[i] >= f64::MIN_POSITIVE {
                    (temp[i].ln() - l[i]).abs() > LN_TEMPERATURE_TOLERANCE
                } else {
                    l[i] > ln_min + LN_TEMPERATURE_TOLERANCE
                }
            });
            if let Some(i) = bad {
                return Err(data_err(
                    &path,
                    "dataset /observables/ln_temperature/value",
                    format!(
                        "sample {i}: ln T = {} but observables/temperature holds {} \
                         (ln = {}); the two disagree by more than {LN_TEMPERATURE_TOLERANCE}",
                        l[i],
                        temp[i],
                        temp[i].ln()
                    ),
                ));
            }
            (l.to_vec(), "ln_temperature")
        }
        None => {
            if let Some(i) = temp.iter().position(|&t| t <= 0.0) {
                return Err(data_err(
                    &path,
                    "dataset /observables/temperature/value",
                    format!(
                        "non-positive temperature {} at sample {i} (below the f64 range?), and \
                         the file has no observables/ln_temperature to use instead",
                        temp[i]
                    ),
                ));
            }
            (temp.iter().map(|t| t.ln()).collect(), "temperature")
        }
    };
    if temperature.time[..n].windows(2).any(|w| w[1] <= w[0]) {
        return Err(data_err(
            &path,
            "dataset /observables/temperature/time",
            "times are not strictly increasing",
        ));
    }
    let dim = dim_of(reader)?;
    let number_density = reader.parameter_f64("number_density")?;
    let contact_value = reader.parameter_f64("contact_value")?;
    let time = temperature.time[..n].to_vec();
    let tau = match tau {
        Some(s) => {
            let v = s.value[..n].to_vec();
            if let Some(i) = v.windows(2).position(|w| w[1] <= w[0]) {
                return Err(data_err(
                    &path,
                    "dataset /observables/tau/value",
                    format!(
                        "tau is not strictly increasing at sample {} ({} after {})",
                        i + 1,
                        v[i + 1],
                        v[i]
                    ),
                ));
            }
            v
        }
        None => reduced_time(&time, &ln_t, number_density, contact_value, dim),
    };
    let homogeneity = homogeneity.map(|mut p| {
        let mut take = |i: usize| std::mem::take(&mut p[i])[..n].to_vec();
        HomogeneitySeries {
            density_rms: take(0),
            density_rms_ideal: take(1),
            flow_energy_ratio: take(2),
            flow_energy_ratio_ideal: take(3),
        }
    });
    let (vacf, vacf_error) = read_vacf(reader);
    let rough = read_rough(reader, n, false)?;
    Ok(MdTrajectory {
        rough,
        alpha: reader.parameter_f64("alpha")?,
        dim,
        n_particles: reader.parameter_i64("n_particles")?,
        packing_fraction: reader.parameter_f64("packing_fraction")?,
        number_density,
        contact_value,
        nu0_initial: reader.parameter_f64("nu0_initial")?,
        equilibration_collisions_per_particle: reader
            .parameter_f64("equilibration_collisions_per_particle")?,
        trajectory: reader.parameter_i64("trajectory")?,
        trajectory_seed: reader.parameter_str("trajectory_seed")?,
        step: temperature.step[..n].to_vec(),
        time,
        ln_temperature: ln_t,
        temperature_source,
        msd: msd.value[..n].to_vec(),
        tau,
        homogeneity,
        vacf,
        vacf_error,
        outcome,
        cpu_seconds: Err("not looked up".into()),
        notes,
        intruder: intruder.map(|(name, mut file)| {
            file.temperature_ratio.truncate(n);
            (name, file)
        }),
        path,
    })
}

/// The MSD of species `k` of a mixture (`/observables/species_msd`, column `k`) and, for a
/// species other than the first, its intruder description: mass and size over the first
/// species's, `alpha0` (the like pairs' `alpha` where not given) and `T_s/T_1` per sample
/// (`/observables/species_temperature`).
#[allow(clippy::type_complexity)]
fn species_series(
    reader: &H5mdReader,
    k: usize,
    count: usize,
) -> Result<(TimeSeries, Option<(String, IntruderFile)>)> {
    let path = reader.path();
    let column = |name: &str| -> Result<TimeSeries> {
        let s = match reader.observable(name) {
            Ok(s) => s,
            Err(H5mdError::NotFound { .. }) => {
                return Err(data_err(
                    path,
                    format!("dataset /observables/{name}/value"),
                    "missing: the per-species analysis needs msd = \"all\" and temperature \
                     = true in [md.observables]",
                ))
            }
            Err(e) => return Err(e.into()),
        };
        if s.width != count {
            return Err(data_err(
                path,
                format!("dataset /observables/{name}/value"),
                format!("{} columns, {count} species", s.width),
            ));
        }
        let value: Vec<f64> = (0..s.len()).map(|i| s.row(i)[k]).collect();
        Ok(TimeSeries {
            step: s.step.clone(),
            time: s.time.clone(),
            value,
            width: 1,
        })
    };
    let msd = column("species_msd")?;
    check_finite(path, "species_msd", &msd)?;
    if k == 0 {
        return Ok((msd, None));
    }
    let names: Vec<String> = reader
        .parameter_str("species_names")?
        .split(',')
        .map(str::to_string)
        .collect();
    let temperatures = reader.observable("species_temperature")?;
    let ratio: Vec<f64> = (0..temperatures.len())
        .map(|i| temperatures.row(i)[k] / temperatures.row(i)[0])
        .collect();
    let alpha = reader.parameter_f64("alpha")?;
    let alpha0 = match reader.parameter_f64("alpha0") {
        Ok(a) => a,
        Err(H5mdError::NotFound { .. }) => alpha,
        Err(e) => return Err(e.into()),
    };
    let of = |field: &str, s: usize| reader.parameter_f64(&format!("species_{s}_{field}"));
    let count = |s: usize| reader.parameter_i64(&format!("species_{s}_count"));
    let species = names.len();
    let counts = (0..species)
        .map(count)
        .collect::<std::result::Result<Vec<i64>, _>>()?;
    let total = counts.iter().sum::<i64>() as f64;
    let fraction =
        (counts[0] as f64 / total < super::TRACER_SHARE).then(|| counts[k] as f64 / total);
    Ok((
        msd,
        Some((
            names[k].clone(),
            IntruderFile {
                mass_ratio: of("mass", k)? / of("mass", 0)?,
                size_ratio: of("diameter", k)? / of("diameter", 0)?,
                alpha0,
                temperature_ratio: ratio,
                temperature_ratio_units: Vec::new(),
                fraction,
                other_species: species.saturating_sub(2),
            },
        )),
    ))
}

/// The reduced time (E 36), `tau = (1/2) int_0^t g_e nu0(T(t')) dt'`, with nu0 of (E 35) times
/// the contact value g_e, integrated over the samples exactly as the MD writer records
/// `observables/tau`: [`haff_theory::sqrt_temperature_integral`] between two samples (exact
/// when T follows a Haff law (E 9) in between), from `ln T`, so a temperature below the f64
/// range still counts. Dimensionless.
pub fn reduced_time(
    time: &[f64],
    ln_temperature: &[f64],
    number_density: f64,
    contact_value: f64,
    dim: Dim,
) -> Vec<f64> {
    let half_nu_unit = 0.5 * contact_value * haff_theory::nu0(number_density, 1.0, 1.0, 1.0, dim);
    let mut tau = Vec::with_capacity(time.len());
    let mut acc = 0.0;
    for i in 0..time.len() {
        if i > 0 {
            acc += half_nu_unit
                * haff_theory::sqrt_temperature_integral(
                    time[i - 1],
                    ln_temperature[i - 1],
                    time[i],
                    ln_temperature[i],
                );
        }
        tau.push(acc);
    }
    tau
}

pub(crate) fn rows(
    path: &Path,
    name: &str,
    s: &TimeSeries,
    n: usize,
    width: usize,
) -> Result<Vec<Vec<f64>>> {
    if s.width != width {
        return Err(data_err(
            path,
            format!("dataset /observables/{name}/value"),
            format!(
                "{} values per sample, but /parameters@replicas = {width}",
                s.width
            ),
        ));
    }
    Ok((0..n).map(|i| s.row(i).to_vec()).collect())
}
