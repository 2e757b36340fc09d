//! Sweeps under the faults of a cluster: processes killed at seeded random moments and resumed,
//! SIGTERM finishing the chunk in flight, four concurrent array tasks sharing one output
//! folder, two processes on one shard, inputs edited between runs, damaged parts, incomplete
//! or mixed merges. The reference every time is the same sweep run once, uninterrupted.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use polars::prelude::*;

mod common;
use common::{hevx, run, write};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// 12 designs on two short cycles, two designs a chunk: six parts, a few seconds on the CPU.
fn small_sweep(dir: &Path, base: &Path, cycles: &str) -> PathBuf {
    sweep_file(dir, base, cycles, 2)
}

fn sweep_file(dir: &Path, base: &Path, cycles: &str, chunk: usize) -> PathBuf {
    write(
        dir,
        "small.toml",
        &format!(
            "base = \"{}\"\ncycles = {cycles}\ncontroller = \"pmp\"\nchunk_designs = {chunk}\n[axes]\n\
             \"engine.displacement_l\" = [1.4, 2.2, 3.0]\n\
             \"isa.peak_power_kw\" = {{ from = 10.0, to = 40.0, steps = 4 }}\n",
            base.display()
        ),
    )
}

fn copy_base(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(format!(
        "{}/designs/baseline.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    write(dir, "base.toml", &text)
}

fn sweep_args<'a>(sweep: &'a str, out: &'a str) -> Vec<&'a str> {
    vec!["sweep", sweep, "--backend", "cpu", "--out", out]
}

fn merge_to(dirs: &[&Path], out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<String> = vec!["merge".into()];
    args.extend(dirs.iter().map(|d| d.to_string_lossy().into_owned()));
    args.extend(["--out".into(), out.to_string_lossy().into_owned()]);
    args.extend(extra.iter().map(|s| s.to_string()));
    hevx().args(&args).output().unwrap()
}

fn read(path: &Path) -> DataFrame {
    ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap()
}

fn merged(dir: &Path, name: &str) -> DataFrame {
    let out = dir.parent().unwrap().join(name);
    let o = merge_to(&[dir], &out, &[]);
    assert!(
        o.status.success(),
        "merge {}: {}",
        dir.display(),
        stderr(&o)
    );
    read(&out)
}

fn metadata(path: &Path) -> std::collections::BTreeMap<String, String> {
    hevx::sweep::read_part(path).unwrap().1
}

/// SplitMix64: the kill moments are drawn from a fixed seed, so a failure can be replayed.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{sig}");
}

fn recorded_parts(out: &Path) -> usize {
    let Ok(rd) = std::fs::read_dir(out) else {
        return 0;
    };
    rd.flatten()
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.starts_with("manifest-shard-") && n.ends_with(".json")
        })
        .map(|e| {
            let m: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap_or_default())
                    .unwrap_or(serde_json::Value::Null);
            m["parts"].as_object().map_or(0, |p| p.len())
        })
        .sum()
}

#[test]
fn killed_at_random_moments_and_resumed_equals_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let base = copy_base(dir.path());
    // One design a chunk, so that the kills fall at every stage of the run.
    let sweep = sweep_file(dir.path(), &base, "[\"nycc\", \"sc03\"]", 1);
    let s = sweep.to_str().unwrap();
    let full = dir.path().join("full");
    let t0 = Instant::now();
    let o = run(&sweep_args(s, full.to_str().unwrap()));
    assert!(o.status.success(), "{}", stderr(&o));
    let whole_s = t0.elapsed().as_secs_f64();
    let reference = merged(&full, "full.parquet");
    assert_eq!(reference.height(), 12);

    let killed = dir.path().join("killed");
    let k = killed.to_str().unwrap();
    let mut rng = Rng(20261222);
    let mut kills = 0;
    for _ in 0..12 {
        // A moment within what is left of the work, so that the runs never finish on their own.
        let left = 1.0 - recorded_parts(&killed) as f64 / 12.0;
        let wait = Duration::from_secs_f64(rng.next_f64() * whole_s * left.max(1.0 / 12.0) * 0.6);
        let mut child = hevx()
            .args(sweep_args(s, k))
            .arg("--resume")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(wait);
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(
        kills >= 10,
        "only {kills} of 12 runs were still going when killed"
    );
    let o = run(&[sweep_args(s, k), vec!["--resume"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let resumed = merged(&killed, "killed.parquet");
    assert!(resumed.equals_missing(&reference), "{resumed}\n{reference}");
}

#[test]
fn sigterm_finishes_the_chunk_in_flight_and_exits_75() {
    let dir = tempfile::tempdir().unwrap();
    let base = copy_base(dir.path());
    let sweep = small_sweep(dir.path(), &base, "[\"udds\"]");
    let s = sweep.to_str().unwrap();
    let out = dir.path().join("o");
    let child = hevx()
        .args(sweep_args(s, out.to_str().unwrap()))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first part: the second chunk is then in flight.
    let t0 = Instant::now();
    while recorded_parts(&out) == 0 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no part written");
        std::thread::sleep(Duration::from_millis(5));
    }
    let seen = recorded_parts(&out);
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(75), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    let after = recorded_parts(&out);
    assert!(
        after > seen && after < 6,
        "{seen} parts at the signal, {after} after: the chunk in flight was not finished"
    );
    // A second signal stops at once, leaving only complete parts.
    let child = hevx()
        .args(sweep_args(s, out.to_str().unwrap()))
        .arg("--resume")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "TERM");
    std::thread::sleep(Duration::from_millis(50));
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(75), "{}", stderr(&o));
    let o = merge_to(&[&out], &dir.path().join("p.parquet"), &["--allow-partial"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Resumed to the end, it equals one uninterrupted run.
    let o = run(&[sweep_args(s, out.to_str().unwrap()), vec!["--resume"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let full = dir.path().join("full");
    assert!(run(&sweep_args(s, full.to_str().unwrap())).status.success());
    assert!(merged(&out, "a.parquet").equals_missing(&merged(&full, "b.parquet")));
}

#[test]
fn four_array_tasks_in_one_folder_merge_to_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let base = copy_base(dir.path());
    let sweep = small_sweep(dir.path(), &base, "[\"nycc\", \"sc03\"]");
    let s = sweep.to_str().unwrap();
    let single = dir.path().join("single");
    assert!(run(&sweep_args(s, single.to_str().unwrap()))
        .status
        .success());
    let reference = merged(&single, "single.parquet");
    // The cluster recipe: every array task runs the same line, started together; a Slurm
    // array 1-4 (SLURM_ARRAY_TASK_MIN = 1) for three of the trials, a Kubernetes Indexed Job
    // for the fourth.
    for trial in 0..4 {
        let shared = dir.path().join(format!("shared-{trial}"));
        let d = shared.to_str().unwrap();
        let children: Vec<Child> = (0..4)
            .map(|task| {
                let mut c = hevx();
                c.args([
                    "sweep",
                    s,
                    "--backend",
                    "cpu",
                    "--shard",
                    "auto",
                    "--resume",
                ])
                .args(["--out", d]);
                if trial < 3 {
                    c.env("SLURM_ARRAY_TASK_ID", (task + 1).to_string())
                        .env("SLURM_ARRAY_TASK_COUNT", "4")
                        .env("SLURM_ARRAY_TASK_MIN", "1");
                } else {
                    c.env("JOB_COMPLETION_INDEX", task.to_string())
                        .args(["--shard-count", "4"]);
                }
                c.stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(o.status.success(), "trial {trial}: {}", stderr(&o));
        }
        let m = merged(&shared, &format!("shared-{trial}.parquet"));
        assert!(
            m.equals_missing(&reference),
            "trial {trial}:\n{m}\n{reference}"
        );
    }
    // A second process on a shard that is being written is refused, and does no harm.
    let busy = dir.path().join("busy");
    let b = busy.to_str().unwrap();
    let first = hevx()
        .args(sweep_args(s, b))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !busy.join(".lock-shard-0001-of-0001").exists() {
        assert!(t0.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(100));
    let o = run(&[sweep_args(s, b), vec!["--resume"]].concat());
    assert!(
        !o.status.success(),
        "a second writer of one shard was let in"
    );
    assert!(
        stderr(&o).contains("another hevx process"),
        "{}",
        stderr(&o)
    );
    assert!(first.wait_with_output().unwrap().status.success());
    assert!(merged(&busy, "busy.parquet").equals_missing(&reference));
}

#[test]
fn edited_inputs_are_refused_on_resume_and_damaged_parts_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let base = copy_base(dir.path());
    let csv = write(
        dir.path(),
        "hill.csv",
        "time_s,speed_mps,grade\n0,0,0\n10,8,0.01\n40,12,0.02\n60,6,0\n70,0,0\n",
    );
    let sweep = small_sweep(
        dir.path(),
        &base,
        &format!("[\"nycc\", \"{}\"]", csv.display()),
    );
    let s = sweep.to_str().unwrap();
    let out = dir.path().join("o");
    let o_ = out.to_str().unwrap();
    let o = run(&[sweep_args(s, o_), vec!["--limit", "6"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    // An incomplete folder is not merged, unless asked, and then says what is missing.
    let part_file = dir.path().join("partial.parquet");
    let o = merge_to(&[&out], &part_file, &[]);
    assert!(!o.status.success() && !part_file.exists());
    assert!(
        stderr(&o).contains("6 of the sweep's 12 designs"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("chunk 3"), "{}", stderr(&o));
    let o = merge_to(&[&out], &part_file, &["--allow-partial"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&part_file).height(), 6);
    assert!(metadata(&part_file)["missing"].contains("chunk 3"));
    // The base design edited between runs: refused, naming it.
    let text = std::fs::read_to_string(&base).unwrap();
    std::fs::write(
        &base,
        text.replace("drag_coefficient = 0.30", "drag_coefficient = 0.25"),
    )
    .unwrap();
    assert_ne!(std::fs::read_to_string(&base).unwrap(), text, "edit took");
    let o = run(&[sweep_args(s, o_), vec!["--resume"]].concat());
    assert!(!o.status.success());
    assert!(stderr(&o).contains("base design"), "{}", stderr(&o));
    std::fs::write(&base, &text).unwrap();
    // The cycle CSV edited: refused, naming the cycle.
    let c = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, c.replace("40,12,0.02", "40,13,0.02")).unwrap();
    let o = run(&[sweep_args(s, o_), vec!["--resume"]].concat());
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("cycle hill's samples"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&csv, &c).unwrap();
    // Back as they were, the run resumes; then damage three parts and resume again.
    let o = run(&[sweep_args(s, o_), vec!["--resume"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let reference = merged(&out, "ref.parquet");
    let parts = hevx::sweep::parts(&out).unwrap();
    assert_eq!(parts.len(), 6);
    let bytes = std::fs::read(&parts[1]).unwrap();
    std::fs::write(&parts[1], &bytes[..bytes.len() / 2]).unwrap(); // truncated
    std::fs::write(&parts[2], b"").unwrap(); // empty
    let mut flipped = std::fs::read(&parts[4]).unwrap();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10; // one bit
    std::fs::write(&parts[4], &flipped).unwrap();
    let o = merge_to(&[&out], &dir.path().join("bad.parquet"), &[]);
    assert!(!o.status.success(), "damaged parts merged");
    let o = run(&[sweep_args(s, o_), vec!["--resume"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.matches("computing it again").count(), 3, "{e}");
    assert!(merged(&out, "fixed.parquet").equals_missing(&reference));
    // A part copied in from another sweep is refused by merge.
    let other = write(
        dir.path(),
        "other.toml",
        &std::fs::read_to_string(&sweep)
            .unwrap()
            .replace("[1.4, 2.2, 3.0]", "[1.5, 2.2, 3.0]"),
    );
    let od = dir.path().join("other");
    assert!(
        run(&sweep_args(other.to_str().unwrap(), od.to_str().unwrap()))
            .status
            .success()
    );
    let foreign = hevx::sweep::parts(&od).unwrap()[0].clone();
    std::fs::copy(&foreign, &parts[0]).unwrap();
    let o = merge_to(&[&out], &dir.path().join("mixed.parquet"), &[]);
    assert!(!o.status.success(), "a foreign part merged");
    // Two folders of different sweeps are refused.
    let o = merge_to(&[&od, &out], &dir.path().join("two.parquet"), &[]);
    assert!(
        !o.status.success() && stderr(&o).contains("another sweep"),
        "{}",
        stderr(&o)
    );
    // The same folder twice is refused.
    let o = merge_to(&[&od, &od], &dir.path().join("twice.parquet"), &[]);
    assert!(
        !o.status.success() && stderr(&o).contains("more than once"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn merged_files_carry_their_provenance_and_soc_corrected_economy() {
    let dir = tempfile::tempdir().unwrap();
    let base = copy_base(dir.path());
    let sweep = small_sweep(dir.path(), &base, "[\"udds\", \"hwfet\"]");
    let out = dir.path().join("o");
    let o = run(&sweep_args(sweep.to_str().unwrap(), out.to_str().unwrap()));
    assert!(o.status.success(), "{}", stderr(&o));
    let file = dir.path().join("m.parquet");
    assert!(merge_to(&[&out], &file, &[]).status.success());
    let meta = metadata(&file);
    for key in [
        "hevx_version",
        "hevx_commit",
        "fingerprint",
        "fingerprint_inputs",
        "sweep_text",
        "backend",
        "adapter",
    ] {
        assert!(
            meta.get(key).is_some_and(|v| !v.is_empty()),
            "{key} missing: {meta:?}"
        );
    }
    assert_eq!(meta["designs_merged"], "12");
    assert_eq!(meta["missing"], "");
    let inputs: serde_json::Value = serde_json::from_str(&meta["fingerprint_inputs"]).unwrap();
    for key in [
        "sweep_text",
        "base_design",
        "cycle:udds",
        "cycle:hwfet",
        "control",
        "hevx",
    ] {
        assert!(
            inputs.get(key).is_some(),
            "{key} not fingerprinted: {inputs}"
        );
    }
    // The SOC correction by hand: ΔE = Q·(SOC₀ − SOC_f)·U_o(mean SOC) with the baseline pack
    // (5 strings × 2.2 A·h, 180 cells of 1.35 V full and 0.20 V slope), charged at 0.27 of
    // gasoline's 42.8 MJ/kg.
    let df = read(&file);
    let col = |c: &str| -> Vec<f64> {
        df.column(c)
            .unwrap()
            .f64()
            .unwrap()
            .iter()
            .map(|x| x.unwrap_or(f64::NAN))
            .collect()
    };
    let (fuel, soc, corr, mpg, mpg_c) = (
        col("udds_fuel_kg"),
        col("udds_soc_final"),
        col("udds_fuel_soc_corrected_kg"),
        col("udds_mpg"),
        col("udds_mpg_soc_corrected"),
    );
    let q = 5.0 * 2.2 * 3600.0;
    for i in 0..df.height() {
        let mean = 0.5 * (0.70 + soc[i]);
        let u = 180.0 * (1.35 - 0.20 * (1.0 - mean));
        let want = fuel[i] + q * (0.70 - soc[i]) * u / (0.27 * 42.8e6);
        assert!(
            (corr[i] - want).abs() < 1e-12,
            "row {i}: {} vs {want}",
            corr[i]
        );
        assert!((mpg_c[i] - mpg[i] * fuel[i] / want).abs() < 1e-9 * mpg[i]);
    }
    let h = col("hwfet_mpg_soc_corrected");
    let c = col("mpg_combined_soc_corrected");
    for i in 0..df.height() {
        assert!((c[i] - 1.0 / (0.55 / mpg_c[i] + 0.45 / h[i])).abs() < 1e-9);
    }
    assert!(df.column("udds_lambda0_kg").is_ok());
    assert!(df.column("engine_displacement_l").is_ok());
}
