//! The flow configurations of the study on top of the engine (paper §2.1;
//! docs/walls-and-flows.md): beds between rough particle walls, each flow's physics
//! ([`flow`]), imposed velocity profiles with their stabilizing force, the forcing that
//! holds the intruder on its tether, and the benchmark bed.

pub mod bed;
pub mod bench;
pub mod flow;
pub mod forcing;
pub mod liggghts;
pub mod profile;

pub use bed::{BedBuilder, Built, BOTTOM_WALL, TOP_WALL};
pub use flow::{physics, FlowPhysics};
pub use forcing::{FlowForcing, LidDrive, StabilizingForce, TetheredIntruder};
pub use profile::VelocityProfile;
