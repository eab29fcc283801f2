//! Timing the production loop of a run against the bare engine step on the same state:
//! how much the samplers, the profiles, the tether, the lid and the checkpoints cost.

use crate::files::{resume, CHECKPOINT_FILE, SCENARIO_FILE};
use crate::phase::forcing;
use crate::runner::{run, Outcome, RunControl};
use crate::{Limits, RunError};
use segforce_analysis::run_dir::{GLOBAL, INTRUDER, PROFILES_RAW};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Particle-steps per second of the two loops over the same steps.
#[derive(Clone, Copy, Debug)]
pub struct ProductionTiming {
    pub particles: usize,
    /// The step the run's checkpoint holds, where both start.
    pub from_step: u64,
    /// Steps timed in each.
    pub steps: u64,
    /// The engine's step alone, with the run's forcing [particle-steps/s].
    pub engine: f64,
    /// The run's loop: samples, profiles, checkpoints every `checkpoint_interval`
    /// [particle-steps/s].
    pub production: f64,
    /// Neighbour-list builds in the engine's timed steps.
    pub rebuilds: u64,
}

/// A stopped run's checkpoint resumed from a scratch copy of what it continues (checkpoint,
/// scenario, raw tables), so that `dir` is only read; `purpose` ("time", "export") names
/// the caller in the error for a run that holds no checkpoint. The scratch folder lives as
/// long as the first value.
pub(crate) fn resume_scratch(
    dir: &Path,
    limits: &Limits,
    purpose: &str,
) -> Result<(tempfile::TempDir, Resumed), RunError> {
    let scratch_error =
        |e: std::io::Error| RunError::Invalid(format!("cannot make a scratch folder: {e}"));
    let scratch = tempfile::tempdir().map_err(scratch_error)?;
    let tables = [INTRUDER, GLOBAL, PROFILES_RAW].map(|stem| format!("{stem}.csv"));
    for name in [CHECKPOINT_FILE, SCENARIO_FILE]
        .into_iter()
        .chain(tables.iter().map(String::as_str))
    {
        let from = dir.join(name);
        if !from.exists() {
            return Err(RunError::Invalid(format!(
                "{} holds no {name}: {purpose} a run stopped part-way (`segforce run --stop-at-step`)",
                dir.display()
            )));
        }
        std::fs::copy(&from, scratch.path().join(name))
            .map_err(|e| RunError::Invalid(format!("cannot copy {}: {e}", from.display())))?;
    }
    // A resumed loop writes its snapshots there.
    std::fs::create_dir(scratch.path().join("snapshots")).map_err(scratch_error)?;
    let resumed = resume(scratch.path(), limits)?;
    Ok((scratch, resumed))
}

/// What [`resume`] gives back.
pub(crate) type Resumed = (
    segforce_scenario::Scenario,
    segforce_analysis::RunDir,
    segforce_engine::System,
    crate::RunState,
    crate::RunLock,
);

/// Steps between the runner's progress calls, which mark the production loop's timed part.
const PROGRESS_EVERY: u64 = 200;

/// Times `steps` steps after `warmup` untimed ones, first of the bare engine and then of the
/// run's own loop, both from the checkpoint of the (stopped) run in `dir`, on a scratch copy:
/// `dir` is only read. Both are rounded up to whole multiples of 200 steps; the run's loop
/// is timed between its progress reports, over 200 steps fewer.
pub fn time_production(
    dir: &Path,
    limits: &Limits,
    warmup: u64,
    steps: u64,
) -> Result<ProductionTiming, RunError> {
    let round = |n: u64| n.div_ceil(PROGRESS_EVERY).max(1) * PROGRESS_EVERY;
    let (warmup, steps) = (round(warmup), round(steps));
    let (_scratch, (scenario, run_dir, mut system, mut state, _lock)) =
        resume_scratch(dir, limits, "time")?;
    let from_step = system.step;
    let end = from_step + warmup + steps;
    if end > state.end_step {
        return Err(RunError::Invalid(format!(
            "the checkpoint in {} is at step {from_step}, {} steps from the run's end: fewer \
             than the {} to warm up and time; stop the run earlier",
            dir.display(),
            state.end_step - from_step,
            warmup + steps
        )));
    }
    let particles = system.particles.len();
    let rate = |seconds: f64| (particles as u64 * steps) as f64 / seconds;

    let mut engine = system.clone();
    let mut flow = forcing(&scenario, &state, &engine);
    engine.run(warmup, &mut flow)?;
    let builds = engine.neighbors.builds;
    let started = Instant::now();
    engine.run(steps, &mut flow)?;
    let engine_rate = rate(started.elapsed().as_secs_f64());
    let rebuilds = engine.neighbors.builds - builds;

    // The runner reports progress at whole multiples of 200 steps; the stop comes first.
    let mark = (from_step + warmup).next_multiple_of(PROGRESS_EVERY);
    let last = (end - 1) / PROGRESS_EVERY * PROGRESS_EVERY;
    let (mut marked, mut ended) = (None, None);
    let mut progress = |p: crate::runner::Progress| {
        if p.step == mark {
            marked = Some(Instant::now());
        }
        if p.step == last {
            ended = Some(Instant::now());
        }
    };
    let interrupt = AtomicBool::new(false);
    let outcome = run(
        &scenario,
        &run_dir,
        &mut system,
        &mut state,
        RunControl {
            interrupt: &interrupt,
            stop_at_step: Some(end),
            deadline: None,
            progress: &mut progress,
        },
    )?;
    let (Outcome::Stopped { .. }, Some(marked), Some(ended)) = (outcome, marked, ended) else {
        return Err(RunError::Invalid(
            "the run ended before its timed steps were done".into(),
        ));
    };
    let production =
        (particles as u64 * (last - mark)) as f64 / ended.duration_since(marked).as_secs_f64();
    Ok(ProductionTiming {
        particles,
        from_step,
        steps,
        engine: engine_rate,
        production,
        rebuilds,
    })
}
