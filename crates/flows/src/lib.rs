//! The flow configurations of the study (SPEC §3) on top of the engine: beds between rough
//! particle walls, imposed velocity profiles with their stabilizing force, the intruder on
//! its virtual spring, and the benchmark bed.

pub mod bed;
pub mod bench;
pub mod forcing;
pub mod profile;
pub mod run;

pub use bed::{BedBuilder, Built, BOTTOM_WALL, TOP_WALL};
pub use forcing::{FlowForcing, LidDrive, StabilizingForce, Tether};
pub use profile::VelocityProfile;
