//! Segregation force and local flow from a run's saved samples (docs/tether.md §4,
//! docs/measurement.md, docs/statistics.md; paper §2.3).
//!
//! - [`run_dir`]: the run directory's layout and [`RunInfo`];
//! - [`Recorder`]: the samples kept in memory during a run and written as raw tables;
//! - [`averaging`]: time-averaged, smoothed profiles with gradients, local values;
//! - [`statistics`]: means of autocorrelated series with Zhang's and the blocking error;
//! - [`table`]: CSV and Parquet tables with units;
//! - [`analyze`]: raw tables → `profiles.{csv,parquet}` and `summary.json`.
//!
//! The runner's side, in order: [`RunDir::create`], [`RunDir::write_run_info`], push the
//! samplers' results into a [`Recorder`], call [`Recorder::append`] at each checkpoint (the
//! checkpoint keeps the recorder, which records the tables' lengths; [`Recorder::reopen`] on
//! resume), [`Recorder::write_parquet`] at the end, and finally [`analyze`]. Tests and tools
//! write a whole recorder at once with [`Recorder::write_raw`]. `segforce analyze` calls
//! [`analyze`] again on saved data with other options.

pub mod averaging;
mod error;
mod nullable;
mod recorder;
pub mod run_dir;
pub mod statistics;
mod summary;
pub mod table;

pub use averaging::{AveragedProfile, Smoothing};
pub use error::AnalysisError;
pub use recorder::{each_global_sample, each_intruder_sample, each_profile, OnDisk, Recorder};
pub use run_dir::{IntruderInfo, RunDir, RunInfo, SampleCounts, TargetOutcome};
pub use statistics::{mean_estimate, MeanEstimate};
pub use summary::{
    analyze, pooled_series, read_summary, AnalysisOptions, ForceScale, IntruderSummary, Local,
    PooledForce, PredictionSummary, SegregationForce, Summary, SummaryRecord,
    STEADY_KINETIC_ENERGY_DRIFT, STEADY_LID_DRIFT, SUMMARY_SCHEMA, SUMMARY_SCHEMA_VERSION,
};
