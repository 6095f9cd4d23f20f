//! Event-driven molecular dynamics (EDMD) of smooth inelastic hard disks
//! (`d = 2`) and spheres (`d = 3`) in a periodic box, for the freely cooling
//! granular gas of J. J. Brey et al., Phys. Fluids 12, 876 (2000), Sec. IV.
//!
//! - [`Simulation`]: the engine (algorithm and units in its module docs, [`sim`]).
//! - [`MdParams`]: parameters and their ranges; [`params::Mixture`] for several species
//!   (masses, diameters, the restitution of unlike pairs).
//! - [`Vector`]: the single place that knows the dimension (`DVec2`, `DVec3`).
//! - [`EventQueue`]: the event calendar: [`BlockQueue`] (blocks of 16 particles under a
//!   winner tree, the default [`FastQueue`]), [`HeapQueue`] (indexed 4-ary
//!   heap) or [`ReferenceQueue`] (`priority-queue` crate), all giving the same event
//!   sequence.
//! - [`EventObserver`]: read-only hooks on events; [`NoObserver`] costs nothing.
//! - [`mod@bench`]: the throughput benchmark behind `haff bench`.
//!
//! Units: `sigma = m = k_B = 1`, `T(0) = 1`, time in `sigma sqrt(m/T(0))`.
//!
//! ```
//! use haff_md::{MdParams, NoObserver, Simulation, Stop};
//! use rand::SeedableRng;
//! use rand_xoshiro::Xoshiro256PlusPlus;
//!
//! let params = MdParams { n_particles: 500, packing_fraction: 0.05, ..MdParams::default() };
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
//! let mut sim: Simulation<glam::DVec2> = Simulation::new(&params, &mut rng)?;
//! sim.equilibrate(10.0)?;          // elastic run, then the origin of time
//! sim.set_alpha(0.9)?;
//! sim.advance(Stop::at_collisions(5_000), &mut NoObserver)?;
//! assert!(sim.temperature() < 1.0);
//! # Ok::<(), haff_md::MdError>(())
//! ```

#![deny(missing_docs)]

pub mod bench;
pub mod error;
mod memory;
pub mod observables;
pub mod observer;
pub mod order;
pub mod params;
pub mod queue;
pub mod sim;
pub mod state;
pub mod vector;

pub use error::{CollapseReport, MdError, RangeQuantity, StateError};
pub use glam::{DVec2, DVec3};
pub use observer::{
    CollisionRecord, CrossingRecord, EventObserver, NoObserver, RescaleRecord, Stop, StopReason,
};
pub use params::Geometry;
pub use params::{MdParams, DEFAULT_RESCALE_BELOW, SIGMA};
pub use queue::{BlockQueue, EventQueue, FastQueue, HeapQueue, ReferenceQueue};
pub use rand_xoshiro::Xoshiro256PlusPlus;
pub use sim::{
    contact_time, estimated_peak_bytes, EventCounts, Roughness, Simulation, Snapshot,
    SpeciesRoughness,
};
pub use vector::Vector;
