//! `segforce`: the command-line front end. Each subcommand lives in its own module; this file
//! only dispatches and turns errors into one line on stderr.
//!
//! Exit codes: 0 on success; 2 on any error (bad input, unreadable or unwritable files), the
//! same code clap uses for usage errors, so a script needs to check only one; 3 for a run
//! stopped on request (a signal or `--stop-at-step`) with its checkpoint written, which
//! `segforce run --resume` continues; 4 for a campaign some of whose cases failed or stopped
//! (the others ran).

use std::io;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod analyze;
mod bench;
mod campaign;
mod fit;
mod limits;
mod plot;
mod predict;
mod run;
mod validate;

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
    // A negative number is a (bad) value, not an unknown flag: its check names it.
    #[command(allow_negative_numbers = true)]
    Run(run::RunArgs),
    #[command(allow_negative_numbers = true)]
    Predict(predict::PredictArgs),
    /// Throughput of the engine on the study's sheared bed (particle-steps per second).
    #[command(allow_negative_numbers = true)]
    Bench(bench::BenchArgs),
    /// Segregation force, its error, the local flow and the model's prediction from a run
    /// directory's saved tables.
    #[command(allow_negative_numbers = true)]
    Analyze(analyze::AnalyzeArgs),
    /// Many runs of one base scenario, the keys to vary in a campaign file: run them here
    /// N at a time or on a Slurm cluster, follow them, and gather one table.
    #[command(allow_negative_numbers = true)]
    Campaign(campaign::CampaignArgs),
    /// The paper's fits of a campaign's table: f_k (fig. 4b), f_g (fig. 5b), both per size
    /// ratio, their forms across R (fig. 8), predicted against measured (fig. 6a).
    Fit(fit::FitArgs),
    /// The paper's figures as PNG and SVG: a run's depth profiles and F_seg(t), or a
    /// campaign table's figs. 4b, 5b, 6a, 8, 10 and μ(I); beside each, the CSV it plots.
    Plot(plot::PlotArgs),
    /// The study's headline numbers again from segforce's own runs (campaigns/validation/):
    /// runs what is not done, collects, fits, and writes validation/results.json and
    /// VALIDATION.md; resumable, as any campaign.
    #[command(allow_negative_numbers = true)]
    Validate(validate::ValidateArgs),
    /// Print the completion script of SHELL (bash, zsh, fish, elvish, powershell): e.g.
    /// `segforce completions bash > ~/.local/share/bash-completion/completions/segforce`.
    Completions { shell: clap_complete::Shell },
}

/// Exit status of a run stopped on request, resumable.
const STOPPED: u8 = 3;
/// Exit status of a campaign some of whose cases failed or were stopped.
pub(crate) const FAILED_CASES: u8 = 4;

fn main() -> ExitCode {
    // A file-size limit (`ulimit -f`, a quota) then fails the write, which stops the run with
    // its last checkpoint and the file named, instead of killing the process mid-write.
    // SAFETY: setting a signal's disposition to "ignore" at start-up, before any thread.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => return usage_error(error),
    };
    let outcome = match cli.command {
        Command::Run(args) => run::run(args).map(|ended| match ended {
            run::Ended::Finished => ExitCode::SUCCESS,
            run::Ended::Stopped => ExitCode::from(STOPPED),
        }),
        Command::Predict(args) => predict::run(args).map(|()| ExitCode::SUCCESS),
        Command::Bench(args) => bench::run(args).map(|()| ExitCode::SUCCESS),
        Command::Analyze(args) => analyze::run(args).map(|()| ExitCode::SUCCESS),
        Command::Campaign(args) => campaign::run(args),
        Command::Fit(args) => fit::run(args).map(|()| ExitCode::SUCCESS),
        Command::Plot(args) => plot::run(args).map(|()| ExitCode::SUCCESS),
        Command::Validate(args) => validate::run(args).map(|()| ExitCode::SUCCESS),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "segforce",
                &mut std::io::stdout(),
            );
            Ok(ExitCode::SUCCESS)
        }
    };
    match outcome {
        Ok(code) => code,
        // A reader that stops early (`| head`) is not a failure of ours.
        Err(error) if is_broken_pipe(&error) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {}", one_line(&error));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes joined by ": " on one line, leaving out a cause whose words the
/// message already holds (an error that quotes its own source).
fn one_line(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let cause = cause.to_string();
        if line.is_empty() {
            line = cause;
        } else if !line.contains(&cause) {
            line = format!("{line}: {cause}");
        }
    }
    line.replace('\n', " ")
}

/// Help and version as clap prints them; a usage error on one line (clap's message, its
/// tips, and which help to read) with exit status 2, like every other error.
fn usage_error(error: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match error.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => error.exit(),
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            eprintln!("error: a command is needed: run, predict, bench, analyze or campaign (see 'segforce --help')");
        }
        _ => {
            // clap's message runs up to a blank line, its lists indented below it; tips and
            // usage follow.
            let text = error.render().to_string();
            let message: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let tips: String = text
                .lines()
                .map(str::trim)
                .filter(|l| l.starts_with("tip:"))
                .map(|t| format!("; {t}"))
                .collect();
            let subcommand = std::env::args_os()
                .nth(1)
                .and_then(|a| a.into_string().ok())
                .filter(|a| {
                    ["run", "predict", "bench", "analyze", "campaign"].contains(&a.as_str())
                })
                .map_or(String::new(), |a| format!(" {a}"));
            eprintln!(
                "{}{tips} (see 'segforce{subcommand} --help')",
                message.join(" ")
            );
        }
    }
    ExitCode::from(2)
}

/// Worker threads for `requested` (all cores without): more threads than cores only slow
/// the passes down, so a larger request is capped at the cores, with a note.
pub(crate) fn worker_threads(requested: Option<usize>) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match requested {
        Some(n) if n > cores => {
            eprintln!("note: {n} threads asked for, {cores} cores here: using {cores}");
            cores
        }
        Some(n) => n,
        None => cores,
    }
}

/// `--threads N`: a whole number, at least 1.
pub(crate) fn thread_count(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("'{text}' is not a whole number of threads")),
    }
}

fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error
        .downcast_ref::<io::Error>()
        .is_some_and(|error| error.kind() == io::ErrorKind::BrokenPipe)
}
