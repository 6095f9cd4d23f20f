//! The statistics toolkit (means, standard errors, least-squares lines, chi-squared and
//! Student-t tails, the normal quantile) lives in `haff-numerics`, shared with the DSMC engine
//! and the scene layer; re-exported here so the analysis modules keep saying `stats::`.

pub use haff_numerics::stats::*;
