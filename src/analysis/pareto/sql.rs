//! Objectives and `--filter` expressions as SQL expressions, translated by Polars' SQL front end
//! (`polars::sql::sql_expr`).
//!
//! A filter is any SQL boolean expression over the table's columns: comparisons, `and`, `or`,
//! `not`, parentheses, `IN (…)`, `BETWEEN … AND …`, `IS NULL`, arithmetic and SQL functions,
//! e.g. `(battery_strings >= 3 or isa_peak_power_kw = 0) and udds_mpg between 40 and 70`.
//! Strings are in single quotes (`design != 'baseline'`); a column whose name is not a plain
//! SQL identifier is quoted with double quotes or backticks (`"odd name"`). A row whose filter
//! value is null is dropped (SQL's `WHERE`); NaN compares as larger than every number (Polars'
//! ordering), so `x < 3` drops NaN and `x > 3` keeps it.
//!
//! An objective is `max:EXPR` or `min:EXPR`, where EXPR is a column or any numeric SQL
//! expression, e.g. `max:least(udds_mpg, hwfet_mpg)` for the worse of two cycles.

use polars::prelude::*;

use crate::error::HevxError;

use super::{available, Result};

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

/// One objective: a numeric column or SQL expression (`column`, as written) and its sense.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Objective {
    pub sense: Sense,
    pub column: String,
}

/// Splits at the commas outside parentheses and quotes.
fn split_top_level(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut depth, mut quote, mut start) = (0i32, None::<char>, 0);
    for (i, c) in s.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '\'' | '"' | '`') => quote = Some(c),
            (None, '(') => depth += 1,
            (None, ')') => depth -= 1,
            (None, ',') if depth == 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// Parses `max:mpg_combined,min:accel_0_60_s[,...]` (spaces around tokens are ignored; the
/// sense is case-insensitive; a comma inside parentheses belongs to the expression). Errors name
/// the bad token; an objective may appear only once.
pub fn parse_objectives(s: &str) -> Result<Vec<Objective>> {
    let bad = |msg: String| HevxError::Expression {
        what: format!("--objectives `{s}`"),
        message: format!("{msg} (expected `max:EXPR` or `min:EXPR`, comma-separated)"),
    };
    if s.trim().is_empty() {
        return Err(bad("no objectives".into()));
    }
    let mut out: Vec<Objective> = Vec::new();
    for tok in split_top_level(s) {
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
                "objective `{t}`: `{column}` contains `:` (separate objectives with commas)"
            )));
        }
        if out.iter().any(|o| o.column == column) {
            return Err(bad(format!("`{column}` is given twice")));
        }
        out.push(Objective {
            sense,
            column: column.to_string(),
        });
    }
    Ok(out)
}

/// `sqlparser`'s position, `at Line: 1, Column: 7`, as a character position in the text.
fn readable(message: &str) -> String {
    let m = message
        .trim_start_matches("sql parser error: ")
        .replace("found: EOF", "found the end of the expression");
    match m.find(" at Line: ") {
        Some(i) => {
            let column = m[i..].rsplit("Column: ").next().unwrap_or("").trim();
            format!("{} at character {column}", &m[..i])
        }
        None => m,
    }
}

/// Translates one SQL expression. A syntax error names what the parser expected and found, and
/// where. `what` is the flag and its text, for messages.
fn translate(text: &str, what: &str) -> Result<Expr> {
    let err = |message: String| HevxError::Expression {
        what: what.to_string(),
        message,
    };
    if text.trim().is_empty() {
        return Err(err("empty expression".into()));
    }
    match polars::sql::sql_expr(text) {
        // `a < 3 b` parses as the select item `a < 3 AS b`: a word after a complete expression.
        Ok(Expr::Alias(_, name)) => Err(err(format!(
            "not a valid SQL expression: unexpected `{name}` after a complete expression (join \
             conditions with `and` or `or`)"
        ))),
        Ok(e) => Ok(e),
        Err(first) => {
            // `sql_expr` reports a failed parse without a position; the same text as a `WHERE`
            // clause of a query gives the parser's own message with its location.
            let mut ctx = polars::sql::SQLContext::new();
            let query = format!("SELECT * FROM t WHERE {text}");
            let offset = "SELECT * FROM t WHERE ".len();
            let detail = match ctx.execute(&query) {
                Err(e) => {
                    let msg = e.to_string();
                    // Shift the position back to the expression's own characters.
                    match msg.rfind("Column: ") {
                        Some(i) if msg.contains(" at Line: 1,") => {
                            let n: usize = msg[i + 8..]
                                .trim()
                                .parse()
                                .unwrap_or(offset + 1)
                                .max(offset + 1);
                            readable(&format!("{} Column: {}", &msg[..i], n - offset))
                        }
                        _ => readable(&msg),
                    }
                }
                Ok(_) => readable(&first.to_string()),
            };
            Err(err(format!("not a valid SQL expression: {detail}")))
        }
    }
}

/// Checks that every column `e` reads is in `schema`; the error names the first that is not.
fn check_columns(e: &Expr, schema: &Schema, what: &str) -> Result<()> {
    for name in e.clone().meta().root_names() {
        if !schema.contains(name.as_str()) {
            // `battery.strings` unquoted reads as the field `strings` of a column `battery`.
            let prefix = format!("{name}.");
            let hint = schema
                .iter_names()
                .find(|n| n.starts_with(prefix.as_str()))
                .map(|n| format!("; a name with a dot is quoted in SQL: \"{n}\""))
                .unwrap_or_default();
            return Err(HevxError::Expression {
                what: what.to_string(),
                message: format!(
                    "unknown column `{name}` (available: {}){hint}",
                    available(schema)
                ),
            });
        }
    }
    Ok(())
}

/// The data type `e` evaluates to over a frame with `schema`, or the type error Polars finds.
/// The expression is evaluated on an empty frame: the schema alone does not check every
/// operation's types (a string compared with a number fails only when it runs).
fn dtype_of(e: &Expr, schema: &Schema, what: &str) -> Result<DataType> {
    let out = DataFrame::empty_with_schema(schema)
        .lazy()
        .select([e.clone().alias("__hevx_expr")])
        .collect()
        .map_err(|err| HevxError::Expression {
            what: what.to_string(),
            message: first_line(&err.to_string()).to_string(),
        })?;
    Ok(out
        .column("__hevx_expr")
        .map(|c| c.dtype().clone())
        .unwrap_or(DataType::Null))
}

fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or(s)
}

/// The `--filter` text as a Polars boolean expression over a frame with `schema`. Errors name
/// a syntax error's position, an unknown column (listing the available ones), a type error, or
/// a filter that is not boolean.
pub fn filter_expr(filter: &str, schema: &Schema) -> Result<Expr> {
    let what = format!("--filter `{filter}`");
    let e = translate(filter, &what)?;
    check_columns(&e, schema, &what)?;
    match dtype_of(&e, schema, &what)? {
        DataType::Boolean => Ok(e),
        dt => Err(HevxError::Expression {
            what,
            message: format!(
                "the filter is {dt}, not boolean: compare it, e.g. `{} > 0`",
                filter.trim()
            ),
        }),
    }
}

/// Checks a filter's syntax alone (before a file is read).
pub fn check_filter_syntax(filter: &str) -> Result<()> {
    translate(filter, &format!("--filter `{filter}`")).map(|_| ())
}

/// The objective as a Float64 expression over a frame with `schema`. Errors name an unknown
/// column or an expression that is not numeric.
pub fn objective_expr(o: &Objective, schema: &Schema) -> Result<Expr> {
    let what = format!("objective `{}`", o.column);
    // A plain column name is taken as it is (it may hold characters SQL would need quoted).
    let e = if schema.contains(o.column.as_str()) {
        col(o.column.as_str())
    } else {
        let e = translate(&o.column, &what)?;
        check_columns(&e, schema, &what)?;
        e
    };
    match dtype_of(&e, schema, &what)? {
        dt if dt.is_primitive_numeric() => Ok(e.cast(DataType::Float64)),
        dt => Err(HevxError::Expression {
            what,
            message: format!("the objective is {dt}, not numeric"),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        // A comma inside parentheses belongs to the expression.
        let o = parse_objectives("max:least(udds_mpg, hwfet_mpg),min:t").unwrap();
        assert_eq!(o[0].column, "least(udds_mpg, hwfet_mpg)");
        assert_eq!(o[1].column, "t");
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

    fn schema() -> Schema {
        Schema::from_iter([
            (PlSmallStr::from("a"), DataType::Float64),
            (PlSmallStr::from("flag"), DataType::Boolean),
            (PlSmallStr::from("x y"), DataType::Float64),
            (PlSmallStr::from("name"), DataType::String),
        ])
    }

    #[test]
    fn filters_translate_and_errors_name_the_problem() {
        let s = schema();
        for ok in [
            "a <= -1.5e1 and not flag and `x y` != 2 and name <> 'baseline'",
            "(a > 1 or flag) and a between 0 and 3",
            "a in (1, 2, 3) or a * 2 + 1 > 4",
            "flag",
        ] {
            assert!(
                filter_expr(ok, &s).is_ok(),
                "{ok}: {:?}",
                filter_expr(ok, &s)
            );
        }
        for (bad, needles) in [
            ("a < ", vec!["end of the expression"]),
            ("a < 3 b > 2", vec!["b"]),
            ("a < 'x", vec!["not a valid SQL expression"]),
            ("   ", vec!["empty"]),
            ("speed < 3", vec!["`speed`", "available", "flag"]),
            ("a", vec!["not boolean", "a > 0"]),
        ] {
            let e = filter_expr(bad, &s).unwrap_err().to_string();
            for n in needles {
                assert!(e.contains(n), "{bad}: `{e}` lacks {n}");
            }
        }
        // A dotted name unquoted is a field access; the message shows the quoted spelling.
        let dotted = Schema::from_iter([(PlSmallStr::from("battery.strings"), DataType::Float64)]);
        let e = filter_expr("battery.strings > 3", &dotted)
            .unwrap_err()
            .to_string();
        assert!(e.contains(r#""battery.strings""#), "{e}");
        assert!(filter_expr(r#""battery.strings" > 3"#, &dotted).is_ok());
    }

    #[test]
    fn objectives_are_numeric_expressions() {
        let s = schema();
        let o = |c: &str| Objective {
            sense: Sense::Max,
            column: c.into(),
        };
        assert!(objective_expr(&o("a"), &s).is_ok());
        assert!(objective_expr(&o("x y"), &s).is_ok());
        assert!(objective_expr(&o("least(a, 2 * a)"), &s).is_ok());
        let e = objective_expr(&o("name"), &s).unwrap_err().to_string();
        assert!(e.contains("`name`") && e.contains("not numeric"), "{e}");
        let e = objective_expr(&o("least(a, b)"), &s)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`b`") && e.contains("available"), "{e}");
    }
}
