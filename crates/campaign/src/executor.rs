//! Running a campaign's cases: here, N at a time, each a `segforce campaign case` process
//! that runs (or resumes) its case's `segforce run` and records how it ended and what it
//! cost; or on a Slurm cluster, one job array task a case.

use crate::slurm::{self, JobOptions, Submission};
use crate::{Campaign, CampaignError, Case, CaseState, CASE_FILES};
use indicatif::{ProgressBar, ProgressStyle};
use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// An io error on the file or directory at `path`.
fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// An io error of the system's, not of a file (a process, a signal handler).
fn system(what: &'static str) -> impl FnOnce(std::io::Error) -> CampaignError {
    move |source| CampaignError::System { what, source }
}

/// Writes the list of cases and each unstarted case's scenario into the campaign directory.
pub fn prepare(campaign: &Campaign, dir: &Path) -> Result<(), CampaignError> {
    campaign.write_cases(dir)?;
    let scenarios = dir.join(CASE_FILES);
    std::fs::create_dir_all(&scenarios).map_err(io(&scenarios))?;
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
pub fn run_case(
    dir: &Path,
    case: &Case,
    threads: Option<usize>,
    max_wall_time: Option<f64>,
) -> Result<u8, CampaignError> {
    let run_dir = case.dir(dir);
    let state = case.state(dir);
    match state {
        CaseState::Done => {
            eprintln!("case `{}`: already done", case.name);
            return Ok(0);
        }
        CaseState::Running => {
            return Err(CampaignError::Case {
                case: case.name.clone(),
                reason: "is running already".into(),
            })
        }
        _ => {}
    }
    clear_unstarted(&run_dir)?;
    let exe = std::env::current_exe().map_err(system("finding the segforce executable"))?;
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
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(&exit_path)(e)),
        _ => {}
    }
    // Into a file, not a pipe: a pipe nobody reads until the case ends could fill and
    // stall it.
    let stderr_path = case.file(dir, "stderr");
    let stderr = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&stderr_path)
        .map_err(io(&stderr_path))?;
    let already = stderr.metadata().map_err(io(&stderr_path))?.len();
    // A signal meant for the run (Slurm's ahead of the limit, Ctrl-C) is passed on, and
    // this process stays to record how the run ended.
    let signalled = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM, SIGUSR1] {
        signal_hook::flag::register(signal, Arc::clone(&signalled))
            .map_err(system("installing a signal handler"))?;
    }
    let mut child = command
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .map_err(system("starting the case's run"))?;
    let mut passed_on = false;
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child
            .try_wait()
            .map_err(system("waiting for the case's run"))?
        {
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
    crate::record_cost(
        &case.file(dir, "cost"),
        children_cpu_seconds(),
        started.elapsed().as_secs_f64(),
    )?;
    segforce_samplers::write_atomically(&exit_path, format!("{code}\n").as_bytes())?;
    // What the run said this time, on this process's standard error too: a Slurm task's is
    // the job's output file, where Slurm users look.
    if let Ok(mut file) = std::fs::File::open(&stderr_path) {
        use std::io::{Seek, SeekFrom};
        if file.seek(SeekFrom::Start(already)).is_ok() {
            let _ = std::io::copy(&mut file, &mut std::io::stderr());
        }
    }
    eprintln!(
        "case `{}`: {}",
        case.name,
        match code {
            0 => "done".to_string(),
            3 => "stopped at a checkpoint: submitting (or running) the campaign again \
                  resumes it, `segforce campaign submit` or `segforce campaign run`"
                .to_string(),
            _ => format!(
                "FAILED (exit status {code}); its output is in {}",
                stderr_path.display()
            ),
        }
    );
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
fn clear_unstarted(run_dir: &Path) -> Result<(), CampaignError> {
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
        .and_then(|d| d.collect::<Result<_, _>>())
        .map_err(io(run_dir))?;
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
            .map_err(io(&path))?;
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

/// Runs every case of `campaign` not yet finished in `dir`, `jobs` at a time (each a
/// `segforce campaign case` process, the cores split among them), resuming those stopped
/// part-way; Ctrl-C or SIGTERM starts no more and waits for those running. Returns whether
/// every case finished.
pub fn run_cases(campaign: &Campaign, dir: &Path, jobs: usize) -> Result<bool, CampaignError> {
    crate::check_campaign_dir(dir)?;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    // One `campaign run` a directory: a second would take the first's running cases for
    // failed ones.
    let _lock =
        segforce_run::lock_directory(dir, crate::CAMPAIGN_LOCK_FILE, "segforce campaign run")?
            .hold()?;
    prepare(campaign, dir)?;
    // Ctrl-C or a cluster's SIGTERM reaches the cases too (they checkpoint and stop): start
    // no more, wait for those running.
    let interrupt = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&interrupt))
            .map_err(system("installing a signal handler"))?;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = (cores / jobs).max(1);
    let exe = std::env::current_exe().map_err(system("finding the segforce executable"))?;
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
                .map_err(system("starting a case"))?;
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
            let Some(status) = r.child.try_wait().map_err(system("waiting for a case"))? else {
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

/// Submits the unfinished cases that no earlier submission holds in the queue, as one Slurm
/// job array named `name` (or, `script_only`, writes its script without submitting it).
pub fn submit(
    campaign: &Campaign,
    dir: &Path,
    name: &str,
    options: &JobOptions,
    script_only: bool,
) -> Result<(), CampaignError> {
    options.check().map_err(CampaignError::Slurm)?;
    crate::check_campaign_dir(dir)?;
    prepare(campaign, dir)?;
    let slurm_dir = dir.join(slurm::SLURM_FILES);
    std::fs::create_dir_all(&slurm_dir).map_err(io(&slurm_dir))?;
    let (queue, _) = slurm::task_states(&slurm::submissions(dir)?);
    let mut cases = Vec::new();
    let (mut done, mut held, mut resumed, mut again) = (0, 0, 0, 0);
    for case in &campaign.cases {
        let state = case.state(dir);
        if state == CaseState::Done {
            done += 1;
        } else if state == CaseState::Running || queue.contains_key(&case.name) {
            held += 1;
        } else {
            resumed += usize::from(state == CaseState::Resumable);
            again += usize::from(state == CaseState::Failed);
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
    let dir = std::path::absolute(dir).map_err(io(dir))?;
    let (list, script_path) = slurm::next_files(&dir)?;
    let exe = std::env::current_exe().map_err(system("finding the segforce executable"))?;
    let script = slurm::job_script(&exe, &dir, &list, cases.len(), name, options)
        .map_err(CampaignError::Slurm)?;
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
    let job = slurm::sbatch(&script_path).map_err(CampaignError::Slurm)?;
    slurm::record_submission(
        &dir,
        Submission {
            job: job.clone(),
            cases: cases.clone(),
        },
    )?;
    println!(
        "submitted job array {job}: {} case(s), {resumed} of them resuming from their \
         checkpoints and {again} that failed before run again ({done} done, {held} queued or \
         running before); `segforce campaign status {}` follows them",
        cases.len(),
        dir.display()
    );
    Ok(())
}
