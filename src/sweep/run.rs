//! Running a sweep, one shard at a time: each shard writes its own manifest and its own parts
//! into the output folder, so that every shard of an array job can share one folder; an
//! advisory lock stops two processes from writing the same shard; every part is written under a
//! temporary name and renamed into place, then recorded with its hash in the shard's manifest;
//! a resumed run checks the inputs' fingerprint and every part it keeps.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::error::{HevxError, Result};
use crate::eval::perf::PerfParams;
use crate::eval::{Backend, Evaluator};
use crate::gpu::device::AdapterChoice;
use crate::io::trace::write_table_with_metadata;

use super::fingerprint::{hash_hex, Fingerprint};
use super::shard::{shard_of_name, Shard};
use super::table::chunk_table;
use super::Sweep;

/// The `format` of a shard manifest this hevx writes and reads.
pub const MANIFEST_FORMAT: &str = "hevx-sweep-shard-1";

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub backend: Backend,
    pub choice: AdapterChoice,
    /// Output folder: the shard's `manifest-shard-K-of-N.json` and its
    /// `part-shard-K-of-N-chunk-C.parquet`, one per chunk; other shards may share it.
    pub out: PathBuf,
    /// This run takes the designs with id mod `count` = `index`.
    pub shard: Shard,
    pub resume: bool,
    /// Stop after this many designs (of this shard).
    pub limit: Option<usize>,
    /// Set to true (by SIGINT or SIGTERM) to stop after the chunk in progress.
    pub stop: Arc<AtomicBool>,
}

/// What a run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub designs_total: usize,
    pub designs_this_shard: usize,
    pub shard: String,
    pub chunks: usize,
    pub chunks_written: usize,
    pub chunks_skipped: usize,
    /// Parts found damaged, incomplete or unrecorded and computed again.
    pub chunks_recomputed: usize,
    pub interrupted: bool,
    pub wall_s: f64,
    pub backend: String,
    pub fingerprint: String,
    pub out: PathBuf,
}

/// One part as its shard's manifest records it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartRecord {
    pub file: String,
    /// Shard position of its first design, and how many designs it holds.
    pub first_position: usize,
    pub designs: usize,
    /// blake3 of the file's bytes (hex, 128 bits).
    pub blake3: String,
}

/// The manifest of one shard in an output folder.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    pub hevx_version: String,
    pub hevx_commit: String,
    pub sweep_file: String,
    pub fingerprint: String,
    pub fingerprint_inputs: Fingerprint,
    pub designs_total: usize,
    pub chunk_designs: usize,
    /// 1-based, as `--shard K/N` writes it.
    pub shard_number: usize,
    pub shard_count: usize,
    pub cycles: Vec<String>,
    pub controller: String,
    /// Chunk number → its part.
    pub parts: BTreeMap<usize, PartRecord>,
}

impl Manifest {
    pub fn shard(&self) -> Shard {
        Shard {
            index: self.shard_number.saturating_sub(1),
            count: self.shard_count,
        }
    }

    /// Number of chunks of this shard when complete.
    pub fn chunks(&self) -> usize {
        self.shard()
            .designs(self.designs_total)
            .div_ceil(self.chunk_designs.max(1))
    }
}

/// Reads a shard manifest.
pub fn read_manifest(path: &Path) -> Result<Manifest> {
    let text = std::fs::read_to_string(path).map_err(|e| HevxError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        crate::error::file_error(
            path,
            format!("not a hevx shard manifest ({MANIFEST_FORMAT}): {e}"),
        )
    })
}

fn write_manifest(path: &Path, m: &Manifest, create_new: bool) -> Result<()> {
    let text = serde_json::to_string_pretty(m).expect("a manifest serialises");
    if !create_new {
        return crate::io::trace::atomic_write(path, |f| {
            std::io::Write::write_all(f, text.as_bytes())
        });
    }
    // Created complete and only if absent: written aside, then hard-linked into place.
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        std::fs::write(&tmp, text.as_bytes())?;
        File::open(&tmp)?.sync_all()?;
        std::fs::hard_link(&tmp, path)
    })();
    let _ = std::fs::remove_file(&tmp);
    result.map_err(|e| HevxError::io(path, e))
}

/// The manifests in `dir`: (file name, path) of every `manifest-shard-*.json`; an output folder
/// of an earlier layout (`manifest.json`) is refused.
pub fn manifests_in(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    if dir.join("manifest.json").exists() {
        return Err(crate::error::file_error(
            dir,
            "written by an older hevx (manifest.json, unsharded part names); \
             run the sweep again into another --out",
        ));
    }
    let mut v: Vec<(String, PathBuf)> = std::fs::read_dir(dir)
        .map_err(|e| HevxError::io(dir, e))?
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            (name.starts_with("manifest-shard-") && name.ends_with(".json"))
                .then(|| (name, e.path()))
        })
        .collect();
    v.sort();
    Ok(v)
}

/// The part files of an output folder (every shard's), in name order.
pub fn parts(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| HevxError::io(dir, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let n = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            n.starts_with("part-") && n.ends_with(".parquet")
        })
        .collect();
    v.sort();
    Ok(v)
}

/// Holds a shard's advisory lock for as long as it lives.
struct ShardLock {
    _file: File,
}

fn lock_shard(out: &Path, shard: Shard) -> Result<ShardLock> {
    let path = out.join(shard.lock_name());
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| HevxError::io(&path, e))?;
    match file.try_lock() {
        Ok(()) => Ok(ShardLock { _file: file }),
        Err(std::fs::TryLockError::WouldBlock) => Err(crate::error::file_error(
            out,
            format!(
                "another hevx process is writing shard {} here (it holds {}); refusing to \
             write the same shard twice",
                shard.label(),
                shard.lock_name()
            ),
        )),
        Err(std::fs::TryLockError::Error(e)) => Err(HevxError::io(&path, e)),
    }
}

/// Checks that the part `rec` in `out` is the one the manifest recorded and holds the designs
/// it should, and returns it as read (its table and key-value metadata); the reason when not.
pub fn verify_part(
    out: &Path,
    rec: &PartRecord,
    shard: Shard,
) -> std::result::Result<(polars::prelude::DataFrame, BTreeMap<String, String>), String> {
    let path = out.join(&rec.file);
    let bytes = std::fs::read(&path).map_err(|e| format!("cannot be read ({e})"))?;
    if hash_hex(&bytes) != rec.blake3 {
        return Err(format!(
            "its contents differ from what was written (blake3 {}, recorded {}): damaged, \
             truncated or replaced",
            hash_hex(&bytes),
            rec.blake3
        ));
    }
    let (df, meta) = super::merge::read_parquet(std::io::Cursor::new(bytes), &path)
        .map_err(|e| e.to_string())?;
    let ids = df
        .column("design_id")
        .and_then(|c| c.u32().cloned())
        .map_err(|e| format!("has no design_id column ({e})"))?;
    let want: Vec<Option<u32>> = (rec.first_position..rec.first_position + rec.designs)
        .map(|p| Some(shard.design_id(p) as u32))
        .collect();
    let got: Vec<Option<u32>> = ids.iter().collect();
    if got != want {
        return Err(format!(
            "holds designs {:?}…, not the {} designs from id {} of shard {}",
            got.iter().take(3).flatten().collect::<Vec<_>>(),
            rec.designs,
            shard.design_id(rec.first_position),
            shard.label()
        ));
    }
    Ok((df, meta))
}

/// Runs (or resumes) one shard of `sweep`, writing each chunk of designs as a Parquet part.
pub fn run_sweep(sweep: &Sweep, o: &RunOptions) -> Result<RunSummary> {
    let t0 = std::time::Instant::now();
    let shard = o.shard;
    let plan = Plan::new(sweep, o);

    std::fs::create_dir_all(&o.out).map_err(|e| HevxError::io(&o.out, e))?;
    let _lock = lock_shard(&o.out, shard)?;
    let mpath = o.out.join(shard.manifest_name());
    check_other_shards(o, &mpath, &plan)?;
    let mut manifest = open_manifest(sweep, o, &mpath, &plan)?;
    clear_own_temporaries(&o.out, shard);

    let tally = run_chunks(sweep, o, &plan, &mpath, &mut manifest)?;
    Ok(RunSummary {
        designs_total: plan.total,
        designs_this_shard: plan.designs,
        shard: shard.label(),
        chunks: plan.n_chunks,
        chunks_written: tally.written,
        chunks_skipped: tally.skipped,
        chunks_recomputed: tally.recomputed,
        interrupted: tally.interrupted,
        wall_s: t0.elapsed().as_secs_f64(),
        backend: tally.backend_label,
        fingerprint: plan.fingerprint,
        out: o.out.clone(),
    })
}

/// What a run of one shard covers: the sweep's and this run's designs (after `--limit`), its
/// chunks, and the inputs' fingerprint.
struct Plan {
    total: usize,
    /// Designs this run takes of its shard.
    designs: usize,
    chunk_designs: usize,
    n_chunks: usize,
    perf_params: PerfParams,
    fp: Fingerprint,
    /// `fp`'s hash.
    fingerprint: String,
}

impl Plan {
    fn new(sweep: &Sweep, o: &RunOptions) -> Plan {
        let total = sweep.len();
        let perf_params = PerfParams::default();
        let fp = Fingerprint::of(sweep, &perf_params);
        let fingerprint = fp.hash();
        let shard_designs = o.shard.designs(total);
        let designs = o.limit.map_or(shard_designs, |l| l.min(shard_designs));
        let chunk_designs = sweep.chunk_designs;
        Plan {
            total,
            designs,
            chunk_designs,
            n_chunks: designs.div_ceil(chunk_designs),
            perf_params,
            fp,
            fingerprint,
        }
    }
}

/// Every other shard in the output folder (every manifest but `mpath`) must be of this sweep,
/// with these inputs, split as this.
fn check_other_shards(o: &RunOptions, mpath: &Path, plan: &Plan) -> Result<()> {
    let shard = o.shard;
    for (name, path) in manifests_in(&o.out)? {
        if path == mpath {
            continue;
        }
        let other = read_manifest(&path)?;
        if other.fingerprint != plan.fingerprint {
            return Err(crate::error::file_error(
                &o.out,
                format!(
                    "holds shard {} of another sweep, or of this sweep from other inputs ({} \
                 changed); use another --out",
                    other.shard().label(),
                    plan.fp.changes_from(&other.fingerprint_inputs).join(", ")
                ),
            ));
        }
        if other.shard_count != shard.count {
            return Err(crate::error::file_error(
                &o.out,
                format!(
                    "holds {name}, this sweep split {} ways; this run is shard {} of {}: give \
                 every shard of one folder the same count, or use another --out",
                    other.shard_count,
                    shard.label(),
                    shard.count
                ),
            ));
        }
    }
    Ok(())
}

/// The shard's manifest: the one at `mpath` when resuming (refused if of other inputs, or
/// without `--resume`), else a new one without parts, created only if absent.
fn open_manifest(sweep: &Sweep, o: &RunOptions, mpath: &Path, plan: &Plan) -> Result<Manifest> {
    let shard = o.shard;
    if mpath.exists() {
        let old = read_manifest(mpath)?;
        if old.fingerprint != plan.fingerprint {
            let changed = plan.fp.changes_from(&old.fingerprint_inputs);
            return Err(crate::error::file_error(
                &o.out,
                format!(
                    "shard {} was computed from other inputs: {} changed since; its rows would \
                 mix with new ones — use another --out (or delete the folder to start over)",
                    shard.label(),
                    if changed.is_empty() {
                        "the fingerprint".to_string()
                    } else {
                        changed.join(", ")
                    }
                ),
            ));
        }
        if !o.resume {
            return Err(crate::error::file_error(
                &o.out,
                format!(
                    "already holds shard {} of this sweep; pass --resume to carry on, or use \
                 another --out",
                    shard.label()
                ),
            ));
        }
        return Ok(old);
    }
    let m = Manifest {
        format: MANIFEST_FORMAT.into(),
        hevx_version: crate::io::provenance::VERSION.into(),
        hevx_commit: crate::io::provenance::COMMIT.into(),
        sweep_file: sweep.path.display().to_string(),
        fingerprint: plan.fingerprint.clone(),
        fingerprint_inputs: plan.fp.clone(),
        designs_total: plan.total,
        chunk_designs: plan.chunk_designs,
        shard_number: shard.index + 1,
        shard_count: shard.count,
        cycles: sweep.cycles.iter().map(|c| c.name.clone()).collect(),
        controller: sweep.controller.name().into(),
        parts: BTreeMap::new(),
    };
    write_manifest(mpath, &m, true)?;
    Ok(m)
}

/// What the chunks of a run came to.
#[derive(Default)]
struct Tally {
    written: usize,
    skipped: usize,
    recomputed: usize,
    interrupted: bool,
    backend_label: String,
    /// Designs evaluated by this run (for its rate).
    done_designs: usize,
}

/// Computes every chunk the manifest does not hold complete and intact, in order, recording
/// each part in the manifest once written; stops before the next chunk when `o.stop` is set.
fn run_chunks(
    sweep: &Sweep,
    o: &RunOptions,
    plan: &Plan,
    mpath: &Path,
    manifest: &mut Manifest,
) -> Result<Tally> {
    let shard = o.shard;
    let designs = plan.designs;
    let mut tally = Tally::default();
    let t_run = std::time::Instant::now();
    // The device and its pipelines once for the whole run (only if there is work).
    let mut evaluator: Option<Evaluator> = None;
    for chunk in 0..plan.n_chunks {
        let positions = Shard::chunk_positions(chunk, plan.chunk_designs, designs);
        let part_name = shard.part_name(chunk);
        let part_path = o.out.join(&part_name);
        match part_state(manifest, &o.out, shard, chunk, &positions, &part_path) {
            PartState::Complete => {
                tally.skipped += 1;
                continue;
            }
            PartState::Redo => tally.recomputed += 1,
            PartState::Absent => {}
        }
        if o.stop.load(Ordering::SeqCst) {
            tally.interrupted = true;
            break;
        }
        let ids: Vec<usize> = positions.clone().map(|p| shard.design_id(p)).collect();
        let chunk_designs = ids
            .iter()
            .map(|&id| sweep.design(id))
            .collect::<Result<Vec<_>>>()?;
        if evaluator.is_none() {
            evaluator = Some(Evaluator::open(o.backend, &o.choice, sweep.controller)?);
        }
        let (records, label) = evaluator.as_ref().expect("opened").evaluate(
            &chunk_designs,
            &sweep.cycles,
            sweep.controller,
            &sweep.control,
        )?;
        tally.backend_label = label.clone();
        let perf = crate::eval::perf::performance_many(&chunk_designs, &plan.perf_params);
        let drive = match &sweep.driveability {
            Some(d) => {
                let limits: Vec<_> = ids
                    .iter()
                    .map(|&id| sweep.limits(id).expect("a sweep with driveability"))
                    .collect();
                d.evaluate(&chunk_designs, &limits)
            }
            None => Vec::new(),
        };
        let table = chunk_table(sweep, &ids, &chunk_designs, &records, &perf, drive);
        let meta = part_metadata(sweep, &plan.fp, o.backend, &label, shard, chunk);
        write_table_with_metadata(&table, &part_path, &meta)?;
        record_part(
            manifest,
            mpath,
            chunk,
            part_name,
            &part_path,
            positions.start,
            ids.len(),
        )?;
        tally.written += 1;
        tally.done_designs += ids.len();
        let left: usize = designs - positions.end;
        progress(
            chunk,
            plan.n_chunks,
            ids.len(),
            designs - left,
            designs,
            tally.done_designs,
            t_run.elapsed().as_secs_f64(),
        );
    }
    Ok(tally)
}

/// What a resumed run finds of one chunk's part.
enum PartState {
    /// Recorded, intact and holding every design of the chunk: kept.
    Complete,
    /// Recorded but damaged or short (an earlier `--limit`), or present but not recorded
    /// (left by an interrupted run): computed again.
    Redo,
    /// Neither recorded nor present.
    Absent,
}

/// Whether the part of `chunk` (shard positions `positions`, file `part_path`) is kept or
/// computed (again), saying why on standard error when it is computed again.
fn part_state(
    manifest: &Manifest,
    out: &Path,
    shard: Shard,
    chunk: usize,
    positions: &std::ops::Range<usize>,
    part_path: &Path,
) -> PartState {
    if let Some(rec) = manifest.parts.get(&chunk) {
        let covers = rec.first_position == positions.start && rec.designs >= positions.len();
        match verify_part(out, rec, shard) {
            Ok(_) if covers => return PartState::Complete,
            Ok(_) => eprintln!(
                "{}: holds {} of chunk {chunk}'s {} designs (an earlier --limit); computing \
                 the chunk",
                part_path.display(),
                rec.designs,
                positions.len()
            ),
            Err(why) => eprintln!("{}: {why}; computing it again", part_path.display()),
        }
        PartState::Redo
    } else if part_path.exists() {
        eprintln!(
            "{}: not in the shard's manifest (left by an interrupted run); computing it again",
            part_path.display()
        );
        PartState::Redo
    } else {
        PartState::Absent
    }
}

/// Records the part just written at `part_path` (file `part_name`, from shard position
/// `first_position`, `designs` designs) with its hash in the manifest as its `chunk`, and
/// rewrites the manifest at `mpath` in place.
fn record_part(
    manifest: &mut Manifest,
    mpath: &Path,
    chunk: usize,
    part_name: String,
    part_path: &Path,
    first_position: usize,
    designs: usize,
) -> Result<()> {
    let bytes = std::fs::read(part_path).map_err(|e| HevxError::io(part_path, e))?;
    manifest.parts.insert(
        chunk,
        PartRecord {
            file: part_name,
            first_position,
            designs,
            blake3: hash_hex(&bytes),
        },
    );
    write_manifest(mpath, manifest, false)
}

/// The key-value metadata every part carries.
fn part_metadata(
    sweep: &Sweep,
    fp: &Fingerprint,
    backend: Backend,
    adapter: &str,
    shard: Shard,
    chunk: usize,
) -> Vec<(String, String)> {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    [
        ("hevx_version", crate::io::provenance::VERSION.to_string()),
        ("hevx_commit", crate::io::provenance::COMMIT.to_string()),
        ("fingerprint", fp.hash()),
        ("fingerprint_inputs", fp.to_json()),
        ("sweep_file", sweep.path.display().to_string()),
        ("sweep_text", sweep.text.clone()),
        ("backend", format!("{backend:?}").to_lowercase()),
        ("adapter", adapter.to_string()),
        ("shard", shard.label()),
        ("chunk", chunk.to_string()),
        ("designs_total", sweep.len().to_string()),
        ("created_unix_s", now.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// Temporary files of this shard's interrupted writes (never under a part's or manifest's
/// name); other shards' temporaries belong to processes that may still be running.
fn clear_own_temporaries(out: &Path, shard: Shard) {
    let Ok(rd) = std::fs::read_dir(out) else {
        return;
    };
    let tag = shard.tag();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = name.starts_with(&format!(".part-{tag}-"))
            || name.starts_with(&format!(".manifest-{tag}."));
        if ours && name.contains(".tmp-") && shard_of_name(&name) == Some(shard) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// A progress bar redrawn in place on a terminal; a line per chunk otherwise.
fn progress(
    chunk: usize,
    chunks: usize,
    in_chunk: usize,
    done: usize,
    all: usize,
    done_now: usize,
    elapsed_s: f64,
) {
    let rate = done_now as f64 / elapsed_s.max(1e-9);
    let eta = (all - done) as f64 / rate.max(1e-9);
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let width = 30;
        let filled = (width * done) / all.max(1);
        eprint!(
            "\r[{}{}] {done}/{all} designs  {rate:.2} designs/s  ETA {}   ",
            "#".repeat(filled),
            ".".repeat(width - filled),
            fmt_duration(eta)
        );
        if done == all {
            eprintln!();
        }
    } else {
        eprintln!(
            "chunk {}/{chunks}: {in_chunk} designs, {done}/{all} done, {rate:.2} designs/s, ETA {}",
            chunk + 1,
            fmt_duration(eta)
        );
    }
}

/// "1h02m", "3m05s", "42s".
fn fmt_duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match (s / 3600, (s % 3600) / 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m{sec:02}s"),
        (h, m, _) => format!("{h}h{m:02}m"),
    }
}
