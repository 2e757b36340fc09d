//! The plot of a Pareto front: the two objectives of every ranked design, or a scatter matrix
//! of every pair of three or more.

use polars::prelude::*;

use crate::error::usage;
use crate::io::plot::{Figure, Layer, Panel, GREY, PALETTE};

use super::sql::{Objective, Sense};
use super::{objective_values, Result, RANK_COLUMN};

/// Size of the Pareto plot, px.
pub const WIDTH: u32 = 900;
pub const HEIGHT: u32 = 600;

/// Height of each panel of a plot over three or more objectives, px.
pub const PAIR_HEIGHT: u32 = 450;

/// The plot of a front. With two objectives, one panel: every ranked design in grey, the
/// front in red and joined (by increasing first objective). With three or more, a scatter
/// matrix: one panel per pair of objectives, the front — the designs no other beats on all of
/// them — in red (not joined: a front over k objectives is no curve in a plane of two). The
/// baseline (if any: its value of each objective, and its label) is marked and labelled in
/// every panel.
pub fn front_figure(
    ranked: &DataFrame,
    objectives: &[Objective],
    baseline: Option<(Vec<f64>, String)>,
) -> Result<Figure> {
    if objectives.len() < 2 {
        return Err(usage(
            "--objectives",
            "a Pareto plot needs at least two objectives",
        ));
    }
    let values = objectives
        .iter()
        .map(|o| {
            objective_values(ranked, o).map(|v| {
                v.iter()
                    .map(|x| x.unwrap_or(f64::NAN))
                    .collect::<Vec<f64>>()
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let rank: Vec<u32> = ranked
        .column(RANK_COLUMN)
        .and_then(|c| c.u32().cloned())?
        .into_no_null_iter()
        .collect();
    let k = objectives.len();
    if k == 2 {
        let panel = pair_panel(&values, &rank, objectives, (0, 1), baseline.as_ref(), true);
        return Ok(Figure::new(WIDTH, vec![(panel, HEIGHT)]));
    }
    let mut panels = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            let panel = pair_panel(&values, &rank, objectives, (i, j), baseline.as_ref(), false);
            panels.push((panel, PAIR_HEIGHT));
        }
    }
    Ok(Figure::new(WIDTH, panels))
}

/// The panel of objectives `i` (x) and `j` (y): ranked designs in grey, the front in red
/// (joined when `join`), the baseline marked.
fn pair_panel(
    values: &[Vec<f64>],
    rank: &[u32],
    objectives: &[Objective],
    (i, j): (usize, usize),
    baseline: Option<&(Vec<f64>, String)>,
    join: bool,
) -> Panel {
    let pts: Vec<(f64, f64)> = values[i]
        .iter()
        .copied()
        .zip(values[j].iter().copied())
        .collect();
    let (mut front, rest): (Vec<_>, Vec<_>) = pts.iter().zip(rank).partition(|(_, &r)| r == 1);
    let on_front = front.len();
    let mut front: Vec<(f64, f64)> = front.drain(..).map(|(p, _)| *p).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    front.dedup();
    let red = PALETTE[1];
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
    let title = if objectives.len() == 2 {
        format!(
            "Pareto front: {} vs {}",
            objectives[j].column, objectives[i].column
        )
    } else {
        format!(
            "Pareto front over {} objectives: {} vs {}",
            objectives.len(),
            objectives[j].column,
            objectives[i].column
        )
    };
    let mut panel = Panel::new(&title, &axis(&objectives[i]), &axis(&objectives[j]));
    panel.layers.push(Layer::Dots {
        name: Some(format!("other ranked designs ({})", rest.len())),
        points: rest.iter().map(|(p, _)| **p).collect(),
        color: GREY,
        radius: 3,
        opacity: 0.8,
    });
    if join {
        panel.layers.push(Layer::Line {
            name: None,
            points: front.clone(),
            color: red,
            width: 2,
        });
    }
    panel.layers.push(Layer::Dots {
        name: Some(format!("Pareto front ({on_front})")),
        points: front,
        color: red,
        radius: 4,
        opacity: 1.0,
    });
    if let Some((b, name)) = baseline {
        let (bx, by) = (b[i], b[j]);
        if bx.is_finite() && by.is_finite() {
            panel.layers.push(Layer::Marker {
                point: (bx, by),
                label: name.clone(),
                color: PALETTE[2],
            });
        }
    }
    panel
}
