//! Torque converter with the minimum-slip lockup clutch in every mode (seed §4.2.3,
//! eqs 4.52–4.57).
//!
//! `docs/model.md` §10.1 (torque converter, lockup clutch) and §10.2 (overrun).
//!
//! - **Forward** (ω_p ≥ ω_t): multiplication and coupling modes of the Kotwicki regression, as in
//!   the quasi-static model ([`torque_converter_open_torques`], eqs 4.52–4.54).
//! - **Overrun** (ω_t > ω_p, eq 4.57): T_p = T_t = d1·ω_p² + d2·ω_p·ω_t + d3·ω_t². The seed gives
//!   no d coefficients; hevx takes d = a, the coupling regression continued past SR = 1, where it
//!   turns negative (the wheels drive the engine) and meets the forward coupling torque at SR = 1
//!   (assumed; `overrun_coefficients` overrides it).
//! - **Lockup** (eqs 4.55–4.56): the lockup clutch's capacity rises linearly from 0 to
//!   T_clutch,max over the engaging time (1 s, Table B.1) while it is commanded. Slipping, it
//!   transmits its friction torque (capacity × a smoothed sign of the slip). Once the slip has come
//!   down to the minimum slip (50 rev/min, Table B.1) it holds it: a slip controller drives
//!   s = ω_e − ω_t toward ±Δω_slip with a time constant (the sign follows the direction of the
//!   transmitted torque, as in the quasi-static model), and the clutch torque is whatever that
//!   takes, up to the capacity; beyond it the clutch slips again.
//! - **Disengaged**: at standstill with the engine idling, the transmission is in neutral and
//!   the converter transmits nothing (the quasi-static model's `Disengaged` state).

use serde::{Deserialize, Serialize};

use crate::check::Range;
use crate::model::torque_converter::{torque_converter_open_torques, TorqueConverter};

/// `[dynamic.torque_converter]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TcDynParams {
    /// Lockup clutch engaging time (capacity 0 → maximum), s. Baseline 1 (seed Table B.1).
    pub lockup_engage_time_s: f64,
    /// Time constant of the minimum-slip controller, s. Baseline 0.05 (assumed).
    pub slip_time_constant_s: f64,
    /// Slip speed over which the slipping clutch's friction torque changes sign (tanh
    /// smoothing), rad/s. Baseline 10 (assumed; keeps the friction law smooth at the 1 ms step).
    pub clutch_smoothing_radps: f64,
    /// Overrun coupling coefficients d1, d2, d3 of eq 4.57, N·m·s²/rad². Baseline: the coupling
    /// coefficients a (assumed, see module docs).
    pub overrun_coefficients: Option<[f64; 3]>,
}

impl Default for TcDynParams {
    fn default() -> Self {
        TcDynParams {
            lockup_engage_time_s: 1.0,
            slip_time_constant_s: 0.05,
            clutch_smoothing_radps: 10.0,
            overrun_coefficients: None,
        }
    }
}

/// Mode of the converter in the dynamic model (a trace column: 0 locked, 1 open, 3 disengaged,
/// matching the quasi-static `TcState` codes where they coincide).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum TcMode {
    /// Minimum-slip lockup: the slip controller holds ω_e − ω_t at ±Δω_slip.
    Locked,
    /// Hydraulic converter, with the lockup clutch slipping at whatever capacity it has.
    Open,
    /// Neutral at standstill: nothing transmitted.
    Disengaged,
}

impl TcMode {
    /// Trace code: 0 locked, 1 open, 3 disengaged.
    pub fn code(self) -> u32 {
        match self {
            TcMode::Locked => 0,
            TcMode::Open => 1,
            TcMode::Disengaged => 3,
        }
    }
}

/// The converter of the dynamic model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynTorqueConverter {
    pub qs: TorqueConverter,
    /// d1..d3, N·m·s²/rad².
    pub d: [f64; 3],
    /// s.
    pub engage_time: f64,
    /// s.
    pub slip_tau: f64,
    /// rad/s.
    pub smoothing: f64,
}

impl DynTorqueConverter {
    pub fn new(qs: &TorqueConverter, p: &TcDynParams) -> DynTorqueConverter {
        DynTorqueConverter {
            qs: *qs,
            d: p.overrun_coefficients.unwrap_or(qs.a),
            engage_time: p.lockup_engage_time_s,
            slip_tau: p.slip_time_constant_s,
            smoothing: p.clutch_smoothing_radps,
        }
    }
}

/// Hydraulic pump and turbine torques (T_p, T_t) at (ω_p, ω_t), N·m: eqs 4.52–4.54 forward,
/// 4.57 in overrun. T_p loads the crankshaft, T_t drives the CVT primary.
pub fn tc_fluid_torques(tc: &DynTorqueConverter, omega_p: f64, omega_t: f64) -> (f64, f64) {
    let wp = omega_p.max(0.0);
    let wt = omega_t.max(0.0);
    if wp >= wt {
        let (tp, tt, _) = torque_converter_open_torques(&tc.qs, wp, wt);
        (tp, tt)
    } else {
        let d = &tc.d;
        let t = d[0] * wp * wp + d[1] * wp * wt + d[2] * wt * wt;
        (t, t)
    }
}

/// Capacity of the lockup clutch at engagement fraction `engage` ∈ [0, 1], N·m.
pub fn tc_clutch_capacity(tc: &DynTorqueConverter, engage: f64) -> f64 {
    tc.qs.clutch_max_torque_nm * engage.clamp(0.0, 1.0)
}

/// Friction torque of the slipping clutch at slip s = ω_e − ω_t, N·m (on the turbine; the
/// crankshaft sees its negative).
pub fn tc_clutch_friction(tc: &DynTorqueConverter, capacity: f64, slip: f64) -> f64 {
    capacity * (slip / tc.smoothing).tanh()
}

/// Rate of change the minimum-slip controller asks of the slip s = ω_e − ω_t, rad/s²:
/// (s* − s)/τ_slip for the target s*.
pub fn tc_slip_rate(tc: &DynTorqueConverter, slip: f64, target: f64) -> f64 {
    (target - slip) / tc.slip_tau
}

impl TcDynParams {
    /// The range of each `[dynamic.torque_converter]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "dynamic.torque_converter.lockup_engage_time_s",
                self.lockup_engage_time_s,
                Range::Positive,
            ),
            (
                "dynamic.torque_converter.slip_time_constant_s",
                self.slip_time_constant_s,
                Range::Positive,
            ),
            (
                "dynamic.torque_converter.clutch_smoothing_radps",
                self.clutch_smoothing_radps,
                Range::Positive,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::driveline::DrivelineParams;

    fn tc() -> DynTorqueConverter {
        DynTorqueConverter::new(
            &DrivelineParams::default().torque_converter(),
            &TcDynParams::default(),
        )
    }

    #[test]
    fn overrun_continues_the_coupling_regression() {
        let t = tc();
        // Stall: T_p = b1·ωp², T_t = c1·ωp² (hand: 200² · 0.0034325 = 137.3 N·m).
        let (tp, tt) = tc_fluid_torques(&t, 200.0, 0.0);
        assert!((tp - 137.3).abs() < 1e-9 && (tt - 0.0057656 * 4e4).abs() < 1e-9);
        // Continuous through SR = 1 and negative beyond.
        let (a, _) = tc_fluid_torques(&t, 300.0, 300.0 * (1.0 - 1e-7));
        let (b, _) = tc_fluid_torques(&t, 300.0, 300.0 * (1.0 + 1e-7));
        assert!((a - b).abs() < 1e-3, "{a} {b}");
        // SR = 1.1 by hand: 300²·(−0.0067644 + 0.0320084·1.1 − 0.0252441·1.21) = −189.05 N·m.
        let (tp, tt) = tc_fluid_torques(&t, 300.0, 330.0);
        assert!((tp + 189.047).abs() < 0.01 && tp == tt, "{tp}");
    }

    #[test]
    fn clutch_capacity_and_slip_controller() {
        let t = tc();
        assert_eq!(tc_clutch_capacity(&t, 0.5), 175.0);
        assert_eq!(tc_clutch_capacity(&t, 2.0), 350.0);
        assert!((tc_clutch_friction(&t, 350.0, 1e3) - 350.0).abs() < 1e-9);
        assert!(tc_clutch_friction(&t, 350.0, -1e3) < -349.99);
        // At the target the controller asks nothing; 50 rev/min = 5.236 rad/s.
        let ds = 50.0 * std::f64::consts::PI / 30.0;
        assert!(tc_slip_rate(&t, ds, ds).abs() < 1e-12);
        assert!((tc_slip_rate(&t, 0.0, -ds) + 5.23599 / 0.05).abs() < 1e-3);
    }
}
