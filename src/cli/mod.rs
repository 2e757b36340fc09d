//! The `hevx` command line, one file per subcommand; [`run`] dispatches a parsed [`Cli`].

pub mod adapters;
pub mod bench;
pub mod cycles;
pub mod drive;
pub mod merge;
pub mod pareto;
pub mod perf;
pub mod simulate;
pub mod sliding;
pub mod sweep;
pub mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use crate::error::{usage, Result};
use clap::{Parser, Subcommand};

use crate::control::ControllerKind;
use crate::cycle::{self};
use crate::design::Design;
use crate::eval::Backend;

#[derive(Parser)]
#[command(
    name = "hevx",
    version = hevx_version(),
    about = "Design-space explorer for parallel hybrid electric vehicles"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
    Drive(crate::cli::drive::DriveArgs),
    /// Seed Table 5.2 for a design (the hard-acceleration manoeuvre under each rate limit) and
    /// the driveline resonances beside seed Table B.2.
    DriveTable(crate::cli::drive::DriveTableArgs),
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
        controller: ControllerKind,
        /// Seed of the random sizings.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        optimal: OptimalArgs,
        /// Instead, the dynamic model: these manoeuvres (comma-separated, e.g.
        /// hard-accel,tip-in), each timed over every design on all cores under `rules`, as a
        /// sweep's `[driveability]` section runs them.
        #[arg(long, value_delimiter = ',')]
        driveability: Vec<String>,
        /// The dynamic model's integrator step with --driveability, s (default 0.001).
        #[arg(long)]
        step_s: Option<f64>,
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
        /// Energy management.
        #[arg(long, default_value = "rules")]
        controller: ControllerKind,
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

/// Settings of the optimal controllers (pmp, ecms, dp, pmp-window).
#[derive(clap::Args, Clone)]
pub struct OptimalArgs {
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
    pub fn params(&self) -> crate::control::OptimalParams {
        crate::control::OptimalParams {
            ratios: self.ratios,
            torques: self.torques,
            soc_tolerance: self.soc_tolerance,
            dp_soc_step: self.dp_soc_step,
            window_s: self.window_s,
            window_step_s: self.window_step_s.unwrap_or(self.window_s),
            ..crate::control::OptimalParams::default()
        }
    }
}

/// Exit status of a sweep stopped by SIGINT or SIGTERM: "interrupted, resume me" (sysexits'
/// EX_TEMPFAIL). Its parts are complete; `--resume` carries on.
pub const EXIT_INTERRUPTED: u8 = 75;

pub fn hevx_version() -> &'static str {
    static LABEL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    LABEL.get_or_init(crate::io::provenance::label)
}

pub fn run(cli: Cli) -> Result<ExitCode> {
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
        return sweep::cmd_sweep(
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
        Command::Cycles { json } => cycles::cmd_cycles(json),
        Command::Simulate {
            design,
            cycle,
            controller,
            optimal,
            json,
            trace,
            plot,
        } => simulate::cmd_simulate(
            &design,
            &cycle,
            controller,
            &optimal.params(),
            json,
            trace,
            plot,
        ),
        Command::Adapters { json } => crate::cli::adapters::adapters(json),
        Command::Sweep { .. } => unreachable!("handled in run"),
        Command::Perf { design, json } => crate::cli::perf::perf_cli(&design, json),
        Command::Pareto {
            file,
            objectives,
            filter,
            out,
            plot,
            json,
        } => crate::cli::pareto::run_pareto(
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
        } => merge::cmd_merge(&dirs, &out, allow_partial, json),
        Command::Drive(args) => crate::cli::drive::run(args),
        Command::DriveTable(args) => crate::cli::drive::run_table(args),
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
            None => validate::cmd_validate(
                designs.unwrap_or(200),
                &cycles.unwrap_or_else(|| vec!["udds".into(), "hwfet".into(), "nycc".into()]),
                seed,
                fallback_adapter,
                &optimal.params(),
                out,
                json,
            ),
            Some("dp") => validate::cmd_validate_dp(
                designs.unwrap_or(50),
                &cycles.unwrap_or_else(|| vec!["udds".into(), "hwfet".into(), "us06".into()]),
                seed,
                refine,
                gpu.then(|| crate::gpu::device::AdapterChoice::from_env(fallback_adapter)),
                &optimal.params(),
                out,
                json,
            ),
            Some(other) => Err(usage(
                "--against",
                format!("value `{other}`: unknown reference (known: dp)"),
            )),
        },
        Command::Bench {
            designs,
            seed,
            driveability,
            step_s,
            json,
            ..
        } if !driveability.is_empty() => {
            bench::cmd_bench_driveability(designs, seed, &driveability, step_s, json)
        }
        Command::Bench {
            backend,
            fallback_adapter,
            designs,
            cycles,
            controller,
            seed,
            optimal,
            json,
            ..
        } => bench::cmd_bench(
            backend,
            fallback_adapter,
            designs,
            &cycles,
            controller,
            seed,
            &optimal.params(),
            json,
        ),
        Command::Sliding {
            design,
            speed_mph,
            cvt_ratio,
            json,
        } => sliding::cmd_sliding(&design, &speed_mph, cvt_ratio, json),
    }
}

/// `n` random sizings (seeded) and the named cycles, for `bench` and `validate`.
pub fn random_workload(
    n: usize,
    seed: u64,
    cycle_names: &[String],
) -> Result<(Vec<Design>, Vec<crate::cycle::Cycle>)> {
    if n == 0 {
        return Err(crate::error::usage(
            "--designs",
            "value 0: need at least one design",
        ));
    }
    let cycles = cycle_names
        .iter()
        .map(|c| cycle::resolve(c))
        .collect::<crate::Result<Vec<_>>>()?;
    let designs =
        crate::eval::cpu::random_designs(n, seed, &crate::eval::cpu::DesignRanges::default());
    Ok((designs, cycles))
}

/// `x` with `digits` decimals, or "-" where it is not a number (a figure of a run that left the
/// model's physics).
pub(crate) fn num(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".to_string()
    }
}
