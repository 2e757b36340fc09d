//! The plot of one cycle simulation (`hevx simulate --plot`): speed, SOC and the engine's and
//! ISA's shaft power over time, and the engine's operating points over its efficiency map.

use crate::eval::sim::{Summary, TraceRow};
use crate::model::engine::{engine_efficiency, engine_max_torque, Engine};
use crate::model::vehicle::Vehicle;
use crate::units::{mps_to_mph, radps_to_rpm};

use plotters::style::RGBColor;

use super::{contour_segments, line_panel, Figure, Layer, Panel, Series, PALETTE};

/// Width of the figure, px.
pub const WIDTH: u32 = 900;
/// Heights of the three time panels and of the engine map, px.
pub const TIME_PANEL_HEIGHT: u32 = 280;
pub const MAP_HEIGHT: u32 = 520;

/// Efficiency levels drawn on the engine map, –.
const LEVELS: [f64; 10] = [0.10, 0.15, 0.20, 0.24, 0.27, 0.30, 0.32, 0.34, 0.36, 0.38];
/// Grid of the efficiency field: speeds × torques.
const MAP_GRID: (usize, usize) = (90, 70);

/// Brake efficiency over a speed × torque grid (rpm, N·m), NaN above the full-load curve.
pub fn efficiency_map(e: &Engine) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
    let (nw, nt) = MAP_GRID;
    let t_top = (0..=200)
        .map(|i| {
            engine_max_torque(
                e,
                e.omega_idle + (e.omega_max - e.omega_idle) * i as f64 / 200.0,
            )
        })
        .fold(0.0, f64::max);
    let omegas: Vec<f64> = (0..nw)
        .map(|i| e.omega_idle + (e.omega_max - e.omega_idle) * i as f64 / (nw - 1) as f64)
        .collect();
    let torques: Vec<f64> = (1..=nt).map(|j| t_top * j as f64 / nt as f64).collect();
    let z = torques
        .iter()
        .map(|&t| {
            omegas
                .iter()
                .map(|&w| {
                    // A cell straddling full load keeps its corners just above the curve, so the
                    // contours run up to it.
                    if t <= engine_max_torque(e, w) * (1.0 + 1.5 / nt as f64) {
                        engine_efficiency(e, w, t)
                    } else {
                        f64::NAN
                    }
                })
                .collect()
        })
        .collect();
    (
        omegas.iter().map(|&w| radps_to_rpm(w)).collect(),
        torques,
        z,
    )
}

/// The figure for a simulated cycle of `vehicle` (trace `rows`, summary `s`).
pub fn simulation_figure(vehicle: &Vehicle, rows: &[TraceRow], s: &Summary) -> Figure {
    let series = |name: &str, g: &dyn Fn(&TraceRow) -> f64| Series {
        name: name.to_string(),
        points: rows.iter().map(|r| (r.time_s, g(r))).collect(),
    };
    let mpg = s
        .mpg
        .map_or(String::from("no fuel"), |m| format!("{m:.1} mpg"));
    let speed = line_panel(
        &[series("vehicle speed", &|r| mps_to_mph(r.speed_mps))],
        &format!(
            "{} on {} ({}): {mpg}, SOC {:.3} → {:.3}",
            s.design, s.cycle, s.controller, s.soc_initial, s.soc_final
        ),
        "time, s",
        "speed, mph",
    );
    let soc = line_panel(
        &[series("state of charge", &|r| r.soc)],
        "battery state of charge",
        "time, s",
        "SOC, –",
    );
    let power = line_panel(
        &[
            series("engine", &|r| {
                r.engine_torque_nm * r.engine_speed_radps * 1e-3
            }),
            series("ISA (motoring > 0)", &|r| {
                r.isa_torque_nm * r.crank_speed_radps * 1e-3
            }),
        ],
        "shaft power",
        "time, s",
        "power, kW",
    );

    let e = &vehicle.engine;
    let (rpm, torque, z) = efficiency_map(e);
    let mut map = Panel::new(
        &format!(
            "engine operating points over its efficiency map ({:.1} L)",
            e.displacement_m3 * 1e3
        ),
        "engine speed, rpm",
        "engine torque, N·m",
    );
    let best = z
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    for (k, &level) in LEVELS.iter().filter(|&&l| l < best).enumerate() {
        let segments = contour_segments(&rpm, &torque, &z, level);
        if segments.is_empty() {
            continue;
        }
        // The level's label sits on its segment nearest the middle of the speed range.
        let mid = (rpm[0] + rpm[rpm.len() - 1]) / 2.0;
        let at = segments
            .iter()
            .map(|s| ((s[0].0 + s[1].0) / 2.0, (s[0].1 + s[1].1) / 2.0))
            .min_by(|a, b| (a.0 - mid).abs().total_cmp(&(b.0 - mid).abs()))
            .unwrap_or((mid, 0.0));
        map.layers.push(Layer::Segments {
            name: (k == 0).then(|| "brake efficiency, %".to_string()),
            segments,
            color: PALETTE[0],
            width: 1,
        });
        map.layers.push(Layer::Text {
            at,
            text: format!("{:.0}", level * 100.0),
            color: PALETTE[0],
        });
    }
    let wot: Vec<(f64, f64)> = (0..=120)
        .map(|i| {
            let w = e.omega_idle + (e.omega_max - e.omega_idle) * i as f64 / 120.0;
            (radps_to_rpm(w), engine_max_torque(e, w))
        })
        .collect();
    map.layers.push(Layer::Line {
        name: Some("full load".into()),
        points: wot,
        color: RGBColor(0, 0, 0),
        width: 2,
    });
    let points: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.engine_on && r.engine_torque_nm > 0.0)
        .map(|r| (radps_to_rpm(r.engine_speed_radps), r.engine_torque_nm))
        .collect();
    map.layers.push(Layer::Dots {
        name: Some(format!("operating points ({} steps)", points.len())),
        points,
        color: PALETTE[1],
        radius: 3,
        opacity: 0.45,
    });
    map.x_range = Some((radps_to_rpm(e.omega_idle), radps_to_rpm(e.omega_max)));
    map.y_range = Some((0.0, torque[torque.len() - 1] * 1.05));
    Figure::new(
        WIDTH,
        vec![
            (speed, TIME_PANEL_HEIGHT),
            (soc, TIME_PANEL_HEIGHT),
            (power, TIME_PANEL_HEIGHT),
            (map, MAP_HEIGHT),
        ],
    )
}
