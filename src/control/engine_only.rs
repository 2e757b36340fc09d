//! `engine-only`: the conventional vehicle (the ISA is never used). The engine always runs,
//! idling at standstill; fuel is cut when the crankshaft request is ≤ 0 above idle; the CVT ratio
//! of least fuel is taken at each step; the torque converter opens only where the locked
//! crankshaft speed would be below idle; friction brakes take all negative torque.

use super::{best_over_ratios, Choice, Controller};
use crate::model::vehicle::{vehicle_crank_request, Decision, Demand, Vehicle};

/// The engine-only controller.
#[derive(Debug, Clone)]
pub struct EngineOnly {
    /// CVT ratios searched per step, spread evenly over the design's range. Default 64.
    pub ratios: u32,
}

impl Default for EngineOnly {
    fn default() -> Self {
        EngineOnly { ratios: 64 }
    }
}

impl Controller for EngineOnly {
    fn kind(&self) -> super::ControllerKind {
        super::ControllerKind::EngineOnly
    }

    fn decide(&mut self, v: &Vehicle, _step: usize, d: &Demand, soc: f64) -> Choice {
        let make = |ratio: f64| {
            let cr = vehicle_crank_request(v, d, ratio, true);
            Decision {
                ratio,
                engine_on: true,
                // The whole (positive) request; with a braking request the engine is fuel-cut at
                // zero torque and the brakes take everything.
                engine_torque: cr.torque_crank.max(0.0),
                isa_charge: false,
                isa_discharge: false,
            }
        };
        let n = if d.standstill() { 1 } else { self.ratios };
        let (decision, out) = best_over_ratios(v, d, soc, n, make, |o| o.fuel_rate);
        let mode = if d.standstill() {
            "idle"
        } else if out.torque_crank_request <= 0.0 {
            if out.fuel_rate > 0.0 {
                "idle"
            } else {
                "fuel-cut"
            }
        } else {
            "drive"
        };
        Choice::plain(decision, mode)
    }
}
