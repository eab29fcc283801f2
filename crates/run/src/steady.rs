//! The steady-state check when the averaging window opens: the drift of the lid height,
//! the intruder height and the kinetic energy over the second half of the transient.

use crate::state::RunState;
use segforce_model::fit::fit_line;
use segforce_scenario::Scenario;
use serde::{Deserialize, Serialize};

/// Drifts over the second half of the transient, each against its limit.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SteadyState {
    /// Change of the lid height [m] (zero without a lid).
    pub lid_drift: f64,
    /// Change of the intruder height [m].
    pub intruder_drift: f64,
    /// Relative change of the kinetic energy [-].
    pub kinetic_energy_drift: f64,
    /// Limits used: 0.2 d for heights, 10 % for the kinetic energy.
    pub steady: bool,
}

/// The least-squares slope of a series times its span: its drift, insensitive to the
/// fluctuations; NaN for fewer than three points.
fn drift(series: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (t, v): (Vec<f64>, Vec<f64>) = series.unzip();
    match (fit_line(&t, &v), t.first(), t.last()) {
        (Ok(fit), Some(first), Some(last)) => fit.slope * (last - first),
        _ => f64::NAN,
    }
}

/// The steady-state check over the second half of the transient.
pub fn steady_state(scenario: &Scenario, state: &RunState) -> SteadyState {
    let dt = scenario.time.time_step;
    let from = (state.shear_start_step + (state.averaging_start_step - state.shear_start_step) / 2)
        as f64
        * dt;
    let global: Vec<_> = state
        .recorder
        .global
        .iter()
        .filter(|g| g.time >= from)
        .collect();
    let lid_drift = if scenario.flow.has_top_wall() {
        drift(global.iter().map(|g| (g.time, g.top_wall_height)))
    } else {
        0.0
    };
    let mean_ke = global.iter().map(|g| g.kinetic_energy).sum::<f64>() / global.len().max(1) as f64;
    let kinetic_energy_drift = drift(global.iter().map(|g| (g.time, g.kinetic_energy))) / mean_ke;
    let intruder_drift = drift(
        state
            .recorder
            .intruder
            .iter()
            .filter(|s| s.time >= from)
            .map(|s| (s.time, s.z)),
    );
    let d = scenario.bed.diameter;
    let steady = lid_drift.abs() < 0.2 * d
        && intruder_drift.abs() < 0.2 * d
        && kinetic_energy_drift.abs() < 0.1;
    SteadyState {
        lid_drift,
        intruder_drift,
        kinetic_energy_drift,
        steady,
    }
}
