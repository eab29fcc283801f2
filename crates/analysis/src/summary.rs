//! `analyze`: from a run directory's raw tables and `run_info.json` to the averaged
//! profiles (`profiles.{csv,parquet}`) and `summary.json`.

use std::path::Path;

use segforce_model::flow::gravity_force_scale;
use segforce_model::{
    predict, predict_with_factors, Bed, Coefficients, Intruder, LocalConditions, LocalFlow,
    Prediction, Verdict, JING2021, R2_FIT, VERDICT_SIGMAS,
};
use segforce_samplers::{field_names, GlobalSample, IntruderSample};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use crate::averaging::{derive, TimeMean};
use crate::averaging::{interpolate, AveragedProfile, Smoothing};
use crate::recorder::{each_global_sample, each_intruder_sample, each_profile};
use crate::run_dir::{
    write_json, RunDir, RunInfo, SampleCounts, TargetOutcome, GLOBAL, INTRUDER, PROFILES,
    PROFILES_RAW,
};
use crate::statistics::{LineDrift, MeanEstimate, MeanEstimator};
use crate::table::{Column, Table};
use crate::AnalysisError;

/// Fewer effective samples than this make the error bar itself unreliable.
const FEW_EFFECTIVE_SAMPLES: f64 = 20.0;
/// Relative disagreement of the two error estimates worth a warning.
const ERROR_ESTIMATES_DISAGREE: f64 = 0.3;
/// A flow is steady while its lid drifts by less than this many bed diameters over a
/// stretch of it (the transient's second half, the averaging window)...
pub const STEADY_LID_DRIFT: f64 = 0.2;
/// ... and its kinetic energy by less than this fraction of its mean.
pub const STEADY_KINETIC_ENERGY_DRIFT: f64 = 0.1;
/// Within this many bed diameters of the bed's edges a local value is flagged.
const EDGE_DIAMETERS: f64 = 3.0;

/// What to average and how; the default is the steady window, the raw bins and the
/// paper's five-bin moving average.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AnalysisOptions {
    /// Time window `[t0, t1]` [s]; `None` runs from `RunInfo::steady_start` to the end.
    pub window: Option<(f64, f64)>,
    /// Bin width [m]; `None` keeps the raw bins. Raw bins can only be merged, so this must
    /// be a whole multiple of the raw width (see [`Profile::coarsen`]).
    pub bin_width: Option<f64>,
    /// Spatial smoothing of each snapshot.
    pub smoothing: Smoothing,
}

/// The reported segregation force: the spring-displacement estimator when the intruder is
/// tethered, else the mean contact force (SI units).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SegregationForce {
    /// `spring` or `contact`.
    pub estimator: String,
    /// `F_seg` [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub value: f64,
    /// The standard error [N]: the larger of Zhang's and the blocking estimate, since
    /// neither has been shown to cover the spread of independent runs' means by itself.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub stderr: f64,
    /// Zhang's standard error [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub zhang_stderr: f64,
    /// Blocking standard error [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub block_stderr: f64,
    /// `s/√n` [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub naive_stderr: f64,
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub effective_samples: f64,
    /// `τ_int` [s].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub correlation_time: f64,
    pub samples: usize,
    /// The intruder's weight `m_i g_z` [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub weight: f64,
    /// `F_seg / (m_i g_z)`; null when `g_z = 0`.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub ratio: f64,
    /// `rise`, `sink`, or `undecided` when `F_seg − m_i g_z` is within 2 standard errors
    /// of zero; `withheld` when the flow drifts through the window.
    pub verdict: String,
}

/// Each estimator of `F_seg` the run gives (docs/tether.md §4).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Estimators {
    /// `k (z_i − z_0) + m_i g_z` [N]; null without a tether.
    pub spring: Option<MeanEstimate>,
    /// The z component of the net contact force on the intruder [N].
    pub contact: Option<MeanEstimate>,
}

/// The local flow at `z_eq`, interpolated in the averaged profile; null outside it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Local {
    /// `z_eq`, the mean intruder height over the window [m].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub z_eq: f64,
    /// `p` [Pa].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub pressure: f64,
    /// `∂p/∂z` [Pa/m].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub pressure_gradient: f64,
    /// `γ̇` [1/s].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub shear_rate: f64,
    /// `∂γ̇/∂z` [1/(m s)].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub shear_rate_gradient: f64,
    /// `τ = −σ_xz` [Pa].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub shear_stress: f64,
    /// `∂τ/∂z` [Pa/m].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub shear_stress_gradient: f64,
    /// `φ` [-].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub packing_fraction: f64,
    /// `I = γ̇ d sqrt(ρ/p)` [-].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub inertial_number: f64,
    /// `μ = τ/p` [-].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub friction: f64,
}

/// The model's two force scales at `z_eq` [N].
struct ForceScales {
    /// `−(∂p/∂z) V_i`.
    gravity: f64,
    /// `(p/γ̇)(∂γ̇/∂z) V_i`.
    kinematic: f64,
}

/// One of the model's force scales at `z_eq` and its standard error, from the same blocks
/// as `local_stderr` [N].
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ForceScale {
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub value: f64,
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub stderr: f64,
}

/// The scaling law's prediction from the measured local flow; numbers are null where the
/// local flow is not one the law takes (`p ≤ 0` or `γ̇ ≤ 0`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PredictionSummary {
    /// The coefficient set (`jing2021` or a file).
    pub coefficients: String,
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub f_g: f64,
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub f_k: f64,
    /// `F_g = −f_g (∂p/∂z) V_i` [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub gravity: f64,
    /// `F_k = f_k (p/γ̇)(∂γ̇/∂z) V_i` [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub kinematic: f64,
    /// `F_g + F_k` [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub value: f64,
    /// The model's `m_i g_z` [N] (nominal intruder mass).
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub weight: f64,
    pub ratio: Option<f64>,
    /// Rise or sink where `value − weight` is beyond 2 of `stderr` (the sign alone where
    /// the blocks give no error), else undecided.
    pub verdict: Option<Verdict>,
    /// The standard error of `value` [N], from the blocks' local values.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub stderr: f64,
    /// The measured `F_seg` less `value` [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub difference: f64,
    /// Its standard error, both errors in quadrature [N].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub difference_stderr: f64,
    /// `agrees` when `difference` is within 2 of `difference_stderr`, `differs` beyond,
    /// `unknown` without an error on either side.
    pub agreement: String,
}

impl PredictionSummary {
    /// Takes in the prediction's standard error and weighs it, and the measured force's,
    /// in the verdict and the comparison.
    fn weigh(&mut self, stderr: f64, measured: &SegregationForce) {
        self.stderr = stderr;
        if !self.value.is_finite() {
            return;
        }
        self.verdict = Some(Verdict::of(
            self.value - self.weight,
            if stderr.is_finite() { stderr } else { 0.0 },
        ));
        self.difference = measured.value - self.value;
        self.difference_stderr = measured.stderr.hypot(stderr);
        self.agreement = if !self.difference_stderr.is_finite() {
            "unknown"
        } else if self.difference.abs() <= VERDICT_SIGMAS * self.difference_stderr {
            "agrees"
        } else {
            "differs"
        }
        .into();
    }
}

/// The time window used [s].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Window {
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub start: f64,
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub end: f64,
    pub snapshots: usize,
    pub intruder_samples: usize,
    /// The lid's drift over the window, the least-squares slope times its span [m]; null
    /// without a lid.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub lid_drift: f64,
    /// The kinetic energy's drift over the window, relative to its mean [-].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub kinetic_energy_drift: f64,
    /// For a run to a target error: how its window ended; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetOutcome>,
}

/// How the profiles were averaged.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Averaging {
    /// Bin width of the raw profiles [m].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub raw_bin_width: f64,
    /// Bin width analysed [m].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub bin_width: f64,
    /// The smoothing, in words.
    pub smoothing: String,
    /// Bins at each end of the profile where curved profiles are not differentiated exactly.
    pub edge_bins: usize,
}

/// Means of the global series over the window.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GlobalMeans {
    /// [Pa]; null without a top wall.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub top_wall_pressure: f64,
    /// [Pa].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub bottom_wall_pressure: f64,
    /// [J].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub kinetic_energy: f64,
    /// The lid's mean plane above the bottom wall's plane over the window [m]; null without
    /// a lid.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub lid_height: f64,
}

/// Everything `summary.json` holds (SI units; NaN is written as null).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// One entry per intruder, in the order of their numbers in the intruder table.
    pub intruders: Vec<IntruderSummary>,
    /// For each tether height that holds two or more intruders, their pooled F_seg.
    pub pooled: Vec<PooledForce>,
    /// The flow depth h held through the averaging window [m] (`global.lid_height` is the
    /// lid's mean plane over it); null for a run of an older version.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub flow_depth: f64,
    pub window: Window,
    pub averaging: Averaging,
    pub global: GlobalMeans,
    pub warnings: Vec<String>,
}

/// What one intruder measured, and what the model predicts for it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct IntruderSummary {
    /// Its number in the intruder table.
    pub intruder: u32,
    /// Its tether height `z₀ / h` [-].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub tether_height: f64,
    pub segregation_force: SegregationForce,
    pub estimators: Estimators,
    /// `z_eq` [m], as in `local`.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub z_eq: f64,
    pub local: Local,
    /// The standard error of each local value (`z_eq`'s is null: it is where they are
    /// taken), from [`ERROR_BLOCKS`] consecutive blocks of the window's snapshots.
    pub local_stderr: Local,
    /// `−(∂p/∂z) V_i`.
    pub gravity_force_scale: ForceScale,
    /// `(p/γ̇)(∂γ̇/∂z) V_i`.
    pub kinematic_force_scale: ForceScale,
    /// The law's F_seg with the coefficient set's forms f_g(R), f_k(R) (the default: the
    /// paper's, `jing2021`).
    pub predicted_force: PredictionSummary,
    /// For an R = 2 intruder, with the paper's fits to its R = 2 data alone
    /// (`segforce_model::R2_FIT`); absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted_force_r2_fit: Option<PredictionSummary>,
}

/// The intruders of one tether height taken together: the mean of their F_seg series at
/// each sample time, whose error (Zhang's and the blocking one, the larger reported) holds
/// whatever correlation there is between them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PooledForce {
    /// `z₀ / h` [-].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub tether_height: f64,
    /// The intruders' numbers.
    pub intruders: Vec<u32>,
    /// Their mean `z_eq` [m].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub z_eq: f64,
    pub segregation_force: SegregationForce,
    /// How many independent intruders the pooled error is worth, `mean_k(σ_k²) / σ²` with
    /// `σ_k` each member's error and `σ` the pooled one [-]: the member count where their
    /// forces are independent, fewer where they are correlated.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub equivalent_intruders: f64,
}

/// Reads the raw tables and `run_info.json` of `run`, writes `profiles.{csv,parquet}` and
/// `summary.json` there, and returns the summary.
pub fn analyze(run: &RunDir, options: &AnalysisOptions) -> Result<Summary, AnalysisError> {
    let info = run.read_run_info()?;
    let mut warnings: Vec<String> = info.steady_state_warning.iter().cloned().collect();
    let (start, end) = options.window.unwrap_or((info.steady_start, f64::INFINITY));
    if end <= start || start.is_nan() || end.is_nan() {
        return Err(AnalysisError::Invalid(format!(
            "window {start}:{end} s is empty"
        )));
    }
    let inside = |t: f64| t >= start && t <= end;
    let factor = coarsening_factor(&info, options.bin_width)?;

    // The tables are streamed: every row is counted, the window's F_seg series estimated
    // over passes through the intruder table, and the window's snapshots averaged as they
    // pass (the whole window and its blocks), so that a run of any length is analysed in
    // memory that does not grow with it.
    let mut series = WindowSeries::new(&info);
    let mut last_time = None;
    let intruder_rows = each_intruder_sample(run, |s| {
        if s.intruder as usize >= info.intruders.len() {
            return Err(AnalysisError::table(
                &run.csv_path(INTRUDER),
                format!(
                    "a sample at t = {} s is of intruder {} where the run has {}: the table \
                     was changed; restore it, or rerun",
                    s.time,
                    s.intruder,
                    info.intruders.len()
                ),
            ));
        }
        if inside(s.time) {
            series.add(&s);
            last_time = Some(s.time);
        }
        Ok(())
    })?;
    series.end_pass();
    while series.wants_pass() {
        each_intruder_sample(run, |s| {
            if inside(s.time) {
                series.add(&s);
            }
            Ok(())
        })?;
        series.end_pass();
    }
    // The global series in two passes: sums and the drifts' means, then the drifts.
    let mut global = GlobalWindow::default();
    let global_rows = each_global_sample(run, |g| {
        if inside(g.time) {
            global.add(0, &g);
        }
        Ok(())
    })?;
    each_global_sample(run, |g| {
        if inside(g.time) {
            global.add(1, &g);
        }
        Ok(())
    })?;
    let mut in_window = 0;
    let snapshots = each_profile(run, |p| {
        if p.z.len() != info.bins.count {
            return Err(AnalysisError::table(
                &run.csv_path(PROFILES_RAW),
                format!(
                    "the snapshot at t = {} s holds {} bins where the run has {}: the table \
                     was cut short or changed; restore it, or rerun",
                    p.time,
                    p.z.len(),
                    info.bins.count
                ),
            ));
        }
        in_window += usize::from(inside(p.time));
        Ok(())
    })?;
    check_counts(
        run,
        &info,
        SampleCounts {
            intruder: intruder_rows,
            profiles: snapshots,
            global: global_rows,
        },
    )?;
    let per_block = in_window / ERROR_BLOCKS;
    let mut whole = TimeMean::new(in_window);
    let mut block_means: Vec<TimeMean> = if per_block >= 2 {
        (0..ERROR_BLOCKS)
            .map(|_| TimeMean::new(per_block))
            .collect()
    } else {
        Vec::new()
    };
    let (mut index, mut first_time) = (0, None);
    each_profile(run, |p| {
        if !inside(p.time) {
            return Ok(());
        }
        let p = p.coarsen(factor);
        whole.add(&p)?;
        if let Some(block) = block_means.get_mut(index / per_block.max(1)) {
            block.add(&p)?;
        }
        first_time.get_or_insert(p.time);
        index += 1;
        Ok(())
    })?;
    let mean_of = |k: usize| global.sums[k] / global.count as f64;
    // The lid's mean plane over the window bounds the bed (NaN without a lid).
    let lid = Some(mean_of(LID)).filter(|h| h.is_finite());
    let averaged = derive(
        &whole,
        &options.smoothing,
        info.bed_diameter,
        info.bed_density,
        lid,
    )?;
    // The blocks keep the whole window's bed, so that each bin is in or out of all of them
    // (a block whose bed is too thin to differentiate is left out, and the errors are NaN).
    let blocks: Vec<AveragedProfile> = block_means
        .iter()
        .filter_map(|block| {
            derive(
                block,
                &options.smoothing,
                info.bed_diameter,
                info.bed_density,
                Some(averaged.bed_top),
            )
            .ok()
        })
        .collect();
    // A flow still drifting through the window has no steady F_seg to judge.
    let d = info.bed_diameter;
    let lid_drift = lid.map_or(f64::NAN, |_| global.lid.drift());
    let kinetic_energy_drift = global.kinetic_energy.drift() / mean_of(KINETIC_ENERGY);
    let drifting = lid_drift.abs() >= STEADY_LID_DRIFT * d
        || kinetic_energy_drift.abs() >= STEADY_KINETIC_ENERGY_DRIFT;
    if drifting {
        warnings.push(format!(
            "NOT STEADY through the averaging window: the lid moved {:+.3} d, the kinetic \
             energy {:+.1} %; F_seg's verdict is withheld",
            lid_drift / d,
            100.0 * kinetic_energy_drift
        ));
    }
    let coefficients = read_coefficients(run.root(), &info.coefficients)?;
    let reference = (options.smoothing != Smoothing::default())
        .then(|| {
            derive(
                &whole,
                &Smoothing::default(),
                info.bed_diameter,
                info.bed_density,
                lid,
            )
        })
        .and_then(Result::ok);
    let context = Context {
        info: &info,
        options,
        reference: reference.as_ref(),
        averaged: &averaged,
        blocks: &blocks,
        coefficients: &coefficients,
        drifting,
    };
    let several = info.intruders.len() > 1;
    let mut intruders = Vec::with_capacity(info.intruders.len());
    let per_intruder = series.intruders.first().map_or(0, |s| s.count);
    let WindowSeries {
        intruders: own_series,
        pools,
        ..
    } = series;
    for (k, own) in own_series.into_iter().enumerate() {
        let mut own_warnings = Vec::new();
        let summary = intruder_summary(&context, k, own, &mut own_warnings)?;
        warnings.extend(own_warnings.into_iter().map(|w| {
            if several {
                format!("intruder {k}: {w}")
            } else {
                w
            }
        }));
        intruders.push(summary);
    }
    let pooled = pooled_forces(&context, &intruders, pools);
    let summary = Summary {
        intruders,
        pooled,
        flow_depth: info.flow_depth.unwrap_or(f64::NAN),
        window: Window {
            start: first_time.map_or(start, |t: f64| t.max(start)),
            end: last_time.map_or(end, |t: f64| t.min(end)),
            snapshots: in_window,
            intruder_samples: per_intruder,
            lid_drift,
            kinetic_energy_drift,
            target: info.target.clone(),
        },
        averaging: Averaging {
            raw_bin_width: info.bins.width,
            bin_width: info.bins.width * factor as f64,
            smoothing: options.smoothing.to_string(),
            edge_bins: averaged.edge_bins,
        },
        global: GlobalMeans {
            top_wall_pressure: mean_of(TOP_WALL_PRESSURE),
            bottom_wall_pressure: mean_of(BOTTOM_WALL_PRESSURE),
            kinetic_energy: mean_of(KINETIC_ENERGY),
            lid_height: lid.map_or(f64::NAN, |h| h - info.bins.z_lo),
        },
        warnings,
    };
    // Written only once everything is computed: a refused analysis leaves the run's
    // previous profiles and summary as they were.
    profile_table(&averaged, &blocks).write_both(run.root(), PROFILES)?;
    write_json(&run.summary_path(), &SummaryFile::of(run, &summary)?)?;
    Ok(summary)
}

/// What `summary.json` names itself by.
pub const SUMMARY_SCHEMA: &str = "segforce-summary";
/// Its version: 2 added the schema, segforce's version, the units and the scenario; 3 named
/// each quantity a campaign's table takes as its column (`predicted_force_r2_fit.value`,
/// was `prediction_r2_fit.total`), each with its `value` and `stderr`. Version 2 is read
/// too ([`upgrade_from_version_2`]).
pub const SUMMARY_SCHEMA_VERSION: u32 = 3;

/// The unit of every number of `summary.json`, by its path (`[]` for each element of a
/// list), written out in the file by [`resolved_units`]: here `*` stands for each of
/// [`ESTIMATOR_NAMES`] and `as P` for the entries of `P`. Counts have none.
const UNITS: &[(&str, &str)] = &[
    ("intruders[].tether_height", "1"),
    ("intruders[].segregation_force.value", "N"),
    ("intruders[].segregation_force.stderr", "N"),
    ("intruders[].segregation_force.zhang_stderr", "N"),
    ("intruders[].segregation_force.block_stderr", "N"),
    ("intruders[].segregation_force.naive_stderr", "N"),
    ("intruders[].segregation_force.effective_samples", "1"),
    ("intruders[].segregation_force.correlation_time", "s"),
    ("intruders[].segregation_force.weight", "N"),
    ("intruders[].segregation_force.ratio", "1"),
    ("intruders[].estimators.*.mean", "N"),
    ("intruders[].estimators.*.stderr", "N"),
    ("intruders[].estimators.*.naive_stderr", "N"),
    ("intruders[].estimators.*.block_stderr", "N"),
    ("intruders[].estimators.*.statistical_inefficiency", "1"),
    ("intruders[].estimators.*.effective_samples", "1"),
    ("intruders[].estimators.*.correlation_time", "s"),
    ("intruders[].z_eq", "m"),
    ("intruders[].local.z_eq", "m"),
    ("intruders[].local.pressure", "Pa"),
    ("intruders[].local.pressure_gradient", "Pa/m"),
    ("intruders[].local.shear_rate", "1/s"),
    ("intruders[].local.shear_rate_gradient", "1/(m s)"),
    ("intruders[].local.shear_stress", "Pa"),
    ("intruders[].local.shear_stress_gradient", "Pa/m"),
    ("intruders[].local.packing_fraction", "1"),
    ("intruders[].local.inertial_number", "1"),
    ("intruders[].local.friction", "1"),
    ("intruders[].local_stderr", "as intruders[].local"),
    ("intruders[].gravity_force_scale.value", "N"),
    ("intruders[].gravity_force_scale.stderr", "N"),
    (
        "intruders[].kinematic_force_scale",
        "as intruders[].gravity_force_scale",
    ),
    ("intruders[].predicted_force.f_g", "1"),
    ("intruders[].predicted_force.f_k", "1"),
    ("intruders[].predicted_force.gravity", "N"),
    ("intruders[].predicted_force.kinematic", "N"),
    ("intruders[].predicted_force.value", "N"),
    ("intruders[].predicted_force.weight", "N"),
    ("intruders[].predicted_force.ratio", "1"),
    ("intruders[].predicted_force.stderr", "N"),
    ("intruders[].predicted_force.difference", "N"),
    ("intruders[].predicted_force.difference_stderr", "N"),
    (
        "intruders[].predicted_force_r2_fit",
        "as intruders[].predicted_force",
    ),
    ("pooled[].tether_height", "1"),
    ("pooled[].z_eq", "m"),
    (
        "pooled[].segregation_force",
        "as intruders[].segregation_force",
    ),
    ("pooled[].equivalent_intruders", "1"),
    ("flow_depth", "m"),
    ("window.start", "s"),
    ("window.end", "s"),
    ("window.lid_drift", "m"),
    ("window.kinetic_energy_drift", "1"),
    ("window.target.target_error", "N"),
    ("window.target.error", "N"),
    ("window.target.averaging", "s"),
    ("averaging.raw_bin_width", "m"),
    ("averaging.bin_width", "m"),
    ("global.top_wall_pressure", "Pa"),
    ("global.bottom_wall_pressure", "Pa"),
    ("global.kinetic_energy", "J"),
    ("global.lid_height", "m"),
];

/// The estimators of `intruders[].estimators`.
const ESTIMATOR_NAMES: [&str; 2] = ["spring", "contact"];

/// [`UNITS`] with its shorthand written out: each key the path of one number as the file
/// has it, so that a reader looks a unit up without rules of its own.
fn resolved_units() -> BTreeMap<String, &'static str> {
    let mut units = BTreeMap::new();
    let mut insert = |path: &str, unit: &'static str| {
        if path.contains('*') {
            for name in ESTIMATOR_NAMES {
                units.insert(path.replace('*', name), unit);
            }
        } else {
            units.insert(path.to_string(), unit);
        }
    };
    for &(path, unit) in UNITS {
        match unit.strip_prefix("as ") {
            Some(source) => {
                for &(other, unit) in UNITS {
                    if let Some(rest) = other.strip_prefix(source).filter(|r| r.starts_with('.')) {
                        insert(&format!("{path}{rest}"), unit);
                    }
                }
            }
            None => insert(path, unit),
        }
    }
    units
}

/// `summary.json` as written: what it is and which segforce wrote it, the unit of every
/// number, the run's resolved scenario, then the [`Summary`]; a reader needs no other file.
#[derive(Serialize)]
struct SummaryFile<'a> {
    schema: &'static str,
    schema_version: u32,
    segforce_version: &'a str,
    units: BTreeMap<String, String>,
    /// `scenario.resolved.toml`, every key written out; null where the run has none.
    scenario: serde_json::Value,
    #[serde(flatten)]
    summary: &'a Summary,
}

impl<'a> SummaryFile<'a> {
    fn of(run: &RunDir, summary: &'a Summary) -> Result<Self, AnalysisError> {
        let path = run.scenario_path();
        let scenario = match std::fs::read_to_string(&path) {
            Ok(text) => {
                let value: toml::Value = toml::from_str(&text).map_err(|e| {
                    AnalysisError::table(&path, format!("not a scenario: {}", e.message()))
                })?;
                serde_json::to_value(value).map_err(|source| AnalysisError::Json {
                    path: path.display().to_string(),
                    source,
                })?
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => serde_json::Value::Null,
            Err(e) => return Err(AnalysisError::io(&path, e)),
        };
        Ok(SummaryFile {
            schema: SUMMARY_SCHEMA,
            schema_version: SUMMARY_SCHEMA_VERSION,
            segforce_version: env!("CARGO_PKG_VERSION"),
            units: owned_units(),
            scenario,
            summary,
        })
    }
}

/// [`resolved_units`] as a reader holds them.
fn owned_units() -> BTreeMap<String, String> {
    resolved_units()
        .into_iter()
        .map(|(path, unit)| (path, unit.to_string()))
        .collect()
}

/// `summary.json` as a reader takes it: what [`SummaryFile`] wrote, typed.
#[derive(Clone, Debug)]
pub struct SummaryRecord {
    pub segforce_version: String,
    pub units: BTreeMap<String, String>,
    /// The run's resolved scenario, every key written out; null where the run has none.
    pub scenario: serde_json::Value,
    pub summary: Summary,
}

/// Reads the run's `summary.json`, refusing one of another schema or version, or one whose
/// fields do not match, naming the file and the field.
pub fn read_summary(run: &RunDir) -> Result<SummaryRecord, AnalysisError> {
    let path = run.summary_path();
    let text = std::fs::read_to_string(&path).map_err(|e| AnalysisError::io(&path, e))?;
    let refuse = |why: String| AnalysisError::table(&path, why);
    let mut value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| refuse(format!("not a run summary (JSON): {e}")))?;
    let mut take = |key: &str| value.as_object_mut().and_then(|o| o.remove(key));
    let (schema, version) = (take("schema"), take("schema_version"));
    let (segforce_version, units, scenario) = (
        take("segforce_version"),
        take("units"),
        take("scenario").unwrap_or_default(),
    );
    let version_number = version.as_ref().and_then(serde_json::Value::as_u64);
    if schema.as_ref().and_then(|s| s.as_str()) != Some(SUMMARY_SCHEMA)
        || !matches!(version_number, Some(2 | 3))
    {
        let shown = |v: Option<serde_json::Value>| v.map_or("(none)".into(), |v| v.to_string());
        return Err(refuse(format!(
            "a summary of schema {} version {}, not {SUMMARY_SCHEMA} version 2 or \
             {SUMMARY_SCHEMA_VERSION}: rerun `segforce analyze` on the run",
            shown(schema),
            shown(version),
        )));
    }
    let typed = |e: serde_path_to_error::Error<serde_json::Error>| {
        refuse(format!(
            "`{}`: {}; not a summary this segforce reads: rerun `segforce analyze` on the run",
            e.path(),
            e.inner()
        ))
    };
    let units = if version_number == Some(2) {
        upgrade_from_version_2(&mut value);
        owned_units()
    } else {
        serde_path_to_error::deserialize(units.unwrap_or_default()).map_err(typed)?
    };
    Ok(SummaryRecord {
        segforce_version: segforce_version
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        units,
        scenario,
        summary: serde_path_to_error::deserialize(value).map_err(typed)?,
    })
}

impl SummaryRecord {
    /// The record as `summary.json` of this version has it: a file of an older version,
    /// read in, comes out under this version's names and units.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string(&SummaryFile {
            schema: SUMMARY_SCHEMA,
            schema_version: SUMMARY_SCHEMA_VERSION,
            segforce_version: &self.segforce_version,
            units: self.units.clone(),
            scenario: self.scenario.clone(),
            summary: &self.summary,
        })
    }
}

/// A version-2 summary under version 3's names, its numbers untouched: `mean` of
/// `segregation_force` and `total` of a prediction become `value`, `prediction` and
/// `prediction_r2_fit` become `predicted_force` and `predicted_force_r2_fit`, and
/// `force_scales` with `force_scales_stderr` become `gravity_force_scale` and
/// `kinematic_force_scale`, each a value and its error. The units are version 3's.
fn upgrade_from_version_2(summary: &mut serde_json::Value) {
    use serde_json::{Map, Value};
    fn rename(entry: &mut Map<String, Value>, from: &str, to: &str) {
        if let Some(v) = entry.remove(from) {
            entry.insert(to.into(), v);
        }
    }
    fn rename_in(entry: &mut Map<String, Value>, table: &str, from: &str, to: &str) {
        if let Some(table) = entry.get_mut(table).and_then(Value::as_object_mut) {
            rename(table, from, to);
        }
    }
    let mut entries = |key: &str, upgrade: &dyn Fn(&mut Map<String, Value>)| {
        if let Some(Value::Array(list)) = summary.get_mut(key) {
            list.iter_mut()
                .filter_map(Value::as_object_mut)
                .for_each(upgrade);
        }
    };
    entries("intruders", &|entry| {
        rename_in(entry, "segregation_force", "mean", "value");
        for (from, to) in [
            ("prediction", "predicted_force"),
            ("prediction_r2_fit", "predicted_force_r2_fit"),
        ] {
            rename(entry, from, to);
            rename_in(entry, to, "total", "value");
        }
        let scales = entry.remove("force_scales");
        let errors = entry.remove("force_scales_stderr");
        for (name, column) in [
            ("gravity", "gravity_force_scale"),
            ("kinematic", "kinematic_force_scale"),
        ] {
            let of = |table: &Option<Value>| table.as_ref().and_then(|t| t.get(name)).cloned();
            if let (Some(value), Some(stderr)) = (of(&scales), of(&errors)) {
                let scale = serde_json::json!({ "value": value, "stderr": stderr });
                entry.insert(column.into(), scale);
            }
        }
    });
    entries("pooled", &|entry| {
        rename_in(entry, "segregation_force", "mean", "value");
    });
}

/// What every intruder's analysis shares.
struct Context<'a> {
    info: &'a RunInfo,
    options: &'a AnalysisOptions,
    /// The window averaged with the default smoothing, where another was asked for: the
    /// reference of the smoothing check.
    reference: Option<&'a AveragedProfile>,
    averaged: &'a AveragedProfile,
    blocks: &'a [AveragedProfile],
    coefficients: &'a Coefficients,
    /// The flow drifts through the window: verdicts are withheld.
    drifting: bool,
}

/// F_seg's estimate of `series` with its conservative error, weight and verdict.
fn segregation_force(
    estimator: &str,
    chosen: &MeanEstimate,
    weight: f64,
    drifting: bool,
) -> SegregationForce {
    // The conservative error: the larger of the two estimates.
    let stderr = chosen.stderr.max(chosen.block_stderr);
    let net = chosen.mean - weight;
    let verdict = if drifting {
        "withheld"
    } else {
        match Verdict::of(net, stderr) {
            Verdict::Rise => "rise",
            Verdict::Sink => "sink",
            Verdict::Balanced | Verdict::Undecided => "undecided",
        }
    };
    SegregationForce {
        estimator: estimator.into(),
        value: chosen.mean,
        stderr,
        zhang_stderr: chosen.stderr,
        block_stderr: chosen.block_stderr,
        naive_stderr: chosen.naive_stderr,
        effective_samples: chosen.effective_samples,
        correlation_time: chosen.correlation_time,
        samples: chosen.samples,
        weight,
        ratio: if weight > 0.0 {
            chosen.mean / weight
        } else {
            f64::NAN
        },
        verdict: verdict.into(),
    }
}

/// The global series over the window, read in two passes: the sums of the lid's height,
/// the kinetic energy and the wall pressures, in the table's order, and the drifts of the
/// first two.
#[derive(Default)]
struct GlobalWindow {
    count: usize,
    sums: [f64; 4],
    lid: LineDrift,
    kinetic_energy: LineDrift,
}

/// The indices of [`GlobalWindow::sums`].
const LID: usize = 0;
const KINETIC_ENERGY: usize = 1;
const TOP_WALL_PRESSURE: usize = 2;
const BOTTOM_WALL_PRESSURE: usize = 3;

impl GlobalWindow {
    fn add(&mut self, pass: usize, g: &GlobalSample) {
        if pass == 0 {
            if self.count == 0 {
                self.sums = [-0.0; 4];
            }
            self.count += 1;
            let values = [
                g.top_wall_height,
                g.kinetic_energy,
                g.top_wall_pressure,
                g.bottom_wall_pressure,
            ];
            for (sum, v) in self.sums.iter_mut().zip(values) {
                *sum += v;
            }
        }
        self.lid.add(pass, g.time, g.top_wall_height);
        self.kinetic_energy.add(pass, g.time, g.kinetic_energy);
    }
}

/// The window's F_seg series, estimated as the intruder table passes: each intruder's two
/// (the spring's F_seg and the vertical contact force) and, for each tether height that
/// holds two or more intruders, the mean of theirs at each sample time.
struct WindowSeries {
    intruders: Vec<OwnSeries>,
    pools: Vec<Pool>,
    /// Passes through the table ended so far.
    passes: usize,
}

/// One intruder's series in the window.
struct OwnSeries {
    /// The spring's F_seg [N]; `None` for an intruder without a tether.
    spring: Option<MeanEstimator>,
    /// The vertical contact force [N].
    contact: MeanEstimator,
    /// Σ z [m] over the first pass, in the samples' order.
    z_sum: f64,
    count: usize,
}

/// The intruders of one tether height taken together.
struct Pool {
    tether_height: f64,
    members: Vec<usize>,
    spring: MeanEstimator,
    contact: MeanEstimator,
    /// Σ of the members' two forces at the current sample time so far, and how many.
    partial: (f64, f64, usize),
}

impl WindowSeries {
    fn new(info: &RunInfo) -> WindowSeries {
        let intruders = info
            .intruders
            .iter()
            .map(|own| OwnSeries {
                spring: own.tether.map(|_| MeanEstimator::new()),
                contact: MeanEstimator::new(),
                z_sum: -0.0,
                count: 0,
            })
            .collect();
        let mut heights: Vec<f64> = info.intruders.iter().map(|i| i.tether_height).collect();
        heights.sort_by(f64::total_cmp);
        heights.dedup();
        let pools = heights
            .into_iter()
            .filter_map(|height| {
                let members: Vec<usize> = (0..info.intruders.len())
                    .filter(|&k| info.intruders[k].tether_height == height)
                    .collect();
                (members.len() >= 2).then(|| Pool {
                    tether_height: height,
                    members,
                    spring: MeanEstimator::new(),
                    contact: MeanEstimator::new(),
                    partial: (-0.0, -0.0, 0),
                })
            })
            .collect();
        WindowSeries {
            intruders,
            pools,
            passes: 0,
        }
    }

    fn estimators(&mut self) -> impl Iterator<Item = &mut MeanEstimator> {
        self.intruders
            .iter_mut()
            .flat_map(|own| own.spring.iter_mut().chain([&mut own.contact]))
            .chain(
                self.pools
                    .iter_mut()
                    .flat_map(|pool| [&mut pool.spring, &mut pool.contact]),
            )
            .filter(|e| e.wants_pass())
    }

    fn wants_pass(&mut self) -> bool {
        self.estimators().next().is_some()
    }

    /// The next sample in the window, the samples of one time in the intruders' order.
    fn add(&mut self, s: &IntruderSample) {
        let k = s.intruder as usize;
        let (spring, contact) = (s.segregation_force, s.contact_force.z);
        let first = self.passes == 0;
        let own = &mut self.intruders[k];
        if let Some(e) = own.spring.as_mut().filter(|e| e.wants_pass()) {
            e.add(spring);
        }
        if own.contact.wants_pass() {
            own.contact.add(contact);
        }
        if first {
            own.z_sum += s.z;
            own.count += 1;
        }
        for pool in self.pools.iter_mut().filter(|p| p.members.contains(&k)) {
            pool.partial.0 += spring;
            pool.partial.1 += contact;
            pool.partial.2 += 1;
            if pool.partial.2 == pool.members.len() {
                let n = pool.members.len() as f64;
                for (e, sum) in [
                    (&mut pool.spring, pool.partial.0),
                    (&mut pool.contact, pool.partial.1),
                ] {
                    if e.wants_pass() {
                        e.add(sum / n);
                    }
                }
                pool.partial = (-0.0, -0.0, 0);
            }
        }
    }

    fn end_pass(&mut self) {
        self.estimators().for_each(MeanEstimator::end_pass);
        self.passes += 1;
    }
}

/// The summary of intruder `k` from its series in the window.
fn intruder_summary(
    c: &Context,
    k: usize,
    own_series: OwnSeries,
    warnings: &mut Vec<String>,
) -> Result<IntruderSummary, AnalysisError> {
    let info = c.info;
    let own = &info.intruders[k];
    let interval = info.intruder_interval;
    let n = own_series.count;
    let spring = own_series.spring.and_then(|e| e.finish(interval));
    let contact = own_series.contact.finish(interval);
    let (estimator, chosen) = match (&spring, &contact) {
        (Some(s), _) => ("spring", s),
        (None, Some(c)) => ("contact", c),
        (None, None) => {
            return Err(AnalysisError::Invalid(format!(
                "the window holds {n} samples of intruder {k}, too few for a mean"
            )))
        }
    };
    let weight = own.mass * info.gravity_z;
    let segregation_force = segregation_force(estimator, chosen, weight, c.drifting);
    if chosen.effective_samples < FEW_EFFECTIVE_SAMPLES {
        warnings.push(format!(
            "only {:.1} effective samples of F_seg: its error bar is itself uncertain; run longer",
            chosen.effective_samples
        ));
    }
    if !chosen.block_plateau {
        warnings.push(
            "the blocking estimate of the error found no plateau: the window is short against the correlation time".into(),
        );
    }
    if (chosen.block_stderr - chosen.stderr).abs() > ERROR_ESTIMATES_DISAGREE * chosen.stderr {
        warnings.push(format!(
            "the two error estimates disagree: Zhang {:.3e} N, blocking {:.3e} N",
            chosen.stderr, chosen.block_stderr
        ));
    }

    let z_eq = own_series.z_sum / n as f64;
    let intruder = Intruder::new(info.size_ratio, info.density_ratio)?;
    let bed = Bed::new(info.bed_diameter, info.bed_density)?;
    let local = local_values(c.averaged, &bed, z_eq, warnings);
    if let Some(reference) = c.reference {
        smoothing_check(c, reference, &bed, z_eq, &local, warnings);
    }
    let volume = intruder.volume(&bed);
    let force_scales = force_scales(&local, volume);
    let (mut prediction, mut prediction_r2_fit) =
        prediction(c.coefficients, info, &local, bed, &intruder, warnings);
    let errors = BlockErrors::of(c.blocks, &|block: &AveragedProfile| {
        let local = local_values(block, &bed, z_eq, &mut Vec::new());
        let (main, r2) = self::prediction(
            c.coefficients,
            info,
            &local,
            bed,
            &intruder,
            &mut Vec::new(),
        );
        let scales = self::force_scales(&local, volume);
        (local, scales, main.value, r2.map_or(f64::NAN, |p| p.value))
    });
    prediction.weigh(errors.prediction, &segregation_force);
    if let Some(r2) = prediction_r2_fit.as_mut() {
        r2.weigh(errors.prediction_r2_fit, &segregation_force);
    }
    Ok(IntruderSummary {
        intruder: k as u32,
        tether_height: own.tether_height,
        segregation_force,
        estimators: Estimators { spring, contact },
        z_eq,
        local,
        local_stderr: errors.local,
        gravity_force_scale: ForceScale {
            value: force_scales.gravity,
            stderr: errors.force_scales.gravity,
        },
        kinematic_force_scale: ForceScale {
            value: force_scales.kinematic,
            stderr: errors.force_scales.kinematic,
        },
        predicted_force: prediction,
        predicted_force_r2_fit: prediction_r2_fit,
    })
}

/// Warns where a smoothing other than the default turns a gradient at `z_eq` to the other
/// sign than the default gives: it is too wide for the profile.
fn smoothing_check(
    c: &Context,
    reference: &AveragedProfile,
    bed: &Bed,
    z_eq: f64,
    local: &Local,
    warnings: &mut Vec<String>,
) {
    let base = local_values(reference, bed, z_eq, &mut Vec::new());
    for (name, mine, theirs) in [
        ("dp/dz", local.pressure_gradient, base.pressure_gradient),
        (
            "d(shear rate)/dz",
            local.shear_rate_gradient,
            base.shear_rate_gradient,
        ),
    ] {
        if mine * theirs < 0.0 {
            warnings.push(format!(
                "the smoothing ({}) gives {name} = {mine:.4e} at z_eq, of the other sign than \
                 the default smoothing ({}), {theirs:.4e}: it is too wide for this profile",
                c.options.smoothing,
                Smoothing::default()
            ));
        }
    }
}

/// The mean of several intruders' series at each sample time, as long as the shortest.
pub fn pooled_series(series: &[&[f64]]) -> Vec<f64> {
    let length = series.iter().map(|s| s.len()).min().unwrap_or(0);
    let n = series.len() as f64;
    (0..length)
        .map(|t| series.iter().map(|s| s[t]).sum::<f64>() / n)
        .collect()
}

/// Pools the intruders of each tether height that holds two or more: the mean of their
/// series at each sample time, of the estimator their first member's F_seg took.
fn pooled_forces(c: &Context, intruders: &[IntruderSummary], pools: Vec<Pool>) -> Vec<PooledForce> {
    pools
        .into_iter()
        .filter_map(|pool| {
            let members = pool.members;
            let n = members.len() as f64;
            let estimator = intruders[members[0]].segregation_force.estimator.as_str();
            let series = if estimator == "spring" {
                pool.spring
            } else {
                pool.contact
            };
            let estimate = series.finish(c.info.intruder_interval)?;
            let weight = members
                .iter()
                .map(|&k| intruders[k].segregation_force.weight)
                .sum::<f64>()
                / n;
            let force = segregation_force(estimator, &estimate, weight, c.drifting);
            let own_variance = members
                .iter()
                .map(|&k| intruders[k].segregation_force.stderr.powi(2))
                .sum::<f64>()
                / n;
            Some(PooledForce {
                tether_height: pool.tether_height,
                intruders: members.iter().map(|&k| k as u32).collect(),
                z_eq: members.iter().map(|&k| intruders[k].z_eq).sum::<f64>() / n,
                equivalent_intruders: own_variance / force.stderr.powi(2),
                segregation_force: force,
            })
        })
        .collect()
}

/// Refuses raw tables that hold other sample counts than the run recorded.
fn check_counts(run: &RunDir, info: &RunInfo, found: SampleCounts) -> Result<(), AnalysisError> {
    let Some(recorded) = info.recorded else {
        return Ok(());
    };
    for (stem, what, found, recorded) in [
        (INTRUDER, "samples", found.intruder, recorded.intruder),
        (PROFILES_RAW, "snapshots", found.profiles, recorded.profiles),
        (GLOBAL, "samples", found.global, recorded.global),
    ] {
        if found != recorded {
            return Err(AnalysisError::table(
                &run.csv_path(stem),
                format!(
                    "holds {found} {what} where the run recorded {recorded}: the table was cut \
                     short or changed; restore it, or rerun"
                ),
            ));
        }
    }
    Ok(())
}

/// How many raw bins make one analysed bin.
fn coarsening_factor(info: &RunInfo, bin_width: Option<f64>) -> Result<usize, AnalysisError> {
    let Some(width) = bin_width else {
        return Ok(1);
    };
    let raw = info.bins.width;
    let factor = (width / raw).round();
    if factor < 1.0 || factor.is_nan() || (width - factor * raw).abs() > 1e-6 * raw {
        return Err(AnalysisError::Invalid(format!(
            "bin width {width} m: the raw profiles have bins of {raw} m, and re-binning can only \
             merge whole raw bins, so the width must be a multiple of {raw} m"
        )));
    }
    Ok(factor as usize)
}

fn local_values(
    averaged: &AveragedProfile,
    bed: &Bed,
    z_eq: f64,
    warnings: &mut Vec<String>,
) -> Local {
    let at = |values: &[f64]| interpolate(&averaged.z, values, z_eq).unwrap_or(f64::NAN);
    let z = &averaged.z;
    let n = z.len();
    // The bins start at the bottom wall's plane.
    let bottom = z[0] - 0.5 * (z[1] - z[0]);
    let margin = EDGE_DIAMETERS * bed.diameter();
    if interpolate(z, z, z_eq).is_none() {
        warnings.push(format!(
            "z_eq = {z_eq:.5} m lies outside the profile ({:.5} to {:.5} m): no local values",
            z[0],
            z[n - 1]
        ));
    } else if z_eq < bottom + margin || z_eq > averaged.bed_top - margin {
        warnings.push(format!(
            "z_eq = {z_eq:.5} m lies within {EDGE_DIAMETERS} d of the bed's edge (bottom wall at \
             {bottom:.5} m, top at {:.5} m), where smoothing and differences are one-sided",
            averaged.bed_top
        ));
    }
    let packing: Vec<f64> = averaged.fields.iter().map(|f| f.packing_fraction).collect();
    let (pressure, shear_rate, shear_stress) = (
        at(&averaged.pressure),
        at(&averaged.shear_rate),
        at(&averaged.shear_stress),
    );
    // I and μ of the interpolated p, γ̇ and τ (not interpolated ratios), as the model
    // would compute them from these local values.
    let (inertial_number, friction) = if pressure > 0.0 {
        (
            shear_rate.abs() * bed.diameter() * (bed.density() / pressure).sqrt(),
            shear_stress / pressure,
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    Local {
        z_eq,
        pressure,
        pressure_gradient: at(&averaged.pressure_gradient),
        shear_rate,
        shear_rate_gradient: at(&averaged.shear_rate_gradient),
        shear_stress,
        shear_stress_gradient: at(&averaged.shear_stress_gradient),
        packing_fraction: at(&packing),
        inertial_number,
        friction,
    }
}

/// The paper's set, or a TOML file (relative paths from the run directory).
fn read_coefficients(root: &Path, name: &str) -> Result<Coefficients, AnalysisError> {
    if name == JING2021 {
        return Ok(Coefficients::jing2021());
    }
    let path = root.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| AnalysisError::io(&path, e))?;
    Coefficients::from_toml_str(&text)
        .map_err(|e| AnalysisError::Invalid(format!("coefficients {}: {e}", path.display())))
}

/// The prediction with the coefficient set's R-forms, and for an R = 2 intruder also with
/// the paper's R = 2 fits.
fn prediction(
    coefficients: &Coefficients,
    info: &RunInfo,
    local: &Local,
    bed: Bed,
    intruder: &Intruder,
    warnings: &mut Vec<String>,
) -> (PredictionSummary, Option<PredictionSummary>) {
    let flow = LocalFlow::new(
        local.pressure,
        local.pressure_gradient,
        local.shear_rate,
        local.shear_rate_gradient,
    )
    .and_then(|flow| LocalConditions::new(flow, bed, info.gravity_z));
    let at_r2 = intruder.size_ratio() == 2.0;
    let r2_name = format!(
        "{JING2021} R = 2 fits (f_g = {}, f_k = {})",
        R2_FIT.0, R2_FIT.1
    );
    match flow {
        Ok(conditions) => {
            let p = predict(coefficients, &conditions, intruder);
            let r2 = at_r2.then(|| {
                let p = predict_with_factors(R2_FIT.0, R2_FIT.1, &conditions, intruder);
                summarize(r2_name, &p)
            });
            (summarize(info.coefficients.clone(), &p), r2)
        }
        Err(error) => {
            warnings.push(format!(
                "no prediction: the local flow at z_eq is not one the scaling law takes ({error})"
            ));
            let none = |coefficients| PredictionSummary {
                coefficients,
                f_g: f64::NAN,
                f_k: f64::NAN,
                gravity: f64::NAN,
                kinematic: f64::NAN,
                value: f64::NAN,
                weight: f64::NAN,
                ratio: None,
                verdict: None,
                stderr: f64::NAN,
                difference: f64::NAN,
                difference_stderr: f64::NAN,
                agreement: "unknown".into(),
            };
            (
                none(info.coefficients.clone()),
                at_r2.then(|| none(r2_name)),
            )
        }
    }
}

fn summarize(coefficients: String, p: &Prediction) -> PredictionSummary {
    PredictionSummary {
        coefficients,
        f_g: p.f_g,
        f_k: p.f_k,
        gravity: p.gravity,
        kinematic: p.kinematic,
        value: p.total,
        weight: p.weight,
        ratio: p.ratio,
        verdict: Some(p.verdict),
        stderr: f64::NAN,
        difference: f64::NAN,
        difference_stderr: f64::NAN,
        agreement: "unknown".into(),
    }
}

fn force_scales(local: &Local, volume: f64) -> ForceScales {
    ForceScales {
        gravity: gravity_force_scale(local.pressure_gradient, volume),
        kinematic: local.pressure / local.shear_rate * local.shear_rate_gradient * volume,
    }
}

/// The window's snapshots are cut into this many consecutive blocks for the errors of the
/// local values: a block, a tenth of the window (0.2 s of the default 2 s), is far longer
/// than the milliseconds over which a bin's stress decorrelates, so the blocks' values are
/// close to independent and their spread over √blocks is the standard error.
pub const ERROR_BLOCKS: usize = 10;

/// The standard error of a mean from the values of the [`ERROR_BLOCKS`] blocks, their
/// spread over √blocks; NaN with fewer blocks, or where a block's value is NaN.
fn block_stderr(values: impl Iterator<Item = f64>) -> f64 {
    let values: Vec<f64> = values.collect();
    if values.len() < ERROR_BLOCKS {
        return f64::NAN;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
}

/// Standard errors of the values at `z_eq` from the spread over the blocks.
struct BlockErrors {
    local: Local,
    force_scales: ForceScales,
    prediction: f64,
    prediction_r2_fit: f64,
}

/// What one block gives: its local values, force scales and predicted totals.
type BlockValues = (Local, ForceScales, f64, f64);

impl BlockErrors {
    fn of(blocks: &[AveragedProfile], evaluate: &dyn Fn(&AveragedProfile) -> BlockValues) -> Self {
        let values: Vec<BlockValues> = blocks.iter().map(evaluate).collect();
        let stderr = |f: &dyn Fn(&BlockValues) -> f64| block_stderr(values.iter().map(f));
        BlockErrors {
            local: Local {
                z_eq: f64::NAN,
                pressure: stderr(&|b| b.0.pressure),
                pressure_gradient: stderr(&|b| b.0.pressure_gradient),
                shear_rate: stderr(&|b| b.0.shear_rate),
                shear_rate_gradient: stderr(&|b| b.0.shear_rate_gradient),
                shear_stress: stderr(&|b| b.0.shear_stress),
                shear_stress_gradient: stderr(&|b| b.0.shear_stress_gradient),
                packing_fraction: stderr(&|b| b.0.packing_fraction),
                inertial_number: stderr(&|b| b.0.inertial_number),
                friction: stderr(&|b| b.0.friction),
            },
            force_scales: ForceScales {
                gravity: stderr(&|b| b.1.gravity),
                kinematic: stderr(&|b| b.1.kinematic),
            },
            prediction: stderr(&|b| b.2),
            prediction_r2_fit: stderr(&|b| b.3),
        }
    }
}

/// The averaged profile's columns, and for the quantities the study plots (φ, u_x and the
/// derived ones) their per-bin standard errors from the blocks (`<name>_stderr`, NaN where
/// there are too few blocks or beyond the bed).
fn profile_table(averaged: &AveragedProfile, blocks: &[AveragedProfile]) -> Table {
    let mut columns = vec![
        Column::float("z", "m", averaged.z.clone()),
        Column::integer(
            "in_bed",
            averaged.in_bed.iter().map(|&b| i64::from(b)).collect(),
        ),
    ];
    let values: Vec<_> = averaged.fields.iter().map(|f| f.to_values()).collect();
    for (f, (name, unit)) in field_names().into_iter().enumerate() {
        columns.push(Column::float(
            name,
            unit,
            values.iter().map(|v| v[f]).collect(),
        ));
    }
    type Values = fn(&AveragedProfile) -> Vec<f64>;
    let with_errors: [(&str, &str, Values); 10] = [
        ("packing_fraction", "1", |p| {
            p.fields.iter().map(|f| f.packing_fraction).collect()
        }),
        ("velocity_x", "m/s", |p| {
            p.fields.iter().map(|f| f.velocity.x).collect()
        }),
        ("pressure", "Pa", |p| p.pressure.clone()),
        ("shear_stress", "Pa", |p| p.shear_stress.clone()),
        ("shear_rate", "1/s", |p| p.shear_rate.clone()),
        ("shear_rate_gradient", "1/(m s)", |p| {
            p.shear_rate_gradient.clone()
        }),
        ("pressure_gradient", "Pa/m", |p| p.pressure_gradient.clone()),
        ("shear_stress_gradient", "Pa/m", |p| {
            p.shear_stress_gradient.clone()
        }),
        ("inertial_number", "1", |p| p.inertial_number.clone()),
        ("friction", "1", |p| p.friction.clone()),
    ];
    // The two fields are among the columns above already.
    for (name, unit, values) in &with_errors[2..] {
        columns.push(Column::float(*name, *unit, values(averaged)));
    }
    for (name, unit, values) in with_errors {
        let per_block: Vec<Vec<f64>> = blocks.iter().map(values).collect();
        let stderr = (0..averaged.z.len())
            .map(|k| block_stderr(per_block.iter().map(|b| b[k])))
            .collect();
        columns.push(Column::float(format!("{name}_stderr"), unit, stderr));
    }
    Table { columns }
}
