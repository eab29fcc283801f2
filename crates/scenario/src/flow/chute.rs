//! The free-surface chute (paper §2.1; docs/walls-and-flows.md): a bed on a rough base
//! inclined by θ, driven by gravity alone, no lid.

use super::controlled_velocity::refuse_profile_keys;
use super::{tilted, FlowSpec};
use crate::raw::RawFlow;
use crate::resolve::{not_for, positive, within};
use crate::ScenarioError;
use serde::Serialize;

/// g [m/s²].
pub const GRAVITY: f64 = 9.81;
/// θ [degrees].
pub const ANGLE: f64 = 24.0;

/// Free surface on a rough base inclined by θ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Chute {
    /// g [m/s²].
    pub gravity: f64,
    /// θ [degrees].
    pub angle: f64,
}

impl Chute {
    pub const NAME: &'static str = "chute";

    pub(crate) fn resolve(raw: &RawFlow) -> Result<Self, ScenarioError> {
        let why = "a chute flow has a free surface: there is no top wall to hold a pressure or to drive the flow";
        not_for("flow.overburden_pressure", raw.overburden_pressure, why)?;
        not_for("flow.shear_rate", raw.shear_rate, why)?;
        refuse_profile_keys(raw, "a chute flow is driven by gravity alone")?;
        Ok(Chute {
            gravity: positive("flow.gravity", raw.gravity.unwrap_or(GRAVITY))?,
            angle: within(
                "flow.angle",
                raw.angle.unwrap_or(ANGLE),
                1.0,
                60.0,
                "a chute inclination",
            )?,
        })
    }
}

impl FlowSpec for Chute {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn gravity(&self) -> [f64; 3] {
        tilted(self.gravity, self.angle)
    }

    fn overburden_pressure(&self) -> Option<f64> {
        None
    }

    fn to_raw(&self) -> RawFlow {
        RawFlow {
            kind: Some(Self::NAME.into()),
            gravity: Some(self.gravity),
            angle: Some(self.angle),
            ..Default::default()
        }
    }
}
