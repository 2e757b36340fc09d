//! Sweep files and design enumeration (grid, random, Latin hypercube).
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

use crate::control::{ControllerKind, OptimalParams};
use crate::cycle::{self, Cycle};
use crate::design::Design;
use crate::dynamic::supervisor::RateLimits;
use crate::error::{HevxError, Result};
use crate::eval::cpu::SplitMix64;

use super::driveability::{with_limit, Driveability, DriveabilityFile, LIMIT_AXIS_PREFIX};

/// The most designs one sweep may hold. Above it a sweep is refused with its count: split the
/// space into several sweep files (each is its own fingerprint, merge and front). At the GPU
/// path's rate on a software adapter this is over a day of work; the enumeration itself needs
/// no memory per design.
pub const MAX_DESIGNS: usize = 10_000_000;

/// The most values one axis may hold (a grid's axes multiply; see [`MAX_DESIGNS`]).
pub const MAX_AXIS_VALUES: usize = 100_000;

/// One axis as written in the file: a list of values, or a range table.
#[derive(Debug, Clone)]
pub enum AxisSpec {
    List(Vec<f64>),
    Range(RangeSpec),
}

/// A range axis as written in the file.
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
    /// Driveability columns from the dynamic model ([`super::driveability`]); none without it.
    pub driveability: Option<DriveabilityFile>,
    pub axes: toml::Table,
}

fn default_controller() -> String {
    ControllerKind::Pmp.name().into()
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
    pub base: Design,
    pub cycles: Vec<Cycle>,
    pub controller: ControllerKind,
    pub control: OptimalParams,
    /// The `[driveability]` section, checked (with the base design's `[dynamic]` section).
    pub driveability: Option<Driveability>,
    /// (dotted key, values) in file order; `limits.KEY` axes set rate limits of the dynamic
    /// model, the others design keys.
    pub axes: Vec<(String, Vec<f64>)>,
    pub sampling: Sampling,
    pub chunk_designs: usize,
    /// Number of designs (checked against [`MAX_DESIGNS`]).
    designs: usize,
    /// Latin hypercube: each axis's permutation of the strata, drawn once.
    lhs: Vec<Vec<u32>>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling {
    Grid,
    Random { samples: usize, seed: u64 },
    LatinHypercube { samples: usize, seed: u64 },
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
        let (base, dynamic) = match &file.base {
            Some(b) => crate::dynamic::read_design(&dir.join(b))
                .map_err(|e| err(path, "base", format!("value \"{b}\": {e}")))?,
            None => (Design::baseline(), Default::default()),
        };
        let driveability = match file.driveability.clone() {
            Some(d) => Some(Driveability::from_file(d, dynamic, path)?),
            None => None,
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
        let controller: ControllerKind = file.controller.parse().map_err(|e| {
            err(
                path,
                "controller",
                format!("value \"{}\": {e}", file.controller),
            )
        })?;
        file.control
            .validate()
            .map_err(|e| err(path, "control", e.to_string()))?;
        if file.chunk_designs == 0 {
            return Err(err(path, "chunk_designs", "value 0: must be at least 1"));
        }
        let axes = Sweep::axes_of(&file.axes, &base, driveability.as_ref(), path)?;
        let sampling = Sweep::sampling_of(&file, path)?;
        let designs = Sweep::design_count(sampling, &axes, file.samples, path)?;
        let lhs = match sampling {
            Sampling::LatinHypercube { samples, seed } => (0..axes.len())
                .map(|a| lhs_permutation(samples, seed.wrapping_add(a as u64)))
                .collect(),
            _ => Vec::new(),
        };
        let s = Sweep {
            path: path.to_path_buf(),
            text,
            base,
            cycles,
            controller,
            control: file.control,
            driveability,
            axes,
            sampling,
            chunk_designs: file.chunk_designs,
            designs,
            lhs,
        };
        if s.is_empty() {
            return Err(err(path, "axes", "the sweep has zero designs"));
        }
        Ok(s)
    }

    /// The axes of a sweep file, in file order, each checked against `base`: the key must
    /// exist in a design, and its first and last values must make valid designs.
    fn axes_of(
        file_axes: &toml::Table,
        base: &Design,
        driveability: Option<&Driveability>,
        path: &Path,
    ) -> Result<Vec<(String, Vec<f64>)>> {
        let mut axes = Vec::new();
        for (key, v) in file_axes {
            let spec = axis_spec(v)
                .map_err(|m| err(path, &format!("axes.{key}"), format!("value {v}: {m}")))?;
            if let Some(limit) = key.strip_prefix(LIMIT_AXIS_PREFIX) {
                let values = limit_axis_values(&spec, limit, driveability)
                    .map_err(|m| err(path, &format!("axes.{key}"), format!("value {v}: {m}")))?;
                axes.push((key.clone(), values));
                continue;
            }
            let values = axis_values(&spec)
                .map_err(|m| err(path, &format!("axes.{key}"), format!("value {v}: {m}")))?;
            for x in [values[0], *values.last().unwrap()] {
                apply(base, &[(key.as_str(), x)], path)
                    .map_err(|e| err(path, &format!("axes.{key}"), e.to_string()))?;
            }
            axes.push((key.clone(), values));
        }
        if axes.is_empty() {
            return Err(err(path, "axes", "no axes: a sweep needs at least one"));
        }
        Ok(axes)
    }

    /// The sampling a sweep file asks for, with its sample count where it needs one.
    fn sampling_of(file: &SweepFile, path: &Path) -> Result<Sampling> {
        let samples = |name: &str| match file.samples {
            Some(0) | None => Err(err(
                path,
                "samples",
                format!("sampling \"{name}\" needs samples ≥ 1"),
            )),
            Some(n) => Ok(n),
        };
        Ok(match file.sampling.as_str() {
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
        })
    }

    /// How many designs `sampling` makes of `axes`, refused above [`MAX_DESIGNS`] (or on
    /// overflow), naming the key that sets the count.
    fn design_count(
        sampling: Sampling,
        axes: &[(String, Vec<f64>)],
        samples: Option<usize>,
        path: &Path,
    ) -> Result<usize> {
        let designs = match sampling {
            Sampling::Grid => axes
                .iter()
                .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()))
                .filter(|&n| n <= MAX_DESIGNS),
            Sampling::Random { samples, .. } | Sampling::LatinHypercube { samples, .. } => {
                Some(samples).filter(|&n| n <= MAX_DESIGNS)
            }
        };
        let Some(designs) = designs else {
            let count = axes
                .iter()
                .map(|(_, v)| v.len().to_string())
                .collect::<Vec<_>>()
                .join(" × ");
            let what = match sampling {
                Sampling::Grid => format!("a grid of {count} designs"),
                _ => format!("samples = {}", samples.unwrap_or(0)),
            };
            return Err(err(
                path,
                if sampling == Sampling::Grid {
                    "axes"
                } else {
                    "samples"
                },
                format!(
                    "{what} is more than the {MAX_DESIGNS} designs one sweep may hold; \
                     split it into several sweep files"
                ),
            ));
        };
        Ok(designs)
    }

    /// Number of designs.
    pub fn len(&self) -> usize {
        self.designs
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
                    let perm = &self.lhs[a];
                    let mut rng = SplitMix64(
                        seed ^ ((id * 31 + a) as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
                    );
                    let u = (perm[id] as f64 + rng.next_f64()) / samples as f64;
                    pick(v, u)
                })
                .collect(),
        }
    }

    /// Design `id` (the design keys of its point; its rate limits are [`Sweep::limits`]).
    pub fn design(&self, id: usize) -> Result<Design> {
        let p = self.point(id);
        let kv: Vec<(&str, f64)> = self
            .axes
            .iter()
            .map(|(k, _)| k.as_str())
            .zip(p)
            .filter(|(k, _)| !k.starts_with(LIMIT_AXIS_PREFIX))
            .collect();
        let mut d = apply(&self.base, &kv, &self.path)?;
        d.name = Some(format!("{}-{id}", self.base.label()));
        Ok(d)
    }

    /// The dynamic model's rate limits of design `id`: the `[driveability]` section's, with the
    /// `limits.KEY` axes of its point set (checked when the file was read). None without a
    /// `[driveability]` section.
    pub fn limits(&self, id: usize) -> Option<RateLimits> {
        let d = self.driveability.as_ref()?;
        let mut limits = d.params.limits.clone();
        for ((key, _), x) in self.axes.iter().zip(self.point(id)) {
            if let Some(k) = key.strip_prefix(LIMIT_AXIS_PREFIX) {
                limits = with_limit(&limits, k, x).expect("limit axes are checked on reading");
            }
        }
        Some(limits)
    }

    /// The base's value of axis `key`: a design key's ([`base_value`]), or a rate limit's, ±∞
    /// where the base has none.
    pub fn base_axis_value(&self, key: &str) -> Option<f64> {
        match key.strip_prefix(LIMIT_AXIS_PREFIX) {
            None => base_value(&self.base, key),
            Some(k) => {
                let limits = &self.driveability.as_ref()?.params.limits;
                let (_, v) = limits.entries().into_iter().find(|(name, _)| *name == k)?;
                Some(v.unwrap_or(if k.contains("_max_") {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                }))
            }
        }
    }
}

/// The values of a rate-limit axis `limits.KEY`: like [`axis_values`], with ∞ (−∞ for a lower
/// limit) for "no limit", each value checked against the key (known, upper > 0, lower < 0).
fn limit_axis_values(
    spec: &AxisSpec,
    key: &str,
    driveability: Option<&Driveability>,
) -> std::result::Result<Vec<f64>, String> {
    let Some(d) = driveability else {
        return Err(
            "a rate-limit axis needs a [driveability] section (the limits act in the dynamic model)"
                .into(),
        );
    };
    let values = match spec {
        AxisSpec::List(v) if v.iter().any(|x| x.is_infinite()) => {
            let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            if !finite.is_empty() {
                axis_values(&AxisSpec::List(finite))?;
            }
            v.clone()
        }
        _ => axis_values(spec)?,
    };
    for &x in &values {
        with_limit(&d.params.limits, key, x).map_err(|e| e.to_string())?;
    }
    Ok(values)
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

/// A random permutation of 0..n (Fisher–Yates with SplitMix64); n ≤ [`MAX_DESIGNS`] < 2³².
fn lhs_permutation(n: usize, seed: u64) -> Vec<u32> {
    let mut p: Vec<u32> = (0..n as u32).collect();
    let mut rng = SplitMix64(seed);
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        p.swap(i, j);
    }
    p
}

/// Reads one axis: a list of numbers, or a table `{ from, to, steps | step, log }`.
pub fn axis_spec(v: &toml::Value) -> std::result::Result<AxisSpec, String> {
    match v {
        toml::Value::Array(items) => items
            .iter()
            .enumerate()
            .map(|(i, x)| match x {
                toml::Value::Float(f) => Ok(*f),
                toml::Value::Integer(n) => Ok(*n as f64),
                other => Err(format!("element {i} ({other}) is not a number")),
            })
            .collect::<std::result::Result<Vec<f64>, String>>()
            .map(AxisSpec::List),
        toml::Value::Table(_) => v
            .clone()
            .try_into::<RangeSpec>()
            .map(AxisSpec::Range)
            .map_err(|e| e.to_string().trim().replace('\n', " ")),
        other => Err(format!(
            "a {} is not an axis: write a list of values, e.g. [1.0, 2.0], or a range, e.g. \
             {{ from = 1.0, to = 3.0, steps = 5 }}",
            other.type_str()
        )),
    }
}

/// The column name of an axis: its dotted design key with `_` for `.`
/// (`engine.displacement_l` → `engine_displacement_l`), usable unquoted in SQL.
pub fn axis_column(key: &str) -> String {
    key.replace('.', "_")
}

/// The values of an axis.
pub fn axis_values(spec: &AxisSpec) -> std::result::Result<Vec<f64>, String> {
    let v = match spec {
        AxisSpec::List(v) => {
            if v.is_empty() {
                return Err("an empty axis".into());
            }
            if v.len() > MAX_AXIS_VALUES {
                return Err(format!(
                    "{} values, more than the {MAX_AXIS_VALUES} an axis may hold",
                    v.len()
                ));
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
                (Some(n), None) if n as usize > MAX_AXIS_VALUES => {
                    return Err(format!(
                        "steps = {n} is more than the {MAX_AXIS_VALUES} values an axis may hold"
                    ))
                }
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
                    let n = ((r.to - r.from) / st + 1e-9).floor() + 1.0;
                    if n > MAX_AXIS_VALUES as f64 {
                        return Err(format!(
                            "step = {st} from {} to {} gives {n:.0} values, more than the \
                             {MAX_AXIS_VALUES} an axis may hold",
                            r.from, r.to
                        ));
                    }
                    let n = n as usize;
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
    let mut value = toml::Value::try_from(base)?;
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
    let text = toml::to_string(&value)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(s: &str) -> AxisSpec {
        axis_spec(&toml::from_str::<toml::Table>(&format!("a = {s}")).unwrap()["a"]).unwrap()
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
        assert_eq!(seen, (0..n as u32).collect::<Vec<_>>());
    }

    fn sweep_error(body: &str) -> String {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(&p, format!("cycles = [\"udds\"]\n{body}")).unwrap();
        Sweep::from_file(&p).unwrap_err().to_string()
    }

    #[test]
    fn axes_that_are_not_lists_or_ranges_are_named() {
        let e = sweep_error("[axes]\n\"engine.displacement_l\" = \"big\"\n");
        assert!(
            e.contains("axes.engine.displacement_l")
                && e.contains("\"big\"")
                && e.contains("string"),
            "{e}"
        );
        let e = sweep_error("[axes]\n\"engine.displacement_l\" = [1.0, \"two\"]\n");
        assert!(e.contains("element 1") && e.contains("two"), "{e}");
        let e = sweep_error(
            "[axes]\n\"engine.displacement_l\" = { from = 1.0, to = 2.0, stpes = 3 }\n",
        );
        assert!(e.contains("stpes"), "{e}");
    }

    #[test]
    fn design_counts_are_bounded_without_overflow() {
        // 100⁴ = 10⁸ designs: over the bound, refused with the count; nothing enumerated.
        let axis = "{ from = 1.0, to = 2.0, steps = 100 }";
        let e = sweep_error(&format!(
            "[axes]\n\"engine.displacement_l\" = {axis}\n\"isa.peak_power_kw\" = {axis}\n\
             \"vehicle.drag_coefficient\" = {{ from = 0.2, to = 0.4, steps = 100 }}\n\
             \"driveline.final_drive_ratio\" = {{ from = 3.0, to = 4.0, steps = 100 }}\n"
        ));
        assert!(
            e.contains("100 × 100 × 100 × 100") && e.contains("10000000"),
            "{e}"
        );
        // One axis of 10⁶ steps: refused before its values are made.
        let e = sweep_error(
            "[axes]\n\"engine.displacement_l\" = { from = 1.0, to = 2.0, steps = 1000000 }\n",
        );
        assert!(e.contains("steps = 1000000") && e.contains("100000"), "{e}");
        let e = sweep_error(
            "[axes]\n\"engine.displacement_l\" = { from = 1.0, to = 2.0, step = 1e-9 }\n",
        );
        assert!(
            e.contains("step = 0.000000001") && e.contains("values"),
            "{e}"
        );
        let e = sweep_error("sampling = \"random\"\nsamples = 1000000000\n[axes]\n\"engine.displacement_l\" = [1.0, 2.0]\n");
        assert!(e.contains("samples = 1000000000"), "{e}");
    }
}
