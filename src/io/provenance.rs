//! What built this hevx: its version and the git commit of the source ("unknown" outside a
//! checkout), recorded by `build.rs`. Every results file carries both.

/// hevx's version (Cargo.toml).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit hevx was built from, or "unknown".
pub const COMMIT: &str = env!("HEVX_GIT_COMMIT");

/// "0.1.0 (commit abc…)": the label written into results files and printed by `--version`.
pub fn label() -> String {
    format!("{VERSION} (commit {COMMIT})")
}
