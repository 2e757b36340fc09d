//! Many designs on many cycles: the CPU path of a sweep. Designs are evaluated in parallel
//! (rayon, one design per task, its cycles in turn), each under its own controller instance, and
//! every (design, cycle) gives one [`EvalRecord`].

use rayon::prelude::*;
use serde::Serialize;

use crate::control::verdict::{cannot_follow_reason, soc_miss_reason, CHARGE_SUSTAINING_TOL};
use crate::control::{self, ControllerKind, OptimalParams};
use crate::cycle::Cycle;
use crate::design::Design;
use crate::error::Result;
use crate::eval::sim::simulate;

/// The result of one design on one cycle.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EvalRecord {
    /// Index of the design in the input list.
    pub design_id: usize,
    pub design: String,
    pub cycle: String,
    pub controller: ControllerKind,
    pub mass_kg: f64,
    pub fuel_kg: f64,
    pub mpg: Option<f64>,
    pub l_per_100km: f64,
    pub soc_initial: f64,
    pub soc_final: f64,
    pub delta_e_over_fuel: f64,
    pub lambda0: Option<f64>,
    pub shooting_iterations: Option<u32>,
    pub converged: Option<bool>,
    pub unmet_demand_s: f64,
    /// The design follows the cycle, is charge-sustaining (its optimal controller converged, or
    /// |ΔE/E_fuel| ≤ 1 % for a heuristic) and broke no hard limit.
    pub feasible: bool,
    pub infeasible_reason: Option<String>,
    /// Hamiltonian-candidate evaluations spent (planning and the final pass).
    pub candidate_evaluations: u64,
    /// Which co-state gave the applied `pmp` result: `pmp` (SOC-dependent) or `ecms` (constant);
    /// None for other controllers.
    pub costate_model: Option<String>,
}

/// The verdict of an optimal controller's result held to what it claims: a result reported as
/// converged whose final SOC is off SOC(0) by more than `tol` is not converged (the reason says
/// by how much). Returns (converged, reason to add).
pub fn converged_verdict(
    converged: Option<bool>,
    soc_initial: f64,
    soc_final: f64,
    tol: f64,
) -> (Option<bool>, Option<String>) {
    let off = soc_final - soc_initial;
    match converged {
        Some(true) if off.abs() > tol => (Some(false), Some(soc_miss_reason(off, tol))),
        c => (c, None),
    }
}

/// Evaluates every design on every cycle under `controller`.
pub fn evaluate_designs(
    designs: &[Design],
    cycles: &[Cycle],
    controller: ControllerKind,
    opt: &OptimalParams,
) -> Result<Vec<EvalRecord>> {
    // Reject bad settings once, before any work.
    opt.validate()?;
    let per_design: Vec<Result<Vec<EvalRecord>>> = designs
        .par_iter()
        .enumerate()
        .map(|(id, d)| {
            let v = d.vehicle();
            cycles
                .iter()
                .map(|c| {
                    let mut ctrl = control::build_with(controller, &d.rules, opt)?;
                    let s = simulate(&v, c, ctrl.as_mut(), false).summary;
                    let mut reason = s.control.infeasible_reason.clone();
                    let (converged, off) = converged_verdict(
                        s.control.converged,
                        s.soc_initial,
                        s.soc_final,
                        opt.soc_tolerance,
                    );
                    if reason.is_none() {
                        reason = off;
                    }
                    // DP ends within its terminal band |SOC(t_f) − SOC(0)| ≤ tolerance, the
                    // same criterion as the shooting controllers' (a small pack's I²R losses
                    // put ΔE/E_fuel beyond 1 % with SOC back where it started).
                    let sustaining = match converged {
                        Some(ok) => ok,
                        None if controller == ControllerKind::Dp => {
                            (s.soc_final - s.soc_initial).abs() <= opt.soc_tolerance * (1.0 + 1e-9)
                        }
                        None => s.charge_sustaining,
                    };
                    if reason.is_none() && !sustaining && controller == ControllerKind::Dp {
                        reason = Some(soc_miss_reason(
                            s.soc_final - s.soc_initial,
                            opt.soc_tolerance,
                        ));
                    }
                    if reason.is_none() && !sustaining {
                        reason = Some(format!(
                            "not charge-sustaining: ΔE/E_fuel = {:+.4} (limit ±{})",
                            s.delta_e_over_fuel, CHARGE_SUSTAINING_TOL
                        ));
                    }
                    if reason.is_none() && s.unmet_demand_s > 0.0 {
                        reason = Some(cannot_follow_reason(s.unmet_demand_s, None));
                    }
                    if reason.is_none() && s.infeasible_steps > 0 {
                        reason = Some(format!("{} steps broke a hard limit", s.infeasible_steps));
                    }
                    Ok(EvalRecord {
                        design_id: id,
                        design: s.design.clone(),
                        cycle: s.cycle.clone(),
                        controller: s.controller,
                        mass_kg: s.mass_kg,
                        fuel_kg: s.fuel_kg,
                        mpg: s.mpg,
                        l_per_100km: s.l_per_100km,
                        soc_initial: s.soc_initial,
                        soc_final: s.soc_final,
                        delta_e_over_fuel: s.delta_e_over_fuel,
                        lambda0: s.control.lambda0,
                        shooting_iterations: s.control.shooting_iterations,
                        converged,
                        unmet_demand_s: s.unmet_demand_s,
                        feasible: reason.is_none(),
                        infeasible_reason: reason,
                        candidate_evaluations: s.control.candidate_evaluations,
                        costate_model: s.control.costate_model.map(str::to_string),
                    })
                })
                .collect()
        })
        .collect();
    let mut out = Vec::with_capacity(designs.len() * cycles.len());
    for r in per_design {
        out.extend(r?);
    }
    Ok(out)
}

/// The ranges random sizings are drawn from (uniformly): the usual design variables of
/// `docs/model.md` §1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DesignRanges {
    pub displacement_l: (f64, f64),
    pub isa_peak_power_kw: (f64, f64),
    pub battery_strings: (u32, u32),
    pub final_drive_ratio: (f64, f64),
}

impl Default for DesignRanges {
    fn default() -> Self {
        DesignRanges {
            displacement_l: (1.0, 3.2),
            isa_peak_power_kw: (5.0, 60.0),
            battery_strings: (1, 10),
            final_drive_ratio: (3.2, 4.4),
        }
    }
}

/// SplitMix64: a small, well-mixed, seedable generator (no dependency, reproducible everywhere).
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` sizings of the baseline drawn uniformly from `ranges` with `seed`, named `random-<i>`.
pub fn random_designs(n: usize, seed: u64, ranges: &DesignRanges) -> Vec<Design> {
    let mut rng = SplitMix64(seed);
    let mut uni = |(lo, hi): (f64, f64)| lo + (hi - lo) * rng.next_f64();
    (0..n)
        .map(|i| {
            let mut d = Design::baseline();
            d.name = Some(format!("random-{i}"));
            d.engine.displacement_l = uni(ranges.displacement_l);
            d.isa.peak_power_kw = uni(ranges.isa_peak_power_kw);
            let (lo, hi) = ranges.battery_strings;
            d.battery.strings =
                lo + ((uni((0.0, 1.0)) * f64::from(hi - lo + 1)) as u32).min(hi - lo);
            d.driveline.final_drive_ratio = uni(ranges.final_drive_ratio);
            d
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_reference_values() {
        // First outputs of SplitMix64 seeded with 0 (Vigna's reference implementation).
        let mut r = SplitMix64(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn random_designs_stay_in_range_and_repeat_with_the_seed() {
        let r = DesignRanges::default();
        let a = random_designs(200, 7, &r);
        assert_eq!(a, random_designs(200, 7, &r));
        assert_ne!(a, random_designs(200, 8, &r));
        for d in &a {
            assert!((1.0..3.2).contains(&d.engine.displacement_l));
            assert!((5.0..60.0).contains(&d.isa.peak_power_kw));
            assert!((1..=10).contains(&d.battery.strings));
            assert!((3.2..4.4).contains(&d.driveline.final_drive_ratio));
        }
        let strings: std::collections::BTreeSet<u32> =
            a.iter().map(|d| d.battery.strings).collect();
        assert_eq!(strings.len(), 10, "every string count drawn: {strings:?}");
    }
}
