//! The discrete element engine of segforce.
//!
//! Spheres with translation and rotation, advanced by velocity Verlet under a contact law
//! of a normal and a tangential sub-model (LIGGGHTS `hertz` or `hooke`, `tangential
//! history`: docs/contact-law.md; step order: docs/integration.md §2). The state is plain data ([`System`]); [`System::step`] is a
//! function of that state and of the caller's [`Forcing`] hooks, which is what makes bitwise
//! restart and thread-count determinism testable.
//!
//! Order of one step (fixed, like LAMMPS `Verlet::run`):
//! 1. first half kick and drift (free particles), prescribed motion (walls);
//! 2. neighbour-list check, rebuild with spatial sort when needed;
//! 3. `Forcing::pre_force`: the flow's once-per-step orchestration (wall speeds);
//! 4. contact forces (each pair once); then, per particle in one parallel pass, the
//!    gathered contact force plus `Forcing::particle_force` (stabilizing force, tether)
//!    and the second half kick; then the walls' force sums and the lid's z-dynamics;
//! 5. `Forcing::end_of_step`: samplers.

mod body;
mod checkpoint;
mod contact;
mod domain;
mod error;
mod forcing;
mod integrate;
mod kernel;
mod neighbor;
mod particles;
mod system;
mod timestep;
mod workers;

pub use body::{RigidBody, ZControl};
pub use checkpoint::{
    checkpoint_header, decode_checkpoint, read_checkpoint, write_checkpoint, CHECKPOINT_VERSION,
};
pub use contact::{ContactModel, Material, NormalModel, PairParameters, TangentialScheme};
pub use domain::Domain;
pub use error::EngineError;
pub use forcing::{EndOfStep, Forcing, NoForcing, ParticleState, PreForce, StepClock};
pub use kernel::{select_kernel, selected as selected_kernel, Kernel};
pub use neighbor::{NeighborList, NeighborSettings, ReferenceFlow};
pub use particles::{Particles, BODY_FREE};
pub use system::{ContactRecord, Guards, System};
pub use timestep::{hertz_collision_time, rayleigh_time, TimeStepReport};
pub use workers::SpinningWorkers;

/// Three-vector of `f64` used for every position, velocity and force (SI units).
pub use glam::DVec3 as Vec3;
