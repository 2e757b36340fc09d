//! The quasi-static model of the parallel hybrid drivetrain (seed §4.1, `docs/model.md` §1–6).
//!
//! One file per component, named as the seed names it. Each holds the component's parameter
//! struct as it appears in a design file (serde, units in the key names) and pure functions of
//! SI quantities. Function names are the ones the WGSL kernels use (`engine_fuel_rate`,
//! `battery_current`, …) so that the CPU reference and a shader read side by side.
//!
//! | seed | equations | file |
//! |---|---|---|
//! | §4.1.1 internal combustion engine (Willans line) | 4.4–4.12 | [`engine`] |
//! | §4.1.2 electric machine (ISA) | 4.13–4.23 | [`isa`] |
//! | §4.1.3 battery | 4.24–4.27 | [`battery`] |
//! | §4.1.4 / §4.2.3 torque converter | 4.28–4.30, 4.52–4.57 | [`torque_converter`] |
//! | §4.1.5 continuously variable transmission | 4.31–4.33 | [`cvt`] |
//! | §4.1.6 final drive | 4.34–4.35 | [`final_drive`] |
//! | `[driveline]` section (final drive + CVT + TC keys) | — | [`driveline`] |
//! | §4.1.7 vehicle longitudinal dynamics | 4.36–4.39 | [`road`] |
//! | mass model (`docs/model.md` §1, assumed) | — | [`mass`] |
//! | the vehicle assembled from a design | — | [`vehicle`] |

pub mod battery;
pub mod cvt;
pub mod driveline;
pub mod engine;
pub mod final_drive;
pub mod isa;
pub mod mass;
pub mod road;
pub mod torque_converter;
pub mod vehicle;

pub use vehicle::Vehicle;
