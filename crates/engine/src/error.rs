use thiserror::Error;

/// What can stop the engine. Each variant says what to change.
#[derive(Debug, Error)]
pub enum EngineError {
    #[error("time step {dt:.3e} s exceeds the limit {limit:.3e} s ({what}); reduce the time step to at most the limit")]
    TimeStepTooLarge { dt: f64, limit: f64, what: String },
    #[error("simulation blew up at step {step}: particle id {id} {reason}")]
    BlowUp { step: u64, id: u32, reason: String },
    #[error("invalid engine set-up: {0}")]
    Invalid(String),
    #[error("checkpoint {path}: {reason}")]
    Checkpoint { path: String, reason: String },
    #[error("i/o error on {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}
