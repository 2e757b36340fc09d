//! The dynamic model (seed §4.2) against independent references: driveline resonances
//! from the linearised model beside seed Table B.2 and in the simulated trace, steady-state
//! agreement with the quasi-static model (fuel on UDDS/HWFET, 0–60 mph by an independent
//! integration), the seed's qualitative hard-acceleration findings, results unchanged when the
//! integrator step is halved, the structure of seed Table 5.2, the CLI's outputs and its errors.
//! (The weighting filters, RMS/VDV/MTVV and the eigenvalue solver are tested in their modules.)

use hevx::cli::drive::{run, DriveArgs};
use hevx::control;
use hevx::control::ControllerKind;
use hevx::cycle;
use hevx::design::Design;
use hevx::dynamic::linear::{driveline_modes, operating_point, resonance_range, resonance_sweep};
use hevx::dynamic::manoeuvre::Scenario;
use hevx::dynamic::metrics::Weighting;
use hevx::dynamic::sim::{drive, DriveOptions, DriveResult, DynTraceRow};
use hevx::dynamic::table::{rate_limit_table, SEED_TABLE_B2};
use hevx::dynamic::torque_converter::TcMode;
use hevx::dynamic::{DynVehicle, DynamicParams};
use hevx::eval::sim::simulate;
use hevx::model::battery::battery_power_limits;
use hevx::model::cvt::cvt_secondary_torque;
use hevx::model::engine::engine_max_torque;
use hevx::model::final_drive::final_drive_output_torque;
use hevx::model::isa::isa_torque_limits;
use hevx::model::road::road_resistance_force;
use hevx::model::torque_converter::torque_converter_open_torques;
use hevx::model::Vehicle;
use hevx::units::{mph_to_mps, rpm_to_radps};
use polars::prelude::SerReader;

fn hard_accel(params: &DynamicParams, keep_trace: bool) -> DriveResult {
    let opts = DriveOptions {
        keep_trace,
        ..DriveOptions::default()
    };
    drive(
        &Design::baseline(),
        params,
        &Scenario::manoeuvre("hard-accel").unwrap(),
        &opts,
    )
    .unwrap()
}

/// Two-inertia natural frequency of the locked driveline from the model's equations by hand:
/// the upstream inertia reflected to the driveshaft through the CVT and final drive in the
/// driving direction, J_ds = r_fd²·η_fd·(J3 + η_cvt·J_up·r²), against the vehicle M·R².
fn two_inertia_hz(ratio: f64, j_up: f64) -> f64 {
    let p = DynamicParams::default();
    let (j3, k) = (p.cvt.secondary_inertia_kg_m2, p.driveshaft.stiffness_nm_rad);
    let j_ds = 3.7 * 3.7 * 0.95 * (j3 + 0.85 * j_up * ratio * ratio);
    let j_v = 1450.0 * 0.31 * 0.31;
    (k * (1.0 / j_ds + 1.0 / j_v)).sqrt() / (2.0 * std::f64::consts::PI)
}

#[test]
fn resonances_locked_and_open_beside_table_b2() {
    let p = DynamicParams::default();
    let v = DynVehicle::new(&Design::baseline(), &p);
    let w = rpm_to_radps(2000.0);
    let (j1, j2) = (p.engine.crank_inertia_kg_m2, p.cvt.primary_inertia_kg_m2);
    let locked = resonance_sweep(&v, TcMode::Locked, 18, w).unwrap();
    for row in &locked {
        assert_eq!(
            row.modes.len(),
            1,
            "one driveline mode at r {}",
            row.cvt_ratio
        );
        let m = row.modes[0];
        let hand = two_inertia_hz(row.cvt_ratio, j1 + j2);
        assert!(
            (m.natural_freq_hz / hand - 1.0).abs() < 0.02,
            "locked r {:.3}: eigenvalue {:.3} Hz vs two-inertia {hand:.3} Hz",
            row.cvt_ratio,
            m.natural_freq_hz
        );
        assert!(m.damping_ratio > 0.0 && m.damping_ratio < 0.3);
    }
    let open = resonance_sweep(&v, TcMode::Open, 18, w).unwrap();
    for row in &open {
        let m = row.modes[0];
        // The open converter couples the crankshaft only loosely: the frequency lies between
        // the turbine side alone and everything coupled.
        let hi = two_inertia_hz(row.cvt_ratio, j2);
        let lo = two_inertia_hz(row.cvt_ratio, j1 + j2);
        assert!(
            m.natural_freq_hz > lo && m.natural_freq_hz < hi * 1.01,
            "open r {:.3}: {:.3} Hz not in ({lo:.3}, {hi:.3})",
            row.cvt_ratio,
            m.natural_freq_hz
        );
    }
    let (l0, l1) = resonance_range(&locked).unwrap();
    let (o0, o1) = resonance_range(&open).unwrap();
    println!(
        "resonances: TC locked {l0:.2}–{l1:.2} Hz (seed {:.2}–{:.2}); open {o0:.2}–{o1:.2} Hz \
         (seed {:.2}–{:.2})",
        SEED_TABLE_B2[0].0, SEED_TABLE_B2[0].1, SEED_TABLE_B2[1].0, SEED_TABLE_B2[1].1
    );
    // Beside the seed: each end within 0.6 Hz of Table B.2.
    for (ours, seed) in [(l0, 2.45), (l1, 7.46), (o0, 3.90), (o1, 8.51)] {
        assert!((ours - seed).abs() < 0.6, "{ours} vs seed {seed}");
    }
}

/// Zero crossings of `x` on rows with time in [t0, t1]: the mean frequency between the first
/// and the last, Hz.
fn crossing_frequency(rows: &[DynTraceRow], x: fn(&DynTraceRow) -> f64, t0: f64, t1: f64) -> f64 {
    let r: Vec<&DynTraceRow> = rows
        .iter()
        .filter(|r| r.time_s >= t0 && r.time_s <= t1)
        .collect();
    let mut times = Vec::new();
    for k in 1..r.len() {
        let (a, b) = (x(r[k - 1]), x(r[k]));
        if a * b < 0.0 {
            times.push(r[k - 1].time_s + a / (a - b) * (r[k].time_s - r[k - 1].time_s));
        }
    }
    assert!(times.len() >= 4, "only {} crossings", times.len());
    (times.len() - 1) as f64 / (2.0 * (times[times.len() - 1] - times[0]))
}

#[test]
fn hard_acceleration_reproduces_the_seed_findings() {
    let p = DynamicParams::default();
    let r = hard_accel(&p, true);
    let s = &r.summary;
    println!(
        "hard acceleration: 0–60 {:.2} s (seed 8.71), top speed {:.1} mph (seed 101), stopping \
         {:.1} m (seed 172.8), 60–0 {:.1} m, peak {:.2} g / {:.2} g (seed 0.8 / 0.65), mpg {:.2} \
         (seed 9.80), VDV 1–32 Hz {:.2} (seed 1.97), RMS 1–32 Hz {:.3} (seed 0.144), Wd VDV {:.2} \
         RMS {:.3}",
        s.accel_0_60_s.unwrap(),
        s.top_speed_mph,
        s.stopping_distance_m.unwrap(),
        s.stopping_60_0_m.unwrap(),
        s.accel_peak_g,
        s.decel_peak_g,
        s.mpg.unwrap(),
        s.band_pass.vdv_m_s1_75,
        s.band_pass.rms_m_s2,
        s.wd.vdv_m_s1_75,
        s.wd.rms_m_s2,
    );
    // The ISA is cut at a quarter mile.
    let t_cut = s.isa_cut_time_s.unwrap();
    let rows = &r.trace;
    let at_cut = rows.iter().find(|r| r.time_s >= t_cut).unwrap();
    assert!((at_cut.distance_m - 402.336).abs() < 1.0);
    // Oscillation after the cut: the frequency of the (band-passed) acceleration's zero
    // crossings agrees with the eigenvalue of the linearised model at that operating point.
    let f_trace = crossing_frequency(rows, |r| r.accel_bp_m_s2, t_cut + 0.05, t_cut + 1.2);
    let v = DynVehicle::new(&Design::baseline(), &p);
    let op = operating_point(
        &v,
        TcMode::Locked,
        at_cut.cvt_ratio,
        at_cut.crank_speed_radps,
    );
    let f_eig = driveline_modes(&v, &op).unwrap()[0].freq_hz;
    println!("after the ISA cut at {t_cut:.2} s: trace {f_trace:.2} Hz, eigenvalue {f_eig:.2} Hz");
    assert!((f_trace / f_eig - 1.0).abs() < 0.08, "{f_trace} vs {f_eig}");
    // The seed: oscillations below 5 Hz after the ISA is cut.
    assert!(f_trace < 5.0, "{f_trace}");
    // The seed: delays under 100 ms, propagating from the engine side. The ISA answers the
    // full-pedal request within its 10 ms time constant; the engine, cranked by the ISA, fires
    // and its torque turns positive only after the ETB lag and the production delay.
    let first = |f: &dyn Fn(&DynTraceRow) -> bool| rows.iter().find(|r| f(r)).unwrap().time_s;
    let t_pedal = first(&|r| r.pedal > 0.5);
    let t_isa = first(&|r| r.isa_torque_nm > 50.0);
    let t_fire = first(&|r| r.engine_running);
    let t_engine = first(&|r| r.engine_running && r.engine_torque_nm > 0.0);
    let peak = rows
        .iter()
        .filter(|r| r.time_s < 5.0)
        .map(|r| r.accel_m_s2)
        .fold(0.0, f64::max);
    let t_accel = first(&|r| r.accel_m_s2 > 0.1 * peak);
    println!(
        "launch: pedal {t_pedal:.3} s, ISA > 50 N·m {t_isa:.3} s, engine fires {t_fire:.3} s, \
         engine torque > 0 {t_engine:.3} s, acceleration > 10 % of peak {t_accel:.3} s"
    );
    assert!(t_isa - t_pedal <= 0.03, "ISA lag {}", t_isa - t_pedal);
    assert!(
        t_fire - t_pedal < 0.1,
        "the ISA cranks the engine in under 100 ms"
    );
    let engine_lag = t_engine - t_fire;
    assert!(
        engine_lag > 0.03 && engine_lag < 0.1,
        "engine torque lag {engine_lag}"
    );
    // The vehicle follows within 150 ms (the converter has to be spun up first).
    assert!(
        t_accel - t_pedal < 0.15,
        "vehicle delay {}",
        t_accel - t_pedal
    );
    // Braking: the brake pedal's first 10 ms bring jerk beyond 50 m/s³ (seed: > 50 m/s³ for
    // under 50 ms) and the deceleration stays within the friction brakes plus regeneration.
    assert!(s.jerk_min_m_s3 < -50.0 && (s.jerk_min_time_s - 100.0).abs() < 0.1);
    assert!(
        s.decel_peak_g > -0.8 && s.decel_peak_g < -0.6,
        "{}",
        s.decel_peak_g
    );
}

/// 0–60 mph of the quasi-static tractive-force envelope (`docs/model.md` §8, without the traction
/// limit, which the dynamic model does not have either): m·dv/dt = F_max(v) − F_road(v) with
/// explicit Euler at 10 ms, F_max the engine's full load plus the ISA's maximum at the best of
/// 200 CVT ratios, through the open converter (pump speed solved by bisection) below the
/// lockup speed.
fn quasi_static_0_60(v: &Vehicle) -> f64 {
    let e = &v.engine;
    let (p_lo, p_hi) = battery_power_limits(&v.battery, v.battery.soc_initial);
    let crank = |w: f64| {
        engine_max_torque(e, w.clamp(e.omega_idle, e.omega_max))
            + isa_torque_limits(&v.isa, w, p_lo, p_hi).1
    };
    let f_max = |speed: f64| {
        let mut best = 0.0_f64;
        for i in 0..200 {
            let r = 0.42 + (2.15 - 0.42) * f64::from(i) / 199.0;
            let w_t = r * 3.7 * speed / 0.31;
            let w_lock = w_t + v.torque_converter.slip_radps;
            if w_lock > e.omega_max {
                continue;
            }
            let t_t = if w_lock >= e.omega_idle {
                crank(w_lock).min(350.0)
            } else {
                let (mut lo, mut hi) = (e.omega_idle.max(w_t), e.omega_max);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    let (tp, _, _) = torque_converter_open_torques(&v.torque_converter, mid, w_t);
                    if tp > crank(mid) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                torque_converter_open_torques(&v.torque_converter, lo, w_t).1
            };
            let t_w =
                final_drive_output_torque(&v.final_drive, cvt_secondary_torque(&v.cvt, r, t_t));
            best = best.max(t_w / 0.31);
        }
        best
    };
    let (mut t, mut speed, dt) = (0.0, 0.0, 0.01);
    while speed < mph_to_mps(60.0) {
        let a = (f_max(speed) - road_resistance_force(&v.road, speed, 0.0)) / v.road.mass_kg;
        speed += a * dt;
        t += dt;
    }
    t
}

#[test]
fn zero_to_sixty_agrees_with_the_quasi_static_envelope() {
    let qs = quasi_static_0_60(&Design::baseline().vehicle());
    let p = DynamicParams::default();
    let dynamic = hard_accel(&p, false).summary.accel_0_60_s.unwrap();
    // The quasi-static model neglects the rotational inertias (`docs/model.md` §2); the dynamic one
    // spins the crankshaft, turbine and pulleys up with the car. With those inertias a tenth of
    // the seed's the two envelopes must agree within 5 %.
    let mut light = p.clone();
    light.engine.crank_inertia_kg_m2 /= 10.0;
    light.cvt.primary_inertia_kg_m2 /= 10.0;
    light.cvt.secondary_inertia_kg_m2 /= 10.0;
    let dynamic_light = hard_accel(&light, false).summary.accel_0_60_s.unwrap();
    println!(
        "0–60 mph: quasi-static envelope {qs:.2} s; dynamic {dynamic:.2} s ({:+.1} %), with a          tenth of the rotational inertia {dynamic_light:.2} s ({:+.1} %); seed 8.71 s",
        100.0 * (dynamic / qs - 1.0),
        100.0 * (dynamic_light / qs - 1.0)
    );
    assert!(
        (dynamic_light / qs - 1.0).abs() < 0.05,
        "{dynamic_light} vs {qs}"
    );
    // The inertias slow the real vehicle by some per cent, never speed it up.
    assert!(
        dynamic > dynamic_light && dynamic / qs - 1.0 < 0.10,
        "{dynamic} vs {qs}"
    );
    // The quasi-static model's own 0–60 metric (`hevx perf`, `docs/model.md` §8: the same envelope
    // with the front-axle traction limit, which the dynamic model, like the seed's, does not
    // have) agrees with the dynamic model within 5 % with the seed's inertias.
    let perf = hevx::eval::perf::performance(
        &Design::baseline().vehicle(),
        &hevx::eval::perf::PerfParams::default(),
    );
    let metric = perf.accel_0_60_s.unwrap();
    println!(
        "0–60 mph: hevx perf {metric:.2} s; dynamic {dynamic:.2} s ({:+.1} %)",
        100.0 * (dynamic / metric - 1.0)
    );
    assert!(
        (dynamic / metric - 1.0).abs() < 0.05,
        "{dynamic} vs {metric}"
    );
}

#[test]
fn fuel_agrees_with_the_quasi_static_model_on_udds_and_hwfet() {
    let d = Design::baseline();
    let p = DynamicParams::default();
    for name in ["udds", "hwfet"] {
        let c = cycle::built_in(name).unwrap();
        let mut ctrl = control::build(ControllerKind::Rules, &d.rules).unwrap();
        let qs = simulate(&d.vehicle(), &c, ctrl.as_mut(), false).summary;
        let dy = drive(
            &d,
            &p,
            &Scenario::cycle(c.clone()),
            &DriveOptions::default(),
        )
        .unwrap()
        .summary;
        let ratio = dy.fuel_soc_corrected_kg / qs.fuel_soc_corrected_kg;
        println!(
            "{name}: SOC-corrected fuel quasi-static {:.4} kg, dynamic {:.4} kg ({:+.2} %); raw \
             {:.4} / {:.4} kg; SOC end {:.4} / {:.4}; speed error rms {:.3} m/s, max {:.3} m/s",
            qs.fuel_soc_corrected_kg,
            dy.fuel_soc_corrected_kg,
            100.0 * (ratio - 1.0),
            qs.fuel_kg,
            dy.fuel_kg,
            qs.soc_final,
            dy.soc_final,
            dy.speed_error_rms_mps,
            dy.speed_error_max_mps
        );
        assert!((ratio - 1.0).abs() < 0.02, "{name}: {ratio}");
        // The driver follows the cycle: the distances agree to 0.2 %.
        assert!((dy.distance_m / (qs.distance_km * 1e3) - 1.0).abs() < 2e-3);
        assert!(dy.speed_error_max_mps < 1.0);
    }
}

#[test]
fn halving_the_integrator_step_changes_nothing() {
    let mut fine = DynamicParams::default();
    fine.integrator.step_s = 0.0005;
    let a = hard_accel(&DynamicParams::default(), false).summary;
    let b = hard_accel(&fine, false).summary;
    let pairs = [
        (
            "0-60 s",
            a.accel_0_60_s.unwrap(),
            b.accel_0_60_s.unwrap(),
            0.002,
        ),
        ("top speed", a.top_speed_mps, b.top_speed_mps, 0.001),
        (
            "stopping m",
            a.stopping_distance_m.unwrap(),
            b.stopping_distance_m.unwrap(),
            0.002,
        ),
        ("fuel kg", a.fuel_kg, b.fuel_kg, 0.002),
        ("SOC end", a.soc_final, b.soc_final, 0.001),
        ("peak accel", a.accel_peak_m_s2, b.accel_peak_m_s2, 0.01),
        ("peak decel", a.decel_peak_m_s2, b.decel_peak_m_s2, 0.01),
        ("VDV Wd", a.wd.vdv_m_s1_75, b.wd.vdv_m_s1_75, 0.01),
        ("RMS Wd", a.wd.rms_m_s2, b.wd.rms_m_s2, 0.01),
        (
            "VDV 1-32 Hz",
            a.band_pass.vdv_m_s1_75,
            b.band_pass.vdv_m_s1_75,
            0.01,
        ),
        (
            "RMS 1-32 Hz",
            a.band_pass.rms_m_s2,
            b.band_pass.rms_m_s2,
            0.01,
        ),
        ("MTVV Wd", a.wd.mtvv_m_s2, b.wd.mtvv_m_s2, 0.01),
    ];
    for (name, x, y, tol) in pairs {
        println!("{name}: 1 ms {x:.5}, 0.5 ms {y:.5}");
        assert!((x / y - 1.0).abs() < tol, "{name}: {x} vs {y}");
    }
}

#[test]
fn table_5_2_reproduces_the_seed_directions() {
    let rows = rate_limit_table(
        &Design::baseline(),
        &DynamicParams::default(),
        ControllerKind::Rules,
        Weighting::BandPass,
    )
    .unwrap();
    let get = |name: &str| &rows.iter().find(|r| r.row == name).unwrap().summary;
    for r in &rows {
        let s = &r.summary;
        println!(
            "{:<18} mpg {:6.2} 0-60 {:5.2} s top {:6.2} mph brake {:6.1} m acc {:5.2}/{:5.2} VDV \
             {:.2} RMS {:.3} jerk {:.0}/{:.0}",
            r.row,
            s.mpg.unwrap(),
            s.accel_0_60_s.unwrap_or(f64::NAN),
            s.top_speed_mph,
            s.stopping_distance_m.unwrap_or(f64::NAN),
            s.accel_peak_m_s2,
            s.decel_peak_m_s2,
            s.vdv_m_s1_75,
            s.rms_m_s2,
            s.jerk_max_m_s3,
            s.jerk_min_m_s3
        );
    }
    let base = get("baseline");
    let t = |s: &hevx::dynamic::DriveSummary| s.accel_0_60_s.unwrap();
    let stop = |s: &hevx::dynamic::DriveSummary| s.stopping_distance_m.unwrap();
    // Limiting the rise of air flow or ISA torque slows the launch, air more than the ISA.
    assert!(t(get("air upper 0.01")) > t(base) * 1.2);
    assert!(t(get("isa upper 50")) > t(base) * 1.03);
    assert!(t(get("air upper 0.01")) > t(get("isa upper 50")));
    // ... and softens the launch's peak acceleration.
    assert!(get("air upper 0.01").accel_peak_m_s2 < base.accel_peak_m_s2);
    // The brake's rise rate governs the stopping distance; a slow engine torque cut lengthens it.
    assert!(stop(get("brake upper 50")) > stop(base) * 1.5);
    assert!(stop(get("air lower -0.01")) > stop(base) * 1.1);
    assert!(get("brake upper 50").decel_peak_m_s2 > base.decel_peak_m_s2 + 1.0);
    // Limits on how fast torque may be removed leave the launch alone.
    for row in ["air lower -0.01", "isa lower -50", "brake lower -50"] {
        assert!((t(get(row)) / t(base) - 1.0).abs() < 0.01, "{row}");
    }
    // The seed's "promising" combination gives a gentler ride than the baseline.
    assert!(get("promising (5.3)").vdv_m_s1_75 < base.vdv_m_s1_75);
}

fn args(extra: &[(&str, &str)]) -> DriveArgs {
    let mut a = DriveArgs {
        design: format!("{}/designs/baseline.toml", env!("CARGO_MANIFEST_DIR")).into(),
        manoeuvre: Some("tip-in".into()),
        cycle: None,
        controller: ControllerKind::Rules,
        limits: Vec::new(),
        weighting: "wd".into(),
        step_s: None,
        json: true,
        trace: None,
        plot: None,
    };
    for (k, v) in extra {
        match *k {
            "manoeuvre" => a.manoeuvre = Some(v.to_string()),
            "limit" => a.limits.push(v.to_string()),
            "weighting" => a.weighting = v.to_string(),
            "controller" => a.controller = v.parse().unwrap(),
            _ => unreachable!(),
        }
    }
    a
}

#[test]
fn bad_input_names_the_key_and_value() {
    let err = |a: DriveArgs| format!("{:#}", run(a).unwrap_err());
    let e = err(args(&[("manoeuvre", "launch")]));
    assert!(
        e.contains("unknown manoeuvre `launch`") && e.contains("hard-accel"),
        "{e}"
    );
    let e = err(args(&[("limit", "air_rate_max_kg_s2")]));
    assert!(e.contains("malformed limit `air_rate_max_kg_s2`"), "{e}");
    let e = err(args(&[("limit", "airflow=0.1")]));
    assert!(
        e.contains("unknown limit `airflow`") && e.contains("0.1"),
        "{e}"
    );
    let e = err(args(&[("limit", "isa_rate_max_nm_s=-50")]));
    assert!(e.contains("isa_rate_max_nm_s") && e.contains("-50"), "{e}");
    let e = err(args(&[("limit", "brake_rate_min_nm_s=50")]));
    assert!(e.contains("brake_rate_min_nm_s") && e.contains("50"), "{e}");
    let e = err(args(&[("weighting", "iso")]));
    assert!(e.contains("unknown weighting `iso`"), "{e}");
    let e = err(args(&[("controller", "pmp")]));
    assert!(e.contains("pmp") && e.contains("engine-only, rules"), "{e}");
}

#[test]
fn trace_plot_and_tip_in() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = args(&[("limit", "isa_rate_max_nm_s=100")]);
    let trace = dir.path().join("tip.parquet");
    let plot = dir.path().join("tip.svg");
    a.trace = Some(trace.clone());
    a.plot = Some(plot.clone());
    run(a).unwrap();
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert_eq!(svg.matches("<svg").count(), 1, "one document");
    // Three panels: speed, acceleration and jerk, each with its title.
    for title in ["vehicle acceleration", "vehicle jerk", "speed, mph"] {
        assert!(svg.contains(title), "{title}");
    }
    let df = polars::prelude::ParquetReader::new(std::fs::File::open(&trace).unwrap())
        .finish()
        .unwrap();
    // 40 s at 10 ms.
    assert_eq!(df.height(), 4000);
    for col in [
        "time_s",
        "accel_m_s2",
        "jerk_m_s3",
        "accel_wd_m_s2",
        "tc_mode",
        "soc",
    ] {
        assert!(df.column(col).is_ok(), "{col}");
    }
    // The tip-in metrics of the same run.
    let s = drive(
        &Design::baseline(),
        &DynamicParams::default(),
        &Scenario::manoeuvre("tip-in").unwrap(),
        &DriveOptions::default(),
    )
    .unwrap()
    .summary;
    let tip = s.tip_in.unwrap();
    println!("tip-in: {tip:?}");
    assert!(tip.delay_s > 0.0 && tip.delay_s < 0.2 && tip.accel_rise_m_s2 > 0.5);
}

#[test]
fn command_line_arguments_parse() {
    use clap::Parser;
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        drive: DriveArgs,
    }
    let c = Cli::try_parse_from([
        "drive",
        "--design",
        "d.toml",
        "--cycle",
        "udds",
        "--limit",
        "air_rate_max_kg_s2=0.05",
        "--limit",
        "isa_rate_min_nm_s=-50",
        "--json",
    ])
    .unwrap()
    .drive;
    assert_eq!(c.cycle.as_deref(), Some("udds"));
    assert_eq!(c.limits.len(), 2);
    assert!(c.json && c.manoeuvre.is_none());
    // Exactly one of --manoeuvre and --cycle.
    assert!(Cli::try_parse_from(["drive", "--design", "d.toml"]).is_err());
    assert!(Cli::try_parse_from([
        "drive",
        "--design",
        "d.toml",
        "--cycle",
        "udds",
        "--manoeuvre",
        "tip-in"
    ])
    .is_err());
}

/// ECMS in the dynamic model: the quasi-static co-state, adapted until the run is
/// charge-sustaining, burns less than the rule-based controller in the same model and lands
/// near the quasi-static optimum (which charges nothing for engine starts).
#[test]
fn ecms_in_the_dynamic_model_is_charge_sustaining_and_beats_rules() {
    use hevx::control::OptimalParams;
    use hevx::dynamic::ecms::drive_ecms;
    let design = Design::baseline();
    let p = DynamicParams::default();
    let cycle = cycle::resolve("hwfet").unwrap();
    let scenario = Scenario::cycle(cycle.clone());
    let opt = OptimalParams::default();
    let opts = DriveOptions {
        controller: ControllerKind::Ecms,
        ..DriveOptions::default()
    };
    let (r, c) = drive_ecms(&design, &p, &scenario, &opts, &opt).unwrap();
    let s = &r.summary;
    assert!(c.charge_sustaining, "{c:?}");
    assert!(
        (s.soc_final - s.soc_initial).abs() <= opt.soc_tolerance,
        "{c:?}"
    );
    assert!(c.runs >= 1 && c.runs <= hevx::dynamic::ecms::MAX_RUNS);
    assert_eq!(c.adapted, c.lambda != c.lambda_quasi_static);
    let rules = drive(
        &design,
        &p,
        &scenario,
        &DriveOptions {
            controller: ControllerKind::Rules,
            ..DriveOptions::default()
        },
    )
    .unwrap()
    .summary;
    assert!(
        s.fuel_soc_corrected_kg < rules.fuel_soc_corrected_kg,
        "ecms {} kg, rules {} kg",
        s.fuel_soc_corrected_kg,
        rules.fuel_soc_corrected_kg
    );
    let qs = simulate(
        &design.vehicle(),
        &cycle,
        control::build(ControllerKind::Pmp, &design.rules)
            .unwrap()
            .as_mut(),
        false,
    );
    let gap = s.fuel_soc_corrected_kg / qs.summary.fuel_soc_corrected_kg - 1.0;
    println!(
        "HWFET: dynamic ecms {:.4} kg ({} runs, λ {:.5} → {:.5} kg), quasi-static pmp {:.4} kg: {:+.2} %",
        s.fuel_soc_corrected_kg,
        c.runs,
        c.lambda_quasi_static,
        c.lambda,
        qs.summary.fuel_soc_corrected_kg,
        100.0 * gap
    );
    assert!(gap > 0.0 && gap < 0.05, "{gap}");
}

/// A run the model cannot make physical is refused, never reported: under an ISA-torque lower
/// rate limit of −50 N·m/s the rule-based controller on UDDS drains the baseline's pack past
/// empty (the ISA keeps motoring for seconds after each request to stop).
#[test]
fn a_run_that_empties_the_pack_is_an_error_not_a_number() {
    let design = Design::baseline();
    let p = DynamicParams::default();
    let scenario = Scenario::cycle(cycle::resolve("udds").unwrap());
    let mut limits = hevx::dynamic::supervisor::RateLimits::default();
    limits.set("isa_rate_min_nm_s", -50.0).unwrap();
    let opts = DriveOptions {
        limits,
        ..DriveOptions::default()
    };
    let e = drive(&design, &p, &scenario, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("beyond empty") && e.contains("isa_rate_min_nm_s=-50"),
        "{e}"
    );
    // Without the limit the same run stays inside the pack.
    let ok = drive(&design, &p, &scenario, &DriveOptions::default()).unwrap();
    assert!((0.0..=1.0).contains(&ok.summary.soc_final));
}
