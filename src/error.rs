//! Library errors. Every variant carries enough context (file, line or key, value) for the
//! message alone to tell a user what to fix; the CLI wraps them with `anyhow`.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum HevxError {
    /// A drive-cycle CSV that cannot be used.
    #[error("{file}: line {line}: {message}")]
    Cycle {
        file: PathBuf,
        /// 1-based line number in the file (1 is the header); 0 when the whole file is at fault.
        line: usize,
        message: String,
    },
    /// A cycle name that is neither built in nor a file.
    #[error("unknown cycle `{name}`: not a built-in cycle ({known}) and not a .csv file")]
    UnknownCycle { name: String, known: String },
    /// A design file that cannot be used.
    #[error("{file}: key `{key}`: {message}")]
    Design {
        file: PathBuf,
        /// Dotted key, e.g. `engine.displacement_l`.
        key: String,
        message: String,
    },
    /// A file that cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Anything the simulation itself rejects (e.g. an unknown controller name).
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T, E = HevxError> = std::result::Result<T, E>;

impl HevxError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        HevxError::Io {
            path: path.into(),
            source,
        }
    }
}
