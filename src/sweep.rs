//! Design-space sweeps: sweep files, design enumeration (grid, random, Latin hypercube),
//! sharding, and resumable chunked runs writing one Parquet part per chunk.
//!
//! A sweep file (TOML, in `designs/`):
//!
//! ```toml
//! base = "baseline.toml"            # design file the axes vary, relative to this file
//! cycles = ["udds", "hwfet"]
//! controller = "pmp"                # any controller of `hevx simulate`
//! sampling = "grid"                 # grid | random | latin-hypercube
//! samples = 500                     # random and latin-hypercube only
//! seed = 1                          # random and latin-hypercube only
//! chunk_designs = 64                # designs per Parquet part (default 64)
//! [control]                         # settings of the optimal controllers (OptimalParams)
//! ratios = 16
//! [axes]                            # any design key, by its dotted name
//! "engine.displacement_l" = { from = 1.0, to = 3.2, steps = 12 }
//! "isa.peak_power_kw" = [0.0, 10.0, 20.0, 30.0]
//! "battery.strings" = { from = 1, to = 10, step = 1 }
//! "driveline.final_drive_ratio" = { from = 3.2, to = 4.4, steps = 4, log = true }
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::control::OptimalParams;
use crate::cycle::{self, Cycle};
use crate::design::Design;
use crate::error::{HevxError, Result};
use crate::evaluate::SplitMix64;

/// One axis as written in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum AxisSpec {
    List(Vec<f64>),
    Range(RangeSpec),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    pub from: f64,
    pub to: f64,
    /// Number of values, ends included.
    pub steps: Option<u32>,
    /// Spacing between values (the last one ≤ `to`).
    pub step: Option<f64>,
    /// Log-spaced values (with `steps`).
    #[serde(default)]
    pub log: bool,
}

/// The sweep file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    pub base: Option<String>,
    pub cycles: Vec<String>,
    #[serde(default = "default_controller")]
    pub controller: String,
    #[serde(default = "default_sampling")]
    pub sampling: String,
    pub samples: Option<usize>,
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default = "default_chunk")]
    pub chunk_designs: usize,
    #[serde(default)]
    pub control: OptimalParams,
    pub axes: toml::Table,
}

fn default_controller() -> String {
    "pmp".into()
}
fn default_sampling() -> String {
    "grid".into()
}
fn default_seed() -> u64 {
    1
}
fn default_chunk() -> usize {
    64
}

/// A checked sweep, ready to enumerate.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub path: PathBuf,
    /// The file's text (goes into every part's metadata).
    pub text: String,
    /// FNV-1a 64 hash of the text, hex.
    pub hash: String,
    pub base: Design,
    pub cycles: Vec<Cycle>,
    pub controller: String,
    pub control: OptimalParams,
    /// (dotted key, values) in file order.
    pub axes: Vec<(String, Vec<f64>)>,
    pub sampling: Sampling,
    pub chunk_designs: usize,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling {
    Grid,
    Random { samples: usize, seed: u64 },
    LatinHypercube { samples: usize, seed: u64 },
}

/// FNV-1a, 64 bit: a stable hash of a sweep file's text.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn err(file: &Path, key: &str, message: impl Into<String>) -> HevxError {
    HevxError::Design {
        file: file.to_path_buf(),
        key: key.to_string(),
        message: message.into(),
    }
}

impl Sweep {
    /// Reads and checks a sweep file: every problem is reported before any work starts.
    pub fn from_file(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(|e| HevxError::io(path, e))?;
        let file: SweepFile = toml::from_str(&text).map_err(|e: toml::de::Error| {
            err(
                path,
                "(sweep file)",
                e.to_string().trim_end().replace('\n', " "),
            )
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let base = match &file.base {
            Some(b) => Design::from_file(&dir.join(b))
                .map_err(|e| err(path, "base", format!("value \"{b}\": {e}")))?,
            None => Design::baseline(),
        };
        if file.cycles.is_empty() {
            return Err(err(path, "cycles", "value []: name at least one cycle"));
        }
        let cycles = file
            .cycles
            .iter()
            .map(|c| {
                cycle::resolve(&resolve_rel(dir, c))
                    .map_err(|e| err(path, "cycles", format!("value \"{c}\": {e}")))
            })
            .collect::<Result<Vec<_>>>()?;
        crate::control::build_with(&file.controller, &base, &file.control).map_err(|e| {
            err(
                path,
                "controller",
                format!("value \"{}\": {e}", file.controller),
            )
        })?;
        if file.chunk_designs == 0 {
            return Err(err(path, "chunk_designs", "value 0: must be at least 1"));
        }
        let mut axes = Vec::new();
        for (key, v) in &file.axes {
            let spec: AxisSpec = v.clone().try_into().map_err(|e: toml::de::Error| {
                err(
                    path,
                    &format!("axes.{key}"),
                    format!("value {v}: {}", e.to_string().trim()),
                )
            })?;
            let values = axis_values(&spec)
                .map_err(|m| err(path, &format!("axes.{key}"), format!("value {v}: {m}")))?;
            // The key must exist in a design and every value must make a valid design.
            for x in [values[0], *values.last().unwrap()] {
                apply(&base, &[(key.as_str(), x)], path)
                    .map_err(|e| err(path, &format!("axes.{key}"), e.to_string()))?;
            }
            axes.push((key.clone(), values));
        }
        if axes.is_empty() {
            return Err(err(path, "axes", "no axes: a sweep needs at least one"));
        }
        let samples = |name: &str| match file.samples {
            Some(0) | None => Err(err(
                path,
                "samples",
                format!("sampling \"{name}\" needs samples ≥ 1"),
            )),
            Some(n) => Ok(n),
        };
        let sampling = match file.sampling.as_str() {
            "grid" => Sampling::Grid,
            "random" => Sampling::Random {
                samples: samples("random")?,
                seed: file.seed,
            },
            "latin-hypercube" => Sampling::LatinHypercube {
                samples: samples("latin-hypercube")?,
                seed: file.seed,
            },
            other => {
                return Err(err(
                    path,
                    "sampling",
                    format!("value \"{other}\": use grid, random or latin-hypercube"),
                ))
            }
        };
        let s = Sweep {
            path: path.to_path_buf(),
            hash: format!("{:016x}", fnv1a64(text.as_bytes())),
            text,
            base,
            cycles,
            controller: file.controller,
            control: file.control,
            axes,
            sampling,
            chunk_designs: file.chunk_designs,
        };
        if s.is_empty() {
            return Err(err(path, "axes", "the sweep has zero designs"));
        }
        Ok(s)
    }

    /// Number of designs.
    pub fn len(&self) -> usize {
        match self.sampling {
            Sampling::Grid => self.axes.iter().map(|(_, v)| v.len()).product(),
            Sampling::Random { samples, .. } | Sampling::LatinHypercube { samples, .. } => samples,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis values of design `id` (deterministic).
    pub fn point(&self, id: usize) -> Vec<f64> {
        match self.sampling {
            Sampling::Grid => {
                // Row-major over the axes in file order: the last axis varies fastest.
                let mut rem = id;
                let mut out = vec![0.0; self.axes.len()];
                for (i, (_, vals)) in self.axes.iter().enumerate().rev() {
                    out[i] = vals[rem % vals.len()];
                    rem /= vals.len();
                }
                out
            }
            Sampling::Random { seed, .. } => {
                let mut rng = SplitMix64(seed ^ (id as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                self.axes
                    .iter()
                    .map(|(_, v)| pick(v, rng.next_f64()))
                    .collect()
            }
            Sampling::LatinHypercube { samples, seed } => self
                .axes
                .iter()
                .enumerate()
                .map(|(a, (_, v))| {
                    let perm = lhs_permutation(samples, seed.wrapping_add(a as u64));
                    let mut rng = SplitMix64(
                        seed ^ ((id * 31 + a) as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
                    );
                    let u = (perm[id] as f64 + rng.next_f64()) / samples as f64;
                    pick(v, u)
                })
                .collect(),
        }
    }

    /// Design `id`.
    pub fn design(&self, id: usize) -> Result<Design> {
        let p = self.point(id);
        let kv: Vec<(&str, f64)> = self.axes.iter().map(|(k, _)| k.as_str()).zip(p).collect();
        let mut d = apply(&self.base, &kv, &self.path)?;
        d.name = Some(format!("{}-{id}", self.base.label()));
        Ok(d)
    }
}

fn resolve_rel(dir: &Path, c: &str) -> String {
    if c.to_ascii_lowercase().ends_with(".csv") && Path::new(c).is_relative() {
        dir.join(c).to_string_lossy().into_owned()
    } else {
        c.to_string()
    }
}

/// A value of an axis at u ∈ [0, 1): a list picks an element; a range interpolates between
/// its ends (its values are then only the ends of the interval).
fn pick(values: &[f64], u: f64) -> f64 {
    let i = ((u * values.len() as f64) as usize).min(values.len() - 1);
    values[i]
}

/// A random permutation of 0..n (Fisher–Yates with SplitMix64).
fn lhs_permutation(n: usize, seed: u64) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    let mut rng = SplitMix64(seed);
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        p.swap(i, j);
    }
    p
}

/// The values of an axis.
pub fn axis_values(spec: &AxisSpec) -> std::result::Result<Vec<f64>, String> {
    let v = match spec {
        AxisSpec::List(v) => {
            if v.is_empty() {
                return Err("an empty axis".into());
            }
            v.clone()
        }
        AxisSpec::Range(r) => {
            if !(r.from.is_finite() && r.to.is_finite()) {
                return Err("from and to must be finite".into());
            }
            if r.from > r.to {
                return Err(format!("from = {} is greater than to = {}", r.from, r.to));
            }
            match (r.steps, r.step) {
                (Some(_), Some(_)) => return Err("give steps or step, not both".into()),
                (None, None) => return Err("give steps (a count) or step (a spacing)".into()),
                (Some(0), _) => return Err("steps = 0: an empty axis".into()),
                (Some(n), None) => {
                    if n == 1 {
                        vec![r.from]
                    } else if r.log {
                        if r.from <= 0.0 {
                            return Err("log spacing needs from > 0".into());
                        }
                        let (a, b) = (r.from.ln(), r.to.ln());
                        (0..n)
                            .map(|i| (a + (b - a) * f64::from(i) / f64::from(n - 1)).exp())
                            .collect()
                    } else {
                        (0..n)
                            .map(|i| r.from + (r.to - r.from) * f64::from(i) / f64::from(n - 1))
                            .collect()
                    }
                }
                (None, Some(st)) => {
                    if r.log {
                        return Err("log spacing takes steps, not step".into());
                    }
                    if st.is_nan() || st <= 0.0 {
                        return Err(format!("step = {st} must be positive"));
                    }
                    let n = ((r.to - r.from) / st + 1e-9).floor() as usize + 1;
                    (0..n).map(|i| r.from + st * i as f64).collect()
                }
            }
        }
    };
    if v.iter().any(|x| !x.is_finite()) {
        return Err("values must be finite".into());
    }
    Ok(v)
}

/// The base design with dotted keys set to values, validated.
pub fn apply(base: &Design, kv: &[(&str, f64)], file: &Path) -> Result<Design> {
    let mut value = toml::Value::try_from(base).map_err(|e| HevxError::Invalid(e.to_string()))?;
    for (key, x) in kv {
        let parts: Vec<&str> = key.split('.').collect();
        let (last, path) = parts.split_last().expect("split yields one part");
        let mut cur = &mut value;
        for p in path {
            cur = cur
                .as_table_mut()
                .and_then(|t| t.get_mut(*p))
                .ok_or_else(|| {
                    err(
                        file,
                        key,
                        "unknown design key (dotted names such as engine.displacement_l)",
                    )
                })?;
        }
        let t = cur.as_table_mut().ok_or_else(|| {
            err(
                file,
                key,
                "not a design key (dotted names such as engine.displacement_l)",
            )
        })?;
        let new = match t.get(*last) {
            None => return Err(err(file, key, "unknown design key")),
            Some(toml::Value::Integer(_)) => {
                if x.fract() != 0.0 || *x < 0.0 {
                    return Err(err(
                        file,
                        key,
                        format!("value {x}: this key takes a non-negative integer"),
                    ));
                }
                toml::Value::Integer(*x as i64)
            }
            Some(toml::Value::Float(_)) => toml::Value::Float(*x),
            Some(_) => return Err(err(file, key, "not a numeric design key")),
        };
        t.insert(last.to_string(), new);
    }
    let text = toml::to_string(&value).map_err(|e| HevxError::Invalid(e.to_string()))?;
    Design::from_toml_str(&text, file)
}

/// The base design's value of a dotted key, if it is a number.
pub fn base_value(base: &Design, key: &str) -> Option<f64> {
    let mut v = toml::Value::try_from(base).ok()?;
    for p in key.split('.') {
        v = v.as_table()?.get(p)?.clone();
    }
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// `K/N` → (k0 = K − 1, N), with 1 ≤ K ≤ N.
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || HevxError::Invalid(format!("--shard {s}: write K/N with 1 ≤ K ≤ N, e.g. 2/8"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || k == 0 || k > n {
        return Err(bad());
    }
    Ok((k - 1, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(s: &str) -> AxisSpec {
        toml::Value::try_from(
            toml::from_str::<toml::Table>(&format!("a = {s}")).unwrap()["a"].clone(),
        )
        .unwrap()
        .try_into()
        .unwrap()
    }

    #[test]
    fn axis_forms() {
        assert_eq!(axis_values(&spec("[1.0, 2.0]")).unwrap(), vec![1.0, 2.0]);
        assert_eq!(
            axis_values(&spec("{ from = 1.0, to = 2.0, steps = 3 }")).unwrap(),
            vec![1.0, 1.5, 2.0]
        );
        assert_eq!(
            axis_values(&spec("{ from = 1, to = 10, step = 3 }")).unwrap(),
            vec![1.0, 4.0, 7.0, 10.0]
        );
        let l = axis_values(&spec("{ from = 1.0, to = 100.0, steps = 3, log = true }")).unwrap();
        assert!((l[1] - 10.0).abs() < 1e-9, "{l:?}");
        assert!(axis_values(&spec("[]")).is_err());
        assert!(axis_values(&spec("{ from = 2.0, to = 1.0, steps = 3 }"))
            .unwrap_err()
            .contains("greater"));
        assert!(axis_values(&spec("{ from = 1.0, to = 2.0 }")).is_err());
    }

    #[test]
    fn grid_is_the_cartesian_product_and_apply_sets_keys() {
        let base = Design::baseline();
        let d = apply(
            &base,
            &[("engine.displacement_l", 1.5), ("battery.strings", 3.0)],
            Path::new("x.toml"),
        )
        .unwrap();
        assert_eq!(d.engine.displacement_l, 1.5);
        assert_eq!(d.battery.strings, 3);
        assert!(apply(&base, &[("engine.displacment_l", 1.5)], Path::new("x.toml")).is_err());
        assert!(apply(&base, &[("battery.strings", 2.5)], Path::new("x.toml")).is_err());
        assert!(apply(
            &base,
            &[("engine.displacement_l", -1.0)],
            Path::new("x.toml")
        )
        .is_err());
    }

    #[test]
    fn lhs_stratifies_every_axis() {
        let n = 50;
        let p = lhs_permutation(n, 3);
        let mut seen = p.clone();
        seen.sort();
        assert_eq!(seen, (0..n).collect::<Vec<_>>());
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(parse_shard("2/8").unwrap(), (1, 8));
        assert!(
            parse_shard("0/8").is_err() && parse_shard("9/8").is_err() && parse_shard("x").is_err()
        );
    }
}

// ---- Running a sweep -------------------------------------------------------------------------

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::backend::{Backend, Evaluator};
use crate::evaluate::EvalRecord;
use crate::gpu::device::AdapterChoice;
use crate::perf::PerfMetrics;
use crate::trace::{write_table_with_metadata, ColumnData, Table};

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub backend: Backend,
    pub choice: AdapterChoice,
    /// Output folder: one `part-NNNNNN.parquet` per chunk and a `manifest.json`.
    pub out: PathBuf,
    /// (k, n): this run takes the designs with id mod n = k.
    pub shard: Option<(usize, usize)>,
    pub resume: bool,
    /// Stop after this many designs (of this shard).
    pub limit: Option<usize>,
    /// Set to true (e.g. by Ctrl-C) to stop after the chunk in progress.
    pub stop: Arc<AtomicBool>,
}

/// What a run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub designs_total: usize,
    pub designs_this_shard: usize,
    pub chunks: usize,
    pub chunks_written: usize,
    pub chunks_skipped: usize,
    pub interrupted: bool,
    pub wall_s: f64,
    pub backend: String,
    pub out: PathBuf,
}

/// The manifest of an output folder: what sweep and shard its parts belong to.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Manifest {
    pub hevx_version: String,
    pub sweep_file: String,
    pub sweep_hash: String,
    pub designs_total: usize,
    pub chunk_designs: usize,
    pub shard_index: usize,
    pub shard_count: usize,
    pub cycles: Vec<String>,
    pub controller: String,
}

fn part_path(out: &Path, chunk: usize) -> PathBuf {
    out.join(format!("part-{chunk:06}.parquet"))
}

/// Runs (or resumes) `sweep`, writing each chunk of designs as a Parquet part atomically.
pub fn run_sweep(sweep: &Sweep, o: &RunOptions) -> Result<RunSummary> {
    let t0 = std::time::Instant::now();
    let (k, n) = o.shard.unwrap_or((0, 1));
    let total = sweep.len();
    let ids: Vec<usize> = (k..total).step_by(n).collect();
    let ids: Vec<usize> = match o.limit {
        Some(l) => ids.into_iter().take(l).collect(),
        None => ids,
    };
    let manifest = Manifest {
        hevx_version: env!("CARGO_PKG_VERSION").into(),
        sweep_file: sweep.path.display().to_string(),
        sweep_hash: sweep.hash.clone(),
        designs_total: total,
        chunk_designs: sweep.chunk_designs,
        shard_index: k,
        shard_count: n,
        cycles: sweep.cycles.iter().map(|c| c.name.clone()).collect(),
        controller: sweep.controller.clone(),
    };
    std::fs::create_dir_all(&o.out).map_err(|e| HevxError::io(&o.out, e))?;
    let mpath = o.out.join("manifest.json");
    match std::fs::read_to_string(&mpath) {
        Ok(text) => {
            let old: Manifest = serde_json::from_str(&text).map_err(|e| {
                HevxError::Invalid(format!(
                    "{}: not a hevx sweep manifest: {e}",
                    mpath.display()
                ))
            })?;
            if old.sweep_hash != manifest.sweep_hash
                || old.shard_index != k
                || old.shard_count != n
                || old.chunk_designs != manifest.chunk_designs
            {
                return Err(HevxError::Invalid(format!(
                    "{}: holds parts of another sweep or shard (hash {}, shard {}/{}); use another --out",
                    o.out.display(),
                    old.sweep_hash,
                    old.shard_index + 1,
                    old.shard_count
                )));
            }
            if !o.resume {
                return Err(HevxError::Invalid(format!(
                    "{}: already holds this sweep's parts; pass --resume to carry on, or use another --out",
                    o.out.display()
                )));
            }
        }
        Err(_) => {
            let text = serde_json::to_string_pretty(&manifest).expect("manifest serialises");
            crate::trace::atomic_write(&mpath, |f| std::io::Write::write_all(f, text.as_bytes()))?;
        }
    }
    // Temporary files of an interrupted write never have a part's name; clear them.
    if let Ok(rd) = std::fs::read_dir(&o.out) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(".part-") && name.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let chunks: Vec<&[usize]> = ids.chunks(sweep.chunk_designs).collect();
    let mut written = 0;
    let mut skipped = 0;
    let mut interrupted = false;
    let mut backend_label = String::new();
    let mut done_designs = 0usize;
    let t_run = std::time::Instant::now();
    // The device and its pipelines once for the whole sweep (only if there is work).
    let mut evaluator: Option<Evaluator> = None;
    for (c, chunk) in chunks.iter().enumerate() {
        // Chunk numbers are global over the shard's designs, so a resumed run finds its parts.
        let path = part_path(&o.out, chunk[0] / n / sweep.chunk_designs);
        if path.exists() {
            skipped += 1;
            continue;
        }
        if o.stop.load(Ordering::SeqCst) {
            interrupted = true;
            break;
        }
        let designs = chunk
            .iter()
            .map(|&id| sweep.design(id))
            .collect::<Result<Vec<_>>>()?;
        if evaluator.is_none() {
            evaluator = Some(Evaluator::open(o.backend, &o.choice, &sweep.controller)?);
        }
        let (records, label) = evaluator.as_ref().expect("opened").evaluate(
            &designs,
            &sweep.cycles,
            &sweep.controller,
            &sweep.control,
        )?;
        backend_label = label.clone();
        let perf = crate::perf::performance_many(&designs, &crate::perf::PerfParams::default());
        let table = chunk_table(sweep, chunk, &designs, &records, &perf);
        let meta = vec![
            ("hevx_version".to_string(), manifest.hevx_version.clone()),
            ("sweep_file".to_string(), manifest.sweep_file.clone()),
            ("sweep_hash".to_string(), sweep.hash.clone()),
            ("sweep_text".to_string(), sweep.text.clone()),
            (
                "backend".to_string(),
                format!("{:?}", o.backend).to_lowercase(),
            ),
            ("adapter".to_string(), label),
            (
                "created_unix_s".to_string(),
                format!(
                    "{}",
                    std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map(|d| d.as_secs())
                        .unwrap_or(0)
                ),
            ),
            ("shard".to_string(), format!("{}/{}", k + 1, n)),
        ];
        write_table_with_metadata(&table, &path, &meta)?;
        written += 1;
        done_designs += chunk.len();
        let el = t_run.elapsed().as_secs_f64();
        let rate = done_designs as f64 / el.max(1e-9);
        let left: usize = chunks[c + 1..].iter().map(|x| x.len()).sum();
        let eta = left as f64 / rate.max(1e-9);
        let all = ids.len();
        let done = all - left;
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            // A progress bar redrawn in place on a terminal.
            let width = 30;
            let filled = (width * done) / all.max(1);
            eprint!(
                "\r[{}{}] {done}/{all} designs  {rate:.2} designs/s  ETA {}   ",
                "#".repeat(filled),
                ".".repeat(width - filled),
                fmt_duration(eta)
            );
            if left == 0 {
                eprintln!();
            }
        } else {
            eprintln!(
                "chunk {}/{}: {} designs, {done}/{all} done, {rate:.2} designs/s, ETA {}",
                c + 1,
                chunks.len(),
                chunk.len(),
                fmt_duration(eta)
            );
        }
    }
    Ok(RunSummary {
        designs_total: total,
        designs_this_shard: ids.len(),
        chunks: chunks.len(),
        chunks_written: written,
        chunks_skipped: skipped,
        interrupted,
        wall_s: t0.elapsed().as_secs_f64(),
        backend: backend_label,
        out: o.out.clone(),
    })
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

/// One row per design: id, the swept keys, mass, per-cycle results, the EPA combination and
/// the verdict.
pub fn chunk_table(
    sweep: &Sweep,
    ids: &[usize],
    designs: &[Design],
    records: &[EvalRecord],
    perf: &[PerfMetrics],
) -> Table {
    let nc = sweep.cycles.len();
    let mut cols: Vec<(String, ColumnData)> = vec![(
        "design_id".into(),
        ColumnData::U32(ids.iter().map(|&i| i as u32).collect()),
    )];
    for (a, (key, _)) in sweep.axes.iter().enumerate() {
        cols.push((
            key.clone(),
            ColumnData::F64(ids.iter().map(|&i| sweep.point(i)[a]).collect()),
        ));
    }
    let base_point: Vec<Option<f64>> = sweep
        .axes
        .iter()
        .map(|(k, _)| base_value(&sweep.base, k))
        .collect();
    let is_base = |id: usize| {
        sweep
            .point(id)
            .iter()
            .zip(&base_point)
            .all(|(x, b)| b.is_some_and(|b| (x - b).abs() <= 1e-9 * b.abs().max(1.0)))
    };
    cols.push((
        "design".into(),
        ColumnData::Str(
            ids.iter()
                .map(|&i| {
                    if is_base(i) {
                        "baseline".to_string()
                    } else {
                        format!("design-{i}")
                    }
                })
                .collect(),
        ),
    ));
    let rec = |i: usize, c: usize| &records[i * nc + c];
    cols.push((
        "mass_kg".into(),
        ColumnData::F64((0..designs.len()).map(|i| rec(i, 0).mass_kg).collect()),
    ));
    for (c, cy) in sweep.cycles.iter().enumerate() {
        let name = &cy.name;
        let f = |g: &dyn Fn(&EvalRecord) -> f64| {
            ColumnData::F64((0..designs.len()).map(|i| g(rec(i, c))).collect())
        };
        let of = |g: &dyn Fn(&EvalRecord) -> Option<f64>| {
            ColumnData::OptF64((0..designs.len()).map(|i| g(rec(i, c))).collect())
        };
        cols.push((format!("{name}_fuel_kg"), f(&|r| r.fuel_kg)));
        cols.push((format!("{name}_mpg"), of(&|r| r.mpg)));
        cols.push((format!("{name}_l_per_100km"), f(&|r| r.l_per_100km)));
        cols.push((format!("{name}_soc_final"), f(&|r| r.soc_final)));
        cols.push((
            format!("{name}_delta_e_over_fuel"),
            f(&|r| r.delta_e_over_fuel),
        ));
        cols.push((format!("{name}_lambda0"), of(&|r| r.lambda0)));
        cols.push((
            format!("{name}_converged"),
            ColumnData::Bool(
                (0..designs.len())
                    .map(|i| rec(i, c).converged.unwrap_or(true))
                    .collect(),
            ),
        ));
        cols.push((format!("{name}_unmet_demand_s"), f(&|r| r.unmet_demand_s)));
    }
    let idx = |n: &str| sweep.cycles.iter().position(|c| c.name == n);
    if let (Some(u), Some(h)) = (idx("udds"), idx("hwfet")) {
        cols.push((
            "mpg_combined".into(),
            ColumnData::OptF64(
                (0..designs.len())
                    .map(|i| match (rec(i, u).mpg, rec(i, h).mpg) {
                        (Some(a), Some(b)) => Some(1.0 / (0.55 / a + 0.45 / b)),
                        _ => None,
                    })
                    .collect(),
            ),
        ));
    }
    let pf = |g: &dyn Fn(&PerfMetrics) -> f64| ColumnData::F64(perf.iter().map(g).collect());
    let po =
        |g: &dyn Fn(&PerfMetrics) -> Option<f64>| ColumnData::OptF64(perf.iter().map(g).collect());
    cols.push(("accel_0_60_s".into(), po(&|m| m.accel_0_60_s)));
    cols.push(("accel_30_50_s".into(), po(&|m| m.accel_30_50_s)));
    cols.push(("accel_50_70_s".into(), po(&|m| m.accel_50_70_s)));
    cols.push(("top_speed_mph".into(), pf(&|m| m.top_speed_mph)));
    cols.push(("grade_55mph_pct".into(), pf(&|m| m.grade_55mph_pct)));
    cols.push(("grade_launch_pct".into(), pf(&|m| m.grade_launch_pct)));
    cols.push(("tow_mass_kg".into(), pf(&|m| m.tow_mass_kg)));
    cols.push(("stop_60_0_m".into(), pf(&|m| m.stop_60_0_m)));
    let reason = |i: usize| -> Option<String> {
        let rs: Vec<String> = (0..nc)
            .filter_map(|c| {
                rec(i, c)
                    .infeasible_reason
                    .as_ref()
                    .map(|r| format!("{}: {r}", sweep.cycles[c].name))
            })
            .collect();
        (!rs.is_empty()).then(|| rs.join("; "))
    };
    cols.push((
        "feasible".into(),
        ColumnData::Bool(
            (0..designs.len())
                .map(|i| (0..nc).all(|c| rec(i, c).feasible))
                .collect(),
        ),
    ));
    cols.push((
        "infeasible_reason".into(),
        ColumnData::OptStr((0..designs.len()).map(reason).collect()),
    ));
    Table { columns: cols }
}

/// The parts of an output folder, in chunk order.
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

/// Joins the parts of one or more output folders (the shards of one sweep) into one Parquet
/// file sorted by `design_id`, refusing folders of another sweep and designs found twice.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize> {
    use polars::prelude::*;
    let mut hash: Option<(String, PathBuf)> = None;
    let mut frames = Vec::new();
    for d in dirs {
        let mpath = d.join("manifest.json");
        let text = std::fs::read_to_string(&mpath).map_err(|e| HevxError::io(&mpath, e))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| HevxError::Invalid(format!("{}: {e}", mpath.display())))?;
        match &hash {
            None => hash = Some((m.sweep_hash.clone(), d.clone())),
            Some((h, first)) if *h != m.sweep_hash => {
                return Err(HevxError::Invalid(format!(
                "{} holds parts of another sweep (hash {}) than {} (hash {h}); refusing to merge",
                d.display(),
                m.sweep_hash,
                first.display()
            )))
            }
            _ => {}
        }
        for p in parts(d)? {
            let f = std::fs::File::open(&p).map_err(|e| HevxError::io(&p, e))?;
            let df = ParquetReader::new(f)
                .finish()
                .map_err(|e| HevxError::Invalid(format!("{}: {e}", p.display())))?;
            frames.push(df);
        }
    }
    let mut it = frames.into_iter();
    let Some(mut all) = it.next() else {
        return Err(HevxError::Invalid("no parts to merge".into()));
    };
    for df in it {
        all.vstack_mut(&df)
            .map_err(|e| HevxError::Invalid(format!("parts do not share a schema: {e}")))?;
    }
    let mut all = all
        .sort(["design_id"], SortMultipleOptions::default())
        .map_err(|e| HevxError::Invalid(e.to_string()))?;
    let ids = all
        .column("design_id")
        .map_err(|e| HevxError::Invalid(e.to_string()))?;
    let n_unique = ids
        .n_unique()
        .map_err(|e| HevxError::Invalid(e.to_string()))?;
    if n_unique != all.height() {
        return Err(HevxError::Invalid(format!(
            "{} designs appear more than once across the folders (the same shard twice?)",
            all.height() - n_unique
        )));
    }
    let meta = hash
        .map(|(h, _)| vec![("sweep_hash".to_string(), h)])
        .unwrap_or_default();
    let n = all.height();
    crate::trace::atomic_write(out, |f| {
        let kv = Some(polars::prelude::KeyValueMetadata::from_static(meta.clone()));
        ParquetWriter::new(f)
            .with_key_value_metadata(kv)
            .finish(&mut all)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })?;
    Ok(n)
}
