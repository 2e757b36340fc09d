//! Drive-cycle input through the public API: every kind of bad CSV is rejected with a message
//! that names the file, the line and the offending value; a good user CSV gives the right
//! distance.

use std::path::PathBuf;

use hevx::cycle::{self, Cycle};
use hevx::error::HevxError;

/// Writes `text` to `name` in a fresh temporary directory; returns the directory (keep it alive)
/// and the file's path.
fn write_csv(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join(name);
    std::fs::write(&path, text).expect("write csv");
    (dir, path)
}

/// Reads `text` as the cycle file `name` through [`cycle::resolve`] (the command-line path) and
/// [`cycle::from_csv_file`], expects both to fail the same way, checks that the error is
/// `HevxError::Cycle` at `line` and that its message contains the file name, `line N` and each
/// of `needles`; returns the message.
fn expect_error(name: &str, text: &str, line: usize, needles: &[&str]) -> String {
    let (_dir, path) = write_csv(name, text);
    let err = cycle::from_csv_file(&path).expect_err("the cycle should be rejected");
    match &err {
        HevxError::Cycle { file, line: l, .. } => {
            assert_eq!(file, &path);
            assert_eq!(*l, line, "wrong line in: {err}");
        }
        other => panic!("expected HevxError::Cycle, got {other:?}"),
    }
    let msg = err.to_string();
    let via_resolve = cycle::resolve(path.to_str().unwrap()).expect_err("resolve too");
    assert_eq!(via_resolve.to_string(), msg);
    assert!(msg.contains(name), "no file name `{name}` in: {msg}");
    assert!(
        msg.contains(&format!("line {line}")),
        "no `line {line}` in: {msg}"
    );
    for needle in needles {
        assert!(msg.contains(needle), "no `{needle}` in: {msg}");
    }
    msg
}

#[test]
fn unknown_header_is_rejected_listing_accepted_headers() {
    let msg = expect_error(
        "unknown_header.csv",
        "time_s,speed_mps,slope\n0,0,0\n1,1,0\n",
        1,
        &["`slope`", "time_s,speed_mps,slope"],
    );
    for accepted in [
        "time_s",
        "time_seconds",
        "cycSecs",
        "speed_mps",
        "speed_kmh",
        "speed_mph",
        "speed_meters_per_second",
        "cycMps",
        "grade",
        "cycGrade",
        "road_type",
    ] {
        assert!(
            msg.contains(&format!("`{accepted}`")),
            "{accepted} not listed: {msg}"
        );
    }
}

#[test]
fn missing_speed_column_is_rejected() {
    expect_error(
        "no_speed.csv",
        "time_s,grade\n0,0\n1,0\n",
        1,
        &["no speed column", "time_s,grade", "speed_mps"],
    );
}

#[test]
fn missing_time_column_is_rejected() {
    expect_error(
        "no_time.csv",
        "speed_mps,grade\n0,0\n1,0\n",
        1,
        &["no time column", "speed_mps,grade", "time_s"],
    );
}

#[test]
fn two_speed_columns_are_rejected() {
    expect_error(
        "two_speeds.csv",
        "time_s,speed_mps,speed_kmh\n0,0,0\n1,1,3.6\n",
        1,
        &["two speed columns", "`speed_mps`", "`speed_kmh`"],
    );
}

#[test]
fn non_increasing_time_is_rejected_quoting_both_times() {
    expect_error(
        "time_back.csv",
        "time_s,speed_mps,grade\n0,0,0\n1,1,0\n2.5,2,0\n2.25,2,0\n",
        5,
        &["`2.25`", "`2.5`"],
    );
    // Equal times are not increasing either.
    expect_error(
        "time_equal.csv",
        "time_s,speed_mps\n0,0\n7,1\n7,2\n",
        4,
        &["time `7` is not greater than the previous time `7`"],
    );
}

#[test]
fn nan_speed_is_rejected() {
    expect_error(
        "nan_speed.csv",
        "time_s,speed_mps,grade\n0,0,0\n1,NaN,0\n2,0,0\n",
        3,
        &["`NaN`", "speed_mps", "not finite"],
    );
}

#[test]
fn negative_speed_is_rejected() {
    expect_error(
        "negative_speed.csv",
        "time_s,speed_kmh\n0,0\n1,12\n2,-3.5\n3,0\n",
        4,
        &["`-3.5`", "negative", "speed_kmh"],
    );
}

#[test]
fn inf_grade_is_rejected() {
    expect_error(
        "inf_grade.csv",
        "time_s,speed_mps,grade\n0,0,0\n1,1,inf\n",
        3,
        &["`inf`", "grade", "not finite"],
    );
}

#[test]
fn percent_grade_is_rejected() {
    expect_error(
        "percent_grade.csv",
        "time_s,speed_mps,grade\n0,0,0\n1,1,4\n",
        3,
        &["`4`", "rise/run"],
    );
}

#[test]
fn non_numeric_field_is_rejected() {
    expect_error(
        "non_numeric.csv",
        "time_s,speed_mps,grade\n0,0,0\n1,fast,0\n",
        3,
        &["`fast`", "not a number", "speed_mps"],
    );
    // An empty field is not a number either.
    expect_error(
        "empty_field.csv",
        "time_s,speed_mps\n0,0\n,1\n",
        3,
        &["``", "time_s"],
    );
}

#[test]
fn wrong_field_count_is_rejected() {
    expect_error(
        "short_row.csv",
        "time_s,speed_mps,grade\n0,0,0\n1,1\n",
        3,
        &["expected 3 fields", "found 2", "`1,1`"],
    );
    // A blank line inside the data is a wrong row, not the end of the file.
    expect_error(
        "blank_inside.csv",
        "time_s,speed_mps\n0,0\n\n2,0\n",
        3,
        &["blank line"],
    );
}

#[test]
fn fewer_than_two_samples_is_rejected() {
    expect_error(
        "one_sample.csv",
        "time_s,speed_mps\n0,0\n\n",
        2,
        &["found 1 sample", "at least two"],
    );
    expect_error(
        "header_only.csv",
        "time_s,speed_mps\n",
        1,
        &["found 0 samples"],
    );
    expect_error("empty.csv", "", 0, &["found 0 samples"]);
}

#[test]
fn unknown_built_in_name_is_rejected_listing_built_ins() {
    let err = cycle::resolve("udds2").expect_err("not a cycle");
    assert!(matches!(err, HevxError::UnknownCycle { .. }), "{err:?}");
    let msg = err.to_string();
    // An unknown name has no file or line: the message names the offending value and lists the
    // known names instead.
    assert!(msg.contains("`udds2`"), "{msg}");
    for name in cycle::BUILT_IN {
        assert!(msg.contains(name), "{name} not listed: {msg}");
    }
    // A path that is not a .csv file is not read.
    let err = cycle::resolve("cycles/udds.txt").expect_err("not a .csv");
    assert!(err.to_string().contains("cycles/udds.txt"), "{err}");
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("does_not_exist.csv");
    let err = cycle::resolve(path.to_str().unwrap()).expect_err("missing file");
    match &err {
        HevxError::Io { path: p, source } => {
            assert_eq!(p, &path);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected HevxError::Io, got {other:?}"),
    }
    // There is no line to name: the message names the file and the reason.
    let msg = err.to_string();
    assert!(msg.contains("does_not_exist.csv"), "{msg}");
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    let direct = cycle::from_csv_file(&path).expect_err("missing file");
    assert_eq!(direct.to_string(), msg);
}

#[test]
fn user_csv_with_uneven_steps_and_grade() {
    // Samples (t s, v km/h, grade): steps of 2, 1, 4 and 3 s.
    let (_dir, path) = write_csv(
        "My_Route.CSV",
        "\u{feff}time_s,speed_kmh,grade,road_type\r\n\
         0,0,0,1\r\n\
         2,14.4,0.02,1\r\n\
         3,21.6,0.04,2\r\n\
         7,21.6,-0.01,2\r\n\
         10,0,-0.03,1\r\n\
         \r\n",
    );
    let c: Cycle = cycle::resolve(path.to_str().unwrap()).expect("valid cycle");
    assert_eq!(c.name, "My_Route");
    assert_eq!(c.samples(), 5);
    assert_eq!(c.duration_s(), 10.0);
    // v = 0, 4, 6, 6, 0 m/s: (0+4)/2·2 + (4+6)/2·1 + 6·4 + (6+0)/2·3 = 4 + 5 + 24 + 9 = 42 m.
    assert!((c.distance_m() - 42.0).abs() < 1e-9, "{}", c.distance_m());
    assert!((c.max_speed_mps() - 6.0).abs() < 1e-12);
    let s = c.stats();
    assert!((s.distance_km - 0.042).abs() < 1e-12);
    assert!((s.avg_speed_kmh - 4.2 * 3.6).abs() < 1e-9);

    let steps = c.steps();
    let expected = [
        // dt, v̄, a, grade
        (2.0, 2.0, 2.0, 0.01),
        (1.0, 5.0, 2.0, 0.03),
        (4.0, 6.0, 0.0, 0.015),
        (3.0, 3.0, -2.0, -0.02),
    ];
    assert_eq!(steps.len(), expected.len());
    for (k, (step, (dt, v, a, g))) in steps.iter().zip(expected).enumerate() {
        assert_eq!(step.dt_s, dt, "step {k}");
        assert!((step.v_mean_mps - v).abs() < 1e-9, "step {k}: {step:?}");
        assert!((step.accel_mps2 - a).abs() < 1e-9, "step {k}: {step:?}");
        assert!((step.grade - g).abs() < 1e-12, "step {k}: {step:?}");
    }
    let from_steps: f64 = steps.iter().map(|s| s.v_mean_mps * s.dt_s).sum();
    assert!((from_steps - c.distance_m()).abs() < 1e-9);
}

#[test]
fn built_ins_resolve_by_name() {
    for name in cycle::BUILT_IN {
        let c = cycle::resolve(name).expect("built in");
        assert_eq!(&c.name, name);
        assert!(c.samples() >= 2 && c.distance_m() > 0.0);
    }
    let ftp = cycle::resolve("FTP").unwrap();
    assert_eq!(ftp.name, "ftp75");
    assert_eq!(ftp.duration_s(), 2474.0);
    // A built-in name wins over a file of that name; a file needs the .csv suffix.
    assert_eq!(
        cycle::resolve("hwy").unwrap(),
        cycle::built_in("hwfet").unwrap()
    );
}
