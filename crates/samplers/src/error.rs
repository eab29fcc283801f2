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

    /// The neighbour list has touching entries but the engine recorded no contact force for
    /// the last step (an engine that records on demand had recording off).
    #[error(
        "the neighbour list has {touching} touching entries but no contact force was recorded \
         for the last step: switch contact recording on for the steps that are sampled"
    )]
    ContactsNotRecorded { touching: usize },

    /// A bin grid, kernel or height grid that cannot be used.
    #[error("{0}")]
    Invalid(String),

    /// Writing a file failed.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}
