//! The errors of the analysis library. Every error caused by an input file names the file and,
//! where there is one, the HDF5 object (dataset, attribute) involved.

use std::path::PathBuf;

use haff_io::h5md::H5mdError;

/// Errors of reading and analysing haff runs.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// Reading an HDF5 file failed; the message names the file and the object (from
    /// [`haff_io::h5md`]), e.g. `x.h5: dataset /observables/msd/value: not found`.
    #[error(transparent)]
    H5md(Box<H5mdError>),
    /// No input files were given.
    #[error("no input files: give one or more HDF5 files or directories holding *.h5 files")]
    NoInput,
    /// A file system error on an input path.
    #[error("{}: {error}", .path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// A directory given as input holds no `*.h5` file.
    #[error("{}: directory holds no *.h5 files", .path.display())]
    EmptyDirectory {
        /// The directory.
        path: PathBuf,
    },
    /// A file given to `--speed-distribution` holds no speed histogram.
    #[error(
        "{}: group /speed_histogram: not found (the run had no \
         [output.speed_histogram] table; add it to the config and run again)",
        .path.display()
    )]
    NoSpeedHistogram {
        /// The file.
        path: PathBuf,
    },
    /// The run kind of a file cannot be determined.
    #[error(
        "{}: attribute kind of group /parameters: {reason}; not a haff MD or DSMC run file",
        .path.display()
    )]
    UnknownKind {
        /// The file.
        path: PathBuf,
        /// What was found.
        reason: String,
    },
    /// Two files that must come from the same kind of scene do not.
    #[error(transparent)]
    Mismatch(Box<Mismatch>),
    /// The same run appears twice among the inputs.
    #[error(transparent)]
    Duplicate(Box<Duplicate>),
    /// A dataset holds data the analysis cannot use (too short, non-finite, inconsistent).
    #[error("{}: {object}: {reason}", .path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// The HDF5 object, e.g. "dataset /observables/temperature/value".
        object: String,
        /// What is wrong.
        reason: String,
    },
    /// Not enough independent members (trajectories, replicas) or samples for an estimate.
    #[error("alpha = {alpha}: {reason}")]
    Insufficient {
        /// The restitution coefficient of the group.
        alpha: f64,
        /// What is missing.
        reason: String,
    },
    /// An analysis setting is out of range.
    #[error("{name} = {value}: {reason}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: String,
        /// The allowed range.
        reason: String,
    },
}

impl From<H5mdError> for AnalysisError {
    fn from(e: H5mdError) -> Self {
        AnalysisError::H5md(Box::new(e))
    }
}

/// Two files that must come from the same kind of scene do not.
#[derive(Debug, thiserror::Error)]
#[error(
    "{}: {object}: {what} is {value} here but {other_value} in {}; files of different \
     {scope} cannot be analysed together",
    .path.display(), .other.display()
)]
pub struct Mismatch {
    /// The file found to disagree.
    pub path: PathBuf,
    /// The HDF5 object compared, e.g. "attribute dim of group /parameters".
    pub object: String,
    /// The quantity, e.g. "the dimension".
    pub what: String,
    /// Its value in `path`.
    pub value: String,
    /// The first file it was compared with.
    pub other: PathBuf,
    /// Its value there.
    pub other_value: String,
    /// What may not be mixed, e.g. "kinds (MD and DSMC)".
    pub scope: String,
}

/// The same run appears twice among the inputs.
#[derive(Debug, thiserror::Error)]
#[error(
    "{}: {object}: the same {what} as {} ({value}); a run must not be counted twice",
    .path.display(), .other.display()
)]
pub struct Duplicate {
    /// The second file.
    pub path: PathBuf,
    /// The HDF5 object identifying the run.
    pub object: String,
    /// What is duplicated, e.g. "trajectory".
    pub what: String,
    /// The identifying value.
    pub value: String,
    /// The first file.
    pub other: PathBuf,
}

/// Result of this crate.
pub type Result<T> = std::result::Result<T, AnalysisError>;
