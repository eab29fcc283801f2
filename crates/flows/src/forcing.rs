//! The flow's own forces, applied once per step after the contact forces
//! (engine stage `post_force`).

use crate::profile::VelocityProfile;
use segforce_engine::{Forcing, ParticleState, PreForce, Vec3};
use segforce_samplers::Tether;

/// The controlled-velocity stabilizing force `A (u(z_p) − u_p)` along x on every free
/// particle, the intruder included (paper eq. 2.1; docs/walls-and-flows.md §6).
#[derive(Clone, Debug)]
pub struct StabilizingForce {
    pub profile: VelocityProfile,
    /// A [N s/m] (the paper's 0.1).
    pub coefficient: f64,
    /// Height of the bottom wall plane, where u = 0 [m].
    pub z_bottom: f64,
}

/// An intruder held by its tether (the spring and its force law: [`Tether`]).
#[derive(Clone, Debug)]
pub struct TetheredIntruder {
    /// Stable id of the intruder.
    pub id: u32,
    pub tether: Tether,
}

/// The top wall driven along x at `speed` [m/s].
#[derive(Clone, Debug)]
pub struct LidDrive {
    pub body: u32,
    pub speed: f64,
}

/// All the forcing a flow configuration needs. Shear starts at `shear_start` [s] and its
/// imposed velocities (profile and lid) ramp up linearly over `ramp_time` [s], so that a
/// packing at rest is not hit by the full shear in one step.
#[derive(Clone, Debug, Default)]
pub struct FlowForcing {
    pub stabilizing: Option<StabilizingForce>,
    pub lid: Option<LidDrive>,
    pub tethers: Vec<TetheredIntruder>,
    pub shear_start: f64,
    pub ramp_time: f64,
    /// Settling drag `−m v / τ` on every free particle, with τ [s], while a packing is
    /// built (keeps the fall slow enough that no impact overlaps deeply); off in flows.
    pub settling_drag: Option<f64>,
    /// The shear fraction of the current step, set by `pre_force`.
    pub fraction: f64,
}

impl FlowForcing {
    /// Fraction of the full shear imposed at time t.
    pub fn shear_fraction(&self, t: f64) -> f64 {
        if t < self.shear_start {
            0.0
        } else if self.ramp_time > 0.0 {
            ((t - self.shear_start) / self.ramp_time).min(1.0)
        } else {
            1.0
        }
    }
}

impl Forcing for FlowForcing {
    fn pre_force(&mut self, step: PreForce) {
        self.fraction = self.shear_fraction(step.clock.time);
        if let Some(lid) = &self.lid {
            step.bodies[lid.body as usize].velocity.x = self.fraction * lid.speed;
        }
    }

    #[inline(always)]
    fn particle_force(&self, p: ParticleState) -> Vec3 {
        let mut f = Vec3::ZERO;
        if let Some(s) = &self.stabilizing {
            let u = self.fraction * s.profile.velocity(p.position.z - s.z_bottom);
            f.x += s.coefficient * (u - p.velocity.x);
        }
        if let Some(tau) = self.settling_drag {
            f -= p.mass / tau * p.velocity;
        }
        for t in &self.tethers {
            if t.id == p.id {
                f.z += t.tether.force(p.position.z);
            }
        }
        f
    }
}
