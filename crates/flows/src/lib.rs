//! The flow configurations of the study (SPEC §3) on top of the engine: beds between rough
//! particle walls, imposed velocity profiles with their stabilizing force, the intruder on
//! its virtual spring, and the benchmark bed.

pub mod bed;
pub mod bench;
pub mod flow;
pub mod forcing;
pub mod profile;

pub use bed::{BedBuilder, Built, BOTTOM_WALL, TOP_WALL};
pub use flow::{physics, FlowPhysics};
pub use forcing::{FlowForcing, LidDrive, StabilizingForce, TetheredIntruder};
pub use profile::VelocityProfile;
