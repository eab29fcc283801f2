//! Local rheology: the inertial number and the friction laws `μ(I)` the paper uses.

use crate::error::{finite, positive, ModelError};
use crate::flow::{Bed, LocalFlow};

/// The inertial number `I = γ̇ d sqrt(ρ/p)` (dimensionless): the ratio of the time a particle
/// takes to fall into a hole under pressure `p` to the shear time `1/γ̇`.
pub fn inertial_number(flow: &LocalFlow, bed: &Bed) -> f64 {
    flow.shear_rate() * bed.diameter() * (bed.density() / flow.pressure()).sqrt()
}

/// The μ(I) law `μ(I) = μ_s + (μ_2 - μ_s) / (I_0/I + 1)` (Jop, Forterre & Pouliquen 2006).
///
/// The default is the paper's reference curve from its simple-shear simulations:
/// `μ(I) = 0.36 + (0.94 - 0.36) / (0.8/I + 1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuIRheology {
    mu_s: f64,
    mu_2: f64,
    i_0: f64,
}

impl MuIRheology {
    /// Quasistatic friction `mu_s`, limiting friction `mu_2 > mu_s`, and `i_0 > 0`.
    pub fn new(mu_s: f64, mu_2: f64, i_0: f64) -> Result<Self, ModelError> {
        let mu_s = finite("mu_s", mu_s)?;
        let mu_2 = finite("mu_2", mu_2)?;
        positive("mu_2 - mu_s", mu_2 - mu_s)?;
        Ok(Self {
            mu_s,
            mu_2,
            i_0: positive("I_0", i_0)?,
        })
    }

    /// `μ(I)` for `inertial_number ≥ 0`.
    pub fn friction(&self, inertial_number: f64) -> f64 {
        self.mu_s + (self.mu_2 - self.mu_s) / (self.i_0 / inertial_number + 1.0)
    }

    /// The inverse law: the `I` at which the friction is `mu`, for `μ_s ≤ mu < μ_2`.
    ///
    /// A steady chute at angle θ has `μ = tan θ` at every depth, so this gives its local `I`.
    pub fn inertial_number_at(&self, mu: f64) -> Result<f64, ModelError> {
        if !(self.mu_s..self.mu_2).contains(&mu) {
            return Err(ModelError::FrictionOutOfRange {
                mu,
                mu_s: self.mu_s,
                mu_2: self.mu_2,
            });
        }
        Ok(self.i_0 * (mu - self.mu_s) / (self.mu_2 - mu))
    }
}

impl Default for MuIRheology {
    fn default() -> Self {
        Self {
            mu_s: 0.36,
            mu_2: 0.94,
            i_0: 0.8,
        }
    }
}

/// The linear law `μ(I) = μ_s + b I` (da Cruz et al. 2005) of the paper's Appendix A, a good
/// approximation of the study's data for `I < 0.3`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearRheology {
    mu_s: f64,
    b: f64,
}

impl LinearRheology {
    /// Quasistatic friction `mu_s` and slope `b` (dimensionless).
    pub fn new(mu_s: f64, b: f64) -> Result<Self, ModelError> {
        Ok(Self {
            mu_s: finite("mu_s", mu_s)?,
            b: finite("b", b)?,
        })
    }

    /// `μ_s`.
    pub fn mu_s(&self) -> f64 {
        self.mu_s
    }

    /// `μ(I) = μ_s + b I`.
    pub fn friction(&self, inertial_number: f64) -> f64 {
        self.mu_s + self.b * inertial_number
    }
}
