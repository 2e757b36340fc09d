//! One design through one manoeuvre or drive cycle in the dynamic model: the fixed-step time
//! march (driver and supervisor every control period, the model by RK4 at the integrator step),
//! the per-step trace, and the summary with fuel, performance and driveability metrics.
//!
//! `docs/model.md` §10.1 (integrator, states) and §8 (the metrics it reports).
//!
//! **Integrator.** Classical fourth-order Runge–Kutta at a fixed step of 1 ms (baseline). The
//! fastest dynamics are the ISA's 10 ms time constant, the minimum-slip controller's 50 ms and
//! the driveline's resonances below 10 Hz (≤ 63 rad/s): h·|λ| ≤ 0.1, far inside RK4's stability
//! region, and the tests show the results unchanged when the step is halved. Driver, supervisor
//! and requests are held over each 10 ms control period; the converter's mode, the engine's
//! firing and the slip direction change between steps.

use serde::{Deserialize, Serialize};

use crate::control::{self, ControllerKind};
use crate::design::Design;
use crate::error::{HevxError, Result};
use crate::eval::sim::{l_per_100km, mpg};
use crate::io::trace::{ColumnData, Table};
use crate::model::road::road_resistance_force;
use crate::units::{mph_to_mps, mps_to_mph};

use super::engine::{air_request_for_torque, cylinder_air_flow};
use super::manoeuvre::{CommandCursor, Kind, Scenario};
use super::metrics::{
    jerk, jerk_spikes, tip_in, Filter, JerkSpike, TipIn, Vibration, VibrationAccumulator, Weighting,
};
use super::supervisor::{Observation, RateLimits, Requests, Supervisor};
use super::torque_converter::{tc_clutch_capacity, TcMode};
use super::vehicle::{ix, rk4_step, slip_target, AirHistory, Discrete, DynVehicle, Inputs};
use super::DynamicParams;
use crate::check::Range;
use crate::dynamic::driver::Driver;

/// `[dynamic.integrator]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorParams {
    /// Fixed RK4 step, s. Baseline 0.001 (module docs).
    pub step_s: f64,
    /// Period of the jerk difference and of the 100 Hz record, s. Baseline 0.01.
    pub jerk_period_s: f64,
    /// Period of the trace rows, s. Baseline 0.01.
    pub trace_period_s: f64,
    /// MTVV integration time, s. Baseline 1 (ISO 2631-1).
    pub mtvv_window_s: f64,
    /// Clutch torque against the slip direction that flips it, N·m. Baseline 5 (assumed).
    pub slip_flip_torque_nm: f64,
}

impl Default for IntegratorParams {
    fn default() -> Self {
        IntegratorParams {
            step_s: 0.001,
            jerk_period_s: 0.01,
            trace_period_s: 0.01,
            mtvv_window_s: 1.0,
            slip_flip_torque_nm: 5.0,
        }
    }
}

/// How to run a scenario.
#[derive(Debug, Clone)]
pub struct DriveOptions {
    /// A causal quasi-static controller: one of [`DRIVE_CONTROLLERS`].
    pub controller: ControllerKind,
    pub limits: RateLimits,
    /// The weighting of the headline RMS/VDV/MTVV.
    pub weighting: Weighting,
    pub keep_trace: bool,
}

impl Default for DriveOptions {
    fn default() -> Self {
        DriveOptions {
            controller: ControllerKind::Rules,
            limits: RateLimits::default(),
            weighting: Weighting::Wd,
            keep_trace: false,
        }
    }
}

/// Controllers that can run at the supervisor's control rate.
pub const DRIVE_CONTROLLERS: [ControllerKind; 2] =
    [ControllerKind::EngineOnly, ControllerKind::Rules];

/// One trace row (at the trace period).
#[derive(Debug, Clone, Serialize)]
pub struct DynTraceRow {
    pub time_s: f64,
    pub speed_cmd_mps: f64,
    pub speed_mps: f64,
    pub distance_m: f64,
    pub grade: f64,
    pub accel_m_s2: f64,
    pub jerk_m_s3: f64,
    pub accel_wd_m_s2: f64,
    pub accel_bp_m_s2: f64,
    pub pedal: f64,
    pub mode: &'static str,
    pub engine_on: bool,
    pub engine_running: bool,
    pub crank_speed_radps: f64,
    pub engine_torque_req_nm: f64,
    pub engine_torque_nm: f64,
    pub air_req_kg_s: f64,
    pub air_throttle_kg_s: f64,
    pub air_cyl_kg_s: f64,
    pub manifold_pressure_pa: f64,
    pub fuel_rate_kg_s: f64,
    pub isa_torque_req_nm: f64,
    pub isa_torque_nm: f64,
    pub tc_mode: TcMode,
    pub lockup_engagement: f64,
    pub slip_radps: f64,
    pub clutch_torque_nm: f64,
    pub pump_torque_nm: f64,
    pub turbine_torque_nm: f64,
    pub cvt_ratio_req: f64,
    pub cvt_ratio: f64,
    pub cvt_secondary_speed_radps: f64,
    pub cvt_primary_torque_nm: f64,
    pub driveshaft_torque_nm: f64,
    pub brake_torque_req_nm: f64,
    pub brake_torque_nm: f64,
    pub soc: f64,
    pub battery_power_w: f64,
}

/// The summary of one run: fuel, performance and driveability.
#[derive(Debug, Clone, Serialize)]
pub struct DriveSummary {
    pub design: String,
    pub scenario: String,
    pub controller: ControllerKind,
    /// Rate limits in force ("none" for the baseline).
    pub limits: String,
    pub step_s: f64,
    pub duration_s: f64,
    pub distance_m: f64,
    pub fuel_kg: f64,
    pub fuel_l: f64,
    pub mpg: Option<f64>,
    pub l_per_100km: f64,
    pub soc_initial: f64,
    pub soc_final: f64,
    /// ∫P_b dt at the terminals, J (> 0 discharged).
    pub battery_delta_e_j: f64,
    /// ∫U_o·I dt, the change of stored energy, J (> 0: the battery ended emptier).
    pub battery_internal_j: f64,
    /// Fuel plus the stored-energy change over 0.27·H_v (`docs/model.md` §8, seed eq 3.2; as the
    /// quasi-static summary computes it), kg.
    pub fuel_soc_corrected_kg: f64,
    pub mpg_soc_corrected: Option<f64>,
    pub engine_starts: u32,
    /// Speed error while the driver follows the command, m/s.
    pub speed_error_rms_mps: f64,
    pub speed_error_max_mps: f64,
    pub accel_0_60_s: Option<f64>,
    pub accel_30_50_s: Option<f64>,
    pub accel_50_70_s: Option<f64>,
    pub top_speed_mps: f64,
    pub top_speed_mph: f64,
    /// From the start of braking to standstill (hard acceleration), m.
    pub stopping_distance_m: Option<f64>,
    /// From 60 mph to standstill in the same stop, m.
    pub stopping_60_0_m: Option<f64>,
    /// Grade at which 55 mph can no longer be held (1 mph lost), % (gradeability).
    pub gradeability_55mph_pct: Option<f64>,
    pub accel_peak_m_s2: f64,
    pub accel_peak_g: f64,
    pub decel_peak_m_s2: f64,
    pub decel_peak_g: f64,
    pub jerk_max_m_s3: f64,
    pub jerk_max_time_s: f64,
    pub jerk_min_m_s3: f64,
    pub jerk_min_time_s: f64,
    /// Largest jerk spikes (|j| ≥ 2 m/s³, 0.5 s apart), in time order.
    pub jerk_spikes: Vec<JerkSpike>,
    /// The weighting of the three headline values below.
    pub weighting: Weighting,
    pub rms_m_s2: f64,
    pub vdv_m_s1_75: f64,
    pub mtvv_m_s2: f64,
    /// ISO 2631-1 Wd values.
    pub wd: Vibration,
    /// The seed's 1–32 Hz band-pass values.
    pub band_pass: Vibration,
    /// RMS of the unweighted acceleration, m/s² (for MTVV/RMS, seed §3.4.2).
    pub unweighted_rms_m_s2: f64,
    pub tip_in: Option<TipIn>,
    /// When the ISA was switched off (hard acceleration), s, with the speed and CVT ratio then.
    pub isa_cut_time_s: Option<f64>,
    pub isa_cut_speed_mps: Option<f64>,
    pub isa_cut_ratio: Option<f64>,
}

/// The 100 Hz record every run keeps (performance metrics are read from it).
#[derive(Debug, Clone, Default)]
pub struct Record {
    pub time_s: Vec<f64>,
    pub speed_mps: Vec<f64>,
    pub distance_m: Vec<f64>,
    pub accel_m_s2: Vec<f64>,
    pub grade: Vec<f64>,
    pub speed_cmd_mps: Vec<f64>,
    pub open_loop: Vec<bool>,
}

/// A run's summary, record and (when asked for) trace.
#[derive(Debug, Clone)]
pub struct DriveResult {
    pub summary: DriveSummary,
    pub record: Record,
    pub trace: Vec<DynTraceRow>,
}

/// Time at which `x` first reaches `level` at or after index `from` (linear interpolation),
/// rising (`up`) or falling.
fn crossing(time: &[f64], x: &[f64], from: usize, level: f64, up: bool) -> Option<(usize, f64)> {
    for k in from.max(1)..x.len() {
        let (a, b) = (x[k - 1], x[k]);
        let hit = if up {
            a < level && b >= level
        } else {
            a > level && b <= level
        };
        if hit {
            let f = (level - a) / (b - a);
            return Some((k, time[k - 1] + f * (time[k] - time[k - 1])));
        }
    }
    None
}

fn index_at(time: &[f64], t: f64) -> usize {
    time.iter().position(|&x| x >= t).unwrap_or(time.len())
}

/// Runs `scenario` for `design` with the dynamic parameters `p`.
pub fn drive(
    design: &Design,
    p: &DynamicParams,
    scenario: &Scenario,
    opts: &DriveOptions,
) -> Result<DriveResult> {
    if !DRIVE_CONTROLLERS.contains(&opts.controller) {
        let known: Vec<&str> = DRIVE_CONTROLLERS.iter().map(|k| k.name()).collect();
        return Err(HevxError::Invalid(format!(
            "controller `{}` cannot drive the dynamic model (it plans over a whole cycle at 1 s \
             steps); use one of: {}",
            opts.controller,
            known.join(", ")
        )));
    }
    p.validate()?;
    opts.limits.validate()?;
    let v = DynVehicle::new(design, p);
    let ctrl = control::build(opts.controller, &design.rules)?;
    let ip = &p.integrator;
    let h = ip.step_s;
    let ctrl_dt = p.supervisor.control_period_s;
    let n_ctrl = ((ctrl_dt / h).round() as usize).max(1);
    let ctrl_dt = n_ctrl as f64 * h;
    let n_jerk = ((ip.jerk_period_s / h).round() as usize).max(1);
    let jerk_dt = n_jerk as f64 * h;
    let n_trace = ((ip.trace_period_s / h).round() as usize).max(1);
    let n_steps = (scenario.duration_s / h).round() as usize;
    let t0 = scenario.start_s();

    // A hybrid starts with its engine off and the lockup clutch engaged; a conventional
    // vehicle, one driven by `engine-only` (whose engine never stops), or a manoeuvre without the
    // ISA (which could not crank it) with the engine idling in neutral.
    let hybrid =
        v.qs.isa.present() && !scenario.isa_off && opts.controller != ControllerKind::EngineOnly;
    let mut s = v.initial_state(!hybrid);
    let mut disc = Discrete {
        tc: if hybrid {
            TcMode::Locked
        } else {
            TcMode::Disengaged
        },
        slip_sign: 1.0,
        running: !hybrid,
        injecting: !hybrid,
    };
    if hybrid {
        s.0[ix::ENGAGE] = 1.0;
    }
    let air0 = if disc.running {
        air_request_for_torque(&v.engine, v.engine.qs.omega_idle, 0.0)
    } else {
        0.0
    };
    let mut history = AirHistory::new((0.25 / h).ceil() as usize + 8, t0, air0);
    let mut driver = Driver::new(p.driver.clone());
    let mut sup = Supervisor::new(
        &v,
        ctrl,
        &scenario.command,
        p.supervisor.clone(),
        opts.limits.clone(),
    );
    let mut cursor = CommandCursor::new();
    let mut cursor_ahead = CommandCursor::new();
    let fs = 1.0 / h;
    let mut f_wd = Filter::iso_wd(fs);
    let mut f_bp = Filter::band_pass_1_32(fs);
    let mut acc_wd = VibrationAccumulator::new(h, ip.mtvv_window_s);
    let mut acc_bp = VibrationAccumulator::new(h, ip.mtvv_window_s);
    let mut acc_raw = VibrationAccumulator::new(h, ip.mtvv_window_s);
    let mut rec = Record::default();
    let mut trace = Vec::new();
    let mut isa_cut = false;
    let mut isa_cut_at: Option<(f64, f64, f64)> = None;
    let mut starts = 0u32;
    let mut pedal = 0.0;
    let mut open_loop = false;
    let mut cmd = cursor.at(&scenario.command, t0);
    let mut req = Requests {
        air_kg_s: air0,
        isa_torque_nm: 0.0,
        ratio: s.0[ix::RATIO],
        brake_torque_nm: 0.0,
        lockup: hybrid,
        neutral: !hybrid,
        engine_on: !hybrid,
        fuel_cut: false,
        engine_torque_nm: 0.0,
        force_n: 0.0,
        mode: "start",
    };
    sup.start_from(req);
    let mut u = Inputs {
        air_req_kg_s: air0,
        isa_torque_req_nm: 0.0,
        ratio_req: s.0[ix::RATIO],
        brake_torque_req_nm: 0.0,
        lockup: hybrid,
        engine_on: !hybrid,
        fuel_cut: false,
        grade: 0.0,
    };
    let road = *v.road();
    let radius = road.wheel_radius_m;
    let mut last_trace_accel: Option<f64> = None;
    // The acceleration the supervisor sees, low-passed (0.2 s) like a measured signal.
    let mut accel_filtered = 0.0;
    let accel_alpha = h / (0.2 + h);
    let cvt_min = v.qs.cvt.ratio_min;
    let cvt_max = v.qs.cvt.ratio_max;

    for k in 0..n_steps {
        let t = t0 + k as f64 * h;
        let x = s.0;
        if k % n_ctrl == 0 {
            cmd = cursor.at(&scenario.command, t);
            let speed = x[ix::V];
            let isa_enabled = scenario.isa_enabled(t, x[ix::POS], isa_cut);
            if !isa_enabled && !isa_cut && scenario.isa_off_after_m.is_some() && !scenario.isa_off {
                isa_cut = true;
                isa_cut_at = Some((t, speed, x[ix::RATIO]));
            }
            if let Some(p) = scenario.pedal_at(t) {
                pedal = p;
                open_loop = true;
            } else {
                open_loop = false;
                let ff =
                    if driver.params.feedforward && (cmd.speed_mps > 0.0 || cmd.accel_mps2 > 0.0) {
                        let f = road.mass_kg * cmd.accel_mps2
                            + road_resistance_force(&road, cmd.speed_mps, cmd.grade);
                        if f >= 0.0 {
                            f / sup.pedal_force_scale(cmd.speed_mps, isa_enabled)
                        } else {
                            f * radius / v.brake.max_torque_nm
                        }
                    } else {
                        0.0
                    };
                pedal = driver.pedal(cmd.speed_mps - speed, ff, ctrl_dt);
                // A stop: the driver holds the brake, and lets go a second before the command
                // moves off.
                let t_ahead = (t + 1.0).min(t0 + scenario.duration_s);
                let ahead = cursor_ahead.at(&scenario.command, t_ahead).speed_mps;
                if cmd.speed_mps <= 0.01 && ahead <= 0.01 && speed < 1.0 {
                    pedal = pedal.min(-p.driver.standstill_brake_pedal);
                }
            }
            let obs = Observation {
                time_s: t,
                pedal,
                speed_mps: speed,
                accel_mps2: accel_filtered,
                soc: x[ix::SOC],
                omega_crank: x[ix::W_E],
                ratio: x[ix::RATIO],
                engine_running: disc.running,
                isa_enabled,
                key_off: cmd.key_off,
                grade: cmd.grade,
                step: cmd.step,
            };
            req = sup.update(&v, &obs, ctrl_dt);
            u = Inputs {
                air_req_kg_s: req.air_kg_s,
                isa_torque_req_nm: req.isa_torque_nm,
                ratio_req: req.ratio.clamp(cvt_min, cvt_max),
                brake_torque_req_nm: req.brake_torque_nm,
                lockup: req.lockup,
                engine_on: req.engine_on,
                fuel_cut: req.fuel_cut,
                grade: cmd.grade,
            };
        }

        // Discrete state: engine firing and injection, converter mode. An engine commanded off
        // stops (declutches) once its air request has reached zero — at once, or at the end of
        // the ramp an air-flow lower rate limit imposes, while the torque follows the air down.
        // In decel fuel cut the throttle closes and the injectors stay on until the cylinders'
        // air has fallen to what gives no torque, so that the torque follows the air path down
        // to the motoring drag instead of stepping to it.
        let w_e = x[ix::W_E];
        let cut_wanted = !u.engine_on || u.fuel_cut;
        if disc.running {
            if w_e < v.engine.omega_stall {
                disc.running = false;
                disc.injecting = false;
            } else if cut_wanted && disc.injecting {
                let air_now = cylinder_air_flow(&v.engine, w_e, x[ix::P_M]);
                if (!u.engine_on && u.air_req_kg_s <= 0.0)
                    || air_now <= air_request_for_torque(&v.engine, w_e, 0.0)
                {
                    disc.injecting = false;
                }
            } else if !cut_wanted && !disc.injecting {
                disc.injecting = true;
            }
            if !u.engine_on && !disc.injecting {
                disc.running = false;
            }
        } else if u.engine_on && w_e >= v.engine.omega_fire {
            disc.running = true;
            disc.injecting = true;
            starts += 1;
        }
        let w_t = x[ix::RATIO] * x[ix::W_S];
        disc.tc = if req.neutral {
            TcMode::Disengaged
        } else if !u.lockup {
            TcMode::Open
        } else if disc.tc == TcMode::Locked {
            TcMode::Locked
        } else {
            // Lock once the slip is within the friction law's smoothing band of its target
            // (the locked solution is then checked against the clutch's capacity).
            let target = slip_target(&v, disc.slip_sign, w_t);
            if (w_e - w_t - target).abs() <= v.tc.smoothing || !disc.running {
                TcMode::Locked
            } else {
                TcMode::Open
            }
        };
        let (mut s_new, mut ev) = rk4_step(&v, &s, &u, &disc, t, h, &history);
        if disc.tc == TcMode::Locked {
            let cap = tc_clutch_capacity(&v.tc, x[ix::ENGAGE]);
            if ev.clutch_torque_nm.abs() > cap + 1e-6 {
                disc.tc = TcMode::Open;
                let r = rk4_step(&v, &s, &u, &disc, t, h, &history);
                s_new = r.0;
                ev = r.1;
            } else if ev.clutch_torque_nm * disc.slip_sign < -ip.slip_flip_torque_nm {
                disc.slip_sign = -disc.slip_sign;
            }
        }

        // Metrics and records at t (the start of the step).
        let a = ev.accel_m_s2;
        accel_filtered += accel_alpha * (a - accel_filtered);
        acc_raw.push(t, a);
        let a_wd = f_wd.process(a);
        let a_bp = f_bp.process(a);
        acc_wd.push(t, a_wd);
        acc_bp.push(t, a_bp);
        if k % n_jerk == 0 {
            rec.time_s.push(t);
            rec.speed_mps.push(x[ix::V]);
            rec.distance_m.push(x[ix::POS]);
            rec.accel_m_s2.push(a);
            rec.grade.push(cmd.grade);
            rec.speed_cmd_mps.push(cmd.speed_mps);
            rec.open_loop.push(open_loop);
        }
        if opts.keep_trace && k % n_trace == 0 {
            let jerk_now = last_trace_accel.map_or(0.0, |a0| (a - a0) / (n_trace as f64 * h));
            last_trace_accel = Some(a);
            trace.push(DynTraceRow {
                time_s: t,
                speed_cmd_mps: cmd.speed_mps,
                speed_mps: x[ix::V],
                distance_m: x[ix::POS],
                grade: cmd.grade,
                accel_m_s2: a,
                jerk_m_s3: jerk_now,
                accel_wd_m_s2: a_wd,
                accel_bp_m_s2: a_bp,
                pedal,
                mode: req.mode,
                engine_on: u.engine_on,
                engine_running: disc.running,
                crank_speed_radps: w_e,
                engine_torque_req_nm: req.engine_torque_nm,
                engine_torque_nm: ev.engine_torque_nm,
                air_req_kg_s: u.air_req_kg_s,
                air_throttle_kg_s: x[ix::M_TH],
                air_cyl_kg_s: ev.air_cyl_kg_s,
                manifold_pressure_pa: x[ix::P_M],
                fuel_rate_kg_s: ev.fuel_rate_kg_s,
                isa_torque_req_nm: u.isa_torque_req_nm,
                isa_torque_nm: ev.isa_torque_nm,
                tc_mode: disc.tc,
                lockup_engagement: x[ix::ENGAGE],
                slip_radps: w_e - w_t,
                clutch_torque_nm: ev.clutch_torque_nm,
                pump_torque_nm: ev.pump_torque_nm,
                turbine_torque_nm: ev.turbine_torque_nm,
                cvt_ratio_req: u.ratio_req,
                cvt_ratio: x[ix::RATIO],
                cvt_secondary_speed_radps: x[ix::W_S],
                cvt_primary_torque_nm: ev.primary_torque_nm,
                driveshaft_torque_nm: ev.shaft_torque_nm,
                brake_torque_req_nm: u.brake_torque_req_nm,
                brake_torque_nm: x[ix::T_BRK],
                soc: x[ix::SOC],
                battery_power_w: ev.battery_power_w,
            });
        }
        s = s_new;
        let air_next = if disc.running {
            cylinder_air_flow(&v.engine, s.0[ix::W_E], s.0[ix::P_M])
        } else {
            0.0
        };
        history.push(t + h, air_next);
    }

    let summary = summarise(
        design,
        &v,
        scenario,
        opts,
        h,
        &s.0,
        &rec,
        jerk_dt,
        (&acc_wd, &acc_bp, &acc_raw),
        starts,
        isa_cut_at,
    );
    Ok(DriveResult {
        summary,
        record: rec,
        trace,
    })
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    design: &Design,
    v: &DynVehicle,
    scenario: &Scenario,
    opts: &DriveOptions,
    h: f64,
    x: &[f64; ix::N],
    rec: &Record,
    jerk_dt: f64,
    acc: (
        &VibrationAccumulator,
        &VibrationAccumulator,
        &VibrationAccumulator,
    ),
    starts: u32,
    isa_cut_at: Option<(f64, f64, f64)>,
) -> DriveSummary {
    let e = &v.engine.qs;
    let duration = scenario.duration_s;
    let distance = x[ix::POS];
    let fuel_kg = x[ix::FUEL];
    let fuel_l = fuel_kg / e.fuel_density_kg_per_l;
    let delta_e = x[ix::E_BATT];
    let stored = x[ix::E_CHEM];
    let corrected = crate::control::verdict::soc_corrected_fuel_kg(fuel_kg, stored, e.lhv_j_per_kg);
    let t = &rec.time_s;
    let vv = &rec.speed_mps;
    let g = v.qs.road.gravity_m_s2;

    // Speed error while the driver follows the command.
    let (mut se2, mut se_max, mut n_se) = (0.0, 0.0_f64, 0usize);
    for (k, &speed) in vv.iter().enumerate() {
        if !rec.open_loop[k] {
            let err = rec.speed_cmd_mps[k] - speed;
            se2 += err * err;
            se_max = se_max.max(err.abs());
            n_se += 1;
        }
    }

    let mut accel_0_60 = None;
    let (mut accel_30_50, mut accel_50_70) = (None, None);
    let (mut stop, mut stop_60) = (None, None);
    let mut gradeability = None;
    let mut tip = None;
    match scenario.kind {
        Kind::HardAccel { brake_start_s } => {
            accel_0_60 = crossing(t, vv, 0, mph_to_mps(60.0), true).map(|c| c.1 - t[0]);
            let kb = index_at(t, brake_start_s);
            if kb < t.len() {
                if let Some(ks) = (kb..t.len()).find(|&k| vv[k] <= 0.0) {
                    stop = Some(rec.distance_m[ks] - rec.distance_m[kb]);
                    if let Some((k60, _)) = crossing(t, vv, kb, mph_to_mps(60.0), false) {
                        stop_60 = Some(rec.distance_m[ks] - rec.distance_m[k60 - 1]);
                    }
                }
            }
        }
        Kind::Passing {
            start_s,
            from_mph,
            to_mph,
        } => {
            let k0 = index_at(t, start_s);
            let dt = crossing(t, vv, k0, mph_to_mps(to_mph), true).map(|c| c.1 - start_s);
            if (from_mph - 30.0).abs() < 1e-9 {
                accel_30_50 = dt;
            } else {
                accel_50_70 = dt;
            }
        }
        Kind::Gradeability {
            grade_start_s,
            speed_mph,
        } => {
            let k0 = index_at(t, grade_start_s);
            gradeability = crossing(t, vv, k0, mph_to_mps(speed_mph - 1.0), false)
                .map(|(k, _)| 100.0 * rec.grade[k]);
        }
        Kind::TipIn { tip_in_s, .. } => {
            tip = tip_in(t, &rec.accel_m_s2, tip_in_s, 4.0);
        }
        Kind::Cycle => {}
    }

    let a = &rec.accel_m_s2;
    let a_max = a.iter().copied().fold(0.0, f64::max);
    let a_min = a.iter().copied().fold(0.0, f64::min);
    let j = jerk(a, jerk_dt);
    let (mut jmax, mut jmax_t, mut jmin, mut jmin_t) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..j.len() {
        if j[k] > jmax {
            jmax = j[k];
            jmax_t = t[k];
        }
        if j[k] < jmin {
            jmin = j[k];
            jmin_t = t[k];
        }
    }
    let spikes = jerk_spikes(t, &j, 2.0, 0.5, 12);
    let (acc_wd, acc_bp, acc_raw) = acc;
    let wd = Vibration::from(acc_wd, duration);
    let bp = Vibration::from(acc_bp, duration);
    let head = match opts.weighting {
        Weighting::Wd => wd,
        Weighting::BandPass => bp,
    };
    let top = vv.iter().copied().fold(0.0, f64::max);
    DriveSummary {
        design: design.label().to_string(),
        scenario: scenario.name.clone(),
        controller: opts.controller,
        limits: opts.limits.label(),
        step_s: h,
        duration_s: duration,
        distance_m: distance,
        fuel_kg,
        fuel_l,
        mpg: mpg(fuel_l, distance),
        l_per_100km: l_per_100km(fuel_l, distance),
        soc_initial: v.qs.battery.soc_initial,
        soc_final: x[ix::SOC],
        battery_delta_e_j: delta_e,
        battery_internal_j: stored,
        fuel_soc_corrected_kg: corrected,
        mpg_soc_corrected: mpg(corrected / e.fuel_density_kg_per_l, distance),
        engine_starts: starts,
        speed_error_rms_mps: if n_se > 0 {
            (se2 / n_se as f64).sqrt()
        } else {
            0.0
        },
        speed_error_max_mps: se_max,
        accel_0_60_s: accel_0_60,
        accel_30_50_s: accel_30_50,
        accel_50_70_s: accel_50_70,
        top_speed_mps: top,
        top_speed_mph: mps_to_mph(top),
        stopping_distance_m: stop,
        stopping_60_0_m: stop_60,
        gradeability_55mph_pct: gradeability,
        accel_peak_m_s2: a_max,
        accel_peak_g: a_max / g,
        decel_peak_m_s2: a_min,
        decel_peak_g: a_min / g,
        jerk_max_m_s3: jmax,
        jerk_max_time_s: jmax_t,
        jerk_min_m_s3: jmin,
        jerk_min_time_s: jmin_t,
        jerk_spikes: spikes,
        weighting: opts.weighting,
        rms_m_s2: head.rms_m_s2,
        vdv_m_s1_75: head.vdv_m_s1_75,
        mtvv_m_s2: head.mtvv_m_s2,
        wd,
        band_pass: bp,
        unweighted_rms_m_s2: acc_raw.rms(),
        tip_in: tip,
        isa_cut_time_s: isa_cut_at.map(|c| c.0),
        isa_cut_speed_mps: isa_cut_at.map(|c| c.1),
        isa_cut_ratio: isa_cut_at.map(|c| c.2),
    }
}

/// The trace as a table (units in the column names; `tc_mode` 0 locked, 1 open, 3 disengaged).
pub fn trace_table(rows: &[DynTraceRow]) -> Table {
    let f = |g: fn(&DynTraceRow) -> f64| ColumnData::F64(rows.iter().map(g).collect());
    let b = |g: fn(&DynTraceRow) -> bool| ColumnData::Bool(rows.iter().map(g).collect());
    Table::named(vec![
        ("time_s", f(|r| r.time_s)),
        ("speed_cmd_mps", f(|r| r.speed_cmd_mps)),
        ("speed_mps", f(|r| r.speed_mps)),
        ("distance_m", f(|r| r.distance_m)),
        ("grade", f(|r| r.grade)),
        ("accel_m_s2", f(|r| r.accel_m_s2)),
        ("jerk_m_s3", f(|r| r.jerk_m_s3)),
        ("accel_wd_m_s2", f(|r| r.accel_wd_m_s2)),
        ("accel_bp_m_s2", f(|r| r.accel_bp_m_s2)),
        ("pedal", f(|r| r.pedal)),
        (
            "mode",
            ColumnData::Str(rows.iter().map(|r| r.mode.to_string()).collect()),
        ),
        ("engine_on", b(|r| r.engine_on)),
        ("engine_running", b(|r| r.engine_running)),
        ("crank_speed_radps", f(|r| r.crank_speed_radps)),
        ("engine_torque_req_nm", f(|r| r.engine_torque_req_nm)),
        ("engine_torque_nm", f(|r| r.engine_torque_nm)),
        ("air_req_kg_s", f(|r| r.air_req_kg_s)),
        ("air_throttle_kg_s", f(|r| r.air_throttle_kg_s)),
        ("air_cyl_kg_s", f(|r| r.air_cyl_kg_s)),
        ("manifold_pressure_pa", f(|r| r.manifold_pressure_pa)),
        ("fuel_rate_kg_s", f(|r| r.fuel_rate_kg_s)),
        ("isa_torque_req_nm", f(|r| r.isa_torque_req_nm)),
        ("isa_torque_nm", f(|r| r.isa_torque_nm)),
        (
            "tc_mode",
            ColumnData::U32(rows.iter().map(|r| r.tc_mode.code()).collect()),
        ),
        ("lockup_engagement", f(|r| r.lockup_engagement)),
        ("slip_radps", f(|r| r.slip_radps)),
        ("clutch_torque_nm", f(|r| r.clutch_torque_nm)),
        ("pump_torque_nm", f(|r| r.pump_torque_nm)),
        ("turbine_torque_nm", f(|r| r.turbine_torque_nm)),
        ("cvt_ratio_req", f(|r| r.cvt_ratio_req)),
        ("cvt_ratio", f(|r| r.cvt_ratio)),
        (
            "cvt_secondary_speed_radps",
            f(|r| r.cvt_secondary_speed_radps),
        ),
        ("cvt_primary_torque_nm", f(|r| r.cvt_primary_torque_nm)),
        ("driveshaft_torque_nm", f(|r| r.driveshaft_torque_nm)),
        ("brake_torque_req_nm", f(|r| r.brake_torque_req_nm)),
        ("brake_torque_nm", f(|r| r.brake_torque_nm)),
        ("soc", f(|r| r.soc)),
        ("battery_power_w", f(|r| r.battery_power_w)),
    ])
}

impl IntegratorParams {
    /// The range of each `[dynamic.integrator]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            ("dynamic.integrator.step_s", self.step_s, Range::Positive),
            (
                "dynamic.integrator.jerk_period_s",
                self.jerk_period_s,
                Range::Positive,
            ),
            (
                "dynamic.integrator.trace_period_s",
                self.trace_period_s,
                Range::Positive,
            ),
            (
                "dynamic.integrator.mtvv_window_s",
                self.mtvv_window_s,
                Range::Positive,
            ),
            (
                "dynamic.integrator.slip_flip_torque_nm",
                self.slip_flip_torque_nm,
                Range::NonNegative,
            ),
        ]
    }
}
