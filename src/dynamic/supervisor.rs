//! Supervisory control of the dynamic model (seed §4.1.8, §4.2, §5.2.2): turns the driver's pedal
//! into the six inputs of the model, using the quasi-static controllers (`engine-only`, `rules`)
//! for the energy management so that both models are driven by the same rules.
//!
//! `docs/model.md` §10.2 (supervisor, rate limits).
//!
//! Every control period (10 ms):
//! 1. The pedal u ∈ [−1, 1] becomes a tractive-force request at the wheels: u·F_max(V) for the
//!    accelerator, F_max the largest force engine and ISA can give at this speed
//!    ([`max_wheel_force`], with a headroom so that full pedal is full power), and u·T_brk,max/R
//!    for the brake pedal (regeneration first, up to the brake-blending share β of
//!    `[isa] brake_blend_limit`, as the controllers do).
//! 2. The quasi-static controller decides on that request as if it were a cycle step at the
//!    present speed (CVT ratio, engine on/off, engine torque, ISA use). The engine keeps each
//!    on/off state for a minimum time (the controllers decide afresh every period), except that
//!    it stops at once at standstill and starts at once when the ISA alone falls short.
//! 3. The decision is applied at the CVT ratio the transmission actually has (the ISA keeps the
//!    power it was given, the engine gives the rest), through the quasi-static [`vehicle_step`]:
//!    its engine torque, ISA torque, brake torque and converter state become the requests; a
//!    request beyond engine and ISA puts both at their maximum. The ECU turns the engine torque
//!    into an air-flow request at the present crankshaft speed (the quasi-static fuel rate ×
//!    AFR), with fuel cut where the quasi-static engine is cut off and an idle-speed governor;
//!    the ISA cranks an engine commanded on until it fires (in neutral, until it idles).
//! 4. The CVT ratio request: the controller's, or the present one where it does as well, or at
//!    full demand the ratio of the largest force (with a lead for the 0.85 s lag), never one
//!    that over-speeds the engine. The lockup clutch follows the quasi-static converter state
//!    with a hysteresis; neutral where the quasi-static model disengages.
//! 5. Optional rate limits on the air-flow, ISA-torque, brake-torque and CVT-ratio requests (seed
//!    §5.2.2, Tables 5.2–5.3), upper and lower.

use serde::{Deserialize, Serialize};

use crate::control::Controller;
use crate::cycle::Cycle;
use crate::error::{usage, HevxError, Result};
use crate::model::battery::battery_power_limits;
use crate::model::cvt::{cvt_ratio_grid, cvt_secondary_torque};
use crate::model::engine::{engine_max_torque, engine_min_torque, Engine};
use crate::model::final_drive::final_drive_output_torque;
use crate::model::isa::isa_torque_limits;
use crate::model::road::road_resistance_force;
use crate::model::torque_converter::{torque_converter_open_torques, TcState};
use crate::model::vehicle::{
    vehicle_crank_request, vehicle_step, Decision, Demand, Outcome, Vehicle,
};

use super::engine::air_request_for_torque;
use super::vehicle::DynVehicle;
use crate::check::{show, Range};

/// `[dynamic.supervisor]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorParams {
    /// Control period of driver, supervisor and ECU, s. Baseline 0.01 (assumed: 100 Hz).
    pub control_period_s: f64,
    /// Full accelerator pedal asks for this multiple of F_max, –. Baseline 1.05 (assumed: makes
    /// full pedal saturate engine and ISA whatever small error F_max has).
    pub pedal_force_headroom: f64,
    /// Speed the controllers are told when a positive request starts the vehicle from rest,
    /// m/s. Baseline 0.1 (assumed).
    pub launch_speed_mps: f64,
    /// CVT ratios searched for F_max, –. Baseline 80.
    pub fmax_ratios: u32,
    /// Fraction below the redline the CVT ratio request keeps the engine, –. Baseline 0.02
    /// (assumed).
    pub redline_margin: f64,
    /// Relative fuel and battery-power margin within which the present CVT ratio is kept rather
    /// than moved to the controller's, –. Baseline 0 (exact ties only, with 50 W of battery
    /// power; assumed).
    pub ratio_hold_tolerance: f64,
    /// How far below idle the locked crankshaft may fall before the lockup clutch is released,
    /// rad/s. Baseline 10 (assumed: about 100 rev/min of hysteresis).
    pub lockup_hysteresis_radps: f64,
    /// Shortest time the engine stays on once started, s. Baseline 1 (assumed).
    pub engine_min_on_s: f64,
    /// Shortest time the engine stays off once stopped (while moving), s. Baseline 1 (assumed).
    pub engine_min_off_s: f64,
}

impl Default for SupervisorParams {
    fn default() -> Self {
        SupervisorParams {
            control_period_s: 0.01,
            pedal_force_headroom: 1.05,
            launch_speed_mps: 0.1,
            fmax_ratios: 80,
            redline_margin: 0.02,
            ratio_hold_tolerance: 0.0,
            lockup_hysteresis_radps: 10.0,
            engine_min_on_s: 1.0,
            engine_min_off_s: 1.0,
        }
    }
}

/// Rate limits on the control variables (seed §5.2.2, Table 5.2), all optional. Upper limits are
/// positive, lower limits negative, as the seed writes them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RateLimits {
    /// Largest increase rate of the air-flow request, kg/s². Seed Table 5.2: 0.01.
    pub air_rate_max_kg_s2: Option<f64>,
    /// Largest decrease rate of the air-flow request (negative), kg/s². Seed: −0.01.
    pub air_rate_min_kg_s2: Option<f64>,
    /// Largest increase rate of the ISA torque request, N·m/s. Seed: 50.
    pub isa_rate_max_nm_s: Option<f64>,
    /// Largest decrease rate of the ISA torque request (negative), N·m/s. Seed: −50.
    pub isa_rate_min_nm_s: Option<f64>,
    /// Largest increase rate of the brake torque request, N·m/s. Seed: 50.
    pub brake_rate_max_nm_s: Option<f64>,
    /// Largest decrease rate of the brake torque request (negative), N·m/s. Seed: −50.
    pub brake_rate_min_nm_s: Option<f64>,
    /// Largest increase rate of the CVT ratio request, 1/s. Seed: 0.025.
    pub cvt_rate_max_per_s: Option<f64>,
    /// Largest decrease rate of the CVT ratio request (negative), 1/s. Seed: −0.025.
    pub cvt_rate_min_per_s: Option<f64>,
}

/// The rate-limit keys `--limit KEY=VALUE` accepts.
pub const LIMIT_KEYS: [&str; 8] = [
    "air_rate_max_kg_s2",
    "air_rate_min_kg_s2",
    "isa_rate_max_nm_s",
    "isa_rate_min_nm_s",
    "brake_rate_max_nm_s",
    "brake_rate_min_nm_s",
    "cvt_rate_max_per_s",
    "cvt_rate_min_per_s",
];

impl RateLimits {
    fn slot(&mut self, key: &str) -> Option<&mut Option<f64>> {
        Some(match key {
            "air_rate_max_kg_s2" => &mut self.air_rate_max_kg_s2,
            "air_rate_min_kg_s2" => &mut self.air_rate_min_kg_s2,
            "isa_rate_max_nm_s" => &mut self.isa_rate_max_nm_s,
            "isa_rate_min_nm_s" => &mut self.isa_rate_min_nm_s,
            "brake_rate_max_nm_s" => &mut self.brake_rate_max_nm_s,
            "brake_rate_min_nm_s" => &mut self.brake_rate_min_nm_s,
            "cvt_rate_max_per_s" => &mut self.cvt_rate_max_per_s,
            "cvt_rate_min_per_s" => &mut self.cvt_rate_min_per_s,
            _ => return None,
        })
    }

    /// Sets one limit, validating key and value: upper limits (`*_max_*`) must be > 0, lower
    /// limits (`*_min_*`) < 0.
    pub fn set(&mut self, key: &str, value: f64) -> Result<()> {
        let bad = |why: String| {
            Err(HevxError::Parameter {
                key: key.into(),
                value: show(value),
                message: why,
            })
        };
        if !value.is_finite() {
            return bad("is not a finite number".into());
        }
        let upper = key.contains("_max_");
        let slot = match self.slot(key) {
            Some(s) => s,
            None => {
                return bad(format!(
                    "unknown limit `{key}` (known: {})",
                    LIMIT_KEYS.join(", ")
                ))
            }
        };
        if upper && value <= 0.0 {
            return bad("an upper rate limit must be greater than 0".into());
        }
        if !upper && value >= 0.0 {
            return bad("a lower rate limit must be negative (a rate of decrease)".into());
        }
        *slot = Some(value);
        Ok(())
    }

    /// Parses `KEY=VALUE`.
    pub fn parse_assignment(&mut self, text: &str) -> Result<()> {
        let (key, value) = text.split_once('=').ok_or_else(|| {
            usage(
                "--limit",
                format!(
                    "malformed limit `{text}`: expected KEY=VALUE, e.g. air_rate_max_kg_s2=0.01"
                ),
            )
        })?;
        let key = key.trim();
        let value_text = value.trim();
        let value: f64 = value_text.parse().map_err(|_| HevxError::Parameter {
            key: key.into(),
            value: format!("`{value_text}`"),
            message: "is not a number".into(),
        })?;
        self.set(key, value)
    }

    /// Rejects limits of the wrong sign (for limits read from a design file).
    pub fn validate(&self) -> Result<()> {
        let mut copy = RateLimits::default();
        for (k, v) in self.entries() {
            if let Some(v) = v {
                copy.set(k, v)?;
            }
        }
        Ok(())
    }

    /// (key, value) of every limit.
    pub fn entries(&self) -> [(&'static str, Option<f64>); 8] {
        [
            (LIMIT_KEYS[0], self.air_rate_max_kg_s2),
            (LIMIT_KEYS[1], self.air_rate_min_kg_s2),
            (LIMIT_KEYS[2], self.isa_rate_max_nm_s),
            (LIMIT_KEYS[3], self.isa_rate_min_nm_s),
            (LIMIT_KEYS[4], self.brake_rate_max_nm_s),
            (LIMIT_KEYS[5], self.brake_rate_min_nm_s),
            (LIMIT_KEYS[6], self.cvt_rate_max_per_s),
            (LIMIT_KEYS[7], self.cvt_rate_min_per_s),
        ]
    }

    /// Short description, e.g. "air_rate_max_kg_s2=0.01" or "none".
    pub fn label(&self) -> String {
        let parts: Vec<String> = self
            .entries()
            .iter()
            .filter_map(|(k, v)| v.map(|v| format!("{k}={v}")))
            .collect();
        if parts.is_empty() {
            "none".into()
        } else {
            parts.join(" ")
        }
    }
}

/// Moves `prev` toward `target` by at most the allowed rates over `dt`.
pub fn rate_limit(prev: f64, target: f64, up: Option<f64>, down: Option<f64>, dt: f64) -> f64 {
    let hi = up.map_or(f64::INFINITY, |r| prev + r * dt);
    let lo = down.map_or(f64::NEG_INFINITY, |r| prev + r * dt);
    target.clamp(lo, hi)
}

/// Largest tractive force at the wheels at speed `v_mps`, N, and the CVT ratio that gives it:
/// engine full load plus (when `with_isa`) the ISA's maximum within the battery limits at `soc`,
/// at the best of `n` CVT ratios; through the locked converter where the locked crankshaft speed
/// is at or above idle, through the open converter (the pump speed where its torque meets what
/// engine and ISA give) below. No traction limit (the seed's dynamic model has none).
pub fn max_wheel_force_at(
    qs: &Vehicle,
    v_mps: f64,
    with_isa: bool,
    soc: f64,
    n: u32,
) -> (f64, f64) {
    let e = &qs.engine;
    let (p_lo, p_hi) = battery_power_limits(&qs.battery, soc);
    let crank_max = |w: f64| {
        let isa = if with_isa {
            isa_torque_limits(&qs.isa, w, p_lo, p_hi).1
        } else {
            0.0
        };
        engine_max_torque(e, w.clamp(e.omega_idle, e.omega_max)) + isa
    };
    let fd = &qs.final_drive;
    let radius = qs.road.wheel_radius_m;
    let tc = &qs.torque_converter;
    let mut best = (0.0_f64, qs.cvt.ratio_max);
    for i in 0..n.max(1) {
        let r = cvt_ratio_grid(qs.cvt.ratio_min, qs.cvt.ratio_max, n.max(1), i);
        let w_t = r * fd.ratio * v_mps.max(0.0) / radius;
        let w_lock = w_t + tc.slip_radps;
        let t_turbine = if w_lock > e.omega_max {
            continue;
        } else if w_lock >= e.omega_idle {
            crank_max(w_lock).min(tc.clutch_max_torque_nm)
        } else {
            // Open converter: bisection for T_p(ω_p, ω_t) = T_max(ω_p).
            let g = |wp: f64| torque_converter_open_torques(tc, wp, w_t).0 - crank_max(wp);
            let (mut lo, mut hi) = (e.omega_idle.max(w_t), e.omega_max);
            let wp = if g(hi) <= 0.0 {
                hi
            } else if g(lo) >= 0.0 {
                lo
            } else {
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    if g(mid) > 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                0.5 * (lo + hi)
            };
            torque_converter_open_torques(tc, wp, w_t).1
        };
        let t_w = final_drive_output_torque(fd, cvt_secondary_torque(&qs.cvt, r, t_turbine));
        if t_w / radius > best.0 {
            best = (t_w / radius, r);
        }
    }
    best
}

/// The force of [`max_wheel_force_at`], N.
pub fn max_wheel_force(qs: &Vehicle, v_mps: f64, with_isa: bool, soc: f64, n: u32) -> f64 {
    max_wheel_force_at(qs, v_mps, with_isa, soc, n).0
}

/// What the supervisor sees each control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    pub time_s: f64,
    /// Pedal, –.
    pub pedal: f64,
    /// Vehicle speed, m/s.
    pub speed_mps: f64,
    /// Vehicle acceleration (low-passed), m/s².
    pub accel_mps2: f64,
    pub soc: f64,
    /// Crankshaft speed, rad/s.
    pub omega_crank: f64,
    /// Present CVT ratio, –.
    pub ratio: f64,
    /// The engine is firing.
    pub engine_running: bool,
    /// The ISA may be used (a manoeuvre may switch it off).
    pub isa_enabled: bool,
    /// Parked with the key off (FTP-75 soak).
    pub key_off: bool,
    pub grade: f64,
    /// Index of the cycle step this time falls in (for the controllers' interface).
    pub step: usize,
}

/// The requests of one control period: the model's six inputs and what led to them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Requests {
    pub air_kg_s: f64,
    pub isa_torque_nm: f64,
    pub ratio: f64,
    pub brake_torque_nm: f64,
    pub lockup: bool,
    pub neutral: bool,
    pub engine_on: bool,
    pub fuel_cut: bool,
    /// Engine torque the ECU aims at, N·m.
    pub engine_torque_nm: f64,
    /// Tractive force asked of the drivetrain, N.
    pub force_n: f64,
    /// The controller's state name.
    pub mode: &'static str,
}

/// Speed step of the F_max tables, m/s.
const FMAX_DV: f64 = 0.25;

/// The supervisor's memory: the controller, the F_max tables and the last requests.
pub struct Supervisor {
    ctrl: Box<dyn Controller>,
    params: SupervisorParams,
    limits: RateLimits,
    fmax_with_isa: Vec<(f64, f64)>,
    fmax_engine: Vec<(f64, f64)>,
    prev: Option<Requests>,
    /// The quasi-static vehicle with its ISA switched off (peak power 0), for the controllers
    /// while a manoeuvre disables the ISA: they then plan for the engine alone.
    qs_without_isa: Vehicle,
    /// The engine command in force and since when.
    engine: EngineHold,
}

/// The controller interface in one place (it is the part of the quasi-static API this module
/// depends on).
fn controller_reset(c: &mut dyn Controller, v: &Vehicle, cycle: &Cycle) {
    c.reset(v, cycle);
}

fn controller_decide(
    c: &mut dyn Controller,
    v: &Vehicle,
    step: usize,
    d: &Demand,
    soc: f64,
) -> (Decision, &'static str) {
    let ch = c.decide(v, step, d, soc);
    (ch.decision, ch.mode)
}

impl Supervisor {
    /// A supervisor around `ctrl` for `v`; `cycle` is what the controller is told it runs
    /// (the manoeuvre's speed command for a manoeuvre).
    pub fn new(
        v: &DynVehicle,
        mut ctrl: Box<dyn Controller>,
        cycle: &Cycle,
        params: SupervisorParams,
        limits: RateLimits,
    ) -> Supervisor {
        controller_reset(ctrl.as_mut(), &v.qs, cycle);
        let qs = &v.qs;
        let v_max = qs.engine.omega_max * qs.road.wheel_radius_m
            / (qs.cvt.ratio_min * qs.final_drive.ratio);
        let n = (v_max / FMAX_DV).ceil() as usize + 2;
        let soc = qs.battery.soc_initial;
        let table = |with_isa: bool| -> Vec<(f64, f64)> {
            (0..n)
                .map(|i| {
                    max_wheel_force_at(qs, i as f64 * FMAX_DV, with_isa, soc, params.fmax_ratios)
                })
                .collect()
        };
        let mut qs_without_isa = qs.clone();
        qs_without_isa.isa.peak_power_w = 0.0;
        Supervisor {
            fmax_with_isa: table(true),
            fmax_engine: table(false),
            ctrl,
            params,
            limits,
            prev: None,
            qs_without_isa,
            engine: EngineHold {
                on: false,
                since_s: f64::NEG_INFINITY,
            },
        }
    }

    /// The requests in force before the first control period (the rate limits start from them).
    pub fn start_from(&mut self, r: Requests) {
        self.prev = Some(r);
        self.engine.on = r.engine_on;
    }

    /// F_max at speed `v`, N, and the CVT ratio that gives it (linear interpolation in the
    /// table).
    pub fn max_force_at(&self, v: f64, with_isa: bool) -> (f64, f64) {
        let t = if with_isa {
            &self.fmax_with_isa
        } else {
            &self.fmax_engine
        };
        let x = (v.max(0.0) / FMAX_DV).min((t.len() - 2) as f64);
        let i = x.floor() as usize;
        let w = x - i as f64;
        (
            t[i].0 * (1.0 - w) + t[i + 1].0 * w,
            t[i].1 * (1.0 - w) + t[i + 1].1 * w,
        )
    }

    /// F_max at speed `v`, N.
    pub fn max_force(&self, v: f64, with_isa: bool) -> f64 {
        self.max_force_at(v, with_isa).0
    }

    /// The force full accelerator pedal asks for at `v`, N.
    pub fn pedal_force_scale(&self, v: f64, with_isa: bool) -> f64 {
        self.params.pedal_force_headroom * self.max_force(v, with_isa).max(1.0)
    }

    /// The requests for one control period of length `dt`.
    pub fn update(&mut self, v: &DynVehicle, o: &Observation, dt: f64) -> Requests {
        let brake_max = v.brake.max_torque_nm;
        let target = if o.key_off {
            Requests {
                air_kg_s: 0.0,
                isa_torque_nm: 0.0,
                ratio: o.ratio,
                brake_torque_nm: brake_max * 0.3,
                lockup: false,
                neutral: true,
                engine_on: false,
                fuel_cut: false,
                engine_torque_nm: 0.0,
                force_n: 0.0,
                mode: "key-off",
            }
        } else {
            self.decide(v, o, dt)
        };
        let lim = &self.limits;
        let r = match self.prev {
            None => target,
            Some(p) => Requests {
                air_kg_s: rate_limit(
                    p.air_kg_s,
                    target.air_kg_s,
                    lim.air_rate_max_kg_s2,
                    lim.air_rate_min_kg_s2,
                    dt,
                ),
                isa_torque_nm: rate_limit(
                    p.isa_torque_nm,
                    target.isa_torque_nm,
                    lim.isa_rate_max_nm_s,
                    lim.isa_rate_min_nm_s,
                    dt,
                ),
                brake_torque_nm: rate_limit(
                    p.brake_torque_nm,
                    target.brake_torque_nm,
                    lim.brake_rate_max_nm_s,
                    lim.brake_rate_min_nm_s,
                    dt,
                ),
                ratio: rate_limit(
                    p.ratio,
                    target.ratio,
                    lim.cvt_rate_max_per_s,
                    lim.cvt_rate_min_per_s,
                    dt,
                ),
                ..target
            },
        };
        self.prev = Some(r);
        r
    }

    /// The requests of one control period before the rate limits: the pedal as a demand
    /// ([`Supervisor::demand`]), the controller's decision held to the engine's minimum on/off
    /// times ([`EngineHold`]) and applied at the present CVT ratio ([`Applied`]), then the
    /// engine and ISA targets, the CVT ratio, the brakes, neutral and lockup, the ISA as the
    /// starter and the ECU's air request.
    fn decide(&mut self, v: &DynVehicle, o: &Observation, dt: f64) -> Requests {
        let qs = if o.isa_enabled {
            &v.qs
        } else {
            &self.qs_without_isa
        };
        let brake_max = v.brake.max_torque_nm;
        let (force, demand) = self.demand(qs, o, brake_max, dt);
        let (dec, mode) = controller_decide(self.ctrl.as_mut(), qs, o.step, &demand, o.soc);
        let dec = self.engine.hold(&self.params, qs, o, &demand, dec);
        let ap = Applied::new(qs, o, &demand, &dec);
        let (saturated, engine_target, isa_target) = drive_targets(qs, o, force, &ap);
        let ratio = self.ratio_request(v, qs, o, &demand, &ap, saturated);
        let engine_on = dec.engine_on;
        let dl = self.driveline(qs, force, &demand, &ap, engine_on, brake_max);
        let isa_target = with_starter(qs, o, engine_on, dl.neutral, isa_target);
        let ecu = ecu(v, &qs.engine, o, engine_on, &dl, engine_target);
        Requests {
            air_kg_s: ecu.air_kg_s,
            isa_torque_nm: if o.isa_enabled { isa_target } else { 0.0 },
            ratio,
            brake_torque_nm: dl.brake_nm,
            lockup: dl.lockup,
            neutral: dl.neutral,
            engine_on,
            fuel_cut: ecu.fuel_cut,
            engine_torque_nm: ecu.torque_nm,
            force_n: force,
            mode,
        }
    }

    /// The pedal as a tractive-force request at the wheels, N (u·F_max for the accelerator,
    /// u·T_brk,max/R for the brake), and the demand the controllers are told: a cycle step at the
    /// present speed, at `launch_speed_mps` when a positive request starts the vehicle from rest.
    fn demand(&self, qs: &Vehicle, o: &Observation, brake_max: f64, dt: f64) -> (f64, Demand) {
        let road = &qs.road;
        let radius = road.wheel_radius_m;
        let force = if o.pedal >= 0.0 {
            o.pedal * self.pedal_force_scale(o.speed_mps, o.isa_enabled)
        } else {
            o.pedal * brake_max / radius
        };
        let moving = o.speed_mps > 1e-3;
        let speed = if force > 0.0 {
            o.speed_mps.max(self.params.launch_speed_mps)
        } else if moving {
            o.speed_mps
        } else {
            0.0
        };
        let demand = Demand {
            dt_s: dt,
            speed_mps: speed,
            accel_mps2: (force - road_resistance_force(road, speed, o.grade)) / road.mass_kg,
            grade: o.grade,
            force_n: force,
            omega_wheel: speed / radius,
            torque_wheel: force * radius,
        };
        (force, demand)
    }

    /// The CVT ratio request: the controller's ratio — unless the present one does as well (no
    /// more fuel, no more battery power, no more unmet torque, within `ratio_hold_tolerance`),
    /// which keeps the transmission from hunting between ratios that tie (fuel cut, idle). At
    /// full demand (`saturated`) the ratio of the largest force instead (the seed: "the CVT ratio
    /// is set to maintain constant maximum power from the engine during acceleration"), so that
    /// the ratio does not chase each instant's quasi-static optimum; it then holds an engine
    /// speed, so it follows r·V = const and is asked for ahead of the transmission's lag by
    /// τ_cvt·dr/dt = −τ_cvt·r·a/V. Never a ratio that over-speeds the engine.
    fn ratio_request(
        &self,
        v: &DynVehicle,
        qs: &Vehicle,
        o: &Observation,
        demand: &Demand,
        ap: &Applied,
        saturated: bool,
    ) -> f64 {
        let (out, planned) = (&ap.out, &ap.planned);
        let e = &qs.engine;
        let speed = demand.speed_mps;
        let tol = self.params.ratio_hold_tolerance;
        let as_good = out.feasible == planned.feasible
            && out.torque_unmet <= planned.torque_unmet + 1e-3
            && out.fuel_rate <= planned.fuel_rate * (1.0 + tol) + 1e-7
            && out.power_battery
                <= planned.power_battery + tol * planned.power_battery.abs() + 50.0;
        let mut ratio = if saturated {
            self.max_force_at(o.speed_mps, o.isa_enabled).1
        } else if as_good {
            ap.ratio_now
        } else {
            ap.decision.ratio
        };
        if speed > 0.0 {
            let r_redline = ((1.0 - self.params.redline_margin) * e.omega_max
                - qs.torque_converter.slip_radps)
                * qs.road.wheel_radius_m
                / (qs.final_drive.ratio * speed);
            ratio = ratio.min(r_redline);
            if saturated
                && speed > 5.0
                && out.tc_state == TcState::Locked
                && ratio < qs.cvt.ratio_max * (1.0 - 1e-6)
            {
                let lead = (v.cvt_tau * o.accel_mps2 / speed).clamp(0.0, 0.3);
                ratio *= 1.0 - lead;
            }
        }
        ratio.clamp(qs.cvt.ratio_min, qs.cvt.ratio_max)
    }

    /// Brakes, neutral, lockup and fuel cut from the step at the present ratio.
    ///
    /// The friction brakes take what the pedal asks at standstill and, moving, what the step
    /// leaves to them: the quasi-static step gives the ISA at most the brake-blending share β of
    /// a braking request ([`crate::model::isa::isa_step_torque`], `docs/model.md` §5), so the
    /// brakes take the rest, (1 − β) of it where the ISA is within its limits.
    ///
    /// Neutral where the quasi-static model disengages the converter: a running engine at
    /// standstill, or coasting/braking below the lockup speed (it idles, `docs/model.md` §3).
    /// Lockup where the quasi-static model locks, held down to `lockup_hysteresis_radps` below
    /// idle once engaged; a hybrid stopped with its engine off keeps the clutch engaged.
    fn driveline(
        &self,
        qs: &Vehicle,
        force: f64,
        demand: &Demand,
        ap: &Applied,
        engine_on: bool,
        brake_max: f64,
    ) -> Driveline {
        let out = &ap.out;
        let e = &qs.engine;
        let radius = qs.road.wheel_radius_m;
        let standstill = demand.speed_mps <= 0.0;
        let brake_nm = if standstill {
            (-force * radius).max(0.0).min(brake_max)
        } else {
            (-out.torque_brake).clamp(0.0, brake_max)
        };
        let neutral = engine_on && (standstill || out.tc_state == TcState::Disengaged);
        let w_lock = ap.ratio_now * qs.final_drive.ratio * demand.speed_mps / radius
            + qs.torque_converter.slip_radps;
        let was_locked = self.prev.is_some_and(|p| p.lockup);
        let lockup = !neutral
            && (out.tc_state == TcState::Locked
                || (standstill && !engine_on)
                || (was_locked && w_lock >= e.omega_idle - self.params.lockup_hysteresis_radps));
        Driveline {
            brake_nm,
            neutral,
            lockup,
            fuel_cut: engine_on && !standstill && out.fuel_rate <= 0.0,
        }
    }
}

/// The engine command in force and since when: the engine keeps each on/off state for a
/// minimum time.
struct EngineHold {
    on: bool,
    since_s: f64,
}

impl EngineHold {
    /// The decision `dec` with the engine held in its state for `engine_min_on_s` /
    /// `engine_min_off_s` (the quasi-static controllers decide afresh every period and would
    /// start and stop the engine on every ripple of the pedal). Exceptions: off at once at
    /// standstill, on at once when the ISA alone falls short.
    fn hold(
        &mut self,
        params: &SupervisorParams,
        qs: &Vehicle,
        o: &Observation,
        demand: &Demand,
        dec: Decision,
    ) -> Decision {
        let want = dec.engine_on;
        let mut on = want;
        if want != self.on && demand.speed_mps > 0.0 {
            let hold = if self.on {
                params.engine_min_on_s
            } else {
                params.engine_min_off_s
            };
            if o.time_s - self.since_s < hold {
                on = self.on;
            }
            if want && !on {
                let alone = Decision {
                    engine_on: false,
                    engine_torque: 0.0,
                    isa_discharge: o.soc > qs.battery.soc_min,
                    ..dec
                };
                let t = vehicle_step(qs, demand, o.soc, &alone);
                if t.torque_unmet > 1e-3 || !t.feasible {
                    on = true;
                }
            }
        }
        if on != self.on {
            self.on = on;
            self.since_s = o.time_s;
        }
        if on == want {
            dec
        } else {
            Decision {
                engine_on: on,
                engine_torque: 0.0,
                isa_discharge: dec.isa_discharge || (!on && o.soc > qs.battery.soc_min),
                ..dec
            }
        }
    }
}

/// The decision at the ratio the CVT has now. The ISA keeps the power it was given (the
/// controller's split), the engine gives the rest of the crankshaft request there.
struct Applied {
    /// The decision as held ([`EngineHold`]).
    decision: Decision,
    /// Its step at the controller's ratio.
    planned: Outcome,
    /// The present CVT ratio within its range, –.
    ratio_now: f64,
    /// The decision moved to `ratio_now`.
    now: Decision,
    /// Its step.
    out: Outcome,
}

impl Applied {
    fn new(qs: &Vehicle, o: &Observation, demand: &Demand, dec: &Decision) -> Applied {
        let ratio_now = o.ratio.clamp(qs.cvt.ratio_min, qs.cvt.ratio_max);
        let planned = vehicle_step(qs, demand, o.soc, dec);
        let cr_now = vehicle_crank_request(qs, demand, ratio_now, dec.engine_on);
        let engine_torque = if dec.engine_on && dec.engine_torque > 0.0 {
            let p_isa = planned.torque_isa * planned.omega_crank;
            let w_now = cr_now.omega_crank.max(1.0);
            (cr_now.torque_crank - p_isa / w_now).max(0.0)
        } else {
            dec.engine_torque
        };
        let now = Decision {
            ratio: ratio_now,
            engine_torque,
            isa_charge: dec.isa_charge && o.isa_enabled,
            isa_discharge: dec.isa_discharge && o.isa_enabled,
            ..*dec
        };
        let out = vehicle_step(qs, demand, o.soc, &now);
        Applied {
            decision: *dec,
            planned,
            ratio_now,
            now,
            out,
        }
    }
}

/// Whether the request is beyond what engine and ISA can give (`saturated`), and the engine and
/// ISA torque targets, N·m: those of the step at the present ratio, or when saturated both at
/// their maximum at the crankshaft speed there is (`docs/model.md` §7), whatever speed the
/// quasi-static converter would have run at.
fn drive_targets(qs: &Vehicle, o: &Observation, force: f64, ap: &Applied) -> (bool, f64, f64) {
    let (out, now) = (&ap.out, &ap.now);
    let e = &qs.engine;
    let saturated = force > 0.0 && (out.torque_unmet > 1e-3 || !out.feasible);
    if !saturated {
        return (false, out.torque_engine, out.torque_isa);
    }
    let w_sat = o.omega_crank.clamp(e.omega_idle, e.omega_max);
    let (p_lo, p_hi) = battery_power_limits(&qs.battery, o.soc);
    let isa = if now.isa_discharge {
        isa_torque_limits(&qs.isa, w_sat, p_lo, p_hi).1
    } else {
        out.torque_isa.max(0.0)
    };
    let eng = if ap.decision.engine_on {
        engine_max_torque(e, w_sat)
    } else {
        0.0
    };
    (true, eng, isa)
}

/// Brakes, neutral, lockup and fuel cut of one control period ([`Supervisor::driveline`]).
struct Driveline {
    /// Friction-brake torque request (≥ 0), N·m.
    brake_nm: f64,
    neutral: bool,
    lockup: bool,
    /// The quasi-static engine is cut off (moving, no fuel).
    fuel_cut: bool,
}

/// The ISA is the starter: an engine commanded on is cranked with the ISA's full torque until
/// it fires and, in neutral, until it has reached idle.
fn with_starter(
    qs: &Vehicle,
    o: &Observation,
    engine_on: bool,
    neutral: bool,
    isa_target: f64,
) -> f64 {
    let e = &qs.engine;
    let cranking = !o.engine_running || (neutral && o.omega_crank < e.omega_idle);
    if engine_on && cranking && qs.isa.present() {
        isa_target.max(crate::model::isa::isa_max_torque(
            &qs.isa,
            o.omega_crank.max(0.0),
        ))
    } else {
        isa_target
    }
}

/// What the ECU asks of the engine in one control period.
struct Ecu {
    /// Torque target, N·m.
    torque_nm: f64,
    fuel_cut: bool,
    /// Air-flow request, kg/s.
    air_kg_s: f64,
}

/// The ECU: the torque target with the idle governor (in neutral it holds idle both ways;
/// driving it only lifts the engine), at least the engine's fuel-cut torque; fuel cut where the
/// quasi-static engine is cut off and the target gives no torque; the air request for the
/// target at the present crankshaft speed.
fn ecu(
    v: &DynVehicle,
    e: &Engine,
    o: &Observation,
    engine_on: bool,
    dl: &Driveline,
    engine_target: f64,
) -> Ecu {
    let w = o.omega_crank;
    let mut t_e = if dl.neutral { 0.0 } else { engine_target };
    if engine_on && o.engine_running {
        let err = e.omega_idle - w;
        if dl.neutral || err > 0.0 {
            t_e += v.engine.idle_gain * err;
        }
    }
    let t_e = t_e.max(engine_min_torque(e, w.max(e.omega_idle)));
    let cut = dl.fuel_cut && t_e <= 0.0;
    let air = if !engine_on || cut {
        0.0
    } else {
        air_request_for_torque(&v.engine, w, t_e.max(0.0))
    };
    Ecu {
        torque_nm: t_e,
        fuel_cut: cut,
        air_kg_s: air,
    }
}

impl SupervisorParams {
    /// The range of each `[dynamic.supervisor]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "dynamic.supervisor.control_period_s",
                self.control_period_s,
                Range::Positive,
            ),
            (
                "dynamic.supervisor.pedal_force_headroom",
                self.pedal_force_headroom,
                Range::Positive,
            ),
            (
                "dynamic.supervisor.launch_speed_mps",
                self.launch_speed_mps,
                Range::Positive,
            ),
            (
                "dynamic.supervisor.redline_margin",
                self.redline_margin,
                Range::UnitInterval,
            ),
            (
                "dynamic.supervisor.ratio_hold_tolerance",
                self.ratio_hold_tolerance,
                Range::NonNegative,
            ),
            (
                "dynamic.supervisor.lockup_hysteresis_radps",
                self.lockup_hysteresis_radps,
                Range::NonNegative,
            ),
            (
                "dynamic.supervisor.engine_min_on_s",
                self.engine_min_on_s,
                Range::NonNegative,
            ),
            (
                "dynamic.supervisor.engine_min_off_s",
                self.engine_min_off_s,
                Range::NonNegative,
            ),
            (
                "dynamic.supervisor.fmax_ratios",
                f64::from(self.fmax_ratios),
                Range::Positive,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Design;

    #[test]
    fn limits_parse_and_reject_bad_input() {
        let mut l = RateLimits::default();
        l.parse_assignment("air_rate_max_kg_s2=0.01").unwrap();
        l.parse_assignment("isa_rate_min_nm_s = -50").unwrap();
        assert_eq!(l.air_rate_max_kg_s2, Some(0.01));
        assert_eq!(l.isa_rate_min_nm_s, Some(-50.0));
        let e = l
            .parse_assignment("air_rate_max_kg_s2")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("malformed") && e.contains("air_rate_max_kg_s2"),
            "{e}"
        );
        let e = l.parse_assignment("foo=1").unwrap_err().to_string();
        assert!(e.contains("unknown limit `foo`") && e.contains("1"), "{e}");
        let e = l
            .parse_assignment("brake_rate_max_nm_s=-5")
            .unwrap_err()
            .to_string();
        assert!(e.contains("brake_rate_max_nm_s") && e.contains("-5"), "{e}");
        let e = l
            .parse_assignment("cvt_rate_min_per_s=0.1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("cvt_rate_min_per_s") && e.contains("0.1"), "{e}");
        let e = l
            .parse_assignment("cvt_rate_min_per_s=abc")
            .unwrap_err()
            .to_string();
        assert!(e.contains("cvt_rate_min_per_s") && e.contains("abc"), "{e}");
    }

    #[test]
    fn rate_limiter() {
        assert_eq!(rate_limit(0.0, 1.0, Some(10.0), None, 0.01), 0.1);
        assert_eq!(rate_limit(1.0, 0.0, Some(10.0), None, 0.01), 0.0);
        assert_eq!(rate_limit(1.0, 0.0, None, Some(-5.0), 0.01), 0.95);
        assert_eq!(rate_limit(1.0, 1.02, Some(10.0), Some(-5.0), 0.01), 1.02);
    }

    #[test]
    fn max_force_matches_a_hand_computed_locked_point() {
        // At 30 m/s with the ISA off the best locked ratio puts the engine near its power peak:
        // F ≈ P_max·η_cvt·η_fd/V. P_max of the Willans full-load curve ≈ 119 kW (6000 rev/min),
        // but a ratio grid of 40 may land slightly off the peak: within 2 %.
        let qs = Design::baseline().vehicle();
        let f = max_wheel_force(&qs, 30.0, false, 0.7, 400);
        let w = 6000.0 * std::f64::consts::PI / 30.0;
        let p = engine_max_torque(&qs.engine, w) * w;
        let expect = p * 0.85 * 0.95 / 30.0;
        assert!((f / expect - 1.0).abs() < 0.02, "{f} vs {expect}");
        // The ISA adds at most its 30 kW through the same efficiencies.
        let f_isa = max_wheel_force(&qs, 30.0, true, 0.7, 400);
        assert!(f_isa > f && f_isa <= f + 30e3 * 0.85 * 0.95 / 30.0 + 1.0);
    }
}
