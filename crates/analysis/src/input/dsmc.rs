//! Reading a DSMC run file.

use super::*;

pub(crate) fn read_dsmc(reader: &H5mdReader) -> Result<DsmcRun> {
    let path = reader.path().to_path_buf();
    let method = match reader.parameter_str("method")?.as_str() {
        "msd" => DsmcMethod::Msd,
        "sine" => DsmcMethod::Sine,
        other => {
            return Err(data_err(
                &path,
                param_object("method"),
                format!("unknown method {other:?} (allowed: \"msd\", \"sine\")"),
            ))
        }
    };
    let replicas_i = reader.parameter_i64("replicas")?;
    let replicas = usize::try_from(replicas_i)
        .ok()
        .filter(|&r| r >= 1)
        .ok_or_else(|| data_err(&path, param_object("replicas"), format!("{replicas_i}")))?;
    let tau = scalar(reader, "tau")?;
    let series_name = match method {
        DsmcMethod::Msd => "msd/replicas",
        DsmcMethod::Sine => "sine/amplitude/replicas",
    };
    let s = reader.observable(series_name)?;
    check_finite(&path, series_name, &s)?;
    let mut n = common_samples(&path, series_name, &s, &tau)?;
    let collisions = match reader.observable("tagged_collisions_per_particle") {
        Ok(_) => {
            let c = scalar(reader, "tagged_collisions_per_particle")?;
            n = n.min(common_samples(
                &path,
                "tagged_collisions_per_particle",
                &c,
                &tau,
            )?);
            Some(c.value)
        }
        Err(H5mdError::NotFound { .. }) => None,
        Err(e) => return Err(e.into()),
    };
    if n < 3 {
        return Err(data_err(
            &path,
            format!("dataset /observables/{series_name}/value"),
            format!("{n} sample(s); at least 3 are needed"),
        ));
    }
    if tau.value[..n].windows(2).any(|w| w[1] <= w[0]) {
        return Err(data_err(
            &path,
            "dataset /observables/tau/value",
            "tau is not strictly increasing",
        ));
    }
    let series = match method {
        DsmcMethod::Msd => DsmcSeries::Msd(rows(&path, series_name, &s, n, replicas)?),
        DsmcMethod::Sine => DsmcSeries::Sine {
            amplitude: rows(&path, series_name, &s, n, replicas)?,
            k: reader.parameter_f64("sine_reduced_wave_number")?,
            q: opt(reader.parameter_f64("sine_wave_number"))?,
        },
    };
    let gas_series = |name: &str| -> Result<Option<Vec<Vec<f64>>>> {
        match opt(reader.observable(name))? {
            None => Ok(None),
            Some(s) => {
                check_finite(&path, name, &s)?;
                if s.len() < n {
                    return Err(data_err(
                        &path,
                        format!("dataset /observables/{name}/value"),
                        format!("{} samples, fewer than the {n} of the D* series", s.len()),
                    ));
                }
                rows(&path, name, &s, n, replicas).map(Some)
            }
        }
    };
    let gas_shape = match (
        gas_series("a2/replicas")?,
        gas_series("a3/replicas")?,
        gas_series("cooling_rate/replicas")?,
    ) {
        (Some(a2), Some(a3), Some(cooling_rate)) => Some(GasShape {
            a2,
            a3,
            cooling_rate,
        }),
        _ => None,
    };
    let mut notes = Vec::new();
    let writer_d_star = match (
        opt(reader.parameter_f64("d_star"))?,
        opt(reader.parameter_f64("d_star_std_error"))?,
    ) {
        (Some(v), Some(e)) if v.is_finite() && e.is_finite() => Some((v, e)),
        (Some(v), Some(e)) => {
            notes.push(format!(
                "the run's own D* fit (/parameters@d_star = {v}, d_star_std_error = {e}) is not \
                 finite: not shown"
            ));
            None
        }
        (None, None) => None,
        (v, e) => {
            let missing = if v.is_none() {
                "d_star"
            } else {
                "d_star_std_error"
            };
            notes.push(format!(
                "the run's own D* fit is incomplete (attribute {missing} of group /parameters \
                 not found): not shown"
            ));
            let _ = e;
            None
        }
    };
    let (vacf, vacf_error) = read_vacf(reader);
    let intruder = match opt(reader.parameter_f64("intruder_mass_ratio"))? {
        None => None,
        Some(mass_ratio) => {
            let temperature = scalar(reader, "temperature")?;
            let bath = scalar(reader, "temperature_bath")?;
            if temperature.value.len() < n || bath.value.len() < n {
                return Err(data_err(
                    &path,
                    "observables/temperature",
                    format!("fewer samples than tau's {n}"),
                ));
            }
            let fraction = match opt(reader.parameter_str("intruder_coupling"))?.as_deref() {
                Some("mixture") => Some(reader.parameter_f64("intruder_fraction")?),
                _ => None,
            };
            let temperature_ratio = match fraction {
                Some(_) => {
                    let gamma = scalar(reader, "species_temperature_ratio/all")?;
                    if gamma.value.len() < n {
                        return Err(data_err(
                            &path,
                            "observables/species_temperature_ratio/all",
                            format!("fewer samples than tau's {n}"),
                        ));
                    }
                    gamma.value[..n].to_vec()
                }
                None => (0..n)
                    .map(|i| temperature.value[i] / bath.value[i])
                    .collect(),
            };
            // The gas engine writes T0/T_gas per replica.
            let temperature_ratio_units =
                match opt(reader.observable("species_temperature_ratio/replicas"))? {
                    Some(s) if s.width >= 1 && s.len() >= n => (0..s.width)
                        .map(|j| (0..n).map(|k| s.value[k * s.width + j]).collect())
                        .collect(),
                    _ => Vec::new(),
                };
            Some(IntruderFile {
                mass_ratio,
                size_ratio: reader.parameter_f64("intruder_size_ratio")?,
                alpha0: reader.parameter_f64("intruder_alpha0")?,
                temperature_ratio,
                temperature_ratio_units,
                fraction,
                other_species: 0,
            })
        }
    };
    let rough = read_rough(reader, n, true)?;
    Ok(DsmcRun {
        rough,
        alpha: reader.parameter_f64("alpha")?,
        dim: dim_of(reader)?,
        method,
        bath: reader.parameter_str("bath")?,
        n_particles: reader.parameter_i64("n_particles")?,
        replicas,
        number_density: reader.parameter_f64("number_density")?,
        nu0_initial: reader.parameter_f64("nu0_initial")?,
        time: tau.time[..n].to_vec(),
        tau: tau.value[..n].to_vec(),
        tagged_collisions_per_particle: collisions.map(|c| c[..n].to_vec()),
        series,
        gas_shape,
        writer_d_star,
        fit_from_tau: opt(reader.parameter_f64("fit_from_tau"))?,
        vacf,
        vacf_error,
        outcome: outcome_of(reader)?,
        cpu_seconds: Err("not looked up".into()),
        notes,
        path,
        intruder,
    })
}
