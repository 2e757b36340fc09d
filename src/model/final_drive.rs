//! Final drive (differential), seed §4.1.6, eqs 4.34–4.35: a gear set with constant ratio and
//! efficiency. Speeds: ω_s = r_fd·ω_w (CVT secondary from the wheel). Torques:
//! T_s = T_w/(r_fd·η_fd) when the wheel torque is positive (driving), T_w·η_fd/r_fd otherwise.
//!
//! `docs/model.md` §3 (driveline: final drive).

/// Final-drive parameters (the `[driveline]` keys `final_drive_ratio`, `final_drive_efficiency`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalDrive {
    /// r_fd, –. Baseline 3.7 (seed Table B.1).
    pub ratio: f64,
    /// η_fd, –. Baseline 0.95 (seed Table B.1).
    pub efficiency: f64,
}

/// CVT secondary speed from wheel speed, rad/s.
pub fn final_drive_input_speed(fd: &FinalDrive, omega_wheel: f64) -> f64 {
    fd.ratio * omega_wheel
}

/// Torque the CVT secondary must give for wheel torque `torque_wheel`, N·m.
pub fn final_drive_input_torque(fd: &FinalDrive, torque_wheel: f64) -> f64 {
    if torque_wheel >= 0.0 {
        torque_wheel / (fd.ratio * fd.efficiency)
    } else {
        torque_wheel * fd.efficiency / fd.ratio
    }
}

/// Wheel torque delivered for a CVT-secondary torque (inverse of [`final_drive_input_torque`]).
pub fn final_drive_output_torque(fd: &FinalDrive, torque_input: f64) -> f64 {
    if torque_input >= 0.0 {
        torque_input * fd.ratio * fd.efficiency
    } else {
        torque_input * fd.ratio / fd.efficiency
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_and_inverse() {
        let fd = FinalDrive {
            ratio: 3.7,
            efficiency: 0.95,
        };
        assert!((final_drive_input_torque(&fd, 351.5) - 100.0).abs() < 1e-9);
        assert!((final_drive_input_torque(&fd, -100.0) + 100.0 * 0.95 / 3.7).abs() < 1e-12);
        for t in [-300.0, -1.0, 0.0, 2.0, 500.0] {
            let back = final_drive_output_torque(&fd, final_drive_input_torque(&fd, t));
            assert!((back - t).abs() < 1e-9);
        }
        assert_eq!(final_drive_input_speed(&fd, 10.0), 37.0);
    }
}
