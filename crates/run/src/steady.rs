//! The steady-state check when the averaging window opens: the drift of the lid height,
//! the segregation force (of the intruder height without a tether) and the kinetic energy
//! over the second half of the transient. The force's drift is judged against its own
//! standard error over that half: a tethered intruder 0.2 d off at k = 100 N/m is 0.1 N,
//! several times F_seg, and no length limit can know that.

use crate::state::RunState;
use crate::RunError;
use segforce_analysis::statistics::drift;
use segforce_analysis::{
    each_global_sample, each_intruder_sample, mean_estimate, RunDir, STEADY_KINETIC_ENERGY_DRIFT,
    STEADY_LID_DRIFT,
};
use segforce_scenario::Scenario;
use serde::{Deserialize, Serialize};

/// Drifts over the second half of the transient, each against its limit.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SteadyState {
    /// Change of the lid height [m] (zero without a lid).
    pub lid_drift: f64,
    /// Change of the intruder height [m]; of several intruders, the one furthest from
    /// steady.
    pub intruder_drift: f64,
    /// Change of the spring's F_seg [N] (NaN without a tether), of the same intruder.
    pub segregation_force_drift: f64,
    /// Standard error of F_seg's mean over the same half [N], the scale its drift is
    /// judged against (NaN without a tether), of the same intruder.
    pub segregation_force_stderr: f64,
    /// Relative change of the kinetic energy [-].
    pub kinetic_energy_drift: f64,
    /// Limits used: 0.2 d for the lid (and for the intruder without a tether), F_seg's drift
    /// within [`FORCE_DRIFT_STDERRS`] of its standard errors, 10 % for the kinetic energy.
    pub steady: bool,
}

/// F_seg may drift over the transient's second half by this many of its standard errors
/// there: more is a trend the noise does not explain.
pub const FORCE_DRIFT_STDERRS: f64 = 2.0;

/// The steady-state check over the second half of the transient, from the samples the run's
/// tables hold (appended up to now).
pub fn steady_state(
    scenario: &Scenario,
    state: &RunState,
    run: &RunDir,
) -> Result<SteadyState, RunError> {
    let dt = scenario.time.time_step;
    let from = (state.shear_start_step + (state.averaging_start_step - state.shear_start_step) / 2)
        as f64
        * dt;
    let mut global = Vec::new();
    each_global_sample(run, |g| {
        if g.time >= from {
            global.push(g);
        }
        Ok(())
    })?;
    let mut recent = Vec::new();
    each_intruder_sample(run, |s| {
        if s.time >= from {
            recent.push(s);
        }
        Ok(())
    })?;
    let lid_drift = if scenario.flow.has_top_wall() {
        drift(global.iter().map(|g| (g.time, g.top_wall_height)))
    } else {
        0.0
    };
    let mean_ke = global.iter().map(|g| g.kinetic_energy).sum::<f64>() / global.len().max(1) as f64;
    let kinetic_energy_drift = drift(global.iter().map(|g| (g.time, g.kinetic_energy))) / mean_ke;
    let d = scenario.bed.diameter;
    // Each intruder's drifts, and how far they are from steady (1 at the limit).
    let intruders = (0..state.intruder_ids.len()).map(|k| {
        let samples = || recent.iter().filter(move |s| s.intruder as usize == k);
        let intruder_drift = drift(samples().map(|s| (s.time, s.z)));
        let (force_drift, force_stderr) = if state.tether(scenario, k).is_some() {
            let (t, force): (Vec<f64>, Vec<f64>) = samples()
                .filter(|s| s.segregation_force.is_finite())
                .map(|s| (s.time, s.segregation_force))
                .unzip();
            let interval = state.intruder_every as f64 * dt;
            let stderr =
                mean_estimate(&force, interval).map_or(f64::NAN, |e| e.stderr.max(e.block_stderr));
            (drift(t.into_iter().zip(force)), stderr)
        } else {
            (f64::NAN, f64::NAN)
        };
        let distance = if force_stderr.is_finite() {
            force_drift.abs() / (FORCE_DRIFT_STDERRS * force_stderr)
        } else {
            intruder_drift.abs() / (STEADY_LID_DRIFT * d)
        };
        (distance, intruder_drift, force_drift, force_stderr)
    });
    let (distance, intruder_drift, segregation_force_drift, segregation_force_stderr) = intruders
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((0.0, 0.0, f64::NAN, f64::NAN));
    let intruder_steady = distance <= 1.0;
    let steady = lid_drift.abs() < STEADY_LID_DRIFT * d
        && intruder_steady
        && kinetic_energy_drift.abs() < STEADY_KINETIC_ENERGY_DRIFT;
    Ok(SteadyState {
        lid_drift,
        intruder_drift,
        segregation_force_drift,
        segregation_force_stderr,
        kinetic_energy_drift,
        steady,
    })
}
