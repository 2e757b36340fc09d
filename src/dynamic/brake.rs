//! Brake-by-wire (seed §4.2.6, eqs 4.63–4.64): the friction brake torque follows its request as
//! a first-order system; the tractive force is (T_wh − T_brk)/R_wh while the vehicle moves, and at
//! standstill the brakes hold up to their torque (no rolling back).
//!
//! `docs/model.md` §10.1 (brake-by-wire).

use crate::check::Range;
use serde::{Deserialize, Serialize};

/// `[dynamic.brake]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrakeParams {
    /// BBW time constant τ_brk, s. Baseline 0.05 (seed Table B.1).
    pub time_constant_s: f64,
    /// Friction brake torque at full pedal (all wheels), N·m. Baseline 2900 (assumed: the seed
    /// gives none; 0.65 g for 1450 kg on 0.31 m wheels, the peak deceleration of seed App. B.2).
    pub max_torque_nm: f64,
}

impl Default for BrakeParams {
    fn default() -> Self {
        BrakeParams {
            time_constant_s: 0.05,
            max_torque_nm: 2900.0,
        }
    }
}

/// dT_brk/dt, N·m/s (eq 4.63).
pub fn brake_torque_rate(p: &BrakeParams, torque: f64, torque_req: f64) -> f64 {
    (torque_req.clamp(0.0, p.max_torque_nm) - torque) / p.time_constant_s
}

/// Tractive force at the wheels of a moving vehicle, N (eq 4.64).
pub fn brake_tractive_force(t_wheel: f64, t_brake: f64, wheel_radius: f64) -> f64 {
    (t_wheel - t_brake) / wheel_radius
}

impl BrakeParams {
    /// The range of each `[dynamic.brake]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "dynamic.brake.time_constant_s",
                self.time_constant_s,
                Range::Positive,
            ),
            (
                "dynamic.brake.max_torque_nm",
                self.max_torque_nm,
                Range::Positive,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_and_force() {
        let p = BrakeParams::default();
        assert_eq!(brake_torque_rate(&p, 100.0, 600.0), 10_000.0);
        // Requests beyond the brake's capacity are clamped.
        assert_eq!(brake_torque_rate(&p, 0.0, 1e6), 2900.0 / 0.05);
        assert_eq!(brake_tractive_force(310.0, 0.0, 0.31), 1000.0);
        assert!((brake_tractive_force(0.0, 620.0, 0.31) + 2000.0).abs() < 1e-9);
    }
}
