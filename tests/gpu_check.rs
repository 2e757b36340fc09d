//! `scripts/gpu-check.sh` end to end at a CI size (8 sizings validated, 16 benched): every
//! step's JSON is written and parses, says what it was asked (the sizings, the cycles), the
//! summary names the adapter and the parity verdict, and the exit status is the verdict's.
//! A count that is not one is refused before anything runs.

use std::path::Path;
use std::process::Command;

fn script() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/gpu-check.sh")
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_gpu_check_runs_end_to_end_at_a_small_size() {
    if hevx::gpu::test_context().is_none() {
        return;
    }
    let out = std::env::temp_dir().join(format!("hevx-gpu-check-{}", std::process::id()));
    std::fs::remove_dir_all(&out).ok();
    let run = Command::new("bash")
        .arg(script())
        .arg(&out)
        .env("HEVX_BIN", env!("CARGO_BIN_EXE_hevx"))
        .env("HEVX_CHECK_VALIDATE", "8")
        .env("HEVX_CHECK_BENCH", "16")
        .output()
        .expect("bash runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "exit {:?}\n{stdout}\n{stderr}",
        run.status.code()
    );
    let adapters = json(&out.join("adapters.json"));
    assert!(
        adapters["adapters"]
            .as_array()
            .is_some_and(|a| !a.is_empty()),
        "{adapters}"
    );
    let v = json(&out.join("validate.json"));
    assert_eq!(v["designs"], 8);
    assert_eq!(v["cycles"], serde_json::json!(["udds", "hwfet", "nycc"]));
    assert!(v["report"]["compared"].as_u64().unwrap() > 0, "{v}");
    for (name, cycles) in [
        ("bench-udds", serde_json::json!(["udds"])),
        ("bench-udds-hwfet", serde_json::json!(["udds", "hwfet"])),
    ] {
        let b = json(&out.join(format!("{name}.json")));
        assert_eq!(b["designs"], 16, "{name}");
        assert_eq!(b["cycles"], cycles, "{name}");
        assert_eq!(b["backend"], "gpu", "{name}");
        assert!(b["designs_per_s"].as_f64().unwrap() > 0.0, "{name}");
        assert!(b["gpu_march_workgroup"].as_u64().unwrap() >= 1, "{name}");
    }
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert!(
        summary.contains(v["adapter"].as_str().unwrap()),
        "{summary}"
    );
    assert!(summary.contains("parity: held"), "{summary}");
    assert_eq!(stdout, summary);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_count_that_is_not_one_is_refused() {
    let out = std::env::temp_dir().join(format!("hevx-gpu-check-bad-{}", std::process::id()));
    let run = Command::new("bash")
        .arg(script())
        .arg(&out)
        .env("HEVX_BIN", env!("CARGO_BIN_EXE_hevx"))
        .env("HEVX_CHECK_BENCH", "lots")
        .output()
        .expect("bash runs");
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("HEVX_CHECK_BENCH") && stderr.contains("`lots`"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing is written");
}
