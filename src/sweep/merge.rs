//! Merging the parts of a sweep into one Parquet file: only a complete set from one set of
//! inputs — every design of every shard exactly once, each part the one its shard recorded —
//! unless a partial merge is asked for, which then says and records what is missing.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use polars::prelude::*;

use crate::error::{HevxError, Result};

use super::run::{manifests_in, parts, read_manifest, verify_part, Manifest};
use super::shard::Shard;

/// What a merge wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MergeReport {
    pub designs_merged: usize,
    pub designs_total: usize,
    pub shards: usize,
    pub parts: usize,
    /// What is missing (a partial merge), one entry per shard or chunk.
    pub missing: Vec<String>,
    pub fingerprint: String,
    pub out: PathBuf,
}

/// Reads a part (or any Parquet file) with its key-value metadata.
pub fn read_part(path: &Path) -> Result<(DataFrame, BTreeMap<String, String>)> {
    let f = std::fs::File::open(path).map_err(|e| HevxError::io(path, e))?;
    read_parquet(f, path)
}

/// [`read_part`] from a reader (`path` names it in errors).
pub fn read_parquet<R: polars::io::mmap::MmapBytesReader>(
    source: R,
    path: &Path,
) -> Result<(DataFrame, BTreeMap<String, String>)> {
    let bad = |e: PolarsError| {
        crate::error::file_error(path, format!("not a readable Parquet file: {e}"))
    };
    let mut reader = ParquetReader::new(source);
    let meta: BTreeMap<String, String> = reader
        .get_metadata()
        .map_err(bad)?
        .key_value_metadata()
        .iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let df = reader.finish().map_err(bad)?;
    Ok((df, meta))
}

/// Joins the parts of one sweep (one folder holding every shard, or a folder per shard) into
/// one Parquet file sorted by `design_id`. Refuses folders of other sweeps or inputs, a shard
/// given twice, parts that are not the ones their shard recorded, and — unless
/// `allow_partial` — a set that does not cover every design of the sweep.
pub fn merge(dirs: &[PathBuf], out: &Path, allow_partial: bool) -> Result<MergeReport> {
    let found = manifests_of(dirs)?;
    let first = &found[0];
    check_one_sweep(&found)?;
    let by_shard = by_shard(&found)?;
    let collected = collect_parts(&by_shard, &first.manifest)?;
    check_unrecorded_parts(&by_shard, &collected.listed, allow_partial)?;
    let mut all = stack(collected.frames)?;
    let merged = all.height();
    let total = first.manifest.designs_total;
    check_complete(&collected.missing, merged, total, out, allow_partial)?;
    check_no_duplicates(&all, merged)?;
    let meta = merged_metadata(
        &first.manifest,
        &collected.backends,
        &collected.adapters,
        collected.sweep_text,
        merged,
        &collected.missing,
    );
    crate::io::trace::atomic_write(out, |f| {
        let kv = Some(KeyValueMetadata::from_static(meta.clone()));
        ParquetWriter::new(f)
            .with_key_value_metadata(kv)
            .finish(&mut all)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })?;
    Ok(MergeReport {
        designs_merged: merged,
        designs_total: total,
        shards: by_shard.len(),
        parts: collected.listed.len(),
        missing: collected.missing,
        fingerprint: first.manifest.fingerprint.clone(),
        out: out.to_path_buf(),
    })
}

/// A shard manifest given to a merge: the folder it is in, its path, and what it holds.
#[derive(Debug, Clone)]
struct Found {
    dir: PathBuf,
    path: PathBuf,
    manifest: Manifest,
}

/// Every shard manifest of every folder, with the folder it is in; a folder without one, and a
/// manifest reached twice (the same folder given twice), are refused.
fn manifests_of(dirs: &[PathBuf]) -> Result<Vec<Found>> {
    let mut found = Vec::new();
    let mut seen_paths = BTreeSet::new();
    for d in dirs {
        let list = manifests_in(d)?;
        if list.is_empty() {
            return Err(crate::error::file_error(
                d,
                "no shard manifest (manifest-shard-*.json): not the output folder of \
                 `hevx sweep`",
            ));
        }
        for (_, path) in list {
            let canon = std::fs::canonicalize(&path).unwrap_or(path.clone());
            let m = read_manifest(&path)?;
            if !seen_paths.insert(canon) {
                return Err(HevxError::Merge(format!(
                    "shard {} ({}) is given more than once (the same folder twice?)",
                    m.shard().label(),
                    path.display()
                )));
            }
            found.push(Found {
                dir: d.clone(),
                path,
                manifest: m,
            });
        }
    }
    Ok(found)
}

/// Checks that every manifest is of the first one's sweep, from the same inputs (the same
/// fingerprint) and split as many ways.
fn check_one_sweep(found: &[Found]) -> Result<()> {
    let Found {
        path: first_path,
        manifest: first,
        ..
    } = &found[0];
    for Found {
        path, manifest: m, ..
    } in &found[1..]
    {
        if m.fingerprint != first.fingerprint {
            let changed = m.fingerprint_inputs.changes_from(&first.fingerprint_inputs);
            return Err(HevxError::Merge(format!(
                "{} holds parts of another sweep, or of the same sweep from other inputs, than \
                 {} ({} differ)",
                path.display(),
                first_path.display(),
                changed.join(", ")
            )));
        }
        if m.shard_count != first.shard_count {
            return Err(HevxError::Merge(format!(
                "{} is shard {} of a sweep split {} ways, {} of one split {} ways (shards of \
                 two splits)",
                path.display(),
                m.shard().label(),
                m.shard_count,
                first_path.display(),
                first.shard_count
            )));
        }
    }
    Ok(())
}

/// The manifests by 1-based shard number; a shard found in two manifests is refused.
fn by_shard(found: &[Found]) -> Result<BTreeMap<usize, Found>> {
    let mut by_shard: BTreeMap<usize, Found> = BTreeMap::new();
    for f in found.iter().cloned() {
        let k = f.manifest.shard_number;
        if let Some(other) = by_shard.get(&k) {
            return Err(HevxError::Merge(format!(
                "shard {} appears more than once: {} and {}",
                f.manifest.shard().label(),
                other.path.display(),
                f.path.display()
            )));
        }
        by_shard.insert(k, f);
    }
    Ok(by_shard)
}

/// The complete parts of a set of shards, and what is missing from it.
#[derive(Default)]
struct Collected {
    frames: Vec<DataFrame>,
    /// What is missing, one entry per shard or chunk.
    missing: Vec<String>,
    /// Every part file a manifest records (canonical paths), complete or not.
    listed: BTreeSet<PathBuf>,
    backends: BTreeSet<String>,
    adapters: BTreeSet<String>,
    /// The sweep file's text, as the first part read carries it.
    sweep_text: Option<String>,
}

/// Reads every part every shard of the sweep recorded: a part that is damaged, replaced or
/// short (an earlier `--limit`), a chunk not computed and a shard not run go to `missing`; a
/// part of other inputs than `first`'s (another fingerprint) is refused.
fn collect_parts(by_shard: &BTreeMap<usize, Found>, first: &Manifest) -> Result<Collected> {
    let count = first.shard_count;
    let total = first.designs_total;
    let cd = first.chunk_designs.max(1);
    let mut c = Collected::default();
    for number in 1..=count {
        let shard = Shard {
            index: number - 1,
            count,
        };
        let Some(Found {
            dir, manifest: m, ..
        }) = by_shard.get(&number)
        else {
            c.missing.push(format!(
                "shard {} (not run: no {})",
                shard.label(),
                shard.manifest_name()
            ));
            continue;
        };
        let designs = shard.designs(total);
        for chunk in 0..m.chunks() {
            let want = Shard::chunk_positions(chunk, cd, designs);
            let what = || {
                format!(
                    "shard {} chunk {chunk} (designs {}–{})",
                    shard.label(),
                    shard.design_id(want.start),
                    shard.design_id(want.end - 1)
                )
            };
            let Some(rec) = m.parts.get(&chunk) else {
                c.missing.push(format!("{}: not computed", what()));
                continue;
            };
            let path = dir.join(&rec.file);
            c.listed
                .insert(std::fs::canonicalize(&path).unwrap_or(path.clone()));
            let (df, meta) = match verify_part(dir, rec, shard) {
                Ok(read) => read,
                Err(why) => {
                    c.missing
                        .push(format!("{}: {} {why}", what(), path.display()));
                    continue;
                }
            };
            if rec.first_position != want.start || rec.designs < want.len() {
                c.missing.push(format!(
                    "{}: {} holds {} of its {} designs (an earlier --limit)",
                    what(),
                    path.display(),
                    rec.designs,
                    want.len()
                ));
                continue;
            }
            if meta.get("fingerprint") != Some(&first.fingerprint) {
                return Err(HevxError::Merge(format!(
                    "{}: its fingerprint ({}) is not its shard's ({})",
                    path.display(),
                    meta.get("fingerprint").map_or("none", |s| s.as_str()),
                    first.fingerprint
                )));
            }
            c.backends.extend(meta.get("backend").cloned());
            c.adapters.extend(meta.get("adapter").cloned());
            if c.sweep_text.is_none() {
                c.sweep_text = meta.get("sweep_text").cloned();
            }
            c.frames.push(df);
        }
    }
    Ok(c)
}

/// Part files no manifest records (copied in, or left between a write and its record): refused,
/// or with `allow_partial` ignored with a warning.
fn check_unrecorded_parts(
    by_shard: &BTreeMap<usize, Found>,
    listed: &BTreeSet<PathBuf>,
    allow_partial: bool,
) -> Result<()> {
    for d in by_shard.values().map(|f| &f.dir).collect::<BTreeSet<_>>() {
        for p in parts(d)? {
            let canon = std::fs::canonicalize(&p).unwrap_or(p.clone());
            if !listed.contains(&canon) {
                let why = format!(
                    "{}: not recorded in any shard manifest (copied in, or left by an \
                     interrupted run: `hevx sweep … --resume` recomputes it; otherwise remove it)",
                    p.display()
                );
                if !allow_partial {
                    return Err(HevxError::Merge(why));
                }
                eprintln!("warning: ignoring {why}");
            }
        }
    }
    Ok(())
}

/// Refuses a merge that misses designs unless `allow_partial` (then warns), and one of no
/// design at all.
fn check_complete(
    missing: &[String],
    merged: usize,
    total: usize,
    out: &Path,
    allow_partial: bool,
) -> Result<()> {
    if !missing.is_empty() {
        let list = summarise(missing);
        if !allow_partial {
            return Err(crate::error::file_error(
                out,
                format!(
                    "not written: the parts hold {merged} of the sweep's {total} designs; \
                 missing: {list}; resume the sweep (`hevx sweep … --resume`) or pass \
                 --allow-partial to merge what is there"
                ),
            ));
        }
        eprintln!("warning: partial merge, {merged} of {total} designs; missing: {list}");
    }
    if merged == 0 {
        return Err(crate::error::file_error(
            out,
            "not written: no complete part to merge",
        ));
    }
    Ok(())
}

/// Refuses a merged table in which a design id appears more than once.
fn check_no_duplicates(all: &DataFrame, merged: usize) -> Result<()> {
    let n_unique = all.column("design_id").and_then(|c| c.n_unique())?;
    if n_unique != merged {
        return Err(HevxError::Merge(format!(
            "{} designs appear more than once across the folders (the same shard twice?)",
            merged - n_unique
        )));
    }
    Ok(())
}

/// The key-value metadata of the merged file: the sweep's provenance as `first` records it,
/// every backend and adapter that computed a part, and what is missing.
fn merged_metadata(
    first: &Manifest,
    backends: &BTreeSet<String>,
    adapters: &BTreeSet<String>,
    sweep_text: Option<String>,
    merged: usize,
    missing: &[String],
) -> Vec<(String, String)> {
    let join = |s: &BTreeSet<String>| s.iter().cloned().collect::<Vec<_>>().join("; ");
    [
        ("hevx_version", first.hevx_version.clone()),
        ("hevx_commit", first.hevx_commit.clone()),
        ("merged_by", crate::io::provenance::label()),
        ("fingerprint", first.fingerprint.clone()),
        ("fingerprint_inputs", first.fingerprint_inputs.to_json()),
        ("sweep_file", first.sweep_file.clone()),
        ("sweep_text", sweep_text.unwrap_or_default()),
        ("controller", first.controller.clone()),
        ("cycles", first.cycles.join(",")),
        ("backend", join(backends)),
        ("adapter", join(adapters)),
        ("shard_count", first.shard_count.to_string()),
        ("designs_total", first.designs_total.to_string()),
        ("designs_merged", merged.to_string()),
        ("missing", missing.join("; ")),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// The parts as one table sorted by `design_id`; parts of different columns are refused.
fn stack(frames: Vec<DataFrame>) -> Result<DataFrame> {
    let mut it = frames.into_iter();
    let Some(mut all) = it.next() else {
        return Ok(DataFrame::empty());
    };
    for df in it {
        all.vstack_mut(&df)
            .map_err(|e| HevxError::Merge(format!("parts do not share a schema: {e}")))?;
    }
    Ok(all.sort(["design_id"], SortMultipleOptions::default())?)
}

/// The first entries of a list of what is missing, and how many more.
fn summarise(missing: &[String]) -> String {
    const SHOWN: usize = 12;
    let mut s = missing[..missing.len().min(SHOWN)].join("; ");
    if missing.len() > SHOWN {
        s.push_str(&format!("; and {} more", missing.len() - SHOWN));
    }
    s
}
