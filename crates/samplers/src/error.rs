//! The one error type of the samplers.

use thiserror::Error;

/// What can go wrong when sampling a system or writing a snapshot.
#[derive(Debug, Error)]
pub enum SamplerError {
    /// The particle with this stable id is not in the system.
    #[error("no particle with id {0} in the system")]
    UnknownParticle(u32),

    /// A wall (rigid body) index beyond the system's bodies.
    #[error("no wall with index {index}: the system has {count}")]
    UnknownWall { index: usize, count: usize },

    /// The system has not evaluated its contact forces yet.
    #[error("the system has no contact forces yet: sample it after a step")]
    NoForcesYet,

    /// A bin grid, kernel or height grid that cannot be used.
    #[error("{0}")]
    Invalid(String),

    /// Writing a file failed. The cause is part of the message, not of the error chain,
    /// so that a one-line report names it once.
    #[error("{path}: {cause}")]
    Io { path: String, cause: std::io::Error },
}
