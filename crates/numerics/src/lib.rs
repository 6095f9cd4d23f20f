//! Numerics shared by the engines, the scene layer and the analysis, with no dependency on
//! HDF5 or on an engine (so that `haff-dsmc` can use it without pulling in the analysis):
//!
//! - [`stats`]: means, standard errors, least-squares lines and the distributions of the
//!   significance tests;
//! - [`seeding`]: the SplitMix64 mixer and the stable FNV-1a key hash from which every RNG
//!   stream's seed is derived;
//! - [`cpu_time`]: real CPU seconds of the calling thread and of the process;
//! - [`speed_histogram`]: the histogram of the scaled speed `c = v/v0` with its exact power
//!   sums (`[output.speed_histogram]`, every engine).
#![deny(missing_docs)]

pub mod cpu_time;
pub mod seeding;
pub mod speed_histogram;
pub mod stats;
