//! `segforce analyze RUN_DIR`: recomputes the segregation force, the local flow and the
//! model's prediction from a run's saved tables, without rerunning it, and writes
//! `profiles.{csv,parquet}` and `summary.json` into the run directory.

use std::path::PathBuf;

use anyhow::{ensure, Context, Result};
use clap::Args;
use segforce_analysis::statistics::MeanEstimate;
use segforce_analysis::{analyze, AnalysisOptions, IntruderSummary, RunDir, Smoothing, Summary};
use segforce_samplers::Kernel;

/// Recompute F_seg, its error, the local flow at z_eq and the model's prediction from a
/// run directory's saved tables (no rerun).
#[derive(Args)]
pub struct AnalyzeArgs {
    /// The run directory (holding run_info.json and the raw tables).
    run_dir: PathBuf,

    /// Time window T0:T1 in seconds (T1 may be left out: to the end)
    /// [default: the run's steady start to the end].
    #[arg(long, value_name = "T0:T1", value_parser = parse_window)]
    window: Option<(f64, f64)>,

    /// Bin width in metres. The raw profiles can only be merged, so W must be a whole
    /// multiple of the raw bin width (run_info.json's bins.width) [default: the raw width].
    #[arg(long, value_name = "W")]
    bin: Option<f64>,

    /// Moving average over N equally weighted bins, N odd (1: none) [default: 5].
    #[arg(long, value_name = "N", conflicts_with = "kernel")]
    smoothing: Option<usize>,

    /// Smooth with a kernel instead of the moving average: gauss:W (standard deviation W
    /// in metres) or lucy:C (cutoff C in metres).
    #[arg(long, value_name = "gauss:W|lucy:C", value_parser = parse_kernel)]
    kernel: Option<Kernel>,
}

fn parse_window(text: &str) -> Result<(f64, f64), String> {
    let (start, end) = text
        .split_once(':')
        .ok_or_else(|| format!("'{text}' is not T0:T1"))?;
    let number = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{s}' in '{text}' is not a time in seconds"))
    };
    let end = if end.trim().is_empty() {
        f64::INFINITY
    } else {
        number(end)?
    };
    Ok((number(start)?, end))
}

fn parse_kernel(text: &str) -> Result<Kernel, String> {
    text.parse()
        .map_err(|e: segforce_samplers::SamplerError| e.to_string())
}

pub fn run(args: AnalyzeArgs) -> Result<()> {
    let smoothing = match (args.kernel, args.smoothing) {
        (Some(kernel), _) => Smoothing::Kernel(kernel),
        (None, Some(bins)) => {
            ensure!(
                bins % 2 == 1,
                "--smoothing {bins}: the moving average needs an odd number of bins"
            );
            Smoothing::MovingAverage { bins }
        }
        (None, None) => Smoothing::default(),
    };
    let options = AnalysisOptions {
        window: args.window,
        bin_width: args.bin,
        smoothing,
    };
    let run = RunDir::new(&args.run_dir);
    let summary =
        analyze(&run, &options).with_context(|| format!("analysing {}", args.run_dir.display()))?;
    print!("{}", report(&summary, &run));
    Ok(())
}

/// One intruder's lines: F_seg and its estimators, the local flow, the force scales, the
/// predictions and the verdicts.
fn intruder_report(s: &IntruderSummary) -> String {
    let mut out = String::new();
    let f = &s.segregation_force;
    // Without gravity along z (a vertical silo) there is no weight to compare with.
    let ratio = if f.ratio.is_finite() {
        format!("ratio {:.3}", f.ratio)
    } else {
        "no ratio without g_z".to_string()
    };
    out += &format!(
        "F_seg         {:+.4e} ± {:.2e} N ({} estimator, the larger of its two errors; weight m_i g_z = {:.4e} N, {ratio})\n",
        f.value, f.stderr, f.estimator, f.weight
    );
    if let Some(e) = &s.estimators.spring {
        out += &estimate_line("spring", e);
    }
    if let Some(e) = &s.estimators.contact {
        out += &estimate_line("contact", e);
    }
    let l = &s.local;
    out += &format!(
        "local at z_eq = {:.5} m: p {:.1} Pa, dp/dz {:.4e} Pa/m, shear rate {:.3} 1/s, \
         d(shear rate)/dz {:.4e} 1/(m s), I {:.4}, mu {:.4}, phi {:.4}\n",
        l.z_eq,
        l.pressure,
        l.pressure_gradient,
        l.shear_rate,
        l.shear_rate_gradient,
        l.inertial_number,
        l.friction,
        l.packing_fraction
    );
    out += &format!(
        "force scales  gravity -(dp/dz) V_i {:+.4e} N, kinematic (p/shear rate)(d shear rate/dz) V_i {:+.4e} N\n",
        s.gravity_force_scale.value, s.kinematic_force_scale.value
    );
    let p = &s.predicted_force;
    out += &format!(
        "prediction    ({}) F_g {:+.4e} N + F_k {:+.4e} N = {:+.4e} ± {:.2e} N\n",
        p.coefficients, p.gravity, p.kinematic, p.value, p.stderr
    );
    if let Some(r2) = &s.predicted_force_r2_fit {
        out += &format!(
            "              ({}) F_g {:+.4e} N + F_k {:+.4e} N = {:+.4e} ± {:.2e} N\n",
            r2.coefficients, r2.gravity, r2.kinematic, r2.value, r2.stderr
        );
    }
    let predicted = p.verdict.map_or("none".to_string(), |v| v.to_string());
    out += &format!(
        "verdict       measured {}, predicted {predicted}; measured - predicted {:+.3e} ± {:.2e} N: {}\n",
        f.verdict, p.difference, p.difference_stderr, p.agreement
    );
    out
}

fn estimate_line(name: &str, e: &MeanEstimate) -> String {
    format!(
        "  {name:<9} {:+.4e} ± {:.2e} N   n_eff {:.1}, tau_int {:.2e} s, blocking ± {:.2e} N, naive ± {:.2e} N\n",
        e.mean, e.stderr, e.effective_samples, e.correlation_time, e.block_stderr, e.naive_stderr
    )
}

pub fn report(s: &Summary, run: &RunDir) -> String {
    let mut out = String::new();
    let w = &s.window;
    out += &format!(
        "window        {:.4} to {:.4} s: {} profile snapshots, {} intruder samples\n",
        w.start, w.end, w.snapshots, w.intruder_samples
    );
    out += &format!(
        "profiles      bins {:.3e} m (raw {:.3e} m), {}\n",
        s.averaging.bin_width, s.averaging.raw_bin_width, s.averaging.smoothing
    );
    for i in &s.intruders {
        if s.intruders.len() > 1 {
            out += &format!(
                "intruder {}     tether height z0/h = {}\n",
                i.intruder, i.tether_height
            );
        }
        out += &intruder_report(i);
    }
    for p in &s.pooled {
        let f = &p.segregation_force;
        out += &format!(
            "pooled        z0/h = {}, intruders {:?}: F_seg {:+.4e} ± {:.2e} N (n_eff {:.1}), z_eq {:.5} m, measured {}\n",
            p.tether_height, p.intruders, f.value, f.stderr, f.effective_samples, p.z_eq, f.verdict
        );
    }
    for warning in &s.warnings {
        out += &format!("warning: {warning}\n");
    }
    out += &format!(
        "wrote {}, {}, {}\n",
        run.csv_path("profiles").display(),
        run.root().join("profiles.parquet").display(),
        run.summary_path().display()
    );
    out
}
