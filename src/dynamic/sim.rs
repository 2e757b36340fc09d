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

use crate::control::ecms_causal::CausalEcms;
use crate::control::{self, ControllerKind};
use crate::design::Design;
use crate::error::{HevxError, Result};
use crate::eval::sim::{l_per_100km, mpg};
use crate::io::trace::{ColumnData, Table};
use crate::model::road::road_resistance_force;
use crate::units::{mph_to_mps, mps_to_mph};

use super::engine::{air_request_for_torque, cylinder_air_flow};
use super::manoeuvre::{Command, CommandCursor, Kind, Scenario};
use super::metrics::{
    jerk, jerk_spikes, tip_in, Filter, JerkSpike, TipIn, Vibration, VibrationAccumulator, Weighting,
};
use super::supervisor::{Observation, RateLimits, Requests, Supervisor};
use super::torque_converter::{tc_clutch_capacity, TcMode};
use super::vehicle::{
    ix, rk4_step, slip_target, AirHistory, Discrete, DynVehicle, Eval, Inputs, State,
};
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
    /// The constant co-state λ of `ecms`, kg; `None`: the quasi-static `ecms` shooting's on the
    /// scenario's command ([`crate::control::ecms_causal`]; [`super::ecms::drive_ecms`] adapts
    /// it until the run is charge-sustaining).
    pub costate_kg: Option<f64>,
}

impl Default for DriveOptions {
    fn default() -> Self {
        DriveOptions {
            controller: ControllerKind::Rules,
            limits: RateLimits::default(),
            weighting: Weighting::Wd,
            keep_trace: false,
            costate_kg: None,
        }
    }
}

/// Controllers that can run at the supervisor's control rate.
pub const DRIVE_CONTROLLERS: [ControllerKind; 3] = [
    ControllerKind::EngineOnly,
    ControllerKind::Rules,
    ControllerKind::Ecms,
];

/// The controller of a dynamic run: `ecms` at the control rate with its co-state, the others
/// as the quasi-static model builds them.
fn drive_controller(design: &Design, opts: &DriveOptions) -> Result<Box<dyn control::Controller>> {
    let opt = control::OptimalParams::default();
    Ok(match (opts.controller, opts.costate_kg) {
        (ControllerKind::Ecms, Some(l)) => Box::new(CausalEcms::with_lambda(opt, l)),
        (ControllerKind::Ecms, None) => Box::new(CausalEcms::new(opt)),
        (k, _) => control::build(k, &design.rules)?,
    })
}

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

/// A run that drove the battery beyond empty or full. The dynamic model has no battery
/// management that would stop the ISA there, so its figures would not be physical: refused,
/// with the limits in force (an ISA-torque lower rate limit can hold the ISA motoring for
/// seconds after the controller asks it to stop).
fn beyond_the_pack(soc: f64, t: f64, opts: &DriveOptions) -> HevxError {
    let what = if soc < 0.0 { "empty" } else { "full" };
    HevxError::Parameter {
        key: "limits".into(),
        value: opts.limits.label(),
        message: format!(
            "the run drove the battery beyond {what} (SOC {soc:.4} at t = {t:.2} s) under {}; \
             the dynamic model has no battery management to stop the ISA there",
            opts.controller
        ),
    }
}

/// Runs `scenario` for `design` with the dynamic parameters `p`; an error where the run
/// drives the battery beyond empty or full ([`beyond_the_pack`]).
pub fn drive(
    design: &Design,
    p: &DynamicParams,
    scenario: &Scenario,
    opts: &DriveOptions,
) -> Result<DriveResult> {
    check_controller(opts.controller)?;
    p.validate()?;
    opts.limits.validate()?;
    let v = DynVehicle::new(design, p);
    let ctrl = drive_controller(design, opts)?;
    let ip = &p.integrator;
    let per = Periods::new(ip, p.supervisor.control_period_s, scenario.duration_s);
    let h = per.step_s;
    let t0 = scenario.start_s();
    let start = Start::new(&v, scenario, opts.controller);
    let mut s = start.state;
    let mut disc = start.discrete;
    let mut history = AirHistory::new((0.25 / h).ceil() as usize + 8, t0, start.air_kg_s);
    let sup = Supervisor::new(
        &v,
        ctrl,
        &scenario.command,
        p.supervisor.clone(),
        opts.limits.clone(),
    );
    let mut ctl = ControlLoop::new(p, sup, scenario, &start, h);
    let mut out = Recorder::new(ip, &per, opts.keep_trace);
    let mut starts = 0u32;

    for k in 0..per.n_steps {
        let t = t0 + k as f64 * h;
        let x = s.0;
        if k % per.n_ctrl == 0 {
            ctl.control_period(&v, scenario, &x, t, disc.running, per.ctrl_dt);
        }
        if update_discrete(&v, &mut disc, &ctl.u, ctl.req.neutral, &x) {
            starts += 1;
        }
        let (s_new, ev) = step_checking_clutch(
            &v,
            &s,
            &ctl.u,
            &mut disc,
            (t, h),
            &history,
            ip.slip_flip_torque_nm,
        );
        // Metrics and records at t (the start of the step).
        ctl.measure_accel(ev.accel_m_s2);
        out.push(
            k,
            &StepView {
                t,
                x: &x,
                ev: &ev,
                disc: &disc,
                ctl: &ctl,
            },
        );
        s = s_new;
        let soc = s.0[ix::SOC];
        if !(0.0..=1.0).contains(&soc) {
            return Err(beyond_the_pack(soc, t + h, opts));
        }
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
        &per,
        &s.0,
        &out,
        starts,
        ctl.isa_cut_at,
    );
    Ok(DriveResult {
        summary,
        record: out.record,
        trace: out.trace,
    })
}

/// Refuses a controller that cannot run at the supervisor's control rate.
fn check_controller(controller: ControllerKind) -> Result<()> {
    if DRIVE_CONTROLLERS.contains(&controller) {
        return Ok(());
    }
    let known: Vec<&str> = DRIVE_CONTROLLERS.iter().map(|k| k.name()).collect();
    Err(HevxError::Parameter {
        key: "controller".into(),
        value: controller.to_string(),
        message: format!(
            "cannot drive the dynamic model (it plans over a whole cycle at 1 s steps); use one \
             of: {}",
            known.join(", ")
        ),
    })
}

/// The periods of a run as whole integrator steps: control, jerk (and the 100 Hz record),
/// trace; and the number of steps.
struct Periods {
    /// Integrator step h, s.
    step_s: f64,
    n_ctrl: usize,
    /// Control period, a whole number of steps, s.
    ctrl_dt: f64,
    n_jerk: usize,
    /// Jerk (and record) period, a whole number of steps, s.
    jerk_dt: f64,
    n_trace: usize,
    n_steps: usize,
}

impl Periods {
    fn new(ip: &IntegratorParams, control_period_s: f64, duration_s: f64) -> Periods {
        let h = ip.step_s;
        let n_ctrl = ((control_period_s / h).round() as usize).max(1);
        let n_jerk = ((ip.jerk_period_s / h).round() as usize).max(1);
        Periods {
            step_s: h,
            n_ctrl,
            ctrl_dt: n_ctrl as f64 * h,
            n_jerk,
            jerk_dt: n_jerk as f64 * h,
            n_trace: ((ip.trace_period_s / h).round() as usize).max(1),
            n_steps: (duration_s / h).round() as usize,
        }
    }
}

/// How a run starts. A hybrid starts with its engine off and the lockup clutch engaged; a
/// conventional vehicle, one driven by `engine-only` (whose engine never stops), or a manoeuvre
/// without the ISA (which could not crank it) with the engine idling in neutral.
struct Start {
    state: State,
    discrete: Discrete,
    hybrid: bool,
    /// The air-flow request in force (idle air for an idling engine), kg/s.
    air_kg_s: f64,
}

impl Start {
    fn new(v: &DynVehicle, scenario: &Scenario, controller: ControllerKind) -> Start {
        let hybrid =
            v.qs.isa.present() && !scenario.isa_off && controller != ControllerKind::EngineOnly;
        let mut state = v.initial_state(!hybrid);
        let discrete = Discrete {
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
            state.0[ix::ENGAGE] = 1.0;
        }
        let air_kg_s = if discrete.running {
            air_request_for_torque(&v.engine, v.engine.qs.omega_idle, 0.0)
        } else {
            0.0
        };
        Start {
            state,
            discrete,
            hybrid,
            air_kg_s,
        }
    }

    /// The requests in force before the first control period (the rate limits start from them).
    fn requests(&self) -> Requests {
        Requests {
            air_kg_s: self.air_kg_s,
            isa_torque_nm: 0.0,
            ratio: self.state.0[ix::RATIO],
            brake_torque_nm: 0.0,
            lockup: self.hybrid,
            neutral: !self.hybrid,
            engine_on: !self.hybrid,
            fuel_cut: false,
            engine_torque_nm: 0.0,
            force_n: 0.0,
            mode: "start",
        }
    }

    /// The model's inputs before the first control period.
    fn inputs(&self) -> Inputs {
        Inputs {
            air_req_kg_s: self.air_kg_s,
            isa_torque_req_nm: 0.0,
            ratio_req: self.state.0[ix::RATIO],
            brake_torque_req_nm: 0.0,
            lockup: self.hybrid,
            engine_on: !self.hybrid,
            fuel_cut: false,
            grade: 0.0,
        }
    }
}

/// The driver and the supervisor with what they hold between control periods: the command,
/// the pedal, the requests and the model's inputs (held over the period), the ISA's cut-off
/// (hard acceleration) and the acceleration the supervisor sees.
struct ControlLoop {
    driver: Driver,
    sup: Supervisor,
    cursor: CommandCursor,
    /// Reads the command a second ahead (the driver's standstill hold).
    cursor_ahead: CommandCursor,
    cmd: Command,
    pedal: f64,
    /// The pedal is the scenario's, not the driver's.
    open_loop: bool,
    req: Requests,
    u: Inputs,
    isa_cut: bool,
    /// When the ISA was switched off, s, with the speed (m/s) and CVT ratio then.
    isa_cut_at: Option<(f64, f64, f64)>,
    /// The acceleration the supervisor sees, low-passed (0.2 s) like a measured signal, m/s².
    accel_filtered: f64,
    accel_alpha: f64,
}

impl ControlLoop {
    fn new(
        p: &DynamicParams,
        mut sup: Supervisor,
        scenario: &Scenario,
        start: &Start,
        h: f64,
    ) -> ControlLoop {
        let mut cursor = CommandCursor::new();
        let cmd = cursor.at(&scenario.command, scenario.start_s());
        let req = start.requests();
        sup.start_from(req);
        ControlLoop {
            driver: Driver::new(p.driver.clone()),
            sup,
            cursor,
            cursor_ahead: CommandCursor::new(),
            cmd,
            pedal: 0.0,
            open_loop: false,
            req,
            u: start.inputs(),
            isa_cut: false,
            isa_cut_at: None,
            accel_filtered: 0.0,
            accel_alpha: h / (0.2 + h),
        }
    }

    /// One control period at `t` from the state `x`: the command, the ISA's cut-off, the
    /// driver's pedal, the supervisor's requests and the inputs they give the model.
    fn control_period(
        &mut self,
        v: &DynVehicle,
        scenario: &Scenario,
        x: &[f64; ix::N],
        t: f64,
        engine_running: bool,
        ctrl_dt: f64,
    ) {
        self.cmd = self.cursor.at(&scenario.command, t);
        let speed = x[ix::V];
        let isa_enabled = scenario.isa_enabled(t, x[ix::POS], self.isa_cut);
        if !isa_enabled && !self.isa_cut && scenario.isa_off_after_m.is_some() && !scenario.isa_off
        {
            self.isa_cut = true;
            self.isa_cut_at = Some((t, speed, x[ix::RATIO]));
        }
        self.drive_pedal(v, scenario, t, speed, isa_enabled, ctrl_dt);
        let cmd = self.cmd;
        let obs = Observation {
            time_s: t,
            pedal: self.pedal,
            speed_mps: speed,
            accel_mps2: self.accel_filtered,
            soc: x[ix::SOC],
            omega_crank: x[ix::W_E],
            ratio: x[ix::RATIO],
            engine_running,
            isa_enabled,
            key_off: cmd.key_off,
            grade: cmd.grade,
            step: cmd.step,
        };
        let req = self.sup.update(v, &obs, ctrl_dt);
        self.req = req;
        self.u = Inputs {
            air_req_kg_s: req.air_kg_s,
            isa_torque_req_nm: req.isa_torque_nm,
            ratio_req: req.ratio.clamp(v.qs.cvt.ratio_min, v.qs.cvt.ratio_max),
            brake_torque_req_nm: req.brake_torque_nm,
            lockup: req.lockup,
            engine_on: req.engine_on,
            fuel_cut: req.fuel_cut,
            grade: cmd.grade,
        };
    }

    /// The pedal for the control period at `t`: the scenario's where it has one (open loop),
    /// else the driver's PID on the speed error with the feed-forward of the command; at a stop
    /// the driver holds the brake, and lets go a second before the command moves off.
    fn drive_pedal(
        &mut self,
        v: &DynVehicle,
        scenario: &Scenario,
        t: f64,
        speed: f64,
        isa_enabled: bool,
        ctrl_dt: f64,
    ) {
        if let Some(p) = scenario.pedal_at(t) {
            self.pedal = p;
            self.open_loop = true;
            return;
        }
        self.open_loop = false;
        let cmd = self.cmd;
        let ff = self.feedforward(v, isa_enabled);
        let mut pedal = self.driver.pedal(cmd.speed_mps - speed, ff, ctrl_dt);
        let t_ahead = (t + 1.0).min(scenario.start_s() + scenario.duration_s);
        let ahead = self.cursor_ahead.at(&scenario.command, t_ahead).speed_mps;
        if cmd.speed_mps <= 0.01 && ahead <= 0.01 && speed < 1.0 {
            pedal = pedal.min(-self.driver.params.standstill_brake_pedal);
        }
        self.pedal = pedal;
    }

    /// The driver's feed-forward pedal: the command's tractive force over what full pedal asks
    /// for, or its braking force over the brakes' largest; 0 when the command is at rest or the
    /// driver has no feed-forward.
    fn feedforward(&self, v: &DynVehicle, isa_enabled: bool) -> f64 {
        let cmd = &self.cmd;
        if !(self.driver.params.feedforward && (cmd.speed_mps > 0.0 || cmd.accel_mps2 > 0.0)) {
            return 0.0;
        }
        let road = v.road();
        let f =
            road.mass_kg * cmd.accel_mps2 + road_resistance_force(road, cmd.speed_mps, cmd.grade);
        if f >= 0.0 {
            f / self.sup.pedal_force_scale(cmd.speed_mps, isa_enabled)
        } else {
            f * road.wheel_radius_m / v.brake.max_torque_nm
        }
    }

    /// Feeds the acceleration of a step to the supervisor's low-passed measurement.
    fn measure_accel(&mut self, a: f64) {
        self.accel_filtered += self.accel_alpha * (a - self.accel_filtered);
    }
}

/// The discrete state for the step from `x` under inputs `u` (`neutral` from the requests):
/// engine firing and injection ([`update_engine`]), then the converter's mode
/// ([`converter_mode`]). True when the engine fired (a start).
fn update_discrete(
    v: &DynVehicle,
    disc: &mut Discrete,
    u: &Inputs,
    neutral: bool,
    x: &[f64; ix::N],
) -> bool {
    let started = update_engine(v, disc, u, x);
    disc.tc = converter_mode(v, disc, u, neutral, x);
    started
}

/// Engine firing and injection. An engine commanded off stops (declutches) once its air
/// request has reached zero — at once, or at the end of the ramp an air-flow lower rate limit
/// imposes, while the torque follows the air down. In decel fuel cut the throttle closes and the
/// injectors stay on until the cylinders' air has fallen to what gives no torque, so that the
/// torque follows the air path down to the motoring drag instead of stepping to it. An engine
/// below its stall speed stops; one commanded on fires at its firing speed (true: a start).
fn update_engine(v: &DynVehicle, disc: &mut Discrete, u: &Inputs, x: &[f64; ix::N]) -> bool {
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
        false
    } else if u.engine_on && w_e >= v.engine.omega_fire {
        disc.running = true;
        disc.injecting = true;
        true
    } else {
        false
    }
}

/// The converter's mode: disengaged in neutral, open without the lockup command, locked once
/// locked; an engaging clutch locks once the slip is within the friction law's smoothing band of
/// its target (the locked solution is then checked against the clutch's capacity,
/// [`step_checking_clutch`]) or when the engine is not running.
fn converter_mode(
    v: &DynVehicle,
    disc: &Discrete,
    u: &Inputs,
    neutral: bool,
    x: &[f64; ix::N],
) -> TcMode {
    if neutral {
        TcMode::Disengaged
    } else if !u.lockup {
        TcMode::Open
    } else if disc.tc == TcMode::Locked {
        TcMode::Locked
    } else {
        let w_t = x[ix::RATIO] * x[ix::W_S];
        let target = slip_target(v, disc.slip_sign, w_t);
        if (x[ix::W_E] - w_t - target).abs() <= v.tc.smoothing || !disc.running {
            TcMode::Locked
        } else {
            TcMode::Open
        }
    }
}

/// One RK4 step of length h from `s` at t (`(t, h)`). A locked converter whose clutch would
/// pass more than its capacity opens and the step is taken again open; a locked clutch whose
/// torque acts against the slip direction by more than `slip_flip_torque_nm` flips that
/// direction for the next steps.
fn step_checking_clutch(
    v: &DynVehicle,
    s: &State,
    u: &Inputs,
    disc: &mut Discrete,
    (t, h): (f64, f64),
    history: &AirHistory,
    slip_flip_torque_nm: f64,
) -> (State, Eval) {
    let (s_new, ev) = rk4_step(v, s, u, disc, t, h, history);
    if disc.tc == TcMode::Locked {
        let cap = tc_clutch_capacity(&v.tc, s.0[ix::ENGAGE]);
        if ev.clutch_torque_nm.abs() > cap + 1e-6 {
            disc.tc = TcMode::Open;
            return rk4_step(v, s, u, disc, t, h, history);
        } else if ev.clutch_torque_nm * disc.slip_sign < -slip_flip_torque_nm {
            disc.slip_sign = -disc.slip_sign;
        }
    }
    (s_new, ev)
}

/// What one integrator step shows the records: the time and state at its start, the
/// evaluation there, the discrete state it was taken with and the control period's command,
/// pedal, requests and inputs.
struct StepView<'a> {
    t: f64,
    x: &'a [f64; ix::N],
    ev: &'a Eval,
    disc: &'a Discrete,
    ctl: &'a ControlLoop,
}

/// The run's measurements: the weighting filters and vibration accumulators (every step), the
/// 100 Hz record (every jerk period) and, when kept, the trace rows (every trace period).
struct Recorder {
    f_wd: Filter,
    f_bp: Filter,
    acc_wd: VibrationAccumulator,
    acc_bp: VibrationAccumulator,
    acc_raw: VibrationAccumulator,
    record: Record,
    trace: Vec<DynTraceRow>,
    keep_trace: bool,
    step_s: f64,
    n_jerk: usize,
    n_trace: usize,
    /// The acceleration of the last trace row, for the trace's jerk.
    last_trace_accel: Option<f64>,
}

impl Recorder {
    fn new(ip: &IntegratorParams, per: &Periods, keep_trace: bool) -> Recorder {
        let h = per.step_s;
        let fs = 1.0 / h;
        Recorder {
            f_wd: Filter::iso_wd(fs),
            f_bp: Filter::band_pass_1_32(fs),
            acc_wd: VibrationAccumulator::new(h, ip.mtvv_window_s),
            acc_bp: VibrationAccumulator::new(h, ip.mtvv_window_s),
            acc_raw: VibrationAccumulator::new(h, ip.mtvv_window_s),
            record: Record::default(),
            trace: Vec::new(),
            keep_trace,
            step_s: h,
            n_jerk: per.n_jerk,
            n_trace: per.n_trace,
            last_trace_accel: None,
        }
    }

    /// Records step `k`.
    fn push(&mut self, k: usize, st: &StepView) {
        let (t, a) = (st.t, st.ev.accel_m_s2);
        self.acc_raw.push(t, a);
        let a_wd = self.f_wd.process(a);
        let a_bp = self.f_bp.process(a);
        self.acc_wd.push(t, a_wd);
        self.acc_bp.push(t, a_bp);
        if k.is_multiple_of(self.n_jerk) {
            self.record.push(st);
        }
        if self.keep_trace && k.is_multiple_of(self.n_trace) {
            let jerk_now = self
                .last_trace_accel
                .map_or(0.0, |a0| (a - a0) / (self.n_trace as f64 * self.step_s));
            self.last_trace_accel = Some(a);
            self.trace.push(trace_row(st, jerk_now, a_wd, a_bp));
        }
    }
}

impl Record {
    fn push(&mut self, st: &StepView) {
        let cmd = &st.ctl.cmd;
        self.time_s.push(st.t);
        self.speed_mps.push(st.x[ix::V]);
        self.distance_m.push(st.x[ix::POS]);
        self.accel_m_s2.push(st.ev.accel_m_s2);
        self.grade.push(cmd.grade);
        self.speed_cmd_mps.push(cmd.speed_mps);
        self.open_loop.push(st.ctl.open_loop);
    }
}

/// The trace row of a step, with the trace's jerk and the weighted accelerations.
fn trace_row(st: &StepView, jerk_m_s3: f64, accel_wd_m_s2: f64, accel_bp_m_s2: f64) -> DynTraceRow {
    let (x, ev, ctl) = (st.x, st.ev, st.ctl);
    let (cmd, req, u) = (&ctl.cmd, &ctl.req, &ctl.u);
    let w_e = x[ix::W_E];
    let w_t = x[ix::RATIO] * x[ix::W_S];
    DynTraceRow {
        time_s: st.t,
        speed_cmd_mps: cmd.speed_mps,
        speed_mps: x[ix::V],
        distance_m: x[ix::POS],
        grade: cmd.grade,
        accel_m_s2: ev.accel_m_s2,
        jerk_m_s3,
        accel_wd_m_s2,
        accel_bp_m_s2,
        pedal: ctl.pedal,
        mode: req.mode,
        engine_on: u.engine_on,
        engine_running: st.disc.running,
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
        tc_mode: st.disc.tc,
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
    }
}

/// RMS and largest speed error while the driver follows the command (closed loop), m/s.
struct SpeedError {
    rms_mps: f64,
    max_mps: f64,
}

impl SpeedError {
    fn of(rec: &Record) -> SpeedError {
        let (mut se2, mut se_max, mut n_se) = (0.0, 0.0_f64, 0usize);
        for (k, &speed) in rec.speed_mps.iter().enumerate() {
            if !rec.open_loop[k] {
                let err = rec.speed_cmd_mps[k] - speed;
                se2 += err * err;
                se_max = se_max.max(err.abs());
                n_se += 1;
            }
        }
        SpeedError {
            rms_mps: if n_se > 0 {
                (se2 / n_se as f64).sqrt()
            } else {
                0.0
            },
            max_mps: se_max,
        }
    }
}

/// The metrics only some manoeuvres measure, read from the 100 Hz record.
#[derive(Default)]
struct ManoeuvreMetrics {
    accel_0_60_s: Option<f64>,
    accel_30_50_s: Option<f64>,
    accel_50_70_s: Option<f64>,
    stopping_distance_m: Option<f64>,
    stopping_60_0_m: Option<f64>,
    gradeability_pct: Option<f64>,
    tip_in: Option<TipIn>,
}

impl ManoeuvreMetrics {
    fn of(kind: Kind, rec: &Record) -> ManoeuvreMetrics {
        let t = &rec.time_s;
        let vv = &rec.speed_mps;
        let mut m = ManoeuvreMetrics::default();
        match kind {
            Kind::HardAccel { brake_start_s } => {
                m.accel_0_60_s = crossing(t, vv, 0, mph_to_mps(60.0), true).map(|c| c.1 - t[0]);
                let kb = index_at(t, brake_start_s);
                if kb < t.len() {
                    if let Some(ks) = (kb..t.len()).find(|&k| vv[k] <= 0.0) {
                        m.stopping_distance_m = Some(rec.distance_m[ks] - rec.distance_m[kb]);
                        if let Some((k60, _)) = crossing(t, vv, kb, mph_to_mps(60.0), false) {
                            m.stopping_60_0_m = Some(rec.distance_m[ks] - rec.distance_m[k60 - 1]);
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
                    m.accel_30_50_s = dt;
                } else {
                    m.accel_50_70_s = dt;
                }
            }
            Kind::Gradeability {
                grade_start_s,
                speed_mph,
            } => {
                let k0 = index_at(t, grade_start_s);
                m.gradeability_pct = crossing(t, vv, k0, mph_to_mps(speed_mph - 1.0), false)
                    .map(|(k, _)| 100.0 * rec.grade[k]);
            }
            Kind::TipIn { tip_in_s, .. } => {
                m.tip_in = tip_in(t, &rec.accel_m_s2, tip_in_s, 4.0);
            }
            Kind::Cycle => {}
        }
        m
    }
}

/// The largest and smallest jerk, m/s³, and when, s (0 where the jerk never leaves 0 that way).
struct JerkExtremes {
    max_m_s3: f64,
    max_time_s: f64,
    min_m_s3: f64,
    min_time_s: f64,
}

impl JerkExtremes {
    fn of(time_s: &[f64], j: &[f64]) -> JerkExtremes {
        let (mut jmax, mut jmax_t, mut jmin, mut jmin_t) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..j.len() {
            if j[k] > jmax {
                jmax = j[k];
                jmax_t = time_s[k];
            }
            if j[k] < jmin {
                jmin = j[k];
                jmin_t = time_s[k];
            }
        }
        JerkExtremes {
            max_m_s3: jmax,
            max_time_s: jmax_t,
            min_m_s3: jmin,
            min_time_s: jmin_t,
        }
    }
}

/// The run's summary from its final state `x`, its records and its engine starts.
#[allow(clippy::too_many_arguments)]
fn summarise(
    design: &Design,
    v: &DynVehicle,
    scenario: &Scenario,
    opts: &DriveOptions,
    per: &Periods,
    x: &[f64; ix::N],
    out: &Recorder,
    starts: u32,
    isa_cut_at: Option<(f64, f64, f64)>,
) -> DriveSummary {
    let rec = &out.record;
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
    let se = SpeedError::of(rec);
    let m = ManoeuvreMetrics::of(scenario.kind, rec);

    let a = &rec.accel_m_s2;
    let a_max = a.iter().copied().fold(0.0, f64::max);
    let a_min = a.iter().copied().fold(0.0, f64::min);
    let j = jerk(a, per.jerk_dt);
    let jx = JerkExtremes::of(t, &j);
    let spikes = jerk_spikes(t, &j, 2.0, 0.5, 12);
    let wd = Vibration::from(&out.acc_wd, duration);
    let bp = Vibration::from(&out.acc_bp, duration);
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
        step_s: per.step_s,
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
        speed_error_rms_mps: se.rms_mps,
        speed_error_max_mps: se.max_mps,
        accel_0_60_s: m.accel_0_60_s,
        accel_30_50_s: m.accel_30_50_s,
        accel_50_70_s: m.accel_50_70_s,
        top_speed_mps: top,
        top_speed_mph: mps_to_mph(top),
        stopping_distance_m: m.stopping_distance_m,
        stopping_60_0_m: m.stopping_60_0_m,
        gradeability_55mph_pct: m.gradeability_pct,
        accel_peak_m_s2: a_max,
        accel_peak_g: a_max / g,
        decel_peak_m_s2: a_min,
        decel_peak_g: a_min / g,
        jerk_max_m_s3: jx.max_m_s3,
        jerk_max_time_s: jx.max_time_s,
        jerk_min_m_s3: jx.min_m_s3,
        jerk_min_time_s: jx.min_time_s,
        jerk_spikes: spikes,
        weighting: opts.weighting,
        rms_m_s2: head.rms_m_s2,
        vdv_m_s1_75: head.vdv_m_s1_75,
        mtvv_m_s2: head.mtvv_m_s2,
        wd,
        band_pass: bp,
        unweighted_rms_m_s2: out.acc_raw.rms(),
        tip_in: m.tip_in,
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
