//! GPU-vs-CPU comparison of evaluation records (`hevx validate` and the parity test).

use std::path::Path;

use serde::Serialize;

use crate::control::ControllerKind;
use crate::error::{Context, Result};
use crate::eval::cpu::EvalRecord;
use crate::io::trace::{atomic_write, write_csv, Table};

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

/// Largest 99th percentile of the GPU's relative fuel difference from the CPU reference that
/// parity allows.
pub const PARITY_FUEL_P99: f64 = 5e-4;
/// Largest relative fuel difference of any pair that parity allows.
pub const PARITY_FUEL_MAX: f64 = 0.02;

impl ParityReport {
    /// What breaks parity, if anything: a 99th percentile above [`PARITY_FUEL_P99`], a pair
    /// above [`PARITY_FUEL_MAX`], a verdict apart, or a GPU final SOC beyond the tolerance.
    pub fn failures(&self) -> Vec<String> {
        let mut f = Vec::new();
        if self.fuel_rel_p99 > PARITY_FUEL_P99 {
            f.push(format!(
                "99th percentile of the fuel difference {:.4} % above {:.4} %",
                100.0 * self.fuel_rel_p99,
                100.0 * PARITY_FUEL_P99
            ));
        }
        if self.fuel_rel_max > PARITY_FUEL_MAX {
            f.push(format!(
                "largest fuel difference {:.4} % above {:.4} %",
                100.0 * self.fuel_rel_max,
                100.0 * PARITY_FUEL_MAX
            ));
        }
        if self.feasibility_disagreements > 0 {
            f.push(format!("{} verdicts apart", self.feasibility_disagreements));
        }
        if self.gpu_soc_out_of_tolerance > 0 {
            f.push(format!(
                "{} GPU final SOCs beyond the tolerance",
                self.gpu_soc_out_of_tolerance
            ));
        }
        f
    }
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
    use crate::io::trace::ColumnData::{Bool, OptF64, OptStr, Str, F64, U32};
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
        .with_context(|| path.display().to_string())?;
    atomic_write(path, |f| write_csv(&mut df, f))
}

/// One (design, cycle) of the optimality study: the applied `pmp` result against `ecms` and
/// the DP yardstick (at the given SOC step and, where asked, a refined one), all on the CPU
/// reference path with the same candidate grid, and the GPU's `pmp` where one was run.
#[derive(Debug, Clone, Serialize)]
pub struct OptimalRow {
    pub design_id: usize,
    pub cycle: String,
    pub displacement_l: f64,
    pub isa_peak_power_kw: f64,
    pub battery_strings: u32,
    pub final_drive_ratio: f64,
    pub pmp_fuel_kg: f64,
    pub pmp_delta_soc: f64,
    pub pmp_converged: bool,
    pub pmp_costate_model: Option<String>,
    pub ecms_fuel_kg: f64,
    pub ecms_converged: bool,
    pub dp_fuel_kg: f64,
    pub dp_delta_soc: f64,
    pub dp_feasible: bool,
    /// DP at the refined SOC step (NaN where not run).
    pub dp_refined_fuel_kg: f64,
    /// Fuel per unit of final SOC at the optimum, kg (−λ at t_f): the constant co-state of a
    /// converged `ecms`, else `pmp`'s λ(0). Each result may end anywhere within the
    /// charge-sustaining band, which alone is worth ~0.2 % of fuel, so the comparisons finer
    /// than that (DP against its refinement and against the shootings) bring each result to
    /// DP's final SOC along it first: the first-order change of the optimal fuel with the
    /// final SOC is the co-state (a fixed conversion efficiency, as in
    /// `crate::control::verdict::soc_corrected_fuel_kg`, misprices it by tenths of a percent for large packs).
    pub marginal_kg_per_soc: f64,
    /// `pmp`, `ecms` and refined DP brought to DP's final SOC (NaN where not run).
    pub pmp_fuel_at_dp_soc_kg: f64,
    pub ecms_fuel_at_dp_soc_kg: f64,
    pub dp_refined_fuel_at_dp_soc_kg: f64,
    /// The GPU sweep's `pmp` (NaN where not run).
    pub gpu_pmp_fuel_kg: f64,
    pub gpu_pmp_converged: Option<bool>,
    pub gpu_pmp_costate_model: Option<String>,
}

impl OptimalRow {
    /// The reference: the least of DP (refined where run) and a converged `ecms`, kg.
    pub fn reference_kg(&self) -> f64 {
        let dp = if self.dp_refined_fuel_kg.is_finite() {
            self.dp_fuel_kg.min(self.dp_refined_fuel_kg)
        } else {
            self.dp_fuel_kg
        };
        if self.ecms_converged {
            dp.min(self.ecms_fuel_kg)
        } else {
            dp
        }
    }
}

/// Evaluates `designs` on `cycles` under `pmp`, `ecms` and `dp` (and `dp` at `opt.dp_soc_step /
/// refine` where `refine` > 1) on the CPU reference path; `gpu`, where given, are the GPU
/// sweep's `pmp` records of the same designs and cycles in the same order.
pub fn optimality_study(
    designs: &[crate::design::Design],
    cycles: &[crate::cycle::Cycle],
    opt: &crate::control::OptimalParams,
    refine: u32,
    gpu: Option<&[EvalRecord]>,
) -> Result<Vec<OptimalRow>> {
    use crate::eval::cpu::evaluate_designs;
    let pmp = evaluate_designs(designs, cycles, ControllerKind::Pmp, opt)?;
    let ecms = evaluate_designs(designs, cycles, ControllerKind::Ecms, opt)?;
    let dp = evaluate_designs(designs, cycles, ControllerKind::Dp, opt)?;
    let dp_fine = if refine > 1 {
        let fine = crate::control::OptimalParams {
            dp_soc_step: opt.dp_soc_step / f64::from(refine),
            ..opt.clone()
        };
        Some(evaluate_designs(
            designs,
            cycles,
            ControllerKind::Dp,
            &fine,
        )?)
    } else {
        None
    };
    let mut rows = Vec::with_capacity(pmp.len());
    for (i, p) in pmp.iter().enumerate() {
        let (e, d) = (&ecms[i], &dp[i]);
        let des = &designs[p.design_id];
        let g = gpu.map(|g| &g[i]);
        let lambda = match (e.converged, e.lambda0, p.lambda0) {
            (Some(true), Some(l), _) => l,
            (_, _, Some(l)) => l,
            (_, Some(l), None) => l,
            _ => f64::NAN,
        };
        let marginal = -lambda;
        let dp_soc = d.soc_final;
        let at_dp_soc = |r: &EvalRecord| r.fuel_kg + marginal * (dp_soc - r.soc_final);
        rows.push(OptimalRow {
            design_id: p.design_id,
            cycle: p.cycle.clone(),
            displacement_l: des.engine.displacement_l,
            isa_peak_power_kw: des.isa.peak_power_kw,
            battery_strings: des.battery.strings,
            final_drive_ratio: des.driveline.final_drive_ratio,
            pmp_fuel_kg: p.fuel_kg,
            pmp_delta_soc: p.soc_final - p.soc_initial,
            pmp_converged: p.converged == Some(true),
            pmp_costate_model: p.costate_model.clone(),
            ecms_fuel_kg: e.fuel_kg,
            ecms_converged: e.converged == Some(true),
            dp_fuel_kg: d.fuel_kg,
            dp_delta_soc: d.soc_final - d.soc_initial,
            dp_feasible: d.feasible,
            dp_refined_fuel_kg: dp_fine.as_ref().map_or(f64::NAN, |f| f[i].fuel_kg),
            marginal_kg_per_soc: marginal,
            pmp_fuel_at_dp_soc_kg: at_dp_soc(p),
            ecms_fuel_at_dp_soc_kg: at_dp_soc(e),
            dp_refined_fuel_at_dp_soc_kg: dp_fine.as_ref().map_or(f64::NAN, |f| at_dp_soc(&f[i])),
            gpu_pmp_fuel_kg: g.map_or(f64::NAN, |g| g.fuel_kg),
            gpu_pmp_converged: g.and_then(|g| g.converged),
            gpu_pmp_costate_model: g.and_then(|g| g.costate_model.clone()),
        });
    }
    Ok(rows)
}

/// Largest value and 99th percentile (nearest rank) of `x`; (NaN, NaN) when empty.
pub fn max_p99(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let k = ((v.len() as f64 * 0.99).ceil() as usize).clamp(1, v.len()) - 1;
    (v[v.len() - 1], v[k])
}

/// The distribution of one cycle's rows of the optimality study. Gaps are relative fuel
/// differences (0.01 = 1 %).
#[derive(Debug, Clone, Serialize)]
pub struct OptimalSummary {
    pub cycle: String,
    pub pairs: usize,
    /// Pairs DP finds feasible (the gaps are over these).
    pub dp_feasible: usize,
    pub pmp_converged: usize,
    pub ecms_converged: usize,
    /// Converged `pmp` results whose co-state was the constant one.
    pub pmp_won_by_ecms_costate: usize,
    /// `pmp` (converged) against min(DP, converged `ecms`): max and 99th percentile.
    pub pmp_gap_max: f64,
    pub pmp_gap_p99: f64,
    /// `ecms` (converged) against DP.
    pub ecms_gap_dp_max: f64,
    pub ecms_gap_dp_p99: f64,
    /// |DP / refined DP − 1|, at DP's final SOC: max and 99th percentile (NaN where not
    /// refined).
    pub dp_refinement_max: f64,
    pub dp_refinement_p99: f64,
    /// DP above the better converged of `pmp` and `ecms` (positive: DP loses), at DP's final
    /// SOC, max.
    pub dp_above_best_max: f64,
    /// Converged results with |ΔSOC| beyond the tolerance (must be 0).
    pub converged_beyond_tolerance: usize,
    /// Designs `ecms` makes charge-sustaining that `pmp` reports not converged (must be 0).
    pub ecms_sustaining_pmp_not: usize,
    /// GPU `pmp` against CPU `pmp` where both converged: max |relative difference|, and the
    /// converged GPU results against the reference (NaN where no GPU run).
    pub gpu_cpu_max: f64,
    pub gpu_gap_max: f64,
    pub gpu_converged: usize,
}

/// The per-cycle distributions of `rows` (in the order the cycles first appear).
pub fn summarise_optimal(rows: &[OptimalRow], soc_tolerance: f64) -> Vec<OptimalSummary> {
    let mut cycles: Vec<String> = Vec::new();
    for r in rows {
        if !cycles.contains(&r.cycle) {
            cycles.push(r.cycle.clone());
        }
    }
    cycles
        .into_iter()
        .map(|c| {
            let rs: Vec<&OptimalRow> = rows.iter().filter(|r| r.cycle == c).collect();
            let ok: Vec<&OptimalRow> = rs.iter().copied().filter(|r| r.dp_feasible).collect();
            let pmp_gaps: Vec<f64> = ok
                .iter()
                .filter(|r| r.pmp_converged)
                .map(|r| r.pmp_fuel_kg / r.reference_kg() - 1.0)
                .collect();
            let ecms_gaps: Vec<f64> = ok
                .iter()
                .filter(|r| r.ecms_converged)
                .map(|r| r.ecms_fuel_kg / r.dp_fuel_kg - 1.0)
                .collect();
            let refine: Vec<f64> = ok
                .iter()
                .filter(|r| r.dp_refined_fuel_kg.is_finite())
                .map(|r| (r.dp_fuel_kg / r.dp_refined_fuel_at_dp_soc_kg - 1.0).abs())
                .collect();
            let dp_above: Vec<f64> = ok
                .iter()
                .filter_map(|r| {
                    let mut best = f64::INFINITY;
                    if r.pmp_converged {
                        best = best.min(r.pmp_fuel_at_dp_soc_kg);
                    }
                    if r.ecms_converged {
                        best = best.min(r.ecms_fuel_at_dp_soc_kg);
                    }
                    best.is_finite().then(|| r.dp_fuel_kg / best - 1.0)
                })
                .collect();
            let gpu_rows: Vec<&OptimalRow> = ok
                .iter()
                .copied()
                .filter(|r| r.gpu_pmp_fuel_kg.is_finite())
                .collect();
            let gpu_cpu: Vec<f64> = gpu_rows
                .iter()
                .filter(|r| r.pmp_converged && r.gpu_pmp_converged == Some(true))
                .map(|r| (r.gpu_pmp_fuel_kg / r.pmp_fuel_kg - 1.0).abs())
                .collect();
            let gpu_gap: Vec<f64> = gpu_rows
                .iter()
                .filter(|r| r.gpu_pmp_converged == Some(true))
                .map(|r| r.gpu_pmp_fuel_kg / r.reference_kg() - 1.0)
                .collect();
            OptimalSummary {
                cycle: c.clone(),
                pairs: rs.len(),
                dp_feasible: ok.len(),
                pmp_converged: rs.iter().filter(|r| r.pmp_converged).count(),
                ecms_converged: rs.iter().filter(|r| r.ecms_converged).count(),
                pmp_won_by_ecms_costate: rs
                    .iter()
                    .filter(|r| {
                        r.pmp_converged
                            && r.pmp_costate_model.as_deref() == Some(ControllerKind::Ecms.name())
                    })
                    .count(),
                pmp_gap_max: max_p99(&pmp_gaps).0,
                pmp_gap_p99: max_p99(&pmp_gaps).1,
                ecms_gap_dp_max: max_p99(&ecms_gaps).0,
                ecms_gap_dp_p99: max_p99(&ecms_gaps).1,
                dp_refinement_max: max_p99(&refine).0,
                dp_refinement_p99: max_p99(&refine).1,
                dp_above_best_max: max_p99(&dp_above).0,
                converged_beyond_tolerance: rs
                    .iter()
                    .filter(|r| r.pmp_converged && r.pmp_delta_soc.abs() > soc_tolerance)
                    .count(),
                ecms_sustaining_pmp_not: rs
                    .iter()
                    .filter(|r| r.ecms_converged && !r.pmp_converged)
                    .count(),
                gpu_cpu_max: max_p99(&gpu_cpu).0,
                gpu_gap_max: max_p99(&gpu_gap).0,
                gpu_converged: gpu_rows
                    .iter()
                    .filter(|r| r.gpu_pmp_converged == Some(true))
                    .count(),
            }
        })
        .collect()
}

/// Writes the optimality study's rows as CSV (atomically).
pub fn write_optimal_rows(path: &Path, rows: &[OptimalRow]) -> Result<()> {
    atomic_write(path, |f| {
        use std::io::Write;
        let mut w = std::io::BufWriter::new(f);
        writeln!(
            w,
            "design_id,cycle,displacement_l,isa_peak_power_kw,battery_strings,final_drive_ratio,pmp_fuel_kg,pmp_delta_soc,pmp_converged,pmp_costate_model,ecms_fuel_kg,ecms_converged,dp_fuel_kg,dp_delta_soc,dp_feasible,dp_refined_fuel_kg,gpu_pmp_fuel_kg,gpu_pmp_converged,gpu_pmp_costate_model,pmp_gap_rel,marginal_kg_per_soc,pmp_fuel_at_dp_soc_kg,ecms_fuel_at_dp_soc_kg,dp_refined_fuel_at_dp_soc_kg"
        )?;
        for r in rows {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.design_id,
                r.cycle,
                r.displacement_l,
                r.isa_peak_power_kw,
                r.battery_strings,
                r.final_drive_ratio,
                r.pmp_fuel_kg,
                r.pmp_delta_soc,
                r.pmp_converged,
                r.pmp_costate_model.as_deref().unwrap_or(""),
                r.ecms_fuel_kg,
                r.ecms_converged,
                r.dp_fuel_kg,
                r.dp_delta_soc,
                r.dp_feasible,
                r.dp_refined_fuel_kg,
                r.gpu_pmp_fuel_kg,
                r.gpu_pmp_converged.map_or(String::new(), |b| b.to_string()),
                r.gpu_pmp_costate_model.as_deref().unwrap_or(""),
                r.pmp_fuel_kg / r.reference_kg() - 1.0,
                r.marginal_kg_per_soc,
                r.pmp_fuel_at_dp_soc_kg,
                r.ecms_fuel_at_dp_soc_kg,
                r.dp_refined_fuel_at_dp_soc_kg
            )?;
        }
        w.flush()
    })
}
