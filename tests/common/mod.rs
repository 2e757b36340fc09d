//! The command-line helpers the sweep tests share: the built `hevx` run in the crate's folder,
//! and input files written into a test's temporary folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The built `hevx`, run in the crate's folder.
pub fn hevx() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hevx"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// `hevx ARGS`, waited for.
pub fn run(args: &[&str]) -> Output {
    hevx().args(args).output().unwrap()
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
