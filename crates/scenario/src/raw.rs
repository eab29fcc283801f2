//! The scenario file as written: sections and keys, with `Option` where a default exists.
//! The defaults are in [`crate::defaults`] and, for a flow's own keys, in its file under
//! `flow/`; every run writes them all out in its `scenario.resolved.toml`.

use serde::{Deserialize, Serialize};

/// The only format this version reads.
pub const FORMAT_VERSION: u32 = 1;

/// The file, section by section. Unknown keys are errors.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "a scenario (TOML tables)")]
pub struct RawScenario {
    /// Format version; must be 1.
    pub version: Option<u32>,
    /// Seed of the random bed [-].
    pub seed: Option<u64>,
    #[serde(default)]
    pub bed: RawBed,
    #[serde(default)]
    pub domain: RawDomain,
    #[serde(default)]
    pub flow: RawFlow,
    #[serde(default)]
    pub lid: RawLid,
    #[serde(default)]
    pub intruder: RawIntruder,
    #[serde(default)]
    pub time: RawTime,
    #[serde(default)]
    pub sampling: RawSampling,
    #[serde(default)]
    pub engine: RawEngine,
}

/// `[bed]`: the bed particles and their material (paper §2.3).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "the table [bed]")]
pub struct RawBed {
    /// Mean diameter d [m].
    pub diameter: Option<f64>,
    /// Density ρ [kg/m³].
    pub density: Option<f64>,
    /// Diameters uniform in [(1 − p) d, (1 + p) d] [-].
    pub polydispersity: Option<f64>,
    /// Young's modulus Y [Pa].
    pub youngs_modulus: Option<f64>,
    /// Poisson ratio ν [-].
    pub poisson_ratio: Option<f64>,
    /// Coefficient of restitution e [-].
    pub restitution: Option<f64>,
    /// Friction coefficient μ_p [-].
    pub friction: Option<f64>,
}

/// `[domain]`: box size in bed diameters (docs/walls-and-flows.md §1).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "the table [domain]")]
pub struct RawDomain {
    /// L_x / d [-].
    pub length: Option<f64>,
    /// L_y / d [-].
    pub width: Option<f64>,
    /// Bed depth h / d after settling, wall to wall or base to surface [-].
    pub depth: Option<f64>,
}

/// `[flow]`: the configuration and its keys. Which keys apply depends on `type`; each flow
/// reads them into a type of its own (`flow/`), which refuses the keys it does not have.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(expecting = "the table [flow]")]
pub struct RawFlow {
    /// `controlled-velocity` (default), `wall-driven` or `chute`.
    #[serde(rename = "type")]
    pub kind: Option<String>,
    /// The flow's keys, as written.
    #[serde(flatten)]
    pub keys: toml::Table,
}

/// `[lid]`: the top wall's z-dynamics, `M z̈ = F_bed − P₀ A − c ż` (confined flows only).
/// Neither changes the mean pressure the lid holds; they set how it follows the bed.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "the table [lid]")]
pub struct RawLid {
    /// M / A [kg/m²].
    pub mass: Option<f64>,
    /// c / A once the shear has started [Pa s/m]. While the bed settles the
    /// damping is P₀ / 0.6 m/s, so that the lid never falls faster than 0.6 m/s.
    pub damping: Option<f64>,
}

/// `[intruder]`: the tethered intruder (paper §2.2).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "the table [intruder]")]
pub struct RawIntruder {
    /// Size ratio R = d_i / d [-].
    pub size_ratio: Option<f64>,
    /// Density ratio R_ρ = ρ_i / ρ [-].
    pub density_ratio: Option<f64>,
    /// Spring stiffness k [N/m].
    pub spring_stiffness: Option<f64>,
    /// Tether height z₀ / h above the bottom wall plane [-].
    pub tether_height: Option<f64>,
    /// Intruders at `tether_height`, spread in x–y [-] (default 1).
    pub count: Option<u64>,
    /// One intruder at each of these heights z₀ / h [-], spread in x–y (instead of
    /// `tether_height` and `count`).
    pub tether_heights: Option<Vec<f64>>,
    /// The least surface-to-surface distance between two intruders, periodic images
    /// included, in bed diameters.
    pub min_separation: Option<f64>,
}

/// `[time]`: the time step and the durations of the phases [s].
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "the table [time]")]
pub struct RawTime {
    /// Δt [s].
    pub time_step: Option<f64>,
    /// Settling (and compression) before shear starts [s]: the randomly inserted bed
    /// falls into place; a run refuses a time too short for its depth.
    pub settling: Option<f64>,
    /// Shear ramp-up at the start of shear [s].
    pub shear_ramp: Option<f64>,
    /// Transient after shear starts, discarded [s].
    pub transient: Option<f64>,
    /// Averaging window [s]; with `target_error`, the least one.
    pub averaging: Option<f64>,
    /// Extend the averaging window until F_seg's standard error is at most this [N].
    pub target_error: Option<f64>,
    /// The longest averaging window a run to `target_error` may take [s].
    pub max_averaging: Option<f64>,
}

/// `[sampling]`: what is sampled and how often.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "the table [sampling]")]
pub struct RawSampling {
    /// Between intruder samples [s].
    pub intruder_interval: Option<f64>,
    /// Between profile snapshots [s].
    pub profile_interval: Option<f64>,
    /// Profile bin width / d [-].
    pub bin_width: Option<f64>,
    /// Between particle snapshots (VTK) [s]; 0 writes none.
    pub snapshot_interval: Option<f64>,
    /// Between checkpoints, in wall-clock seconds.
    pub checkpoint_interval: Option<f64>,
}

/// `[engine]`: numerical options.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "the table [engine]")]
pub struct RawEngine {
    /// Verlet skin / d [-].
    pub skin: Option<f64>,
    /// `plain` (LIGGGHTS) or `synchronized` (Vyas et al. 2025); default synchronized for R > 3.
    pub tangential_scheme: Option<String>,
    /// The normal contact law: `hertz` (the study's, LIGGGHTS `model hertz`) or `hooke`
    /// (LIGGGHTS `model hooke`, which needs `characteristic_velocity`).
    pub normal_model: Option<String>,
    /// Hooke's characteristic impact speed V [m/s] (LIGGGHTS `characteristicVelocity`).
    pub characteristic_velocity: Option<f64>,
    /// Worker threads; default all cores.
    pub threads: Option<usize>,
    /// Largest overlap, as a fraction of the smaller radius, before the run stops.
    pub max_overlap_fraction: Option<f64>,
    /// Largest Δt as a fraction of the Rayleigh time.
    pub max_rayleigh_fraction: Option<f64>,
}
