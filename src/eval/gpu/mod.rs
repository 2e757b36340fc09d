//! The GPU sweep (`shaders/candidate_table.wgsl` + `shaders/pmp_sweep.wgsl`): the same
//! [`EvalRecord`]s as the CPU reference path ([`crate::eval::cpu`]), shot with the same
//! [`Shooter`]. The GPU keeps a pool of designs on the device and marches, each round, the
//! probe every design in the pool asks for (and, on lanes that would idle, the probes it would
//! ask for next), so there is no host round trip per design. Each design is shot twice, with
//! the SOC-dependent co-state and with the constant one of `ecms` (each probe says which), and
//! the better charge-sustaining result is kept, as the CPU's `pmp` does
//! ([`crate::control::pmp::pmp_shoot_both`]).
//!
//! The pieces: the device pool's buffers and textures ([`pool`]), a design's place in it with
//! its shootings and record ([`slot`]), which probes a round marches ([`schedule`]), where the
//! time went ([`stats`]); this file builds the pipelines and runs the rounds.

mod pool;
mod schedule;
mod slot;
mod stats;

pub use stats::SweepStats;

use pool::{CyclePlan, PoolNeeds, PoolResources};
use schedule::probes_for_round;
use slot::{CycleRun, PoolSlot};

use super::GPU_CONTROLLER;

use crate::control::OptimalParams;
use crate::cycle::Cycle;
use crate::design::Design;
use crate::error::{HevxError, Result};
use crate::eval::cpu::{evaluate_designs, EvalRecord};
use crate::gpu::device::{gpu_context, AdapterChoice, GpuContext};
use crate::gpu::kernel::{
    max_items_per_binding, read_buffer, storage_buffer, uniform_buffer, workgroups_for, Bound,
    ComputeKernel, TexelTable, TEXEL_ROW,
};
use crate::kernels::abi::{
    candidate_slots, step_entries, DesignGpu, ProbeGpu, ProbeStateGpu, StepGpu, SweepParamsGpu,
    HULL_SLOT, MARCH_INFO_WORDS,
};
use crate::kernels::kernel_source;
use crate::kernels::pmp_sweep::{march_loop_budget, march_segments};
use crate::kernels::pmp_sweep_twin::pmp_step_loops;
use rayon::prelude::*;

/// The workgroup size of `pmp_sweep` on an adapter, set at pipeline creation (the kernel's
/// pipeline-overridable `MARCH_WORKGROUP`): one subgroup a workgroup, marching one probe with
/// every lane busy ([`crate::gpu::device::subgroup_workgroup`]).
pub fn march_workgroup(ctx: &GpuContext) -> u32 {
    crate::gpu::device::subgroup_workgroup(
        [ctx.info.subgroup_min_size, ctx.info.subgroup_max_size],
        ctx.limits.max_compute_invocations_per_workgroup,
    )
}

/// Most designs in the device pool, whatever the binding limit allows (keeps memory bounded).
const MAX_BATCH: usize = 4096;

/// Bytes of candidate tables the device pool holds on a software adapter: 16 designs on UDDS
/// on the default grid (~9 MB each). A larger pool takes fewer rounds at the cost of tables
/// slower to write into the larger texture.
const SOFTWARE_POOL_TABLE_BYTES: u64 = 144 << 20;

/// The GPU pipelines on one device.
pub struct GpuSweep {
    pub ctx: GpuContext,
    table_kernel: ComputeKernel,
    sweep_kernel: ComputeKernel,
    /// Largest pool the device's binding limits allow per cycle length, overridable for tests.
    pub max_batch: usize,
    stats: std::sync::Mutex<SweepStats>,
    /// The device pool's buffers and textures, kept from one cycle's evaluation to the next.
    pool: std::sync::Mutex<Option<PoolResources>>,
    /// Whether the adapter ends a shader's loops early (llvmpipe up to Mesa 22.3; asked once,
    /// [`crate::gpu::loop_limit`]): the march's loop budget is then [`march_loop_budget`].
    loops_end_early: bool,
    /// Invocations of a `pmp_sweep` workgroup ([`march_workgroup`]).
    march_workgroup: u32,
    /// Invocations of a `candidate_table` workgroup (its `@workgroup_size`).
    table_workgroup: u32,
}

impl GpuSweep {
    pub fn new(ctx: GpuContext) -> Result<GpuSweep> {
        let wg = march_workgroup(&ctx);
        GpuSweep::with_march_workgroup(ctx, wg)
    }

    /// The pipelines with `pmp_sweep`'s workgroup of `workgroup` invocations instead of the
    /// adapter's widest subgroup: for testing a workgroup narrower or wider than a subgroup.
    pub fn with_march_workgroup(ctx: GpuContext, workgroup: u32) -> Result<GpuSweep> {
        GpuSweep::with_march(ctx, &kernel_source("pmp_sweep"), workgroup)
    }

    /// The pipelines with `pmp_sweep` built from `source` (the assembled WGSL) instead: for
    /// comparing variants of the march kernel.
    pub fn with_march_source(ctx: GpuContext, source: &str) -> Result<GpuSweep> {
        let wg = march_workgroup(&ctx);
        GpuSweep::with_march(ctx, source, wg)
    }

    fn with_march(ctx: GpuContext, source: &str, workgroup: u32) -> Result<GpuSweep> {
        if !ctx.device.features().contains(wgpu::Features::SUBGROUP) {
            return Err(HevxError::Backend {
                backend: "GPU",
                message: format!(
                "adapter {} has no subgroup operations (wgpu feature `subgroups`), which the PMP march needs; use --backend cpu",
                ctx.label()
            )});
        }
        // Bindings and the table kernel's workgroup size come from the WGSL itself.
        let (table_kernel, table_iface) = ComputeKernel::reflected(
            &ctx,
            "candidate_table",
            &kernel_source("candidate_table"),
            "main",
            &[],
        )?;
        let (sweep_kernel, _) = ComputeKernel::reflected(
            &ctx,
            "pmp_sweep",
            source,
            "main",
            &[("MARCH_WORKGROUP", f64::from(workgroup))],
        )?;
        let loops_end_early = crate::gpu::loop_limit::loops_end_early(&ctx)?;
        Ok(GpuSweep {
            march_workgroup: workgroup,
            table_workgroup: table_iface.workgroup_size[0],
            ctx,
            table_kernel,
            sweep_kernel,
            max_batch: MAX_BATCH,
            stats: std::sync::Mutex::new(SweepStats::default()),
            pool: std::sync::Mutex::new(None),
            loops_end_early,
        })
    }

    /// Opens a device as `choice` says and builds the pipelines.
    pub fn open(choice: &AdapterChoice) -> Result<GpuSweep> {
        GpuSweep::new(gpu_context(choice)?)
    }

    /// Loop iterations a probe may run in one dispatch of `pmp_sweep`: where the adapter ends
    /// loops early (llvmpipe up to Mesa 22.3), that limit shared by a workgroup's SIMD vectors
    /// ([`march_loop_budget`]; a vector is a subgroup); elsewhere (a GPU, Mesa 25.0's
    /// llvmpipe), enough for a long cycle in one dispatch.
    pub fn loop_budget(&self) -> u32 {
        if self.loops_end_early {
            march_loop_budget(self.march_workgroup.div_ceil(self.lanes().0))
        } else {
            1 << 22
        }
    }

    /// Invocations of a `pmp_sweep` workgroup ([`march_workgroup`]).
    pub fn march_workgroup(&self) -> u32 {
        self.march_workgroup
    }

    /// Whether the adapter ends a shader's loops early ([`crate::gpu::loop_limit`]).
    pub fn loops_end_early(&self) -> bool {
        self.loops_end_early
    }

    /// Marches as if the adapter ended loops early: [`march_loop_budget`] a dispatch, each
    /// probe's march cut into segments that dispatches take on in turn. For testing that path
    /// where loops run out (there is no way back: where loops do end early, a larger budget
    /// would cut searches short).
    pub fn with_segmented_march(mut self) -> GpuSweep {
        self.loops_end_early = true;
        self
    }

    /// The fewest and most lanes that march one probe: a subgroup of the adapter, or the
    /// workgroup where the subgroup is wider.
    pub fn lanes(&self) -> (u32, u32) {
        let i = &self.ctx.info;
        let lo = i.subgroup_min_size.max(1);
        let hi = i.subgroup_max_size.max(lo);
        (lo.min(self.march_workgroup), hi.min(self.march_workgroup))
    }

    /// Where the time of the evaluations so far went.
    pub fn stats(&self) -> SweepStats {
        *self.stats.lock().expect("stats lock")
    }

    /// The adapter's label (goes into results).
    pub fn adapter(&self) -> String {
        self.ctx.label()
    }

    /// Every design on every cycle under `pmp` (both co-states shot, the better kept), in the
    /// order of [`evaluate_designs`].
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

    /// Designs in the device pool for a cycle of `n_steps` steps: as many candidate tables as
    /// the largest texture holds (on a software adapter, [`SOFTWARE_POOL_TABLE_BYTES`] of
    /// them), and step-info rows as the storage-binding limit allows.
    pub fn batch_size(&self, n_steps: usize, n_slots: u32) -> usize {
        let by_limit = max_items_per_binding(&self.ctx, n_steps as u64 * 16) as usize;
        let mut pool = by_limit.min(self.designs_per_texel_table(n_steps, n_slots));
        if self.ctx.info.device_type == wgpu::DeviceType::Cpu {
            let table_bytes = design_table_entries(n_steps, n_slots) * 8;
            pool = pool.min((SOFTWARE_POOL_TABLE_BYTES / table_bytes.max(1)) as usize);
        }
        pool.clamp(1, self.max_batch)
    }

    /// Designs whose candidate tables one texel table holds (the march reads them as one).
    fn designs_per_texel_table(&self, n_steps: usize, n_slots: u32) -> usize {
        let texels = u64::from(self.ctx.limits.max_texture_dimension_2d) * u64::from(TEXEL_ROW);
        (texels / design_table_entries(n_steps, n_slots).max(1)) as usize
    }

    /// One cycle: a pool of `batch_size` design slots on the device. Each round marches one
    /// probe of every design in the pool; a design whose shooting is over leaves the pool and
    /// the next design takes its slot (its candidate table is computed there first), so a design
    /// that needs many probes never holds the others up.
    fn evaluate_cycle(
        &self,
        designs: &[Design],
        c: &Cycle,
        opt: &OptimalParams,
    ) -> Result<Vec<EvalRecord>> {
        if designs.is_empty() {
            return Ok(Vec::new());
        }
        let plan = self.plan_cycle(c, opt, designs.len())?;
        // Held for the whole cycle (the device runs one evaluation at a time anyway); given
        // back at the end for the next cycle, and dropped should this one fail.
        let mut kept = self.pool.lock().expect("pool lock");
        let (res, allocated) = PoolResources::kept_or_made(kept.take(), &self.ctx, plan.needs)?;
        let mut run = CycleRun {
            slots: (0..plan.pool).map(|_| None).collect(),
            out: vec![None; designs.len()],
            to_settle: Vec::new(),
            next: 0,
            stats: SweepStats {
                pool: plan.pool,
                pool_allocations: allocated,
                ..SweepStats::default()
            },
        };
        let lanes = speculation_lanes(&self.ctx, self.march_workgroup);
        loop {
            // 1. Every design takes what has been marched for it; those whose shooting is over
            //    leave the pool.
            run.collect_finished(c, &plan);
            // 2. Free slots take the next designs; their tables are computed in place.
            self.fill_free_slots(&mut run, designs, &res, &plan, opt)?;
            // 3. The probe every design in the pool asks for; lanes to spare go to the probes
            //    it would ask for next.
            let (probes, owners) = probes_for_round(&mut run.slots, lanes);
            if probes.is_empty() {
                if run.next >= designs.len() && run.slots.iter().all(Option::is_none) {
                    break;
                }
                continue;
            }
            // 4. March them; every march is kept by its design.
            self.march_round(&mut run, &res, &plan, probes, owners, opt)?;
        }
        run.stats.probes_used = run
            .out
            .iter()
            .flatten()
            .map(|r| r.shooting_iterations.unwrap_or(0) as usize)
            .sum();
        self.stats.lock().expect("stats lock").add(&run.stats);
        *kept = Some(res);
        // The designs DP should settle go to the CPU reference, which shoots them again and
        // settles them the same way (their records are the reference's).
        for r in settle_on_cpu(designs, c, opt, &run.to_settle)? {
            let i = r.design_id;
            run.out[i] = Some(r);
        }
        Ok(run
            .out
            .into_iter()
            .map(|r| r.expect("every design evaluated"))
            .collect())
    }

    /// How one cycle is laid out on the device for `n_designs` designs: each distinct step
    /// tabulated once (its repeats point the march to its row), the pool's size, and where its
    /// tables, hull areas, step info and march info go. An error where one design's table
    /// cannot fit the adapter.
    fn plan_cycle(&self, c: &Cycle, opt: &OptimalParams, n_designs: usize) -> Result<CyclePlan> {
        let ctx = &self.ctx;
        let steps = c.steps();
        let n_steps = steps.len();
        if n_steps == 0 {
            return Err(HevxError::Backend {
                backend: "GPU",
                message: format!("cycle `{}` has no steps to evaluate", c.name),
            });
        }
        let (gsteps, table_steps) = StepGpu::table_order(&steps);
        let n_slots = candidate_slots(opt.ratios, opt.torques);
        let per_design = design_table_entries(n_steps, n_slots) * 8;
        if max_items_per_binding(ctx, n_steps as u64 * 16) == 0
            || self.designs_per_texel_table(n_steps, n_slots) == 0
        {
            return Err(HevxError::Backend { backend: "GPU", message: format!(
                "cycle `{}`: one design's candidate table ({} steps, {:.0} MiB) exceeds the adapter's largest texture ({} rows of {TEXEL_ROW} texels) or its step info the storage-binding limit ({} MiB); use --backend cpu or a shorter cycle",
                c.name,
                n_steps,
                per_design as f64 / 1048576.0,
                ctx.limits.max_texture_dimension_2d,
                ctx.limits.max_storage_buffer_binding_size.min(ctx.limits.max_buffer_size) / 1048576
            )});
        }
        let pool = self.batch_size(n_steps, n_slots).min(n_designs);
        // The table kernel writes the texel tables the march reads: the designs' regions, then
        // their hull areas (`SweepParamsGpu::hull_base`).
        let design_entries = n_steps as u64 * u64::from(step_entries(n_slots));
        let design_hull_entries = n_steps as u64 * u64::from(HULL_SLOT);
        let hull_base = pool as u64 * design_entries;
        let hull_base_u32 = u32::try_from(hull_base).map_err(|_| HevxError::Backend {
            backend: "GPU",
            message: format!(
                "cycle `{}`: a pool of {pool} candidate tables exceeds 2^32 entries",
                c.name
            ),
        })?;
        let design_march_texels = (n_steps * MARCH_INFO_WORDS / 4) as u64;
        let needs = PoolNeeds {
            designs: pool as u64,
            table_texels: hull_base + pool as u64 * design_hull_entries,
            info_rows: (pool * n_steps) as u64,
            march_texels: pool as u64 * design_march_texels,
        };
        let table_wg = workgroups_for(ctx, table_steps as u32, self.table_workgroup)?;
        Ok(CyclePlan {
            steps_buf: storage_buffer(ctx, "steps", &gsteps),
            distance_m: steps.iter().map(|s| s.v_mean_mps * s.dt_s).sum(),
            steps,
            table_steps,
            n_slots,
            pool,
            hull_base: hull_base_u32,
            needs,
            table_wg,
        })
    }

    /// Gives each free slot of the pool the next design and computes the new designs' candidate
    /// tables, step info and march info in place (one table dispatch each, submitted together).
    fn fill_free_slots(
        &self,
        run: &mut CycleRun,
        designs: &[Design],
        res: &PoolResources,
        plan: &CyclePlan,
        opt: &OptimalParams,
    ) -> Result<()> {
        let ctx = &self.ctx;
        let n_steps = plan.steps.len();
        let mut filled = Vec::new();
        for (k, slot) in run.slots.iter_mut().enumerate() {
            if slot.is_none() && run.next < designs.len() {
                let v = designs[run.next].vehicle();
                let g = DesignGpu::from_vehicle(&v);
                ctx.queue.write_buffer(
                    &res.designs,
                    (k * std::mem::size_of::<DesignGpu>()) as u64,
                    bytemuck::bytes_of(&g),
                );
                *slot = Some(PoolSlot::new(run.next, v, g, opt));
                filled.push(k);
                run.next += 1;
            }
        }
        if filled.is_empty() {
            return Ok(());
        }
        let t0 = std::time::Instant::now();
        let params: Vec<wgpu::Buffer> = filled
            .iter()
            .map(|&k| {
                let p = SweepParamsGpu {
                    design_begin: k as u32,
                    build_front: 1,
                    hull_base: plan.hull_base,
                    table_steps: plan.table_steps as u32,
                    row_stride: plan.table_wg[0] * self.table_workgroup,
                    ..SweepParamsGpu::for_cycle(n_steps, opt, self.loop_budget())
                };
                uniform_buffer(ctx, "table params", &p)
            })
            .collect();
        // The kernel writes the table and the march info straight into the texel tables the
        // march reads.
        let sets: Vec<Vec<Bound>> = params
            .iter()
            .map(|p| {
                vec![
                    p.into(),
                    (&res.designs).into(),
                    (&plan.steps_buf).into(),
                    (&res.table_tex).into(),
                    (&res.info).into(),
                    (&res.march_tex).into(),
                ]
            })
            .collect();
        self.table_kernel
            .dispatch_sequence_bound(ctx, &sets, plan.table_wg)?;
        let info: Vec<[f32; 4]> = read_buffer(ctx, &res.info, plan.pool * n_steps)?;
        for &k in &filled {
            let s = run.slots[k].as_mut().expect("just filled");
            s.info = info[k * n_steps..(k + 1) * n_steps].to_vec();
            s.evals_per_march = s.info.iter().map(|x| front_or_all(x) as u64).sum();
        }
        run.stats.table_s += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Marches one round's `probes` (of the designs in `owners`, slot by slot) and gives each
    /// design its marches. Designs of like fronts go side by side: a workgroup's invocations
    /// loop as long as the longest front among them.
    fn march_round(
        &self,
        run: &mut CycleRun,
        res: &PoolResources,
        plan: &CyclePlan,
        probes: Vec<ProbeGpu>,
        owners: Vec<usize>,
        opt: &OptimalParams,
    ) -> Result<()> {
        let slots = &run.slots;
        let slot = |k: usize| slots[k].as_ref().expect("owner");
        let mut order: Vec<usize> = (0..probes.len()).collect();
        order.sort_by_key(|&i| slot(owners[i]).evals_per_march);
        let probes: Vec<ProbeGpu> = order.iter().map(|&i| probes[i]).collect();
        let owners: Vec<usize> = order.iter().map(|&i| owners[i]).collect();
        let mut front = vec![0u32; plan.steps.len()];
        for &k in &owners {
            for (f, i) in front.iter_mut().zip(&slot(k).info) {
                *f = (*f).max(i[2] as u32);
            }
        }
        let start: Vec<ProbeStateGpu> = owners
            .iter()
            .zip(&probes)
            .map(|(&k, p)| ProbeStateGpu::start(slot(k).gpu.bat_soc_initial, p.lambda0))
            .collect();
        let t0 = std::time::Instant::now();
        let (results, dispatched) = self.run_probes(
            &res.designs,
            &res.table_tex,
            &res.march_tex,
            &probes,
            &start,
            &front,
            opt,
            plan.n_slots,
            plan.hull_base,
        )?;
        run.stats.march_s += t0.elapsed().as_secs_f64();
        run.stats.rounds += 1;
        run.stats.probes_marched += probes.len();
        run.stats.march_dispatches += dispatched;
        for ((r, &k), p) in results.iter().zip(&owners).zip(&probes) {
            let s = run.slots[k].as_mut().expect("owner");
            s.marched.push((*p, *r));
        }
        Ok(())
    }

    /// Marches `probes` over a given candidate table and its step info (uploaded), as a sweep
    /// would: for testing the kernel against its twin.
    pub fn march_table(
        &self,
        designs: &[DesignGpu],
        steps: &[StepGpu],
        table: &[[f32; 2]],
        step_info: &[[f32; 4]],
        probes: &[ProbeGpu],
        opt: &OptimalParams,
    ) -> Result<Vec<ProbeStateGpu>> {
        let up = self.upload_table(designs, steps, table, step_info, opt)?;
        Ok(self.march_uploaded(&up, probes, opt)?.0)
    }

    /// A given candidate table and its step info uploaded as a sweep lays them out (the table
    /// with its hull area after it, and the march info), for [`GpuSweep::march_uploaded`] to
    /// march probes over again and again (`examples/kernel_ab`).
    pub fn upload_table(
        &self,
        designs: &[DesignGpu],
        steps: &[StepGpu],
        table: &[[f32; 2]],
        step_info: &[[f32; 4]],
        opt: &OptimalParams,
    ) -> Result<UploadedTable> {
        let ctx = &self.ctx;
        let n_slots = candidate_slots(opt.ratios, opt.torques);
        let march = crate::kernels::candidate_table_twin::candidate_march_info(
            steps,
            table,
            step_info,
            n_slots as usize,
        );
        let hull_base = u32::try_from(table.len()).map_err(|_| HevxError::Backend {
            backend: "GPU",
            message: format!("a table of {} entries is too large", table.len()),
        })?;
        let mut with_hulls = table.to_vec();
        with_hulls.extend(crate::kernels::candidate_table_twin::candidate_hull_area(
            table,
            step_info,
            n_slots as usize,
        ));
        Ok(UploadedTable {
            designs: storage_buffer(ctx, "designs", designs),
            soc_initial: designs.iter().map(|d| d.bat_soc_initial).collect(),
            table: TexelTable::upload(ctx, "table", wgpu::TextureFormat::Rg32Float, &with_hulls)?,
            march_info: TexelTable::upload(
                ctx,
                "march info",
                wgpu::TextureFormat::Rgba32Float,
                &march,
            )?,
            step_info: step_info.to_vec(),
            n_steps: steps.len(),
            hull_base,
        })
    }

    /// Marches `probes` over an uploaded table from their designs' initial SOC to the end of
    /// the cycle: the final states and the dispatches made.
    pub fn march_uploaded(
        &self,
        up: &UploadedTable,
        probes: &[ProbeGpu],
        opt: &OptimalParams,
    ) -> Result<(Vec<ProbeStateGpu>, usize)> {
        let n_steps = up.n_steps;
        let mut front = vec![0u32; n_steps];
        for p in probes {
            let rows = &up.step_info[p.design as usize * n_steps..][..n_steps];
            for (f, x) in front.iter_mut().zip(rows) {
                *f = (*f).max(x[2] as u32);
            }
        }
        let start: Vec<ProbeStateGpu> = probes
            .iter()
            .map(|p| ProbeStateGpu::start(up.soc_initial[p.design as usize], p.lambda0))
            .collect();
        self.run_probes(
            &up.designs,
            &up.table,
            &up.march_info,
            probes,
            &start,
            &front,
            opt,
            candidate_slots(opt.ratios, opt.torques),
            up.hull_base,
        )
    }

    /// Marches every probe over the whole cycle from `start` and returns the final states. A
    /// dispatch takes each probe as far as its loop budget allows; as many dispatches are
    /// queued as [`march_segments`] says the longest front of each step (`front`) needs (one
    /// more where loops end early, for steps where every admissible candidate is searched),
    /// and more if a probe is still behind. Also returns the dispatches made.
    #[allow(clippy::too_many_arguments)]
    fn run_probes(
        &self,
        designs_buf: &wgpu::Buffer,
        table: &TexelTable,
        march_info: &TexelTable,
        probes: &[ProbeGpu],
        start: &[ProbeStateGpu],
        front: &[u32],
        opt: &OptimalParams,
        n_slots: u32,
        hull_base: u32,
    ) -> Result<(Vec<ProbeStateGpu>, usize)> {
        let ctx = &self.ctx;
        let n_steps = front.len();
        let (min_lanes, _) = self.lanes();
        if pmp_step_loops(n_slots, true, min_lanes) > self.loop_budget() {
            return Err(HevxError::Backend { backend: "GPU", message: format!(
                "{n_slots} candidate slots a step exceed what one GPU probe may loop over in a dispatch (ratios × torques too large)"
            )});
        }
        // A workgroup marches as many probes as it has subgroups (the kernel reads that from
        // `num_subgroups`), but how many that is, the shader compiler decides shader by shader
        // (llvmpipe at 128-bit vectors reports 4-lane subgroups, yet may run this kernel's
        // workgroup as one subgroup of 8, and a tiny kernel as two of 4): so a workgroup is
        // dispatched for every probe, which covers them however the workgroup is split, and
        // the subgroups left without a probe return at once.
        let wg = workgroups_for(ctx, probes.len() as u32, 1)?;
        let probes_buf = storage_buffer(ctx, "probes", probes);
        let states_buf = storage_buffer(ctx, "probe states", start);
        let p = SweepParamsGpu {
            hull_base,
            n_probes: probes.len() as u32,
            row_stride: wg[0],
            ..SweepParamsGpu::for_cycle(n_steps, opt, self.loop_budget())
        };
        let params_buf = uniform_buffer(ctx, "sweep params", &p);
        let set: Vec<Bound> = vec![
            (&params_buf).into(),
            designs_buf.into(),
            table.into(),
            (&probes_buf).into(),
            (&states_buf).into(),
            march_info.into(),
        ];
        // Where loops end early, one dispatch more than the fronts need, for the steps that
        // search every candidate; elsewhere the budget covers those too.
        let mut dispatches = march_segments(front, self.loop_budget(), min_lanes).len()
            + usize::from(self.loops_end_early);
        let mut behind_at: Option<u32> = None;
        let mut dispatched = 0;
        loop {
            dispatched += dispatches;
            self.sweep_kernel
                .dispatch_repeated_bound(ctx, &set, wg, dispatches as u32)?;
            let states: Vec<ProbeStateGpu> = read_buffer(ctx, &states_buf, probes.len())?;
            let behind = states
                .iter()
                .filter(|s| s.stuck_step < 0 && (s.next_step as usize) < n_steps)
                .map(|s| s.next_step)
                .min();
            match behind {
                None => return Ok((states, dispatched)),
                Some(k) if behind_at.is_some_and(|b| k <= b) => {
                    return Err(HevxError::Backend {
                        backend: "GPU",
                        message: format!(
                        "a probe of pmp_sweep made no progress past step {k} (adapter {}, workgroups of {} invocations)",
                        ctx.label(),
                        self.march_workgroup
                    )})
                }
                Some(k) => behind_at = Some(k),
            }
            dispatches = 2;
        }
    }
}

/// A candidate table uploaded for marching ([`GpuSweep::upload_table`]): the designs, the
/// table with its hull area from `hull_base`, the march info, and what the host keeps of it
/// (the designs' initial SOC, the step info, the steps a design).
pub struct UploadedTable {
    designs: wgpu::Buffer,
    soc_initial: Vec<f32>,
    table: TexelTable,
    march_info: TexelTable,
    step_info: Vec<[f32; 4]>,
    n_steps: usize,
    hull_base: u32,
}

/// Candidates a march searches at a step with this step info, as most steps do: the front's
/// hull where there is one, else its staircase, else every admissible candidate.
fn front_or_all(info: &[f32; 4]) -> f32 {
    match crate::kernels::abi::step_info_front(info) {
        (_, _, h) if h > 0 => h as f32,
        (s, _, _) if s > 0 => s as f32,
        _ => info[1],
    }
}

/// Entries one design's candidate table takes on a cycle of `n_steps`: its steps' regions and
/// its rows of the hull area.
fn design_table_entries(n_steps: usize, n_slots: u32) -> u64 {
    n_steps as u64 * u64::from(step_entries(n_slots) + HULL_SLOT)
}

/// Probes a round fills with speculation: on a software adapter a workgroup a core (its
/// threads; lanes beyond are not free there), on a real GPU a thousand.
fn speculation_lanes(ctx: &GpuContext, march_workgroup: u32) -> usize {
    if ctx.info.device_type == wgpu::DeviceType::Cpu {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        cores * march_workgroup as usize
    } else {
        1024
    }
}

/// The records of the designs `to_settle` (indices into `designs`) on `c` from the CPU
/// reference, which shoots them again and settles them by DP as the GPU record asked.
fn settle_on_cpu(
    designs: &[Design],
    c: &Cycle,
    opt: &OptimalParams,
    to_settle: &[usize],
) -> Result<Vec<EvalRecord>> {
    to_settle
        .par_iter()
        .map(|&i| {
            let mut r = evaluate_designs(
                std::slice::from_ref(&designs[i]),
                std::slice::from_ref(c),
                GPU_CONTROLLER,
                opt,
            )?
            .pop()
            .expect("one record");
            r.design_id = i;
            Ok(r)
        })
        .collect()
}
