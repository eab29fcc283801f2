//! The flow's own forces, applied once per step after the contact forces
//! (engine stage `post_force`).

use crate::profile::VelocityProfile;
use segforce_engine::{Forcing, System};

/// The controlled-velocity stabilizing force `A (u(z_p) − u_p)` along x on every free
/// particle, the intruder included (SPEC §3).
#[derive(Clone, Debug)]
pub struct StabilizingForce {
    pub profile: VelocityProfile,
    /// A [N s/m] (the paper's 0.1).
    pub coefficient: f64,
    /// Height of the bottom wall plane, where u = 0 [m].
    pub z_bottom: f64,
}

/// The virtual spring on the intruder, in z only: `F_z = −k (z − z₀)`.
#[derive(Clone, Debug)]
pub struct Tether {
    /// Stable id of the intruder.
    pub intruder: u32,
    /// k [N/m].
    pub stiffness: f64,
    /// z₀ [m].
    pub z0: f64,
    /// Index of the intruder at the last look (spatial sorting moves it).
    cached_index: usize,
}

impl Tether {
    pub fn new(intruder: u32, stiffness: f64, z0: f64) -> Self {
        Tether {
            intruder,
            stiffness,
            z0,
            cached_index: 0,
        }
    }

    /// Current index of the intruder (a linear search only after a reorder).
    pub fn index(&mut self, system: &System) -> usize {
        let ids = &system.particles.id;
        if ids.get(self.cached_index) != Some(&self.intruder) {
            self.cached_index = system
                .particles
                .index_of(self.intruder)
                .expect("intruder present");
        }
        self.cached_index
    }
}

/// All the forcing a flow configuration needs.
#[derive(Clone, Debug, Default)]
pub struct FlowForcing {
    pub stabilizing: Option<StabilizingForce>,
    pub tethers: Vec<Tether>,
}

impl Forcing for FlowForcing {
    fn post_force(&mut self, system: &mut System) {
        if let Some(s) = &self.stabilizing {
            let p = &mut system.particles;
            for i in 0..p.len() {
                if p.is_free(i) {
                    let u = s.profile.velocity(p.position[i].z - s.z_bottom);
                    p.force[i].x += s.coefficient * (u - p.velocity[i].x);
                }
            }
        }
        for t in &mut self.tethers {
            let i = t.index(system);
            let z = system.particles.position[i].z;
            system.particles.force[i].z -= t.stiffness * (z - t.z0);
        }
    }
}
