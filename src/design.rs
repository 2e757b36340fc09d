//! Design files: one vehicle sizing in TOML, every key optional over the baseline, units in the
//! key names. Unknown keys are errors, so a typo never falls back silently to a default.
//!
//! ```toml
//! name = "baseline"                 # optional
//! [vehicle]  mass_glider_kg, mass_kg, drag_coefficient, frontal_area_m2, rolling_resistance,
//!            wheel_radius_m, air_density_kg_m3, gravity_m_s2
//! [engine]   displacement_l, cylinders, idle_rpm, redline_rpm, willans_*, wot_pme_bar, fuel_*
//! [isa]      peak_power_kw, base_speed_rpm, loss_k0, loss_k1, intrinsic_efficiency, aux_power_w
//! [battery]  cells_series, strings, cell_*, soc_initial, soc_min, soc_max
//! [driveline] final_drive_ratio, final_drive_efficiency, cvt_ratio_min, cvt_ratio_max,
//!            cvt_efficiency, tc_slip_rpm, tc_clutch_max_torque_nm, tc_*_coefficients
//! [rules]    thresholds of the rule-based controller (see `control::rules::RulesParams`)
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::control::rules::RulesParams;
use crate::error::{HevxError, Result};
use crate::model::battery::BatteryParams;
use crate::model::driveline::DrivelineParams;
use crate::model::engine::EngineParams;
use crate::model::isa::IsaParams;
use crate::model::road::VehicleParams;

/// One vehicle sizing: what a design file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Design {
    /// Free-form name, reported in outputs. Default: the file stem.
    pub name: Option<String>,
    /// Free-form description.
    pub description: Option<String>,
    pub vehicle: VehicleParams,
    pub engine: EngineParams,
    pub isa: IsaParams,
    pub battery: BatteryParams,
    pub driveline: DrivelineParams,
    pub rules: RulesParams,
}

impl Design {
    /// The seed's baseline vehicle (`designs/baseline.toml` holds the same values).
    pub fn baseline() -> Design {
        Design {
            name: Some("baseline".into()),
            ..Design::default()
        }
    }

    /// Reads and validates a design file.
    pub fn from_file(path: &Path) -> Result<Design> {
        let text = std::fs::read_to_string(path).map_err(|e| HevxError::io(path, e))?;
        let mut d = Design::from_toml_str(&text, path)?;
        if d.name.is_none() {
            d.name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        }
        Ok(d)
    }

    /// Parses and validates design TOML; `file` is used in error messages only.
    pub fn from_toml_str(text: &str, file: &Path) -> Result<Design> {
        let err = |key: String, message: String| HevxError::Design {
            file: file.to_path_buf(),
            key,
            message,
        };
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            err(
                "(syntax)".into(),
                e.to_string().trim_end().replace('\n', " "),
            )
        })?;
        let design: Design = serde_path_to_error::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e| {
                let path = e.path().to_string();
                let inner = e.into_inner().to_string();
                let inner = inner.lines().next().unwrap_or_default().to_string();
                // serde names an unknown field in the message; make sure it ends the key.
                let key = match unknown_field(&inner) {
                    Some(field) if path == "." || path.is_empty() => field,
                    Some(field) if !path.ends_with(&field) => format!("{path}.{field}"),
                    _ => path,
                };
                let value = lookup(&table, &key)
                    .map(|v| format!(" (value {v})"))
                    .unwrap_or_default();
                err(key, format!("{inner}{value}"))
            })?;
        design.validate(file)?;
        Ok(design)
    }

    /// Range checks on every physical parameter, naming the key and value.
    pub fn validate(&self, file: &Path) -> Result<()> {
        let f = file.to_path_buf();
        let mut checks: Vec<(&str, f64, Range)> = vec![
            (
                "vehicle.mass_glider_kg",
                self.vehicle.mass_glider_kg,
                Range::Positive,
            ),
            (
                "vehicle.drag_coefficient",
                self.vehicle.drag_coefficient,
                Range::NonNegative,
            ),
            (
                "vehicle.frontal_area_m2",
                self.vehicle.frontal_area_m2,
                Range::NonNegative,
            ),
            (
                "vehicle.rolling_resistance",
                self.vehicle.rolling_resistance,
                Range::NonNegative,
            ),
            (
                "vehicle.wheel_radius_m",
                self.vehicle.wheel_radius_m,
                Range::Positive,
            ),
            (
                "vehicle.air_density_kg_m3",
                self.vehicle.air_density_kg_m3,
                Range::NonNegative,
            ),
            (
                "vehicle.gravity_m_s2",
                self.vehicle.gravity_m_s2,
                Range::Positive,
            ),
            (
                "engine.displacement_l",
                self.engine.displacement_l,
                Range::Positive,
            ),
            ("engine.idle_rpm", self.engine.idle_rpm, Range::Positive),
            (
                "engine.redline_rpm",
                self.engine.redline_rpm,
                Range::Positive,
            ),
            (
                "engine.willans_e1_per_bar",
                self.engine.willans_e1_per_bar,
                Range::NonNegative,
            ),
            (
                "engine.fuel_lhv_mj_per_kg",
                self.engine.fuel_lhv_mj_per_kg,
                Range::Positive,
            ),
            (
                "engine.fuel_density_kg_per_l",
                self.engine.fuel_density_kg_per_l,
                Range::Positive,
            ),
            (
                "isa.peak_power_kw",
                self.isa.peak_power_kw,
                Range::NonNegative,
            ),
            (
                "isa.base_speed_rpm",
                self.isa.base_speed_rpm,
                Range::Positive,
            ),
            ("isa.loss_k0", self.isa.loss_k0, Range::NonNegative),
            ("isa.loss_k1", self.isa.loss_k1, Range::NonNegative),
            (
                "isa.intrinsic_efficiency",
                self.isa.intrinsic_efficiency,
                Range::Fraction,
            ),
            ("isa.aux_power_w", self.isa.aux_power_w, Range::NonNegative),
            (
                "battery.cells_series",
                f64::from(self.battery.cells_series),
                Range::Positive,
            ),
            (
                "battery.strings",
                f64::from(self.battery.strings),
                Range::Positive,
            ),
            (
                "battery.cell_capacity_ah",
                self.battery.cell_capacity_ah,
                Range::Positive,
            ),
            (
                "battery.cell_mass_kg",
                self.battery.cell_mass_kg,
                Range::NonNegative,
            ),
            (
                "battery.cell_power_w",
                self.battery.cell_power_w,
                Range::Positive,
            ),
            (
                "battery.cell_ocv_full_v",
                self.battery.cell_ocv_full_v,
                Range::Positive,
            ),
            (
                "battery.cell_ocv_slope_v",
                self.battery.cell_ocv_slope_v,
                Range::NonNegative,
            ),
            (
                "battery.cell_resistance_full_ohm",
                self.battery.cell_resistance_full_ohm,
                Range::Positive,
            ),
            (
                "battery.cell_resistance_slope_ohm",
                self.battery.cell_resistance_slope_ohm,
                Range::NonNegative,
            ),
            (
                "battery.soc_initial",
                self.battery.soc_initial,
                Range::UnitInterval,
            ),
            ("battery.soc_min", self.battery.soc_min, Range::UnitInterval),
            ("battery.soc_max", self.battery.soc_max, Range::UnitInterval),
            (
                "driveline.final_drive_ratio",
                self.driveline.final_drive_ratio,
                Range::Positive,
            ),
            (
                "driveline.final_drive_efficiency",
                self.driveline.final_drive_efficiency,
                Range::Fraction,
            ),
            (
                "driveline.cvt_ratio_min",
                self.driveline.cvt_ratio_min,
                Range::Positive,
            ),
            (
                "driveline.cvt_ratio_max",
                self.driveline.cvt_ratio_max,
                Range::Positive,
            ),
            (
                "driveline.cvt_efficiency",
                self.driveline.cvt_efficiency,
                Range::Fraction,
            ),
            (
                "driveline.tc_slip_rpm",
                self.driveline.tc_slip_rpm,
                Range::NonNegative,
            ),
            (
                "driveline.tc_clutch_max_torque_nm",
                self.driveline.tc_clutch_max_torque_nm,
                Range::Positive,
            ),
        ];
        if let Some(m) = self.vehicle.mass_kg {
            checks.push(("vehicle.mass_kg", m, Range::Positive));
        }
        checks.push((
            "engine.cylinders",
            f64::from(self.engine.cylinders),
            Range::Positive,
        ));
        for (i, x) in self.engine.wot_pme_bar.iter().enumerate() {
            checks.push((WOT_KEYS[i], *x, Range::Finite));
        }
        for (key, x) in [
            ("engine.willans_e00", self.engine.willans_e00),
            ("engine.willans_e01", self.engine.willans_e01),
            ("engine.willans_e02", self.engine.willans_e02),
            ("engine.willans_pml0_bar", self.engine.willans_pml0_bar),
            ("engine.willans_pml2_bar", self.engine.willans_pml2_bar),
        ] {
            checks.push((key, x, Range::Finite));
        }
        for (key, arr) in [
            (
                "driveline.tc_pump_coefficients",
                self.driveline.tc_pump_coefficients,
            ),
            (
                "driveline.tc_turbine_coefficients",
                self.driveline.tc_turbine_coefficients,
            ),
            (
                "driveline.tc_coupling_coefficients",
                self.driveline.tc_coupling_coefficients,
            ),
        ] {
            for x in arr {
                checks.push((key, x, Range::Finite));
            }
        }
        checks.extend(self.rules.checks());
        for (key, x, range) in checks {
            if let Some(why) = range.violated(x) {
                return Err(HevxError::Design {
                    file: f,
                    key: key.into(),
                    message: format!("value {x} {why}"),
                });
            }
        }
        let pairs = [
            (
                "engine.redline_rpm",
                self.engine.redline_rpm,
                "engine.idle_rpm",
                self.engine.idle_rpm,
            ),
            (
                "driveline.cvt_ratio_max",
                self.driveline.cvt_ratio_max,
                "driveline.cvt_ratio_min",
                self.driveline.cvt_ratio_min,
            ),
            (
                "battery.soc_max",
                self.battery.soc_max,
                "battery.soc_min",
                self.battery.soc_min,
            ),
        ];
        for (hi_key, hi, lo_key, lo) in pairs {
            if hi < lo {
                return Err(HevxError::Design {
                    file: f,
                    key: hi_key.into(),
                    message: format!("value {hi} is below {lo_key} = {lo}"),
                });
            }
        }
        Ok(())
    }

    /// The display name: `name`, else "design".
    pub fn label(&self) -> &str {
        self.name.as_deref().unwrap_or("design")
    }
}

const WOT_KEYS: [&str; 4] = [
    "engine.wot_pme_bar[0]",
    "engine.wot_pme_bar[1]",
    "engine.wot_pme_bar[2]",
    "engine.wot_pme_bar[3]",
];

/// What a parameter may be.
#[derive(Debug, Clone, Copy)]
pub enum Range {
    Finite,
    Positive,
    NonNegative,
    /// In (0, 1].
    Fraction,
    /// In [0, 1].
    UnitInterval,
}

impl Range {
    /// Why `x` is out of range, or None.
    pub fn violated(self, x: f64) -> Option<&'static str> {
        if !x.is_finite() {
            return Some("is not a finite number");
        }
        match self {
            Range::Finite => None,
            Range::Positive if x <= 0.0 => Some("must be greater than 0"),
            Range::NonNegative if x < 0.0 => Some("must not be negative"),
            Range::Fraction if !(x > 0.0 && x <= 1.0) => Some("must be in (0, 1]"),
            Range::UnitInterval if !(0.0..=1.0).contains(&x) => Some("must be in [0, 1]"),
            _ => None,
        }
    }
}

/// The field name in serde's "unknown field `x`, expected …" message.
fn unknown_field(msg: &str) -> Option<String> {
    let rest = msg.strip_prefix("unknown field `")?;
    Some(rest.split('`').next()?.to_string())
}

/// The TOML value at a dotted key, for quoting in errors.
fn lookup(table: &toml::Table, key: &str) -> Option<String> {
    let mut parts = key.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Design> {
        Design::from_toml_str(s, Path::new("test.toml"))
    }

    #[test]
    fn empty_file_is_the_baseline() {
        assert_eq!(parse("").unwrap(), Design::default());
    }

    #[test]
    fn keys_override() {
        let d = parse("[engine]\ndisplacement_l = 1.5\n[isa]\npeak_power_kw = 0\n").unwrap();
        assert_eq!(d.engine.displacement_l, 1.5);
        assert_eq!(d.isa.peak_power_kw, 0.0);
        assert_eq!(d.battery, BatteryParams::default());
    }

    #[test]
    fn errors_name_key_and_value() {
        let e = parse("[engine]\ndisplacment_l = 1.5\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("test.toml") && e.contains("engine.displacment_l") && e.contains("1.5"),
            "{e}"
        );
        let e = parse("[engine]\ndisplacement_l = -1.5\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("engine.displacement_l") && e.contains("-1.5"),
            "{e}"
        );
        let e = parse("[engine]\ndisplacement_l = \"big\"\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("engine.displacement_l") && e.contains("big"),
            "{e}"
        );
        let e = parse("[battery]\nstrings = -2\n").unwrap_err().to_string();
        assert!(e.contains("battery.strings") && e.contains("-2"), "{e}");
        let e = parse("[engine]\ndisplacement_l = nan\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("engine.displacement_l") && e.contains("NaN"),
            "{e}"
        );
        let e = parse("[gearbox]\nratio = 3\n").unwrap_err().to_string();
        assert!(e.contains("gearbox"), "{e}");
        let e = parse("[engine\n").unwrap_err().to_string();
        assert!(e.contains("test.toml") && e.contains("line 1"), "{e}");
        let e = parse("[driveline]\ncvt_ratio_min = 3.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("driveline.cvt_ratio_max") && e.contains("3"),
            "{e}"
        );
    }
}
