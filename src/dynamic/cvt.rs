//! Continuously variable transmission of the dynamic model (seed §4.2.4, eqs 4.58–4.60): the
//! ratio follows its request as a first-order system, and two lumped inertias — J2 (TC turbine
//! and primary pulley) and J3 (secondary pulley, final drive and wheels) — carry the torques.
//!
//! `docs/model.md` §10.1 (CVT) and §10.2 (rigid belt).
//!
//! The push belt is rigid here, ω_t = r·ω_s (eq 4.31), so J2 and J3 move as one degree of freedom
//! and the primary-pulley torque T_cvt,p is the constraint torque between them (the seed keeps
//! ω_t and ω_cvt,s as separate states; with a rigid belt they are not independent). With the
//! constant efficiency of eq 4.32 applied in the direction power flows,
//! J_up·dω_t/dt = T_in − T_cvt,p, J3·dω_s/dt = k·r·T_cvt,p − T_L, dω_t/dt = r·dω_s/dt + ṙ·ω_s
//! (k = η_cvt driving, 1/η_cvt overrun) give
//! dω_s/dt = (k·r·T' − T_L)/(J3 + k·J_up·r²), T' = T_in − J_up·ṙ·ω_s,
//! and T_cvt,p = (J3·T' + J_up·r·T_L)/(J3 + k·J_up·r²), whose sign — hence k — does not depend
//! on k. J_up is J2 with the converter open, J1 + J2 when it is locked.

use serde::{Deserialize, Serialize};

use crate::check::Range;
use crate::model::cvt::Cvt;

/// `[dynamic.cvt]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CvtDynParams {
    /// CVT ratio time constant τ_cvt, s. Baseline 0.85 (seed Table B.1).
    pub time_constant_s: f64,
    /// Lumped inertia of TC turbine and CVT primary J2, kg·m². Baseline 0.042 (seed Table B.1).
    pub primary_inertia_kg_m2: f64,
    /// Lumped inertia of CVT secondary pulley, final drive and wheels J3 (at the secondary),
    /// kg·m². Baseline 0.05 (seed Table B.1).
    pub secondary_inertia_kg_m2: f64,
}

impl Default for CvtDynParams {
    fn default() -> Self {
        CvtDynParams {
            time_constant_s: 0.85,
            primary_inertia_kg_m2: 0.042,
            secondary_inertia_kg_m2: 0.05,
        }
    }
}

/// dr/dt of the CVT ratio, 1/s (eq 4.58), for a request clamped to the ratio range.
pub fn cvt_ratio_rate(cvt: &Cvt, tau: f64, ratio: f64, ratio_req: f64) -> f64 {
    (ratio_req.clamp(cvt.ratio_min, cvt.ratio_max) - ratio) / tau
}

/// Acceleration of the secondary dω_s/dt, rad/s², and the primary-pulley torque T_cvt,p, N·m,
/// of the rigid-belt CVT (eqs 4.59–4.60, module docs): `j_up` turns at ω_t = r·ω_s driven by
/// `torque_in`, `j3` at ω_s loaded by `torque_load`.
#[allow(clippy::too_many_arguments)]
pub fn cvt_secondary_accel(
    cvt: &Cvt,
    j_up: f64,
    j3: f64,
    ratio: f64,
    ratio_rate: f64,
    omega_s: f64,
    torque_in: f64,
    torque_load: f64,
) -> (f64, f64) {
    let t_in = torque_in - j_up * ratio_rate * omega_s;
    let k = if j3 * t_in + j_up * ratio * torque_load >= 0.0 {
        cvt.efficiency
    } else {
        1.0 / cvt.efficiency
    };
    let a = (k * ratio * t_in - torque_load) / (j3 + k * j_up * ratio * ratio);
    (a, t_in - j_up * ratio * a)
}

impl CvtDynParams {
    /// The range of each `[dynamic.cvt]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "dynamic.cvt.time_constant_s",
                self.time_constant_s,
                Range::Positive,
            ),
            (
                "dynamic.cvt.primary_inertia_kg_m2",
                self.primary_inertia_kg_m2,
                Range::Positive,
            ),
            (
                "dynamic.cvt.secondary_inertia_kg_m2",
                self.secondary_inertia_kg_m2,
                Range::Positive,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cvt::cvt_secondary_torque;

    #[test]
    fn rigid_belt_equations_hold_in_both_directions() {
        let cvt = Cvt {
            ratio_min: 0.42,
            ratio_max: 2.15,
            efficiency: 0.85,
        };
        let (j2, j3) = (0.042, 0.05);
        for &(r, rdot, ws, tin, tl) in &[
            (1.5, 0.0, 100.0, 80.0, 50.0),
            (0.8, -0.3, 250.0, 20.0, 120.0),
            (2.1, 0.5, 30.0, -40.0, -10.0),
            (0.5, 0.0, 300.0, -5.0, -90.0),
        ] {
            let (a, tp) = cvt_secondary_accel(&cvt, j2, j3, r, rdot, ws, tin, tl);
            // J2·dω_t/dt = T_in − T_p with dω_t/dt = r·a + ṙ·ω_s.
            let lhs2 = j2 * (r * a + rdot * ws);
            assert!((lhs2 - (tin - tp)).abs() < 1e-9, "J2 balance at r {r}");
            // J3·a = T_s − T_L with T_s from the quasi-static CVT (eq 4.32 in its direction).
            let lhs3 = j3 * a;
            assert!((lhs3 - (cvt_secondary_torque(&cvt, r, tp) - tl)).abs() < 1e-9);
        }
        // A request outside the range is clamped.
        assert!((cvt_ratio_rate(&cvt, 0.85, 2.0, 3.0) - 0.15 / 0.85).abs() < 1e-12);
    }
}
