//! The `[driveline]` section of a design file: final drive (seed §4.1.6), CVT (§4.1.5) and the
//! torque converter with its lockup clutch (§4.1.4, §4.2.3). Builds the three components.
//!
//! `docs/model.md` §3 (driveline: its design-file keys).

use serde::{Deserialize, Serialize};

use super::cvt::Cvt;
use super::final_drive::FinalDrive;
use super::torque_converter::TorqueConverter;
use crate::check::Range;
use crate::units::RADPS_PER_RPM;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrivelineParams {
    /// Final drive ratio r_fd, –. Baseline 3.7 (seed Table B.1). Range [0.5, 20].
    pub final_drive_ratio: f64,
    /// Final drive efficiency η_fd, –. Baseline 0.95 (seed Table B.1). Range (0, 1].
    pub final_drive_efficiency: f64,
    /// Smallest CVT ratio (overdrive), –. Baseline 0.42 (seed Table B.1). Range [0.05, 10].
    pub cvt_ratio_min: f64,
    /// Largest CVT ratio (launch), –. Baseline 2.15 (seed Table B.1). Range [cvt_ratio_min, 10].
    pub cvt_ratio_max: f64,
    /// CVT efficiency η_cvt (constant), –. Baseline 0.85 (seed Table B.1). Range (0, 1].
    pub cvt_efficiency: f64,
    /// Lockup-clutch slip while transmitting torque, rev/min. Baseline 50 (seed Table B.1).
    /// Range [0, 1000] rev/min.
    pub tc_slip_rpm: f64,
    /// Lockup-clutch torque capacity, N·m. Baseline 350 (seed Table B.1). Range [1, 100 000] N·m.
    pub tc_clutch_max_torque_nm: f64,
    /// Kotwicki pump-torque coefficients, multiplication mode, N·m·s²/rad².
    /// Baseline [0.0034325, 0.002221, −0.0046041] (seed Table B.1).
    pub tc_pump_coefficients: [f64; 3],
    /// Kotwicki turbine-torque coefficients, multiplication mode, N·m·s²/rad².
    /// Baseline [0.0057656, 0.0003107, −0.0054323] (seed Table B.1).
    pub tc_turbine_coefficients: [f64; 3],
    /// Kotwicki coupling-mode coefficients, N·m·s²/rad².
    /// Baseline [−0.0067644, 0.0320084, −0.0252441] (seed Table B.1).
    pub tc_coupling_coefficients: [f64; 3],
}

impl Default for DrivelineParams {
    fn default() -> Self {
        DrivelineParams {
            final_drive_ratio: 3.7,
            final_drive_efficiency: 0.95,
            cvt_ratio_min: 0.42,
            cvt_ratio_max: 2.15,
            cvt_efficiency: 0.85,
            tc_slip_rpm: 50.0,
            tc_clutch_max_torque_nm: 350.0,
            tc_pump_coefficients: [0.0034325, 0.002221, -0.0046041],
            tc_turbine_coefficients: [0.0057656, 0.0003107, -0.0054323],
            tc_coupling_coefficients: [-0.0067644, 0.0320084, -0.0252441],
        }
    }
}

impl DrivelineParams {
    /// The range of each `[driveline]` key (documented with the key).
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        let mut c = vec![
            (
                "driveline.final_drive_ratio",
                self.final_drive_ratio,
                Range::Within(0.5, 20.0),
            ),
            (
                "driveline.final_drive_efficiency",
                self.final_drive_efficiency,
                Range::Fraction,
            ),
            (
                "driveline.cvt_ratio_min",
                self.cvt_ratio_min,
                Range::Within(0.05, 10.0),
            ),
            (
                "driveline.cvt_ratio_max",
                self.cvt_ratio_max,
                Range::Within(0.05, 10.0),
            ),
            (
                "driveline.cvt_efficiency",
                self.cvt_efficiency,
                Range::Fraction,
            ),
            (
                "driveline.tc_slip_rpm",
                self.tc_slip_rpm,
                Range::Within(0.0, 1000.0),
            ),
            (
                "driveline.tc_clutch_max_torque_nm",
                self.tc_clutch_max_torque_nm,
                Range::Within(1.0, 100_000.0),
            ),
        ];
        for (key, arr) in [
            ("driveline.tc_pump_coefficients", self.tc_pump_coefficients),
            (
                "driveline.tc_turbine_coefficients",
                self.tc_turbine_coefficients,
            ),
            (
                "driveline.tc_coupling_coefficients",
                self.tc_coupling_coefficients,
            ),
        ] {
            c.extend(arr.map(|x| (key, x, Range::Finite)));
        }
        c
    }

    /// The checks that relate `[driveline]` keys: cvt_ratio_min ≤ cvt_ratio_max.
    pub fn cross_checks(&self) -> Result<(), (&'static str, String)> {
        if self.cvt_ratio_max < self.cvt_ratio_min {
            return Err((
                "driveline.cvt_ratio_max",
                format!(
                    "value {} is below driveline.cvt_ratio_min = {}",
                    self.cvt_ratio_max, self.cvt_ratio_min
                ),
            ));
        }
        Ok(())
    }

    pub fn final_drive(&self) -> FinalDrive {
        FinalDrive {
            ratio: self.final_drive_ratio,
            efficiency: self.final_drive_efficiency,
        }
    }

    pub fn cvt(&self) -> Cvt {
        Cvt {
            ratio_min: self.cvt_ratio_min,
            ratio_max: self.cvt_ratio_max,
            efficiency: self.cvt_efficiency,
        }
    }

    pub fn torque_converter(&self) -> TorqueConverter {
        TorqueConverter {
            b: self.tc_pump_coefficients,
            c: self.tc_turbine_coefficients,
            a: self.tc_coupling_coefficients,
            slip_radps: self.tc_slip_rpm * RADPS_PER_RPM,
            clutch_max_torque_nm: self.tc_clutch_max_torque_nm,
        }
    }
}
