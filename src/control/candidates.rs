//! The candidate controls of one step, shared by `pmp`, `ecms` and `dp` (`docs/model.md` §7):
//! engine off at every CVT ratio of the grid, and engine on at every ratio × every engine torque
//! of the grid over [0, T_max(ω)] plus the engine-alone torque (the request itself, so that the
//! candidate with the ISA idle — and free of its losses — is always among them). The ISA takes
//! the rest of the request within its envelope; friction brakes only what regeneration cannot.
//!
//! Everything about a candidate except its battery current is independent of the SOC, so a
//! cycle's candidates are tabulated once per design and reused by every co-state probe and
//! every SOC of the DP grid. Only feasible candidates are kept, and of those only the ones that
//! leave the least torque unmet (meeting the request comes first, seed Table 5.1).

use crate::cycle::{Cycle, Step};
use crate::model::battery::battery_current;
use crate::model::cvt::cvt_ratio_grid;
use crate::model::engine::engine_max_torque;
use crate::model::vehicle::{
    vehicle_crank_request, vehicle_demand, vehicle_step_within, Decision, Demand, Vehicle,
};

/// One admissible control of one step, with what it costs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub decision: Decision,
    /// Fuel mass flow, kg/s.
    pub fuel_rate: f64,
    /// Battery terminal power (> 0 discharging), W.
    pub power_battery: f64,
}

/// The admissible candidates of one step.
#[derive(Debug, Clone, Default)]
pub struct StepCandidates {
    pub dt_s: f64,
    /// Wheel torque no candidate can deliver, N·m (0 for a design that follows the cycle).
    pub unmet_nm: f64,
    pub candidates: Vec<Candidate>,
}

/// The candidates of every step of a cycle for one vehicle.
#[derive(Debug, Clone)]
pub struct CycleCandidates {
    pub steps: Vec<StepCandidates>,
    /// Total number of candidates, for evaluation counts.
    pub total: usize,
}

/// The decision a key-off step forces (engine off, nothing drawn).
pub fn key_off_decision(v: &Vehicle) -> Decision {
    Decision {
        ratio: v.cvt.ratio_max,
        engine_on: false,
        engine_torque: 0.0,
        isa_charge: false,
        isa_discharge: false,
    }
}

/// Tabulates the admissible candidates of one step into `out`.
///
/// Candidates are judged with the SOC-independent pack rating as the battery limit, at SOC 1
/// (the highest voltage); the voltage limit U_o² ≥ 4·R_i·P_b at the actual SOC is checked where
/// they are used (a NaN current).
pub fn step_candidates(v: &Vehicle, s: &Step, ratios: u32, torques: u32, out: &mut StepCandidates) {
    let d = vehicle_demand(v, s);
    out.dt_s = s.dt_s;
    out.candidates.clear();
    let limits = (-v.battery.power_max_w, v.battery.power_max_w);
    let push_all = |out: &mut StepCandidates, all: &mut Vec<(Decision, f64, f64, f64)>| {
        let best_unmet = all.iter().map(|c| c.3).fold(f64::INFINITY, f64::min);
        out.unmet_nm = if best_unmet.is_finite() {
            best_unmet
        } else {
            d.torque_wheel.max(0.0)
        };
        for (dec, fuel, pb, unmet) in all.drain(..) {
            if unmet <= best_unmet + 1e-6 {
                out.candidates.push(Candidate {
                    decision: dec,
                    fuel_rate: fuel,
                    power_battery: pb,
                });
            }
        }
    };
    let mut all: Vec<(Decision, f64, f64, f64)> = Vec::new();
    let consider = |dec: Decision, all: &mut Vec<(Decision, f64, f64, f64)>| {
        let o = vehicle_step_within(v, &d, 1.0, &dec, limits);
        if o.feasible {
            all.push((dec, o.fuel_rate, o.power_battery, o.torque_unmet));
        }
    };
    if s.key_off {
        consider(key_off_decision(v), &mut all);
        push_all(out, &mut all);
        return;
    }
    let hybrid = v.isa.present();
    let n_r = if d.standstill() { 1 } else { ratios.max(1) };
    for i in 0..n_r {
        let r = cvt_ratio_grid(v.cvt.ratio_min, v.cvt.ratio_max, n_r, i);
        if hybrid {
            consider(engine_off(r), &mut all);
        }
    }
    for i in 0..n_r {
        let r = cvt_ratio_grid(v.cvt.ratio_min, v.cvt.ratio_max, n_r, i);
        engine_on_candidates(v, &d, r, torques, &mut |dec| consider(dec, &mut all));
    }
    push_all(out, &mut all);
}

fn engine_off(ratio: f64) -> Decision {
    Decision {
        ratio,
        engine_on: false,
        engine_torque: 0.0,
        isa_charge: true,
        isa_discharge: true,
    }
}

/// The engine-on candidates at one CVT ratio: `torques` values over [0, T_max(ω)] and the
/// engine-alone torque. At standstill only idling.
fn engine_on_candidates(
    v: &Vehicle,
    d: &Demand,
    ratio: f64,
    torques: u32,
    f: &mut impl FnMut(Decision),
) {
    let on = |t: f64| Decision {
        ratio,
        engine_on: true,
        engine_torque: t,
        isa_charge: true,
        isa_discharge: true,
    };
    if d.standstill() {
        f(on(0.0));
        return;
    }
    let cr = vehicle_crank_request(v, d, ratio, true);
    let w = cr.omega_crank;
    if w > v.engine.omega_max * (1.0 + 1e-9) {
        return;
    }
    let tmax = engine_max_torque(&v.engine, w);
    if tmax.is_nan() || tmax <= 0.0 {
        // No full-load torque at this speed (a curve that is not positive there): idling only.
        f(on(0.0));
        return;
    }
    let n = torques.max(2);
    for j in 0..n {
        f(on(tmax * f64::from(j) / f64::from(n - 1)));
    }
    let alone = cr.torque_crank.max(0.0).min(tmax);
    if alone > 0.0 && alone < tmax {
        f(on(alone));
    }
}

/// Tabulates every step of `cycle`.
pub fn cycle_candidates(v: &Vehicle, cycle: &Cycle, ratios: u32, torques: u32) -> CycleCandidates {
    let steps: Vec<StepCandidates> = cycle
        .steps()
        .iter()
        .map(|s| {
            let mut out = StepCandidates::default();
            step_candidates(v, s, ratios, torques, &mut out);
            out
        })
        .collect();
    let total = steps.iter().map(|s| s.candidates.len()).sum();
    CycleCandidates { steps, total }
}

/// Battery current of a candidate at `soc`, A (NaN beyond the voltage limit).
pub fn candidate_current(v: &Vehicle, c: &Candidate, soc: f64) -> f64 {
    battery_current(&v.battery, soc, c.power_battery)
}

/// Time the design cannot follow the cycle, s, and the first such step.
pub fn unmet_time(table: &CycleCandidates, range: std::ops::Range<usize>) -> (f64, Option<usize>) {
    let mut t = 0.0;
    let mut first = None;
    for k in range {
        let s = &table.steps[k];
        if s.unmet_nm > super::verdict::UNMET_TOL_NM {
            t += s.dt_s;
            first.get_or_insert(k);
        }
    }
    (t, first)
}
