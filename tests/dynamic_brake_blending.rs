//! The brake-blending limit β (`[isa] brake_blend_limit`, `docs/model.md` §5) in the dynamic
//! model: the supervisor's step gives the ISA β of a braking request and the friction brakes the
//! rest, by hand; and on a stop from 20 m/s, as β falls, the ISA regenerates less (nothing at
//! β = 0), the friction brakes dissipate more and the SOC-corrected fuel does not fall.

use hevx::control::{self, ControllerKind};
use hevx::cycle;
use hevx::design::Design;
use hevx::dynamic::manoeuvre::Scenario;
use hevx::dynamic::sim::{drive, DriveOptions, DynTraceRow};
use hevx::dynamic::supervisor::{Observation, RateLimits, Supervisor};
use hevx::dynamic::{DynVehicle, DynamicParams};

const BETAS: [f64; 3] = [1.0, 0.5, 0.0];

/// The baseline with brake-blending limit `beta`.
fn design(beta: f64) -> Design {
    let mut d = Design::baseline();
    d.isa.brake_blend_limit = beta;
    d
}

/// Up to 20 m/s in 20 s, 10 s at 20 m/s, a stop at 1 m/s² and 10 s at rest, at 1 s samples.
fn stop_from_20() -> cycle::Cycle {
    let speed = |t: f64| {
        if t <= 20.0 {
            t
        } else if t <= 30.0 {
            20.0
        } else if t <= 50.0 {
            50.0 - t
        } else {
            0.0
        }
    };
    let mut csv = String::from("time_s,speed_mps\n");
    for k in 0..=60 {
        let t = f64::from(k);
        csv.push_str(&format!("{t},{}\n", speed(t)));
    }
    cycle::from_csv_str(&csv, std::path::Path::new("stop.csv")).unwrap()
}

/// One control period braking at 20 m/s with the pedal at −0.05, the engine off and the CVT
/// at ratio 1: the wheels ask T_w = u·T_brk,max = −0.05·2900 = −145 N·m. Braking, the driveline
/// passes torque back through both efficiencies, so the crankshaft's request is
/// T_w·η_fd·η_cvt/(r_fd·r) = −145·0.95·0.85/3.7 = −31.645 N·m, well within the ISA (≈ 130 N·m
/// at ≈ 240 rad/s) and the battery. The ISA is asked for β of it, and the friction brakes take
/// what it leaves of the wheels' torque: (1 − β)·145 N·m.
#[test]
fn one_braking_period_splits_by_beta() {
    let p = DynamicParams::default();
    let t_w: f64 = -0.05 * 2900.0;
    let t_crank = t_w * 0.95 * 0.85 / 3.7;
    assert!((t_crank - -31.645).abs() < 1e-3, "{t_crank}");
    for beta in [1.0, 0.75, 0.5, 0.25, 0.0] {
        let d = design(beta);
        let v = DynVehicle::new(&d, &p);
        assert_eq!(v.brake.max_torque_nm, 2900.0);
        let ctrl = control::build(ControllerKind::Rules, &d.rules).unwrap();
        let mut sup = Supervisor::new(
            &v,
            ctrl,
            &stop_from_20(),
            p.supervisor.clone(),
            RateLimits::default(),
        );
        let obs = Observation {
            time_s: 35.0,
            pedal: -0.05,
            speed_mps: 20.0,
            accel_mps2: -1.0,
            soc: v.qs.battery.soc_initial,
            omega_crank: 3.7 * 20.0 / 0.31,
            ratio: 1.0,
            engine_running: false,
            isa_enabled: true,
            key_off: false,
            grade: 0.0,
            step: 35,
        };
        let r = sup.update(&v, &obs, 0.01);
        assert!(!r.engine_on && r.lockup && !r.neutral, "{r:?}");
        let brake = (1.0 - beta) * 145.0;
        assert!(
            (r.brake_torque_nm - brake).abs() < 1e-9,
            "β = {beta}: brake request {} N·m, by hand {brake}",
            r.brake_torque_nm
        );
        let isa = beta * t_crank;
        assert!(
            (r.isa_torque_nm - isa).abs() < 1e-9,
            "β = {beta}: ISA request {} N·m, by hand {isa}",
            r.isa_torque_nm
        );
    }
}

/// Energies of a trace at its 10 ms rows, J: what the ISA takes from the crankshaft while the
/// driver brakes (regeneration), and what the friction brakes dissipate.
fn energies(rows: &[DynTraceRow], radius: f64) -> (f64, f64) {
    let dt = 0.01;
    let regen = rows
        .iter()
        .filter(|r| r.pedal < 0.0)
        .map(|r| (-r.isa_torque_nm * r.crank_speed_radps).max(0.0) * dt)
        .sum();
    let friction = rows
        .iter()
        .map(|r| r.brake_torque_nm * r.speed_mps / radius * dt)
        .sum();
    (regen, friction)
}

#[test]
fn less_blending_regenerates_less_and_brakes_more_on_a_stop() {
    let p = DynamicParams::default();
    let scenario = Scenario::cycle(stop_from_20());
    let opts = DriveOptions {
        keep_trace: true,
        ..DriveOptions::default()
    };
    let radius = Design::baseline().vehicle().road.wheel_radius_m;
    let mut runs = Vec::new();
    for beta in BETAS {
        let r = drive(&design(beta), &p, &scenario, &opts).unwrap();
        let (regen, friction) = energies(&r.trace, radius);
        println!(
            "β = {beta}: regenerated {regen:.1} J, friction brakes {friction:.1} J, SOC-corrected \
             fuel {:.5} kg (fuel {:.5} kg, SOC end {:.5})",
            r.summary.fuel_soc_corrected_kg, r.summary.fuel_kg, r.summary.soc_final
        );
        if beta == 0.0 {
            // The supervisor never asks the ISA for braking torque: all the ISA's generation
            // while the driver brakes is what a negative torque decays by in its 10 ms lag.
            for row in r.trace.iter().filter(|r| r.pedal < 0.0) {
                assert!(
                    row.isa_torque_req_nm >= 0.0,
                    "t = {}: ISA request {} N·m while braking at β = 0",
                    row.time_s,
                    row.isa_torque_req_nm
                );
            }
        }
        runs.push((beta, regen, friction, r.summary));
    }
    let (_, regen_1, friction_1, _) = &runs[0];
    // The stop from 20 m/s holds 0.5·m·V² ≈ 290 kJ; at β = 1 the ISA takes most of it.
    assert!(*regen_1 > 100e3, "{regen_1}");
    assert!(*friction_1 < 0.2 * regen_1, "{friction_1} vs {regen_1}");
    let (_, regen_0, _, _) = &runs[2];
    assert!(*regen_0 < 1e-3 * regen_1, "β = 0: {regen_0} J regenerated");
    for w in runs.windows(2) {
        let (b_hi, regen_hi, friction_hi, s_hi) = &w[0];
        let (b_lo, regen_lo, friction_lo, s_lo) = &w[1];
        assert!(
            regen_lo < regen_hi,
            "regeneration β = {b_lo}: {regen_lo} J, β = {b_hi}: {regen_hi} J"
        );
        assert!(
            friction_lo > friction_hi,
            "friction brakes β = {b_lo}: {friction_lo} J, β = {b_hi}: {friction_hi} J"
        );
        assert!(
            s_lo.fuel_soc_corrected_kg >= s_hi.fuel_soc_corrected_kg,
            "SOC-corrected fuel β = {b_lo}: {} kg, β = {b_hi}: {} kg",
            s_lo.fuel_soc_corrected_kg,
            s_hi.fuel_soc_corrected_kg
        );
        // What the ISA does not regenerate the friction brakes dissipate instead: the wheels'
        // braking energy reaches the crankshaft through the final drive and the CVT
        // (η_fd·η_cvt = 0.95·0.85 = 0.81) less the converter's slip.
        let shift = (regen_hi - regen_lo) / (friction_lo - friction_hi);
        assert!((0.65..0.85).contains(&shift), "{shift}");
    }
}
