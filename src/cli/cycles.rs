//! `hevx cycles`: the built-in drive cycles.

use crate::error::Result;

use crate::cycle;

pub fn cmd_cycles(json: bool) -> Result<()> {
    let stats: Vec<_> = cycle::BUILT_IN
        .iter()
        .map(|n| cycle::built_in(n).expect("built-in cycle").stats())
        .collect();
    if json {
        crate::outln!("{}", serde_json::to_string_pretty(&stats)?)?;
        return Ok(());
    }
    crate::outln!(
        "{:<12} {:>7} {:>10} {:>11} {:>11} {:>13} {:>13}",
        "cycle",
        "samples",
        "duration_s",
        "distance_km",
        "distance_mi",
        "max_speed_kmh",
        "max_speed_mph"
    )?;
    for s in &stats {
        crate::outln!(
            "{:<12} {:>7} {:>10.0} {:>11.3} {:>11.3} {:>13.2} {:>13.2}",
            s.name,
            s.samples,
            s.duration_s,
            s.distance_km,
            s.distance_mi,
            s.max_speed_kmh,
            s.max_speed_mph
        )?;
    }
    Ok(())
}
