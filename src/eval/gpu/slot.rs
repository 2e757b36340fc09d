//! A design's place in the GPU sweep's device pool: its two shootings, its table's step info,
//! the probes it has marched, and its record once both shootings are over.

use super::pool::CyclePlan;
use super::stats::SweepStats;
use super::GPU_CONTROLLER;
use crate::control::pmp::{
    costate_model_name, dp_should_settle, pick_shot, pmp_lambda_guess, BatteryModel, March,
};
use crate::control::shooting::{Probe, Shooter};
use crate::control::verdict::{cannot_follow_reason, reason_before, UNMET_TOL_NM};
use crate::control::OptimalParams;
use crate::cycle::{Cycle, Step};
use crate::eval::cpu::{converged_verdict, EvalRecord};
use crate::eval::sim::{l_per_100km, mpg};
use crate::kernels::abi::{costate_code, DesignGpu, ProbeGpu, ProbeStateGpu};
use crate::model::Vehicle;

/// What one cycle's rounds carry from one to the next: the pool's slots, the records so far,
/// the designs DP must settle, the next design to take a slot, and where the time went.
pub(super) struct CycleRun {
    pub(super) slots: Vec<Option<PoolSlot>>,
    pub(super) out: Vec<Option<EvalRecord>>,
    pub(super) to_settle: Vec<usize>,
    pub(super) next: usize,
    pub(super) stats: SweepStats,
}

impl CycleRun {
    /// Every design takes what has been marched for it; those whose shootings are over leave
    /// the pool with their record (and, where DP must settle them, a note of it).
    pub(super) fn collect_finished(&mut self, c: &Cycle, plan: &CyclePlan) {
        for slot in self.slots.iter_mut() {
            let done = slot.as_mut().is_some_and(PoolSlot::advance);
            if done {
                let s = slot.take().expect("checked");
                let (record, settle) = s.record(c, &plan.steps, plan.distance_m);
                if settle {
                    self.to_settle.push(s.design);
                }
                self.out[s.design] = Some(record);
            }
        }
    }
}

/// One design in the device pool: its two shootings (the SOC-dependent co-state, then the
/// constant one), its table's step info, and every probe it has marched (the chosen one's
/// state gives the record, with no march again).
pub(super) struct PoolSlot {
    pub(super) design: usize,
    vehicle: Vehicle,
    pub(super) gpu: DesignGpu,
    pub(super) shooters: [(BatteryModel, Shooter); 2],
    pub(super) info: Vec<[f32; 4]>,
    /// Candidate evaluations of one march (the fronts' lengths).
    pub(super) evals_per_march: u64,
    pub(super) marched: Vec<(ProbeGpu, ProbeStateGpu)>,
    /// The charge-sustaining tolerance the record's verdict is held to.
    tol: f64,
}

impl PoolSlot {
    pub(super) fn new(
        design: usize,
        vehicle: Vehicle,
        gpu: DesignGpu,
        opt: &OptimalParams,
    ) -> PoolSlot {
        let soc0 = vehicle.battery.soc_initial;
        let shooter = Shooter::with_params(pmp_lambda_guess(&vehicle, soc0), soc0, opt);
        PoolSlot {
            design,
            vehicle,
            gpu,
            shooters: [
                (BatteryModel::Variable, shooter.clone()),
                (BatteryModel::Constant, shooter),
            ],
            info: Vec::new(),
            evals_per_march: 0,
            marched: Vec::new(),
            tol: opt.soc_tolerance,
        }
    }

    /// The march of probe `g`, if one was made (the kernel sees only the f32 probe, so an
    /// equal f32 probe marches alike).
    pub(super) fn lookup(&self, g: &ProbeGpu) -> Option<ProbeStateGpu> {
        marched_state(&self.marched, g)
    }

    /// Feeds both shootings every probe they ask for that has been marched; true when both
    /// are over.
    pub(super) fn advance(&mut self) -> bool {
        let mut over = true;
        let evals = self.evals_per_march;
        for (m, sh) in self.shooters.iter_mut() {
            while let Some(p) = sh.next_probe() {
                let g = probe_gpu(0, &p, *m);
                let Some(r) = marched_state(&self.marched, &g) else {
                    over = false;
                    break;
                };
                sh.feed(march_of(&r, evals));
            }
        }
        over
    }

    /// The record of a design whose shootings are over: the better of the two; and whether DP
    /// should settle the design instead (`dp_should_settle`; the CPU reference does that).
    fn record(&self, c: &Cycle, steps: &[Step], distance_m: f64) -> (EvalRecord, bool) {
        let shot_of = |i: usize| {
            self.shooters[i]
                .1
                .shot()
                .expect("shooting finished")
                .clone()
        };
        let (var, con) = (shot_of(0), shot_of(1));
        let soc0 = self.vehicle.battery.soc_initial;
        let settle = dp_should_settle(&var, &con, &self.vehicle, soc0, self.tol);
        let (model, shot) = pick_shot(var, con, soc0);
        let shot = &shot;
        let chosen = probe_gpu(
            0,
            &Probe {
                lambda0: shot.lambda0,
                tie: shot.tie,
            },
            model,
        );
        let r = self.lookup(&chosen).expect("the chosen probe was marched");
        let v = &self.vehicle;
        let info = &self.info;
        let unmet_s: f64 = info
            .iter()
            .zip(steps)
            .filter(|(x, _)| f64::from(x[0]) > UNMET_TOL_NM)
            .map(|(_, s)| s.dt_s)
            .sum();
        let fuel_kg = f64::from(r.fuel_kg);
        let fuel_l = fuel_kg / v.engine.fuel_density_kg_per_l;
        let fuel_j = fuel_kg * v.engine.lhv_j_per_kg;
        let (converged, off) = converged_verdict(
            Some(shot.converged),
            v.battery.soc_initial,
            f64::from(r.soc),
            self.tol,
        );
        let mut reason = shot.reason.clone().or(off);
        if unmet_s > 0.0 {
            let first = info
                .iter()
                .position(|x| f64::from(x[0]) > UNMET_TOL_NM)
                .map(|k| c.time_s[k + 1]);
            let follow = cannot_follow_reason(unmet_s, first);
            reason = Some(reason_before(follow, reason));
        }
        if reason.is_none() && r.stuck_step >= 0 {
            reason = Some(format!(
                "no admissible control at step {} (battery voltage limit)",
                r.stuck_step
            ));
        }
        let record = EvalRecord {
            design_id: self.design,
            design: v.name.clone(),
            cycle: c.name.clone(),
            controller: GPU_CONTROLLER,
            mass_kg: v.mass.total_kg,
            fuel_kg,
            mpg: mpg(fuel_l, distance_m),
            l_per_100km: l_per_100km(fuel_l, distance_m),
            soc_initial: v.battery.soc_initial,
            soc_final: f64::from(r.soc),
            delta_e_over_fuel: if fuel_j > 0.0 {
                f64::from(r.battery_j) / fuel_j
            } else {
                0.0
            },
            lambda0: Some(shot.lambda0),
            shooting_iterations: Some(shot.iterations),
            converged,
            unmet_demand_s: unmet_s,
            feasible: reason.is_none(),
            infeasible_reason: reason,
            candidate_evaluations: shot.evaluations,
            costate_model: Some(costate_model_name(model).to_string()),
        };
        (record, settle && unmet_s == 0.0)
    }
}

/// The state `marched` holds for a probe marching alike with `g`, if any.
fn marched_state(marched: &[(ProbeGpu, ProbeStateGpu)], g: &ProbeGpu) -> Option<ProbeStateGpu> {
    marched
        .iter()
        .find(|(p, _)| same_probe(p, g))
        .map(|(_, r)| *r)
}

/// Whether two probes march alike on their designs (everything but the design index).
pub(super) fn same_probe(a: &ProbeGpu, b: &ProbeGpu) -> bool {
    a.lambda0 == b.lambda0
        && a.tie_soc == b.tie_soc
        && a.tie_band_kg_s == b.tie_band_kg_s
        && a.costate == b.costate
}

/// The f32 probe of shooting probe `p` of co-state model `m` for the design in pool slot
/// `design`.
pub(super) fn probe_gpu(design: usize, p: &Probe, m: BatteryModel) -> ProbeGpu {
    ProbeGpu {
        design: design as u32,
        lambda0: p.lambda0 as f32,
        tie_soc: p.tie.soc as f32,
        tie_band_kg_s: p.tie.band_kg_s as f32,
        costate: costate_code(m),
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
