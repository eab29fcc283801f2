//! Imposed streamwise velocity profiles u(z), z measured from the bottom wall plane.

use serde::{Deserialize, Serialize};

/// A velocity profile u(z) [m/s] over the flow depth h [m].
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum VelocityProfile {
    /// Paper eq. (2.1): u = (γ̇₀ − C₀h/2) z + (C₀/2) z², so γ̇(h/2) = γ̇₀ and ∂γ̇/∂z = C₀.
    Quadratic {
        /// γ̇₀ [1/s], the shear rate at mid-depth.
        shear_rate: f64,
        /// C₀ [1/(m s)], the uniform shear-rate gradient.
        curvature: f64,
        /// h [m].
        depth: f64,
    },
    /// u = γ̇₀ z.
    Linear { shear_rate: f64, depth: f64 },
    /// u = u(h) (z/h)ⁿ with u(h) = γ̇₀ h.
    PowerLaw {
        shear_rate: f64,
        depth: f64,
        exponent: f64,
    },
    /// u = u(h) (e^{z/λ} − 1)/(e^{h/λ} − 1) with u(h) = γ̇₀ h; λ [m] (negative for concave down).
    Exponential {
        shear_rate: f64,
        depth: f64,
        length: f64,
    },
}

impl VelocityProfile {
    /// Flow depth h [m].
    pub fn depth(&self) -> f64 {
        match *self {
            Self::Quadratic { depth, .. }
            | Self::Linear { depth, .. }
            | Self::PowerLaw { depth, .. }
            | Self::Exponential { depth, .. } => depth,
        }
    }

    /// Velocity of the top wall u(h) [m/s].
    pub fn top_velocity(&self) -> f64 {
        self.velocity(self.depth())
    }

    /// u(z) [m/s]; z is clamped to [0, h] so walls and stray particles see the wall speeds.
    #[inline]
    pub fn velocity(&self, z: f64) -> f64 {
        let h = self.depth();
        let z = z.clamp(0.0, h);
        match *self {
            Self::Quadratic {
                shear_rate,
                curvature,
                depth,
            } => (shear_rate - 0.5 * curvature * depth) * z + 0.5 * curvature * z * z,
            Self::Linear { shear_rate, .. } => shear_rate * z,
            Self::PowerLaw {
                shear_rate,
                depth,
                exponent,
            } => shear_rate * depth * (z / depth).powf(exponent),
            Self::Exponential {
                shear_rate,
                depth,
                length,
            } => shear_rate * depth * (z / length).exp_m1() / (depth / length).exp_m1(),
        }
    }

    /// γ̇(z) = du/dz [1/s].
    pub fn shear_rate(&self, z: f64) -> f64 {
        let z = z.clamp(0.0, self.depth());
        match *self {
            Self::Quadratic {
                shear_rate,
                curvature,
                depth,
            } => shear_rate - 0.5 * curvature * depth + curvature * z,
            Self::Linear { shear_rate, .. } => shear_rate,
            Self::PowerLaw {
                shear_rate,
                depth,
                exponent,
            } => shear_rate * exponent * (z / depth).powf(exponent - 1.0),
            Self::Exponential {
                shear_rate,
                depth,
                length,
            } => shear_rate * depth / length * (z / length).exp() / (depth / length).exp_m1(),
        }
    }

    /// The profile as a reference flow table for the neighbour-list rule (z from the bottom
    /// wall plane at `z_bottom`), sampled finely enough that its slopes bound γ̇.
    pub fn reference_flow(&self, z_bottom: f64) -> segforce_engine::ReferenceFlow {
        let h = self.depth();
        segforce_engine::ReferenceFlow::sample(z_bottom, z_bottom + h, 201, |z| {
            self.velocity(z - z_bottom)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_profile_has_the_papers_properties() {
        let p = VelocityProfile::Quadratic {
            shear_rate: 30.0,
            curvature: 2.0 * 30.0 / 0.2,
            depth: 0.2,
        };
        assert!((p.shear_rate(0.1) - 30.0).abs() < 1e-12);
        assert!((p.top_velocity() - 30.0 * 0.2).abs() < 1e-12);
        assert_eq!(p.velocity(0.0), 0.0);
        let dz = 1e-6;
        let curvature = (p.shear_rate(0.05 + dz) - p.shear_rate(0.05 - dz)) / (2.0 * dz);
        assert!((curvature - 300.0).abs() < 1e-6);
    }

    #[test]
    fn every_profile_runs_from_rest_to_the_wall_speed() {
        for p in [
            VelocityProfile::Linear {
                shear_rate: 20.0,
                depth: 0.2,
            },
            VelocityProfile::PowerLaw {
                shear_rate: 20.0,
                depth: 0.2,
                exponent: 1.5,
            },
            VelocityProfile::Exponential {
                shear_rate: 20.0,
                depth: 0.2,
                length: 0.05,
            },
        ] {
            assert_eq!(p.velocity(0.0), 0.0);
            assert!((p.top_velocity() - 4.0).abs() < 1e-12, "{p:?}");
            let (z, dz) = (0.13, 1e-6);
            let numeric = (p.velocity(z + dz) - p.velocity(z - dz)) / (2.0 * dz);
            assert!(
                (numeric - p.shear_rate(z)).abs() < 1e-6 * numeric.abs().max(1.0),
                "{p:?}"
            );
        }
    }
}
