//! The optimal controllers against independent references: DP (the global optimum of the same
//! discretised problem) for PMP and ECMS, the analytic sliding solution of seed eqs 5.29–5.41 for
//! all three on a constant-power trip, charge sustaining on every built-in cycle, and honest
//! verdicts for designs that cannot follow a cycle.

use hevx::control::sliding::{sliding_inputs_at, sliding_solution};
use hevx::control::ControllerKind;
use hevx::control::{self, OptimalParams};
use hevx::cycle::{self, Cycle};
use hevx::design::Design;
use hevx::eval::sim::{simulate, Summary};
use hevx::model::road::road_tractive_force;
use hevx::model::vehicle::{vehicle_crank_request, Demand};

fn design(path: &str) -> Design {
    Design::from_file(std::path::Path::new(&format!(
        "{}/{}",
        env!("CARGO_MANIFEST_DIR"),
        path
    )))
    .unwrap()
}

fn run(d: &Design, c: &Cycle, controller: &str, opt: &OptimalParams) -> Summary {
    let mut k =
        control::build_with(controller.parse::<ControllerKind>().unwrap(), &d.rules, opt).unwrap();
    simulate(&d.vehicle(), c, k.as_mut(), false).summary
}

/// PMP within 1 % and ECMS within 3 % of DP in fuel, both charge-sustaining within 0.001, for
/// the baseline and three sizings at the corners of the design space, on UDDS and HWFET.
/// Grids: 16 CVT ratios × 32 engine torques (+ the engine-alone torque), DP SOC step 0.00025
/// (the default).
#[test]
fn pmp_and_ecms_against_dp() {
    let opt = OptimalParams::default();
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    for path in [
        "designs/baseline.toml",
        "designs/small-engine-large-isa.toml",
        "designs/large-engine-small-isa.toml",
        "designs/small-battery.toml",
    ] {
        let d = design(path);
        for name in ["udds", "hwfet"] {
            let c = cycle::built_in(name).unwrap();
            let dp = run(&d, &c, "dp", &opt);
            let pmp = run(&d, &c, "pmp", &opt);
            let ecms = run(&d, &c, "ecms", &opt);
            assert!(
                (dp.soc_final - dp.soc_initial).abs() <= 0.001 + 1e-9,
                "{path} {name}: dp ΔSOC {}",
                dp.soc_final - dp.soc_initial
            );
            let gap_pmp = pmp.fuel_kg / dp.fuel_kg - 1.0;
            let gap_ecms = ecms.fuel_kg / dp.fuel_kg - 1.0;
            lines.push(format!(
                "{path} {name}: dp {:.5} kg, pmp {:.5} kg ({:+.3} %), ecms {:.5} kg ({:+.3} %)",
                dp.fuel_kg,
                pmp.fuel_kg,
                100.0 * gap_pmp,
                ecms.fuel_kg,
                100.0 * gap_ecms
            ));
            for (s, gap, limit) in [(&pmp, gap_pmp, 0.01), (&ecms, gap_ecms, 0.03)] {
                if gap.abs() > limit
                    || s.control.converged != Some(true)
                    || (s.soc_final - s.soc_initial).abs() > 0.001 + 1e-12
                {
                    failures.push(format!(
                        "{path} {name} {}: gap {:+.3} %, converged {:?}, ΔSOC {:+.5}",
                        s.controller,
                        100.0 * gap,
                        s.control.converged,
                        s.soc_final - s.soc_initial
                    ));
                }
            }
        }
    }
    println!("{}", lines.join("\n"));
    assert!(
        failures.is_empty(),
        "{}\n{}",
        failures.join("\n"),
        lines.join("\n")
    );
}

/// A design with exactly the seed's constant-power assumptions: constant engine intrinsic
/// efficiency (e1 = 0), a lossless-but-for-η ISA, constant battery parameters, a fixed CVT
/// ratio and no TC slip; sized so both sliding powers are within the machines' ratings (a
/// high-power cell: the optimal recharging power is about twice a 45 W cell's rating).
fn sliding_design() -> Design {
    let mut d = Design::baseline();
    d.engine.displacement_l = 3.0;
    d.engine.willans_e1_per_bar = 0.0;
    d.isa.peak_power_kw = 80.0;
    d.isa.loss_k0 = 0.0;
    d.isa.loss_k1 = 0.0;
    d.battery.strings = 2;
    d.battery.cell_power_w = 150.0;
    d.battery.cell_ocv_slope_v = 0.0;
    d.battery.cell_resistance_slope_ohm = 0.0;
    d.driveline.cvt_ratio_min = 1.0;
    d.driveline.cvt_ratio_max = 1.0;
    d.driveline.tc_slip_rpm = 0.0;
    d
}

/// A 600 s trip at constant speed on a constant grade.
fn constant_trip(speed: f64, grade: f64) -> Cycle {
    let n = 601;
    Cycle {
        name: format!("constant_{speed}_{grade}"),
        time_s: (0..n).map(f64::from).collect(),
        speed_mps: vec![speed; n as usize],
        grade: vec![grade; n as usize],
        key_off_s: vec![],
    }
}

#[test]
fn solvers_reproduce_the_analytic_sliding_solution() {
    let d = sliding_design();
    let v = d.vehicle();
    let speed = 22.0;
    let opt = OptimalParams {
        torques: 64,
        ..OptimalParams::default()
    };
    let inputs_for = |grade: f64| {
        let force = road_tractive_force(&v.road, speed, 0.0, grade);
        let dm = Demand {
            dt_s: 1.0,
            speed_mps: speed,
            accel_mps2: 0.0,
            grade,
            force_n: force,
            omega_wheel: speed / v.road.wheel_radius_m,
            torque_wheel: force * v.road.wheel_radius_m,
        };
        let cr = vehicle_crank_request(&v, &dm, 1.0, true);
        sliding_inputs_at(&v, cr.omega_crank, cr.torque_crank * cr.omega_crank)
    };
    let (level, _) = inputs_for(0.0);
    let star = sliding_solution(&level).p_req_star_w;
    let mut report = Vec::new();
    let mut checked = 0;
    // Three grades giving powers below P_req*, one above.
    for grade in [0.0, 0.01, 0.02, 0.08] {
        let (inp, note) = inputs_for(grade);
        let sol = sliding_solution(&inp);
        let c = constant_trip(speed, grade);
        let t = c.duration_s();
        let analytic = sol.fuel_rate_optimal_kg_s * t;
        for ctrl in ["pmp", "ecms", "dp"] {
            let s = run(&d, &c, ctrl, &opt);
            let err = s.fuel_kg / analytic - 1.0;
            report.push(format!(
                "grade {grade}: P_req {:.2} kW (P* {:.2} kW, sliding {}, P_ice2 {:.2} kW, μ {:.3}, note {note:?}): {ctrl} {:.5} kg vs eq 5.40 {:.5} kg ({:+.3} %), ΔSOC {:+.5}",
                inp.p_req_w / 1e3,
                sol.p_req_star_w / 1e3,
                sol.sliding_optimal,
                sol.p_ice2_w / 1e3,
                sol.mu,
                s.fuel_kg,
                analytic,
                100.0 * err,
                s.soc_final - s.soc_initial
            ));
            assert!(note.is_none(), "{}", report.join("\n"));
            assert!(err.abs() <= 0.005, "{}", report.join("\n"));
            assert!(
                (s.soc_final - s.soc_initial).abs() <= 0.001 + 1e-12,
                "{}",
                report.join("\n")
            );
        }
        if inp.p_req_w < star {
            assert!(sol.sliding_optimal);
            checked += 1;
        } else {
            assert!(!sol.sliding_optimal, "{}", report.join("\n"));
        }
    }
    println!("{}", report.join("\n"));
    assert_eq!(checked, 3);
}

#[test]
fn pmp_is_charge_sustaining_on_every_built_in_cycle() {
    let d = design("designs/baseline.toml");
    let opt = OptimalParams::default();
    let mut lines = Vec::new();
    for name in cycle::BUILT_IN {
        let c = cycle::built_in(name).unwrap();
        let s = run(&d, &c, "pmp", &opt);
        lines.push(format!(
            "{name}: {:.2} mpg, ΔSOC {:+.5}, {} iterations, unmet {} s, reason {:?}",
            s.mpg.unwrap_or(f64::NAN),
            s.soc_final - s.soc_initial,
            s.control.shooting_iterations.unwrap(),
            s.unmet_demand_s,
            s.control.infeasible_reason
        ));
        if s.unmet_demand_s == 0.0 {
            assert_eq!(s.control.converged, Some(true), "{}", lines.join("\n"));
            assert!(
                (s.soc_final - s.soc_initial).abs() <= 0.001 + 1e-12,
                "{}",
                lines.join("\n")
            );
        } else {
            assert!(
                s.control.infeasible_reason.is_some(),
                "{}",
                lines.join("\n")
            );
        }
    }
    println!("{}", lines.join("\n"));
}

#[test]
fn a_design_that_cannot_follow_the_cycle_says_so() {
    let mut d = Design::baseline();
    d.engine.displacement_l = 1.0;
    d.isa.peak_power_kw = 5.0;
    d.battery.strings = 1;
    let c = cycle::built_in("us06").unwrap();
    for ctrl in ["pmp", "ecms", "dp", "pmp-window"] {
        let s = run(&d, &c, ctrl, &OptimalParams::default());
        assert!(s.unmet_demand_s > 0.0, "{ctrl}");
        let r = s.control.infeasible_reason.clone().unwrap_or_default();
        assert!(r.contains("cannot follow the cycle"), "{ctrl}: {r}");
    }
}

#[test]
fn pmp_window_returns_to_soc0_at_each_window_end() {
    let d = design("designs/baseline.toml");
    let opt = OptimalParams::default();
    for name in ["udds", "hwfet"] {
        let c = cycle::built_in(name).unwrap();
        let mut k = control::build_with(ControllerKind::PmpWindow, &d.rules, &opt).unwrap();
        let r = simulate(&d.vehicle(), &c, k.as_mut(), true);
        let s = &r.summary;
        assert_eq!(
            s.control.converged,
            Some(true),
            "{name}: {:?}",
            s.control.infeasible_reason
        );
        let windows = s.control.windows.unwrap() as usize;
        assert_eq!(windows, (c.duration_s() / 300.0).ceil() as usize);
        // SOC at every window end (t = 300, 600, …, t_f) is SOC(0) within the tolerance.
        for w in 1..=windows {
            let t_end = (300.0 * w as f64).min(c.duration_s());
            let row = r
                .trace
                .iter()
                .find(|row| (row.time_s - t_end).abs() < 1e-9)
                .unwrap();
            assert!(
                (row.soc - 0.7).abs() <= 0.001 + 1e-12,
                "{name} window {w}: SOC {}",
                row.soc
            );
        }
        // Knowing less of the future costs fuel: no better than full-cycle PMP.
        let full = run(&d, &c, "pmp", &opt);
        assert!(
            s.fuel_kg >= full.fuel_kg * (1.0 - 0.002),
            "{name}: window {} vs full {}",
            s.fuel_kg,
            full.fuel_kg
        );
    }
}

#[test]
fn bulk_evaluation_equals_one_by_one() {
    use hevx::eval::cpu::{evaluate_designs, random_designs, DesignRanges};
    let designs = random_designs(6, 11, &DesignRanges::default());
    let cycles = vec![
        cycle::built_in("nycc").unwrap(),
        cycle::built_in("hwfet").unwrap(),
    ];
    let opt = OptimalParams::default();
    let recs = evaluate_designs(&designs, &cycles, ControllerKind::Pmp, &opt).unwrap();
    assert_eq!(recs.len(), 12);
    for r in &recs {
        let s = run(
            &designs[r.design_id],
            &cycles.iter().find(|c| c.name == r.cycle).unwrap().clone(),
            "pmp",
            &opt,
        );
        assert_eq!(r.fuel_kg, s.fuel_kg, "{}", r.design);
        assert_eq!(r.soc_final, s.soc_final);
        assert_eq!(r.lambda0, s.control.lambda0);
        assert_eq!(r.feasible, r.infeasible_reason.is_none());
        if s.control.converged == Some(false) || s.unmet_demand_s > 0.0 {
            assert!(!r.feasible, "{r:?}");
        }
    }
    // An unknown controller is rejected before any work (its name does not parse).
    assert!("magic".parse::<ControllerKind>().is_err());
}

/// The cheap end of the mild-hybrid ranges, where SOC runs into its ceiling: engine 3.2 L, ISA
/// 50 kW, 2 strings, final drive 4.0 on UDDS. Marched with the SOC-dependent co-state alone,
/// `pmp` wastes regeneration at the ceiling and lands 2.55 % above DP; keeping the better
/// charge-sustaining of its two shootings (here the constant co-state's), it is within 0.5 %
/// of DP, charge-sustaining within the tolerance, and says which co-state won.
#[test]
fn pmp_at_the_soc_ceiling_is_within_half_a_percent_of_dp() {
    let mut d = Design::baseline();
    d.engine.displacement_l = 3.2;
    d.isa.peak_power_kw = 50.0;
    d.battery.strings = 2;
    d.driveline.final_drive_ratio = 4.0;
    let opt = OptimalParams::default();
    let c = cycle::built_in("udds").unwrap();
    let dp = run(&d, &c, "dp", &opt);
    let pmp = run(&d, &c, "pmp", &opt);
    let ecms = run(&d, &c, "ecms", &opt);
    let gap = pmp.fuel_kg / dp.fuel_kg - 1.0;
    println!(
        "dp {:.5} kg, pmp {:.5} kg ({:+.3} %, co-state {:?}), ecms {:.5} kg",
        dp.fuel_kg,
        pmp.fuel_kg,
        100.0 * gap,
        pmp.control.costate_model,
        ecms.fuel_kg
    );
    assert_eq!(pmp.control.converged, Some(true));
    assert!((pmp.soc_final - pmp.soc_initial).abs() <= opt.soc_tolerance);
    assert!(gap.abs() <= 0.005, "pmp {:+.3} % from dp", 100.0 * gap);
    assert!(pmp.fuel_kg <= ecms.fuel_kg * (1.0 + 1e-9) || ecms.control.converged != Some(true));
    assert!(pmp.control.costate_model.is_some());
}

/// The standing accuracy check, CI-sized (`hevx validate --against dp` runs the full sample):
/// 3 seeded random sizings over the mild-hybrid ranges on UDDS and HWFET. Every `pmp` result
/// reported as converged is within 0.5 % of min(DP, ECMS), within the SOC tolerance and no
/// worse than a converged `ecms`; no design `ecms` makes charge-sustaining is reported not
/// converged by `pmp`; DP at its default step loses to the better of `pmp` and `ecms` by at
/// most 0.1 %, each result brought to DP's final SOC along the co-state (`docs/validation.md`
/// §3).
#[test]
fn pmp_is_within_half_a_percent_of_dp_and_ecms_on_random_sizings() {
    use hevx::eval::cpu::{random_designs, DesignRanges};
    let designs = random_designs(3, 24, &DesignRanges::default());
    let cycles = vec![
        cycle::built_in("udds").unwrap(),
        cycle::built_in("hwfet").unwrap(),
    ];
    let opt = OptimalParams::default();
    let rows =
        hevx::analysis::validate::optimality_study(&designs, &cycles, &opt, 1, None).unwrap();
    assert_eq!(rows.len(), 6);
    for r in &rows {
        if r.pmp_converged && r.ecms_converged {
            assert!(r.pmp_fuel_kg <= r.ecms_fuel_kg, "{r:?}");
        }
    }
    let summary = hevx::analysis::validate::summarise_optimal(&rows, opt.soc_tolerance);
    for s in &summary {
        println!("{s:?}");
        assert!(s.pmp_converged > 0, "{s:?}");
        assert!(s.pmp_gap_max <= 0.005, "{s:?}");
        assert!(s.dp_above_best_max <= 0.001, "{s:?}");
        assert_eq!(s.converged_beyond_tolerance, 0, "{s:?}");
        assert_eq!(s.ecms_sustaining_pmp_not, 0, "{s:?}");
    }
}

/// A one-string pack with a 54 kW ISA (2.07 L, final drive 4.06; seed 24's eighth random
/// sizing): one step's engine-on/off choice moves SOC by ~0.004, twice the width of the SOC
/// band, so no single co-state meets the band near the optimum. On UDDS the constant co-state's
/// SOC(t_f) jumps from −0.0013 to +0.0026 at one λ0 and the SOC-dependent co-state meets the
/// band 1.7 % above DP by riding the ceiling; on HWFET both shootings end 0.0011 above SOC(0).
/// `pmp` sees its shootings disagree (UDDS) or both just miss (HWFET) and has DP settle the
/// design: converged, within the band, within 0.5 % of DP run on its own, and reported as
/// settled by DP.
#[test]
fn a_pack_whose_steps_outweigh_the_soc_band_is_settled_by_dp() {
    use hevx::eval::cpu::{random_designs, DesignRanges};
    let d = random_designs(8, 24, &DesignRanges::default()).remove(7);
    assert_eq!(d.battery.strings, 1);
    assert!((d.isa.peak_power_kw - 53.63).abs() < 0.01);
    let opt = OptimalParams::default();
    for name in ["udds", "hwfet"] {
        let c = cycle::built_in(name).unwrap();
        let dp = run(&d, &c, "dp", &opt);
        let pmp = run(&d, &c, "pmp", &opt);
        let ecms = run(&d, &c, "ecms", &opt);
        println!(
            "{name}: dp {:.5} kg ({:+.5}), pmp {:.5} kg ({:+.5}, {:?}), ecms {:.5} kg ({:+.5}, {:?})",
            dp.fuel_kg,
            dp.soc_final - dp.soc_initial,
            pmp.fuel_kg,
            pmp.soc_final - pmp.soc_initial,
            pmp.control.costate_model,
            ecms.fuel_kg,
            ecms.soc_final - ecms.soc_initial,
            ecms.control.converged
        );
        assert_eq!(ecms.control.converged, Some(false), "{name}");
        assert_eq!(pmp.control.converged, Some(true), "{name}");
        assert_eq!(pmp.control.infeasible_reason, None, "{name}");
        assert_eq!(pmp.control.costate_model, Some("dp"), "{name}");
        assert!(
            (pmp.soc_final - pmp.soc_initial).abs() <= opt.soc_tolerance,
            "{name}"
        );
        assert!((pmp.fuel_kg / dp.fuel_kg - 1.0).abs() <= 0.005, "{name}");
    }
}
