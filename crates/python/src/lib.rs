//! `segforce._native`, the compiled half of the Python package `segforce`
//! (`python/segforce/`): the scaling law on NumPy arrays and a scenario's run with progress.
//!
//! The functions take one-dimensional contiguous `float64` arrays of one length; the Python
//! side broadcasts the user's arrays and scalars to that and reshapes the results, so that
//! NumPy's broadcasting rules apply unchanged. SI units throughout, as in `segforce_model`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Duration;

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use segforce_model::rheology::MuIRheology;
use segforce_model::{
    Bed, Coefficients, Intruder, LocalConditions, LocalFlow, LocalFlowErrors, SizeRatioFactor,
};
use segforce_run::{Limits, Outcome, Progress, RunControl, RunError};

/// The least wall-clock time between two calls of a run's progress callback: each takes
/// the GIL from Python's threads.
const PROGRESS_EVERY: Duration = Duration::from_millis(200);

type Array<'py> = Bound<'py, PyArray1<f64>>;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The paper's coefficient set, or a user's from TOML text (the format of
/// [`coefficient_sets`]'s).
fn coefficients(toml_text: Option<&str>) -> PyResult<Coefficients> {
    toml_text.map_or(Ok(Coefficients::jing2021()), |text| {
        Coefficients::from_toml_str(text).map_err(value_error)
    })
}

/// The built-in coefficient sets as `{name: TOML text}`.
#[pyfunction]
fn coefficient_sets(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let sets = PyDict::new(py);
    for (name, text) in segforce_model::BUILT_IN_SETS {
        sets.set_item(name, text)?;
    }
    Ok(sets)
}

/// The size ratios `(min, max)` the set was fitted over, or None where it states none.
#[pyfunction]
#[pyo3(signature = (coefficients_toml=None))]
fn measured_size_ratios(coefficients_toml: Option<&str>) -> PyResult<Option<(f64, f64)>> {
    Ok(coefficients(coefficients_toml)?
        .measured_size_ratios
        .map(|[lo, hi]| (lo, hi)))
}

/// `(f_g(R), f_k(R))` for each size ratio `R = d_i/d` (paper eqs. 3.4–3.5).
#[pyfunction]
#[pyo3(signature = (size_ratio, coefficients_toml=None))]
fn factors<'py>(
    py: Python<'py>,
    size_ratio: PyReadonlyArray1<'py, f64>,
    coefficients_toml: Option<&str>,
) -> PyResult<(Array<'py>, Array<'py>)> {
    let set = coefficients(coefficients_toml)?;
    let r = size_ratio.as_slice()?;
    Ok((
        PyArray1::from_iter(py, r.iter().map(|&r| set.f_g.value(r))),
        PyArray1::from_iter(py, r.iter().map(|&r| set.f_k.value(r))),
    ))
}

/// `μ(I) = μ_s + (μ_2 − μ_s)/(I_0/I + 1)`: by default the paper's reference curve.
#[pyfunction]
#[pyo3(signature = (inertial_number, mu_s, mu_2, i_0))]
fn friction<'py>(
    py: Python<'py>,
    inertial_number: PyReadonlyArray1<'py, f64>,
    mu_s: f64,
    mu_2: f64,
    i_0: f64,
) -> PyResult<Array<'py>> {
    let law = MuIRheology::new(mu_s, mu_2, i_0).map_err(value_error)?;
    let i = inertial_number.as_slice()?;
    Ok(PyArray1::from_iter(py, i.iter().map(|&i| law.friction(i))))
}

/// The names of [`predict`]'s inputs, in its order: the Python side passes them so.
const PREDICT_INPUTS: [&str; 13] = [
    "size_ratio",
    "density_ratio",
    "pressure",
    "pressure_gradient",
    "shear_rate",
    "shear_rate_gradient",
    "gravity_z",
    "bed_diameter",
    "bed_density",
    "pressure_stderr",
    "pressure_gradient_stderr",
    "shear_rate_stderr",
    "shear_rate_gradient_stderr",
];

/// The names of [`predict`]'s outputs.
const PREDICT_OUTPUTS: [&str; 10] = [
    "f_g",
    "f_k",
    "gravity_scale",
    "kinematic_scale",
    "gravity",
    "kinematic",
    "segregation_force",
    "segregation_force_stderr",
    "weight",
    "ratio",
];

/// The scaling law's `F_seg` and its parts for each element of the inputs
/// ([`PREDICT_INPUTS`], equal lengths), as a dict of arrays ([`PREDICT_OUTPUTS`]); `ratio`
/// is `F_seg/(m_i g_z)`, NaN where `g_z = 0`. An invalid element is a `ValueError` naming
/// the quantity and the element's index.
#[pyfunction]
#[pyo3(signature = (inputs, coefficients_toml=None))]
fn predict<'py>(
    py: Python<'py>,
    inputs: Vec<PyReadonlyArray1<'py, f64>>,
    coefficients_toml: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let set = coefficients(coefficients_toml)?;
    if inputs.len() != PREDICT_INPUTS.len() {
        return Err(value_error(format!(
            "predict takes {} arrays ({}), not {}",
            PREDICT_INPUTS.len(),
            PREDICT_INPUTS.join(", "),
            inputs.len()
        )));
    }
    let columns = inputs
        .iter()
        .map(|a| a.as_slice())
        .collect::<Result<Vec<_>, _>>()?;
    let n = columns[0].len();
    if let Some(k) = columns.iter().position(|c| c.len() != n) {
        return Err(value_error(format!(
            "{} has {} elements, size_ratio {n}",
            PREDICT_INPUTS[k],
            columns[k].len()
        )));
    }
    let mut out: Vec<Vec<f64>> = vec![Vec::with_capacity(n); PREDICT_OUTPUTS.len()];
    let element_values =
        |i: usize| -> [f64; PREDICT_INPUTS.len()] { std::array::from_fn(|k| columns[k][i]) };
    for i in 0..n {
        let [r, r_rho, p, dp, rate, drate, g_z, d, rho, e_p, e_dp, e_rate, e_drate] =
            element_values(i);
        let element = |e: segforce_model::ModelError| value_error(format!("element {i}: {e}"));
        let conditions = LocalConditions::new(
            LocalFlow::new(p, dp, rate, drate).map_err(element)?,
            Bed::new(d, rho).map_err(element)?,
            g_z,
        )
        .map_err(element)?;
        let intruder = Intruder::new(r, r_rho).map_err(element)?;
        let errors = LocalFlowErrors {
            pressure: e_p,
            pressure_gradient: e_dp,
            shear_rate: e_rate,
            shear_rate_gradient: e_drate,
        }
        .checked()
        .map_err(element)?;
        let f = segforce_model::predict(&set, &conditions, &intruder).with_errors(
            &conditions,
            &intruder,
            &errors,
        );
        let values = [
            f.f_g,
            f.f_k,
            f.gravity_scale,
            f.kinematic_scale,
            f.gravity,
            f.kinematic,
            f.total,
            f.stderr,
            f.weight,
            f.ratio.unwrap_or(f64::NAN),
        ];
        for (column, value) in out.iter_mut().zip(values) {
            column.push(value);
        }
    }
    let dict = PyDict::new(py);
    for (name, column) in PREDICT_OUTPUTS.iter().zip(out) {
        dict.set_item(name, PyArray1::from_vec(py, column))?;
    }
    Ok(dict)
}

/// A scenario from TOML text, or from JSON text (a Python dict, `json.dumps`ed) turned into
/// the same TOML, so that both are read and checked by the same parser.
fn scenario_text(text: &str, json: bool) -> PyResult<String> {
    if !json {
        return Ok(text.to_string());
    }
    let value: serde_json::Value = serde_json::from_str(text).map_err(value_error)?;
    toml::to_string(&value).map_err(|e| value_error(format!("the scenario dict: {e}")))
}

/// Runs a scenario into `output` (a fresh directory), or continues the run in `resume`;
/// returns the run directory and whether the run finished (else it stopped, resumable,
/// with a checkpoint). `progress(step, end_step, time, phase)` is called about five times a
/// second. Ctrl-C checkpoints and stops the run within a fraction of a second, then
/// raises `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (scenario=None, json=false, output=None, resume=None, quick=false, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    scenario: Option<&str>,
    json: bool,
    output: Option<PathBuf>,
    resume: Option<PathBuf>,
    quick: bool,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(PathBuf, bool)> {
    let limits = Limits::for_this_machine();
    let failed = |e: &dyn std::fmt::Display, dir: &Path| {
        PyRuntimeError::new_err(format!("{}: {e}", dir.display()))
    };
    let (scenario, run_dir, mut system, mut state, _lock) = match (resume, output) {
        (Some(dir), None) => segforce_run::resume(&dir, &limits).map_err(|e| failed(&e, &dir))?,
        (None, Some(dir)) => {
            let text = scenario_text(
                scenario.ok_or_else(|| value_error("a scenario is needed to start a run"))?,
                json,
            )?;
            let parse = if json {
                segforce_scenario::parse_generated
            } else {
                segforce_scenario::parse
            };
            let mut scenario = parse(&text).map_err(value_error)?;
            if quick {
                scenario = scenario.quick();
            }
            let (run, system, state, lock) =
                segforce_run::start(&scenario, &dir, &limits).map_err(|e| failed(&e, &dir))?;
            (scenario, run, system, state, lock)
        }
        _ => return Err(value_error("give either output (a new run) or resume")),
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.or(scenario.engine.threads).unwrap_or(cores);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.clamp(1, cores))
        .build()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    // The run goes on a thread of its own while this (Python's main) thread waits for it a
    // fraction of a second at a time: only the main thread sees Ctrl-C (`check_signals`),
    // and the progress callback is Python code, called here too.
    let interrupt = AtomicBool::new(false);
    let latest: Mutex<Option<(u64, u64, f64, String)>> = Mutex::new(None);
    let mut python_error: Option<PyErr> = None;
    let outcome = std::thread::scope(|scope| {
        let (done, mut finished) = mpsc::channel();
        let (system, state, interrupt, latest) = (&mut system, &mut state, &interrupt, &latest);
        let (scenario, run_dir) = (&scenario, &run_dir);
        scope.spawn(move || {
            let mut on_progress = |p: Progress| {
                if let Ok(mut latest) = latest.lock() {
                    *latest = Some((p.step, p.end_step, p.time, p.phase.to_string()));
                }
            };
            let outcome = pool.install(|| {
                segforce_run::run(
                    scenario,
                    run_dir,
                    system,
                    state,
                    RunControl {
                        interrupt,
                        stop_at_step: None,
                        deadline: None,
                        progress: &mut on_progress,
                    },
                )
            });
            // The receiver waits until this arrives, so sending cannot fail.
            let _ = done.send(outcome);
        });
        loop {
            // The receiver goes to the detached wait and comes back: it is not `Sync`.
            let (receiver, received) = py.detach(move || {
                let received = finished.recv_timeout(PROGRESS_EVERY);
                (finished, received)
            });
            finished = receiver;
            match received {
                Ok(outcome) => return outcome,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(RunError::Invalid(
                        "the run's thread ended without a result".into(),
                    ))
                }
            }
            if python_error.is_some() {
                continue;
            }
            let shown = latest.lock().ok().and_then(|mut l| l.take());
            let called = py.check_signals().and_then(|()| match (&progress, shown) {
                (Some(f), Some((step, end_step, time, phase))) => {
                    f.call1(py, (step, end_step, time, phase)).map(drop)
                }
                _ => Ok(()),
            });
            if let Err(e) = called {
                python_error = Some(e);
                interrupt.store(true, Ordering::Relaxed);
            }
        }
    });
    let root = run_dir.root().to_path_buf();
    let outcome = outcome.map_err(|e| failed(&e, &root))?;
    if let Some(e) = python_error {
        if e.is_instance_of::<PyKeyboardInterrupt>(py) {
            return Err(PyKeyboardInterrupt::new_err(match outcome {
                Outcome::Finished(_) => format!(
                    "the run had finished in {}; segforce.read_run reads it",
                    root.display()
                ),
                Outcome::Stopped { .. } => format!(
                    "stopped with a checkpoint in {}; segforce.run(resume=...) continues it",
                    root.display()
                ),
            }));
        }
        return Err(e);
    }
    Ok((root, matches!(outcome, Outcome::Finished(_))))
}

/// The paper's fits of a campaign's table (`results.csv` of `segforce campaign collect`),
/// as `segforce fit` writes them: JSON text.
#[pyfunction]
fn fit(table: PathBuf) -> PyResult<String> {
    let rows = segforce_campaign::fits::read_rows(&table).map_err(value_error)?;
    let fits = segforce_campaign::fits::fit(&table.display().to_string(), &rows);
    serde_json::to_string(&fits).map_err(value_error)
}

/// The `summary.json` of the run directory `run`, read as every segforce reader reads it
/// (refused, naming the file and the field, where it does not match; an older version under
/// this version's names): its JSON text; `None` where the run has not been analyzed (no
/// summary or run information).
#[pyfunction]
fn read_summary(run: PathBuf) -> PyResult<Option<String>> {
    let run = segforce_analysis::RunDir::new(run);
    if !run.is_finished() {
        return Ok(None);
    }
    let record = segforce_analysis::read_summary(&run).map_err(value_error)?;
    record.to_json().map(Some).map_err(value_error)
}

/// The validation report (`segforce validate --report-only`) of the repository at `root`
/// from the cases finished so far, into `output` (default: the repository's `validation/`
/// and `VALIDATION.md`; `quick`: the smoke campaigns, into `target/validation-quick`):
/// `results.json`'s text.
#[pyfunction]
#[pyo3(signature = (root, output=None, quick=false))]
fn validate(root: PathBuf, output: Option<PathBuf>, quick: bool) -> PyResult<String> {
    use segforce_study::validation::{self, Paths};
    let paths = Paths::of_repository(&root, quick, output.as_deref());
    if !paths.campaigns.is_dir() {
        return Err(value_error(format!(
            "{}: no validation campaigns (root must be a segforce repository)",
            paths.campaigns.display()
        )));
    }
    validation::validate(&paths, quick, |_, _, _| Ok(()))
        .map_err(|e| value_error(format!("{e:#}")))?;
    std::fs::read_to_string(paths.out.join("results.json")).map_err(value_error)
}

/// The paper's figures (`segforce plot`) of the run directory `path` (`run`) or of the
/// campaign table `path`, into the folder `output` in each of `formats`: the files written.
#[pyfunction]
fn figures(
    path: PathBuf,
    output: PathBuf,
    formats: Vec<String>,
    run: bool,
) -> PyResult<Vec<String>> {
    let formats: Vec<&str> = formats.iter().map(String::as_str).collect();
    std::fs::create_dir_all(&output).map_err(value_error)?;
    let written = if run {
        segforce_study::paper_figures::run_figures(&path, &output, &formats)
    } else {
        segforce_study::paper_figures::table_figures(&path, &output, &formats)
    }
    .map_err(|e| value_error(format!("{e:#}")))?;
    Ok(written.iter().map(|p| p.display().to_string()).collect())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("PREDICT_INPUTS", PREDICT_INPUTS.to_vec())?;
    m.add_function(wrap_pyfunction!(coefficient_sets, m)?)?;
    m.add_function(wrap_pyfunction!(factors, m)?)?;
    m.add_function(wrap_pyfunction!(measured_size_ratios, m)?)?;
    m.add_function(wrap_pyfunction!(friction, m)?)?;
    m.add_function(wrap_pyfunction!(predict, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(figures, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(read_summary, m)?)?;
    Ok(())
}
