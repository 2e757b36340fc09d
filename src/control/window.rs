//! `pmp-window`: PMP over prediction windows (seed §5.1.4). Each window of `window_s` seconds
//! (shorter at the end of the trip, seed eq 5.44) is shot from the SOC reached so far to return
//! SOC to SOC(0) at its end; the first `window_step_s` seconds of it are applied before the next
//! window is planned (`window_step_s` = `window_s`: the seed's consecutive windows; shorter: a
//! receding horizon).

use std::sync::Arc;

use super::candidates::{cycle_candidates, CycleCandidates};
use super::pmp::{pmp_march, pmp_shoot, pmp_step_choice, shot_report, BatteryModel, Tie};
use super::{Choice, Controller, ControllerReport, OptimalParams};
use crate::cycle::Cycle;
use crate::model::vehicle::{Demand, Vehicle};

pub struct PmpWindow {
    pub opt: OptimalParams,
    table: Option<Arc<CycleCandidates>>,
    /// (first step of the applied part, λ at that step, tie SOC) for each window.
    plan: Vec<(usize, f64, Tie)>,
    tie: Tie,
    lambda: f64,
    soc_target: f64,
    report: ControllerReport,
    scratch: Vec<(f64, f64)>,
}

impl PmpWindow {
    pub fn new(opt: OptimalParams) -> PmpWindow {
        PmpWindow {
            opt,
            table: None,
            plan: Vec::new(),
            tie: Tie {
                soc: 0.0,
                band_kg_s: 0.0,
            },
            lambda: 0.0,
            soc_target: 0.0,
            report: ControllerReport::default(),
            scratch: Vec::new(),
        }
    }
}

/// Index of the first step that ends after time `t` (steps end at `cycle.time_s[k + 1]`).
fn step_at(cycle: &Cycle, t: f64) -> usize {
    cycle.time_s[1..].partition_point(|&x| x <= t + 1e-9)
}

impl Controller for PmpWindow {
    fn kind(&self) -> super::ControllerKind {
        super::ControllerKind::PmpWindow
    }

    fn reset(&mut self, v: &Vehicle, cycle: &Cycle) {
        let table = Arc::new(cycle_candidates(
            v,
            cycle,
            self.opt.ratios,
            self.opt.torques,
        ));
        let n = table.steps.len();
        let target = v.battery.soc_initial;
        self.soc_target = target;
        self.plan.clear();
        let t0 = cycle.time_s[0];
        let mut start = 0usize;
        let mut soc = target;
        let mut report = ControllerReport {
            converged: Some(true),
            shooting_iterations: Some(0),
            ..ControllerReport::default()
        };
        let mut windows = 0u32;
        while start < n {
            let t_start = cycle.time_s[start];
            let end = step_at(cycle, t_start + self.opt.window_s)
                .max(start + 1)
                .min(n);
            let apply_end = step_at(cycle, t_start + self.opt.window_step_s)
                .max(start + 1)
                .min(end);
            let shot = pmp_shoot(
                v,
                &self.opt,
                BatteryModel::Variable,
                &table,
                start..end,
                soc,
                target,
            );
            let r = shot_report(&shot, &table, start..end, cycle);
            windows += 1;
            if report.lambda0.is_none() {
                report.lambda0 = Some(shot.lambda0);
            }
            *report.shooting_iterations.as_mut().unwrap() += shot.iterations;
            report.candidate_evaluations += shot.evaluations;
            if !shot.converged {
                report.converged = Some(false);
            }
            if let Some(reason) = r.infeasible_reason {
                let msg = format!("window at t = {:.0} s: {reason}", t_start - t0);
                report.infeasible_reason = Some(match report.infeasible_reason.take() {
                    Some(prev) => format!("{prev}; {msg}"),
                    None => msg,
                });
            }
            self.plan.push((start, shot.lambda0, shot.tie));
            let m = pmp_march(
                v,
                &self.opt,
                BatteryModel::Variable,
                &table,
                start..apply_end,
                soc,
                shot.lambda0,
                target,
                shot.tie,
            );
            soc = m.soc_final;
            start = apply_end;
        }
        report.windows = Some(windows);
        self.report = report;
        self.table = Some(table);
    }

    fn decide(&mut self, v: &Vehicle, step: usize, _d: &Demand, soc: f64) -> Choice {
        if let Ok(i) = self.plan.binary_search_by_key(&step, |p| p.0) {
            self.lambda = self.plan[i].1;
            self.tie = self.plan[i].2;
        }
        let table = self.table.as_ref().expect("reset before decide").clone();
        let st = &table.steps[step];
        self.report.candidate_evaluations += st.candidates.len() as u64;
        pmp_step_choice(
            v,
            &self.opt,
            BatteryModel::Variable,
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
