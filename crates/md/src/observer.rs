//! Read-only views of events as they happen, and the stop conditions of a run.
//!
//! An observer is passed to [`crate::Simulation::advance`] generically, so it
//! is monomorphised: with [`NoObserver`] every hook is an empty inline
//! function and the event loop does nothing extra.

/// A collision that has just been carried out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionRecord {
    /// Engine time of the collision (rescaled units, re-based clock).
    pub engine_time: f64,
    /// Real time (units of `sigma sqrt(m/T(0))`).
    pub real_time: f64,
    /// The two particles, `i` the one whose event it was.
    pub i: usize,
    /// The partner.
    pub j: usize,
    /// `|s . g|` before the collision, engine velocity units.
    pub normal_speed: f64,
    /// The restitution coefficient applied (1 when collapse protection made it elastic).
    pub alpha: f64,
    /// Kinetic energy lost, `(m/4)(1 - alpha^2)(s . g)^2` (docs/physics.md), engine units.
    pub energy_loss: f64,
    /// Total collisions so far, this one included.
    pub collisions: u64,
}

/// A particle crossing a cell wall (it moves to the neighbouring cell).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CrossingRecord {
    /// Engine time of the crossing, as its IEEE-754 bits (so the record is `Eq`).
    pub engine_time_bits: u64,
    /// The particle.
    pub i: usize,
    /// The axis crossed, `0..d`.
    pub axis: usize,
    /// `+1` or `-1`: the direction along `axis`.
    pub direction: i32,
}

/// A velocity rescale (see [`crate::Simulation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RescaleRecord {
    /// Real time of the rescale.
    pub real_time: f64,
    /// Engine temperature just before (after removing the centre-of-mass velocity).
    pub engine_temperature_before: f64,
    /// The velocity factor applied, `s = 1 / sqrt(T_engine)`.
    pub factor: f64,
    /// The cumulative velocity scale `S` after it (`v_engine = S v_real`).
    pub cumulative_scale: f64,
    /// `|sum v_i| / sum |v_i|` just before the rescale removed the centre-of-mass velocity:
    /// the momentum drift since the last rescale (zero up to round-off; the rescale hides it
    /// from later momentum checks, so it is reported here).
    pub momentum_ratio_removed: f64,
}

/// Hooks called by the event loop; all default to doing nothing.
pub trait EventObserver {
    /// After each collision (velocities already updated).
    #[inline(always)]
    fn on_collision(&mut self, _record: &CollisionRecord) {}
    /// After each cell crossing.
    #[inline(always)]
    fn on_cell_crossing(&mut self, _record: &CrossingRecord) {}
    /// After each velocity rescale.
    #[inline(always)]
    fn on_rescale(&mut self, _record: &RescaleRecord) {}
}

/// The observer that observes nothing (zero cost).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoObserver;

impl EventObserver for NoObserver {}

impl<O: EventObserver + ?Sized> EventObserver for &mut O {
    #[inline(always)]
    fn on_collision(&mut self, record: &CollisionRecord) {
        (**self).on_collision(record);
    }
    #[inline(always)]
    fn on_cell_crossing(&mut self, record: &CrossingRecord) {
        (**self).on_cell_crossing(record);
    }
    #[inline(always)]
    fn on_rescale(&mut self, record: &RescaleRecord) {
        (**self).on_rescale(record);
    }
}

/// When [`crate::Simulation::advance`] stops: the first limit reached wins.
/// At least one limit must be set.
///
/// A time limit stops the clock exactly at that time (no event at a later
/// time is carried out), so a following sample sees the state at that time.
/// A collision limit stops right after the collision that reaches it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stop {
    /// Total engine time (the sum of all engine-clock intervals since the
    /// start, across re-basings; rescales change its unit, so prefer `real_time`).
    pub engine_time: Option<f64>,
    /// Real time, units of `sigma sqrt(m/T(0))`.
    pub real_time: Option<f64>,
    /// Total number of collisions since the start (or since [`crate::Simulation::equilibrate`]).
    pub collisions: Option<u64>,
}

impl Stop {
    /// Stop at real time `t`.
    pub fn at_real_time(t: f64) -> Stop {
        Stop {
            real_time: Some(t),
            ..Stop::default()
        }
    }
    /// Stop at total engine time `t`.
    pub fn at_engine_time(t: f64) -> Stop {
        Stop {
            engine_time: Some(t),
            ..Stop::default()
        }
    }
    /// Stop when the total collision count reaches `c`.
    pub fn at_collisions(c: u64) -> Stop {
        Stop {
            collisions: Some(c),
            ..Stop::default()
        }
    }
    /// Also stop when the total collision count reaches `c`.
    pub fn or_collisions(self, c: u64) -> Stop {
        Stop {
            collisions: Some(c),
            ..self
        }
    }
    /// Also stop at real time `t`.
    pub fn or_real_time(self, t: f64) -> Stop {
        Stop {
            real_time: Some(t),
            ..self
        }
    }
}

/// Why [`crate::Simulation::advance`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// The real-time limit was reached (the clock stands exactly on it).
    RealTime,
    /// The engine-time limit was reached (the clock stands exactly on it).
    EngineTime,
    /// The collision limit was reached.
    Collisions,
    /// No particle has any future event (all at rest); the clock did not move.
    NoEvents,
}
