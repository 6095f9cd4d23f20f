//! DSMC of the Boltzmann–Lorentz equation: tagged particles that do not see each other, each
//! colliding with partners drawn from a prescribed homogeneous-cooling-state bath at the Haff
//! temperature (J. J. Brey, M. J. Ruiz-Montero, D. Cubero, R. García-Rojo, "Self-diffusion in
//! freely evolving granular gases", Phys. Fluids 12, 876 (2000), Sec. III). Equation numbers
//! `(E n)` refer to that paper; the formulas live in `haff_theory`, each citing its equation.
//!
//! - [`bath`]: the bath distribution (first Sonine (E 11), clipped, or Maxwellian) and its exact
//!   samplers;
//! - [`kernel`]: the collision kernel, the impact-direction sampler and the units;
//! - `engine`: the exact event-driven two-stream thinning scheme, its exact variant with a
//!   majorant refreshed at fixed intervals, and the paper's time-stepped DSMC (O(dt) step
//!   error), documented there;
//! - [`sim`]: a run for one `alpha`, its samples and the fitted `D*` (MSD (E 38) or sine decay
//!   (E 41)-(E 42));
//! - [`fit`]: least-squares estimators; [`mod@bench`]: throughput measurement;
//! - [`tracer`]: the tagged particles' stationary temperature and collision rate in closed form
//!   (for checking runs);
//! - [`hcs_gas`]: no prescribed bath (`bath = "hcs"`): a nonlinear homogeneous DSMC of the
//!   inelastic gas itself, every particle tagged, so the bath is the true HCS (Bird-type
//!   collisions with an exact majorant in scaled variables; algorithm, exactness and units in
//!   its documentation).
//!
//! # Scheme (detailed in the `engine` module)
//! Exact event-driven thinning, no time step: a tagged particle of velocity `v` collides at the
//! rate density `n sigma^(d-1) Omega_d |v - v1| f_t(v1)`. Candidates come from two Poisson
//! streams dominating it through `|v - v1| <= |v| + |v1|`: stream A at rate `C |v|` with
//! `v1 ~ f_t`, stream B at rate `C <|v1|>_t` with `v1` from the speed-biased bath
//! `|v1| f_t / <|v1|>_t` (its rate falls with the Haff temperature, so its own points are
//! thinned with the rate at the previous point); a candidate is a collision with probability
//! `|v - v1| / (|v| + |v1|)`, partner drawn at the candidate's time. This is the
//! Boltzmann–Lorentz dynamics exactly for any collision count between samples. An exact
//! variant with the majorant refreshed at fixed intervals ([`Scheme::Refreshed`]) exists for
//! checks, and the paper's time-stepped DSMC ([`Scheme::FixedStep`]: free flight for a step,
//! then at most one collision with a probability per step; O(dt) step error) for measuring the
//! step error of the method the paper used.
//!
//! # Range and invariants
//! `0 <= alpha <= 1`, any `N >= 1`, runs down to a bath temperature `e^-1300 T(0)` (squares are
//! taken of exactly rescaled velocities, so nothing underflows; the files carry `ln T`), any
//! refresh interval of the refreshed scheme, `0 < time_step <= 1` of the fixed-step one;
//! everything else is refused with a typed [`DsmcError`] before any
//! work. What a caller (e.g. a stress harness) can assert about a run, with its statistical
//! tolerance, is listed in the [`sim`] module documentation.
//!
//! # Units
//! `sigma = m = T(0) = 1`, `k_B = 1`; the bath number density is chosen so that the mean free
//! path `lambda = <|v|>_M / nu0` is one diameter (`n = 1/(sqrt 2 pi)` for spheres,
//! `1/(2 sqrt 2)` for disks). Results in the reduced variables `tau`, `l` (E 36) do not depend on
//! that choice. Times are in `sigma sqrt(m/T(0))`.
#![deny(missing_docs)]

pub mod bath;
pub mod bench;
mod engine;
pub mod error;
pub mod fit;
pub mod hcs_gas;
pub mod kernel;
pub mod rng;
pub mod sim;
pub mod tracer;
pub mod vacf;

/// Factor on every free-flight displacement of the tagged particles (and of the gas of
/// [`hcs_gas`]): 1 (exact) unless the `planted-bias-1pct` cargo feature is on. That feature
/// exists only for the demonstration of issue 13 that every physics test of `D*` fails on a
/// planted 1 % bias (`scripts/planted_bias`): it multiplies each displacement by `sqrt(1.01)`.
/// Positions do not enter the collisions of either DSMC, so the dynamics is unchanged and the
/// particles diffuse with `1.01 D`: the MSD (E 38) grows 1 % faster and the sine mode (E 41)
/// decays 1 % faster. Never enable it for a run.
#[cfg(feature = "planted-bias-1pct")]
pub(crate) const DISPLACEMENT_SCALE: f64 = 1.004_987_562_112_089; // sqrt(1.01)
/// Factor on every free-flight displacement: exactly 1 (see the `planted-bias-1pct` feature).
#[cfg(not(feature = "planted-bias-1pct"))]
pub(crate) const DISPLACEMENT_SCALE: f64 = 1.0;

pub use bath::{Bath, BathKind};
pub use error::DsmcError;
pub use fit::Estimate;
pub use kernel::{impact, impact_factor, inverse_power_of_two, mean_free_path, Units};
pub use sim::{
    check_run_tau, estimated_peak_bytes, ln_bath_temperature, Method, Observables, Outcome, Params,
    Sample, Scheme, Simulation, SineGeometry, BLOCK_SIZE, COLLISION_RATE_BIAS_BOUND,
    MAX_FIXED_TIME_STEP, MAX_PARTICLE_STEPS, MAX_STEPS, MIN_LN_TEMPERATURE, PASS_SAMPLES,
    TEMPERATURE_RATIO_BIAS_BOUND,
};
