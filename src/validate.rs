//! GPU-vs-CPU comparison of evaluation records (`hevx validate` and the parity test).

use std::path::Path;

use serde::Serialize;

use crate::error::Result;
use crate::evaluate::EvalRecord;
use crate::trace::atomic_write;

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

/// Writes both backends' records side by side as CSV (atomically).
pub fn write_pairs(path: &Path, gpu: &[EvalRecord], cpu: &[EvalRecord]) -> Result<()> {
    atomic_write(path, |f| {
        use std::io::Write;
        let mut w = std::io::BufWriter::new(f);
        writeln!(
            w,
            "design_id,design,cycle,gpu_fuel_kg,cpu_fuel_kg,fuel_rel_diff,gpu_soc_final,cpu_soc_final,gpu_lambda0_kg,cpu_lambda0_kg,gpu_feasible,cpu_feasible,gpu_reason,cpu_reason"
        )?;
        for (g, c) in gpu.iter().zip(cpu) {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{},\"{}\",\"{}\"",
                g.design_id,
                g.design,
                g.cycle,
                g.fuel_kg,
                c.fuel_kg,
                g.fuel_kg / c.fuel_kg - 1.0,
                g.soc_final,
                c.soc_final,
                g.lambda0.unwrap_or(f64::NAN),
                c.lambda0.unwrap_or(f64::NAN),
                g.feasible,
                c.feasible,
                g.infeasible_reason
                    .as_deref()
                    .unwrap_or("")
                    .replace('"', "'"),
                c.infeasible_reason
                    .as_deref()
                    .unwrap_or("")
                    .replace('"', "'")
            )?;
        }
        w.flush()
    })
}
