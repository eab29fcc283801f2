//! The free-surface chute (paper §2.1; docs/walls-and-flows.md): a bed on a rough base
//! inclined by θ, driven by gravity alone, no lid.

use super::controlled_velocity::PROFILE_KEYS;
use super::{tilted, FlowSpec, OwnKeys};
use crate::raw::RawFlow;
use crate::resolve::{positive, within};
use crate::ScenarioError;
use serde::{Deserialize, Serialize};

/// g [m/s²].
pub const GRAVITY: f64 = 9.81;
/// θ [degrees].
pub const ANGLE: f64 = 24.0;

/// A chute's keys of `[flow]`, as written.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChuteKeys {
    /// g [m/s²].
    pub gravity: Option<f64>,
    /// θ [degrees].
    pub angle: Option<f64>,
}

impl OwnKeys for ChuteKeys {
    const NAME: &'static str = Chute::NAME;

    fn foreign(key: &str) -> String {
        if PROFILE_KEYS.contains(&key) {
            "a chute flow is driven by gravity alone; the stabilizing force and imposed \
             profile belong to controlled-velocity flows"
                .into()
        } else {
            "a chute flow has a free surface: there is no top wall to hold a pressure or to \
             drive the flow"
                .into()
        }
    }
}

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

    pub(crate) fn resolve(raw: &ChuteKeys) -> Result<Self, ScenarioError> {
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
        RawFlow::of(&ChuteKeys {
            gravity: Some(self.gravity),
            angle: Some(self.angle),
        })
    }
}
