//! `pmp` and `ecms`: Pontryagin's minimum principle with co-state shooting (seed §5.1.3,
//! eqs 5.21–5.25 and 5.42; `docs/model.md` §7), and its constant-λ, constant-battery form (§5.1.2).
//!
//! At each step the candidate of least Hamiltonian
//! H = ṁ_f + λ·dSOC/dt + γ1·(SOC − S_max)·[SOC > S_max] + γ2·(S_min − SOC)·[SOC < S_min]
//! is applied (the penalty terms do not depend on the control, so they only enter the co-state).
//! The co-state follows λ' = −∂H/∂SOC = −λ·∂(dSOC/dt)/∂SOC − γ1·[SOC > S_max] + γ2·[SOC < S_min],
//! with ∂(dSOC/dt)/∂SOC from the SOC-dependent U_o and R_i at the chosen candidate's power.
//! Shooting finds λ(0) with |SOC(t_f) − SOC(0)| ≤ tolerance: a bracket grown from the
//! energy-equivalent guess, then Illinois false position safeguarded by bisection.
//!
//! `ecms` uses the same candidates with λ held constant and U_o, R_i frozen at SOC(0) in the
//! Hamiltonian (the SOC itself still evolves with the full battery model).
//!
//! `pmp` shoots both co-states and applies the better charge-sustaining result
//! ([`pmp_shoot_both`], which says why: the SOC window is a state constraint, at whose bounds the
//! SOC-dependent co-state of one λ(0) is not the optimal one); the report names the winner.
//!
//! The SOC window [soc_min, soc_max] is kept as a hard state constraint (a control that would
//! carry SOC out of it is not admitted); the seed's penalties γ1, γ2 still enter the co-state
//! should SOC ever lie outside. Without the hard limit the penalised co-state runs away in a
//! forward march (past S_max, λ' = −γ1 makes charging ever more attractive) and the final SOC
//! jumps with λ(0) instead of varying smoothly.
//!
//! Candidates whose H lies within `tie_kg_s` of the least are tied; the tie goes to the one that
//! moves SOC toward its target. That is how a singular arc — the sliding control of seed
//! §5.1.2, where two controls have the same H — is followed: the solver chatters between them
//! and holds SOC, instead of the bang-bang jump across the tolerance a strict argmin would give.

use std::sync::Arc;

use super::candidates::{cycle_candidates, unmet_time, CycleCandidates, StepCandidates};
use super::dp::Dp;
use super::shooting::Shooter;
use super::{Choice, Controller, ControllerKind, ControllerReport, OptimalParams};
use crate::cycle::Cycle;
use crate::model::battery::{
    battery_current, battery_current_dsoc, battery_ocv, battery_resistance, Battery,
};
use crate::model::vehicle::{Demand, Vehicle};

/// How the Hamiltonian sees the battery.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatteryModel {
    /// U_o(SOC), R_i(SOC), λ varying (`pmp`).
    Variable,
    /// U_o, R_i frozen at SOC(0), λ constant (`ecms`).
    Constant,
}

impl BatteryModel {
    /// The controller that uses this co-state model alone.
    pub const fn kind(self) -> ControllerKind {
        match self {
            BatteryModel::Variable => ControllerKind::Pmp,
            BatteryModel::Constant => ControllerKind::Ecms,
        }
    }
}

/// The battery as the Hamiltonian sees it at one SOC.
#[derive(Debug, Clone, Copy)]
struct HamiltonianBattery {
    ocv: f64,
    resistance: f64,
    capacity_c: f64,
}

impl HamiltonianBattery {
    fn at(b: &Battery, soc: f64) -> Self {
        HamiltonianBattery {
            ocv: battery_ocv(b, soc),
            resistance: battery_resistance(b, soc),
            capacity_c: b.capacity_c,
        }
    }

    /// dSOC/dt for terminal power `p`, 1/s (NaN beyond the voltage limit).
    fn soc_rate(&self, p: f64) -> f64 {
        let disc = self.ocv * self.ocv - 4.0 * self.resistance * p;
        if disc < 0.0 {
            return f64::NAN;
        }
        -(2.0 * p / (self.ocv + disc.sqrt())) / self.capacity_c
    }
}

/// H = ṁ_f + λ·dSOC/dt + SOC-window penalty, kg/s.
pub fn pmp_hamiltonian(fuel_rate: f64, lambda: f64, soc_rate: f64, penalty: f64) -> f64 {
    fuel_rate + lambda * soc_rate + penalty
}

/// The SOC-window penalty of seed eq 5.21, kg/s.
pub fn pmp_soc_penalty(b: &Battery, opt: &OptimalParams, soc: f64) -> f64 {
    if soc > b.soc_max {
        opt.gamma_high_kg_s * (soc - b.soc_max)
    } else if soc < b.soc_min {
        opt.gamma_low_kg_s * (b.soc_min - soc)
    } else {
        0.0
    }
}

/// λ' = −∂H/∂SOC = −λ·∂(dSOC/dt)/∂SOC (`dsdot`), less the slope γ1 of the penalty above
/// `soc_max` or plus γ2 below `soc_min` (seed eq 5.21), kg/s, in the caller's float: the f64
/// controllers and the march kernel's f32 twin (`src/kernels/pmp_sweep_twin.rs`) share it.
pub fn costate_rate_at<F: num_traits::Float>(
    lambda: F,
    dsdot: F,
    soc: F,
    (soc_min, soc_max): (F, F),
    (gamma_high, gamma_low): (F, F),
) -> F {
    let rate = -lambda * dsdot;
    if soc > soc_max {
        rate - gamma_high
    } else if soc < soc_min {
        rate + gamma_low
    } else {
        rate
    }
}

/// λ' = −∂H/∂SOC for the candidate of terminal power `p_batt`, kg/s ([`costate_rate_at`]).
pub fn pmp_costate_rate(
    b: &Battery,
    opt: &OptimalParams,
    soc: f64,
    lambda: f64,
    p_batt: f64,
) -> f64 {
    // ∂(dSOC/dt)/∂SOC = −(∂I/∂SOC)/Q.
    let dsdot = -battery_current_dsoc(b, soc, p_batt) / b.capacity_c;
    let rate = costate_rate_at(
        lambda,
        dsdot,
        soc,
        (b.soc_min, b.soc_max),
        (opt.gamma_high_kg_s, opt.gamma_low_kg_s),
    );
    if rate.is_finite() {
        rate
    } else {
        0.0
    }
}

/// How ties are broken: candidates within `band_kg_s` of the least Hamiltonian are tied, and
/// the tie goes to the one that moves SOC toward `soc`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tie {
    pub soc: f64,
    pub band_kg_s: f64,
}

/// The choice of one step.
#[derive(Debug, Clone, Copy)]
pub struct PmpChoice {
    /// Index into the step's candidates.
    pub index: usize,
    /// Hamiltonian of the chosen candidate, kg/s.
    pub hamiltonian: f64,
}

/// The candidate of least Hamiltonian at (`soc`, `lambda`); ties (see [`Tie`]) go to the
/// candidate that moves SOC toward `tie.soc` (normally the target; shooting moves it, and may
/// widen the band, to apportion a singular arc). `soc_target` freezes the battery of the `ecms` Hamiltonian.
/// `scratch` is reused between calls.
/// None when no candidate is within the battery's voltage limit.
#[allow(clippy::too_many_arguments)]
pub fn pmp_choose(
    v: &Vehicle,
    opt: &OptimalParams,
    model: BatteryModel,
    step: &StepCandidates,
    soc: f64,
    lambda: f64,
    soc_target: f64,
    tie: Tie,
    scratch: &mut Vec<(f64, f64)>,
) -> Option<PmpChoice> {
    let hb = match model {
        BatteryModel::Variable => HamiltonianBattery::at(&v.battery, soc),
        BatteryModel::Constant => HamiltonianBattery::at(&v.battery, soc_target),
    };
    let actual = HamiltonianBattery::at(&v.battery, soc);
    let b = &v.battery;
    // H of every candidate into `scratch` (∞ where not admitted); returns the least. With
    // `window` the SOC window is a hard state constraint: a control that would carry SOC out of
    // [soc_min, soc_max] (further out, once outside) is not admitted.
    let fill = |scratch: &mut Vec<(f64, f64)>, window: bool| {
        scratch.clear();
        let mut h_min = f64::INFINITY;
        for c in &step.candidates {
            let sdot = hb.soc_rate(c.power_battery);
            let sdot_actual = match model {
                BatteryModel::Variable => sdot,
                BatteryModel::Constant => actual.soc_rate(c.power_battery),
            };
            let next = soc + sdot_actual * step.dt_s;
            let leaves = window
                && ((next < b.soc_min && sdot_actual < 0.0)
                    || (next > b.soc_max && sdot_actual > 0.0));
            let h = if sdot.is_finite() && sdot_actual.is_finite() && !leaves {
                pmp_hamiltonian(c.fuel_rate, lambda, sdot, 0.0)
            } else {
                f64::INFINITY
            };
            h_min = h_min.min(h);
            scratch.push((h, sdot));
        }
        h_min
    };
    let mut h_min = fill(scratch, true);
    if !h_min.is_finite() {
        // Nothing keeps SOC in the window (a design too weak for the cycle): admit every
        // candidate within the voltage limit rather than none.
        h_min = fill(scratch, false);
        if !h_min.is_finite() {
            return None;
        }
    }
    let band = h_min + tie.band_kg_s;
    let toward_up = soc < tie.soc;
    let mut best: Option<(usize, f64, f64)> = None;
    for (i, &(h, sdot)) in scratch.iter().enumerate() {
        if h > band {
            continue;
        }
        let better = match best {
            None => true,
            Some((_, _, s_best)) => {
                if toward_up {
                    sdot > s_best
                } else {
                    sdot < s_best
                }
            }
        };
        if better {
            best = Some((i, h, sdot));
        }
    }
    best.map(|(index, h, _)| PmpChoice {
        index,
        hamiltonian: h + pmp_soc_penalty(&v.battery, opt, soc),
    })
}

/// The result of marching one co-state probe over a range of steps.
#[derive(Debug, Clone, Copy)]
pub struct March {
    pub soc_final: f64,
    pub fuel_kg: f64,
    /// Candidate evaluations spent.
    pub evaluations: u64,
    /// First step with no usable candidate, if any.
    pub stuck_at: Option<usize>,
}

/// Marches steps `range` from `soc0` with λ(start) = `lambda0`, exactly as the simulation will.
#[allow(clippy::too_many_arguments)]
pub fn pmp_march(
    v: &Vehicle,
    opt: &OptimalParams,
    model: BatteryModel,
    table: &CycleCandidates,
    range: std::ops::Range<usize>,
    soc0: f64,
    lambda0: f64,
    soc_target: f64,
    tie: Tie,
) -> March {
    let mut soc = soc0;
    let mut lambda = lambda0;
    let mut fuel = 0.0;
    let mut evals = 0u64;
    let mut scratch = Vec::with_capacity(1024);
    for k in range {
        let st = &table.steps[k];
        evals += st.candidates.len() as u64;
        let Some(ch) = pmp_choose(
            v,
            opt,
            model,
            st,
            soc,
            lambda,
            soc_target,
            tie,
            &mut scratch,
        ) else {
            return March {
                soc_final: soc,
                fuel_kg: fuel,
                evaluations: evals,
                stuck_at: Some(k),
            };
        };
        let c = &st.candidates[ch.index];
        fuel += c.fuel_rate * st.dt_s;
        if model == BatteryModel::Variable {
            lambda += st.dt_s * pmp_costate_rate(&v.battery, opt, soc, lambda, c.power_battery);
        }
        let i = battery_current(&v.battery, soc, c.power_battery);
        soc += st.dt_s * (-i / v.battery.capacity_c);
    }
    March {
        soc_final: soc,
        fuel_kg: fuel,
        evaluations: evals,
        stuck_at: None,
    }
}

/// What shooting found.
#[derive(Debug, Clone)]
pub struct Shot {
    pub lambda0: f64,
    /// How ties are broken (see [`pmp_choose`]).
    pub tie: Tie,
    pub iterations: u32,
    pub converged: bool,
    pub soc_final: f64,
    pub fuel_kg: f64,
    pub evaluations: u64,
    pub reason: Option<String>,
}

/// Overall efficiency (battery energy to fuel energy) of the energy-equivalent guess of λ(0):
/// 0.33 puts the guess near the median of the charge-sustaining λ(0) of the designs of
/// `random_designs` on UDDS (`cargo run --release --example shoot_trace`).
pub const GUESS_EFFICIENCY: f64 = 0.33;

/// Energy-equivalent first guess of λ(0), kg: the fuel that would store one unit of SOC at
/// [`GUESS_EFFICIENCY`] overall, negative.
pub fn pmp_lambda_guess(v: &Vehicle, soc: f64) -> f64 {
    -battery_ocv(&v.battery, soc) * v.battery.capacity_c
        / (GUESS_EFFICIENCY * v.engine.lhv_j_per_kg)
}

/// Finds λ(0) such that SOC at the end of `range` is within the tolerance of `soc_target`
/// (the [`super::shooting::Shooter`] driven one probe at a time).
#[allow(clippy::too_many_arguments)]
pub fn pmp_shoot(
    v: &Vehicle,
    opt: &OptimalParams,
    model: BatteryModel,
    table: &CycleCandidates,
    range: std::ops::Range<usize>,
    soc0: f64,
    soc_target: f64,
) -> Shot {
    let mut sh = Shooter::with_params(pmp_lambda_guess(v, soc0), soc_target, opt);
    while let Some(p) = sh.next_probe() {
        let m = pmp_march(
            v,
            opt,
            model,
            table,
            range.clone(),
            soc0,
            p.lambda0,
            soc_target,
            p.tie,
        );
        sh.feed(m);
    }
    sh.shot().expect("shooting ends with a result").clone()
}

/// The `pmp` / `ecms` controller: shoots λ(0) in `reset`, then applies the minimum of H with the
/// co-state marching along.
pub struct Pmp {
    pub opt: OptimalParams,
    pub model: BatteryModel,
    /// The co-state model the applied result marches with: `model` for `ecms`; for `pmp`,
    /// whichever of the two shootings won ([`pmp_shoot_both`]).
    applied: BatteryModel,
    table: Option<Arc<CycleCandidates>>,
    lambda: f64,
    soc_target: f64,
    tie: Tie,
    /// DP, where it settled the design ([`dp_should_settle`]): then it decides every step.
    dp: Option<Dp>,
    report: ControllerReport,
    scratch: Vec<(f64, f64)>,
}

impl Pmp {
    pub fn new(opt: OptimalParams, model: BatteryModel) -> Pmp {
        Pmp {
            opt,
            model,
            applied: model,
            table: None,
            lambda: 0.0,
            soc_target: 0.0,
            tie: Tie {
                soc: 0.0,
                band_kg_s: 0.0,
            },
            dp: None,
            report: ControllerReport::default(),
            scratch: Vec::new(),
        }
    }
}

/// Combines the shooting verdict with the cycle-following verdict into a report.
pub fn shot_report(
    shot: &Shot,
    table: &CycleCandidates,
    range: std::ops::Range<usize>,
    cycle: &Cycle,
) -> ControllerReport {
    let (unmet_s, first) = unmet_time(table, range);
    let mut reason = shot.reason.clone();
    if let Some(k) = first {
        let follow = super::verdict::cannot_follow_reason(unmet_s, Some(cycle.time_s[k + 1]));
        reason = Some(super::verdict::reason_before(follow, reason));
    }
    ControllerReport {
        lambda0: Some(shot.lambda0),
        shooting_iterations: Some(shot.iterations),
        converged: Some(shot.converged),
        infeasible_reason: reason,
        dp_soc_grid: None,
        candidate_evaluations: shot.evaluations,
        windows: None,
        costate_model: None,
    }
}

/// Is shot `a` a better `pmp` result than shot `b`, both aimed at `soc_target`? A
/// charge-sustaining (converged) shot beats one that is not; of two converged shots, the one
/// of less fuel (both end within the tolerance of the target, which is what charge-sustaining
/// means, so the fuel is what a design is judged by); of two that are not, the one ending
/// nearer the target. Ties keep `b`.
pub fn better_shot(a: &Shot, b: &Shot, soc_target: f64) -> bool {
    if a.converged != b.converged {
        return a.converged;
    }
    if a.converged {
        a.fuel_kg < b.fuel_kg
    } else {
        (a.soc_final - soc_target).abs() < (b.soc_final - soc_target).abs()
    }
}

/// The `pmp` result over a range of steps: the SOC-dependent co-state (λ' = −∂H/∂SOC) and the
/// constant co-state of `ecms` both shot, the better by [`better_shot`] kept. The state
/// constraint is why
/// both: where SOC runs into its window, the optimal co-state is no longer the unconstrained
/// λ' (it jumps at the bound, or the arc is constrained), and the SOC-dependent march, started
/// from one λ(0), then reaches SOC(t_f) = SOC(0) along a path that throws regeneration away
/// at the ceiling; the constant co-state, which approximates the co-state's jumps at the bounds
/// as none at all, keeps SOC off the bound there. Where SOC stays inside the window the
/// SOC-dependent co-state is the exact condition and wins by the little U_o(SOC), R_i(SOC)
/// is worth. Returns the model that won and its shot; the shots' iterations and evaluations
/// are summed (both were spent).
#[allow(clippy::too_many_arguments)]
pub fn pmp_shoot_both(
    v: &Vehicle,
    opt: &OptimalParams,
    table: &CycleCandidates,
    range: std::ops::Range<usize>,
    soc0: f64,
    soc_target: f64,
) -> (BatteryModel, Shot) {
    let var = pmp_shoot(
        v,
        opt,
        BatteryModel::Variable,
        table,
        range.clone(),
        soc0,
        soc_target,
    );
    let con = pmp_shoot(
        v,
        opt,
        BatteryModel::Constant,
        table,
        range,
        soc0,
        soc_target,
    );
    pick_shot(var, con, soc_target)
}

/// Of the SOC-dependent shot `var` and the constant-co-state shot `con`, the better (see
/// [`pmp_shoot_both`]), with both shootings' work summed into it.
pub fn pick_shot(var: Shot, con: Shot, soc_target: f64) -> (BatteryModel, Shot) {
    let (iterations, evaluations) = (
        var.iterations + con.iterations,
        var.evaluations + con.evaluations,
    );
    let (model, mut shot) = if better_shot(&con, &var, soc_target) {
        (BatteryModel::Constant, con)
    } else {
        (BatteryModel::Variable, var)
    };
    shot.iterations = iterations;
    shot.evaluations = evaluations;
    (model, shot)
}

/// How much less fuel, relative, the shooting that missed the SOC band must burn once
/// SOC-corrected than the charge-sustaining one for [`dp_should_settle`] to call DP in.
pub const DP_SETTLE_GAP: f64 = 0.0025;

/// How near the band, in tolerances of |SOC(t_f) − SOC(0)|, the nearer of two shootings that
/// both missed it must end for [`dp_should_settle`] to call DP in: a miss that near is a jump
/// of SOC(t_f) across the band (the shooting says so), not a design that cannot be made
/// charge-sustaining, whose shootings end far off.
pub const DP_SETTLE_MISS_TOLERANCES: f64 = 5.0;

/// Whether the two shootings of a design point at a charge-sustaining result better than either
/// found, so that DP should settle it (the caller also asks that the design follows the cycle):
///
/// - one converged, the other not, and the one that missed the band burns, SOC-corrected
///   (`super::verdict::soc_corrected_fuel_kg`), more than [`DP_SETTLE_GAP`] less fuel; or
/// - neither converged, and the nearer ended within [`DP_SETTLE_MISS_TOLERANCES`] tolerances.
///
/// Both come of a pack so small that one step's engine-on/off choice moves SOC by more than the
/// band is wide (a 1-string pack with a 50 kW ISA: 0.004 a step against a band of ±0.001): the
/// constant co-state, which keeps SOC off the ceiling, can then meet the band only by
/// combinations of such steps that no single λ (nor a tie rule, nor a jump in time) selects,
/// and the SOC-dependent one meets it, if at all, along a path that throws regeneration away at
/// the ceiling. Combinations are what DP searches.
pub fn dp_should_settle(var: &Shot, con: &Shot, v: &Vehicle, soc_target: f64, tol: f64) -> bool {
    let (hit, miss) = match (var.converged, con.converged) {
        (true, false) => (var, con),
        (false, true) => (con, var),
        (false, false) => {
            let off = |s: &Shot| (s.soc_final - soc_target).abs();
            return off(var).min(off(con)) <= DP_SETTLE_MISS_TOLERANCES * tol;
        }
        (true, true) => return false,
    };
    let b = &v.battery;
    let stored =
        crate::model::battery::battery_stored_energy_change_j(b, soc_target, miss.soc_final);
    let corrected =
        super::verdict::soc_corrected_fuel_kg(miss.fuel_kg, stored, v.engine.lhv_j_per_kg);
    corrected < hit.fuel_kg * (1.0 - DP_SETTLE_GAP)
}

/// The `costate_model` of a `pmp` result that DP settled ([`dp_should_settle`]).
pub const DP_SETTLED: &str = ControllerKind::Dp.name();

/// The name a co-state model is reported by: that of the controller that uses it alone.
pub fn costate_model_name(m: BatteryModel) -> &'static str {
    m.kind().name()
}

/// One step of a PMP controller: the least-H candidate at (`soc`, `*lambda`) applied, and the
/// co-state advanced (Variable model). Shared by `pmp`, `ecms` and `pmp-window`.
#[allow(clippy::too_many_arguments)]
pub fn pmp_step_choice(
    v: &Vehicle,
    opt: &OptimalParams,
    model: BatteryModel,
    st: &StepCandidates,
    soc: f64,
    lambda: &mut f64,
    soc_target: f64,
    tie: Tie,
    scratch: &mut Vec<(f64, f64)>,
) -> Choice {
    let l = *lambda;
    match pmp_choose(v, opt, model, st, soc, l, soc_target, tie, scratch) {
        Some(ch) => {
            let c = st.candidates[ch.index];
            if model == BatteryModel::Variable {
                *lambda += st.dt_s * pmp_costate_rate(&v.battery, opt, soc, l, c.power_battery);
            }
            Choice {
                decision: c.decision,
                mode: if c.decision.engine_on {
                    "engine-on"
                } else {
                    "engine-off"
                },
                costate: l,
                hamiltonian: ch.hamiltonian,
            }
        }
        None => {
            // No candidate within the voltage limit: fall back to the least battery draw.
            let decision = st
                .candidates
                .iter()
                .min_by(|a, b| a.power_battery.total_cmp(&b.power_battery))
                .map_or(super::candidates::key_off_decision(v), |c| c.decision);
            Choice {
                decision,
                mode: "no-admissible",
                costate: l,
                hamiltonian: f64::NAN,
            }
        }
    }
}

impl Controller for Pmp {
    fn kind(&self) -> ControllerKind {
        self.model.kind()
    }

    fn reset(&mut self, v: &Vehicle, cycle: &Cycle) {
        let table = Arc::new(cycle_candidates(
            v,
            cycle,
            self.opt.ratios,
            self.opt.torques,
        ));
        let n = table.steps.len();
        self.soc_target = v.battery.soc_initial;
        let range = 0..n;
        let (applied, shot, settle) = match self.model {
            BatteryModel::Variable => {
                let shoot = |m| {
                    pmp_shoot(
                        v,
                        &self.opt,
                        m,
                        &table,
                        range.clone(),
                        self.soc_target,
                        self.soc_target,
                    )
                };
                let (var, con) = (shoot(BatteryModel::Variable), shoot(BatteryModel::Constant));
                let follows = unmet_time(&table, range.clone()).1.is_none();
                let settle = follows
                    && dp_should_settle(&var, &con, v, self.soc_target, self.opt.soc_tolerance);
                let (m, shot) = pick_shot(var, con, self.soc_target);
                (m, shot, settle)
            }
            BatteryModel::Constant => (
                BatteryModel::Constant,
                pmp_shoot(
                    v,
                    &self.opt,
                    BatteryModel::Constant,
                    &table,
                    range.clone(),
                    self.soc_target,
                    self.soc_target,
                ),
                false,
            ),
        };
        self.dp = None;
        if settle {
            let mut dp = Dp::new(self.opt.clone());
            dp.reset_with(v, cycle, table.clone());
            let (fuel, soc_final) = dp.forward(v);
            let sustains = (soc_final - self.soc_target).abs() <= self.opt.soc_tolerance;
            if sustains && (fuel < shot.fuel_kg || !shot.converged) {
                let mut report = shot_report(&shot, &table, range, cycle);
                report.costate_model = Some(DP_SETTLED);
                report.converged = Some(true);
                report.infeasible_reason = None;
                report.candidate_evaluations += dp.report().candidate_evaluations;
                report.dp_soc_grid = dp.report().dp_soc_grid;
                self.report = report;
                self.dp = Some(dp);
                self.table = Some(table);
                return;
            }
        }
        self.applied = applied;
        self.report = shot_report(&shot, &table, 0..n, cycle);
        self.report.costate_model = Some(costate_model_name(applied));
        self.lambda = shot.lambda0;
        self.tie = shot.tie;
        self.table = Some(table);
    }

    fn decide(&mut self, v: &Vehicle, step: usize, _d: &Demand, soc: f64) -> Choice {
        if let Some(dp) = self.dp.as_mut() {
            return dp.decide(v, step, _d, soc);
        }
        let table = self.table.as_ref().expect("reset before decide").clone();
        let st = &table.steps[step];
        self.report.candidate_evaluations += st.candidates.len() as u64;
        pmp_step_choice(
            v,
            &self.opt,
            self.applied,
            st,
            soc,
            &mut self.lambda,
            self.soc_target,
            self.tie,
            &mut self.scratch,
        )
    }

    fn report(&self) -> ControllerReport {
        self.report.clone()
    }
}
