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

use super::{axis_column, base_value, Sweep};

/// The EPA city/highway combination: the 55/45 harmonic mean of the UDDS and HWFET economies.
pub fn epa_combined_mpg(udds_mpg: f64, hwfet_mpg: f64) -> f64 {
    1.0 / (0.55 / udds_mpg + 0.45 / hwfet_mpg)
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
            axis_column(key),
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
    let vehicles: Vec<Vehicle> = designs.iter().map(Design::vehicle).collect();
    // Fuel and economy with the SOC change charged as fuel (seed eq 3.2), for comparing
    // designs that end at different SOCs within the charge-sustaining band.
    let corrected = |i: usize, c: usize| -> (f64, Option<f64>) {
        let r = rec(i, c);
        let v = &vehicles[i];
        let stored = battery_stored_energy_change_j(&v.battery, r.soc_initial, r.soc_final);
        let kg = soc_corrected_fuel_kg(r.fuel_kg, stored, v.engine.lhv_j_per_kg);
        let mpg = r
            .mpg
            .filter(|_| kg > 0.0 && r.fuel_kg > 0.0)
            .map(|m| m * r.fuel_kg / kg);
        (kg, mpg)
    };
    cols.push((
        "mass_kg".into(),
        ColumnData::F64((0..designs.len()).map(|i| rec(i, 0).mass_kg).collect()),
    ));
    for (c, cy) in sweep.cycles.iter().enumerate() {
        let name = &cy.name;
        // A figure the model could not produce (a run that left its physics) is null, never NaN.
        let f = |g: &dyn Fn(&EvalRecord) -> f64| {
            ColumnData::OptF64(
                (0..designs.len())
                    .map(|i| Some(g(rec(i, c))).filter(|x| x.is_finite()))
                    .collect(),
            )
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
        cols.push((format!("{name}_lambda0_kg"), of(&|r| r.lambda0)));
        cols.push((
            format!("{name}_converged"),
            ColumnData::Bool(
                (0..designs.len())
                    .map(|i| rec(i, c).converged.unwrap_or(true))
                    .collect(),
            ),
        ));
        cols.push((format!("{name}_unmet_demand_s"), f(&|r| r.unmet_demand_s)));
        // Which shooting `pmp` kept: the SOC-dependent co-state ("pmp") or the constant one
        // ("ecms"); null for controllers without a choice.
        cols.push((
            format!("{name}_costate_model"),
            ColumnData::OptStr(
                (0..designs.len())
                    .map(|i| rec(i, c).costate_model.clone())
                    .collect(),
            ),
        ));
        cols.push((
            format!("{name}_fuel_soc_corrected_kg"),
            ColumnData::OptF64(
                (0..designs.len())
                    .map(|i| Some(corrected(i, c).0).filter(|x| x.is_finite()))
                    .collect(),
            ),
        ));
        cols.push((
            format!("{name}_mpg_soc_corrected"),
            ColumnData::OptF64((0..designs.len()).map(|i| corrected(i, c).1).collect()),
        ));
    }
    let idx = |n: &str| sweep.cycles.iter().position(|c| c.name == n);
    if let (Some(u), Some(h)) = (idx("udds"), idx("hwfet")) {
        cols.push((
            "mpg_combined".into(),
            ColumnData::OptF64(
                (0..designs.len())
                    .map(|i| match (rec(i, u).mpg, rec(i, h).mpg) {
                        (Some(a), Some(b)) => Some(epa_combined_mpg(a, b)),
                        _ => None,
                    })
                    .collect(),
            ),
        ));
        cols.push((
            "mpg_combined_soc_corrected".into(),
            ColumnData::OptF64(
                (0..designs.len())
                    .map(|i| match (corrected(i, u).1, corrected(i, h).1) {
                        (Some(a), Some(b)) => Some(epa_combined_mpg(a, b)),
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
