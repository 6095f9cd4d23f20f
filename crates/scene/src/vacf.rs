//! Writes `[output.vacf]` into a run's file: one layout for MD and the prescribed-bath DSMC.
//!
//! The velocity autocorrelation `C(s) = <w(tau0 + s) . w(tau0)>` of `w = v / sqrt(T(t)/m)`
//! (docs/physics.md (E 36)-(E 38): `dl/dtau = w`, so `D*_GK = (4/d^2) int_0^inf C(s) ds`,
//! dimensionless, `C(0) = d`). Datasets (H5MD time-dependent elements, step, time and value, in
//! the application root group `/vacf`, not in `/observables`: MDAnalysis reads every observable
//! at every frame's index, see [`crate::speed_histogram`]), one row at the end of the run, its
//! step and time those of the last sample; `U` units (MD: 1, the file's trajectory; DSMC:
//! `replicas`), `L` lags, values unit-major (unit `u`'s lags at `u L .. (u+1) L`):
//! - `/vacf/value`: per unit and lag `j`, the sum over the origins that reached lag `j` of the
//!   mean over the unit's particles of `w(tau0 + s_j) . w(tau0)` (dimensionless);
//! - `/vacf/lag_tau`: the sum over those origins of their lag in tau (E 36);
//! - `/vacf/origins`: the number of origins that reached lag `j`.
//!
//! `/parameters`: `vacf_window_tau`, `vacf_origins_every_tau`, `vacf_from_tau`, `vacf_units`,
//! `vacf_lags`, `vacf_unit`, `vacf_temperature`, `vacf_definition` (docs/config.md "Velocity
//! autocorrelation").

use haff_io::h5md::H5mdWriter;

use crate::error::Result;

/// The root group (the analysis reads it as `haff_analysis::vacf::VACF_ROOT`).
const ROOT: &str = "vacf";

/// `vacf_definition`.
pub const DEFINITION: &str =
    "C(s) = <w(tau0+s).w(tau0)>, w = v/sqrt(T(t)/m); D*_GK = (4/d^2) int_0^inf C(s) ds";
/// `vacf_temperature` of the prescribed-bath DSMC.
pub const BATH_TEMPERATURE: &str = "bath temperature T_H(t)";
/// `vacf_temperature` of MD.
pub const MEASURED_TEMPERATURE: &str = "measured kinetic temperature of the frame";

/// What the file says about the VACF besides its numbers.
pub struct Meta<'a> {
    /// `[output.vacf]` as resolved (from_tau with its default).
    pub window_tau: f64,
    pub origins_every_tau: f64,
    pub from_tau: f64,
    /// "trajectory" or "replica".
    pub unit: &'a str,
    /// [`BATH_TEMPERATURE`] or [`MEASURED_TEMPERATURE`].
    pub temperature: &'a str,
    /// Step and time of the row (the last sample's).
    pub step: i64,
    pub time: f64,
}

/// Writes `units` units of `lags` lags each: `value`, `lag_tau`, `origins` all `units x lags`,
/// unit-major (module docs).
pub fn write(
    writer: &H5mdWriter,
    units: usize,
    lags: usize,
    value: &[f64],
    lag_tau: &[f64],
    origins: &[f64],
    meta: &Meta,
) -> Result<()> {
    let width = units * lags;
    for (name, data, what) in [
        (
            "value",
            value,
            "per unit and lag: sum over origins of the unit's mean w(tau0+s).w(tau0); unit-major",
        ),
        (
            "lag_tau",
            lag_tau,
            "per unit and lag: sum over origins of the lag, tau (E 36); unit-major",
        ),
        (
            "origins",
            origins,
            "per unit and lag: origins that reached the lag; unit-major",
        ),
    ] {
        debug_assert_eq!(data.len(), width);
        let mut w = writer.add_vector_series(ROOT, name, width, Some(what))?;
        w.append(meta.step, meta.time, data)?;
    }
    writer.set_parameter_f64("vacf_window_tau", meta.window_tau)?;
    writer.set_parameter_f64("vacf_origins_every_tau", meta.origins_every_tau)?;
    writer.set_parameter_f64("vacf_from_tau", meta.from_tau)?;
    writer.set_parameter_i64("vacf_units", units as i64)?;
    writer.set_parameter_i64("vacf_lags", lags as i64)?;
    writer.set_parameter_str("vacf_unit", meta.unit)?;
    writer.set_parameter_str("vacf_temperature", meta.temperature)?;
    writer.set_parameter_str("vacf_definition", DEFINITION)?;
    Ok(())
}
