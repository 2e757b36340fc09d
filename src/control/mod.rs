//! Energy management (seed §4.1.8 and chapter 5; `MODEL.md` §7). A controller chooses, each
//! step, the CVT ratio, whether the engine runs and its torque, and whether the ISA may charge or
//! discharge; [`crate::model::vehicle::vehicle_step`] applies the choice. All controllers obey
//! the rules of seed Table 5.1 through that shared step: the request is met first, the engine is
//! off below idle, regeneration before friction braking, both machines at their maximum (and the
//! shortfall recorded) when the request exceeds them.

pub mod engine_only;
pub mod rules;

use crate::design::Design;
use crate::error::{HevxError, Result};
use crate::model::cvt::cvt_ratio_grid;
use crate::model::vehicle::{vehicle_step, Decision, Demand, Outcome, Vehicle};

/// One step's choice, and a short name for the controller's state (a trace column).
pub struct Choice {
    pub decision: Decision,
    pub mode: &'static str,
}

/// A causal energy-management strategy.
pub trait Controller {
    /// Name as given on the command line.
    fn name(&self) -> &'static str;
    /// Called once before a cycle starts.
    fn reset(&mut self, _vehicle: &Vehicle) {}
    /// Chooses the control for one step at state of charge `soc`.
    fn decide(&mut self, vehicle: &Vehicle, demand: &Demand, soc: f64) -> Choice;
}

/// The controllers the command line knows.
pub const CONTROLLERS: &[&str] = &["engine-only", "rules"];

/// Builds a controller by name with the parameters of `design`.
pub fn build(name: &str, design: &Design) -> Result<Box<dyn Controller>> {
    match name {
        "engine-only" => Ok(Box::new(engine_only::EngineOnly::default())),
        "rules" => Ok(Box::new(rules::Rules::new(design.rules.clone()))),
        other => Err(HevxError::Invalid(format!(
            "unknown controller `{other}` (known: {})",
            CONTROLLERS.join(", ")
        ))),
    }
}

/// Is `a` a better outcome than `b` for a controller minimising `cost`? Feasible beats
/// infeasible, then less unmet torque (meeting the request comes first), then lower cost.
pub fn better(a: &Outcome, cost_a: f64, b: &Outcome, cost_b: f64) -> bool {
    if a.feasible != b.feasible {
        return a.feasible;
    }
    let unmet_tol = 1e-6;
    if (a.torque_unmet - b.torque_unmet).abs() > unmet_tol {
        return a.torque_unmet < b.torque_unmet;
    }
    cost_a < cost_b
}

/// Evaluates `make(ratio)` at `n` CVT ratios over the design's range and keeps the best by
/// [`better`] with `cost`. Returns the chosen decision and its outcome.
pub fn best_over_ratios(
    v: &Vehicle,
    d: &Demand,
    soc: f64,
    n: u32,
    mut make: impl FnMut(f64) -> Decision,
    cost: impl Fn(&Outcome) -> f64,
) -> (Decision, Outcome) {
    let mut best: Option<(Decision, Outcome, f64)> = None;
    for i in 0..n {
        let r = cvt_ratio_grid(v.cvt.ratio_min, v.cvt.ratio_max, n, i);
        let dec = make(r);
        let out = vehicle_step(v, d, soc, &dec);
        let c = cost(&out);
        let keep = match &best {
            None => true,
            Some((_, bo, bc)) => better(&out, c, bo, *bc),
        };
        if keep {
            best = Some((dec, out, c));
        }
    }
    let (dec, out, _) = best.expect("at least one CVT ratio");
    (dec, out)
}
