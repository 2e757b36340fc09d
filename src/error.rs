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
    /// A command-line flag given a value that cannot be used: "`--flag`: value …: why".
    #[error("{flag}: {message}")]
    Usage { flag: String, message: String },
    /// A name that is none of the known ones (a controller, a manoeuvre, a weighting, a limit).
    #[error("unknown {what} `{name}` (known: {known})")]
    Unknown {
        what: &'static str,
        name: String,
        known: String,
    },
    /// A results or sweep file, or a folder of them, that cannot be used as it is.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    /// The GPU could not do what was asked (a [`crate::gpu::GpuError`]).
    #[error("GPU: {0}")]
    Gpu(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// Standard output could not be written (a closed pipe among others).
    #[error("standard output: {0}")]
    Stdout(#[from] std::io::Error),
    /// A value that cannot be written as JSON.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// What was being done when `source` went wrong ("writing the trace to out.parquet").
    #[error("{context}")]
    Context {
        context: String,
        #[source]
        source: Box<HevxError>,
    },
    /// The GPU sweep and the CPU reference disagree beyond what parity allows.
    #[error("the GPU and the CPU reference disagree: {0}")]
    Parity(String),
    /// A model or control parameter given a value it cannot take: "`key` = value: why".
    #[error("`{key}` = {value}: {message}")]
    Parameter {
        /// The parameter's key as the user wrote it (`rules.soc_low`, `air_rate_max_kg_s2`).
        key: String,
        /// The value as given (or as shown by [`crate::check::show`]).
        value: String,
        message: String,
    },
    /// A Pareto objective, filter or column expression that cannot be used: "what: why".
    #[error("{what}: {message}")]
    Expression { what: String, message: String },
    /// A backend that cannot evaluate what was asked (a controller it lacks, a cycle too long
    /// for the adapter's limits, a probe that made no progress): "backend: why".
    #[error("{backend}: {message}")]
    Backend {
        /// `GPU` or `CPU`.
        backend: &'static str,
        message: String,
    },
    /// Result folders that cannot be merged into one table, said with the folders at fault.
    #[error("{0}; refusing to merge")]
    Merge(String),
    /// A plot that could not be drawn.
    #[error("drawing the plot: {0}")]
    Plot(String),
    /// A table operation that Polars refused.
    #[error("Polars: {0}")]
    Polars(#[from] polars::error::PolarsError),
    /// A value that cannot be written as TOML.
    #[error("TOML: {0}")]
    Toml(#[from] toml::ser::Error),
}

pub type Result<T, E = HevxError> = std::result::Result<T, E>;

/// Says what was being done when an error occurred: [`HevxError::Context`] around it.
pub trait Context<T> {
    fn with_context<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<HevxError>> Context<T> for std::result::Result<T, E> {
    fn with_context<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| HevxError::Context {
            context: f().into(),
            source: Box::new(e.into()),
        })
    }
}

/// A results or sweep file that cannot be used as it is: its path and why.
pub fn file_error(path: &std::path::Path, message: impl Into<String>) -> HevxError {
    HevxError::File {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// A command-line error: `flag` and what is wrong with its value.
pub fn usage(flag: &str, message: impl Into<String>) -> HevxError {
    HevxError::Usage {
        flag: flag.into(),
        message: message.into(),
    }
}

impl HevxError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        HevxError::Io {
            path: path.into(),
            source,
        }
    }
}

/// The message of `e` and of each error in its source chain, joined by ": ", each cause
/// printed once. A variant such as [`HevxError::Io`] already shows its source in its own
/// message ("path: No such file or directory"), so a cause whose text the message so far
/// already ends with is not repeated (anyhow's `{:#}` would print it twice).
pub fn chain_message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !text.is_empty() && !out.ends_with(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

/// True when `e` or an error in its source chain is an I/O error of kind `BrokenPipe`: the
/// reader of standard output has gone (`hevx cycles | head -1`), which is not a failure.
pub fn is_broken_pipe(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut cause = Some(e);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            if io.kind() == std::io::ErrorKind::BrokenPipe {
                return true;
            }
        }
        if let Some(HevxError::Io { source, .. }) = c.downcast_ref::<HevxError>() {
            if source.kind() == std::io::ErrorKind::BrokenPipe {
                return true;
            }
        }
        cause = c.source();
    }
    false
}

/// `println!` that returns the write's error instead of panicking, so that a closed pipe on
/// standard output ends a command through its error path ([`is_broken_pipe`]) rather than a
/// panic. Use as `outln!("…", …)?;`.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_cause_prints_once() {
        let e = HevxError::io(
            "out/p.parquet",
            std::io::Error::from_raw_os_error(28), // ENOSPC
        );
        let any = anyhow::Error::new(e).context("writing the trace to out/p.parquet");
        let msg = chain_message(any.as_ref());
        assert_eq!(msg.matches("No space left on device").count(), 1, "{msg}");
        assert!(
            msg.starts_with("writing the trace to out/p.parquet: out/p.parquet: "),
            "{msg}"
        );
        // anyhow's alternate form repeats the OS error: the reason for this function.
        assert_eq!(format!("{any:#}").matches("No space left").count(), 2);
    }

    #[test]
    fn broken_pipe_is_found_in_the_chain() {
        let e = HevxError::io("-", std::io::Error::from(std::io::ErrorKind::BrokenPipe));
        let any = anyhow::Error::new(e).context("printing");
        assert!(is_broken_pipe(any.as_ref()));
        let direct = anyhow::Error::new(std::io::Error::from(std::io::ErrorKind::BrokenPipe));
        assert!(is_broken_pipe(direct.as_ref()));
        let other = anyhow::Error::new(std::io::Error::from(std::io::ErrorKind::NotFound));
        assert!(!is_broken_pipe(other.as_ref()));
    }
}
