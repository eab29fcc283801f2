//! The steady-state check when the averaging window opens: the drift of the lid height,
//! the segregation force (of the intruder height without a tether) and the kinetic energy
//! over the second half of the transient. The force's drift is judged against the noise of
//! its own mean over that half: a tethered intruder 0.2 d off at k = 100 N/m is 0.1 N,
//! several times F_seg, and no length limit can know that.

use crate::state::RunState;
use crate::RunError;
use segforce_analysis::statistics::{drift_limit, LineDrift, MeanEstimator};
use segforce_analysis::{
    each_global_sample, each_intruder_sample, RunDir, STEADY_KINETIC_ENERGY_DRIFT, STEADY_LID_DRIFT,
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
    /// Standard error of the mean of F_seg's noise about its fitted line over the same half
    /// [N], the scale its drift is judged against (NaN without a tether), of the same
    /// intruder.
    pub segregation_force_stderr: f64,
    /// Relative change of the kinetic energy [-].
    pub kinetic_energy_drift: f64,
    /// Limits used: 0.2 d for the lid (and for the intruder without a tether), F_seg's drift
    /// within the noise of a steady F_seg (`statistics::drift_limit`: 1.96 √12 of its
    /// standard errors for one intruder, more for several, so that a steady flow is flagged
    /// 5 % of the time), 10 % for the kinetic energy.
    pub steady: bool,
}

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
    // Two passes through the global table and as many through the intruder table as the
    // force's error needs: nothing of either is held.
    let (mut lid, mut kinetic_energy, mut ke_sum, mut ke_count) =
        (LineDrift::new(), LineDrift::new(), -0.0, 0usize);
    for pass in 0..2 {
        each_global_sample(run, |g| {
            if g.time >= from {
                lid.add(pass, g.time, g.top_wall_height);
                kinetic_energy.add(pass, g.time, g.kinetic_energy);
                if pass == 0 {
                    ke_sum += g.kinetic_energy;
                    ke_count += 1;
                }
            }
            Ok(())
        })?;
    }
    let lid_drift = if scenario.flow.has_top_wall() {
        lid.drift()
    } else {
        0.0
    };
    let kinetic_energy_drift = kinetic_energy.drift() / (ke_sum / ke_count.max(1) as f64);
    let tethered: Vec<bool> = (0..state.intruder_ids.len())
        .map(|k| state.tether(scenario, k).is_some())
        .collect();
    // Each intruder's height drift, and its F_seg's drift and error (finite samples).
    let mut height = vec![LineDrift::new(); tethered.len()];
    let mut force = vec![LineDrift::new(); tethered.len()];
    // F_seg's noise about its fitted line, whose mean's error the drift is judged against.
    let mut force_noise = vec![MeanEstimator::new(); tethered.len()];
    let mut pass = 0;
    while pass < 2 || force_noise.iter().any(MeanEstimator::wants_pass) {
        each_intruder_sample(run, |s| {
            let k = s.intruder as usize;
            if s.time < from || k >= tethered.len() {
                return Ok(());
            }
            if pass < 2 {
                height[k].add(pass, s.time, s.z);
            }
            if tethered[k] && s.segregation_force.is_finite() {
                if pass < 2 {
                    force[k].add(pass, s.time, s.segregation_force);
                } else if force_noise[k].wants_pass() {
                    force_noise[k].add(force[k].residual(s.time, s.segregation_force));
                }
            }
            Ok(())
        })?;
        if pass >= 2 {
            force_noise
                .iter_mut()
                .filter(|e| e.wants_pass())
                .for_each(MeanEstimator::end_pass);
        }
        pass += 1;
    }
    let interval = state.intruder_every as f64 * dt;
    let d = scenario.bed.diameter;
    let tests = tethered.iter().filter(|&&t| t).count();
    // Each intruder's drifts, and how far they are from steady (1 at the limit).
    let intruders = force_noise.into_iter().enumerate().map(|(k, noise)| {
        let intruder_drift = height[k].drift();
        let (force_drift, force_stderr, limit) = match noise.finish(interval) {
            Some(e) if tethered[k] => {
                let stderr = e.stderr.max(e.block_stderr);
                let limit = drift_limit(stderr, e.effective_samples, tests);
                (force[k].drift(), stderr, limit)
            }
            _ => (f64::NAN, f64::NAN, f64::NAN),
        };
        let distance = if limit.is_finite() {
            force_drift.abs() / limit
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
