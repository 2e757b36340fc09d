//! Whole-cycle checks of the simulation against independently computed values: the positive
//! tractive energy of the baseline body, and energy closure for both controllers (every joule
//! of engine and ISA work is found again in tractive demand, driveline losses and friction
//! braking; the battery's terminal, internal and loss energies agree; the SOC change equals
//! −∫I dt/Q). Sums are recomputed from the trace, not taken from the summary.

use hevx::control;
use hevx::control::ControllerKind;
use hevx::cycle::{self, Cycle};
use hevx::design::Design;
use hevx::eval::sim::{simulate, TraceRow};
use hevx::model::road::{road_tractive_force, Road};
use hevx::model::Vehicle;

/// ∫max(F_tr·v̄, 0) dt straight from the cycle samples, kWh, with no hevx code but the force law.
fn positive_tractive_kwh(c: &Cycle, mass: f64) -> f64 {
    let (rho, cd, a, cr, g) = (1.2, 0.30, 2.0, 0.010, 9.81);
    let mut e = 0.0;
    for k in 1..c.time_s.len() {
        let dt = c.time_s[k] - c.time_s[k - 1];
        let v = 0.5 * (c.speed_mps[k] + c.speed_mps[k - 1]);
        let acc = (c.speed_mps[k] - c.speed_mps[k - 1]) / dt;
        let roll = if v > 0.0 { mass * g * cr } else { 0.0 };
        let f = mass * acc + 0.5 * rho * cd * a * v * v + roll;
        e += (f * v).max(0.0) * dt;
    }
    e / 3.6e6
}

#[test]
fn positive_tractive_energy_of_the_baseline_body() {
    let v = Design::baseline().vehicle();
    assert_eq!(v.mass.total_kg, 1450.0);
    for (name, kwh) in [("udds", 1.3416), ("hwfet", 1.6876), ("us06", 2.1612)] {
        let c = cycle::built_in(name).unwrap();
        let direct = positive_tractive_kwh(&c, 1450.0);
        assert!(
            (direct / kwh - 1.0).abs() < 1e-3,
            "{name}: hand {direct} vs reference {kwh}"
        );
        let mut ctrl = control::build(ControllerKind::Rules, &Design::baseline().rules).unwrap();
        let s = simulate(&v, &c, ctrl.as_mut(), false).summary;
        assert!(
            (s.tractive_energy_pos_kwh / kwh - 1.0).abs() < 1e-3,
            "{name}: sim {} vs {kwh}",
            s.tractive_energy_pos_kwh
        );
        // The road module agrees with the inline force law.
        let r = Road::new(&Design::baseline().vehicle, 1450.0);
        let f = road_tractive_force(&r, 20.0, 0.3, 0.0);
        assert!((f - (1450.0 * 0.3 + 0.36 * 400.0 + 1450.0 * 9.81 * 0.01)).abs() < 1e-9);
    }
}

fn design(path: &str) -> Design {
    Design::from_file(std::path::Path::new(&format!(
        "{}/{}",
        env!("CARGO_MANIFEST_DIR"),
        path
    )))
    .unwrap()
}

struct Sums {
    crank_work: f64,
    tractive: f64,
    tractive_pos: f64,
    driveline_loss: f64,
    brake: f64,
    unmet: f64,
    battery_terminal: f64,
    ah_integral: f64,
}

/// Recomputes the energy flows from the trace rows and the cycle, J.
fn sums(v: &Vehicle, c: &Cycle, trace: &[TraceRow]) -> Sums {
    let mut s = Sums {
        crank_work: 0.0,
        tractive: 0.0,
        tractive_pos: 0.0,
        driveline_loss: 0.0,
        brake: 0.0,
        unmet: 0.0,
        battery_terminal: 0.0,
        ah_integral: 0.0,
    };
    let steps = c.steps();
    assert_eq!(steps.len(), trace.len());
    let fd = &v.final_drive;
    let cvt = &v.cvt;
    for (st, r) in steps.iter().zip(trace) {
        let dt = st.dt_s;
        let wheel_w = st.v_mean_mps / v.road.wheel_radius_m;
        let p_trac = r.wheel_torque_nm * wheel_w;
        s.tractive += p_trac * dt;
        s.tractive_pos += p_trac.max(0.0) * dt;
        s.crank_work += (r.engine_torque_nm * r.engine_speed_radps
            + r.isa_torque_nm * r.crank_speed_radps)
            * dt;
        s.brake -= r.brake_torque_nm * wheel_w * dt;
        s.unmet += r.unmet_torque_nm * wheel_w * dt;
        // Driveline losses rebuilt from the efficiencies: wheel torque delivered by the driveline
        // and the crank torque that produced it.
        let t_drive = r.wheel_torque_nm - r.brake_torque_nm - r.unmet_torque_nm;
        let p_wheel = if st.v_mean_mps > 0.0 {
            t_drive * wheel_w
        } else {
            0.0
        };
        let p_crank = (r.engine_torque_nm * r.engine_speed_radps
            + r.isa_torque_nm * r.crank_speed_radps)
            * if st.v_mean_mps > 0.0 { 1.0 } else { 0.0 };
        let loss = p_crank - p_wheel;
        // Each loss is non-negative, and in a locked step it is what η_cvt·η_fd and the slip imply.
        assert!(
            loss >= -1e-6,
            "negative driveline loss {loss} W at t = {}",
            r.time_s
        );
        if r.tc_state == hevx::model::torque_converter::TcState::Locked && p_wheel > 0.0 {
            let t_turbine = r.engine_torque_nm + r.isa_torque_nm;
            let w_turbine = r.cvt_ratio * fd.ratio * wheel_w;
            let expect = t_turbine * (r.crank_speed_radps - w_turbine)
                + t_turbine * w_turbine * (1.0 - cvt.efficiency * fd.efficiency);
            assert!(
                (loss - expect).abs() < 1e-6 * p_crank.abs().max(1.0),
                "t = {}: {loss} vs {expect}",
                r.time_s
            );
        }
        s.driveline_loss += loss * dt;
        s.battery_terminal += r.battery_power_w * dt;
        s.ah_integral += r.battery_current_a * dt;
    }
    s
}

fn closure(design_path: &str, controller: &str, cycle_name: &str) {
    let d = design(design_path);
    let v = d.vehicle();
    let c = cycle::built_in(cycle_name).unwrap();
    let mut ctrl = control::build(controller.parse::<ControllerKind>().unwrap(), &d.rules).unwrap();
    let res = simulate(&v, &c, ctrl.as_mut(), true);
    let sm = &res.summary;
    let s = sums(&v, &c, &res.trace);
    let scale = s.tractive_pos;
    let tag = format!("{design_path} {controller} {cycle_name}");

    // Mechanical: engine + ISA work = tractive demand + driveline losses + friction braking − unmet.
    let rhs = s.tractive + s.driveline_loss + s.brake - s.unmet;
    assert!(
        (s.crank_work - rhs).abs() <= 1e-3 * scale,
        "{tag}: crank {} vs {}",
        s.crank_work,
        rhs
    );
    // The summary's totals agree with the trace.
    assert!(
        (sm.energy.engine_work_j + sm.energy.isa_work_j - s.crank_work).abs() <= 1e-3 * scale,
        "{tag}"
    );
    let losses = sm.energy.tc_loss_j + sm.energy.cvt_loss_j + sm.energy.final_drive_loss_j;
    assert!(
        (losses - s.driveline_loss).abs() <= 1e-3 * scale,
        "{tag}: {losses} vs {}",
        s.driveline_loss
    );
    assert!(
        (sm.energy.friction_brake_j - s.brake).abs() <= 1e-3 * scale,
        "{tag}"
    );
    // Fuel: the engine's work is a fraction of the fuel energy no larger than its peak efficiency.
    assert!(
        sm.energy.engine_work_j > 0.0 && sm.energy.engine_work_j <= 0.35 * sm.energy.fuel_j,
        "{tag}"
    );
    // Electrical: terminal energy = ISA electrical + accessories; stored = terminal + I²R.
    assert!(
        (s.battery_terminal - sm.battery_delta_e_j).abs() <= 1e-3 * scale,
        "{tag}"
    );
    assert!(
        (sm.energy.isa_electrical_j - s.battery_terminal).abs() <= 1e-3 * scale,
        "{tag}"
    );
    let stored = sm.energy.battery_terminal_j + sm.energy.battery_loss_j;
    assert!(
        (sm.energy.battery_internal_j - stored).abs() <= 1e-3 * scale,
        "{tag}"
    );
    // SOC change = −∫I dt / Q.
    let dsoc = -s.ah_integral / v.battery.capacity_c;
    assert!(
        (sm.soc_final - sm.soc_initial - dsoc).abs() < 1e-9,
        "{tag}: {} vs {dsoc}",
        sm.soc_final - sm.soc_initial
    );
    assert_eq!(sm.infeasible_steps, 0, "{tag}");
}

#[test]
fn energy_closes_engine_only() {
    for c in ["udds", "hwfet", "us06"] {
        closure("designs/conventional.toml", "engine-only", c);
    }
}

#[test]
fn energy_closes_rules() {
    for c in ["udds", "hwfet", "us06"] {
        closure("designs/baseline.toml", "rules", c);
    }
}

#[test]
fn hybrid_uses_its_battery_and_beats_the_conventional_on_udds() {
    let hyb = design("designs/baseline.toml");
    let conv = design("designs/conventional.toml");
    let c = cycle::built_in("udds").unwrap();
    let run = |d: &Design, ctrl: &str| {
        let mut k = control::build(ctrl.parse::<ControllerKind>().unwrap(), &d.rules).unwrap();
        simulate(&d.vehicle(), &c, k.as_mut(), false).summary
    };
    let h = run(&hyb, "rules");
    let e = run(&conv, "engine-only");
    assert!(h.energy.isa_electrical_j.abs() > 0.0 && h.engine_starts > 1);
    assert!(h.engine_on_s < e.engine_on_s);
    assert!(
        h.fuel_soc_corrected_kg < e.fuel_kg,
        "rules {} kg vs conventional {} kg",
        h.fuel_soc_corrected_kg,
        e.fuel_kg
    );
    assert_eq!(e.engine_starts, 1);
    assert_eq!(e.engine_on_s, c.duration_s());
}

#[test]
fn ftp75_soak_is_key_off_and_fuel_adds_up() {
    let d = design("designs/conventional.toml");
    let v = d.vehicle();
    let run = |c: &Cycle| {
        let mut k = control::build(ControllerKind::EngineOnly, &d.rules).unwrap();
        simulate(&v, c, k.as_mut(), false).summary
    };
    let udds = cycle::built_in("udds").unwrap();
    let hot = Cycle {
        name: "udds_0_505".into(),
        time_s: udds.time_s[..=505].to_vec(),
        speed_mps: udds.speed_mps[..=505].to_vec(),
        grade: udds.grade[..=505].to_vec(),
        key_off_s: vec![],
    };
    let ftp = run(&cycle::built_in("ftp75").unwrap());
    let (a, b) = (run(&udds), run(&hot));
    assert!(
        (ftp.fuel_kg - (a.fuel_kg + b.fuel_kg)).abs() < 1e-12,
        "{} vs {}",
        ftp.fuel_kg,
        a.fuel_kg + b.fuel_kg
    );
    assert_eq!(ftp.engine_starts, 2);
    assert_eq!(ftp.engine_on_s, 2474.0 - 600.0);
}
