//! `hevx sweep`: a design-space sweep file run into Parquet parts, resumable and shardable.

use std::path::PathBuf;

use crate::error::{usage, Result};

use crate::eval::Backend;
use std::process::ExitCode;

use super::EXIT_INTERRUPTED;

#[allow(clippy::too_many_arguments)]
pub fn cmd_sweep(
    file: &std::path::Path,
    backend: Backend,
    fallback_adapter: bool,
    out: Option<PathBuf>,
    (shard, shard_count): (Option<String>, Option<usize>),
    resume: bool,
    limit: Option<usize>,
    json: bool,
) -> Result<ExitCode> {
    let sweep = crate::sweep::Sweep::from_file(file)?;
    let shard = match shard.as_deref() {
        Some(s) => crate::sweep::Shard::parse(s, shard_count)?,
        None if shard_count.is_some() => {
            return Err(usage("--shard-count", "only with --shard auto"))
        }
        None => crate::sweep::Shard::WHOLE,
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
    if let Some(d) = &sweep.driveability {
        let names: Vec<&str> = d.manoeuvres.iter().map(|(n, _)| n.as_str()).collect();
        eprintln!(
            "driveability: {} in the dynamic model, controller {}, step {} s",
            names.join(", "),
            d.controller,
            d.params.integrator.step_s
        );
    }
    let opts = crate::sweep::RunOptions {
        backend,
        choice: crate::gpu::device::AdapterChoice::from_env(fallback_adapter),
        out,
        shard,
        resume,
        limit,
        stop,
    };
    let s = crate::sweep::run_sweep(&sweep, &opts)?;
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
