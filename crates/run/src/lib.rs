//! One run of a scenario (`segforce run`): the orchestrator above the flows, the samplers
//! and the analysis. It builds the bed ([`setup`]), steps it through its phases
//! ([`phase`]), samples what is due ([`sampling`]), checks that the transient has passed
//! ([`steady`]), writes its log and checkpoints ([`files`]) and at the end analyzes the run
//! directory ([`runner`]).
//!
//! Phases, by step: `[0, shear_start)` settling (the lid compresses, a settling drag slows
//! the fall for its first 70 %, gravity along −z only); `[shear_start, averaging_start)`
//! shear ramps up and the transient passes (sampled, but outside the default window);
//! `[averaging_start, end)` the averaging window. All the runner's own state is
//! [`RunState`], a plain value stored in each checkpoint beside the engine's, so a resumed
//! run continues bitwise.

pub mod budget;
pub mod files;
pub mod liggghts;
pub mod phase;
pub mod production;
pub mod runner;
pub mod sampling;
pub mod setup;
pub mod state;
pub mod steady;
pub mod target;

pub use budget::{cost, Cost, Limits};
pub use files::{
    checkpoint_path, is_free, lock_directory, log, resume, start, RunLock, CHECKPOINT_FILE,
    LOCK_FILE, LOG_FILE, SCENARIO_FILE,
};
pub use production::{time_production, ProductionTiming};
pub use runner::{run, Outcome, Progress, RunControl};
pub use setup::build;
pub use state::RunState;
pub use steady::SteadyState;

use std::path::Path;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Engine(#[from] segforce_engine::EngineError),
    #[error(transparent)]
    Analysis(#[from] segforce_analysis::AnalysisError),
    #[error(transparent)]
    Sampler(#[from] segforce_samplers::SamplerError),
    #[error(transparent)]
    Scenario(#[from] segforce_scenario::ScenarioError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Invalid(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}
