//! One design on one cycle under one causal controller: the quasi-static forward march over the
//! cycle's steps, the per-step trace and the cycle summary (`docs/model.md` §2–8).

use serde::Serialize;

use crate::control::candidates::key_off_decision;
use crate::control::verdict::{soc_corrected_fuel_kg, CHARGE_SUSTAINING_TOL, UNMET_TOL_NM};
use crate::control::{Choice, Controller, ControllerKind, ControllerReport};
use crate::cycle::{Cycle, Step};
use crate::model::battery::{battery_ocv, battery_resistance};
use crate::model::torque_converter::TcState;
use crate::model::vehicle::{vehicle_demand, vehicle_step, Demand, Outcome, Vehicle};
use crate::units::{radps_to_rpm, J_PER_KWH, L_PER_GAL, MPS_PER_KMH, M_PER_MI};

/// Fuel economy of `fuel_l` litres over `distance_m`, miles per US gallon (None without fuel).
pub fn mpg(fuel_l: f64, distance_m: f64) -> Option<f64> {
    (fuel_l > 0.0).then(|| (distance_m / M_PER_MI) / (fuel_l / L_PER_GAL))
}

/// Fuel consumption of `fuel_l` litres over `distance_m`, L/100 km (0 over no distance).
pub fn l_per_100km(fuel_l: f64, distance_m: f64) -> f64 {
    if distance_m > 0.0 {
        fuel_l / (distance_m / 1e5)
    } else {
        0.0
    }
}

/// Battery energy below which a run that burnt no fuel counts as charge-balanced, J (1 mJ).
const BALANCED_J: f64 = 1e-3;

/// Why step `s` (ending at `t_end`, leaving the battery at `soc`) left the range in which the
/// model holds, or None: the crankshaft beyond redline (the engine and the ISA share it), an
/// engine operating point without a fuel rate (eq 4.9 has no non-negative solution), or the
/// SOC outside [0, 1].
fn step_violation(v: &Vehicle, t_end: f64, s: &Step, o: &Outcome, soc: f64) -> Option<String> {
    let e = &v.engine;
    let rpm = radps_to_rpm(o.omega_crank);
    let at = || {
        format!(
            "at t = {t_end} s ({:.1} km/h, {:.2} m/s²)",
            s.v_mean_mps / MPS_PER_KMH,
            s.accel_mps2
        )
    };
    if o.omega_crank > e.omega_max * (1.0 + 1e-9) {
        let lowest = v.cvt.ratio_min;
        return Some(format!(
            "overspeed {}: the crankshaft (engine and ISA) would turn at {rpm:.0} rev/min \
             (CVT ratio {:.3}, lowest {lowest}), above the redline {:.0} rev/min",
            at(),
            o.ratio,
            radps_to_rpm(e.omega_max)
        ));
    }
    if !(o.fuel_rate >= 0.0 && o.fuel_rate.is_finite()) {
        return Some(format!(
            "no fuel rate {}: the engine at {rpm:.0} rev/min and {:.1} N·m is beyond what its \
             Willans line can convert (eq 4.9 has no solution)",
            at(),
            o.torque_engine
        ));
    }
    if !(0.0..=1.0).contains(&soc) {
        return Some(format!(
            "the state of charge left [0, 1] {}: {soc:.4} (the battery was driven past empty \
             or full)",
            at()
        ));
    }
    None
}

/// One row of the trace: the end time of a step and everything the step did.
#[derive(Debug, Clone, Serialize)]
pub struct TraceRow {
    pub time_s: f64,
    pub speed_mps: f64,
    pub accel_mps2: f64,
    pub grade: f64,
    pub wheel_torque_nm: f64,
    pub mode: &'static str,
    pub cvt_ratio: f64,
    pub tc_state: TcState,
    pub crank_speed_radps: f64,
    pub crank_torque_request_nm: f64,
    pub engine_on: bool,
    pub engine_speed_radps: f64,
    pub engine_torque_nm: f64,
    pub fuel_rate_kg_s: f64,
    pub isa_torque_nm: f64,
    pub isa_power_w: f64,
    pub battery_power_w: f64,
    pub battery_current_a: f64,
    /// SOC at the end of the step.
    pub soc: f64,
    pub brake_torque_nm: f64,
    pub unmet_torque_nm: f64,
    pub feasible: bool,
    /// Co-state λ used in the step, kg (optimal controllers; NaN otherwise).
    pub lambda_kg: f64,
    /// Hamiltonian of the applied control, kg/s (optimal controllers; NaN otherwise).
    pub hamiltonian_kg_s: f64,
}

/// Energy flows summed over a cycle, J. Signs: work delivered is positive.
#[derive(Debug, Clone, Default, Serialize)]
pub struct EnergyTotals {
    pub fuel_j: f64,
    pub engine_work_j: f64,
    pub isa_work_j: f64,
    pub isa_electrical_j: f64,
    /// ∫P_b dt (> 0 discharged).
    pub battery_terminal_j: f64,
    /// ∫U_o·I dt, the change of stored chemical energy (> 0 discharged).
    pub battery_internal_j: f64,
    /// ∫I²·R_i dt.
    pub battery_loss_j: f64,
    pub tc_loss_j: f64,
    pub cvt_loss_j: f64,
    pub final_drive_loss_j: f64,
    /// Energy taken by the friction brakes (≥ 0).
    pub friction_brake_j: f64,
    /// ∫max(F_tr·v̄, 0) dt.
    pub tractive_positive_j: f64,
    /// ∫min(F_tr·v̄, 0) dt.
    pub tractive_negative_j: f64,
    /// Wheel energy asked for but not delivered (≥ 0).
    pub unmet_j: f64,
}

impl EnergyTotals {
    /// Adds one step of `dt` seconds at `soc` with demand `d` and outcome `o`.
    fn add_step(&mut self, v: &Vehicle, soc: f64, d: &Demand, o: &Outcome, dt: f64) {
        let b = &v.battery;
        let p_trac = d.torque_wheel * d.omega_wheel;
        self.fuel_j += o.fuel_rate * v.engine.lhv_j_per_kg * dt;
        self.engine_work_j += o.torque_engine * o.omega_engine * dt;
        self.isa_work_j += o.torque_isa * o.omega_crank * dt;
        self.isa_electrical_j += o.power_isa_el * dt;
        self.battery_terminal_j += o.power_battery * dt;
        if o.current_battery.is_finite() {
            self.battery_internal_j += battery_ocv(b, soc) * o.current_battery * dt;
            self.battery_loss_j += battery_resistance(b, soc) * o.current_battery.powi(2) * dt;
        }
        self.tc_loss_j += o.power_loss_tc * dt;
        self.cvt_loss_j += o.power_loss_cvt * dt;
        self.final_drive_loss_j += o.power_loss_fd * dt;
        self.friction_brake_j -= o.torque_brake * d.omega_wheel * dt;
        self.unmet_j += o.torque_unmet * d.omega_wheel * dt;
        if p_trac > 0.0 {
            self.tractive_positive_j += p_trac * dt;
        } else {
            self.tractive_negative_j += p_trac * dt;
        }
    }
}

/// The summary of one run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub design: String,
    pub cycle: String,
    pub controller: ControllerKind,
    pub mass_kg: f64,
    pub duration_s: f64,
    pub distance_km: f64,
    /// Fuel burnt, kg; NaN (null in JSON) when the run left the model's physics (`physical`).
    pub fuel_kg: f64,
    pub fuel_l: f64,
    /// Miles per US gallon; null when no fuel was burnt or the run left the model's physics.
    pub mpg: Option<f64>,
    pub l_per_100km: f64,
    pub soc_initial: f64,
    /// SOC at the end, in [0, 1]; NaN (null) when the run left the model's physics.
    pub soc_final: f64,
    /// ΔE = ∫P_b dt at the battery terminals, J (> 0: the battery ended emptier).
    pub battery_delta_e_j: f64,
    /// ΔE / (fuel mass · H_v); 0 when neither fuel nor battery energy was used, NaN (null)
    /// when the battery alone moved the vehicle (no fuel) or the run left the model's physics.
    pub delta_e_over_fuel: f64,
    /// |ΔE/E_fuel| ≤ 1 % (SAE J1711); false whenever that ratio does not exist.
    pub charge_sustaining: bool,
    /// False when a step left the range in which the model holds: the crankshaft (engine and
    /// ISA) beyond redline, an engine operating point without a fuel rate, or the SOC outside
    /// [0, 1]. The figures that would then be meaningless (fuel, mpg, final SOC) are NaN/null
    /// and `infeasible_reason` names the first such step.
    pub physical: bool,
    /// Change of the energy stored in the battery, ∫U_o·I dt, J (> 0: the battery ended emptier;
    /// same sign as −ΔSOC). Differs from ΔE by the battery's I²R losses.
    pub battery_stored_delta_e_j: f64,
    /// Fuel plus ΔE_stored/(η·H_v) with η = 0.27 (seed eq 3.2), kg. The stored change is used
    /// rather than the terminal ΔE so that the correction has the sign of the SOC change (the
    /// terminal energy also counts the round-trip losses already paid for in the fuel).
    pub fuel_soc_corrected_kg: f64,
    pub mpg_soc_corrected: Option<f64>,
    pub tractive_energy_pos_kwh: f64,
    pub friction_brake_energy_kwh: f64,
    /// Time during which the drivetrain could not deliver the wheel torque, s.
    pub unmet_demand_s: f64,
    /// Steps whose decision broke a hard limit (none for a design that can follow the cycle).
    pub infeasible_steps: usize,
    pub engine_on_s: f64,
    pub engine_starts: u32,
    /// What an optimal controller found (λ(0), shooting iterations, convergence, the reason a
    /// design is infeasible, the DP grid); empty for the heuristics.
    #[serde(flatten)]
    pub control: ControllerReport,
    pub energy: EnergyTotals,
}

/// A run's summary and, when asked for, its trace.
#[derive(Debug, Clone)]
pub struct SimResult {
    pub summary: Summary,
    pub trace: Vec<TraceRow>,
}

/// Simulates `vehicle` on `cycle` under `controller`, starting at the design's initial SOC.
pub fn simulate(
    vehicle: &Vehicle,
    cycle: &Cycle,
    controller: &mut dyn Controller,
    keep_trace: bool,
) -> SimResult {
    controller.reset(vehicle, cycle);
    let b = &vehicle.battery;
    let mut soc = b.soc_initial;
    let mut e = EnergyTotals::default();
    let mut trace = Vec::new();
    let mut unmet_s = 0.0;
    let mut infeasible = 0;
    let mut engine_on_s = 0.0;
    let mut starts = 0;
    let mut engine_was_on = false;
    let mut distance_m = 0.0;
    let steps = cycle.steps();
    if keep_trace {
        trace.reserve(steps.len());
    }
    let mut t = cycle.time_s.first().copied().unwrap_or(0.0);
    let mut violation: Option<String> = None;
    for (k, s) in steps.iter().enumerate() {
        let d = vehicle_demand(vehicle, s);
        let choice = if s.key_off {
            Choice::plain(key_off_decision(vehicle), "key-off")
        } else {
            controller.decide(vehicle, k, &d, soc)
        };
        let o = vehicle_step(vehicle, &d, soc, &choice.decision);
        let dt = s.dt_s;
        t += dt;
        distance_m += s.v_mean_mps * dt;

        e.add_step(vehicle, soc, &d, &o, dt);
        if o.torque_unmet > UNMET_TOL_NM {
            unmet_s += dt;
        }
        if !o.feasible {
            infeasible += 1;
        }
        if o.engine_on {
            engine_on_s += dt;
            if !engine_was_on {
                starts += 1;
            }
        }
        engine_was_on = o.engine_on;
        if o.soc_rate.is_finite() {
            soc += o.soc_rate * dt;
        }
        let left_model = step_violation(vehicle, t, s, &o, soc);
        let step_ok = o.feasible && left_model.is_none();
        if o.feasible && !step_ok {
            infeasible += 1;
        }
        if violation.is_none() {
            violation = left_model;
        }
        if keep_trace {
            trace.push(trace_row(t, s, &d, &choice, &o, soc, step_ok));
        }
    }
    let physical = violation.is_none();
    // Figures of a run that left the model's physics are not reported as numbers.
    let reported = |x: f64| if physical { x } else { f64::NAN };
    let fuel_kg = reported(e.fuel_j / vehicle.engine.lhv_j_per_kg);
    let fuel_l = fuel_kg / vehicle.engine.fuel_density_kg_per_l;
    let delta_e = e.battery_terminal_j;
    let delta_e_over_fuel = reported(if e.fuel_j > 0.0 {
        delta_e / e.fuel_j
    } else if delta_e.abs() <= BALANCED_J {
        0.0
    } else {
        f64::NAN
    });
    let stored = e.battery_internal_j;
    let corrected_kg = soc_corrected_fuel_kg(fuel_kg, stored, vehicle.engine.lhv_j_per_kg);
    let mut control = controller.report();
    if let Some(v) = violation {
        control.infeasible_reason = Some(match control.infeasible_reason.take() {
            Some(r) => format!("{v}; {r}"),
            None => v,
        });
    }
    let summary = Summary {
        design: vehicle.name.clone(),
        cycle: cycle.name.clone(),
        controller: controller.kind(),
        mass_kg: vehicle.mass.total_kg,
        duration_s: cycle.duration_s(),
        distance_km: distance_m / 1e3,
        fuel_kg,
        fuel_l,
        mpg: mpg(fuel_l, distance_m),
        l_per_100km: l_per_100km(fuel_l, distance_m),
        soc_initial: b.soc_initial,
        soc_final: reported(soc),
        battery_delta_e_j: delta_e,
        delta_e_over_fuel,
        charge_sustaining: delta_e_over_fuel.abs() <= CHARGE_SUSTAINING_TOL,
        physical,
        battery_stored_delta_e_j: stored,
        fuel_soc_corrected_kg: corrected_kg,
        mpg_soc_corrected: mpg(
            corrected_kg / vehicle.engine.fuel_density_kg_per_l,
            distance_m,
        ),
        tractive_energy_pos_kwh: e.tractive_positive_j / J_PER_KWH,
        friction_brake_energy_kwh: e.friction_brake_j / J_PER_KWH,
        unmet_demand_s: unmet_s,
        infeasible_steps: infeasible,
        engine_on_s,
        engine_starts: starts,
        control,
        energy: e,
    };
    SimResult { summary, trace }
}

/// The trace row of step `s` ending at `t`, with the demand `d`, the controller's `choice`, the
/// step's outcome `o`, the SOC after it and whether it broke a hard limit.
fn trace_row(
    t: f64,
    s: &Step,
    d: &Demand,
    choice: &Choice,
    o: &Outcome,
    soc: f64,
    step_ok: bool,
) -> TraceRow {
    TraceRow {
        time_s: t,
        speed_mps: s.v_mean_mps,
        accel_mps2: s.accel_mps2,
        grade: s.grade,
        wheel_torque_nm: d.torque_wheel,
        mode: choice.mode,
        cvt_ratio: o.ratio,
        tc_state: o.tc_state,
        crank_speed_radps: o.omega_crank,
        crank_torque_request_nm: o.torque_crank_request,
        engine_on: o.engine_on,
        engine_speed_radps: o.omega_engine,
        engine_torque_nm: o.torque_engine,
        fuel_rate_kg_s: o.fuel_rate,
        isa_torque_nm: o.torque_isa,
        isa_power_w: o.power_isa_el,
        battery_power_w: o.power_battery,
        battery_current_a: o.current_battery,
        soc,
        brake_torque_nm: o.torque_brake,
        unmet_torque_nm: o.torque_unmet,
        feasible: step_ok,
        lambda_kg: choice.costate,
        hamiltonian_kg_s: choice.hamiltonian,
    }
}
