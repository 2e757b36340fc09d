//! `hevx validate`: the GPU sweep against the CPU reference, or (`--against dp`) the optimal
//! controllers against DP and its refinement.

use std::path::PathBuf;

use crate::error::{usage, Result};

use super::random_workload;
use crate::control::ControllerKind;

#[allow(clippy::too_many_arguments)]
pub fn cmd_validate(
    n: usize,
    cycle_names: &[String],
    seed: u64,
    fallback_adapter: bool,
    opt: &crate::control::OptimalParams,
    out: Option<PathBuf>,
    json: bool,
) -> Result<()> {
    let (designs, cycles) = random_workload(n, seed, cycle_names)?;
    let choice = crate::gpu::device::AdapterChoice::from_env(fallback_adapter);
    let gpu = crate::eval::gpu::GpuSweep::open(&choice)?;
    let t0 = std::time::Instant::now();
    let g = gpu.evaluate(&designs, &cycles, opt)?;
    let gpu_s = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let c = crate::eval::cpu::evaluate_designs(&designs, &cycles, ControllerKind::Pmp, opt)?;
    let cpu_s = t1.elapsed().as_secs_f64();
    let report = crate::analysis::validate::compare(&g, &c, opt.soc_tolerance);
    if let Some(path) = &out {
        crate::analysis::validate::write_pairs(path, &g, &c)?;
    }
    let j = serde_json::json!({
        "adapter": gpu.adapter(),
        "designs": n,
        "seed": seed,
        "cycles": cycle_names,
        "gpu_s": gpu_s,
        "cpu_s": cpu_s,
        "report": report,
        "parity_holds": report.failures().is_empty(),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        println!("adapter                         {}", gpu.adapter());
        println!(
            "designs x cycles                {n} x {} (seed {seed})",
            cycles.len()
        );
        println!("gpu_s / cpu_s                   {gpu_s:.2} / {cpu_s:.2}");
        println!("pairs compared (both feasible)  {}", report.compared);
        println!(
            "fuel rel. diff max / p99       {:.4} % / {:.4} %",
            100.0 * report.fuel_rel_max,
            100.0 * report.fuel_rel_p99
        );
        println!(
            "within 0.5 % / within 2 %       {:.2} % / {:.2} %",
            100.0 * report.within_half_pct,
            100.0 * report.within_two_pct
        );
        println!("final SOC diff max              {:.5}", report.soc_diff_max);
        println!(
            "GPU |ΔSOC| beyond tolerance     {}",
            report.gpu_soc_out_of_tolerance
        );
        println!(
            "feasibility disagreements       {}",
            report.feasibility_disagreements
        );
    }
    let failures = report.failures();
    if failures.is_empty() {
        Ok(())
    } else {
        Err(crate::HevxError::Parity(failures.join("; ")))
    }
}

/// `hevx validate --against dp`: the optimality study of `crate::analysis::validate::optimality_study`.
#[allow(clippy::too_many_arguments)]
pub fn cmd_validate_dp(
    n: usize,
    cycle_names: &[String],
    seed: u64,
    refine: u32,
    gpu: Option<crate::gpu::device::AdapterChoice>,
    opt: &crate::control::OptimalParams,
    out: Option<PathBuf>,
    json: bool,
) -> Result<()> {
    opt.validate()?;
    if refine == 0 {
        return Err(usage(
            "--refine",
            "value 0: must be at least 1 (1: no refined DP)",
        ));
    }
    let (designs, cycles) = random_workload(n, seed, cycle_names)?;
    let t0 = std::time::Instant::now();
    let (gpu_records, adapter) = match &gpu {
        Some(choice) => {
            let g = crate::eval::gpu::GpuSweep::open(choice)?;
            (Some(g.evaluate(&designs, &cycles, opt)?), Some(g.adapter()))
        }
        None => (None, None),
    };
    let rows = crate::analysis::validate::optimality_study(
        &designs,
        &cycles,
        opt,
        refine,
        gpu_records.as_deref(),
    )?;
    let wall_s = t0.elapsed().as_secs_f64();
    let summary = crate::analysis::validate::summarise_optimal(&rows, opt.soc_tolerance);
    if let Some(path) = &out {
        crate::analysis::validate::write_optimal_rows(path, &rows)?;
    }
    if json {
        let j = serde_json::json!({
            "designs": n,
            "seed": seed,
            "cycles": cycle_names,
            "dp_soc_step": opt.dp_soc_step,
            "dp_refined_soc_step": (refine > 1).then(|| opt.dp_soc_step / f64::from(refine)),
            "adapter": adapter,
            "wall_s": wall_s,
            "summary": summary,
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(());
    }
    println!(
        "{n} random sizings (seed {seed}), DP SOC step {} (refined {}), {wall_s:.0} s{}",
        opt.dp_soc_step,
        if refine > 1 {
            format!("{}", opt.dp_soc_step / f64::from(refine))
        } else {
            "not run".into()
        },
        adapter.map_or(String::new(), |a| format!(", GPU {a}"))
    );
    println!("gaps in % of fuel; reference = min(DP, refined DP, converged ecms); dp_refine and dp_above with each result brought to DP's final SOC along the co-state");
    println!(
        "{:<8} {:>5} {:>5} {:>9} {:>9} {:>14} {:>14} {:>14} {:>14} {:>12} {:>9} {:>9}",
        "cycle",
        "pairs",
        "dp_ok",
        "pmp_conv",
        "ecms_conv",
        "pmp_gap_max",
        "pmp_gap_p99",
        "ecms_dp_max",
        "dp_refine_max",
        "dp_above_max",
        "gpu_cpu",
        "gpu_gap"
    );
    for s in &summary {
        println!(
            "{:<8} {:>5} {:>5} {:>9} {:>9} {:>14.3} {:>14.3} {:>14.3} {:>14.3} {:>12.3} {:>9.3} {:>9.3}",
            s.cycle,
            s.pairs,
            s.dp_feasible,
            format!("{} ({})", s.pmp_converged, s.pmp_won_by_ecms_costate),
            s.ecms_converged,
            100.0 * s.pmp_gap_max,
            100.0 * s.pmp_gap_p99,
            100.0 * s.ecms_gap_dp_max,
            100.0 * s.dp_refinement_max,
            100.0 * s.dp_above_best_max,
            100.0 * s.gpu_cpu_max,
            100.0 * s.gpu_gap_max
        );
    }
    println!("pmp_conv (n): converged, n of them by the constant co-state");
    let bad_tol: usize = summary.iter().map(|s| s.converged_beyond_tolerance).sum();
    let bad_ecms: usize = summary.iter().map(|s| s.ecms_sustaining_pmp_not).sum();
    println!("converged beyond the SOC tolerance: {bad_tol}; ecms charge-sustaining but pmp not: {bad_ecms}");
    Ok(())
}
