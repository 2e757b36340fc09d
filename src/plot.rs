//! A small dependency-free SVG plot writer: line and scatter plots with axes, "nice" ticks,
//! labels, several series and a legend, and vertical stacking of plots into one file.
//!
//! ```
//! use hevx::plot::{line_plot, Series};
//! let s = Series { name: "y = x²".into(), points: (0..=10).map(|i| (i as f64, (i * i) as f64)).collect() };
//! let svg = line_plot(&[s], "a parabola", "x", "y");
//! assert!(svg.starts_with("<svg") && svg.contains("a parabola"));
//! ```

use std::fmt::Write;

/// One named series of (x, y) points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// Width and height of one plot, px.
pub const WIDTH: f64 = 900.0;
pub const HEIGHT: f64 = 320.0;
const LEFT: f64 = 78.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 34.0;
const BOTTOM: f64 = 48.0;
const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
];

/// Escapes text for SVG.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// About `n` round tick values covering [lo, hi] (steps of 1, 2 or 5 × 10^k).
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    // Values as integer multiples of the step, rounded to the step's decimals.
    let scale = 10f64.powi((-step.log10().floor()).max(0.0) as i32 + 1);
    let first = (lo / step).ceil();
    let mut t = Vec::new();
    let mut k = 0.0;
    while (first + k) * step <= hi + 1e-9 * step {
        let v = ((first + k) * step * scale).round() / scale;
        t.push(if v == 0.0 { 0.0 } else { v });
        k += 1.0;
    }
    t
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

/// Data range of all finite points, padded when degenerate.
fn range(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        if b - a <= 1e-12 * (a.abs() + b.abs()).max(1.0) {
            (a - 0.5, b + 0.5)
        } else {
            let m = 0.04 * (b - a);
            (a - m, b + m)
        }
    };
    // The x axis spans the data exactly (time axes start at their first sample).
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { pad(x0, x1) };
    ((x0, x1), pad(y0, y1))
}

/// Reduces a series to at most ~2 points per horizontal pixel (min and max of each column), so
/// that long traces stay small without losing their peaks.
fn decimate(points: &[(f64, f64)], x0: f64, x1: f64, width: f64) -> Vec<(f64, f64)> {
    if points.len() as f64 <= 4.0 * width {
        return points.to_vec();
    }
    let cols = width as usize;
    let mut out = Vec::with_capacity(2 * cols + 2);
    let mut col = usize::MAX;
    let (mut lo, mut hi) = ((0.0, f64::INFINITY), (0.0, f64::NEG_INFINITY));
    let flush = |out: &mut Vec<(f64, f64)>, lo: (f64, f64), hi: (f64, f64)| {
        if lo.1.is_finite() {
            if lo.0 <= hi.0 {
                out.push(lo);
                out.push(hi);
            } else {
                out.push(hi);
                out.push(lo);
            }
        }
    };
    for &(x, y) in points {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        let c = (((x - x0) / (x1 - x0)) * cols as f64).clamp(0.0, cols as f64 - 1.0) as usize;
        if c != col {
            flush(&mut out, lo, hi);
            col = c;
            lo = (x, f64::INFINITY);
            hi = (x, f64::NEG_INFINITY);
        }
        if y < lo.1 {
            lo = (x, y);
        }
        if y > hi.1 {
            hi = (x, y);
        }
    }
    flush(&mut out, lo, hi);
    out
}

#[derive(Clone, Copy, PartialEq)]
enum Style {
    Line,
    Scatter,
}

fn plot(series: &[Series], title: &str, x_label: &str, y_label: &str, style: Style) -> String {
    let ((x0, x1), (y0, y1)) = range(series);
    let pw = WIDTH - LEFT - RIGHT;
    let ph = HEIGHT - TOP - BOTTOM;
    let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| TOP + (1.0 - (y - y0) / (y1 - y0)) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(
        s,
        r#"<rect width="{WIDTH}" height="{HEIGHT}" fill="white"/><text x="{}" y="20" text-anchor="middle" font-size="14">{}</text>"#,
        LEFT + pw / 2.0,
        esc(title)
    );
    // Grid and ticks.
    let xt = nice_ticks(x0, x1, 8);
    let yt = nice_ticks(y0, y1, 6);
    let xstep = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
    let ystep = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
    for &t in &xt {
        let x = sx(t);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{:.1}" stroke="#e6e6e6"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            TOP + ph,
            TOP + ph + 16.0,
            fmt_tick(t, xstep)
        );
    }
    for &t in &yt {
        let y = sy(t);
        let _ = write!(
            s,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e6e6e6"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            LEFT + pw,
            LEFT - 6.0,
            y + 4.0,
            fmt_tick(t, ystep)
        );
    }
    let _ = write!(
        s,
        r#"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text x="16" y="{:.1}" text-anchor="middle" transform="rotate(-90 16 {:.1})">{}</text>"#,
        LEFT + pw / 2.0,
        HEIGHT - 10.0,
        esc(x_label),
        TOP + ph / 2.0,
        TOP + ph / 2.0,
        esc(y_label)
    );
    // Series.
    for (i, ser) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        match style {
            Style::Line => {
                let pts = decimate(&ser.points, x0, x1, pw);
                let mut d = String::new();
                let mut pen_up = true;
                for &(x, y) in &pts {
                    if !(x.is_finite() && y.is_finite()) {
                        pen_up = true;
                        continue;
                    }
                    let _ = write!(
                        d,
                        "{}{:.1},{:.1} ",
                        if pen_up { "M" } else { "L" },
                        sx(x),
                        sy(y)
                    );
                    pen_up = false;
                }
                let _ = write!(
                    s,
                    r#"<path d="{}" fill="none" stroke="{color}" stroke-width="1.2"/>"#,
                    d.trim_end()
                );
            }
            Style::Scatter => {
                for &(x, y) in &ser.points {
                    if x.is_finite() && y.is_finite() {
                        let _ = write!(
                            s,
                            r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{color}" fill-opacity="0.7"/>"#,
                            sx(x),
                            sy(y)
                        );
                    }
                }
            }
        }
    }
    // Legend.
    for (i, ser) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = TOP + 14.0 + 16.0 * i as f64;
        let x = LEFT + pw - 260.0;
        let _ = write!(
            s,
            r#"<rect x="{x:.1}" y="{:.1}" width="14" height="4" fill="{color}"/><text x="{:.1}" y="{y:.1}">{}</text>"#,
            y - 6.0,
            x + 20.0,
            esc(&ser.name)
        );
    }
    s.push_str("</svg>");
    s
}

/// A line plot of the series against a shared x axis.
pub fn line_plot(series: &[Series], title: &str, x_label: &str, y_label: &str) -> String {
    plot(series, title, x_label, y_label, Style::Line)
}

/// A scatter plot of the series.
pub fn scatter_plot(series: &[Series], title: &str, x_label: &str, y_label: &str) -> String {
    plot(series, title, x_label, y_label, Style::Scatter)
}

/// Stacks plots made by this module one above the other in one SVG document.
pub fn stack_vertical(plots: &[String]) -> String {
    let mut s = String::new();
    let h = HEIGHT * plots.len() as f64;
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{h}" viewBox="0 0 {WIDTH} {h}">"#
    );
    for (i, p) in plots.iter().enumerate() {
        let inner = p.replacen("<svg ", &format!(r#"<svg y="{}" "#, HEIGHT * i as f64), 1);
        s.push_str(&inner);
    }
    s.push_str("</svg>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(
            nice_ticks(0.0, 100.0, 5),
            vec![0.0, 20.0, 40.0, 60.0, 80.0, 100.0]
        );
        assert_eq!(nice_ticks(-0.3, 0.7, 5), vec![-0.2, 0.0, 0.2, 0.4, 0.6]);
        let t = nice_ticks(3.7, 1234.0, 8);
        assert!(t.first().unwrap() >= &3.7 && t.last().unwrap() <= &1234.0);
        assert_eq!(t[1] - t[0], 200.0);
    }

    #[test]
    fn plot_holds_series_legend_and_escaped_labels() {
        let a = Series {
            name: "a<b".into(),
            points: vec![(0.0, 0.0), (1.0, 2.0), (2.0, 1.0)],
        };
        let b = Series {
            name: "second".into(),
            points: vec![(0.0, 1.0), (2.0, f64::NAN), (3.0, 0.5)],
        };
        let svg = line_plot(&[a.clone(), b], "t & u", "x, s", "y, m");
        assert!(svg.contains("a&lt;b") && svg.contains("t &amp; u") && svg.contains("second"));
        assert_eq!(svg.matches("<path").count(), 2);
        // The first series' first point is at the left edge of the x range (x0 = 0 at LEFT).
        let pt = format!("M{:.1},", LEFT);
        assert!(svg.contains(&pt), "{svg}");
        let sc = scatter_plot(&[a], "s", "x", "y");
        assert_eq!(sc.matches("<circle").count(), 3);
        let st = stack_vertical(&[svg.clone(), sc]);
        assert!(st.contains(&format!(r#"<svg y="{HEIGHT}""#)));
        assert_eq!(st.matches("<svg").count(), 3);
    }

    #[test]
    fn decimation_keeps_extremes() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| {
                (
                    i as f64,
                    if i == 54_321 {
                        10.0
                    } else {
                        (i as f64 * 0.01).sin()
                    },
                )
            })
            .collect();
        let d = decimate(&pts, 0.0, 99_999.0, 800.0);
        assert!(d.len() <= 2 * 800 + 2, "{}", d.len());
        assert!(d.iter().any(|p| p.1 == 10.0));
    }
}
