//! The two flows of the paper's §3.2.2 ("rise_sink"), built from the local values the
//! paper quotes at the intruder's height `z_eq ≈ 0.5 h` in beds `h ≈ 40 d` deep.
//!
//! The paper gives each flow's `-∂p/∂z` and only the combination `(p/γ̇)(∂γ̇/∂z)` of the
//! kinematic quantities. The force and the ratio `F_seg/(m_i g_z)` depend on nothing else, so
//! `p` and `γ̇` are chosen as below only to make a complete, physically consistent
//! [`LocalFlow`], and `∂γ̇/∂z` is then derived so that the quoted combination holds exactly.

use crate::flow::{Bed, LocalConditions, LocalFlow};
use crate::rheology::MuIRheology;

/// Depth of the intruder below the top of the bed, in bed diameters: mid-depth of `h ≈ 40 d`.
const INTRUDER_DEPTH_IN_DIAMETERS: f64 = 20.0;

/// A flow of fig. 10.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperFlow {
    /// Free-surface chute, `θ = 24°`, `g = 9.81 m/s²`: `-∂p/∂z = 1.3e4 Pa/m`,
    /// `(p/γ̇)(∂γ̇/∂z) = -0.6e4 Pa/m`.
    ///
    /// `p` is the hydrostatic pressure 20 d below the surface, `(-∂p/∂z) × 20 d = 1300 Pa`
    /// (the packing fraction of a thick chute is constant with depth, so `p` is linear in it;
    /// the implied `φ = (-∂p/∂z)/(ρ g_z) ≈ 0.58`). `γ̇` follows from the reference `μ(I)`:
    /// a steady chute has `μ = tan θ` at every depth, giving `I ≈ 0.138` and
    /// `γ̇ = I sqrt(p/ρ)/d ≈ 19.9 1/s`.
    InclinedChute24Deg,
    /// Horizontal wall-driven flow, `P_0 = 1500 Pa`, `γ̇_0 = 20 1/s`, `g = 3 m/s²`, θ = 0:
    /// `-∂p/∂z = 0.4e4 Pa/m`, `(p/γ̇)(∂γ̇/∂z) = 3.3e4 Pa/m`.
    ///
    /// `p` is the overburden plus the bed's weight above mid-depth,
    /// `P_0 + (-∂p/∂z) × 20 d = 1900 Pa`; `γ̇` is taken as the nominal `γ̇_0` (the paper does
    /// not quote the local value).
    WallDriven,
}

impl PaperFlow {
    /// Both flows, in the paper's order.
    pub const ALL: [PaperFlow; 2] = [PaperFlow::InclinedChute24Deg, PaperFlow::WallDriven];

    /// One line saying which flow this is.
    pub fn description(self) -> &'static str {
        match self {
            PaperFlow::InclinedChute24Deg => {
                "inclined chute, theta = 24 deg, g = 9.81 m/s^2 (Jing et al. 2021, fig. 10)"
            }
            PaperFlow::WallDriven => {
                "wall-driven, P0 = 1500 Pa, shear rate 20 1/s, g = 3 m/s^2 (Jing et al. 2021, fig. 10)"
            }
        }
    }

    /// The local conditions at the intruder, in the study's bed (`d = 5 mm`, `ρ = 2500 kg/m³`).
    pub fn conditions(self) -> LocalConditions {
        let bed = Bed::STUDY;
        let depth = INTRUDER_DEPTH_IN_DIAMETERS * bed.diameter();
        let (gravity_z, flow) = match self {
            PaperFlow::InclinedChute24Deg => {
                let angle = 24.0_f64.to_radians();
                let pressure_gradient = -1.3e4;
                let pressure = -pressure_gradient * depth;
                let inertial_number = MuIRheology::default()
                    .inertial_number_at(angle.tan())
                    .expect("tan 24° lies inside the reference mu(I) range");
                let shear_rate =
                    inertial_number * (pressure / bed.density()).sqrt() / bed.diameter();
                let flow = with_rescaled_curvature(pressure, pressure_gradient, shear_rate, -0.6e4);
                (9.81 * angle.cos(), flow)
            }
            PaperFlow::WallDriven => {
                let pressure_gradient = -0.4e4;
                let pressure = 1500.0 - pressure_gradient * depth;
                let flow = with_rescaled_curvature(pressure, pressure_gradient, 20.0, 3.3e4);
                (3.0, flow)
            }
        };
        LocalConditions::new(flow, bed, gravity_z).expect("the paper's flows are valid inputs")
    }
}

/// The flow whose `∂γ̇/∂z` makes `(p/γ̇)(∂γ̇/∂z)` equal `rescaled_curvature` [Pa/m].
fn with_rescaled_curvature(
    pressure: f64,
    pressure_gradient: f64,
    shear_rate: f64,
    rescaled_curvature: f64,
) -> LocalFlow {
    let shear_rate_gradient = rescaled_curvature * shear_rate / pressure;
    LocalFlow::new(pressure, pressure_gradient, shear_rate, shear_rate_gradient)
        .expect("positive pressure and shear rate")
}
