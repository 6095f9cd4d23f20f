//! Errors of the DSMC library.

/// What can go wrong in setting up or analysing a DSMC run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DsmcError {
    /// A parameter is outside its allowed range.
    #[error("{name} = {value}: allowed: {allowed}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The run would cool the bath below the lowest temperature the engine represents
    /// ([`crate::sim::MIN_LN_TEMPERATURE`]).
    #[error(
        "a run to t = {time:.6e} (tau = {tau:.6}) would cool the bath to T = {} T(0) \
         (ln T = {ln_temperature:.3}), below the lowest temperature the DSMC engine represents, \
         {} T(0) (ln T = {ln_limit}); end the run at tau <= {max_tau:.6} (t <= {max_time:.6e})",
        power_of_ten(*.ln_temperature),
        power_of_ten(*.ln_limit)
    )]
    TemperatureBelowRange {
        /// The end of the run (time units `sigma sqrt(m/T(0))`; infinite if beyond the range).
        time: f64,
        /// Its reduced time (E 36).
        tau: f64,
        /// `ln(T/T(0))` of the bath there.
        ln_temperature: f64,
        /// The limit, `ln(T/T(0))`.
        ln_limit: f64,
        /// The longest run the engine accepts, in `tau`.
        max_tau: f64,
        /// The same in time units.
        max_time: f64,
    },
    /// The memory a run needs cannot be allocated.
    #[error(
        "{what}: {bytes} bytes cannot be allocated ({why}); use fewer particles, replicas, \
         sampling times or profile layers"
    )]
    OutOfMemory {
        /// What the memory is for.
        what: String,
        /// Bytes needed.
        bytes: u64,
        /// Why it failed (above the address-space bound, or refused by the allocator).
        why: String,
    },
    /// Too few samples fall in the fit window `tau >= fit_from_tau`.
    #[error(
        "fit window tau >= {fit_from_tau}: {points} sample(s) in it, at least {needed} needed; \
         sample more often, run longer or start the fit earlier"
    )]
    FitWindow {
        /// Start of the window in `tau`.
        fit_from_tau: f64,
        /// Samples in the window.
        points: usize,
        /// Samples needed.
        needed: usize,
    },
    /// A sine amplitude to be fitted is not positive, so its logarithm is undefined.
    #[error(
        "sine amplitude of {which} is {value:.3e} <= 0 at tau = {tau:.3}: ln(amplitude) is \
         undefined; use more particles per replica, fewer replicas or a shorter run"
    )]
    NonPositiveAmplitude {
        /// "all particles" or "replica r".
        which: String,
        /// The reduced time of the sample.
        tau: f64,
        /// The amplitude.
        value: f64,
    },
}

/// `exp(ln_x)` written as `m.mme-N` from its natural logarithm, for numbers beyond the `f64`
/// range (`ln_x = -1500` gives `"3.62e-652"`).
pub fn power_of_ten(ln_x: f64) -> String {
    if !ln_x.is_finite() {
        return format!("exp({ln_x})");
    }
    let log10 = ln_x / std::f64::consts::LN_10;
    let exponent = log10.floor();
    let mantissa = 10f64.powf(log10 - exponent);
    // Rounding the mantissa to 2 decimals may give 10.00.
    let (mantissa, exponent) = if mantissa >= 9.995 {
        (1.0, exponent + 1.0)
    } else {
        (mantissa, exponent)
    };
    format!("{mantissa:.2}e{exponent:.0}")
}

#[cfg(test)]
mod tests {
    #[test]
    fn power_of_ten_formats_beyond_the_f64_range() {
        assert_eq!(super::power_of_ten(-1500.0), "3.62e-652");
        assert_eq!(super::power_of_ten(0.0), "1.00e0");
        assert_eq!(super::power_of_ten(-1300.0), "2.61e-565");
        assert_eq!(super::power_of_ten((1e-300f64).ln()), "1.00e-300");
    }
}
