//! The controlled-velocity flow (paper §2.1, eq. 2.1; docs/walls-and-flows.md): a lid at P₀
//! moving at u(h), a velocity profile u(z) imposed by a stabilizing force on every
//! particle, gravity along −z only.

use super::{confined, tilted, FlowSpec, OwnKeys};
use crate::raw::RawFlow;
use crate::resolve::{not_for, positive, within};
use crate::ScenarioError;
use serde::{Deserialize, Serialize};

/// P₀ [Pa].
pub const OVERBURDEN_PRESSURE: f64 = 1000.0;
/// γ̇₀ [1/s].
pub const SHEAR_RATE: f64 = 30.0;
/// C₀ h / γ̇₀ [-].
pub const NORMALIZED_CURVATURE: f64 = 0.0;
/// A [N s/m].
pub const STABILIZING_COEFFICIENT: f64 = 0.1;
/// g [m/s²].
pub const GRAVITY: f64 = 0.0;

/// Shape of the imposed velocity profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum ProfileShape {
    /// Eq. (2.1).
    Quadratic,
    Linear,
    /// u ∝ zⁿ.
    PowerLaw {
        exponent: f64,
    },
    /// u ∝ e^{z/λ} − 1, λ in bed diameters.
    Exponential {
        length: f64,
    },
}

/// A controlled-velocity flow's keys of `[flow]`, as written.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControlledVelocityKeys {
    /// P₀ [Pa].
    pub overburden_pressure: Option<f64>,
    /// γ̇₀ [1/s] at mid-depth.
    pub shear_rate: Option<f64>,
    /// C₀ h / γ̇₀ [-].
    pub normalized_curvature: Option<f64>,
    /// `quadratic` (eq. 2.1), `linear`, `power-law` or `exponential`.
    pub profile: Option<String>,
    /// n of the power-law profile [-].
    pub exponent: Option<f64>,
    /// λ / d of the exponential profile [-].
    pub length: Option<f64>,
    /// A [N s/m].
    pub stabilizing_coefficient: Option<f64>,
    /// g [m/s²], along −z.
    pub gravity: Option<f64>,
}

/// The keys of the imposed profile and its stabilizing force, which only this flow has.
pub(crate) const PROFILE_KEYS: [&str; 5] = [
    "stabilizing_coefficient",
    "profile",
    "normalized_curvature",
    "exponent",
    "length",
];

impl OwnKeys for ControlledVelocityKeys {
    const NAME: &'static str = ControlledVelocity::NAME;

    fn foreign(_: &str) -> String {
        "a controlled-velocity flow keeps gravity along −z (g_x = 0); tilt gravity in a \
         wall-driven flow"
            .into()
    }
}

/// Imposed u(z) by a stabilizing force on every particle; gravity along −z only.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ControlledVelocity {
    /// P₀ [Pa].
    pub overburden_pressure: f64,
    /// γ̇₀ [1/s].
    pub shear_rate: f64,
    /// C₀ h / γ̇₀ [-].
    pub normalized_curvature: f64,
    pub profile: ProfileShape,
    /// A [N s/m].
    pub stabilizing_coefficient: f64,
    /// g [m/s²], along −z.
    pub gravity: f64,
}

impl ControlledVelocity {
    pub const NAME: &'static str = "controlled-velocity";

    pub(crate) fn resolve(raw: &ControlledVelocityKeys) -> Result<Self, ScenarioError> {
        let (overburden_pressure, shear_rate) = confined(
            (raw.overburden_pressure, raw.shear_rate),
            (OVERBURDEN_PRESSURE, SHEAR_RATE),
        )?;
        let profile = match raw.profile.as_deref().unwrap_or("quadratic") {
            "quadratic" => ProfileShape::Quadratic,
            "linear" => ProfileShape::Linear,
            "power-law" => ProfileShape::PowerLaw {
                exponent: positive(
                    "flow.exponent",
                    raw.exponent.ok_or_else(|| {
                        ScenarioError::invalid(
                            "flow.exponent",
                            "(missing)",
                            "a power-law profile needs its exponent",
                        )
                    })?,
                )?,
            },
            "exponential" => {
                let length = raw.length.ok_or_else(|| {
                    ScenarioError::invalid(
                        "flow.length",
                        "(missing)",
                        "an exponential profile needs its length λ / d",
                    )
                })?;
                if length == 0.0 || !length.is_finite() {
                    return Err(ScenarioError::invalid(
                        "flow.length",
                        length,
                        "must be non-zero",
                    ));
                }
                ProfileShape::Exponential { length }
            }
            other => {
                return Err(ScenarioError::invalid(
                    "flow.profile",
                    other,
                    "must be quadratic, linear, power-law or exponential",
                ))
            }
        };
        let normalized_curvature = raw.normalized_curvature.unwrap_or(NORMALIZED_CURVATURE);
        if !matches!(profile, ProfileShape::Quadratic) {
            not_for(
                "flow.normalized_curvature",
                raw.normalized_curvature,
                "only the quadratic profile of eq. (2.1) takes a curvature",
            )?;
        }
        if !matches!(profile, ProfileShape::PowerLaw { .. }) {
            not_for(
                "flow.exponent",
                raw.exponent,
                "only a power-law profile takes an exponent",
            )?;
        }
        if !matches!(profile, ProfileShape::Exponential { .. }) {
            not_for(
                "flow.length",
                raw.length,
                "only an exponential profile takes a length",
            )?;
        }
        // u(z) must not run backwards: γ̇(0) = γ̇₀ (1 − C₀h/2γ̇₀) ≥ 0.
        within(
            "flow.normalized_curvature",
            normalized_curvature,
            -2.0,
            2.0,
            "beyond ±2 the imposed profile reverses near a wall",
        )?;
        Ok(ControlledVelocity {
            overburden_pressure,
            shear_rate,
            normalized_curvature,
            profile,
            stabilizing_coefficient: positive(
                "flow.stabilizing_coefficient",
                raw.stabilizing_coefficient
                    .unwrap_or(STABILIZING_COEFFICIENT),
            )?,
            gravity: crate::resolve::non_negative("flow.gravity", raw.gravity.unwrap_or(GRAVITY))?,
        })
    }
}

impl FlowSpec for ControlledVelocity {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn gravity(&self) -> [f64; 3] {
        tilted(self.gravity, 0.0)
    }

    fn overburden_pressure(&self) -> Option<f64> {
        Some(self.overburden_pressure)
    }

    fn to_raw(&self) -> RawFlow {
        let (name, exponent, length, curvature) = match self.profile {
            ProfileShape::Quadratic => ("quadratic", None, None, Some(self.normalized_curvature)),
            ProfileShape::Linear => ("linear", None, None, None),
            ProfileShape::PowerLaw { exponent } => ("power-law", Some(exponent), None, None),
            ProfileShape::Exponential { length } => ("exponential", None, Some(length), None),
        };
        RawFlow::of(&ControlledVelocityKeys {
            overburden_pressure: Some(self.overburden_pressure),
            shear_rate: Some(self.shear_rate),
            normalized_curvature: curvature,
            profile: Some(name.into()),
            exponent,
            length,
            stabilizing_coefficient: Some(self.stabilizing_coefficient),
            gravity: Some(self.gravity),
        })
    }
}
