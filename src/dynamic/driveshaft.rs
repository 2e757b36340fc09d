//! Compliant driveshaft with its nonlinear damper (seed §4.2.5, eqs 4.61–4.62).
//!
//! `docs/model.md` §10.1 (driveshaft) and §10.2 (damper on the twist rate, lumped damping).
//!
//! dT_wh/dt = K_ds·(ω_ds − ω_wh) (4.61), with ω_ds = ω_s/r_fd the final-drive output speed and
//! ω_wh = V/R_wh the wheel speed (no tyre slip). The seed writes the damper of eq 4.62 on the
//! driveshaft speed itself, T_fd = T_wh + D1·ω_ds + D2·ω_ds². Taken literally that is a drag of
//! 42 N·m at the wheels at 60 mph (3.6 kW, a third of the road load), which contradicts the seed's
//! own finding that both models give the same speed trace and fuel economy (App. B.2). hevx
//! therefore reads it as a damper in parallel with the shaft's compliance, acting on the twist
//! rate Δω = ω_ds − ω_wh (assumed): T_fd = T_wh + D1·Δω + D2·Δω·|Δω|, the torque at both ends of
//! the shaft. It dissipates only while the shaft winds up, and its linear part is the "linear
//! approximation of the driveline nonlinear damper" of the seed's frequency analysis.
//!
//! With D1 = 0.05 N·m·s/rad alone the first driveline mode would have a damping ratio of about
//! 5·10⁻⁴: every torque step would ring for tens of seconds. The stiffness of Table B.1 is the
//! *driveline's* lumped compliance (shafts, mounts and tyres), and hevx gives it a lumped viscous
//! damping in parallel, `lumped_damping_nm_s_rad` (assumed 15 N·m·s/rad: a damping ratio of
//! 0.03–0.1 over the CVT ratio range, the order of tyre and mount damping). Like D1 and D2 it
//! acts on the twist rate only, so it costs nothing at steady state. Set it to 0 for the seed's
//! damper alone.

use crate::check::Range;
use serde::{Deserialize, Serialize};

/// `[dynamic.driveshaft]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveshaftParams {
    /// Driveline stiffness K_ds, N·m/rad. Baseline 2300 (seed Table B.1).
    pub stiffness_nm_rad: f64,
    /// Linear damping coefficient D1, N·m·s/rad. Baseline 0.05 (seed Table B.1).
    pub damping_linear_nm_s_rad: f64,
    /// Quadratic damping coefficient D2, N·m·s²/rad². Baseline 0.005 (seed Table B.1).
    pub damping_quadratic_nm_s2_rad2: f64,
    /// Lumped viscous damping of the driveline compliance (tyres, mounts), N·m·s/rad.
    /// Baseline 15 (assumed, see the module docs).
    pub lumped_damping_nm_s_rad: f64,
}

impl Default for DriveshaftParams {
    fn default() -> Self {
        DriveshaftParams {
            stiffness_nm_rad: 2300.0,
            damping_linear_nm_s_rad: 0.05,
            damping_quadratic_nm_s2_rad2: 0.005,
            lumped_damping_nm_s_rad: 15.0,
        }
    }
}

/// dT_wh/dt of the shaft's spring torque, N·m/s (eq 4.61).
pub fn driveshaft_torque_rate(p: &DriveshaftParams, omega_ds: f64, omega_wh: f64) -> f64 {
    p.stiffness_nm_rad * (omega_ds - omega_wh)
}

/// Torque the shaft transmits (final-drive output and wheel), N·m (eq 4.62, module docs).
pub fn driveshaft_torque(p: &DriveshaftParams, t_spring: f64, omega_ds: f64, omega_wh: f64) -> f64 {
    let dw = omega_ds - omega_wh;
    t_spring
        + (p.damping_linear_nm_s_rad + p.lumped_damping_nm_s_rad) * dw
        + p.damping_quadratic_nm_s2_rad2 * dw * dw.abs()
}

impl DriveshaftParams {
    /// The range of each `[dynamic.driveshaft]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "dynamic.driveshaft.stiffness_nm_rad",
                self.stiffness_nm_rad,
                Range::Positive,
            ),
            (
                "dynamic.driveshaft.damping_linear_nm_s_rad",
                self.damping_linear_nm_s_rad,
                Range::NonNegative,
            ),
            (
                "dynamic.driveshaft.lumped_damping_nm_s_rad",
                self.lumped_damping_nm_s_rad,
                Range::NonNegative,
            ),
            (
                "dynamic.driveshaft.damping_quadratic_nm_s2_rad2",
                self.damping_quadratic_nm_s2_rad2,
                Range::NonNegative,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spring_and_damper() {
        let p = DriveshaftParams {
            lumped_damping_nm_s_rad: 0.0,
            ..DriveshaftParams::default()
        };
        assert_eq!(driveshaft_torque_rate(&p, 50.5, 50.0), 1150.0);
        // No twist rate: the spring torque passes unchanged, whatever the speed.
        assert_eq!(driveshaft_torque(&p, 300.0, 80.0, 80.0), 300.0);
        // Δω = 2: 0.05·2 + 0.005·4 = 0.12; odd in Δω.
        assert!((driveshaft_torque(&p, 0.0, 12.0, 10.0) - 0.12).abs() < 1e-12);
        assert!((driveshaft_torque(&p, 0.0, 10.0, 12.0) + 0.12).abs() < 1e-12);
        // The lumped damping adds 15·Δω.
        let q = DriveshaftParams::default();
        assert!((driveshaft_torque(&q, 0.0, 12.0, 10.0) - 30.12).abs() < 1e-12);
    }
}
