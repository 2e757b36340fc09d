//! The `hevx` command line: parses the arguments and runs [`hevx::cli::run`], printing an error
//! with its causes and exiting non-zero.

use std::process::ExitCode;

use clap::Parser;

use hevx::cli::{run, Cli};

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
        Err(e) if hevx::error::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", hevx::error::chain_message(&e));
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
