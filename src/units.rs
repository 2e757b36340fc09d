//! Unit conversions at the edges. Everything inside hevx is SI (m, s, kg, N, N·m, W, J, rad/s);
//! these constants are used only where values enter from files or leave as output.

/// Metres per mile (international mile).
pub const M_PER_MI: f64 = 1609.344;
/// m/s per mph.
pub const MPS_PER_MPH: f64 = M_PER_MI / 3600.0;
/// m/s per km/h.
pub const MPS_PER_KMH: f64 = 1.0 / 3.6;
/// rad/s per rev/min.
pub const RADPS_PER_RPM: f64 = std::f64::consts::PI / 30.0;
/// Litres per US gallon.
pub const L_PER_GAL: f64 = 3.785_411_784;
/// Joules per kWh.
pub const J_PER_KWH: f64 = 3.6e6;
/// Pascal per bar.
pub const PA_PER_BAR: f64 = 1.0e5;
/// m³ per litre.
pub const M3_PER_L: f64 = 1.0e-3;

pub fn rpm_to_radps(rpm: f64) -> f64 {
    rpm * RADPS_PER_RPM
}

pub fn radps_to_rpm(w: f64) -> f64 {
    w / RADPS_PER_RPM
}

pub fn mph_to_mps(v: f64) -> f64 {
    v * MPS_PER_MPH
}

pub fn mps_to_mph(v: f64) -> f64 {
    v / MPS_PER_MPH
}
