//! Sweeps end to end through the command line: bad sweep files rejected before any work,
//! a SIGKILLed run resumed to exactly the rows of an uninterrupted one, shards merged equal to
//! the unsharded run, parts read back with Polars with the promised schema.

use std::path::{Path, PathBuf};
use std::process::Stdio;

use polars::prelude::*;

mod common;
use common::{hevx, run, write};

const SMALL: &str = r#"
base = "BASE"
cycles = ["nycc", "sc03"]
controller = "pmp"
sampling = "grid"
chunk_designs = 2
[axes]
"engine.displacement_l" = [1.4, 2.2, 3.0]
"isa.peak_power_kw" = { from = 10.0, to = 40.0, steps = 4 }
"#;

fn small_sweep(dir: &Path) -> PathBuf {
    let base = format!("{}/designs/baseline.toml", env!("CARGO_MANIFEST_DIR"));
    write(dir, "small.toml", &SMALL.replace("BASE", &base))
}

fn read_all(out: &Path) -> DataFrame {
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

#[test]
fn bad_sweep_files_are_rejected_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let base = format!("{}/designs/baseline.toml", env!("CARGO_MANIFEST_DIR"));
    let cases = [
        (
            "unknown-key.toml",
            "[axes]\n\"engine.displacment_l\" = [1.0, 2.0]\n",
            "engine.displacment_l",
        ),
        (
            "empty-axis.toml",
            "[axes]\n\"engine.displacement_l\" = []\n",
            "empty",
        ),
        (
            "from-to.toml",
            "[axes]\n\"engine.displacement_l\" = { from = 3.0, to = 1.0, steps = 3 }\n",
            "greater",
        ),
        (
            "zero.toml",
            "sampling = \"random\"\nsamples = 0\n[axes]\n\"engine.displacement_l\" = [1.0]\n",
            "samples",
        ),
        ("no-axes.toml", "[axes]\n", "axes"),
        (
            "bad-value.toml",
            "[axes]\n\"engine.displacement_l\" = [-1.0, 2.0]\n",
            "-1",
        ),
        (
            "bad-int.toml",
            "[axes]\n\"battery.strings\" = [1.5, 2.0]\n",
            "1.5",
        ),
        (
            "typo-top.toml",
            "cycels = [\"udds\"]\n[axes]\n\"engine.displacement_l\" = [1.0]\n",
            "cycels",
        ),
    ];
    for (name, body, needle) in cases {
        let text = if name == "typo-top.toml" {
            format!("base = \"{base}\"\n{body}")
        } else {
            format!("base = \"{base}\"\ncycles = [\"udds\"]\n{body}")
        };
        let p = write(dir.path(), name, &text);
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
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
        assert!(!out.exists(), "{name}: work started");
    }
    let p = write(dir.path(), "cycle.toml", &format!("base = \"{base}\"\ncycles = [\"udds\", \"mars\"]\n[axes]\n\"engine.displacement_l\" = [1.0]\n"));
    let o = run(&[
        "sweep",
        p.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        dir.path().join("c").to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("cycles") && e.contains("mars"),
        "{e}"
    );
}

#[test]
fn killed_and_resumed_equals_uninterrupted_and_shards_merge() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = small_sweep(dir.path());
    let s = sweep.to_str().unwrap();
    // Uninterrupted reference.
    let full = dir.path().join("full");
    let o = run(&[
        "sweep",
        s,
        "--backend",
        "cpu",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = read_all(&full);
    assert_eq!(reference.height(), 12);
    // The one swept design equal to the base (2.2 L, 30 kW) is labelled `baseline`.
    let names = reference.column("design").unwrap().str().unwrap().clone();
    let base_rows: Vec<usize> = (0..12)
        .filter(|&i| names.get(i) == Some("baseline"))
        .collect();
    assert_eq!(base_rows, vec![6], "{names:?}");
    // Killed at a pseudo-random point (from the clock), then resumed.
    let killed = dir.path().join("killed");
    let ms = 150
        + (std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .subsec_millis()
            % 600) as u64;
    let mut child = hevx()
        .args([
            "sweep",
            s,
            "--backend",
            "cpu",
            "--out",
            killed.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(ms));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    // Every part left under its final name is complete.
    if killed.exists() {
        for p in hevx::sweep::parts(&killed).unwrap() {
            ParquetReader::new(std::fs::File::open(&p).unwrap())
                .finish()
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
        // Without --resume an existing output is refused.
        if killed.join("manifest-shard-0001-of-0001.json").exists() {
            let o = run(&[
                "sweep",
                s,
                "--backend",
                "cpu",
                "--out",
                killed.to_str().unwrap(),
            ]);
            assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--resume"));
        }
    }
    let o = run(&[
        "sweep",
        s,
        "--backend",
        "cpu",
        "--out",
        killed.to_str().unwrap(),
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resumed = read_all(&killed);
    assert!(
        resumed.equals_missing(&reference),
        "killed after {ms} ms:\n{resumed}\n{reference}"
    );
    // Three shards merged equal the unsharded run.
    let mut shard_dirs = Vec::new();
    for k in 1..=3 {
        let d = dir.path().join(format!("shard{k}"));
        let o = run(&[
            "sweep",
            s,
            "--backend",
            "cpu",
            "--out",
            d.to_str().unwrap(),
            "--shard",
            &format!("{k}/3"),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        shard_dirs.push(d);
    }
    let merged = dir.path().join("shards.parquet");
    let mut args = vec!["merge".to_string()];
    args.extend(shard_dirs.iter().map(|d| d.to_string_lossy().into_owned()));
    args.extend(["--out".to_string(), merged.to_string_lossy().into_owned()]);
    let o = hevx().args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = ParquetReader::new(std::fs::File::open(&merged).unwrap())
        .finish()
        .unwrap();
    assert!(m.equals_missing(&reference));
    // A folder of another sweep is refused.
    let other = write(
        dir.path(),
        "other.toml",
        &std::fs::read_to_string(&sweep)
            .unwrap()
            .replace("[1.4, 2.2, 3.0]", "[1.4, 2.2]"),
    );
    let od = dir.path().join("other");
    assert!(run(&[
        "sweep",
        other.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        od.to_str().unwrap()
    ])
    .status
    .success());
    let o = run(&[
        "merge",
        full.to_str().unwrap(),
        od.to_str().unwrap(),
        "--out",
        dir.path().join("x.parquet").to_str().unwrap(),
    ]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("another sweep"));
    // The same shard twice is refused.
    let o = run(&[
        "merge",
        shard_dirs[0].to_str().unwrap(),
        shard_dirs[0].to_str().unwrap(),
        "--out",
        dir.path().join("y.parquet").to_str().unwrap(),
    ]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("more than once"));
}

#[test]
fn parts_have_the_results_schema() {
    let dir = tempfile::tempdir().unwrap();
    let base = format!("{}/designs/baseline.toml", env!("CARGO_MANIFEST_DIR"));
    let p = write(
        dir.path(),
        "s.toml",
        &format!("base = \"{base}\"\ncycles = [\"udds\", \"hwfet\"]\nchunk_designs = 4\n[axes]\n\"engine.displacement_l\" = [1.6, 2.4]\n\"battery.strings\" = [1, 5]\n"),
    );
    let out = dir.path().join("o");
    let o = run(&[
        "sweep",
        p.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let df = read_all(&out);
    assert_eq!(df.height(), 4);
    for c in [
        "design_id",
        "engine_displacement_l",
        "battery_strings",
        "mass_kg",
        "udds_fuel_kg",
        "udds_mpg",
        "udds_l_per_100km",
        "udds_soc_final",
        "udds_delta_e_over_fuel",
        "udds_lambda0_kg",
        "udds_converged",
        "udds_unmet_demand_s",
        "hwfet_mpg",
        "mpg_combined",
        "feasible",
        "infeasible_reason",
    ] {
        assert!(
            df.column(c).is_ok(),
            "missing column {c}: {:?}",
            df.get_column_names()
        );
    }
    // mpg_combined is the EPA 55/45 harmonic combination of the cycle columns.
    let u = df
        .column("udds_mpg")
        .unwrap()
        .f64()
        .unwrap()
        .get(0)
        .unwrap();
    let h = df
        .column("hwfet_mpg")
        .unwrap()
        .f64()
        .unwrap()
        .get(0)
        .unwrap();
    let c = df
        .column("mpg_combined")
        .unwrap()
        .f64()
        .unwrap()
        .get(0)
        .unwrap();
    assert!((c - 1.0 / (0.55 / u + 0.45 / h)).abs() < 1e-12);
    // Grid order: the last axis varies fastest.
    let s = df.column("battery_strings").unwrap().f64().unwrap();
    assert_eq!((s.get(0), s.get(1)), (Some(1.0), Some(5.0)));
    // File metadata names the sweep and the backend.
    let part = hevx::sweep::parts(&out).unwrap()[0].clone();
    let bytes = std::fs::read(&part).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(
        text.contains("fingerprint")
            && text.contains("sweep_text")
            && text.contains("CPU reference")
    );
}
