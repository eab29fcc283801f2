//! One table of a campaign's finished cases: a row per intruder of each.

use crate::plan::{read_cases, CampaignError, Case, CaseState};
use segforce_analysis::table::{Column, Table};
use segforce_analysis::RunDir;
use segforce_run::SCENARIO_FILE;
use serde_json::Value;
use std::path::Path;

/// The table `collect` writes in the campaign directory, as CSV and Parquet.
pub const COLLECTED: &str = "results";

/// What a row takes from an intruder's entry of `summary.json`: its path there, its column
/// and unit.
const FIELDS: [(&str, &str, &str); 16] = [
    ("tether_height", "tether_height", "1"),
    ("z_eq", "z_eq", "m"),
    ("segregation_force.mean", "segregation_force", "N"),
    ("segregation_force.stderr", "segregation_force_stderr", "N"),
    ("segregation_force.weight", "weight", "N"),
    (
        "segregation_force.effective_samples",
        "effective_samples",
        "1",
    ),
    ("force_scales.gravity", "gravity_force_scale", "N"),
    ("force_scales.kinematic", "kinematic_force_scale", "N"),
    (
        "force_scales_stderr.gravity",
        "gravity_force_scale_stderr",
        "N",
    ),
    (
        "force_scales_stderr.kinematic",
        "kinematic_force_scale_stderr",
        "N",
    ),
    ("prediction.f_g", "f_g", "1"),
    ("prediction.f_k", "f_k", "1"),
    ("prediction.total", "predicted_force", "N"),
    ("prediction.stderr", "predicted_force_stderr", "N"),
    ("prediction_r2_fit.total", "predicted_force_r2_fit", "N"),
    (
        "prediction_r2_fit.stderr",
        "predicted_force_r2_fit_stderr",
        "N",
    ),
];

/// The one entry of [`FIELDS`] a summary may lack: the R = 2 fits' prediction, written for
/// R = 2 intruders only.
const OPTIONAL: &str = "prediction_r2_fit.";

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

/// The local values at `z_eq` a row takes, each with its error: name and unit.
const LOCAL: [(&str, &str); 7] = [
    ("pressure", "Pa"),
    ("pressure_gradient", "Pa/m"),
    ("shear_rate", "1/s"),
    ("shear_rate_gradient", "1/(m s)"),
    ("packing_fraction", "1"),
    ("inertial_number", "1"),
    ("friction", "1"),
];

/// Every column a row takes from an intruder's entry: [`FIELDS`], then each of [`LOCAL`]
/// and its error.
fn fields() -> Vec<(String, String, &'static str)> {
    let mut all: Vec<(String, String, &str)> = FIELDS
        .iter()
        .map(|&(at, name, unit)| (at.to_string(), name.to_string(), unit))
        .collect();
    for (name, unit) in LOCAL {
        all.push((format!("local.{name}"), name.to_string(), unit));
        all.push((
            format!("local_stderr.{name}"),
            format!("{name}_stderr"),
            unit,
        ));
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
        let summary_path = case.dir(dir).join("summary.json");
        let summary: Value = std::fs::read_to_string(&summary_path)
            .map_err(|source| CampaignError::Io {
                path: summary_path.clone(),
                source,
            })
            .and_then(|t| {
                serde_json::from_str(&t).map_err(|e| CampaignError::File {
                    path: summary_path.clone(),
                    reason: format!("not a run summary: {e}"),
                })
            })?;
        let intruders = summary["intruders"]
            .as_array()
            .ok_or_else(|| CampaignError::File {
                path: summary_path.clone(),
                reason: "has no `intruders`: written by another segforce version; rerun \
                         `segforce analyze` on the case"
                    .into(),
            })?;
        let run = RunDir::new(case.dir(dir));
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
            for (column, (at, _, _)) in fields.iter_mut().zip(&wanted) {
                // A value that could not be computed is written as null (NaN here); a
                // field that is not there at all means another writer, refused by name.
                let found = at.split('.').try_fold(intruder, |v, part| v.get(part));
                let value = match found {
                    Some(v) => v.as_f64().unwrap_or(f64::NAN),
                    None if at.starts_with(OPTIONAL) => f64::NAN,
                    None => {
                        return Err(CampaignError::File {
                            path: summary_path.clone(),
                            reason: format!(
                                "has no `intruders[{k}].{at}`: not a summary this segforce \
                                 reads; rerun `segforce analyze` on the case"
                            ),
                        })
                    }
                };
                column.push(value);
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
    for (column, (_, name, unit)) in fields.into_iter().zip(wanted) {
        columns.push(Column::float(name, unit, column));
    }
    Table { columns }.write_both(dir, COLLECTED)?;
    Ok((rows, left_out))
}
