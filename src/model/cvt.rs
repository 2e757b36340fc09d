//! Continuously variable transmission, seed §4.1.5, eqs 4.31–4.33: a push-belt CVT with constant
//! efficiency. r = ω_p/ω_s within [r_min, r_max]; T_p = T_s/(r·η_cvt) when driving,
//! T_s·η_cvt/r when the wheels drive the engine side.
//!
//! `docs/model.md` §3 (driveline: CVT).

/// CVT parameters (the `[driveline]` keys `cvt_ratio_min`, `cvt_ratio_max`, `cvt_efficiency`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cvt {
    /// r_min (overdrive end), –. Baseline 0.42 (seed Table B.1).
    pub ratio_min: f64,
    /// r_max (launch end), –. Baseline 2.15 (seed Table B.1).
    pub ratio_max: f64,
    /// η_cvt, –. Baseline 0.85 (seed Table B.1; constant).
    pub efficiency: f64,
}

/// CVT primary speed, rad/s.
pub fn cvt_primary_speed(_c: &Cvt, ratio: f64, omega_secondary: f64) -> f64 {
    ratio * omega_secondary
}

/// Torque the CVT primary must give for secondary torque `torque_secondary`, N·m.
pub fn cvt_primary_torque(c: &Cvt, ratio: f64, torque_secondary: f64) -> f64 {
    if torque_secondary >= 0.0 {
        torque_secondary / (ratio * c.efficiency)
    } else {
        torque_secondary * c.efficiency / ratio
    }
}

/// Secondary torque delivered for a primary torque (inverse of [`cvt_primary_torque`]).
pub fn cvt_secondary_torque(c: &Cvt, ratio: f64, torque_primary: f64) -> f64 {
    if torque_primary >= 0.0 {
        torque_primary * ratio * c.efficiency
    } else {
        torque_primary * ratio / c.efficiency
    }
}

/// The i-th of `n` ratios spread evenly over [lo, hi] (i = 0 is `hi`, the launch end).
/// With n = 1 the single ratio is `hi`.
pub fn cvt_ratio_grid(lo: f64, hi: f64, n: u32, i: u32) -> f64 {
    if n <= 1 {
        hi
    } else {
        hi - (hi - lo) * f64::from(i) / f64::from(n - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_both_directions() {
        let c = Cvt {
            ratio_min: 0.42,
            ratio_max: 2.15,
            efficiency: 0.85,
        };
        assert!((cvt_primary_torque(&c, 2.0, 170.0) - 100.0).abs() < 1e-12);
        assert!((cvt_primary_torque(&c, 2.0, -200.0) + 85.0).abs() < 1e-12);
        for t in [-50.0, 0.0, 75.0] {
            let back = cvt_secondary_torque(&c, 0.9, cvt_primary_torque(&c, 0.9, t));
            assert!((back - t).abs() < 1e-12);
        }
        assert_eq!(cvt_ratio_grid(0.5, 2.0, 4, 0), 2.0);
        assert_eq!(cvt_ratio_grid(0.5, 2.0, 4, 3), 0.5);
        assert_eq!(cvt_ratio_grid(0.5, 2.0, 4, 1), 1.5);
    }
}
