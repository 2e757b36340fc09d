//! Mean-value SI engine of the dynamic model (seed §4.2.1, eqs 4.40–4.48): electronic throttle
//! lag, intake-manifold filling and emptying, torque production with the 2π/ω_e delay and the
//! crankshaft.
//!
//! `docs/model.md` §10.1 (engine equations) and §10.2 (coefficients T0–T9, M1–M4, the
//! manifold-pressure limit), built on §4.
//!
//! - ETB, eq 4.40: τ_etb·dṁ_th/dt = −ṁ_th + ṁ_th,req ([`throttle_flow_rate`]).
//! - Manifold-pressure limit, eq 4.41: the flow entering the manifold is
//!   min(ṁ_th, ṁ_th,limit(p_m)) ([`throttle_flow_limit`]); hevx takes the limit as compressible
//!   orifice flow through the wide-open throttle, ṁ_max·Ψ(p_m/p_amb)/Ψ_crit, which falls to zero as
//!   the manifold approaches ambient pressure (the shape of seed Fig. 4.17).
//! - Manifold, eq 4.42: dp_m/dt = (R·T_m/V_m)·(ṁ_in − ṁ_cyl) ([`manifold_pressure_rate`]).
//! - Cylinder air flow, eq 4.43: ṁ_cyl = M1·ω + M2·p + M3·ω·p + M4·ω·p² ([`cylinder_air_flow`]).
//! - Torque production, eq 4.44 with delay t_d = 2π/ω_e (eq 4.45) and bounds 4.46
//!   ([`torque_production`], [`torque_delay`]).
//! - Crankshaft, eq 4.47 J1·dω_e/dt = T_e + T_isa − T_p − B_eng·ω_e, and 4.48 idle ≤ ω_e ≤ redline,
//!   solved together with the driveline in [`super::vehicle`].
//!
//! ## Coefficients the seed does not give
//!
//! **Torque production T0–T6.** Fuel is air/AFR (seed §4.2.1), so with x = ṁ_cyl/ω_e (air per
//! radian) the quasi-static Willans engine of `docs/model.md` §4 is exactly
//! T = V_d/(4π)·[e0(c_m)·p_ma − e1·p_ma² − p_ml(c_m)] with p_ma = κ·x, κ = 4π·H_v/(AFR·V_d).
//! Expanding gives eq 4.44 with the spark advance fixed (its terms T2, T3, T5 folded into T0 and
//! T4) and three added terms that carry the Willans line's speed-dependent efficiency and its e1
//! term — T7·x·ω, T8·x·ω², T9·x² — none of which 4.44 has:
//!
//! | coefficient | value | from |
//! |---|---|---|
//! | T0 | −V_d·p_ml0/(4π) | friction at zero speed |
//! | T1 | e00·H_v/AFR | intrinsic efficiency at c_m = 0 |
//! | T4 | B_eng | the crankshaft damping of eq 4.47 is part of the Willans friction, so it is added back here and the net brake torque at steady state is the quasi-static one |
//! | T6 | −V_d·p_ml2·S²/(4π³) | speed-squared friction |
//! | T7 | e01·S·H_v/(π·AFR) | e0's c_m term |
//! | T8 | e02·S²·H_v/(π²·AFR) | e0's c_m² term |
//! | T9 | −e1·κ·H_v/AFR | the e1·p_ma² term |
//!
//! The steady-state torque at a given fuel flow is therefore the quasi-static torque to rounding
//! (tested), and the ECU's air request for a torque is the quasi-static fuel rate × AFR
//! ([`air_request_for_torque`], which calls [`engine_fuel_rate`]).
//!
//! **Cylinder air flow M1–M4.** At steady state ṁ_cyl = ṁ_th, so fuel and torque do not depend
//! on them; only the manifold's filling time and the full-load breathing do. hevx uses
//! speed-density with a constant effective volumetric efficiency, M1 = M2 = M4 = 0 and
//! M3 = max_ω[ṁ_wot(ω)/ω]/p_wot, where ṁ_wot(ω) is the air the quasi-static engine burns at full
//! load and p_wot = `wot_manifold_pressure_ratio`·p_amb: the engine breathes its full-load air
//! with the manifold at or below p_wot at every speed. (The effective volumetric efficiency this
//! implies, up to ≈ 1.3 at 6000 rev/min, absorbs that the Willans coefficients are a fuel map
//! rather than an air map.) All four are design-file keys.
//!
//! **Manifold-pressure limit.** ṁ_max is chosen so that the limit equals the largest full-load
//! air flow at p_m = p_wot; it binds only in transients that fill the manifold toward ambient.

use serde::{Deserialize, Serialize};

use crate::check::Range;
use crate::model::engine::{engine_fuel_rate, engine_max_torque, engine_min_torque, Engine};

/// `[dynamic.engine]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineDynParams {
    /// ETB time constant τ_etb, s. Baseline 0.06 (seed Table B.1).
    pub etb_time_constant_s: f64,
    /// Intake-manifold volume V_m, L. Baseline 2.2 (seed Table B.1: 0.0022 m³).
    pub manifold_volume_l: f64,
    /// Manifold air temperature T_m, K. Baseline 298 (assumed: 25 °C).
    pub manifold_temperature_k: f64,
    /// Gas constant of air R_m, J/(kg·K). Baseline 287.
    pub gas_constant_j_kg_k: f64,
    /// Ambient pressure p_amb, Pa. Baseline 101 325 (assumed: sea level).
    pub ambient_pressure_pa: f64,
    /// Air-fuel ratio, –. Baseline 14.7 (stoichiometric, seed §4.2.1).
    pub air_fuel_ratio: f64,
    /// Manifold pressure at full load as a fraction of ambient, –, used to fit M3 and the
    /// throttle's flow capacity. Baseline 0.95 (assumed).
    pub wot_manifold_pressure_ratio: f64,
    /// Cylinder air-flow coefficients [M1 kg/rad, M2 kg/(s·Pa), M3 kg/(rad·Pa), M4 kg/(rad·Pa²)]
    /// of eq 4.43. Baseline: fitted (see the module docs); set to override.
    pub cylinder_flow_coefficients: Option<[f64; 4]>,
    /// Flow capacity ṁ_max of the wide-open throttle at choked flow, kg/s. Baseline: fitted (the
    /// largest full-load air flow at p_wot); set to override.
    pub throttle_max_flow_kg_s: Option<f64>,
    /// Lumped inertia of engine, ISA and TC pump J1, kg·m² (N·m·s²/rad). Baseline 0.0843
    /// (seed Table B.1).
    pub crank_inertia_kg_m2: f64,
    /// Engine damping coefficient B_eng, N·m·s/rad. Baseline 0.1 (seed Table B.1).
    pub damping_nm_s_rad: f64,
    /// Crankshaft speed at which a cranked engine fires, rev/min. Baseline 400 (assumed).
    pub fire_speed_rpm: f64,
    /// Crankshaft speed below which a running engine stalls, rev/min. Baseline 250 (assumed).
    pub stall_speed_rpm: f64,
    /// Gain of the ECU's idle-speed governor, N·m per rad/s below idle. Baseline 0.5 (assumed;
    /// slow enough for the ETB, manifold and production delays).
    pub idle_governor_gain_nm_s_rad: f64,
}

impl Default for EngineDynParams {
    fn default() -> Self {
        EngineDynParams {
            etb_time_constant_s: 0.06,
            manifold_volume_l: 2.2,
            manifold_temperature_k: 298.0,
            gas_constant_j_kg_k: 287.0,
            ambient_pressure_pa: 101_325.0,
            air_fuel_ratio: 14.7,
            wot_manifold_pressure_ratio: 0.95,
            cylinder_flow_coefficients: None,
            throttle_max_flow_kg_s: None,
            crank_inertia_kg_m2: 0.0843,
            damping_nm_s_rad: 0.1,
            fire_speed_rpm: 400.0,
            stall_speed_rpm: 250.0,
            idle_governor_gain_nm_s_rad: 0.5,
        }
    }
}

/// Torque-production coefficients of eq 4.44 (extended, see the module docs), SI:
/// T = T0 + T1·x + T4·ω + T6·ω² + T7·x·ω + T8·x·ω² + T9·x², x = ṁ_cyl/ω in kg/rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TorqueCoefficients {
    /// N·m.
    pub t0: f64,
    /// N·m·rad/kg (J/kg).
    pub t1: f64,
    /// N·m·s/rad.
    pub t4: f64,
    /// N·m·s²/rad².
    pub t6: f64,
    /// J·s/kg.
    pub t7: f64,
    /// J·s²/kg.
    pub t8: f64,
    /// N·m·rad²/kg².
    pub t9: f64,
}

/// The dynamic engine in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynEngine {
    /// The quasi-static engine it extends.
    pub qs: Engine,
    pub tau_etb: f64,
    /// R_m·T_m/V_m, Pa/kg.
    pub rt_over_v: f64,
    pub p_amb: f64,
    pub afr: f64,
    /// M1..M4 of eq 4.43.
    pub m: [f64; 4],
    /// ṁ_max, kg/s.
    pub throttle_max_flow: f64,
    pub torque: TorqueCoefficients,
    /// J1, kg·m².
    pub j1: f64,
    /// B_eng, N·m·s/rad.
    pub damping: f64,
    /// rad/s.
    pub omega_fire: f64,
    /// rad/s.
    pub omega_stall: f64,
    /// N·m per rad/s.
    pub idle_gain: f64,
}

/// Ratio of specific heats of air.
const GAMMA: f64 = 1.4;

/// Normalised compressible-flow function Ψ(p_r)/Ψ(p_crit) of an orifice, –: 1 while choked,
/// falling to 0 at p_r = 1.
pub fn throttle_flow_function(pr: f64) -> f64 {
    let psi = |p: f64| {
        (2.0 * GAMMA / (GAMMA - 1.0) * (p.powf(2.0 / GAMMA) - p.powf((GAMMA + 1.0) / GAMMA)))
            .max(0.0)
            .sqrt()
    };
    let p_crit = (2.0 / (GAMMA + 1.0)).powf(GAMMA / (GAMMA - 1.0));
    if pr >= 1.0 {
        0.0
    } else if pr <= p_crit {
        1.0
    } else {
        psi(pr) / psi(p_crit)
    }
}

/// Air the quasi-static engine burns at full load at ω, kg/s.
pub fn full_load_air_flow(qs: &Engine, afr: f64, omega: f64) -> f64 {
    afr * engine_fuel_rate(qs, omega, engine_max_torque(qs, omega), false)
}

impl DynEngine {
    /// Builds the dynamic engine, fitting what the seed leaves open (module docs).
    pub fn new(qs: &Engine, p: &EngineDynParams) -> DynEngine {
        let vd = qs.displacement_m3;
        let s = qs.stroke_m;
        let pi = std::f64::consts::PI;
        let hv_afr = qs.lhv_j_per_kg / p.air_fuel_ratio;
        let kappa = 4.0 * pi * qs.lhv_j_per_kg / (p.air_fuel_ratio * vd);
        let torque = TorqueCoefficients {
            t0: -vd * qs.pml0 / (4.0 * pi),
            t1: qs.e00 * hv_afr,
            t4: p.damping_nm_s_rad,
            t6: -vd * qs.pml2 * s * s / (4.0 * pi.powi(3)),
            t7: qs.e01 * s * hv_afr / pi,
            t8: qs.e02 * s * s * hv_afr / (pi * pi),
            t9: -qs.e1 * kappa * hv_afr,
        };
        // Full-load breathing: the largest air per radian and the largest air flow.
        let n = 400;
        let (mut max_per_rad, mut max_flow) = (0.0_f64, 0.0_f64);
        for i in 0..=n {
            let w = qs.omega_idle + (qs.omega_max - qs.omega_idle) * f64::from(i) / f64::from(n);
            let m = full_load_air_flow(qs, p.air_fuel_ratio, w);
            if m.is_finite() {
                max_per_rad = max_per_rad.max(m / w);
                max_flow = max_flow.max(m);
            }
        }
        let p_wot = p.wot_manifold_pressure_ratio * p.ambient_pressure_pa;
        let m = p
            .cylinder_flow_coefficients
            .unwrap_or([0.0, 0.0, max_per_rad / p_wot, 0.0]);
        let throttle_max_flow = p
            .throttle_max_flow_kg_s
            .unwrap_or(max_flow / throttle_flow_function(p.wot_manifold_pressure_ratio));
        let rpm = crate::units::RADPS_PER_RPM;
        DynEngine {
            qs: *qs,
            tau_etb: p.etb_time_constant_s,
            rt_over_v: p.gas_constant_j_kg_k * p.manifold_temperature_k
                / (p.manifold_volume_l * 1e-3),
            p_amb: p.ambient_pressure_pa,
            afr: p.air_fuel_ratio,
            m,
            throttle_max_flow,
            torque,
            j1: p.crank_inertia_kg_m2,
            damping: p.damping_nm_s_rad,
            omega_fire: p.fire_speed_rpm * rpm,
            omega_stall: p.stall_speed_rpm * rpm,
            idle_gain: p.idle_governor_gain_nm_s_rad,
        }
    }
}

/// dṁ_th/dt of the electronic throttle, kg/s² (eq 4.40).
pub fn throttle_flow_rate(e: &DynEngine, m_th: f64, m_th_req: f64) -> f64 {
    (m_th_req - m_th) / e.tau_etb
}

/// Upper limit of the flow through the throttle at manifold pressure p_m, kg/s (eq 4.41).
pub fn throttle_flow_limit(e: &DynEngine, p_m: f64) -> f64 {
    e.throttle_max_flow * throttle_flow_function(p_m / e.p_amb)
}

/// Air flow into the cylinders, kg/s (eq 4.43), never negative.
pub fn cylinder_air_flow(e: &DynEngine, omega: f64, p_m: f64) -> f64 {
    let [m1, m2, m3, m4] = e.m;
    (m1 * omega + m2 * p_m + m3 * omega * p_m + m4 * omega * p_m * p_m).max(0.0)
}

/// dp_m/dt of the intake manifold, Pa/s (eq 4.42), for the flow entering through the throttle
/// and the flow leaving into the cylinders.
pub fn manifold_pressure_rate(e: &DynEngine, m_in: f64, m_cyl: f64) -> f64 {
    e.rt_over_v * (m_in - m_cyl)
}

/// Torque-production delay t_d = 2π/ω_e, s (eq 4.45), for ω_e at or above the stall speed.
pub fn torque_delay(e: &DynEngine, omega: f64) -> f64 {
    2.0 * std::f64::consts::PI / omega.max(e.omega_stall)
}

/// Produced torque T_e of eq 4.44 for the delayed cylinder air flow `m_cyl_delayed` at ω, N·m,
/// within the bounds of eq 4.46 (the quasi-static full-load and fuel-cut torques) shifted by the
/// crankshaft damping B_eng·ω it includes. With `fuel_cut` the injectors are off and the engine
/// gives its motoring drag.
pub fn torque_production(e: &DynEngine, omega: f64, m_cyl_delayed: f64, fuel_cut: bool) -> f64 {
    let c = &e.torque;
    let w = omega.max(e.omega_stall);
    let friction = c.t0 + c.t6 * w * w;
    let t = if fuel_cut {
        friction
    } else {
        // Beyond the vertex of the Willans quadratic more air gives no more torque.
        let slope = c.t1 + c.t7 * w + c.t8 * w * w;
        let mut x = m_cyl_delayed.max(0.0) / w;
        if c.t9 < 0.0 {
            x = x.min(-slope / (2.0 * c.t9));
        }
        friction + x * slope + c.t9 * x * x
    };
    let qs = &e.qs;
    let hi = engine_max_torque(qs, omega.clamp(qs.omega_idle, qs.omega_max));
    let lo = engine_min_torque(qs, w);
    t.clamp(lo, hi.max(lo)) + c.t4 * omega
}

/// Steady-state air flow the ECU requests for net engine torque `torque` at ω, kg/s: the
/// quasi-static fuel rate (`docs/model.md` §4) times the air-fuel ratio; the full-load air above
/// the full-load torque.
pub fn air_request_for_torque(e: &DynEngine, omega: f64, torque: f64) -> f64 {
    let qs = &e.qs;
    let w = omega.clamp(qs.omega_idle, qs.omega_max);
    let t = torque.min(engine_max_torque(qs, w));
    let m = e.afr * engine_fuel_rate(qs, w, t, false);
    if m.is_finite() {
        m
    } else {
        full_load_air_flow(qs, e.afr, w)
    }
}

/// Manifold pressure at which the cylinders take `m_cyl` at ω (eq 4.43 solved for p), Pa.
pub fn manifold_pressure_for_flow(e: &DynEngine, omega: f64, m_cyl: f64) -> f64 {
    let [m1, m2, m3, m4] = e.m;
    // m4·ω·p² + (m2 + m3·ω)·p + m1·ω − ṁ = 0.
    let a = m4 * omega;
    let b = m2 + m3 * omega;
    let c = m1 * omega - m_cyl;
    if a.abs() < 1e-30 {
        if b.abs() < 1e-30 {
            return e.p_amb;
        }
        return -c / b;
    }
    (-b + (b * b - 4.0 * a * c).max(0.0).sqrt()) / (2.0 * a)
}

impl EngineDynParams {
    /// The range of each `[dynamic.engine]` key.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "dynamic.engine.etb_time_constant_s",
                self.etb_time_constant_s,
                Range::Positive,
            ),
            (
                "dynamic.engine.manifold_volume_l",
                self.manifold_volume_l,
                Range::Positive,
            ),
            (
                "dynamic.engine.manifold_temperature_k",
                self.manifold_temperature_k,
                Range::Positive,
            ),
            (
                "dynamic.engine.gas_constant_j_kg_k",
                self.gas_constant_j_kg_k,
                Range::Positive,
            ),
            (
                "dynamic.engine.ambient_pressure_pa",
                self.ambient_pressure_pa,
                Range::Positive,
            ),
            (
                "dynamic.engine.air_fuel_ratio",
                self.air_fuel_ratio,
                Range::Positive,
            ),
            (
                "dynamic.engine.wot_manifold_pressure_ratio",
                self.wot_manifold_pressure_ratio,
                Range::Fraction,
            ),
            (
                "dynamic.engine.crank_inertia_kg_m2",
                self.crank_inertia_kg_m2,
                Range::Positive,
            ),
            (
                "dynamic.engine.damping_nm_s_rad",
                self.damping_nm_s_rad,
                Range::NonNegative,
            ),
            (
                "dynamic.engine.fire_speed_rpm",
                self.fire_speed_rpm,
                Range::Positive,
            ),
            (
                "dynamic.engine.stall_speed_rpm",
                self.stall_speed_rpm,
                Range::Positive,
            ),
            (
                "dynamic.engine.idle_governor_gain_nm_s_rad",
                self.idle_governor_gain_nm_s_rad,
                Range::NonNegative,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::engine::EngineParams;
    use crate::units::rpm_to_radps;

    fn engine() -> DynEngine {
        DynEngine::new(
            &Engine::new(&EngineParams::default()),
            &EngineDynParams::default(),
        )
    }

    #[test]
    fn steady_torque_reproduces_the_willans_engine() {
        // Quasi-static: fuel for (ω, T) by solving the Willans quadratic. Dynamic: torque from
        // the air through the expanded coefficients. They must agree to rounding.
        let e = engine();
        let mut worst: f64 = 0.0;
        for rpm in [750.0, 1000.0, 1500.0, 2200.0, 3000.0, 4500.0, 6000.0] {
            let w = rpm_to_radps(rpm);
            let tmax = engine_max_torque(&e.qs, w);
            for frac in [0.0, 0.05, 0.2, 0.5, 0.8, 1.0] {
                let t = tmax * frac;
                let air = e.afr * engine_fuel_rate(&e.qs, w, t, false);
                let net = torque_production(&e, w, air, false) - e.damping * w;
                worst = worst.max((net - t).abs());
            }
        }
        assert!(worst < 1e-9, "largest torque difference {worst} N·m");
        // Fuel cut gives the quasi-static motoring drag.
        let w = rpm_to_radps(2500.0);
        let drag = torque_production(&e, w, 0.0, true) - e.damping * w;
        assert!((drag - engine_min_torque(&e.qs, w)).abs() < 1e-9);
        // Bounds 4.46: far more air than full load still gives the full-load torque.
        let t = torque_production(&e, w, 1.0, false) - e.damping * w;
        assert!((t - engine_max_torque(&e.qs, w)).abs() < 1e-9);
    }

    #[test]
    fn hand_computed_coefficients() {
        let e = engine();
        // T0 = −V_d·p_ml0/(4π) = −2.2e-3·239882/(4π) = −41.996 N·m.
        assert!((e.torque.t0 + 41.996).abs() < 1e-3, "{}", e.torque.t0);
        // T1 = e00·H_v/AFR = 0.4851·42.8e6/14.7 = 1.412400e6 J/kg.
        assert!((e.torque.t1 / 1.412400e6 - 1.0).abs() < 1e-5);
        // RT/V = 287·298/0.0022 = 3.8875e7 Pa/kg.
        assert!((e.rt_over_v / 3.8875e7 - 1.0).abs() < 1e-4);
    }

    #[test]
    fn full_load_breathing_fits_below_the_wot_pressure() {
        let e = engine();
        let p_wot = 0.95 * e.p_amb;
        let mut at_limit = false;
        for i in 0..=50 {
            let w = e.qs.omega_idle + (e.qs.omega_max - e.qs.omega_idle) * f64::from(i) / 50.0;
            let m = full_load_air_flow(&e.qs, e.afr, w);
            let p = manifold_pressure_for_flow(&e, w, m);
            assert!(p <= p_wot * (1.0 + 1e-9), "{w}: {p}");
            // The throttle can supply it at that pressure (eq 4.41 does not bind at steady state).
            assert!(throttle_flow_limit(&e, p) >= m * (1.0 - 1e-9));
            at_limit |= (p / p_wot - 1.0).abs() < 0.01;
            // Steady manifold: ṁ_cyl at that pressure is ṁ.
            assert!((cylinder_air_flow(&e, w, p) - m).abs() < 1e-12);
        }
        assert!(at_limit);
        // Choked and ambient ends of the flow function.
        assert_eq!(throttle_flow_function(0.3), 1.0);
        assert_eq!(throttle_flow_function(1.0), 0.0);
        // Ψ(0.95)/Ψ(0.5283) by hand: sqrt(7·(0.95^1.4286 − 0.95^1.7143)) / 0.6847 = 0.4485.
        assert!((throttle_flow_function(0.95) - 0.4485).abs() < 2e-3);
    }

    #[test]
    fn air_request_is_the_quasi_static_fuel() {
        let e = engine();
        let w = rpm_to_radps(1800.0);
        let air = air_request_for_torque(&e, w, 60.0);
        let fuel = engine_fuel_rate(&e.qs, w, 60.0, false);
        assert!((air - 14.7 * fuel).abs() < 1e-15);
        // Delay at 3000 rev/min: 2π/314.16 = 20 ms.
        assert!((torque_delay(&e, rpm_to_radps(3000.0)) - 0.02).abs() < 1e-9);
    }
}
