//! The driver (seed §4.1.9 and App. B): an anti-windup PID controller on the speed error that
//! gives one pedal signal u ∈ [−1, 1] (u > 0 accelerator, u < 0 brake), gains 0.27/0.013/0
//! (Table B.1). Anti-windup as the seed describes it: the integrator restarts from zero whenever
//! the speed error changes sign; hevx also stops integrating while the output is saturated in
//! the direction of the error (conditional integration).
//!
//! `docs/model.md` §10.1 (driver) and §10.2 (units of the gains, feed-forward).
//!
//! The seed does not give the units of its gains; hevx takes the error in m/s, so full pedal is
//! reached at a 3.7 m/s error by the proportional term alone (assumed). hevx adds a feed-forward
//! term — the pedal that would give the speed command's own tractive force (m·a + road load) —
//! so that the PID only corrects (hevx addition, `feedforward`); on the seed's steep-ramp
//! manoeuvres the pedal saturates either way.

use crate::check::Range;
use serde::{Deserialize, Serialize};

/// `[dynamic.driver]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriverParams {
    /// Proportional gain, pedal per m/s of speed error. Baseline 0.27 (seed Table B.1).
    pub kp_per_mps: f64,
    /// Integral gain, pedal per m of integrated speed error. Baseline 0.013 (seed Table B.1).
    pub ki_per_m: f64,
    /// Derivative gain, pedal per m/s² of error rate. Baseline 0 (seed Table B.1).
    pub kd_per_mps2: f64,
    /// Add the speed command's tractive force as a feed-forward pedal. Baseline true (hevx
    /// addition).
    pub feedforward: bool,
    /// Brake pedal the driver holds at least while the command is a stop for the next second and
    /// the vehicle is slower than 1 m/s, –. Baseline 0.3 (assumed: the driver keeps the car
    /// stopped).
    pub standstill_brake_pedal: f64,
}

impl Default for DriverParams {
    fn default() -> Self {
        DriverParams {
            kp_per_mps: 0.27,
            ki_per_m: 0.013,
            kd_per_mps2: 0.0,
            feedforward: true,
            standstill_brake_pedal: 0.3,
        }
    }
}

/// The PID driver's memory.
#[derive(Debug, Clone)]
pub struct Driver {
    pub params: DriverParams,
    integral: f64,
    last_error: Option<f64>,
}

impl Driver {
    pub fn new(params: DriverParams) -> Driver {
        Driver {
            params,
            integral: 0.0,
            last_error: None,
        }
    }

    /// The integrated speed error, m.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Pedal for speed error `error` = v_cmd − V (m/s) over a control period `dt`, with the
    /// feed-forward pedal `ff`.
    pub fn pedal(&mut self, error: f64, ff: f64, dt: f64) -> f64 {
        let p = &self.params;
        let rate = self.last_error.map_or(0.0, |e0| (error - e0) / dt);
        if let Some(e0) = self.last_error {
            if e0 * error < 0.0 {
                self.integral = 0.0;
            }
        }
        self.last_error = Some(error);
        let unsat = p.kp_per_mps * error + p.ki_per_m * self.integral + p.kd_per_mps2 * rate + ff;
        let saturated_same_way = (unsat >= 1.0 && error > 0.0) || (unsat <= -1.0 && error < 0.0);
        if !saturated_same_way {
            self.integral += error * dt;
        }
        unsat.clamp(-1.0, 1.0)
    }
}

impl DriverParams {
    /// The range of each `[dynamic.driver]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "dynamic.driver.kp_per_mps",
                self.kp_per_mps,
                Range::NonNegative,
            ),
            ("dynamic.driver.ki_per_m", self.ki_per_m, Range::NonNegative),
            (
                "dynamic.driver.kd_per_mps2",
                self.kd_per_mps2,
                Range::NonNegative,
            ),
            (
                "dynamic.driver.standstill_brake_pedal",
                self.standstill_brake_pedal,
                Range::UnitInterval,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pid_terms_reset_and_antiwindup() {
        let mut d = Driver::new(DriverParams::default());
        // First call: P only (the integral is still zero when the output is formed).
        let u = d.pedal(1.0, 0.0, 0.01);
        assert!((u - 0.27).abs() < 1e-12);
        assert!((d.integral() - 0.01).abs() < 1e-12);
        // 99 more periods at 1 m/s: I = 1 m·s after 1 s, u = 0.27 + 0.013·(0.99).
        for _ in 0..99 {
            d.pedal(1.0, 0.0, 0.01);
        }
        assert!((d.integral() - 1.0).abs() < 1e-9);
        let u = d.pedal(1.0, 0.0, 0.01);
        assert!((u - (0.27 + 0.013 * 1.0)).abs() < 1e-9, "{u}");
        // The error changes sign: the integrator restarts from zero.
        let u = d.pedal(-0.5, 0.0, 0.01);
        assert!((u - 0.27 * -0.5).abs() < 1e-12, "{u}");
        // Saturated: no integration in the direction of the error.
        let mut d = Driver::new(DriverParams::default());
        for _ in 0..1000 {
            assert_eq!(d.pedal(10.0, 0.0, 0.01), 1.0);
        }
        assert_eq!(d.integral(), 0.0);
        assert_eq!(d.pedal(-10.0, 0.0, 0.01), -1.0);
    }
}
