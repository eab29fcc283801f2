//! The runner's state beside the engine's.

use crate::steady::SteadyState;
use crate::RunError;
use segforce_analysis::{each_intruder_sample, Recorder, RunDir, TargetOutcome};
use segforce_samplers::IntruderSample;
use segforce_samplers::{BinGrid, Tether};
use segforce_scenario::Scenario;
use serde::{Deserialize, Serialize};

/// Everything needed to continue a run, besides the engine's state.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RunState {
    /// SHA-256 of the resolved scenario the run started with (hex): a resume under another
    /// is refused.
    pub scenario_fingerprint: String,
    /// Each intruder's stable particle id, in the order of the scenario's placements.
    pub intruder_ids: Vec<u32>,
    /// Height of the bottom wall plane [m].
    pub z_bottom: f64,
    /// Height of the top wall plane (or the top of the fill) when the bed was built [m].
    pub z_top_built: f64,
    /// Depth h measured when the shear started [m]; NaN before.
    pub depth: f64,
    /// Each intruder's tether anchor z₀ [m]; NaN before shear starts (the intruders settle
    /// with the bed).
    pub anchors: Vec<f64>,
    pub shear_start_step: u64,
    pub averaging_start_step: u64,
    /// The window's end so far: a run to a target error moves it on, up to `max_end_step`.
    pub end_step: u64,
    /// The end of the longest window (`end_step` without a target error).
    pub max_end_step: u64,
    /// How a run to a target error ended its window; None before, or without a target.
    pub target: Option<TargetOutcome>,
    /// Steps between samples.
    pub intruder_every: u64,
    pub profile_every: u64,
    pub snapshot_every: u64,
    /// The time of each particle snapshot written so far [s], for the `.pvd` series.
    pub snapshot_times: Vec<f64>,
    pub bins: BinGrid,
    /// Sums of the walls' normal forces (bottom, top) [N] and their count since the last
    /// global sample: wall pressures are reported as means over the sampling interval.
    pub wall_force_sums: [f64; 2],
    pub wall_force_count: u64,
    /// The steady-state check made when averaging started.
    pub steady_state: Option<SteadyState>,
    pub recorder: Recorder,
    /// For a run to a target error, each intruder's F_seg series through the window so far
    /// (the spring's, or the contact force without a tether): not saved, but read back
    /// from the intruder table on resume.
    #[serde(skip)]
    pub window_forces: Vec<Vec<f64>>,
}

/// The SHA-256 (hex) of `scenario`'s resolved form.
pub fn fingerprint(scenario: &Scenario) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(scenario.to_toml().as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl RunState {
    /// Intruder `k`'s tether once the shear has started (the intruders settle with the bed
    /// before), and where the scenario has one (k > 0).
    pub fn tether(&self, scenario: &Scenario, k: usize) -> Option<Tether> {
        let anchor = self.anchors[k];
        (!anchor.is_nan() && scenario.intruder.spring_stiffness > 0.0).then_some(Tether {
            stiffness: scenario.intruder.spring_stiffness,
            anchor,
        })
    }
}

impl RunState {
    /// The F_seg sample of intruder `k` that a run to a target error judges.
    pub fn force_sample(&self, scenario: &Scenario, k: usize, sample: &IntruderSample) -> f64 {
        if self.tether(scenario, k).is_some() {
            sample.segregation_force
        } else {
            sample.contact_force.z
        }
    }

    /// Fills [`RunState::window_forces`] from the run's intruder table, for a run to a
    /// target error resumed in its window.
    pub fn read_window_forces(
        &mut self,
        scenario: &Scenario,
        run: &RunDir,
    ) -> Result<(), RunError> {
        self.window_forces = vec![Vec::new(); self.intruder_ids.len()];
        if scenario.time.target_error.is_none() {
            return Ok(());
        }
        let from = self.averaging_start_step as f64 * scenario.time.time_step;
        let mut forces = std::mem::take(&mut self.window_forces);
        each_intruder_sample(run, |s| {
            let k = s.intruder as usize;
            if s.time >= from && k < forces.len() {
                forces[k].push(self.force_sample(scenario, k, &s));
            }
            Ok(())
        })?;
        self.window_forces = forces;
        Ok(())
    }
}
