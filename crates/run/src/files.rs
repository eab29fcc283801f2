//! The run directory's own files: the resolved scenario, the log and the checkpoint (the
//! engine's state with the runner's [`RunState`] as its payload); starting a run and
//! resuming one.

use crate::budget::{cost, Limits};
use crate::setup::build;
use crate::state::{fingerprint, RunState};
use crate::{io, RunError};
use segforce_analysis::RunDir;
use segforce_engine::{read_checkpoint, write_checkpoint, System};
use segforce_scenario::Scenario;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The run directory's files that the runner writes (their names belong to the directory's
/// layout, `segforce_analysis::run_dir`).
pub use segforce_analysis::run_dir::{CHECKPOINT_FILE, LOCK_FILE, LOG_FILE, SCENARIO_FILE};

/// A run directory held by this process: an advisory lock on its lock file, which the
/// operating system releases when the process ends, however it ends (a kill included).
pub struct RunLock {
    file: std::fs::File,
    path: PathBuf,
}

impl RunLock {
    /// Writes this process's id into the lock file, for a second run to name the holder.
    /// Done once every check has passed, so that a refused resume changes nothing.
    pub fn hold(mut self) -> Result<RunLock, RunError> {
        self.file.set_len(0).map_err(io(&self.path))?;
        writeln!(self.file, "{}", std::process::id()).map_err(io(&self.path))?;
        Ok(self)
    }
}

/// Tries to take a run directory's lock this many times, 20 ms apart.
const LOCK_ATTEMPTS: u32 = 10;

/// Takes the lock of the run directory `dir`, or says which process holds it.
fn lock(dir: &Path) -> Result<RunLock, RunError> {
    lock_directory(dir, LOCK_FILE, "segforce run")
}

/// Takes the lock of directory `dir` (the advisory lock of its file `lock_file`), or says
/// which process holds it: a `holder` (`segforce run`, `segforce campaign run`) writes it.
pub fn lock_directory(dir: &Path, lock_file: &str, holder: &str) -> Result<RunLock, RunError> {
    let path = dir.join(lock_file);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(&path)
        .map_err(io(&path))?;
    // `segforce campaign status` probes the lock for a moment: a run that meets the probe
    // tries again before it calls the directory taken.
    let mut attempt = 0;
    let taken = loop {
        match file.try_lock() {
            Err(std::fs::TryLockError::WouldBlock) if attempt < LOCK_ATTEMPTS => {
                attempt += 1;
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            taken => break taken,
        }
    };
    match taken {
        Ok(()) => Ok(RunLock { file, path }),
        Err(std::fs::TryLockError::WouldBlock) => {
            let holder_pid = std::fs::read_to_string(&path).unwrap_or_default();
            Err(RunError::Invalid(format!(
                "{} is in use by another {holder} (process {}): wait for it, or stop it",
                dir.display(),
                holder_pid.trim()
            )))
        }
        Err(std::fs::TryLockError::Error(e)) => Err(io(&path)(e)),
    }
}

/// Appends a line to the run's log.
pub fn log(run: &RunDir, line: &str) -> Result<(), RunError> {
    let path = run.root().join(LOG_FILE);
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(io(&path))?;
    writeln!(file, "{line}").map_err(io(&path))
}

/// Appends the samples since the last checkpoint to the raw tables, then writes the
/// checkpoint, which records the tables' lengths: a run stopped between the two appends
/// those rows again, the same, when it resumes.
pub(crate) fn checkpoint(
    run: &RunDir,
    system: &System,
    state: &mut RunState,
) -> Result<(), RunError> {
    state.recorder.append(run)?;
    let payload =
        postcard::to_allocvec(state).map_err(|e| RunError::Invalid(format!("checkpoint: {e}")))?;
    write_checkpoint(&checkpoint_path(run.root()), system, &payload)?;
    Ok(())
}

/// Whether `dir` is missing or empty: the only directories a new run starts in.
pub fn is_free(dir: &Path) -> bool {
    std::fs::read_dir(dir).map_or(!dir.exists(), |mut entries| entries.next().is_none())
}

/// Creates the run directory for `scenario` and returns it, locked, with the built system.
/// A directory that holds anything is refused: a run (finished or not) continues only with
/// [`resume`], and a folder of the user's own is never written into. A scenario whose
/// estimated cost passes `limits` is refused before anything is built.
pub fn start(
    scenario: &Scenario,
    dir: &Path,
    limits: &Limits,
) -> Result<(RunDir, System, RunState, RunLock), RunError> {
    // A run that died inside its first checkpoint (killed, or out of disk) left no result
    // and nothing to resume: its files go, and this run starts afresh.
    if !stillborn_run(dir)?.is_empty() {
        // Not while that run (or another) still holds the directory.
        let held = lock(dir)?;
        for path in &stillborn_run(dir)? {
            let removed = if path.is_dir() {
                std::fs::remove_dir(path)
            } else {
                std::fs::remove_file(path)
            };
            removed.map_err(io(path))?;
        }
        drop(held);
    }
    if !is_free(dir) {
        let why = if dir.join(SCENARIO_FILE).exists() || checkpoint_path(dir).exists() {
            "already holds a run: resume it with --resume, or choose another directory"
        } else {
            "is not empty and not a segforce run: choose another directory"
        };
        return Err(RunError::Invalid(format!("{} {why}", dir.display())));
    }
    // Build first, after the estimate: a scenario that cannot run leaves no directory behind.
    limits.check(&cost(scenario))?;
    let (system, mut state, report) = build(scenario)?;
    let run = RunDir::create(dir)?;
    let held = lock(dir)?;
    // Another run may have started here while this one was being built: with the lock
    // held, the directory must still hold nothing but the lock and an empty `snapshots`.
    let untouched = std::fs::read_dir(dir).map_err(io(dir))?.all(|entry| {
        entry.is_ok_and(|e| {
            e.file_name() == LOCK_FILE || (e.file_name() == "snapshots" && is_free(&e.path()))
        })
    });
    if !untouched {
        return Err(RunError::Invalid(format!(
            "{} was taken by another run while this one was being built: choose another \
             directory",
            dir.display()
        )));
    }
    let held = held.hold()?;
    let path = run.root().join(SCENARIO_FILE);
    segforce_samplers::write_atomically(&path, scenario.to_toml().as_bytes())?;
    log(
        &run,
        &format!(
            "segforce {} — {} flow, R = {}",
            env!("CARGO_PKG_VERSION"),
            scenario.flow.name(),
            scenario.intruder.size_ratio
        ),
    )?;
    log(
        &run,
        &format!(
            "{} particles ({} free); {report}",
            system.particles.len(),
            (0..system.particles.len())
                .filter(|&i| system.particles.is_free(i))
                .count()
        ),
    )?;
    log(
        &run,
        &format!("tangential scheme: {:?}", scenario.engine.tangential_scheme),
    )?;
    checkpoint(&run, &system, &mut state)?;
    Ok((run, system, state, held))
}

/// Whether `name` is one of a run's temporary files (`.NAME.PID.tmp`, written then renamed).
fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

/// The entries of `dir`, deepest first, if it holds a run that never wrote its first
/// checkpoint: its resolved scenario and no checkpoint, and nothing but what a run writes
/// before its first checkpoint (the log, the lock, the tables' first rows, the first
/// snapshot, temporary files). Empty otherwise: a directory with anything else in it is left
/// to [`start`]'s refusal.
fn stillborn_run(dir: &Path) -> Result<Vec<PathBuf>, RunError> {
    if !dir.join(SCENARIO_FILE).exists() || checkpoint_path(dir).exists() {
        return Ok(Vec::new());
    }
    let stems = [
        segforce_analysis::run_dir::PROFILES_RAW,
        segforce_analysis::run_dir::INTRUDER,
        segforce_analysis::run_dir::GLOBAL,
    ];
    let a_runs = |name: &str| {
        [SCENARIO_FILE, LOG_FILE, LOCK_FILE].contains(&name)
            || is_temporary(name)
            || stems.iter().any(|stem| {
                name.strip_prefix(stem)
                    .is_some_and(|rest| [".csv", ".parquet", ".units.csv"].contains(&rest))
            })
    };
    let entries = |dir: &Path| -> Result<Vec<(String, PathBuf)>, RunError> {
        std::fs::read_dir(dir)
            .map_err(io(dir))?
            .map(|entry| {
                let entry = entry.map_err(io(dir))?;
                Ok((
                    entry.file_name().to_string_lossy().into_owned(),
                    entry.path(),
                ))
            })
            .collect()
    };
    let mut found = Vec::new();
    for (name, path) in entries(dir)? {
        if name == "snapshots" && path.is_dir() {
            for (inner, inner_path) in entries(&path)? {
                let snapshot = ["particles", "frame", "cell"]
                    .iter()
                    .any(|stem| inner.starts_with(stem))
                    || is_temporary(&inner);
                if !snapshot {
                    return Ok(Vec::new());
                }
                found.push(inner_path);
            }
            found.push(path);
        } else if a_runs(&name) {
            found.push(path);
        } else {
            return Ok(Vec::new());
        }
    }
    Ok(found)
}

/// Reads a run directory written by [`start`] back, locked: scenario, system and state.
pub fn resume(
    dir: &Path,
    limits: &Limits,
) -> Result<(Scenario, RunDir, System, RunState, RunLock), RunError> {
    // A directory in use is refused at once, before its files are read: a run that is still
    // writing its first checkpoint holds the lock already. A missing lock file is created
    // only once every check has passed, so that a refused resume leaves nothing behind.
    let early = if dir.join(LOCK_FILE).exists() {
        Some(lock(dir)?)
    } else {
        None
    };
    if !checkpoint_path(dir).exists() {
        return Err(RunError::Invalid(format!(
            "{} holds no run checkpoint to resume",
            dir.display()
        )));
    }
    let run = RunDir::new(dir);
    let path = dir.join(SCENARIO_FILE);
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let scenario = segforce_scenario::parse(&text)?;
    limits.check(&cost(&scenario))?;
    let (system, payload) = read_checkpoint(&checkpoint_path(dir))?;
    let mut state: RunState = postcard::from_bytes(&payload).map_err(|e| {
        RunError::Invalid(format!(
            "{}: not a run checkpoint ({e})",
            checkpoint_path(dir).display()
        ))
    })?;
    if fingerprint(&scenario) != state.scenario_fingerprint {
        return Err(RunError::Invalid(format!(
            "{} was changed after the run started (its checkpoint was written under another \
             scenario): restore it, or start a new run",
            path.display()
        )));
    }
    if system.step >= state.end_step && run.summary_path().exists() {
        return Err(RunError::Invalid(format!(
            "{} holds a finished run: there is nothing to resume (`segforce analyze {}` \
             recomputes its summary)",
            dir.display(),
            dir.display()
        )));
    }
    state.recorder.check_tables(&run)?;
    let held = match early {
        Some(held) => held,
        None => lock(dir)?,
    };
    let held = held.hold()?;
    state.recorder.reopen(&run)?;
    state.read_window_forces(&scenario, &run)?;
    // A checkpoint that a kill interrupted left its temporary file: the lock is ours, so no
    // writer is behind it.
    for entry in std::fs::read_dir(dir).map_err(io(dir))?.flatten() {
        if is_temporary(&entry.file_name().to_string_lossy()) {
            std::fs::remove_file(entry.path()).map_err(io(&entry.path()))?;
        }
    }
    Ok((scenario, run, system, state, held))
}

/// Where a run directory's checkpoint lives.
pub fn checkpoint_path(dir: &Path) -> PathBuf {
    dir.join(CHECKPOINT_FILE)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A directory's lock is held until its holder lets go, and a second taker is told who
    /// holds it, in the words of the holder's kind.
    #[test]
    fn a_locked_directory_names_its_holder_until_released() {
        let dir = tempfile::tempdir().unwrap();
        let held = lock_directory(dir.path(), "campaign.lock", "segforce campaign run")
            .unwrap()
            .hold()
            .unwrap();
        let Err(RunError::Invalid(refusal)) =
            lock_directory(dir.path(), "campaign.lock", "segforce campaign run")
        else {
            panic!("a second taker got the lock");
        };
        let pid = std::process::id().to_string();
        assert!(
            refusal.contains("another segforce campaign run") && refusal.contains(&pid),
            "{refusal}"
        );
        drop(held);
        assert!(lock_directory(dir.path(), "campaign.lock", "segforce campaign run").is_ok());
    }
}
