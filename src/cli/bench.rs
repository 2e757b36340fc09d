//! `hevx bench`: designs per second of a backend on random sizings.

use crate::error::Result;

use super::random_workload;
use crate::control::ControllerKind;
use crate::eval::gpu::{GpuSweep, SweepStats};
use crate::eval::Backend;

#[allow(clippy::too_many_arguments)]
pub fn cmd_bench(
    backend: Backend,
    fallback_adapter: bool,
    n: usize,
    cycle_names: &[String],
    controller: ControllerKind,
    seed: u64,
    opt: &crate::control::OptimalParams,
    json: bool,
) -> Result<()> {
    let (designs, cycles) = random_workload(n, seed, cycle_names)?;
    let choice = crate::gpu::device::AdapterChoice::from_env(fallback_adapter);
    // Open the device outside the timed region: the benchmark measures evaluation.
    let t_open = std::time::Instant::now();
    let evaluator = crate::eval::Evaluator::open(backend, &choice, controller)?;
    let gpu = evaluator.gpu();
    let open_s = t_open.elapsed().as_secs_f64();
    // First, untimed, what a sweep does once and not for each design, which would otherwise
    // weigh on a short benchmark: a software adapter compiles each shader at its first
    // dispatch (seconds), and the device pool's buffers and textures are made and first touched
    // (~0.2 s for the 17 designs of a pool on UDDS on lavapipe; a sweep keeps them from one
    // chunk to the next). So the largest pool's worth of designs on every cycle.
    let t_warm = std::time::Instant::now();
    let mut warmup_designs = 0;
    if let Some(g) = &gpu {
        let slots = crate::kernels::abi::candidate_slots(opt.ratios, opt.torques);
        warmup_designs = cycles
            .iter()
            .map(|c| g.batch_size(c.steps().len(), slots))
            .max()
            .unwrap_or(1)
            .min(designs.len());
        g.evaluate(&designs[..warmup_designs], &cycles, opt)?;
    }
    let warmup_s = t_warm.elapsed().as_secs_f64();
    let stats_before = gpu.as_ref().map(|g| g.stats());
    let t0 = std::time::Instant::now();
    let (records, adapter) = evaluator.evaluate(&designs, &cycles, controller, opt)?;
    let used = if gpu.is_some() { "gpu" } else { "cpu" };
    let wall = t0.elapsed().as_secs_f64();
    let evals: u64 = records.iter().map(|r| r.candidate_evaluations).sum();
    let feasible = (0..n)
        .filter(|&i| {
            records
                .iter()
                .filter(|r| r.design_id == i)
                .all(|r| r.feasible)
        })
        .count();
    let out = serde_json::json!({
        "backend": used,
        "adapter": adapter,
        "device_open_s": open_s,
        "warmup_s": warmup_s,
        "warmup_designs": warmup_designs,
        "controller": controller,
        "cycles": cycle_names,
        "designs": n,
        "seed": seed,
        "ratios": opt.ratios,
        "torques": opt.torques,
        "wall_s": wall,
        "designs_per_s": n as f64 / wall,
        "candidate_evaluations": evals,
        "candidate_evaluations_per_s": evals as f64 / wall,
        "feasible_designs": feasible,
        "gpu": gpu.as_ref().map(|g| g.stats().since(&stats_before.unwrap_or_default())),
        "gpu_driver": gpu.as_ref().map(|g| crate::gpu::device::driver_label(&g.ctx.info.driver, &g.ctx.info.driver_info)),
        "gpu_loops_end_early": gpu.as_ref().map(|g| g.loops_end_early()),
        "gpu_march_workgroup": gpu.as_ref().map(|g| g.march_workgroup()),
        "gpu_subgroup_lanes": gpu.as_ref().map(|g| [g.ctx.info.subgroup_min_size, g.ctx.info.subgroup_max_size]),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "backend                      {}",
            out["backend"].as_str().unwrap_or("")
        );
        println!(
            "adapter                      {}",
            out["adapter"].as_str().unwrap_or("")
        );
        println!("controller                   {controller}");
        println!("cycles                       {}", cycle_names.join(","));
        println!(
            "designs                      {n} (seed {seed}; {feasible} feasible on every cycle)"
        );
        println!(
            "grid                         {} ratios x {} torques",
            opt.ratios, opt.torques
        );
        println!("wall_s                       {wall:.2}");
        println!("designs_per_s                {:.2}", n as f64 / wall);
        println!("candidate_evaluations        {evals}");
        println!("candidate_evaluations_per_s  {:.3e}", evals as f64 / wall);
        if let Some(g) = &gpu {
            let st = g.stats().since(&stats_before.unwrap_or_default());
            print_gpu(g, &st, (warmup_s, warmup_designs));
        }
    }
    Ok(())
}

/// `hevx bench --driveability`: designs per second of the dynamic model on each manoeuvre,
/// over `n` random sizings on all cores (what a sweep's `[driveability]` section costs).
pub fn cmd_bench_driveability(
    n: usize,
    seed: u64,
    manoeuvres: &[String],
    step_s: Option<f64>,
    json: bool,
) -> Result<()> {
    let (designs, _) = random_workload(n, seed, &[])?;
    let section = crate::sweep::driveability::DriveabilityFile {
        manoeuvres: manoeuvres.to_vec(),
        controller: ControllerKind::Rules.name().into(),
        weighting: "wd".into(),
        step_s,
        limits: Default::default(),
    };
    let d = crate::sweep::driveability::Driveability::from_file(
        section,
        crate::dynamic::DynamicParams::default(),
        std::path::Path::new("--driveability"),
    )
    .map_err(|e| crate::error::usage("--driveability", e.to_string()))?;
    let limits = vec![crate::dynamic::supervisor::RateLimits::default(); designs.len()];
    let mut rows = Vec::new();
    for (name, scenario) in &d.manoeuvres {
        let one = crate::sweep::driveability::Driveability {
            manoeuvres: vec![(name.clone(), scenario.clone())],
            ..d.clone()
        };
        let t0 = std::time::Instant::now();
        let cols = one.evaluate(&designs, &limits);
        let wall = t0.elapsed().as_secs_f64();
        let reason = cols.iter().find(|(c, _)| c.ends_with("_reason"));
        let incomplete = match reason {
            Some((_, crate::io::trace::ColumnData::OptStr(r))) => r.iter().flatten().count(),
            _ => 0,
        };
        rows.push(serde_json::json!({
            "manoeuvre": name,
            "simulated_s": scenario.duration_s,
            "wall_s": wall,
            "designs_per_s": n as f64 / wall,
            "designs_with_a_missing_metric": incomplete,
        }));
    }
    let out = serde_json::json!({
        "backend": "cpu",
        "threads": rayon::current_num_threads(),
        "controller": d.controller,
        "step_s": d.params.integrator.step_s,
        "designs": n,
        "seed": seed,
        "manoeuvres": rows,
    });
    if json {
        crate::outln!("{}", serde_json::to_string_pretty(&out)?)?;
        return Ok(());
    }
    crate::outln!(
        "dynamic model, {} designs (seed {seed}), controller {}, step {} s, {} threads",
        n,
        d.controller,
        d.params.integrator.step_s,
        rayon::current_num_threads()
    )?;
    crate::outln!("manoeuvre        simulated_s  wall_s  designs_per_s  missing_metric")?;
    for r in &rows {
        crate::outln!(
            "{:<16} {:>11.0} {:>7.2} {:>14.2} {:>15}",
            r["manoeuvre"].as_str().unwrap_or(""),
            r["simulated_s"].as_f64().unwrap_or(f64::NAN),
            r["wall_s"].as_f64().unwrap_or(f64::NAN),
            r["designs_per_s"].as_f64().unwrap_or(f64::NAN),
            r["designs_with_a_missing_metric"]
        )?;
    }
    Ok(())
}

/// The GPU part of the bench's text: the driver, the loop limit, the march's workgroup, the
/// untimed warm-up (seconds, designs) and where the time went.
fn print_gpu(g: &GpuSweep, st: &SweepStats, (warmup_s, warmup_designs): (f64, usize)) {
    println!(
        "gpu_driver                   {}",
        crate::gpu::device::driver_label(&g.ctx.info.driver, &g.ctx.info.driver_info)
    );
    println!(
        "gpu_loops_end_early          {} ({})",
        g.loops_end_early(),
        if g.loops_end_early() {
            "llvmpipe up to Mesa 22.3: each march in segments of its loop budget"
        } else {
            "a dispatch marches a whole cycle"
        }
    );
    println!(
        "gpu_march_workgroup          {} invocations (the adapter's subgroups: {}-{} lanes)",
        g.march_workgroup(),
        g.ctx.info.subgroup_min_size,
        g.ctx.info.subgroup_max_size
    );
    println!("gpu_warmup_s                 {warmup_s:.2} ({warmup_designs} designs, untimed: shader compilation and the device pool's allocation)");
    println!(
        "gpu_pool                     {} designs on the device at once",
        st.pool
    );
    println!("gpu_table_s                  {:.2}", st.table_s);
    println!("gpu_march_s                  {:.2}", st.march_s);
    println!(
        "gpu_rounds                   {} ({} probes marched, {} used by the shootings)",
        st.rounds, st.probes_marched, st.probes_used
    );
    println!("gpu_march_dispatches         {}", st.march_dispatches);
    println!(
        "gpu_pool_allocations         {} (the pool's buffers made anew for a cycle)",
        st.pool_allocations
    );
}
