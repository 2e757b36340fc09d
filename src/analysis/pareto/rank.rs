//! Non-dominated sorting of a frame's rows into Pareto fronts.

use polars::prelude::*;

use crate::error::{usage, HevxError};

use super::sql::{filter_expr, objective_expr, Objective, Sense};
use super::{Result, RANK_COLUMN};

/// Prefix of the temporary columns that hold the normalised objectives.
const TMP_PREFIX: &str = "__hevx_pareto_obj_";

/// Front numbers (1 = non-dominated) of `points.len() / k` points of `k` objectives each, stored
/// row-major, **all minimised**. Values must not be NaN; `-0.0` is taken as `0.0`.
///
/// Points are sorted lexicographically, so that every point comes after all points that dominate
/// it, and exact duplicates are grouped (they share a rank and are compared once). Each point's
/// rank is then 1 + the highest rank among its dominators. For two objectives this is a binary
/// search over the fronts' smallest second objective, O(n log n) in all; for more it is the
/// efficient non-dominated sort with binary search over fronts (Zhang et al., 2015): worst case
/// O(k·n²), O(n) memory, and far fewer comparisons on typical data.
pub fn non_dominated_ranks(points: &[f64], k: usize) -> Vec<u32> {
    assert!(k > 0, "non_dominated_ranks: need at least one objective");
    assert_eq!(points.len() % k, 0, "non_dominated_ranks: ragged points");
    let n = points.len() / k;
    // Canonical values: -0.0 → 0.0 so that the total order agrees with `<=`.
    let v: Vec<f64> = points
        .iter()
        .map(|&x| if x == 0.0 { 0.0 } else { x })
        .collect();
    let p = |i: usize| &v[i * k..(i + 1) * k];
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        p(a).iter()
            .zip(p(b))
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut rank = vec![0u32; n];
    let mut g = 0;
    if k == 2 {
        // mins[f] = smallest second objective on front f+1 so far; non-decreasing in f. An earlier,
        // distinct point dominates the current one iff its second objective is <= the current one.
        let mut mins: Vec<f64> = Vec::new();
        while g < n {
            let rep = order[g];
            let y = v[rep * 2 + 1];
            let f = mins.partition_point(|&m| m <= y);
            if f == mins.len() {
                mins.push(y);
            } else {
                mins[f] = y;
            }
            while g < n && p(order[g]) == p(rep) {
                rank[order[g]] = f as u32 + 1;
                g += 1;
            }
        }
        return rank;
    }
    // fronts[f] = the distinct points of front f+1 so far. If a point of front f dominates the
    // current point, so does some point of every front before f: binary search.
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    while g < n {
        let rep = order[g];
        let pr = p(rep);
        // Earlier distinct points are lexicographically smaller: `q <= p` everywhere already
        // implies `q < p` somewhere, and the first objective is `<=` by the sort.
        let dominated_by = |front: &Vec<usize>| {
            front
                .iter()
                .rev()
                .any(|&q| p(q)[1..].iter().zip(&pr[1..]).all(|(a, b)| a <= b))
        };
        let (mut lo, mut hi) = (0, fronts.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if dominated_by(&fronts[mid]) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        if lo == fronts.len() {
            fronts.push(Vec::new());
        }
        fronts[lo].push(rep);
        while g < n && p(order[g]) == pr {
            rank[order[g]] = lo as u32 + 1;
            g += 1;
        }
    }
    rank
}

// ---------------------------------------------------------------------------------------------
// Ranking a frame
// ---------------------------------------------------------------------------------------------

/// How many rows survive each selection step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RowCounts {
    /// Rows of the input.
    pub input: usize,
    /// Rows with `feasible == true` (all rows when there is no `feasible` column).
    pub feasible: usize,
    /// Feasible rows that pass the filter.
    pub filtered: usize,
    /// Of those, rows with every objective present (not null, not NaN): the rows ranked.
    pub ranked: usize,
}

/// Ranks the rows of `df` into non-dominated fronts; see the module documentation for which rows
/// are ranked and how ties are treated. Returns those rows with all their columns plus `rank`
/// (`u32`, last; an existing `rank` column is replaced), sorted by rank, then by the first
/// objective (best first), the other objectives, and input order. An empty selection gives an
/// empty frame. Errors: no objectives, an unknown or non-numeric objective column (the message
/// lists the available columns), a non-boolean `feasible` column, a bad filter.
pub fn pareto_ranks(
    df: &DataFrame,
    objectives: &[Objective],
    filter: Option<&str>,
) -> Result<DataFrame> {
    Ok(pareto_ranks_counted(df, objectives, filter)?.0)
}

/// [`pareto_ranks`], with the number of rows left after each selection step.
pub fn pareto_ranks_counted(
    df: &DataFrame,
    objectives: &[Objective],
    filter: Option<&str>,
) -> Result<(DataFrame, RowCounts)> {
    let schema = df.schema().clone();
    if objectives.is_empty() {
        return Err(usage("--objectives", "no objectives given"));
    }
    let objective_exprs: Vec<Expr> = objectives
        .iter()
        .map(|o| objective_expr(o, &schema))
        .collect::<Result<_>>()?;
    let selection = filter.map(|f| filter_expr(f, &schema)).transpose()?;

    let mut counts = RowCounts {
        input: df.height(),
        ..RowCounts::default()
    };
    let mut lf = df.clone().lazy();
    match schema.get("feasible") {
        Some(DataType::Boolean) => lf = lf.filter(col("feasible").fill_null(lit(false))),
        Some(dt) => {
            return Err(HevxError::Expression {
                what: "column `feasible`".into(),
                message: format!("{dt}, expected boolean"),
            })
        }
        None => {}
    }
    let feasible = lf.clone();
    if let Some(e) = selection {
        lf = lf.filter(e);
    }
    let filtered = lf.clone();
    let complete = objective_exprs
        .iter()
        .map(|c| c.clone().is_not_null().and(c.clone().is_not_nan()))
        .reduce(|a, b| a.and(b))
        .expect("at least one objective");
    let tmp: Vec<String> = (0..objectives.len())
        .map(|i| format!("{TMP_PREFIX}{i}"))
        .collect();
    let normalised: Vec<Expr> = objectives
        .iter()
        .zip(&objective_exprs)
        .zip(&tmp)
        .map(|((o, c), t)| {
            let c = c.clone();
            match o.sense {
                Sense::Min => c,
                Sense::Max => -c,
            }
            .alias(t.as_str())
        })
        .collect();
    let mut rows = lf.filter(complete).with_columns(normalised).collect()?;
    counts.ranked = rows.height();
    counts.feasible = feasible.collect()?.height();
    counts.filtered = filtered.collect()?.height();

    let k = objectives.len();
    let mut points = vec![0.0; rows.height() * k];
    for (j, t) in tmp.iter().enumerate() {
        let ca = rows.column(t).and_then(|c| c.f64().cloned())?;
        for (i, x) in ca.into_no_null_iter().enumerate() {
            points[i * k + j] = x;
        }
    }
    let ranks = if rows.height() == 0 {
        Vec::new()
    } else {
        non_dominated_ranks(&points, k)
    };
    if schema.contains(RANK_COLUMN) {
        rows = rows.drop(RANK_COLUMN)?;
    }
    rows.with_column(Column::new(RANK_COLUMN.into(), ranks))?;
    let mut keep: Vec<Expr> = schema
        .iter_names()
        .filter(|n| n.as_str() != RANK_COLUMN)
        .map(|n| col(n.clone()))
        .collect();
    keep.push(col(RANK_COLUMN));
    let mut by = vec![col(RANK_COLUMN)];
    by.extend(tmp.iter().map(|t| col(t.as_str())));
    let out = rows
        .lazy()
        .sort_by_exprs(by, SortMultipleOptions::default().with_maintain_order(true))
        .select(keep)
        .collect()?;
    Ok((out, counts))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(points: &[f64], k: usize) -> Vec<u32> {
        let n = points.len() / k;
        let p = |i: usize| &points[i * k..(i + 1) * k];
        let dom = |a: &[f64], b: &[f64]| {
            a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
        };
        let mut rank = vec![0u32; n];
        let mut r = 0;
        while rank.contains(&0) {
            r += 1;
            let cur: Vec<usize> = (0..n)
                .filter(|&i| rank[i] == 0)
                .filter(|&i| !(0..n).any(|j| (rank[j] == 0 || rank[j] == r) && dom(p(j), p(i))))
                .collect();
            for i in cur {
                rank[i] = r;
            }
        }
        rank
    }

    #[test]
    fn fast_paths_agree_with_brute_force() {
        let mut rng = crate::eval::cpu::SplitMix64(7);
        for k in 1..=5 {
            for n in [0usize, 1, 2, 7, 150] {
                let pts: Vec<f64> = (0..n * k)
                    .map(|_| {
                        let x = (rng.next_f64() * 6.0).floor() - 2.0;
                        if x == 0.0 && rng.next_f64() < 0.5 {
                            -0.0
                        } else {
                            x
                        }
                    })
                    .collect();
                assert_eq!(non_dominated_ranks(&pts, k), brute(&pts, k), "k={k} n={n}");
            }
        }
    }

    #[test]
    fn two_objective_path_equals_general_path() {
        // The general algorithm on (x, y) with a constant third objective is the 2-D answer.
        let mut rng = crate::eval::cpu::SplitMix64(11);
        let pts: Vec<f64> = (0..800).map(|_| (rng.next_f64() * 9.0).floor()).collect();
        let three: Vec<f64> = pts.chunks(2).flat_map(|c| [c[0], c[1], 1.0]).collect();
        assert_eq!(non_dominated_ranks(&pts, 2), non_dominated_ranks(&three, 3));
    }
}
