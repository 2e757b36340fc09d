//! Internal combustion engine: the Willans line scaled by displacement (seed §4.1.1,
//! eqs 4.4–4.12; `docs/model.md` §4).
//!
//! Normalised variables: mean piston speed c_m = S·ω/π (4.5); fuel mean effective pressure
//! p_ma = 4π·H_v·ṁ_f/(V_d·ω) (4.6); brake mean effective pressure p_me = 4π·T/V_d (4.7).
//! Willans line p_me = e·p_ma − p_ml (4.9) with e = e0(c_m) − e1·p_ma (4.10),
//! e0 = e00 + e01·c_m + e02·c_m², p_ml = p_ml0 + p_ml2·c_m² (4.11). Full load
//! p_me,max = Σ p_i·c_m^i (4.12). The same normalised coefficients serve every displacement;
//! 4 cylinders with bore = stroke fix S = (4·V_d/(π·z))^(1/3).

use serde::{Deserialize, Serialize};

use crate::check::Range;
use crate::units::{M3_PER_L, PA_PER_BAR, RADPS_PER_RPM};

/// `[engine]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineParams {
    /// Displacement V_d, L. Baseline 2.2 L (seed §4.1). Range [0.05, 20] L.
    pub displacement_l: f64,
    /// Number of cylinders z, –. Baseline 4. Bore = stroke. Range [1, 16].
    pub cylinders: u32,
    /// Idle speed, rev/min. Baseline 750 (seed Table B.1). Fixed under scaling. Range
    /// [100, 5000] rev/min, below `redline_rpm`.
    pub idle_rpm: f64,
    /// Redline (maximum) speed, rev/min. Baseline 6000 (seed Table B.1). Fixed under scaling.
    /// Range [500, 20 000] rev/min, above `idle_rpm`.
    pub redline_rpm: f64,
    /// Willans e00, –. Baseline 0.4851 (CO2MPAS naturally aspirated SI set). Together with e01
    /// and e02 the intrinsic efficiency e0(c_m) must lie in (0, 1] from idle to redline, and
    /// high enough there for the unloaded engine to have a fuel rate (e0² ≥ 4·e1·p_ml).
    pub willans_e00: f64,
    /// Willans e01, s/m. Baseline 0.01193.
    pub willans_e01: f64,
    /// Willans e02, s²/m². Baseline −0.00065.
    pub willans_e02: f64,
    /// Willans e1 (slope of e with p_ma), 1/bar. Baseline 0.00385. Range [0, 0.1] 1/bar.
    pub willans_e1_per_bar: f64,
    /// Friction mean effective pressure p_ml0, bar. Baseline 2.39882.
    pub willans_pml0_bar: f64,
    /// Friction mean effective pressure p_ml2, bar·s²/m². Baseline 0.00286. With p_ml0 the
    /// friction p_ml(c_m) must not be negative from idle to redline.
    pub willans_pml2_bar: f64,
    /// Full-load curve p_me,max = p0 + p1·c_m + p2·c_m² + p3·c_m³, bar with c_m in m/s.
    /// Baseline [5.2509, 1.81954, −0.155398, 0.00397503] (fit to 150 N·m at idle, 209 N·m at
    /// 3000 rev/min, 119 kW at 6000 rev/min for 2.2 L). Must be positive from idle to redline.
    pub wot_pme_bar: [f64; 4],
    /// Fuel lower heating value H_v, MJ/kg. Baseline 42.8 (gasoline). Range [10, 150] MJ/kg.
    pub fuel_lhv_mj_per_kg: f64,
    /// Fuel density, kg/L. Baseline 0.749 (gasoline). Range [0.05, 1.5] kg/L.
    pub fuel_density_kg_per_l: f64,
}

impl Default for EngineParams {
    fn default() -> Self {
        EngineParams {
            displacement_l: 2.2,
            cylinders: 4,
            idle_rpm: 750.0,
            redline_rpm: 6000.0,
            willans_e00: 0.4851,
            willans_e01: 0.01193,
            willans_e02: -0.00065,
            willans_e1_per_bar: 0.00385,
            willans_pml0_bar: 2.39882,
            willans_pml2_bar: 0.00286,
            wot_pme_bar: [5.2509, 1.81954, -0.155398, 0.00397503],
            fuel_lhv_mj_per_kg: 42.8,
            fuel_density_kg_per_l: 0.749,
        }
    }
}

/// Speeds from idle to redline at which [`EngineParams::cross_checks`] tests the map.
const MAP_CHECK_SPEEDS: u32 = 129;

impl EngineParams {
    /// The range of each `[engine]` key (documented with the key).
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        let mut c = vec![
            (
                "engine.displacement_l",
                self.displacement_l,
                Range::Within(0.05, 20.0),
            ),
            (
                "engine.cylinders",
                f64::from(self.cylinders),
                Range::Within(1.0, 16.0),
            ),
            (
                "engine.idle_rpm",
                self.idle_rpm,
                Range::Within(100.0, 5000.0),
            ),
            (
                "engine.redline_rpm",
                self.redline_rpm,
                Range::Within(500.0, 20_000.0),
            ),
            ("engine.willans_e00", self.willans_e00, Range::Finite),
            ("engine.willans_e01", self.willans_e01, Range::Finite),
            ("engine.willans_e02", self.willans_e02, Range::Finite),
            (
                "engine.willans_e1_per_bar",
                self.willans_e1_per_bar,
                Range::Within(0.0, 0.1),
            ),
            (
                "engine.willans_pml0_bar",
                self.willans_pml0_bar,
                Range::Finite,
            ),
            (
                "engine.willans_pml2_bar",
                self.willans_pml2_bar,
                Range::Finite,
            ),
            (
                "engine.fuel_lhv_mj_per_kg",
                self.fuel_lhv_mj_per_kg,
                Range::Within(10.0, 150.0),
            ),
            (
                "engine.fuel_density_kg_per_l",
                self.fuel_density_kg_per_l,
                Range::Within(0.05, 1.5),
            ),
        ];
        const WOT_KEYS: [&str; 4] = [
            "engine.wot_pme_bar[0]",
            "engine.wot_pme_bar[1]",
            "engine.wot_pme_bar[2]",
            "engine.wot_pme_bar[3]",
        ];
        for (key, x) in WOT_KEYS.iter().zip(self.wot_pme_bar) {
            c.push((*key, x, Range::Finite));
        }
        c
    }

    /// The checks that relate `[engine]` keys, at every one of 129 speeds from idle to redline:
    /// idle below redline; friction p_ml(c_m) ≥ 0; intrinsic efficiency e0(c_m) in (0, 1] and a
    /// Willans line with a solution for the unloaded engine (e0² ≥ 4·e1·p_ml, so that the fuel
    /// rate exists and is positive wherever the engine runs, eq 4.9); full-load p_me,max > 0
    /// (eq 4.12). The key at fault and why, with the speed where it fails.
    pub fn cross_checks(&self) -> Result<(), (&'static str, String)> {
        if self.redline_rpm <= self.idle_rpm {
            let how = if self.redline_rpm < self.idle_rpm {
                "is below"
            } else {
                "is not above"
            };
            return Err((
                "engine.redline_rpm",
                format!(
                    "value {} {how} engine.idle_rpm = {}: the engine needs a speed range",
                    self.redline_rpm, self.idle_rpm
                ),
            ));
        }
        let e = Engine::new(self);
        let n = MAP_CHECK_SPEEDS;
        for i in 0..n {
            let rpm = self.idle_rpm
                + (self.redline_rpm - self.idle_rpm) * f64::from(i) / f64::from(n - 1);
            let w = rpm * RADPS_PER_RPM;
            let cm = engine_mean_piston_speed(&e, w);
            let at = format!("at {rpm:.0} rev/min (mean piston speed {cm:.2} m/s)");
            let pml = e.pml0 + e.pml2 * cm * cm;
            if pml < 0.0 {
                return Err((
                    "engine.willans_pml0_bar",
                    format!(
                        "friction p_ml = willans_pml0_bar + willans_pml2_bar·c_m² is {:.4} bar \
                         {at}; it must not be negative from idle to redline (willans_pml0_bar \
                         = {}, willans_pml2_bar = {})",
                        pml / PA_PER_BAR,
                        self.willans_pml0_bar,
                        self.willans_pml2_bar
                    ),
                ));
            }
            let e0 = e.e00 + cm * (e.e01 + cm * e.e02);
            if !(e0 > 0.0 && e0 <= 1.0) {
                return Err((
                    "engine.willans_e00",
                    format!(
                        "Willans efficiency e0 = willans_e00 + willans_e01·c_m + \
                         willans_e02·c_m² is {e0:.4} {at}; it must be in (0, 1] from idle to \
                         redline (willans_e00 = {}, willans_e01 = {}, willans_e02 = {})",
                        self.willans_e00, self.willans_e01, self.willans_e02
                    ),
                ));
            }
            if e0 * e0 < 4.0 * e.e1 * pml {
                return Err((
                    "engine.willans_e00",
                    format!(
                        "the Willans line has no fuel rate for the unloaded engine {at}: \
                         e0² = {:.4} is below 4·e1·p_ml = {:.4} (willans_e00 = {}, \
                         willans_e1_per_bar = {}, willans_pml0_bar = {})",
                        e0 * e0,
                        4.0 * e.e1 * pml,
                        self.willans_e00,
                        self.willans_e1_per_bar,
                        self.willans_pml0_bar
                    ),
                ));
            }
            let wot = e.wot[0] + cm * (e.wot[1] + cm * (e.wot[2] + cm * e.wot[3]));
            if wot.is_nan() || wot <= 0.0 {
                return Err((
                    "engine.wot_pme_bar",
                    format!(
                        "full-load p_me,max = Σ wot_pme_bar[i]·c_m^i is {:.4} bar {at}; it must \
                         be positive from idle to redline (wot_pme_bar = {:?})",
                        wot / PA_PER_BAR,
                        self.wot_pme_bar
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The engine in SI, derived once from [`EngineParams`]; the simulation and the GPU packing use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Engine {
    /// Displacement V_d, m³.
    pub displacement_m3: f64,
    /// Stroke S, m.
    pub stroke_m: f64,
    /// Idle speed, rad/s.
    pub omega_idle: f64,
    /// Redline speed, rad/s.
    pub omega_max: f64,
    pub e00: f64,
    pub e01: f64,
    pub e02: f64,
    /// e1, 1/Pa.
    pub e1: f64,
    /// p_ml0, Pa.
    pub pml0: f64,
    /// p_ml2, Pa·s²/m².
    pub pml2: f64,
    /// Full-load coefficients, Pa·(s/m)^i.
    pub wot: [f64; 4],
    /// H_v, J/kg.
    pub lhv_j_per_kg: f64,
    /// Fuel density, kg/L.
    pub fuel_density_kg_per_l: f64,
}

impl Engine {
    pub fn new(p: &EngineParams) -> Engine {
        let vd = p.displacement_l * M3_PER_L;
        let z = f64::from(p.cylinders.max(1));
        Engine {
            displacement_m3: vd,
            stroke_m: (4.0 * vd / (std::f64::consts::PI * z)).cbrt(),
            omega_idle: p.idle_rpm * RADPS_PER_RPM,
            omega_max: p.redline_rpm * RADPS_PER_RPM,
            e00: p.willans_e00,
            e01: p.willans_e01,
            e02: p.willans_e02,
            e1: p.willans_e1_per_bar / PA_PER_BAR,
            pml0: p.willans_pml0_bar * PA_PER_BAR,
            pml2: p.willans_pml2_bar * PA_PER_BAR,
            wot: p.wot_pme_bar.map(|x| x * PA_PER_BAR),
            lhv_j_per_kg: p.fuel_lhv_mj_per_kg * 1e6,
            fuel_density_kg_per_l: p.fuel_density_kg_per_l,
        }
    }
}

/// Mean piston speed c_m = S·ω/π, m/s (eq 4.5).
pub fn engine_mean_piston_speed(e: &Engine, omega: f64) -> f64 {
    e.stroke_m * omega / std::f64::consts::PI
}

/// Brake mean effective pressure for a torque, Pa (eq 4.7).
pub fn engine_pme(e: &Engine, torque: f64) -> f64 {
    4.0 * std::f64::consts::PI * torque / e.displacement_m3
}

/// Torque for a brake mean effective pressure, N·m (eq 4.7 inverted).
pub fn engine_torque_from_pme(e: &Engine, pme: f64) -> f64 {
    pme * e.displacement_m3 / (4.0 * std::f64::consts::PI)
}

/// Friction mean effective pressure p_ml(c_m), Pa (eq 4.11).
pub fn engine_friction_pme(e: &Engine, omega: f64) -> f64 {
    let cm = engine_mean_piston_speed(e, omega);
    e.pml0 + e.pml2 * cm * cm
}

/// Full-load (wide-open-throttle) torque at crankshaft speed ω, N·m (eq 4.12); 0 outside
/// [idle, redline].
pub fn engine_max_torque(e: &Engine, omega: f64) -> f64 {
    if omega < e.omega_idle * (1.0 - 1e-9) || omega > e.omega_max * (1.0 + 1e-9) {
        return 0.0;
    }
    let cm = engine_mean_piston_speed(e, omega);
    let pme = e.wot[0] + cm * (e.wot[1] + cm * (e.wot[2] + cm * e.wot[3]));
    engine_torque_from_pme(e, pme)
}

/// Most negative torque of the running engine with fuel cut (motoring drag −p_ml·V_d/4π), N·m.
pub fn engine_min_torque(e: &Engine, omega: f64) -> f64 {
    -engine_torque_from_pme(e, engine_friction_pme(e, omega))
}

/// Fuel mass flow of the running engine at (ω, T), kg/s. For T > 0, and for T = 0 at idle, the
/// smaller root of e1·p_ma² − e0·p_ma + (p_me + p_ml) = 0 gives p_ma, and
/// ṁ_f = p_ma·V_d·ω/(4π·H_v). `fuel_cut` (T ≤ 0 with the engine driven by the wheels) gives 0.
/// Returns NaN where the Willans line has no solution (far beyond full load) or no physical one
/// (e0 ≤ 0, or a negative fuel pressure, as far beyond redline): a fuel rate is never negative.
pub fn engine_fuel_rate(e: &Engine, omega: f64, torque: f64, fuel_cut: bool) -> f64 {
    if fuel_cut && torque <= 0.0 {
        return 0.0;
    }
    let cm = engine_mean_piston_speed(e, omega);
    let e0 = e.e00 + cm * (e.e01 + cm * e.e02);
    if e0.is_nan() || e0 <= 0.0 || omega.is_nan() || omega < 0.0 {
        return f64::NAN;
    }
    let pml = e.pml0 + e.pml2 * cm * cm;
    let pme = engine_pme(e, torque.max(0.0));
    let c = pme + pml;
    let pma = if e.e1.abs() < 1e-30 {
        c / e0
    } else {
        let disc = e0 * e0 - 4.0 * e.e1 * c;
        if disc < 0.0 {
            return f64::NAN;
        }
        // Smaller root, written to avoid cancellation: 2c/(e0 + √disc).
        2.0 * c / (e0 + disc.sqrt())
    };
    if pma.is_nan() || pma < 0.0 {
        return f64::NAN;
    }
    pma * e.displacement_m3 * omega / (4.0 * std::f64::consts::PI * e.lhv_j_per_kg)
}

/// Brake efficiency T·ω/(ṁ_f·H_v) at (ω, T > 0), –.
pub fn engine_efficiency(e: &Engine, omega: f64, torque: f64) -> f64 {
    torque * omega / (engine_fuel_rate(e, omega, torque, false) * e.lhv_j_per_kg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::rpm_to_radps;

    fn base() -> Engine {
        Engine::new(&EngineParams::default())
    }

    #[test]
    fn stroke_for_bore_equal_stroke() {
        // (4·2.2e-3/(π·4))^(1/3) = 0.08879 m
        assert!((base().stroke_m - 0.08879).abs() < 1e-4);
    }

    #[test]
    fn full_load_matches_the_seed_engine() {
        let e = base();
        let t3000 = engine_max_torque(&e, rpm_to_radps(3000.0));
        assert!(
            (t3000 / 209.0 - 1.0).abs() <= 0.005,
            "209 N·m at 3000 rpm: {t3000}"
        );
        let w6000 = rpm_to_radps(6000.0);
        let p6000 = engine_max_torque(&e, w6000) * w6000;
        assert!(
            (p6000 / 119e3 - 1.0).abs() <= 0.005,
            "119 kW at 6000 rpm: {p6000}"
        );
        let t750 = engine_max_torque(&e, rpm_to_radps(750.0));
        assert!(
            (t750 / 150.0 - 1.0).abs() <= 0.005,
            "150 N·m at idle: {t750}"
        );
        assert_eq!(engine_max_torque(&e, rpm_to_radps(6100.0)), 0.0);
        assert_eq!(engine_max_torque(&e, rpm_to_radps(700.0)), 0.0);
    }

    #[test]
    fn peak_brake_efficiency_is_33_to_35_percent() {
        let e = base();
        let mut best: f64 = 0.0;
        for i in 0..=200 {
            let w = e.omega_idle + (e.omega_max - e.omega_idle) * f64::from(i) / 200.0;
            let tmax = engine_max_torque(&e, w);
            for j in 1..=100 {
                best = best.max(engine_efficiency(&e, w, tmax * f64::from(j) / 100.0));
            }
        }
        assert!((0.33..=0.35).contains(&best), "peak efficiency {best}");
    }

    #[test]
    fn fuel_rate_at_hand_computed_points() {
        let e = base();
        // Idle, 750 rpm, T = 0 (worked by hand in bar): c_m = 2.2197 m/s, e0 = 0.50838,
        // p_ml = 2.41291 bar, p_ma = 2·2.41291/(0.50838 + √(0.50838² − 4·0.00385·2.41291))
        // = 4.9297 bar; ṁ = p_ma·V_d·ω/(4π·H_v) = 1.5847e-4 kg/s (0.762 L/h).
        let w = rpm_to_radps(750.0);
        let cm = 0.08879_f64 * w / std::f64::consts::PI;
        let e0 = 0.4851 + 0.01193 * cm - 0.00065 * cm * cm;
        let pml = 2.39882 + 0.00286 * cm * cm;
        let pma_bar = (e0 - (e0 * e0 - 4.0 * 0.00385 * pml).sqrt()) / (2.0 * 0.00385);
        let mdot = pma_bar * 1e5 * 2.2e-3 * w / (4.0 * std::f64::consts::PI * 42.8e6);
        let got = engine_fuel_rate(&e, w, 0.0, false);
        assert!((got / mdot - 1.0).abs() < 1e-3, "{got} vs {mdot}");
        let l_per_h = got * 3600.0 / 0.749;
        assert!((l_per_h - 0.76).abs() < 0.01, "idle {l_per_h} L/h");
        // The Willans line itself: p_me = (e0 − e1·p_ma)·p_ma − p_ml at 2500 rpm, 120 N·m.
        let w = rpm_to_radps(2500.0);
        let t = 120.0;
        let m = engine_fuel_rate(&e, w, t, false);
        let pma = 4.0 * std::f64::consts::PI * e.lhv_j_per_kg * m / (e.displacement_m3 * w);
        let cm = engine_mean_piston_speed(&e, w);
        let e0 = e.e00 + e.e01 * cm + e.e02 * cm * cm;
        let pme = (e0 - e.e1 * pma) * pma - engine_friction_pme(&e, w);
        assert!(
            (pme - engine_pme(&e, t)).abs() < 1e-6 * pme,
            "Willans line {pme}"
        );
        // Fuel cut and drag.
        assert_eq!(engine_fuel_rate(&e, w, -5.0, true), 0.0);
        let drag = engine_min_torque(&e, w);
        assert!(
            (drag + engine_friction_pme(&e, w) * 2.2e-3 / (4.0 * std::f64::consts::PI)).abs()
                < 1e-9
        );
    }

    #[test]
    fn scaling_keeps_normalised_behaviour() {
        // Same mean effective pressures at the same mean piston speed for 1.1 L and 2.2 L.
        let small = Engine::new(&EngineParams {
            displacement_l: 1.1,
            ..EngineParams::default()
        });
        let big = base();
        let w_big = rpm_to_radps(3000.0);
        let w_small = w_big * big.stroke_m / small.stroke_m;
        let pme_big = engine_pme(&big, engine_max_torque(&big, w_big));
        let pme_small = engine_pme(&small, engine_max_torque(&small, w_small));
        assert!((pme_big - pme_small).abs() < 1e-6 * pme_big);
        let eff_big = engine_efficiency(&big, w_big, 100.0);
        let eff_small = engine_efficiency(&small, w_small, 50.0);
        assert!((eff_big - eff_small).abs() < 1e-9);
    }
}
