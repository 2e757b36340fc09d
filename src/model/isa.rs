//! Integrated starter/alternator: an electric machine in Willans form scaled by peak power
//! (seed §4.1.2, eqs 4.13–4.23, and §4.2.2; `docs/model.md` §5).
//!
//! Torque envelope: T_max = P_isa/ω_b below base speed, constant power P_isa above, up to the
//! crankshaft redline; generating mirrors motoring. Losses with torque normalised to the machine:
//! P_loss(ω) = T_rated·ω·(k0 + k1·ω/ω_b) with T_rated = P_isa/ω_b. Motoring (P_m = T·ω > 0):
//! P_el = (P_m + P_loss)/e_em; generating (P_m < 0): P_el = e_em·P_m + P_loss. At zero torque
//! the inverter is off and the machine draws nothing (assumed: P_m = 0 is neither mode).

use serde::{Deserialize, Serialize};

use crate::check::Range;
use crate::units::RADPS_PER_RPM;

/// `[isa]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IsaParams {
    /// Peak (rated) power P_isa, kW. Baseline 30 kW (seed §4.1). 0 makes a conventional vehicle.
    /// Range [0, 1000] kW.
    pub peak_power_kw: f64,
    /// Base speed ω_b (end of the constant-torque region), rev/min. Baseline 2000 (assumed:
    /// 143 N·m at 30 kW). Range [100, 20 000] rev/min.
    pub base_speed_rpm: f64,
    /// Loss coefficient k0 (speed-proportional), –. Baseline 0.02 (assumed). Range [0, 1].
    pub loss_k0: f64,
    /// Loss coefficient k1 (speed²-proportional), –. Baseline 0.005 (assumed). Range [0, 1].
    pub loss_k1: f64,
    /// Intrinsic efficiency e_em, –. Baseline 0.95 (assumed; power electronics lumped in).
    /// Range (0, 1].
    pub intrinsic_efficiency: f64,
    /// Accessory electric load on the battery P_aux, W. Baseline 0 (assumed). Range
    /// [0, 50 000] W.
    pub aux_power_w: f64,
    /// Brake-blending limit β, –: the largest share of a step's braking demand at the wheels
    /// the ISA may regenerate; the friction brakes take the rest, as stability control asks of
    /// many vehicles. Baseline 1 (the ISA may take all of it, within its envelope). Range
    /// [0, 1].
    pub brake_blend_limit: f64,
}

impl Default for IsaParams {
    fn default() -> Self {
        IsaParams {
            peak_power_kw: 30.0,
            base_speed_rpm: 2000.0,
            loss_k0: 0.02,
            loss_k1: 0.005,
            intrinsic_efficiency: 0.95,
            aux_power_w: 0.0,
            brake_blend_limit: 1.0,
        }
    }
}

impl IsaParams {
    /// The range of each `[isa]` key (documented with the key).
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "isa.peak_power_kw",
                self.peak_power_kw,
                Range::Within(0.0, 1000.0),
            ),
            (
                "isa.base_speed_rpm",
                self.base_speed_rpm,
                Range::Within(100.0, 20_000.0),
            ),
            ("isa.loss_k0", self.loss_k0, Range::Within(0.0, 1.0)),
            ("isa.loss_k1", self.loss_k1, Range::Within(0.0, 1.0)),
            (
                "isa.intrinsic_efficiency",
                self.intrinsic_efficiency,
                Range::Fraction,
            ),
            (
                "isa.aux_power_w",
                self.aux_power_w,
                Range::Within(0.0, 50_000.0),
            ),
            (
                "isa.brake_blend_limit",
                self.brake_blend_limit,
                Range::UnitInterval,
            ),
        ]
    }
}

/// The ISA in SI, derived from [`IsaParams`] and the crankshaft redline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Isa {
    /// P_isa, W.
    pub peak_power_w: f64,
    /// ω_b, rad/s.
    pub omega_base: f64,
    /// Top speed (the crankshaft redline), rad/s.
    pub omega_max: f64,
    pub k0: f64,
    pub k1: f64,
    /// e_em, –.
    pub efficiency: f64,
    /// P_aux, W.
    pub aux_power_w: f64,
    /// β, –: the largest share of a braking request the ISA regenerates.
    pub brake_blend_limit: f64,
}

impl Isa {
    pub fn new(p: &IsaParams, omega_max: f64) -> Isa {
        Isa {
            peak_power_w: p.peak_power_kw * 1e3,
            omega_base: p.base_speed_rpm * RADPS_PER_RPM,
            omega_max,
            k0: p.loss_k0,
            k1: p.loss_k1,
            efficiency: p.intrinsic_efficiency,
            aux_power_w: p.aux_power_w,
            brake_blend_limit: p.brake_blend_limit,
        }
    }

    /// True when the vehicle has an ISA at all (P_isa > 0).
    pub fn present(&self) -> bool {
        self.peak_power_w > 0.0
    }
}

/// Largest torque magnitude the ISA can give (motoring) or take (generating) at ω ≥ 0, N·m.
pub fn isa_max_torque(m: &Isa, omega: f64) -> f64 {
    if m.peak_power_w <= 0.0 || omega > m.omega_max * (1.0 + 1e-9) {
        return 0.0;
    }
    let rated = m.peak_power_w / m.omega_base;
    if omega <= m.omega_base {
        rated
    } else {
        m.peak_power_w / omega
    }
}

/// Willans loss P_loss(ω) = T_rated·ω·(k0 + k1·ω/ω_b), W.
pub fn isa_loss_power(m: &Isa, omega: f64) -> f64 {
    if m.peak_power_w <= 0.0 {
        return 0.0;
    }
    let rated = m.peak_power_w / m.omega_base;
    rated * omega * (m.k0 + m.k1 * omega / m.omega_base)
}

/// Electrical power at the ISA terminals for shaft torque `torque` at ω, W (> 0 drawn from the
/// battery). Accessory load not included.
pub fn isa_electrical_power(m: &Isa, omega: f64, torque: f64) -> f64 {
    let pm = torque * omega;
    if pm > 0.0 {
        (pm + isa_loss_power(m, omega)) / m.efficiency
    } else if pm < 0.0 {
        m.efficiency * pm + isa_loss_power(m, omega)
    } else {
        0.0
    }
}

/// Shaft torque range [T_lo, T_hi] that keeps the terminal power (ISA + accessories) within the
/// battery's [p_min, p_max] at ω, intersected with the torque envelope. Returns (T_lo, T_hi)
/// with T_lo ≤ 0 ≤ T_hi where any charging/discharging is possible; when the battery cannot
/// even supply the accessories both are 0.
pub fn isa_torque_limits(m: &Isa, omega: f64, p_batt_min: f64, p_batt_max: f64) -> (f64, f64) {
    let tmax = isa_max_torque(m, omega);
    if tmax <= 0.0 || omega <= 0.0 {
        return (0.0, 0.0);
    }
    let loss = isa_loss_power(m, omega);
    // Motoring: (T·ω + loss)/e ≤ p_max − aux.
    let hi = ((m.efficiency * (p_batt_max - m.aux_power_w) - loss) / omega).clamp(0.0, tmax);
    // Generating: e·T·ω + loss ≥ p_min − aux.
    let lo = ((p_batt_min - m.aux_power_w - loss) / (m.efficiency * omega)).clamp(-tmax, 0.0);
    (lo, hi)
}

/// The ISA's torque in one step (seed Table 5.1): what the crankshaft request `request` asks
/// beyond the engine's `engine_torque` — of a braking request (< 0) only the share β
/// (`brake_blend_limit`, `docs/model.md` §5), the friction brakes taking the rest — within [`isa_torque_limits`] at ω with the battery's
/// terminal-power limits `(p_lo, p_hi)`, each side only where the decision allows it
/// (`charge`, `discharge`). Returns the ISA torque and whether the engine gives more than the
/// request plus what the ISA can absorb (a driving request the step cannot balance).
#[allow(clippy::too_many_arguments)]
pub fn isa_step_torque(
    m: &Isa,
    omega: f64,
    limits: (f64, f64),
    driven: bool,
    request: f64,
    engine_torque: f64,
    charge: bool,
    discharge: bool,
) -> (f64, bool) {
    let (mut lo, mut hi) = if driven {
        isa_torque_limits(m, omega, limits.0, limits.1)
    } else {
        (0.0, 0.0)
    };
    if !charge {
        lo = 0.0;
    }
    if !discharge {
        hi = 0.0;
    }
    let asked = if request < 0.0 {
        m.brake_blend_limit * request
    } else {
        request
    };
    let want = asked - engine_torque;
    // min then max, not `f64::clamp`, which panics where lo > hi.
    (want.min(hi).max(lo), want < lo - 1e-9 && request > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::rpm_to_radps;

    fn base() -> Isa {
        Isa::new(&IsaParams::default(), rpm_to_radps(6000.0))
    }

    #[test]
    fn envelope() {
        let m = base();
        let wb = rpm_to_radps(2000.0);
        assert!((isa_max_torque(&m, 0.0) - 143.24).abs() < 0.01);
        assert!((isa_max_torque(&m, wb) - 30e3 / wb).abs() < 1e-9);
        let w = rpm_to_radps(4000.0);
        assert!((isa_max_torque(&m, w) * w - 30e3).abs() < 1e-6);
        assert_eq!(isa_max_torque(&m, rpm_to_radps(6500.0)), 0.0);
    }

    #[test]
    fn efficiency_figures_of_model_md() {
        let m = base();
        let wb = rpm_to_radps(2000.0);
        // Rated point: loss = 143.24·209.44·0.025 = 750 W; η = 30 kW/(30.75 kW/0.95) = 0.927.
        let eta = 30e3 / isa_electrical_power(&m, wb, 30e3 / wb);
        assert!((eta - 0.9268).abs() < 1e-3, "{eta}");
        // Full power at 6000 rpm ≈ 86 %.
        let w = rpm_to_radps(6000.0);
        let eta = 30e3 / isa_electrical_power(&m, w, 30e3 / w);
        assert!((eta - 0.86).abs() < 0.005, "{eta}");
        // 10 % load at base speed ≈ 76 %.
        let eta = 3e3 / isa_electrical_power(&m, wb, 3e3 / wb);
        assert!((eta - 0.76).abs() < 0.005, "{eta}");
        // Generating 10 kW at base speed: −0.95·10 kW + 750 W.
        let p = isa_electrical_power(&m, wb, -10e3 / wb);
        assert!((p - (-9500.0 + 750.0)).abs() < 1e-6, "{p}");
        assert_eq!(isa_electrical_power(&m, wb, 0.0), 0.0);
    }

    #[test]
    fn torque_limits_respect_battery_power() {
        let m = base();
        let w = rpm_to_radps(3000.0);
        let (lo, hi) = isa_torque_limits(&m, w, -5e3, 8e3);
        assert!((isa_electrical_power(&m, w, hi) - 8e3).abs() < 1e-6);
        assert!((isa_electrical_power(&m, w, lo) + 5e3).abs() < 1e-6);
        let (lo, hi) = isa_torque_limits(&m, w, -1e6, 1e6);
        assert_eq!((lo, hi), (-isa_max_torque(&m, w), isa_max_torque(&m, w)));
    }
}
