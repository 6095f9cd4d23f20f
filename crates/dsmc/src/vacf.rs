//! The velocity autocorrelation of the tagged particles in a prescribed bath (`[output.vacf]`):
//! the recording side of the Green–Kubo estimator of `D*`.
//!
//! With `w = v / sqrt(T_H(t)/m)` (the particle's velocity in units of the bath's thermal speed
//! at that instant, Haff's law (E 9); the bath is at rest) one has exactly `dl/dtau = w` for the
//! reduced length and time of docs/physics.md (E 36), so for the process stationary in `tau`
//! `<|Delta l|^2>(S) = 2 int_0^S (S - s) C(s) ds`, `C(s) = <w(tau0 + s) . w(tau0)>`, and (E 38)
//! gives `D*_GK = (4/d^2) int_0^inf C(s) ds` (dimensionless; `C(0) = <|w|^2> = d T/T_H`).
//!
//! The schedule is fixed before the run from the exact sampling times: origin `k` opens at the
//! first sample with `tau >= from_tau + k origins_every_tau` (a sample opens at most one
//! origin: later `k` that fall on the same sample are skipped) and stays open for the samples
//! with `tau - tau_origin <= window_tau` (both comparisons with a relative round-off margin of
//! 1e-9). Each particle keeps the `w` of its open origins in a ring of [`VacfSchedule::slots`]
//! slots (origin `o` in slot `o mod slots`: the open origins are consecutive and never more
//! than `slots`, so a slot is free when reused). Per replica and lag the engine sums
//! `w(tau0 + s) . w(tau0)` over the replica's particles and the origins; [`VacfSums`] divides by
//! the replica's size at the end. The origins per lag and their lags in tau are the same for
//! every replica (the sampling times are exact) and come from the schedule.

use crate::error::DsmcError;

/// `[output.vacf]` for [`crate::sim::Simulation::with_vacf`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VacfParams {
    /// Longest lag, tau of (E 36), finite and `> 0`.
    pub window_tau: f64,
    /// Spacing of the origins, tau, finite and `> 0`.
    pub origins_every_tau: f64,
    /// First origin, tau, finite and `>= 0`.
    pub from_tau: f64,
}

/// Marks a sample that opens no origin in [`VacfSchedule::opens`].
pub(crate) const NO_ORIGIN: u32 = u32::MAX;

/// The run's origins and lags, fixed by the sampling times (module docs).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct VacfSchedule {
    /// `1 / (k_s sqrt(T_H(t_s)/m))` per sample: `w = (k_s v) x factor` (engine docs, "Exact
    /// scaling": `k_s v` is exact and of order 1).
    pub factors: Vec<f64>,
    /// The slot of the origin sample `s` opens, or [`NO_ORIGIN`].
    pub opens: Vec<u32>,
    /// `pairs[pairs_at[s]..pairs_at[s + 1]]`: (slot, lag) of every origin open at sample `s`
    /// (the one it opens included, at lag 0).
    pub pairs_at: Vec<usize>,
    /// See [`VacfSchedule::pairs_at`].
    pub pairs: Vec<(u32, u32)>,
    /// Origins open at once at most (the ring's size per particle).
    pub slots: usize,
    /// Lags: 1 + the largest sample distance of a lag inside the window.
    pub lags: usize,
    /// Per lag, the number of origins that reached it.
    pub origins: Vec<f64>,
    /// Per lag, the sum over those origins of `tau - tau_origin`.
    pub lag_tau: Vec<f64>,
}

fn invalid(name: &'static str, value: f64, allowed: &str) -> DsmcError {
    DsmcError::InvalidParameter {
        name,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

impl VacfSchedule {
    /// The schedule of `p` on the samples at reduced times `taus` (increasing), with the
    /// factors `factors` (one per sample). Refuses keys out of range and a `from_tau` at or past
    /// the last sample (no origin would open).
    pub fn new(p: &VacfParams, taus: &[f64], factors: Vec<f64>) -> Result<Self, DsmcError> {
        if !(p.window_tau.is_finite() && p.window_tau > 0.0) {
            return Err(invalid(
                "vacf.window_tau",
                p.window_tau,
                "a finite number > 0",
            ));
        }
        if !(p.origins_every_tau.is_finite() && p.origins_every_tau > 0.0) {
            return Err(invalid(
                "vacf.origins_every_tau",
                p.origins_every_tau,
                "a finite number > 0",
            ));
        }
        let last = taus.last().copied().unwrap_or(0.0);
        if !(p.from_tau.is_finite() && p.from_tau >= 0.0 && p.from_tau <= last) {
            return Err(invalid(
                "vacf.from_tau",
                p.from_tau,
                &format!("0 <= from_tau <= the last sample's tau ({last})"),
            ));
        }
        let margin = |x: f64| 1e-9 * x.abs().max(1.0);
        // Origin samples, in order.
        let mut origin_samples = Vec::new();
        let mut k = 0u64;
        for (s, &tau) in taus.iter().enumerate() {
            let target = p.from_tau + k as f64 * p.origins_every_tau;
            if tau >= target - margin(target) {
                origin_samples.push(s);
                // Skip every later k that this sample already passes.
                while {
                    let t = p.from_tau + k as f64 * p.origins_every_tau;
                    tau >= t - margin(t)
                } {
                    k += 1;
                }
            }
        }
        let window = p.window_tau + margin(p.window_tau);
        // Last sample (exclusive) of each origin.
        let ends: Vec<usize> = origin_samples
            .iter()
            .map(|&so| {
                let lim = taus[so] + window;
                so + taus[so..].partition_point(|&t| t <= lim)
            })
            .collect();
        let lags = origin_samples
            .iter()
            .zip(&ends)
            .map(|(&so, &e)| e - so)
            .max()
            .unwrap_or(1);
        // Open origins at each sample: [lo, hi) of the origin list (ends are non-decreasing).
        let n = taus.len();
        let mut opens = vec![NO_ORIGIN; n];
        let mut pairs_at = Vec::with_capacity(n + 1);
        let mut pairs = Vec::new();
        let mut slots = 1;
        let (mut lo, mut hi) = (0usize, 0usize);
        for s in 0..n {
            while hi < origin_samples.len() && origin_samples[hi] <= s {
                hi += 1;
            }
            while lo < hi && ends[lo] <= s {
                lo += 1;
            }
            slots = slots.max(hi - lo);
        }
        let (mut lo, mut hi) = (0usize, 0usize);
        let mut origins = vec![0.0; lags];
        let mut lag_tau = vec![0.0; lags];
        for s in 0..n {
            pairs_at.push(pairs.len());
            while hi < origin_samples.len() && origin_samples[hi] <= s {
                if origin_samples[hi] == s {
                    opens[s] = (hi % slots) as u32;
                }
                hi += 1;
            }
            while lo < hi && ends[lo] <= s {
                lo += 1;
            }
            for o in lo..hi {
                let lag = s - origin_samples[o];
                pairs.push(((o % slots) as u32, lag as u32));
                origins[lag] += 1.0;
                lag_tau[lag] += taus[s] - taus[origin_samples[o]];
            }
        }
        pairs_at.push(pairs.len());
        Ok(VacfSchedule {
            factors,
            opens,
            pairs_at,
            pairs,
            slots,
            lags,
            origins,
            lag_tau,
        })
    }

    /// The (slot, lag) pairs of sample `s`.
    #[inline]
    pub fn pairs(&self, s: usize) -> &[(u32, u32)] {
        &self.pairs[self.pairs_at[s]..self.pairs_at[s + 1]]
    }

    /// Bytes of the per-particle rings of `n_particles` particles in dimension `d` (the
    /// schedule's own arrays are `O(samples x slots)` and not counted).
    pub fn ring_bytes(&self, n_particles: usize, d: usize) -> u64 {
        (n_particles as u64)
            .saturating_mul(self.slots as u64)
            .saturating_mul(d as u64)
            .saturating_mul(8)
    }
}

/// The velocity autocorrelation of a finished run (layout of `/vacf`, docs/config.md).
#[derive(Clone, Debug, PartialEq)]
pub struct VacfSums {
    /// Lags per replica.
    pub lags: usize,
    /// Per replica `j` and lag `l` (index `j * lags + l`): the sum over the origins that reached
    /// lag `l` of the mean over the replica's particles of `w(tau0 + s_l) . w(tau0)`.
    pub value: Vec<f64>,
    /// Per lag, the sum over those origins of their lag in tau (the same for every replica).
    pub lag_tau: Vec<f64>,
    /// Per lag, the number of origins that reached it (the same for every replica).
    pub origins: Vec<f64>,
    /// Origins open at once at most (the ring size per particle).
    pub slots: usize,
}
