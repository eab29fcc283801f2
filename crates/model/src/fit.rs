//! Fits that turn measured forces into the law's coefficients.
//!
//! - [`fit_proportional`]: a line through the origin, `y = a x`, as in the paper's figs. 4b and
//!   5b (`F_seg` against a force scale, slope 0.57 or 2.28);
//! - [`fit_line`]: ordinary least squares with an intercept, to test that an intercept is zero;
//! - [`fit_force_scales`]: `F_seg = Σ a_j S_j` through the origin, with errors on the force
//!   scales `S_j` as well as on `F_seg` (the campaign fits of figs. 4, 5b and 8);
//! - [`fit_factor`]: nonlinear weighted least squares of the `f_g(R)` or `f_k(R)` form to
//!   `(R, value, uncertainty)` data, as in fig. 9.
//!
//! Uncertainty convention, the same for every weighted fit here: the given uncertainties are
//! taken as the data's true standard deviations ("absolute sigma"), so the parameter covariance
//! is `(JᵀWJ)⁻¹` with `W = diag(1/σ²)`, unscaled. The reduced `χ²` is reported beside it; where
//! it is far from 1 the uncertainties were misjudged, and multiplying the covariance by it
//! (what scipy's `curve_fit` does by default) gives the errors the scatter implies:
//! [`FactorFit::scaled_standard_errors`]. Unweighted fits have no σ to trust, so they estimate
//! the noise from the residuals.

use std::marker::PhantomData;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DVector, Dyn, Matrix4, OMatrix, Owned, Vector4, U4};

use crate::coefficients::SizeRatioFactor;
use crate::error::ModelError;

/// Result of fitting `y = a x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProportionalFit {
    /// The slope `a`.
    pub slope: f64,
    /// Standard error of `a`: `1/sqrt(Σ x²/σ²)` when uncertainties were given, else
    /// `s/sqrt(Σ x²)` with `s² = Σ (y - a x)² / (n - 1)`.
    pub slope_error: f64,
    /// `χ²/(n - 1)` when uncertainties were given, `None` otherwise.
    pub reduced_chi_squared: Option<f64>,
}

/// Fits `y = a x` by (weighted) least squares; `uncertainties` are the standard deviations of
/// `y`, giving weights `1/σ²`.
pub fn fit_proportional(
    x: &[f64],
    y: &[f64],
    uncertainties: Option<&[f64]>,
) -> Result<ProportionalFit, ModelError> {
    check_series(x, y, uncertainties, 2)?;
    let weight = |i: usize| uncertainties.map_or(1.0, |sigma| sigma[i].powi(-2));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for i in 0..x.len() {
        sxx += weight(i) * x[i] * x[i];
        sxy += weight(i) * x[i] * y[i];
    }
    if sxx == 0.0 {
        return Err(ModelError::FitData(
            "every x is zero: the slope is undetermined".into(),
        ));
    }
    let slope = sxy / sxx;
    let chi_squared: f64 = (0..x.len())
        .map(|i| weight(i) * (y[i] - slope * x[i]).powi(2))
        .sum();
    let degrees_of_freedom = (x.len() - 1) as f64;
    Ok(match uncertainties {
        Some(_) => ProportionalFit {
            slope,
            slope_error: sxx.recip().sqrt(),
            reduced_chi_squared: Some(chi_squared / degrees_of_freedom),
        },
        None => ProportionalFit {
            slope,
            slope_error: (chi_squared / degrees_of_freedom / sxx).sqrt(),
            reduced_chi_squared: None,
        },
    })
}

/// Result of fitting `y = a x + c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFit {
    /// The slope `a`.
    pub slope: f64,
    /// Standard error of `a`: `s / sqrt(Σ (x - x̄)²)`.
    pub slope_error: f64,
    /// The intercept `c`.
    pub intercept: f64,
    /// Standard error of `c`: `s sqrt(1/n + x̄² / Σ (x - x̄)²)`.
    pub intercept_error: f64,
    /// The residual standard deviation `s = sqrt(Σ residual² / (n - 2))`.
    pub residual_std: f64,
}

/// Fits `y = a x + c` by ordinary (unweighted) least squares.
pub fn fit_line(x: &[f64], y: &[f64]) -> Result<LinearFit, ModelError> {
    check_series(x, y, None, 3)?;
    let n = x.len() as f64;
    let x_mean = x.iter().sum::<f64>() / n;
    let y_mean = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|xi| (xi - x_mean).powi(2)).sum();
    if sxx == 0.0 {
        return Err(ModelError::FitData(
            "every x is the same: the slope is undetermined".into(),
        ));
    }
    let sxy: f64 = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (xi - x_mean) * (yi - y_mean))
        .sum();
    let slope = sxy / sxx;
    let intercept = y_mean - slope * x_mean;
    let residual_sum: f64 = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (yi - intercept - slope * xi).powi(2))
        .sum();
    let residual_std = (residual_sum / (n - 2.0)).sqrt();
    Ok(LinearFit {
        slope,
        slope_error: residual_std / sxx.sqrt(),
        intercept,
        intercept_error: residual_std * (1.0 / n + x_mean * x_mean / sxx).sqrt(),
        residual_std,
    })
}

/// One measured force and the force scales it is fitted against, each with its standard
/// error [N].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForcePoint<const K: usize> {
    pub force: f64,
    pub force_error: f64,
    pub scales: [f64; K],
    pub scale_errors: [f64; K],
}

/// Result of fitting `F = Σ_j a_j S_j` through the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleFit<const K: usize> {
    /// The coefficients `a_j` (dimensionless).
    pub coefficients: [f64; K],
    /// Their covariance `(Xᵀ W X)⁻¹`, the weights `W` taken as absolute.
    pub covariance: [[f64; K]; K],
    /// `χ² = Σ (F - Σ a_j S_j)² / σ_eff²` at the solution.
    pub chi_squared: f64,
    /// Points minus coefficients.
    pub degrees_of_freedom: usize,
}

impl<const K: usize> ScaleFit<K> {
    pub fn standard_errors(&self) -> [f64; K] {
        std::array::from_fn(|j| self.covariance[j][j].sqrt())
    }

    pub fn reduced_chi_squared(&self) -> f64 {
        self.chi_squared / self.degrees_of_freedom as f64
    }
}

/// Fits `F = Σ_j a_j S_j` (no intercept) by weighted least squares, where the scales carry
/// errors too: each point's variance is the effective variance
/// `σ_eff² = σ_F² + Σ_j a_j² σ_{S_j}²` (Orear, Am. J. Phys. 50, 912, 1982), and the fit is
/// repeated with the new `a_j` until they change by less than 1e-12 of themselves. With
/// errorless scales it is the ordinary weighted fit in one pass.
pub fn fit_force_scales<const K: usize>(
    points: &[ForcePoint<K>],
) -> Result<ScaleFit<K>, ModelError> {
    if points.len() <= K {
        return Err(ModelError::FitData(format!(
            "{} points for {K} coefficient(s), at least {} are needed",
            points.len(),
            K + 1
        )));
    }
    for p in points {
        let values = p.scales.iter().chain(&p.scale_errors).chain([&p.force]);
        if values.clone().any(|v| !v.is_finite()) {
            return Err(ModelError::FitData("a value is NaN or infinite".into()));
        }
        if !(p.force_error.is_finite() && p.force_error > 0.0)
            || p.scale_errors.iter().any(|e| *e < 0.0)
        {
            return Err(ModelError::FitData(
                "an uncertainty is not a positive number".into(),
            ));
        }
    }
    let variance = |p: &ForcePoint<K>, a: &[f64; K]| {
        p.force_error.powi(2)
            + (0..K)
                .map(|j| (a[j] * p.scale_errors[j]).powi(2))
                .sum::<f64>()
    };
    let mut coefficients = [0.0; K];
    for _ in 0..100 {
        let mut normal = nalgebra::DMatrix::<f64>::zeros(K, K);
        let mut right = nalgebra::DVector::<f64>::zeros(K);
        for p in points {
            let w = variance(p, &coefficients).recip();
            for j in 0..K {
                right[j] += w * p.scales[j] * p.force;
                for l in 0..K {
                    normal[(j, l)] += w * p.scales[j] * p.scales[l];
                }
            }
        }
        let inverse = normal.try_inverse().ok_or_else(|| {
            ModelError::FitData(
                "the force scales do not determine every coefficient (they are zero, or \
                 proportional to one another)"
                    .into(),
            )
        })?;
        let solution = &inverse * right;
        let next: [f64; K] = std::array::from_fn(|j| solution[j]);
        let converged =
            (0..K).all(|j| (next[j] - coefficients[j]).abs() <= 1e-12 * next[j].abs().max(1e-300));
        coefficients = next;
        // The covariance and χ² at the final coefficients' weights.
        let chi_squared = points
            .iter()
            .map(|p| {
                let model: f64 = (0..K).map(|j| coefficients[j] * p.scales[j]).sum();
                (p.force - model).powi(2) / variance(p, &coefficients)
            })
            .sum();
        if converged {
            return Ok(ScaleFit {
                coefficients,
                covariance: std::array::from_fn(|j| std::array::from_fn(|l| inverse[(j, l)])),
                chi_squared,
                degrees_of_freedom: points.len() - K,
            });
        }
    }
    Err(ModelError::FitFailed(
        "the effective-variance iteration did not settle in 100 passes".into(),
    ))
}

/// Same length, at least `min_points`, all finite, uncertainties > 0.
fn check_series(
    x: &[f64],
    y: &[f64],
    uncertainties: Option<&[f64]>,
    min_points: usize,
) -> Result<(), ModelError> {
    if x.len() != y.len() || uncertainties.is_some_and(|sigma| sigma.len() != x.len()) {
        return Err(ModelError::FitData(
            "x, y and uncertainties differ in length".into(),
        ));
    }
    if x.len() < min_points {
        return Err(ModelError::FitData(format!(
            "{} points, at least {min_points} are needed",
            x.len()
        )));
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(ModelError::FitData("a value is NaN or infinite".into()));
    }
    if uncertainties.is_some_and(|sigma| sigma.iter().any(|s| !(s.is_finite() && *s > 0.0))) {
        return Err(ModelError::FitData(
            "an uncertainty is not a positive number".into(),
        ));
    }
    Ok(())
}

/// One measured value of a size-ratio factor, e.g. `f_k = F_k / [(p/γ̇)(∂γ̇/∂z) V_i]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FactorSample {
    /// `R`.
    pub size_ratio: f64,
    /// The measured factor (dimensionless).
    pub value: f64,
    /// Its standard deviation (dimensionless, > 0).
    pub uncertainty: f64,
}

/// Result of fitting a size-ratio factor's form to data.
#[derive(Debug, Clone, PartialEq)]
pub struct FactorFit<F> {
    /// The fitted factor.
    pub factor: F,
    /// Parameter covariance `(JᵀWJ)⁻¹` at the minimum, in the order of
    /// [`SizeRatioFactor::PARAMETER_NAMES`], taking the uncertainties as absolute.
    pub covariance: [[f64; 4]; 4],
    /// Square roots of the covariance's diagonal.
    pub standard_errors: [f64; 4],
    /// `χ² = Σ ((f(R) - value)/σ)²` at the minimum.
    pub chi_squared: f64,
    /// Points minus parameters.
    pub degrees_of_freedom: usize,
}

impl<F> FactorFit<F> {
    /// `χ²` per degree of freedom; near 1 when the model and the uncertainties are right.
    pub fn reduced_chi_squared(&self) -> f64 {
        self.chi_squared / self.degrees_of_freedom as f64
    }

    /// Standard errors scaled by `sqrt(χ²/dof)`: the errors implied by the data's actual
    /// scatter rather than by the stated uncertainties.
    pub fn scaled_standard_errors(&self) -> [f64; 4] {
        let scale = self.reduced_chi_squared().sqrt();
        self.standard_errors.map(|error| error * scale)
    }
}

/// Fits the form of `F` (either [`crate::GravityFactor`] or [`crate::KinematicFactor`]) to
/// `samples` by weighted nonlinear least squares, starting from `initial`.
///
/// The optimizer is the `levenberg-marquardt` crate: a maintained Rust port of MINPACK's
/// `lmder`, the algorithm behind scipy's `curve_fit`, built on `nalgebra`. It takes the
/// residuals and our analytic Jacobian directly, which is all a four-parameter curve fit
/// needs; a general optimizer framework (argmin) would have us rebuild the Gauss–Newton
/// structure by hand. The fitted parameters must be valid for `F` (length scales > 0).
pub fn fit_factor<F: SizeRatioFactor>(
    samples: &[FactorSample],
    initial: &F,
) -> Result<FactorFit<F>, ModelError> {
    if samples.len() <= 4 {
        return Err(ModelError::FitData(format!(
            "{} points for 4 parameters, at least 5 are needed",
            samples.len()
        )));
    }
    for sample in samples {
        if !(sample.size_ratio.is_finite() && sample.size_ratio > 0.0 && sample.value.is_finite()) {
            return Err(ModelError::FitData(format!("invalid sample {sample:?}")));
        }
        if !(sample.uncertainty.is_finite() && sample.uncertainty > 0.0) {
            return Err(ModelError::FitData(format!(
                "uncertainty at R = {} is not a positive number",
                sample.size_ratio
            )));
        }
    }
    let problem = FactorProblem::<F> {
        samples,
        parameters: Vector4::from(initial.parameters()),
        form: PhantomData,
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    if !report.termination.was_successful() {
        return Err(ModelError::FitFailed(format!("{:?}", report.termination)));
    }
    let parameters: [f64; 4] = problem.parameters.into();
    let factor = F::from_parameters(parameters).map_err(|error| {
        ModelError::FitFailed(format!("the minimum is not a valid set: {error}"))
    })?;
    let jacobian = problem.weighted_jacobian();
    let curvature: Matrix4<f64> = jacobian.transpose() * &jacobian;
    let covariance = curvature.try_inverse().ok_or_else(|| {
        ModelError::FitData(
            "the data do not determine all four parameters (JᵀWJ is singular)".into(),
        )
    })?;
    let chi_squared = problem.weighted_residuals().norm_squared();
    Ok(FactorFit {
        factor,
        covariance: std::array::from_fn(|i| std::array::from_fn(|k| covariance[(i, k)])),
        standard_errors: std::array::from_fn(|k| covariance[(k, k)].sqrt()),
        chi_squared,
        degrees_of_freedom: samples.len() - 4,
    })
}

/// The least-squares problem for one factor form: residuals `(f(R_i) - value_i)/σ_i`.
struct FactorProblem<'a, F> {
    samples: &'a [FactorSample],
    parameters: Vector4<f64>,
    form: PhantomData<F>,
}

impl<F: SizeRatioFactor> FactorProblem<'_, F> {
    fn weighted_residuals(&self) -> DVector<f64> {
        let parameters: [f64; 4] = self.parameters.into();
        DVector::from_iterator(
            self.samples.len(),
            self.samples.iter().map(|sample| {
                (F::evaluate(&parameters, sample.size_ratio) - sample.value) / sample.uncertainty
            }),
        )
    }

    fn weighted_jacobian(&self) -> OMatrix<f64, Dyn, U4> {
        let parameters: [f64; 4] = self.parameters.into();
        let rows: Vec<[f64; 4]> = self
            .samples
            .iter()
            .map(|sample| {
                F::parameter_gradient(&parameters, sample.size_ratio)
                    .map(|derivative| derivative / sample.uncertainty)
            })
            .collect();
        OMatrix::<f64, Dyn, U4>::from_fn(rows.len(), |i, k| rows[i][k])
    }
}

impl<F: SizeRatioFactor> LeastSquaresProblem<f64, Dyn, U4> for FactorProblem<'_, F> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;

    fn set_params(&mut self, parameters: &Vector4<f64>) {
        self.parameters = *parameters;
    }

    fn params(&self) -> Vector4<f64> {
        self.parameters
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.weighted_residuals())
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U4>> {
        Some(self.weighted_jacobian())
    }
}
