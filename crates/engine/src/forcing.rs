//! The caller's hooks into a step: the flow's own forces and its once-per-step work. Each
//! hook sees what it needs of the state, not the whole [`crate::System`]: the step's clock,
//! the rigid bodies, the particles read-only.

use crate::body::RigidBody;
use crate::domain::Domain;
use crate::particles::Particles;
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

/// The step's clock: steps done and the time they make.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepClock {
    /// Steps done before this hook's step completes.
    pub step: u64,
    /// Simulated time step · Δt [s].
    pub time: f64,
    /// Time step Δt [s].
    pub dt: f64,
}

/// What [`Forcing::pre_force`] may change: the rigid bodies' prescribed motion. Particles
/// are out of its reach, since the drift has already measured how far they went, which
/// decides both the rebuild and which pairs the force loop may pass by.
pub struct PreForce<'a> {
    pub clock: StepClock,
    pub bodies: &'a mut [RigidBody],
}

/// What [`Forcing::end_of_step`] sees of the completed step.
pub struct EndOfStep<'a> {
    pub clock: StepClock,
    pub particles: &'a Particles,
    pub bodies: &'a [RigidBody],
    pub domain: &'a Domain,
}

/// The flow's own forces. `pre_force` runs once per step (orchestration: a wall's speed, a
/// cached value); `particle_force` is evaluated for every free particle inside the engine's
/// parallel force pass, monomorphized, so a forcing costs no pass of its own; `end_of_step`
/// samples.
pub trait Forcing: Sync {
    /// Before the contact forces of the step.
    fn pre_force(&mut self, _step: PreForce) {}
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
    fn end_of_step(&mut self, _step: EndOfStep) {}
}

/// No extra forcing.
pub struct NoForcing;
impl Forcing for NoForcing {}
