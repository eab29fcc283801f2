//! The unified segregation force, paper eq. (1.3), and the rise/sink verdict.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::coefficients::{Coefficients, GravityFactor, SizeRatioFactor};
use crate::error::ModelError;
use crate::flow::{gravity_force_scale, Bed, Intruder, LocalConditions, LocalFlowErrors};

/// Standard errors by which `F_seg` must differ from the weight for a rise or sink verdict
/// (about a 5 % chance of a verdict where the true net force is zero).
pub const VERDICT_SIGMAS: f64 = 2.0;

/// Whether the segregation force beats the intruder's weight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// `F_seg > m_i g_z`: the intruder is pushed up.
    Rise,
    /// `F_seg < m_i g_z`: the intruder goes down.
    Sink,
    /// `F_seg = m_i g_z` exactly, e.g. no gravity and no gradients: nothing pushes it either way.
    Balanced,
    /// `F_seg − m_i g_z` within [`VERDICT_SIGMAS`] standard errors of zero: the errors do
    /// not decide.
    Undecided,
}

impl Verdict {
    /// The verdict on a net upward force `net = F_seg − m_i g_z` [N] known to `stderr` [N]:
    /// rise or sink beyond [`VERDICT_SIGMAS`] standard errors, undecided within, balanced
    /// when it is exactly zero with no error.
    pub fn of(net: f64, stderr: f64) -> Verdict {
        let margin = VERDICT_SIGMAS * stderr;
        if net > margin {
            Verdict::Rise
        } else if net < -margin {
            Verdict::Sink
        } else if net == 0.0 && stderr == 0.0 {
            Verdict::Balanced
        } else {
            Verdict::Undecided
        }
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Rise => "rise",
            Verdict::Sink => "sink",
            Verdict::Balanced => "balanced",
            Verdict::Undecided => "undecided",
        })
    }
}

/// The model's prediction for one intruder in one set of local conditions (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prediction {
    /// `R`.
    pub size_ratio: f64,
    /// `f_g(R)` (dimensionless).
    pub f_g: f64,
    /// `f_k(R)` (dimensionless).
    pub f_k: f64,
    /// Gravity force scale `-(∂p/∂z) V_i` [N].
    pub gravity_scale: f64,
    /// Kinematic force scale `(p/γ̇)(∂γ̇/∂z) V_i` [N].
    pub kinematic_scale: f64,
    /// Gravity-induced part `F_g = -f_g(R) (∂p/∂z) V_i` [N].
    pub gravity: f64,
    /// Kinematics-induced part `F_k = f_k(R) (p/γ̇)(∂γ̇/∂z) V_i` [N].
    pub kinematic: f64,
    /// `F_seg = F_g + F_k` [N], positive up.
    pub total: f64,
    /// The intruder's weight `m_i g_z` [N].
    pub weight: f64,
    /// `F_seg / (m_i g_z)`; `None` when `g_z = 0`, where it is undefined.
    pub ratio: Option<f64>,
    /// The standard error of `total` [N]: the coefficient set's own
    /// (`coefficient_stderr`) and, once [`Prediction::with_errors`] gives them, the local
    /// flow's, in quadrature; 0 when neither has any.
    pub stderr: f64,
    /// The part of `stderr` from the coefficient set's parameter errors [N]
    /// ([`Coefficients::factor_errors`]); 0 for a set without them, such as the paper's.
    pub coefficient_stderr: f64,
    /// Rise above a ratio of 1, sink below; with `g_z = 0`, the sign of `F_seg`; undecided
    /// where `stderr` does not decide ([`Verdict::of`]).
    pub verdict: Verdict,
}

impl Prediction {
    /// The net upward force `F_seg - m_i g_z` [N], whose sign is the verdict.
    pub fn net_force(&self) -> f64 {
        self.total - self.weight
    }

    /// This prediction with the standard error of `total` propagated from independent
    /// errors of the local flow, to first order, in quadrature with the coefficients' own
    /// (`coefficient_stderr`), and the verdict that error allows:
    ///
    /// `σ² = (f_g V_i σ_{∂p/∂z})² + (f_k V_i)² [(γ̇'/γ̇ σ_p)² + (p γ̇'/γ̇² σ_γ̇)² + (p/γ̇ σ_{γ̇'})²]`
    ///
    /// with `γ̇' = ∂γ̇/∂z`. Errors measured from the same snapshots are correlated; a run's
    /// analysis takes the prediction's error from its blocks instead.
    pub fn with_errors(
        mut self,
        conditions: &LocalConditions,
        intruder: &Intruder,
        errors: &LocalFlowErrors,
    ) -> Prediction {
        let volume = intruder.volume(&conditions.bed);
        let flow = &conditions.flow;
        let (p, rate, curvature) = (
            flow.pressure(),
            flow.shear_rate(),
            flow.shear_rate_gradient(),
        );
        let gravity = self.f_g * volume * errors.pressure_gradient;
        let kinematic = self.f_k
            * volume
            * (curvature / rate * errors.pressure)
                .hypot(p * curvature / (rate * rate) * errors.shear_rate)
                .hypot(p / rate * errors.shear_rate_gradient);
        self.stderr = gravity.hypot(kinematic).hypot(self.coefficient_stderr);
        self.verdict = Verdict::of(self.net_force(), self.stderr);
        self
    }
}

/// Evaluates `F_seg = -f_g(R) (∂p/∂z) V_i + f_k(R) (p/γ̇)(∂γ̇/∂z) V_i` and compares it with
/// the intruder's weight `m_i g_z`.
///
/// The verdict is the sign of `F_seg - m_i g_z`: for `g_z > 0` that is "ratio above or below
/// 1", and for `g_z = 0` (vertical silo) it is the sign of `F_seg`, as the paper reads it.
pub fn predict(
    coefficients: &Coefficients,
    conditions: &LocalConditions,
    intruder: &Intruder,
) -> Prediction {
    let size_ratio = intruder.size_ratio();
    let mut prediction = predict_with_factors(
        coefficients.f_g.value(size_ratio),
        coefficients.f_k.value(size_ratio),
        conditions,
        intruder,
    );
    let [f_g_error, f_k_error] = coefficients.factor_errors(size_ratio);
    let p = &mut prediction;
    p.coefficient_stderr = (f_g_error * p.gravity_scale).hypot(f_k_error * p.kinematic_scale);
    p.stderr = p.coefficient_stderr;
    p.verdict = Verdict::of(p.net_force(), p.stderr);
    prediction
}

/// [`predict`] with the factors `f_g`, `f_k` given as numbers: for fits at one size ratio,
/// such as the paper's R = 2 fits ([`crate::coefficients::R2_FIT`]).
pub fn predict_with_factors(
    f_g: f64,
    f_k: f64,
    conditions: &LocalConditions,
    intruder: &Intruder,
) -> Prediction {
    let size_ratio = intruder.size_ratio();
    let volume = intruder.volume(&conditions.bed);
    let gravity_scale = conditions.flow.gravity_force_scale(volume);
    let kinematic_scale = conditions.flow.kinematic_force_scale(volume);
    let gravity = f_g * gravity_scale;
    let kinematic = f_k * kinematic_scale;
    let total = gravity + kinematic;
    let weight = intruder.mass(&conditions.bed) * conditions.gravity_z();
    let ratio = (weight > 0.0).then(|| total / weight);
    Prediction {
        size_ratio,
        f_g,
        f_k,
        gravity_scale,
        kinematic_scale,
        gravity,
        kinematic,
        total,
        weight,
        ratio,
        stderr: 0.0,
        coefficient_stderr: 0.0,
        verdict: Verdict::of(total - weight, 0.0),
    }
}

/// The free-surface (buoyancy-only) form, paper eq. (1.2): `F_seg ≈ -f_g(R) (∂p/∂z) V_i` [N].
///
/// Free-surface flows have nearly linear local velocity profiles, so the kinematic term is
/// negligible there and neither `p` nor `γ̇` is needed; `pressure_gradient` is `∂p/∂z` [Pa/m].
pub fn free_surface_force(
    f_g: &GravityFactor,
    pressure_gradient: f64,
    intruder: &Intruder,
    bed: &Bed,
) -> f64 {
    f_g.value(intruder.size_ratio()) * gravity_force_scale(pressure_gradient, intruder.volume(bed))
}

/// The size ratios at which the verdict changes, i.e. where `F_seg - m_i g_z` changes sign
/// (the paper's rise–sink transitions, `F_seg/(m_i g_z) = 1` for `g_z > 0`), searched on the
/// increasing grid `size_ratios` and refined by bisection to machine precision.
///
/// A transition between two grid points is found when the sign differs at the two; two
/// transitions closer than the grid spacing can hide each other, so use a fine grid.
pub fn rise_sink_transitions(
    coefficients: &Coefficients,
    conditions: &LocalConditions,
    density_ratio: f64,
    size_ratios: &[f64],
) -> Result<Vec<f64>, ModelError> {
    let net = |size_ratio: f64| -> Result<f64, ModelError> {
        let intruder = Intruder::new(size_ratio, density_ratio)?;
        Ok(predict(coefficients, conditions, &intruder).net_force())
    };
    let mut transitions = Vec::new();
    let Some(&first) = size_ratios.first() else {
        return Ok(transitions);
    };
    let (mut lower, mut net_lower) = (first, net(first)?);
    for &upper in &size_ratios[1..] {
        let net_upper = net(upper)?;
        if net_lower == 0.0 {
            transitions.push(lower);
        } else if net_lower * net_upper < 0.0 {
            let (mut low, mut high, mut net_low) = (lower, upper, net_lower);
            while high - low > f64::EPSILON * high {
                let middle = 0.5 * (low + high);
                let net_middle = net(middle)?;
                if net_middle * net_low > 0.0 {
                    (low, net_low) = (middle, net_middle);
                } else {
                    high = middle;
                }
            }
            transitions.push(0.5 * (low + high));
        }
        (lower, net_lower) = (upper, net_upper);
    }
    if net_lower == 0.0 {
        transitions.push(lower);
    }
    Ok(transitions)
}
