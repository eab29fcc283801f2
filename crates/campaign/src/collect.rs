//! One table of a campaign's finished cases: a row per intruder of each.

use crate::plan::{read_cases, CampaignError, Case, CaseState};
use segforce_analysis::table::{Column, Table};
use segforce_analysis::RunDir;
use segforce_analysis::{IntruderSummary, Local, PredictionSummary};
use segforce_run::SCENARIO_FILE;
use std::path::Path;

/// The table `collect` writes in the campaign directory, as CSV and Parquet.
pub const COLLECTED: &str = "results";

/// What a row takes from an intruder's entry of `summary.json`: its column, unit and value.
/// A quantity's column is its key in the entry, and `<key>_stderr` its `stderr`.
type Field = (&'static str, &'static str, fn(&IntruderSummary) -> f64);

/// The R = 2 fits' prediction, written for R = 2 intruders only: NaN for the others.
fn r2_fit(i: &IntruderSummary) -> Option<&PredictionSummary> {
    i.predicted_force_r2_fit.as_ref()
}

const FIELDS: [Field; 16] = [
    ("tether_height", "1", |i| i.tether_height),
    ("z_eq", "m", |i| i.z_eq),
    ("segregation_force", "N", |i| i.segregation_force.value),
    ("segregation_force_stderr", "N", |i| {
        i.segregation_force.stderr
    }),
    ("weight", "N", |i| i.segregation_force.weight),
    ("effective_samples", "1", |i| {
        i.segregation_force.effective_samples
    }),
    ("gravity_force_scale", "N", |i| i.gravity_force_scale.value),
    ("kinematic_force_scale", "N", |i| {
        i.kinematic_force_scale.value
    }),
    ("gravity_force_scale_stderr", "N", |i| {
        i.gravity_force_scale.stderr
    }),
    ("kinematic_force_scale_stderr", "N", |i| {
        i.kinematic_force_scale.stderr
    }),
    ("f_g", "1", |i| i.predicted_force.f_g),
    ("f_k", "1", |i| i.predicted_force.f_k),
    ("predicted_force", "N", |i| i.predicted_force.value),
    ("predicted_force_stderr", "N", |i| i.predicted_force.stderr),
    ("predicted_force_r2_fit", "N", |i| {
        r2_fit(i).map_or(f64::NAN, |p| p.value)
    }),
    ("predicted_force_r2_fit_stderr", "N", |i| {
        r2_fit(i).map_or(f64::NAN, |p| p.stderr)
    }),
];

/// The value case `case` gives `key`, if it sets it.
fn value<'a>(case: &'a Case, key: &str) -> Option<&'a str> {
    case.parameters
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
}

/// What a row takes from the run's own record (`run_info.json`): the intruder's size and
/// density ratios, gravity along −z, the bed's diameter, the intruder's volume
/// `V_i = π d_i³/6` and its mass as simulated.
const RUN: [(&str, &str); 6] = [
    ("size_ratio", "1"),
    ("density_ratio", "1"),
    ("gravity_z", "m/s^2"),
    ("bed_diameter", "m"),
    ("intruder_volume", "m^3"),
    ("intruder_mass", "kg"),
];

/// A local value at `z_eq` of an intruder's entry.
type LocalValue = fn(&Local) -> f64;

/// The local values at `z_eq` a row takes, each with its error: name, unit and value.
const LOCAL: [(&str, &str, LocalValue); 7] = [
    ("pressure", "Pa", |l| l.pressure),
    ("pressure_gradient", "Pa/m", |l| l.pressure_gradient),
    ("shear_rate", "1/s", |l| l.shear_rate),
    ("shear_rate_gradient", "1/(m s)", |l| l.shear_rate_gradient),
    ("packing_fraction", "1", |l| l.packing_fraction),
    ("inertial_number", "1", |l| l.inertial_number),
    ("friction", "1", |l| l.friction),
];

/// Where a column's value comes from in an intruder's entry.
#[derive(Clone, Copy)]
enum Source {
    Field(fn(&IntruderSummary) -> f64),
    /// A local value, or (`true`) its error.
    Local(LocalValue, bool),
}

impl Source {
    fn of(self, intruder: &IntruderSummary) -> f64 {
        match self {
            Source::Field(get) => get(intruder),
            Source::Local(get, false) => get(&intruder.local),
            Source::Local(get, true) => get(&intruder.local_stderr),
        }
    }
}

/// Every column a row takes from an intruder's entry: [`FIELDS`], then each of [`LOCAL`]
/// and its error.
fn fields() -> Vec<(String, &'static str, Source)> {
    let mut all: Vec<(String, &str, Source)> = FIELDS
        .iter()
        .map(|&(name, unit, get)| (name.to_string(), unit, Source::Field(get)))
        .collect();
    for (name, unit, get) in LOCAL {
        all.push((name.to_string(), unit, Source::Local(get, false)));
        all.push((format!("{name}_stderr"), unit, Source::Local(get, true)));
    }
    all
}

/// Gathers every finished case of the campaign in `dir` into `results.{csv,parquet}` there:
/// the case's name and its number in `cases.json`, its numeric parameters (by key, with the
/// key's unit; a text parameter
/// such as `flow.type` is in `cases.json` only), the intruder, its `[[part]]` where the
/// campaign names them, and [`fields`]. Returns the
/// rows and the cases left out (not finished).
pub fn collect(dir: &Path) -> Result<(usize, Vec<String>), CampaignError> {
    let cases = read_cases(dir)?;
    // Every key some case sets (the parts of a campaign set different ones), in the order
    // first met; a case without one has NaN there.
    let mut keys: Vec<String> = Vec::new();
    for case in &cases {
        for (key, _) in &case.parameters {
            if !keys.contains(key) {
                keys.push(key.clone());
            }
        }
    }
    let numeric: Vec<usize> = (0..keys.len())
        .filter(|&i| {
            cases
                .iter()
                .filter_map(|c| value(c, &keys[i]))
                .all(|v| v.parse::<f64>().is_ok())
        })
        .collect();
    let (mut case_column, mut intruder_column) = (Vec::new(), Vec::new());
    let (mut part, mut flow) = (Vec::new(), Vec::new());
    let mut run_columns = vec![Vec::new(); RUN.len()];
    let mut parameters = vec![Vec::new(); numeric.len()];
    let wanted = fields();
    let mut fields = vec![Vec::new(); wanted.len()];
    let mut left_out = Vec::new();
    for (number, case) in cases.iter().enumerate() {
        if case.state(dir) != CaseState::Done {
            left_out.push(case.name.clone());
            continue;
        }
        let run = RunDir::new(case.dir(dir));
        let intruders = segforce_analysis::read_summary(&run)?.summary.intruders;
        let info = run.read_run_info()?;
        let scenario_path = run.root().join(SCENARIO_FILE);
        let flow_type = std::fs::read_to_string(&scenario_path)
            .map_err(|source| CampaignError::Io {
                path: scenario_path.clone(),
                source,
            })
            .and_then(|text| {
                segforce_scenario::parse(&text).map_err(|e| CampaignError::File {
                    path: scenario_path.clone(),
                    reason: e.to_string(),
                })
            })?
            .flow
            .name();
        for (k, intruder) in intruders.iter().enumerate() {
            case_column.push(number as i64);
            intruder_column.push(k as i64);
            part.push(case.part.clone().unwrap_or_default());
            flow.push(flow_type.to_string());
            let mass = info.intruders.get(k).map_or(f64::NAN, |i| i.mass);
            let diameter = info.size_ratio * info.bed_diameter;
            for (column, value) in run_columns.iter_mut().zip([
                info.size_ratio,
                info.density_ratio,
                info.gravity_z,
                info.bed_diameter,
                std::f64::consts::PI / 6.0 * diameter.powi(3),
                mass,
            ]) {
                column.push(value);
            }
            for (column, &i) in parameters.iter_mut().zip(&numeric) {
                column.push(
                    value(case, &keys[i]).map_or(f64::NAN, |v| v.parse().expect("checked numeric")),
                );
            }
            for (column, (_, _, source)) in fields.iter_mut().zip(&wanted) {
                column.push(source.of(intruder));
            }
        }
    }
    let rows = case_column.len();
    let names = case_column
        .iter()
        .map(|&k| cases[k as usize].name.clone())
        .collect();
    let mut columns = vec![
        Column::text("case", names),
        Column::integer("case_number", case_column),
        Column::integer("intruder", intruder_column),
    ];
    for (column, &i) in parameters.into_iter().zip(&numeric) {
        columns.push(Column::float(
            keys[i].clone(),
            segforce_scenario::unit_of(&keys[i]),
            column,
        ));
    }
    if cases.iter().any(|c| c.part.is_some()) {
        columns.push(Column::text("part", part));
    }
    columns.push(Column::text("flow", flow));
    for (column, (name, unit)) in run_columns.into_iter().zip(RUN) {
        columns.push(Column::float(name, unit, column));
    }
    for (column, (name, unit, _)) in fields.into_iter().zip(wanted) {
        columns.push(Column::float(name, unit, column));
    }
    Table { columns }.write_both(dir, COLLECTED)?;
    Ok((rows, left_out))
}
