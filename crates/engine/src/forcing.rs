//! The caller's hooks into a step: the flow's own forces and its once-per-step work.

use crate::system::System;
use crate::Vec3;

/// What [`Forcing::particle_force`] sees of a free particle.
#[derive(Clone, Copy, Debug)]
pub struct ParticleState {
    pub id: u32,
    pub position: Vec3,
    pub velocity: Vec3,
    pub angular_velocity: Vec3,
    pub radius: f64,
    pub mass: f64,
}

/// The flow's own forces. `pre_force` runs once per step with the whole state
/// (orchestration: a wall's speed, a cached value); `particle_force` is evaluated for every
/// free particle inside the engine's parallel force pass, monomorphized, so a forcing costs
/// no pass of its own; `end_of_step` samples.
pub trait Forcing: Sync {
    /// Before the contact forces of the step. It must not move particles: the drift has
    /// already measured how far they went, which decides both the rebuild and which pairs
    /// the force loop may pass by.
    fn pre_force(&mut self, _system: &mut System) {}
    /// Extra force on a free particle [N] (stabilizing force, tether, drag), added to its
    /// contact force before the second half kick; it must not depend on contact forces.
    #[inline(always)]
    fn particle_force(&self, _particle: ParticleState) -> Vec3 {
        Vec3::ZERO
    }
    /// Extra torque on a free particle [N m], likewise.
    #[inline(always)]
    fn particle_torque(&self, _particle: ParticleState) -> Vec3 {
        Vec3::ZERO
    }
    /// After the step is complete.
    fn end_of_step(&mut self, _system: &System) {}
}

/// No extra forcing.
pub struct NoForcing;
impl Forcing for NoForcing {}
