//! ECMS at the dynamic model's control rate: the equivalent consumption minimisation strategy
//! of `ecms` (seed §5.1.2; `docs/model.md` §7) applied to the demand the supervisor sees each
//! control period rather than to a cycle's 1 s steps. The co-state λ is constant: by default the
//! one the quasi-static `ecms` shooting finds on the cycle the controller is reset with (the
//! dissertation's sequence: the fuel-optimal strategy first), or one given (the dynamic model
//! adapts it until the run ends charge-sustaining, [`crate::dynamic::ecms`]).
//!
//! Each period the step's candidates are those of the quasi-static controllers
//! ([`step_candidates`]) at the live speed, acceleration and grade, and the one of least
//! Hamiltonian is applied ([`pmp_step_choice`], U_o and R_i frozen at the target SOC, ties toward
//! the target) — the same choice the quasi-static `ecms` makes on a cycle step.

use super::candidates::{cycle_candidates, step_candidates, StepCandidates};
use super::pmp::{pmp_shoot, pmp_step_choice, BatteryModel, Tie};
use super::{Choice, Controller, ControllerKind, ControllerReport, OptimalParams};
use crate::cycle::{Cycle, Step};
use crate::model::vehicle::{Demand, Vehicle};

/// The causal ECMS controller (module docs).
pub struct CausalEcms {
    pub opt: OptimalParams,
    /// The co-state to apply; `None`: shoot it on the cycle of [`Controller::reset`].
    preset: Option<f64>,
    lambda: f64,
    soc_target: f64,
    tie: Tie,
    report: ControllerReport,
    step: StepCandidates,
    scratch: Vec<(f64, f64)>,
}

impl CausalEcms {
    /// A controller that shoots its co-state on the cycle it is reset with.
    pub fn new(opt: OptimalParams) -> CausalEcms {
        CausalEcms {
            opt,
            preset: None,
            lambda: f64::NAN,
            soc_target: 0.0,
            tie: Tie {
                soc: 0.0,
                band_kg_s: 0.0,
            },
            report: ControllerReport::default(),
            step: StepCandidates::default(),
            scratch: Vec::new(),
        }
    }

    /// A controller that applies the co-state `lambda`, kg.
    pub fn with_lambda(opt: OptimalParams, lambda: f64) -> CausalEcms {
        CausalEcms {
            preset: Some(lambda),
            ..CausalEcms::new(opt)
        }
    }

    /// The co-state applied, kg (after [`Controller::reset`]).
    pub fn lambda(&self) -> f64 {
        self.lambda
    }
}

/// The quasi-static `ecms` shooting of `cycle`: its λ and whether it met the tolerance.
pub fn ecms_costate(v: &Vehicle, opt: &OptimalParams, cycle: &Cycle) -> (f64, bool) {
    let table = cycle_candidates(v, cycle, opt.ratios, opt.torques);
    let soc0 = v.battery.soc_initial;
    let shot = pmp_shoot(
        v,
        opt,
        BatteryModel::Constant,
        &table,
        0..table.steps.len(),
        soc0,
        soc0,
    );
    (shot.lambda0, shot.converged)
}

impl Controller for CausalEcms {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Ecms
    }

    fn reset(&mut self, v: &Vehicle, cycle: &Cycle) {
        self.soc_target = v.battery.soc_initial;
        self.tie = Tie {
            soc: self.soc_target,
            band_kg_s: self.opt.tie_kg_s,
        };
        let (lambda, converged) = match self.preset {
            Some(l) => (l, true),
            None => ecms_costate(v, &self.opt, cycle),
        };
        self.lambda = lambda;
        self.report = ControllerReport {
            lambda0: Some(lambda),
            converged: Some(converged),
            costate_model: Some("ecms"),
            ..ControllerReport::default()
        };
    }

    fn decide(&mut self, v: &Vehicle, _step: usize, d: &Demand, soc: f64) -> Choice {
        let s = Step {
            dt_s: d.dt_s,
            v_mean_mps: d.speed_mps,
            accel_mps2: d.accel_mps2,
            grade: d.grade,
            key_off: false,
        };
        step_candidates(v, &s, self.opt.ratios, self.opt.torques, &mut self.step);
        self.report.candidate_evaluations += self.step.candidates.len() as u64;
        // Constant co-state: `pmp_step_choice` leaves λ as it is.
        let mut lambda = self.lambda;
        pmp_step_choice(
            v,
            &self.opt,
            BatteryModel::Constant,
            &self.step,
            soc,
            &mut lambda,
            self.soc_target,
            self.tie,
            &mut self.scratch,
        )
    }

    fn report(&self) -> ControllerReport {
        self.report.clone()
    }
}
