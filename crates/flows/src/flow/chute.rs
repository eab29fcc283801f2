//! The free-surface chute: gravity alone drives the bed down a rough base inclined by θ
//! (docs/walls-and-flows.md).

use super::FlowPhysics;
use segforce_engine::{Particles, Vec3};
use segforce_model::rheology::MuIRheology;
use segforce_scenario::{Chute, FlowSpec};

impl FlowPhysics for Chute {
    fn shear_speed(&self, d: f64) -> f64 {
        let g = Vec3::from(self.gravity()).length();
        (g / d).sqrt() * d
    }

    /// Sets the bed moving with the steady Bagnold profile of the reference μ(I) rheology
    /// at its angle, `u(z) = (2/3)(I_θ/d) sqrt(φ g cos θ) [h^{3/2} − (h − z)^{3/2}]` with
    /// μ(I_θ) = tan θ: a bed settled at rest is denser than a flowing one and, below its
    /// starting angle, would not start to flow by itself. Beyond the rheology's range it is
    /// left at rest.
    fn start_shear(&self, p: &mut Particles, z_bottom: f64, depth: f64, d: f64) {
        let theta = self.angle.to_radians();
        let Ok(inertial_number) = MuIRheology::default().inertial_number_at(theta.tan()) else {
            return;
        };
        // φ of a flowing bed; the profile only needs to be close, the flow then finds its own.
        let scale = 2.0 / 3.0 * inertial_number / d * (0.6 * self.gravity * theta.cos()).sqrt();
        let h = depth;
        for i in 0..p.len() {
            if p.is_free(i) {
                let below_surface = (h - (p.position[i].z - z_bottom)).clamp(0.0, h);
                p.velocity[i].x = scale * (h.powf(1.5) - below_surface.powf(1.5));
            }
        }
    }
}
