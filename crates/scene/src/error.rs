//! The scene layer's error: what failed, with the context it failed in (the file, the alpha,
//! the trajectory), printed outermost first as `context: cause`.

use std::fmt::Display;

/// An error of a scene run.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// An error with the context it happened in.
    #[error("{context}: {source}")]
    Context {
        /// What was being done.
        context: String,
        /// Why it failed.
        #[source]
        source: Box<SceneError>,
    },
    /// The MD engine refused or failed.
    #[error(transparent)]
    Md(#[from] haff_md::MdError),
    /// The DSMC engine refused or failed.
    #[error(transparent)]
    Dsmc(#[from] haff_dsmc::DsmcError),
    /// Rough-particle parameters out of range (checked before a run; kept for the theory's
    /// own check).
    #[error(transparent)]
    Rough(#[from] haff_theory::rough::RoughError),
    /// Writing or reading an HDF5 (H5MD) file failed.
    #[error(transparent)]
    H5md(#[from] haff_io::h5md::H5mdError),
    /// A config problem.
    #[error(transparent)]
    Config(#[from] haff_io::config::ConfigError),
    /// A file-system operation failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Encoding or decoding JSON failed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Anything else, in words (what was wrong and what is allowed).
    #[error("{0}")]
    Message(String),
}

impl SceneError {
    /// The innermost cause, below every context.
    pub fn root(&self) -> &SceneError {
        match self {
            SceneError::Context { source, .. } => source.root(),
            other => other,
        }
    }
}

/// The scene layer's result.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;

/// Adds context to an error, as `anyhow::Context` does, keeping the typed cause.
pub trait Context<T> {
    /// Wraps the error with `context`.
    fn context<C: Display>(self, context: C) -> Result<T>;
    /// Wraps the error with the context `f` builds (only on error).
    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T>;
}

impl<T, E: Into<SceneError>> Context<T> for std::result::Result<T, E> {
    fn context<C: Display>(self, context: C) -> Result<T> {
        self.map_err(|e| SceneError::Context {
            context: context.to_string(),
            source: Box::new(e.into()),
        })
    }

    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.map_err(|e| SceneError::Context {
            context: f().to_string(),
            source: Box::new(e.into()),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context<C: Display>(self, context: C) -> Result<T> {
        self.ok_or_else(|| SceneError::Message(context.to_string()))
    }

    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.ok_or_else(|| SceneError::Message(f().to_string()))
    }
}

/// Returns early with a [`SceneError::Message`] (as `bail!`).
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::SceneError::Message(format!($($arg)*)))
    };
}
