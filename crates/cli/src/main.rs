//! `segforce`: the command-line front end. Each subcommand lives in its own module; this file
//! only dispatches and turns errors into one line on stderr.
//!
//! Exit codes: 0 on success; 2 on any error (bad input, unreadable or unwritable files), the
//! same code clap uses for usage errors, so a script needs to check only one; 3 for a run
//! stopped on request (a signal or `--stop-at-step`) with its checkpoint written, which
//! `segforce run --resume` continues.

use std::io;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod analyze;
mod bench;
mod limits;
mod plot;
mod predict;
mod run;

/// Segregation forces in dense granular flows (Jing, Ottino, Lueptow & Umbanhowar, JFM 2021).
#[derive(Parser)]
#[command(name = "segforce", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (or the built-in default) and measure the segregation force.
    Run(run::RunArgs),
    Predict(predict::PredictArgs),
    /// Throughput of the engine on the study's sheared bed (particle-steps per second).
    Bench(bench::BenchArgs),
    /// Segregation force, its error, the local flow and the model's prediction from a run
    /// directory's saved tables.
    Analyze(analyze::AnalyzeArgs),
}

/// Exit status of a run stopped on request, resumable.
const STOPPED: u8 = 3;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Run(args) => run::run(args).map(|ended| match ended {
            run::Ended::Finished => ExitCode::SUCCESS,
            run::Ended::Stopped => ExitCode::from(STOPPED),
        }),
        Command::Predict(args) => predict::run(args).map(|()| ExitCode::SUCCESS),
        Command::Bench(args) => bench::run(args).map(|()| ExitCode::SUCCESS),
        Command::Analyze(args) => analyze::run(args).map(|()| ExitCode::SUCCESS),
    };
    match outcome {
        Ok(code) => code,
        // A reader that stops early (`| head`) is not a failure of ours.
        Err(error) if is_broken_pipe(&error) => ExitCode::SUCCESS,
        Err(error) => {
            // `{:#}` joins the context chain with ": ", keeping the message on one line.
            eprintln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}

/// Worker threads for `requested` (all cores without): more threads than cores only slow
/// the passes down, so a larger request is capped at the cores, with a note.
pub(crate) fn worker_threads(requested: Option<usize>) -> anyhow::Result<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match requested {
        Some(0) => anyhow::bail!("--threads must be at least 1"),
        Some(n) if n > cores => {
            eprintln!("note: {n} threads asked for, {cores} cores here: using {cores}");
            Ok(cores)
        }
        Some(n) => Ok(n),
        None => Ok(cores),
    }
}

fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error
        .downcast_ref::<io::Error>()
        .is_some_and(|error| error.kind() == io::ErrorKind::BrokenPipe)
}
