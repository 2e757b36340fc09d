//! What counts as a result, the same for every controller and backend (`docs/model.md` §8):
//! following the cycle (the torque a step may leave unmet, and the one reason given when a
//! design cannot), the charge balance of SAE J1711, and the SOC correction of fuel.

/// SAE J1711 charge-balance tolerance on |ΔE/E_fuel|.
pub const CHARGE_SUSTAINING_TOL: f64 = 0.01;
/// Efficiency assumed for turning fuel into stored charge in the SOC correction (engine 30 % ×
/// generator 90 %, `docs/model.md` §8).
pub const SOC_CORRECTION_EFFICIENCY: f64 = 0.27;
/// Fuel with the battery's stored-energy change `stored_j` (> 0 discharged) charged as the fuel
/// that would restore it at [`SOC_CORRECTION_EFFICIENCY`] (seed eq 3.2), kg.
pub fn soc_corrected_fuel_kg(fuel_kg: f64, stored_j: f64, lhv_j_per_kg: f64) -> f64 {
    fuel_kg + stored_j / (SOC_CORRECTION_EFFICIENCY * lhv_j_per_kg)
}
/// Wheel torque left unmet below which a step still counts as following the cycle, N·m.
pub const UNMET_TOL_NM: f64 = 0.5;

/// Why a result does not count: `unmet_s` seconds of the cycle's demand beyond the engine and
/// ISA, the first at `first_t_s` where known. Every controller and backend says it so.
pub fn cannot_follow_reason(unmet_s: f64, first_t_s: Option<f64>) -> String {
    match first_t_s {
        Some(t) => format!(
            "cannot follow the cycle: {unmet_s:.0} s of demand beyond the engine and ISA (first at t = {t:.0} s)"
        ),
        None => format!("cannot follow the cycle: {unmet_s:.0} s of demand beyond the engine and ISA"),
    }
}

/// `first` joined before the reason already given, if any ("first; reason").
pub fn reason_before(first: String, reason: Option<String>) -> String {
    match reason {
        Some(r) => format!("{first}; {r}"),
        None => first,
    }
}

/// Why an optimal controller's result is not charge-sustaining: SOC(t_f) − SOC(0) = `off`
/// beyond the tolerance `tol` on |ΔSOC|.
pub fn soc_miss_reason(off: f64, tol: f64) -> String {
    format!("not charge-sustaining: SOC(t_f) − SOC(0) = {off:+.5} beyond the tolerance {tol}")
}
