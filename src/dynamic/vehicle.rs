//! The assembled low-frequency dynamic model (seed §4.2): its state, inputs, the derivative of
//! the state, and one fixed step of the integrator; with the longitudinal vehicle of seed
//! §4.1.7 (eq 4.36) and the tractive force of eq 4.64.
//!
//! `docs/model.md` §10.1 (equations and states), with §2 (road load).
//!
//! ## State (SI)
//!
//! | index | state | equation |
//! |---|---|---|
//! | `M_TH` | air mass flow through the ETB ṁ_th, kg/s | 4.40 |
//! | `P_M` | intake-manifold pressure p_m, Pa | 4.42 |
//! | `W_E` | crankshaft speed ω_e, rad/s | 4.47 |
//! | `T_ISA` | ISA torque T_isa, N·m | 4.49 |
//! | `RATIO` | CVT ratio r_cvt, – | 4.58 |
//! | `W_S` | CVT secondary speed ω_s, rad/s (turbine ω_t = r·ω_s) | 4.59–4.60 |
//! | `T_DS` | driveshaft spring torque T_wh, N·m | 4.61 |
//! | `T_BRK` | friction brake torque T_brk, N·m | 4.63 |
//! | `V` | vehicle speed V, m/s | 4.36 |
//! | `SOC` | battery state of charge, – | 4.25 |
//! | `ENGAGE` | lockup-clutch engagement (capacity fraction), – | Table B.1 engaging time |
//! | `FUEL`, `POS`, `E_BATT`, `E_CHEM` | integrals: fuel kg, distance m, battery terminal energy ∫P_b dt and stored (chemical) energy ∫U_o·I dt, J | — |
//!
//! The first nine and the SOC are the seed's ten states (its separate ω_t is algebraic here: the
//! belt is rigid, see [`super::cvt`]). The six inputs are the air-flow, ISA-torque, CVT-ratio and
//! brake-torque requests, the lockup command and the engine on/off (with fuel cut) command.
//! The torque-production delay of eq 4.45 reads the cylinder air flow from a history buffer
//! ([`AirHistory`]).

use crate::design::Design;
use crate::model::battery::{
    battery_current, battery_ocv, battery_power_limits, battery_resistance, battery_soc_rate,
};
use crate::model::final_drive::final_drive_input_torque;
use crate::model::isa::isa_torque_limits;
use crate::model::road::{road_resistance_force, Road};
use crate::model::Vehicle;

use super::brake::{brake_torque_rate, brake_tractive_force, BrakeParams};
use super::cvt::{cvt_ratio_rate, cvt_secondary_accel};
use super::driveshaft::{driveshaft_torque, driveshaft_torque_rate, DriveshaftParams};
use super::engine::{
    cylinder_air_flow, manifold_pressure_rate, throttle_flow_limit, throttle_flow_rate,
    torque_delay, torque_production, DynEngine,
};
use super::isa::{isa_applied_torque, isa_terminal_power, isa_torque_rate};
use super::torque_converter::{
    tc_clutch_capacity, tc_clutch_friction, tc_fluid_torques, tc_slip_rate, DynTorqueConverter,
    TcMode,
};
use super::DynamicParams;

/// Indices into [`State`].
pub mod ix {
    pub const M_TH: usize = 0;
    pub const P_M: usize = 1;
    pub const W_E: usize = 2;
    pub const T_ISA: usize = 3;
    pub const RATIO: usize = 4;
    pub const W_S: usize = 5;
    pub const T_DS: usize = 6;
    pub const T_BRK: usize = 7;
    pub const V: usize = 8;
    pub const SOC: usize = 9;
    pub const ENGAGE: usize = 10;
    pub const FUEL: usize = 11;
    pub const POS: usize = 12;
    pub const E_BATT: usize = 13;
    pub const E_CHEM: usize = 14;
    /// Number of states.
    pub const N: usize = 15;
    /// Names with units, for traces and the linearisation.
    pub const NAMES: [&str; N] = [
        "air_flow_kg_s",
        "manifold_pressure_pa",
        "crank_speed_radps",
        "isa_torque_nm",
        "cvt_ratio",
        "cvt_secondary_speed_radps",
        "driveshaft_torque_nm",
        "brake_torque_nm",
        "speed_mps",
        "soc",
        "lockup_engagement",
        "fuel_kg",
        "distance_m",
        "battery_energy_j",
        "battery_chemical_energy_j",
    ];
}

/// The continuous state, indexed by [`ix`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State(pub [f64; ix::N]);

impl State {
    fn axpy(&self, k: &[f64; ix::N], h: f64) -> State {
        let mut x = self.0;
        for (xi, ki) in x.iter_mut().zip(k) {
            *xi += h * ki;
        }
        State(x)
    }
}

/// The inputs, held over an integrator step (zero-order hold of the supervisor's requests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// ETB air-flow request ṁ_th,req, kg/s.
    pub air_req_kg_s: f64,
    /// ISA torque request, N·m.
    pub isa_torque_req_nm: f64,
    /// CVT ratio request, –.
    pub ratio_req: f64,
    /// Brake torque request (≥ 0), N·m.
    pub brake_torque_req_nm: f64,
    /// Lockup clutch commanded.
    pub lockup: bool,
    /// Engine commanded on.
    pub engine_on: bool,
    /// Decel fuel cut commanded (the ECU closes the throttle and cuts the injectors once the
    /// cylinders' air has fallen to what gives no torque; see [`super::sim`]).
    pub fuel_cut: bool,
    /// Road grade, rise/run.
    pub grade: f64,
}

/// Discrete state, updated between integrator steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete {
    pub tc: TcMode,
    /// Direction of the minimum slip (+1 transmitting drive torque, −1 overrun).
    pub slip_sign: f64,
    /// The engine turns with the crankshaft (it has fired and is not stopped).
    pub running: bool,
    /// The injectors are on (off: decel fuel cut, motoring drag).
    pub injecting: bool,
}

/// The derivative and the algebraic quantities of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Eval {
    pub dx: [f64; ix::N],
    /// Net engine (brake) torque T_e − B_eng·ω_e, N·m.
    pub engine_torque_nm: f64,
    /// Applied ISA torque, N·m.
    pub isa_torque_nm: f64,
    /// Hydraulic pump torque, N·m.
    pub pump_torque_nm: f64,
    /// Hydraulic turbine torque, N·m.
    pub turbine_torque_nm: f64,
    /// Lockup clutch torque (on the turbine), N·m.
    pub clutch_torque_nm: f64,
    /// CVT primary pulley torque, N·m.
    pub primary_torque_nm: f64,
    /// Torque through the driveshaft to the wheels T_fd, N·m.
    pub shaft_torque_nm: f64,
    /// Vehicle acceleration dV/dt, m/s².
    pub accel_m_s2: f64,
    /// Fuel flow, kg/s.
    pub fuel_rate_kg_s: f64,
    /// Cylinder air flow, kg/s.
    pub air_cyl_kg_s: f64,
    /// Battery terminal power (> 0 discharging), W.
    pub battery_power_w: f64,
    /// Battery current, A.
    pub battery_current_a: f64,
    /// Held by the brakes at standstill.
    pub held: bool,
}

/// The dynamic vehicle: the quasi-static components of a design plus the dynamic parameters.
#[derive(Debug, Clone)]
pub struct DynVehicle {
    pub qs: Vehicle,
    pub engine: DynEngine,
    /// τ_isa, s.
    pub isa_tau: f64,
    pub tc: DynTorqueConverter,
    /// τ_cvt, s.
    pub cvt_tau: f64,
    /// J2, kg·m².
    pub j2: f64,
    /// J3, kg·m².
    pub j3: f64,
    pub shaft: DriveshaftParams,
    pub brake: BrakeParams,
    pub params: DynamicParams,
}

impl DynVehicle {
    pub fn new(d: &Design, p: &DynamicParams) -> DynVehicle {
        let qs = d.vehicle();
        DynVehicle {
            engine: DynEngine::new(&qs.engine, &p.engine),
            isa_tau: p.isa.time_constant_s,
            tc: DynTorqueConverter::new(&qs.torque_converter, &p.torque_converter),
            cvt_tau: p.cvt.time_constant_s,
            j2: p.cvt.primary_inertia_kg_m2,
            j3: p.cvt.secondary_inertia_kg_m2,
            shaft: p.driveshaft.clone(),
            brake: p.brake.clone(),
            params: p.clone(),
            qs,
        }
    }

    /// Standstill with the engine off (or idling when `idling`), CVT at its launch ratio, SOC at
    /// the design's initial value, the manifold at the idle pressure.
    pub fn initial_state(&self, idling: bool) -> State {
        let mut x = [0.0; ix::N];
        let e = &self.engine;
        let w_idle = e.qs.omega_idle;
        let air_idle = super::engine::air_request_for_torque(e, w_idle, 0.0);
        x[ix::P_M] = super::engine::manifold_pressure_for_flow(e, w_idle, air_idle);
        if idling {
            x[ix::M_TH] = air_idle;
            x[ix::W_E] = w_idle;
        }
        x[ix::RATIO] = self.qs.cvt.ratio_max;
        x[ix::SOC] = self.qs.battery.soc_initial;
        State(x)
    }

    /// Road-load body (mass, aerodynamics, rolling resistance, wheel radius).
    pub fn road(&self) -> &Road {
        &self.qs.road
    }
}

/// Slip target of the minimum-slip controller, rad/s: ±Δω_slip, faded to zero as the turbine
/// comes to rest (a clutch locked at standstill does not slip).
pub fn slip_target(v: &DynVehicle, sign: f64, omega_t: f64) -> f64 {
    let ds = v.tc.qs.slip_radps;
    if ds <= 0.0 {
        return 0.0;
    }
    sign * ds * (omega_t / ds).clamp(0.0, 1.0)
}

/// Derivative of the state for inputs `u`, discrete state `d`, and the cylinder air flow of
/// one production delay ago `air_delayed` (eq 4.44; `None` uses the present flow, as the
/// linearisation and steady states do): the engine ([`engine_terms`]), the ISA and battery
/// ([`isa_terms`]), the CVT ratio, the driveshaft ([`driveshaft_terms`]), the converter with the
/// crankshaft and the CVT inertias ([`converter_terms`]) and the vehicle ([`vehicle_terms`]).
pub fn derivatives(
    v: &DynVehicle,
    s: &State,
    u: &Inputs,
    d: &Discrete,
    air_delayed: Option<f64>,
) -> Eval {
    let x = &s.0;
    let mut dx = [0.0; ix::N];
    let eng = engine_terms(v, x, u, d, air_delayed, &mut dx);
    let isa = isa_terms(v, x, u, eng.w_e, &mut dx);

    // CVT ratio (4.58).
    let cvt = &v.qs.cvt;
    let r = x[ix::RATIO].clamp(cvt.ratio_min, cvt.ratio_max);
    let r_dot = cvt_ratio_rate(cvt, v.cvt_tau, r, u.ratio_req);
    dx[ix::RATIO] = r_dot;

    let (t_fd, t_load) = driveshaft_terms(v, x, &mut dx);
    let tc = converter_terms(
        v,
        x,
        u,
        d,
        (eng.t_e, isa.t_isa, t_load),
        (r, r_dot),
        &mut dx,
    );
    let (accel, held) = vehicle_terms(v, x, u, t_fd, &mut dx);
    dx[ix::FUEL] = eng.fuel_rate;

    Eval {
        dx,
        engine_torque_nm: eng.t_e,
        isa_torque_nm: isa.t_isa,
        pump_torque_nm: tc.t_p,
        turbine_torque_nm: tc.t_t,
        clutch_torque_nm: tc.t_cl,
        primary_torque_nm: tc.t_cvt_p,
        shaft_torque_nm: t_fd,
        accel_m_s2: accel,
        fuel_rate_kg_s: eng.fuel_rate,
        air_cyl_kg_s: eng.air_cyl,
        battery_power_w: isa.p_batt,
        battery_current_a: isa.current,
        held,
    }
}

/// The engine's part of one evaluation.
struct EngineTerms {
    /// Crankshaft speed (≥ 0), rad/s.
    w_e: f64,
    /// Net engine torque T_e − B_eng·ω_e, N·m.
    t_e: f64,
    /// Fuel flow, kg/s.
    fuel_rate: f64,
    /// Cylinder air flow, kg/s.
    air_cyl: f64,
}

/// Engine air path (4.40–4.43) and torque production (4.44–4.46) with the rev limiter and the
/// damping of 4.47; sets the derivatives of the throttle flow and the manifold pressure. A
/// stopped engine neither pumps nor leaks: the manifold holds.
fn engine_terms(
    v: &DynVehicle,
    x: &[f64; ix::N],
    u: &Inputs,
    d: &Discrete,
    air_delayed: Option<f64>,
    dx: &mut [f64; ix::N],
) -> EngineTerms {
    let e = &v.engine;
    let w_e = x[ix::W_E].max(0.0);
    let p_m = x[ix::P_M];
    dx[ix::M_TH] = throttle_flow_rate(e, x[ix::M_TH], u.air_req_kg_s.max(0.0));
    let air_cyl = if d.running {
        cylinder_air_flow(e, w_e, p_m)
    } else {
        0.0
    };
    if d.running {
        let m_in = x[ix::M_TH].max(0.0).min(throttle_flow_limit(e, p_m));
        dx[ix::P_M] = manifold_pressure_rate(e, m_in, air_cyl);
    }
    // Injection is off in fuel cut and above the redline (rev limiter).
    let fuel_cut = !d.injecting || w_e > e.qs.omega_max;
    let (t_prod, t_damp) = if d.running {
        (
            torque_production(e, w_e, air_delayed.unwrap_or(air_cyl), fuel_cut),
            e.damping * w_e,
        )
    } else if d.tc == TcMode::Disengaged {
        // A stopped engine's crankshaft in neutral comes to rest through its bearings.
        (0.0, e.damping * w_e)
    } else {
        (0.0, 0.0)
    };
    let fuel_rate = if d.running && !fuel_cut {
        air_cyl / e.afr
    } else {
        0.0
    };
    EngineTerms {
        w_e,
        t_e: t_prod - t_damp,
        fuel_rate,
        air_cyl,
    }
}

/// The ISA's and the battery's part of one evaluation.
struct IsaTerms {
    /// Applied ISA torque, N·m.
    t_isa: f64,
    /// Battery terminal power (> 0 discharging), W.
    p_batt: f64,
    /// Battery current, A.
    current: f64,
}

/// ISA (4.49–4.51) within the battery's power limits at this SOC, and the battery (4.24–4.27);
/// sets the derivatives of the ISA torque, the SOC and the two battery energies.
fn isa_terms(
    v: &DynVehicle,
    x: &[f64; ix::N],
    u: &Inputs,
    w_e: f64,
    dx: &mut [f64; ix::N],
) -> IsaTerms {
    let qs = &v.qs;
    let soc = x[ix::SOC];
    let b = &qs.battery;
    let (p_lo, p_hi) = battery_power_limits(b, soc);
    let mut t_isa = isa_applied_torque(&qs.isa, w_e, x[ix::T_ISA]);
    if w_e > 1.0 {
        // (At standstill the machine draws no power: only its envelope limits it.)
        let (t_lo, t_hi) = isa_torque_limits(&qs.isa, w_e, p_lo, p_hi);
        t_isa = t_isa.clamp(t_lo, t_hi.max(t_lo));
    }
    dx[ix::T_ISA] = isa_torque_rate(v.isa_tau, x[ix::T_ISA], u.isa_torque_req_nm);
    let p_batt = isa_terminal_power(&qs.isa, w_e, t_isa);
    let current = battery_current(b, soc, p_batt);
    let current = if current.is_finite() {
        current
    } else {
        // Only the accessory load can overdraw; take the largest current the pack gives.
        battery_ocv(b, soc) / (2.0 * battery_resistance(b, soc))
    };
    dx[ix::SOC] = battery_soc_rate(b, current);
    dx[ix::E_BATT] = p_batt;
    dx[ix::E_CHEM] = battery_ocv(b, soc) * current;
    IsaTerms {
        t_isa,
        p_batt,
        current,
    }
}

/// Driveshaft (4.61–4.62): its torque to the wheels T_fd and the load it puts on the CVT
/// secondary through the final drive, N·m; sets the derivative of the shaft torque.
fn driveshaft_terms(v: &DynVehicle, x: &[f64; ix::N], dx: &mut [f64; ix::N]) -> (f64, f64) {
    let fd = &v.qs.final_drive;
    let radius = v.qs.road.wheel_radius_m;
    let w_ds = x[ix::W_S] / fd.ratio;
    let w_wh = x[ix::V].max(0.0) / radius;
    let t_fd = driveshaft_torque(&v.shaft, x[ix::T_DS], w_ds, w_wh);
    dx[ix::T_DS] = driveshaft_torque_rate(&v.shaft, w_ds, w_wh);
    (t_fd, final_drive_input_torque(fd, t_fd))
}

/// The converter's part of one evaluation, N·m.
struct ConverterTerms {
    /// Hydraulic pump torque.
    t_p: f64,
    /// Hydraulic turbine torque.
    t_t: f64,
    /// Lockup clutch torque (on the turbine).
    t_cl: f64,
    /// CVT primary pulley torque.
    t_cvt_p: f64,
}

/// Torque converter and crankshaft (4.47, 4.52–4.57) with the CVT inertias (4.59–4.60), from
/// the engine, ISA and secondary-load torques `(t_e, t_isa, t_load)` and the CVT ratio and its
/// rate `(r, r_dot)`: locked, the minimum-slip controller sets the slip rate and the crankshaft
/// and the CVT move as one; open or disengaged, the crankshaft and the turbine side each under
/// their own torques. Sets the derivatives of the secondary speed, the crankshaft speed and the
/// lockup engagement.
fn converter_terms(
    v: &DynVehicle,
    x: &[f64; ix::N],
    u: &Inputs,
    d: &Discrete,
    (t_e, t_isa, t_load): (f64, f64, f64),
    (r, r_dot): (f64, f64),
    dx: &mut [f64; ix::N],
) -> ConverterTerms {
    let cvt = &v.qs.cvt;
    let w_e = x[ix::W_E].max(0.0);
    let w_s = x[ix::W_S];
    let w_t = r * w_s;
    let (t_p, t_t) = match d.tc {
        TcMode::Disengaged => (0.0, 0.0),
        _ => tc_fluid_torques(&v.tc, w_e, w_t),
    };
    let engage = x[ix::ENGAGE];
    let j1 = v.engine.j1;
    let (a_s, dw_e, t_cl, t_cvt_p) = match d.tc {
        TcMode::Locked => {
            let sigma = tc_slip_rate(&v.tc, w_e - w_t, slip_target(v, d.slip_sign, w_t));
            let j_up = j1 + v.j2;
            let t_in = t_t - t_p + t_e + t_isa - j1 * sigma;
            let (a, t_cvt_p) = cvt_secondary_accel(cvt, j_up, v.j3, r, r_dot, w_s, t_in, t_load);
            let dw_e = r * a + r_dot * w_s + sigma;
            let t_cl = t_e + t_isa - t_p - j1 * dw_e;
            (a, dw_e, t_cl, t_cvt_p)
        }
        TcMode::Open | TcMode::Disengaged => {
            let t_cl = if d.tc == TcMode::Open {
                tc_clutch_friction(&v.tc, tc_clutch_capacity(&v.tc, engage), w_e - w_t)
            } else {
                0.0
            };
            let dw_e = (t_e + t_isa - t_p - t_cl) / j1;
            let (a, t_cvt_p) =
                cvt_secondary_accel(cvt, v.j2, v.j3, r, r_dot, w_s, t_t + t_cl, t_load);
            (a, dw_e, t_cl, t_cvt_p)
        }
    };
    dx[ix::W_S] = a_s;
    dx[ix::W_E] = if w_e <= 0.0 && dw_e < 0.0 { 0.0 } else { dw_e };
    dx[ix::ENGAGE] = if u.lockup && engage < 1.0 {
        1.0 / v.tc.engage_time
    } else {
        0.0
    };
    ConverterTerms {
        t_p,
        t_t,
        t_cl,
        t_cvt_p,
    }
}

/// Brake (4.63) and the vehicle (4.36, 4.64) under the driveshaft's torque `t_fd`: the
/// acceleration, m/s², and whether the brakes hold it at standstill; sets the derivatives of the
/// brake torque, the speed and the distance.
fn vehicle_terms(
    v: &DynVehicle,
    x: &[f64; ix::N],
    u: &Inputs,
    t_fd: f64,
    dx: &mut [f64; ix::N],
) -> (f64, bool) {
    dx[ix::T_BRK] = brake_torque_rate(&v.brake, x[ix::T_BRK], u.brake_torque_req_nm);
    let t_brk = x[ix::T_BRK].max(0.0);
    let road = &v.qs.road;
    let radius = road.wheel_radius_m;
    let speed = x[ix::V];
    let m = road.mass_kg;
    let (accel, held) = if speed <= 1e-9 {
        // Standstill: the brakes and static rolling resistance hold what they can.
        let theta = u.grade.atan();
        let f_grade = m * road.gravity_m_s2 * theta.sin();
        let f_roll = m * road.gravity_m_s2 * road.rolling_resistance * theta.cos();
        let f_net = t_fd / radius - f_grade;
        if f_net <= t_brk / radius + f_roll {
            (0.0, true)
        } else {
            ((f_net - t_brk / radius - f_roll) / m, false)
        }
    } else {
        let f_tr = brake_tractive_force(t_fd, t_brk, radius);
        (
            (f_tr - road_resistance_force(road, speed, u.grade)) / m,
            false,
        )
    };
    dx[ix::V] = accel;
    dx[ix::POS] = speed.max(0.0);
    (accel, held)
}

/// History of the cylinder air flow for the torque-production delay of eq 4.45: samples at the
/// ends of integrator steps, read with linear interpolation.
#[derive(Debug, Clone)]
pub struct AirHistory {
    t: Vec<f64>,
    m: Vec<f64>,
    head: usize,
    len: usize,
}

impl AirHistory {
    /// A buffer holding `capacity` samples, all `m0` at times before `t0`.
    pub fn new(capacity: usize, t0: f64, m0: f64) -> AirHistory {
        AirHistory {
            t: vec![t0; capacity.max(2)],
            m: vec![m0; capacity.max(2)],
            head: 0,
            len: 1,
        }
    }

    pub fn push(&mut self, t: f64, m: f64) {
        self.head = (self.head + 1) % self.t.len();
        self.t[self.head] = t;
        self.m[self.head] = m;
        self.len = (self.len + 1).min(self.t.len());
    }

    /// The flow at time `t` (clamped to the stored span).
    pub fn at(&self, t: f64) -> f64 {
        let n = self.t.len();
        let mut i = self.head;
        if t >= self.t[i] {
            return self.m[i];
        }
        for _ in 1..self.len {
            let j = (i + n - 1) % n;
            if self.t[j] <= t {
                let (t0, t1) = (self.t[j], self.t[i]);
                let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
                return self.m[j] + w * (self.m[i] - self.m[j]);
            }
            i = j;
        }
        self.m[i]
    }
}

/// One classical Runge–Kutta (RK4) step of length `h` from `s` at time `t`, inputs and discrete
/// state held. Returns the new state and the evaluation at the start of the step.
pub fn rk4_step(
    v: &DynVehicle,
    s: &State,
    u: &Inputs,
    d: &Discrete,
    t: f64,
    h: f64,
    history: &AirHistory,
) -> (State, Eval) {
    let delayed = |st: &State, tau: f64| {
        if d.running {
            let td = torque_delay(&v.engine, st.0[ix::W_E]);
            Some(history.at(t + tau - td))
        } else {
            None
        }
    };
    let k1 = derivatives(v, s, u, d, delayed(s, 0.0));
    let s2 = s.axpy(&k1.dx, 0.5 * h);
    let k2 = derivatives(v, &s2, u, d, delayed(&s2, 0.5 * h));
    let s3 = s.axpy(&k2.dx, 0.5 * h);
    let k3 = derivatives(v, &s3, u, d, delayed(&s3, 0.5 * h));
    let s4 = s.axpy(&k3.dx, h);
    let k4 = derivatives(v, &s4, u, d, delayed(&s4, h));
    let mut x = s.0;
    for (i, xi) in x.iter_mut().enumerate() {
        *xi += h / 6.0 * (k1.dx[i] + 2.0 * k2.dx[i] + 2.0 * k3.dx[i] + k4.dx[i]);
    }
    // Physical bounds the stages may overshoot by rounding.
    x[ix::V] = x[ix::V].max(0.0);
    x[ix::W_E] = x[ix::W_E].max(0.0);
    x[ix::T_BRK] = x[ix::T_BRK].max(0.0);
    x[ix::M_TH] = x[ix::M_TH].max(0.0);
    x[ix::P_M] = x[ix::P_M].clamp(0.0, v.engine.p_amb);
    x[ix::ENGAGE] = if u.lockup {
        x[ix::ENGAGE].clamp(0.0, 1.0)
    } else {
        0.0
    };
    let cvt = &v.qs.cvt;
    x[ix::RATIO] = x[ix::RATIO].clamp(cvt.ratio_min, cvt.ratio_max);
    if k1.held && x[ix::V] < 1e-6 && k4.held {
        x[ix::V] = 0.0;
    }
    (State(x), k1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn air_history_interpolates() {
        let mut h = AirHistory::new(8, 0.0, 1.0);
        for k in 1..=20 {
            h.push(f64::from(k) * 0.1, f64::from(k));
        }
        assert!((h.at(1.55) - 15.5).abs() < 1e-9);
        assert_eq!(h.at(5.0), 20.0);
        // Older than the buffer holds: the oldest sample.
        assert_eq!(h.at(0.0), 13.0);
    }

    #[test]
    fn coasting_vehicle_decelerates_by_the_road_load() {
        // Everything disconnected (neutral, engine off): dV/dt = −F_road/m exactly.
        let v = DynVehicle::new(&Design::baseline(), &DynamicParams::default());
        let mut s = v.initial_state(false);
        s.0[ix::V] = 20.0;
        s.0[ix::W_S] = 20.0 / 0.31 * 3.7;
        let u = Inputs {
            air_req_kg_s: 0.0,
            isa_torque_req_nm: 0.0,
            ratio_req: 1.0,
            brake_torque_req_nm: 0.0,
            lockup: false,
            engine_on: false,
            fuel_cut: false,
            grade: 0.0,
        };
        let d = Discrete {
            tc: TcMode::Disengaged,
            slip_sign: 1.0,
            running: false,
            injecting: false,
        };
        let ev = derivatives(&v, &s, &u, &d, None);
        let f = 0.5 * 1.2 * 0.3 * 2.0 * 400.0 + 1450.0 * 9.81 * 0.01;
        assert!(
            (ev.accel_m_s2 + f / 1450.0).abs() < 1e-12,
            "{}",
            ev.accel_m_s2
        );
        assert_eq!(ev.fuel_rate_kg_s, 0.0);
    }
}
