//! Input and output of haff: scene configs (TOML, validated up front) and run files in the
//! H5MD 1.1 layout of HDF5.
#![deny(missing_docs)]

pub mod config;
pub mod h5md;
pub mod sweep;
