//! Plot files are well formed: every SVG is balanced XML whose root carries the figure's size,
//! every PNG has a valid chunk structure (signature, IHDR of the figure's size, CRC-32 of every
//! chunk checked against an independent implementation, IDAT, IEND), and the Pareto PNG stays
//! small. Covers `hevx pareto --plot`, `hevx simulate --plot` and `hevx drive --plot`.

use std::path::Path;
use std::process::{Command, Output};

use hevx::eval::cpu::SplitMix64;
use polars::prelude::*;

fn hevx(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hevx"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run hevx")
}

fn ok(args: &[&str]) {
    let o = hevx(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Walks the PNG's chunks, checking each CRC; returns (width, height, chunk types).
fn png_info(path: &Path) -> (u32, u32, Vec<String>) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: PNG signature",
        path.display()
    );
    let mut at = 8;
    let mut types = Vec::new();
    let (mut w, mut h) = (0, 0);
    while at < b.len() {
        let len = u32::from_be_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        let kind = &b[at + 4..at + 8];
        let data = &b[at + 8..at + 8 + len];
        let crc = u32::from_be_bytes(b[at + 8 + len..at + 12 + len].try_into().unwrap());
        assert_eq!(
            crc,
            crc32(&b[at + 4..at + 8 + len]),
            "CRC of chunk {kind:?}"
        );
        if kind == b"IHDR" {
            w = u32::from_be_bytes(data[0..4].try_into().unwrap());
            h = u32::from_be_bytes(data[4..8].try_into().unwrap());
            assert_eq!(data[8], 8, "8 bits per channel");
        }
        types.push(String::from_utf8_lossy(kind).into_owned());
        at += 12 + len;
    }
    assert_eq!(at, b.len(), "chunks end at the end of the file");
    assert_eq!(types.first().map(String::as_str), Some("IHDR"));
    assert_eq!(types.last().map(String::as_str), Some("IEND"));
    assert!(types.iter().any(|t| t == "IDAT"));
    (w, h, types)
}

/// Checks that the SVG is well-formed XML (every element closed in order, attributes quoted)
/// with an `<svg>` root; returns the root's width and height and the element names.
fn svg_info(path: &Path) -> (u32, u32, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let s = text.trim();
    let mut stack: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut root_attrs = String::new();
    let mut rest = s;
    while let Some(i) = rest.find('<') {
        assert!(
            !rest[..i].contains('>'),
            "stray `>` in text: {}",
            &rest[..i]
        );
        rest = &rest[i..];
        if rest.starts_with("<?") {
            rest = &rest[rest.find("?>").expect("unterminated declaration") + 2..];
            continue;
        }
        if rest.starts_with("<!--") {
            rest = &rest[rest.find("-->").expect("unterminated comment") + 3..];
            continue;
        }
        // The tag ends at the first `>` outside quotes.
        let mut quote = None;
        let mut end = None;
        for (k, c) in rest.char_indices().skip(1) {
            match (quote, c) {
                (Some(q), c) if c == q => quote = None,
                (Some(_), _) => {}
                (None, '"' | '\'') => quote = Some(c),
                (None, '<') => panic!("`<` inside a tag: {}", &rest[..k]),
                (None, '>') => {
                    end = Some(k);
                    break;
                }
                _ => {}
            }
        }
        let end = end.expect("unterminated tag");
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched close"
            );
            continue;
        }
        assert!(
            names.is_empty() || !stack.is_empty(),
            "a second element after the root: <{tag}>"
        );
        let self_closing = tag.ends_with('/');
        let name: String = tag
            .trim_end_matches('/')
            .split_whitespace()
            .next()
            .unwrap()
            .to_string();
        if names.is_empty() {
            assert_eq!(name, "svg", "root element");
            root_attrs = tag.to_string();
        }
        names.push(name.clone());
        if !self_closing {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed elements {stack:?}");
    assert!(rest.trim().is_empty(), "text after the root: {rest}");
    let attr = |k: &str| -> u32 {
        let key = format!(" {k}=\"");
        let i = root_attrs
            .find(&key)
            .unwrap_or_else(|| panic!("root has no {k}"))
            + key.len();
        root_attrs[i..].split('"').next().unwrap().parse().unwrap()
    };
    (attr("width"), attr("height"), names)
}

/// A results table shaped like a sweep's: 300 designs over displacement, with a baseline.
fn sweep_like(path: &Path) {
    let n = 300;
    let mut rng = SplitMix64(5);
    let disp: Vec<f64> = (0..n)
        .map(|_| 1.0 + (rng.next_f64() * 22.0).floor() / 10.0)
        .collect();
    let mpg: Vec<f64> = disp
        .iter()
        .map(|d| 60.0 - 9.0 * d + 6.0 * rng.next_f64())
        .collect();
    let accel: Vec<f64> = disp
        .iter()
        .map(|d| 14.0 - 2.5 * d + 2.0 * rng.next_f64())
        .collect();
    let design: Vec<String> = (0..n)
        .map(|i| {
            if i == 7 {
                "baseline".into()
            } else {
                format!("design-{i}")
            }
        })
        .collect();
    let mut df = DataFrame::new(
        n,
        vec![
            Column::new("design_id".into(), (0..n as u32).collect::<Vec<_>>()),
            Column::new("design".into(), design),
            Column::new("engine_displacement_l".into(), disp),
            Column::new("mpg_combined".into(), mpg),
            Column::new("accel_0_60_s".into(), accel),
        ],
    )
    .unwrap();
    let f = std::fs::File::create(path).unwrap();
    ParquetWriter::new(f).finish(&mut df).unwrap();
}

#[test]
fn pareto_plots_are_well_formed_and_alike() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sweep.parquet");
    sweep_like(&input);
    let (svg, png) = (dir.path().join("front.svg"), dir.path().join("front.png"));
    for p in [&svg, &png] {
        ok(&[
            "pareto",
            input.to_str().unwrap(),
            "--plot",
            p.to_str().unwrap(),
        ]);
    }
    let (w, h, names) = svg_info(&svg);
    assert_eq!((w, h), (900, 600));
    // Every design a dot, the front joined by a line, text for title, ticks and legend.
    assert!(names.iter().filter(|n| *n == "circle").count() >= 300);
    assert!(names.iter().any(|n| n == "polyline"));
    assert!(names.iter().filter(|n| *n == "text").count() > 10);
    let text = std::fs::read_to_string(&svg).unwrap();
    for needle in [
        "Pareto front: accel_0_60_s vs mpg_combined",
        "mpg_combined (max, higher is better)",
        "baseline (rank ",
        "Pareto front (",
    ] {
        assert!(text.contains(needle), "SVG lacks {needle}");
    }
    // The PNG is the same figure: same size, compressed.
    let (pw, ph, _) = png_info(&png);
    assert_eq!((pw, ph), (w, h));
    let bytes = std::fs::metadata(&png).unwrap().len();
    assert!(bytes < 150_000, "{bytes} bytes");
    // An uncompressed 900×600 RGB image would be 1.6 MB.
    assert!(bytes < 900 * 600 * 3 / 10, "{bytes} bytes");
}

#[test]
fn simulate_plot_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("sim.svg"), dir.path().join("sim.png"));
    for p in [&svg, &png] {
        ok(&[
            "simulate",
            "--design",
            "designs/baseline.toml",
            "--cycle",
            "udds",
            "--controller",
            "rules",
            "--plot",
            p.to_str().unwrap(),
        ]);
    }
    let (w, h, names) = svg_info(&svg);
    assert_eq!((w, h), (900, 3 * 280 + 520));
    let text = std::fs::read_to_string(&svg).unwrap();
    for needle in [
        "speed, mph",
        "SOC, –",
        "power, kW",
        "engine operating points over its efficiency map",
        "full load",
        "brake efficiency, %",
    ] {
        assert!(text.contains(needle), "SVG lacks {needle}");
    }
    // Operating points are dots on the map.
    assert!(names.iter().filter(|n| *n == "circle").count() > 100);
    assert_eq!(png_info(&png).0, w);
    assert_eq!(png_info(&png).1, h);
}

#[test]
fn simulate_plot_bad_paths_fail_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    for (p, needle) in [
        (dir.path().join("p.pdf"), ".svg or .png"),
        (dir.path().join("nodir").join("p.svg"), "does not exist"),
    ] {
        let o = hevx(&[
            "simulate",
            "--design",
            "designs/baseline.toml",
            "--cycle",
            "udds",
            "--plot",
            p.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(needle) && e.contains("--plot"), "{e}");
    }
}

#[test]
fn drive_plot_png() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("drive.png");
    ok(&[
        "drive",
        "--design",
        "designs/baseline.toml",
        "--manoeuvre",
        "tip-in",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(png_info(&png).0, 900);
    assert_eq!(png_info(&png).1, 320 + 300 + 300);
}
