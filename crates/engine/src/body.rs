//! Rigid walls: groups of frozen particles moving together, one of them (the lid) free
//! along z under an applied force.

use crate::Vec3;
use serde::{Deserialize, Serialize};

/// z-dynamics of a rigid wall held by a force law:
/// `M z̈ = F_contact,z + applied_force − damping ż`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct ZControl {
    /// Wall mass M [kg] (only sets how fast it follows).
    pub mass: f64,
    /// Linear damping c [N s/m].
    pub damping: f64,
    /// Applied force [N]; `−P_0 L_x L_y` holds the overburden pressure P_0.
    pub applied_force: f64,
}

/// A rigid group of frozen particles (a wall).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct RigidBody {
    /// Velocity [m/s]; x and y are prescribed, z too unless `z_control` is set.
    pub velocity: Vec3,
    pub z_control: Option<ZControl>,
    /// Sum of the contact (and forcing) forces on its particles in the last step [N].
    pub force: Vec3,
    /// z acceleration of the last step [m/s²] (velocity Verlet for `z_control`).
    pub acceleration_z: f64,
    /// Displacement since the start [m].
    pub displacement: Vec3,
}
