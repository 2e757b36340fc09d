//! The brake-blending limit β (`[isa] brake_blend_limit`, `docs/model.md` §5): the friction
//! brakes take (1 − β) of a braking step's demand at the wheels, by hand; and on UDDS, as β
//! falls, fuel and friction-brake energy rise on the CPU reference, with the GPU sweep giving
//! the CPU reference's fuel and verdicts.

use hevx::control::{self, ControllerKind, OptimalParams};
use hevx::cycle;
use hevx::design::Design;
use hevx::eval::cpu::evaluate_designs;
use hevx::eval::gpu::GpuSweep;
use hevx::eval::sim::simulate;
use hevx::model::vehicle::{vehicle_demand, vehicle_step, Decision};

/// The baseline at the seed's 1450 kg test mass with brake-blending limit `beta`.
fn design(beta: f64) -> Design {
    let mut d = Design::baseline();
    d.vehicle.mass_kg = Some(1450.0);
    d.isa.brake_blend_limit = beta;
    d
}

/// One second from 20 to 19.5 m/s on the flat, the engine off: a braking demand the ISA can
/// take whole (about 8.7 kW). By hand: F_tr = m·a + ½ρC_dA·v̄² + m·g·C_r
/// = 1450·(−0.5) + 0.5·1.2·0.30·2.0·19.75² + 1450·9.81·0.010 = −442.3325 N, so the wheels ask
/// T_w = F_tr·R_wh = −137.123 N·m and the friction brakes must take (1 − β)·T_w, which over the
/// second is (1 − β)·|F_tr|·v̄ = (1 − β)·8736.07 J.
#[test]
fn friction_brakes_take_the_share_regeneration_may_not() {
    let c = cycle::from_csv_str(
        "time_s,speed_mps\n0,20\n1,19.5\n",
        std::path::Path::new("decel.csv"),
    )
    .unwrap();
    let step = c.steps()[0];
    let f_tr = 1450.0 * -0.5 + 0.5 * 1.2 * 0.30 * 2.0 * 19.75f64.powi(2) + 1450.0 * 9.81 * 0.010;
    assert!((f_tr - -442.3325).abs() < 1e-9);
    let t_w = f_tr * 0.31;
    for beta in [1.0, 0.75, 0.5, 0.25, 0.0] {
        let v = design(beta).vehicle();
        let d = vehicle_demand(&v, &step);
        assert!((d.torque_wheel - t_w).abs() < 1e-9, "{}", d.torque_wheel);
        let off = Decision {
            ratio: v.cvt.ratio_max,
            engine_on: false,
            engine_torque: 0.0,
            isa_charge: true,
            isa_discharge: true,
        };
        let o = vehicle_step(&v, &d, 0.65, &off);
        assert!(o.feasible);
        assert!(o.torque_unmet == 0.0);
        let want = (1.0 - beta) * t_w;
        assert!(
            (o.torque_brake - want).abs() < 1e-9 * t_w.abs(),
            "β = {beta}: friction brake {} N·m, by hand {want}",
            o.torque_brake
        );
        // The step's friction-brake energy, as the simulation sums it.
        let e = -o.torque_brake * d.omega_wheel * d.dt_s;
        let by_hand = (1.0 - beta) * 442.3325 * 19.75;
        assert!(
            (e - by_hand).abs() < 1e-6,
            "β = {beta}: {e} J vs {by_hand} J"
        );
        // The ISA regenerates the rest, and nothing at β = 0.
        if beta == 0.0 {
            assert_eq!(o.torque_isa, 0.0);
        } else {
            assert!(o.torque_isa < 0.0, "β = {beta}: ISA {} N·m", o.torque_isa);
        }
    }
}

#[test]
fn less_blending_costs_fuel_on_udds_on_both_backends() {
    let opt = OptimalParams::default();
    let udds = cycle::built_in("udds").unwrap();
    let betas = [1.0, 0.5, 0.0];
    let designs: Vec<Design> = betas.iter().map(|&b| design(b)).collect();
    let cpu = evaluate_designs(
        &designs,
        std::slice::from_ref(&udds),
        ControllerKind::Pmp,
        &opt,
    )
    .unwrap();
    let mut brake_kwh = Vec::new();
    for d in &designs {
        let mut k = control::build_with(ControllerKind::Pmp, &d.rules, &opt).unwrap();
        let s = simulate(&d.vehicle(), &udds, k.as_mut(), false).summary;
        brake_kwh.push(s.friction_brake_energy_kwh);
    }
    for (r, b) in cpu.iter().zip(&betas) {
        assert!(r.feasible, "β = {b}: {:?}", r.infeasible_reason);
    }
    // Each step down in β throws braking energy at the friction brakes and costs fuel.
    for i in 1..betas.len() {
        assert!(
            cpu[i].fuel_kg > cpu[i - 1].fuel_kg * 1.01,
            "fuel at β = {} ({}) not above β = {} ({})",
            betas[i],
            cpu[i].fuel_kg,
            betas[i - 1],
            cpu[i - 1].fuel_kg
        );
        assert!(
            brake_kwh[i] > brake_kwh[i - 1] + 0.05,
            "friction-brake energy {brake_kwh:?} kWh does not rise as β falls"
        );
    }
    let Some(ctx) = hevx::gpu::test_context() else {
        return;
    };
    let gpu = GpuSweep::new(ctx)
        .unwrap()
        .evaluate(&designs, std::slice::from_ref(&udds), &opt)
        .unwrap();
    for ((g, c), b) in gpu.iter().zip(&cpu).zip(&betas) {
        assert_eq!(g.feasible, c.feasible, "β = {b}");
        let rel = (g.fuel_kg / c.fuel_kg - 1.0).abs();
        assert!(
            rel < 5e-4,
            "β = {b}: GPU {} kg vs CPU {} kg",
            g.fuel_kg,
            c.fuel_kg
        );
    }
}

#[test]
fn a_limit_outside_zero_to_one_is_refused_naming_the_key() {
    for bad in ["1.5", "-0.1", "nan"] {
        let text = format!("[isa]\nbrake_blend_limit = {bad}\n");
        let e = Design::from_toml_str(&text, std::path::Path::new("d.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("d.toml") && e.contains("isa.brake_blend_limit"),
            "{bad}: {e}"
        );
    }
}
