//! `dp`: dynamic programming over a SOC grid (Bellman's principle) with the candidates of
//! [`super::candidates`] — the global optimum of the same discretised problem `pmp` solves, used
//! as the yardstick the other controllers are measured against (`docs/model.md` §7).
//!
//! Backward: J_N(s) = 0 within the charge-sustaining tolerance of SOC(0) and a steep penalty
//! (1 kg per 0.001 of SOC beyond it) outside; J_k(s_i) = min_u [ṁ_f(u)·dt + J_{k+1}(s_i + ṡ(s_i, u)·dt)]
//! on the grid s_i ∈ [soc_min, soc_max] with linear interpolation between grid points; states
//! outside the window are not admitted. Forward: from the exact SOC(0), the same minimisation
//! with interpolated J, so the applied trajectory is continuous in SOC.

use std::sync::Arc;

use rayon::prelude::*;

use super::candidates::{cycle_candidates, unmet_time, CycleCandidates, StepCandidates};
use super::{Choice, Controller, ControllerReport, OptimalParams};
use crate::cycle::Cycle;
use crate::model::battery::battery_current;
use crate::model::vehicle::{Demand, Vehicle};

/// The SOC grid of a DP.
#[derive(Debug, Clone, Copy)]
pub struct SocGrid {
    pub lo: f64,
    pub step: f64,
    pub points: usize,
}

impl SocGrid {
    pub fn new(lo: f64, hi: f64, step: f64) -> SocGrid {
        let points = (((hi - lo) / step) + 1e-9).floor() as usize + 1;
        SocGrid {
            lo,
            step,
            points: points.max(2),
        }
    }

    pub fn hi(&self) -> f64 {
        self.lo + self.step * (self.points - 1) as f64
    }

    pub fn soc(&self, i: usize) -> f64 {
        self.lo + self.step * i as f64
    }

    /// "lo:step:hi (n points)".
    pub fn describe(&self) -> String {
        format!(
            "{:.3}:{}:{:.3} ({} points)",
            self.lo,
            self.step,
            self.hi(),
            self.points
        )
    }

    /// J at `s` by linear interpolation; +∞ outside the grid.
    pub fn interp(&self, j: &[f64], s: f64) -> f64 {
        let x = (s - self.lo) / self.step;
        if !(x >= -1e-9 && x <= (self.points - 1) as f64 + 1e-9) {
            return f64::INFINITY;
        }
        let x = x.clamp(0.0, (self.points - 1) as f64);
        let i = (x.floor() as usize).min(self.points - 2);
        let w = x - i as f64;
        let (a, b) = (j[i], j[i + 1]);
        if w == 0.0 {
            a
        } else if w == 1.0 {
            b
        } else {
            a + w * (b - a)
        }
    }
}

/// Penalty per unit of SOC beyond the terminal tolerance, kg.
const TERMINAL_PENALTY_KG_PER_SOC: f64 = 1000.0;

/// The cost-to-go table of one cycle.
pub struct CostToGo {
    pub grid: SocGrid,
    /// J[k][i] for k = 0..=N (N = steps), kg.
    pub j: Vec<Vec<f64>>,
    pub evaluations: u64,
}

/// The best candidate at SOC `s` with cost-to-go `next`: (index, stage + future cost).
pub fn dp_choose(
    v: &Vehicle,
    st: &StepCandidates,
    grid: &SocGrid,
    next: &[f64],
    s: f64,
) -> Option<(usize, f64)> {
    let b = &v.battery;
    let mut best: Option<(usize, f64)> = None;
    for (idx, c) in st.candidates.iter().enumerate() {
        let i = battery_current(b, s, c.power_battery);
        if !i.is_finite() {
            continue;
        }
        let s1 = s - i * st.dt_s / b.capacity_c;
        let cost = c.fuel_rate * st.dt_s + grid.interp(next, s1);
        if cost.is_finite() && best.is_none_or(|(_, bc)| cost < bc) {
            best = Some((idx, cost));
        }
    }
    best
}

/// Backward pass over the whole cycle.
pub fn dp_backward(
    v: &Vehicle,
    table: &CycleCandidates,
    grid: SocGrid,
    soc_target: f64,
    tol: f64,
) -> CostToGo {
    let n = table.steps.len();
    let mut j = vec![Vec::new(); n + 1];
    j[n] = (0..grid.points)
        .map(|i| {
            let excess = ((grid.soc(i) - soc_target).abs() - tol).max(0.0);
            TERMINAL_PENALTY_KG_PER_SOC * excess
        })
        .collect();
    let mut evaluations = 0u64;
    for k in (0..n).rev() {
        let st = &table.steps[k];
        let next = &j[k + 1];
        let row: Vec<f64> = (0..grid.points)
            .into_par_iter()
            .map(|i| dp_choose(v, st, &grid, next, grid.soc(i)).map_or(f64::INFINITY, |(_, c)| c))
            .collect();
        evaluations += (st.candidates.len() * grid.points) as u64;
        j[k] = row;
    }
    CostToGo {
        grid,
        j,
        evaluations,
    }
}

/// The `dp` controller: the backward pass in `reset`, the forward pass step by step.
pub struct Dp {
    pub opt: OptimalParams,
    table: Option<Arc<CycleCandidates>>,
    ctg: Option<Arc<CostToGo>>,
    report: ControllerReport,
}

impl Dp {
    pub fn new(opt: OptimalParams) -> Dp {
        Dp {
            opt,
            table: None,
            ctg: None,
            report: ControllerReport::default(),
        }
    }

    /// The backward pass over a candidate table already built for `cycle` (the one `pmp`
    /// shot on, when it asks DP to settle a design).
    pub fn reset_with(&mut self, v: &Vehicle, cycle: &Cycle, table: Arc<CycleCandidates>) {
        let b = &v.battery;
        let grid = SocGrid::new(b.soc_min, b.soc_max, self.opt.dp_soc_step);
        let ctg = dp_backward(v, &table, grid, b.soc_initial, self.opt.soc_tolerance);
        let n = table.steps.len();
        let (unmet_s, first) = unmet_time(&table, 0..n);
        let mut reason = None;
        if let Some(k) = first {
            reason = Some(super::verdict::cannot_follow_reason(
                unmet_s,
                Some(cycle.time_s[k + 1]),
            ));
        }
        let j0 = grid.interp(&ctg.j[0], b.soc_initial);
        if !j0.is_finite() {
            let r =
                "no control sequence keeps SOC within [soc_min, soc_max] on this cycle".to_string();
            reason = Some(match reason {
                Some(x) => format!("{x}; {r}"),
                None => r,
            });
        }
        self.report = ControllerReport {
            dp_soc_grid: Some(grid.describe()),
            candidate_evaluations: ctg.evaluations,
            infeasible_reason: reason,
            ..ControllerReport::default()
        };
        self.table = Some(table);
        self.ctg = Some(Arc::new(ctg));
    }

    /// The candidate DP applies at `step` from `soc`: the least stage + future cost, or off the
    /// grid (the window cannot be kept) the least battery draw.
    fn pick(&self, v: &Vehicle, step: usize, soc: f64) -> super::candidates::Candidate {
        let table = self.table.as_ref().expect("reset before decide");
        let ctg = self.ctg.as_ref().expect("reset before decide");
        let st = &table.steps[step];
        let pick = dp_choose(v, st, &ctg.grid, &ctg.j[step + 1], soc)
            .map(|(i, _)| i)
            .or_else(|| {
                st.candidates
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.power_battery.total_cmp(&b.1.power_battery))
                    .map(|(i, _)| i)
            });
        pick.map(|i| st.candidates[i])
            .unwrap_or(super::candidates::Candidate {
                decision: super::candidates::key_off_decision(v),
                fuel_rate: 0.0,
                power_battery: 0.0,
            })
    }

    /// The applied policy marched over the cycle from SOC(0), as the simulation will apply it:
    /// (fuel, kg; final SOC).
    pub fn forward(&self, v: &Vehicle) -> (f64, f64) {
        let table = self.table.as_ref().expect("reset before forward");
        let b = &v.battery;
        let (mut fuel, mut soc) = (0.0, b.soc_initial);
        for (k, st) in table.steps.iter().enumerate() {
            let c = self.pick(v, k, soc);
            fuel += c.fuel_rate * st.dt_s;
            soc -= st.dt_s * battery_current(b, soc, c.power_battery) / b.capacity_c;
        }
        (fuel, soc)
    }
}

impl Controller for Dp {
    fn kind(&self) -> super::ControllerKind {
        super::ControllerKind::Dp
    }

    fn reset(&mut self, v: &Vehicle, cycle: &Cycle) {
        let table = cycle_candidates(v, cycle, self.opt.ratios, self.opt.torques);
        self.reset_with(v, cycle, Arc::new(table));
    }

    fn decide(&mut self, v: &Vehicle, step: usize, _d: &Demand, soc: f64) -> Choice {
        let n = self.table.as_ref().expect("reset before decide").steps[step]
            .candidates
            .len();
        self.report.candidate_evaluations += n as u64;
        let c = self.pick(v, step, soc);
        Choice::plain(
            c.decision,
            if c.decision.engine_on {
                "engine-on"
            } else {
                "engine-off"
            },
        )
    }

    fn report(&self) -> ControllerReport {
        self.report.clone()
    }
}
