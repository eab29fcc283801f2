//! The intruder: its height, the tether's force, the net contact force on it, and the
//! segregation force of docs/tether.md §2–3.

use segforce_engine::{System, Vec3};
use serde::{Deserialize, Serialize};

use crate::SamplerError;

/// The virtual spring that holds the intruder near `z_0`, acting in z only (paper §2.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tether {
    /// Spring stiffness `k` [N/m].
    pub stiffness: f64,
    /// Anchor height `z_0` [m].
    pub anchor: f64,
}

impl Tether {
    /// The spring's force on the intruder along z, `−k (z − z_0)` [N]: it pulls the
    /// intruder back towards `z_0`.
    pub fn force(&self, z: f64) -> f64 {
        -self.stiffness * (z - self.anchor)
    }
}

/// Where the net contact force on the intruder comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactForce {
    /// The sum of the recorded pair forces on the intruder (`System::contact_force_on`):
    /// exact, whatever forces the flow added.
    Recorded,
    /// `particles.force` of the intruder less the forces the runner itself added to it in
    /// `Forcing::post_force` (tether, stabilizing force), given here [N]: at
    /// `Forcing::end_of_step` the engine's `force` holds contacts plus those.
    NetLessApplied(Vec3),
}

/// One sample of the intruder.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IntruderSample {
    /// Which intruder of the run (0, 1, …, in the order of the scenario's placements).
    pub intruder: u32,
    /// Simulated time [s].
    pub time: f64,
    /// The step of the sample: an exact key to join tables on.
    pub step: u64,
    /// Height of the intruder's centre `z_i` [m].
    pub z: f64,
    /// Tether force on the intruder along z, `−k (z_i − z_0)` [N]; zero without a tether.
    pub spring_force: f64,
    /// Net contact force on the intruder [N] (the mean of its z component is `F_seg` when
    /// the intruder is held: docs/tether.md §4).
    pub contact_force: Vec3,
    /// `F_seg(t) = k (z_i − z_0) + m_i g_z` [N], the spring-displacement estimator; NaN
    /// without a tether.
    pub segregation_force: f64,
}

/// Samples intruder number `intruder` of the run, of stable id `id`, held by `tether` (or
/// free in z with `None`).
///
/// `g_z` is the system's gravity along −z and `m_i` the intruder's mass.
pub fn sample_intruder(
    system: &System,
    intruder: u32,
    id: u32,
    tether: Option<&Tether>,
    contact: ContactForce,
) -> Result<IntruderSample, SamplerError> {
    let p = &system.particles;
    let i = p.index_of(id).ok_or(SamplerError::UnknownParticle(id))?;
    let z = p.position[i].z;
    let contact_force = match contact {
        ContactForce::Recorded => system
            .contact_force_on(i)
            .ok_or(SamplerError::NoForcesYet)?,
        ContactForce::NetLessApplied(applied) => p.force[i] - applied,
    };
    let weight = p.mass[i] * -system.gravity.z;
    let (spring_force, segregation_force) = match tether {
        Some(t) => (t.force(z), weight - t.force(z)),
        None => (0.0, f64::NAN),
    };
    Ok(IntruderSample {
        intruder,
        time: system.time(),
        step: system.step,
        z,
        spring_force,
        contact_force,
        segregation_force,
    })
}
