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

// The root group is the one the analysis reads.
use haff_analysis::vacf::VACF_ROOT as ROOT;
use haff_io::h5md::H5mdWriter;

use crate::error::Result;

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

/// `[output.vacf]` resolved for an MD scene: keys in tau of (E 36), `from_tau` with its
/// default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MdVacfSpec {
    pub window_tau: f64,
    pub origins_every_tau: f64,
    pub from_tau: f64,
}

/// Relative round-off margin of the tau comparisons (as the speed histogram's `from_tau`).
fn margin(x: f64) -> f64 {
    1e-9 * x.abs().max(1.0)
}

/// One open origin of an MD trajectory.
#[derive(Clone, Debug, PartialEq)]
struct Origin {
    /// Measured tau (E 36) of its sample.
    tau: f64,
    /// Index of its sample in the trajectory.
    sample: u64,
    /// `w` of every particle at the origin, `N x d`.
    w: Vec<f64>,
}

/// The VACF accumulator of one MD trajectory (one unit): the open origins with their
/// particles' `w`, and per lag the sums of the `/vacf` layout. Lags are sample distances from
/// the origin; MD's tau is measured, so the number of lags an origin reaches varies and the
/// per-lag vectors grow as needed. At most `floor(window_tau / origins_every_tau) + 2` origins
/// are open at once (a sample opens at most one; `+ 1` on a grid finer than the origins'
/// spacing), each `N x d` floats; closed origins' buffers are reused.
#[derive(Clone, Debug)]
pub struct MdVacf {
    /// Index `k` of the next origin to open, at `tau >= from_tau + k origins_every_tau`.
    next: u64,
    open: Vec<Origin>,
    /// Buffers of closed origins (not saved in checkpoints).
    free: Vec<Vec<f64>>,
    /// The sample's velocity components (scratch of [`MdVacf::add_frame`]).
    scratch: Vec<f64>,
    /// Per lag, the sum over origins of the mean `w(tau0 + s) . w(tau0)`.
    pub value: Vec<f64>,
    /// Per lag, the sum over origins of `tau - tau0`.
    pub lag_tau: Vec<f64>,
    /// Per lag, the origins that reached it.
    pub origins: Vec<f64>,
}

impl Default for MdVacf {
    fn default() -> Self {
        MdVacf::new()
    }
}

impl MdVacf {
    /// No origin opened yet.
    pub fn new() -> Self {
        MdVacf {
            next: 0,
            open: Vec::new(),
            free: Vec::new(),
            scratch: Vec::new(),
            value: Vec::new(),
            lag_tau: Vec::new(),
            origins: Vec::new(),
        }
    }

    /// Adds the sample `sample` at measured `tau` whose particles' velocities (any common unit)
    /// are `velocities`, `d` numbers each, with the frame's kinetic temperature in those units
    /// `temperature = <|v - u|^2>/d` (`m = 1`; the MD box's total momentum is zero, so `u = 0`
    /// up to round-off and `w = v / sqrt(T/m)` is the peculiar velocity scaled). Closes the
    /// origins past the window, opens one if due, then adds `w . w(tau0)` of every open one.
    pub fn add_sample(
        &mut self,
        spec: &MdVacfSpec,
        tau: f64,
        sample: u64,
        velocities: &[f64],
        temperature: f64,
    ) {
        if !(temperature > 0.0 && temperature.is_finite()) || velocities.is_empty() {
            // A gas at rest has no thermal speed: no w (the `at_rest` end).
            return;
        }
        let window = spec.window_tau + margin(spec.window_tau);
        let mut kept = Vec::with_capacity(self.open.len());
        for o in self.open.drain(..) {
            if tau - o.tau <= window {
                kept.push(o);
            } else {
                self.free.push(o.w);
            }
        }
        self.open = kept;
        let target = |k: u64| spec.from_tau + k as f64 * spec.origins_every_tau;
        let inv = 1.0 / temperature.sqrt();
        if tau >= target(self.next) - margin(target(self.next)) {
            let mut w = self.free.pop().unwrap_or_default();
            w.clear();
            w.extend(velocities.iter().map(|v| v * inv));
            self.open.push(Origin { tau, sample, w });
            while tau >= target(self.next) - margin(target(self.next)) {
                self.next += 1;
            }
        }
        for o in &self.open {
            let lag = (sample - o.sample) as usize;
            if self.value.len() <= lag {
                self.value.resize(lag + 1, 0.0);
                self.lag_tau.resize(lag + 1, 0.0);
                self.origins.resize(lag + 1, 0.0);
            }
            let dot: f64 = velocities
                .iter()
                .zip(&o.w)
                .map(|(v, w0)| v * inv * w0)
                .sum();
            self.value[lag] += dot;
            self.lag_tau[lag] += tau - o.tau;
            self.origins[lag] += 1.0;
        }
    }

    /// [`MdVacf::add_sample`] for a frame's velocity vectors.
    pub fn add_frame<V: haff_md::Vector>(
        &mut self,
        spec: &MdVacfSpec,
        tau: f64,
        sample: u64,
        velocities: &[V],
        temperature: f64,
    ) {
        let mut c = std::mem::take(&mut self.scratch);
        c.clear();
        for v in velocities {
            c.extend((0..V::D).map(|k| v.get(k)));
        }
        self.add_sample(spec, tau, sample, &c, temperature);
        self.scratch = c;
    }

    /// `/vacf/value`: the per-lag sums over origins of the mean over the `n_particles`
    /// particles (`value` holds sums over the particles).
    pub fn finish_value(&self, n_particles: usize) -> Vec<f64> {
        let n = n_particles.max(1) as f64;
        self.value.iter().map(|x| x / n).collect()
    }

    /// Whether the open origins fit `n x d` numbers each (a checkpoint of another scene does
    /// not).
    pub fn fits(&self, nd: usize) -> bool {
        self.open.iter().all(|o| o.w.len() == nd)
            && self.lag_tau.len() == self.value.len()
            && self.origins.len() == self.value.len()
    }

    /// Appends the state to a checkpoint.
    pub fn encode(&self, e: &mut crate::checkpoint::Enc) {
        e.u64(self.next);
        e.u64(self.open.len() as u64);
        for o in &self.open {
            e.f64(o.tau);
            e.u64(o.sample);
            e.f64s(&o.w);
        }
        e.f64s(&self.value);
        e.f64s(&self.lag_tau);
        e.f64s(&self.origins);
    }

    /// Reads what [`MdVacf::encode`] wrote.
    pub fn decode(d: &mut crate::checkpoint::Dec) -> std::result::Result<MdVacf, String> {
        let next = d.u64()?;
        let count = d.u64()?;
        if count > 1_000_000 {
            return Err(format!("{count} open VACF origins"));
        }
        let mut open = Vec::with_capacity(count as usize);
        for _ in 0..count {
            open.push(Origin {
                tau: d.f64()?,
                sample: d.u64()?,
                w: d.f64s()?,
            });
        }
        Ok(MdVacf {
            next,
            open,
            free: Vec::new(),
            scratch: Vec::new(),
            value: d.f64s()?,
            lag_tau: d.f64s()?,
            origins: d.f64s()?,
        })
    }
}

/// The `free` buffers are scratch: two accumulators with the same origins and sums are equal
/// (what a checkpoint round trip keeps).
impl PartialEq for MdVacf {
    fn eq(&self, o: &MdVacf) -> bool {
        self.next == o.next
            && self.open == o.open
            && self.value == o.value
            && self.lag_tau == o.lag_tau
            && self.origins == o.origins
    }
}
