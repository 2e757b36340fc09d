//! The low-frequency dynamic drivetrain model and the driveability metrics (seed §4.2, §3.4,
//! §5.2 and Appendices A–B).
//!
//! `docs/model.md` §10 (the dynamic model) and §8 (driveability).
//!
//! The quasi-static model ([`crate::model`]) cannot show driveability: it has no dynamics but the
//! vehicle's. This module is the seed's second model of the same drivetrain — actuators with
//! first- or second-order dynamics, saturations and the nonlinearities of the torque converter
//! and the driveshaft — driven by the seed's PID driver and by the same quasi-static controllers
//! (`engine-only`, `rules`) through a supervisor, integrated with a fixed-step RK4 at 1 ms.
//! It reuses the quasi-static components for everything they already describe (full-load and
//! fuel-cut torques, fuel rate, ISA envelope and losses, battery, Kotwicki converter, CVT and
//! final-drive efficiencies, road load), so both models share one set of physics at steady state.
//!
//! ## Where each equation of the seed lives
//!
//! | seed | equations | file |
//! |---|---|---|
//! | §4.2.1 electronic throttle, manifold-pressure limit | 4.40–4.41 | [`engine`] (`throttle_flow_rate`, `throttle_flow_limit`) |
//! | §4.2.1 intake manifold, cylinder air flow | 4.42–4.43 | [`engine`] (`manifold_pressure_rate`, `cylinder_air_flow`) |
//! | §4.2.1 torque production, delay, bounds | 4.44–4.46 | [`engine`] (`torque_production`, `torque_delay`) |
//! | §4.2.1 crankshaft, idle/redline | 4.47–4.48 | [`vehicle`] (`derivatives`), [`supervisor`] (idle governor) |
//! | §4.2.2 ISA | 4.49–4.51 | [`isa`] |
//! | §4.2.3 torque converter, lockup clutch | 4.52–4.57 | [`torque_converter`] |
//! | §4.2.4 CVT ratio, inertias J2, J3 | 4.58–4.60 | [`cvt`] |
//! | §4.2.5 driveshaft compliance, nonlinear damper | 4.61–4.62 | [`driveshaft`] |
//! | §4.2.6 brake-by-wire, tractive force | 4.63–4.64 | [`brake`] |
//! | §4.1.7 longitudinal vehicle | 4.36–4.39 | [`vehicle`] (with `model::road`) |
//! | §4.1.3 battery (unchanged) | 4.24–4.27 | `model::battery`, called from [`vehicle`] |
//! | §4.1.9, App. B driver (anti-windup PID) | — | [`driver`] |
//! | §4.1.8, Table 5.1 supervisory rules, §5.2.2 rate limits | — | [`supervisor`] |
//! | App. A–B manoeuvres | Fig. B.1 | [`manoeuvre`] |
//! | §3.4 RMS, VDV, jerk, MTVV, tip-in; ISO 2631-1 Wd | 3.8–3.10 | [`metrics`] |
//! | App. B.2 resonances (Table B.2) | — | [`linear`] |
//! | §5.2.2 Table 5.2 | — | [`table`] |
//! | fixed-step RK4 time march, summary, trace | — | [`sim`], [`vehicle`] (`rk4_step`) |
//! | `hevx drive`, `hevx drive-table` | — | [`cli`] |
//!
//! ## Where hevx reads the seed, or goes beyond it
//!
//! - **Ten states.** The seed's ten are ṁ_th, p_m, ω_e, T_isa, ω_t, r_cvt, ω_cvt,s, T_wh, T_brk
//!   and V. The belt is rigid here, so ω_t = r·ω_s is algebraic ([`cvt`]); the SOC makes the
//!   tenth. Fuel, distance and battery energies are integrated beside them, and the lockup
//!   clutch's engagement (its 1 s engaging time) is a state too ([`vehicle`]).
//! - **Torque production (4.44)** is the seed's form with three added terms that make its steady
//!   state the quasi-static Willans engine exactly; the crankshaft damping B_eng of 4.47 is part of
//!   the Willans friction and is added back to the production ([`engine`]).
//! - **Cylinder air flow (4.43) and the manifold-pressure limit (4.41)** are fitted to the
//!   quasi-static full-load breathing ([`engine`]).
//! - **Driveshaft damper (4.62)** acts on the twist rate, with an added lumped damping of the
//!   driveline compliance ([`driveshaft`]): read literally on the shaft's speed it would add a
//!   third to the road load at 60 mph.
//! - **Overrun (4.57)** uses the coupling regression continued past SR = 1 ([`torque_converter`]).
//! - **Standstill.** With the engine running the transmission is in neutral at standstill and
//!   while coasting below the lockup speed, as in the quasi-static model; a stopped engine is
//!   declutched (no drag) and its manifold holds its pressure. An engine commanded off stops once
//!   its air request is zero; in fuel cut its torque follows the air down to the motoring drag.
//! - **Driver** adds a feed-forward of the command's tractive force to the seed's PID ([`driver`]).
//! - **Supervisor** rules that the quasi-static controllers do not need but a time-continuous
//!   drivetrain does: the decision applied at the present CVT ratio, the ratio of the largest
//!   force at full demand with a lead for the transmission's lag, a kept ratio where the
//!   controller's ties, lockup hysteresis, minimum engine on/off times, the ISA as the starter,
//!   an idle governor ([`supervisor`]).
//! - **No traction limit**: the seed's dynamic model has no tyre slip, nor does this one.
//!
//! Parameters come from seed Table B.1 where it has them; every other value is marked
//! "assumed" with its reason where it is defined. A design file may carry a `[dynamic]` section
//! (subsections `engine`, `isa`, `torque_converter`, `cvt`, `driveshaft`, `brake`, `driver`,
//! `supervisor`, `integrator`, `limits`); [`read_design`] reads it beside the design.

pub mod brake;
pub mod cvt;
pub mod driver;
pub mod driveshaft;
pub mod ecms;
pub mod engine;
pub mod isa;
pub mod linear;
pub mod manoeuvre;
pub mod metrics;
pub mod sim;
pub mod supervisor;
pub mod table;
pub mod torque_converter;
pub mod vehicle;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::check::show;
use crate::design::Design;
use crate::error::{HevxError, Result};

pub use sim::{drive, DriveOptions, DriveResult, DriveSummary};
pub use vehicle::DynVehicle;

/// The `[dynamic]` section of a design file: every parameter of the dynamic model.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicParams {
    pub engine: engine::EngineDynParams,
    pub isa: isa::IsaDynParams,
    pub torque_converter: torque_converter::TcDynParams,
    pub cvt: cvt::CvtDynParams,
    pub driveshaft: driveshaft::DriveshaftParams,
    pub brake: brake::BrakeParams,
    pub driver: driver::DriverParams,
    pub supervisor: supervisor::SupervisorParams,
    pub integrator: sim::IntegratorParams,
    /// Rate limits on the control variables (none by default).
    pub limits: supervisor::RateLimits,
}

impl DynamicParams {
    /// Range checks naming the key and the value.
    pub fn validate(&self) -> Result<()> {
        let checks = [
            self.engine.checks(),
            self.isa.checks(),
            self.torque_converter.checks(),
            self.cvt.checks(),
            self.driveshaft.checks(),
            self.brake.checks(),
            self.driver.checks(),
            self.supervisor.checks(),
            self.integrator.checks(),
        ]
        .concat();
        for (key, x, range) in checks {
            if let Some(why) = range.violated(x) {
                return Err(HevxError::Parameter {
                    key: key.into(),
                    value: show(x),
                    message: why,
                });
            }
        }
        if self.integrator.step_s > 0.005 {
            return Err(HevxError::Parameter {
                key: "dynamic.integrator.step_s".into(),
                value: show(self.integrator.step_s),
                message: "is too coarse for the 10 ms ISA time constant (at most 0.005 s)".into(),
            });
        }
        if self.integrator.step_s > self.supervisor.control_period_s {
            return Err(HevxError::Parameter {
                key: "dynamic.integrator.step_s".into(),
                value: show(self.integrator.step_s),
                message: format!(
                    "exceeds the control period {}",
                    show(self.supervisor.control_period_s)
                ),
            });
        }
        self.limits.validate()
    }
}

/// Reads a design file and its optional `[dynamic]` section. The quasi-static design is parsed
/// and validated by [`Design::from_toml_str`] with the section removed.
pub fn read_design(path: &Path) -> Result<(Design, DynamicParams)> {
    let text = std::fs::read_to_string(path).map_err(|e| HevxError::io(path, e))?;
    let mut d = design_from_toml_str(&text, path)?;
    if d.0.name.is_none() {
        d.0.name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    }
    Ok(d)
}

/// [`read_design`] on a string; `file` names it in errors.
pub fn design_from_toml_str(text: &str, file: &Path) -> Result<(Design, DynamicParams)> {
    let design_err = |key: String, message: String| HevxError::Design {
        file: file.to_path_buf(),
        key,
        message,
    };
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        design_err(
            "(syntax)".into(),
            e.to_string().trim_end().replace('\n', " "),
        )
    })?;
    let dynamic = table.remove("dynamic");
    let rest = toml::to_string(&table).map_err(|e| design_err("(syntax)".into(), e.to_string()))?;
    let design = Design::from_toml_str(&rest, file)?;
    let params = match dynamic {
        None => DynamicParams::default(),
        Some(v) => {
            let p: DynamicParams = v.try_into().map_err(|e: toml::de::Error| {
                design_err(
                    "dynamic".into(),
                    e.to_string().trim_end().replace('\n', " "),
                )
            })?;
            p.validate()
                .map_err(|e| design_err("dynamic".into(), e.to_string()))?;
            p
        }
    };
    Ok((design, params))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dynamic_section_is_read_beside_the_design() {
        let text = "name = \"x\"\n[engine]\ndisplacement_l = 2.0\n\
                    [dynamic.cvt]\ntime_constant_s = 0.5\n[dynamic.limits]\nisa_rate_max_nm_s = 100\n";
        let (d, p) = design_from_toml_str(text, Path::new("t.toml")).unwrap();
        assert_eq!(d.engine.displacement_l, 2.0);
        assert_eq!(p.cvt.time_constant_s, 0.5);
        assert_eq!(p.limits.isa_rate_max_nm_s, Some(100.0));
        assert_eq!(p.engine, engine::EngineDynParams::default());
        let e = design_from_toml_str("[dynamic.cvt]\ntime_constnt_s = 1\n", Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.toml") && e.contains("time_constnt_s"), "{e}");
        let e = design_from_toml_str("[dynamic.brake]\nmax_torque_nm = -3\n", Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("max_torque_nm") && e.contains("-3"), "{e}");
        // The quasi-static part is still validated by the design reader.
        let e = design_from_toml_str("[engine]\ndisplacement_l = -1\n", Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("engine.displacement_l"), "{e}");
    }
}
