//! GPU-vs-CPU comparison of evaluation records (`hevx validate` and the parity test).

use std::path::Path;

use serde::Serialize;

use crate::error::Result;
use crate::evaluate::EvalRecord;
use crate::trace::{atomic_write, write_csv, Table};

/// Differences between two backends' records of the same (design, cycle) pairs.
#[derive(Debug, Clone, Serialize, Default)]
pub struct ParityReport {
    /// Pairs both backends call feasible (the fuel statistics are over these).
    pub compared: usize,
    pub fuel_rel_max: f64,
    pub fuel_rel_p99: f64,
    /// Fraction of compared pairs with |relative fuel difference| ≤ 0.5 % and ≤ 2 %.
    pub within_half_pct: f64,
    pub within_two_pct: f64,
    /// Largest |SOC_gpu − SOC_cpu| over compared pairs.
    pub soc_diff_max: f64,
    /// Compared pairs whose GPU final SOC is off SOC(0) by more than the tolerance.
    pub gpu_soc_out_of_tolerance: usize,
    pub feasibility_disagreements: usize,
    /// (design_id, cycle) of every pair that differs beyond 0.5 % in fuel or in its verdict.
    pub differing: Vec<(usize, String)>,
}

/// Compares `gpu` against `cpu` (the same designs and cycles in the same order).
pub fn compare(gpu: &[EvalRecord], cpu: &[EvalRecord], soc_tolerance: f64) -> ParityReport {
    let mut r = ParityReport::default();
    let mut rel = Vec::new();
    for (g, c) in gpu.iter().zip(cpu) {
        assert_eq!(
            (g.design_id, &g.cycle),
            (c.design_id, &c.cycle),
            "records out of order"
        );
        if g.feasible != c.feasible {
            r.feasibility_disagreements += 1;
            r.differing.push((g.design_id, g.cycle.clone()));
            continue;
        }
        if !g.feasible {
            continue;
        }
        let d = (g.fuel_kg / c.fuel_kg - 1.0).abs();
        if d > 0.005 {
            r.differing.push((g.design_id, g.cycle.clone()));
        }
        rel.push(d);
        r.soc_diff_max = r.soc_diff_max.max((g.soc_final - c.soc_final).abs());
        // f32 accumulation on the device: allow 1e-5 beyond the tolerance.
        if (g.soc_final - g.soc_initial).abs() > soc_tolerance + 1e-5 {
            r.gpu_soc_out_of_tolerance += 1;
        }
    }
    r.compared = rel.len();
    if !rel.is_empty() {
        rel.sort_by(f64::total_cmp);
        r.fuel_rel_max = *rel.last().unwrap();
        r.fuel_rel_p99 = rel[((rel.len() as f64 * 0.99).ceil() as usize)
            .saturating_sub(1)
            .min(rel.len() - 1)];
        r.within_half_pct = rel.iter().filter(|&&x| x <= 0.005).count() as f64 / rel.len() as f64;
        r.within_two_pct = rel.iter().filter(|&&x| x <= 0.02).count() as f64 / rel.len() as f64;
    }
    r
}

/// Writes both backends' records side by side as CSV (atomically, through Polars' writer, so
/// that a reason holding a comma or a quote is quoted correctly). A missing co-state is empty.
pub fn write_pairs(path: &Path, gpu: &[EvalRecord], cpu: &[EvalRecord]) -> Result<()> {
    use crate::trace::ColumnData::{Bool, OptF64, OptStr, Str, F64, U32};
    let pairs: Vec<(&EvalRecord, &EvalRecord)> = gpu.iter().zip(cpu).collect();
    let f = |g: &dyn Fn(&(&EvalRecord, &EvalRecord)) -> f64| F64(pairs.iter().map(g).collect());
    let table = Table::named(vec![
        (
            "design_id",
            U32(pairs.iter().map(|p| p.0.design_id as u32).collect()),
        ),
        (
            "design",
            Str(pairs.iter().map(|p| p.0.design.clone()).collect()),
        ),
        (
            "cycle",
            Str(pairs.iter().map(|p| p.0.cycle.clone()).collect()),
        ),
        ("gpu_fuel_kg", f(&|p| p.0.fuel_kg)),
        ("cpu_fuel_kg", f(&|p| p.1.fuel_kg)),
        ("fuel_rel_diff", f(&|p| p.0.fuel_kg / p.1.fuel_kg - 1.0)),
        ("gpu_soc_final", f(&|p| p.0.soc_final)),
        ("cpu_soc_final", f(&|p| p.1.soc_final)),
        (
            "gpu_lambda0_kg",
            OptF64(pairs.iter().map(|p| p.0.lambda0).collect()),
        ),
        (
            "cpu_lambda0_kg",
            OptF64(pairs.iter().map(|p| p.1.lambda0).collect()),
        ),
        (
            "gpu_feasible",
            Bool(pairs.iter().map(|p| p.0.feasible).collect()),
        ),
        (
            "cpu_feasible",
            Bool(pairs.iter().map(|p| p.1.feasible).collect()),
        ),
        (
            "gpu_reason",
            OptStr(
                pairs
                    .iter()
                    .map(|p| p.0.infeasible_reason.clone())
                    .collect(),
            ),
        ),
        (
            "cpu_reason",
            OptStr(
                pairs
                    .iter()
                    .map(|p| p.1.infeasible_reason.clone())
                    .collect(),
            ),
        ),
    ]);
    let mut df = table
        .to_dataframe()
        .map_err(|e| crate::error::HevxError::Invalid(format!("{}: {e}", path.display())))?;
    atomic_write(path, |f| write_csv(&mut df, f))
}
