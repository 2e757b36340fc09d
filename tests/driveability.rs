//! Driveability in sweeps, end to end through the command line: the rate-limit sweep's rows at
//! seed Tables 5.2/5.3's settings are `hevx drive-table`'s figures to the bit; a design that
//! cannot complete a manoeuvre gets NaN and a reason, never a number; bad `[driveability]`
//! sections and limit axes are refused before any work, naming the key and the value.

use std::path::Path;

use hevx::control::ControllerKind;
use hevx::design::Design;
use hevx::dynamic::metrics::Weighting;
use hevx::dynamic::sim::DriveSummary;
use hevx::dynamic::table::rate_limit_table;
use hevx::dynamic::DynamicParams;
use polars::prelude::*;

mod common;
use common::{run, write};

fn base() -> String {
    format!("{}/designs/baseline.toml", env!("CARGO_MANIFEST_DIR"))
}

fn sweep_and_read(file: &Path, out: &Path) -> DataFrame {
    let o = run(&[
        "sweep",
        file.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let merged = out.join("merged.parquet");
    let o = run(&[
        "merge",
        out.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ParquetReader::new(std::fs::File::open(&merged).unwrap())
        .finish()
        .unwrap()
}

fn f64s(df: &DataFrame, name: &str) -> Vec<f64> {
    df.column(name)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .f64()
        .unwrap()
        .iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect()
}

/// The design id of the grid row at the given axis values.
fn row_at(df: &DataFrame, axes: &[(&str, f64)]) -> usize {
    let cols: Vec<Vec<f64>> = axes.iter().map(|(k, _)| f64s(df, k)).collect();
    let hits: Vec<usize> = (0..df.height())
        .filter(|&r| {
            axes.iter().zip(&cols).all(|((_, x), c)| {
                c[r] == *x || (c[r].is_infinite() && x.is_infinite() && c[r].signum() == x.signum())
            })
        })
        .collect();
    assert_eq!(hits.len(), 1, "{axes:?}");
    hits[0]
}

#[test]
fn limit_sweep_rows_are_the_drive_table() {
    // The shipped example, on a smaller grid over the same limits (the axes of the four
    // limits at the settings of the table's rows) to keep the test short.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "base = \"{}\"\ncycles = [\"nycc\"]\ncontroller = \"rules\"\nchunk_designs = 5\n\
         [driveability]\nmanoeuvres = [\"hard-accel\"]\ncontroller = \"rules\"\nweighting = \"bandpass\"\n\
         [axes]\n\"limits.air_rate_max_kg_s2\" = [0.05, inf]\n\"limits.isa_rate_max_nm_s\" = [50.0, 100.0, inf]\n\
         \"limits.isa_rate_min_nm_s\" = [-50.0, -inf]\n\"limits.brake_rate_max_nm_s\" = [500.0, inf]\n",
        base()
    );
    let df = sweep_and_read(
        &write(dir.path(), "limits.toml", &text),
        &dir.path().join("out"),
    );
    assert_eq!(df.height(), 24);
    let design = Design::baseline();
    let table = rate_limit_table(
        &design,
        &DynamicParams::default(),
        ControllerKind::Rules,
        Weighting::BandPass,
    )
    .unwrap();
    let inf = f64::INFINITY;
    let rows = [
        ("baseline", [inf, inf, -inf, inf]),
        ("isa upper 50", [inf, 50.0, -inf, inf]),
        ("isa lower -50", [inf, inf, -50.0, inf]),
        ("promising (5.3)", [0.05, 100.0, -50.0, 500.0]),
    ];
    let keys = [
        "limits_air_rate_max_kg_s2",
        "limits_isa_rate_max_nm_s",
        "limits_isa_rate_min_nm_s",
        "limits_brake_rate_max_nm_s",
    ];
    type Read = fn(&DriveSummary) -> f64;
    let cols: [(&str, Read); 7] = [
        ("hard_accel_0_60_s", |s| s.accel_0_60_s.unwrap()),
        ("hard_accel_stop_m", |s| s.stopping_distance_m.unwrap()),
        ("hard_accel_vdv_m_s1_75", |s| s.vdv_m_s1_75),
        ("hard_accel_rms_m_s2", |s| s.rms_m_s2),
        ("hard_accel_mtvv_m_s2", |s| s.mtvv_m_s2),
        ("hard_accel_jerk_max_m_s3", |s| s.jerk_max_m_s3),
        ("hard_accel_fuel_kg", |s| s.fuel_kg),
    ];
    for (name, values) in rows {
        let run = table.iter().find(|r| r.row == name).unwrap();
        let axes: Vec<(&str, f64)> = keys.iter().copied().zip(values).collect();
        let r = row_at(&df, &axes);
        for (col, read) in cols {
            let got = f64s(&df, col)[r];
            let want = read(&run.summary);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "{name}: {col} {got} against {want}"
            );
        }
        let reason = df
            .column("hard_accel_reason")
            .unwrap()
            .str()
            .unwrap()
            .get(r);
        assert_eq!(reason, None, "{name}");
    }
    // The limits move driveability as the seed says: the ISA-torque upper limit smooths the
    // hard acceleration (lower VDV than no limit), and the quasi-static results do not move.
    let base_row = row_at(
        &df,
        &keys
            .iter()
            .copied()
            .zip([inf, inf, -inf, inf])
            .collect::<Vec<_>>(),
    );
    let isa50 = row_at(
        &df,
        &keys
            .iter()
            .copied()
            .zip([inf, 50.0, -inf, inf])
            .collect::<Vec<_>>(),
    );
    let vdv = f64s(&df, "hard_accel_vdv_m_s1_75");
    assert_ne!(vdv[isa50], vdv[base_row]);
    // Only the row without limits is the base design.
    let names = df.column("design").unwrap().str().unwrap().clone();
    for r in 0..df.height() {
        assert_eq!(names.get(r) == Some("baseline"), r == base_row, "row {r}");
    }
    let fuel = f64s(&df, "nycc_fuel_kg");
    assert!(fuel.iter().all(|&f| f == fuel[0]), "{fuel:?}");
}

#[test]
fn a_manoeuvre_a_design_cannot_complete_is_nan_with_a_reason() {
    // A 40 t glider with the baseline's drivetrain cannot reach 60 mph in the 100 s before
    // braking (at 100 kW and 27 m/s the acceleration is under 0.1 m/s²).
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "base = \"{}\"\ncycles = [\"nycc\"]\ncontroller = \"rules\"\n\
         [driveability]\nmanoeuvres = [\"hard-accel\", \"tip-in\"]\n\
         [axes]\n\"vehicle.mass_glider_kg\" = [1227.6, 40000.0]\n",
        base()
    );
    let df = sweep_and_read(
        &write(dir.path(), "heavy.toml", &text),
        &dir.path().join("out"),
    );
    let t = f64s(&df, "hard_accel_0_60_s");
    let reason = df
        .column("hard_accel_reason")
        .unwrap()
        .str()
        .unwrap()
        .clone();
    assert!(t[0].is_finite() && t[0] > 5.0 && t[0] < 20.0, "{t:?}");
    assert_eq!(reason.get(0), None);
    assert!(t[1].is_nan(), "{t:?}");
    assert!(
        reason.get(1).is_some_and(|r| r.contains("60 mph")),
        "{:?}",
        reason.get(1)
    );
    // Fuel is a number in every row: never negative, NaN or infinite.
    for col in ["hard_accel_fuel_kg", "tip_in_fuel_kg"] {
        assert!(
            f64s(&df, col).iter().all(|&f| f.is_finite() && f > 0.0),
            "{col}"
        );
    }
    for col in [
        "tip_in_delay_s",
        "tip_in_overshoot_pct",
        "tip_in_sag_pct",
        "tip_in_rise_m_s2",
    ] {
        assert!(f64s(&df, col)[0].is_finite(), "{col}");
    }
}

#[test]
fn bad_driveability_input_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let head = format!("base = \"{}\"\ncycles = [\"nycc\"]\n", base());
    let cases = [
        (
            "manoeuvre",
            "[driveability]\nmanoeuvres = [\"hard-acel\"]\n[axes]\n\"engine.displacement_l\" = [2.0]\n",
            ["driveability.manoeuvres", "hard-acel"],
        ),
        (
            "weighting",
            "[driveability]\nmanoeuvres = [\"tip-in\"]\nweighting = \"wk\"\n[axes]\n\"engine.displacement_l\" = [2.0]\n",
            ["driveability.weighting", "wk"],
        ),
        (
            "controller",
            "[driveability]\nmanoeuvres = [\"tip-in\"]\ncontroller = \"dp\"\n[axes]\n\"engine.displacement_l\" = [2.0]\n",
            ["driveability.controller", "dp"],
        ),
        (
            "limit-key",
            "[driveability]\nmanoeuvres = [\"tip-in\"]\n[axes]\n\"limits.isa_rate_maximum\" = [50.0]\n",
            ["limits.isa_rate_maximum", "50"],
        ),
        (
            "lower-positive",
            "[driveability]\nmanoeuvres = [\"tip-in\"]\n[axes]\n\"limits.isa_rate_min_nm_s\" = [-50.0, 25.0]\n",
            ["limits.isa_rate_min_nm_s", "25"],
        ),
        (
            "upper-negative",
            "[driveability]\nmanoeuvres = [\"tip-in\"]\n[driveability.limits]\nair_rate_max_kg_s2 = -0.01\n[axes]\n\"engine.displacement_l\" = [2.0]\n",
            ["air_rate_max_kg_s2", "-0.01"],
        ),
        (
            "upper-minus-inf",
            "[driveability]\nmanoeuvres = [\"tip-in\"]\n[axes]\n\"limits.brake_rate_max_nm_s\" = [-inf]\n",
            ["limits.brake_rate_max_nm_s", "inf"],
        ),
        (
            "limits-without-section",
            "[axes]\n\"limits.isa_rate_max_nm_s\" = [50.0]\n",
            ["limits.isa_rate_max_nm_s", "[driveability]"],
        ),
        (
            "step",
            "[driveability]\nmanoeuvres = [\"tip-in\"]\nstep_s = 0.02\n[axes]\n\"engine.displacement_l\" = [2.0]\n",
            ["step_s", "0.02"],
        ),
    ];
    for (name, body, needles) in cases {
        let p = write(
            dir.path(),
            &format!("{name}.toml"),
            &format!("{head}{body}"),
        );
        let out = dir.path().join(format!("{name}.out"));
        let o = run(&[
            "sweep",
            p.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name} accepted");
        assert!(e.contains(&format!("{name}.toml")), "{name}: {e}");
        for n in needles {
            assert!(e.contains(n), "{name}: `{n}` not in {e}");
        }
        assert!(!out.exists(), "{name}: work started");
    }
}
