//! What each flow of the study does to the bed (docs/walls-and-flows.md), one file per
//! flow beside its scenario keys in `segforce_scenario::flow`: the speed its impacts reach,
//! the velocity profile it imposes (and with it the neighbour list's reference flow), how
//! it drives its lid, and what it does when the shear starts. Walls, lid and gravity follow
//! from what the scenario side declares (`FlowSpec`).

mod chute;
mod controlled_velocity;
mod wall_driven;

use crate::profile::VelocityProfile;
use segforce_engine::Particles;
use segforce_scenario::Flow;

/// The physics of one flow configuration. Called when a run is built, at phase changes and
/// at profile samples, never inside a step.
pub trait FlowPhysics {
    /// Typical impact speed of the sheared flow in a bed of diameter `d` [m] [m/s], for
    /// the time-step check.
    fn shear_speed(&self, d: f64) -> f64;

    /// The velocity profile imposed by a stabilizing force on every particle in a bed of
    /// depth `depth` and diameter `d` [m], with the force's coefficient A [N s/m]. A flow
    /// that imposes none follows its measured mean flow in the neighbour list's rule.
    fn imposed_profile(&self, _depth: f64, _d: f64) -> Option<(VelocityProfile, f64)> {
        None
    }

    /// The lid's streamwise speed once sheared [m/s], `None` where nothing drives it.
    fn lid_speed(&self, _depth: f64, _d: f64) -> Option<f64> {
        None
    }

    /// What the flow does to the settled bed's particles (bottom wall plane at `z_bottom`,
    /// depth `depth` [m]) when the shear starts, after gravity has turned to the flow's.
    fn start_shear(&self, _particles: &mut Particles, _z_bottom: f64, _depth: f64, _d: f64) {}
}

/// The physics of `flow`.
pub fn physics(flow: &Flow) -> &dyn FlowPhysics {
    match flow {
        Flow::ControlledVelocity(f) => f,
        Flow::WallDriven(f) => f,
        Flow::Chute(f) => f,
    }
}
