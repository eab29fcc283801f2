//! The controlled-velocity flow: u(z) imposed by the stabilizing force A (u(z) − u_p)
//! (paper eq. 2.1; docs/walls-and-flows.md), the lid moving at u(h).

use super::FlowPhysics;
use crate::profile::VelocityProfile;
use segforce_scenario::{ControlledVelocity, ProfileShape};

impl FlowPhysics for ControlledVelocity {
    fn shear_speed(&self, d: f64) -> f64 {
        // The largest shear rate of the profile, γ̇₀ (1 + |C₀h/γ̇₀| / 2), over one diameter.
        self.shear_rate * (1.0 + 0.5 * self.normalized_curvature.abs()) * d
    }

    fn imposed_profile(&self, depth: f64, d: f64) -> Option<(VelocityProfile, f64)> {
        let shear_rate = self.shear_rate;
        let shape = match self.profile {
            ProfileShape::Quadratic => VelocityProfile::Quadratic {
                shear_rate,
                curvature: self.normalized_curvature * shear_rate / depth,
                depth,
            },
            ProfileShape::Linear => VelocityProfile::Linear { shear_rate, depth },
            ProfileShape::PowerLaw { exponent } => VelocityProfile::PowerLaw {
                shear_rate,
                depth,
                exponent,
            },
            ProfileShape::Exponential { length } => VelocityProfile::Exponential {
                shear_rate,
                depth,
                length: length * d,
            },
        };
        Some((shape, self.stabilizing_coefficient))
    }

    fn lid_speed(&self, depth: f64, d: f64) -> Option<f64> {
        self.imposed_profile(depth, d)
            .map(|(profile, _)| profile.top_velocity())
    }
}
