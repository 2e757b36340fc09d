//! `hevx simulate`: one design on one cycle under one controller, with its summary, trace and plot.

use std::path::PathBuf;

use crate::error::{Context, Result};

use crate::control::{self, ControllerKind};
use crate::cycle;
use crate::design::Design;
use crate::eval::sim::{simulate, Summary};
use crate::io::trace::{write_table, Table};

use super::num;

pub fn cmd_simulate(
    design: &std::path::Path,
    cycle_arg: &str,
    controller: ControllerKind,
    opt: &crate::control::OptimalParams,
    json: bool,
    trace: Option<PathBuf>,
    plot: Option<PathBuf>,
) -> Result<()> {
    let d = Design::from_file(design)?;
    let cyc = cycle::resolve(cycle_arg)?;
    let mut ctrl = control::build_with(controller, &d.rules, opt)?;
    // Reject a bad extension or a missing folder before simulating.
    if let Some(path) = &trace {
        crate::io::trace::Format::from_path(path)?;
        crate::io::plot::check_folder(path, "--trace")?;
    }
    if let Some(path) = &plot {
        crate::io::plot::Format::from_path(path, "--plot")?;
        crate::io::plot::check_folder(path, "--plot")?;
    }
    let vehicle = d.vehicle();
    let result = simulate(
        &vehicle,
        &cyc,
        ctrl.as_mut(),
        trace.is_some() || plot.is_some(),
    );
    if let Some(path) = &trace {
        write_table(&Table::from_trace(&result.trace), path)
            .with_context(|| format!("writing the trace to {}", path.display()))?;
    }
    if let Some(path) = &plot {
        crate::io::plot::simulation::simulation_figure(&vehicle, &result.trace, &result.summary)
            .write(path)
            .with_context(|| format!("writing the plot to {}", path.display()))?;
    }
    if json {
        crate::outln!("{}", serde_json::to_string_pretty(&result.summary)?)?;
    } else {
        print_summary(&result.summary)?;
    }
    Ok(())
}

fn print_summary(s: &Summary) -> std::io::Result<()> {
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
    crate::outln!("design                   {}", s.design)?;
    crate::outln!("cycle                    {}", s.cycle)?;
    crate::outln!("controller               {}", s.controller)?;
    crate::outln!("mass_kg                  {:.1}", s.mass_kg)?;
    crate::outln!("distance_km              {:.3}", s.distance_km)?;
    crate::outln!("fuel_kg                  {}", num(s.fuel_kg, 4))?;
    crate::outln!("fuel_l                   {}", num(s.fuel_l, 4))?;
    crate::outln!("mpg                      {}", opt(s.mpg))?;
    crate::outln!("l_per_100km              {}", num(s.l_per_100km, 3))?;
    crate::outln!("soc_initial              {:.4}", s.soc_initial)?;
    crate::outln!("soc_final                {}", num(s.soc_final, 4))?;
    crate::outln!("battery_delta_e_j        {:.0}", s.battery_delta_e_j)?;
    crate::outln!("delta_e_over_fuel        {}", num(s.delta_e_over_fuel, 5))?;
    crate::outln!("charge_sustaining        {}", s.charge_sustaining)?;
    crate::outln!("physical                 {}", s.physical)?;
    crate::outln!("battery_stored_delta_e_j {:.0}", s.battery_stored_delta_e_j)?;
    crate::outln!(
        "fuel_soc_corrected_kg    {}",
        num(s.fuel_soc_corrected_kg, 4)
    )?;
    crate::outln!("mpg_soc_corrected        {}", opt(s.mpg_soc_corrected))?;
    crate::outln!("tractive_energy_pos_kwh  {:.4}", s.tractive_energy_pos_kwh)?;
    crate::outln!(
        "friction_brake_kwh       {:.4}",
        s.friction_brake_energy_kwh
    )?;
    crate::outln!("unmet_demand_s           {:.1}", s.unmet_demand_s)?;
    crate::outln!("infeasible_steps         {}", s.infeasible_steps)?;
    crate::outln!("engine_on_s              {:.1}", s.engine_on_s)?;
    crate::outln!("engine_starts            {}", s.engine_starts)?;
    let c = &s.control;
    if let Some(l) = c.lambda0 {
        crate::outln!("lambda0_kg               {l:.6}")?;
    }
    if let Some(n) = c.shooting_iterations {
        crate::outln!("shooting_iterations      {n}")?;
    }
    if let Some(ok) = c.converged {
        crate::outln!("converged                {ok}")?;
    }
    if let Some(n) = c.windows {
        crate::outln!("windows                  {n}")?;
    }
    if let Some(g) = &c.dp_soc_grid {
        crate::outln!("dp_soc_grid              {g}")?;
    }
    if let Some(r) = &c.infeasible_reason {
        crate::outln!("infeasible_reason        {r}")?;
    }
    Ok(())
}
