//! The model's inputs in the study's words: the local flow at the intruder's height, the bed,
//! the intruder, and gravity.

use std::f64::consts::PI;

use serde::Serialize;

use crate::error::{finite, non_negative, positive, ModelError};

/// Local flow properties at the intruder's equilibrium height `z_eq` (SI units; z points up).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LocalFlow {
    pressure: f64,
    pressure_gradient: f64,
    shear_rate: f64,
    shear_rate_gradient: f64,
}

impl LocalFlow {
    /// - `pressure`: `p = σ_zz` [Pa], > 0
    /// - `pressure_gradient`: `∂p/∂z` [Pa/m]; hydrostatic beds have `-∂p/∂z = φ ρ g_z > 0`
    /// - `shear_rate`: `γ̇ = ∂u/∂z` [1/s], > 0
    /// - `shear_rate_gradient`: `∂γ̇/∂z = ∂²u/∂z²` [1/(m s)], the velocity profile's curvature
    pub fn new(
        pressure: f64,
        pressure_gradient: f64,
        shear_rate: f64,
        shear_rate_gradient: f64,
    ) -> Result<Self, ModelError> {
        Ok(Self {
            pressure: positive("pressure", pressure)?,
            pressure_gradient: finite("pressure_gradient", pressure_gradient)?,
            shear_rate: positive("shear_rate", shear_rate)?,
            shear_rate_gradient: finite("shear_rate_gradient", shear_rate_gradient)?,
        })
    }

    /// `p` [Pa].
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// `∂p/∂z` [Pa/m].
    pub fn pressure_gradient(&self) -> f64 {
        self.pressure_gradient
    }

    /// `γ̇` [1/s].
    pub fn shear_rate(&self) -> f64 {
        self.shear_rate
    }

    /// `∂γ̇/∂z` [1/(m s)].
    pub fn shear_rate_gradient(&self) -> f64 {
        self.shear_rate_gradient
    }

    /// The rescaled curvature `(p/γ̇)(∂γ̇/∂z)` [Pa/m]: the kinematic counterpart of `-∂p/∂z`,
    /// and the only combination of `p`, `γ̇` and `∂γ̇/∂z` that the scaling law uses.
    pub fn rescaled_curvature(&self) -> f64 {
        self.pressure / self.shear_rate * self.shear_rate_gradient
    }

    /// The gravity force scale `-(∂p/∂z) V_i` [N] for an intruder of volume `volume` [m³].
    pub fn gravity_force_scale(&self, volume: f64) -> f64 {
        gravity_force_scale(self.pressure_gradient, volume)
    }

    /// The kinematic force scale `(p/γ̇)(∂γ̇/∂z) V_i` [N] for an intruder of volume `volume` [m³].
    pub fn kinematic_force_scale(&self, volume: f64) -> f64 {
        self.rescaled_curvature() * volume
    }
}

/// Standard errors of the four values of a [`LocalFlow`], in the same units; zero where one
/// is not known. A measured local flow has them from the spread of its blocks of snapshots
/// (docs/measurement.md); they are taken as independent when propagated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LocalFlowErrors {
    /// Of `p` [Pa].
    pub pressure: f64,
    /// Of `∂p/∂z` [Pa/m].
    pub pressure_gradient: f64,
    /// Of `γ̇` [1/s].
    pub shear_rate: f64,
    /// Of `∂γ̇/∂z` [1/(m s)].
    pub shear_rate_gradient: f64,
}

impl LocalFlowErrors {
    /// `self` when every error is finite and ≥ 0, else the error naming the first that is not.
    pub fn checked(self) -> Result<Self, ModelError> {
        non_negative("pressure_stderr", self.pressure)?;
        non_negative("pressure_gradient_stderr", self.pressure_gradient)?;
        non_negative("shear_rate_stderr", self.shear_rate)?;
        non_negative("shear_rate_gradient_stderr", self.shear_rate_gradient)?;
        Ok(self)
    }
}

/// The gravity force scale `-(∂p/∂z) V_i` [N], also usable where only `∂p/∂z` is known (the
/// free-surface form needs no shear rate).
pub fn gravity_force_scale(pressure_gradient: f64, volume: f64) -> f64 {
    -pressure_gradient * volume
}

/// The bed particles: mean diameter `d` [m] and material density `ρ` [kg/m³].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bed {
    diameter: f64,
    density: f64,
}

impl Bed {
    /// The study's material (paper §2.3, `d = 5 mm`, `ρ = 2500 kg/m³`): the scenario's
    /// defaults.
    pub const STUDY: Bed = Bed {
        diameter: segforce_scenario::defaults::bed::DIAMETER,
        density: segforce_scenario::defaults::bed::DENSITY,
    };

    /// `diameter` `d` [m] and `density` `ρ` [kg/m³], both > 0.
    pub fn new(diameter: f64, density: f64) -> Result<Self, ModelError> {
        Ok(Self {
            diameter: positive("bed_diameter", diameter)?,
            density: positive("bed_density", density)?,
        })
    }

    /// `d` [m].
    pub fn diameter(&self) -> f64 {
        self.diameter
    }

    /// `ρ` [kg/m³].
    pub fn density(&self) -> f64 {
        self.density
    }
}

/// The intruder, relative to the bed: size ratio `R = d_i/d` and density ratio `R_ρ = ρ_i/ρ`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intruder {
    size_ratio: f64,
    density_ratio: f64,
}

impl Intruder {
    /// `size_ratio` `R` and `density_ratio` `R_ρ`, both > 0 (dimensionless).
    pub fn new(size_ratio: f64, density_ratio: f64) -> Result<Self, ModelError> {
        Ok(Self {
            size_ratio: positive("size_ratio", size_ratio)?,
            density_ratio: positive("density_ratio", density_ratio)?,
        })
    }

    /// `R`.
    pub fn size_ratio(&self) -> f64 {
        self.size_ratio
    }

    /// `R_ρ`.
    pub fn density_ratio(&self) -> f64 {
        self.density_ratio
    }

    /// `V_i = π (R d)³ / 6` [m³].
    pub fn volume(&self, bed: &Bed) -> f64 {
        PI * (self.size_ratio * bed.diameter).powi(3) / 6.0
    }

    /// `m_i = R_ρ ρ V_i` [kg].
    pub fn mass(&self, bed: &Bed) -> f64 {
        self.density_ratio * bed.density * self.volume(bed)
    }
}

/// Everything around the intruder: the local flow, the bed it is made of, and gravity's
/// component `g_z = g cos θ ≥ 0` [m/s²] along -z.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LocalConditions {
    /// The flow at the intruder's height.
    pub flow: LocalFlow,
    /// The bed particles.
    pub bed: Bed,
    gravity_z: f64,
}

impl LocalConditions {
    /// `gravity_z` is `g_z` [m/s²], ≥ 0; zero for a vertical silo (segregation normal to gravity).
    pub fn new(flow: LocalFlow, bed: Bed, gravity_z: f64) -> Result<Self, ModelError> {
        Ok(Self {
            flow,
            bed,
            gravity_z: non_negative("gravity_z", gravity_z)?,
        })
    }

    /// `g_z` [m/s²].
    pub fn gravity_z(&self) -> f64 {
        self.gravity_z
    }
}
