//! `haff theory`: the first-Sonine kinetic-theory values per restitution coefficient.

use anyhow::{bail, Result};
use haff_theory::diffusion::{d_star, DStarForm};
use haff_theory::hcs::{a2, c_star, zeta_star};
use haff_theory::Dim;
use serde::Serialize;

/// Output format of a table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned columns for reading.
    Table,
    /// One JSON document.
    Json,
    /// Comma-separated values with a header line.
    Csv,
}

/// One row: the theory at one alpha.
#[derive(Debug, Serialize)]
struct Row {
    alpha: f64,
    c_star: f64,
    a2: f64,
    zeta_star: f64,
    /// `zeta* g_e`: the Enskog cooling rate in units of the Boltzmann `nu0` (only with --phi).
    #[serde(skip_serializing_if = "Option::is_none")]
    zeta_star_enskog: Option<f64>,
    d_star_first_sonine: f64,
    d_star_gaussian_bath: f64,
    d_star_elastic_form: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    dim: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    packing_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    contact_value: Option<f64>,
    rows: Vec<Row>,
}

/// Parses `0.5,0.9` (and checks every value is in (0, 1]).
pub fn parse_alpha_list(text: &str) -> Result<Vec<f64>> {
    let mut values = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Ok(alpha) = part.parse::<f64>() else {
            bail!("--alpha: {part:?} is not a number; allowed: a comma-separated list of numbers in (0, 1]");
        };
        if !(0.0..=1.0).contains(&alpha) {
            bail!("--alpha: {alpha} is out of range; allowed: 0 <= alpha <= 1");
        }
        values.push(alpha);
    }
    if values.is_empty() {
        bail!("--alpha: no values given; allowed: a comma-separated list of numbers in (0, 1]");
    }
    Ok(values)
}

/// Runs `haff theory` and returns the text to print.
pub fn theory(dim: u32, alpha: &[f64], phi: Option<f64>, format: Format) -> Result<String> {
    let Ok(dim_kind) = Dim::new(dim) else {
        bail!("--dim: {dim} is not supported; allowed: 2 or 3");
    };
    if let Some(phi) = phi {
        let max = dim_kind.close_packing_fraction();
        if !(phi > 0.0 && phi < max) {
            bail!("--phi: {phi} is out of range; allowed: 0 < phi < {max:.4} (close packing for dim = {dim})");
        }
    }
    let contact_value = phi.map(|p| dim_kind.contact_value(p));
    let rows = alpha
        .iter()
        .map(|&a| Row {
            alpha: a,
            c_star: c_star(a, dim_kind),
            a2: a2(a, dim_kind),
            zeta_star: zeta_star(a, dim_kind),
            zeta_star_enskog: contact_value.map(|g| g * zeta_star(a, dim_kind)),
            d_star_first_sonine: d_star(DStarForm::FirstSonine, a, dim_kind),
            d_star_gaussian_bath: d_star(DStarForm::GaussianBath, a, dim_kind),
            d_star_elastic_form: d_star(DStarForm::ElasticFunctionalForm, a, dim_kind),
        })
        .collect();
    let report = Report {
        dim,
        packing_fraction: phi,
        contact_value,
        rows,
    };
    Ok(match format {
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
        Format::Csv => csv(&report),
        Format::Table => table(&report),
    })
}

fn columns(report: &Report) -> Vec<&'static str> {
    let mut cols = vec!["alpha", "c_star", "a2", "zeta_star"];
    if report.contact_value.is_some() {
        cols.push("zeta_star_enskog");
    }
    cols.extend([
        "d_star_first_sonine",
        "d_star_gaussian_bath",
        "d_star_elastic_form",
    ]);
    cols
}

fn values(row: &Row) -> Vec<f64> {
    let mut v = vec![row.alpha, row.c_star, row.a2, row.zeta_star];
    if let Some(z) = row.zeta_star_enskog {
        v.push(z);
    }
    v.extend([
        row.d_star_first_sonine,
        row.d_star_gaussian_bath,
        row.d_star_elastic_form,
    ]);
    v
}

fn csv(report: &Report) -> String {
    let mut out = columns(report).join(",") + "\n";
    for row in &report.rows {
        let line: Vec<String> = values(row).iter().map(|v| format!("{v:.10}")).collect();
        out += &(line.join(",") + "\n");
    }
    out
}

fn table(report: &Report) -> String {
    let kind = if report.dim == 2 { "disks" } else { "spheres" };
    let mut out = format!(
        "First-Sonine kinetic theory, d = {} ({kind}); Brey et al., Phys. Fluids 12, 876 (2000)\n",
        report.dim
    );
    if let (Some(phi), Some(g)) = (report.packing_fraction, report.contact_value) {
        out += &format!(
            "packing fraction {phi}: contact value g_e = {g:.6} (zeta_star_enskog = g_e zeta*)\n"
        );
    }
    out += "c_star: Sonine coefficient (E 12); a2 = c*/2; zeta_star: cooling rate / nu0 (E 14);\n";
    out += "d_star: D/D0 by first Sonine (E 31), Gaussian bath (c* = 0), elastic form 2/(1+alpha) (E 34)\n\n";
    let cols = columns(report);
    let widths: Vec<usize> = cols.iter().map(|c| c.len().max(9)).collect();
    let header: Vec<String> = cols
        .iter()
        .zip(&widths)
        .map(|(c, w)| format!("{c:>w$}"))
        .collect();
    out += &(header.join("  ") + "\n");
    for row in &report.rows {
        // `+ 0.0` turns the -0.0 of c* at alpha = 1 into 0.0.
        let line: Vec<String> = values(row)
            .iter()
            .zip(&widths)
            .map(|(v, w)| format!("{:>w$.5}", v + 0.0))
            .collect();
        out += &(line.join("  ") + "\n");
    }
    out
}
