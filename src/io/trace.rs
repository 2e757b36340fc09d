//! Writing a run's per-step trace as Parquet or CSV, both through Polars. Files are written to a
//! temporary name beside the target and renamed into place, so a failed or interrupted write
//! never leaves a truncated file under the final name.

use std::io::Write;
use std::path::{Path, PathBuf};

use polars::prelude::*;

use crate::error::{HevxError, Result};
use crate::eval::sim::TraceRow;

/// A column of a table: a name with its unit, and its values.
pub enum ColumnData {
    F64(Vec<f64>),
    Bool(Vec<bool>),
    U32(Vec<u32>),
    Str(Vec<String>),
    /// Nullable numbers (null where a value does not exist, e.g. an mpg with no fuel burnt).
    OptF64(Vec<Option<f64>>),
    /// Nullable text.
    OptStr(Vec<Option<String>>),
}

/// A table as named columns, in order.
pub struct Table {
    pub columns: Vec<(String, ColumnData)>,
}

impl Table {
    /// A table from (name, column) pairs.
    pub fn named(columns: Vec<(&str, ColumnData)>) -> Table {
        Table {
            columns: columns
                .into_iter()
                .map(|(n, c)| (n.to_string(), c))
                .collect(),
        }
    }

    /// The trace's columns. Names carry their units; `tc_state` is 0 locked, 1 open
    /// (multiplication), 2 open (coupling), 3 disengaged.
    pub fn from_trace(rows: &[TraceRow]) -> Table {
        let f = |g: fn(&TraceRow) -> f64| ColumnData::F64(rows.iter().map(g).collect());
        let b = |g: fn(&TraceRow) -> bool| ColumnData::Bool(rows.iter().map(g).collect());
        let columns: Vec<(&str, ColumnData)> = vec![
            ("time_s", f(|r| r.time_s)),
            ("speed_mps", f(|r| r.speed_mps)),
            ("accel_mps2", f(|r| r.accel_mps2)),
            ("grade", f(|r| r.grade)),
            ("wheel_torque_nm", f(|r| r.wheel_torque_nm)),
            (
                "mode",
                ColumnData::Str(rows.iter().map(|r| r.mode.to_string()).collect()),
            ),
            ("cvt_ratio", f(|r| r.cvt_ratio)),
            (
                "tc_state",
                ColumnData::U32(rows.iter().map(|r| r.tc_state as u32).collect()),
            ),
            ("crank_speed_radps", f(|r| r.crank_speed_radps)),
            ("crank_torque_request_nm", f(|r| r.crank_torque_request_nm)),
            ("engine_on", b(|r| r.engine_on)),
            ("engine_speed_radps", f(|r| r.engine_speed_radps)),
            ("engine_torque_nm", f(|r| r.engine_torque_nm)),
            ("fuel_rate_kg_s", f(|r| r.fuel_rate_kg_s)),
            ("isa_torque_nm", f(|r| r.isa_torque_nm)),
            ("isa_power_w", f(|r| r.isa_power_w)),
            ("battery_power_w", f(|r| r.battery_power_w)),
            ("battery_current_a", f(|r| r.battery_current_a)),
            ("soc", f(|r| r.soc)),
            ("brake_torque_nm", f(|r| r.brake_torque_nm)),
            ("unmet_torque_nm", f(|r| r.unmet_torque_nm)),
            ("feasible", b(|r| r.feasible)),
            ("lambda_kg", f(|r| r.lambda_kg)),
            ("hamiltonian_kg_s", f(|r| r.hamiltonian_kg_s)),
        ];
        Table {
            columns: columns
                .into_iter()
                .map(|(n, c)| (n.to_string(), c))
                .collect(),
        }
    }

    pub fn height(&self) -> usize {
        self.columns.first().map_or(0, |(_, c)| match c {
            ColumnData::F64(v) => v.len(),
            ColumnData::Bool(v) => v.len(),
            ColumnData::U32(v) => v.len(),
            ColumnData::Str(v) => v.len(),
            ColumnData::OptF64(v) => v.len(),
            ColumnData::OptStr(v) => v.len(),
        })
    }

    /// The table as a Polars data frame.
    pub fn to_dataframe(&self) -> PolarsResult<DataFrame> {
        let cols = self
            .columns
            .iter()
            .map(|(name, c)| {
                let name: PlSmallStr = name.as_str().into();
                match c {
                    ColumnData::F64(v) => Column::new(name, v),
                    ColumnData::Bool(v) => Column::new(name, v),
                    ColumnData::U32(v) => Column::new(name, v),
                    ColumnData::Str(v) => Column::new(name, v),
                    ColumnData::OptF64(v) => Column::new(name, v),
                    ColumnData::OptStr(v) => Column::new(name, v),
                }
            })
            .collect();
        DataFrame::new(self.height(), cols)
    }
}

/// Output format chosen from a file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Parquet,
    Csv,
}

impl Format {
    pub fn from_path(path: &Path) -> Result<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
        {
            Some(e) if e == "parquet" => Ok(Format::Parquet),
            Some(e) if e == "csv" => Ok(Format::Csv),
            _ => Err(crate::error::file_error(
                path,
                "unknown output format (use a .parquet or .csv file name)",
            )),
        }
    }
}

/// Writes `table` to `path` (format from its extension) through a temporary file and a rename.
pub fn write_table(table: &Table, path: &Path) -> Result<()> {
    write_table_with_metadata(table, path, &[])
}

/// [`write_table`] with file-level key/value metadata (Parquet only; ignored for CSV).
pub fn write_table_with_metadata(
    table: &Table,
    path: &Path,
    metadata: &[(String, String)],
) -> Result<()> {
    let format = Format::from_path(path)?;
    let mut df = table
        .to_dataframe()
        .map_err(|e| crate::error::file_error(path, format!("{e}")))?;
    atomic_write(path, |file| match format {
        Format::Csv => write_csv(&mut df, file),
        Format::Parquet => {
            let kv =
                (!metadata.is_empty()).then(|| KeyValueMetadata::from_static(metadata.to_vec()));
            ParquetWriter::new(file)
                .with_key_value_metadata(kv)
                .finish(&mut df)
                .map(|_| ())
                .map_err(std::io::Error::other)
        }
    })
}

/// The file [`atomic_write`] hands to its writer: it keeps the first I/O error a write or flush
/// met, so that an encoder which replaces that error with its own (Polars' Parquet writer reports
/// a full disk as "Invalid thrift: transport error") can still be reported by its cause.
pub struct AtomicFile {
    file: std::fs::File,
    first_error: Option<std::io::Error>,
}

impl AtomicFile {
    fn keep<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            if self.first_error.is_none() && e.kind() != std::io::ErrorKind::Interrupted {
                self.first_error = Some(match e.raw_os_error() {
                    Some(code) => std::io::Error::from_raw_os_error(code),
                    None => std::io::Error::new(e.kind(), e.to_string()),
                });
            }
        }
        r
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.file.write(buf);
        self.keep(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.file.flush();
        self.keep(r)
    }
}

/// Writes `df` as CSV with a header row through Polars' writer, which quotes a field only when
/// it holds the separator, a quote or a line break; nulls are empty fields.
pub fn write_csv(df: &mut DataFrame, file: &mut impl Write) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(file);
    CsvWriter::new(&mut w)
        .include_header(true)
        .finish(df)
        .map_err(std::io::Error::other)?;
    w.flush()
}

/// Creates `path` by writing a sibling temporary file with `write` and renaming it over `path`.
/// On any error the temporary file is removed and `path` is left as it was. The error reported
/// is the operating system's (e.g. "No space left on device") whenever a write met one, whatever
/// `write` made of it.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut AtomicFile) -> std::io::Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = AtomicFile {
            file: std::fs::File::create(&tmp)?,
            first_error: None,
        };
        if let Err(e) = write(&mut f) {
            return Err(f.first_error.take().unwrap_or(e));
        }
        f.file.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        HevxError::io(path, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_disk_is_reported_as_the_os_error() {
        // /dev/full accepts the open and fails every write with ENOSPC (Linux).
        let full = Path::new("/dev/full");
        if !full.exists() {
            return;
        }
        let mut f = AtomicFile {
            file: std::fs::OpenOptions::new().write(true).open(full).unwrap(),
            first_error: None,
        };
        let table = Table::named(vec![("x_m", ColumnData::F64(vec![1.0; 100_000]))]);
        let mut df = table.to_dataframe().unwrap();
        assert!(ParquetWriter::new(&mut f).finish(&mut df).is_err());
        let kept = f.first_error.expect("the write error is kept");
        assert_eq!(kept.raw_os_error(), Some(28), "{kept}");
        assert!(
            kept.to_string().contains("No space left on device"),
            "{kept}"
        );
    }
}
