//! `segforce run [SCENARIO.toml] -o RUN_DIR` and `segforce run --resume RUN_DIR`.

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use segforce_analysis::RunDir;
use segforce_run::{self as runner, Outcome, Progress, RunControl};
use segforce_scenario::Scenario;
use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// The built-in default scenario (R = 2 controlled-velocity flow, reduced domain).
const DEFAULT_SCENARIO: &str = include_str!("../../../scenarios/default.toml");

#[derive(Args)]
pub struct RunArgs {
    /// Scenario file (TOML, `version = 1`); without it, the built-in default runs.
    scenario: Option<PathBuf>,
    /// Run directory to create [default: runs/<scenario name>, or runs/<scenario name>-N
    /// when that already holds a run].
    #[arg(short, long, value_name = "RUN_DIR")]
    output: Option<PathBuf>,
    /// Continue the run in RUN_DIR from its last checkpoint.
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["scenario", "output", "quick"])]
    resume: Option<PathBuf>,
    /// Smoke run: a small domain and short phases (the scenario otherwise unchanged).
    #[arg(long)]
    quick: bool,
    /// Set a scenario key, as the file would (`--set flow.overburden_pressure=2500`,
    /// `--set seed=3`); repeatable, applied in order, checked as the file is.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = key_value, conflicts_with = "resume")]
    overrides: Vec<(String, String)>,
    /// Worker threads [default: the scenario's, else all cores].
    #[arg(long, value_parser = crate::thread_count)]
    threads: Option<usize>,
    /// Write a checkpoint and stop once this step is reached (tests, a run in pieces).
    #[arg(long, value_name = "STEP")]
    stop_at_step: Option<u64>,
    /// Write a checkpoint and stop after this many seconds of wall-clock time: ahead of a
    /// cluster's time limit (exit status 3; `--resume` continues).
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    max_wall_time: Option<f64>,
    /// A progress line (simulated time, steps/s, ETA) in the run's log this often
    /// [default: every 60 s when stderr is not a terminal, else none].
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    log_progress: Option<f64>,
    #[command(flatten)]
    limits: crate::limits::LimitArgs,
}

pub fn run(args: RunArgs) -> Result<Ended> {
    // The wall-time limit counts from here: building the bed or reading a checkpoint is
    // part of a job's time.
    let launched = Instant::now();
    // Ctrl-C, a cluster's time limit or `scancel` (SIGTERM), or SIGUSR1 (what a job script
    // sends ahead of its limit): checkpoint and stop. Installed first, so that a signal while
    // the bed is built stops the run at its first step with a checkpoint, instead of leaving
    // a directory without one. A second signal while the checkpoint is written only sets
    // the flag again: losing the checkpoint is worse.
    // The scenario file is read before: Ctrl-C still ends a read that blocks (a FIFO, a
    // device given by mistake), which has written nothing.
    let scenario_text = match (&args.resume, &args.scenario) {
        (None, Some(path)) => Some(
            segforce_scenario::read_input(path)
                .with_context(|| format!("reading {}", path.display()))?,
        ),
        _ => None,
    };
    let interrupt = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM, SIGUSR1] {
        signal_hook::flag::register(signal, Arc::clone(&interrupt))
            .with_context(|| format!("installing the handler of signal {signal}"))?;
    }
    let (scenario, run_dir, mut system, mut state, _lock) = match &args.resume {
        Some(dir) => {
            let (scenario, run, system, state, lock) =
                runner::resume(dir, &args.limits.limits())
                    .with_context(|| format!("resuming {}", dir.display()))?;
            eprintln!(
                "resuming {} at t = {:.4} s (step {})",
                dir.display(),
                system.time(),
                system.step
            );
            (scenario, run, system, state, lock)
        }
        None => {
            let (text, name) = match (&args.scenario, scenario_text) {
                (Some(path), Some(text)) => (
                    text,
                    path.file_stem()
                        .map_or("run".into(), |s| s.to_string_lossy().into_owned()),
                ),
                _ => (DEFAULT_SCENARIO.to_string(), "default".to_string()),
            };
            let mut source = args
                .scenario
                .as_ref()
                .map_or("the built-in scenario".into(), |p| p.display().to_string());
            let mut text = text;
            for (key, value) in &args.overrides {
                text = segforce_scenario::with_override(&text, key, value).with_context(|| {
                    format!(
                        "--set {}={}",
                        segforce_scenario::shortened(key),
                        segforce_scenario::shortened(value)
                    )
                })?;
            }
            if !args.overrides.is_empty() {
                let set: Vec<String> = args
                    .overrides
                    .iter()
                    .map(|(k, v)| segforce_scenario::shortened(&format!("{k}={v}")))
                    .collect();
                source = format!("{source} with --set {}", set.join(" "));
            }
            // With --set the text is no longer the file's: its lines mean nothing to the user.
            let parse = if args.overrides.is_empty() {
                segforce_scenario::parse
            } else {
                segforce_scenario::parse_generated
            };
            let mut scenario: Scenario = parse(&text).with_context(|| source.clone())?;
            if args.quick {
                scenario = scenario.quick();
            }
            let dir = args
                .output
                .clone()
                .unwrap_or_else(|| fresh_run_dir(&PathBuf::from("runs").join(name)));
            let (run, system, state, lock) =
                runner::start(&scenario, &dir, &args.limits.limits()).context(source)?;
            let target = scenario.time.target_error.map_or(String::new(), |e| {
                format!(
                    " (up to {:.2} s to reach F_seg ± {e:.2e} N)",
                    state.max_end_step as f64 * scenario.time.time_step
                )
            });
            eprintln!(
                "{} flow, R = {}: {} particles, {:.2} s simulated{target} in {}",
                scenario.flow.name(),
                scenario.intruder.size_ratio,
                system.particles.len(),
                state.end_step as f64 * scenario.time.time_step,
                dir.display()
            );
            (scenario, run, system, state, lock)
        }
    };
    let threads = crate::worker_threads(args.threads.or(scenario.engine.threads));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    // Neither changes a number (results are bitwise the same): they say what ran it.
    runner::log(
        &run_dir,
        &format!(
            "engine: {threads} thread(s), the {} contact kernel",
            segforce_engine::selected_kernel()
        ),
    )?;

    let bar = ProgressBar::new(state.end_step);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {msg} ETA {eta}")
            .expect("valid template"),
    );
    bar.set_position(system.step);
    let (start_step, started) = (system.step, Instant::now());
    let deadline = args
        .max_wall_time
        .map(|s| launched + std::time::Duration::from_secs_f64(s));
    // Without a terminal (a batch job) the bar shows nothing: the log gets a line instead.
    let log_every = (!std::io::stderr().is_terminal())
        .then(|| args.log_progress.unwrap_or(60.0))
        .or(args.log_progress);
    let mut last_logged = started;
    let mut progress = |p: Progress| {
        let elapsed = started.elapsed().as_secs_f64().max(1e-9);
        let rate = (p.step - start_step) as f64 / elapsed;
        // A run to a target error moves its end on.
        bar.set_length(p.end_step);
        bar.set_position(p.step);
        bar.set_message(format!(
            "{} t = {:.3} s, {:.0} steps/s",
            p.phase, p.time, rate
        ));
        if log_every.is_some_and(|every| last_logged.elapsed().as_secs_f64() >= every) {
            last_logged = Instant::now();
            let eta = (p.end_step - p.step) as f64 / rate;
            // Progress is a convenience: a log that cannot be written stops nothing here
            // (the run's own log lines report it).
            let _ = runner::log(
                &run_dir,
                &format!(
                    "progress: {} t = {:.4} s, step {} of {}, {rate:.0} steps/s, ETA {eta:.0} s",
                    p.phase, p.time, p.step, p.end_step
                ),
            );
        }
    };
    let outcome = pool.install(|| {
        runner::run(
            &scenario,
            &run_dir,
            &mut system,
            &mut state,
            RunControl {
                interrupt: &interrupt,
                stop_at_step: args.stop_at_step,
                deadline,
                progress: &mut progress,
            },
        )
    });
    bar.finish_and_clear();
    match outcome? {
        Outcome::Stopped { step } => {
            eprintln!(
                "stopped at step {step}; checkpoint in {}. Continue with: segforce run --resume {}",
                runner::checkpoint_path(run_dir.root()).display(),
                run_dir.root().display()
            );
            Ok(Ended::Stopped)
        }
        Outcome::Finished(summary) => {
            print_result(&summary, &run_dir);
            Ok(Ended::Finished)
        }
    }
}

/// How `segforce run` ended without an error.
pub enum Ended {
    Finished,
    /// Stopped on request with a checkpoint written: resumable (exit status 3).
    Stopped,
}

/// `base`, or `base-2`, `base-3`, ... : the first that is missing or empty (without -o, a
/// second `segforce run` must not fail on the first one's directory).
fn fresh_run_dir(base: &std::path::Path) -> PathBuf {
    (1..)
        .map(|k| {
            if k == 1 {
                base.to_path_buf()
            } else {
                PathBuf::from(format!("{}-{k}", base.display()))
            }
        })
        .find(|d| runner::is_free(d))
        .expect("a free name")
}

fn print_result(summary: &segforce_analysis::Summary, run: &RunDir) {
    print!("{}", crate::analyze::report(summary, run));
}

/// A wall-clock limit in seconds: positive and finite.
pub(crate) fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s > 0.0 && s.is_finite() && s < 1e9 => Ok(s),
        Ok(s) => Err(format!("{s} s: must be positive and below 1e9 s")),
        Err(e) => Err(format!("{text}: {e}")),
    }
}

/// `KEY=VALUE` of `--set`.
fn key_value(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((key, value)) if !key.trim().is_empty() => {
            Ok((key.trim().to_string(), value.trim().to_string()))
        }
        _ => Err(format!(
            "`{}` is not KEY=VALUE (e.g. flow.overburden_pressure=2500)",
            segforce_scenario::shortened(text)
        )),
    }
}
