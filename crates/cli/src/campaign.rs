//! `segforce campaign`: many runs of one base scenario, each its own `segforce run` in its
//! own run directory: run here N at a time (`run`), or on a Slurm cluster as a job array
//! (`submit`); where each case stands (`status`); one table of their results (`collect`).
//! `campaign case` runs one case: what both `run` and a Slurm array task start.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use segforce_campaign::slurm::{self, JobOptions, Submission, TaskState};
use segforce_campaign::{collect, read_cases, Campaign, Case, CaseState, CASE_FILES, COLLECTED};
use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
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
        #[command(flatten)]
        dir: CampaignDir,
        /// Cases at once; the cores are split among them.
        #[arg(short, long, default_value_t = 1, value_parser = crate::thread_count)]
        jobs: usize,
    },
    /// Submit every unfinished case to Slurm, one task of a job array each (cases queued
    /// or running from an earlier submit are left to it).
    Submit {
        /// The campaign file (TOML).
        file: PathBuf,
        #[command(flatten)]
        dir: CampaignDir,
        #[command(flatten)]
        slurm: SlurmArgs,
        /// Write the job script and its list of cases, but do not submit it.
        #[arg(long)]
        script_only: bool,
    },
    /// List the cases of a campaign file (each checked) with their size and the work they
    /// take, without running anything.
    Plan {
        /// The campaign file (TOML).
        file: PathBuf,
    },
    /// Each case's state: done, running, queued, stopped (resumable), failed, not started.
    Status {
        /// The campaign's directory.
        dir: PathBuf,
    },
    /// Run or resume one case of the campaign in DIR (what `run` and each Slurm task do).
    Case {
        /// The campaign's directory.
        dir: PathBuf,
        /// The case's name; or `--list FILE --index K`, its K-th line.
        #[arg(required_unless_present = "list")]
        name: Option<String>,
        /// A file of case names, one a line (a job array's).
        #[arg(long, requires = "index", conflicts_with = "name")]
        list: Option<PathBuf>,
        /// The line of `--list`, from 0 (the array task's index).
        #[arg(long)]
        index: Option<usize>,
        /// Worker threads.
        #[arg(long, value_parser = crate::thread_count)]
        threads: Option<usize>,
        /// Stop at a checkpoint after this many seconds (ahead of a time limit).
        #[arg(long, value_name = "SECONDS", value_parser = crate::run::positive_seconds)]
        max_wall_time: Option<f64>,
    },
    /// Gather every finished case into one table, `results.{csv,parquet}` in DIR.
    Collect {
        /// The campaign's directory.
        dir: PathBuf,
    },
}

/// How each case runs as a Slurm task (`campaign submit`, `validate --slurm`).
#[derive(Args)]
pub(crate) struct SlurmArgs {
    /// The partition (queue) to run in [default: the cluster's].
    #[arg(long)]
    partition: Option<String>,
    /// Each case's time limit, as sbatch takes it (`30`, `2:00:00`, `1-12`); a case
    /// still running near it stops at a checkpoint, and the next submit resumes it.
    #[arg(long)]
    time: Option<String>,
    /// Cores of each case (its worker threads).
    #[arg(long, default_value_t = 1, value_parser = crate::thread_count)]
    cpus_per_task: usize,
    /// The account to charge [default: yours].
    #[arg(long)]
    account: Option<String>,
    /// Seconds before the time limit at which a case stops [default: a tenth of the
    /// limit, at most 300].
    #[arg(long, value_name = "SECONDS", value_parser = crate::run::positive_seconds)]
    stop_before: Option<f64>,
}

impl SlurmArgs {
    /// The first option given away from its default, as the command line spells it.
    pub(crate) fn first_given(&self) -> Option<&'static str> {
        [
            (self.partition.is_some(), "--partition"),
            (self.time.is_some(), "--time"),
            (self.cpus_per_task != 1, "--cpus-per-task"),
            (self.account.is_some(), "--account"),
            (self.stop_before.is_some(), "--stop-before"),
        ]
        .into_iter()
        .find_map(|(given, name)| given.then_some(name))
    }

    pub(crate) fn options(&self) -> JobOptions {
        JobOptions {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task,
            account: self.account.clone(),
            stop_before: self.stop_before,
        }
    }
}

#[derive(Args)]
struct CampaignDir {
    /// The campaign's directory, one run directory per case [default: runs/<file name>].
    #[arg(short, long, value_name = "DIR")]
    output: Option<PathBuf>,
}

impl CampaignDir {
    fn of(&self, file: &Path) -> PathBuf {
        self.output
            .clone()
            .unwrap_or_else(|| PathBuf::from("runs").join(file.file_stem().unwrap_or_default()))
    }
}

pub fn run(args: CampaignArgs) -> Result<ExitCode> {
    let all = |finished: bool| {
        if finished {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(crate::FAILED_CASES)
        }
    };
    match args.command {
        CampaignCommand::Run { file, dir, jobs } => {
            let campaign = Campaign::load(&file)?;
            let dir = dir.of(&file);
            let finished = run_cases(&campaign, &dir, jobs)?;
            if finished {
                let (rows, _) = collect(&dir)?;
                eprintln!(
                    "{rows} rows in {}; next: segforce fit {1} && segforce plot {1}",
                    dir.join(format!("{COLLECTED}.{{csv,parquet}}")).display(),
                    dir.display()
                );
            }
            Ok(all(finished))
        }
        CampaignCommand::Submit {
            file,
            dir,
            slurm,
            script_only,
        } => {
            let campaign = Campaign::load(&file)?;
            let name = format!(
                "segforce-{}",
                file.file_stem().unwrap_or_default().to_string_lossy()
            );
            submit(
                &campaign,
                &dir.of(&file),
                &name,
                &slurm.options(),
                script_only,
            )?;
            Ok(ExitCode::SUCCESS)
        }
        CampaignCommand::Status { dir } => status(&dir).map(all),
        CampaignCommand::Plan { file } => {
            plan(&Campaign::load(&file)?)?;
            Ok(ExitCode::SUCCESS)
        }
        CampaignCommand::Case {
            dir,
            name,
            list,
            index,
            threads,
            max_wall_time,
        } => {
            let name = match (name, list, index) {
                (Some(name), _, _) => name,
                (None, Some(list), Some(index)) => {
                    let text = segforce_scenario::read_input(&list)
                        .with_context(|| format!("reading {}", list.display()))?;
                    let Some(name) = text.lines().nth(index) else {
                        bail!(
                            "{}: no line {index} (the list of a job array)",
                            list.display()
                        );
                    };
                    name.to_string()
                }
                _ => bail!("name a case, or give --list and --index"),
            };
            let cases = read_cases(&dir)?;
            let Some(case) = cases.iter().find(|c| c.name == name) else {
                bail!("{}: the campaign has no case `{name}`", dir.display());
            };
            let code = run_case(&dir, case, threads, max_wall_time)?;
            Ok(ExitCode::from(code))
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
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Writes the list of cases and each unstarted case's scenario into the campaign directory.
fn prepare(campaign: &Campaign, dir: &Path) -> Result<()> {
    campaign.write_cases(dir)?;
    let scenarios = dir.join(CASE_FILES);
    std::fs::create_dir_all(&scenarios)
        .with_context(|| format!("creating {}", scenarios.display()))?;
    for case in &campaign.cases {
        if case.state(dir) == CaseState::Pending {
            segforce_samplers::write_atomically(&case.file(dir, "toml"), case.scenario.as_bytes())?;
        }
    }
    Ok(())
}

/// Runs one case to its end or its checkpoint: resumed where it has one, else started from
/// `scenarios/<case>.toml`. Its standard error is appended to `scenarios/<case>.stderr`
/// and its exit status written to `scenarios/<case>.exit`, which `status` reads; returns
/// that status (0 finished, 3 stopped and resumable, else failed).
fn run_case(
    dir: &Path,
    case: &Case,
    threads: Option<usize>,
    max_wall_time: Option<f64>,
) -> Result<u8> {
    let run_dir = case.dir(dir);
    let state = case.state(dir);
    match state {
        CaseState::Done => {
            eprintln!("case `{}`: already done", case.name);
            return Ok(0);
        }
        CaseState::Running => bail!("case `{}` is running already", case.name),
        _ => {}
    }
    clear_unstarted(&run_dir)?;
    let exe = std::env::current_exe().context("finding the segforce executable")?;
    let mut command = Command::new(exe);
    command.arg("run");
    if run_dir.join(segforce_run::CHECKPOINT_FILE).exists() {
        command.arg("--resume").arg(&run_dir);
    } else {
        command.arg(case.file(dir, "toml")).arg("-o").arg(&run_dir);
    }
    if let Some(threads) = threads {
        command.args(["--threads", &threads.to_string()]);
    }
    if let Some(seconds) = max_wall_time {
        command.args(["--max-wall-time", &seconds.to_string()]);
    }
    let exit_path = case.file(dir, "exit");
    match std::fs::remove_file(&exit_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(e).with_context(|| format!("removing {}", exit_path.display()))
        }
        _ => {}
    }
    // Into a file, not a pipe: a pipe nobody reads until the case ends could fill and
    // stall it.
    let stderr_path = case.file(dir, "stderr");
    let stderr = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&stderr_path)
        .with_context(|| format!("opening {}", stderr_path.display()))?;
    // A signal meant for the run (Slurm's ahead of the limit, Ctrl-C) is passed on, and
    // this process stays to record how the run ended.
    let signalled = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM, SIGUSR1] {
        signal_hook::flag::register(signal, Arc::clone(&signalled))
            .with_context(|| format!("installing the handler of signal {signal}"))?;
    }
    let mut child = command
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .with_context(|| format!("starting case `{}`", case.name))?;
    let mut passed_on = false;
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if signalled.load(Ordering::Relaxed) && !passed_on {
            passed_on = true;
            // The run stops at a checkpoint on SIGTERM.
            if let Ok(pid) = libc::pid_t::try_from(child.id()) {
                // SAFETY: kill(2) on our own child's (positive) pid touches no memory.
                unsafe {
                    libc::kill(pid, libc::SIGTERM);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    // A run killed by a signal has no exit status: 1, a failure, unless it left a
    // checkpoint to resume from.
    let code = status.code().map_or(1, |c| u8::try_from(c).unwrap_or(1));
    segforce_campaign::record_cost(
        &case.file(dir, "cost"),
        children_cpu_seconds(),
        started.elapsed().as_secs_f64(),
    )?;
    segforce_samplers::write_atomically(&exit_path, format!("{code}\n").as_bytes())?;
    Ok(code)
}

/// The CPU time [s] of this process's waited-for children: a `campaign case` has one, its
/// run, so this is what the run cost in core-seconds (its spinning workers' waits included).
fn children_cpu_seconds() -> f64 {
    // SAFETY: getrusage(2) writes only into the struct it is given.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage);
        usage
    };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    seconds(usage.ru_utime) + seconds(usage.ru_stime)
}

/// Empties a run directory that a run killed before its first checkpoint left: nothing in
/// it but what `segforce run` writes before that checkpoint (the case's scenario writes it
/// all again). A directory with anything else is left to fail, named, as a user's.
fn clear_unstarted(run_dir: &Path) -> Result<()> {
    if run_dir.join(segforce_run::CHECKPOINT_FILE).exists() || !run_dir.exists() {
        return Ok(());
    }
    let written_first = [
        segforce_run::LOCK_FILE,
        segforce_run::SCENARIO_FILE,
        segforce_run::LOG_FILE,
        "snapshots",
    ];
    let entries: Vec<_> = std::fs::read_dir(run_dir)
        .with_context(|| format!("reading {}", run_dir.display()))?
        .collect::<Result<_, _>>()?;
    // The raw tables (appended just before the first checkpoint) and the temporary files
    // of an atomic write (`.NAME.PID.tmp`) a kill can leave behind are the run's too.
    let ours = entries.iter().all(|e| {
        let name = e.file_name().to_string_lossy().into_owned();
        let table = ["intruder", "global", "profiles_raw"]
            .iter()
            .any(|t| name == format!("{t}.csv") || name == format!("{t}.units.csv"));
        let temporary = name.starts_with('.') && name.ends_with(".tmp");
        (written_first.contains(&name.as_str()) || table || temporary)
            && (name != "snapshots" || segforce_run::is_free(&e.path()))
    });
    if ours {
        for entry in entries {
            let path = entry.path();
            if path.is_dir() {
                std::fs::remove_dir(&path)
            } else {
                std::fs::remove_file(&path)
            }
            .with_context(|| format!("clearing {}", path.display()))?;
        }
        eprintln!(
            "{}: a run stopped before its first checkpoint; starting it again",
            run_dir.display()
        );
    }
    Ok(())
}

/// A case being run: its `campaign case` process and its index.
struct Running {
    case: usize,
    child: Child,
    started: Instant,
}

/// Returns whether every case finished.
pub(crate) fn run_cases(campaign: &Campaign, dir: &Path, jobs: usize) -> Result<bool> {
    segforce_campaign::check_campaign_dir(dir)?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    // One `campaign run` a directory: a second would take the first's running cases for
    // failed ones.
    let _lock = segforce_run::lock_directory(
        dir,
        segforce_campaign::CAMPAIGN_LOCK_FILE,
        "segforce campaign run",
    )?
    .hold()?;
    prepare(campaign, dir)?;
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
            CaseState::Running => {
                eprintln!("case `{}`: running elsewhere, left to it", case.name)
            }
            _ => queue.push(k),
        }
    }
    queue.reverse();
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {wide_bar} {pos}/{len} done, {msg}")
            .expect("valid template"),
    );
    bar.set_position(done as u64);
    // On a terminal the bar; elsewhere (a log, a batch job) a line at each change.
    let say = |line: String| bar.suspend(|| eprintln!("{line}"));
    say(format!(
        "campaign of {total} cases in {}: {done} done, {} to run, {jobs} at a time on \
         {threads} thread(s) each",
        dir.display(),
        queue.len()
    ));
    let (mut running, mut failed, mut stopped) = (Vec::<Running>::new(), Vec::new(), 0);
    let mut case_seconds = Vec::new();
    // Whether a case ended since the last line: the line comes once the freed places are
    // filled again, so that it counts the cases running.
    let mut ended = false;
    loop {
        while running.len() < jobs && !interrupt.load(Ordering::Relaxed) {
            let Some(k) = queue.pop() else { break };
            let child = Command::new(&exe)
                .arg("campaign")
                .arg("case")
                .arg(dir)
                .arg(&campaign.cases[k].name)
                .args(["--threads", &threads.to_string()])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .with_context(|| format!("starting case `{}`", campaign.cases[k].name))?;
            running.push(Running {
                case: k,
                child,
                started: Instant::now(),
            });
        }
        let counts = format!(
            "{} running, {} failed{}",
            running.len(),
            failed.len(),
            eta(&case_seconds, &running, queue.len(), jobs)
                .map_or(String::new(), |s| format!(", ETA {s:.0} s"))
        );
        if ended {
            bar.set_position(done as u64);
            say(format!("{done}/{total} done, {counts}"));
            ended = false;
        }
        bar.set_message(counts);
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
        let mut still = Vec::new();
        for mut r in running {
            let Some(status) = r.child.try_wait()? else {
                still.push(r);
                continue;
            };
            let case = &campaign.cases[r.case];
            match status.code() {
                Some(0) => {
                    done += 1;
                    case_seconds.push(r.started.elapsed().as_secs_f64());
                }
                Some(3) => {
                    stopped += 1;
                    say(format!(
                        "case `{}`: stopped, resumable (rerun the campaign)",
                        case.name
                    ));
                }
                _ => {
                    let why = case.failure(dir).unwrap_or_else(|| status.to_string());
                    say(format!("case `{}` FAILED: {why}", case.name));
                    failed.push(case.name.clone());
                }
            }
            ended = true;
        }
        running = still;
    }
    bar.finish_and_clear();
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

/// Seconds left, from the mean time of the cases finished so far: those queued take it
/// whole, those running what is left of it, `jobs` at a time.
fn eta(case_seconds: &[f64], running: &[Running], queued: usize, jobs: usize) -> Option<f64> {
    if case_seconds.is_empty() {
        return None;
    }
    let per_case = case_seconds.iter().sum::<f64>() / case_seconds.len() as f64;
    let left: f64 = running
        .iter()
        .map(|r| (per_case - r.started.elapsed().as_secs_f64()).max(0.0))
        .sum::<f64>()
        + per_case * queued as f64;
    Some(left / jobs as f64)
}

/// Submits the unfinished cases that no earlier submission holds in the queue.
pub(crate) fn submit(
    campaign: &Campaign,
    dir: &Path,
    name: &str,
    options: &JobOptions,
    script_only: bool,
) -> Result<()> {
    options.check().map_err(anyhow::Error::msg)?;
    segforce_campaign::check_campaign_dir(dir)?;
    prepare(campaign, dir)?;
    let slurm_dir = dir.join(slurm::SLURM_FILES);
    std::fs::create_dir_all(&slurm_dir)
        .with_context(|| format!("creating {}", slurm_dir.display()))?;
    let (queue, _) = slurm::task_states(&slurm::submissions(dir)?);
    let mut cases = Vec::new();
    let (mut done, mut held) = (0, 0);
    for case in &campaign.cases {
        let state = case.state(dir);
        if state == CaseState::Done {
            done += 1;
        } else if state == CaseState::Running || queue.contains_key(&case.name) {
            held += 1;
        } else {
            cases.push(case.name.clone());
        }
    }
    if cases.is_empty() {
        println!(
            "nothing to submit: {done} case(s) done, {held} queued or running (see `segforce \
             campaign status {}`)",
            dir.display()
        );
        return Ok(());
    }
    // The script names absolute paths: an array task starts in whatever directory Slurm
    // gives it.
    let dir = std::path::absolute(dir).context("finding the campaign directory")?;
    let (list, script_path) = slurm::next_files(&dir)?;
    let exe = std::env::current_exe().context("finding the segforce executable")?;
    let script = slurm::job_script(&exe, &dir, &list, cases.len(), name, options)
        .map_err(anyhow::Error::msg)?;
    segforce_samplers::write_atomically(&list, format!("{}\n", cases.join("\n")).as_bytes())?;
    segforce_samplers::write_atomically(&script_path, script.as_bytes())?;
    if script_only {
        println!(
            "{} case(s) in {}; submit it with: sbatch {}",
            cases.len(),
            list.display(),
            script_path.display()
        );
        return Ok(());
    }
    let job = slurm::sbatch(&script_path).map_err(anyhow::Error::msg)?;
    slurm::record_submission(
        &dir,
        Submission {
            job: job.clone(),
            cases: cases.clone(),
        },
    )?;
    println!(
        "submitted job array {job}: {} case(s) ({done} done, {held} queued or running \
         before); `segforce campaign status {}` follows them",
        cases.len(),
        dir.display()
    );
    Ok(())
}

/// Particle-steps a second of one core of this 2-core machine, the whole run included
/// (building the bed, sampling, analysis): the default run with 3 intruders took 55 s on two
/// threads for 9.3e8. For a rough length of a campaign.
const PARTICLE_STEPS_PER_CORE_SECOND: f64 = 8.5e6;

/// Hours as `plan` prints them: two significant figures, so that a small campaign does not
/// read "about 0.0".
fn core_hours(hours: f64) -> String {
    if hours >= 10.0 {
        format!("{hours:.0}")
    } else if hours >= 1.0 {
        format!("{hours:.1}")
    } else if hours >= 0.1 {
        format!("{hours:.2}")
    } else {
        format!("{hours:.1e}")
    }
}

/// Cases `plan` shows at each end of a longer list.
const PLAN_SHOWN: usize = 50;

/// Prints each case with its particles, simulated time and particle-steps (the first and
/// last [`PLAN_SHOWN`] of a longer list), and the total.
fn plan(campaign: &Campaign) -> Result<()> {
    let width = campaign
        .cases
        .iter()
        .map(|c| c.name.len())
        .max()
        .unwrap_or(0);
    let mut total = 0.0;
    let count = campaign.cases.len();
    for (k, case) in campaign.cases.iter().enumerate() {
        let scenario = segforce_scenario::parse_generated(&case.scenario)?;
        let particles = segforce_run::cost(&scenario).particles;
        let time = &scenario.time;
        let simulated = time.settling + time.shear_ramp + time.transient + time.averaging;
        let steps = particles * simulated / time.time_step;
        total += steps;
        // A long plan shows its first and last cases; the total counts them all.
        if k < PLAN_SHOWN || k + PLAN_SHOWN >= count {
            println!(
                "{:<width$}  {particles:>9.0} particles  {simulated:>6.2} s  {steps:.2e} particle-steps",
                case.name
            );
        } else if k == PLAN_SHOWN {
            println!("… {} cases more …", count - 2 * PLAN_SHOWN);
        }
    }
    println!(
        "{} cases, {total:.2e} particle-steps: about {} core-hours at {PARTICLE_STEPS_PER_CORE_SECOND:.1e} \
         particle-steps per core-second (a target error or a longer settling changes it)",
        campaign.cases.len(),
        core_hours(total / PARTICLE_STEPS_PER_CORE_SECOND / 3600.0)
    );
    Ok(())
}

/// Prints each case's state and a count of each; returns whether every case is done.
fn status(dir: &Path) -> Result<bool> {
    let cases = read_cases(dir)?;
    let submissions = slurm::submissions(dir)?;
    let (queue, finished) = slurm::task_states(&submissions);
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    let width = cases.iter().map(|c| c.name.len()).max().unwrap_or(0);
    for case in &cases {
        let (state, detail) = case_status(dir, case, queue.get(&case.name), finished.as_ref());
        *counts.entry(state).or_default() += 1;
        println!("{state:<12} {:<width$} {detail}", case.name);
    }
    let summary: Vec<String> = counts.iter().map(|(s, n)| format!("{n} {s}")).collect();
    println!("{} cases: {}", cases.len(), summary.join(", "));
    if !submissions.is_empty() && finished.is_none() {
        println!("(sacct: this cluster keeps no accounting; states are from squeue and the run directories)");
    }
    Ok(counts.get("done") == Some(&cases.len()))
}

/// A case's state for `status`, and what more is known of it.
fn case_status(
    dir: &Path,
    case: &Case,
    queued: Option<&TaskState>,
    finished: Option<&BTreeMap<String, TaskState>>,
) -> (&'static str, String) {
    let slurm_said = |task: Option<&TaskState>| {
        task.map_or(String::new(), |t| format!("slurm {} {}", t.job, t.state))
    };
    let progress = || {
        std::fs::read_to_string(case.dir(dir).join(segforce_run::LOG_FILE))
            .ok()
            .and_then(|log| {
                log.lines()
                    .rev()
                    .find_map(|l| l.strip_prefix("progress: ").map(str::to_string))
            })
            .unwrap_or_default()
    };
    match case.state(dir) {
        CaseState::Done => ("done", String::new()),
        CaseState::Running => ("running", format!("{} {}", slurm_said(queued), progress())),
        _ if queued.is_some_and(|t| t.state == "RUNNING") => ("running", slurm_said(queued)),
        _ if queued.is_some() => ("queued", slurm_said(queued)),
        CaseState::Failed => ("failed", case.failure(dir).unwrap_or_default()),
        CaseState::Resumable => (
            "stopped",
            format!(
                "resumable {}",
                slurm_said(finished.and_then(|f| f.get(&case.name)))
            ),
        ),
        CaseState::Pending => (
            "not started",
            slurm_said(finished.and_then(|f| f.get(&case.name))),
        ),
    }
}
