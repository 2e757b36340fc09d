//! Battery: open-circuit voltage and internal resistance depending on SOC (seed §4.1.3,
//! eqs 4.24–4.27; `docs/model.md` §6).
//!
//! Cell U_o = u0 − u1·(1−SOC), R = r0 + r1·(1−SOC). Pack: U_o·N_s, R·N_s/N_p, Q = N_p·C_cell.
//! Terminal power P_b (> 0 discharging) = (U_o − R_i·I)·I, so
//! I = (U_o − √(U_o² − 4·R_i·P_b))/(2·R_i) and dSOC/dt = −I/Q. A step is infeasible when
//! U_o² < 4·R_i·P_b or |P_b| exceeds the cells' power rating.

use serde::{Deserialize, Serialize};

use num_traits::Float;

use crate::check::Range;

/// `[battery]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryParams {
    /// Cells in series N_s, –. Baseline 180 (seed §4.1). Range [1, 2000].
    pub cells_series: u32,
    /// Parallel strings N_p, –. Baseline 5 (seed §4.1). Range [1, 1000].
    pub strings: u32,
    /// Cell capacity, A·h. Baseline 2.2 (Sanyo NiMH, seed §4.1). Range [0.01, 1000] A·h.
    pub cell_capacity_ah: f64,
    /// Cell mass, kg. Baseline 0.056 (seed §4.1). Range [0, 100] kg.
    pub cell_mass_kg: f64,
    /// Cell power rating (charge and discharge), W. Baseline 45 (seed §4.1). Range
    /// [0.1, 100 000] W.
    pub cell_power_w: f64,
    /// Cell open-circuit voltage at SOC = 1, u0, V. Baseline 1.35 (assumed). Range [0.1, 10] V.
    pub cell_ocv_full_v: f64,
    /// Drop of the cell open-circuit voltage from SOC 1 to 0, u1, V. Baseline 0.20 (assumed).
    /// At least 0 and below `cell_ocv_full_v` (the voltage stays positive at SOC 0).
    pub cell_ocv_slope_v: f64,
    /// Cell resistance at SOC = 1, r0, Ω. Baseline 0.006 (assumed). Range [1e-6, 10] Ω.
    pub cell_resistance_full_ohm: f64,
    /// Rise of the cell resistance from SOC 1 to 0, r1, Ω. Baseline 0.004 (assumed). Range
    /// [0, 10] Ω.
    pub cell_resistance_slope_ohm: f64,
    /// Initial state of charge, –. Baseline 0.70 (seed Table B.1). Within [soc_min, soc_max].
    pub soc_initial: f64,
    /// Lower end of the SOC window, –. Baseline 0.50 (seed §5.1.3). In [0, 1].
    pub soc_min: f64,
    /// Upper end of the SOC window, –. Baseline 0.80 (seed §5.1.3). In [soc_min, 1].
    pub soc_max: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        BatteryParams {
            cells_series: 180,
            strings: 5,
            cell_capacity_ah: 2.2,
            cell_mass_kg: 0.056,
            cell_power_w: 45.0,
            cell_ocv_full_v: 1.35,
            cell_ocv_slope_v: 0.20,
            cell_resistance_full_ohm: 0.006,
            cell_resistance_slope_ohm: 0.004,
            soc_initial: 0.70,
            soc_min: 0.50,
            soc_max: 0.80,
        }
    }
}

impl BatteryParams {
    /// The range of each `[battery]` key (documented with the key).
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "battery.cells_series",
                f64::from(self.cells_series),
                Range::Within(1.0, 2000.0),
            ),
            (
                "battery.strings",
                f64::from(self.strings),
                Range::Within(1.0, 1000.0),
            ),
            (
                "battery.cell_capacity_ah",
                self.cell_capacity_ah,
                Range::Within(0.01, 1000.0),
            ),
            (
                "battery.cell_mass_kg",
                self.cell_mass_kg,
                Range::Within(0.0, 100.0),
            ),
            (
                "battery.cell_power_w",
                self.cell_power_w,
                Range::Within(0.1, 100_000.0),
            ),
            (
                "battery.cell_ocv_full_v",
                self.cell_ocv_full_v,
                Range::Within(0.1, 10.0),
            ),
            (
                "battery.cell_ocv_slope_v",
                self.cell_ocv_slope_v,
                Range::NonNegative,
            ),
            (
                "battery.cell_resistance_full_ohm",
                self.cell_resistance_full_ohm,
                Range::Within(1e-6, 10.0),
            ),
            (
                "battery.cell_resistance_slope_ohm",
                self.cell_resistance_slope_ohm,
                Range::Within(0.0, 10.0),
            ),
            ("battery.soc_initial", self.soc_initial, Range::UnitInterval),
            ("battery.soc_min", self.soc_min, Range::UnitInterval),
            ("battery.soc_max", self.soc_max, Range::UnitInterval),
        ]
    }

    /// The checks that relate `[battery]` keys: soc_min ≤ soc_initial ≤ soc_max, and an
    /// open-circuit voltage that stays positive down to SOC 0. The key at fault and why.
    pub fn cross_checks(&self) -> Result<(), (&'static str, String)> {
        if self.soc_max < self.soc_min {
            return Err((
                "battery.soc_max",
                format!(
                    "value {} is below battery.soc_min = {}",
                    self.soc_max, self.soc_min
                ),
            ));
        }
        if !(self.soc_min..=self.soc_max).contains(&self.soc_initial) {
            return Err((
                "battery.soc_initial",
                format!(
                    "value {} is outside the SOC window [battery.soc_min, battery.soc_max] = \
                     [{}, {}]",
                    self.soc_initial, self.soc_min, self.soc_max
                ),
            ));
        }
        if self.cell_ocv_slope_v >= self.cell_ocv_full_v {
            return Err((
                "battery.cell_ocv_slope_v",
                format!(
                    "value {} is not below battery.cell_ocv_full_v = {}: the open-circuit \
                     voltage would reach zero or less at SOC 0",
                    self.cell_ocv_slope_v, self.cell_ocv_full_v
                ),
            ));
        }
        Ok(())
    }
}

/// The pack in SI, derived from [`BatteryParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    /// Pack open-circuit voltage at SOC 1, V.
    pub ocv_full_v: f64,
    /// Pack open-circuit voltage slope, V per unit (1 − SOC).
    pub ocv_slope_v: f64,
    /// Pack resistance at SOC 1, Ω.
    pub resistance_full_ohm: f64,
    /// Pack resistance slope, Ω per unit (1 − SOC).
    pub resistance_slope_ohm: f64,
    /// Charge capacity Q, C (A·s).
    pub capacity_c: f64,
    /// Power rating of the pack, W (both directions).
    pub power_max_w: f64,
    pub soc_initial: f64,
    pub soc_min: f64,
    pub soc_max: f64,
}

impl Battery {
    pub fn new(p: &BatteryParams) -> Battery {
        let ns = f64::from(p.cells_series);
        let np = f64::from(p.strings);
        Battery {
            ocv_full_v: ns * p.cell_ocv_full_v,
            ocv_slope_v: ns * p.cell_ocv_slope_v,
            resistance_full_ohm: ns * p.cell_resistance_full_ohm / np,
            resistance_slope_ohm: ns * p.cell_resistance_slope_ohm / np,
            capacity_c: np * p.cell_capacity_ah * 3600.0,
            power_max_w: ns * np * p.cell_power_w,
            soc_initial: p.soc_initial,
            soc_min: p.soc_min,
            soc_max: p.soc_max,
        }
    }
}

/// U_o(SOC) = U_full − U_slope·(1 − SOC), V (eq 4.26), in the caller's float: the f64 model
/// and the GPU kernels' f32 twins (`src/kernels/pmp_sweep_twin.rs`) share this formula.
pub fn ocv_at<F: Float>(u_full: F, u_slope: F, soc: F) -> F {
    u_full - u_slope * (F::one() - soc)
}

/// R_i(SOC) = R_full + R_slope·(1 − SOC), Ω (eq 4.27), in the caller's float.
pub fn resistance_at<F: Float>(r_full: F, r_slope: F, soc: F) -> F {
    r_full + r_slope * (F::one() - soc)
}

/// The current for terminal power `p` at open-circuit voltage `u` and resistance `r`, A (eq
/// 4.25): the root of R·I² − U·I + P = 0 written without cancellation, 2·P/(U + √(U² − 4·R·P));
/// None beyond the voltage limit U² < 4·R·P. In the caller's float.
pub fn current_at<F: Float>(u: F, r: F, p: F) -> Option<F> {
    let two = F::one() + F::one();
    let disc = u * u - (two + two) * r * p;
    if disc < F::zero() {
        return None;
    }
    Some(two * p / (u + disc.sqrt()))
}

/// ∂I/∂SOC at constant terminal power for current `i` at (`u`, `r`) with dU/dSOC = `u_slope`
/// and dR/dSOC = −`r_slope` (see [`battery_current_dsoc`]), in the caller's float.
pub fn current_dsoc_at<F: Float>(u: F, r: F, i: F, u_slope: F, r_slope: F) -> F {
    let two = F::one() + F::one();
    let root = u - two * r * i; // = √(U² − 4·R·P)
    -(i * u_slope + i * i * r_slope) / root
}

/// Pack open-circuit voltage U_o(SOC), V (eq 4.26).
pub fn battery_ocv(b: &Battery, soc: f64) -> f64 {
    ocv_at(b.ocv_full_v, b.ocv_slope_v, soc)
}

/// Pack internal resistance R_i(SOC), Ω (eq 4.27).
pub fn battery_resistance(b: &Battery, soc: f64) -> f64 {
    resistance_at(b.resistance_full_ohm, b.resistance_slope_ohm, soc)
}

/// Current for terminal power `p_batt` (> 0 discharging), A (eq 4.25); NaN when infeasible
/// (U_o² < 4·R_i·P_b or |P_b| above the pack rating).
pub fn battery_current(b: &Battery, soc: f64, p_batt: f64) -> f64 {
    if p_batt.abs() > b.power_max_w * (1.0 + 1e-9) {
        return f64::NAN;
    }
    current_at(battery_ocv(b, soc), battery_resistance(b, soc), p_batt).unwrap_or(f64::NAN)
}

/// ∂I/∂SOC at constant terminal power, A per unit SOC: from R·I² − U·I + P = 0,
/// dI = (I²·dR − I·dU)/(U − 2·R·I) with dU/dSOC = `ocv_slope_v`, dR/dSOC = −`resistance_slope_ohm`.
/// Used by the co-state equation λ' = −∂H/∂SOC. NaN where the current is infeasible.
pub fn battery_current_dsoc(b: &Battery, soc: f64, p_batt: f64) -> f64 {
    let i = battery_current(b, soc, p_batt);
    current_dsoc_at(
        battery_ocv(b, soc),
        battery_resistance(b, soc),
        i,
        b.ocv_slope_v,
        b.resistance_slope_ohm,
    )
}

/// Change of the energy stored in the pack between two states of charge, J (> 0 when
/// `soc_to < soc_from`, i.e. discharged): ∫U_o·I dt with I = −Q·dSOC/dt (eq 4.24) is
/// Q·∫_{soc_to}^{soc_from} U_o(s) ds, exact for the linear U_o of eq 4.26: the charge moved
/// times the open-circuit voltage at the mean SOC.
pub fn battery_stored_energy_change_j(b: &Battery, soc_from: f64, soc_to: f64) -> f64 {
    b.capacity_c * (soc_from - soc_to) * battery_ocv(b, 0.5 * (soc_from + soc_to))
}

/// dSOC/dt for a current, 1/s.
pub fn battery_soc_rate(b: &Battery, current: f64) -> f64 {
    -current / b.capacity_c
}

/// Terminal-power limits (p_min < 0 charging, p_max > 0 discharging) at `soc`, W.
pub fn battery_power_limits(b: &Battery, soc: f64) -> (f64, f64) {
    let u = battery_ocv(b, soc);
    let r = battery_resistance(b, soc);
    (-b.power_max_w, b.power_max_w.min(u * u / (4.0 * r)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The formulas the GPU twins run in f32 give the f64 model's values to f32 precision, on
    /// seeded random packs and powers across the pack ratings, discharging and charging.
    #[test]
    fn the_f32_battery_is_the_f64_battery_to_f32_precision() {
        let mut rng = crate::eval::cpu::SplitMix64(5);
        for _ in 0..2000 {
            let u_full = 50.0 + 400.0 * rng.next_f64();
            let u_slope = 0.3 * u_full * rng.next_f64();
            let r_full = 0.05 + 0.5 * rng.next_f64();
            let r_slope = r_full * rng.next_f64();
            let soc = rng.next_f64();
            let u = ocv_at(u_full, u_slope, soc);
            let r = resistance_at(r_full, r_slope, soc);
            // Up to 90 % of the matched-load power U²/4R, either way.
            let p = (2.0 * rng.next_f64() - 1.0) * 0.9 * u * u / (4.0 * r);
            let f = |x: f64| x as f32;
            let u32_ = ocv_at(f(u_full), f(u_slope), f(soc));
            let r32 = resistance_at(f(r_full), f(r_slope), f(soc));
            assert!((f64::from(u32_) / u - 1.0).abs() < 1e-6);
            assert!((f64::from(r32) / r - 1.0).abs() < 1e-6);
            let i = current_at(u, r, p).expect("within the voltage limit");
            let i32_ = current_at(u32_, r32, f(p)).expect("within the voltage limit");
            assert!(
                (f64::from(i32_) - i).abs() <= 1e-4 * i.abs().max(1.0),
                "{i32_} vs {i}"
            );
            let d = current_dsoc_at(u, r, i, u_slope, r_slope);
            let d32 = current_dsoc_at(u32_, r32, i32_, f(u_slope), f(r_slope));
            assert!(
                (f64::from(d32) - d).abs() <= 1e-3 * d.abs().max(1e-3),
                "{d32} vs {d}"
            );
        }
        // Beyond the voltage limit neither gives a current.
        assert!(current_at(100.0f64, 1.0, 2600.0).is_none());
        assert!(current_at(100.0f32, 1.0, 2600.0).is_none());
    }

    fn base() -> Battery {
        Battery::new(&BatteryParams::default())
    }

    #[test]
    fn pack_values() {
        let b = base();
        // R_i at SOC 0.7 = 180·(0.006 + 0.004·0.3)/5 = 0.2592 Ω; U_o = 180·(1.35 − 0.06) = 232.2 V.
        assert!((battery_resistance(&b, 0.7) - 0.2592).abs() < 1e-12);
        assert!((battery_ocv(&b, 0.7) - 232.2).abs() < 1e-9);
        assert!((b.capacity_c - 5.0 * 2.2 * 3600.0).abs() < 1e-9);
        assert!((b.power_max_w - 40_500.0).abs() < 1e-9);
    }

    #[test]
    fn current_recovers_the_requested_power() {
        let b = base();
        for soc in [0.5, 0.65, 0.8] {
            for p in [-40e3, -12e3, -1.0, 0.0, 3e3, 25e3, 40e3] {
                let i = battery_current(&b, soc, p);
                let back = (battery_ocv(&b, soc) - battery_resistance(&b, soc) * i) * i;
                assert!(
                    (back - p).abs() < 1e-6 * p.abs().max(1.0),
                    "soc {soc} p {p}: {back}"
                );
            }
        }
        assert!(battery_current(&b, 0.7, 41e3).is_nan());
        // Beyond U²/4R with a weak pack.
        let weak = Battery::new(&BatteryParams {
            strings: 1,
            cell_power_w: 1e4,
            ..BatteryParams::default()
        });
        let (_, pmax) = battery_power_limits(&weak, 0.7);
        assert!(battery_current(&weak, 0.7, pmax * 1.01).is_nan());
        assert!(battery_current(&weak, 0.7, pmax * 0.99).is_finite());
    }

    #[test]
    fn current_sensitivity_matches_finite_differences() {
        let b = base();
        for p in [-30e3, -5e3, 4e3, 35e3] {
            let h = 1e-6;
            let fd =
                (battery_current(&b, 0.65 + h, p) - battery_current(&b, 0.65 - h, p)) / (2.0 * h);
            let an = battery_current_dsoc(&b, 0.65, p);
            assert!(
                (fd - an).abs() < 1e-5 * an.abs().max(1e-3),
                "p {p}: {fd} vs {an}"
            );
        }
    }
}
