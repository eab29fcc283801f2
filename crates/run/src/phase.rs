//! The run's phases and what each one applies: gravity, the flow's forcing and, when the
//! shear starts, the flow depth, the tether's anchor and the flow's own start.

use crate::state::RunState;
use segforce_engine::{ReferenceFlow, System, Vec3};
use segforce_flows::bed::{POUR_GRAVITY, SETTLING_DRAG_TIME, TOP_WALL};
use segforce_flows::{physics, FlowForcing, LidDrive, StabilizingForce, TetheredIntruder};
use segforce_scenario::Scenario;

/// Fraction of the settling time with the settling drag on.
pub(crate) const DRAG_FRACTION: f64 = 0.7;

/// What the forcing depends on at a step: whether the shear has started, whether the
/// settling drag is still on. The forcing changes only when this does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Phase {
    pub sheared: bool,
    pub drag: bool,
}

impl Phase {
    pub fn at(state: &RunState, step: u64) -> Phase {
        let drag_until = (DRAG_FRACTION * state.shear_start_step as f64) as u64;
        Phase {
            sheared: step >= state.shear_start_step,
            drag: step < drag_until,
        }
    }
}

/// The phase's name for progress displays.
pub fn name(state: &RunState, step: u64) -> &'static str {
    if step < state.shear_start_step {
        "settling"
    } else if step < state.averaging_start_step {
        "transient"
    } else {
        "averaging"
    }
}

/// Gravity for the phase: the full tilted vector once sheared; while settling along −z only,
/// the flow's g_z or [`POUR_GRAVITY`], whichever is stronger.
pub fn gravity(scenario: &Scenario, sheared: bool) -> Vec3 {
    let [gx, gy, gz] = scenario.flow.gravity();
    if sheared {
        Vec3::new(gx, gy, gz)
    } else {
        Vec3::new(0.0, 0.0, gz.min(-POUR_GRAVITY))
    }
}

/// The forcing of the run at its current phase: a function of scenario and state only.
pub fn forcing(scenario: &Scenario, state: &RunState, system: &System) -> FlowForcing {
    let shear_start = state.shear_start_step as f64 * scenario.time.time_step;
    let phase = Phase::at(state, system.step);
    let tethers = (0..state.intruder_ids.len())
        .filter_map(|k| {
            state.tether(scenario, k).map(|tether| TetheredIntruder {
                id: state.intruder_ids[k],
                tether,
            })
        })
        .collect();
    let flow = physics(&scenario.flow);
    let d = scenario.bed.diameter;
    let stabilizing = if phase.sheared {
        flow.imposed_profile(state.depth, d)
            .map(|(profile, coefficient)| StabilizingForce {
                profile,
                coefficient,
                z_bottom: state.z_bottom,
            })
    } else {
        None
    };
    // h is measured when the shear starts: before, nothing depends on it.
    let lid = phase
        .sheared
        .then(|| flow.lid_speed(state.depth, d))
        .flatten()
        .map(|speed| LidDrive {
            body: TOP_WALL,
            speed,
        });
    FlowForcing {
        stabilizing,
        lid,
        tethers,
        shear_start,
        ramp_time: scenario.time.shear_ramp,
        settling_drag: phase.drag.then_some(SETTLING_DRAG_TIME),
        fraction: 0.0,
    }
}

/// Kinetic energy of the free particles per particle, in units of the energy m g d of a
/// mean particle falling one diameter under the pour's gravity [-].
pub fn settled_kinetic_energy(scenario: &Scenario, system: &System) -> f64 {
    let b = scenario.bed;
    let p = &system.particles;
    let free = (0..p.len()).filter(|&i| p.is_free(i)).count().max(1);
    let mass = b.density * std::f64::consts::PI / 6.0 * b.diameter.powi(3);
    system.kinetic_energy() / free as f64 / (mass * -gravity(scenario, false).z * b.diameter)
}

/// Height of the top of a free-surface bed: the mean height of the highest 5 % of the
/// free particles' tops [m].
fn surface_height(system: &System) -> f64 {
    let p = &system.particles;
    let mut tops: Vec<f64> = (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| p.position[i].z + p.radius[i])
        .collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let n = (tops.len() / 20).max(1);
    tops[..n].iter().sum::<f64>() / n as f64
}

/// Time constant of the flow depth's relaxation towards the bed's depth through the
/// transient [s]: the sheared bed dilates over a few tenths of a second (1.9 d to 2.7 d in
/// the default bed), and h, with the imposed profile, the lid's speed and the tether's
/// anchor, follows it; from the averaging window on, h is held.
pub const DEPTH_RELAXATION_TIME: f64 = 0.1;

/// The bed's depth now [m]: the lid's plane, or the free surface, above the bottom wall's
/// plane.
fn current_depth(scenario: &Scenario, state: &RunState, system: &System) -> f64 {
    if scenario.flow.has_top_wall() {
        state.z_top_built + system.bodies[TOP_WALL as usize].displacement.z - state.z_bottom
    } else {
        surface_height(system) - state.z_bottom
    }
}

/// Sets the flow depth h [m] and what follows from it: the tethers' anchors z₀ and the
/// imposed profile as the neighbour list's reference flow (the lid's speed and the
/// stabilizing force follow in [`forcing`]).
fn set_depth(scenario: &Scenario, state: &mut RunState, system: &mut System, depth: f64) {
    state.depth = depth;
    for (anchor, height) in state
        .anchors
        .iter_mut()
        .zip(&scenario.intruder.tether_heights)
    {
        *anchor = state.z_bottom + height * depth;
    }
    if let Some((profile, _)) =
        physics(&scenario.flow).imposed_profile(depth, scenario.bed.diameter)
    {
        system.set_reference_flow(Some(profile.reference_flow(state.z_bottom)));
    }
}

/// Starts the shear: measures h, anchors the tether, sets the imposed profile as the
/// neighbour list's reference flow, switches to the flow's gravity and to the lid's own
/// damping, and lets the flow start.
pub fn start_shear(scenario: &Scenario, state: &mut RunState, system: &mut System) {
    let depth = current_depth(scenario, state, system);
    set_depth(scenario, state, system, depth);
    system.gravity = gravity(scenario, true);
    let l = system.domain.hi - system.domain.lo;
    if let (Some(zc), Some(lid)) = (
        system
            .bodies
            .get_mut(TOP_WALL as usize)
            .and_then(|b| b.z_control.as_mut()),
        scenario.lid,
    ) {
        // The strong settling damping would hold P₀ + c ż while the bed dilates under shear.
        zc.damping = lid.damping * l.x * l.y;
    }
    physics(&scenario.flow).start_shear(
        &mut system.particles,
        state.z_bottom,
        depth,
        scenario.bed.diameter,
    );
}

/// Through the transient, at each profile snapshot: relaxes h towards the bed's depth with
/// [`DEPTH_RELAXATION_TIME`]. The caller rebuilds the forcing.
pub fn follow_depth(scenario: &Scenario, state: &mut RunState, system: &mut System) {
    let interval = state.profile_every as f64 * scenario.time.time_step;
    let weight = interval / (DEPTH_RELAXATION_TIME + interval);
    let depth = state.depth + weight * (current_depth(scenario, state, system) - state.depth);
    set_depth(scenario, state, system, depth);
}

/// The measured mean streamwise velocity as the neighbour list's reference flow (for flows
/// whose profile is not imposed): any reference keeps the list exact, a close one keeps
/// rebuilds rare.
pub fn follow_measured_flow(profile: &segforce_samplers::Profile, system: &mut System) {
    let (z, u): (Vec<f64>, Vec<f64>) = profile
        .z
        .iter()
        .zip(&profile.points)
        .filter(|(_, p)| p.mass_density > 0.0)
        .map(|(&z, p)| (z, p.velocity.x))
        .unzip();
    if z.len() >= 2 {
        system.set_reference_flow(Some(ReferenceFlow { z, u }));
    }
}

/// The largest inertial number of a dense flow here: the top of the study's range
/// (0.004 to 0.44, paper §2.3), rounded up.
const DENSE_INERTIAL_NUMBER: f64 = 0.5;

/// Why a bed between a lid at `overburden_pressure` P₀ [Pa] and the bottom wall cannot flow
/// steadily as a dense flow, if it cannot: its weight along the flow per area `weight_x` [Pa]
/// exceeds what friction at both walls can hold while the flow stays dense, μ P₀ at the lid
/// and μ (P₀ + `weight_z`) at the bottom (`weight_z` its weight along −z per area), with μ the
/// reference μ(I) (docs/model.md §6) at I = 0.5, 0.58. No dense shear profile balances it, and
/// the bed accelerates.
pub fn runaway(weight_x: f64, weight_z: f64, overburden_pressure: f64) -> Option<String> {
    let mu = segforce_model::rheology::MuIRheology::default().friction(DENSE_INERTIAL_NUMBER);
    let held = mu * (2.0 * overburden_pressure + weight_z);
    (weight_x.abs() > held).then(|| {
        format!(
            "WARNING: the bed's weight along the flow, {:.2} kPa per area, is more than friction \
             at both walls can hold at P0 = {overburden_pressure} Pa while the flow stays dense \
             ({:.2} kPa at mu = {mu:.2}, the reference mu(I) at I = {DENSE_INERTIAL_NUMBER}): the \
             bed will accelerate instead of reaching a steady state; lower the gravity along \
             the flow or raise P0",
            weight_x.abs() / 1e3,
            held / 1e3
        )
    })
}

/// [`runaway`] for the run's bed, once the shear has started.
pub fn runaway_warning(scenario: &Scenario, system: &System) -> Option<String> {
    let p0 = scenario.flow.overburden_pressure()?;
    let p = &system.particles;
    let mass: f64 = (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| p.mass[i])
        .sum();
    let l = system.domain.hi - system.domain.lo;
    let [gx, _, gz] = scenario.flow.gravity();
    let per_area = mass / (l.x * l.y);
    runaway(per_area * gx, per_area * -gz, p0)
}

#[cfg(test)]
mod tests {
    use super::runaway;

    /// The vertical silo of 40 d at P0 = 1500 Pa (ρ φ h ≈ 280 kg/m², as built): at
    /// g = 9.81 m/s² along the flow its weight (2.75 kPa) is more than μ 2 P0 = 1.75 kPa; at
    /// 3 m/s² (0.84 kPa) it is not.
    #[test]
    fn a_silo_too_heavy_for_its_walls_is_named() {
        let per_area = 280.0;
        assert!(runaway(per_area * 9.81, 0.0, 1500.0).is_some_and(|w| w.contains("accelerate")));
        assert!(runaway(per_area * 3.0, 0.0, 1500.0).is_none());
        // Tilted, the bed's weight along z presses the bottom wall: 45° at 9.81 holds.
        let g = 9.81 * std::f64::consts::FRAC_1_SQRT_2;
        assert!(runaway(per_area * g, per_area * g, 1500.0).is_none());
    }
}
