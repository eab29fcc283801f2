//! The wall-driven flow (horizontal, inclined, vertical silo): the lid moves at
//! u₀ = γ̇₀ h and the bed finds its own profile (docs/walls-and-flows.md).

use super::FlowPhysics;
use segforce_scenario::WallDriven;

impl FlowPhysics for WallDriven {
    fn shear_speed(&self, d: f64) -> f64 {
        self.shear_rate * d
    }

    fn lid_speed(&self, depth: f64, _d: f64) -> Option<f64> {
        Some(self.shear_rate * depth)
    }
}
