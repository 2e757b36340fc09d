//! Driveability as a sweep criterion: the `[driveability]` section of a sweep file, the
//! rate-limit axes (`limits.KEY`), and the dynamic model's manoeuvres run for every design of a
//! chunk, on all cores, into columns with units in their names.
//!
//! ```toml
//! [driveability]
//! manoeuvres = ["hard-accel", "tip-in"]   # any of `hevx drive --manoeuvre`
//! controller = "rules"                    # engine-only | rules (default rules)
//! weighting = "wd"                        # wd | bandpass (default wd)
//! step_s = 0.001                          # integrator step (default: the base's, 0.001)
//! [driveability.limits]                   # rate limits every design gets (none by default)
//! isa_rate_max_nm_s = 100
//! [axes]
//! "limits.air_rate_max_kg_s2" = [0.01, 0.05, inf]   # inf (or -inf for a lower limit): none
//! ```
//!
//! Every manoeuvre gives the columns of [`metrics_of`] prefixed with its name (`hard-accel` →
//! `hard_accel_…`) and a `…_reason` column: null where every metric exists, otherwise why
//! those that do not are NaN (the design never reached 60 mph, the run failed). A metric is
//! never made up. `docs/model.md` §10 (the dynamic model) and §8 (the metrics).

use std::path::Path;

use rayon::prelude::*;
use serde::Deserialize;

use crate::control::ControllerKind;
use crate::design::Design;
use crate::dynamic::manoeuvre::{Scenario, MANOEUVRES};
use crate::dynamic::metrics::Weighting;
use crate::dynamic::sim::{drive, DriveOptions, DriveSummary};
use crate::dynamic::supervisor::{RateLimits, LIMIT_KEYS};
use crate::dynamic::DynamicParams;
use crate::error::{HevxError, Result};
use crate::io::trace::ColumnData;

/// The controllers a sweep's manoeuvres run under.
pub const SWEEP_CONTROLLERS: [ControllerKind; 2] =
    [ControllerKind::EngineOnly, ControllerKind::Rules];

/// The prefix of a rate-limit axis: `limits.isa_rate_max_nm_s`.
pub const LIMIT_AXIS_PREFIX: &str = "limits.";

/// The `[driveability]` section as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveabilityFile {
    pub manoeuvres: Vec<String>,
    #[serde(default = "default_controller")]
    pub controller: String,
    #[serde(default = "default_weighting")]
    pub weighting: String,
    pub step_s: Option<f64>,
    #[serde(default)]
    pub limits: toml::Table,
}

fn default_controller() -> String {
    ControllerKind::Rules.name().into()
}
fn default_weighting() -> String {
    "wd".into()
}

/// A checked `[driveability]` section.
#[derive(Debug, Clone)]
pub struct Driveability {
    /// (name as written, scenario) in file order.
    pub manoeuvres: Vec<(String, Scenario)>,
    pub controller: ControllerKind,
    pub weighting: Weighting,
    /// The dynamic model's parameters: the base design's `[dynamic]` section, with `step_s`
    /// and the section's limits applied.
    pub params: DynamicParams,
}

fn err(file: &Path, key: &str, message: impl Into<String>) -> HevxError {
    HevxError::Design {
        file: file.to_path_buf(),
        key: key.to_string(),
        message: message.into(),
    }
}

impl Driveability {
    /// Checks the section against the base design's dynamic parameters `base`: every problem
    /// (an unknown manoeuvre, weighting, controller or limit key, a limit of the wrong sign, a
    /// step the integrator cannot take) is reported naming the key and value.
    pub fn from_file(
        file: DriveabilityFile,
        base: DynamicParams,
        path: &Path,
    ) -> Result<Driveability> {
        if file.manoeuvres.is_empty() {
            return Err(err(
                path,
                "driveability.manoeuvres",
                format!("value []: name at least one of {}", MANOEUVRES.join(", ")),
            ));
        }
        let mut manoeuvres: Vec<(String, Scenario)> = Vec::new();
        for name in &file.manoeuvres {
            if manoeuvres.iter().any(|(n, _)| n == name) {
                return Err(err(
                    path,
                    "driveability.manoeuvres",
                    format!("value \"{name}\" is named twice"),
                ));
            }
            let s = Scenario::manoeuvre(name).map_err(|e| {
                err(
                    path,
                    "driveability.manoeuvres",
                    format!("value \"{name}\": {e}"),
                )
            })?;
            manoeuvres.push((name.clone(), s));
        }
        let controller: ControllerKind = file.controller.parse().map_err(|e| {
            err(
                path,
                "driveability.controller",
                format!("value \"{}\": {e}", file.controller),
            )
        })?;
        if !SWEEP_CONTROLLERS.contains(&controller) {
            let known: Vec<&str> = SWEEP_CONTROLLERS.iter().map(|k| k.name()).collect();
            return Err(err(
                path,
                "driveability.controller",
                format!(
                    "value \"{}\": a sweep's manoeuvres run {} (ecms shoots its co-state on a \
                     whole cycle: hevx drive --cycle NAME --controller ecms)",
                    file.controller,
                    known.join(", ")
                ),
            ));
        }
        let weighting = Weighting::parse(&file.weighting).ok_or_else(|| {
            err(
                path,
                "driveability.weighting",
                format!("value \"{}\": use wd or bandpass", file.weighting),
            )
        })?;
        let mut params = base;
        if let Some(h) = file.step_s {
            params.integrator.step_s = h;
        }
        for (key, v) in &file.limits {
            let key_path = format!("driveability.limits.{key}");
            let x = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| err(path, &key_path, format!("value {v}: not a number")))?;
            params.limits = with_limit(&params.limits, key, x)
                .map_err(|e| err(path, &key_path, e.to_string()))?;
        }
        params.validate().map_err(|e| {
            err(
                path,
                if file.step_s.is_some() {
                    "driveability.step_s"
                } else {
                    "driveability"
                },
                e.to_string(),
            )
        })?;
        Ok(Driveability {
            manoeuvres,
            controller,
            weighting,
            params,
        })
    }

    /// The column names, in order.
    pub fn column_names(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, _) in &self.manoeuvres {
            let p = prefix(name);
            for m in metrics_of(name) {
                out.push(format!("{p}_{}", m.suffix));
            }
            out.push(format!("{p}_reason"));
        }
        out
    }

    /// Runs every manoeuvre for every design (`limits[i]` are design i's rate limits) on all
    /// cores, and returns the columns of [`Driveability::column_names`].
    pub fn evaluate(&self, designs: &[Design], limits: &[RateLimits]) -> Vec<(String, ColumnData)> {
        assert_eq!(designs.len(), limits.len(), "one limit set per design");
        let jobs: Vec<(usize, usize)> = (0..designs.len())
            .flat_map(|d| (0..self.manoeuvres.len()).map(move |m| (d, m)))
            .collect();
        let runs: Vec<Result<DriveSummary>> = jobs
            .par_iter()
            .map(|&(d, m)| {
                let opts = DriveOptions {
                    controller: self.controller,
                    limits: limits[d].clone(),
                    weighting: self.weighting,
                    keep_trace: false,
                    ..DriveOptions::default()
                };
                drive(&designs[d], &self.params, &self.manoeuvres[m].1, &opts).map(|r| r.summary)
            })
            .collect();
        let n_m = self.manoeuvres.len();
        let mut cols = Vec::new();
        for (m, (name, _)) in self.manoeuvres.iter().enumerate() {
            let p = prefix(name);
            let specs = metrics_of(name);
            let mut values: Vec<Vec<f64>> = vec![Vec::with_capacity(designs.len()); specs.len()];
            let mut reasons: Vec<Option<String>> = Vec::with_capacity(designs.len());
            for d in 0..designs.len() {
                let (row, reason) = row_of(&specs, &runs[d * n_m + m]);
                for (col, x) in values.iter_mut().zip(row) {
                    col.push(x);
                }
                reasons.push(reason);
            }
            for (spec, col) in specs.iter().zip(values) {
                cols.push((format!("{p}_{}", spec.suffix), ColumnData::F64(col)));
            }
            cols.push((format!("{p}_reason"), ColumnData::OptStr(reasons)));
        }
        cols
    }
}

/// `limits` with `key` set to `value`: ±∞ of the limit's sign means no limit; anything else
/// is checked by [`RateLimits::set`] (the key known, upper limits > 0, lower < 0).
pub fn with_limit(limits: &RateLimits, key: &str, value: f64) -> Result<RateLimits> {
    let mut out = limits.clone();
    let upper = key.contains("_max_");
    if LIMIT_KEYS.contains(&key) && value.is_infinite() && (value > 0.0) == upper {
        let mut none = RateLimits::default();
        for (k, v) in out.entries() {
            if let (true, Some(v)) = (k != key, v) {
                none.set(k, v)?;
            }
        }
        return Ok(none);
    }
    out.set(key, value)?;
    Ok(out)
}

/// A manoeuvre's name as a column prefix: `hard-accel` → `hard_accel`.
pub fn prefix(manoeuvre: &str) -> String {
    manoeuvre.replace('-', "_")
}

/// One metric column of a manoeuvre: its name after the prefix, how to read it from a run's
/// summary, and what it means when the summary has none.
pub struct Metric {
    pub suffix: &'static str,
    pub read: fn(&DriveSummary) -> Option<f64>,
    pub missing: &'static str,
}

const fn metric(
    suffix: &'static str,
    read: fn(&DriveSummary) -> Option<f64>,
    missing: &'static str,
) -> Metric {
    Metric {
        suffix,
        read,
        missing,
    }
}

/// Metrics every manoeuvre reports (in the section's weighting where it has one).
const COMMON: [Metric; 8] = [
    metric("vdv_m_s1_75", |s| Some(s.vdv_m_s1_75), ""),
    metric("rms_m_s2", |s| Some(s.rms_m_s2), ""),
    metric("mtvv_m_s2", |s| Some(s.mtvv_m_s2), ""),
    metric("jerk_max_m_s3", |s| Some(s.jerk_max_m_s3), ""),
    metric("jerk_min_m_s3", |s| Some(s.jerk_min_m_s3), ""),
    metric("accel_peak_m_s2", |s| Some(s.accel_peak_m_s2), ""),
    metric("decel_peak_m_s2", |s| Some(s.decel_peak_m_s2), ""),
    metric("fuel_kg", |s| Some(s.fuel_kg), ""),
];

const HARD_ACCEL: [Metric; 4] = [
    metric(
        "0_60_s",
        |s| s.accel_0_60_s,
        "never reached 60 mph before braking",
    ),
    metric(
        "stop_m",
        |s| s.stopping_distance_m,
        "did not come to a stop",
    ),
    metric(
        "stop_60_0_m",
        |s| s.stopping_60_0_m,
        "did not brake from 60 mph to a stop",
    ),
    metric("top_speed_mps", |s| Some(s.top_speed_mps), ""),
];

const PASSING_30_50: [Metric; 1] = [metric(
    "s",
    |s| s.accel_30_50_s,
    "never reached 50 mph in the manoeuvre",
)];

const PASSING_50_70: [Metric; 1] = [metric(
    "s",
    |s| s.accel_50_70_s,
    "never reached 70 mph in the manoeuvre",
)];

const GRADEABILITY: [Metric; 1] = [metric(
    "55mph_pct",
    |s| s.gradeability_55mph_pct,
    "held 55 mph on every grade of the ramp",
)];

/// Why the tip-in metrics are missing (they come from one response, [`crate::dynamic::metrics::tip_in`]).
const NO_TIP_IN: &str = "no tip-in response (the acceleration did not rise)";

const TIP_IN: [Metric; 4] = [
    metric("delay_s", |s| s.tip_in.map(|t| t.delay_s), NO_TIP_IN),
    metric(
        "overshoot_pct",
        |s| s.tip_in.map(|t| t.overshoot_pct),
        NO_TIP_IN,
    ),
    metric("sag_pct", |s| s.tip_in.map(|t| t.sag_pct), NO_TIP_IN),
    metric(
        "rise_m_s2",
        |s| s.tip_in.map(|t| t.accel_rise_m_s2),
        NO_TIP_IN,
    ),
];

/// The metric columns of a manoeuvre: its own, then [`COMMON`].
pub fn metrics_of(manoeuvre: &str) -> Vec<&'static Metric> {
    let own: &'static [Metric] = match manoeuvre {
        "hard-accel" => &HARD_ACCEL,
        "passing-30-50" => &PASSING_30_50,
        "passing-50-70" => &PASSING_50_70,
        "gradeability" => &GRADEABILITY,
        "tip-in" => &TIP_IN,
        _ => &[],
    };
    own.iter().chain(COMMON.iter()).collect()
}

/// One design's values of `specs` and the reason for those that are NaN.
fn row_of(specs: &[&Metric], run: &Result<DriveSummary>) -> (Vec<f64>, Option<String>) {
    match run {
        Err(e) => (
            vec![f64::NAN; specs.len()],
            Some(format!("the run failed: {e}")),
        ),
        Ok(s) => {
            let mut why: Vec<&str> = Vec::new();
            let row = specs
                .iter()
                .map(|m| match (m.read)(s) {
                    Some(x) if x.is_finite() => x,
                    Some(_) => {
                        why.push("a metric is not finite");
                        f64::NAN
                    }
                    None => {
                        why.push(m.missing);
                        f64::NAN
                    }
                })
                .collect();
            why.dedup();
            let reason = (!why.is_empty()).then(|| why.join("; "));
            (row, reason)
        }
    }
}
