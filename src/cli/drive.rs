//! The `hevx drive` and `hevx drive-table` commands (wired into `main.rs` as
//! `Drive(DriveArgs)` and `DriveTable(DriveTableArgs)`).
//!
//! `docs/model.md` §10 (the dynamic model's commands).

use std::path::PathBuf;

use crate::error::{usage, Context, Result};

use crate::cycle;
use crate::io::plot::{line_panel, Figure, Series};
use crate::io::trace::{write_table, Format};
use crate::units::mps_to_mph;

use crate::dynamic::linear::{resonance_range, resonance_sweep};
use crate::dynamic::manoeuvre::{Scenario, MANOEUVRES};
use crate::dynamic::metrics::Weighting;
use crate::dynamic::sim::{drive, trace_table, DriveOptions, DriveSummary, DynTraceRow};
use crate::dynamic::supervisor::RateLimits;
use crate::dynamic::table::{rate_limit_table, table_rows, table_table, SEED_TABLE_B2};
use crate::dynamic::torque_converter::TcMode;
use crate::dynamic::{read_design, DynVehicle, DynamicParams};

/// Arguments of `hevx drive`.
#[derive(clap::Args, Debug, Clone)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["manoeuvre", "cycle"])))]
pub struct DriveArgs {
    /// Design file (TOML); an optional `[dynamic]` section sets the dynamic model's parameters.
    #[arg(long)]
    pub design: PathBuf,
    /// A manoeuvre: hard-accel, passing-30-50, passing-50-70, gradeability, tip-in.
    #[arg(long)]
    pub manoeuvre: Option<String>,
    /// A drive cycle followed by the driver: a built-in name (see `hevx cycles`) or a CSV file.
    #[arg(long)]
    pub cycle: Option<String>,
    /// Energy management: engine-only, rules, or ecms (the quasi-static co-state, adapted until
    /// the run is charge-sustaining).
    #[arg(long, default_value = "rules")]
    pub controller: crate::control::ControllerKind,
    /// A rate limit on a control variable, KEY=VALUE (repeatable): air_rate_max_kg_s2,
    /// air_rate_min_kg_s2, isa_rate_max_nm_s, isa_rate_min_nm_s, brake_rate_max_nm_s,
    /// brake_rate_min_nm_s, cvt_rate_max_per_s, cvt_rate_min_per_s (upper limits > 0, lower < 0).
    #[arg(long = "limit", value_name = "KEY=VALUE")]
    pub limits: Vec<String>,
    /// Frequency weighting of RMS, VDV and MTVV: wd (ISO 2631-1) or bandpass (the seed's
    /// 1–32 Hz).
    #[arg(long, default_value = "wd")]
    pub weighting: String,
    /// Integrator step, s (default: the design's `[dynamic.integrator] step_s`, 0.001).
    #[arg(long)]
    pub step_s: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the trace (10 ms rows) to this file (.parquet or .csv).
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Write a plot of speed, acceleration and jerk to this file (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Arguments of `hevx drive-table`.
#[derive(clap::Args, Debug, Clone)]
pub struct DriveTableArgs {
    /// Design file (TOML), with an optional `[dynamic]` section.
    #[arg(long)]
    pub design: PathBuf,
    /// Energy management: engine-only or rules.
    #[arg(long, default_value = "rules")]
    pub controller: crate::control::ControllerKind,
    /// Frequency weighting of RMS, VDV and MTVV: bandpass (the seed's 1–32 Hz, as its
    /// Table 5.2) or wd (ISO 2631-1).
    #[arg(long, default_value = "bandpass")]
    pub weighting: String,
    /// Integrator step, s (default 0.001).
    #[arg(long)]
    pub step_s: Option<f64>,
    /// Print the table and the resonances as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the table to this file (.parquet or .csv).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn weighting(s: &str) -> Result<Weighting> {
    Weighting::parse(s).ok_or_else(|| crate::HevxError::Unknown {
        what: "weighting",
        name: s.into(),
        known: "wd, bandpass".into(),
    })
}

fn params_with_step(mut p: DynamicParams, step: Option<f64>) -> Result<DynamicParams> {
    if let Some(h) = step {
        p.integrator.step_s = h;
    }
    p.validate()?;
    Ok(p)
}

/// The limits of the design file's `[dynamic.limits]` overridden by `--limit` arguments.
pub fn parse_limits(base: &RateLimits, args: &[String]) -> Result<RateLimits> {
    let mut l = base.clone();
    for a in args {
        l.parse_assignment(a)?;
    }
    Ok(l)
}

/// `hevx drive`.
pub fn run(args: DriveArgs) -> Result<()> {
    let (design, params) = read_design(&args.design)?;
    let params = params_with_step(params, args.step_s)?;
    let limits = parse_limits(&params.limits, &args.limits)?;
    let w = weighting(&args.weighting)?;
    let scenario = match (&args.manoeuvre, &args.cycle) {
        (Some(m), None) => Scenario::manoeuvre(m)?,
        (None, Some(c)) => Scenario::cycle(cycle::resolve(c)?),
        _ => {
            return Err(usage(
                "--manoeuvre, --cycle",
                format!(
                    "give exactly one of --manoeuvre ({}) or --cycle NAME",
                    MANOEUVRES.join(", ")
                ),
            ))
        }
    };
    if let Some(path) = &args.trace {
        Format::from_path(path)?;
    }
    if let Some(path) = &args.plot {
        crate::io::plot::Format::from_path(path, "--plot")?;
        crate::io::plot::check_folder(path, "--plot")?;
    }
    let opts = DriveOptions {
        controller: args.controller,
        limits,
        weighting: w,
        keep_trace: args.trace.is_some() || args.plot.is_some(),
        ..DriveOptions::default()
    };
    let (result, costate) = if args.controller == crate::control::ControllerKind::Ecms {
        let opt = crate::control::OptimalParams::default();
        let (r, c) = crate::dynamic::ecms::drive_ecms(&design, &params, &scenario, &opts, &opt)?;
        (r, Some(c))
    } else {
        (drive(&design, &params, &scenario, &opts)?, None)
    };
    if let Some(path) = &args.trace {
        write_table(&trace_table(&result.trace), path)
            .with_context(|| format!("writing the trace to {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        trace_plot(&result.trace, &result.summary)
            .write(path)
            .with_context(|| format!("writing the plot to {}", path.display()))?;
    }
    if args.json {
        let mut out = serde_json::to_value(&result.summary)?;
        if let Some(c) = &costate {
            out["costate"] = serde_json::to_value(c)?;
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_summary(&result.summary);
        if let Some(c) = &costate {
            print_costate(c);
        }
    }
    Ok(())
}

/// How `ecms` found its co-state.
fn print_costate(c: &crate::dynamic::ecms::CostateReport) {
    println!(
        "co-state                {:.6} kg applied; {:.6} kg from the quasi-static shooting ({})",
        c.lambda,
        c.lambda_quasi_static,
        if c.quasi_static_converged {
            "converged"
        } else {
            "not converged"
        }
    );
    println!(
        "charge-sustaining       {} (|ΔSOC| ≤ {}) after {} dynamic run{}{}",
        if c.charge_sustaining { "yes" } else { "no" },
        c.soc_tolerance,
        c.runs,
        if c.runs == 1 { "" } else { "s" },
        if c.adapted {
            ", the co-state adapted"
        } else {
            ", the quasi-static co-state as it is"
        }
    );
}

/// Speed, acceleration and jerk against time, stacked.
pub fn trace_plot(rows: &[DynTraceRow], s: &DriveSummary) -> Figure {
    let series = |name: &str, g: fn(&DynTraceRow) -> f64| Series {
        name: name.to_string(),
        points: rows.iter().map(|r| (r.time_s, g(r))).collect(),
    };
    let title = format!(
        "{} — {} ({}, limits {})",
        s.design, s.scenario, s.controller, s.limits
    );
    let speed = line_panel(
        &[
            series("speed command, mph", |r| mps_to_mph(r.speed_cmd_mps)),
            series("speed, mph", |r| mps_to_mph(r.speed_mps)),
        ],
        &title,
        "time, s",
        "speed, mph",
    );
    let accel = line_panel(
        &[
            series("acceleration, m/s²", |r| r.accel_m_s2),
            series("Wd-weighted, m/s²", |r| r.accel_wd_m_s2),
        ],
        "vehicle acceleration",
        "time, s",
        "acceleration, m/s²",
    );
    let jerk = line_panel(
        &[series("jerk (10 ms difference), m/s³", |r| r.jerk_m_s3)],
        "vehicle jerk",
        "time, s",
        "jerk, m/s³",
    );
    Figure::new(900, vec![(speed, 320), (accel, 300), (jerk, 300)])
}

fn opt(x: Option<f64>, unit: &str) -> String {
    x.map_or("-".to_string(), |v| format!("{v:.3} {unit}"))
}

fn print_summary(s: &DriveSummary) {
    println!("design                  {}", s.design);
    println!("scenario                {}", s.scenario);
    println!("controller              {}", s.controller);
    println!("rate limits             {}", s.limits);
    println!("integrator step         {} s (RK4)", s.step_s);
    println!("distance                {:.1} m", s.distance_m);
    println!(
        "fuel                    {:.4} kg ({:.4} L)",
        s.fuel_kg, s.fuel_l
    );
    println!("fuel economy            {}", opt(s.mpg, "mpg"));
    println!(
        "SOC                     {:.4} -> {:.4}",
        s.soc_initial, s.soc_final
    );
    println!(
        "SOC-corrected economy   {}",
        opt(s.mpg_soc_corrected, "mpg")
    );
    println!("engine starts           {}", s.engine_starts);
    println!(
        "speed error             rms {:.3} m/s, max {:.3} m/s",
        s.speed_error_rms_mps, s.speed_error_max_mps
    );
    println!("0-60 mph                {}", opt(s.accel_0_60_s, "s"));
    println!("30-50 mph               {}", opt(s.accel_30_50_s, "s"));
    println!("50-70 mph               {}", opt(s.accel_50_70_s, "s"));
    println!("top speed               {:.2} mph", s.top_speed_mph);
    println!(
        "stopping distance       {}",
        opt(s.stopping_distance_m, "m")
    );
    println!("60-0 mph distance       {}", opt(s.stopping_60_0_m, "m"));
    println!(
        "gradeability at 55 mph  {}",
        opt(s.gradeability_55mph_pct, "%")
    );
    println!(
        "peak accel / decel      {:.3} / {:.3} m/s² ({:.3} / {:.3} g)",
        s.accel_peak_m_s2, s.decel_peak_m_s2, s.accel_peak_g, s.decel_peak_g
    );
    println!(
        "jerk max / min          {:.2} m/s³ at {:.2} s / {:.2} m/s³ at {:.2} s",
        s.jerk_max_m_s3, s.jerk_max_time_s, s.jerk_min_m_s3, s.jerk_min_time_s
    );
    let spikes: Vec<String> = s
        .jerk_spikes
        .iter()
        .map(|j| format!("{:.2}s:{:+.1}", j.time_s, j.jerk_m_s3))
        .collect();
    println!("jerk spikes (m/s³)      {}", spikes.join(" "));
    for (name, v) in [("Wd", &s.wd), ("1-32 Hz", &s.band_pass)] {
        println!(
            "{name:<8} RMS {:.4} m/s², VDV {:.3} m/s^1.75 ({:.2} for 8 h), MTVV {:.3} m/s² at {:.1} s",
            v.rms_m_s2, v.vdv_m_s1_75, v.vdv_8h_m_s1_75, v.mtvv_m_s2, v.mtvv_time_s
        );
    }
    println!("unweighted RMS          {:.4} m/s²", s.unweighted_rms_m_s2);
    if let Some(t) = &s.tip_in {
        println!(
            "tip-in at {:.1} s         delay {:.3} s, rise {:.3} m/s², overshoot {:.1} %, sag {:.1} %",
            t.time_s, t.delay_s, t.accel_rise_m_s2, t.overshoot_pct, t.sag_pct
        );
    }
    if let (Some(t), Some(v), Some(r)) = (s.isa_cut_time_s, s.isa_cut_speed_mps, s.isa_cut_ratio) {
        println!(
            "ISA cut                 at {t:.2} s, {:.1} mph, CVT ratio {r:.3}",
            mps_to_mph(v)
        );
    }
}

/// `hevx drive-table`: seed Table 5.2 for the design (hard acceleration/deceleration with each
/// rate limit in turn and the seed's Table 5.3 combination), and the driveline resonances beside
/// seed Table B.2.
pub fn run_table(args: DriveTableArgs) -> Result<()> {
    let (design, params) = read_design(&args.design)?;
    let params = params_with_step(params, args.step_s)?;
    let w = weighting(&args.weighting)?;
    if let Some(path) = &args.out {
        Format::from_path(path)?;
    }
    let rows = rate_limit_table(&design, &params, args.controller, w)?;
    let v = DynVehicle::new(&design, &params);
    let omega = 2000.0 * crate::units::RADPS_PER_RPM;
    let mut res = Vec::new();
    for (tc, seed) in [
        (TcMode::Locked, SEED_TABLE_B2[0]),
        (TcMode::Open, SEED_TABLE_B2[1]),
    ] {
        let sweep =
            resonance_sweep(&v, tc, 18, omega).map_err(|e| crate::HevxError::Parameter {
                key: "dynamic".into(),
                value: format!("{tc:?} at 2000 rev/min"),
                message: format!("the driveline's linearisation cannot be used: {e}"),
            })?;
        res.push((tc, resonance_range(&sweep), seed, sweep));
    }
    if let Some(path) = &args.out {
        write_table(&table_table(&rows), path)
            .with_context(|| format!("writing the table to {}", path.display()))?;
    }
    if args.json {
        let resonances: Vec<serde_json::Value> = res
            .iter()
            .map(|(tc, range, seed, sweep)| {
                serde_json::json!({
                    "tc_mode": tc,
                    "min_hz": range.map(|r| r.0),
                    "max_hz": range.map(|r| r.1),
                    "seed_min_hz": seed.0,
                    "seed_max_hz": seed.1,
                    "sweep": sweep,
                })
            })
            .collect();
        let out = serde_json::json!({
            "table_5_2": table_rows(&rows),
            "resonances": resonances,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "Table 5.2 for {} (hard acceleration/deceleration, {}; seed values in brackets)",
        design.label(),
        args.controller
    );
    println!(
        "{:<22} {:>15} {:>15} {:>17} {:>17} {:>21} {:>15} {:>15} {:>17} {:>15}",
        "row",
        "mpg",
        "0-60 mph s",
        "top speed mph",
        "braking dist m",
        "peak acc/dec m/s²",
        "MTVV m/s²",
        "VDV m/s^1.75",
        "RMS m/s²",
        "jerk max/min"
    );
    for r in table_rows(&rows) {
        let seed = |x: Option<f64>, p: usize| x.map_or(String::new(), |v| format!(" [{v:.p$}]"));
        let cell = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |v| format!("{v:.p$}"));
        println!(
            "{:<22} {:>15} {:>15} {:>17} {:>17} {:>21} {:>15} {:>15} {:>17} {:>15}",
            r.row,
            format!(
                "{}{}",
                cell(r.mpg, 2),
                r.seed_fuel_economy
                    .map_or(String::new(), |t| format!(" [{t}]"))
            ),
            format!(
                "{}{}",
                cell(r.accel_0_60_s, 2),
                seed(r.seed_accel_0_60_s, 2)
            ),
            format!("{:.2}{}", r.top_speed_mph, seed(r.seed_top_speed_mph, 2)),
            format!(
                "{}{}",
                cell(r.stopping_distance_m, 1),
                seed(r.seed_stopping_distance_m, 1)
            ),
            format!("{:.2}/{:.2}", r.accel_peak_m_s2, r.decel_peak_m_s2)
                + &r.seed_accel_peak_m_s2
                    .zip(r.seed_decel_peak_m_s2)
                    .map_or(String::new(), |(a, d)| format!(" [{a:.2}/{d:.2}]")),
            format!("{:.3}", r.mtvv_m_s2),
            format!("{:.3}{}", r.vdv_m_s1_75, seed(r.seed_vdv_m_s1_75, 2)),
            format!("{:.4}{}", r.rms_m_s2, seed(r.seed_rms_m_s2, 3)),
            format!("{:.1}/{:.1}", r.jerk_max_m_s3, r.jerk_min_m_s3),
        );
    }
    println!();
    println!(
        "Driveline resonances (linearised, CVT ratio swept; locked: cruise, crankshaft at \
         2000 rev/min; open: launch, pump at 2000 rev/min, speed ratio 0.5)"
    );
    for (tc, range, seed, _) in &res {
        let name = if *tc == TcMode::Locked {
            "TC locked"
        } else {
            "TC open"
        };
        match range {
            Some((lo, hi)) => println!(
                "{name:<10} {lo:.2} – {hi:.2} Hz   (seed Table B.2: {:.2} – {:.2} Hz)",
                seed.0, seed.1
            ),
            None => println!("{name:<10} no oscillatory mode"),
        }
    }
    Ok(())
}
