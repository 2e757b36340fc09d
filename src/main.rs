//! The `hevx` command line: a thin layer over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use hevx::control;
use hevx::cycle;
use hevx::design::Design;
use hevx::model::Vehicle;
use hevx::sim::{simulate, Summary};
use hevx::trace::{write_table, Table};

#[derive(Parser)]
#[command(
    name = "hevx",
    version,
    about = "Design-space explorer for parallel hybrid electric vehicles"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in drive cycles with their samples, duration, distance and top speed.
    Cycles {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Simulate one design on one drive cycle under one controller.
    Simulate {
        /// Design file (TOML); every key is optional over the baseline.
        #[arg(long)]
        design: PathBuf,
        /// A built-in cycle name (see `hevx cycles`) or a CSV file.
        #[arg(long)]
        cycle: String,
        /// Energy management: engine-only or rules.
        #[arg(long, default_value = "rules")]
        controller: String,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
        /// Write the per-step trace to this file (.parquet or .csv).
        #[arg(long)]
        trace: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Cycles { json } => cmd_cycles(json),
        Command::Simulate {
            design,
            cycle,
            controller,
            json,
            trace,
        } => cmd_simulate(&design, &cycle, &controller, json, trace),
    }
}

fn cmd_cycles(json: bool) -> Result<()> {
    let stats: Vec<_> = cycle::BUILT_IN
        .iter()
        .map(|n| cycle::built_in(n).expect("built-in cycle").stats())
        .collect();
    if json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
        return Ok(());
    }
    println!(
        "{:<12} {:>7} {:>10} {:>11} {:>11} {:>13} {:>13}",
        "cycle",
        "samples",
        "duration_s",
        "distance_km",
        "distance_mi",
        "max_speed_kmh",
        "max_speed_mph"
    );
    for s in &stats {
        println!(
            "{:<12} {:>7} {:>10.0} {:>11.3} {:>11.3} {:>13.2} {:>13.2}",
            s.name,
            s.samples,
            s.duration_s,
            s.distance_km,
            s.distance_mi,
            s.max_speed_kmh,
            s.max_speed_mph
        );
    }
    Ok(())
}

fn cmd_simulate(
    design: &std::path::Path,
    cycle_arg: &str,
    controller: &str,
    json: bool,
    trace: Option<PathBuf>,
) -> Result<()> {
    let d = Design::from_file(design)?;
    let cyc = cycle::resolve(cycle_arg)?;
    let mut ctrl = control::build(controller, &d)?;
    if let Some(path) = &trace {
        // Reject a bad extension before simulating.
        hevx::trace::Format::from_path(path)?;
    }
    let vehicle = Vehicle::new(&d);
    let result = simulate(&vehicle, &cyc, ctrl.as_mut(), trace.is_some());
    if let Some(path) = &trace {
        write_table(&Table::from_trace(&result.trace), path)
            .with_context(|| format!("writing the trace to {}", path.display()))?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&result.summary)?);
    } else {
        print_summary(&result.summary);
    }
    Ok(())
}

fn print_summary(s: &Summary) {
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
    println!("design                   {}", s.design);
    println!("cycle                    {}", s.cycle);
    println!("controller               {}", s.controller);
    println!("mass_kg                  {:.1}", s.mass_kg);
    println!("distance_km              {:.3}", s.distance_km);
    println!("fuel_kg                  {:.4}", s.fuel_kg);
    println!("fuel_l                   {:.4}", s.fuel_l);
    println!("mpg                      {}", opt(s.mpg));
    println!("l_per_100km              {:.3}", s.l_per_100km);
    println!("soc_initial              {:.4}", s.soc_initial);
    println!("soc_final                {:.4}", s.soc_final);
    println!("battery_delta_e_j        {:.0}", s.battery_delta_e_j);
    println!("delta_e_over_fuel        {:.5}", s.delta_e_over_fuel);
    println!("charge_sustaining        {}", s.charge_sustaining);
    println!("battery_stored_delta_e_j {:.0}", s.battery_stored_delta_e_j);
    println!("fuel_soc_corrected_kg    {:.4}", s.fuel_soc_corrected_kg);
    println!("mpg_soc_corrected        {}", opt(s.mpg_soc_corrected));
    println!("tractive_energy_pos_kwh  {:.4}", s.tractive_energy_pos_kwh);
    println!(
        "friction_brake_kwh       {:.4}",
        s.friction_brake_energy_kwh
    );
    println!("unmet_demand_s           {:.1}", s.unmet_demand_s);
    println!("infeasible_steps         {}", s.infeasible_steps);
    println!("engine_on_s              {:.1}", s.engine_on_s);
    println!("engine_starts            {}", s.engine_starts);
}
