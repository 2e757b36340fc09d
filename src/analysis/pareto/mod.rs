//! Pareto fronts of sweep results (`hevx pareto`): non-dominated sorting of the feasible designs
//! of a results table for any number of objectives, each maximised or minimised.
//!
//! The row selection (feasible designs, the `--filter` expression, rows whose objectives are all
//! present) and the sense normalisation run through the Polars lazy API; the fronts are then
//! computed by non-dominated sorting ([`non_dominated_ranks`]) and attached as a `rank` column
//! (`u32`): 1 is the Pareto front, 2 the front of what is left once front 1 is removed, and so on.
//! Objectives and filters are SQL expressions over the table's columns ([`sql`]).
//!
//! **Dominance, ties and duplicates.** After normalisation (every objective minimised; `max`
//! objectives negated) a point `q` dominates `p` iff `q ≤ p` in every objective and `q < p` in
//! at least one. Exact duplicates therefore do not dominate each other and always share a rank; a
//! point that ties another in some objectives and is worse in none of them is dominated only if it
//! is strictly worse in at least one. `-0.0` equals `0.0`.
//!
//! **Rows that are not ranked.** A boolean `feasible` column, when there is one, keeps only the rows
//! where it is `true` (null counts as infeasible); then the filter; then rows with a null or NaN
//! value in any objective are dropped (they cannot be compared). ±∞ are ordinary values.
//!
//! ```
//! use hevx::analysis::pareto::{parse_objectives, pareto_ranks};
//! use polars::prelude::*;
//! let df = DataFrame::new(4, vec![
//!     Column::new("mpg".into(), [40.0, 50.0, 45.0, 30.0]),
//!     Column::new("t".into(), [8.0, 10.0, 11.0, 7.0]),
//! ]).unwrap();
//! let objs = parse_objectives("max:mpg,min:t").unwrap();
//! let ranked = pareto_ranks(&df, &objs, None).unwrap();
//! let rank: Vec<u32> = ranked.column("rank").unwrap().u32().unwrap().into_no_null_iter().collect();
//! // (45, 11) is dominated by (50, 10); the other three are the front, best mpg first.
//! assert_eq!(rank, [1, 1, 1, 2]);
//! // The same with a filter: only designs under 10.5 s.
//! let ranked = pareto_ranks(&df, &objs, Some("t < 10.5 and (mpg > 35 or t < 7.5)")).unwrap();
//! assert_eq!(ranked.height(), 3);
//! ```

mod plot;
mod rank;
pub mod sql;

use std::path::{Path, PathBuf};

use polars::prelude::*;

use crate::error::HevxError;

pub use plot::front_figure;
pub use rank::{non_dominated_ranks, pareto_ranks, pareto_ranks_counted, RowCounts};
pub use sql::{filter_expr, objective_expr, parse_objectives, Objective, Sense};

type Result<T, E = HevxError> = std::result::Result<T, E>;

/// The name of the column that holds the front number.
pub const RANK_COLUMN: &str = "rank";

fn available(schema: &Schema) -> String {
    schema
        .iter_names()
        .map(|n| n.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// `<input stem>.pareto.parquet` beside the input.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "results".into());
    input.with_file_name(format!("{stem}.pareto.parquet"))
}

/// Reads a Parquet file into a frame.
pub fn read_parquet(path: &Path) -> crate::Result<DataFrame> {
    let file = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => crate::error::file_error(path, "no such file"),
        _ => crate::HevxError::io(path, e),
    })?;
    ParquetReader::new(file)
        .finish()
        .map_err(|e| crate::error::file_error(path, format!("not a readable Parquet file: {e}")))
}

/// The values of an objective (a column or an expression) on every row of `df`.
pub(crate) fn objective_values(df: &DataFrame, o: &Objective) -> Result<Vec<Option<f64>>> {
    let e = objective_expr(o, df.schema())?;
    let out = df
        .clone()
        .lazy()
        .select([e.alias("__hevx_value")])
        .collect()?;
    let c = out.column("__hevx_value")?;
    Ok(c.f64()?.iter().collect())
}

/// A display label per row: the `design` column, else `design <design_id>`, else `row <i>`.
pub(crate) fn labels(df: &DataFrame) -> Result<Vec<String>> {
    let n = df.height();
    if let Ok(c) = df.column("design") {
        if let Ok(s) = c.cast(&DataType::String) {
            let s = s.str()?.clone();
            return Ok(s.iter().map(|v| v.unwrap_or("?").to_string()).collect());
        }
    }
    if let Ok(c) = df.column("design_id") {
        if let Ok(s) = c.cast(&DataType::Int64) {
            let s = s.i64()?.clone();
            return Ok(s
                .iter()
                .map(|v| v.map_or("design ?".into(), |v| format!("design {v}")))
                .collect());
        }
    }
    Ok((0..n).map(|i| format!("row {i}")).collect())
}

/// The index of the baseline row: `design == "baseline"`, or `design_id == 0` when there is no
/// `design` column.
pub(crate) fn baseline_row(df: &DataFrame) -> Option<usize> {
    if let Ok(c) = df.column("design") {
        let s = c.cast(&DataType::String).ok()?;
        let pos = s.str().ok()?.iter().position(|v| v == Some("baseline"));
        return pos;
    }
    let c = df.column("design_id").ok()?.cast(&DataType::Int64).ok()?;
    let pos = c.i64().ok()?.iter().position(|v| v == Some(0));
    pos
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_output_sits_beside_the_input() {
        assert_eq!(
            default_output(Path::new("runs/sweep.parquet")),
            PathBuf::from("runs/sweep.pareto.parquet")
        );
    }
}
