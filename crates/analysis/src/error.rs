//! The one error type of the analysis.

use thiserror::Error;

/// What can go wrong when writing, reading or analysing a run's tables.
#[derive(Debug, Error)]
pub enum AnalysisError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },

    /// A table's text is not the CSV this crate writes.
    #[error("{path}: {message}")]
    Table { path: String, message: String },

    /// `run_info.json` or `summary.json` could not be (de)serialized.
    #[error("{path}: {source}")]
    Json {
        path: String,
        #[source]
        source: serde_json::Error,
    },

    /// Parquet encoding failed.
    #[error("{path}: {source}")]
    Parquet {
        path: String,
        #[source]
        source: parquet::errors::ParquetError,
    },

    /// An option or a piece of data that the analysis cannot use (the message says which).
    #[error("{0}")]
    Invalid(String),

    #[error(transparent)]
    Sampler(#[from] segforce_samplers::SamplerError),

    #[error(transparent)]
    Model(#[from] segforce_model::ModelError),
}

impl AnalysisError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        AnalysisError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    pub(crate) fn table(path: &std::path::Path, message: impl Into<String>) -> Self {
        AnalysisError::Table {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}
