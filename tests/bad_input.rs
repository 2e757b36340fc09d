//! Inputs that would take the model outside its physics, or make it work without bound: each
//! ends as a refusal naming the file, key or flag and the value, as an infeasible verdict with a
//! reason, or as a correct result — never as a negative, NaN or infinite fuel with exit 0, and
//! never as a panic. Driven through the `hevx` binary, and through the library where the case
//! cannot reach it from the command line.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use hevx::control::ControllerKind;
use hevx::control::{self, OptimalParams};
use hevx::cycle::{self, Cycle};
use hevx::design::Design;
use hevx::eval::sim::simulate;
use hevx::model::engine::{engine_fuel_rate, Engine, EngineParams};

fn hevx(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hevx"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run hevx")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs hevx expecting a refusal: a non-zero exit, no panic, one `error:` line. Returns stderr.
fn refused(args: &[&str]) -> String {
    let o = hevx(args);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !o.status.success(),
        "expected a refusal for {args:?}, got {:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
    assert!(e.starts_with("error:") && !e.contains("panicked"), "{e}");
    e
}

fn contains_all(text: &str, parts: &[&str]) {
    for p in parts {
        assert!(text.contains(p), "`{p}` missing from: {text}");
    }
}

/// `simulate` of a design (TOML text) on UDDS under `controller`, expecting a refusal.
fn design_refused(toml: &str, controller: &str, parts: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "bad.toml", toml);
    let e = refused(&[
        "simulate",
        "--design",
        d.to_str().unwrap(),
        "--cycle",
        "udds",
        "--controller",
        controller,
    ]);
    contains_all(&e, &["bad.toml", "key `"]);
    contains_all(&e, parts);
}

#[test]
fn a_cycle_too_fast_for_any_road_vehicle_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let c = write(
        dir.path(),
        "fast.csv",
        "time_s,speed_mps\n0,0\n1,500\n2,0\n",
    );
    let e = refused(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        c.to_str().unwrap(),
    ]);
    contains_all(&e, &["fast.csv", "line 3", "`500`", "100 m/s"]);
}

#[test]
fn an_impossible_acceleration_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let c = write(
        dir.path(),
        "jump.csv",
        "time_s,speed_mps\n0,0\n1e-9,5\n2,0\n",
    );
    let e = refused(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        c.to_str().unwrap(),
        "--controller",
        "pmp",
    ]);
    // 5 m/s in 1e-9 s.
    contains_all(
        &e,
        &["jump.csv", "line 3", "acceleration 5.0000e9 m/s²", "±30"],
    );
}

#[test]
fn a_cycle_longer_than_the_bound_is_refused_with_its_length() {
    let dir = tempfile::tempdir().unwrap();
    let n = cycle::MAX_CYCLE_SAMPLES + 1;
    let mut text = String::from("time_s,speed_mps\n");
    for i in 0..n {
        text.push_str(&format!("{i},0\n"));
    }
    let c = write(dir.path(), "long.csv", &text);
    let e = refused(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        c.to_str().unwrap(),
        "--controller",
        "pmp",
    ]);
    contains_all(&e, &["long.csv", "100001 samples", "100000"]);
    // One sample fewer is a cycle.
    let shorter: String = text.lines().take(n).collect::<Vec<_>>().join("\n");
    let c = cycle::from_csv_str(&shorter, Path::new("ok.csv")).unwrap();
    assert_eq!(c.samples(), cycle::MAX_CYCLE_SAMPLES);
}

#[test]
fn quoted_csv_fields_are_read() {
    let quoted = cycle::from_csv_str(
        "\"time_s\",\"speed_mps\"\n\"0\",\"0\"\n\"1.5\",\"1.5\"\n 3 , \"3\"\n",
        Path::new("q.csv"),
    )
    .unwrap();
    let plain =
        cycle::from_csv_str("time_s,speed_mps\n0,0\n1.5,1.5\n3,3\n", Path::new("q.csv")).unwrap();
    assert_eq!(quoted, plain);
    assert_eq!(quoted.time_s, vec![0.0, 1.5, 3.0]);
    // A quoted field that is not a number is still refused with its line and text.
    let e = cycle::from_csv_str("time_s,speed_mps\n0,0\n1,\"fast\"\n", Path::new("q.csv"))
        .unwrap_err()
        .to_string();
    contains_all(&e, &["q.csv", "line 3", "`fast` is not a number"]);
    let e = cycle::from_csv_str("time_s,speed_mps\n0,0\n1,\"2\n", Path::new("q.csv"))
        .unwrap_err()
        .to_string();
    contains_all(&e, &["line 3", "not closed"]);
    // Through the binary.
    let dir = tempfile::tempdir().unwrap();
    let c = write(
        dir.path(),
        "quoted.csv",
        "\"time_s\",\"speed_mps\"\n\"0\",\"0\"\n\"1\",\"1.5\"\n\"2\",\"0\"\n",
    );
    let o = hevx(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        c.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Trapezoidal distance: (0 + 1.5)/2·1 + (1.5 + 0)/2·1 = 1.5 m.
    assert!(
        (s["distance_km"].as_f64().unwrap() - 1.5e-3).abs() < 1e-12,
        "{s}"
    );
}

#[test]
fn idle_at_redline_is_refused() {
    design_refused(
        "[engine]\nidle_rpm = 3000\nredline_rpm = 3000\n",
        "pmp",
        &[
            "engine.redline_rpm",
            "3000",
            "is not above engine.idle_rpm = 3000",
        ],
    );
    design_refused(
        "[engine]\nidle_rpm = 4000\nredline_rpm = 3000\n",
        "rules",
        &[
            "engine.redline_rpm",
            "3000",
            "is below engine.idle_rpm = 4000",
        ],
    );
}

#[test]
fn sizes_outside_the_plausible_range_are_refused() {
    for (toml, key, value) in [
        (
            "[engine]\ndisplacement_l = 1e30\n",
            "engine.displacement_l",
            "1e30",
        ),
        ("[vehicle]\nmass_kg = 1e30\n", "vehicle.mass_kg", "1e30"),
        (
            "[battery]\nstrings = 1000000000\n",
            "battery.strings",
            "1e9",
        ),
        (
            "[battery]\ncells_series = 100000\n",
            "battery.cells_series",
            "100000",
        ),
        (
            "[isa]\npeak_power_kw = 1e6\n",
            "isa.peak_power_kw",
            "1000000",
        ),
        (
            "[driveline]\nfinal_drive_ratio = 99\n",
            "driveline.final_drive_ratio",
            "99",
        ),
        ("[rules]\nratios = 4000000000\n", "rules.ratios", "4e9"),
    ] {
        design_refused(toml, "rules", &[key, value, "plausible range"]);
    }
}

#[test]
fn a_willans_map_without_a_positive_efficiency_is_refused() {
    // e00 = 0: e0 = 0.023 at idle, too little for the unloaded engine's friction
    // (e0² = 5.3e-4 < 4·e1·p_ml = 0.037).
    design_refused(
        "[engine]\nwillans_e00 = 0\n",
        "pmp",
        &[
            "engine.willans_e00",
            "no fuel rate for the unloaded engine",
            "at 750 rev/min",
        ],
    );
    // e00 = −0.5: e0 = −0.48 at idle.
    design_refused(
        "[engine]\nwillans_e00 = -0.5\n",
        "rules",
        &[
            "engine.willans_e00",
            "must be in (0, 1]",
            "willans_e00 = -0.5",
        ],
    );
    design_refused(
        "[engine]\nwillans_pml0_bar = -3\n",
        "rules",
        &["engine.willans_pml0_bar", "must not be negative"],
    );
}

#[test]
fn a_full_load_curve_that_is_not_positive_is_refused() {
    for (wot, controller) in [("[0, 0, 0, 0]", "rules"), ("[-5, 0, 0, 0]", "pmp")] {
        design_refused(
            &format!("[engine]\nwot_pme_bar = {wot}\n"),
            controller,
            &[
                "engine.wot_pme_bar",
                "must be positive from idle to redline",
                "at 750 rev/min",
            ],
        );
    }
}

#[test]
fn an_soc_window_that_excludes_the_initial_soc_is_refused() {
    design_refused(
        "[battery]\nsoc_initial = 0.9\n",
        "pmp",
        &["battery.soc_initial", "0.9", "[0.5, 0.8]"],
    );
    design_refused(
        "[battery]\nsoc_min = 0.9\n",
        "pmp",
        &["battery.soc_max", "is below battery.soc_min = 0.9"],
    );
}

#[test]
fn an_array_where_a_table_is_expected_is_refused() {
    design_refused(
        "vehicle = [1, 2]\n",
        "rules",
        &["key `vehicle`", "expected a table", "found array [1, 2]"],
    );
    design_refused(
        "engine = 2.2\n",
        "rules",
        &["key `engine`", "expected a table", "2.2"],
    );
}

#[test]
fn grids_beyond_their_caps_are_refused_naming_the_flag() {
    for (flag, value, shown) in [
        ("--ratios", "4000000000", "4e9"),
        ("--torques", "100000", "100000"),
        ("--dp-soc-step", "1e-9", "1e-9"),
    ] {
        let e = refused(&[
            "simulate",
            "--design",
            "designs/baseline.toml",
            "--cycle",
            "udds",
            "--controller",
            "dp",
            flag,
            value,
        ]);
        contains_all(&e, &[flag, shown]);
    }
    // Within each cap, but a grid of 256 × 1024 candidates per step is too much together.
    let opt = OptimalParams {
        ratios: 256,
        torques: 1024,
        ..OptimalParams::default()
    };
    let e = opt.validate().unwrap_err().to_string();
    contains_all(&e, &["--torques", "262656 candidates per step", "8192"]);
    // The defaults pass.
    OptimalParams::default().validate().unwrap();
}

#[test]
fn sliding_at_a_ratio_the_cvt_does_not_have_is_refused() {
    let e = refused(&[
        "sliding",
        "--design",
        "designs/baseline.toml",
        "--cvt-ratio",
        "99",
    ]);
    contains_all(&e, &["--cvt-ratio", "99", "[0.42, 2.15]"]);
}

#[test]
fn sliding_rows_beyond_redline_print_no_fuel_numbers() {
    // At the launch ratio 2.15, 90 mph turns the crankshaft at 40.23 m/s ÷ 0.31 m · 3.7 · 2.15
    // = 1032 rad/s = 9858 rev/min, plus the 50 rev/min lockup slip, beyond the 6000 rev/min
    // redline; 20 mph gives 2190 rev/min.
    let o = hevx(&[
        "sliding",
        "--design",
        "designs/baseline.toml",
        "--cvt-ratio",
        "2.15",
        "--speed-mph",
        "90,20",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let beyond = &rows[0];
    assert!(
        (beyond["engine_speed_rpm"].as_f64().unwrap() - 9908.0).abs() < 5.0,
        "{beyond}"
    );
    assert_eq!(beyond["note"], "crankshaft above redline");
    for key in [
        "fuel_rate_engine_alone_g_s",
        "fuel_rate_sliding_g_s",
        "fuel_saving_pct",
    ] {
        assert!(beyond[key].is_null(), "{key}: {beyond}");
    }
    let within = &rows[1];
    assert!(
        within["fuel_rate_engine_alone_g_s"].as_f64().unwrap() > 0.0,
        "{within}"
    );
    // The table prints "-" for them.
    let o = hevx(&[
        "sliding",
        "--design",
        "designs/baseline.toml",
        "--cvt-ratio",
        "2.15",
        "--speed-mph",
        "90",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    let row = text.lines().nth(1).unwrap();
    assert!(!row.contains("NaN") && row.contains(" - "), "{row}");
}

#[test]
fn a_closed_stdout_ends_quietly_with_success() {
    for args in [
        vec!["cycles"],
        vec![
            "simulate",
            "--design",
            "designs/baseline.toml",
            "--cycle",
            "nycc",
        ],
        vec!["perf", "--design", "designs/baseline.toml"],
        vec!["sliding", "--design", "designs/baseline.toml"],
    ] {
        // The reading end is closed before hevx starts, so its first write meets EPIPE.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_hevx"))
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::from(writer))
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{args:?}: {:?} {e}", o.status);
        assert!(e.is_empty(), "{args:?}: {e}");
    }
}

#[test]
fn an_os_error_is_printed_once() {
    let e = refused(&[
        "simulate",
        "--design",
        "designs/no_such_design.toml",
        "--cycle",
        "udds",
    ]);
    contains_all(&e, &["designs/no_such_design.toml"]);
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
}

/// A cycle at a constant 500 m/s, built in the library (the CSV reader refuses it).
fn supersonic() -> Cycle {
    Cycle {
        name: "supersonic".into(),
        time_s: vec![0.0, 1.0, 2.0],
        speed_mps: vec![500.0; 3],
        grade: vec![0.0; 3],
        key_off_s: vec![],
    }
}

#[test]
fn overspeed_is_infeasible_with_a_reason_and_no_fuel_figure() {
    let d = Design::baseline();
    let v = d.vehicle();
    // At the lowest ratio the crankshaft turns at 500/0.31·3.7·0.42 = 2506 rad/s = 23 935
    // rev/min, four times the 6000 rev/min redline.
    for name in ["rules", "engine-only", "pmp"] {
        let mut c = control::build(name.parse::<ControllerKind>().unwrap(), &d.rules).unwrap();
        let s = simulate(&v, &supersonic(), c.as_mut(), false).summary;
        assert!(!s.physical, "{name}");
        assert!(
            s.fuel_kg.is_nan() && s.mpg.is_none(),
            "{name}: {}",
            s.fuel_kg
        );
        assert!(s.soc_final.is_nan(), "{name}");
        assert!(!s.charge_sustaining, "{name}");
        let r = s.control.infeasible_reason.unwrap_or_default();
        contains_all(&r, &["overspeed", "at t = 1 s", "redline 6000 rev/min"]);
        // JSON has no number for the fuel.
        let j =
            serde_json::to_value(&simulate(&v, &supersonic(), c.as_mut(), false).summary).unwrap();
        assert!(j["fuel_kg"].is_null() && j["soc_final"].is_null(), "{j}");
    }
}

#[test]
fn the_fuel_rate_is_never_negative() {
    let e = Engine::new(&EngineParams::default());
    // Far beyond redline the Willans efficiency e0(c_m) turns negative (c_m = 181 m/s at
    // 61 000 rev/min): no fuel rate, not a negative one.
    let w = 61_000.0 * std::f64::consts::PI / 30.0;
    assert!(engine_fuel_rate(&e, w, 50.0, false).is_nan());
    // Over the whole map of the baseline it is a non-negative number wherever it exists.
    for i in 0..=100 {
        let w = e.omega_idle + (e.omega_max - e.omega_idle) * f64::from(i) / 100.0;
        for t in [0.0, 20.0, 80.0, 150.0] {
            let m = engine_fuel_rate(&e, w, t, false);
            assert!(m > 0.0, "{m} at {w} rad/s, {t} N·m");
        }
    }
}

#[test]
fn a_run_without_fuel_is_charge_sustaining_only_if_the_battery_is_untouched() {
    // Parked for 100 s with a 500 W accessory load and the engine off: the battery alone
    // supplies 50 kJ and no fuel is burnt, which is not charge-sustaining.
    let mut d = Design::baseline();
    d.isa.aux_power_w = 500.0;
    let v = d.vehicle();
    let parked = Cycle {
        name: "parked".into(),
        time_s: vec![0.0, 100.0],
        speed_mps: vec![0.0, 0.0],
        grade: vec![0.0, 0.0],
        key_off_s: vec![],
    };
    let mut c = control::build(ControllerKind::Rules, &d.rules).unwrap();
    let s = simulate(&v, &parked, c.as_mut(), false).summary;
    if s.fuel_kg == 0.0 {
        assert!(
            (s.battery_delta_e_j - 50e3).abs() < 1e-6,
            "{}",
            s.battery_delta_e_j
        );
        assert!(!s.charge_sustaining);
        assert!(s.delta_e_over_fuel.is_nan());
    } else {
        // The controller idled the engine: the ratio exists and decides.
        assert!(s.fuel_kg > 0.0);
        assert_eq!(
            s.charge_sustaining,
            s.delta_e_over_fuel.abs() <= hevx::control::verdict::CHARGE_SUSTAINING_TOL
        );
    }
}

#[test]
fn every_shipped_design_and_random_sizing_stays_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        let text = std::fs::read_to_string(&p).unwrap();
        // Sweep files have a `base`; design files do not.
        if p.extension().is_some_and(|e| e == "toml") && !text.contains("base =") {
            Design::from_file(&p).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 5, "{n} design files");
    let ranges = hevx::eval::cpu::DesignRanges::default();
    for d in hevx::eval::cpu::random_designs(500, 3, &ranges) {
        d.validate(Path::new("random"))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    // The corners of the mild-hybrid sizing grid.
    for disp in [1.0, 3.2] {
        for kw in [0.0, 60.0] {
            for strings in [1, 10] {
                for fd in [3.2, 4.4] {
                    let mut d = Design::baseline();
                    d.engine.displacement_l = disp;
                    d.isa.peak_power_kw = kw;
                    d.battery.strings = strings;
                    d.driveline.final_drive_ratio = fd;
                    d.validate(Path::new("corner"))
                        .unwrap_or_else(|e| panic!("{e}"));
                }
            }
        }
    }
}

#[test]
fn an_overspeeding_run_is_reported_infeasible_through_the_binary() {
    // A 1000 rev/min redline: at 30 m/s the lowest CVT ratio still turns the crankshaft at
    // 30/0.31·3.7·0.42 = 150.4 rad/s = 1436 rev/min.
    let dir = tempfile::tempdir().unwrap();
    let d = write(
        dir.path(),
        "low-redline.toml",
        "[engine]\nidle_rpm = 600\nredline_rpm = 1000\n",
    );
    let c = write(
        dir.path(),
        "cruise.csv",
        "time_s,speed_mps\n0,30\n10,30\n20,30\n",
    );
    for controller in ["rules", "pmp"] {
        let args = [
            "simulate",
            "--design",
            d.to_str().unwrap(),
            "--cycle",
            c.to_str().unwrap(),
            "--controller",
            controller,
        ];
        let o = hevx(&[&args[..], &["--json"]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(s["physical"], false, "{controller}: {s}");
        assert!(s["fuel_kg"].is_null() && s["mpg"].is_null(), "{s}");
        assert!(s["soc_final"].is_null(), "{s}");
        assert_eq!(s["charge_sustaining"], false, "{s}");
        let reason = s["infeasible_reason"].as_str().unwrap();
        contains_all(
            reason,
            &["overspeed", "at t = 10 s", "redline 1000 rev/min"],
        );
        let o = hevx(&args);
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("fuel_kg                  -\n"), "{text}");
        assert!(!text.contains("NaN"), "{text}");
    }
}
