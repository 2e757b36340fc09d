//! The `hevx pareto` command.

use std::fmt::Write as _;
use std::path::Path;

use polars::prelude::*;

use crate::io::plot::{check_folder, Format};
use crate::io::trace::atomic_write;

use crate::analysis::pareto::sql::{check_filter_syntax, parse_objectives};
use crate::analysis::pareto::{
    baseline_row, default_output, front_figure, labels, objective_values, pareto_ranks_counted,
    read_parquet, RANK_COLUMN,
};
use crate::analysis::pareto::{Objective, RowCounts};
use crate::error::{file_error, usage, Result};

/// Rows of the front printed by the text summary.
const SUMMARY_ROWS: usize = 20;

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

fn fmt_num(v: f64) -> String {
    if v.abs() >= 1000.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

/// The key-value metadata of a Parquet file (empty when it has none), less the `ARROW:` keys
/// the writer itself keeps there (the Arrow schema, which would hide the added `rank` column).
fn parquet_metadata(path: &Path) -> crate::Result<Vec<(String, String)>> {
    let file = std::fs::File::open(path).map_err(|e| crate::HevxError::io(path, e))?;
    let mut reader = ParquetReader::new(file);
    let meta = reader
        .get_metadata()
        .map_err(|e| file_error(path, format!("not a readable Parquet file: {e}")))?;
    Ok(meta
        .key_value_metadata()
        .iter()
        .flatten()
        .filter(|kv| !kv.key.starts_with("ARROW:"))
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect())
}

/// What the ranked file records about its making: the input file's own metadata, then the
/// input, objectives, filter and hevx build (these replace input keys of the same name).
fn provenance(
    input: &Path,
    objectives: &str,
    filter: Option<&str>,
    inherited: Vec<(String, String)>,
) -> Vec<(String, String)> {
    let own = [
        ("pareto_input", input.display().to_string()),
        ("pareto_objectives", objectives.to_string()),
        ("pareto_filter", filter.unwrap_or("").to_string()),
        (
            "pareto_hevx_version",
            crate::io::provenance::VERSION.to_string(),
        ),
        (
            "pareto_hevx_commit",
            crate::io::provenance::COMMIT.to_string(),
        ),
    ];
    let mut out: Vec<(String, String)> = inherited
        .into_iter()
        .filter(|(k, _)| !own.iter().any(|(o, _)| o == k))
        .collect();
    out.extend(own.into_iter().map(|(k, v)| (k.to_string(), v)));
    out
}

/// `hevx pareto FILE`: reads the results Parquet, ranks it (see [`crate::analysis::pareto::pareto_ranks`]), writes
/// the ranked rows as Parquet (default `<stem>.pareto.parquet` beside the input) through a
/// temporary file and a rename, with the input's key-value metadata and the ranking's own
/// (`pareto_input`, `pareto_objectives`, `pareto_filter`, `pareto_hevx_version`,
/// `pareto_hevx_commit`); optionally an SVG or PNG plot of the first two objectives; and prints
/// a summary of the front (or JSON with `json`). Every argument, and the folders the outputs go
/// to, are checked before anything is read or written.
pub fn run_pareto(
    input: &Path,
    objectives: &str,
    filter: Option<&str>,
    out: Option<&Path>,
    plot: Option<&Path>,
    json: bool,
) -> crate::Result<()> {
    // Everything that can be checked before reading is checked first.
    let objs = parse_objectives(objectives)?;
    if let Some(f) = filter {
        check_filter_syntax(f)?;
    }
    if let Some(p) = plot {
        Format::from_path(p, "--plot")?;
        if objs.len() < 2 {
            return Err(usage(
                &format!("--plot {}", p.display()),
                format!(
                    "a plot needs at least two objectives, --objectives `{objectives}` has one"
                ),
            ));
        }
    }
    let out_path = match out {
        Some(p) => {
            if extension(p).as_deref() != Some("parquet") {
                return Err(usage(
                    &format!("--out {}", p.display()),
                    "the ranked table is written as Parquet (use a .parquet file name)",
                ));
            }
            p.to_path_buf()
        }
        None => default_output(input),
    };
    check_folder(&out_path, "--out")?;
    if let Some(p) = plot {
        check_folder(p, "--plot")?;
    }

    let df = read_parquet(input)?;
    let metadata = provenance(input, objectives, filter, parquet_metadata(input)?);
    if df.height() == 0 {
        return Err(file_error(input, "the file has no rows"));
    }
    let (ranked, counts) =
        pareto_ranks_counted(&df, &objs, filter).map_err(|e| file_error(input, e.to_string()))?;
    if ranked.height() == 0 {
        let has_feasible = df.schema().contains("feasible");
        return Err(file_error(input, format!(
            "no designs left to rank: {} rows, {} {}, {} {}, {} with every objective present (not null or NaN)",
            counts.input,
            counts.feasible,
            if has_feasible { "feasible" } else { "considered (no `feasible` column)" },
            counts.filtered,
            filter.map_or("(no filter)".to_string(), |f| format!("pass the filter `{f}`")),
            counts.ranked
        )));
    }

    let mut to_write = ranked.clone();
    atomic_write(&out_path, |file| {
        ParquetWriter::new(file)
            .with_key_value_metadata(Some(KeyValueMetadata::from_static(metadata.clone())))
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
                let at = objs
                    .iter()
                    .map(|o| Ok(objective_values(&df, o)?[i].unwrap_or(f64::NAN)))
                    .collect::<Result<Vec<f64>>>()?;
                let name = base_label.clone().unwrap_or_else(|| "baseline".into());
                let name = match base_rank {
                    Some(r) => format!("{name} (rank {r})"),
                    None => format!("{name} (not ranked)"),
                };
                Some((at, name))
            }
            _ => None,
        };
        front_figure(&ranked, &objs, baseline)?
            .write(p)
            .map_err(|e| usage(&format!("--plot {}", p.display()), e.to_string()))?;
    }

    let report = FrontReport::new(
        input, &out_path, plot, filter, &counts, &ranked, &objs, base_label, base_rank,
    )?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report.json())?);
    } else {
        print!("{}", report.text());
    }
    Ok(())
}

/// What `hevx pareto` says of a ranking: the counts, the front's designs and the range of each
/// objective over them, and the baseline's rank.
struct FrontReport<'a> {
    input: &'a Path,
    out_path: &'a Path,
    plot: Option<&'a Path>,
    filter: Option<&'a str>,
    counts: &'a RowCounts,
    objs: &'a [Objective],
    fronts: u32,
    /// Rows of the ranked frame on the first front.
    on_front: Vec<usize>,
    names: Vec<String>,
    /// Each objective's value on every ranked row.
    values: Vec<Vec<Option<f64>>>,
    /// Each objective's (least, most) over the front.
    ranges: Vec<(f64, f64)>,
    base_label: Option<String>,
    base_rank: Option<u32>,
}

impl<'a> FrontReport<'a> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        input: &'a Path,
        out_path: &'a Path,
        plot: Option<&'a Path>,
        filter: Option<&'a str>,
        counts: &'a RowCounts,
        ranked: &DataFrame,
        objs: &'a [Objective],
        base_label: Option<String>,
        base_rank: Option<u32>,
    ) -> Result<FrontReport<'a>> {
        let rank = ranked.column(RANK_COLUMN).and_then(|c| c.u32().cloned())?;
        let fronts = rank.max().unwrap_or(0);
        let on_front: Vec<usize> = rank
            .iter()
            .enumerate()
            .filter(|(_, r)| *r == Some(1))
            .map(|(i, _)| i)
            .collect();
        let names = labels(ranked)?;
        let values: Vec<Vec<Option<f64>>> = objs
            .iter()
            .map(|o| objective_values(ranked, o))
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
        Ok(FrontReport {
            input,
            out_path,
            plot,
            filter,
            counts,
            objs,
            fronts,
            on_front,
            names,
            values,
            ranges,
            base_label,
            base_rank,
        })
    }

    /// The report as `--json` prints it.
    fn json(&self) -> serde_json::Value {
        let objectives_json: Vec<_> = self
            .objs
            .iter()
            .zip(&self.ranges)
            .map(|(o, (lo, hi))| {
                serde_json::json!({
                    "column": o.column, "sense": o.sense.as_str(),
                    "front_min": lo, "front_max": hi,
                })
            })
            .collect();
        let front_json: Vec<_> = self
            .on_front
            .iter()
            .map(|&i| {
                let mut m = serde_json::Map::new();
                m.insert("design".into(), self.names[i].clone().into());
                for (o, v) in self.objs.iter().zip(&self.values) {
                    m.insert(o.column.clone(), serde_json::json!(v[i]));
                }
                serde_json::Value::Object(m)
            })
            .collect();
        let counts = self.counts;
        serde_json::json!({
            "input": self.input.display().to_string(),
            "output": self.out_path.display().to_string(),
            "plot": self.plot.map(|p| p.display().to_string()),
            "filter": self.filter,
            "rows": counts.input,
            "feasible": counts.feasible,
            "passed_filter": counts.filtered,
            "ranked": counts.ranked,
            "fronts": self.fronts,
            "front_size": self.on_front.len(),
            "baseline": self.base_label,
            "baseline_rank": self.base_rank,
            "objectives": objectives_json,
            "front": front_json,
        })
    }

    /// The report as text: the counts, the front's ranges, the baseline and the first
    /// [`SUMMARY_ROWS`] designs of the front.
    fn text(&self) -> String {
        let (counts, objs, on_front, names) = (self.counts, self.objs, &self.on_front, &self.names);
        let fronts = self.fronts;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {} rows, {} feasible, {} {}, {} ranked into {fronts} fronts",
            self.input.display(),
            counts.input,
            counts.feasible,
            counts.filtered,
            self.filter
                .map_or("(no filter)".to_string(), |f| format!("pass `{f}`")),
            counts.ranked
        );
        let _ = writeln!(s, "Pareto front: {} designs", on_front.len());
        for (o, (lo, hi)) in objs.iter().zip(&self.ranges) {
            let _ = writeln!(
                s,
                "  {} {}: {} .. {}",
                o.sense.as_str(),
                o.column,
                fmt_num(*lo),
                fmt_num(*hi)
            );
        }
        if let Some(name) = &self.base_label {
            let _ = writeln!(
                s,
                "baseline `{name}`: {}",
                self.base_rank.map_or(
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
        for o in objs {
            let _ = write!(s, "  {:>w$}", o.column, w = o.column.len().max(10));
        }
        s.push('\n');
        for &i in on_front.iter().take(SUMMARY_ROWS) {
            let _ = write!(s, "  {:<w0$}", names[i]);
            for (o, v) in objs.iter().zip(&self.values) {
                let cell = v[i].map_or("null".into(), fmt_num);
                let _ = write!(s, "  {:>w$}", cell, w = o.column.len().max(10));
            }
            s.push('\n');
        }
        if on_front.len() > SUMMARY_ROWS {
            let _ = writeln!(s, "  … {} more on the front", on_front.len() - SUMMARY_ROWS);
        }
        let _ = writeln!(s, "wrote {}", self.out_path.display());
        if let Some(p) = self.plot {
            let _ = writeln!(s, "wrote {}", p.display());
        }
        s
    }
}
