//! The one error type of the model crate.

use thiserror::Error;

/// Everything that can go wrong when building the model's inputs or evaluating it.
///
/// Every variant names the quantity at fault with the key a user writes for it (the field
/// names of [`crate::LocalFlow`], [`crate::Intruder`], [`crate::Bed`], the coefficient tables),
/// so that a front end can print the message as it is.
#[derive(Debug, Error)]
pub enum ModelError {
    /// A quantity that is a size, a density, a pressure or a rate was zero or negative.
    #[error("{field} must be positive, got {value}")]
    NotPositive { field: &'static str, value: f64 },

    /// A quantity that may be zero but not negative (the gravity component `g_z`) was negative.
    #[error("{field} must not be negative, got {value}")]
    Negative { field: &'static str, value: f64 },

    /// A NaN or an infinity where a number was needed.
    #[error("{field} must be a finite number, got {value}")]
    NotFinite { field: &'static str, value: f64 },

    /// A TOML document did not match the expected keys or types; the message names the key and
    /// the line, on one line.
    #[error("{0}")]
    Toml(String),

    /// The Guillard et al. (2016) factors `A = f_g + ½ f_k (μ+μ_s)/(μ-μ_s)` and
    /// `B = f_k/(μ-μ_s)` diverge when the local friction equals its quasistatic value.
    #[error(
        "mu = mu_s = {mu_s}: the stress-gradient factors A and B diverge in the quasistatic limit \
         (I = 0); use the shear-rate-gradient form instead"
    )]
    QuasistaticLimit { mu_s: f64 },

    /// No inertial number gives this friction under the μ(I) law, which lies in `[μ_s, μ_2)`.
    #[error("mu = {mu} is outside the range [{mu_s}, {mu_2}) that the mu(I) law reaches")]
    FrictionOutOfRange { mu: f64, mu_s: f64, mu_2: f64 },

    /// The data handed to a fit cannot determine its parameters.
    #[error("fit data: {0}")]
    FitData(String),

    /// The optimizer stopped without a usable minimum.
    #[error("fit did not converge: {0}")]
    FitFailed(String),
}

/// `Ok(value)` when `value` is finite and > 0, else the error naming `field`.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64, ModelError> {
    let value = finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::NotPositive { field, value })
    }
}

/// `Ok(value)` when `value` is finite and ≥ 0, else the error naming `field`.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<f64, ModelError> {
    let value = finite(field, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ModelError::Negative { field, value })
    }
}

/// `Ok(value)` when `value` is neither NaN nor infinite, else the error naming `field`.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NotFinite { field, value })
    }
}

/// Parses a TOML document into `T`, turning the parser's multi-line report into one line that
/// names the offending key and its line number (serde's `deny_unknown_fields` supplies the key).
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, ModelError> {
    toml::from_str(text).map_err(|error| {
        let message = error.message().trim_end();
        match error.span() {
            Some(span) => {
                let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                ModelError::Toml(format!("line {line}: {message}"))
            }
            None => ModelError::Toml(message.to_owned()),
        }
    })
}
