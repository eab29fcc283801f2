//! A run to a target error: once the least averaging window has passed, F_seg's standard
//! error is checked every tenth of it, and the window ends when the error first meets the
//! target or the longest window is reached (docs/walls-and-flows.md §9).

use crate::files::log;
use crate::setup::steps;
use crate::state::RunState;
use crate::RunError;
use segforce_analysis::{mean_estimate, pooled_series, RunDir, TargetOutcome};
use segforce_engine::System;
use segforce_scenario::{defaults, Scenario};

/// The largest standard error of F_seg over the window so far [N]: of each lone intruder,
/// and of the pooled force of each tether height with several (the larger of Zhang's and
/// the blocking error, as the summary reports); NaN while a series is too short.
pub fn largest_force_error(scenario: &Scenario, state: &RunState) -> f64 {
    let heights = &scenario.intruder.tether_heights;
    let series = &state.window_forces;
    let interval = state.intruder_every as f64 * scenario.time.time_step;
    let mut distinct = heights.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    distinct
        .iter()
        .map(|&height| {
            let members: Vec<&[f64]> = (0..heights.len())
                .filter(|&k| heights[k] == height)
                .map(|k| &series[k][..])
                .collect();
            mean_estimate(&pooled_series(&members), interval)
                .map_or(f64::NAN, |e| e.stderr.max(e.block_stderr))
        })
        .fold(
            0.0,
            |worst: f64, e| if e.is_nan() { e } else { worst.max(e) },
        )
}

/// At the end of the window so far: whether the run goes on (the window is extended by a
/// check interval) or ends (no target, the error met, or the longest window reached, which
/// is logged and kept in `state.target`).
pub fn extend_to_target(
    scenario: &Scenario,
    state: &mut RunState,
    system: &System,
    run: &RunDir,
) -> Result<bool, RunError> {
    let Some(target_error) = scenario.time.target_error else {
        return Ok(false);
    };
    if state.target.is_some() {
        return Ok(false);
    }
    let error = largest_force_error(scenario, state);
    let met = error <= target_error;
    let dt = scenario.time.time_step;
    if met || state.end_step >= state.max_end_step {
        let averaging = (state.end_step - state.averaging_start_step) as f64 * dt;
        log(
            run,
            &format!(
                "t = {:.4} s: F_seg's standard error {error:.3e} N {} the target {target_error:.3e} N after {averaging:.3} s of averaging",
                system.time(),
                if met {
                    "meets"
                } else {
                    "has not met, at the longest window, "
                }
            ),
        )?;
        state.target = Some(TargetOutcome {
            target_error,
            error,
            met,
            averaging,
        });
        return Ok(false);
    }
    let check = steps(
        defaults::time::TARGET_CHECK_FRACTION * scenario.time.averaging,
        dt,
    )
    .max(1);
    state.end_step = (state.end_step + check).min(state.max_end_step);
    Ok(true)
}
