//! Vehicle longitudinal dynamics and road load (seed §4.1.7, eqs 4.36–4.39; `docs/model.md` §2).
//!
//! F_tr = m·a + ½·ρ·C_d·A_f·v̄² + m·g·C_r·cos θ·[v̄ > 0] + m·g·sin θ, θ = atan(grade).
//! Rotational inertias are neglected in the quasi-static model, as in the seed.

use serde::{Deserialize, Serialize};

use crate::check::Range;

/// `[vehicle]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Glider mass (body, chassis, driveline, driver and test load), kg. Baseline 1227.6 kg,
    /// which with the baseline engine, ISA and battery gives the seed's 1450 kg test mass.
    /// Plausible range [50, 40 000] kg (a light quadricycle to a loaded truck).
    pub mass_glider_kg: f64,
    /// Total test mass, kg. When set it replaces the mass model of [`crate::model::mass`]
    /// (for matching a published vehicle). Baseline: unset. Plausible range [100, 50 000] kg.
    pub mass_kg: Option<f64>,
    /// Aerodynamic drag coefficient C_d, –. Baseline 0.30 (seed Table B.1). Range [0, 2].
    pub drag_coefficient: f64,
    /// Frontal area A_f, m². Baseline 2.0 m² (seed Table B.1). Range [0, 15] m².
    pub frontal_area_m2: f64,
    /// Rolling resistance coefficient C_r, –. Baseline 0.010 (seed Table B.1). Range [0, 0.1].
    pub rolling_resistance: f64,
    /// Wheel (rolling) radius R_wh, m. Baseline 0.31 m (seed Table B.1). Range [0.1, 1.5] m.
    pub wheel_radius_m: f64,
    /// Air density ρ, kg/m³. Baseline 1.2 kg/m³ (assumed). Range [0, 2] kg/m³.
    pub air_density_kg_m3: f64,
    /// Gravitational acceleration g, m/s². Baseline 9.81 m/s² (assumed). Range [1, 30] m/s².
    pub gravity_m_s2: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            mass_glider_kg: 1227.6,
            mass_kg: None,
            drag_coefficient: 0.30,
            frontal_area_m2: 2.0,
            rolling_resistance: 0.010,
            wheel_radius_m: 0.31,
            air_density_kg_m3: 1.2,
            gravity_m_s2: 9.81,
        }
    }
}

impl VehicleParams {
    /// The range of each `[vehicle]` key (documented with the key).
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        let mut c = vec![
            (
                "vehicle.mass_glider_kg",
                self.mass_glider_kg,
                Range::Within(50.0, 40_000.0),
            ),
            (
                "vehicle.drag_coefficient",
                self.drag_coefficient,
                Range::Within(0.0, 2.0),
            ),
            (
                "vehicle.frontal_area_m2",
                self.frontal_area_m2,
                Range::Within(0.0, 15.0),
            ),
            (
                "vehicle.rolling_resistance",
                self.rolling_resistance,
                Range::Within(0.0, 0.1),
            ),
            (
                "vehicle.wheel_radius_m",
                self.wheel_radius_m,
                Range::Within(0.1, 1.5),
            ),
            (
                "vehicle.air_density_kg_m3",
                self.air_density_kg_m3,
                Range::Within(0.0, 2.0),
            ),
            (
                "vehicle.gravity_m_s2",
                self.gravity_m_s2,
                Range::Within(1.0, 30.0),
            ),
        ];
        if let Some(m) = self.mass_kg {
            c.push(("vehicle.mass_kg", m, Range::Within(100.0, 50_000.0)));
        }
        c
    }
}

/// The road-load body of a vehicle in SI, as the simulation uses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Road {
    /// Vehicle mass m, kg.
    pub mass_kg: f64,
    /// ½·ρ·C_d·A_f, kg/m (aerodynamic force per v²).
    pub aero_n_per_mps2: f64,
    /// C_r, –.
    pub rolling_resistance: f64,
    /// g, m/s².
    pub gravity_m_s2: f64,
    /// R_wh, m.
    pub wheel_radius_m: f64,
}

impl Road {
    pub fn new(p: &VehicleParams, mass_kg: f64) -> Road {
        Road {
            mass_kg,
            aero_n_per_mps2: 0.5 * p.air_density_kg_m3 * p.drag_coefficient * p.frontal_area_m2,
            rolling_resistance: p.rolling_resistance,
            gravity_m_s2: p.gravity_m_s2,
            wheel_radius_m: p.wheel_radius_m,
        }
    }
}

/// Tractive force at the wheels, N (seed eq 4.36 solved for F_tr), for mean speed `v_mps`,
/// acceleration `a_mps2` and grade (rise/run). Rolling resistance acts only while moving.
pub fn road_tractive_force(r: &Road, v_mps: f64, a_mps2: f64, grade: f64) -> f64 {
    let theta = grade.atan();
    let rolling = if v_mps > 0.0 {
        r.mass_kg * r.gravity_m_s2 * r.rolling_resistance * theta.cos()
    } else {
        0.0
    };
    r.mass_kg * a_mps2
        + r.aero_n_per_mps2 * v_mps * v_mps
        + rolling
        + r.mass_kg * r.gravity_m_s2 * theta.sin()
}

/// Road-load force (aerodynamic + rolling + grade) without the inertial term, N.
pub fn road_resistance_force(r: &Road, v_mps: f64, grade: f64) -> f64 {
    road_tractive_force(r, v_mps, 0.0, grade)
}

/// Wheel speed ω_w = v/R_wh, rad/s.
pub fn road_wheel_speed(r: &Road, v_mps: f64) -> f64 {
    v_mps / r.wheel_radius_m
}

/// Wheel torque T_w = F_tr·R_wh, N·m.
pub fn road_wheel_torque(r: &Road, force_n: f64) -> f64 {
    force_n * r.wheel_radius_m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_at_a_hand_computed_point() {
        let r = Road::new(&VehicleParams::default(), 1450.0);
        // v = 20 m/s, a = 0.5 m/s², 2 % grade.
        let th = 0.02f64.atan();
        let expect = 1450.0 * 0.5
            + 0.5 * 1.2 * 0.3 * 2.0 * 400.0
            + 1450.0 * 9.81 * 0.01 * th.cos()
            + 1450.0 * 9.81 * th.sin();
        assert!((road_tractive_force(&r, 20.0, 0.5, 0.02) - expect).abs() < 1e-9);
        // 725 + 144 + 142.22 + 284.44
        assert!((expect - 1295.66).abs() < 0.1, "{expect}");
    }

    #[test]
    fn no_rolling_resistance_at_standstill() {
        let r = Road::new(&VehicleParams::default(), 1450.0);
        assert_eq!(road_tractive_force(&r, 0.0, 0.0, 0.0), 0.0);
    }
}
