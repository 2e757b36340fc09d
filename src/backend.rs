//! Where designs are evaluated: the CPU reference path ([`crate::evaluate`]) or the GPU sweep
//! (`shaders/candidate_table.wgsl` + `shaders/pmp_sweep.wgsl`), chosen with `--backend
//! auto|gpu|cpu`. Both give the same [`EvalRecord`]s and both shoot with the same
//! [`Shooter`]; the GPU evaluates one probe of every still-shooting design per dispatch, so
//! there is no host round trip per design.

use std::sync::Once;

use crate::control::pmp::{pmp_lambda_guess, March};
use crate::control::shooting::Shooter;
use crate::control::OptimalParams;
use crate::cycle::Cycle;
use crate::design::Design;
use crate::error::{HevxError, Result};
use crate::evaluate::{evaluate_designs, EvalRecord};
use crate::gpu::device::{gpu_context, AdapterChoice, GpuContext, GpuError};
use crate::gpu::kernel::{
    max_items_per_binding, output_buffer, read_buffer, storage_buffer, uniform_buffer,
    workgroups_for, Binding, ComputeKernel,
};
use crate::layout::{
    candidate_slots, kernel_source, steps_per_dispatch, DesignGpu, ProbeGpu, ProbeStateGpu,
    StepGpu, SweepParamsGpu,
};
use crate::model::Vehicle;
use crate::sim::UNMET_TOL_NM;
use crate::units::{L_PER_GAL, M_PER_MI};

/// The `--backend` choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// A GPU adapter with compute support if there is one, else the CPU path (said once).
    Auto,
    /// The GPU sweep (fails when there is no adapter).
    Gpu,
    /// The CPU reference path.
    Cpu,
}

/// Workgroup size of `candidate_table` (its `@workgroup_size`).
const WORKGROUP: u32 = 64;
/// Workgroup size of `pmp_sweep`: small, because a round may hold only a few probes and a
/// software adapter runs each workgroup on one thread.
const SWEEP_WORKGROUP: u32 = 8;
/// Most designs in one batch, whatever the binding limit allows (keeps memory bounded).
const MAX_BATCH: usize = 4096;

fn gpu_err(e: GpuError) -> HevxError {
    HevxError::Invalid(format!("GPU: {e}"))
}

/// The GPU pipelines on one device.
pub struct GpuSweep {
    pub ctx: GpuContext,
    table_kernel: ComputeKernel,
    sweep_kernel: ComputeKernel,
    /// Largest batch the device's binding limits allow per cycle length, overridable for tests.
    pub max_batch: usize,
}

impl GpuSweep {
    pub fn new(ctx: GpuContext) -> Result<GpuSweep> {
        use Binding::*;
        let table_kernel = ComputeKernel::new(
            &ctx,
            "candidate_table",
            &kernel_source("candidate_table"),
            "main",
            &[Uniform, ReadOnlyStorage, ReadOnlyStorage, Storage, Storage],
        )
        .map_err(gpu_err)?;
        let sweep_kernel = ComputeKernel::new(
            &ctx,
            "pmp_sweep",
            &kernel_source("pmp_sweep"),
            "main",
            &[
                Uniform,
                ReadOnlyStorage,
                ReadOnlyStorage,
                ReadOnlyStorage,
                ReadOnlyStorage,
                Storage,
            ],
        )
        .map_err(gpu_err)?;
        Ok(GpuSweep {
            ctx,
            table_kernel,
            sweep_kernel,
            max_batch: MAX_BATCH,
        })
    }

    /// Opens a device as `choice` says and builds the pipelines.
    pub fn open(choice: &AdapterChoice) -> Result<GpuSweep> {
        GpuSweep::new(gpu_context(choice).map_err(gpu_err)?)
    }

    /// The adapter's label (goes into results).
    pub fn adapter(&self) -> String {
        self.ctx.label()
    }

    /// Every design on every cycle under `pmp`, in the order of [`evaluate_designs`].
    pub fn evaluate(
        &self,
        designs: &[Design],
        cycles: &[Cycle],
        opt: &OptimalParams,
    ) -> Result<Vec<EvalRecord>> {
        opt.validate()?;
        let mut per_cycle: Vec<Vec<EvalRecord>> = Vec::with_capacity(cycles.len());
        for c in cycles {
            per_cycle.push(self.evaluate_cycle(designs, c, opt)?);
        }
        // Order as the CPU path: design-major, cycles in turn.
        let mut out = Vec::with_capacity(designs.len() * cycles.len());
        for i in 0..designs.len() {
            for recs in &per_cycle {
                out.push(recs[i].clone());
            }
        }
        Ok(out)
    }

    /// Designs per batch for a cycle of `n_steps` steps.
    pub fn batch_size(&self, n_steps: usize, n_slots: u32) -> usize {
        let per_design = n_steps as u64 * u64::from(n_slots) * 8;
        let by_limit = max_items_per_binding(&self.ctx, per_design) as usize;
        by_limit.clamp(1, self.max_batch)
    }

    fn evaluate_cycle(
        &self,
        designs: &[Design],
        c: &Cycle,
        opt: &OptimalParams,
    ) -> Result<Vec<EvalRecord>> {
        let steps = c.steps();
        let gsteps: Vec<StepGpu> = steps.iter().map(StepGpu::from_step).collect();
        let n_slots = candidate_slots(opt.ratios, opt.torques);
        let batch = self.batch_size(steps.len(), n_slots);
        let steps_buf = storage_buffer(&self.ctx, "steps", &gsteps);
        let mut out = Vec::with_capacity(designs.len());
        for (b, chunk) in designs.chunks(batch).enumerate() {
            out.extend(self.evaluate_batch(
                b * batch,
                chunk,
                c,
                &steps,
                &steps_buf,
                opt,
                n_slots,
            )?);
        }
        Ok(out)
    }

    fn params(
        &self,
        n_steps: usize,
        opt: &OptimalParams,
        n_slots: u32,
        n_designs: usize,
        n_probes: usize,
        row_stride: u32,
    ) -> SweepParamsGpu {
        SweepParamsGpu {
            n_steps: n_steps as u32,
            n_ratios: opt.ratios,
            n_torques: opt.torques,
            n_slots,
            n_designs: n_designs as u32,
            n_probes: n_probes as u32,
            row_stride,
            step_begin: 0,
            gamma_high_kg_s: opt.gamma_high_kg_s as f32,
            gamma_low_kg_s: opt.gamma_low_kg_s as f32,
            step_end: n_steps as u32,
            _pad0: 0,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn evaluate_batch(
        &self,
        first_id: usize,
        designs: &[Design],
        c: &Cycle,
        steps: &[crate::cycle::Step],
        steps_buf: &wgpu::Buffer,
        opt: &OptimalParams,
        n_slots: u32,
    ) -> Result<Vec<EvalRecord>> {
        let ctx = &self.ctx;
        let n = designs.len();
        let n_steps = steps.len();
        let vehicles: Vec<Vehicle> = designs.iter().map(Vehicle::new).collect();
        let gdesigns: Vec<DesignGpu> = vehicles.iter().map(DesignGpu::from_vehicle).collect();
        let designs_buf = storage_buffer(ctx, "designs", &gdesigns);

        // 1. Candidate tables of the whole batch.
        let items = (n * n_steps) as u32;
        let wg = workgroups_for(ctx, items, WORKGROUP).map_err(gpu_err)?;
        let params = self.params(n_steps, opt, n_slots, n, 0, wg[0] * WORKGROUP);
        let params_buf = uniform_buffer(ctx, "table params", &params);
        let table_buf = output_buffer(
            ctx,
            "candidate table",
            (n * n_steps) as u64 * u64::from(n_slots) * 8,
        );
        let info_buf = output_buffer(ctx, "step info", (n * n_steps) as u64 * 8);
        self.table_kernel
            .dispatch(
                ctx,
                &[&params_buf, &designs_buf, steps_buf, &table_buf, &info_buf],
                wg,
            )
            .map_err(gpu_err)?;
        let info: Vec<[f32; 2]> = read_buffer(ctx, &info_buf, n * n_steps).map_err(gpu_err)?;

        // 2. Shooting: one probe per still-shooting design per dispatch.
        let mut shooters: Vec<Shooter> = vehicles
            .iter()
            .map(|v| {
                let soc0 = v.battery.soc_initial;
                Shooter::new(
                    pmp_lambda_guess(v, soc0),
                    soc0,
                    opt.soc_tolerance,
                    opt.max_iterations,
                    opt.tie_kg_s,
                )
            })
            .collect();
        let evals_per_march: Vec<u64> = (0..n)
            .map(|i| {
                info[i * n_steps..(i + 1) * n_steps]
                    .iter()
                    .map(|x| x[1] as u64)
                    .sum()
            })
            .collect();
        loop {
            let mut probes = Vec::new();
            let mut owners = Vec::new();
            for (i, sh) in shooters.iter_mut().enumerate() {
                if let Some(p) = sh.next_probe() {
                    probes.push(probe_gpu(i, p.lambda0, p.tie.soc, p.tie.band_kg_s));
                    owners.push(i);
                }
            }
            if probes.is_empty() {
                break;
            }
            let results = self.run_probes(
                &designs_buf,
                steps_buf,
                &table_buf,
                &probes,
                &gdesigns,
                n_steps,
                opt,
                n_slots,
            )?;
            for (r, &i) in results.iter().zip(&owners) {
                shooters[i].feed(march_of(r, evals_per_march[i]));
            }
        }

        // 3. The chosen probe of every design once more, for its fuel, SOC and ΔE.
        let finals: Vec<ProbeGpu> = shooters
            .iter()
            .enumerate()
            .map(|(i, sh)| {
                let s = sh.shot().expect("shooting finished");
                probe_gpu(i, s.lambda0, s.tie.soc, s.tie.band_kg_s)
            })
            .collect();
        let results = self.run_probes(
            &designs_buf,
            steps_buf,
            &table_buf,
            &finals,
            &gdesigns,
            n_steps,
            opt,
            n_slots,
        )?;

        let distance_m: f64 = steps.iter().map(|s| s.v_mean_mps * s.dt_s).sum();
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let shot = shooters[i].shot().expect("shooting finished");
            let r = &results[i];
            let v = &vehicles[i];
            let unmet_s: f64 = info[i * n_steps..(i + 1) * n_steps]
                .iter()
                .zip(steps)
                .filter(|(x, _)| f64::from(x[0]) > UNMET_TOL_NM)
                .map(|(_, s)| s.dt_s)
                .sum();
            let fuel_kg = f64::from(r.fuel_kg);
            let fuel_l = fuel_kg / v.engine.fuel_density_kg_per_l;
            let fuel_j = fuel_kg * v.engine.lhv_j_per_kg;
            let mut reason = shot.reason.clone();
            if unmet_s > 0.0 {
                let first = info[i * n_steps..(i + 1) * n_steps]
                    .iter()
                    .position(|x| f64::from(x[0]) > UNMET_TOL_NM)
                    .map(|k| c.time_s[k + 1])
                    .unwrap_or(0.0);
                let follow = format!("cannot follow the cycle: {unmet_s:.0} s of demand beyond the engine and ISA (first at t = {first:.0} s)");
                reason = Some(match reason {
                    Some(x) => format!("{follow}; {x}"),
                    None => follow,
                });
            }
            if reason.is_none() && r.stuck_step >= 0 {
                reason = Some(format!(
                    "no admissible control at step {} (battery voltage limit)",
                    r.stuck_step
                ));
            }
            out.push(EvalRecord {
                design_id: first_id + i,
                design: v.name.clone(),
                cycle: c.name.clone(),
                controller: "pmp".into(),
                mass_kg: v.mass.total_kg,
                fuel_kg,
                mpg: (fuel_l > 0.0).then(|| (distance_m / M_PER_MI) / (fuel_l / L_PER_GAL)),
                l_per_100km: if distance_m > 0.0 {
                    fuel_l / (distance_m / 1e5)
                } else {
                    0.0
                },
                soc_initial: v.battery.soc_initial,
                soc_final: f64::from(r.soc),
                delta_e_over_fuel: if fuel_j > 0.0 {
                    f64::from(r.battery_j) / fuel_j
                } else {
                    0.0
                },
                lambda0: Some(shot.lambda0),
                shooting_iterations: Some(shot.iterations),
                converged: Some(shot.converged),
                unmet_demand_s: unmet_s,
                feasible: reason.is_none(),
                infeasible_reason: reason,
                candidate_evaluations: shot.evaluations + evals_per_march[i],
            });
        }
        Ok(out)
    }

    /// Marches `probes` over a given candidate table (uploaded), as a sweep would: for testing the
    /// kernel against its twin.
    pub fn march_table(
        &self,
        designs: &[DesignGpu],
        steps: &[StepGpu],
        table: &[[f32; 2]],
        probes: &[ProbeGpu],
        opt: &OptimalParams,
    ) -> Result<Vec<ProbeStateGpu>> {
        let ctx = &self.ctx;
        let n_slots = candidate_slots(opt.ratios, opt.torques);
        let d = storage_buffer(ctx, "designs", designs);
        let s = storage_buffer(ctx, "steps", steps);
        let t = storage_buffer(ctx, "table", table);
        self.run_probes(&d, &s, &t, probes, designs, steps.len(), opt, n_slots)
    }

    /// Marches every probe over the whole cycle, in dispatches of at most
    /// [`steps_per_dispatch`] steps, and returns the final states.
    #[allow(clippy::too_many_arguments)]
    fn run_probes(
        &self,
        designs_buf: &wgpu::Buffer,
        steps_buf: &wgpu::Buffer,
        table_buf: &wgpu::Buffer,
        probes: &[ProbeGpu],
        gdesigns: &[DesignGpu],
        n_steps: usize,
        opt: &OptimalParams,
        n_slots: u32,
    ) -> Result<Vec<ProbeStateGpu>> {
        let ctx = &self.ctx;
        let wg = workgroups_for(ctx, probes.len() as u32, SWEEP_WORKGROUP).map_err(gpu_err)?;
        let probes_buf = storage_buffer(ctx, "probes", probes);
        let start: Vec<ProbeStateGpu> = probes
            .iter()
            .map(|p| ProbeStateGpu::start(gdesigns[p.design as usize].bat_soc_initial, p.lambda0))
            .collect();
        let states_buf = storage_buffer(ctx, "probe states", &start);
        let seg = steps_per_dispatch(n_slots) as usize;
        let params: Vec<wgpu::Buffer> = (0..n_steps)
            .step_by(seg)
            .map(|k0| {
                let p = SweepParamsGpu {
                    step_begin: k0 as u32,
                    step_end: (k0 + seg).min(n_steps) as u32,
                    ..self.params(
                        n_steps,
                        opt,
                        n_slots,
                        gdesigns.len(),
                        probes.len(),
                        wg[0] * SWEEP_WORKGROUP,
                    )
                };
                uniform_buffer(ctx, "sweep params", &p)
            })
            .collect();
        let sets: Vec<Vec<&wgpu::Buffer>> = params
            .iter()
            .map(|p| {
                vec![
                    p,
                    designs_buf,
                    steps_buf,
                    table_buf,
                    &probes_buf,
                    &states_buf,
                ]
            })
            .collect();
        self.sweep_kernel
            .dispatch_sequence(ctx, &sets, wg)
            .map_err(gpu_err)?;
        read_buffer(ctx, &states_buf, probes.len()).map_err(gpu_err)
    }
}

fn probe_gpu(design: usize, lambda0: f64, tie_soc: f64, band: f64) -> ProbeGpu {
    ProbeGpu {
        design: design as u32,
        lambda0: lambda0 as f32,
        tie_soc: tie_soc as f32,
        tie_band_kg_s: band as f32,
    }
}

fn march_of(r: &ProbeStateGpu, evaluations: u64) -> March {
    March {
        soc_final: f64::from(r.soc),
        fuel_kg: f64::from(r.fuel_kg),
        evaluations,
        stuck_at: (r.stuck_step >= 0).then_some(r.stuck_step as usize),
    }
}

/// Says once per process that `auto` fell back to the CPU.
static FALLBACK_NOTICE: Once = Once::new();

/// Evaluates with the chosen backend. `auto` takes a GPU adapter with compute support and
/// otherwise the CPU path, saying so once on stderr. The GPU sweep runs `pmp` only. Returns the
/// records and the name of what ran them.
pub fn evaluate_with(
    backend: Backend,
    choice: &AdapterChoice,
    designs: &[Design],
    cycles: &[Cycle],
    controller: &str,
    opt: &OptimalParams,
) -> Result<(Vec<EvalRecord>, String)> {
    let cpu_label = || {
        format!(
            "CPU reference, {} rayon threads",
            rayon::current_num_threads()
        )
    };
    let gpu = match backend {
        Backend::Cpu => None,
        Backend::Gpu => {
            if controller != "pmp" {
                return Err(HevxError::Invalid(format!(
                    "the GPU backend evaluates the pmp controller only, not `{controller}` (use --backend cpu)"
                )));
            }
            Some(GpuSweep::open(choice)?)
        }
        Backend::Auto => {
            if controller != "pmp" {
                None
            } else {
                match GpuSweep::open(choice) {
                    Ok(g) => Some(g),
                    Err(e) => {
                        FALLBACK_NOTICE
                            .call_once(|| eprintln!("note: {e}; evaluating on the CPU instead"));
                        None
                    }
                }
            }
        }
    };
    match gpu {
        Some(g) => Ok((g.evaluate(designs, cycles, opt)?, g.adapter())),
        None => Ok((
            evaluate_designs(designs, cycles, controller, opt)?,
            cpu_label(),
        )),
    }
}
