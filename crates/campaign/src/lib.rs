//! A campaign: a base scenario and the scenario keys to vary, expanded into cases, each a
//! run directory of its own under the campaign's directory; and the table of their results.
//!
//! The campaign file (TOML):
//!
//! ```toml
//! version = 1
//! base = "../scenarios/controlled-velocity.toml"   # relative to this file; or [scenario]
//! replicas = 3                  # each case with seeds seed, seed + 1, seed + 2
//! [set]                         # keys every case shares, changed from the base's
//! "flow.gravity" = 0.0
//! [vary]                        # every combination of these (a cartesian product)
//! "flow.normalized_curvature" = [-2, 0, 2]
//! "flow.overburden_pressure" = { from = 500, to = 2500, step = 1000 }
//! [zip]                         # these advance together, crossed with [vary]
//! "flow.gravity" = [0.0, 9.81]
//! "flow.shear_rate" = [30, 40]
//! ```
//!
//! Every case is resolved and checked before anything runs ([`Campaign::load`]).

mod collect;
mod cost;
pub mod executor;
pub mod fits;
mod plan;
pub mod slurm;

pub use collect::{collect, COLLECTED};
pub use cost::{
    core_hours, cpu_seconds, record_cost, CaseEstimate, PARTICLE_STEPS_PER_CORE_SECOND,
};
pub use plan::{
    check_campaign_dir, read_cases, Campaign, CampaignError, Case, CaseState, CAMPAIGN_LOCK_FILE,
    CASES_FILE, CASE_FILES, MAX_CASES,
};
