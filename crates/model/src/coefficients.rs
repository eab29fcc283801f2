//! The size-ratio factors `f_g(R)` and `f_k(R)` and the coefficient sets that define them.
//!
//! The coefficients are data, not code: the paper's set ships as `coefficients/jing2021.toml`
//! (read at compile time, so the default and the user's template cannot drift apart), and a
//! user supplies another set in the same format.

use serde::{Deserialize, Serialize};

use crate::error::{finite, parse_toml, positive, ModelError};

/// The paper's fits to its R = 2 data alone, `(f_g(2), f_k(2)) = (2.28, 0.57)`: the slopes of
/// F_seg − F_k against −(∂p/∂z) V_i (fig. 5) and of F_seg against (p/γ̇)(∂γ̇/∂z) V_i at g = 0
/// (fig. 4). The fitted forms of eqs. (3.4) and (3.5) give 2.343 and 0.625 at R = 2; both are
/// the paper's, and `segforce analyze` reports the prediction with each for an R = 2 intruder.
pub const R2_FIT: (f64, f64) = (2.28, 0.57);

/// A dimensionless factor of the size ratio `R = d_i/d` with four fitted parameters.
///
/// Both factors of the scaling law have this shape, which lets [`crate::fit::fit_factor`] fit
/// either one with the same code.
pub trait SizeRatioFactor: Sized {
    /// The parameters' names, as in the coefficient file, in the order of [`Self::parameters`].
    const PARAMETER_NAMES: [&'static str; 4];

    /// The factor at size ratio `size_ratio` for raw `parameters` (not validated, so that an
    /// optimizer may pass through any value).
    fn evaluate(parameters: &[f64; 4], size_ratio: f64) -> f64;

    /// The partial derivatives of [`Self::evaluate`] with respect to each parameter.
    fn parameter_gradient(parameters: &[f64; 4], size_ratio: f64) -> [f64; 4];

    /// This factor's parameters, in the order of [`Self::PARAMETER_NAMES`].
    fn parameters(&self) -> [f64; 4];

    /// Builds the factor from parameters in the order of [`Self::PARAMETER_NAMES`], validating
    /// them.
    fn from_parameters(parameters: [f64; 4]) -> Result<Self, ModelError>;

    /// The factor at size ratio `size_ratio`.
    fn value(&self, size_ratio: f64) -> f64 {
        Self::evaluate(&self.parameters(), size_ratio)
    }
}

/// The gravity-induced (buoyancy-like) factor, paper eq. (3.4):
///
/// `f_g(R) = [1 - c1 exp(-R/R1)] [1 + c2 exp(-R/R2)]`   (dimensionless)
///
/// The first bracket accounts for percolation of small intruders, the second for the enhanced
/// enduring contacts on large ones; `f_g → 1` (Archimedes) as `R → ∞`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravityFactor {
    c1: f64,
    #[serde(rename = "R1")]
    r1: f64,
    c2: f64,
    #[serde(rename = "R2")]
    r2: f64,
}

impl GravityFactor {
    /// `f_g` with amplitudes `c1`, `c2` and characteristic size ratios `r1`, `r2` (> 0).
    pub fn new(c1: f64, r1: f64, c2: f64, r2: f64) -> Result<Self, ModelError> {
        Ok(Self {
            c1: finite("f_g.c1", c1)?,
            r1: positive("f_g.R1", r1)?,
            c2: finite("f_g.c2", c2)?,
            r2: positive("f_g.R2", r2)?,
        })
    }
}

impl SizeRatioFactor for GravityFactor {
    const PARAMETER_NAMES: [&'static str; 4] = ["c1", "R1", "c2", "R2"];

    fn evaluate(&[c1, r1, c2, r2]: &[f64; 4], size_ratio: f64) -> f64 {
        let percolation = 1.0 - c1 * (-size_ratio / r1).exp();
        let contacts = 1.0 + c2 * (-size_ratio / r2).exp();
        percolation * contacts
    }

    fn parameter_gradient(&[c1, r1, c2, r2]: &[f64; 4], size_ratio: f64) -> [f64; 4] {
        let e1 = (-size_ratio / r1).exp();
        let e2 = (-size_ratio / r2).exp();
        let percolation = 1.0 - c1 * e1;
        let contacts = 1.0 + c2 * e2;
        [
            -e1 * contacts,
            -c1 * e1 * size_ratio / (r1 * r1) * contacts,
            percolation * e2,
            percolation * c2 * e2 * size_ratio / (r2 * r2),
        ]
    }

    fn parameters(&self) -> [f64; 4] {
        [self.c1, self.r1, self.c2, self.r2]
    }

    fn from_parameters([c1, r1, c2, r2]: [f64; 4]) -> Result<Self, ModelError> {
        Self::new(c1, r1, c2, r2)
    }
}

/// The kinematics-induced (shear-rate-gradient) factor, paper eq. (3.5):
///
/// `f_k(R) = f_inf tanh((R - 1)/R1) [1 + c2 exp(-R/R2)]`   (dimensionless)
///
/// It vanishes at `R = 1` (a monodisperse bed has no net force), is negative below (small
/// intruders are pushed to lower shear rate) and tends to `f_inf` as `R → ∞`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicFactor {
    f_inf: f64,
    #[serde(rename = "R1")]
    r1: f64,
    c2: f64,
    #[serde(rename = "R2")]
    r2: f64,
}

impl KinematicFactor {
    /// `f_k` with large-R limit `f_inf`, amplitude `c2` and characteristic size ratios `r1`,
    /// `r2` (> 0).
    pub fn new(f_inf: f64, r1: f64, c2: f64, r2: f64) -> Result<Self, ModelError> {
        Ok(Self {
            f_inf: finite("f_k.f_inf", f_inf)?,
            r1: positive("f_k.R1", r1)?,
            c2: finite("f_k.c2", c2)?,
            r2: positive("f_k.R2", r2)?,
        })
    }
}

impl SizeRatioFactor for KinematicFactor {
    const PARAMETER_NAMES: [&'static str; 4] = ["f_inf", "R1", "c2", "R2"];

    fn evaluate(&[f_inf, r1, c2, r2]: &[f64; 4], size_ratio: f64) -> f64 {
        let sign_change = ((size_ratio - 1.0) / r1).tanh();
        let contacts = 1.0 + c2 * (-size_ratio / r2).exp();
        f_inf * sign_change * contacts
    }

    fn parameter_gradient(&[f_inf, r1, c2, r2]: &[f64; 4], size_ratio: f64) -> [f64; 4] {
        let sign_change = ((size_ratio - 1.0) / r1).tanh();
        let e2 = (-size_ratio / r2).exp();
        let contacts = 1.0 + c2 * e2;
        let d_sign_change_d_r1 =
            -(1.0 - sign_change * sign_change) * (size_ratio - 1.0) / (r1 * r1);
        [
            sign_change * contacts,
            f_inf * d_sign_change_d_r1 * contacts,
            f_inf * sign_change * e2,
            f_inf * sign_change * c2 * e2 * size_ratio / (r2 * r2),
        ]
    }

    fn parameters(&self) -> [f64; 4] {
        [self.f_inf, self.r1, self.c2, self.r2]
    }

    fn from_parameters([f_inf, r1, c2, r2]: [f64; 4]) -> Result<Self, ModelError> {
        Self::new(f_inf, r1, c2, r2)
    }
}

/// A complete coefficient set: both size-ratio factors of the scaling law.
///
/// TOML form (see `coefficients/jing2021.toml`): a `[f_g]` table with `c1`, `R1`, `c2`, `R2`
/// and an `[f_k]` table with `f_inf`, `R1`, `c2`, `R2`, and optionally, before them,
/// `measured_size_ratios = [min, max]` and each factor's parameter covariance
/// (`f_g_covariance`, `f_k_covariance`: 4 × 4, in the tables' order, of a set fitted with
/// errors); unknown keys are errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coefficients {
    /// The size ratios `R` the set was fitted over, where one is known: beyond them the law
    /// is extrapolated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured_size_ratios: Option<[f64; 2]>,
    /// The covariance of `f_g`'s parameters (`c1`, `R1`, `c2`, `R2`), where the set was
    /// fitted with errors: predictions then carry the error it gives f_g(R).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_g_covariance: Option<[[f64; 4]; 4]>,
    /// The covariance of `f_k`'s parameters (`f_inf`, `R1`, `c2`, `R2`), likewise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_k_covariance: Option<[[f64; 4]; 4]>,
    /// The gravity-induced factor `f_g(R)`.
    pub f_g: GravityFactor,
    /// The kinematics-induced factor `f_k(R)`.
    pub f_k: KinematicFactor,
}

/// The name under which the paper's set is known in output.
pub const JING2021: &str = "jing2021";

/// The coefficient sets segforce carries, by name, as the TOML text a user's own set copies.
pub const BUILT_IN_SETS: [(&str, &str); 1] =
    [(JING2021, include_str!("../coefficients/jing2021.toml"))];

/// The TOML text of the built-in set `name`, if there is one.
pub fn built_in_set_text(name: &str) -> Option<&'static str> {
    BUILT_IN_SETS
        .iter()
        .find(|(known, _)| *known == name)
        .map(|(_, text)| *text)
}

impl Coefficients {
    /// The set printed in the paper: `R1g=0.92, R2g=2.94, c1g=1.43, c2g=3.55` and
    /// `fk_inf=0.19, R1k=0.59, R2k=5.48, c2k=3.63`.
    pub fn jing2021() -> Self {
        Self::built_in(JING2021).expect("the bundled jing2021 coefficient file is valid")
    }

    /// The built-in set `name` ([`BUILT_IN_SETS`]); another name is an error listing them.
    pub fn built_in(name: &str) -> Result<Self, ModelError> {
        let text = built_in_set_text(name).ok_or_else(|| {
            let names: Vec<&str> = BUILT_IN_SETS.iter().map(|(known, _)| *known).collect();
            ModelError::Toml(format!(
                "no built-in coefficient set {name:?}: segforce has {}",
                names.join(", ")
            ))
        })?;
        Self::from_toml_str(text)
    }

    /// Reads a set from TOML text and validates it (length scales `R1`, `R2` > 0, every value
    /// finite). A missing or unknown key is an error naming the key and its line.
    pub fn from_toml_str(text: &str) -> Result<Self, ModelError> {
        let raw: Self = parse_toml(text)?;
        if let Some([lo, hi]) = raw.measured_size_ratios {
            if !(lo > 0.0 && lo < hi && hi.is_finite()) {
                return Err(ModelError::Toml(format!(
                    "measured_size_ratios = [{lo}, {hi}]: must be [min, max] with 0 < min < max"
                )));
            }
        }
        for (name, covariance) in [
            ("f_g_covariance", raw.f_g_covariance),
            ("f_k_covariance", raw.f_k_covariance),
        ] {
            if let Some(c) = covariance {
                let symmetric = (0..4).all(|i| (0..4).all(|k| c[i][k] == c[k][i]));
                let sound =
                    c.iter().flatten().all(|v| v.is_finite()) && (0..4).all(|i| c[i][i] >= 0.0);
                if !(symmetric && sound) {
                    return Err(ModelError::Toml(format!(
                        "{name}: must be a symmetric 4 × 4 matrix of finite numbers with a \
                         non-negative diagonal"
                    )));
                }
            }
        }
        Ok(Self {
            measured_size_ratios: raw.measured_size_ratios,
            f_g_covariance: raw.f_g_covariance,
            f_k_covariance: raw.f_k_covariance,
            f_g: GravityFactor::from_parameters(raw.f_g.parameters())?,
            f_k: KinematicFactor::from_parameters(raw.f_k.parameters())?,
        })
    }

    /// The standard errors of `f_g(R)` and `f_k(R)` from the parameters' covariances, to
    /// first order (`σ² = ∇fᵀ C ∇f`); zero for a factor whose set gives none.
    pub fn factor_errors(&self, size_ratio: f64) -> [f64; 2] {
        fn propagated<F: SizeRatioFactor>(
            factor: &F,
            covariance: Option<[[f64; 4]; 4]>,
            size_ratio: f64,
        ) -> f64 {
            covariance.map_or(0.0, |c| {
                let g = F::parameter_gradient(&factor.parameters(), size_ratio);
                let variance: f64 = (0..4)
                    .map(|i| (0..4).map(|k| g[i] * c[i][k] * g[k]).sum::<f64>())
                    .sum();
                variance.max(0.0).sqrt()
            })
        }
        [
            propagated(&self.f_g, self.f_g_covariance, size_ratio),
            propagated(&self.f_k, self.f_k_covariance, size_ratio),
        ]
    }

    /// The measured range `[min, max]` where `size_ratio` lies outside it (the law is then
    /// extrapolated); none inside it, or for a set that states no range.
    pub fn outside_measured(&self, size_ratio: f64) -> Option<[f64; 2]> {
        self.measured_size_ratios
            .filter(|[lo, hi]| !(*lo..=*hi).contains(&size_ratio))
    }

    /// A warning naming the size ratios among `size_ratios` that lie beyond those the set,
    /// called `name`, was fitted over; none where all lie within.
    pub fn extrapolation_warning(&self, name: &str, size_ratios: &[f64]) -> Option<String> {
        let outside: Vec<f64> = size_ratios
            .iter()
            .copied()
            .filter(|&r| self.outside_measured(r).is_some())
            .collect();
        let [lo, hi] = self.measured_size_ratios?;
        let (first, last) = (outside.first()?, outside.last()?);
        let which = if first == last {
            format!("R = {first} lies")
        } else {
            format!(
                "{} size ratios from R = {first} to {last} lie",
                outside.len()
            )
        };
        Some(format!(
            "{which} outside the size ratios the coefficients {name} were fitted over \
             ({lo} to {hi}): the law is extrapolated there"
        ))
    }
}

impl Default for Coefficients {
    fn default() -> Self {
        Self::jing2021()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic parameter gradients (the fit's Jacobian) against central differences.
    fn check_gradient<F: SizeRatioFactor>(factor: &F) {
        let parameters = factor.parameters();
        for size_ratio in [0.3, 0.9, 1.0, 1.7, 3.0, 7.5] {
            let analytic = F::parameter_gradient(&parameters, size_ratio);
            for k in 0..4 {
                let h = 1e-6 * parameters[k].abs().max(1.0);
                let (mut up, mut down) = (parameters, parameters);
                up[k] += h;
                down[k] -= h;
                let numeric =
                    (F::evaluate(&up, size_ratio) - F::evaluate(&down, size_ratio)) / (2.0 * h);
                assert!(
                    (analytic[k] - numeric).abs() <= 1e-6 * numeric.abs().max(1e-3),
                    "{} at R = {size_ratio}: analytic {} vs numeric {numeric}",
                    F::PARAMETER_NAMES[k],
                    analytic[k]
                );
            }
        }
    }

    #[test]
    fn every_built_in_set_reads_and_another_name_is_refused_naming_them() {
        for (name, _) in BUILT_IN_SETS {
            Coefficients::built_in(name).unwrap();
        }
        let refused = Coefficients::built_in("jing2020").unwrap_err().to_string();
        assert_eq!(
            refused,
            "no built-in coefficient set \"jing2020\": segforce has jing2021"
        );
    }

    #[test]
    fn the_papers_set_knows_the_size_ratios_it_was_fitted_over() {
        let paper = Coefficients::jing2021();
        assert_eq!(paper.outside_measured(2.0), None);
        assert_eq!(paper.outside_measured(9.0), Some([0.2, 7.0]));
        assert_eq!(paper.outside_measured(0.1), Some([0.2, 7.0]));
        let backwards = "measured_size_ratios = [7.0, 0.2]\n\
            [f_g]\nc1 = 1.43\nR1 = 0.92\nc2 = 3.55\nR2 = 2.94\n\
            [f_k]\nf_inf = 0.19\nR1 = 0.59\nc2 = 3.63\nR2 = 5.48\n";
        let refused = Coefficients::from_toml_str(backwards)
            .unwrap_err()
            .to_string();
        assert!(refused.contains("measured_size_ratios"), "{refused}");
    }

    #[test]
    fn gravity_gradient_matches_finite_differences() {
        check_gradient(&Coefficients::jing2021().f_g);
    }

    #[test]
    fn kinematic_gradient_matches_finite_differences() {
        check_gradient(&Coefficients::jing2021().f_k);
    }
}
