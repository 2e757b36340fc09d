//! Vehicle mass as a function of the sizing (`docs/model.md` §1, assumed):
//! m = m_glider + m_eng + m_isa + m_batt, m_eng = 50 kg + 40 kg/L·V_d,
//! m_isa = 10 kg + 0.8 kg/kW·P_isa, m_batt = m_cell·N_s·N_p (ISA and battery 0 when P_isa = 0).
//! The baseline (2.2 L, 30 kW, 180 × 5 cells of 56 g) weighs 138 + 34 + 50.4 kg over a
//! 1227.6 kg glider: the seed's 1450 kg.

use serde::Serialize;

use super::battery::BatteryParams;
use super::engine::EngineParams;
use super::isa::IsaParams;
use super::road::VehicleParams;

/// Engine mass at zero displacement, kg (assumed).
pub const ENGINE_MASS_BASE_KG: f64 = 50.0;
/// Engine mass per litre of displacement, kg/L (assumed).
pub const ENGINE_MASS_PER_L: f64 = 40.0;
/// ISA mass at zero power, kg (assumed).
pub const ISA_MASS_BASE_KG: f64 = 10.0;
/// ISA mass per kW of peak power, kg/kW (assumed).
pub const ISA_MASS_PER_KW: f64 = 0.8;

/// The mass of each part, kg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MassBreakdown {
    pub glider_kg: f64,
    pub engine_kg: f64,
    pub isa_kg: f64,
    pub battery_kg: f64,
    /// Test mass used by the road load: the sum, or `[vehicle] mass_kg` when given.
    pub total_kg: f64,
}

pub fn mass_breakdown(
    v: &VehicleParams,
    e: &EngineParams,
    m: &IsaParams,
    b: &BatteryParams,
) -> MassBreakdown {
    let engine_kg = ENGINE_MASS_BASE_KG + ENGINE_MASS_PER_L * e.displacement_l;
    let hybrid = m.peak_power_kw > 0.0;
    let isa_kg = if hybrid {
        ISA_MASS_BASE_KG + ISA_MASS_PER_KW * m.peak_power_kw
    } else {
        0.0
    };
    let battery_kg = if hybrid {
        b.cell_mass_kg * f64::from(b.cells_series) * f64::from(b.strings)
    } else {
        0.0
    };
    let sum = v.mass_glider_kg + engine_kg + isa_kg + battery_kg;
    MassBreakdown {
        glider_kg: v.mass_glider_kg,
        engine_kg,
        isa_kg,
        battery_kg,
        total_kg: v.mass_kg.unwrap_or(sum),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn baseline_is_1450_kg_and_conventional_drops_the_electric_parts() {
        let (v, e, m, b) = (
            VehicleParams::default(),
            EngineParams::default(),
            IsaParams::default(),
            BatteryParams::default(),
        );
        let mb = mass_breakdown(&v, &e, &m, &b);
        assert!((mb.total_kg - 1450.0).abs() < 1e-9, "{mb:?}");
        assert!((mb.battery_kg - 50.4).abs() < 1e-9);
        let conv = mass_breakdown(
            &v,
            &e,
            &IsaParams {
                peak_power_kw: 0.0,
                ..m.clone()
            },
            &b,
        );
        assert!((conv.total_kg - (1227.6 + 138.0)).abs() < 1e-9);
        let fixed = mass_breakdown(
            &VehicleParams {
                mass_kg: Some(1500.0),
                ..v
            },
            &e,
            &m,
            &b,
        );
        assert_eq!(fixed.total_kg, 1500.0);
    }
}
