//! CPU twin of `shaders/candidate_table.wgsl`: the candidate slots of every (design, step) of a
//! batch, written as the kernel writes them — (fuel rate kg/s, battery power W) per slot, fuel
//! −1 where the slot is not admissible, and the least unmet wheel torque per step. It evaluates
//! the slots with the f64 reference model (`vehicle_step_within`), so it is also the yardstick
//! the kernel's f32 port of the model is compared against.

use crate::cycle::Step;
use crate::model::cvt::cvt_ratio_grid;
use crate::model::engine::engine_max_torque;
use crate::model::vehicle::{
    vehicle_crank_request, vehicle_demand, vehicle_step_within, Decision, Demand, Vehicle,
};

/// The decision of slot `slot`, or None when the slot is not used in this step (the same rule
/// as `slot_decision` in the kernel and as `control::candidates::step_candidates`).
pub fn slot_decision(
    v: &Vehicle,
    d: &Demand,
    key_off: bool,
    slot: u32,
    n_ratios: u32,
    n_torques: u32,
) -> Option<Decision> {
    let off = crate::control::candidates::key_off_decision(v);
    if key_off {
        return (slot == 0).then_some(off);
    }
    let standstill = d.standstill();
    let n_r = if standstill { 1 } else { n_ratios };
    let on = |ratio: f64, t: f64| Decision {
        ratio,
        engine_on: true,
        engine_torque: t,
        isa_charge: true,
        isa_discharge: true,
    };
    if slot < n_ratios {
        let r = cvt_ratio_grid(v.cvt.ratio_min, v.cvt.ratio_max, n_r, slot);
        let dec = Decision {
            ratio: r,
            engine_on: false,
            engine_torque: 0.0,
            isa_charge: true,
            isa_discharge: true,
        };
        return (slot < n_r && v.isa.present()).then_some(dec);
    }
    let q = slot - n_ratios;
    let (i, j) = (q / (n_torques + 1), q % (n_torques + 1));
    if i >= n_r {
        return None;
    }
    let r = cvt_ratio_grid(v.cvt.ratio_min, v.cvt.ratio_max, n_r, i);
    if standstill {
        return (j == 0).then_some(on(r, 0.0));
    }
    let cr = vehicle_crank_request(v, d, r, true);
    let w = cr.omega_crank;
    if w > v.engine.omega_max * (1.0 + 1e-9) {
        return None;
    }
    let tmax = engine_max_torque(&v.engine, w);
    if j < n_torques {
        return Some(on(r, tmax * f64::from(j) / f64::from(n_torques.max(2) - 1)));
    }
    let alone = cr.torque_crank.clamp(0.0, tmax);
    (alone > 0.0 && alone < tmax).then_some(on(r, alone))
}

/// The slots of one step into `out` (length n_slots); returns the least unmet torque, N·m.
pub fn candidate_table_step(
    v: &Vehicle,
    s: &Step,
    n_ratios: u32,
    n_torques: u32,
    out: &mut [[f32; 2]],
) -> f32 {
    let d = vehicle_demand(v, s);
    let pmax = v.battery.power_max_w;
    let eval = |slot: u32| {
        slot_decision(v, &d, s.key_off, slot, n_ratios, n_torques).and_then(|dec| {
            let o = vehicle_step_within(v, &d, 1.0, &dec, (-pmax, pmax));
            o.feasible.then_some(o)
        })
    };
    let mut best_unmet = f64::INFINITY;
    let mut costs = Vec::with_capacity(out.len());
    for slot in 0..out.len() as u32 {
        let o = eval(slot);
        if let Some(o) = &o {
            best_unmet = best_unmet.min(o.torque_unmet);
        }
        costs.push(o);
    }
    for (cell, o) in out.iter_mut().zip(&costs) {
        *cell = match o {
            Some(o) if o.torque_unmet <= best_unmet.max(0.0) + 1e-6 => {
                [o.fuel_rate as f32, o.power_battery as f32]
            }
            _ => [-1.0, 0.0],
        };
    }
    if best_unmet.is_finite() {
        best_unmet as f32
    } else {
        d.torque_wheel.max(0.0) as f32
    }
}

/// The whole table of one design on a cycle's steps: (table, unmet per step).
pub fn candidate_table(
    v: &Vehicle,
    steps: &[Step],
    n_ratios: u32,
    n_torques: u32,
) -> (Vec<[f32; 2]>, Vec<f32>) {
    let n_slots = crate::layout::candidate_slots(n_ratios, n_torques) as usize;
    let mut table = vec![[-1.0f32, 0.0]; steps.len() * n_slots];
    let unmet = steps
        .iter()
        .zip(table.chunks_mut(n_slots))
        .map(|(s, row)| candidate_table_step(v, s, n_ratios, n_torques, row))
        .collect();
    (table, unmet)
}
