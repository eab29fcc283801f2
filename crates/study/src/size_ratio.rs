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
    /// The fit's own parameter covariance `(JᵀWJ)⁻¹`, the points weighted by their
    /// jackknifed errors, in the order of `names`: what a prediction's error at R is
    /// propagated from (the jackknife's refits wander along the nearly degenerate valleys
    /// of a four-parameter form, where a linear propagation of their spread fails).
    pub fit_covariance: [[f64; 4]; 4],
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
        fit_covariance: all.covariance,
        chi2_per_dof: all.reduced_chi_squared(),
        paper_curve_chi2_per_dof: paper_chi2,
        size_ratios: points.iter().map(|p| p.size_ratio).collect(),
        jackknife_fits: refits.len(),
        cases,
    })
}

/// The name of segforce's own coefficient set, refitted to its measured points, and the
/// file `segforce validate` writes it to beside `results.json`.
pub const REFIT_SET: &str = "segforce-refit";

/// A coefficient set (the TOML `segforce predict --coefficients` and the Python package
/// read) from fits of both factors: their parameters, the size ratios measured, and each
/// factor's parameter covariance ([`FormFit::fit_covariance`]), so that predictions carry
/// the set's own error. `source` says where the fits come from, in the file's header.
pub fn coefficient_set_toml(f_g: &FormFit, f_k: &FormFit, source: &str) -> String {
    fn covariance(fit: &FormFit) -> String {
        // Symmetric to the bit, as a set requires.
        let upper = fit.fit_covariance;
        let c: [[f64; 4]; 4] =
            std::array::from_fn(|i| std::array::from_fn(|k| upper[i.min(k)][i.max(k)]));
        let rows: Vec<String> = c
            .iter()
            .map(|row| {
                let row: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
                format!("  [{}],", row.join(", "))
            })
            .collect();
        format!("[\n{}\n]", rows.join("\n"))
    }
    fn table(fit: &FormFit) -> String {
        fit.names
            .iter()
            .map(|n| format!("{n} = {:?}\n", fit.parameters[n].value))
            .collect()
    }
    let measured = f_g.size_ratios.iter().chain(&f_k.size_ratios);
    let lo = measured.clone().copied().fold(f64::INFINITY, f64::min);
    let hi = measured.copied().fold(f64::NEG_INFINITY, f64::max);
    format!(
        "# segforce's own size-ratio factors ({REFIT_SET}): eqs. (3.4) and (3.5) of Jing et al.\n\
         # (2021) refitted to the factors segforce measured, {source}.\n\
         # f_g at R = {}, chi2/dof {:.2}; f_k at R = {}, chi2/dof {:.2}. The covariances are\n\
         # the fits' own, the points weighted by their errors jackknifed over cases, in each\n\
         # table's order (results.json has the parameters' jackknifed errors and correlation).\n\
         # Written by `segforce validate`.\n\
         measured_size_ratios = [{lo:?}, {hi:?}]\n\
         f_g_covariance = {}\n\
         f_k_covariance = {}\n\n[f_g]\n{}\n[f_k]\n{}",
        list(&f_g.size_ratios),
        f_g.chi2_per_dof,
        list(&f_k.size_ratios),
        f_k.chi2_per_dof,
        covariance(f_g),
        covariance(f_k),
        table(f_g),
        table(f_k),
    )
}

fn list(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(", ")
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
                        gravity_force_scale: 0.0,
                        kinematic_force_scale: scale,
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

    /// The refit's coefficient set reads back as a set: its parameters exactly, its
    /// range, and each factor's error at R propagated from its covariance.
    #[test]
    fn a_refit_becomes_a_coefficient_set_with_its_errors() {
        use segforce_model::{GravityFactor, SizeRatioFactor};
        let paper = Coefficients::jing2021();
        let ratios = [0.5, 1.0, 2.0, 4.0, 6.0];
        let all: Vec<Row> = ratios
            .iter()
            .enumerate()
            .flat_map(|(k, &r)| rows(r, paper.f_k.value(r), 10 * k as i64, 4, 0.02))
            .collect();
        let f_k = fit_form(&kinematic_points(all.iter()), &paper.f_k).unwrap();
        // f_g as a fit with uncorrelated parameters of known errors.
        let stderr = [0.05, 0.04, 0.2, 0.3];
        let f_g = FormFit {
            parameters: GravityFactor::PARAMETER_NAMES
                .iter()
                .zip(paper.f_g.parameters())
                .zip(stderr)
                .map(|((n, value), stderr)| (n.to_string(), Parameter { value, stderr }))
                .collect(),
            names: GravityFactor::PARAMETER_NAMES.map(String::from).to_vec(),
            correlation: (0..4)
                .map(|i| (0..4).map(|k| if i == k { 1.0 } else { 0.0 }).collect())
                .collect(),
            fit_covariance: std::array::from_fn(|i| {
                std::array::from_fn(|k| if i == k { stderr[i] * stderr[i] } else { 0.0 })
            }),
            chi2_per_dof: 1.0,
            paper_curve_chi2_per_dof: 1.0,
            size_ratios: vec![1.0, 2.0, 4.0, 8.0],
            jackknife_fits: 10,
            cases: 10,
        };
        let text = coefficient_set_toml(&f_g, &f_k, "a test");
        let set = Coefficients::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(set.measured_size_ratios, Some([0.5, 8.0]));
        assert_eq!(set.f_g.parameters(), paper.f_g.parameters());
        let f_k_values: Vec<f64> = f_k.names.iter().map(|n| f_k.parameters[n].value).collect();
        assert_eq!(set.f_k.parameters().to_vec(), f_k_values);
        let r = 3.0;
        let gradient = GravityFactor::parameter_gradient(&paper.f_g.parameters(), r);
        let expected = (0..4)
            .map(|i| (gradient[i] * stderr[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let [f_g_error, f_k_error] = set.factor_errors(r);
        assert!(
            (f_g_error / expected - 1.0).abs() < 1e-12,
            "{f_g_error} vs {expected}"
        );
        assert!(f_k_error > 0.0 && f_k_error < 0.1, "{f_k_error} {f_k:?}");
        assert_eq!(Coefficients::jing2021().factor_errors(r), [0.0, 0.0]);
    }
}
