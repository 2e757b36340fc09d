//! Design files: one vehicle sizing in TOML, every key optional over the baseline, units in the
//! key names. Unknown keys are errors, so a typo never falls back silently to a default.
//!
//! Each section is one component's parameters, defined (with unit, baseline and plausible range)
//! beside its physics: `[vehicle]` in `model::road`, `[engine]` in `model::engine`, `[isa]` in
//! `model::isa`, `[battery]` in `model::battery`, `[driveline]` in `model::driveline`, and
//! `[rules]`, the rule-based controller's thresholds, in `control::rules`. `name` is optional.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::check::{show, Range};
use crate::control::rules::RulesParams;
use crate::error::{HevxError, Result};
use crate::model::battery::BatteryParams;
use crate::model::driveline::DrivelineParams;
use crate::model::engine::EngineParams;
use crate::model::isa::IsaParams;
use crate::model::road::VehicleParams;
use crate::model::vehicle::Vehicle;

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
        // serde reads a struct from an array by position (`vehicle = [1, 2]` would be a 2 kg
        // car); a section must be a table.
        for section in SECTIONS {
            if let Some(v) = table.get(section) {
                if !v.is_table() {
                    return Err(err(
                        section.to_string(),
                        format!(
                            "expected a table (a `[{section}]` section of `key = value` lines), \
                             found {} {v}",
                            v.type_str()
                        ),
                    ));
                }
            }
        }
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

    /// Every check of a design, component by component: each key within its range (the
    /// plausible ranges are documented with the keys in `model::<component>`), then the checks
    /// that relate keys (idle below redline, the SOC window around the initial SOC, a Willans
    /// map and full-load curve that stay physical over the speed range, the CVT's ratio order).
    /// The first failure is reported, naming the file, the key and its value.
    pub fn validate(&self, file: &Path) -> Result<()> {
        let err = |key: &str, message: String| HevxError::Design {
            file: file.to_path_buf(),
            key: key.into(),
            message,
        };
        let ranges = [
            self.vehicle.checks(),
            self.engine.checks(),
            self.isa.checks(),
            self.battery.checks(),
            self.driveline.checks(),
            self.rules.checks(),
            vec![(
                "rules.ratios",
                f64::from(self.rules.ratios),
                Range::Within(1.0, f64::from(MAX_RULES_RATIOS)),
            )],
        ];
        for (key, x, range) in ranges.into_iter().flatten() {
            if let Some(why) = range.violated(x) {
                return Err(err(key, format!("value {} {why}", show(x))));
            }
        }
        for cross in [
            self.engine.cross_checks(),
            self.driveline.cross_checks(),
            self.battery.cross_checks(),
        ] {
            if let Err((key, message)) = cross {
                return Err(err(key, message));
            }
        }
        Ok(())
    }

    /// The vehicle this design describes.
    pub fn vehicle(&self) -> Vehicle {
        Vehicle::assemble(
            self.label(),
            &self.vehicle,
            &self.engine,
            &self.isa,
            &self.battery,
            &self.driveline,
        )
    }

    /// The display name: `name`, else "design".
    pub fn label(&self) -> &str {
        self.name.as_deref().unwrap_or("design")
    }
}

/// The sections of a design file, each a table of keys.
const SECTIONS: [&str; 6] = ["vehicle", "engine", "isa", "battery", "driveline", "rules"];

/// Most CVT ratios the rule-based controller tries per step (its work per step grows with it).
pub const MAX_RULES_RATIOS: u32 = 1024;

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
        let e = parse("[engine]\ndisplacement_l = 25\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("engine.displacement_l")
                && e.contains("value 25 is outside the plausible range [0.05, 20]"),
            "{e}"
        );
        let e = parse("[battery]\ncell_ocv_slope_v = 1.35\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("battery.cell_ocv_slope_v") && e.contains("1.35"),
            "{e}"
        );
        let e = parse("isa = \"big\"\n").unwrap_err().to_string();
        assert!(
            e.contains("key `isa`") && e.contains("expected a table"),
            "{e}"
        );
        let e = parse("[driveline]\ncvt_ratio_min = 3.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("driveline.cvt_ratio_max") && e.contains("3"),
            "{e}"
        );
    }
}
