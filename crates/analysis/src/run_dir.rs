//! The layout of a run directory, shared by the runner (`segforce run`) and
//! `segforce analyze`:
//!
//! ```text
//! RUN_DIR/
//!   run_info.json                  RunInfo: what the analysis needs beyond the tables
//!   profiles_raw.{csv,parquet}     per-snapshot binned profiles, long format
//!   intruder.{csv,parquet}         intruder series
//!   global.{csv,parquet}           global series
//!   profiles.{csv,parquet}         analysis: averaged profiles with gradients
//!   summary.json                   analysis: F_seg, local flow, prediction
//!   snapshots/particles.pvd        the particle snapshots' time series (ParaView, OVITO):
//!   snapshots/frame_NNNNNN.vtm     each frame: its particles and the box,
//!   snapshots/particles_NNNNNN.vtp the particles (VTK PolyData),
//!   snapshots/cell.vtu             the periodic box
//! ```

use std::path::{Path, PathBuf};

use segforce_samplers::{write_atomically, BinGrid, Tether};
use serde::{Deserialize, Serialize};

use crate::AnalysisError;

/// Stem of the raw per-snapshot profile table.
pub const PROFILES_RAW: &str = "profiles_raw";
/// Stem of the intruder series.
pub const INTRUDER: &str = "intruder";
/// Stem of the global series.
pub const GLOBAL: &str = "global";
/// Stem of the averaged profile table the analysis writes.
pub const PROFILES: &str = "profiles";
/// The run's resolved scenario (written by the runner, read into the summary).
pub const SCENARIO_FILE: &str = "scenario.resolved.toml";
/// What the analysis needs beyond the tables ([`RunInfo`]).
pub const RUN_INFO_FILE: &str = "run_info.json";
/// The analysis' summary (`crate::Summary`).
pub const SUMMARY_FILE: &str = "summary.json";
/// The runner's checkpoint: the engine's state and the run's, to resume from.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// The runner's log, one line per event.
pub const LOG_FILE: &str = "log.txt";
/// Locked by the process that writes the run directory, for as long as it does.
pub const LOCK_FILE: &str = "run.lock";

/// The version of `run_info.json`'s layout (a file without one, written before there were
/// versions, is version 1).
pub const RUN_INFO_SCHEMA_VERSION: u32 = 1;

/// What the analysis needs to know about a run that is not in its tables (SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Bed particle mean diameter `d` [m].
    pub bed_diameter: f64,
    /// Bed particle density `ρ` [kg/m³].
    pub bed_density: f64,
    /// Intruder size ratio `R = d_i/d`.
    pub size_ratio: f64,
    /// Intruder density ratio `R_ρ = ρ_i/ρ`.
    pub density_ratio: f64,
    /// The intruders, in the order of their index in the intruder table.
    pub intruders: Vec<IntruderInfo>,
    /// Gravity along −z, `g_z = g cos θ` [m/s²].
    pub gravity_z: f64,
    /// The bins of the raw profiles: lower edge, width and count (the z range).
    pub bins: BinGrid,
    /// Time between intruder samples [s].
    pub intruder_interval: f64,
    /// Time between profile snapshots [s].
    pub profile_interval: f64,
    /// Start of the steady window [s]: the default window runs from here to the end.
    pub steady_start: f64,
    /// The model's coefficient set: `jing2021` for the paper's, else the path of a TOML file
    /// (relative to the run directory unless absolute).
    pub coefficients: String,
    /// The runner's steady-state check, when the averaging window started too early; the
    /// analysis repeats it among its warnings.
    #[serde(default)]
    pub steady_state_warning: Option<String>,
    /// What the raw tables held when the run finished; `analyze` refuses tables that hold
    /// other counts (cut short, or changed by hand). Absent in run directories of older
    /// versions.
    #[serde(default)]
    pub recorded: Option<SampleCounts>,
    /// The flow depth h the imposed profile, the lid's speed and the tether used through
    /// the averaging window [m]; absent in run directories of older versions.
    #[serde(default)]
    pub flow_depth: Option<f64>,
    /// For a run to a target error, how its averaging window ended.
    #[serde(default)]
    pub target: Option<TargetOutcome>,
}

/// How the averaging window of a run to a target error ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetOutcome {
    /// The target for F_seg's standard error [N].
    pub target_error: f64,
    /// The largest standard error of F_seg (of each lone intruder, and of the pooled force
    /// of each height with several) when the window ended [N].
    pub error: f64,
    /// Whether `error` met the target; else the longest window was reached.
    pub met: bool,
    /// The window's length [s].
    pub averaging: f64,
}

/// One intruder of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IntruderInfo {
    /// Its stable particle id.
    pub id: u32,
    /// Its mass `m_i` [kg] (as simulated, which a polydisperse bed's `d` need not give
    /// exactly).
    pub mass: f64,
    /// Its tether height `z_0 / h` [-]: intruders of one height are pooled.
    pub tether_height: f64,
    /// The tether's stiffness `k` [N/m] and anchor `z_0` [m]; absent for a free intruder.
    pub tether: Option<Tether>,
}

/// How many samples of each kind a run recorded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SampleCounts {
    /// Rows of `intruder` (one per intruder and sample time).
    pub intruder: usize,
    /// Snapshots in `profiles_raw` (each one row per bin).
    pub profiles: usize,
    /// Rows of `global`.
    pub global: usize,
}

/// A run directory (see the module docs for its files).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run directory at `root` (nothing is created).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        RunDir { root: root.into() }
    }

    /// Creates `root` and `root/snapshots` if missing.
    pub fn create(root: impl Into<PathBuf>) -> Result<Self, AnalysisError> {
        let run = RunDir::new(root);
        let snapshots = run.root.join("snapshots");
        std::fs::create_dir_all(&snapshots).map_err(|e| AnalysisError::io(&snapshots, e))?;
        Ok(run)
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `run_info.json`.
    pub fn run_info_path(&self) -> PathBuf {
        self.root.join(RUN_INFO_FILE)
    }

    /// `summary.json`.
    pub fn summary_path(&self) -> PathBuf {
        self.root.join(SUMMARY_FILE)
    }

    /// Whether the run has been analyzed: its summary and run information are there.
    pub fn is_finished(&self) -> bool {
        self.summary_path().exists() && self.run_info_path().exists()
    }

    /// `STEM.csv` of a table.
    pub fn csv_path(&self, stem: &str) -> PathBuf {
        self.root.join(format!("{stem}.csv"))
    }

    /// `scenario.resolved.toml`, the run's scenario with every key written out.
    pub fn scenario_path(&self) -> PathBuf {
        self.root.join(SCENARIO_FILE)
    }

    /// `snapshots/particles_NNNNNN.vtp`, the particles of the `index`-th snapshot.
    pub fn snapshot_path(&self, index: u64) -> PathBuf {
        self.root
            .join("snapshots")
            .join(format!("particles_{index:06}.vtp"))
    }

    /// `snapshots/particles_NNNNNN.dump`, the `index`-th snapshot as a LAMMPS-style dump.
    pub fn dump_path(&self, index: u64) -> PathBuf {
        self.root
            .join("snapshots")
            .join(format!("particles_{index:06}.dump"))
    }

    /// `snapshots/frame_NNNNNN.vtm`, the `index`-th snapshot's particles and box.
    pub fn frame_path(&self, index: u64) -> PathBuf {
        self.root
            .join("snapshots")
            .join(format!("frame_{index:06}.vtm"))
    }

    /// `snapshots/cell.vtu`, the box.
    pub fn cell_path(&self) -> PathBuf {
        self.root.join("snapshots").join("cell.vtu")
    }

    /// `snapshots/particles.pvd`, the time series of the frames.
    pub fn collection_path(&self) -> PathBuf {
        self.root.join("snapshots").join("particles.pvd")
    }

    /// Writes `run_info.json` (atomically), with its schema version.
    pub fn write_run_info(&self, info: &RunInfo) -> Result<(), AnalysisError> {
        #[derive(Serialize)]
        struct RunInfoFile<'a> {
            schema_version: u32,
            #[serde(flatten)]
            info: &'a RunInfo,
        }
        write_json(
            &self.run_info_path(),
            &RunInfoFile {
                schema_version: RUN_INFO_SCHEMA_VERSION,
                info,
            },
        )
    }

    /// Reads `run_info.json`, refusing one of another version, or one whose fields do not
    /// match, naming the file and the field.
    pub fn read_run_info(&self) -> Result<RunInfo, AnalysisError> {
        let path = self.run_info_path();
        let text = std::fs::read_to_string(&path).map_err(|e| AnalysisError::io(&path, e))?;
        let refuse = |why: String| AnalysisError::table(&path, why);
        let mut value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| refuse(format!("not a run's information (JSON): {e}")))?;
        // Written before the file had a version: version 1.
        let version = value
            .as_object_mut()
            .and_then(|o| o.remove("schema_version"))
            .unwrap_or(serde_json::Value::from(1));
        if version.as_u64() != Some(u64::from(RUN_INFO_SCHEMA_VERSION)) {
            return Err(refuse(format!(
                "run information of version {version}, not {RUN_INFO_SCHEMA_VERSION}: \
                 not a run this segforce reads"
            )));
        }
        serde_path_to_error::deserialize(value).map_err(|e| {
            refuse(format!(
                "`{}`: {}; not a run this segforce reads",
                e.path(),
                e.inner()
            ))
        })
    }
}

/// Writes `value` as pretty JSON to `path`, atomically.
pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), AnalysisError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|source| AnalysisError::Json {
        path: path.display().to_string(),
        source,
    })?;
    text.push('\n');
    Ok(write_atomically(path, text.as_bytes())?)
}
