//! `segforce campaign run FILE [-j N]` and `segforce campaign collect DIR`: many runs of one
//! base scenario on this machine, each its own `segforce run` in its own run directory.

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use segforce_campaign::{collect, Campaign, CaseState, COLLECTED};
use signal_hook::consts::{SIGINT, SIGTERM};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Args)]
pub struct CampaignArgs {
    #[command(subcommand)]
    command: CampaignCommand,
}

#[derive(Subcommand)]
enum CampaignCommand {
    /// Run every case not yet finished (resuming those stopped part-way), N at a time.
    Run {
        /// The campaign file (TOML).
        file: PathBuf,
        /// The campaign's directory, one run directory per case [default: runs/<file name>].
        #[arg(short, long, value_name = "DIR")]
        output: Option<PathBuf>,
        /// Cases at once; the cores are split among them.
        #[arg(short, long, default_value_t = 1, value_parser = crate::thread_count)]
        jobs: usize,
    },
    /// Gather every finished case into one table, `results.{csv,parquet}` in DIR.
    Collect {
        /// The campaign's directory.
        dir: PathBuf,
    },
}

/// Returns whether every case finished.
pub fn run(args: CampaignArgs) -> Result<bool> {
    match args.command {
        CampaignCommand::Run { file, output, jobs } => {
            let campaign = Campaign::load(&file)?;
            let dir = output.unwrap_or_else(|| {
                PathBuf::from("runs").join(file.file_stem().unwrap_or_default())
            });
            run_cases(&campaign, &dir, jobs)
        }
        CampaignCommand::Collect { dir } => {
            let (rows, left_out) = collect(&dir)?;
            println!(
                "{rows} rows in {}",
                dir.join(format!("{COLLECTED}.{{csv,parquet}}")).display()
            );
            if !left_out.is_empty() {
                println!("not finished, left out: {}", left_out.join(", "));
            }
            Ok(true)
        }
    }
}

/// A case being run: its child process and its name.
struct Running {
    case: usize,
    child: Child,
}

fn run_cases(campaign: &Campaign, dir: &Path, jobs: usize) -> Result<bool> {
    campaign.write_cases(dir)?;
    let scenarios = dir.join("scenarios");
    std::fs::create_dir_all(&scenarios)
        .with_context(|| format!("creating {}", scenarios.display()))?;
    // Ctrl-C or a cluster's SIGTERM reaches the cases too (they checkpoint and stop): start
    // no more, wait for those running.
    let interrupt = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&interrupt))
            .with_context(|| format!("installing the handler of signal {signal}"))?;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = (cores / jobs).max(1);
    let exe = std::env::current_exe().context("finding the segforce executable")?;
    let total = campaign.cases.len();
    let mut queue: Vec<usize> = Vec::new();
    let mut done = 0;
    for (k, case) in campaign.cases.iter().enumerate() {
        match case.state(dir) {
            CaseState::Done => done += 1,
            _ => queue.push(k),
        }
    }
    queue.reverse();
    eprintln!(
        "campaign of {total} cases in {}: {done} done, {} to run, {jobs} at a time on {threads} \
         thread(s) each",
        dir.display(),
        queue.len()
    );
    let started = Instant::now();
    let (mut running, mut failed, mut stopped) = (Vec::<Running>::new(), Vec::new(), 0);
    let finished_before = done;
    loop {
        while running.len() < jobs && !interrupt.load(Ordering::Relaxed) {
            let Some(k) = queue.pop() else { break };
            let case = &campaign.cases[k];
            let scenario = scenarios.join(format!("{}.toml", case.name));
            let run_dir = case.dir(dir);
            let mut command = Command::new(&exe);
            command.arg("run");
            if case.state(dir) == CaseState::Resumable {
                command.arg("--resume").arg(&run_dir);
            } else {
                segforce_samplers::write_atomically(&scenario, case.scenario.as_bytes())?;
                command.arg(&scenario).arg("-o").arg(&run_dir);
            }
            // Into a file, not a pipe: a pipe nobody reads until the case ends could fill
            // and stall it.
            let stderr_path = scenarios.join(format!("{}.stderr", case.name));
            let stderr = std::fs::File::create(&stderr_path)
                .with_context(|| format!("creating {}", stderr_path.display()))?;
            let child = command
                .args(["--threads", &threads.to_string()])
                .stdout(Stdio::null())
                .stderr(stderr)
                .spawn()
                .with_context(|| format!("starting case `{}`", case.name))?;
            running.push(Running { case: k, child });
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
        let mut still = Vec::new();
        for mut r in running {
            match r.child.try_wait()? {
                None => still.push(r),
                Some(status) => {
                    let name = &campaign.cases[r.case].name;
                    let stderr = std::fs::read_to_string(scenarios.join(format!("{name}.stderr")))
                        .unwrap_or_default();
                    match status.code() {
                        Some(0) => done += 1,
                        Some(3) => {
                            stopped += 1;
                            eprintln!("case `{name}`: stopped, resumable (rerun the campaign)");
                        }
                        _ => {
                            let last = last_line(&case_log(dir, name)).or_else(|| {
                                stderr
                                    .lines()
                                    .rev()
                                    .find(|l| !l.trim().is_empty())
                                    .map(str::to_string)
                            });
                            eprintln!(
                                "case `{name}` FAILED: {}",
                                last.unwrap_or_else(|| format!("{status}"))
                            );
                            failed.push(name.clone());
                        }
                    }
                    let ran = done - finished_before;
                    let eta = (ran > 0).then(|| {
                        let per_case = started.elapsed().as_secs_f64() / ran as f64;
                        per_case * (queue.len() + still.len()) as f64 / jobs as f64
                    });
                    eprintln!(
                        "{done}/{total} done, {} running, {} failed{}",
                        still.len(),
                        failed.len(),
                        eta.map_or(String::new(), |s| format!(", ETA {:.0} s", s))
                    );
                }
            }
        }
        running = still;
    }
    if !failed.is_empty() {
        eprintln!("failed: {}", failed.join(", "));
    }
    if stopped > 0 || !queue.is_empty() {
        eprintln!(
            "{} case(s) not finished: rerun `segforce campaign run` to resume them",
            stopped + queue.len()
        );
    }
    Ok(failed.is_empty() && stopped == 0 && queue.is_empty())
}

fn case_log(dir: &Path, name: &str) -> PathBuf {
    dir.join(name).join("log.txt")
}

fn last_line(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .rev()
        .find(|l| !l.trim().is_empty() && !l.starts_with("progress:"))
        .map(str::to_string)
}
