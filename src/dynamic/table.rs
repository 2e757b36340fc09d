//! The rate-limit study of seed §5.2.2: seed Table 5.2 for a design — the hard
//! acceleration/deceleration manoeuvre with no limit (baseline), with each of the eight rate
//! limits of the control variables alone (air-mass flow ±0.01 kg/s², ISA torque ±50 N·m/s, brake
//! torque ±50 N·m/s, CVT ratio ±0.025 1/s), and with the seed's "promising" combination of
//! Table 5.3 (air +0.05 kg/s², ISA +100/−50 N·m/s, brake +500 N·m/s). One row per case, the
//! metrics as columns, the seed's values beside them. The rows run in parallel.
//!
//! `docs/model.md` §10.2 (rate limits) and §9 (the seed's Table 5.2).

use rayon::prelude::*;
use serde::Serialize;

use crate::design::Design;
use crate::error::Result;
use crate::io::trace::{ColumnData, Table};

use super::manoeuvre::Scenario;
use super::metrics::Weighting;
use super::sim::{drive, DriveOptions, DriveSummary};
use super::supervisor::RateLimits;
use super::DynamicParams;

/// Seed Table B.2: resonance ranges with the converter locked and open, Hz.
pub const SEED_TABLE_B2: [(f64, f64); 2] = [(2.45, 7.46), (3.90, 8.51)];

/// One row of seed Table 5.2 as printed (fuel economy is given as a number only for the
/// baseline; the other rows give arrows, kept as text).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeedRow {
    pub row: &'static str,
    pub fuel_economy: &'static str,
    pub accel_0_60_s: f64,
    pub top_speed_mph: f64,
    pub stopping_distance_m: f64,
    pub accel_peak_m_s2: f64,
    pub decel_peak_m_s2: f64,
    pub vdv_m_s1_75: f64,
    pub rms_m_s2: f64,
}

const fn seed(row: &'static str, fuel_economy: &'static str, v: [f64; 7]) -> SeedRow {
    SeedRow {
        row,
        fuel_economy,
        accel_0_60_s: v[0],
        top_speed_mph: v[1],
        stopping_distance_m: v[2],
        accel_peak_m_s2: v[3],
        decel_peak_m_s2: v[4],
        vdv_m_s1_75: v[5],
        rms_m_s2: v[6],
    }
}

/// Seed Table 5.2 (its "MTVV" columns are the peak acceleration and deceleration).
pub const SEED_TABLE_5_2: [SeedRow; 10] = [
    seed(
        "baseline",
        "9.80",
        [8.64, 100.88, 183.35, 7.70, -6.37, 1.97, 0.144],
    ),
    seed(
        "air upper 0.01",
        "↑↑",
        [12.20, 100.85, 183.35, 3.35, -6.37, 1.31, 0.098],
    ),
    seed(
        "air lower -0.01",
        "↓↓↓",
        [8.64, 100.88, 339.55, 7.70, -3.77, 1.99, 0.160],
    ),
    seed(
        "isa upper 50",
        "↓",
        [9.60, 100.88, 183.35, 5.85, -6.37, 1.58, 0.121],
    ),
    seed(
        "isa lower -50",
        "↑↑",
        [8.64, 100.88, 186.11, 7.70, -6.37, 1.94, 0.140],
    ),
    seed(
        "brake upper 50",
        "↑↑↑",
        [8.64, 100.88, 398.11, 7.70, -3.75, 1.88, 0.121],
    ),
    seed(
        "brake lower -50",
        "same",
        [8.64, 100.88, 183.35, 7.70, -6.37, 1.96, 0.139],
    ),
    seed(
        "cvt upper 0.025",
        "→",
        [8.64, 100.88, 183.35, 7.70, -6.37, 1.97, 0.144],
    ),
    seed(
        "cvt lower -0.025",
        "↓",
        [8.64, 100.88, 206.10, 7.70, -5.61, 1.97, 0.144],
    ),
    seed(
        "promising (5.3)",
        "↑↑↑",
        [9.57, 100.88, 283.57, 5.32, -6.09, 0.90, 0.07],
    ),
];

/// The cases of Table 5.2 with the rate limits of each, in the seed's order.
pub fn table_5_2_cases() -> Vec<(&'static str, RateLimits)> {
    let one = |f: fn(&mut RateLimits)| {
        let mut l = RateLimits::default();
        f(&mut l);
        l
    };
    vec![
        ("baseline", RateLimits::default()),
        ("air upper 0.01", one(|l| l.air_rate_max_kg_s2 = Some(0.01))),
        (
            "air lower -0.01",
            one(|l| l.air_rate_min_kg_s2 = Some(-0.01)),
        ),
        ("isa upper 50", one(|l| l.isa_rate_max_nm_s = Some(50.0))),
        ("isa lower -50", one(|l| l.isa_rate_min_nm_s = Some(-50.0))),
        (
            "brake upper 50",
            one(|l| l.brake_rate_max_nm_s = Some(50.0)),
        ),
        (
            "brake lower -50",
            one(|l| l.brake_rate_min_nm_s = Some(-50.0)),
        ),
        (
            "cvt upper 0.025",
            one(|l| l.cvt_rate_max_per_s = Some(0.025)),
        ),
        (
            "cvt lower -0.025",
            one(|l| l.cvt_rate_min_per_s = Some(-0.025)),
        ),
        (
            "promising (5.3)",
            RateLimits {
                air_rate_max_kg_s2: Some(0.05),
                isa_rate_max_nm_s: Some(100.0),
                isa_rate_min_nm_s: Some(-50.0),
                brake_rate_max_nm_s: Some(500.0),
                ..RateLimits::default()
            },
        ),
    ]
}

/// One case run.
#[derive(Debug, Clone)]
pub struct LimitRun {
    pub row: String,
    pub limits: RateLimits,
    pub summary: DriveSummary,
}

/// Runs every case of [`table_5_2_cases`] on the hard acceleration/deceleration manoeuvre.
pub fn rate_limit_table(
    design: &Design,
    params: &DynamicParams,
    controller: crate::control::ControllerKind,
    weighting: Weighting,
) -> Result<Vec<LimitRun>> {
    let scenario = Scenario::manoeuvre("hard-accel")?;
    table_5_2_cases()
        .into_par_iter()
        .map(|(row, limits)| {
            let opts = DriveOptions {
                controller,
                limits: limits.clone(),
                weighting,
                keep_trace: false,
                ..DriveOptions::default()
            };
            let r = drive(design, params, &scenario, &opts)?;
            Ok(LimitRun {
                row: row.to_string(),
                limits,
                summary: r.summary,
            })
        })
        .collect()
}

/// A row of the table as printed and written.
#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    pub row: String,
    pub limits: String,
    pub mpg: Option<f64>,
    pub mpg_soc_corrected: Option<f64>,
    pub accel_0_60_s: Option<f64>,
    pub top_speed_mph: f64,
    pub stopping_distance_m: Option<f64>,
    pub accel_peak_m_s2: f64,
    pub decel_peak_m_s2: f64,
    pub mtvv_m_s2: f64,
    pub vdv_m_s1_75: f64,
    pub rms_m_s2: f64,
    pub jerk_max_m_s3: f64,
    pub jerk_min_m_s3: f64,
    pub seed_fuel_economy: Option<&'static str>,
    pub seed_mpg: Option<f64>,
    pub seed_accel_0_60_s: Option<f64>,
    pub seed_top_speed_mph: Option<f64>,
    pub seed_stopping_distance_m: Option<f64>,
    pub seed_accel_peak_m_s2: Option<f64>,
    pub seed_decel_peak_m_s2: Option<f64>,
    pub seed_vdv_m_s1_75: Option<f64>,
    pub seed_rms_m_s2: Option<f64>,
}

/// The runs as table rows, with the seed's values where the row is one of its.
pub fn table_rows(runs: &[LimitRun]) -> Vec<TableRow> {
    runs.iter()
        .map(|r| {
            let s = &r.summary;
            let sd = SEED_TABLE_5_2.iter().find(|x| x.row == r.row);
            TableRow {
                row: r.row.clone(),
                limits: r.limits.label(),
                mpg: s.mpg,
                mpg_soc_corrected: s.mpg_soc_corrected,
                accel_0_60_s: s.accel_0_60_s,
                top_speed_mph: s.top_speed_mph,
                stopping_distance_m: s.stopping_distance_m,
                accel_peak_m_s2: s.accel_peak_m_s2,
                decel_peak_m_s2: s.decel_peak_m_s2,
                mtvv_m_s2: s.mtvv_m_s2,
                vdv_m_s1_75: s.vdv_m_s1_75,
                rms_m_s2: s.rms_m_s2,
                jerk_max_m_s3: s.jerk_max_m_s3,
                jerk_min_m_s3: s.jerk_min_m_s3,
                seed_fuel_economy: sd.map(|x| x.fuel_economy),
                seed_mpg: sd.and_then(|x| x.fuel_economy.parse().ok()),
                seed_accel_0_60_s: sd.map(|x| x.accel_0_60_s),
                seed_top_speed_mph: sd.map(|x| x.top_speed_mph),
                seed_stopping_distance_m: sd.map(|x| x.stopping_distance_m),
                seed_accel_peak_m_s2: sd.map(|x| x.accel_peak_m_s2),
                seed_decel_peak_m_s2: sd.map(|x| x.decel_peak_m_s2),
                seed_vdv_m_s1_75: sd.map(|x| x.vdv_m_s1_75),
                seed_rms_m_s2: sd.map(|x| x.rms_m_s2),
            }
        })
        .collect()
}

/// The table as columns (missing values as NaN, units in the names).
pub fn table_table(runs: &[LimitRun]) -> Table {
    let rows = table_rows(runs);
    let f = |g: &dyn Fn(&TableRow) -> Option<f64>| {
        ColumnData::F64(rows.iter().map(|r| g(r).unwrap_or(f64::NAN)).collect())
    };
    Table::named(vec![
        (
            "row",
            ColumnData::Str(rows.iter().map(|r| r.row.clone()).collect()),
        ),
        (
            "limits",
            ColumnData::Str(rows.iter().map(|r| r.limits.clone()).collect()),
        ),
        ("mpg", f(&|r| r.mpg)),
        ("mpg_soc_corrected", f(&|r| r.mpg_soc_corrected)),
        ("accel_0_60_s", f(&|r| r.accel_0_60_s)),
        ("top_speed_mph", f(&|r| Some(r.top_speed_mph))),
        ("stopping_distance_m", f(&|r| r.stopping_distance_m)),
        ("accel_peak_m_s2", f(&|r| Some(r.accel_peak_m_s2))),
        ("decel_peak_m_s2", f(&|r| Some(r.decel_peak_m_s2))),
        ("mtvv_m_s2", f(&|r| Some(r.mtvv_m_s2))),
        ("vdv_m_s1_75", f(&|r| Some(r.vdv_m_s1_75))),
        ("rms_m_s2", f(&|r| Some(r.rms_m_s2))),
        ("jerk_max_m_s3", f(&|r| Some(r.jerk_max_m_s3))),
        ("jerk_min_m_s3", f(&|r| Some(r.jerk_min_m_s3))),
        (
            "seed_fuel_economy",
            ColumnData::Str(
                rows.iter()
                    .map(|r| r.seed_fuel_economy.unwrap_or("").to_string())
                    .collect(),
            ),
        ),
        ("seed_mpg", f(&|r| r.seed_mpg)),
        ("seed_accel_0_60_s", f(&|r| r.seed_accel_0_60_s)),
        ("seed_top_speed_mph", f(&|r| r.seed_top_speed_mph)),
        (
            "seed_stopping_distance_m",
            f(&|r| r.seed_stopping_distance_m),
        ),
        ("seed_accel_peak_m_s2", f(&|r| r.seed_accel_peak_m_s2)),
        ("seed_decel_peak_m_s2", f(&|r| r.seed_decel_peak_m_s2)),
        ("seed_vdv_m_s1_75", f(&|r| r.seed_vdv_m_s1_75)),
        ("seed_rms_m_s2", f(&|r| r.seed_rms_m_s2)),
    ])
}
