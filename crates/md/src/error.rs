//! Errors of the engine: every failure a caller can cause, as a value.

/// An error of the event-driven engine.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MdError {
    /// A parameter is outside its allowed range.
    #[error("invalid parameter {name} = {value}: allowed {allowed}")]
    InvalidParameter {
        /// The parameter's name, as in [`crate::MdParams`] (or the method's argument).
        name: &'static str,
        /// Its value, formatted.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The initial configuration could not be built.
    #[error("initialisation failed: {0}")]
    Initialisation(String),
    /// A given configuration ([`crate::Simulation::from_frame`]) has two particles closer than
    /// `sigma (1 - 1e-9)`: the first such pair in id order (smallest `i`, then smallest `j`).
    #[error(
        "particles {i} and {j} overlap: their distance is {distance:.12} sigma (allowed: at \
         least sigma (1 - 1e-9))"
    )]
    Overlap {
        /// The smaller id of the pair.
        i: usize,
        /// The larger id.
        j: usize,
        /// Their distance (minimum image), in sigma.
        distance: f64,
    },
    /// A saved engine state ([`crate::Simulation::load_state`]) cannot be restored.
    #[error("engine state: {0}")]
    State(#[from] StateError),
    /// Inelastic collapse: a particle took part in [`crate::sim::ZERO_TIME_LIMIT`]
    /// consecutive collisions at the same engine time (infinitely many collisions in a finite
    /// time, their intervals below the clock's resolution). The run cannot continue; the TC
    /// model or an elastic threshold prevents it.
    #[error(
        "inelastic collapse: particle {i} collided {count} times in a row at the same time \
         (last partner {j}) at real time {real_time:.6e} (after {collisions_per_particle:.3} \
         collisions per particle); {report}; set the TC model (tc > 0, a contact duration in \
         real time units) or an elastic threshold (elastic_threshold > 0, a normal relative \
         speed in real velocity units) to prevent it"
    )]
    InelasticCollapse {
        /// The particle whose consecutive zero-time collisions hit the limit.
        i: usize,
        /// Its last partner.
        j: usize,
        /// How many consecutive zero-time collisions it had.
        count: u32,
        /// Engine time of the collapse (rescaled units).
        engine_time: f64,
        /// Real time of the collapse (units of `sigma sqrt(m/T(0))`).
        real_time: f64,
        /// Collisions per particle (total / N) when it happened.
        collisions_per_particle: f64,
        /// The last collisions of the gas: who took part, how fast.
        report: CollapseReport,
    },
    /// The run reached the end of what the engine's numbers can hold: the real time or the
    /// cumulative velocity scale passed [`crate::sim::FLOAT_RANGE_LIMIT`] (the real temperature
    /// has fallen by about `1e-600`, or the real time by as much grown). The state is still
    /// finite and consistent; the run must end here.
    #[error(
        "{quantity} passed {limit:e} (ln T = {ln_temperature:.1}, after {collisions_per_particle:.3} \
         collisions per particle): the run cannot go on in 64-bit floats; end it earlier \
         (fewer collisions per particle, or a shorter time)"
    )]
    BeyondFloatRange {
        /// Which quantity.
        quantity: RangeQuantity,
        /// The limit it passed.
        limit: f64,
        /// `ln T_real` then (T in units of T(0)).
        ln_temperature: f64,
        /// Collisions per particle then.
        collisions_per_particle: f64,
    },
    /// The event loop ran without progress: too many consecutive events at one engine time
    /// (of any particles), or too many events without a single collision.
    #[error(
        "event loop without progress: {events} consecutive events {what} (last event of \
         particle {i}, engine time {engine_time:e}); an overlapping configuration or a \
         collapse the per-particle detector did not catch"
    )]
    NoProgress {
        /// Number of events without progress.
        events: u64,
        /// What did not progress: "at the same time" or "without a collision".
        what: &'static str,
        /// The last particle involved.
        i: usize,
        /// The engine time of the last event.
        engine_time: f64,
    },
}

/// Why a saved engine state was refused ([`crate::Simulation::load_state`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StateError {
    /// Reading or writing the bytes failed (the operating system's message).
    #[error("i/o error: {0}")]
    Io(String),
    /// The bytes do not start with the state's magic number: not an engine state.
    #[error("not a haff MD engine state (the first bytes are {found:?}, expected {expected:?})")]
    Magic {
        /// The first bytes found.
        found: Vec<u8>,
        /// The magic number.
        expected: &'static [u8],
    },
    /// A header field does not match what the caller restores into.
    #[error("{field} is {found}, expected {expected}")]
    Mismatch {
        /// The header field: `format version`, `dimension`, `queue`.
        field: &'static str,
        /// Its value in the state.
        found: String,
        /// What this build or this call accepts.
        expected: String,
    },
    /// The bytes end inside a field: a truncated file.
    #[error("truncated: the state ends inside {field} (at byte {offset} of {len})")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Where it ended.
        offset: usize,
        /// The bytes available.
        len: usize,
    },
    /// The checksum over the state does not match: the bytes were changed.
    #[error("checksum mismatch (stored {stored:016x}, computed {computed:016x}): the bytes were altered")]
    Checksum {
        /// The checksum stored at the end.
        stored: u64,
        /// The checksum of the bytes read.
        computed: u64,
    },
    /// A field holds a value the engine cannot hold (an index out of range, a broken cell
    /// list, a NaN time, trailing bytes).
    #[error("{field}: {why}")]
    Inconsistent {
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        why: String,
    },
}

/// What is about to leave the float range in [`MdError::BeyondFloatRange`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RangeQuantity {
    /// The real time (units of `sigma sqrt(m/T(0))`).
    RealTime,
    /// The cumulative velocity scale `S = v_engine / v_real = sqrt(T_engine / T_real)`.
    VelocityScale,
}

impl std::fmt::Display for RangeQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RangeQuantity::RealTime => "the real time",
            RangeQuantity::VelocityScale => "the velocity scale sqrt(T_engine / T_real)",
        })
    }
}

/// What the last collisions before an inelastic collapse looked like.
#[derive(Clone, Debug, PartialEq)]
pub struct CollapseReport {
    /// How many of the last collisions of the gas the report covers.
    pub collisions: usize,
    /// The distinct particles that took part in them (ids, ascending; at most 16 listed).
    pub particles: Vec<usize>,
    /// Whether more than the listed particles took part.
    pub more_particles: bool,
    /// Real time spanned by those collisions (units of `sigma sqrt(m/T(0))`).
    pub real_span: f64,
    /// Their rate over the whole gas's Enskog collision rate at its current temperature,
    /// `(N/2) g_e nu0(T)` ((E 35) with the contact value (E 45)); `None` when they all happened
    /// at the same time (a rate beyond the clock's resolution).
    pub rate_over_enskog: Option<f64>,
}

impl std::fmt::Display for CollapseReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ids: Vec<String> = self.particles.iter().map(|p| p.to_string()).collect();
        write!(
            f,
            "the last {} collisions of the gas involved only particles {}{} within a real time \
             of {:.3e}",
            self.collisions,
            ids.join(", "),
            if self.more_particles { ", ..." } else { "" },
            self.real_span
        )?;
        match self.rate_over_enskog {
            Some(r) => write!(f, ", {r:.3e} times the Enskog collision rate of the gas"),
            None => write!(
                f,
                ", all at the same time (a rate beyond the clock's resolution)"
            ),
        }
    }
}

impl MdError {
    /// Shorthand for [`MdError::InvalidParameter`].
    pub(crate) fn invalid(
        name: &'static str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> MdError {
        MdError::InvalidParameter {
            name,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
