//! The run loop: steps from the current state to the end (or until stopped), with the
//! phase changes, the samples, the checkpoints and, at the end, the analysis.

use crate::files::{checkpoint, log};
use crate::phase::{self, follow_depth, forcing, settled_kinetic_energy, start_shear, Phase};
use crate::sampling::sample;
use crate::state::RunState;
use crate::steady::steady_state;
use crate::target::extend_to_target;
use crate::RunError;
use segforce_analysis::{
    analyze, AnalysisOptions, IntruderInfo, Recorder, RunDir, RunInfo, Summary,
};
use segforce_engine::System;
use segforce_scenario::{defaults, Scenario};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What the caller sees while a run goes on.
pub struct Progress<'a> {
    pub step: u64,
    pub end_step: u64,
    pub time: f64,
    pub phase: &'a str,
}

/// How a call to [`run`] ended.
pub enum Outcome {
    Finished(Box<Summary>),
    /// Stopped on request (interrupt or `stop_at_step`), checkpoint written.
    Stopped {
        step: u64,
    },
}

/// Options of one call.
pub struct RunControl<'a> {
    /// Set from a signal handler: checkpoint and stop at the next step.
    pub interrupt: &'a AtomicBool,
    /// Stop (with a checkpoint) once this step is reached.
    pub stop_at_step: Option<u64>,
    /// Stop (with a checkpoint) once this wall-clock time is reached: ahead of a cluster's
    /// time limit.
    pub deadline: Option<Instant>,
    /// Called every few hundred steps.
    pub progress: &'a mut dyn FnMut(Progress),
}

/// Runs from the current state to the end (or until stopped), then analyzes.
pub fn run(
    scenario: &Scenario,
    run: &RunDir,
    system: &mut System,
    state: &mut RunState,
    control: RunControl,
) -> Result<Outcome, RunError> {
    let mut last_checkpoint = Instant::now();
    let started_at = system.step;
    // Built again only when the phase changes, not every step.
    let mut flow = forcing(scenario, state, system);
    let mut flow_phase = Phase::at(state, system.step);
    let _spinning = segforce_engine::SpinningWorkers::start();
    loop {
        if system.step >= state.end_step && !extend_to_target(scenario, state, system, run)? {
            break;
        }
        if system.step == state.shear_start_step && state.depth.is_nan() {
            let settled = settled_kinetic_energy(scenario, system);
            start_shear(scenario, state, system);
            log(
                run,
                &format!(
                    "t = {:.4} s: shear starts, h = {:.2} d, z₀ = {} d above the bottom wall; \
                     the settled bed's kinetic energy is {settled:.1e} m g d per particle",
                    system.time(),
                    state.depth / scenario.bed.diameter,
                    anchors(state, scenario.bed.diameter, 2)
                ),
            )?;
            if let Some(warning) = phase::runaway_warning(scenario, system) {
                log(run, &warning)?;
            }
            let span = defaults::sampling::PROFILE_SPAN * scenario.domain[2];
            if state.depth > span * scenario.bed.diameter {
                log(
                    run,
                    &format!(
                        "WARNING: the bed is deeper than the profile's bins ({span:.1} d): \
                         it has not settled; lengthen time.settling"
                    ),
                )?;
            }
        }
        if system.step == state.averaging_start_step && state.steady_state.is_none() {
            let d = scenario.bed.diameter;
            log(
                run,
                &format!(
                    "t = {:.4} s: flow depth h = {:.3} d held from here (it followed the bed \
                     through the transient), z₀ = {} d above the bottom wall",
                    system.time(),
                    state.depth / d,
                    anchors(state, d, 3)
                ),
            )?;
            // The transient's samples are read back from the tables.
            state.recorder.append(run)?;
            let s = steady_state(scenario, state, run)?;
            log(run, &format!(
                "t = {:.4} s: averaging starts; over the transient's second half the lid moved {:.3} d, the intruder {:.3} d, F_seg {:+.2e} N (its standard error there {:.2e} N), the kinetic energy {:+.1} %: {}",
                system.time(), s.lid_drift / scenario.bed.diameter, s.intruder_drift / scenario.bed.diameter, s.segregation_force_drift, s.segregation_force_stderr, 100.0 * s.kinetic_energy_drift,
                if s.steady { "steady" } else { "NOT STEADY: the averaging window starts before steady state" }
            ))?;
            state.steady_state = Some(s);
        }
        if Phase::at(state, system.step) != flow_phase {
            flow = forcing(scenario, state, system);
            flow_phase = Phase::at(state, system.step);
        }
        if let Err(e) = system.step(&mut flow) {
            log(run, &format!("stopped: {e}; the last checkpoint is kept"))?;
            state.recorder.append(run)?;
            Recorder::write_parquet(run)?;
            return Err(e.into());
        }
        sample(scenario, state, system, run)?;
        // Through the transient (the shear has started: h is set), at each profile snapshot.
        let since_shear = system.step.saturating_sub(state.shear_start_step);
        if system.step > state.shear_start_step
            && system.step < state.averaging_start_step
            && since_shear.is_multiple_of(state.profile_every)
        {
            follow_depth(scenario, state, system);
            flow = forcing(scenario, state, system);
        }
        let interrupted = control.interrupt.load(Ordering::Relaxed);
        let out_of_time = control.deadline.is_some_and(|d| Instant::now() >= d);
        let stop = out_of_time || control.stop_at_step.is_some_and(|s| system.step >= s);
        if interrupted
            || stop
            || last_checkpoint.elapsed().as_secs_f64() >= scenario.sampling.checkpoint_interval
        {
            checkpoint(run, system, state)?;
            last_checkpoint = Instant::now();
            if interrupted || stop {
                log(
                    run,
                    &format!(
                        "t = {:.4} s: stopped at step {} {}, checkpoint written",
                        system.time(),
                        system.step,
                        if out_of_time {
                            "at its wall-time limit"
                        } else {
                            "on request"
                        }
                    ),
                )?;
                return Ok(Outcome::Stopped { step: system.step });
            }
        }
        if system.step.is_multiple_of(200) || system.step == state.end_step {
            (control.progress)(Progress {
                step: system.step,
                end_step: state.end_step,
                time: system.time(),
                phase: phase::name(state, system.step),
            });
        }
    }
    if system.step > started_at || !run.summary_path().exists() {
        checkpoint(run, system, state)?;
    }
    Recorder::write_parquet(run)?;
    let steady = state.steady_state.clone();
    run.write_run_info(&RunInfo {
        bed_diameter: scenario.bed.diameter,
        bed_density: scenario.bed.density,
        size_ratio: scenario.intruder.size_ratio,
        density_ratio: scenario.intruder.density_ratio,
        intruders: state
            .intruder_ids
            .iter()
            .enumerate()
            .map(|(k, &id)| IntruderInfo {
                id,
                mass: system.particles.mass[system.particles.index_of(id).expect("intruder")],
                tether_height: scenario.intruder.tether_heights[k],
                tether: state.tether(scenario, k),
            })
            .collect(),
        gravity_z: -scenario.flow.gravity()[2],
        bins: state.bins,
        intruder_interval: state.intruder_every as f64 * scenario.time.time_step,
        profile_interval: state.profile_every as f64 * scenario.time.time_step,
        steady_start: state.averaging_start_step as f64 * scenario.time.time_step,
        coefficients: "jing2021".into(),
        steady_state_warning: steady.filter(|s| !s.steady).map(|s| {
            format!(
                "NOT STEADY: the averaging window starts before steady state (lid drift {:.3e} m, intruder drift {:.3e} m, F_seg drift {:+.3e} N against its standard error {:.3e} N, kinetic energy drift {:+.1} % over the transient's second half)",
                s.lid_drift, s.intruder_drift, s.segregation_force_drift, s.segregation_force_stderr, 100.0 * s.kinetic_energy_drift
            )
        }),
        recorded: Some(state.recorder.counts()),
        flow_depth: Some(state.depth),
        target: state.target.clone(),
    })?;
    let summary = analyze(run, &AnalysisOptions::default())?;
    for warning in &summary.warnings {
        log(run, &format!("warning: {warning}"))?;
    }
    log(
        run,
        &format!(
            "done at t = {:.4} s; summary in {}",
            system.time(),
            run.summary_path().display()
        ),
    )?;
    Ok(Outcome::Finished(Box::new(summary)))
}

/// The tethers' anchors above the bottom wall in bed diameters `d`, to `decimals`: one
/// number, or the distinct ones separated by commas.
fn anchors(state: &RunState, d: f64, decimals: usize) -> String {
    let mut heights: Vec<String> = state
        .anchors
        .iter()
        .map(|a| format!("{:.decimals$}", (a - state.z_bottom) / d))
        .collect();
    heights.dedup();
    heights.join(", ")
}
