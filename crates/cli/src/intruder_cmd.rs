//! `haff theory --intruder mass_ratio=..,size_ratio=..,alpha0=..`: an intruder of another mass,
//! size and restitution in the homogeneous cooling state of the gas, per gas restitution
//! `alpha`: its temperature ratio and diffusion coefficient in the Maxwellian and first-Sonine
//! approximations (`haff_theory::intruder`, docs/kinetic_theory.md §8), the heavy-intruder
//! parameter `beta`, and the Lorentz-gas ratio where it applies.

use anyhow::{bail, Context, Result};
use haff_theory::intruder::{
    collision_frequency, converged, d0_first_sonine, d0_reference, gas_cooling_rate,
    heavy_intruder_beta, heavy_intruder_temperature_ratio, intruder_cooling_rate,
    temperature_ratio, GasModel,
};
use haff_theory::lorentz::MAX_TERMS;
use haff_theory::{d_star_gaussian_bath, Dim, Intruder};
use serde::Serialize;

use crate::theory_cmd::Format;

/// Schema of `haff theory --intruder --format json`.
pub const SCHEMA: &str = "haff-theory-intruder/1";

/// The intruder as given on the command line; `alpha0 = None` means "equal to alpha".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntruderSpec {
    /// `m0/m`.
    pub mass_ratio: f64,
    /// `sigma0/sigma` (default 1).
    pub size_ratio: f64,
    /// Intruder-gas restitution; `None`: the gas's alpha of each row.
    pub alpha0: Option<f64>,
    /// A binary mixture's number fraction of intruders, `[0, 1)`: adds the mixture's
    /// Maxwellian temperature ratio (docs/kinetic_theory.md §8.9); `None`: the tracer limit.
    pub fraction: Option<f64>,
}

const ALLOWED: &str = "comma-separated key=value pairs: mass_ratio (required, in [1e-8, 1e8]), \
                       size_ratio (default 1, in [1e-4, 1e4]), alpha0 (default: alpha, in [0, 1]), \
                       fraction (a binary mixture's number fraction of intruders, in [0, 1); \
                       default: the tracer limit)";

/// Parses `mass_ratio=2,size_ratio=0.5,alpha0=0.8` (`--intruder`).
pub fn parse_intruder(text: &str) -> Result<IntruderSpec> {
    let (mut mass_ratio, mut size_ratio, mut alpha0, mut fraction) = (None, None, None, None);
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Some((key, value)) = part.split_once('=') else {
            bail!("--intruder: {part:?} is not key=value; allowed: {ALLOWED}");
        };
        let (key, value) = (key.trim(), value.trim());
        let number: f64 = match value.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => bail!("--intruder: {key} = {value:?} is not a number; allowed: {ALLOWED}"),
        };
        let slot = match key {
            "mass_ratio" => &mut mass_ratio,
            "size_ratio" => &mut size_ratio,
            "alpha0" => &mut alpha0,
            "fraction" => &mut fraction,
            _ => bail!("--intruder: unknown key {key:?}; allowed: {ALLOWED}"),
        };
        if slot.replace(number).is_some() {
            bail!("--intruder: {key} is given twice; allowed: {ALLOWED}");
        }
    }
    let Some(mass_ratio) = mass_ratio else {
        bail!("--intruder: mass_ratio is missing; allowed: {ALLOWED}");
    };
    if let Some(x) = fraction {
        if !(0.0..1.0).contains(&x) {
            bail!("--intruder: fraction = {x}: allowed range is [0, 1)");
        }
    }
    let spec = IntruderSpec {
        mass_ratio,
        size_ratio: size_ratio.unwrap_or(1.0),
        alpha0,
        fraction,
    };
    // The ranges, checked once here with the library's own messages.
    Intruder::new(
        spec.mass_ratio,
        spec.size_ratio,
        0.5,
        spec.alpha0.unwrap_or(0.5),
    )
    .map_err(|e| anyhow::anyhow!("--intruder: {e}"))?;
    Ok(spec)
}

/// One row: the intruder against the gas at one alpha.
#[derive(Debug, Serialize)]
struct Row {
    alpha: f64,
    alpha0: f64,
    /// `gamma = T0/T`, Maxwellian approximation (zeta0 = zeta).
    temperature_ratio: f64,
    /// The gas's cooling rate over `nu0`, Maxwellian: `(1 - alpha^2)/d`.
    zeta_star: f64,
    /// The intruder's cooling rate over `nu0` at `temperature_ratio` (equal to `zeta_star`: the
    /// balance that defines it, printed as a check).
    intruder_zeta_star: f64,
    /// `nu_D/nu0`: the intruder's momentum relaxation rate.
    collision_frequency: f64,
    /// `D0` in units of `(T/m)/nu0`, first Sonine (`null` where `nu_D <= zeta/2`).
    d0_first_sonine: Option<f64>,
    /// The reference `D0_ref` (elastic first Chapman–Enskog tracer coefficient at T), same units.
    d0_reference: f64,
    /// `D0* = D0/D0_ref`.
    d0_star_first_sonine: Option<f64>,
    /// `beta` of the heavy-intruder limit (< 1: finite gamma as M -> infinity; > 1: gamma grows
    /// like (beta^2 - 1) M).
    heavy_intruder_beta: f64,
    /// `(1 + alpha0)/(2 (1 - beta))` for `beta < 1`: the M -> infinity limit of gamma.
    heavy_intruder_limit: Option<f64>,
    /// The converged solutions (only with --converged): a Maxwellian gas, the gas's HCS in the
    /// first Sonine approximation, and the prescribed-bath DSMC's Maxwellian bath.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    converged: Vec<ConvergedRow>,
    /// Equal particles only: `4/(1+alpha)^2`, the self-diffusion D* with a Gaussian bath that
    /// `d0_star_first_sonine` must equal.
    #[serde(skip_serializing_if = "Option::is_none")]
    self_diffusion_check: Option<f64>,
    /// With `fraction`: `T0/T_gas` of the binary mixture, Maxwellian approximation
    /// (docs/kinetic_theory.md §8.9; the other columns are the tracer limit's).
    #[serde(skip_serializing_if = "Option::is_none")]
    mixture_temperature_ratio: Option<f64>,
    /// The second Sonine approximation (only with --converged; docs/kinetic_theory.md §8.11:
    /// this work's definition, `K = 2` with the standard weight, the first-Sonine gas, the
    /// intruder's own `a2`).
    #[serde(skip_serializing_if = "Option::is_none")]
    second_sonine: Option<SecondSonineRow>,
}

/// `T0/T` and `D0*` in the second Sonine approximation of docs/kinetic_theory.md §8.11.
#[derive(Debug, Serialize)]
struct SecondSonineRow {
    /// `first_sonine_gas`.
    gas: &'static str,
    temperature_ratio: f64,
    d0_star: f64,
}

/// One converged Boltzmann–Lorentz solution for the intruder (docs/kinetic_theory.md §8.7).
#[derive(Debug, Serialize)]
struct ConvergedRow {
    /// `maxwellian_gas` (cooling at `(1 - alpha^2)/d`), `first_sonine_gas` (the gas's HCS in the
    /// first Sonine approximation, (E 12), (E 14)) or `prescribed_maxwellian_bath` (a Maxwellian
    /// bath cooling with (E 14): the equation of the prescribed-bath DSMC with
    /// `bath = "maxwellian"`) or `sonine_hcs_gas` (the gas's HCS with its Sonine cumulants
    /// `a2, a3`, linear approximation, cooling at its exact rate: the gas engine's and MD's).
    gas: &'static str,
    /// `T0/T` of the intruder's stationary state (`terms` Sonine terms).
    temperature_ratio: f64,
    /// The intruder's kurtosis relative to its own temperature.
    tracer_a2: f64,
    /// `D0*(K_max)`.
    d0_star: f64,
    /// `max |D0*(K) - D0*(K_max)|` over the three `K` before `K_max`.
    spread_last_terms: f64,
    /// `D0*(K)`, `K = 1..=K_max`.
    sequence: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct Report {
    schema: &'static str,
    dim: u32,
    mass_ratio: f64,
    size_ratio: f64,
    /// `null`: alpha0 = alpha in every row.
    alpha0: Option<f64>,
    /// A binary mixture's fraction of intruders (`null`: the tracer limit only).
    fraction: Option<f64>,
    approximation: &'static str,
    units: &'static str,
    /// `K_max` of the converged sequences (absent without --converged).
    #[serde(skip_serializing_if = "Option::is_none")]
    terms: Option<usize>,
    rows: Vec<Row>,
}

fn row(spec: &IntruderSpec, alpha: f64, dim: Dim) -> Result<Row> {
    let alpha0 = spec.alpha0.unwrap_or(alpha);
    let p = Intruder::new(spec.mass_ratio, spec.size_ratio, alpha, alpha0)
        .map_err(|e| anyhow::anyhow!("--intruder: {e}"))?;
    let gamma = temperature_ratio(&p, dim).with_context(|| format!("alpha = {alpha}"))?;
    let d0 = d0_first_sonine(&p, gamma, dim);
    let reference = d0_reference(&p, dim);
    let beta = heavy_intruder_beta(&p, dim);
    let equal = spec.mass_ratio == 1.0 && spec.size_ratio == 1.0 && alpha0 == alpha;
    Ok(Row {
        alpha,
        alpha0,
        temperature_ratio: gamma,
        zeta_star: gas_cooling_rate(alpha, dim),
        intruder_zeta_star: intruder_cooling_rate(&p, gamma, dim),
        collision_frequency: collision_frequency(&p, gamma, dim),
        d0_first_sonine: d0,
        d0_reference: reference,
        d0_star_first_sonine: d0.map(|d| d / reference),
        heavy_intruder_beta: beta,
        heavy_intruder_limit: heavy_intruder_temperature_ratio(alpha0, beta),
        self_diffusion_check: equal.then(|| d_star_gaussian_bath(alpha)),
        converged: Vec::new(),
        mixture_temperature_ratio: match spec.fraction {
            Some(x) => Some(
                haff_theory::intruder::mixture_temperature_ratio(&p, x, dim)
                    .with_context(|| format!("mixture at alpha = {alpha}"))?,
            ),
            None => None,
        },
        second_sonine: None,
    })
}

fn converged_rows(
    spec: &IntruderSpec,
    alpha: f64,
    dim: Dim,
    terms: usize,
) -> Result<(Vec<ConvergedRow>, SecondSonineRow)> {
    let alpha0 = spec.alpha0.unwrap_or(alpha);
    let p = Intruder::new(spec.mass_ratio, spec.size_ratio, alpha, alpha0)
        .map_err(|e| anyhow::anyhow!("--intruder: {e}"))?;
    let mut out = Vec::new();
    for (gas, name) in [
        (GasModel::Maxwellian, "maxwellian_gas"),
        (GasModel::FirstSonine, "first_sonine_gas"),
        (GasModel::PrescribedMaxwellian, "prescribed_maxwellian_bath"),
        (GasModel::SonineHcs, "sonine_hcs_gas"),
    ] {
        let c = converged(&p, dim, gas, terms, terms, None)
            .with_context(|| format!("converged intruder at alpha = {alpha}, {name}"))?;
        out.push(ConvergedRow {
            gas: name,
            temperature_ratio: c.temperature_ratio,
            tracer_a2: c.tracer_a2,
            d0_star: c.d0_star,
            spread_last_terms: c.spread_last_terms,
            sequence: c.sequence,
        });
    }
    let (temperature_ratio, d0_star) =
        haff_theory::intruder::second_sonine(&p, dim, GasModel::FirstSonine)
            .with_context(|| format!("second Sonine intruder at alpha = {alpha}"))?;
    Ok((
        out,
        SecondSonineRow {
            gas: "first_sonine_gas",
            temperature_ratio,
            d0_star,
        },
    ))
}

/// Runs `haff theory --intruder`; `alpha` is the gas's restitution list (already validated).
/// With `converged = Some(K_max)` the Boltzmann–Lorentz solutions are added (about a second per
/// alpha and gas; the alphas are shared among the cores, the output does not depend on how many).
pub fn intruder(
    dim: u32,
    alpha: &[f64],
    spec: &IntruderSpec,
    converged: Option<usize>,
    format: Format,
) -> Result<String> {
    let Ok(dim_kind) = Dim::new(dim) else {
        bail!("--dim: {dim} is not supported; allowed: 2 or 3");
    };
    if let Some(terms) = converged {
        if !(2..=MAX_TERMS).contains(&terms) {
            bail!("--terms: {terms} is out of range; allowed: 2 <= terms <= {MAX_TERMS}");
        }
    }
    let mut rows = alpha
        .iter()
        .map(|&a| row(spec, a, dim_kind))
        .collect::<Result<Vec<Row>>>()?;
    if let Some(terms) = converged {
        let all =
            crate::theory_cmd::parallel_map(alpha, |a| converged_rows(spec, a, dim_kind, terms))?;
        for (row, (c, second)) in rows.iter_mut().zip(all) {
            row.converged = c;
            row.second_sonine = Some(second);
        }
    }
    let report = Report {
        schema: SCHEMA,
        dim,
        mass_ratio: spec.mass_ratio,
        size_ratio: spec.size_ratio,
        alpha0: spec.alpha0,
        fraction: spec.fraction,
        approximation:
            "Maxwellian distributions of intruder (at T0) and gas (at T); D0 in the first \
                        Sonine approximation (docs/kinetic_theory.md §8)",
        units: "rates over the gas's nu0 (E 35) at T; D0 and D0_ref in (T/m)/nu0; D0* = D0/D0_ref",
        terms: converged,
        rows,
    };
    Ok(match format {
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
        Format::Csv => csv(&report),
        Format::Table => table(&report),
    })
}

const COLUMNS: [&str; 9] = [
    "alpha",
    "alpha0",
    "temperature_ratio",
    "zeta_star",
    "collision_frequency",
    "d0_first_sonine",
    "d0_reference",
    "d0_star_first_sonine",
    "heavy_intruder_beta",
];

fn values(r: &Row) -> [Option<f64>; 9] {
    [
        Some(r.alpha),
        Some(r.alpha0),
        Some(r.temperature_ratio),
        Some(r.zeta_star),
        Some(r.collision_frequency),
        r.d0_first_sonine,
        Some(r.d0_reference),
        r.d0_star_first_sonine,
        Some(r.heavy_intruder_beta),
    ]
}

fn csv(report: &Report) -> String {
    let mut header: Vec<String> = COLUMNS.iter().map(|c| c.to_string()).collect();
    if let Some(first) = report.rows.first() {
        for c in &first.converged {
            header.push(format!("temperature_ratio_converged_{}", c.gas));
            header.push(format!("d0_star_converged_{}", c.gas));
            header.push(format!("spread_last_terms_{}", c.gas));
        }
        if first.second_sonine.is_some() {
            header.push("temperature_ratio_second_sonine".into());
            header.push("d0_star_second_sonine".into());
        }
        if first.mixture_temperature_ratio.is_some() {
            header.push("mixture_temperature_ratio".into());
        }
    }
    let mut out = header.join(",") + "\n";
    for r in &report.rows {
        let mut cells: Vec<String> = values(r)
            .iter()
            .map(|v| v.map_or_else(String::new, |x| format!("{x:.10}")))
            .collect();
        for c in &r.converged {
            for x in [c.temperature_ratio, c.d0_star, c.spread_last_terms] {
                cells.push(format!("{x:.10}"));
            }
        }
        if let Some(s) = &r.second_sonine {
            for x in [s.temperature_ratio, s.d0_star] {
                cells.push(format!("{x:.10}"));
            }
        }
        if let Some(g) = r.mixture_temperature_ratio {
            cells.push(format!("{g:.10}"));
        }
        out += &(cells.join(",") + "\n");
    }
    out
}

fn table(report: &Report) -> String {
    let mut out = format!(
        "intruder in the HCS, d = {}: m0/m = {}, sigma0/sigma = {}, alpha0 = {}\n{}\nunits: {}\n\n",
        report.dim,
        report.mass_ratio,
        report.size_ratio,
        report
            .alpha0
            .map_or_else(|| "alpha".to_string(), |a| a.to_string()),
        report.approximation,
        report.units
    );
    let headers = [
        "alpha", "alpha0", "T0/T", "zeta*", "nu_D*", "D0", "D0_ref", "D0*", "beta",
    ];
    out += &headers
        .iter()
        .map(|h| format!("{h:>12}"))
        .collect::<String>();
    out += "\n";
    for r in &report.rows {
        out += &values(r)
            .iter()
            .map(|v| v.map_or_else(|| format!("{:>12}", "-"), |x| format!("{x:>12.6}")))
            .collect::<String>();
        out += "\n";
    }
    if report.rows.iter().any(|r| !r.converged.is_empty()) {
        out += &format!(
            "\nconverged Boltzmann-Lorentz (K_max = {}): T0/T, D0* (spread of the last terms)\n",
            report.terms.unwrap_or(0)
        );
        for r in &report.rows {
            out += &format!("{:>12.6}", r.alpha);
            for c in &r.converged {
                out += &format!(
                    "   {}: {:.6}, {:.6} ({:.1e})",
                    c.gas, c.temperature_ratio, c.d0_star, c.spread_last_terms
                );
            }
            out += "\n";
        }
        out += "\nsecond Sonine (K = 2, standard weight, first-Sonine gas, the intruder's own a2; \
                docs/kinetic_theory.md §8.11): T0/T, D0*\n";
        for r in &report.rows {
            if let Some(s) = &r.second_sonine {
                out += &format!(
                    "{:>12.6}   {:.6}, {:.6}\n",
                    r.alpha, s.temperature_ratio, s.d0_star
                );
            }
        }
    }
    if let Some(x) = report.fraction {
        out += &format!(
            "\nbinary mixture, intruder fraction {x} (docs/kinetic_theory.md §8.9; the table \
             above is the tracer limit): T0/T_gas, Maxwellian\n"
        );
        for r in &report.rows {
            if let Some(g) = r.mixture_temperature_ratio {
                out += &format!("{:>12.6}   {g:.6}\n", r.alpha);
            }
        }
    }
    out += "\nbeta < 1: gamma tends to (1 + alpha0)/(2 (1 - beta)) as m0/m grows; beta > 1: gamma grows \
            without bound (docs/kinetic_theory.md §8.5)\n";
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spec_is_parsed_and_checked() {
        let s = parse_intruder("mass_ratio=2, size_ratio=0.5,alpha0=0.8").unwrap();
        assert_eq!(
            s,
            IntruderSpec {
                mass_ratio: 2.0,
                size_ratio: 0.5,
                alpha0: Some(0.8),
                fraction: None,
            }
        );
        let e = parse_intruder("size_ratio=2").unwrap_err().to_string();
        assert!(e.contains("mass_ratio is missing"), "{e}");
        let e = parse_intruder("mass_ratio=2,mass=3")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown key \"mass\""), "{e}");
        let e = parse_intruder("mass_ratio=-1").unwrap_err().to_string();
        assert!(e.contains("mass_ratio = -1: allowed range is"), "{e}");
        let e = parse_intruder("mass_ratio=1,alpha0=2")
            .unwrap_err()
            .to_string();
        assert!(e.contains("alpha0 = 2: allowed range is [0, 1]"), "{e}");
        assert_eq!(
            parse_intruder("mass_ratio=4,fraction=0.2")
                .unwrap()
                .fraction,
            Some(0.2)
        );
        let e = parse_intruder("mass_ratio=4,fraction=1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fraction = 1: allowed range is [0, 1)"), "{e}");
    }
}
