//! Energy management (seed §4.1.8 and chapter 5; `docs/model.md` §7). A controller chooses, each
//! step, the CVT ratio, whether the engine runs and its torque, and whether the ISA may charge or
//! discharge; [`crate::model::vehicle::vehicle_step`] applies the choice. All controllers obey
//! the rules of seed Table 5.1 through that shared step: the request is met first, the engine is
//! off below idle, regeneration before friction braking, both machines at their maximum (and the
//! shortfall recorded) when the request exceeds them.

pub mod candidates;
pub mod dp;
pub mod ecms_causal;
pub mod engine_only;
pub mod pmp;
pub mod rules;
pub mod shooting;
pub mod sliding;
pub mod verdict;
pub mod window;

use crate::cycle::Cycle;
use crate::error::{HevxError, Result};
use crate::model::cvt::cvt_ratio_grid;
use crate::model::vehicle::{vehicle_step, Decision, Demand, Outcome, Vehicle};
use rules::RulesParams;

/// One step's choice, and a short name for the controller's state (a trace column).
pub struct Choice {
    pub decision: Decision,
    pub mode: &'static str,
    /// Co-state λ used for this step, kg (optimal controllers; NaN otherwise).
    pub costate: f64,
    /// Hamiltonian of the chosen candidate, kg/s (optimal controllers; NaN otherwise).
    pub hamiltonian: f64,
}

impl Choice {
    /// A choice of a controller without co-state.
    pub fn plain(decision: Decision, mode: &'static str) -> Choice {
        Choice {
            decision,
            mode,
            costate: f64::NAN,
            hamiltonian: f64::NAN,
        }
    }
}

/// What an optimal controller reports about its solution (all `None` for causal heuristics).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ControllerReport {
    /// Initial co-state λ(0) found by shooting, kg (first window for `pmp-window`).
    pub lambda0: Option<f64>,
    /// Cycle simulations the shooting needed (summed over windows).
    pub shooting_iterations: Option<u32>,
    /// Whether |SOC(t_f) − SOC(0)| met the tolerance (every window for `pmp-window`).
    pub converged: Option<bool>,
    /// Why the design could not be made charge-sustaining or could not follow the cycle.
    pub infeasible_reason: Option<String>,
    /// The SOC grid of `dp`, e.g. "0.500:0.00025:0.800 (1201 points)".
    pub dp_soc_grid: Option<String>,
    /// Hamiltonian-candidate evaluations spent (planning and the final pass).
    pub candidate_evaluations: u64,
    /// Number of prediction windows (`pmp-window`).
    pub windows: Option<u32>,
    /// Which co-state the applied `pmp` result came from: `pmp` (SOC-dependent co-state) or
    /// `ecms` (constant co-state), the better charge-sustaining of the two shootings.
    pub costate_model: Option<&'static str>,
}

/// A causal energy-management strategy.
pub trait Controller {
    /// Which controller this is.
    fn kind(&self) -> ControllerKind;
    /// Name as given on the command line.
    fn name(&self) -> &'static str {
        self.kind().name()
    }
    /// Called once before a cycle starts; optimal controllers plan over the whole cycle here.
    fn reset(&mut self, _vehicle: &Vehicle, _cycle: &Cycle) {}
    /// Chooses the control for step `step` (0-based index into `Cycle::steps`) at state of
    /// charge `soc`. Not called for key-off steps.
    fn decide(&mut self, vehicle: &Vehicle, step: usize, demand: &Demand, soc: f64) -> Choice;
    /// What the controller found (optimal controllers), after the run.
    fn report(&self) -> ControllerReport {
        ControllerReport::default()
    }
}

/// The energy-management strategies hevx knows: one name each on the command line
/// (`--controller`), in sweep files (`controller = "…"`) and in outputs.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
#[value(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The engine alone, no ISA (the conventional reference).
    EngineOnly,
    /// The rule-based controller of seed §5.1.1 with the design's `[rules]`.
    Rules,
    /// Pontryagin's minimum principle with a SOC-dependent co-state, shot to a
    /// charge-sustaining end (seed §5.1.2); the constant co-state is shot beside it and the
    /// better charge-sustaining result kept.
    Pmp,
    /// The equivalent consumption minimisation strategy: PMP with a constant co-state.
    Ecms,
    /// Dynamic programming over a SOC grid: the yardstick of the others.
    Dp,
    /// PMP over consecutive or receding prediction windows (seed §5.1.4).
    PmpWindow,
}

impl ControllerKind {
    /// Every kind, in the order help texts list them.
    pub const ALL: [ControllerKind; 6] = [
        ControllerKind::EngineOnly,
        ControllerKind::Rules,
        ControllerKind::Pmp,
        ControllerKind::Ecms,
        ControllerKind::Dp,
        ControllerKind::PmpWindow,
    ];

    /// The name used on the command line, in files and in outputs.
    pub const fn name(self) -> &'static str {
        match self {
            ControllerKind::EngineOnly => "engine-only",
            ControllerKind::Rules => "rules",
            ControllerKind::Pmp => "pmp",
            ControllerKind::Ecms => "ecms",
            ControllerKind::Dp => "dp",
            ControllerKind::PmpWindow => "pmp-window",
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = HevxError;
    fn from_str(s: &str) -> Result<Self> {
        ControllerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let known: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
                HevxError::Unknown {
                    what: "controller",
                    name: s.into(),
                    known: known.join(", "),
                }
            })
    }
}

/// Builds a controller of `kind` with the rule-based controller's parameters `rules` (a design's
/// `[rules]`) and the optimal-control settings `opt` (grids, tolerances, window).
pub fn build_with(
    kind: ControllerKind,
    rules: &RulesParams,
    opt: &OptimalParams,
) -> Result<Box<dyn Controller>> {
    opt.validate()?;
    Ok(match kind {
        ControllerKind::EngineOnly => Box::new(engine_only::EngineOnly::default()),
        ControllerKind::Rules => Box::new(rules::Rules::new(rules.clone())),
        ControllerKind::Pmp => Box::new(pmp::Pmp::new(opt.clone(), pmp::BatteryModel::Variable)),
        ControllerKind::Ecms => Box::new(pmp::Pmp::new(opt.clone(), pmp::BatteryModel::Constant)),
        ControllerKind::Dp => Box::new(dp::Dp::new(opt.clone())),
        ControllerKind::PmpWindow => Box::new(window::PmpWindow::new(opt.clone())),
    })
}

/// Builds a controller of `kind` with default optimal-control settings.
pub fn build(kind: ControllerKind, rules: &RulesParams) -> Result<Box<dyn Controller>> {
    build_with(kind, rules, &OptimalParams::default())
}

/// Settings of the optimal controllers (`pmp`, `ecms`, `dp`, `pmp-window`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimalParams {
    /// CVT ratios per step, spread evenly over the design's range. Default 16 (`docs/model.md` §7).
    pub ratios: u32,
    /// Engine torques per ratio, spread evenly over [0, T_max(ω)]; the engine-alone torque is
    /// added to them. Default 32 (`docs/model.md` §7).
    pub torques: u32,
    /// Charge-sustaining tolerance on |SOC(t_f) − SOC(0)|, –. Default 0.001.
    pub soc_tolerance: f64,
    /// Largest number of cycle simulations in one shooting. Default 150.
    pub max_iterations: u32,
    /// Penalty slope above `soc_max`, γ1, kg/s per unit SOC (seed eq 5.21). Default 0.01.
    pub gamma_high_kg_s: f64,
    /// Penalty slope below `soc_min`, γ2, kg/s per unit SOC (seed eq 5.21). Default 0.01.
    pub gamma_low_kg_s: f64,
    /// Hamiltonian band within which candidates count as tied, kg/s; ties go to the candidate
    /// that moves SOC toward its target (the singular, sliding arcs of seed §5.1.2). Default 1e-9.
    pub tie_kg_s: f64,
    /// SOC grid step of `dp`, –. Default 0.00025: at 0.001 DP's linearly interpolated
    /// cost-to-go was up to 0.40 % above its 4× refinement on random sizings (packs whose SOC
    /// moves little a step against the grid: small ISAs, many strings), at 0.00025 within
    /// 0.1 % (`docs/validation.md` §3); four times the work of 0.001.
    pub dp_soc_step: f64,
    /// Prediction-window length of `pmp-window`, s. Default 300 (seed §5.1.4).
    pub window_s: f64,
    /// How often `pmp-window` re-plans, s; equal to `window_s` gives the seed's consecutive
    /// windows, shorter gives a receding horizon. Default 300.
    pub window_step_s: f64,
}

impl Default for OptimalParams {
    fn default() -> Self {
        OptimalParams {
            ratios: 16,
            torques: 32,
            soc_tolerance: 0.001,
            max_iterations: 150,
            gamma_high_kg_s: 0.01,
            gamma_low_kg_s: 0.01,
            tie_kg_s: 1e-9,
            dp_soc_step: 0.00025,
            window_s: 300.0,
            window_step_s: 300.0,
        }
    }
}

/// Most CVT ratios per step of the candidate grid (`--ratios`).
pub const MAX_RATIOS: u32 = 256;
/// Most engine torques per ratio of the candidate grid (`--torques`).
pub const MAX_TORQUES: u32 = 1024;
/// Most candidates per step, ratios·(torques + 2) (engine off, the torque grid and the
/// engine-alone torque at each ratio): 40 bytes each, 328 kB a step, 0.6 GB for the 1800
/// steps of a WLTC.
pub const MAX_CANDIDATES_PER_STEP: u64 = 8192;
/// Finest SOC grid step of `dp` (`--dp-soc-step`): at most 40 001 grid points over a window as
/// wide as [0, 1], with 8 bytes of cost-to-go per point and step (4801 points over the default
/// window [0.5, 0.8] at 0.0000625, the 4× refinement of the default step).
pub const MIN_DP_SOC_STEP: f64 = 2.5e-5;

impl OptimalParams {
    /// Rejects settings no solver can use, and grids beyond the caps above (their work and
    /// memory grow with them), naming the setting and its value.
    pub fn validate(&self) -> Result<()> {
        // Named as the `[control]` key of a sweep file and, where there is one, with the
        // command-line flag after the reason.
        let bad = |k: &str, v: f64, why: &str| {
            let flagged = [
                "ratios",
                "torques",
                "soc_tolerance",
                "dp_soc_step",
                "window_s",
                "window_step_s",
            ];
            let message = if flagged.contains(&k) {
                format!("{why} (flag --{})", k.replace('_', "-"))
            } else {
                why.to_string()
            };
            Err(HevxError::Parameter {
                key: k.to_string(),
                value: crate::check::show(v),
                message,
            })
        };
        if self.ratios < 1 {
            return bad("ratios", self.ratios.into(), "must be at least 1");
        }
        if self.torques < 2 {
            return bad("torques", self.torques.into(), "must be at least 2");
        }
        if self.ratios > MAX_RATIOS {
            return bad(
                "ratios",
                self.ratios.into(),
                &format!("at most {MAX_RATIOS} CVT ratios per step"),
            );
        }
        if self.torques > MAX_TORQUES {
            return bad(
                "torques",
                self.torques.into(),
                &format!("at most {MAX_TORQUES} engine torques per ratio"),
            );
        }
        let per_step = u64::from(self.ratios) * (u64::from(self.torques) + 2);
        if per_step > MAX_CANDIDATES_PER_STEP {
            return bad(
                "torques",
                self.torques.into(),
                &format!(
                    "with ratios = {} the grid has {per_step} candidates per step, more than \
                     {MAX_CANDIDATES_PER_STEP} (ratios·(torques + 2)); use fewer ratios or torques",
                    self.ratios
                ),
            );
        }
        for (k, v) in [
            ("soc_tolerance", self.soc_tolerance),
            ("dp_soc_step", self.dp_soc_step),
            ("window_s", self.window_s),
            ("window_step_s", self.window_step_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(k, v, "must be a positive number");
            }
        }
        for (k, v) in [
            ("gamma_high_kg_s", self.gamma_high_kg_s),
            ("gamma_low_kg_s", self.gamma_low_kg_s),
            ("tie_kg_s", self.tie_kg_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(k, v, "must be a non-negative number");
            }
        }
        if self.dp_soc_step < MIN_DP_SOC_STEP {
            return bad(
                "dp_soc_step",
                self.dp_soc_step,
                &format!(
                    "finer than {MIN_DP_SOC_STEP}, the finest SOC grid step (at most 40 001 grid \
                     points)"
                ),
            );
        }
        if self.window_step_s > self.window_s {
            return bad(
                "window_step_s",
                self.window_step_s,
                "must not exceed window_s",
            );
        }
        if self.max_iterations < 2 {
            return bad(
                "max_iterations",
                self.max_iterations.into(),
                "must be at least 2",
            );
        }
        Ok(())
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
