//! Drive cycles: speed traces the vehicle has to follow.
//!
//! A [`Cycle`] is a list of samples `(t_i, v_i, grade_i)` in SI units (s, m/s, rise/run). The
//! standard cycles in `data/cycles/` are embedded in the binary ([`BUILT_IN`], [`built_in`]);
//! user cycles are read from CSV ([`from_csv_file`], [`from_csv_str`]); [`resolve`] picks
//! whichever a command-line argument names. The simulator consumes a cycle as [`Step`]s
//! ([`Cycle::steps`]): one per interval between consecutive samples, with the trapezoidal mean
//! speed, so that `Σ v̄·dt` over the steps is exactly [`Cycle::distance_m`].

use std::path::{Path, PathBuf};

use crate::error::{HevxError, Result};
use crate::units::{MPS_PER_KMH, MPS_PER_MPH, M_PER_MI};

/// A drive cycle: samples `(t_i, v_i, grade_i)`; steps need not be uniform.
///
/// Invariants (guaranteed by every constructor in this module; keep them when building one by
/// hand): at least two samples, the three vectors have the same length, `time_s` is finite and
/// strictly increasing, `speed_mps` is finite and `>= 0`, `grade` is finite.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Cycle {
    /// Canonical built-in name (e.g. `"udds"`), or the file stem for a CSV file.
    pub name: String,
    /// Sample times, s; strictly increasing (need not start at 0 or be uniformly spaced).
    pub time_s: Vec<f64>,
    /// Vehicle speed at each sample time, m/s; finite, `>= 0`.
    pub speed_mps: Vec<f64>,
    /// Road grade at each sample, rise/run (dimensionless, 0.05 = 5 %); 0.0 when the source has
    /// no grade column; finite.
    pub grade: Vec<f64>,
    /// Intervals `[t_start, t_end]`, s, in which the vehicle is parked with the key off (the
    /// FTP-75 hot soak): no controller runs and the engine is off, even in a conventional
    /// vehicle. Empty for every other cycle and for CSV files.
    pub key_off_s: Vec<[f64; 2]>,
}

/// One simulation step, from sample `k-1` to sample `k` of a [`Cycle`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Step {
    /// Step length `t_k - t_{k-1}`, s (> 0).
    pub dt_s: f64,
    /// Mean speed over the step `(v_{k-1} + v_k) / 2`, m/s.
    pub v_mean_mps: f64,
    /// Constant acceleration over the step `(v_k - v_{k-1}) / dt`, m/s².
    pub accel_mps2: f64,
    /// Mean grade over the step `(g_{k-1} + g_k) / 2`, rise/run.
    pub grade: f64,
    /// True when the step lies inside one of the cycle's key-off intervals.
    pub key_off: bool,
}

/// Summary figures of a cycle, as reported by `hevx cycles` and written to JSON.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CycleStats {
    /// Cycle name ([`Cycle::name`]).
    pub name: String,
    /// Number of samples.
    pub samples: usize,
    /// Duration `t_last - t_first`, s.
    pub duration_s: f64,
    /// Trapezoidal distance, km.
    pub distance_km: f64,
    /// Trapezoidal distance, miles (international mile).
    pub distance_mi: f64,
    /// Highest sample speed, km/h.
    pub max_speed_kmh: f64,
    /// Highest sample speed, mph.
    pub max_speed_mph: f64,
    /// Mean speed including stops, distance / duration, km/h.
    pub avg_speed_kmh: f64,
}

/// Names of the built-in cycles, in the order `hevx cycles` lists them.
///
/// `udds` (EPA urban, a.k.a. FUDS / FTP-72), `ftp75` (UDDS + 600 s soak + first 505 s of UDDS),
/// `hwfet` (EPA highway), `us06` (EPA aggressive), `sc03` (EPA air-conditioning), `la92`
/// (LA92 unified), `nycc` (New York City Cycle), `nedc` (European NEDC), `japan_10_15`
/// (Japanese 10-15 mode), `wltc_3a` and `wltc_3b` (WLTC class 3a / 3b). See
/// `data/cycles/README.md` for the provenance of the data.
pub const BUILT_IN: &[&str] = &[
    "udds",
    "ftp75",
    "hwfet",
    "us06",
    "sc03",
    "la92",
    "nycc",
    "nedc",
    "japan_10_15",
    "wltc_3a",
    "wltc_3b",
];

/// Alternative names accepted by [`built_in`] (lower case), with the canonical name each maps to.
const ALIASES: &[(&str, &str)] = &[
    ("fuds", "udds"),
    ("ftp72", "udds"),
    ("fhds", "hwfet"),
    ("hwy", "hwfet"),
    ("ftp", "ftp75"),
];

/// Length of the FTP-75 hot soak between the UDDS run and the hot-start phase, s.
pub const FTP75_SOAK_S: f64 = 600.0;

/// Last UDDS sample time (s) repeated as the FTP-75 hot-start phase (samples `t = 0..=505`).
pub const FTP75_HOT_START_END_S: f64 = 505.0;

/// The embedded CSV text of each built-in cycle that has a data file.
fn embedded_csv(name: &str) -> Option<&'static str> {
    Some(match name {
        "udds" => include_str!("../data/cycles/udds.csv"),
        "hwfet" => include_str!("../data/cycles/hwfet.csv"),
        "us06" => include_str!("../data/cycles/us06.csv"),
        "sc03" => include_str!("../data/cycles/sc03.csv"),
        "la92" => include_str!("../data/cycles/la92.csv"),
        "nycc" => include_str!("../data/cycles/nycc.csv"),
        "nedc" => include_str!("../data/cycles/nedc.csv"),
        "japan_10_15" => include_str!("../data/cycles/japan_10_15.csv"),
        "wltc_3a" => include_str!("../data/cycles/wltc_3a.csv"),
        "wltc_3b" => include_str!("../data/cycles/wltc_3b.csv"),
        _ => return None,
    })
}

/// Parses an embedded data file; they are checked by the unit tests, so failure is a bug.
fn parse_embedded(name: &str) -> Option<Cycle> {
    let text = embedded_csv(name)?;
    let path = PathBuf::from(format!("data/cycles/{name}.csv"));
    let cycle = from_csv_str(text, &path)
        .unwrap_or_else(|e| panic!("embedded cycle `{name}` is invalid: {e}"));
    Some(cycle)
}

/// The canonical built-in name for `name`: case-insensitive, surrounding whitespace ignored,
/// aliases (`fuds`, `ftp72` → `udds`; `fhds`, `hwy` → `hwfet`; `ftp` → `ftp75`) resolved.
fn canonical_name(name: &str) -> Option<&'static str> {
    let lower = name.trim().to_ascii_lowercase();
    if let Some(&canonical) = BUILT_IN.iter().find(|&&n| n == lower) {
        return Some(canonical);
    }
    ALIASES
        .iter()
        .find(|(alias, _)| *alias == lower)
        .map(|&(_, canonical)| canonical)
}

/// A built-in cycle by name (one of [`BUILT_IN`]), or `None` when there is none of that name.
///
/// Case-insensitive; the aliases `fuds` / `ftp72` (→ `udds`), `fhds` / `hwy` (→ `hwfet`) and
/// `ftp` (→ `ftp75`) are accepted. The returned cycle's `name` is the canonical name. All
/// built-in cycles are sampled at 1 Hz with zero grade.
///
/// `ftp75` is built from UDDS: all 1370 UDDS samples (`t = 0..=1369` s), then the 600 s hot
/// soak as 1 Hz standstill samples (`t = 1370..=1968` s, `v = 0`), then UDDS samples
/// `t = 0..=505` s shifted by 1369 + 600 s (`t = 1969..=2474` s): 2475 samples, 2474 s, and a
/// distance of exactly the UDDS distance plus that of the first 505 s of UDDS. The soak is a
/// key-off interval (`key_off_s`): the engine is off during it, as in the test procedure.
pub fn built_in(name: &str) -> Option<Cycle> {
    let canonical = canonical_name(name)?;
    if canonical == "ftp75" {
        return Some(ftp75());
    }
    parse_embedded(canonical)
}

/// FTP-75 from the embedded UDDS data (see [`built_in`]).
fn ftp75() -> Cycle {
    let udds = parse_embedded("udds").expect("udds is embedded");
    let t_end = *udds.time_s.last().expect("udds has samples");
    let offset = t_end + FTP75_SOAK_S;
    let mut time_s = udds.time_s.clone();
    let mut speed_mps = udds.speed_mps.clone();
    let mut grade = udds.grade.clone();
    // The soak: 1 Hz standstill samples strictly between the end of UDDS and the hot start.
    let mut t = t_end + 1.0;
    while t < offset {
        time_s.push(t);
        speed_mps.push(0.0);
        grade.push(0.0);
        t += 1.0;
    }
    // The hot start: UDDS samples with t <= 505 s, shifted.
    for k in 0..udds.samples() {
        if udds.time_s[k] > FTP75_HOT_START_END_S {
            break;
        }
        time_s.push(udds.time_s[k] + offset);
        speed_mps.push(udds.speed_mps[k]);
        grade.push(udds.grade[k]);
    }
    Cycle {
        name: "ftp75".to_string(),
        time_s,
        speed_mps,
        grade,
        key_off_s: vec![[t_end, offset]],
    }
}

/// A cycle named on the command line: a built-in name (see [`built_in`]), else a path ending in
/// `.csv` (case-insensitive), which is read with [`from_csv_file`].
///
/// # Errors
/// [`HevxError::UnknownCycle`] (listing the built-in names) for anything that is neither;
/// the errors of [`from_csv_file`] for a `.csv` path.
pub fn resolve(name_or_path: &str) -> Result<Cycle> {
    if let Some(cycle) = built_in(name_or_path) {
        return Ok(cycle);
    }
    if name_or_path.to_ascii_lowercase().ends_with(".csv") {
        return from_csv_file(Path::new(name_or_path));
    }
    Err(HevxError::UnknownCycle {
        name: name_or_path.to_string(),
        known: BUILT_IN.join(", "),
    })
}

/// Reads a cycle CSV file (format: see [`from_csv_str`]); the cycle is named after the file
/// stem.
///
/// # Errors
/// [`HevxError::Io`] naming `path` when the file cannot be read (or is not UTF-8); the errors of
/// [`from_csv_str`] for its content.
pub fn from_csv_file(path: &Path) -> Result<Cycle> {
    let text = std::fs::read_to_string(path).map_err(|e| HevxError::io(path, e))?;
    from_csv_str(&text, path)
}

/// Header names accepted for the time column (s).
const TIME_HEADERS: &[&str] = &["time_s", "time_seconds", "cycSecs"];
/// Header names accepted for the speed column, with the factor to m/s.
const SPEED_HEADERS: &[(&str, f64)] = &[
    ("speed_mps", 1.0),
    ("speed_kmh", MPS_PER_KMH),
    ("speed_mph", MPS_PER_MPH),
    ("speed_meters_per_second", 1.0),
    ("cycMps", 1.0),
];
/// Header names accepted for the grade column (rise/run).
const GRADE_HEADERS: &[&str] = &["grade", "cycGrade"];
/// FASTSim columns that are accepted and ignored.
const IGNORED_HEADERS: &[&str] = &["road_type", "cycRoadType"];

/// Largest accepted |grade| (rise/run); larger values are almost surely percent.
const MAX_ABS_GRADE: f64 = 1.0;

/// Most samples a cycle may have. The optimal controllers tabulate each step's candidate
/// controls before they plan: up to ratios·(torques + 1) + ratios candidates of 40 bytes, 21.8 kB
/// a step at the default 16 × 32 grid (18 kB measured), so a cycle at this bound needs at most
/// about 2.2 GB (a 10⁶-sample cycle would need up to 22 GB). 100 000 samples are 27.8 h at
/// 1 Hz or 2.8 h at 10 Hz; the longest built-in cycle (FTP-75) has 2475.
pub const MAX_CYCLE_SAMPLES: usize = 100_000;

/// Highest accepted speed, m/s (360 km/h): above it no road vehicle of the model can follow.
pub const MAX_SPEED_MPS: f64 = 100.0;

/// Largest accepted |acceleration| between two samples, m/s² (about 3 g; the hardest standard
/// cycle, US06, reaches 3.8 m/s²): beyond it a speed trace is a unit or time-column mistake.
pub const MAX_ABS_ACCEL_MPS2: f64 = 30.0;

/// What a CSV column holds.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Time,
    /// Speed, with the factor that converts the file's unit to m/s.
    Speed(f64),
    Grade,
    Ignored,
}

fn role_of(header: &str) -> Option<Role> {
    if TIME_HEADERS.contains(&header) {
        Some(Role::Time)
    } else if let Some(&(_, factor)) = SPEED_HEADERS.iter().find(|(h, _)| *h == header) {
        Some(Role::Speed(factor))
    } else if GRADE_HEADERS.contains(&header) {
        Some(Role::Grade)
    } else if IGNORED_HEADERS.contains(&header) {
        Some(Role::Ignored)
    } else {
        None
    }
}

fn quoted_list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn accepted_headers() -> String {
    let speeds: Vec<&str> = SPEED_HEADERS.iter().map(|(h, _)| *h).collect();
    format!(
        "accepted columns: time {}; speed (exactly one) {}; optional grade (rise/run) {}; \
         ignored {}",
        quoted_list(TIME_HEADERS),
        quoted_list(&speeds),
        quoted_list(GRADE_HEADERS),
        quoted_list(IGNORED_HEADERS),
    )
}

/// A `HevxError::Cycle` for `file` at `line` (1-based; 0 for the whole file).
fn cycle_error(file: &Path, line: usize, message: String) -> HevxError {
    HevxError::Cycle {
        file: file.to_path_buf(),
        line,
        message,
    }
}

/// The fields of one CSV line, each trimmed of surrounding whitespace and, when it is quoted
/// (`"1.5"`, `"time_s"`), of its quotes (a doubled quote inside stands for one quote; a comma
/// inside quotes belongs to the field). Err for a quote left open.
fn split_fields(line: &str) -> std::result::Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let mut field = String::new();
        while chars.peek().is_some_and(|c| *c != ',' && c.is_whitespace()) {
            chars.next();
        }
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => return Err(format!("a quoted field is not closed in `{line}`")),
                }
            }
            let mut rest = String::new();
            while let Some(&c) = chars.peek() {
                if c == ',' {
                    break;
                }
                rest.push(c);
                chars.next();
            }
            if !rest.trim().is_empty() {
                return Err(format!(
                    "text `{}` after the closing quote of `\"{field}\"` in `{line}`",
                    rest.trim()
                ));
            }
            fields.push(field.trim().to_string());
        } else {
            while let Some(&c) = chars.peek() {
                if c == ',' {
                    break;
                }
                field.push(c);
                chars.next();
            }
            fields.push(field.trim().to_string());
        }
        if chars.next().is_none() {
            return Ok(fields);
        }
    }
}

/// The parsed header line of a cycle CSV.
struct Header {
    /// Column names as written (trimmed, unquoted).
    names: Vec<String>,
    /// What each column holds.
    roles: Vec<Role>,
    /// Index of the time column.
    time_col: usize,
    /// Index of the speed column.
    speed_col: usize,
    /// Factor from the speed column's unit to m/s.
    speed_factor: f64,
}

/// Parses line 1: every column known, no role twice, a time and a speed column present.
fn parse_header(header_line: &str, file: &Path) -> Result<Header> {
    let err = |message: String| cycle_error(file, 1, message);
    let headers = split_fields(header_line).map_err(err)?;
    let mut roles = Vec::with_capacity(headers.len());
    let mut time_col = None;
    let mut speed_col: Option<(usize, f64)> = None;
    let mut grade_col = None;
    let mut ignored_col = None;
    for (i, h) in headers.iter().enumerate() {
        let Some(role) = role_of(h) else {
            return Err(err(format!(
                "unknown column `{h}` in header `{header_line}`; {}",
                accepted_headers()
            )));
        };
        let (previous, what) = match role {
            Role::Time => (time_col.replace(i), "time"),
            Role::Speed(factor) => (speed_col.replace((i, factor)).map(|(j, _)| j), "speed"),
            Role::Grade => (grade_col.replace(i), "grade"),
            Role::Ignored => (ignored_col.replace(i), "road-type"),
        };
        if let Some(j) = previous {
            return Err(err(format!(
                "two {what} columns, `{}` and `{h}`, in header `{header_line}`; give exactly one",
                headers[j]
            )));
        }
        roles.push(role);
    }
    let Some(time_col) = time_col else {
        return Err(err(format!(
            "no time column in header `{header_line}`: expected one of {}",
            quoted_list(TIME_HEADERS)
        )));
    };
    let Some((speed_col, speed_factor)) = speed_col else {
        let speeds: Vec<&str> = SPEED_HEADERS.iter().map(|(h, _)| *h).collect();
        return Err(err(format!(
            "no speed column in header `{header_line}`: expected exactly one of {}",
            quoted_list(&speeds)
        )));
    };
    Ok(Header {
        names: headers,
        roles,
        time_col,
        speed_col,
        speed_factor,
    })
}

/// Parses cycle CSV text; `file` names the source in errors, and its stem names the cycle.
///
/// Format: a header line, then one line per sample, comma-separated. Columns (exact names, any
/// order, surrounding whitespace trimmed):
/// - time, s: `time_s`, or FASTSim's `time_seconds` / `cycSecs`;
/// - exactly one speed column: `speed_mps` (m/s), `speed_kmh` (km/h), `speed_mph` (mph), or
///   FASTSim's `speed_meters_per_second` / `cycMps` (m/s); speeds are converted to m/s;
/// - optionally grade, rise/run: `grade` or FASTSim's `cycGrade` (0.0 when absent);
/// - FASTSim's `road_type` / `cycRoadType` is accepted and ignored.
///
/// A UTF-8 BOM, CRLF line ends, blank trailing lines and quoted fields (`"time_s"`, `"1.5"`)
/// are tolerated.
///
/// # Errors
/// Everything else that is wrong is [`HevxError::Cycle`] with the 1-based line number and the
/// offending text: an unknown, duplicated or missing column, two speed columns, a row with the
/// wrong number of fields (a blank line inside the data included), a field that is not a
/// number, a non-finite value, a negative speed, a time not greater than the previous one, a
/// grade outside `[-1, 1]` (almost surely percent), a speed above [`MAX_SPEED_MPS`], an
/// acceleration between samples beyond ±[`MAX_ABS_ACCEL_MPS2`], a quote left open, fewer than
/// two samples (line 0 for an empty file, else the last non-blank line), or more than
/// [`MAX_CYCLE_SAMPLES`] (line 0, with the count).
pub fn from_csv_str(text: &str, file: &Path) -> Result<Cycle> {
    let lines = counted_lines(text, file)?;
    let header_line = lines[0];
    let header = parse_header(header_line, file)?;

    // Data rows.
    let n_rows = lines.len() - 1;
    if n_rows > MAX_CYCLE_SAMPLES {
        return Err(cycle_error(
            file,
            0,
            format!(
                "{n_rows} samples: more than the {MAX_CYCLE_SAMPLES} a cycle may have (the \
                 optimal controllers keep about 22 kB per step; split the cycle or resample it)"
            ),
        ));
    }
    let mut time_s = Vec::with_capacity(n_rows);
    let mut speed_mps = Vec::with_capacity(n_rows);
    let mut grade = Vec::with_capacity(n_rows);
    let mut prev: Option<Sample> = None;
    for (idx, &row) in lines.iter().enumerate().skip(1) {
        let line = idx + 1;
        let sample = parse_row(row, line, &header, header_line, file)?;
        if let Some(prev) = &prev {
            check_step(prev, &sample, line, file)?;
        }
        time_s.push(sample.time_s);
        speed_mps.push(sample.speed_mps);
        grade.push(sample.grade);
        prev = Some(sample);
    }
    check_sample_count(time_s.len(), lines.len(), file)?;
    let name = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Cycle {
        name,
        time_s,
        speed_mps,
        grade,
        key_off_s: Vec::new(),
    })
}

/// The lines of `text` that count (a UTF-8 BOM and CR line ends removed, blank trailing lines
/// dropped), the header first; an empty file is refused (line 0).
fn counted_lines<'t>(text: &'t str, file: &Path) -> Result<Vec<&'t str>> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines: Vec<&str> = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .collect();
    // Blank trailing lines are ignored; `n_lines` is the number of lines that count.
    let n_lines = lines
        .iter()
        .rposition(|l| !l.trim().is_empty())
        .map_or(0, |i| i + 1);
    if n_lines == 0 {
        return Err(cycle_error(
            file,
            0,
            "the file is empty (found 0 samples): expected a header such as \
             `time_s,speed_mps,grade` and at least two samples"
                .to_string(),
        ));
    }
    lines.truncate(n_lines);
    Ok(lines)
}

/// One data row: time, s (and as written, for errors); speed, m/s; grade, rise/run.
struct Sample {
    time_s: f64,
    time_text: String,
    speed_mps: f64,
    grade: f64,
}

/// Parses data row `row` (1-based line `line`) against the header: the header's number of
/// fields, every used column a finite number, the speed non-negative and below
/// [`MAX_SPEED_MPS`] once in m/s, the grade within `[-1, 1]`. A negative zero is stored as +0.
fn parse_row(
    row: &str,
    line: usize,
    header: &Header,
    header_line: &str,
    file: &Path,
) -> Result<Sample> {
    let err = |message: String| cycle_error(file, line, message);
    let headers = &header.names;
    if row.trim().is_empty() {
        return Err(err(format!(
            "blank line inside the data (only trailing blank lines are ignored); \
             expected {} fields as in the header `{header_line}`",
            headers.len()
        )));
    }
    let fields = split_fields(row).map_err(err)?;
    if fields.len() != headers.len() {
        return Err(err(format!(
            "expected {} fields as in the header `{header_line}`, found {}: `{row}`",
            headers.len(),
            fields.len()
        )));
    }
    let number = |col: usize| -> Result<f64> {
        let text = fields[col].as_str();
        let value: f64 = text.parse().map_err(|_| {
            err(format!(
                "column `{}`: `{text}` is not a number",
                headers[col]
            ))
        })?;
        if !value.is_finite() {
            return Err(err(format!(
                "column `{}`: `{text}` is not finite",
                headers[col]
            )));
        }
        Ok(value)
    };
    // Columns in file order, so that the first bad field on a line is the one reported.
    let mut t = 0.0;
    let mut v = 0.0;
    let mut g = 0.0;
    for (col, role) in header.roles.iter().enumerate() {
        match role {
            Role::Time => t = number(col)?,
            Role::Speed(_) => {
                v = number(col)?;
                if v < 0.0 {
                    return Err(err(format!(
                        "column `{}`: speed `{}` is negative",
                        headers[col], fields[col]
                    )));
                }
            }
            Role::Grade => {
                g = number(col)?;
                if g.abs() > MAX_ABS_GRADE {
                    return Err(err(format!(
                        "column `{}`: grade `{}` is outside [-1, 1]; grade is \
                         rise/run (0.05 for 5 %), not percent",
                        headers[col], fields[col]
                    )));
                }
            }
            Role::Ignored => {}
        }
    }
    // `-0` parses to -0.0, which passes the sign check; store it as +0.0.
    let v_mps = if v == 0.0 {
        0.0
    } else {
        v * header.speed_factor
    };
    if v_mps > MAX_SPEED_MPS {
        return Err(err(format!(
            "speed `{}` is {v_mps:.1} m/s, above the {MAX_SPEED_MPS} m/s (360 km/h) a \
             road vehicle of the model can reach; check the speed column's unit",
            fields[header.speed_col]
        )));
    }
    Ok(Sample {
        time_s: t,
        time_text: fields[header.time_col].clone(),
        speed_mps: v_mps,
        grade: if g == 0.0 { 0.0 } else { g },
    })
}

/// Checks the step from `prev` to `sample` (at 1-based line `line`): time strictly increasing,
/// acceleration within ±[`MAX_ABS_ACCEL_MPS2`].
fn check_step(prev: &Sample, sample: &Sample, line: usize, file: &Path) -> Result<()> {
    let (t, v_mps) = (sample.time_s, sample.speed_mps);
    let (prev_t, prev_v) = (prev.time_s, prev.speed_mps);
    if t <= prev_t {
        return Err(cycle_error(
            file,
            line,
            format!(
                "time `{}` is not greater than the previous time `{}`; \
                 time must strictly increase",
                sample.time_text, prev.time_text
            ),
        ));
    }
    let accel = (v_mps - prev_v) / (t - prev_t);
    if accel.abs() > MAX_ABS_ACCEL_MPS2 {
        return Err(cycle_error(
            file,
            line,
            format!(
                "acceleration {accel:.4e} m/s² from the previous sample (speed {prev_v} \
                 to {v_mps} m/s in {:e} s) is beyond ±{MAX_ABS_ACCEL_MPS2} m/s², more \
                 than a road vehicle can do; check the time and speed columns",
                t - prev_t
            ),
        ));
    }
    Ok(())
}

/// Refuses fewer than two samples, at the last line that counts (`n_lines`).
fn check_sample_count(samples: usize, n_lines: usize, file: &Path) -> Result<()> {
    if samples < 2 {
        return Err(cycle_error(
            file,
            n_lines,
            format!(
                "found {} sample{}; a cycle needs at least two",
                samples,
                if samples == 1 { "" } else { "s" }
            ),
        ));
    }
    Ok(())
}

impl Cycle {
    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.time_s.len()
    }

    /// Duration `t_last - t_first`, s (0.0 for a cycle with fewer than two samples).
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(first), Some(last)) => last - first,
            _ => 0.0,
        }
    }

    /// Distance, m: `Σ v̄·dt` over the steps with `v̄ = (v_{k-1} + v_k) / 2` (trapezoidal).
    pub fn distance_m(&self) -> f64 {
        self.time_s
            .windows(2)
            .zip(self.speed_mps.windows(2))
            .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
            .sum()
    }

    /// Highest sample speed, m/s (0.0 for an empty cycle).
    pub fn max_speed_mps(&self) -> f64 {
        self.speed_mps.iter().copied().fold(0.0, f64::max)
    }

    /// Summary figures: samples, duration, distance, maximum and mean speed.
    pub fn stats(&self) -> CycleStats {
        let distance_m = self.distance_m();
        let duration_s = self.duration_s();
        let max = self.max_speed_mps();
        CycleStats {
            name: self.name.clone(),
            samples: self.samples(),
            duration_s,
            distance_km: distance_m / 1000.0,
            distance_mi: distance_m / M_PER_MI,
            max_speed_kmh: max / MPS_PER_KMH,
            max_speed_mph: max / MPS_PER_MPH,
            avg_speed_kmh: if duration_s > 0.0 {
                distance_m / duration_s / MPS_PER_KMH
            } else {
                0.0
            },
        }
    }

    /// The simulation steps: `samples() - 1` of them; step `k` runs from sample `k-1` to `k`
    /// with `dt = t_k - t_{k-1}`, `v̄ = (v_{k-1} + v_k) / 2`, `a = (v_k - v_{k-1}) / dt` and
    /// `grade = (g_{k-1} + g_k) / 2`.
    pub fn steps(&self) -> Vec<Step> {
        (1..self.samples())
            .map(|k| {
                let dt_s = self.time_s[k] - self.time_s[k - 1];
                let (v0, v1) = (self.speed_mps[k - 1], self.speed_mps[k]);
                Step {
                    dt_s,
                    v_mean_mps: 0.5 * (v0 + v1),
                    accel_mps2: (v1 - v0) / dt_s,
                    grade: 0.5 * (self.grade[k - 1] + self.grade[k]),
                    key_off: self
                        .key_off_s
                        .iter()
                        .any(|[a, b]| self.time_s[k - 1] >= *a && self.time_s[k] <= *b),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close_rel(actual: f64, expected: f64, rel: f64) -> bool {
        (actual - expected).abs() <= rel * expected.abs()
    }

    fn parse(text: &str) -> Cycle {
        from_csv_str(text, Path::new("test.csv")).expect("valid cycle")
    }

    #[test]
    fn built_ins_match_stats_json() {
        let stats: serde_json::Value =
            serde_json::from_str(include_str!("../data/cycles/stats.json")).unwrap();
        let entries = stats.as_array().unwrap();
        // stats.json covers every built-in except ftp75 (derived, tested below).
        assert_eq!(entries.len(), BUILT_IN.len() - 1);
        for entry in entries {
            let name = entry["cycle"].as_str().unwrap();
            assert!(BUILT_IN.contains(&name), "{name} is not built in");
            let cycle = built_in(name).unwrap();
            let s = cycle.stats();
            assert_eq!(s.name, name);
            assert_eq!(
                s.samples as u64,
                entry["samples"].as_u64().unwrap(),
                "{name}"
            );
            let num = |key: &str| entry[key].as_f64().unwrap();
            assert!(
                close_rel(s.duration_s, num("duration_s"), 1e-3),
                "{name}: duration {}",
                s.duration_s
            );
            assert!(
                close_rel(s.distance_km, num("distance_km"), 1e-3),
                "{name}: {} km",
                s.distance_km
            );
            assert!(
                close_rel(s.distance_mi, num("distance_mi"), 1e-3),
                "{name}: {} mi",
                s.distance_mi
            );
            assert!(
                (s.max_speed_kmh - num("vmax_kmh")).abs() <= 0.01,
                "{name}: vmax {} km/h",
                s.max_speed_kmh
            );
            assert!(
                close_rel(s.avg_speed_kmh, num("vavg_kmh"), 1e-3),
                "{name}: vavg {} km/h",
                s.avg_speed_kmh
            );
        }
    }

    #[test]
    fn every_built_in_loads_at_1_hz() {
        for &name in BUILT_IN {
            let cycle = built_in(name).unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(cycle.name, name);
            assert_eq!(cycle.time_s.len(), cycle.speed_mps.len());
            assert_eq!(cycle.time_s.len(), cycle.grade.len());
            assert_eq!(cycle.time_s[0], 0.0, "{name}");
            assert!(cycle.steps().iter().all(|s| s.dt_s == 1.0), "{name}");
            assert!(cycle.speed_mps.iter().all(|&v| v >= 0.0), "{name}");
            assert!(cycle.grade.iter().all(|&g| g == 0.0), "{name}");
            // Every standard cycle starts and ends at standstill.
            assert_eq!(cycle.speed_mps[0], 0.0, "{name}");
            assert_eq!(*cycle.speed_mps.last().unwrap(), 0.0, "{name}");
        }
    }

    #[test]
    fn names_are_case_insensitive_with_aliases() {
        for (alias, canonical) in [
            ("UDDS", "udds"),
            ("fuds", "udds"),
            ("FTP72", "udds"),
            ("fhds", "hwfet"),
            ("Hwy", "hwfet"),
            ("ftp", "ftp75"),
            ("FTP75", "ftp75"),
            ("WLTC_3B", "wltc_3b"),
            ("Japan_10_15", "japan_10_15"),
        ] {
            assert_eq!(built_in(alias).unwrap().name, canonical, "{alias}");
            assert_eq!(resolve(alias).unwrap().name, canonical, "{alias}");
        }
        assert!(built_in("ftp76").is_none());
        assert!(built_in("").is_none());
    }

    #[test]
    fn ftp75_is_udds_soak_and_hot_start() {
        let udds = built_in("udds").unwrap();
        let ftp = built_in("ftp75").unwrap();
        assert_eq!(ftp.duration_s(), 2474.0);
        assert_eq!(*ftp.time_s.last().unwrap(), 2474.0);
        assert_eq!(ftp.samples(), 1370 + 599 + 506);
        // The first 1370 samples are UDDS itself.
        assert_eq!(&ftp.time_s[..1370], &udds.time_s[..]);
        assert_eq!(&ftp.speed_mps[..1370], &udds.speed_mps[..]);
        // Standstill throughout the soak.
        for (t, v) in ftp.time_s.iter().zip(&ftp.speed_mps) {
            if (1369.0..=1969.0).contains(t) {
                assert_eq!(*v, 0.0, "moving at t = {t} s during the soak");
            }
        }
        // The hot start repeats UDDS t = 0..=505 s at t = 1969..=2474 s.
        let hot = ftp.time_s.iter().position(|&t| t == 1969.0).unwrap();
        for k in 0..=505 {
            assert_eq!(ftp.time_s[hot + k], udds.time_s[k] + 1969.0);
            assert_eq!(ftp.speed_mps[hot + k], udds.speed_mps[k]);
        }
        // Distance: UDDS + the first 505 s of UDDS, integrated here independently from the
        // CSV text.
        let mut t_prev = f64::NAN;
        let mut v_prev = f64::NAN;
        let mut first_505_m = 0.0;
        for row in include_str!("../data/cycles/udds.csv").lines().skip(1) {
            let mut fields = row.split(',');
            let t: f64 = fields.next().unwrap().parse().unwrap();
            let v: f64 = fields.next().unwrap().parse().unwrap();
            if t > 505.0 {
                break;
            }
            if t > 0.0 {
                first_505_m += (v + v_prev) / 2.0 * (t - t_prev);
            }
            t_prev = t;
            v_prev = v;
        }
        assert!(
            first_505_m > 5000.0 && first_505_m < 6000.0,
            "{first_505_m}"
        );
        let expected = udds.distance_m() + first_505_m;
        assert!(
            (ftp.distance_m() - expected).abs() < 1e-6,
            "{} vs {expected}",
            ftp.distance_m()
        );
        // Published FTP-75: 17.77 km (11.04 mi).
        assert!(close_rel(ftp.stats().distance_km, 17.77, 5e-3));
    }

    #[test]
    fn steps_of_a_three_sample_cycle() {
        let cycle = Cycle {
            name: "tiny".into(),
            time_s: vec![0.0, 1.0, 3.0],
            speed_mps: vec![0.0, 2.0, 4.0],
            grade: vec![0.0, 0.02, 0.04],
            key_off_s: Vec::new(),
        };
        let steps = cycle.steps();
        assert_eq!(steps.len(), 2);
        let expected = [(1.0, 1.0, 2.0, 0.01), (2.0, 3.0, 1.0, 0.03)];
        for (s, (dt, v, a, g)) in steps.iter().zip(expected) {
            assert_eq!(s.dt_s, dt);
            assert_eq!(s.v_mean_mps, v);
            assert_eq!(s.accel_mps2, a);
            assert!((s.grade - g).abs() < 1e-15, "{} vs {g}", s.grade);
        }
        // 1 m/s × 1 s + 3 m/s × 2 s.
        assert_eq!(cycle.distance_m(), 7.0);
        let sum: f64 = steps.iter().map(|s| s.v_mean_mps * s.dt_s).sum();
        assert_eq!(sum, cycle.distance_m());
        assert_eq!(cycle.duration_s(), 3.0);
        assert_eq!(cycle.max_speed_mps(), 4.0);
        let stats = cycle.stats();
        assert!((stats.max_speed_kmh - 14.4).abs() < 1e-12);
        assert!((stats.avg_speed_kmh - 7.0 / 3.0 * 3.6).abs() < 1e-12);
        assert!((stats.distance_mi - 7.0 / 1609.344).abs() < 1e-15);
    }

    #[test]
    fn speed_kmh_converts_to_mps() {
        let c = parse("time_s,speed_kmh\n0,0\n1,36\n3,72\n");
        assert_eq!(c.name, "test");
        assert_eq!(c.time_s, vec![0.0, 1.0, 3.0]);
        for (v, expected) in c.speed_mps.iter().zip([0.0, 10.0, 20.0]) {
            assert!((v - expected).abs() < 1e-12, "{v} vs {expected}");
        }
        assert_eq!(c.grade, vec![0.0; 3]);
        // 5 m/s × 1 s + 15 m/s × 2 s.
        assert!((c.distance_m() - 35.0).abs() < 1e-12);
        assert!((c.stats().max_speed_kmh - 72.0).abs() < 1e-12);
    }

    #[test]
    fn speed_mph_converts_to_mps() {
        let c = parse("speed_mph,time_s\n0,0\n10,1\n60,2\n");
        // 1 mph = 0.44704 m/s exactly.
        for (v, expected) in c.speed_mps.iter().zip([0.0, 4.4704, 26.8224]) {
            assert!((v - expected).abs() < 1e-12, "{v} vs {expected}");
        }
        assert!((c.stats().max_speed_mph - 60.0).abs() < 1e-12);
        // (0 + 10) / 2 mph × 1 s + (10 + 60) / 2 mph × 1 s = 40 mph·s = 40/3600 mi.
        assert!((c.stats().distance_mi - 40.0 / 3600.0).abs() < 1e-12);
    }

    #[test]
    fn fastsim_header_styles_parse() {
        let newer = parse(
            "time_seconds,speed_meters_per_second,grade,road_type\n\
             0,0,0,0\n1,1.5,0.01,1\n2,3,0.02,1\n",
        );
        let older =
            parse("cycSecs,cycMps,cycGrade,cycRoadType\n0,0,0,0\n1,1.5,0.01,1\n2,3,0.02,1\n");
        let without_road_type = parse("cycSecs,cycMps,cycGrade\n0,0,0\n1,1.5,0.01\n2,3,0.02\n");
        for c in [&newer, &older, &without_road_type] {
            assert_eq!(c.time_s, vec![0.0, 1.0, 2.0]);
            assert_eq!(c.speed_mps, vec![0.0, 1.5, 3.0]);
            assert_eq!(c.grade, vec![0.0, 0.01, 0.02]);
        }
    }

    #[test]
    fn tolerates_bom_crlf_whitespace_and_trailing_blank_lines() {
        let c =
            parse("\u{feff} grade , time_s ,speed_mps\r\n0.01, 0 ,0\r\n0.01,1, 2.5 \r\n\r\n\n  \n");
        assert_eq!(c.time_s, vec![0.0, 1.0]);
        assert_eq!(c.speed_mps, vec![0.0, 2.5]);
        assert_eq!(c.grade, vec![0.01, 0.01]);
        // No grade column: zero grade.
        let c = parse("time_s,speed_mps\n5,0\n6,1");
        assert_eq!(c.grade, vec![0.0, 0.0]);
        assert_eq!(c.duration_s(), 1.0);
    }

    #[test]
    fn error_line_numbers() {
        let line_of = |text: &str| match from_csv_str(text, Path::new("x.csv")) {
            Err(HevxError::Cycle { line, .. }) => line,
            other => panic!("expected a cycle error, got {other:?}"),
        };
        assert_eq!(line_of(""), 0);
        assert_eq!(line_of("\n\n"), 0);
        assert_eq!(line_of("time_s,speed_mps,foo\n0,0,0\n1,0,0\n"), 1);
        assert_eq!(line_of("time_s\n0\n1\n"), 1);
        assert_eq!(line_of("speed_mps\n0\n1\n"), 1);
        assert_eq!(line_of("time_s,cycSecs,speed_mps\n0,0,0\n1,1,0\n"), 1);
        assert_eq!(
            line_of("time_s,speed_mps,grade,cycGrade\n0,0,0,0\n1,0,0,0\n"),
            1
        );
        assert_eq!(line_of("time_s,speed_mps\n0,0\n\n1,0\n"), 3);
        assert_eq!(line_of("time_s,speed_mps\n0,0\n1,0,0\n"), 3);
        assert_eq!(line_of("time_s,speed_mps\n0,0\n1,\n"), 3);
        assert_eq!(line_of("time_s,speed_mps\n0,0\n1,-0.5\n"), 3);
        assert_eq!(line_of("time_s,speed_mps\n0,0\n1,inf\n"), 3);
        assert_eq!(line_of("time_s,speed_mps,grade\n0,0,0\n1,1,5\n"), 3);
        assert_eq!(line_of("time_s,speed_mps\n0,0\n0,0\n"), 3);
        assert_eq!(line_of("time_s,speed_mps\n"), 1);
        assert_eq!(line_of("time_s,speed_mps\n0,0\n\n"), 2);
        // Beyond 100 m/s, beyond ±30 m/s² (0 to 5 m/s in 0.1 s is 50 m/s²), a quote left open.
        assert_eq!(line_of("time_s,speed_mps\n0,0\n10,101\n"), 3);
        assert_eq!(line_of("time_s,speed_kmh\n0,0\n1,100\n1.1,118.1\n"), 4);
        assert_eq!(line_of("time_s,speed_mps\n0,0\n0.1,5\n"), 3);
        assert_eq!(line_of("time_s,speed_mps\n0,\"1\n"), 2);
        assert_eq!(line_of("time_s,speed_mps\n0,\"1\"x\n1,1\n"), 2);
        // 3 g is accepted: 0 to 2.9 m/s in 0.1 s.
        assert_eq!(parse("time_s,speed_mps\n0,0\n0.1,2.9\n").samples(), 2);
        // `-0` is accepted and stored as +0.
        let c = parse("time_s,speed_mps\n0,-0\n1,1\n");
        assert!(c.speed_mps[0].is_sign_positive());
    }
}
