//! `segforce predict`: the scaling law's segregation force on one intruder in given local
//! conditions, and whether it rises or sinks; or the same over a sweep of size ratios.
//!
//! The inputs come in layers, each overriding the one before: the defaults, then `--example`
//! or `--input FILE.toml`, then the flags. A required quantity missing from every layer is an
//! error naming it.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context, Result};
use clap::{Args, ValueEnum};
use segforce_model::report::{self, Sci};
use segforce_model::{
    built_in_set_text, parse_toml, predict, rise_sink_transitions, Bed, Coefficients, Intruder,
    LocalConditions, LocalFlow, LocalFlowErrors, PaperFlow, Prediction, BUILT_IN_SETS, JING2021,
};
use serde::Deserialize;
use serde_json::json;

use segforce_study::plot;

/// `g_z` when neither a file, an example nor a flag gives one: upright gravity, θ = 0.
const DEFAULT_GRAVITY_Z: f64 = 9.81;
/// `R_ρ` when none is given: the paper's intruders are of the bed's material.
const DEFAULT_DENSITY_RATIO: f64 = 1.0;

/// Predict the segregation force on an intruder from the local flow, and whether it rises or
/// sinks (F_seg against the intruder's weight m_i g_z).
#[derive(Args)]
pub struct PredictArgs {
    #[command(flatten)]
    fields: FlowFields,

    /// TOML file holding the same quantities as the flags above, keys in snake_case
    /// (`pressure = 1300.0`); unknown keys are errors. Flags given as well override it.
    #[arg(long, value_name = "FILE.toml", conflicts_with = "example")]
    input: Option<PathBuf>,

    /// Start from a flow of the paper's fig. 10, with its local values at the intruder
    /// (bed d = 5 mm, rho = 2500 kg/m^3). Flags given as well override them.
    #[arg(long, value_enum)]
    example: Option<Example>,

    /// The f_g/f_k coefficients: a built-in set's name (jing2021, the paper's) or a TOML file
    /// of your own in the format `--print-coefficients` shows [default: jing2021]
    #[arg(long, value_name = "NAME|FILE.toml")]
    coefficients: Option<PathBuf>,

    /// Print the built-in coefficient set (`--coefficients NAME`, default jing2021) as TOML,
    /// to copy into a set of your own, and stop.
    #[arg(long)]
    print_coefficients: bool,

    /// Print JSON (SI units) instead of a table.
    #[arg(long)]
    json: bool,

    /// Sweep the size ratio R from MIN to MAX in steps of STEP instead of a single
    /// --size-ratio; prints one row per R and the R where F_seg/(m_i g_z) crosses 1.
    #[arg(long, value_name = "MIN:MAX:STEP", value_parser = parse_sweep, conflicts_with = "size_ratio")]
    sweep_r: Option<Sweep>,

    /// With --sweep-r: draw F_seg/(m_i g_z) against R, with the rise/sink line at 1, to FILE
    /// (.png or .svg).
    #[arg(long, value_name = "FILE", requires = "sweep_r")]
    plot: Option<PathBuf>,
}

/// The local quantities, each optional so that the layers can be merged and a missing one
/// named. The same struct reads the `--input` file, so its keys are the flags' names.
#[derive(Args, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FlowFields {
    /// Intruder size ratio R = d_i/d.
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    size_ratio: Option<f64>,
    /// Intruder density ratio R_rho = rho_i/rho [default: 1].
    #[arg(long, value_name = "R_RHO", allow_negative_numbers = true)]
    density_ratio: Option<f64>,
    /// Local pressure p [Pa].
    #[arg(long, value_name = "PA", allow_negative_numbers = true)]
    pressure: Option<f64>,
    /// Local pressure gradient dp/dz [Pa/m], z up (negative in a bed under gravity).
    #[arg(long, value_name = "PA_PER_M", allow_negative_numbers = true)]
    pressure_gradient: Option<f64>,
    /// Local shear rate du/dz [1/s].
    #[arg(long, value_name = "PER_S", allow_negative_numbers = true)]
    shear_rate: Option<f64>,
    /// Local shear-rate gradient d(shear rate)/dz [1/(m s)].
    #[arg(long, value_name = "PER_M_S", allow_negative_numbers = true)]
    shear_rate_gradient: Option<f64>,
    /// Gravity along -z, g_z = g cos(theta) [m/s^2]; 0 for a vertical silo [default: 9.81].
    #[arg(long, value_name = "M_PER_S2", allow_negative_numbers = true)]
    gravity_z: Option<f64>,
    /// Bed particle diameter d [m] [default: 0.005].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    bed_diameter: Option<f64>,
    /// Bed particle density rho [kg/m^3] [default: 2500].
    #[arg(long, value_name = "KG_PER_M3", allow_negative_numbers = true)]
    bed_density: Option<f64>,
    /// Standard error of p [Pa]: with the other errors, propagated to F_seg, whose verdict
    /// is then undecided within 2 of its standard errors of the weight [default: 0].
    #[arg(long, value_name = "PA", allow_negative_numbers = true)]
    pressure_stderr: Option<f64>,
    /// Standard error of dp/dz [Pa/m] [default: 0].
    #[arg(long, value_name = "PA_PER_M", allow_negative_numbers = true)]
    pressure_gradient_stderr: Option<f64>,
    /// Standard error of the shear rate [1/s] [default: 0].
    #[arg(long, value_name = "PER_S", allow_negative_numbers = true)]
    shear_rate_stderr: Option<f64>,
    /// Standard error of d(shear rate)/dz [1/(m s)] [default: 0].
    #[arg(long, value_name = "PER_M_S", allow_negative_numbers = true)]
    shear_rate_gradient_stderr: Option<f64>,
}

impl FlowFields {
    /// `self`'s values where given, `base`'s elsewhere.
    fn or(self, base: FlowFields) -> FlowFields {
        FlowFields {
            size_ratio: self.size_ratio.or(base.size_ratio),
            density_ratio: self.density_ratio.or(base.density_ratio),
            pressure: self.pressure.or(base.pressure),
            pressure_gradient: self.pressure_gradient.or(base.pressure_gradient),
            shear_rate: self.shear_rate.or(base.shear_rate),
            shear_rate_gradient: self.shear_rate_gradient.or(base.shear_rate_gradient),
            gravity_z: self.gravity_z.or(base.gravity_z),
            bed_diameter: self.bed_diameter.or(base.bed_diameter),
            bed_density: self.bed_density.or(base.bed_density),
            pressure_stderr: self.pressure_stderr.or(base.pressure_stderr),
            pressure_gradient_stderr: self
                .pressure_gradient_stderr
                .or(base.pressure_gradient_stderr),
            shear_rate_stderr: self.shear_rate_stderr.or(base.shear_rate_stderr),
            shear_rate_gradient_stderr: self
                .shear_rate_gradient_stderr
                .or(base.shear_rate_gradient_stderr),
        }
    }

    /// The local flow's standard errors, zero where not given.
    fn errors(&self) -> Result<LocalFlowErrors> {
        Ok(LocalFlowErrors {
            pressure: self.pressure_stderr.unwrap_or(0.0),
            pressure_gradient: self.pressure_gradient_stderr.unwrap_or(0.0),
            shear_rate: self.shear_rate_stderr.unwrap_or(0.0),
            shear_rate_gradient: self.shear_rate_gradient_stderr.unwrap_or(0.0),
        }
        .checked()?)
    }

    /// The local conditions, from the merged fields and the defaults.
    fn conditions(&self) -> Result<LocalConditions> {
        let flow = LocalFlow::new(
            required(self.pressure, "pressure")?,
            required(self.pressure_gradient, "pressure_gradient")?,
            required(self.shear_rate, "shear_rate")?,
            required(self.shear_rate_gradient, "shear_rate_gradient")?,
        )?;
        let bed = Bed::new(
            self.bed_diameter.unwrap_or(Bed::STUDY.diameter()),
            self.bed_density.unwrap_or(Bed::STUDY.density()),
        )?;
        Ok(LocalConditions::new(
            flow,
            bed,
            self.gravity_z.unwrap_or(DEFAULT_GRAVITY_Z),
        )?)
    }

    fn density_ratio(&self) -> f64 {
        self.density_ratio.unwrap_or(DEFAULT_DENSITY_RATIO)
    }
}

fn required(value: Option<f64>, key: &str) -> Result<f64> {
    value.with_context(|| {
        format!(
            "missing {key}: give --{} or `{key} = ...` in the --input file",
            key.replace('_', "-")
        )
    })
}

#[derive(Clone, Copy, ValueEnum)]
enum Example {
    /// Inclined chute, theta = 24 deg, g = 9.81 m/s^2: -dp/dz = 1.3e4 Pa/m,
    /// (p/shear rate) d(shear rate)/dz = -0.6e4 Pa/m.
    #[value(name = "chute-24deg")]
    Chute24Deg,
    /// Wall-driven, P0 = 1500 Pa, shear rate 20 1/s, g = 3 m/s^2: -dp/dz = 0.4e4 Pa/m,
    /// (p/shear rate) d(shear rate)/dz = 3.3e4 Pa/m.
    #[value(name = "wall-driven")]
    WallDriven,
}

impl Example {
    fn paper_flow(self) -> PaperFlow {
        match self {
            Example::Chute24Deg => PaperFlow::InclinedChute24Deg,
            Example::WallDriven => PaperFlow::WallDriven,
        }
    }

    /// The example's local conditions as a layer of fields (no intruder).
    fn fields(self) -> FlowFields {
        let conditions = self.paper_flow().conditions();
        FlowFields {
            pressure: Some(conditions.flow.pressure()),
            pressure_gradient: Some(conditions.flow.pressure_gradient()),
            shear_rate: Some(conditions.flow.shear_rate()),
            shear_rate_gradient: Some(conditions.flow.shear_rate_gradient()),
            gravity_z: Some(conditions.gravity_z()),
            bed_diameter: Some(conditions.bed.diameter()),
            bed_density: Some(conditions.bed.density()),
            ..FlowFields::default()
        }
    }
}

/// `--sweep-r MIN:MAX:STEP`, as written; checked in [`Sweep::size_ratios`].
#[derive(Clone, Copy)]
struct Sweep {
    min: f64,
    max: f64,
    step: f64,
}

fn parse_sweep(text: &str) -> Result<Sweep, String> {
    let parts: Vec<&str> = text.split(':').collect();
    let [min, max, step] = parts[..] else {
        return Err("expected MIN:MAX:STEP, e.g. 0.2:8:0.1".into());
    };
    let number = |part: &str| {
        part.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{part}` is not a number"))
    };
    Ok(Sweep {
        min: number(min)?,
        max: number(max)?,
        step: number(step)?,
    })
}

impl Sweep {
    /// The most rows a sweep prints, so that a typo in STEP cannot flood the terminal.
    const MAX_POINTS: f64 = 1e6;

    fn size_ratios(&self) -> Result<Vec<f64>> {
        ensure!(
            self.step.is_finite() && self.step > 0.0,
            "--sweep-r: STEP must be positive, got {}",
            self.step
        );
        ensure!(
            self.max.is_finite() && self.max >= self.min,
            "--sweep-r: MAX ({}) must not be below MIN ({})",
            self.max,
            self.min
        );
        // A little slack so that 0.2:8:0.1 ends at 8 despite rounding.
        let intervals = ((self.max - self.min) / self.step + 1e-9).floor();
        ensure!(
            intervals < Self::MAX_POINTS,
            "--sweep-r: {intervals} steps, at most {} allowed",
            Self::MAX_POINTS
        );
        Ok((0..=intervals as usize)
            .map(|i| self.min + i as f64 * self.step)
            .collect())
    }
}

pub fn run(args: PredictArgs) -> Result<()> {
    // clap's `requires` does not hold once --size-ratio, which conflicts with --sweep-r,
    // is given.
    if args.plot.is_some() && args.sweep_r.is_none() {
        bail!("--plot draws a sweep: give --sweep-r MIN:MAX:STEP instead of --size-ratio");
    }
    if args.print_coefficients {
        let name = args
            .coefficients
            .as_deref()
            .map_or(JING2021.into(), Path::to_string_lossy);
        Coefficients::built_in(&name)?;
        print!("{}", built_in_set_text(&name).unwrap_or_default());
        return Ok(());
    }
    let (coefficients, coefficients_name) = match &args.coefficients {
        Some(path) => match path.to_str().and_then(built_in_set_text) {
            Some(_) => {
                let name = path.display().to_string();
                (Coefficients::built_in(&name)?, name)
            }
            None if !path.exists() => bail!(
                "--coefficients {}: neither a built-in set ({}) nor a file",
                path.display(),
                BUILT_IN_SETS.map(|(name, _)| name).join(", ")
            ),
            None => (read_coefficients(path)?, path.display().to_string()),
        },
        None => (Coefficients::jing2021(), JING2021.to_owned()),
    };
    let base = match (&args.input, args.example) {
        (Some(path), _) => read_input(path)?,
        (None, Some(example)) => example.fields(),
        (None, None) => FlowFields::default(),
    };
    let fields = args.fields.or(base);
    let conditions = fields.conditions()?;
    let errors = fields.errors()?;
    let density_ratio = fields.density_ratio();
    let mut out = io::stdout().lock();
    match args.sweep_r {
        Some(sweep) => {
            let size_ratios = sweep.size_ratios()?;
            let predictions = size_ratios
                .iter()
                .map(|&size_ratio| {
                    let intruder = Intruder::new(size_ratio, density_ratio)?;
                    finite(predict(&coefficients, &conditions, &intruder).with_errors(
                        &conditions,
                        &intruder,
                        &errors,
                    ))
                })
                .collect::<Result<Vec<_>>>()?;
            let transitions =
                rise_sink_transitions(&coefficients, &conditions, density_ratio, &size_ratios)?;
            // Said once the answer stands: a refused input needs no warning beside its error.
            if let Some(warning) =
                coefficients.extrapolation_warning(&coefficients_name, &size_ratios)
            {
                eprintln!("warning: {warning}");
            }
            if let Some(path) = &args.plot {
                let title = args.example.map_or_else(
                    || format!("Jing et al. (2021) scaling law, coefficients {coefficients_name}"),
                    |example| example.paper_flow().description().to_owned(),
                );
                plot::ratio_against_size_ratio(path, &predictions, &transitions, &title)?;
            }
            if args.json {
                writeln!(out, "{}", serde_json::to_string_pretty(&predictions)?)?;
            } else {
                report::write_sweep_table(
                    &mut out,
                    &coefficients_name,
                    &conditions,
                    &predictions,
                    &transitions,
                )?;
            }
        }
        None => {
            let size_ratio = required(fields.size_ratio, "size_ratio")?;
            let intruder = Intruder::new(size_ratio, density_ratio)?;
            let prediction = finite(predict(&coefficients, &conditions, &intruder).with_errors(
                &conditions,
                &intruder,
                &errors,
            ))?;
            let warning = coefficients.extrapolation_warning(&coefficients_name, &[size_ratio]);
            if let Some(warning) = &warning {
                eprintln!("warning: {warning}");
            }
            if args.json {
                let mut inputs = serde_json::to_value(conditions)?;
                inputs["intruder"] = serde_json::to_value(intruder)?;
                inputs["errors"] = serde_json::to_value(errors)?;
                let mut report = serde_json::to_value(prediction)?;
                report["inputs"] = inputs;
                report["coefficients"] = json!(coefficients_name);
                report["warnings"] = json!(warning.as_slice());
                report["units"] = units();
                writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
            } else {
                report::write_prediction_table(
                    &mut out,
                    &coefficients_name,
                    &conditions,
                    &intruder,
                    &errors,
                    &prediction,
                )?;
            }
        }
    }
    Ok(())
}

fn read_coefficients(path: &Path) -> Result<Coefficients> {
    let text = read(path)?;
    Coefficients::from_toml_str(&text).with_context(|| path.display().to_string())
}

fn read_input(path: &Path) -> Result<FlowFields> {
    let text = read(path)?;
    parse_toml(&text).with_context(|| path.display().to_string())
}

fn read(path: &Path) -> Result<String> {
    segforce_scenario::read_input(path).with_context(|| format!("cannot read {}", path.display()))
}

/// The SI unit of each JSON key (dimensionless ones are marked so).
fn units() -> serde_json::Value {
    json!({
        "pressure": "Pa", "pressure_gradient": "Pa/m", "shear_rate": "1/s",
        "shear_rate_gradient": "1/(m s)", "gravity_z": "m/s^2", "diameter": "m",
        "density": "kg/m^3", "size_ratio": "1", "density_ratio": "1", "f_g": "1", "f_k": "1",
        "gravity_scale": "N", "kinematic_scale": "N", "gravity": "N", "kinematic": "N",
        "total": "N", "stderr": "N", "coefficient_stderr": "N", "weight": "N", "ratio": "1",
    })
}

/// The prediction, or an error where inputs too large for floating point made a force
/// infinite or undefined.
fn finite(prediction: Prediction) -> Result<Prediction> {
    let p = &prediction;
    for (name, value) in [
        ("the gravity force scale", p.gravity_scale),
        ("the kinematic force scale", p.kinematic_scale),
        ("F_seg", p.total),
        ("the intruder's weight", p.weight),
    ] {
        if !value.is_finite() {
            bail!(
                "{name} comes out as {value} N at R = {}: the inputs are beyond the range of \
                 floating point (check their units)",
                Sci(p.size_ratio)
            );
        }
    }
    Ok(prediction)
}
