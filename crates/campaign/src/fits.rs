//! The paper's fits of a campaign's table (`results.csv`, a row per intruder):
//!
//! - per size ratio R, the kinematic slope `f_k`: `F_seg` against `(p/γ̇)(∂γ̇/∂z) V_i` of the
//!   rows with `g_z = 0`, a line through the origin (fig. 4b);
//! - per R, the gravity slope `f_g`: `F_seg − f_k F_k` against `−(∂p/∂z) V_i` of the rows with
//!   `g_z > 0` (fig. 5b), with the `f_k` just fitted;
//! - per R, both at once, `F_seg = f_g F_g + f_k F_k` on every row of that R: the values the
//!   forms across R are fitted to;
//! - the paper's forms `f_g(R)` (eq. 3.4) and `f_k(R)` (eq. 3.5) fitted across R (fig. 8);
//! - the model's prediction against the measurement, with an error statistic (fig. 6a).
//!
//! Every fit weights each point by its error. The force scales come from local values that
//! carry errors too: they enter as effective variances (see
//! [`segforce_model::fit::fit_force_scales`]), and `f_k`'s error enters the gravity fit's
//! ordinate. A line's intercept is fitted beside its slope through the origin, to show
//! whether the data pass through it.

use crate::plan::CampaignError;
use segforce_analysis::table::Table;
use segforce_model::fit::{fit_factor, fit_force_scales, FactorSample, ForcePoint, ScaleFit};
use segforce_model::{Coefficients, SizeRatioFactor};
use serde::Serialize;
use std::path::Path;

/// What the fits say of the force scales' errors, in the JSON they write.
pub const SCALE_ERRORS: &str = "each point is weighted by its effective variance \
    sigma_F^2 + sum_j a_j^2 sigma_Sj^2 (Orear 1982), iterated to convergence: the force \
    scales' errors come from the local values' block errors at z_eq; in the gravity fit, \
    F_k's error and f_k's enter the ordinate's";

/// One row of the table: a measured intruder and its local flow.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub case: i64,
    pub flow: String,
    /// The campaign part the case belongs to (a geometry of the flow); empty without parts.
    pub part: String,
    pub size_ratio: f64,
    pub gravity_z: f64,
    pub segregation_force: f64,
    pub segregation_force_stderr: f64,
    pub gravity_force_scale: f64,
    pub gravity_force_scale_stderr: f64,
    pub kinematic_force_scale: f64,
    pub kinematic_force_scale_stderr: f64,
    pub predicted_force: f64,
    pub predicted_force_stderr: f64,
    /// With the paper's R = 2 fits (f_g, f_k) = (2.28, 0.57), as its fig. 6a; NaN for other R.
    pub predicted_force_r2_fit: f64,
    pub predicted_force_r2_fit_stderr: f64,
    pub inertial_number: f64,
    pub friction: f64,
    pub weight: f64,
    /// `V_i` [m³].
    pub intruder_volume: f64,
    /// `∂γ̇/∂z` [1/(m s)] at z_eq, and its error.
    pub shear_rate_gradient: f64,
    pub shear_rate_gradient_stderr: f64,
    /// Errors of I and μ at z_eq, and the local p [Pa], ∂p/∂z [Pa/m] and γ̇ [1/s] there
    /// (NaN in tables collected before they had them).
    pub inertial_number_stderr: f64,
    pub friction_stderr: f64,
    pub pressure: f64,
    pub pressure_gradient: f64,
    pub shear_rate: f64,
}

impl Row {
    /// Fig. 5b's ordinate `F_seg − f_k F_k` [N] with its error, `f_k`'s error included:
    /// σ² = σ_F² + f_k² σ_Fk² + F_k² σ_fk².
    pub fn gravity_ordinate(&self, f_k: f64, f_k_error: f64) -> (f64, f64) {
        let error = (self.segregation_force_stderr.powi(2)
            + (f_k * self.kinematic_force_scale_stderr).powi(2)
            + (self.kinematic_force_scale * f_k_error).powi(2))
        .sqrt();
        (
            self.segregation_force - f_k * self.kinematic_force_scale,
            error,
        )
    }
}

/// Each row's case number: the `case_number` column, or the `case` column of a table
/// collected before `case` held the case's name.
pub fn case_numbers(table: &Table, path: &Path) -> Result<Vec<f64>, CampaignError> {
    match table.floats("case_number") {
        Some(numbers) => Ok(numbers),
        None => Ok(table.require("case", path)?),
    }
}

/// Reads the rows of a table `segforce campaign collect` wrote.
pub fn read_rows(path: &Path) -> Result<Vec<Row>, CampaignError> {
    let table = Table::read_csv(path)?;
    // Each field of a row is the column of its own name: required, or (`optional`) NaN in
    // tables collected before they had it.
    let required = |name: &str| table.require(name, path);
    let optional = |name: &str| -> Result<Vec<f64>, CampaignError> {
        Ok(table
            .floats(name)
            .unwrap_or_else(|| vec![f64::NAN; table.rows()]))
    };
    macro_rules! columns {
        ($($read:ident: $($field:ident),+;)+) => {
            $($(let $field = $read(stringify!($field))?;)+)+
        };
    }
    columns! {
        required: size_ratio, gravity_z, segregation_force, segregation_force_stderr,
            gravity_force_scale, gravity_force_scale_stderr, kinematic_force_scale,
            kinematic_force_scale_stderr, predicted_force, predicted_force_stderr,
            inertial_number, friction, weight, intruder_volume, shear_rate_gradient,
            shear_rate_gradient_stderr;
        optional: predicted_force_r2_fit, predicted_force_r2_fit_stderr,
            inertial_number_stderr, friction_stderr, pressure, pressure_gradient, shear_rate;
    }
    let case = case_numbers(&table, path)?;
    let flow = table.texts("flow").map(<[String]>::to_vec);
    let part = table.texts("part").map(<[String]>::to_vec);
    Ok((0..table.rows())
        .map(|i| Row {
            case: case[i] as i64,
            flow: flow.as_ref().map_or_else(String::new, |f| f[i].clone()),
            part: part.as_ref().map_or_else(String::new, |p| p[i].clone()),
            size_ratio: size_ratio[i],
            gravity_z: gravity_z[i],
            segregation_force: segregation_force[i],
            segregation_force_stderr: segregation_force_stderr[i],
            gravity_force_scale: gravity_force_scale[i],
            gravity_force_scale_stderr: gravity_force_scale_stderr[i],
            kinematic_force_scale: kinematic_force_scale[i],
            kinematic_force_scale_stderr: kinematic_force_scale_stderr[i],
            predicted_force: predicted_force[i],
            predicted_force_stderr: predicted_force_stderr[i],
            predicted_force_r2_fit: predicted_force_r2_fit[i],
            predicted_force_r2_fit_stderr: predicted_force_r2_fit_stderr[i],
            inertial_number: inertial_number[i],
            friction: friction[i],
            weight: weight[i],
            intruder_volume: intruder_volume[i],
            shear_rate_gradient: shear_rate_gradient[i],
            shear_rate_gradient_stderr: shear_rate_gradient_stderr[i],
            inertial_number_stderr: inertial_number_stderr[i],
            friction_stderr: friction_stderr[i],
            pressure: pressure[i],
            pressure_gradient: pressure_gradient[i],
            shear_rate: shear_rate[i],
        })
        .collect())
}

/// A slope through the origin, and the same line fitted with an intercept.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Slope {
    pub slope: f64,
    /// From the points' errors alone.
    pub stderr: f64,
    /// Scaled by `sqrt(χ²/dof)`: what the scatter about the line implies.
    pub stderr_from_scatter: f64,
    pub reduced_chi_squared: f64,
    pub points: usize,
    /// The intercept of the line fitted with one [N], and its error: zero within it when
    /// the data pass through the origin.
    pub intercept: Option<f64>,
    pub intercept_stderr: Option<f64>,
}

/// `f_g` and `f_k` fitted together on every row of one size ratio.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Combined {
    pub f_g: f64,
    pub f_g_stderr: f64,
    pub f_k: f64,
    pub f_k_stderr: f64,
    /// The correlation of the two estimates.
    pub correlation: f64,
    pub reduced_chi_squared: f64,
    pub points: usize,
}

/// The fits of one size ratio.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SizeRatioFits {
    pub size_ratio: f64,
    pub rows: usize,
    /// Fig. 4b: the rows with `g_z = 0`.
    pub kinematic: Option<Slope>,
    /// Fig. 5b: the rows with `g_z > 0`, less `f_k F_k`.
    pub gravity: Option<Slope>,
    pub combined: Option<Combined>,
    /// Why a fit above is missing.
    pub notes: Vec<String>,
}

/// A form fitted across R: its parameters by name with their errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Form {
    pub parameters: Vec<(String, f64, f64)>,
    pub reduced_chi_squared: f64,
    pub size_ratios: usize,
}

/// Predicted against measured (fig. 6a).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PredictionCheck {
    pub points: usize,
    /// `Σ (m − p)² / (σ_m² + σ_p²) / n`: near 1 when the model predicts within the errors.
    pub chi_squared_per_point: f64,
    /// The fraction of points whose difference is within twice its error.
    pub within_two_sigma: f64,
    /// `sqrt(mean (m − p)²)` [N].
    pub rms_difference: f64,
    /// `1 − Σ (m − p)² / Σ (m − m̄)²`: the share of the measured spread the model explains.
    pub coefficient_of_determination: f64,
    /// Measured against predicted, through the origin: 1 for a perfect prediction.
    pub slope: Slope,
}

/// Everything `segforce fit` finds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fits {
    pub table: String,
    pub rows: usize,
    pub scale_errors: &'static str,
    pub size_ratios: Vec<SizeRatioFits>,
    /// Eq. (3.4) across R, from the combined `f_g` of each R.
    pub f_g_form: Option<Form>,
    /// Eq. (3.5) across R, from the combined `f_k` of each R.
    pub f_k_form: Option<Form>,
    /// The prediction with the forms f_g(R), f_k(R) of eqs. (3.4)–(3.5).
    pub prediction: Option<PredictionCheck>,
    /// The prediction with the R = 2 fits (2.28, 0.57), of the R = 2 rows: the paper's fig. 6a.
    pub prediction_r2_fit: Option<PredictionCheck>,
    pub notes: Vec<String>,
}

/// Rows whose force is measured (finite, with a positive error).
fn measured(row: &Row) -> bool {
    row.segregation_force.is_finite()
        && row.segregation_force_stderr.is_finite()
        && row.segregation_force_stderr > 0.0
}

fn slope_of(points: &[ForcePoint<1>]) -> Result<Slope, String> {
    let fit = fit_force_scales(points).map_err(|e| e.to_string())?;
    let with_intercept: Option<ScaleFit<2>> = fit_force_scales(
        &points
            .iter()
            .map(|p| ForcePoint {
                force: p.force,
                force_error: p.force_error,
                scales: [p.scales[0], 1.0],
                scale_errors: [p.scale_errors[0], 0.0],
            })
            .collect::<Vec<_>>(),
    )
    .ok();
    let stderr = fit.standard_errors()[0];
    Ok(Slope {
        slope: fit.coefficients[0],
        stderr,
        stderr_from_scatter: stderr * fit.reduced_chi_squared().sqrt(),
        reduced_chi_squared: fit.reduced_chi_squared(),
        points: points.len(),
        intercept: with_intercept.map(|f| f.coefficients[1]),
        intercept_stderr: with_intercept.map(|f| f.standard_errors()[1]),
    })
}

/// The slope through the origin of points `(x, σ_x, y, σ_y)`, with the line fitted with an
/// intercept beside it; both errors enter (effective variance).
pub fn slope_through_origin(
    points: impl Iterator<Item = (f64, f64, f64, f64)>,
) -> Result<Slope, String> {
    let points: Vec<ForcePoint<1>> = points
        .map(|(x, x_error, y, y_error)| ForcePoint {
            force: y,
            force_error: y_error,
            scales: [x],
            scale_errors: [x_error],
        })
        .collect();
    slope_of(&points)
}

/// The fits of `rows` (read from `table`).
pub fn fit(table: &str, rows: &[Row]) -> Fits {
    let usable: Vec<&Row> = rows.iter().filter(|r| measured(r)).collect();
    let mut notes = Vec::new();
    if usable.len() < rows.len() {
        notes.push(format!(
            "{} row(s) without a measured F_seg (NaN or no error) are left out",
            rows.len() - usable.len()
        ));
    }
    let mut ratios: Vec<f64> = usable.iter().map(|r| r.size_ratio).collect();
    ratios.sort_by(f64::total_cmp);
    ratios.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    let size_ratios: Vec<SizeRatioFits> = ratios
        .iter()
        .map(|&r| {
            let of_r: Vec<&Row> = usable
                .iter()
                .copied()
                .filter(|row| (row.size_ratio - r).abs() <= 1e-9 * r.abs())
                .collect();
            size_ratio_fits(r, &of_r)
        })
        .collect();
    let samples = |pick: fn(&Combined) -> (f64, f64)| -> Vec<FactorSample> {
        size_ratios
            .iter()
            .filter_map(|s| {
                s.combined.as_ref().map(|c| {
                    let (value, uncertainty) = pick(c);
                    FactorSample {
                        size_ratio: s.size_ratio,
                        value,
                        uncertainty,
                    }
                })
            })
            .collect()
    };
    let paper = Coefficients::jing2021();
    let f_g_form = form(
        &samples(|c| (c.f_g, c.f_g_stderr)),
        &paper.f_g,
        "f_g(R)",
        &mut notes,
    );
    let f_k_form = form(
        &samples(|c| (c.f_k, c.f_k_stderr)),
        &paper.f_k,
        "f_k(R)",
        &mut notes,
    );
    let prediction = prediction_check(
        &usable,
        |r| (r.predicted_force, r.predicted_force_stderr),
        "",
        &mut notes,
    );
    let prediction_r2_fit = prediction_check(
        &usable,
        |r| (r.predicted_force_r2_fit, r.predicted_force_r2_fit_stderr),
        " with the R = 2 fits",
        &mut notes,
    );
    Fits {
        table: table.to_string(),
        rows: rows.len(),
        scale_errors: SCALE_ERRORS,
        size_ratios,
        f_g_form,
        f_k_form,
        prediction,
        prediction_r2_fit,
        notes,
    }
}

fn size_ratio_fits(size_ratio: f64, rows: &[&Row]) -> SizeRatioFits {
    let mut fits = SizeRatioFits {
        size_ratio,
        rows: rows.len(),
        ..SizeRatioFits::default()
    };
    let no_gravity: Vec<ForcePoint<1>> = rows
        .iter()
        .filter(|r| r.gravity_z == 0.0)
        .map(|r| ForcePoint {
            force: r.segregation_force,
            force_error: r.segregation_force_stderr,
            scales: [r.kinematic_force_scale],
            scale_errors: [r.kinematic_force_scale_stderr],
        })
        .collect();
    match slope_of(&no_gravity) {
        Ok(slope) => fits.kinematic = Some(slope),
        Err(e) => fits
            .notes
            .push(format!("f_k from the g_z = 0 rows (fig. 4): {e}")),
    }
    if let Some(kinematic) = &fits.kinematic {
        let (f_k, f_k_error) = (kinematic.slope, kinematic.stderr);
        let with_gravity: Vec<ForcePoint<1>> = rows
            .iter()
            .filter(|r| r.gravity_z > 0.0)
            .map(|r| {
                let (force, force_error) = r.gravity_ordinate(f_k, f_k_error);
                ForcePoint {
                    force,
                    force_error,
                    scales: [r.gravity_force_scale],
                    scale_errors: [r.gravity_force_scale_stderr],
                }
            })
            .collect();
        match slope_of(&with_gravity) {
            Ok(slope) => fits.gravity = Some(slope),
            Err(e) => fits
                .notes
                .push(format!("f_g from the g_z > 0 rows (fig. 5b): {e}")),
        }
    } else {
        fits.notes
            .push("f_g from the g_z > 0 rows (fig. 5b): needs the g_z = 0 rows' f_k".into());
    }
    let all: Vec<ForcePoint<2>> = rows
        .iter()
        .map(|r| ForcePoint {
            force: r.segregation_force,
            force_error: r.segregation_force_stderr,
            scales: [r.gravity_force_scale, r.kinematic_force_scale],
            scale_errors: [r.gravity_force_scale_stderr, r.kinematic_force_scale_stderr],
        })
        .collect();
    match fit_force_scales(&all) {
        Ok(fit) => {
            let errors = fit.standard_errors();
            fits.combined = Some(Combined {
                f_g: fit.coefficients[0],
                f_g_stderr: errors[0],
                f_k: fit.coefficients[1],
                f_k_stderr: errors[1],
                correlation: fit.covariance[0][1] / (errors[0] * errors[1]),
                reduced_chi_squared: fit.reduced_chi_squared(),
                points: all.len(),
            });
        }
        Err(e) => fits.notes.push(format!("f_g and f_k together: {e}")),
    }
    fits
}

fn form<F: SizeRatioFactor>(
    samples: &[FactorSample],
    initial: &F,
    name: &str,
    notes: &mut Vec<String>,
) -> Option<Form> {
    match fit_factor(samples, initial) {
        Ok(fit) => Some(Form {
            parameters: F::PARAMETER_NAMES
                .iter()
                .zip(fit.factor.parameters())
                .zip(fit.standard_errors)
                .map(|((name, value), error)| (name.to_string(), value, error))
                .collect(),
            reduced_chi_squared: fit.reduced_chi_squared(),
            size_ratios: samples.len(),
        }),
        Err(e) => {
            notes.push(format!(
                "{name} across R (fig. 8): {e} ({} size ratio(s) with f_g and f_k)",
                samples.len()
            ));
            None
        }
    }
}

/// Measured against what `predicted` gives each row (its value and error), of the rows
/// where it is finite.
fn prediction_check(
    rows: &[&Row],
    predicted: impl Fn(&Row) -> (f64, f64),
    which: &str,
    notes: &mut Vec<String>,
) -> Option<PredictionCheck> {
    let pairs: Vec<(f64, f64, f64, f64)> = rows
        .iter()
        .map(|r| {
            let (p, e) = predicted(r);
            (r.segregation_force, r.segregation_force_stderr, p, e)
        })
        .filter(|(_, _, p, e)| p.is_finite() && e.is_finite())
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let points: Vec<ForcePoint<1>> = pairs
        .iter()
        .map(|&(m, m_err, p, p_err)| ForcePoint {
            force: m,
            force_error: m_err,
            scales: [p],
            scale_errors: [p_err],
        })
        .collect();
    let slope = match slope_of(&points) {
        Ok(slope) => slope,
        Err(e) => {
            notes.push(format!("predicted{which} against measured (fig. 6a): {e}"));
            return None;
        }
    };
    let n = pairs.len() as f64;
    let combined = |m_err: f64, p_err: f64| (m_err.powi(2) + p_err.powi(2)).sqrt();
    let chi: f64 = pairs
        .iter()
        .map(|&(m, m_err, p, p_err)| ((m - p) / combined(m_err, p_err)).powi(2))
        .sum();
    let within = pairs
        .iter()
        .filter(|&&(m, m_err, p, p_err)| (m - p).abs() <= 2.0 * combined(m_err, p_err))
        .count();
    let residual: f64 = pairs.iter().map(|&(m, _, p, _)| (m - p).powi(2)).sum();
    let mean = pairs.iter().map(|p| p.0).sum::<f64>() / n;
    let spread: f64 = pairs.iter().map(|p| (p.0 - mean).powi(2)).sum();
    Some(PredictionCheck {
        points: pairs.len(),
        chi_squared_per_point: chi / n,
        within_two_sigma: within as f64 / n,
        rms_difference: (residual / n).sqrt(),
        coefficient_of_determination: 1.0 - residual / spread,
        slope,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(size_ratio: f64, gravity_z: f64, gravity: f64, kinematic: f64, noise: f64) -> Row {
        let force = 2.28 * gravity + 0.57 * kinematic + noise;
        Row {
            case: 0,
            flow: "controlled-velocity".into(),
            part: String::new(),
            size_ratio,
            gravity_z,
            segregation_force: force,
            segregation_force_stderr: 1e-3,
            gravity_force_scale: gravity,
            gravity_force_scale_stderr: 1e-5,
            kinematic_force_scale: kinematic,
            kinematic_force_scale_stderr: 1e-5,
            predicted_force: 2.3 * gravity + 0.6 * kinematic,
            predicted_force_stderr: 1e-4,
            predicted_force_r2_fit: if size_ratio == 2.0 {
                2.28 * gravity + 0.57 * kinematic
            } else {
                f64::NAN
            },
            predicted_force_r2_fit_stderr: 1e-4,
            inertial_number: 0.1,
            friction: 0.4,
            weight: 0.01,
            intruder_volume: 5.2e-7,
            shear_rate_gradient: f64::NAN,
            shear_rate_gradient_stderr: f64::NAN,
            inertial_number_stderr: f64::NAN,
            friction_stderr: f64::NAN,
            pressure: f64::NAN,
            pressure_gradient: f64::NAN,
            shear_rate: f64::NAN,
        }
    }

    /// A sweep like the paper's for R = 2 and a lone R = 3 row: the R = 2 slopes come back
    /// from their rows, R = 3 says why it has none, and the forms across R say they need
    /// five size ratios.
    #[test]
    fn each_fit_takes_its_rows_and_says_why_it_cannot() {
        let noise = [
            0.4e-3, -0.7e-3, 0.2e-3, 0.9e-3, -0.3e-3, -0.5e-3, 0.6e-3, -0.1e-3,
        ];
        let mut rows = Vec::new();
        for (i, &n) in noise.iter().enumerate() {
            let kinematic = 0.004 * (i as f64 - 3.5);
            rows.push(row(2.0, 0.0, 0.0, kinematic, n));
            rows.push(row(2.0, 9.81, 0.007 + 0.001 * i as f64, kinematic, -n));
        }
        rows.push(row(3.0, 9.81, 0.02, 0.01, 0.0));
        let fits = fit("t.csv", &rows);
        let r2 = &fits.size_ratios[0];
        let kinematic = r2.kinematic.as_ref().unwrap();
        assert_eq!(kinematic.points, 8);
        assert!(
            (kinematic.slope - 0.57).abs() < 3.0 * kinematic.stderr,
            "{kinematic:?}"
        );
        let gravity = r2.gravity.as_ref().unwrap();
        assert!(
            (gravity.slope - 2.28).abs() < 3.0 * gravity.stderr,
            "{gravity:?}"
        );
        assert!(gravity.intercept.unwrap().abs() < 3.0 * gravity.intercept_stderr.unwrap());
        let combined = r2.combined.as_ref().unwrap();
        assert_eq!(combined.points, 16);
        let r3 = &fits.size_ratios[1];
        assert!(r3.kinematic.is_none() && r3.combined.is_none());
        assert!(
            r3.notes.iter().any(|n| n.contains("fig. 4")),
            "{:?}",
            r3.notes
        );
        assert!(fits.f_g_form.is_none());
        assert!(
            fits.notes.iter().any(|n| n.contains("at least 5")),
            "{:?}",
            fits.notes
        );
        let check = fits.prediction.unwrap();
        assert_eq!(check.points, 17);
        let r2 = fits.prediction_r2_fit.unwrap();
        assert_eq!(r2.points, 16, "the R = 2 rows only");
        assert!(
            (r2.slope.slope - 1.0).abs() < 3.0 * r2.slope.stderr,
            "{r2:?}"
        );
        assert!(check.slope.slope > 0.9 && check.slope.slope < 1.1);
    }
}
