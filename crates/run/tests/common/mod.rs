//! Runs of small scenarios for the flow tests, and the statistics over seeds they judge.
#![allow(dead_code)]

use segforce_analysis::table::Table;
use segforce_analysis::{RunDir, Summary};
use segforce_run::{self as runner, Outcome, RunControl};
use std::sync::atomic::AtomicBool;

pub struct Finished {
    pub scenario: segforce_scenario::Scenario,
    pub summary: Summary,
    pub profiles: Table,
    _dir: tempfile::TempDir,
    pub run: RunDir,
}

/// Runs the scenario `text` to its end on every core.
pub fn run(text: &str) -> Finished {
    run_on(
        text,
        std::thread::available_parallelism().map_or(1, |n| n.get()),
    )
}

/// Runs the scenario `text` to its end on `threads` engine threads of a pool of its own (as
/// the command line runs it, not on rayon's global pool, whose idle workers a run outside
/// a pool wakes for every pass).
fn run_on(text: &str, threads: usize) -> Finished {
    let scenario = segforce_scenario::parse(text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (run, mut system, mut state, _lock) = runner::start(
        &scenario,
        &dir.path().join("run"),
        &runner::Limits::for_this_machine(),
    )
    .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let outcome = pool
        .install(|| {
            runner::run(
                &scenario,
                &run,
                &mut system,
                &mut state,
                RunControl {
                    interrupt: &AtomicBool::new(false),
                    stop_at_step: None,
                    deadline: None,
                    progress: &mut |_| {},
                },
            )
        })
        .unwrap();
    let Outcome::Finished(summary) = outcome else {
        panic!("stopped early")
    };
    let profiles = Table::read_csv(&run.root().join("profiles.csv")).unwrap();
    Finished {
        scenario,
        summary: *summary,
        profiles,
        _dir: dir,
        run,
    }
}

/// Runs every scenario of `texts` at once, each on a thread of its own (small beds: one
/// engine thread a run keeps the cores busier than two), in the order given.
pub fn run_all(texts: &[String]) -> Vec<Finished> {
    std::thread::scope(|scope| {
        let runs: Vec<_> = texts
            .iter()
            .map(|text| scope.spawn(move || run_on(text, 1)))
            .collect();
        runs.into_iter()
            .map(|r| {
                r.join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    })
}

/// u(z) of eq. (2.1) with γ̇₀ = `shear_rate`, C₀h/γ̇₀ = `curvature`, depth `h` [m/s].
pub fn quadratic_profile(shear_rate: f64, curvature: f64, h: f64) -> impl Fn(f64) -> f64 {
    let c0 = curvature * shear_rate / h;
    move |z| (shear_rate - 0.5 * c0 * h) * z + 0.5 * c0 * z * z
}

/// The scenario `text` with `seed` (the text must not set one).
pub fn seeded(text: &str, seed: u64) -> String {
    text.replacen("version = 1\n", &format!("version = 1\nseed = {seed}\n"), 1)
}

/// Height of the highest bin that is still a packing (φ > 0.3) [m].
pub fn top_of_bed(z: &[f64], phi: &[f64]) -> f64 {
    z.iter()
        .zip(phi)
        .filter(|(_, &f)| f > 0.3)
        .map(|(&z, _)| z)
        .fold(f64::MIN, f64::max)
}

pub fn column(t: &Table, name: &str) -> Vec<f64> {
    t.floats(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// A small controlled-velocity bed: 10 d × 8 d × 20 d, short phases (transient and
/// averaging window in seconds).
pub fn controlled(curvature: f64, gravity: f64, transient: f64, averaging: f64) -> String {
    format!(
        "version = 1\n[domain]\nlength = 10\nwidth = 8\ndepth = 20\n\
         [flow]\ntype = \"controlled-velocity\"\nnormalized_curvature = {curvature}\ngravity = {gravity}\n\
         [time]\nsettling = 0.35\nshear_ramp = 0.02\ntransient = {transient}\naveraging = {averaging}\n\
         [sampling]\nsnapshot_interval = 0\n"
    )
}

/// A quantity measured once per seed: its mean and the standard error of that mean from
/// the spread of the seeds.
pub struct OverSeeds {
    pub name: &'static str,
    pub values: Vec<f64>,
}

impl OverSeeds {
    /// No seed measured yet.
    pub fn new(name: &'static str) -> Self {
        OverSeeds {
            name,
            values: Vec::new(),
        }
    }

    pub fn mean(&self) -> f64 {
        self.values.iter().sum::<f64>() / self.values.len() as f64
    }

    pub fn stderr(&self) -> f64 {
        let n = self.values.len() as f64;
        let m = self.mean();
        let variance = self.values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
        (variance / n).sqrt()
    }

    /// The mean lies within `tolerance` of `expected`, and the seeds agree well enough for
    /// that to mean something: three standard errors fit within the tolerance (else the
    /// check could not tell a deviation of that size from noise).
    pub fn assert_within(&self, expected: f64, tolerance: f64) {
        let (mean, stderr) = (self.mean(), self.stderr());
        eprintln!(
            "{}: {mean:.5} ± {stderr:.2e} over {} seeds ({:?}); expected {expected:.5} ± {tolerance:.2e}",
            self.name,
            self.values.len(),
            self.values
        );
        assert!(
            3.0 * stderr <= tolerance,
            "{}: the seeds spread too much (standard error {stderr}) to judge a tolerance of {tolerance}",
            self.name
        );
        assert!(
            (mean - expected).abs() <= tolerance,
            "{}: {mean} over the seeds, expected {expected} within {tolerance}",
            self.name
        );
    }
}
