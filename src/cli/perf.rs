//! `hevx perf`: the quasi-static performance metrics of one design.

use std::path::Path;

use serde::Serialize;

use crate::design::Design;
use crate::eval::perf::*;

/// `hevx perf --design FILE [--json]`: the metrics of one design as a table or JSON.
pub fn perf_cli(design: &Path, json: bool) -> crate::Result<()> {
    let d = Design::from_file(design)?;
    let v = d.vehicle();
    let p = PerfParams::for_design(&d);
    let m = performance(&v, &p);
    if json {
        #[derive(Serialize)]
        struct Out<'a> {
            design: &'a str,
            mass_kg: f64,
            #[serde(flatten)]
            metrics: PerfMetrics,
        }
        let out = Out {
            design: &v.name,
            mass_kg: v.road.mass_kg,
            metrics: m,
        };
        crate::outln!("{}", serde_json::to_string_pretty(&out)?)?;
        return Ok(());
    }
    let opt = |x: Option<f64>| x.map_or("not reached".to_string(), |t| format!("{t:.2} s"));
    crate::outln!("performance of {} ({:.1} kg)", v.name, v.road.mass_kg)?;
    crate::outln!("0-60 mph              {}", opt(m.accel_0_60_s))?;
    crate::outln!("30-50 mph             {}", opt(m.accel_30_50_s))?;
    crate::outln!("50-70 mph             {}", opt(m.accel_50_70_s))?;
    crate::outln!("top speed (engine)    {:.1} mph", m.top_speed_mph)?;
    crate::outln!("grade at 55 mph       {:.1} %", m.grade_55mph_pct)?;
    crate::outln!("grade at launch       {:.1} %", m.grade_launch_pct)?;
    crate::outln!(
        "tow mass              {:.0} kg ({} mph on {} %)",
        m.tow_mass_kg,
        p.tow_speed_mph,
        p.tow_grade_pct
    )?;
    crate::outln!(
        "60-0 mph stop         {:.1} m (at {:.2} m/s²)",
        m.stop_60_0_m,
        brake_decel_mps2(&v, &p)
    )?;
    Ok(())
}
