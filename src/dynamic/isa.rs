//! Integrated starter/alternator of the dynamic model (seed §4.2.2, eqs 4.49–4.51): a first-order
//! lag from the torque request, saturated by the quasi-static torque envelope (constant torque
//! below base speed, constant power above, nothing beyond the redline; [`isa_max_torque`]).
//! Electrical power and battery current are the quasi-static ones ([`isa_electrical_power`],
//! [`crate::model::battery::battery_current`]): the battery "remains the same" (seed §4.2).
//!
//! `docs/model.md` §10.1 (ISA), with §5–§6.

use serde::{Deserialize, Serialize};

use crate::check::Range;
use crate::model::isa::{isa_electrical_power, isa_max_torque, Isa};

/// `[dynamic.isa]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IsaDynParams {
    /// ISA time constant τ_isa (machine and power electronics lumped), s. Baseline 0.01
    /// (seed Table B.1).
    pub time_constant_s: f64,
}

impl Default for IsaDynParams {
    fn default() -> Self {
        IsaDynParams {
            time_constant_s: 0.01,
        }
    }
}

/// dT_isa/dt, N·m/s (eq 4.49).
pub fn isa_torque_rate(tau: f64, torque: f64, torque_req: f64) -> f64 {
    (torque_req - torque) / tau
}

/// The torque the machine applies for its state `torque` at ω (eqs 4.50–4.51), N·m.
pub fn isa_applied_torque(m: &Isa, omega: f64, torque: f64) -> f64 {
    let t_max = isa_max_torque(m, omega.max(0.0));
    torque.clamp(-t_max, t_max)
}

/// Battery terminal power for the applied torque at ω, with the accessory load, W (> 0 drawn).
pub fn isa_terminal_power(m: &Isa, omega: f64, torque: f64) -> f64 {
    isa_electrical_power(m, omega.max(0.0), torque) + m.aux_power_w
}

impl IsaDynParams {
    /// The range of each `[dynamic.isa]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![(
            "dynamic.isa.time_constant_s",
            self.time_constant_s,
            Range::Positive,
        )]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::isa::IsaParams;
    use crate::units::rpm_to_radps;

    #[test]
    fn first_order_response_and_saturation() {
        // Exact solution of τ·dT/dt = −T + T_req from 0: T(τ) = (1 − e⁻¹)·T_req.
        let tau = 0.01;
        let (mut t, dt) = (0.0, 1e-6);
        for _ in 0..10_000 {
            t += dt * isa_torque_rate(tau, t, 100.0);
        }
        assert!((t - 100.0 * (1.0 - (-1.0f64).exp())).abs() < 0.01, "{t}");
        let m = Isa::new(&IsaParams::default(), rpm_to_radps(6000.0));
        let w = rpm_to_radps(4000.0);
        // Above base speed the envelope is P/ω = 30 kW / 418.9 rad/s = 71.6 N·m.
        assert!((isa_applied_torque(&m, w, 500.0) - 30e3 / w).abs() < 1e-9);
        assert!((isa_applied_torque(&m, w, -500.0) + 30e3 / w).abs() < 1e-9);
        assert_eq!(isa_applied_torque(&m, rpm_to_radps(6500.0), 50.0), 0.0);
    }
}
