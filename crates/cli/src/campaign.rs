//! `segforce campaign`: many runs of one base scenario, each its own `segforce run` in its
//! own run directory: run here N at a time (`run`), or on a Slurm cluster as a job array
//! (`submit`); where each case stands (`status`); one table of their results (`collect`).
//! `campaign case` runs one case: what both `run` and a Slurm array task start.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use segforce_campaign::executor::{run_case, run_cases, submit};
use segforce_campaign::slurm::{self, JobOptions};
use segforce_campaign::{
    collect, read_cases, Campaign, CaseEstimate, COLLECTED, PARTICLE_STEPS_PER_CORE_SECOND,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
    /// The quality of service to run under (`sbatch --qos`).
    #[arg(long)]
    qos: Option<String>,
    /// Memory per node, as sbatch takes it (`4G`, `--mem`).
    #[arg(long)]
    mem: Option<String>,
    /// Node features the cases need (`sbatch --constraint`).
    #[arg(long)]
    constraint: Option<String>,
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
            (self.qos.is_some(), "--qos"),
            (self.mem.is_some(), "--mem"),
            (self.constraint.is_some(), "--constraint"),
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
            qos: self.qos.clone(),
            mem: self.mem.clone(),
            constraint: self.constraint.clone(),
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
        let CaseEstimate {
            particles,
            simulated_time: simulated,
            particle_steps: steps,
        } = case.estimate()?;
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
        let (state, detail) =
            slurm::case_status(dir, case, queue.get(&case.name), finished.as_ref());
        *counts.entry(state).or_default() += 1;
        println!("{state:<12} {:<width$} {detail}", case.name);
    }
    let summary: Vec<String> = counts.iter().map(|(s, n)| format!("{n} {s}")).collect();
    println!("{} cases: {}", cases.len(), summary.join(", "));
    let left = ["stopped", "failed", "not started"]
        .iter()
        .filter_map(|s| counts.get(s))
        .sum::<usize>();
    if left > 0 {
        // The campaign file is not in the directory: name it as the user would.
        let again = if submissions.is_empty() {
            "segforce campaign run FILE -o DIR"
        } else {
            "segforce campaign submit FILE -o DIR"
        };
        println!(
            "{left} case(s) stopped, failed or not started: `{again}` with this campaign's \
             file and directory runs them, resuming each stopped one from its checkpoint"
        );
    }
    if !submissions.is_empty() && finished.is_none() {
        println!("(sacct: this cluster keeps no accounting; states are from squeue and the run directories)");
    }
    Ok(counts.get("done") == Some(&cases.len()))
}
