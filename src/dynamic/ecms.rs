//! The optimal controller in the dynamic model: ECMS with the co-state of the quasi-static
//! shooting ([`crate::control::ecms_causal`]), adapted until the dynamic run ends
//! charge-sustaining. `docs/model.md` §10.4.
//!
//! The quasi-static λ is the fuel-optimal co-state of the cycle's 1 s steps; the dynamic model
//! follows the cycle with a driver, a 10 ms supervisor and the engine's minimum on and off
//! times, so the same λ ends a few thousandths of SOC away from the start. Where it ends
//! beyond the tolerance, λ is shot again on the dynamic model itself: a bracket grown from the
//! quasi-static λ by factors of 1.05, then Illinois false position on SOC(t_f) − SOC(0), which
//! rises as λ grows more negative (stored charge worth more fuel).

use serde::Serialize;

use crate::control::ecms_causal::ecms_costate;
use crate::control::OptimalParams;
use crate::design::Design;
use crate::error::Result;

use super::manoeuvre::Scenario;
use super::sim::{drive, DriveOptions, DriveResult};
use super::{DynVehicle, DynamicParams};

/// Most dynamic runs one adaptation may take.
pub const MAX_RUNS: u32 = 16;

/// How the co-state of a dynamic ECMS run was found.
#[derive(Debug, Clone, Serialize)]
pub struct CostateReport {
    /// λ of the quasi-static `ecms` shooting on the scenario's command, kg.
    pub lambda_quasi_static: f64,
    /// Whether that shooting met its tolerance.
    pub quasi_static_converged: bool,
    /// λ applied in the reported run, kg.
    pub lambda: f64,
    /// Whether λ had to move from the quasi-static one for the run to end charge-sustaining.
    pub adapted: bool,
    /// Dynamic runs made (1 when the quasi-static λ was charge-sustaining).
    pub runs: u32,
    /// Whether |SOC(t_f) − SOC(0)| ≤ `soc_tolerance` in the reported run.
    pub charge_sustaining: bool,
    pub soc_tolerance: f64,
}

/// Runs `scenario` under ECMS, adapting λ as the module docs say, and returns the run whose
/// final SOC is within `opt.soc_tolerance` of the start (or the closest one found).
pub fn drive_ecms(
    design: &Design,
    p: &DynamicParams,
    scenario: &Scenario,
    opts: &DriveOptions,
    opt: &OptimalParams,
) -> Result<(DriveResult, CostateReport)> {
    let v = DynVehicle::new(design, p);
    let (lambda_qs, qs_converged) = ecms_costate(&v.qs, opt, &scenario.command);
    let soc0 = v.qs.battery.soc_initial;
    let tol = opt.soc_tolerance;
    let run = |lambda: f64| -> Result<(f64, DriveResult)> {
        let o = DriveOptions {
            costate_kg: Some(lambda),
            ..opts.clone()
        };
        let r = drive(design, p, scenario, &o)?;
        Ok((r.summary.soc_final - soc0, r))
    };
    let mut runs = 1;
    let (e0, r0) = run(lambda_qs)?;
    let mut best = (e0.abs(), lambda_qs, r0);
    let report = |best: &(f64, f64, DriveResult), runs: u32| CostateReport {
        lambda_quasi_static: lambda_qs,
        quasi_static_converged: qs_converged,
        lambda: best.1,
        adapted: best.1 != lambda_qs,
        runs,
        charge_sustaining: best.0 <= tol,
        soc_tolerance: tol,
    };
    if e0.abs() <= tol {
        let rep = report(&best, runs);
        return Ok((best.2, rep));
    }
    // Bracket: SOC(t_f) rises as λ grows more negative (λ < 0).
    let grow = if e0 < 0.0 { 1.05 } else { 1.0 / 1.05 };
    let (mut a, mut fa) = (lambda_qs, e0);
    let (mut b, mut fb) = (lambda_qs, e0);
    while runs < MAX_RUNS && fb.signum() == fa.signum() {
        a = b;
        fa = fb;
        b *= grow;
        let (e, r) = run(b)?;
        runs += 1;
        fb = e;
        if e.abs() < best.0 {
            best = (e.abs(), b, r);
        }
        if best.0 <= tol {
            let rep = report(&best, runs);
            return Ok((best.2, rep));
        }
    }
    // Illinois false position inside [a, b].
    let mut side = 0i8;
    while runs < MAX_RUNS && fa.signum() != fb.signum() && best.0 > tol {
        let c = (a * fb - b * fa) / (fb - fa);
        let (fc, r) = run(c)?;
        runs += 1;
        if fc.abs() < best.0 {
            best = (fc.abs(), c, r);
        }
        if fc.signum() == fb.signum() {
            b = c;
            fb = fc;
            if side == -1 {
                fa /= 2.0;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb /= 2.0;
            }
            side = 1;
        }
    }
    let rep = report(&best, runs);
    Ok((best.2, rep))
}
