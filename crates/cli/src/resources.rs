//! Resource bounds of a scene, checked by `haff check` and `haff run` before anything runs.

/// Most samples one MD trajectory or one DSMC alpha may take. Every sample is written and
/// flushed to its HDF5 file, so a million samples already cost minutes of I/O; a finer grid
/// is a mistake in the config (e.g. `every_tau = 1e-300`), not a study.
pub const MAX_SAMPLES_PER_RUN: u64 = 1_000_000;
