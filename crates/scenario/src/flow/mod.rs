//! The flow configurations of the study (docs/walls-and-flows.md), one file each: its keys,
//! defaults and checks, and what it declares about itself (gravity, a lid at P₀, its
//! tether height). What a flow does to the bed (walls, forcing, reference flow) is in the
//! flows crate, again one file each. Adding a flow: a file here, one in
//! `crates/flows/src/flow/`, and a variant in [`Flow`].

pub mod chute;
pub mod controlled_velocity;
pub mod wall_driven;

pub use chute::Chute;
pub use controlled_velocity::{ControlledVelocity, ProfileShape};
pub use wall_driven::WallDriven;

use crate::raw::RawFlow;
use crate::resolve::positive;
use crate::ScenarioError;
use serde::Serialize;

/// What every flow declares about itself.
pub trait FlowSpec {
    /// The `type` key of the flow.
    fn name(&self) -> &'static str;
    /// Gravity g [m/s²] once sheared.
    fn gravity(&self) -> [f64; 3];
    /// P₀ [Pa] held by a lid, `None` for a free surface (and then no lid).
    fn overburden_pressure(&self) -> Option<f64>;
    /// z₀ / h where the scenario does not say [-].
    fn default_tether_height(&self) -> f64 {
        crate::defaults::intruder::TETHER_HEIGHT
    }
    /// The flow's keys, every one written out.
    fn to_raw(&self) -> RawFlow;
}

/// The flow configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Flow {
    ControlledVelocity(ControlledVelocity),
    WallDriven(WallDriven),
    Chute(Chute),
}

impl Flow {
    /// The flow as what it declares.
    pub fn spec(&self) -> &dyn FlowSpec {
        match self {
            Flow::ControlledVelocity(f) => f,
            Flow::WallDriven(f) => f,
            Flow::Chute(f) => f,
        }
    }

    pub fn name(&self) -> &'static str {
        self.spec().name()
    }

    /// Whether a lid closes the bed: exactly the flows that hold an overburden pressure.
    pub fn has_top_wall(&self) -> bool {
        self.overburden_pressure().is_some()
    }

    /// Gravity g [m/s²] once sheared.
    pub fn gravity(&self) -> [f64; 3] {
        self.spec().gravity()
    }

    /// P₀ [Pa] of a confined flow.
    pub fn overburden_pressure(&self) -> Option<f64> {
        self.spec().overburden_pressure()
    }
}

impl RawFlow {
    pub(crate) fn resolve(&self) -> Result<Flow, ScenarioError> {
        match self.kind.as_deref().unwrap_or(ControlledVelocity::NAME) {
            ControlledVelocity::NAME => {
                ControlledVelocity::resolve(self).map(Flow::ControlledVelocity)
            }
            WallDriven::NAME => WallDriven::resolve(self).map(Flow::WallDriven),
            Chute::NAME => Chute::resolve(self).map(Flow::Chute),
            other => Err(ScenarioError::invalid(
                "flow.type",
                other,
                format!(
                    "must be {}, {} or {}",
                    ControlledVelocity::NAME,
                    WallDriven::NAME,
                    Chute::NAME
                ),
            )),
        }
    }

    /// P₀ [Pa] and γ̇₀ [1/s] of a flow confined by a lid, with the flow's defaults.
    fn confined(&self, pressure: f64, shear_rate: f64) -> Result<(f64, f64), ScenarioError> {
        Ok((
            positive(
                "flow.overburden_pressure",
                self.overburden_pressure.unwrap_or(pressure),
            )?,
            positive("flow.shear_rate", self.shear_rate.unwrap_or(shear_rate))?,
        ))
    }
}

/// g = (g sin θ, 0, −g cos θ) for gravity `g` tilted by `angle` degrees in the xz-plane.
fn tilted(g: f64, angle: f64) -> [f64; 3] {
    let theta = angle.to_radians();
    // cos 90° is 6e-17, not 0: a vertical silo must have g_z = 0 exactly.
    let cos = if angle == 90.0 { 0.0 } else { theta.cos() };
    [g * theta.sin(), 0.0, -g * cos]
}
