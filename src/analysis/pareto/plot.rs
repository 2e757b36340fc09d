//! The plot of a Pareto front: the first two objectives of every ranked design.

use polars::prelude::*;

use crate::error::usage;
use crate::io::plot::{Figure, Layer, Panel, GREY, PALETTE};

use super::sql::{Objective, Sense};
use super::{objective_values, Result, RANK_COLUMN};

/// Size of the Pareto plot, px.
pub const WIDTH: u32 = 900;
pub const HEIGHT: u32 = 600;

/// The plot of the first two objectives: every ranked design in grey, the front in red and
/// joined (by increasing first objective), the baseline (if any, `(x, y, label)`) marked and
/// labelled.
pub fn front_figure(
    ranked: &DataFrame,
    objectives: &[Objective],
    baseline: Option<(f64, f64, String)>,
) -> Result<Figure> {
    if objectives.len() < 2 {
        return Err(usage(
            "--objectives",
            "a Pareto plot needs at least two objectives",
        ));
    }
    let xs = objective_values(ranked, &objectives[0])?;
    let ys = objective_values(ranked, &objectives[1])?;
    let rank: Vec<u32> = ranked
        .column(RANK_COLUMN)
        .and_then(|c| c.u32().cloned())?
        .into_no_null_iter()
        .collect();
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x.unwrap_or(f64::NAN), y.unwrap_or(f64::NAN)))
        .collect();
    let (mut front, rest): (Vec<_>, Vec<_>) = pts.iter().zip(&rank).partition(|(_, &r)| r == 1);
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
    let mut panel = Panel::new(
        &format!(
            "Pareto front: {} vs {}",
            objectives[1].column, objectives[0].column
        ),
        &axis(&objectives[0]),
        &axis(&objectives[1]),
    );
    panel.layers.push(Layer::Dots {
        name: Some(format!("other ranked designs ({})", rest.len())),
        points: rest.iter().map(|(p, _)| **p).collect(),
        color: GREY,
        radius: 3,
        opacity: 0.8,
    });
    panel.layers.push(Layer::Line {
        name: None,
        points: front.clone(),
        color: red,
        width: 2,
    });
    panel.layers.push(Layer::Dots {
        name: Some(format!("Pareto front ({on_front})")),
        points: front,
        color: red,
        radius: 4,
        opacity: 1.0,
    });
    if let Some((bx, by, name)) = baseline {
        if bx.is_finite() && by.is_finite() {
            panel.layers.push(Layer::Marker {
                point: (bx, by),
                label: name,
                color: PALETTE[2],
            });
        }
    }
    Ok(Figure::new(WIDTH, vec![(panel, HEIGHT)]))
}
