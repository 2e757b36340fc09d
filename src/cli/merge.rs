//! `hevx merge`: shard folders merged into one results file.

use std::path::{Path, PathBuf};

use crate::error::Result;

/// Merges the sweep folders `dirs` into `out` (see [`crate::sweep::merge`]).
pub fn cmd_merge(dirs: &[PathBuf], out: &Path, allow_partial: bool, json: bool) -> Result<()> {
    let r = crate::sweep::merge(dirs, out, allow_partial)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "{} of {} designs merged into {} ({} shards, {} parts, fingerprint {})",
            r.designs_merged,
            r.designs_total,
            out.display(),
            r.shards,
            r.parts,
            r.fingerprint
        );
    }
    Ok(())
}
