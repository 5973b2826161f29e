//! Errors as values, each with the exit code the command line returns.
//!
//! - [`Error::Input`]: bad input (a scene, an experiment, a curve, a flag).
//!   Names the field and the value. Exit code 2.
//! - [`Error::Instability`]: the integration blew up (NaN, energy growth,
//!   a particle leaving its container, an overlap beyond the limit). Names
//!   step, time, particle and a suggested time step. Exit code 3.
//! - [`Error::Io`] and [`Error::Failed`]: everything else. Exit code 1.

use std::path::PathBuf;

/// Every error granudem reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A field of an input holds a value that cannot be used.
    #[error("invalid input: `{field}` = {value}: {reason}")]
    Input {
        /// Path of the field in the input, e.g. `particles.radius` or `dt`.
        field: String,
        /// The offending value, as the user wrote it.
        value: String,
        /// Why it is refused and, where possible, what to use instead.
        reason: String,
    },
    /// The simulation became unstable and was stopped.
    #[error(
        "simulation unstable at step {step} (t = {time:.6e} s), particle {particle}: {reason}; \
         try dt <= {suggested_dt:.3e} s"
    )]
    Instability {
        step: u64,
        time: f64,
        particle: usize,
        reason: String,
        suggested_dt: f64,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A computation failed for a reason that is not bad input.
    #[error("{0}")]
    Failed(String),
}

impl Error {
    /// Shorthand for [`Error::Input`].
    pub fn input(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Error::Input {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// An input file (a scene, an experiment, a curve) that cannot be read:
    /// bad input, exit code 2, naming the argument and the path.
    pub fn unreadable(argument: &str, path: &std::path::Path, source: std::io::Error) -> Self {
        Error::input(argument, path.display(), format!("cannot be read: {source}"))
    }

    /// The process exit code for this error (2 input, 3 instability, 1 other).
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } => 2,
            Error::Instability { .. } => 3,
            Error::Io { .. } | Error::Failed(_) => 1,
        }
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
