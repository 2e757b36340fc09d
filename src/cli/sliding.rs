//! `hevx sliding`: the analytic sliding optimal control for constant-power cruising.

use crate::error::{usage, Result};

use crate::design::Design;

use super::num;

pub fn cmd_sliding(design: &std::path::Path, speeds: &[f64], ratio: f64, json: bool) -> Result<()> {
    let d = Design::from_file(design)?;
    for &s in speeds {
        if !(s.is_finite() && s > 0.0) {
            return Err(usage(
                "--speed-mph",
                format!("value {s} must be a positive number"),
            ));
        }
    }
    if !(ratio.is_finite() && ratio > 0.0) {
        return Err(usage(
            "--cvt-ratio",
            format!("value {ratio} must be a positive number"),
        ));
    }
    let (lo, hi) = (d.driveline.cvt_ratio_min, d.driveline.cvt_ratio_max);
    if !(lo..=hi).contains(&ratio) {
        return Err(usage(
            "--cvt-ratio",
            format!(
                "value {ratio} is outside the CVT range of {} \
                 [driveline.cvt_ratio_min, driveline.cvt_ratio_max] = [{lo}, {hi}]",
                design.display()
            ),
        ));
    }
    let v = d.vehicle();
    let rows = crate::control::sliding::sliding_table(&v, speeds, ratio);
    if json {
        crate::outln!("{}", serde_json::to_string_pretty(&rows)?)?;
        return Ok(());
    }
    crate::outln!(
        "{:>9} {:>10} {:>9} {:>12} {:>8} {:>10} {:>9} {:>7} {:>10} {:>10} {:>9}  note",
        "speed_mph",
        "engine_rpm",
        "p_req_kw",
        "p_req_star_kw",
        "sliding",
        "p_ice2_kw",
        "lambda_kg",
        "mu",
        "fuel_sl_g_s",
        "fuel_eng_g_s",
        "saving_%"
    )?;
    for r in &rows {
        crate::outln!(
            "{:>9.1} {:>10.0} {:>9.2} {:>12} {:>8} {:>10} {:>9} {:>7} {:>10} {:>10} {:>9}  {}",
            r.speed_mph,
            r.engine_speed_rpm,
            r.p_req_kw,
            num(r.p_req_star_kw, 2),
            r.sliding_optimal,
            num(r.p_ice2_kw, 2),
            num(r.lambda_kg, 4),
            num(r.mu, 3),
            num(r.fuel_rate_sliding_g_s, 4),
            num(r.fuel_rate_engine_alone_g_s, 4),
            num(r.fuel_saving_pct, 2),
            r.note.as_deref().unwrap_or("")
        )?;
    }
    Ok(())
}
