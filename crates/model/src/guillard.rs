//! Appendix A: the mapping onto the stress-gradient form of Guillard, Forterre & Pouliquen
//! (2016), `F_seg = -A(μ,R) (∂p/∂z) V_i + B(μ,R) (∂τ/∂z) V_i`.
//!
//! The two forms agree only where the flow obeys a local rheology; this module assumes the
//! linear one, `μ = μ_s + b I`, as the paper does.

use crate::coefficients::{Coefficients, SizeRatioFactor};
use crate::error::ModelError;
use crate::flow::{Bed, LocalFlow};
use crate::rheology::{inertial_number, LinearRheology};

/// The shear-stress gradient that a linear local rheology implies, paper eq. (A3):
///
/// `∂τ/∂z = ½ (μ + μ_s) ∂p/∂z + (μ - μ_s) (p/γ̇) ∂γ̇/∂z`   [Pa/m]
///
/// with `μ = μ_s + b I` evaluated at the flow's inertial number. It follows from differentiating
/// `τ = μ(I) p` with `I = γ̇ d sqrt(ρ/p)` and eliminating `b = (μ - μ_s)/I`.
pub fn shear_stress_gradient(rheology: &LinearRheology, flow: &LocalFlow, bed: &Bed) -> f64 {
    let mu = rheology.friction(inertial_number(flow, bed));
    let mu_s = rheology.mu_s();
    0.5 * (mu + mu_s) * flow.pressure_gradient() + (mu - mu_s) * flow.rescaled_curvature()
}

/// The stress-gradient prefactors at friction `μ` and size ratio `R` (dimensionless):
///
/// `A(μ,R) = f_g(R) + ½ f_k(R) (μ + μ_s)/(μ - μ_s)`,   `B(μ,R) = f_k(R)/(μ - μ_s)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuillardFactors {
    /// `A(μ,R)`, the pressure-gradient prefactor.
    pub a: f64,
    /// `B(μ,R)`, the shear-stress-gradient prefactor.
    pub b: f64,
}

impl GuillardFactors {
    /// `A` and `B` from the shear-rate-gradient factors, for local friction `mu` under a linear
    /// rheology with quasistatic friction `mu_s`. Both diverge at `mu = mu_s` (`I = 0`), which
    /// is an error.
    pub fn new(
        coefficients: &Coefficients,
        size_ratio: f64,
        mu: f64,
        mu_s: f64,
    ) -> Result<Self, ModelError> {
        let excess = mu - mu_s;
        if excess == 0.0 {
            return Err(ModelError::QuasistaticLimit { mu_s });
        }
        let f_g = coefficients.f_g.value(size_ratio);
        let f_k = coefficients.f_k.value(size_ratio);
        Ok(Self {
            a: f_g + 0.5 * f_k * (mu + mu_s) / excess,
            b: f_k / excess,
        })
    }

    /// `F_seg = -A (∂p/∂z) V_i + B (∂τ/∂z) V_i` [N], from `∂p/∂z` and `∂τ/∂z` [Pa/m] and the
    /// intruder volume [m³].
    pub fn force(&self, pressure_gradient: f64, shear_stress_gradient: f64, volume: f64) -> f64 {
        (-self.a * pressure_gradient + self.b * shear_stress_gradient) * volume
    }
}
