//! Pareto fronts of sweep results (`hevx pareto`): non-dominated sorting of the feasible designs
//! of a results table for any number of objectives, each maximised or minimised.
//!
//! The row selection (feasible designs, the `--filter` expression, rows whose objectives are all
//! present) and the sense normalisation run through the Polars lazy API; the fronts are then
//! computed by non-dominated sorting ([`non_dominated_ranks`]) and attached as a `rank` column
//! (`u32`): 1 is the Pareto front, 2 the front of what is left once front 1 is removed, and so on.
//!
//! **Dominance, ties and duplicates.** After normalisation (every objective minimised; `max`
//! columns negated) a point `q` dominates `p` iff `q ≤ p` in every objective and `q < p` in at
//! least one. Exact duplicates therefore do not dominate each other and always share a rank; a
//! point that ties another in some objectives and is worse in none of them is dominated only if it
//! is strictly worse in at least one. `-0.0` equals `0.0`.
//!
//! **Rows that are not ranked.** A boolean `feasible` column, when there is one, keeps only the rows
//! where it is `true` (null counts as infeasible); then the filter; then rows with a null or NaN
//! value in any objective are dropped (they cannot be compared). ±∞ are ordinary values.
//!
//! ```
//! use hevx::pareto::{parse_objectives, pareto_ranks};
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
//! ```
//!
//! # Filter grammar
//!
//! ```text
//! filter  := clause ( ("and" | "&&") clause )*
//! clause  := COLUMN OP NUMBER          e.g.  accel_0_60_s < 10,  engine.displacement_l >= 1.4
//!          | COLUMN ("==" | "!=") STRING | COLUMN ("==" | "!=") ("true" | "false")
//!          | COLUMN | "not" COLUMN     a boolean column, e.g.  udds_converged and not flagged
//! OP      := "<" | "<=" | ">" | ">=" | "==" | "!="
//! COLUMN  := [A-Za-z_][A-Za-z0-9_.]*   or any name in backticks: `my column`
//! NUMBER  := a decimal number, optionally signed and with an exponent (-1.5e3)
//! STRING  := '...' or "..."
//! ```
//!
//! `and` and `not` are case-insensitive keywords. A null or NaN value fails every clause.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use polars::prelude::*;

use crate::error::HevxError;
use crate::plot::{line_plot, scatter_plot, Series as PlotSeries};
use crate::trace::atomic_write;

type Result<T, E = HevxError> = std::result::Result<T, E>;

/// The name of the column that holds the front number.
pub const RANK_COLUMN: &str = "rank";
/// Prefix of the temporary columns that hold the normalised objectives.
const TMP_PREFIX: &str = "__hevx_pareto_obj_";
/// Rows of the front printed by the text summary.
const SUMMARY_ROWS: usize = 20;

fn polars_err(e: PolarsError) -> HevxError {
    HevxError::Invalid(format!("polars: {e}"))
}

// ---------------------------------------------------------------------------------------------
// Objectives
// ---------------------------------------------------------------------------------------------

/// Whether an objective is to be maximised or minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    Max,
    Min,
}

impl Sense {
    pub fn as_str(self) -> &'static str {
        match self {
            Sense::Max => "max",
            Sense::Min => "min",
        }
    }
}

/// One objective: a numeric column and its sense.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Objective {
    pub sense: Sense,
    pub column: String,
}

/// Parses `max:mpg_combined,min:accel_0_60_s[,...]` (spaces around tokens are ignored; the
/// sense is case-insensitive). Errors name the bad token; a column may appear only once.
pub fn parse_objectives(s: &str) -> Result<Vec<Objective>> {
    let bad = |msg: String| {
        HevxError::Invalid(format!(
            "--objectives `{s}`: {msg} (expected `max:COLUMN` or `min:COLUMN`, comma-separated)"
        ))
    };
    if s.trim().is_empty() {
        return Err(bad("no objectives".into()));
    }
    let mut out: Vec<Objective> = Vec::new();
    for tok in s.split(',') {
        let t = tok.trim();
        if t.is_empty() {
            return Err(bad("empty objective between commas".into()));
        }
        let Some((sense, column)) = t.split_once(':') else {
            return Err(bad(format!(
                "objective `{t}` has no `max:` or `min:` sense"
            )));
        };
        let sense = match sense.trim().to_ascii_lowercase().as_str() {
            "max" => Sense::Max,
            "min" => Sense::Min,
            other => {
                return Err(bad(format!(
                    "objective `{t}`: unknown sense `{other}` (use `max` or `min`)"
                )))
            }
        };
        let column = column.trim();
        if column.is_empty() {
            return Err(bad(format!("objective `{t}` has no column name")));
        }
        if column.contains(':') {
            return Err(bad(format!(
                "objective `{t}`: column `{column}` contains `:` (separate objectives with commas)"
            )));
        }
        if out.iter().any(|o| o.column == column) {
            return Err(bad(format!("column `{column}` is given twice")));
        }
        out.push(Objective {
            sense,
            column: column.to_string(),
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Filter expressions
// ---------------------------------------------------------------------------------------------

/// A comparison operator of a filter clause.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl CmpOp {
    pub fn as_str(self) -> &'static str {
        match self {
            CmpOp::Lt => "<",
            CmpOp::Le => "<=",
            CmpOp::Gt => ">",
            CmpOp::Ge => ">=",
            CmpOp::Eq => "==",
            CmpOp::Ne => "!=",
        }
    }
}

/// The right-hand side of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Number(f64),
    Text(String),
    Bool(bool),
}

/// One clause of a filter (see the module documentation for the grammar).
#[derive(Debug, Clone, PartialEq)]
pub enum Clause {
    /// `COLUMN OP VALUE`.
    Compare {
        column: String,
        op: CmpOp,
        value: Value,
    },
    /// A bare boolean column, or `not COLUMN`.
    Flag { column: String, negated: bool },
}

/// A parsed `--filter` expression: clauses joined by `and`.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    pub clauses: Vec<Clause>,
    source: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Number(f64),
    Text(String),
    Op(CmpOp),
    And,
    Not,
    Bool(bool),
}

/// A token with its text as written (for messages).
struct Spanned {
    tok: Tok,
    text: String,
}

fn tokenize(s: &str) -> Result<Vec<Spanned>> {
    let err = |msg: String| HevxError::Invalid(format!("--filter `{s}`: {msg}"));
    let chars: Vec<(usize, char)> = s.char_indices().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let (start, c) = chars[i];
        let next = chars.get(i + 1).map(|&(_, c)| c);
        let text_to = |j: usize| -> String {
            let end = chars.get(j).map_or(s.len(), |&(b, _)| b);
            s[start..end].to_string()
        };
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let (tok, j) = match c {
            '<' | '>' | '=' | '!' => {
                let two = next == Some('=');
                let op = match (c, two) {
                    ('<', false) => CmpOp::Lt,
                    ('<', true) => CmpOp::Le,
                    ('>', false) => CmpOp::Gt,
                    ('>', true) => CmpOp::Ge,
                    ('=', true) => CmpOp::Eq,
                    ('!', true) => CmpOp::Ne,
                    ('=', false) => return Err(err("unknown operator `=` (use `==`)".into())),
                    _ => {
                        return Err(err(
                            "unknown operator `!` (use `!=`, or `not COLUMN`)".into()
                        ))
                    }
                };
                (Tok::Op(op), i + if two { 2 } else { 1 })
            }
            '&' => {
                if next != Some('&') {
                    return Err(err("unknown operator `&` (use `and` or `&&`)".into()));
                }
                (Tok::And, i + 2)
            }
            '\'' | '"' | '`' => {
                let mut j = i + 1;
                while j < chars.len() && chars[j].1 != c {
                    j += 1;
                }
                if j == chars.len() {
                    return Err(err(format!("unterminated quote `{}`", text_to(j))));
                }
                let inner = s[start + c.len_utf8()..chars[j].0].to_string();
                if c == '`' {
                    if inner.is_empty() {
                        return Err(err("empty column name ``".into()));
                    }
                    (Tok::Ident(inner), j + 1)
                } else {
                    (Tok::Text(inner), j + 1)
                }
            }
            c if c.is_ascii_digit()
                || ((c == '-' || c == '+' || c == '.')
                    && next.is_some_and(|n| n.is_ascii_digit() || n == '.')) =>
            {
                let mut j = i + 1;
                while j < chars.len() {
                    let d = chars[j].1;
                    let after_e = matches!(chars[j - 1].1, 'e' | 'E');
                    if d.is_ascii_alphanumeric()
                        || d == '.'
                        || d == '_'
                        || (after_e && (d == '-' || d == '+'))
                    {
                        j += 1;
                    } else {
                        break;
                    }
                }
                let text = text_to(j);
                match text.parse::<f64>() {
                    Ok(v) if v.is_finite() => (Tok::Number(v), j),
                    _ => return Err(err(format!("`{text}` is not a number"))),
                }
            }
            c if c.is_alphabetic() || c == '_' => {
                let mut j = i + 1;
                while j < chars.len()
                    && (chars[j].1.is_alphanumeric() || chars[j].1 == '_' || chars[j].1 == '.')
                {
                    j += 1;
                }
                let text = text_to(j);
                let tok = match text.to_ascii_lowercase().as_str() {
                    "and" => Tok::And,
                    "not" => Tok::Not,
                    "true" => Tok::Bool(true),
                    "false" => Tok::Bool(false),
                    "or" => {
                        return Err(err(
                            "`or` is not supported (clauses are joined with `and` only)".into(),
                        ))
                    }
                    _ => Tok::Ident(text),
                };
                (tok, j)
            }
            _ => return Err(err(format!("unexpected character `{c}` at byte {start}"))),
        };
        out.push(Spanned {
            tok,
            text: text_to(j),
        });
        i = j;
    }
    Ok(out)
}

/// Parses a filter expression (syntax only; columns are checked by [`Filter::to_expr`]).
/// Errors quote the expression and name the offending token.
pub fn parse_filter(s: &str) -> Result<Filter> {
    let err = |msg: String| HevxError::Invalid(format!("--filter `{s}`: {msg}"));
    let toks = tokenize(s)?;
    if toks.is_empty() {
        return Err(err("empty filter".into()));
    }
    let found = |k: usize| -> String {
        toks.get(k)
            .map_or("the end of the filter".into(), |t| format!("`{}`", t.text))
    };
    let mut clauses = Vec::new();
    let mut k = 0;
    loop {
        let negated = matches!(toks.get(k).map(|t| &t.tok), Some(Tok::Not));
        if negated {
            k += 1;
        }
        let column = match toks.get(k).map(|t| &t.tok) {
            Some(Tok::Ident(c)) => c.clone(),
            _ => return Err(err(format!("expected a column name, found {}", found(k)))),
        };
        k += 1;
        match toks.get(k).map(|t| &t.tok) {
            Some(Tok::Op(op)) => {
                if negated {
                    return Err(err(format!(
                        "`not` applies to a boolean column only, not to the comparison `{column} {}`",
                        op.as_str()
                    )));
                }
                let op = *op;
                k += 1;
                let value = match toks.get(k).map(|t| &t.tok) {
                    Some(Tok::Number(v)) => Value::Number(*v),
                    Some(Tok::Text(t)) => Value::Text(t.clone()),
                    Some(Tok::Bool(b)) => Value::Bool(*b),
                    _ => {
                        return Err(err(format!(
                            "expected a number, a quoted string or true/false after `{column} {}`, found {}",
                            op.as_str(),
                            found(k)
                        )))
                    }
                };
                if !matches!(value, Value::Number(_)) && !matches!(op, CmpOp::Eq | CmpOp::Ne) {
                    return Err(err(format!(
                        "operator `{}` needs a number, found {} (strings and booleans take `==` or `!=`)",
                        op.as_str(),
                        found(k)
                    )));
                }
                k += 1;
                clauses.push(Clause::Compare { column, op, value });
            }
            _ => clauses.push(Clause::Flag { column, negated }),
        }
        match toks.get(k).map(|t| &t.tok) {
            None => break,
            Some(Tok::And) => {
                k += 1;
                if k == toks.len() {
                    return Err(err(format!(
                        "expected a clause after `{}`, found the end of the filter",
                        toks[k - 1].text
                    )));
                }
            }
            Some(_) => {
                return Err(err(format!(
                    "unexpected {} after a clause (join clauses with `and`)",
                    found(k)
                )))
            }
        }
    }
    Ok(Filter {
        clauses,
        source: s.to_string(),
    })
}

fn available(schema: &Schema) -> String {
    schema
        .iter_names()
        .map(|n| n.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

impl Filter {
    /// The filter as a Polars boolean expression over a frame with `schema`. Errors name unknown
    /// columns (listing the available ones) and type mismatches.
    pub fn to_expr(&self, schema: &Schema) -> Result<Expr> {
        let err = |msg: String| HevxError::Invalid(format!("--filter `{}`: {msg}", self.source));
        let mut acc: Option<Expr> = None;
        for c in &self.clauses {
            let name = match c {
                Clause::Compare { column, .. } | Clause::Flag { column, .. } => column,
            };
            let Some(dtype) = schema.get(name.as_str()) else {
                return Err(err(format!(
                    "unknown column `{name}` (available: {})",
                    available(schema)
                )));
            };
            let e = match c {
                Clause::Flag { negated, .. } => {
                    if !dtype.is_bool() {
                        return Err(err(format!(
                            "column `{name}` is {dtype}, not boolean: compare it, e.g. `{name} > 0`"
                        )));
                    }
                    if *negated {
                        col(name.as_str()).not()
                    } else {
                        col(name.as_str())
                    }
                }
                Clause::Compare { op, value, .. } => {
                    let (lhs, rhs) = match value {
                        Value::Number(v) => {
                            if !dtype.is_primitive_numeric() {
                                return Err(err(format!(
                                    "column `{name}` is {dtype}, not numeric, in `{name} {} {v}`",
                                    op.as_str()
                                )));
                            }
                            (col(name.as_str()).cast(DataType::Float64), lit(*v))
                        }
                        Value::Text(t) => {
                            if !matches!(dtype, DataType::String) {
                                return Err(err(format!(
                                    "column `{name}` is {dtype}, not a string, in `{name} {} '{t}'`",
                                    op.as_str()
                                )));
                            }
                            (col(name.as_str()), lit(t.as_str()))
                        }
                        Value::Bool(b) => {
                            if !dtype.is_bool() {
                                return Err(err(format!(
                                    "column `{name}` is {dtype}, not boolean, in `{name} {} {b}`",
                                    op.as_str()
                                )));
                            }
                            (col(name.as_str()), lit(*b))
                        }
                    };
                    let cmp = match op {
                        CmpOp::Lt => lhs.clone().lt(rhs),
                        CmpOp::Le => lhs.clone().lt_eq(rhs),
                        CmpOp::Gt => lhs.clone().gt(rhs),
                        CmpOp::Ge => lhs.clone().gt_eq(rhs),
                        CmpOp::Eq => lhs.clone().eq(rhs),
                        CmpOp::Ne => lhs.clone().neq(rhs),
                    };
                    // Polars orders NaN above every number; make NaN fail every comparison.
                    if dtype.is_float() {
                        cmp.and(lhs.is_not_nan())
                    } else {
                        cmp
                    }
                }
            };
            // Null fails the clause (a null predicate drops the row).
            let e = e.fill_null(lit(false));
            acc = Some(match acc {
                None => e,
                Some(a) => a.and(e),
            });
        }
        Ok(acc.unwrap_or_else(|| lit(true)))
    }
}

// ---------------------------------------------------------------------------------------------
// Non-dominated sorting
// ---------------------------------------------------------------------------------------------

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
        return Err(HevxError::Invalid("pareto: no objectives given".into()));
    }
    for o in objectives {
        match schema.get(o.column.as_str()) {
            None => {
                return Err(HevxError::Invalid(format!(
                    "unknown objective column `{}` (available: {})",
                    o.column,
                    available(&schema)
                )))
            }
            Some(dt) if !dt.is_primitive_numeric() => {
                return Err(HevxError::Invalid(format!(
                    "objective column `{}` is {dt}, not numeric",
                    o.column
                )))
            }
            Some(_) => {}
        }
    }
    let filter_expr = filter
        .map(|f| parse_filter(f)?.to_expr(&schema))
        .transpose()?;

    let mut counts = RowCounts {
        input: df.height(),
        ..RowCounts::default()
    };
    let mut lf = df.clone().lazy();
    match schema.get("feasible") {
        Some(DataType::Boolean) => lf = lf.filter(col("feasible").fill_null(lit(false))),
        Some(dt) => {
            return Err(HevxError::Invalid(format!(
                "column `feasible` is {dt}, expected boolean"
            )))
        }
        None => {}
    }
    let feasible = lf.clone();
    if let Some(e) = filter_expr {
        lf = lf.filter(e);
    }
    let filtered = lf.clone();
    let complete = objectives
        .iter()
        .map(|o| {
            let c = col(o.column.as_str()).cast(DataType::Float64);
            c.clone().is_not_null().and(c.is_not_nan())
        })
        .reduce(|a, b| a.and(b))
        .expect("at least one objective");
    let tmp: Vec<String> = (0..objectives.len())
        .map(|i| format!("{TMP_PREFIX}{i}"))
        .collect();
    let normalised: Vec<Expr> = objectives
        .iter()
        .zip(&tmp)
        .map(|(o, t)| {
            let c = col(o.column.as_str()).cast(DataType::Float64);
            match o.sense {
                Sense::Min => c,
                Sense::Max => -c,
            }
            .alias(t.as_str())
        })
        .collect();
    let mut rows = lf
        .filter(complete)
        .with_columns(normalised)
        .collect()
        .map_err(polars_err)?;
    counts.ranked = rows.height();
    counts.feasible = feasible.collect().map_err(polars_err)?.height();
    counts.filtered = filtered.collect().map_err(polars_err)?.height();

    let k = objectives.len();
    let mut points = vec![0.0; rows.height() * k];
    for (j, t) in tmp.iter().enumerate() {
        let ca = rows
            .column(t)
            .and_then(|c| c.f64().cloned())
            .map_err(polars_err)?;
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
        rows = rows.drop(RANK_COLUMN).map_err(polars_err)?;
    }
    rows.with_column(Column::new(RANK_COLUMN.into(), ranks))
        .map_err(polars_err)?;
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
        .collect()
        .map_err(polars_err)?;
    Ok((out, counts))
}

// ---------------------------------------------------------------------------------------------
// The `hevx pareto` command
// ---------------------------------------------------------------------------------------------

/// `<input stem>.pareto.parquet` beside the input.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "results".into());
    input.with_file_name(format!("{stem}.pareto.parquet"))
}

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

/// Reads a Parquet file into a frame.
pub fn read_parquet(path: &Path) -> anyhow::Result<DataFrame> {
    let file = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => anyhow::anyhow!("{}: no such file", path.display()),
        _ => anyhow::anyhow!("{}: {e}", path.display()),
    })?;
    ParquetReader::new(file)
        .finish()
        .map_err(|e| anyhow::anyhow!("{}: not a readable Parquet file: {e}", path.display()))
}

fn f64_values(df: &DataFrame, name: &str) -> Result<Vec<Option<f64>>> {
    let c = df
        .column(name)
        .and_then(|c| c.cast(&DataType::Float64))
        .map_err(polars_err)?;
    Ok(c.f64().map_err(polars_err)?.iter().collect())
}

/// A display label per row: the `design` column, else `design <design_id>`, else `row <i>`.
fn labels(df: &DataFrame) -> Result<Vec<String>> {
    let n = df.height();
    if let Ok(c) = df.column("design") {
        if let Ok(s) = c.cast(&DataType::String) {
            let s = s.str().map_err(polars_err)?.clone();
            return Ok(s.iter().map(|v| v.unwrap_or("?").to_string()).collect());
        }
    }
    if let Ok(c) = df.column("design_id") {
        if let Ok(s) = c.cast(&DataType::Int64) {
            let s = s.i64().map_err(polars_err)?.clone();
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
fn baseline_row(df: &DataFrame) -> Option<usize> {
    if let Ok(c) = df.column("design") {
        let s = c.cast(&DataType::String).ok()?;
        let pos = s.str().ok()?.iter().position(|v| v == Some("baseline"));
        return pos;
    }
    let c = df.column("design_id").ok()?.cast(&DataType::Int64).ok()?;
    let pos = c.i64().ok()?.iter().position(|v| v == Some(0));
    pos
}

fn fmt_num(v: f64) -> String {
    if v.abs() >= 1000.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

// Colours `plot::scatter_plot` / `line_plot` give to series 0, 1 and 2.
const SERIES0: &str = "#1f77b4";
const SERIES1: &str = "#d62728";
const SERIES2: &str = "#2ca02c";
const GREY: &str = "#a8a8a8";

/// Reads `attr="…"` from an SVG element's text.
fn attr(element: &str, name: &str) -> Option<f64> {
    let key = format!(" {name}=\"");
    let at = element.find(&key)? + key.len();
    let end = element[at..].find('"')? + at;
    element[at..end].parse().ok()
}

/// The SVG plot of the first two objectives: every ranked design in grey, the front in red and
/// joined (by increasing first objective), the baseline (if any) marked and labelled. Built from
/// `plot::scatter_plot` and `plot::line_plot` over the same series, so both share one transform.
pub fn front_svg(
    ranked: &DataFrame,
    objectives: &[Objective],
    baseline: Option<(f64, f64, String)>,
) -> Result<String> {
    if objectives.len() < 2 {
        return Err(HevxError::Invalid(
            "a Pareto plot needs at least two objectives".into(),
        ));
    }
    let xs = f64_values(ranked, &objectives[0].column)?;
    let ys = f64_values(ranked, &objectives[1].column)?;
    let rank: Vec<u32> = ranked
        .column(RANK_COLUMN)
        .and_then(|c| c.u32().cloned())
        .map_err(polars_err)?
        .into_no_null_iter()
        .collect();
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x.unwrap_or(f64::NAN), y.unwrap_or(f64::NAN)))
        .collect();
    let mut front: Vec<(f64, f64)> = pts
        .iter()
        .zip(&rank)
        .filter(|(_, &r)| r == 1)
        .map(|(p, _)| *p)
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    front.dedup();
    let mut series = vec![
        PlotSeries {
            name: format!("all ranked designs ({})", pts.len()),
            points: pts.clone(),
        },
        PlotSeries {
            name: format!(
                "Pareto front ({})",
                rank.iter().filter(|&&r| r == 1).count()
            ),
            points: front,
        },
    ];
    let mut label = None;
    if let Some((bx, by, name)) = baseline {
        if bx.is_finite() && by.is_finite() {
            series.push(PlotSeries {
                name: name.clone(),
                points: vec![(bx, by)],
            });
            label = Some(name);
        }
    }
    let title = format!(
        "Pareto front: {} vs {}",
        objectives[1].column, objectives[0].column
    );
    let axis = |o: &Objective| {
        format!(
            "{} ({})",
            o.column,
            match o.sense {
                Sense::Max => "max, higher is better",
                Sense::Min => "min, lower is better",
            }
        )
    };
    let (xl, yl) = (axis(&objectives[0]), axis(&objectives[1]));
    let mut svg = scatter_plot(&series, &title, &xl, &yl);
    let lines = line_plot(&series, &title, &xl, &yl);
    // The front's polyline, drawn under the front's markers.
    let stroke = format!("stroke=\"{SERIES1}\"");
    let path = lines
        .match_indices("<path ")
        .map(|(i, _)| &lines[i..i + lines[i..].find("/>").map_or(0, |e| e + 2)])
        .find(|el| el.contains(&stroke));
    if let Some(path) = path {
        let path = path.replace("stroke-width=\"1.2\"", "stroke-width=\"1.8\"");
        let at = svg
            .find(&format!("fill=\"{SERIES1}\""))
            .and_then(|i| svg[..i].rfind('<'))
            .unwrap_or_else(|| svg.len() - "</svg>".len());
        svg.insert_str(at, &path);
    }
    // Grey for the background series (markers and legend swatch).
    svg = svg.replace(&format!("fill=\"{SERIES0}\""), &format!("fill=\"{GREY}\""));
    // A larger, outlined baseline marker with its label.
    if let Some(name) = label {
        let key = format!("r=\"2.5\" fill=\"{SERIES2}\"");
        if let Some(i) = svg.find(&key) {
            let start = svg[..i].rfind('<').unwrap_or(i);
            let end = svg[i..].find("/>").map_or(svg.len(), |e| i + e + 2);
            let el = svg[start..end].to_string();
            if let (Some(cx), Some(cy)) = (attr(&el, "cx"), attr(&el, "cy")) {
                let marker = format!(
                    r#"<circle cx="{cx:.1}" cy="{cy:.1}" r="6" fill="{SERIES2}" stroke="black" stroke-width="1.5"/><text x="{:.1}" y="{:.1}" font-weight="bold">{}</text>"#,
                    cx + 9.0,
                    cy - 7.0,
                    name.replace('&', "&amp;")
                        .replace('<', "&lt;")
                        .replace('>', "&gt;")
                );
                svg.replace_range(start..end, &marker);
            }
        }
    }
    Ok(svg)
}

/// `hevx pareto FILE`: reads the results Parquet, ranks it (see [`pareto_ranks`]), writes the
/// ranked rows as Parquet (default `<stem>.pareto.parquet` beside the input) through a temporary
/// file and a rename, optionally an SVG plot of the first two objectives, and prints a summary
/// of the front (or JSON with `json`).
pub fn run_pareto(
    input: &Path,
    objectives: &str,
    filter: Option<&str>,
    out: Option<&Path>,
    plot: Option<&Path>,
    json: bool,
) -> anyhow::Result<()> {
    // Everything that can be checked before reading is checked first.
    let objs = parse_objectives(objectives)?;
    if let Some(f) = filter {
        parse_filter(f)?;
    }
    if let Some(p) = plot {
        match extension(p).as_deref() {
            Some("svg") | Some("png") => {}
            _ => anyhow::bail!(
                "--plot {}: unknown plot format (use a .svg or .png file name)",
                p.display()
            ),
        }
        if objs.len() < 2 {
            anyhow::bail!(
                "--plot {}: a plot needs at least two objectives, --objectives `{objectives}` has one",
                p.display()
            );
        }
    }
    let out_path = match out {
        Some(p) => {
            if extension(p).as_deref() != Some("parquet") {
                anyhow::bail!(
                    "--out {}: the ranked table is written as Parquet (use a .parquet file name)",
                    p.display()
                );
            }
            p.to_path_buf()
        }
        None => default_output(input),
    };

    let df = read_parquet(input)?;
    if df.height() == 0 {
        anyhow::bail!("{}: the file has no rows", input.display());
    }
    let (ranked, counts) = pareto_ranks_counted(&df, &objs, filter)
        .map_err(|e| anyhow::anyhow!("{}: {e}", input.display()))?;
    if ranked.height() == 0 {
        let has_feasible = df.schema().contains("feasible");
        anyhow::bail!(
            "{}: no designs left to rank: {} rows, {} {}, {} {}, {} with every objective present (not null or NaN)",
            input.display(),
            counts.input,
            counts.feasible,
            if has_feasible { "feasible" } else { "considered (no `feasible` column)" },
            counts.filtered,
            filter.map_or("(no filter)".to_string(), |f| format!("pass the filter `{f}`")),
            counts.ranked
        );
    }

    let mut to_write = ranked.clone();
    atomic_write(&out_path, |file| {
        ParquetWriter::new(file)
            .finish(&mut to_write)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })?;

    let base = baseline_row(&df);
    let base_label = base.and_then(|i| labels(&df).ok().map(|l| l[i].clone()));
    let base_rank = base_label.as_ref().and_then(|_| {
        // The baseline's rank, found by its label in the ranked frame.
        let l = labels(&ranked).ok()?;
        let r = ranked.column(RANK_COLUMN).ok()?.u32().ok()?.clone();
        let name = base_label.as_ref()?;
        l.iter().position(|x| x == name).and_then(|i| r.get(i))
    });
    if let Some(p) = plot {
        let baseline = match base {
            Some(i) if objs.len() >= 2 => {
                let x = f64_values(&df, &objs[0].column)?[i].unwrap_or(f64::NAN);
                let y = f64_values(&df, &objs[1].column)?[i].unwrap_or(f64::NAN);
                let name = base_label.clone().unwrap_or_else(|| "baseline".into());
                let name = match base_rank {
                    Some(r) => format!("{name} (rank {r})"),
                    None => format!("{name} (not ranked)"),
                };
                Some((x, y, name))
            }
            _ => None,
        };
        let svg = front_svg(&ranked, &objs, baseline)?;
        if extension(p).as_deref() == Some("png") {
            let png = crate::png::svg_to_png(&svg)
                .map_err(|e| anyhow::anyhow!("--plot {}: {e}", p.display()))?;
            atomic_write(p, |f| f.write_all(&png))?;
        } else {
            atomic_write(p, |f| f.write_all(svg.as_bytes()))?;
        }
    }

    // The front.
    let rank = ranked
        .column(RANK_COLUMN)
        .and_then(|c| c.u32().cloned())
        .map_err(polars_err)?;
    let fronts = rank.max().unwrap_or(0);
    let on_front: Vec<usize> = rank
        .iter()
        .enumerate()
        .filter(|(_, r)| *r == Some(1))
        .map(|(i, _)| i)
        .collect();
    let names = labels(&ranked)?;
    let values: Vec<Vec<Option<f64>>> = objs
        .iter()
        .map(|o| f64_values(&ranked, &o.column))
        .collect::<Result<_>>()?;
    let ranges: Vec<(f64, f64)> = values
        .iter()
        .map(|v| {
            on_front
                .iter()
                .filter_map(|&i| v[i])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x), hi.max(x))
                })
        })
        .collect();

    if json {
        let objectives_json: Vec<_> = objs
            .iter()
            .zip(&ranges)
            .map(|(o, (lo, hi))| {
                serde_json::json!({
                    "column": o.column, "sense": o.sense.as_str(),
                    "front_min": lo, "front_max": hi,
                })
            })
            .collect();
        let front_json: Vec<_> = on_front
            .iter()
            .map(|&i| {
                let mut m = serde_json::Map::new();
                m.insert("design".into(), names[i].clone().into());
                for (o, v) in objs.iter().zip(&values) {
                    m.insert(o.column.clone(), serde_json::json!(v[i]));
                }
                serde_json::Value::Object(m)
            })
            .collect();
        let doc = serde_json::json!({
            "input": input.display().to_string(),
            "output": out_path.display().to_string(),
            "plot": plot.map(|p| p.display().to_string()),
            "filter": filter,
            "rows": counts.input,
            "feasible": counts.feasible,
            "passed_filter": counts.filtered,
            "ranked": counts.ranked,
            "fronts": fronts,
            "front_size": on_front.len(),
            "baseline": base_label,
            "baseline_rank": base_rank,
            "objectives": objectives_json,
            "front": front_json,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }

    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} rows, {} feasible, {} {}, {} ranked into {fronts} fronts",
        input.display(),
        counts.input,
        counts.feasible,
        counts.filtered,
        filter.map_or("(no filter)".to_string(), |f| format!("pass `{f}`")),
        counts.ranked
    );
    let _ = writeln!(s, "Pareto front: {} designs", on_front.len());
    for (o, (lo, hi)) in objs.iter().zip(&ranges) {
        let _ = writeln!(
            s,
            "  {} {}: {} .. {}",
            o.sense.as_str(),
            o.column,
            fmt_num(*lo),
            fmt_num(*hi)
        );
    }
    if let Some(name) = &base_label {
        let _ = writeln!(
            s,
            "baseline `{name}`: {}",
            base_rank.map_or(
                "not ranked (infeasible, filtered out or incomplete)".into(),
                |r| { format!("rank {r}") }
            )
        );
    }
    let w0 = on_front
        .iter()
        .take(SUMMARY_ROWS)
        .map(|&i| names[i].len())
        .max()
        .unwrap_or(0)
        .max("design".len());
    let _ = write!(s, "  {:<w0$}", "design");
    for o in &objs {
        let _ = write!(s, "  {:>w$}", o.column, w = o.column.len().max(10));
    }
    s.push('\n');
    for &i in on_front.iter().take(SUMMARY_ROWS) {
        let _ = write!(s, "  {:<w0$}", names[i]);
        for (o, v) in objs.iter().zip(&values) {
            let cell = v[i].map_or("null".into(), fmt_num);
            let _ = write!(s, "  {:>w$}", cell, w = o.column.len().max(10));
        }
        s.push('\n');
    }
    if on_front.len() > SUMMARY_ROWS {
        let _ = writeln!(s, "  … {} more on the front", on_front.len() - SUMMARY_ROWS);
    }
    let _ = writeln!(s, "wrote {}", out_path.display());
    if let Some(p) = plot {
        let _ = writeln!(s, "wrote {}", p.display());
    }
    print!("{s}");
    Ok(())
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
        let mut rng = crate::evaluate::SplitMix64(7);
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
        let mut rng = crate::evaluate::SplitMix64(11);
        let pts: Vec<f64> = (0..800).map(|_| (rng.next_f64() * 9.0).floor()).collect();
        let three: Vec<f64> = pts.chunks(2).flat_map(|c| [c[0], c[1], 1.0]).collect();
        assert_eq!(non_dominated_ranks(&pts, 2), non_dominated_ranks(&three, 3));
    }

    #[test]
    fn objectives_parse_and_errors_name_the_token() {
        let o = parse_objectives(" max:mpg_combined , MIN:accel_0_60_s").unwrap();
        assert_eq!(
            o,
            vec![
                Objective {
                    sense: Sense::Max,
                    column: "mpg_combined".into()
                },
                Objective {
                    sense: Sense::Min,
                    column: "accel_0_60_s".into()
                }
            ]
        );
        for (bad, token) in [
            ("max:a,best:b", "`best`"),
            ("max:a,b", "`b`"),
            ("max:a,,min:b", "empty"),
            ("max:", "`max:`"),
            ("max:a,min:a", "`a`"),
            ("", "no objectives"),
        ] {
            let e = parse_objectives(bad).unwrap_err().to_string();
            assert!(e.contains(token), "{bad}: {e}");
        }
    }

    #[test]
    fn filter_parses_the_documented_grammar() {
        let f = parse_filter("a.b <= -1.5e1 and not flag && `x y` != 'baseline' and ok == true")
            .unwrap();
        assert_eq!(
            f.clauses,
            vec![
                Clause::Compare {
                    column: "a.b".into(),
                    op: CmpOp::Le,
                    value: Value::Number(-15.0)
                },
                Clause::Flag {
                    column: "flag".into(),
                    negated: true
                },
                Clause::Compare {
                    column: "x y".into(),
                    op: CmpOp::Ne,
                    value: Value::Text("baseline".into())
                },
                Clause::Compare {
                    column: "ok".into(),
                    op: CmpOp::Eq,
                    value: Value::Bool(true)
                },
            ]
        );
        for (bad, token) in [
            ("a < ", "the end of the filter"),
            ("a = 3", "`=`"),
            ("a < 3 b > 2", "`b`"),
            ("a < 3 or b", "`or`"),
            ("a < 1.2.3", "`1.2.3`"),
            ("a < 'x'", "`'x'`"),
            ("< 3", "`<`"),
            ("a < 3 and", "`and`"),
            ("not a < 3", "`not`"),
            ("a < 'x", "unterminated"),
            ("a # 3", "`#`"),
            ("   ", "empty"),
        ] {
            let e = parse_filter(bad).unwrap_err().to_string();
            assert!(e.contains(token), "{bad}: {e}");
        }
    }

    #[test]
    fn default_output_sits_beside_the_input() {
        assert_eq!(
            default_output(Path::new("runs/sweep.parquet")),
            PathBuf::from("runs/sweep.pareto.parquet")
        );
    }
}
