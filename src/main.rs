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
    version = hevx_version(),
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
    /// The analytic sliding optimal control for constant-power cruising (seed §5.1.2): P_req*
    /// and the fuel saving over the engine alone at each speed.
    Sliding {
        /// Design file (TOML).
        #[arg(long)]
        design: PathBuf,
        /// Cruising speeds, mph, comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = [20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0])]
        speed_mph: Vec<f64>,
        /// Fixed CVT ratio of the analysis (the seed uses direct drive).
        #[arg(long, default_value_t = 1.0)]
        cvt_ratio: f64,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Drive one design through a manoeuvre or a drive cycle in the low-frequency dynamic model
    /// (seed §4.2) and report fuel, performance and driveability.
    Drive(hevx::dynamic::cli::DriveArgs),
    /// Seed Table 5.2 for a design (the hard-acceleration manoeuvre under each rate limit) and
    /// the driveline resonances beside seed Table B.2.
    DriveTable(hevx::dynamic::cli::DriveTableArgs),
    /// Run a design-space sweep (a sweep file), writing one Parquet part per chunk of designs;
    /// resumable and shardable (shards may share one output folder). SIGINT or SIGTERM finish
    /// the chunk in progress and exit 75 ("interrupted, resume me"); a second signal stops at
    /// once, leaving only complete parts.
    Sweep {
        /// Sweep file (TOML).
        file: PathBuf,
        /// Where to evaluate: auto (a GPU adapter if there is one), gpu or cpu.
        #[arg(long, value_enum, default_value = "auto")]
        backend: Backend,
        /// Use wgpu's fallback (software) adapter.
        #[arg(long)]
        fallback_adapter: bool,
        /// Output folder (default: results/<sweep file stem>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Take a deterministic share K of N (1-based), e.g. 2/8; or `auto`: from a Slurm job
        /// array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT, SLURM_ARRAY_TASK_MIN) or a
        /// Kubernetes Indexed Job (JOB_COMPLETION_INDEX, with --shard-count).
        #[arg(long)]
        shard: Option<String>,
        /// Number of shards with `--shard auto` where the environment does not say it
        /// (a Kubernetes Indexed Job's completions).
        #[arg(long)]
        shard_count: Option<usize>,
        /// Carry on after the last complete part of an earlier run.
        #[arg(long)]
        resume: bool,
        /// Evaluate at most this many designs (of this shard).
        #[arg(long)]
        limit: Option<usize>,
        /// Print the run summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Performance metrics of one design (`docs/model.md` §8): 0–60, 30–50, 50–70 mph, top speed,
    /// gradeability, towing, 60–0 mph stopping distance.
    Perf {
        /// Design file (TOML).
        #[arg(long)]
        design: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Non-dominated fronts of a sweep's results (Parquet), written with a `rank` column.
    Pareto {
        /// Results Parquet (e.g. from `hevx merge`).
        file: PathBuf,
        /// Objectives, comma-separated, each max:EXPR or min:EXPR (a column or an SQL
        /// expression, e.g. max:least(udds_mpg, hwfet_mpg)).
        #[arg(long, default_value = "max:mpg_combined,min:accel_0_60_s")]
        objectives: String,
        /// Keep only rows matching an SQL expression, e.g.
        /// "(battery_strings >= 3 or isa_peak_power_kw = 0) and udds_mpg between 40 and 70".
        #[arg(long)]
        filter: Option<String>,
        /// Ranked output (default: <input stem>.pareto.parquet beside the input).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Plot of the first two objectives (.svg or .png): all designs, the front, the baseline.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Join the parts of sweep output folders (the shards of one sweep, in one folder or a
    /// folder each) into one Parquet file; refuses a set that misses designs or mixes inputs.
    Merge {
        /// Output folders of `hevx sweep`.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged Parquet file.
        #[arg(long)]
        out: PathBuf,
        /// Merge what is there when shards or chunks are missing (said, and recorded in the
        /// file's `missing` metadata).
        #[arg(long)]
        allow_partial: bool,
        /// Print the merge report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the GPU adapters wgpu sees, with backend, device type and limits.
    Adapters {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Evaluate random sizings on both backends (GPU and CPU reference) and report the
    /// differences in fuel, final SOC and feasibility verdicts; with `--against dp`, hold the
    /// `pmp` controller to the DP yardstick (and its refinement) and to `ecms` instead.
    Validate {
        /// Number of random sizings (default 200; 50 with `--against dp`).
        #[arg(long)]
        designs: Option<usize>,
        /// Cycles, comma-separated (default udds,hwfet,nycc; udds,hwfet,us06 with `--against dp`).
        #[arg(long, value_delimiter = ',')]
        cycles: Option<Vec<String>>,
        /// `dp`: compare `pmp` (CPU, and GPU with `--gpu`) with DP and `ecms` on the CPU.
        #[arg(long)]
        against: Option<String>,
        /// With `--against dp`: also run DP at its SOC step divided by this (1: not).
        #[arg(long, default_value_t = 4)]
        refine: u32,
        /// With `--against dp`: also evaluate `pmp` on the GPU sweep.
        #[arg(long)]
        gpu: bool,
        /// Seed of the random sizings.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Use wgpu's fallback (software) adapter.
        #[arg(long)]
        fallback_adapter: bool,
        #[command(flatten)]
        optimal: OptimalArgs,
        /// Write every (design, cycle) pair with both results to this CSV file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Measure the evaluation speed: random sizings on the given cycles under an optimal
    /// controller; reports designs per second and Hamiltonian-candidate evaluations per second.
    Bench {
        /// Where to evaluate: auto (a GPU adapter if there is one), gpu or cpu.
        #[arg(long, value_enum, default_value = "auto")]
        backend: Backend,
        /// Use wgpu's fallback (software) adapter.
        #[arg(long)]
        fallback_adapter: bool,
        /// Number of random sizings (engine 1.0–3.2 L, ISA 5–60 kW, 1–10 strings, final drive 3.2–4.4).
        #[arg(long, default_value_t = 64)]
        designs: usize,
        /// Cycles, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "udds,hwfet")]
        cycles: Vec<String>,
        /// Controller to evaluate each design under.
        #[arg(long, default_value = "pmp")]
        controller: String,
        /// Seed of the random sizings.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        optimal: OptimalArgs,
        /// Print JSON instead of text.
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
        /// Energy management: engine-only, rules, pmp, ecms, dp or pmp-window.
        #[arg(long, default_value = "rules")]
        controller: String,
        #[command(flatten)]
        optimal: OptimalArgs,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
        /// Write the per-step trace to this file (.parquet or .csv).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Plot speed, SOC, engine and ISA power over time, and the engine's operating points
        /// over its efficiency map, to this file (.svg or .png).
        #[arg(long)]
        plot: Option<PathBuf>,
    },
}

use hevx::backend::Backend;

/// Settings of the optimal controllers (pmp, ecms, dp, pmp-window).
#[derive(clap::Args, Clone)]
struct OptimalArgs {
    /// CVT ratios per step in the candidate grid.
    #[arg(long, default_value_t = 16)]
    ratios: u32,
    /// Engine torques per ratio in the candidate grid (the engine-alone torque is added).
    #[arg(long, default_value_t = 32)]
    torques: u32,
    /// Charge-sustaining tolerance on |SOC(t_f) − SOC(0)|.
    #[arg(long, default_value_t = 0.001)]
    soc_tolerance: f64,
    /// SOC grid step of dp (0.00025: within 0.1 % of its 4x refinement on random sizings).
    #[arg(long, default_value_t = 0.00025)]
    dp_soc_step: f64,
    /// Prediction-window length of pmp-window, s.
    #[arg(long, default_value_t = 300.0)]
    window_s: f64,
    /// Re-planning interval of pmp-window, s (default: the window length).
    #[arg(long)]
    window_step_s: Option<f64>,
}

impl OptimalArgs {
    fn params(&self) -> hevx::control::OptimalParams {
        hevx::control::OptimalParams {
            ratios: self.ratios,
            torques: self.torques,
            soc_tolerance: self.soc_tolerance,
            dp_soc_step: self.dp_soc_step,
            window_s: self.window_s,
            window_step_s: self.window_step_s.unwrap_or(self.window_s),
            ..hevx::control::OptimalParams::default()
        }
    }
}

/// Exit status of a sweep stopped by SIGINT or SIGTERM: "interrupted, resume me" (sysexits'
/// EX_TEMPFAIL). Its parts are complete; `--resume` carries on.
const EXIT_INTERRUPTED: u8 = 75;

fn hevx_version() -> &'static str {
    static LABEL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    LABEL.get_or_init(hevx::provenance::label)
}

/// A closed standard output (`hevx cycles | head -1`) means the reader has what it wanted: the
/// command ends quietly with success. The print paths write with `outln!`, whose error reaches
/// here and is recognised in the error chain; any `println!` left elsewhere panics on the closed
/// pipe instead, and [`quiet_on_closed_stdout`] turns that one panic into the same quiet exit.
/// (Restoring SIGPIPE's default action would end the process by the signal, status 141, and
/// take every other write error's message with it.)
fn main() -> ExitCode {
    quiet_on_closed_stdout();
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) if hevx::error::is_broken_pipe(e.as_ref()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", hevx::error::chain_message(e.as_ref()));
            ExitCode::FAILURE
        }
    }
}

/// Installs a panic hook that exits with success, silently, on the panic `println!` raises when
/// standard output is a closed pipe; every other panic goes to the default hook.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}

fn run(cli: Cli) -> Result<ExitCode> {
    if let Command::Sweep {
        file,
        backend,
        fallback_adapter,
        out,
        shard,
        shard_count,
        resume,
        limit,
        json,
    } = cli.command
    {
        return cmd_sweep(
            &file,
            backend,
            fallback_adapter,
            out,
            (shard, shard_count),
            resume,
            limit,
            json,
        );
    }
    run_other(cli.command).map(|()| ExitCode::SUCCESS)
}

fn run_other(command: Command) -> Result<()> {
    match command {
        Command::Cycles { json } => cmd_cycles(json),
        Command::Simulate {
            design,
            cycle,
            controller,
            optimal,
            json,
            trace,
            plot,
        } => cmd_simulate(
            &design,
            &cycle,
            &controller,
            &optimal.params(),
            json,
            trace,
            plot,
        ),
        Command::Adapters { json } => hevx::gpu::cli::adapters(json),
        Command::Sweep { .. } => unreachable!("handled in run"),
        Command::Perf { design, json } => hevx::perf::perf_cli(&design, json),
        Command::Pareto {
            file,
            objectives,
            filter,
            out,
            plot,
            json,
        } => hevx::pareto::run_pareto(
            &file,
            &objectives,
            filter.as_deref(),
            out.as_deref(),
            plot.as_deref(),
            json,
        ),
        Command::Merge {
            dirs,
            out,
            allow_partial,
            json,
        } => {
            let r = hevx::sweep::merge(&dirs, &out, allow_partial)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "{} of {} designs merged into {} ({} shards, {} parts, fingerprint {})",
                    r.designs_merged,
                    r.designs_total,
                    out.display(),
                    r.shards,
                    r.parts,
                    r.fingerprint
                );
            }
            Ok(())
        }
        Command::Drive(args) => hevx::dynamic::cli::run(args),
        Command::DriveTable(args) => hevx::dynamic::cli::run_table(args),
        Command::Validate {
            designs,
            cycles,
            against,
            refine,
            gpu,
            seed,
            fallback_adapter,
            optimal,
            out,
            json,
        } => match against.as_deref() {
            None => cmd_validate(
                designs.unwrap_or(200),
                &cycles.unwrap_or_else(|| vec!["udds".into(), "hwfet".into(), "nycc".into()]),
                seed,
                fallback_adapter,
                &optimal.params(),
                out,
                json,
            ),
            Some("dp") => cmd_validate_dp(
                designs.unwrap_or(50),
                &cycles.unwrap_or_else(|| vec!["udds".into(), "hwfet".into(), "us06".into()]),
                seed,
                refine,
                gpu.then(|| hevx::gpu::device::AdapterChoice::from_env(fallback_adapter)),
                &optimal.params(),
                out,
                json,
            ),
            Some(other) => {
                anyhow::bail!("--against: value `{other}`: unknown reference (known: dp)")
            }
        },
        Command::Bench {
            backend,
            fallback_adapter,
            designs,
            cycles,
            controller,
            seed,
            optimal,
            json,
        } => cmd_bench(
            backend,
            fallback_adapter,
            designs,
            &cycles,
            &controller,
            seed,
            &optimal.params(),
            json,
        ),
        Command::Sliding {
            design,
            speed_mph,
            cvt_ratio,
            json,
        } => cmd_sliding(&design, &speed_mph, cvt_ratio, json),
    }
}

fn cmd_cycles(json: bool) -> Result<()> {
    let stats: Vec<_> = cycle::BUILT_IN
        .iter()
        .map(|n| cycle::built_in(n).expect("built-in cycle").stats())
        .collect();
    if json {
        hevx::outln!("{}", serde_json::to_string_pretty(&stats)?)?;
        return Ok(());
    }
    hevx::outln!(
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
        hevx::outln!(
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

fn cmd_simulate(
    design: &std::path::Path,
    cycle_arg: &str,
    controller: &str,
    opt: &hevx::control::OptimalParams,
    json: bool,
    trace: Option<PathBuf>,
    plot: Option<PathBuf>,
) -> Result<()> {
    let d = Design::from_file(design)?;
    let cyc = cycle::resolve(cycle_arg)?;
    let mut ctrl = control::build_with(controller, &d, opt)?;
    // Reject a bad extension or a missing folder before simulating.
    if let Some(path) = &trace {
        hevx::trace::Format::from_path(path)?;
        hevx::plot::check_folder(path, "--trace")?;
    }
    if let Some(path) = &plot {
        hevx::plot::Format::from_path(path, "--plot")?;
        hevx::plot::check_folder(path, "--plot")?;
    }
    let vehicle = Vehicle::new(&d);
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
        hevx::plot::simulation::simulation_figure(&vehicle, &result.trace, &result.summary)
            .write(path)
            .with_context(|| format!("writing the plot to {}", path.display()))?;
    }
    if json {
        hevx::outln!("{}", serde_json::to_string_pretty(&result.summary)?)?;
    } else {
        print_summary(&result.summary)?;
    }
    Ok(())
}

/// `x` with `digits` decimals, or "-" where it is not a number (a figure of a run that left the
/// model's physics).
fn num(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".to_string()
    }
}

fn print_summary(s: &Summary) -> std::io::Result<()> {
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
    hevx::outln!("design                   {}", s.design)?;
    hevx::outln!("cycle                    {}", s.cycle)?;
    hevx::outln!("controller               {}", s.controller)?;
    hevx::outln!("mass_kg                  {:.1}", s.mass_kg)?;
    hevx::outln!("distance_km              {:.3}", s.distance_km)?;
    hevx::outln!("fuel_kg                  {}", num(s.fuel_kg, 4))?;
    hevx::outln!("fuel_l                   {}", num(s.fuel_l, 4))?;
    hevx::outln!("mpg                      {}", opt(s.mpg))?;
    hevx::outln!("l_per_100km              {}", num(s.l_per_100km, 3))?;
    hevx::outln!("soc_initial              {:.4}", s.soc_initial)?;
    hevx::outln!("soc_final                {}", num(s.soc_final, 4))?;
    hevx::outln!("battery_delta_e_j        {:.0}", s.battery_delta_e_j)?;
    hevx::outln!("delta_e_over_fuel        {}", num(s.delta_e_over_fuel, 5))?;
    hevx::outln!("charge_sustaining        {}", s.charge_sustaining)?;
    hevx::outln!("physical                 {}", s.physical)?;
    hevx::outln!("battery_stored_delta_e_j {:.0}", s.battery_stored_delta_e_j)?;
    hevx::outln!(
        "fuel_soc_corrected_kg    {}",
        num(s.fuel_soc_corrected_kg, 4)
    )?;
    hevx::outln!("mpg_soc_corrected        {}", opt(s.mpg_soc_corrected))?;
    hevx::outln!("tractive_energy_pos_kwh  {:.4}", s.tractive_energy_pos_kwh)?;
    hevx::outln!(
        "friction_brake_kwh       {:.4}",
        s.friction_brake_energy_kwh
    )?;
    hevx::outln!("unmet_demand_s           {:.1}", s.unmet_demand_s)?;
    hevx::outln!("infeasible_steps         {}", s.infeasible_steps)?;
    hevx::outln!("engine_on_s              {:.1}", s.engine_on_s)?;
    hevx::outln!("engine_starts            {}", s.engine_starts)?;
    let c = &s.control;
    if let Some(l) = c.lambda0 {
        hevx::outln!("lambda0_kg               {l:.6}")?;
    }
    if let Some(n) = c.shooting_iterations {
        hevx::outln!("shooting_iterations      {n}")?;
    }
    if let Some(ok) = c.converged {
        hevx::outln!("converged                {ok}")?;
    }
    if let Some(n) = c.windows {
        hevx::outln!("windows                  {n}")?;
    }
    if let Some(g) = &c.dp_soc_grid {
        hevx::outln!("dp_soc_grid              {g}")?;
    }
    if let Some(r) = &c.infeasible_reason {
        hevx::outln!("infeasible_reason        {r}")?;
    }
    Ok(())
}

fn cmd_sliding(design: &std::path::Path, speeds: &[f64], ratio: f64, json: bool) -> Result<()> {
    let d = Design::from_file(design)?;
    for &s in speeds {
        if !(s.is_finite() && s > 0.0) {
            anyhow::bail!("--speed-mph: value {s} must be a positive number");
        }
    }
    if !(ratio.is_finite() && ratio > 0.0) {
        anyhow::bail!("--cvt-ratio: value {ratio} must be a positive number");
    }
    let (lo, hi) = (d.driveline.cvt_ratio_min, d.driveline.cvt_ratio_max);
    if !(lo..=hi).contains(&ratio) {
        anyhow::bail!(
            "--cvt-ratio: value {ratio} is outside the CVT range of {} \
             [driveline.cvt_ratio_min, driveline.cvt_ratio_max] = [{lo}, {hi}]",
            design.display()
        );
    }
    let v = Vehicle::new(&d);
    let rows = hevx::control::sliding::sliding_table(&v, speeds, ratio);
    if json {
        hevx::outln!("{}", serde_json::to_string_pretty(&rows)?)?;
        return Ok(());
    }
    hevx::outln!(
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
        hevx::outln!(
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

#[allow(clippy::too_many_arguments)]
fn cmd_bench(
    backend: Backend,
    fallback_adapter: bool,
    n: usize,
    cycle_names: &[String],
    controller: &str,
    seed: u64,
    opt: &hevx::control::OptimalParams,
    json: bool,
) -> Result<()> {
    let (designs, cycles) = random_workload(n, seed, cycle_names)?;
    let choice = hevx::gpu::device::AdapterChoice::from_env(fallback_adapter);
    // Open the device outside the timed region: the benchmark measures evaluation.
    let t_open = std::time::Instant::now();
    let evaluator = hevx::backend::Evaluator::open(backend, &choice, controller)?;
    let gpu = evaluator.gpu();
    let open_s = t_open.elapsed().as_secs_f64();
    // First, untimed, what a sweep does once and not for each design, which would otherwise
    // weigh on a short benchmark: a software adapter compiles each shader at its first
    // dispatch (seconds), and the device pool's buffers and textures are made and first touched
    // (~0.2 s for the 17 designs of a pool on UDDS on lavapipe; a sweep keeps them from one
    // chunk to the next). So the largest pool's worth of designs on every cycle.
    let t_warm = std::time::Instant::now();
    let mut warmup_designs = 0;
    if let Some(g) = &gpu {
        let slots = hevx::layout::candidate_slots(opt.ratios, opt.torques);
        warmup_designs = cycles
            .iter()
            .map(|c| g.batch_size(c.steps().len(), slots))
            .max()
            .unwrap_or(1)
            .min(designs.len());
        g.evaluate(&designs[..warmup_designs], &cycles, opt)?;
    }
    let warmup_s = t_warm.elapsed().as_secs_f64();
    let stats_before = gpu.as_ref().map(|g| g.stats());
    let t0 = std::time::Instant::now();
    let (records, adapter) = evaluator.evaluate(&designs, &cycles, controller, opt)?;
    let used = if gpu.is_some() { "gpu" } else { "cpu" };
    let wall = t0.elapsed().as_secs_f64();
    let evals: u64 = records.iter().map(|r| r.candidate_evaluations).sum();
    let feasible = (0..n)
        .filter(|&i| {
            records
                .iter()
                .filter(|r| r.design_id == i)
                .all(|r| r.feasible)
        })
        .count();
    let out = serde_json::json!({
        "backend": used,
        "adapter": adapter,
        "device_open_s": open_s,
        "warmup_s": warmup_s,
        "warmup_designs": warmup_designs,
        "controller": controller,
        "cycles": cycle_names,
        "designs": n,
        "seed": seed,
        "ratios": opt.ratios,
        "torques": opt.torques,
        "wall_s": wall,
        "designs_per_s": n as f64 / wall,
        "candidate_evaluations": evals,
        "candidate_evaluations_per_s": evals as f64 / wall,
        "feasible_designs": feasible,
        "gpu": gpu.as_ref().map(|g| g.stats().since(&stats_before.unwrap_or_default())),
        "gpu_driver": gpu.as_ref().map(|g| hevx::gpu::device::driver_label(&g.ctx.info.driver, &g.ctx.info.driver_info)),
        "gpu_loops_end_early": gpu.as_ref().map(|g| g.loops_end_early()),
        "gpu_march_workgroup": gpu.as_ref().map(|g| g.march_workgroup()),
        "gpu_subgroup_lanes": gpu.as_ref().map(|g| [g.ctx.info.subgroup_min_size, g.ctx.info.subgroup_max_size]),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "backend                      {}",
            out["backend"].as_str().unwrap_or("")
        );
        println!(
            "adapter                      {}",
            out["adapter"].as_str().unwrap_or("")
        );
        println!("controller                   {controller}");
        println!("cycles                       {}", cycle_names.join(","));
        println!(
            "designs                      {n} (seed {seed}; {feasible} feasible on every cycle)"
        );
        println!(
            "grid                         {} ratios x {} torques",
            opt.ratios, opt.torques
        );
        println!("wall_s                       {wall:.2}");
        println!("designs_per_s                {:.2}", n as f64 / wall);
        println!("candidate_evaluations        {evals}");
        println!("candidate_evaluations_per_s  {:.3e}", evals as f64 / wall);
        if let Some(g) = &gpu {
            println!(
                "gpu_driver                   {}",
                out["gpu_driver"].as_str().unwrap_or("")
            );
            println!(
                "gpu_loops_end_early          {} ({})",
                g.loops_end_early(),
                if g.loops_end_early() {
                    "llvmpipe up to Mesa 22.3: each march in segments of its loop budget"
                } else {
                    "a dispatch marches a whole cycle"
                }
            );
            println!(
                "gpu_march_workgroup          {} invocations (the adapter's subgroups: {}-{} lanes)",
                g.march_workgroup(),
                g.ctx.info.subgroup_min_size,
                g.ctx.info.subgroup_max_size
            );
            println!("gpu_warmup_s                 {warmup_s:.2} ({warmup_designs} designs, untimed: shader compilation and the device pool's allocation)");
            let st = g.stats().since(&stats_before.unwrap_or_default());
            println!(
                "gpu_pool                     {} designs on the device at once",
                st.pool
            );
            println!("gpu_table_s                  {:.2}", st.table_s);
            println!("gpu_march_s                  {:.2}", st.march_s);
            println!(
                "gpu_rounds                   {} ({} probes marched, {} used by the shootings)",
                st.rounds, st.probes_marched, st.probes_used
            );
            println!("gpu_march_dispatches         {}", st.march_dispatches);
            println!(
                "gpu_pool_allocations         {} (the pool's buffers made anew for a cycle)",
                st.pool_allocations
            );
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cmd_validate(
    n: usize,
    cycle_names: &[String],
    seed: u64,
    fallback_adapter: bool,
    opt: &hevx::control::OptimalParams,
    out: Option<PathBuf>,
    json: bool,
) -> Result<()> {
    let (designs, cycles) = random_workload(n, seed, cycle_names)?;
    let choice = hevx::gpu::device::AdapterChoice::from_env(fallback_adapter);
    let gpu = hevx::backend::GpuSweep::open(&choice)?;
    let t0 = std::time::Instant::now();
    let g = gpu.evaluate(&designs, &cycles, opt)?;
    let gpu_s = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let c = hevx::evaluate::evaluate_designs(&designs, &cycles, "pmp", opt)?;
    let cpu_s = t1.elapsed().as_secs_f64();
    let report = hevx::validate::compare(&g, &c, opt.soc_tolerance);
    if let Some(path) = &out {
        hevx::validate::write_pairs(path, &g, &c)?;
    }
    let j = serde_json::json!({
        "adapter": gpu.adapter(),
        "designs": n,
        "seed": seed,
        "cycles": cycle_names,
        "gpu_s": gpu_s,
        "cpu_s": cpu_s,
        "report": report,
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        println!("adapter                         {}", gpu.adapter());
        println!(
            "designs x cycles                {n} x {} (seed {seed})",
            cycles.len()
        );
        println!("gpu_s / cpu_s                   {gpu_s:.2} / {cpu_s:.2}");
        println!("pairs compared (both feasible)  {}", report.compared);
        println!(
            "fuel rel. diff max / p99       {:.4} % / {:.4} %",
            100.0 * report.fuel_rel_max,
            100.0 * report.fuel_rel_p99
        );
        println!(
            "within 0.5 % / within 2 %       {:.2} % / {:.2} %",
            100.0 * report.within_half_pct,
            100.0 * report.within_two_pct
        );
        println!("final SOC diff max              {:.5}", report.soc_diff_max);
        println!(
            "GPU |ΔSOC| beyond tolerance     {}",
            report.gpu_soc_out_of_tolerance
        );
        println!(
            "feasibility disagreements       {}",
            report.feasibility_disagreements
        );
    }
    Ok(())
}

/// `hevx validate --against dp`: the optimality study of `hevx::validate::optimality_study`.
#[allow(clippy::too_many_arguments)]
fn cmd_validate_dp(
    n: usize,
    cycle_names: &[String],
    seed: u64,
    refine: u32,
    gpu: Option<hevx::gpu::device::AdapterChoice>,
    opt: &hevx::control::OptimalParams,
    out: Option<PathBuf>,
    json: bool,
) -> Result<()> {
    opt.validate()?;
    if refine == 0 {
        anyhow::bail!("--refine: value 0: must be at least 1 (1: no refined DP)");
    }
    let (designs, cycles) = random_workload(n, seed, cycle_names)?;
    let t0 = std::time::Instant::now();
    let (gpu_records, adapter) = match &gpu {
        Some(choice) => {
            let g = hevx::backend::GpuSweep::open(choice)?;
            (Some(g.evaluate(&designs, &cycles, opt)?), Some(g.adapter()))
        }
        None => (None, None),
    };
    let rows =
        hevx::validate::optimality_study(&designs, &cycles, opt, refine, gpu_records.as_deref())?;
    let wall_s = t0.elapsed().as_secs_f64();
    let summary = hevx::validate::summarise_optimal(&rows, opt.soc_tolerance);
    if let Some(path) = &out {
        hevx::validate::write_optimal_rows(path, &rows)?;
    }
    if json {
        let j = serde_json::json!({
            "designs": n,
            "seed": seed,
            "cycles": cycle_names,
            "dp_soc_step": opt.dp_soc_step,
            "dp_refined_soc_step": (refine > 1).then(|| opt.dp_soc_step / f64::from(refine)),
            "adapter": adapter,
            "wall_s": wall_s,
            "summary": summary,
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(());
    }
    println!(
        "{n} random sizings (seed {seed}), DP SOC step {} (refined {}), {wall_s:.0} s{}",
        opt.dp_soc_step,
        if refine > 1 {
            format!("{}", opt.dp_soc_step / f64::from(refine))
        } else {
            "not run".into()
        },
        adapter.map_or(String::new(), |a| format!(", GPU {a}"))
    );
    println!("gaps in % of fuel; reference = min(DP, refined DP, converged ecms); dp_refine and dp_above with each result brought to DP's final SOC along the co-state");
    println!(
        "{:<8} {:>5} {:>5} {:>9} {:>9} {:>14} {:>14} {:>14} {:>14} {:>12} {:>9} {:>9}",
        "cycle",
        "pairs",
        "dp_ok",
        "pmp_conv",
        "ecms_conv",
        "pmp_gap_max",
        "pmp_gap_p99",
        "ecms_dp_max",
        "dp_refine_max",
        "dp_above_max",
        "gpu_cpu",
        "gpu_gap"
    );
    for s in &summary {
        println!(
            "{:<8} {:>5} {:>5} {:>9} {:>9} {:>14.3} {:>14.3} {:>14.3} {:>14.3} {:>12.3} {:>9.3} {:>9.3}",
            s.cycle,
            s.pairs,
            s.dp_feasible,
            format!("{} ({})", s.pmp_converged, s.pmp_won_by_ecms_costate),
            s.ecms_converged,
            100.0 * s.pmp_gap_max,
            100.0 * s.pmp_gap_p99,
            100.0 * s.ecms_gap_dp_max,
            100.0 * s.dp_refinement_max,
            100.0 * s.dp_above_best_max,
            100.0 * s.gpu_cpu_max,
            100.0 * s.gpu_gap_max
        );
    }
    println!("pmp_conv (n): converged, n of them by the constant co-state");
    let bad_tol: usize = summary.iter().map(|s| s.converged_beyond_tolerance).sum();
    let bad_ecms: usize = summary.iter().map(|s| s.ecms_sustaining_pmp_not).sum();
    println!("converged beyond the SOC tolerance: {bad_tol}; ecms charge-sustaining but pmp not: {bad_ecms}");
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cmd_sweep(
    file: &std::path::Path,
    backend: Backend,
    fallback_adapter: bool,
    out: Option<PathBuf>,
    (shard, shard_count): (Option<String>, Option<usize>),
    resume: bool,
    limit: Option<usize>,
    json: bool,
) -> Result<ExitCode> {
    let sweep = hevx::sweep::Sweep::from_file(file)?;
    let shard = match shard.as_deref() {
        Some(s) => hevx::sweep::Shard::parse(s, shard_count)?,
        None if shard_count.is_some() => anyhow::bail!("--shard-count: only with --shard auto"),
        None => hevx::sweep::Shard::WHOLE,
    };
    let out = out.unwrap_or_else(|| {
        PathBuf::from("results").join(
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sweep".into()),
        )
    });
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        // SIGINT, SIGTERM (Slurm, scancel, Kubernetes) and SIGHUP: finish the chunk in
        // progress; a second signal quits at once. Parts are written atomically either way.
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, std::sync::atomic::Ordering::SeqCst) {
                eprintln!("stopping now; complete parts are kept, resume with --resume");
                std::process::exit(i32::from(EXIT_INTERRUPTED));
            }
            eprintln!(
                "stopping after the chunk in progress (signal again to quit now); resume with --resume"
            );
        });
    }
    eprintln!(
        "{}: {} designs x {} cycles, controller {}, chunks of {}, shard {}",
        file.display(),
        sweep.len(),
        sweep.cycles.len(),
        sweep.controller,
        sweep.chunk_designs,
        shard.label()
    );
    let opts = hevx::sweep::RunOptions {
        backend,
        choice: hevx::gpu::device::AdapterChoice::from_env(fallback_adapter),
        out,
        shard,
        resume,
        limit,
        stop,
    };
    let s = hevx::sweep::run_sweep(&sweep, &opts)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        println!(
            "{} of {} chunks written ({} already there, {} recomputed), {} designs of {} in shard {}, {:.1} s, {} -> {}",
            s.chunks_written,
            s.chunks,
            s.chunks_skipped,
            s.chunks_recomputed,
            s.designs_this_shard,
            s.designs_total,
            s.shard,
            s.wall_s,
            s.backend,
            s.out.display()
        );
    }
    if s.interrupted {
        eprintln!(
            "interrupted: {} chunks left; run again with --resume (exit {EXIT_INTERRUPTED})",
            s.chunks - s.chunks_written - s.chunks_skipped
        );
        return Ok(ExitCode::from(EXIT_INTERRUPTED));
    }
    Ok(ExitCode::SUCCESS)
}

/// `n` random sizings (seeded) and the named cycles, for `bench` and `validate`.
fn random_workload(
    n: usize,
    seed: u64,
    cycle_names: &[String],
) -> Result<(Vec<Design>, Vec<hevx::cycle::Cycle>)> {
    if n == 0 {
        anyhow::bail!("--designs: value 0: need at least one design");
    }
    let cycles = cycle_names
        .iter()
        .map(|c| cycle::resolve(c))
        .collect::<hevx::Result<Vec<_>>>()?;
    let designs = hevx::evaluate::random_designs(n, seed, &hevx::evaluate::DesignRanges::default());
    Ok((designs, cycles))
}
