//! The results table of a chunk of designs: one row per design, with the swept keys, mass,
//! per-cycle results (raw and SOC-corrected), the EPA combination, the performance metrics
//! and the verdict. Units are in every column name.

use crate::control::verdict::soc_corrected_fuel_kg;
use crate::design::Design;
use crate::eval::cpu::EvalRecord;
use crate::eval::perf::PerfMetrics;
use crate::io::trace::{ColumnData, Table};
use crate::model::battery::battery_stored_energy_change_j;
use crate::model::Vehicle;

use super::{axis_column, Sweep};

/// The EPA city/highway combination: the 55/45 harmonic mean of the UDDS and HWFET economies.
pub fn epa_combined_mpg(udds_mpg: f64, hwfet_mpg: f64) -> f64 {
    1.0 / (0.55 / udds_mpg + 0.45 / hwfet_mpg)
}

/// A named column of a results table.
pub type Column = (String, ColumnData);

/// One row per design: id, the swept keys, mass, per-cycle results, the EPA combination, the
/// performance metrics, the driveability columns `drive` (of a `[driveability]` section,
/// [`super::driveability::Driveability::evaluate`]; none without one) and the verdict.
pub fn chunk_table(
    sweep: &Sweep,
    ids: &[usize],
    designs: &[Design],
    records: &[EvalRecord],
    perf: &[PerfMetrics],
    drive: Vec<Column>,
) -> Table {
    let r = ChunkRecords::new(designs, records, sweep.cycles.len());
    let mut cols = identity_columns(sweep, ids);
    cols.push((
        "mass_kg".into(),
        ColumnData::F64((0..r.designs()).map(|i| r.rec(i, 0).mass_kg).collect()),
    ));
    for (c, cy) in sweep.cycles.iter().enumerate() {
        cols.extend(cycle_columns(&r, c, &cy.name));
    }
    cols.extend(combined_columns(sweep, &r));
    cols.extend(perf_columns(perf));
    cols.extend(drive);
    cols.extend(verdict_columns(sweep, &r));
    Table { columns: cols }
}

/// The evaluation records of a chunk (design-major: every cycle of design 0, then of design 1,
/// …) with each design's vehicle, for the SOC-corrected figures.
struct ChunkRecords<'a> {
    records: &'a [EvalRecord],
    /// Cycles per design.
    nc: usize,
    vehicles: Vec<Vehicle>,
}

impl<'a> ChunkRecords<'a> {
    fn new(designs: &[Design], records: &'a [EvalRecord], nc: usize) -> Self {
        ChunkRecords {
            records,
            nc,
            vehicles: designs.iter().map(Design::vehicle).collect(),
        }
    }

    /// Number of designs (rows).
    fn designs(&self) -> usize {
        self.vehicles.len()
    }

    /// The record of design `i` (position in the chunk) on cycle `c`.
    fn rec(&self, i: usize, c: usize) -> &'a EvalRecord {
        &self.records[i * self.nc + c]
    }

    /// Fuel and economy with the SOC change charged as fuel (seed eq 3.2), for comparing
    /// designs that end at different SOCs within the charge-sustaining band: (kg, mpg).
    fn corrected(&self, i: usize, c: usize) -> (f64, Option<f64>) {
        let r = self.rec(i, c);
        let v = &self.vehicles[i];
        let stored = battery_stored_energy_change_j(&v.battery, r.soc_initial, r.soc_final);
        let kg = soc_corrected_fuel_kg(r.fuel_kg, stored, v.engine.lhv_j_per_kg);
        let mpg = r
            .mpg
            .filter(|_| kg > 0.0 && r.fuel_kg > 0.0)
            .map(|m| m * r.fuel_kg / kg);
        (kg, mpg)
    }
}

/// Whether an axis value is the base's: equal within 1e-9 relative, or the same infinity (a
/// rate limit's "none").
fn same_axis_value(x: f64, base: f64) -> bool {
    x == base || (base.is_finite() && (x - base).abs() <= 1e-9 * base.abs().max(1.0))
}

/// `design_id`, one column per swept key (its value) and `design` ("baseline" for the point
/// that is the base design, `design-<id>` otherwise).
fn identity_columns(sweep: &Sweep, ids: &[usize]) -> Vec<Column> {
    let mut cols: Vec<Column> = vec![(
        "design_id".into(),
        ColumnData::U32(ids.iter().map(|&i| i as u32).collect()),
    )];
    for (a, (key, _)) in sweep.axes.iter().enumerate() {
        cols.push((
            axis_column(key),
            ColumnData::F64(ids.iter().map(|&i| sweep.point(i)[a]).collect()),
        ));
    }
    let base_point: Vec<Option<f64>> = sweep
        .axes
        .iter()
        .map(|(k, _)| sweep.base_axis_value(k))
        .collect();
    let is_base = |id: usize| {
        sweep
            .point(id)
            .iter()
            .zip(&base_point)
            .all(|(x, b)| b.is_some_and(|b| same_axis_value(*x, b)))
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
    cols
}

/// The results of cycle `c` (named `name`), raw and SOC-corrected, each column prefixed with
/// the cycle's name.
fn cycle_columns(r: &ChunkRecords, c: usize, name: &str) -> Vec<Column> {
    let n = r.designs();
    // A figure the model could not produce (a run that left its physics) is null, never NaN.
    let f = |g: &dyn Fn(&EvalRecord) -> f64| {
        ColumnData::OptF64(
            (0..n)
                .map(|i| Some(g(r.rec(i, c))).filter(|x| x.is_finite()))
                .collect(),
        )
    };
    let of = |g: &dyn Fn(&EvalRecord) -> Option<f64>| {
        ColumnData::OptF64((0..n).map(|i| g(r.rec(i, c))).collect())
    };
    vec![
        (format!("{name}_fuel_kg"), f(&|r| r.fuel_kg)),
        (format!("{name}_mpg"), of(&|r| r.mpg)),
        (format!("{name}_l_per_100km"), f(&|r| r.l_per_100km)),
        (format!("{name}_soc_final"), f(&|r| r.soc_final)),
        (
            format!("{name}_delta_e_over_fuel"),
            f(&|r| r.delta_e_over_fuel),
        ),
        (format!("{name}_lambda0_kg"), of(&|r| r.lambda0)),
        (
            format!("{name}_converged"),
            ColumnData::Bool(
                (0..n)
                    .map(|i| r.rec(i, c).converged.unwrap_or(true))
                    .collect(),
            ),
        ),
        (format!("{name}_unmet_demand_s"), f(&|r| r.unmet_demand_s)),
        // Which shooting `pmp` kept: the SOC-dependent co-state ("pmp") or the constant one
        // ("ecms"); null for controllers without a choice.
        (
            format!("{name}_costate_model"),
            ColumnData::OptStr((0..n).map(|i| r.rec(i, c).costate_model.clone()).collect()),
        ),
        (
            format!("{name}_fuel_soc_corrected_kg"),
            ColumnData::OptF64(
                (0..n)
                    .map(|i| Some(r.corrected(i, c).0).filter(|x| x.is_finite()))
                    .collect(),
            ),
        ),
        (
            format!("{name}_mpg_soc_corrected"),
            ColumnData::OptF64((0..n).map(|i| r.corrected(i, c).1).collect()),
        ),
    ]
}

/// The EPA combination of UDDS and HWFET, raw and SOC-corrected; none unless the sweep runs
/// both cycles.
fn combined_columns(sweep: &Sweep, r: &ChunkRecords) -> Vec<Column> {
    let idx = |n: &str| sweep.cycles.iter().position(|c| c.name == n);
    let (Some(u), Some(h)) = (idx("udds"), idx("hwfet")) else {
        return Vec::new();
    };
    let n = r.designs();
    vec![
        (
            "mpg_combined".into(),
            ColumnData::OptF64(
                (0..n)
                    .map(|i| match (r.rec(i, u).mpg, r.rec(i, h).mpg) {
                        (Some(a), Some(b)) => Some(epa_combined_mpg(a, b)),
                        _ => None,
                    })
                    .collect(),
            ),
        ),
        (
            "mpg_combined_soc_corrected".into(),
            ColumnData::OptF64(
                (0..n)
                    .map(|i| match (r.corrected(i, u).1, r.corrected(i, h).1) {
                        (Some(a), Some(b)) => Some(epa_combined_mpg(a, b)),
                        _ => None,
                    })
                    .collect(),
            ),
        ),
    ]
}

/// The performance metrics: acceleration, top speed, gradeability, towing and braking.
fn perf_columns(perf: &[PerfMetrics]) -> Vec<Column> {
    let pf = |g: &dyn Fn(&PerfMetrics) -> f64| ColumnData::F64(perf.iter().map(g).collect());
    let po =
        |g: &dyn Fn(&PerfMetrics) -> Option<f64>| ColumnData::OptF64(perf.iter().map(g).collect());
    vec![
        ("accel_0_60_s".into(), po(&|m| m.accel_0_60_s)),
        ("accel_30_50_s".into(), po(&|m| m.accel_30_50_s)),
        ("accel_50_70_s".into(), po(&|m| m.accel_50_70_s)),
        ("top_speed_mph".into(), pf(&|m| m.top_speed_mph)),
        ("grade_55mph_pct".into(), pf(&|m| m.grade_55mph_pct)),
        ("grade_launch_pct".into(), pf(&|m| m.grade_launch_pct)),
        ("tow_mass_kg".into(), pf(&|m| m.tow_mass_kg)),
        ("stop_60_0_m".into(), pf(&|m| m.stop_60_0_m)),
    ]
}

/// The verdict: `feasible` (on every cycle) and `infeasible_reason` (each failing cycle's
/// reason, "cycle: why", joined by "; "; null when feasible).
fn verdict_columns(sweep: &Sweep, r: &ChunkRecords) -> Vec<Column> {
    let nc = sweep.cycles.len();
    let reason = |i: usize| -> Option<String> {
        let rs: Vec<String> = (0..nc)
            .filter_map(|c| {
                r.rec(i, c)
                    .infeasible_reason
                    .as_ref()
                    .map(|why| format!("{}: {why}", sweep.cycles[c].name))
            })
            .collect();
        (!rs.is_empty()).then(|| rs.join("; "))
    };
    vec![
        (
            "feasible".into(),
            ColumnData::Bool(
                (0..r.designs())
                    .map(|i| (0..nc).all(|c| r.rec(i, c).feasible))
                    .collect(),
            ),
        ),
        (
            "infeasible_reason".into(),
            ColumnData::OptStr((0..r.designs()).map(reason).collect()),
        ),
    ]
}
