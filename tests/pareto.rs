//! Pareto correctness: the ranks computed through Polars equal an independent
//! brute-force O(n²) dominance check for 2, 3 and 4 objectives with mixed senses, on coarse-grid
//! data full of ties and exact duplicates; SQL filters and expression objectives select and rank
//! what the same predicate evaluated row by row in Rust selects; infeasible and incomplete rows are
//! handled as documented; `run_pareto` round-trips through Parquet with its provenance and
//! rejects bad input clearly, before writing anything.

use std::collections::HashMap;
use std::path::Path;

use hevx::analysis::pareto::{filter_expr, pareto_ranks, parse_objectives, Objective, Sense};
use hevx::cli::pareto::run_pareto;
use hevx::eval::cpu::SplitMix64;
use polars::prelude::*;

/// Independent reference: does `a` dominate `b` under the senses (better or equal in every
/// objective, strictly better in one)?
fn dominates(a: &[f64], b: &[f64], senses: &[Sense]) -> bool {
    let mut strictly = false;
    for ((x, y), s) in a.iter().zip(b).zip(senses) {
        let (better, worse) = match s {
            Sense::Max => (x > y, x < y),
            Sense::Min => (x < y, x > y),
        };
        if worse {
            return false;
        }
        strictly |= better;
    }
    strictly
}

/// Brute-force fronts: front 1 = points dominated by no one; front k = points not dominated by
/// any point left once fronts 1..k-1 are removed.
fn brute_fronts(points: &[Vec<f64>], senses: &[Sense]) -> Vec<u32> {
    let n = points.len();
    let mut rank = vec![0u32; n];
    let mut front = 0;
    let mut left = n;
    while left > 0 {
        front += 1;
        let current: Vec<usize> = (0..n)
            .filter(|&i| rank[i] == 0)
            .filter(|&i| !(0..n).any(|j| rank[j] == 0 && dominates(&points[j], &points[i], senses)))
            .collect();
        assert!(!current.is_empty());
        for &i in &current {
            rank[i] = front;
        }
        left -= current.len();
    }
    rank
}

struct Data {
    df: DataFrame,
    /// Per row: objective values (None = null; NaN kept as NaN).
    values: Vec<Vec<Option<f64>>>,
    feasible: Vec<bool>,
    ok: Vec<bool>,
    x_filter: Vec<f64>,
}

/// `n` rows of `k` objectives `o0..o{k-1}` on a coarse grid (values 0..grid), plus `design_id`,
/// `feasible` (~15 % false), `ok` (a boolean for filters), `x` (a number for filters), `note` (a
/// string column) and a few null / NaN objective values.
fn random_data(seed: u64, n: usize, k: usize, grid: f64, holes: bool) -> Data {
    let mut rng = SplitMix64(seed);
    let mut values: Vec<Vec<Option<f64>>> = Vec::new();
    let mut feasible = Vec::new();
    let mut ok = Vec::new();
    let mut x_filter = Vec::new();
    for i in 0..n {
        let mut row: Vec<Option<f64>> = (0..k)
            .map(|_| Some((rng.next_f64() * grid).floor() * 0.5))
            .collect();
        // Exact duplicates of an earlier row, on purpose.
        if i > 10 && rng.next_f64() < 0.1 {
            row = values[(rng.next_u64() % i as u64) as usize].clone();
        }
        if holes && rng.next_f64() < 0.03 {
            let j = (rng.next_u64() % k as u64) as usize;
            row[j] = if rng.next_f64() < 0.5 {
                None
            } else {
                Some(f64::NAN)
            };
        }
        values.push(row);
        feasible.push(rng.next_f64() >= 0.15);
        ok.push(rng.next_f64() < 0.7);
        x_filter.push((rng.next_f64() * 10.0).floor());
    }
    let mut cols = vec![Column::new(
        "design_id".into(),
        (0..n as u32).collect::<Vec<_>>(),
    )];
    for j in 0..k {
        let c: Vec<Option<f64>> = values.iter().map(|r| r[j]).collect();
        cols.push(Column::new(format!("o{j}").into(), c));
    }
    cols.push(Column::new("feasible".into(), feasible.clone()));
    cols.push(Column::new("ok".into(), ok.clone()));
    cols.push(Column::new("x".into(), x_filter.clone()));
    cols.push(Column::new(
        "note".into(),
        (0..n).map(|i| format!("n{}", i % 7)).collect::<Vec<_>>(),
    ));
    Data {
        df: DataFrame::new(n, cols).unwrap(),
        values,
        feasible,
        ok,
        x_filter,
    }
}

fn u32s(df: &DataFrame, name: &str) -> Vec<u32> {
    df.column(name)
        .unwrap()
        .u32()
        .unwrap()
        .into_no_null_iter()
        .collect()
}

fn f64s(df: &DataFrame, name: &str) -> Vec<f64> {
    df.column(name)
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect()
}

/// Checks `ranked` (from `pareto_ranks`) against the brute force over the rows `keep` selects.
fn check_against_brute_force(
    data: &Data,
    objectives: &[Objective],
    ranked: &DataFrame,
    keep: impl Fn(usize) -> bool,
) {
    let senses: Vec<Sense> = objectives.iter().map(|o| o.sense).collect();
    let cols: Vec<usize> = objectives
        .iter()
        .map(|o| o.column[1..].parse().unwrap())
        .collect();
    let expected_rows: Vec<usize> = (0..data.values.len())
        .filter(|&i| keep(i))
        .filter(|&i| {
            cols.iter()
                .all(|&j| data.values[i][j].is_some_and(|v| !v.is_nan()))
        })
        .collect();
    let points: Vec<Vec<f64>> = expected_rows
        .iter()
        .map(|&i| cols.iter().map(|&j| data.values[i][j].unwrap()).collect())
        .collect();
    let expected = brute_fronts(&points, &senses);
    let expected: HashMap<u32, u32> = expected_rows
        .iter()
        .zip(&expected)
        .map(|(&i, &r)| (i as u32, r))
        .collect();

    let ids = u32s(ranked, "design_id");
    let rank = u32s(ranked, "rank");
    assert_eq!(ids.len(), expected.len(), "ranked rows");
    let got: HashMap<u32, u32> = ids.iter().copied().zip(rank.iter().copied()).collect();
    assert_eq!(got.len(), ids.len(), "a design appears twice");
    for (id, r) in &expected {
        assert_eq!(got.get(id), Some(r), "design {id}: rank");
    }
    assert!(rank.contains(&1));
    assert!(
        *rank.iter().max().unwrap() >= 3,
        "the test data should have several fronts"
    );

    // Exact duplicates share a rank (and the data does contain some).
    let mut by_point: HashMap<Vec<u64>, u32> = HashMap::new();
    let mut dups = 0;
    for (&i, &r) in ids.iter().zip(&rank) {
        let key: Vec<u64> = cols
            .iter()
            .map(|&j| data.values[i as usize][j].unwrap().to_bits())
            .collect();
        if let Some(&other) = by_point.get(&key) {
            dups += 1;
            assert_eq!(other, r, "duplicates of design {i} in different fronts");
        }
        by_point.insert(key, r);
    }
    assert!(dups > 0, "the test data should contain exact duplicates");

    // Sorted by rank, then by the first objective, best first.
    let first = f64s(ranked, &objectives[0].column);
    for w in 1..ids.len() {
        assert!(rank[w - 1] <= rank[w], "not sorted by rank");
        if rank[w - 1] == rank[w] {
            match objectives[0].sense {
                Sense::Max => assert!(first[w - 1] >= first[w]),
                Sense::Min => assert!(first[w - 1] <= first[w]),
            }
        }
    }
}

#[test]
fn ranks_equal_brute_force_for_2_3_4_objectives() {
    for (k, spec, n, grid, seed) in [
        (2, "max:o0,min:o1", 500, 12.0, 1),
        (2, "min:o0,min:o1", 300, 6.0, 2),
        (3, "max:o0,min:o1,max:o2", 400, 7.0, 3),
        (3, "min:o2,max:o1,min:o0", 250, 5.0, 4),
        (4, "max:o0,min:o1,max:o2,min:o3", 300, 5.0, 5),
        (4, "min:o3,min:o0,max:o1,max:o2", 200, 4.0, 6),
    ] {
        let data = random_data(seed, n, k, grid, true);
        let objectives = parse_objectives(spec).unwrap();
        let ranked = pareto_ranks(&data.df, &objectives, None).unwrap();
        check_against_brute_force(&data, &objectives, &ranked, |i| data.feasible[i]);
        // Every input column is kept, `rank` is added last as u32.
        let mut names: Vec<String> = data
            .df
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        names.push("rank".into());
        let got: Vec<String> = ranked
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(got, names);
        assert_eq!(ranked.column("rank").unwrap().dtype(), &DataType::UInt32);
    }
}

#[test]
fn objective_subsets_ignore_nulls_in_unused_columns() {
    // Ranking on o0, o1 only: a NaN / null in o2 does not drop the row.
    let data = random_data(9, 300, 3, 6.0, true);
    let objectives = parse_objectives("min:o0,max:o1").unwrap();
    let ranked = pareto_ranks(&data.df, &objectives, None).unwrap();
    check_against_brute_force(&data, &objectives, &ranked, |i| data.feasible[i]);
}

#[test]
fn infeasible_rows_are_excluded_and_all_rows_count_without_the_column() {
    let data = random_data(21, 300, 2, 8.0, false);
    let objectives = parse_objectives("max:o0,min:o1").unwrap();
    let ranked = pareto_ranks(&data.df, &objectives, None).unwrap();
    let feasible = data.feasible.iter().filter(|&&f| f).count();
    assert!(feasible < data.values.len());
    assert_eq!(ranked.height(), feasible);
    assert!(ranked
        .column("feasible")
        .unwrap()
        .bool()
        .unwrap()
        .iter()
        .all(|f| f == Some(true)));
    // Without a `feasible` column every row is ranked.
    let all = data.df.drop("feasible").unwrap();
    let ranked = pareto_ranks(&all, &objectives, None).unwrap();
    assert_eq!(ranked.height(), data.values.len());
    check_against_brute_force(&data, &objectives, &ranked, |_| true);
}

#[test]
fn filter_removes_what_it_should() {
    let data = random_data(31, 400, 3, 6.0, true);
    let objectives = parse_objectives("max:o0,min:o1,min:o2").unwrap();
    let ranked = pareto_ranks(
        &data.df,
        &objectives,
        Some("x < 7 and ok and note != 'n3' and x >= 1"),
    )
    .unwrap();
    check_against_brute_force(&data, &objectives, &ranked, |i| {
        data.feasible[i]
            && data.x_filter[i] < 7.0
            && data.x_filter[i] >= 1.0
            && data.ok[i]
            && i % 7 != 3
    });
    let ranked = pareto_ranks(&data.df, &objectives, Some("not ok and x = 4")).unwrap();
    let ids = u32s(&ranked, "design_id");
    assert!(!ids.is_empty());
    for id in ids {
        let i = id as usize;
        assert!(data.feasible[i] && !data.ok[i] && data.x_filter[i] == 4.0);
    }
    // `or`, parentheses, `IN`, `BETWEEN` and arithmetic.
    let ranked = pareto_ranks(
        &data.df,
        &objectives,
        Some("(x < 2 or x >= 8) and note in ('n1', 'n2') or (x between 4 and 5 and not ok)"),
    )
    .unwrap();
    check_against_brute_force(&data, &objectives, &ranked, |i| {
        let (x, note) = (data.x_filter[i], i % 7);
        data.feasible[i]
            && ((!(2.0..8.0).contains(&x) && (note == 1 || note == 2))
                || ((4.0..=5.0).contains(&x) && !data.ok[i]))
    });
    let ranked = pareto_ranks(&data.df, &objectives, Some("x * 2 + 1 > 12 or ok")).unwrap();
    check_against_brute_force(&data, &objectives, &ranked, |i| {
        data.feasible[i] && (data.x_filter[i] * 2.0 + 1.0 > 12.0 || data.ok[i])
    });
    // A filter nothing passes gives an empty frame, still with `rank`.
    let none = pareto_ranks(&data.df, &objectives, Some("x > 100")).unwrap();
    assert_eq!(none.height(), 0);
    assert!(none.column("rank").is_ok());
}

#[test]
fn bad_objectives_and_filters_name_the_token() {
    let data = random_data(41, 20, 2, 4.0, false);
    let df = &data.df;
    let err = |objs: &str, filter: Option<&str>| -> String {
        match parse_objectives(objs) {
            Err(e) => e.to_string(),
            Ok(o) => pareto_ranks(df, &o, filter).unwrap_err().to_string(),
        }
    };
    for (objs, filter, needles) in [
        ("max:o0,best:o1", None, vec!["`best`"]),
        ("max:o0;min:o1", None, vec!["max:o0;min:o1"]),
        (
            "max:o0,min:mpg",
            None,
            vec!["`mpg`", "available", "design_id", "o1"],
        ),
        ("max:o0,min:note", None, vec!["`note`", "not numeric"]),
        (
            "max:o0,min:o1",
            Some("x <"),
            vec!["not a valid SQL expression", "end of the expression"],
        ),
        (
            "max:o0,min:o1",
            Some("x => 3"),
            vec!["not a valid SQL expression"],
        ),
        (
            "max:o0,min:o1",
            Some("speed < 3"),
            vec!["`speed`", "available"],
        ),
        ("max:o0,min:o1", Some("x"), vec!["`x`", "not boolean"]),
        ("max:o0,min:o1", Some("note < 3"), vec!["`note < 3`", "str"]),
        (
            "max:o0,min:o1",
            Some("ok > 3 3"),
            vec!["not a valid SQL expression", "3"],
        ),
        ("max:o0,min:o1", Some("x < 3 ok"), vec!["unexpected `ok`"]),
        (
            "max:o0,min:least(o0, speed)",
            None,
            vec!["`speed`", "available"],
        ),
    ] {
        let e = err(objs, filter);
        for n in needles {
            assert!(e.contains(n), "{objs} / {filter:?}: `{e}` lacks {n}");
        }
    }
    // Quoted names, exponents and strings.
    let odd = DataFrame::new(
        1,
        vec![
            Column::new("a.b".into(), [1.0]),
            Column::new("odd name".into(), ["x"]),
        ],
    )
    .unwrap();
    assert!(filter_expr(r#""a.b" >= -2.5e-1 and `odd name` = 'x'"#, odd.schema()).is_ok());
}

#[test]
fn expression_objectives_rank_like_a_precomputed_column() {
    // `max:least(o0, o1)` ranks exactly as a column holding min(o0, o1) computed here.
    let data = random_data(51, 300, 3, 6.0, false);
    let least: Vec<Option<f64>> = data
        .values
        .iter()
        .map(|r| Some(r[0].unwrap().min(r[1].unwrap())))
        .collect();
    let mut df = data.df.clone();
    df.with_column(Column::new("least01".into(), least))
        .unwrap();
    let by_expr = pareto_ranks(
        &df,
        &parse_objectives("max:least(o0, o1),min:o2").unwrap(),
        None,
    )
    .unwrap();
    let by_col = pareto_ranks(&df, &parse_objectives("max:least01,min:o2").unwrap(), None).unwrap();
    assert_eq!(u32s(&by_expr, "design_id"), u32s(&by_col, "design_id"));
    assert_eq!(u32s(&by_expr, "rank"), u32s(&by_col, "rank"));
    assert!(u32s(&by_col, "rank").iter().max().unwrap() >= &3);
}

fn write_parquet(path: &Path, df: &mut DataFrame) {
    let f = std::fs::File::create(path).unwrap();
    ParquetWriter::new(f).finish(df).unwrap();
}

fn read_parquet(path: &Path) -> DataFrame {
    ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap()
}

/// A small results table shaped like a sweep's.
fn sweep_like(n: usize) -> DataFrame {
    let mut rng = SplitMix64(77);
    let mut design = Vec::new();
    let mut mpg = Vec::new();
    let mut accel = Vec::new();
    let mut disp = Vec::new();
    let mut feasible = Vec::new();
    let mut reason = Vec::new();
    for i in 0..n {
        design.push(if i == 3 {
            "baseline".to_string()
        } else {
            format!("d{i}")
        });
        let d = 1.0 + (rng.next_f64() * 22.0).floor() / 10.0;
        disp.push(d);
        mpg.push(((60.0 - 9.0 * d + 6.0 * rng.next_f64()) * 4.0).round() / 4.0);
        accel.push(((14.0 - 2.5 * d + 2.0 * rng.next_f64()) * 10.0).round() / 10.0);
        let f = rng.next_f64() > 0.1;
        feasible.push(f);
        reason.push(if f { "" } else { "soc" }.to_string());
    }
    DataFrame::new(
        n,
        vec![
            Column::new("design_id".into(), (0..n as u32).collect::<Vec<_>>()),
            Column::new("design".into(), design),
            Column::new("engine_displacement_l".into(), disp),
            Column::new("mpg_combined".into(), mpg),
            Column::new("accel_0_60_s".into(), accel),
            Column::new("feasible".into(), feasible),
            Column::new("infeasible_reason".into(), reason),
        ],
    )
    .unwrap()
}

#[test]
fn run_pareto_round_trips_through_parquet_and_plots_svg() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sweep.parquet");
    let mut df = sweep_like(300);
    write_parquet(&input, &mut df);
    let svg = dir.path().join("front.svg");
    run_pareto(
        &input,
        "max:mpg_combined,min:accel_0_60_s",
        Some("engine_displacement_l <= 3"),
        None,
        Some(&svg),
        false,
    )
    .unwrap();
    let out = dir.path().join("sweep.pareto.parquet");
    let ranked = read_parquet(&out);
    let mut want: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    want.push("rank".into());
    let got: Vec<String> = ranked
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(got, want);
    assert_eq!(ranked.column("rank").unwrap().dtype(), &DataType::UInt32);
    // Same as ranking in memory.
    let objectives = parse_objectives("max:mpg_combined,min:accel_0_60_s").unwrap();
    let direct = pareto_ranks(&df, &objectives, Some("engine_displacement_l <= 3")).unwrap();
    assert!(ranked.equals(&direct));
    assert!(ranked.height() > 0 && ranked.height() < 300);
    // The plot: grey background, the front joined, the baseline labelled.
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.trim_end().ends_with("</svg>"));
    assert!(text.contains("<polyline"), "the front is joined");
    assert!(text.contains("Pareto front ("));
    assert!(text.contains("baseline (rank "), "baseline label");
    assert!(text.contains("mpg_combined (max"));
    // No temporary files left beside the outputs.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");

    // JSON and an explicit --out; running on a ranked file replaces `rank`.
    let out2 = dir.path().join("again.parquet");
    run_pareto(
        &out,
        "max:mpg_combined,min:accel_0_60_s",
        None,
        Some(&out2),
        None,
        true,
    )
    .unwrap();
    let again = read_parquet(&out2);
    assert_eq!(again.width(), ranked.width());
    assert!(again.equals(&ranked));
}

#[test]
fn three_objectives_plot_as_a_scatter_matrix_of_their_pairs() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sweep.parquet");
    let mut df = sweep_like(200);
    // A third criterion that trades against both (a driveability dose rising with economy).
    let mpg = f64s(&df, "mpg_combined");
    let mut rng = SplitMix64(5);
    let vdv: Vec<f64> = mpg
        .iter()
        .map(|m| ((0.02 * m + rng.next_f64()) * 100.0).round() / 100.0)
        .collect();
    df.with_column(Column::new("hard_accel_vdv_m_s1_75".into(), vdv.clone()))
        .unwrap();
    write_parquet(&input, &mut df);
    let svg = dir.path().join("front.svg");
    let objs = "max:mpg_combined,min:accel_0_60_s,min:hard_accel_vdv_m_s1_75";
    run_pareto(&input, objs, None, None, Some(&svg), false).unwrap();
    // The front by brute force over the feasible rows.
    let accel = f64s(&df, "accel_0_60_s");
    let feasible: Vec<bool> = df
        .column("feasible")
        .unwrap()
        .bool()
        .unwrap()
        .iter()
        .map(|b| b == Some(true))
        .collect();
    let rows: Vec<usize> = (0..df.height()).filter(|&i| feasible[i]).collect();
    let points: Vec<Vec<f64>> = rows
        .iter()
        .map(|&i| vec![mpg[i], accel[i], vdv[i]])
        .collect();
    let ranks = brute_fronts(&points, &[Sense::Max, Sense::Min, Sense::Min]);
    let on_front = ranks.iter().filter(|&&r| r == 1).count();
    assert!(on_front > 2, "{on_front}");
    let text = std::fs::read_to_string(&svg).unwrap();
    // One panel per pair: (mpg, accel), (mpg, vdv), (accel, vdv), each with the whole front.
    assert_eq!(text.matches("Pareto front over 3 objectives: ").count(), 3);
    assert_eq!(
        text.matches(&format!("Pareto front ({on_front})")).count(),
        3,
        "{on_front} designs on the front"
    );
    for pair in [
        "accel_0_60_s vs mpg_combined",
        "hard_accel_vdv_m_s1_75 vs mpg_combined",
        "hard_accel_vdv_m_s1_75 vs accel_0_60_s",
    ] {
        assert!(text.contains(pair), "{pair}");
    }
    assert_eq!(text.matches("baseline (rank ").count(), 3);
}

#[test]
fn run_pareto_errors_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("r.parquet");
    let mut df = sweep_like(40);
    write_parquet(&input, &mut df);
    let objs = "max:mpg_combined,min:accel_0_60_s";
    let err = |input: &Path,
               objs: &str,
               filter: Option<&str>,
               out: Option<&Path>,
               plot: Option<&Path>| {
        format!(
            "{:#}",
            run_pareto(input, objs, filter, out, plot, false).unwrap_err()
        )
    };
    let e = err(&dir.path().join("missing.parquet"), objs, None, None, None);
    assert!(
        e.contains("missing.parquet") && e.contains("no such file"),
        "{e}"
    );
    let e = err(&input, "max:mpg,min:accel_0_60_s", None, None, None);
    assert!(
        e.contains("`mpg`") && e.contains("available") && e.contains("mpg_combined"),
        "{e}"
    );
    // A .png plot is the same picture rasterised: a PNG of the SVG's size.
    let png = dir.path().join("front.png");
    let svg = dir.path().join("front.svg");
    run_pareto(
        &input,
        objs,
        None,
        Some(&dir.path().join("o1.parquet")),
        Some(&png),
        false,
    )
    .unwrap();
    run_pareto(
        &input,
        objs,
        None,
        Some(&dir.path().join("o2.parquet")),
        Some(&svg),
        false,
    )
    .unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(
        &bytes[..8],
        &[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A]
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    let attr = |k: &str| -> u32 {
        let i = text.find(&format!(" {k}=\"")).unwrap() + k.len() + 3;
        text[i..].split('"').next().unwrap().parse().unwrap()
    };
    assert_eq!(
        u32::from_be_bytes(bytes[16..20].try_into().unwrap()),
        attr("width")
    );
    assert_eq!(
        u32::from_be_bytes(bytes[20..24].try_into().unwrap()),
        attr("height")
    );
    let e = err(&input, objs, None, None, Some(&dir.path().join("p.pdf")));
    assert!(e.contains("p.pdf") && e.contains(".svg"), "{e}");
    let e = err(
        &input,
        "max:mpg_combined",
        None,
        None,
        Some(&dir.path().join("p.svg")),
    );
    assert!(e.contains("two objectives"), "{e}");
    let e = err(&input, objs, None, Some(&dir.path().join("o.csv")), None);
    assert!(e.contains("o.csv") && e.contains(".parquet"), "{e}");
    let e = err(&input, objs, Some("accel_0_60_s < 0"), None, None);
    assert!(
        e.contains("no designs left") && e.contains("accel_0_60_s < 0"),
        "{e}"
    );
    let e = err(&input, objs, Some("accel_0_60_s < = 0"), None, None);
    assert!(e.contains("not a valid SQL expression"), "{e}");
    // A plot or output folder that does not exist is refused before anything is written.
    let missing = dir.path().join("nodir");
    let e = err(&input, objs, None, None, Some(&missing.join("p.svg")));
    assert!(
        e.contains("--plot") && e.contains("nodir") && e.contains("does not exist"),
        "{e}"
    );
    let e = err(&input, objs, None, Some(&missing.join("o.parquet")), None);
    assert!(e.contains("--out") && e.contains("does not exist"), "{e}");
    let empty_path = dir.path().join("empty.parquet");
    let mut empty = df.head(Some(0));
    write_parquet(&empty_path, &mut empty);
    let e = err(&empty_path, objs, None, None, None);
    assert!(e.contains("no rows"), "{e}");
    // Nothing was written for the failed runs.
    assert!(!dir.path().join("r.pareto.parquet").exists());
    assert!(!missing.exists());
    assert!(!dir.path().join("p.svg").exists());
}

#[test]
fn ranked_file_records_its_provenance_and_the_inputs_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("merged.parquet");
    let mut df = sweep_like(60);
    let f = std::fs::File::create(&input).unwrap();
    ParquetWriter::new(f)
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(vec![
            ("fingerprint".to_string(), "abc123".to_string()),
            ("backend".to_string(), "cpu".to_string()),
        ])))
        .finish(&mut df)
        .unwrap();
    let filter = "engine_displacement_l between 1.2 and 3 or mpg_combined > 45";
    let objs = "max:mpg_combined,min:accel_0_60_s";
    run_pareto(&input, objs, Some(filter), None, None, false).unwrap();
    let out = dir.path().join("merged.pareto.parquet");
    let mut reader = ParquetReader::new(std::fs::File::open(&out).unwrap());
    let kv: HashMap<String, String> = reader
        .get_metadata()
        .unwrap()
        .key_value_metadata()
        .iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    assert_eq!(kv["fingerprint"], "abc123");
    assert_eq!(kv["backend"], "cpu");
    assert_eq!(kv["pareto_input"], input.display().to_string());
    assert_eq!(kv["pareto_objectives"], objs);
    assert_eq!(kv["pareto_filter"], filter);
    assert_eq!(kv["pareto_hevx_version"], hevx::io::provenance::VERSION);
    assert_eq!(kv["pareto_hevx_commit"], hevx::io::provenance::COMMIT);
}
