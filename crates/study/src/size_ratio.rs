//! Figs. 8 (a) and (b): f_g(R) and f_k(R) measured at each size ratio (the `size-ratio`
//! campaign, R = 2 from `force-scales`) and eqs. (3.4)–(3.5) fitted to them.
//!
//! Each R's factor is a slope through the origin of its rows, its error a jackknife over its
//! cases (intruders of one bed share its fluctuations). The forms across R carry the same
//! jackknife on: every case of every R is left out in turn, its R's slope refitted and the
//! form refitted to the points so changed, and the parameters' covariance is the jackknife's
//! over all those fits. Beds of different R are independent, so a point changes only when
//! one of its own cases is left out.

use crate::validation::{gravity_slope, jackknife, kinematic_slope, Jackknifed};
use segforce_campaign::fits::Row;
use segforce_model::fit::{fit_factor, FactorSample};
use segforce_model::SizeRatioFactor;
use serde::Serialize;
use std::collections::BTreeMap;

/// One factor at one size ratio, with its jackknife.
#[derive(Clone, Debug)]
pub struct Point {
    pub size_ratio: f64,
    pub slope: Jackknifed,
}

impl Point {
    pub fn value(&self) -> f64 {
        self.slope.fit.slope
    }

    pub fn stderr(&self) -> f64 {
        self.slope.stderr
    }
}

/// The rows of `rows` grouped by size ratio (to 1e-9), in increasing R.
fn by_size_ratio<'a>(rows: impl Iterator<Item = &'a Row>) -> Vec<(f64, Vec<&'a Row>)> {
    let mut groups: Vec<(f64, Vec<&Row>)> = Vec::new();
    for row in rows {
        match groups
            .iter_mut()
            .find(|(r, _)| (r - row.size_ratio).abs() < 1e-9)
        {
            Some((_, members)) => members.push(row),
            None => groups.push((row.size_ratio, vec![row])),
        }
    }
    groups.sort_by(|a, b| a.0.total_cmp(&b.0));
    groups
}

/// f_k at each size ratio of the `g_z = 0` rows: the slope of F_seg against
/// `(p/γ̇)(∂γ̇/∂z)V_i` (fig. 8b); R with fewer than three cases are left out.
pub fn kinematic_points<'a>(rows: impl Iterator<Item = &'a Row>) -> Vec<Point> {
    by_size_ratio(rows.filter(|r| r.gravity_z == 0.0))
        .into_iter()
        .filter_map(|(size_ratio, rows)| {
            Some(Point {
                size_ratio,
                slope: jackknife(&rows, kinematic_slope)?,
            })
        })
        .collect()
}

/// f_g at each size ratio of the `g_z > 0` rows that `kinematic` has an f_k for: the slope
/// of `F_seg − f_k F_k` against `−(∂p/∂z)V_i` (fig. 8a), f_k's error carried into each
/// ordinate.
pub fn gravity_points<'a>(rows: impl Iterator<Item = &'a Row>, kinematic: &[Point]) -> Vec<Point> {
    by_size_ratio(rows.filter(|r| r.gravity_z > 0.0))
        .into_iter()
        .filter_map(|(size_ratio, rows)| {
            let f_k = kinematic
                .iter()
                .find(|p| (p.size_ratio - size_ratio).abs() < 1e-9)?;
            let (value, error) = (f_k.value(), f_k.stderr());
            Some(Point {
                size_ratio,
                slope: jackknife(&rows, |rows| gravity_slope(rows, value, error))?,
            })
        })
        .collect()
}

/// A parameter of a fitted form.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameter {
    pub value: f64,
    pub stderr: f64,
}

/// A form across R fitted to measured points, with the jackknife's errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FormFit {
    /// By the coefficient file's names (`c1`, `R1`, …).
    pub parameters: BTreeMap<String, Parameter>,
    /// The jackknife's correlation of the parameters, in the order of `names`.
    pub names: Vec<String>,
    pub correlation: Vec<Vec<f64>>,
    /// χ² per degree of freedom of the fit, the points weighted by their jackknifed errors.
    pub chi2_per_dof: f64,
    /// The same points against the paper's curve: `Σ ((f(R) − value)/σ)² / n`.
    pub paper_curve_chi2_per_dof: f64,
    pub size_ratios: Vec<f64>,
    /// How many leave-one-case-out refits the jackknife took, of how many cases.
    pub jackknife_fits: usize,
    pub cases: usize,
}

fn samples(points: &[Point], values: impl Fn(usize) -> f64) -> Vec<FactorSample> {
    points
        .iter()
        .enumerate()
        .map(|(k, p)| FactorSample {
            size_ratio: p.size_ratio,
            value: values(k),
            uncertainty: p.stderr(),
        })
        .collect()
}

/// Fits the form `F` (eq. 3.4 or 3.5) to `points`, starting from the paper's set `paper`,
/// and jackknifes its parameters over every case of every point (see the module's doc).
pub fn fit_form<F: SizeRatioFactor>(points: &[Point], paper: &F) -> Result<FormFit, String> {
    if let Some(p) = points
        .iter()
        .find(|p| p.stderr().is_nan() || p.stderr() <= 0.0)
    {
        return Err(format!("R = {}: no error to weight it by", p.size_ratio));
    }
    let all = fit_factor(&samples(points, |k| points[k].value()), paper).map_err(|e| {
        format!(
            "{e} ({} size ratio(s): {})",
            points.len(),
            points
                .iter()
                .map(|p| p.size_ratio.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    let mut refits: Vec<[f64; 4]> = Vec::new();
    for (j, point) in points.iter().enumerate() {
        for &left_out in &point.slope.leave_out {
            let changed = samples(
                points,
                |k| if k == j { left_out } else { points[k].value() },
            );
            // A refit that fails is one the jackknife cannot use; their count is reported.
            if let Ok(fit) = fit_factor(&changed, &all.factor) {
                refits.push(fit.factor.parameters());
            }
        }
    }
    let cases: usize = points.iter().map(|p| p.slope.leave_out.len()).sum();
    if refits.len() < 3 {
        return Err(format!(
            "{} of {cases} leave-one-case-out refits converged: too few for a jackknife",
            refits.len()
        ));
    }
    let n = refits.len() as f64;
    let mean: [f64; 4] = std::array::from_fn(|i| refits.iter().map(|t| t[i]).sum::<f64>() / n);
    let covariance: [[f64; 4]; 4] = std::array::from_fn(|i| {
        std::array::from_fn(|k| {
            (n - 1.0) / n
                * refits
                    .iter()
                    .map(|t| (t[i] - mean[i]) * (t[k] - mean[k]))
                    .sum::<f64>()
        })
    });
    let values = all.factor.parameters();
    let names: Vec<String> = F::PARAMETER_NAMES.iter().map(|s| s.to_string()).collect();
    let paper_chi2 = points
        .iter()
        .map(|p| {
            ((F::evaluate(&paper.parameters(), p.size_ratio) - p.value()) / p.stderr()).powi(2)
        })
        .sum::<f64>()
        / points.len() as f64;
    Ok(FormFit {
        parameters: names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                (
                    name.clone(),
                    Parameter {
                        value: values[i],
                        stderr: covariance[i][i].sqrt(),
                    },
                )
            })
            .collect(),
        correlation: (0..4)
            .map(|i| {
                (0..4)
                    .map(|k| covariance[i][k] / (covariance[i][i] * covariance[k][k]).sqrt())
                    .collect()
            })
            .collect(),
        names,
        chi2_per_dof: all.reduced_chi_squared(),
        paper_curve_chi2_per_dof: paper_chi2,
        size_ratios: points.iter().map(|p| p.size_ratio).collect(),
        jackknife_fits: refits.len(),
        cases,
    })
}

/// R as an entry's name writes it: its shortest decimal (`0.5`, `3`, `1.5`).
pub fn size_ratio_name(size_ratio: f64) -> String {
    format!("{size_ratio}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validation::tests::row;
    use segforce_model::Coefficients;

    /// Rows of one R's bed: `cases` cases of two intruders each, F = f (scale) + noise.
    fn rows(size_ratio: f64, f: f64, first_case: i64, cases: i64, spread: f64) -> Vec<Row> {
        (0..cases)
            .flat_map(|c| {
                (0..2).map(move |i| {
                    let scale = 1e-3 * (1.0 + c as f64 + 0.5 * i as f64);
                    // A deterministic scatter about the line, of the size of the errors.
                    let noise = spread * scale * (((c * 7 + i * 3) % 5) as f64 - 2.0) / 2.0;
                    Row {
                        flow: "controlled-velocity".into(),
                        gravity_z: 0.0,
                        gravity_scale: 0.0,
                        kinematic_scale: scale,
                        weight: 0.0,
                        ..row(
                            first_case + c,
                            size_ratio,
                            f * scale + noise,
                            spread * scale,
                            0.0,
                        )
                    }
                })
            })
            .collect()
    }

    /// Points drawn on the paper's f_k(R) give back its parameters within their errors, the
    /// paper's curve a χ²/dof below 1 against them, and a jackknife over every case.
    #[test]
    fn a_form_fitted_to_points_on_the_papers_curve_gives_its_parameters_back() {
        let paper = Coefficients::jing2021().f_k;
        let ratios = [0.5, 0.75, 1.5, 2.0, 3.0, 4.0, 6.0];
        let all: Vec<Row> = ratios
            .iter()
            .enumerate()
            .flat_map(|(k, &r)| rows(r, paper.value(r), 10 * k as i64, 6, 0.02))
            .collect();
        let points = kinematic_points(all.iter());
        assert_eq!(points.len(), ratios.len());
        for p in &points {
            assert!((p.value() - paper.value(p.size_ratio)).abs() < 3.0 * p.stderr() + 1e-3);
        }
        let fit = fit_form(&points, &paper).unwrap();
        assert_eq!(fit.cases, 6 * ratios.len());
        assert!(
            fit.jackknife_fits >= fit.cases - 2,
            "{}",
            fit.jackknife_fits
        );
        for (name, truth) in ["f_inf", "R1", "c2", "R2"].iter().zip(paper.parameters()) {
            let p = &fit.parameters[*name];
            assert!(p.stderr > 0.0 && p.stderr.is_finite(), "{name}: {p:?}");
            assert!(
                (p.value - truth).abs() < 4.0 * p.stderr + 1e-6,
                "{name}: {p:?} against {truth}"
            );
        }
        assert!(fit.paper_curve_chi2_per_dof < 1.0, "{fit:?}");
        for i in 0..4 {
            assert!((fit.correlation[i][i] - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn too_few_size_ratios_are_refused_naming_them() {
        let paper = Coefficients::jing2021().f_k;
        let all: Vec<Row> = [1.5, 3.0]
            .iter()
            .enumerate()
            .flat_map(|(k, &r)| rows(r, paper.value(r), 10 * k as i64, 4, 0.05))
            .collect();
        let error = fit_form(&kinematic_points(all.iter()), &paper).unwrap_err();
        assert!(error.contains("1.5, 3"), "{error}");
    }

    #[test]
    fn size_ratios_are_named_by_their_shortest_decimal() {
        assert_eq!(size_ratio_name(0.5), "0.5");
        assert_eq!(size_ratio_name(3.0), "3");
        assert_eq!(size_ratio_name(0.75), "0.75");
    }
}
