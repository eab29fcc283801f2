//! A campaign on a Slurm cluster: a job array with one task per unfinished case, each
//! running `segforce campaign case` on its own run directory and stopping at a checkpoint
//! ahead of the job's time limit; and where each submitted case stands in the queue.

use crate::plan::CampaignError;
use crate::{Case, CaseState};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The folder of a campaign directory with its job scripts, their lists of cases, the
/// record of its submissions and the array tasks' output.
pub const SLURM_FILES: &str = "slurm";
const SUBMISSIONS_FILE: &str = "submissions.json";

/// What `segforce campaign submit` asks of Slurm.
#[derive(Clone, Debug, Default)]
pub struct JobOptions {
    pub partition: Option<String>,
    /// The time limit of each array task, as `sbatch --time` takes it.
    pub time: Option<String>,
    pub cpus_per_task: usize,
    pub account: Option<String>,
    /// The quality of service, memory per node (`4G`) and node features a site asks for.
    pub qos: Option<String>,
    pub mem: Option<String>,
    pub constraint: Option<String>,
    /// How long before the time limit a case writes its checkpoint and stops [s]; `None`:
    /// a tenth of the limit, at most 5 minutes.
    pub stop_before: Option<f64>,
}

impl JobOptions {
    /// Refuses what a job script cannot carry or Slurm cannot take, before anything is
    /// written.
    pub fn check(&self) -> Result<(), String> {
        for (flag, value) in self.site_options() {
            if value.is_empty() || value.chars().any(|c| c.is_whitespace() || c == '#') {
                return Err(format!(
                    "--{flag} `{value}`: not a Slurm value (no spaces or #)"
                ));
            }
        }
        self.max_wall_time().map(|_| ())
    }

    /// The options given that go into the script's `#SBATCH` lines as they are.
    fn site_options(&self) -> impl Iterator<Item = (&'static str, &String)> {
        [
            ("time", &self.time),
            ("partition", &self.partition),
            ("account", &self.account),
            ("qos", &self.qos),
            ("mem", &self.mem),
            ("constraint", &self.constraint),
        ]
        .into_iter()
        .filter_map(|(flag, value)| value.as_ref().map(|v| (flag, v)))
    }

    /// The wall time a case may run, from the time limit: `None` without one (Slurm's
    /// SIGTERM at the limit still stops the run at a checkpoint, within `KillWait`).
    pub fn max_wall_time(&self) -> Result<Option<f64>, String> {
        let Some(time) = &self.time else {
            return Ok(None);
        };
        let limit = time_limit_seconds(time)?;
        let margin = self.stop_before.unwrap_or((limit / 10.0).min(300.0));
        if margin >= limit {
            return Err(format!(
                "--stop-before {margin} s leaves no time under the limit --time {time} ({limit} s)"
            ));
        }
        Ok(Some(limit - margin))
    }
}

/// A Slurm time limit in seconds: `minutes`, `minutes:seconds`, `hours:minutes:seconds`,
/// `days-hours`, `days-hours:minutes` or `days-hours:minutes:seconds` (sbatch(1)).
pub fn time_limit_seconds(text: &str) -> Result<f64, String> {
    let bad = || {
        format!(
            "--time {text}: not a Slurm time limit (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM \
             or D-HH:MM:SS)"
        )
    };
    let number = |part: &str| -> Result<f64, String> {
        if part.is_empty() || !part.bytes().all(|b| b.is_ascii_digit()) || part.len() > 9 {
            return Err(bad());
        }
        part.parse::<f64>().map_err(|_| bad())
    };
    let (days, rest) = match text.split_once('-') {
        Some((days, rest)) => (Some(number(days)?), rest),
        None => (None, text),
    };
    let parts: Vec<f64> = rest.split(':').map(number).collect::<Result<_, _>>()?;
    let seconds = match (days, parts.as_slice()) {
        (None, [m]) => m * 60.0,
        (None, [m, s]) => m * 60.0 + s,
        (None, [h, m, s]) => h * 3600.0 + m * 60.0 + s,
        (Some(d), [h]) => d * 86400.0 + h * 3600.0,
        (Some(d), [h, m]) => d * 86400.0 + h * 3600.0 + m * 60.0,
        (Some(d), [h, m, s]) => d * 86400.0 + h * 3600.0 + m * 60.0 + s,
        _ => return Err(bad()),
    };
    if seconds <= 0.0 {
        return Err(format!("--time {text}: the time limit must be positive"));
    }
    Ok(seconds)
}

/// Quotes `text` for a POSIX shell.
fn quoted(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// The job-array script: one task per line of `list`, each running `segforce campaign case`
/// for that case, with `exe` the segforce executable (it must be where the compute nodes
/// see it). Refuses option values a script line cannot carry.
pub fn job_script(
    exe: &Path,
    campaign_dir: &Path,
    list: &Path,
    cases: usize,
    name: &str,
    options: &JobOptions,
) -> Result<String, String> {
    options.check()?;
    let mut header = vec![
        format!("--job-name={name}"),
        format!("--array=0-{}", cases.saturating_sub(1)),
        "--ntasks=1".to_string(),
        format!("--cpus-per-task={}", options.cpus_per_task),
        format!(
            "--output={}",
            campaign_dir.join(SLURM_FILES).join("%A_%a.out").display()
        ),
    ];
    for (flag, value) in options.site_options() {
        header.push(format!("--{flag}={value}"));
    }
    let mut script = String::from("#!/bin/bash\n");
    for line in header {
        script.push_str(&format!("#SBATCH {line}\n"));
    }
    let max_wall_time = options.max_wall_time()?;
    script.push_str(&format!(
        "# One array task for each case listed in {list}: it runs the case, or resumes it from\n\
         # its checkpoint, in its own run directory under {dir}.{stop}\n",
        list = list.display(),
        dir = campaign_dir.display(),
        stop = max_wall_time.map_or(String::new(), |w| format!(
            "\n# A case stops at a checkpoint after {w:.0} s (exit status 3): the next \
             `segforce campaign submit` resumes it."
        )),
    ));
    script.push_str(&format!(
        "exec {exe} campaign case {dir} --list {list} --index \"$SLURM_ARRAY_TASK_ID\" \
         --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"{wall}\n",
        exe = quoted(&exe.display().to_string()),
        dir = quoted(&campaign_dir.display().to_string()),
        list = quoted(&list.display().to_string()),
        wall = max_wall_time.map_or(String::new(), |w| format!(" --max-wall-time {w}")),
    ));
    Ok(script)
}

/// One `sbatch` of a campaign: its job id and the cases of its array, by task index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    pub job: String,
    pub cases: Vec<String>,
}

/// The campaign's submissions, oldest first (none before the first submit).
pub fn submissions(campaign_dir: &Path) -> Result<Vec<Submission>, CampaignError> {
    let path = campaign_dir.join(SLURM_FILES).join(SUBMISSIONS_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map_err(|e| CampaignError::File {
            path,
            reason: format!("not a record of Slurm submissions: {e}"),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(source) => Err(CampaignError::Io { path, source }),
    }
}

/// Adds a submission to the record (atomically).
pub fn record_submission(campaign_dir: &Path, submission: Submission) -> Result<(), CampaignError> {
    let mut all = submissions(campaign_dir)?;
    all.push(submission);
    let text = serde_json::to_string_pretty(&all).expect("submissions serialize");
    segforce_samplers::write_atomically(
        &campaign_dir.join(SLURM_FILES).join(SUBMISSIONS_FILE),
        text.as_bytes(),
    )?;
    Ok(())
}

/// Where the next submission's list of cases and script go: `slurm/array-K.{cases,sh}`.
pub fn next_files(campaign_dir: &Path) -> Result<(PathBuf, PathBuf), CampaignError> {
    let k = submissions(campaign_dir)?.len() + 1;
    let dir = campaign_dir.join(SLURM_FILES);
    Ok((
        dir.join(format!("array-{k}.cases")),
        dir.join(format!("array-{k}.sh")),
    ))
}

/// Submits `script` with `sbatch` and returns the job id.
pub fn sbatch(script: &Path) -> Result<String, String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(script)
        .output()
        .map_err(|e| format!("running sbatch: {e} (is Slurm installed here?)"))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "sbatch {}: {}",
            script.display(),
            stderr.trim().lines().last().unwrap_or("failed")
        ));
    }
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let job = stdout.trim().split(';').next().unwrap_or("").to_string();
    if job.is_empty() || !job.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("sbatch printed no job id: `{}`", stdout.trim()));
    }
    Ok(job)
}

/// What Slurm says of a case's array task: its job and state (`PENDING`, `RUNNING`,
/// `TIMEOUT`, ...).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskState {
    pub job: String,
    pub state: String,
}

/// The queue's states of the submitted cases (`squeue`), and, where the cluster keeps
/// accounting, the final states of tasks that left the queue (`sacct`; `None` where it
/// keeps none). A later submission's task wins over an earlier one's.
pub fn task_states(
    submissions: &[Submission],
) -> (
    BTreeMap<String, TaskState>,
    Option<BTreeMap<String, TaskState>>,
) {
    if submissions.is_empty() {
        return (BTreeMap::new(), Some(BTreeMap::new()));
    }
    let jobs: Vec<&str> = submissions.iter().map(|s| s.job.as_str()).collect();
    let jobs = jobs.join(",");
    let queue = query("squeue", &["-h", "-r", "-j", &jobs, "-o", "%i|%T"])
        .map(|text| by_case(submissions, &text))
        .unwrap_or_default();
    let finished = query(
        "sacct",
        &["-n", "-P", "-X", "-j", &jobs, "-o", "JobID,State"],
    )
    .map(|text| by_case(submissions, &text));
    (queue, finished)
}

/// A Slurm command's standard output, or `None` when it fails (squeue once every job has
/// left the queue, sacct without accounting).
fn query(program: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(program).args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Lines `JOB_TASK|STATE` (as squeue and sacct print array tasks) by case name.
fn by_case(submissions: &[Submission], text: &str) -> BTreeMap<String, TaskState> {
    let mut states = BTreeMap::new();
    for submission in submissions {
        for line in text.lines() {
            let Some((id, state)) = line.trim().split_once('|') else {
                continue;
            };
            let Some((job, task)) = id.split_once('_') else {
                continue;
            };
            if job != submission.job {
                continue;
            }
            if let Some(case) = task
                .parse::<usize>()
                .ok()
                .and_then(|k| submission.cases.get(k))
            {
                // sacct writes `CANCELLED by 0`: the state is the first word.
                let state = state.split_whitespace().next().unwrap_or("").to_string();
                states.insert(
                    case.clone(),
                    TaskState {
                        job: id.to_string(),
                        state,
                    },
                );
            }
        }
    }
    states
}

/// A case's state for `status`, and what more is known of it.
pub fn case_status(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits_read_as_sbatch_reads_them() {
        for (text, seconds) in [
            ("30", 1800.0),
            ("5:30", 330.0),
            ("2:00:00", 7200.0),
            ("1-12", 129_600.0),
            ("1-0:30", 88_200.0),
            ("0-0:1:5", 65.0),
        ] {
            assert_eq!(time_limit_seconds(text), Ok(seconds), "{text}");
        }
        for bad in ["", "1h", "1:2:3:4", "-5", "1-", "0", "1.5", "2-1:2:3:4"] {
            assert!(time_limit_seconds(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_case_stops_ahead_of_the_limit() {
        let with = |time: &str, stop_before| JobOptions {
            time: Some(time.into()),
            stop_before,
            cpus_per_task: 1,
            ..JobOptions::default()
        };
        assert_eq!(with("60", None).max_wall_time(), Ok(Some(3300.0)));
        assert_eq!(with("10", None).max_wall_time(), Ok(Some(540.0)));
        assert_eq!(with("1", Some(50.0)).max_wall_time(), Ok(Some(10.0)));
        assert!(with("1", Some(60.0)).max_wall_time().is_err());
        assert_eq!(JobOptions::default().max_wall_time(), Ok(None));
    }

    #[test]
    fn the_script_runs_each_listed_case_and_carries_the_options() {
        let options = JobOptions {
            partition: Some("short".into()),
            time: Some("1:00:00".into()),
            cpus_per_task: 4,
            account: Some("grains".into()),
            qos: Some("long".into()),
            mem: Some("4G".into()),
            constraint: Some("avx512".into()),
            stop_before: None,
        };
        let script = job_script(
            Path::new("/opt/segforce"),
            Path::new("/scratch/it's/fig4"),
            Path::new("/scratch/it's/fig4/slurm/array-1.cases"),
            59,
            "segforce-fig4",
            &options,
        )
        .unwrap();
        for line in [
            "#SBATCH --array=0-58\n",
            "#SBATCH --cpus-per-task=4\n",
            "#SBATCH --time=1:00:00\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --account=grains\n",
            "#SBATCH --qos=long\n",
            "#SBATCH --mem=4G\n",
            "#SBATCH --constraint=avx512\n",
            "#SBATCH --output=/scratch/it's/fig4/slurm/%A_%a.out\n",
            "exec '/opt/segforce' campaign case '/scratch/it'\\''s/fig4' --list \
             '/scratch/it'\\''s/fig4/slurm/array-1.cases' --index \"$SLURM_ARRAY_TASK_ID\" \
             --threads \"${SLURM_CPUS_PER_TASK:-1}\" --max-wall-time 3300\n",
        ] {
            assert!(script.contains(line), "{line} not in\n{script}");
        }
        let bad = JobOptions {
            partition: Some("a b".into()),
            ..options
        };
        assert!(job_script(Path::new("x"), Path::new("d"), Path::new("l"), 1, "n", &bad).is_err());
    }

    #[test]
    fn queue_lines_map_to_the_cases_of_their_array() {
        let submissions = [
            Submission {
                job: "7".into(),
                cases: vec!["a".into(), "b".into()],
            },
            Submission {
                job: "9".into(),
                cases: vec!["b".into()],
            },
        ];
        let states = by_case(
            &submissions,
            "7_0|COMPLETED\n7_1|TIMEOUT\n9_0|CANCELLED by 0\n12_0|RUNNING\nnoise\n",
        );
        assert_eq!(states["a"].state, "COMPLETED");
        assert_eq!(states["b"].state, "CANCELLED");
        assert_eq!(states["b"].job, "9_0");
        assert_eq!(states.len(), 2);
    }
}
