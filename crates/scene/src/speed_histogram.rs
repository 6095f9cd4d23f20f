//! Writes `[output.speed_histogram]` into a run's file: one layout for every engine.
//!
//! Datasets (H5MD time-dependent elements, step, time and value, in the application root group
//! `/speed_histogram` ([`SPEED_HISTOGRAM_ROOT`], `haff_io::h5md` "Application groups"), one row
//! at the end of the run, its step and time those of the last sample; `R` = [`Meta::unit`]s in
//! the file: 1 in an MD file, which is one trajectory, `replicas` in a DSMC file). Not in
//! `/observables`: MDAnalysis reads every observable at every frame's index, and a one-row
//! element there stops it at frame 1 (`haff_io::h5md` "Other tools"; `tests/interop_e2e.rs`).
//! - `/speed_histogram/edges`: `bins + 1` bin edges in `c`, `b c_max / bins`;
//! - `/speed_histogram/counts`: `R x bins` counts, unit-major (unit `j`'s bins at
//!   `j bins .. (j+1) bins`), of particles x samples;
//! - `/speed_histogram/overflow`: `R` counts of `c >= c_max`;
//! - `/speed_histogram/power_sums`: `R x 4`, per unit `[n, sum c^2, sum c^4, sum c^6]` over
//!   every value counted (binned or overflowed): the exact moments, from which `a2`, `a3` follow
//!   without binning bias ([`haff_numerics::speed_histogram`]).
//!
//! `/parameters`: `speed_histogram_bins`, `speed_histogram_c_max`, `speed_histogram_from_tau`,
//! `speed_histogram_units` (`R`), `speed_histogram_unit` (what a unit is),
//! `speed_histogram_samples` (sampling ticks counted, per unit), `speed_histogram_speed` (what
//! `c` is).

use haff_analysis::velocity::SPEED_HISTOGRAM_ROOT;
use haff_io::h5md::H5mdWriter;
use haff_numerics::speed_histogram::SpeedHistogram;

use crate::error::Result;

/// `c` of an MD gas and of the DSMC gas engine.
pub const GAS_SPEED: &str =
    "c = |v - u| / v0, v0 = sqrt(2 T/m), u and T the mean velocity and temperature of the gas \
     at the sample";
/// `c` of one species of an MD mixture.
pub const SPECIES_SPEED: &str =
    "c = |v - u_s| / v0_s, v0_s = sqrt(2 T_s/m_s), u_s and T_s the mean velocity and temperature \
     of the species at the sample";
/// `c` of the DSMC tagged particles in a prescribed bath.
pub const TAGGED_IN_BATH_SPEED: &str =
    "c = |v| / v0 of the tagged particles, v0 = sqrt(2 T_bath/m), T_bath the prescribed bath \
     temperature at the sample (the bath is at rest)";

/// What the file says about the histograms besides their numbers.
pub struct Meta<'a> {
    /// The first `tau` counted.
    pub from_tau: f64,
    /// What `c` is ([`GAS_SPEED`] or [`TAGGED_IN_BATH_SPEED`]).
    pub speed: &'a str,
    /// What one histogram (row block) is: a trajectory or a replica.
    pub unit: &'a str,
    /// Step and time of the row (the last sample's).
    pub step: i64,
    /// Time of the row.
    pub time: f64,
}

/// Writes `hists` (one per unit, same binning; at least one) with `meta` (module docs).
pub fn write(writer: &H5mdWriter, hists: &[SpeedHistogram], meta: &Meta) -> Result<()> {
    write_series(writer, SPEED_HISTOGRAM_ROOT, hists, meta)?;
    write_parameters(writer, hists, meta)
}

/// An MD mixture's histograms: species `k` (named `names[k]`) in the root group
/// `/speed_histogram_<name>` ([`species_root`]), each in the layout of the module docs with one
/// unit (the trajectory) and `c` of the species' own mean velocity and temperature; the
/// `/parameters` once, plus `speed_histogram_species` (the names, comma-separated). There is no
/// `/speed_histogram`: the species' speeds have no common scale.
pub fn write_species(
    writer: &H5mdWriter,
    names: &[String],
    hists: &[SpeedHistogram],
    meta: &Meta,
) -> Result<()> {
    for (name, h) in names.iter().zip(hists) {
        write_series(writer, &species_root(name), std::slice::from_ref(h), meta)?;
    }
    write_parameters(writer, &hists[..hists.len().min(1)], meta)?;
    writer.set_parameter_str("speed_histogram_species", &names.join(","))?;
    Ok(())
}

/// The root group of species `name`'s histogram in an MD mixture's file.
pub fn species_root(name: &str) -> String {
    format!("{SPEED_HISTOGRAM_ROOT}_{name}")
}

fn write_series(
    writer: &H5mdWriter,
    root: &str,
    hists: &[SpeedHistogram],
    meta: &Meta,
) -> Result<()> {
    let Some(first) = hists.first() else {
        return Ok(());
    };
    let (bins, r) = (first.bins(), hists.len());
    let mut edges =
        writer.add_vector_series(root, "edges", bins + 1, Some("c = v/v0, v0 = sqrt(2T/m)"))?;
    edges.append(meta.step, meta.time, &first.edges())?;
    let counts: Vec<f64> = hists.iter().flat_map(|h| h.counts_f64()).collect();
    let mut w = writer.add_vector_series(
        root,
        "counts",
        r * bins,
        Some("particles x samples; unit-major, speed_histogram_units rows of bins"),
    )?;
    w.append(meta.step, meta.time, &counts)?;
    let overflow: Vec<f64> = hists.iter().map(|h| h.overflow as f64).collect();
    let mut o = writer.add_vector_series(
        root,
        "overflow",
        r,
        Some("particles x samples with c >= c_max, per unit"),
    )?;
    o.append(meta.step, meta.time, &overflow)?;
    let sums: Vec<f64> = hists.iter().flat_map(|h| h.sums.to_array()).collect();
    let mut p = writer.add_vector_series(
        root,
        "power_sums",
        4 * r,
        Some("per unit [n, sum c^2, sum c^4, sum c^6] over every value counted"),
    )?;
    p.append(meta.step, meta.time, &sums)?;
    drop((edges, w, o, p));
    Ok(())
}

fn write_parameters(writer: &H5mdWriter, hists: &[SpeedHistogram], meta: &Meta) -> Result<()> {
    let Some(first) = hists.first() else {
        return Ok(());
    };
    let (bins, r) = (first.bins(), hists.len());
    writer.set_parameter_i64("speed_histogram_bins", bins as i64)?;
    writer.set_parameter_f64("speed_histogram_c_max", first.c_max())?;
    writer.set_parameter_f64("speed_histogram_from_tau", meta.from_tau)?;
    writer.set_parameter_i64("speed_histogram_units", r as i64)?;
    writer.set_parameter_str("speed_histogram_unit", meta.unit)?;
    writer.set_parameter_i64("speed_histogram_samples", first.samples as i64)?;
    writer.set_parameter_str("speed_histogram_speed", meta.speed)?;
    Ok(())
}
