//! `haff theory --beta B [--kappa K]`: rough particles (tangential restitution `beta`, reduced
//! moment of inertia `kappa`) per normal restitution `alpha`: the HCS temperature ratio
//! `T_rot/T_tr`, the cooling rate and the first-Sonine `D*`, Maxwellian approximation
//! (`haff_theory::rough`, docs/kinetic_theory.md §9).

use anyhow::{bail, Result};
use haff_theory::rough::{kappa_uniform, Rough};
use haff_theory::{d_star_gaussian_bath, Dim};
use serde::Serialize;

use crate::theory_cmd::Format;

/// Schema of `haff theory --beta --format json`.
pub const SCHEMA: &str = "haff-theory-rough/1";

#[derive(Debug, Serialize)]
struct Row {
    alpha: f64,
    /// `kappa (1 + beta) / (2 (1 + kappa))`.
    eta: f64,
    /// `T_rot/T_tr` of the HCS (`null` for smooth particles, `beta = -1`: no HCS value).
    temperature_ratio: Option<f64>,
    /// `zeta/nu0(T_tr)`, equal for both temperatures in the HCS.
    zeta_star: f64,
    /// `nu_D/nu0(T_tr)`, the tagged current's relaxation rate.
    nu_d_star: f64,
    /// `D/D0(T_tr)`, first Sonine with the Maxwellian HCS.
    d_star_first_sonine: f64,
    /// The smooth gas's `4/(1+alpha)^2` (same approximation), for comparison.
    d_star_smooth: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    schema: &'static str,
    dim: u32,
    beta: f64,
    kappa: f64,
    approximation: &'static str,
    units: &'static str,
    rows: Vec<Row>,
}

/// Runs `haff theory --beta`; `alpha` already validated. `kappa = None`: the uniform solid
/// particle's (1/2 disks, 2/5 spheres).
pub fn rough(
    dim: u32,
    alpha: &[f64],
    beta: f64,
    kappa: Option<f64>,
    format: Format,
) -> Result<String> {
    let Ok(dim_kind) = Dim::new(dim) else {
        bail!("--dim: {dim} is not supported; allowed: 2 or 3");
    };
    let kappa = kappa.unwrap_or(kappa_uniform(dim_kind));
    let mut rows = Vec::with_capacity(alpha.len());
    for &a in alpha {
        let p = Rough::new(a, beta, kappa, dim_kind).map_err(|e| match e {
            haff_theory::rough::RoughError::OutOfRange { name, .. } if name != "alpha" => {
                anyhow::anyhow!("--{name}: {e}")
            }
            _ => anyhow::anyhow!("--alpha: {e}"),
        })?;
        rows.push(Row {
            alpha: a,
            eta: p.eta(),
            temperature_ratio: p.temperature_ratio(dim_kind).ok(),
            zeta_star: p.cooling_rate(dim_kind),
            nu_d_star: p.current_relaxation_rate(dim_kind),
            d_star_first_sonine: p.d_star_first_sonine(dim_kind),
            d_star_smooth: d_star_gaussian_bath(a),
        });
    }
    let report = Report {
        schema: SCHEMA,
        dim,
        beta,
        kappa,
        approximation: "Maxwellian translational (T_tr) and rotational (T_rot) distributions; D* \
                        in the first Sonine approximation (docs/kinetic_theory.md §9)",
        units: "rates over nu0 (E 35) at T_tr; D* = D/D0 with D0 (E 32) at T_tr",
        rows,
    };
    Ok(match format {
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
        Format::Csv => csv(&report),
        Format::Table => table(&report),
    })
}

const COLUMNS: [&str; 7] = [
    "alpha",
    "eta",
    "temperature_ratio",
    "zeta_star",
    "nu_d_star",
    "d_star_first_sonine",
    "d_star_smooth",
];

fn values(r: &Row) -> [Option<f64>; 7] {
    [
        Some(r.alpha),
        Some(r.eta),
        r.temperature_ratio,
        Some(r.zeta_star),
        Some(r.nu_d_star),
        Some(r.d_star_first_sonine),
        Some(r.d_star_smooth),
    ]
}

fn csv(report: &Report) -> String {
    let mut out = COLUMNS.join(",") + "\n";
    for r in &report.rows {
        let cells: Vec<String> = values(r)
            .iter()
            .map(|v| v.map_or_else(String::new, |x| format!("{x:.10}")))
            .collect();
        out += &(cells.join(",") + "\n");
    }
    out
}

fn table(report: &Report) -> String {
    let mut out = format!(
        "rough particles in the HCS, d = {}: beta = {}, kappa = {}\n{}\nunits: {}\n\n",
        report.dim, report.beta, report.kappa, report.approximation, report.units
    );
    let headers = [
        "alpha",
        "eta",
        "Trot/Ttr",
        "zeta*",
        "nu_D*",
        "D*",
        "D*_smooth",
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
    out
}
