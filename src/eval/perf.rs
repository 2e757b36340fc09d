//! Performance metrics of one design (`docs/model.md` §8, seed §3.3, eqs 3.3–3.5): 0–60, 30–50 and
//! 50–70 mph times, sustained top speed, gradeability at 55 mph and at launch, towing mass and
//! the 60–0 mph stopping distance — all from the quasi-static tractive-force envelope.
//!
//! **Envelope** [`max_tractive_force`]: at vehicle speed v, the largest wheel force over CVT
//! ratios (a grid of [`PerfParams::ratio_grid`] ratios over [r_min, r_max] plus the ratio that puts
//! the crankshaft at the engine's best-power speed) from the engine's full load plus, with the ISA,
//! the ISA's maximum torque within the battery's discharge limit at the initial SOC:
//! - **locked** converter when the locked crankshaft speed ω_t + Δω_slip is at or above idle (the
//!   cycle simulation's rule, [`vehicle_crank_request`](crate::model::vehicle::vehicle_crank_request)):
//!   crankshaft torque capped by the lockup clutch (350 N·m baseline);
//! - **open** converter otherwise (launch, v = 0 included): the pump runs at the speed where the
//!   crankshaft's full torque equals the converter's pump torque T_p(ω_p, ω_t) (bisection over
//!   [max(idle, ω_t), redline]); the turbine gives T_t(ω_p, ω_t) (multiplication or coupling mode);
//! - then the CVT and final-drive efficiencies, and the front-axle traction limit
//!   μ·share·m·g (μ = 0.9 on 60 % of the weight, assumed).
//!
//! **Times**: m·dv/dt = F_max(v) − F_road(v) on a level road (road load of
//! [`road_resistance_force`]), classical Runge–Kutta with dt = 0.01 s, the crossing time
//! interpolated linearly within the last step. Rotational inertias are neglected, as in the
//! quasi-static model. A design that cannot reach the end speed (net force ≤ 0 on the way, or
//! beyond [`PerfParams::time_limit_s`]) gets `None` (`null` in JSON, a null in Parquet).
//!
//! **Top speed** (seed eq 3.3, engine alone): the largest speed with F_max ≥ F_road, bracketed by a
//! downward scan from the speed at which the crankshaft reaches redline at r_min, then bisected.
//!
//! **Gradeability** (seed eq 3.5, exact in θ): the largest grade tan θ with
//! F ≥ m·g·(sin θ + C_r·cos θ) + ½ρC_dA_f·v², where the traction part of the envelope scales with
//! the normal load, μ·share·m·g·cos θ. At 55 mph with the engine alone, and at launch (v → 0⁺:
//! open converter at stall, ISA included, rolling resistance acting).
//!
//! **Towing**: the largest trailer mass m_t (trailer C_d·A = 1.0 m², C_r = 0.010, assumed) with
//! engine-alone F_max(40 mph) ≥ F_road,car(40 mph, 6 %) + m_t·g·(sin θ + C_r,t·cos θ) + ½ρ·1.0·v²
//! (traction on the car's own front axle). Linear in m_t, so closed form; 0 when the car alone
//! cannot hold 40 mph on 6 %.
//!
//! **Stopping** 60–0 mph: m·dv/dt = −m·a_brake − F_road(v) (road load helps), integrated to
//! standstill. a_brake defaults to the tyre limit on all four wheels, μ·g = 8.83 m/s² (0.9 g;
//! seed Table 3.3 gives 137.8–142.7 ft for mid-size cars, i.e. 0.85–0.87 g). The seed's
//! empirical eq 3.4 (0.048·V² ft, 0.70 g) and its App. B stop (172.8 m from 101 mph, about
//! 0.6 g, the dynamic model's 2900 N·m brake) are milder; set [`PerfParams::brake_decel_mps2`]
//! for those.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::design::Design;
use crate::model::battery::battery_power_limits;
use crate::model::cvt::{cvt_primary_speed, cvt_ratio_grid, cvt_secondary_torque};
use crate::model::engine::engine_max_torque;
use crate::model::final_drive::{final_drive_input_speed, final_drive_output_torque};
use crate::model::isa::isa_torque_limits;
use crate::model::road::{road_resistance_force, road_wheel_speed, Road};
use crate::model::torque_converter::torque_converter_open_torques;
use crate::model::Vehicle;
use crate::units::{mph_to_mps, mps_to_mph};

/// Settings of the performance tests (`docs/model.md` §8). Every default is marked where assumed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerfParams {
    /// Tyre–road friction coefficient μ, –. Default 0.9 (assumed, dry asphalt).
    pub friction_coefficient: f64,
    /// Share of the weight on the driven (front) axle, –. Default 0.6 (assumed).
    pub front_axle_weight_share: f64,
    /// Trailer drag area C_d·A, m². Default 1.0 (assumed).
    pub trailer_drag_area_m2: f64,
    /// Trailer rolling resistance C_r, –. Default 0.010 (assumed).
    pub trailer_rolling_resistance: f64,
    /// Air density for the trailer's drag, kg/m³. Default 1.2; [`performance_many`] and
    /// [`perf_cli`] take it from the design's `[vehicle] air_density_kg_m3`.
    pub air_density_kg_m3: f64,
    /// Speed the trailer must hold, mph. Default 40.
    pub tow_speed_mph: f64,
    /// Grade the trailer must climb, %. Default 6.
    pub tow_grade_pct: f64,
    /// Brake deceleration limit for the 60–0 mph stop, m/s². Default `None`: the tyre limit on
    /// all four wheels, μ·g (8.83 m/s² for μ = 0.9).
    pub brake_decel_mps2: Option<f64>,
    /// CVT ratios tried at each speed, spread evenly over [r_min, r_max] (plus the best-power
    /// ratio). Default 200.
    pub ratio_grid: u32,
    /// Speed step of the envelope table the time integrations interpolate in, m/s. Default
    /// 0.05 m/s; 0 evaluates the envelope at every stage of every step instead.
    pub speed_step_mps: f64,
    /// Time step of the integrations, s. Default 0.01 (`docs/model.md` §8 asks for ≤ 0.01 s).
    pub dt_s: f64,
    /// Acceleration runs longer than this count as not reached, s. Default 120.
    pub time_limit_s: f64,
}

impl Default for PerfParams {
    fn default() -> Self {
        PerfParams {
            friction_coefficient: 0.9,
            front_axle_weight_share: 0.6,
            trailer_drag_area_m2: 1.0,
            trailer_rolling_resistance: 0.010,
            air_density_kg_m3: 1.2,
            tow_speed_mph: 40.0,
            tow_grade_pct: 6.0,
            brake_decel_mps2: None,
            ratio_grid: 200,
            speed_step_mps: 0.05,
            dt_s: 0.01,
            time_limit_s: 120.0,
        }
    }
}

impl PerfParams {
    /// The defaults with the design's air density.
    pub fn for_design(d: &Design) -> PerfParams {
        PerfParams {
            air_density_kg_m3: d.vehicle.air_density_kg_m3,
            ..PerfParams::default()
        }
    }
}

/// The performance of one design. Field names are the results' column names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerfMetrics {
    /// 0–60 mph, s (`None`: 60 mph not reached).
    pub accel_0_60_s: Option<f64>,
    /// 30–50 mph from a steady 30 mph, s (`None`: not reached).
    pub accel_30_50_s: Option<f64>,
    /// 50–70 mph from a steady 50 mph, s (`None`: not reached).
    pub accel_50_70_s: Option<f64>,
    /// Sustained top speed with the engine alone, mph (0 when the engine cannot move the car).
    pub top_speed_mph: f64,
    /// Largest grade holding 55 mph with the engine alone, % (0 when 55 mph is out of reach
    /// on the level).
    pub grade_55mph_pct: f64,
    /// Largest grade the car can start on (engine + ISA, open converter), %.
    pub grade_launch_pct: f64,
    /// Largest trailer that still holds 40 mph on 6 % with the engine alone, kg (0: none).
    pub tow_mass_kg: f64,
    /// 60–0 mph braking distance, m.
    pub stop_60_0_m: f64,
}

/// Front-axle traction limit on the level, μ·share·m·g, N.
pub fn traction_limit(v: &Vehicle, p: &PerfParams) -> f64 {
    p.friction_coefficient * p.front_axle_weight_share * v.road.mass_kg * v.road.gravity_m_s2
}

/// The crankshaft speed at which the engine's full-load power T_max(ω)·ω peaks, rad/s
/// (grid of 600 speeds over [idle, redline], refined by golden section).
pub fn engine_best_power_speed(v: &Vehicle) -> f64 {
    let e = &v.engine;
    let power = |w: f64| engine_max_torque(e, w) * w;
    let (lo, hi) = (e.omega_idle, e.omega_max);
    let n = 600;
    let mut best = (lo, power(lo));
    for i in 1..=n {
        let w = lo + (hi - lo) * f64::from(i) / f64::from(n);
        let pw = power(w);
        if pw > best.1 {
            best = (w, pw);
        }
    }
    let step = (hi - lo) / f64::from(n);
    let (mut a, mut b) = ((best.0 - step).max(lo), (best.0 + step).min(hi));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if power(c) >= power(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let w = 0.5 * (a + b);
    if power(w) >= best.1 {
        w
    } else {
        best.0
    }
}

/// What the envelope needs of a vehicle, computed once.
struct Envelope<'a> {
    v: &'a Vehicle,
    /// Battery discharge limit at the initial SOC, W (with the ISA), and its charge limit.
    p_batt: (f64, f64),
    with_isa: bool,
    omega_best: f64,
    ratio_grid: u32,
}

impl<'a> Envelope<'a> {
    fn new(v: &'a Vehicle, with_isa: bool, p: &PerfParams) -> Envelope<'a> {
        Envelope {
            v,
            p_batt: battery_power_limits(&v.battery, v.battery.soc_initial),
            with_isa,
            omega_best: engine_best_power_speed(v),
            ratio_grid: p.ratio_grid.max(2),
        }
    }

    /// Full crankshaft torque (engine WOT + ISA maximum within the battery limit) at ω, N·m.
    fn crank_torque(&self, w: f64) -> f64 {
        let e = engine_max_torque(&self.v.engine, w);
        if self.with_isa {
            e + isa_torque_limits(&self.v.isa, w, self.p_batt.0, self.p_batt.1).1
        } else {
            e
        }
    }

    /// Turbine torque of the open converter at turbine speed ω_t with the pump where the
    /// crankshaft's full torque balances the pump torque, N·m; `None` when ω_t ≥ redline.
    fn open_turbine_torque(&self, omega_t: f64) -> Option<f64> {
        let e = &self.v.engine;
        let tc = &self.v.torque_converter;
        let lo = e.omega_idle.max(omega_t);
        let hi = e.omega_max;
        if lo >= hi {
            return None;
        }
        let gap =
            |wp: f64| self.crank_torque(wp) - torque_converter_open_torques(tc, wp, omega_t).0;
        let wp = if gap(hi) >= 0.0 {
            hi
        } else if gap(lo) <= 0.0 {
            lo
        } else {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if gap(m) >= 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            a
        };
        let (tp, tt, _) = torque_converter_open_torques(tc, wp, omega_t);
        let avail = self.crank_torque(wp);
        // With the pump held at idle by a converter that takes more than the crankshaft gives
        // (not met with the seed's coefficients), the turbine torque scales down as in
        // `vehicle_step`.
        let scale = if tp > 0.0 {
            (avail / tp).clamp(0.0, 1.0)
        } else {
            1.0
        };
        Some((tt * scale).max(0.0))
    }

    /// Wheel force at ratio r and CVT-secondary speed ω_s, N (before the traction limit);
    /// `None` when the crankshaft would exceed redline.
    fn force_at_ratio(&self, ratio: f64, omega_s: f64) -> Option<f64> {
        let v = self.v;
        let e = &v.engine;
        let tc = &v.torque_converter;
        let omega_t = cvt_primary_speed(&v.cvt, ratio, omega_s);
        let omega_lock = omega_t + tc.slip_radps;
        let torque_t = if omega_lock >= e.omega_idle {
            if omega_lock > e.omega_max * (1.0 + 1e-9) {
                return None;
            }
            self.crank_torque(omega_lock).min(tc.clutch_max_torque_nm)
        } else {
            self.open_turbine_torque(omega_t)?
        };
        let torque_s = cvt_secondary_torque(&v.cvt, ratio, torque_t);
        let torque_w = final_drive_output_torque(&v.final_drive, torque_s);
        Some(torque_w / v.road.wheel_radius_m)
    }

    /// The drive force at speed, before the traction limit, N.
    fn drive_force(&self, speed_mps: f64) -> f64 {
        let v = self.v;
        let omega_s = final_drive_input_speed(
            &v.final_drive,
            road_wheel_speed(&v.road, speed_mps.max(0.0)),
        );
        let (lo, hi) = (v.cvt.ratio_min, v.cvt.ratio_max);
        let n = self.ratio_grid;
        let mut best = 0.0_f64;
        for i in 0..n {
            if let Some(f) = self.force_at_ratio(cvt_ratio_grid(lo, hi, n, i), omega_s) {
                best = best.max(f);
            }
        }
        if omega_s > 0.0 {
            let r = ((self.omega_best - v.torque_converter.slip_radps) / omega_s).clamp(lo, hi);
            if let Some(f) = self.force_at_ratio(r, omega_s) {
                best = best.max(f);
            }
        }
        best
    }
}

/// The tractive-force envelope at the wheels at `speed_mps` on the level, N: the drive force
/// (see the module notes) capped by the front-axle traction limit μ·share·m·g. `with_isa` adds the
/// ISA's maximum within the battery's discharge limit at the initial SOC.
pub fn max_tractive_force(v: &Vehicle, speed_mps: f64, with_isa: bool, p: &PerfParams) -> f64 {
    Envelope::new(v, with_isa, p)
        .drive_force(speed_mps)
        .min(traction_limit(v, p))
}

/// The envelope without the traction limit (what the driveline can give), N.
pub fn max_drive_force(v: &Vehicle, speed_mps: f64, with_isa: bool, p: &PerfParams) -> f64 {
    Envelope::new(v, with_isa, p).drive_force(speed_mps)
}

/// Time for `m·dv/dt = net_force(v)` to go from `v_from` to `v_to` (> v_from), s: classical
/// Runge–Kutta with step `dt_s`, the crossing interpolated linearly in v within the last step.
/// `None` when the net force is ≤ 0 somewhere on the way (the speed stalls) or the time exceeds
/// `time_limit_s`.
pub fn accel_time(
    mass_kg: f64,
    net_force: impl Fn(f64) -> f64,
    v_from: f64,
    v_to: f64,
    dt_s: f64,
    time_limit_s: f64,
) -> Option<f64> {
    let acc = |v: f64| net_force(v) / mass_kg;
    let (mut t, mut v) = (0.0, v_from);
    if v >= v_to {
        return Some(0.0);
    }
    while t < time_limit_s {
        let k1 = acc(v);
        if k1 <= 0.0 || !k1.is_finite() {
            return None;
        }
        let k2 = acc(v + 0.5 * dt_s * k1);
        let k3 = acc(v + 0.5 * dt_s * k2);
        let k4 = acc(v + dt_s * k3);
        let next = v + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if next <= v {
            return None;
        }
        if next >= v_to {
            return Some(t + dt_s * (v_to - v) / (next - v));
        }
        v = next;
        t += dt_s;
    }
    None
}

/// Distance to standstill from `v_from` under `m·dv/dt = −decel_force(v)` (decel_force > 0), m:
/// Runge–Kutta in (v, x) with step `dt_s`; the last, partial step at the deceleration reached.
pub fn stop_distance(
    mass_kg: f64,
    decel_force: impl Fn(f64) -> f64,
    v_from: f64,
    dt_s: f64,
) -> f64 {
    let dec = |v: f64| decel_force(v.max(0.0)) / mass_kg;
    let (mut v, mut x) = (v_from, 0.0);
    // Bounded: the deceleration is positive, so v falls by at least dec_min·dt a step.
    for _ in 0..100_000_000u64 {
        let d = dec(v);
        if v <= 0.0 || d <= 0.0 {
            break;
        }
        // Finish with a constant deceleration when this step would overshoot.
        if v - d * dt_s <= 0.0 {
            return x + v * v / (2.0 * d);
        }
        let (k1v, k1x) = (-d, v);
        let (k2v, k2x) = (-dec(v + 0.5 * dt_s * k1v), v + 0.5 * dt_s * k1v);
        let (k3v, k3x) = (-dec(v + 0.5 * dt_s * k2v), v + 0.5 * dt_s * k2v);
        let (k4v, k4x) = (-dec(v + dt_s * k3v), v + dt_s * k3v);
        let nv = v + dt_s / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        let nx = x + dt_s / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        if nv <= 0.0 {
            // Interpolate the remaining distance at the current deceleration.
            return x + v * v / (2.0 * d);
        }
        v = nv;
        x = nx;
    }
    x
}

/// The envelope (traction limit included) as a function of speed: tabulated on
/// [0, v_max] at `p.speed_step_mps` and interpolated linearly, or evaluated directly when the
/// step is 0.
fn envelope_fn<'a>(
    v: &'a Vehicle,
    with_isa: bool,
    p: &PerfParams,
    v_max: f64,
) -> impl Fn(f64) -> f64 + 'a {
    let env = Envelope::new(v, with_isa, p);
    let cap = traction_limit(v, p);
    let step = p.speed_step_mps;
    let table: Vec<f64> = if step > 0.0 {
        let n = (v_max / step).ceil() as usize + 2;
        (0..=n)
            .map(|i| env.drive_force(i as f64 * step).min(cap))
            .collect()
    } else {
        Vec::new()
    };
    move |s: f64| {
        if table.is_empty() {
            return env.drive_force(s).min(cap);
        }
        let x = (s.max(0.0) / step).min((table.len() - 1) as f64);
        let i = (x.floor() as usize).min(table.len() - 2);
        let f = x - i as f64;
        table[i] + f * (table[i + 1] - table[i])
    }
}

/// The largest θ in [0, θ_max] with `surplus(θ) ≥ 0` for a surplus decreasing in θ (bisection),
/// returned as the grade in % (100·tan θ); 0 when even the level fails.
fn largest_grade_pct(surplus: impl Fn(f64) -> f64) -> f64 {
    // tan θ up to 100 (89.4°): beyond it rolling resistance no longer falls with the grade.
    let theta_max = 100f64.atan();
    if surplus(0.0) < 0.0 {
        return 0.0;
    }
    if surplus(theta_max) >= 0.0 {
        return 100.0 * theta_max.tan();
    }
    let (mut a, mut b) = (0.0, theta_max);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if surplus(m) >= 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    100.0 * a.tan()
}

/// Gradeability at `speed_mps` (> 0 for a launch use a tiny speed; the road load then includes
/// rolling resistance), %: the largest grade with min(F_drive, traction·cos θ) ≥ F_road(v, θ).
pub fn gradeability_pct(v: &Vehicle, speed_mps: f64, with_isa: bool, p: &PerfParams) -> f64 {
    let drive = max_drive_force(v, speed_mps, with_isa, p);
    let cap = traction_limit(v, p);
    let s = speed_mps.max(f64::MIN_POSITIVE);
    largest_grade_pct(|th: f64| {
        drive.min(cap * th.cos()) - road_resistance_force(&v.road, s, th.tan())
    })
}

/// The trailer as a road-load body of mass `mass_kg` (for [`road_resistance_force`]).
pub fn trailer_road(v: &Vehicle, p: &PerfParams, mass_kg: f64) -> Road {
    Road {
        mass_kg,
        aero_n_per_mps2: 0.5 * p.air_density_kg_m3 * p.trailer_drag_area_m2,
        rolling_resistance: p.trailer_rolling_resistance,
        gravity_m_s2: v.road.gravity_m_s2,
        wheel_radius_m: v.road.wheel_radius_m,
    }
}

/// Largest trailer mass that still holds `p.tow_speed_mph` on `p.tow_grade_pct` with the engine
/// alone, kg (closed form: the trailer's road load is linear in its mass); 0 when none.
pub fn tow_mass_kg(v: &Vehicle, p: &PerfParams) -> f64 {
    let s = mph_to_mps(p.tow_speed_mph);
    let grade = p.tow_grade_pct / 100.0;
    let cos = grade.atan().cos();
    let drive = max_drive_force(v, s, false, p).min(traction_limit(v, p) * cos);
    let free = drive
        - road_resistance_force(&v.road, s, grade)
        - road_resistance_force(&trailer_road(v, p, 0.0), s, grade);
    let per_kg = road_resistance_force(&trailer_road(v, p, 1.0), s, grade)
        - road_resistance_force(&trailer_road(v, p, 0.0), s, grade);
    if free <= 0.0 || per_kg <= 0.0 {
        0.0
    } else {
        free / per_kg
    }
}

/// Sustained top speed with the engine alone on the level, m/s (seed eq 3.3): the largest speed
/// with F_max ≥ F_road.
pub fn top_speed_mps(v: &Vehicle, p: &PerfParams) -> f64 {
    let env = Envelope::new(v, false, p);
    let cap = traction_limit(v, p);
    let surplus = |s: f64| env.drive_force(s).min(cap) - road_resistance_force(&v.road, s, 0.0);
    // Beyond this speed the crankshaft passes redline at every ratio.
    let geo = road_speed_at_crank(v, v.engine.omega_max - v.torque_converter.slip_radps);
    let step = 0.5;
    let mut hi = geo + step;
    while hi > 0.0 {
        let lo = (hi - step).max(0.0);
        if surplus(lo.max(1e-6)) >= 0.0 {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if surplus(m) >= 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            return a;
        }
        hi = lo;
    }
    0.0
}

/// Vehicle speed at which turbine speed `omega_turbine` is reached at r_min, m/s.
fn road_speed_at_crank(v: &Vehicle, omega_turbine: f64) -> f64 {
    let per_mps = cvt_primary_speed(
        &v.cvt,
        v.cvt.ratio_min,
        final_drive_input_speed(&v.final_drive, road_wheel_speed(&v.road, 1.0)),
    );
    (omega_turbine / per_mps).max(0.0)
}

/// Brake deceleration limit of the stop, m/s².
pub fn brake_decel_mps2(v: &Vehicle, p: &PerfParams) -> f64 {
    p.brake_decel_mps2
        .unwrap_or(p.friction_coefficient * v.road.gravity_m_s2)
}

/// Every performance metric of one vehicle.
pub fn performance(v: &Vehicle, p: &PerfParams) -> PerfMetrics {
    let m = v.road.mass_kg;
    let v70 = mph_to_mps(70.0);
    let f = envelope_fn(v, true, p, v70);
    let net = |s: f64| f(s) - road_resistance_force(&v.road, s, 0.0);
    let time =
        |a: f64, b: f64| accel_time(m, net, mph_to_mps(a), mph_to_mps(b), p.dt_s, p.time_limit_s);
    let a_brake = brake_decel_mps2(v, p);
    let stop = stop_distance(
        m,
        |s| m * a_brake + road_resistance_force(&v.road, s, 0.0),
        mph_to_mps(60.0),
        p.dt_s,
    );
    PerfMetrics {
        accel_0_60_s: time(0.0, 60.0),
        accel_30_50_s: time(30.0, 50.0),
        accel_50_70_s: time(50.0, 70.0),
        top_speed_mph: mps_to_mph(top_speed_mps(v, p)),
        grade_55mph_pct: gradeability_pct(v, mph_to_mps(55.0), false, p),
        grade_launch_pct: gradeability_pct(v, 0.0, true, p),
        tow_mass_kg: tow_mass_kg(v, p),
        stop_60_0_m: stop,
    }
}

/// [`performance`] for every design, in parallel (rayon), in order; each design with its own air
/// density (see [`PerfParams::air_density_kg_m3`]).
pub fn performance_many(designs: &[Design], p: &PerfParams) -> Vec<PerfMetrics> {
    designs
        .par_iter()
        .map(|d| {
            let q = PerfParams {
                air_density_kg_m3: d.vehicle.air_density_kg_m3,
                ..p.clone()
            };
            performance(&d.vehicle(), &q)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Vehicle {
        Design::baseline().vehicle()
    }

    #[test]
    fn constant_force_integrates_exactly() {
        // t = m·Δv/F by hand: 1450 kg · 26.8224 m/s / 5000 N = 7.7785 s.
        let t = accel_time(1450.0, |_| 5000.0, 0.0, 26.8224, 0.01, 100.0).unwrap();
        assert!((t - 1450.0 * 26.8224 / 5000.0).abs() < 1e-9, "{t}");
        // Stalls where the force vanishes.
        assert!(accel_time(1000.0, |v| 100.0 - 10.0 * v, 0.0, 20.0, 0.01, 1e3).is_none());
    }

    #[test]
    fn constant_deceleration_stop_by_hand() {
        // v²/(2a) = 26.8224²/(2·8.829) = 40.743 m.
        let x = stop_distance(1450.0, |_| 1450.0 * 8.829, 26.8224, 0.01);
        assert!((x - 26.8224f64.powi(2) / (2.0 * 8.829)).abs() < 1e-9, "{x}");
    }

    #[test]
    fn launch_is_traction_limited_and_locked_force_is_hand_checked() {
        let v = base();
        let p = PerfParams::default();
        // μ·0.6·m·g = 0.9·0.6·1450·9.81 = 7681.2 N.
        let cap = traction_limit(&v, &p);
        assert!((cap - 7681.23).abs() < 0.01, "{cap}");
        assert_eq!(max_tractive_force(&v, 0.0, true, &p), cap);
        // At 100 km/h with the engine alone the best ratio holds the engine near its power
        // peak: P_wheel ≤ η_cvt·η_fd·119 kW = 96.1 kW, F ≤ 96.1 kW / 27.78 m/s = 3460 N.
        let f = max_tractive_force(&v, 27.7778, false, &p);
        assert!(f < 0.85 * 0.95 * 119.0e3 / 27.7778 + 1.0, "{f}");
        assert!(f > 0.97 * 0.85 * 0.95 * 119.0e3 / 27.7778, "{f}");
    }
}
