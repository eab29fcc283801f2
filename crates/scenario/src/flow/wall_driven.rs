//! The wall-driven flow (paper §2.1; docs/walls-and-flows.md): a lid at P₀ driven at
//! u₀ = γ̇₀ h, gravity tilted by θ in the xz-plane (0 horizontal, 90 a vertical silo).

use super::{confined, tilted, FlowSpec, OwnKeys};
use crate::raw::RawFlow;
use crate::resolve::{non_negative, within};
use crate::ScenarioError;
use serde::{Deserialize, Serialize};

/// P₀ [Pa].
pub const OVERBURDEN_PRESSURE: f64 = 1500.0;
/// γ̇₀ = u₀ / h [1/s].
pub const SHEAR_RATE: f64 = 20.0;
/// g [m/s²].
pub const GRAVITY: f64 = 9.81;
/// θ [degrees].
pub const ANGLE: f64 = 0.0;
/// z₀ / h of a vertical silo, whose shear band sits at the bottom [-].
pub const SILO_TETHER_HEIGHT: f64 = 0.25;

/// A wall-driven flow's keys of `[flow]`, as written.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallDrivenKeys {
    /// P₀ [Pa].
    pub overburden_pressure: Option<f64>,
    /// γ̇₀ = u₀ / h [1/s].
    pub shear_rate: Option<f64>,
    /// g [m/s²].
    pub gravity: Option<f64>,
    /// θ [degrees].
    pub angle: Option<f64>,
}

impl OwnKeys for WallDrivenKeys {
    const NAME: &'static str = WallDriven::NAME;

    fn foreign(_: &str) -> String {
        "a wall-driven flow is driven by its top wall alone; the stabilizing force and \
         imposed profile belong to controlled-velocity flows"
            .into()
    }
}

/// Top wall at u₀ = γ̇₀ h holding P₀; gravity tilted by θ in the xz-plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WallDriven {
    /// P₀ [Pa].
    pub overburden_pressure: f64,
    /// γ̇₀ [1/s].
    pub shear_rate: f64,
    /// g [m/s²].
    pub gravity: f64,
    /// θ [degrees].
    pub angle: f64,
}

impl WallDriven {
    pub const NAME: &'static str = "wall-driven";

    pub(crate) fn resolve(raw: &WallDrivenKeys) -> Result<Self, ScenarioError> {
        let (overburden_pressure, shear_rate) = confined(
            (raw.overburden_pressure, raw.shear_rate),
            (OVERBURDEN_PRESSURE, SHEAR_RATE),
        )?;
        Ok(WallDriven {
            overburden_pressure,
            shear_rate,
            gravity: non_negative("flow.gravity", raw.gravity.unwrap_or(GRAVITY))?,
            angle: within(
                "flow.angle",
                raw.angle.unwrap_or(ANGLE),
                0.0,
                90.0,
                "0 horizontal, 90 vertical silo",
            )?,
        })
    }

    /// A vertical silo: gravity along the flow.
    pub fn is_silo(&self) -> bool {
        self.angle == 90.0
    }
}

impl FlowSpec for WallDriven {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn gravity(&self) -> [f64; 3] {
        tilted(self.gravity, self.angle)
    }

    fn overburden_pressure(&self) -> Option<f64> {
        Some(self.overburden_pressure)
    }

    fn default_tether_height(&self) -> f64 {
        if self.is_silo() {
            SILO_TETHER_HEIGHT
        } else {
            crate::defaults::intruder::TETHER_HEIGHT
        }
    }

    fn to_raw(&self) -> RawFlow {
        RawFlow::of(&WallDrivenKeys {
            overburden_pressure: Some(self.overburden_pressure),
            shear_rate: Some(self.shear_rate),
            gravity: Some(self.gravity),
            angle: Some(self.angle),
        })
    }
}
