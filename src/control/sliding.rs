//! `sliding`: the analytic optimal control for a constant power request with constant battery
//! parameters (seed §5.1.2, eqs 5.29–5.41). Below a threshold P_req* the engine switches between
//! off (the ISA drives, discharging) and P_ice2 > P_req (the ISA recharges) for the fraction μ
//! of the time that keeps SOC balanced; above it the engine alone is best.
//!
//! The analysis assumes a constant engine intrinsic efficiency e and friction power P_f at the
//! fixed crankshaft speed (ṁ_f = (P_ice + P_f)/(e·H_v), zero when off), a constant machine
//! efficiency η_em (P_b = P_em/η_em motoring, P_em·η_em generating) and constant U_o, R_i. For
//! a design the inputs are taken at the operating point: e = e0(c_m) of the Willans line (its
//! e1 slope neglected), P_f = p_ml·V_d·ω/4π, η_em the ISA's intrinsic efficiency (its Willans
//! loss neglected), U_o and R_i at the initial SOC. For a design whose engine has e1 = 0, whose
//! ISA has no loss term and whose battery has constant parameters the solution is exact, and the
//! numerical solvers must reproduce it.

use serde::Serialize;

use crate::model::battery::{battery_ocv, battery_resistance};
use crate::model::engine::{engine_friction_pme, engine_max_torque, engine_mean_piston_speed};
use crate::model::isa::isa_max_torque;
use crate::model::road::{road_resistance_force, road_wheel_speed};
use crate::model::vehicle::{vehicle_crank_request, Demand, Vehicle};

/// The constants of the constant-power problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlidingInputs {
    /// Power request at the crankshaft P_req, W (> 0).
    pub p_req_w: f64,
    /// Crankshaft speed, rad/s.
    pub omega_radps: f64,
    /// Engine friction power P_f = p_ml·V_d·ω/(4π), W.
    pub friction_power_w: f64,
    /// Engine intrinsic efficiency e, –.
    pub engine_efficiency: f64,
    /// Machine efficiency η_em, –.
    pub machine_efficiency: f64,
    /// Open-circuit voltage U_o, V.
    pub ocv_v: f64,
    /// Internal resistance R_i, Ω.
    pub resistance_ohm: f64,
    /// Capacity Q, C.
    pub capacity_c: f64,
    /// Fuel heating value H_v, J/kg.
    pub lhv_j_per_kg: f64,
}

/// The solution at one power request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlidingSolution {
    /// The threshold below which sliding beats the engine alone, W (eq 5.41).
    pub p_req_star_w: f64,
    /// True when P_req < P_req* (sliding is optimal).
    pub sliding_optimal: bool,
    /// Recharging engine power P_ice2, W (eq 5.35).
    pub p_ice2_w: f64,
    /// Co-state of the two equal minima, kg (eq 5.36).
    pub lambda_kg: f64,
    /// Fraction of the time at P_ice2, – (eq 5.37).
    pub mu: f64,
    /// Discharge current with the engine off I1 and recharge current at P_ice2 I2, A (eqs 5.38–5.39).
    pub current_off_a: f64,
    pub current_on_a: f64,
    /// Mean fuel rate of the sliding control, kg/s (eq 5.40 divided by t_f); NaN where no
    /// sliding arc exists.
    pub fuel_rate_sliding_kg_s: f64,
    /// Fuel rate with the engine alone, kg/s (eq 5.28 divided by t_f).
    pub fuel_rate_engine_alone_kg_s: f64,
    /// Fuel rate of the better of the two, kg/s.
    pub fuel_rate_optimal_kg_s: f64,
    /// 1 − optimal/engine-alone, –.
    pub saving: f64,
}

/// Discharge current with the engine off (the machine gives all of P_req), A (eq 5.38).
pub fn sliding_current_off(s: &SlidingInputs) -> f64 {
    let (u, r) = (s.ocv_v, s.resistance_ohm);
    (u - (u * u - 4.0 * r * s.p_req_w / s.machine_efficiency).sqrt()) / (2.0 * r)
}

/// Current with the engine at `p_ice` ≥ P_req (recharging, negative), A (eq 5.39).
pub fn sliding_current_on(s: &SlidingInputs, p_ice: f64) -> f64 {
    let (u, r) = (s.ocv_v, s.resistance_ohm);
    (u - (u * u - 4.0 * r * (s.p_req_w - p_ice) * s.machine_efficiency).sqrt()) / (2.0 * r)
}

/// Fuel rate of the running engine at `p_ice`, kg/s.
pub fn sliding_engine_fuel_rate(s: &SlidingInputs, p_ice: f64) -> f64 {
    (p_ice + s.friction_power_w) / (s.engine_efficiency * s.lhv_j_per_kg)
}

/// The stationary point of H in the recharging segment for co-state λ, W (eq 5.35).
pub fn sliding_p_ice2(s: &SlidingInputs, lambda: f64) -> f64 {
    let (u, r, q, eta) = (
        s.ocv_v,
        s.resistance_ohm,
        s.capacity_c,
        s.machine_efficiency,
    );
    let ehv = s.engine_efficiency * s.lhv_j_per_kg;
    s.p_req_w - u * u / (4.0 * r * eta) + lambda * lambda * eta * ehv * ehv / (4.0 * r * q * q)
}

/// The co-state at which H(off) = H(P_ice2), kg (eq 5.36, with P_ml0·ω·V_d = 4π·P_f):
/// λ = −(√(U² − 4R·P/η) + 2·√(R·(η²·(P + P_f) − P)/η))·Q/(η·e·H_v). NaN when
/// η²·(P + P_f) ≤ P (no sliding arc).
pub fn sliding_lambda(s: &SlidingInputs) -> f64 {
    let (u, r, q, eta, p) = (
        s.ocv_v,
        s.resistance_ohm,
        s.capacity_c,
        s.machine_efficiency,
        s.p_req_w,
    );
    let a = (u * u - 4.0 * r * p / eta).sqrt();
    let inner = r * (eta * eta * (p + s.friction_power_w) - p) / eta;
    if inner.is_nan() || inner <= 0.0 || !a.is_finite() {
        return f64::NAN;
    }
    -(a + 2.0 * inner.sqrt()) * q / (eta * s.engine_efficiency * s.lhv_j_per_kg)
}

/// P_req* of eq 5.41 (with P_ml0·ω·V_d = 4π·P_f):
/// [U²(η²−1) − 2η³R·P_f + U·√(U²(η²−1)² + 4η³R·P_f)]/(2Rη³), W.
pub fn sliding_p_req_star(s: &SlidingInputs) -> f64 {
    let (u, r, eta, pf) = (
        s.ocv_v,
        s.resistance_ohm,
        s.machine_efficiency,
        s.friction_power_w,
    );
    let e2 = eta * eta - 1.0;
    let e3 = eta * eta * eta;
    (u * u * e2 - 2.0 * e3 * r * pf + u * (u * u * e2 * e2 + 4.0 * e3 * r * pf).sqrt())
        / (2.0 * r * e3)
}

/// The full solution at the inputs' power request.
pub fn sliding_solution(s: &SlidingInputs) -> SlidingSolution {
    let alone = sliding_engine_fuel_rate(s, s.p_req_w);
    let star = sliding_p_req_star(s);
    let lambda = sliding_lambda(s);
    let p2 = sliding_p_ice2(s, lambda);
    let i1 = sliding_current_off(s);
    let i2 = sliding_current_on(s, p2);
    let mu = i1 / (i1 - i2);
    // The arc exists only with a recharging point above the request (then 0 < μ < 1); past
    // P_req* the stationary point falls below P_req and eq 5.35 no longer describes a sliding arc.
    let ok = lambda.is_finite() && p2 > s.p_req_w && mu > 0.0 && mu < 1.0;
    let sliding = if ok {
        mu * sliding_engine_fuel_rate(s, p2)
    } else {
        f64::NAN
    };
    let sliding_optimal = ok && s.p_req_w < star;
    let best = if sliding_optimal { sliding } else { alone };
    SlidingSolution {
        p_req_star_w: star,
        sliding_optimal,
        p_ice2_w: p2,
        lambda_kg: lambda,
        mu,
        current_off_a: i1,
        current_on_a: i2,
        fuel_rate_sliding_kg_s: sliding,
        fuel_rate_engine_alone_kg_s: alone,
        fuel_rate_optimal_kg_s: best,
        saving: 1.0 - best / alone,
    }
}

/// One row of `hevx sliding`: the operating point of a design cruising on the level at a speed.
#[derive(Debug, Clone, Serialize)]
pub struct SlidingRow {
    pub speed_mph: f64,
    pub cvt_ratio: f64,
    pub engine_speed_rpm: f64,
    pub p_req_kw: f64,
    pub p_req_star_kw: f64,
    pub sliding_optimal: bool,
    pub p_ice2_kw: f64,
    pub lambda_kg: f64,
    pub mu: f64,
    /// Fuel rates, g/s; NaN (null in JSON) where the engine cannot run at the operating point
    /// (below idle, beyond redline), as are P_req*, P_ice2, λ, μ and the saving.
    pub fuel_rate_sliding_g_s: f64,
    pub fuel_rate_engine_alone_g_s: f64,
    /// Saving of the analytic optimum over the engine alone, % (unconstrained by the machines'
    /// ratings; see `within_limits`).
    pub fuel_saving_pct: f64,
    /// True when the operating point and both sliding powers are within the engine's and ISA's
    /// envelopes, so the analytic solution is realisable by this design.
    pub within_limits: bool,
    /// Why the constant-power analysis does not apply here, if it does not (below idle, beyond
    /// the engine or ISA).
    pub note: Option<String>,
}

/// The constant-power inputs of `v` cruising at `speed_mps` on the level at CVT ratio `ratio`.
pub fn sliding_inputs_at_speed(
    v: &Vehicle,
    speed_mps: f64,
    ratio: f64,
) -> (SlidingInputs, Option<String>) {
    let force = road_resistance_force(&v.road, speed_mps, 0.0);
    let omega_w = road_wheel_speed(&v.road, speed_mps);
    let d = Demand {
        dt_s: 1.0,
        speed_mps,
        accel_mps2: 0.0,
        grade: 0.0,
        force_n: force,
        omega_wheel: omega_w,
        torque_wheel: force * v.road.wheel_radius_m,
    };
    let cr = vehicle_crank_request(v, &d, ratio, true);
    sliding_inputs_at(v, cr.omega_crank, cr.torque_crank * cr.omega_crank)
}

/// The constant-power inputs at crankshaft speed `omega` and request `p_req_w`, with a note when
/// the operating point is outside the machines' range.
pub fn sliding_inputs_at(v: &Vehicle, omega: f64, p_req_w: f64) -> (SlidingInputs, Option<String>) {
    let e = &v.engine;
    let cm = engine_mean_piston_speed(e, omega);
    let eff = e.e00 + e.e01 * cm + e.e02 * cm * cm;
    let pf =
        engine_friction_pme(e, omega) * e.displacement_m3 * omega / (4.0 * std::f64::consts::PI);
    let b = &v.battery;
    let soc = b.soc_initial;
    let inputs = SlidingInputs {
        p_req_w,
        omega_radps: omega,
        friction_power_w: pf,
        engine_efficiency: eff,
        machine_efficiency: v.isa.efficiency,
        ocv_v: battery_ocv(b, soc),
        resistance_ohm: battery_resistance(b, soc),
        capacity_c: b.capacity_c,
        lhv_j_per_kg: e.lhv_j_per_kg,
    };
    let note = if omega < e.omega_idle {
        Some("crankshaft below idle: the ISA drives alone".to_string())
    } else if omega > e.omega_max {
        Some("crankshaft above redline".to_string())
    } else if p_req_w > engine_max_torque(e, omega) * omega {
        Some("request beyond the engine's full load".to_string())
    } else if !v.isa.present() {
        Some("no ISA: the engine drives alone".to_string())
    } else if sliding_solution(&inputs).sliding_optimal
        && sliding_solution(&inputs).p_ice2_w > engine_max_torque(e, omega) * omega
    {
        Some("P_ice2 is beyond the engine's full load at this speed".to_string())
    } else {
        let sol = sliding_solution(&inputs);
        let tmax = isa_max_torque(&v.isa, omega) * omega;
        if sol.sliding_optimal && (sol.p_ice2_w - p_req_w > tmax || p_req_w > tmax) {
            Some("the sliding powers exceed the ISA rating".to_string())
        } else {
            None
        }
    };
    (inputs, note)
}

/// `hevx sliding` rows for a list of speeds (mph) at a fixed CVT ratio.
pub fn sliding_table(v: &Vehicle, speeds_mph: &[f64], ratio: f64) -> Vec<SlidingRow> {
    speeds_mph
        .iter()
        .map(|&mph| {
            let (inp, note) = sliding_inputs_at_speed(v, crate::units::mph_to_mps(mph), ratio);
            let sol = sliding_solution(&inp);
            // The analysis holds only where the engine runs (idle to redline) with a positive
            // efficiency; elsewhere (a CVT ratio that overspeeds it, say) its figures are not
            // numbers to print.
            let usable = inp.omega_radps >= v.engine.omega_idle
                && inp.omega_radps <= v.engine.omega_max
                && inp.engine_efficiency > 0.0;
            let shown = |x: f64| if usable { x } else { f64::NAN };
            SlidingRow {
                speed_mph: mph,
                cvt_ratio: ratio,
                engine_speed_rpm: crate::units::radps_to_rpm(inp.omega_radps),
                p_req_kw: inp.p_req_w / 1e3,
                p_req_star_kw: shown(sol.p_req_star_w / 1e3),
                sliding_optimal: usable && sol.sliding_optimal,
                p_ice2_kw: shown(sol.p_ice2_w / 1e3),
                lambda_kg: shown(sol.lambda_kg),
                mu: shown(sol.mu),
                fuel_rate_sliding_g_s: shown(sol.fuel_rate_sliding_kg_s * 1e3),
                fuel_rate_engine_alone_g_s: shown(sol.fuel_rate_engine_alone_kg_s * 1e3),
                fuel_saving_pct: shown(sol.saving * 100.0),
                within_limits: note.is_none(),
                note,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(p: f64) -> SlidingInputs {
        SlidingInputs {
            p_req_w: p,
            omega_radps: 200.0,
            friction_power_w: 3000.0,
            engine_efficiency: 0.45,
            machine_efficiency: 0.9,
            ocv_v: 232.2,
            resistance_ohm: 0.26,
            capacity_c: 39600.0,
            lhv_j_per_kg: 42.8e6,
        }
    }

    /// H(off) and H(P) for a co-state, kg/s.
    fn h_off(s: &SlidingInputs, l: f64) -> f64 {
        -l * sliding_current_off(s) / s.capacity_c
    }
    fn h_on(s: &SlidingInputs, l: f64, p: f64) -> f64 {
        sliding_engine_fuel_rate(s, p) - l * sliding_current_on(s, p) / s.capacity_c
    }

    #[test]
    fn closed_forms_agree_with_brute_force() {
        for p in [2e3, 4e3, 7e3] {
            let s = inputs(p);
            let l = sliding_lambda(&s);
            let p2 = sliding_p_ice2(&s, l);
            // P_ice2 minimises H over the recharging segment (grid search).
            let mut best = (f64::INFINITY, 0.0);
            for i in 0..=200_000 {
                let pp = p + 60e3 * f64::from(i) / 200_000.0;
                let h = h_on(&s, l, pp);
                if h < best.0 {
                    best = (h, pp);
                }
            }
            assert!((best.1 - p2).abs() < 5.0, "P_ice2 {p2} vs grid {}", best.1);
            // The two minima are equal at λ.
            assert!(
                (h_off(&s, l) - h_on(&s, l, p2)).abs() < 1e-12,
                "{} vs {}",
                h_off(&s, l),
                h_on(&s, l, p2)
            );
            // SOC balance: μ·I2 + (1 − μ)·I1 = 0.
            let sol = sliding_solution(&s);
            assert!((sol.mu * sol.current_on_a + (1.0 - sol.mu) * sol.current_off_a).abs() < 1e-9);
        }
    }

    #[test]
    fn p_req_star_is_where_sliding_stops_paying() {
        let s0 = inputs(1.0);
        let star = sliding_p_req_star(&s0);
        // Bisection on the fuel difference, independent of eq 5.41.
        let diff = |p: f64| {
            let sol = sliding_solution(&inputs(p));
            sol.fuel_rate_sliding_kg_s - sol.fuel_rate_engine_alone_kg_s
        };
        let (mut lo, mut hi) = (100.0, 200e3);
        assert!(diff(lo) < 0.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let d = diff(mid);
            if d.is_nan() || d > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        assert!(
            (lo - star).abs() < 1e-6 * star,
            "bisection {lo} vs eq 5.41 {star}"
        );
        assert!(sliding_solution(&inputs(0.5 * star)).sliding_optimal);
        assert!(!sliding_solution(&inputs(1.5 * star)).sliding_optimal);
    }
}
