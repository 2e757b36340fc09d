//! The command line end to end: good runs produce the promised outputs, and every kind of bad
//! input gives a non-zero exit with a message naming the file, key or line, and the value —
//! without touching anything already written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hevx(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hevx"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run hevx")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `simulate` expecting failure; returns stderr.
fn fails(args: &[&str]) -> String {
    let o = hevx(args);
    assert!(
        !o.status.success(),
        "expected failure for {args:?}, got {:?}",
        o.status
    );
    let e = stderr(&o);
    assert!(e.starts_with("error:"), "{e}");
    e
}

fn simulate_with_cycle(csv: &Path) -> String {
    fails(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        csv.to_str().unwrap(),
    ])
}

#[test]
fn cycles_lists_every_built_in() {
    let o = hevx(&["cycles", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 11);
    let udds = a.iter().find(|c| c["name"] == "udds").unwrap();
    assert_eq!(udds["samples"], 1370);
    assert!((udds["distance_km"].as_f64().unwrap() - 11.9904).abs() < 0.012);
    let o = hevx(&["cycles"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("ftp75") && text.contains("wltc_3b"), "{text}");
}

#[test]
fn help_on_every_subcommand() {
    for sub in [
        "cycles",
        "simulate",
        "sliding",
        "bench",
        "adapters",
        "validate",
        "sweep",
        "merge",
        "perf",
        "pareto",
        "drive",
        "drive-table",
    ] {
        let o = hevx(&[sub, "--help"]);
        assert!(o.status.success());
        assert!(String::from_utf8_lossy(&o.stdout).contains("Usage"));
    }
}

#[test]
fn simulate_json_summary_and_traces() {
    let dir = tempfile::tempdir().unwrap();
    let pq = dir.path().join("t.parquet");
    let o = hevx(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        "hwfet",
        "--controller",
        "rules",
        "--json",
        "--trace",
        pq.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "cycle",
        "controller",
        "mass_kg",
        "distance_km",
        "fuel_kg",
        "fuel_l",
        "mpg",
        "l_per_100km",
        "soc_initial",
        "soc_final",
        "battery_delta_e_j",
        "delta_e_over_fuel",
        "charge_sustaining",
        "tractive_energy_pos_kwh",
        "unmet_demand_s",
        "engine_on_s",
        "engine_starts",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}: {s}");
    }
    assert_eq!(s["cycle"], "hwfet");
    assert_eq!(s["mass_kg"], 1450.0);
    // The trace reads back with Polars: one row per step (765), the promised columns.
    use polars::prelude::*;
    let df = ParquetReader::new(std::fs::File::open(&pq).unwrap())
        .finish()
        .unwrap();
    assert_eq!(df.height(), 765);
    for col in [
        "time_s",
        "speed_mps",
        "crank_speed_radps",
        "crank_torque_request_nm",
        "engine_on",
        "engine_speed_radps",
        "engine_torque_nm",
        "isa_torque_nm",
        "isa_power_w",
        "cvt_ratio",
        "tc_state",
        "fuel_rate_kg_s",
        "battery_power_w",
        "battery_current_a",
        "soc",
        "brake_torque_nm",
        "unmet_torque_nm",
    ] {
        assert!(df.column(col).is_ok(), "trace lacks {col}");
    }
    let fuel: f64 = {
        let rate = df
            .column("fuel_rate_kg_s")
            .unwrap()
            .f64()
            .unwrap()
            .sum()
            .unwrap();
        rate // 1 s steps on HWFET
    };
    assert!((fuel - s["fuel_kg"].as_f64().unwrap()).abs() < 1e-9);

    let csv = dir.path().join("t.csv");
    let o = hevx(&[
        "simulate",
        "--design",
        "designs/conventional.toml",
        "--cycle",
        "udds",
        "--controller",
        "engine-only",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 1369);
    assert!(text.starts_with("time_s,speed_mps,"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("mpg"));
}

#[test]
fn malformed_design_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "broken.toml",
        "[engine]\ndisplacement_l = 2.2\n[isa\n",
    );
    let e = fails(&[
        "simulate",
        "--design",
        p.to_str().unwrap(),
        "--cycle",
        "udds",
    ]);
    assert!(e.contains("broken.toml") && e.contains("line 3"), "{e}");
}

#[test]
fn unknown_design_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "typo.toml", "[isa]\npeak_power_kv = 20.0\n");
    let e = fails(&[
        "simulate",
        "--design",
        p.to_str().unwrap(),
        "--cycle",
        "udds",
    ]);
    assert!(
        e.contains("typo.toml") && e.contains("isa.peak_power_kv") && e.contains("20"),
        "{e}"
    );
}

#[test]
fn negative_size() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "neg.toml", "[engine]\ndisplacement_l = -1.2\n");
    let e = fails(&[
        "simulate",
        "--design",
        p.to_str().unwrap(),
        "--cycle",
        "udds",
    ]);
    assert!(
        e.contains("neg.toml") && e.contains("engine.displacement_l") && e.contains("-1.2"),
        "{e}"
    );
    let p = write(dir.path(), "negisa.toml", "[isa]\npeak_power_kw = -5\n");
    let e = fails(&[
        "simulate",
        "--design",
        p.to_str().unwrap(),
        "--cycle",
        "udds",
    ]);
    assert!(e.contains("isa.peak_power_kw") && e.contains("-5"), "{e}");
}

#[test]
fn missing_design_file() {
    let e = fails(&[
        "simulate",
        "--design",
        "designs/nope.toml",
        "--cycle",
        "udds",
    ]);
    assert!(e.contains("designs/nope.toml"), "{e}");
}

#[test]
fn unknown_cycle() {
    let e = fails(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        "udsd",
    ]);
    assert!(e.contains("udsd") && e.contains("hwfet"), "{e}");
}

#[test]
fn unknown_controller() {
    let e = fails(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        "udds",
        "--controller",
        "magic",
    ]);
    assert!(e.contains("magic") && e.contains("rules"), "{e}");
}

#[test]
fn csv_unknown_header() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "hdr.csv", "time_s,velocity\n0,0\n1,1\n");
    let e = simulate_with_cycle(&p);
    assert!(
        e.contains("hdr.csv") && e.contains("line 1") && e.contains("velocity"),
        "{e}"
    );
}

#[test]
fn csv_non_increasing_time() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "time.csv", "time_s,speed_mps\n0,0\n1,1\n1,2\n");
    let e = simulate_with_cycle(&p);
    assert!(
        e.contains("time.csv") && e.contains("line 4") && e.contains('1'),
        "{e}"
    );
}

#[test]
fn csv_nan_speed() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "nan.csv", "time_s,speed_kmh\n0,0\n1,NaN\n2,3\n");
    let e = simulate_with_cycle(&p);
    assert!(
        e.contains("nan.csv") && e.contains("line 3") && e.to_lowercase().contains("nan"),
        "{e}"
    );
}

#[test]
fn csv_negative_speed() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "neg.csv", "time_s,speed_mph\n0,0\n1,-2.5\n");
    let e = simulate_with_cycle(&p);
    assert!(
        e.contains("neg.csv") && e.contains("line 3") && e.contains("-2.5"),
        "{e}"
    );
}

#[test]
fn csv_too_few_samples() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "one.csv", "time_s,speed_mps\n0,0\n");
    let e = simulate_with_cycle(&p);
    assert!(e.contains("one.csv") && e.contains('1'), "{e}");
}

#[test]
fn user_csv_cycle_runs() {
    let dir = tempfile::tempdir().unwrap();
    // FASTSim's header; 0 → 10 m/s in 10 s, hold, stop.
    let mut text = String::from("time_seconds,speed_meters_per_second,grade\n");
    for t in 0..=40 {
        let v = if t <= 10 {
            t as f64
        } else if t <= 30 {
            10.0
        } else {
            10.0 - (t - 30) as f64
        };
        text.push_str(&format!("{t},{v},0.01\n"));
    }
    let p = write(dir.path(), "ramp.csv", &text);
    let o = hevx(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        p.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["cycle"], "ramp");
    // Distance by hand: 50 m + 200 m + 50 m.
    assert!(
        (s["distance_km"].as_f64().unwrap() - 0.300).abs() < 1e-9,
        "{s}"
    );
}

#[test]
fn failed_run_leaves_existing_trace_intact() {
    let dir = tempfile::tempdir().unwrap();
    let out = write(dir.path(), "keep.parquet", "precious");
    let bad = write(dir.path(), "bad.toml", "[battery]\nstrings = 0\n");
    let e = fails(&[
        "simulate",
        "--design",
        bad.to_str().unwrap(),
        "--cycle",
        "udds",
        "--trace",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("battery.strings") && e.contains('0'), "{e}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    // A trace path whose directory does not exist fails cleanly, naming the path.
    let missing = dir.path().join("no/such/dir/t.parquet");
    let e = fails(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        "nycc",
        "--trace",
        missing.to_str().unwrap(),
    ]);
    assert!(e.contains("no/such/dir/t.parquet"), "{e}");
    let e = fails(&[
        "simulate",
        "--design",
        "designs/baseline.toml",
        "--cycle",
        "nycc",
        "--trace",
        "t.xlsx",
    ]);
    assert!(e.contains("t.xlsx"), "{e}");
    // No temporary files left behind.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}

/// `hevx bench --backend gpu --json` names the adapter's driver and whether its loops end
/// early, and the march dispatches follow that: one a round where loops run out (Mesa 25.0's
/// lavapipe, a GPU), at least two a round on UDDS where they end early (Mesa 22.3's: a segment
/// and one more for the steps that search every candidate).
#[test]
fn gpu_bench_names_the_driver_and_how_it_marches() {
    if hevx::gpu::test_context().is_none() {
        return;
    }
    let o = hevx(&[
        "bench",
        "--backend",
        "gpu",
        "--designs",
        "3",
        "--cycles",
        "udds",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(!v["gpu_driver"].as_str().expect("a driver").is_empty());
    let early = v["gpu_loops_end_early"].as_bool().expect("a flag");
    let rounds = v["gpu"]["rounds"].as_u64().expect("rounds");
    let dispatches = v["gpu"]["march_dispatches"].as_u64().expect("dispatches");
    assert!(rounds > 0);
    if early {
        assert!(dispatches >= 2 * rounds, "{dispatches} in {rounds} rounds");
    } else {
        assert_eq!(dispatches, rounds);
    }
}
