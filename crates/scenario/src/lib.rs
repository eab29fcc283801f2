//! The scenario of one run (TOML, `version = 1`), in the study's own terms.
//!
//! Input comes in two stages: [`RawScenario`] is what the file says (every field optional
//! where the paper gives a default, unknown keys refused), and [`Scenario`] is the resolved,
//! checked scenario with every default written out. [`Scenario::to_toml`] writes the
//! resolved form, which reads back to the same scenario.
//!
//! Lengths of the domain are in bed diameters d; everything else is SI.

pub mod defaults;
pub mod flow;
mod intruders;
mod raw;
mod resolve;

pub use flow::{Chute, ControlledVelocity, Flow, FlowSpec, ProfileShape, WallDriven};
pub use intruders::{IntruderSpec, Placement};
pub use raw::{RawScenario, FORMAT_VERSION};
pub use resolve::{
    BedMaterial, Durations, EngineOptions, LidSpec, Sampling, Scenario, TangentialScheme,
};

use thiserror::Error;

/// A scenario that cannot run, with the field, the value and the reason.
#[derive(Debug, Error, PartialEq)]
pub enum ScenarioError {
    #[error("scenario is not valid TOML or has a wrong type: {0}")]
    Parse(String),
    #[error("scenario field `{field}` = {value}: {reason}")]
    Invalid {
        field: String,
        value: String,
        reason: String,
    },
}

/// A number as a reader expects it in a message: plain where that is short, else in
/// scientific notation (1e-300, not three hundred zeros).
pub(crate) struct Number(pub f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

impl ScenarioError {
    pub(crate) fn invalid(
        field: &str,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        ScenarioError::Invalid {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Reads and resolves a scenario from TOML text.
pub fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario =
        toml::from_str(text).map_err(|e| ScenarioError::Parse(one_line(&e, text)))?;
    raw.resolve()
}

/// toml's message (which names the key) with its line, on one line.
fn one_line(e: &toml::de::Error, text: &str) -> String {
    let message = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: {message}")
        }
        None => message,
    }
}
