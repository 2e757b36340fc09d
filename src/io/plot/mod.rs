//! Plots written as SVG or PNG through `plotters`: line, scatter and contour panels with axes,
//! ticks, labels and a legend, stacked vertically into one figure. The text is set in DejaVu Sans,
//! embedded in the binary (`assets/fonts/`, Bitstream Vera licence), so a PNG looks the same on
//! every machine; an SVG names the `sans-serif` family and is drawn with the same layout.
//!
//! ```
//! use hevx::io::plot::{line_panel, Figure, Series};
//! let s = Series { name: "y = x²".into(), points: (0..=10).map(|i| (i as f64, (i * i) as f64)).collect() };
//! let fig = Figure::new(600, vec![(line_panel(&[s], "a parabola", "x", "y"), 300)]);
//! let svg = fig.svg().unwrap();
//! assert!(svg.contains("<svg") && svg.contains("a parabola"));
//! ```

pub mod simulation;

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{usage, HevxError, Result};
use crate::io::trace::atomic_write;

/// The font family every text element uses (registered from the embedded DejaVu Sans).
pub const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            // The embedded file is a valid TrueType font; a failure here is a build defect.
            plotters::style::register_font(FONT, style, FONT_BYTES)
                .unwrap_or_else(|_| panic!("the embedded DejaVu Sans font does not parse"));
        }
    });
}

/// Series colours, in order (the "tab10" palette).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
];
/// Colour of background points (designs off the front, operating points).
pub const GREY: RGBColor = RGBColor(0xa8, 0xa8, 0xa8);

/// Output format of a plot, from its file name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Svg,
    Png,
}

impl Format {
    /// `.svg` or `.png` (case-insensitive); anything else is an error naming the file and `flag`.
    pub fn from_path(path: &Path, flag: &str) -> Result<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            _ => Err(usage(
                flag,
                format!(
                    "{}: unknown plot format (use a .svg or .png file name)",
                    path.display()
                ),
            )),
        }
    }
}

/// Checks, before any work is done, that `path`'s folder exists, so that a run does not fail
/// after writing its other outputs. The error names `flag` and the folder.
pub fn check_folder(path: &Path, flag: &str) -> Result<()> {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() && !p.is_dir() => Err(usage(
            flag,
            format!(
                "{}: the folder {} does not exist",
                path.display(),
                p.display()
            ),
        )),
        _ => Ok(()),
    }
}

/// One named series of (x, y) points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// One thing drawn in a panel, in data coordinates. A layer with a name gets a legend entry.
#[derive(Debug, Clone)]
pub enum Layer {
    /// A polyline; non-finite points break it.
    Line {
        name: Option<String>,
        points: Vec<(f64, f64)>,
        color: RGBColor,
        width: u32,
    },
    /// Filled dots.
    Dots {
        name: Option<String>,
        points: Vec<(f64, f64)>,
        color: RGBColor,
        radius: u32,
        opacity: f64,
    },
    /// Unjoined line segments (contour lines).
    Segments {
        name: Option<String>,
        segments: Vec<[(f64, f64); 2]>,
        color: RGBColor,
        width: u32,
    },
    /// A large outlined marker with a label beside it, placed on the side of the marker that
    /// keeps the label inside the plot.
    Marker {
        point: (f64, f64),
        label: String,
        color: RGBColor,
    },
    /// Text centred on a point (contour levels).
    Text {
        at: (f64, f64),
        text: String,
        color: RGBColor,
    },
}

impl Layer {
    fn points(&self) -> Vec<(f64, f64)> {
        match self {
            Layer::Line { points, .. } | Layer::Dots { points, .. } => points.clone(),
            Layer::Segments { segments, .. } => segments.iter().flatten().copied().collect(),
            Layer::Marker { point, .. } => vec![*point],
            Layer::Text { at, .. } => vec![*at],
        }
    }
}

/// One chart: title, axis labels, layers and optional fixed axis ranges (else the data's range,
/// padded by 4 % on each side).
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub layers: Vec<Layer>,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Panel {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            layers: Vec::new(),
            x_range: None,
            y_range: None,
        }
    }
}

/// A line panel of the series (palette colours in order), the x axis spanning the data exactly
/// (time axes start at their first sample). Long series are reduced to the extremes of each
/// pixel column ([`decimate`]).
pub fn line_panel(series: &[Series], title: &str, x_label: &str, y_label: &str) -> Panel {
    let mut p = Panel::new(title, x_label, y_label);
    let (x0, x1) = span(series.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
    if x1 > x0 {
        p.x_range = Some((x0, x1));
    }
    for (i, s) in series.iter().enumerate() {
        p.layers.push(Layer::Line {
            name: Some(s.name.clone()),
            points: decimate(&s.points, x0, x1, 900.0),
            color: PALETTE[i % PALETTE.len()],
            width: 2,
        });
    }
    p
}

/// Panels stacked top to bottom, each with its height in px, all `width` px wide.
#[derive(Debug, Clone)]
pub struct Figure {
    pub width: u32,
    pub panels: Vec<(Panel, u32)>,
}

impl Figure {
    pub fn new(width: u32, panels: Vec<(Panel, u32)>) -> Figure {
        Figure { width, panels }
    }

    /// Width and height of the whole figure, px.
    pub fn size(&self) -> (u32, u32) {
        (
            self.width,
            self.panels.iter().map(|p| p.1).sum::<u32>().max(1),
        )
    }

    /// The figure as an SVG document.
    pub fn svg(&self) -> Result<String> {
        register_font();
        let mut buf = String::new();
        {
            let root = SVGBackend::with_string(&mut buf, self.size()).into_drawing_area();
            self.draw(&root)?;
            root.present().map_err(plot_err)?;
        }
        Ok(buf)
    }

    /// Writes the figure to `path` as SVG or PNG (from the extension), through a temporary file
    /// and a rename so that a failed write leaves no partial file.
    pub fn write(&self, path: &Path) -> Result<()> {
        match Format::from_path(path, "plot")? {
            Format::Svg => {
                let svg = self.svg()?;
                atomic_write(path, |f| std::io::Write::write_all(f, svg.as_bytes()))
            }
            Format::Png => self.write_png(path),
        }
    }

    fn write_png(&self, path: &Path) -> Result<()> {
        register_font();
        // The encoder picks the format from the extension, so the temporary name ends in .png.
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp: PathBuf = path.with_file_name(format!(".{name}.tmp-{}.png", std::process::id()));
        let result = (|| {
            let root = BitMapBackend::new(&tmp, self.size()).into_drawing_area();
            self.draw(&root)?;
            root.present().map_err(plot_err)?;
            drop(root);
            std::fs::rename(&tmp, path).map_err(|e| HevxError::io(path, e))
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(plot_err)?;
        let mut rest = root.clone();
        for (panel, h) in &self.panels {
            let (top, bottom) = rest.split_vertically(*h);
            draw_panel(&top, panel)?;
            rest = bottom;
        }
        Ok(())
    }
}

fn plot_err(e: impl std::fmt::Display) -> HevxError {
    HevxError::Plot(e.to_string())
}

/// Smallest and largest finite value.
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

/// A data range padded by 4 % on each side (±0.5 when it is a single value; 0..1 when empty).
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * (lo.abs() + hi.abs()).max(1.0) {
        return (lo - 0.5, hi + 0.5);
    }
    let m = 0.04 * (hi - lo);
    (lo - m, hi + m)
}

/// Tick label with as many decimals as a step of about a tenth of the range needs.
fn tick_label(v: f64, range: f64) -> String {
    let decimals = if range > 0.0 {
        (-(range / 12.0).log10()).ceil().clamp(0.0, 6.0) as usize
    } else {
        0
    };
    let s = format!("{v:.decimals$}");
    // "-0" and "-0.0" read as zero.
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// The corner of the plot with the fewest data points near it, for the legend.
fn legend_corner(points: &[(f64, f64)], x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let fx = |v: f64| (v - x.0) / (x.1 - x.0);
    let fy = |v: f64| (v - y.0) / (y.1 - y.0);
    let count = |right: bool, top: bool| {
        points
            .iter()
            .filter(|p| {
                let (u, w) = (fx(p.0), fy(p.1));
                let inx = if right { u >= 0.55 } else { u <= 0.45 };
                let iny = if top { w >= 0.6 } else { w <= 0.4 };
                inx && iny
            })
            .count()
    };
    [
        (SeriesLabelPosition::UpperRight, count(true, true)),
        (SeriesLabelPosition::UpperLeft, count(false, true)),
        (SeriesLabelPosition::LowerRight, count(true, false)),
        (SeriesLabelPosition::LowerLeft, count(false, false)),
    ]
    .into_iter()
    .min_by_key(|c| c.1)
    .map(|c| c.0)
    .unwrap_or(SeriesLabelPosition::UpperRight)
}

/// The cartesian chart a panel is drawn on, f64 data coordinates on both axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws one panel: its axes and grid, its layers in order, and a legend where a layer is named.
fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let all: Vec<(f64, f64)> = p.layers.iter().flat_map(|l| l.points()).collect();
    let (x, y) = panel_ranges(p, &all);
    let mut chart = draw_axes(area, p, x, y)?;
    let mut named = false;
    for layer in &p.layers {
        named |= draw_layer(&mut chart, layer, x, y)?;
    }
    if named {
        draw_legend(&mut chart, &all, x, y)?;
    }
    Ok(())
}

/// The panel's x and y ranges: the fixed ones, else the padded span of all the layers' points.
fn panel_ranges(p: &Panel, all: &[(f64, f64)]) -> ((f64, f64), (f64, f64)) {
    let x = p
        .x_range
        .unwrap_or_else(|| padded_span(all.iter().map(|q| q.0)));
    let y = p
        .y_range
        .unwrap_or_else(|| padded_span(all.iter().map(|q| q.1)));
    (x, y)
}

/// The chart on `area` over the ranges `x` × `y`, with the panel's title, axis labels, ticks
/// and grid drawn.
fn draw_axes<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<Chart<'a, DB>> {
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 21))
        .margin(10)
        .margin_right(34)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    let (xr, yr) = (x1 - x0, y1 - y0);
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(9)
        .y_labels(7)
        .x_label_formatter(&|v| tick_label(*v, xr))
        .y_label_formatter(&|v| tick_label(*v, yr))
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 17))
        .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd))
        .light_line_style(RGBColor(0xf2, 0xf2, 0xf2))
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// Draws one layer on the chart (ranges `x` × `y`); returns whether it gave the legend an entry.
fn draw_layer<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    layer: &Layer,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<bool> {
    match layer {
        Layer::Line {
            name,
            points,
            color,
            width,
        } => {
            let style = color.stroke_width(*width);
            // Non-finite points split the line into runs.
            let runs = points
                .split(|q| !(q.0.is_finite() && q.1.is_finite()))
                .filter(|r| !r.is_empty())
                .map(|r| PathElement::new(r.to_vec(), style));
            let ann = chart.draw_series(runs).map_err(plot_err)?;
            if let Some(n) = name {
                ann.label(n.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
            Ok(name.is_some())
        }
        Layer::Dots {
            name,
            points,
            color,
            radius,
            opacity,
        } => {
            let style = color.mix(*opacity).filled();
            let r = *radius as i32;
            let ann = chart
                .draw_series(
                    points
                        .iter()
                        .filter(|q| q.0.is_finite() && q.1.is_finite())
                        .map(|&q| Circle::new(q, r, style)),
                )
                .map_err(plot_err)?;
            if let Some(n) = name {
                ann.label(n.as_str())
                    .legend(move |(x, y)| Circle::new((x + 10, y), r.max(3), style));
            }
            Ok(name.is_some())
        }
        Layer::Segments {
            name,
            segments,
            color,
            width,
        } => {
            let style = color.stroke_width(*width);
            let ann = chart
                .draw_series(
                    segments
                        .iter()
                        .map(|s| PathElement::new(vec![s[0], s[1]], style)),
                )
                .map_err(plot_err)?;
            if let Some(n) = name {
                ann.label(n.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
            Ok(name.is_some())
        }
        Layer::Marker {
            point,
            label,
            color,
        } => draw_marker(chart, *point, label, color, x, y).map(|()| false),
        Layer::Text { at, text, color } => {
            let style = (FONT, 15)
                .into_font()
                .color(color)
                .pos(Pos::new(HPos::Center, VPos::Center));
            chart
                .plotting_area()
                .draw(&Text::new(text.clone(), *at, style))
                .map_err(plot_err)?;
            Ok(false)
        }
    }
}

/// Draws a [`Layer::Marker`] at `point` (skipped where it is not finite), its label on the side
/// that keeps it inside the plot area `x` × `y`.
fn draw_marker<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    point: (f64, f64),
    label: &str,
    color: &RGBColor,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<()> {
    if !(point.0.is_finite() && point.1.is_finite()) {
        return Ok(());
    }
    let (px, py) = chart.backend_coord(&point);
    let ((ax0, ay0), (ax1, ay1)) = (
        chart.backend_coord(&(x0, y1)),
        chart.backend_coord(&(x1, y0)),
    );
    // Right of the marker unless it is in the right half; above unless near the top.
    let right = px < (ax0 + ax1) / 2;
    let above = py > ay0 + (ay1 - ay0) / 5;
    let (dx, h) = if right {
        (10, HPos::Left)
    } else {
        (-10, HPos::Right)
    };
    let (dy, v) = if above {
        (-8, VPos::Bottom)
    } else {
        (8, VPos::Top)
    };
    let text_style = (FONT, 17)
        .into_font()
        .style(FontStyle::Bold)
        .color(&BLACK)
        .pos(Pos::new(h, v));
    let marker = EmptyElement::at(point)
        + Circle::new((0, 0), 6, color.filled())
        + Circle::new((0, 0), 6, BLACK.stroke_width(2))
        + Text::new(label.to_string(), (dx, dy), text_style);
    chart.plotting_area().draw(&marker).map_err(plot_err)?;
    Ok(())
}

/// Draws the legend of the named layers in the corner with the fewest of the points `all`.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    all: &[(f64, f64)],
    x: (f64, f64),
    y: (f64, f64),
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(legend_corner(all, x, y))
        .margin(12)
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(0x99, 0x99, 0x99))
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

fn padded_span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = span(values);
    padded(lo, hi)
}

/// Reduces a series to at most ~2 points per horizontal pixel (min and max of each column), so
/// that long traces stay small without losing their peaks.
pub fn decimate(points: &[(f64, f64)], x0: f64, x1: f64, width: f64) -> Vec<(f64, f64)> {
    if points.len() as f64 <= 4.0 * width || x1 <= x0 {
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

/// Contour segments of the level `level` of a field sampled on the grid `xs` × `ys`
/// (`z[j][i]` at `(xs[i], ys[j])`), by marching squares with linear interpolation along the
/// cell edges. Cells with a non-finite corner are skipped (the field's undefined region).
pub fn contour_segments(
    xs: &[f64],
    ys: &[f64],
    z: &[Vec<f64>],
    level: f64,
) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    for j in 0..ys.len().saturating_sub(1) {
        for i in 0..xs.len().saturating_sub(1) {
            // Corners counter-clockwise from the lower left.
            let c = [
                (xs[i], ys[j], z[j][i]),
                (xs[i + 1], ys[j], z[j][i + 1]),
                (xs[i + 1], ys[j + 1], z[j + 1][i + 1]),
                (xs[i], ys[j + 1], z[j + 1][i]),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            // Crossing points on the four edges, in edge order.
            let mut cross = Vec::with_capacity(4);
            for e in 0..4 {
                let (a, b) = (c[e], c[(e + 1) % 4]);
                if (a.2 < level) != (b.2 < level) {
                    let t = (level - a.2) / (b.2 - a.2);
                    cross.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
                }
            }
            match cross.len() {
                2 => out.push([cross[0], cross[1]]),
                4 => {
                    // A saddle: pair the crossings by the cell-centre value.
                    let centre = (c[0].2 + c[1].2 + c[2].2 + c[3].2) / 4.0;
                    if (centre < level) == (c[0].2 < level) {
                        out.push([cross[0], cross[3]]);
                        out.push([cross[1], cross[2]]);
                    } else {
                        out.push([cross[0], cross[1]]);
                        out.push([cross[2], cross[3]]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_carry_the_decimals_the_step_needs() {
        assert_eq!(tick_label(40.0, 100.0), "40");
        assert_eq!(tick_label(2.5, 5.0), "2.5");
        assert_eq!(tick_label(0.25, 0.6), "0.25");
        assert_eq!(tick_label(-0.0001, 0.6), "0.00");
    }

    #[test]
    fn contours_of_a_plane_lie_on_its_level_line() {
        // z = x + 2y: the level c is the line x + 2y = c, which linear interpolation along the
        // cell edges reproduces exactly.
        let xs: Vec<f64> = (0..=20).map(|i| i as f64 * 0.5).collect();
        let ys: Vec<f64> = (0..=10).map(|j| j as f64 * 0.7).collect();
        let z: Vec<Vec<f64>> = ys
            .iter()
            .map(|y| xs.iter().map(|x| x + 2.0 * y).collect())
            .collect();
        let seg = contour_segments(&xs, &ys, &z, 7.3);
        assert!(!seg.is_empty());
        for s in &seg {
            for p in s {
                assert!((p.0 + 2.0 * p.1 - 7.3).abs() < 1e-12, "{p:?}");
            }
        }
        // The line from (7.3, 0) to (0, 3.65) crosses the grid once per cell it passes.
        let length: f64 = seg
            .iter()
            .map(|s| ((s[1].0 - s[0].0).powi(2) + (s[1].1 - s[0].1).powi(2)).sqrt())
            .sum();
        assert!((length - (7.3f64.powi(2) + 3.65f64.powi(2)).sqrt()).abs() < 1e-9);
        // A NaN corner removes its cells.
        let mut holed = z.clone();
        holed[0][0] = f64::NAN;
        assert!(contour_segments(&xs, &ys, &holed, 0.2).is_empty());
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

    #[test]
    fn svg_holds_title_labels_and_legend() {
        let a = Series {
            name: "a<b".into(),
            points: vec![(0.0, 0.0), (1.0, 2.0), (2.0, 1.0)],
        };
        let fig = Figure::new(
            700,
            vec![
                (
                    line_panel(std::slice::from_ref(&a), "t & u", "x, s", "y, m"),
                    300,
                ),
                (line_panel(&[a], "second", "x, s", "y, m"), 250),
            ],
        );
        assert_eq!(fig.size(), (700, 550));
        let svg = fig.svg().unwrap();
        assert!(svg.contains("a&lt;b") && svg.contains("t &amp; u") && svg.contains("second"));
        assert!(svg.contains(r#"width="700""#) && svg.contains(r#"height="550""#));
    }
}
