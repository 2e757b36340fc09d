//! `rules`: the seed's baseline heuristic (§4.1.8, Fig. 4.14; `docs/model.md` §7), five states:
//!
//! - **stop** (standstill): engine off (stop-start), nothing drawn.
//! - **start** (electric launch): below `ev_speed_max_kmh`, with SOC above `ev_soc_min` and a
//!   crankshaft power request the ISA can cover (≤ `ev_power_max_frac` of its peak), the engine
//!   stays off and the ISA drives at the CVT ratio of least battery power.
//! - **hard acceleration**: a request above `hard_accel_power_frac` of the engine's peak power:
//!   the ISA assists with all it can give (SOC above `soc_min`), the engine supplies the rest.
//! - **hard deceleration** (any braking request): engine off, the ISA regenerates as much as
//!   the battery takes (SOC below `soc_max`), friction brakes take the rest.
//! - **cruise**: engine on its best-efficiency line — the CVT ratio of least fuel for an engine
//!   power of request + P_soc, where the ISA charges (SOC below target) or assists (above) with
//!   P_soc = `soc_gain_kw_per_unit`·(target − SOC), limited to `soc_power_max_frac` of its peak.
//!
//! The seed gives the states, not the thresholds; the defaults below are assumed and all are
//! design-file keys of the `[rules]` section. A vehicle without an ISA runs its engine always.

use serde::{Deserialize, Serialize};

use super::{best_over_ratios, Choice, Controller};
use crate::check::Range;
use crate::cycle::Cycle;
use crate::model::battery::battery_power_limits;
use crate::model::engine::engine_max_torque;
use crate::model::isa::isa_torque_limits;
use crate::model::vehicle::{vehicle_crank_request, Decision, Demand, Vehicle};

/// `[rules]` section of a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RulesParams {
    /// Highest mean speed of an electric launch, km/h. Default 25 (assumed).
    pub ev_speed_max_kmh: f64,
    /// Lowest SOC for an electric launch, –. Default 0.60 (assumed).
    pub ev_soc_min: f64,
    /// Largest crankshaft power of an electric launch, as a fraction of the ISA's peak, –.
    /// Default 0.6 (assumed).
    pub ev_power_max_frac: f64,
    /// Crankshaft power above which the step is a hard acceleration, as a fraction of the
    /// engine's peak power, –. Default 0.6 (assumed).
    pub hard_accel_power_frac: f64,
    /// SOC the cruise state steers to, –. Default: unset, meaning the initial SOC.
    pub soc_target: Option<f64>,
    /// ISA charging power per unit of SOC below target (assist above), kW. Default 100 kW
    /// (5 kW at 0.05 below target; assumed).
    pub soc_gain_kw_per_unit: f64,
    /// Limit of that charging/assist power, as a fraction of the ISA's peak, –. Default 0.5.
    pub soc_power_max_frac: f64,
    /// CVT ratios searched per step. Default 64.
    pub ratios: u32,
}

impl Default for RulesParams {
    fn default() -> Self {
        RulesParams {
            ev_speed_max_kmh: 25.0,
            ev_soc_min: 0.60,
            ev_power_max_frac: 0.6,
            hard_accel_power_frac: 0.6,
            soc_target: None,
            soc_gain_kw_per_unit: 100.0,
            soc_power_max_frac: 0.5,
            ratios: 64,
        }
    }
}

impl RulesParams {
    /// Range checks for the design-file validator.
    pub fn checks(&self) -> Vec<(&'static str, f64, Range)> {
        let mut c = vec![
            (
                "rules.ev_speed_max_kmh",
                self.ev_speed_max_kmh,
                Range::NonNegative,
            ),
            ("rules.ev_soc_min", self.ev_soc_min, Range::UnitInterval),
            (
                "rules.ev_power_max_frac",
                self.ev_power_max_frac,
                Range::NonNegative,
            ),
            (
                "rules.hard_accel_power_frac",
                self.hard_accel_power_frac,
                Range::NonNegative,
            ),
            (
                "rules.soc_gain_kw_per_unit",
                self.soc_gain_kw_per_unit,
                Range::NonNegative,
            ),
            (
                "rules.soc_power_max_frac",
                self.soc_power_max_frac,
                Range::NonNegative,
            ),
            ("rules.ratios", f64::from(self.ratios), Range::Positive),
        ];
        if let Some(t) = self.soc_target {
            c.push(("rules.soc_target", t, Range::UnitInterval));
        }
        c
    }
}

/// The rule-based controller.
#[derive(Debug, Clone)]
pub struct Rules {
    pub params: RulesParams,
    soc_target: f64,
    engine_peak_power_w: f64,
}

impl Rules {
    pub fn new(params: RulesParams) -> Rules {
        Rules {
            params,
            soc_target: 0.7,
            engine_peak_power_w: 0.0,
        }
    }
}

/// Peak of T_max(ω)·ω over idle..redline, W (scanned at 1 rad/s resolution).
pub fn engine_peak_power(v: &Vehicle) -> f64 {
    let e = &v.engine;
    let n = ((e.omega_max - e.omega_idle).max(1.0)) as usize;
    (0..=n)
        .map(|i| {
            let w = e.omega_idle + (e.omega_max - e.omega_idle) * i as f64 / n as f64;
            engine_max_torque(e, w) * w
        })
        .fold(0.0, f64::max)
}

impl Controller for Rules {
    fn kind(&self) -> super::ControllerKind {
        super::ControllerKind::Rules
    }

    fn reset(&mut self, v: &Vehicle, _cycle: &Cycle) {
        self.soc_target = self.params.soc_target.unwrap_or(v.battery.soc_initial);
        self.engine_peak_power_w = engine_peak_power(v);
    }

    fn decide(&mut self, v: &Vehicle, _step: usize, d: &Demand, soc: f64) -> Choice {
        let p = &self.params;
        let n = p.ratios.max(1);
        let hybrid = v.isa.present();
        let b = &v.battery;
        let can_charge = soc < b.soc_max;
        let can_discharge = soc > b.soc_min;
        // Crankshaft power needed, W: the same at every ratio up to the TC slip.
        let p_req = d.torque_wheel * d.omega_wheel;
        let p_crank = if p_req > 0.0 {
            p_req / (v.final_drive.efficiency * v.cvt.efficiency)
        } else {
            p_req
        };

        if d.standstill() {
            let decision = Decision {
                ratio: v.cvt.ratio_max,
                engine_on: !hybrid,
                engine_torque: 0.0,
                isa_charge: false,
                isa_discharge: false,
            };
            return Choice::plain(decision, "stop");
        }

        if p_req <= 0.0 && hybrid {
            // Hard deceleration / braking: engine off, regenerate as much as possible.
            let make = |ratio: f64| Decision {
                ratio,
                engine_on: false,
                engine_torque: 0.0,
                isa_charge: can_charge,
                isa_discharge: false,
            };
            let (decision, _) = best_over_ratios(v, d, soc, n, make, |o| o.power_battery);
            return Choice::plain(decision, "decelerate");
        }

        if hybrid
            && p_req > 0.0
            && d.speed_mps * 3.6 < p.ev_speed_max_kmh
            && soc > p.ev_soc_min
            && p_crank <= p.ev_power_max_frac * v.isa.peak_power_w
        {
            let make = |ratio: f64| Decision {
                ratio,
                engine_on: false,
                engine_torque: 0.0,
                isa_charge: false,
                isa_discharge: true,
            };
            let (decision, out) = best_over_ratios(v, d, soc, n, make, |o| o.power_battery);
            if out.feasible && out.torque_unmet <= 1e-6 {
                return Choice::plain(decision, "start");
            }
        }

        if p_req <= 0.0 {
            // Conventional vehicle braking: fuel cut above idle, idling below.
            let make = |ratio: f64| Decision {
                ratio,
                engine_on: true,
                engine_torque: 0.0,
                isa_charge: false,
                isa_discharge: false,
            };
            let (decision, _) = best_over_ratios(v, d, soc, n, make, |o| o.fuel_rate);
            return Choice::plain(decision, "decelerate");
        }

        if p_crank > p.hard_accel_power_frac * self.engine_peak_power_w {
            let (p_lo, p_hi) = battery_power_limits(b, soc);
            let make = |ratio: f64| {
                let cr = vehicle_crank_request(v, d, ratio, true);
                // The ISA gives all the battery allows; the engine supplies the rest.
                let assist = if can_discharge {
                    isa_torque_limits(&v.isa, cr.omega_crank, p_lo, p_hi).1
                } else {
                    0.0
                };
                Decision {
                    ratio,
                    engine_on: true,
                    engine_torque: (cr.torque_crank - assist).max(0.0),
                    isa_charge: false,
                    isa_discharge: can_discharge,
                }
            };
            let (decision, _) = best_over_ratios(v, d, soc, n, make, |o| o.fuel_rate);
            return Choice::plain(decision, "accelerate");
        }

        // Cruise: engine power = request + SOC correction, on the least-fuel ratio.
        let p_soc = (p.soc_gain_kw_per_unit * 1e3 * (self.soc_target - soc)).clamp(
            -p.soc_power_max_frac * v.isa.peak_power_w,
            p.soc_power_max_frac * v.isa.peak_power_w,
        );
        let p_soc = if (p_soc > 0.0 && !can_charge) || (p_soc < 0.0 && !can_discharge) || !hybrid {
            0.0
        } else {
            p_soc
        };
        let make = |ratio: f64| {
            let cr = vehicle_crank_request(v, d, ratio, true);
            let w = cr.omega_crank.max(1e-6);
            Decision {
                ratio,
                engine_on: true,
                engine_torque: (cr.torque_crank + p_soc / w).max(0.0),
                isa_charge: hybrid && can_charge,
                isa_discharge: hybrid && can_discharge,
            }
        };
        let (decision, _) = best_over_ratios(v, d, soc, n, make, |o| o.fuel_rate);
        Choice::plain(decision, "cruise")
    }
}
