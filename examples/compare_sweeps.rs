//! Two sweeps' merged results (e.g. the same sweep file on `--backend gpu` and `--backend cpu`)
//! compared design by design: verdicts, relative fuel difference per cycle (max and 99th
//! percentile over the designs both call feasible), and the first file's infeasible designs by
//! reason. Measures, asserts nothing.
//!
//! `cargo run --release --example compare_sweeps -- A.parquet B.parquet [cycles=udds,hwfet]`

use polars::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// Column `name` of `df` cast to `dtype` (the file's own type may differ: an integer id, …).
fn column(df: &DataFrame, name: &str, dtype: DataType) -> Column {
    df.column(name)
        .and_then(|c| c.cast(&dtype))
        .unwrap_or_else(|e| panic!("column {name}: {e}"))
}

fn f64s(df: &DataFrame, name: &str) -> Vec<Option<f64>> {
    let c = column(df, name, DataType::Float64);
    c.f64().expect("f64").iter().collect()
}

fn bools(df: &DataFrame, name: &str) -> Vec<bool> {
    let c = column(df, name, DataType::Boolean);
    let b = c.bool().expect("bool");
    b.iter().map(|b| b.unwrap_or(false)).collect()
}

fn strs(df: &DataFrame, name: &str) -> Vec<String> {
    let c = column(df, name, DataType::String);
    let s = c.str().expect("str");
    s.iter().map(|s| s.unwrap_or("").to_string()).collect()
}

struct Run {
    id: Vec<u64>,
    feasible: Vec<bool>,
    reason: Vec<String>,
    strings: Vec<Option<f64>>,
    isa_kw: Vec<Option<f64>>,
    fuel: Vec<Vec<Option<f64>>>,
    /// (mpg_combined, accel_0_60_s) of the row labelled `baseline`, if any.
    baseline: Option<(Option<f64>, Option<f64>)>,
}

fn load(path: &str, cycles: &[String]) -> Run {
    let df = hevx::analysis::pareto::read_parquet(Path::new(path)).expect("a results file");
    let names = strs(&df, "design");
    let (mpg, accel) = (f64s(&df, "mpg_combined"), f64s(&df, "accel_0_60_s"));
    let baseline = names
        .iter()
        .position(|n| n == "baseline")
        .map(|i| (mpg[i], accel[i]));
    Run {
        baseline,
        id: f64s(&df, "design_id")
            .iter()
            .map(|x| x.expect("an id") as u64)
            .collect(),
        feasible: bools(&df, "feasible"),
        reason: strs(&df, "infeasible_reason"),
        strings: f64s(&df, "battery.strings"),
        isa_kw: f64s(&df, "isa.peak_power_kw"),
        fuel: cycles
            .iter()
            .map(|c| f64s(&df, &format!("{c}_fuel_kg")))
            .collect(),
    }
}

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let (a, b) = (arg(1).expect("A.parquet"), arg(2).expect("B.parquet"));
    let cycles: Vec<String> = arg(3)
        .unwrap_or_else(|| "udds,hwfet".into())
        .split(',')
        .map(str::to_string)
        .collect();
    let (ra, rb) = (load(&a, &cycles), load(&b, &cycles));
    let at: HashMap<u64, usize> = rb.id.iter().enumerate().map(|(i, &d)| (d, i)).collect();
    let mut both = 0;
    let mut disagree = Vec::new();
    let mut diffs: Vec<Vec<f64>> = vec![Vec::new(); cycles.len()];
    for (i, d) in ra.id.iter().enumerate() {
        let Some(&j) = at.get(d) else {
            println!("design {d}: only in {a}");
            continue;
        };
        if ra.feasible[i] != rb.feasible[j] {
            disagree.push(format!(
                "design {d}: {a} {} ({}), {b} {} ({})",
                ra.feasible[i], ra.reason[i], rb.feasible[j], rb.reason[j]
            ));
        }
        if ra.feasible[i] && rb.feasible[j] {
            both += 1;
            for (k, dk) in diffs.iter_mut().enumerate() {
                if let (Some(x), Some(y)) = (ra.fuel[k][i], rb.fuel[k][j]) {
                    dk.push((x / y - 1.0).abs());
                }
            }
        }
    }
    println!(
        "designs {} and {}, feasible on both {both}",
        ra.id.len(),
        rb.id.len()
    );
    for (k, c) in cycles.iter().enumerate() {
        let v = &mut diffs[k];
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            continue;
        }
        let p99 = v[((v.len() as f64 * 0.99).ceil() as usize).min(v.len()) - 1];
        println!(
            "{c}: relative fuel difference max {:.3} %, p99 {:.3} % over {} designs",
            100.0 * v[v.len() - 1],
            100.0 * p99,
            v.len()
        );
    }
    println!("verdicts apart: {}", disagree.len());
    if let Some((m, t)) = ra.baseline {
        println!("{a} baseline: mpg_combined {m:?}, accel_0_60_s {t:?}");
    }
    for s in &disagree {
        println!("  {s}");
    }
    let mut reasons: HashMap<String, (usize, usize, usize)> = HashMap::new();
    for i in 0..ra.id.len() {
        if !ra.feasible[i] {
            let key = if ra.reason[i].contains("shooting did not reach") {
                "shooting did not land within the tolerance"
            } else if ra.reason[i].contains("cannot be made charge-sustaining") {
                "cannot be made charge-sustaining"
            } else if ra.reason[i].contains("unmet") || ra.reason[i].contains("follow") {
                "cannot follow a cycle"
            } else {
                "other"
            };
            let e = reasons.entry(key.to_string()).or_default();
            e.0 += 1;
            e.1 += usize::from(ra.strings[i] == Some(1.0));
            e.2 += usize::from(ra.isa_kw[i] == Some(0.0));
        }
    }
    let mut r: Vec<_> = reasons.into_iter().collect();
    r.sort();
    for (k, (n, single, conventional)) in r {
        println!(
            "{a} infeasible: {n} {k} ({single} of them single-string, {conventional} without an ISA)"
        );
    }
}
