//! Performance metrics (`docs/model.md` §8, seed §3.3) against values worked out independently: hand
//! force balances with the baseline's numbers, closed forms against bisection, the time
//! integration against a quadrature in speed, and bounds from the envelope's extremes.
//! `cargo test --release --test perf -- --nocapture` prints the baseline's metrics.

use hevx::design::Design;
use hevx::eval::perf::{
    accel_time, max_drive_force, max_tractive_force, performance, performance_many, PerfMetrics,
    PerfParams,
};
use hevx::model::engine::engine_max_torque;
use hevx::model::Vehicle;
use hevx::units::{mph_to_mps, rpm_to_radps};

const G: f64 = 9.81;
const CR: f64 = 0.010;
/// ½·ρ·C_d·A_f of the baseline body: 0.5·1.2·0.30·2.0.
const AERO: f64 = 0.36;

fn base() -> Vehicle {
    Design::baseline().vehicle()
}

/// Level road load by hand, N.
fn road(m: f64, v: f64) -> f64 {
    AERO * v * v + if v > 0.0 { m * G * CR } else { 0.0 }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn baseline_metrics_beside_the_seed() {
    let v = base();
    let clock = std::time::Instant::now();
    let m = performance(&v, &PerfParams::default());
    println!(
        "performance() of the baseline: {:.1} ms",
        clock.elapsed().as_secs_f64() * 1e3
    );
    let s = |x: Option<f64>| x.map_or("not reached".into(), |t| format!("{t:.2} s"));
    println!(
        "baseline ({:.1} kg): 0-60 mph {} (seed 8.71 s), 30-50 mph {}, 50-70 mph {}, \
         top speed {:.1} mph (seed 101 mph), grade at 55 mph {:.1} %, at launch {:.1} %, \
         tow {:.0} kg, 60-0 mph {:.1} m",
        v.road.mass_kg,
        s(m.accel_0_60_s),
        s(m.accel_30_50_s),
        s(m.accel_50_70_s),
        m.top_speed_mph,
        m.grade_55mph_pct,
        m.grade_launch_pct,
        m.tow_mass_kg,
        m.stop_60_0_m
    );
    // Without the traction limit (μ large), the envelope tests/dynamic.rs integrates by
    // explicit Euler (docs/validation.md §6: 6.69 s).
    let free = PerfParams {
        friction_coefficient: 100.0,
        ..PerfParams::default()
    };
    let t_free = performance(&v, &free).accel_0_60_s.unwrap();
    println!("0-60 mph without the traction limit: {t_free:.2} s");
    let t = m.accel_0_60_s.unwrap();
    assert!(t_free < t);
    // Mid-size references of seed Table 3.3: 0–60 6.3–8 s, 30–50 2.7–3.3 s, 50–70 3–5 s.
    assert!(t > 5.0 && t < 10.0, "{t}");
    assert!(m.accel_30_50_s.unwrap() < m.accel_50_70_s.unwrap());
}

#[test]
fn stop_is_v2_over_2a_without_road_load_and_shorter_with_it() {
    let mut v = base();
    let p = PerfParams {
        brake_decel_mps2: Some(7.0),
        ..PerfParams::default()
    };
    let with_load = performance(&v, &p).stop_60_0_m;
    v.road.aero_n_per_mps2 = 0.0;
    v.road.rolling_resistance = 0.0;
    let pure = performance(&v, &p).stop_60_0_m;
    // (26.8224 m/s)²/(2·7 m/s²) = 51.389 m.
    let hand = 26.8224f64.powi(2) / 14.0;
    assert!((pure - hand).abs() < 1e-6, "{pure} vs {hand}");
    assert!(with_load < pure, "{with_load} vs {pure}");
    // Road load at most 0.36·26.8² + 142.2 = 401 N ≈ 0.28 m/s² more: at least 51.389·7/7.28.
    assert!(with_load > hand * 7.0 / 7.28, "{with_load}");
    // Default: μ·g = 8.829 m/s² on all four wheels, 40.74 m without road load.
    v.road.mass_kg = 1450.0;
    let d = performance(&v, &PerfParams::default()).stop_60_0_m;
    assert!(
        (d - 26.8224f64.powi(2) / (2.0 * 0.9 * G)).abs() < 1e-6,
        "{d}"
    );
}

#[test]
fn top_speed_is_the_hand_power_balance() {
    let v = base();
    let p = PerfParams::default();
    let top = mph_to_mps(performance(&v, &p).top_speed_mph);
    // Hand: the CVT is free to put the crankshaft where T_wot(ω)·(ω − Δω_slip) peaks (the
    // locked converter's turbine runs Δω_slip = 50 rev/min below the crankshaft).
    let slip = rpm_to_radps(50.0);
    let (mut w_best, mut p_best) = (0.0, 0.0);
    for i in 0..=52_500 {
        let w = rpm_to_radps(750.0 + 0.1 * f64::from(i));
        let pw = engine_max_torque(&v.engine, w) * (w - slip);
        if pw > p_best {
            (w_best, p_best) = (w, pw);
        }
    }
    let p_wheel = 0.85 * 0.95 * p_best;
    // η·P = (0.36·v² + m·g·C_r)·v, bisection by hand.
    let (mut a, mut b) = (1.0, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (a + b);
        if p_wheel - road(1450.0, mid) * mid > 0.0 {
            a = mid;
        } else {
            b = mid;
        }
    }
    // The ratio that realises it lies inside the CVT's range: (ω − slip)/(3.7·v/0.31).
    let ratio = (w_best - slip) / (3.7 * a / 0.31);
    println!(
        "top speed {top:.3} m/s, hand {a:.3} m/s at {:.0} rev/min, {:.1} kW, ratio {ratio:.3}",
        w_best * 30.0 / std::f64::consts::PI,
        p_best / 1e3
    );
    assert!((0.42..=2.15).contains(&ratio), "{ratio}");
    assert!(rel(top, a) < 2e-3, "{top} vs {a}");
    // Engine alone: more than the power balance with the ISA's 30 kW would not hold it.
    assert!(road(1450.0, top) * top <= p_wheel * 1.0005);
}

#[test]
fn zero_to_sixty_analytic_quadrature_and_envelope_bounds() {
    // Constant force, no road load: t = m·Δv/F exactly.
    let t = accel_time(1200.0, |_| 4000.0, 0.0, 26.8224, 0.01, 100.0).unwrap();
    assert!((t - 1200.0 * 26.8224 / 4000.0).abs() < 1e-9);
    // Linear drag, F = F0 − k·v: t = (m/k)·ln(F0/(F0 − k·v1)) by hand.
    let (m, f0, k, v1) = (1000.0, 3000.0, 50.0, 30.0);
    let t = accel_time(m, |v| f0 - k * v, 0.0, v1, 0.01, 100.0).unwrap();
    let hand = m / k * (f0 / (f0 - k * v1)).ln();
    assert!((t - hand).abs() < 1e-6, "{t} vs {hand}");

    let v = base();
    let p = PerfParams::default();
    let got = performance(&v, &p);
    let mass = 1450.0;
    // Second method: t = ∫ m/(F_max − F_road) dv, trapezoid on 0.01 m/s in speed.
    let net = |s: f64| max_tractive_force(&v, s, true, &p) - road(mass, s);
    let quad = |a: f64, b: f64| {
        let n = ((b - a) / 0.01).ceil() as usize;
        let h = (b - a) / n as f64;
        (0..n)
            .map(|i| {
                let (x0, x1) = (a + h * i as f64, a + h * (i + 1) as f64);
                0.5 * h * (mass / net(x0.max(1e-9)) + mass / net(x1))
            })
            .sum::<f64>()
    };
    for (lo, hi, t) in [
        (0.0, 60.0, got.accel_0_60_s),
        (30.0, 50.0, got.accel_30_50_s),
        (50.0, 70.0, got.accel_50_70_s),
    ] {
        let (a, b) = (mph_to_mps(lo), mph_to_mps(hi));
        let t = t.unwrap();
        let q = quad(a, b);
        // Bounds from the extremes of the force over the interval.
        let (mut f_min, mut f_max) = (f64::INFINITY, 0.0_f64);
        for i in 0..=1000 {
            let s = a + (b - a) * f64::from(i) / 1000.0;
            f_min = f_min.min(net(s.max(1e-9)));
            f_max = f_max.max(max_tractive_force(&v, s, true, &p));
        }
        let (t_lo, t_hi) = (mass * (b - a) / f_max, mass * (b - a) / f_min);
        println!("{lo}-{hi} mph: {t:.3} s; quadrature {q:.3} s; bounds [{t_lo:.2}, {t_hi:.2}] s");
        assert!(rel(t, q) < 5e-3, "{lo}-{hi}: {t} vs {q}");
        assert!(
            t > t_lo && t < t_hi,
            "{lo}-{hi}: {t} outside [{t_lo}, {t_hi}]"
        );
    }
}

#[test]
fn gradeability_is_the_hand_force_balance() {
    let v = base();
    let p = PerfParams::default();
    let got = performance(&v, &p);
    // Launch: the open converter at stall gives more than the front tyres carry, so the
    // traction limit μ·0.6·m·g·cos θ meets m·g·(sin θ + C_r·cos θ): tan θ = 0.54 − 0.01.
    let cap = 0.9 * 0.6 * 1450.0 * G;
    assert!(max_drive_force(&v, 0.0, true, &p) > cap);
    assert!(
        (got.grade_launch_pct - 53.0).abs() < 1e-6,
        "{}",
        got.grade_launch_pct
    );
    // 55 mph, engine alone: drive-limited; sin θ + C_r·cos θ = (F − 0.36·v²)/(m·g), so
    // θ = asin(k/√(1 + C_r²)) − atan(C_r).
    let s = mph_to_mps(55.0);
    let f = max_tractive_force(&v, s, false, &p);
    assert!(f < cap * 0.9);
    let k = (f - AERO * s * s) / (1450.0 * G);
    let theta = (k / (1.0 + CR * CR).sqrt()).asin() - CR.atan();
    let hand = 100.0 * theta.tan();
    println!(
        "grade at 55 mph {:.4} % (hand {hand:.4} %, F = {f:.1} N)",
        got.grade_55mph_pct
    );
    assert!(
        (got.grade_55mph_pct - hand).abs() < 1e-6,
        "{} vs {hand}",
        got.grade_55mph_pct
    );
    // Seed eq 3.5 is the small-angle form (sin θ ≈ tan θ, cos θ ≈ 1): about 1 point lower at 25 %.
    let eq35 = 100.0 * ((f - AERO * s * s) / (G * 1450.0) - CR);
    assert!(
        eq35 < got.grade_55mph_pct && got.grade_55mph_pct - eq35 < 1.5,
        "{eq35}"
    );
}

#[test]
fn tow_mass_closed_form_matches_bisection() {
    let v = base();
    let p = PerfParams::default();
    let got = performance(&v, &p).tow_mass_kg;
    let s = mph_to_mps(40.0);
    let th = 0.06f64.atan();
    let f = max_tractive_force(&v, s, false, &p);
    // Holds when F ≥ (m + m_t)·g·(sin θ + C_r·cos θ) + 0.36·v² + ½·1.2·1.0·v².
    let holds =
        |mt: f64| f >= (1450.0 + mt) * G * (th.sin() + CR * th.cos()) + AERO * s * s + 0.6 * s * s;
    let (mut a, mut b) = (0.0, 1e5);
    assert!(holds(a) && !holds(b));
    for _ in 0..200 {
        let mid = 0.5 * (a + b);
        if holds(mid) {
            a = mid;
        } else {
            b = mid;
        }
    }
    println!("tow mass {got:.2} kg, bisection {a:.2} kg");
    assert!((got - a).abs() < 1e-6 * a, "{got} vs {a}");
}

#[test]
fn monotone_in_the_sizing() {
    let p = PerfParams::default();
    let run = |f: &dyn Fn(&mut Design)| {
        let mut d = Design::baseline();
        f(&mut d);
        performance(&d.vehicle(), &p)
    };
    let t = |m: &PerfMetrics| m.accel_0_60_s.unwrap();
    let b = run(&|_| {});
    let big = run(&|d| d.engine.displacement_l = 3.0);
    assert!(t(&big) <= t(&b), "{} vs {}", t(&big), t(&b));
    assert!(big.top_speed_mph > b.top_speed_mph && big.tow_mass_kg > b.tow_mass_kg);
    let heavy = run(&|d| d.vehicle.mass_glider_kg += 300.0);
    assert!(t(&heavy) > t(&b), "{} vs {}", t(&heavy), t(&b));
    assert!(heavy.grade_55mph_pct < b.grade_55mph_pct);

    // ISA 0 kW vs 30 kW differ only through the ISA and the mass: the 30 kW vehicle with its
    // ISA removed and its mass set to the conventional one gives the conventional metrics.
    let mut conv_d = Design::baseline();
    conv_d.isa.peak_power_kw = 0.0;
    let conv = conv_d.vehicle();
    let mut stripped = base();
    stripped.isa.peak_power_w = 0.0;
    stripped.road.mass_kg = conv.road.mass_kg;
    assert_eq!(performance(&conv, &p), performance(&stripped, &p));
    let c = performance(&conv, &p);
    println!(
        "conventional ({:.1} kg): 0-60 {:.2} s, hybrid {:.2} s",
        conv.road.mass_kg,
        t(&c),
        t(&b)
    );
    assert!(t(&c) > t(&b));
    // Engine-alone metrics change with the mass only: lighter conventional car climbs more.
    assert!(c.grade_55mph_pct > b.grade_55mph_pct && c.tow_mass_kg > b.tow_mass_kg);
}

#[test]
fn many_equals_one_by_one_and_json_names_the_columns() {
    let mut designs = vec![Design::baseline()];
    for (l, kw) in [(1.2, 0.0), (1.6, 20.0), (3.2, 60.0)] {
        let mut d = Design::baseline();
        d.engine.displacement_l = l;
        d.isa.peak_power_kw = kw;
        designs.push(d);
    }
    let p = PerfParams::default();
    let many = performance_many(&designs, &p);
    for (d, m) in designs.iter().zip(&many) {
        assert_eq!(*m, performance(&d.vehicle(), &p));
    }
    let json = serde_json::to_value(many[0]).unwrap();
    let mut keys: Vec<_> = json.as_object().unwrap().keys().cloned().collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "accel_0_60_s",
            "accel_30_50_s",
            "accel_50_70_s",
            "grade_55mph_pct",
            "grade_launch_pct",
            "stop_60_0_m",
            "top_speed_mph",
            "tow_mass_kg"
        ]
    );
    // Not reached → null: a tiny engine with no ISA cannot reach 70 mph within the time limit
    // when the limit is short.
    let short = PerfParams {
        time_limit_s: 1.0,
        ..PerfParams::default()
    };
    let m = performance(&designs[1].vehicle(), &short);
    assert!(m.accel_0_60_s.is_none());
    let j = serde_json::to_value(m).unwrap();
    assert!(j["accel_0_60_s"].is_null());
}

#[test]
fn perf_cli_prints_table_and_json() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/baseline.toml");
    hevx::cli::perf::perf_cli(&path, false).unwrap();
    hevx::cli::perf::perf_cli(&path, true).unwrap();
    assert!(hevx::cli::perf::perf_cli(std::path::Path::new("no/such/design.toml"), true).is_err());
}
