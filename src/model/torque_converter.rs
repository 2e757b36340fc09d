//! Torque converter with a minimum-slip lockup clutch, seed §4.1.4 (eqs 4.28–4.30) and §4.2.3
//! (Kotwicki regression, eqs 4.52–4.57), `docs/model.md` §3.
//!
//! Pump = crankshaft (engine + ISA), turbine = CVT primary. Speeds in rad/s, torques in N·m.
//! - **locked** (minimum slip): ω_pump = ω_turbine + Δω_slip·sign(T), torque passes unchanged up to
//!   the clutch limit. The seed gives the slip (50 rev/min) for positive torque; with the wheels
//!   driving (overrun) hevx takes the mirror image, ω_pump = ω_turbine − Δω_slip (assumed).
//! - **open**, multiplication mode (SR = ω_t/ω_p below the coupling point):
//!   T_p = b1ω_p² + b2ω_pω_t + b3ω_t², T_t = c1ω_p² + c2ω_pω_t + c3ω_t²;
//!   coupling mode: T_p = T_t = a1ω_p² + a2ω_pω_t + a3ω_t². Multiplication is used while it gives
//!   T_t > T_p, which places the coupling point at SR ≈ 0.883 for the seed's coefficients.

/// Torque-converter parameters (Table B.1). Set in the `[driveline]` section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueConverter {
    /// Pump-torque coefficients in multiplication mode b1, b2, b3, N·m·s²/rad².
    /// Baseline (0.0034325, 0.002221, −0.0046041).
    pub b: [f64; 3],
    /// Turbine-torque coefficients in multiplication mode c1, c2, c3, N·m·s²/rad².
    /// Baseline (0.0057656, 0.0003107, −0.0054323).
    pub c: [f64; 3],
    /// Coupling-mode coefficients a1, a2, a3, N·m·s²/rad². Baseline (−0.0067644, 0.0320084, −0.0252441).
    pub a: [f64; 3],
    /// Lockup-clutch slip Δω_slip, rad/s. Baseline 50 rev/min.
    pub slip_radps: f64,
    /// Lockup-clutch torque capacity, N·m. Baseline 350 N·m.
    pub clutch_max_torque_nm: f64,
}

/// The state of the converter in one step (also a trace column: 0 locked, 1 open-multiplication,
/// 2 open-coupling, 3 disengaged/idle at standstill).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[repr(u32)]
pub enum TcState {
    Locked = 0,
    Multiplication = 1,
    Coupling = 2,
    Disengaged = 3,
}

/// Speed ratio at which multiplication-mode turbine and pump torques are equal (the coupling
/// point): the root in (0, 1] of (c1−b1) + (c2−b2)·SR + (c3−b3)·SR² = 0.
pub fn torque_converter_coupling_sr(tc: &TorqueConverter) -> f64 {
    let k0 = tc.c[0] - tc.b[0];
    let k1 = tc.c[1] - tc.b[1];
    let k2 = tc.c[2] - tc.b[2];
    if k2.abs() < 1e-15 {
        return (-k0 / k1).clamp(0.0, 1.0);
    }
    let disc = (k1 * k1 - 4.0 * k2 * k0).max(0.0).sqrt();
    let r1 = (-k1 + disc) / (2.0 * k2);
    let r2 = (-k1 - disc) / (2.0 * k2);
    let ok = |r: f64| (0.0..=1.0).contains(&r);
    match (ok(r1), ok(r2)) {
        (true, true) => r1.min(r2),
        (true, false) => r1,
        (false, true) => r2,
        (false, false) => 1.0,
    }
}

/// Pump and turbine torques of the open converter at speeds (ω_p, ω_t), forward drive
/// (ω_p ≥ ω_t ≥ 0): returns (T_p, T_t, state).
pub fn torque_converter_open_torques(
    tc: &TorqueConverter,
    omega_pump: f64,
    omega_turbine: f64,
) -> (f64, f64, TcState) {
    let (wp, wt) = (omega_pump, omega_turbine);
    let quad = |k: &[f64; 3]| k[0] * wp * wp + k[1] * wp * wt + k[2] * wt * wt;
    let tp = quad(&tc.b);
    let tt = quad(&tc.c);
    if tt > tp {
        (tp, tt, TcState::Multiplication)
    } else {
        let t = quad(&tc.a);
        (t, t, TcState::Coupling)
    }
}

/// Pump speed at which the open converter gives turbine torque `torque_turbine` ≥ 0 at turbine
/// speed `omega_turbine` ≥ 0, rad/s (forward drive). Inverts the regression of the mode that holds
/// at the solution.
pub fn torque_converter_pump_speed(
    tc: &TorqueConverter,
    omega_turbine: f64,
    torque_turbine: f64,
) -> f64 {
    let wt = omega_turbine.max(0.0);
    let tt = torque_turbine.max(0.0);
    // Multiplication: c1·ωp² + c2·ωt·ωp + (c3·ωt² − T_t) = 0, larger root.
    let (c1, c2, c3) = (tc.c[0], tc.c[1], tc.c[2]);
    let disc = (c2 * wt).powi(2) - 4.0 * c1 * (c3 * wt * wt - tt);
    let wp_mult = (-c2 * wt + disc.max(0.0).sqrt()) / (2.0 * c1);
    let sr_c = torque_converter_coupling_sr(tc);
    if wt <= sr_c * wp_mult {
        return wp_mult;
    }
    // Coupling: with x = ω_p/ω_t, T_t = ω_t²·(a1·x² + a2·x + a3), increasing in x on [1, 1/SR_c].
    let (a1, a2, a3) = (tc.a[0], tc.a[1], tc.a[2]);
    let q = a3 - tt / (wt * wt);
    let d = a2 * a2 - 4.0 * a1 * q;
    let x = if a1.abs() < 1e-15 {
        -q / a2
    } else {
        (-a2 + d.max(0.0).sqrt()) / (2.0 * a1)
    };
    wt * x.max(1.0)
}

/// Stall torque ratio T_t/T_p at SR = 0 (c1/b1).
pub fn torque_converter_stall_ratio(tc: &TorqueConverter) -> f64 {
    tc.c[0] / tc.b[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::driveline::DrivelineParams;

    fn tc() -> TorqueConverter {
        DrivelineParams::default().torque_converter()
    }

    #[test]
    fn stall_ratio_and_coupling_point() {
        let t = tc();
        let stall = torque_converter_stall_ratio(&t);
        assert!((stall - 1.68).abs() <= 0.02, "stall torque ratio {stall}");
        // Hand value: 0.0008282·SR² + 0.0019103·SR − 0.0023331 = 0 → SR = 0.8832.
        let sr = torque_converter_coupling_sr(&t);
        assert!((sr - 0.8832).abs() < 0.001, "coupling SR {sr}");
        // Torque ratio at stall from the regression itself.
        let (tp, tt, st) = torque_converter_open_torques(&t, 200.0, 0.0);
        assert_eq!(st, TcState::Multiplication);
        assert!((tt / tp - stall).abs() < 1e-12);
    }

    #[test]
    fn torque_is_continuous_across_the_mode_change() {
        let t = tc();
        let sr = torque_converter_coupling_sr(&t);
        let wp = 250.0;
        let (tp_lo, tt_lo, s_lo) = torque_converter_open_torques(&t, wp, wp * (sr - 1e-6));
        let (tp_hi, tt_hi, s_hi) = torque_converter_open_torques(&t, wp, wp * (sr + 1e-6));
        assert_eq!(s_lo, TcState::Multiplication);
        assert_eq!(s_hi, TcState::Coupling);
        // The regressions of the two modes meet within 1 % at the coupling point
        // (hand: 0.0018026·ωp² multiplication vs 0.0018136·ωp² coupling).
        assert!((tp_lo - tp_hi).abs() / tp_lo < 0.01, "{tp_lo} vs {tp_hi}");
        assert!((tt_lo - tt_hi).abs() / tt_lo < 0.01, "{tt_lo} vs {tt_hi}");
        // Coupling torque vanishes at SR = 1.
        let (t1, _, _) = torque_converter_open_torques(&t, wp, wp);
        assert!(t1.abs() < 1e-3 * wp * wp * 1e-3, "{t1}");
    }

    #[test]
    fn pump_speed_inverts_the_regression() {
        let t = tc();
        for &(wt, tt) in &[
            (0.0, 50.0),
            (20.0, 80.0),
            (60.0, 120.0),
            (150.0, 20.0),
            (300.0, 40.0),
        ] {
            let wp = torque_converter_pump_speed(&t, wt, tt);
            assert!(wp >= wt);
            let (_, tt_back, _) = torque_converter_open_torques(&t, wp, wt);
            assert!(
                (tt_back - tt).abs() < 1e-6 * tt.max(1.0),
                "wt {wt} tt {tt}: wp {wp} gives {tt_back}"
            );
        }
        // Stall, by hand: ωp = sqrt(50/0.0057656) = 93.12 rad/s.
        let wp = torque_converter_pump_speed(&t, 0.0, 50.0);
        assert!((wp - 93.124).abs() < 0.01, "{wp}");
    }
}
