//! What is sampled after a step: the intruder, the global series and the depth profile,
//! and the particle snapshots, each at its own interval from the start of the shear.

use crate::phase::follow_measured_flow;
use crate::state::RunState;
use crate::RunError;
use segforce_analysis::RunDir;
use segforce_engine::System;
use segforce_flows::bed::{BOTTOM_WALL, TOP_WALL};
use segforce_flows::physics;
use segforce_samplers::{
    depth_profile, sample_global, sample_intruder, write_cell, write_collection, write_dump,
    write_frame, write_vtp, ContactForce, VtkEncoding, Walls,
};
use segforce_scenario::Scenario;

/// The most memory the samples not yet in the tables may hold before they are appended,
/// between checkpoints [bytes]: a run's memory then does not grow with its wall time.
const PENDING_BYTES: usize = 1 << 20;

/// Samples due after the step just done.
pub fn sample(
    scenario: &Scenario,
    state: &mut RunState,
    system: &mut System,
    run: &RunDir,
) -> Result<(), RunError> {
    let step = system.step;
    if step < state.shear_start_step {
        return Ok(());
    }
    let since = step - state.shear_start_step;
    let walls = Walls {
        bottom: BOTTOM_WALL as usize,
        top: scenario.flow.has_top_wall().then_some(TOP_WALL as usize),
    };
    state.wall_force_sums[0] += system.bodies[BOTTOM_WALL as usize].force.z;
    if let Some(top) = system.bodies.get(TOP_WALL as usize) {
        state.wall_force_sums[1] += top.force.z;
    }
    state.wall_force_count += 1;
    if since.is_multiple_of(state.intruder_every) {
        for (k, &id) in state.intruder_ids.iter().enumerate() {
            let tether = state.tether(scenario, k);
            let s = sample_intruder(
                system,
                k as u32,
                id,
                tether.as_ref(),
                ContactForce::Recorded,
            )?;
            if scenario.time.target_error.is_some() && step >= state.averaging_start_step {
                let force = state.force_sample(scenario, k, &s);
                state.window_forces[k].push(force);
            }
            state.recorder.intruder.push(s);
        }
    }
    if since.is_multiple_of(state.profile_every) {
        let mut global = sample_global(system, &walls)?;
        // The instantaneous wall forces fluctuate by tens of per cent from step to step:
        // report their mean over the interval instead.
        let l = system.domain.hi - system.domain.lo;
        let (area, n) = (l.x * l.y, state.wall_force_count as f64);
        global.bottom_wall_pressure = -state.wall_force_sums[0] / n / area;
        if scenario.flow.has_top_wall() {
            global.top_wall_pressure = state.wall_force_sums[1] / n / area;
        }
        state.wall_force_sums = [0.0; 2];
        state.wall_force_count = 0;
        state.recorder.global.push(global);
        let profile = depth_profile(system, &state.bins)?;
        if physics(&scenario.flow)
            .imposed_profile(state.depth, scenario.bed.diameter)
            .is_none()
        {
            follow_measured_flow(&profile, system);
        }
        state.recorder.profiles.push(profile);
        // Rows appended between checkpoints are cut back and written again, the same, by a
        // resume from the last one (`Recorder::reopen`).
        if state.recorder.pending_bytes() >= PENDING_BYTES {
            state.recorder.append(run)?;
        }
    }
    if state.snapshot_every > 0 && since.is_multiple_of(state.snapshot_every) {
        let index = state.snapshot_times.len() as u64;
        let particles = run.snapshot_path(index);
        write_vtp(&particles, system, &state.intruder_ids, VtkEncoding::Base64)?;
        write_dump(&run.dump_path(index), system, &state.intruder_ids)?;
        if index == 0 {
            write_cell(&run.cell_path(), &system.domain)?;
        }
        let name = |path: &std::path::Path| {
            path.file_name()
                .expect("a file")
                .to_string_lossy()
                .into_owned()
        };
        let frame = run.frame_path(index);
        write_frame(&frame, &[&name(&particles), &name(&run.cell_path())])?;
        state.snapshot_times.push(system.time());
        let frames: Vec<(f64, String)> = state
            .snapshot_times
            .iter()
            .enumerate()
            .map(|(k, &t)| (t, name(&run.frame_path(k as u64))))
            .collect();
        write_collection(&run.collection_path(), &frames)?;
    }
    Ok(())
}
