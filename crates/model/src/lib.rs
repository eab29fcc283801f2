//! The segregation-force scaling law of Jing, Ottino, Lueptow & Umbanhowar, "A unified
//! description of gravity- and kinematics-induced segregation forces in dense granular flows",
//! J. Fluid Mech. (2021):
//!
//! `F_seg = -f_g(R) (∂p/∂z) V_i + f_k(R) (p/γ̇)(∂γ̇/∂z) V_i`
//!
//! for an intruder of size ratio `R = d_i/d` and volume `V_i = π d_i³/6` in a dense sheared bed
//! with local pressure `p`, pressure gradient `∂p/∂z`, shear rate `γ̇` and shear-rate gradient
//! `∂γ̇/∂z` (z up). The intruder rises when `F_seg` exceeds its weight `m_i g_z`.
//!
//! SI units throughout (m, kg, s, N, Pa); dimensionless quantities say so. The crate has no
//! dependency on the DEM engine: it is the model that simulations are checked against.
//!
//! - [`coefficients`]: `f_g(R)`, `f_k(R)` and coefficient sets (the paper's, or a user's TOML);
//! - [`flow`]: the inputs ([`LocalFlow`], [`Bed`], [`Intruder`], [`LocalConditions`]);
//! - [`force`]: the force components, the rise/sink verdict, the free-surface form;
//! - [`rheology`]: the inertial number and the `μ(I)` laws;
//! - [`guillard`]: Appendix A, the equivalent stress-gradient form of Guillard et al. (2016);
//! - [`fit`]: the fits that produce the law's coefficients from measurements;
//! - [`rise_sink`]: the paper's two validation flows of fig. 10;
//! - [`report`]: predictions as a table and a sweep as CSV.

pub mod coefficients;
pub mod error;
pub mod fit;
pub mod flow;
pub mod force;
pub mod guillard;
pub mod report;
pub mod rheology;
pub mod rise_sink;

pub use coefficients::{
    built_in_set_text, Coefficients, GravityFactor, KinematicFactor, SizeRatioFactor,
    BUILT_IN_SETS, JING2021, R2_FIT,
};
pub use error::{parse_toml, ModelError};
pub use flow::{Bed, Intruder, LocalConditions, LocalFlow, LocalFlowErrors};
pub use force::{
    free_surface_force, predict, predict_with_factors, rise_sink_transitions, Prediction, Verdict,
    VERDICT_SIGMAS,
};
pub use rise_sink::PaperFlow;
