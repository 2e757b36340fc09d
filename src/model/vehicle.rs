//! The vehicle assembled from its components' parameters, and one quasi-static step of its drivetrain
//! (`docs/model.md` §2–7): from the cycle's demand at the wheels back to the crankshaft for a chosen
//! CVT ratio, then forward from a chosen engine torque through the ISA, battery, torque
//! converter, CVT and final drive to the wheels, with friction brakes for what is left.
//!
//! Every controller — the rules here, the optimal ones, and the GPU kernels' CPU twins — judges
//! its candidates with [`vehicle_step`], so they all see the same physics.

use serde::Serialize;

use super::battery::{
    battery_current, battery_power_limits, battery_soc_rate, Battery, BatteryParams,
};
use super::cvt::{cvt_primary_speed, cvt_primary_torque, cvt_secondary_torque, Cvt};
use super::driveline::DrivelineParams;
use super::engine::{engine_fuel_rate, engine_max_torque, engine_min_torque, Engine, EngineParams};
use super::final_drive::{
    final_drive_input_speed, final_drive_input_torque, final_drive_output_torque, FinalDrive,
};
use super::isa::{isa_electrical_power, isa_step_torque, Isa, IsaParams};
use super::mass::{mass_breakdown, MassBreakdown};
use super::road::{road_tractive_force, road_wheel_speed, road_wheel_torque, Road, VehicleParams};
use super::torque_converter::{
    torque_converter_open_torques, torque_converter_pump_speed, TcState, TorqueConverter,
};
use crate::cycle::Step;

/// Every component of one design, in SI.
#[derive(Debug, Clone)]
pub struct Vehicle {
    pub name: String,
    pub mass: MassBreakdown,
    pub road: Road,
    pub final_drive: FinalDrive,
    pub cvt: Cvt,
    pub torque_converter: TorqueConverter,
    pub engine: Engine,
    pub isa: Isa,
    pub battery: Battery,
}

impl Vehicle {
    /// Assembles the vehicle from its components' parameters (a design file's sections).
    pub fn assemble(
        name: &str,
        vehicle: &VehicleParams,
        engine: &EngineParams,
        isa: &IsaParams,
        battery: &BatteryParams,
        driveline: &DrivelineParams,
    ) -> Vehicle {
        let mass = mass_breakdown(vehicle, engine, isa, battery);
        let eng = Engine::new(engine);
        Vehicle {
            name: name.to_string(),
            mass,
            road: Road::new(vehicle, mass.total_kg),
            final_drive: driveline.final_drive(),
            cvt: driveline.cvt(),
            torque_converter: driveline.torque_converter(),
            isa: Isa::new(isa, eng.omega_max),
            engine: eng,
            battery: Battery::new(battery),
        }
    }
}

/// What the cycle asks of the wheels in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demand {
    pub dt_s: f64,
    /// Mean speed v̄ over the step, m/s.
    pub speed_mps: f64,
    pub accel_mps2: f64,
    pub grade: f64,
    /// Tractive force F_tr, N.
    pub force_n: f64,
    /// ω_w, rad/s.
    pub omega_wheel: f64,
    /// T_w = F_tr·R_wh, N·m.
    pub torque_wheel: f64,
}

impl Demand {
    /// True when the vehicle stands still through the whole step (v̄ = 0).
    pub fn standstill(&self) -> bool {
        self.speed_mps <= 0.0
    }
}

/// The demand of one cycle step at the wheels (seed eqs 4.36–4.39).
pub fn vehicle_demand(v: &Vehicle, s: &Step) -> Demand {
    let force = road_tractive_force(&v.road, s.v_mean_mps, s.accel_mps2, s.grade);
    Demand {
        dt_s: s.dt_s,
        speed_mps: s.v_mean_mps,
        accel_mps2: s.accel_mps2,
        grade: s.grade,
        force_n: force,
        omega_wheel: road_wheel_speed(&v.road, s.v_mean_mps),
        torque_wheel: road_wheel_torque(&v.road, force),
    }
}

/// The crankshaft's request for one CVT ratio: speeds and torques back through the final drive,
/// the CVT and the torque converter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrankRequest {
    pub ratio: f64,
    /// CVT primary (TC turbine) speed, rad/s.
    pub omega_turbine: f64,
    /// Turbine torque needed, N·m.
    pub torque_turbine: f64,
    /// Crankshaft (TC pump) speed, rad/s.
    pub omega_crank: f64,
    /// Crankshaft torque needed (engine + ISA), N·m.
    pub torque_crank: f64,
    /// Turbine torque delivered when the crankshaft gives `torque_crank` (open TC with the pump
    /// held at idle delivers more than needed; the brakes take the rest), N·m.
    pub torque_turbine_full: f64,
    pub tc_state: TcState,
}

/// The crankshaft request at CVT ratio `ratio` with the engine on or off. The TC is locked
/// (minimum slip) whenever the crankshaft speed it implies is at or above idle, or the engine is
/// off; a running engine below that speed opens it (launch), and with a braking request it is
/// disengaged and the engine idles.
pub fn vehicle_crank_request(v: &Vehicle, d: &Demand, ratio: f64, engine_on: bool) -> CrankRequest {
    let omega_s = final_drive_input_speed(&v.final_drive, d.omega_wheel);
    let torque_s = final_drive_input_torque(&v.final_drive, d.torque_wheel);
    let omega_t = cvt_primary_speed(&v.cvt, ratio, omega_s);
    let torque_t = cvt_primary_torque(&v.cvt, ratio, torque_s);
    let tc = &v.torque_converter;
    let slip = if torque_t > 0.0 {
        tc.slip_radps
    } else if torque_t < 0.0 {
        -tc.slip_radps
    } else {
        0.0
    };
    let omega_lock = (omega_t + slip).max(0.0);
    let locked = CrankRequest {
        ratio,
        omega_turbine: omega_t,
        torque_turbine: torque_t,
        omega_crank: omega_lock,
        torque_crank: torque_t,
        torque_turbine_full: torque_t,
        tc_state: TcState::Locked,
    };
    let idle = v.engine.omega_idle;
    if d.standstill() {
        return CrankRequest {
            omega_crank: if engine_on { idle } else { 0.0 },
            torque_crank: 0.0,
            torque_turbine_full: 0.0,
            tc_state: TcState::Disengaged,
            ..locked
        };
    }
    if !engine_on || omega_lock >= idle {
        return locked;
    }
    if torque_t <= 0.0 {
        return CrankRequest {
            omega_crank: idle,
            torque_crank: 0.0,
            torque_turbine_full: 0.0,
            tc_state: TcState::Disengaged,
            ..locked
        };
    }
    let omega_p = torque_converter_pump_speed(tc, omega_t, torque_t).max(idle);
    let (torque_p, torque_t_full, state) = torque_converter_open_torques(tc, omega_p, omega_t);
    CrankRequest {
        omega_crank: omega_p,
        torque_crank: torque_p,
        torque_turbine_full: torque_t_full,
        tc_state: state,
        ..locked
    }
}

/// What a controller decides for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub ratio: f64,
    pub engine_on: bool,
    /// Engine torque asked for, N·m (clamped to the engine's envelope at the crankshaft speed).
    pub engine_torque: f64,
    /// The ISA may charge the battery (regenerate or generate).
    pub isa_charge: bool,
    /// The ISA may draw from the battery (assist or drive).
    pub isa_discharge: bool,
}

/// The result of applying a [`Decision`]: every quantity of the trace for one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outcome {
    pub ratio: f64,
    pub tc_state: TcState,
    pub omega_crank: f64,
    /// Crankshaft torque needed, N·m.
    pub torque_crank_request: f64,
    pub engine_on: bool,
    /// Engine speed (0 when off), rad/s.
    pub omega_engine: f64,
    pub torque_engine: f64,
    /// Fuel mass flow, kg/s.
    pub fuel_rate: f64,
    pub torque_isa: f64,
    /// ISA electrical power (> 0 drawn), W.
    pub power_isa_el: f64,
    /// Battery terminal power P_b = P_isa,el + P_aux (> 0 discharging), W.
    pub power_battery: f64,
    /// Battery current (> 0 discharging), A.
    pub current_battery: f64,
    /// dSOC/dt, 1/s.
    pub soc_rate: f64,
    /// Torque the driveline delivers to the wheels, N·m.
    pub torque_wheel_drive: f64,
    /// Friction-brake torque at the wheels (≤ 0 while moving), N·m.
    pub torque_brake: f64,
    /// Wheel torque asked for but not delivered (≥ 0), N·m.
    pub torque_unmet: f64,
    /// Losses in the torque converter, CVT and final drive, W.
    pub power_loss_tc: f64,
    pub power_loss_cvt: f64,
    pub power_loss_fd: f64,
    /// False when the decision breaks a hard limit (over-speed, battery power or voltage, or an
    /// engine surplus the ISA cannot absorb while driving); the other fields are still filled.
    pub feasible: bool,
}

/// `x` limited to [lo, hi]; `lo` wins when the bounds cross (an envelope that has shrunk to
/// nothing), where `f64::clamp` would panic.
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.min(hi).max(lo)
}

/// Applies a decision to one step: the physics every controller shares.
///
/// ISA torque = crankshaft request − engine torque, within the ISA envelope and the battery's
/// power limits; a positive shortfall is unmet demand, a negative surplus goes to the friction
/// brakes (seed Table 5.1: the brakes take only what the ISA cannot).
pub fn vehicle_step(v: &Vehicle, d: &Demand, soc: f64, dec: &Decision) -> Outcome {
    vehicle_step_within(v, d, soc, dec, battery_power_limits(&v.battery, soc))
}

/// [`vehicle_step`] with the battery's terminal-power limits `(p_min, p_max)` given rather than
/// taken at `soc`. The optimal controllers tabulate candidates once per step with the
/// SOC-independent pack rating and check the SOC-dependent voltage limit when they use them.
pub fn vehicle_step_within(
    v: &Vehicle,
    d: &Demand,
    soc: f64,
    dec: &Decision,
    limits: (f64, f64),
) -> Outcome {
    let cr = vehicle_crank_request(v, d, dec.ratio, dec.engine_on);
    vehicle_step_at(v, d, &cr, soc, dec, limits)
}

/// [`vehicle_step_within`] for a crankshaft request already worked out
/// ([`vehicle_crank_request`] at `dec.ratio` and `dec.engine_on`): the candidate tables work it
/// out once per CVT ratio and reuse it for every engine torque.
pub fn vehicle_step_at(
    v: &Vehicle,
    d: &Demand,
    cr: &CrankRequest,
    soc: f64,
    dec: &Decision,
    limits: (f64, f64),
) -> Outcome {
    let e = &v.engine;
    let w = cr.omega_crank;
    let mut feasible = w <= e.omega_max * (1.0 + 1e-9);
    let driven = !matches!(cr.tc_state, TcState::Disengaged);
    // A locked converter passes at most the clutch's capacity.
    let cap = if cr.tc_state == TcState::Locked {
        v.torque_converter.clutch_max_torque_nm
    } else {
        f64::INFINITY
    };
    let request = clamp(cr.torque_crank, -cap, cap);

    // Engine.
    let (omega_engine, torque_engine, fuel_rate) = if dec.engine_on {
        let t = if driven {
            clamp(
                dec.engine_torque,
                engine_min_torque(e, w),
                engine_max_torque(e, w).max(0.0).min(cap),
            )
        } else {
            0.0
        };
        // Fuel cut: the wheels drive the crankshaft and the engine gives no positive torque.
        let fuel_cut = driven && cr.torque_crank <= 0.0 && t <= 0.0;
        (w, t, engine_fuel_rate(e, w, t, fuel_cut))
    } else {
        (0.0, 0.0, 0.0)
    };
    if !fuel_rate.is_finite() {
        feasible = false;
    }

    // ISA within its envelope and the battery's power limits.
    let (torque_isa, surplus) = isa_step_torque(
        &v.isa,
        w,
        limits,
        driven,
        request,
        torque_engine,
        dec.isa_charge,
        dec.isa_discharge,
    );
    if surplus {
        // The engine makes more than the request plus what the ISA can absorb.
        feasible = false;
    }

    // Forward through the driveline.
    let torque_c = torque_engine + torque_isa;
    let torque_t = match cr.tc_state {
        TcState::Locked => torque_c,
        TcState::Disengaged => 0.0,
        TcState::Multiplication | TcState::Coupling => {
            if cr.torque_crank > 0.0 {
                cr.torque_turbine_full * (torque_c / cr.torque_crank).clamp(0.0, 1.0)
            } else {
                0.0
            }
        }
    };
    let omega_s = final_drive_input_speed(&v.final_drive, d.omega_wheel);
    let torque_s = cvt_secondary_torque(&v.cvt, cr.ratio, torque_t);
    let torque_w = final_drive_output_torque(&v.final_drive, torque_s);
    let gap = d.torque_wheel - torque_w;
    let (torque_brake, torque_unmet) = if d.standstill() {
        (-d.torque_wheel, 0.0)
    } else if gap >= 0.0 {
        (0.0, gap)
    } else {
        (gap, 0.0)
    };

    // Battery.
    let power_isa_el = isa_electrical_power(&v.isa, w, torque_isa);
    let power_battery = power_isa_el + v.isa.aux_power_w;
    let current = battery_current(&v.battery, soc, power_battery);
    if !current.is_finite() {
        feasible = false;
    }

    Outcome {
        ratio: cr.ratio,
        tc_state: cr.tc_state,
        omega_crank: w,
        torque_crank_request: cr.torque_crank,
        engine_on: dec.engine_on,
        omega_engine,
        torque_engine,
        fuel_rate,
        torque_isa,
        power_isa_el,
        power_battery,
        current_battery: current,
        soc_rate: battery_soc_rate(&v.battery, current),
        torque_wheel_drive: torque_w,
        torque_brake,
        torque_unmet,
        power_loss_tc: torque_c * w - torque_t * cr.omega_turbine,
        power_loss_cvt: torque_t * cr.omega_turbine - torque_s * omega_s,
        power_loss_fd: torque_s * omega_s - torque_w * d.omega_wheel,
        feasible,
    }
}
